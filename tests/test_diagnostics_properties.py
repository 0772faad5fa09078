"""Properties of the PBH diagnostics that no input may break (Hypothesis).

Every property runs on both paths of :mod:`sdrectl.diagnostics`: the
numpy/SLICOT reference and the compiled (numba) kernels, skipped where
numba is not installed.  The families include entries from 1e-300 to
1e300, exact zeros, Jordan blocks, chains with one tiny coupling and
eigenvalues on the imaginary axis; Hypothesis shrinks a failure to a
small counterexample.  The settings are fixed (``derandomize``, no
example database) so that a run is the same everywhere.
"""

import contextlib
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from sdrectl import diagnostics
from sdrectl.diagnostics import (controllability_staircase, detectability,
                                 pbh_margins, pointwise_diagnostics,
                                 stabilizability)
from sdrectl.exceptions import RiccatiError
from sdrectl.riccati import care

# the solvers warn on the badly scaled equations the care properties pose
pytestmark = pytest.mark.filterwarnings(
    "ignore::RuntimeWarning", "ignore::scipy.linalg.LinAlgWarning")

PROPERTY = settings(max_examples=30, deadline=None, derandomize=True,
                    database=None, print_blob=True,
                    suppress_health_check=[HealthCheck.too_slow,
                                           HealthCheck.filter_too_much])

COMPILED_AVAILABLE = diagnostics.HAVE_NUMBA and diagnostics.slycot is not None
PATHS = [
    "numpy",
    pytest.param("compiled", marks=pytest.mark.skipif(
        not COMPILED_AVAILABLE,
        reason="the compiled path needs numba (and slycot)")),
]
TOL = diagnostics.PBH_MARGIN_TOL


@contextlib.contextmanager
def on_path(path):
    """Run the diagnostics on `path` ('numpy' or 'compiled')."""
    saved = diagnostics.COMPILED
    diagnostics.COMPILED = path == "compiled"
    try:
        yield
    finally:
        diagnostics.COMPILED = saved


# ------------------------------------------------------------ families

def signed(magnitudes):
    return st.tuples(st.sampled_from([-1.0, 1.0]), magnitudes).map(
        lambda sv: sv[0] * sv[1])


def powers(lo, hi):
    return st.floats(lo, hi).map(lambda p: 10.0 ** p)


TINY = signed(powers(-300, -30))
HUGE = signed(powers(30, 300))
ORDINARY = st.floats(-10, 10, allow_nan=False)
ENTRY = st.one_of(st.just(0.0), ORDINARY, TINY, HUGE,
                  st.integers(-3, 3).map(float))


@st.composite
def square(draw, entries=ENTRY, max_n=4):
    n = draw(st.integers(1, max_n))
    return np.array(draw(st.lists(entries, min_size=n * n,
                                  max_size=n * n))).reshape(n, n)


@st.composite
def jordan(draw):
    """A Jordan block (eigenvalue 0, ±1 or tiny), its couplings 1 or one
    of them tiny, possibly scaled by a huge or tiny factor."""
    n = draw(st.integers(2, 5))
    lam = draw(st.sampled_from([0.0, 1.0, -1.0, 1e-50]))
    J = lam * np.eye(n) + np.eye(n, k=1)
    if draw(st.booleans()):
        J[draw(st.integers(0, n - 2)), :] *= 1.0
        i = draw(st.integers(0, n - 2))
        J[i, i + 1] = draw(st.one_of(TINY, st.just(1e-16)))
    return J * draw(st.sampled_from([1.0, 1e-200, 1e-100, 1e100, 1e200]))


