"""Compiled (numba) evaluation of the 2-RRR SDC matrices ``A(x)``.

:func:`sdc_rows` does what
:meth:`sdrectl.plants.ElasticJointPKM.sdc_matrices` does for the 2-RRR: the
closed-form start and Newton polish of the dependent joints, ``W``, ``N``,
``V``, ``E`` (Eqs. 15-25) and the linear solve for rows ``n:2n`` of ``A``
(Eqs. 27-29).  It compiles the generated open-tree code of
:mod:`sdrectl.plants._rrr2_generated` unchanged.

The kernel never raises: every case the Python path turns into an error
(drive singularity, other assembly branch, Newton failure, gravity SDC
undefined) returns a non-zero status, and the caller re-evaluates the state
on the Python path, which raises the documented error with its message (or,
where Newton only needed the restart from the reference configuration,
returns the answer).

:func:`rk4_kernel` takes a whole RK4 sample of the plant in one call (the
four stages of :func:`sdrectl.discretize` with ``A(x) x + B u`` each), for
:meth:`sdrectl.plants.Elastic2RRR._zoh_step`.  Its one-time compilation
re-optimises the linked generated code (about 5 s of CPU more than the SDC
kernels alone); loading it from the cache takes milliseconds.

Importing this module compiles nothing; the first call compiles (or loads
from numba's on-disk cache, ``cache=True``) the kernel and the two generated
functions.  Results agree with the Python path to rounding (about 1e-15
relative; the operations are the same but BLAS may fuse multiply-adds).
"""

import math

import numpy as np
import numba

from .._numba_kernels import mm as _mm, solve_small as _solve_small
from . import _rrr2_generated as _gen
from .._kernel_cache import discard_stale

discard_stale()      # before numba loads a kernel of an edited source

OK, NEWTON_FAILED, WRONG_BRANCH, SINGULAR, GRAVITY_DOMAIN, NONFINITE = range(6)

_closure = numba.njit(cache=True)(_gen.closure)
_dynamics_terms = numba.njit(cache=True)(_gen.dynamics_terms)


@numba.njit(cache=True)
def _wrap(a):
    return (a + math.pi) % (2.0 * math.pi) - math.pi


@numba.njit(cache=True)
def _closed_form_start(t1, t2, t3, geo, branch):
    """q_s by circle intersection (mirrors ``rrr2._closure_closed_form``)."""
    a1, a2, a3, a4, a5, b1 = geo[0], geo[1], geo[2], geo[3], geo[4], geo[5]
    Rx = a1 * math.cos(t1) + a3 * math.cos(t1 + t3)
    Ry = a1 * math.sin(t1) + a3 * math.sin(t1 + t3)
    Nx = b1 + a2 * math.cos(t2)
    Ny = a2 * math.sin(t2)
    dx, dy = Rx - Nx, Ry - Ny
    d2 = dx * dx + dy * dy
    d = math.sqrt(d2)
    cs = (a4 ** 2 + d2 - a5 ** 2) / (2 * a4 * d)
    if abs(cs) > 1:
        return False, 0.0, 0.0
    base = math.atan2(dy, dx)
    for sg in (1.0, -1.0):
        th24 = base + sg * math.acos(cs)
        Sx, Sy = Nx + a4 * math.cos(th24), Ny + a4 * math.sin(th24)
        th135 = math.atan2(Sy - Ry, Sx - Rx)
        if math.copysign(1.0, math.sin(th24 - th135)) == branch:
            return True, _wrap(th24 - t2), _wrap(th135 - t1 - t3)
    return False, 0.0, 0.0


@numba.njit(cache=True)
def _dynamics_into(q, qd, p, out):
    """The generated open-tree terms, copied into the array `out` (75,)."""
    terms = _dynamics_terms(q, qd, p)
    for i in range(75):
        out[i] = terms[i]


