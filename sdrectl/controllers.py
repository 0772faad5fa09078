"""SDRE regulator and trackers as python-control I/O blocks.

The blocks mirror :func:`control.create_statefbk_iosystem`, with the gain
``K(x)`` solved pointwise from the frozen SDC model:

=================  ==========================================  ===========================
pattern            law                                         inputs
=================  ==========================================  ===========================
regulator          ``u = -K(x) x`` (Eqs. 44–45)                 states
``'refgain'``      ``u = -K(x) x + G(x) r`` (Eqs. 50–52)        ``r[i]``, states
``'trajgen'``      ``u = u_d - K(·) (x - x_d)``                  ``xd[i]``, ``ud[i]``, states
=================  ==========================================  ===========================

``integral_action=C`` adds integrator states ``x_I`` (``x_I' = C (x - x_d)``
or ``C x - r[:q]``) and solves the SDRE on the augmented pair; see
:mod:`sdrectl.laws` for the frozen laws and the ``'continuous'`` /
``'sampled'`` designs.  State inputs are named like the model's states and
outputs like its inputs, so ``ct.interconnect`` joins the blocks by name.

The block composes four small pieces: the frozen law
(:func:`sdrectl.laws.frozen_law`), an exact-input cache
(:class:`sdrectl.cache.ExactCache`), the failure policy
(:class:`sdrectl.policy.FailurePolicy`) and the log
(:class:`sdrectl.log.ControllerLog`).

Notes on python-control's interconnect
--------------------------------------
``InterconnectedSystem`` resolves the static signals by fixed-point
iteration, so it calls a controller's output function several times per
right-hand-side evaluation and declares an *algebraic loop* unless two
consecutive passes are bit-identical.  Its first pass always sees zeros on
the inputs that come from other blocks.  The blocks therefore

* cache solutions by the exact bytes of the freezing state and outputs by
  the exact bytes of the inputs (and the block's own state), so repeated
  evaluations return identical arrays without solving again;
* answer the regulator at exactly ``x = 0`` with ``u = 0`` (Eq. (44))
  without a solve;
* return zeros, without logging, when the first pass puts an all-zero
  state into a model whose SDC is not defined there (a robot at all joint
  angles zero).  The next pass discards them.  (Not NaN: interconnect
  multiplies the outputs by its connection matrix, and ``0 * nan`` would
  poison every signal.)  :meth:`SDREController.control` at such a state
  still raises.

Static blocks placed *between* the plant's states and the controller (a
summing junction that forms an error or adds measurement noise) are
resolved in the same iteration, so the controller is also evaluated on
half-propagated inputs, states the plant never visits.  Those solves cost
time (``ctrl.log.summary()['unaccepted_solves']`` counts them) but never
reach ``ctrl.log``, which keeps the last, converged evaluation of each time
point; ``ctrl.log.raw`` has them all.  Avoid the cost by forming the signal
inside the diagram instead: the ``'trajgen'`` pattern takes ``xd`` itself,
and ``ct.interconnect`` accepts signed connections
(``connections=[['ctrl.e', 'plant.y', '-ref.y']]``) that are summed in one
pass.

Threads: a block serialises its own evaluations with a lock, so one block
may be shared between threads; its log then interleaves their evaluations.
"""

import inspect
import logging
import math
import threading
import warnings

from typing import Any, Optional, Sequence, Union

import numpy as np
import control as ct

from ._typing import ArrayLike, FloatArray, Params, Signals, Weight
from .cache import ExactCache
from .diagnostics import (PointwiseDiagnostics, _pointwise,
                          pointwise_diagnostics)
from .exceptions import (AssemblyError, RiccatiError, SDCDomainError,
                         SDREArgumentError, SDREDimensionError, SDREError,
                         SingularConfigurationError)
from ._estimator_loop import closed_loop_with_estimator
from .interconnect import interconnect
from .laws import frozen_law
from .log import ControllerLog, log_record
from . import config as _config
from ._controller_setup import (DESIGNS, PATTERNS, checked_frozen_weights,
                                controller_spec, freezing_slice,
                                user_inputs)
from .riccati import WarmRiccati
from .system import _InputSubsetSystem, SDRESystem

__all__ = ["SDREController", "sdre_regulator", "sdre_tracker",
           "create_sdre_iosystem", "PATTERNS", "DESIGNS"]

logger = logging.getLogger("sdrectl")

# Errors of the model's own evaluation that the failure policy handles (the
# SDC is outside its domain, the robot cannot be assembled or is at a drive
# singularity).
_MODEL_FAILURES = (SDCDomainError, AssemblyError, SingularConfigurationError)


def _no_state_update(t, x, u, params):
    """Update function of a static block (module level, so it pickles)."""
    return np.zeros(0)


def _unavailable_diagnostics(discrete):
    """Record for a state at which not even ``A(x), B(x)`` could be formed."""
    nan = float("nan")
    return PointwiseDiagnostics(
        controllable=False, pbh_controllable=False, controllable_dim=-1,
        pbh_controllability_margin=nan, naive_rank=-1, stabilizable=False,
        stabilizability_margin=nan, detectable=False,
        detectability_margin=nan, riccati_residual=nan, min_damping=nan,
        max_cl_real=nan, ok=False, discrete=discrete, level="lean")


class _Entry:
    """A frozen law and the index of its raw log record (None: unlogged)."""

    __slots__ = ("law", "index")

    def __init__(self, law, index):
        self.law, self.index = law, index


