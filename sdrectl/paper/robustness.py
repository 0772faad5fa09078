"""Robustness of the paper's tracker over a family of model errors, at scale.

The paper tests its controller against one model error: the controller's
model has all inertias, stiffnesses and dampings 10 % smaller than the
robot's.  The *model-error family* of this module asks the user's question
instead -- over the spread of parameters I expect, how often does the loop
stay stabilizable, away from drive singularities, and within its accuracy
and torque limits?  Each sample of the family draws, independently and
uniformly,

* three factors on the controller's model, for the inertias (link masses
  and inertias, rotor inertias), the stiffnesses ``k1..k3`` and the
  dampings ``d1..d3`` (:func:`sdrectl.plants.scaled_params`):
  ``f = s_case (1 + spread u)``, ``u ~ U(-1, 1)``, with ``s_case`` the
  case's own factor (0.9 for ``'model-error'``, 1 for ``'nominal'``);
* three factors on the initial error of the actuated joints, in units of
  the paper's initial error (the printed start 135°, 85°, −90° minus the
  inverse kinematics of the reference's start): ``1 + spread v``,
  ``v ~ U(-1, 1)``.

With ``spread = 0`` every sample is the paper's case itself: the run is
bit for bit :func:`sdrectl.paper.loop.simulate` of that case.

The sweep is :func:`sdrectl.montecarlo.montecarlo`: :func:`build_trial`
builds one loop from a sample inside the worker, :func:`reduce_run` turns
the finished run into the row's figures, and :func:`run_robustness` writes
the table (``runs.csv``, ``runs.parquet`` with pyarrow), ``summary.md`` and
the PNG plots.  ``sdrectl robustness`` is its command line.

The controller is a parameter of the sweep (:data:`CONTROLLERS`, default
:data:`DEFAULT_CONTROLLER`).
"""

import json
import math
import os
import warnings
from dataclasses import asdict, dataclass
from functools import partial
from typing import TYPE_CHECKING, Any, Mapping, Optional, Union

import numpy as np
import control as ct

from .._io import (DirectoryBusyError, atomic_path, atomic_savefig,
                   atomic_write_text, locked_directory)
from .._optional import available, missing_message
from .._typing import FloatArray, StrPath
from ..controllers import sdre_tracker
from ..exceptions import SDREArgumentError
from ..interconnect import interconnect
from ..montecarlo import (CheckpointError, SchedulerUnreachableError,
                          SweepError, Trial, montecarlo, require_packages)
from ..plants import scaled_params, elastic_2rrr
from .cases import DEFAULT_READING, get_case, get_reading, weights
from .loop import (DEFAULT_T_FINAL, PAPER_DT, build_loop, make_plant, initial_state,
                   tracked_output)
from .metrics import tracking_errors
from .reference import MOTION_PERIOD, reference_pose

if TYPE_CHECKING:
    import pandas as pd
    from distributed import Client

__all__ = ["ModelErrorFamily", "CONTROLLERS", "DEFAULT_CONTROLLER",
           "CONTROLLER_ALIASES", "controller_names",
           "FACTOR_NAMES", "METRICS", "sample_family", "build_trial",
           "reduce_run", "run_sample_history", "run_robustness",
           "write_outputs", "summary_markdown", "save_plots", "USER_ERRORS",
           "SweepError"]

CONTROLLERS = {"paper": sdre_tracker}
"""Controller factories by name: ``f(model, Q, R, H=..., reference_names=...,
dt=..., on_failure=..., diagnostics=..., name=...)``, module-level so that a
sweep's recipe pickles.  ``'paper'`` is the paper's tracker, under the name
``sdrectl compare`` gives it."""

DEFAULT_CONTROLLER = "paper"
"""The paper's tracker (Eqs. 50-52), so that ``spread=0`` is the paper's
case; the recommended controller of ``sdrectl compare`` is
:data:`sdrectl.paper.compare.RECOMMENDED`."""

CONTROLLER_ALIASES = {"sdre_tracker": "paper"}
"""Deprecated controller names and the names that replace them: they are
accepted with a :class:`FutureWarning`."""


