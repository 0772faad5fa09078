"""Verified algebraic Riccati equation solvers.

:func:`care` and :func:`dare` return the stabilizing solution of the
continuous- and discrete-time algebraic Riccati equations together with the
optimal gain, the closed-loop eigenvalues and a relative residual.  Every
returned solution has been checked: its relative residual is at most ``rtol``
and the closed loop ``A - B K`` is asymptotically stable.  Anything else
raises :class:`~sdrectl.exceptions.RiccatiError`.

Equations
---------
Continuous time (``care``)::

    A'X + XA - (XB + S) R^{-1} (B'X + S') + Q = 0,     K = R^{-1} (B'X + S')

Discrete time (``dare``)::

    A'XA - X - (A'XB + S) (R + B'XB)^{-1} (B'XA + S') + Q = 0,
    K = (R + B'XB)^{-1} (B'XA + S')

Relative residual
-----------------
The reported ``residual`` is ``||Res(X)||_F / scale`` where ``scale`` is the
sum of the Frobenius norms of the terms of the equation evaluated at the
returned ``X``:

* continuous: ``||Q|| + 2 ||A'X|| + ||(XB + S) K||``
* discrete: ``||Q|| + ||X|| + ||A'XA|| + ||(A'XB + S) K||``

It is therefore invariant under a common scaling of ``Q``, ``R`` and ``S``
and measures how far the computed terms fail to cancel, relative to their
size.  If every term is zero (``X = 0``) the absolute residual is reported.

Solver strategy (``method``)
----------------------------
``'auto'``
    If ``X0`` is given, Newton--Kleinman (continuous) / Hewer (discrete)
    iterations warm-started from ``X0`` are tried first; a warm start that is
    not stabilizing, or that does not converge, is abandoned and the reason
    recorded in ``attempts``.  Then SLICOT through slycot: in continuous
    time without cross weight and with ``cond(R) <=``
    :data:`R_COND_SB02MD`, ``SB02MD`` (Schur method on the Hamiltonian
    matrix, with ``G = B R^{-1} B'``, as ``control.care`` does); otherwise
    ``SB02OD`` (generalized Schur method on the extended pencil, which does
    not invert ``R`` and so copes with an ill-conditioned ``R``).  On the
    2-RRR's replayed run SB02OD failed ("roundoff changed complex
    eigenvalues") on 21 of 1001 states, SB02MD on none.  If slycot is
    missing, raises, or its residual exceeds ``rtol``,
    SciPy's ``solve_continuous_are`` / ``solve_discrete_are`` is tried.  If
    the residual is still above ``rtol``, the best stabilizing candidate is
    refined by Newton iterations.  ``RiccatiSolution.method`` names the path
    that produced the answer, e.g. ``'slicot'``, ``'scipy+newton'`` or
    ``'newton'``; ``RiccatiSolution.attempts`` records why earlier solvers
    were abandoned.
``'slicot'``, ``'scipy'``
    Use only that solver (the result is still verified).
``'newton'``
    Newton iterations from ``X0`` only (``X0=None`` means the zero matrix,
    which is stabilizing only if ``A`` itself is stable).  A non-stabilizing
    ``X0`` raises ``RiccatiError(cause='not_stabilizing')``.

In continuous time each Newton--Kleinman step solves its Lyapunov equation
on the real Schur form of the closed loop (LAPACK ``dgees``, then
``dtrsyl``); the same Schur form gives the eigenvalues that verify the
iterate, so a warm start one step from the answer costs two Schur forms
and one triangular Sylvester solve.  :class:`WarmRiccati` (what an SDRE
controller uses by default with numba) goes further: it keeps the Schur
form of the previous problem's verified closed loop and starts with chord
steps on it, so that a solve typically computes one Schur form, the one
that verifies its answer.  In discrete time Hewer's iteration solves a
Stein equation with SLICOT ``SB03MD``.

The iterations stop as soon as the residual is at most ``rtol`` (so a warm
start that already satisfies the tolerance is returned after 0 iterations),
when the residual has not improved for three consecutive iterations, or after
:data:`NEWTON_MAX_ITER` iterations.

All routines are deterministic: identical inputs give bit-identical outputs
(for a fixed BLAS/LAPACK build and thread count).  With ``X0`` the input
includes ``X0``: a warm-started answer depends on it at rounding level
(see :class:`WarmRiccati`).

``validated=True`` skips the symmetry and definiteness checks of ``Q`` and
``R`` for weights that were validated once (:func:`validate_weights`).
"""

import math
import threading
from dataclasses import dataclass, field
from typing import Optional

import numpy as np
import scipy.linalg

from . import config
from ._typing import ArrayLike, FloatArray
from ._linalg import (COMPILED_DEFAULT, HAVE_NUMBA, _as_real_matrix, _Candidate,
                      _closed_loop_eigenvalues, _gain_and_residual, _Problem,
                      slycot)
from .diagnostics import (_exponent, _safe_frobenius,
                          pbh_observability_margins, stabilizability,
                          symmetric_sqrt)
from .exceptions import RiccatiError, SDREArgumentError, SDREDimensionError

__all__ = ["RiccatiSolution", "care", "dare", "validate_weights",
           "riccati_residual", "WarmRiccati", "HAVE_SLYCOT", "SYMMETRY_RTOL",
           "NEWTON_MAX_ITER", "R_COND_SB02MD"]

#: True if slycot (SLICOT) could be imported.
HAVE_SLYCOT: bool = slycot is not None

#: Relative tolerance for symmetry (``||Q - Q'||_F <= SYMMETRY_RTOL ||Q||_F``)
#: and for semidefiniteness (``min eig(Q) >= -SYMMETRY_RTOL * max |eig(Q)|``).
SYMMETRY_RTOL = 1e-10

#: Maximum number of Newton--Kleinman / Hewer iterations.
NEWTON_MAX_ITER = 50

#: Largest 2-norm condition number of ``R`` for which the continuous-time
#: SLICOT path uses SB02MD (which needs ``R^{-1}``); above it, SB02OD.
R_COND_SB02MD = 1e6

#: Run the continuous-time warm-started Newton iteration as one numba
#: kernel (:mod:`sdrectl._numba_kernels`, with the Schur port of
#: :mod:`sdrectl._small_linalg`).  Default: if numba is installed.  The
#: first use on a machine compiles it (about 55 s of CPU on the project's
#: machine, ``sdrectl._numba_kernels.precompile()``), later processes load
#: numba's cache (about 0.4 s).  Results agree with the numpy path to
#: rounding, not bit for bit.  Set to False (or ``SDRECTL_COMPILED=0``) for
#: the numpy path.
COMPILED = COMPILED_DEFAULT

_NEWTON_PATIENCE = 3
_METHODS = ("auto", "slicot", "scipy", "newton")
_EPS = np.finfo(float).eps


