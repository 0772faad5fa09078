"""Small dense eigen-solvers in plain numba loops (private).

At the sizes of an SDRE step (n = 4 ... 24) LAPACK through SciPy costs
mostly call overhead: workspace queries, blocked drivers that fall back to
their unblocked kernels, level-2 BLAS calls of a few elements each.  This
module ports the unblocked kernels themselves:

* :func:`schur` -- real Schur form ``A = U T U'`` as LAPACK ``dgees``
  (without sorting or balancing) does it: ``dgehd2`` Householder reduction to
  Hessenberg form, ``dorg2r`` accumulation of the reflectors, and the
  Francis double-shift QR of ``dlahqr`` with its Ahues-Tisseur deflation
  test, its exceptional shifts and ``dlanv2`` standardisation of the 2x2
  blocks.  Same signature and return convention as
  :func:`sdrectl._numba_kernels.schur`.
* :func:`eigvals` -- the eigenvalues only (``dlahqr`` with ``wantt`` and
  ``wantz`` false, which only transforms the active window).

Importing this module compiles nothing (``cache=True``); it needs numba.
"""

import math

import numpy as np
import numba

from ._kernel_cache import discard_stale

discard_stale()      # before numba loads a kernel of an edited source

# error_model='numpy': a division by zero gives inf/nan as in Fortran
# instead of raising (and costs no test per division).  'contract' lets
# LLVM fuse multiply-adds (FMA) in the update loops: 10-15 % faster, and
# each fused operation rounds once instead of twice.  dlanv2, whose exact
# zero and sign tests decide the shape of a 2x2 block, is left unfused.
_jit = numba.njit(cache=True, error_model="numpy", fastmath={"contract"})
_jit_strict = numba.njit(cache=True, error_model="numpy")

# LAPACK's dlamch values for IEEE double.
_SAFMIN = 2.0 ** -1022              # dlamch('S')
_EPS = 2.0 ** -53                   # dlamch('E'), relative machine epsilon
_ULP = 2.0 ** -52                   # dlamch('P') = eps * base
# dlanv2's base**int(log(safmin / ulp) / log(base) / 2)
_SAFMN2 = 2.0 ** -485
_SAFMX2 = 1.0 / _SAFMN2
_RFG_SAFMIN = _SAFMIN / _EPS        # dlarfg's rescaling threshold
_SMLNUM = math.sqrt(_SAFMIN) / _ULP  # dgees's scaling range
_BIGNUM = 1.0 / _SMLNUM
_SS_LOW = 2.0 ** -900               # dlarfg's fast path: sum of squares
_SS_HIGH = 2.0 ** 900               # and |alpha| far from under/overflow
_ALPHA_HIGH = 2.0 ** 450


@_jit
def _sign(a, b):
    """Fortran SIGN(a, b) as gfortran computes it: |a| with the sign bit
    of b (so -0.0 counts as negative)."""
    return math.copysign(a, b)


@_jit
def _nrm2(x, start, stop):
    """Overflow-safe 2-norm of ``x[start:stop]``."""
    scale = 0.0
    for i in range(start, stop):
        a = abs(x[i])
        if a > scale:
            scale = a
    if scale == 0.0 or not np.isfinite(scale):
        return scale
    acc = 0.0
    for i in range(start, stop):
        t = x[i] / scale
        acc += t * t
    return scale * math.sqrt(acc)


