"""Physics validation of the elastic-joint 2-RRR plant (paper Section 4).

Tests 1-7 of issue 3, plus the comparison with the printed entries of the
paper (errata) and the kinematics.
"""

import math
import pickle

import numpy as np
import pytest
import control as ct
from scipy.integrate import solve_ivp

import sdrectl
from sdrectl.plants import (PAPER_INITIAL_QP, PAPER_PRINTED_POSE,
                            RRR2_DEFAULTS, elastic_2rrr, initial_pose_readings,
                            scaled_params)
from sdrectl.plants.rrr2 import _closure_closed_form

from rrr2_states import trajectory_states

P = RRR2_DEFAULTS


@pytest.fixture(scope="module")
def plant():
    return elastic_2rrr()


def dae_reduced_rate(dae, plant, x, u):
    """xdot of the reduced state computed by the independent DAE."""
    zd = dae.rhs(0.0, dae.state_from_plant(plant, x), u)
    return np.concatenate([zd[0:3], zd[5:8], zd[10:13], zd[13:16]])


# ---------------------------------------------------------------------------
# 1. SDC exactness against the Lagrange-multiplier DAE
@pytest.mark.parametrize("case, params, gravity_sdc", [
    ("nominal", None, "paper"),
    ("model error 10%", scaled_params(inertia=0.9, stiffness=0.9, damping=0.9),
     "paper"),
    ("nominal, norm gravity SDC", None, "norm"),
    ("I5zz = 0", {"I5zz": 0.0}, "paper"),
])
def test_sdc_matches_dae(case, params, gravity_sdc):
    plant = elastic_2rrr(params=params, gravity_sdc=gravity_sdc)
    dae = plant.dae()
    rng = np.random.default_rng(42)
    worst = 0.0
    for x in trajectory_states(plant, 25, seed=1):
        u = rng.normal(0, 30, 3)
        A, B, _ = plant.sdc(x)
        xd = A @ x + B @ u
        ref = dae_reduced_rate(dae, plant, x, u)
        worst = max(worst, np.max(np.abs(xd - ref)) / np.max(np.abs(ref)))
    assert worst <= 1e-9, f"{case}: relative error {worst:.2e}"


def test_dae_multipliers_and_constraint_acceleration(plant):
    dae = plant.dae()
    for x in trajectory_states(plant, 3, seed=2):
        z = dae.state_from_plant(plant, x)
        q, qd, phi, phid = dae.split(z)
        qdd, _, lam = dae.accelerations(q, qd, phi, phid, np.zeros(3))
        _, J, Jdqd = dae.tree.constraint(q, qd)
        np.testing.assert_allclose(J @ qdd, -Jdqd, atol=1e-10)
        np.testing.assert_allclose(J @ qd, 0, atol=1e-13)
        assert np.all(np.isfinite(lam))


# ---------------------------------------------------------------------------
# 2. energy
def _simulate(plant, x0, u, T, rtol=1e-11, atol=1e-12, n=201):
    return solve_ivp(lambda t, x: plant._rhs(t, x, u), (0, T), x0,
                     method="DOP853", rtol=rtol, atol=atol,
                     t_eval=np.linspace(0, T, n))


#: A hanging configuration (platform below the base): pose (0.3, -0.7, 0),
#: working modes (-1, -1), assembly branch det J_s < 0.  Held by constant
#: torques it is a stable equilibrium, unlike the paper's start, which the
#: constant holding torque leaves open-loop unstable (eigenvalues up to
#: +7.39 1/s: the robot topples within a second).
HANGING_POSE = [0.3, -0.7, 0.0]


@pytest.fixture(scope="module")
def hanging():
    q = elastic_2rrr().inverse_kinematics(HANGING_POSE, branch=(-1, -1))
    return elastic_2rrr(q_p0=q[:3], branch=-1), q


@pytest.fixture(scope="module")
def hanging_undamped():
    q = elastic_2rrr().inverse_kinematics(HANGING_POSE, branch=(-1, -1))
    return elastic_2rrr(q_p0=q[:3], branch=-1,
                        params={"d1": 0.0, "d2": 0.0, "d3": 0.0}), q


def _energy_drift(plant, sol, u0):
    E = np.array([plant.energy(x) - u0 @ x[6:9] for x in sol.y.T])
    x0 = sol.y[:, 0]
    kin = 0.5 * x0[3:6] @ plant.reduced_dynamics(x0)["N"] @ x0[3:6] + \
        0.5 * np.sum(plant._consts(plant.params).ir * x0[9:] ** 2)
    return np.max(np.abs(E - E[0])) / max(abs(E[0]), kin), E


