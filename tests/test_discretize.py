"""Tests of sdrectl.discretize (zero-order hold + fixed-step integrators)."""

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
