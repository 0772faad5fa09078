"""Tests of the SDRE regulator and tracker blocks (sdrectl.controllers)."""

import logging

import numpy as np
import pytest
import control as ct

import sdrectl
from sdrectl import sdre_regulator, sdre_tracker, sdresys


# --- plants used below --------------------------------------------------------
def scalar_square():
    """xdot = x*x + u with the SDC choice A(x) = x."""
    return sdresys(lambda x, p: [[x[0]]], lambda x, p: [[1.0]],
                   f=lambda x, p: [x[0] ** 2], states=["x"], inputs=["u"],
                   name="square")


def double_integrator_with_gain():
    """x1' = x2, x2' = b(x) u with b(x) = 1 + x1**2."""
    return sdresys(lambda x, p: [[0.0, 1.0], [0.0, 0.0]],
                   lambda x, p: [[0.0], [1.0 + x[0] ** 2]],
                   states=["x1", "x2"], inputs=["u"], name="dint")


def lti(A, B, **kwargs):
    A, B = np.asarray(A, float), np.asarray(B, float)
    n, m = B.shape
    return sdresys(lambda x, p: A, lambda x, p: B,
                   states=[f"x{i}" for i in range(n)],
                   inputs=[f"u{i}" for i in range(m)], **kwargs)


def gain_of(ctrl, n):
    """Recover K from u = -K x by evaluating the block on unit vectors."""
    return -np.column_stack([ctrl.control(e) for e in np.eye(n)])


def random_stabilizable(seed, n, m):
    rng = np.random.default_rng(seed)
    while True:
        A = rng.normal(size=(n, n))
        B = rng.normal(size=(n, m))
        if np.linalg.matrix_rank(ct.ctrb(A, B)) == n:
            return A, B


# --- analytic solutions -------------------------------------------------------
@pytest.mark.parametrize("x", [-3.0, -0.5, 0.25, 1.0, 4.0])
def test_scalar_closed_form(x):
    ctrl = sdre_regulator(scalar_square(), Q=[[1.0]], R=[[1.0]])
    expected = -(x + np.sqrt(x * x + 1.0)) * x
    assert ctrl.control([x])[0] == pytest.approx(expected, rel=1e-12)


@pytest.mark.parametrize("x", [[1.0, 0.0], [0.5, -2.0], [-2.0, 3.0]])
def test_double_integrator_with_state_dependent_gain(x):
    # CARE with A = [[0,1],[0,0]], B = [0; b], Q = I, R = 1 gives
    # K = [1, sqrt(2/b + 1)] (derived by hand from the three scalar equations).
    b = 1.0 + x[0] ** 2
    ctrl = sdre_regulator(double_integrator_with_gain(), np.eye(2), [[1.0]])
    expected = -(x[0] + np.sqrt(2.0 / b + 1.0) * x[1])
    assert ctrl.control(x)[0] == pytest.approx(expected, rel=1e-12)


@pytest.mark.parametrize("seed, n, m", [(0, 2, 1), (1, 4, 2), (2, 6, 3),
                                        (3, 12, 3)])
def test_regulator_gain_equals_lqr_on_lti(seed, n, m):
    A, B = random_stabilizable(seed, n, m)
    Q, R = np.eye(n), np.diag(np.arange(1.0, m + 1))
    ctrl = sdre_regulator(lti(A, B), Q, R)
    K_lqr, _, _ = ct.lqr(A, B, Q, R)
    np.testing.assert_allclose(gain_of(ctrl, n), K_lqr,
                               rtol=1e-10, atol=1e-10 * np.abs(K_lqr).max())


def test_discrete_regulator_gain_equals_dlqr():
    A, B = random_stabilizable(5, 4, 2)
    A = A / (1.2 * np.max(np.abs(np.linalg.eigvals(A))))
    plant = lti(A, B, dt=0.1)
    ctrl = sdre_regulator(plant, np.eye(4), np.eye(2), dt=0.1)
    K, _, _ = ct.dlqr(A, B, np.eye(4), np.eye(2))
    np.testing.assert_allclose(gain_of(ctrl, 4), K, rtol=1e-10, atol=1e-12)


