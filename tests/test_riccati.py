"""Tests of sdrectl.riccati: verified CARE/DARE solvers."""

import re

import numpy as np
import pytest

import control as ct
import scipy.linalg

from sdrectl import riccati
from sdrectl.exceptions import (RiccatiError, SDREArgumentError,
                                SDREDimensionError)
from sdrectl.riccati import care, dare, riccati_residual, validate_weights

METHODS = ["auto", "slicot", "scipy"]
GAIN_RTOL = 1e-10


def relative_error(actual, expected):
    return np.linalg.norm(actual - expected) / np.linalg.norm(expected)


def random_system(n, m, seed, shift=0.5):
    """Seeded random system with a few unstable modes (n >= 5)."""
    rng = np.random.default_rng([n, m, seed])
    A = rng.standard_normal((n, n)) / np.sqrt(n) - shift * np.eye(n)
    B = rng.standard_normal((n, m))
    return A, B


DOUBLE_INTEGRATOR = (np.array([[0.0, 1.0], [0.0, 0.0]]),
                     np.array([[0.0], [1.0]]))


# ------------------------------------------------------------ analytic cases

@pytest.mark.parametrize("a, b, q, r", [
    (1.0, 1.0, 1.0, 1.0),
    (-2.0, 0.5, 3.0, 0.1),
    (0.0, 2.0, 1.0, 4.0),
    (5.0, 1e-2, 1.0, 1.0),
    (-1e3, 1.0, 1e-6, 1e2),
])
@pytest.mark.parametrize("method", METHODS)
def test_scalar_care_matches_closed_form(a, b, q, r, method):
    expected = (a + np.sqrt(a**2 + b**2 * q / r)) * r / b**2
    sol = care(a, b, q, r, method=method)
    assert sol.X.shape == (1, 1)
    assert sol.X[0, 0] == pytest.approx(expected, rel=1e-12)
    assert sol.K[0, 0] == pytest.approx(b * expected / r, rel=1e-12)
    assert sol.eigenvalues[0].real == pytest.approx(
        -np.sqrt(a**2 + b**2 * q / r), rel=1e-12)


@pytest.mark.parametrize("method", METHODS)
def test_double_integrator_matches_closed_form(method):
    A, B = DOUBLE_INTEGRATOR
    sol = care(A, B, np.eye(2), 1.0, method=method)
    s3 = np.sqrt(3.0)
    np.testing.assert_allclose(sol.X, [[s3, 1.0], [1.0, s3]], rtol=1e-13)
    np.testing.assert_allclose(sol.K, [[1.0, s3]], rtol=1e-13)
    np.testing.assert_allclose(np.sort_complex(sol.eigenvalues),
                               [-s3 / 2 - 0.5j, -s3 / 2 + 0.5j], rtol=1e-13)
    assert sol.residual < 1e-14
    assert sol.method == ("slicot" if method == "auto" else method)
    assert sol.iterations == 0


def test_solution_is_symmetric_and_fields_consistent():
    A, B = random_system(5, 2, 0)
    sol = care(A, B, np.eye(5), np.eye(2))
    assert np.array_equal(sol.X, sol.X.T)
    np.testing.assert_allclose(sol.K, B.T @ sol.X, rtol=1e-14, atol=1e-14)
    np.testing.assert_allclose(np.sort_complex(sol.eigenvalues),
                               np.sort_complex(np.linalg.eigvals(
                                   A - B @ sol.K)), rtol=1e-12)
    assert sol.residual == riccati_residual(A, B, np.eye(5), np.eye(2),
                                            sol.X)


# ---------------------------------------------------- against python-control

SYSTEM_SIZES = [(n, m, seed) for n in (2, 5, 12) for m in (1, 3)
                for seed in range(3)]