@dataclass(frozen=True, eq=False)
class RiccatiSolution:
    """Verified stabilizing solution of an algebraic Riccati equation.

    Attributes
    ----------
    X : ndarray, shape (n, n)
        Stabilizing solution, symmetrised as ``(X + X') / 2``.
    K : ndarray, shape (m, n)
        Optimal gain (``u = -K x``), computed from the returned ``X``.
    residual : float
        Relative residual of the returned ``X`` (see module documentation).
    eigenvalues : ndarray, shape (n,)
        Eigenvalues of ``A - B K``.
    method : str
        Solver path that produced ``X``: ``'slicot'``, ``'scipy'``,
        ``'newton'``, ``'slicot+newton'`` or ``'scipy+newton'``.
    iterations : int
        Number of Newton iterations performed (0 if none).
    attempts : tuple of str
        One line per solver that was tried and abandoned before ``method``
        succeeded, with the reason.
    """

    X: np.ndarray
    K: np.ndarray
    residual: float
    eigenvalues: np.ndarray
    method: str
    iterations: int
    attempts: tuple[str, ...] = field(default=())


class _SolverFailed(Exception):
    """Internal: a solver raised or produced unusable output."""


def _one_line(exc):
    return " ".join(str(exc).split())


# ---------------------------------------------------------------- validation

def _check_shape(array, expected, name, meaning):
    if array.shape != expected:
        raise SDREDimensionError(
            f"{name} must be {expected[0]}x{expected[1]} ({meaning}), "
            f"received shape {array.shape}")


def _check_symmetric(M, name):
    asymmetry = np.linalg.norm(M - M.T)
    size = np.linalg.norm(M)
    if asymmetry > SYMMETRY_RTOL * size:
        raise SDREArgumentError(
            f"{name} must be symmetric: ||{name} - {name}'||_F / ||{name}||_F "
            f"= {asymmetry / size:.3g} exceeds {SYMMETRY_RTOL:g}")
    return 0.5 * (M + M.T)


def _check_positive_semidefinite(M, name):
    eigenvalues = np.linalg.eigvalsh(M)
    scale = np.max(np.abs(eigenvalues)) if eigenvalues.size else 0.0
    if eigenvalues[0] < -SYMMETRY_RTOL * scale:
        raise SDREArgumentError(
            f"{name} must be positive semidefinite: smallest eigenvalue "
            f"{eigenvalues[0]:.6g} < -{SYMMETRY_RTOL:g} * {scale:.6g}")


def _check_positive_definite(M, name):
    eigenvalues = np.linalg.eigvalsh(M)
    floor = M.shape[0] * _EPS * eigenvalues[-1]
    if not eigenvalues[0] > floor:
        need = (f"need smallest > {M.shape[0]}*eps*largest"
                if eigenvalues[-1] > 0 else "no eigenvalue is positive")
        raise SDREArgumentError(
            f"{name} must be positive definite: smallest eigenvalue "
            f"{eigenvalues[0]:.6g}, largest {eigenvalues[-1]:.6g} ({need})")


def validate_weights(Q: ArrayLike, R: ArrayLike, n: int, m: int, *,
                     names: tuple[str, str] = ("Q", "R")
                     ) -> tuple[FloatArray, FloatArray]:
    """Check LQ weights and return them as symmetric float arrays.

    Parameters
    ----------
    Q : array_like, shape (n, n)
        State weight; must be symmetric positive semidefinite.
    R : array_like, shape (m, m)
        Input weight; must be symmetric positive definite.  A scalar is
        accepted when ``m == 1``.
    n, m : int
        Number of states and inputs.
    names : tuple of str, optional
        Names used in error messages.

    Returns
    -------
    Q, R : ndarray
        Float copies, exactly symmetrised.

    Raises
    ------
    SDREDimensionError
        A weight has the wrong shape.
    SDREArgumentError
        A weight is not finite, not symmetric, ``Q`` is indefinite or ``R``
        is not (numerically) positive definite.

    Notes
    -----
    Symmetry is tested as ``||Q - Q'||_F <= 1e-10 ||Q||_F``, semidefiniteness
    as ``min eig(Q) >= -1e-10 max |eig(Q)|`` (see :data:`SYMMETRY_RTOL`).
    ``R`` is positive definite if ``min eig(R) > m * eps * max eig(R)``,
    i.e. it is not singular to working precision.

    Examples
    --------
    >>> from sdrectl.riccati import validate_weights
    >>> Q, R = validate_weights([[1, 0], [0, 2]], 0.5, 2, 1)
    >>> R
    array([[0.5]])
    """
    q_name, r_name = names
    Q = _as_real_matrix(Q, q_name)
    R = _as_real_matrix(R, r_name)
    _check_shape(Q, (n, n), q_name, "n x n state weight")
    _check_shape(R, (m, m), r_name, "m x m input weight")
    Q = _check_symmetric(Q, q_name)
    R = _check_symmetric(R, r_name)
    _check_positive_semidefinite(Q, q_name)
    _check_positive_definite(R, r_name)
    return Q, R


def _validate_problem(A, B, Q, R, S, discrete, validated=False):
    A = _as_real_matrix(A, "A")
    if A.shape[0] != A.shape[1] or A.shape[0] == 0:
        raise SDREDimensionError(
            f"A must be square n x n with n >= 1; received shape {A.shape}")
    n = A.shape[0]
    B = _as_real_matrix(B, "B")
    if B.shape[0] != n or B.shape[1] == 0:
        raise SDREDimensionError(
            f"B must be {n} x m with m >= 1 (rows = number of states of A), "
            f"received shape {B.shape}")
    m = B.shape[1]
    if validated:
        # the caller vouches for symmetry and definiteness (the output of
        # validate_weights): check only what a wrong caller would break
        Q = _as_real_matrix(Q, "Q")
        R = _as_real_matrix(R, "R")
        _check_shape(Q, (n, n), "Q", "n x n state weight")
        _check_shape(R, (m, m), "R", "m x m input weight")
    else:
        Q, R = validate_weights(Q, R, n, m)
    if S is None:
        S = np.zeros((n, m))
    else:
        S = _as_real_matrix(S, "S")
        _check_shape(S, (n, m), "S", "n x m cross weight")
    return _Problem(A, B, Q, R, S, discrete)


def _validate_options(method, rtol, X0, n):
    if method not in _METHODS:
        raise SDREArgumentError(
            f"method must be one of {_METHODS}; received {method!r}")
    if not (isinstance(rtol, (int, float, np.floating, np.integer))
            and np.isfinite(rtol) and rtol > 0):
        raise SDREArgumentError(f"rtol must be a positive finite number; "
                                f"received {rtol!r}")
    if X0 is None:
        return None
    X0 = _as_real_matrix(X0, "X0")
    _check_shape(X0, (n, n), "X0", "n x n initial solution")
    return 0.5 * (X0 + X0.T)


# ------------------------------------------------------ residual & stability

