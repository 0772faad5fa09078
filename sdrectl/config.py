"""Package defaults: one registry of tolerances and levels, read at call time.

Modelled on python-control's ``control/config.py``: every setting has a key
``'module.option'`` in :data:`defaults`, functions whose argument is left at
``None`` read the registry *when they are called*, so a user changes a
default once::

    >>> import sdrectl.config as config
    >>> config.set_defaults('diagnostics', level='full', damping_tol=0.1)
    >>> config.defaults['diagnostics.level']
    'full'
    >>> config.reset_defaults()
    >>> config.defaults['diagnostics.level']
    'lean'

or for a block of code only::

    >>> with config.defaults({'diagnostics.margin_tol': 1e-6}):
    ...     config.defaults['diagnostics.margin_tol']
    1e-06
    >>> config.defaults['diagnostics.margin_tol']
    1e-08

Settings
--------
``diagnostics.level`` : ``'lean'``
    Which pointwise checks :func:`sdrectl.diagnostics.pointwise_diagnostics`
    runs.  ``'lean'``: the orthogonal staircase for controllability, the
    scaled PBH test on the modes with ``Re λ >= -tol`` only (stabilizability
    and detectability), the Riccati residual and the closed-loop damping.
    ``'full'`` adds the naive Krylov rank and the PBH test on every
    eigenvalue.
``diagnostics.margin_tol`` : ``1e-8``
    Scaled PBH margins at or below this count as zero (about ``sqrt(eps)``).
``diagnostics.residual_tol`` : ``1e-8``
    Largest relative Riccati residual for ``ok``.
``diagnostics.damping_tol`` : ``0.05``
    A closed loop whose smallest damping ratio is below this is flagged
    ``lightly_damped``: a mode with ζ = 0.05 still rings for about
    1/(2πζ) ≈ 3 periods before it decays by e.  The flag is a warning, it does
    not make ``ok`` False (see
    :class:`sdrectl.diagnostics.PointwiseDiagnostics`).
``diagnostics.balance`` : ``True``
    Normalise and balance the pair before the PBH test (see
    :mod:`sdrectl.diagnostics`); ``False`` gives the raw margins.
``diagnostics.full_every`` : ``0``
    A sample of the ``'full'`` checks in a ``'lean'`` run: an SDRE
    controller whose level is ``'lean'`` runs the full checks instead at
    its solves number 1, N + 1, 2N + 1, ... (``N`` this setting), so that
    its log carries the naive rank and the PBH margin of every mode at
    those states.  ``0``: never.
``riccati.rtol`` : ``1e-8``
    Relative residual a Riccati solution must reach (the default of
    ``rtol`` in :func:`sdrectl.care`, :func:`sdrectl.dare` and the
    controllers).

The registry is per process: worker processes started with ``spawn`` (as
``sdrectl reproduce --jobs 2`` does) begin with the package defaults.
"""

import math
import numbers
from contextlib import contextmanager
from typing import Any

import numpy as np

from .exceptions import SDREArgumentError

__all__ = ["defaults", "set_defaults", "reset_defaults"]


def _positive(key, value):
    if (isinstance(value, bool) or not isinstance(value, numbers.Real)
            or not math.isfinite(value) or value <= 0):
        raise SDREArgumentError(
            f"{key} must be a positive finite number; received {value!r}")
    return float(value)


def _fraction(key, value):
    if (isinstance(value, bool) or not isinstance(value, numbers.Real)
            or not 0 <= value <= 1):
        raise SDREArgumentError(
            f"{key} must be a number in [0, 1]; received {value!r}")
    return float(value)


def _boolean(key, value):
    if not isinstance(value, (bool, np.bool_)):
        raise SDREArgumentError(f"{key} must be True or False; received "
                                f"{value!r}")
    return bool(value)


def _count(key, value):
    if (isinstance(value, (bool, np.bool_))
            or not isinstance(value, numbers.Integral) or value < 0):
        raise SDREArgumentError(
            f"{key} must be a whole number >= 0; received {value!r}")
    return int(value)


