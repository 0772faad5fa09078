r"""Feedforward for elastic-joint PKMs: desired state and torque along a reference.

Given a link-side reference ``q_p(t)`` with its time derivatives, this
module computes the desired state ``x_d = [q_p, q̇_p, φ, φ̇]`` (the state
order of :class:`~sdrectl.plants.ElasticJointPKM`, Eq. 32) and the motor
torque ``u_d`` that make ``x_d`` an exact trajectory of the plant, for the
error-state tracking law ``u = u_d - K(x)(x - x_d)``.  Three steps (paper
Section 2):

1. **Link torque** (Eq. 22 with the transmission force moved to the right):

   .. math::

       \tau_L = N(q)\,\ddot q_p + (V - D)\,\dot q_p + W^T g(q)
              = K(\varphi - q_p) + D(\dot\varphi - \dot q_p),

   where ``V`` of Eq. (24) contains ``D``, and ``W^T g`` is the gravity
   torque (``E q_p - K q_p`` of Eq. 25 without the SDC division).  This is
   the form of :meth:`ElasticJointPKM.sdc_f`.
2. **Motor angles** from the transmission equation, for ``δ = φ - q_p``:

   .. math::

       D\,\dot\delta + K\,\delta = \tau_L(t).

   Where a transmission is damped (``d_i > 0``) this is a *stable* linear
   first-order ODE with the time constant ``ε_i = d_i / k_i`` (about 7 µs on
   the paper's robot), so it is integrated, exactly: on each interval of
   the time grid the forcing ``r = τ_L / k`` is interpolated by the quintic
   Hermite polynomial through ``r, ṙ, r̈`` at both ends, and the linear ODE
   is solved in closed form, ``δ = P(t) + c e^{-(t - t_i)/ε}`` with the
   polynomial particular solution ``P = r - ε ṙ + ε² r̈ - … - ε⁵ r⁽⁵⁾``.
   ``δ̇`` and ``δ̈`` come from the same closed form, never from
   ``(r - δ)/ε`` (which would cancel catastrophically for tiny ε).  The
   integration starts on the slow manifold of the data at ``t[0]``
   (``δ = r - ε ṙ + ε² r̈``: at rest, the static preload); boundary layers
   appear only where the interpolated forcing's third or higher derivative
   jumps, and decay by ``e^{-h/ε}`` (``e^{-1400}`` on the paper's 0.01 s
   grid).  Where ``d_i = 0`` the relation is
   algebraic: ``φ = q_p + τ_L / k``.
3. **Torque** from the rotor equation (Eq. 8, rotor rows of ``A(x)``,
   ``B(x) = [0; 0; 0; (I^r)^{-1}]``):

   .. math::

       u = I^r \ddot\varphi + \tau_L, \qquad
       \ddot\varphi = \ddot q_p + \ddot\delta,

   which needs ``τ̈_L``, hence the reference up to its fourth derivative.

The time derivatives ``τ̇_L, τ̈_L`` are total derivatives along the
reference.  :func:`link_torque_rates` computes them by a five-point central
difference of ``τ_L`` along the Taylor polynomial of the reference at each
sample (``q_p + q̇_p σ + … + q_p⁽⁴⁾ σ⁴/24``, whose derivatives at ``σ = 0``
are the given data, so the differences see exactly the derivatives the data
define).  Without the fourth derivative, ``τ̈_L`` is taken from
second-order differences of ``τ̇_L`` over the time grid.

Samples and the zero-order hold
-------------------------------
All data are *samples at the grid times*.  Where the reference is not
smooth (the jerk of a cycloidal profile jumps where the motion starts and
stops), give the left limits: ``x_d`` is then the continuous state, and the
transmission's boundary layer after the jump lies in the following
interval.  There ``u_d`` has a spike of height ``I^r Δτ̇_L / d`` that decays
with ``ε``; point samples (``sampling='point'``) cannot see it.  With
``sampling='zoh'`` each ``u_d[:, i]`` is the torque that, held constant over
``[t_i, t_{i+1})``, gives the rotors exactly the momentum change of the
reference (rotor equation integrated over the interval):

.. math::

    \bar u_i = \frac{1}{h_i}\Big[I^r\big(\dot\varphi(t_{i+1})
               - \dot\varphi(t_i)\big)
               + \int_{t_i}^{t_{i+1}} \tau_L\, dt\Big],

boundary-layer impulses included.  The last sample has no interval and
keeps its point value.  This is the torque a sampled loop holding ``u`` over
each sample (the paper's 0.01 s RK4 loop) should be fed.

:func:`feedforward_block` wraps the arrays as a static python-control block
whose outputs ``xd[i]``, ``ud[i]`` are the inputs of python-control's
``create_statefbk_iosystem(..., feedfwd_pattern='trajgen')``.
"""

