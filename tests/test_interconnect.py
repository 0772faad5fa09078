"""sdrectl.interconnect: ct.interconnect whose static signals are computed
once per (t, x, u), in signal-flow order, with bit-identical responses."""

import pickle

import numpy as np
import pytest
import control as ct

import sdrectl
from sdrectl.interconnect import (ReusingInterconnectedSystem,
                                  _evaluation_order, interconnect)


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
    assert lp.tracker.nevals == timepts.size
    names = [block.name for block, *_ in lp.system._order]
    assert names == ["reference", "plant", lp.tracker.name]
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


class Recording:
    """Static output ``scale * u + offset``, recording the inputs it sees."""

    def __init__(self, scale=1.0, offset=0.0):
        self.seen = []
        self.scale, self.offset = scale, offset

    def __call__(self, t, x, u, params):
        self.seen.append(np.array(u, dtype=float))
        return self.scale * np.asarray(u) + self.offset


def static(name, inputs, outputs, fn, dt=0.1):
    return ct.nlsys(None, fn, inputs=inputs, outputs=outputs, dt=dt,
                    name=name)


def reversed_chain(join, fns):
    """c(b(a(v))) with the blocks listed c, b, a: python-control needs a
    pass per block to propagate the signal."""
    a = static("a", "v", "p", fns[0])
    b = static("b", "p", "q", fns[1])
    c = static("c", "q", "w", fns[2])
    return join([c, b, a], inputs="v", outputs=["p", "q", "w"])


def test_a_chain_listed_backwards_is_evaluated_once_per_block():
    plain_fns = [Recording(2.0, 1.0) for _ in range(3)]
    ours_fns = [Recording(2.0, 1.0) for _ in range(3)]
    timepts = np.arange(0.0, 1.0, 0.1)
    v = np.sin(timepts)
    plain = ct.input_output_response(
        reversed_chain(ct.interconnect, plain_fns), timepts, U=v)
    ours = ct.input_output_response(
        reversed_chain(interconnect, ours_fns), timepts, U=v)
    assert np.array_equal(plain.outputs, ours.outputs)
    points = len(ours_fns[0].seen)
    assert [len(f.seen) for f in ours_fns] == [points] * 3
    assert all(len(f.seen) > points for f in plain_fns)


def test_no_block_sees_the_half_propagated_inputs_of_a_first_pass():
    """python-control's first pass feeds every internal signal as zero; in
    signal-flow order the controller only ever sees the plant's output."""
    for join, expect_zeros in ((ct.interconnect, True), (interconnect, False)):
        gain = Recording(-0.5)
        respond(discrete_loop(join, gain), np.arange(0.0, 1.0, 0.1))
        saw_zero = any(np.all(u == 0.0) for u in gain.seen)
        assert saw_zero is expect_zeros


def test_an_algebraic_loop_is_still_python_controls_error():
    def loop(join):
        f = static("f", "y", "u", Recording(0.5, 1.0))
        g = static("g", "u", "y", Recording(0.5))
        return join([f, g], outputs=["u", "y"])
    with pytest.raises(RuntimeError, match="algebraic loop") as theirs:
        ct.input_output_response(loop(ct.interconnect), [0.0, 0.1])
    with pytest.raises(RuntimeError, match="algebraic loop") as ours:
        ct.input_output_response(loop(interconnect), [0.0, 0.1])
    assert str(ours.value) == str(theirs.value)


@pytest.mark.parametrize("build", [discrete_loop, continuous_loop])
def test_a_loop_is_cut_at_its_block_with_states(build):
    system = build(interconnect, CountingGain())
    order = [block.name for block, *_ in _evaluation_order(system)]
    assert order == ["plant", "ctrl"]


def feedthrough_loop(join, with_reference):
    """A plant whose output reads its input (``y = x + u/4``), so the
    one-sweep guess fails, and ``u = sign(y + r) / 10``, which settles
    after a few passes."""
    plant = ct.nlsys(logistic_step, lambda t, x, u, p: x + 0.25 * u[0],
                     inputs="u", outputs="y", states="y", dt=0.1,
                     name="plant")
    gain = lambda t, x, u, p: 0.1 * np.sign([u[0] + u[-1]])  # noqa: E731
    if not with_reference:
        ctrl = static("ctrl", "y", "u", gain)
        return join([plant, ctrl], outputs=["y", "u"])
    ctrl = static("ctrl", ["y", "r"], "u", gain)
    ref = static("ref", [], "r", lambda t, x, u, p: np.zeros(1))
    return join([plant, ctrl, ref], outputs=["y", "u"])


def test_a_cut_block_with_feedthrough_costs_evaluations_not_accuracy():
    timepts = np.arange(0.0, 1.0, 0.1)
    plain = respond(feedthrough_loop(ct.interconnect, True), timepts)
    ours = respond(feedthrough_loop(interconnect, True), timepts)
    assert np.array_equal(plain.outputs, ours.outputs)


def test_sweeps_may_settle_where_python_controls_passes_give_up():
    """Two blocks give python-control three passes, one short here; the
    sweeps find the same fixed point (the three-block loop's answer)."""
    timepts = np.arange(0.0, 1.0, 0.1)
    with pytest.raises(RuntimeError, match="algebraic loop"):
        respond(feedthrough_loop(ct.interconnect, False), timepts)
    ours = respond(feedthrough_loop(interconnect, False), timepts)
    plain = respond(feedthrough_loop(ct.interconnect, True), timepts)
    assert np.array_equal(ours.outputs, plain.outputs)


def test_a_junction_before_the_controller_is_resolved_first():
    """plant -> sensor (static) -> controller: the controller sees each
    point's finished signal once, where python-control's passes also show
    it the half-propagated ones."""
    def build(join, ctrl_fn):
        plant = ct.nlsys(logistic_step, state_output, inputs="u",
                         outputs="y", states="y", dt=0.1, name="plant")
        sensor = static("sensor", "y", "m", Recording(1.0, 0.01))
        ctrl = static("ctrl", "m", "u", ctrl_fn)
        return join([ctrl, plant, sensor], outputs=["y", "u"])
    timepts = np.arange(0.0, 1.0, 0.1)
    plain_ctrl, ours_ctrl = Recording(-0.5), Recording(-0.5)
    plain = respond(build(ct.interconnect, plain_ctrl), timepts)
    ours = respond(build(interconnect, ours_ctrl), timepts)
    assert np.array_equal(plain.outputs, ours.outputs)
    finished = {float(m[0]) for m in ours_ctrl.seen}
    assert len(ours_ctrl.seen) == len(finished) == timepts.size
    assert len(plain_ctrl.seen) > len(ours_ctrl.seen)
