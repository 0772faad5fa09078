"""Tests of sdrectl.sensors: measurement blocks, their noise and delay."""

import functools
import pickle

import numpy as np
import pytest
import control as ct

import sdrectl
from sdrectl import sensors as S

DT = 0.01

# the ramp plant's rate v is not read in every loop below
pytestmark = pytest.mark.filterwarnings(
    "ignore:Unused output.*plant.v:UserWarning")


def _ramp_plant(dt=DT):
    """x = [s, v], s ramps at rate v; outputs s and v (discrete time)."""
    return ct.nlsys(lambda t, x, u, p: [x[0] + dt * x[1], x[1]],
                    lambda t, x, u, p: x, states=["s", "v"],
                    outputs=["s", "v"], inputs=0, dt=dt, name="plant")


def _static(values, names=("s", "v")):
    """A stateless block that outputs its input: to read a sensor directly."""
    return ct.nlsys(None, lambda t, x, u, p: u, inputs=list(names),
                    outputs=list(names), dt=True, name="src")


def _read(sensor, signals, noise=None):
    """Sensor output for one input vector (signals then noise)."""
    u = np.concatenate([signals, [] if noise is None else noise])
    return sensor.output(0.0, np.zeros(sensor.nstates), u)


# ---------------------------------------------------------------- quantization
@pytest.mark.parametrize("counts, value", [
    (2 ** 17, 0.123456789), (2 ** 17, -2.5), (1000, 1e-4), (4, 3.0)])
def test_quantization_rounds_to_the_nearest_whole_count(counts, value):
    sen = S.sensor(_ramp_plant(), ["s"], counts_per_rev=counts)
    q = 2 * np.pi / counts
    y = _read(sen, [value])[0]
    k = np.floor(value / q + 0.5)
    assert y == q * k                       # exactly, not approximately
    assert abs(y - value) <= q / 2


def test_resolution_is_per_signal_and_halves_round_up():
    sen = S.sensor(_ramp_plant(), ["s", "v"], resolution=[0.5, 0.25])
    np.testing.assert_array_equal(_read(sen, [0.25, -0.125]), [0.5, 0.0])
    np.testing.assert_array_equal(_read(sen, [0.74, 0.26]), [0.5, 0.25])


def test_no_resolution_and_no_noise_is_the_signal_itself():
    sen = S.sensor(_ramp_plant(), ["v", "s"])
    assert sen.input_labels == ["v", "s"] and sen.nnoise == 0
    np.testing.assert_array_equal(_read(sen, [0.3, -1.7]), [0.3, -1.7])


def test_seventeen_bit_encoder_resolution():
    assert float(S.counts_to_resolution(2 ** 17)) == pytest.approx(4.794e-5,
                                                                   rel=1e-3)


# ---------------------------------------------------------------- noise
def test_noise_is_scaled_then_quantized():
    sen = S.sensor(_ramp_plant(), ["s", "v"], resolution=0.1,
                   noise_std=[0.2, 0.0])
    assert sen.input_labels == ["s", "v", "n[0]", "n[1]"]
    # s = 1.0 + 0.2 * 1.3 = 1.26 -> 1.3; v: its noise has zero weight
    np.testing.assert_allclose(_read(sen, [1.0, 0.52], [1.3, 5.0]),
                               [1.3, 0.5], rtol=0, atol=1e-15)


def test_noise_is_reproducible_by_seed_and_independent_of_the_count():
    t = np.arange(50) * DT
    a = S.noise(t, 3, seed=11)
    assert a.shape == (3, 50)
    assert a.tobytes() == S.noise(t, 3, seed=11).tobytes()
    assert a[:2].tobytes() == S.noise(t, 2, seed=11).tobytes()
    assert not np.allclose(a, S.noise(t, 3, seed=12))
    assert not np.allclose(a[0], a[1])


