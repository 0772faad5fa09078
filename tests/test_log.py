"""Tests of sdrectl.log: the diagnostics table and a controller's log."""

import logging
import math

import control as ct
import numpy as np
import pytest

import sdrectl
from sdrectl.diagnostics import PointwiseDiagnostics, pointwise_diagnostics
from sdrectl.exceptions import SDREArgumentError, SDREDimensionError
from sdrectl.log import ControllerLog, DiagnosticsLog, LogSummary, log_record


def _diag(ok=True, margin=0.5, residual=1e-14):
    A = np.diag([1.0, -1.0]) if not ok else np.diag([-1.0, 1.0])
    return pointwise_diagnostics(A, np.array([[0.0], [1.0]]), np.eye(2),
                                 residual=residual,
                                 cl_eigs=np.array([-1.0, -margin]))


def make_log():
    log = DiagnosticsLog()
    log.append(0.2, [1.0, 2.0], _diag(), solve_time=1e-4, action="solve")
    log.append(0.1, [1.0, 2.0], _diag(ok=False), solve_time=2e-4,
               action="hold")
    log.append(0.2, [1.0, 2.0], _diag(), solve_time=3e-4)   # duplicate
    log.append(0.2, [1.5, 2.0], _diag(residual=1e-9))       # rejected step
    return log


def test_log_length_indexing_and_iteration():
    log = make_log()
    assert len(log) == 4
    record = log[1]
    assert record["t"] == 0.1 and not record["ok"]
    assert record["action"] == "hold"
    np.testing.assert_array_equal(record["x"], [1.0, 2.0])
    assert [r["t"] for r in log] == [0.2, 0.1, 0.2, 0.2]
    assert log[3]["solve_time"] is None


def test_log_columns_as_arrays():
    log = make_log()
    np.testing.assert_array_equal(log.t, [0.2, 0.1, 0.2, 0.2])
    assert log.x.shape == (4, 2)
    assert log["stabilizability_margin"].shape == (4,)
    assert log.ok.dtype == bool
    assert log.controllable_dim.dtype.kind == "i"
    np.testing.assert_array_equal(log.solve_time[:3], [1e-4, 2e-4, 3e-4])
    assert math.isnan(log.solve_time[3])
    assert list(log.action) == ["solve", "hold", "", ""]
    with pytest.raises(AttributeError):
        log.no_such_column
    with pytest.raises(KeyError):
        log["no_such_column"]


def test_log_structured_array_has_every_field():
    table = make_log().as_array()
    expected = ({"t", "x", "solve_time", "action"}
                | {name for name in PointwiseDiagnostics.__dataclass_fields__})
    assert set(table.dtype.names) == expected
    assert table.shape == (4,)
    assert table["x"].shape == (4, 2)
    assert table["riccati_residual"][3] == 1e-9
    assert table["ok"].tolist() == [True, False, True, True]


def test_log_to_dict_matches_columns():
    log = make_log()
    as_dict = log.to_dict()
    assert set(as_dict) == set(log.columns)
    np.testing.assert_array_equal(as_dict["detectability_margin"],
                                  log.detectability_margin)


def test_sorted_orders_by_time_and_drops_exact_duplicates():
    log = make_log()
    ordered = log.sorted()
    assert len(ordered) == 3
    np.testing.assert_array_equal(ordered.t, [0.1, 0.2, 0.2])
    np.testing.assert_array_equal(ordered.x, [[1.0, 2.0], [1.0, 2.0],
                                              [1.5, 2.0]])
    assert ordered[1]["solve_time"] == 1e-4        # first occurrence kept
    assert len(log) == 4                           # original untouched


def test_failures_and_summary():
    log = make_log()
    failures = log.failures()
    assert len(failures) == 1 and failures[0]["t"] == 0.1
    summary = log.summary()
    assert summary["records"] == 4 and summary["failures"] == 1
    assert summary["all_stabilizable"] is False
    assert summary["all_ok"] is False
    assert summary["min_stabilizability_margin"] == 0.0
    assert summary["max_riccati_residual"] == 1e-9
    assert summary["t_min"] == 0.1 and summary["t_max"] == 0.2
    healthy = log.sorted()[1:]
    assert healthy.summary()["all_stabilizable"] is True


