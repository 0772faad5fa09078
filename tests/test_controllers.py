"""Tests of the SDRE regulator and tracker blocks (sdrectl.controllers)."""

import logging
import warnings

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
    loop = ct.interconnect([plant, ctrl], inputs=["r[0]", "r[1]"],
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
    # (not "r": python-control matches a name "r" to every signal r[i])
    refilter = ct.tf2ss(ct.tf([1.0], [0.5, 1.0]), inputs=["ref"],
                        outputs=["r[0]"], name="refilter")
    loop = ct.interconnect([plant, refilter, ctrl, disturbance, sat],
                           inputs=["ref", "d"], outputs=["q", "tau"])
    t = np.linspace(0, 8, 401)
    resp = ct.input_output_response(loop, t, [np.ones_like(t),
                                              0.1 * np.ones_like(t)])
    assert np.max(np.abs(resp.outputs[1])) <= 5.0 + 1e-12
    assert resp.outputs[0, -1] == pytest.approx(1.0, abs=0.05)
    log = ctrl.log
    # one record per output time, in order; every solve (stages too) in raw
    np.testing.assert_array_equal(log.t, t)
    assert len(log.raw) == ctrl.nsolves > t.size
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
    assert clsys.input_labels == ["r[0]"]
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


@pytest.mark.parametrize("sequence, solves", [
    # cache_size 2 for the outputs (keyed by inputs) and for the laws
    # (keyed by the state, used on an output miss only), least recently
    # used first out; repeated keys in a row take the last-output fast
    # path, which must not reorder the cache.  Counts as before it.
    ("aaaa", 1),
    ("aabba", 2),
    ("aabbacb", 3),           # c evicts b's output; b's law is still there
    ("abacb", 3),
    ("abbbcab", 5),
    ("abbacab", 3),
    ("abcabc", 6),
    ("aabbaaccba", 4),
    ("abaabcbc", 3),
])
def test_the_output_cache_is_least_recently_used(sequence, solves):
    ctrl = sdre_regulator(scalar_square(), [[1.0]], [[1.0]], cache_size=2,
                          diagnostics=False, warm_start=False)
    states = {"a": 1.0, "b": 2.0, "c": 3.0}
    out = {}
    for key in sequence:
        u = ctrl.control([states[key]])
        assert out.setdefault(key, u.tobytes()) == u.tobytes()
    assert ctrl.nsolves == solves
    assert ctrl.nevals == len(sequence)


def test_the_last_output_is_forgotten_with_the_cache():
    plant = sdresys(lambda x, p: [[p["a"]]], lambda x, p: [[1.0]],
                    params={"a": 1.0}, states=1, inputs=1)
    ctrl = sdre_regulator(plant, [[1.0]], [[1.0]])
    u1 = ctrl._output(0.0, np.zeros(0), np.array([1.0]), None)
    u2 = ctrl.control([1.0], params={"a": -1.0})      # same inputs
    assert u1[0] == pytest.approx(-(1 + np.sqrt(2)))
    assert u2[0] == pytest.approx(-(-1 + np.sqrt(2)))
    ctrl.reset()
    u3 = ctrl._out(0.0, np.zeros(0), np.array([1.0]))
    assert u3.tobytes() == u1.tobytes() and ctrl.nsolves == 1
    u3[0] = 7.0                                        # a fresh array
    assert ctrl._out(0.0, [], [1.0]).tobytes() == u1.tobytes()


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
                       match=r"expects 3 inputs \['r\[0\]', 'x1', 'x2'\]; received 2"):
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
    loop = ct.interconnect([dplant, ctrl], inputs=["r[0]"], outputs=["x", "u"])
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


def test_a_model_failure_is_not_reported_as_a_failed_check(caplog):
    """No check ran at a state whose A(x) could not be formed: the warning
    names the model's failure, and the record says 'not tested'."""
    ctrl = sdre_regulator(singular_model(), np.eye(2), [[1.0]],
                          on_failure="hold")
    ctrl.control([0.5, 0.0])
    with caplog.at_level("WARNING", logger="sdrectl"):
        ctrl.control([1.0, 0.0], t=2.0)
    warnings_ = [r.getMessage() for r in caplog.records
                 if r.levelname == "WARNING"]
    assert len(warnings_) == 1
    assert "SingularConfigurationError" in warnings_[0]
    assert "stabilizable" not in warnings_[0]
    failed = ctrl.log.raw[-1]
    assert failed["cause"] == "SingularConfigurationError"
    assert failed["action"] == "held"


def test_an_untested_record_says_so():
    from sdrectl.controllers import _unavailable_diagnostics
    assert _unavailable_diagnostics(False).failed_checks() == [
        "stabilizability not tested (no frozen pair)",
        "detectability not tested (no frozen pair)"]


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
                           inputs=["r[0]"], outputs=["x", "u"])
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


# === feedforward patterns, integral action, sampled data (issue 8) ===========
def lin2(B_scale=1.0):
    A = np.array([[0.0, 1.0], [-2.0, -0.5]])
    B = np.array([[0.0], [1.0]]) * B_scale
    return A, B


def ss_and_sdc(A, B, dt=0, name="lin"):
    names = dict(states=["x0", "x1"], inputs=["u"])
    sys = ct.ss(A, B, np.eye(2), 0, outputs=["x0", "x1"], dt=dt, name=name,
                **names)
    sdc = sdresys(lambda x, p: A, lambda x, p: B, dt=dt, name=name, **names)
    return sys, sdc


@pytest.mark.parametrize("options, ct_options", [
    (dict(feedfwd_pattern="trajgen"), dict(feedfwd_pattern="trajgen")),
    (dict(feedfwd_pattern="trajgen", integral_action=np.array([[1.0, 0.0]])),
     dict(feedfwd_pattern="trajgen", integral_action=np.array([[1.0, 0.0]]))),
    (dict(feedfwd_pattern="trajgen", xd_labels="xr[{i}]",
          ud_labels=["uff"]),
     dict(feedfwd_pattern="trajgen", xd_labels="xr[{i}]",
          ud_labels=["uff"])),
    (dict(feedfwd_pattern="refgain", H=[[1.0, 0.0]]),
     dict(feedfwd_pattern="refgain", feedfwd_gain=np.eye(1))),
    (dict(feedfwd_pattern="refgain", H=[[1.0, 0.0]], ref_labels=["w"]),
     dict(feedfwd_pattern="refgain", feedfwd_gain=np.eye(1),
          ref_labels=["w"])),
])
def test_signal_names_match_create_statefbk_iosystem(options, ct_options):
    sys, sdc = ss_and_sdc(*lin2())
    nint = 0 if "integral_action" not in options else 1
    Q = np.eye((1 if "H" in options else 2) + nint)
    K = np.ones((1, 2 + nint))
    ctrl_ct, cl_ct = ct.create_statefbk_iosystem(sys, K, **ct_options)
    ctrl, cl = sdrectl.create_sdre_iosystem(sdc, Q, 1.0, **options)
    assert ctrl.input_labels == ctrl_ct.input_labels
    assert ctrl.output_labels == ctrl_ct.output_labels
    assert ctrl.nstates == ctrl_ct.nstates
    assert cl.input_labels == cl_ct.input_labels
    assert cl.output_labels == cl_ct.output_labels


