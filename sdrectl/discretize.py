"""Fixed-step discretization of continuous-time plants.

python-control cannot interconnect continuous- and discrete-time blocks.
The paper integrates its robot with fourth-order Runge-Kutta at a 0.01 s
step and holds the control between samples; :func:`discretize` turns a
continuous plant into the discrete-time system that does exactly that, so
it can be joined with a discrete-time SDRE block by ``ct.interconnect``.

Step-size check
---------------
An explicit integrator is stable only while ``h * lambda`` stays inside
its stability region for every eigenvalue ``lambda`` of the plant (for RK4
about ``|h lambda| < 2.78`` on the negative real axis and ``2.83`` on the
imaginary axis).  Outside it a stable, lightly damped mode such as the
transmission resonance of the elastic-joint robot is amplified at every
step, and the simulation returns NaN or finite nonsense.  The discretized
system therefore estimates, once, the eigenvalues of the frozen plant at
one representative state (``A(x)`` of an :class:`~sdrectl.SDRESystem`, a
finite-difference Jacobian of any other plant) and compares the
integrator's amplification ``|R(h lambda)|`` with the exact one
``|exp(h lambda)|``; if the integrator amplifies a mode more than the
plant does and more than 1, it emits a :class:`RuntimeWarning` (also
logged on the ``sdrectl`` logger) with the largest safe step.  The state
is the first one the system is stepped from, or ``check_state=``.  A step
that gives a non-finite state raises :class:`~sdrectl.SDCEvaluationError`.

Fast paths
----------
For an :class:`~sdrectl.SDRESystem` plant (whose update is the class's
own), a sample skips the per-stage argument checks (the state and input are
checked once; any non-finite value is handed to the checked update, which
raises its documented error), and a plant that offers ``_zoh_step`` (the
2-RRR with numba: :meth:`sdrectl.plants.Elastic2RRR._zoh_step`) takes the
whole sample in one compiled call, equal to the Python stages to rounding;
where that returns None the Python stages run.  A plant whose outputs are
its states gets no output function (python-control returns the state).

Pickling and threads
--------------------
The discretized system is built from module-level callable objects
(:class:`ZOHUpdate`, :class:`ZOHOutput`), so it pickles whenever its plant
does, and a round trip gives bit-identical steps.  The update object holds
no state besides the plant and a flag recording that the step-size check
was done; the check evaluates the plant only and does not change any
result.  A discretized system may therefore be shared between threads
whenever its plant may (see :mod:`sdrectl.plants.pkm`): calls with
explicit ``params`` are independent, but python-control's
``dynamics(t, x, u, params)`` stores `params` on the system before it
evaluates it, so threads sharing one system must use the same parameters
(or no ``params``) in those calls.
"""

import logging
import numbers
import warnings

from typing import Any, Optional

import numpy as np
import control as ct

from ._typing import ArrayLike, FloatArray

from .exceptions import SDCEvaluationError, SDREArgumentError
from .system import SDRESystem, _finite_vector

__all__ = ["discretize", "INTEGRATORS", "ZOHUpdate", "ZOHOutput"]

logger = logging.getLogger("sdrectl")


def _euler(f, t, x, h, u, params):
    return x + h * f(t, x, u, params)


def _heun(f, t, x, h, u, params):
    k1 = f(t, x, u, params)
    k2 = f(t + h, x + h * k1, u, params)
    return x + 0.5 * h * (k1 + k2)


def _rk4(f, t, x, h, u, params):
    k1 = f(t, x, u, params)
    k2 = f(t + 0.5 * h, x + 0.5 * h * k1, u, params)
    k3 = f(t + 0.5 * h, x + 0.5 * h * k2, u, params)
    k4 = f(t + h, x + h * k3, u, params)
    return x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


INTEGRATORS = {"euler": _euler, "heun": _heun, "rk4": _rk4}


def check_integrator(method, substeps, label="method"):
    """Refuse an unknown integrator or a bad number of substeps, naming the
    integrator argument as its caller calls it (`label`)."""
    if isinstance(substeps, (bool, np.bool_)) or \
            not isinstance(substeps, (int, np.integer)) or substeps < 1:
        raise SDREArgumentError(
            f"substeps must be a positive int; received {substeps!r}")
    if method not in INTEGRATORS:
        raise SDREArgumentError(
            f"{label} must be one of {sorted(INTEGRATORS)}; received "
            f"{method!r}")

