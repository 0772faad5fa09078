"""Tests of sdrectl.diagnostics: the pointwise tests (the log: test_log.py)."""

import logging
import math

import numpy as np
import pytest

from sdrectl import diagnostics
from sdrectl.diagnostics import (PointwiseDiagnostics,
                                 controllability_staircase, detectability,
                                 naive_controllability_rank,
                                 pbh_margins, pbh_observability_margins,
                                 pointwise_diagnostics, stabilizability,
                                 symmetric_sqrt)
from sdrectl.exceptions import SDREArgumentError, SDREDimensionError
from sdrectl.log import DiagnosticsLog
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


@pytest.mark.parametrize("tol", [1.0, 2.0, -1e-9, float("nan"), float("inf"),
                                 "small", True, None])
def test_staircase_refuses_a_tolerance_outside_zero_one(tol):
    A, B = np.diag([1.0, 2.0]), np.array([[1.0], [1.0]])
    if tol is None:
        assert controllability_staircase(A, B, tol=tol) == 2
        return
    # SLICOT's AB01ND ends the process (LAPACK xerbla) on tol > 1
    for b in (B, np.zeros((2, 1))):
        with pytest.raises(SDREArgumentError,
                           match=r"tol must be a number in \[0, 1\)"):
            controllability_staircase(A, b, tol=tol)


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
     SDREDimensionError,
     r"Qh_or_weight must be a weight of shape \(2, 2\) or a factor of "
     r"shape \(p, 2\); received shape \(3, 3\)"),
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


# ------------------------------------------------------------- levels

LEVEL_SYSTEMS = [
    hidden_uncontrollable_system(0),
    hidden_uncontrollable_system(2),
    diagonal_spread(6),
    (np.diag([1.0, -1.0]), np.array([[0.0], [1.0]])),
    (np.random.default_rng(7).standard_normal((8, 8)),
     np.random.default_rng(8).standard_normal((8, 2))),
]


@pytest.mark.parametrize("A, B", LEVEL_SYSTEMS)
def test_lean_and_full_levels_agree_on_what_both_compute(A, B):
    n = A.shape[0]
    lean = pointwise_diagnostics(A, B, np.eye(n), level="lean")
    full = pointwise_diagnostics(A, B, np.eye(n), level="full")
    for name in ("ok", "controllable", "controllable_dim", "stabilizable",
                 "detectable"):
        assert getattr(lean, name) == getattr(full, name), name
    for name in ("stabilizability_margin", "detectability_margin",
                 "stabilizability_ratio", "detectability_ratio"):
        assert getattr(lean, name) == pytest.approx(getattr(full, name),
                                                    rel=1e-12), name
    assert lean.failed_checks() == full.failed_checks()
    assert (lean.level, full.level) == ("lean", "full")
    assert full.naive_rank == naive_controllability_rank(A, B)
    assert full.pbh_controllable in (True, False)
    assert full.pbh_controllability_margin == pytest.approx(
        np.min(pbh_margins(A, B)), rel=1e-12)


def test_lean_level_leaves_the_full_only_figures_unknown():
    A, B = hidden_uncontrollable_system()
    lean = pointwise_diagnostics(A, B, np.eye(6))
    assert lean.level == "lean"                          # the default
    assert lean.naive_rank == -1 and lean.pbh_controllable is None
    assert math.isnan(lean.pbh_controllability_margin)
    assert lean.ok and lean.failed_checks() == []


def test_lean_and_full_columns_in_the_log():
    A, B = hidden_uncontrollable_system()
    log = DiagnosticsLog()
    log.append(0.0, np.zeros(6), pointwise_diagnostics(A, B, np.eye(6)))
    log.append(0.1, np.zeros(6), pointwise_diagnostics(A, B, np.eye(6)))
    assert np.all(np.isnan(log.pbh_controllability_margin))
    assert log.naive_rank.tolist() == [-1, -1]
    assert log.summary()["all_ok"] is True


@pytest.mark.parametrize("options, message", [
    (dict(level="medium"), r"level must be one of \('lean', 'full'\); "
                           r"received 'medium'"),
    (dict(margin_tol=-1.0), "margin_tol must be a positive finite number"),
    (dict(margin_tol="small"), "margin_tol must be a positive finite"),
    (dict(residual_tol=float("nan")), "residual_tol must be a positive"),
    (dict(damping_tol=1.5), r"damping_tol must be a number in \[0, 1\]"),
    (dict(balance="yes"), "balance must be True or False"),
])
def test_bad_options_are_named(options, message):
    with pytest.raises(SDREArgumentError, match=message):
        pointwise_diagnostics(-np.eye(2), np.eye(2), np.eye(2), **options)


# ------------------------------------------------------ balanced margins

def badly_scaled(seed=0):
    """A controllable pair, then the same pair in states scaled 1 ... 1e8."""
    rng = np.random.default_rng(seed)
    A = rng.standard_normal((5, 5))
    B = rng.standard_normal((5, 2))
    T = np.diag(10.0 ** np.arange(0, 10, 2))
    return (A, B), (np.linalg.solve(T, A @ T), np.linalg.solve(T, B))


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_balancing_undoes_a_state_scaling(seed):
    (A, B), (As, Bs) = badly_scaled(seed)
    eigs = np.linalg.eigvals(A)
    well = pbh_margins(A, B, eigs, balance=False)
    raw = pbh_margins(As, Bs, eigs, balance=False)
    balanced = pbh_margins(As, Bs, eigs)
    assert np.min(raw) < 1e-3 * np.min(well)           # units hide it
    assert np.min(balanced) > 0.1 * np.min(well)       # balancing shows it


@pytest.mark.parametrize("seed", [0, 3])
def test_balancing_keeps_an_uncontrollable_mode_at_zero(seed):
    A, B = hidden_uncontrollable_system(seed)
    T = np.diag(10.0 ** np.arange(0, 12, 2))
    As, Bs = np.linalg.solve(T, A @ T), np.linalg.solve(T, B)
    eigs = np.linalg.eigvals(As)
    hidden = np.isclose(eigs, -1.0) | np.isclose(eigs, -0.5)
    margins = pbh_margins(As, Bs, eigs)
    assert np.all(margins[hidden] < 1e-10)
    assert np.all(margins[~hidden] > 1e-4)


@pytest.mark.parametrize("eps", [1e-4, 1e-7, 1e-10, 1e-13])
def test_balanced_margin_follows_a_vanishing_input(eps):
    """Balancing must not inflate a nearly uncontrollable mode."""
    A, B = np.diag([1.0, 2.0]), np.array([[eps], [1.0]])
    margin = pbh_margins(A, B, [1.0])[0]
    assert 0.1 * eps < margin < 10 * eps


