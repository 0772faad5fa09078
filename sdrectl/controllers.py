"""SDRE regulator and tracker as python-control I/O blocks.

Both controllers are static (memoryless) :class:`control.NonlinearIOSystem`
blocks.  Their inputs are the plant's state signals, named like the plant's
states, plus the reference ``z[i]`` for the tracker; their outputs are named
like the plant's inputs.  ``ct.interconnect([plant, ctrl], ...)`` therefore
connects them by name with no connection list.

At every state the block sees, it freezes the SDC model ``A(x), B(x)``,
solves the algebraic Riccati equation, evaluates the pointwise diagnostics
(:mod:`sdrectl.diagnostics`) and appends them to :attr:`SDREController.log`.

Notes on python-control's interconnect
--------------------------------------
``InterconnectedSystem`` resolves the static signals by fixed-point
iteration, so it calls a controller's output function several times per
right-hand-side evaluation and declares an *algebraic loop* unless two
consecutive passes are bit-identical.  Its first pass always sees zeros on
the inputs that come from other blocks.  The controllers therefore

* keep a small cache of solutions keyed on the exact bytes of the input
  (and the parameter dictionary in force), so repeated evaluations at the
  same ``(t, x, z)`` return the identical array without solving again;
* answer the regulator at exactly ``x = 0`` with ``u = 0`` (Eq. (44)) without a
  solve;
* return zeros, without logging, when the first pass puts an all-zero state
  into a model whose SDC is not defined there (a robot at all joint angles
  zero).  The next pass discards them.  (Not NaN: interconnect multiplies
  the outputs by its connection matrix, and ``0 * nan`` would poison every
  signal.)  :meth:`SDREController.control` at such a state still raises.

Static blocks placed *between* the plant's states and the controller (a
summing junction that adds measurement noise, say) are resolved in the same
iteration, so the controller is also evaluated on half-propagated inputs
such as ``0 + noise`` and solves, and logs, at states the plant never
visited.  Fold such blocks into the simulated plant instead (a system whose
outputs are ``x + n``); tutorial 02 shows both.
"""

import logging
import warnings
from collections import OrderedDict

import numpy as np
import control as ct

from .diagnostics import (DiagnosticsLog, PointwiseDiagnostics, log_record,
                          pointwise_diagnostics)
from .exceptions import (AssemblyError, RiccatiError, SDCDomainError,
                         SDREArgumentError, SDREDimensionError,
                         SingularConfigurationError)
from .riccati import _METHODS as RICCATI_METHODS, care, dare, validate_weights
from .system import SDRESystem

__all__ = ["SDREController", "sdre_regulator", "sdre_tracker",
           "create_sdre_iosystem"]

logger = logging.getLogger("sdrectl")

_POLICIES = ("raise", "hold", "warn")
_MODEL_FAILURES = (SDCDomainError, AssemblyError, SingularConfigurationError)


def _unavailable_diagnostics(discrete):
    """Record for a state at which not even ``A(x), B(x)`` could be formed."""
    nan = float("nan")
    return PointwiseDiagnostics(
        controllable=False, pbh_controllable=False, controllable_dim=-1,
        pbh_controllability_margin=nan, naive_rank=-1, stabilizable=False,
        stabilizability_margin=nan, detectable=False,
        detectability_margin=nan, riccati_residual=nan, min_damping=nan,
        max_cl_real=nan, ok=False, discrete=discrete)


class _Solution:
    """Frozen-state solution reused for every reference at the same state."""

    __slots__ = ("P", "K", "gain_z")

    def __init__(self, P, K, gain_z):
        self.P, self.K, self.gain_z = P, K, gain_z


