"""The paper's closed loop, built the python-control way, and its simulation.

Three blocks, joined by :func:`sdrectl.interconnect` (``ct.interconnect``,
returning a system that evaluates each block half as often in a
discrete-time simulation) through their signal names only::

    reference  --(xP_ref ... or theta1_ref ...)-->  sdre_tracker
    plant      --(theta1 ... dphi3: the states)-->  sdre_tracker
    sdre_tracker --(tau1, tau2, tau3)-->            plant

* ``reference`` (:func:`sdrectl.paper.reference.reference_block`): Eqs.
  (104)–(107) with ``T = 5 s``; for a joint-space reading mapped to
  ``[q_p^r, q̇_p^r]`` by the plant's inverse kinematics and Eq. (38).
* ``sdre_tracker`` (:func:`sdrectl.sdre_tracker`): Eqs. (50)–(52) on the
  controller's model (the plant's parameters, or 10 % smaller ones).
* ``plant``: the elastic 2-RRR (:func:`sdrectl.plants.elastic_2rrr`).

Integration
-----------
``method='rk4'`` is the paper's scheme: the plant is discretized by
:func:`sdrectl.discretize` (classical RK4, ``substeps`` steps per sample,
torque held over the sample) and the tracker is a discrete-time block at the
same ``dt`` that solves the *continuous* Riccati equation of its model at
every sample; the whole loop is then a discrete-time system and
``ct.input_output_response`` runs it.  ``method='adaptive'`` is the
cross-check: a continuous-time loop (the control recomputed at every
evaluation of the right-hand side) integrated by ``solve_ivp``.
"""

import time
from dataclasses import dataclass, field
from typing import Any, Callable, Optional, Union

import numpy as np
import control as ct

from .._typing import ArrayLike, FloatArray, MatrixFunction
from ..controllers import SDREController, sdre_tracker
from ..discretize import discretize
from ..exceptions import SDREArgumentError
from ..interconnect import interconnect
from ..log import DiagnosticsLog
from ..plants import PAPER_PRINTED_POSE, elastic_2rrr, scaled_params
from ..plants.rrr2 import Elastic2RRR
from .cases import Case, Reading, get_case, get_reading, weights
from .metrics import tracking_errors
from .reference import (MOTION_PERIOD, START_POSE, reference_block,
                        reference_pose)

__all__ = ["PAPER_DT", "DEFAULT_T_FINAL", "DEFAULT_SUBSTEPS", "Loop",
           "SimulationResult", "make_plant", "make_model", "tracked_output",
           "build_loop", "simulate", "initial_state", "task_output_map"]

PAPER_DT = 0.01
"""The paper's "sampling time step", s."""

DEFAULT_T_FINAL = 10.0
"""Simulated horizon, s: the 5 s motion and 5 s at rest (not stated by the
paper; the final errors are read at the end)."""

DEFAULT_SUBSTEPS = 1
"""RK4 steps per control sample (see ``docs/reproduction.md`` for the check
that the 0.01 s RK4 step is stable for the closed loop)."""

_METHODS = ("rk4", "adaptive")

_MAX_SAMPLES = 1e9
"""More samples than this would not fit in memory (12 states each)."""

JOINT_REFERENCE_NAMES = ["theta1_ref", "theta2_ref", "theta3_ref",
                         "dtheta1_ref", "dtheta2_ref", "dtheta3_ref"]
TASK_REFERENCE_NAMES = ["xP_ref", "yP_ref", "th135_ref",
                        "dxP_ref", "dyP_ref", "dth135_ref"]


def make_plant(reading: Union[str, Reading, None] = None, **kwargs: Any
               ) -> Elastic2RRR:
    """The simulated robot, with the paper's parameters (and the reading's I5zz).

    Examples
    --------
    >>> from sdrectl.paper.loop import make_plant
    >>> make_plant().params['k1']
    5000.0
    """
    reading = get_reading(reading)
    params = {} if reading.I5zz is None else {"I5zz": float(reading.I5zz)}
    return elastic_2rrr(params, name="plant", **kwargs)


def make_model(case: Union[str, Case],
               reading: Union[str, Reading, None] = None, **kwargs: Any
               ) -> Elastic2RRR:
    """The controller's model: the plant's parameters times ``case.model_scale``.

    In the model-error case the link masses and inertias, the rotor
    inertias, the stiffnesses and the dampings are all 10 % smaller
    (:func:`sdrectl.plants.scaled_params`).

    Examples
    --------
    >>> from sdrectl.paper.loop import make_model
    >>> round(make_model('model-error').params['k1'], 6)
    4500.0
    """
    case, reading = get_case(case), get_reading(reading)
    base = None
    if reading.I5zz is not None:
        base = scaled_params(inertia=1.0)
        base["I5zz"] = float(reading.I5zz)
    f = case.model_scale
    params = scaled_params(base, inertia=f, stiffness=f, damping=f)
    return elastic_2rrr(params, name="model", **kwargs)


