r"""State-dependent estimators: the dual of the SDRE controller, as a block.

:func:`sdre_estimator` mirrors :func:`control.create_estimator_iosystem`
(its arguments, signal names and state layout) for a nonlinear model in SDC
form ``xdot = A(x) x + B(x) u``, ``y = C(x) x`` (or its discrete-time
counterpart).  The gains are computed pointwise from the pair
``(A(x̂), C(x̂))`` frozen at the current estimate ``x̂``:

``form='differential'`` (default): the extended Kalman-Bucy filter
    states ``xhat[i]`` and the covariance ``P[i,j]`` (row-major, as
    python-control stores it), with

    .. math::
        \dot{\hat x} &= f(\hat x, u) + L\,(y - h(\hat x)), \qquad
        L = P C^T R_N^{-1}, \\
        \dot P &= A P + P A^T + G Q_N G^T - P C^T R_N^{-1} C P,

    ``A = A(x̂)``, ``C = C(x̂)``, ``f(x̂, u) = A(x̂) x̂ + B(x̂) u`` and
    ``h(x̂) = C(x̂) x̂`` (the model's own dynamics and output).
``form='algebraic'``: the SDRE filter
    states ``xhat[i]`` only; ``P(x̂)`` is the stabilizing solution of the
    filter Riccati equation of the frozen pair,
    ``A P + P A^T + G Q_N G^T - P C^T R_N^{-1} C P = 0``, solved as the
    control equation of the dual pair ``(A^T, C^T)`` by the verified
    solvers (:func:`sdrectl.care` / :func:`sdrectl.dare`), warm-started
    like the controller's; ``L = P C^T R_N^{-1}`` is then ``K^T`` of that
    solution.
``jacobian=True``
    uses the Jacobians ``∂f/∂x (x̂, u)`` and ``∂h/∂x (x̂)`` in place of the
    SDC pair: the extended Kalman filter (with the differential form) or
    its steady-state variant (with the algebraic form), in the same
    block.  The Jacobians are central finite differences of the model's
    ``f`` and ``h`` (steps ``eps^(1/3) max(1, |x̂_j|)``), so they include
    the state dependence of ``B(x) u`` and ``C(x)``.
Discrete time
    A model with a sample time (a discrete-time :class:`SDRESystem`, or
    the output of :func:`sdrectl.discretize`) gives python-control's
    predictor–corrector form: ``x̂⁺ = f(x̂, u) + L (y - h(x̂))``,
    ``L = A P C^T (R_N + C P C^T)^{-1}``,
    ``P⁺ = A P A^T + G Q_N G^T - L C P A^T``; the algebraic form uses the
    stabilizing solution of the discrete filter equation.  A model from
    :func:`sdrectl.discretize` predicts with its own integrator step and is
    frozen as the exact zero-order-hold pair of its continuous SDC at
    ``x̂`` (:func:`sdrectl.laws.zoh_pair`; the Jacobian of the step with
    ``jacobian=True``).

The block composes the same parts as :class:`sdrectl.SDREController`: an
exact-input cache (:class:`sdrectl.cache.ExactCache`), the failure policy
(:class:`sdrectl.policy.FailurePolicy`, ``on_failure=``) and the log
(:class:`sdrectl.log.ControllerLog`, ``est.log``).
:func:`closed_loop_with_estimator` joins a plant, an estimator and a
state-feedback block, as :func:`sdrectl.create_sdre_iosystem` does with
``estimator=``.

The log
-------
Each gain computation is checked with :func:`sdrectl.diagnostics.pointwise_diagnostics`
applied to the *dual* problem ``(A^T, C^T, G Q_N G^T, R_N)``, so the
built-in columns keep the controller's names with the dual meaning; the
log also carries them under the estimator's names:

``measurement_detectable``, ``measurement_detectability_margin``
    detectability of ``(C(x̂), A(x̂))`` (the dual's ``stabilizable``): a
    near-unobservable estimate shows up here, as a small margin, instead of
    silently producing huge gains;
``noise_stabilizable``, ``noise_stabilizability_margin``
    stabilizability of ``(A(x̂), G Q_N^{1/2})`` (the dual's ``detectable``);
``innovation_norm``
    ``||y - h(x̂)||``, the measurement residual of the evaluation that
    computed the gain (a cached gain is not logged again);
``gain_norm``
    the 2-norm of ``L``;
``riccati_residual``, ``max_cl_real``, ``min_damping``
    the filter Riccati residual (algebraic form; NaN for the differential
    form) and the eigenvalues of the estimator's closed loop ``A - L C``.

A computation *fails*, and the failure policy decides, when the model
cannot be evaluated at ``x̂``, when the frozen pair is not detectable, or
(algebraic form) when the filter Riccati equation has no verified
stabilizing solution or its pointwise check fails.

Determinism
-----------
Gains are cached by the exact bytes of ``x̂`` (and of ``P`` for the
differential form, of ``u`` with ``jacobian=True``), so a repeated
evaluation returns the same bits without solving again; a pickled block
warm-starts afresh, and a fresh block and its pickle give bit-identical
simulations.
"""