class SDREController(ct.NonlinearIOSystem):
    """SDRE state-feedback block: regulator, ``'refgain'`` or ``'trajgen'``.

    Use the factories :func:`sdre_regulator`, :func:`sdre_tracker` and
    :func:`create_sdre_iosystem`, which document the parameters.  The
    attributes below are available after a simulation.

    Attributes
    ----------
    model : SDRESystem
        The SDC model the controller solves with (it may differ from the
        simulated plant, as in the paper's model-error case).
    pattern : {'regulator', 'refgain', 'trajgen'}
    design : {'continuous', 'sampled'}
    log : ControllerLog
        Every record in ``log.raw`` (``log.summary()`` reports them all);
        the table itself is the latest trajectory, one record per time
        point in time order.  Clear it with :meth:`reset`.
    nsolves : int
        Riccati equations solved since the last :meth:`reset`.
    nevals : int
        Output evaluations (cache hits included).
    nskipped : int
        Evaluations answered with zeros because interconnect's first
        fixed-point pass fed an all-zero state into a model whose SDC is not
        defined there (see the module notes).
    """

    def __init__(self, model: SDRESystem, Q: Weight, R: Weight, *,
                 H: Optional[Weight] = None, pattern: str = "regulator",
                 integral_action: Optional[ArrayLike] = None, freeze_at: str = "x",
                 design: str = "continuous",
                 u_limits: Optional[tuple[ArrayLike, ArrayLike]] = None,
                 dt: float = 0, on_failure: str = "raise", method: str = "auto",
                 rtol: float = 1e-8, warm_start: Optional[bool] = None,
                 diagnostics: Union[bool, str] = True, cache_size: int = 8,
                 ref_labels: Signals = None, xd_labels: Signals = None,
                 ud_labels: Signals = None, outputs: Optional[Sequence[str]] = None,
                 name: Optional[str] = None, params: Params = None) -> None:
        spec = controller_spec(
            model, Q, R, H=H, pattern=pattern,
            integral_action=integral_action, freeze_at=freeze_at,
            design=design, u_limits=u_limits, dt=dt, on_failure=on_failure,
            method=method, rtol=rtol, warm_start=warm_start,
            diagnostics=diagnostics, cache_size=cache_size,
            ref_labels=ref_labels, xd_labels=xd_labels, ud_labels=ud_labels,
            outputs=outputs, name=name, params=params)
        # copied onto the block: the per-step code reads its own attributes
        self.model = model
        self.pattern, self.tracking = spec.pattern, spec.tracking
        self.design, self.freeze_at = spec.design, spec.freeze_at
        self.policy, self.method, self.rtol = spec.policy, spec.method, \
            spec.rtol
        self.warm_start, self.diagnostics = spec.warm_start, spec.diagnostics
        self._discrete_model = spec.discrete_model
        self._n, self._m, self._p, self._q = spec.n, spec.m, spec.p, spec.q
        self._C_int, self._H, self._Q, self._R = (spec.C_int, spec.H,
                                                  spec.Q, spec.R)
        self._limits, self._weights_vary = spec.limits, spec.weights_vary
        self._design = spec.design_weight
        self._model_params = spec.model_params
        if self._q:
            # the integrators x_I, named apart from the plant's states x
            updfcn, states = self._update, [f"xI[{i}]" for i in range(self._q)]
        else:
            updfcn, states = _no_state_update, 0
        super().__init__(updfcn, self._output, inputs=spec.inputs,
                         outputs=spec.outputs, states=states, dt=spec.dt,
                         name=spec.name)
        self._lock = threading.RLock()
        self._warm = self._warm_solver()
        self._laws = ExactCache(cache_size)
        self._outputs = ExactCache(cache_size)
        self._last_output = None            # (key, value) last got or put
        self._inputs_shape = (self.ninputs,)
        self._freeze_slice = spec.freeze_slice
        self.log = ControllerLog()
        self.reset()

    # --- bookkeeping --------------------------------------------------------
    def reset(self) -> None:
        """Clear the log, the caches and the counters."""
        self.log.clear()
        self._laws.clear()
        self._outputs.clear()
        self._last_output = None
        self._params_in_cache = None
        self._last_good: Optional[_Entry] = None
        self._undefined_at_zero = False
        self.nsolves = 0
        self.nevals = 0
        self.nskipped = 0
        self._direct = False
        if self._warm is not None:
            self._warm.reset()

    def _warm_solver(self):
        """A warm-started Riccati solver (``warm_start=True``), or None."""
        if not self.warm_start:
            return None
        discrete = self._discrete_model or (self.design == "sampled"
                                            and bool(self.dt))
        return WarmRiccati(discrete=discrete, rtol=self.rtol)

    def __getstate__(self):
        state = self.__dict__.copy()
        del state["_lock"], state["_warm"]      # locks do not pickle
        return state

    def __setstate__(self, state):
        state.setdefault("_last_output", None)
        state.setdefault("_inputs_shape", (state["ninputs"],))
        self.__dict__.update(state)
        if "_freeze_slice" not in state:
            self._freeze_slice = freezing_slice(
                self.pattern, self.freeze_at, self._n, self._m, self._p)
        self._lock = threading.RLock()
        self._warm = self._warm_solver()        # warm-starts afresh

    # --- splitting the inputs -------------------------------------------------
    def _split(self, inputs):
        """``(x, xd, ud, r)`` from the input vector (absent parts None)."""
        n, m = self._n, self._m
        if self.pattern == "trajgen":
            return inputs[n + m:], inputs[:n], inputs[n:n + m], None
        if self.pattern == "refgain":
            return inputs[self._p:], None, None, inputs[:self._p]
        return inputs, None, None, None

    def _integrator_error(self, x, xd, r):
        if self.pattern == "trajgen":
            return self._C_int @ (x - xd)
        return self._C_int @ x - r[:self._q]

    # --- frozen weights and law -------------------------------------------------
    def _frozen_weights(self, xf, params):
        """``Q, R, H`` at the freezing state (callables evaluated)."""
        def value(W, label):
            try:
                return W(xf, params) if callable(W) else W
            except SDREError:
                raise
            except Exception as exc:
                raise SDREArgumentError(
                    f"{self.name}: {label}(x) raised {type(exc).__name__} "
                    f"at x={xf.tolist()}: {exc}") from exc

        Q, R, H = value(self._Q, "Q"), value(self._R, "R"), None
        if self._H is None:
            if self.pattern == "refgain":
                H = self.model._evaluate(xf, params, need_C=True).C
            else:
                H = np.eye(self._n)
        else:
            H = value(self._H, "H")
        if self._weights_vary:
            try:
                Q, R, H = checked_frozen_weights(Q, R, H, self._p, self._q,
                                                 self._n, self._m)
            except (SDREArgumentError, SDREDimensionError) as exc:
                raise type(exc)(f"{self.name}: at x={xf.tolist()}: "
                                f"{exc}") from exc
        return Q, R, np.asarray(H, dtype=float)

    def _solve(self, t, xf, params):
        """Solve the frozen problem at `xf`: an :class:`_Entry`, policy applied."""
        try:
            A, B, _ = self.model._evaluate(xf, params, need_C=False)
        except _MODEL_FAILURES as exc:
            if not xf.any():
                raise           # interconnect's first pass: _law_for
            return self._fail(t, xf, type(exc).__name__, str(exc), None, exc)
        try:
            if self._design is not None:
                R = self._R
                law = self._design.law(A, B, R, method=self.method,
                                       rtol=self.rtol, validated=True,
                                       solver=self._warm)
            else:
                try:
                    Q, R, H = self._frozen_weights(xf, params)
                except (SDREArgumentError, SDREDimensionError) as exc:
                    if not self._weights_vary:
                        raise
                    return self._fail(t, xf, "weights", str(exc), None, exc)
                law = frozen_law(A, B, H, Q, R, integral=self._C_int,
                                 pattern=self.pattern, design=self.design,
                                 dt=self.dt,
                                 discrete_model=self._discrete_model,
                                 method=self.method, rtol=self.rtol,
                                 validated=not self._weights_vary,
                                 solver=self._warm)
        except RiccatiError as exc:
            return self._fail(t, xf, exc.cause, str(exc), None, exc)
        self.nsolves += 1
        self.log.note_solve()
        if law.solution.attempts:
            logger.info("%s: t=%.6g: Riccati fallback: %s", self.name, t,
                        "; ".join(law.solution.attempts))
        if not self.diagnostics:
            self.log.note_unchecked_solve()
            entry = _Entry(law, None)
            self._last_good = entry
            return entry
        # the model's own A(x), B(x) (not discretized or augmented) were
        # checked by _evaluate: the diagnostics need not check them again
        diag = self._diagnose(law, R, law.A is A and law.B is B)
        if not diag.ok:
            return self._fail(t, xf, "pointwise_check",
                              "; ".join(diag.failed_checks()), diag, None,
                              candidate=law)
        index = self._append(t, xf, diag, "solved", law.solution.method, "",
                             fallback=bool(law.solution.attempts))
        entry = _Entry(law, index)
        self._last_good = entry
        return entry

    def _diagnose(self, law, R, checked=False):
        sol = law.solution
        level = self.diagnostics
        if level == "lean":
            # a sample of the full checks: solves 1, N + 1, 2N + 1, ...
            every = _config.defaults["diagnostics.full_every"]
            if every and (self.nsolves - 1) % every == 0:
                level = "full"
        if checked:
            return _pointwise(law.A, law.B, law.W, sol.X, R, sol.eigenvalues,
                              sol.residual, law.discrete, None, None,
                              self.rtol, None, level, None)
        return pointwise_diagnostics(
            law.A, law.B, law.W, R=R, X=sol.X, cl_eigs=sol.eigenvalues,
            residual=sol.residual, residual_tol=self.rtol,
            discrete=law.discrete, level=level)

    def _append(self, t, x, diag, action, method, cause, fallback=False):
        """Log one raw record: the table, and the ``sdrectl`` logger.

        ``fallback`` records that the Riccati layer abandoned a solver
        (warm start, SLICOT) before the one that succeeded.
        """
        checked = diag is not None
        if not checked:
            diag = _unavailable_diagnostics(self._discrete_model)
        index = self.log.append(t, x, diag, nsolves=self.nsolves,
                                action=action, method=method, cause=cause,
                                fallback=fallback)
        if checked:             # else no check ran; _fail says what failed
            log_record(logger, t, diag)
        return index

    def _fail(self, t, x, cause, reason, diag, exc, candidate=None):
        """Apply the failure policy, log what it did, return the law to use."""
        action = self.policy.action(candidate is not None,
                                    self._last_good is not None)
        message = (f"{self.name}: {cause} at t={t:.6g}, x={np.array2string(x, precision=6)}: "
                   f"{reason} -> {action}")
        method = "failed" if candidate is None else candidate.solution.method
        index = self._append(t, x, diag, action, method, cause)
        logger.warning(message)
        if action == "raised":
            self.log.note_evaluation(t, index, direct=self._direct)
            if exc is not None and not isinstance(exc, RiccatiError):
                raise exc                 # keep the model's own error type
            details = {} if exc is None else dict(exc.details)
            details.update(t=t, x=x.tolist())
            raise RiccatiError(message, cause=cause, details=details) \
                from exc
        if self.policy.warns:
            warnings.warn(message, RuntimeWarning, stacklevel=3)
        if action == "warned":
            entry = _Entry(candidate, index)
            self._last_good = entry
            return entry
        return _Entry(self._last_good.law, index)

    def _sync_cache(self, params):
        """Drop cached laws and outputs when the parameters in force change."""
        if not _same_params(params, self._params_in_cache):
            self._laws.clear()
            self._outputs.clear()
            self._last_output = None
            self._undefined_at_zero = False
        self._params_in_cache = params

    def _law_at(self, t, xf, params):
        """The frozen law at `xf`, from the cache if seen (no skipping)."""
        if params is not self._params_in_cache:
            self._sync_cache(params)
        key = xf.tobytes()                  # always n entries
        entry = self._laws.get(key)
        if entry is None:
            entry = self._solve(t, xf, params)
            self._laws.put(key, entry)
        return entry

    def _model_params_with(self, params):
        """The model's parameters, with a user's explicit overrides."""
        if not params:
            return self._model_params
        return {**self._model_params, **params}

    # --- the block's callbacks --------------------------------------------------
    def _output(self, t, xi, inputs, _params):
        """Output function ``(t, x, u, params)`` of the block.

        The ``params`` python-control passes are ignored: the model is
        evaluated with its own parameters (see :func:`sdre_regulator`).
        Returns a fresh array: the caller may modify it.
        """
        return self._cached_output(t, xi, inputs, self._model_params).copy()

    def _out(self, t, x, u):
        # python-control's NonlinearIOSystem._out, without its
        # asarray(...).reshape(-1) of what is a fresh 1-D array already
        return self._cached_output(t, x, u, self._model_params).copy()

    def _update(self, t, xi, inputs, _params):
        """Integrator dynamics ``x_I' = e_I`` (or ``x_I + h e_I`` sampled).

        With ``u_limits`` (anti-windup by conditional integration), an
        integrator stops while its contribution would push a saturated
        input further into its limit.
        """
        inputs = self._checked_inputs(inputs)
        xi = np.asarray(xi, dtype=float).reshape(-1)
        x, xd, _, r = self._split(inputs)
        e = self._integrator_error(x, xd, r)
        if self._limits is not None:
            u = self._cached_output(t, xi, inputs, self._model_params)
            e = self._clamp(u, e, t, inputs)
        if not self.isdtime(strict=True):
            return e
        step = 1.0 if (self.design == "sampled"
                       or self._discrete_model) else self.dt
        return xi + step * e

    def _clamp(self, u, e, t, inputs):
        lo, hi = self._limits
        high, low = u >= hi, u <= lo        # u is the saturated output
        if not (high.any() or low.any()):
            return e
        entry = self._law_for(t, inputs, self._model_params)
        if entry is None:
            return e
        KI = entry.law.K[:, self._n:]
        push = -KI * e[None, :]           # rate of u_i due to integrator j
        windup = ((push > 0) & high[:, None]) | ((push < 0) & low[:, None])
        return np.where(windup.any(axis=0), 0.0, e)

    def _checked_inputs(self, inputs):
        if (type(inputs) is np.ndarray and inputs.dtype == np.float64
                and inputs.shape == (self.ninputs,)):
            return inputs                   # the common case, as it is
        inputs = np.asarray(inputs, dtype=float).reshape(-1)
        if inputs.shape != (self.ninputs,):
            raise SDREDimensionError(
                f"{self.name} expects {self.ninputs} inputs "
                f"{self.input_labels}; received {inputs.size}")
        return inputs

    def _cached_output(self, t, xi, inputs, params, direct=False):
        """The control for these exact inputs and state, from the cache."""
        with self._lock:
            self._direct = direct
            self.nevals += 1
            if not (type(inputs) is np.ndarray
                    and inputs.dtype == np.float64
                    and inputs.shape == self._inputs_shape):
                inputs = self._checked_inputs(inputs)
            if not (type(xi) is np.ndarray and xi.dtype == np.float64
                    and xi.ndim == 1):
                xi = np.asarray(xi, dtype=float).reshape(-1)
            if params is not self._params_in_cache:
                self._sync_cache(params)
            key = inputs.tobytes() + xi.tobytes()   # fixed sizes
            last = self._last_output
            if last is not None and last[0] == key:
                # the most recent entry of the LRU cache already: get()
                # would not reorder it
                hit = last[1]
            else:
                hit = self._outputs.get(key)
                if hit is None:
                    hit = self._evaluate_law(t, xi, inputs, params)
                    self._outputs.put(key, hit)
                self._last_output = (key, hit)
            u, index = hit
            self.log.note_evaluation(t, index, direct)
            return u

    def _freezing_state(self, x, xd):
        return xd if self.freeze_at == "xd" else x

    def _law_for(self, t, inputs, params):
        """The law for these inputs, or None for interconnect's zero pass."""
        xf = inputs[self._freeze_slice]     # _freezing_state(*_split(...))
        if xf.any():
            return self._law_at(t, xf, params)
        if self.pattern == "regulator":
            return None                       # Eq. (44) at x = 0: u = 0
        if self._undefined_at_zero:
            return None
        try:
            return self._law_at(t, xf, params)
        except _MODEL_FAILURES:
            self._undefined_at_zero = True    # interconnect's first pass
            return None

    def _apply(self, law, xi, inputs):
        # ndarray.dot: the same BLAS product as @, without the ufunc
        # dispatch that costs a microsecond on arrays this small
        if law.G is not None and not self._q:
            # refgain, inputs = [r; x]: u = G r - K x
            p = self._p
            return law.G.dot(inputs[:p]) - law.K.dot(inputs[p:])
        x, xd, ud, r = self._split(inputs)
        n = self._n
        if self.pattern == "trajgen":
            u = ud - law.K[:, :n].dot(x - xd)
        else:
            u = -law.K[:, :n].dot(x)
            if law.G is not None:
                u = u + law.G.dot(r)
        if self._q:
            u = u - law.K[:, n:].dot(xi)
        return u

    def _evaluate_law(self, t, xi, inputs, params):
        # a finite sum means finite entries (NaN and inf propagate)
        if not (_finite(inputs) and (not xi.size or _finite(xi))):
            bad = [self.input_labels[i]
                   for i in np.flatnonzero(~np.isfinite(inputs))]
            bad += [self.state_labels[i]
                    for i in np.flatnonzero(~np.isfinite(xi))]
            raise SDREArgumentError(
                f"{self.name}: inputs must be finite; {bad} are not "
                f"(t={t:.6g})")
        entry = self._law_for(t, inputs, params)
        if entry is None:
            self.nskipped += self.pattern != "regulator"
            return self._saturated(np.zeros(self._m)), None
        u = self._apply(entry.law, xi, inputs)
        if not _finite(u):
            entry = self._non_finite_output(t, inputs, entry)
            u = self._apply(entry.law, xi, inputs)
            if not np.all(np.isfinite(u)):
                raise SDREArgumentError(
                    f"{self.name}: the held law also gives a non-finite "
                    f"control at t={t:.6g}: {u.tolist()}")
        return self._saturated(u), entry.index

    def _saturated(self, u):
        """`u` clipped to ``u_limits`` (if any)."""
        if self._limits is None:
            return u
        return np.clip(u, self._limits[0], self._limits[1])

    def _non_finite_output(self, t, inputs, entry):
        x, xd, _, _ = self._split(inputs)
        xf = self._freezing_state(x, xd)
        key = xf.tobytes()                  # always n entries
        if self._last_good is entry:
            self._last_good = None        # its own gain is not usable
        fallback = self._fail(t, xf, "non_finite_output",
                              "the control law gives a non-finite control",
                              None, SDREArgumentError(
                                  f"{self.name}: non-finite control at "
                                  f"t={t:.6g}, x={xf.tolist()}"))
        self._laws.put(key, fallback)
        return fallback

    # --- user-facing evaluation -----------------------------------------------
    def control(self, x: ArrayLike, z: Optional[ArrayLike] = None, t: float = 0.0,
                params: Params = None, *, xd: Optional[ArrayLike] = None,
                ud: Optional[ArrayLike] = None, xi: Optional[ArrayLike] = None
                ) -> FloatArray:
        """Evaluate the control law outside a simulation.

        Parameters
        ----------
        x : array_like
            Plant state, length ``model.nstates``.
        z : array_like, optional
            Reference ``r`` (``'refgain'`` only), one entry per tracked
            output.
        t : float, optional
            Time stamp for the diagnostics log.
        params : dict, optional
            Parameters of the controller's model for this call, merged over
            its own.
        xd, ud : array_like, optional
            Desired state and input (``'trajgen'`` only).
        xi : array_like, optional
            Integrator states (with ``integral_action``); default zeros.

        Returns
        -------
        ndarray
            Control input, length ``model.ninputs``.

        Examples
        --------
        >>> import sdrectl
        >>> plant = sdrectl.sdresys(lambda x, p: [[x[0]]], lambda x, p: [[1.]],
        ...                         states=['x'], inputs=['u'])
        >>> ctrl = sdrectl.sdre_regulator(plant, Q=[[1.]], R=[[1.]])
        >>> round(float(ctrl.control([2.0])[0]), 6)      # -(x + sqrt(x^2+1)) x
        -8.472136
        """
        inputs, xi = user_inputs(self.name, self.pattern, self._n, self._m,
                                 self._p, self._q, x, z, xd, ud, xi)
        params = self._model_params_with(params)
        xf = self._freezing_state(*self._split(inputs)[:2])
        if self.pattern != "regulator" and not xf.any():
            # Not interconnect's first pass: an undefined SDC must raise.
            with self._lock:
                self._direct = True
                self._law_at(t, xf, params)
        return self._cached_output(t, xi, inputs, params, direct=True).copy()

    def frozen_gains(self, x: ArrayLike, t: float = 0.0, params: Params = None
                     ) -> tuple[FloatArray, Optional[FloatArray]]:
        """Gains of the frozen control law at state `x`.

        The SDRE law is linear once ``A(x)``, ``B(x)`` are frozen:
        ``K = R^{-1} B^T P`` (Eq. (44)) and, for ``'refgain'``,
        ``G = -R^{-1} B^T [(A - B K)^T]^{-1} H^T Q`` (Eqs. (51)–(52)), so
        ``u = -K x + G r`` (with integral action ``K`` has ``n + q``
        columns, the last ``q`` acting on the integrators).  Useful to
        analyse the loop, e.g. its steady-state offset.  The solve is
        cached and logged like any other evaluation.

        Parameters
        ----------
        x : array_like
            State at which the model is frozen.
        t : float, optional
            Time stamp for the diagnostics log.
        params : dict, optional
            Parameters of the controller's model for this call, merged over
            its own.

        Returns
        -------
        K : ndarray, shape (m, n + q)
        G : ndarray, shape (m, p), or None without a reference gain

        Examples
        --------
        >>> import sdrectl
        >>> plant = sdrectl.sdresys(lambda x, p: [[x[0]]], lambda x, p: [[1.]],
        ...                         states=['x'], inputs=['u'])
        >>> K, G = sdrectl.sdre_regulator(plant, [[1.]], [[1.]]).frozen_gains([2.])
        >>> round(float(K[0, 0]), 6), G                   # x + sqrt(x^2 + 1)
        (4.236068, None)
        """
        x = np.asarray(x, dtype=float).reshape(-1)
        if x.size != self._n or not np.all(np.isfinite(x)):
            raise SDREDimensionError(
                f"{self.name}: x must be {self._n} finite numbers; received "
                f"{x.tolist()}")
        with self._lock:
            self._direct = True
            entry = self._law_at(t, x, self._model_params_with(params))
            self.log.note_evaluation(t, entry.index, direct=True)
        law = entry.law
        return law.K.copy(), None if law.G is None else law.G.copy()

    def __str__(self):
        out = ct.InputOutputSystem.__str__(self)
        kind = {"regulator": "regulator (Eqs. 44-45)",
                "refgain": "tracker, feedfwd_pattern='refgain' (Eqs. 50-52)",
                "trajgen": "tracker, feedfwd_pattern='trajgen' "
                           "(u = ud - K (x - xd))"}[self.pattern]
        if self._discrete_model:
            timing = "discrete-time model, discrete Riccati equation"
        elif self.dt and self.design == "continuous":
            timing = (f"sampled every {self.dt:g} s; gain from the "
                      "CONTINUOUS Riccati equation of the frozen pair, held "
                      "between samples (the paper's design)")
        elif self.dt:
            timing = (f"sampled every {self.dt:g} s; gain from the discrete "
                      "Riccati equation of the ZOH-discretized frozen pair")
        else:
            timing = "continuous time, continuous Riccati equation"
        lines = [out, f"SDRE {kind} on model {self.model.name!r}",
                 f"  design: {timing}",
                 f"  Q: {_describe(self._Q)}", f"  R: {_describe(self._R)}"]
        if self.tracking:
            H = ("C(x) of the model" if self._H is None and
                 self.pattern == "refgain" else
                 "identity" if self._H is None else _describe(self._H))
            lines.append(f"  H: {H}")
        if self._q:
            lines.append(f"  integral action: {_describe(self._C_int)}"
                         + ("" if self._limits is None else
                            ", with anti-windup"))
        if self._limits is not None:
            lines.append(f"  output saturated at u_limits "
                         f"{self._limits[0].tolist()}, "
                         f"{self._limits[1].tolist()}")
        if self.freeze_at == "xd":
            lines.append("  frozen at the desired state xd")
        lines.append(f"  Riccati method: {self.method!r} (rtol "
                     f"{self.rtol:g}); diagnostics: {self.diagnostics!r}; "
                     f"on failure: {self.policy.name!r}")
        lines.append(f"  Riccati solves so far: {self.nsolves}")
        return "\n".join(lines)