@numba.njit(cache=True)
def _assembly_kernel(x, p, geo, branch, newton_tol, maxiter, cond_max,
                     q, W, Jsi, qd):
    """Dependent joints, ``W``, ``J_s^{-1}`` and ``qdot``; return a status.

    Fills ``q`` (5,), ``W`` (5, 3), ``Jsi`` (2, 2) and ``qd`` (5,).
    """
    t1, t2, t3 = x[0], x[1], x[2]
    found, s0, s1 = _closed_form_start(t1, t2, t3, geo, branch)
    if not found:
        return NEWTON_FAILED
    q[0], q[1], q[2], q[3], q[4] = t1, t2, t3, s0, s1
    # Newton polish (mirrors ElasticJointPKM._newton2); J is the Jacobian of
    # the iterate before the last, rounding-size step.
    extra = False
    converged = False
    f = _closure(q, p)
    for _ in range(maxiter):
        f = _closure(q, p)
        p0, p1 = f[0], f[1]
        a, b = f[2 + 3], f[2 + 4]
        cc, dd = f[2 + 5 + 3], f[2 + 5 + 4]
        det = a * dd - b * cc
        n1 = max(abs(a) + abs(cc), abs(b) + abs(dd))
        ninf = max(abs(a) + abs(b), abs(cc) + abs(dd))
        if not (det != 0.0 and n1 * ninf < 1e16 * abs(det)):
            return NEWTON_FAILED
        d0 = (dd * p0 - b * p1) / det
        d1 = (a * p1 - cc * p0) / det
        big = max(abs(d0), abs(d1))
        if big > 0.5:
            d0 *= 0.5 / big
            d1 *= 0.5 / big
        q[3] -= d0
        q[4] -= d1
        if extra:
            converged = True
            break
        jmax = 0.0
        for i in range(2, 12):
            jmax = max(jmax, abs(f[i]))
        if big < newton_tol or max(abs(p0), abs(p1)) <= 8e-16 * jmax:
            extra = True
    if not converged:
        return NEWTON_FAILED
    # J_s, its inverse and condition number (mirrors pkm._inv_det)
    a, b = f[5], f[6]
    cc, dd = f[10], f[11]
    det = a * dd - b * cc
    if det == 0.0:
        return SINGULAR
    if math.copysign(1.0, det) != branch:
        return WRONG_BRANCH
    n1 = max(abs(a) + abs(cc), abs(b) + abs(dd))
    ninf = max(abs(a) + abs(b), abs(cc) + abs(dd))
    if not n1 * ninf / abs(det) <= cond_max:
        return SINGULAR
    Jsi[0, 0], Jsi[0, 1] = dd / det, -b / det
    Jsi[1, 0], Jsi[1, 1] = -cc / det, a / det
    W[:, :] = 0.0
    for j in range(3):
        W[j, j] = 1.0
    for r in range(2):
        for j in range(3):                                   # Eq. (15)
            W[3 + r, j] = -(Jsi[r, 0] * f[2 + j] + Jsi[r, 1] * f[7 + j])
    for i in range(5):
        qd[i] = W[i, 0] * x[3] + W[i, 1] * x[4] + W[i, 2] * x[5]
    return OK


@numba.njit(cache=True)
def _sdc_rows_kernel(x, W, Jsi, terms, k, d, angle_min, norm_gravity, A):
    """Rows 3:6 of ``A`` (Eqs. 23-29) from the open-tree terms; a status."""
    M = terms[:25].copy().reshape(5, 5)
    C = terms[25:50].copy().reshape(5, 5)
    Gs = terms[50:65].copy().reshape(5, 3)
    Jdot = terms[65:75].copy().reshape(2, 5)
    Xd = -_mm(Jsi, _mm(Jdot, W))                             # Eq. (16)
    WT = W.T.copy()
    N = _mm(WT, _mm(M, W))                                   # Eq. (23)
    V = _mm(WT, _mm(M[:, 3:].copy(), Xd) + _mm(C, W))        # Eq. (24)
    G = np.empty((5, 3))
    if norm_gravity:
        nn = x[0] * x[0] + x[1] * x[1] + x[2] * x[2]
        if nn < angle_min ** 2:
            return GRAVITY_DOMAIN
        for i in range(5):
            gi = Gs[i, 0] + Gs[i, 1] + Gs[i, 2]
            for j in range(3):
                G[i, j] = gi * x[j] / nn
    else:
        for j in range(3):
            used = False
            for i in range(5):
                used = used or Gs[i, j] != 0.0
            if used and abs(x[j]) < angle_min:
                return GRAVITY_DOMAIN
            den = x[j] if used else 1.0
            for i in range(5):
                G[i, j] = Gs[i, j] / den
    E = _mm(WT, G)                                           # Eq. (25)
    rhs = np.zeros((3, 12))
    for i in range(3):
        for j in range(3):
            rhs[i, j] = -E[i, j]
            rhs[i, 3 + j] = -V[i, j]
        rhs[i, i] -= k[i]
        rhs[i, 3 + i] -= d[i]
        rhs[i, 6 + i] = k[i]
        rhs[i, 9 + i] = d[i]
    A[3:6, :] = _solve_small(N, rhs)                         # Eqs. (28)-(29)
    return OK


