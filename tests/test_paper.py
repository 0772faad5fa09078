"""Tests of the paper reproduction (sdrectl.paper): reference, loop, metrics,
report, a quick end-to-end reproduction and the full-run regression."""

import json
import math
import os

import numpy as np
import pytest

import control as ct

from sdrectl.exceptions import SDREArgumentError
from sdrectl.paper import cases, loop, metrics, reference, report, run
from sdrectl.paper.cases import CASES, READINGS, get_case, get_reading

DATA = os.path.join(os.path.dirname(__file__), os.pardir, "sdrectl", "data")


# --------------------------------------------------------------- reference
@pytest.mark.parametrize("t", [0.3, 1.1, 2.5, 3.7, 4.9])
def test_reference_derivatives_match_finite_differences(t):
    h = 1e-6
    dpose = (reference.reference_pose(t + h) - reference.reference_pose(t - h)) / (2 * h)
    drate = (reference.reference_rate(t + h) - reference.reference_rate(t - h)) / (2 * h)
    np.testing.assert_allclose(reference.reference_rate(t), dpose, atol=1e-8)
    np.testing.assert_allclose(reference.reference_acceleration(t), drate,
                               atol=1e-6)


@pytest.mark.parametrize("t, expected", [
    (0.0, [0.25, 0.90, 15.0]), (-1.0, [0.25, 0.90, 15.0]),
    (5.0, [0.55, 0.60, 30.0]), (12.0, [0.55, 0.60, 30.0]),
    (2.5, [0.40, 0.75, 22.5])])
def test_reference_pose_eqs_104_106(t, expected):
    pose = reference.reference_pose(t)
    np.testing.assert_allclose([pose[0], pose[1], np.rad2deg(pose[2])],
                               expected, atol=1e-12)


def test_reference_rest_to_rest():
    for t in (0.0, 5.0, 6.0):
        assert np.all(reference.reference_rate(t) == 0)


@pytest.mark.parametrize("T", [0, -1, float("nan"), "5"])
def test_reference_rejects_bad_period(T):
    with pytest.raises(SDREArgumentError, match="motion period"):
        reference.profile(1.0, T)


def test_reference_block_errors():
    with pytest.raises(SDREArgumentError, match="6 output names"):
        reference.reference_block(["a"])
    with pytest.raises(SDREArgumentError, match="needs the plant"):
        reference.reference_block([f"r{i}" for i in range(6)], space="joint")
    with pytest.raises(SDREArgumentError, match="space must be"):
        reference.reference_block([f"r{i}" for i in range(6)], space="both")


@pytest.fixture(scope="module")
def plant():
    return loop.make_plant()


@pytest.mark.parametrize("t", [0.0, 1.3, 2.5, 4.4, 7.0])
def test_joint_reference_is_ik_and_eq_38(plant, t):
    z = reference.joint_reference(plant, t)
    q = plant.full_configuration(z[:3])
    np.testing.assert_allclose(plant.forward_kinematics(q),
                               reference.reference_pose(t), atol=1e-10)
    x = np.zeros(12)
    x[:3], x[3:6] = z[:3], z[3:]
    np.testing.assert_allclose(plant.task_rate(x), reference.reference_rate(t),
                               atol=1e-10)


@pytest.mark.parametrize("space, dt", [("joint", 0.01), ("joint", 0),
                                       ("task", 0.01), ("joint", 0.3)])
def test_reference_block_is_bit_identical_to_a_per_step_evaluation(
        plant, space, dt):
    """The precomputed grid (dt > 0) gives exactly today's per-step values,
    on the grid, between grid points and past T; so does a pickled copy."""
    import pickle
    scale = np.array([1.0, 1.0, 180 / np.pi, 1.0, 1.0, 180 / np.pi])
    block = reference.reference_block([f"r{i}" for i in range(6)],
                                      space=space, plant=plant, dt=dt,
                                      scale=scale)
    copy = pickle.loads(pickle.dumps(block))
    times = np.concatenate([np.arange(0, 1001, 7) * 0.01,
                            [-0.5, 0.0051, 2.123456, 4.999, 5.0, 5.3]])
    for t in times.tolist():
        z = (reference.joint_reference(plant, t) if space == "joint"
             else reference.task_reference(t))
        expected = scale * z
        got = block.output(t, [], [])
        assert np.array_equal(got, expected), t
        assert np.array_equal(block.output(t, [], []), expected)
        assert np.array_equal(copy.output(t, [], []), expected)