def test_clear_repr_and_str():
    log = make_log()
    assert "4 records" in repr(log) and "failures=1" in repr(log)
    text = str(log)
    assert text.splitlines()[0] == repr(log)
    assert len(text.splitlines()) == 2 + len(log)
    log.clear()
    assert len(log) == 0 and repr(log) == "DiagnosticsLog(0 records)"
    assert log.summary()["records"] == 0


def test_log_rejects_inconsistent_records():
    log = make_log()
    with pytest.raises(SDREDimensionError, match="x must have 2 entries"):
        log.append(0.3, [1.0, 2.0, 3.0], _diag())
    with pytest.raises(SDREArgumentError, match="clash"):
        log.append(0.3, [1.0, 2.0], _diag(), ok=1.0)
    with pytest.raises(SDREArgumentError, match="PointwiseDiagnostics"):
        log.append(0.3, [1.0, 2.0], {"ok": True})


def test_log_record_levels_and_messages(caplog):
    logger = logging.getLogger("sdrectl")
    with caplog.at_level(logging.DEBUG, logger="sdrectl"):
        log_record(logger, 0.5, _diag())
        log_record(logger, 0.75, _diag(ok=False))
    first, second = caplog.records
    assert first.levelno == logging.DEBUG and "ok" in first.getMessage()
    assert second.levelno == logging.WARNING
    assert second.getMessage() == (
        "t=0.75: SDRE pointwise check failed: "
        "not stabilizable (PBH margin 0 <= 1e-08)")


# ------------------------------------------------------------- summaries
def test_summary_of_an_empty_log_claims_nothing():
    summary = DiagnosticsLog().summary()
    assert isinstance(summary, LogSummary)
    assert summary["all_ok"] is None and summary["all_stabilizable"] is None
    assert str(summary) == "empty log: nothing was solved or checked"


def test_summary_prints_a_readable_table():
    text = str(make_log().summary())
    lines = text.splitlines()
    assert lines[0].startswith("1 of 4 records FAILED a check")
    assert lines[1].split() == ["records", "4"]
    assert any(line.startswith("stabilizable at every record")
               and line.endswith("False") for line in lines)
    assert any(line.startswith("smallest margin / tolerance")
               for line in lines)
    assert "{" not in text


def test_margins_are_reported_relative_to_their_tolerance():
    log = DiagnosticsLog()
    log.append(0.0, [0.0, 1.0], pointwise_diagnostics(
        np.diag([1.0, -1.0]), [[1.0], [1e-7]], np.eye(2), residual=0.0))
    s = log.summary()
    assert s["min_margin_over_tol"] == pytest.approx(
        min(s["min_stabilizability_margin"], s["min_detectability_margin"])
        / s["margin_tol"])


# ------------------------------------------------- a controller's log view
def _trace(log, entries):
    for t, index, *direct in entries:
        log.note_evaluation(t, index, direct=bool(direct and direct[0]))


def _controller_log(times):
    log = ControllerLog()
    for k, t in enumerate(times):
        log.append(t, [float(k), 0.0], _diag())
    return log


def test_view_keeps_the_last_evaluation_of_each_time_of_the_latest_pass():
    log = _controller_log([0.0, 0.0, 0.1, 0.1, 0.05, 0.0, 0.1])
    # a first pass: phantom then converged solves at 0 and 0.1, a stage
    # at 0.05; then the output sweep re-evaluates 0 and 0.1
    _trace(log, [(0.0, 0), (0.0, 1), (0.1, 2), (0.1, 3), (0.05, 4),
                 (0.0, 5), (0.1, 6)])
    assert len(log.raw) == 7
    np.testing.assert_array_equal(log.t, [0.0, 0.1])
    np.testing.assert_array_equal(log.x[:, 0], [5.0, 6.0])
    assert log.accepted_indices() == [5, 6]