def riccati_residual(A: ArrayLike, B: ArrayLike, Q: ArrayLike, R: ArrayLike,
                     X: ArrayLike, *, S: Optional[ArrayLike] = None,
                     discrete: bool = False) -> float:
    """Relative residual of a candidate Riccati solution.

    Parameters
    ----------
    A, B, Q, R : array_like
        Problem data (validated as in :func:`care`).
    X : array_like, shape (n, n)
        Candidate solution (symmetrised before evaluation).
    S : array_like, shape (n, m), optional
        Cross weight.
    discrete : bool, optional
        Evaluate the discrete-time equation instead of the continuous one.

    Returns
    -------
    float
        ``||Res(X)||_F / scale`` as defined in the module documentation.

    Examples
    --------
    >>> import numpy as np
    >>> from sdrectl.riccati import riccati_residual
    >>> X = np.array([[np.sqrt(3), 1], [1, np.sqrt(3)]])
    >>> riccati_residual([[0, 1], [0, 0]], [[0], [1]], np.eye(2), 1, X) < 1e-15
    True
    """
    problem = _validate_problem(A, B, Q, R, S, discrete)
    X = _as_real_matrix(X, "X")
    _check_shape(X, problem.Q.shape, "X", "n x n solution")
    return _gain_and_residual(problem, X).residual


def _stability_figure(eigenvalues, discrete):
    """Spectral abscissa (continuous) or spectral radius (discrete)."""
    if discrete:
        return float(np.max(np.abs(eigenvalues)))
    return float(np.max(eigenvalues.real))


def _is_stable(eigenvalues, discrete):
    figure = _stability_figure(eigenvalues, discrete)
    return figure < 1.0 if discrete else figure < 0.0


def _stability_text(eigenvalues, discrete):
    figure = _stability_figure(eigenvalues, discrete)
    if discrete:
        return f"max |eig(A - B K)| = {figure:.6g} (need < 1)"
    return f"max Re eig(A - B K) = {figure:.6g} (need < 0)"


# ------------------------------------------------------------ direct solvers

def _uses_sb02md(problem):
    """SB02MD (Hamiltonian Schur method on ``G = B R^{-1} B'``) where it is
    as accurate as SB02OD and about twice as fast: continuous time, no cross
    weight, ``R`` well conditioned (the choice ``control.care`` makes)."""
    return (not problem.discrete and not problem.S.any()
            and np.linalg.cond(problem.R) <= R_COND_SB02MD)


def _solve_slicot(problem):
    if slycot is None:
        raise _SolverFailed("slycot is not installed")
    n, m = problem.B.shape
    if _uses_sb02md(problem):
        G = problem.B @ np.linalg.solve(problem.R, problem.B.T)
        try:
            # sb02md overwrites A and Q when they are already in Fortran
            # order (any 1x1 matrix is): pass copies
            return slycot.sb02md(n, np.asfortranarray(problem.A).copy("F"),
                                 0.5 * (G + G.T),
                                 problem.Q.copy("F"), "C", scal="G")[0]
        except Exception as exc:
            raise _SolverFailed(f"SLICOT sb02md failed: {_one_line(exc)}") \
                from None
    dico = "D" if problem.discrete else "C"
    L = problem.S if problem.S.any() else None
    try:
        X = slycot.sb02od(n, m, problem.A, problem.B, problem.Q, problem.R,
                          dico, L=L)[0]
    except Exception as exc:
        raise _SolverFailed(f"SLICOT sb02od failed: {_one_line(exc)}") \
            from None
    return X


def _solve_scipy(problem):
    solve = (scipy.linalg.solve_discrete_are if problem.discrete
             else scipy.linalg.solve_continuous_are)
    try:
        return solve(problem.A, problem.B, problem.Q, problem.R, s=problem.S)
    except Exception as exc:
        name = solve.__name__
        raise _SolverFailed(f"scipy {name} failed: {_one_line(exc)}") \
            from None


_DIRECT_SOLVERS = {"slicot": _solve_slicot, "scipy": _solve_scipy}


# ---------------------------------------------------------- Newton iteration

def _solve_lyapunov(Acl, W, discrete):
    """Solve ``Acl'X + X Acl + W = 0`` or ``Acl'X Acl - X + W = 0``."""
    if slycot is not None:
        dico = "D" if discrete else "C"
        try:
            _, _, X, scale, *_ = slycot.sb03md57(Acl, C=-W, dico=dico)
        except Exception as exc:
            raise _SolverFailed(f"SLICOT sb03md failed: {_one_line(exc)}") \
                from None
        return X / scale
    if discrete:
        return scipy.linalg.solve_discrete_lyapunov(Acl.T, W)
    return scipy.linalg.solve_continuous_lyapunov(Acl.T, -W)


def _newton_step(problem, candidate):
    A, B, Q, R, S = problem.A, problem.B, problem.Q, problem.R, problem.S
    K = candidate.K
    # Cost of u = -Kx: x'(Q - S K - K'S' + K'R K)x.
    SK = S @ K
    W = Q - SK - SK.T + K.T @ R @ K
    X = _solve_lyapunov(A - B @ K, 0.5 * (W + W.T), problem.discrete)
    return _gain_and_residual(problem, X)


def _schur(Acl, want_vectors=True):
    """Real Schur form ``Acl = U T U'`` and the eigenvalues (LAPACK dgees)."""
    T, _, wr, wi, U, _, info = scipy.linalg.lapack.dgees(
        _no_sorting, Acl, compute_v=int(want_vectors))
    if info != 0:
        raise _SolverFailed(f"LAPACK dgees failed (info = {info})")
    return T, U, wr + 1j * wi if wi.any() else wr.astype(complex)


def _no_sorting(wr, wi):  # pragma: no cover - dgees calls it only if sorting
    return 0


def _candidate_and_residual_matrix(problem, X):
    return _gain_and_residual(problem, X, with_matrix=True)


def _closed_loop(problem, K):
    return problem.A - problem.B @ K


def _kleinman_compiled(problem, X0, target):
    """:func:`_kleinman` as one numba kernel (LAPACK dtrsyl called from
    compiled code); same algorithm, results equal to rounding."""
    from . import _numba_kernels as nk
    status, X, K, residual, eigenvalues, iterations = nk.warm_care(
        problem.A, problem.B, problem.Q, problem.R, problem.S,
        np.ascontiguousarray(X0), target, NEWTON_MAX_ITER, _CHORD_GAIN,
        _NEWTON_PATIENCE)
    if status == nk.NOT_STABILIZING:
        raise _NotStabilizing(eigenvalues)
    if status == nk.LAPACK_FAILED:
        raise _SolverFailed(
            "the compiled Newton step's Schur form (dgees) did not converge")
    return _Candidate(X, K, float(residual)), eigenvalues, int(iterations)


def _newton_correction(candidate, res, T, U):
    """``X + D`` with ``Acl'D + D Acl = -Res(X)`` on the Schur form
    ``Acl = U T U'`` (LAPACK dtrsyl, Bartels--Stewart)."""
    Y, scale, info = scipy.linalg.lapack.dtrsyl(T, T, U.T @ res @ U,
                                                trana="T")
    if info < 0:
        raise _SolverFailed(f"LAPACK dtrsyl failed (info = {info})")
    return candidate.X + U @ (Y * (-1.0 / scale)) @ U.T


