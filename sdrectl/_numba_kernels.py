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
def care_gain_and_residual(A, B, Q, R, S, X):
    """Continuous-time ``(X_sym, K, relative residual, residual matrix)``;
    the formulas of ``sdrectl._linalg._gain_and_residual``."""
    Xs = 0.5 * (X + X.T)
    cross = mm(B.T.copy(), Xs) + S.T                # B'X + S'
    K = solve_small(R, cross)
    AtX = mm(A.T.copy(), Xs)
    coupling = mm(cross.T.copy(), K)
    res = AtX + AtX.T - coupling + Q
    scale = frobenius(Q) + 2.0 * frobenius(AtX) + frobenius(coupling)
    absolute = frobenius(res)
    residual = absolute / scale if scale > 0 else absolute
    return Xs, K, residual, res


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
    nb = 0
    k = 0
    while k < n:
        starts[nb] = k
        nb += 1
        k += 2 if (k + 1 < n and T[k + 1, k] != 0.0) else 1
    starts[nb] = n
    Tt = T.T.copy()
    Y = np.zeros((n, n))
    M = np.zeros((4, 4))
    rhs = np.zeros(4)
    for bi in range(nb):
        ri, pi = starts[bi], starts[bi + 1] - starts[bi]
        for bj in range(bi, nb):
            rj, pj = starts[bj], starts[bj + 1] - starts[bj]
            # rhs = C_ij - sum_{k<ri} T[k, i] Y[k, j] - sum_{l<rj} Y[i, l] T[l, j]
            # as contiguous rows: Y[k, j] = Y[j, k] is already mirrored
            for b in range(pj):
                for a in range(pi):
                    acc = C[ri + a, rj + b]
                    t_row = Tt[ri + a]
                    y_row = Y[rj + b]
                    for kk in range(ri):
                        acc -= t_row[kk] * y_row[kk]
                    t_row = Tt[rj + b]
                    y_row = Y[ri + a]
                    for ll in range(rj):
                        acc -= y_row[ll] * t_row[ll]
                    rhs[a + pi * b] = acc
            size = pi * pj
            if size == 1:
                d = T[ri, ri] + T[rj, rj]
                if d == 0.0:
                    return Y, 1
                Y[ri, rj] = Y[rj, ri] = rhs[0] / d
                continue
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
                return Y, 1
            for b in range(pj):
                for a in range(pi):
                    Y[ri + a, rj + b] = Y[rj + b, ri + a] = rhs[a + pi * b]
    return Y, 0


OK, NOT_STABILIZING, LAPACK_FAILED = range(3)


@numba.njit(cache=True)
def warm_care(A, B, Q, R, S, X0, target, max_iter, chord_gain, patience):
    """Newton from ``X0`` for the CARE: the algorithm of
    ``sdrectl.riccati._kleinman`` in one compiled call.

    Returns ``(status, X, K, residual, wr, wi, iterations)`` of the best
    iterate whose closed loop ``A - B K`` was verified stable (eigenvalues
    ``wr + i wi``).
    """
    X, K, r, res = care_gain_and_residual(A, B, Q, R, S, X0)
    T, U, wr, wi, info = schur(closed_loop(A, B, K), r > target)
    if info != 0:
        return LAPACK_FAILED, X, K, r, wr, wi, 0
    if wr.max() >= 0.0:
        return NOT_STABILIZING, X, K, r, wr, wi, 0
    vX, vK, vr, vwr, vwi = X, K, r, wr, wi
    current_verified = True
    iterations = 0
    stalled = 0
    fresh = True
    while r > target and iterations < max_iter and stalled < patience:
        Y, info = lyapunov_on_schur(T, mm(U.T.copy(), mm(res, U)))
        if info < 0:
            break
        Xn, Kn, rn, resn = care_gain_and_residual(
            A, B, Q, R, S, X - mm(U, mm(Y, U.T.copy())))
        iterations += 1
        if not fresh and not rn * chord_gain <= r:
            if rn < r:
                X, K, r, res = Xn, Kn, rn, resn
                current_verified = False
            T, U, wr, wi, info = schur(closed_loop(A, B, K), True)
            if info != 0 or wr.max() >= 0.0:
                break
            if not current_verified and r < vr:
                vX, vK, vr, vwr, vwi = X, K, r, wr, wi
            current_verified = True
            fresh = True
            continue
        if not np.isfinite(rn):
            break
        stalled = stalled + 1 if rn >= r else 0
        X, K, r, res = Xn, Kn, rn, resn
        current_verified = False
        fresh = False
    if not current_verified and r < vr:
        _, _, wr, wi, info = schur(closed_loop(A, B, K), False)
        if info == 0 and wr.max() < 0.0:
            vX, vK, vr, vwr, vwi = X, K, r, wr, wi
    return OK, vX, vK, vr, vwr, vwi, iterations


NOT_FINITE = 3


@numba.njit(cache=True)
def _all_finite(a):
    for i in range(a.shape[0]):
        for j in range(a.shape[1]):
            if not np.isfinite(a[i, j]):
                return False
    return True


