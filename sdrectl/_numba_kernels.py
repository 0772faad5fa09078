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
def schur(A, want_vectors):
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


def precompile():
    """Compile (or load from numba's cache) :func:`warm_care` now, e.g. in
    a parent process before it starts workers (see
    :func:`sdrectl.plants._rrr2_numba.precompile`)."""
    A = np.array([[0.0, 1.0], [0.0, 0.0]])
    B = np.array([[0.0], [1.0]])
    X = np.array([[1.8, 1.0], [1.0, 1.8]])
    warm_care(A, B, np.eye(2), np.eye(1), np.zeros((2, 1)), X, 1e-12, 50,
              100.0, 3)
