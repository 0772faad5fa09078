"""End-to-end reproduction: simulate the cases, compute metrics, write outputs.

:func:`reproduce` is what ``sdrectl reproduce`` calls.  Every case needs two
simulations (the run itself and the companion run from the reference's
initial pose, which defines the settling window, :mod:`.metrics`); with
``jobs > 1`` they run in parallel worker processes
(:func:`sdrectl._workers.run_tasks`: they never outlive the run, and they
are started with one BLAS thread each; for in-process use, set
``OPENBLAS_NUM_THREADS=1`` before importing numpy).  When there are at
least as many cases as workers, a worker takes a whole case: its two
simulations, its metrics and its figures, so that the figures are drawn in
parallel as well.

Output files
------------
The output directory is locked for the whole run
(:func:`sdrectl._io.locked_directory`): a second run into it fails at once.
Every file is written into a staging directory and moved in at the end
(:func:`sdrectl._io.staged_outputs`), with ``metrics.json`` last, as the
run's commit record: it lists the run's files under ``files``, and the
figures, tables and timing of earlier runs that this run did not write are
deleted.  ``metrics.json`` holds no timing, so two identical runs write
identical files; the wall times go to ``timing.json``.
"""

import os
import re
import sys
import tempfile
import time
from typing import Any, Callable, Mapping, Optional, Sequence, TextIO, Union

import numpy as np

from .._io import (atomic_write_bytes, atomic_write_json, locked_directory,
                   staged_outputs)
from .._typing import StrPath
from .._workers import BLAS_THREAD_VARIABLES, WorkerPool, run_tasks
from .cases import (DEFAULT_READING, PAPER_RESULTS, Case, Reading, get_case,
                    get_reading, weights)
from .figures import save_case_figures
from .loop import (DEFAULT_SUBSTEPS, DEFAULT_T_FINAL, PAPER_DT,
                   SimulationResult, simulate, steady_state_offset)
from .metrics import compute_metrics
from .reference import MOTION_PERIOD
from .report import (METRICS_FILE, TABLE_FILE, _json_ready, closeness,
                     comparison_rows, verdict, write_comparison,
                     write_metrics_json)

__all__ = ["Progress", "reproduce", "run_case", "run_simulations",
           "case_entry", "case_timing", "is_reproduction_output",
           "BLAS_THREAD_VARIABLES", "TIMING_FILE"]

TIMING_FILE = "timing.json"
"""Wall times of a run (kept out of ``metrics.json``, which is reproducible)."""

_OUTPUT_NAME = re.compile(r"fig(\d\d)?_[A-Za-z0-9-]+_\w+\.(png|svg|pdf)")


class Progress:
    """Print ``[label] 40% (t = 4.00 / 10.00 s)`` lines as simulated time advances.

    Called with the simulation time (from the plant's update function); it
    prints whenever another `step` percent is reached.  Adaptive solvers
    evaluate out of order, so the largest time seen counts.

    Examples
    --------
    >>> import io
    >>> from sdrectl.paper.run import Progress
    >>> out = io.StringIO()
    >>> p = Progress('demo', 1.0, stream=out, step=50)
    >>> for t in (0.0, 0.3, 0.5, 0.9, 1.0): p(t)
    >>> print(out.getvalue().strip())
    [demo]   0% (t = 0.00 / 1.00 s)
    [demo]  50% (t = 0.50 / 1.00 s)
    [demo] 100% (t = 1.00 / 1.00 s)
    """

    def __init__(self, label: str, t_final: float,
                 stream: Optional[TextIO] = None, step: int = 10) -> None:
        self.label, self.t_final = label, float(t_final)
        self.stream = sys.stderr if stream is None else stream
        self.step = int(step)
        self._next = 0
        self._t = -np.inf

    def __call__(self, t: float) -> None:
        self._t = max(self._t, float(t))
        percent = (min(100.0, 100.0 * self._t / self.t_final)
                   if self.t_final > 0 else 100.0)
        while self._next <= percent + 1e-9:
            self.stream.write(
                f"[{self.label}] {self._next:3d}% (t = "
                f"{self._next * self.t_final / 100:.2f} / "
                f"{self.t_final:.2f} s)\n")
            self.stream.flush()
            self._next += self.step

    def finish(self) -> None:
        """Print the remaining lines up to 100 %."""
        self(self.t_final)


