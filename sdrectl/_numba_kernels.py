"""Small numba kernels shared by the compiled fast paths (private).

Plain loops on small dense matrices: numba's ``@`` and ``np.linalg`` go
through BLAS/LAPACK glue that costs seconds of compile time per signature
and, at n <= 24, no speed.  Importing this module compiles nothing
(``cache=True``: the first call compiles or loads numba's cache).
"""

import math

import llvmlite.binding
import numpy as np
import numba
from numba import types
from numba.extending import get_cython_function_address

from . import _small_linalg
from ._kernel_cache import discard_stale

discard_stale()      # before numba loads a kernel of an edited source


@numba.njit(cache=True)
def mm(a, b):
    """Small matrix product in plain loops (numba's ``@`` goes through BLAS
    glue that costs seconds of compile time per signature)."""
    out = np.zeros((a.shape[0], b.shape[1]))
    for i in range(a.shape[0]):
        for k in range(a.shape[1]):
            aik = a[i, k]
            for j in range(b.shape[1]):
                out[i, j] += aik * b[k, j]
    return out


@numba.njit(cache=True)
def solve_small(N, rhs):
    """``N^{-1} rhs`` by Gaussian elimination with partial pivoting."""
    n = N.shape[0]
    a = N.copy()
    b = rhs.copy()
    for col in range(n):
        piv = col
        for r in range(col + 1, n):
            if abs(a[r, col]) > abs(a[piv, col]):
                piv = r
        if piv != col:
            for j in range(n):
                a[col, j], a[piv, j] = a[piv, j], a[col, j]
            for j in range(b.shape[1]):
                b[col, j], b[piv, j] = b[piv, j], b[col, j]
        for r in range(col + 1, n):
            f = a[r, col] / a[col, col]
            for j in range(col, n):
                a[r, j] -= f * a[col, j]
            for j in range(b.shape[1]):
                b[r, j] -= f * b[col, j]
    for col in range(n - 1, -1, -1):
        for j in range(b.shape[1]):
            acc = b[col, j]
            for r in range(col + 1, n):
                acc -= a[col, r] * b[r, j]
            b[col, j] = acc / a[col, col]
    return b


@numba.njit(cache=True)
def frobenius(a):
    """Frobenius norm."""
    acc = 0.0
    for i in range(a.shape[0]):
        for j in range(a.shape[1]):
            acc += a[i, j] * a[i, j]
    return math.sqrt(acc)


@numba.njit(cache=True)
def closed_loop(A, B, K):
    """``A - B K``."""
    return A - mm(B, K)


# LAPACK through SciPy's cython_lapack (the library SciPy itself uses),
# Fortran style: every argument a pointer.  The functions are registered
# with LLVM under fixed names and called as external symbols, not through
# ctypes pointers, so that numba can cache the kernels that call them.
def _external(name, nargs):
    symbol = f"sdrectl_lapack_{name}"
    llvmlite.binding.add_symbol(symbol, get_cython_function_address(
        "scipy.linalg.cython_lapack", name))
    return types.ExternalFunction(symbol, types.void(*([_PTR] * nargs)))


_PTR = types.CPointer(types.uint8)
_dgees = _external("dgees", 15)
_dtrsyl = _external("dtrsyl", 13)


@numba.njit(cache=True)
def _ptr(a):
    """A pointer to the first element of ``a``, as LAPACK wants it."""
    return a.view(np.uint8).ctypes


@numba.njit(cache=True)
def schur_lapack(A, want_vectors):
    """Real Schur form ``A = U T U'``: ``(T, U, wr, wi, info)`` (dgees)."""
    n = A.shape[0]
    a = A.T.copy()                      # C order of A' = Fortran order of A
    chars = np.array([ord("V"), ord("N"), ord("T")], dtype=np.uint8)
    ints = np.array([n, n, 0, n, 8 * n, 0], dtype=np.int32)
    wr = np.empty(n)
    wi = np.empty(n)
    vs = np.empty((n, n))
    work = np.empty(8 * n)
    bwork = np.zeros(n, dtype=np.int32)
    jobvs = _ptr(chars[0:]) if want_vectors else _ptr(chars[1:])
    _dgees(jobvs, _ptr(chars[1:]), _ptr(ints), _ptr(ints[0:]),
           _ptr(a), _ptr(ints[1:]), _ptr(ints[2:]),
           _ptr(wr), _ptr(wi), _ptr(vs),
           _ptr(ints[3:]), _ptr(work), _ptr(ints[4:]),
           _ptr(bwork), _ptr(ints[5:]))
    return a.T.copy(), vs.T.copy(), wr, wi, ints[5]


