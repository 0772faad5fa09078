"""Pointwise (frozen-state) system-theoretic diagnostics for SDRE control.

An SDRE controller solves, at every state ``x``, the Riccati equation of the
frozen pair ``(A(x), B(x))``.  The solve only makes sense if that pair is
stabilizable and ``(Q(x)^{1/2}, A(x))`` is detectable; these functions test
both with numerically sound methods and report *margins*, not just yes/no,
and the margins *relative to their tolerance*.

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
The larger of two equivalent pairs (``balance=True``, the default)
    The raw margin above depends on units: scaling the weight factor ``C``
    (that is, ``Q``, which with ``R`` scaled alike does not change the
    controller) changes the detectability margin although detectability
    does not change, and on a model whose rows of ``[A, B]`` differ by
    orders of magnitude every raw margin is tiny.  The margin of a mode
    ``λ`` is therefore the larger of the margins of two pairs, each
    *exactly equivalent* to ``(A, B)`` (the same controllability, the same
    eigenvalues):

    1. the *normalised* pair ``[A, cB]``, ``c`` the one factor that gives
       ``||cB||_F = ||A||_F`` (``||cB||_F = 1`` if ``A = 0``): neither the
       units of the input nor the scale of the weight changes
       stabilizability or detectability, and the margin is the same for
       ``1e12 Q`` as for ``Q``.  The price: a pair whose whole ``B`` is
       tiny against ``A`` (a one-state plant with ``b = 1e-10``) reads as
       well stabilizable, which it is, with a huge gain; a *direction* that
       the input barely reaches still reads as a small margin;
    2. the normalised pair of its *balancing*, a diagonal similarity
       ``A ← D^{-1} A D``, ``B ← D^{-1} B`` (``C ← C D``) with powers of 10
       in ``D`` that makes the rows of ``[A, B]`` and the columns of
       ``[A; C]`` as close in norm as possible: SLICOT ``TB01ID`` (through
       slycot), or without slycot LAPACK's ``gebal`` scaling
       (:func:`scipy.linalg.matrix_balance`) of ``[[A, B], [0, 0]]``, whose
       zero rows leave the input columns alone.  It takes the units of
       the states out of the margin: on the paper's robot it is about
       0.05 where the raw one falls to 3e-7.  Left out where ``D = I``.

    Each margin is the relative distance, in a norm in which ``A`` and
    ``B`` weigh alike, from an equivalent pair to one in which ``λ`` is
    uncontrollable; so a margin above the tolerance proves the mode
    controllable, and the larger of two is as sound as either.  Why not
    the balanced pair alone (as before issue 19): a diagonal similarity
    changes ``σ_min``, and a state that ``A`` barely couples (an entry of
    ``1e-16``, or ``8e-55`` from a ``sin θ / θ`` term near an equilibrium)
    drives ``D`` to extremes that shrink rows of ``B = I`` to ``1e-27``,
    a rank drop the pair does not have.  The normalised pair cannot
    manufacture one: ``σ_min([A - λI, cB]) >= σ_min(cB)``, so for a square
    ``B`` the margin is at least ``1 / (cond(B) sqrt(n + 1))`` for every
    ``A`` and ``λ`` (``1/sqrt(n + 1)`` for ``B = I``).

    Invariances (up to rounding): the margin does not change when ``B``
    (or ``C``) is scaled by any factor, or ``A`` and ``B`` jointly.  The
    normalised margin is moreover invariant under an orthogonal change of
    states (``Q' A Q``, ``Q' B``) or of inputs (``B V``), and the balanced
    one takes much of a diagonal rescaling of the states out (within a
    factor 10 in the tests, against 1e-3 and less raw).  Both pairs are scaled
    by powers of 2 (exact) to entries of at most about 1 before any norm,
    balancing or singular value is computed, so entries anywhere between
    ``1e-300`` and ``1e300`` neither overflow nor underflow, and the
    balancing never sees NaN.

    ``balance=False`` gives the raw margin of the definition above (of the
    pair scaled by one power of 2, which does not change it).
Orthogonal staircase
    :func:`controllability_staircase` reduces ``(A, B)`` by orthogonal
    similarity to the controllability staircase form (SLICOT ``AB01ND``
    through slycot, otherwise an SVD-based staircase in NumPy); it is
    backward stable, unlike the rank of the Krylov matrix
    ``[B, AB, ..., A^{n-1}B]`` computed by :func:`naive_controllability_rank`.

Levels of :func:`pointwise_diagnostics`
---------------------------------------
``'lean'`` (the default, ``sdrectl.config.defaults['diagnostics.level']``)
    the staircase, the PBH test on the modes that are not asymptotically
    stable only (stabilizability and detectability), the Riccati residual and
    the closed-loop damping; cheap enough to run at every SDRE step.
``'full'``
    adds the naive Krylov rank and the PBH test on every eigenvalue
    (``pbh_controllable``, ``pbh_controllability_margin``).  At level
    ``'lean'`` those fields are ``None``, NaN and -1.

Decision tolerances
-------------------
All defaults live in :data:`sdrectl.config.defaults` and are read when a
function is called.

* A mode counts as "not asymptotically stable" (and must be controllable for
  stabilizability) if ``Re λ >= -tol`` (continuous) or ``|λ| >= 1 - tol``
  (discrete).  Default ``tol``: ``sqrt(eps) * ||A||_F`` (continuous),
  ``sqrt(eps)`` (discrete).
* A scaled PBH margin counts as zero if it is ``<= margin_tol``, default
  ``1e-8`` (:data:`PBH_MARGIN_TOL`, about ``sqrt(eps)``): the error of a
  computed eigenvalue of condition number ``κ`` is about ``κ eps ||A||``, so
  smaller margins cannot be told apart from an exactly uncontrollable mode.
  The ratios ``margin / margin_tol`` say how far from that line a state is.
* A closed loop whose smallest damping ratio is below ``damping_tol``
  (default ``0.05``) is flagged ``lightly_damped``.
"""

import math
from dataclasses import dataclass, fields
from typing import Optional

import numpy as np
import scipy.linalg
import scipy.linalg.lapack

from . import config
from ._typing import ArrayLike, FloatArray
from .exceptions import SDREArgumentError, SDREDimensionError
from ._linalg import (COMPILED_DEFAULT, HAVE_NUMBA, _as_real_matrix,
                      _closed_loop_eigenvalues, _gain_and_residual, _Problem,
                      slycot)