def _simulate_task(task):
    """Worker entry point: one simulation (module-level so it pickles)."""
    kwargs = dict(task)
    label = kwargs.pop("label")
    show = kwargs.pop("show_progress")
    progress = Progress(label, kwargs["t_final"]) if show else None
    run = simulate(progress=progress, **kwargs)
    if progress is not None:
        progress.finish()
    return run


def _precompile(jobs, ntasks):
    """The numba kernels compiled here while the workers start (they then
    load them from the cache instead of each compiling them)."""
    def prepare():
        from ..plants.rrr2 import precompile_for_workers
        precompile_for_workers(jobs, ntasks)
    return prepare


def run_simulations(tasks: Sequence[Mapping[str, Any]], jobs: int = 1,
                    workers: Optional[WorkerPool] = None
                    ) -> list[SimulationResult]:
    """Run simulation tasks (dicts of :func:`simulate` keywords), maybe in parallel.

    Each task also holds ``label`` and ``show_progress``.  Returns the
    :class:`SimulationResult` objects in task order.  The first failure
    stops the other workers and is raised here.  `workers` is an optional
    :class:`sdrectl._workers.WorkerPool` to run them on.
    """
    return run_tasks(_simulate_task, tasks, jobs,
                     label=lambda task: task["label"],
                     prepare=_precompile(jobs, len(tasks)), workers=workers)


def _tasks(case, reading, method, t_final, dt, substeps, progress):
    common = dict(case=case.name, reading=reading, method=method,
                  t_final=t_final, dt=dt, substeps=substeps)
    return [dict(common, label=case.name, show_progress=progress),
            dict(common, label=f"{case.name} companion",
                 show_progress=progress, on_reference=True)]


def case_entry(case: Union[str, Case], run: SimulationResult,
               companion: SimulationResult) -> dict[str, Any]:
    """The metrics.json entry of one case (metrics, paper, comparison).

    It holds no wall time (:func:`case_timing`), so that it is the same for
    the same inputs.
    """
    case = get_case(case)
    metrics = compute_metrics(run, companion)
    offset = steady_state_offset(run)
    metrics["steady_state_offset"] = {
        "definition": "pose error at the closed-loop equilibrium near the "
                      "final state, f(x) + B(x) u(x, z_f) = 0 (Eqs. 50-52 "
                      "have no integral action)",
        "x": float(offset[0]), "y": float(offset[1]),
        "orientation_deg": float(offset[2])}
    rows = comparison_rows(case, metrics)
    Q, R = weights(case)
    return {
        "case": case.as_dict(),
        "weights": {"Q_diagonal": np.diag(Q).tolist(),
                    "R_diagonal": np.diag(R).tolist()},
        "metrics": metrics,
        "paper": PAPER_RESULTS[case.name],
        "comparison": [dict(zip(("quantity", "unit", "ours", "paper",
                                 "ratio"), row)) for row in rows],
        "closeness": closeness(rows),
        "verdict": verdict(closeness(rows)),
    }


def case_timing(run: SimulationResult, companion: SimulationResult
                ) -> dict[str, float]:
    """The ``timing.json`` entry of one case: wall times, real-time factor."""
    return {"wall_time_s": run.wall_time,
            "companion_wall_time_s": companion.wall_time,
            "real_time_factor": run.real_time_factor}


def is_reproduction_output(name: str) -> bool:
    """True for the file names ``sdrectl reproduce`` writes into ``--out``.

    Examples
    --------
    >>> from sdrectl.paper.run import is_reproduction_output
    >>> [is_reproduction_output(n) for n in ('metrics.json',
    ...  'fig02_nominal_x_position.png', 'fig_model-error_errors.png',
    ...  'notes.txt', 'fig2.png')]
    [True, True, True, False, False]
    """
    return (name in (METRICS_FILE, TABLE_FILE, TIMING_FILE)
            or _OUTPUT_NAME.fullmatch(name) is not None)


def run_case(case: Union[str, Case] = "nominal",
             reading: Union[str, Reading, None] = None, *,
             method: str = "rk4", t_final: float = DEFAULT_T_FINAL,
             dt: float = PAPER_DT, substeps: int = DEFAULT_SUBSTEPS,
             progress: bool = False, jobs: int = 1
             ) -> tuple[dict[str, Any], SimulationResult]:
    """Simulate one case (run + companion) and return ``(entry, run)``.

    Examples
    --------
    >>> from sdrectl.paper.run import run_case
    >>> entry, run = run_case('nominal', t_final=0.1)
    >>> sorted(entry['metrics'])[:3]
    ['final_error', 'initial_error', 'max_deflection_deg']
    """
    case, reading = get_case(case), get_reading(reading)
    run, companion = run_simulations(
        _tasks(case, reading, method, t_final, dt, substeps, progress), jobs)
    return case_entry(case, run, companion), run