@_jit
def _larfg(v, n):
    """LAPACK dlarfg on ``v[0:n]`` (alpha = v[0], x = v[1:n]) in place.

    On return ``v[0]`` is beta, ``v[1:n]`` the reflector's tail (its head is
    1); returns tau.  ``H = I - tau [1; v] [1; v]'`` maps alpha, x to beta, 0.
    """
    if n <= 1:
        return 0.0
    alpha = v[0]
    ss = 0.0
    for i in range(1, n):
        ss += v[i] * v[i]
    if _SS_LOW < ss < _SS_HIGH and abs(alpha) < _ALPHA_HIGH:
        # no overflow or underflow possible: the plain formula is as
        # accurate as dnrm2 and dlapy2 and much cheaper at n = 2, 3
        beta = -_sign(math.sqrt(alpha * alpha + ss), alpha)
        tau = (beta - alpha) / beta
        scal = 1.0 / (alpha - beta)
        for i in range(1, n):
            v[i] *= scal
        v[0] = beta
        return tau
    xnorm = _nrm2(v, 1, n)
    if xnorm == 0.0:
        return 0.0
    beta = -_sign(math.hypot(alpha, xnorm), alpha)
    knt = 0
    if abs(beta) < _RFG_SAFMIN:
        rsafmn = 1.0 / _RFG_SAFMIN
        while True:
            knt += 1
            for i in range(1, n):
                v[i] *= rsafmn
            beta *= rsafmn
            alpha *= rsafmn
            if abs(beta) >= _RFG_SAFMIN or knt >= 20:
                break
        xnorm = _nrm2(v, 1, n)
        beta = -_sign(math.hypot(alpha, xnorm), alpha)
    tau = (beta - alpha) / beta
    scal = 1.0 / (alpha - beta)
    for i in range(1, n):
        v[i] *= scal
    for _ in range(knt):
        beta *= _RFG_SAFMIN
    v[0] = beta
    return tau


@_jit
def _reflect_rows(M, v, tau, first, w):
    """``M[first:, first:] = (I - tau v v') M[first:, first:]`` in place
    (dlarf from the left), ``v`` of length ``n - first``; ``w`` is
    workspace of length n."""
    n = M.shape[0]
    for c in range(first, n):
        w[c] = 0.0
    for r in range(n - first):
        vr = v[r]
        for c in range(first, n):
            w[c] += vr * M[first + r, c]
    for r in range(n - first):
        tv = tau * v[r]
        for c in range(first, n):
            M[first + r, c] -= tv * w[c]


@_jit
def _hessenberg(H, Z, want_z):
    """Reduce ``H`` to upper Hessenberg form in place (dgehd2) and, if
    ``want_z``, overwrite ``Z`` with the orthogonal ``Q`` (dorghr/dorg2r),
    ``A = Q H Q'``.  The reflectors' tails are kept below the subdiagonal
    only until ``Q`` is formed; ``H`` is returned with zeros there."""
    n = H.shape[0]
    taus = np.zeros(max(n - 1, 1))
    v = np.empty(n)
    w = np.empty(n)
    for i in range(n - 2):
        m = n - i - 1                       # reflector length, rows i+1..n-1
        for r in range(m):
            v[r] = H[i + 1 + r, i]
        tau = _larfg(v, m)
        taus[i] = tau
        H[i + 1, i] = v[0]
        for r in range(1, m):
            H[i + 1 + r, i] = v[r]          # stored for the Q accumulation
        if tau == 0.0:
            continue
        v[0] = 1.0
        # right: H[:, i+1:] = H[:, i+1:] (I - tau v v')
        for r in range(n):
            s = 0.0
            for c in range(m):
                s += H[r, i + 1 + c] * v[c]
            s *= tau
            for c in range(m):
                H[r, i + 1 + c] -= s * v[c]
        _reflect_rows(H, v, tau, i + 1, w)
    if want_z:
        # Q = H(0) H(1) ... H(n-3), formed backwards as dorg2r does: when
        # H(i) is applied, Q's rows and columns 0..i are still the identity.
        for r in range(n):
            for c in range(n):
                Z[r, c] = 0.0
            Z[r, r] = 1.0
        for i in range(n - 3, -1, -1):
            tau = taus[i]
            if tau == 0.0:
                continue
            m = n - i - 1
            v[0] = 1.0
            for r in range(1, m):
                v[r] = H[i + 1 + r, i]
            _reflect_rows(Z, v, tau, i + 1, w)
    for c in range(n):
        for r in range(c + 2, n):
            H[r, c] = 0.0


