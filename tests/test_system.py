"""Tests of sdrectl.system: SDRESystem as a python-control system."""

import pickle
import re
import warnings

import numpy as np
import pytest
import scipy.sparse
import control as ct

import sdrectl
from sdrectl import SDRESystem, sdresys


def pendulum(**kwargs):
    """theta'' = -(g/l) sin(theta) - c omega + u, SDC via sinc."""
    def A(x, p):
        return [[0.0, 1.0], [-p["g"] / p["l"] * np.sinc(x[0] / np.pi), -p["c"]]]

    def f(x, p):
        return [x[1], -p["g"] / p["l"] * np.sin(x[0]) - p["c"] * x[1]]

    return sdresys(A, lambda x, p: [[0.0], [1.0]], f=f,
                   params={"g": 9.81, "l": 1.0, "c": 0.1},
                   states=["theta", "omega"], inputs=["tau"],
                   name="pendulum", **kwargs)


class Pendulum(SDRESystem):
    """The same pendulum, written as a subclass overriding methods."""

    def __init__(self):
        super().__init__(params={"g": 9.81, "l": 1.0, "c": 0.1},
                         states=["theta", "omega"], inputs=["tau"],
                         name="pendulum_cls")

    def sdc_A(self, x, p):
        return np.array([[0.0, 1.0],
                         [-p["g"] / p["l"] * np.sinc(x[0] / np.pi), -p["c"]]])

    def sdc_B(self, x, p):
        return np.array([[0.0], [1.0]])

    def sdc_f(self, x, p):
        return np.array([x[1], -p["g"] / p["l"] * np.sin(x[0]) - p["c"] * x[1]])


@pytest.mark.parametrize("make", [pendulum, Pendulum])
def test_update_is_sdc_product_and_matches_drift(make):
    sys = make()
    rng = np.random.default_rng(0)
    for _ in range(5):
        x, u = rng.normal(size=2), rng.normal(size=1)
        A, B, C = sys.sdc(x)
        np.testing.assert_array_equal(sys.dynamics(0, x, u), A @ x + B @ u)
        np.testing.assert_array_equal(sys.output(0, x, u), x)
        assert sys.check_sdc(x) < 1e-14


def test_sdc_returns_named_triple_and_merges_params():
    sys = pendulum()
    sdc = sys.sdc([0.0, 0.0], params={"l": 2.0})
    assert isinstance(sdc, sdrectl.SDC)
    assert sdc.A[1, 0] == pytest.approx(-9.81 / 2.0)
    assert sys.sdc([0.0, 0.0]).A[1, 0] == pytest.approx(-9.81)


def test_output_map_C():
    sys = sdresys(lambda x, p: [[0, 1], [-1, 0]], lambda x, p: [[0], [1]],
                  C=lambda x, p: [[1.0 + x[1] ** 2, 0.0]],
                  states=2, inputs=1, outputs=["y"])
    assert sys.output(0, [2.0, 3.0], [0]) == pytest.approx([20.0])
    assert sys.output_labels == ["y"]


def test_check_sdc_detects_a_wrong_factorisation():
    sys = sdresys(lambda x, p: [[2 * x[0]]], lambda x, p: [[1.0]],
                  f=lambda x, p: [x[0] ** 2], states=1, inputs=1)
    assert sys.check_sdc([3.0]) == pytest.approx(9.0)


def test_works_with_python_control_functions():
    sys = pendulum()
    lin = ct.linearize(sys, [0, 0], [0])
    np.testing.assert_allclose(lin.A, [[0, 1], [-9.81, -0.1]], atol=1e-6)
    eq = ct.find_eqpt(sys, [0.2, 0.0], [0.0])
    np.testing.assert_allclose(eq.states, [0, 0], atol=1e-8)
    t = np.linspace(0, 2, 201)
    resp = ct.input_output_response(sys, t, 0, [0.5, 0.0],
                                    solve_ivp_kwargs=dict(rtol=1e-10,
                                                          atol=1e-12))
    ref = ct.input_output_response(
        ct.nlsys(lambda t, x, u, p: sys.sdc_f(x, sys.params), None,
                 states=2, inputs=1), t, 0, [0.5, 0.0],
        solve_ivp_kwargs=dict(rtol=1e-10, atol=1e-12))
    np.testing.assert_allclose(resp.states, ref.states, atol=1e-8)