__all__ = [
    "PBH_MARGIN_TOL",
    "LEVELS",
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

#: Package default of ``margin_tol``: scaled PBH margins at or below it
#: count as zero (the current default is
#: ``config.defaults['diagnostics.margin_tol']``).
PBH_MARGIN_TOL = 1e-8

#: Package default relative residual above which a Riccati solution is not ok.
RESIDUAL_TOL = 1e-8

#: Package default damping ratio below which a closed loop is lightly damped.
DAMPING_TOL = 0.05

#: Levels of :func:`pointwise_diagnostics`.
LEVELS = ("lean", "full")

_EPS = np.finfo(float).eps

#: Compute the figures of :func:`pointwise_diagnostics` in one numba kernel
#: (:mod:`sdrectl._numba_diagnostics`), and the margins of
#: :func:`stabilizability`, :func:`detectability`, :func:`pbh_margins` and
#: :func:`pbh_observability_margins` likewise: eigenvalues by a plain-loop
#: port of ``dgeev`` (``pbh_margins`` without `eigs`: ``dgeev`` itself, for
#: numpy's order), the same SLICOT ``AB01ND`` call, ``TB01ID`` ported loop
#: for loop, and the PBH singular values by a compiled bidiagonalisation
#: and a verified Laguerre iteration instead of ``gesdd``; margins agree
#: with the numpy/SLICOT path to rounding (about ``eps ||[A, B]||_2``
#: absolute), decisions are the same.  Default: if numba is installed,
#: unless ``SDRECTL_COMPILED=0``.  False: the numpy/SLICOT path, which
#: stays the reference.
COMPILED = COMPILED_DEFAULT

# LAPACK's divide-and-conquer SVD without NumPy's per-call overhead (the
# diagnostics run at every SDRE step): index 0 real, 1 complex.
_GESDD = scipy.linalg.lapack.get_lapack_funcs(
    "gesdd", dtype=np.float64), scipy.linalg.lapack.get_lapack_funcs(
    "gesdd", dtype=np.complex128)

#: Relative tolerance of symmetry and semidefiniteness in
#: :func:`symmetric_sqrt`, the same as ``sdrectl.riccati.SYMMETRY_RTOL``
#: (this module cannot import riccati, which imports it).
_WEIGHT_RTOL = 1e-10


# ---------------------------------------------------------------- validation

def _state_matrix(A):
    A = _as_real_matrix(A, "A")
    if A.shape[0] != A.shape[1] or A.shape[0] == 0:
        raise SDREDimensionError(
            f"A must be square n x n with n >= 1; received shape {A.shape}")
    return A


def _input_matrix(A, B):
    B = _as_real_matrix(B, "B")
    n = A.shape[0]
    if B.shape[0] != n:
        raise SDREDimensionError(
            f"B must be {n} x m (rows = number of states of A), "
            f"received shape {B.shape}")
    return B


def _output_matrix(A, C):
    C = _as_real_matrix(C, "C")
    n = A.shape[0]
    if C.shape[1] != n:
        raise SDREDimensionError(
            f"C must be p x {n} (columns = number of states of A), "
            f"received shape {C.shape}")
    return C


# Values given explicitly and accepted, by (name, type, value): a controller
# passes the same residual_tol and level at every step.  The validators are
# pure, and a refused value is never stored (nor is NaN, which is refused).
_ACCEPTED: dict = {}


def _setting(name, value):
    """`value`, checked, or the current default of ``diagnostics.<name>``
    (checked when it was set: :data:`sdrectl.config.defaults` refuses bad
    values)."""
    key = "diagnostics." + name
    if value is None:
        return config.defaults[key]
    try:
        return _ACCEPTED[name, type(value), value]
    except (KeyError, TypeError):       # not seen, or unhashable
        pass
    checked = config._ENTRIES[key][1](name, value)
    if len(_ACCEPTED) < 64:
        try:
            _ACCEPTED[name, type(value), value] = checked
        except TypeError:
            pass
    return checked


_KERNELS = None


def _kernels():
    """:mod:`sdrectl._numba_diagnostics`, imported at first use (it imports
    numba)."""
    global _KERNELS
    if _KERNELS is None:
        from . import _numba_diagnostics
        _KERNELS = _numba_diagnostics
    return _KERNELS


def _precompile():
    """Compile (or load from numba's cache) the diagnostics kernels now if
    they are on, e.g. before a simulation or its workers start, so that
    the cost does not land in the first logged SDRE step."""
    if _use_kernels():
        _kernels().precompile()


def _pair_unchanged(A, B):
    """``(A, B)`` validated as :func:`_state_matrix` and :func:`_input_matrix`
    do, without their copies when both are float arrays already (nothing
    below writes to them)."""
    if (type(A) is np.ndarray and type(B) is np.ndarray
            and A.dtype == np.float64 and B.dtype == np.float64
            and A.ndim == 2 and B.ndim == 2 and A.shape[0] == A.shape[1]
            and A.shape[0] == B.shape[0] and A.shape[0] > 0):
        if COMPILED and HAVE_NUMBA:
            if _kernels().all_finite(A, B):
                return A, B
        elif np.isfinite(A).all() and np.isfinite(B).all():
            return A, B
    A = _state_matrix(A)
    return A, _input_matrix(A, B)


def _use_kernels():
    """Whether the compiled figures are on (numba, slycot, COMPILED)."""
    return COMPILED and HAVE_NUMBA and slycot is not None


def _mode_tol(tol):
    """The mode tolerance `tol` of :func:`stabilizability`, checked: None
    (the default) or a number ``>= 0`` (``inf``: every mode is tested)."""
    if tol is None:
        return None
    try:
        value = float(tol)
    except (TypeError, ValueError):
        value = math.nan
    if isinstance(tol, bool) or not value >= 0.0:
        raise SDREArgumentError(
            f"tol must be None or a number >= 0 (modes with Re λ >= -tol, "
            f"discrete |λ| >= 1 - tol, must be controllable); received "
            f"{tol!r}")
    return value


def _plain_tol(tol):
    """A mode tolerance the kernels take as it is (None, int or float)."""
    return tol is None or (isinstance(tol, (int, float))
                           and not isinstance(tol, bool))


def _compiled_margins(A, F, eigs, balance):
    """:func:`_scaled_pbh` of the pair ``[A, F]`` by the kernels, at `eigs`
    (None: the eigenvalues of `A`), or None where the reference must answer
    (odd or non-finite `eigs`, a LAPACK failure, a non-finite margin)."""
    kernels = _kernels()
    A, F = np.ascontiguousarray(A), np.ascontiguousarray(F)
    if eigs is None:
        status, margins = kernels.margins(A, A, F, bool(balance))
        if status != 0:
            return None
    else:
        if eigs.dtype.kind not in "biufc" or eigs.size == 0 \
                or not np.isfinite(eigs).all():
            return None
        margins = kernels.margins_at(
            A, F, np.ascontiguousarray(eigs.ravel(), dtype=np.complex128),
            bool(balance)).reshape(eigs.shape)
    return margins if np.isfinite(margins).all() else None


def _compiled_nonstable_margin(A, Apair, F, tol, discrete, balance):
    """``_decide(_nonstable_margins(...))[1]`` by the kernels, eigenvalues of
    `A` and the pair ``[Apair, F]``; None where the reference must answer."""
    if not _plain_tol(tol):
        return None
    status, margin = _kernels().nonstable_margin(
        np.ascontiguousarray(A), np.ascontiguousarray(Apair),
        np.ascontiguousarray(F), 0.0 if tol is None else float(tol),
        tol is None, bool(discrete), bool(balance))
    if status != 0 or math.isnan(margin):
        return None
    return float(margin)


# ----------------------------------------------------------- controllability

def naive_controllability_rank(A: ArrayLike, B: ArrayLike, tol: Optional[float] = None
                               ) -> int:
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
    with np.errstate(over="ignore", invalid="ignore"):
        for _ in range(A.shape[0] - 1):
            blocks.append(A @ blocks[-1])
    krylov = np.hstack(blocks)
    if not np.isfinite(krylov).all():
        raise SDREArgumentError(
            f"the Krylov matrix [B, AB, ..., A^{A.shape[0] - 1} B] of the "
            f"naive controllability rank overflows (max |A_ij| = "
            f"{np.max(np.abs(A)):.3g}, max |B_ij| = {np.max(np.abs(B)):.3g}); "
            f"the staircase and the PBH margins, which level 'lean' "
            f"computes, do not need it")
    return int(np.linalg.matrix_rank(krylov, tol=tol))


def _staircase_slicot(A, B, tol):
    n, m = B.shape
    result = slycot.ab01nd(n, m, np.array(A, order="F"),
                           np.array(B, order="F"), jobz="N", tol=tol)
    return int(result[2])


def _staircase_numpy(A, B, tol):
    """SVD staircase; rank decisions relative to ||B||_F, then ||A||_F."""
    n = A.shape[0]
    # Powers of 2, exact: (2^a A, 2^b B) has the same controllable
    # subspace, and the rank decisions are relative to ||B|| and ||A||.
    A = np.ldexp(A, -_exponent(A))
    block = np.ldexp(B, -_exponent(B))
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


def _rank_tol(tol):
    """`tol` of :func:`controllability_staircase`, checked."""
    try:
        value = float(tol)
    except (TypeError, ValueError):
        value = math.nan
    if not 0.0 <= value < 1.0 or isinstance(tol, bool):
        raise SDREArgumentError(
            f"tol must be a number in [0, 1) (a reciprocal condition "
            f"number); received {tol!r}")
    return value


def controllability_staircase(A: ArrayLike, B: ArrayLike, tol: Optional[float] = None
                              ) -> int:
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
        Default ``n * n * eps``, SLICOT's default.  A number in ``[0, 1)``:
        a reciprocal condition number is at most 1 (and SLICOT ends the
        process on a larger one).

    Returns
    -------
    int
        Dimension of the controllable subspace (``n`` iff controllable).

    Raises
    ------
    SDREArgumentError
        If `tol` is not a number in ``[0, 1)``.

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
    tol = n * n * _EPS if tol is None else _rank_tol(tol)
    if m == 0 or not np.any(B):
        return 0
    if slycot is not None:
        return _staircase_slicot(A, B, tol)
    return _staircase_numpy(A, B, tol)


# ------------------------------------------------------------ scaled PBH

def _exponent(M):
    """The ``e`` with ``max |M_ij| 2^-e`` in ``[0.5, 1)`` (0 if ``M = 0``)."""
    largest = float(np.max(np.abs(M))) if M.size else 0.0
    return math.frexp(largest)[1] if largest > 0 else 0


def _safe_frobenius(M):
    """``||M||_F`` without overflow or underflow of the squares."""
    e = _exponent(M)
    return math.ldexp(float(np.linalg.norm(np.ldexp(M, -e))), e)


def _unit_pair(A, F):
    """``(e, Â, F̂)``: ``Â = 2^-e A`` with ``max |Â_ij|`` in ``[0.5, 1)``
    and ``F̂ = c F`` with ``||F̂||_F = ||Â||_F`` (1 if ``A = 0``); so
    ``2^e [Â, F̂]`` is the pair with ``F`` normalised to ``||A||_F``.  The
    powers of 2 are exact, and no norm is taken of an entry beyond 1."""
    e = _exponent(A)
    Ah = np.ldexp(A, -e)
    e_f = _exponent(F)
    if e_f == 0 and not np.any(F):
        return e, Ah, F
    Fh = np.ldexp(F, -e_f)
    norm_a = float(np.linalg.norm(Ah))
    return e, Ah, Fh * ((norm_a if norm_a > 0 else 1.0)
                        / float(np.linalg.norm(Fh)))


def _balanced(A, F):
    """``(D^{-1} A D, D^{-1} F)`` with ``D`` balancing ``[A, F]`` (TB01ID),
    or None if ``D = I``.  `A`, `F` are finite with entries at most about 1
    (a :func:`_unit_pair`), so no sum in the balancing overflows."""
    n, k = F.shape
    if not (np.isfinite(A).all() and np.isfinite(F).all()):
        return None        # not for finite data; TB01ID would loop on NaN
    if slycot is not None:
        _, Ab, Fb, _, scale = slycot.tb01id(
            n, k, 1, 0.0, np.array(A, order="F"), np.array(F, order="F"),
            np.zeros((1, n), order="F"), job="B")
        return None if np.all(scale == 1.0) else (Ab, Fb)
    padded = np.zeros((n + k, n + k))
    padded[:n, :n], padded[:n, n:] = A, F
    _, (scale, _) = scipy.linalg.matrix_balance(padded, permute=False,
                                                separate=True)
    if np.all(scale == 1.0):
        return None
    d, e = scale[:n], scale[n:]
    return A * (d[np.newaxis, :] / d[:, np.newaxis]), \
        F * (e[np.newaxis, :] / d[:, np.newaxis])


def _pbh_pairs(A, F, balance):
    """The pairs ``[A, F]`` whose margins the PBH test takes, each as
    ``(e, 2^-e [A', F'])`` with entries at most about 1.

    ``balance=False``: the raw pair, ``A`` and ``F`` scaled by one power of
    2.  ``balance=True``: the *normalised* pair (``F`` scaled to ``||F||_F
    = ||A||_F``) and, unless the balancing is the identity, the normalised
    pair of its TB01ID balancing; the margin of a mode is the larger of
    the two (see the module notes for why this cannot manufacture a rank
    drop)."""
    if not balance:
        e = max(_exponent(A), _exponent(F))
        return [(e, np.hstack([np.ldexp(A, -e), np.ldexp(F, -e)]))]
    e, Ah, Fh = _unit_pair(A, F)
    pairs = [(e, np.hstack([Ah, Fh]))]
    if Fh.size and np.any(Fh):
        balanced = _balanced(Ah, Fh)
        if balanced is not None:
            e_b, Ab, Fb = _unit_pair(*balanced)
            pairs.append((e + e_b, np.hstack([Ab, Fb])))
    return pairs


def _pbh_pair(A, F, balance):
    """``2^-e [A', F']`` of the last of :func:`_pbh_pairs` (the balanced
    pair if there is one)."""
    return _pbh_pairs(A, F, balance)[-1][1]


def _singular_values(M):
    _, sigma, _, info = _GESDD[np.iscomplexobj(M)](M, compute_uv=0)
    if info != 0:                  # not seen in practice; NumPy raises
        return np.linalg.svd(M, compute_uv=False)
    return sigma


def _scaled_pbh(AB, eigs):
    """``σ_min(AB - λ [I, 0]) / ||AB||_2`` for every ``λ`` (real AB)."""
    margins = np.zeros(eigs.shape)
    if eigs.size == 0:
        return margins
    scale = float(_singular_values(AB)[0])
    if scale == 0:
        return margins
    shift = np.eye(*AB.shape)
    done = {}
    for i, lam in enumerate(eigs.ravel()):
        # For real AB the margins of λ and conj(λ) coincide: evaluate each
        # conjugate pair once, and real eigenvalues in real arithmetic.
        key = (float(lam.real), abs(float(lam.imag)))
        if key not in done:
            lam = key[0] if key[1] == 0 else complex(*key)
            done[key] = float(_singular_values(AB - lam * shift)[-1])
        margins.flat[i] = done[key] / scale
    return margins


def _scaled_eigenvalues(eigs, e):
    """``2^-e eigs``, exactly (``eigs`` complex or real)."""
    if np.iscomplexobj(eigs):
        scaled = np.empty(eigs.shape, dtype=complex)
        scaled.real = np.ldexp(eigs.real, -e)
        scaled.imag = np.ldexp(eigs.imag, -e)
        return scaled
    return np.ldexp(np.asarray(eigs, dtype=float), -e)


def _pbh_margins(A, F, eigs, balance):
    """The PBH margins of ``(A, F)`` at `eigs`: for each ``λ`` the largest
    over :func:`_pbh_pairs` of ``σ_min([A' - λ'I, F']) / ||[A', F']||_2``
    (``λ' = 2^-e λ``)."""
    margins = None
    for e, AF in _pbh_pairs(A, F, balance):
        these = _scaled_pbh(AF, _scaled_eigenvalues(eigs, e))
        margins = these if margins is None else np.maximum(margins, these)
    return margins


def _eigenvalue_argument(A, eigs):
    if eigs is None:
        return np.linalg.eigvals(A)
    try:
        values = np.atleast_1d(np.asarray(eigs))
    except (TypeError, ValueError):
        values = np.array([object()])
    if values.dtype.kind not in "biufc":
        raise SDREArgumentError(
            f"eigs must be an array of numbers (the eigenvalues at which to "
            f"evaluate the margins); received {eigs!r}")
    if not np.isfinite(values).all():
        raise SDREArgumentError(
            f"eigs must be finite; received {eigs!r}")
    return values


def pbh_margins(A: ArrayLike, B: ArrayLike, eigs: Optional[ArrayLike] = None, *,
                balance: Optional[bool] = None) -> FloatArray:
    """Scaled PBH controllability margin of every eigenvalue of ``A``.

    Parameters
    ----------
    A : array_like, shape (n, n)
    B : array_like, shape (n, m)
    eigs : array_like, optional
        Eigenvalues at which to evaluate; default ``eigvals(A)``.
    balance : bool, optional
        Take the larger of the margins of the normalised pair (``B`` scaled
        to ``||B||_F = ||A||_F``) and of its balancing (see the module
        notes), so that the margin depends neither on the units of the
        input nor, much, on a scaling of the states.  Default
        ``config.defaults['diagnostics.balance']`` (True).

    Returns
    -------
    ndarray
        ``σ_min([A - λI, B]) / ||[A, B]||_2`` for each ``λ`` in ``eigs``
        (0 if ``[A, B]`` is zero): unless ``balance=False``, the larger of
        its values for the normalised pair and its balancing.  A margin
        near zero means the mode is (nearly) uncontrollable.

    Raises
    ------
    SDREArgumentError
        If `eigs` holds anything but finite numbers.

    Examples
    --------
    >>> import numpy as np
    >>> from sdrectl.diagnostics import pbh_margins
    >>> margins = pbh_margins(np.diag([-1.0, 2.0]), [[0.0], [1.0]],
    ...                       eigs=[-1.0, 2.0])
    >>> float(margins[0]), bool(margins[1] > 0.1)
    (0.0, True)

    The margin does not depend on the units of the input:

    >>> A, B = np.array([[0., 1.], [-1., 0.]]), np.array([[0.], [1.]])
    >>> bool(np.allclose(pbh_margins(A, 1e6 * B), pbh_margins(A, B)))
    True
    """
    A = _state_matrix(A)
    B = _input_matrix(A, B)
    balance = _setting("balance", balance)
    if _use_kernels():
        margins = _compiled_margins(
            A, B, None if eigs is None else _eigenvalue_argument(A, eigs),
            balance)
        if margins is not None:
            return margins
    return _pbh_margins(A, B, _eigenvalue_argument(A, eigs), balance)


def pbh_observability_margins(A: ArrayLike, C: ArrayLike, eigs: Optional[ArrayLike] = None,
                              *, balance: Optional[bool] = None) -> FloatArray:
    """Scaled PBH observability margin ``σ_min([A - λI; C]) / ||[A; C]||_2``.

    Parameters
    ----------
    A : array_like, shape (n, n)
    C : array_like, shape (p, n)
    eigs : array_like, optional
        Eigenvalues at which to evaluate; default ``eigvals(A)``.
    balance : bool, optional
        The larger of the margins of the normalised pair (``C`` scaled to
        ``||C||_F = ||A||_F``) and of its balancing (default True), so that
        the margin does not depend on the scale of ``C`` (of the weight
        ``Q``).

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

    The margin does not depend on the scale of the weight:

    >>> A, C = np.array([[0., 1.], [2., 0.]]), np.array([[1., 0.]])
    >>> bool(np.allclose(pbh_observability_margins(A, 1e6 * C),
    ...                  pbh_observability_margins(A, C)))
    True
    """
    A = _state_matrix(A)
    C = _output_matrix(A, C)
    balance = _setting("balance", balance)
    # [A - λI; C]' = [A' - λI, C'] has the same singular values, and a
    # similarity that balances (A', C') balances (A, C).
    if _use_kernels():
        # the eigenvalues of A, not of A' (dgeev may round them otherwise)
        margins = _compiled_margins(
            A.T, C.T, _eigenvalue_argument(A, eigs), balance)
        if margins is not None:
            return margins
    return _pbh_margins(A.T, C.T, _eigenvalue_argument(A, eigs), balance)


def _nonstable_mask(eigs, A, tol, discrete):
    """Modes that are not asymptotically stable (up to ``tol``)."""
    if discrete:
        tol = math.sqrt(_EPS) if tol is None else tol
        return np.abs(eigs) >= 1.0 - tol
    tol = math.sqrt(_EPS) * _safe_frobenius(A) if tol is None else tol
    return eigs.real >= -tol


def _nonstable_modes(eigs, A, tol, discrete):
    return eigs[_nonstable_mask(eigs, A, tol, discrete)]


def _decide(margins, margin_tol):
    margin = float(np.min(margins)) if margins.size else math.inf
    return margin > margin_tol, margin


def _nonstable_margins(A, F, eigs, balance):
    """PBH margins of the pair ``[A, F]`` at `eigs` (nothing to do if none)."""
    if eigs.size == 0:
        return np.zeros(0)
    return _pbh_margins(A, F, eigs, balance)


def stabilizability(A: ArrayLike, B: ArrayLike, tol: Optional[float] = None, *,
                    discrete: bool = False, margin_tol: Optional[float] = None,
                    balance: Optional[bool] = None) -> tuple[bool, float]:
    """Test stabilizability of ``(A, B)`` by the scaled PBH test.

    Parameters
    ----------
    A : array_like, shape (n, n)
    B : array_like, shape (n, m)
    tol : float, optional
        Modes with ``Re λ >= -tol`` (continuous) or ``|λ| >= 1 - tol``
        (discrete) must be controllable: None or a number ``>= 0``
        (``inf``: every mode).  Default ``sqrt(eps) ||A||_F``
        (continuous), ``sqrt(eps)`` (discrete).
    discrete : bool, optional
        Discrete-time test.
    margin_tol : float, optional
        Margins ``<= margin_tol`` count as uncontrollable; default
        ``config.defaults['diagnostics.margin_tol']`` (1e-8).
    balance : bool, optional
        The larger of the normalised and the balanced pair's margins
        (default True, see :func:`pbh_margins`).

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
    tol = _mode_tol(tol)
    balance = _setting("balance", balance)
    margin_tol = _setting("margin_tol", margin_tol)
    margin = None
    if _use_kernels():
        margin = _compiled_nonstable_margin(A, A, B, tol, discrete, balance)
    if margin is None:
        modes = _nonstable_modes(np.linalg.eigvals(A), A, tol, discrete)
        margin = _decide(_nonstable_margins(A, B, modes, balance), 0.0)[1]
    return margin > margin_tol, margin


def detectability(A: ArrayLike, C: ArrayLike, tol: Optional[float] = None, *,
                  discrete: bool = False, margin_tol: Optional[float] = None,
                  balance: Optional[bool] = None) -> tuple[bool, float]:
    """Test detectability of ``(C, A)`` by the scaled PBH test.

    Dual of :func:`stabilizability`: the margin is
    ``σ_min([A - λI; C]) / ||[A; C]||_2`` over the modes that are not
    asymptotically stable, by default of the normalised and balanced pair
    (:func:`pbh_observability_margins`), so that it does not change when
    ``C`` (the weight) is scaled.

    Parameters
    ----------
    A : array_like, shape (n, n)
    C : array_like, shape (p, n)
    tol, discrete, margin_tol, balance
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
    tol = _mode_tol(tol)
    balance = _setting("balance", balance)
    margin_tol = _setting("margin_tol", margin_tol)
    margin = None
    if _use_kernels():
        margin = _compiled_nonstable_margin(A, A.T, C.T, tol, discrete,
                                            balance)
    if margin is None:
        modes = _nonstable_modes(np.linalg.eigvals(A), A, tol, discrete)
        margin = _decide(_nonstable_margins(A.T, C.T, modes, balance),
                         0.0)[1]
    return margin > margin_tol, margin


def symmetric_sqrt(W: ArrayLike) -> FloatArray:
    """Symmetric positive semidefinite square root of a weight matrix.

    Computed by ``eigh``.  Eigenvalues whose magnitude is rounding noise
    (below ``1e-10`` times the largest, the tolerance with which
    :func:`sdrectl.care` accepts a semidefinite weight) are set to zero, so
    the square root has the numerical null space of ``W``.  A matrix that is
    not symmetric or has a clearly negative eigenvalue is refused: clipping
    it would silently test a different weight.

    Parameters
    ----------
    W : array_like, shape (n, n)
        Symmetric positive semidefinite matrix.

    Returns
    -------
    ndarray, shape (n, n)
        ``W^{1/2}`` with ``W^{1/2} W^{1/2} ≈ W``.

    Raises
    ------
    SDREDimensionError
        If `W` is not square.
    SDREArgumentError
        If `W` is not symmetric, or is indefinite (an eigenvalue below
        ``-1e-10`` times the largest magnitude).

    Examples
    --------
    >>> import numpy as np
    >>> from sdrectl.diagnostics import symmetric_sqrt
    >>> symmetric_sqrt(np.diag([4.0, 0.0]))
    array([[2., 0.],
           [0., 0.]])
    >>> symmetric_sqrt(np.diag([4.0, -1.0]))
    Traceback (most recent call last):
    ...
    sdrectl.exceptions.SDREArgumentError: W must be positive semidefinite; its smallest eigenvalue is -1 (largest magnitude 4)
    """
    W = _as_real_matrix(W, "W")
    if W.shape[0] != W.shape[1]:
        raise SDREDimensionError(f"W must be square; received shape {W.shape}")
    size = np.linalg.norm(W)
    if np.linalg.norm(W - W.T) > _WEIGHT_RTOL * size:
        raise SDREArgumentError(
            f"W must be symmetric; ||W - W'||_F / ||W||_F = "
            f"{np.linalg.norm(W - W.T) / size:.3g}")
    values, vectors = np.linalg.eigh(0.5 * (W + W.T))
    largest = float(np.max(np.abs(values))) if values.size else 0.0
    if values.size and values[0] < -_WEIGHT_RTOL * largest:
        raise SDREArgumentError(
            f"W must be positive semidefinite; its smallest eigenvalue is "
            f"{values[0]:.6g} (largest magnitude {largest:.6g})")
    floor = max(W.shape[0] * _EPS, _WEIGHT_RTOL) * largest
    roots = np.sqrt(np.where(values > floor, values, 0.0))
    return (vectors * roots) @ vectors.T


# ---------------------------------------------------- pointwise diagnostics

_NAN = float("nan")


@dataclass
class PointwiseDiagnostics:
    """Frozen-state diagnostics of one SDRE solve.

    Attributes
    ----------
    controllable : bool
        Controllable according to the orthogonal staircase.
    pbh_controllable : bool or None
        Controllable according to the scaled PBH test on every eigenvalue
        (cross-check of ``controllable``); None at level ``'lean'``.
    controllable_dim : int
        Dimension of the controllable subspace (staircase).
    pbh_controllability_margin : float
        Smallest scaled PBH controllability margin over all eigenvalues
        (NaN at level ``'lean'``).
    naive_rank : int
        Rank of the Krylov matrix (unreliable; for comparison only); -1 at
        level ``'lean'``.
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
        and closed loop asymptotically stable (if known).  The figures not
        computed at level ``'lean'`` and the ``lightly_damped`` flag do not
        count.
    discrete : bool
        Whether the discrete-time tests were used.
    margin_tol, residual_tol : float
        Tolerances used for ``ok``.
    stabilizability_ratio, detectability_ratio : float
        ``margin / margin_tol``: how far above the decision line the margin
        is (a ratio of 27 is 27 times the tolerance, not "well above" it);
        ``inf`` if no mode needs the test, NaN if unknown.
    lightly_damped : bool
        ``min_damping < damping_tol`` (False if the damping is unknown).  A
        warning, reported by :meth:`flags`; it does not make ``ok`` False,
        because the solve is valid and the frozen loop stable: light
        damping is a property of the weights (and of an elastic plant whose
        flexible modes are not weighted), which the user may well accept,
        while ``ok`` decides whether the control may be applied at all.
    damping_tol : float
        Threshold of ``lightly_damped``.
    level : str
        ``'lean'`` or ``'full'``: which checks were run.
    nonstable_modes : int
        Number of eigenvalues of ``A`` with ``Re λ >= -tol`` (discrete
        ``|λ| >= 1 - tol``), the modes that stabilizability and
        detectability test (-1 if unknown).  When a mode crosses that line
        the margins jump: they are minima over a different set of modes.
    """

    controllable: bool
    pbh_controllable: Optional[bool]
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
    stabilizability_ratio: float = _NAN
    detectability_ratio: float = _NAN
    lightly_damped: bool = False
    damping_tol: float = DAMPING_TOL
    level: str = "full"
    nonstable_modes: int = -1

    def as_dict(self) -> dict[str, object]:
        """Return the fields as a plain ``dict``.

        Shallow (every field is a scalar): ``dataclasses.asdict`` deep-copies
        and cost a fifth of a logged SDRE step.
        """
        values = self.__dict__
        if tuple(values) == _FIELD_NAMES:   # the fields, in order, only
            return dict(values)
        return {name: getattr(self, name) for name in _FIELD_NAMES}

    def failed_checks(self) -> list[str]:
        """Describe, with figures, each check that makes ``ok`` False.

        Returns
        -------
        list of str
            Empty if ``ok``.
        """
        failed = []
        # a NaN margin: no test ran (the record of a state at which the
        # frozen pair could not be formed); a computed margin is a number
        # or inf
        if not self.stabilizable:
            failed.append(
                "stabilizability not tested (no frozen pair)"
                if math.isnan(self.stabilizability_margin) else
                f"not stabilizable (PBH margin "
                f"{self.stabilizability_margin:.3g} <= {self.margin_tol:.3g})")
        if not self.detectable:
            failed.append(
                "detectability not tested (no frozen pair)"
                if math.isnan(self.detectability_margin) else
                f"not detectable (PBH margin "
                f"{self.detectability_margin:.3g} <= {self.margin_tol:.3g})")
        if self.riccati_residual > self.residual_tol:
            failed.append(f"Riccati residual {self.riccati_residual:.3g} > "
                          f"{self.residual_tol:.3g}")
        if not _closed_loop_ok(self.max_cl_real, self.discrete):
            what = "max |eig|" if self.discrete else "max Re eig"
            failed.append(f"closed loop not stable ({what} = "
                          f"{self.max_cl_real:.6g})")
        return failed

    def flags(self) -> list[str]:
        """Describe each warning-level finding (these do not affect ``ok``).

        Returns
        -------
        list of str
            Today: the ``lightly_damped`` flag with its figures.

        Examples
        --------
        >>> import numpy as np
        >>> from sdrectl.diagnostics import pointwise_diagnostics
        >>> d = pointwise_diagnostics(-np.eye(2), np.eye(2), np.eye(2),
        ...                           cl_eigs=np.array([-0.01 + 1j,
        ...                                             -0.01 - 1j]))
        >>> d.ok, d.flags()
        (True, ['lightly damped closed loop (min damping ratio 0.01 < 0.05)'])
        """
        found = []
        if self.lightly_damped:
            found.append(f"lightly damped closed loop (min damping ratio "
                         f"{self.min_damping:.3g} < {self.damping_tol:.3g})")
        return found


_FIELD_NAMES = tuple(f.name for f in fields(PointwiseDiagnostics))


def _diagnostics_record(values):
    """``PointwiseDiagnostics(**values)`` for a dict of every field, in
    field order, without the dataclass's ``__init__`` (22 keyword arguments
    and assignments at every logged SDRE step): `values` becomes the
    instance's ``__dict__``."""
    diag = object.__new__(PointwiseDiagnostics)
    diag.__dict__ = values
    return diag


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


# The last weight and its factor: SDRE weights are usually constant, and the
# eigendecomposition is a tenth of the cost of the lean checks.  One tuple,
# replaced whole, so concurrent callers see either the old or the new entry.
_last_weight = None


def _state_weight_factor(A, Qh_or_weight):
    """Return (output factor C, weight C'C) from a factor or a weight."""
    global _last_weight
    n = A.shape[0]
    cached = _last_weight
    if (cached is not None and type(Qh_or_weight) is np.ndarray
            and Qh_or_weight.dtype == np.float64 and Qh_or_weight.ndim == 2
            and cached[0] == (n, Qh_or_weight.shape,
                              Qh_or_weight.tobytes())):
        return cached[1], cached[2]        # validated when it was cached
    M = _as_real_matrix(Qh_or_weight, "Qh_or_weight")
    key = (n, M.shape, M.tobytes())
    if cached is not None and cached[0] == key:
        return cached[1], cached[2]
    is_weight = (M.shape == (n, n)
                 and np.linalg.norm(M - M.T) <= 1e-10 * np.linalg.norm(M))
    if is_weight:
        try:
            C, W = symmetric_sqrt(M), 0.5 * (M + M.T)
        except SDREArgumentError as exc:
            raise SDREArgumentError(
                f"Qh_or_weight is symmetric, so it is taken as the weight "
                f"W = C'C, but {exc}; pass a factor C as C'C") from None
    elif M.shape[1] != n:
        raise SDREDimensionError(
            f"Qh_or_weight must be a weight of shape ({n}, {n}) or a factor "
            f"of shape (p, {n}); received shape {M.shape}")
    else:
        C, W = M, M.T @ M
    C.setflags(write=False)
    W.setflags(write=False)
    _last_weight = (key, C, W)
    return C, W


def _closed_loop_figures(A, B, weight, X, R, cl_eigs, residual, discrete):
    """Residual and closed-loop eigenvalues from whatever was supplied."""
    if X is not None and R is not None and (residual is None
                                            or cl_eigs is None):
        R = _as_real_matrix(R, "R")
        X = _as_real_matrix(X, "X")
        n, m = B.shape
        if R.shape != (m, m) or X.shape != (n, n):
            raise SDREDimensionError(
                f"R must be {m}x{m} and X {n}x{n}; received {R.shape} and "
                f"{X.shape}")
        problem = _Problem(A, B, weight, R, np.zeros((n, m)), discrete)
        candidate = _gain_and_residual(problem, X)
        if residual is None:
            residual = candidate.residual
        if cl_eigs is None:
            cl_eigs = _closed_loop_eigenvalues(problem, candidate.K)
    return _residual_argument(residual), _cl_eigs_argument(cl_eigs)


def _residual_argument(residual):
    """`residual` as a float: None (unknown) is NaN; else a number >= 0
    (NaN: unknown, inf: no finite residual)."""
    if residual is None:
        return math.nan
    if type(residual) is float and residual >= 0.0:
        return residual                  # what the Riccati layer passes
    try:
        value = float(residual)
    except (TypeError, ValueError):
        value = -1.0
    if isinstance(residual, bool) or value < 0.0:
        raise SDREArgumentError(
            f"residual must be a relative Riccati residual, a number >= 0 "
            f"(or None / NaN if unknown); received {residual!r}")
    return value


def _cl_eigs_argument(cl_eigs):
    """`cl_eigs` as given if it is a non-empty array of numbers (or None)."""
    if cl_eigs is None or (type(cl_eigs) is np.ndarray and cl_eigs.size
                           and cl_eigs.dtype.kind in "fc"):
        return cl_eigs
    try:
        values = np.asarray(cl_eigs)
    except (TypeError, ValueError):
        values = np.array([object()])
    if values.dtype.kind not in "biufc" or values.size == 0:
        raise SDREArgumentError(
            f"cl_eigs must be a non-empty array of closed-loop eigenvalues "
            f"(or None); received {cl_eigs!r}")
    return values


def _ratio(margin, margin_tol):
    return math.inf if math.isinf(margin) else margin / margin_tol


def pointwise_diagnostics(A: ArrayLike, B: ArrayLike, Qh_or_weight: ArrayLike, *,
                          X: Optional[ArrayLike] = None, R: Optional[ArrayLike] = None,
                          cl_eigs: Optional[ArrayLike] = None,
                          residual: Optional[float] = None, discrete: bool = False,
                          tol: Optional[float] = None, margin_tol: Optional[float] = None,
                          residual_tol: Optional[float] = None,
                          damping_tol: Optional[float] = None, level: Optional[str] = None,
                          balance: Optional[bool] = None) -> "PointwiseDiagnostics":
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
        :func:`symmetric_sqrt`, which refuses an indefinite one) or an
        output factor ``C`` with ``W = C'C``.  Detectability is tested for
        ``(W^{1/2}, A)`` or ``(C, A)``.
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
        PBH margin threshold.
    residual_tol : float, optional
        Largest residual for ``ok``.
    damping_tol : float, optional
        Damping ratio below which the closed loop is ``lightly_damped``.
    level : {'lean', 'full'}, optional
        Which checks to run (see the module notes).
    balance : bool, optional
        The larger of the normalised and the balanced pairs' margins in
        the PBH tests (see :func:`pbh_margins`).

    The defaults of `margin_tol` (1e-8), `residual_tol` (1e-8),
    `damping_tol` (0.05), `level` (``'lean'``) and `balance` (True) are read
    from :data:`sdrectl.config.defaults` at every call.

    Returns
    -------
    PointwiseDiagnostics
        Unknown figures (no residual / eigenvalues available) are NaN and
        are not held against ``ok``; so are the figures a ``'lean'`` level
        does not compute.

    Examples
    --------
    >>> import numpy as np
    >>> from sdrectl.riccati import care
    >>> from sdrectl.diagnostics import pointwise_diagnostics
    >>> A, B = np.array([[0., 1.], [0., 0.]]), np.array([[0.], [1.]])
    >>> sol = care(A, B, np.eye(2), 1.0)
    >>> d = pointwise_diagnostics(A, B, np.eye(2), X=sol.X, R=1.0)
    >>> d.ok, d.controllable, d.controllable_dim, d.level
    (True, True, 2, 'lean')
    >>> round(d.min_damping, 6), d.lightly_damped
    (0.866025, False)
    >>> d.naive_rank, d.pbh_controllable
    (-1, None)
    >>> full = pointwise_diagnostics(A, B, np.eye(2), level='full')
    >>> full.naive_rank, full.pbh_controllable
    (2, True)
    """
    A, B = _pair_unchanged(A, B)
    return _pointwise(A, B, Qh_or_weight, X, R, cl_eigs, residual, discrete,
                      tol, margin_tol, residual_tol, damping_tol, level,
                      balance)


def _pointwise(A, B, Qh_or_weight, X, R, cl_eigs, residual, discrete, tol,
               margin_tol, residual_tol, damping_tol, level, balance):
    """:func:`pointwise_diagnostics` of a pair that :func:`_pair_unchanged`
    would return as it is (finite float64 arrays, ``A`` square, ``B`` with
    its rows): an SDRE controller's pair, checked when it was evaluated."""
    n = A.shape[0]
    # every SDRE step: the defaults read without a call of _setting each
    # (a controller gives level and residual_tol, the others None)
    defaults = config.defaults
    level = (defaults["diagnostics.level"] if level is None
             else _setting("level", level))
    margin_tol = (defaults["diagnostics.margin_tol"] if margin_tol is None
                  else _setting("margin_tol", margin_tol))
    residual_tol = (defaults["diagnostics.residual_tol"]
                    if residual_tol is None
                    else _setting("residual_tol", residual_tol))
    damping_tol = (defaults["diagnostics.damping_tol"] if damping_tol is None
                   else _setting("damping_tol", damping_tol))
    balance = (defaults["diagnostics.balance"] if balance is None
               else _setting("balance", balance))
    if tol is not None:
        tol = _mode_tol(tol)
    C, weight = _state_weight_factor(A, Qh_or_weight)

    full = level == "full"
    figures = None
    if _use_kernels():
        figures = _compiled_figures(A, B, C, tol, discrete, balance, full)
    if figures is None:
        figures = _reference_figures(A, B, C, tol, discrete, balance, full)
    (controllable_dim, nonstable_modes, stab_margin, det_margin,
     pbh_margin, naive_rank) = figures
    if full:
        pbh_controllable = pbh_margin > margin_tol
    else:
        pbh_controllable = None
    stabilizable = stab_margin > margin_tol
    detectable = det_margin > margin_tol

    residual, cl_eigs = _closed_loop_figures(A, B, weight, X, R, cl_eigs,
                                             residual, discrete)
    min_damping, max_cl = _closed_loop_damping(cl_eigs, discrete)

    ok = (stabilizable and detectable
          and not residual > residual_tol
          and _closed_loop_ok(max_cl, discrete))
    return _diagnostics_record({
        "controllable": controllable_dim == n,
        "pbh_controllable": pbh_controllable,
        "controllable_dim": controllable_dim,
        "pbh_controllability_margin": pbh_margin,
        "naive_rank": naive_rank,
        "stabilizable": stabilizable,
        "stabilizability_margin": stab_margin,
        "detectable": detectable,
        "detectability_margin": det_margin,
        "riccati_residual": residual,
        "min_damping": min_damping,
        "max_cl_real": max_cl,
        "ok": bool(ok),
        "discrete": bool(discrete),
        "margin_tol": margin_tol,
        "residual_tol": residual_tol,
        "stabilizability_ratio": _ratio(stab_margin, margin_tol),
        "detectability_ratio": _ratio(det_margin, margin_tol),
        "lightly_damped": bool(min_damping < damping_tol),
        "damping_tol": damping_tol,
        "level": level,
        "nonstable_modes": nonstable_modes,
    })


