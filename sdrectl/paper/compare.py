"""Beyond the paper: its two cases run with better controllers, side by side.

:func:`compare` is what ``sdrectl compare`` calls.  Every controller is run
on the paper's two cases from the paper's initial state, with the paper's
0.01 s RK4 sample-and-hold loop (:func:`sdrectl.discretize`) and the
paper's reference (Eqs. 104–107), and scored with the figures and the
definitions of ``sdrectl reproduce`` (:mod:`.metrics`: the settling window
comes from the start-up transient, run minus a companion run started on the
reference).  Each loop is built from python-control blocks joined by signal
name through ``ct.interconnect`` and run by ``ct.input_output_response``.

Controllers (:data:`CONTROLLERS`)
---------------------------------
``paper``
    The tracker of Eqs. (50)–(52) (``feedfwd_pattern='refgain'``) with the
    paper's weights: what ``sdrectl reproduce`` runs.
``sdre-trajgen``
    ``u = u_d - K(x) (x - x_d)``: the feedforward ``x_d``, ``u_d`` of
    :func:`sdrectl.paper.reference.paper_feedforward`, computed on the
    *controller's* model (so it is 10 % wrong in the model-error case), with
    the torque averaged over each held sample (``sampling='zoh'``).
``sdre-trajgen-integral``
    The same with integral action on the three actuated joint angles.
``sdre-trajgen-integral-sampled``
    The same with the sampled-data design: the frozen pair discretized for
    the zero-order hold and the discrete Riccati equation.
``lqr-initial``
    One LQR gain designed at the initial desired state ``x_d(0)`` with the
    same weights and the same feedforward, through python-control's own
    ``ct.create_statefbk_iosystem(..., feedfwd_pattern='trajgen')``.
``pd-gravity``
    Motor-side PD on ``φ_d - φ`` with the same feedforward, which contains
    the gravity compensation (the classic elastic-joint design).

Sensing (:data:`SENSING`)
-------------------------
Every row above sees the robot's whole state exactly (``sensing='full'``).
The rows ``<recommended>+encoders``, ``+encoders-ekf`` and ``+motor`` run
the recommended tracker on what a real robot measures
(:func:`sdrectl.sensors.sensor`): 17-bit encoders (2¹⁷ counts per
revolution, :data:`ENCODER_RESOLUTION` ≈ 4.8e-5 rad) with one count RMS of
white noise (:data:`NOISE_SEED`), on the three driven links and the three
motors (``encoders``) or on the motors only (``motor``); the rest of the
state is estimated by :func:`sdrectl.sdre_estimator` (the SDRE filter,
differential form; ``-ekf``: the extended Kalman filter) on the
controller's model, and the controller reads the estimate.  The noise
covariances are chosen once (:func:`estimator_weights`), from the sensors
and the model error, not per case.

Weights
-------
All SDRE variants and the LQR use ``R = I3`` and the case's own ``Q`` of
the paper (``diag(q I3, I3)`` on ``[q_p, q̇_p]``) times one factor,
:data:`Q_FACTOR`, the same for both cases; integral action adds
:data:`Q_INTEGRAL` on the integrated angle errors.  They were chosen once,
on the nominal case, for the peak start-up torque to stay below the
paper's, not per case and not on the printed errors.
"""

import copy
import json
import os
import time
from dataclasses import dataclass
from typing import Any, Callable, Mapping, Optional, Sequence, Union

import numpy as np
import control as ct

from .._io import (atomic_savefig, atomic_write_json, atomic_write_text,
                   locked_directory, staged_outputs)
from .._typing import StrPath
from .._workers import run_tasks
from ..controllers import sdre_tracker
from ..discretize import discretize
from ..exceptions import SDREArgumentError, SDREError
from ..interconnect import interconnect
from ..log import DiagnosticsLog
from ..plants.rrr2 import Elastic2RRR, precompile_for_workers
from ..plants.trajectory import feedforward_block
from .cases import PAPER_RESULTS, Case, get_case, get_reading, weights
from .loop import (DEFAULT_T_FINAL, PAPER_DT, SimulationResult, _time_grid,
                   build_loop, initial_state, make_model, make_plant,
                   tracked_output)
from .metrics import compute_metrics, tracking_errors
from .reference import MOTION_PERIOD, paper_feedforward, reference_pose

__all__ = ["SPECS", "CONTROLLERS", "RECOMMENDED", "Q_FACTOR", "Q_INTEGRAL",
           "HIGH_GAIN", "U_MAX", "PD_GAINS", "SENSING", "SENSED",
           "ENCODER_COUNTS", "ENCODER_RESOLUTION", "ENCODER_NOISE",
           "TORQUE_UNCERTAINTY", "NOISE_SEED", "estimator_weights",
           "SensedResult",
           "compare", "run_controller", "compare_case", "build_compare_loop",
           "write_compare"]

Q_FACTOR = 30.0
"""Factor on the paper's ``Q`` for the trajgen SDRE and the LQR baseline."""

Q_INTEGRAL = 1e5
"""Weight on each integrated actuated-angle error, 1/(rad² s²)."""

