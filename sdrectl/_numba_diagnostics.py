"""Compiled (numba) figures of :func:`sdrectl.diagnostics.pointwise_diagnostics`
(private).

One kernel, :func:`figures`, computes what the numpy/SLICOT path of
:mod:`sdrectl.diagnostics` computes for one frozen pair, with the same
algorithms where the algorithm decides something:

* eigenvalues of ``A``: the plain-loop port of LAPACK ``dgeev`` (what
  ``numpy.linalg.eigvals`` calls) in :mod:`sdrectl._small_linalg`
  (:func:`eigenvalues`; :func:`eigvals` calls ``dgeev`` itself through
  SciPy's ``cython_lapack``);
* the controllability staircase: SLICOT ``AB01ND`` itself, called through
  the Fortran entry point that slycot's f2py module exports, so the rank
  decisions are SLICOT's;
* the PBH pairs (:func:`pbh_pairs`): the normalised pair and, where
  the balancing changes it, the normalised pair of its balancing, SLICOT
  ``TB01ID`` (``JOB='B'``) ported loop for loop (:func:`tb01id_b`; the
  tests compare it with slycot's), both scaled by powers of 2 to entries
  of at most about 1 (exact), so that no sum of squares over- or
  underflows; a mode's margin is the larger of the two;
* the PBH singular values: a Householder bidiagonalisation in plain loops,
  then Laguerre's iteration on the stationary qd pivots of ``B'B - τI``
  (:func:`_laguerre`), checked by two Sturm counts of the Golub--Kahan form
  and finished by bisection (:func:`_refined`), instead of LAPACK
  ``gesdd``.  Backward stable like ``gesdd`` (absolute error a small
  multiple of ``eps ||[A, F]||_2``); it is several times faster at n = 12,
  where OpenBLAS's per-call overhead dominates ``gesdd``.  Zero columns of
  ``F`` are left out of the pair (exact).  The PBH margins of one pair
  (its norm and every shift) are computed in one workspace, shared by both
  pairs in :func:`figures`: the shift is applied while copying the pair
  in, the reflections run along contiguous row slices (two rows per loop
  in real arithmetic) and a complex shift uses split real/imaginary
  storage (:func:`_bidiagonal_shifted`, :func:`_pair_sigma`).

Importing this module compiles nothing (``cache=True``: the first call
compiles or loads numba's cache).
"""

import ctypes
import math

import llvmlite.binding
import numba
import numpy as np
from numba import types
import slycot._wrapper

from ._numba_kernels import (_all_finite, _external, _ptr,
                             frobenius as _frobenius, mm as _mm)
from ._small_linalg import eigvals_balanced as _eigvals_port
from ._kernel_cache import discard_stale

discard_stale()      # before numba loads a kernel of an edited source

_PTR = types.CPointer(types.uint8)
_EPS = np.finfo(float).eps
_SAFE_MIN = np.finfo(float).tiny


def _capsule_address(capsule):
    get = ctypes.pythonapi.PyCapsule_GetPointer
    get.restype = ctypes.c_void_p
    get.argtypes = [ctypes.py_object, ctypes.c_char_p]
    return get(capsule, None)


def _slicot(name, npointers, nlengths):
    """A SLICOT routine of slycot's f2py module as an external function:
    `npointers` Fortran arguments, then gfortran's hidden lengths of the
    `nlengths` CHARACTER arguments."""
    symbol = f"sdrectl_slicot_{name}"
    llvmlite.binding.add_symbol(symbol, _capsule_address(
        getattr(slycot._wrapper, name)._cpointer))
    return types.ExternalFunction(symbol, types.void(
        *([_PTR] * npointers + [types.int64] * nlengths)))


_dgeev = _external("dgeev", 14)
_dgesdd = _external("dgesdd", 14)
_ab01nd = _slicot("ab01nd", 18, 1)


# ------------------------------------------------------------- scaling

@numba.njit(cache=True)
def _exponent(M):
    """``sdrectl.diagnostics._exponent``: ``max |M_ij| 2^-e`` in
    ``[0.5, 1)``, 0 if ``M = 0``."""
    largest = 0.0
    for i in range(M.shape[0]):
        for j in range(M.shape[1]):
            largest = max(largest, abs(M[i, j]))
    if largest == 0.0:
        return 0
    return math.frexp(largest)[1]


@numba.njit(cache=True)
def _scaled(M, k):
    """``2^k M``, exact up to gradual underflow."""
    out = np.empty_like(M)
    if -1021 <= k <= 1023:
        factor = math.ldexp(1.0, k)
        for i in range(M.shape[0]):
            for j in range(M.shape[1]):
                out[i, j] = M[i, j] * factor
    else:
        for i in range(M.shape[0]):
            for j in range(M.shape[1]):
                out[i, j] = math.ldexp(M[i, j], k)
    return out


# --------------------------------------------------------------- LAPACK

@numba.njit(cache=True)
def eigvals(A):
    """Eigenvalues of real ``A`` by ``dgeev`` (no vectors): ``(w, info)``.

    ``A`` is scaled by a power of 2 to a largest entry in ``[0.5, 1)``
    first, and the eigenvalues back (both exact): called through this
    pointer, ``dgeev`` returned the eigenvalues of a matrix it had scaled
    itself (below about 1e-139 or above 1e138) without undoing the
    scaling."""
    n = A.shape[0]
    e = _exponent(A)
    a = _scaled(A, -e).T.copy()          # Fortran order
    no = np.array([ord("N")], dtype=np.uint8)
    ints = np.array([n, n, 1, -1, 0], dtype=np.int32)  # n, lda, ldv, lwork
    wr = np.empty(n)
    wi = np.empty(n)
    query = np.empty(1)
    dummy = np.empty(1)
    _dgeev(_ptr(no), _ptr(no), _ptr(ints), _ptr(a), _ptr(ints[1:]),
           _ptr(wr), _ptr(wi), _ptr(dummy), _ptr(ints[2:]), _ptr(dummy),
           _ptr(ints[2:]), _ptr(query), _ptr(ints[3:]), _ptr(ints[4:]))
    lwork = max(int(query[0]), 3 * n, 1)
    work = np.empty(lwork)
    ints[3] = lwork
    _dgeev(_ptr(no), _ptr(no), _ptr(ints), _ptr(a), _ptr(ints[1:]),
           _ptr(wr), _ptr(wi), _ptr(dummy), _ptr(ints[2:]), _ptr(dummy),
           _ptr(ints[2:]), _ptr(work), _ptr(ints[3:]), _ptr(ints[4:]))
    w = np.empty(n, dtype=np.complex128)
    for i in range(n):
        w[i] = complex(math.ldexp(wr[i], e), math.ldexp(wi[i], e))
    return w, ints[4]


