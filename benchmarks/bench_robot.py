"""Cost of the SDC and of one SDRE update on elastic-joint arms from a URDF.

The 6-joint (n = 24 states) and 7-joint (n = 28) test arms of
``tests/data`` with elastic joints (:func:`sdrectl.plants.
elastic_joint_robot`) are replayed along a rest-to-rest joint motion:
``--states`` desired states of :func:`sdrectl.plants.robot_feedforward`,
each perturbed by a small random error, in time order.  At every state
each contender runs once, in an order that rotates from state to state so
that machine load affects them alike; the table gives CPU-time medians
(``time.thread_time_ns``) and ratios to the naive update.

Contenders:

* ``sdc``: ``sdc_matrices`` (Pinocchio's ``crba``, ``computeCoriolisMatrix``
  and the mean-value gravity over 5 Gauss nodes, one Cholesky solve);
* ``naive``: the SDC, then ``ct.lqr(A, B, H'QH, R)`` and
  ``u = u_d - K (x - x_d)``;
* ``tracker``: the ``'trajgen'`` SDRE block (continuous design) as a
  closed loop calls it: one output evaluation (warm-started Riccati, the
  pointwise diagnostics, the log);
* ``tracker-sampled-integral``: the recommended block (``'trajgen'``,
  integral action on the joint angles, ``design='sampled'`` at 0.01 s):
  the augmented pair of ``n + 7`` or ``n + 6`` states discretized for the
  hold and the discrete Riccati equation.

Run:  python benchmarks/bench_robot.py [--states 200]

Needs Pinocchio (``pip install -e '.[robots]'``).  Nothing here asserts on
timings.
"""

import argparse
import os
import statistics
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np                                          # noqa: E402
import control as ct                                        # noqa: E402
import pinocchio as pin                                     # noqa: E402

import sdrectl                                              # noqa: E402
from sdrectl.plants import (elastic_joint_robot, rest_to_rest,  # noqa: E402
                            robot_feedforward)

DATA = Path(__file__).resolve().parents[1] / "tests" / "data"
DT = 0.01

ARMS = {
    "arm6": dict(K=[8000, 8000, 4000, 600, 600, 300],
                 Jm=[3e-4, 3e-4, 1.5e-4, 4e-5, 4e-5, 2e-5],
                 pose=[0.0, -1.2, 1.0, -1.4, -1.57, 0.0]),
    "arm7": dict(K=[8000, 8000, 3000, 4000, 600, 600, 300],
                 Jm=[3e-4, 3e-4, 1e-4, 1.5e-4, 4e-5, 4e-5, 2e-5],
                 pose=[0.0, -1.2, 0.3, 1.0, -1.4, -1.57, 0.0]),
}


def arm(name):
    spec = ARMS[name]
    model = pin.buildModelFromUrdf(str(DATA / f"{name}.urdf"))
    K = np.array(spec["K"], dtype=float)
    return elastic_joint_robot(model, K, spec["Jm"], gear_ratio=100.0,
                               damping=K / 500, equilibrium=spec["pose"],
                               name=name)


def replay(plant, count, rng):
    """Desired states, torques, and perturbed states along a motion."""
    n = plant.njoints
    pose = plant.equilibrium_state[:n]
    t = np.arange(count) * DT
    ref = rest_to_rest(t, pose, pose + 0.5, count * DT)
    xd, ud = robot_feedforward(plant, t, *ref)
    x = xd + 1e-3 * rng.standard_normal(xd.shape)
    return xd.T.copy(), ud.T.copy(), x.T.copy()


def weights(n):
    H = np.hstack([np.eye(2 * n), np.zeros((2 * n, 2 * n))])
    Q = np.diag(np.r_[np.full(n, 1e4), np.full(n, 1e2)])
    return H, Q, np.eye(n)


def contenders(plant):
    n = plant.njoints
    H, Q, R = weights(n)
    Qx = H.T @ Q @ H
    C = np.hstack([np.eye(n), np.zeros((n, 3 * n))])
    Qa = np.block([[Q, np.zeros((2 * n, n))],
                   [np.zeros((n, 2 * n)), 1e5 * np.eye(n)]])
    tracker = sdrectl.sdre_tracker(plant, Q, R, H=H,
                                   feedfwd_pattern="trajgen", dt=DT)
    sampled = sdrectl.sdre_tracker(plant, Qa, R, H=H,
                                   feedfwd_pattern="trajgen", dt=DT,
                                   integral_action=C, design="sampled")
    params = dict(plant.params)
    xi_none, xi_int = np.zeros(0), np.zeros(n)

    def sdc(i, xd, ud, x):
        return plant.sdc_matrices(x, params)

    def naive(i, xd, ud, x):
        A, B, _ = plant.sdc_matrices(x, params)
        K, _, _ = ct.lqr(A, B, Qx, R)
        return ud - K @ (x - xd)

    def block(ctrl, xi):
        def step(i, xd, ud, x):
            return ctrl._output(DT * i, xi, np.concatenate([xd, ud, x]), None)
        return step

    return {"sdc": sdc, "naive": naive,
            "tracker": block(tracker, xi_none),
            "tracker-sampled-integral": block(sampled, xi_int)}


def measure(plant, count, rng):
    xd, ud, x = replay(plant, count, rng)
    runs = contenders(plant)
    names = list(runs)
    times = {name: [] for name in names}
    for i in range(count):
        order = names[i % len(names):] + names[:i % len(names)]
        for name in order:
            start = time.thread_time_ns()
            runs[name](i, xd[i], ud[i], x[i])
            times[name].append(time.thread_time_ns() - start)
    return {name: statistics.median(v[1:]) / 1e3 for name, v in times.items()}


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--states", type=int, default=200)
    args = parser.parse_args()
    rng = np.random.default_rng(0)
    results = {}
    for name in ARMS:
        plant = arm(name)
        results[plant.nstates] = measure(plant, args.states, rng)
    rows = list(next(iter(results.values())))
    print(f"CPU-time medians over {args.states} states, us (ratio to naive)")
    header = "".join(f"{'n = ' + str(n):>22s}" for n in results)
    print(f"{'':26s}{header}")
    for row in rows:
        cells = "".join(
            f"{r[row]:12.1f} ({r[row] / r['naive']:5.2f}x)"
            for r in results.values())
        print(f"{row:26s}{cells}")


if __name__ == "__main__":
    main()