@st.composite
def imaginary_axis(draw):
    """Rotation blocks ``[[0, w], [-w, 0]]`` (eigenvalues ±iw) and zeros,
    coupled by a tiny or ordinary entry."""
    blocks = draw(st.integers(1, 2))
    n = 2 * blocks + draw(st.integers(0, 1))
    A = np.zeros((n, n))
    for b in range(blocks):
        w = draw(st.one_of(ORDINARY, TINY, HUGE).filter(lambda v: v != 0))
        A[2 * b, 2 * b + 1], A[2 * b + 1, 2 * b] = w, -w
    A[0, n - 1] += draw(st.one_of(st.just(0.0), TINY, ORDINARY))
    return A


def pvtol_like():
    """The SDC matrix of python-control's PVTOL example near hover."""
    A = np.zeros((6, 6))
    A[0, 3] = A[1, 4] = A[2, 5] = 1.0
    A[3, 2], A[3, 3], A[4, 4] = -9.8, -0.0125, -0.0125
    A[4, 2] = 8.356e-55
    return A


ANY_A = st.one_of(square(), jordan(), imaginary_axis(),
                  st.just(pvtol_like()), st.just(np.array([[0.0, 1e-16],
                                                           [0.0, 1.0]])))


# ---------------------------------------------------------- properties

@pytest.mark.parametrize("path", PATHS)
@PROPERTY
@given(A=ANY_A)
def test_a_full_input_is_always_stabilizing_and_observing(path, A):
    """(A, I) is controllable and (I, A) observable for every A; the
    margin of the normalised pair is at least 1/sqrt(n + 1)."""
    n = A.shape[0]
    floor = 0.99 / math.sqrt(n + 1)
    with on_path(path):
        stabilizable, margin = stabilizability(A, np.eye(n))
        assert stabilizable and margin >= floor, (A, margin)
        detectable, margin = detectability(A, np.eye(n))
        assert detectable and margin >= floor, (A, margin)
        assert np.all(pbh_margins(A, np.eye(n)) >= floor)


@pytest.mark.parametrize("path", PATHS)
@PROPERTY
@given(A=ANY_A, data=st.data())
def test_a_square_well_conditioned_input_is_always_stabilizing(path, A,
                                                               data):
    """A square B with cond(B) <= 10 makes (A, B) controllable, whatever
    the scale of A (the 1e18 pair of issue 19)."""
    n = A.shape[0]
    rng = np.random.default_rng(data.draw(st.integers(0, 2**32 - 1)))
    U, _ = np.linalg.qr(rng.standard_normal((n, n)))
    V, _ = np.linalg.qr(rng.standard_normal((n, n)))
    B = U @ np.diag(np.geomspace(10.0, 1.0, n)) @ V.T
    B *= data.draw(st.sampled_from([1e-150, 1e-6, 1.0, 1e6, 1e150]))
    with on_path(path):
        stabilizable, margin = stabilizability(A, B)
    assert stabilizable and margin >= 0.99 / (10 * math.sqrt(n + 1))


@st.composite
def hurwitz(draw):
    """An upper (block) triangular A with eigenvalues Re λ in [-10, -0.1]
    and bounded couplings, scaled by a power of 10."""
    n = draw(st.integers(1, 5))
    A = np.zeros((n, n))
    i = 0
    while i < n:
        if i + 1 < n and draw(st.booleans()):
            a = -draw(st.floats(0.1, 10))
            w = draw(st.floats(0.01, 10))
            A[i:i + 2, i:i + 2] = [[a, w], [-w, a]]
            i += 2
        else:
            A[i, i] = -draw(st.floats(0.1, 10))
            i += 1
    coupling = st.one_of(st.just(0.0), st.floats(-100, 100), TINY)
    for r in range(n):
        for c in range(r + 1, n):
            if A[r, c] == 0.0:
                A[r, c] = draw(coupling)
    return A * 10.0 ** draw(st.integers(-200, 200))


