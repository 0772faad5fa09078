"""Tests of sdrectl.paper.compare (``sdrectl compare``)."""

import json
import re

import numpy as np
import pytest

import sdrectl
from sdrectl.paper import compare as C
from sdrectl.paper.cases import PAPER_RESULTS


@pytest.mark.parametrize("name", C.CONTROLLERS)
def test_every_controller_runs_the_paper_loop(name):
    run, failed = C.run_controller(name, "nominal", t_final=0.05)
    assert failed is None
    assert run.x.shape == (12, 6) and np.all(np.isfinite(run.u))
    if C.SPECS[name].get("u_max"):
        assert np.max(np.abs(run.u)) <= C.SPECS[name]["u_max"]


def test_trajgen_blocks_are_joined_by_name():
    system, plant, ctrl = C.build_compare_loop(C.RECOMMENDED, "nominal",
                                               t_final=0.1)
    assert ctrl.input_labels[:2] == ["xd[0]", "xd[1]"]
    assert ctrl.output_labels == ["tau1_cmd", "tau2_cmd", "tau3_cmd"]
    assert ctrl.pattern == "trajgen" and ctrl.design == "sampled"
    assert system.output_labels[-3:] == ["tau1", "tau2", "tau3"]


def test_unknown_controller_is_named():
    with pytest.raises(sdrectl.SDREArgumentError,
                       match="unknown controller 'magic'; choose from"):
        C.build_compare_loop("magic")


def test_failure_becomes_a_message_not_a_crash():
    # a PD gain that is far too high for the 0.01 s hold: the robot leaves
    # its workspace and the run reports why
    run, failed = C.run_controller("pd-gravity", "nominal", t_final=1.0,
                                   overrides={"gains": (3e5, 3e3)})
    assert run is None and failed


def test_outputs_have_the_documented_shape(tmp_path):
    doc = C.compare(("nominal",), tmp_path, controllers=("paper",
                                                         C.RECOMMENDED),
                    t_final=0.3)
    on_disk = json.loads((tmp_path / "compare.json").read_text())
    assert on_disk["recommended"] == C.RECOMMENDED
    entry = on_disk["cases"]["nominal"]["controllers"][C.RECOMMENDED]
    for key in ("max_error_after_settling", "final_error",
                "peak_startup_torque", "rms_torque", "riccati_solves",
                "wall_time", "failed"):
        assert key in entry
    assert len(entry["max_error_after_settling"]) == 3
    assert on_disk["cases"]["nominal"]["paper_printed"][
        "peak_startup_torque"] == PAPER_RESULTS["nominal"][
        "peak_startup_torque"]
    text = (tmp_path / "compare.md").read_text()
    assert "paper (printed)" in text and "(recommended)" in text
    assert (tmp_path / "compare_nominal_errors.png").read_bytes()[:4] == \
        b"\x89PNG"
    assert doc["cases"]["nominal"]["controllers"]["paper"]["failed"] is None


@pytest.mark.slow
@pytest.mark.parametrize("case", ["nominal", "model-error"])
def test_recommended_controller_beats_every_printed_figure(case):
    entries, _ = C.compare_case(case, [C.RECOMMENDED], jobs=2)
    e = entries[C.RECOMMENDED]
    assert e["failed"] is None
    printed = C._printed(case)
    ours = e["max_error_after_settling"] + e["final_error"]
    paper = printed["max_error_after_settling"] + printed["final_error"]
    factors = [abs(p) / max(abs(o), 1e-300) for p, o in zip(paper, ours)]
    assert min(factors) > 9.0, factors      # 9.7x at worst (nominal, theta)
    assert e["peak_startup_torque"] <= printed["peak_startup_torque"]
    expected = EXPECTED[case]
    np.testing.assert_allclose(e["max_error_after_settling"],
                               expected["max_error_after_settling"],
                               rtol=1e-3, atol=1e-9)
    # with integral action and exact feedforward the final errors are at
    # rounding level (1e-16 m, 1e-13 deg)
    assert np.max(np.abs(e["final_error"])) < 1e-9
    assert e["peak_startup_torque"] == pytest.approx(
        expected["peak_startup_torque"], rel=1e-6)


# Regression values of the recommended controller (sdrectl compare, 10 s);
# regenerate with `sdrectl compare --out DIR` and copy from compare.json.
EXPECTED = {
    "nominal": {"max_error_after_settling": [3.004186014932131e-05,
                                             -2.308230670400313e-05,
                                             -0.00432217124403159],
                "peak_startup_torque": 60.0},
    "model-error": {"max_error_after_settling": [4.565606138823286e-05,
                                                 -2.094392704699022e-05,
                                                 -0.004262520257846682],
                    "peak_startup_torque": 60.0},
}