@pytest.mark.parametrize("A, B", [badly_scaled(0)[1], badly_scaled(1)[1],
                                  hidden_uncontrollable_system(1)])
def test_scipy_balancing_without_slycot_decides_alike(A, B, monkeypatch):
    with_slycot = pbh_margins(A, B)
    monkeypatch.setattr(diagnostics, "slycot", None)
    without = pbh_margins(A, B)
    zero = with_slycot < 1e-10
    np.testing.assert_array_equal(zero, without < 1e-10)
    ratio = without[~zero] / with_slycot[~zero]
    assert np.all((ratio > 0.1) & (ratio < 10))


def test_raw_margins_are_the_definition(monkeypatch):
    # every margin of this badly scaled raw pair is rounding noise (about
    # 1e-16): the reference path (gesdd, as numpy) matches the definition
    # digit for digit; the compiled one to its backward error (see
    # MARGIN_ATOL below; test_compiled_public_margins_match_the_reference)
    monkeypatch.setattr(diagnostics, "COMPILED", False)
    A, B = badly_scaled(0)[1]
    eigs = np.linalg.eigvals(A)
    expected = [np.linalg.svd(np.hstack([A - lam * np.eye(5), B]),
                              compute_uv=False)[-1]
                / np.linalg.norm(np.hstack([A, B]), 2) for lam in eigs]
    np.testing.assert_allclose(pbh_margins(A, B, eigs, balance=False),
                               expected, rtol=1e-10)
    monkeypatch.setattr(diagnostics, "COMPILED", True)
    np.testing.assert_allclose(pbh_margins(A, B, eigs, balance=False),
                               expected, rtol=1e-10, atol=1e-13)


# ------------------------------------------- weight-scale invariance

@pytest.fixture(scope="module")
def robot():
    from sdrectl.paper import cases, loop
    model = loop.make_model("nominal")
    x = loop.initial_state(model)
    x[3:6] = [0.3, -0.2, 0.1]                 # moving, off equilibrium
    H, _, _ = loop.tracked_output(None, model)
    Q, R = cases.weights("nominal")
    A, B, _ = model.sdc(x)
    return model, x, H, Q, R, A, B


SCALES = [1e-6, 1e-3, 1.0, 1e3, 1e6, 1e9, 1e12]


@pytest.mark.parametrize("scale", SCALES)
def test_margins_do_not_change_when_q_and_r_are_scaled(robot, scale):
    _, _, H, Q, R, A, B = robot
    one = pointwise_diagnostics(A, B, H.T @ Q @ H, R=R,
                                X=care(A, B, H.T @ Q @ H, R).X)
    W = H.T @ (scale * Q) @ H
    sol = care(A, B, W, scale * R)
    scaled = pointwise_diagnostics(A, B, W, R=scale * R, X=sol.X)
    for name in ("stabilizability_margin", "detectability_margin",
                 "stabilizability_ratio", "detectability_ratio",
                 "min_damping"):
        assert getattr(scaled, name) == pytest.approx(getattr(one, name),
                                                      rel=1e-8), name
    assert scaled.ok and one.ok
    assert scaled.failed_checks() == []


@pytest.mark.parametrize("scale", [1e-6, 1e12])
def test_tracker_with_scaled_weights_gives_the_same_torque(robot, scale):
    from sdrectl import sdre_tracker
    model, x, H, Q, R, _, _ = robot
    z = H @ x + 0.01
    u1 = sdre_tracker(model, Q, R, H=H).control(x, z)
    trk = sdre_tracker(model, scale * Q, scale * R, H=H)
    u = trk.control(x, z)                    # raised "not detectable" at 1e12
    np.testing.assert_allclose(u, u1, rtol=1e-6)
    assert trk.log.ok.tolist() == [True]


@pytest.mark.parametrize("scale", SCALES)
def test_detectability_margin_of_a_scaled_factor(scale):
    A = np.array([[0.0, 1.0], [2.0, -0.1]])
    C = np.array([[1.0, 0.3]])
    expected = detectability(A, C)[1]
    assert detectability(A, scale * C)[1] == pytest.approx(expected,
                                                           rel=1e-10)


# ------------------------------------------------ ratios and damping

def test_margins_are_reported_relative_to_their_tolerance():
    A, B = np.array([[1.0, 0.0], [0.0, 2.0]]), np.array([[1e-6], [1.0]])
    diag = pointwise_diagnostics(A, B, np.eye(2), margin_tol=1e-9)
    assert diag.stabilizable
    assert diag.stabilizability_ratio == pytest.approx(
        diag.stabilizability_margin / 1e-9)
    assert 10 < diag.stabilizability_ratio < 1e4
    stable = pointwise_diagnostics(-np.eye(2), np.zeros((2, 1)), np.eye(2))
    assert stable.stabilizability_ratio == math.inf
    lost = pointwise_diagnostics(np.diag([1.0, -1.0]), [[0.0], [1.0]],
                                 np.eye(2))
    assert lost.stabilizability_ratio == 0.0


@pytest.mark.parametrize("zeta, tol, flagged", [
    (0.0026, None, True), (0.04, None, True), (0.06, None, False),
    (0.06, 0.1, True), (0.5, 0.1, False), (0.0026, 0.0, False)])
def test_lightly_damped_closed_loop_is_flagged_not_failed(zeta, tol, flagged):
    wn = 100.0
    pole = wn * (-zeta + 1j * math.sqrt(1 - zeta ** 2))
    diag = pointwise_diagnostics(
        -np.eye(2), np.eye(2), np.eye(2), residual=1e-14,
        cl_eigs=np.array([pole, pole.conjugate()]), damping_tol=tol)
    assert diag.min_damping == pytest.approx(zeta)
    assert diag.lightly_damped is flagged
    assert diag.ok and diag.failed_checks() == []
    if flagged:
        assert diag.flags() == [
            f"lightly damped closed loop (min damping ratio {zeta:.3g} < "
            f"{diag.damping_tol:.3g})"]
    else:
        assert diag.flags() == []


def test_unknown_damping_is_not_flagged():
    diag = pointwise_diagnostics(-np.eye(2), np.eye(2), np.eye(2))
    assert math.isnan(diag.min_damping) and not diag.lightly_damped


# ------------------------------------------------------ weight factor

@pytest.mark.parametrize("W, message", [
    (np.diag([4.0, -1.0]), r"W must be positive semidefinite; its smallest "
                           r"eigenvalue is -1 \(largest magnitude 4\)"),
    (np.array([[1.0, 2.0], [2.0, 1.0]]), "smallest eigenvalue is -1"),
    (np.array([[1.0, 1.0], [0.0, 1.0]]), "W must be symmetric"),
    (np.ones((2, 3)), r"W must be square; received shape \(2, 3\)"),
])
def test_symmetric_sqrt_refuses_what_it_cannot_root(W, message):
    with pytest.raises((SDREArgumentError, SDREDimensionError),
                       match=message):
        symmetric_sqrt(W)