@_jit_strict
def _lanv2(a, b, c, d):
    """LAPACK dlanv2 (3.10+, with its rescaling of sigma and temp): the
    standardised Schur factorisation of a real 2x2 block,
    ``[a b; c d] = [cs -sn; sn cs] [aa bb; cc dd] [cs sn; -sn cs]``.

    Returns ``(aa, bb, cc, dd, rt1r, rt1i, rt2r, rt2i, cs, sn)``: either
    ``cc = 0`` (real eigenvalues) or ``aa = dd`` and ``bb cc < 0``."""
    multpl = 4.0
    if c == 0.0:
        cs = 1.0
        sn = 0.0
    elif b == 0.0:
        cs = 0.0
        sn = 1.0
        temp = d
        d = a
        a = temp
        b = -c
        c = 0.0
    elif (a - d) == 0.0 and _sign(1.0, b) != _sign(1.0, c):
        cs = 1.0
        sn = 0.0
    else:
        temp = a - d
        p = 0.5 * temp
        bcmax = max(abs(b), abs(c))
        bcmis = min(abs(b), abs(c)) * _sign(1.0, b) * _sign(1.0, c)
        scale = max(abs(p), bcmax)
        z = (p / scale) * p + (bcmax / scale) * bcmis
        if z >= multpl * _ULP:
            # real eigenvalues
            z = p + _sign(math.sqrt(scale) * math.sqrt(z), p)
            a = d + z
            d = d - (bcmax / z) * bcmis
            tau = math.hypot(c, z)
            cs = z / tau
            sn = c / tau
            b = b - c
            c = 0.0
        else:
            # complex or (almost) equal real eigenvalues: equal diagonal
            count = 0
            sigma = b + c
            while True:
                count += 1
                scale = max(abs(temp), abs(sigma))
                if scale >= _SAFMX2:
                    sigma *= _SAFMN2
                    temp *= _SAFMN2
                    if count <= 20:
                        continue
                if scale <= _SAFMN2:
                    sigma *= _SAFMX2
                    temp *= _SAFMX2
                    if count <= 20:
                        continue
                break
            p = 0.5 * temp
            tau = math.hypot(sigma, temp)
            cs = math.sqrt(0.5 * (1.0 + abs(sigma) / tau))
            sn = -(p / (tau * cs)) * _sign(1.0, sigma)
            aa = a * cs + b * sn
            bb = -a * sn + b * cs
            cc = c * cs + d * sn
            dd = -c * sn + d * cs
            a = aa * cs + cc * sn
            b = bb * cs + dd * sn
            c = -aa * sn + cc * cs
            d = -bb * sn + dd * cs
            temp = 0.5 * (a + d)
            a = temp
            d = temp
            if c != 0.0:
                if b != 0.0:
                    if _sign(1.0, b) == _sign(1.0, c):
                        # real eigenvalues: reduce to upper triangular
                        sab = math.sqrt(abs(b))
                        sac = math.sqrt(abs(c))
                        p = _sign(sab * sac, c)
                        tau = 1.0 / math.sqrt(abs(b + c))
                        a = temp + p
                        d = temp - p
                        b = b - c
                        c = 0.0
                        cs1 = sab * tau
                        sn1 = sac * tau
                        temp = cs * cs1 - sn * sn1
                        sn = cs * sn1 + sn * cs1
                        cs = temp
                else:
                    b = -c
                    c = 0.0
                    temp = cs
                    cs = -sn
                    sn = temp
    rt1r = a
    rt2r = d
    if c == 0.0:
        rt1i = 0.0
        rt2i = 0.0
    else:
        rt1i = math.sqrt(abs(b)) * math.sqrt(abs(c))
        rt2i = -rt1i
    return a, b, c, d, rt1r, rt1i, rt2r, rt2i, cs, sn