def lq_tracking_steady_state(A, B, H, Q, R, z):
    """Steady state of the LQ-tracking Euler-Lagrange equations.

    0 = A x - B R^-1 B^T lam,   0 = H^T Q (z - H x) - A^T lam,
    solved as one linear system: independent of the tracker's formula.
    """
    n = A.shape[0]
    BRB = B @ np.linalg.solve(R, B.T)
    M = np.block([[A, -BRB], [H.T @ Q @ H, A.T]])
    rhs = np.concatenate([np.zeros(n), H.T @ Q @ z])
    return np.linalg.solve(M, rhs)[:n]


def affine_law(ctrl, n, z):
    """Split the tracker's u(x, z) = -K x + w into K and w."""
    w = ctrl.control(np.full(n, 1e-300), z)        # x = 0+ (see module doc)
    K = -np.column_stack([ctrl.control(e, z) - w for e in np.eye(n)])
    return K, w


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_tracker_steady_state_equals_lq_tracking(seed):
    A, B = random_stabilizable(seed + 10, 4, 2)
    H = np.random.default_rng(seed).normal(size=(2, 4))
    Q, R, z = np.diag([50.0, 20.0]), np.eye(2), np.array([0.7, -0.3])
    ctrl = sdre_tracker(lti(A, B), Q, R, H=H)
    K, w = affine_law(ctrl, 4, z)
    x_ss = -np.linalg.solve(A - B @ K, B @ w)
    expected = lq_tracking_steady_state(A, B, H, Q, R, z)
    np.testing.assert_allclose(x_ss, expected, rtol=1e-9, atol=1e-12)


def test_tracker_steady_state_reached_in_simulation():
    A, B = random_stabilizable(10, 4, 2)
    H = np.random.default_rng(0).normal(size=(2, 4))
    Q, R, z = np.diag([50.0, 20.0]), np.eye(2), np.array([0.7, -0.3])
    plant = lti(A, B, name="lti")
    ctrl = sdre_tracker(plant, Q, R, H=H)
    loop = ct.interconnect([plant, ctrl], inputs=["z[0]", "z[1]"],
                           outputs=list(plant.state_labels))
    t = np.linspace(0, 30, 301)
    resp = ct.input_output_response(loop, t, np.tile(z[:, None], (1, t.size)),
                                    solve_ivp_kwargs=dict(rtol=1e-8,
                                                          atol=1e-10))
    expected = lq_tracking_steady_state(A, B, H, Q, R, z)
    np.testing.assert_allclose(resp.states[:, -1], expected, atol=1e-5)


def test_tracker_sign_matches_hamiltonian():
    """Eq. (51) as printed (no minus sign) drives the output away from z."""
    A, B = np.array([[0.0, 1.0], [-1.0, -0.5]]), np.array([[0.0], [1.0]])
    H, Q, R, z = np.array([[1.0, 0.0]]), np.array([[100.0]]), np.eye(1), \
        np.array([1.0])
    ctrl = sdre_tracker(lti(A, B), Q, R, H=H)
    x0 = np.zeros(2) + 1e-300      # not exactly zero: a genuine evaluation
    u = ctrl.control(x0, z)
    P = ct.care(A, B, H.T @ Q @ H, R)[0]
    Acl = A - B @ np.linalg.solve(R, B.T @ P)
    s_printed = np.linalg.solve(Acl.T, H.T @ Q @ z)
    u_printed = np.linalg.solve(R, B.T @ s_printed)
    assert u[0] > 0 > u_printed[0]      # the reference pulls y up to z = 1
    x_ss = lq_tracking_steady_state(A, B, H, Q, R, z)
    assert (H @ x_ss)[0] == pytest.approx(
        (H @ -np.linalg.solve(Acl, B @ u))[0], rel=1e-10)


