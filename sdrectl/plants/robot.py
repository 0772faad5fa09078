r"""Serial robots from a URDF, rigid or with elastic joints, in SDC form.

Pinocchio (the ``robots`` extra: ``python -m pip install -e ".[robots]"``
in the checkout; ``import pinocchio``) is the
rigid-body engine: a :class:`pinocchio.Model`, built for example by
``pinocchio.buildModelFromUrdf(path)``, gives the mass matrix (``crba``),
the Coriolis matrix (``computeCoriolisMatrix``), the gravity torque and
its derivative (``computeGeneralizedGravity``,
``computeGeneralizedGravityDerivatives``) and the inverse dynamics
(``rnea``).  This module wraps them once behind the SDC interface of
:class:`sdrectl.SDRESystem`; it imports Pinocchio only when a robot is
built, so ``import sdrectl.plants`` works without it.

Models
------
:func:`rigid_robot` (``2n`` states)::

    M(q) q̈ + C(q, q̇) q̇ + g(q) + D_v q̇ = τ

:func:`elastic_joint_robot` (``4n`` states), Spong's reduced model of a
robot whose joints are driven through torsional springs (rotor kinetic
energy of the rotation about its own axis only, so no gyroscopic coupling
between rotors and links)::

    M(q) q̈ + C(q, q̇) q̇ + g(q) = K(θ - q) + D(θ̇ - q̇)
    J θ̈ + B θ̇ + K(θ - q) + D(θ̇ - q̇) = r τ

``q`` are the link angles (or positions, for a prismatic joint) and ``θ``
the motor angles *reflected through the gear*: ``θ = θ_m / r`` for the
motor shaft angle ``θ_m`` and the gear ratio ``r`` (motor turns per link
turn).  The motor-side data are reflected the same way: ``J = r² J_m`` for
the rotor inertia ``J_m`` (``motor_inertia``), ``B = r² b_m`` for the motor's
viscous friction ``b_m`` (``motor_damping``), and the input is the motor
torque ``τ`` [Nm, motor side], which the gear multiplies by ``r``.  The
spring ``K`` (``stiffness``) and its damper ``D`` (``damping``) act on the
link side, between ``θ`` and ``q``.  Every coefficient is a scalar or one
value per joint.

States and inputs
-----------------
Named from the model's joint names: ``q_<joint>`` then ``dq_<joint>``
(rigid), followed by ``theta_<joint>``, ``dtheta_<joint>`` (elastic); the
inputs are ``tau_<joint>``.

The SDC about an equilibrium
----------------------------
An SDC form ``ẋ = A(x) x + B(x) u`` needs ``ẋ = 0`` at ``x = 0, u = 0``.  A
robot under gravity whose zero pose is not at rest without torque (a UR5 at
``q = 0`` holds its arm out horizontally) has no such form in its physical
coordinates, except one that divides by ``|q|`` and is singular at the zero
pose.  So the states and inputs of these systems are measured from an
equilibrium: the link pose ``q_e`` (``equilibrium``, default the zero pose)
held at rest, where

* rigid: ``x_e = [q_e, 0]``, ``u_e = g(q_e)``;
* elastic: ``x_e = [q_e, 0, q_e + K⁻¹ g(q_e), 0]`` (the springs preloaded by
  the holding torque), ``u_e = g(q_e) / r``.

The system's state is ``x = x_phys - x_e`` and its input ``u = u_phys - u_e``
(:meth:`RobotSystem.to_physical`, :meth:`RobotSystem.from_physical`).  With
the default ``q_e = 0`` the link angles and all rates are the physical ones;
only the motor angles are counted from their preloaded position and the
torques from the holding torque.  Then ``A(x) x + B(x) u`` is the dynamics
exactly, the SDRE regulator drives the robot to the pose ``q_e``, and the
``'trajgen'`` tracker, whose law ``u = u_d - K(x)(x - x_d)`` uses the
offsets only through ``x - x_d`` and ``u_d``, works unchanged with the
reference of :func:`robot_feedforward` (given in the same coordinates).
This was preferred to error coordinates about a moving reference because
an :class:`~sdrectl.SDRESystem` sees one state only, and because it keeps
every sdrectl controller (regulator, refgain, trajgen, integral action)
correct on the robot.  For tracking, choose ``q_e`` inside the region of the
motion (its start, say): the gravity block of ``A(x)`` is the derivative of
``g`` averaged between ``q_e`` and ``q`` (below).

The SDC matrices, with ``q̃ = q - q_e``::

    A = [[0,            I,              0,       0        ],
         [-M⁻¹(G + K),  -M⁻¹(C + D),    M⁻¹K,    M⁻¹D     ],
         [0,            0,              0,       I        ],
         [J⁻¹K,         J⁻¹D,          -J⁻¹K,   -J⁻¹(D+B) ]]
    B = [0; 0; 0; r J⁻¹]

(rigid: ``A = [[0, I], [-M⁻¹G, -M⁻¹(C + D_v)]]``, ``B = [0; M⁻¹]``), where
``C(q, q̇)`` is Pinocchio's Coriolis matrix, so that ``C q̇`` is the Coriolis
and centrifugal torque exactly, ``M`` the mass matrix (the upper triangle
of ``crba``, symmetrized), and ``G`` the *mean-value factorization* of the
gravity torque:

.. math::

    G(q) = \int_0^1 \frac{\partial g}{\partial q}(q_e + s\,\tilde q)\,ds
    \quad\Rightarrow\quad g(q) - g(q_e) = G(q)\,\tilde q ,

by Gauss–Legendre quadrature on ``gravity_nodes`` nodes, plus the rank-one
term ``ρ q̃ᵀ / (q̃ᵀ q̃)`` with ``ρ = g(q) - g(q_e) - G q̃`` whenever the
quadrature error ``ρ`` exceeds rounding, so that the identity, and with it
``A(x) x + B(x) u = f(x, u)``, holds to rounding whatever the number of
nodes.  ``G`` is smooth, equals ``∂g/∂q(q_e)`` at ``q = q_e`` and needs no
division by a joint angle.  On the 6-joint test arm 5 nodes leave a
quadrature error of about 4e-12 of ``|g|`` for ``|q̃| <= 1`` rad, so the
correction is a touch-up near rounding there.

Inverse dynamics
----------------
:func:`robot_feedforward` turns a joint-space reference ``q_d(t)`` with its
derivatives into ``x_d, u_d`` for ``feedfwd_pattern='trajgen'``: the link
torque ``τ_L = M q̈ + C q̇ + g`` from Pinocchio's RNEA, its rate from
``computeRNEADerivatives``, and, for the elastic robot, the motor angles
from ``K δ + D δ̇ = τ_L`` (``δ = θ - q``, algebraic when ``D = 0``: ``θ_d =
q_d + K⁻¹ τ_L``) and the torque from the motor equation, which needs the
reference up to its fourth derivative (:func:`rest_to_rest` gives a smooth
one).

Scratch data and threads
------------------------
A robot system owns one ``pinocchio.Data``, the scratch space of the
algorithms, so one instance must not be evaluated from two threads at
once; build one system per thread.  Systems pickle (Pinocchio models do;
the scratch is rebuilt on unpickling).  Pinocchio's ``model.damping``,
``model.friction`` and joint limits are not used; ``model.armature`` is
(Pinocchio adds it to the mass matrix).
"""