def _check_out_dir(out_dir):
    os.makedirs(out_dir, exist_ok=True)
    if not os.access(out_dir, os.W_OK | os.X_OK):
        raise PermissionError(f"output directory {out_dir!r} is not writable")


def _settings(method, dt, substeps, t_final):
    return {"method": method, "dt": dt, "substeps": substeps,
            "t_final": t_final, "motion_period": MOTION_PERIOD,
            "integrator": ("RK4, zero-order hold" if method == "rk4"
                           else "solve_ivp RK45, continuous loop")}


def reproduce(cases: Sequence[Union[str, Case]] = ("nominal", "model-error"),
              out_dir: StrPath = "reproduction", *,
              reading: Union[str, Reading, None] = None, method: str = "rk4",
              t_final: float = DEFAULT_T_FINAL, dt: float = PAPER_DT,
              substeps: int = DEFAULT_SUBSTEPS, progress: bool = True,
              jobs: int = 2, figures: bool = True,
              formats: Sequence[str] = ("png",),
              log: Optional[Callable[[str], object]] = None,
              workers: Optional[WorkerPool] = None) -> dict[str, Any]:
    """Reproduce the paper's Section 4 and write metrics, table and figures.

    Parameters
    ----------
    cases : sequence of str
        Case names (:data:`sdrectl.paper.cases.CASES`).
    out_dir : str
        Output directory (created if needed; locked for the run).
    reading : str or Reading, optional
        Interpretation; default :data:`~sdrectl.paper.cases.DEFAULT_READING`.
    method : {'rk4', 'adaptive'}
    t_final, dt, substeps
        Horizon, sample time and RK4 substeps.
    progress : bool
        Print progress lines to stderr.
    jobs : int
        Worker processes (the run and companion of every case are
        independent).
    figures : bool
        Write the figures.
    formats : sequence of {'png', 'svg', 'pdf'}, optional
        File formats of the figures (each figure once per format).
    log : callable, optional
        Called with status messages (default: print to stderr if
        `progress`).
    workers : sdrectl._workers.WorkerPool, optional
        Worker processes started earlier (:func:`sdrectl._workers.start_workers`), so that
        their start-up overlaps this process's own imports; by default the
        run starts its own.

    Returns
    -------
    dict
        The metrics.json document; its ``files`` entry lists what was
        written.  The wall times are in ``timing.json`` only.

    Raises
    ------
    sdrectl._io.DirectoryBusyError
        If another run holds the lock of `out_dir`.
    """
    cases = [get_case(c) for c in cases]
    reading = get_reading(reading)
    if log is None:
        def log(message):
            if progress:
                print(message, file=sys.stderr, flush=True)
    _check_out_dir(out_dir)
    with locked_directory(out_dir):
        return _reproduce_locked(cases, out_dir, reading, method, t_final,
                                 dt, substeps, progress, jobs, figures,
                                 formats, log, workers)


def _case_outputs(case, run, companion, stage, figures, formats):
    """One case's metrics.json entry (figures drawn into `stage`), its
    timing entry, its step count and its simulated seconds."""
    entry = case_entry(case, run, companion)
    if figures:
        paths = save_case_figures(run, case, stage, entry["metrics"],
                                  formats=formats)
        entry["figures"] = {k: os.path.basename(p) for k, p in paths.items()}
    return (entry, case_timing(run, companion), int(run.nsteps),
            float(run.t[-1] + companion.t[-1]))


def _case_task(task):
    """Worker entry point: one whole case (module-level so it pickles).

    Its run and companion, then its metrics and figures, in one worker:
    with as many cases as workers, the figures are drawn in parallel too.
    Returns :func:`_case_outputs` and the wall-clock time (``time.time``,
    comparable between processes) at which the simulations were done.
    """
    task = dict(task)
    figures, formats = task.pop("figures"), task.pop("formats")
    run, companion = (_simulate_task(t) for t in task.pop("simulations"))
    done = time.time()
    case = get_case(run.case)
    # The figures go back as bytes, not into the output directory: the
    # parent stages its outputs only once the simulations are done, so
    # that a run killed before then (SIGKILL included) leaves nothing there.
    with tempfile.TemporaryDirectory(prefix="sdrectl-figures-") as scratch:
        outputs = _case_outputs(case, run, companion, scratch, figures,
                                formats)
        files = {}
        for name in os.listdir(scratch):
            with open(os.path.join(scratch, name), "rb") as handle:
                files[name] = handle.read()
    return outputs, files, done