def test_noise_is_standard_white():
    e = S.noise(np.arange(20000), 2, seed=5)
    # 20000 samples: the mean's standard error is 0.007, the std's 0.005
    np.testing.assert_allclose(e.mean(axis=1), 0.0, atol=0.03)
    np.testing.assert_allclose(e.std(axis=1), 1.0, atol=0.02)
    lag1 = np.mean(e[0, 1:] * e[0, :-1])
    assert abs(lag1) < 0.03                         # white
    assert abs(np.mean(e[0] * e[1])) < 0.03         # channels independent


def test_measurement_error_has_the_variance_sigma2_plus_q2_over_12():
    # a slow ramp crosses many counts, so the rounding error is uniform;
    # the output function is evaluated on the whole grid at once
    q, sigma = 1e-3, 1e-3
    sen = S.sensor(_ramp_plant(), ["s"], resolution=q, noise_std=sigma,
                   dt=DT)
    t = np.arange(200000) * DT
    s = 0.0137 * t
    y = sen.measurement.read(np.vstack([s, S.noise(t, sen, seed=2)]))[0]
    err = y - s
    expected = S.measurement_variance(q, sigma)
    assert expected == pytest.approx(sigma ** 2 + q ** 2 / 12)
    assert sen.variance()[0] == expected
    # standard errors: 2.3e-6 on the mean, 0.3 % on the variance
    assert abs(err.mean()) < 4 * np.sqrt(expected / t.size)
    assert np.var(err) == pytest.approx(expected, rel=0.015)
    # without the q^2/12 term the variance would be 8 % too small
    assert not np.var(err) == pytest.approx(sigma ** 2, rel=0.015)


def test_repeated_evaluations_at_one_time_give_one_value():
    sen = S.sensor(_ramp_plant(), ["s", "v"], resolution=1e-3,
                   noise_std=2e-3)
    u = [0.4, -0.2, 0.7, -1.1]
    first = sen.output(0.1, [], u)
    assert all(sen.output(0.1, [], u).tobytes() == first.tobytes()
               for _ in range(5))


# ---------------------------------------------------------------- delay
def test_delay_reports_the_previous_sample():
    plant = _ramp_plant()
    now = S.sensor(plant, ["s"], dt=DT, name="now")
    late = S.sensor(plant, ["s"], dt=DT, delay=True, outputs=["s_late"],
                    name="late")
    assert late.state_labels == ["s_late_prev"] and now.nstates == 0
    loop = sdrectl.interconnect([plant, now, late],
                                outputs=["s", "s_meas", "s_late"])
    t = np.arange(6) * DT
    resp = ct.input_output_response(loop, t, X0=[1.0, 2.0, 0.5])
    s, y, y_late = resp.outputs
    np.testing.assert_array_equal(y, s)
    assert y_late[0] == 0.5                      # the held initial reading
    np.testing.assert_array_equal(y_late[1:], s[:-1])


def test_delayed_noisy_reading_is_the_previous_noisy_reading():
    plant = _ramp_plant()
    kw = dict(resolution=1e-3, noise_std=1e-3, dt=DT)
    now = S.sensor(plant, ["s"], name="now", **kw)
    late = S.sensor(plant, ["s"], delay=True, outputs=["s_late"],
                    name="late", **kw)
    loop = sdrectl.interconnect([plant, now, late], inputs=["n[0]"],
                                outputs=["s_meas", "s_late"])
    t = np.arange(30) * DT
    resp = ct.input_output_response(loop, t, S.noise(t, 1, seed=4),
                                    X0=[0.0, 1.0, 0.0])
    y, y_late = resp.outputs
    np.testing.assert_array_equal(y_late[1:], y[:-1])


def test_sensor_pickles_and_gives_bit_identical_readings():
    sen = S.sensor(_ramp_plant(), ["s", "v"], counts_per_rev=2 ** 17,
                   noise_std=1e-4, delay=True, dt=DT)
    clone = pickle.loads(pickle.dumps(sen))
    u = [0.3, 0.1, 0.5, -0.5]
    assert clone.dynamics(0, [0.0, 0.0], u).tobytes() == \
        sen.dynamics(0, [0.0, 0.0], u).tobytes()