@numba.njit(cache=True)
def eigenvalues(A):
    """Eigenvalues of real ``A`` for the figures: ``(w, info)`` of the
    plain-loop port of ``dgeev`` without vectors
    (:func:`sdrectl._small_linalg.eigvals_balanced`: ``dgebal``'s scaling,
    Hessenberg reduction, ``dlahqr``), about twice as fast at n = 12 as
    :func:`eigvals` through the LAPACK pointer; ``info > 0``: failed."""
    wr, wi, info = _eigvals_port(A)
    w = np.empty(wr.size, dtype=np.complex128)
    for i in range(wr.size):
        w[i] = complex(wr[i], wi[i])
    return w, info


@numba.njit(cache=True)
def singular_values_gesdd(M):
    """All singular values of real ``M``, descending (``dgesdd``, no
    vectors, the workspace SciPy's wrapper uses): ``(s, info)``."""
    m, n = M.shape
    k = min(m, n)
    a = M.T.copy()
    lwork = max(14 * k + 4, 10 * k + 2 + 25 * (25 + 8)) + max(m, n)
    no = np.array([ord("N")], dtype=np.uint8)
    ints = np.array([m, n, max(m, 1), 1, lwork, 0], dtype=np.int32)
    s = np.empty(k)
    work = np.empty(lwork)
    iwork = np.empty(8 * k, dtype=np.int32)
    dummy = np.empty(1)
    _dgesdd(_ptr(no), _ptr(ints), _ptr(ints[1:]), _ptr(a), _ptr(ints[2:]),
            _ptr(s), _ptr(dummy), _ptr(ints[3:]), _ptr(dummy), _ptr(ints[3:]),
            _ptr(work), _ptr(ints[4:]), _ptr(iwork), _ptr(ints[5:]))
    return s, ints[5]


@numba.njit(cache=True)
def staircase(A, B, tol):
    """Controllable dimension by SLICOT ``AB01ND`` (``JOBZ='N'``), with the
    early exits of :func:`sdrectl.diagnostics.controllability_staircase`:
    ``(ncont, info)``."""
    n, m = B.shape
    if m == 0:
        return 0, 0
    nonzero = False
    for i in range(n):
        for j in range(m):
            if B[i, j] != 0.0:
                nonzero = True
    if not nonzero:
        return 0, 0
    a = A.T.copy()
    b = B.T.copy()
    ldwork = max(n, 3 * m)
    no = np.array([ord("N")], dtype=np.uint8)
    # n, m, lda, ldb, ncont, indcon, ldz, ldwork, info
    ints = np.array([n, m, n, n, 0, 0, 1, ldwork, 0], dtype=np.int32)
    nblk = np.empty(n, dtype=np.int32)
    z = np.empty(1)
    tau = np.empty(n)
    iwork = np.empty(m, dtype=np.int32)
    dwork = np.empty(ldwork)
    t = np.array([tol])
    _ab01nd(_ptr(no), _ptr(ints), _ptr(ints[1:]), _ptr(a), _ptr(ints[2:]),
            _ptr(b), _ptr(ints[3:]), _ptr(ints[4:]), _ptr(ints[5:]),
            _ptr(nblk), _ptr(z), _ptr(ints[6:]), _ptr(tau), _ptr(t),
            _ptr(iwork), _ptr(dwork), _ptr(ints[7:]), _ptr(ints[8:]), 1)
    return ints[4], ints[8]


# -------------------------------------------------------------- TB01ID

@numba.njit(cache=True)
def tb01id_b(A, F):
    """SLICOT ``TB01ID`` with ``JOB='B'``, ``MAXRED=0``: balance the rows of
    ``[A, F]`` against the columns of ``[A; 0]`` by powers of 10.  Returns
    ``(D^{-1} A D, D^{-1} F, diag D)``; the loops of the Fortran routine,
    in its order."""
    n, k = F.shape
    a = A.copy()
    f = F.copy()
    scale = np.ones(n)
    if n == 0:
        return a, f, scale
    snorm = 0.0
    for j in range(n):
        co = 0.0
        for i in range(n):
            co += abs(a[i, j])
        snorm = max(snorm, co)
    for j in range(k):
        co = 0.0
        for i in range(n):
            co += abs(f[i, j])
        snorm = max(snorm, co)
    if snorm == 0.0:
        return a, f, scale
    sfmin1 = _SAFE_MIN / _EPS       # dlamch('S') / dlamch('P')
    sfmax1 = 1.0 / sfmin1
    sfmin2 = sfmin1 * 10.0
    sfmax2 = 1.0 / sfmin2
    maxnrm = max(snorm / 10.0, sfmin1)
    noconv = True
    while noconv:
        noconv = False
        for i in range(n):
            co = 0.0
            ro = 0.0
            for j in range(n):
                if j != i:
                    co += abs(a[j, i])
                    ro += abs(a[i, j])
            ca = 0.0
            ra = 0.0
            for j in range(n):
                ca = max(ca, abs(a[j, i]))
                ra = max(ra, abs(a[i, j]))
            if k > 0:
                for j in range(k):
                    ro += abs(f[i, j])
                rb = 0.0
                for j in range(k):
                    rb = max(rb, abs(f[i, j]))
                ra = max(ra, rb)
            if co == 0.0 and ro == 0.0:
                continue
            if co == 0.0:
                if ro <= maxnrm:
                    continue
                co = maxnrm
            if ro == 0.0:
                if co <= maxnrm:
                    continue
                ro = maxnrm
            g = ro / 10.0
            fac = 1.0
            s = co + ro
            while not (co >= g or max(max(fac, co), ca) >= sfmax2
                       or min(min(ro, g), ra) <= sfmin2):
                fac *= 10.0
                co *= 10.0
                ca *= 10.0
                g /= 10.0
                ro /= 10.0
                ra /= 10.0
            g = co / 10.0
            while not (g < ro or max(ro, ra) >= sfmax2
                       or min(min(min(fac, co), g), ca) <= sfmin2):
                fac /= 10.0
                co /= 10.0
                ca /= 10.0
                g /= 10.0
                ro *= 10.0
                ra *= 10.0
            if co + ro >= 0.95 * s:
                continue
            if fac < 1.0 and scale[i] < 1.0:
                if fac * scale[i] <= sfmin1:
                    continue
            if fac > 1.0 and scale[i] > 1.0:
                if scale[i] >= sfmax1 / fac:
                    continue
            g = 1.0 / fac
            scale[i] *= fac
            noconv = True
            for j in range(n):
                a[i, j] *= g
            for j in range(n):
                a[j, i] *= fac
            for j in range(k):
                f[i, j] *= g
    return a, f, scale


