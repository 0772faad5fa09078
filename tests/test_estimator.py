"""Tests of the state-dependent estimator block (sdrectl.estimator)."""

import pickle

import numpy as np
import pytest
import control as ct

import sdrectl
from sdrectl import sdre_estimator, sdresys


# --- plants used below --------------------------------------------------------
def lti_pair(seed=0, n=3, m=1, p=2):
    """A random stable LTI plant whose (C, A) is observable (stable, so
    that two simulations that differ by rounding stay 1e-10 apart)."""
    rng = np.random.default_rng(seed)
    while True:
        A = rng.normal(size=(n, n))
        A -= (max(np.linalg.eigvals(A).real) + 0.5) * np.eye(n)
        B = rng.normal(size=(n, m))
        C = rng.normal(size=(p, n))
        if np.linalg.matrix_rank(ct.obsv(A, C)) == n:
            return A, B, C


def as_sdre(A, B, C, dt=0, outputs=None):
    """The LTI plant as a constant-coefficient SDRESystem."""
    n, m = B.shape
    p = C.shape[0]
    return sdresys(lambda x, q: A, lambda x, q: B, lambda x, q: C,
                   states=[f"x[{i}]" for i in range(n)],
                   inputs=[f"u[{i}]" for i in range(m)],
                   outputs=outputs or [f"y[{i}]" for i in range(p)], dt=dt,
                   name="sys")


def weights(m, p):
    return 0.3 * np.eye(m) + 0.05, np.diag(np.linspace(0.1, 0.2, p))


# --- LTI: the differential form is python-control's estimator -----------------
@pytest.mark.parametrize("seed, n, m, p", [(0, 2, 1, 1), (1, 3, 1, 2),
                                           (2, 4, 2, 2)])
def test_differential_form_equals_python_control_on_lti(seed, n, m, p):
    A, B, C = lti_pair(seed, n, m, p)
    QN, RN = weights(m, p)
    ref = ct.create_estimator_iosystem(ct.ss(A, B, C, 0, name="sys"), QN, RN)
    est = sdre_estimator(as_sdre(A, B, C), QN, RN)
    assert est.state_labels == ref.state_labels
    assert est.input_labels == ref.input_labels
    assert est.output_labels == ref.output_labels
    rng = np.random.default_rng(seed)
    for _ in range(3):
        x = rng.normal(size=n + n * n)
        x[n:] = (lambda M: (M @ M.T).ravel())(x[n:].reshape(n, n))
        u = rng.normal(size=p + m)
        np.testing.assert_allclose(est.dynamics(0, x, u),
                                   ref.dynamics(0, x, u), rtol=1e-12,
                                   atol=1e-12)
    T = np.linspace(0, 3, 61)
    U = np.vstack([np.sin(T + k) for k in range(p + m)])
    _, P0, _ = ct.lqe(A, B, C, QN, RN)
    X0 = np.concatenate([rng.normal(size=n), 2 * P0.ravel()])
    opts = dict(solve_ivp_kwargs=dict(rtol=1e-11, atol=1e-12))
    # the diagnostics do not change the numbers; without them it is faster
    est = sdre_estimator(as_sdre(A, B, C), QN, RN, diagnostics=False)
    a = ct.input_output_response(est, T, U, X0, **opts)
    b = ct.input_output_response(ref, T, U, X0, **opts)
    np.testing.assert_allclose(a.states, b.states, rtol=0, atol=1e-10)
    np.testing.assert_allclose(a.outputs, b.outputs, rtol=0, atol=1e-10)


def test_differential_form_default_initial_covariance_is_lqe():
    A, B, C = lti_pair(3)
    QN, RN = weights(1, 2)
    est = sdre_estimator(as_sdre(A, B, C), QN, RN)
    _, P, _ = ct.lqe(A, B, C, QN, RN)
    x0 = est.initial_state([1.0, 2.0, 3.0])
    np.testing.assert_allclose(x0[3:].reshape(3, 3), P, rtol=1e-9)
    assert x0[:3].tolist() == [1.0, 2.0, 3.0]


# --- LTI: the algebraic form's gain is lqe's -----------------------------------
@pytest.mark.parametrize("seed, n, m, p", [(0, 2, 1, 1), (1, 3, 1, 2),
                                           (2, 4, 2, 2), (4, 5, 2, 1)])
