"""Tests of sdrectl.discretize (zero-order hold + fixed-step integrators)."""

import pickle
import re
import warnings

import numpy as np
import pytest
import control as ct

import sdrectl
from sdrectl import discretize


def decay():
    return ct.nlsys(lambda t, x, u, p: -p["a"] * x + u, None, states=["x"],
                    inputs=["u"], outputs=["x"], params={"a": 1.0},
                    name="decay")


@pytest.mark.parametrize("method, substeps, order", [
    ("euler", 1, 1), ("heun", 1, 2), ("rk4", 1, 4), ("rk4", 4, 4),
])
def test_convergence_order(method, substeps, order):
    # Error of one step against exp(-h) shrinks like h**(order + 1).
    errors = []
    for dt in (0.1, 0.05):
        d = discretize(decay(), dt, method=method, substeps=substeps)
        x1 = d.dynamics(0, [1.0], [0.0])[0]
        errors.append(abs(x1 - np.exp(-dt)))
    assert np.log2(errors[0] / errors[1]) == pytest.approx(order + 1, abs=0.15)


def test_zero_order_hold_of_input():
    d = discretize(decay(), 0.5, method="rk4", substeps=50)
    # xdot = -x + u with u held at 2 from x = 0: x = 2 (1 - exp(-t))
    assert d.dynamics(0, [0.0], [2.0])[0] == pytest.approx(
        2 * (1 - np.exp(-0.5)), rel=1e-10)


def test_keeps_names_params_and_timebase():
    d = discretize(decay(), 0.01)
    assert ct.isdtime(d, strict=True) and d.dt == 0.01
    assert d.state_labels == ["x"] and d.input_labels == ["u"]
    assert d.output_labels == ["x"]
    assert d.params == {"a": 1.0}
    fast = d.dynamics(0, [1.0], [0.0], params={"a": 10.0})[0]
    assert fast == pytest.approx(np.exp(-0.1), rel=1e-6)
    assert d.continuous.name == "decay"


def test_simulation_matches_exact_solution():
    plant = sdrectl.sdresys(lambda x, p: [[0.0, 1.0], [-4.0, 0.0]],
                            lambda x, p: [[0.0], [1.0]], states=2, inputs=1)
    d = discretize(plant, 0.01, substeps=2)
    t = np.arange(0, 2.0, 0.01)
    resp = ct.input_output_response(d, t, 0, [1.0, 0.0])
    np.testing.assert_allclose(resp.states[0], np.cos(2 * t), atol=1e-8)


@pytest.mark.parametrize("kwargs, match", [
    (dict(dt=0), "dt must be a positive number"),
    (dict(dt=-0.1), "dt must be a positive number"),
    (dict(dt=np.nan), "dt must be a positive number"),
    (dict(dt=0.1, method="rk45"), r"method must be one of \['euler', 'heun', 'rk4'\]"),
    (dict(dt=0.1, substeps=0), "substeps must be a positive int"),
    (dict(dt=0.1, substeps=1.5), "substeps must be a positive int"),
])
def test_bad_arguments(kwargs, match):
    with pytest.raises(sdrectl.SDREArgumentError, match=match):
        discretize(decay(), **kwargs)


def test_rejects_discrete_plant_and_non_systems():
    d = discretize(decay(), 0.1)
    with pytest.raises(sdrectl.SDREArgumentError, match="continuous-time plant"):
        discretize(d, 0.1)
    with pytest.raises(sdrectl.SDREArgumentError, match="NonlinearIOSystem"):
        discretize(lambda x: x, 0.1)


@pytest.mark.parametrize("dt", ["0.1", None, [0.1], True, np.inf])
def test_dt_must_be_a_number(dt):
    with pytest.raises(sdrectl.SDREArgumentError,
                       match=r"dt must be a positive number of seconds; "
                             rf"received {re.escape(repr(dt))} "):
        discretize(decay(), dt)