@_jit
def _lahqr(H, Zt, wr, wi, wantt, wantz, itmax, legacy_shifts):
    """LAPACK dlahqr on the whole upper Hessenberg ``H`` (ilo = 1,
    ihi = n, iloz = 1, ihiz = n), in place; ``Zt`` is the *transpose* of
    LAPACK's ``Z`` (so the updates of the Schur vectors run along rows).

    Returns info: 0, or the 1-based index ``i > 0`` when the QR iteration
    failed to converge (eigenvalues ``i+1 .. n`` are then in ``wr, wi``, as
    in LAPACK).  ``itmax`` is the number of QR sweeps allowed per
    deflation, LAPACK's ``30 max(10, n)`` (:func:`_itmax`; a parameter so
    that tests can force the failure).  The exceptional shifts follow
    LAPACK >= 3.10 (every 6th sweep since the last deflation, top and
    bottom alternating) unless ``legacy_shifts``, which selects the older
    schedule (the 10th and 20th sweep of each deflation) that some LAPACK
    builds still ship.  Indices below are 0-based:
    LAPACK's ``I``, ``L``, ``K``, ``M`` are ``i + 1`` etc.
    """
    n = H.shape[0]
    if n == 0:
        return 0
    if n == 1:
        wr[0] = H[0, 0]
        wi[0] = 0.0
        return 0
    for j in range(n - 3):
        H[j + 2, j] = 0.0
        H[j + 3, j] = 0.0
    if n >= 3:
        H[n - 1, n - 3] = 0.0
    dat1 = 0.75
    dat2 = -0.4375
    kexsh = 6
    nh = n
    smlnum = _SAFMIN * (nh / _ULP)
    i1 = 0
    i2 = n - 1
    kdefl = 0
    v = np.zeros(3)
    i = n - 1
    while i >= 0:
        l = 0
        converged = False
        for its in range(itmax + 1):
            # look for a single small subdiagonal element
            k = i
            while k > l:
                hkk1 = abs(H[k, k - 1])
                if hkk1 <= smlnum:
                    break
                tst = abs(H[k - 1, k - 1]) + abs(H[k, k])
                if tst == 0.0:
                    if k - 2 >= 0:
                        tst += abs(H[k - 1, k - 2])
                    if k + 1 <= n - 1:
                        tst += abs(H[k + 1, k])
                # Ahues & Tisseur (LAWN 122) conservative criterion
                if hkk1 <= _ULP * tst:
                    hk1k = abs(H[k - 1, k])
                    ab = max(hkk1, hk1k)
                    ba = min(hkk1, hk1k)
                    dkk = abs(H[k, k])
                    dif = abs(H[k - 1, k - 1] - H[k, k])
                    aa = max(dkk, dif)
                    bb = min(dkk, dif)
                    s = aa + ab
                    if ba * (ab / s) <= max(smlnum, _ULP * (bb * (aa / s))):
                        break
                k -= 1
            l = k
            if l > 0:
                H[l, l - 1] = 0.0
            if l >= i - 1:
                converged = True
                break
            kdefl += 1
            if not wantt:
                i1 = l
                i2 = i
            if legacy_shifts:
                bottom = its == 20
                top = its == 10
            else:
                bottom = kdefl % (2 * kexsh) == 0
                top = kdefl % kexsh == 0
            if bottom:
                # exceptional shift (bottom)
                s = abs(H[i, i - 1]) + abs(H[i - 1, i - 2])
                h11 = dat1 * s + H[i, i]
                h12 = dat2 * s
                h21 = s
                h22 = h11
            elif top:
                # exceptional shift (top)
                s = abs(H[l + 1, l]) + abs(H[l + 2, l + 1])
                h11 = dat1 * s + H[l, l]
                h12 = dat2 * s
                h21 = s
                h22 = h11
            else:
                # Francis double shift
                h11 = H[i - 1, i - 1]
                h21 = H[i, i - 1]
                h12 = H[i - 1, i]
                h22 = H[i, i]
            s = abs(h11) + abs(h12) + abs(h21) + abs(h22)
            if s == 0.0:
                rt1r = 0.0
                rt1i = 0.0
                rt2r = 0.0
                rt2i = 0.0
            else:
                h11 /= s
                h21 /= s
                h12 /= s
                h22 /= s
                tr = (h11 + h22) / 2.0
                det = (h11 - tr) * (h22 - tr) - h12 * h21
                rtdisc = math.sqrt(abs(det))
                if det >= 0.0:
                    # complex conjugate shifts
                    rt1r = tr * s
                    rt2r = rt1r
                    rt1i = rtdisc * s
                    rt2i = -rt1i
                else:
                    # real shifts (use only one of them)
                    rt1r = tr + rtdisc
                    rt2r = tr - rtdisc
                    if abs(rt1r - h22) <= abs(rt2r - h22):
                        rt1r = rt1r * s
                        rt2r = rt1r
                    else:
                        rt2r = rt2r * s
                        rt1r = rt2r
                    rt1i = 0.0
                    rt2i = 0.0
            # look for two consecutive small subdiagonal elements
            m = i - 2
            while True:
                h21s = H[m + 1, m]
                s = abs(H[m, m] - rt2r) + abs(rt2i) + abs(h21s)
                h21s = H[m + 1, m] / s
                v[0] = (h21s * H[m, m + 1] + (H[m, m] - rt1r)
                        * ((H[m, m] - rt2r) / s) - rt1i * (rt2i / s))
                v[1] = h21s * (H[m, m] + H[m + 1, m + 1] - rt1r - rt2r)
                v[2] = h21s * H[m + 2, m + 1]
                s = abs(v[0]) + abs(v[1]) + abs(v[2])
                v[0] /= s
                v[1] /= s
                v[2] /= s
                if m == l:
                    break
                h00 = abs(H[m - 1, m - 1])
                if (abs(H[m, m - 1]) * (abs(v[1]) + abs(v[2]))
                        <= _ULP * abs(v[0]) * (h00 + abs(H[m, m])
                                               + abs(H[m + 1, m + 1]))):
                    break
                m -= 1
            # double-shift QR step
            for k in range(m, i):
                nr = min(3, i - k + 1)
                if k > m:
                    for r in range(nr):
                        v[r] = H[k + r, k - 1]
                t1 = _larfg(v, nr)
                if k > m:
                    H[k, k - 1] = v[0]
                    H[k + 1, k - 1] = 0.0
                    if k < i - 1:
                        H[k + 2, k - 1] = 0.0
                elif m > l:
                    # not -H(k, k-1): avoids a bug when v(2), v(3) underflow
                    H[k, k - 1] = H[k, k - 1] * (1.0 - t1)
                v2 = v[1]
                t2 = t1 * v2
                if nr == 3:
                    v3 = v[2]
                    t3 = t1 * v3
                    for j in range(k, i2 + 1):
                        sm = H[k, j] + v2 * H[k + 1, j] + v3 * H[k + 2, j]
                        H[k, j] -= sm * t1
                        H[k + 1, j] -= sm * t2
                        H[k + 2, j] -= sm * t3
                    for j in range(i1, min(k + 3, i) + 1):
                        sm = H[j, k] + v2 * H[j, k + 1] + v3 * H[j, k + 2]
                        H[j, k] -= sm * t1
                        H[j, k + 1] -= sm * t2
                        H[j, k + 2] -= sm * t3
                    if wantz:
                        for j in range(n):
                            sm = (Zt[k, j] + v2 * Zt[k + 1, j]
                                  + v3 * Zt[k + 2, j])
                            Zt[k, j] -= sm * t1
                            Zt[k + 1, j] -= sm * t2
                            Zt[k + 2, j] -= sm * t3
                elif nr == 2:
                    for j in range(k, i2 + 1):
                        sm = H[k, j] + v2 * H[k + 1, j]
                        H[k, j] -= sm * t1
                        H[k + 1, j] -= sm * t2
                    for j in range(i1, i + 1):
                        sm = H[j, k] + v2 * H[j, k + 1]
                        H[j, k] -= sm * t1
                        H[j, k + 1] -= sm * t2
                    if wantz:
                        for j in range(n):
                            sm = Zt[k, j] + v2 * Zt[k + 1, j]
                            Zt[k, j] -= sm * t1
                            Zt[k + 1, j] -= sm * t2
        if not converged:
            return i + 1
        if l == i:
            # one eigenvalue has converged
            wr[i] = H[i, i]
            wi[i] = 0.0
        elif l == i - 1:
            # a pair has converged: standardise the 2x2 block
            (H[i - 1, i - 1], H[i - 1, i], H[i, i - 1], H[i, i],
             wr[i - 1], wi[i - 1], wr[i], wi[i], cs, sn) = _lanv2(
                H[i - 1, i - 1], H[i - 1, i], H[i, i - 1], H[i, i])
            if wantt:
                for j in range(i + 1, i2 + 1):
                    x = H[i - 1, j]
                    y = H[i, j]
                    H[i - 1, j] = cs * x + sn * y
                    H[i, j] = cs * y - sn * x
                for j in range(i1, i - 1):
                    x = H[j, i - 1]
                    y = H[j, i]
                    H[j, i - 1] = cs * x + sn * y
                    H[j, i] = cs * y - sn * x
            if wantz:
                for j in range(n):
                    x = Zt[i - 1, j]
                    y = Zt[i, j]
                    Zt[i - 1, j] = cs * x + sn * y
                    Zt[i, j] = cs * y - sn * x
        kdefl = 0
        i = l - 1
    return 0