def test_energy_conserved_no_damping_no_input_no_gravity():
    """D = 0, u = 0 (gravity off: without it nothing topples), 2 s."""
    plant = elastic_2rrr(params={"d1": 0.0, "d2": 0.0, "d3": 0.0, "g": 0.0})
    x0 = plant.initial_state(preload="none")
    # spring deflections and rates (kept small: in zero gravity nothing
    # restores the free motion, and a drive singularity is ~5 deg away)
    x0[6:9] += [0.002, -0.002, 0.001]
    x0[3:6] = [0.01, -0.01, 0.01]
    sol = _simulate(plant, x0, np.zeros(3), 2.0)
    drift, E = _energy_drift(plant, sol, np.zeros(3))
    assert sol.success and drift <= 1e-6
    assert np.ptp([plant.deflections(x)[0] for x in sol.y.T]) > 2e-3  # it moved


def test_energy_conserved_no_damping_no_input_gravity_short():
    """D = 0, u = 0 with gravity at the paper's start: the unheld robot falls
    into a drive singularity after ~0.2 s, so 0.1 s are checked."""
    plant = elastic_2rrr(params={"d1": 0.0, "d2": 0.0, "d3": 0.0})
    x0 = plant.initial_state()
    sol = _simulate(plant, x0, np.zeros(3), 0.1)
    drift, E = _energy_drift(plant, sol, np.zeros(3))
    assert sol.success and drift <= 1e-6
    assert np.max(np.abs(sol.y[:3, -1] - x0[:3])) > 1e-2   # it fell


def test_energy_conserved_no_damping_constant_torque(hanging_undamped):
    """D = 0, constant holding torque, gravity, 2 s: E - u.phi is conserved."""
    plant, q = hanging_undamped
    x0, u0 = plant.static_equilibrium(q[:3])
    x0[3:6] = [0.3, -0.2, 0.4]
    x0[9:12] = [-0.5, 0.4, 0.2]
    sol = _simulate(plant, x0, u0, 2.0)
    drift, E = _energy_drift(plant, sol, u0)
    assert sol.success and drift <= 1e-6


def test_energy_never_increases_with_damping(hanging):
    plant, q = hanging
    x0, u0 = plant.static_equilibrium(q[:3])
    x0[3:6] = [0.3, -0.2, 0.4]
    sol = _simulate(plant, x0, u0, 1.0, rtol=1e-11, n=401)
    E = np.array([plant.energy(x) - u0 @ x[6:9] for x in sol.y.T])
    assert np.all(np.diff(E) <= 1e-9 * np.max(np.abs(E)))
    assert E[-1] < E[0] - 1e-4


def test_energy_agrees_with_dae(plant):
    dae = plant.dae()
    for x in trajectory_states(plant, 3, seed=4):
        assert plant.energy(x) == pytest.approx(
            dae.energy(dae.state_from_plant(plant, x)), rel=1e-12)


# ---------------------------------------------------------------------------
# 3. constraint drift along trajectories
def test_constraint_drift_along_trajectory(hanging):
    plant, q = hanging
    x0, u0 = plant.static_equilibrium(q[:3])
    x0[3:6] = [0.5, -0.3, 0.6]
    sol = _simulate(plant, x0, u0 + [5.0, -3.0, 2.0], 1.0, rtol=1e-9)
    assert sol.success
    res = max(np.max(np.abs(plant.constraint_residual(plant.full_configuration(x))))
              for x in sol.y.T)
    assert res <= 1e-9
    assert np.max(np.abs(sol.y[:3, -1] - x0[:3])) > 1e-2   # it moved
    # velocity-level closure J qdot = 0 as well
    for x in sol.y.T[::20]:
        J = plant.constraint_jacobian(plant.full_configuration(x))
        assert np.max(np.abs(J @ plant.full_velocity(x))) <= 1e-12


# ---------------------------------------------------------------------------
# 4. statics
def test_gravity_holding_torque_keeps_hanging_robot_at_rest(hanging):
    plant, q = hanging
    x0, u0 = plant.static_equilibrium(q[:3])
    assert np.max(np.abs(plant.dynamics(0, x0, u0))) < 1e-10
    sol = _simulate(plant, x0, u0, 2.0, rtol=1e-10, n=51)
    assert np.max(np.abs(sol.y[:3] - x0[:3, None])) <= 1e-8