import inspect
import logging
import math
import threading
import warnings
from typing import Any, Optional, Sequence, Union

import numpy as np
import control as ct

from ._typing import ArrayLike, FloatArray, Params, Signals
from . import riccati as _riccati
from ._linalg import central_jacobian
from ._estimator_loop import closed_loop_with_estimator
from .cache import ExactCache
from .controllers import _MODEL_FAILURES, _unavailable_diagnostics
from .diagnostics import pointwise_diagnostics
from .exceptions import RiccatiError, SDREArgumentError, SDREDimensionError
from .laws import zoh_pair
from .log import ControllerLog, log_record
from .policy import FailurePolicy
from .riccati import WarmRiccati, care, dare, validate_weights
from .system import SDRESystem

__all__ = ["FORMS", "SDREEstimator", "sdre_estimator",
           "closed_loop_with_estimator"]

logger = logging.getLogger("sdrectl")

FORMS = ("differential", "algebraic")

"""Relative step of the central differences of ``jacobian=True``."""


# --------------------------------------------------------------- the model
class _ModelView:
    """How the estimator evaluates its model: ``f``, ``h`` and the frozen
    pair ``(A, B, C)`` at an estimate (SDC or finite-difference Jacobian).

    ``model`` is an :class:`SDRESystem` (continuous or discrete) or the
    output of :func:`sdrectl.discretize` applied to one.
    """

    def __init__(self, model: Any, jacobian: bool) -> None:
        if isinstance(model, SDRESystem):
            self.sdc, self.step = model, None
        elif isinstance(getattr(model, "continuous", None), SDRESystem) \
                and hasattr(model, "integrator"):
            self.sdc, self.step = model.continuous, model
        else:
            raise SDREArgumentError(
                "the estimator's model must be an sdrectl.SDRESystem (it "
                "supplies A(x), B(x) and the measurements y = C(x) x) or "
                "sdrectl.discretize of one; received "
                f"{type(model).__name__}")
        self.jacobian = bool(jacobian)
        self.discrete = ct.isdtime(model, strict=True)
        self.dt = float(model.dt) if self.discrete else 0.0
        self.n, self.m = self.sdc.nstates, self.sdc.ninputs
        self.p = self.sdc.noutputs

    def predict(self, x: FloatArray, u: FloatArray, params: dict[str, Any]
                ) -> FloatArray:
        """``f(x, u)``: the derivative, or the next state in discrete time."""
        if self.step is not None:
            return np.asarray(self.step.updfcn(0.0, x, u, params),
                              dtype=float).reshape(-1)
        A, B, _ = self.sdc._evaluate(x, params, need_C=False)
        return A @ x + B @ u

    def measure(self, x: FloatArray, params: dict[str, Any]) -> FloatArray:
        """``h(x) = C(x) x``."""
        return self.sdc._evaluate(x, params, need_C=True).C @ x

    def evaluate(self, x: FloatArray, u: FloatArray, params: dict[str, Any]
                 ) -> tuple[FloatArray, FloatArray, Any]:
        """``(f(x, u), h(x), SDC(A, B, C))`` from one evaluation of the
        model's SDC matrices."""
        sdc = self.sdc._evaluate(x, params, need_C=True)
        if self.step is not None:
            f = self.predict(x, u, params)
        else:
            f = sdc.A @ x + sdc.B @ u
        return f, sdc.C @ x, sdc

    def frozen(self, x: FloatArray, u: FloatArray, params: dict[str, Any],
               sdc: Any = None) -> tuple[FloatArray, FloatArray, FloatArray]:
        """``(A, B, C)`` at ``x``: the SDC (ZOH for a discretized model) or
        the Jacobians of ``f`` and ``h``; ``B`` is the SDC's, the default
        noise input matrix.  `sdc`: the SDC matrices at ``x`` if known."""
        A, B, C = self.sdc._evaluate(x, params, need_C=True) if sdc is None \
            else sdc
        if self.step is not None:
            A, B = zoh_pair(A, B, self.dt)
        if self.jacobian:
            A = central_jacobian(lambda z: self.predict(z, u, params), x)
            C = central_jacobian(lambda z: self.measure(z, params), x)
        return A, B, C