@pytest.mark.parametrize("kwargs, error, match", [
    (dict(check_state=[np.nan]), sdrectl.SDREArgumentError,
     r"check_state must be finite; entries \[0\] are \[nan\]"),
    (dict(check_state=[1.0, 2.0]), sdrectl.SDREDimensionError,
     r"check_state must have 1 entries \['x'\]; received 2"),
    (dict(check_state=[1.0], check_input=[1.0, 2.0]), sdrectl.SDREDimensionError,
     r"check_input must have 1 entries \['u'\]; received 2"),
])
def test_bad_check_state(kwargs, error, match):
    with pytest.raises(error, match=match):
        discretize(decay(), 0.1, **kwargs)


# --- step-size (stability) check ----------------------------------------
def _step_warnings(plant, dt, x, u, caplog, **kwargs):
    """Warnings (and sdrectl log records) of the first two steps."""
    caplog.clear()
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        d = discretize(plant, dt, **kwargs)
        with np.errstate(over="ignore", invalid="ignore"):
            x1 = d.dynamics(0, x, u)
            d.dynamics(0, x1, u)
    ours = [w for w in rec if issubclass(w.category, RuntimeWarning)
            and "stability region" in str(w.message)]
    logged = [r for r in caplog.records if r.name == "sdrectl"
              and "stability region" in r.getMessage()]
    return ours, logged


def test_far_too_large_step_warns_once(caplog):
    ours, logged = _step_warnings(decay(), 1e3, [1.0], [0.0], caplog)
    assert len(ours) == 1 and len(logged) == 1      # once per system
    msg = str(ours[0].message)
    assert "rk4 step h = 1000 s is outside the integrator's stability " \
        "region for 'decay'" in msg
    assert "eigenvalue -1" in msg and "|h lambda| = 1e+03" in msg
    assert "substeps >= 360" in msg


@pytest.mark.parametrize("dt, method, substeps, warns", [
    (2.7, "rk4", 1, False),       # |h lambda| = 2.7 < 2.785 (real axis)
    (2.9, "rk4", 1, True),
    (2.9, "rk4", 2, False),
    (1.9, "euler", 1, False),     # euler: stable for h < 2
    (2.1, "euler", 1, True),
    (2.1, "heun", 1, True),
])
def test_stability_region_on_real_axis(dt, method, substeps, warns, caplog):
    ours, logged = _step_warnings(decay(), dt, [1.0], [0.0], caplog,
                                  method=method, substeps=substeps)
    assert bool(ours) == warns and bool(logged) == warns


def oscillator(w=100.0):
    return sdrectl.sdresys(lambda x, p: [[0.0, 1.0], [-w * w, 0.0]],
                           lambda x, p: [[0.0], [1.0]], states=2, inputs=1,
                           name="osc")


@pytest.mark.parametrize("dt, warns", [(0.0282, False), (0.0284, True)])
def test_stability_region_on_imaginary_axis(dt, warns, caplog):
    # RK4 is stable on the imaginary axis for |h lambda| <= 2 sqrt(2)
    ours, _ = _step_warnings(oscillator(), dt, [1.0, 0.0], [0.0], caplog)
    assert bool(ours) == warns


def test_explicit_check_state_warns_at_construction(caplog):
    with pytest.warns(RuntimeWarning, match=r"frozen plant has the "
                      r"eigenvalue .*100j"):
        discretize(oscillator(), 0.05, check_state=[0.0, 0.0])


@pytest.fixture(scope="module")
def rrr2():
    from sdrectl.plants import elastic_2rrr
    plant = elastic_2rrr()
    x0 = plant.initial_state()
    return plant, x0, plant.gravity_torques(x0)


@pytest.mark.parametrize("dt, warns", [(0.01, False), (0.05, True),
                                       (0.5, True)])