def test_gravity_holding_torque_paper_start(plant):
    """At the paper's start the held robot is at rest but open-loop unstable
    (largest eigenvalue +7.39 1/s): rounding-level residuals (~1e-12) grow
    like exp(7.39 t), so the drift stays below 1e-8 rad for 1 s."""
    x0, u0 = plant.static_equilibrium(PAPER_INITIAL_QP)
    np.testing.assert_allclose(plant.dynamics(0, x0, u0), 0, atol=1e-10)
    sol = _simulate(plant, x0, u0, 1.0, rtol=1e-10, n=51)
    assert np.max(np.abs(sol.y[:3] - x0[:3, None])) <= 1e-8
    np.testing.assert_allclose(plant.deflections(x0), -u0 / 5000.0)
    # the DAE agrees that this is an equilibrium
    dae = plant.dae()
    zd = dae.rhs(0, dae.state_from_plant(plant, x0), u0)
    assert np.max(np.abs(zd)) < 1e-9
    # and the instability is the physical one
    h = 1e-6
    Jf = np.column_stack([(plant.dynamics(0, x0 + h * e, u0)
                           - plant.dynamics(0, x0 - h * e, u0)) / (2 * h)
                          for e in np.eye(12)])
    assert np.max(np.linalg.eigvals(Jf).real) == pytest.approx(7.387, abs=0.01)


# ---------------------------------------------------------------------------
# 5. skew symmetry of Mdot - 2C
def test_mdot_minus_2c_skew_symmetric(plant):
    c = plant._consts(plant.params).model
    rng = np.random.default_rng(7)
    for x in trajectory_states(plant, 5, seed=7):
        q = plant.full_configuration(x)
        qd = rng.normal(size=5)
        h = 1e-6
        Mdot = (plant.model.mass_matrix(q + h * qd, c)
                - plant.model.mass_matrix(q - h * qd, c)) / (2 * h)
        C = plant.model.dynamics_terms(q, qd, c)[1]
        S = Mdot - 2 * C
        assert np.max(np.abs(S + S.T)) <= 1e-8
        # and C qd is the Coriolis vector of the independent formulation
        dae = plant.dae()
        _, cvec, _ = dae.tree.dynamics(q, qd)
        np.testing.assert_allclose(C @ qd, cvec, atol=1e-12)


# ---------------------------------------------------------------------------
# 6. initial state and pose (docs/errata.md, E5)
def test_paper_initial_configuration(plant):
    q = plant.initial_configuration()
    np.testing.assert_allclose(np.degrees(q[:3]), [135, 85, -90], atol=1e-12)
    assert np.degrees(q[3]) == pytest.approx(51.44, abs=0.01)
    assert np.degrees(q[4]) == pytest.approx(-29.27, abs=0.01)
    assert np.max(np.abs(plant.constraint_residual(q))) < 1e-15


def test_initial_pose_differs_from_printed(plant):
    pose = plant.task_pose(plant.initial_state())
    np.testing.assert_allclose(pose[:2], [0.24353, 0.88230], atol=1e-5)
    assert np.degrees(pose[2]) == pytest.approx(15.7318, abs=1e-4)
    # printed (0.2501, 0.8729, 13.54 deg): off by ~1 cm and 2.2 deg
    assert np.max(np.abs(pose[:2] - PAPER_PRINTED_POSE[:2])) > 5e-3
    # none of the simple alternative readings gives the printed pose
    for reading, (xp, yp, th) in initial_pose_readings().items():
        assert (abs(xp - 0.2501) > 1e-3 or abs(yp - 0.8729) > 1e-3
                or abs(th - 13.54) > 0.01), reading


def test_printed_pose_matches_theta2_82_7(plant):
    """The printed pose is reproduced by theta1 = 135, theta3 = -90 deg and
    theta2 = 82.725 deg (instead of 85 deg): one unknown fits three numbers."""
    q = plant.inverse_kinematics(PAPER_PRINTED_POSE)
    np.testing.assert_allclose(np.degrees(q[[0, 2]]), [135, -90], atol=0.01)
    assert np.degrees(q[1]) == pytest.approx(82.725, abs=0.01)


@pytest.mark.parametrize("preload", ["static", "none"])
def test_initial_state(plant, preload):
    x0 = plant.initial_state(preload=preload)
    np.testing.assert_array_equal(x0[3:6], 0)
    np.testing.assert_array_equal(x0[9:], 0)
    if preload == "none":
        np.testing.assert_array_equal(x0[6:9], x0[:3])
    else:
        np.testing.assert_allclose(5000.0 * (x0[6:9] - x0[:3]),
                                   plant.gravity_torques(x0[:3]))
    with pytest.raises(sdrectl.SDREArgumentError,
                       match=r"preload must be 'static' or 'none'; received 'x'"):
        plant.initial_state(preload="x")


