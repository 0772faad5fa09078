#!/usr/bin/env python
"""Wall time and real-time factor of the paper reproduction.

Runs what ``sdrectl reproduce`` runs (both cases, each with its companion run;
10 s horizon; RK4 at 0.01 s; 2 worker processes) and reports

* the wall time of the whole reproduction (simulation, metrics, figures,
  files), and
* the real-time factor: simulated seconds per wall-clock second, for the
  whole (all four simulations over the simulation wall time) and for each
  single simulation (its own ``ct.input_output_response`` time).

Usage::

    python benchmarks/bench_reproduce.py [--jobs 2] [--t-final 10] [--json FILE]

BLAS threads are limited to one per process before numpy is imported (the
12×12 linear algebra is several times slower with threaded OpenBLAS).
"""

import os

for _name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_name, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import platform  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--t-final", type=float, default=10.0)
    parser.add_argument("--method", default="rk4", choices=("rk4", "adaptive"))
    parser.add_argument("--json", default=None,
                        help="also write the figures to this JSON file")
    args = parser.parse_args(argv)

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