@_jit
def _itmax(n):
    """dlahqr's limit of QR sweeps per deflation."""
    return 30 * max(10, n)


@_jit
def _max_abs(A):
    m = 0.0
    for i in range(A.shape[0]):
        for j in range(A.shape[1]):
            a = abs(A[i, j])
            if a > m or a != a:
                m = a
    return m


@_jit
def schur(A, want_vectors):
    """Real Schur form ``A = U T U'``: ``(T, U, wr, wi, info)``; see
    :func:`_schur`."""
    return _schur(A, want_vectors, False)


@_jit
def _schur(A, want_vectors, legacy_shifts):
    """Real Schur form ``A = U T U'``: ``(T, U, wr, wi, info)``.

    The algorithm of LAPACK ``dgees`` with ``sort = 'N'`` (including its
    scaling of matrices with entries outside ``[smlnum, bignum]``) but
    without ``dgebal``'s permutations.  ``T`` is quasi-upper triangular
    with standardised 2x2 blocks (equal diagonal, off-diagonals of opposite
    signs), ``wr + i wi`` are the eigenvalues in the order of ``T``'s
    diagonal, complex pairs with positive imaginary part first.  ``U`` is
    orthogonal if ``want_vectors``, else zeros.  ``info > 0`` means the QR
    iteration failed (LAPACK's convention; ``T``, ``U`` are then not a
    Schur form), and then the caller should use LAPACK.  ``legacy_shifts``
    selects dlahqr's pre-3.10 exceptional shifts (see :func:`_lahqr`).
    """
    n = A.shape[0]
    T = np.empty((n, n))
    for r in range(n):
        for c in range(n):
            T[r, c] = A[r, c]
    U = np.zeros((n, n))
    wr = np.zeros(n)
    wi = np.zeros(n)
    if n == 0:
        return T, U, wr, wi, 0
    anrm = _max_abs(T)
    if not np.isfinite(anrm):
        return T, U, wr, wi, n
    cscale = 1.0
    scalea = False
    if anrm > 0.0 and anrm < _SMLNUM:
        scalea = True
        cscale = _SMLNUM
    elif anrm > _BIGNUM:
        scalea = True
        cscale = _BIGNUM
    if scalea:
        f = cscale / anrm
        for r in range(n):
            for c in range(n):
                T[r, c] *= f
    _hessenberg(T, U, want_vectors)
    if want_vectors:
        U = U.T.copy()
    info = _lahqr(T, U, wr, wi, True, want_vectors, _itmax(n),
                  legacy_shifts)
    if want_vectors:
        U = U.T.copy()
    if n > 2:
        for c in range(n - 2):
            for r in range(c + 2, n):
                T[r, c] = 0.0
    if scalea:
        f = anrm / cscale
        for r in range(n):
            for c in range(max(r - 1, 0), n):
                T[r, c] *= f
        for r in range(n):
            wr[r] = T[r, r]
        if cscale == _SMLNUM and info == 0:
            # scaling back towards underflow: a 2x2 block whose
            # off-diagonal underflowed holds real eigenvalues now (dgees)
            inxt = 0
            for r in range(n - 1):
                if r < inxt:
                    continue
                if wi[r] == 0.0:
                    inxt = r + 1
                else:
                    if T[r + 1, r] == 0.0:
                        wi[r] = 0.0
                        wi[r + 1] = 0.0
                    elif T[r, r + 1] == 0.0:
                        wi[r] = 0.0
                        wi[r + 1] = 0.0
                        for j in range(r):
                            T[j, r], T[j, r + 1] = T[j, r + 1], T[j, r]
                        for j in range(r + 2, n):
                            T[r, j], T[r + 1, j] = T[r + 1, j], T[r, j]
                        if want_vectors:
                            for j in range(n):
                                U[j, r], U[j, r + 1] = U[j, r + 1], U[j, r]
                        T[r, r + 1] = T[r + 1, r]
                        T[r + 1, r] = 0.0
                    inxt = r + 2
        for r in range(info, n):
            wi[r] *= f
    return T, U, wr, wi, info


