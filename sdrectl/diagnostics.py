"""Pointwise (frozen-state) system-theoretic diagnostics for SDRE control.

An SDRE controller solves, at every state ``x``, the Riccati equation of the
frozen pair ``(A(x), B(x))``.  The solve only makes sense if that pair is
stabilizable and ``(Q(x)^{1/2}, A(x))`` is detectable; these functions test
both with numerically sound methods and report *margins*, not just yes/no.

Methods
-------
Scaled PBH margin
    For an eigenvalue ``λ`` of ``A`` the controllability margin is
    ``σ_min([A - λI, B]) / ||[A, B]||_2``: the relative size of the smallest
    perturbation of ``[A, B]`` that makes the mode ``λ`` uncontrollable
    (for the computed ``λ``).  Observability/detectability use
    ``σ_min([A - λI; C]) / ||[A; C]||_2``.  The margins are evaluated at the
    *computed* eigenvalues; for a highly non-normal or defective ``A`` the
    true distance to uncontrollability (a minimum over all complex ``λ``) can
    be smaller.
Orthogonal staircase
    :func:`controllability_staircase` reduces ``(A, B)`` by orthogonal
    similarity to the controllability staircase form (SLICOT ``AB01ND``
    through slycot, otherwise an SVD-based staircase in NumPy); it is
    backward stable, unlike the rank of the Krylov matrix
    ``[B, AB, ..., A^{n-1}B]`` computed by :func:`naive_controllability_rank`.

Decision tolerances
-------------------
* A mode counts as "not asymptotically stable" (and must be controllable for
  stabilizability) if ``Re λ >= -tol`` (continuous) or ``|λ| >= 1 - tol``
  (discrete).  Default ``tol``: ``sqrt(eps) * ||A||_F`` (continuous),
  ``sqrt(eps)`` (discrete).
* A scaled PBH margin counts as zero if it is ``<= margin_tol``, default
  :data:`PBH_MARGIN_TOL` ``= 1e-8`` (about ``sqrt(eps)``): the error of a
  computed eigenvalue of condition number ``κ`` is about ``κ eps ||A||``, so
  smaller margins cannot be told apart from an exactly uncontrollable mode.
"""

import math
from dataclasses import asdict, dataclass

import numpy as np

from .exceptions import SDREDimensionError
from ._linalg import (_as_real_matrix, _closed_loop_eigenvalues,
                      _gain_and_residual, _Problem, slycot)

__all__ = [
    "PBH_MARGIN_TOL",
    "naive_controllability_rank",
    "controllability_staircase",
    "pbh_margins",
    "pbh_observability_margins",
    "stabilizability",
    "detectability",
    "symmetric_sqrt",
    "PointwiseDiagnostics",
    "pointwise_diagnostics",
]

#: Scaled PBH margins at or below this value count as zero.
PBH_MARGIN_TOL = 1e-8

#: Default relative residual above which a Riccati solution is not ok.
RESIDUAL_TOL = 1e-8

_EPS = np.finfo(float).eps


# ---------------------------------------------------------------- validation

def _state_matrix(A):
    A = _as_real_matrix(A, "A")
    if A.shape[0] != A.shape[1] or A.shape[0] == 0:
        raise SDREDimensionError(
            f"A must be square n x n with n >= 1, got shape {A.shape}")
    return A


def _input_matrix(A, B):
    B = _as_real_matrix(B, "B")
    n = A.shape[0]
    if B.shape[0] != n:
        raise SDREDimensionError(
            f"B must be {n} x m (rows = number of states of A), "
            f"got shape {B.shape}")
    return B


def _output_matrix(A, C):
    C = _as_real_matrix(C, "C")
    n = A.shape[0]
    if C.shape[1] != n:
        raise SDREDimensionError(
            f"C must be p x {n} (columns = number of states of A), "
            f"got shape {C.shape}")
    return C


# ----------------------------------------------------------- controllability