@numba.njit(cache=True)
def _chord_correction(X, res, T, U):
    """``X + D`` with ``Acl'D + D Acl = -res`` on ``Acl = U T U'``, or
    ``(X, info < 0)`` if dtrsyl refuses."""
    Y, info = lyapunov_quasi_triangular(T, mm(U.T.copy(), mm(res, U)))
    if info != 0:
        return X, info
    return X - mm(U, mm(Y, U.T.copy())), info


@numba.njit(cache=True)
def _schur_near(M, U0):
    """Real Schur form of ``M`` through ``U0' M U0`` when ``U0`` (``n x n``)
    nearly triangularizes it (the previous closed loop's Schur vectors):
    dgees then needs fewer QR sweeps.  Same result as ``schur(M, True)``
    to rounding: ``(T, U0 V, wr, wi, info)``."""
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
def warm_care_step(A, B, Q, R, S, X1, T0, U0, HtQ, target, max_iter,
                   chord_gain, patience):
    """One warm-started step of a sequence of nearby CAREs, gains included.

    The start is the previous solution ``X1``.  If ``T0, U0`` (``n x n``;
    ``0 x 0`` for none) is the real Schur form of the previous problem's
    closed loop, the first corrections are chord steps on it: no ``dgees``
    until a chord step divides the residual by less than `chord_gain`.
    From then on it is :func:`warm_care`'s algorithm.  Whatever the path,
    the iterate returned is verified by the eigenvalues of its *own*
    closed loop (one ``dgees`` with vectors, kept for the next call), and
    the start itself need not stabilize.

    ``HtQ`` (``n x p``, ``p`` may be 0) gives the reference gain of
    Eqs. (51)-(52), ``G = R^{-1} B' s`` with ``s = -[(A - BK)']^{-1} HtQ``,
    for the returned ``K``.

    Returns ``(status, X, K, residual, eigenvalues, T, U, G, iterations,
    schurs)``, the eigenvalues (of ``A - B K``) complex.  ``status`` is
    ``OK``, ``NOT_STABILIZING`` (no verified stabilizing iterate),
    ``LAPACK_FAILED`` or ``NOT_FINITE`` (``A`` or ``B`` has NaN/inf:
    nothing was computed).
    """
    n = A.shape[0]
    empty = np.zeros((0, 0))
    G = np.zeros((B.shape[1], HtQ.shape[1]))
    none = np.zeros(n)
    if not (_all_finite(A) and _all_finite(B)):
        return NOT_FINITE, X1, B.T.copy(), np.inf, _complex(none, none), \
            empty, empty, G, 0, 0
    X, K, r, res = care_gain_and_residual(A, B, Q, R, S, X1)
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
        if wr.max() >= 0.0:
            return NOT_STABILIZING, X, K, r, _complex(wr, wi), empty, \
                empty, G, 0, schurs
        own = True
        vX, vK, vr, vwr, vwi, vT, vU = X, K, r, wr, wi, T, U
    stalled = 0
    while r > target and iterations < max_iter and stalled < patience:
        Xc, info = _chord_correction(X, res, T, U)
        if info != 0:
            break
        Xn, Kn, rn, resn = care_gain_and_residual(A, B, Q, R, S, Xc)
        iterations += 1
        if not own and not rn * chord_gain <= r:
            # the chord stopped paying: keep its step if it helped, then
            # Newton steps on the iterate's own Schur form
            if rn < r:
                X, K, r, res = Xn, Kn, rn, resn
            T, U, wr, wi, info = _schur_near(closed_loop(A, B, K), U0)
            schurs += 1
            if info != 0 or not wr.max() < 0.0:
                break
            if r < vr:
                vX, vK, vr, vwr, vwi, vT, vU = X, K, r, wr, wi, T, U
            own = True
            continue
        if not np.isfinite(rn):
            break
        stalled = stalled + 1 if rn >= r else 0
        X, K, r, res = Xn, Kn, rn, resn
        own = False
    if not own and r < vr:
        T, U, wr, wi, info = _schur_near(closed_loop(A, B, K), U0)
        schurs += 1
        if info == 0 and wr.max() < 0.0:
            vX, vK, vr, vwr, vwi, vT, vU = X, K, r, wr, wi, T, U
    if not vr < np.inf:
        return NOT_STABILIZING, X, K, r, _complex(wr, wi), empty, empty, \
            G, iterations, schurs
    if HtQ.shape[1]:
        s = solve_small(closed_loop(A, B, vK).T.copy(), HtQ)
        G = -solve_small(R, mm(B.T.copy(), s))
    return OK, vX, vK, vr, _complex(vwr, vwi), vT, vU, G, iterations, \
        schurs


def precompile():
    """Compile (or load from numba's cache) :func:`warm_care` now, e.g. in
    a parent process before it starts workers (see
    :func:`sdrectl.plants._rrr2_numba.precompile`)."""
    A = np.array([[0.0, 1.0], [0.0, 0.0]])
    B = np.array([[0.0], [1.0]])
    X = np.array([[1.8, 1.0], [1.0, 1.8]])
    warm_care(A, B, np.eye(2), np.eye(1), np.zeros((2, 1)), X, 1e-12, 50,
              100.0, 3)
    none = np.zeros((0, 0))
    warm_care_step(A, B, np.eye(2), np.eye(1), np.zeros((2, 1)), X,
                   none, none, np.zeros((2, 1)), 1e-12, 50, 100.0, 3)
