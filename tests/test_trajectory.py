"""Tests of the PKM feedforward (sdrectl.plants.trajectory) and of the
paper's joint trajectory (sdrectl.paper.reference) that feeds it."""

import pickle

import numpy as np
import pytest
import scipy.integrate as si
import scipy.interpolate as sp
import control as ct

from sdrectl import SDREArgumentError, SDREDimensionError, discretize
from sdrectl.paper.reference import (MOTION_PERIOD, joint_reference,
                                     paper_feedforward, paper_joint_trajectory,
                                     profile, profile_derivatives)
from sdrectl.plants import (ElasticJointPKM, RRR2Model, elastic_2rrr,
                            feedforward_block, link_torque, link_torque_rates,
                            pkm_feedforward, scaled_params)

DT = 0.01


@pytest.fixture(scope="module")
def plant():
    return elastic_2rrr()


def grid(ta, tb, h=DT):
    return ta + np.arange(int(round((tb - ta) / h)) + 1) * h


def transmission(plant, params=None):
    p = dict(plant.params)
    p.update(params or {})
    k = np.array([p[f"k{i}"] for i in (1, 2, 3)])
    d = np.array([p[f"d{i}"] for i in (1, 2, 3)])
    ir = np.array([p[f"Ir{i}"] * p[f"r{i}"] ** 2 for i in (1, 2, 3)])
    return k, d, ir


@pytest.fixture(scope="module")
def paper_ff(plant):
    """Point and ZOH feedforward and x_d' on [0, 6] s at the paper's 0.01 s."""
    t = grid(0.0, 6.0)
    xd, ud, dxd = paper_feedforward(plant, t, derivative=True)
    _, uz = paper_feedforward(plant, t, sampling="zoh")
    return t, xd, ud, dxd, uz


# ------------------------------------------------------ analytic checks
@pytest.mark.parametrize("qp", [[2.356194490, 1.483529864, -1.570796327],
                                [2.2, 1.3, -1.4], [2.5, 1.6, -1.7]])
@pytest.mark.parametrize("sampling", ["point", "zoh"])
def test_rest_is_the_static_equilibrium(plant, qp, sampling):
    """Constant q_p: phi = q_p + K^-1 tau_g and u_d = tau_g."""
    t = grid(0.0, 0.05)
    z = np.zeros((3, t.size))
    q = np.asarray(qp)[:, None] + z
    xd, ud = pkm_feedforward(plant, t, q, z, z, z, z, sampling=sampling)
    x, u = plant.static_equilibrium(np.asarray(qp))
    np.testing.assert_allclose(xd, np.repeat(x[:, None], t.size, axis=1),
                               rtol=0, atol=1e-15)
    np.testing.assert_allclose(ud, np.repeat(plant.gravity_torques(
        np.asarray(qp))[:, None], t.size, axis=1), rtol=0, atol=1e-12)
    # static_equilibrium's u = K (phi - q_p) from the rounded preload
    np.testing.assert_allclose(ud[:, 0], u, rtol=0, atol=1e-11)


def test_undamped_transmission_is_algebraic(plant):
    """d = 0: phi = q_p + tau_L / k exactly, phi'' = q_p'' + tau_L''/k."""
    nodamp = {"d1": 0.0, "d2": 0.0, "d3": 0.0}
    t = grid(1.0, 1.2)
    derivs = paper_joint_trajectory(plant, t)
    xd, ud, dxd = pkm_feedforward(plant, t, *derivs, params=nodamp,
                                  derivative=True)
    tau, dtau, ddtau = link_torque_rates(plant, t, *derivs, params=nodamp)
    k, _, ir = transmission(plant)
    np.testing.assert_allclose(xd[6:9], derivs[0] + tau / k[:, None],
                               rtol=1e-15)
    np.testing.assert_allclose(xd[9:], derivs[1] + dtau / k[:, None],
                               rtol=1e-12, atol=1e-16)
    phi2 = derivs[2] + ddtau / k[:, None]
    np.testing.assert_allclose(ud, ir[:, None] * phi2 + tau, rtol=1e-13)