def _reference_figures(A, B, C, tol, discrete, balance, full):
    """The open-loop figures by numpy/SLICOT: ``(controllable_dim,
    nonstable_modes, stabilizability margin, detectability margin,
    smallest margin at every eigenvalue or NaN, naive rank or -1)``."""
    eigs = np.linalg.eigvals(A)
    controllable_dim = controllability_staircase(A, B)
    nonstable = _nonstable_mask(eigs, A, tol, discrete)
    if full:
        margins = _pbh_margins(A, B, eigs, balance)
        stab_margins = margins[nonstable]
        naive_rank = naive_controllability_rank(A, B)
    else:
        margins = None
        stab_margins = _nonstable_margins(A, B, eigs[nonstable], balance)
        naive_rank = -1
    det_margins = _nonstable_margins(A.T, C.T, eigs[nonstable], balance)
    return (controllable_dim, int(np.count_nonzero(nonstable)),
            _decide(stab_margins, 0.0)[1], _decide(det_margins, 0.0)[1],
            _NAN if margins is None else _decide(margins, 0.0)[1],
            naive_rank)


def _compiled_figures(A, B, C, tol, discrete, balance, full):
    """:func:`_reference_figures` by the numba kernel, or None where the
    reference path must decide (a LAPACK/SLICOT failure, an odd `tol`),
    which then raises or answers as it does."""
    if not _plain_tol(tol):
        return None
    status, count, ncont, stab, det, every, naive = _kernels().figures(
        np.ascontiguousarray(A), np.ascontiguousarray(B),
        np.ascontiguousarray(C.T), 0.0 if tol is None else float(tol),
        tol is None, bool(discrete), bool(balance), full)
    if status != 0:
        return None
    return ncont, count, stab, det, every, naive


