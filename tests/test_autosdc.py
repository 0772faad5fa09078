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


def test_secant_correction_keeps_the_zeros_of_each_row():
    M = np.array([[1.0, 0.0, 2.0], [0.0, 0.0, 0.0], [0.0, 3.0, 0.0]])
    dx, df = np.array([1.0, 2.0, 3.0]), np.array([8.0, 1.0, 6.0])
    fixed = secant_correction(M, dx, df)
    np.testing.assert_allclose(fixed @ dx, df, rtol=1e-15)
    assert fixed[0, 1] == 0 and fixed[2, 0] == fixed[2, 2] == 0
    # a row without nonzeros is corrected over all columns
    np.testing.assert_allclose(fixed[1], dx / (dx @ dx), rtol=1e-15)
    # a row exact to rounding is left alone
    assert np.array_equal(secant_correction(M, dx, [7.0, 1.0, 6.0])[0], M[0])


def test_secant_correction_rejects_mismatched_shapes():
    with pytest.raises(SDREDimensionError,
                       match=r"M has shape \(2, 2\); .* must be \(3, 2\)"):
        secant_correction(np.eye(2), [1.0, 0.0], [1.0, 2.0, 3.0])


# --- the factorization ----------------------------------------------------------
import pickle
import math

import control as ct

import sdrectl
from sdrectl import SDCEvaluationError, sdresys, sdresys_from_nlsys
from sdrectl.autosdc import MeanValueSDRESystem

PENDULUM_PARAMS = {"g": 9.81, "l": 1.0, "c": 0.1}


def pendulum_update(t, x, u, params):
    """theta'' = -(g/l) sin(theta) - c omega + u."""
    g, l, c = params["g"], params["l"], params["c"]
    return np.array([x[1], -g / l * np.sin(x[0]) - c * x[1] + u[0]])


def pendulum_nlsys(**kwargs):
    return ct.nlsys(pendulum_update, None, states=["theta", "omega"],
                    inputs=["tau"], params=PENDULUM_PARAMS, name="pendulum",
                    **kwargs)


def pendulum_sinc_A(x, p):
    """The hand-made SDC: sin(theta) = sinc(theta / pi) theta."""
    return [[0.0, 1.0], [-p["g"] / p["l"] * np.sinc(x[0] / np.pi), -p["c"]]]


def pendulum_by_hand():
    return sdresys(pendulum_sinc_A, lambda x, p: [[0.0], [1.0]],
                   states=["theta", "omega"], inputs=["tau"],
                   params=PENDULUM_PARAMS, name="pendulum_by_hand")


def vdp_update(t, x, u, params):
    mu = params["mu"]
    return [x[1], -x[0] + mu * (1 - x[0] ** 2) * x[1] + u[0]]


def vdp_nlsys():
    return ct.nlsys(vdp_update, states=["x1", "x2"], inputs=["u"],
                    params={"mu": 1.5}, name="vdp")


def vdp_mean_value_A(x, mu):
    """int_0^1 of the Jacobian at s x: the blend alpha = 1/3 of the damping
    and stiffness readings of mu x1^2 x2 (tutorial 01)."""
    return np.array([[0.0, 1.0], [-1 - 2 / 3 * mu * x[0] * x[1],
                                  mu - mu * x[0] ** 2 / 3]])


STATES = np.random.default_rng(7).uniform(-3, 3, size=(25, 2))


@pytest.mark.parametrize("nodes", [8, 12])
def test_pendulum_reproduces_the_hand_sinc_form(nodes):
    pend, hand = sdresys_from_nlsys(pendulum_nlsys(), nodes=nodes), \
        pendulum_by_hand()
    for x in STATES:
        A, B, C = pend.sdc(x)
        A_hand, B_hand, _ = hand.sdc(x)
        np.testing.assert_allclose(A, A_hand, rtol=2e-15, atol=2e-15)
        # b(x) from a difference of f: exact but for the rounding of f
        np.testing.assert_allclose(B, B_hand, rtol=0, atol=4e-15)
        np.testing.assert_array_equal(C, np.eye(2))


def test_polynomial_dynamics_are_exact_once_there_are_enough_nodes():
    sys = vdp_nlsys()
    # the Jacobian is quadratic along a ray: two nodes are exact
    exact = sdresys_from_nlsys(sys, nodes=2)
    for x in STATES:
        np.testing.assert_allclose(exact.sdc(x).A, vdp_mean_value_A(x, 1.5),
                                   rtol=1e-14, atol=1e-14)
    # the midpoint rule is not the mean value, but the correction still
    # makes it an exact factorization
    midpoint = sdresys_from_nlsys(sys, nodes=1)
    x = np.array([2.0, -1.5])
    assert np.abs(midpoint.sdc(x).A - vdp_mean_value_A(x, 1.5)).max() > 0.01
    assert midpoint.check_sdc(x) < 1e-14


def cubic_update(t, x, u, params):
    """A third-degree polynomial drift with a state-dependent input."""
    return [x[1] * x[2] - x[0] ** 3, x[0] ** 2 - x[2],
            x[0] * x[1] * x[2] + (1 + x[0] ** 2) * u[0]]