#: The Schur form every kernel here uses (the seam): the plain-loop port
#: of dgees in :mod:`sdrectl._small_linalg`, about twice as fast as LAPACK's
#: at n = 12 (call overhead); :func:`schur_lapack` is the reference.
schur = _small_linalg.schur


@numba.njit(cache=True)
def lyapunov_on_schur(T, C):
    """``Y`` with ``T'Y + Y T = C`` (dtrsyl); ``(Y, info)``."""
    n = T.shape[0]
    t = T.T.copy()
    y = C.T.copy()
    chars = np.array([ord("V"), ord("N"), ord("T")], dtype=np.uint8)
    ints = np.array([1, n, n, 0], dtype=np.int32)  # isgn, n, ld, info
    scale = np.zeros(1)
    _dtrsyl(_ptr(chars[2:]), _ptr(chars[1:]),
            _ptr(ints[0:]), _ptr(ints[1:]), _ptr(ints[1:]),
            _ptr(t), _ptr(ints[2:]), _ptr(t),
            _ptr(ints[2:]), _ptr(y), _ptr(ints[2:]),
            _ptr(scale), _ptr(ints[3:]))
    return y.T / scale[0], ints[3]


@numba.njit(cache=True)
def _solve_tiny(a, x, size):
    """Solve ``a[:size, :size] y = x[:size]`` in place (``x`` becomes
    ``y``, ``a`` is scratch) by Gaussian elimination with partial
    pivoting, size <= 4; False if singular.  The callers' systems have
    eigenvalues ``l_i + l_j`` of a stable closed loop: far from singular,
    so partial pivoting is enough (dlasy2 pivots completely)."""
    for col in range(size):
        pr = col
        best = abs(a[col, col])
        for r in range(col + 1, size):
            if abs(a[r, col]) > best:
                best, pr = abs(a[r, col]), r
        if not best > 0.0:
            return False
        if pr != col:
            for j in range(col, size):
                a[col, j], a[pr, j] = a[pr, j], a[col, j]
            x[col], x[pr] = x[pr], x[col]
        inv = 1.0 / a[col, col]
        for r in range(col + 1, size):
            f = a[r, col] * inv
            for j in range(col + 1, size):
                a[r, j] -= f * a[col, j]
            x[r] -= f * x[col]
    for col in range(size - 1, -1, -1):
        acc = x[col]
        for j in range(col + 1, size):
            acc -= a[col, j] * x[j]
        x[col] = acc / a[col, col]
    return True


