"""Figures that docs/errata.md states and no other test checks.

E1: the torque that the printed Eq. (51) asks for on the paper's robot at
its initial state, against the corrected sign.
"""

import numpy as np
import pytest
import control as ct

from sdrectl.paper.cases import weights
from sdrectl.paper.loop import initial_state, make_plant, tracked_output
from sdrectl.paper.reference import joint_reference


def initial_torques():
    """u(0) of the nominal case with the corrected and the printed Eq. (51)."""
    plant = make_plant()
    x0 = initial_state(plant)
    H, _, _ = tracked_output(None, plant)
    Q, R = weights("nominal")
    A, B, _ = plant.sdc(x0)
    P = ct.care(A, B, H.T @ Q @ H, R)[0]
    K = np.linalg.solve(R, B.T @ P)
    s = -np.linalg.solve((A - B @ K).T, H.T @ Q @ joint_reference(plant, 0.0))
    return -K @ x0 + np.linalg.solve(R, B.T @ s), -K @ x0 - np.linalg.solve(R, B.T @ s)


def test_e1_printed_sign_asks_for_twenty_times_the_torque():
    corrected, printed = initial_torques()
    np.testing.assert_allclose(corrected, [-40.2, 17.4, 15.9], atol=0.05)
    np.testing.assert_allclose(printed, [-838, -507, 538], atol=0.5)
    assert np.abs(printed).max() > 20 * np.abs(corrected).max()


def test_e1_corrected_torque_is_the_trackers():
    from sdrectl.paper.loop import build_loop
    loop = build_loop("nominal")
    x0 = initial_state(loop.model)
    z0 = joint_reference(loop.model, 0.0)
    u = loop.tracker.control(x0, z0)
    assert u == pytest.approx(initial_torques()[0], rel=1e-8)


def test_n1_naive_rank_calls_the_controllable_robot_uncontrollable():
    import sdrectl.diagnostics as dg
    plant = make_plant()
    A, B, _ = plant.sdc(initial_state(plant))
    sv = np.linalg.svd(ct.ctrb(A, B), compute_uv=False)
    assert np.log10(sv.max() / sv.min()) > 18            # "some nineteen decades"
    assert dg.naive_controllability_rank(A, B) == 6
    assert dg.controllability_staircase(A, B) == 12
    stabilizable, margin = dg.stabilizability(A, B)
    assert stabilizable and margin > 1e6 * dg.PBH_MARGIN_TOL     # balanced pair
    raw = dg.stabilizability(A, B, balance=False)[1]
    assert dg.PBH_MARGIN_TOL < raw < 1e-3 * margin                # raw: units decide
