"""Correctness of the plain-loop small-matrix eigen-solvers
(sdrectl._small_linalg) against LAPACK, numpy and known spectra.

Nothing here times anything; the speed is shown by
benchmarks/bench_small_linalg.py.
"""

import numpy as np
import pytest
import scipy.linalg
from scipy.optimize import linear_sum_assignment

pytest.importorskip("numba")

from sdrectl import _numba_kernels as nk  # noqa: E402
from sdrectl import _small_linalg as sl  # noqa: E402

EPS = np.finfo(float).eps


def _orthogonal(n, rng):
    q, r = np.linalg.qr(rng.standard_normal((n, n)))
    return q * np.sign(np.diag(r))


def _block_diag_spectrum(real, pairs):
    """Real block-diagonal matrix with eigenvalues ``real`` and
    ``a ± ib`` for ``(a, b)`` in ``pairs`` (non-normal 2x2 blocks)."""
    blocks = [np.array([[r]]) for r in real]
    for a, b in pairs:
        blocks.append(np.array([[a, 2.0 * b], [-0.5 * b, a]]))
    return scipy.linalg.block_diag(*blocks)


def _matched_error(ev, ref):
    """Largest |ev - ref| under the best one-to-one matching."""
    cost = np.abs(ev[:, None] - ref[None, :])
    rows, cols = linear_sum_assignment(cost)
    return cost[rows, cols].max() if len(ev) else 0.0


def check_schur(A, T, U, wr, wi, info, *, tol=1e-14):
    """The Schur-form contract of ``_numba_kernels.schur``."""
    n = A.shape[0]
    assert info == 0
    assert T.shape == U.shape == (n, n) and wr.shape == wi.shape == (n,)
    # residuals of A / s with s a power of 2 (exact), so that 1e±300 neither
    # overflows nor underflows in the products
    s = _pow2_scale(A)
    As, Ts = A / s, T / s
    assert np.linalg.norm(As - U @ Ts @ U.T) <= tol * max(n, 1) * max(
        np.linalg.norm(As), np.finfo(float).tiny)
    assert np.linalg.norm(U.T @ U - np.eye(n)) <= tol * max(n, 1)
    assert not np.tril(T, -2).any()
    sub = np.diagonal(T, -1)
    assert not (sub[:-1].astype(bool) & sub[1:].astype(bool)).any()
    i = 0
    while i < n:
        if i + 1 < n and T[i + 1, i] != 0.0:
            # standardised block: equal diagonal, off-diagonals of
            # opposite signs; wr, wi read from it as dlanv2 does
            a, b, c, d = T[i, i], T[i, i + 1], T[i + 1, i], T[i + 1, i + 1]
            assert a == d and np.sign(b) * np.sign(c) < 0.0
            assert wr[i] == wr[i + 1] == a
            assert wi[i] > 0.0 and wi[i + 1] == -wi[i]
            assert wi[i] == pytest.approx(np.sqrt(abs(b)) * np.sqrt(abs(c)),
                                          rel=4 * EPS)
            i += 2
        else:
            assert wr[i] == T[i, i] and wi[i] == 0.0
            i += 1


def _pow2_scale(A):
    m = np.abs(A).max(initial=0.0)
    return 2.0 ** np.round(np.log2(m)) if m > 0 else 1.0


def check_eigenvalues(A, wr, wi, reference=None, rtol=1e-12):
    """Eigenvalues match ``reference`` (numpy's by default) to ``rtol``
    relative to the larger of ``||A||_2`` and the largest eigenvalue."""
    s = _pow2_scale(A)
    ev = (wr + 1j * wi) / s
    ref = (np.linalg.eigvals(A / s) if reference is None
           else np.asarray(reference, dtype=complex) / s)
    scale = max(np.abs(ref).max(initial=0.0), np.linalg.norm(A / s, 2)
                if A.size else 0.0, np.finfo(float).tiny)
    assert _matched_error(ev, ref) <= rtol * scale


RANDOM = [(n, seed) for n in range(1, 31) for seed in (0, 1)]


@pytest.mark.parametrize("n, seed", RANDOM)
def test_random_against_lapack(n, seed):
    A = np.random.default_rng(seed).standard_normal((n, n))
    out = sl.schur(A, True)
    check_schur(A, *out)
    check_eigenvalues(A, out[2], out[3])
    ev_s = scipy.linalg.eigvals(scipy.linalg.schur(A)[0])
    check_eigenvalues(A, out[2], out[3], reference=ev_s)