def test_link_torque_is_the_inverse_of_the_link_dynamics(plant):
    """sdc_f with the springs deflected by tau_L gives back q''."""
    rng = np.random.default_rng(3)
    k, _, _ = transmission(plant)
    qs = paper_joint_trajectory(plant, [0.0, 1.5, 3.0, 5.0])[0]
    for j in range(4):
        q = qs[:, j]
        dq, ddq = rng.normal(size=3), rng.normal(size=3)
        tau = link_torque(plant, q, dq, ddq)
        x = np.concatenate([q, dq, q + tau / k, dq])
        # k (phi - q_p) loses ~k eps |phi| = 2e-12 Nm to the rounding of phi
        np.testing.assert_allclose(plant.sdc_f(x, plant.params)[3:6], ddq,
                                   rtol=0, atol=1e-11)


def test_xd_is_a_trajectory_of_the_plant(plant, paper_ff):
    """x_d' = f(x_d) + B u_d at every sample (point torques)."""
    t, xd, ud, dxd, _ = paper_ff
    worst = 0.0
    for i in range(0, t.size, 7):
        f = plant.dynamics(t[i], xd[:, i], ud[:, i])
        worst = max(worst, float(np.max(np.abs(f - dxd[:, i])
                                        / (1.0 + np.abs(dxd[:, i])))))
    assert worst < 1e-9


def test_transmission_delivers_the_link_torque(plant, paper_ff):
    """K (phi - q_p) + D (phi' - q_p') = tau_L at every sample."""
    t, xd, _, _, _ = paper_ff
    k, d, _ = transmission(plant)
    tau = link_torque(plant, xd[:3], xd[3:6],
                      paper_joint_trajectory(plant, t)[2])
    got = k[:, None] * (xd[6:9] - xd[:3]) + d[:, None] * (xd[9:] - xd[3:6])
    np.testing.assert_allclose(got, tau, rtol=1e-12, atol=1e-12)


def test_link_torque_rates_match_differences_along_time(plant):
    """Taylor-curve differences vs central differences of tau_L(t)."""
    h = 1e-4
    t = np.array([0.7, 2.1, 3.3, 4.6])
    rates = link_torque_rates(plant, t, *paper_joint_trajectory(plant, t))
    taus = [link_torque(plant, *paper_joint_trajectory(plant, t + s)[:3])
            for s in (-h, 0.0, h)]
    np.testing.assert_allclose(rates[0], taus[1], rtol=1e-13)
    np.testing.assert_allclose(rates[1], (taus[2] - taus[0]) / (2 * h),
                               rtol=0, atol=1e-7)
    np.testing.assert_allclose(rates[2],
                               (taus[2] - 2 * taus[1] + taus[0]) / h ** 2,
                               rtol=0, atol=2e-4)


def test_fd_step_does_not_matter(plant):
    t = grid(2.0, 2.1)
    derivs = paper_joint_trajectory(plant, t)
    u = [pkm_feedforward(plant, t, *derivs, fd_step=s)[1]
         for s in (2e-2, 5e-3)]
    np.testing.assert_allclose(u[0], u[1], rtol=0, atol=1e-9)


# ------------------------------------------------ the paper's trajectory
@pytest.mark.parametrize("order", [0, 1, 2, 3])
def test_paper_joint_derivatives_are_consistent(plant, order):
    """Finite differences of the k-th derivative give the (k+1)-th."""
    h = 1e-4
    t = np.array([0.4, 1.7, 2.5, 3.9, 4.8])
    lo, mid, hi = (paper_joint_trajectory(plant, t + s) for s in (-h, 0, h))
    fd = (hi[order] - lo[order]) / (2 * h)
    scale = np.abs(mid[order + 1]).max()
    np.testing.assert_allclose(fd, mid[order + 1], rtol=0, atol=1e-6 * scale)


def test_paper_joint_trajectory_is_ik_and_eq_38(plant):
    t = np.array([0.0, 0.9, 2.5, 4.1, 5.0, 8.0])
    q, dq = paper_joint_trajectory(plant, t)[:2]
    for j, tj in enumerate(t):
        np.testing.assert_allclose(np.concatenate([q[:, j], dq[:, j]]),
                                   joint_reference(plant, tj), rtol=0,
                                   atol=1e-14)