def _kleinman(problem, X0, rtol, target=None):
    """Newton's method from X0 in continuous time (the fast path).

    Each step solves ``Acl'D + D Acl = -Res(X)`` for the correction ``D``
    on a real Schur form of a closed loop (dgees, then dtrsyl).  With
    ``Acl`` of the current iterate this is Newton--Kleinman; the Schur form
    is kept (a chord step, one dtrsyl and no dgees) while it still divides
    the residual by at least :data:`_CHORD_GAIN`, which near a warm start
    it does.  The iterate returned is verified by the eigenvalues of its
    own closed loop.  Stops at residual ``<= target`` (default `rtol`),
    on stalling, or after :data:`NEWTON_MAX_ITER` steps.  Returns
    ``(candidate, eigenvalues, iterations)`` of the best iterate; raises
    :class:`_NotStabilizing` if X0's gain does not stabilize.
    """
    target = rtol if target is None else min(target, rtol)
    if COMPILED and HAVE_NUMBA:
        return _kleinman_compiled(problem, X0, target)
    current, res = _candidate_and_residual_matrix(problem, X0)
    T, U, eigenvalues = _schur(_closed_loop(problem, current.K),
                               want_vectors=current.residual > target)
    if not _is_stable(eigenvalues, False):
        raise _NotStabilizing(eigenvalues)
    verified = (current, eigenvalues)   # best iterate known to stabilize
    iterations = stalled = 0
    fresh = True            # T, U are the Schur form of current's loop
    while (current.residual > target and iterations < NEWTON_MAX_ITER
           and stalled < _NEWTON_PATIENCE):
        new, new_res = _candidate_and_residual_matrix(
            problem, _newton_correction(current, res, T, U))
        iterations += 1
        if not fresh and not new.residual * _CHORD_GAIN <= current.residual:
            # the chord stopped paying: keep its step if it helped at all,
            # then go on with Newton steps on the iterate's own Schur form
            if new.residual < current.residual:
                current, res = new, new_res
            T, U, eigenvalues = _schur(_closed_loop(problem, current.K))
            if not _is_stable(eigenvalues, False):
                break
            if current.residual < verified[0].residual:
                verified = (current, eigenvalues)
            fresh = True
            continue
        if not np.isfinite(new.residual):
            break
        stalled = stalled + 1 if new.residual >= current.residual else 0
        current, res, fresh = new, new_res, False
    if current is not verified[0] and current.residual < verified[0].residual:
        eigenvalues = _schur(_closed_loop(problem, current.K),
                             want_vectors=False)[2]
        if _is_stable(eigenvalues, False):
            verified = (current, eigenvalues)
    return verified[0], verified[1], iterations


#: A chord step (reusing the Schur form) is kept while it divides the
#: residual by at least this factor.
_CHORD_GAIN = 100.0

#: The same for the compiled warm step (:meth:`WarmRiccati._kernel_step`),
#: where a chord step (about 7 µs at n = 12) costs a fifth of a Schur form
#: (about 30 µs): from a relative residual of 1e-6, six chord steps at a
#: gain of 10 cost as much as a Schur form and two Newton steps.  On the
#: 2-RRR replay it takes the Schur forms per solve from 1.30 to 1.01 (with
#: a few more, cheaper, chord steps), with the same accuracy.
_CHORD_GAIN_COMPILED = 10.0


class _NotStabilizing(Exception):
    """Internal: the initial gain of a Newton iteration does not stabilize."""

    def __init__(self, eigenvalues):
        super().__init__("not stabilizing")
        self.eigenvalues = eigenvalues


def _newton(problem, start, rtol):
    """Refine a stabilizing candidate; return (best candidate, iterations)."""
    best = current = start
    iterations = stalled = 0
    while (best.residual > rtol and iterations < NEWTON_MAX_ITER
           and stalled < _NEWTON_PATIENCE):
        current = _newton_step(problem, current)
        iterations += 1
        if not np.isfinite(current.residual):
            break
        if current.residual < best.residual:
            best, stalled = current, 0
        else:
            stalled += 1
    return best, iterations


# ------------------------------------------------------------- orchestration

def _verification_error(problem, candidate, eigenvalues, rtol, solver):
    """Return a RiccatiError if the candidate fails verification, else None."""
    details = {"residual": candidate.residual, "rtol": rtol,
               "eigenvalues": eigenvalues, "solver": solver}
    if not candidate.residual <= rtol:
        return RiccatiError(
            f"{problem.kind}-time Riccati solution from {solver} has relative "
            f"residual {candidate.residual:.3e} > rtol = {rtol:.3e} "
            f"(cause: residual)", cause="residual", details=details)
    if not _is_stable(eigenvalues, problem.discrete):
        return RiccatiError(
            f"{problem.kind}-time Riccati solution from {solver} is not "
            f"stabilizing: {_stability_text(eigenvalues, problem.discrete)} "
            f"(cause: not_stabilizing)", cause="not_stabilizing",
            details=details)
    return None


def _solution(problem, candidate, eigenvalues, method, iterations, attempts):
    return RiccatiSolution(X=candidate.X, K=candidate.K,
                           residual=candidate.residual,
                           eigenvalues=eigenvalues, method=method,
                           iterations=iterations, attempts=tuple(attempts))


def _diagnosed_error(problem, error, earlier):
    """On the failure path: the reason the equation has no stabilizing
    solution, if the data show one, or an ``'ill_scaled'`` report where
    one exists but the data are too badly scaled for the solvers; None to
    raise the solvers' own error.

    A stabilizing solution exists if and only if ``(A, B)`` is
    stabilizable and no mode of ``A - B R^{-1} S'`` on the boundary of the
    stability region (imaginary axis, unit circle) is unobservable from
    ``Q - S R^{-1} S'`` (for a semidefinite one).  Both are decided by the
    PBH test of :mod:`sdrectl.diagnostics`, which calls a pair
    stabilizable only on a margin it has computed, never on account of
    its scaling.  Where they hold only in rescaled states (the margins of
    the pair as given, ``balance=False``, are at most ``margin_tol``) or
    the norms of ``A``, ``B R^-1 B'`` and ``Q`` differ by more than
    ``1/sqrt(eps)``, the failure is reported as ``'ill_scaled'``."""
    details = dict(error.details)
    details["attempts"] = tuple(earlier)
    report = "; ".join(list(earlier) + [str(error)])
    kind = problem.kind
    stabilizable, margin = stabilizability(problem.A, problem.B,
                                           discrete=problem.discrete)
    details["stabilizability_margin"] = margin
    if not stabilizable:
        return RiccatiError(
            f"{kind}-time Riccati equation has no stabilizing solution: "
            f"(A, B) is not stabilizable (scaled PBH margin {margin:.3e} on "
            f"a mode that is not asymptotically stable) (cause: "
            f"not_stabilizable). Solver report: {report}",
            cause="not_stabilizable", details=details)
    boundary = _boundary_observability(problem)
    if boundary is not None:
        mode, observability, _ = boundary
        details.update(boundary_mode=mode,
                       observability_margin=observability)
        if observability <= _margin_tol():
            where = "unit circle" if problem.discrete else "imaginary axis"
            text = f"{mode.real:.6g}" if mode.imag == 0 else f"{mode:.6g}"
            return RiccatiError(
                f"{kind}-time Riccati equation has no stabilizing solution: "
                f"the mode {text} of A on the {where} is not observable "
                f"from the state weight Q (scaled PBH margin "
                f"{observability:.3e}) (cause: unobservable_boundary_mode). "
                f"Solver report: {report}",
                cause="unobservable_boundary_mode", details=details)
    reasons = _ill_scaling(problem, boundary)
    if reasons:
        details["ill_scaled"] = tuple(reasons)
        return RiccatiError(
            f"{kind}-time Riccati equation has a stabilizing solution "
            f"((A, B) is stabilizable, scaled PBH margin {margin:.3e}, and "
            f"no mode on the boundary of the stability region is "
            f"unobservable), but no solver found it: {'; '.join(reasons)}; "
            f"too badly scaled to solve in double precision, scale the "
            f"states, inputs or weights (cause: ill_scaled). Solver "
            f"report: {report}",
            cause="ill_scaled", details=details)
    return None