from typing import Any, Optional, Sequence, Union

import numpy as np
from scipy.linalg import lapack

from .._arguments import per_entry
from ..autosdc import gauss_legendre, mean_value_jacobian
from .._optional import require
from .._typing import ArrayLike, FloatArray, Params
from ..exceptions import SDREArgumentError, SDREDimensionError
from ..system import SDRESystem, _finite_vector
# the PKM feedforward's checks and its closed-form transmission solver
from .trajectory import (FD_STEP, _check_sampling, _fd_step, _signal,
                         _time_grid, _transmission_ode)

__all__ = ["RobotSystem", "RigidRobot", "ElasticJointRobot", "rigid_robot",
           "elastic_joint_robot", "robot_feedforward", "rest_to_rest",
           "scaled_robot_model", "gauss_legendre_unit", "GRAVITY_NODES"]

GRAVITY_NODES = 5
"""Default number of Gauss–Legendre nodes of the gravity factorization."""

_ROUNDING = 64 * np.finfo(float).eps

# one degree of freedom, nq == nv: revolute and prismatic joints
_SUPPORTED_JOINTS = frozenset({
    "JointModelRX", "JointModelRY", "JointModelRZ",
    "JointModelRevoluteUnaligned", "JointModelPX", "JointModelPY",
    "JointModelPZ", "JointModelPrismaticUnaligned"})


def _pinocchio():
    """The ``pinocchio`` module, imported on first use."""
    return require("pinocchio", "robots", "sdrectl's robots (Pinocchio, "
                   "the `pin` package)")


def gauss_legendre_unit(count: int) -> tuple[FloatArray, FloatArray]:
    """Gauss–Legendre nodes and weights on ``[0, 1]``.

    ``sum(w * f(s))`` integrates polynomials of degree ``2 count - 1``
    exactly over ``[0, 1]``.

    Examples
    --------
    >>> from sdrectl.plants.robot import gauss_legendre_unit
    >>> s, w = gauss_legendre_unit(3)
    >>> round(float(w @ s**5), 15), round(float(w.sum()), 15)
    (0.166666666666667, 1.0)
    """
    if isinstance(count, (bool, np.bool_)) or \
            not isinstance(count, (int, np.integer)) or count < 1:
        raise SDREArgumentError(
            f"gravity_nodes must be an int >= 1; received {count!r}")
    return gauss_legendre(int(count))