# ---------------------------------------------------------------------------
# 7. python-control open-loop run against the DAE
def test_input_output_response_matches_dae(plant):
    x0, u0 = plant.static_equilibrium(PAPER_INITIAL_QP)
    T = np.linspace(0, 0.5, 51)
    U = u0[:, None] + np.vstack([2 * np.sin(2 * np.pi * 2 * T),
                                 -1.5 * np.sin(2 * np.pi * 3 * T),
                                 np.cos(2 * np.pi * T) - 1])
    kw = dict(solve_ivp_method="DOP853",
              solve_ivp_kwargs=dict(rtol=1e-10, atol=1e-12))
    r_sdc = ct.input_output_response(plant, T, U, x0, **kw)
    dae = plant.dae()
    daesys = dae.as_iosystem(joint_names=list(plant.model.joint_names))
    assert daesys.output_labels == plant.state_labels
    r_dae = ct.input_output_response(daesys, T, U,
                                     dae.state_from_plant(plant, x0), **kw)
    assert r_sdc.success and r_dae.success
    err = np.max(np.abs(r_sdc.outputs - r_dae.outputs), axis=1)
    assert np.max(err[:3]) <= 1e-8            # link angles [rad]
    assert np.max(err[6:9]) <= 1e-8           # rotor angles [rad]
    assert np.max(np.abs(r_sdc.outputs[:3] - x0[:3, None])) > 1e-3  # it moved
    # the DAE's own constraint drift stays small too (index-1, no stabilisation)
    q_dae = r_dae.states[:5]
    drift = max(np.max(np.abs(dae.constraint_residual(q))) for q in q_dae.T)
    assert drift <= 1e-9


# ---------------------------------------------------------------------------
# paper's printed entries (Eqs. 59-81) and errata
def paper_M(q):
    t1, t2, t3, t4, t5 = q
    m1, m2, m3, m4, m5, m3A = (P[k] for k in ("m1", "m2", "m3", "m4", "m5", "m3A"))
    a1, a2, a3, a4 = P["a1"], P["a2"], P["a3"], P["a4"]
    c5, k = P["c5"], P["kappa"]
    I1, I2, I3, I4, I5, I3A = (P[k] for k in ("I1zz", "I2zz", "I3zz", "I4zz",
                                              "I5zz", "I3zzA"))
    c3, c4 = math.cos(t3), math.cos(t4)
    c35k, c5k = math.cos(t3 + t5 + k), math.cos(t5 + k)
    M = np.zeros((5, 5))
    M[0, 0] = (m1 * a1 ** 2 / 4 + I1 + m3 * a1 ** 2 + m3 * a1 * a3 * c3 + m3 * a3 ** 2 / 4
               + I3 + m5 * a1 ** 2 + m5 * a3 ** 2 + m5 * c5 ** 2 + I5
               + 2 * m5 * a1 * a3 * c3 + 2 * m5 * a1 * c5 * c35k
               + 2 * m5 * a3 * c5 * c5k + m3A * a1 ** 2 + I3A)              # (59)
    M[0, 2] = (0.5 * m3 * a1 * a3 * c3 + m3 * a3 ** 2 / 4 + I3 + m5 * a3 ** 2
               + m5 * c5 ** 2 + I5 + m5 * a1 * a3 * c3 + m5 * a1 * c5 * c35k
               + 2 * m5 * a3 * c5 * c5k)                                   # (60)
    M[0, 4] = m5 * c5 ** 2 + I5 + m5 * a1 * c5 * c35k + m5 * a3 * c5 * c5k  # (61)
    M[1, 1] = (m2 * a2 ** 2 / 4 + I2 + m4 * a2 ** 2 + m4 * a2 * a4 * c4
               + m4 * a4 ** 2 / 4 + I4)                                    # (62)
    M[1, 3] = 0.5 * m4 * a2 * a4 * c4 + m4 * a4 ** 2 / 4 + I4               # (63)
    M[2, 2] = (m3 * a3 ** 2 / 4 + I3 + m5 * a3 ** 2 + m5 * c5 ** 2 + I5
               + 2 * m5 * a3 * c5 * c5k)                                   # (64)
    M[2, 4] = m5 * c5 ** 2 + I5 + m5 * a3 * c5 * c5k                        # (65)
    M[3, 3] = m4 * a4 ** 2 / 4 + I4                                        # (66)
    M[4, 4] = m5 * c5 ** 2 + I5                                            # (67)
    return np.triu(M) + np.triu(M, 1).T