# --------------------------------------------------- singular values

@numba.njit(cache=True)
def _abs2(z):
    return z.real * z.real + z.imag * z.imag


@numba.njit(cache=True)
def _bidiagonal(M):
    """``(|d|, |e|)`` of an upper bidiagonal ``B`` with the singular values
    of ``M`` (real or complex), by Householder reflections from both sides
    of ``a = M`` (or ``a = M^H`` if ``M`` is wide).  Stored as ``c = a'``
    in C order, so that the inner loops run along columns of ``a``."""
    if M.shape[0] >= M.shape[1]:
        c = M.T.copy()
    else:
        c = np.conj(M)                   # (M^H)' in C order, a new array
    n, m = c.shape                       # a is m x n, m >= n
    d = np.zeros(n)
    e = np.zeros(max(n - 1, 0))
    s = np.empty(m, dtype=c.dtype)
    for k in range(n):
        # left reflector: zero a[k+1:, k] = c[k, k+1:]
        norm2 = 0.0
        for i in range(k, m):
            norm2 += _abs2(c[k, i])
        norm = math.sqrt(norm2)
        d[k] = norm
        if norm > 0.0:
            x0 = c[k, k]
            phase = x0 / abs(x0) if x0 != 0 else 1.0 + 0.0 * x0
            v0 = x0 + phase * norm
            # H = I - beta v v^H, v = [v0, a[k+1:, k]], v^H v = 2 norm |v0|
            beta = 1.0 / (norm * abs(v0))
            for j in range(k + 1, n):
                acc = np.conj(v0) * c[j, k]
                for i in range(k + 1, m):
                    acc += np.conj(c[k, i]) * c[j, i]
                acc *= beta
                c[j, k] -= acc * v0
                for i in range(k + 1, m):
                    c[j, i] -= acc * c[k, i]
        if k < n - 1:
            # right reflector: zero a[k, k+2:] = c[k+2:, k]
            norm2 = 0.0
            for j in range(k + 1, n):
                norm2 += _abs2(c[j, k])
            norm = math.sqrt(norm2)
            e[k] = norm
            if norm > 0.0:
                x0 = c[k + 1, k]
                phase = x0 / abs(x0) if x0 != 0 else 1.0 + 0.0 * x0
                v0 = x0 + phase * norm
                beta = 1.0 / (norm * abs(v0))
                # a[i, k+1:] <- a[i, k+1:] (I - beta u u^H) for i > k,
                # u = conj([v0, a[k, k+2:]])
                cv0 = np.conj(v0)
                for i in range(k + 1, m):
                    s[i] = c[k + 1, i] * cv0
                for j in range(k + 2, n):
                    w = np.conj(c[j, k])
                    for i in range(k + 1, m):
                        s[i] += c[j, i] * w
                for i in range(k + 1, m):
                    s[i] *= beta
                    c[k + 1, i] -= s[i] * v0
                for j in range(k + 2, n):
                    w = c[j, k]
                    for i in range(k + 1, m):
                        c[j, i] -= s[i] * w
    return d, e


@numba.njit(cache=True)
def _count_below(bb, x):
    """Number of singular values below ``x > 0`` of the bidiagonal whose
    squared entries are ``bb = (d0², e0², d1², ..., d_{n-1}²)``: a Sturm
    count of ``T - x I``, ``T`` the Golub--Kahan tridiagonal (zero
    diagonal, off-diagonal ``d0, e0, d1, ...``) whose eigenvalues are
    ``±σ``, minus the ``n`` negative ones."""
    count = 0
    q = -x
    if q < 0.0:
        count += 1
    for i in range(bb.size):
        if abs(q) < _SAFE_MIN:
            q = -_SAFE_MIN
        q = -x - bb[i] / q
        if q < 0.0:
            count += 1
    return count - (bb.size + 1) // 2


@numba.njit(cache=True)
def _count_below_two(bb, x, y):
    """``(_count_below(bb, x), _count_below(bb, y))`` in one loop: the two
    recurrences are independent, so their divisions overlap."""
    cx = 0
    cy = 0
    qx = -x
    qy = -y
    if qx < 0.0:
        cx += 1
    if qy < 0.0:
        cy += 1
    for i in range(bb.size):
        if abs(qx) < _SAFE_MIN:
            qx = -_SAFE_MIN
        if abs(qy) < _SAFE_MIN:
            qy = -_SAFE_MIN
        qx = -x - bb[i] / qx
        qy = -y - bb[i] / qy
        if qx < 0.0:
            cx += 1
        if qy < 0.0:
            cy += 1
    half = (bb.size + 1) // 2
    return cx - half, cy - half


@numba.njit(cache=True)
def _bound(d, e):
    """An upper bound of the largest singular value (Gershgorin on the
    Golub--Kahan tridiagonal)."""
    n = d.size
    top = 0.0
    for i in range(n):
        left = e[i - 1] if i > 0 else 0.0
        right = e[i] if i < n - 1 else 0.0
        top = max(top, d[i] + max(left, right))
    return top


@numba.njit(cache=True)
def _bisect(bb, index, bound, lo, hi):
    """The `index`-th smallest singular value (0-based) of the bidiagonal,
    known to lie in ``[lo, hi)``, to a few ulps of `bound` (absolute) or of
    itself (relative)."""
    floor = 2.0 * _EPS * bound
    while hi - lo > max(floor, 4.0 * _EPS * hi):
        mid = 0.5 * (lo + hi)
        if mid <= lo or mid >= hi:
            break
        if _count_below(bb, mid) > index:
            hi = mid
        else:
            lo = mid
    return 0.5 * (lo + hi)


