r"""Independent reference formulation: open tree + Lagrange multipliers.

This module integrates the elastic-joint parallel robot in the *redundant*
coordinates of the open tree, exactly as written in Eqs. (7)-(8) of the paper,

.. math::

    M(q)\ddot q + c(q,\dot q) + g(q) + F_d + F_k - J^T(q)\lambda = 0,
    \qquad
    I^r\ddot\varphi - D(\dot q_p - \dot\varphi) - K(q_p - \varphi) = u,

with the loop closure enforced at acceleration level (index-1 DAE),

.. math::

    \begin{bmatrix} M & -J^T \\ J & 0 \end{bmatrix}
    \begin{bmatrix} \ddot q \\ \lambda \end{bmatrix}
    = \begin{bmatrix} -c - g - F_d - F_k \\ -\dot J \dot q \end{bmatrix}.

It is deliberately *independent* of the state-dependent coefficient (SDC)
model of :mod:`sdrectl.plants.pkm`: nothing is shared with the symbolic
Lagrangian code.  The open tree is described as planar rigid bodies on
revolute joints (:class:`PlanarOpenTree`) and the dynamics are formed by
projected Newton-Euler equations (Kane's method): with body centre-of-mass
Jacobians :math:`J_{v,b}`, angular-rate selectors :math:`s_b`, and the
velocity-product acceleration :math:`\dot J_{v,b}\dot q`,

.. math::

    M = \sum_b m_b J_{v,b}^T J_{v,b} + I_b s_b s_b^T, \quad
    c = \sum_b m_b J_{v,b}^T \dot J_{v,b}\dot q, \quad
    g = -\sum_b m_b J_{v,b}^T \mathbf g .

No Coriolis *matrix*, no SDC gravity factorisation and no elimination of the
multipliers are involved, so agreement with the SDC plant is a real check of
Eqs. (15)-(34).  Use it to validate a plant, or as a plant of its own
(:meth:`LagrangeDAE.as_iosystem`).

State of the DAE system: ``z = [q (m), qdot (m), phi (n), phidot (n)]``.
"""

from typing import Any, Callable, Optional, Sequence, Union

import numpy as np
import control as ct
from scipy.integrate import solve_ivp

from .._typing import ArrayLike, FloatArray
from ..exceptions import SDREArgumentError, SDREDimensionError

__all__ = ["PlanarPoint", "PlanarBody", "PlanarOpenTree", "LagrangeDAE"]


def _e(a):
    return np.array([np.cos(a), np.sin(a)])