@pytest.mark.parametrize("warm_start", [False, True])
def test_algebraic_gain_equals_lqe(seed, n, m, p, warm_start):
    A, B, C = lti_pair(seed, n, m, p)
    QN, RN = weights(m, p)
    G = np.random.default_rng(seed).normal(size=(n, m))
    est = sdre_estimator(as_sdre(A, B, C), QN, RN, G=G, form="algebraic",
                         warm_start=warm_start)
    W = G @ QN @ G.T            # ct.lqe refuses the rounding asymmetry
    L, _, _ = ct.lqe(A, np.eye(n), C, (W + W.T) / 2, RN)
    for x in ([0.1] * n, [1.0] * n):
        np.testing.assert_allclose(est.gain(x), L, rtol=1e-8, atol=1e-10)
    assert est.state_labels == [f"xhat[{i}]" for i in range(n)]
    assert est.log.summary()["all_stabilizable"] is True


def test_algebraic_update_is_the_steady_state_filter():
    A, B, C = lti_pair(5)
    QN, RN = weights(1, 2)
    est = sdre_estimator(as_sdre(A, B, C), QN, RN, form="algebraic")
    L, _, _ = ct.lqe(A, B, C, QN, RN)
    xhat, y, u = np.array([0.3, -1.0, 2.0]), np.array([0.5, 0.1]), [0.7]
    expected = A @ xhat + B @ u + L @ (y - C @ xhat)
    np.testing.assert_allclose(est.dynamics(0, xhat, np.r_[y, u]), expected,
                               rtol=1e-9)


# --- LTI: the discrete form is python-control's discrete estimator -----------
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_discrete_form_equals_python_control(seed):
    A, B, C = lti_pair(seed, 3, 1, 2)
    sysd = ct.c2d(ct.ss(A, B, C, 0, name="sys"), 0.1)
    QN, RN = weights(1, 2)
    ref = ct.create_estimator_iosystem(sysd, QN, RN)
    est = sdre_estimator(as_sdre(sysd.A, sysd.B, sysd.C, dt=0.1), QN, RN)
    assert est.dt == 0.1
    assert (est.state_labels, est.input_labels, est.output_labels) == \
        (ref.state_labels, ref.input_labels, ref.output_labels)
    T = np.arange(40) * 0.1
    U = np.vstack([np.sin(T + k) for k in range(3)])
    X0 = np.concatenate([[1.0, -1.0, 0.5], np.eye(3).ravel()])
    a = ct.input_output_response(est, T, U, X0)
    b = ct.input_output_response(ref, T, U, X0)
    np.testing.assert_allclose(a.states, b.states, rtol=0, atol=1e-10)


def test_discrete_algebraic_gain_is_the_predictor_gain_of_dlqe():
    A, B, C = lti_pair(1, 3, 1, 2)
    sysd = ct.c2d(ct.ss(A, B, C, 0), 0.05)
    QN, RN = weights(1, 2)
    est = sdre_estimator(as_sdre(sysd.A, sysd.B, sysd.C, dt=0.05), QN, RN,
                         form="algebraic")
    L, P, _ = ct.dlqe(sysd.A, sysd.B, sysd.C, QN, RN)
    # dlqe's gain is the predictor's, A P C^T (RN + C P C^T)^-1, the one
    # python-control's discrete estimator corrects with
    CPC = sysd.C @ P @ sysd.C.T
    np.testing.assert_allclose(
        L, sysd.A @ P @ sysd.C.T @ np.linalg.inv(RN + CPC), rtol=1e-9)
    np.testing.assert_allclose(est.gain([1.0, 0.0, 0.0]), L, rtol=1e-8,
                               atol=1e-10)


# --- create_sdre_iosystem(..., estimator=) is create_statefbk_iosystem's ------
def plant_pair(dt=0):
    """An LTI plant measured by two outputs, as ct.ss and as SDRESystem."""
    A, B, C = lti_pair(7, 3, 1, 2)
    if dt:
        sysd = ct.c2d(ct.ss(A, B, C, 0), dt)
        A, B, C = sysd.A, sysd.B, sysd.C
    return ct.ss(A, B, C, 0, dt=dt, name="sys", inputs=["u[0]"],
                 outputs=["y[0]", "y[1]"],
                 states=["x[0]", "x[1]", "x[2]"]), as_sdre(A, B, C, dt=dt)


