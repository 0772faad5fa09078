"""Shared numerical helpers of the Riccati solvers and the diagnostics.

Both :mod:`sdrectl.riccati` and :mod:`sdrectl.diagnostics` import from here,
and this module imports neither, so the two never import each other in a
circle.  Everything here is private to sdrectl.
"""

import importlib.util
import os
from dataclasses import dataclass

import numpy as np

from .exceptions import SDREArgumentError, SDREDimensionError

try:
    import slycot
except ImportError:  # pragma: no cover - exercised only without slycot
    slycot = None

#: numba is installed (found, not imported: importing it costs ~0.5 s, so
#: the compiled kernels import it only when they are first used).
HAVE_NUMBA = importlib.util.find_spec("numba") is not None

#: Default of the compiled fast paths (the 2-RRR's SDC, the warm Riccati
#: solve): on if numba is installed, unless the environment variable
#: ``SDRECTL_COMPILED=0`` turns them off (to skip the one-time compilation).
COMPILED_DEFAULT = HAVE_NUMBA and os.environ.get("SDRECTL_COMPILED") != "0"


@dataclass(frozen=True)
class _Problem:
    A: np.ndarray
    B: np.ndarray
    Q: np.ndarray
    R: np.ndarray
    S: np.ndarray
    discrete: bool

    @property
    def kind(self):
        return "discrete" if self.discrete else "continuous"


@dataclass(frozen=True)
class _Candidate:
    X: np.ndarray
    K: np.ndarray
    residual: float


def _as_real_matrix(value, name):
    if (type(value) is np.ndarray and value.dtype == np.float64
            and value.ndim == 2):
        # Fast path for the common case (called on every SDRE time step).
        if not np.isfinite(value).all():
            raise SDREArgumentError(f"{name} contains NaN or inf entries")
        return value.copy()
    try:
        array = np.asarray(value)
    except Exception as exc:  # e.g. ragged nested lists
        raise SDREArgumentError(
            f"{name} must be a real 2-D array; received {type(value).__name__}: {exc}"
        ) from None
    if array.dtype == object or not (
            np.issubdtype(array.dtype, np.number) or array.dtype == bool):
        raise SDREArgumentError(
            f"{name} must be a real numeric array; received dtype {array.dtype}")
    if np.iscomplexobj(array):
        raise SDREArgumentError(f"{name} must be real; received complex values")
    if array.ndim == 0:
        array = array.reshape(1, 1)
    if array.ndim != 2:
        raise SDREDimensionError(
            f"{name} must be a 2-D array; received {array.ndim}-D array with "
            f"shape {array.shape}")
    array = np.array(array, dtype=float)
    if not np.isfinite(array).all():
        raise SDREArgumentError(f"{name} contains NaN or inf entries")
    return array


def _gain_and_residual(problem, X, with_matrix=False):
    """Symmetrise ``X``; return it with its gain and relative residual
    (and, if `with_matrix`, the residual matrix as well)."""
    A, B, Q, R, S = problem.A, problem.B, problem.Q, problem.R, problem.S
    X = 0.5 * (X + X.T)
    if problem.discrete:
        BtX = B.T @ X
        cross = BtX @ A + S.T                       # B'XA + S'
        K = np.linalg.solve(R + BtX @ B, cross)
        AtXA = A.T @ X @ A
        coupling = cross.T @ K
        res = AtXA - X - coupling + Q
        scale = (np.linalg.norm(Q) + np.linalg.norm(X)
                 + np.linalg.norm(AtXA) + np.linalg.norm(coupling))
    else:
        cross = B.T @ X + S.T                       # B'X + S'
        K = np.linalg.solve(R, cross)
        AtX = A.T @ X
        coupling = cross.T @ K
        res = AtX + AtX.T - coupling + Q
        scale = (np.linalg.norm(Q) + 2.0 * np.linalg.norm(AtX)
                 + np.linalg.norm(coupling))
    absolute = np.linalg.norm(res)
    residual = absolute / scale if scale > 0 else absolute
    candidate = _Candidate(X, K, float(residual))
    return (candidate, res) if with_matrix else candidate


def _closed_loop_eigenvalues(problem, K):
    return np.linalg.eigvals(problem.A - problem.B @ K)


#: Relative step of :func:`central_jacobian`: balances the truncation error
#: (h^2) and the rounding error (eps / h) of a central difference.
CENTRAL_STEP = np.finfo(float).eps ** (1.0 / 3.0)


def central_jacobian(fun, x):
    """Central-difference Jacobian of ``fun`` at ``x`` (``2 n`` calls).

    The step of column ``j`` is ``CENTRAL_STEP * max(1, |x_j|)``, and the
    difference is divided by the step actually taken (``up - down`` as
    represented), not by ``2 h``.

    Examples
    --------
    >>> import numpy as np
    >>> from sdrectl._linalg import central_jacobian
    >>> J = central_jacobian(lambda z: np.array([z[0] * z[1], z[1] ** 2]),
    ...                      np.array([2.0, 3.0]))
    >>> bool(np.allclose(J, [[3.0, 2.0], [0.0, 6.0]], atol=1e-8))
    True
    """
    columns = []
    for j in range(x.size):
        h = CENTRAL_STEP * max(1.0, abs(x[j]))
        up, down = x.copy(), x.copy()
        up[j] += h
        down[j] -= h
        columns.append((np.asarray(fun(up), dtype=float)
                        - np.asarray(fun(down), dtype=float))
                       / (up[j] - down[j]))
    return np.column_stack(columns)