@numba.njit(cache=True)
def _pivots(dd, ee, tau):
    """``(negative pivots, G, H)`` of ``B'B - τI = L⁺D⁺L⁺'`` for the
    bidiagonal ``B`` with squared entries ``dd = d²``, ``ee = e²``:
    LAPACK's stationary qd transform (``dstqds``, relatively accurate) and
    its first two derivatives in ``τ``, so ``G = p'/p``, ``H = -G'`` of
    ``p(τ) = det(B'B - τI) = ∏ (σ_j² - τ)``."""
    n = dd.size
    negative = 0
    s = -tau
    s1 = -1.0                            # ds/dτ
    s2 = 0.0                             # d²s/dτ²
    g = 0.0
    h = 0.0
    for i in range(n):
        a = dd[i] + s                    # the pivot D⁺_i
        if abs(a) < _SAFE_MIN:
            a = -_SAFE_MIN
        if a < 0.0:
            negative += 1
        inv = 1.0 / a
        t = s1 * inv
        g += t
        h += t * t - s2 * inv
        if i < n - 1:
            inv2 = inv * inv
            r1 = s1 * dd[i] * inv2
            r2 = dd[i] * inv2 * (s2 - 2.0 * s1 * s1 * inv)
            s = ee[i] * (s * inv) - tau
            s1 = ee[i] * r1 - 1.0
            s2 = ee[i] * r2
    return negative, g, h


@numba.njit(cache=True)
def _laguerre(dd, ee, tau):
    """Laguerre's iteration on ``p(τ) = det(B'B - τI)`` from `tau`, below
    every root (``τ = 0``: converges to ``σ_min²``) or above every root
    (to ``σ_max²``).  All roots of ``p`` are real, so the iteration is
    monotone and cubically convergent in exact arithmetic; it stops when
    the step is below 1e-6 of the iterate (the next error is then of the
    order of rounding) or when the pivot signs say it crossed a root.  An
    estimate: :func:`_refined` verifies it."""
    n = dd.size
    below = tau <= 0.0
    for _ in range(60):
        negative, g, h = _pivots(dd, ee, tau)
        if negative != (0 if below else n):
            break                        # crossed the root: tau is close
        root = math.sqrt(max((n - 1) * (n * h - g * g), 0.0))
        denominator = g + root if g >= 0.0 else g - root
        if denominator == 0.0 or not math.isfinite(denominator):
            break
        step = -n / denominator
        tau += step
        # after a step of 1e-6 (relative) the cubic convergence leaves an
        # error far below the 16 ulps _refined checks, so the confirming
        # step is left out; where that is not so, _refined's counts see it
        if abs(step) <= 1e-6 * abs(tau):
            break
    return tau


@numba.njit(cache=True)
def _refined(bb, index, bound, sigma):
    """The `index`-th smallest singular value as :func:`_bisect` from
    ``[0, bound)`` gives it, starting from the estimate `sigma`: two Sturm
    counts check that the value lies within 16 ulps of `sigma` (or the
    absolute floor of the bisection), a few bisection steps finish; if the
    check fails, the bisection runs on the whole interval."""
    floor = 2.0 * _EPS * bound
    if math.isfinite(sigma) and 0.0 <= sigma <= bound:
        width = max(16.0 * _EPS * sigma, floor)
        lo = max(sigma - width, 0.0)
        hi = min(sigma + width, bound)
        above, below = _count_below_two(bb, hi, lo)
        if hi > 0.0 and above > index and (lo == 0.0 or below <= index):
            return _bisect(bb, index, bound, lo, hi)
    return _bisect(bb, index, bound, 0.0, bound)


@numba.njit(cache=True)
def _prepared(M):
    """``(squared Golub--Kahan off-diagonal, squared d/bound, squared
    e/bound, bound of σ_max, exactly singular)`` of ``M``: a zero on the
    diagonal of the square bidiagonal makes σ_min exactly 0, as LAPACK then
    reports it."""
    d, e = _bidiagonal(M)
    n = d.size
    bb = np.empty(max(2 * n - 1, 0))
    dd = np.empty(n)
    ee = np.empty(max(n - 1, 0))
    bound, singular = _prepare_into(d, e, bb, dd, ee)
    return bb, dd, ee, bound, singular


@numba.njit(cache=True)
def _smallest_sv(bb, dd, ee, bound, singular):
    if singular:
        return 0.0
    estimate = math.sqrt(max(_laguerre(dd, ee, 0.0), 0.0)) * bound
    return _refined(bb, 0, bound, estimate)


@numba.njit(cache=True)
def _largest_sv(bb, dd, ee, bound):
    estimate = math.sqrt(max(_laguerre(dd, ee, 1.0), 0.0)) * bound
    return _refined(bb, dd.size - 1, bound, estimate)


@numba.njit(cache=True)
def sigma_min_max(M):
    """``(σ_min, σ_max)`` of ``M`` (real or complex)."""
    bb, dd, ee, bound, singular = _prepared(M)
    if bound == 0.0:
        return 0.0, 0.0
    return (_smallest_sv(bb, dd, ee, bound, singular),
            _largest_sv(bb, dd, ee, bound))


@numba.njit(cache=True)
def sigma_max(M):
    bb, dd, ee, bound, _ = _prepared(M)
    if bound == 0.0:
        return 0.0
    return _largest_sv(bb, dd, ee, bound)


@numba.njit(cache=True)
def sigma_min(M):
    bb, dd, ee, bound, singular = _prepared(M)
    if bound == 0.0:
        return 0.0
    return _smallest_sv(bb, dd, ee, bound, singular)


@numba.njit(cache=True)
def sigma_min_bisection(M):
    """:func:`sigma_min` by bisection alone (the tests compare them)."""
    bb, _, _, bound, singular = _prepared(M)
    if bound == 0.0 or singular:
        return 0.0
    return _bisect(bb, 0, bound, 0.0, bound)


