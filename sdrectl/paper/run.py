"""End-to-end reproduction: simulate the cases, compute metrics, write outputs.

:func:`reproduce` is what ``sdrectl reproduce`` calls.  Every case needs two
simulations (the run itself and the companion run from the reference's
initial pose, which defines the settling window, :mod:`.metrics`); with
``jobs > 1`` they run in parallel worker processes.

BLAS threads
------------
The Riccati and diagnostics work is on 12×12 matrices, for which a threaded
OpenBLAS is several times *slower* than a single thread (thread start-up
dominates).  Worker processes are therefore started with
``OPENBLAS_NUM_THREADS=1`` (and the OpenMP/MKL equivalents) unless the user
has set them; for in-process use, set them before importing numpy.
"""

import multiprocessing
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from .cases import (DEFAULT_READING, PAPER_RESULTS, get_case, get_reading,
                    weights)
from .figures import save_case_figures
from .loop import (DEFAULT_SUBSTEPS, DEFAULT_T_FINAL, PAPER_DT, simulate,
                   steady_state_offset)
from .metrics import compute_metrics
from .reference import MOTION_PERIOD
from .report import (closeness, comparison_rows, verdict, write_comparison,
                     write_metrics_json)

__all__ = ["Progress", "reproduce", "run_case", "run_simulations",
           "case_entry", "BLAS_THREAD_VARIABLES"]

BLAS_THREAD_VARIABLES = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS",
                         "MKL_NUM_THREADS")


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

    def __init__(self, label, t_final, stream=None, step=10):
        self.label, self.t_final = label, float(t_final)
        self.stream = sys.stderr if stream is None else stream
        self.step = int(step)
        self._next = 0
        self._t = -np.inf

    def __call__(self, t):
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

    def finish(self):
        """Print the remaining lines up to 100 %."""
        self(self.t_final)


def _limit_blas_threads():
    for name in BLAS_THREAD_VARIABLES:
        os.environ.setdefault(name, "1")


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


def run_simulations(tasks, jobs=1):
    """Run simulation tasks (dicts of :func:`simulate` keywords), maybe in parallel.

    Each task also holds ``label`` and ``show_progress``.  Returns the
    :class:`SimulationResult` objects in task order.
    """
    jobs = max(1, int(jobs))
    if jobs == 1 or len(tasks) == 1:
        return [_simulate_task(t) for t in tasks]
    _limit_blas_threads()
    context = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=min(jobs, len(tasks)),
                             mp_context=context) as pool:
        return list(pool.map(_simulate_task, tasks))


def _tasks(case, reading, method, t_final, dt, substeps, progress):
    common = dict(case=case.name, reading=reading, method=method,
                  t_final=t_final, dt=dt, substeps=substeps)
    return [dict(common, label=case.name, show_progress=progress),
            dict(common, label=f"{case.name} companion",
                 show_progress=progress, on_reference=True)]


def case_entry(case, run, companion):
    """The metrics.json entry of one case (metrics, paper, comparison)."""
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
        "timing": {"wall_time_s": run.wall_time,
                   "companion_wall_time_s": companion.wall_time,
                   "real_time_factor": run.real_time_factor},
    }


def run_case(case="nominal", reading=None, *, method="rk4",
             t_final=DEFAULT_T_FINAL, dt=PAPER_DT,
             substeps=DEFAULT_SUBSTEPS, progress=False, jobs=1):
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


def reproduce(cases=("nominal", "model-error"), out_dir="reproduction", *,
              reading=None, method="rk4", t_final=DEFAULT_T_FINAL,
              dt=PAPER_DT, substeps=DEFAULT_SUBSTEPS, progress=True, jobs=2,
              figures=True, log=None):
    """Reproduce the paper's Section 4 and write metrics, table and figures.

    Parameters
    ----------
    cases : sequence of str
        Case names (:data:`sdrectl.paper.cases.CASES`).
    out_dir : str
        Output directory (created if needed).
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
        Write the PNG figures.
    log : callable, optional
        Called with status messages (default: print to stderr if
        `progress`).

    Returns
    -------
    dict
        The metrics.json document; its ``files`` entry lists what was
        written.
    """
    cases = [get_case(c) for c in cases]
    reading = get_reading(reading)
    if log is None:
        def log(message):
            if progress:
                print(message, file=sys.stderr, flush=True)
    _check_out_dir(out_dir)
    start = time.perf_counter()
    tasks = []
    for case in cases:
        tasks += _tasks(case, reading, method, t_final, dt, substeps,
                        progress)
    log(f"simulating {len(cases)} case(s), reading {reading.name!r}, "
        f"method {method}, {t_final:g} s, {len(tasks)} runs on {jobs} "
        f"worker(s)")
    runs = run_simulations(tasks, jobs)
    sim_wall = time.perf_counter() - start
    document = {
        "generated_by": "sdrectl reproduce",
        "paper": "Tracking control of elastic joint parallel robots via "
                 "state-dependent Riccati equation (Section 4)",
        "settings": {"method": method, "dt": dt, "substeps": substeps,
                     "t_final": t_final, "motion_period": MOTION_PERIOD,
                     "integrator": ("RK4, zero-order hold" if method == "rk4"
                                    else "solve_ivp RK45, continuous loop")},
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
        "files": {},
    }
    for i, case in enumerate(cases):
        run, companion = runs[2 * i], runs[2 * i + 1]
        entry = case_entry(case, run, companion)
        if figures:
            paths = save_case_figures(run, case, out_dir, entry["metrics"])
            entry["figures"] = {k: os.path.basename(p)
                                for k, p in paths.items()}
        document["cases"][case.name] = entry
        st = entry["metrics"]["stabilizability"]
        log(f"[{case.name}] done: {run.nsteps} steps, {st['riccati_solves']} "
            f"Riccati solves, stabilizable at every step: "
            f"{st.get('held_at_every_step')}")
    total_sim = sum(r.t[-1] for r in runs)
    wall = time.perf_counter() - start
    document["timing"] = {
        "wall_time_s": wall, "simulation_wall_time_s": sim_wall,
        "simulated_seconds": float(total_sim), "jobs": int(jobs),
        "real_time_factor": float(total_sim) / max(sim_wall, 1e-12)}
    document["files"]["metrics"] = os.path.basename(
        write_metrics_json(document, out_dir))
    document["files"]["comparison"] = os.path.basename(
        write_comparison(document, out_dir))
    write_metrics_json(document, out_dir)
    log(f"wrote {os.path.join(out_dir, document['files']['metrics'])} and "
        f"{os.path.join(out_dir, document['files']['comparison'])} in "
        f"{wall:.1f} s")
    return document