def _joint_names(model):
    """Names of the model's joints, after checking each is 1-DOF, nq == nv."""
    if model.nq != model.nv:
        bad = [f"{model.names[i]} ({j.shortname()}, nq={j.nq}, nv={j.nv})"
               for i, j in enumerate(model.joints) if i and j.nq != j.nv]
        raise SDREArgumentError(
            "a robot needs revolute or prismatic joints with nq == nv; "
            f"received a model with nq = {model.nq}, nv = {model.nv}: "
            f"{', '.join(bad)} (a URDF 'continuous' joint becomes an "
            "unbounded revolute with nq = 2: declare it 'revolute' with "
            "limits)")
    bad = [f"{model.names[i]} ({j.shortname()})"
           for i, j in enumerate(model.joints)
           if i and j.shortname() not in _SUPPORTED_JOINTS]
    if bad:
        raise SDREArgumentError(
            "a robot needs revolute or prismatic joints (one degree of "
            f"freedom each); received {', '.join(bad)}")
    names = [str(n) for n in list(model.names)[1:]]
    if not names:
        raise SDREArgumentError("the Pinocchio model has no joints")
    return names


def _per_joint(value, name, n, *, positive):
    """A scalar or n values as a float vector; > 0 or >= 0 as asked."""
    return per_entry(value, n, name, "joint", allow_zero=not positive)


class _Dynamics:
    """Pinocchio's algorithms on one model, with its scratch data."""

    def __init__(self, model, nodes):
        self.pin = _pinocchio()
        if not isinstance(model, self.pin.Model):
            raise SDREArgumentError(
                "model must be a pinocchio.Model (for example "
                "pinocchio.buildModelFromUrdf(path)); received "
                f"{type(model).__name__}")
        self.model = model
        self.names = _joint_names(model)
        self.n = model.nv
        self.nodes, self.weights = gauss_legendre_unit(nodes)
        self.data = model.createData()
        self.lower = np.tril_indices(self.n, -1)

    def __getstate__(self):
        state = dict(self.__dict__)
        del state["pin"], state["data"]
        return state

    def __setstate__(self, state):
        self.__dict__.update(state)
        self.pin = _pinocchio()
        self.data = self.model.createData()

    def mass(self, q):
        M = np.array(self.pin.crba(self.model, self.data, q))
        M[self.lower] = M.T[self.lower]     # crba fills the upper triangle
        return M

    def solve_mass(self, M, rhs, q):
        """``M⁻¹ rhs`` by Cholesky (LAPACK ``dposv``: numpy's ``solve`` costs
        ten times more at this size)."""
        _, X, info = lapack.dposv(M, rhs)
        if info != 0:
            raise SDREArgumentError(
                f"the mass matrix is not positive definite at q = "
                f"{np.array2string(q, precision=6)} (LAPACK dposv info "
                f"{info}): does every moving link of the model have a mass "
                "and an inertia?")
        return X

    def coriolis(self, q, v):
        return np.array(self.pin.computeCoriolisMatrix(
            self.model, self.data, q, v))

    def gravity(self, q):
        return np.array(self.pin.computeGeneralizedGravity(
            self.model, self.data, q))

    def gravity_jacobian(self, q):
        return np.array(self.pin.computeGeneralizedGravityDerivatives(
            self.model, self.data, q))

    def gravity_sdc(self, q, qe, ge):
        """``G`` with ``g(q) - g(q_e) = G (q - q_e)`` to rounding."""
        dq = q - qe
        G = mean_value_jacobian(self.gravity_jacobian, q, qe, self.nodes.size)
        g = self.gravity(q)
        rho = g - ge - G @ dq
        scale = np.abs(g).sum() + np.abs(ge).sum() + np.abs(G @ dq).sum()
        nn = float(dq @ dq)
        if nn > 0.0 and np.abs(rho).max() > _ROUNDING * scale:
            G += np.outer(rho, dq) / nn
        return G

    def rnea(self, q, v, a):
        return np.array(self.pin.rnea(self.model, self.data, q, v, a))

    def rnea_rate(self, q, v, a, j):
        """``d/dt rnea`` along a motion with jerk `j`."""
        dq, dv, M = self.pin.computeRNEADerivatives(self.model, self.data,
                                                    q, v, a)
        M = np.array(M)
        M[self.lower] = M.T[self.lower]
        return np.asarray(dq) @ v + np.asarray(dv) @ a + M @ j

    def aba(self, q, v, tau):
        return np.array(self.pin.aba(self.model, self.data, q, v, tau))

    def potential(self, q):
        return float(self.pin.computePotentialEnergy(self.model, self.data, q))