class SDREController(ct.NonlinearIOSystem):
    """Static SDRE state-feedback block (regulator or tracker).

    Use the factories :func:`sdre_regulator` and :func:`sdre_tracker`,
    which document the parameters.  The attributes below are available
    after a simulation.

    Attributes
    ----------
    model : SDRESystem
        The SDC model the controller solves with (it may differ from the
        simulated plant, as in the paper's model-error case).
    log : DiagnosticsLog
        One time-stamped record per Riccati solve: ``t``, ``x`` and every
        pointwise diagnostic.  Clear it with :meth:`reset`.
    nsolves : int
        Number of Riccati equations solved since the last :meth:`reset`.
    nevals : int
        Number of output evaluations (cache hits included).
    nskipped : int
        Evaluations answered with zeros because interconnect's first
        fixed-point pass fed an all-zero state into a model whose SDC is not
        defined there (see the module notes).
    """

    def __init__(self, model, Q, R, *, H=None, tracking=False, dt=0,
                 on_failure="raise", method="auto", rtol=1e-8,
                 warm_start=False, diagnostics=True, cache_size=8,
                 reference_names=None, outputs=None, name=None, params=None):
        if not isinstance(model, SDRESystem):
            raise SDREArgumentError(
                "the controller model must be an sdrectl.SDRESystem (it "
                f"supplies A(x) and B(x)); received {type(model).__name__}")
        if on_failure not in _POLICIES:
            raise SDREArgumentError(
                f"on_failure must be one of {_POLICIES}; received "
                f"{on_failure!r}")
        if method not in RICCATI_METHODS:
            raise SDREArgumentError(
                f"method must be one of {RICCATI_METHODS}; received "
                f"{method!r}")
        if not isinstance(cache_size, (int, np.integer)) or cache_size < 1:
            raise SDREArgumentError(
                f"cache_size must be a positive int; received {cache_size!r}")
        self.model = model
        self.tracking = bool(tracking)
        self.on_failure = on_failure
        self.method = method
        self.rtol = float(rtol)
        self.warm_start = bool(warm_start)
        self.diagnostics = bool(diagnostics)
        self._cache_size = int(cache_size)
        self._discrete_model = ct.isdtime(model, strict=True)

        n, m = model.nstates, model.ninputs
        self._H = self._output_map(H, model)
        p = self._tracked_size(model, Q, reference_names)
        self._Q = self._weight(Q, "Q", p)
        self._R = self._weight(R, "R", m)
        if not callable(self._Q) and not callable(self._R):
            self._Q, self._R = validate_weights(self._Q, self._R, p, m)

        inputs = list(model.state_labels)
        if self.tracking:
            refs = reference_names or [f"z[{i}]" for i in range(p)]
            if len(refs) != p:
                raise SDREDimensionError(
                    f"reference_names must name {p} references (one per "
                    f"row of H); received {len(refs)}")
            inputs += list(refs)
        elif reference_names is not None:
            raise SDREArgumentError(
                "reference_names is only meaningful for a tracker")
        if name is None:
            name = ("sdre_tracker" if self.tracking else "sdre_regulator")
        if outputs is None:
            outputs = list(model.input_labels)
        elif len(outputs) != m:
            raise SDREDimensionError(
                f"outputs must name the model's {m} inputs; received "
                f"{len(outputs)} names")
        # The model's parameters live here, not in the block's ``params``:
        # ct.interconnect merges every subsystem's params into one dict that
        # overrides each subsystem's own, so a model sharing parameter names
        # with the plant would silently become the plant (or the plant the
        # model) and a deliberate model error would vanish.
        self._model_params = dict(model.params)
        if params:
            self._model_params.update(params)
        super().__init__(
            None, self._control, inputs=inputs,
            outputs=list(outputs), dt=dt, name=name)
        self._n, self._m = n, m
        self.log = DiagnosticsLog()
        self.reset()

    # --- construction helpers ---------------------------------------------
    def _output_map(self, H, model):
        if H is None:
            return None
        if callable(H):
            return H
        H = np.asarray(H, dtype=float)
        if H.ndim != 2 or H.shape[1] != model.nstates:
            raise SDREDimensionError(
                f"H must be a (p, {model.nstates}) array or a callable "
                f"H(x, params); received shape {H.shape}")
        return H

    def _tracked_size(self, model, Q, reference_names):
        """Number of weighted signals: states (regulator) or rows of H."""
        if not self.tracking:
            return model.nstates
        if self._H is None:
            return model.noutputs
        if not callable(self._H):
            return self._H.shape[0]
        if not callable(Q):
            return np.shape(Q)[0] if np.ndim(Q) == 2 else 0
        if reference_names is None:
            raise SDREArgumentError(
                "with callables for both H and Q the number of tracked "
                "outputs is unknown; pass reference_names")
        return len(reference_names)

    def _weight(self, W, label, size):
        if callable(W):
            return W
        W = np.asarray(W, dtype=float)
        if W.shape != (size, size):
            raise SDREDimensionError(
                f"{label} must be a ({size}, {size}) array or a callable "
                f"{label}(x, params); received shape {W.shape}")
        return W

    # --- bookkeeping --------------------------------------------------------
    def reset(self):
        """Clear the diagnostics log, the solution cache and the counters."""
        self.log.clear()
        self._solutions = OrderedDict()
        self._outputs = OrderedDict()
        self._params_in_cache = None
        self._last_good = None
        self._undefined_at_zero = False
        self.nsolves = 0
        self.nevals = 0
        self.nskipped = 0

    def _remember(self, cache, key, value):
        cache[key] = value
        if len(cache) > self._cache_size:
            cache.popitem(last=False)

    # --- the control law ----------------------------------------------------
    def _frozen_weights(self, x, params):
        Q = self._Q(x, params) if callable(self._Q) else self._Q
        R = self._R(x, params) if callable(self._R) else self._R
        if self._H is None:
            H = self.model.sdc_C(x, params) if self.tracking else None
        else:
            H = self._H(x, params) if callable(self._H) else self._H
        if callable(self._Q) or callable(self._R) or callable(self._H):
            p = np.shape(Q)[0] if np.ndim(Q) == 2 else -1
            if H is not None:
                H = np.asarray(H, dtype=float)
                if H.shape != (p, self._n):
                    raise SDREDimensionError(
                        f"H(x) must have shape ({p}, {self._n}) to match Q; "
                        f"received {H.shape}")
            Q, R = validate_weights(Q, R, p, self._m)
        Qx = Q if H is None else H.T @ Q @ H
        return Q, R, H, Qx

    def _solve(self, t, x, params):
        """Solve the frozen Riccati equation at `x` (Eqs. (45) and (50))."""
        try:
            A, B, _ = self.model._evaluate(x, params, need_C=False)
        except _MODEL_FAILURES as exc:
            if not x.any():
                raise           # interconnect's first pass: _evaluate_law
            return self._fail(t, x, type(exc).__name__, str(exc), None, exc)
        Q, R, H, Qx = self._frozen_weights(x, params)
        X0 = None
        if self.warm_start and self._last_good is not None:
            X0 = self._last_good.P
        solver = dare if self._discrete_model else care
        try:
            sol = solver(A, B, Qx, R, method=self.method, X0=X0,
                         rtol=self.rtol)
        except RiccatiError as exc:
            diag = self._diagnose(A, B, Qx, R, None)
            return self._fail(t, x, exc.cause, str(exc), diag, exc)
        self.nsolves += 1
        Acl = A - B @ sol.K
        solution = _Solution(sol.X, sol.K,
                             self._reference_gain(A, B, R, sol, Acl, H, Q))
        diag = self._diagnose(A, B, Qx, R, sol) if self.diagnostics else None
        if diag is not None and not diag.ok:
            return self._fail(t, x, "pointwise_check",
                              "; ".join(diag.failed_checks()), diag, None,
                              candidate=solution, method=sol.method)
        if diag is not None:
            self._append(t, x, diag, "solved", sol.method, "")
        self._last_good = solution
        return solution

    def _diagnose(self, A, B, Qx, R, sol):
        """Pointwise diagnostics of one frozen state (sol may be None)."""
        figures = {} if sol is None else dict(
            X=sol.X, cl_eigs=sol.eigenvalues, residual=sol.residual)
        return pointwise_diagnostics(A, B, Qx, R=R, residual_tol=self.rtol,
                                     discrete=self._discrete_model, **figures)

    def _append(self, t, x, diag, action, method, cause):
        """Log one record: the table, and the ``sdrectl`` logger."""
        if diag is None:
            diag = _unavailable_diagnostics(self._discrete_model)
        self.log.append(t, x, diag, nsolves=self.nsolves, action=action,
                        method=method, cause=cause)
        log_record(logger, t, diag)

    def _reference_gain(self, A, B, R, sol, Acl, H, Q):
        """Matrix ``G`` with ``u = -K x + G z`` (Eqs. (51)–(52)).

        Continuous time, from the costate ``lambda = P x - s`` of the LQ
        tracking problem: ``sdot = -(A - B K)^T s - H^T Q z``, whose steady
        state is ``s = -[(A - B K)^T]^{-1} H^T Q z``.  Eq. (51) of the paper
        prints this without the minus sign; with the printed sign the
        reference pushes the plant away from ``z`` (see
        ``tests/test_controllers.py::test_tracker_sign_matches_hamiltonian``).
        Then ``u = -R^{-1} B^T (P x - s)``.  In discrete time the steady
        state of ``v = (A - B K)^T v + H^T Q z`` gives
        ``u = -K x + (R + B^T P B)^{-1} B^T v``.
        """
        if not self.tracking:
            return None
        HtQ = H.T @ Q
        if self._discrete_model:
            s = np.linalg.solve(np.eye(self._n) - Acl.T, HtQ)
            return np.linalg.solve(R + B.T @ sol.X @ B, B.T @ s)
        s = -np.linalg.solve(Acl.T, HtQ)
        return np.linalg.solve(R, B.T @ s)

    def _fail(self, t, x, cause, reason, diag, exc, candidate=None,
              method="failed"):
        """Apply the ``on_failure`` policy and log what it did.

        The ``action`` column of the log reads ``'raised'``, ``'held'``
        (the last good gain is reused) or ``'warned'`` (the new, failed
        solution is used after a warning).
        """
        if self.on_failure == "raise" or (candidate is None
                                          and self._last_good is None):
            action = "raised"
        elif self._last_good is not None and (self.on_failure == "hold"
                                              or candidate is None):
            action = "held"
        else:
            action = "warned"
        message = (f"{self.name}: {cause} at t={t:.6g}: {reason} "
                   f"-> {action}")
        self._append(t, x, diag, action, method, cause)
        logger.warning(message)
        if action == "raised":
            if exc is not None and not isinstance(exc, RiccatiError):
                raise exc                 # keep the model's own error type
            details = {} if exc is None else dict(exc.details)
            details.update(t=t, x=x.tolist())
            raise RiccatiError(message, cause=cause, details=details) \
                from exc
        if self.on_failure == "warn":
            warnings.warn(message, RuntimeWarning, stacklevel=2)
        if action == "warned":
            self._last_good = candidate
            return candidate
        return self._last_good

    def _sync_cache(self, params):
        """Drop cached solutions when the parameters in force change."""
        if not _same_params(params, self._params_in_cache):
            self._solutions.clear()
            self._outputs.clear()
            self._undefined_at_zero = False
        self._params_in_cache = params

    def _solution_at(self, t, x, params):
        self._sync_cache(params)
        key = x.tobytes()
        sol = self._solutions.get(key)
        if sol is None:
            sol = self._solve(t, x, params)
            self._remember(self._solutions, key, sol)
        else:
            self._solutions.move_to_end(key)
        return sol

    def _model_params_with(self, params):
        """The model's parameters, with a user's explicit overrides."""
        if not params:
            return self._model_params
        return {**self._model_params, **params}

    def _control(self, t, _state, inputs, _params):
        """Output function ``(t, x, u, params)`` of the block.

        The ``params`` python-control passes are ignored: the model is
        evaluated with its own parameters (see :func:`sdre_regulator`).
        """
        return self._cached_law(t, inputs, self._model_params)

    def _cached_law(self, t, inputs, params):
        """The control for these exact inputs, from the cache if seen."""
        self.nevals += 1
        inputs = np.asarray(inputs, dtype=float).reshape(-1)
        if inputs.shape != (self.ninputs,):
            raise SDREDimensionError(
                f"{self.name} expects {self.ninputs} inputs ({self._n} states"
                + (f" and {self.ninputs - self._n} references)"
                   if self.tracking else ")")
                + f"; received {inputs.size}")
        self._sync_cache(params)
        key = inputs.tobytes()
        u = self._outputs.get(key)
        if u is not None:
            self._outputs.move_to_end(key)
            return u
        u = self._evaluate_law(t, inputs, params)
        self._remember(self._outputs, key, u)
        return u

    def _evaluate_law(self, t, inputs, params):
        x, z = inputs[:self._n], inputs[self._n:]
        if not np.all(np.isfinite(inputs)):
            bad = [self.input_labels[i]
                   for i in np.flatnonzero(~np.isfinite(inputs))]
            raise SDREArgumentError(
                f"{self.name}: inputs must be finite; {bad} are not "
                f"(t={t:.6g})")
        if not x.any():
            if not self.tracking:
                return np.zeros(self._m)          # Eq. (44) at x = 0
            if self._undefined_at_zero:
                self.nskipped += 1
                return np.zeros(self._m)
            try:
                sol = self._solution_at(t, x, params)
            except _MODEL_FAILURES:
                self._undefined_at_zero = True    # interconnect's first pass
                self.nskipped += 1
                return np.zeros(self._m)
        else:
            sol = self._solution_at(t, x, params)
        u = -sol.K @ x
        if self.tracking:
            u = u + sol.gain_z @ z
        return u

    # --- user-facing evaluation -----------------------------------------------
    def control(self, x, z=None, t=0.0, params=None):
        """Evaluate the control law ``u(x, z)`` outside a simulation.

        Parameters
        ----------
        x : array_like
            Plant state, length ``model.nstates``.
        z : array_like, optional
            Reference (tracker only), one entry per tracked output.
        t : float, optional
            Time stamp for the diagnostics log.
        params : dict, optional
            Parameters of the controller's model for this call, merged over
            its own.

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
        x = np.asarray(x, dtype=float).reshape(-1)
        if x.size != self._n:
            raise SDREDimensionError(
                f"{self.name}: x must have {self._n} entries; received "
                f"{x.size}")
        if self.tracking:
            if z is None:
                raise SDREArgumentError(
                    f"{self.name}: a tracker needs the reference z")
            z = np.asarray(z, dtype=float).reshape(-1)
            if z.size != self.ninputs - self._n:
                raise SDREDimensionError(
                    f"{self.name}: the reference z must have "
                    f"{self.ninputs - self._n} entries; received {z.size}")
        elif z is not None:
            raise SDREArgumentError(
                f"{self.name}: a regulator takes no reference z")
        inputs = x if z is None else np.concatenate([x, z])
        params = self._model_params_with(params)
        if self.tracking and not x.any() and np.all(np.isfinite(x)):
            # Not interconnect's first pass: an undefined SDC must raise.
            self._solution_at(t, x, params)
        return self._cached_law(t, inputs, params).copy()

    def frozen_gains(self, x, t=0.0, params=None):
        """Gains of the frozen control law ``u = -K x + G z`` at state `x`.

        The SDRE law is linear in ``x`` and ``z`` once ``A(x)``, ``B(x)``
        are frozen: ``K = R^{-1} B^T P`` (Eq. (44)) and, for a tracker,
        ``G = -R^{-1} B^T [(A - B K)^T]^{-1} H^T Q`` (Eqs. (51)–(52)).
        Useful to analyse the loop, e.g. its steady-state offset.  The
        solve is cached and logged like any other evaluation.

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
        K : ndarray, shape (m, n)
        G : ndarray, shape (m, p), or None for a regulator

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
        sol = self._solution_at(t, x, self._model_params_with(params))
        G = None if sol.gain_z is None else sol.gain_z.copy()
        return sol.K.copy(), G

    def __str__(self):
        kind = "tracker" if self.tracking else "regulator"
        out = ct.InputOutputSystem.__str__(self)
        return (out + f"\nSDRE {kind} on model {self.model.name!r}; "
                f"policy on failure: {self.on_failure!r}; "
                f"Riccati solves so far: {self.nsolves}")