def test_polynomial_exactness_about_an_equilibrium_off_the_origin():
    sys = ct.nlsys(cubic_update, states=3, inputs=1, name="cubic")
    x_e = np.array([1.0, 1.0, 1.0])             # x1 x2 x3 = -u_e (1 + 1)
    u_e = np.array([-0.5])
    auto = sdresys_from_nlsys(sys, x_e, u_e, nodes=2)
    reference = sdresys_from_nlsys(sys, x_e, u_e, nodes=20)
    for x in np.random.default_rng(2).normal(size=(10, 3)):
        np.testing.assert_allclose(auto.sdc(x).A, reference.sdc(x).A,
                                   rtol=1e-13, atol=1e-13)
        F = np.asarray(cubic_update(0, x, u_e, {}))
        np.testing.assert_allclose(auto.sdc(x).A @ (x - x_e), F,
                                   rtol=0, atol=1e-13)
        np.testing.assert_allclose(auto.sdc(x).B, [[0], [0], [1 + x[0] ** 2]],
                                   rtol=1e-15)
    # at the equilibrium, A is the Jacobian there
    J = np.array([[-3.0, 1.0, 1.0], [2.0, 0.0, -1.0], [0.0, 1.0, 1.0]])
    np.testing.assert_allclose(auto.sdc(x_e).A, J, rtol=1e-15)


def wild_update(t, x, u, params):
    return [np.exp(x[0]) * np.sin(3 * x[1]) - np.sin(3 * x[1]),
            np.tanh(x[0] * x[1]) + np.cosh(x[1]) - 1 + u[0]]


@pytest.mark.parametrize("nodes", [1, 2, 8])
@pytest.mark.parametrize("derivative", ["complex", "central"])
def test_identity_holds_to_rounding_whatever_the_quadrature(nodes, derivative):
    sys = ct.nlsys(wild_update, states=2, inputs=1, name="wild")
    auto = sdresys_from_nlsys(sys, nodes=nodes, derivative=derivative)
    eps = np.finfo(float).eps
    for x in STATES:
        A, B, _ = auto.sdc(x)
        # the rounding of F(x) and of the product A x
        rounding = 16 * eps * (np.abs(wild_update(0, x, [0.0], {}))
                               + np.abs(A) @ np.abs(x)).max()
        assert auto.check_sdc(x) <= rounding
        u = np.array([0.7])
        np.testing.assert_allclose(A @ x + B @ u, auto.dynamics(0, x, u),
                                   rtol=0, atol=2 * rounding)


def test_the_correction_keeps_the_jacobian_at_the_equilibrium():
    # with one node the correction is large away from x_e, and vanishes
    # (continuously) as x approaches it
    auto = sdresys_from_nlsys(pendulum_nlsys(), nodes=1)
    J = np.array([[0.0, 1.0], [-9.81, -0.1]])
    np.testing.assert_allclose(auto.sdc([0.0, 0.0]).A, J, rtol=1e-15)
    direction = np.array([0.6, -0.8])
    gaps = [np.abs(auto.sdc(t * direction).A - J).max()
            for t in (1e-1, 1e-2, 1e-3)]
    assert gaps[0] > 1e-3 and gaps[1] < gaps[0] / 50 and gaps[2] < gaps[1] / 50


def state_dependent_input(t, x, u, params):
    return [x[1], -np.sin(x[0]) + np.cos(x[0]) * u[0] + x[1] * u[1]]


def test_B_is_b_of_x_and_the_inputs_enter_affinely():
    sys = ct.nlsys(state_dependent_input, states=2, inputs=["u1", "u2"])
    auto = sdresys_from_nlsys(sys)
    for x in STATES:
        np.testing.assert_allclose(auto.sdc(x).B,
                                   [[0, 0], [np.cos(x[0]), x[1]]],
                                   rtol=1e-15, atol=1e-16)


def output_update(t, x, u, params):
    return [x[1], -np.sin(x[0]) + u[0]]


def output_function(t, x, u, params):
    return [np.cos(x[0]) + x[1] ** 2, x[0]]


def test_C_is_the_mean_value_factorization_of_the_output():
    sys = ct.nlsys(output_update, output_function, states=["th", "w"],
                   inputs=["u"], outputs=["y", "th_out"])
    auto = sdresys_from_nlsys(sys, [np.pi, 0.0], [0.0])
    assert auto.output_labels == ["y", "th_out"]
    np.testing.assert_array_equal(auto.yeq, [-1.0, np.pi])
    x_e = auto.xeq
    for x in STATES:
        C = auto.sdc(x).C
        y = np.asarray(output_function(0, x, [0.0], {}))
        np.testing.assert_allclose(C @ (x - x_e), y - auto.yeq, rtol=0,
                                   atol=5e-14)
        np.testing.assert_array_equal(auto.output(0, x, [0.3]), y)
    assert auto.output_derivative == "complex"


def test_same_signals_params_and_timebase():
    sys = pendulum_nlsys()
    auto = sdresys_from_nlsys(sys)
    assert isinstance(auto, MeanValueSDRESystem)
    assert (auto.state_labels, auto.input_labels, auto.output_labels) == \
        (sys.state_labels, sys.input_labels, sys.output_labels)
    assert auto.params == sys.params and auto.name == "pendulum"
    assert auto.output_derivative is None and auto.dt == sys.dt
    assert sdresys_from_nlsys(sys, name="other").name == "other"
    # parameters reach the user's function
    x = np.array([1.0, 0.0])
    assert auto.sdc(x, {"g": 2 * 9.81}).A[1, 0] == \
        pytest.approx(2 * auto.sdc(x).A[1, 0], rel=1e-14)
    assert "about x_e = [0., 0.], u_e = [0.]" in str(auto)


