"""Argument checks shared by the blocks and plants (private).

One helper per kind of argument, so that the same mistake gets the same
message wherever it is made.
"""

import numpy as np

from ._typing import ArrayLike, FloatArray
from .exceptions import SDREArgumentError, SDREDimensionError


def per_entry(value: ArrayLike, n: int, name: str, per: str, *,
              allow_zero: bool) -> FloatArray:
    """`value`, a number or `n` numbers (one per `per`), as a float vector
    whose entries are finite and > 0 (>= 0 with `allow_zero`).

    Examples
    --------
    >>> from sdrectl._arguments import per_entry
    >>> per_entry(2.0, 3, "stiffness", "joint", allow_zero=False).tolist()
    [2.0, 2.0, 2.0]
    >>> per_entry([1.0, -1.0], 2, "damping", "joint", allow_zero=True)
    Traceback (most recent call last):
    ...
    sdrectl.exceptions.SDREArgumentError: damping must be finite and >= 0 for every joint; received [1.0, -1.0]
    """
    count = f"a number or {n} numbers (one per {per})"
    if isinstance(value, (bool, np.bool_)):
        raise SDREArgumentError(f"{name} must be {count}; received {value!r}")
    try:
        v = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise SDREArgumentError(
            f"{name} must be {count}; received {value!r}") from None
    if v.ndim == 0:
        v = np.full(n, float(v))
    if v.shape != (n,):
        raise SDREDimensionError(
            f"{name} must be a scalar or have {n} entries (one per {per}); "
            f"received shape {v.shape}")
    bad = ~np.isfinite(v) | ((v < 0) if allow_zero else (v <= 0))
    if np.any(bad):
        raise SDREArgumentError(
            f"{name} must be finite and {'>= 0' if allow_zero else '> 0'} "
            f"for every {per}; received {v.tolist()}")
    return v