#: Spread of the norms of ``A``, ``B R^-1 B'`` and ``Q`` above which a
#: failed solve of a solvable equation is reported as ``'ill_scaled'``:
#: ``1/sqrt(eps)``, where half the digits of the smaller blocks are lost
#: against the larger in the Hamiltonian.
_ILL_SCALED = 1.0 / np.sqrt(np.finfo(float).eps)


def _margin_tol():
    return config.defaults["diagnostics.margin_tol"]


def _ill_scaling(problem, boundary):
    """Why a solvable problem is too badly scaled (empty if it is not)."""
    reasons = []
    raw = stabilizability(problem.A, problem.B, discrete=problem.discrete,
                          balance=False)[1]
    if raw <= _margin_tol():
        reasons.append(f"(A, B) is stabilizable only in rescaled states or "
                       f"inputs (PBH margin {raw:.3e} as given)")
    if boundary is not None and boundary[2] <= _margin_tol():
        reasons.append(f"the modes on the boundary are observable only in "
                       f"rescaled states (PBH margin {boundary[2]:.3e} as "
                       f"given)")
    spread = _scale_spread(problem)
    if spread > _ILL_SCALED:
        reasons.append(f"the norms of A, B R^-1 B' and Q differ by a factor "
                       f"{spread:.3g}")
    return reasons


def _scale_spread(problem):
    """``max / min`` of the nonzero norms of ``A``, ``B R^-1 B'`` and
    ``Q``, in powers of 2 (``B R^-1 B'`` may underflow or overflow where
    the ratio does not)."""
    e = _exponent(problem.B)
    try:
        Bs = np.ldexp(problem.B, -e)
        G = Bs @ np.linalg.solve(problem.R, Bs.T)
    except np.linalg.LinAlgError:
        return np.inf
    logs = [math.log2(norm) + shift for norm, shift in (
        (_safe_frobenius(problem.A), 0), (_safe_frobenius(G), 2 * e),
        (_safe_frobenius(problem.Q), 0)) if norm > 0]
    if not logs or not np.all(np.isfinite(logs)):
        return np.inf
    spread = max(logs) - min(logs)
    return 2.0 ** spread if spread < 1023 else math.inf


def _boundary_observability(problem):
    """``(mode, margin, margin as given)`` of the least observable mode of
    ``A - B R^-1 S'`` on the stability boundary from ``Q - S R^-1 S'``
    (the PBH margin by default and with ``balance=False``), or None if no
    mode is there (or the weight is not semidefinite)."""
    try:
        RinvSt = np.linalg.solve(problem.R, problem.S.T)
        A = problem.A - problem.B @ RinvSt
        C = symmetric_sqrt(problem.Q - problem.S @ RinvSt)
    except (np.linalg.LinAlgError, SDREArgumentError):
        return None
    if not (np.isfinite(A).all() and np.isfinite(C).all()):
        return None
    eigs = np.linalg.eigvals(A)
    tol = np.sqrt(np.finfo(float).eps)
    if problem.discrete:
        on_boundary = np.abs(np.abs(eigs) - 1.0) <= tol
    else:
        on_boundary = np.abs(eigs.real) <= tol * _safe_frobenius(A)
    if not on_boundary.any():
        return None
    modes = eigs[on_boundary]
    margins = pbh_observability_margins(A, C, modes)
    worst = int(np.argmin(margins))
    raw = pbh_observability_margins(A, C, modes, balance=False)
    return complex(modes[worst]), float(margins[worst]), float(np.min(raw))


def _raise(problem, error, earlier=()):
    """Raise ``error``, or a better diagnosis, mentioning earlier attempts."""
    better = _diagnosed_error(problem, error, earlier)
    if better is not None:
        raise better
    if earlier:
        error.details["attempts"] = tuple(earlier)
        raise RiccatiError(f"{error} [earlier attempts: "
                           f"{'; '.join(earlier)}]",
                           cause=error.cause, details=error.details)
    raise error


def _not_stabilizing_start(problem, eigenvalues, solver_name):
    return RiccatiError(
        f"Newton iteration needs a stabilizing initial X0, but "
        f"{_stability_text(eigenvalues, problem.discrete)} for the gain "
        f"of X0 (cause: not_stabilizing)", cause="not_stabilizing",
        details={"eigenvalues": eigenvalues, "solver": solver_name})


def _run_newton(problem, X0, rtol, solver_name, target=None):
    """Newton (continuous: Kleinman on Schur factors; discrete: Hewer)
    from X0: return (candidate, eigenvalues of its closed loop,
    iterations); raise _NotStabilizing or _SolverFailed."""
    if not problem.discrete:
        return _kleinman(problem, X0, rtol, target)
    start = _gain_and_residual(problem, X0)
    eigenvalues = _closed_loop_eigenvalues(problem, start.K)
    if not _is_stable(eigenvalues, problem.discrete):
        raise _NotStabilizing(eigenvalues)
    refined, iterations = _newton(problem, start, rtol)
    return refined, _closed_loop_eigenvalues(problem, refined.K), iterations


def _start_newton(problem, X0, rtol, solver_name, target=None):
    """Newton from X0: return (solution or None, error)."""
    try:
        refined, eigenvalues, iterations = _run_newton(problem, X0, rtol,
                                                       solver_name, target)
    except _NotStabilizing as exc:
        return None, _not_stabilizing_start(problem, exc.eigenvalues,
                                            solver_name)
    except _SolverFailed as exc:
        return None, RiccatiError(f"newton failed: {exc} "
                                  f"(cause: solver_failed)",
                                  cause="solver_failed",
                                  details={"solver": solver_name})
    error = _verification_error(problem, refined, eigenvalues, rtol,
                                solver_name)
    if error is None:
        return (refined, eigenvalues, iterations), None
    error.details["iterations"] = iterations
    return None, error


def _run_direct(problem, name, rtol):
    """Run one direct solver: return (candidate or None, eigenvalues, error)."""
    try:
        X = _DIRECT_SOLVERS[name](problem)
    except _SolverFailed as exc:
        return None, None, RiccatiError(f"{exc} (cause: solver_failed)",
                                        cause="solver_failed",
                                        details={"solver": name})
    candidate = _gain_and_residual(problem, X)
    if not np.isfinite(candidate.residual):
        return None, None, RiccatiError(
            f"{name} returned a non-finite solution (cause: solver_failed)",
            cause="solver_failed", details={"solver": name})
    eigenvalues = _closed_loop_eigenvalues(problem, candidate.K)
    return candidate, eigenvalues, _verification_error(
        problem, candidate, eigenvalues, rtol, name)


