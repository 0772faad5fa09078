"""Time sdrectl's verified CARE against SciPy and python-control.

Run ``python benchmarks/bench_riccati.py [--repeats N] [--systems N]``.

All contenders are timed side by side in one run: for every repeat and every
random 12-state system, each contender is called once, in an order that
rotates between repeats, so machine load affects them alike.  The table gives
the median time per call and its ratio to ``scipy.linalg.solve_continuous_are``
and to ``control.lqr``.  Note that ``care`` also validates its inputs and
verifies the result (residual and closed-loop eigenvalues), which the others
do not.  Nothing here asserts on timings.
"""

import argparse
import os
import time

import numpy as np
import scipy.linalg

import control as ct

from sdrectl.riccati import care


def random_systems(count, n, m, seed=0):
    """Random stabilizable systems with a few unstable modes."""
    rng = np.random.default_rng(seed)
    systems = []
    for _ in range(count):
        A = rng.standard_normal((n, n)) / np.sqrt(n) - 0.5 * np.eye(n)
        B = rng.standard_normal((n, m))
        systems.append((A, B, np.eye(n), np.eye(m)))
    return systems


def contenders(warm_starts):
    """Name -> callable(index, A, B, Q, R)."""
    return {
        "sdrectl care (auto: slicot sb02od)":
            lambda i, A, B, Q, R: care(A, B, Q, R),
        "sdrectl care (method='scipy')":
            lambda i, A, B, Q, R: care(A, B, Q, R, method="scipy"),
        "sdrectl care (auto, warm start X0)":
            lambda i, A, B, Q, R: care(A, B, Q, R, X0=warm_starts[i]),
        "scipy solve_continuous_are":
            lambda i, A, B, Q, R: scipy.linalg.solve_continuous_are(A, B, Q,
                                                                    R),
        "control.lqr (slycot sb02md)":
            lambda i, A, B, Q, R: ct.lqr(A, B, Q, R),
    }


def measure(systems, functions, repeats):
    """Median seconds per call of every function, interleaved."""
    names = list(functions)
    samples = {name: [] for name in names}
    for repeat in range(repeats):
        shift = repeat % len(names)
        order = names[shift:] + names[:shift]
        for index, system in enumerate(systems):
            for name in order:
                start = time.perf_counter()
                functions[name](index, *system)
                samples[name].append(time.perf_counter() - start)
    return {name: float(np.median(values)) for name, values in
            samples.items()}


def warm_starts_for(systems):
    """Solutions of slightly different problems, like the previous SDRE step."""
    starts = []
    for A, B, Q, R in systems:
        starts.append(care(A - 1e-3 * np.eye(A.shape[0]), B, Q, R).X)
    return starts


def print_table(medians, n, m, repeats, count):
    scipy_time = medians["scipy solve_continuous_are"]
    lqr_time = medians["control.lqr (slycot sb02md)"]
    print(f"\nCARE timings: {count} random systems, n={n}, m={m}, "
          f"{repeats} repeats (median per call)\n")
    header = f"{'solver':38} {'median [us]':>12} {'/ scipy':>9} {'/ lqr':>9}"
    print(header)
    print("-" * len(header))
    for name, seconds in medians.items():
        print(f"{name:38} {1e6 * seconds:12.1f} {seconds / scipy_time:9.2f} "
              f"{seconds / lqr_time:9.2f}")


def report_warm_start(systems, warm_starts):
    iterations = [care(*system, X0=x0).iterations
                  for system, x0 in zip(systems, warm_starts)]
    methods = {care(*system, X0=x0).method
               for system, x0 in zip(systems, warm_starts)}
    print(f"\nwarm start: methods used {sorted(methods)}, Newton iterations "
          f"median {np.median(iterations):g}, max {max(iterations)}")


def print_environment():
    threads = {name: os.environ.get(name, "unset") for name in
               ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")}
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"cpus={os.cpu_count()} load(1 min)={load:.2f} "
          + " ".join(f"{k}={v}" for k, v in threads.items()))
    print("note: on a loaded machine multi-threaded BLAS can make 12x12 "
          "solves 10-50x slower; compare with OPENBLAS_NUM_THREADS=1.")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=30)
    parser.add_argument("--systems", type=int, default=10)
    parser.add_argument("--states", type=int, default=12)
    parser.add_argument("--inputs", type=int, default=3)
    args = parser.parse_args()

    print_environment()
    systems = random_systems(args.systems, args.states, args.inputs)
    warm_starts = warm_starts_for(systems)
    functions = contenders(warm_starts)
    for index, system in enumerate(systems):        # warm-up, imports
        for function in functions.values():
            function(index, *system)
    medians = measure(systems, functions, args.repeats)
    print_table(medians, args.states, args.inputs, args.repeats,
                args.systems)
    report_warm_start(systems, warm_starts)


if __name__ == "__main__":
    main()