def test_interconnect_with_linear_blocks():
    sys = pendulum()
    k = ct.ss([], [], [], [[-4.0, -2.0]], inputs=["theta", "omega"],
              outputs=["tau"], name="pd")
    loop = ct.interconnect([sys, k], outputs=["theta"])
    resp = ct.input_output_response(loop, np.linspace(0, 10, 101),
                                    initial_state=[1.0, 0.0])
    assert abs(np.ravel(resp.outputs)[-1]) < 1e-3


def test_discrete_time_system():
    sys = sdresys(lambda x, p: [[0.5 * np.cos(x[0])]], lambda x, p: [[1.0]],
                  states=1, inputs=1, dt=0.1)
    assert ct.isdtime(sys, strict=True)
    resp = ct.input_output_response(sys, np.arange(0, 1.0, 0.1), 0, [1.0])
    x = 1.0
    for _ in range(9):
        x = 0.5 * np.cos(x) * x
    assert resp.states[0, -1] == pytest.approx(x, rel=1e-14)
    assert "x[k+1] = A(x) x + B(x) u" in str(sys)


def test_str_describes_sdc_form_and_params():
    text = str(pendulum())
    assert "SDRESystem" in text and "dx/dt = A(x) x + B(x) u" in text
    assert "'g'" in text


@pytest.mark.parametrize("kwargs, error, match", [
    (dict(A=lambda x, p: [[1.0]], B=lambda x, p: [[1.0]], inputs=1),
     sdrectl.SDREArgumentError, "needs `states`"),
    (dict(A=lambda x, p: [[1.0]], B=lambda x, p: [[1.0]], states=1),
     sdrectl.SDREArgumentError, "needs `inputs`"),
    (dict(B=lambda x, p: [[1.0]], states=1, inputs=1),
     sdrectl.SDREArgumentError, r"needs the SDC matrix A\(x\)"),
    (dict(A=lambda x, p: [[1.0]], states=1, inputs=1),
     sdrectl.SDREArgumentError, r"needs the SDC matrix B\(x\)"),
    (dict(A=[[1.0]], B=lambda x, p: [[1.0]], states=1, inputs=1),
     sdrectl.SDREArgumentError, "`A` must be a callable"),
    (dict(A=lambda x, p: [[1.0]], B=lambda x, p: [[1.0]],
          C=lambda x, p: [[1.0]], states=1, inputs=1),
     sdrectl.SDREArgumentError, "needs `outputs`"),
    (dict(A=lambda x, p: [[1.0]], B=lambda x, p: [[1.0]], states=1,
          inputs=1, outputs=2),
     sdrectl.SDREDimensionError, "outputs are the 1 states"),
])
def test_bad_construction(kwargs, error, match):
    with pytest.raises(error, match=match):
        SDRESystem(**kwargs)


def test_bad_construction_errors_are_python_control_errors():
    with pytest.raises(ct.ControlArgument):
        SDRESystem(A=lambda x, p: [[1.0]], B=lambda x, p: [[1.0]], inputs=1)


@pytest.mark.parametrize("A, B, match", [
    (lambda x, p: np.eye(3), lambda x, p: [[0], [1]],
     r"A\(x\) must return an array of shape \(2, 2\); received shape \(3, 3\)"),
    (lambda x, p: np.eye(2), lambda x, p: [[0, 1], [1, 0]],
     r"B\(x\) must return an array of shape \(2, 1\); received shape \(2, 2\)"),
])
def test_callable_returning_wrong_shape(A, B, match):
    sys = sdresys(A, B, states=2, inputs=1)
    with pytest.raises(sdrectl.SDREDimensionError, match=match):
        sys.sdc([0.0, 0.0])
    with pytest.raises(ct.ControlDimension, match=match):
        sys.dynamics(0, [0.0, 0.0], [0.0])


@pytest.mark.parametrize("x, error, match", [
    ([np.nan, 0.0], sdrectl.SDREArgumentError, r"entries \[0\] are \[nan\]"),
    ([0.0, np.inf], sdrectl.SDREArgumentError, r"entries \[1\] are \[inf\]"),
    ([0.0, 0.0, 0.0], sdrectl.SDREDimensionError, "must have 2 entries; received 3"),
])
def test_bad_state(x, error, match):
    sys = pendulum()
    with pytest.raises(error, match=match):
        sys.sdc(x)
    with pytest.raises(error, match=match):
        sys.dynamics(0, x, [0.0])


