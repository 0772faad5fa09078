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