@_jit
def eigvals(A):
    """Eigenvalues of a real square matrix: ``(wr, wi, info)``.

    Hessenberg reduction and ``dlahqr`` with ``wantt = wantz = False``
    (``dgeev``/``dhseqr`` with ``job = 'E'`` without balancing); same
    scaling and ``info`` convention as :func:`schur`.
    """
    n = A.shape[0]
    H = np.empty((n, n))
    for r in range(n):
        for c in range(n):
            H[r, c] = A[r, c]
    wr = np.zeros(n)
    wi = np.zeros(n)
    if n == 0:
        return wr, wi, 0
    anrm = _max_abs(H)
    if not np.isfinite(anrm):
        return wr, wi, n
    f = 1.0
    if anrm > 0.0 and anrm < _SMLNUM:
        f = _SMLNUM / anrm
    elif anrm > _BIGNUM:
        f = _BIGNUM / anrm
    if f != 1.0:
        for r in range(n):
            for c in range(n):
                H[r, c] *= f
    none = np.empty((0, 0))
    _hessenberg(H, none, False)
    info = _lahqr(H, none, wr, wi, False, False, _itmax(n), False)
    if f != 1.0:
        for r in range(info, n):
            wr[r] /= f
            wi[r] /= f
    return wr, wi, info


_SCLFAC = 2.0
_SFMIN1 = _SAFMIN / _ULP
_SFMAX1 = 1.0 / _SFMIN1
_SFMIN2 = _SFMIN1 * _SCLFAC
_SFMAX2 = 1.0 / _SFMIN2