def _same_params(a, b):
    """True if two parameter dicts are the same object or compare equal."""
    if a is b:
        return True
    try:
        return bool(a == b)
    except (ValueError, TypeError):     # array-valued parameters
        return False


def _common_kwargs(kwargs):
    allowed = {"dt", "on_failure", "method", "rtol", "warm_start",
               "diagnostics", "cache_size", "outputs", "name", "params"}
    unknown = sorted(set(kwargs) - allowed)
    if unknown:
        raise SDREArgumentError(
            f"unknown keyword argument(s) {unknown}; expected any of "
            f"{sorted(allowed)}")
    return kwargs


def sdre_regulator(plant, Q, R, **kwargs):
    """SDRE regulator block, Eqs. (44)–(45).

    ``u = -R(x)^{-1} B(x)^T P(x) x`` with ``P(x)`` the stabilizing solution
    of ``P A + A^T P - P B R^{-1} B^T P + Q = 0`` at the current state.

    Parameters
    ----------
    plant : SDRESystem
        The controller's model of the plant (supplies ``A(x)``, ``B(x)``).
        Discrete-time models use the discrete Riccati equation.
    Q : array_like or callable
        State weight, ``(n, n)``, symmetric positive semidefinite, or a
        callable ``Q(x, params)``.
    R : array_like or callable
        Input weight, ``(m, m)``, symmetric positive definite, or a callable
        ``R(x, params)``.
    dt : 0 or float, optional
        Timebase of the block.  ``dt > 0`` makes a discrete-time static
        block, to be interconnected with a discrete-time (for example
        :func:`sdrectl.discretize`-d) plant; the gain is then held between
        samples, as in the paper's simulations.  Default 0.
    on_failure : {'raise', 'hold', 'warn'}, optional
        What to do when the model cannot be evaluated at the state
        (:class:`SingularConfigurationError`, :class:`AssemblyError`,
        :class:`SDCDomainError`), the Riccati solve fails, or a pointwise
        check fails: ``'raise'`` the error; ``'hold'`` the last good gain;
        ``'warn'``, issue a :class:`RuntimeWarning` and use the new solution
        if there is one, else the last good gain.  Each failure is logged,
        with the ``action`` column reading ``'raised'``, ``'held'`` or
        ``'warned'``.  Default ``'raise'``.
    method : str, optional
        Riccati method passed to :func:`sdrectl.care`; default ``'auto'``.
    rtol : float, optional
        Largest accepted relative Riccati residual; default 1e-8.
    warm_start : bool, optional
        Warm-start each solve from the previous solution (faster, but the
        result then depends on the history at rounding level).  Default
        False.
    diagnostics : bool, optional
        Compute and log the pointwise diagnostics at every solve.  Default
        True.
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
    >>> ctrl = sdrectl.sdre_regulator(plant, Q=[[1.]], R=[[1.]])
    >>> loop = ct.interconnect([plant, ctrl], outputs=['x'])
    >>> resp = ct.input_output_response(loop, np.linspace(0, 5, 51),
    ...                                 initial_state=[1.0])
    >>> bool(abs(np.ravel(resp.outputs)[-1]) < 1e-2)
    True
    >>> ctrl.log.summary()['all_stabilizable']
    True
    """
    return SDREController(plant, Q, R, tracking=False,
                          **_common_kwargs(kwargs))