@pytest.mark.parametrize("path", PATHS)
@PROPERTY
@given(A=hurwitz(), data=st.data())
def test_a_hurwitz_matrix_is_stabilizable_with_any_input(path, A, data):
    n = A.shape[0]
    m = data.draw(st.integers(1, 2))
    B = np.array(data.draw(st.lists(ENTRY, min_size=n * m,
                                    max_size=n * m))).reshape(n, m)
    with on_path(path):
        assert stabilizability(A, B) == (True, math.inf)
        assert stabilizability(A, np.zeros((n, m))) == (True, math.inf)


def same_decision(first, second):
    """The two decisions agree, or both margins are within rounding of
    the decision line."""
    if first[0] == second[0]:
        return True
    return all(abs(m - TOL) <= 1e-6 * TOL for m in (first[1], second[1]))


@pytest.mark.parametrize("path", PATHS)
@PROPERTY
@given(A=ANY_A, data=st.data())
def test_decisions_do_not_depend_on_the_scale_of_b_or_c(path, A, data):
    n = A.shape[0]
    m = data.draw(st.integers(1, 2))
    F = np.array(data.draw(st.lists(
        st.one_of(st.just(0.0), ORDINARY, TINY),
        min_size=n * m, max_size=n * m))).reshape(n, m)
    c = 10.0 ** data.draw(st.floats(-6, 6))
    with on_path(path):
        assert same_decision(stabilizability(A, F),
                             stabilizability(A, c * F))
        assert same_decision(detectability(A, F.T),
                             detectability(A, c * F.T))


@pytest.mark.parametrize("path", PATHS)
@PROPERTY
@given(A=ANY_A, data=st.data())
def test_decisions_do_not_depend_on_a_joint_scaling(path, A, data):
    """(sA, sB) for s = 1e±200 decides as (A, B) (the compiled path
    underflowed below 1e-154)."""
    n = A.shape[0]
    B = np.array(data.draw(st.lists(st.one_of(st.just(0.0), ORDINARY),
                                    min_size=n, max_size=n))).reshape(n, 1)
    s = data.draw(st.sampled_from([1e-200, 1e200]))
    if not (np.isfinite(s * A).all() and np.all((s * A != 0) | (A == 0))):
        return                          # the scaled pair is not the pair
    with on_path(path):
        assert same_decision(stabilizability(A, B),
                             stabilizability(s * A, s * B))


@st.composite
def hidden_mode(draw):
    """``A = [[A11, A12], [0, A22]]``, ``B = [[B1], [0]]`` with an unstable
    A22 (a Jordan block or a dense block with an eigenvalue Re λ >= 0.5)."""
    n1 = draw(st.integers(1, 3))
    n2 = draw(st.integers(1, 3))
    block = st.one_of(st.just(0.0), ORDINARY, TINY)
    A11 = np.array(draw(st.lists(block, min_size=n1 * n1,
                                 max_size=n1 * n1))).reshape(n1, n1)
    A12 = np.array(draw(st.lists(st.one_of(block, HUGE), min_size=n1 * n2,
                                 max_size=n1 * n2))).reshape(n1, n2)
    lam = draw(st.floats(0.5, 5))
    if draw(st.booleans()):
        A22 = lam * np.eye(n2) + np.eye(n2, k=1)
    else:
        A22 = np.triu(np.array(draw(st.lists(
            ORDINARY, min_size=n2 * n2, max_size=n2 * n2))).reshape(n2, n2))
        A22[0, 0] = lam
    B1 = np.array(draw(st.lists(st.one_of(ORDINARY, TINY), min_size=n1,
                                max_size=n1))).reshape(n1, 1)
    A = np.block([[A11, A12], [np.zeros((n2, n1)), A22]])
    return A, np.vstack([B1, np.zeros((n2, 1))])


@pytest.mark.parametrize("path", PATHS)
@PROPERTY
@given(pair=hidden_mode())
def test_an_unstable_unreachable_block_is_refused(path, pair):
    A, B = pair
    with on_path(path):
        stabilizable, margin = stabilizability(A, B)
        assert not stabilizable, (A, B, margin)
        assert not detectability(A.T, B.T)[0]