def test_reference_block_precomputes_the_sample_grid(plant):
    block = reference.reference_block([f"r{i}" for i in range(6)],
                                      space="joint", plant=plant, dt=0.01)
    table = block.outfcn.table
    assert table.shape == (501, 6)          # 0 .. T = 5 s at 0.01 s
    np.testing.assert_array_equal(table[250],
                                  reference.joint_reference(plant, 2.5))


# ------------------------------------------------------------------ cases
def test_cases_are_the_papers():
    Q, R = cases.weights("nominal")
    np.testing.assert_array_equal(np.diag(Q), [3e4] * 3 + [1] * 3)
    np.testing.assert_array_equal(R, np.eye(3))
    Q, _ = cases.weights("model-error")
    np.testing.assert_array_equal(np.diag(Q), [5e4] * 3 + [1] * 3)
    assert CASES["model-error"].model_scale == 0.9
    assert CASES["nominal"].model_scale == 1.0


@pytest.mark.parametrize("getter, bad", [(get_case, "bogus"),
                                         (get_reading, "joint-furlongs")])
def test_unknown_names_are_rejected(getter, bad):
    with pytest.raises(SDREArgumentError, match="unknown"):
        getter(bad)


def test_reading_validation():
    with pytest.raises(SDREArgumentError, match="space"):
        cases.Reading("x", space="cartesian")


def test_model_error_model_is_ten_percent_smaller():
    plant, model = loop.make_plant(), loop.make_model("model-error")
    for key in ("m1", "m5", "m3A", "I1zz", "I5zz", "Ir1", "k2", "d3"):
        assert model.params[key] == pytest.approx(0.9 * plant.params[key])
    for key in ("a1", "b1", "b5", "c5", "gamma", "kappa", "g", "r1"):
        assert model.params[key] == plant.params[key]


# ------------------------------------------------------------------- loop
def test_task_output_map_is_an_exact_sdc_factorisation(plant):
    rng = np.random.default_rng(4)
    H = loop.task_output_map(plant)
    for _ in range(5):
        x = plant.initial_state("none")
        x[:3] += rng.normal(scale=0.05, size=3)
        x[3:6] = rng.normal(scale=0.3, size=3)
        q = plant.full_configuration(x)
        y = H(x) @ x
        np.testing.assert_allclose(y[:3], plant.forward_kinematics(q),
                                   atol=1e-12)
        np.testing.assert_allclose(y[3:], plant.task_rate(x), atol=1e-12)


def test_task_output_map_is_closest_to_the_jacobian(plant):
    """H_L minimises ||H - J_L||_F subject to H q_p = L: the residual
    H_L - J_L is orthogonal to any other admissible perturbation."""
    x = plant.initial_state("none")
    H = loop.task_output_map(plant)(x)[:3, :3]
    q = plant.full_configuration(x)
    JL = plant.task_jacobian(q) @ plant.velocity_map(q)
    qp = x[:3]
    D = np.random.default_rng(1).normal(size=(3, 3))
    D -= np.outer(D @ qp, qp) / (qp @ qp)          # keeps H q_p = L
    assert np.linalg.norm(H + D - JL) > np.linalg.norm(H - JL)


@pytest.mark.parametrize("name", sorted(READINGS))
def test_loop_is_connected_by_name(name):
    lp = loop.build_loop("nominal", name)
    assert lp.system.ninputs == 0                  # reference is a block
    assert set(lp.tracker.input_labels) == \
        set(lp.plant.state_labels) | set(lp.reference.output_labels)
    assert lp.tracker.output_labels == lp.plant.input_labels
    assert ct.isdtime(lp.system, strict=True) and lp.system.dt == 0.01


def test_adaptive_loop_is_continuous():
    lp = loop.build_loop("nominal", method="adaptive")
    assert ct.isctime(lp.system, strict=True)


