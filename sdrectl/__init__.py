"""sdrectl: State-Dependent Riccati Equation control on top of python-control.

The package extends python-control with

* :class:`SDRESystem` / :func:`sdresys`: nonlinear systems in
  state-dependent coefficient form ``xdot = A(x) x + B(x) u``;
* :func:`sdresys_from_nlsys`: the SDC form of a control-affine
  ``ct.nlsys``, automatically (mean-value factorization);
* :func:`care` / :func:`dare`: verified Riccati solvers (SLICOT first);
* :func:`sdre_regulator`, :func:`sdre_tracker`,
  :func:`create_sdre_iosystem`: SDRE controllers as I/O blocks;
* :mod:`sdrectl.diagnostics`: pointwise controllability, stabilizability
  and detectability tests, logged during simulations (:mod:`sdrectl.log`);
* :mod:`sdrectl.laws`: the frozen SDRE laws (refgain, trajgen, integral
  action, sampled-data design);
* :func:`sdre_estimator`: the state-dependent estimator (SDRE filter,
  EKF) as an I/O block, the dual of the controllers;
* :func:`sensor` (:mod:`sdrectl.sensors`): encoders and other
  measurements as blocks, with seeded noise, quantization and delay;
* :func:`discretize`: the paper's RK4 sample-and-hold plant;
* :func:`interconnect`: ``ct.interconnect`` for loops whose simulation
  evaluates each block's output about once per point;
* :mod:`sdrectl.plants`: the elastic-joint parallel robot of the paper.

The names are imported on first use (PEP 562), so that ``import sdrectl``
(and the ``sdrectl --help`` console script) does not wait for
python-control; ``sdrectl.sdre_tracker``, ``from sdrectl import care`` and
``from sdrectl import *`` work as usual.
"""

import importlib
import sys
import types

__version__ = "0.1.0"

_EXPORTS = {
    ".exceptions": ("SDREError", "SDREArgumentError", "SDREDimensionError",
                    "RiccatiError", "SDCDomainError", "SDCEvaluationError",
                    "AssemblyError", "SingularConfigurationError"),
    ".system": ("SDC", "SDRESystem", "sdresys"),
    ".autosdc": ("sdresys_from_nlsys",),
    ".riccati": ("RiccatiSolution", "care", "dare"),
    ".diagnostics": ("PointwiseDiagnostics",),
    ".log": ("DiagnosticsLog", "ControllerLog"),
    ".controllers": ("SDREController", "create_sdre_iosystem",
                     "sdre_regulator", "sdre_tracker"),
    ".estimator": ("SDREEstimator", "sdre_estimator"),
    ".sensors": ("sensor",),
    ".discretize": ("discretize",),
    ".interconnect": ("interconnect",),
}
_MODULE_OF = {name: module for module, names in _EXPORTS.items()
              for name in names}
_SUBMODULES = ("autosdc", "cache", "cli", "config", "controllers",
               "diagnostics", "discretize", "estimator", "exceptions",
               "interconnect", "laws", "log", "paper", "plants", "policy",
               "riccati", "sensors", "system")
"""The public submodules (listed by ``dir(sdrectl)``)."""

__all__ = [name for names in _EXPORTS.values() for name in names]


def __getattr__(name):
    if name in _MODULE_OF:
        value = getattr(importlib.import_module(_MODULE_OF[name], __name__),
                        name)
    else:                       # a submodule, as if it had been imported
        try:
            value = importlib.import_module(f".{name}", __name__)
        except ModuleNotFoundError as exc:
            if exc.name != f"{__name__}.{name}":
                raise
            raise AttributeError(
                f"module {__name__!r} has no attribute {name!r}") from None
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(__all__) | set(_SUBMODULES))


class _Package(types.ModuleType):
    """The package module, keeping its names when a submodule is imported.

    Importing the submodule ``sdrectl.discretize`` makes the import system
    set the attribute ``sdrectl.discretize`` to that module, which would hide
    the function of the same name; that assignment is ignored, so that
    ``sdrectl.discretize`` stays the function, as with eager imports.
    """

    def __setattr__(self, name, value):
        if name in _MODULE_OF and isinstance(value, types.ModuleType):
            return
        super().__setattr__(name, value)


sys.modules[__name__].__class__ = _Package
