"""Tests of sdrectl.diagnostics: pointwise tests and the diagnostics log."""

import logging
import math

import numpy as np
import pytest

from sdrectl import diagnostics
from sdrectl.diagnostics import (DiagnosticsLog, PointwiseDiagnostics,
                                 controllability_staircase, detectability,
                                 log_record, naive_controllability_rank,
                                 pbh_margins, pbh_observability_margins,
                                 pointwise_diagnostics, stabilizability,
                                 symmetric_sqrt)
from sdrectl.exceptions import SDREArgumentError, SDREDimensionError
from sdrectl.riccati import care, dare

EPS = np.finfo(float).eps


def hidden_uncontrollable_system(seed=0):
    """6 states, 2 inputs; modes -1 and -0.5 uncontrollable, then mixed."""
    rng = np.random.default_rng(seed)
    A = np.block([[rng.standard_normal((4, 4)), rng.standard_normal((4, 2))],
                  [np.zeros((2, 4)), np.diag([-1.0, -0.5])]])
    B = np.vstack([rng.standard_normal((4, 2)), np.zeros((2, 2))])
    T = rng.standard_normal((6, 6))
    return np.linalg.solve(T, A @ T), np.linalg.solve(T, B)


def diagonal_spread(n):
    return np.diag(np.arange(1.0, n + 1)), np.ones((n, 1))


def scaled_chain(n, gain=1e4):
    A = np.diag(np.full(n - 1, gain), 1)
    B = np.zeros((n, 1))
    B[-1] = 1.0
    return A, B


# ------------------------------------------------------ controllability


@pytest.mark.parametrize("system, n", [
    (diagonal_spread(12), 12),
    (scaled_chain(5), 5),
    (scaled_chain(6), 6),
])
def test_controllable_pair_with_rank_deficient_krylov_matrix(system, n):
    A, B = system
    assert naive_controllability_rank(A, B) < n
    assert controllability_staircase(A, B) == n
    assert np.min(pbh_margins(A, B)) > 1e-5
    diag = pointwise_diagnostics(A, B, np.eye(n), level="full")
    assert diag.controllable and diag.pbh_controllable
    assert diag.controllable_dim == n
    assert diag.naive_rank < n


@pytest.mark.parametrize("A, B, expected", [
    (np.diag([1.0, 2.0]), [[1.0], [0.0]], 1),
    (np.diag([1.0, 2.0]), [[1.0], [1.0]], 2),
    (np.diag([2.0, 2.0]), [[1.0], [1.0]], 1),     # repeated mode, one input
    (np.diag([2.0, 2.0]), np.eye(2), 2),
    (np.zeros((3, 3)), np.zeros((3, 1)), 0),
    (*hidden_uncontrollable_system(), 4),
])
def test_staircase_dimension(A, B, expected):
    assert controllability_staircase(A, B) == expected


@pytest.mark.parametrize("A, B", [
    diagonal_spread(12), scaled_chain(5), hidden_uncontrollable_system(1),
    (np.diag([2.0, 2.0]), np.ones((2, 1))),
    (np.random.default_rng(3).standard_normal((7, 7)),
     np.random.default_rng(4).standard_normal((7, 2))),
])
def test_numpy_staircase_agrees_with_slicot(A, B, monkeypatch):
    with_slicot = controllability_staircase(A, B)
    monkeypatch.setattr(diagnostics, "slycot", None)
    assert controllability_staircase(A, B) == with_slicot


def test_pbh_margins_scaling_is_invariant():
    A, B = hidden_uncontrollable_system()
    np.testing.assert_allclose(pbh_margins(1e6 * A, 1e6 * B, 1e6 *
                                           np.linalg.eigvals(A)),
                               pbh_margins(A, B, np.linalg.eigvals(A)),
                               rtol=1e-8, atol=1e-14)


def test_pbh_margins_flag_exactly_the_uncontrollable_modes():
    A, B = hidden_uncontrollable_system()
    eigs = np.linalg.eigvals(A)
    margins = pbh_margins(A, B, eigs)
    hidden = np.isclose(eigs, -1.0) | np.isclose(eigs, -0.5)
    assert hidden.sum() == 2
    assert np.all(margins[hidden] < 1e-12)
    assert np.all(margins[~hidden] > 1e-3)


# ------------------------------------------------- stabilizability/detect.