HIGH_GAIN = (100.0, 1e6)
"""``(Q factor, integral weight)`` of the saturated, sampled-data design."""

U_MAX = 60.0
"""Torque limit [Nm] of the saturated design: a saturation block after the
controller, whose limits the controller knows for its anti-windup."""

PD_GAINS = (300.0, 30.0)
"""Motor-side PD gains ``(K_p [Nm/rad], K_d [Nm s/rad])``: a 20 rad/s,
critically damped loop on the reflected rotor inertia ``I^r r² ≈ 0.7-0.9
kg m²``."""

SPECS: dict[str, dict[str, Any]] = {
    "paper": dict(kind="paper"),
    "sdre-trajgen": dict(kind="sdre", integral=False, design="continuous",
                         q_factor=Q_FACTOR),
    "sdre-trajgen-integral": dict(kind="sdre", integral=True,
                                  design="continuous", q_factor=Q_FACTOR,
                                  q_integral=Q_INTEGRAL),
    "sdre-trajgen-integral-sampled": dict(kind="sdre", integral=True,
                                          design="sampled",
                                          q_factor=Q_FACTOR,
                                          q_integral=Q_INTEGRAL),
    "sdre-trajgen-integral-sampled-sat": dict(
        kind="sdre", integral=True, design="sampled", q_factor=HIGH_GAIN[0],
        q_integral=HIGH_GAIN[1], u_max=U_MAX),
    "lqr-initial": dict(kind="lqr", q_factor=Q_FACTOR),
    "pd-gravity": dict(kind="pd", gains=PD_GAINS),
}
"""Every controller of the comparison and its settings."""

RECOMMENDED = "sdre-trajgen-integral-sampled-sat"
"""The controller ``sdrectl compare`` recommends (see the README)."""

# ---------------------------------------------------------------- sensing
SENSING: dict[str, Optional[tuple[str, ...]]] = {
    "full": None,
    "encoders": ("theta1", "theta2", "theta3", "phi1", "phi2", "phi3"),
    "motor": ("phi1", "phi2", "phi3"),
}
"""Sensing set-ups: the plant outputs each one measures (None: the whole
state, exactly)."""

ENCODER_COUNTS = 2 ** 17
"""Counts per revolution of every encoder (17 bits)."""

ENCODER_RESOLUTION = 2 * np.pi / ENCODER_COUNTS
"""Angle of one encoder count, rad (4.79e-5)."""

ENCODER_NOISE = ENCODER_RESOLUTION
"""Standard deviation of each encoder's white noise, rad: one count RMS."""

TORQUE_UNCERTAINTY = 2.5
"""Standard deviation of the torque the estimator's model does not explain,
Nm per sample (the process noise, entering like the torques).  The 10 %
smaller model of the model-error case explains the motor accelerations of
a torque ``τ`` as those of ``τ / 0.9``: an 11 % torque error, 2.4 Nm at the
recommended tracker's RMS torque of 21.7 Nm (its link-side equations scale
as a whole and are exact).  Rounded up to 2.5 Nm and used in both cases."""

NOISE_SEED = 2015
"""Seed of the encoder noise (:func:`sdrectl.sensors.noise`): every sensed
run, and its companion, sees the same noise sequences."""

_INITIAL_STD = {"angle": 4e-3, "rate": 1e-2}
"""Initial standard deviation of an unmeasured angle (rad: the static
spring deflection ``|τ_g| / k`` ≈ 20 Nm / 5000 Nm/rad an estimator cannot
know without a link encoder) and of every rate (rad/s: the robot starts at
rest, known to about the encoders' resolution per sample)."""

SENSED: dict[str, dict[str, Any]] = {
    f"{RECOMMENDED}+encoders": dict(sensing="encoders", estimator="sdre"),
    f"{RECOMMENDED}+encoders-ekf": dict(sensing="encoders", estimator="ekf"),
    f"{RECOMMENDED}+motor": dict(sensing="motor", estimator="sdre"),
}
"""The recommended tracker under each sensing set-up with an estimator:
``estimator='sdre'`` is :func:`sdrectl.sdre_estimator` on the SDC pair,
``'ekf'`` the same block with ``jacobian=True``."""

SPECS.update({name: dict(SPECS[RECOMMENDED], **extra)
              for name, extra in SENSED.items()})

CONTROLLERS = tuple(SPECS)

_LEGENDS = {
    "paper": "paper: Eqs. 50-52 (refgain)",
    "sdre-trajgen": "SDRE trajgen",
    "sdre-trajgen-integral": "SDRE trajgen + integral",
    "sdre-trajgen-integral-sampled": "SDRE trajgen + integral, sampled-data",
    "sdre-trajgen-integral-sampled-sat": "SDRE trajgen + integral, "
                                         "sampled-data, high gain, saturated",
    "lqr-initial": "LQR at x_d(0), same feedforward",
    "pd-gravity": "motor PD + feedforward",
    f"{RECOMMENDED}+encoders": "recommended, link + motor encoders, "
                                 "SDRE filter",
    f"{RECOMMENDED}+encoders-ekf": "recommended, link + motor encoders, EKF",
    f"{RECOMMENDED}+motor": "recommended, motor encoders, SDRE filter",
}