def test_same_sweeps_as_installed_dgees():
    """The port does what dgees does, sweep for sweep: on dense matrices
    (nothing for dgebal to permute) it deflates in the same order, so the
    eigenvalue sequence along T's diagonal is LAPACK's.  Installed LAPACKs
    differ in dlahqr's exceptional-shift schedule (3.10 changed it); one of
    the two schedules must reproduce the installed one on every matrix."""
    mismatches = {False: 0, True: 0}
    for n, seed in RANDOM:
        A = np.random.default_rng(seed).standard_normal((n, n))
        _, _, wr_l, wi_l, info_l = nk.schur_lapack(A, True)
        assert info_l == 0
        tol = 1e-12 * np.linalg.norm(A)
        for legacy in mismatches:
            _, _, wr, wi, info = sl._schur(A, True, legacy)
            assert info == 0
            if (np.abs(wr - wr_l).max() > tol
                    or np.abs(wi - wi_l).max() > tol):
                mismatches[legacy] += 1
    assert min(mismatches.values()) == 0, mismatches


@pytest.mark.parametrize("n", [1, 2, 3, 5, 12, 24])
def test_eigvals_mode(n):
    A = np.random.default_rng(7).standard_normal((n, n))
    wr, wi, info = sl.eigvals(A)
    assert info == 0
    check_eigenvalues(A, wr, wi)
    _, _, wr_t, wi_t, _ = sl.schur(A, True)
    check_eigenvalues(A, wr, wi, reference=wr_t + 1j * wi_t)


@pytest.mark.parametrize("n", [3, 8, 12])
def test_without_vectors(n):
    A = np.random.default_rng(11).standard_normal((n, n))
    T, U, wr, wi, info = sl.schur(A, False)
    T_v, U_v, wr_v, wi_v, _ = sl.schur(A, True)
    assert info == 0 and not U.any()
    # the same sweeps on H; only the accumulation of Z is skipped
    np.testing.assert_array_equal(T, T_v)
    np.testing.assert_array_equal(wr + 1j * wi, wr_v + 1j * wi_v)


SPECTRA = {
    "real distinct": ([-3.0, -1.0, 0.5, 2.0, 7.0], []),
    "complex pairs": ([], [(-1.0, 2.0), (0.3, 0.1), (-4.0, 9.0)]),
    "mixed": ([-2.0, 0.0, 5.0], [(-0.5, 3.0), (1.0, 1e-3)]),
    "repeated real": ([1.0, 1.0, 1.0, 2.0, 2.0], []),
    "repeated pair": ([-1.0], [(0.5, 2.0), (0.5, 2.0)]),
    "clustered": ([1.0 + 1e-9 * k for k in range(6)], []),
    "wide range": ([1e-6, 1.0, 1e6], [(-1e3, 1e3)]),
}


@pytest.mark.parametrize("name", list(SPECTRA))
def test_known_spectrum(name):
    real, pairs = SPECTRA[name]
    D = _block_diag_spectrum(real, pairs)
    n = D.shape[0]
    Q = _orthogonal(n, np.random.default_rng(n))
    A = Q @ D @ Q.T
    known = list(real) + [a + 1j * b for a, b in pairs] + [
        a - 1j * b for a, b in pairs]
    out = sl.schur(A, True)
    check_schur(A, *out)
    rtol = 1e-12
    if name in ("repeated real", "repeated pair", "clustered"):
        # a non-normal similarity of repeated eigenvalues: a perturbation
        # of eps splits them by up to about sqrt(eps) only if derogatory;
        # these are semisimple, so the error stays of order cond * eps
        rtol = 1e-10
    check_eigenvalues(A, out[2], out[3], reference=known, rtol=rtol)


@pytest.mark.parametrize("size, lam", [(2, 1.0), (3, 2.0), (5, -1.0),
                                       (8, 0.5)])
def test_jordan_block(size, lam):
    J = lam * np.eye(size) + np.eye(size, k=1)
    Q = _orthogonal(size, np.random.default_rng(size))
    A = Q @ J @ Q.T
    out = sl.schur(A, True)
    check_schur(A, *out)
    # a Jordan block of size k moves its eigenvalue by eps**(1/k)
    err = np.abs(out[2] + 1j * out[3] - lam).max()
    bound = 10 * (EPS * np.linalg.norm(A)) ** (1.0 / size) * max(1, abs(lam))
    assert err <= bound
    # the mean of the perturbed eigenvalues is well conditioned
    assert abs(np.mean(out[2]) - lam) <= 1e-12 * np.linalg.norm(A)