def _controller_name(name, stacklevel=2):
    """`name`, or the name a deprecated alias stands for (with a warning).

    Examples
    --------
    >>> import warnings
    >>> from sdrectl.paper.robustness import _controller_name
    >>> with warnings.catch_warnings(record=True) as caught:
    ...     warnings.simplefilter('always')
    ...     _controller_name('sdre_tracker')
    'paper'
    >>> print(caught[0].message)
    the controller name 'sdre_tracker' is deprecated: use 'paper'
    """
    new = CONTROLLER_ALIASES.get(name)
    if new is None:
        return name
    warnings.warn(f"the controller name {name!r} is deprecated: use "
                  f"{new!r}", FutureWarning, stacklevel=stacklevel)
    return new


def loop_controllers():
    """Controllers whose whole loop comes from :mod:`.compare` (feedforward,
    saturation): every SDRE spec of ``sdrectl compare`` with exact
    full-state feedback (a sensed row's loop takes the encoder noise as its
    input and starts its estimator from the readings: ``compare``'s own)."""
    from .compare import SPECS
    return tuple(n for n, spec in SPECS.items() if spec["kind"] == "sdre"
                 and spec.get("sensing", "full") == "full")


def controller_names() -> tuple[str, ...]:
    """Every controller a sweep accepts: :data:`CONTROLLERS`, then the SDRE
    controllers of ``sdrectl compare``.

    Examples
    --------
    >>> from sdrectl.paper.robustness import controller_names
    >>> controller_names()[:2]
    ('paper', 'sdre-trajgen')
    """
    return tuple(CONTROLLERS) + loop_controllers()


USER_ERRORS = (SDREArgumentError, CheckpointError, SchedulerUnreachableError,
               DirectoryBusyError, ImportError)
"""What ``sdrectl robustness`` reports as a one-line error (exit status 2):
bad settings, a checkpoint of another sweep, no scheduler, an output
directory another run is writing to, a package of the ``montecarlo`` extra
missing (the message says how to install it)."""

FACTOR_NAMES = ("inertia", "stiffness", "damping")
"""Sampled factors on the controller's model."""

INITIAL_NAMES = ("initial_error1", "initial_error2", "initial_error3")
"""Sampled factors on the paper's initial error of each actuated joint."""

METRICS = {
    # name: (unit, description)
    "max_error_x": ("m", "max |e_x| after the settling window start"),
    "max_error_y": ("m", "max |e_y| after the settling window start"),
    "max_error_orientation_deg": ("deg", "max |e_θ135| after the window "
                                         "start"),
    "max_position_error": ("m", "max |(e_x, e_y)| after the window start"),
    "final_error_x": ("m", "|e_x| at the end"),
    "final_error_y": ("m", "|e_y| at the end"),
    "final_error_orientation_deg": ("deg", "|e_θ135| at the end"),
    "final_position_error": ("m", "|(e_x, e_y)| at the end"),
    "peak_torque": ("Nm", "max |u_i| over the run"),
    "rms_torque": ("Nm", "RMS of the three torques over the run"),
    "max_deflection_deg": ("deg", "max |q_p - φ|"),
    "max_drive_condition": ("", "max 1-norm cond(J_s) (drive singularity)"),
    "min_stabilizability_margin": ("", "min PBH stabilizability margin"),
    "min_damping": ("", "min closed-loop damping ratio of the frozen loop"),
    "max_riccati_residual": ("", "max relative Riccati residual"),
    "check_failures": ("", "pointwise checks failed"),
    "nsolves": ("", "Riccati solves"),
}
"""Outputs of :func:`reduce_run`, with units and meaning."""