def task_output_map(model: Elastic2RRR, scale: Optional[ArrayLike] = None
                    ) -> MatrixFunction:
    """SDC output map ``H(x)`` of the task-space reading, ``y = H(x) x``.

    ``y = [L(q), L̇]`` with the pose ``L = (x_P, y_P, θ135)`` of Eqs.
    (92)–(94).  The rate rows are exact: ``L̇ = J_m W q̇_p = J_L q̇_p``
    (Eqs. (15), (36)).  The pose is not linear in the state, so its rows
    must be a factorisation ``H_L(q_p) q_p = L(q)``; among all of them this
    uses the one closest (Frobenius norm) to the true Jacobian ``J_L``:

    .. math::  H_L = J_L + (L - J_L q_p)\\, q_p^T / (q_p^T q_p),

    so the controller sees the true sensitivity of the pose in every
    direction orthogonal to ``q_p``.

    Parameters
    ----------
    model : Elastic2RRR
    scale : array_like, optional
        Factor on each of the six rows (degrees on the angular rows).

    Returns
    -------
    callable
        ``H(x, params) -> (6, 12) array``.

    Examples
    --------
    >>> import numpy as np
    >>> from sdrectl.paper.loop import make_plant, task_output_map
    >>> plant = make_plant()
    >>> x0 = plant.initial_state('none')
    >>> H = task_output_map(plant)(x0, None)
    >>> y = H @ x0
    >>> bool(np.allclose(y[:3], plant.task_pose(x0)) and np.allclose(y[3:], 0))
    True
    """
    scale = np.ones(6) if scale is None else np.asarray(scale, dtype=float)

    def H(x, params=None):
        x = np.asarray(x, dtype=float)
        qp = x[:3]
        q = model.full_configuration(qp)
        JL = model.task_jacobian(q) @ model.velocity_map(q)
        L = model.forward_kinematics(q)
        HL = JL + np.outer(L - JL @ qp, qp) / (qp @ qp)
        out = np.zeros((6, 12))
        out[:3, :3] = HL
        out[3:, 3:6] = JL
        return scale[:, None] * out

    return H


def tracked_output(reading: Union[str, Reading, None], model: Elastic2RRR
                   ) -> tuple[Union[FloatArray, MatrixFunction], list[str],
                              FloatArray]:
    """Tracked output map, reference names and output scale of a reading.

    Returns
    -------
    H : ndarray (6, 12) or callable
        ``y = H x``: a constant selection of ``[q_p, q̇_p]`` (joint space) or
        :func:`task_output_map` (task space), in the reading's units.
    names : list of str
        Names of the tracker's reference inputs (and of the reference block's
        outputs).
    scale : ndarray (6,)
        Unit factor of each tracked output (1 or 180/π).
    """
    reading = get_reading(reading)
    scale = reading.output_scale()
    if reading.space == "joint":
        H = np.zeros((6, 12))
        H[:, :6] = np.eye(6)
        return scale[:, None] * H, list(JOINT_REFERENCE_NAMES), scale
    return task_output_map(model, scale), list(TASK_REFERENCE_NAMES), scale


def initial_state(plant: Elastic2RRR,
                  reading: Union[str, Reading, None] = None,
                  on_reference: bool = False) -> FloatArray:
    """Initial state: the paper's angles (or the reference's start), at rest.

    Parameters
    ----------
    plant : Elastic2RRR
    reading : Reading or str, optional
        ``initial='rest'``: unloaded springs ``φ = q_p``;
        ``'equilibrium'``: springs preloaded against gravity.
    on_reference : bool, optional
        Start at the inverse kinematics of ``z(0)`` instead of the paper's
        initial configuration (the companion run without initial error).
        Otherwise ``reading.start`` chooses between the printed angles
        135°, 85°, −90° and the printed initial pose.

    Examples
    --------
    >>> import numpy as np
    >>> from sdrectl.paper.loop import make_plant, initial_state
    >>> x0 = initial_state(make_plant())
    >>> np.degrees(x0[:3]).round(6).tolist(), bool(np.all(x0[6:9] == x0[:3]))
    ([135.0, 85.0, -90.0], True)
    """
    reading = get_reading(reading)
    preload = "none" if reading.initial == "rest" else "static"
    qp = None
    if on_reference:
        qp = plant.inverse_kinematics(START_POSE)[:3]
    elif reading.start == "printed-pose":
        qp = plant.inverse_kinematics(PAPER_PRINTED_POSE)[:3]
    return plant.initial_state(preload=preload, q_p=qp)