def test_dynamics_and_output_are_the_source_functions():
    auto = sdresys_from_nlsys(pendulum_nlsys())
    x, u = np.array([0.4, -0.2]), np.array([0.3])
    np.testing.assert_array_equal(
        auto.dynamics(0, x, u), pendulum_update(0, x, u, PENDULUM_PARAMS))
    np.testing.assert_array_equal(auto.output(0, x, u), x)


def test_a_converted_system_pickles():
    auto = sdresys_from_nlsys(pendulum_nlsys())
    back = pickle.loads(pickle.dumps(auto))
    x = np.array([1.2, 0.3])
    np.testing.assert_array_equal(back.sdc(x).A, auto.sdc(x).A)


# --- derivatives ---------------------------------------------------------------
def math_update(t, x, u, params):
    # math.sin refuses a complex argument
    return [x[1], -math.sin(x[0]) + u[0]]


def abs_update(t, x, u, params):
    # abs() of a complex number is its modulus: a wrong complex step
    return [x[1], -np.sin(x[0]) - abs(x[1]) * x[1] + u[0]]


def float_array_update(t, x, u, params):
    dx = np.zeros(2)                # casts a complex state to float
    dx[0] = x[1]
    dx[1] = -np.sin(x[0]) + u[0]
    return dx


@pytest.mark.parametrize("update", [math_update, abs_update,
                                    float_array_update])
def test_auto_falls_back_to_central_differences(update):
    sys = ct.nlsys(update, states=2, inputs=1, name="plain")
    auto = sdresys_from_nlsys(sys)
    assert auto.derivative == "central"
    for x in STATES[:5]:
        assert auto.check_sdc(x) < 1e-14
        J = auto.sdc(x).A
        assert np.isfinite(J).all()


@pytest.mark.parametrize("update, match", [
    # math.sin(complex128) warns and drops the imaginary part
    (math_update, r"it raised ComplexWarning"),
    (abs_update, r"it differs from central differences by"),
    (float_array_update, r"it raised ComplexWarning"),
])
def test_complex_is_refused_where_it_cannot_work(update, match):
    sys = ct.nlsys(update, states=2, inputs=1, name="plain")
    with pytest.raises(SDREArgumentError,
                       match=r"plain: derivative='complex' cannot "
                             r"differentiate the update function: .*" + match):
        sdresys_from_nlsys(sys, derivative="complex")


def branchy_update(t, x, u, params):
    if np.real(x[0]) > 2:       # a path that casts complex states to float
        return float_array_update(t, x, u, params)
    return [x[1], -np.sin(x[0]) + u[0]]


def test_a_complex_step_failing_later_falls_back_or_is_named():
    sys = ct.nlsys(branchy_update, states=2, inputs=1, name="branchy")
    auto = sdresys_from_nlsys(sys, radius=0.3)     # checks stay below 2
    assert auto.derivative == "complex"
    with pytest.warns(np.exceptions.ComplexWarning):
        A = auto.sdc([3.0, 0.0]).A                  # central differences
    np.testing.assert_allclose(A[1, 0], -np.sin(3.0) / 3.0, rtol=1e-8)
    strict = sdresys_from_nlsys(sys, radius=0.3, derivative="complex")
    with pytest.warns(np.exceptions.ComplexWarning), \
            pytest.raises(SDCEvaluationError,
                          match=r"branchy: derivative='complex': the update "
                                r"function at x = \[.*\]: it returned "
                                r"float64 values"):
        strict.sdc([3.0, 0.0])


def test_complex_and_central_agree_to_their_accuracy():
    sys = ct.nlsys(wild_update, states=2, inputs=1, name="wild")
    exact = sdresys_from_nlsys(sys, derivative="complex")
    central = sdresys_from_nlsys(sys, derivative="central")
    assert (exact.derivative, central.derivative) == ("complex", "central")
    for x in STATES[:8]:
        np.testing.assert_allclose(central.sdc(x).A, exact.sdc(x).A,
                                   rtol=1e-7, atol=1e-7)


def test_unknown_or_unavailable_derivative():
    with pytest.raises(SDREArgumentError,
                       match=r"derivative must be one of \('auto', "
                             r"'complex', 'central', 'jax'\); received 'fd'"):
        sdresys_from_nlsys(pendulum_nlsys(), derivative="fd")
    try:
        import jax  # noqa: F401
    except ImportError:         # tests/test_autosdc.py::test_the_jax_path...
        with pytest.raises(SDREArgumentError,
                           match=r"derivative='jax' needs JAX, which is not "
                                 r"installed"):
            sdresys_from_nlsys(pendulum_nlsys(), derivative="jax")


