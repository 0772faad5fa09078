"""Tests of sdrectl.laws: the frozen laws against python-control on LTI data."""

import control as ct
import numpy as np
import pytest

from sdrectl.laws import (augment_with_integrators, frozen_law,
                          reference_gain, zoh_pair)

rng = np.random.default_rng(7)


def random_stabilizable(n, m):
    A = rng.standard_normal((n, n))
    B = rng.standard_normal((n, m))
    return A, B


CASES = [(2, 1), (4, 2), (6, 3), (12, 3)]


@pytest.mark.parametrize("n, m", CASES)
def test_continuous_gain_is_lqr(n, m):
    A, B = random_stabilizable(n, m)
    Q, R = np.eye(n), np.diag(rng.uniform(0.5, 2.0, m))
    K, _, _ = ct.lqr(A, B, Q, R)
    law = frozen_law(A, B, np.eye(n), Q, R)
    np.testing.assert_allclose(law.K, K, rtol=1e-10, atol=1e-10)
    assert law.G is None and not law.discrete


@pytest.mark.parametrize("n, m", CASES)
def test_sampled_gain_is_dlqr_of_the_zoh_discretization(n, m):
    A, B = random_stabilizable(n, m)
    Q, R, dt = np.eye(n), np.eye(m), 0.05
    sysd = ct.c2d(ct.ss(A, B, np.eye(n), 0), dt, method="zoh")
    K, _, _ = ct.dlqr(sysd, Q, R)
    law = frozen_law(A, B, np.eye(n), Q, R, design="sampled", dt=dt)
    np.testing.assert_allclose(law.K, K, rtol=1e-10, atol=1e-10)
    np.testing.assert_allclose(law.A, sysd.A, rtol=1e-12, atol=1e-14)
    assert law.discrete


@pytest.mark.parametrize("discrete", [False, True])
def test_integral_action_gain_is_lqr_with_integral_action(discrete):
    A, B = random_stabilizable(4, 2)
    C = rng.standard_normal((2, 4))
    Q, R = np.diag([1.0, 2.0, 3.0, 4.0, 10.0, 20.0]), np.eye(2)
    if discrete:
        sys = ct.ss(A * 0.1, B, np.eye(4), 0, dt=0.1)
        K, _, _ = ct.dlqr(sys, Q, R, integral_action=C)
        law = frozen_law(A * 0.1, B, np.eye(4), Q, R, integral=C,
                         discrete_model=True)
    else:
        K, _, _ = ct.lqr(ct.ss(A, B, np.eye(4), 0), Q, R, integral_action=C)
        law = frozen_law(A, B, np.eye(4), Q, R, integral=C)
    np.testing.assert_allclose(law.K, K, rtol=1e-9, atol=1e-10)
    assert law.K.shape == (2, 6)


def test_weighted_output_is_H_T_Q_H():
    A, B = random_stabilizable(4, 1)
    H = rng.standard_normal((2, 4))
    Qy = np.diag([3.0, 5.0])
    W = H.T @ Qy @ H
    K, _, _ = ct.lqr(A, B, 0.5 * (W + W.T), 1.0)
    law = frozen_law(A, B, H, Qy, np.eye(1))
    np.testing.assert_allclose(law.W, W, rtol=1e-14)
    np.testing.assert_allclose(law.K, K, rtol=1e-8)


def test_refgain_steady_state_of_a_constant_reference():
    """G reproduces the steady state of the LQ tracking equations (Eq. 51)."""
    A = np.array([[0.0, 1.0], [-2.0, -0.3]])
    B = np.array([[0.0], [1.0]])
    H = np.array([[1.0, 0.0]])
    Q, R = np.array([[50.0]]), np.eye(1)
    law = frozen_law(A, B, H, Q, R, pattern="refgain")
    P = ct.care(A, B, H.T @ Q @ H, R)[0]
    Acl = A - B @ law.K
    s = -np.linalg.solve(Acl.T, H.T @ Q)
    np.testing.assert_allclose(law.G, np.linalg.solve(R, B.T @ s),
                               rtol=1e-12)
    np.testing.assert_allclose(law.solution.X, P, rtol=1e-10)


def test_discrete_reference_gain_matches_the_summed_costate():
    A = np.array([[1.0, 0.1], [0.0, 0.95]])
    B = np.array([[0.0], [0.1]])
    H, Q, R = np.array([[1.0, 0.0]]), np.array([[10.0]]), np.eye(1)
    law = frozen_law(A, B, H, Q, R, pattern="refgain", discrete_model=True)
    v = np.linalg.solve(np.eye(2) - (A - B @ law.K).T, H.T @ Q)
    G = np.linalg.solve(R + B.T @ law.solution.X @ B, B.T @ v)
    np.testing.assert_allclose(law.G, G, rtol=1e-12)
    np.testing.assert_allclose(
        reference_gain(A, B, R, law.solution.X, law.K, H.T @ Q, True), G)


def test_augmented_pair_shapes_and_summer():
    A, B = np.zeros((2, 2)), np.ones((2, 1))
    C = np.array([[1.0, 2.0]])
    Aa, Ba = augment_with_integrators(A, B, C, discrete=True)
    np.testing.assert_array_equal(Aa, [[0, 0, 0], [0, 0, 0], [1, 2, 1]])
    np.testing.assert_array_equal(Ba.ravel(), [1, 1, 0])


def test_zoh_pair_matches_c2d():
    A, B = random_stabilizable(5, 2)
    d = ct.c2d(ct.ss(A, B, np.eye(5), 0), 0.2, method="zoh")
    Ad, Bd = zoh_pair(A, B, 0.2)
    np.testing.assert_allclose(Ad, d.A, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(Bd, d.B, rtol=1e-12, atol=1e-14)