@dataclass
class Loop:
    """The blocks of one closed loop (see :func:`build_loop`)."""

    system: ct.InterconnectedSystem
    plant: Elastic2RRR
    sim_plant: ct.NonlinearIOSystem
    model: Elastic2RRR
    tracker: SDREController
    reference: ct.NonlinearIOSystem
    case: Case
    reading: Reading
    method: str
    dt: float
    substeps: int


class _ReportingUpdate:
    """An update function that reports ``t`` first (picklable, unlike a
    closure, when `callback` is)."""

    def __init__(self, updfcn, callback):
        self.updfcn, self.callback = updfcn, callback

    def __call__(self, t, x, u, params):
        self.callback(t)
        return self.updfcn(t, x, u, params)


def _with_progress(sys, callback):
    """Copy of `sys` whose update function reports ``t`` to `callback`."""
    return ct.nlsys(_ReportingUpdate(sys.updfcn, callback), sys.outfcn,
                    inputs=sys.input_labels, outputs=sys.output_labels,
                    states=sys.state_labels, params=sys.params, dt=sys.dt,
                    name=sys.name)


def _controlled_plant(case, reading, method, dt, on_failure, diagnostics,
                      warm_start=None):
    """Plant, model, tracker, reference names and output scale of a loop."""
    if method not in _METHODS:
        raise SDREArgumentError(
            f"method must be one of {_METHODS}; received {method!r}")
    plant = make_plant(reading)
    model = make_model(case, reading)
    H, names, scale = tracked_output(reading, model)
    Q, R = weights(case)
    Q = reading.q_scale * Q
    ctrl_dt = float(dt) if method == "rk4" else 0
    tracker = sdre_tracker(model, Q, R, H=H, reference_names=names,
                           dt=ctrl_dt, name="sdre_tracker",
                           on_failure=on_failure, diagnostics=diagnostics,
                           warm_start=warm_start)
    return plant, model, tracker, names, scale


def build_loop(case: Union[str, Case] = "nominal",
               reading: Union[str, Reading, None] = None, *,
               method: str = "rk4", dt: float = PAPER_DT,
               substeps: int = DEFAULT_SUBSTEPS,
               progress: Optional[Callable[[float], object]] = None,
               T: float = MOTION_PERIOD, on_failure: str = "raise",
               diagnostics: Union[bool, str] = "full",
               warm_start: Optional[bool] = None) -> Loop:
    """Build the closed loop of one case of the paper.

    Parameters
    ----------
    case : str or Case
        ``'nominal'`` or ``'model-error'``.
    reading : str or Reading, optional
        Interpretation of the open choices; default
        :data:`sdrectl.paper.cases.DEFAULT_READING`.
    method : {'rk4', 'adaptive'}, optional
        Paper's fixed-step sample-and-hold scheme, or continuous time.
    dt : float, optional
        Control sample and RK4 step, s (``method='rk4'``).
    substeps : int, optional
        RK4 steps per sample.
    progress : callable, optional
        Called with the simulation time at every plant update.
    T : float, optional
        Motion period of the reference.
    on_failure : str, optional
        Tracker policy on a failed solve or pointwise check.
    diagnostics : bool or {'lean', 'full'}, optional
        Pointwise diagnostics logged at every solve; default ``'full'``, so
        that the reproduction reports the naive Krylov rank and the PBH
        margin of every mode beside the sound tests.
    warm_start : bool or None, optional
        Warm-started Riccati solves in the tracker (see
        :func:`sdrectl.sdre_tracker`).  Default None, the tracker's default:
        warm-started where the compiled kernels are on, the cold SLICOT
        solve otherwise.  Both give the reproduction's figures to about
        1e-10 relative (``tests/test_paper_loop.py``).

    Returns
    -------
    Loop
    """
    case, reading = get_case(case), get_reading(reading)
    plant, model, tracker, names, scale = _controlled_plant(
        case, reading, method, dt, on_failure, diagnostics, warm_start)
    ctrl_dt = float(dt) if method == "rk4" else 0
    ref_scale = scale.copy()
    if reading.rate_reference == "zero":
        ref_scale[3:] = 0.0
    reference = reference_block(names, space=reading.space, plant=plant, T=T,
                                scale=ref_scale, dt=ctrl_dt, name="reference")
    sim_plant = (discretize(plant, float(dt), method="rk4",
                            substeps=int(substeps), name="plant")
                 if method == "rk4" else plant)
    if progress is not None:
        sim_plant = _with_progress(sim_plant, progress)
    outputs = (list(plant.state_labels) + list(plant.input_labels)
               + list(names))
    system = interconnect([sim_plant, tracker, reference], outputs=outputs,
                          name=f"paper_{case.name}")
    return Loop(system, plant, sim_plant, model, tracker, reference, case,
                reading, method, float(dt), int(substeps))