_ACTUATED_ANGLES = np.hstack([np.eye(3), np.zeros((3, 9))])

# progress(index, total, task, failure message or None), as each run ends
_Progress = Callable[[int, int, dict[str, Any], Optional[str]], object]


class _MotorPD:
    """``u = u_d + K_p (φ_d - φ) + K_d (φ̇_d - φ̇)``: picklable output function."""

    def __init__(self, kp, kd, n=3):
        self.kp, self.kd, self.n = float(kp), float(kd), int(n)

    def __call__(self, t, x, u, params):
        n = self.n
        u = np.asarray(u, dtype=float)
        xd, ud, x = u[:4 * n], u[4 * n:5 * n], u[5 * n:]
        return (ud + self.kp * (xd[2 * n:3 * n] - x[2 * n:3 * n])
                + self.kd * (xd[3 * n:] - x[3 * n:]))


def _no_update(t, x, u, params):
    return np.zeros(0)


def _weights(case, spec):
    Q, R = weights(case)
    Q = spec["q_factor"] * Q
    if spec.get("integral"):
        Q = np.block([[Q, np.zeros((6, 3))],
                      [np.zeros((3, 6)), spec["q_integral"] * np.eye(3)]])
    return Q, R


def _feedforward(model, t):
    xd, ud = paper_feedforward(model, t, MOTION_PERIOD, sampling="zoh")
    return feedforward_block(t, xd, ud, dt=PAPER_DT, name="trajgen"), xd


def _saturation(u_max, names):
    return ct.nlsys(_no_update, _Saturation(u_max),
                    inputs=[f"{s}_cmd" for s in names], outputs=list(names),
                    states=0, dt=PAPER_DT, name="saturation")


class _Saturation:
    """``clip(u, -u_max, u_max)``: picklable output function."""

    def __init__(self, u_max):
        self.u_max = float(u_max)

    def __call__(self, t, x, u, params):
        return np.clip(np.asarray(u, dtype=float), -self.u_max, self.u_max)


def _controller_blocks(name, spec, case, model, sim_plant, xd0):
    """The controller (and saturation) blocks of one controller spec."""
    H, _, _ = tracked_output(get_reading(None), model)
    kind = spec["kind"]
    if kind == "sdre":
        Q, R = _weights(case, spec)
        u_max = spec.get("u_max")
        names = list(model.input_labels)
        ctrl = sdre_tracker(
            model, Q, R, H=H, feedfwd_pattern="trajgen", dt=PAPER_DT,
            integral_action=_ACTUATED_ANGLES if spec["integral"] else None,
            design=spec["design"], name="controller",
            on_failure=spec.get("on_failure", "raise"),
            u_limits=None if u_max is None else (-u_max, u_max),
            outputs=None if u_max is None else [f"{s}_cmd" for s in names])
        return [ctrl] + ([] if u_max is None else [_saturation(u_max, names)])
    if kind == "lqr":
        Q, R = _weights(case, spec)
        if callable(H):
            raise SDREArgumentError(
                "the LQR baseline weighs a constant output map, that of a "
                "joint-space default reading; this one is task-space")
        A, B, _ = model.sdc(xd0)
        K, _, _ = ct.lqr(A, B, H.T @ Q @ H, R)
        ctrl, _ = ct.create_statefbk_iosystem(
            sim_plant, K, feedfwd_pattern="trajgen", name="controller")
        return [ctrl]
    if kind == "pd":
        n = model.ninputs
        inputs = ([f"xd[{i}]" for i in range(4 * n)]
                  + [f"ud[{i}]" for i in range(n)]
                  + list(model.state_labels))
        kp, kd = spec["gains"]
        return [ct.nlsys(_no_update, _MotorPD(kp, kd, n=n),
                         inputs=inputs, outputs=list(model.input_labels),
                         states=0, dt=PAPER_DT, name="controller")]
    raise SDREArgumentError(f"unknown controller kind {kind!r}")


def _sensing(spec):
    """The measured plant outputs of a spec's sensing set-up (None: all)."""
    name = spec.get("sensing", "full")
    if name not in SENSING:
        raise SDREArgumentError(
            f"unknown sensing {name!r}; choose from {list(SENSING)}")
    return SENSING[name]


def _reading_estimates(model):
    """A copy of `model` with its states named ``xhat[i]``: a controller
    built on it reads the estimator's outputs instead of the plant's."""
    renamed = copy.copy(model)
    renamed.set_states([f"xhat[{i}]" for i in range(model.nstates)])
    return renamed


