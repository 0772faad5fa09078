#!/usr/bin/env python
"""Wall time and real-time factor of the paper reproduction.

Runs what ``sdrectl reproduce`` runs (both cases, each with its companion run;
10 s horizon; RK4 at 0.01 s; 2 worker processes) and reports

* the wall time of the whole reproduction (simulation, metrics, figures,
  files), and
* the real-time factor: simulated seconds per wall-clock second, for the
  whole (all four simulations over the simulation wall time) and for each
  single simulation (its own ``ct.input_output_response`` time).

and, for the paper's 10 s nominal loop through ``ct.input_output_response``
(in this process, CPU-time medians of interleaved runs):

* the loop's CPU time and real-time factor for the tracker's diagnostics
  ``False``/``'lean'``/``'full'``, with and without ``warm_start``, for the
  plant step as it is (the compiled RK4 sample of the 2-RRR when numba is
  there) and as it was (python stages, each through ``SDRESystem._update``
  with its checks, the plant's output function, and the blocks joined by
  ``ct.interconnect`` instead of ``sdrectl.interconnect``);
* the per-step pieces beside each other: the plant's RK4 sample (compiled
  kernel / lean python stages / checked python stages), the plant output,
  the reference lookup, and the interconnection's own cost (the first
  second of the loop with a zero-cost controller that replays the recorded
  torques).

Usage::

    python benchmarks/bench_reproduce.py [--jobs 2] [--t-final 10] [--json FILE]
                                         [--loop-only | --no-loop] [--repeat 3]

BLAS threads are limited to one per process before numpy is imported (the
12×12 linear algebra is several times slower with threaded OpenBLAS).
"""

import os

for _name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_name, "1")

import argparse  # noqa: E402
import contextlib  # noqa: E402
import json  # noqa: E402
import platform  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402