@dataclass
class SimulationResult:
    """Time histories and bookkeeping of one closed-loop run.

    Attributes
    ----------
    t : ndarray (N,)
    x : ndarray (12, N)
        Plant state.
    u : ndarray (3, N)
        Torques, Nm.
    z : ndarray (6, N)
        Reference fed to the tracker (tracker units).
    pose, pose_ref : ndarray (3, N)
        Actual and reference ``(x_P, y_P, θ135)``, m, m, rad.
    deflection : ndarray (3, N)
        ``q_p − φ``, rad.
    log : DiagnosticsLog or None
        Pointwise diagnostics of every solve, time-sorted (None for a
        controller that keeps no log: the LQR and PD baselines of
        :mod:`sdrectl.paper.compare`).
    nsolves, nevals, nsteps : int
        Riccati solves, controller evaluations, time points.
    wall_time : float
        Seconds spent in ``ct.input_output_response``.
    """

    case: Case
    reading: Reading
    method: str
    dt: float
    substeps: int
    t: np.ndarray
    x: np.ndarray
    u: np.ndarray
    z: np.ndarray
    pose: np.ndarray
    pose_ref: np.ndarray
    deflection: np.ndarray
    log: Optional[DiagnosticsLog]
    nsolves: int
    nevals: int
    nsteps: int
    wall_time: float
    x0: Optional[np.ndarray] = field(default=None)
    on_reference: bool = False

    @property
    def real_time_factor(self) -> float:
        """Simulated seconds per wall-clock second."""
        return float(self.t[-1] - self.t[0]) / max(self.wall_time, 1e-12)


def _positive(name, received):
    try:
        value = float(received)
    except (TypeError, ValueError):
        raise SDREArgumentError(
            f"{name} must be a positive number of seconds; received "
            f"{received!r}") from None
    if not np.isfinite(value) or value <= 0:
        raise SDREArgumentError(
            f"{name} must be a positive, finite number of seconds; received "
            f"{received!r}")
    return value


def _time_grid(t_final, dt):
    """The sample times ``0, dt, ..., t_final``.

    Examples
    --------
    >>> from sdrectl.paper.loop import _time_grid
    >>> _time_grid(0.03, 0.01).round(3).tolist()
    [0.0, 0.01, 0.02, 0.03]
    >>> _time_grid(1.0, 0)
    Traceback (most recent call last):
    ...
    sdrectl.exceptions.SDREArgumentError: dt must be a positive, finite number of seconds; received 0
    """
    t_final, dt = _positive("t_final", t_final), _positive("dt", dt)
    ratio = t_final / dt
    if not np.isfinite(ratio) or ratio > _MAX_SAMPLES:
        raise SDREArgumentError(
            f"t_final / dt = {ratio:.3g} samples (t_final {t_final!r} s, dt "
            f"{dt!r} s): more than {_MAX_SAMPLES:.0e} cannot be simulated")
    nsteps = int(round(ratio))
    if nsteps < 1 or not np.isclose(nsteps * dt, t_final, rtol=0,
                                    atol=1e-9 * max(1.0, t_final)):
        raise SDREArgumentError(
            f"t_final ({t_final!r} s) must be a positive multiple of the "
            f"sample time dt ({dt!r} s)")
    return np.arange(nsteps + 1) * dt