def test_the_jax_path_differentiates_jax_numpy_code():
    jax = pytest.importorskip("jax", reason="JAX is optional (not installed)")
    jnp = jax.numpy
    previous = jax.config.read("jax_enable_x64")
    try:
        jax.config.update("jax_enable_x64", False)
        with pytest.raises(SDREArgumentError, match=r"needs 64-bit JAX"):
            sdresys_from_nlsys(pendulum_nlsys(), derivative="jax")
        jax.config.update("jax_enable_x64", True)

        def jax_pendulum(t, x, u, params):
            return jnp.array([x[1], -params["g"] / params["l"] * jnp.sin(x[0])
                              - params["c"] * x[1] + u[0]])

        sys = ct.nlsys(jax_pendulum, states=["theta", "omega"],
                       inputs=["tau"], params=PENDULUM_PARAMS, name="jaxed")
        auto = sdresys_from_nlsys(sys, derivative="jax")
        assert auto.derivative == "jax"
        for x in STATES[:4]:
            np.testing.assert_allclose(auto.sdc(x).A,
                                       pendulum_sinc_A(x, PENDULUM_PARAMS),
                                       rtol=1e-14, atol=1e-14)
        with pytest.raises(SDREArgumentError,
                           match=r"could not trace the update function at "
                                 r"x = \[0\., 0\.\] .*must be written with "
                                 r"jax.numpy"):
            sdresys_from_nlsys(pendulum_nlsys(), derivative="jax")
    finally:
        jax.config.update("jax_enable_x64", previous)


# --- errors ------------------------------------------------------------------------
def saturated_update(t, x, u, params):
    return [x[1], -np.sin(x[0]) + np.clip(u[0], -1.0, 1.0)]


def tan_input_update(t, x, u, params):
    return [x[1], np.tan(u[0])]


def bilinear_inputs(t, x, u, params):
    return [x[1], u[0] * u[1]]


@pytest.mark.parametrize("update, inputs, states", [
    (saturated_update, 1, "['x[1]']"),
    (tan_input_update, 1, "['x[1]']"),
    (bilinear_inputs, 2, "['x[1]']"),
])
def test_not_control_affine(update, inputs, states):
    sys = ct.nlsys(update, states=2, inputs=inputs, name="nonaffine")
    with pytest.raises(SDREArgumentError,
                       match=r"nonaffine is not control-affine: "
                             r"f\(x, u_e \+ du1 \+ du2\) - .* in "
                             + re_escape(states) + r" at x = .*needs "
                             r"f\(x, u\) = a\(x\) \+ b\(x\) u"):
        sdresys_from_nlsys(sys)


def re_escape(text):
    import re
    return re.escape(text)


def test_not_an_equilibrium():
    sys = pendulum_nlsys()
    with pytest.raises(SDREArgumentError,
                       match=r"pendulum: \(x_e, u_e\) = \(\[1\., 0\.\], "
                             r"\[0\.\]\) is not an equilibrium: "
                             r"f\(x_e, u_e\) = \[ 0\. *, -8\.25.*\], "
                             r"non-zero in \['omega'\]; .*ct\.find_eqpt"):
        sdresys_from_nlsys(sys, [1.0, 0.0])
    # the torque that holds it there makes it one
    held = sdresys_from_nlsys(sys, [1.0, 0.0], [9.81 * np.sin(1.0)])
    np.testing.assert_array_equal(held.xeq, [1.0, 0.0])
    x = np.array([0.2, 0.5])
    u = np.array([2.0])
    A, B, _ = held.sdc(x)
    np.testing.assert_allclose(A @ (x - held.xeq) + B @ (u - held.ueq),
                               held.dynamics(0, x, u), rtol=0, atol=1e-14)


@pytest.mark.filterwarnings("ignore:number of constraints")
def test_an_equilibrium_from_find_eqpt_is_accepted():
    sys = pendulum_nlsys()
    x_e, u_e = ct.find_eqpt(sys, [2.0, 0.3], [5.0], ix=[0])
    assert x_e[0] == 2.0 and 0 < abs(x_e[1]) < 1e-7
    auto = sdresys_from_nlsys(sys, x_e, u_e)
    assert auto.check_sdc([1.0, 1.0]) < 1e-14


def time_varying(t, x, u, params):
    return [x[1], -np.sin(x[0]) + np.cos(t) * u[0]]


def feedthrough_output(t, x, u, params):
    return [x[0] + u[0]]


def raising_update(t, x, u, params):
    if np.real(x[0]) > 1.5:
        raise ZeroDivisionError("out of the model's domain")
    return [x[1], -np.sin(x[0]) + u[0]]


def nan_update(t, x, u, params):
    return [x[1], np.log(np.real(x[0]) + 1.5) * 0 - np.sin(x[0]) + u[0]]


def short_update(t, x, u, params):
    return [x[1]]


@pytest.mark.parametrize("make, error, match", [
    (lambda: ct.nlsys(time_varying, states=2, inputs=1, name="tv"),
     SDREArgumentError,
     r"tv: the update function depends on the time t from t = 0 to t = 1 "
     r"\(at x = .* it changes by .*\); an SDC form .* needs a "
     r"time-invariant system"),
    (lambda: ct.nlsys(output_update, feedthrough_output, states=2, inputs=1,
                      outputs=1, name="ft"),
     SDREArgumentError,
     r"ft: the output function depends on the input u .*no direct "
     r"feedthrough"),
    (lambda: ct.nlsys(short_update, states=2, inputs=1, name="short"),
     SDREDimensionError,
     r"short: the update function must return 2 values \['x\[0\]', "
     r"'x\[1\]'\]; received 1"),
    (lambda: ct.ss([[0.0]], [[1.0]], [[1.0]], [[1.0]]), SDREArgumentError,
     r"the output function depends on the input u"),
    (lambda: ct.tf([1.0], [1.0, 1.0]), SDREArgumentError,
     r"needs a control.NonlinearIOSystem; received TransferFunction "
     r"\(convert it with ct.ss\(sys\)\)"),
    (lambda: ct.interconnect([pendulum_nlsys()], inputs=["tau"],
                             outputs=["theta", "omega"]),
     SDREArgumentError, r"is InterconnectedSystem without one"),
    (lambda: ct.nlsys(None, output_function, inputs=1, outputs=2,
                      name="static"),
     SDREArgumentError, r"needs states and inputs; 'static' has 0 states"),
])
def test_bad_systems(make, error, match):
    with pytest.raises(error, match=match):
        sdresys_from_nlsys(make())