def _solve_forced(problem, method, X0, rtol):
    if method == "newton":
        X0 = np.zeros_like(problem.A) if X0 is None else X0
        result, error = _start_newton(problem, X0, rtol, "newton")
        if error is not None:
            _raise(problem, error)
        candidate, eigenvalues, iterations = result
        return _solution(problem, candidate, eigenvalues, "newton",
                         iterations, [])
    candidate, eigenvalues, error = _run_direct(problem, method, rtol)
    if error is not None:
        _raise(problem, error)
    return _solution(problem, candidate, eigenvalues, method, 0, [])


def _solve_auto(problem, X0, rtol, target=None, attempts=None):
    attempts = [] if attempts is None else attempts
    error = None
    if X0 is not None:
        result, error = _start_newton(problem, X0, rtol, "newton", target)
        if result is not None:
            candidate, eigenvalues, iterations = result
            return _solution(problem, candidate, eigenvalues, "newton",
                             iterations, attempts)
        attempts.append(f"newton from X0: {error}")

    stabilizing = []        # (residual, name, candidate) usable for refining
    for name in ("slicot", "scipy"):
        if name == "slicot" and slycot is None:
            attempts.append("slicot: slycot is not installed, using scipy")
            continue
        candidate, eigenvalues, error = _run_direct(problem, name, rtol)
        if error is None:
            return _solution(problem, candidate, eigenvalues, name, 0,
                             attempts)
        attempts.append(f"{name}: {error}")
        if candidate is not None and _is_stable(eigenvalues,
                                                problem.discrete):
            stabilizing.append((candidate.residual, name, candidate))

    if stabilizing:
        _, name, start = min(stabilizing, key=lambda item: item[0])
        result, error = _start_newton(problem, start.X, rtol,
                                      f"{name}+newton")
        if result is not None:
            candidate, eigenvalues, iterations = result
            return _solution(problem, candidate, eigenvalues,
                             f"{name}+newton", iterations, attempts)
        attempts.append(f"{name}+newton: {error}")
    # The last attempt is the error being raised.
    _raise(problem, error, attempts[:-1])


def _solve(A, B, Q, R, S, method, X0, rtol, discrete, validated=False,
           target=None):
    rtol = config._get("riccati", "rtol", rtol)
    problem = _validate_problem(A, B, Q, R, S, discrete, validated)
    X0 = _validate_options(method, rtol, X0, problem.A.shape[0])
    if method == "auto":
        return _solve_auto(problem, X0, float(rtol), target)
    return _solve_forced(problem, method, X0, float(rtol))


def care(A: ArrayLike, B: ArrayLike, Q: ArrayLike, R: ArrayLike, *,
         method: str = "auto", X0: Optional[ArrayLike] = None,
         rtol: Optional[float] = None, S: Optional[ArrayLike] = None,
         validated: bool = False) -> "RiccatiSolution":
    """Stabilizing solution of the continuous-time algebraic Riccati equation.

    Solves ``A'X + XA - (XB + S) R^{-1} (B'X + S') + Q = 0`` for the
    stabilizing ``X`` and returns it with the LQR gain
    ``K = R^{-1} (B'X + S')`` (control law ``u = -K x``).

    Parameters
    ----------
    A : array_like, shape (n, n)
        State matrix.
    B : array_like, shape (n, m)
        Input matrix.
    Q : array_like, shape (n, n)
        Symmetric positive semidefinite state weight.
    R : array_like, shape (m, m)
        Symmetric positive definite input weight (scalar if ``m == 1``).
    method : {'auto', 'slicot', 'scipy', 'newton'}, optional
        Solver strategy; see the module documentation.  Default ``'auto'``.
    X0 : array_like, shape (n, n), optional
        Initial guess for Newton--Kleinman iterations (e.g. the solution at
        the previous SDRE time step).  ``A - B R^{-1}(B'X0 + S')`` must be
        Hurwitz for the warm start to be used.
    rtol : float, optional
        Largest accepted relative residual.  Default
        ``sdrectl.config.defaults['riccati.rtol']`` (``1e-8``), read at
        call time.
    S : array_like, shape (n, m), optional
        Cross weight of the cost ``x'Qx + 2x'Su + u'Ru``.  Default zero.
    validated : bool, optional
        ``Q`` and ``R`` are already validated (for instance returned by
        :func:`validate_weights` once for constant weights): only their
        shapes and finiteness are checked, not symmetry and definiteness
        (saves about 100 µs per call at n = 12).  Default ``False``.

    Returns
    -------
    RiccatiSolution
        Verified solution: ``residual <= rtol`` and
        ``max(eigenvalues.real) < 0``.

    Raises
    ------
    SDREDimensionError
        An argument has the wrong shape.
    SDREArgumentError
        An argument has an invalid value (NaN, non-symmetric ``Q``, ...).
    RiccatiError
        No verified stabilizing solution was found.  ``cause`` is
        ``'not_stabilizable'`` or ``'unobservable_boundary_mode'`` (no
        stabilizing solution exists: ``(A, B)`` is not stabilizable, or a
        mode on the imaginary axis is not observable from ``Q``),
        ``'ill_scaled'`` (one exists, but ``A``, ``B R^-1 B'`` and ``Q``
        differ in norm by more than ``1/sqrt(eps)`` and no solver found
        it), else the solvers' own ``'residual'``, ``'not_stabilizing'``
        or ``'solver_failed'``; ``details`` holds the figures.

    See Also
    --------
    dare, control.lqr

    Examples
    --------
    Double integrator with ``Q = I``, ``R = 1``:

    >>> import numpy as np
    >>> from sdrectl.riccati import care
    >>> A = [[0., 1.], [0., 0.]]
    >>> B = [[0.], [1.]]
    >>> sol = care(A, B, np.eye(2), 1.0)
    >>> np.round(sol.X, 6)
    array([[1.732051, 1.      ],
           [1.      , 1.732051]])
    >>> np.round(sol.K, 6)
    array([[1.      , 1.732051]])
    >>> sol.method
    'slicot'
    >>> sol.residual < 1e-12
    True

    Warm start from a nearby solution (as an SDRE controller does):

    >>> sol2 = care(A, B, 1.01 * np.eye(2), 1.0, X0=sol.X)
    >>> sol2.method, sol2.iterations > 0, sol2.residual <= 1e-8
    ('newton', True, True)
    """
    return _solve(A, B, Q, R, S, method, X0, rtol, discrete=False,
                  validated=validated)


