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
Eq. (38) (:meth:`ElasticJointPKM.joint_velocity`).
"""

import numbers

import numpy as np
import control as ct

from ..exceptions import SDREArgumentError

__all__ = ["MOTION_PERIOD", "START_POSE", "POSE_CHANGE", "profile",
           "reference_pose", "reference_rate", "reference_acceleration",
           "reference_block", "joint_reference", "task_reference"]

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


def profile(t, T=MOTION_PERIOD):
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


def reference_pose(t, T=MOTION_PERIOD):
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


def reference_rate(t, T=MOTION_PERIOD):
    """Time derivative of :func:`reference_pose`: m/s, m/s, rad/s.

    Examples
    --------
    >>> from sdrectl.paper.reference import reference_rate
    >>> reference_rate(2.5).round(6).tolist()      # peak rate, t = T/2
    [0.12, -0.12, 0.10472]
    """
    _, ds, _ = profile(t, T)
    return POSE_CHANGE.reshape((3,) + (1,) * ds.ndim) * ds + 0.0  # no -0.0


def reference_acceleration(t, T=MOTION_PERIOD):
    """Second time derivative of :func:`reference_pose`: m/s², m/s², rad/s².

    Examples
    --------
    >>> from sdrectl.paper.reference import reference_acceleration
    >>> reference_acceleration(1.25).round(6).tolist()
    [0.075398, -0.075398, 0.065797]
    """
    _, _, dds = profile(t, T)
    return POSE_CHANGE.reshape((3,) + (1,) * dds.ndim) * dds + 0.0


def task_reference(t, T=MOTION_PERIOD):
    """Task-space reference ``[pose, pose rate]`` (6,) at one time ``t``.

    Examples
    --------
    >>> from sdrectl.paper.reference import task_reference
    >>> task_reference(0.0).round(4).tolist()
    [0.25, 0.9, 0.2618, 0.0, 0.0, 0.0]
    """
    return np.concatenate([reference_pose(float(t), T),
                           reference_rate(float(t), T)])


def joint_reference(plant, t, T=MOTION_PERIOD, q_guess=None):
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


def reference_block(names, space="task", plant=None, T=MOTION_PERIOD,
                    scale=None, dt=0, name="reference"):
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
    last = {}

    def output(t, x, u, params):
        t = float(t)
        if last.get("t") != t:          # interconnect asks several times
            z = (task_reference(t, T) if space == "task"
                 else joint_reference(plant, t, T))
            last["t"], last["z"] = t, scale * z
        return last["z"].copy()

    return ct.nlsys(None, output, inputs=0, outputs=names, dt=dt, name=name)