def _describe(W):
    """Shape, and the values when small, of a weight or map."""
    if callable(W):
        return f"callable {getattr(W, '__name__', type(W).__name__)}(x, params)"
    W = np.asarray(W)
    text = f"{W.shape[0]}x{W.shape[1]}"
    if W.size <= 16:
        text += " " + np.array2string(W, precision=4, separator=", ",
                                      suppress_small=True).replace("\n", "")
    elif W.shape[0] == W.shape[1] and \
            np.count_nonzero(W - np.diag(np.diagonal(W))) == 0:
        text += " diagonal " + np.array2string(
            np.diagonal(W), precision=4, separator=", ",
            threshold=20).replace("\n", "")
    return text


def _finite(v):
    """All entries of the vector `v` are finite: NaN and inf propagate to
    ``v.v`` (exact check only if that overflows or is not finite)."""
    return math.isfinite(v.dot(v)) or bool(np.isfinite(v).all())


def _same_params(a, b):
    """True if two parameter dicts are the same object or compare equal."""
    if a is b:
        return True
    try:
        return bool(a == b)
    except (ValueError, TypeError):     # array-valued parameters
        return False


_COMMON = {"dt", "on_failure", "method", "rtol", "warm_start", "diagnostics",
           "cache_size", "outputs", "name", "params", "design", "u_limits"}
