"""Tests of sdrectl.autosdc: the mean-value SDC factorization of an nlsys."""

import numpy as np
import pytest

from sdrectl import SDREArgumentError, SDREDimensionError
from sdrectl.autosdc import (gauss_legendre, mean_value_jacobian,
                             secant_correction)


# --- quadrature ------------------------------------------------------------------
@pytest.mark.parametrize("nodes", [1, 2, 3, 5, 8])
def test_gauss_legendre_is_exact_to_degree_2k_minus_1(nodes):
    s, w = gauss_legendre(nodes)
    for degree in range(2 * nodes):
        assert w @ s**degree == pytest.approx(1.0 / (degree + 1), rel=1e-14)
    degree = 2 * nodes
    assert abs(w @ s**degree - 1.0 / (degree + 1)) > 1e-12


@pytest.mark.parametrize("nodes", [0, -1, 2.0, True, None, "8"])
def test_nodes_must_be_a_positive_int(nodes):
    with pytest.raises(SDREArgumentError, match=r"`nodes` must be an int >= 1"):
        gauss_legendre(nodes)


def test_mean_value_jacobian_of_a_cubic_is_exact_with_two_nodes():
    # F(x) = [x0^2 x1, x1^3]: the Jacobian is quadratic along a segment
    def jac(z):
        return [[2 * z[0] * z[1], z[0] ** 2], [0.0, 3 * z[1] ** 2]]

    def F(z):
        return np.array([z[0] ** 2 * z[1], z[1] ** 3])

    x, x_e = np.array([1.3, -0.7]), np.array([0.2, 0.4])
    M = mean_value_jacobian(jac, x, x_e, nodes=2)
    np.testing.assert_allclose(M @ (x - x_e), F(x) - F(x_e), rtol=1e-14)
    # one node (the midpoint) is not enough
    M1 = mean_value_jacobian(jac, x, x_e, nodes=1)
    assert np.abs(M1 @ (x - x_e) - (F(x) - F(x_e))).max() > 1e-3


def test_mean_value_jacobian_at_the_equilibrium_is_the_jacobian():
    calls = []

    def jac(z):
        calls.append(z.copy())
        return [[np.cos(z[0])]]

    assert mean_value_jacobian(jac, [0.5], [0.5])[0, 0] == np.cos(0.5)
    assert len(calls) == 1


@pytest.mark.parametrize("x, x_e, jac, match", [
    ([1.0, 2.0], [0.0], lambda z: [[1.0]], r"x has 2 entries and x_e has 1"),
    ([1.0], [0.0], lambda z: np.ones((1, 1 + int(z[0] > 0.5))),
     r"the Jacobian has shape \(1, 2\) at s = .* and \(1, 1\) before"),
])
def test_mean_value_jacobian_rejects_bad_shapes(x, x_e, jac, match):
    with pytest.raises(SDREDimensionError, match=match):
        mean_value_jacobian(jac, x, x_e, nodes=4)


def test_secant_correction_restores_the_identity_and_keeps_exact_matrices():
    rng = np.random.default_rng(3)
    M, dx, df = rng.normal(size=(3, 4)), rng.normal(size=4), rng.normal(size=3)
    fixed = secant_correction(M, dx, df)
    np.testing.assert_allclose(fixed @ dx, df, rtol=0, atol=1e-14)
    exact = secant_correction(M, dx, M @ dx)
    assert exact is M or np.array_equal(exact, M)
    # nothing to correct at dx = 0
    assert np.array_equal(secant_correction(M, np.zeros(4), np.zeros(3)), M)


def test_secant_correction_rejects_mismatched_shapes():
    with pytest.raises(SDREDimensionError,
                       match=r"M has shape \(2, 2\); .* must be \(3, 2\)"):
        secant_correction(np.eye(2), [1.0, 0.0], [1.0, 2.0, 3.0])