def test_check_sdc_without_drift_is_a_clear_error():
    sys = sdresys(lambda x, p: [[1.0]], lambda x, p: [[1.0]], states=1,
                  inputs=1, name="nodrift")
    with pytest.raises(sdrectl.SDREArgumentError, match="needs the true drift"):
        sys.check_sdc([1.0])


def test_unnamed_states_give_outputs_with_the_state_names():
    sys = sdresys(lambda x, p: -np.eye(3), lambda x, p: np.ones((3, 1)),
                  states=3, inputs=1)
    assert sys.state_labels == ["x[0]", "x[1]", "x[2]"]
    assert sys.output_labels == sys.state_labels


# --- non-finite and malformed SDC matrices (issue 13) ----------------------
def _nan_at_large_x(x, p):
    """A(x) that breaks down for x > 1 (as a real model might)."""
    return [[np.nan if x[0] > 1.0 else -1.0]]


def _one(x, p):
    return [[1.0]]


def _inf_B(x, p):
    return [[np.inf]]


@pytest.mark.parametrize("A, B, C, name", [
    (_nan_at_large_x, _one, None, "A(x)"),
    (_one, _inf_B, None, "B(x)"),
    (_one, _one, lambda x, p: [[np.nan]], "C(x)"),
])
def test_non_finite_sdc_matrix_names_callable_and_state(A, B, C, name):
    sys = sdresys(A, B, C, states=1, inputs=1, outputs=1, name="bad")
    for call in (lambda: sys.sdc([2.0]),
                 lambda: sys._evaluate(np.array([2.0]), sys.params)):
        with pytest.raises(sdrectl.SDCEvaluationError,
                           match=rf"bad: {re.escape(name)} returned NaN or inf "
                                 r"at the finite state x = \[2\.\]") as err:
            call()
        assert err.value.callable_name == name
        np.testing.assert_array_equal(err.value.state, [2.0])
        assert err.value.system == "bad"
    if name == "C(x)":
        with pytest.raises(sdrectl.SDCEvaluationError, match=r"C\(x\)"):
            sys.output(0, [2.0], [0.0])
    else:
        with pytest.raises(sdrectl.SDCEvaluationError,
                           match=rf"{re.escape(name)} returned NaN") as err:
            sys.dynamics(0, [2.0], [1.0])
        assert err.value.callable_name == name


def test_sdc_evaluation_error_is_a_domain_error_and_pickles():
    # the controllers route SDCDomainError through their failure policy
    err = sdrectl.SDCEvaluationError("msg", state=[1.0, 2.0],
                                     callable_name="A(x)", system="s")
    assert isinstance(err, sdrectl.SDCDomainError)
    assert isinstance(err, ArithmeticError) and isinstance(err, sdrectl.SDREError)
    back = pickle.loads(pickle.dumps(err))
    assert str(back) == "msg" and back.callable_name == "A(x)"
    np.testing.assert_array_equal(back.state, [1.0, 2.0])


@pytest.mark.parametrize("A, B", [
    ([[1e308, 1e308], [0.0, 1.0]], [[1e308], [0.0]]),   # sums overflow
    ([[1e308, 0.0], [0.0, 1.0]], [[1e308], [1e308]]),
    ([[-1e308, -1e308], [0.0, 0.0]], [[1e308], [1e308]]),  # inf - inf
])
def test_finite_sdc_whose_entries_overflow_a_sum_is_accepted(A, B):
    # the finiteness test at the controller entry must be exact and quiet:
    # a cheaper sum of the entries would overflow here (and warn)
    sys = sdresys(lambda x, p: np.array(A), lambda x, p: np.array(B),
                  states=2, inputs=1)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        got = sys._evaluate(np.array([1.0, 2.0]), sys.params, need_C=False)
    np.testing.assert_array_equal(got.A, A)
    np.testing.assert_array_equal(got.B, B)


def test_finite_sdc_still_passes_where_a_is_fine():
    sys = sdresys(_nan_at_large_x, _one, states=1, inputs=1)
    assert sys.dynamics(0, [0.5], [1.0]) == pytest.approx([0.5])


@pytest.mark.filterwarnings("ignore:overflow encountered")
def test_dynamics_overflow_is_not_returned_silently():
    sys = sdresys(lambda x, p: [[1e308]], _one, states=1, inputs=1,
                  name="big")
    with pytest.raises(sdrectl.SDCEvaluationError,
                       match=r"big: A\(x\) x \+ B\(x\) u \(overflow\) returned"):
        sys.dynamics(0, [10.0], [0.0])