def test_indefinite_weight_is_refused_by_the_diagnostics():
    with pytest.raises(SDREArgumentError,
                       match="taken as the weight W = C'C, but W must be "
                             "positive semidefinite"):
        pointwise_diagnostics(np.diag([1.0, -1.0]), np.eye(2),
                              np.diag([1.0, -1.0]))


def test_symmetric_sqrt_tolerance_matches_the_riccati_layer():
    from sdrectl.riccati import SYMMETRY_RTOL
    assert diagnostics._WEIGHT_RTOL == SYMMETRY_RTOL


def test_consecutive_weights_are_not_confused():
    A, B = np.diag([1.0, -1.0]), np.array([[1.0], [1.0]])
    sees = pointwise_diagnostics(A, B, np.diag([1.0, 0.0]))
    blind = pointwise_diagnostics(A, B, np.diag([0.0, 1.0]))
    again = pointwise_diagnostics(A, B, np.diag([1.0, 0.0]))
    assert sees.detectable and not blind.detectable and again.detectable


# ------------------------------------------------------------ defaults

def test_diagnostics_read_their_defaults_at_call_time():
    from sdrectl import config
    A, B = hidden_uncontrollable_system()
    try:
        config.set_defaults("diagnostics", level="full", damping_tol=0.9,
                            margin_tol=1e-3)
        diag = pointwise_diagnostics(A, B, np.eye(6),
                                     cl_eigs=np.array([-1 + 1j, -1 - 1j]))
        assert diag.level == "full" and diag.naive_rank >= 0
        assert diag.lightly_damped and diag.damping_tol == 0.9
        assert diag.margin_tol == 1e-3
        assert pointwise_diagnostics(A, B, np.eye(6), level="lean").level \
            == "lean"                                     # argument wins
    finally:
        config.reset_defaults()
    assert pointwise_diagnostics(A, B, np.eye(6)).level == "lean"


# ------------------------------------- compiled figures vs the reference

needs_numba = pytest.mark.skipif(not diagnostics.HAVE_NUMBA,
                                 reason="numba not installed")

#: Margins of the compiled path vs numpy/SLICOT: both are backward stable
#: (absolute error a few eps ||[A, F]||_2, that is a few eps in margin
#: units), so relative 1e-10 on margins above 1e-5, absolute 1e-13 below.
MARGIN_RTOL, MARGIN_ATOL = 1e-10, 1e-13
MARGIN_FIELDS = ("stabilizability_margin", "detectability_margin",
                 "pbh_controllability_margin", "min_damping", "max_cl_real")
EXACT_FIELDS = ("controllable", "pbh_controllable", "controllable_dim",
                "naive_rank", "stabilizable", "detectable", "ok",
                "lightly_damped", "nonstable_modes", "level", "discrete")


def both_paths(monkeypatch, *args, **kwargs):
    monkeypatch.setattr(diagnostics, "COMPILED", False)
    reference = pointwise_diagnostics(*args, **kwargs)
    monkeypatch.setattr(diagnostics, "COMPILED", True)
    compiled = pointwise_diagnostics(*args, **kwargs)
    return reference, compiled


def assert_same_diagnostics(reference, compiled):
    for name in EXACT_FIELDS:
        assert getattr(compiled, name) == getattr(reference, name), name
    for name in MARGIN_FIELDS:
        want, got = getattr(reference, name), getattr(compiled, name)
        if math.isnan(want) or math.isinf(want):
            assert got == want or (math.isnan(got) and math.isnan(want)), \
                name
        else:
            assert got == pytest.approx(want, rel=MARGIN_RTOL,
                                        abs=MARGIN_ATOL), name
    # the same checks fail (their figures may be rounding noise, ~1e-16)
    assert ([c.split(" (")[0] for c in compiled.failed_checks()]
            == [c.split(" (")[0] for c in reference.failed_checks()])


def random_pair(seed, n, m, kind):
    rng = np.random.default_rng(seed)
    A = rng.standard_normal((n, n))
    B = rng.standard_normal((n, m))
    if kind == "stable":
        A -= (np.max(np.linalg.eigvals(A).real) + 0.5) * np.eye(n)
    elif kind == "hidden":                      # exactly uncontrollable
        return hidden_uncontrollable_system(seed)
    elif kind == "defective":                   # Jordan blocks, one input
        A = np.diag(np.full(n, 0.3)) + np.diag(np.ones(n - 1), 1)
        B = np.zeros((n, m))
        B[-1, 0] = 1.0
    elif kind == "zero_b":
        B = np.zeros((n, m))
    elif kind == "scaled":
        T = np.diag(10.0 ** np.linspace(0, 8, n))
        A, B = np.linalg.solve(T, A @ T), np.linalg.solve(T, B)
    return A, B


RANDOM_CASES = [(seed, n, m, kind)
                for seed, (n, m) in enumerate([(1, 1), (2, 1), (5, 2),
                                               (8, 3), (12, 3), (20, 4)])
                for kind in ("unstable", "stable", "scaled")] + [
    (0, 6, 2, "hidden"), (2, 6, 2, "hidden"), (0, 5, 1, "defective"),
    (0, 4, 2, "defective"), (0, 4, 2, "zero_b"), (1, 7, 1, "zero_b")]


@needs_numba
@pytest.mark.parametrize("level", ["lean", "full"])
@pytest.mark.parametrize("discrete", [False, True])
@pytest.mark.parametrize("seed, n, m, kind", RANDOM_CASES)
def test_compiled_figures_match_the_reference(monkeypatch, seed, n, m, kind,
                                              level, discrete):
    A, B = random_pair(seed, n, m, kind)
    n = A.shape[0]
    if discrete:
        A = A / (0.9 * max(1.0, np.max(np.abs(np.linalg.eigvals(A)))))
    W = np.diag(np.linspace(1.0, 0.0, n))              # semidefinite
    cl = np.linalg.eigvals(A) - 1.0
    reference, compiled = both_paths(monkeypatch, A, B, W, cl_eigs=cl,
                                     residual=1e-12, discrete=discrete,
                                     level=level)
    assert_same_diagnostics(reference, compiled)


@needs_numba
@pytest.mark.parametrize("balance", [True, False])
@pytest.mark.parametrize("C", [None, np.array([[1.0, 0, 0, 0, 0, 0]])])
def test_compiled_figures_options(monkeypatch, balance, C):
    A, B = hidden_uncontrollable_system(1)
    weight = np.eye(6) if C is None else C
    for tol in (None, 0.0, 0.6, 2):
        reference, compiled = both_paths(monkeypatch, A, B, weight, tol=tol,
                                         balance=balance, level="full")
        assert_same_diagnostics(reference, compiled)