class RobotSystem(SDRESystem):
    """Common part of :class:`RigidRobot` and :class:`ElasticJointRobot`.

    Attributes
    ----------
    joint_names : list of str
        The model's joint names.
    equilibrium_state, equilibrium_input : ndarray
        ``x_e`` and ``u_e`` in physical coordinates (module docstring).
    """

    _blocks = 2

    def __init__(self, dyn: "_Dynamics", *, equilibrium: Optional[ArrayLike],
                 name: Optional[str]) -> None:
        self._dyn = dyn
        model = dyn.model
        n = dyn.n
        self.joint_names = list(self._dyn.names)
        qe = np.zeros(n) if equilibrium is None else _finite_vector(
            equilibrium, n, "equilibrium, the link pose q_e,",
            self.joint_names)
        self._qe = np.array(qe, dtype=float)
        self._ge = self._dyn.gravity(self._qe)
        prefixes = ("q", "dq", "theta", "dtheta")[:self._blocks]
        states = [f"{p}_{j}" for p in prefixes for j in self.joint_names]
        inputs = [f"tau_{j}" for j in self.joint_names]
        super().__init__(states=states, inputs=inputs,
                         name=name or str(model.name) or "robot")
        self.equilibrium_state, self.equilibrium_input = self._equilibrium()

    @property
    def model(self) -> Any:
        """The :class:`pinocchio.Model`."""
        return self._dyn.model

    @property
    def njoints(self) -> int:
        """Number of joints ``n``."""
        return self._dyn.n

    def _equilibrium(self):
        raise NotImplementedError

    def _split(self, x):
        n = self._dyn.n
        return [x[i * n:(i + 1) * n] for i in range(self._blocks)]

    def to_physical(self, x: ArrayLike, u: Optional[ArrayLike] = None
                    ) -> Union[FloatArray, tuple[FloatArray, FloatArray]]:
        """Physical state (and input) from the system's, ``x + x_e``.

        Accepts one state or columns of states (``(nstates, N)``); likewise
        ``u``.  Returns ``x_phys`` or ``(x_phys, u_phys)``.
        """
        xp = _columns(x, self.nstates, "x") + _column(self.equilibrium_state,
                                                      np.ndim(x))
        if u is None:
            return xp
        up = _columns(u, self.ninputs, "u") + _column(self.equilibrium_input,
                                                      np.ndim(u))
        return xp, up

    def from_physical(self, x: ArrayLike, u: Optional[ArrayLike] = None
                      ) -> Union[FloatArray, tuple[FloatArray, FloatArray]]:
        """The system's state (and input) from physical ones, ``x - x_e``."""
        xs = _columns(x, self.nstates, "x") - _column(self.equilibrium_state,
                                                      np.ndim(x))
        if u is None:
            return xs
        us = _columns(u, self.ninputs, "u") - _column(self.equilibrium_input,
                                                      np.ndim(u))
        return xs, us

    def physical_dynamics(self, x: ArrayLike, u: ArrayLike) -> FloatArray:
        """``ẋ`` at the physical state `x` and input `u` (not via the SDC)."""
        x = _finite_vector(x, self.nstates, "physical state x",
                           self.state_labels)
        u = _finite_vector(u, self.ninputs, "physical input u",
                           self.input_labels)
        return self._physical_rhs(x, u)

    def _physical_rhs(self, x, u):
        raise NotImplementedError

    def sdc_f(self, x: FloatArray, params: dict[str, Any]) -> ArrayLike:
        """True drift ``f(x) = ẋ(x, u = 0)`` in the system's coordinates."""
        xp = np.asarray(x, dtype=float) + self.equilibrium_state
        return self._physical_rhs(xp, self.equilibrium_input)

    def sdc_A(self, x: FloatArray, params: dict[str, Any]) -> ArrayLike:
        """SDC system matrix ``A(x)`` (module docstring)."""
        return self.sdc_matrices(x, params)[0]

    def sdc_B(self, x: FloatArray, params: dict[str, Any]) -> ArrayLike:
        """SDC input matrix ``B(x)`` (module docstring)."""
        return self.sdc_matrices(x, params)[1]

    def mass_matrix(self, q: ArrayLike) -> FloatArray:
        """Mass matrix ``M(q)`` at the physical link pose `q`."""
        return self._dyn.mass(self._q(q))

    def gravity_torque(self, q: ArrayLike) -> FloatArray:
        """Gravity torque ``g(q)`` [Nm] at the physical link pose `q`."""
        return self._dyn.gravity(self._q(q))

    def potential_energy(self, q: ArrayLike) -> float:
        """Gravitational potential energy [J] at the physical link pose `q`
        (Pinocchio's, zero at the height of the world frame)."""
        return self._dyn.potential(self._q(q))

    def _q(self, q):
        return _finite_vector(q, self._dyn.n, "link pose q", self.joint_names)

    def __str__(self) -> str:
        out = super().__str__()
        eq = np.array2string(self._qe, precision=4)
        return out + f"\nStates and inputs measured from the equilibrium q_e = {eq}"


def _columns(a, size, what):
    a = np.asarray(a, dtype=float)
    if a.ndim not in (1, 2) or a.shape[0] != size:
        raise SDREDimensionError(
            f"{what} must have {size} rows (one state or columns of states); "
            f"received shape {a.shape}")
    return a


def _column(v, ndim):
    return v if ndim == 1 else v[:, None]