@numba.njit(cache=True)
def _standard_pair_solve(T, ri, rj, rhs):
    """The 4 x 4 block equation ``T_ii' Y + Y T_jj = rhs`` (``rhs`` is
    ``vec(Y)`` on return) for two standardised 2x2 blocks ``[[a, b], [c,
    a]]`` and ``[[d, e], [f, d]]`` with ``bc < 0``, ``ef < 0`` (a complex
    pair each, as :func:`schur` gives them; the caller checks the form),
    in closed form; False if the equation is singular.

    The matrix is ``M = s I + N`` with ``s = a + d`` and ``N = I (x) P +
    F (x) I``, ``P = [[0, c], [b, 0]]``, ``F = [[0, f], [e, 0]]``; ``P^2 =
    bc I``, ``F^2 = ef I`` and the two terms commute, so ``M^{-1} = (s I -
    N) (g I + 2 F (x) P) / det`` with ``g = s^2 - bc - ef`` and ``det = (s^2
    + (b1 - b2)^2) (s^2 + (b1 + b2)^2)``, ``b1 = sqrt(-bc)``, ``b2 =
    sqrt(-ef)``, computed in that factored form (no cancellation).  Its
    forward error is of the order of ``eps cond(M)``, as Gaussian
    elimination's; its backward error is too (elimination's is of the order
    of ``eps``), which costs nothing here: the chord and Newton steps only
    need the correction to a few digits more than the residual they
    remove, and every iterate's residual is computed afresh.
    """
    a = T[ri, ri]
    b = T[ri, ri + 1]
    c = T[ri + 1, ri]
    d = T[rj, rj]
    e = T[rj, rj + 1]
    f = T[rj + 1, rj]
    bc = b * c
    ef = e * f
    s = a + d
    g = s * s - bc - ef
    b1 = math.sqrt(-bc)
    b2 = math.sqrt(-ef)
    s2 = s * s
    det = (s2 + (b1 - b2) * (b1 - b2)) * (s2 + (b1 + b2) * (b1 + b2))
    if not det > 0.0:
        return False
    v0, v1, v2, v3 = rhs[0], rhs[1], rhs[2], rhs[3]
    w0 = g * v0 + 2.0 * f * c * v3
    w1 = g * v1 + 2.0 * f * b * v2
    w2 = g * v2 + 2.0 * e * c * v1
    w3 = g * v3 + 2.0 * e * b * v0
    rhs[0] = (s * w0 - c * w1 - f * w2) / det
    rhs[1] = (s * w1 - b * w0 - f * w3) / det
    rhs[2] = (s * w2 - e * w0 - c * w3) / det
    rhs[3] = (s * w3 - e * w1 - b * w2) / det
    return True


@numba.njit(cache=True)
def _block_starts(T, starts):
    """First rows of the diagonal blocks of the quasi-triangular ``T`` in
    ``starts[:nb]``, ``starts[nb] = n``; returns ``nb``."""
    n = T.shape[0]
    nb = 0
    k = 0
    while k < n:
        starts[nb] = k
        nb += 1
        k += 2 if (k + 1 < n and T[k + 1, k] != 0.0) else 1
    starts[nb] = n
    return nb


@numba.njit(cache=True)
def _lyapunov_blocks(T, Tt, C, starts, nb, Y, M, rhs):
    """:func:`lyapunov_quasi_triangular` into ``Y`` with the caller's
    workspaces: ``Tt = T'``, the block starts of :func:`_block_starts`,
    ``M`` (4 x 4) and ``rhs`` (4); returns ``info``.  Only the upper
    triangle of ``C`` is read; every entry of ``Y`` is written."""
    for bi in range(nb):
        ri, pi = starts[bi], starts[bi + 1] - starts[bi]
        for bj in range(bi, nb):
            rj, pj = starts[bj], starts[bj + 1] - starts[bj]
            # rhs = C_ij - sum_{k<ri} T[k, i] Y[k, j] - sum_{l<rj} Y[i, l] T[l, j]
            # as contiguous rows: Y[k, j] = Y[j, k] is already mirrored
            for b in range(pj):
                t_j = Tt[rj + b]
                y_j = Y[rj + b]
                for a in range(pi):
                    t_i = Tt[ri + a]
                    y_i = Y[ri + a]
                    acc = C[ri + a, rj + b]
                    for kk in range(ri):
                        acc -= t_i[kk] * y_j[kk]
                    for ll in range(rj):
                        acc -= y_i[ll] * t_j[ll]
                    rhs[a + pi * b] = acc
            if pi == 1 and pj == 1:
                d = T[ri, ri] + T[rj, rj]
                if d == 0.0:
                    return 1
                Y[ri, rj] = Y[rj, ri] = rhs[0] / d
                continue
            if (pi == 2 and pj == 2 and T[ri, ri] == T[ri + 1, ri + 1]
                    and T[rj, rj] == T[rj + 1, rj + 1]
                    and T[ri, ri + 1] * T[ri + 1, ri] < 0.0
                    and T[rj, rj + 1] * T[rj + 1, rj] < 0.0):
                if not _standard_pair_solve(T, ri, rj, rhs):
                    return 1
                for b in range(2):
                    for a in range(2):
                        Y[ri + a, rj + b] = Y[rj + b, ri + a] = rhs[a + 2 * b]
                continue
            size = pi * pj
            # (I (x) T_ii' + T_jj' (x) I) vec(Y_ij), vec column-major
            for r in range(size):
                for c in range(size):
                    M[r, c] = 0.0
            for b in range(pj):
                for a in range(pi):
                    row = a + pi * b
                    for a2 in range(pi):
                        M[row, a2 + pi * b] += T[ri + a2, ri + a]
                    for b2 in range(pj):
                        M[row, a + pi * b2] += T[rj + b2, rj + b]
            if not _solve_tiny(M, rhs, size):
                return 1
            for b in range(pj):
                for a in range(pi):
                    Y[ri + a, rj + b] = Y[rj + b, ri + a] = rhs[a + pi * b]
    return 0