@pytest.mark.parametrize("n, m, seed", SYSTEM_SIZES)
@pytest.mark.parametrize("method", ["slicot", "scipy", "newton"])
def test_care_gain_matches_ct_lqr(n, m, seed, method):
    A, B = random_system(n, m, seed)
    Q, R = np.eye(n), np.diag(np.linspace(1.0, 2.0, m))
    K_ref, X_ref, _ = ct.lqr(A, B, Q, R)
    if method == "newton":
        # 1.5 X is stabilizing by the LQR gain margin [1/2, inf).
        sol = care(A, B, Q, R, method="newton", X0=1.5 * X_ref, rtol=1e-12)
        assert sol.iterations > 0
    else:
        sol = care(A, B, Q, R, method=method)
    assert sol.method == method
    assert relative_error(sol.K, K_ref) < GAIN_RTOL
    assert relative_error(sol.X, X_ref) < GAIN_RTOL
    assert np.max(sol.eigenvalues.real) < 0


@pytest.mark.parametrize("n, m, seed", SYSTEM_SIZES)
@pytest.mark.parametrize("method", ["slicot", "scipy", "newton"])
def test_dare_gain_matches_ct_dlqr(n, m, seed, method):
    A, B = random_system(n, m, seed, shift=0.0)
    Q, R = np.eye(n), np.diag(np.linspace(1.0, 2.0, m))
    K_ref, X_ref, _ = ct.dlqr(A, B, Q, R)
    if method == "newton":
        X0 = 1.05 * X_ref
        assert np.max(np.abs(np.linalg.eigvals(
            A - B @ np.linalg.solve(R + B.T @ X0 @ B, B.T @ X0 @ A)))) < 1
        sol = dare(A, B, Q, R, method="newton", X0=X0, rtol=1e-12)
        assert sol.iterations > 0
    else:
        sol = dare(A, B, Q, R, method=method)
    assert relative_error(sol.K, K_ref) < GAIN_RTOL
    assert np.max(np.abs(sol.eigenvalues)) < 1


@pytest.mark.parametrize("solver, reference, stable", [
    (care, ct.lqr, lambda e: np.max(e.real) < 0),
    (dare, ct.dlqr, lambda e: np.max(np.abs(e)) < 1),
])
@pytest.mark.parametrize("method", METHODS)
def test_cross_term_matches_python_control(solver, reference, stable,
                                           method):
    A, B = random_system(5, 2, 7, shift=0.0)
    Q, R = np.eye(5), np.eye(2)
    S = 0.1 * np.arange(10.0).reshape(5, 2) / 10
    K_ref, _, _ = reference(A, B, Q, R, S)
    sol = solver(A, B, Q, R, S=S, method=method)
    assert relative_error(sol.K, K_ref) < GAIN_RTOL
    assert stable(sol.eigenvalues)


def test_newton_with_cross_term_converges():
    A, B = random_system(5, 2, 7)
    Q, R = np.eye(5), np.eye(2)
    S = 0.05 * np.ones((5, 2))
    exact = care(A, B, Q, R, S=S)
    sol = care(A, B, Q, R, S=S, method="newton", X0=1.5 * exact.X,
               rtol=1e-12)
    assert relative_error(sol.K, exact.K) < GAIN_RTOL


def test_ill_conditioned_input_weight_is_solved_and_verified():
    A, B = random_system(5, 2, 1)
    R = np.diag([1.0, 1e-10])
    sol = care(A, B, np.eye(5), R)
    assert sol.residual <= 1e-8
    assert np.max(sol.eigenvalues.real) < 0


# ----------------------------------------------------------- warm starting

def test_auto_with_good_warm_start_uses_newton():
    A, B = random_system(12, 3, 0)
    previous = care(A, B, np.eye(12), np.eye(3))
    sol = care(A + 1e-3 * np.eye(12), B, np.eye(12), np.eye(3),
               X0=previous.X)
    assert sol.method == "newton"
    assert 1 <= sol.iterations <= 4
    reference = care(A + 1e-3 * np.eye(12), B, np.eye(12), np.eye(3),
                     method="slicot")
    assert relative_error(sol.K, reference.K) < 1e-7


def test_auto_returns_warm_start_unchanged_if_already_accurate():
    A, B = DOUBLE_INTEGRATOR
    exact = care(A, B, np.eye(2), 1.0)
    sol = care(A, B, np.eye(2), 1.0, X0=exact.X)
    assert sol.method == "newton" and sol.iterations == 0
    assert np.array_equal(sol.X, exact.X)


