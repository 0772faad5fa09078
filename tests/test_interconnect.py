"""sdrectl.interconnect: ct.interconnect whose static signals are computed
once per (t, x, u), with bit-identical responses."""

import pickle

import numpy as np
import pytest
import control as ct

import sdrectl
from sdrectl.interconnect import ReusingInterconnectedSystem, interconnect


class CountingGain:
    """Static output ``-k u`` (k from params), counting its evaluations."""

    def __init__(self):
        self.calls = 0

    def __call__(self, t, x, u, params):
        self.calls += 1
        return -params.get("k", 2.0) * np.asarray(u) + 0.1 * np.sin(t)


def logistic_step(t, x, u, params):
    return x + 0.1 * (x ** 2 - x + u[0])


def state_output(t, x, u, params):
    return x


def no_update(t, x, u, params):
    return np.zeros(0)


def discrete_loop(join, gain):
    plant = ct.nlsys(logistic_step, state_output,
                     inputs="u", outputs="y", states="y", dt=0.1,
                     name="plant")
    ctrl = ct.nlsys(no_update, gain, inputs="y", outputs="u", dt=0.1,
                    params={}, states=0,
                    name="ctrl")
    return join([plant, ctrl], outputs=["y", "u"])


def continuous_loop(join, gain):
    plant = ct.nlsys(lambda t, x, u, p: -x ** 3 + u[0], None, inputs="u",
                     outputs="y", states="y", name="plant")
    ctrl = ct.nlsys(None, gain, inputs="y", outputs="u", params={},
                    name="ctrl")
    return join([plant, ctrl], outputs=["y", "u"])


def respond(system, timepts, **kwargs):
    return ct.input_output_response(system, timepts, X0=0.5, **kwargs)


@pytest.mark.parametrize("build, timepts", [
    (discrete_loop, np.arange(0.0, 3.0, 0.1)),
    (continuous_loop, np.linspace(0.0, 3.0, 31)),
])
def test_the_response_is_python_controls_bit_for_bit(build, timepts):
    plain_gain, reusing_gain = CountingGain(), CountingGain()
    plain = respond(build(ct.interconnect, plain_gain), timepts)
    reusing = respond(build(interconnect, reusing_gain), timepts)
    assert np.array_equal(plain.outputs, reusing.outputs)
    assert np.array_equal(plain.states, reusing.states)
    assert reusing_gain.calls <= plain_gain.calls


def test_a_discrete_simulation_evaluates_each_block_half_as_often():
    plain_gain, reusing_gain = CountingGain(), CountingGain()
    timepts = np.arange(0.0, 3.0, 0.1)
    respond(discrete_loop(ct.interconnect, plain_gain), timepts)
    respond(discrete_loop(interconnect, reusing_gain), timepts)
    assert reusing_gain.calls * 2 <= plain_gain.calls


def test_new_parameters_are_not_answered_from_the_last_point():
    gain = CountingGain()
    system = discrete_loop(interconnect, gain)
    timepts = np.array([0.0, 0.1])
    first = respond(system, timepts, params={"k": 2.0})
    second = respond(system, timepts, params={"k": 5.0})
    plain = respond(discrete_loop(ct.interconnect, CountingGain()), timepts,
                    params={"k": 5.0})
    assert not np.array_equal(first.outputs, second.outputs)
    assert np.array_equal(second.outputs, plain.outputs)


def test_a_state_of_another_dtype_with_the_same_bytes_is_not_a_hit():
    system = discrete_loop(interconnect, CountingGain())
    system._update_params({})
    x_float = np.array([1.0])
    x_int = x_float.view(np.int64).copy()        # the same eight bytes
    u = np.zeros(0)
    assert x_float.tobytes() == x_int.tobytes()
    first = system._compute_static_io(0.0, x_float, u)[1]
    second = system._compute_static_io(0.0, x_int, u)[1]
    assert not np.array_equal(first, second)