def test_view_reports_the_evaluation_time_of_a_cache_hit():
    log = _controller_log([0.0])
    _trace(log, [(0.0, 0), (0.5, 0), (1.0, 0)])    # a state held constant
    np.testing.assert_array_equal(log.t, [0.0, 0.5, 1.0])
    np.testing.assert_array_equal(log.raw.t, [0.0])


def test_direct_calls_are_each_kept():
    log = _controller_log([0.0, 0.0])
    _trace(log, [(0.0, 0, True), (0.0, 1, True)])
    assert len(log) == 2


def test_evaluations_without_a_record_leave_no_row():
    log = _controller_log([0.1])
    _trace(log, [(0.0, None), (0.1, 0)])
    np.testing.assert_array_equal(log.t, [0.1])
    log.clear()
    assert len(log) == 0 and len(log.raw) == 0


def pendulum():
    return sdrectl.sdresys(
        lambda x, p: [[0, 1], [-np.sinc(x[0] / np.pi), -0.1]],
        lambda x, p: [[0], [1]], states=["theta", "omega"], inputs=["tau"],
        name="pend")


def test_summing_junction_phantoms_never_reach_the_log():
    """The issue's case: an error junction e = p - p_d in front of a block."""
    plant = pendulum()
    model = sdrectl.sdresys(plant.sdc_A, plant.sdc_B, states=["e0", "e1"],
                            inputs=["tau"], name="err_model")
    ctrl = sdrectl.sdre_regulator(model, np.diag([100.0, 1.0]), 1.0, dt=0.05)
    ref = ct.nlsys(None, lambda t, x, u, p: [0.3, 0.0], inputs=0,
                   outputs=["pr0", "pr1"], dt=0.05, name="ref")
    # a static block between reference and junction: interconnect's
    # fixed-point passes then feed the regulator e = p - 0 first
    gain = ct.nlsys(None, lambda t, x, u, p: np.asarray(u), inputs=["pr0", "pr1"],
                    outputs=["pd0", "pd1"], dt=0.05, name="gain")
    junctions = [ct.summing_junction(inputs=[y, "-" + yd], outputs=[e],
                                     dt=0.05, name=f"sum_{e}")
                 for y, yd, e in (("theta", "pd0", "e0"),
                                  ("omega", "pd1", "e1"))]
    loop = ct.interconnect(
        [sdrectl.discretize(plant, 0.05), ctrl, ref, gain, *junctions],
        outputs=["theta", "omega"])
    t = np.arange(0, 2.0, 0.05)
    resp = ct.input_output_response(loop, t, X0=[1.0, 0.0])
    e = np.vstack([resp.outputs[0] - 0.3, resp.outputs[1]])
    log = ctrl.log
    np.testing.assert_array_equal(log.t, t[e[0] != 0])
    np.testing.assert_allclose(log.x, e[:, e[0] != 0].T, rtol=0, atol=1e-15)
    summary = log.summary()
    assert summary["unaccepted_solves"] > 0
    assert summary["solves"] == ctrl.nsolves == len(log.raw)
    assert summary["unaccepted_solves"] == len(log.raw) - len(log)


def test_diagnostics_off_is_said_plainly():
    ctrl = sdrectl.sdre_regulator(pendulum(), np.eye(2), 1.0,
                                  diagnostics=False)
    for x in ([0.1, 0.0], [0.2, 0.0], [0.3, 0.0]):
        ctrl.control(x)
    summary = ctrl.log.summary()
    assert summary["records"] == 0 and summary["all_stabilizable"] is None
    assert summary["solves"] == 3 == summary["unchecked_solves"]
    assert str(summary).startswith("3 Riccati solves, none checked")