def test_auto_falls_back_when_warm_start_is_not_stabilizing():
    A, B = DOUBLE_INTEGRATOR
    sol = care(A, B, np.eye(2), 1.0, X0=-np.eye(2))
    assert sol.method == "slicot"
    assert "newton from X0" in sol.attempts[0]
    assert "not_stabilizing" in sol.attempts[0]


def test_forced_newton_with_non_stabilizing_start_raises():
    A, B = DOUBLE_INTEGRATOR
    with pytest.raises(RiccatiError, match="stabilizing initial X0") as info:
        care(A, B, np.eye(2), 1.0, method="newton", X0=np.zeros((2, 2)))
    assert info.value.cause == "not_stabilizing"
    assert np.max(info.value.details["eigenvalues"].real) >= 0


def test_forced_newton_without_x0_starts_from_zero_for_stable_a():
    A = np.array([[-1.0, 2.0], [0.0, -3.0]])
    B = np.array([[0.0], [1.0]])
    sol = care(A, B, np.eye(2), 1.0, method="newton", rtol=1e-12)
    assert relative_error(sol.K, ct.lqr(A, B, np.eye(2), 1.0)[0]) < 1e-10


# ----------------------------------------------------------------- failures

UNSTABILIZABLE = (np.diag([1.0, -1.0]), np.array([[0.0], [1.0]]))


@pytest.mark.parametrize("method", METHODS + ["newton"])
@pytest.mark.parametrize("solver", [care, dare])
def test_unstabilizable_pair_raises_not_stabilizable(solver, method):
    A, B = UNSTABILIZABLE
    if solver is dare:
        A = np.diag([1.5, 0.5])
    kwargs = {"X0": np.eye(2)} if method == "newton" else {}
    with pytest.raises(RiccatiError, match="not stabilizable") as info:
        solver(A, B, np.eye(2), 1.0, method=method, **kwargs)
    assert info.value.cause == "not_stabilizable"
    assert info.value.details["stabilizability_margin"] < 1e-12


def test_an_unobservable_axis_mode_is_not_blamed_on_b():
    """Issue 19: B = I, so (A, B) is controllable; the mode 0 is not seen
    by Q = diag(0, 1), which is why no stabilizing solution exists."""
    A = np.array([[0.0, 1e-16], [0.0, 1.0]])
    with pytest.raises(RiccatiError,
                       match=r"the mode 0 of A on the imaginary axis is not "
                             r"observable from the state weight Q") as info:
        care(A, np.eye(2), np.diag([0.0, 1.0]), np.eye(2))
    assert info.value.cause == "unobservable_boundary_mode"
    assert info.value.details["stabilizability_margin"] > 0.5
    assert info.value.details["observability_margin"] < 1e-12


def test_an_unobservable_unit_circle_mode_is_named():
    with pytest.raises(RiccatiError, match=r"the mode -1 of A on the unit "
                                           r"circle is not observable"
                       ) as info:
        dare(np.diag([-1.0, 0.5]), np.eye(2), np.diag([0.0, 1.0]),
             np.eye(2))
    assert info.value.cause == "unobservable_boundary_mode"


@pytest.mark.filterwarnings("ignore::RuntimeWarning")
@pytest.mark.parametrize("A, B", [
    # overflowed the norm of the failure check, which then hung in TB01ID
    (np.array([[1.0, 1.0], [1.0, 1e155]]), np.eye(2)),
    # entries near 1e18, a square B with cond(B) = 10: controllable
    (1e18 * np.array([[0.3, -1.2, 0.5], [2.0, 0.1, -0.7], [-0.4, 0.9, 1.1]]),
     np.diag([10.0, 3.0, 1.0])),
], ids=["1e155", "1e18"])
def test_a_solvable_badly_scaled_equation_is_called_ill_scaled(A, B):
    n = A.shape[0]
    try:
        sol = care(A, B, np.eye(n), np.eye(n))
    except RiccatiError as exc:
        assert exc.cause == "ill_scaled", exc
        assert re.search(r"has a stabilizing solution \(\(A, B\) is "
                         r"stabilizable, scaled PBH margin .* the norms of "
                         r"A, B R\^-1 B' and Q differ by a factor "
                         r"\d\.\d+e\+\d+", str(exc)), exc
        assert exc.details["stabilizability_margin"] > 0.01
    else:
        assert np.max(np.linalg.eigvals(A - B @ sol.K).real) < 0