@numba.njit(cache=True)
def lyapunov_quasi_triangular(T, C):
    """``Y`` with ``T'Y + Y T = C`` for an upper quasi-triangular ``T`` (a
    real Schur form, 1x1 and 2x2 diagonal blocks) and a symmetric ``C``:
    ``(Y, info)``, ``Y`` symmetric, ``info = 1`` if a block equation is
    singular (``T`` has eigenvalues ``l, -l``).

    Bartels--Stewart by blocks, as dtrsyl, but for the Lyapunov case only:
    the upper block triangle is solved and mirrored, no scaling against
    overflow (the callers' ``T`` is a stable closed loop).  At n = 12 it
    is several times faster than dtrsyl, whose per-block calls dominate
    at this size.
    """
    n = T.shape[0]
    starts = np.empty(n + 1, dtype=np.int64)
    nb = _block_starts(T, starts)
    Y = np.zeros((n, n))
    info = _lyapunov_blocks(T, T.T.copy(), C, starts, nb, Y, np.zeros((4, 4)),
                            np.zeros(4))
    return Y, info


#: The statuses of :func:`warm_care_step`.
OK, NOT_STABILIZING, LAPACK_FAILED, NOT_FINITE = range(4)


@numba.njit(cache=True)
def _all_finite(a):
    """No NaN or inf in the matrix `a`."""
    for i in range(a.shape[0]):
        for j in range(a.shape[1]):
            if not np.isfinite(a[i, j]):
                return False
    return True


@numba.njit(cache=True)
def _schur_near(M, U0):
    """Real Schur form of ``M`` through ``U0' M U0`` when ``U0`` (``n x n``)
    nearly triangularizes it (the previous closed loop's Schur vectors):
    dgees then needs fewer QR sweeps.  Same result as ``schur(M, True)``
    to rounding: ``(T, U0 V, wr, wi, info)``; ``schur(M, True)`` itself if
    ``U0`` is ``0 x 0``."""
    if U0.shape[0] != M.shape[0]:
        return schur(M, True)
    T, V, wr, wi, info = schur(mm(U0.T.copy(), mm(M, U0)), True)
    return T, mm(U0, V), wr, wi, info


@numba.njit(cache=True)
def _complex(wr, wi):
    out = np.empty(wr.shape[0], dtype=np.complex128)
    for k in range(wr.shape[0]):
        out[k] = complex(wr[k], wi[k])
    return out


@numba.njit(cache=True)
def _lu_factor(R, LU, piv):
    """LU factors of ``R`` with partial pivoting into ``LU``, ``piv``
    (LAPACK getrf's layout: whole rows swapped; the elimination of
    :func:`solve_small`, done once per call)."""
    m = R.shape[0]
    for i in range(m):
        for j in range(m):
            LU[i, j] = R[i, j]
    for col in range(m):
        p = col
        for r in range(col + 1, m):
            if abs(LU[r, col]) > abs(LU[p, col]):
                p = r
        piv[col] = p
        if p != col:
            for j in range(m):
                LU[col, j], LU[p, j] = LU[p, j], LU[col, j]
        for r in range(col + 1, m):
            f = LU[r, col] / LU[col, col]
            LU[r, col] = f
            for j in range(col + 1, m):
                LU[r, j] -= f * LU[col, j]