@pytest.mark.parametrize("A, B, discrete, stabilizable", [
    (np.diag([1.0, -1.0]), [[0.0], [1.0]], False, False),  # unstable hidden
    (np.diag([-1.0, 1.0]), [[0.0], [1.0]], False, True),   # stable hidden
    (np.diag([0.0, -1.0]), [[0.0], [1.0]], False, False),  # marginal hidden
    (np.diag([1.5, 0.5]), [[0.0], [1.0]], True, False),
    (np.diag([0.5, 1.5]), [[0.0], [1.0]], True, True),
    (np.diag([-1.0, 0.5]), [[0.0], [1.0]], True, False),   # |λ| = 1 hidden
    (np.diag([-2.0, -3.0]), np.zeros((2, 1)), False, True),
])
def test_stabilizability(A, B, discrete, stabilizable):
    result, margin = stabilizability(A, B, discrete=discrete)
    assert result is stabilizable
    if stabilizable:
        assert margin > 1e-3
    else:
        assert margin < 1e-12


def test_stable_uncontrollable_mode_is_stabilizable_not_controllable():
    A, B = np.diag([-1.0, 2.0]), np.array([[0.0], [1.0]])
    diag = pointwise_diagnostics(A, B, np.eye(2), level="full")
    assert diag.stabilizable and not diag.controllable
    assert not diag.pbh_controllable
    assert diag.controllable_dim == 1
    assert diag.pbh_controllability_margin < 1e-12
    assert diag.stabilizability_margin > 0.1
    assert diag.ok


def test_unstable_uncontrollable_mode_is_flagged():
    A, B = np.diag([1.0, -1.0]), np.array([[0.0], [1.0]])
    diag = pointwise_diagnostics(A, B, np.eye(2))
    assert not diag.stabilizable and not diag.ok
    assert diag.stabilizability_margin < 1e-12
    assert diag.failed_checks() == [
        "not stabilizable (PBH margin 0 <= 1e-08)"]


def test_stabilizability_without_unstable_modes_has_infinite_margin():
    assert stabilizability(-np.eye(3), np.zeros((3, 1))) == (True, math.inf)


@pytest.mark.parametrize("C, discrete, detectable", [
    ([[1.0, 0.0]], False, True),     # unobservable mode is stable
    ([[0.0, 1.0]], False, False),    # unstable mode unobservable
    ([[1.0, 1.0]], False, True),
    (np.zeros((1, 2)), False, False),
    ([[0.0, 1.0]], True, False),     # |1| is not Schur stable
])
def test_detectability(C, discrete, detectable):
    A = np.diag([1.0, -1.0]) if not discrete else np.diag([1.0, 0.5])
    result, margin = detectability(A, C, discrete=discrete)
    assert result is detectable
    assert (margin > 1e-3) if detectable else (margin < 1e-12)


def test_observability_margins_are_dual_of_controllability():
    A, B = hidden_uncontrollable_system()
    eigs = np.linalg.eigvals(A)
    np.testing.assert_allclose(
        pbh_observability_margins(A.T, B.T, eigs, balance=False),
        pbh_margins(A, B, eigs, balance=False), rtol=1e-12, atol=1e-15)


def test_observability_margins_match_definition_at_complex_modes():
    rng = np.random.default_rng(5)
    A = rng.standard_normal((4, 4))
    C = rng.standard_normal((1, 4))
    eigs = np.linalg.eigvals(A)
    assert np.any(eigs.imag != 0)
    stacked = np.vstack([A, C])
    expected = [np.linalg.svd(np.vstack([A - lam * np.eye(4), C]),
                              compute_uv=False)[-1]
                / np.linalg.norm(stacked, 2) for lam in eigs]
    np.testing.assert_allclose(
        pbh_observability_margins(A, C, eigs, balance=False), expected,
        rtol=1e-10)


@pytest.mark.parametrize("weight, detectable", [
    (np.diag([1.0, 0.0]), True),
    (np.diag([0.0, 1.0]), False),
    (np.array([[1.0, 1.0], [1.0, 1.0]]), True),     # rank one, sees mode 1
    (np.array([[0.0, 1.0]]), False),                # factor, not a weight
])
def test_pointwise_detectability_uses_weight_square_root(weight, detectable):
    A, B = np.diag([1.0, -1.0]), np.array([[1.0], [1.0]])
    diag = pointwise_diagnostics(A, B, weight)
    assert diag.detectable is detectable
    assert diag.ok is detectable


def test_symmetric_sqrt_clips_rounding_noise():
    C = np.array([[1.0, 2.0, 3.0]])
    W = C.T @ C
    root = symmetric_sqrt(W - 1e-17 * np.eye(3))
    np.testing.assert_allclose(root @ root, W, atol=1e-12)
    assert np.linalg.matrix_rank(root, tol=1e-12) == 1