# SciPy's fallback solver warns on the way to failing on this pair (its
# balancing casts a non-finite scaling exponent); the answer is the error.
@pytest.mark.filterwarnings("ignore:invalid value encountered in cast:RuntimeWarning")
def test_stabilizable_only_in_rescaled_states_is_ill_scaled():
    """x1 is seen through a coupling of 6e-242 only: observable, with a
    margin of 0.8 in rescaled states and 3e-16 as given."""
    A = np.array([[0.0, 1.0], [6.13e-242, 0.0]])
    with pytest.raises(RiccatiError, match=r"observable only in rescaled "
                                           r"states") as info:
        care(A, np.diag([0.0, 1.0]), np.diag([0.0, 1.0]), np.eye(2))
    assert info.value.cause == "ill_scaled"


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("solver", [care, dare])
def test_unreachable_rtol_raises_residual_with_figure(solver, method):
    A, B = random_system(5, 2, 0, shift=0.0)
    with pytest.raises(RiccatiError, match=r"relative residual \d\.\d+e-\d+ "
                                           r"> rtol = 1\.000e-30") as info:
        solver(A, B, np.eye(5), np.eye(2), method=method, rtol=1e-30)
    assert info.value.cause == "residual"
    assert 0 < info.value.details["residual"] < 1e-12
    assert info.value.details["rtol"] == 1e-30


@pytest.mark.parametrize("routine, S", [
    ("sb02md", None),                   # well-conditioned R, no cross term
    ("sb02od", [[0.1], [0.0]]),         # a cross weight needs sb02od
])
def test_solver_exception_becomes_solver_failed(monkeypatch, routine, S):
    def broken(*args, **kwargs):
        raise ValueError("simulated SLICOT breakdown")

    monkeypatch.setattr(riccati.slycot, routine, broken)
    A, B = DOUBLE_INTEGRATOR
    with pytest.raises(RiccatiError,
                       match=f"{routine} failed: simulated SLICOT") as info:
        care(A, B, np.eye(2), 1.0, method="slicot", S=S)
    assert info.value.cause == "solver_failed"
    sol = care(A, B, np.eye(2), 1.0, S=S)
    assert sol.method == "scipy"
    assert "simulated SLICOT breakdown" in sol.attempts[0]


@pytest.mark.parametrize("r_small, routine", [
    (1.0, "sb02md"), (1e-3, "sb02md"), (1e-8, "sb02od")])
def test_slicot_routine_follows_conditioning_of_R(monkeypatch, r_small,
                                                  routine):
    called = []
    for name in ("sb02md", "sb02od"):
        original = getattr(riccati.slycot, name)

        def spy(*args, _original=original, _name=name, **kwargs):
            called.append(_name)
            return _original(*args, **kwargs)
        monkeypatch.setattr(riccati.slycot, name, spy)
    A, B = random_system(4, 2, 0)
    R = np.diag([1.0, r_small])
    sol = care(A, B, np.eye(4), R, method="slicot")
    assert called == [routine]
    assert sol.residual <= 1e-8
    reference = care(A, B, np.eye(4), R, method="scipy")
    assert np.allclose(sol.X, reference.X, rtol=1e-6)


def test_sb02md_leaves_its_inputs_alone():
    # sb02md writes its result over A and Q when they are Fortran-ordered,
    # as every 1x1 matrix is
    A, Q = np.array([[1.0]]), np.array([[1.0]])
    sol = care(A, [[1.0]], Q, 1.0, method="slicot")
    assert A[0, 0] == 1.0 and Q[0, 0] == 1.0
    assert sol.X[0, 0] == pytest.approx(1 + np.sqrt(2), rel=1e-14)