# Stability polynomials R(z) = sum z^k / k! (k <= order): one step of each
# method multiplies the mode exp(lambda t) by R(h lambda).
_ORDER = {"euler": 1, "heun": 2, "rk4": 4}


def _amplification(method, z):
    """``|R(z)|`` of `method` for an array of ``z = h lambda``."""
    term = np.ones_like(z)
    total = np.ones_like(z)
    for k in range(1, _ORDER[method] + 1):
        term = term * z / k
        total = total + term
    return np.abs(total)


def _unstable(method, z):
    """Modes the integrator amplifies more than the plant (and than 1)."""
    exact = np.exp(np.clip(z.real, None, 700.0))
    return _amplification(method, z) > np.maximum(1.0, exact) * (1 + 1e-9)


def _largest_stable_step(method, lam, h):
    """Largest step ``<= h`` (bisection) keeping all of `lam` stable."""
    lo, hi = 0.0, h
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if _unstable(method, mid * lam).any():
            hi = mid
        else:
            lo = mid
    return lo


def _frozen_eigenvalues(plant, t, x, u, params):
    """Eigenvalues of the frozen plant: ``A(x)``, else a Jacobian."""
    if isinstance(plant, SDRESystem):
        A = plant._evaluate(x, params, need_C=False).A
    else:
        f0 = np.asarray(plant.updfcn(t, x, u, params), dtype=float)
        A = np.empty((x.size, x.size))
        for j in range(x.size):
            dj = 1.5e-8 * max(1.0, abs(x[j]))
            xj = x.copy()
            xj[j] += dj
            A[:, j] = (np.asarray(plant.updfcn(t, xj, u, params),
                                  dtype=float) - f0) / dj
    if not np.isfinite(A).all():
        return None
    return np.linalg.eigvals(A)


class _NonFiniteStage(Exception):
    """An integrator stage state is not finite (internal signal)."""