# ----------------------------------------------------- pointwise figures

def test_pointwise_diagnostics_closed_loop_figures_from_solution():
    A = np.array([[0.0, 1.0], [0.0, 0.0]])
    B = np.array([[0.0], [1.0]])
    sol = care(A, B, np.eye(2), 1.0)
    from_x = pointwise_diagnostics(A, B, np.eye(2), X=sol.X, R=1.0)
    given = pointwise_diagnostics(A, B, np.eye(2), cl_eigs=sol.eigenvalues,
                                  residual=sol.residual)
    assert from_x.riccati_residual == pytest.approx(sol.residual, abs=1e-15)
    for diag in (from_x, given):
        assert diag.min_damping == pytest.approx(np.sqrt(3) / 2, rel=1e-12)
        assert diag.max_cl_real == pytest.approx(-np.sqrt(3) / 2, rel=1e-12)
        assert diag.ok


def test_pointwise_diagnostics_discrete_figures():
    A = np.array([[1.0, 0.1], [0.0, 1.0]])
    B = np.array([[0.005], [0.1]])
    sol = dare(A, B, np.eye(2), 1.0)
    diag = pointwise_diagnostics(A, B, np.eye(2), X=sol.X, R=1.0,
                                 discrete=True)
    s = np.log(sol.eigenvalues)
    assert diag.max_cl_real == pytest.approx(np.max(np.abs(sol.eigenvalues)))
    assert diag.min_damping == pytest.approx(np.min(-s.real / np.abs(s)))
    assert diag.riccati_residual < 1e-12 and diag.ok


@pytest.mark.parametrize("cl_eigs, residual, discrete, failure", [
    ([-1.0, 0.5], 1e-14, False, "closed loop not stable (max Re eig = 0.5)"),
    ([-1.0, -2.0], 1e-3, False, "Riccati residual 0.001 > 1e-08"),
    ([0.5, 1.2], 1e-14, True, "closed loop not stable (max |eig| = 1.2)"),
])
def test_failed_checks_name_the_figure(cl_eigs, residual, discrete, failure):
    A, B = np.diag([0.5, -0.5]), np.eye(2)
    diag = pointwise_diagnostics(A, B, np.eye(2), cl_eigs=np.array(cl_eigs),
                                 residual=residual, discrete=discrete)
    assert not diag.ok
    assert diag.failed_checks() == [failure]


@pytest.mark.parametrize("eigs, discrete, expected", [
    ([-1.0 + 1.0j, -1.0 - 1.0j], False, 1 / np.sqrt(2)),
    ([0.0, -1.0], False, 0.0),
    ([-3.0], False, 1.0),
    ([0.0, 0.5], True, 1.0),
    ([1.0, 0.5], True, 0.0),
    ([-0.5], True, np.log(2) / np.hypot(np.log(2), np.pi)),
])
def test_damping_ratio(eigs, discrete, expected):
    A, B = -np.eye(len(eigs)), np.eye(len(eigs))
    diag = pointwise_diagnostics(A, B, np.eye(len(eigs)),
                                 cl_eigs=np.array(eigs), discrete=discrete)
    assert diag.min_damping == pytest.approx(expected, abs=1e-15)


def test_unknown_figures_are_nan_and_not_held_against_ok():
    diag = pointwise_diagnostics(-np.eye(2), np.eye(2), np.eye(2))
    assert math.isnan(diag.riccati_residual)
    assert math.isnan(diag.min_damping) and math.isnan(diag.max_cl_real)
    assert diag.ok and diag.failed_checks() == []


@pytest.mark.parametrize("call, error, message", [
    (lambda: pointwise_diagnostics(np.eye(2), np.ones((3, 1)), np.eye(2)),
     SDREDimensionError, r"B must be 2 x m"),
    (lambda: pointwise_diagnostics(np.eye(2), np.ones((2, 1)), np.eye(3)),
     SDREDimensionError, r"Qh_or_weight must be an 2 x 2 weight"),
    (lambda: stabilizability([[np.nan, 0], [0, 1]], [[1], [1]]),
     SDREArgumentError, "A contains NaN"),
    (lambda: detectability(np.eye(2), np.ones((1, 3))),
     SDREDimensionError, r"C must be p x 2"),
    (lambda: controllability_staircase(np.ones((2, 3)), np.ones((2, 1))),
     SDREDimensionError, "A must be square"),
])
def test_diagnostics_input_errors(call, error, message):
    with pytest.raises(error, match=message):
        call()


# ------------------------------------------------------------------- log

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