@pytest.mark.parametrize("kwargs, error, match", [
    (dict(xeq=[0.0]), SDREDimensionError,
     r"`xeq` must have 2 entries \['theta', 'omega'\]; received 1"),
    (dict(ueq=[np.nan]), SDREArgumentError, r"`ueq` must be finite"),
    (dict(nodes=0), SDREArgumentError, r"`nodes` must be an int >= 1"),
    (dict(samples=0), SDREArgumentError, r"`samples` must be an int >= 1"),
    (dict(radius=-1.0), SDREArgumentError,
     r"`radius` must be a finite number > 0; received -1.0"),
    (dict(radius="1"), SDREArgumentError,
     r"`radius` must be a finite number > 0; received '1'"),
])
def test_bad_arguments(kwargs, error, match):
    with pytest.raises(error, match=match):
        sdresys_from_nlsys(pendulum_nlsys(), **kwargs)


def test_a_function_that_raises_is_named_with_the_point():
    sys = ct.nlsys(raising_update, states=["a", "b"], inputs=1, name="dom")
    with pytest.raises(SDCEvaluationError,
                       match=r"dom: the update function raised "
                             r"ZeroDivisionError at x = \[.*\], u = \[.*\]: "
                             r"out of the model's domain"):
        sdresys_from_nlsys(sys, samples=16)     # a check point is beyond 1.5
    auto = sdresys_from_nlsys(sys, radius=0.3)  # checks stay in the domain
    with pytest.raises(SDCEvaluationError,
                       match=r"dom: the update function raised "
                             r"ZeroDivisionError at x = \[3\., +0\.\]"
                       ) as info:
        auto.sdc([3.0, 0.0])
    np.testing.assert_array_equal(info.value.state, [3.0, 0.0])
    assert info.value.callable_name == "update function"


def test_a_function_that_returns_nan_is_named_with_the_point():
    sys = ct.nlsys(nan_update, states=["a", "b"], inputs=1, name="nan")
    auto = sdresys_from_nlsys(sys, radius=0.2)
    with np.errstate(invalid="ignore"), pytest.raises(SDCEvaluationError,
                       match=r"nan: the update function returned NaN or inf "
                             r"in \['b'\] at x = \[-2\., +0\.\], "
                             r"u = \[0\.\]"):
        auto.sdc([-2.0, 0.0])
    with np.errstate(invalid="ignore"), \
            pytest.raises(SDCEvaluationError, match=r"returned NaN or inf"):
        auto.dynamics(0, [-2.0, 0.0], [0.0])


# --- discrete time -----------------------------------------------------------
DT = 0.05


def euler_pendulum(t, x, u, params):
    return np.asarray(x) + DT * pendulum_update(t, x, u, PENDULUM_PARAMS)


def test_discrete_time_by_the_same_construction():
    sys = ct.nlsys(euler_pendulum, states=["theta", "omega"], inputs=["tau"],
                   dt=DT, name="euler")
    auto = sdresys_from_nlsys(sys)
    assert ct.isdtime(auto, strict=True) and auto.dt == DT
    for x in STATES[:5]:
        A, B, _ = auto.sdc(x)
        np.testing.assert_allclose(
            A, np.eye(2) + DT * np.array(pendulum_sinc_A(x, PENDULUM_PARAMS)),
            rtol=1e-14, atol=1e-15)
    with pytest.raises(SDREArgumentError,
                       match=r"is not an equilibrium: f\(x_e, u_e\) - x_e"):
        sdresys_from_nlsys(sys, [1.0, 0.0])
    hand = sdresys(
        lambda x, p: np.eye(2) + DT * np.array(pendulum_sinc_A(x, p)),
        lambda x, p: [[0.0], [DT]], states=["theta", "omega"],
        inputs=["tau"], params=PENDULUM_PARAMS, dt=DT, name="hand")
    t = np.arange(0, 8, DT)
    runs = []
    for model in (auto, hand):
        ctrl = sdrectl.sdre_regulator(model, Q=np.diag([10.0, 10.0]),
                                      R=0.01, dt=DT)
        runs.append(ct.input_output_response(
            ct.interconnect([sys, ctrl], outputs=["theta", "tau"]), t,
            initial_state=[2.5, 0.0]).outputs)
    np.testing.assert_allclose(runs[0], runs[1], rtol=0, atol=1e-10)
    theta = runs[0][0]
    assert np.all(np.diff(theta) <= 0) and theta[-1] < 2e-3


def test_a_state_space_system_is_its_own_factorization():
    lin = ct.ss([[0.0, 1.0], [-2.0, -3.0]], [[0.0], [1.0]], [[1.0, 0.5]], 0)
    auto = sdresys_from_nlsys(lin)
    A, B, C = auto.sdc([0.3, -4.0])
    np.testing.assert_allclose(A, lin.A, atol=1e-15)
    np.testing.assert_allclose(B, lin.B, atol=1e-15)
    np.testing.assert_allclose(C, lin.C, atol=1e-15)