def paper_G(q, printed_42=False):
    """Eqs. (76)-(81); G(4,2) from the potential unless `printed_42`."""
    t1, t2, t3, t4, t5 = q
    m1, m2, m3, m4, m5, m3A = (P[k] for k in ("m1", "m2", "m3", "m4", "m5", "m3A"))
    a1, a2, a3, a4, c5, k, g = (P[k] for k in ("a1", "a2", "a3", "a4", "c5",
                                               "kappa", "g"))
    c1, c2, c13 = math.cos(t1), math.cos(t2), math.cos(t1 + t3)
    c24, c135k = math.cos(t2 + t4), math.cos(t1 + t3 + t5 + k)
    G = np.zeros((5, 3))
    G[0, 0] = (m1 * a1 * c1 / (2 * t1) + m3 * a1 * c1 / t1 + m5 * a1 * c1 / t1
               + m3A * a1 * c1 / t1) * g
    G[0, 2] = (m3 * a3 * c13 / (2 * t3) + m5 * a3 * c13 / t3
               + m5 * c5 * c135k / t3) * g
    G[1, 1] = (m2 * a2 * c2 / (2 * t2) + m4 * a2 * c2 / t2
               + m4 * a4 * c24 / (2 * t2)) * g
    G[2, 2] = G[0, 2]
    G[3, 1] = G[1, 1] if printed_42 else m4 * a4 * c24 * g / (2 * t2)
    G[4, 2] = m5 * c5 * c135k / t3 * g
    return G


def paper_C_printed(q, qd):
    """Eqs. (68)-(75) as printed (rows 1 and 2 are not given)."""
    t1, t2, t3, t4, t5 = q
    d1, d2, d3, d4, d5 = qd
    m3, m4, m5 = P["m3"], P["m4"], P["m5"]
    a1, a2, a3, a4, c5, k = (P[x] for x in ("a1", "a2", "a3", "a4", "c5", "kappa"))
    s35k, s5k = math.sin(t3 + t5 + k), math.sin(t5 + k)
    C = np.zeros((5, 5))
    C[2, 0] = (0.5 * m3 * a1 * a3 * math.sin(t3) + m5 * a1 * a3 * math.sin(t3)
               + m5 * a1 * c5 * s35k) * d1
    C[2, 2] = C[2, 0]
    C[2, 4] = m5 * a1 * c5 * s35k * d1
    C[3, 1] = 0.5 * m4 * a2 * a4 * math.sin(t4) * d2
    C[3, 3] = C[3, 1]
    C[4, 0] = (m5 * a1 * c5 * s35k + m5 * a3 * c5 * s5k) * d1
    C[4, 2] = (m5 * a1 * c5 * s35k + 2 * m5 * a3 * c5 * s5k) * d1 \
        + m5 * a3 * c5 * s5k * d3
    C[4, 4] = C[4, 0] + m5 * a3 * c5 * s5k * d3
    return C


def test_mass_matrix_matches_printed_eqs_59_67(plant):
    c = plant._consts(plant.params).model
    for x in trajectory_states(plant, 5, seed=9):
        q = plant.full_configuration(x)
        np.testing.assert_allclose(plant.model.mass_matrix(q, c), paper_M(q),
                                   rtol=1e-14, atol=1e-15)


def test_gravity_sdc_matches_eqs_76_81_with_g42_erratum(plant):
    c = plant._consts(plant.params).model
    for x in trajectory_states(plant, 5, seed=10):
        q = plant.full_configuration(x)
        Gs = plant.model.dynamics_terms(q, np.zeros(5), c)[2]
        np.testing.assert_allclose(Gs / x[:3], paper_G(q), rtol=1e-13)
        # printed G(4,2) = G(2,2) is wrong: G q_p would not be dV/dq
        Gp = paper_G(q, printed_42=True)
        gvec = plant.model.gravity_vector(q, c)
        assert abs((Gp @ x[:3])[3] - gvec[3]) > 1.0
        np.testing.assert_allclose(paper_G(q) @ x[:3], gvec, rtol=1e-13)


def test_printed_coriolis_is_not_the_coriolis_vector(plant):
    """Eqs. (68)-(75): rows 1-2 missing, row 3 lacks theta5-dot terms and the
    printed C(3,3), C(4,4), C(5,3), C(5,5) add cross terms."""
    c = plant._consts(plant.params).model
    q = plant.initial_configuration()
    for j, rows_wrong in [(0, []), (1, []), (2, [0]), (3, [1]), (4, [0, 2])]:
        qd = np.zeros(5)
        qd[j] = 1.0
        true = plant.model.dynamics_terms(q, qd, c)[1] @ qd
        printed = paper_C_printed(q, qd) @ qd
        for r in range(5):
            if r in rows_wrong:
                assert abs(true[r] - printed[r]) > 1e-2
            else:
                assert true[r] == pytest.approx(printed[r], abs=1e-12)
    qd = np.array([1.0, 0.5, -0.7, 0.3, 0.9])
    true = plant.model.dynamics_terms(q, qd, c)[1] @ qd
    printed = paper_C_printed(q, qd) @ qd
    assert np.all(np.abs(true[2:] - printed[2:]) > 1e-3)