def test_adaptive_cross_check_agrees_with_sample_and_hold():
    """Continuous loop (control at every evaluation) vs RK4 with the torque
    held over 0.01 s: the same trajectory up to the O(dt) hold effect."""
    held = loop.simulate("nominal", t_final=0.3)
    cont = loop.simulate("nominal", t_final=0.3, method="adaptive")
    np.testing.assert_allclose(cont.t, held.t)
    motion = np.abs(held.x[:3] - held.x[:3, :1]).max(axis=1)
    deviation = np.abs(cont.x[:3] - held.x[:3]).max(axis=1)
    assert np.all(deviation < 0.2 * motion)   # measured: 3-10 % of motion
    assert np.max(np.abs(cont.u - held.u)) < 0.05 * np.max(np.abs(held.u))
    assert cont.nsolves > held.nsolves       # solved at every evaluation


def test_bad_method_and_horizon():
    with pytest.raises(SDREArgumentError, match="method"):
        loop.build_loop("nominal", method="euler")
    with pytest.raises(SDREArgumentError, match="multiple"):
        loop.simulate("nominal", t_final=0.015)


def test_one_riccati_solve_per_sample():
    r = loop.simulate("nominal", t_final=0.2)
    assert r.nsteps == 21
    assert r.nsolves == r.nsteps == len(r.log)
    np.testing.assert_allclose(r.log.t, r.t)


@pytest.mark.parametrize("initial", ["rest", "equilibrium"])
def test_initial_states(plant, initial):
    reading = get_reading().with_(initial=initial)
    x0 = loop.initial_state(plant, reading)
    np.testing.assert_allclose(np.rad2deg(x0[:3]), [135, 85, -90])
    assert np.all(x0[3:6] == 0) and np.all(x0[9:] == 0)
    if initial == "rest":
        np.testing.assert_array_equal(x0[6:9], x0[:3])
    else:                                   # springs hold the robot still
        u = plant.gravity_torques(x0)
        assert np.max(np.abs(plant.dynamics(0, x0, u))) < 1e-8
    x0r = loop.initial_state(plant, reading, on_reference=True)
    np.testing.assert_allclose(plant.task_pose(x0r), reference.START_POSE,
                               atol=1e-12)


# ---------------------------------------------------------------- metrics
def test_settling_time_and_extremes():
    t = np.linspace(0, 4, 401)
    transient = np.vstack([np.exp(-2 * t), np.zeros_like(t)])
    ts = metrics.settling_time(t, transient, band=0.02)
    assert ts == pytest.approx(np.log(50) / 2, abs=0.011)
    assert metrics.settling_time(t, np.ones((1, t.size))) == t[-1]
    assert metrics.signed_extreme([1.0, -2.0, 1.5]) == (-2.0, 1)


class _FakeRun:
    def __init__(self, t, pose, pose_ref, u, deflection):
        self.t, self.pose, self.pose_ref = t, pose, pose_ref
        self.u, self.deflection = u, deflection
        self.log, self.nsolves, self.nsteps = None, 0, t.size


def test_compute_metrics_on_synthetic_histories():
    t = np.linspace(0, 2, 201)
    ref = np.vstack([0.1 + 0 * t, 0.2 + 0 * t, 0 * t])
    wiggle = 1e-4 * np.sin(3 * t)
    pose = ref - np.vstack([0.01 * np.exp(-5 * t) + wiggle, -wiggle, 0 * t])
    free = ref - np.vstack([wiggle, -wiggle, 0 * t])
    u = np.vstack([50 * np.exp(-t), 10 + 0 * t, -80 * np.exp(-3 * t)])
    run_ = _FakeRun(t, pose, ref, u, np.zeros((3, t.size)))
    companion = _FakeRun(t, free, ref, u, np.zeros((3, t.size)))
    m = metrics.compute_metrics(run_, companion)
    ts = m["settling"]["t_settle"]
    assert ts == pytest.approx(np.log(50) / 5, abs=0.011)
    assert m["initial_error"]["x"] == pytest.approx(0.01)
    assert m["final_error"]["y"] == pytest.approx(-wiggle[-1])
    window = t >= ts
    expected = (pose[0] - 0)[window]
    assert abs(m["max_error_after_settling"]["x"]) == pytest.approx(
        np.max(np.abs((ref[0] - pose[0])[window])))
    assert m["peak_startup_torque"] == pytest.approx(80.0)
    assert m["peak_startup_torque_joint"] == 3
    assert expected.size > 0