@dataclass(frozen=True)
class ModelErrorFamily:
    """Settings of one sweep of the model-error family (module docstring).

    Attributes
    ----------
    case : str
        The paper's case giving the weights and the centre of the model
        factors: ``'model-error'`` (default) or ``'nominal'``.
    spread : float
        Relative half-width of the uniform factors, ``0 <= spread < 1``.
    reading : str
        Interpretation of the paper's open choices.
    controller : str
        Key of :data:`CONTROLLERS` or an SDRE controller of ``sdrectl
        compare`` (:func:`controller_names`); the deprecated
        ``'sdre_tracker'`` is taken as ``'paper'``, with a warning.
    t_final, dt : float
        Horizon and sample time, s (``t_final`` a multiple of ``dt``).
    settle : float
        Start of the window of the ``max_*`` errors, s (the whole run if
        the horizon is shorter).
    on_failure : str
        Tracker policy: ``'raise'`` (default) makes a failed solve or a
        singular configuration a failed row.
    """

    case: str = "model-error"
    spread: float = 0.1
    reading: str = DEFAULT_READING
    controller: str = DEFAULT_CONTROLLER
    t_final: float = DEFAULT_T_FINAL
    dt: float = PAPER_DT
    settle: float = 1.0
    on_failure: str = "raise"

    def __post_init__(self) -> None:
        if isinstance(self.controller, str):    # frozen: set it the hard way
            object.__setattr__(self, "controller",
                               _controller_name(self.controller,
                                                stacklevel=4))
        get_case(self.case)
        get_reading(self.reading)
        spread = self.spread
        if isinstance(spread, bool) or not isinstance(
                spread, (int, float)) or not 0 <= spread < 1:
            raise SDREArgumentError(
                f"spread must be a number in [0, 1) (the factors stay "
                f"positive); received {spread!r}")
        if self.controller not in controller_names():
            raise SDREArgumentError(
                f"unknown controller {self.controller!r}; choose one of "
                f"{sorted(controller_names())}")
        for name in ("t_final", "dt"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value)
                    and value > 0):
                raise SDREArgumentError(
                    f"{name} must be a positive number of seconds; received "
                    f"{value!r}")
        steps = self.t_final / self.dt
        if abs(steps - round(steps)) > 1e-6 * max(1.0, steps):
            raise SDREArgumentError(
                f"t_final ({self.t_final:g} s) must be a multiple of dt "
                f"({self.dt:g} s)")

    @property
    def centre(self) -> float:
        """The case's model factor (0.9 for the model-error case)."""
        return get_case(self.case).model_scale

    def as_dict(self) -> dict[str, Any]:
        """The settings as a JSON-ready ``dict``."""
        return {k: (float(v) if isinstance(v, (int, float))
                    and not isinstance(v, bool) else v)
                for k, v in asdict(self).items()}


def sample_family(family: ModelErrorFamily, rng: np.random.Generator
                  ) -> dict[str, float]:
    """One sample of the family: model factors and initial-error factors.

    Examples
    --------
    >>> import numpy as np
    >>> from sdrectl.paper.robustness import ModelErrorFamily, sample_family
    >>> rng = np.random.default_rng(0)
    >>> s = sample_family(ModelErrorFamily(spread=0.1), rng)
    >>> sorted(s)[:3], all(0.8 <= s[k] <= 1.0 for k in ('inertia', 'damping'))
    (['damping', 'inertia', 'initial_error1'], True)
    >>> sample_family(ModelErrorFamily(spread=0.0), np.random.default_rng(0))
    ... # doctest: +NORMALIZE_WHITESPACE
    {'inertia': 0.9, 'stiffness': 0.9, 'damping': 0.9, 'initial_error1': 1.0,
     'initial_error2': 1.0, 'initial_error3': 1.0}
    """
    u = rng.uniform(-1.0, 1.0, size=len(FACTOR_NAMES) + len(INITIAL_NAMES))
    s = float(family.spread)
    out = {k: family.centre * (1.0 + s * float(ui))
           for k, ui in zip(FACTOR_NAMES, u)}
    out.update({k: 1.0 + s * float(vi)
                for k, vi in zip(INITIAL_NAMES, u[len(FACTOR_NAMES):])})
    return out


def _model(plant, sample):
    params = scaled_params(dict(plant.params), inertia=sample["inertia"],
                           stiffness=sample["stiffness"],
                           damping=sample["damping"])
    return elastic_2rrr(params, name="model")