def test_2rrr_step_too_large_for_rk4_warns(rrr2, dt, warns, caplog):
    plant, x0, u0 = rrr2
    caplog.clear()
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        d = discretize(plant, dt)
        try:
            d.dynamics(0, x0, u0)
        except sdrectl.SDREError:
            pass
    ours = [str(w.message) for w in rec if "stability region" in str(w.message)]
    assert bool(ours) == warns
    if warns:
        assert "for 'rrr2'" in ours[0] and "dt <= 0.02" in ours[0]


def test_non_finite_step_raises():
    blow = ct.nlsys(lambda t, x, u, p: x * x, None, states=1, inputs=1,
                    outputs=1, name="blow")
    d = discretize(blow, 1.0, check_state=[0.0])   # fine at 0: no warning
    with np.errstate(over="ignore", invalid="ignore"), pytest.raises(
            sdrectl.SDCEvaluationError,
            match=r"blow: rk4 step of h = 1 s from x = \[1\.e\+200\] with u = \[0\.\] "
                  r"gave a non-finite state") as err:
        d.dynamics(0, [1e200], [0.0])
    assert err.value.callable_name == "rk4 step"


@pytest.mark.filterwarnings("ignore:overflow encountered")
def test_overflow_inside_a_step_of_an_sdc_plant_names_the_step():
    # an intermediate RK4 stage overflows: not the plant's "bad state" error
    plant = sdrectl.sdresys(lambda x, p: [[1.0]], lambda x, p: [[1.0]],
                            states=1, inputs=1, name="quad")
    d = discretize(plant, 1.0, check_state=[0.0])
    with np.errstate(over="ignore", invalid="ignore"), pytest.raises(
            sdrectl.SDCEvaluationError,
            match=r"quad: rk4 step of h = 1 s from x = \[1\.e\+308\] .* "
                  r"gave a non-finite state"):
        d.dynamics(0, [1e308], [0.0])   # the last stage state overflows


# --- pickling ------------------------------------------------------------
def _decay_rhs(t, x, u, p):
    return -p["a"] * x + u


def test_pickle_generic_plant():
    plant = ct.nlsys(_decay_rhs, None, states=["x"], inputs=["u"],
                     outputs=["x"], params={"a": 2.0}, name="d2")
    d = discretize(plant, 0.1, method="heun", substeps=3)
    back = pickle.loads(pickle.dumps(d))
    assert back.dt == 0.1 and back.integrator == ("heun", 3)
    assert back.continuous.name == "d2" and back.params == {"a": 2.0}
    assert back.dynamics(0, [1.0], [0.5])[0] == d.dynamics(0, [1.0], [0.5])[0]


def test_pickle_round_trip_of_discretized_2rrr_is_bit_identical(rrr2):
    plant, x0, u0 = rrr2
    d = discretize(plant, 0.01)
    d.dynamics(0, x0, u0)                     # some history before pickling
    back = pickle.loads(pickle.dumps(d))
    assert isinstance(back.continuous, type(plant))
    xa = xb = x0 + 0.01
    u = u0 + 0.5
    for k in range(4):
        xa = d.dynamics(0.01 * k, xa, u)
        xb = back.dynamics(0.01 * k, xb, u)
        np.testing.assert_array_equal(xa, xb)
        np.testing.assert_array_equal(back.output(0, xb, u), d.output(0, xa, u))


# --- the compiled RK4 sample and the lean stages of an SDRESystem ---------
from sdrectl._linalg import HAVE_NUMBA  # noqa: E402
from sdrectl.discretize import ZOHOutput, _rk4  # noqa: E402
from rrr2_states import trajectory_states  # noqa: E402

needs_numba = pytest.mark.skipif(not HAVE_NUMBA, reason="numba missing")


def _python_sample(plant, x, u, h, substeps):
    """The RK4 sample through the plant's checked update (the reference)."""
    params = dict(plant.params)
    for k in range(substeps):
        x = _rk4(plant.updfcn, k * h, x, h, u, params)
    return x