@pytest.mark.parametrize("name", ["paper", C.RECOMMENDED])
def test_whole_loops_pickle_and_give_bit_identical_results(name):
    import pickle
    import control as ct
    system, plant, _ = C.build_compare_loop(name, "model-error", t_final=0.1)
    clone = pickle.loads(pickle.dumps(system))
    x0 = sdrectl.paper.loop.initial_state(plant)
    X0 = np.concatenate([x0, np.zeros(system.nstates - x0.size)])
    t = np.arange(6) * 0.01
    a = ct.input_output_response(system, t, X0=X0).outputs
    b = ct.input_output_response(clone, t, X0=X0).outputs
    assert a.tobytes() == b.tobytes()


@pytest.mark.parametrize("kwargs, message", [
    (dict(t_final=0.005), r"t_final \(0.005 s\) must be a positive multiple "
                          r"of the sample time dt \(0.01 s\)"),
    (dict(t_final=0.015), r"t_final \(0.015 s\) must be a positive multiple"),
    (dict(t_final=float("nan")), "t_final must be a positive, finite number"),
    (dict(controllers=("paper", "magic")), "unknown controller 'magic'"),
    (dict(cases=("bogus",)), "unknown case 'bogus'"),
])
def test_bad_settings_are_refused_before_anything_runs(kwargs, message,
                                                       tmp_path):
    out = tmp_path / "out"
    kwargs = dict(dict(cases=("nominal",), controllers=("paper",)), **kwargs)
    with pytest.raises(sdrectl.SDREArgumentError, match=message):
        C.compare(out_dir=out, **kwargs)
    assert not out.exists()


def test_a_failure_message_stays_in_its_table_cell():
    failed = "AssemblyError: closure residual max|psi| = 1.3e-03"
    document = {"recommended": C.RECOMMENDED, "cases": {"nominal": {
        "paper_printed": C._printed("nominal"),
        "controllers": {"lqr-initial": {"failed": failed,
                                        "factor_vs_paper": None}}}}}
    row = [line for line in C.compare_markdown(document).splitlines()
           if line.startswith("| `lqr-initial`")]
    assert row == ["| `lqr-initial` | failed: AssemblyError: closure "
                   "residual max\\|psi\\| = 1.3e-03 |"]
    # a Markdown table splits a row at every unescaped |
    assert len(re.split(r"(?<!\\)\|", row[0])) == 4


# ---------------------------------------------------------------- sensing
ENCODERS = f"{C.RECOMMENDED}+encoders"
MOTOR = f"{C.RECOMMENDED}+motor"


def _blocks(system):
    return {sys.name: sys for sys in system.syslist}


@pytest.mark.parametrize("name, measured", [
    (ENCODERS, ["theta1", "theta2", "theta3", "phi1", "phi2", "phi3"]),
    (MOTOR, ["phi1", "phi2", "phi3"])])
def test_sensed_loop_is_joined_by_name(name, measured):
    system, plant, ctrl = C.build_compare_loop(name, "nominal", t_final=0.1)
    blocks = _blocks(system)
    enc, est = blocks["encoders"], blocks["estimator"]
    assert enc.measured == measured
    assert est.input_labels == [f"{m}_meas" for m in measured] + [
        "tau1", "tau2", "tau3"]
    xhat = [f"xhat[{i}]" for i in range(12)]
    assert ctrl.input_labels[-12:] == xhat
    assert not set(plant.state_labels) & set(ctrl.input_labels)
    assert system.input_labels == [f"n[{i}]" for i in range(len(measured))]
    assert system.output_labels[15:] == xhat
    assert est.jacobian is False


def test_ekf_row_is_the_same_block_with_jacobians():
    system, _, _ = C.build_compare_loop(f"{ENCODERS}-ekf", "nominal",
                                        t_final=0.1)
    assert _blocks(system)["estimator"].jacobian is True


def test_full_sensing_rows_are_unchanged():
    system, _, _ = C.build_compare_loop(C.RECOMMENDED, "nominal",
                                        t_final=0.1)
    assert "estimator" not in _blocks(system) and system.ninputs == 0


def test_estimator_weights_come_from_the_encoders_and_the_torque():
    system, _, _ = C.build_compare_loop(ENCODERS, "nominal", t_final=0.1)
    est = _blocks(system)["estimator"]
    q = C.ENCODER_RESOLUTION
    np.testing.assert_allclose(np.diag(est.RN), q ** 2 * (1 + 1 / 12),
                               rtol=1e-12)
    np.testing.assert_allclose(est.QN, C.TORQUE_UNCERTAINTY ** 2 * np.eye(3))
    assert q == pytest.approx(4.79e-5, rel=1e-3)


