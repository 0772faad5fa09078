"""Reference motion of the paper, Eqs. (104)–(107), as arrays and as a block.

The platform's point P and its orientation follow a cycloidal
(rest-to-rest) profile over the motion period ``T`` and then stay put:

.. math::

    L^r(t) = L_0 + \\Delta L\\, s(t), \\qquad
    s(t) = \\frac{1}{T}\\Big[t - \\frac{T}{2\\pi}\\sin\\frac{2\\pi t}{T}\\Big]
    \\ (0 \\le t \\le T), \\quad s(t) = 1\\ (t > T),

with ``L_0 = (0.25 m, 0.90 m, 15 deg)`` and ``ΔL = (0.3 m, -0.3 m, 15 deg)``.
Angles are in radians everywhere in sdrectl; the conversion to degrees for
an interpretation of the paper's weights happens at the tracker's interface
(:mod:`sdrectl.paper.cases`).

:func:`reference_block` wraps the reference as a python-control block with
no inputs and no states whose outputs carry the tracker's reference names,
so ``ct.interconnect`` joins it to the tracker by name.  In joint space the
pose is converted with the plant's inverse kinematics and the rate with
Eq. (38) (:meth:`ElasticJointPKM.joint_velocity`).  With a sample time the
block computes the reference on the sample grid once, when it is built.

:func:`paper_joint_trajectory` gives the joint-space reference with its
derivatives up to the fourth, and :func:`paper_feedforward` the desired
state and motor torque along it (:func:`sdrectl.plants.pkm_feedforward`),
for a tracker of the form ``u = u_d - K(x)(x - x_d)``.
"""

import numbers
from typing import Optional, Sequence

import numpy as np
from numpy.polynomial import chebyshev
import control as ct

from .._typing import ArrayLike, FloatArray, Params
from ..exceptions import SDREArgumentError, SDREDimensionError
from ..plants.pkm import ElasticJointPKM
from ..plants.trajectory import FD_STEP, pkm_feedforward

__all__ = ["MOTION_PERIOD", "START_POSE", "POSE_CHANGE", "profile",
           "profile_derivatives", "reference_pose", "reference_rate",
           "reference_acceleration", "reference_block", "joint_reference",
           "task_reference", "paper_joint_trajectory", "paper_feedforward"]

MOTION_PERIOD = 5.0
"""Motion period ``T`` of Eqs. (104)–(106), seconds."""

START_POSE = np.array([0.25, 0.90, np.deg2rad(15.0)])
"""``(x_P, y_P, θ135)`` of the reference at ``t = 0``: m, m, rad."""

POSE_CHANGE = np.array([0.30, -0.30, np.deg2rad(15.0)])
"""Total change of ``(x_P, y_P, θ135)`` over the motion: m, m, rad."""


def _check_period(T):
    if isinstance(T, bool) or not isinstance(T, numbers.Real) \
            or not np.isfinite(T) or T <= 0:
        raise SDREArgumentError(
            f"the motion period T must be a positive number of seconds; "
            f"received {T!r}")
    return float(T)