@numba.njit(cache=True)
def _lu_solve(LU, piv, b):
    """``b <- R^{-1} b`` (``b`` is ``m x k``) from :func:`_lu_factor`."""
    m = LU.shape[0]
    k = b.shape[1]
    # the row interchanges first, in order (the factor swapped whole rows,
    # multipliers included), then L, then U, as LAPACK's getrs
    for col in range(m):
        p = piv[col]
        if p != col:
            for j in range(k):
                b[col, j], b[p, j] = b[p, j], b[col, j]
    for col in range(m):
        for r in range(col + 1, m):
            f = LU[r, col]
            for j in range(k):
                b[r, j] -= f * b[col, j]
    for col in range(m - 1, -1, -1):
        for r in range(col + 1, m):
            f = LU[col, r]
            for j in range(k):
                b[col, j] -= f * b[r, j]
        d = LU[col, col]
        for j in range(k):
            b[col, j] /= d


@numba.njit(cache=True)
def _gain_residual(A, B, Q, LU, piv, S, X, normQ, Xs, cross, K, AtX, res):
    """:func:`care_gain_and_residual` into workspaces: ``Xs`` (the
    symmetric part of ``X``; may be ``X`` itself), ``K``, ``res``, with
    ``R`` as :func:`_lu_factor` factors and ``normQ = ||Q||_F`` (the same
    in every orthonormal basis); returns the relative residual."""
    n = A.shape[0]
    m = B.shape[1]
    for i in range(n):
        for j in range(i, n):
            v = 0.5 * (X[i, j] + X[j, i])
            Xs[i, j] = v
            Xs[j, i] = v
    for a in range(m):
        for j in range(n):
            cross[a, j] = S[j, a]
    for k in range(n):
        for a in range(m):
            bka = B[k, a]
            for j in range(n):
                cross[a, j] += bka * Xs[k, j]
    for a in range(m):
        for j in range(n):
            K[a, j] = cross[a, j]
    _lu_solve(LU, piv, K)
    for i in range(n):
        for j in range(n):
            AtX[i, j] = 0.0
    for k in range(n):
        for i in range(n):
            aki = A[k, i]
            for j in range(n):
                AtX[i, j] += aki * Xs[k, j]
    nA = 0.0
    nC = 0.0
    nR = 0.0
    for i in range(n):
        for j in range(n):
            nA += AtX[i, j] * AtX[i, j]
            res[i, j] = 0.0
        # res[i] = -(cross' K)[i], row updates
        for a in range(m):
            cai = cross[a, i]
            for j in range(n):
                res[i, j] -= cai * K[a, j]
        for j in range(n):
            # (A'X + X'A) first: its terms are large and nearly cancel
            # (on the 2-RRR ||A'X|| is 1e-4 ||A|| ||X||); their sum is then
            # exact, and the residual's rounding is relative to itself
            c = res[i, j]
            nC += c * c
            v = (AtX[i, j] + AtX[j, i]) + c + Q[i, j]
            res[i, j] = v
            nR += v * v
    scale = normQ + 2.0 * math.sqrt(nA) + math.sqrt(nC)
    absolute = math.sqrt(nR)
    return absolute / scale if scale > 0 else absolute


@numba.njit(cache=True)
def _mm_into(a, b, out):
    """``out = a b`` (``n x n``) in the loop order of :func:`mm`: the inner
    loop runs along rows, independent updates that LLVM vectorizes (a
    dot-product loop is a chain of dependent additions, about three
    times slower at n = 12)."""
    n = a.shape[0]
    for i in range(n):
        for j in range(n):
            out[i, j] = 0.0
        for k in range(n):
            aik = a[i, k]
            for j in range(n):
                out[i, j] += aik * b[k, j]