def test_constraint_jacobian_matches_eqs_82_91(plant):
    for x in trajectory_states(plant, 3, seed=12):
        q = plant.full_configuration(x)
        t1, t2, t3, t4, t5 = q
        a1, a2, a3, a4, a5 = 0.5, 0.5, 0.5, 0.5, 0.5
        s = math.sin
        co = math.cos
        J = np.array([
            [-a1 * s(t1) - a3 * s(t1 + t3) - a5 * s(t1 + t3 + t5),
             a2 * s(t2) + a4 * s(t2 + t4), -a3 * s(t1 + t3) - a5 * s(t1 + t3 + t5),
             a4 * s(t2 + t4), -a5 * s(t1 + t3 + t5)],
            [a1 * co(t1) + a3 * co(t1 + t3) + a5 * co(t1 + t3 + t5),
             -a2 * co(t2) - a4 * co(t2 + t4), a3 * co(t1 + t3) + a5 * co(t1 + t3 + t5),
             -a4 * co(t2 + t4), a5 * co(t1 + t3 + t5)]])
        np.testing.assert_allclose(plant.constraint_jacobian(q), J, atol=1e-15)


def test_printed_damping_is_without_r_squared():
    for i, (ir, d) in enumerate(zip((7e-5, 8e-5, 9e-5), (0.0355, 0.0379, 0.0402))):
        assert 2 * 0.03 * math.sqrt(5000 * ir) == pytest.approx(d, abs=5e-5)
        assert 2 * 0.03 * math.sqrt(5000 * ir * 100 ** 2) > 3.5
        assert RRR2_DEFAULTS[f"d{i + 1}"] == d


def test_i5zz_default_and_sensitivity(plant):
    assert RRR2_DEFAULTS["I5zz"] == pytest.approx(4 * 0.5 ** 2 / 12)
    x = plant.initial_state()
    N0 = plant.reduced_dynamics(x)["N"]
    N1 = plant.reduced_dynamics(x, params={"I5zz": 0.0})["N"]
    # I5zz enters N as I5zz * (sum of the theta135 rates)^2: rank one
    assert np.linalg.matrix_rank(N0 - N1, tol=1e-12) == 1


def test_model_error_params():
    p = scaled_params(inertia=0.9, stiffness=0.9, damping=0.9)
    for k in ("m1", "m5", "m3A", "I1zz", "I5zz", "Ir1", "k1", "d2"):
        assert p[k] == pytest.approx(0.9 * RRR2_DEFAULTS[k])
    for k in ("a1", "b5", "gamma", "r1", "g"):
        assert p[k] == RRR2_DEFAULTS[k]
    nominal, err = elastic_2rrr(), elastic_2rrr(params=p)
    x = nominal.initial_state()
    assert np.max(np.abs(nominal.sdc(x).B - err.sdc(x).B)) > 0


# ---------------------------------------------------------------------------
# kinematics
def test_forward_kinematics_vectorised(plant):
    qs = np.array([plant.full_configuration(x) for x in trajectory_states(plant, 4)])
    poses = plant.forward_kinematics(qs)
    assert poses.shape == (4, 3)
    for q, p in zip(qs, poses):
        np.testing.assert_allclose(plant.forward_kinematics(q), p)


def test_task_jacobian_finite_difference(plant):
    q = plant.initial_configuration()
    h = 1e-7
    Jfd = np.column_stack([
        (plant.forward_kinematics(q + h * e) - plant.forward_kinematics(q - h * e)) / (2 * h)
        for e in np.eye(5)])
    np.testing.assert_allclose(plant.task_jacobian(q), Jfd, atol=1e-8)
    np.testing.assert_array_equal(plant.J_m(q), plant.task_jacobian(q))


@pytest.mark.parametrize("pose", [
    [0.25, 0.90, math.radians(15)],
    [0.40, 0.75, math.radians(22.5)],
    [0.55, 0.60, math.radians(30)],
])
def test_inverse_kinematics_round_trip(plant, pose):
    q = plant.inverse_kinematics(pose)
    np.testing.assert_allclose(plant.forward_kinematics(q), pose, atol=1e-14)
    assert np.max(np.abs(plant.constraint_residual(q))) < 1e-14
    assert q[2] < 0 < q[3]                              # paper's working modes
    # same assembly branch as the plant: dependent joints agree with Newton
    np.testing.assert_allclose(plant.dependent_joints(q[:3]), q[3:], atol=1e-13)