def _reproduce_locked(cases, out_dir, reading, method, t_final, dt, substeps,
                      progress, jobs, figures, formats, log, workers):
    start = time.perf_counter()
    wall_start = time.time()
    tasks = []
    for case in cases:
        tasks += _tasks(case, reading, method, t_final, dt, substeps,
                        progress)
    # With a worker per case (or more cases), a worker simulates a whole
    # case and draws its figures; otherwise the simulations are the tasks
    # and this process draws the figures.
    per_case = jobs > 1 and len(cases) >= jobs
    log(f"simulating {len(cases)} case(s), reading {reading.name!r}, "
        f"method {method}, {t_final:g} s, {len(tasks)} runs on {jobs} "
        f"worker(s)")
    document = {
        "generated_by": "sdrectl reproduce",
        "paper": "Tracking control of elastic joint parallel robots via "
                 "state-dependent Riccati equation (Section 4)",
        "settings": _settings(method, dt, substeps, t_final),
        "reading": reading.as_dict(),
        "reading_choice": (
            f"the default reading {DEFAULT_READING!r} is the best-scoring "
            "main reading of the interpretation study (`sdrectl study`, "
            "docs/reproduction.md); variants that score better do so for "
            "reasons that make them no better reproductions (a later "
            "settling window, or a start-up torque 18-31 times the printed "
            "one); how close this run gets to the printed figures is each "
            "case's 'verdict' and 'closeness'"),
        "cases": {},
        "files": {"metrics": METRICS_FILE, "comparison": TABLE_FILE,
                  "timing": TIMING_FILE},
    }
    timing: dict[str, Any] = {"cases": {}}
    if per_case:
        case_tasks = [dict(simulations=tasks[2 * i:2 * i + 2],
                           figures=figures, formats=formats)
                      for i in range(len(cases))]
        results = run_tasks(_case_task, case_tasks, jobs,
                            label=lambda task: task["simulations"][0][
                                "label"],
                            prepare=_precompile(jobs, len(case_tasks)),
                            workers=workers)
        sim_wall = max(r[2] for r in results) - wall_start
    else:
        runs = run_simulations(tasks, jobs, workers)
        sim_wall = time.perf_counter() - start
    with staged_outputs(out_dir, METRICS_FILE,
                        is_reproduction_output) as stage:
        if per_case:
            outputs = [r[0] for r in results]
            for _, files, _ in results:
                for name, data in files.items():
                    atomic_write_bytes(os.path.join(stage, name), data)
            log(f"wrote the figures into {out_dir}")
        else:
            log(f"writing the results into {out_dir}")
            outputs = [_case_outputs(case, runs[2 * i], runs[2 * i + 1],
                                     stage, figures, formats)
                       for i, case in enumerate(cases)]
        written = [METRICS_FILE, TABLE_FILE, TIMING_FILE]
        total_sim = 0.0
        for case, (entry, case_time, nsteps, simulated) in zip(cases,
                                                               outputs):
            document["cases"][case.name] = entry
            timing["cases"][case.name] = case_time
            total_sim += simulated
            st = entry["metrics"]["stabilizability"]
            log(f"[{case.name}] done: {nsteps} steps, "
                f"{st['riccati_solves']} Riccati solves, stabilizable at "
                f"every step: {st.get('held_at_every_step')}")
        written += os.listdir(stage)            # the figures, all formats
        document["files"]["written"] = sorted(written)
        write_comparison(document, stage)
        wall = time.perf_counter() - start
        timing.update({
            "wall_time_s": wall, "simulation_wall_time_s": sim_wall,
            "simulated_seconds": float(total_sim), "jobs": int(jobs),
            "real_time_factor": float(total_sim) / max(sim_wall, 1e-12)})
        atomic_write_json(os.path.join(stage, TIMING_FILE),
                          _json_ready(timing), allow_nan=False)
        write_metrics_json(document, stage)
    log(f"wrote {os.path.join(out_dir, METRICS_FILE)}, "
        f"{os.path.join(out_dir, TABLE_FILE)} and "
        f"{len(written) - 3} figure file(s) in {wall:.1f} s")
    return document