def _initial_state(plant, reading, sample):
    """Paper's start with each joint's initial error scaled by the sample."""
    x_paper = initial_state(plant, reading)
    q_ref = initial_state(plant, reading, on_reference=True)[:3]
    scale = np.array([sample[k] for k in INITIAL_NAMES])
    qp = x_paper[:3] + (scale - 1.0) * (x_paper[:3] - q_ref)
    preload = "none" if reading.initial == "rest" else "static"
    return plant.initial_state(preload=preload, q_p=qp)


def build_trial(family: ModelErrorFamily, sample: Mapping[str, Any]) -> Trial:
    """The closed loop of one sample, ready to run (in a worker).

    The plant, its RK4 discretization and the reference block are those of
    :func:`sdrectl.paper.loop.build_loop`; the tracker is
    ``CONTROLLERS[family.controller]`` on the sampled model.

    Returns
    -------
    sdrectl.montecarlo.Trial
    """
    case, reading = get_case(family.case), get_reading(family.reading)
    if family.controller in loop_controllers():
        return _compare_trial(family, sample, case, reading)
    # build_loop's tracker has one model factor (the case's); the family has
    # three, so the tracker is built anew on the sampled model and joined to
    # build_loop's plant and reference by signal name.
    loop = build_loop(case, reading, dt=family.dt, diagnostics=False)
    model = _model(loop.plant, sample)
    H, names, _ = tracked_output(reading, model)
    Q, R = weights(case)
    tracker = CONTROLLERS[family.controller](
        model, reading.q_scale * Q, R, H=H, reference_names=names,
        dt=float(family.dt), on_failure=family.on_failure, diagnostics=True,
        name="sdre_tracker")
    outputs = (list(loop.plant.state_labels) + list(loop.plant.input_labels)
               + list(names))
    system = interconnect([loop.sim_plant, tracker, loop.reference],
                          outputs=outputs, name=f"robustness_{case.name}")
    nsteps = int(round(family.t_final / family.dt))
    timepts = np.arange(nsteps + 1) * float(family.dt)
    x0 = _initial_state(loop.plant, reading, sample)
    return Trial(system, timepts, X0=x0,
                 context={"plant": loop.plant, "tracker": tracker,
                          "model": model, "family": family})


def _compare_trial(family, sample, case, reading):
    """A sample's loop with a controller of ``sdrectl compare``: the
    feedforward inverts the *sampled* model, which the controller uses."""
    from .compare import build_compare_loop
    if family.dt != PAPER_DT or reading.name != DEFAULT_READING:
        raise SDREArgumentError(
            f"controller {family.controller!r} runs the paper's loop of "
            f"`sdrectl compare`: dt must be {PAPER_DT} s and the reading "
            f"{DEFAULT_READING!r}; received dt={family.dt!r}, reading "
            f"{reading.name!r}")
    plant = make_plant(reading)
    model = _model(plant, sample)
    system, plant, ctrl = build_compare_loop(
        family.controller, case, family.t_final,
        overrides={"on_failure": family.on_failure}, model=model)
    nsteps = int(round(family.t_final / family.dt))
    timepts = np.arange(nsteps + 1) * float(family.dt)
    x0 = _initial_state(plant, reading, sample)
    X0 = np.concatenate([x0, np.zeros(system.nstates - x0.size)])
    return Trial(system, timepts, X0=X0,
                 context={"plant": plant, "tracker": ctrl, "model": model,
                          "family": family})


def _histories(trial, response):
    """Time, tracking errors (m, m, deg), torques and state of a run."""
    plant = trial.context["plant"]
    t = np.asarray(response.time, dtype=float)
    y = np.asarray(response.outputs, dtype=float)
    x, u = y[:12], y[12:15]
    pose = np.column_stack([plant.task_pose(xi) for xi in x.T])
    e = tracking_errors(pose, reference_pose(t, MOTION_PERIOD))
    return t, e, u, x