@numba.njit(cache=True)
def _reference_gain(B, LU, piv, T, U, HtQ, G):
    """``G = R^{-1} B' s`` with ``(A - BK)' s = -HtQ`` into ``G``, on the
    closed loop's real Schur form ``A - BK = U T U'``: ``s = -U z`` with
    ``T' z = U' HtQ``, a block forward substitution (``R`` as
    :func:`_lu_factor` factors).  False if a diagonal block is singular
    (the caller then eliminates on ``A - BK``)."""
    n = T.shape[0]
    p = HtQ.shape[1]
    m = B.shape[1]
    z = np.zeros((n, p))
    for k in range(n):                  # z = U' HtQ
        for i in range(n):
            uki = U[k, i]
            for j in range(p):
                z[i, j] += uki * HtQ[k, j]
    i = 0
    while i < n:
        if i + 1 < n and T[i + 1, i] != 0.0:
            # [[t00, t10], [t01, t11]] (T_ii') times z[i:i+2] = rhs
            t00, t01, t10, t11 = T[i, i], T[i, i + 1], T[i + 1, i], \
                T[i + 1, i + 1]
            det = t00 * t11 - t01 * t10
            if det == 0.0:
                return False
            for j in range(p):
                r0, r1 = z[i, j], z[i + 1, j]
                z[i, j] = (t11 * r0 - t10 * r1) / det
                z[i + 1, j] = (t00 * r1 - t01 * r0) / det
            size = 2
        else:
            if T[i, i] == 0.0:
                return False
            for j in range(p):
                z[i, j] /= T[i, i]
            size = 1
        # the later rows lose T[i:i+size, k]' z[i:i+size]
        for a in range(i, i + size):
            for k in range(i + size, n):
                tak = T[a, k]
                for j in range(p):
                    z[k, j] -= tak * z[a, j]
        i += size
    for a in range(m):
        for j in range(p):
            G[a, j] = 0.0
    uz = np.zeros((n, p))               # G = -B' U z, then R^{-1} G
    for k in range(n):
        for i in range(n):
            uki = U[k, i]
            for j in range(p):
                uz[k, j] += uki * z[i, j]
    for k in range(n):
        for a in range(m):
            bka = B[k, a]
            for j in range(p):
                G[a, j] -= bka * uz[k, j]
    _lu_solve(LU, piv, G)
    return True


@numba.njit(cache=True)
def _iterate_arrays(n, m):
    """Uninitialised ``(X, K, res)`` for one Newton iterate."""
    return np.empty((n, n)), np.empty((m, n)), np.empty((n, n))


@numba.njit(cache=True)
def _schur_basis(T, U, starts, Tt, Ut):
    """``Tt = T'``, ``Ut = U'`` and the block starts of ``T`` for the
    Lyapunov solves on ``U T U'`` (:func:`_lyapunov_blocks`); returns the
    number of blocks."""
    n = T.shape[0]
    for i in range(n):
        for j in range(n):
            Tt[i, j] = T[j, i]
            Ut[i, j] = U[j, i]
    return _block_starts(T, starts)


@numba.njit(cache=True)
def warm_care_step(A, B, Q, R, S, X1, T0, U0, HtQ, target, max_iter,
                   chord_gain, patience):
    """One warm-started step of a sequence of nearby CAREs, gains included.

    The start is the previous solution ``X1``.  If ``T0, U0`` (``n x n``;
    ``0 x 0`` for none) is the real Schur form of the previous problem's
    closed loop, the first corrections are chord steps on it: no Schur
    form until a chord step divides the residual by less than
    `chord_gain`; the start itself need not stabilize.  From then on it is
    :func:`warm_care`'s algorithm.  Whatever the path, the iterate
    returned is verified by the eigenvalues of its *own* closed loop (one
    Schur form with vectors, kept for the next call).

    The iterates, their gains and residuals stay in the problem's
    coordinates: only the correction's Lyapunov equation is solved in the
    Schur basis (:func:`_lyapunov_blocks`).  Iterating in that basis would
    save the two transforms per step, but ``U'AU`` and ``U'XU`` carry
    rounding errors of order ``eps ||A|| ||X||``, and on the 2-RRR, where
    ``||A|| ||X|| / ||A'X||`` is about 1e4, that put a floor near 1e-13
    under the relative residual, close to the polishing target: more
    Schur forms, not fewer.  The steps work in arrays allocated once per
    call.  The Schur forms go through :func:`_schur_near` with the
    vectors in use (over the 2-RRR replay about 5 µs cheaper per solve
    than a cold one: the QR iteration starts from a nearly triangular
    matrix).

    ``HtQ`` (``n x p``, ``p`` may be 0) gives the reference gain of
    Eqs. (51)-(52), ``G = R^{-1} B' s`` with ``s = -[(A - BK)']^{-1} HtQ``,
    for the returned ``K``.

    Returns ``(status, X, K, residual, eigenvalues, T, U, G, iterations,
    schurs)``, the eigenvalues (of ``A - B K``) complex.  ``status`` is
    ``OK``, ``NOT_STABILIZING`` (no verified stabilizing iterate),
    ``LAPACK_FAILED`` or ``NOT_FINITE`` (``A`` or ``B`` has NaN/inf:
    nothing was computed).
    """
    return _newton_care(A, B, Q, R, S, X1, T0, U0, HtQ, target, max_iter,
                        chord_gain, patience, False)