_TRACKER = _COMMON | {"integral_action", "freeze_at",
                      "xd_labels", "ud_labels", "ref_labels"}


def _show_options(factory, allowed):
    """Give `factory` (whose options arrive as ``**kwargs``) the signature
    that lists them, with :class:`SDREController`'s defaults and
    annotations, for ``help()``, ``inspect.signature`` and the API pages;
    the call still goes through :func:`_checked_kwargs`."""
    own = inspect.signature(factory)
    init = inspect.signature(SDREController.__init__).parameters
    fixed = [p for p in own.parameters.values()
             if p.kind is not inspect.Parameter.VAR_KEYWORD]
    options = [init[name] for name in init
               if name in allowed and name not in own.parameters]
    factory.__signature__ = own.replace(parameters=fixed + options)
    return factory


def _checked_kwargs(kwargs, allowed):
    unknown = sorted(set(kwargs) - allowed)
    if unknown:
        raise SDREArgumentError(
            f"unknown keyword argument(s) {unknown}; expected any of "
            f"{sorted(allowed)}")
    return kwargs


def sdre_regulator(plant: SDRESystem, Q: Weight, R: Weight, **kwargs: Any
                   ) -> SDREController:
    """SDRE regulator block, Eqs. (44)–(45).

    ``u = -R(x)^{-1} B(x)^T P(x) x`` with ``P(x)`` the stabilizing solution
    of ``P A + A^T P - P B R^{-1} B^T P + Q = 0`` at the current state.

    Parameters
    ----------
    plant : SDRESystem
        The controller's model of the plant (supplies ``A(x)``, ``B(x)``).
        Discrete-time models use the discrete Riccati equation.  A system
        from :func:`sdrectl.discretize` has no SDC form and is refused:
        build on its ``.continuous`` model with ``dt=``.
    Q : array_like, float or callable
        State weight, ``(n, n)`` symmetric positive semidefinite (a scalar
        if ``n = 1``, as :func:`control.lqr` takes it), or ``Q(x, params)``.
    R : array_like, float or callable
        Input weight, ``(m, m)`` symmetric positive definite (a scalar if
        ``m = 1``), or ``R(x, params)``.
    dt : 0 or float, optional
        Timebase of the block.  ``dt > 0`` makes a discrete-time block, to
        be interconnected with a discrete-time (for example
        :func:`sdrectl.discretize`-d) plant; its output is held between
        samples.  Default 0.
    design : {'continuous', 'sampled'}, optional
        With ``dt > 0`` and a continuous model: ``'continuous'`` (default,
        the paper's choice) solves the *continuous* Riccati equation of the
        frozen pair and holds the gain; ``'sampled'`` discretizes the frozen
        pair exactly for the zero-order hold and solves the discrete
        equation (:mod:`sdrectl.laws`).
    on_failure : {'raise', 'hold', 'warn'}, optional
        What to do when the model cannot be evaluated at the state, a weight
        callable returns an invalid weight, the Riccati solve fails, a
        pointwise check fails or the control is not finite
        (:mod:`sdrectl.policy`): ``'raise'`` the error; ``'hold'`` the last
        good gain; ``'warn'``, issue a :class:`RuntimeWarning` and use the
        new solution if there is one, else the last good gain.  Each failure
        is logged, with the ``action`` column reading ``'raised'``,
        ``'held'`` or ``'warned'``.  Default ``'raise'``.
    method : str, optional
        Riccati method passed to :func:`sdrectl.care`; default ``'auto'``.
    rtol : float, optional
        Largest accepted relative Riccati residual; default 1e-8.
    warm_start : bool, optional
        Solve with :class:`sdrectl.riccati.WarmRiccati`: verified Newton
        and chord steps from the previous solution and its closed-loop
        Schur form, with the cold SLICOT solve as the fallback (counted in
        the log's ``fallback`` column).  About 2.5x cheaper per control
        step on the 12-state robot; the result then depends on the history
        at rounding level (at most 5e-10 relative in ``P``, 3e-11 in ``u``
        on the paper's run; the exact-input cache keeps the answers to
        repeated inputs bit-identical).  ``False`` gives the cold SLICOT
        solve, a function of the block's inputs alone.  Default: True for
        a continuous-time design with ``method='auto'`` when the compiled
        kernels are on (numba installed, :data:`sdrectl.riccati.COMPILED`),
        else False.
    diagnostics : bool or {'lean', 'full'}, optional
        Compute and log the pointwise diagnostics at every solve
        (True means ``'lean'``).  Default True.
    u_limits : (lower, upper), optional
        Limits of the inputs (scalars or one per input): the block
        saturates its output to them, and with ``integral_action`` its
        integrators stop while they would push a saturated input further
        (anti-windup by conditional integration).  Default: no limits.
    cache_size : int, optional
        Number of recent states whose solutions are kept; default 8.
    outputs : list of str, optional
        Names of the control outputs; default the plant's input names, so
        that ``ct.interconnect`` connects them by name.  Rename them to put
        a block (a saturation, a summing junction) in between.
    name : str, optional
        Block name; default ``'sdre_regulator'``.
    params : dict, optional
        Parameters of the controller's model, merged over the model's own.
        The model is always evaluated with these, never with the ``params``
        of a simulation: ``ct.interconnect`` merges every subsystem's
        parameters into one dict that overrides each subsystem's own, which
        would silently give the model the plant's parameters (or the plant
        the model's) where names coincide, and undo a deliberate model
        error.  To study another model, build the controller on it.

    Returns
    -------
    SDREController
        Static block with inputs named like the plant's states and outputs
        named like the plant's inputs.

    Raises
    ------
    SDREDimensionError, SDREArgumentError
        On weights of the wrong shape, non-symmetric or indefinite weights,
        or an unknown keyword.

    Examples
    --------
    The scalar system ``xdot = x*x + u`` with ``Q = R = 1`` has the closed
    form ``u = -(x + sqrt(x**2 + 1)) x``:

    >>> import numpy as np, control as ct, sdrectl
    >>> plant = sdrectl.sdresys(lambda x, p: [[x[0]]], lambda x, p: [[1.]],
    ...                         states=['x'], inputs=['u'])
    >>> ctrl = sdrectl.sdre_regulator(plant, Q=1.0, R=1.0)
    >>> loop = ct.interconnect([plant, ctrl], outputs=['x'])
    >>> resp = ct.input_output_response(loop, np.linspace(0, 5, 51),
    ...                                 initial_state=[1.0])
    >>> bool(abs(np.ravel(resp.outputs)[-1]) < 1e-2)
    True
    >>> ctrl.log.summary()['all_stabilizable']
    True
    """
    _checked_kwargs(kwargs, _COMMON)
    return SDREController(plant, Q, R, pattern="regulator", **kwargs)


