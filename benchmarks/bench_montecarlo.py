#!/usr/bin/env python
"""Monte Carlo sweeps: runs per second against workers; cost per run of Dask.

Measured side by side in one process, in interleaved repeats (medians):

1. **Throughput.**  The same sweep of the paper's model-error family
   (``--robot-t-final`` s per run) in this process (``workers=0``) and on
   local Dask clusters of 1 and 2 worker processes: runs per second, and
   the ratio to the in-process sweep; beside it, the median CPU time of a
   run in its own thread (the ``cpu_time`` column), which tells Dask's
   cost apart from a busy machine's.
2. **Overhead per run.**  A sweep of very short runs (the pendulum example
   of :mod:`sdrectl.montecarlo`, 5 steps) in this process and on the
   1-worker cluster: ``(wall per run on the cluster) - (wall per run here)``
   is what Dask adds to each run (scheduling, pickling the recipe and the
   row, the round trip).

The clusters are started once, before the repeats (their start-up time is
reported on its own), and reached by address, as a user's cluster is.
Wall-clock time is the measure here, not thread CPU time: the point is
parallel throughput, and the driver mostly waits.

Usage::

    python benchmarks/bench_montecarlo.py [--n 8] [--repeats 3]
        [--robot-t-final 0.2] [--json FILE]
"""

import os

for _name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_name, "1")

import argparse  # noqa: E402
import logging  # noqa: E402
import platform  # noqa: E402
import statistics  # noqa: E402
import time  # noqa: E402
from functools import partial  # noqa: E402


def _sweep_wall(build, sampler, reduce, n, **where):
    from sdrectl.montecarlo import montecarlo
    start = time.perf_counter()
    table = montecarlo(build, sampler, n=n, seed=0, reduce=reduce,
                       progress=False, **where)
    wall = time.perf_counter() - start
    if not table.ok.all():
        raise RuntimeError(f"failed runs: {table.failure_message.tolist()}")
    return wall, float(table.cpu_time.median())


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=8,
                        help="runs per robot sweep (default 8)")
    parser.add_argument("--n-short", type=int, default=40,
                        help="runs per overhead sweep (default 40)")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--robot-t-final", type=float, default=0.2)
    parser.add_argument("--json", default=None)
    args = parser.parse_args(argv)

    from distributed import LocalCluster
    logging.getLogger("distributed").setLevel(logging.ERROR)
    from sdrectl.montecarlo import (BLAS_ENVIRONMENT, pendulum_outputs,
                                    pendulum_sampler, pendulum_trial)
    from sdrectl.paper.robustness import (ModelErrorFamily, build_trial,
                                          reduce_run, sample_family)

    family = ModelErrorFamily(t_final=args.robot_t_final)
    robot = (partial(build_trial, family), partial(sample_family, family),
             reduce_run)
    short = (partial(pendulum_trial, t_final=0.05), pendulum_sampler,
             pendulum_outputs)

    clusters, startup = {}, {}
    for k in (1, 2):
        start = time.perf_counter()
        clusters[k] = LocalCluster(
            n_workers=k, threads_per_worker=1, processes=True,
            dashboard_address=":0", env=dict(BLAS_ENVIRONMENT),
            silence_logs=logging.ERROR)
        startup[k] = time.perf_counter() - start
    try:
        where = {"in-process": {"workers": 0}}
        where.update({f"{k} worker(s)": {"client": c.scheduler_address}
                      for k, c in clusters.items()})
        for name, kw in where.items():          # warm up: imports, caches
            _sweep_wall(*robot, 2, **kw)
        robot_walls = {name: [] for name in where}
        robot_cpu = {name: [] for name in where}
        short_walls = {"in-process": [], "1 worker(s)": []}
        for _ in range(args.repeats):
            for name, kw in where.items():
                wall, cpu = _sweep_wall(*robot, args.n, **kw)
                robot_walls[name].append(wall)
                robot_cpu[name].append(cpu)
            for name in short_walls:
                short_walls[name].append(
                    _sweep_wall(*short, args.n_short, **where[name])[0])
    finally:
        for c in clusters.values():
            c.close()

    rate = {name: args.n / statistics.median(w)
            for name, w in robot_walls.items()}
    per_run = {name: statistics.median(w) / args.n_short
               for name, w in short_walls.items()}
    overhead = per_run["1 worker(s)"] - per_run["in-process"]
    print(f"# {os.cpu_count()} cores, Python {platform.python_version()}; "
          f"robot runs of {args.robot_t_final:g} s, {args.n} per sweep; "
          f"medians of {args.repeats} interleaved repeats")
    cpu = {name: statistics.median(v) for name, v in robot_cpu.items()}
    print(f"{'where':>14} {'runs/s':>9} {'vs in-process':>14} "
          f"{'CPU s/run':>10} {'vs in-process':>14}")
    for name, r in rate.items():
        print(f"{name:>14} {r:9.3f} {r / rate['in-process']:14.2f} "
              f"{cpu[name]:10.4f} {cpu[name] / cpu['in-process']:14.2f}")
    print(f"\n{'short runs':>14} {'s per run':>10}")
    for name, s in per_run.items():
        print(f"{name:>14} {s:10.4f}")
    print(f"cluster overhead per run: {1e3 * overhead:.1f} ms "
          f"(ratio {per_run['1 worker(s)'] / per_run['in-process']:.2f})")
    print("cluster start-up: " + ", ".join(
        f"{k} worker(s) {s:.2f} s" for k, s in startup.items()))
    result = {"cpu_count": os.cpu_count(),
              "python": platform.python_version(), "n": args.n,
              "robot_t_final": args.robot_t_final,
              "runs_per_second": rate, "cpu_seconds_per_run": cpu,
              "short_run_seconds": per_run,
              "overhead_per_run_s": overhead, "startup_s": startup,
              "robot_walls": robot_walls, "short_walls": short_walls}
    if args.json:
        from sdrectl._io import atomic_write_json
        atomic_write_json(args.json, result)
    return result


if __name__ == "__main__":
    main()