@numba.njit(cache=True)
def warm_care(A, B, Q, R, S, X0, target, max_iter, chord_gain, patience):
    """Newton from ``X0`` for the CARE: the algorithm of
    ``sdrectl.riccati._kleinman`` in one compiled call.

    Each correction solves ``Acl'D + D Acl = Res(X)`` on a real Schur form
    ``Acl = U T U'``: with the current iterate's loop a Newton--Kleinman
    step, with an older one a chord step, kept while it divides the
    residual by at least `chord_gain`.  Stops at residual ``<= target``,
    after `patience` steps without progress or after `max_iter` steps.
    The iteration is :func:`warm_care_step`'s without a previous Schur
    form (``X0``'s loop must be stable), on the numpy path's solvers:
    LAPACK's dtrsyl for the corrections and every Schur form computed
    afresh, so that ``care`` from an ``X0`` agrees with the numpy path to
    rounding.  (With the warm step's block solver and Schur forms its
    results on the 2-RRR replay move by up to 1e-9 relative: far below
    their error at the residual they stop at, but not rounding.)

    Returns ``(status, X, K, residual, eigenvalues, iterations)`` of the
    best iterate whose closed loop ``A - B K`` was verified stable (its
    eigenvalues, complex); ``status`` as for :func:`warm_care_step`.
    """
    none = np.zeros((0, 0))
    out = _newton_care(A, B, Q, R, S, X0, none, none,
                       np.zeros((A.shape[0], 0)), target, max_iter,
                       chord_gain, patience, True)
    return out[0], out[1], out[2], out[3], out[4], out[8]