@numba.njit(cache=True)
def sigma_max_bisection(M):
    bb, _, _, bound, _ = _prepared(M)
    if bound == 0.0:
        return 0.0
    return _bisect(bb, (bb.size + 1) // 2 - 1, bound, 0.0, bound)


# ------------------------------------- shifted pairs, in a workspace

# Reassociation lets LLVM vectorise the dot products of the reflections
# (a different summation order, still a backward-stable reduction);
# 'contract' lets it fuse multiply-adds.  No 'nnan'/'ninf': NaN and inf
# propagate as without fastmath.
_FAST = {"reassoc", "contract"}


@numba.njit(cache=True, fastmath=_FAST)
def _bidiagonal_shifted(AF, shift, a, d, e, t):
    """``(|d|, |e|)`` in `d`, `e` of a lower bidiagonal with the singular
    values of ``AF - shift [I, 0]`` (``AF`` real, n x w, w >= n).

    Householder reflections on ``a``, a C-ordered n x w workspace: from
    the right to zero row ``k`` beyond the diagonal, from the left to zero
    column ``k`` below the subdiagonal.  Every inner loop runs along row
    slices (contiguous, from index 0, so that LLVM vectorises it), two rows
    per loop, which halves the loop overhead that dominates at n = 12.
    The pass that applies the right reflection also accumulates the left
    reflector's product ``v'a`` (in `t`, length >= w) and the norm of
    column ``k``, with ``a[k+1, k]`` corrected to ``v0`` afterwards: three
    passes over the trailing rows per step instead of four.  The reflector
    of a row is kept in the row."""
    n, w = AF.shape
    for i in range(n):
        ai = a[i]
        fi = AF[i]
        for j in range(w):
            ai[j] = fi[j]
        ai[i] -= shift
    for k in range(n):
        u = a[k, k:]
        m = u.size
        norm2 = 0.0
        for j in range(m):
            norm2 += u[j] * u[j]
        norm = math.sqrt(norm2)
        d[k] = norm
        last = k == n - 1
        s = t[:m - 1]
        if not last:
            for j in range(m - 1):
                s[j] = 0.0
        col2 = 0.0            # |a[k+1:, k]|^2 after the right reflection
        if norm > 0.0:
            x0 = u[0]
            v0 = x0 + norm if x0 >= 0.0 else x0 - norm
            u[0] = v0
            beta = 1.0 / (norm * abs(v0))
            u1 = a[k, k + 1:]
            i = k + 1
            while i + 1 < n:
                x = a[i, k:]
                y = a[i + 1, k:]
                sx = 0.0
                sy = 0.0
                for j in range(m):
                    sx += x[j] * u[j]
                    sy += y[j] * u[j]
                sx *= beta
                sy *= beta
                x0n = x[0] - sx * v0
                y0n = y[0] - sy * v0
                x[0] = x0n
                y[0] = y0n
                col2 += x0n * x0n + y0n * y0n
                x1 = a[i, k + 1:]
                y1 = a[i + 1, k + 1:]
                for j in range(m - 1):
                    x1[j] -= sx * u1[j]
                    y1[j] -= sy * u1[j]
                    s[j] += x0n * x1[j] + y0n * y1[j]
                i += 2
            if i < n:
                x = a[i, k:]
                sx = 0.0
                for j in range(m):
                    sx += x[j] * u[j]
                sx *= beta
                x0n = x[0] - sx * v0
                x[0] = x0n
                col2 += x0n * x0n
                x1 = a[i, k + 1:]
                for j in range(m - 1):
                    x1[j] -= sx * u1[j]
                    s[j] += x0n * x1[j]
        elif not last:
            for i in range(k + 1, n):
                x0n = a[i, k]
                col2 += x0n * x0n
                x1 = a[i, k + 1:]
                for j in range(m - 1):
                    s[j] += x0n * x1[j]
        if not last:
            norm = math.sqrt(col2)
            e[k] = norm
            if norm > 0.0:
                x0 = a[k + 1, k]
                v0 = x0 + norm if x0 >= 0.0 else x0 - norm
                a[k + 1, k] = v0
                beta = 1.0 / (norm * abs(v0))
                # s holds sum_i a[i,k] a[i,k+1:] with the old a[k+1,k]
                x1 = a[k + 1, k + 1:]
                dv = v0 - x0
                for j in range(m - 1):
                    s[j] = (s[j] + dv * x1[j]) * beta
                i = k + 1
                while i + 1 < n:
                    vx = a[i, k]
                    vy = a[i + 1, k]
                    x = a[i, k + 1:]
                    y = a[i + 1, k + 1:]
                    for j in range(m - 1):
                        x[j] -= vx * s[j]
                        y[j] -= vy * s[j]
                    i += 2
                if i < n:
                    vx = a[i, k]
                    x = a[i, k + 1:]
                    for j in range(m - 1):
                        x[j] -= vx * s[j]


@numba.njit(cache=True, fastmath=_FAST)
def _phase(xr, xi):
    """``(Re, Im)`` of ``x / |x|`` (1 if ``x = 0``) and ``|x|``."""
    ax = math.hypot(xr, xi)
    if ax > 0.0:
        return xr / ax, xi / ax, ax
    return 1.0, 0.0, 0.0


@numba.njit(cache=True, fastmath=_FAST)
def _bidiagonal_shifted_complex(AF, re, im, ar, ai, d, e, tr, ti):
    """:func:`_bidiagonal_shifted` of ``AF - (re + i im) [I, 0]`` in
    complex arithmetic on split storage (real parts in `ar`, imaginary in
    `ai`, so that the loops are real loops LLVM vectorises); one row per
    loop (two measured slower: four accumulators per row).  Row ``k`` of
    ``a`` holds ``u = conj(v)`` of the right reflector."""
    n, w = AF.shape
    for i in range(n):
        xr = ar[i]
        xi = ai[i]
        fi = AF[i]
        for j in range(w):
            xr[j] = fi[j]
            xi[j] = 0.0
        xr[i] -= re
        xi[i] = -im
    for k in range(n):
        ur = ar[k, k:]
        ui = ai[k, k:]
        m = ur.size
        norm2 = 0.0
        for j in range(m):
            norm2 += ur[j] * ur[j] + ui[j] * ui[j]
        norm = math.sqrt(norm2)
        d[k] = norm
        last = k == n - 1
        sr = tr[:m - 1]
        si = ti[:m - 1]
        if not last:
            for j in range(m - 1):
                sr[j] = 0.0
                si[j] = 0.0
        col2 = 0.0
        if norm > 0.0:
            pr, pi, ax = _phase(ur[0], ui[0])
            ur[0] += pr * norm
            ui[0] += pi * norm
            u0r = ur[0]
            u0i = ui[0]
            beta = 1.0 / (norm * (ax + norm))
            u1r = ar[k, k + 1:]
            u1i = ai[k, k + 1:]
            for i in range(k + 1, n):
                xr = ar[i, k:]
                xi = ai[i, k:]
                cr = 0.0
                ci = 0.0
                for j in range(m):
                    cr += xr[j] * ur[j] + xi[j] * ui[j]
                    ci += xi[j] * ur[j] - xr[j] * ui[j]
                cr *= beta
                ci *= beta
                vr = xr[0] - (cr * u0r - ci * u0i)
                vi = xi[0] - (cr * u0i + ci * u0r)
                xr[0] = vr
                xi[0] = vi
                col2 += vr * vr + vi * vi
                x1r = ar[i, k + 1:]
                x1i = ai[i, k + 1:]
                for j in range(m - 1):
                    x1r[j] -= cr * u1r[j] - ci * u1i[j]
                    x1i[j] -= cr * u1i[j] + ci * u1r[j]
                    sr[j] += vr * x1r[j] + vi * x1i[j]
                    si[j] += vr * x1i[j] - vi * x1r[j]
        elif not last:
            for i in range(k + 1, n):
                vr = ar[i, k]
                vi = ai[i, k]
                col2 += vr * vr + vi * vi
                x1r = ar[i, k + 1:]
                x1i = ai[i, k + 1:]
                for j in range(m - 1):
                    sr[j] += vr * x1r[j] + vi * x1i[j]
                    si[j] += vr * x1i[j] - vi * x1r[j]
        if not last:
            norm = math.sqrt(col2)
            e[k] = norm
            if norm > 0.0:
                pr, pi, ax = _phase(ar[k + 1, k], ai[k + 1, k])
                dr = pr * norm                   # v0 - x0
                di = pi * norm
                ar[k + 1, k] += dr
                ai[k + 1, k] += di
                beta = 1.0 / (norm * (ax + norm))
                x1r = ar[k + 1, k + 1:]
                x1i = ai[k + 1, k + 1:]
                for j in range(m - 1):
                    sr[j] = (sr[j] + dr * x1r[j] + di * x1i[j]) * beta
                    si[j] = (si[j] + dr * x1i[j] - di * x1r[j]) * beta
                for i in range(k + 1, n):
                    vr = ar[i, k]
                    vi = ai[i, k]
                    xr = ar[i, k + 1:]
                    xi = ai[i, k + 1:]
                    for j in range(m - 1):
                        xr[j] -= vr * sr[j] - vi * si[j]
                        xi[j] -= vr * si[j] + vi * sr[j]


@numba.njit(cache=True)
def _prepare_into(d, e, bb, dd, ee):
    """:func:`_prepared` of the bidiagonal ``(d, e)`` into `bb`, `dd`,
    `ee`: ``(bound, exactly singular)``."""
    n = d.size
    bound = _bound(d, e) * (1.0 + 4.0 * _EPS)
    unit = 1.0 / bound if bound > 0.0 else 1.0
    singular = False
    for i in range(n):
        bb[2 * i] = d[i] * d[i]
        dd[i] = (d[i] * unit) ** 2
        singular = singular or d[i] == 0.0
        if i < n - 1:
            bb[2 * i + 1] = e[i] * e[i]
            ee[i] = (e[i] * unit) ** 2
    return bound, singular


@numba.njit(cache=True)
def _pair_workspace(n, w):
    """Work arrays of :func:`_pair_sigma` for pairs up to n x w."""
    return (np.empty(n * w), np.empty(n * w), np.empty(w), np.empty(w),
            np.zeros(n), np.zeros(max(n - 1, 0)),
            np.empty(max(2 * n - 1, 0)), np.empty(n), np.empty(max(n - 1, 0)))


@numba.njit(cache=True)
def _pair_sigma(AF, re, im, largest, work):
    """σ_min (or σ_max if `largest`) of ``AF - (re + i im) [I, 0]`` for
    real ``AF`` (n x w, w >= n), real arithmetic if ``im == 0``; the same
    values as :func:`sigma_min` / :func:`sigma_max` of the shifted matrix
    up to rounding."""
    n, w = AF.shape
    buf_r, buf_i, tr, ti, d, e, bb, dd, ee = work
    ar = buf_r[:n * w].reshape((n, w))
    if im == 0.0:
        _bidiagonal_shifted(AF, re, ar, d[:n], e[:max(n - 1, 0)], tr)
    else:
        ai = buf_i[:n * w].reshape((n, w))
        _bidiagonal_shifted_complex(AF, re, im, ar, ai, d[:n],
                                    e[:max(n - 1, 0)], tr, ti)
    dn = d[:n]
    en = e[:max(n - 1, 0)]
    bbn = bb[:max(2 * n - 1, 0)]
    ddn = dd[:n]
    een = ee[:max(n - 1, 0)]
    bound, singular = _prepare_into(dn, en, bbn, ddn, een)
    if bound == 0.0:
        return 0.0
    if largest:
        return _largest_sv(bbn, ddn, een, bound)
    return _smallest_sv(bbn, ddn, een, bound, singular)


# ------------------------------------------------------------- PBH

@numba.njit(cache=True)
def _safe_frobenius(M):
    """``||M||_F`` without overflow or underflow of the squares."""
    e = _exponent(M)
    return math.ldexp(_frobenius(_scaled(M, -e)), e)


@numba.njit(cache=True)
def _unit_pair(A, G):
    """``sdrectl.diagnostics._unit_pair``: ``(e, 2^-e A, G scaled to the
    Frobenius norm of 2^-e A)``."""
    e = _exponent(A)
    Ah = _scaled(A, -e)
    e_g = _exponent(G)
    if e_g == 0 and _frobenius(G) == 0.0:
        return e, Ah, G.copy()
    Gh = _scaled(G, -e_g)
    norm_a = _frobenius(Ah)
    factor = (norm_a if norm_a > 0.0 else 1.0) / _frobenius(Gh)
    for i in range(Gh.shape[0]):
        for j in range(Gh.shape[1]):
            Gh[i, j] *= factor
    return e, Ah, Gh


@numba.njit(cache=True)
def _stacked(A, G):
    n = A.shape[0]
    width = G.shape[1]
    AF = np.empty((n, n + width))
    for i in range(n):
        for j in range(n):
            AF[i, j] = A[i, j]
        for j in range(width):
            AF[i, n + j] = G[i, j]
    return AF


@numba.njit(cache=True)
def pbh_pairs(A, F, balance):
    """:func:`sdrectl.diagnostics._pbh_pairs` without the zero columns of
    ``F``: ``(AF1, e1, AF2, e2, count)``, the pairs ``2^-e [A', F']``
    whose margins the test takes the larger of (``count`` 1: only the
    first)."""
    n, k = F.shape
    # Zero columns of F (a semidefinite weight's factor has them) change
    # no singular value of [A - λI, F], nor a norm or a sum of the
    # balancing (they add exact zeros): leave them out first.
    keep = np.zeros(k, dtype=np.bool_)
    width = 0
    for j in range(k):
        for i in range(n):
            if F[i, j] != 0.0:
                keep[j] = True
                width += 1
                break
    G = np.empty((n, width))
    column = 0
    for j in range(k):
        if keep[j]:
            for i in range(n):
                G[i, column] = F[i, j]
            column += 1
    if not balance:
        e = max(_exponent(A), _exponent(G))
        AF = _stacked(_scaled(A, -e), _scaled(G, -e))
        return AF, e, AF, e, 1
    e, Ah, Gh = _unit_pair(A, G)
    AF = _stacked(Ah, Gh)
    # (Ah, Gh) are finite for finite data; TB01ID would loop on a NaN
    if width > 0 and _all_finite(Ah) and _all_finite(Gh):
        Ab, Gb, scale = tb01id_b(Ah, Gh)
        identity = True
        for i in range(n):
            identity = identity and scale[i] == 1.0
        if not identity:
            e_b, Ab, Gb = _unit_pair(Ab, Gb)
            return AF, e, _stacked(Ab, Gb), e + e_b, 2
    return AF, e, AF, e, 1


@numba.njit(cache=True)
def pbh_pair(A, F, balance):
    """The last pair of :func:`pbh_pairs` (as
    ``sdrectl.diagnostics._pbh_pair``)."""
    AF1, _, AF2, _, count = pbh_pairs(A, F, balance)
    return AF2 if count == 2 else AF1


@numba.njit(cache=True)
def scaled_pbh(AF, eigs, select):
    """``σ_min(AF - λ [I, 0]) / ||AF||_2`` at the selected eigenvalues, each
    conjugate pair once, real ones in real arithmetic (``_scaled_pbh``)."""
    return _scaled_pbh_in(AF, 0, eigs, select,
                          _pair_workspace(AF.shape[0], AF.shape[1]))


@numba.njit(cache=True)
def _scaled_pbh_in(AF, e, eigs, select, work):
    """:func:`scaled_pbh` at ``2^-e λ`` in the workspace `work` (of
    :func:`_pair_workspace`, at least the size of ``AF``), which serves
    the norm and every shift."""
    count = 0
    for i in range(eigs.size):
        if select[i]:
            count += 1
    margins = np.zeros(count)
    if count == 0:
        return margins
    scale = _pair_sigma(AF, 0.0, 0.0, True, work)
    if scale == 0.0:
        return margins
    keys_re = np.empty(count)
    keys_im = np.empty(count)
    values = np.empty(count)
    ndone = 0
    out = 0
    for i in range(eigs.size):
        if not select[i]:
            continue
        re = math.ldexp(eigs[i].real, -e)
        im = math.ldexp(abs(eigs[i].imag), -e)
        found = -1
        for j in range(ndone):
            if keys_re[j] == re and keys_im[j] == im:
                found = j
                break
        if found < 0:
            keys_re[ndone] = re
            keys_im[ndone] = im
            values[ndone] = _pair_sigma(AF, re, im, False, work)
            found = ndone
            ndone += 1
        margins[out] = values[found] / scale
        out += 1
    return margins


@numba.njit(cache=True)
def _pairs_pbh_in(pairs, eigs, select, work):
    """The margins of :func:`pbh_pairs` at the selected eigenvalues: for
    each the larger over the pairs."""
    AF1, e1, AF2, e2, count = pairs
    margins = _scaled_pbh_in(AF1, e1, eigs, select, work)
    if count == 2:
        other = _scaled_pbh_in(AF2, e2, eigs, select, work)
        for i in range(margins.size):
            margins[i] = max(margins[i], other[i])
    return margins


@numba.njit(cache=True)
def _pairs_workspace(pairs):
    AF1 = pairs[0]
    return _pair_workspace(AF1.shape[0], AF1.shape[1])


@numba.njit(cache=True)
def naive_rank(A, B):
    """Rank of ``[B, AB, ..., A^{n-1} B]`` with the threshold of
    ``numpy.linalg.matrix_rank``; -2 if ``dgesdd`` failed."""
    n, m = B.shape
    K = np.empty((n, n * m))
    block = B.copy()
    K[:, :m] = block
    for p in range(1, n):
        block = _mm(A, block)
        K[:, p * m:(p + 1) * m] = block
    if n * m == 0:
        return 0
    if not _all_finite(K):
        return -2                        # overflowed: the reference says so
    s, info = singular_values_gesdd(K)
    if info != 0:
        return -2
    threshold = s[0] * max(n, n * m) * _EPS
    rank = 0
    for v in s:
        if v > threshold:
            rank += 1
    return rank


# ------------------------------------------------------------ figures

@numba.njit(cache=True)
def _smallest(margins):
    smallest = np.inf
    for v in margins:
        smallest = min(smallest, v)
    return smallest


@numba.njit(cache=True)
def all_finite(A, B):
    """No NaN or inf in ``A`` and ``B``."""
    return _all_finite(A) and _all_finite(B)


@numba.njit(cache=True)
def _nonstable_mask(eigs, A, tol, tol_default, discrete):
    """``sdrectl.diagnostics._nonstable_mask``; `tol_default` selects the
    default tolerance instead of `tol`."""
    n = eigs.size
    nonstable = np.zeros(n, dtype=np.bool_)
    if discrete:
        t = math.sqrt(_EPS) if tol_default else tol
        for i in range(n):
            nonstable[i] = abs(eigs[i]) >= 1.0 - t
    else:
        t = math.sqrt(_EPS) * _safe_frobenius(A) if tol_default else tol
        for i in range(n):
            nonstable[i] = eigs[i].real >= -t
    return nonstable


@numba.njit(cache=True)
def _nonstable_margin(pairs, eigs, nonstable):
    """Smallest PBH margin of :func:`pbh_pairs` at the selected modes
    (``inf`` if none), as ``_decide(_nonstable_margins(...))[1]``."""
    return _nonstable_margin_in(pairs, eigs, nonstable,
                                _pairs_workspace(pairs))


@numba.njit(cache=True)
def _nonstable_margin_in(pairs, eigs, nonstable, work):
    for i in range(nonstable.size):
        if nonstable[i]:
            return _smallest(_pairs_pbh_in(pairs, eigs, nonstable, work))
    return np.inf


@numba.njit(cache=True)
def nonstable_margin(A, Apair, F, tol, tol_default, discrete, balance):
    """``(status, margin)`` of :func:`sdrectl.diagnostics.stabilizability`
    (``Apair = A``, ``F = B``) or :func:`~sdrectl.diagnostics.detectability`
    (``Apair = A'``, ``F = C'``): the smallest PBH margin of ``[Apair, F]``
    at the eigenvalues of ``A`` that are not asymptotically stable.
    ``status`` 1: dgeev failed (the caller takes the numpy path)."""
    eigs, info = eigenvalues(A)
    if info != 0:
        return 1, np.nan
    nonstable = _nonstable_mask(eigs, A, tol, tol_default, discrete)
    for i in range(nonstable.size):
        if nonstable[i]:
            return 0, _nonstable_margin(pbh_pairs(Apair, F, balance), eigs,
                                        nonstable)
    return 0, np.inf


@numba.njit(cache=True)
def margins_at(A, F, eigs, balance):
    """:func:`sdrectl.diagnostics.pbh_margins` of ``[A, F]`` at `eigs`
    (complex, 1-D)."""
    pairs = pbh_pairs(A, F, balance)
    return _pairs_pbh_in(pairs, eigs, np.ones(eigs.size, dtype=np.bool_),
                         _pairs_workspace(pairs))


@numba.njit(cache=True)
def margins(A, Apair, F, balance):
    """``(status, margins)``: :func:`margins_at` at the eigenvalues of ``A``
    (``dgeev`` itself: the margins come in the order of
    ``numpy.linalg.eigvals(A)``; status 1 if it failed)."""
    eigs, info = eigvals(A)
    if info != 0:
        return 1, np.zeros(0)
    return 0, margins_at(Apair, F, eigs, balance)


@numba.njit(cache=True)
def figures(A, B, Ct, tol, tol_default, discrete, balance, full):
    """Everything :func:`sdrectl.diagnostics.pointwise_diagnostics` needs of
    the open loop: ``(status, nonstable modes, controllable dimension,
    stabilizability margin, detectability margin, smallest margin at every
    eigenvalue, naive rank)``.

    `tol_default` selects the default mode tolerance instead of `tol`.  The
    margins are the smallest PBH margins of ``(A, B)`` and ``(A', C')`` at
    the nonstable modes (``inf`` if none); at level `full` also the smallest
    margin of ``(A, B)`` over every eigenvalue and the Krylov rank (else NaN
    and -1).  ``status`` is 0, or 1 if dgeev failed, 2 if AB01ND failed, 3
    if dgesdd failed: the caller then takes the numpy/SLICOT path.
    """
    n = A.shape[0]
    eigs, info = eigenvalues(A)
    if info != 0:
        return 1, 0, 0, np.nan, np.nan, np.nan, -1
    ncont, info = staircase(A, B, n * n * _EPS)
    if info != 0:
        return 2, 0, 0, np.nan, np.nan, np.nan, -1
    nonstable = _nonstable_mask(eigs, A, tol, tol_default, discrete)
    count = 0
    for i in range(n):
        if nonstable[i]:
            count += 1
    if full:
        AB = pbh_pairs(A, B, balance)
        every = _pairs_pbh_in(AB, eigs, np.ones(n, dtype=np.bool_),
                              _pairs_workspace(AB))
        stab = _smallest(every[nonstable])
        every_min = _smallest(every)
        naive = naive_rank(A, B)
        if naive == -2:
            return 3, 0, 0, np.nan, np.nan, np.nan, -1
        det = (_nonstable_margin(pbh_pairs(A.T.copy(), Ct, balance), eigs,
                                 nonstable) if count else np.inf)
    elif count:
        every_min = np.nan
        naive = -1
        # one workspace for both pairs and every shift
        AB = pbh_pairs(A, B, balance)
        AC = pbh_pairs(A.T.copy(), Ct, balance)
        work = _pair_workspace(n, max(AB[0].shape[1], AC[0].shape[1]))
        stab = _nonstable_margin_in(AB, eigs, nonstable, work)
        det = _nonstable_margin_in(AC, eigs, nonstable, work)
    else:
        every_min = np.nan
        naive = -1
        stab = np.inf
        det = np.inf
    return 0, count, ncont, stab, det, every_min, naive


@numba.njit(cache=True)
def closed_loop_figures(cl, discrete):
    """``(finite, min damping ratio, max Re λ or |λ|)`` of closed-loop
    eigenvalues (``sdrectl.diagnostics._damping_ratios``); not `finite`:
    the caller takes the numpy path, which propagates NaN its way."""
    smallest = np.inf
    largest = -np.inf
    for z in cl:
        if not (math.isfinite(z.real) and math.isfinite(z.imag)):
            return False, math.nan, math.nan
        if discrete:
            largest = max(largest, abs(z))
            if z == 0:
                ratio = 1.0
            else:
                s = np.log(z)
                magnitude = abs(s)
                ratio = -s.real / magnitude if magnitude > 0 else 0.0
        else:
            largest = max(largest, z.real)
            magnitude = abs(z)
            ratio = -z.real / magnitude if magnitude > 0 else 0.0
        smallest = min(smallest, ratio)
    return True, smallest, largest


def precompile():
    """Compile (or load from numba's cache) the kernels now."""
    A = np.array([[0.0, 1.0], [2.0, -1.0]])
    B = np.array([[0.0], [1.0]])
    for full in (False, True):
        figures(A, B, np.eye(2), 0.0, True, False, True, full)
    closed_loop_figures(np.array([-1.0 + 1.0j]), False)
    all_finite(A, B)
    nonstable_margin(A, A, B, 0.0, True, False, True)
    margins(A, A, B, True)
    margins_at(A, B, np.array([1.0 + 0.0j]), True)