def reduce_run(trial: Trial, response: ct.TimeResponseData
               ) -> dict[str, float]:
    """The figures of one finished run (:data:`METRICS`).

    Errors are ``e = z - y`` of the pose (Eq. (47)), in magnitude.
    """
    plant, tracker = trial.context["plant"], trial.context["tracker"]
    family = trial.context["family"]
    t, e, u, x = _histories(trial, response)
    window = t >= min(float(family.settle), t[-1])
    position = np.hypot(e[0], e[1])
    log = tracker.log.summary()
    conds = [plant.drive_condition(plant.full_configuration(xi))
             for xi in x.T]
    return {
        "max_error_x": float(np.max(np.abs(e[0, window]))),
        "max_error_y": float(np.max(np.abs(e[1, window]))),
        "max_error_orientation_deg": float(np.max(np.abs(e[2, window]))),
        "max_position_error": float(np.max(position[window])),
        "final_error_x": float(abs(e[0, -1])),
        "final_error_y": float(abs(e[1, -1])),
        "final_error_orientation_deg": float(abs(e[2, -1])),
        "final_position_error": float(position[-1]),
        "peak_torque": float(np.max(np.abs(u))),
        "rms_torque": float(np.sqrt(np.mean(u ** 2))),
        "max_deflection_deg": float(np.rad2deg(
            np.max(np.abs(x[:3] - x[6:9])))),
        "max_drive_condition": float(np.max(conds)),
        "min_stabilizability_margin": log["min_stabilizability_margin"],
        "min_damping": log["min_damping"],
        "max_riccati_residual": log["max_riccati_residual"],
        "check_failures": int(log["failures"]),
        "nsolves": int(tracker.nsolves),
    }


def run_sample_history(family: ModelErrorFamily, sample: Mapping[str, Any]
                       ) -> tuple[FloatArray, FloatArray, FloatArray,
                                  dict[str, float]]:
    """Rerun one sample here and return ``(t, errors, torques, metrics)``.

    Used for the worst run's time history: the runs are deterministic, so
    the metrics equal the sample's row.
    """
    trial = build_trial(family, sample)
    response = trial.run()
    t, e, u, _ = _histories(trial, response)
    return t, e, u, reduce_run(trial, response)


# --- the sweep and its outputs ---------------------------------------------

TABLE_NAME = "runs.csv"
CHECKPOINT_NAME = "checkpoint.json"


def run_robustness(family: Optional[ModelErrorFamily] = None, n: int = 200,
                   seed: int = 0, out_dir: StrPath = "robustness", *,
                   client: Union["Client", str, None] = None,
                   workers: Optional[int] = None, resume: bool = False,
                   progress: bool = True, plots: bool = True,
                   checkpoint_interval: float = 5.0,
                   connect_timeout: float = 5.0
                   ) -> tuple["pd.DataFrame", dict[str, str]]:
    """Sweep the model-error family and write the table, summary and plots.

    Parameters
    ----------
    family : ModelErrorFamily, optional
        Settings (default ``ModelErrorFamily()``).
    n, seed : int
        Number of samples and seed of the sweep.
    out_dir : str
        Output directory (created, and locked while the sweep runs).
        ``checkpoint.json`` there keeps the finished rows as they come.
    client, workers, resume, progress, checkpoint_interval, connect_timeout
        As for :func:`sdrectl.montecarlo.montecarlo`.
    plots : bool
        Write the PNG plots (and rerun the worst sample for its history).

    Returns
    -------
    table : pandas.DataFrame
    paths : dict
        What was written, by kind.
    """
    family = ModelErrorFamily() if family is None else family
    require_packages(client, workers, progress)     # before out_dir exists
    os.makedirs(out_dir, exist_ok=True)
    checkpoint = os.path.join(out_dir, CHECKPOINT_NAME)
    with locked_directory(out_dir):         # one sweep per directory
        if not resume and os.path.exists(checkpoint):
            raise CheckpointError(
                f"{os.fspath(out_dir)!r} already holds a sweep "
                f"({_progress_of(checkpoint)}); add --resume (resume=True) "
                f"to finish it, or choose another output directory")
        table = montecarlo(
            partial(build_trial, family), partial(sample_family, family),
            n=n, seed=seed, reduce=reduce_run, client=client,
            workers=workers, checkpoint=checkpoint, resume=resume,
            settings=_settings(family, checkpoint, resume), progress=progress,
            checkpoint_interval=checkpoint_interval,
            connect_timeout=connect_timeout)
        paths = write_outputs(table, family, out_dir, seed=seed, plots=plots)
    return table, paths