# --- python-control's own examples -------------------------------------------
# The dynamics below are copied from python-control's examples (BSD-3-Clause,
# (c) the python-control developers): examples/pvtol.py (`_pvtol_update`,
# RMM 19 Jan 2022) and examples/vehicle.py (`_vehicle_update`, RMM 16 Jan
# 2022).  They are converted with no hand factorization; the hand-factored
# models they are compared with are ours.
from math import sin, cos                                       # noqa: E402

PVTOL_PARAMS = {"m": 4.0, "J": 0.0475, "r": 0.25, "g": 9.8, "c": 0.05}
PVTOL_STATES = [f"x{i}" for i in range(6)]
PVTOL_HOVER = np.array([0.0, PVTOL_PARAMS["m"] * PVTOL_PARAMS["g"]])


def pvtol_update(t, x, u, params):
    """python-control's examples/pvtol.py `_pvtol_update`, verbatim."""
    m = params.get('m', 4.)
    J = params.get('J', 0.0475)
    r = params.get('r', 0.25)
    g = params.get('g', 9.8)
    c = params.get('c', 0.05)
    x, y, theta, xdot, ydot, thetadot = x
    F1, F2 = u
    F2 = np.clip(F2, 0, 1.5 * m * g)
    F1 = np.clip(F1, -0.1 * F2, 0.1 * F2)
    xddot = (F1 * cos(theta) - F2 * sin(theta) - c * xdot) / m
    yddot = (F1 * sin(theta) + F2 * cos(theta) - m * g - c * ydot) / m
    thddot = (r * F1) / J
    return np.array([xdot, ydot, thetadot, xddot, yddot, thddot])


def pvtol_model_update(t, x, u, params):
    """The same without the input constraints (the two np.clip lines): a
    saturation is not control-affine, so the controller's model leaves it
    to the plant."""
    m, J, r, g, c = (params[k] for k in ("m", "J", "r", "g", "c"))
    x, y, theta, xdot, ydot, thetadot = x
    F1, F2 = u
    xddot = (F1 * cos(theta) - F2 * sin(theta) - c * xdot) / m
    yddot = (F1 * sin(theta) + F2 * cos(theta) - m * g - c * ydot) / m
    thddot = (r * F1) / J
    return np.array([xdot, ydot, thetadot, xddot, yddot, thddot])


def pvtol_nlsys(update):
    return ct.nlsys(update, None, states=PVTOL_STATES, inputs=["F1", "F2"],
                    params=PVTOL_PARAMS, name="pvtol")


def pvtol_hand_A(x, p):
    """Hand SDC about hover: F(x) = f(x, u_e), with -g sin(theta) =
    -g sinc(theta) theta and g (cos(theta) - 1) = -g sin(theta/2)
    sinc(theta/2) theta."""
    th, g = x[2], p["g"]
    A = np.zeros((6, 6))
    A[:3, 3:] = np.eye(3)
    A[3, 2] = -g * np.sinc(th / np.pi)
    A[4, 2] = -g * np.sin(th / 2) * np.sinc(th / (2 * np.pi))
    A[3, 3] = A[4, 4] = -p["c"] / p["m"]
    return A


def pvtol_hand_B(x, p):
    th, m = x[2], p["m"]
    B = np.zeros((6, 2))
    B[3] = [np.cos(th) / m, -np.sin(th) / m]
    B[4] = [np.sin(th) / m, np.cos(th) / m]
    B[5, 0] = p["r"] / p["J"]
    return B


def test_pvtol_with_its_input_constraints_is_not_control_affine():
    with pytest.raises(SDREArgumentError,
                       match=r"pvtol is not control-affine: .* in \['x3', "
                             r"'x4', 'x5'\]|pvtol is not control-affine: .*"
                             r"model a saturation as a separate block"):
        sdresys_from_nlsys(pvtol_nlsys(pvtol_update), ueq=PVTOL_HOVER)


def test_pvtol_about_hover_matches_the_hand_factorization():
    sys = pvtol_nlsys(pvtol_model_update)
    with pytest.raises(SDREArgumentError,
                       match=r"is not an equilibrium: .* non-zero in \['x4'\]"):
        sdresys_from_nlsys(sys)             # the origin needs thrust m g
    auto = sdresys_from_nlsys(sys, ueq=PVTOL_HOVER)
    assert auto.derivative == "central"     # math.sin refuses complex states
    for x in np.random.default_rng(5).normal(size=(10, 6)):
        A, B, _ = auto.sdc(x)
        np.testing.assert_allclose(A, pvtol_hand_A(x, PVTOL_PARAMS),
                                   rtol=0, atol=1e-8)
        # the positions are absent from the dynamics, and stay so
        assert not A[:, :2].any()
        np.testing.assert_allclose(B, pvtol_hand_B(x, PVTOL_PARAMS),
                                   rtol=0, atol=1e-14)
        assert auto.check_sdc(x) < 1e-14