def naive_controllability_rank(A, B, tol=None):
    """Rank of the Krylov matrix ``[B, AB, ..., A^{n-1}B]``.

    This is the textbook test and what ``numpy.linalg.matrix_rank(ct.ctrb(A,
    B))`` gives.  It is **numerically unreliable**: the columns ``A^k B``
    grow or shrink like ``|λ|^k``, so a perfectly controllable pair with
    widely spread eigenvalues or poor scaling often has a numerically
    rank-deficient Krylov matrix.  Use :func:`controllability_staircase` or
    :func:`pbh_margins` for decisions.

    Parameters
    ----------
    A : array_like, shape (n, n)
    B : array_like, shape (n, m)
    tol : float, optional
        Absolute threshold passed to :func:`numpy.linalg.matrix_rank`
        (default: ``σ_max * max(n, n m) * eps``).

    Returns
    -------
    int

    Examples
    --------
    >>> import numpy as np
    >>> from sdrectl.diagnostics import naive_controllability_rank
    >>> A = np.diag(np.arange(1.0, 13.0))
    >>> naive_controllability_rank(A, np.ones((12, 1))) < 12
    True
    """
    A = _state_matrix(A)
    B = _input_matrix(A, B)
    blocks = [B]
    for _ in range(A.shape[0] - 1):
        blocks.append(A @ blocks[-1])
    return int(np.linalg.matrix_rank(np.hstack(blocks), tol=tol))


def _staircase_slicot(A, B, tol):
    n, m = B.shape
    result = slycot.ab01nd(n, m, np.array(A, order="F"),
                           np.array(B, order="F"), jobz="N", tol=tol)
    return int(result[2])


def _staircase_numpy(A, B, tol):
    """SVD staircase; rank decisions relative to ||B||_F, then ||A||_F."""
    n = A.shape[0]
    A = np.array(A)
    block = np.array(B)
    threshold = tol * np.linalg.norm(block)
    ncont = 0
    while ncont < n:
        U, sigma, _ = np.linalg.svd(block)
        rank = int(np.sum(sigma > threshold))
        if rank == 0:
            break
        # Rotate the not-yet-reached subspace so that its first `rank`
        # coordinates span the range of the current block.
        A[ncont:, :] = U.T @ A[ncont:, :]
        A[:, ncont:] = A[:, ncont:] @ U
        block = A[ncont + rank:, ncont:ncont + rank]
        ncont += rank
        threshold = tol * np.linalg.norm(A)
    return ncont


def controllability_staircase(A, B, tol=None):
    """Dimension of the controllable subspace by an orthogonal staircase.

    Parameters
    ----------
    A : array_like, shape (n, n)
    B : array_like, shape (n, m)
    tol : float, optional
        Relative rank tolerance.  With slycot, SLICOT ``AB01ND`` treats a
        staircase block as full rank if its estimated reciprocal condition
        number (relative to ``||B||_F`` for the first block and ``||A||_F``
        after, both after scaling by the largest entry) exceeds ``tol``;
        without slycot, singular values above ``tol`` times that norm count.
        Default ``n * n * eps``, SLICOT's default.

    Returns
    -------
    int
        Dimension of the controllable subspace (``n`` iff controllable).

    Examples
    --------
    >>> import numpy as np
    >>> from sdrectl.diagnostics import controllability_staircase
    >>> A = np.diag(np.arange(1.0, 13.0))
    >>> controllability_staircase(A, np.ones((12, 1)))
    12
    >>> controllability_staircase(np.diag([1.0, 2.0]), [[1.0], [0.0]])
    1
    """
    A = _state_matrix(A)
    B = _input_matrix(A, B)
    n, m = B.shape
    if m == 0 or not np.any(B):
        return 0
    tol = n * n * _EPS if tol is None else float(tol)
    if slycot is not None:
        return _staircase_slicot(A, B, tol)
    return _staircase_numpy(A, B, tol)


def _scaled_pbh(AB, eigs):
    """``σ_min(AB - λ [I, 0]) / ||AB||_2`` for every ``λ`` (real AB)."""
    margins = np.zeros(eigs.shape)
    scale = np.linalg.norm(AB, 2)
    if scale == 0 or eigs.size == 0:
        return margins
    # For real AB the margins of λ and conj(λ) coincide: evaluate each
    # conjugate pair once, and real eigenvalues in real arithmetic.
    folded = eigs.real + 1j * np.abs(eigs.imag)
    unique, inverse = np.unique(folded, return_inverse=True)
    sigma = np.empty(unique.shape)
    diagonal = np.arange(AB.shape[0])
    for subset, dtype in ((unique.imag == 0, float),
                          (unique.imag != 0, complex)):
        if not subset.any():
            continue
        shifts = unique[subset] if dtype is complex else unique[subset].real
        stack = np.repeat(AB[np.newaxis].astype(dtype), shifts.size, axis=0)
        stack[:, diagonal, diagonal] -= shifts[:, np.newaxis]
        sigma[subset] = np.linalg.svd(stack, compute_uv=False)[:, -1]
    return sigma[inverse.ravel()] / scale