class RigidRobot(RobotSystem):
    """Rigid serial robot from a Pinocchio model; use :func:`rigid_robot`."""

    _blocks = 2

    def __init__(self, model: Any, *, damping: ArrayLike = 0.0,
                 equilibrium: Optional[ArrayLike] = None,
                 gravity_nodes: int = GRAVITY_NODES,
                 name: Optional[str] = None) -> None:
        dyn = _Dynamics(model, gravity_nodes)
        self._dv = _per_joint(damping, "damping", dyn.n, positive=False)
        super().__init__(dyn, equilibrium=equilibrium, name=name)

    def _equilibrium(self):
        return np.concatenate([self._qe, np.zeros(self._dyn.n)]), \
            self._ge.copy()

    def _physical_rhs(self, x, u):
        q, v = self._split(x)
        tau = u - self._dv * v
        return np.concatenate([v, self._dyn.aba(q, v, tau)])

    def sdc_matrices(self, x: FloatArray, params: dict[str, Any]) -> Any:
        """``(A, B, C)``: ``A = [[0, I], [-M⁻¹G, -M⁻¹(C + D_v)]]``,
        ``B = [0; M⁻¹]``, ``C = I``."""
        n = self._dyn.n
        x = np.asarray(x, dtype=float)
        q = x[:n] + self._qe
        v = x[n:]
        M = self._dyn.mass(q)
        G = self._dyn.gravity_sdc(q, self._qe, self._ge)
        Cv = self._dyn.coriolis(q, v) + np.diag(self._dv)
        rhs = np.concatenate([-G, -Cv, np.eye(n)], axis=1)
        X = self._dyn.solve_mass(M, rhs, q)
        A = np.zeros((2 * n, 2 * n))
        A[:n, n:] = np.eye(n)
        A[n:] = X[:, :2 * n]
        B = np.zeros((2 * n, n))
        B[n:] = X[:, 2 * n:]
        return A, B, np.eye(2 * n)

    def energy(self, x: ArrayLike) -> float:
        """Kinetic plus potential energy [J] at the *physical* state `x`."""
        x = _finite_vector(x, self.nstates, "physical state x",
                           self.state_labels)
        q, v = self._split(x)
        return float(0.5 * v @ self._dyn.mass(q) @ v + self._dyn.potential(q))


class ElasticJointRobot(RobotSystem):
    """Elastic-joint serial robot (Spong's model); use
    :func:`elastic_joint_robot`.

    Attributes
    ----------
    stiffness, damping, motor_inertia, motor_damping : ndarray
        Per joint, link side: ``K``, ``D``, ``J = r² J_m``, ``B = r² b_m``.
    gear_ratio : ndarray
        ``r`` per joint.
    """

    _blocks = 4

    def __init__(self, model: Any, stiffness: ArrayLike,
                 motor_inertia: ArrayLike, *, damping: ArrayLike = 0.0,
                 motor_damping: ArrayLike = 0.0, gear_ratio: ArrayLike = 1.0,
                 equilibrium: Optional[ArrayLike] = None,
                 gravity_nodes: int = GRAVITY_NODES,
                 name: Optional[str] = None) -> None:
        dyn = _Dynamics(model, gravity_nodes)
        n = dyn.n
        r = _per_joint(gear_ratio, "gear_ratio", n, positive=True)
        self.gear_ratio = r
        self.stiffness = _per_joint(stiffness, "stiffness", n, positive=True)
        self.damping = _per_joint(damping, "damping", n, positive=False)
        self.motor_inertia = r ** 2 * _per_joint(
            motor_inertia, "motor_inertia", n, positive=True)
        self.motor_damping = r ** 2 * _per_joint(
            motor_damping, "motor_damping", n, positive=False)
        super().__init__(dyn, equilibrium=equilibrium, name=name)
        K, D, J = self.stiffness, self.damping, self.motor_inertia
        self._motor_rows = np.concatenate(
            [np.diag(K / J), np.diag(D / J), np.diag(-K / J),
             np.diag(-(D + self.motor_damping) / J)], axis=1)
        self._B = np.zeros((4 * n, n))
        self._B[3 * n:] = np.diag(r / J)
        self._KD = np.concatenate([np.diag(K), np.diag(D)], axis=1)
        self._K, self._D = np.diag(K), np.diag(D)
        self._A0 = np.zeros((4 * n, 4 * n))
        self._A0[:n, n:2 * n] = np.eye(n)
        self._A0[2 * n:3 * n, 3 * n:] = np.eye(n)
        self._A0[3 * n:] = self._motor_rows
        self._eye_x = np.eye(4 * n)

    def _equilibrium(self):
        n = self._dyn.n
        theta = self._qe + self._ge / self.stiffness
        x = np.concatenate([self._qe, np.zeros(n), theta, np.zeros(n)])
        return x, self._ge / self.gear_ratio

    def _physical_rhs(self, x, u):
        q, v, th, w = self._split(x)
        spring = self.stiffness * (th - q) + self.damping * (w - v)
        motor = (self.gear_ratio * u - spring - self.motor_damping * w) \
            / self.motor_inertia
        return np.concatenate([v, self._dyn.aba(q, v, spring), w, motor])

    def sdc_matrices(self, x: FloatArray, params: dict[str, Any]) -> Any:
        """``(A, B, C)`` of the module docstring; ``B`` is constant."""
        n = self._dyn.n
        x = np.asarray(x, dtype=float)
        q = x[:n] + self._qe
        v = x[n:2 * n]
        M = self._dyn.mass(q)
        G = self._dyn.gravity_sdc(q, self._qe, self._ge)
        Cv = self._dyn.coriolis(q, v)
        link = np.concatenate([-(G + self._K), -(Cv + self._D), self._KD],
                              axis=1)
        A = self._A0.copy()
        A[n:2 * n] = self._dyn.solve_mass(M, link, q)
        return A, self._B.copy(), self._eye_x.copy()

    def energy(self, x: ArrayLike) -> float:
        """Link kinetic + gravity potential + spring + motor kinetic energy
        [J] at the *physical* state `x`."""
        x = _finite_vector(x, self.nstates, "physical state x",
                           self.state_labels)
        q, v, th, w = self._split(x)
        return float(0.5 * v @ self._dyn.mass(q) @ v + self._dyn.potential(q)
                     + 0.5 * np.sum(self.stiffness * (th - q) ** 2)
                     + 0.5 * np.sum(self.motor_inertia * w ** 2))

    def deflections(self, x: ArrayLike) -> FloatArray:
        """Spring deflections ``θ - q`` [rad] at the *physical* state `x`."""
        x = _finite_vector(x, self.nstates, "physical state x",
                           self.state_labels)
        q, _, th, _ = self._split(x)
        return th - q


