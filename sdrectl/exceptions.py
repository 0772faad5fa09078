"""Exceptions raised by sdrectl.

Every error a user can provoke with a bad argument subclasses the matching
python-control exception, so ``except ct.ControlArgument`` and
``except ct.ControlDimension`` keep working.  Numerical failures (a Riccati
solve that does not converge, a robot driven into a singular configuration)
subclass :class:`ArithmeticError`.  All of them also subclass
:class:`SDREError`, so ``except sdrectl.SDREError`` catches everything this
package raises on purpose.
"""

from typing import Any, Mapping, Optional

import numpy as np
import control as ct

from ._typing import ArrayLike

__all__ = [
    "SDREError",
    "SDREArgumentError",
    "SDREDimensionError",
    "RiccatiError",
    "SDCDomainError",
    "SDCEvaluationError",
    "AssemblyError",
    "SingularConfigurationError",
]


class SDREError(Exception):
    """Base class of every error raised on purpose by sdrectl."""


class SDREArgumentError(SDREError, ct.ControlArgument):
    """An argument has the right shape but an unacceptable value or type."""


class SDREDimensionError(SDREError, ct.ControlDimension):
    """An argument, or a value returned by a user callable, has the wrong shape."""


class RiccatiError(SDREError, ArithmeticError):
    """A Riccati equation could not be solved to the requested accuracy.

    Attributes
    ----------
    cause : str
        Short machine-readable reason, for example ``'residual'``,
        ``'not_stabilizing'``, ``'solver_failed'``, ``'not_stabilizable'``
        (the pair fails the scaled PBH test), ``'unobservable_boundary_mode'``
        (a mode on the stability boundary that the state weight does not
        see) or ``'ill_scaled'`` (a stabilizing solution exists, but the
        problem is too badly scaled for the solvers to find it).
    details : dict
        Figures that support the diagnosis (residual, eigenvalues, ...).
    """

    def __init__(self, message: str, cause: str = "solver_failed",
                 details: Optional[Mapping[str, Any]] = None) -> None:
        super().__init__(message)
        self.cause = cause
        self.details = {} if details is None else dict(details)


class SDCDomainError(SDREError, ArithmeticError):
    """The state-dependent coefficients cannot be evaluated at this state.

    Raised, for example, when an SDC factorisation divides by a joint angle
    that is (numerically) zero.
    """


class SDCEvaluationError(SDCDomainError):
    """A model callable returned NaN or inf at a finite state.

    Raised when ``A(x)``, ``B(x)``, ``C(x)`` or the drift ``f(x)`` of an
    :class:`~sdrectl.SDRESystem` (or a step of a discretized plant) gives a
    non-finite value although the state itself is finite.  It is a
    :class:`SDCDomainError`, so the SDRE controllers treat it as a model
    failure and apply their failure policy (``on_failure``) to it.

    Attributes
    ----------
    state : ndarray
        Copy of the state at which the evaluation failed.
    callable_name : str
        What returned the non-finite value, for example ``'A(x)'``,
        ``'B(x)'``, ``'C(x)'``, ``'f(x)'``, ``'A(x) x + B(x) u'`` or
        ``'rk4 step'``.
    system : str or None
        Name of the system, if known.
    """

    def __init__(self, message: str, state: Optional[ArrayLike] = None,
                 callable_name: Optional[str] = None,
                 system: Optional[str] = None) -> None:
        super().__init__(message)
        self.state = None if state is None else np.array(state, dtype=float)
        self.callable_name = callable_name
        self.system = system

    def __reduce__(self) -> Any:
        # picklable with its attributes (Exception pickles args only)
        return (type(self), (str(self), self.state, self.callable_name,
                             self.system))


class AssemblyError(SDREError, ValueError):
    """A closed-chain configuration does not satisfy its loop-closure equations."""


class SingularConfigurationError(SDREError, ArithmeticError):
    """A mechanism is at (or too close to) a drive or kinematic singularity.

    The plants that raise it set ``cond`` (the condition number found) and
    ``configuration`` (the joint angles) on the instance.
    """

    cond: float
    configuration: Any