def test_trajgen_follows_a_feasible_trajectory_to_round_off():
    """Discrete LTI plant: x_d[k+1] = A x_d + B u_d is followed exactly."""
    A, B = lin2()
    _, plant = ss_and_sdc(*sdrectl.laws.zoh_pair(A, B, 0.05), dt=0.05)
    ctrl, cl = sdrectl.create_sdre_iosystem(plant, np.diag([10.0, 1.0]), 1.0,
                                            feedfwd_pattern="trajgen")
    k = np.arange(200)
    ud = np.sin(0.1 * k)[None, :]
    xd = np.zeros((2, k.size))
    xd[:, 0] = [0.3, -0.2]
    for i in range(k.size - 1):
        xd[:, i + 1] = plant.dynamics(0, xd[:, i], ud[:, i])
    resp = ct.input_output_response(cl, k * 0.05, np.vstack([xd, ud]),
                                    X0=xd[:, 0])
    assert np.max(np.abs(resp.states - xd)) < 1e-13
    np.testing.assert_allclose(resp.outputs[2], ud[0], rtol=0, atol=1e-13)


def pendulum_trajectory_block():
    """x_d = [sin t, cos t] and u_d = theta'' + sin theta + 0.1 omega."""
    def out(t, x, u, p):
        th, om = np.sin(t), np.cos(t)
        return [th, om, -np.sin(t) + np.sin(th) + 0.1 * om]
    return ct.nlsys(None, out, inputs=0, outputs=["xd[0]", "xd[1]", "ud[0]"],
                    name="trajgen")


def pendulum():
    return sdresys(lambda x, p: [[0, 1], [-np.sinc(x[0] / np.pi), -0.1]],
                   lambda x, p: [[0], [1]], states=["theta", "omega"],
                   inputs=["tau"], name="pend")


@pytest.mark.parametrize("freeze_at", ["x", "xd"])
def test_trajgen_nonlinear_error_stays_at_the_integrator_tolerance(freeze_at):
    plant = pendulum()
    ctrl = sdre_tracker(plant, np.diag([10.0, 1.0]), 1.0,
                        feedfwd_pattern="trajgen", freeze_at=freeze_at)
    loop = ct.interconnect([plant, ctrl, pendulum_trajectory_block()],
                           outputs=["theta", "omega"])
    t = np.linspace(0, 6, 121)
    resp = ct.input_output_response(
        loop, t, X0=[0.0, 1.0],
        solve_ivp_kwargs=dict(rtol=1e-11, atol=1e-12))
    err = resp.outputs - np.vstack([np.sin(t), np.cos(t)])
    assert np.max(np.abs(err)) < 1e-8
    # and without feedforward the same gain leaves a visible error
    refgain = sdre_tracker(plant, np.diag([10.0, 1.0]), 1.0, H=np.eye(2))
    ref = ct.nlsys(None, lambda t, x, u, p: [np.sin(t), np.cos(t)], inputs=0,
                   outputs=["r[0]", "r[1]"], name="ref")
    resp2 = ct.input_output_response(
        ct.interconnect([plant, refgain, ref], outputs=["theta"]), t,
        X0=[0.0, 1.0])
    assert np.max(np.abs(resp2.outputs - np.sin(t))) > 1e-2


def test_frozen_at_xd_depends_on_xd_only():
    plant = pendulum()
    ctrl = sdre_tracker(plant, np.diag([10.0, 1.0]), 1.0,
                        feedfwd_pattern="trajgen", freeze_at="xd")
    xd, ud = np.array([0.5, 0.0]), np.array([0.3])
    u1 = ctrl.control([0.6, 0.1], xd=xd, ud=ud)
    u2 = ctrl.control([0.9, -0.3], xd=xd, ud=ud)
    assert ctrl.nsolves == 1
    K, _ = ctrl.frozen_gains(xd)
    np.testing.assert_allclose(u1 - u2, -K @ ([0.6, 0.1] - np.array([0.9, -0.3])),
                               rtol=1e-12)


def disturbed_loop(ctrl, plant, d, inputs):
    dist = ct.summing_junction(inputs=["v", "d"], outputs=["u"], name="dist")
    return ct.interconnect([plant, ctrl, dist], inputs=inputs + ["d"],
                           outputs=["x0", "x1"])


def test_integral_action_removes_the_offset_refgain_keeps():
    """Constant input disturbance d on an LTI plant, constant reference r."""
    A, B = lin2()
    _, plant = ss_and_sdc(A, B)
    H, r, d = np.array([[1.0, 0.0]]), 0.7, -0.4
    plain = sdre_tracker(plant, 50.0, 1.0, H=H, outputs=["v"])
    pi = sdre_tracker(plant, np.diag([50.0, 200.0]), 1.0, H=H,
                      integral_action=H, outputs=["v"])
    t = np.linspace(0, 30, 301)
    final = []
    for ctrl in (plain, pi):
        loop = disturbed_loop(ctrl, plant, d, ["r[0]"])
        resp = ct.input_output_response(
            loop, t, [r * np.ones_like(t), d * np.ones_like(t)],
            solve_ivp_kwargs=dict(rtol=1e-10, atol=1e-12))
        final.append(r - resp.outputs[0, -1])
    # analytic offset of Eqs. (50)-(52): x_ss = (BK - A)^{-1} B (G r + d)
    K, G = plain.frozen_gains([0.1, 0.0])
    x_ss = np.linalg.solve(B @ K - A, B @ (G @ [r] + d))
    assert final[0] == pytest.approx(r - x_ss[0], rel=1e-6)
    assert abs(final[0]) > 0.02
    assert abs(final[1]) < 1e-6