def test_profile_derivatives_take_left_limits_at_the_kinks():
    T = MOTION_PERIOD
    w = 2 * np.pi / T
    s = profile_derivatives([-1.0, 0.0, T, T + 1.0])
    np.testing.assert_array_equal(s[3], [0.0, 0.0, w * w / T, 0.0])
    np.testing.assert_array_equal(s[1:3, [0, 3]], 0.0)
    np.testing.assert_array_equal(s[0], [0.0, 0.0, 1.0, 1.0])
    t = np.array([0.3, 2.2, 4.4])
    np.testing.assert_array_equal(s[:3, :0], np.array(profile([]))[:, :0])
    h = 1e-5
    for m in range(4):
        fd = (profile_derivatives(t + h)[m]
              - profile_derivatives(t - h)[m]) / (2 * h)
        np.testing.assert_allclose(fd, profile_derivatives(t)[m + 1],
                                   atol=1e-8)


def _jerk_jump_of_link_torque(plant, t_kink):
    """N(q) (jerk(t+) - jerk(t-)) at t = 0 or T (the reference is at rest
    there, so only the jerk term of d tau_L / dt jumps)."""
    left = paper_joint_trajectory(plant, [t_kink])
    right = paper_joint_trajectory(plant, [t_kink], side="right")
    q = left[0][:, 0]
    N = plant.reduced_dynamics(np.concatenate([q, 0 * q, q, 0 * q]))["N"]
    return N @ (right[3][:, 0] - left[3][:, 0])


@pytest.mark.parametrize("t_kink", [0.0, MOTION_PERIOD])
def test_jerk_jump_impulse_is_in_the_zoh_torque(plant, paper_ff, t_kink):
    """At t = 0 and t = T the cycloid's jerk jumps: u_d has a spike
    I^r dtau/d decaying in d/k ~ 7 us whose impulse I^r dtau/k the held
    torque of the next sample carries (point samples do not).  Measured:
    dtau = (-0.28, -0.35, -0.24) Nm/s at t = 0, (0.45, 0.38, 0.11) at T."""
    t, xd, ud, _, uz = paper_ff
    k, d, ir = transmission(plant)
    i = int(np.flatnonzero(t == t_kink)[0])
    dtau = _jerk_jump_of_link_torque(plant, t_kink)
    assert np.abs(dtau).max() > 0.1
    extra = uz[:, i] * DT - 0.5 * DT * (ud[:, i] + ud[:, i + 1])
    np.testing.assert_allclose(extra, ir * dtau / k, rtol=5e-3)


def test_right_limits_fix_the_quadrature_after_a_kink(plant):
    """Without the right limits the interval after t = 0 is integrated with
    the slope of the rest before it: an error of exactly dtau h / 10."""
    t = grid(0.0, 0.05)
    derivs = paper_joint_trajectory(plant, t)
    _, u_left = pkm_feedforward(plant, t, *derivs, sampling="zoh")
    _, u_both = paper_feedforward(plant, t, sampling="zoh")
    dtau = _jerk_jump_of_link_torque(plant, 0.0)
    np.testing.assert_allclose(u_both[:, 0] - u_left[:, 0], dtau * DT / 10,
                               rtol=1e-3)
    # later samples feel it only through the interpolant's third derivative
    # at t[1], weighted by eps^2: 1e-9 rad/s in phi', 1e-7 Nm in u
    np.testing.assert_allclose(u_both[:, 1:], u_left[:, 1:], rtol=0,
                               atol=1e-6)


# ----------------------------------------------- following the plant
@pytest.mark.slow
def test_open_loop_follows_with_a_tight_adaptive_integrator(plant):
    """Measured 2.5e-10 rad over 0.5 s (smooth part of the motion)."""
    tf = grid(2.0, 2.3, 1e-3)
    xf, uf = paper_feedforward(plant, tf)
    U = sp.CubicSpline(tf, uf, axis=1)
    sol = si.solve_ivp(lambda tt, x: plant.dynamics(tt, x, U(tt)),
                       (tf[0], tf[-1]), xf[:, 0], method="DOP853",
                       rtol=1e-11, atol=1e-13, t_eval=tf, max_step=1e-3)
    assert sol.success
    assert np.abs(sol.y[:3] - xf[:3]).max() < 1e-8
    assert np.abs(sol.y[6:9] - xf[6:9]).max() < 1e-8


@pytest.mark.parametrize("ta, tb, zoh_max", [(0.0, 0.5, 2e-6),
                                             (2.0, 2.5, 3e-4)])