@pytest.mark.parametrize("A, error, match", [
    (lambda x, p: [[1.0 + 1.0j]], sdrectl.SDREArgumentError,
     r"A\(x\) must return real values; received dtype complex128"),
    (lambda x, p: np.array([[1.0 + 0.0j]]), sdrectl.SDREArgumentError,
     r"A\(x\) must return real values"),
    (lambda x, p: [[1.0], [1.0, 2.0]], sdrectl.SDREDimensionError,
     r"A\(x\) must return a rectangular array; received a ragged list"),
    (lambda x, p: scipy.sparse.csr_matrix([[1.0]]), sdrectl.SDREArgumentError,
     r"A\(x\) must return a dense array; received a scipy.sparse csr_matrix"),
    (lambda x, p: "1.0", sdrectl.SDREArgumentError,
     r"A\(x\) must return a real array; received the string '1.0'"),
    (lambda x, p: [["a"]], sdrectl.SDREArgumentError,
     r"A\(x\) must return an array of real numbers; received dtype <U1"),
    (lambda x, p: np.array([[object()]]), sdrectl.SDREArgumentError,
     r"A\(x\) must return an array of real numbers; received dtype object"),
])
def test_malformed_a_names_the_argument(A, error, match):
    sys = sdresys(A, _one, states=1, inputs=1, name="mal")
    with warnings.catch_warnings():
        warnings.simplefilter("error")          # no ComplexWarning cast
        with pytest.raises(error, match="mal: " + match):
            sys.sdc([1.0])
        with pytest.raises(error, match=match):
            sys.dynamics(0, [1.0], [0.0])


@pytest.mark.parametrize("kwargs, match", [
    (dict(states=0, inputs=1), r"`states` must be an int >= 1 .* received 0"),
    (dict(states=-1, inputs=1), r"`states` must be an int >= 1 .* received -1"),
    (dict(states=[], inputs=1), r"`states` must be .* received \[\]"),
    (dict(states=2.0, inputs=1), r"`states` must be an int >= 1 .* \(float\)"),
    (dict(states=True, inputs=1), r"`states` must be an int >= 1 .* \(bool\)"),
    (dict(states=1, inputs=0), r"`inputs` must be an int >= 1 .* received 0"),
    (dict(states=1, inputs=-2), r"`inputs` must be an int >= 1 .* received -2"),
])
def test_signal_counts_must_be_positive(kwargs, match):
    with pytest.raises(sdrectl.SDREArgumentError, match=match):
        SDRESystem(A=_one, B=_one, **kwargs)


@pytest.mark.parametrize("f, error, match", [
    (lambda x, p: [np.nan], sdrectl.SDCEvaluationError,
     r"f\(x\) returned NaN or inf at the finite state x = \[1\.\]"),
    (lambda x, p: [1e308], sdrectl.SDCEvaluationError,
     r"A\(x\) x - f\(x\) returned NaN or inf"),
    (lambda x, p: [1j], sdrectl.SDREArgumentError, r"f\(x\) must return real"),
    (lambda x, p: [1.0, 2.0], sdrectl.SDREDimensionError,
     r"f\(x\) must return 1 entries; received shape \(2,\)"),
])
@pytest.mark.filterwarnings("ignore:overflow encountered")
def test_check_sdc_never_returns_nan(f, error, match):
    sys = sdresys(lambda x, p: [[-1e308]], _one, f=f, states=1, inputs=1)
    with pytest.raises(error, match=match):
        sys.check_sdc([1.0])


@pytest.mark.parametrize("u, error, match", [
    ([1.0, 2.0], sdrectl.SDREDimensionError,
     r"pendulum: input `u` must have 1 entries \['tau'\]; received 2"),
    ([], sdrectl.SDREDimensionError, r"input `u` must have 1 entries"),
    ([np.nan], sdrectl.SDREArgumentError,
     r"pendulum: input `u` must be finite; entries \[0\] are \[nan\]"),
    (["a"], sdrectl.SDREArgumentError,
     r"input `u` must be a vector of 1 real numbers"),
])
def test_dynamics_rejects_bad_input(u, error, match):
    with pytest.raises(error, match=match):
        pendulum().dynamics(0, [0.1, 0.0], u)


def test_output_rejects_non_finite_state():
    with pytest.raises(sdrectl.SDREArgumentError, match="must be finite"):
        pendulum().output(0, [np.nan, 0.0], [0.0])


# --- pickling (issue 10 prerequisite) --------------------------------------
def _pend_A(x, p):
    return [[0.0, 1.0], [-p["g"] / p["l"] * np.sinc(x[0] / np.pi), -p["c"]]]