# ------------------------------------------------------------ construction
def _labels(spec: Signals, default: list[str], what: str) -> list[str]:
    """Signal names as python-control's ``*_labels`` take them: None for
    the default, a ``'{i}'`` format string or a list of names."""
    if spec is None:
        return list(default)
    if isinstance(spec, str):
        if "{i}" not in spec:
            raise SDREArgumentError(
                f"{what} must be a list of {len(default)} names or a format "
                f"string with '{{i}}'; received {spec!r}")
        return [spec.format(i=i) for i in range(len(default))]
    names = [str(s) for s in spec]          # type: ignore[union-attr]
    if len(names) != len(default):
        raise SDREDimensionError(
            f"{what} must name {len(default)} signals; received "
            f"{len(names)}: {names}")
    return names


def _covariance_labels(spec: Union[str, Sequence[str]], n: int) -> list[str]:
    if isinstance(spec, str):
        if "{i}" not in spec or "{j}" not in spec:
            raise SDREArgumentError(
                "covariance_labels must be a list of n*n names or a format "
                f"string with '{{i}}' and '{{j}}'; received {spec!r}")
        return [spec.format(i=i, j=j) for i in range(n) for j in range(n)]
    names = [str(s) for s in spec]
    if len(names) != n * n:
        raise SDREDimensionError(
            f"covariance_labels must name the {n * n} entries of P; "
            f"received {len(names)}")
    return names


def _matrix(M: ArrayLike, label: str, shape: tuple[int, int],
            meaning: str) -> FloatArray:
    try:
        M = np.array(M, dtype=float)
    except (TypeError, ValueError) as exc:
        raise SDREArgumentError(
            f"{label} must be a real array of shape {shape} ({meaning}); "
            f"received {type(M).__name__}: {exc}") from None
    if M.ndim == 0 and shape == (1, 1):
        M = M.reshape(1, 1)
    if M.shape != shape:
        raise SDREDimensionError(
            f"{label} must have shape {shape} ({meaning}); received shape "
            f"{M.shape}")
    if not np.isfinite(M).all():
        raise SDREArgumentError(f"{label} must be finite")
    return M


class _Gain:
    """A frozen estimator gain and what the update needs with it."""

    __slots__ = ("L", "A", "C", "W", "index")

    def __init__(self, L, A, C, W, index):
        self.L, self.A, self.C, self.W, self.index = L, A, C, W, index