def test_integral_action_removes_a_ten_percent_model_error():
    A, B = lin2()
    _, plant = ss_and_sdc(A, B)
    _, model = ss_and_sdc(A, 0.9 * B)          # 11 % input-gain error
    t = np.linspace(0, 30, 301)
    xd = np.vstack([0.5 * np.ones_like(t), np.zeros_like(t)])
    ud = 2.0 * 0.5 / 0.9 * np.ones((1, t.size))   # the model's holding input
    final = []
    for C in (None, np.array([[1.0, 0.0]])):
        Q = np.diag([10.0, 1.0]) if C is None else np.diag([10.0, 1.0, 200.0])
        ctrl = sdre_tracker(model, Q, 1.0, feedfwd_pattern="trajgen",
                            integral_action=C)
        loop = ct.interconnect([plant, ctrl], inputs=ctrl.input_labels[:3],
                               outputs=["x0"])
        resp = ct.input_output_response(
            loop, t, np.vstack([xd, ud]),
            solve_ivp_kwargs=dict(rtol=1e-10, atol=1e-12))
        final.append(0.5 - resp.outputs[0, -1])
    assert abs(final[0]) > 1e-2
    assert abs(final[1]) < 1e-6


def test_anti_windup_limits_the_overshoot_behind_a_saturation():
    A, B = lin2()
    _, plant = ss_and_sdc(A, B)
    H = np.array([[1.0, 0.0]])
    sat = ct.nlsys(None, lambda t, x, u, p: np.clip(u, -1.5, 1.5),
                   inputs=["v"], outputs=["u"], name="sat")
    t = np.linspace(0, 40, 801)
    overshoot = {}
    for limits in (None, (-1.5, 1.5)):
        ctrl = sdre_tracker(plant, np.diag([100.0, 2000.0]), 0.01, H=H,
                            integral_action=H, u_limits=limits,
                            outputs=["v"])
        loop = ct.interconnect([plant, ctrl, sat], inputs=["r[0]"],
                               outputs=["x0"])
        resp = ct.input_output_response(loop, t, 0.7 * np.ones_like(t))
        overshoot[limits is not None] = np.max(resp.outputs) - 0.7
        final = resp.outputs[-1]
    assert overshoot[False] > 0.3          # wound up: 0.48 above the step
    assert overshoot[True] < 1e-3 and abs(final - 0.7) < 1e-3


@pytest.mark.parametrize("dt", [0.05, 0.2])
def test_sampled_design_gain_equals_dlqr_of_c2d(dt):
    A, B = lin2()
    sys, plant = ss_and_sdc(A, B)
    Q = np.diag([10.0, 1.0])
    ctrl = sdre_regulator(plant, Q, 1.0, dt=dt, design="sampled")
    K, _, _ = ct.dlqr(ct.c2d(sys, dt), Q, 1.0)
    np.testing.assert_allclose(ctrl.frozen_gains([0.2, 0.1])[0], K,
                               rtol=1e-10, atol=1e-12)
    held = sdre_regulator(plant, Q, 1.0, dt=dt)     # the paper's design
    np.testing.assert_allclose(held.frozen_gains([0.2, 0.1])[0],
                               ct.lqr(sys, Q, 1.0)[0], rtol=1e-10)
    assert "CONTINUOUS Riccati" in str(held) and "ZOH" in str(ctrl)


def test_discrete_integrator_of_the_held_continuous_design_scales_with_dt():
    A, B = lin2()
    _, plant = ss_and_sdc(A, B)
    H = np.array([[1.0, 0.0]])
    ctrl = sdre_tracker(plant, np.diag([1.0, 1.0]), 1.0, H=H,
                        integral_action=H, dt=0.1)
    xi = ctrl.dynamics(0.0, [0.0], [0.5, 0.2, 0.0])   # r, x0, x1
    assert xi == pytest.approx([0.1 * (0.2 - 0.5)])
    sampled = sdre_tracker(plant, np.diag([1.0, 1.0]), 1.0, H=H,
                           integral_action=H, dt=0.1, design="sampled")
    assert sampled.dynamics(0.0, [0.0], [0.5, 0.2, 0.0]) == \
        pytest.approx([0.2 - 0.5])


@pytest.mark.parametrize("kwargs, error, match", [
    (dict(feedfwd_pattern="gainsched"), sdrectl.SDREArgumentError,
     "feedfwd_pattern must be one of"),
    (dict(feedfwd_pattern="trajgen", integral_action=np.ones((1, 3))),
     sdrectl.SDREDimensionError,
     r"integral_action must be a \(q, 2\) matrix.*function of the model's 2 "
     r"states; received shape \(1, 3\)"),
    (dict(feedfwd_pattern="trajgen", xd_labels=["a"]),
     sdrectl.SDREDimensionError, "xd_labels must name 2 signals"),
    (dict(feedfwd_pattern="trajgen", ud_labels=["a", "b"]),
     sdrectl.SDREDimensionError, "ud_labels must name 1 signal;"),
    (dict(feedfwd_pattern="trajgen", xd_labels="xd"),
     sdrectl.SDREArgumentError, "format string with"),
    (dict(feedfwd_pattern="trajgen", ref_labels=["r"]),
     sdrectl.SDREArgumentError, "ref_labels belongs to"),
    (dict(feedfwd_pattern="refgain", xd_labels="xd[{i}]"),
     sdrectl.SDREArgumentError, "belong to feedfwd_pattern='trajgen'"),
    (dict(feedfwd_pattern="refgain", freeze_at="xd"),
     sdrectl.SDREArgumentError, "freeze_at='xd' needs the desired state"),
    (dict(feedfwd_pattern="trajgen", freeze_at="z"),
     sdrectl.SDREArgumentError, "freeze_at must be one of"),
    (dict(design="zoh"), sdrectl.SDREArgumentError, "design must be one of"),
    (dict(design="sampled"), sdrectl.SDREArgumentError,
     "design='sampled'.*give dt > 0"),
    (dict(feedfwd_pattern="trajgen", integral_action=[[1.0, 0.0]],
          u_limits=(1.0, -1.0)), sdrectl.SDREArgumentError,
     "u_limits must have lower < upper"),
    (dict(dt=-0.1), sdrectl.SDREArgumentError, "dt must be 0 or a positive"),
    (dict(feedfwd_pattern="trajgen", u_limits=([-1.0, -1.0], [1.0, 1.0])),
     sdrectl.SDREDimensionError,
     r"the lower u_limits must be a scalar or 1 numbers \(one per input\); "
     r"received shape \(2,\)"),
    (dict(feedfwd_pattern="trajgen", u_limits=(-1.0, "big")),
     sdrectl.SDREArgumentError, "the upper u_limits must be numbers; "
     "received 'big'"),
    (dict(feedfwd_pattern="refgain", ref_labels=["r", "s"]),
     sdrectl.SDREDimensionError,
     r"ref_labels \(alias reference_names\) must name 1 signal; received 2: "
     r"\['r', 's'\]"),
])
def test_bad_pattern_options(kwargs, error, match):
    Q = np.eye(2) if kwargs.get("feedfwd_pattern") == "trajgen" else 1.0
    if kwargs.get("feedfwd_pattern") == "refgain":
        kwargs.setdefault("H", [[1.0, 0.0]])
    if "integral_action" in kwargs and np.shape(kwargs["integral_action"])[1] == 2:
        Q = np.eye(3)
    with pytest.raises(error, match=match):
        sdre_tracker(ss_and_sdc(*lin2())[1], Q, 1.0, **kwargs)