def dare(A: ArrayLike, B: ArrayLike, Q: ArrayLike, R: ArrayLike, *,
         method: str = "auto", X0: Optional[ArrayLike] = None,
         rtol: Optional[float] = None, S: Optional[ArrayLike] = None,
         validated: bool = False) -> "RiccatiSolution":
    """Stabilizing solution of the discrete-time algebraic Riccati equation.

    Solves ``A'XA - X - (A'XB + S)(R + B'XB)^{-1}(B'XA + S') + Q = 0`` for
    the stabilizing ``X`` and returns it with the gain
    ``K = (R + B'XB)^{-1} (B'XA + S')`` (control law ``u[k] = -K x[k]``).

    Parameters
    ----------
    A : array_like, shape (n, n)
        State matrix.
    B : array_like, shape (n, m)
        Input matrix.
    Q : array_like, shape (n, n)
        Symmetric positive semidefinite state weight.
    R : array_like, shape (m, m)
        Symmetric positive definite input weight (scalar if ``m == 1``).
    method : {'auto', 'slicot', 'scipy', 'newton'}, optional
        Solver strategy; see the module documentation.  ``'newton'`` runs
        Hewer's iteration (one Stein equation per step).  Default ``'auto'``.
    X0 : array_like, shape (n, n), optional
        Initial guess for Hewer's iteration; ``A - B K(X0)`` must be Schur
        stable for the warm start to be used.
    rtol : float, optional
        Largest accepted relative residual.  Default
        ``sdrectl.config.defaults['riccati.rtol']`` (``1e-8``), read at
        call time.
    S : array_like, shape (n, m), optional
        Cross weight of the cost ``x'Qx + 2x'Su + u'Ru``.  Default zero.
    validated : bool, optional
        As for :func:`care`.

    Returns
    -------
    RiccatiSolution
        Verified solution: ``residual <= rtol`` and
        ``max(abs(eigenvalues)) < 1``.

    Raises
    ------
    SDREDimensionError, SDREArgumentError, RiccatiError
        As for :func:`care`.

    See Also
    --------
    care, control.dlqr

    Examples
    --------
    >>> import numpy as np
    >>> from sdrectl.riccati import dare
    >>> A = [[1., 0.1], [0., 1.]]
    >>> B = [[0.005], [0.1]]
    >>> sol = dare(A, B, np.eye(2), 1.0)
    >>> sol.method
    'slicot'
    >>> bool(np.max(np.abs(sol.eigenvalues)) < 1)
    True
    >>> sol.residual < 1e-12
    True
    """
    return _solve(A, B, Q, R, S, method, X0, rtol, discrete=True,
                  validated=validated)