def rigid_robot(model: Any, *, damping: ArrayLike = 0.0,
                equilibrium: Optional[ArrayLike] = None,
                gravity_nodes: int = GRAVITY_NODES,
                name: Optional[str] = None) -> RigidRobot:
    """Rigid serial robot in SDC form, from a Pinocchio model.

    ``M(q) q̈ + C(q, q̇) q̇ + g(q) + D_v q̇ = τ`` with states ``q_<joint>``,
    ``dq_<joint>`` and inputs ``tau_<joint>``, measured from the
    equilibrium pose (see :mod:`sdrectl.plants.robot`).

    Parameters
    ----------
    model : pinocchio.Model
        Revolute and prismatic joints only (``nq == nv``).
    damping : float or (n,) array_like, optional
        Viscous joint friction ``D_v`` [Nm s/rad], default 0.
    equilibrium : (n,) array_like, optional
        Link pose ``q_e`` [rad] about which the SDC is written; default the
        zero pose.
    gravity_nodes : int, optional
        Gauss–Legendre nodes of the gravity factorization
        (default :data:`GRAVITY_NODES`).
    name : str, optional
        System name; default the model's name.

    Returns
    -------
    RigidRobot
    """
    return RigidRobot(model, damping=damping, equilibrium=equilibrium,
                      gravity_nodes=gravity_nodes, name=name)


def elastic_joint_robot(model: Any, stiffness: ArrayLike,
                        motor_inertia: ArrayLike, *, damping: ArrayLike = 0.0,
                        motor_damping: ArrayLike = 0.0,
                        gear_ratio: ArrayLike = 1.0,
                        equilibrium: Optional[ArrayLike] = None,
                        gravity_nodes: int = GRAVITY_NODES,
                        name: Optional[str] = None) -> ElasticJointRobot:
    """Elastic-joint serial robot (Spong's reduced model) in SDC form.

    ``M q̈ + C q̇ + g = K(θ - q) + D(θ̇ - q̇)``,
    ``J θ̈ + B θ̇ + K(θ - q) + D(θ̇ - q̇) = r τ``; states ``q_<joint>``,
    ``dq_<joint>``, ``theta_<joint>``, ``dtheta_<joint>`` (``θ`` is the
    motor angle divided by the gear ratio), inputs ``tau_<joint>`` (motor
    torques, motor side), measured from the equilibrium (see
    :mod:`sdrectl.plants.robot`).

    Parameters
    ----------
    model : pinocchio.Model
        Revolute and prismatic joints only (``nq == nv``).
    stiffness : float or (n,) array_like
        Joint stiffness ``K`` [Nm/rad], link side, > 0.
    motor_inertia : float or (n,) array_like
        Rotor inertia ``J_m`` [kg m²] about its axis, motor side, > 0;
        reflected as ``J = r² J_m``.
    damping : float or (n,) array_like, optional
        Damping ``D`` [Nm s/rad] of the springs, link side; default 0.
    motor_damping : float or (n,) array_like, optional
        Viscous friction ``b_m`` [Nm s/rad] of the motor, motor side;
        reflected as ``B = r² b_m``; default 0.
    gear_ratio : float or (n,) array_like, optional
        ``r`` = motor turns per link turn, > 0; default 1.
    equilibrium : (n,) array_like, optional
        Link pose ``q_e`` [rad] about which the SDC is written (the springs
        preloaded to hold it); default the zero pose.
    gravity_nodes : int, optional
        Gauss–Legendre nodes of the gravity factorization.
    name : str, optional
        System name; default the model's name.

    Returns
    -------
    ElasticJointRobot

    Examples
    --------
    The runnable example (it needs Pinocchio) is in ``docs/robots.md`` and
    tutorial 08, both tested by the suite.
    """
    return ElasticJointRobot(model, stiffness, motor_inertia, damping=damping,
                             motor_damping=motor_damping,
                             gear_ratio=gear_ratio, equilibrium=equilibrium,
                             gravity_nodes=gravity_nodes, name=name)