@pytest.mark.parametrize("kwargs, error, match", [
    # several bad arguments: the first checked one is named
    (dict(feedfwd_pattern="trajgen", design="zoh", on_failure="x"),
     sdrectl.SDREArgumentError, "design must be one of"),
    (dict(feedfwd_pattern="trajgen", method="lu", cache_size=0),
     sdrectl.SDREArgumentError, "method must be one of"),
    (dict(feedfwd_pattern="trajgen", cache_size=0, diagnostics="x"),
     sdrectl.SDREArgumentError, "cache_size must be a positive int"),
    (dict(feedfwd_pattern="trajgen", on_failure="x", dt=-1.0),
     sdrectl.SDREArgumentError, "on_failure must be one of"),
    (dict(feedfwd_pattern="trajgen", dt=-1.0, integral_action=np.ones((1, 3))),
     sdrectl.SDREArgumentError, "dt must be 0 or a positive"),
    (dict(feedfwd_pattern="trajgen", integral_action=np.ones((1, 3)),
          H=np.ones((1, 3))), sdrectl.SDREDimensionError,
     "integral_action must be a"),
    (dict(feedfwd_pattern="trajgen", H=np.ones((1, 3)), u_limits=3),
     sdrectl.SDREDimensionError, r"H must be a \(p, 2\) array"),
    (dict(feedfwd_pattern="trajgen", u_limits=3, xd_labels=["a"]),
     sdrectl.SDREArgumentError, "u_limits must be a pair"),
    (dict(feedfwd_pattern="trajgen", xd_labels=["a"], outputs=["a", "b"]),
     sdrectl.SDREDimensionError, "xd_labels must name 2 signals"),
    (dict(feedfwd_pattern="trajgen", outputs=["a", "b"]),
     sdrectl.SDREDimensionError, "outputs must name the model's 1 inputs"),
])
def test_the_first_bad_argument_is_named(kwargs, error, match):
    with pytest.raises(error, match=match):
        sdre_tracker(ss_and_sdc(*lin2())[1], np.eye(2), 1.0, **kwargs)


def test_a_wrong_q_with_integral_action_says_where_its_size_comes_from():
    with pytest.raises(sdrectl.SDREDimensionError,
                       match=r"Q must be a \(3, 3\) array or a callable "
                             r"Q\(x, params\) \(size p \+ q = 2 \+ 1: the "
                             r"weight of \[H x; x_I\], with 2 weighted "
                             r"outputs and 1 integrators\); received shape "
                             r"\(2, 2\)"):
        sdre_tracker(ss_and_sdc(*lin2())[1], np.eye(2), 1.0,
                     feedfwd_pattern="trajgen", integral_action=[[1.0, 0.0]])


def test_a_bad_callable_weight_value_is_not_offered_a_callable():
    ctrl = sdre_tracker(ss_and_sdc(*lin2())[1], lambda x, p: np.eye(3), 1.0,
                        feedfwd_pattern="trajgen")
    with pytest.raises(sdrectl.SDREDimensionError) as info:
        ctrl.control([0.1, 0.2], xd=[0.0, 0.0], ud=[0.0])
    message = str(info.value)
    assert "Q(x) must be a (2, 2) array; received shape (3, 3)" in message
    assert "callable" not in message


def test_controller_setup_does_not_import_controllers():
    import ast
    import sdrectl._controller_setup as setup
    with open(setup.__file__, encoding="utf-8") as f:
        tree = ast.parse(f.read())
    imported = {node.module for node in ast.walk(tree)
                if isinstance(node, ast.ImportFrom) and node.module}
    imported |= {alias.name for node in ast.walk(tree)
                 if isinstance(node, (ast.Import, ast.ImportFrom))
                 for alias in node.names}
    assert not {"controllers", "sdrectl.controllers"} & imported


def test_wrong_size_Q_with_integral_action_names_the_augmented_size():
    with pytest.raises(sdrectl.SDREDimensionError,
                       match=r"Q must be a \(3, 3\) array"):
        sdre_tracker(ss_and_sdc(*lin2())[1], np.eye(2), 1.0,
                     feedfwd_pattern="trajgen",
                     integral_action=np.array([[1.0, 0.0]]))


def test_refgain_integrators_at_most_one_per_reference():
    with pytest.raises(sdrectl.SDREDimensionError,
                       match="at most 1 rows"):
        sdre_tracker(ss_and_sdc(*lin2())[1], np.eye(3), 1.0, H=[[1.0, 0.0]],
                     integral_action=np.eye(2))


@pytest.mark.parametrize("call, match", [
    (lambda c: c.control([0.1, 0.0]), "needs the desired state xd"),
    (lambda c: c.control([0.1, 0.0], xd=[0, 0], ud=[0, 0]),
     "the desired input ud must have 1 entries; received 2"),
    (lambda c: c.control([0.1, 0.0], [1.0], xd=[0, 0], ud=[0]),
     "the trajgen pattern takes no reference z"),
])
def test_trajgen_control_call_errors(call, match):
    ctrl = sdre_tracker(ss_and_sdc(*lin2())[1], np.eye(2), 1.0,
                        feedfwd_pattern="trajgen")
    with pytest.raises((sdrectl.SDREArgumentError,
                        sdrectl.SDREDimensionError), match=match):
        call(ctrl)