def _eigenvalue_argument(A, eigs):
    if eigs is None:
        return np.linalg.eigvals(A)
    return np.atleast_1d(np.asarray(eigs))


def pbh_margins(A, B, eigs=None):
    """Scaled PBH controllability margin of every eigenvalue of ``A``.

    Parameters
    ----------
    A : array_like, shape (n, n)
    B : array_like, shape (n, m)
    eigs : array_like, optional
        Eigenvalues at which to evaluate; default ``eigvals(A)``.

    Returns
    -------
    ndarray
        ``σ_min([A - λI, B]) / ||[A, B]||_2`` for each ``λ`` in ``eigs``
        (0 if ``[A, B]`` is zero).  A margin near zero means the mode is
        (nearly) uncontrollable.

    Examples
    --------
    >>> import numpy as np
    >>> from sdrectl.diagnostics import pbh_margins
    >>> margins = pbh_margins(np.diag([-1.0, 2.0]), [[0.0], [1.0]],
    ...                       eigs=[-1.0, 2.0])
    >>> float(margins[0]), bool(margins[1] > 0.1)
    (0.0, True)
    """
    A = _state_matrix(A)
    B = _input_matrix(A, B)
    return _scaled_pbh(np.hstack([A, B]), _eigenvalue_argument(A, eigs))


def pbh_observability_margins(A, C, eigs=None):
    """Scaled PBH observability margin ``σ_min([A - λI; C]) / ||[A; C]||_2``.

    Parameters
    ----------
    A : array_like, shape (n, n)
    C : array_like, shape (p, n)
    eigs : array_like, optional
        Eigenvalues at which to evaluate; default ``eigvals(A)``.

    Returns
    -------
    ndarray

    Examples
    --------
    >>> import numpy as np
    >>> from sdrectl.diagnostics import pbh_observability_margins
    >>> m = pbh_observability_margins(np.diag([1.0, 2.0]), [[0.0, 1.0]],
    ...                               eigs=[1.0, 2.0])
    >>> float(m[0])
    0.0
    """
    A = _state_matrix(A)
    C = _output_matrix(A, C)
    # [A - λI; C]' = [A' - λI, C'] has the same singular values.
    return _scaled_pbh(np.hstack([A.T, C.T]), _eigenvalue_argument(A, eigs))


def _nonstable_mask(eigs, A, tol, discrete):
    """Modes that are not asymptotically stable (up to ``tol``)."""
    if discrete:
        tol = math.sqrt(_EPS) if tol is None else tol
        return np.abs(eigs) >= 1.0 - tol
    tol = math.sqrt(_EPS) * np.linalg.norm(A) if tol is None else tol
    return eigs.real >= -tol


def _nonstable_modes(eigs, A, tol, discrete):
    return eigs[_nonstable_mask(eigs, A, tol, discrete)]


def _decide(margins, margin_tol):
    margin_tol = PBH_MARGIN_TOL if margin_tol is None else margin_tol
    margin = float(np.min(margins)) if margins.size else math.inf
    return margin > margin_tol, margin


def stabilizability(A, B, tol=None, *, discrete=False, margin_tol=None):
    """Test stabilizability of ``(A, B)`` by the scaled PBH test.

    Parameters
    ----------
    A : array_like, shape (n, n)
    B : array_like, shape (n, m)
    tol : float, optional
        Modes with ``Re λ >= -tol`` (continuous) or ``|λ| >= 1 - tol``
        (discrete) must be controllable.  Default ``sqrt(eps) ||A||_F``
        (continuous), ``sqrt(eps)`` (discrete).
    discrete : bool, optional
        Discrete-time test.
    margin_tol : float, optional
        Margins ``<= margin_tol`` count as uncontrollable; default
        :data:`PBH_MARGIN_TOL`.

    Returns
    -------
    stabilizable : bool
    margin : float
        Smallest scaled PBH margin over the modes that must be controlled
        (``inf`` if ``A`` has none).

    Examples
    --------
    >>> import numpy as np
    >>> from sdrectl.diagnostics import stabilizability
    >>> stabilizability(np.diag([1.0, -1.0]), [[0.0], [1.0]])
    (False, 0.0)
    >>> stabilizability(np.diag([-1.0, 1.0]), [[0.0], [1.0]])[0]
    True
    """
    A = _state_matrix(A)
    B = _input_matrix(A, B)
    modes = _nonstable_modes(np.linalg.eigvals(A), A, tol, discrete)
    return _decide(pbh_margins(A, B, modes), margin_tol)


