"""Assembled random states of the 2-RRR near the paper's trajectory (test helper)."""

import math

import numpy as np


def trajectory_states(plant, count, seed=0, vel=1.0):
    """Assembled random states near the paper's reference trajectory."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(count):
        s = rng.uniform()
        pose = [0.25 + 0.3 * s + rng.uniform(-0.02, 0.02),
                0.90 - 0.3 * s + rng.uniform(-0.02, 0.02),
                math.radians(15 + 15 * s + rng.uniform(-3, 3))]
        qp = plant.inverse_kinematics(pose)[:3]
        out.append(np.concatenate([qp, rng.normal(0, vel, 3),
                                   qp + rng.normal(0, 0.01, 3),
                                   rng.normal(0, vel, 3)]))
    return out