def _checkpoint(path):
    """The checkpoint's document, or None if it cannot be read."""
    try:
        with open(path, encoding="utf-8") as fh:
            return json.load(fh)
    except (OSError, ValueError):
        return None


def _progress_of(checkpoint):
    try:
        document = _checkpoint(checkpoint)
        return f"{len(document['rows'])} of {document['n']} runs"
    except (KeyError, TypeError):
        return "unreadable checkpoint"


def _settings(family, checkpoint, resume):
    """The sweep's settings for its checkpoint: a sweep begun under a
    deprecated controller name resumes under that name, the same sweep."""
    settings = family.as_dict()
    if resume:
        try:
            stored = _checkpoint(checkpoint)["identity"]["settings"]
            old = stored["controller"]
        except (KeyError, TypeError):
            return settings
        if CONTROLLER_ALIASES.get(old) == settings["controller"]:
            settings["controller"] = old
    return settings


def write_outputs(table: "pd.DataFrame", family: ModelErrorFamily,
                  out_dir: StrPath, *, seed: Optional[int] = None,
                  plots: bool = True) -> dict[str, str]:
    """Write ``runs.csv`` (and ``runs.parquet``), ``summary.md``, the plots."""
    paths = {"table": os.path.join(out_dir, TABLE_NAME)}
    with atomic_path(paths["table"]) as tmp:
        table.to_csv(tmp, index=False)
    if available("pyarrow"):        # pandas' Parquet writer
        paths["parquet"] = os.path.join(out_dir, "runs.parquet")
        with atomic_path(paths["parquet"]) as tmp:
            table.to_parquet(tmp, index=False)
    else:
        warnings.warn(missing_message("pyarrow", "montecarlo",
                                      "runs.parquet (runs.csv is written)"),
                      RuntimeWarning, stacklevel=2)
    worst = None
    if plots:
        worst, figures = save_plots(table, family, out_dir)
        paths.update(figures)
    paths["summary"] = os.path.join(out_dir, "summary.md")
    atomic_write_text(paths["summary"],
                      summary_markdown(table, family, seed=seed, worst=worst))
    return paths


def _fmt(value):
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "–"
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    return f"{value:.4g}"


def _table_md(header, rows):
    lines = ["| " + " | ".join(header) + " |",
             "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(cell.replace("|", "\\|") for cell in row)
              + " |" for row in rows]
    return lines