def test_inaccurate_direct_solvers_are_refined_by_newton(monkeypatch):
    A, B = random_system(5, 2, 0)
    exact = care(A, B, np.eye(5), np.eye(2))
    sloppy = exact.X * (1 + 1e-5)

    monkeypatch.setattr(riccati, "_DIRECT_SOLVERS",
                        {"slicot": lambda problem: sloppy,
                         "scipy": lambda problem: sloppy * (1 + 1e-5)})
    sol = care(A, B, np.eye(5), np.eye(2))
    assert sol.method == "slicot+newton"
    assert sol.iterations >= 1
    assert sol.residual <= 1e-8
    assert [a.split(":")[0] for a in sol.attempts] == ["slicot", "scipy"]
    assert "cause: residual" in sol.attempts[0]


def test_missing_slycot_uses_scipy_and_says_so(monkeypatch):
    monkeypatch.setattr(riccati, "slycot", None)
    A, B = DOUBLE_INTEGRATOR
    sol = care(A, B, np.eye(2), 1.0)
    assert sol.method == "scipy"
    assert "slycot is not installed" in sol.attempts[0]
    newton = care(A, B, 2 * np.eye(2), 1.0, X0=sol.X)   # scipy Lyapunov
    assert newton.method == "newton" and newton.residual <= 1e-8
    with pytest.raises(RiccatiError, match="slycot is not installed"):
        care(A, B, np.eye(2), 1.0, method="slicot")


# --------------------------------------------------------- input validation

def _base_arguments():
    A, B = DOUBLE_INTEGRATOR
    return {"A": A, "B": B, "Q": np.eye(2), "R": np.eye(1)}


BAD_INPUTS = [
    ("A", np.ones((2, 3)), SDREDimensionError, r"A must be square.*\(2, 3\)"),
    ("A", np.ones(4), SDREDimensionError, r"A must be a 2-D array.*\(4,\)"),
    ("A", [[np.nan, 1.0], [0.0, 0.0]], SDREArgumentError,
     "A contains NaN or inf"),
    ("A", [[np.inf, 1.0], [0.0, 0.0]], SDREArgumentError,
     "A contains NaN or inf"),
    ("A", [[1j, 0], [0, 0]], SDREArgumentError, "A must be real"),
    ("A", [["a", "b"], ["c", "d"]], SDREArgumentError, "A must be a real"),
    ("B", np.ones((3, 1)), SDREDimensionError,
     r"B must be 2 x m.*received shape \(3, 1\)"),
    ("Q", np.eye(3), SDREDimensionError,
     r"Q must be 2x2 \(n x n state weight\), received shape \(3, 3\)"),
    ("Q", [[1.0, 0.5], [0.0, 1.0]], SDREArgumentError,
     "Q must be symmetric"),
    ("Q", np.diag([1.0, -1.0]), SDREArgumentError,
     "Q must be positive semidefinite: smallest eigenvalue -1"),
    ("Q", [[1.0, np.nan], [np.nan, 1.0]], SDREArgumentError,
     "Q contains NaN"),
    ("R", np.eye(2), SDREDimensionError,
     r"R must be 1x1 \(m x m input weight\), received shape \(2, 2\)"),
    ("R", [[0.0]], SDREArgumentError,
     r"R must be positive definite.*\(no eigenvalue is positive\)"),
    ("R", [[-1.0]], SDREArgumentError,
     r"R must be positive definite: smallest eigenvalue -1, largest -1 "
     r"\(no eigenvalue is positive\)"),
]


def test_a_nearly_singular_input_weight_is_refused_with_its_floor():
    with pytest.raises(SDREArgumentError,
                       match=r"R must be positive definite: smallest "
                             r"eigenvalue 1e-20, largest 1 \(need smallest "
                             r"> 2\*eps\*largest\)"):
        validate_weights(np.eye(2), np.diag([1.0, 1e-20]), 2, 2)