def _closed_loop_damping(cl_eigs, discrete):
    """``(min damping ratio, max Re λ or |λ|)``; NaN if unknown."""
    if cl_eigs is None:
        return math.nan, math.nan
    if COMPILED and HAVE_NUMBA:
        if (type(cl_eigs) is np.ndarray and cl_eigs.dtype == np.complex128
                and cl_eigs.ndim == 1 and cl_eigs.size
                and cl_eigs.flags.c_contiguous):
            # what the Riccati layer hands over: no conversions
            finite, min_damping, max_cl = _kernels().closed_loop_figures(
                cl_eigs, bool(discrete))
            if finite:
                return min_damping, max_cl
        cl = np.asarray(cl_eigs)
        if cl.size and (cl.dtype == np.complex128 or cl.dtype == np.float64):
            finite, min_damping, max_cl = _kernels().closed_loop_figures(
                np.ascontiguousarray(cl.ravel(), dtype=np.complex128),
                bool(discrete))
            if finite:
                return min_damping, max_cl
    cl_eigs = np.asarray(cl_eigs)
    min_damping = float(np.min(_damping_ratios(cl_eigs, discrete)))
    max_cl = float(np.max(np.abs(cl_eigs)) if discrete
                   else np.max(cl_eigs.real))
    return min_damping, max_cl