# === python-control citizenship (issue 11) ===================================
def test_default_H_from_a_list_returning_C():
    plant = sdresys(lambda x, p: [[0, 1], [-1, 0]], lambda x, p: [[0], [1]],
                    C=lambda x, p: [[1.0, 0.0]], states=["q", "dq"],
                    inputs=["u"], outputs=["y"])
    ctrl = sdre_tracker(plant, 10.0, 1.0)
    assert np.isfinite(ctrl.control([0.1, 0.0], [0.5])).all()


def test_loop_refuses_a_plant_that_does_not_output_its_states():
    plant = sdresys(lambda x, p: [[0, 1], [-1, 0]], lambda x, p: [[0], [1]],
                    C=lambda x, p: [[1.0, 0.0]], states=["q", "dq"],
                    inputs=["u"], outputs=["y"])
    with pytest.raises(ct.ControlArgument,
                       match="system output must include the full state"):
        sdrectl.create_sdre_iosystem(plant, 10.0, 1.0, H=[[1.0, 0.0]])


def test_scalar_weights_for_one_dimensional_problems():
    ctrl = sdre_tracker(pendulum(), Q=100.0, R=1.0, H=[[1.0, 0.0]])
    assert ctrl.control([0.1, 0.0], [0.5]).shape == (1,)
    with pytest.raises(sdrectl.SDREDimensionError,
                       match=r"a scalar Q needs a problem of size 1; here Q "
                             r"must be \(2, 2\)"):
        sdre_regulator(pendulum(), 100.0, 1.0)


def test_discretized_model_is_refused_with_what_to_use_instead():
    d = sdrectl.discretize(pendulum(), 0.01)
    with pytest.raises(sdrectl.SDREArgumentError,
                       match=r"discretized system.*model.continuous.*"
                             r"design='sampled'"):
        sdre_regulator(d, np.eye(2), 1.0, dt=0.01)


def test_print_shows_weights_pattern_design_and_method():
    ctrl = sdre_tracker(pendulum(), Q=np.diag([100.0, 5.0]), R=1.0,
                        H=[[1.0, 0.0]], integral_action=[[1.0, 0.0]],
                        dt=0.01, design="sampled")
    text = str(ctrl)
    for piece in ("feedfwd_pattern='refgain'", "Q: 2x2 [[100.,   0.],",
                  "R: 1x1 [[1.]]", "H: 1x2 [[1., 0.]]",
                  "integral action: 1x2", "ZOH-discretized",
                  "Riccati method: 'auto'"):
        assert piece in text, piece


# === robustness of the controller side (issue 13) ============================
def test_output_is_a_fresh_array():
    reg = sdre_regulator(pendulum(), np.eye(2), 1.0)
    u = reg.output(0.0, [], [0.3, -0.2])
    u[0] = 999.0
    assert reg.output(0.0, [], [0.3, -0.2])[0] != 999.0
    v = reg.control([0.3, -0.2])
    v[0] = 999.0
    assert reg.control([0.3, -0.2])[0] != 999.0


# numpy warns as the overflow happens; the test is about what follows it
@pytest.mark.filterwarnings("ignore:overflow encountered:RuntimeWarning",
                            "ignore:invalid value encountered:RuntimeWarning")
@pytest.mark.parametrize("policy", ["raise", "hold"])
def test_non_finite_control_goes_through_the_policy(policy):
    plant = sdresys(lambda x, p: [[-1.0]], lambda x, p: [[1.0]],
                    states=["x"], inputs=["u"])
    trk = sdre_tracker(plant, 100.0, 1.0, H=[[1.0]], on_failure=policy)
    trk.control([0.3], [0.1])
    assert trk.frozen_gains([1e308])[1][0, 0] > 2     # G r overflows
    with pytest.raises(sdrectl.SDREArgumentError, match="non-finite"):
        trk.control([1e308], [1e308])
    assert trk.log.raw.action.tolist()[-1] == "raised"
    assert trk.log.raw.cause.tolist()[-1] == "non_finite_output"


def test_weight_turning_indefinite_mid_run_is_held_and_names_R():
    plant = pendulum()

    def R(x, p):
        return [[1.0 if x[0] < 1.0 else -1.0]]

    ctrl = sdre_regulator(plant, np.eye(2), R, on_failure="hold")
    u_good = ctrl.control([0.5, 0.0])
    u_held = ctrl.control([1.5, 0.0], t=1.0)
    K, _ = ctrl.frozen_gains([0.5, 0.0])
    np.testing.assert_allclose(u_held, -K @ [1.5, 0.0])
    last = ctrl.log.raw[-1]
    assert last["action"] == "held" and last["cause"] == "weights"
    strict = sdre_regulator(plant, np.eye(2), R)
    with pytest.raises(sdrectl.SDREArgumentError,
                       match=r"at x=\[1.5, 0.0\].*R\(x\)"):
        strict.control([1.5, 0.0])
    assert np.isfinite(u_good).all()


def test_controllers_pickle_and_give_identical_outputs():
    import pickle
    plant = ss_and_sdc(*lin2(), name="lin")[1]
    plant = sdresys(_lin_A, _lin_B, states=["x0", "x1"], inputs=["u"],
                    name="lin")
    ctrl = sdre_tracker(plant, np.diag([10.0, 1.0, 5.0]), 1.0,
                        feedfwd_pattern="trajgen",
                        integral_action=np.array([[1.0, 0.0]]))
    u = ctrl.control([0.3, 0.1], xd=[0.2, 0.0], ud=[0.4], xi=[0.1])
    clone = pickle.loads(pickle.dumps(ctrl))
    assert clone.control([0.3, 0.1], xd=[0.2, 0.0], ud=[0.4],
                         xi=[0.1]).tobytes() == u.tobytes()
    assert clone.nsolves == ctrl.nsolves