# ----------------------------------------------------------------- report
def test_comparison_ratios_and_closeness():
    m = {"max_error_after_settling": {"x": 6.4148e-4, "y": 1.0342e-3,
                                      "orientation_deg": 0.0842},
         "final_error": {"x": -5.5811e-5, "y": -4.8338e-4,
                         "orientation_deg": 7.4787e-3},
         "peak_startup_torque": 35.0}
    rows = report.comparison_rows("nominal", m)
    ratios = [r[4] for r in rows]
    np.testing.assert_allclose(ratios, [1, -1, 2, 1, 1, 1, 0.5])
    c = report.closeness(rows)
    assert c == {"worst_factor": 2.0, "median_factor": 1.0,
                 "within_factor_2": 6, "sign_disagreements": 1,
                 "disagreeing": ["max error after settling, y_P"], "n": 7}


@pytest.mark.parametrize("ratio, factor, agrees", [
    (1.0, 1.0, True), (0.5, 2.0, True), (2.0, 2.0, True),
    (2.5, 2.5, False), (0.25, 4.0, False), (-1.0, 2.0, False),
    (-1.21, 2.42, False), (-0.1, 20.0, False), (0.0, math.inf, False)])
def test_a_sign_disagreement_is_a_miss(ratio, factor, agrees):
    assert report.factor_off(ratio) == pytest.approx(factor)
    assert report.agrees(ratio) is agrees


def test_final_y_error_of_the_wrong_sign_is_not_within_a_factor_of_2():
    """The case of the issue: +5.85e-4 m against the printed -4.83e-4 m."""
    m = {"max_error_after_settling": {"x": 6.4148e-4, "y": -1.0342e-3,
                                      "orientation_deg": 0.0421},
         "final_error": {"x": -5.5811e-5, "y": 5.851e-4,
                         "orientation_deg": 7.4787e-3},
         "peak_startup_torque": 70.0}
    rows = report.comparison_rows("nominal", m)
    c = report.closeness(rows)
    assert c["within_factor_2"] == 6 and c["sign_disagreements"] == 1
    assert c["disagreeing"] == ["final error, y_P"]
    assert report.verdict(c).endswith("; opposite sign: final error, y_P")
    assert "close: 6 of 7 printed figures within a factor of 2 and of the " \
        "same sign" in report.verdict(c)
    table = report.comparison_table("nominal", m)
    assert "| final error, y_P | m | 5.8510e-04 | -4.8338e-04 | -1.21 | " \
        "no: opposite sign |" in table


def test_study_score_counts_a_flipped_sign_against_the_reading():
    from sdrectl.paper.study import _case_cells, score
    same = {"a": {"comparison": [{"ours": 1.0, "ratio": 1.2}]}}
    flipped = {"a": {"comparison": [{"ours": -1.0, "ratio": -1.2}]}}
    assert score(same) == pytest.approx(1.2)
    assert score(flipped) == pytest.approx(2.4)
    assert _case_cells(flipped["a"]) == ["-1 (-1.2, opposite sign)"]
    assert _case_cells(same["a"]) == ["1 (1.2)"]


def test_metrics_json_is_strict(tmp_path):
    path = report.write_metrics_json({"a": math.nan, "b": np.float64(1.5),
                                      "c": np.bool_(True), "d": np.arange(2)},
                                     tmp_path)
    assert json.load(open(path)) == {"a": None, "b": 1.5, "c": True,
                                     "d": [0, 1]}


# ------------------------------------------------- quick reproduction
REQUIRED_METRICS = (
    "t_final", "settling", "initial_error", "max_error_after_settling",
    "max_error_by_window_start", "final_error", "peak_startup_torque",
    "peak_startup_torque_joint", "peak_startup_torque_t", "peak_torque",
    "max_deflection_deg", "stabilizability")
REQUIRED_STABILIZABILITY = (
    "held_at_every_step", "steps_checked", "steps_not_stabilizable",
    "riccati_solves", "min_stabilizability_margin",
    "min_stabilizability_margin_t", "naive_rank_min", "naive_rank_max",
    "controllable_dim_min", "max_riccati_residual", "level", "margin_tol",
    "min_stabilizability_ratio", "min_detectability_margin",
    "min_detectability_ratio", "min_closed_loop_damping", "damping_tol",
    "steps_lightly_damped")