class PlanarPoint:
    """A point of a planar open tree, ``base + sum_k l_k e(S_k q + c_k)``.

    Parameters
    ----------
    base : (2,) array_like
        Fixed offset [m].
    segments : list of (length, joints, offset)
        ``length`` [m] (may be negative, to form differences of points),
        ``joints`` the indices of the joint angles whose sum is the absolute
        angle of the segment, ``offset`` a constant angle [rad].
    n_joints : int
        Number of joints ``m`` of the tree.
    """

    def __init__(self, base: ArrayLike,
                 segments: Sequence[tuple[float, Sequence[int], float]],
                 n_joints: int) -> None:
        self.base = np.asarray(base, dtype=float).reshape(2)
        self.length = np.array([s[0] for s in segments], dtype=float)
        self.sel = np.zeros((len(segments), n_joints))
        for k, s in enumerate(segments):
            self.sel[k, list(s[1])] = 1.0
        self.offset = np.array([s[2] for s in segments], dtype=float)

    def __sub__(self, other: "PlanarPoint") -> "PlanarPoint":
        out = PlanarPoint.__new__(PlanarPoint)
        out.base = self.base - other.base
        out.length = np.concatenate([self.length, -other.length])
        out.sel = np.vstack([self.sel, other.sel])
        out.offset = np.concatenate([self.offset, other.offset])
        return out

    def position(self, q: FloatArray) -> FloatArray:
        a = self.sel @ q + self.offset
        return self.base + np.array([self.length @ np.cos(a),
                                     self.length @ np.sin(a)])

    def kinematics(self, q: FloatArray, qd: FloatArray
                   ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Position (2,), Jacobian (2, m) and velocity-product accel (2,)."""
        a = self.sel @ q + self.offset
        ca, sa = np.cos(a), np.sin(a)
        w = self.sel @ qd
        pos = self.base + np.array([self.length @ ca, self.length @ sa])
        jac = np.vstack([-(self.length * sa) @ self.sel,
                         (self.length * ca) @ self.sel])
        lw2 = self.length * w * w
        bias = -np.array([lw2 @ ca, lw2 @ sa])
        return pos, jac, bias


class PlanarBody:
    """Rigid body of a planar tree: mass [kg], inertia about its centre of
    mass [kg m^2], centre of mass (:class:`PlanarPoint`) and the joints whose
    angles sum to its absolute orientation."""

    def __init__(self, mass: float, inertia: float, com: PlanarPoint,
                 joints: Sequence[int], n_joints: int, name: str = "") -> None:
        self.mass = float(mass)
        self.inertia = float(inertia)
        self.com = com
        self.s = np.zeros(n_joints)
        self.s[list(joints)] = 1.0
        self.name = name


class PlanarOpenTree:
    """Planar open tree of rigid bodies with loop-closure constraints.

    Parameters
    ----------
    bodies : list of PlanarBody
    closures : list of PlanarPoint
        Each is a vector difference of two points that must vanish
        (2 scalar constraints each).
    n_joints : int
    gravity : float
        Gravitational acceleration [m/s^2], acting along -y.
    """

    def __init__(self, bodies: Sequence[PlanarBody], closures: Sequence[PlanarPoint],
                 n_joints: int, gravity: float) -> None:
        self.bodies = list(bodies)
        self.closures = list(closures)
        self.m = int(n_joints)
        self.gravity = float(gravity)

    def dynamics(self, q: FloatArray, qd: FloatArray
                 ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Return ``M (m, m)``, velocity-product ``c (m,)``, gravity ``g (m,)``."""
        m = self.m
        M = np.zeros((m, m))
        c = np.zeros(m)
        g = np.zeros(m)
        for b in self.bodies:
            _, Jv, acc = b.com.kinematics(q, qd)
            M += b.mass * (Jv.T @ Jv) + b.inertia * np.outer(b.s, b.s)
            c += b.mass * (Jv.T @ acc)
            g += b.mass * self.gravity * Jv[1]
        return M, c, g

    def potential(self, q: FloatArray) -> float:
        """Gravitational potential energy [J] (zero at y = 0)."""
        return sum(b.mass * self.gravity * b.com.position(q)[1]
                   for b in self.bodies)

    def constraint(self, q: FloatArray, qd: Optional[FloatArray] = None
                   ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Residual ``psi (k,)``, Jacobian ``J (k, m)`` and ``Jdot qdot (k,)``."""
        qd = np.zeros(self.m) if qd is None else qd
        out = [c.kinematics(q, qd) for c in self.closures]
        psi = np.concatenate([o[0] for o in out])
        J = np.vstack([o[1] for o in out])
        Jdqd = np.concatenate([o[2] for o in out])
        return psi, J, Jdqd


class LagrangeDAE:
    """Elastic-joint robot in open-tree coordinates with multipliers.

    Parameters
    ----------
    tree : PlanarOpenTree
        Rigid open tree and its closure constraints.
    actuated : sequence of int
        Indices of the actuated (elastic) joints ``q_p`` in ``q``.
    stiffness, damping, rotor_inertia : (n,) array_like
        Diagonals of ``K`` [Nm/rad], ``D`` [Nms/rad] and ``I^r``
        [kg m^2] *as they enter Eq. (8)*, i.e. rotor inertias already
        multiplied by ``r_i^2`` (Eq. 13).
    baumgarte : (float, float), optional
        ``(alpha, beta)`` of Baumgarte stabilisation, replacing
        ``J qdd = -Jdot qd`` by ``J qdd = -Jdot qd - 2 alpha J qd - beta^2 psi``.
        Default ``(0, 0)``: the pure index-1 formulation.

    Examples
    --------
    >>> import numpy as np
    >>> from sdrectl.plants import elastic_2rrr
    >>> plant = elastic_2rrr()
    >>> dae = plant.dae()
    >>> z0 = dae.state_from_plant(plant, plant.initial_state())
    >>> z0.shape
    (16,)
    >>> float(np.max(np.abs(dae.constraint_residual(z0[:5])))) < 1e-12
    True
    """

    def __init__(self, tree: PlanarOpenTree, actuated: Sequence[int],
                 stiffness: ArrayLike, damping: ArrayLike, rotor_inertia: ArrayLike,
                 baumgarte: tuple[float, float] = (0.0, 0.0)) -> None:
        self.tree = tree
        self.m = tree.m
        self.p = np.asarray(actuated, dtype=int)
        self.n = len(self.p)
        self.k = np.asarray(stiffness, dtype=float).reshape(self.n)
        self.d = np.asarray(damping, dtype=float).reshape(self.n)
        self.ir = np.asarray(rotor_inertia, dtype=float).reshape(self.n)
        self.baumgarte = tuple(float(v) for v in baumgarte)

    @property
    def nstates(self) -> int:
        return 2 * self.m + 2 * self.n

    def split(self, z: ArrayLike
              ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """Split ``z`` into ``(q, qd, phi, phid)``."""
        z = np.asarray(z, dtype=float).reshape(-1)
        if z.size != self.nstates:
            raise SDREDimensionError(
                f"DAE state must have {self.nstates} entries "
                f"[q ({self.m}), qdot ({self.m}), phi ({self.n}), "
                f"phidot ({self.n})]; received {z.size}")
        m, n = self.m, self.n
        return z[:m], z[m:2 * m], z[2 * m:2 * m + n], z[2 * m + n:]

    def accelerations(self, q: ArrayLike, qd: ArrayLike, phi: FloatArray,
                      phid: FloatArray, u: ArrayLike
                      ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Solve Eqs. (7)-(8) for ``(qdd (m,), phidd (n,), lam)``."""
        q = np.asarray(q, dtype=float)
        qd = np.asarray(qd, dtype=float)
        u = np.asarray(u, dtype=float).reshape(self.n)
        M, c, g = self.tree.dynamics(q, qd)
        psi, J, Jdqd = self.tree.constraint(q, qd)
        k = J.shape[0]
        p = self.p
        spring = self.k * (q[p] - phi)            # K (q_p - phi)
        damper = self.d * (qd[p] - phid)          # D (qd_p - phid)
        f = -c - g
        f[p] -= spring + damper                   # F_k, F_d of Eqs. (9), (11)
        al, be = self.baumgarte
        rhs_c = -Jdqd - 2.0 * al * (J @ qd) - be * be * psi
        KKT = np.zeros((self.m + k, self.m + k))
        KKT[:self.m, :self.m] = M
        KKT[:self.m, self.m:] = -J.T
        KKT[self.m:, :self.m] = J
        sol = np.linalg.solve(KKT, np.concatenate([f, rhs_c]))
        qdd, lam = sol[:self.m], sol[self.m:]
        phidd = (u + damper + spring) / self.ir   # Eq. (8)
        return qdd, phidd, lam

    def rhs(self, t: float, z: ArrayLike, u: ArrayLike) -> FloatArray:
        """Time derivative of the DAE state ``z``."""
        q, qd, phi, phid = self.split(z)
        qdd, phidd, _ = self.accelerations(q, qd, phi, phid, u)
        return np.concatenate([qd, qdd, phid, phidd])

    def energy(self, z: ArrayLike) -> float:
        """Total mechanical energy [J]: links + rotors + springs + gravity."""
        q, qd, phi, phid = self.split(z)
        M, _, _ = self.tree.dynamics(q, qd)
        dq = q[self.p] - phi
        return float(0.5 * qd @ M @ qd + 0.5 * np.sum(self.ir * phid ** 2)
                     + 0.5 * np.sum(self.k * dq ** 2) + self.tree.potential(q))

    def constraint_residual(self, q: ArrayLike) -> FloatArray:
        """Loop-closure residual ``psi(q)``."""
        return self.tree.constraint(np.asarray(q, dtype=float))[0]

    def state_from_plant(self, plant: Any, x: ArrayLike) -> FloatArray:
        """DAE state ``z`` matching the reduced state ``x`` of an
        :class:`~sdrectl.plants.ElasticJointPKM` (``q_s`` and ``qdot_s``
        from the plant's closure solution)."""
        x = np.asarray(x, dtype=float)
        n = self.n
        q = plant.full_configuration(x)
        qd = plant.full_velocity(x)
        return np.concatenate([q, qd, x[2 * n:3 * n], x[3 * n:]])

    def simulate(self, t_span: tuple[float, float], z0: ArrayLike,
                 u: Union[None, ArrayLike, Callable[[float], ArrayLike]] = None,
                 t_eval: Optional[ArrayLike] = None, rtol: float = 1e-10,
                 atol: float = 1e-12, method: str = "DOP853") -> Any:
        """Integrate with :func:`scipy.integrate.solve_ivp`.

        `u` is ``None`` (zero torque), an array (constant) or a callable
        ``u(t) -> (n,)``.  `rtol` and `atol` must be positive finite
        numbers (a NaN tolerance would make the integrator loop forever).
        """
        for name, tol in (("rtol", rtol), ("atol", atol)):
            if isinstance(tol, (bool, np.bool_)) or not isinstance(
                    tol, (int, float, np.integer, np.floating)) or \
                    not (np.isfinite(tol) and tol > 0):
                raise SDREArgumentError(
                    f"{name} must be a positive finite number (tolerance of "
                    f"solve_ivp); received {tol!r} ({type(tol).__name__})")
        if u is None:
            ufun = lambda t: np.zeros(self.n)  # noqa: E731
        elif callable(u):
            ufun = u
        else:
            u0 = np.asarray(u, dtype=float).reshape(self.n)
            ufun = lambda t: u0  # noqa: E731
        return solve_ivp(lambda t, z: self.rhs(t, z, ufun(t)), t_span,
                         np.asarray(z0, dtype=float), method=method,
                         t_eval=t_eval, rtol=rtol, atol=atol)

    def as_iosystem(self, joint_names: Optional[list[str]] = None,
                    input_names: Optional[list[str]] = None,
                    name: str = "dae") -> ct.NonlinearIOSystem:
        """The DAE as a :class:`control.NonlinearIOSystem`.

        States ``z``; inputs the ``n`` torques; outputs
        ``[q_p, qdot_p, phi, phidot]``, i.e. the state vector of the
        reduced SDC plant, so the two can be compared signal by signal.
        """
        m, n, p = self.m, self.n, self.p
        jn = joint_names or [f"q{i + 1}" for i in range(m)]
        if len(jn) != m:
            raise SDREArgumentError(
                f"joint_names must have {m} entries; received {len(jn)}")
        states = jn + ["d" + s for s in jn] + \
            [f"phi{i + 1}" for i in range(n)] + [f"dphi{i + 1}" for i in range(n)]
        outputs = [jn[i] for i in p] + ["d" + jn[i] for i in p] + \
            [f"phi{i + 1}" for i in range(n)] + [f"dphi{i + 1}" for i in range(n)]
        inputs = input_names or [f"tau{i + 1}" for i in range(n)]
        idx = np.concatenate([p, m + p, 2 * m + np.arange(2 * n)])
        return ct.NonlinearIOSystem(
            _DAEUpdate(self), _DAEOutput(idx), states=states, inputs=inputs,
            outputs=outputs, name=name)


class _DAEUpdate:
    """Update function of :meth:`LagrangeDAE.as_iosystem` (picklable)."""

    def __init__(self, dae):
        self.dae = dae

    def __call__(self, t, z, u, params):
        return self.dae.rhs(t, z, u)


class _DAEOutput:
    """Output function of :meth:`LagrangeDAE.as_iosystem`: the reduced
    plant's state ``[q_p, qdot_p, phi, phidot]`` (picklable)."""

    def __init__(self, idx):
        self.idx = idx

    def __call__(self, t, z, u, params):
        return np.asarray(z, dtype=float)[self.idx]