# --- composition with python-control blocks ------------------------------------
def test_composition_with_filter_summing_junction_and_saturation():
    plant = sdresys(lambda x, p: [[0.0, 1.0], [-1.0 - x[0] ** 2, -0.2]],
                    lambda x, p: [[0.0], [1.0]], states=["q", "dq"],
                    inputs=["tau"], name="duffing")
    ctrl = sdre_tracker(plant, Q=[[100.0]], R=[[1.0]], H=[[1.0, 0.0]],
                        outputs=["v"], name="tracker")
    disturbance = ct.summing_junction(inputs=["v", "d"], outputs=["w"],
                                      name="sum")
    sat = ct.nlsys(None, lambda t, x, u, p: np.clip(u, -5.0, 5.0),
                   inputs=["w"], outputs=["tau"], name="sat")
    refilter = ct.tf2ss(ct.tf([1.0], [0.5, 1.0]), inputs=["r"],
                        outputs=["z[0]"], name="refilter")
    loop = ct.interconnect([plant, refilter, ctrl, disturbance, sat],
                           inputs=["r", "d"], outputs=["q", "tau"])
    t = np.linspace(0, 8, 401)
    resp = ct.input_output_response(loop, t, [np.ones_like(t),
                                              0.1 * np.ones_like(t)])
    assert np.max(np.abs(resp.outputs[1])) <= 5.0 + 1e-12
    assert resp.outputs[0, -1] == pytest.approx(1.0, abs=0.05)
    log = ctrl.log
    assert len(log) == ctrl.nsolves > 0
    table = log.as_array()
    assert {"t", "stabilizable", "riccati_residual"} <= set(table.dtype.names)
    assert log.summary()["all_stabilizable"]


def test_discrete_time_loop_solves_once_per_step():
    plant = sdresys(lambda x, p: [[0.0, 1.0], [-np.sinc(x[0] / np.pi), -0.1]],
                    lambda x, p: [[0.0], [1.0]], states=["th", "om"],
                    inputs=["tau"], name="pend")
    dplant = sdrectl.discretize(plant, 0.01, method="rk4")
    ctrl = sdre_regulator(plant, np.eye(2), [[1.0]], dt=0.01)
    loop = ct.interconnect([dplant, ctrl], outputs=["th", "om"])
    t = np.arange(0, 8.0, 0.01)
    resp = ct.input_output_response(loop, t, initial_state=[1.0, 0.0])
    assert abs(resp.states[0, -1]) < 0.05
    assert ctrl.nsolves == len(t)
    np.testing.assert_array_equal(np.diff(ctrl.log.t) > 0, True)


def test_create_sdre_iosystem_tracker_discrete():
    plant = double_integrator_with_gain()
    ctrl, clsys = sdrectl.create_sdre_iosystem(
        plant, [[10.0]], [[1.0]], H=[[1.0, 0.0]], dt=0.05)
    assert ct.isdtime(clsys, strict=True)
    assert clsys.input_labels == ["z[0]"]
    t = np.arange(0, 10, 0.05)
    resp = ct.input_output_response(clsys, t, 0.5 * np.ones_like(t))
    assert resp.outputs[0, -1] == pytest.approx(0.5, abs=1e-3)


# --- determinism and caching ----------------------------------------------------
def test_same_inputs_give_bit_identical_outputs_without_resolving():
    A, B = random_stabilizable(7, 5, 2)
    plant = sdresys(lambda x, p: A + np.diag(np.sin(x)), lambda x, p: B,
                    states=5, inputs=2)
    ctrl = sdre_tracker(plant, np.eye(5), np.eye(2))
    x, z = np.linspace(-1, 1, 5), np.arange(5.0)
    u1 = ctrl.control(x, z)
    u2 = ctrl.control(x, z)
    assert u1.tobytes() == u2.tobytes()
    assert ctrl.nsolves == 1
    ctrl.control(x, 2 * z)               # new reference, same state: no solve
    assert ctrl.nsolves == 1
    fresh = sdre_tracker(plant, np.eye(5), np.eye(2))
    assert fresh.control(x, z).tobytes() == u1.tobytes()