@pytest.mark.parametrize("pattern, kwargs, call", [
    ("regulator", {}, dict()),
    ("refgain", dict(H=[[1.0, 0.0]]), dict(z=[0.5])),
    ("trajgen", {}, dict(xd=[0.2, 0.0], ud=[0.4])),
    ("trajgen", dict(freeze_at="xd"), dict(xd=[0.2, 0.0], ud=[0.4])),
])
def test_a_pickle_without_the_freezing_slice_still_loads(pattern, kwargs, call):
    # states pickled before the block kept _freeze_slice get it recomputed
    plant = sdresys(_lin_A, _lin_B, states=["x0", "x1"], inputs=["u"],
                    name="lin")
    Q = 1.0 if pattern == "refgain" else np.eye(2)
    if pattern == "regulator":
        ctrl = sdre_regulator(plant, Q, 1.0)
    else:
        ctrl = sdre_tracker(plant, Q, 1.0, feedfwd_pattern=pattern, **kwargs)
    state = ctrl.__getstate__()
    del state["_freeze_slice"]
    clone = sdrectl.SDREController.__new__(sdrectl.SDREController)
    clone.__setstate__(state)
    assert clone._freeze_slice == ctrl._freeze_slice
    u = ctrl.control([0.3, 0.1], **call)
    assert clone.control([0.3, 0.1], **call).tobytes() == u.tobytes()


def _lin_A(x, p):
    return np.array([[0.0, 1.0], [-2.0, -0.5]])


def _lin_B(x, p):
    return np.array([[0.0], [1.0]])


@pytest.mark.parametrize("warm_start", [False, True])
def test_one_block_shared_by_threads(warm_start):
    import threading
    ctrl = sdre_regulator(pendulum(), np.eye(2), 1.0, warm_start=warm_start)
    states = [np.array([0.01 * k, 0.0]) for k in range(1, 60)]
    expected = [sdre_regulator(pendulum(), np.eye(2), 1.0,
                               warm_start=warm_start).control(x)
                for x in states]
    errors = []

    def same(u, v):
        # cold: a function of the inputs, bit for bit.  Warm: a state
        # evicted from the cache is solved again from another thread's
        # warm start, which changes it at rounding level only
        if not warm_start:
            return u.tobytes() == v.tobytes()
        return np.allclose(u, v, rtol=1e-9, atol=0)

    def work():
        try:
            for x, u in zip(states, expected):
                assert same(ctrl.control(x), u)
        except Exception as exc:      # pragma: no cover - reported below
            errors.append(exc)

    threads = [threading.Thread(target=work) for _ in range(4)]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    assert not errors


def test_warm_started_solves_agree_with_cold_ones_and_count_fallbacks():
    import pickle
    plant = pendulum()
    cold = sdre_regulator(plant, np.eye(2), 1.0)
    warm = sdre_regulator(plant, np.eye(2), 1.0, warm_start=True)
    for k in range(1, 30):
        x = [0.05 * k, -0.02 * k]
        np.testing.assert_allclose(warm.control(x), cold.control(x),
                                   rtol=1e-8)
    methods = set(warm.log.raw.method.tolist())
    assert any("newton" in m for m in methods), methods
    assert warm.log.summary()["fallbacks"] == int(
        np.sum(warm.log.raw.fallback))
    lin = sdresys(_lin_A, _lin_B, states=["x0", "x1"], inputs=["u"])
    warm_lin = sdre_regulator(lin, np.eye(2), 1.0, warm_start=True)
    u = warm_lin.control([0.3, 0.1])
    clone = pickle.loads(pickle.dumps(warm_lin))   # the lock is recreated
    np.testing.assert_allclose(clone.control([0.3, 0.1]), u, rtol=1e-12)


@pytest.mark.parametrize("kwargs, compiled, expected", [
    ({}, True, True),
    ({}, False, False),                       # numpy Newton: not worth it
    ({"method": "slicot"}, True, False),      # the user chose the solver
    ({"design": "sampled", "dt": 0.1}, True, False),
    ({"warm_start": False}, True, False),
    ({"warm_start": True}, False, True),
])
def test_warm_start_default(monkeypatch, kwargs, compiled, expected):
    from sdrectl import riccati
    from sdrectl._linalg import HAVE_NUMBA
    if compiled and not HAVE_NUMBA and "warm_start" not in kwargs:
        expected = False
    monkeypatch.setattr(riccati, "COMPILED", compiled)
    ctrl = sdre_regulator(pendulum(), np.eye(2), 1.0, **kwargs)
    assert ctrl.warm_start is expected
    for k in range(1, 4):
        ctrl.control([0.1 * k, 0.0])
    methods = ctrl.log.raw.method.tolist()
    if expected:
        assert methods[0] == "slicot" and set(methods[1:]) == {"newton"}
    else:
        assert "newton" not in methods


def test_warm_start_false_is_a_function_of_the_inputs():
    states = [[0.3, 0.1], [0.1, 0.0], [0.5, -0.2]]
    one = sdre_regulator(pendulum(), np.eye(2), 1.0, warm_start=False)
    other = sdre_regulator(pendulum(), np.eye(2), 1.0, warm_start=False)
    a = [one.control(x).tobytes() for x in states]
    b = [other.control(x).tobytes() for x in states[::-1]][::-1]
    assert a == b


def test_a_warm_start_fallback_is_logged_not_silent(monkeypatch):
    from sdrectl import riccati
    if not (riccati.HAVE_NUMBA and riccati.COMPILED):
        pytest.skip("the compiled warm step is off (no numba, or "
                    "SDRECTL_COMPILED=0): there is no kernel to make fail")
    from sdrectl import _numba_kernels as nk
    ctrl = sdre_regulator(pendulum(), np.eye(2), 1.0, warm_start=True)
    ctrl.control([0.2, 0.0])
    ctrl.control([0.25, 0.0])
    real = nk.warm_care_step

    def failing(*args):
        out = list(real(*args))
        out[0] = nk.NOT_STABILIZING
        return tuple(out)
    monkeypatch.setattr(nk, "warm_care_step", failing)
    u = ctrl.control([0.3, 0.0])
    np.testing.assert_allclose(
        u, sdre_regulator(pendulum(), np.eye(2), 1.0,
                          warm_start=False).control([0.3, 0.0]), rtol=1e-10)
    raw = ctrl.log.raw
    assert raw.method.tolist() == ["slicot", "newton", "slicot"]
    assert raw.fallback.tolist() == [False, False, True]
    assert ctrl.log.summary()["fallbacks"] == 1
    assert ctrl._warm.fallbacks == 1