FIGURE_KINDS = ("x_position", "y_position", "orientation", "deflections",
                "torques", "errors", "diagnostics")


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    out = tmp_path_factory.mktemp("quick")
    doc = run.reproduce(("nominal", "model-error"), str(out), t_final=1.0,
                        progress=False, jobs=1)
    return out, doc


def test_quick_reproduction_tracks_and_is_stabilizable(quick):
    out, doc = quick
    for name, entry in doc["cases"].items():
        m = entry["metrics"]
        e0 = np.array([m["initial_error"][c] for c in metrics.COORDINATES])
        e1 = np.array([m["final_error"][c] for c in metrics.COORDINATES])
        # The position error of P (m) shrinks.  The orientation error need
        # not: the tracker's steady-state offset in θ135 (1.4-2.3 deg, see
        # docs/reproduction.md) exceeds the initial misorientation (0.73 deg).
        assert np.hypot(*e1[:2]) < 0.5 * np.hypot(*e0[:2]), (name, e0, e1)
        st = m["stabilizability"]
        assert st["held_at_every_step"] is True
        assert st["steps_checked"] == st["riccati_solves"] == 101
        assert st["controllable_dim_min"] == 12
        # the reproduction runs the full level: the naive Krylov rank,
        # logged beside the staircase, calls the robot uncontrollable
        assert st["level"] == "full" and st["naive_rank_max"] < 12
        # Margins of the balanced pair, far above the line; the elastic
        # modes leave the closed loop lightly damped at every step.
        assert st["min_stabilizability_ratio"] > 1e5
        assert st["min_detectability_ratio"] > 1e5
        assert st["min_stabilizability_ratio"] == pytest.approx(
            st["min_stabilizability_margin"] / st["margin_tol"])
        assert st["min_closed_loop_damping"] < st["damping_tol"]
        assert st["steps_lightly_damped"] == 101


def test_quick_reproduction_writes_every_field_and_figure(quick):
    out, doc = quick
    on_disk = json.load(open(os.path.join(out, "metrics.json")))
    assert set(on_disk["cases"]) == {"nominal", "model-error"}
    for name, entry in on_disk["cases"].items():
        for key in REQUIRED_METRICS:
            assert key in entry["metrics"], key
        for key in REQUIRED_STABILIZABILITY:
            assert key in entry["metrics"]["stabilizability"], key
        for key in ("comparison", "closeness", "paper", "weights"):
            assert key in entry
        assert "timing" not in entry        # timing.json: metrics.json is
        timing = json.load(open(os.path.join(out, "timing.json")))  # stable
        assert timing["cases"][name]["wall_time_s"] > 0
        assert len(entry["comparison"]) == 7
        for kind in FIGURE_KINDS:
            path = os.path.join(out, entry["figures"][kind])
            assert os.path.getsize(path) > 10_000, path
            width, height = _png_size(path)
            assert width >= 6.4 * 200 and height >= 4.0 * 200, path
    table = open(os.path.join(out, "comparison.md")).read()
    assert "| max error after settling, x_P | m |" in table
    assert table.count("ours / paper") == 2
    for entry in on_disk["cases"].values():        # every figure is shown
        for kind, name in entry["figures"].items():
            assert f"]({name})" in table, kind
    assert "times its tolerance" in table and "lightly damped" in table


def _png_size(path):
    with open(path, "rb") as fh:
        head = fh.read(24)
    assert head[:8] == b"\x89PNG\r\n\x1a\n"
    return int.from_bytes(head[16:20], "big"), int.from_bytes(head[20:24],
                                                               "big")


# ---------------------------------------------------------------- figures
@pytest.fixture(scope="module")
def short_run():
    return loop.simulate("nominal", t_final=0.3)


