"""Per-step cost of the SDRE Riccati update versus the number of states.

The plant is a chain of ``n / 2`` masses joined by cubic springs (force
``k (d + d^3)`` on the elongation ``d``; SDC ``k (1 + d^2) d``), one force
per mass, ``Q = I``, ``R = I``.  A slowly oscillating trajectory is
replayed (0.01 s steps), and at every step each contender solves the frozen
equation once, in an order that rotates from step to step:

* ``naive``: ``control.lqr(A(x), B, Q, R)``;
* ``care``: sdrectl's verified cold solve (SLICOT sb02md), weights
  validated once (``validated=True``);
* ``warm``: :class:`sdrectl.riccati.WarmRiccati`, warm-started from the
  previous step and verified at every step.

Prints CPU-time medians (``time.thread_time_ns``), the ratio naive / warm,
and the exponent ``p`` of a least-squares fit ``t ~ n^p`` over n >= 12.

Run:  python benchmarks/bench_scaling.py [--sizes 4 8 12 ... 96]
"""

import argparse
import os
import statistics
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np                                          # noqa: E402
import control as ct                                        # noqa: E402

from sdrectl.riccati import WarmRiccati, care               # noqa: E402
from _chain import chain_A                                  # noqa: E402

SIZES = (4, 8, 12, 16, 24, 32, 48, 64, 96)


def chain_sdc(x, nmass, stiffness=4.0, damping=0.2):
    """``A(x)`` of the chain; ``x = [positions, velocities]``."""
    return chain_A(x, nmass, stiffness, damping)


def trajectory(nmass, steps, dt=0.01):
    phase = np.linspace(0.0, np.pi, nmass)
    out = []
    for k in range(steps):
        t = k * dt
        q = 0.8 * np.sin(2.0 * t + phase)
        dq = 1.6 * np.cos(2.0 * t + phase)
        out.append(np.concatenate([q, dq]))
    return out


def measure(n, steps):
    nmass = n // 2
    B = np.vstack([np.zeros((nmass, nmass)), np.eye(nmass)])
    Q, R = np.eye(n), np.eye(nmass)
    warm = WarmRiccati()
    contenders = {
        "naive ct.lqr": lambda A: ct.lqr(A, B, Q, R),
        "care (cold)": lambda A: care(A, B, Q, R, validated=True),
        "WarmRiccati": lambda A: warm.solve(A, B, Q, R, validated=True),
    }
    names = list(contenders)
    samples = {name: [] for name in names}
    for k, x in enumerate(trajectory(nmass, steps)):
        A = chain_sdc(x, nmass)
        shift = k % len(names)
        for name in names[shift:] + names[:shift]:
            start = time.thread_time_ns()
            contenders[name](A)
            samples[name].append(time.thread_time_ns() - start)
    medians = {name: statistics.median(v[1:]) / 1e3
               for name, v in samples.items()}    # step 0: cold for warm
    return medians, warm


def exponent(sizes, times):
    keep = [i for i, n in enumerate(sizes) if n >= 12]
    slope, _ = np.polyfit(np.log([sizes[i] for i in keep]),
                          np.log([times[i] for i in keep]), 1)
    return slope


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=SIZES)
    parser.add_argument("--steps", type=int, default=0,
                        help="steps per size (default: 60 for n <= 24, "
                             "then fewer)")
    args = parser.parse_args()
    rows = []
    print(f"chain of n/2 masses, one force per mass; CPU-time medians [µs] "
          f"per step, OPENBLAS_NUM_THREADS="
          f"{os.environ.get('OPENBLAS_NUM_THREADS')}")
    print(f"{'n':>4s} {'naive ct.lqr':>13s} {'care (cold)':>12s} "
          f"{'WarmRiccati':>12s} {'naive/warm':>11s} {'newton':>7s} "
          f"{'fallbacks':>9s}")
    for n in args.sizes:
        steps = args.steps or (60 if n <= 24 else 30 if n <= 48 else 12)
        medians, warm = measure(n, steps)
        rows.append(medians)
        print(f"{n:4d} {medians['naive ct.lqr']:13.1f} "
              f"{medians['care (cold)']:12.1f} "
              f"{medians['WarmRiccati']:12.1f} "
              f"{medians['naive ct.lqr'] / medians['WarmRiccati']:11.2f} "
              f"{warm.methods.get('newton', 0):7d} {warm.fallbacks:9d}")
    if sum(n >= 12 for n in args.sizes) >= 2:
        print("fitted exponent p (t ~ n^p, n >= 12): " + ", ".join(
            f"{name} {exponent(args.sizes, [r[name] for r in rows]):.2f}"
            for name in rows[0]))


if __name__ == "__main__":
    main()