_show_options(sdre_regulator, _COMMON)


def sdre_tracker(plant: SDRESystem, Q: Weight, R: Weight, H: Optional[Weight] = None, *,
                 feedfwd_pattern: str = "refgain",
                 reference_names: Optional[Sequence[str]] = None, **kwargs: Any
                 ) -> SDREController:
    """SDRE tracker block: ``'refgain'`` (Eqs. 50–52) or ``'trajgen'``.

    ``feedfwd_pattern='refgain'`` (default) is the paper's tracker. With
    the tracked output ``y = H(x) x`` and the reference ``r`` (the paper's
    ``z``):

    * ``P(x)`` solves ``H^T Q H + P A + A^T P - P B R^{-1} B^T P = 0``
      (Eq. (50));
    * ``s = -[(A - B R^{-1} B^T P)^T]^{-1} H^T Q r`` (Eq. (51); the paper
      prints it without the minus sign, which is wrong: the costate
      ``lambda = P x - s`` gives ``sdot = -(A - BK)^T s - H^T Q r``);
    * ``u = -R^{-1} B^T (P x - s)`` (Eq. (52)).

    **This pattern tracks with an offset** wherever holding the reference
    needs a non-zero input: at rest the loop settles where
    ``A(x) x + B(x) u(x, r) = 0``, which is not ``H x = r`` (for a constant
    reference on an LTI plant the offset is
    ``r - H (BK - A)^{-1} B G r``; the paper's robot holding its pose
    against gravity keeps about 1 cm and 2°).  Use
    ``feedfwd_pattern='trajgen'`` with a feasible ``x_d``, ``u_d``, or add
    ``integral_action``, to remove it.

    ``feedfwd_pattern='trajgen'``: ``u = u_d - K(·) (x - x_d)`` with ``K``
    the frozen LQ gain of the weighted error ``H (x - x_d)`` (``H``
    default: the identity, so ``Q`` weighs the state error); the inputs
    are ``xd[i]``, ``ud[i]`` and the states, as in
    :func:`control.create_statefbk_iosystem`.

    Parameters
    ----------
    plant : SDRESystem
        The controller's model of the plant.
    Q : array_like, float or callable
        Weight of the (tracked) output error, ``(p, p)``, or of
        ``[H x; x_I]``, ``(p + q, p + q)``, with ``integral_action`` of
        ``q`` rows; or ``Q(x, params)``.
    R : array_like, float or callable
        Input weight ``(m, m)``, or ``R(x, params)``.
    H : array_like or callable, optional
        Weighted output map, ``(p, n)`` or ``H(x, params)``.  Default: the
        model's output map ``C(x)`` (refgain) or the identity (trajgen).
    feedfwd_pattern : {'refgain', 'trajgen'}, optional
        Default ``'refgain'``.
    integral_action : array_like, shape (q, n), optional
        Integrate ``C (x - x_d)`` (trajgen) or ``C x - r[:q]`` (refgain)
        in ``q`` controller states and solve the SDRE on the augmented
        pair ``[[A, 0], [C, 0]]``, ``[B; 0]`` (:mod:`sdrectl.laws`).
    u_limits : (lower, upper), optional
        As for :func:`sdre_regulator`: the block saturates its output to
        these limits, and its integrators stop while they would push a
        saturated input further (anti-windup by conditional integration).
    freeze_at : {'x', 'xd'}, optional
        ``'trajgen'`` only: freeze ``A, B`` (and the weights) at the
        measured state (default) or at the desired state.  At ``x_d`` the
        gain along a known trajectory is known in advance and independent
        of the measurement noise; at ``x`` it is the SDRE gain of the state
        the plant is actually in, which matters when the two differ much.
    ref_labels, xd_labels, ud_labels : str or list of str, optional
        Input names, as in :func:`control.create_statefbk_iosystem`:
        default ``'r[{i}]'`` (refgain), ``'xd[{i}]'``, ``'ud[{i}]'``
        (trajgen).
    reference_names : list of str, optional
        Alias of ``ref_labels``.
    dt, design, on_failure, method, rtol, warm_start
        As for :func:`sdre_regulator`.
    diagnostics, cache_size, outputs, name, params
        As for :func:`sdre_regulator`.

    Returns
    -------
    SDREController
        Block with inputs ``[r..., states...]`` (refgain) or
        ``[xd..., ud..., states...]`` (trajgen), states the integrators
        (if any), and outputs named like the plant's inputs.

    Examples
    --------
    Hold a pendulum at 90°: the refgain tracker stops short, since holding
    the pendulum there needs a torque; integral action removes the offset.

    >>> import numpy as np, control as ct, sdrectl
    >>> pend = sdrectl.sdresys(
    ...     lambda x, p: [[0, 1], [-np.sinc(x[0] / np.pi), -0.1]],
    ...     lambda x, p: [[0], [1]], states=['theta', 'omega'],
    ...     inputs=['tau'])
    >>> H = [[1.0, 0.0]]
    >>> plain = sdrectl.sdre_tracker(pend, Q=100.0, R=1.0, H=H)
    >>> plain.input_labels
    ['r[0]', 'theta', 'omega']
    >>> pi = sdrectl.sdre_tracker(pend, Q=np.diag([100.0, 100.0]), R=1.0,
    ...                           H=H, integral_action=H)
    >>> t = np.linspace(0, 20, 401)
    >>> for ctrl in (plain, pi):
    ...     loop = ct.interconnect([pend, ctrl], inputs=['r[0]'],
    ...                            outputs=['theta'])
    ...     y = ct.input_output_response(loop, t, np.pi / 2).outputs
    ...     print(f"{np.pi / 2 - np.ravel(y)[-1]:.4f}")
    0.0064
    0.0000
    """
    if reference_names is not None:
        if "ref_labels" in kwargs:
            raise SDREArgumentError(
                "give ref_labels or its alias reference_names, not both")
        kwargs["ref_labels"] = reference_names
    _checked_kwargs(kwargs, _TRACKER)
    if feedfwd_pattern not in PATTERNS:
        raise SDREArgumentError(
            f"feedfwd_pattern must be one of {PATTERNS}; received "
            f"{feedfwd_pattern!r}")
    return SDREController(plant, Q, R, H=H, pattern=feedfwd_pattern,
                          **kwargs)