@numba.njit(cache=True)
def _newton_care(A, B, Q, R, S, X1, T0, U0, HtQ, target, max_iter,
                 chord_gain, patience, lapack_steps):
    """The iteration of :func:`warm_care_step` (`lapack_steps` False) and
    of :func:`warm_care` (True: dtrsyl for the corrections, cold Schur
    forms)."""
    n = A.shape[0]
    m = B.shape[1]
    empty = np.zeros((0, 0))
    G = np.zeros((m, HtQ.shape[1]))
    none = np.zeros(n)
    if not (_all_finite(A) and _all_finite(B)):
        return NOT_FINITE, X1, B.T.copy(), np.inf, _complex(none, none), \
            empty, empty, G, 0, 0
    LU = np.empty((m, m))
    piv = np.empty(m, dtype=np.int64)
    _lu_factor(R, LU, piv)
    normQ = frobenius(Q)
    cross = np.empty((m, n))
    AtX = np.empty((n, n))
    # the current iterate (X, K, res, r) and the candidate (Xn, Kn, resn)
    X, K, res = _iterate_arrays(n, m)
    Xn, Kn, resn = _iterate_arrays(n, m)
    # the correction's workspaces; T', U' and T's block starts
    W, C, Y = np.empty((n, n)), np.empty((n, n)), np.empty((n, n))
    Tt, Ut = np.empty((n, n)), np.empty((n, n))
    starts = np.empty(n + 1, dtype=np.int64)
    M4, rhs4 = np.empty((4, 4)), np.empty(4)
    r = _gain_residual(A, B, Q, LU, piv, S, X1, normQ, X, cross, K, AtX,
                       res)
    iterations = 0
    schurs = 0
    own = False             # T, U are the Schur form of X's own loop
    vr = np.inf             # best verified iterate: vX, ... (none yet)
    vX, vK, vwr, vwi, vT, vU = X, K, none, none, empty, empty
    wr, wi = none, none
    if T0.shape[0] == n and r > target:
        T, U = T0, U0
    else:
        T, U, wr, wi, info = schur(closed_loop(A, B, K), True)
        schurs += 1
        if info != 0:
            return LAPACK_FAILED, X, K, r, _complex(wr, wi), empty, empty, \
                G, 0, schurs
        if not wr.max() < 0.0:
            return NOT_STABILIZING, X, K, r, _complex(wr, wi), empty, \
                empty, G, 0, schurs
        own = True
        vX, vK, vr, vwr, vwi, vT, vU = X.copy(), K.copy(), r, wr, wi, T, U
    nb = _schur_basis(T, U, starts, Tt, Ut)
    stalled = 0
    while r > target and iterations < max_iter and stalled < patience:
        # Xn = X - D with Acl'D + D Acl = Res(X) on Acl = U T U'
        if lapack_steps:
            # U' (res U), dtrsyl, U (Y U'): the operations that keep care's
            # compiled Newton equal to the numpy path's to rounding;
            # dtrsyl's info = 1 (a perturbed solve) is not a failure
            _mm_into(res, U, W)
            _mm_into(Ut, W, C)
            Yl, info = lyapunov_on_schur(T, C)
            if info < 0:
                break
            _mm_into(Yl, Ut, W)
            _mm_into(U, W, Xn)
        else:
            _mm_into(Ut, res, W)
            _mm_into(W, U, C)
            if _lyapunov_blocks(T, Tt, C, starts, nb, Y, M4, rhs4) != 0:
                break
            _mm_into(U, Y, W)
            _mm_into(W, Ut, Xn)
        for i in range(n):
            for j in range(n):
                Xn[i, j] = X[i, j] - Xn[i, j]
        rn = _gain_residual(A, B, Q, LU, piv, S, Xn, normQ, Xn, cross, Kn,
                            AtX, resn)
        iterations += 1
        if not own and not rn * chord_gain <= r:
            # the chord stopped paying: keep its step if it helped, then
            # Newton steps on the iterate's own Schur form
            if rn < r:
                X, Xn = Xn, X
                K, Kn = Kn, K
                res, resn = resn, res
                r = rn
            T, U, wr, wi, info = _schur_near(closed_loop(A, B, K),
                                             empty if lapack_steps else U)
            schurs += 1
            own = True
            if info != 0 or not wr.max() < 0.0:
                break
            if r < vr:
                vX, vK, vr, vwr, vwi, vT, vU = X.copy(), K.copy(), r, wr, \
                    wi, T, U
            nb = _schur_basis(T, U, starts, Tt, Ut)
            continue
        if not np.isfinite(rn):
            break
        stalled = stalled + 1 if rn >= r else 0
        X, Xn = Xn, X
        K, Kn = Kn, K
        res, resn = resn, res
        r = rn
        own = False
    if not own and r < vr:
        T, U, wr, wi, info = _schur_near(closed_loop(A, B, K),
                                         empty if lapack_steps else U)
        schurs += 1
        if info == 0 and wr.max() < 0.0:
            vX, vK, vr, vwr, vwi, vT, vU = X, K, r, wr, wi, T, U
    if not vr < np.inf:
        return NOT_STABILIZING, X, K, r, _complex(wr, wi), empty, empty, \
            G, iterations, schurs
    if HtQ.shape[1]:
        if not _reference_gain(B, LU, piv, vT, vU, HtQ, G):
            s = solve_small(closed_loop(A, B, vK).T.copy(), HtQ)
            G = -solve_small(R, mm(B.T.copy(), s))
    return OK, vX, vK, vr, _complex(vwr, vwi), vT, vU, G, iterations, \
        schurs


def precompile():
    """Compile (or load from numba's cache) :func:`warm_care_step` and
    :func:`warm_care` now, e.g. in a parent process before it starts
    workers (see :func:`sdrectl.plants._rrr2_numba.precompile`)."""
    A = np.array([[0.0, 1.0], [0.0, 0.0]])
    B = np.array([[0.0], [1.0]])
    X = np.array([[1.8, 1.0], [1.0, 1.8]])
    warm_care(A, B, np.eye(2), np.eye(1), np.zeros((2, 1)), X, 1e-12, 50,
              100.0, 3)
    none = np.zeros((0, 0))
    warm_care_step(A, B, np.eye(2), np.eye(1), np.zeros((2, 1)), X,
                   none, none, np.zeros((2, 1)), 1e-12, 50, 100.0, 3)
