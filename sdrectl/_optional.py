"""Optional dependencies: import them, or say which extra installs them.

sdrectl is installed from its checkout, not from a package index, so a
missing optional package is reported with the extra of ``pyproject.toml``
that provides it and the command that installs that extra from the
checkout (``python -m pip install -e ".[montecarlo]"``): asking pip for
``sdrectl[montecarlo]`` by name would look for sdrectl on PyPI and fail.

Every import of an optional package goes through :func:`require` (or
:func:`available`, where sdrectl can do without it), so that the message
is the same everywhere.  This module imports nothing heavy: the command
line uses it before python-control is loaded.

Examples
--------
>>> from sdrectl._optional import install_hint, require
>>> install_hint('montecarlo')
'python -m pip install -e ".[montecarlo]"'
>>> require('json', 'montecarlo', 'a sweep').__name__
'json'
"""

import importlib
import importlib.util
import os
import sys
from types import ModuleType
from typing import Optional

__all__ = ["MissingDependencyError", "require", "available",
           "install_hint", "missing_message"]

class MissingDependencyError(ModuleNotFoundError):
    """An optional package is not installed; the message says how to get it.

    A :class:`ModuleNotFoundError` (so ``except ImportError`` still catches
    it) with ``name`` (the package) and ``extra`` (the extra providing it).
    """

    def __init__(self, message: str, name: str, extra: str) -> None:
        super().__init__(message, name=name)
        self.extra = extra


def _checkout() -> Optional[str]:
    """The source checkout sdrectl runs from, if it runs from one."""
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    if os.path.isfile(os.path.join(root, "pyproject.toml")):
        return root
    return None


def install_hint(extra: str) -> str:
    """The command that installs `extra` from the sdrectl checkout."""
    return f'python -m pip install -e ".[{extra}]"'


def missing_message(module: str, extra: str, feature: str) -> str:
    """The one-line message for `feature`, which needs the missing `module`.

    Examples
    --------
    >>> from sdrectl._optional import missing_message
    >>> message = missing_message('numba', 'fast', 'x=1')
    >>> print(message.split('; ')[0])
    x=1 needs numba, which is not installed: it comes with sdrectl's 'fast' extra
    >>> print(message.split('; ')[1].split(' (')[0])
    install it with python -m pip install -e ".[fast]" in the sdrectl checkout
    """
    root = _checkout()
    where = "the sdrectl checkout" + (f" ({root})" if root else "")
    return (f"{feature} needs {module}, which is not installed: it comes "
            f"with sdrectl's {extra!r} extra; install it with "
            f"{install_hint(extra)} in {where}")


def available(module: str) -> bool:
    """Whether `module` can be imported (without importing it).

    A module set to None in :data:`sys.modules` (what a test does to
    simulate a missing package) counts as missing.
    """
    top = module.partition(".")[0]
    if sys.modules.get(top, True) is None or sys.modules.get(module,
                                                             True) is None:
        return False
    try:
        return importlib.util.find_spec(module) is not None
    except (ImportError, ValueError):
        return False


def require(module: str, extra: str, feature: str) -> ModuleType:
    """Import the optional `module`, or raise :class:`MissingDependencyError`.

    Parameters
    ----------
    module : str
        The module to import, e.g. ``'distributed'`` or
        ``'distributed.scheduler'``.
    extra : str
        The extra of ``pyproject.toml`` that installs it.
    feature : str
        What needs it, for the message (``'sdrectl robustness'``, ``'a
        Monte Carlo sweep on Dask'``).

    Returns
    -------
    module
    """
    try:
        return importlib.import_module(module)
    except ModuleNotFoundError as exc:
        missing = exc.name or module
        raise MissingDependencyError(
            missing_message(missing, extra, feature),
            name=missing, extra=extra) from exc