def test_the_returned_signals_are_the_callers_to_modify():
    system = discrete_loop(interconnect, CountingGain())
    system._update_params({})
    x, u = np.array([0.3]), np.zeros(0)
    ulist, ylist = system._compute_static_io(0.0, x, u)
    expected = ylist.copy()
    ylist[:] = np.nan
    ulist[:] = np.nan
    again = system._compute_static_io(0.0, x, u)
    assert np.array_equal(again[1], expected)


def test_it_pickles_without_its_remembered_signals():
    system = discrete_loop(interconnect, CountingGain())
    timepts = np.arange(0.0, 1.0, 0.1)
    before = respond(system, timepts)
    assert system._static_io is not None
    clone = pickle.loads(pickle.dumps(system))
    assert type(clone) is ReusingInterconnectedSystem
    assert clone._static_io is None
    assert np.array_equal(respond(clone, timepts).outputs, before.outputs)


def test_a_linear_interconnection_is_returned_as_python_control_builds_it():
    P = ct.ss([[-1.0]], [[1.0]], [[1.0]], [[0.0]], inputs="u", outputs="y",
              name="P")
    K = ct.ss([[-10.0]], [[1.0]], [[-20.0]], [[0.0]], inputs="v", outputs="u",
              name="K")
    system = interconnect([P, K], inputs="v", outputs="y")
    assert type(system) is type(ct.interconnect([P, K], inputs="v",
                                                outputs="y"))
    assert not isinstance(system, ReusingInterconnectedSystem)


def test_the_errors_are_python_controls():
    plant = ct.nlsys(lambda t, x, u, p: -x, None, inputs="u", outputs="y",
                     states=1, name="plant")
    with pytest.raises(ValueError) as ours:
        interconnect([plant], connections=[["plant.u", "nowhere.y"]])
    with pytest.raises(ValueError) as theirs:
        ct.interconnect([plant], connections=[["plant.u", "nowhere.y"]])
    assert str(ours.value) == str(theirs.value)


def test_it_is_exported_at_the_top_level():
    assert sdrectl.interconnect is interconnect


def test_the_paper_loop_uses_it_and_the_tracker_solves_once_per_step():
    from sdrectl.paper import loop
    lp = loop.build_loop("nominal", diagnostics=False)
    assert isinstance(lp.system, ReusingInterconnectedSystem)
    lp.tracker.reset()
    timepts = loop._time_grid(0.2, loop.PAPER_DT)
    response = ct.input_output_response(
        lp.system, timepts, X0=loop.initial_state(lp.plant, lp.reading))
    assert lp.tracker.nsolves == timepts.size
    assert lp.tracker.nevals <= 3 * timepts.size
    plain = loop.build_loop("nominal", diagnostics=False)
    plain_system = ct.interconnect(
        [plain.sim_plant, plain.tracker, plain.reference],
        outputs=lp.system.output_labels)
    expected = ct.input_output_response(
        plain_system, timepts, X0=loop.initial_state(lp.plant, lp.reading))
    assert np.array_equal(response.outputs, expected.outputs)


def test_create_sdre_iosystem_joins_its_loop_with_it():
    plant = sdrectl.sdresys(pendulum_a, pendulum_b, states=["theta", "omega"],
                            inputs=["tau"], name="pendulum")
    ctrl, clsys = sdrectl.create_sdre_iosystem(plant, np.eye(2), 1.0, dt=0.05)
    assert isinstance(clsys, ReusingInterconnectedSystem)
    timepts = np.arange(0.0, 1.0, 0.05)
    response = ct.input_output_response(clsys, timepts, X0=[0.4, 0.0])
    solves = ctrl.nsolves
    ctrl.reset()
    plain = ct.interconnect([clsys.syslist[0], ctrl],
                            outputs=clsys.output_labels)
    expected = ct.input_output_response(plain, timepts, X0=[0.4, 0.0])
    assert np.array_equal(response.outputs, expected.outputs)
    assert solves == ctrl.nsolves == timepts.size


def pendulum_a(x, params):
    theta = x[0]
    sinc = np.sin(theta) / theta if theta != 0.0 else 1.0
    return [[0.0, 1.0], [9.81 * sinc, -0.1]]


def pendulum_b(x, params):
    return [[0.0], [1.0]]