@pytest.mark.parametrize("n", [1, 2, 5, 12])
def test_zero_matrix(n):
    T, U, wr, wi, info = sl.schur(np.zeros((n, n)), True)
    assert info == 0
    np.testing.assert_array_equal(T, 0.0)
    np.testing.assert_array_equal(U, np.eye(n))
    np.testing.assert_array_equal(wr, 0.0)
    np.testing.assert_array_equal(wi, 0.0)


@pytest.mark.parametrize("kind", ["diagonal", "upper triangular"])
@pytest.mark.parametrize("n", [1, 4, 12])
def test_triangular_input_is_returned_exactly(kind, n):
    rng = np.random.default_rng(n)
    A = np.diag(rng.standard_normal(n))
    if kind == "upper triangular":
        A = A + np.triu(rng.standard_normal((n, n)), 1)
    T, U, wr, wi, info = sl.schur(A, True)
    assert info == 0
    np.testing.assert_array_equal(T, A)
    np.testing.assert_array_equal(U, np.eye(n))
    np.testing.assert_array_equal(wr, np.diag(A))
    np.testing.assert_array_equal(wi, 0.0)


COMPANION_ROOTS = {
    "stable real": [-1.0, -2.0, -3.0, -4.0],
    "mixed": [-1.0, 0.5 + 1j, 0.5 - 1j, 2.0, -0.25],
    "unit circle": list(np.exp(2j * np.pi * np.arange(7) / 7)),
    "double root": [1.0, 1.0, -2.0],
}


@pytest.mark.parametrize("name", list(COMPANION_ROOTS))
def test_companion(name):
    roots = np.array(COMPANION_ROOTS[name])
    A = np.ascontiguousarray(scipy.linalg.companion(np.real(np.poly(roots))))
    out = sl.schur(A, True)
    check_schur(A, *out)
    # companion matrices are non-derogatory: a double root is a Jordan
    # block, split by about sqrt(eps) by any backward-stable method
    rtol = 1e-7 if name == "double root" else 1e-12
    check_eigenvalues(A, out[2], out[3], rtol=rtol)
    check_eigenvalues(A, out[2], out[3], reference=roots, rtol=rtol)


@pytest.mark.parametrize("scale", [1e-8, 1e8, 1e-150, 1e150, 1e-300, 1e300])
@pytest.mark.parametrize("n", [2, 6, 12])
def test_scaled(scale, n):
    # 1e±150 and 1e±300 take dgees's scaling into [smlnum, bignum]
    B = np.random.default_rng(5).standard_normal((n, n))
    A = scale * B
    out = sl.schur(A, True)
    check_schur(A, *out)
    ref = scale * np.linalg.eigvals(B)
    check_eigenvalues(A, out[2], out[3], reference=ref)
    wr, wi, info = sl.eigvals(A)
    assert info == 0
    check_eigenvalues(A, wr, wi, reference=ref)


@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_non_finite_input_reports_failure(bad):
    A = np.eye(4)
    A[1, 2] = bad
    assert sl.schur(A, True)[4] > 0
    assert sl.eigvals(A)[2] > 0


@pytest.mark.parametrize("n", [3, 6, 12])
def test_convergence_failure_info(n):
    # no sweeps allowed: dlahqr gives up at the bottom, info = ihi = n
    A = np.random.default_rng(2).standard_normal((n, n))
    H = A.copy()
    Z = np.empty((n, n))
    sl._hessenberg(H, Z, True)
    wr, wi = np.zeros(n), np.zeros(n)
    assert sl._lahqr(H, Z.T.copy(), wr, wi, True, True, 0, False) == n
    # and one sweep per deflation more than enough is not a failure
    H = A.copy()
    sl._hessenberg(H, Z, True)
    assert sl._lahqr(H, Z.T.copy(), wr, wi, True, True, sl._itmax(n),
                     False) == 0