# ---------------------------------------------------------------- Monte Carlo
def _noisy_trial(sample, t_final=0.2):
    plant = _ramp_plant()
    sen = S.sensor(plant, ["s"], resolution=1e-3, noise_std=1e-2, dt=DT)
    loop = sdrectl.interconnect([plant, sen], inputs=["n[0]"],
                                outputs=["s", "s_meas"])
    t = np.arange(int(round(t_final / DT)) + 1) * DT
    return sdrectl.montecarlo.Trial(loop, t, X0=[0.0, 1.0],
                                    U=S.noise(t, sen, sample["seed"]))


def _noise_rms(trial, resp):
    s, y = resp.outputs
    return {"rms": float(np.sqrt(np.mean((y - s) ** 2))),
            "first": float(y[3])}


def test_montecarlo_gives_each_sample_its_own_reproducible_noise():
    mc = sdrectl.montecarlo
    run = functools.partial(mc.montecarlo, _noisy_trial,
                            [{"k": 0.0}] * 4, reduce=_noise_rms, seed=9,
                            workers=0, progress=False)
    table = run()
    assert table.ok.all()
    assert len(set(table.seed)) == 4 and len(set(table["first"])) == 4
    assert run()["first"].tolist() == table["first"].tolist()
    assert table.rms.between(0.005, 0.02).all()


# ---------------------------------------------------------------- bad inputs
@pytest.mark.parametrize("kwargs, error, match", [
    (dict(measured=["s", "w"]), sdrectl.SDREArgumentError,
     r"measured signals \['w'\] are not outputs of 'plant' \(its outputs: "
     r"\['s', 'v'\]\)"),
    (dict(measured=[]), sdrectl.SDREArgumentError,
     "measured names no signal"),
    (dict(measured=["s", "s"]), sdrectl.SDREArgumentError,
     r"measured names \['s'\] more than once"),
    (dict(resolution=0.0), sdrectl.SDREArgumentError,
     r"resolution must be finite and > 0 for every measured signal; "
     r"received \[0\.0, 0\.0\]"),
    (dict(resolution=[1e-3, 1e-3, 1e-3]), sdrectl.SDREDimensionError,
     r"resolution must be a scalar or have 2 entries \(one per measured "
     r"signal\); received shape \(3,\)"),
    (dict(resolution="fine"), sdrectl.SDREArgumentError,
     r"resolution must be a number or 2 numbers \(one per measured signal\)"),
    (dict(counts_per_rev=-5), sdrectl.SDREArgumentError,
     "counts_per_rev must be finite and > 0"),
    (dict(resolution=1e-3, counts_per_rev=100), sdrectl.SDREArgumentError,
     "resolution .* or as counts_per_rev, not both"),
    (dict(noise_std=-1.0), sdrectl.SDREArgumentError,
     "noise_std must be finite and >= 0"),
    (dict(noise_std=np.nan), sdrectl.SDREArgumentError,
     "noise_std must be finite and >= 0"),
    (dict(delay=True), sdrectl.SDREArgumentError,
     "a one-sample delay needs a sample time: give dt"),
    (dict(delay=1), sdrectl.SDREArgumentError,
     "delay must be True or False; received 1"),
    (dict(dt=-0.01), sdrectl.SDREArgumentError,
     "dt must be a positive sample time in seconds .*; received -0.01"),
    (dict(outputs=["a"]), sdrectl.SDREDimensionError,
     r"outputs must be a format string or one name per measured signal "
     r"\(2\); received 1 names"),
    (dict(outputs="{name}"), sdrectl.SDREArgumentError,
     r"outputs \['s', 'v'\] have the names of the signals it reads"),
])
def test_bad_arguments_are_named(kwargs, error, match):
    kwargs = dict(dict(measured=["s", "v"]), **kwargs)
    with pytest.raises(error, match=match):
        S.sensor(_ramp_plant(), **kwargs)


def test_a_state_that_is_not_an_output_is_explained():
    plant = ct.nlsys(lambda t, x, u, p: x, lambda t, x, u, p: x[:1],
                     states=["s", "v"], outputs=["s"], inputs=0, dt=DT,
                     name="plant")
    with pytest.raises(sdrectl.SDREArgumentError,
                       match=r"\['v'\] are states of 'plant' but not outputs"):
        S.sensor(plant, ["v"])