@pytest.mark.parametrize("solver", [care, dare])
@pytest.mark.parametrize("name, value, error, message", BAD_INPUTS)
def test_bad_input_is_rejected_with_clear_message(solver, name, value, error,
                                                  message):
    arguments = _base_arguments()
    arguments[name] = value
    with pytest.raises(error, match=message):
        solver(arguments["A"], arguments["B"], arguments["Q"],
               arguments["R"])


@pytest.mark.parametrize("kwargs, error, message", [
    ({"method": "magic"}, SDREArgumentError, "method must be one of"),
    ({"rtol": 0.0}, SDREArgumentError, "rtol must be a positive"),
    ({"rtol": np.nan}, SDREArgumentError, "rtol must be a positive"),
    ({"X0": np.eye(3)}, SDREDimensionError, r"X0 must be 2x2"),
    ({"S": np.ones((2, 2))}, SDREDimensionError, r"S must be 2x1"),
])
def test_bad_options_are_rejected(kwargs, error, message):
    A, B = DOUBLE_INTEGRATOR
    with pytest.raises(error, match=message):
        care(A, B, np.eye(2), 1.0, **kwargs)


def test_errors_subclass_python_control_exceptions():
    A, B = DOUBLE_INTEGRATOR
    with pytest.raises(ct.ControlDimension):
        care(A, B, np.eye(3), 1.0)
    with pytest.raises(ct.ControlArgument):
        care(A, B, -np.eye(2), 1.0)


def test_validate_weights_returns_symmetric_float_arrays():
    Q, R = validate_weights([[1, 1e-12], [0, 2]], 3, 2, 1,
                            names=("Qx", "Ru"))
    assert Q.dtype == float and R.dtype == float
    assert np.array_equal(Q, Q.T)
    assert R.shape == (1, 1)
    with pytest.raises(SDREArgumentError, match="Qx must be symmetric"):
        validate_weights([[1, 1], [0, 2]], 3, 2, 1, names=("Qx", "Ru"))
    with pytest.raises(SDREDimensionError, match="Ru must be 1x1"):
        validate_weights(np.eye(2), np.eye(2), 2, 1, names=("Qx", "Ru"))


def test_semidefinite_q_within_tolerance_is_accepted():
    C = np.array([[1.0, 2.0]])
    Q = C.T @ C - 1e-14 * np.eye(2)          # rounding-level indefiniteness
    A, B = DOUBLE_INTEGRATOR
    assert care(A, B, Q, 1.0).residual <= 1e-8


def test_inputs_are_not_modified():
    A, B = random_system(5, 2, 0)
    Q, R, X0 = np.eye(5), np.eye(2), 1.5 * care(A, B, np.eye(5),
                                                np.eye(2)).X
    copies = [M.copy() for M in (A, B, Q, R, X0)]
    care(A, B, Q, R, X0=X0)
    dare(A / 3, B, Q, R)
    for original, copy in zip((A, B, Q, R, X0), copies):
        assert np.array_equal(original, copy)


# -------------------------------------------------------------- determinism

@pytest.mark.parametrize("solver, shift", [(care, 0.5), (dare, 0.0)])
@pytest.mark.parametrize("method", METHODS)
def test_repeated_calls_are_bit_identical(solver, shift, method):
    A, B = random_system(12, 3, 1, shift=shift)
    first = solver(A, B, np.eye(12), np.eye(3), method=method)
    second = solver(A.copy(), B.copy(), np.eye(12), np.eye(3), method=method)
    for name in ("X", "K", "eigenvalues"):
        assert getattr(first, name).tobytes() == \
            getattr(second, name).tobytes()
    assert first.residual == second.residual


def test_scipy_method_agrees_with_scipy_directly():
    A, B = random_system(5, 2, 3)
    X = scipy.linalg.solve_continuous_are(A, B, np.eye(5), np.eye(2))
    sol = care(A, B, np.eye(5), np.eye(2), method="scipy")
    np.testing.assert_allclose(sol.X, 0.5 * (X + X.T), rtol=0, atol=0)