def test_open_loop_rk4_hold_follows_best_with_zoh_torque(plant, ta, tb,
                                                         zoh_max):
    """The paper's 0.01 s RK4 sample-and-hold plant from x_d(t_a).

    Measured max |q_p - q_pd|: [0, 0.5] s 9.9e-7 rad (zoh) vs 2.3e-4
    (point); [2, 2.5] s 9.1e-5 vs 7.8e-3.
    """
    t = grid(ta, tb)
    step = discretize(plant, DT)
    err = {}
    for sampling in ("point", "zoh"):
        xd, ud = paper_feedforward(plant, t, sampling=sampling)
        x = xd[:, 0]
        worst = 0.0
        for i in range(t.size - 1):
            x = step.dynamics(t[i], x, ud[:, i])
            worst = max(worst, float(np.abs(x[:3] - xd[:3, i + 1]).max()))
        err[sampling] = worst
    assert err["zoh"] < zoh_max
    assert err["point"] > 20 * err["zoh"]


# ------------------------------------------------- generic vs 2-RRR, params
def test_generic_pkm_equals_the_2rrr_specialisation(plant):
    generic = ElasticJointPKM(RRR2Model(), plant.reference_configuration)
    t = grid(0.0, 5.5, 0.05)
    derivs = paper_joint_trajectory(plant, t)
    for sampling in ("point", "zoh"):
        a = pkm_feedforward(generic, t, *derivs, sampling=sampling)
        b = pkm_feedforward(plant, t, *derivs, sampling=sampling)
        np.testing.assert_allclose(a[0], b[0], rtol=0, atol=1e-14)
        np.testing.assert_allclose(a[1], b[1], rtol=0, atol=1e-11)


def test_params_path_is_the_model_with_those_params(plant):
    """The paper's model error scales every inertia, k and d by 0.9: the
    dynamics scale, so x_d stays and u_d scales by 0.9."""
    err = scaled_params(inertia=0.9, stiffness=0.9, damping=0.9)
    t = grid(1.0, 1.3)
    xa, ua = paper_feedforward(plant, t, params=err, sampling="zoh")
    xb, ub = paper_feedforward(elastic_2rrr(err), t, sampling="zoh")
    np.testing.assert_allclose(xa, xb, rtol=0, atol=1e-14)
    np.testing.assert_allclose(ua, ub, rtol=0, atol=1e-11)
    xn, un = paper_feedforward(plant, t, sampling="zoh")
    np.testing.assert_allclose(xa, xn, rtol=0, atol=1e-14)
    np.testing.assert_allclose(ua, 0.9 * un, rtol=1e-12)


def test_softer_springs_deflect_more(plant):
    soft = scaled_params(stiffness=0.5)
    t = grid(1.0, 1.1)
    xs, _ = paper_feedforward(plant, t, params=soft)
    xn, _ = paper_feedforward(plant, t)
    # equal up to the damper's share, eps dtau/k with eps = d/k (~1e-5)
    np.testing.assert_allclose(xs[6:9] - xs[:3], 2 * (xn[6:9] - xn[:3]),
                               rtol=2e-5)


# ------------------------------------------------------------- the block
def test_block_outputs_and_lookup(paper_ff):
    t, xd, ud, dxd, uz = paper_ff
    ff = feedforward_block(t, xd, uz, dt=DT)
    assert ff.ninputs == 0 and ff.nstates == 0
    assert ff.output_labels == [f"xd[{i}]" for i in range(12)] + \
        [f"ud[{i}]" for i in range(3)]
    for i in (0, 1, 137, 500, t.size - 1):
        np.testing.assert_array_equal(ff.output(t[i], [], []),
                                      np.concatenate([xd[:, i], uz[:, i]]))
    # between samples: the sample before; a hair before a sample: that sample
    np.testing.assert_array_equal(ff.output(t[7] + 0.4 * DT, [], [])[:12],
                                  xd[:, 7])
    np.testing.assert_array_equal(ff.output(t[7] - 1e-15, [], [])[:12],
                                  xd[:, 7])
    np.testing.assert_array_equal(ff.output(-1.0, [], [])[:12], xd[:, 0])
    np.testing.assert_array_equal(ff.output(99.0, [], [])[:12], xd[:, -1])