def sdre_tracker(plant, Q, R, H=None, *, reference_names=None, **kwargs):
    """SDRE tracker block, Eqs. (50)–(52), with the sign of Eq. (51) corrected.

    With the tracked output ``y = H(x) x`` and the reference ``z``:

    * ``P(x)`` solves ``H^T Q H + P A + A^T P - P B R^{-1} B^T P = 0``
      (Eq. (50));
    * ``s = -[(A - B R^{-1} B^T P)^T]^{-1} H^T Q z`` (Eq. (51); the paper
      prints it without the minus sign, which is wrong: the costate
      ``lambda = P x - s`` gives ``sdot = -(A - BK)^T s - H^T Q z``);
    * ``u = -R^{-1} B^T (P x - s)`` (Eq. (52)).

    Parameters
    ----------
    plant : SDRESystem
        The controller's model of the plant.
    Q : array_like or callable
        Output-error weight ``(p, p)``, or ``Q(x, params)``.
    R : array_like or callable
        Input weight ``(m, m)``, or ``R(x, params)``.
    H : array_like or callable, optional
        Tracked-output map, ``(p, n)`` or ``H(x, params)``.  Default: the
        model's output map ``C(x)``.
    reference_names : list of str, optional
        Names of the reference inputs; default ``z[0] ... z[p-1]``.
    **kwargs
        ``dt``, ``on_failure``, ``method``, ``rtol``, ``warm_start``,
        ``diagnostics``, ``cache_size``, ``outputs``, ``name``, ``params``:
        as for
        :func:`sdre_regulator`.

    Returns
    -------
    SDREController
        Static block with inputs ``[plant states..., z[0], ...]`` and
        outputs named like the plant's inputs.

    Examples
    --------
    Track a constant reference on a scalar plant:

    >>> import numpy as np, control as ct, sdrectl
    >>> plant = sdrectl.sdresys(lambda x, p: [[-1 - x[0]**2]],
    ...                         lambda x, p: [[1.]], states=['x'], inputs=['u'])
    >>> ctrl = sdrectl.sdre_tracker(plant, Q=[[100.]], R=[[1.]])
    >>> ctrl.input_labels
    ['x', 'z[0]']
    >>> loop = ct.interconnect([plant, ctrl], inputs=['z[0]'], outputs=['x'])
    >>> resp = ct.input_output_response(loop, np.linspace(0, 5, 51), 0.5)
    >>> bool(abs(np.ravel(resp.outputs)[-1] - 0.5) < 0.05)
    True
    """
    return SDREController(plant, Q, R, H=H, tracking=True,
                          reference_names=reference_names,
                          **_common_kwargs(kwargs))