# ------------------------------------------------------------------ block
class SDREEstimator(ct.NonlinearIOSystem):
    """State-dependent estimator block; build it with :func:`sdre_estimator`.

    Attributes
    ----------
    model : SDRESystem or discretized SDRESystem
        The model the estimator predicts and freezes.
    form : {'differential', 'algebraic'}
    jacobian : bool
    QN, RN : ndarray
        Process and measurement noise covariances.
    G : ndarray or callable or None
        Noise input matrix (None: the model's ``B(x̂)``).
    P0 : ndarray or None
        Initial covariance given at construction (see :meth:`initial_state`).
    measurement_labels, control_labels : list of str
        The block's inputs, in order.
    log : ControllerLog
        One record per accepted time point; every gain computation in
        ``log.raw``.
    nsolves : int
        Gains computed (Riccati solves in the algebraic form) since the last
        :meth:`reset`.
    """

    def __init__(self, model: Any, QN: ArrayLike, RN: ArrayLike,
                 P0: Optional[ArrayLike] = None,
                 G: Union[ArrayLike, Any, None] = None, *,
                 form: str = "differential", jacobian: bool = False,
                 estimate_labels: Signals = "xhat[{i}]",
                 covariance_labels: Union[str, Sequence[str]] = "P[{i},{j}]",
                 measurement_labels: Signals = None,
                 control_labels: Signals = None,
                 control_indices: Any = None, disturbance_indices: Any = None,
                 on_failure: str = "raise",
                 diagnostics: Union[bool, str] = True, method: str = "auto",
                 rtol: float = 1e-8, warm_start: Optional[bool] = None,
                 cache_size: int = 8, name: Optional[str] = None,
                 params: Params = None) -> None:
        view = _ModelView(model, jacobian)
        controls, disturbances = _control_and_disturbance_indices(
            list(view.sdc.input_labels), control_indices,
            disturbance_indices)
        if form not in FORMS:
            raise SDREArgumentError(
                f"form must be one of {FORMS}; received {form!r}")
        if method not in _riccati._METHODS:
            raise SDREArgumentError(
                f"method must be one of {_riccati._METHODS}; received "
                f"{method!r}")
        if diagnostics not in (True, False, "lean", "full"):
            raise SDREArgumentError(
                "diagnostics must be True, False, 'lean' or 'full'; received "
                f"{diagnostics!r}")
        if not isinstance(cache_size, (int, np.integer)) or cache_size < 1:
            raise SDREArgumentError(
                f"cache_size must be a positive int; received {cache_size!r}")
        n, m, p = view.n, len(controls), view.p
        self.model, self.form, self.jacobian = model, form, view.jacobian
        self._view = view
        self._n, self._m, self._p = n, m, p
        self._controls = controls
        # python-control's default G: the columns of B of the disturbances
        # (all of B when the disturbances enter with the controls)
        self._noise_columns = disturbances or list(range(view.m))
        self.policy = FailurePolicy(on_failure)
        self.method, self.rtol = method, float(rtol)
        self.diagnostics = "lean" if diagnostics is True else diagnostics

        # noise matrices, checked as python-control checks them: G first,
        # then QN of G's columns and RN of the measurements
        if G is None or callable(G):
            self.G, g = G, len(self._noise_columns)
        else:
            G = np.array(G, dtype=float)
            if G.ndim == 1:
                G = G.reshape(-1, 1)
            self.G = _matrix(G, "G", (n, G.shape[1] if G.ndim == 2 else 0),
                             f"noise input matrix: {n} rows, one per state")
            g = self.G.shape[1]
        QN = _matrix(QN, "QN", (g, g), f"covariance of the {g} process "
                     "noise inputs" + (" (the model's inputs, G = B(x))"
                                       if G is None else ""))
        RN = _matrix(RN, "RN", (p, p), f"covariance of the {p} measurements "
                     f"{list(view.sdc.output_labels)}")
        self.QN, self.RN = validate_weights(QN, RN, g, p, names=("QN", "RN"))
        self._RN_inv = np.linalg.inv(self.RN)
        self._W_const = (None if self.G is None or callable(self.G) else
                         self.G @ self.QN @ self.G.T)
        self.P0 = None if P0 is None else _covariance(P0, n, "P0")

        estimates = _labels(estimate_labels, [f"xhat[{i}]" for i in range(n)],
                            "estimate_labels")
        self.measurement_labels = _labels(
            measurement_labels, list(view.sdc.output_labels),
            "measurement_labels")
        self.control_labels = _labels(
            control_labels, [view.sdc.input_labels[i] for i in controls],
            "control_labels")
        states = list(estimates)
        if form == "differential":
            states += _covariance_labels(covariance_labels, n)
        if warm_start is None:
            warm_start = (_riccati.COMPILED and _riccati.HAVE_NUMBA
                          and method == "auto" and not view.discrete)
        self.warm_start = bool(warm_start) and form == "algebraic"
        model_params = dict(view.sdc.params)
        if params:
            model_params.update(params)
        # The model's parameters live in the block (as in SDREController):
        # interconnect's merged params would otherwise override them.
        self._model_params = model_params
        super().__init__(
            self._update, self._output, inputs=self.measurement_labels
            + self.control_labels, outputs=estimates, states=states,
            dt=model.dt, name=name or "sdre_estimator")
        self._lock = threading.RLock()
        self._warm = self._warm_solver()
        self._gains = ExactCache(cache_size)
        self.log = ControllerLog()
        self.reset()

    # --- bookkeeping --------------------------------------------------------
    def reset(self) -> None:
        """Clear the log, the cache and the counters."""
        self.log.clear()
        self._gains.clear()
        self._last_good: Optional[_Gain] = None
        self.nsolves = 0
        if self._warm is not None:
            self._warm.reset()

    def _warm_solver(self) -> Optional[WarmRiccati]:
        if not self.warm_start:
            return None
        return WarmRiccati(discrete=self._view.discrete, rtol=self.rtol)

    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        del state["_lock"], state["_warm"]      # locks do not pickle
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        self._lock = threading.RLock()
        self._warm = self._warm_solver()        # warm-starts afresh

    @property
    def discrete(self) -> bool:
        """Whether the block is the discrete predictor–corrector."""
        return self._view.discrete

    def initial_state(self, xhat0: ArrayLike, P0: Optional[ArrayLike] = None
                      ) -> FloatArray:
        """The block's initial state for ``ct.input_output_response``.

        Parameters
        ----------
        xhat0 : array_like
            Initial estimate.
        P0 : array_like, optional
            Initial covariance (differential form).  Default: the `P0` given
            at construction, else the stabilizing solution of the filter
            Riccati equation of the pair frozen at `xhat0` (as
            :func:`control.create_estimator_iosystem` defaults to the
            steady-state covariance).

        Returns
        -------
        ndarray
            ``xhat0`` (algebraic form) or ``[xhat0, P0.ravel()]``.
        """
        n = self._n
        xhat0 = _vector(xhat0, n, "xhat0")
        if self.form == "algebraic":
            return xhat0
        if P0 is None:
            P0 = self.P0
        if P0 is None:
            A, B, C = self._view.frozen(xhat0, np.zeros(self._view.m),
                                        self._model_params)
            P0 = self._riccati(A, C, self._noise_weight(xhat0, B)).X
        return np.concatenate([xhat0, _covariance(P0, n, "P0").ravel()])

    # --- gains ----------------------------------------------------------------
    def _noise_weight(self, x: FloatArray, B: FloatArray) -> FloatArray:
        """``G Q_N G^T`` at ``x``, as computed (not symmetrised: the
        differential form adds it to ``dP`` as python-control does)."""
        if self._W_const is not None:
            return self._W_const
        if self.G is None:
            G = B[:, self._noise_columns]
        else:
            G = np.asarray(self.G(x, self._model_params), dtype=float)
            if G.shape != (self._n, self.QN.shape[0]):
                raise SDREDimensionError(
                    f"{self.name}: G(x) must return shape "
                    f"({self._n}, {self.QN.shape[0]}) to match QN; received "
                    f"{G.shape}")
        return G @ self.QN @ G.T

    def _riccati(self, A: FloatArray, C: FloatArray, W: FloatArray
                 ) -> "_riccati.RiccatiSolution":
        """The filter Riccati solution: the control equation of the dual
        pair ``(A^T, C^T)``; ``K^T`` of the solution is the gain ``L``."""
        At, Ct = np.ascontiguousarray(A.T), np.ascontiguousarray(C.T)
        W = _symmetric(W)
        if self._warm is not None:
            return self._warm.solve(At, Ct, W, self.RN, validated=True)
        solve = dare if self._view.discrete else care
        return solve(At, Ct, W, self.RN, method=self.method, rtol=self.rtol,
                     validated=True)

    def _differential_gain(self, A, C, P):
        if self._view.discrete:
            APCt = A @ P @ C.T
            return APCt @ np.linalg.inv(self.RN + C @ P @ C.T)
        return P @ C.T @ self._RN_inv

    def _compute(self, t, xhat, uc, P, innovation, sdc=None):
        """Gain at the estimate ``xhat`` (policy applied, logged)."""
        params = self._model_params
        try:
            A, B, C = self._view.frozen(xhat, uc, params, sdc)
        except _MODEL_FAILURES as exc:
            return self._fail(t, xhat, type(exc).__name__, str(exc), None,
                              exc, innovation)
        W = self._noise_weight(xhat, B)
        solution = None
        if P is None:
            try:
                solution = self._riccati(A, C, W)
            except RiccatiError as exc:
                return self._fail(t, xhat, exc.cause, str(exc), None, exc,
                                  innovation)
            L = np.ascontiguousarray(solution.K.T)
        else:
            L = self._differential_gain(A, C, P)
        self.nsolves += 1
        self.log.note_solve()
        gain = _Gain(L, A, C, W, None)
        if not self.diagnostics:
            self.log.note_unchecked_solve()
            self._last_good = gain
            return gain
        diag = self._diagnose(A, C, W, L, solution)
        # the differential form's transient A - L C need not be stable:
        # only detectability of the pair is required of it
        failed = (not diag.ok) if solution is not None else \
            not diag.stabilizable
        if failed:
            checks = diag.failed_checks() if solution is not None else \
                ["not detectable: (C(x), A(x)) has an unobservable mode "
                 f"that is not stable (PBH margin "
                 f"{diag.stabilizability_margin:.3g})"]
            return self._fail(t, xhat, "pointwise_check", "; ".join(checks),
                              diag, None, innovation, candidate=gain)
        gain.index = self._append(t, xhat, diag, "solved",
                                  "differential" if solution is None
                                  else solution.method, "", innovation, L,
                                  fallback=bool(solution is not None
                                                and solution.attempts))
        self._last_good = gain
        return gain

    def _diagnose(self, A, C, W, L, solution):
        discrete = self._view.discrete
        level = "full" if self.diagnostics == "full" else "lean"
        if solution is None:
            eigs = np.linalg.eigvals(A - L @ C)
            return pointwise_diagnostics(
                A.T, C.T, _symmetric(W), cl_eigs=eigs, discrete=discrete,
                residual_tol=self.rtol, level=level)
        return pointwise_diagnostics(
            A.T, C.T, _symmetric(W), X=solution.X, R=self.RN,
            cl_eigs=solution.eigenvalues, residual=solution.residual,
            residual_tol=self.rtol, discrete=discrete, level=level)

    def _append(self, t, x, diag, action, method, cause, innovation, L,
                fallback=False):
        checked = diag is not None
        if not checked:
            diag = _unavailable_diagnostics(self._view.discrete)
        index = self.log.append(
            t, x, diag, nsolves=self.nsolves, action=action, method=method,
            cause=cause, fallback=fallback,
            measurement_detectable=bool(diag.stabilizable),
            measurement_detectability_margin=diag.stabilizability_margin,
            noise_stabilizable=bool(diag.detectable),
            noise_stabilizability_margin=diag.detectability_margin,
            innovation_norm=float(np.linalg.norm(innovation)),
            gain_norm=(math.nan if L is None
                       else float(np.linalg.norm(L, 2))))
        # the differential form's transient A - L C may be unstable: only a
        # failure (or every record of the algebraic form) is reported
        if checked and (self.form == "algebraic" or action != "solved"):
            log_record(logger, t, diag)
        return index

    def _fail(self, t, x, cause, reason, diag, exc, innovation,
              candidate=None):
        """Apply the failure policy, log what it did, return the gain."""
        action = self.policy.action(candidate is not None,
                                    self._last_good is not None)
        message = (f"{self.name}: {cause} at t={t:.6g}, "
                   f"xhat={np.array2string(x, precision=6)}: {reason} "
                   f"-> {action}")
        index = self._append(t, x, diag, action,
                             "failed" if candidate is None else "candidate",
                             cause, innovation,
                             None if candidate is None else candidate.L)
        logger.warning(message)
        if action == "raised":
            self.log.note_evaluation(t, index)
            if exc is not None and not isinstance(exc, RiccatiError):
                raise exc
            details = {} if exc is None else dict(exc.details)
            details.update(t=t, x=x.tolist())
            raise RiccatiError(message, cause=cause, details=details) from exc
        if self.policy.warns:
            warnings.warn(message, RuntimeWarning, stacklevel=4)
        if action == "warned":
            candidate.index = index
            self._last_good = candidate
            return candidate
        held = self._last_good
        assert held is not None             # else the policy raised
        return _Gain(held.L, held.A, held.C, held.W, index)

    def _gain(self, t, xhat, uc, P, innovation, sdc=None):
        """The gain for these exact inputs, from the cache if seen."""
        parts = [xhat.tobytes()]
        if P is not None:
            parts.append(P.tobytes())
        if self.jacobian:
            parts.append(uc.tobytes())
        key = b"".join(parts)
        gain = self._gains.get(key)
        if gain is None:
            gain = self._compute(t, xhat, uc, P, innovation, sdc)
            self._gains.put(key, gain)
        self.log.note_evaluation(t, gain.index)
        return gain

    # --- the block's callback ---------------------------------------------------
    def _update(self, t: float, x: ArrayLike, u: ArrayLike, _params: Params
                ) -> FloatArray:
        """Update function ``(t, x, u, params)``: the estimator dynamics.

        python-control's ``params`` are ignored: the model is evaluated with
        the block's own parameters (see :func:`sdre_estimator`).
        """
        n, p = self._n, self._p
        x = _vector(x, self.nstates, f"{self.name}: state")
        u = _vector(u, self.ninputs, f"{self.name}: inputs "
                    f"{self.input_labels}")
        xhat, y, uc = x[:n], u[:p], self._model_input(u[p:])
        P = x[n:].reshape(n, n) if self.form == "differential" else None
        params = self._model_params
        with self._lock:
            # the prediction and the measurement are needed whatever the
            # policy: a model that cannot be evaluated at xhat raises here
            prediction, h, sdc = self._view.evaluate(xhat, uc, params)
            innovation = y - h
            gain = self._gain(t, xhat, uc, P, innovation, sdc)
        dxhat = prediction + gain.L @ innovation
        if P is None:
            return dxhat
        A, C, L = gain.A, gain.C, gain.L
        if self._view.discrete:
            Pnext = A @ P @ A.T + gain.W - L @ (C @ P @ A.T)
        else:
            Pnext = (A @ P + P @ A.T + gain.W
                     - P @ (C.T @ self._RN_inv @ C) @ P)
        return np.concatenate([dxhat, Pnext.reshape(-1)])

    def _model_input(self, controls: FloatArray) -> FloatArray:
        """The model's input vector: the controls, zero disturbances."""
        if len(self._controls) == self._view.m:
            return controls
        u = np.zeros(self._view.m)
        u[self._controls] = controls
        return u

    def _output(self, t: float, x: ArrayLike, u: ArrayLike, _params: Params
                ) -> FloatArray:
        """Output function: the estimate (the first n states)."""
        return np.array(np.asarray(x)[:self._n], dtype=float)

    # --- user-facing evaluation ---------------------------------------------
    def gain(self, xhat: ArrayLike, P: Optional[ArrayLike] = None,
             u: Optional[ArrayLike] = None, t: float = 0.0) -> FloatArray:
        """The estimator gain ``L`` at the estimate `xhat`.

        Parameters
        ----------
        xhat : array_like
            Estimate at which the pair is frozen.
        P : array_like, optional
            Covariance (differential form; required there).
        u : array_like, optional
            Control input (used by ``jacobian=True``); default zeros.
        t : float, optional
            Time stamp for the log.

        Returns
        -------
        ndarray, shape (n, p)
        """
        n = self._n
        xhat = _vector(xhat, n, "xhat")
        uc = self._model_input(np.zeros(self._m) if u is None
                               else _vector(u, self._m, "u"))
        if self.form == "differential":
            if P is None:
                raise SDREArgumentError(
                    f"{self.name}: the differential form's gain "
                    "L = P C^T RN^-1 needs the covariance P")
            P = _covariance(P, n, "P")
        elif P is not None:
            raise SDREArgumentError(
                f"{self.name}: the algebraic form solves for P; do not "
                "pass it")
        with self._lock:
            innovation = np.zeros(self._p)
            return self._gain(t, xhat, uc, P, innovation).L.copy()