def _one_of(*choices):
    def check(key, value):
        if value not in choices:
            raise SDREArgumentError(
                f"{key} must be one of {choices}; received {value!r}")
        return value
    return check


# key: (package default, validator).  The module docstring documents them.
_ENTRIES = {
    "diagnostics.level": ("lean", _one_of("lean", "full")),
    "diagnostics.margin_tol": (1e-8, _positive),
    "diagnostics.residual_tol": (1e-8, _positive),
    "diagnostics.damping_tol": (0.05, _fraction),
    "diagnostics.balance": (True, _boolean),
    "diagnostics.full_every": (0, _count),
    "riccati.rtol": (1e-8, _positive),
}


def _unknown(key):
    return SDREArgumentError(
        f"unknown setting {key!r}; the settings are {sorted(_ENTRIES)}")


class _Defaults(dict):
    """``dict`` of the settings that refuses unknown keys and bad values."""

    def __setitem__(self, key, value):
        if key not in _ENTRIES:
            raise _unknown(key)
        super().__setitem__(key, _ENTRIES[key][1](key, value))

    def __missing__(self, key):
        raise _unknown(key)

    def update(self, *args, **kwargs):
        for key, value in dict(*args, **kwargs).items():
            self[key] = value

    def __delitem__(self, key):
        raise SDREArgumentError(
            f"settings cannot be deleted ({key!r}); use reset_defaults()")

    def pop(self, key, *default):
        self.__delitem__(key)

    def popitem(self):
        self.__delitem__("any")

    def clear(self):
        self.__delitem__("any")

    def setdefault(self, key, default=None):
        return self[key]

    def __call__(self, mapping):
        """Context manager: ``with defaults({...}):`` sets, then restores."""
        return self._temporarily(dict(mapping))

    @contextmanager
    def _temporarily(self, mapping):
        saved = {key: self[key] for key in mapping}
        self.update(mapping)
        try:
            yield self
        finally:
            dict.update(self, saved)


defaults = _Defaults()
"""The settings, ``{'module.option': value}`` (see the module docstring)."""


def set_defaults(module: str, **keywords: Any) -> None:
    """Set defaults of one module: ``set_defaults('diagnostics', level='full')``.

    Parameters
    ----------
    module : str
        The part of the key before the dot (``'diagnostics'``,
        ``'riccati'``).
    **keywords
        Option names and their new values.

    Raises
    ------
    SDREArgumentError
        For an unknown module or option (nothing is changed) or an
        unacceptable value.

    Examples
    --------
    >>> from sdrectl import config
    >>> config.set_defaults('diagnostics', level='sometimes')
    Traceback (most recent call last):
    ...
    sdrectl.exceptions.SDREArgumentError: diagnostics.level must be one of ('lean', 'full'); received 'sometimes'
    """
    if not isinstance(module, str):
        raise SDREArgumentError(
            f"module must be a str such as 'diagnostics'; received "
            f"{type(module).__name__}")
    modules = sorted({key.split(".")[0] for key in _ENTRIES})
    if module not in modules:
        raise SDREArgumentError(
            f"unknown module {module!r}; modules with settings are {modules}")
    unknown = [k for k in keywords if f"{module}.{k}" not in _ENTRIES]
    if unknown:
        known = sorted(k.split(".", 1)[1] for k in _ENTRIES
                       if k.startswith(module + "."))
        raise SDREArgumentError(
            f"unknown {module} setting(s) {unknown}; the {module} settings "
            f"are {known}")
    checked = {f"{module}.{k}": _ENTRIES[f"{module}.{k}"][1](
        f"{module}.{k}", v) for k, v in keywords.items()}
    dict.update(defaults, checked)


def reset_defaults() -> None:
    """Restore every setting to its package default."""
    dict.clear(defaults)
    dict.update(defaults, {key: entry[0] for key, entry in _ENTRIES.items()})


def _get(module, option, value=None):
    """`value` if given, else the current default of ``module.option``."""
    return defaults[f"{module}.{option}"] if value is None else value


reset_defaults()