def create_sdre_iosystem(plant, Q, R, *, H=None, model=None, tracking=None,
                         dt=0, integrator="rk4", substeps=1, **kwargs):
    """Build an SDRE controller and its closed loop with the plant.

    In the spirit of :func:`control.create_statefbk_iosystem`.

    Parameters
    ----------
    plant : SDRESystem
        The simulated plant.
    Q, R : array_like or callable
        Weights, as for :func:`sdre_regulator` / :func:`sdre_tracker`.
    H : array_like or callable, optional
        Tracked-output map; giving it makes a tracker.
    model : SDRESystem, optional
        The controller's model; default `plant` (no model error).
    tracking : bool, optional
        Build a tracker (default: True when `H` is given).
    dt : float, optional
        If positive, the controller is a discrete-time block held between
        samples and a continuous `plant` is discretized with
        :func:`sdrectl.discretize` (`integrator`, `substeps`).
    **kwargs
        Passed to the controller factory.

    Returns
    -------
    ctrl : SDREController
        The controller block.
    clsys : control.InterconnectedSystem
        Closed loop with inputs the references (tracker) or none, and
        outputs the plant outputs followed by the control inputs.

    Examples
    --------
    >>> import numpy as np, control as ct, sdrectl
    >>> plant = sdrectl.sdresys(lambda x, p: [[x[0]]], lambda x, p: [[1.]],
    ...                         states=['x'], inputs=['u'])
    >>> ctrl, clsys = sdrectl.create_sdre_iosystem(plant, [[1.]], [[1.]])
    >>> clsys.output_labels
    ['x', 'u']
    """
    from .discretize import discretize

    if tracking is None:
        tracking = H is not None
    model = plant if model is None else model
    factory = sdre_tracker if tracking else sdre_regulator
    if tracking:
        ctrl = factory(model, Q, R, H=H, dt=dt, **kwargs)
    else:
        if H is not None:
            raise SDREArgumentError("H is only meaningful for a tracker")
        ctrl = factory(model, Q, R, dt=dt, **kwargs)
    sim_plant = plant
    if dt and not ct.isdtime(plant, strict=True):
        sim_plant = discretize(plant, dt, method=integrator,
                               substeps=substeps)
    references = ctrl.input_labels[model.nstates:]
    clsys = ct.interconnect(
        [sim_plant, ctrl], inputs=references or None,
        outputs=list(sim_plant.output_labels) + list(ctrl.output_labels),
        name=f"{plant.name}_sdre_loop")
    return ctrl, clsys