def test_the_correction_keeps_structural_zeros_a_plain_one_fills():
    # why secant_correction keeps each row's zeros (docs/autosdc.md).  The
    # plain update's fill-ins of ~1e-11 leave the pair stabilizable with
    # about the same margin (the scaled PBH test is not fooled by them: an
    # earlier version of it read 'not stabilizable' here), but they claim a
    # dependence on the positions that the dynamics do not have.
    from sdrectl.autosdc import mean_value_jacobian
    from sdrectl.diagnostics import pointwise_diagnostics

    auto = sdresys_from_nlsys(pvtol_nlsys(pvtol_model_update),
                              ueq=PVTOL_HOVER)
    x = np.array([2.0, -1.0, 0.3, 0.0, 0.0, 0.0])
    A, B, _ = auto.sdc(x)
    M = mean_value_jacobian(
        lambda z: auto._df(z, PVTOL_HOVER, PVTOL_PARAMS), x, np.zeros(6))
    dF = pvtol_model_update(0, x, PVTOL_HOVER, PVTOL_PARAMS)
    plain = M + np.outer(dF - M @ x, x / (x @ x))
    Q = np.diag([10.0, 10.0, 10.0, 1.0, 1.0, 1.0])
    assert not A[:, :2].any() and plain[:, :2].any()
    ours, theirs = (pointwise_diagnostics(a, B, Q) for a in (A, plain))
    assert ours.stabilizable and theirs.stabilizable
    assert theirs.stabilizability_margin == pytest.approx(
        ours.stabilizability_margin, rel=0.05)


def unicycle_update(t, x, u, params):
    """The kinematic car with inputs (v, omega): no drift at all."""
    return [np.cos(x[2]) * u[0], np.sin(x[2]) * u[0], u[1]]


def test_controllability_can_be_lost_by_any_factorization():
    # a(x) = 0, so A = 0 and (0, B(x)) has rank 2 < 3: the nonholonomic
    # obstruction, which no SDC removes (docs/autosdc.md, Limits)
    auto = sdresys_from_nlsys(ct.nlsys(unicycle_update, states=3, inputs=2))
    for x in STATES[:3]:
        A, B, _ = auto.sdc([x[0], x[1], 0.7])
        assert not A.any()
        assert np.linalg.matrix_rank(ct.ctrb(A, B)) == 2


def regulate_pvtol(model, plant, x0, T=8.0):
    """The SDRE regulator about hover: 'trajgen' with x_d = 0, u_d = u_e."""
    Q = np.diag([10.0, 10.0, 10.0, 1.0, 1.0, 1.0])
    ctrl, loop = sdrectl.create_sdre_iosystem(
        plant, Q, np.eye(2), model=model, feedfwd_pattern="trajgen")
    t = np.linspace(0, T, 161)
    U = np.zeros((8, t.size))
    U[6:] = PVTOL_HOVER[:, None]
    resp = ct.input_output_response(loop, t, U, x0)
    return resp, ctrl


def test_pvtol_sdre_regulator_auto_versus_hand():
    auto = sdresys_from_nlsys(pvtol_nlsys(pvtol_model_update),
                              ueq=PVTOL_HOVER)
    hand = sdresys(lambda x, p: pvtol_hand_A(x, p),
                   lambda x, p: pvtol_hand_B(x, p), states=PVTOL_STATES,
                   inputs=["F1", "F2"], params=PVTOL_PARAMS, name="hand")
    plant = pvtol_nlsys(pvtol_update)       # the example itself, clip and all
    x0 = [2.0, -1.0, 0.3, 0.0, 0.0, 0.0]
    runs = {name: regulate_pvtol(model, plant, x0)
            for name, model in (("auto", auto), ("hand", hand))}
    x_auto = runs["auto"][0].outputs[:6]
    x_hand = runs["hand"][0].outputs[:6]
    assert np.abs(x_auto[:, -1]).max() < 0.01 * np.abs(x0).max()
    assert np.abs(x_auto[:, 0] - x0).max() == 0
    # the models agree to central-difference accuracy, and so do the loops
    np.testing.assert_allclose(x_auto, x_hand, rtol=0, atol=1e-6)
    assert runs["auto"][1].log.summary()["all_ok"]


# python-control's examples/vehicle.py `_vehicle_update`, verbatim
def vehicle_update(t, x, u, params):
    b = params.get('wheelbase', 3.)             # get parameter values
    dx = np.array([
        np.cos(x[2]) * u[0],
        np.sin(x[2]) * u[0],
        (u[0]/b) * np.tan(u[1])
    ])
    return dx


def vehicle_with_actuators(t, x, u, params):
    """The vehicle with its inputs (v, delta) made states, driven by the
    acceleration and the steering rate: control-affine."""
    return np.concatenate([vehicle_update(t, x[:3], x[3:], params), u])


VEHICLE_STATES = ["x", "y", "theta", "v", "delta"]
WHEELBASE = 3.0


def vehicle_nlsys():
    return ct.nlsys(vehicle_with_actuators, None, states=VEHICLE_STATES,
                    inputs=["a", "ddelta"], params={"wheelbase": WHEELBASE},
                    name="vehicle")


def vehicle_hand_A(x, p):
    """v cos(theta) = cos(theta) v, v sin(theta) = (v sinc theta) theta,
    v tan(delta) / b = (v / b) (tan(delta) / delta) delta."""
    th, v, de = x[2], x[3], x[4]
    tanc = np.tan(de) / de if de != 0 else 1.0
    A = np.zeros((5, 5))
    A[0, 3] = np.cos(th)
    A[1, 2] = v * np.sinc(th / np.pi)
    A[2, 4] = v * tanc / p["wheelbase"]
    return A