# --------------------------------------------------------------- the loop
def _median_us(fn, number, repeat=7):
    fn()
    samples = []
    for _ in range(repeat):
        t0 = time.thread_time_ns()
        for _ in range(number):
            fn()
        samples.append((time.thread_time_ns() - t0) / number / 1e3)
    samples.sort()
    return samples[len(samples) // 2]


@contextlib.contextmanager
def _as_before():
    """The plant step, its output and the loop as they were before the fast
    paths: every RK4 stage through the plant's checked
    ``SDRESystem._update``, the output through ``ZOHOutput``, the blocks
    joined by ``ct.interconnect`` (which resolves the static signals twice
    per step) instead of ``sdrectl.interconnect``.  (Patches sdrectl's own
    classes and modules only.)"""
    import importlib
    import control as ct
    dmod = importlib.import_module("sdrectl.discretize")   # not the function
    from sdrectl.paper import loop
    from sdrectl.plants.rrr2 import Elastic2RRR
    saved = (dmod.ZOHUpdate._lean, dmod._output_function,
             Elastic2RRR._zoh_step, loop.interconnect)
    dmod.ZOHUpdate._lean = property(lambda self: False)
    dmod._output_function = dmod.ZOHOutput
    Elastic2RRR._zoh_step = lambda self, *args: None
    loop.interconnect = ct.interconnect
    try:
        yield
    finally:
        (dmod.ZOHUpdate._lean, dmod._output_function,
         Elastic2RRR._zoh_step, loop.interconnect) = saved


def _loop_cpu(diagnostics, warm_start, before, t_final):
    """CPU seconds of one ``ct.input_output_response`` of the nominal loop."""
    import control as ct
    from sdrectl.paper import loop
    with (_as_before() if before else contextlib.nullcontext()):
        lp = loop.build_loop("nominal", diagnostics=diagnostics,
                             warm_start=warm_start)
        x0 = loop.initial_state(lp.plant, lp.reading)
        lp.tracker.reset()
        t = loop._time_grid(t_final, loop.PAPER_DT)
        t0 = time.thread_time()
        ct.input_output_response(lp.system, t, X0=x0)
        return time.thread_time() - t0


class _Replay:
    """Output function replaying recorded torques (a zero-cost controller)."""

    def __init__(self, u, dt):
        self.u, self.dt = u, dt

    def __call__(self, t, x, inputs, params):
        return self.u[:, int(round(t / self.dt))].copy()


def loop_tables(t_final, repeat):
    import control as ct
    import numpy as np
    from sdrectl._linalg import COMPILED_DEFAULT
    from sdrectl.discretize import ZOHOutput, ZOHUpdate, _rk4
    from sdrectl.paper import loop
    from sdrectl.paper.reference import _no_update
    import sdrectl

    configs = [(d, w) for w in (False, True) for d in (False, "lean", "full")]
    rows = {}
    for _ in range(repeat):                  # interleaved: one of each
        for d, w in configs:
            for before in (False, True):
                if before and w:
                    continue
                rows.setdefault((d, w, before), []).append(
                    _loop_cpu(d, w, before, t_final))
    print(f"\nnominal loop, {t_final:g} s through ct.input_output_response "
          f"(CPU s, median of {repeat}; compiled plant step: "
          f"{COMPILED_DEFAULT})")
    print(f"  {'diagnostics':12s} {'warm_start':10s} {'ours':>8s} "
          f"{'x real time':>11s} {'before':>8s} {'x real time':>11s} "
          f"{'ratio':>6s}")
    result = {}
    for d, w in configs:
        ours = float(np.median(rows[(d, w, False)]))
        line = (f"  {str(d):12s} {str(w):10s} {ours:8.3f} "
                f"{t_final / ours:11.1f}")
        entry = {"ours_cpu_s": ours, "ours_real_time_factor": t_final / ours}
        if (d, w, True) in rows:
            old = float(np.median(rows[(d, w, True)]))
            line += f" {old:8.3f} {t_final / old:11.1f} {old / ours:6.2f}"
            entry.update(before_cpu_s=old,
                         before_real_time_factor=t_final / old)
        print(line)
        result[f"{d}/{w}"] = entry

    # per-step pieces, on the states of a recorded run
    run = loop.simulate("nominal", t_final=t_final, diagnostics=False)
    lp = loop.build_loop("nominal", diagnostics=False)
    plant, params = lp.plant, dict(lp.plant.params)
    step = ZOHUpdate(plant, "rk4", 1, loop.PAPER_DT)
    step.checked = True
    states = [np.ascontiguousarray(x) for x in run.x.T[::10]]
    torques = [np.ascontiguousarray(u) for u in run.u.T[::10]]
    pairs = list(zip(states, torques))

    def sample(path):
        def go():
            for x, u in pairs:
                path(x, u)
        return go

    pieces = {}
    if getattr(plant, "compiled", False):
        pieces["plant RK4 sample: compiled kernel"] = sample(
            lambda x, u: plant._zoh_step("rk4", x, u, step.h, 1, params))
    pieces["plant RK4 sample: lean python stages"] = sample(
        lambda x, u: _rk4(step._sdc_derivative, 0.0, x, step.h, u, params))
    pieces["plant RK4 sample: checked stages (before)"] = sample(
        lambda x, u: _rk4(step._derivative, 0.0, x, step.h, u, params))
    out_before = ZOHOutput(plant)
    pieces["plant output: none (python-control's x)"] = sample(
        lambda x, u: x[:12])
    pieces["plant output: ZOHOutput (before)"] = sample(
        lambda x, u: out_before(0, x, u, params))
    ref = lp.reference.outfcn
    times = run.t[::10].tolist()
    pieces["reference block output"] = lambda: [ref(t, [], [], None)
                                                for t in times]
    timings = {k: [] for k in pieces}
    for _ in range(3):
        for k, fn in pieces.items():
            timings[k].append(_median_us(fn, 3) / len(pairs))
    print("\nper-step pieces (µs per call, CPU medians over the states of "
          "a recorded run)")
    for k, v in timings.items():
        print(f"  {k:45s} {float(np.median(v)):8.1f}")
        result[k] = float(np.median(v))

    # the interconnection's own cost: the loop with a zero-cost controller
    def replay_loop(before):
        with (_as_before() if before else contextlib.nullcontext()):
            lp = loop.build_loop("nominal", diagnostics=False)
            tr = lp.tracker
            fake = ct.nlsys(_no_update, _Replay(run.u, loop.PAPER_DT),
                            inputs=tr.input_labels, outputs=tr.output_labels,
                            states=0, dt=loop.PAPER_DT, name=tr.name)
            join = ct.interconnect if before else sdrectl.interconnect
            system = join([lp.sim_plant, fake, lp.reference],
                          outputs=lp.system.output_labels)
            x0 = loop.initial_state(lp.plant, lp.reading)
            # the open loop is unstable (eigenvalues up to +7/s): over 1 s
            # the replayed torques keep it near the recorded run
            t = loop._time_grid(min(t_final, 1.0), loop.PAPER_DT)
            t0 = time.thread_time()
            ct.input_output_response(system, t, X0=x0)
            return (time.thread_time() - t0) / t.size * 1e6
    rep = {False: [], True: []}
    for _ in range(repeat):
        for before in (False, True):
            rep[before].append(replay_loop(before))
    ours, old = float(np.median(rep[False])), float(np.median(rep[True]))
    print(f"\nloop with a zero-cost controller (replayed torques), µs per "
          f"step: ours {ours:.0f}, before {old:.0f} ({old / ours:.2f}x)")
    result["zero_cost_controller_us_per_step"] = {"ours": ours,
                                                  "before": old}
    return result


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--t-final", type=float, default=10.0)
    parser.add_argument("--method", default="rk4", choices=("rk4", "adaptive"))
    parser.add_argument("--json", default=None,
                        help="also write the figures to this JSON file")
    parser.add_argument("--repeat", type=int, default=3,
                        help="interleaved runs per loop configuration")
    which = parser.add_mutually_exclusive_group()
    which.add_argument("--loop-only", action="store_true",
                       help="only the loop tables, not the reproduction")
    which.add_argument("--no-loop", action="store_true",
                       help="only the reproduction, not the loop tables")
    args = parser.parse_args(argv)

    loop_result = None
    if not args.no_loop:
        loop_result = loop_tables(args.t_final, args.repeat)
    if args.loop_only:
        if args.json:
            with open(args.json, "w") as fh:
                json.dump({"loop": loop_result}, fh, indent=2)
        return {"loop": loop_result}

    from sdrectl.paper.run import reproduce

    with tempfile.TemporaryDirectory() as out:
        start = time.perf_counter()
        reproduce(("nominal", "model-error"), out, method=args.method,
                  t_final=args.t_final, jobs=args.jobs, progress=False)
        wall = time.perf_counter() - start
        with open(os.path.join(out, "timing.json")) as fh:
            timing = json.load(fh)
    per_run = timing["cases"]
    result = {
        "cpu_count": os.cpu_count(),
        "python": platform.python_version(),
        "method": args.method,
        "jobs": args.jobs,
        "t_final": args.t_final,
        "simulations": 2 * len(per_run),
        "wall_time_s": wall,
        "simulation_wall_time_s": timing["simulation_wall_time_s"],
        "simulated_seconds": timing["simulated_seconds"],
        "real_time_factor_overall": timing["real_time_factor"],
        "per_case": per_run,
        "loop": loop_result,
    }
    print(f"reproduction of both cases ({result['simulations']} simulations "
          f"of {args.t_final:g} s, {args.method}, {args.jobs} jobs, "
          f"{result['cpu_count']} CPUs)")
    print(f"  wall time           {wall:7.2f} s (simulation "
          f"{result['simulation_wall_time_s']:.2f} s)")
    print(f"  real-time factor    {result['real_time_factor_overall']:7.2f} "
          f"simulated s per wall s (all simulations)")
    for name, t in per_run.items():
        print(f"  {name:12s}        {t['real_time_factor']:7.2f} per single "
              f"simulation ({t['wall_time_s']:.2f} s wall)")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(result, fh, indent=2)
    return result


if __name__ == "__main__":
    main()