_show_options(sdre_tracker, _TRACKER)


def _plant_states_are_outputs(plant, states):
    return set(states) <= set(plant.output_labels)


def _indices(value, what, labels):
    """``control_indices`` / ``state_indices`` as a list of positions, as
    :func:`control.create_statefbk_iosystem` reads them: None (all), an
    int ``k`` (the first ``k``, or the last ``-k``), a slice, or a list of
    positions or names."""
    size = len(labels)
    label = f"{what}_indices"
    if value is None:
        return list(range(size))
    if isinstance(value, (int, np.integer)) and not isinstance(value, bool):
        if not 0 < abs(value) <= size:
            raise SDREArgumentError(
                f"{label} must select between 1 and {size} of {labels}; "
                f"received {value!r}")
        return list(range(value)) if value > 0 else \
            list(range(size))[value:]
    if isinstance(value, slice):
        chosen = list(range(size))[value]
    elif isinstance(value, (list, tuple)):
        chosen = []
        for item in value:
            if isinstance(item, str) and item in labels:
                chosen.append(labels.index(item))
            elif (isinstance(item, (int, np.integer))
                  and not isinstance(item, bool) and -size <= item < size):
                chosen.append(int(item) % size)
            else:
                raise SDREArgumentError(
                    f"{label} must name or number entries of {labels}; "
                    f"{item!r} is neither")
    else:
        raise SDREArgumentError(
            f"{label} must be an int, a slice or a list of positions or "
            f"names; received {value!r} ({type(value).__name__})")
    if not chosen or len(set(chosen)) != len(chosen):
        raise SDREArgumentError(
            f"{label} must select distinct entries of {labels}, at least "
            f"one; received {value!r}")
    return chosen