def _pend_B(x, p):
    return [[0.0], [1.0 + 0.1 * x[1] ** 2]]


def _pend_f(x, p):
    return [x[1], -p["g"] / p["l"] * np.sin(x[0]) - p["c"] * x[1]]


@pytest.mark.parametrize("make", [
    lambda: sdresys(_pend_A, _pend_B, f=_pend_f, params={"g": 9.81, "l": 1.0,
                                                         "c": 0.1},
                    states=["theta", "omega"], inputs=["tau"], name="p"),
    Pendulum,
])
def test_pickle_round_trip_is_bit_identical(make):
    sys = make()
    back = pickle.loads(pickle.dumps(sys))
    assert type(back) is type(sys) and back.name == sys.name
    assert back.params == sys.params and back.state_labels == sys.state_labels
    rng = np.random.default_rng(1)
    for _ in range(5):
        x, u = rng.normal(size=2), rng.normal(size=1)
        np.testing.assert_array_equal(back.dynamics(0, x, u),
                                      sys.dynamics(0, x, u))
        for a, b in zip(back.sdc(x), sys.sdc(x)):
            np.testing.assert_array_equal(a, b)
        assert back.check_sdc(x) == sys.check_sdc(x)


def test_input_subset_keeps_the_columns_of_b_and_everything_else():
    from sdrectl.system import _InputSubsetSystem
    full = SDRESystem(_pend_A, lambda x, p: [[0.0, 0.5, 0.0], [1.0, 0.2, x[0]]],
                      C=lambda x, p: np.eye(2), params={"g": 9.81, "l": 1.0,
                                                         "c": 0.1},
                      states=["theta", "omega"], inputs=["tau", "d", "e"],
                      outputs=["theta", "omega"], name="full")
    sub = _InputSubsetSystem(full, [2, 0])
    assert sub.input_labels == ["e", "tau"] and sub.name == "full"
    assert sub.output_labels == full.output_labels and sub.params == full.params
    x = np.array([0.3, -0.1])
    np.testing.assert_array_equal(sub.sdc(x).B, [[0.0, 0.0], [0.3, 1.0]])
    np.testing.assert_array_equal(sub.sdc(x).A, full.sdc(x).A)
    np.testing.assert_array_equal(sub.dynamics(0, x, [2.0, 1.0]),
                                  full.dynamics(0, x, [1.0, 0.0, 2.0]))
    plain = sdresys(_pend_A, _pend_B, params={"g": 9.81, "l": 1.0, "c": 0.1},
                    states=["theta", "omega"], inputs=["tau"], name="p")
    back = pickle.loads(pickle.dumps(_InputSubsetSystem(plain, [0])))
    assert back.input_labels == ["tau"]
    np.testing.assert_array_equal(back.sdc(x).B, plain.sdc(x).B)


@pytest.mark.parametrize("kwargs, match", [
    (dict(params="abc"), r"params must be a dict of parameter values or "
                         r"None; received 'abc' \(str\)"),
    (dict(params=[1, 2]), r"params must be a dict .*received \[1, 2\]"),
    (dict(name=123), r"name must be a str or None; received 123 \(int\)"),
    (dict(dt="x"), r"dt must be 0 \(continuous time\), a positive sample "
                   r"time, True \(discrete, unspecified\) or None; received "
                   r"'x'"),
    (dict(dt=-1), r"dt must be 0 .*received -1"),
    (dict(dt=np.nan), r"dt must be 0 .*received nan"),
    (dict(dt=False), r"dt must be 0 .*received False"),
])
def test_bad_constructor_arguments_raise_a_control_argument(kwargs, match):
    """They raised AttributeError, TypeError or ValueError from
    python-control, or (params=[1, 2]) were accepted."""
    with pytest.raises(sdrectl.SDREArgumentError, match=match) as info:
        sdresys(_pend_A, _pend_B, states=["theta", "omega"],
                inputs=["tau"], **kwargs)
    assert isinstance(info.value, ct.ControlArgument)


@pytest.mark.parametrize("dt", [0, 0.1, True, None])
def test_python_control_timebases_are_kept(dt):
    sys = sdresys(_pend_A, _pend_B, states=["theta", "omega"], inputs=["tau"],
                  params={"g": 9.81, "l": 1.0, "c": 0.1}, dt=dt)
    assert sys.dt is dt or sys.dt == dt