def _control_and_disturbance_indices(labels: list[str], control: Any,
                                     disturbance: Any
                                     ) -> tuple[list[int], list[int]]:
    """The model inputs that are controls and those that are disturbances,
    from ``control_indices`` / ``disturbance_indices`` as python-control
    takes them: an int (the first k inputs; for disturbances, the last k),
    a slice or a list of indices or names; the other is the complement.
    Neither: every input is a control and a disturbance."""
    every = list(range(len(labels)))
    if control is None and disturbance is None:
        return every, []
    if control is not None and disturbance is not None:
        raise SDREArgumentError(
            "give control_indices or disturbance_indices, not both (the "
            "other is the complement)")
    what = "control_indices" if control is not None else \
        "disturbance_indices"
    arg = control if control is not None else disturbance
    if isinstance(arg, (int, np.integer)) and not isinstance(arg, bool):
        if not 0 <= arg <= len(labels):
            raise SDREArgumentError(
                f"{what} must count at most the model's {len(labels)} "
                f"inputs; received {arg}")
        chosen = every[:arg] if control is not None else \
            every[len(labels) - arg:]
    elif isinstance(arg, slice):
        chosen = every[arg]
    elif isinstance(arg, (list, tuple)):
        chosen = []
        for item in arg:
            if isinstance(item, str):
                if item not in labels:
                    raise SDREArgumentError(
                        f"{what}: {item!r} is not an input of the model "
                        f"({labels})")
                item = labels.index(item)
            if not isinstance(item, (int, np.integer)) or \
                    not 0 <= item < len(labels):
                raise SDREArgumentError(
                    f"{what} must list inputs of the model ({labels}) by "
                    f"name or index; received {item!r}")
            chosen.append(int(item))
    else:
        raise SDREArgumentError(
            f"{what} must be an int, a slice or a list; received "
            f"{type(arg).__name__}")
    rest = [i for i in every if i not in chosen]
    return (chosen, rest) if control is not None else (rest, chosen)