@pytest.fixture(scope="module")
def replayed_robot():
    """About 50 states of the paper's nominal run: ``(A, B, W, solution)``."""
    from sdrectl.paper import cases, loop
    run = loop.simulate("nominal", diagnostics=False)
    model = loop.make_model("nominal")
    H, _, _ = loop.tracked_output(None, model)
    Q, R = cases.weights("nominal")
    W = H.T @ Q @ H
    out = []
    for x in run.x.T[::20]:
        A, B, _ = model.sdc(x)
        out.append((A, B, W, care(A, B, W, R)))
    return out


@needs_numba
@pytest.mark.parametrize("level", ["lean", "full"])
@pytest.mark.parametrize("discrete", [False, True])
def test_compiled_figures_on_the_replayed_robot(monkeypatch, replayed_robot,
                                                level, discrete):
    assert len(replayed_robot) >= 50
    for A, B, W, sol in replayed_robot:
        reference, compiled = both_paths(
            monkeypatch, A, B, W, X=sol.X, cl_eigs=sol.eigenvalues,
            residual=sol.residual, level=level, discrete=discrete)
        assert_same_diagnostics(reference, compiled)


@needs_numba
@pytest.mark.parametrize("seed", range(6))
def test_ported_tb01id_is_slicots(seed):
    from sdrectl import _numba_diagnostics as nd
    rng = np.random.default_rng(seed)
    n, k = 3 + seed, 1 + seed % 3
    A = rng.standard_normal((n, n)) * 10.0 ** rng.integers(-6, 7, (n, n))
    F = rng.standard_normal((n, k)) * 10.0 ** rng.integers(-3, 4, (n, k))
    A[0, :] = 0.0 if seed == 5 else A[0, :]             # a zero row
    Ab, Fb, scale = nd.tb01id_b(A, F)
    _, As, Fs, _, ss = diagnostics.slycot.tb01id(
        n, k, 1, 0.0, np.array(A, order="F"), np.array(F, order="F"),
        np.zeros((1, n), order="F"), job="B")
    np.testing.assert_array_equal(scale, ss)
    np.testing.assert_array_equal(Ab, As)
    np.testing.assert_array_equal(Fb, Fs)


@needs_numba
@pytest.mark.parametrize("shape", [(12, 15), (15, 12), (6, 6), (1, 4), (4, 1)])
@pytest.mark.parametrize("complex_", [False, True])
def test_compiled_extreme_singular_values(shape, complex_):
    from sdrectl import _numba_diagnostics as nd
    rng = np.random.default_rng(shape[0] * 31 + shape[1])
    M = rng.standard_normal(shape)
    if complex_:
        M = M + 1j * rng.standard_normal(shape)
    M[:, 0] *= 1e-9                                    # a small σ
    s = np.linalg.svd(M, compute_uv=False)
    lo, hi = nd.sigma_min_max(M)
    assert hi == pytest.approx(s[0], rel=1e-14)
    assert lo == pytest.approx(s[-1], rel=1e-6, abs=8 * EPS * s[0])


@needs_numba
@pytest.mark.parametrize("A, B, expected", [
    (np.diag([1.0, 2.0]), np.array([[1.0], [0.0]]), 1),
    (np.diag([2.0, 2.0]), np.array([[1.0], [1.0]]), 1),
    (np.zeros((3, 3)), np.zeros((3, 1)), 0),
    (*hidden_uncontrollable_system(), 4),
    (*diagonal_spread(12), 12), (*scaled_chain(6), 6),
])
def test_compiled_staircase_is_ab01nd(A, B, expected):
    from sdrectl import _numba_diagnostics as nd
    ncont, info = nd.staircase(np.ascontiguousarray(A), B,
                               A.shape[0] ** 2 * EPS)
    assert info == 0
    assert ncont == controllability_staircase(A, B) == expected


def test_compiled_switch_off_runs_the_reference(monkeypatch):
    A, B = hidden_uncontrollable_system()
    monkeypatch.setattr(diagnostics, "COMPILED", False)
    monkeypatch.setattr(diagnostics, "_compiled_figures",
                        lambda *a: pytest.fail("compiled path used"))
    assert pointwise_diagnostics(A, B, np.eye(6), level="full").ok
    monkeypatch.setattr(diagnostics, "COMPILED", True)
    monkeypatch.setattr(diagnostics, "HAVE_NUMBA", False)   # no numba
    assert pointwise_diagnostics(A, B, np.eye(6), level="full").ok


@needs_numba
def test_compiled_errors_are_the_reference_errors(monkeypatch):
    monkeypatch.setattr(diagnostics, "COMPILED", True)
    A = np.eye(3)
    A[1, 1] = np.nan
    with pytest.raises(SDREArgumentError, match="A contains NaN or inf"):
        pointwise_diagnostics(A, np.ones((2, 1)), np.eye(3), level="bad")
    with pytest.raises(SDREArgumentError, match="B contains NaN or inf"):
        pointwise_diagnostics(np.eye(3), np.full((3, 1), np.inf), np.eye(3))
    with pytest.raises(SDREDimensionError, match="B must be 3 x m"):
        pointwise_diagnostics(np.eye(3), np.ones((2, 1)), np.eye(3))


