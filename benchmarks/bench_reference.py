"""Cost of the paper's joint-space reference per control step.

Compares, side by side in one run on the same machine, over the paper's
10 s at 0.01 s (1001 steps):

* ``per-step``: inverse kinematics and Eq. (38) at every step (what
  ``reference_block`` did before it precomputed its sample grid);
* ``block``: ``reference_block(..., dt=0.01)``, which computes the grid
  ``0 <= k dt <= T`` once when built and looks it up; its build cost is
  reported separately and included in ``block incl. build``;
* ``feedforward``: ``paper_feedforward`` (x_d and u_d for the trajgen
  pattern), generated once for the whole run.

Prints CPU-time medians (``time.thread_time_ns``) over interleaved repeats,
and ratios to ``per-step``.

Run:  python benchmarks/bench_reference.py [--repeats 5]
"""

import argparse
import statistics
import time

import numpy as np

from sdrectl.paper import loop, reference

DT = 0.01
STEPS = 1001


def per_step(plant, times):
    for t in times:
        reference.joint_reference(plant, t)


def block_lookup(block, times):
    for t in times:
        block.output(t, [], [])


def build_block(plant):
    return reference.reference_block([f"r{i}" for i in range(6)],
                                     space="joint", plant=plant, dt=DT)


def timed(fn, *args):
    t0 = time.thread_time_ns()
    out = fn(*args)
    return (time.thread_time_ns() - t0) * 1e-9, out


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    plant = loop.make_plant()
    times = (np.arange(STEPS) * DT).tolist()
    rows = {"per-step": [], "block build": [], "block lookup": [],
            "block incl. build": [], "feedforward (x_d, u_d)": []}
    for _ in range(args.repeats):
        rows["per-step"].append(timed(per_step, plant, times)[0])
        build, block = timed(build_block, plant)
        look = timed(block_lookup, block, times)[0]
        rows["block build"].append(build)
        rows["block lookup"].append(look)
        rows["block incl. build"].append(build + look)
        rows["feedforward (x_d, u_d)"].append(
            timed(reference.paper_feedforward, plant, np.array(times))[0])
    base = statistics.median(rows["per-step"])
    print(f"paper reference, {STEPS} steps at {DT} s, median of "
          f"{args.repeats} (CPU time)")
    print(f"{'piece':<24} {'total s':>9} {'us/step':>9} {'vs per-step':>12}")
    for name, vals in rows.items():
        m = statistics.median(vals)
        print(f"{name:<24} {m:9.4f} {m / STEPS * 1e6:9.1f} {m / base:12.3f}")


if __name__ == "__main__":
    main()