def _symmetric(W: FloatArray) -> FloatArray:
    return np.ascontiguousarray(0.5 * (W + W.T))


def _vector(v: ArrayLike, size: int, label: str) -> FloatArray:
    v = np.asarray(v, dtype=float).reshape(-1)
    if v.size != size:
        raise SDREDimensionError(
            f"{label} must have {size} entries; received {v.size}")
    return v


def _covariance(P: ArrayLike, n: int, label: str) -> FloatArray:
    P = _matrix(P, label, (n, n), "a covariance of the states")
    if np.linalg.norm(P - P.T) > 1e-10 * max(float(np.linalg.norm(P)), 1.0):
        raise SDREArgumentError(f"{label} must be symmetric")
    return P


def sdre_estimator(model: Any, QN: ArrayLike, RN: ArrayLike,
                   P0: Optional[ArrayLike] = None,
                   G: Union[ArrayLike, Any, None] = None, **options: Any
                   ) -> SDREEstimator:
    r"""State-dependent estimator block (SDRE filter, or EKF).

    The nonlinear counterpart of :func:`control.create_estimator_iosystem`,
    with the same arguments, signal names and state layout; see
    :mod:`sdrectl.estimator` for the equations of each form.

    Parameters
    ----------
    model : SDRESystem
        The estimator's model, continuous or discrete-time (also
        :func:`sdrectl.discretize` of an :class:`SDRESystem`).  Its outputs
        ``y = C(x) x`` are the measurements.
    QN : array_like
        Process noise covariance, ``(g, g)`` with ``g`` the columns of `G`
        (a scalar if ``g = 1``); symmetric positive semidefinite.
    RN : array_like
        Measurement noise covariance, ``(p, p)`` for the model's ``p``
        outputs; symmetric positive definite.
    P0 : array_like, optional
        Initial covariance, used by :meth:`SDREEstimator.initial_state`.
    G : array_like or callable, optional
        Noise input matrix ``(n, g)`` or ``G(x, params)``.  Default: the
        model's ``B(x̂)`` (python-control's default ``G = sys.B``), or its
        columns of the disturbance inputs.
    **options
        The keyword-only options below (an unknown one raises
        :class:`TypeError`).
    form : {'differential', 'algebraic'}, optional
        ``'differential'`` (default): states ``xhat`` and ``P``, the
        covariance integrated along the estimate.  ``'algebraic'``: states
        ``xhat`` only, ``P(x̂)`` solved at each estimate (the SDRE filter).
    jacobian : bool, optional
        Freeze the finite-difference Jacobians of ``f`` and ``h`` instead
        of the SDC pair (the EKF).  Default False.
    estimate_labels : str or list of str, optional
        Names of the estimates (the block's outputs and first states);
        default ``'xhat[{i}]'``.
    covariance_labels : str or list of str, optional
        Names of the covariance states, row-major; default
        ``'P[{i},{j}]'``.
    measurement_labels : str or list of str, optional
        Names of the measurement inputs; default the *model's output
        names*, so that the block connects to the plant's outputs by name.
    control_labels : str or list of str, optional
        Names of the control inputs; default the names of the model's
        control inputs.
    control_indices, disturbance_indices : int, slice or list, optional
        Which of the model's inputs are controls (inputs of the block) and
        which are disturbances (zero in the prediction; the default `G` is
        their columns of ``B(x̂)``), as for
        :func:`control.create_estimator_iosystem`: an int counts the first
        (controls) or last (disturbances) inputs, a list names them by index
        or name; give one, the other is the complement.  Default: every
        input is a control, and the noise enters with the controls
        (``G = B(x̂)``).
    on_failure : {'raise', 'hold', 'warn'}, optional
        What to do when a gain cannot be trusted (:mod:`sdrectl.policy`):
        raise, hold the last good gain, or warn and use the new one if
        there is one.  Default ``'raise'``.
    diagnostics : bool or {'lean', 'full'}, optional
        Check and log every gain (True means ``'lean'``).  Default True.
    method, rtol, warm_start
        Riccati method, accepted residual and warm start of the algebraic
        form, as for :func:`sdrectl.sdre_regulator` (warm start by default
        in continuous time when the compiled kernels are on).
    cache_size : int, optional
        Number of recent estimates whose gains are kept; default 8.
    name : str, optional
        Block name; default ``'sdre_estimator'``.
    params : dict, optional
        Parameters of the model, merged over its own; the block always
        evaluates the model with these, never with a simulation's
        ``params`` (as :func:`sdrectl.sdre_regulator` does).

    Returns
    -------
    SDREEstimator
        Inputs: the measurements, then the controls; outputs: the
        estimates; states: the estimates, then (differential form) the
        covariance.

    Raises
    ------
    SDREDimensionError
        `QN`, `RN`, `G` or `P0` of the wrong shape, or labels of the wrong
        length.
    SDREArgumentError
        `RN` not positive definite, `QN` indefinite, an unknown option, or
        a model that is not an :class:`SDRESystem`.

    Examples
    --------
    A pendulum measured by its angle; the estimator converges from a wrong
    initial estimate:

    >>> import numpy as np, control as ct, sdrectl
    >>> pend = sdrectl.sdresys(
    ...     lambda x, p: [[0, 1], [-np.sinc(x[0] / np.pi), -0.5]],
    ...     lambda x, p: [[0], [1]], lambda x, p: [[1.0, 0.0]],
    ...     states=['theta', 'omega'], inputs=['tau'], outputs=['angle'],
    ...     name='pendulum')
    >>> est = sdrectl.sdre_estimator(pend, QN=0.01, RN=1e-4)
    >>> est.input_labels, est.output_labels
    (['angle', 'tau'], ['xhat[0]', 'xhat[1]'])
    >>> loop = ct.interconnect([pend, est], inputs=['tau'],
    ...                        outputs=['xhat[0]', 'xhat[1]'])
    >>> x0 = np.concatenate([[1.0, 0.0], est.initial_state([0.0, 0.5])])
    >>> resp = ct.input_output_response(loop, np.linspace(0, 10, 101), 0, x0)
    >>> error = resp.states[:2, -1] - resp.outputs[:, -1]
    >>> bool(np.max(np.abs(error)) < 1e-3)
    True
    >>> bool(est.log.summary()['all_stabilizable'])     # (C, A) detectable
    True
    """
    return SDREEstimator(model, QN, RN, P0, G, **options)


# help() and the API page show the options with their defaults (the call
# passes them on to SDREEstimator, which raises TypeError on an unknown one)
sdre_estimator.__signature__ = inspect.signature(  # type: ignore[attr-defined]
    SDREEstimator.__init__).replace(parameters=list(inspect.signature(
        SDREEstimator.__init__).parameters.values())[1:],
    return_annotation=SDREEstimator)