import numbers
from typing import Optional, Sequence, Union

import numpy as np
import control as ct

from .._typing import ArrayLike, FloatArray, Params
from ..exceptions import SDREArgumentError, SDREDimensionError
from .pkm import ElasticJointPKM

__all__ = ["link_torque", "link_torque_rates", "pkm_feedforward",
           "feedforward_block", "FD_STEP"]

FD_STEP = 1e-2
"""Default step [s] of the central differences along the reference's Taylor
polynomial (:func:`link_torque_rates`).  On the paper's reference (time
scale ``T/2π ≈ 0.8 s``) steps of 1e-2 and 5e-3 s give ``τ̇_L, τ̈_L`` that
agree to 1e-10 relative; 4e-2 s is off by 3e-7 (truncation), 2e-3 s by 1e-9
(rounding).  Use about a hundredth of the reference's shortest time
scale."""

_SAMPLING = ("point", "zoh")


# ---------------------------------------------------------------- checks
def _check_plant(plant):
    if not isinstance(plant, ElasticJointPKM):
        raise SDREArgumentError(
            "the feedforward needs an elastic-joint PKM "
            "(sdrectl.plants.ElasticJointPKM, for example elastic_2rrr()); "
            f"received {type(plant).__name__}")
    return plant.nstates // 4


def _time_grid(t):
    t = np.asarray(t, dtype=float)
    if t.ndim != 1 or t.size < 2:
        raise SDREDimensionError(
            f"t must be a 1-D array of at least 2 times; received shape "
            f"{t.shape}")
    if not np.all(np.isfinite(t)):
        raise SDREArgumentError("t must be finite; received NaN or inf")
    if not np.all(np.diff(t) > 0):
        i = int(np.flatnonzero(np.diff(t) <= 0)[0])
        raise SDREArgumentError(
            f"t must be strictly increasing; t[{i}] = {t[i]!r} >= "
            f"t[{i + 1}] = {t[i + 1]!r}")
    return t


