"""Tests of the generic elastic-joint PKM (paper Section 2).

The 2-RRR open tree is used as the concrete model; a joint-permuted copy of
it checks that nothing in :class:`ElasticJointPKM` assumes that the actuated
joints come first.
"""

import math
import pickle
import re

import numpy as np
import pytest
import control as ct

import sdrectl
from sdrectl.plants import (PAPER_INITIAL_QP, ElasticJointPKM, OpenTreeModel,
                            RRR2Model, elastic_2rrr)
from sdrectl.plants.rrr2 import _closure_closed_form

from rrr2_states import trajectory_states


@pytest.fixture(scope="module")
def plant():
    return elastic_2rrr()


# ---------------------------------------------------------------------------
# Eqs. (15)-(34)
def test_state_order_and_names(plant):
    assert plant.state_labels == [
        "theta1", "theta2", "theta3", "dtheta1", "dtheta2", "dtheta3",
        "phi1", "phi2", "phi3", "dphi1", "dphi2", "dphi3"]
    assert plant.input_labels == ["tau1", "tau2", "tau3"]
    assert plant.output_labels == plant.state_labels
    assert isinstance(plant, sdrectl.SDRESystem)
    assert isinstance(plant, ct.NonlinearIOSystem)


def test_paper_formulas_23_to_25_equal_projection(plant):
    """Eqs. (23)-(25) as printed equal W^T M W, W^T(M Wdot + C W) + D, K + W^T G."""
    c = plant._consts(plant.params).model
    p, s = slice(0, 3), slice(3, 5)
    for x in trajectory_states(plant, 5, seed=3):
        r = plant.reduced_dynamics(x)
        q, qd = r["q"], r["qd"]
        M, C, Gs, Jd = plant.model.dynamics_terms(q, qd, c)
        _, J = plant.model.closure(q, c)
        G = Gs / x[:3]
        Jp, Js, Jpd, Jsd = J[:, p], J[:, s], Jd[:, p], Jd[:, s]
        iJs = np.linalg.inv(Js)
        iJsT = np.linalg.inv(Js.T)
        Mpp, Mps, Msp, Mss = M[p, p], M[p, s], M[s, p], M[s, s]
        Cpp, Cps, Csp, Css = C[p, p], C[p, s], C[s, p], C[s, s]
        Dm = np.diag([plant.params[f"d{i}"] for i in (1, 2, 3)])
        Km = np.diag([plant.params[f"k{i}"] for i in (1, 2, 3)])
        H = Jpd - Jsd @ iJs @ Jp
        N = Mpp - Mps @ iJs @ Jp - Jp.T @ iJsT @ (Msp - Mss @ iJs @ Jp)
        V = (-Mps @ iJs @ H + Cpp - Cps @ iJs @ Jp + Dm
             - Jp.T @ iJsT @ (-Mss @ iJs @ H + Csp - Css @ iJs @ Jp))
        E = Km + G[p] - Jp.T @ iJsT @ G[s]
        np.testing.assert_allclose(r["N"], N, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(r["V"], V, rtol=1e-11, atol=1e-11)
        np.testing.assert_allclose(r["E"], E, rtol=1e-12, atol=1e-9)
        # N symmetric positive definite
        np.testing.assert_allclose(r["N"], r["N"].T, atol=1e-14)
        assert np.all(np.linalg.eigvalsh(r["N"]) > 0)
        # J W = 0 and qdot_s = -Js^-1 Jp qdot_p (Eq. 15)
        np.testing.assert_allclose(J @ r["W"], 0, atol=1e-14)


def test_block_structure_eqs_33_34(plant):
    x = plant.initial_state()
    A, B, C = plant.sdc(x)
    n = 3
    I = np.eye(n)
    np.testing.assert_array_equal(A[:n], np.hstack([np.zeros((n, n)), I,
                                                    np.zeros((n, 2 * n))]))
    np.testing.assert_array_equal(A[2 * n:3 * n],
                                  np.hstack([np.zeros((n, 3 * n)), I]))
    k = np.array([5000.0] * 3)
    ir = np.array([7e-5, 8e-5, 9e-5]) * 100.0 ** 2
    d = np.array([0.0355, 0.0379, 0.0402])
    np.testing.assert_allclose(A[3 * n:, :n], np.diag(k / ir))       # B_E
    np.testing.assert_allclose(A[3 * n:, n:2 * n], np.diag(d / ir))  # B_V
    np.testing.assert_allclose(A[3 * n:, 2 * n:3 * n], -np.diag(k / ir))
    np.testing.assert_allclose(A[3 * n:, 3 * n:], -np.diag(d / ir))
    np.testing.assert_allclose(B, np.vstack([np.zeros((3 * n, n)),
                                             np.diag(1 / ir)]))
    np.testing.assert_array_equal(C, np.eye(12))
    # C_E = N^-1 K, C_V = N^-1 D
    N = plant.reduced_dynamics(x)["N"]
    np.testing.assert_allclose(A[n:2 * n, 2 * n:3 * n],
                               np.linalg.solve(N, np.diag(k)), rtol=1e-12)


@pytest.mark.parametrize("gravity_sdc", ["paper", "norm"])
def test_sdc_equals_true_drift(gravity_sdc):
    plant = elastic_2rrr(gravity_sdc=gravity_sdc)
    for x in trajectory_states(plant, 5, seed=5):
        f = plant.sdc_f(x, plant.params)
        assert plant.check_sdc(x) <= 1e-9 * np.max(np.abs(f))


def test_reduced_passivity_skew(plant):
    """d/dt N - 2 (V - D) is skew-symmetric (Christoffel C => reduced too)."""
    for x in trajectory_states(plant, 3, seed=8):
        h = 1e-6
        n = 3
        dx = plant.dynamics(0, x, np.zeros(3))
        Np = plant.reduced_dynamics(x + h * dx)["N"]
        Nm = plant.reduced_dynamics(x - h * dx)["N"]
        Ndot = (Np - Nm) / (2 * h)
        r = plant.reduced_dynamics(x)
        Vr = r["V"] - np.diag([plant.params[f"d{i}"] for i in (1, 2, 3)])
        S = Ndot - 2 * Vr
        assert np.max(np.abs(S + S.T)) <= 1e-6 * np.max(np.abs(Ndot))
        assert n == 3


# ---------------------------------------------------------------------------
# Newton for q_s
def test_newton_deterministic_warm_start(plant):
    qp = plant.inverse_kinematics([0.40, 0.75, math.radians(22)])[:3]
    ref = _closure_closed_form(qp, plant._consts(plant.params).model, 1.0)
    results = []
    for warm in ([0.5, -0.3], [1.2, -0.8], list(plant.reference_configuration[3:])):
        plant._warm = np.array(warm)
        plant._warm_S = None
        plant._qp_memo = None
        results.append(plant.dependent_joints(qp))
    for r in results:
        np.testing.assert_allclose(r, ref, rtol=0, atol=1e-14)
        np.testing.assert_allclose(r, results[0], rtol=0, atol=1e-14)


def test_newton_stays_on_branch(plant):
    """A warm start on the other assembly branch is pulled back."""
    qp = PAPER_INITIAL_QP
    c = plant._consts(plant.params).model
    other = _closure_closed_form(qp, c, -1.0)
    plant._warm = other.copy()
    plant._warm_S = None
    plant._qp_memo = None
    qs = plant.dependent_joints(qp)
    np.testing.assert_allclose(qs, _closure_closed_form(qp, c, 1.0), atol=1e-13)
    assert np.degrees(qs[0]) == pytest.approx(51.4368, abs=1e-3)


def test_other_branch_plant():
    plant = elastic_2rrr(branch=-1)
    q = plant.initial_configuration()
    assert np.max(np.abs(plant.constraint_residual(q))) < 1e-14
    J = plant.constraint_jacobian(q)
    assert np.linalg.det(J[:, 3:]) < 0
    # same actuated angles, different dependent joints
    assert abs(q[3] - math.radians(51.4368)) > 0.1


# ---------------------------------------------------------------------------
# errors
def test_not_assembled_start_rejected():
    model = RRR2Model()
    q_bad = np.r_[PAPER_INITIAL_QP, math.radians(50.0), math.radians(-29.0)]
    with pytest.raises(sdrectl.AssemblyError,
                       match=r"not assembled: closure residual max\|psi\| = "
                             r"9\.394e-03 exceeds assembly_tol = 1\.0e-09"):
        ElasticJointPKM(model, q_bad)


def test_unreachable_qp_reports_residual(plant):
    x = np.r_[math.radians(180), math.radians(0), math.radians(0), np.zeros(9)]
    with pytest.raises(sdrectl.AssemblyError,
                       match=r"cannot be (assembled|reach).*"):
        plant.sdc(x)


def test_drive_singularity_reports_cond_and_configuration():
    # a configuration with R, S, N collinear: det J_s = a4 a5 sin(th24 - th135) = 0
    model = RRR2Model()
    c = model.constants(dict(model.param_defaults))
    t1, t3 = math.radians(120), math.radians(-80)
    R = np.array([0.5 * math.cos(t1) + 0.5 * math.cos(t1 + t3),
                  0.5 * math.sin(t1) + 0.5 * math.sin(t1 + t3)])
    # put N at distance a4 + a5 = 1 from R (collinear, stretched)
    L = np.array([0.8, 0.0])
    dRL = np.linalg.norm(R - L)
    # N on circle(L, 0.5) with |R - N| = 1: solve for the angle
    ang = math.atan2(R[1] - L[1], R[0] - L[0])
    cosb = (0.25 + dRL ** 2 - 1.0) / (2 * 0.5 * dRL)
    t2 = ang + math.acos(cosb)
    N = L + 0.5 * np.array([math.cos(t2), math.sin(t2)])
    th = math.atan2(N[1] - R[1], N[0] - R[0])     # RS direction = RN
    q = np.array([t1, t2, t3, th + math.pi - t2, th - t1 - t3])
    assert np.max(np.abs(model.closure(q, c)[0])) < 1e-12
    with pytest.raises(sdrectl.SingularConfigurationError,
                       match=r"drive singularity: J_s is ill-conditioned, "
                             r"1-norm condition number .* > cond_max = 1\.0e\+04"
                             r" at configuration \(theta1=120\.0000 deg"):
        ElasticJointPKM(model, q)
    try:
        ElasticJointPKM(model, q)
    except sdrectl.SingularConfigurationError as err:
        assert err.cond > 1e8
        np.testing.assert_allclose(err.configuration, q)


def _plant_with_theta3_near_zero():
    qp = np.radians([100.0, 120.0, 5.0])
    for branch in (1, -1):
        try:
            return elastic_2rrr(q_p0=qp, branch=branch), branch
        except sdrectl.SDREError:  # pragma: no cover
            continue
    raise AssertionError("no assembly")  # pragma: no cover


def test_gravity_division_by_zero_angle_raises():
    plant, _ = _plant_with_theta3_near_zero()
    x = np.r_[np.radians([100.0, 120.0]), 1e-9, np.zeros(3),
              np.radians([100.0, 120.0]), 1e-9, np.zeros(3)]
    with pytest.raises(sdrectl.SDCDomainError,
                       match=r"gravity SDC G\(q\) divides column 3 by theta3 = "
                             r"1\.000e-09 rad, \|theta3\| < angle_min = 1\.0e-06"):
        plant.sdc(x)
    # the true dynamics are fine there, and the 'norm' SDC works
    plant2, branch = _plant_with_theta3_near_zero()
    plant_n = elastic_2rrr(q_p0=np.radians([100.0, 120.0, 5.0]), branch=branch,
                           gravity_sdc="norm")
    f = plant_n.sdc_f(x, plant_n.params)
    assert plant_n.check_sdc(x) <= 1e-9 * np.max(np.abs(f))
    assert np.isfinite(plant2.sdc_f(x, plant2.params)).all()


def test_gravity_norm_raises_at_origin():
    plant = elastic_2rrr(gravity_sdc="norm")
    with pytest.raises(sdrectl.SDCDomainError, match=r"'norm' divides by \|q_p\|\^2"):
        plant._gravity_sdc(np.zeros(3), np.ones((5, 3)), np.zeros(5))


@pytest.mark.parametrize("call", [
    lambda p: elastic_2rrr(params={"k4": 1.0}),
    lambda p: p.sdc(p.initial_state(), params={"mass5": 1.0}),
    lambda p: p.energy(p.initial_state(), params={"mass5": 1.0}),
    lambda p: p.check_sdc(p.initial_state(), params={"mass5": 1.0}),
])
def test_unknown_param_key_lists_valid_keys(plant, call):
    with pytest.raises(sdrectl.SDREArgumentError,
                       match=r"unknown parameter\(s\) \['(k4|mass5)'\].*valid keys "
                             r"are \['I1zz', 'I2zz'"):
        call(plant)


@pytest.mark.parametrize("params, match", [
    ({"k1": -1.0}, r"parameter 'k1' \(Nm/rad, stiffness of transmission 1\) "
                   r"must be > 0; received -1.0"),
    ({"m5": "4"}, r"parameter 'm5' must be a real scalar"),
    ({"a2": float("nan")}, r"parameter 'a2' must be finite"),
])
def test_bad_param_values(params, match):
    with pytest.raises(sdrectl.SDREArgumentError, match=match):
        elastic_2rrr(params=params)
    assert issubclass(sdrectl.SDREArgumentError, ct.ControlArgument)


@pytest.mark.parametrize("length", [11, 13, 5])
def test_wrong_state_length(plant, length):
    with pytest.raises(sdrectl.SDREDimensionError,
                       match=rf"must have 12 entries.*received {length}"):
        plant.sdc(np.zeros(length))
    with pytest.raises(sdrectl.SDREDimensionError,
                       match=rf"state x must have 12 entries.*received {length}"):
        plant.energy(np.zeros(length))


def test_bad_gravity_option():
    with pytest.raises(sdrectl.SDREArgumentError,
                       match=r"gravity_sdc must be 'paper' or 'norm'; received 'x'"):
        elastic_2rrr(gravity_sdc="x")


# ---------------------------------------------------------------------------
# parameters and caching
def test_param_cache_follows_values(plant):
    x = plant.initial_state()
    A0 = plant.sdc(x).A
    A1 = plant.sdc(x, params={"m5": 8.0}).A
    assert np.max(np.abs(A1 - A0)) > 1.0
    np.testing.assert_array_equal(plant.sdc(x).A, A0)
    p = dict(plant.params, m5=8.0)
    np.testing.assert_allclose(plant.sdc(x, params=p).A, A1, rtol=1e-14)


def test_params_through_python_control(plant):
    """params= of input_output_response reach the plant; foreign keys (as
    passed by an interconnection) are ignored."""
    x0, u0 = plant.static_equilibrium(PAPER_INITIAL_QP)
    T = np.linspace(0, 0.05, 6)
    U = np.tile(u0[:, None], (1, T.size))
    r0 = ct.input_output_response(plant, T, U, x0)
    r1 = ct.input_output_response(plant, T, U, x0,
                                  params={"g": 9.0, "Q_weight": 1.0})
    assert np.max(np.abs(r0.states[:3] - x0[:3, None])) < 1e-9
    assert np.max(np.abs(r1.states[:3, -1] - x0[:3])) > 1e-5
    assert plant._current_params.get("Q_weight") is None


def test_generic_with_permuted_joints():
    """Actuated joints not first in q: same SDC as the standard ordering."""
    perm = [3, 0, 4, 1, 2]          # q' = [th4, th1, th5, th2, th3]
    inv = np.argsort(perm)
    base = RRR2Model()

    class Permuted(OpenTreeModel):
        joint_names = tuple(base.joint_names[i] for i in perm)
        actuated = (1, 3, 4)
        param_defaults = base.param_defaults
        param_units = base.param_units

        def constants(self, params):
            return base.constants(params)

        def closure(self, q, c):
            psi, J = base.closure(np.asarray(q)[inv], c)
            return psi, J[:, perm]

        def dynamics_terms(self, q, qd, c):
            M, C, G, Jd = base.dynamics_terms(np.asarray(q)[inv],
                                              np.asarray(qd)[inv], c)
            P = np.ix_(perm, perm)
            return M[P], C[P], G[perm], Jd[:, perm]

        def transmission(self, c):
            return base.transmission(c)

        def potential_energy(self, q, c):
            return base.potential_energy(np.asarray(q)[inv], c)

    ref = elastic_2rrr()
    q0 = ref.reference_configuration
    plant = ElasticJointPKM(Permuted(), q0[perm])
    assert plant.state_labels[:3] == ["theta1", "theta2", "theta3"]
    for x in trajectory_states(ref, 3, seed=11):
        np.testing.assert_allclose(plant.sdc(x).A, ref.sdc(x).A,
                                   rtol=1e-11, atol=1e-9)
        assert plant.energy(x) == pytest.approx(ref.energy(x), rel=1e-13)


# ---------------------------------------------------------------------------
# option and argument validation (issue 13)
@pytest.mark.parametrize("option, value, match", [
    ("angle_min", float("nan"), r"angle_min must be finite and > 0 .*nan"),
    ("angle_min", -1e-6, r"angle_min must be finite and > 0 .*-1e-06"),
    ("angle_min", 0.0, r"angle_min must be finite and > 0 \(smallest \|q_p\|"),
    ("angle_min", "1e-6", r"angle_min must be a real number .*'1e-6' \(str\)"),
    ("cond_max", "big", r"cond_max must be a real number .*'big' \(str\)"),
    ("cond_max", float("nan"), r"cond_max must be finite and >= 1 .*nan"),
    ("cond_max", float("inf"), r"cond_max must be finite and >= 1 .*inf"),
    ("cond_max", 0.5, r"cond_max must be finite and >= 1 .*cond >= 1 always"),
    ("cond_max", -1.0, r"cond_max must be finite and >= 1"),
    ("assembly_tol", 0.0, r"assembly_tol must be finite and > 0 .*residual"),
    ("assembly_tol", -1e-9, r"assembly_tol must be finite and > 0"),
    ("assembly_tol", float("nan"), r"assembly_tol must be finite and > 0"),
    ("assembly_tol", None, r"assembly_tol must be a real number .*\(NoneType\)"),
    ("newton_maxiter", 0, r"newton_maxiter must be an int >= 1 .*received 0"),
    ("newton_maxiter", -3, r"newton_maxiter must be an int >= 1 .*received -3"),
    ("newton_maxiter", 2.5, r"newton_maxiter must be an int >= 1 .*\(float\)"),
    ("newton_maxiter", "50", r"newton_maxiter must be an int >= 1 .*\(str\)"),
    ("newton_maxiter", True, r"newton_maxiter must be an int >= 1 .*\(bool\)"),
])
def test_bad_plant_options(option, value, match):
    with pytest.raises(sdrectl.SDREArgumentError, match=match):
        elastic_2rrr(**{option: value})
    with pytest.raises(sdrectl.SDREArgumentError, match=match):
        ElasticJointPKM(RRR2Model(), elastic_2rrr().reference_configuration,
                        **{option: value})


def test_good_plant_options_are_kept():
    p = elastic_2rrr(angle_min=1e-3, cond_max=100, assembly_tol=1e-8,
                     newton_maxiter=np.int64(20))
    assert (p.angle_min, p.cond_max, p.assembly_tol, p.newton_maxiter) == \
        (1e-3, 100.0, 1e-8, 20)
    assert type(p.newton_maxiter) is int


_MASSLESS = {k: 0.0 for k in ("m1", "m2", "m3", "m4", "m5", "m3A", "I1zz",
                              "I2zz", "I3zz", "I4zz", "I5zz", "I3zzA")}


def test_massless_links_fail_with_a_physical_message(plant):
    match = (r"RRR2Model: the reduced mass matrix N = W\^T M W \(Eq\. 23\) is "
             r"not positive definite at the reference configuration .* moves "
             r"no mass or inertia.* \(m1, m2, m3, m4, m5, m3A, I1zz")
    with pytest.raises(sdrectl.SDREArgumentError, match=match):
        elastic_2rrr(params=_MASSLESS)
    # the same values given later, at evaluation time
    with pytest.raises(sdrectl.SDREArgumentError, match=match):
        plant.sdc(plant.initial_state(), params=_MASSLESS)
    # a massive platform alone is enough: it fixes all three actuated joints
    only_platform = dict(_MASSLESS, m5=4.0, I5zz=0.08)
    assert np.isfinite(elastic_2rrr(params=only_platform).sdc(
        plant.initial_state(), params=only_platform).A).all()


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
@pytest.mark.parametrize("call", [
    lambda p, qp: p.dependent_joints(qp),
    lambda p, qp: p.full_configuration(qp),
    lambda p, qp: p.gravity_torques(qp),
    lambda p, qp: p.static_equilibrium(qp),
    lambda p, qp: p.full_configuration(np.concatenate([qp, np.zeros(9)])),
])
def test_non_finite_qp_is_not_a_drive_singularity(plant, call, bad):
    qp = PAPER_INITIAL_QP.copy()
    qp[1] = bad
    with pytest.raises(sdrectl.SDREArgumentError,
                       match=rf"q_p must be finite; entries \[1\] are "
                             rf"\[{re.escape(repr(float(bad)))}\]"):
        call(plant, qp)


@pytest.mark.parametrize("call, match", [
    (lambda p, x: p.energy(x), r"state x must be finite; entries \[4\]"),
    (lambda p, x: p.full_velocity(x), r"state x must be finite"),
    (lambda p, x: p.reduced_dynamics(x), r"state x must be finite"),
    (lambda p, x: p.deflections(x), r"state x must be finite"),
    (lambda p, x: p.sdc(x), r"state `x` must be finite; entries \[4\]"),
    (lambda p, x: p.dynamics(0, x, np.zeros(3)), r"state `x` must be finite"),
    (lambda p, x: p.drive_condition(x[:5]),
     r"q, the open-tree joint angles, must be finite; entries \[4\]"),
    (lambda p, x: p.set_reference_configuration(x[:5]),
     r"q0, the open-tree joint angles, must be finite"),
])
def test_non_finite_state_or_configuration(plant, call, match):
    x = plant.initial_state()
    x[4] = np.nan
    with pytest.raises(sdrectl.SDREArgumentError, match=match):
        call(plant, x)


def test_wrong_length_configuration_lists_joint_names(plant):
    with pytest.raises(sdrectl.SDREDimensionError,
                       match=r"q, the open-tree joint angles, must have 5 "
                             r"entries \['theta1', .*'theta5'\]; received 4"):
        plant.constraint_residual(np.zeros(4))


# ---------------------------------------------------------------------------
# pickling (issue 10 prerequisite)
@pytest.mark.parametrize("make", [
    lambda: elastic_2rrr(gravity_sdc="norm", cond_max=2e4),
    lambda: ElasticJointPKM(RRR2Model(), elastic_2rrr().reference_configuration,
                            params={"g": 9.0}, name="generic"),
])
def test_pickle_round_trip_is_bit_identical(make):
    plant = make()
    states = trajectory_states(elastic_2rrr(), 3, seed=21)
    plant.sdc(states[0])                  # some history before pickling
    back = pickle.loads(pickle.dumps(plant))
    assert type(back) is type(plant) and back.name == plant.name
    assert (back.gravity_sdc, back.cond_max) == (plant.gravity_sdc,
                                                 plant.cond_max)
    assert back.params == plant.params
    u = np.array([1.0, -2.0, 0.5])
    for x in states:
        np.testing.assert_array_equal(back.dynamics(0, x, u),
                                      plant.dynamics(0, x, u))
        for a, b in zip(back.sdc(x), plant.sdc(x)):
            np.testing.assert_array_equal(a, b)
        assert back.check_sdc(x) == plant.check_sdc(x)
    np.testing.assert_array_equal(back.reference_configuration,
                                  plant.reference_configuration)