def detectability(A, C, tol=None, *, discrete=False, margin_tol=None):
    """Test detectability of ``(C, A)`` by the scaled PBH test.

    Dual of :func:`stabilizability`: the margin is
    ``σ_min([A - λI; C]) / ||[A; C]||_2`` over the modes that are not
    asymptotically stable.

    Parameters
    ----------
    A : array_like, shape (n, n)
    C : array_like, shape (p, n)
    tol, discrete, margin_tol
        As for :func:`stabilizability`.

    Returns
    -------
    detectable : bool
    margin : float

    Examples
    --------
    >>> import numpy as np
    >>> from sdrectl.diagnostics import detectability
    >>> detectability(np.diag([1.0, -1.0]), [[0.0, 1.0]])
    (False, 0.0)
    """
    A = _state_matrix(A)
    C = _output_matrix(A, C)
    modes = _nonstable_modes(np.linalg.eigvals(A), A, tol, discrete)
    return _decide(pbh_observability_margins(A, C, modes), margin_tol)


def symmetric_sqrt(W):
    """Symmetric positive semidefinite square root of a weight matrix.

    Computed by ``eigh``; eigenvalues below ``n * eps * max eig`` (rounding
    noise, including negative ones) are clipped to zero, so the square root
    has the numerical null space of ``W``.

    Parameters
    ----------
    W : array_like, shape (n, n)
        Symmetric positive semidefinite matrix.

    Returns
    -------
    ndarray, shape (n, n)
        ``W^{1/2}`` with ``W^{1/2} W^{1/2} ≈ W``.

    Examples
    --------
    >>> import numpy as np
    >>> from sdrectl.diagnostics import symmetric_sqrt
    >>> symmetric_sqrt(np.diag([4.0, 0.0]))
    array([[2., 0.],
           [0., 0.]])
    """
    W = _as_real_matrix(W, "W")
    values, vectors = np.linalg.eigh(0.5 * (W + W.T))
    floor = W.shape[0] * _EPS * max(values[-1], 0.0)
    roots = np.sqrt(np.where(values > floor, values, 0.0))
    return (vectors * roots) @ vectors.T


# ---------------------------------------------------- pointwise diagnostics

