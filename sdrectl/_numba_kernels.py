"""Small numba kernels shared by the compiled fast paths (private).

Plain loops on small dense matrices: numba's ``@`` and ``np.linalg`` go
through BLAS/LAPACK glue that costs seconds of compile time per signature
and, at n <= 24, no speed.  Importing this module compiles nothing
(``cache=True``: the first call compiles or loads numba's cache).
"""

import math

import numpy as np
import numba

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


@numba.njit(cache=True)
def to_schur(U, M):
    """``U' M U``."""
    return mm(U.T.copy(), mm(M, U))


@numba.njit(cache=True)
def correct(X, U, Y, factor):
    """``X + factor * U Y U'``."""
    return X + mm(U, mm(Y, U.T.copy())) * factor