def test_environment_switch_turns_the_compiled_figures_off():
    import subprocess
    import sys
    code = "from sdrectl import diagnostics; print(diagnostics.COMPILED)"
    env = dict(__import__("os").environ, SDRECTL_COMPILED="0")
    out = subprocess.run([sys.executable, "-c", code], env=env,
                         capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["False"]


def assert_same_margins(reference, compiled):
    np.testing.assert_allclose(compiled, reference, rtol=MARGIN_RTOL,
                               atol=MARGIN_ATOL)
    assert np.shape(compiled) == np.shape(reference)


@needs_numba
@pytest.mark.parametrize("balance", [True, False])
@pytest.mark.parametrize("discrete", [False, True])
@pytest.mark.parametrize("seed, n, m, kind", RANDOM_CASES)
def test_compiled_public_margins_match_the_reference(monkeypatch, seed, n, m,
                                                     kind, balance, discrete):
    A, B = random_pair(seed, n, m, kind)
    n = A.shape[0]
    if discrete:
        A = A / (0.9 * max(1.0, np.max(np.abs(np.linalg.eigvals(A)))))
    C = B.T[::-1] if B.size else np.zeros((1, n))
    eigs = np.linalg.eigvals(A)
    calls = {
        "stabilizability": lambda: stabilizability(
            A, B, discrete=discrete, balance=balance),
        "stabilizability tol": lambda: stabilizability(
            A, B, 0.3, discrete=discrete, balance=balance),
        "detectability": lambda: detectability(
            A, C, discrete=discrete, balance=balance),
        "pbh_margins": lambda: pbh_margins(A, B, balance=balance),
        "pbh_margins at eigs": lambda: pbh_margins(
            A, B, eigs[::-1], balance=balance),
        "pbh_margins at real 2-D": lambda: pbh_margins(
            A, B, [[0.5, -1], [2, 0]], balance=balance),
        "pbh_observability_margins": lambda: pbh_observability_margins(
            A, C, balance=balance),
        "pbh_observability_margins at eigs": lambda: pbh_observability_margins(
            A, C, eigs, balance=balance),
    }
    for name, call in calls.items():
        monkeypatch.setattr(diagnostics, "COMPILED", False)
        reference = call()
        monkeypatch.setattr(diagnostics, "COMPILED", True)
        compiled = call()
        if name.startswith(("stab", "detect")):
            assert compiled[0] == reference[0], name
            if math.isinf(reference[1]):
                assert compiled[1] == reference[1], name
            else:
                assert compiled[1] == pytest.approx(
                    reference[1], rel=MARGIN_RTOL, abs=MARGIN_ATOL), name
        else:
            assert_same_margins(reference, compiled)


@needs_numba
def test_public_margins_take_the_compiled_path(monkeypatch):
    A, B = hidden_uncontrollable_system()
    used = []
    kernels = diagnostics._kernels()
    for name in ("margins", "margins_at", "nonstable_margin"):
        function = getattr(kernels, name)
        monkeypatch.setattr(kernels, name, lambda *a, f=function, n=name:
                            used.append(n) or f(*a))
    monkeypatch.setattr(diagnostics, "COMPILED", False)
    stabilizability(A, B)
    pbh_margins(A, B)
    assert used == []
    monkeypatch.setattr(diagnostics, "COMPILED", True)
    stabilizability(A, B)
    detectability(A, np.eye(6))
    pbh_margins(A, B)
    pbh_observability_margins(A, np.eye(6), [1.0, 2.0])
    assert used == ["nonstable_margin", "nonstable_margin", "margins",
                    "margins_at"]
    # a NaN eigenvalue is refused before any path sees it
    with pytest.raises(SDREArgumentError, match=r"eigs must be finite"):
        pbh_margins(A, B, [np.nan])
    # a numpy tolerance is taken as the float it is
    odd, plain = stabilizability(A, B, np.float32(0.1)), \
        stabilizability(A, B, 0.1)
    assert odd[0] == plain[0]
    assert odd[1] == pytest.approx(plain[1], rel=MARGIN_RTOL)
    assert used[-2:] == ["nonstable_margin"] * 2 and len(used) == 6


def clustered(n, gap, scale=1.0, seed=0, complex_=False):
    """A matrix with singular values ``scale * (1, 1 + gap, 2, 3, ...)``."""
    rng = np.random.default_rng(seed)
    U, _ = np.linalg.qr(rng.standard_normal((n, n)))
    V, _ = np.linalg.qr(rng.standard_normal((n + 2, n + 2)))
    s = scale * np.concatenate([[1.0, 1.0 + gap], np.arange(2.0, n)])[:n]
    M = (U * s) @ V[:n]
    return M * (1 + 1j) if complex_ else M


@needs_numba
@pytest.mark.parametrize("M", [
    clustered(2, 1e-9), clustered(2, 1e-14), clustered(6, 1e-12, 1e-7),
    clustered(12, 1e-9, complex_=True), clustered(1, 0.0),
    clustered(12, 0.5, 1e-150), clustered(12, 0.5, 1e150),
    np.diag([1.0, 1e-8, 1e-16, 1e-30]) @ np.ones((4, 6)) + np.eye(4, 6),
    np.vander(np.linspace(0.1, 1.0, 10), 12),
    np.random.default_rng(3).standard_normal((15, 12)),
])
def test_laguerre_singular_values_match_the_bisection(M):
    from sdrectl import _numba_diagnostics as nd
    s = np.linalg.svd(M, compute_uv=False)
    lo, hi = nd.sigma_min(M), nd.sigma_max(M)
    assert (lo, hi) == nd.sigma_min_max(M)
    # both return the midpoint of a bracket of a few ulps (or of the
    # absolute floor 2 eps * bound) around the same Sturm-count crossing
    slack = 8 * EPS
    assert lo == pytest.approx(nd.sigma_min_bisection(M), rel=slack,
                               abs=slack * s[0])
    assert hi == pytest.approx(nd.sigma_max_bisection(M), rel=slack)
    assert hi == pytest.approx(s[0], rel=1e-14)
    assert lo == pytest.approx(s[-1], rel=1e-13, abs=8 * EPS * s[0])


def shifted_pair(seed, n, k, kind):
    """``(AF, shift)`` for the shifted-pair kernels: a random n x (n + k)
    pair and a real or complex shift."""
    rng = np.random.default_rng(1000 + 37 * seed + n)
    AF = rng.standard_normal((n, n + k))
    shift = complex(rng.standard_normal(), rng.standard_normal())
    if kind == "real":
        shift = complex(shift.real, 0.0)
    elif kind == "badly_scaled":             # rows over 12 decades
        AF *= 10.0 ** rng.uniform(-6, 6, (n, 1))
    elif kind == "near_uncontrollable":      # σ_min ~ 1e-11 ||AF|| at shift
        A = rng.standard_normal((n, n))
        w, V = np.linalg.eig(A)
        shift = w[np.argmax(np.abs(w.imag))]
        left = np.linalg.inv(V)[np.argmax(np.abs(w.imag))].conj()
        F = rng.standard_normal((n, k))
        # remove F's component along the left eigenvector (real part of
        # the projector: the pair's mode becomes nearly uncontrollable)
        y = np.column_stack([left.real, left.imag])
        Qy, _ = np.linalg.qr(y)
        F = F - Qy @ (Qy.T @ F) + 1e-11 * rng.standard_normal((n, k))
        AF = np.hstack([A, F])
    return AF, shift


SHIFTED_CASES = [(seed, n, k, kind)
                 for seed, (n, k) in enumerate(
                     [(n, k) for n in range(1, 21) for k in (0, 1, 3, 6)])
                 for kind in ("real", "complex")] + [
    (seed, n, k, kind) for seed, (n, k) in enumerate(
        [(3, 1), (6, 2), (12, 3), (12, 6), (20, 4)])
    for kind in ("badly_scaled", "near_uncontrollable")]


@needs_numba
@pytest.mark.parametrize("seed, n, k, kind", SHIFTED_CASES)
def test_shifted_pair_singular_values_match_numpy(seed, n, k, kind):
    from sdrectl import _numba_diagnostics as nd
    AF, shift = shifted_pair(seed, n, k, kind)
    n = AF.shape[0]
    M = AF.astype(complex) if shift.imag else AF.copy()
    M[:, :n] -= (shift if shift.imag else shift.real) * np.eye(n)
    s = np.linalg.svd(M, compute_uv=False)
    top = np.linalg.svd(AF, compute_uv=False)[0]
    work = nd._pair_workspace(n, AF.shape[1] + 2)     # larger than needed
    lo = nd._pair_sigma(AF, shift.real, shift.imag, False, work)
    hi = nd._pair_sigma(AF, 0.0, 0.0, True, work)
    assert hi == pytest.approx(top, rel=1e-13)
    # backward stable: absolute error a small multiple of eps ||M||
    assert lo == pytest.approx(s[-1], rel=1e-12, abs=16 * EPS * s[0])
    # the general kernels on the explicitly shifted matrix agree
    assert lo == pytest.approx(nd.sigma_min(M), rel=1e-12,
                               abs=16 * EPS * s[0])


@needs_numba
def test_shifted_pair_at_an_exact_eigenvalue_is_singular():
    from sdrectl import _numba_diagnostics as nd
    AF = np.hstack([np.diag([1.0, 2.0, 3.0]), np.zeros((3, 1))])
    work = nd._pair_workspace(3, 4)
    assert nd._pair_sigma(AF, 2.0, 0.0, False, work) == 0.0
    assert nd._pair_sigma(AF, 0.0, 0.0, True, work) == pytest.approx(3.0)
    assert nd._pair_sigma(np.zeros((2, 3)), 0.0, 0.0, True,
                          nd._pair_workspace(2, 3)) == 0.0


@needs_numba
@pytest.mark.parametrize("seed", range(4))
def test_one_workspace_for_two_pairs_changes_nothing(seed):
    # figures shares one workspace between the pairs (A, B) and (A', C')
    from sdrectl import _numba_diagnostics as nd
    rng = np.random.default_rng(seed)
    n = 12
    A = rng.standard_normal((n, n))
    eigs = np.linalg.eigvals(A)
    select = eigs.real >= np.median(eigs.real)
    B, Ct = rng.standard_normal((n, 3)), rng.standard_normal((n, 6))
    AB = nd.pbh_pairs(A, B, True)
    AC = nd.pbh_pairs(A.T.copy(), Ct, True)
    work = nd._pair_workspace(n, n + 6)
    for pairs in (AC, AB, AC):
        np.testing.assert_array_equal(
            nd._pairs_pbh_in(pairs, eigs, select, work),
            nd._pairs_pbh_in(pairs, eigs, select, nd._pairs_workspace(pairs)))
    reference = diagnostics._pbh_margins(A, B, eigs[select], True)
    np.testing.assert_allclose(
        nd._pairs_pbh_in(AB, eigs, select, nd._pairs_workspace(AB)),
        reference, rtol=1e-12)


@needs_numba
@pytest.mark.parametrize("seed", range(4))
@pytest.mark.parametrize("balance", [True, False])
def test_pbh_pair_drops_zero_columns_before_balancing(seed, balance):
    # zero columns add exact zeros to every norm and sum of the balancing
    from sdrectl import _numba_diagnostics as nd
    rng = np.random.default_rng(seed)
    n = 8
    A = rng.standard_normal((n, n)) * 10.0 ** rng.uniform(-4, 4, (n, 1))
    F = rng.standard_normal((n, 5))
    F[:, [0, 3]] = 0.0
    pair = nd.pbh_pair(A, F, balance)
    np.testing.assert_array_equal(pair, nd.pbh_pair(A, F[:, [1, 2, 4]],
                                                    balance))
    reference = diagnostics._pbh_pair(A, F, balance)
    np.testing.assert_allclose(pair, reference[:, [0, 1, 2, 3, 4, 5, 6, 7,
                                                   9, 10, 12]], rtol=1e-14)


PRECOMPILE_CHECK = """
import numpy as np
from sdrectl import _numba_diagnostics as nd, care, diagnostics
from sdrectl.diagnostics import (pointwise_diagnostics, stabilizability,
                                 detectability, pbh_margins,
                                 pbh_observability_margins)
nd.precompile()
names = ("figures", "closed_loop_figures", "all_finite", "nonstable_margin",
         "margins", "margins_at")
before = {name: list(getattr(nd, name).signatures) for name in names}
A = np.array([[0.0, 1.0, 0.0], [2.0, -1.0, 0.5], [0.0, 0.0, 1.0]])
B = np.array([[0.0], [1.0], [0.0]])
W = np.diag([1.0, 0.0, 1.0])
sol = care(A - 3 * np.eye(3), B, np.eye(3), np.eye(1))
for level in ("lean", "full"):
    pointwise_diagnostics(A, B, W, X=sol.X, cl_eigs=sol.eigenvalues,
                          residual=sol.residual, level=level)
stabilizability(A, B)
detectability(A, W)
pbh_margins(A, B)
pbh_observability_margins(A, W, [1.0, 2.0])
after = {name: list(getattr(nd, name).signatures) for name in names}
print(diagnostics.COMPILED and all(before[n] == after[n] for n in names))
"""


@needs_numba
def test_precompile_covers_what_a_logged_step_calls():
    # in a fresh process: nothing the calls need may be compiled after
    # precompile() (the types, layouts and read-only flags it leaves out)
    import subprocess
    import sys
    env = dict(__import__("os").environ, SDRECTL_COMPILED="1")
    out = subprocess.run([sys.executable, "-c", PRECOMPILE_CHECK], env=env,
                         capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["True"]


@needs_numba
def test_workers_precompile_the_diagnostics(monkeypatch):
    from sdrectl import _numba_diagnostics as nd
    from sdrectl.plants import _rrr2_numba, rrr2
    if not diagnostics.COMPILED:
        pytest.skip("compiled path off")
    from sdrectl import _kernel_cache, _numba_kernels, _small_linalg
    calls = []
    monkeypatch.setattr(_kernel_cache, "is_warm", lambda: False)  # a cold cache
    monkeypatch.setattr(_kernel_cache, "mark_warm", lambda: None)
    for module in (_rrr2_numba, _numba_kernels, _small_linalg):
        monkeypatch.setattr(module, "precompile", lambda: None)
    monkeypatch.setattr(nd, "precompile", lambda: calls.append(1))
    rrr2.precompile_for_workers(2, 3)
    assert calls == [1]
    rrr2.precompile_for_workers(1, 3)           # no workers: nothing
    assert calls == [1]


# --- the record and its settings, as the controllers use them ---------------
@pytest.mark.parametrize("kwargs", [
    {}, {"level": "full"}, {"residual_tol": 1e-6, "level": "lean"},
    {"discrete": True, "damping_tol": 0.2, "balance": False},
])
def test_pointwise_record_is_the_dataclass_field_for_field(kwargs):
    import dataclasses
    A = np.array([[0.0, 1.0], [2.0, -1.0]])
    B = np.array([[0.0], [1.0]])
    if kwargs.get("discrete"):
        A = 0.5 * A
        sol = dare(A, B, np.eye(2), 1.0)
    else:
        sol = care(A, B, np.eye(2), 1.0)
    d = pointwise_diagnostics(A, B, np.eye(2), X=sol.X, R=np.eye(1),
                              cl_eigs=sol.eigenvalues,
                              residual=sol.residual, **kwargs)
    names = [f.name for f in dataclasses.fields(PointwiseDiagnostics)]
    assert type(d) is PointwiseDiagnostics
    assert list(vars(d)) == names
    again = PointwiseDiagnostics(**dataclasses.asdict(d))
    assert again == d and repr(again) == repr(d)
    assert d.as_dict() == dataclasses.asdict(d)
    assert list(d.as_dict()) == names


@pytest.mark.parametrize("name, value, match", [
    ("residual_tol", -1.0, "residual_tol must be a positive finite number"),
    ("residual_tol", float("nan"), "positive finite"),
    ("level", "fast", "level must be one of"),
    ("balance", 1, "balance must be True or False"),
    ("damping_tol", 2.0, r"damping_tol must be a number in \[0, 1\]"),
])
def test_a_refused_setting_is_refused_at_every_call(name, value, match):
    A, B = np.array([[1.0]]), np.array([[1.0]])
    pointwise_diagnostics(A, B, np.eye(1), residual_tol=1e-8, level="lean")
    for _ in range(3):          # accepted values are remembered, not these
        with pytest.raises(SDREArgumentError, match=match):
            pointwise_diagnostics(A, B, np.eye(1), **{name: value})


def test_an_accepted_setting_keeps_its_checked_value():
    A, B = np.array([[1.0]]), np.array([[1.0]])
    for value in (1, 1.0, np.float64(1.0), True):
        if value is True:
            with pytest.raises(SDREArgumentError):
                pointwise_diagnostics(A, B, np.eye(1), residual_tol=value)
            continue
        d = pointwise_diagnostics(A, B, np.eye(1), residual_tol=value)
        assert type(d.residual_tol) is float and d.residual_tol == 1.0


# ------------------------------------ issue 19: decisions that were false

ISSUE_PATHS = [False, pytest.param(True, marks=needs_numba)]

PVTOL_A = np.array([[0, 0, 0, 1, 0, 0], [0, 0, 0, 0, 1, 0],
                    [0, 0, 0, 0, 0, 1], [0, 0, -9.8, -0.0125, 0, 0],
                    [0, 0, 8.356e-55, 0, -0.0125, 0], [0, 0, 0, 0, 0, 0]])


@pytest.mark.parametrize("compiled", ISSUE_PATHS)
@pytest.mark.parametrize("A", [
    PVTOL_A,                                         # python-control PVTOL
    np.array([[0.0, 1e-16], [0.0, 1.0]]),            # a rounding-level entry
    np.diag([1.0, 1e-50, 1.0], k=1),                # Jordan, one 1e-50
    np.array([[1.0, 1.0], [1.0, 1e155]]),            # overflowed the norm
], ids=["pvtol", "1e-16", "jordan-1e-50", "1e155"])
def test_a_full_input_or_output_is_never_called_a_rank_drop(monkeypatch,
                                                            compiled, A):
    """(A, I) is controllable and (I, A) observable for every A: the
    balancing used to shrink rows of I to 1e-8 ... 1e-27, and hung on the
    NaN of an overflowed norm."""
    monkeypatch.setattr(diagnostics, "COMPILED", compiled)
    n = A.shape[0]
    for decided in (stabilizability(A, np.eye(n)),
                    detectability(A, np.eye(n))):
        assert decided[0] and decided[1] >= 1 / math.sqrt(n + 1) * 0.99
    d = pointwise_diagnostics(A, np.eye(n), np.eye(n))
    assert d.ok and d.stabilizable and d.detectable


@pytest.mark.parametrize("compiled", ISSUE_PATHS)
def test_a_margin_below_1e_154_does_not_underflow(monkeypatch, compiled):
    monkeypatch.setattr(diagnostics, "COMPILED", compiled)
    margin = pbh_margins([[1e-155]], [[1.0]])
    np.testing.assert_allclose(margin, [1 / math.sqrt(2)], rtol=1e-12)
    np.testing.assert_allclose(pbh_margins([[1e-155]], [[1.0]], [1e-155]),
                               margin, rtol=1e-12)


@pytest.mark.parametrize("compiled", ISSUE_PATHS)
def test_a_joint_scaling_by_1e_200_decides_alike(monkeypatch, compiled):
    monkeypatch.setattr(diagnostics, "COMPILED", compiled)
    rng = np.random.default_rng(19)
    for _ in range(40):
        n = int(rng.integers(2, 6))
        A = rng.standard_normal((n, n))
        B = rng.standard_normal((n, 1)) * (rng.random((n, 1)) < 0.6)
        plain = stabilizability(A, B)
        for s in (1e-200, 1e200):
            scaled = stabilizability(s * A, s * B)
            assert scaled[0] == plain[0]
            assert scaled[1] == pytest.approx(plain[1], rel=1e-8, abs=1e-14)


@pytest.mark.parametrize("compiled", ISSUE_PATHS)
def test_a_large_state_scaling_keeps_the_balanced_margin(monkeypatch,
                                                         compiled):
    """The larger of the two margins: the balanced one where the states'
    units hide controllability (as before), the normalised one where the
    balancing would manufacture a rank drop."""
    monkeypatch.setattr(diagnostics, "COMPILED", compiled)
    (A, B), (As, Bs) = badly_scaled(0)
    eigs = np.linalg.eigvals(A)
    both = pbh_margins(As, Bs, eigs)
    e, Ah, Fh = diagnostics._unit_pair(As, Bs)
    normalised = diagnostics._scaled_pbh(
        np.hstack([Ah, Fh]), diagnostics._scaled_eigenvalues(eigs, e))
    assert np.all(both >= normalised * (1 - 1e-10))
    assert np.min(both) > 1e3 * np.min(normalised)


@pytest.mark.parametrize("compiled", ISSUE_PATHS)
def test_a_huge_pair_is_not_a_hang(monkeypatch, compiled):
    """[[1, 1], [1, 1e155]]: the squares of the norm overflowed, the
    normalisation gave NaN and TB01ID looped for ever."""
    monkeypatch.setattr(diagnostics, "COMPILED", compiled)
    A = np.array([[1.0, 1.0], [1.0, 1e155]])
    for B in (np.eye(2), np.array([[1.0], [0.0]]), np.array([[1e300], [0]])):
        margins = pbh_margins(A, B)
        assert np.all(np.isfinite(margins)) and np.all(margins <= 1)
    assert stabilizability(1e300 * np.ones((3, 3)), np.eye(3))[0]


@pytest.mark.parametrize("compiled", ISSUE_PATHS)
@pytest.mark.parametrize("call, message", [
    (lambda: pbh_margins(np.eye(2), np.eye(2), eigs=[np.nan]),
     r"eigs must be finite; received \[nan\]"),
    (lambda: pbh_observability_margins(np.eye(2), np.eye(2), eigs=["a"]),
     r"eigs must be an array of numbers"),
    (lambda: stabilizability(np.diag([1.0, -1.0]), [[0.0], [1.0]],
                             tol=np.nan),
     r"tol must be None or a number >= 0 .*received nan"),
    (lambda: detectability(np.eye(2), np.eye(2), tol=-1.0),
     r"tol must be None or a number >= 0 .*received -1.0"),
    (lambda: detectability(np.eye(2), np.eye(2), tol="big"),
     r"tol must be None or a number >= 0 .*received 'big'"),
    (lambda: pointwise_diagnostics(-np.eye(2), np.eye(2), np.eye(2),
                                   tol=math.nan),
     r"tol must be None or a number >= 0"),
    (lambda: pointwise_diagnostics(-np.eye(2), np.eye(2), np.eye(2),
                                   cl_eigs=[]),
     r"cl_eigs must be a non-empty array of closed-loop eigenvalues"),
    (lambda: pointwise_diagnostics(-np.eye(2), np.eye(2), np.eye(2),
                                   cl_eigs=["x", "y"]),
     r"cl_eigs must be a non-empty array"),
    (lambda: pointwise_diagnostics(-np.eye(2), np.eye(2), np.eye(2),
                                   residual="x"),
     r"residual must be a relative Riccati residual, a number >= 0 .*"
     r"received 'x'"),
    (lambda: pointwise_diagnostics(-np.eye(2), np.eye(2), np.eye(2),
                                   residual=-1),
     r"residual must be .*received -1"),
    (lambda: pointwise_diagnostics(
        1e70 * np.ones((6, 6)) + np.diag(np.arange(6.0)), np.ones((6, 1)),
        np.eye(6), level="full"),
     r"the Krylov matrix \[B, AB, \.\.\., A\^5 B\] of the naive "
     r"controllability rank overflows .*level 'lean'"),
])
def test_bad_diagnostics_arguments_are_named(monkeypatch, compiled, call,
                                             message):
    monkeypatch.setattr(diagnostics, "COMPILED", compiled)
    with pytest.raises(SDREArgumentError, match=message):
        call()


def test_tol_inf_tests_every_mode_and_a_nan_residual_is_unknown():
    assert stabilizability(-np.eye(2), np.zeros((2, 1)), tol=math.inf) \
        == (False, 0.0)
    d = pointwise_diagnostics(-np.eye(2), np.eye(2), np.eye(2),
                              residual=math.nan)
    assert d.ok and math.isnan(d.riccati_residual)


# ---------------------------- python-control's PVTOL with an SDRE regulator

PVTOL = {"m": 4.0, "J": 0.0475, "r": 0.25, "g": 9.8, "c": 0.05}
PVTOL_STATES = ["x", "y", "theta", "xdot", "ydot", "thetadot"]


def pvtol_update(t, x, u, params):
    """The dynamics of python-control's examples/pvtol.py (with its input
    limits), the inputs taken as deviations from the hover thrust."""
    m, J, r, g, c = (PVTOL[k] for k in ("m", "J", "r", "g", "c"))
    F2 = np.clip(u[1] + m * g, 0, 1.5 * m * g)
    F1 = np.clip(u[0], -0.1 * F2, 0.1 * F2)
    theta = x[2]
    return np.array([
        x[3], x[4], x[5],
        (F1 * np.cos(theta) - F2 * np.sin(theta) - c * x[3]) / m,
        (F1 * np.sin(theta) + F2 * np.cos(theta) - m * g - c * x[4]) / m,
        r * F1 / J])


def pvtol_sdc_A(x, params):
    """``f(x) = A(x) x`` about hover: ``-g sin θ = (-g sinc θ) θ`` and
    ``g (cos θ - 1) = (-2 g sin²(θ/2) / θ) θ``; at θ = 1.7e-55 the second
    is the 8.356e-55 of issue 19."""
    g, c, m = PVTOL["g"], PVTOL["c"], PVTOL["m"]
    theta = x[2]
    A = np.zeros((6, 6))
    A[0, 3] = A[1, 4] = A[2, 5] = 1.0
    A[3, 3] = A[4, 4] = -c / m
    A[3, 2] = -g * np.sinc(theta / np.pi)
    A[4, 2] = -2 * g * np.sin(theta / 2) ** 2 / theta if theta else 0.0
    return A


def pvtol_sdc_B(x, params):
    m, J, r = PVTOL["m"], PVTOL["J"], PVTOL["r"]
    theta = x[2]
    return np.array([[0, 0], [0, 0], [0, 0],
                     [np.cos(theta) / m, -np.sin(theta) / m],
                     [np.sin(theta) / m, np.cos(theta) / m], [r / J, 0]])


@pytest.mark.parametrize("compiled", ISSUE_PATHS)
def test_pvtol_with_an_sdre_regulator_runs_without_riccati_error(
        monkeypatch, compiled):
    """Issue 19: this loop raised 'not detectable (PBH margin 1.24e-16)'
    at t = 0, where θ = 1.7e-55 makes A(x)[4, 2] = -8.3e-55."""
    import control as ct
    import sdrectl
    monkeypatch.setattr(diagnostics, "COMPILED", compiled)
    plant = ct.nlsys(pvtol_update, None, states=PVTOL_STATES,
                     inputs=["F1", "F2"], outputs=PVTOL_STATES, name="pvtol")
    model = sdrectl.sdresys(pvtol_sdc_A, pvtol_sdc_B, states=PVTOL_STATES,
                            inputs=["F1", "F2"], name="pvtol_sdc")
    ctrl = sdrectl.sdre_regulator(model, np.eye(6), np.eye(2),
                                  on_failure="raise")
    loop = ct.interconnect([plant, ctrl], inputs=[], outputs=PVTOL_STATES)
    x0 = [0.5, -0.3, 1.7e-55, 0.0, 0.0, 0.0]
    assert pvtol_sdc_A(x0, None)[4, 2] == pytest.approx(-8.33e-55, rel=1e-2)
    response = ct.input_output_response(loop, np.linspace(0, 5, 51), 0, x0)
    assert np.all(np.abs(response.outputs[:, -1]) < 0.1)
    summary = ctrl.log.summary()
    assert summary["all_ok"] is True and summary["trajectory_records"] == 51