def scaled_robot_model(model: Any, factor: float) -> Any:
    """A copy of `model` with every link mass and inertia times `factor`
    (a model error); the centres of mass are kept."""
    pin = _pinocchio()
    if not (isinstance(factor, (int, float, np.floating)) and factor > 0
            and np.isfinite(factor)) or isinstance(factor, bool):
        raise SDREArgumentError(
            f"factor must be a finite number > 0; received {factor!r}")
    out = model.copy()
    for i in range(1, out.njoints):
        old = out.inertias[i]
        out.inertias[i] = pin.Inertia(old.mass * factor, old.lever,
                                      old.inertia * factor)
    return out


# ------------------------------------------------------------ references
def rest_to_rest(t: ArrayLike, q_start: ArrayLike, q_end: ArrayLike,
                 duration: float, t_start: float = 0.0) -> list[FloatArray]:
    """Rest-to-rest motion (degree 9) and its first four derivatives.

    ``q(t) = q_start + (q_end - q_start) s(τ)``, ``τ = (t - t_start) /
    duration`` clipped to ``[0, 1]``, ``s = 126τ⁵ - 420τ⁶ + 540τ⁷ - 315τ⁸ +
    70τ⁹``: every derivative up to the fourth vanishes at both ends, so the
    motion is smooth enough for the elastic robot's feedforward (its motor
    torque, which contains ``q⁗``, is continuous; only the fifth derivative
    jumps at the ends).

    Returns
    -------
    list of five (n, N) ndarray
        ``q, q̇, q̈, q⃛, q⁗``.

    Examples
    --------
    >>> import numpy as np
    >>> from sdrectl.plants.robot import rest_to_rest
    >>> q, dq, *_ = rest_to_rest([0.0, 0.5, 1.0], [0.0], [1.0], 1.0)
    >>> q.tolist(), dq.tolist()
    ([[0.0, 0.5, 1.0]], [[0.0, 2.4609375, 0.0]])
    """
    t = np.asarray(t, dtype=float).reshape(-1)
    q0 = np.asarray(q_start, dtype=float).reshape(-1)
    q1 = np.asarray(q_end, dtype=float).reshape(-1)
    if q0.shape != q1.shape:
        raise SDREDimensionError(
            f"q_start and q_end must have the same length; received "
            f"{q0.size} and {q1.size}")
    if not (np.isfinite(duration) and duration > 0):
        raise SDREArgumentError(
            f"duration must be finite and > 0 seconds; received {duration!r}")
    tau = np.clip((t - t_start) / duration, 0.0, 1.0)
    inside = ((t - t_start) >= 0) & ((t - t_start) <= duration)
    c = [0, 0, 0, 0, 0, 126.0, -420.0, 540.0, -315.0, 70.0]
    poly = np.polynomial.Polynomial(c)
    out = []
    for k in range(5):
        s = poly.deriv(k)(tau) / duration ** k if k else poly(tau)
        if k:
            s = np.where(inside, s, 0.0)
        out.append(q0[:, None] + (q1 - q0)[:, None] * s[None, :] if k == 0
                   else (q1 - q0)[:, None] * s[None, :])
    return out


def _reference(arrays, n, N):
    names = ("q", "dq", "ddq", "dddq", "ddddq")
    return [None if a is None else _signal(a, nm, n, N)
            for a, nm in zip(arrays, names)]