def test_inverse_kinematics_other_branches(plant):
    pose = [0.40, 0.75, math.radians(22.5)]
    for br in [(1, 1), (-1, -1)]:
        try:
            q = plant.inverse_kinematics(pose, branch=br)
        except sdrectl.AssemblyError:
            continue
        np.testing.assert_allclose(plant.forward_kinematics(q), pose, atol=1e-14)
        assert np.sign(q[2]) == br[0] and np.sign(q[3]) == br[1]
    with pytest.raises(sdrectl.SDREArgumentError, match=r"branch must be a pair"):
        plant.inverse_kinematics(pose, branch=(0, 1))


def test_inverse_kinematics_outside_workspace(plant):
    with pytest.raises(sdrectl.AssemblyError,
                       match=r"outside the workspace: chain K-M-R would need a "
                             r"reach of .* available \[0\.000000, 1\.000000\] m"):
        plant.inverse_kinematics([2.0, 2.0, 0.0])


def test_joint_velocity_eq_38(plant):
    rng = np.random.default_rng(3)
    for x in trajectory_states(plant, 4, seed=13):
        q = plant.full_configuration(x)
        qd = plant.full_velocity(x)
        L_dot = plant.task_rate(x)
        np.testing.assert_allclose(plant.task_jacobian(q) @ qd, L_dot)
        np.testing.assert_allclose(plant.joint_velocity(q, L_dot), qd, atol=1e-12)
        Ld = rng.normal(size=3)
        qd2 = plant.joint_velocity(q, Ld)
        np.testing.assert_allclose(plant.constraint_jacobian(q) @ qd2, 0, atol=1e-13)


def test_dependent_joints_closed_form(plant):
    for x in trajectory_states(plant, 5, seed=14):
        ref = _closure_closed_form(x[:3], plant._consts(plant.params).model, 1.0)
        np.testing.assert_allclose(plant.dependent_joints(x[:3]), ref, atol=1e-14)
        np.testing.assert_allclose(plant.dependent_joints(x), ref, atol=1e-14)


def test_model_error_scaling_is_an_input_gain_error(plant):
    """Masses, inertias, stiffness and damping all times 0.9: A(x) is
    unchanged (every entry is a ratio of scaled quantities, gravity scales
    with the masses) and B(x) is divided by 0.9."""
    from sdrectl.plants import scaled_params
    model = elastic_2rrr(scaled_params(inertia=0.9, stiffness=0.9,
                                       damping=0.9))
    for x in trajectory_states(plant, 5, seed=3):
        a, b = plant.sdc(x), model.sdc(x)
        np.testing.assert_allclose(b.A, a.A, rtol=1e-12, atol=1e-12 *
                                   np.abs(a.A).max())
        np.testing.assert_allclose(b.B, a.B / 0.9, rtol=1e-12)


# ---------------------------------------------------------------------------
# argument validation of the kinematics (issue 13)
@pytest.mark.parametrize("call, error, match", [
    (lambda p: p.inverse_kinematics([np.nan, 0.9, 0.2]), sdrectl.SDREArgumentError,
     r"pose \[x_P \(m\), y_P \(m\), theta135 \(rad\)\] must be finite; "
     r"entries \[0\] are \[nan\]"),
    (lambda p: p.inverse_kinematics([0.25, np.inf, 0.2]), sdrectl.SDREArgumentError,
     r"pose .* must be finite; entries \[1\] are \[inf\]"),
    (lambda p: p.inverse_kinematics([0.25, 0.9]), sdrectl.SDREDimensionError,
     r"pose \[x_P \(m\), y_P \(m\), theta135 \(rad\)\] must have 3 entries; "
     r"received 2"),
    (lambda p: p.inverse_kinematics("abc"), sdrectl.SDREArgumentError,
     r"pose .* must be a vector of 3 real numbers; received str"),
    (lambda p: p.inverse_kinematics([0.25, 0.9, 0.2], branch=1),
     sdrectl.SDREArgumentError, r"branch must be a pair of signs .* received 1"),
    (lambda p: p.inverse_kinematics([0.25, 0.9, 0.2], branch=(True, 1)),
     sdrectl.SDREArgumentError, r"branch must be a pair of signs"),
    (lambda p: p.forward_kinematics([0.1, 0.2, 0.3, 0.4]), sdrectl.SDREDimensionError,
     r"q must have the 5 open-tree joint angles \['theta1', .*\] along its last "
     r"axis; received shape \(4,\)"),
    (lambda p: p.forward_kinematics(np.zeros((2, 3))), sdrectl.SDREDimensionError,
     r"along its last axis; received shape \(2, 3\)"),
    (lambda p: p.forward_kinematics([0.1, np.nan, 0.3, 0.4, 0.5]),
     sdrectl.SDREArgumentError, r"q must be finite; 1 entries are NaN or inf"),
    (lambda p: p.forward_kinematics(["a"] * 5), sdrectl.SDREArgumentError,
     r"q must be real joint angles"),
    (lambda p: p.joint_velocity(p.initial_configuration()[:4], [0, 0, 0]),
     sdrectl.SDREDimensionError,
     r"q, the open-tree joint angles, must have 5 entries .*received 4"),
    (lambda p: p.joint_velocity([np.nan, 1, -1, 1, -.5], [0, 0, 0]),
     sdrectl.SDREArgumentError,
     r"q, the open-tree joint angles, must be finite; entries \[0\]"),
    (lambda p: p.joint_velocity(p.initial_configuration(), [0.1, 0.2]),
     sdrectl.SDREDimensionError,
     r"pose_rate \[dx_P \(m/s\), dy_P \(m/s\), dtheta135 \(rad/s\)\] must "
     r"have 3 entries; received 2"),
    (lambda p: p.joint_velocity(p.initial_configuration(), [0.1, np.nan, 0]),
     sdrectl.SDREArgumentError, r"pose_rate .* must be finite; entries \[1\]"),
    (lambda p: p.task_jacobian([0.1, 0.2, np.inf, 0.4, 0.5]),
     sdrectl.SDREArgumentError, r"must be finite; entries \[2\] are \[inf\]"),
    (lambda p: p.initial_state("none", q_p=[1.0, 2.0]), sdrectl.SDREDimensionError,
     r"q_p must have 3 entries; received 2"),
    (lambda p: p.initial_configuration(q_p=[np.nan, 1, 1]),
     sdrectl.SDREArgumentError, r"q_p must be finite; entries \[0\]"),
    (lambda p: p.task_pose([np.nan, 1.0, -1.0]), sdrectl.SDREArgumentError,
     r"q_p must be finite; entries \[0\] are \[nan\]"),
])
def test_kinematics_reject_bad_arguments(plant, call, error, match):
    with pytest.raises(error, match=match):
        call(plant)