def test_changing_params_invalidates_cache():
    plant = sdresys(lambda x, p: [[p["a"]]], lambda x, p: [[1.0]],
                    params={"a": 1.0}, states=1, inputs=1)
    ctrl = sdre_regulator(plant, [[1.0]], [[1.0]])
    u1 = ctrl.control([1.0])
    u2 = ctrl.control([1.0], params={"a": -1.0})
    assert u1[0] == pytest.approx(-(1 + np.sqrt(2)))
    assert u2[0] == pytest.approx(-(-1 + np.sqrt(2)))
    assert ctrl.nsolves == 2


def test_reset_clears_log_and_counters():
    ctrl = sdre_regulator(scalar_square(), [[1.0]], [[1.0]])
    ctrl.control([1.0])
    ctrl.reset()
    assert ctrl.nsolves == 0 and len(ctrl.log) == 0


# --- diagnostics through the controller -----------------------------------------
def unstabilizable_plant():
    # mode x2 is unstable (+1) and not reachable from u
    return sdresys(lambda x, p: [[-1.0, 0.0], [0.0, 1.0]],
                   lambda x, p: [[1.0], [0.0]], states=2, inputs=1,
                   name="unstab")


def test_unstabilizable_pair_raises_with_cause(caplog):
    ctrl = sdre_regulator(unstabilizable_plant(), np.eye(2), [[1.0]])
    with caplog.at_level(logging.WARNING, logger="sdrectl"):
        with pytest.raises(sdrectl.RiccatiError, match="t=0"):
            ctrl.control([1.0, 1.0])
    assert any("not_stabilizable at t=0" in r.message
               for r in caplog.records)
    failures = ctrl.log.failures()
    assert len(failures) == 1 and failures[0]["action"] == "raised"
    assert not failures[0]["stabilizable"]


def switching_plant():
    """Stabilizable until ``switch['on']``; then x2 = e^t is unreachable."""
    switch = {"on": False}

    def A(x, p):
        return [[-1.0, 0.0], [0.0, 1.0]] if switch["on"] else \
            [[-1.0, 0.0], [1.0, 1.0]]

    return sdresys(A, lambda x, p: [[1.0], [0.0]], states=2, inputs=1), \
        switch


def test_hold_policy_keeps_last_good_gain():
    plant, switch = switching_plant()
    ctrl = sdre_regulator(plant, np.eye(2), [[1.0]], on_failure="hold")
    ctrl.control([1.0, 1.0])
    switch["on"] = True
    u_held = ctrl.control([1.0, 2.0], t=1.0)
    good = gain_of(sdre_regulator(sdresys(
        lambda x, p: [[-1.0, 0.0], [1.0, 1.0]], lambda x, p: [[1.0], [0.0]],
        states=2, inputs=1), np.eye(2), [[1.0]]), 2)
    np.testing.assert_allclose(u_held, -good @ [1.0, 2.0], rtol=1e-12)
    records = ctrl.log.failures()
    assert len(records) == 1 and records[0]["action"] == "held"


def test_warn_policy_warns_and_continues():
    plant, switch = switching_plant()
    ctrl = sdre_regulator(plant, np.eye(2), [[1.0]], on_failure="warn")
    ctrl.control([1.0, 1.0])
    switch["on"] = True
    with pytest.warns(RuntimeWarning, match="not_stabilizable.*-> held"):
        ctrl.control([1.0, 3.0])
    assert ctrl.log.action.tolist() == ["solved", "held"]