@pytest.mark.parametrize("a, b, c, d", [
    (1.0, 2.0, -3.0, 1.0),          # already standard
    (1.0, 2.0, 3.0, 4.0),           # real eigenvalues -> triangular
    (0.0, 1.0, -1.0, 0.0),          # rotation
    (2.0, 0.0, 1.0, 3.0),           # b = 0: swap
    (1.0, 1e-20, -1e-20, 1.0),      # tiny complex pair
    (1.0, 1e300, -1e-300, 2.0),     # badly scaled
    (4.0, -5.0, 1.0, -2.0),         # complex, unequal diagonal
])
def test_lanv2(a, b, c, d):
    aa, bb, cc, dd, rt1r, rt1i, rt2r, rt2i, cs, sn = sl._lanv2(a, b, c, d)
    assert cs * cs + sn * sn == pytest.approx(1.0, abs=4 * EPS)
    G = np.array([[cs, -sn], [sn, cs]])
    M = np.array([[a, b], [c, d]])
    S = np.array([[aa, bb], [cc, dd]])
    assert np.abs(G @ S @ G.T - M).max() <= 8 * EPS * np.abs(M).max()
    assert cc == 0.0 or (aa == dd and bb * cc < 0.0)
    ev = np.sort_complex(np.array([rt1r + 1j * rt1i, rt2r + 1j * rt2i]))
    ref = np.sort_complex(np.linalg.eigvals(M))
    assert np.abs(ev - ref).max() <= 1e-8 * np.abs(M).max()


@pytest.fixture(scope="module")
def robot_closed_loops():
    """12x12 ``A - B K`` along the first second of the paper's nominal run."""
    from sdrectl.paper import cases, loop
    from sdrectl.riccati import care
    model = loop.make_model("nominal", compiled=True)
    run = loop.simulate("nominal", diagnostics=False, t_final=1.0)
    reading = cases.get_reading(None)
    H = loop.tracked_output(reading, model)[0]
    Q, R = cases.weights("nominal")
    Qx = H.T @ (reading.q_scale * Q) @ H
    out = []
    for k in np.linspace(0, run.x.shape[1] - 1, 9).astype(int):
        A, B = model.sdc_matrices(run.x[:, k], {})[:2]
        out.append((A, np.ascontiguousarray(A - B @ care(A, B, Qx, R).K)))
    return out


@pytest.mark.parametrize("which", ["A", "A - BK"])
def test_robot_replay(robot_closed_loops, which):
    for A, Acl in robot_closed_loops:
        M = A if which == "A" else Acl
        out = sl.schur(M, True)
        check_schur(M, *out)
        check_eigenvalues(M, out[2], out[3])
        _, _, wr_l, wi_l, _ = nk.schur_lapack(M, True)
        check_eigenvalues(M, out[2], out[3], reference=wr_l + 1j * wi_l)
        if which == "A - BK":
            assert out[2].max() < 0.0
        wr, wi, info = sl.eigvals(M)
        assert info == 0
        check_eigenvalues(M, wr, wi)


@pytest.mark.parametrize("n, spread", [(1, 0), (4, 3), (8, 1), (8, 8),
                                       (12, 5), (20, 2)])
def test_balance_scaling_is_dgebal(n, spread):
    rng = np.random.default_rng(n + spread)
    D = np.diag(10.0 ** rng.uniform(-spread, spread, n))
    A = D @ rng.standard_normal((n, n)) @ np.linalg.inv(D)
    B = A.copy()
    d = sl._balance_scaling(B)
    ref, (d_ref, _) = scipy.linalg.matrix_balance(A, permute=False,
                                                  separate=True)
    np.testing.assert_array_equal(B, ref)
    np.testing.assert_array_equal(d, d_ref)


@pytest.mark.parametrize("n, spread", [(3, 4), (8, 6), (12, 8), (16, 3)])
def test_eigvals_balanced_on_badly_scaled(n, spread):
    rng = np.random.default_rng(n)
    G = rng.standard_normal((n, n))
    D = np.diag(10.0 ** np.linspace(-spread, spread, n))
    A = D @ G @ np.linalg.inv(D)
    wr, wi, info = sl.eigvals_balanced(A)
    assert info == 0
    # the spectrum of G, to the accuracy of the well-scaled G itself
    check_eigenvalues(G, wr, wi, reference=np.linalg.eigvals(G), rtol=1e-12)


@pytest.mark.parametrize("A", [np.zeros((3, 3)), np.eye(4),
                               np.diag([1.0, 0.0, -2.0])])
def test_eigvals_balanced_trivial(A):
    wr, wi, info = sl.eigvals_balanced(A)
    assert info == 0
    np.testing.assert_array_equal(np.sort(wr), np.sort(np.diag(A)))
    np.testing.assert_array_equal(wi, 0.0)


def test_eigvals_balanced_robot(robot_closed_loops):
    for A, Acl in robot_closed_loops:
        for M in (A, Acl):
            wr, wi, info = sl.eigvals_balanced(M)
            assert info == 0
            check_eigenvalues(M, wr, wi)


def test_precompile():
    sl.precompile()