def test_block_continuous_hermite_interpolation(plant, paper_ff):
    t, xd, ud, dxd, _ = paper_ff
    sl = slice(200, 231)
    herm = feedforward_block(t[sl], xd[:, sl], ud[:, sl], dxd=dxd[:, sl])
    lin = feedforward_block(t[sl], xd[:, sl], ud[:, sl])
    tm = t[sl][:-1] + 0.5 * DT
    xm, um = paper_feedforward(plant, tm)
    eh = max(np.abs(herm.output(s, [], [])[:12] - xm[:, j]).max()
             for j, s in enumerate(tm))
    el = max(np.abs(lin.output(s, [], [])[:12] - xm[:, j]).max()
             for j, s in enumerate(tm))
    eu = max(np.abs(lin.output(s, [], [])[12:] - um[:, j]).max()
             for j, s in enumerate(tm))
    assert eh < 1e-9 and el > 100 * eh
    assert eu < 1e-3
    hold = feedforward_block(t[sl], xd[:, sl], ud[:, sl], ud_kind="previous")
    np.testing.assert_array_equal(hold.output(tm[3], [], [])[12:],
                                  ud[:, sl][:, 3])


def test_block_pickles_to_identical_outputs(paper_ff):
    t, xd, ud, dxd, _ = paper_ff
    for kw in ({"dt": DT}, {"dxd": dxd}, {}):
        ff = feedforward_block(t, xd, ud, **kw)
        ff2 = pickle.loads(pickle.dumps(ff))
        for s in (0.0, 0.013, 1.234567, 5.0, 5.005):
            a = ff.output(s, [], [])
            assert np.array_equal(a, ff.output(s, [], []))
            assert np.array_equal(a, ff2.output(s, [], []))


def test_block_connects_to_a_trajgen_controller_by_name():
    """Outputs match the inputs of create_statefbk_iosystem's trajgen."""
    sys = ct.ss([[0, 1], [0, 0]], [[0], [1]], np.eye(2), 0, name="dint")
    K, _, _ = ct.lqr(sys, np.eye(2), np.eye(1))
    ctrl, _ = ct.create_statefbk_iosystem(sys, K, feedfwd_pattern="trajgen")
    t = np.linspace(0, 2, 201)
    xd = np.array([t ** 2 / 2, t])                  # x'' = 1: u_d = 1
    ud = np.ones((1, t.size))
    ff = feedforward_block(t, xd, ud, dxd=np.array([t, np.ones_like(t)]))
    assert set(ff.output_labels) <= set(ctrl.input_labels)
    loop = ct.interconnect([sys, ctrl, ff], outputs=["y[0]", "y[1]"])
    assert loop.ninputs == 0
    resp = ct.input_output_response(loop, t, 0, X0=[0, 0],
                                    solve_ivp_kwargs={"rtol": 1e-10,
                                                      "atol": 1e-12})
    np.testing.assert_allclose(resp.outputs, xd, atol=1e-7)


# ---------------------------------------------------------- bad input
def _good(plant, n=4):
    t = grid(1.0, 1.0 + (n - 1) * DT)
    return t, paper_joint_trajectory(plant, t)


@pytest.mark.parametrize("mutate, error, match", [
    (lambda t, d: (t, [d[0][:2]] + list(d[1:])), SDREDimensionError,
     r"qp must have shape \(3, 4\).*received shape \(2, 4\)"),
    (lambda t, d: (t, [d[0]] + [d[1].T] + list(d[2:])), SDREDimensionError,
     r"dqp must have shape \(3, 4\).*received shape \(4, 3\)"),
    (lambda t, d: (t[:3], d), SDREDimensionError,
     r"qp must have shape \(3, 3\).*received shape \(3, 4\)"),
    (lambda t, d: (t[::-1], d), SDREArgumentError,
     r"t must be strictly increasing; t\[0\]"),
    (lambda t, d: (np.array([1.0, 1.0, 1.1, 1.2]), d), SDREArgumentError,
     "strictly increasing"),
    (lambda t, d: (t[:1], [a[:, :1] for a in d]), SDREDimensionError,
     "at least 2 times"),
    (lambda t, d: (np.where(np.arange(4) == 2, np.nan, t), d),
     SDREArgumentError, "t must be finite"),
    (lambda t, d: (t, list(d[:2]) + [np.where(d[2] > -9, np.inf, 0)]
                   + list(d[3:])), SDREArgumentError, "ddqp must be finite"),
    (lambda t, d: (t, list(d[:4]) + [d[4][:, :2]]), SDREDimensionError,
     r"ddddqp must have shape \(3, 4\)"),
])
def test_feedforward_rejects_bad_signals(plant, mutate, error, match):
    t, d = mutate(*_good(plant))
    with pytest.raises(error, match=match):
        pkm_feedforward(plant, t, *d)