def test_extra_names_are_checked_whenever_they_change():
    d = pointwise_diagnostics(np.array([[-1.0]]), np.array([[1.0]]),
                              np.eye(1), residual=0.0)
    log = DiagnosticsLog()
    for _ in range(2):
        log.append(0.0, [1.0], d, action="solved", nsolves=1)
    log.append(0.1, [1.0], d, nsolves=2, action="held")    # reordered
    log.append(0.2, [1.0], d, action="solved", cause="x")  # a new name
    assert log.columns[-3:] == ("action", "nsolves", "cause")
    assert log.cause.tolist() == ["", "", "", "x"]
    with pytest.raises(SDREArgumentError, match="clash with built-in"):
        log.append(0.3, [1.0], d, action="solved", ok=1)
    with pytest.raises(SDREArgumentError, match="clash with built-in"):
        log.append(0.3, [1.0], d, action="solved", ok=1)
    assert len(log) == 4
    log.clear()
    with pytest.raises(SDREArgumentError, match="clash with built-in"):
        log.append(0.0, [1.0], d, level="x")


# ------------------------------- the log after python-control's drivers
def _regulator_loop():
    """A 2-state SDRE regulator loop (diagnostics 'lean', the default)."""
    ctrl, loop = sdrectl.create_sdre_iosystem(pendulum(), np.eye(2), 1.0)
    return ctrl, loop


def _assert_every_check_reported(ctrl):
    summary = ctrl.log.summary()
    assert summary["solves"] == ctrl.nsolves > 0
    assert summary["checked_solves"] == ctrl.nsolves
    assert summary["records"] == len(ctrl.log.raw) == ctrl.nsolves
    assert summary["failures"] == 0 and summary["all_ok"] is True
    text = str(summary)
    assert "diagnostics were off" not in text
    assert text.splitlines()[0].startswith(
        f"every check passed at all {ctrl.nsolves} records")
    assert text.splitlines()[1] == (
        f"{ctrl.nsolves} Riccati solves, {ctrl.nsolves} checked; "
        f"{ctrl.nsolves} records in all, 0 failed")
    return summary


def test_summary_after_a_phase_portrait_reports_every_check():
    pytest.importorskip("matplotlib")
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    ctrl, loop = _regulator_loop()
    ct.phase_plane_plot(loop, [-3, 3, -3, 3], 3, gridspec=[4, 4])
    plt.close("all")
    summary = _assert_every_check_reported(ctrl)
    # many states at t = 0 only: no trajectory, and it is said so
    assert len(ctrl.log) == 0 == summary["trajectory_records"]
    assert str(ctrl.log.summary(view="trajectory")).startswith(
        "no trajectory yet")


def test_summary_after_find_eqpt_reports_every_check():
    ctrl, loop = _regulator_loop()
    eq = ct.find_eqpt(loop, [0.3, 0.1], [])
    np.testing.assert_allclose(eq[0], [0.0, 0.0], atol=1e-6)
    _assert_every_check_reported(ctrl)


def test_linearize_after_a_run_keeps_the_trajectory():
    ctrl, loop = _regulator_loop()
    t = np.linspace(0, 5, 51)
    resp = ct.input_output_response(loop, t, X0=[1.0, 0.0])
    before = len(ctrl.log.raw)
    ct.linearize(loop, [0.1, 0.0], [])
    assert len(ctrl.log.raw) > before          # the linearisation's solves
    np.testing.assert_array_equal(ctrl.log.t, t)
    np.testing.assert_array_equal(ctrl.log.x, resp.states.T)
    _assert_every_check_reported(ctrl)


def test_t_eval_keeps_the_returned_trajectory():
    ctrl, loop = _regulator_loop()
    t_eval = np.linspace(0.5, 5, 46)
    resp = ct.input_output_response(loop, np.linspace(0, 5, 6),
                                    X0=[1.0, 0.0], t_eval=t_eval)
    np.testing.assert_array_equal(ctrl.log.t, t_eval)
    np.testing.assert_array_equal(ctrl.log.x, resp.states.T)
    _assert_every_check_reported(ctrl)