def profile(t: ArrayLike, T: float = MOTION_PERIOD
            ) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Normalised cycloidal profile ``s(t)`` and its first two derivatives.

    ``s`` rises from 0 at ``t <= 0`` to 1 at ``t >= T`` with zero velocity
    and acceleration at both ends (the bracket of Eqs. (104)–(106)).

    Parameters
    ----------
    t : float or array_like
        Time, s.
    T : float, optional
        Motion period, s; default 5 (the paper's).

    Returns
    -------
    s, ds, dds : ndarray
        ``s(t)``, ``ṡ(t)`` (1/s) and ``s̈(t)`` (1/s²), shaped like `t`.

    Examples
    --------
    >>> from sdrectl.paper.reference import profile
    >>> s, ds, dds = profile([0.0, 2.5, 5.0, 7.0])
    >>> s.round(6).tolist(), ds.round(6).tolist()
    ([0.0, 0.5, 1.0, 1.0], [0.0, 0.4, 0.0, 0.0])
    """
    T = _check_period(T)
    t = np.asarray(t, dtype=float)
    w = 2.0 * np.pi / T
    moving = (t > 0.0) & (t < T)
    tc = np.clip(t, 0.0, T)
    s = np.where(t >= T, 1.0, (tc - np.sin(w * tc) / w) / T)
    s = np.where(t <= 0.0, 0.0, s)
    ds = np.where(moving, (1.0 - np.cos(w * tc)) / T, 0.0)
    dds = np.where(moving, w * np.sin(w * tc) / T, 0.0)
    return s, ds, dds


def reference_pose(t: ArrayLike, T: float = MOTION_PERIOD) -> FloatArray:
    """Reference pose ``z(t) = (x_P^r, y_P^r, θ135^r)``, Eqs. (104)–(107).

    Parameters
    ----------
    t : float or array_like
        Time, s.
    T : float, optional
        Motion period, s.

    Returns
    -------
    ndarray
        Shape ``(3,)`` for scalar `t`, else ``(3, len(t))``: metres, metres,
        radians.

    Examples
    --------
    >>> import numpy as np
    >>> from sdrectl.paper.reference import reference_pose
    >>> x, y, th = reference_pose(10.0)
    >>> round(float(x), 12), round(float(y), 12), round(float(np.rad2deg(th)), 9)
    (0.55, 0.6, 30.0)
    """
    s, _, _ = profile(t, T)
    return START_POSE.reshape((3,) + (1,) * s.ndim) + \
        POSE_CHANGE.reshape((3,) + (1,) * s.ndim) * s


def reference_rate(t: ArrayLike, T: float = MOTION_PERIOD) -> FloatArray:
    """Time derivative of :func:`reference_pose`: m/s, m/s, rad/s.

    Examples
    --------
    >>> from sdrectl.paper.reference import reference_rate
    >>> reference_rate(2.5).round(6).tolist()      # peak rate, t = T/2
    [0.12, -0.12, 0.10472]
    """
    _, ds, _ = profile(t, T)
    return POSE_CHANGE.reshape((3,) + (1,) * ds.ndim) * ds + 0.0  # no -0.0


def reference_acceleration(t: ArrayLike, T: float = MOTION_PERIOD) -> FloatArray:
    """Second time derivative of :func:`reference_pose`: m/s², m/s², rad/s².

    Examples
    --------
    >>> from sdrectl.paper.reference import reference_acceleration
    >>> reference_acceleration(1.25).round(6).tolist()
    [0.075398, -0.075398, 0.065797]
    """
    _, _, dds = profile(t, T)
    return POSE_CHANGE.reshape((3,) + (1,) * dds.ndim) * dds + 0.0


def task_reference(t: float, T: float = MOTION_PERIOD) -> FloatArray:
    """Task-space reference ``[pose, pose rate]`` (6,) at one time ``t``.

    Examples
    --------
    >>> from sdrectl.paper.reference import task_reference
    >>> task_reference(0.0).round(4).tolist()
    [0.25, 0.9, 0.2618, 0.0, 0.0, 0.0]
    """
    return np.concatenate([reference_pose(float(t), T),
                           reference_rate(float(t), T)])


def joint_reference(plant: ElasticJointPKM, t: float, T: float = MOTION_PERIOD,
                    q_guess: Optional[ArrayLike] = None) -> FloatArray:
    """Joint-space reference ``[q_p^r, q̇_p^r]`` (6,) at one time ``t``.

    The pose is mapped by the plant's inverse kinematics (the assembly
    branch of the paper's initial configuration) and the pose rate by
    Eq. (38), ``q̇ = J_c^{-1} [0; L̇]``.

    Parameters
    ----------
    plant : ElasticJointPKM
        Supplies ``inverse_kinematics(pose)`` and
        ``joint_velocity(q, pose_rate)``.
    t : float
        Time, s.
    T : float, optional
        Motion period, s.
    q_guess : array_like, optional
        Unused by closed-form inverse kinematics; kept for plants that
        solve it iteratively.

    Returns
    -------
    ndarray
        ``[θ1, θ2, θ3, θ̇1, θ̇2, θ̇3]`` in rad and rad/s.
    """
    pose = reference_pose(float(t), T)
    rate = reference_rate(float(t), T)
    q = np.asarray(plant.inverse_kinematics(pose), dtype=float).reshape(-1)
    dq = np.asarray(plant.joint_velocity(q, rate), dtype=float).reshape(-1)
    return np.concatenate([q[:3], dq[:3]])


def profile_derivatives(t: ArrayLike, T: float = MOTION_PERIOD, side: str = "left"
                        ) -> FloatArray:
    """``s(t)`` and its first four time derivatives, one-sided at the kinks.

    The cycloidal profile is C² but not C³: its jerk
    ``s⃛ = (2π/T)² cos(2πt/T) / T`` jumps from 0 to ``(2π/T)²/T`` at
    ``t = 0`` and back to 0 at ``t = T`` (0.316 1/s³ for T = 5 s).  At those
    two instants the *left* limits are returned by default (jerk 0 at
    ``t = 0``, ``(2π/T)²/T`` at ``t = T``), the convention of
    :func:`sdrectl.plants.pkm_feedforward`.

    Parameters
    ----------
    t : float or array_like
        Time, s.
    T : float, optional
        Motion period, s.
    side : {'left', 'right'}, optional
        Which limit to return at ``t = 0`` and ``t = T``.

    Returns
    -------
    ndarray
        Shape ``(5,) + shape(t)``: ``s, ṡ, s̈, s⃛, s⁽⁴⁾`` (1, 1/s, …, 1/s⁴).

    Examples
    --------
    >>> from sdrectl.paper.reference import profile_derivatives
    >>> profile_derivatives([0.0, 1e-9, 5.0, 5.0 + 1e-9])[3].round(4).tolist()
    [0.0, 0.3158, 0.3158, 0.0]
    """
    T = _check_period(T)
    if side not in ("left", "right"):
        raise SDREArgumentError(
            f"side must be 'left' or 'right'; received {side!r}")
    s, ds, dds = profile(t, T)
    t = np.asarray(t, dtype=float)
    w = 2.0 * np.pi / T
    moving = (t > 0.0) & (t < T)
    tc = np.clip(t, 0.0, T)
    jerking = ((t > 0.0) & (t <= T)) if side == "left" else \
        ((t >= 0.0) & (t < T))
    jerk = np.where(jerking, w * w * np.cos(w * tc) / T, 0.0)
    snap = np.where(moving, -w ** 3 * np.sin(w * tc) / T, 0.0)
    return np.stack([s, ds, dds, jerk, snap + 0.0])


IK_SERIES_POINTS = 49
"""Chebyshev points of ``s`` on which ``g'(s)`` is interpolated."""


def _actuated(plant):
    return np.asarray(plant.model.actuated, dtype=int)


def _joint_path(plant, s, params):
    """``g(s)`` and ``g'(s)`` (actuated joints) by inverse kinematics and
    Eq. (38) at each ``s`` (arrays of shape (n, len(s)))."""
    act = _actuated(plant)
    g = np.empty((act.size, s.size))
    dg = np.empty_like(g)
    done = {}
    for j, sj in enumerate(s.tolist()):
        if sj not in done:
            q = np.asarray(plant.inverse_kinematics(
                START_POSE + POSE_CHANGE * sj, params=params), dtype=float)
            dq = np.asarray(
                plant.joint_velocity(q, POSE_CHANGE, params=params),
                dtype=float)
            done[sj] = (q[act], dq[act])
        g[:, j], dg[:, j] = done[sj]
    return g, dg


def _path_series(plant, params, points=IK_SERIES_POINTS):
    """Chebyshev coefficients of ``g'(s)`` on ``s ∈ [0, 1]`` (x = 2s - 1),
    interpolated at `points` Chebyshev points and chopped where the
    coefficients reach rounding level."""
    x = np.cos(np.pi * (np.arange(points) + 0.5) / points)
    _, dg = _joint_path(plant, (x + 1.0) / 2.0, params)
    coef = chebyshev.chebfit(x, dg.T, points - 1)        # (points, n)
    size = np.abs(coef).max(axis=1)
    keep = int(np.flatnonzero(size > 1e-14 * size.max()).max()) + 1
    return coef[:keep]


def paper_joint_trajectory(plant: ElasticJointPKM, t: ArrayLike,
                           T: float = MOTION_PERIOD, params: Params = None,
                           side: str = "left"
                           ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
    """Joint-space reference of Eqs. (104)–(107) and its derivatives.

    The three pose coordinates share the profile ``s(t)``, so
    ``q_p(t) = g(s(t))`` with ``g(s) = IK(L_0 + ΔL s)``, smooth in ``s``.

    * ``g`` is the plant's inverse kinematics, ``g' = J_c^{-1} [0; ΔL]``
      exactly (Eq. 38);
    * ``g'', g''', g''''`` are derivatives of the Chebyshev interpolant of
      ``g'`` on ``s ∈ [0, 1]`` (:data:`IK_SERIES_POINTS` points, tail
      chopped at 1e-14).  ``g`` is analytic along the path, so the
      coefficients decay geometrically (to rounding by degree ~30 on the
      paper's robot); fits of different degree agree to 1e-12, 1e-10 and
      4e-9 relative in ``g'', g''', g''''``;
    * the time derivatives follow by the chain rule (Faà di Bruno) with the
      analytic profile derivatives of :func:`profile_derivatives` (left
      limits at ``t = 0`` and ``t = T``).

    Parameters
    ----------
    plant : Elastic2RRR
        Supplies ``inverse_kinematics`` and ``joint_velocity`` (Eq. 38).
    t : (N,) array_like
        Times, s.
    T : float, optional
        Motion period, s.
    params : dict, optional
        Parameter overrides for the kinematics.
    side : {'left', 'right'}, optional
        One-sided derivatives at ``t = 0`` and ``t = T`` (where the jerk
        jumps), see :func:`profile_derivatives`.

    Returns
    -------
    qp, dqp, ddqp, dddqp, ddddqp : (n, N) ndarray
        rad, rad/s, rad/s², rad/s³, rad/s⁴.

    Examples
    --------
    >>> import numpy as np
    >>> from sdrectl.plants import elastic_2rrr
    >>> from sdrectl.paper.reference import (joint_reference,
    ...                                      paper_joint_trajectory)
    >>> plant = elastic_2rrr()
    >>> q, dq, ddq, d3q, d4q = paper_joint_trajectory(plant, [0.0, 2.5, 6.0])
    >>> bool(np.allclose(np.concatenate([q[:, 1], dq[:, 1]]),
    ...                  joint_reference(plant, 2.5), rtol=0, atol=1e-14))
    True
    >>> float(np.abs(dq[:, 2]).max()), float(np.abs(d3q[:, 0]).max())
    (0.0, 0.0)
    """
    T = _check_period(T)
    if not hasattr(plant, "inverse_kinematics") or \
            not hasattr(plant, "joint_velocity"):
        raise SDREArgumentError(
            "the paper's joint reference needs a plant with "
            "inverse_kinematics and joint_velocity (Eq. 38), such as "
            f"elastic_2rrr(); received {type(plant).__name__}")
    t = np.asarray(t, dtype=float)
    if t.ndim != 1 or t.size < 1:
        raise SDREDimensionError(
            f"t must be a 1-D array of times; received shape {t.shape}")
    if not np.all(np.isfinite(t)):
        raise SDREArgumentError("t must be finite; received NaN or inf")
    s, s1, s2, s3, s4 = profile_derivatives(t, T, side)
    g, g1 = _joint_path(plant, s, params)
    coef = _path_series(plant, params)
    x = 2.0 * s - 1.0
    g2, g3, g4 = (chebyshev.chebval(x, chebyshev.chebder(coef, m, scl=2.0))
                  for m in (1, 2, 3))
    dq = g1 * s1
    ddq = g2 * s1 ** 2 + g1 * s2
    dddq = g3 * s1 ** 3 + 3.0 * g2 * s1 * s2 + g1 * s3
    ddddq = (g4 * s1 ** 4 + 6.0 * g3 * s1 ** 2 * s2
             + g2 * (3.0 * s2 ** 2 + 4.0 * s1 * s3) + g1 * s4)
    return g, dq + 0.0, ddq + 0.0, dddq + 0.0, ddddq + 0.0


def paper_feedforward(plant: ElasticJointPKM, t: ArrayLike, T: float = MOTION_PERIOD,
                      params: Params = None, *, sampling: str = "point",
                      fd_step: float = FD_STEP, derivative: bool = False
                      ) -> tuple[FloatArray, ...]:
    """Desired state and torque along the paper's reference (Eqs. 104–107).

    :func:`paper_joint_trajectory` fed to
    :func:`sdrectl.plants.pkm_feedforward`, with the right limits of the
    jerk at ``t = 0`` and ``t = T`` where those are grid times.

    Parameters
    ----------
    plant : Elastic2RRR
        The robot; its parameters (or `params`) are the model.
    t : (N,) array_like
        Strictly increasing times, s.
    T : float, optional
        Motion period, s.
    params : dict, optional
        Parameter overrides, for kinematics and dynamics (for example the
        controller's model in the paper's model-error case).
    sampling : {'point', 'zoh'}, optional
        See :func:`sdrectl.plants.pkm_feedforward`; use ``'zoh'`` for a loop
        that holds the torque over each sample.
    fd_step : float, optional
        Difference step [s] for the link torque's rates.
    derivative : bool, optional
        Also return ``ẋ_d``.

    Returns
    -------
    xd : (12, N) ndarray
    ud : (3, N) ndarray
    dxd : (12, N) ndarray, only with ``derivative=True``

    Notes
    -----
    **The jerk jumps at t = 0 and t = T.**  The cycloid is C² only: ``s⃛``
    jumps by ``±(2π/T)²/T`` there, so ``τ̇_L`` jumps by ``N Δq⃛_p`` (the
    reference is at rest, every other term vanishes): on the paper's robot
    by (-0.28, -0.35, -0.24) Nm/s at ``t = 0`` and (0.45, 0.38, 0.11) Nm/s
    at ``t = T``.  ``τ_L``, ``φ`` and ``φ̇`` stay continuous, but through the
    damped transmission ``φ̈`` jumps by ``Δτ̇_L / d``, so right after each
    kink ``u_d`` carries a spike of ``I^r Δτ̇_L / d`` = (-5.6, -7.3, -5.4) Nm
    at ``0+`` and (8.9, 8.0, 2.4) Nm at ``T+`` that decays with ``d/k`` ≈
    7-8 µs.  Its impulse ``I^r Δτ̇_L / k`` = (-4.0, -5.5, -4.4)e-5 Nms and
    (6.3, 6.1, 2.0)e-5 Nms is what the rotors need to change their speed by
    ``Δτ̇_L / k``.  Point samples (left limits) miss it; with
    ``sampling='zoh'`` the held torque of the sample after each kink
    carries it (about -5 and +5 mNm on [0, 0.01) and [T, T + 0.01)).
    Missing it is not harmless: the open-loop 0.01 s RK4 sample-and-hold
    plant follows ``x_d`` over the first second to 8.8e-6 rad with the
    impulse and to 8.9e-4 rad without it (the released rotor-speed error
    excites the lightly damped transmission modes and the unstable
    gravity mode).  The peak of ``u_d`` is 30.4 Nm (joint 1, t ≈ 0.38 s);
    at rest it is the holding torque, (-30.34, 14.90, 5.14) Nm at ``t = 0``
    and (4.34, 26.37, 27.09) Nm after ``T``.

    Examples
    --------
    >>> import numpy as np
    >>> from sdrectl.plants import elastic_2rrr
    >>> from sdrectl.paper.reference import paper_feedforward
    >>> plant = elastic_2rrr()
    >>> xd, ud = paper_feedforward(plant, np.arange(3) * 0.01)
    >>> x, u = plant.static_equilibrium(xd[:3, 0])
    >>> bool(np.allclose(xd[:, 0], x, rtol=0, atol=1e-13))
    True
    >>> bool(np.allclose(ud[:, 0], u, rtol=0, atol=1e-9))
    True
    """
    derivs = paper_joint_trajectory(plant, t, T, params)
    t = np.asarray(t, dtype=float)
    right = [derivs[3].copy(), derivs[4].copy()]
    kinks = (t == 0.0) | (t == _check_period(T))
    if kinks.any():
        at = paper_joint_trajectory(plant, t[kinks], T, params, side="right")
        right[0][:, kinks], right[1][:, kinks] = at[3], at[4]
    return pkm_feedforward(plant, t, *derivs, params=params,
                           sampling=sampling, right_limits=right,
                           fd_step=fd_step, derivative=derivative)


def reference_block(names: Sequence[str], space: str = "task",
                    plant: Optional[ElasticJointPKM] = None, T: float = MOTION_PERIOD,
                    scale: Optional[ArrayLike] = None, dt: float = 0,
                    name: str = "reference") -> ct.NonlinearIOSystem:
    """The reference as a python-control block (no inputs, no states).

    Parameters
    ----------
    names : list of str
        Output names, six of them; use the tracker's reference names so that
        ``ct.interconnect`` connects the two by name.
    space : {'task', 'joint'}, optional
        ``'task'``: ``[x_P, y_P, θ135, ẋ_P, ẏ_P, θ̇135]``; ``'joint'``:
        ``[θ1, θ2, θ3, θ̇1, θ̇2, θ̇3]`` from :func:`joint_reference`.
    plant : ElasticJointPKM, optional
        Needed for ``space='joint'``.
    T : float, optional
        Motion period, s.
    scale : array_like, optional
        Factor applied to each output (for example ``180/pi`` on angles to
        feed a tracker that works in degrees).  Default: ones.
    dt : 0 or float, optional
        Timebase; match the tracker's.
    name : str, optional
        Block name.

    Returns
    -------
    control.NonlinearIOSystem
        Static block whose output at time ``t`` is the reference.

    Examples
    --------
    >>> import numpy as np
    >>> from sdrectl.paper.reference import reference_block
    >>> ref = reference_block([f'r{i}' for i in range(6)], dt=0.01)
    >>> ref.ninputs, ref.nstates, ref.output_labels[0]
    (0, 0, 'r0')
    >>> ref.output(2.5, [], []).round(4).tolist()
    [0.4, 0.75, 0.3927, 0.12, -0.12, 0.1047]
    """
    names = list(names)
    if len(names) != 6:
        raise SDREArgumentError(
            f"reference_block needs 6 output names; received {len(names)}")
    if space not in ("task", "joint"):
        raise SDREArgumentError(
            f"space must be 'task' or 'joint'; received {space!r}")
    if space == "joint" and plant is None:
        raise SDREArgumentError(
            "a joint-space reference needs the plant (for its inverse "
            "kinematics and Eq. (38))")
    T = _check_period(T)
    scale = np.ones(6) if scale is None else np.asarray(scale, dtype=float)
    if scale.shape != (6,):
        raise SDREArgumentError(
            f"scale must have 6 entries; received shape {scale.shape}")
    return ct.nlsys(_no_update, _ReferenceOutput(space, plant, T, scale, dt),
                    inputs=0, states=0, outputs=names, dt=dt, name=name)


def _no_update(t, x, u, params):
    """Update function of a stateless block (picklable, unlike a lambda)."""
    return np.zeros(0)


_TABLES: dict = {}
"""Reference tables of the last few blocks built in this process (read-only
arrays), so that a run and its companion compute theirs once."""


class _ReferenceOutput:
    """Output function of :func:`reference_block` (a picklable callable).

    With a numeric sample time the reference on the grid ``k dt`` (``0 <=
    k dt <= T``) is computed once, when the block is built, by the same
    calls as an evaluation at that time, so the outputs are bit-identical
    to a per-step computation; outside ``(0, T)`` the reference is constant
    and computed once.  Other times are computed when asked.  Blocks with
    the same grid, scale and plant parameters share one table.
    """

    def __init__(self, space, plant, T, scale, dt):
        self.space, self.plant, self.T, self.scale = space, plant, T, scale
        self.start = self.compute(0.0)
        self.end = self.compute(T)
        self.dt, self.table = None, None
        if not isinstance(dt, bool) and isinstance(dt, numbers.Real) \
                and dt > 0:
            self.dt = float(dt)
            grid = np.arange(int(np.ceil(T / self.dt)) + 1) * self.dt
            self.grid = grid
            key = self._table_key()
            table = _TABLES.get(key)
            if table is None:
                table = np.array([self.compute(t) for t in grid.tolist()])
                table.setflags(write=False)
                if len(_TABLES) >= 8:
                    _TABLES.pop(next(iter(_TABLES)))
                _TABLES[key] = table
            self.table = table
        self.last_t, self.last_z = None, None

    def _table_key(self):
        """What the table depends on: the grid, the scale and, in joint
        space, the plant's type, parameters and singularity threshold."""
        plant = None
        if self.space == "joint":
            plant = (type(self.plant).__qualname__,
                     tuple(sorted(self.plant.params.items())),
                     float(self.plant.cond_max))
        return (self.space, self.T, self.dt, self.scale.tobytes(), plant)

    def compute(self, t):
        """The reference at time `t`, from Eqs. (104)-(107) (and the IK)."""
        z = (task_reference(t, self.T) if self.space == "task"
             else joint_reference(self.plant, t, self.T))
        return self.scale * z

    def lookup(self, t):
        if t >= self.T:
            return self.end
        if t <= 0.0:
            return self.start
        if self.table is not None:
            k = int(round(t / self.dt))
            if k < self.grid.size and self.grid[k] == t:
                return self.table[k]
        return self.compute(t)

    def __call__(self, t, x, u, params):
        t = float(t)
        if self.last_t != t:            # interconnect asks several times
            self.last_t, self.last_z = t, self.lookup(t)
        return self.last_z.copy()