@st.composite
def staircase_pair(draw):
    """A pair with a controllable subspace of dimension r, hidden by an
    orthogonal similarity: ``(A11, B1)`` a chain with couplings in
    [1, 10], ``A22`` unreachable."""
    n = draw(st.integers(1, 6))
    r = draw(st.integers(0, n))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    A = rng.standard_normal((n, n))
    A[r:, :r] = 0.0
    for i in range(1, r):
        A[i, :i - 1] = 0.0
        A[i, i - 1] = rng.uniform(1, 10) * rng.choice([-1, 1])
    B = np.zeros((n, 1))
    if r:
        B[0, 0] = rng.uniform(1, 10)
    Q, _ = np.linalg.qr(rng.standard_normal((n, n)))
    scale_a = 10.0 ** draw(st.integers(-100, 100))
    scale_b = 10.0 ** draw(st.integers(-100, 100))
    return scale_a * (Q.T @ A @ Q), scale_b * (Q.T @ B), r


@pytest.mark.parametrize("path", PATHS)
@PROPERTY
@given(pair=staircase_pair())
def test_the_staircase_dimension_is_the_constructed_rank(path, pair):
    A, B, r = pair
    n = A.shape[0]
    assert controllability_staircase(A, B) == r
    with on_path(path):
        d = pointwise_diagnostics(A, B, np.eye(n))
    assert d.controllable_dim == r and d.controllable == (r == n)


@st.composite
def lq_problem(draw):
    n = draw(st.integers(1, 4))
    m = draw(st.integers(1, 2))
    entry = st.one_of(st.just(0.0), ORDINARY, TINY)
    A = np.array(draw(st.lists(entry, min_size=n * n,
                               max_size=n * n))).reshape(n, n)
    B = np.array(draw(st.lists(entry, min_size=n * m,
                               max_size=n * m))).reshape(n, m)
    C = np.array(draw(st.lists(entry, min_size=n * n,
                               max_size=n * n))).reshape(n, n)
    return A, B, C


@pytest.mark.parametrize("path", PATHS)
@PROPERTY
@given(problem=lq_problem())
def test_care_stabilizes_what_is_stabilizable_and_detectable(path, problem):
    A, B, C = problem
    n, m = B.shape
    Q = C.T @ C                  # what care sees (C'C may underflow)
    with on_path(path):
        if not (stabilizability(A, B)[0]
                and detectability(A, diagnostics.symmetric_sqrt(Q))[0]):
            return
        try:
            sol = care(A, B, Q, np.eye(m))
        except RiccatiError as exc:
            # a solvable equation: refused only as too badly scaled
            assert exc.cause == "ill_scaled", exc
            return
    closed = np.linalg.eigvals(A - B @ sol.K)
    assert np.max(closed.real) < 0, (A, B, C, closed)


@pytest.mark.parametrize("path", PATHS)
@PROPERTY
@given(exponent=st.integers(10, 150), seed=st.integers(0, 2**32 - 1))
def test_care_says_ill_scaled_instead_of_not_stabilizable(path, exponent,
                                                          seed):
    """A huge A with a square, well-conditioned B: the equation has a
    stabilizing solution; care finds it or says the problem is too badly
    scaled, never that (A, B) is not stabilizable."""
    rng = np.random.default_rng(seed)
    A = 10.0 ** exponent * rng.standard_normal((3, 3))
    U, _ = np.linalg.qr(rng.standard_normal((3, 3)))
    V, _ = np.linalg.qr(rng.standard_normal((3, 3)))
    B = U @ np.diag([10.0, 3.0, 1.0]) @ V.T
    with on_path(path):
        try:
            sol = care(A, B, np.eye(3), np.eye(3))
        except RiccatiError as exc:
            assert exc.cause == "ill_scaled", exc
            assert "has a stabilizing solution" in str(exc)
            return
    assert np.max(np.linalg.eigvals(A - B @ sol.K).real) < 0