@dataclass
class PointwiseDiagnostics:
    """Frozen-state diagnostics of one SDRE solve.

    Attributes
    ----------
    controllable : bool
        Controllable according to the orthogonal staircase.
    pbh_controllable : bool
        Controllable according to the scaled PBH test on every eigenvalue
        (cross-check of ``controllable``).
    controllable_dim : int
        Dimension of the controllable subspace (staircase).
    pbh_controllability_margin : float
        Smallest scaled PBH controllability margin over all eigenvalues.
    naive_rank : int
        Rank of the Krylov matrix (unreliable; for comparison only).
    stabilizable, stabilizability_margin
        See :func:`stabilizability`.
    detectable, detectability_margin
        See :func:`detectability`, for the pair ``(Q^{1/2}, A)``.
    riccati_residual : float
        Relative Riccati residual (NaN if unknown).
    min_damping : float
        Smallest damping ratio of the closed-loop eigenvalues (NaN if
        unknown).  Continuous: ``-Re λ / |λ|``; discrete: the same for
        ``s = log(z)`` (independent of the sample time); a pole at ``s = 0``
        has damping 0, a discrete pole at ``z = 0`` damping 1.
    max_cl_real : float
        Largest real part (continuous) or modulus (discrete) of the
        closed-loop eigenvalues (NaN if unknown).
    ok : bool
        Stabilizable, detectable, residual ``<= residual_tol`` (if known)
        and closed loop asymptotically stable (if known).
    discrete : bool
        Whether the discrete-time tests were used.
    margin_tol, residual_tol : float
        Tolerances used for ``ok``.
    """

    controllable: bool
    pbh_controllable: bool
    controllable_dim: int
    pbh_controllability_margin: float
    naive_rank: int
    stabilizable: bool
    stabilizability_margin: float
    detectable: bool
    detectability_margin: float
    riccati_residual: float
    min_damping: float
    max_cl_real: float
    ok: bool
    discrete: bool = False
    margin_tol: float = PBH_MARGIN_TOL
    residual_tol: float = RESIDUAL_TOL

    def as_dict(self):
        """Return the fields as a plain ``dict``."""
        return asdict(self)

    def failed_checks(self):
        """Describe, with figures, each check that makes ``ok`` False.

        Returns
        -------
        list of str
            Empty if ``ok``.
        """
        failed = []
        if not self.stabilizable:
            failed.append(f"not stabilizable (PBH margin "
                          f"{self.stabilizability_margin:.3g} <= "
                          f"{self.margin_tol:.3g})")
        if not self.detectable:
            failed.append(f"not detectable (PBH margin "
                          f"{self.detectability_margin:.3g} <= "
                          f"{self.margin_tol:.3g})")
        if self.riccati_residual > self.residual_tol:
            failed.append(f"Riccati residual {self.riccati_residual:.3g} > "
                          f"{self.residual_tol:.3g}")
        if not _closed_loop_ok(self.max_cl_real, self.discrete):
            what = "max |eig|" if self.discrete else "max Re eig"
            failed.append(f"closed loop not stable ({what} = "
                          f"{self.max_cl_real:.6g})")
        return failed


def _closed_loop_ok(max_cl_real, discrete):
    if math.isnan(max_cl_real):
        return True
    return max_cl_real < 1.0 if discrete else max_cl_real < 0.0


def _damping_ratios(eigs, discrete):
    if discrete:
        eigs = np.asarray(eigs, dtype=complex)
        ratios = np.ones(eigs.shape)            # z = 0: deadbeat
        nonzero = eigs != 0
        s = np.log(eigs[nonzero])
        magnitude = np.abs(s)
        ratios[nonzero] = np.where(magnitude > 0, -s.real / np.where(
            magnitude > 0, magnitude, 1.0), 0.0)
        return ratios
    magnitude = np.abs(eigs)
    safe = np.where(magnitude > 0, magnitude, 1.0)
    return np.where(magnitude > 0, -np.real(eigs) / safe, 0.0)


def _state_weight_factor(A, Qh_or_weight):
    """Return (output factor C, weight C'C) from a factor or a weight."""
    M = _as_real_matrix(Qh_or_weight, "Qh_or_weight")
    n = A.shape[0]
    is_weight = (M.shape == (n, n)
                 and np.linalg.norm(M - M.T) <= 1e-10 * np.linalg.norm(M))
    if is_weight:
        return symmetric_sqrt(M), 0.5 * (M + M.T)
    if M.shape[1] != n:
        raise SDREDimensionError(
            f"Qh_or_weight must be an {n} x {n} weight or a p x {n} factor, "
            f"got shape {M.shape}")
    return M, M.T @ M


def _closed_loop_figures(A, B, weight, X, R, cl_eigs, residual, discrete):
    """Residual and closed-loop eigenvalues from whatever was supplied."""
    if X is not None and R is not None and (residual is None
                                            or cl_eigs is None):
        R = _as_real_matrix(R, "R")
        X = _as_real_matrix(X, "X")
        n, m = B.shape
        if R.shape != (m, m) or X.shape != (n, n):
            raise SDREDimensionError(
                f"R must be {m}x{m} and X {n}x{n}, got {R.shape} and "
                f"{X.shape}")
        problem = _Problem(A, B, weight, R, np.zeros((n, m)), discrete)
        candidate = _gain_and_residual(problem, X)
        if residual is None:
            residual = candidate.residual
        if cl_eigs is None:
            cl_eigs = _closed_loop_eigenvalues(problem, candidate.K)
    residual = math.nan if residual is None else float(residual)
    return residual, cl_eigs