@pytest.mark.parametrize("kwargs, match", [
    ({"sampling": "hold"}, r"sampling must be one of \('point', 'zoh'\)"),
    ({"fd_step": 0.0}, "fd_step must be a positive number"),
    ({"fd_step": True}, "fd_step must be a positive number"),
    ({"params": {"k7": 1.0}}, r"unknown parameter\(s\) \['k7'\]"),
    ({"params": [("k1", 1.0)]}, "params must be a dict"),
    ({"params": {"d1": -1.0}}, "must be >= 0"),
])
def test_feedforward_rejects_bad_options(plant, kwargs, match):
    t, d = _good(plant)
    with pytest.raises(SDREArgumentError, match=match):
        pkm_feedforward(plant, t, *d, **kwargs)


@pytest.mark.parametrize("func", [pkm_feedforward, link_torque_rates])
def test_a_plant_that_is_not_a_pkm_is_rejected(plant, func):
    t, d = _good(plant)
    lti = ct.ss(-np.eye(12), np.ones((12, 3)), np.eye(12), 0)
    with pytest.raises(SDREArgumentError, match="needs an elastic-joint "
                       "PKM.*received StateSpace"):
        func(lti, t, *d)


def test_paper_trajectory_needs_inverse_kinematics(plant):
    generic = ElasticJointPKM(RRR2Model(), plant.reference_configuration)
    with pytest.raises(SDREArgumentError, match="inverse_kinematics"):
        paper_joint_trajectory(generic, [0.0, 1.0])
    with pytest.raises(SDREDimensionError, match="1-D array"):
        paper_joint_trajectory(plant, [[0.0, 1.0]])
    with pytest.raises(SDREArgumentError, match="motion period"):
        paper_feedforward(plant, [0.0, 1.0], T=-5.0)
    with pytest.raises(SDREArgumentError, match="side must be 'left' or"):
        paper_joint_trajectory(plant, [0.0, 1.0], side="both")
    with pytest.raises(SDREArgumentError, match="t must be finite"):
        paper_joint_trajectory(plant, [0.0, np.nan])


def test_right_limits_are_checked(plant):
    t, d = _good(plant)
    with pytest.raises(SDREArgumentError, match="pair"):
        pkm_feedforward(plant, t, *d, right_limits=d[3])
    with pytest.raises(SDREArgumentError, match="exactly when"):
        pkm_feedforward(plant, t, *d, right_limits=(d[3], None))
    with pytest.raises(SDREDimensionError,
                       match=r"right_limits\[0\] must have shape"):
        pkm_feedforward(plant, t, *d, right_limits=(d[3][:, :2], d[4]))


@pytest.mark.parametrize("kwargs, error, match", [
    ({"xd": np.zeros((2, 3))}, SDREDimensionError,
     r"xd must have shape \(nstates, 4\)"),
    ({"ud": np.zeros(4)}, SDREDimensionError,
     r"ud must have shape \(ninputs, 4\)"),
    ({"ud": np.full((1, 4), np.nan)}, SDREArgumentError, "ud must be finite"),
    ({"dxd": np.zeros((2, 3))}, SDREDimensionError,
     r"dxd must have shape \(2, 4\)"),
    ({"xd_labels": ["a"]}, SDREDimensionError, "xd_labels must have 2 names"),
    ({"ud_labels": 3}, SDREArgumentError, "ud_labels must be a format"),
    ({"ud_kind": "cubic"}, SDREArgumentError, "ud_kind must be"),
    ({"t": [0.0, 2.0, 1.0, 3.0]}, SDREArgumentError, "strictly increasing"),
])
def test_block_rejects_bad_input(kwargs, error, match):
    args = dict(t=np.arange(4.0), xd=np.zeros((2, 4)), ud=np.zeros((1, 4)))
    args.update(kwargs)
    t, xd, ud = args.pop("t"), args.pop("xd"), args.pop("ud")
    with pytest.raises(error, match=match):
        feedforward_block(t, xd, ud, **args)