def test_naive_rank_deficient_but_controllable_is_reported_controllable():
    # Widely spread time scales: the Krylov matrix spans many decades, so
    # numpy's matrix_rank drops directions that a PBH/staircase test keeps.
    lam = np.array([-1e-3, -1.0, -1e3, -1e6])
    A = np.diag(lam)
    B = np.ones((4, 1))
    ctrl = sdre_regulator(lti(A, B), np.eye(4), [[1.0]])
    ctrl.control(np.ones(4))
    rec = ctrl.log[0]
    assert rec["naive_rank"] < 4
    assert rec["controllable"] and rec["controllable_dim"] == 4


# --- bad input -------------------------------------------------------------------
@pytest.mark.parametrize("Q, R, error, match", [
    (np.eye(3), np.eye(1), sdrectl.SDREDimensionError,
     r"Q must be a \(2, 2\) array.*received shape \(3, 3\)"),
    (np.eye(2), np.eye(2), sdrectl.SDREDimensionError,
     r"R must be a \(1, 1\) array.*received shape \(2, 2\)"),
    ([[1.0, 0.5], [0.0, 1.0]], [[1.0]], sdrectl.SDREArgumentError,
     "Q.*symmetric"),
    ([[1.0, 0.0], [0.0, -1.0]], [[1.0]], sdrectl.SDREArgumentError,
     "Q.*positive semidefinite"),
    (np.eye(2), [[0.0]], sdrectl.SDREArgumentError, "R.*positive definite"),
])
def test_bad_weights(Q, R, error, match):
    with pytest.raises(error, match=match):
        sdre_regulator(double_integrator_with_gain(), Q, R)


def test_bad_state_in_simulation_is_named():
    ctrl = sdre_regulator(double_integrator_with_gain(), np.eye(2), [[1.0]])
    with pytest.raises(sdrectl.SDREArgumentError, match=r"finite; \['x1'\] are not"):
        ctrl.control([np.nan, 0.0])


def test_A_of_wrong_shape_is_named():
    plant = sdresys(lambda x, p: np.eye(3), lambda x, p: [[0.0], [1.0]],
                    states=2, inputs=1)
    ctrl = sdre_regulator(plant, np.eye(2), [[1.0]])
    with pytest.raises(sdrectl.SDREDimensionError,
                       match=r"A\(x\) must return an array of shape \(2, 2\)"):
        ctrl.control([1.0, 0.0])


@pytest.mark.parametrize("z, match", [
    ([1.0, 2.0], "reference z must have 1 entries; received 2"),
    (None, "needs the reference z"),
])
def test_reference_of_wrong_length(z, match):
    ctrl = sdre_tracker(double_integrator_with_gain(), [[1.0]], [[1.0]],
                        H=[[1.0, 0.0]])
    with pytest.raises(ct.ControlArgument if z is None else
                       ct.ControlDimension, match=match):
        ctrl.control([1.0, 0.0], z)


def test_block_inputs_of_wrong_length():
    ctrl = sdre_tracker(double_integrator_with_gain(), [[1.0]], [[1.0]],
                        H=[[1.0, 0.0]])
    with pytest.raises(sdrectl.SDREDimensionError,
                       match=r"expects 3 inputs \(2 states and 1 references\)"):
        ctrl.output(0, [], [1.0, 0.0])


@pytest.mark.parametrize("kwargs, match", [
    (dict(gain=3), r"unknown keyword argument\(s\) \['gain'\]"),
    (dict(on_failure="ignore"), "on_failure must be one of"),
    (dict(cache_size=0), "cache_size must be a positive int"),
    (dict(method="lapack"), "method must be one of"),
])
def test_bad_keywords(kwargs, match):
    with pytest.raises(sdrectl.SDREArgumentError, match=match):
        sdre_regulator(scalar_square(), [[1.0]], [[1.0]], **kwargs)


def test_model_must_be_sdresystem():
    with pytest.raises(sdrectl.SDREArgumentError, match="must be an sdrectl"):
        sdre_regulator(ct.rss(2, 1, 1), np.eye(2), [[1.0]])