def _controller_model(plant, model, controlled, fed):
    """The controller's model: `model` (default `plant`), driving the
    plant inputs `controlled` from the plant states `fed`, checked to
    be named so that the loop closes."""
    inputs = [plant.input_labels[i] for i in controlled]
    states = [plant.state_labels[i] for i in fed]
    if model is None:
        if len(fed) != plant.nstates:
            raise SDREArgumentError(
                f"state_indices selects {len(fed)} of the plant's "
                f"{plant.nstates} states, but the SDRE gain is solved at the "
                f"state the model is frozen at: give model= an SDRESystem "
                f"of the states {states}")
        model = plant
    if (len(controlled) != model.ninputs
            and list(model.input_labels) == list(plant.input_labels)):
        model = _InputSubsetSystem(model, controlled)
    if (sorted(model.state_labels) != sorted(states)
            or sorted(model.input_labels) != sorted(inputs)):
        raise SDREArgumentError(
            f"model must name its states and inputs like the plant's, so "
            f"that the loop closes by name: the controller's inputs are "
            f"the model's states and its outputs the model's inputs; "
            f"expected states {states} and inputs {inputs}, received model "
            f"{model.name!r} with states {list(model.state_labels)} and "
            f"inputs {list(model.input_labels)}")
    return model


def _outputs_are_states(plant, fed):
    """The plant's outputs named like the states `fed` are those states,
    as far as can be verified (python-control's test)."""
    base = getattr(plant, "continuous", plant)     # a discretized plant
    if isinstance(base, SDRESystem):
        return base._C_fun is None and not base._overrides("sdc_C")
    if isinstance(base, ct.StateSpace):
        rows = [list(base.output_labels).index(base.state_labels[i])
                for i in fed]
        return bool(np.all(base.C[np.ix_(rows, fed)] == np.eye(len(fed)))
                    and np.all(base.D[rows, :] == 0))
    return getattr(base, "outfcn", None) is None


def _warn_unverified_state_outputs(plant, fed):
    """Warn, as python-control does, where the outputs named like the
    states are computed by an output map (so may not be the states)."""
    if not _outputs_are_states(plant, fed):
        warnings.warn("cannot verify system output is system state: the "
                      f"plant {plant.name!r} computes its outputs with an "
                      "output map, and the controller reads the outputs "
                      "named like its states as the states", UserWarning,
                      stacklevel=3)


def _check_integrator(integrator, substeps):
    from .discretize import check_integrator

    check_integrator(integrator, substeps, label="integrator")


def _controller_for(model, Q, R, H, feedfwd_pattern, integral_action,
                    tracking, dt, kwargs):
    """The regulator or tracker block of :func:`create_sdre_iosystem`."""
    if feedfwd_pattern is None:
        tracking = (H is not None or integral_action is not None) \
            if tracking is None else tracking
        feedfwd_pattern = "refgain" if tracking else None
    if feedfwd_pattern is None:
        if H is not None:
            raise SDREArgumentError("H is only meaningful for a tracker")
        return sdre_regulator(model, Q, R, dt=dt, **kwargs)
    return sdre_tracker(model, Q, R, H=H, feedfwd_pattern=feedfwd_pattern,
                        integral_action=integral_action, dt=dt, **kwargs)


def _reference_inputs(ctrl):
    """The controller's exogenous inputs: all but its state inputs."""
    return list(ctrl.input_labels[:ctrl.ninputs - ctrl.model.nstates])


def _refuse_plant_names_as_desired_states(ctrl, plant):
    """``xd_labels`` (or ``ref_labels``) equal to plant signals would be
    joined to them by name: the loop would track itself."""
    taken = (set(plant.output_labels) | set(plant.input_labels)
             | set(plant.state_labels))
    clash = [s for s in _reference_inputs(ctrl) if s in taken]
    if clash:
        raise SDREArgumentError(
            f"the controller's reference inputs {clash} are named like "
            f"signals of the plant {plant.name!r}, so the loop would join "
            f"them to the plant instead of leaving them as inputs: choose "
            f"other xd_labels, ud_labels or ref_labels")


