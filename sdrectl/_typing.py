"""Type aliases used in the annotations of sdrectl's public API.

For annotations only: nothing here is checked at run time.  Arrays are
accepted as anything NumPy converts (``ArrayLike``) and returned as float
arrays (``FloatArray``); parameters are python-control's plain dicts.
"""

import os
from typing import Any, Callable, Mapping, Optional, Sequence, Union

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["ArrayLike", "FloatArray", "Params", "MatrixFunction", "Weight",
           "Signals", "StrPath"]

#: A float array returned by sdrectl.
FloatArray = NDArray[np.float64]

#: Parameters as python-control passes them: a plain dict (or None).
Params = Optional[Mapping[str, Any]]

#: A state-dependent matrix ``M(x, params)``.
MatrixFunction = Callable[[FloatArray, Mapping[str, Any]], ArrayLike]

#: A weight: a matrix, a scalar for a 1 x 1 weight, or ``W(x, params)``.
Weight = Union[ArrayLike, MatrixFunction]

#: Signal names as python-control takes them: a count, a format string such
#: as ``'x[{i}]'``, a list of names, or None for the default.
Signals = Union[int, str, Sequence[str], None]

#: A file or directory name: a str or a path object such as pathlib.Path.
StrPath = Union[str, os.PathLike[str]]