def pointwise_diagnostics(A, B, Qh_or_weight, *, X=None, R=None,
                          cl_eigs=None, residual=None, discrete=False,
                          tol=None, margin_tol=None,
                          residual_tol=RESIDUAL_TOL):
    """Frozen-state diagnostics of an SDRE solve at one state.

    Parameters
    ----------
    A : array_like, shape (n, n)
        Frozen state matrix ``A(x)``.
    B : array_like, shape (n, m)
        Frozen input matrix ``B(x)``.
    Qh_or_weight : array_like, shape (n, n) or (p, n)
        Either the state weight ``W = H'QH`` (any *symmetric* ``n x n``
        matrix is taken to be a weight; its square root is computed by
        :func:`symmetric_sqrt`) or an output factor ``C`` with ``W = C'C``.
        Detectability is tested for ``(W^{1/2}, A)`` or ``(C, A)``.
    X : array_like, shape (n, n), optional
        Riccati solution; with ``R`` it gives the residual (if ``residual``
        is not supplied) and the closed-loop eigenvalues (if ``cl_eigs`` is
        not supplied).
    R : array_like, shape (m, m), optional
        Input weight.
    cl_eigs : array_like, optional
        Closed-loop eigenvalues (e.g. ``RiccatiSolution.eigenvalues``).
    residual : float, optional
        Relative Riccati residual (e.g. ``RiccatiSolution.residual``).
    discrete : bool, optional
        Use discrete-time stability regions.
    tol : float, optional
        Mode-selection tolerance of :func:`stabilizability` and
        :func:`detectability`.
    margin_tol : float, optional
        PBH margin threshold (default :data:`PBH_MARGIN_TOL`).
    residual_tol : float, optional
        Largest residual for ``ok`` (default ``1e-8``).

    Returns
    -------
    PointwiseDiagnostics
        Unknown figures (no residual / eigenvalues available) are NaN and
        are not held against ``ok``.

    Examples
    --------
    >>> import numpy as np
    >>> from sdrectl.riccati import care
    >>> from sdrectl.diagnostics import pointwise_diagnostics
    >>> A, B = np.array([[0., 1.], [0., 0.]]), np.array([[0.], [1.]])
    >>> sol = care(A, B, np.eye(2), 1.0)
    >>> d = pointwise_diagnostics(A, B, np.eye(2), X=sol.X, R=1.0)
    >>> d.ok, d.controllable, d.controllable_dim
    (True, True, 2)
    >>> round(d.min_damping, 6)
    0.866025
    """
    A = _state_matrix(A)
    B = _input_matrix(A, B)
    n = A.shape[0]
    C, weight = _state_weight_factor(A, Qh_or_weight)
    margin_tol = PBH_MARGIN_TOL if margin_tol is None else float(margin_tol)

    eigs = np.linalg.eigvals(A)
    controllable_dim = controllability_staircase(A, B)
    margins = _scaled_pbh(np.hstack([A, B]), eigs)
    pbh_controllable, pbh_margin = _decide(margins, margin_tol)
    nonstable = _nonstable_mask(eigs, A, tol, discrete)
    stabilizable, stab_margin = _decide(margins[nonstable], margin_tol)
    detectable, det_margin = _decide(
        _scaled_pbh(np.hstack([A.T, C.T]), eigs[nonstable]), margin_tol)

    residual, cl_eigs = _closed_loop_figures(A, B, weight, X, R, cl_eigs,
                                             residual, discrete)
    if cl_eigs is None:
        min_damping = max_cl = math.nan
    else:
        cl_eigs = np.asarray(cl_eigs)
        min_damping = float(np.min(_damping_ratios(cl_eigs, discrete)))
        max_cl = float(np.max(np.abs(cl_eigs)) if discrete
                       else np.max(cl_eigs.real))

    ok = (stabilizable and detectable
          and not residual > residual_tol
          and _closed_loop_ok(max_cl, discrete))
    return PointwiseDiagnostics(
        controllable=controllable_dim == n,
        pbh_controllable=pbh_controllable,
        controllable_dim=controllable_dim,
        pbh_controllability_margin=pbh_margin,
        naive_rank=naive_controllability_rank(A, B),
        stabilizable=stabilizable,
        stabilizability_margin=stab_margin,
        detectable=detectable,
        detectability_margin=det_margin,
        riccati_residual=residual,
        min_damping=min_damping,
        max_cl_real=max_cl,
        ok=bool(ok),
        discrete=bool(discrete),
        margin_tol=margin_tol,
        residual_tol=float(residual_tol),
    )