def create_sdre_iosystem(plant: SDRESystem, Q: Weight, R: Weight, *,
                         H: Optional[Weight] = None, model: Optional[SDRESystem] = None,
                         feedfwd_pattern: Optional[str] = None,
                         integral_action: Optional[ArrayLike] = None,
                         tracking: Optional[bool] = None, dt: float = 0,
                         integrator: str = "rk4", substeps: int = 1,
                         control_indices: Any = None,
                         state_indices: Any = None,
                         estimator: Optional[ct.InputOutputSystem] = None,
                         **kwargs: Any
                         ) -> tuple[SDREController, ct.InterconnectedSystem]:
    """Build an SDRE controller and its closed loop with the plant.

    In the spirit of :func:`control.create_statefbk_iosystem`: returns
    ``(ctrl, clsys)`` for every pattern, with the closed loop's inputs the
    controller's exogenous inputs (``xd``, ``ud`` for ``'trajgen'``, the
    references ``r`` for ``'refgain'``, none for a regulator), followed by
    the plant inputs the controller does not drive (``control_indices``),
    and its outputs the plant's outputs followed by the control inputs.

    Parameters
    ----------
    plant : SDRESystem
        The simulated plant.  Its outputs must include its states, named
        like them (the controller's state inputs connect to them by name);
        track another output with ``H``.  Where the plant computes those
        outputs with ``C(x)``, a :class:`UserWarning` says so ("cannot
        verify system output is system state"), as python-control warns.
    Q, R : array_like, float or callable
        Weights, as for :func:`sdre_regulator` / :func:`sdre_tracker`.
    H : array_like or callable, optional
        Weighted output map.
    model : SDRESystem, optional
        The controller's model; default `plant` (no model error).  Its
        states and inputs must be named like the plant states and inputs
        the controller reads and drives.
    feedfwd_pattern : {'refgain', 'trajgen'}, optional
        Build a tracker with this pattern.  Default: a regulator, or
        ``'refgain'`` when `H` is given or ``tracking=True``.
    integral_action : array_like, optional
        As for :func:`sdre_tracker`.
    tracking : bool, optional
        Legacy switch: True builds a ``'refgain'`` tracker.
    dt : float, optional
        If positive, the controller is a discrete-time block held between
        samples and a continuous `plant` is discretized with
        :func:`sdrectl.discretize` (`integrator`, `substeps`).
    integrator : {'euler', 'heun', 'rk4'}, optional
        Integrator of that discretization; default ``'rk4'``.
    substeps : int, optional
        Integrator steps per sample; default 1.
    control_indices : int, slice or list of int or str, optional
        The plant inputs the controller drives, as for
        :func:`control.create_statefbk_iosystem`: an int ``k`` (the first
        ``k``), a slice, or a list of positions or names.  The model is
        solved with those columns of ``B(x)``; the others (disturbances)
        stay inputs of the closed loop.  Default: all.
    state_indices : int, slice or list of int or str, optional
        The plant states the controller reads, likewise.  An SDRE gain is
        solved at the model's state, so a subset needs a `model` of those
        states.  Default: all.
    estimator : I/O system, optional
        Feed the controller the estimator's outputs in place of the
        plant's states, as :func:`control.create_statefbk_iosystem` does
        (:func:`sdrectl.sdre_estimator`, or
        :func:`control.create_estimator_iosystem`'s block).  Its inputs
        connect by name to the plant's outputs and the controls; the plant
        then need not output its states.  The closed loop's states are
        the plant's, the estimator's, then the integrators
        (:func:`sdrectl.estimator.closed_loop_with_estimator`).
    **kwargs
        Passed to the controller factory (``design``, ``u_limits``,
        ``xd_labels``, ...).

    Returns
    -------
    ctrl : SDREController
        The controller block.
    clsys : control.InterconnectedSystem
        The closed loop, joined by :func:`sdrectl.interconnect` (the system
        ``ct.interconnect`` builds, evaluating each block about once per
        point of a simulation).

    Raises
    ------
    SDREArgumentError
        If the plant does not output its states and no `estimator` is
        given (as :func:`control.create_statefbk_iosystem` raises), if
        `model` is not named like the plant, if the estimator's timebase
        or signal names do not fit the plant, or on a bad option.

    Examples
    --------
    >>> import numpy as np, control as ct, sdrectl
    >>> plant = sdrectl.sdresys(lambda x, p: [[x[0]]], lambda x, p: [[1.]],
    ...                         states=['x'], inputs=['u'])
    >>> ctrl, clsys = sdrectl.create_sdre_iosystem(plant, 1.0, 1.0)
    >>> clsys.output_labels
    ['x', 'u']
    >>> ctrl, clsys = sdrectl.create_sdre_iosystem(
    ...     plant, 1.0, 1.0, feedfwd_pattern='trajgen')
    >>> clsys.input_labels
    ['xd[0]', 'ud[0]']

    A disturbance input the controller does not drive stays an input:

    >>> disturbed = sdrectl.sdresys(lambda x, p: [[x[0]]],
    ...                             lambda x, p: [[1., 1.]],
    ...                             states=['x'], inputs=['u', 'd'])
    >>> ctrl, clsys = sdrectl.create_sdre_iosystem(disturbed, 1.0, 1.0,
    ...                                            control_indices=['u'])
    >>> clsys.input_labels, clsys.output_labels
    (['d'], ['x', 'u'])
    """
    from .discretize import discretize

    controlled = _indices(control_indices, "control",
                          list(plant.input_labels))
    fed = _indices(state_indices, "state", list(plant.state_labels))
    if dt and not ct.isdtime(plant, strict=True):
        _check_integrator(integrator, substeps)
    fed_states = [plant.state_labels[i] for i in fed]
    if estimator is None and not _plant_states_are_outputs(plant, fed_states):
        raise SDREArgumentError(
            f"system output must include the full state: the controller's "
            f"state inputs {fed_states} connect by name to "
            f"the plant's outputs, which are {list(plant.output_labels)}; "
            "simulate a plant whose outputs are its states (an SDRESystem "
            "without C) and track other outputs with H")
    if estimator is None:
        _warn_unverified_state_outputs(plant, fed)
    model = _controller_model(plant, model, controlled, fed)
    ctrl = _controller_for(model, Q, R, H, feedfwd_pattern, integral_action,
                           tracking, dt, kwargs)
    _refuse_plant_names_as_desired_states(ctrl, plant)
    sim_plant = plant
    if dt and not ct.isdtime(plant, strict=True):
        sim_plant = discretize(plant, dt, method=integrator,
                               substeps=substeps)
    if estimator is not None:
        return ctrl, closed_loop_with_estimator(
            sim_plant, ctrl, estimator, model.nstates,
            name=f"{plant.name}_{ctrl.name}")
    driven = set(ctrl.output_labels)
    exogenous = _reference_inputs(ctrl)
    exogenous += [s for s in sim_plant.input_labels if s not in driven]
    clsys = interconnect(
        [sim_plant, ctrl], inputs=exogenous or None,
        outputs=list(sim_plant.output_labels) + list(ctrl.output_labels),
        name=f"{plant.name}_{ctrl.name}")
    return ctrl, clsys