def test_sensed_run_is_reproducible_and_starts_from_the_readings():
    a, failed = C.run_controller(ENCODERS, "nominal", t_final=0.05)
    assert failed is None
    b, _ = C.run_controller(ENCODERS, "nominal", t_final=0.05)
    assert a.estimate.tobytes() == b.estimate.tobytes()
    assert a.x.tobytes() == b.x.tobytes()
    angles, rates = [0, 1, 2, 6, 7, 8], [3, 4, 5, 9, 10, 11]
    # the first reading: the true angle, one count RMS of noise, rounded
    e0 = a.estimate[angles, 0] - a.x[angles, 0]
    assert np.all(np.abs(e0) <= 4.5 * C.ENCODER_RESOLUTION)
    assert np.all(a.estimate[rates, 0] == 0.0)
    # within 5 samples the estimate follows the angles to a few counts
    assert np.max(np.abs(a.estimate[angles] - a.x[angles])) < 1e-3


def test_the_noise_seed_reaches_the_run(monkeypatch):
    a, _ = C.run_controller(MOTOR, "nominal", t_final=0.03)
    monkeypatch.setattr(C, "NOISE_SEED", C.NOISE_SEED + 1)
    b, _ = C.run_controller(MOTOR, "nominal", t_final=0.03)
    assert not np.array_equal(a.estimate, b.estimate)


def test_unknown_sensing_is_named():
    with pytest.raises(sdrectl.SDREArgumentError,
                       match=r"unknown sensing 'psychic'; choose from "
                             r"\['full', 'encoders', 'motor'\]"):
        C.build_compare_loop(C.RECOMMENDED, overrides={"sensing": "psychic"})


def test_sensed_outputs_have_the_documented_shape(tmp_path):
    C.compare(("nominal",), tmp_path, controllers=(C.RECOMMENDED, MOTOR),
              t_final=0.1)
    on_disk = json.loads((tmp_path / "compare.json").read_text())
    rows = on_disk["cases"]["nominal"]["controllers"]
    assert rows[C.RECOMMENDED]["sensing"] == "full"
    assert rows[C.RECOMMENDED]["estimator"] is None
    assert "estimation_error" not in rows[C.RECOMMENDED]
    entry = rows[MOTOR]
    assert entry["failed"] is None
    assert (entry["sensing"], entry["estimator"]) == ("motor", "sdre")
    err = entry["estimation_error"]
    assert err["states"][:3] == ["theta1", "theta2", "theta3"]
    assert len(err["rms_from_1s"]) == len(err["final"]) == 12
    assert len(entry["rms_error_last_1s"]) == 3
    assert entry["min_detectability_margin"] > 0
    text = (tmp_path / "compare.md").read_text()
    assert "## Measured as it really is" in text
    assert "compare_nominal_estimation.png" in text
    assert (tmp_path / "compare_nominal_estimation.png").read_bytes()[:4] \
        == b"\x89PNG"


def test_sensed_loop_pickles_and_gives_bit_identical_results():
    import pickle
    import control as ct
    system, plant, _ = C.build_compare_loop(MOTOR, "model-error",
                                            t_final=0.1)
    clone = pickle.loads(pickle.dumps(system))
    x0 = sdrectl.paper.loop.initial_state(plant)
    t = np.arange(4) * 0.01
    X0, U = C._loop_start(system, plant, x0, t)
    a = ct.input_output_response(system, t, U, X0=X0).outputs
    b = ct.input_output_response(clone, t, U, X0=X0).outputs
    assert a.tobytes() == b.tobytes()


@pytest.mark.slow
@pytest.mark.parametrize("case", ["nominal", "model-error"])
def test_encoders_beat_the_printed_figures_up_to_the_noise_floor(case):
    # docs/sensing.md: with link and motor encoders the recommended tracker
    # keeps below the printed start-up torque and beats every printed error
    # after settling; a final error that does not is within the noise floor
    # of the last second (one draw of the encoder noise, not a bias)
    entries, _ = C.compare_case(case, [ENCODERS], jobs=2)
    e = entries[ENCODERS]
    assert e["failed"] is None
    printed = C._printed(case)
    assert e["peak_startup_torque"] <= printed["peak_startup_torque"]
    for ours, paper in zip(e["max_error_after_settling"],
                           printed["max_error_after_settling"]):
        assert abs(ours) < abs(paper)
    for ours, paper, floor in zip(e["final_error"], printed["final_error"],
                                  e["rms_error_last_1s"]):
        assert abs(ours) < abs(paper) or abs(ours) < 3 * floor
    # the estimate of the measured angles is good to about one count
    rms = e["estimation_error"]["rms_from_1s"]
    assert max(rms[0:3] + rms[6:9]) < 10 * C.ENCODER_RESOLUTION