def summary_markdown(table: "pd.DataFrame", family: ModelErrorFamily, *,
                     seed: Optional[int] = None,
                     worst: Optional[Mapping[str, Any]] = None, top: int = 5
                     ) -> str:
    """``summary.md``: success rate, percentiles, worst and failed samples.

    Examples
    --------
    >>> import pandas as pd
    >>> from sdrectl.paper.robustness import ModelErrorFamily, summary_markdown
    >>> t = pd.DataFrame({'sample_id': [0, 1], 'ok': [True, False],
    ...                   'failure_type': ['', 'RiccatiError'],
    ...                   'failure_message': ['', 'not stabilizable'],
    ...                   'inertia': [0.9, 0.8], 'stiffness': [0.9, 0.8],
    ...                   'damping': [0.9, 0.8], 'peak_torque': [40.0, None]})
    >>> text = summary_markdown(t, ModelErrorFamily())
    >>> '1 of 2 runs succeeded (50.0 %)' in text, 'RiccatiError' in text
    (True, True)
    """
    n = len(table)
    ok = table["ok"].astype(bool)
    lines = [f"# Robustness: the {family.case} family, spread "
             f"{family.spread:g}", ""]
    settings = dict(family.as_dict(), n=n)
    if seed is not None:
        settings["seed"] = seed
    lines += _table_md(["setting", "value"],
                       [[k, f"`{v}`"] for k, v in settings.items()])
    lines += ["", f"**{int(ok.sum())} of {n} runs succeeded "
              f"({100.0 * ok.mean():.1f} %).**", ""]
    metrics = [m for m in METRICS if m in table]
    if metrics and ok.any():
        rows = []
        for m in metrics:
            v = table.loc[ok, m].astype(float)
            q = np.nanpercentile(v, [5, 50, 95]) if v.notna().any() \
                else [math.nan] * 3
            rows.append([f"`{m}`", METRICS[m][0]] + [_fmt(x) for x in q]
                        + [_fmt(float(v.max())), METRICS[m][1]])
        lines += ["## Percentiles over the successful runs", ""]
        lines += _table_md(["metric", "unit", "p5", "p50", "p95", "max",
                            "meaning"], rows)
        lines.append("")
    key = "final_position_error"
    if key in table and ok.any():
        cols = ["sample_id", *FACTOR_NAMES, *INITIAL_NAMES, key,
                "max_position_error", "peak_torque"]
        cols = [c for c in cols if c in table]
        worst_rows = table[ok].sort_values(key, ascending=False).head(top)
        lines += [f"## The {len(worst_rows)} worst samples (by `{key}`)", ""]
        lines += _table_md(cols, [[_fmt(r[c]) for c in cols]
                                  for _, r in worst_rows.iterrows()])
        lines.append("")
    if worst is not None:
        lines += [f"Time history of the worst run (sample "
                  f"{worst['sample_id']}): `worst_run.png`; rerun here, it "
                  f"reproduces its row: {worst['reproduced']}.", ""]
    if (~ok).any():
        failed = table[~ok]
        lines += ["## Failures", ""]
        counts = failed["failure_type"].value_counts()
        lines += _table_md(["type", "runs"],
                           [[f"`{k}`", str(v)] for k, v in counts.items()])
        lines += ["", "First failed samples:", ""]
        cols = [c for c in ("sample_id", *FACTOR_NAMES, *INITIAL_NAMES)
                if c in failed]
        lines += _table_md(cols + ["failure"], [
            [_fmt(r[c]) for c in cols]
            + [f"{r['failure_type']}: {r['failure_message']}"[:200]]
            for _, r in failed.head(10).iterrows()])
        lines.append("")
    if "wall_time" in table and "worker" in table:
        wall = table["wall_time"].astype(float)
        lines += [f"Run time: {_fmt(float(wall.sum()))} s of simulation in "
                  f"all, median {_fmt(float(wall.median()))} s per run, on "
                  f"{table['worker'].nunique()} worker(s).", ""]
    return "\n".join(lines)


# --- plots -------------------------------------------------------------------

def _figure(ncols, width=4.2, height=3.4):
    # Figure objects without pyplot: no backend is selected or changed.
    from matplotlib.figure import Figure
    fig = Figure(figsize=(width * ncols, height), dpi=110)
    return fig, fig.subplots(1, ncols, squeeze=False)[0]


def _ecdf(ax, values, label):
    v = np.sort(np.asarray(values, dtype=float))
    v = v[np.isfinite(v)]
    if v.size:
        ax.step(v, np.arange(1, v.size + 1) / v.size, where="post",
                label=label)