@pytest.mark.parametrize("every, full_at", [
    (0, []),
    (1, [0, 1, 2, 3, 4, 5, 6]),
    (3, [0, 3, 6]),
    (10, [0]),
])
def test_a_lean_run_samples_the_full_checks_every_n_solves(every, full_at):
    from sdrectl import config
    states = [[0.1 * (k + 1), 0.0] for k in range(7)]
    with config.defaults({"diagnostics.full_every": every}):
        ctrl = sdre_regulator(pendulum(), np.eye(2), 1.0)
        for x in states + states[:2]:          # the repeats are cache hits
            ctrl.control(x)
    log = ctrl.log.raw                          # one record per solve
    assert ctrl.nsolves == len(log) == 7
    full = [i for i, level in enumerate(log.level) if level == "full"]
    assert full == full_at
    for i in range(7):
        assert (log.naive_rank[i] >= 0) == (i in full_at)
        assert (log.pbh_controllability_margin[i] > 0) == (i in full_at)
    assert ctrl.log.summary()["all_stabilizable"] is True


@pytest.mark.parametrize("diagnostics", ["full", False])
def test_the_full_check_sample_leaves_other_levels_alone(diagnostics):
    from sdrectl import config
    with config.defaults({"diagnostics.full_every": 2}):
        ctrl = sdre_regulator(pendulum(), np.eye(2), 1.0,
                              diagnostics=diagnostics)
        for k in range(4):
            ctrl.control([0.1 * (k + 1), 0.0])
    assert list(ctrl.log.raw.level) == (["full"] * 4 if diagnostics else [])


@pytest.mark.parametrize("pattern, C", [("trajgen", [[1.0, 0.0]]),
                                        ("refgain", [[1.0, 0.0]]),
                                        ("trajgen", np.eye(2))])
def test_the_integrators_are_named_apart_from_the_plant_states(pattern, C):
    q = np.shape(C)[0]
    p = 2 if pattern == "trajgen" else 1
    kwargs = {"H": [[1.0, 0.0]]} if pattern == "refgain" else {}
    ctrl = sdre_tracker(ss_and_sdc(*lin2())[1], np.eye(p + q), 1.0,
                        feedfwd_pattern=pattern, integral_action=C, **kwargs)
    assert ctrl.state_labels == [f"xI[{i}]" for i in range(q)]


@pytest.mark.parametrize("factory, options", [
    (sdrectl.sdre_regulator, sdrectl.controllers._COMMON),
    (sdre_tracker, sdrectl.controllers._TRACKER),
])
def test_the_factories_signatures_list_their_options(factory, options):
    import inspect
    shown = inspect.signature(factory).parameters
    init = inspect.signature(sdrectl.SDREController.__init__).parameters
    assert options <= set(shown)
    for name in options:
        assert shown[name].kind is inspect.Parameter.KEYWORD_ONLY
        assert shown[name].default == init[name].default
    assert not any(p.kind is inspect.Parameter.VAR_KEYWORD
                   for p in shown.values())
    with pytest.raises(sdrectl.SDREArgumentError,
                       match=r"unknown keyword argument\(s\) \['gain'\]"):
        factory(ss_and_sdc(*lin2())[1], np.eye(2), 1.0, gain=2.0)


# === issue 19: python-control's contracts, and settings never ignored ========
@pytest.mark.parametrize("kwargs, match", [
    (dict(feedfwd_pattern="trajgen", integral_action="bad argument"),
     r"integral_action must be a \(q, 2\) matrix of real numbers; received "
     r"'bad argument' \(str: could not convert"),
    (dict(feedfwd_pattern="trajgen", integral_action=object()),
     r"integral_action must be a \(q, 2\) matrix of real numbers; received "
     r"<object object"),
    (dict(feedfwd_pattern="trajgen", integral_action=[[np.nan, 0.0]]),
     r"integral_action must be finite; received \[\[nan, 0.0\]\]"),
    (dict(H="bad"), r"H must be a \(p, 2\) array of real numbers or a "
                    r"callable H\(x, params\); received 'bad'"),
    (dict(H=[[np.nan, 0.0]]), r"H must be finite; received \[\[nan, 0.0\]\]"),
    (dict(diagnostics=1), r"diagnostics must be True, False, 'lean' or "
                          r"'full'; received 1 \(int\)"),
    (dict(diagnostics=0), r"diagnostics must be .*received 0 \(int\)"),
    (dict(rtol="abc"), "rtol must be a finite positive number; received "
                       "'abc'"),
    (dict(rtol=None), "rtol must be a finite positive number; received None"),
    (dict(rtol=np.nan), "rtol must be a finite positive number; received "
                        "nan"),
    (dict(rtol=-1e-8), "rtol must be a finite positive number"),
    (dict(params="abc"), r"params must be a dict of parameter values or "
                         r"None; received 'abc' \(str\)"),
    (dict(name=123), r"name must be a str or None; received 123 \(int\)"),
    (dict(dt=True), r"dt must be 0 or a sample time in seconds \(True only "
                    r"on a model with dt=True\); received True"),
])
def test_bad_constructor_arguments_are_named_at_construction(kwargs, match):
    """Each raised a raw numpy/Python error, or only at the first solve
    with a message about another argument ('level', 'Q')."""
    kwargs.setdefault("feedfwd_pattern", "refgain")
    Q = 1.0 if kwargs["feedfwd_pattern"] == "refgain" else np.eye(3)
    if kwargs["feedfwd_pattern"] == "refgain":
        kwargs.setdefault("H", [[1.0, 0.0]])
    with pytest.raises(sdrectl.SDREArgumentError, match=match) as info:
        sdre_tracker(ss_and_sdc(*lin2())[1], Q, 1.0, **kwargs)
    assert isinstance(info.value, ct.ControlArgument)


def test_a_discrete_model_with_unspecified_sample_time_keeps_dt_true():
    A, B = lin2()
    _, model = ss_and_sdc(*sdrectl.laws.zoh_pair(A, B, 0.1), dt=True)
    for ctrl in (sdre_regulator(model, np.eye(2), 1.0),
                 sdre_regulator(model, np.eye(2), 1.0, dt=True)):
        assert ctrl.dt is True
    _, plant = ss_and_sdc(*sdrectl.laws.zoh_pair(A, B, 0.5), dt=0.5)
    assert ct.interconnect([plant, ctrl], outputs=["x0"]).dt == 0.5