def test_a_second_run_replaces_the_first_in_the_trajectory():
    ctrl, loop = _regulator_loop()
    ct.input_output_response(loop, np.linspace(0, 5, 51), X0=[1.0, 0.0])
    t = np.linspace(2, 5, 31)
    resp = ct.input_output_response(loop, t, X0=[0.5, 0.0])
    np.testing.assert_array_equal(ctrl.log.t, t)
    np.testing.assert_array_equal(ctrl.log.x, resp.states.T)
    np.testing.assert_array_equal(ctrl.log.trajectory().x, resp.states.T)
    summary = _assert_every_check_reported(ctrl)
    assert summary["trajectory_records"] == 31
    assert summary["passes"] >= 4            # two runs, each with its sweep
    assert ctrl.log.summary(view="trajectory")["records"] == 31


def test_a_failure_off_the_trajectory_is_reported():
    log = _controller_log([0.0, 0.0, 0.1])
    log.append(0.0, [9.0, 0.0], _diag(ok=False))       # e.g. linearize's
    _trace(log, [(0.0, 0), (0.0, 1), (0.1, 2), (0.0, 3)])
    np.testing.assert_array_equal(log.x[:, 0], [1.0, 2.0])
    everything = log.summary()
    assert everything["all_ok"] is False and everything["failures"] == 1
    assert everything["records"] == 4 and everything["view"] == "all"
    assert log.summary(view="trajectory")["all_ok"] is True
    np.testing.assert_array_equal(log.failures().x, [[9.0, 0.0]])


def test_passes_split_where_time_goes_back_and_single_times_are_not_trajectories():
    log = _controller_log([0.0, 0.1, 0.2, 0.1, 0.1])
    _trace(log, [(0.0, 0), (0.1, 1), (0.2, 2), (0.1, 3), (0.1, 4)])
    assert log.passes() == 2
    assert log.accepted_indices() == [0, 1, 2]   # [0.1, 0.1]: one time


def test_summary_view_is_checked():
    with pytest.raises(SDREArgumentError, match="view must be 'all' or "
                       "'trajectory'; received 'raw'"):
        ControllerLog().summary(view="raw")


# --- the plain answer that leads the printed summary (issue 22) -------------

def _diag_log(*cases):
    from sdrectl.diagnostics import pointwise_diagnostics
    log = DiagnosticsLog()
    for t, (A, B, residual) in enumerate(cases):
        log.append(0.1 * t, [1.0, 0.0],
                   pointwise_diagnostics(np.array(A, float), np.array(B, float),
                                         np.eye(2), residual=residual))
    return log


CHAIN = ([[0, 1], [0, 0]], [[0], [1]], 1e-15)
UNREACHABLE_UNSTABLE = ([[1, 0], [0, -1]], [[0], [1]], 1e-15)
INACCURATE = ([[0, 1], [0, 0]], [[0], [1]], 1e-3)


def test_the_verdict_says_every_check_passed_and_how_far_from_failing():
    summary = _diag_log(CHAIN, CHAIN).summary()
    assert summary.verdict().startswith("every check passed at all 2 records")
    assert f"{summary['min_margin_over_tol']:.3g} x its tolerance" in \
        summary.verdict()
    assert str(summary).splitlines()[0] == summary.verdict()
    assert summary["failed"] == {} and summary["failure_times"] is None


def test_the_verdict_names_each_failed_check_and_when():
    summary = _diag_log(CHAIN, UNREACHABLE_UNSTABLE, INACCURATE).summary()
    assert summary["failed"] == {"not stabilizable": 1,
                                 "Riccati residual above tolerance": 1}
    assert summary["failure_times"] == (pytest.approx(0.1), pytest.approx(0.2))
    assert summary.verdict().startswith(
        "2 of 3 records FAILED a check, at t = 0.1 to 0.2 s: 1 not "
        "stabilizable, 1 Riccati residual above tolerance")
    assert str(summary).splitlines()[0] == summary.verdict()


def test_the_verdict_of_an_empty_log_is_empty():
    assert DiagnosticsLog().summary().verdict() == ""