def simulate(case: Union[str, Case] = "nominal",
             reading: Union[str, Reading, None] = None, *,
             t_final: float = DEFAULT_T_FINAL, method: str = "rk4",
             dt: float = PAPER_DT, substeps: int = DEFAULT_SUBSTEPS,
             progress: Optional[Callable[[float], object]] = None,
             on_reference: bool = False, rtol: float = 1e-7,
             atol: float = 1e-9, **kwargs: Any) -> SimulationResult:
    """Run one case of the paper and return its time histories.

    Parameters
    ----------
    case, reading, method, dt, substeps, progress
        As for :func:`build_loop`.
    t_final : float, optional
        Horizon, s; a multiple of `dt`.
    on_reference : bool, optional
        Start at the reference's initial pose instead of the paper's initial
        configuration (the companion run of :mod:`sdrectl.paper.metrics`).
    rtol, atol : float, optional
        Tolerances of ``solve_ivp`` (RK45) for ``method='adaptive'``.
    **kwargs
        Passed to :func:`build_loop`.

    Returns
    -------
    SimulationResult

    Examples
    --------
    >>> from sdrectl.paper.loop import simulate
    >>> run = simulate('nominal', t_final=0.05)
    >>> run.x.shape, run.nsteps, run.nsolves
    ((12, 6), 6, 6)
    """
    t_eval = _time_grid(t_final, dt)
    if isinstance(substeps, bool) or not isinstance(
            substeps, (int, np.integer)) or substeps < 1:
        raise SDREArgumentError(
            f"substeps must be a positive integer; received {substeps!r}")
    loop = build_loop(case, reading, method=method, dt=dt, substeps=substeps,
                      progress=progress, **kwargs)
    x0 = initial_state(loop.plant, loop.reading, on_reference)
    loop.tracker.reset()
    options = {}
    if method == "adaptive":
        options = dict(t_eval=t_eval, solve_ivp_method="RK45",
                       solve_ivp_kwargs=dict(rtol=rtol, atol=atol))
    start = time.perf_counter()
    resp = ct.input_output_response(loop.system, t_eval, X0=x0, **options)
    wall = time.perf_counter() - start
    if method == "adaptive" and not resp.success:
        raise RuntimeError(f"adaptive integration failed: {resp.message}")
    return _result(loop, resp, wall, x0, on_reference)


def _result(loop, resp, wall, x0, on_reference):
    plant = loop.plant
    t = np.asarray(resp.time, dtype=float)
    y = np.asarray(resp.outputs, dtype=float)
    x, u, z = y[:12], y[12:15], y[15:21]
    pose = plant._task_poses(x)
    pose_ref = reference_pose(t, MOTION_PERIOD)
    deflection = x[:3] - x[6:9]
    log = loop.tracker.log.sorted()
    return SimulationResult(
        loop.case, loop.reading, loop.method, loop.dt, loop.substeps, t, x,
        u, z, pose, pose_ref, deflection, log, loop.tracker.nsolves,
        loop.tracker.nevals, t.size, wall, np.asarray(x0), on_reference)


def steady_state_offset(run, tol=1e-6, maxiter=20):
    """Pose error of the closed loop's equilibrium near a run's final state.

    The SDRE tracker of Eqs. (50)–(52) has no integral action, so a pose held
    against gravity keeps an offset: the loop settles where
    ``F(x) = f(x) + B(x) u(x, z_f) = 0`` with the final reference ``z_f``,
    not at ``y = z_f``.  This solves ``F(x) = 0`` for the *plant* (with the
    tracker and its own model inside ``u``, so the model-error case is
    included) by Newton's method from the run's final state, with the
    Jacobian approximated by the frozen loop ``A(x) - B(x) K(x)``.  When the
    run has settled, its final error equals this offset, whatever the
    integrator.

    Parameters
    ----------
    run : SimulationResult
    tol : float, optional
        Accepted ``max |F(x)|`` (rad/s²).
    maxiter : int, optional
        Newton iterations at most.

    Returns
    -------
    ndarray, shape (3,)
        Offset ``e = z - y`` of ``(x_P, y_P, θ135)`` in m, m, deg; NaN if
        the iteration does not reach `tol`.
    """
    # the plant and the tracker only: the reference block and the
    # interconnection of build_loop are not needed here
    plant, _, tracker, _, _ = _controlled_plant(
        get_case(run.case), get_reading(run.reading), run.method, run.dt,
        "raise", False)
    zf = run.z[:, -1]
    x = np.array(run.x[:, -1], dtype=float)
    for _ in range(maxiter):
        residual = plant.dynamics(0.0, x, tracker.control(x, zf))
        if np.max(np.abs(residual)) <= tol:
            pose = plant.forward_kinematics(plant.full_configuration(x))
            return tracking_errors(np.reshape(pose, (3, 1)),
                                   run.pose_ref[:, -1:])[:, 0]
        K, _ = tracker.frozen_gains(x)
        A, B, _ = plant.sdc(x)
        x = x - np.linalg.solve(A - B @ K, residual)
    return np.full(3, np.nan)