class ZOHUpdate:
    """Update function of :func:`discretize`: integrator steps over one
    sample with the input held (a picklable callable)."""

    def __init__(self, plant: ct.NonlinearIOSystem, method: str, substeps: int,
                 h: float) -> None:
        self.plant = plant
        self.method = method
        self.substeps = int(substeps)
        self.h = float(h)
        self.checked = False

    @property
    def _lean(self):
        """Whether the plant's update is :class:`SDRESystem`'s own, so that
        a stage may evaluate ``A(x) x + B(x) u`` without re-checking the
        arguments (the step checks them once)."""
        plant = self.plant
        return isinstance(plant, SDRESystem) and getattr(
            plant.updfcn, "__func__", None) is SDRESystem._update

    def _derivative(self, t, x, u, params):
        if not np.isfinite(x).all():
            # an intermediate stage overflowed: report the step, not a bad
            # state argument of the plant
            raise _NonFiniteStage
        return np.asarray(self.plant.updfcn(t, x, u, params),
                          dtype=float).reshape(-1)

    def _sdc_derivative(self, t, x, u, params):
        """:meth:`SDRESystem._update` without its argument checks: the same
        operations, so bit-identical; any non-finite value goes to
        ``_update``, which raises its documented error."""
        if not np.isfinite(x).all():
            raise _NonFiniteStage
        A, B, _ = self.plant._matrices(x, params, need_C=False)
        dx = A @ x + B @ u
        if not np.isfinite(dx).all():
            return self.plant._update(t, x, u, params)
        return dx

    def __call__(self, t: float, x: ArrayLike, u: ArrayLike,
                 params: Optional[dict[str, Any]]) -> FloatArray:
        u = np.asarray(u, dtype=float)
        x = np.asarray(x, dtype=float)
        if not self.checked:
            self.check_step(x, u, params, t)
        step, h, x0 = INTEGRATORS[self.method], self.h, x
        derivative = self._derivative
        if self._lean and x.shape == (self.plant.nstates,) \
                and u.shape == (self.plant.ninputs,):
            fast = getattr(self.plant, "_zoh_step", None)
            if fast is not None and np.isfinite(x).all():
                out = fast(self.method, np.ascontiguousarray(x),
                           np.ascontiguousarray(u), h, self.substeps, params)
                if out is not None:
                    return out
            derivative = self._sdc_derivative
        try:
            for k in range(self.substeps):
                x = step(derivative, t + k * h, x, h, u, params)
        except _NonFiniteStage:
            x = np.full_like(x0, np.nan)
        if not np.isfinite(x).all():
            raise SDCEvaluationError(
                f"{self.plant.name}: {self.method} step of h = {h:g} s from "
                f"x = {np.array2string(x0, precision=6)} with u = "
                f"{np.array2string(u, precision=6)} gave a non-finite state; "
                "the step is too large for this plant, or its solution "
                "escapes to infinity within the step",
                state=x0, callable_name=f"{self.method} step",
                system=self.plant.name)
        return x

    def check_step(self, x: ArrayLike, u: ArrayLike, params: Optional[dict[str, Any]],
                   t: float = 0.0, strict: bool = False) -> Optional[float]:
        """Warn if the step is outside the integrator's stability region at
        state `x`; return the largest stable step (or None if unknown).

        Done at most once per system (`strict`: errors of the plant at `x`
        propagate instead of skipping the check).
        """
        self.checked = True
        x = np.asarray(x, dtype=float).reshape(-1)
        try:
            lam = _frozen_eigenvalues(self.plant, t, x, u, params)
        except Exception:
            if strict:
                raise
            return None         # the step itself will report the failure
        if lam is None or lam.size == 0:
            return None
        z = self.h * lam
        bad = _unstable(self.method, z)
        if not bad.any():
            return None
        h_max = _largest_stable_step(self.method, lam[bad], self.h)
        fast = lam[bad][np.argmax(np.abs(lam[bad]))]
        need = int(np.ceil(self.substeps * self.h / h_max)) if h_max > 0 \
            else None
        advice = f"use substeps >= {need} (or dt <= " \
            f"{h_max * self.substeps:.3g} s)" if need else \
            "the plant is too stiff for an explicit integrator"
        msg = (f"discretize: the {self.method} step h = {self.h:g} s is "
               f"outside the integrator's stability region for "
               f"{self.plant.name!r}: at x = "
               f"{np.array2string(x, precision=4)} the frozen plant has the "
               f"eigenvalue {complex(fast):.4g} (|h lambda| = "
               f"{abs(self.h * fast):.3g}; {self.method} is stable to about "
               f"{h_max * abs(fast):.3g}), so the simulation will amplify "
               f"that mode at every step and give NaN or meaningless "
               f"results; {advice}")
        logger.warning(msg)
        warnings.warn(msg, RuntimeWarning, stacklevel=3)
        return h_max

    def __repr__(self) -> str:
        return (f"ZOHUpdate({self.plant.name!r}, {self.method!r}, "
                f"substeps={self.substeps}, h={self.h:g})")


class ZOHOutput:
    """Output function of :func:`discretize`: the plant's output map
    (plants whose outputs are their states get none: python-control then
    returns the state itself)."""

    def __init__(self, plant: ct.NonlinearIOSystem) -> None:
        self.plant = plant

    def __call__(self, t: float, x: ArrayLike, u: ArrayLike,
                 params: Optional[dict[str, Any]]) -> FloatArray:
        if self.plant.outfcn is None:        # python-control: outputs = states
            return np.array(x, dtype=float)
        return self.plant.outfcn(t, x, u, params)

    def __repr__(self) -> str:
        return f"ZOHOutput({self.plant.name!r})"


def _output_function(plant):
    """:class:`ZOHOutput`, or None (python-control's "the outputs are the
    states", evaluated without a call) for a plant whose outputs are its
    states: an :class:`SDRESystem` without ``C(x)``, or a plant without an
    output function.  The states of the discretized system are always
    finite (:class:`ZOHUpdate` raises otherwise), so nothing is lost by
    not re-checking them at every output."""
    if plant.outfcn is None:
        return None
    if isinstance(plant, SDRESystem) and getattr(
            plant.outfcn, "__func__", None) is SDRESystem._output \
            and plant._C_fun is None and not plant._overrides("sdc_C") \
            and plant.noutputs == plant.nstates:
        return None
    return ZOHOutput(plant)