@_jit
def _balance_scaling(A):
    """Diagonal similarity ``D^-1 A D`` in place, by powers of 2 (the
    scaling loop of LAPACK ``dgebal``, job 'S', ilo = 1, ihi = n): column
    and row 2-norms are brought within a factor 2 where that reduces their
    sum by 5 %.  Returns the scales ``D``."""
    n = A.shape[0]
    scale = np.ones(n)
    noconv = True
    while noconv:
        noconv = False
        for i in range(n):
            c = 0.0
            r = 0.0
            ca = 0.0
            ra = 0.0
            for j in range(n):
                c += A[j, i] * A[j, i]
                r += A[i, j] * A[i, j]
                ca = max(ca, abs(A[j, i]))
                ra = max(ra, abs(A[i, j]))
            c = math.sqrt(c)
            r = math.sqrt(r)
            if c == 0.0 or r == 0.0:
                continue
            if not (np.isfinite(c) and np.isfinite(r)):
                return scale            # dgebal returns info = -3 here
            g = r / _SCLFAC
            f = 1.0
            s = c + r
            while (c < g and max(f, max(c, ca)) < _SFMAX2
                   and min(r, min(g, ra)) > _SFMIN2):
                f *= _SCLFAC
                c *= _SCLFAC
                ca *= _SCLFAC
                r /= _SCLFAC
                g /= _SCLFAC
                ra /= _SCLFAC
            g = c / _SCLFAC
            while (g >= r and max(r, ra) < _SFMAX2
                   and min(min(f, c), min(g, ca)) > _SFMIN2):
                f /= _SCLFAC
                c /= _SCLFAC
                g /= _SCLFAC
                ca /= _SCLFAC
                r *= _SCLFAC
                ra *= _SCLFAC
            if (c + r) >= 0.95 * s:
                continue
            if f < 1.0 and scale[i] < 1.0 and f * scale[i] <= _SFMIN1:
                continue
            if f > 1.0 and scale[i] > 1.0 and scale[i] >= _SFMAX1 / f:
                continue
            g = 1.0 / f
            scale[i] *= f
            noconv = True
            for j in range(n):
                A[i, j] *= g
                A[j, i] *= f
    return scale


@_jit
def eigvals_balanced(A):
    """Eigenvalues after ``dgebal``'s diagonal scaling: ``(wr, wi, info)``.

    What ``dgeev`` (and so ``numpy.linalg.eigvals``) computes, except that
    ``dgebal``'s permutations, which only isolate eigenvalues, are
    skipped.  The scaling is a similarity by powers of 2, exact, and makes
    badly scaled matrices (as SDC matrices with mixed units are) lose no
    accuracy to their largest entries.
    """
    B = A.copy()
    if _max_abs(B) == 0.0 or not np.isfinite(_max_abs(B)):
        return eigvals(B)
    _balance_scaling(B)
    return eigvals(B)


def precompile():
    """Compile (or load from numba's cache) the kernels now, with the
    argument types the compiled callers use (C-contiguous float64)."""
    A = np.array([[-1.0, 2.0, 0.5], [-2.0, -1.0, 0.0], [0.1, 0.0, -3.0]])
    T = schur(A, True)[0]
    schur(A, False)
    eigvals(A)
    eigvals_balanced(A)