def test_plant_must_be_an_io_system():
    with pytest.raises(sdrectl.SDREArgumentError,
                       match="plant must be a python-control I/O system; "
                             "received list"):
        S.sensor([1, 2], ["s"])


@pytest.mark.parametrize("args, match", [
    ((np.zeros((2, 2)), 1, 0), r"timepts must be a 1-D time grid"),
    ((np.arange(3), -1, 0), r"n must be a number of noise inputs"),
    ((np.arange(3), 1.5, 0), r"n must be a number of noise inputs"),
    ((np.arange(3), 1, -2), r"seed must be a non-negative integer; "
                            r"received -2"),
    ((np.arange(3), 1, 0.5), r"seed must be a non-negative integer"),
])
def test_bad_noise_arguments_are_named(args, match):
    with pytest.raises((sdrectl.SDREArgumentError,
                        sdrectl.SDREDimensionError), match=match):
        S.noise(*args)


# ---------------------------------------------------------------- the model
def _pendulum(outputs=None):
    kw = {} if outputs is None else dict(
        C=lambda x, p: np.eye(2), outputs=outputs)
    return sdrectl.sdresys(
        lambda x, p: [[0, 1], [-np.sinc(x[0] / np.pi), -0.1]],
        lambda x, p: [[0], [1]], states=["theta", "omega"], inputs=["tau"],
        name="pendulum", **kw)


def test_measured_model_keeps_the_measured_rows_named_as_the_readings():
    pend = _pendulum()
    enc = S.sensor(pend, ["omega"], resolution=1e-3)
    model = S.measured_model(pend, enc)
    x = np.array([0.4, -1.2])
    sdc, base = model.sdc(x), pend.sdc(x)
    assert model.output_labels == ["omega_meas"]
    np.testing.assert_array_equal(sdc.C, [[0.0, 1.0]])
    assert sdc.A.tobytes() == base.A.tobytes()
    assert model.dynamics(0, x, [0.3]).tobytes() == \
        pend.dynamics(0, x, [0.3]).tobytes()
    assert model.output(0, x, [0.0]).tolist() == [-1.2]


def test_the_estimator_joins_the_sensor_by_name():
    pend = _pendulum()
    enc = S.sensor(pend, ["theta"], resolution=1e-3, noise_std=1e-3)
    est = sdrectl.sdre_estimator(S.measured_model(pend, enc), QN=0.1,
                                 RN=np.diag(enc.variance()))
    assert est.input_labels == ["theta_meas", "tau"]


def test_measured_model_of_the_robot_keeps_its_compiled_sample_step():
    from sdrectl.paper.loop import PAPER_DT, initial_state, make_model
    robot = make_model("nominal")
    enc = S.sensor(robot, ["phi1", "phi2", "phi3"])
    a = sdrectl.discretize(S.measured_model(robot, enc), PAPER_DT)
    b = sdrectl.discretize(robot, PAPER_DT)
    x, u = initial_state(robot), np.array([10.0, 20.0, 30.0])
    assert a.updfcn(0, x, u, {}).tobytes() == b.updfcn(0, x, u, {}).tobytes()


@pytest.mark.parametrize("model, sensor, match", [
    ("plant", "enc", r"model must be an sdrectl.SDRESystem .*; received str"),
    ("pend", "junk", r"sensor must be a Sensor .*; received str"),
    ("pend2", "enc", r"the sensor measures \['s'\], which are not outputs "
                     r"of the model 'pendulum'"),
])
def test_measured_model_bad_arguments(model, sensor, match):
    enc = S.sensor(_ramp_plant(), ["s"])
    models = {"plant": "plant", "pend": _pendulum(), "pend2": _pendulum()}
    with pytest.raises(sdrectl.SDREArgumentError, match=match):
        S.measured_model(models[model], enc if sensor == "enc" else "junk")