def _signal(a, name, n, N):
    a = np.asarray(a, dtype=float)
    if a.shape != (n, N):
        raise SDREDimensionError(
            f"{name} must have shape ({n}, {N}): one row per actuated joint, "
            f"one column per time in t; received shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise SDREArgumentError(f"{name} must be finite; received NaN or inf")
    return a


def _derivatives(arrays, n, N):
    """The reference and its derivatives, checked; the fourth is optional."""
    names = ("qp", "dqp", "ddqp", "dddqp", "ddddqp")
    return [_signal(a, nm, n, N) for a, nm in zip(arrays, names)
            if a is not None or nm != "ddddqp"]


def _merged_params(plant, params):
    if params is None:
        return dict(plant.params)
    if not isinstance(params, dict):
        raise SDREArgumentError(
            f"params must be a dict; received {type(params).__name__}")
    bad = sorted(set(params) - set(plant.params))
    if bad:
        raise SDREArgumentError(
            f"unknown parameter(s) {bad} for {plant.name!r}; valid keys are "
            f"{sorted(plant.params)}")
    merged = dict(plant.params)
    merged.update(params)
    return merged


def _transmission(plant, params):
    """Diagonals ``k, d, I^r`` of the plant's transmissions under `params`."""
    model = plant.model
    model.validate({k: params[k] for k in model.param_defaults})
    c = model.constants({k: params[k] for k in model.param_defaults})
    n = plant.nstates // 4
    return tuple(np.asarray(v, dtype=float).reshape(n)
                 for v in model.transmission(c))


def _fd_step(step):
    if isinstance(step, bool) or not isinstance(step, numbers.Real) \
            or not np.isfinite(step) or step <= 0:
        raise SDREArgumentError(
            f"fd_step must be a positive number of seconds; received {step!r}")
    return float(step)


# ------------------------------------------------------------ link torque
def _link_torque_columns(plant, q, dq, ddq, params, d):
    """``τ_L`` (n, N) for columns of link angles, rates and accelerations."""
    out = np.empty_like(q)
    for j in range(q.shape[1]):
        x = np.concatenate([q[:, j], dq[:, j], q[:, j], dq[:, j]])
        rd = plant.reduced_dynamics(x, params)
        out[:, j] = (rd["N"] @ ddq[:, j] + rd["V"] @ dq[:, j]
                     - d * dq[:, j] + rd["gravity_torque"])
    return out


def link_torque(plant: ElasticJointPKM, qp: ArrayLike, dqp: ArrayLike, ddqp: ArrayLike,
                params: Params = None) -> FloatArray:
    """Torque the transmissions must apply to the links, Eq. (22).

    ``τ_L = N q̈_p + (V - D) q̇_p + W^T g``: the inverse dynamics of the
    reduced link equations; the transmissions deliver it as
    ``K(φ - q_p) + D(φ̇ - q̇_p)``.

    Parameters
    ----------
    plant : ElasticJointPKM
        The robot.
    qp, dqp, ddqp : (n,) or (n, N) array_like
        Actuated link angles [rad], rates [rad/s], accelerations [rad/s²];
        columns are samples.
    params : dict, optional
        Parameter values overriding the plant's (for example a model with
        errors); unknown keys raise.

    Returns
    -------
    ndarray
        ``τ_L`` [Nm], shaped like `qp`.

    Examples
    --------
    At rest the link torque is the gravity torque:

    >>> import numpy as np
    >>> from sdrectl.plants import elastic_2rrr, link_torque
    >>> plant = elastic_2rrr()
    >>> qp = plant.initial_state()[:3]
    >>> tau = link_torque(plant, qp, np.zeros(3), np.zeros(3))
    >>> bool(np.allclose(tau, plant.gravity_torques(qp), rtol=0, atol=1e-12))
    True
    """
    n = _check_plant(plant)
    one = np.ndim(qp) == 1
    cols = []
    for a, nm in ((qp, "qp"), (dqp, "dqp"), (ddqp, "ddqp")):
        if one:
            a = _signal(np.reshape(a, (n, 1)) if np.size(a) == n
                        and np.ndim(a) == 1 else a, nm, n, 1)
        else:
            a = _signal(a, nm, n, np.shape(qp)[-1])
        cols.append(a)
    p = _merged_params(plant, params)
    d = _transmission(plant, p)[1]
    tau = _link_torque_columns(plant, cols[0], cols[1], cols[2], params, d)
    return tau[:, 0] if one else tau


def _taylor_point(derivs, sigma):
    """Angles, rates, accelerations at ``σ`` on the Taylor polynomial
    ``Σ_m a_m σ^m / m!`` of the derivative data ``a_m = derivs[m]``."""
    fact = [1.0, 1.0, 2.0, 6.0, 24.0]
    q = sum(a * (sigma ** m / fact[m]) for m, a in enumerate(derivs))
    dq = sum(a * (sigma ** (m - 1) / fact[m - 1])
             for m, a in enumerate(derivs) if m >= 1)
    ddq = sum(a * (sigma ** (m - 2) / fact[m - 2])
              for m, a in enumerate(derivs) if m >= 2)
    return q, dq, ddq


def _torque_and_rates(plant, derivs, params, d, step):
    """``τ_L, τ̇_L`` and (with four derivatives) ``τ̈_L`` at each column."""
    F = {0: _link_torque_columns(plant, *derivs[:3], params, d)}
    for k in (-2, -1, 1, 2):
        F[k] = _link_torque_columns(plant, *_taylor_point(derivs, k * step),
                                    params, d)
    dtau = (F[-2] - 8.0 * F[-1] + 8.0 * F[1] - F[2]) / (12.0 * step)
    ddtau = None
    if len(derivs) == 5:
        ddtau = (-F[-2] + 16.0 * F[-1] - 30.0 * F[0] + 16.0 * F[1]
                 - F[2]) / (12.0 * step ** 2)
    return F[0], dtau, ddtau


def link_torque_rates(plant: ElasticJointPKM, t: ArrayLike, qp: ArrayLike, dqp: ArrayLike,
                      ddqp: ArrayLike, dddqp: ArrayLike,
                      ddddqp: Optional[ArrayLike] = None, params: Params = None,
                      fd_step: float = FD_STEP
                      ) -> tuple[FloatArray, FloatArray, FloatArray]:
    """``τ_L`` and its total time derivatives along a reference.

    The derivatives are five-point central differences (step `fd_step`) of
    :func:`link_torque` along the Taylor polynomial of the reference at each
    sample; their error is ``O(fd_step⁴)`` plus rounding
    ``O(ε_mach |τ_L| / fd_step²)``.  Without `ddddqp`, ``τ̈_L`` is the
    second-order finite difference of ``τ̇_L`` over the grid `t`.

    Parameters
    ----------
    plant : ElasticJointPKM
    t : (N,) array_like
        Strictly increasing times, s.
    qp, dqp, ddqp, dddqp : (n, N) array_like
        Reference and its first three time derivatives (rad, rad/s, ...).
    ddddqp : (n, N) array_like, optional
        Fourth derivative (rad/s⁴).
    params : dict, optional
        Parameter overrides.
    fd_step : float, optional
        Difference step [s]; default :data:`FD_STEP`.

    Returns
    -------
    tau, dtau, ddtau : (n, N) ndarray
        Nm, Nm/s, Nm/s².

    Examples
    --------
    At rest the link torque (the gravity torque) does not change:

    >>> import numpy as np
    >>> from sdrectl.plants import elastic_2rrr, link_torque_rates
    >>> plant = elastic_2rrr()
    >>> q0 = plant.initial_state()[:3]
    >>> t = np.array([0.0, 0.01])
    >>> z = np.zeros((3, 2))
    >>> tau, dtau, ddtau = link_torque_rates(plant, t, q0[:, None] + z, z,
    ...                                      z, z, z)
    >>> bool(np.abs(dtau).max() < 1e-9 and np.abs(ddtau).max() < 1e-7)
    True
    """
    n = _check_plant(plant)
    t = _time_grid(t)
    derivs = _derivatives((qp, dqp, ddqp, dddqp, ddddqp), n, t.size)
    step = _fd_step(fd_step)
    p = _merged_params(plant, params)
    d = _transmission(plant, p)[1]
    return tuple(_rates(plant, t, derivs, params, d, step))


# ---------------------------------------------------- transmission ODE
def _hermite5(t, left, right):
    """Monomial coefficients (6, n, N-1) in ``u = (t - t_i)/h`` of the
    quintic Hermite interpolant through ``r, ṙ, r̈`` at both ends of each
    interval: the `right` limits at its start, the `left` at its end."""
    h = np.diff(t)
    f0, f1 = right[0][:, :-1], left[0][:, 1:]
    v0, v1 = right[1][:, :-1] * h, left[1][:, 1:] * h
    w0, w1 = right[2][:, :-1] * h ** 2, left[2][:, 1:] * h ** 2
    A = f1 - f0 - v0 - 0.5 * w0
    B = v1 - v0 - w0
    C = w1 - w0
    return np.stack([f0, v0, 0.5 * w0, 10.0 * A - 4.0 * B + 0.5 * C,
                     -15.0 * A + 7.0 * B - C, 6.0 * A - 3.0 * B + 0.5 * C])


def _high_derivatives(c, h, at_end):
    """``r''', r'''', r⁽⁵⁾`` of the interpolant at ``u = 0`` or ``u = 1``."""
    c3, c4, c5 = c[3], c[4], c[5]
    if at_end:
        d3, d4 = 6 * c3 + 24 * c4 + 60 * c5, 24 * c4 + 120 * c5
    else:
        d3, d4 = 6 * c3, 24 * c4
    return d3 / h ** 3, d4 / h ** 4, 120 * c5 / h ** 5


def _slow_part(eps, r, dr, ddr, hi):
    """``P, Ṗ, P̈`` of the particular solution from node data and the
    interpolant's higher derivatives ``hi = (r''', r'''', r⁽⁵⁾)``."""
    e = eps[:, None]
    d3, d4, d5 = hi
    P = r - e * dr + e ** 2 * ddr - e ** 3 * d3 + e ** 4 * d4 - e ** 5 * d5
    dP = dr - e * ddr + e ** 2 * d3 - e ** 3 * d4 + e ** 4 * d5
    ddP = ddr - e * d3 + e ** 2 * d4 - e ** 3 * d5
    return P, dP, ddP


def _transmission_ode(t, left, right, eps):
    """Exact solution ``δ, δ̇, δ̈`` at the grid of ``ε δ̇ + δ = r`` (per
    joint) with quintic-Hermite forcing, and ``∫ r dt`` over each interval.

    `left` and `right` are the limits ``(r, ṙ, r̈)`` at each grid time (the
    same arrays where the forcing is smooth).  The solution starts on the
    slow manifold of the left data at ``t[0]``, ``δ = r - ε ṙ + ε² r̈``.
    Values at ``t[i+1]`` are the left limits from interval ``i``:
    ``δ = P_i + a_i e^{-h/ε}`` with the boundary-layer amplitude ``a_i``.
    """
    r, dr, ddr = left
    h = np.diff(t)
    e = eps[:, None]
    c = _hermite5(t, left, right)
    hi_start = _high_derivatives(c, h, at_end=False)
    hi_end = _high_derivatives(c, h, at_end=True)
    P1, dP1, ddP1 = _slow_part(eps, r[:, 1:], dr[:, 1:], ddr[:, 1:], hi_end)
    damped = eps > 0
    inv = np.where(damped, 1.0 / np.where(damped, eps, 1.0), 0.0)[:, None]
    E = np.where(damped[:, None], np.exp(-h[None, :] * inv), 0.0)  # e^{-h/ε}

    # The jump of the particular solution P at each node (left piece minus
    # right piece) is summed term by term: equal node data cancel exactly,
    # so no difference of nearly equal numbers is ever divided by ε.
    def high(hi, sl):
        return (-e ** 3 * hi[0][:, sl] + e ** 4 * hi[1][:, sl]
                - e ** 5 * hi[2][:, sl])
    data_jump = (-e * (dr - right[1]) + e ** 2 * (ddr - right[2]))[:, :-1]
    jump = data_jump[:, 1:] + high(hi_end, slice(0, -1)) \
        - high(hi_start, slice(1, None))
    amp = np.empty((r.shape[0], h.size))
    start = data_jump[:, 0] - high(hi_start, slice(0, 1))[:, 0]
    amp[:, 0] = np.where(damped, start, 0.0)
    for i in range(1, h.size):
        amp[:, i] = amp[:, i - 1] * E[:, i - 1] + jump[:, i - 1]
    layer = amp * E
    delta = np.concatenate([r[:, :1] - e * dr[:, :1] + e ** 2 * ddr[:, :1],
                            P1 + layer], axis=1)
    ddelta = np.concatenate([dr[:, :1] - e * ddr[:, :1], dP1 - layer * inv],
                            axis=1)
    dddelta = np.concatenate([ddr[:, :1], ddP1 + layer * inv ** 2], axis=1)
    integral = h * (c[0] + c[1] / 2 + c[2] / 3 + c[3] / 4 + c[4] / 5
                    + c[5] / 6)
    return delta, ddelta, dddelta, integral


def _rates(plant, t, derivs, params, d, step):
    """``[τ_L, τ̇_L, τ̈_L]`` at the samples (``τ̈_L`` over the grid if there
    is no fourth derivative)."""
    tau, dtau, ddtau = _torque_and_rates(plant, derivs, params, d, step)
    if ddtau is None:
        ddtau = np.gradient(dtau, t, axis=1, edge_order=2 if t.size > 2 else 1)
    return [tau, dtau, ddtau]


def _right_data(derivs, right_limits, n, N):
    """Right limits of the jerk and fourth derivative (default: the left)."""
    if right_limits is None:
        return [a for a in derivs[3:]]
    if not isinstance(right_limits, (tuple, list)) or len(right_limits) != 2:
        raise SDREArgumentError(
            "right_limits must be a pair (dddqp, ddddqp) of right limits; "
            f"received {type(right_limits).__name__}")
    if (right_limits[1] is None) != (len(derivs) == 4):
        raise SDREArgumentError(
            "right_limits must give the fourth derivative exactly when "
            "ddddqp is given")
    out = [_signal(right_limits[0], "right_limits[0]", n, N)]
    if right_limits[1] is not None:
        out.append(_signal(right_limits[1], "right_limits[1]", n, N))
    return out


def _check_sampling(sampling):
    if sampling not in _SAMPLING:
        raise SDREArgumentError(
            f"sampling must be one of {_SAMPLING}; received {sampling!r}")


def pkm_feedforward(plant: ElasticJointPKM, t: ArrayLike, qp: ArrayLike, dqp: ArrayLike,
                    ddqp: ArrayLike, dddqp: ArrayLike,
                    ddddqp: Optional[ArrayLike] = None, params: Params = None, *,
                    sampling: str = "point",
                    right_limits: Optional[Sequence[ArrayLike]] = None,
                    fd_step: float = FD_STEP, derivative: bool = False
                    ) -> tuple[FloatArray, ...]:
    r"""Desired state and motor torque for a link-side reference.

    Turns ``q_p(t)`` with its derivatives into ``x_d = [q_p, q̇_p, φ, φ̇]``
    and ``u_d`` such that ``x_d`` is an exact trajectory of `plant` under
    ``u_d`` (see the module docstring for the equations and the scheme).

    Parameters
    ----------
    plant : ElasticJointPKM
        The robot (its parameters, or `params`, give the model).
    t : (N,) array_like
        Strictly increasing sample times, s (at least 2).
    qp, dqp, ddqp, dddqp : (n, N) array_like
        Link reference and its first three time derivatives; left limits
        where the jerk jumps.  The acceleration must be continuous (a jump
        of ``q̈_p`` would need an infinite torque).
    ddddqp : (n, N) array_like, optional
        Fourth derivative.  Without it ``τ̈_L`` (hence ``φ̈`` and ``u_d``)
        comes from differences over the grid: second order in the step,
        and wrong next to a jump of the jerk.
    params : dict, optional
        Parameter overrides (for example the 10 % model error); unknown
        keys raise.
    sampling : {'point', 'zoh'}, optional
        ``'point'``: ``u_d`` at the sample times.  ``'zoh'``: the torque
        to hold over ``[t_i, t_{i+1})`` that reproduces the rotors'
        momentum change exactly (last sample: point value).
    right_limits : (dddqp, ddddqp) pair of (n, N) array_like, optional
        Right limits of the jerk and the fourth derivative (``ddddqp`` may
        be None), equal to the left ones except where they jump.  They
        give the forcing on the interval after a jump its true slope, so
        that the ``'zoh'`` torque integrates the link torque there
        correctly (without them the interval after a jerk jump ``Δq⃛``
        gets an error of about ``N Δq⃛ h / 10``).
    fd_step : float, optional
        Step [s] of the differences for ``τ̇_L, τ̈_L``; default
        :data:`FD_STEP`.
    derivative : bool, optional
        Also return ``ẋ_d = [q̇_p, q̈_p, φ̇, φ̈]`` (for Hermite interpolation
        in :func:`feedforward_block`).

    Returns
    -------
    xd : (4n, N) ndarray
        Desired state in the plant's state order.
    ud : (n, N) ndarray
        Desired motor torque, Nm.
    dxd : (4n, N) ndarray
        Only with ``derivative=True``.

    Notes
    -----
    Accuracy on the paper's robot and reference (0.01 s grid): ``q_p, q̇_p``
    are the data; ``φ`` is exact to rounding (the ODE's 7 µs memory sees
    the interpolated forcing only through ``ε³ r⃛``, below 1e-18 rad), ``φ̇``
    to about 1e-9 rad/s next to a jerk jump and rounding elsewhere;
    ``u_d`` to about 1e-9 Nm (the differences for ``τ̈_L``).  Checked
    against the plant: ``ẋ_d = f(x_d) + B u_d`` holds at the samples to
    1e-9 relative, and the plant simulated open loop from ``x_d`` under
    ``u_d`` (adaptive DOP853, tolerances 1e-11) stays within 2.5e-10 rad
    of ``x_d`` over 0.5 s of the motion.  Generating the paper's 10 s at
    0.01 s (1001 samples) takes about 0.9 s of CPU time.

    Examples
    --------
    Holding a configuration: the springs are preloaded by the gravity
    torque and ``u_d`` is the holding torque (``static_equilibrium``).

    >>> import numpy as np
    >>> from sdrectl.plants import elastic_2rrr, pkm_feedforward
    >>> plant = elastic_2rrr()
    >>> q0 = plant.initial_state()[:3]
    >>> t = np.linspace(0.0, 0.1, 11)
    >>> z = np.zeros((3, t.size))
    >>> xd, ud = pkm_feedforward(plant, t, q0[:, None] + z, z, z, z, z)
    >>> x, u = plant.static_equilibrium(q0)
    >>> bool(np.allclose(xd[:, 5], x, rtol=0, atol=1e-15))
    True
    >>> bool(np.allclose(ud[:, 5], u, rtol=1e-12))
    True
    """
    n = _check_plant(plant)
    t = _time_grid(t)
    _check_sampling(sampling)
    derivs = _derivatives((qp, dqp, ddqp, dddqp, ddddqp), n, t.size)
    step = _fd_step(fd_step)
    right = _right_data(derivs, right_limits, n, t.size)
    p = _merged_params(plant, params)
    k, d, ir = _transmission(plant, p)
    left_rates = _rates(plant, t, derivs, params, d, step)
    right_rates = [a.copy() for a in left_rates]
    jumps = np.flatnonzero(np.any(np.any(
        [r != a for r, a in zip(right, derivs[3:])], axis=0), axis=0))
    if jumps.size:
        at = [a[:, jumps] for a in derivs[:3]] + [r[:, jumps] for r in right]
        rj = _torque_and_rates(plant, at, params, d, step)
        for full, part in zip(right_rates[1:], rj[1:]):
            if part is not None:
                full[:, jumps] = part
    kc = k[:, None]
    tau = left_rates[0]
    delta, ddelta, dddelta, integral = _transmission_ode(
        t, [a / kc for a in left_rates], [a / kc for a in right_rates], d / k)
    q, dq, ddq = derivs[:3]
    phi, dphi, ddphi = q + delta, dq + ddelta, ddq + dddelta
    xd = np.concatenate([q, dq, phi, dphi])
    irc = ir[:, None]
    ud = irc * ddphi + tau
    if sampling == "zoh":
        ud[:, :-1] = (irc * np.diff(dphi, axis=1)
                      + kc * integral) / np.diff(t)
    if derivative:
        return xd, ud, np.concatenate([dq, ddq, dphi, ddphi])
    return xd, ud


# ------------------------------------------------------------- the block
def _no_update(t, x, u, params):
    """Update function of a stateless block (picklable, unlike a lambda)."""
    return np.zeros(0)


class _SampleTable:
    """Output function of :func:`feedforward_block`: a lookup table."""

    def __init__(self, t, values, slopes, discrete, kind):
        self.t = t
        self.values = values            # (p, N)
        self.slopes = slopes            # (p, N) or None: Hermite rows
        self.discrete = discrete
        self.kind = kind        # per row: 'hermite', 'linear', 'previous'
        span = t[-1] - t[0]
        self.tol = 1e-9 * max(span / max(t.size - 1, 1), 1e-300)

    def _index(self, t):
        """Sample at or before `t` (a sample within rounding counts as at)."""
        tg = self.t
        i = int(np.searchsorted(tg, t, side="right")) - 1
        if i + 1 < tg.size and tg[i + 1] - t <= self.tol:
            i += 1
        return min(max(i, 0), tg.size - 1)

    def __call__(self, t, x, u, params):
        t = float(t)
        tg, V = self.t, self.values
        if t <= tg[0]:
            return V[:, 0].copy()
        if t >= tg[-1]:
            return V[:, -1].copy()
        i = self._index(t)
        if self.discrete or tg[i] == t:
            return V[:, i].copy()
        h = tg[i + 1] - tg[i]
        s = (t - tg[i]) / h
        out = V[:, i] + s * (V[:, i + 1] - V[:, i])             # linear
        prev = self.kind == "previous"
        out[prev] = V[prev, i]
        herm = self.kind == "hermite"
        if herm.any():
            y0, y1 = V[herm, i], V[herm, i + 1]
            m0, m1 = self.slopes[herm, i] * h, self.slopes[herm, i + 1] * h
            s2, s3 = s * s, s * s * s
            out[herm] = ((2 * s3 - 3 * s2 + 1) * y0 + (s3 - 2 * s2 + s) * m0
                         + (-2 * s3 + 3 * s2) * y1 + (s3 - s2) * m1)
        return out


def _labels(labels, name, count):
    if isinstance(labels, str):
        return [labels.format(i=i) for i in range(count)]
    if isinstance(labels, (list, tuple)) and \
            all(isinstance(s, str) for s in labels):
        if len(labels) != count:
            raise SDREDimensionError(
                f"{name} must have {count} names; received {len(labels)}")
        return list(labels)
    raise SDREArgumentError(
        f"{name} must be a format string like '{name[:2]}[{{i}}]' or a list "
        f"of {count} names; received {labels!r}")


def feedforward_block(t: ArrayLike, xd: ArrayLike, ud: ArrayLike, *,
                      dxd: Optional[ArrayLike] = None, dt: float = 0,
                      xd_labels: Union[str, list[str]] = "xd[{i}]",
                      ud_labels: Union[str, list[str]] = "ud[{i}]",
                      ud_kind: str = "linear", name: str = "trajgen"
                      ) -> ct.NonlinearIOSystem:
    """Precomputed ``x_d, u_d`` as a static python-control block.

    Parameters
    ----------
    t : (N,) array_like
        Strictly increasing sample times, s.
    xd : (nx, N) array_like
        Desired state (for example from :func:`pkm_feedforward`).
    ud : (nu, N) array_like
        Desired input.
    dxd : (nx, N) array_like, optional
        Time derivative of `xd`; in continuous time it makes the
        interpolation of `xd` cubic Hermite (exact to ``O(h⁴)``) instead of
        linear.
    dt : 0, True or float, optional
        Timebase.  Discrete time: the output at time ``t`` is the sample at
        or before ``t`` (times within 1e-9 of a step of a sample count as
        that sample).  Continuous time: interpolation between samples.
        Before ``t[0]`` and after ``t[-1]`` the end samples are held.
    xd_labels, ud_labels : str or list of str, optional
        Output names; the defaults are the input names of
        ``ct.create_statefbk_iosystem(..., feedfwd_pattern='trajgen')``.
    ud_kind : {'linear', 'previous'}, optional
        Continuous-time interpolation of `ud`; ``'previous'`` holds each
        sample (use it for ``sampling='zoh'`` torques).
    name : str, optional
        Block name.

    Returns
    -------
    control.NonlinearIOSystem
        No inputs, no states, outputs ``xd_labels + ud_labels``.
        Deterministic and picklable.

    Examples
    --------
    >>> import numpy as np
    >>> from sdrectl.plants import feedforward_block
    >>> t = np.array([0.0, 1.0, 2.0])
    >>> ff = feedforward_block(t, [[0.0, 1.0, 4.0]], [[5.0, 6.0, 7.0]],
    ...                        dt=1.0)
    >>> ff.output_labels, ff.ninputs, ff.nstates
    (['xd[0]', 'ud[0]'], 0, 0)
    >>> ff.output(1.0, [], []).tolist()
    [1.0, 6.0]
    """
    t = _time_grid(t)
    N = t.size
    xd = np.asarray(xd, dtype=float)
    ud = np.asarray(ud, dtype=float)
    if xd.ndim != 2 or xd.shape[1] != N:
        raise SDREDimensionError(
            f"xd must have shape (nstates, {N}) (one column per time in t); "
            f"received shape {xd.shape}")
    if ud.ndim != 2 or ud.shape[1] != N:
        raise SDREDimensionError(
            f"ud must have shape (ninputs, {N}) (one column per time in t); "
            f"received shape {ud.shape}")
    for a, nm in ((xd, "xd"), (ud, "ud")):
        if not np.all(np.isfinite(a)):
            raise SDREArgumentError(
                f"{nm} must be finite; received NaN or inf")
    if ud_kind not in ("linear", "previous"):
        raise SDREArgumentError(
            f"ud_kind must be 'linear' or 'previous'; received {ud_kind!r}")
    nx, nu = xd.shape[0], ud.shape[0]
    slopes = None
    xkind = "linear"
    if dxd is not None:
        dxd = _signal(dxd, "dxd", nx, N)
        slopes = np.concatenate([dxd, np.zeros((nu, N))])
        xkind = "hermite"
    kind = np.array([xkind] * nx + [ud_kind] * nu)
    outputs = _labels(xd_labels, "xd_labels", nx) + \
        _labels(ud_labels, "ud_labels", nu)
    discrete = dt is True or (dt is not None and dt != 0)
    table = _SampleTable(t, np.concatenate([xd, ud]), slopes, discrete, kind)
    return ct.nlsys(_no_update, table, inputs=0, states=0, outputs=outputs,
                    dt=dt, name=name)