@needs_numba
@pytest.mark.parametrize("gravity_sdc, substeps", [
    ("paper", 1), ("paper", 3), ("norm", 1),
])
def test_compiled_rk4_sample_agrees_with_the_python_stages(
        gravity_sdc, substeps, monkeypatch):
    from sdrectl.plants import elastic_2rrr
    from sdrectl.plants.rrr2 import Elastic2RRR
    plant = elastic_2rrr(gravity_sdc=gravity_sdc, compiled=True)
    d = discretize(plant, 0.01, substeps=substeps)
    calls = []
    original = Elastic2RRR._zoh_step

    def spy(self, *args):
        out = original(self, *args)
        calls.append(out is not None)
        return out

    monkeypatch.setattr(Elastic2RRR, "_zoh_step", spy)
    rng = np.random.default_rng(3)
    for x in trajectory_states(plant, 12, seed=11):
        u = plant.gravity_torques(x) + rng.normal(0, 2.0, 3)
        fast = d.dynamics(0.0, x, u)
        slow = _python_sample(plant, x, u, 0.01 / substeps, substeps)
        scale = np.max(np.abs(slow))
        assert np.max(np.abs(fast - slow)) <= 1e-13 * scale
        assert np.array_equal(d.dynamics(0.0, x, u), fast)   # deterministic
    assert calls and all(calls)               # the kernel took every sample


@pytest.mark.parametrize("compiled", [False] + ([True] if HAVE_NUMBA else []))
def test_lean_sdc_stages_are_bit_identical_to_the_checked_update(
        compiled, monkeypatch):
    # without the kernel (numba missing, SDRECTL_COMPILED=0, or a state it
    # hands back), the stages skip the argument checks but not one operation
    from sdrectl.plants import elastic_2rrr
    from sdrectl.plants.rrr2 import Elastic2RRR
    monkeypatch.setattr(Elastic2RRR, "_zoh_step",
                        lambda self, *args: None)
    plant = elastic_2rrr(compiled=compiled)
    d = discretize(plant, 0.01, substeps=2)
    for x in trajectory_states(plant, 6, seed=2):
        u = plant.gravity_torques(x) + 0.3
        np.testing.assert_array_equal(
            d.dynamics(0.0, x, u), _python_sample(plant, x, u, 0.005, 2))


@pytest.mark.parametrize("compiled", [False] + ([True] if HAVE_NUMBA else []))
@pytest.mark.parametrize("change, error, match", [
    (dict(q_p=[0.3, 1.2, 0.0]), sdrectl.SDCDomainError, "divides column 3"),
    (dict(u=np.nan), sdrectl.SDREArgumentError, "input `u` must be finite"),
])
def test_a_sample_the_kernel_refuses_raises_the_python_error(
        compiled, change, error, match):
    from sdrectl.plants import elastic_2rrr
    plant = elastic_2rrr(compiled=compiled)
    x = plant.initial_state()
    u = plant.gravity_torques(x)
    if "q_p" in change:                  # theta3 = 0: gravity SDC undefined
        x = np.concatenate([change["q_p"], np.zeros(3), change["q_p"],
                            np.zeros(3)])
    else:
        u = np.full(3, change["u"])
    d = discretize(plant, 0.01, check_state=plant.initial_state())
    with pytest.raises(error, match=match):
        d.dynamics(0.0, x, u)


def test_outputs_that_are_the_states_need_no_output_function():
    from sdrectl.plants import elastic_2rrr
    assert discretize(elastic_2rrr(), 0.01).outfcn is None
    assert discretize(decay(), 0.1).outfcn is None
    with_c = sdrectl.sdresys(lambda x, p: [[-1.0, 0], [0, -2.0]],
                             lambda x, p: [[1.0], [0]],
                             lambda x, p: [[1.0, 1.0]], states=2, inputs=1,
                             outputs=["y"], name="c")
    d = discretize(with_c, 0.1)
    assert isinstance(d.outfcn, ZOHOutput)
    assert d.output(0, [1.0, 2.0], [0.0]).tolist() == [3.0]