def vehicle_B(x, p):
    return np.vstack([np.zeros((3, 2)), np.eye(2)])


def lane_change(t, v0=10.0, width=3.0, t1=2.0, t2=6.0):
    """x_d, u_d of the vehicle with actuators along a straight road at
    speed v0 with a lane change of `width` between t1 and t2: the flat
    outputs x = v0 t and y (a degree-7 smoothstep, so that the steering rate
    is continuous) and their derivatives, mapped to the states."""
    T = t2 - t1
    s = np.clip((t - t1) / T, 0.0, 1.0)
    y = width * (35 * s**4 - 84 * s**5 + 70 * s**6 - 20 * s**7)
    dy = width * (140 * s**3 - 420 * s**4 + 420 * s**5 - 140 * s**6) / T
    ddy = width * (420 * s**2 - 1680 * s**3 + 2100 * s**4 - 840 * s**5) / T**2
    dddy = width * (840 * s - 5040 * s**2 + 8400 * s**3 - 4200 * s**4) / T**3
    v = np.hypot(v0, dy)
    theta = np.arctan2(dy, v0)
    q = WHEELBASE * v0 * ddy / v**3             # tan(delta) = b * curvature
    dv = dy * ddy / v
    ddelta = WHEELBASE * v0 * (dddy * v - 3 * dv * ddy) / v**4 / (1 + q**2)
    xd = np.vstack([v0 * t, y, theta, v, np.arctan(q)])
    return xd, np.vstack([dv, ddelta])


def test_the_vehicle_of_the_example_is_not_control_affine_in_its_inputs():
    sys = ct.nlsys(vehicle_update, None, states=["x", "y", "theta"],
                   inputs=["v", "delta"], name="vehicle")
    with pytest.raises(SDREArgumentError,
                       match=r"vehicle is not control-affine: .* in "
                             r"\['theta'\] .*make the input a state whose "
                             r"rate is the new input"):
        sdresys_from_nlsys(sys)


def test_the_lane_change_reference_is_a_trajectory_of_the_vehicle():
    t = np.linspace(0, 8, 801)
    xd, ud = lane_change(t)
    resp = ct.input_output_response(vehicle_nlsys(), t, ud, xd[:, 0],
                                    solve_ivp_kwargs={"rtol": 1e-9,
                                                      "atol": 1e-9})
    # open loop, so the errors of the linear input interpolation integrate
    assert np.abs(resp.states - xd).max() < 5e-3
    assert np.abs(xd[1, -1] - 3.0) < 1e-12 and np.abs(xd[4]).max() > 0.01


def test_vehicle_lane_change_sdre_tracker_auto_versus_hand():
    sys = vehicle_nlsys()
    auto = sdresys_from_nlsys(sys)
    assert auto.derivative == "complex"
    hand = sdresys(vehicle_hand_A, vehicle_B, states=VEHICLE_STATES,
                   inputs=["a", "ddelta"], params={"wheelbase": WHEELBASE},
                   name="hand")
    t = np.linspace(0, 8, 161)
    xd, ud = lane_change(t)
    x0 = xd[:, 0] + [0.0, 0.5, 0.0, 0.0, 0.0]   # half a metre off the lane
    errors = {}
    for model in (auto, hand):
        assert model.check_sdc(x0) < 1e-14 if model is auto else True
        ctrl, loop = sdrectl.create_sdre_iosystem(
            sys, np.diag([1.0, 10.0, 10.0, 1.0, 1.0]), np.eye(2),
            model=model, feedfwd_pattern="trajgen")
        resp = ct.input_output_response(loop, t, np.vstack([xd, ud]), x0)
        errors[model.name] = np.abs(resp.outputs[:5] - xd)
        assert ctrl.log.summary()["all_ok"]
    for name, e in errors.items():
        assert e[1, 0] == 0.5 and e[1, -1] < 0.02, name    # lateral error
        assert e[:, t > 4].max() < 0.1, name


def held_at_two_radians():
    sys = pendulum_nlsys()
    x_e, u_e = ct.find_eqpt(sys, [2.0, 0.3], [5.0], ix=[0])
    return sdresys_from_nlsys(sys, x_e, u_e)


@pytest.mark.filterwarnings("ignore:number of constraints")
@pytest.mark.parametrize("make", [
    lambda m: sdrectl.sdre_regulator(m, Q=np.eye(2), R=1.0),
    lambda m: sdrectl.sdre_tracker(m, Q=1.0, R=1.0, H=[[1.0, 0.0]]),
], ids=["regulator", "refgain"])
def test_laws_that_assume_the_origin_refuse_a_model_factored_elsewhere(make):
    """u = -K(x) x regulates a model factored about x_e to the wrong point:
    refused, pointing at the 'trajgen' law about x_e."""
    with pytest.raises(SDREArgumentError,
                       match=r"factored about x_e = \[2\.0.*'trajgen'.*x_d = model\.xeq"):
        make(held_at_two_radians())


@pytest.mark.filterwarnings("ignore:number of constraints")
def test_trajgen_and_origin_factored_models_are_still_accepted():
    sdrectl.sdre_regulator(sdresys_from_nlsys(pendulum_nlsys()), Q=np.eye(2),
                           R=1.0)
    sdrectl.sdre_tracker(held_at_two_radians(), Q=np.eye(2), R=1.0,
                         feedfwd_pattern="trajgen")