@numba.njit(cache=True)
def sdc_rows(x, p, geo, k, d, branch, newton_tol, maxiter, cond_max,
             angle_min, norm_gravity, A):
    """Fill rows 3:6 of the preset 12x12 ``A``; return the status.

    One compiled call: the arithmetic costs about 4 µs and each call from
    Python about 3 µs more, so the three kernels are joined here (about
    2 s more of one-time compilation).
    """
    q = np.empty(5)
    W = np.empty((5, 3))
    Jsi = np.empty((2, 2))
    qd = np.empty(5)
    status = _assembly_kernel(x, p, geo, branch, newton_tol, maxiter,
                              cond_max, q, W, Jsi, qd)
    if status != OK:
        return status
    terms = np.empty(75)
    _dynamics_into(q, qd, p, terms)
    return _sdc_rows_kernel(x, W, Jsi, terms, k, d, angle_min, norm_gravity,
                            A)


@numba.njit(cache=True)
def _derivative_kernel(x, u, p, geo, k, d, A0, B, branch, newton_tol, maxiter,
                       cond_max, angle_min, norm_gravity, q, W, Jsi, qd,
                       terms, A, dx):
    """``dx = A(x) x + B u`` into `dx`, with the work arrays given; a status."""
    status = _assembly_kernel(x, p, geo, branch, newton_tol, maxiter,
                              cond_max, q, W, Jsi, qd)
    if status != OK:
        return status
    _dynamics_into(q, qd, p, terms)
    A[:, :] = A0
    status = _sdc_rows_kernel(x, W, Jsi, terms, k, d, angle_min,
                              norm_gravity, A)
    if status != OK:
        return status
    n, m = A.shape[0], B.shape[1]
    for i in range(n):
        acc = 0.0
        for j in range(n):
            acc += A[i, j] * x[j]
        bu = 0.0
        for j in range(m):
            bu += B[i, j] * u[j]
        dx[i] = acc + bu
    return OK


@numba.njit(cache=True)
def _finite(v):
    for i in range(v.size):
        if not math.isfinite(v[i]):
            return False
    return True


@numba.njit(cache=True)
def rk4_kernel(x0, u, h, substeps, p, geo, k, d, A0, B, branch, newton_tol,
               maxiter, cond_max, angle_min, norm_gravity, out):
    """`substeps` classical RK4 steps of ``A(x) x + B u`` with `u` held.

    Writes the final state into `out` and returns :data:`OK`, or the status
    of the first stage the kernel cannot evaluate (``NONFINITE`` when a
    stage state or the result is not finite).  The stage arithmetic is that
    of :func:`sdrectl.discretize._rk4`, operation for operation.
    """
    n = x0.size
    q = np.empty(5)
    W = np.empty((5, 3))
    Jsi = np.empty((2, 2))
    qd = np.empty(5)
    terms = np.empty(75)
    A = np.empty((n, n))
    slopes = np.empty((4, n))               # k1 ... k4 of the stages
    xs = np.empty(n)
    x = x0.copy()
    half, sixth = 0.5 * h, h / 6.0
    for _ in range(substeps):
        # stage 0 at x, stage s > 0 at x + step * slopes[s - 1]
        for s in range(4):
            if s == 0:
                stage = x
            else:
                step = half if s < 3 else h
                for i in range(n):
                    xs[i] = x[i] + step * slopes[s - 1, i]
                if not _finite(xs):
                    return NONFINITE
                stage = xs
            status = _derivative_kernel(stage, u, p, geo, k, d, A0, B,
                                        branch, newton_tol, maxiter,
                                        cond_max, angle_min, norm_gravity,
                                        q, W, Jsi, qd, terms, A,
                                        slopes[s])
            if status != OK:
                return status
        for i in range(n):
            x[i] = x[i] + sixth * (((slopes[0, i] + 2.0 * slopes[1, i])
                                    + 2.0 * slopes[2, i]) + slopes[3, i])
        if not _finite(x):
            return NONFINITE
    out[:] = x
    return OK


def precompile():
    """Compile (or load from numba's cache) the kernels now.

    A program about to start worker processes calls this once first, so
    that the workers load the cache instead of each compiling the kernels
    (about 12 s of CPU per process on a fresh machine).
    """
    from .rrr2 import elastic_2rrr
    plant = elastic_2rrr(compiled=True)
    x = plant.initial_state()
    plant.sdc(x)
    plant._zoh_step("rk4", x, np.zeros(plant.ninputs), 1e-3, 1,
                    dict(plant.params))