@pytest.mark.parametrize("kwargs, error, match", [
    (dict(q_p0=[np.nan, 1.5, -1.6]), sdrectl.SDREArgumentError,
     r"q_p0, the actuated angles \[rad\] of the reference configuration, "
     r"must be finite; entries \[0\] are \[nan\]"),
    (dict(q_p0=[2.3, 1.5]), sdrectl.SDREDimensionError,
     r"q_p0, .* must have 3 entries; received 2"),
    (dict(params=[("k1", 1.0)]), sdrectl.SDREArgumentError,
     r"params must be a dict of parameter values; received list"),
    (dict(branch=True), sdrectl.SDREArgumentError,
     r"branch must be \+1 or -1; received True"),
])
def test_elastic_2rrr_rejects_bad_arguments(kwargs, error, match):
    with pytest.raises(error, match=match):
        elastic_2rrr(**kwargs)


@pytest.mark.parametrize("kwargs, match", [
    (dict(rtol="abc"), r"rtol must be a positive finite number .*'abc' \(str\)"),
    (dict(rtol=-1e-8), r"rtol must be a positive finite number .*-1e-08"),
    (dict(atol=0.0), r"atol must be a positive finite number .*0\.0"),
    (dict(atol=True), r"atol must be a positive finite number .*\(bool\)"),
])
def test_dae_simulate_rejects_bad_tolerances(plant, kwargs, match):
    dae = plant.dae()
    z0 = dae.state_from_plant(plant, plant.initial_state())
    with pytest.raises(sdrectl.SDREArgumentError, match=match):
        dae.simulate((0.0, 0.01), z0, **kwargs)


def test_dae_iosystem_pickles_bit_identically(plant):
    dae = plant.dae()
    sys = dae.as_iosystem(joint_names=list(plant.model.joint_names))
    back = pickle.loads(pickle.dumps(sys))
    z0 = dae.state_from_plant(plant, plant.initial_state())
    u = np.array([1.0, 2.0, -1.0])
    np.testing.assert_array_equal(back.dynamics(0, z0, u), sys.dynamics(0, z0, u))
    np.testing.assert_array_equal(back.output(0, z0, u), sys.output(0, z0, u))
    assert back.output_labels == sys.output_labels


def test_2rrr_pickle_round_trip_keeps_kinematics(plant):
    back = pickle.loads(pickle.dumps(plant))
    q = plant.initial_configuration()
    np.testing.assert_array_equal(back.forward_kinematics(q),
                                  plant.forward_kinematics(q))
    pose = [0.3, 0.85, np.radians(20)]
    np.testing.assert_array_equal(back.inverse_kinematics(pose),
                                  plant.inverse_kinematics(pose))