class WarmRiccati:
    """Verified Riccati solves of a sequence of nearby problems.

    Each :meth:`solve` is ``care`` (or ``dare``) with ``method='auto'``,
    warm-started from the previous solution, each answer verified by its
    residual and the eigenvalues of its own closed loop.  If the warm
    start fails (no stabilizing iterate, or the iteration stalls above
    ``rtol``), the SLICOT path solves the problem from scratch; that
    fallback is counted in :attr:`fallbacks` and its reason kept in the
    solution's ``attempts``.

    In continuous time with the compiled kernels (:data:`COMPILED`), a
    solve also reuses the previous problem's closed-loop real Schur form:
    the first corrections are chord steps on it (one quasi-triangular
    Lyapunov solve each, no ``dgees``), kept while each divides the
    residual by at least 10, and the single Schur form the solve computes
    is the one that verifies the returned iterate, which the next solve
    reuses.  On the 2-RRR replay that is 1.01 Schur forms per solve
    instead of two or three.  Without numba it is Newton--Kleinman from
    the previous solution (:func:`care` with ``X0``).

    Parameters
    ----------
    discrete : bool, optional
        Solve the discrete-time equation (:func:`dare`).  Default ``False``.
    rtol : float, optional
        Largest accepted relative residual.  Default
        ``sdrectl.config.defaults['riccati.rtol']`` (``1e-8``), read when the
        object is made.
    polish : float, optional
        Residual the warm-started Newton iteration aims at (continuous
        time; it stops earlier only if it stalls, and the answer is
        accepted if its residual is at most `rtol`).  Default ``1e-12``: a
        residual of ``rtol`` leaves ``X`` up to ``cond * rtol`` away from
        the exact solution, about 4e-6 relative on the 2-RRR; polishing
        costs one more cheap step and keeps it near 1e-10 (at ``1e-10`` the
        replay's worst error is 4e-8, at ``1e-11`` 4e-9).

    Attributes
    ----------
    calls : int
        Number of :meth:`solve` calls that returned a solution.
    methods : dict
        Count of every ``RiccatiSolution.method`` returned.
    fallbacks : int
        Solutions that needed more than their first solver (non-empty
        ``attempts``: a warm start that failed, or a direct solver that
        failed before another succeeded).
    iterations : dict
        Histogram of the Newton/chord iterations of the warm solves
        (iterations -> count), for benchmarks and tuning.
    schur_forms : dict
        Histogram of the real Schur forms (``dgees``) computed per
        compiled warm solve, the one that verifies the answer included.

    Notes
    -----
    Determinism: within one process the same sequence of problems gives
    bit-identical solutions.  A warm-started solution depends on the
    previous one at rounding level only: it satisfies the same equation to
    ``rtol``, and on the 2-RRR replay its relative distance to the cold
    SLICOT solution stays below about 1e-9 (see
    ``benchmarks/bench_update.py``).  Callers that need outputs that are a
    function of the inputs alone must cache by input (the SDRE controller
    does) or call :func:`care` without ``X0``.

    One object serves one sequence: threads that share it see each other's
    warm starts (safe, but history-dependent as above); the counters are
    guarded by a lock.

    Examples
    --------
    >>> import numpy as np
    >>> from sdrectl.riccati import WarmRiccati
    >>> solver = WarmRiccati()
    >>> A, B = np.array([[0., 1.], [0., 0.]]), np.array([[0.], [1.]])
    >>> solver.solve(A, B, np.eye(2), np.eye(1)).method
    'slicot'
    >>> sol = solver.solve(A + 0.01, B, np.eye(2), np.eye(1))
    >>> sol.method, sol.residual <= 1e-8
    ('newton', True)
    >>> solver.calls, solver.fallbacks
    (2, 0)
    """

    def __init__(self, *, discrete: bool = False, rtol: Optional[float] = None,
                 polish: float = 1e-12) -> None:
        rtol = config._get("riccati", "rtol", rtol)
        _validate_options("auto", rtol, None, 0)
        if not (isinstance(polish, (int, float, np.floating)) and polish > 0):
            raise SDREArgumentError(
                f"polish must be a positive number; received {polish!r}")
        self.discrete = bool(discrete)
        self.rtol = float(rtol)
        self.polish = float(polish)
        self._target = min(self.polish, self.rtol)
        self._lock = threading.Lock()
        self._zeros: dict[tuple[int, ...], np.ndarray] = {}
        self._fit: tuple = (None, None, None, None)
        self.reset()

    def reset(self) -> None:
        """Forget the warm start and zero the counters."""
        with self._lock:
            # (X, T, U) of the last solve, one tuple (T, U None: no form)
            self._state: Optional[tuple[np.ndarray, Optional[np.ndarray],
                                        Optional[np.ndarray]]] = None
            self.calls = 0
            self.fallbacks = 0
            self.methods: dict[str, int] = {}
            self.iterations: dict[int, int] = {}
            self.schur_forms: dict[int, int] = {}

    def _zero(self, *shape):
        """A cached zero array for the kernel's arguments (not read-only:
        that would be another numba signature; nothing writes to it)."""
        z = self._zeros.get(shape)
        if z is None:
            z = self._zeros[shape] = np.zeros(shape)
        return z

    def solve(self, A: ArrayLike, B: ArrayLike, Q: ArrayLike, R: ArrayLike, *,
              S: Optional[ArrayLike] = None, validated: bool = False
              ) -> "RiccatiSolution":
        """Verified solution warm-started from the previous one.

        Parameters and result as for :func:`care` (``method='auto'``); the
        warm start is used only if it has the shape of this problem.
        """
        state = self._state                 # one read: threads may share
        X0 = None if state is None else state[0]
        if X0 is not None and X0.shape != np.shape(A):
            X0 = state = None
        if X0 is not None and not self.discrete and COMPILED and HAVE_NUMBA:
            problem = _validate_problem(A, B, Q, R, S, False, validated)
            return self._compiled_step(problem, state, None)[0]
        sol = _solve(A, B, Q, R, S, "auto", X0, self.rtol, self.discrete,
                     validated, self.polish)
        self._record(sol, (sol.X, None, None))
        return sol

    def _record(self, sol, state):
        self._state = state
        with self._lock:
            self.calls += 1
            self.methods[sol.method] = self.methods.get(sol.method, 0) + 1
            if sol.attempts:
                self.fallbacks += 1
            elif sol.method == "newton":
                self.iterations[sol.iterations] = \
                    self.iterations.get(sol.iterations, 0) + 1

    def _compiled_step(self, problem, state, HtQ):
        """One warm step through :func:`sdrectl._numba_kernels.warm_care_step`
        on a validated continuous-time `problem`: ``(solution, G)``, with
        ``G`` None unless `HtQ` is given and the warm step succeeded."""
        return self._kernel_step(problem.A, problem.B, problem.Q, problem.R,
                                 problem.S, state, HtQ, problem)

    def _kernel_step(self, A, B, Q, R, S, state, HtQ, problem=None):
        nk = _kernels()
        X0, T0, U0 = state
        if T0 is None:
            T0 = U0 = self._zero(0, 0)
        status, X, K, residual, eigenvalues, T, U, G, iterations, schurs = \
            nk.warm_care_step(
                A, B, Q, R, S, X0, T0, U0,
                self._zero(A.shape[0], 0) if HtQ is None else HtQ,
                self._target, NEWTON_MAX_ITER, _CHORD_GAIN_COMPILED,
                _NEWTON_PATIENCE)
        if status == 0 and residual <= self.rtol:         # nk.OK
            sol = _fast_solution(X, K, residual, eigenvalues, iterations)
            self._state = (X, T, U)
            with self._lock:
                self.calls += 1
                self.methods["newton"] = self.methods.get("newton", 0) + 1
                self.iterations[iterations] = \
                    self.iterations.get(iterations, 0) + 1
                self.schur_forms[schurs] = self.schur_forms.get(schurs, 0) + 1
            return sol, G if HtQ is not None else None
        if problem is None:
            # validated=True: only the cheap checks (raise on NaN, shapes)
            problem = _validate_problem(A, B, Q, R, S, False, True)
        if status == nk.OK:
            error = _verification_error(problem, _Candidate(X, K, residual),
                                        eigenvalues, self.rtol, "newton")
        elif status == nk.NOT_STABILIZING:
            error = RiccatiError(
                f"no Newton iterate from X0 was verified stabilizing: "
                f"{_stability_text(eigenvalues, False)} for the last one "
                f"(cause: not_stabilizing)", cause="not_stabilizing",
                details={"eigenvalues": eigenvalues, "solver": "newton"})
        else:
            error = RiccatiError(
                "newton failed: the compiled Newton step's Schur form (dgees) "
                "did not converge (cause: solver_failed)", cause="solver_failed",
                details={"solver": "newton"})
        sol = _solve_auto(problem, None, self.rtol,
                          attempts=[f"newton from X0: {error}"])
        self._record(sol, (sol.X, None, None))
        return sol, None

    def _solve_lean(self, A: np.ndarray, B: np.ndarray, Q: np.ndarray,
                    R: np.ndarray, HtQ: Optional[np.ndarray] = None
                    ) -> tuple["RiccatiSolution", Optional[np.ndarray]]:
        """:meth:`solve` with ``validated=True`` for a caller that passes
        float64 arrays (an SDRE controller with constant weights), with the
        reference gain of Eqs. (51)-(52) for ``HtQ = H'Q`` computed in the
        same compiled call: ``(solution, G)``; ``G`` is None if the caller
        must compute it (no compiled warm step was taken).

        Skips only wrapping and re-checking what the caller guarantees:
        a NaN or inf in ``A`` or ``B`` (the kernel checks) still ends in
        :func:`care`'s errors.
        """
        state = self._state
        if (state is None or self.discrete or not (COMPILED and HAVE_NUMBA)
                or not (_plain(A) and _plain(B))
                or state[0].shape != A.shape or B.shape[0] != A.shape[0]
                or not self._weights_fit(Q, R, HtQ, A.shape[0], B.shape[1])):
            return self.solve(A, B, Q, R, validated=True), None
        return self._kernel_step(A, B, Q, R, self._zero(*B.shape), state,
                                 HtQ)

    def _weights_fit(self, Q, R, HtQ, n, m):
        """`Q`, `R`, `HtQ` are kernel-ready for this n, m (the last
        objects that were are remembered: a controller passes the same
        ones every step)."""
        if (Q is self._fit[0] and R is self._fit[1] and HtQ is self._fit[2]
                and self._fit[3] == (n, m)):
            return True
        if not (_plain(Q) and _plain(R) and Q.shape == (n, n)
                and R.shape == (m, m)
                and (HtQ is None or (_plain(HtQ) and HtQ.shape[0] == n))):
            return False
        self._fit = (Q, R, HtQ, (n, m))
        return True


def _kernels():
    """:mod:`sdrectl._numba_kernels`, imported on first use (it imports
    numba, about 0.5 s)."""
    global _NK
    if _NK is None:
        from . import _numba_kernels
        _NK = _numba_kernels
    return _NK


_NK = None


def _fast_solution(X, K, residual, eigenvalues, iterations):
    """``RiccatiSolution(X, K, residual, eigenvalues, 'newton',
    iterations)`` without the frozen dataclass's ``__init__`` (one
    ``object.__setattr__`` per field: 7 µs, a twentieth of a warm step)."""
    sol = object.__new__(RiccatiSolution)
    sol.__dict__.update(X=X, K=K, residual=residual, eigenvalues=eigenvalues,
                        method="newton", iterations=iterations, attempts=())
    return sol


def _plain(a):
    """A C-contiguous float64 matrix (what the kernels take as is)."""
    return (type(a) is np.ndarray and a.dtype == np.float64
            and a.ndim == 2 and a.flags.c_contiguous)
