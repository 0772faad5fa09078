"""Cost of an SDRE tracker inside python-control's interconnect.

Compares, side by side in one run on the same machine:

* ``sdrectl``: ``sdre_tracker`` (SLICOT, solution cache keyed on the exact
  input, diagnostics on and off);
* ``naive``: a ``ct.nlsys`` static block that calls
  ``scipy.linalg.solve_continuous_are`` at every output evaluation, which is
  what one writes without knowing that interconnect evaluates outputs
  several times per step.

The plant is a 12-state chain of six masses with cubic springs, in SDC form,
simulated as the paper does: RK4 at 0.01 s with the control held.
Prints medians over repeats, and the ratios to the naive block.

Run:  python benchmarks/bench_controller.py [--repeats 5] [--horizon 2]
"""

import argparse
import statistics
import time

import numpy as np
import scipy.linalg
import control as ct

import sdrectl
from _chain import chain_A as chain_sdc

NMASS = 6


def chain_A(x, p):
    """x = [q, dq]; spring i between masses i-1 and i, force k(d + d^3)."""
    return chain_sdc(x, NMASS)


def chain_B(x, p):
    B = np.zeros((2 * NMASS, 3))
    B[NMASS, 0] = B[NMASS + 2, 1] = B[NMASS + 4, 2] = 1.0
    return B


def plant():
    return sdrectl.sdresys(chain_A, chain_B, states=2 * NMASS, inputs=3,
                           name="chain")


H = np.zeros((3, 2 * NMASS))
H[0, 1], H[1, 3], H[2, 5] = 1.0, 1.0, 1.0
Q, R = 100.0 * np.eye(3), np.eye(3)


def naive_tracker(model, dt):
    n = model.nstates
    calls = {"solves": 0}

    def out(t, _x, u, p):
        x, z = u[:n], u[n:]
        A, B, _ = model.sdc(x)
        P = scipy.linalg.solve_continuous_are(A, B, H.T @ Q @ H, R)
        calls["solves"] += 1
        K = np.linalg.solve(R, B.T @ P)
        s = -np.linalg.solve((A - B @ K).T, H.T @ Q @ z)
        return -K @ x + np.linalg.solve(R, B.T @ s)

    block = ct.nlsys(None, out, inputs=list(model.state_labels)
                     + [f"r[{i}]" for i in range(3)],
                     outputs=list(model.input_labels), dt=dt, name="naive")
    return block, calls


def run(kind, horizon, dt=0.01):
    model = plant()
    if kind == "naive":
        ctrl, calls = naive_tracker(model, dt)
    else:
        ctrl = sdrectl.sdre_tracker(model, Q, R, H=H, dt=dt,
                                    diagnostics=(kind == "sdrectl+diag"))
    loop = ct.interconnect([sdrectl.discretize(model, dt), ctrl],
                           inputs=["r[0]", "r[1]", "r[2]"])
    t = np.arange(0, horizon, dt)
    z = np.vstack([0.5 * np.ones_like(t), np.zeros_like(t),
                   -0.5 * np.ones_like(t)])
    start = time.perf_counter()
    ct.input_output_response(loop, t, z, initial_state=np.zeros(2 * NMASS)
                             + 1e-3)
    wall = time.perf_counter() - start
    solves = calls["solves"] if kind == "naive" else ctrl.nsolves
    return wall, solves, len(t)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--horizon", type=float, default=2.0)
    args = parser.parse_args()
    kinds = ["naive", "sdrectl", "sdrectl+diag"]
    walls = {k: [] for k in kinds}
    solves = {}
    for _ in range(args.repeats):
        for kind in kinds:                  # interleaved: same machine load
            wall, nsolve, steps = run(kind, args.horizon)
            walls[kind].append(wall)
            solves[kind] = nsolve
    base = statistics.median(walls["naive"])
    print(f"12-state chain, {steps} steps of 0.01 s, median of "
          f"{args.repeats} runs")
    print(f"{'controller':<14}{'wall [s]':>10}{'solves':>9}"
          f"{'solves/step':>13}{'time ratio':>12}")
    for kind in kinds:
        med = statistics.median(walls[kind])
        print(f"{kind:<14}{med:>10.3f}{solves[kind]:>9d}"
              f"{solves[kind] / steps:>13.2f}{med / base:>12.2f}")


if __name__ == "__main__":
    main()