def plot_ecdf(table, path):
    """ECDFs of the position and orientation errors and of the torques."""
    ok = table["ok"].astype(bool)
    fig, axes = _figure(3)
    panels = (
        ("position error [m]", (("max_position_error", "max after window"),
                                ("final_position_error", "final"))),
        ("orientation error [deg]", (("max_error_orientation_deg",
                                      "max after window"),
                                     ("final_error_orientation_deg",
                                      "final"))),
        ("torque [Nm]", (("peak_torque", "peak"), ("rms_torque", "RMS"))),
    )
    for ax, (xlabel, series) in zip(axes, panels):
        for col, label in series:
            if col in table:
                _ecdf(ax, table.loc[ok, col], label)
        ax.set_xlabel(xlabel)
        ax.set_ylabel("fraction of runs")
        ax.grid(True, alpha=0.3)
        if not xlabel.startswith("torque"):
            ax.set_xscale("log")
        ax.legend(fontsize=8, loc="lower right")
    fig.suptitle(f"{int(ok.sum())} successful runs of {len(table)}",
                 fontsize=10)
    fig.tight_layout()
    atomic_savefig(fig, path)
    return path


def plot_scatter(table, path, metric="final_position_error"):
    """The run's final error against each model factor (failures in red)."""
    ok = table["ok"].astype(bool)
    fig, axes = _figure(len(FACTOR_NAMES))
    for ax, factor in zip(axes, FACTOR_NAMES):
        if metric in table:
            ax.scatter(table.loc[ok, factor], table.loc[ok, metric], s=10,
                       alpha=0.7, label="runs")
        if (~ok).any():
            for x in table.loc[~ok, factor]:
                ax.axvline(x, color="C3", lw=0.8, alpha=0.6)
        ax.set_xlabel(f"model {factor} factor (plant = 1)")
        ax.set_ylabel(f"{metric} [{METRICS[metric][0]}]")
        ax.grid(True, alpha=0.3)
    if (~ok).any():
        axes[0].plot([], [], color="C3", lw=0.8, label="failed runs")
        axes[0].legend(fontsize=8)
    fig.tight_layout()
    atomic_savefig(fig, path)
    return path


def plot_history(t, e, u, sample, path):
    """Tracking errors and torques of one run against time."""
    fig, axes = _figure(2, width=5.0)
    ax = axes[0]
    ax.plot(t, 1e3 * e[0], label="e_x [mm]")
    ax.plot(t, 1e3 * e[1], label="e_y [mm]")
    ax.plot(t, e[2], label="e_θ135 [deg]")
    ax.set_ylabel("tracking error e = z − y")
    ax.set_title(f"sample {sample['sample_id']}: "
                 + ", ".join(f"{k} {sample[k]:.3f}" for k in FACTOR_NAMES),
                 fontsize=9)
    ax = axes[1]
    for i in range(3):
        ax.plot(t, u[i], label=f"τ{i + 1}")
    ax.set_ylabel("torque [Nm]")
    for ax in axes:
        ax.set_xlabel("time t [s]")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    atomic_savefig(fig, path)
    return path


def save_plots(table: "pd.DataFrame", family: ModelErrorFamily,
               out_dir: StrPath, metric: str = "final_position_error"
               ) -> tuple[Optional[dict[str, Any]], dict[str, str]]:
    """Write ``ecdf.png``, ``scatter.png`` and ``worst_run.png``.

    The worst successful run (largest `metric`) is simulated again here for
    its time history.

    Returns
    -------
    worst : dict or None
        ``sample_id`` and ``reproduced`` (whether the rerun's metrics equal
        the row's, bit for bit).
    paths : dict
    """
    paths = {"ecdf": plot_ecdf(table, os.path.join(out_dir, "ecdf.png")),
             "scatter": plot_scatter(table, os.path.join(out_dir,
                                                         "scatter.png"))}
    ok = table["ok"].astype(bool)
    if not ok.any() or metric not in table:
        return None, paths
    row = table.loc[table.loc[ok, metric].astype(float).idxmax()]
    sample = {k: row[k].item() if hasattr(row[k], "item") else row[k]
              for k in ("sample_id", "seed", *FACTOR_NAMES, *INITIAL_NAMES)}
    t, e, u, metrics = run_sample_history(family, sample)
    reproduced = all(metrics[k] == row[k] for k in metrics)
    paths["worst_run"] = plot_history(t, e, u, sample,
                                      os.path.join(out_dir, "worst_run.png"))
    return {"sample_id": int(sample["sample_id"]),
            "reproduced": bool(reproduced)}, paths