def estimator_weights(sensor: Any, model: Elastic2RRR
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``QN``, ``RN`` and ``P0`` of the estimator behind `sensor`.

    * ``RN = diag(σ² + q²/12)``: each encoder's noise (one count RMS) and
      rounding (:meth:`sdrectl.sensors.Sensor.variance`).
    * ``QN = TORQUE_UNCERTAINTY² I3``: a torque per sample that the model
      does not explain, entering as the torques do (``G = B(x̂)``, the
      estimator's default; see :data:`TORQUE_UNCERTAINTY`).
    * ``P0``: diagonal; a measured angle has the variance of its reading,
      an unmeasured one and every rate those of :data:`_INITIAL_STD`.

    Examples
    --------
    >>> import numpy as np
    >>> from sdrectl.paper import compare as C
    >>> from sdrectl.paper.loop import make_model
    >>> from sdrectl.sensors import sensor
    >>> model = make_model('nominal')
    >>> enc = sensor(model, C.SENSING['motor'],
    ...              resolution=C.ENCODER_RESOLUTION,
    ...              noise_std=C.ENCODER_NOISE)
    >>> QN, RN, P0 = C.estimator_weights(enc, model)
    >>> QN.shape, RN.shape, float(np.sqrt(QN[0, 0]))
    ((3, 3), (3, 3), 2.5)
    >>> np.sqrt(np.diag(P0)[[0, 6]]).round(7).tolist()  # theta1, phi1
    [0.004, 4.99e-05]
    """
    QN = TORQUE_UNCERTAINTY ** 2 * np.eye(model.ninputs)
    RN = np.diag(sensor.variance())
    labels = list(model.state_labels)
    n = model.ninputs
    p0 = np.full(4 * n, _INITIAL_STD["rate"] ** 2)
    p0[:n] = p0[2 * n:3 * n] = _INITIAL_STD["angle"] ** 2
    for name, var in zip(sensor.measured, sensor.variance()):
        p0[labels.index(name)] = var
    return QN, RN, np.diag(p0)


def _sensing_blocks(spec, model, sim_plant):
    """The encoders and the estimator of a sensed spec (none for 'full')."""
    measured = _sensing(spec)
    if measured is None:
        return []
    from ..estimator import sdre_estimator
    from ..sensors import measured_model, sensor
    enc = sensor(sim_plant, list(measured), resolution=ENCODER_RESOLUTION,
                 noise_std=ENCODER_NOISE, dt=PAPER_DT, name="encoders")
    QN, RN, P0 = estimator_weights(enc, model)
    est_model = discretize(measured_model(model, enc), PAPER_DT,
                           method="rk4", name="estimator_model")
    est = sdre_estimator(est_model, QN, RN, P0,
                         jacobian=spec.get("estimator") == "ekf",
                         on_failure=spec.get("on_failure", "raise"),
                         name="estimator")
    return [enc, est]


def _initial_estimate(enc, plant, x0, first_noise):
    """The estimator's start: the first reading of each encoder, the
    unmeasured link angles at the read motor angles (unloaded springs),
    every rate zero (the robot starts at rest)."""
    labels = list(plant.state_labels)
    reading = enc.measurement.read(np.concatenate(
        [[x0[labels.index(m)] for m in enc.measured], first_noise]))
    xhat = np.zeros_like(x0)
    n = plant.ninputs
    measured = dict(zip(enc.measured, reading))
    for i in range(n):
        phi = measured[f"phi{i + 1}"]
        xhat[2 * n + i] = phi
        xhat[i] = measured.get(labels[i], phi)
    return xhat


def _loop_start(system, plant, x0, t):
    """Initial state and input (the encoder noise) of a compare loop."""
    blocks = {sys.name: sys for sys in system.syslist}
    enc, est = blocks.get("encoders"), blocks.get("estimator")
    if enc is None:
        return np.concatenate([x0, np.zeros(system.nstates - x0.size)]), 0.0
    from ..sensors import noise
    U = noise(t, enc, NOISE_SEED)
    X0 = []
    for sys in system.syslist:
        if sys is est:
            X0.append(est.initial_state(_initial_estimate(enc, plant, x0,
                                                          U[:, 0])))
        else:
            X0.append(x0 if sys.name == "plant" else np.zeros(sys.nstates))
    return np.concatenate(X0), U


def _spec(name, overrides=None):
    if name not in SPECS:
        raise SDREArgumentError(
            f"unknown controller {name!r}; choose from {list(SPECS)}")
    return dict(SPECS[name], **(overrides or {}))


def _check_settings(controllers, t_final):
    """Refuse unknown controllers and a horizon that is not a whole number of
    samples here, not as runs that fail one by one."""
    _time_grid(t_final, PAPER_DT)
    for name in controllers:
        _spec(name)


def build_compare_loop(name: str, case: Union[str, Case] = "nominal",
                       t_final: float = DEFAULT_T_FINAL,
                       overrides: Optional[Mapping[str, Any]] = None,
                       model: Optional[Elastic2RRR] = None
                       ) -> tuple[ct.InterconnectedSystem, Elastic2RRR,
                                  ct.InputOutputSystem]:
    """The closed loop of controller `name` on one case of the paper.

    Parameters
    ----------
    name : str
        A key of :data:`SPECS`.
    case : str
    t_final : float
        Horizon of the feedforward, s.
    overrides : dict, optional
        Changes to the controller's spec (weights, limits, ``on_failure``).
    model : Elastic2RRR, optional
        The controller's model (and the model the feedforward inverts);
        default the case's (:func:`sdrectl.paper.loop.make_model`).

    Returns
    -------
    system : control.InterconnectedSystem
        Outputs: the plant's 12 states, then its 3 torques (then, with
        sensing, the 12 estimates ``xhat[i]``); inputs: none (with sensing,
        the encoders' noise inputs ``n[i]``, standard white sequences).
    plant, controller : the simulated robot and the controller block
    """
    case = get_case(case)
    spec = _spec(name, overrides)
    if spec["kind"] == "paper":
        if model is not None:
            raise SDREArgumentError(
                "the 'paper' loop builds its own model; use the robustness "
                "family's 'paper' controller for a sampled one")
        loop = build_loop(case)
        outputs = list(loop.plant.state_labels) + list(loop.plant.input_labels)
        system = interconnect(
            [loop.sim_plant, loop.tracker, loop.reference], outputs=outputs,
            name=f"compare_paper_{case.name}")
        return system, loop.plant, loop.tracker
    plant = make_plant()
    model = make_model(case) if model is None else model
    sim_plant = discretize(plant, PAPER_DT, method="rk4", name="plant")
    t = _time_grid(t_final, PAPER_DT)
    ff, xd = _feedforward(model, t)
    sensing = _sensing_blocks(spec, model, sim_plant)
    blocks = _controller_blocks(
        name, spec, case, _reading_estimates(model) if sensing else model,
        sim_plant, xd[:, 0])
    outputs = list(plant.state_labels) + list(plant.input_labels)
    if sensing:
        outputs += list(sensing[1].output_labels)
    system = interconnect([sim_plant, ff] + blocks + sensing, outputs=outputs,
                          inputs=sensing[0].noise_labels if sensing else None,
                          name=f"compare_{name}_{case.name}")
    return system, plant, blocks[0]


@dataclass
class _Run:
    result: SimulationResult
    failed: str


def run_controller(name: str, case: Union[str, Case] = "nominal", *,
                   on_reference: bool = False,
                   t_final: float = DEFAULT_T_FINAL,
                   overrides: Optional[Mapping[str, Any]] = None
                   ) -> tuple[Optional[SimulationResult], Optional[str]]:
    """Simulate one controller on one case; a failure is reported, not raised.

    Returns
    -------
    (SimulationResult or None, str or None)
        The run, and the failure message (None if it ran to the end).
    """
    case = get_case(case)
    try:
        system, plant, ctrl = build_compare_loop(name, case, t_final,
                                                 overrides)
        x0 = initial_state(plant, None, on_reference)
        t = _time_grid(t_final, PAPER_DT)
        X0, U = _loop_start(system, plant, x0, t)
        start = time.perf_counter()
        resp = ct.input_output_response(system, t, U, X0=X0)
        wall = time.perf_counter() - start
    except (SDREError, ArithmeticError, ValueError) as exc:
        return None, f"{type(exc).__name__}: {exc}"
    y = np.asarray(resp.outputs, dtype=float)
    x, u = y[:12], y[12:15]
    pose = np.column_stack([plant.task_pose(xi) for xi in x.T])
    log = getattr(ctrl, "log", None)
    run = SensedResult(
        case, get_reading(None), "rk4", PAPER_DT, 1, t, x, u,
        np.zeros((0, t.size)), pose, reference_pose(t, MOTION_PERIOD),
        x[:3] - x[6:9], log, getattr(ctrl, "nsolves", 0),
        getattr(ctrl, "nevals", 0), t.size, wall, x0, on_reference,
        estimate=y[15:27] if y.shape[0] > 15 else None,
        estimator_log=_estimator_log(system))
    return run, None


def _estimator_log(system):
    est = {sys.name: sys for sys in system.syslist}.get("estimator")
    return None if est is None else est.log.sorted()


@dataclass
class SensedResult(SimulationResult):
    """A compare run; `estimate` is the estimator's ``x̂`` (12, N) and
    `estimator_log` its log, None with exact full-state feedback."""

    estimate: Optional[np.ndarray] = None
    estimator_log: Optional[DiagnosticsLog] = None


def _rms(u):
    return float(np.sqrt(np.mean(np.asarray(u) ** 2)))


def _triple(block):
    return [block["x"], block["y"], block["orientation_deg"]]


def _entry(run, companion, failed):
    if failed is not None:
        return {"max_error_after_settling": None, "final_error": None,
                "peak_startup_torque": None, "rms_torque": None,
                "riccati_solves": None, "wall_time": None, "failed": failed}
    m = compute_metrics(run, companion)
    return {
        "max_error_after_settling": _triple(m["max_error_after_settling"]),
        "final_error": _triple(m["final_error"]),
        "peak_startup_torque": m["peak_startup_torque"],
        "rms_torque": _rms(run.u),
        "riccati_solves": int(run.nsolves),
        "wall_time": float(run.wall_time),
        "failed": None,
        "t_settle": m["settling"]["t_settle"],
        "max_error_from_1s": _triple(m["max_error_by_window_start"]["1"])
        if "1" in m["max_error_by_window_start"] else None,
        "real_time_factor": float(run.real_time_factor),
    }


def _sensing_entry(name, run):
    """The ``sensing`` keys of a row: set-up, estimator, estimation error.

    ``estimation_error``: the RMS from 1 s on and the final value of
    ``x̂ - x`` for each of the 12 states; ``rms_error_last_1s``: the RMS
    tracking error ``(x, y, θ)`` in m, m, deg over the last second (the
    noise floor); ``min_detectability_margin``: the
    smallest PBH detectability margin of ``(C, A(x̂))`` in the estimator's
    log (how close the weakest mode came to unobservable).
    """
    spec = SPECS[name]
    entry: dict[str, Any] = {"sensing": spec.get("sensing", "full"),
                             "estimator": spec.get("estimator")}
    if run is None or run.estimate is None:
        return entry
    # with noisy readings the last sample's error is one draw of the
    # noise floor: the RMS over the last second says how large it is
    last = run.t >= run.t[-1] - 1.0
    e = tracking_errors(run.pose, run.pose_ref)[:, last]
    entry["rms_error_last_1s"] = np.sqrt(np.mean(e ** 2, axis=1)).tolist()
    err = run.estimate - run.x
    late = run.t >= 1.0 if run.t[-1] >= 1.0 else slice(None)
    entry["estimation_error"] = {
        "states": list(make_plant().state_labels),
        "rms_from_1s": np.sqrt(np.mean(err[:, late] ** 2, axis=1)).tolist(),
        "final": err[:, -1].tolist()}
    log = run.estimator_log
    column = "measurement_detectability_margin"
    if log is not None and len(log) and column in log.columns:
        entry["min_detectability_margin"] = float(np.nanmin(
            log.column(column)))
    return entry


def _task(task):
    run, failed = run_controller(**task)
    if run is not None and run.log is not None:
        run.log = run.log.sorted()      # a plain table: cheap to send back
    return run, failed


def _label(task):
    return f"{task['name']} on {task['case']}" + (
        " (companion)" if task["on_reference"] else "")


def compare_case(case: Union[str, Case],
                 controllers: Sequence[str] = CONTROLLERS, *,
                 t_final: float = DEFAULT_T_FINAL, jobs: int = 1,
                 progress: Optional[_Progress] = None,
                 overrides: Optional[Mapping[str, Mapping[str, Any]]] = None
                 ) -> tuple[dict[str, dict[str, Any]],
                            dict[str, Optional[SimulationResult]]]:
    """Run every controller (and its companion) on one case.

    Returns
    -------
    entries : dict
        ``{controller: entry}`` with the keys of ``compare.json``.
    runs : dict
        ``{controller: SimulationResult or None}``.
    """
    case = get_case(case)
    _check_settings(controllers, t_final)
    tasks = []
    for name in controllers:
        for ref in (False, True):
            tasks.append(dict(name=name, case=case.name, on_reference=ref,
                              t_final=t_final,
                              overrides=(overrides or {}).get(name)))
    def report(index, result):
        if progress is not None:
            progress(index, len(tasks), tasks[index], result[1])

    precompile_for_workers(jobs, len(tasks))
    results = run_tasks(_task, tasks, jobs, on_result=report, label=_label)
    entries, runs = {}, {}
    for k, name in enumerate(controllers):
        (run, failed), (comp, comp_failed) = results[2 * k], results[2 * k + 1]
        failed = failed or (comp_failed and f"companion run: {comp_failed}")
        entries[name] = _entry(run, comp, failed)
        entries[name].update(_sensing_entry(name, run))
        runs[name] = run
    return entries, runs


def _printed(case):
    p = PAPER_RESULTS[case]
    return {"max_error_after_settling": _triple(p["max_error_after_settling"]),
            "final_error": _triple(p["final_error"]),
            "peak_startup_torque": p["peak_startup_torque"]}


def _factors(entry, printed):
    """``|paper| / |ours|`` for the seven printed errors (>1: ours smaller).

    None where our error is exactly zero (no finite factor).
    """
    if entry["failed"]:
        return None
    ours = entry["max_error_after_settling"] + entry["final_error"]
    paper = printed["max_error_after_settling"] + printed["final_error"]
    return [abs(p) / abs(o) if o != 0 else None for p, o in zip(paper, ours)]


def compare(cases: Sequence[str] = ("nominal", "model-error"),
            out_dir: StrPath = "compare", *,
            controllers: Sequence[str] = CONTROLLERS,
            t_final: float = DEFAULT_T_FINAL, jobs: int = 1,
            progress: Optional[_Progress] = None) -> dict[str, Any]:
    """Run the comparison and write ``compare.md``, ``compare.json``, plots.

    Parameters
    ----------
    cases : sequence of str
        Cases of the paper.
    out_dir : str or path
        Output directory (created, and locked while it is written).
    controllers : sequence of str
        Keys of :data:`SPECS` (default all).
    t_final : float
        Horizon, s: a multiple of the paper's sample time ``PAPER_DT``.
    jobs : int
        Worker processes.
    progress : callable, optional
        ``progress(index, total, task, failure)`` as each run ends.

    Returns
    -------
    dict
        The ``compare.json`` document.

    Raises
    ------
    sdrectl.SDREArgumentError
        An unknown case or controller, or a `t_final` that is not a
        positive multiple of ``PAPER_DT``, before anything runs.
    """
    for case in cases:
        get_case(case)
    _check_settings(controllers, t_final)
    document: dict[str, Any] = {
        "recommended": RECOMMENDED,
        "settings": {"dt": PAPER_DT, "integrator": "rk4",
                     "t_final": t_final,
                     "controllers": {n: SPECS[n] for n in controllers}},
        "cases": {}}
    all_runs = {}
    for case in cases:
        entries, runs = compare_case(case, controllers, t_final=t_final,
                                     jobs=jobs, progress=progress)
        printed = _printed(case)
        for entry in entries.values():
            entry["factor_vs_paper"] = _factors(entry, printed)
        document["cases"][case] = {"paper_printed": printed,
                                   "controllers": entries}
        all_runs[case] = runs
    write_compare(document, all_runs, out_dir)
    return document


def is_compare_output(name):
    """Whether `name` is a file ``sdrectl compare`` writes."""
    return name in ("compare.json", "compare.md") or (
        name.startswith("compare_") and name.endswith(("_errors.png",
                                                       "_estimation.png")))


# ---------------------------------------------------------------- outputs
_COLUMNS = ("max e_x after settling [m]", "max e_y after settling [m]",
            "max e_θ after settling [deg]", "final e_x [m]", "final e_y [m]",
            "final e_θ [deg]", "peak start-up torque [Nm]")


def _cell(v):
    if v is None:
        return "exact (0 error)"
    return f"{v:.3g}" if isinstance(v, float) else str(v)


def _row(label, values):
    cells = [_cell(v) for v in values]
    return "| " + " | ".join([label] + cells) + " |"


def compare_markdown(document):
    """The tables of ``compare.md``."""
    lines = ["# Beyond the paper: controllers side by side", "",
             "Each controller runs the paper's case from the paper's initial "
             "state in the paper's 0.01 s RK4 sample-and-hold loop; figures "
             "as in `sdrectl reproduce` (errors e = z − y, 'after settling' "
             "from the start-up transient of run minus companion run).  "
             "Factors are |paper| / |ours| (above 1: smaller than the "
             "paper's).", ""]
    for case, block in document["cases"].items():
        lines += [f"## {get_case(case).title}", "",
                  "| controller | " + " | ".join(_COLUMNS) + " | RMS torque "
                  "[Nm] | solves | wall [s] |",
                  "|---" * (len(_COLUMNS) + 4) + "|"]
        p = block["paper_printed"]
        lines.append(_row("paper (printed)",
                          p["max_error_after_settling"] + p["final_error"]
                          + [p["peak_startup_torque"], "", "", ""]))
        for name, e in block["controllers"].items():
            label = f"`{name}`" + (" (recommended)"
                                  if name == document["recommended"] else "")
            if e["failed"]:
                failed = e["failed"].replace("|", "\\|")  # not a column
                lines.append(f"| {label} | failed: {failed} |")
                continue
            lines.append(_row(label, e["max_error_after_settling"]
                              + e["final_error"]
                              + [e["peak_startup_torque"], e["rms_torque"],
                                 e["riccati_solves"], e["wall_time"]]))
        lines += ["", "Factor |paper| / |ours| per printed figure:", "",
                  "| controller | " + " | ".join(_COLUMNS[:6]) + " |",
                  "|---" * 7 + "|"]
        for name, e in block["controllers"].items():
            if e["factor_vs_paper"] is not None:
                lines.append(_row(f"`{name}`", e["factor_vs_paper"]))
        lines += ["", f"![tracking errors, {case}](compare_{case}_errors.png)",
                  ""]
    lines += _sensing_markdown(document)
    return "\n".join(lines) + "\n"


def _error_figure(runs, case, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(3, 1, figsize=(8, 9), sharex=True)
    labels = ("|e_x| [m]", "|e_y| [m]", "|e_θ| [deg]")
    for name, run in runs.items():
        if run is None:
            continue
        e = tracking_errors(run.pose, run.pose_ref)
        for k, ax in enumerate(axes):
            ax.semilogy(run.t, np.maximum(np.abs(e[k]), 1e-16),
                        label=_LEGENDS.get(name, name), lw=1)
    # the case's title is long: on a line of its own it fits the figure
    _finish_figure(fig, axes, labels, "Tracking error of every controller\n"
                   f"{get_case(case).title}", path)


def _finish_figure(fig, axes, labels, title, path, fontsize=None):
    """Labels, grid, one legend below, title; save and close."""
    import matplotlib.pyplot as plt
    for ax, label in zip(axes, labels):
        ax.set_ylabel(label, fontsize=fontsize)
        ax.grid(True, which="both", alpha=0.3)
    handles, names = axes[0].get_legend_handles_labels()
    fig.legend(handles, names, loc="lower center", ncol=2, fontsize=8)
    axes[-1].set_xlabel("t [s]")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout(rect=(0, 0.07, 1, 1))
    atomic_savefig(fig, path, dpi=200)
    plt.close(fig)


def _estimation_figure(runs, case, path):
    """``|x̂ - x|`` of the link angles, link rates and motor rates of every
    sensed run (largest of the three joints at each time)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(3, 1, figsize=(8, 8), sharex=True)
    groups = (("link angles |θ̂ - θ| [rad]", slice(0, 3)),
              ("link rates |dθ̂ - dθ| [rad/s]", slice(3, 6)),
              ("motor rates |dφ̂ - dφ| [rad/s]", slice(9, 12)))
    for name, run in runs.items():
        if run is None or getattr(run, "estimate", None) is None:
            continue
        err = np.abs(run.estimate - run.x)
        for ax, (_, rows) in zip(axes, groups):
            # floor: the rates start exactly at rest (a zero error)
            ax.semilogy(run.t, np.maximum(err[rows].max(axis=0), 1e-8),
                        label=_LEGENDS.get(name, name), lw=1)
    axes[0].axhline(ENCODER_RESOLUTION, color="k", ls=":", lw=1,
                    label="one encoder count")
    _finish_figure(fig, axes, [label for label, _ in groups],
                   f"Estimation error x̂ - x (largest joint), {case} case",
                   path, fontsize=8)


def _sensing_markdown(document):
    """The sensing section of ``compare.md`` (empty without sensed rows)."""
    rows = [(case, name, e) for case, block in document["cases"].items()
            for name, e in block["controllers"].items()
            if e.get("estimation_error")]
    if not rows:
        return []
    lines = ["## Measured as it really is", "",
             f"The `+encoders`, `+encoders-ekf` and `+motor` rows run the "
             f"recommended tracker on 17-bit encoders ({ENCODER_COUNTS} "
             f"counts per revolution, {ENCODER_RESOLUTION:.3g} rad, plus "
             "one count RMS of white noise) on the links and the motors "
             "(`encoders`) or on the motors only (`motor`); the rest of the "
             "state is estimated by `sdrectl.sdre_estimator` (SDRE filter; "
             "`-ekf`: extended Kalman filter) on the controller's model.  "
             "RN = diag(σ² + q²/12) from the encoders, QN = "
             f"({TORQUE_UNCERTAINTY:g} Nm)² I3 of unexplained torque "
             "(the model-error case's 11 % torque error at 21.7 Nm RMS), "
             "the same for every row and case.  Estimation error x̂ − x, "
             "RMS from 1 s on (largest of the three joints); the smallest "
             "detectability margin of (C, A(x̂)) in the estimator's log "
             "(its non-stable modes); the RMS tracking error over the last "
             "second, the noise floor that a final error is one draw of:", "",
             "| case | row | link angle [rad] | link rate [rad/s] | motor "
             "angle [rad] | motor rate [rad/s] | final link angle [rad] | "
             "min detectability margin | RMS e_x, e_y [m], e_θ [deg] over "
             "the last 1 s |",
             "|---" * 9 + "|"]
    for case, name, e in rows:
        rms = np.asarray(e["estimation_error"]["rms_from_1s"])
        final = np.asarray(e["estimation_error"]["final"])
        cells: list[Any] = [float(np.max(rms[k:k + 3])) for k in (0, 3, 6, 9)]
        cells += [float(np.max(np.abs(final[:3]))),
                  e.get("min_detectability_margin", ""),
                  ", ".join(f"{v:.2g}" for v in e["rms_error_last_1s"])]
        lines.append(_row(f"{case} | `{name}`", cells))
    lines.append("")
    for case in document["cases"]:
        if any(c == case for c, _, _ in rows):
            lines += [f"![estimation error, {case}]"
                      f"(compare_{case}_estimation.png)", ""]
    return lines


def write_compare(document: Mapping[str, Any],
                  runs: Mapping[str, Mapping[str, Optional[SimulationResult]]],
                  out_dir: StrPath) -> None:
    """Write ``compare.md``, the error plots and ``compare.json`` (last).

    The directory is locked while it is written and the files appear
    together (:func:`sdrectl._io.staged_outputs`), ``compare.json`` last.
    """
    os.makedirs(out_dir, exist_ok=True)
    with locked_directory(out_dir), \
            staged_outputs(out_dir, "compare.json", is_compare_output) as stage:
        for case, case_runs in runs.items():
            _error_figure(case_runs, case,
                          os.path.join(stage, f"compare_{case}_errors.png"))
            if any(getattr(r, "estimate", None) is not None
                   for r in case_runs.values()):
                _estimation_figure(case_runs, case, os.path.join(
                    stage, f"compare_{case}_estimation.png"))
        atomic_write_text(os.path.join(stage, "compare.md"),
                          compare_markdown(document))
        atomic_write_json(os.path.join(stage, "compare.json"),
                          json.loads(json.dumps(document, default=float)),
                          allow_nan=False)