def test_H_of_wrong_shape():
    with pytest.raises(sdrectl.SDREDimensionError, match=r"H must be a \(p, 2\)"):
        sdre_tracker(double_integrator_with_gain(), [[1.0]], [[1.0]],
                     H=[[1.0, 0.0, 0.0]])


def test_callable_weights():
    plant = scalar_square()
    ctrl = sdre_regulator(plant, Q=lambda x, p: [[1.0 + x[0] ** 2]],
                          R=lambda x, p: [[1.0]])
    x = 2.0
    q = 1.0 + x * x
    assert ctrl.control([x])[0] == pytest.approx(-(x + np.sqrt(x * x + q)) * x)
    bad = sdre_regulator(plant, Q=lambda x, p: [[-1.0]], R=[[1.0]])
    with pytest.raises(sdrectl.SDREArgumentError, match="positive semidefinite"):
        bad.control([1.0])


def test_str_mentions_kind_and_policy():
    text = str(sdre_tracker(double_integrator_with_gain(), [[1.0]], [[1.0]],
                            H=[[1.0, 0.0]], on_failure="hold"))
    assert "SDRE tracker" in text and "'hold'" in text


def test_first_interconnect_pass_at_undefined_zero_state_is_skipped():
    """A model undefined at x = 0 (like the robot at zero joint angles)."""
    def A(x, p):
        if abs(x[0]) < 1e-9:
            raise sdrectl.SDCDomainError("SDC divides by x[0] = 0")
        return [[-np.sin(x[0]) / x[0]]]

    plant = sdresys(A, lambda x, p: [[1.0]], states=["x"], inputs=["u"])
    ctrl = sdre_tracker(plant, [[10.0]], [[1.0]], dt=0.1)
    dplant = sdrectl.discretize(plant, 0.1)
    loop = ct.interconnect([dplant, ctrl], inputs=["z[0]"], outputs=["x", "u"])
    t = np.arange(0, 3, 0.1)
    resp = ct.input_output_response(loop, t, 2.0 * np.ones_like(t),
                                    initial_state=[1.0])
    assert np.all(np.isfinite(resp.outputs))
    assert ctrl.nskipped > 0 and ctrl.nsolves == len(t)
    assert np.all(ctrl.log.x[:, 0] != 0.0)      # no record of the zero pass
    with pytest.raises(sdrectl.SDCDomainError, match="divides by"):
        ctrl.control([0.0], [1.0])


def singular_model():
    def A(x, p):
        if abs(x[0] - 1.0) < 0.1:
            raise sdrectl.SingularConfigurationError(
                f"drive singularity near x = {x[0]}")
        return [[0.0, 1.0], [-1.0, 0.0]]
    return sdresys(A, lambda x, p: [[0.0], [1.0]], states=2, inputs=1)


@pytest.mark.parametrize("policy, action", [("hold", "held"),
                                            ("warn", "held")])
def test_model_failure_goes_through_policy(policy, action):
    ctrl = sdre_regulator(singular_model(), np.eye(2), [[1.0]],
                          on_failure=policy)
    u_good = ctrl.control([0.5, 0.0])
    with pytest.warns(RuntimeWarning) if policy == "warn" else \
            _no_warning():
        u_held = ctrl.control([1.0, 0.0], t=2.0)
    np.testing.assert_allclose(u_held, 2.0 * u_good, rtol=1e-12)
    rec = ctrl.log.failures()[0]
    assert rec["action"] == action
    assert rec["cause"] == "SingularConfigurationError" and rec["t"] == 2.0


def test_model_failure_raises_its_own_error_type():
    ctrl = sdre_regulator(singular_model(), np.eye(2), [[1.0]])
    with pytest.raises(sdrectl.SingularConfigurationError, match="near x = 1"):
        ctrl.control([1.0, 0.0])
    assert ctrl.log.action.tolist() == ["raised"]