def robot_feedforward(plant: RobotSystem, t: ArrayLike, q: ArrayLike,
                      dq: ArrayLike, ddq: ArrayLike,
                      dddq: Optional[ArrayLike] = None,
                      ddddq: Optional[ArrayLike] = None, *,
                      sampling: str = "point", fd_step: Optional[float] = None,
                      derivative: bool = False) -> tuple[FloatArray, ...]:
    r"""Desired state and input along a joint-space reference (inverse dynamics).

    For ``feedfwd_pattern='trajgen'``: ``x_d, u_d`` in the plant's
    coordinates (measured from its equilibrium), such that ``x_d`` is a
    trajectory of `plant` under ``u_d``.

    * rigid: ``x_d = [q, q̇] - x_e``, ``u_d = rnea(q, q̇, q̈) + D_v q̇ - u_e``;
    * elastic: the link torque ``τ_L = rnea(q, q̇, q̈)``, its rate
      ``τ̇_L`` from ``computeRNEADerivatives`` (exact), ``τ̈_L`` by a central
      difference of ``τ̇_L`` along the reference's Taylor polynomial; the
      deflection ``δ = θ - q`` from ``K δ + D δ̇ = τ_L`` (``θ_d = q +
      K⁻¹ τ_L`` when ``D = 0``; solved in closed form on the grid when
      ``D > 0``, as :func:`~sdrectl.plants.pkm_feedforward` does); the torque
      ``u_d = (J θ̈_d + B θ̇_d + τ_L) / r - u_e``.

    Parameters
    ----------
    plant : RigidRobot or ElasticJointRobot
        The robot model to invert (the controller's, for a model error).
    t : (N,) array_like
        Strictly increasing times, s.
    q, dq, ddq : (n, N) array_like
        Link reference [rad] and its first two derivatives (physical).
    dddq, ddddq : (n, N) array_like, optional
        Third and fourth derivatives: required for an elastic robot.
    sampling : {'point', 'zoh'}, optional
        ``'zoh'`` (elastic only): each ``u_d[:, i]`` is the torque that,
        held over ``[t_i, t_{i+1})``, gives the rotors exactly the reference's
        momentum change (for a sampled loop).
    fd_step : float, optional
        Step [s] of the difference for ``τ̈_L``; default
        :data:`~sdrectl.plants.FD_STEP`.
    derivative : bool, optional
        Also return ``ẋ_d``.

    Returns
    -------
    xd : (nstates, N) ndarray
    ud : (n, N) ndarray
    dxd : (nstates, N) ndarray, only with ``derivative=True``
    """
    if not isinstance(plant, RobotSystem):
        raise SDREArgumentError(
            "robot_feedforward needs a robot from rigid_robot() or "
            f"elastic_joint_robot(); received {type(plant).__name__}")
    t = _time_grid(t)
    _check_sampling(sampling)
    step = _fd_step(FD_STEP if fd_step is None else fd_step)
    n, N = plant.njoints, t.size
    q, dq, ddq, dddq, ddddq = _reference((q, dq, ddq, dddq, ddddq), n, N)
    dyn = plant._dyn
    tau = np.column_stack([dyn.rnea(q[:, i], dq[:, i], ddq[:, i])
                           for i in range(N)])
    if isinstance(plant, RigidRobot):
        if sampling != "point":
            raise SDREArgumentError(
                "sampling='zoh' is for the elastic robot; a rigid robot's "
                "feedforward is sampled at points")
        xd = np.concatenate([q, dq]) - plant.equilibrium_state[:, None]
        ud = tau + plant._dv[:, None] * dq - plant.equilibrium_input[:, None]
        if derivative:
            return xd, ud, np.concatenate([dq, ddq])
        return xd, ud
    if dddq is None or ddddq is None:
        raise SDREArgumentError(
            "the elastic robot's feedforward needs the reference up to its "
            "fourth derivative (dddq and ddddq): the motor torque contains "
            "the second derivative of the link torque")
    return _elastic_feedforward(plant, t, (q, dq, ddq, dddq, ddddq), tau,
                                sampling, step, derivative)


def _torque_rate(dyn, q, dq, ddq, dddq):
    return np.column_stack([dyn.rnea_rate(q[:, i], dq[:, i], ddq[:, i],
                                          dddq[:, i])
                            for i in range(q.shape[1])])


def _elastic_feedforward(plant, t, ref, tau, sampling, step, derivative):
    q, dq, ddq, dddq, ddddq = ref
    dyn = plant._dyn
    dtau = _torque_rate(dyn, q, dq, ddq, dddq)
    # τ̈_L: d/dσ of τ̇_L along the Taylor polynomial of the reference
    # (degree 4, so its derivatives at σ = 0 are the data), fourth order
    rates = {}
    for k in (-2, -1, 1, 2):
        s = k * step
        qs = q + dq * s + ddq * s ** 2 / 2 + dddq * s ** 3 / 6 \
            + ddddq * s ** 4 / 24
        dqs = dq + ddq * s + dddq * s ** 2 / 2 + ddddq * s ** 3 / 6
        ddqs = ddq + dddq * s + ddddq * s ** 2 / 2
        dddqs = dddq + ddddq * s
        rates[k] = _torque_rate(dyn, qs, dqs, ddqs, dddqs)
    ddtau = (rates[-2] - 8.0 * rates[-1] + 8.0 * rates[1] - rates[2]) \
        / (12.0 * step)
    k = plant.stiffness[:, None]
    data = [tau / k, dtau / k, ddtau / k]
    delta, ddelta, dddelta, integral = _transmission_ode(
        t, data, data, plant.damping / plant.stiffness)
    theta, dtheta, ddtheta = q + delta, dq + ddelta, ddq + dddelta
    J = plant.motor_inertia[:, None]
    Bm = plant.motor_damping[:, None]
    r = plant.gear_ratio[:, None]
    ud = (J * ddtheta + Bm * dtheta + tau) / r
    if sampling == "zoh":
        ud[:, :-1] = (J * np.diff(dtheta, axis=1) + Bm * np.diff(theta, axis=1)
                      + k * integral) / (r * np.diff(t))
    xd = np.concatenate([q, dq, theta, dtheta]) \
        - plant.equilibrium_state[:, None]
    ud = ud - plant.equilibrium_input[:, None]
    if derivative:
        return xd, ud, np.concatenate([dq, ddq, dtheta, ddtheta])
    return xd, ud