def closed_loops(pattern, dt=0, integral=False):
    """``(ours, python-control's)`` closed loops and our controller."""
    ss_sys, plant = plant_pair(dt)
    QN, RN = weights(1, 2)
    Q, R = np.diag([1.0, 2.0, 3.0]), np.array([[0.5]])
    C_int = np.array([[1.0, 0.0, 0.0]]) if integral else None
    if integral:
        Q = np.diag([1.0, 2.0, 3.0, 4.0])
    est = sdre_estimator(plant, QN, RN, diagnostics=False)
    ref_est = ct.create_estimator_iosystem(ss_sys, QN, RN)
    if pattern == "regulator":
        ctrl, ours = sdrectl.create_sdre_iosystem(plant, Q, R, estimator=est,
                                                  warm_start=False,
                                                  diagnostics=False)
    elif pattern == "trajgen":
        ctrl, ours = sdrectl.create_sdre_iosystem(
            plant, Q, R, feedfwd_pattern=pattern, integral_action=C_int,
            estimator=est, warm_start=False, diagnostics=False, H=np.eye(3))
    else:       # one reference (python-control's kf is m x m): H x = r
        H, Qy = np.array([[1.0, 0.0, 0.0]]), np.array([[3.0]])
        ctrl, ours = sdrectl.create_sdre_iosystem(
            plant, Qy, R, H=H, feedfwd_pattern=pattern, estimator=est,
            warm_start=False, diagnostics=False)
        Q = H.T @ Qy @ H
    lqr = ct.dlqr if dt else ct.lqr
    K, _, _ = lqr(ss_sys, Q, R, integral_action=C_int)
    extra = {}
    if pattern == "refgain":
        extra["feedfwd_gain"] = ctrl.frozen_gains([1.0, 1.0, 1.0])[1]
    ref_ctrl, ref = ct.create_statefbk_iosystem(
        ss_sys, K, estimator=ref_est, integral_action=C_int,
        feedfwd_pattern="trajgen" if pattern == "regulator" else pattern,
        **extra)
    return ours, ref, ctrl, ref_ctrl


@pytest.mark.parametrize("pattern, integral", [
    ("regulator", False), ("trajgen", False), ("trajgen", True),
    ("refgain", False)])
@pytest.mark.parametrize("dt", [0, 0.1])
def test_create_sdre_iosystem_with_estimator_equals_python_control(
        pattern, integral, dt):
    ours, ref, ctrl, _ = closed_loops(pattern, dt, integral)
    n, q = 3, int(integral)
    # states: plant, estimator, integrators (python-control: plant,
    # integrators, estimator)
    order = list(range(n)) + list(range(n + q, ref.nstates)) \
        + list(range(n, n + q))
    def bare(labels):                   # without the subsystem prefix
        return [s.rsplit("_", 1)[-1] for s in labels[:ref.nstates - q]]
    assert bare(ours.state_labels) == bare([ref.state_labels[i]
                                            for i in order])
    assert ours.state_labels[-1] == ("sdre_tracker_xI[0]" if q else
                                     "sdre_estimator_P[2,2]")
    assert ours.output_labels == ref.output_labels
    assert ctrl.input_labels[-n:] == [f"xhat[{i}]" for i in range(n)]
    m = ref.ninputs if pattern != "regulator" else 0
    if m:
        assert ours.input_labels == ref.input_labels
    P0 = np.eye(n)
    X_ref = np.concatenate([[1.0, -0.5, 0.3], np.zeros(q), [0.0, 0.2, 0.0],
                            P0.ravel()])
    rng = np.random.default_rng(1)
    for _ in range(3):                  # the closed loops' right-hand sides
        X = X_ref + 0.1 * rng.normal(size=X_ref.size)
        U = rng.normal(size=ref.ninputs) if m else np.zeros(ref.ninputs)
        np.testing.assert_allclose(ours.dynamics(0, X[order], U[:m]),
                                   ref.dynamics(0, X, U)[order], rtol=1e-10,
                                   atol=1e-10)
    T = np.arange(0, 3, dt) if dt else np.linspace(0, 3, 31)
    U = np.vstack([np.sin(T + k) for k in range(ref.ninputs)]) * bool(m)
    opts = {} if dt else dict(solve_ivp_kwargs=dict(rtol=1e-8, atol=1e-10))
    a = ct.input_output_response(ours, T, U[:m] if m else 0, X_ref[order],
                                 **opts)
    b = ct.input_output_response(ref, T, U, X_ref, **opts)
    # discrete: the same steps; continuous: each run's own integration
    # error (rtol 1e-8, kinks of the interpolated input at every point),
    # the right-hand sides above being equal to 1e-10
    tol = 1e-10 if dt else 1e-5
    np.testing.assert_allclose(a.states, b.states[order], rtol=0, atol=tol)
    np.testing.assert_allclose(a.outputs, b.outputs, rtol=0, atol=tol)