def test_failed_pointwise_check_is_logged_with_the_action():
    # Q(x) vanishes at x = 1: the unstable mode is undetectable there, yet
    # the Riccati equation has a stabilizing solution, so the solve succeeds
    # and only the pointwise check fails.  (A one-state B(x) that merely
    # becomes small is no longer a failure: the PBH margins are normalised
    # for the units of the input, see sdrectl.diagnostics.)
    plant = sdresys(lambda x, p: [[1.0]], lambda x, p: [[1.0]],
                    states=["x"], inputs=["u"])
    ctrl = sdre_regulator(plant, lambda x, p: [[abs(x[0] - 1.0)]], [[1.0]],
                          on_failure="hold")
    ctrl.control([2.0])
    ctrl.control([1.0], t=1.0)
    assert ctrl.log.action.tolist()[0] == "solved"
    assert ctrl.log.action.tolist()[-1] == "held"
    assert not ctrl.log.ok[-1]


class _no_warning:
    def __enter__(self):
        import warnings
        self._ctx = warnings.catch_warnings()
        self._ctx.__enter__()
        warnings.simplefilter("error")

    def __exit__(self, *exc):
        return self._ctx.__exit__(*exc)


def test_frozen_gains_reproduce_the_block_output():
    A, B = random_stabilizable(4, 4, 2)
    H = np.random.default_rng(1).normal(size=(2, 4))
    plant = sdresys(lambda x, p: A + 0.1 * np.diag(np.cos(x)), lambda x, p: B,
                    states=4, inputs=2)
    ctrl = sdre_tracker(plant, np.diag([5.0, 2.0]), np.eye(2), H=H)
    x, z = np.array([0.3, -0.2, 0.5, 1.0]), np.array([1.0, -2.0])
    K, G = ctrl.frozen_gains(x)
    np.testing.assert_allclose(ctrl.control(x, z), -K @ x + G @ z,
                               rtol=1e-13, atol=1e-13)
    assert ctrl.nsolves == 1
    with pytest.raises(sdrectl.SDREDimensionError, match="4 finite numbers"):
        ctrl.frozen_gains([0.0, np.nan, 0.0, 0.0])


def test_model_error_survives_interconnect_parameter_merging():
    """ct.interconnect merges all subsystems' params and lets them override
    each subsystem's own; a model that shares parameter names with the plant
    must still be evaluated with its own values, and the plant with its."""
    def A(x, p):
        return [[-p["a"]]]

    plant = sdresys(A, lambda x, p: [[p["b"]]], params={"a": 1.0, "b": 1.0},
                    states=["x"], inputs=["u"], name="plant")
    model = sdresys(A, lambda x, p: [[p["b"]]], params={"a": 1.0, "b": 2.0},
                    states=["x"], inputs=["u"], name="model")
    ctrl = sdre_tracker(model, [[10.0]], [[1.0]], dt=0.1)
    loop = ct.interconnect([sdrectl.discretize(plant, 0.1), ctrl],
                           inputs=["z[0]"], outputs=["x", "u"])
    t = np.arange(0, 20, 0.1)
    resp = ct.input_output_response(loop, t, np.ones_like(t))
    x_ss, u_ss = resp.outputs[0, -1], resp.outputs[1, -1]
    # plant at rest: 0 = -a x + b_plant u with the plant's b = 1
    assert x_ss == pytest.approx(u_ss * 1.0 / 1.0, rel=1e-6)
    # the controller's law is the one designed on the model (b = 2)
    K, G = ctrl.frozen_gains([x_ss])
    assert u_ss == pytest.approx(-K[0, 0] * x_ss + G[0, 0], rel=1e-9)
    P = (-1.0 + np.sqrt(1.0 + 4.0 * 10.0)) / 4.0      # CARE with b = 2
    assert K[0, 0] == pytest.approx(2.0 * P, rel=1e-10)
    assert ctrl.params == {}