def test_figures_in_several_formats(short_run, tmp_path):
    from sdrectl.paper import figures
    paths = figures.save_case_figures(short_run, get_case("nominal"),
                                      str(tmp_path), formats=("png", "svg"))
    assert set(paths) == set(FIGURE_KINDS)
    for path in paths.values():
        assert path.endswith(".png")
        svg = path[:-4] + ".svg"
        with open(svg, encoding="utf-8") as fh:
            assert "<svg" in fh.read(2000)
    assert not [p for p in os.listdir(tmp_path) if p.startswith(".")]


@pytest.mark.parametrize("formats", [(), ("gif",), ["png", "jpeg"]])
def test_unknown_figure_format_is_refused(short_run, tmp_path, formats):
    from sdrectl.paper import figures
    with pytest.raises(SDREArgumentError, match="formats must be a "
                                                "non-empty sequence of"):
        figures.save_case_figures(short_run, get_case("nominal"),
                                  str(tmp_path), formats=formats)


def test_error_figure_has_one_panel_per_unit(short_run):
    from sdrectl.paper import figures
    fig = figures._error_figure(short_run, None, "errors")
    labels = [ax.get_ylabel() for ax in fig.axes]
    assert labels == ["position error [mm]", "orientation error [deg]"]
    assert "|" not in " ".join(labels)
    e = metrics.tracking_errors(short_run.pose, short_run.pose_ref)
    np.testing.assert_allclose(fig.axes[0].lines[0].get_ydata(), 1e3 * e[0])
    np.testing.assert_allclose(fig.axes[1].lines[0].get_ydata(), e[2])


def test_deflection_figure_zooms_on_the_largest_deflection(short_run):
    from sdrectl.paper import figures
    fig = figures._deflection_figure(short_run, "deflections")
    full, zoom = fig.axes
    t0, t1 = zoom.lines[0].get_xdata()[[0, -1]]
    assert t1 - t0 == pytest.approx(min(figures.ZOOM_WINDOW,
                                        short_run.t[-1]), abs=0.011)
    peak = short_run.t[np.argmax(np.abs(short_run.deflection).max(axis=0))]
    assert t0 <= peak <= t1


def test_diagnostics_figure_draws_the_tolerances(short_run):
    from sdrectl.paper import figures
    fig = figures._diagnostics_figure(short_run, "checks")
    margins, damping, modes = fig.axes
    tol_lines = [line for line in margins.lines
                 if np.all(np.asarray(line.get_ydata()) == 1e-8)]
    assert len(tol_lines) == 1
    assert any(np.all(np.asarray(line.get_ydata()) == 0.05)
               for line in damping.lines)
    np.testing.assert_array_equal(modes.lines[0].get_ydata(),
                                  short_run.log.nonstable_modes)
    text = " ".join(t.get_text() for t in fig.texts)
    assert "Jumps in the margins" in text
    assert "Controllable dimension (staircase): 12 at every step" in text


# ------------------------------------------------------ full regression
def _expected():
    with open(os.path.join(DATA, "expected_metrics.json")) as fh:
        return json.load(fh)


def _lookup(document, dotted):
    value = document
    for key in dotted.split("/"):
        value = value[key]
    return value


@pytest.mark.slow
def test_full_reproduction_matches_stored_values(tmp_path):
    expected = _expected()
    doc = run.reproduce(("nominal", "model-error"), str(tmp_path),
                        t_final=expected["settings"]["t_final"],
                        reading=expected["settings"]["reading"],
                        progress=False, jobs=2, figures=False)
    tol = expected["tolerance"]
    for key, value in expected["values"].items():
        ours = _lookup(doc, key)
        if isinstance(value, bool) or isinstance(value, int):
            assert ours == value, key
        else:
            assert ours == pytest.approx(value, rel=tol["rel"],
                                         abs=tol["abs"]), key
    for case in ("nominal", "model-error"):
        metrics = doc["cases"][case]["metrics"]
        for k in ("x", "y", "orientation_deg"):   # settled onto the offset
            assert metrics["steady_state_offset"][k] == pytest.approx(
                metrics["final_error"][k], rel=1e-3), (case, k)


@pytest.mark.parametrize("study, text", [
    ({"jobs": 1}, " (--jobs 1)"), ({"jobs": 2}, " (--jobs 2)"),
    ({}, ""),                      # a study.json from before it said
])
def test_the_document_quotes_the_studys_own_jobs(study, text):
    from sdrectl.paper import document
    assert document._jobs(study) == text