def discretize(plant: ct.NonlinearIOSystem, dt: float, method: str = "rk4",
               substeps: int = 1, name: Optional[str] = None, *,
               check_state: Optional[ArrayLike] = None,
               check_input: Optional[ArrayLike] = None) -> ct.NonlinearIOSystem:
    """Zero-order-hold discretization of a continuous-time I/O system.

    The input is held constant over each sample interval of length `dt`,
    and the state is advanced by `substeps` steps of a fixed-step
    integrator.  ``discretize(plant, 0.01, 'rk4')`` is the paper's
    simulation scheme (Section 4).

    Parameters
    ----------
    plant : control.NonlinearIOSystem
        Continuous-time system (for example an :class:`sdrectl.SDRESystem`).
    dt : float
        Sampling period in seconds, ``dt > 0``.
    method : {'rk4', 'heun', 'euler'}, optional
        Integrator; default ``'rk4'``.
    substeps : int, optional
        Integrator steps per sample (``h = dt / substeps``); default 1.
    name : str, optional
        Name of the new system; default ``plant.name + '$discretized'``.
    check_state : array_like, optional
        State at which to check now that the step ``h`` is inside the
        integrator's stability region (see the module docstring).  Default:
        the check is made once, at the first state the system is stepped
        from.
    check_input : array_like, optional
        Input used with `check_state` (default zero); only plants that are
        not :class:`~sdrectl.SDRESystem` use it.

    Returns
    -------
    control.NonlinearIOSystem
        Discrete-time system with timebase `dt` and the plant's signal names
        and parameters.  Its attribute ``continuous`` is the original plant,
        ``integrator`` is ``(method, substeps)``.  It pickles if the plant
        does.

    Raises
    ------
    SDREArgumentError
        On a `dt` that is not a positive finite number, a non-integer or
        non-positive `substeps`, an unknown `method`, or a plant that is not
        continuous-time.

    Warns
    -----
    RuntimeWarning
        If the step is outside the integrator's stability region for the
        plant at the checked state (also logged on the ``sdrectl`` logger).

    Examples
    --------
    >>> import numpy as np, control as ct, sdrectl
    >>> decay = ct.nlsys(lambda t, x, u, p: -x + u, None, states=1,
    ...                  inputs=1, outputs=1)
    >>> d = sdrectl.discretize(decay, 0.1)
    >>> float(d.dynamics(0, [1.0], [0.0])[0])   # RK4 of exp(-0.1)
    0.9048375
    """
    if not isinstance(plant, ct.NonlinearIOSystem):
        raise SDREArgumentError(
            "discretize needs a control.NonlinearIOSystem; received "
            f"{type(plant).__name__}")
    if not ct.isctime(plant, strict=True):
        raise SDREArgumentError(
            f"discretize needs a continuous-time plant; {plant.name!r} has "
            f"dt={plant.dt!r}")
    if isinstance(dt, (bool, np.bool_)) or not isinstance(dt, numbers.Real) \
            or not np.isfinite(dt) or dt <= 0:
        raise SDREArgumentError(
            f"dt must be a positive number of seconds; received {dt!r} "
            f"({type(dt).__name__})")
    check_integrator(method, substeps)
    update = ZOHUpdate(plant, method, substeps, float(dt) / int(substeps))
    sys = ct.nlsys(
        update, _output_function(plant), inputs=plant.input_labels,
        outputs=plant.output_labels, states=plant.state_labels,
        params=plant.params, dt=float(dt),
        name=name or f"{plant.name}$discretized")
    sys.continuous = plant
    sys.integrator = (method, int(substeps))
    if check_state is not None:
        x = _finite_vector(check_state, plant.nstates, "check_state",
                           plant.state_labels)
        u = np.zeros(plant.ninputs) if check_input is None else \
            _finite_vector(check_input, plant.ninputs, "check_input",
                           plant.input_labels)
        update.check_step(x, u, dict(plant.params), strict=True)
    return sys