def test_a_plant_with_an_output_map_warns_like_python_control():
    A, B = lin2()
    plant = sdresys(lambda x, p: A, lambda x, p: B,
                    C=lambda x, p: 2 * np.eye(2), states=["x0", "x1"],
                    inputs=["u"], outputs=["x0", "x1"])
    with pytest.warns(UserWarning, match="cannot verify system output is "
                      "system state"):
        sdrectl.create_sdre_iosystem(plant, np.eye(2), 1.0)


@pytest.mark.parametrize("model_names, match", [
    (dict(states=["e0", "e1"], inputs=["u"]),
     r"model must name its states and inputs like the plant's.*expected "
     r"states \['x0', 'x1'\] and inputs \['u'\], received model 'lin' with "
     r"states \['e0', 'e1'\]"),
    (dict(states=["x0", "x1"], inputs=["tau"]),
     r"model must name .*inputs \['tau'\]"),
])
def test_a_model_named_unlike_the_plant_is_refused(model_names, match):
    """It built an open loop: u = 0, with only an 'Unused input' warning."""
    A, B = lin2()
    _, plant = ss_and_sdc(A, B)
    model = sdresys(lambda x, p: A, lambda x, p: B, name="lin",
                    **model_names)
    with pytest.raises(sdrectl.SDREArgumentError, match=match):
        sdrectl.create_sdre_iosystem(plant, np.eye(2), 1.0, model=model)


@pytest.mark.parametrize("labels", [
    dict(xd_labels=["x0", "x1"]), dict(xd_labels=["x1", "a"]),
    dict(ud_labels=["u"]),
])
def test_reference_inputs_named_like_plant_signals_are_refused(labels):
    with pytest.raises(sdrectl.SDREArgumentError,
                       match=r"the controller's reference inputs \[.*\] are "
                             r"named like signals of the plant 'lin'"):
        sdrectl.create_sdre_iosystem(ss_and_sdc(*lin2())[1], np.eye(2), 1.0,
                                     feedfwd_pattern="trajgen", **labels)


@pytest.mark.parametrize("kwargs, match", [
    (dict(integrator="nosuch", dt=0.1),
     r"integrator must be one of \['euler', 'heun', 'rk4'\]; received "
     r"'nosuch'"),
    (dict(substeps=0, dt=0.1), "substeps must be a positive int; received 0"),
    (dict(control_indices=["v"]),
     r"control_indices must name or number entries of \['u'\]; 'v' is "
     r"neither"),
    (dict(control_indices=[0, 0]),
     r"control_indices must select distinct entries"),
    (dict(control_indices=2),
     r"control_indices must select between 1 and 1 of \['u'\]"),
    (dict(control_indices=0.5),
     r"control_indices must be an int, a slice or a list"),
    (dict(state_indices=[0]),
     r"state_indices selects 1 of the plant's 2 states.*give model= an "
     r"SDRESystem of the states \['x0'\]"),
])
def test_bad_loop_options_are_named(kwargs, match):
    with pytest.raises(sdrectl.SDREArgumentError, match=match):
        sdrectl.create_sdre_iosystem(ss_and_sdc(*lin2())[1], np.eye(2), 1.0,
                                     **kwargs)


def test_state_indices_select_the_states_of_a_reduced_model():
    """A plant with an extra (e.g. sensor) state; the model has the rest."""
    A, B = lin2()
    A3 = np.block([[A, np.zeros((2, 1))], [np.array([[1.0, 0.0, -5.0]])]])
    B3 = np.vstack([B, [[0.0]]])
    plant = sdresys(lambda x, p: A3, lambda x, p: B3,
                    states=["x0", "x1", "s"], inputs=["u"])
    _, model = ss_and_sdc(A, B)
    ctrl, cl = sdrectl.create_sdre_iosystem(plant, np.eye(2), 1.0,
                                            model=model,
                                            state_indices=["x0", "x1"])
    assert ctrl.input_labels == ["x0", "x1"] and cl.nstates == 3
    K = ct.lqr(A, B, np.eye(2), 1.0)[0]
    np.testing.assert_allclose(cl.dynamics(0, [1.0, 0.5, 0.0], []),
                               A3 @ [1.0, 0.5, 0.0]
                               - B3 @ K @ [1.0, 0.5], rtol=1e-12)


@pytest.mark.parametrize("factory", ["regulator", "trajgen", "integral"])
def test_u_limits_saturate_the_output(factory):
    """u_limits without integral action were accepted and ignored."""
    A, B = lin2()
    _, plant = ss_and_sdc(A, B)
    limits = (-0.01, 0.02)
    if factory == "regulator":
        ctrl = sdre_regulator(plant, np.eye(2), 1e-4, u_limits=limits)
        loop = ct.interconnect([plant, ctrl], outputs=["x0", "x1", "u"])
        resp = ct.input_output_response(loop, np.linspace(0, 5, 51),
                                        X0=[1.0, 0.0])
    else:
        C = [[1.0, 0.0]] if factory == "integral" else None
        ctrl = sdre_tracker(plant, np.eye(2 if C is None else 3), 1e-4,
                            feedfwd_pattern="trajgen", integral_action=C,
                            u_limits=limits)
        loop = ct.interconnect([plant, ctrl], inputs=["xd[0]", "xd[1]",
                                                      "ud[0]"],
                               outputs=["x0", "x1", "u"])
        t = np.linspace(0, 5, 51)
        resp = ct.input_output_response(loop, t, [np.ones_like(t), 0 * t,
                                                  0 * t], X0=[0.0, 0.0])
    u = resp.outputs[2]
    assert u.min() == limits[0] or u.max() == limits[1]  # it saturated
    assert limits[0] <= u.min() and u.max() <= limits[1]
    assert ctrl.control([-5.0, 0.0], **(
        {} if factory == "regulator" else dict(xd=[0, 0], ud=[0])))[0] \
        == limits[1]
    assert "output saturated at u_limits [-0.01], [0.02]" in str(ctrl)


@pytest.mark.parametrize("scale, warns", [(1.0, False), (2.0, True)])
def test_a_state_space_plant_warns_only_if_its_c_is_not_the_identity(
        scale, warns):
    A, B = lin2()
    sys, model = ss_and_sdc(A, B)
    plant = ct.ss(A, B, scale * np.eye(2), 0, states=["x0", "x1"],
                  inputs=["u"], outputs=["x0", "x1"])
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        sdrectl.create_sdre_iosystem(plant, np.eye(2), 1.0, model=model)
    assert [str(w.message).startswith("cannot verify system output")
            for w in caught] == ([True] if warns else [])
