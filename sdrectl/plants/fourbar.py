r"""A planar four-bar linkage with one elastic actuated joint.

The worked example of the documentation's guide *Modelling your own
parallel robot*: the smallest closed chain that exercises every piece of
:class:`~sdrectl.plants.OpenTreeModel` and
:class:`~sdrectl.plants.ElasticJointPKM`, and small enough to check by hand.

Geometry (y up, gravity along -y)::

          A ----- link 3 (coupler, a3) ----- B
          |                                  |
    link 1 (crank, a1)              link 2 (rocker, a2)
          |                                  |
          O1 = (0, 0) ------ b ------ O2 = (b, 0)

* link 1, the crank O1A, at absolute angle θ1 from O1, driven through a
  torsional spring ``k`` and damper ``d`` by a rotor of inertia ``Ir``
  behind a gear ratio ``r`` (reflected inertia ``Ir r²``, Eq. 13);
* link 3, the coupler AB, at angle θ3 *relative to the crank*;
* link 2, the rocker O2B, at absolute angle θ2 from O2.

The loop is cut at B.  Open-tree joints ``q = [θ1, θ2, θ3]``, actuated
``q_p = [θ1]``, dependent ``q_s = [θ2, θ3]``; the closure (Eq. 4) says that
B reached through the coupler equals B reached through the rocker::

    psi(q) = a1 e(θ1) + a3 e(θ1 + θ3) - (b, 0) - a2 e(θ2) = 0,
    e(α) = (cos α, sin α).

Every link is a uniform bar by default (centre of mass at mid-length,
centroidal inertia ``m a²/12``).  With the default lengths ``a1 = a2`` and
``a3 = b`` the linkage is a *parallelogram*: on its assembly branch
θ2 = θ1 and θ3 = -θ1, the coupler translates without rotating, and the
reduced dynamics is a pendulum that you can write down by hand::

    N θ1'' + τ_g(θ1) = k (φ - θ1) + d (φ' - θ1'),
    N      = I1 + m1 a1²/4 + I2 + m2 a2²/4 + m3 a1²,
    τ_g    = g a1 (m1/2 + m2/2 + m3) cos θ1,
    Ir r² φ'' = u - k (φ - θ1) - d (φ' - θ1').

The coupler's own inertia ``I3`` does not appear, since it does not turn,
and there is no velocity term, since ``N`` is constant.  The tests check the
SDC plant against these formulas, against energy conservation, and against
the independent Lagrange-multiplier model :func:`fourbar_dae` for a general
(non-parallelogram) four-bar.

Drive singularities (``det J_s = 0``) are where coupler and rocker are
collinear; for the parallelogram that is θ1 = 0 and θ1 = π, where the
parallelogram and anti-parallelogram branches meet.  The default
configuration hangs below the base (θ1 = -90°), a stable rest position.

Examples
--------
>>> import numpy as np
>>> from sdrectl.plants import elastic_fourbar
>>> plant = elastic_fourbar()
>>> plant.state_labels, plant.input_labels
(['theta1', 'dtheta1', 'phi1', 'dphi1'], ['tau1'])
>>> np.degrees(plant.full_configuration([-1.0, 0, -1.0, 0])).round(4).tolist()
[-57.2958, -57.2958, 57.2958]
>>> x, u = plant.static_equilibrium([-np.pi / 3])     # hold the crank at -60 deg
>>> u.round(4).tolist()               # g a1 (m1/2 + m2/2 + m3) cos(-60 deg)
[4.4145]
>>> bool(np.max(np.abs(plant.dynamics(0, x, u))) < 1e-9)
True
"""

import math
from typing import Any, Mapping

import numpy as np

from .._typing import FloatArray, Params
from ..exceptions import AssemblyError, SDREArgumentError
from .dae import LagrangeDAE, PlanarBody, PlanarOpenTree, PlanarPoint
from .pkm import ElasticJointPKM, OpenTreeModel

__all__ = ["FOURBAR_DEFAULTS", "FOURBAR_UNITS", "FourBarModel",
           "elastic_fourbar", "fourbar_configuration", "fourbar_dae"]

FOURBAR_DEFAULTS: dict[str, float] = {
    "a1": 0.3, "a2": 0.3, "a3": 0.5, "b": 0.5,
    "m1": 1.0, "m2": 1.0, "m3": 2.0,
    "I1": 1.0 * 0.3 ** 2 / 12, "I2": 1.0 * 0.3 ** 2 / 12, "I3": 2.0 * 0.5 ** 2 / 12,
    "k": 500.0, "d": 0.2, "Ir": 5e-5, "r": 50.0,
    "g": 9.81,
}
"""Default parameters: a parallelogram of uniform bars (plain floats)."""

FOURBAR_UNITS: dict[str, str] = {
    "a1": "m, crank length O1A", "a2": "m, rocker length O2B",
    "a3": "m, coupler length AB", "b": "m, ground length O1O2",
    "m1": "kg, crank mass", "m2": "kg, rocker mass", "m3": "kg, coupler mass",
    "I1": "kg m^2, crank inertia about its centre of mass",
    "I2": "kg m^2, rocker inertia about its centre of mass",
    "I3": "kg m^2, coupler inertia about its centre of mass",
    "k": "Nm/rad, transmission stiffness", "d": "Nms/rad, transmission damping",
    "Ir": "kg m^2, rotor inertia about its axis (before r^2)",
    "r": "-, gear ratio", "g": "m/s^2, gravitational acceleration (along -y)",
}
"""Unit and meaning of every parameter."""

_POSITIVE = ("a1", "a2", "a3", "b", "Ir", "r")


def _e(a: float) -> FloatArray:
    return np.array([math.cos(a), math.sin(a)])


def _de(a: float) -> FloatArray:
    """Derivative of ``e(a)`` with respect to ``a``."""
    return np.array([-math.sin(a), math.cos(a)])


class _Constants:
    """Parameters as attributes, computed once per parameter set."""

    def __init__(self, params: Mapping[str, float]) -> None:
        for key, value in params.items():
            setattr(self, key, float(value))


class FourBarModel(OpenTreeModel):
    """Open tree of the four-bar: crank and coupler from O1, rocker from O2.

    Implements the five methods of :class:`~sdrectl.plants.OpenTreeModel`
    that :class:`~sdrectl.plants.ElasticJointPKM` needs: ``constants``,
    ``closure``, ``dynamics_terms``, ``transmission`` and
    ``potential_energy`` (plus ``validate``).  The dynamics are those of a
    two-link arm (crank and coupler) next to a one-link pendulum (rocker).
    """

    joint_names = ("theta1", "theta2", "theta3")
    actuated = (0,)
    param_defaults = FOURBAR_DEFAULTS
    param_units = FOURBAR_UNITS

    def validate(self, params: Mapping[str, Any]) -> None:
        for key, value in params.items():
            if isinstance(value, bool) or not isinstance(value, (int, float, np.number)) \
                    or not math.isfinite(value):
                raise SDREArgumentError(
                    f"parameter {key!r} ({FOURBAR_UNITS.get(key, '')}) must be a "
                    f"finite real number; received {value!r}")
            if value < 0 or (key in _POSITIVE and value == 0):
                need = "> 0" if key in _POSITIVE else ">= 0"
                raise SDREArgumentError(
                    f"parameter {key!r} ({FOURBAR_UNITS[key]}) must be {need}; "
                    f"received {value!r}")

    def constants(self, params: Mapping[str, float]) -> Any:
        return _Constants(params)

    def closure(self, q: FloatArray, c: Any) -> tuple[FloatArray, FloatArray]:
        t1, t2, t3 = q
        psi = c.a1 * _e(t1) + c.a3 * _e(t1 + t3) - np.array([c.b, 0.0]) - c.a2 * _e(t2)
        J = np.column_stack([c.a1 * _de(t1) + c.a3 * _de(t1 + t3),
                             -c.a2 * _de(t2),
                             c.a3 * _de(t1 + t3)])
        return psi, J

    def dynamics_terms(self, q: FloatArray, qd: FloatArray, c: Any
                       ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        t1, t2, t3 = q
        w1, w2, w3 = qd
        t13 = t1 + t3
        # crank + coupler: a two-link arm in (θ1, θ3); h = coupler's m a1 (a3/2)
        h = c.m3 * c.a1 * c.a3 / 2
        M13 = c.m3 * c.a3 ** 2 / 4 + c.I3 + h * math.cos(t3)
        M = np.array([
            [c.I1 + c.m1 * c.a1 ** 2 / 4 + c.m3 * c.a1 ** 2 + M13 + h * math.cos(t3), 0.0, M13],
            [0.0, c.I2 + c.m2 * c.a2 ** 2 / 4, 0.0],
            [M13, 0.0, c.m3 * c.a3 ** 2 / 4 + c.I3]])
        # Christoffel form: C qd is the Coriolis vector and Mdot - 2C is skew
        hs = h * math.sin(t3)
        C = np.array([[-hs * w3, 0.0, -hs * (w1 + w3)],
                      [0.0, 0.0, 0.0],
                      [hs * w1, 0.0, 0.0]])
        gravity = c.g * np.array([
            (c.m1 / 2 + c.m3) * c.a1 * math.cos(t1) + c.m3 * c.a3 / 2 * math.cos(t13),
            c.m2 * c.a2 / 2 * math.cos(t2),
            c.m3 * c.a3 / 2 * math.cos(t13)])
        Jdot = np.column_stack([-c.a1 * _e(t1) * w1 - c.a3 * _e(t13) * (w1 + w3),
                                c.a2 * _e(t2) * w2,
                                -c.a3 * _e(t13) * (w1 + w3)])
        # one actuated joint: the whole gravity vector is one SDC column
        return M, C, gravity[:, None], Jdot

    def transmission(self, c: Any) -> tuple[FloatArray, FloatArray, FloatArray]:
        return np.array([c.k]), np.array([c.d]), np.array([c.Ir * c.r ** 2])

    def potential_energy(self, q: FloatArray, c: Any) -> float:
        t1, t2, t3 = q
        return c.g * ((c.m1 / 2 + c.m3) * c.a1 * math.sin(t1)
                      + c.m2 * c.a2 / 2 * math.sin(t2)
                      + c.m3 * c.a3 / 2 * math.sin(t1 + t3))


def fourbar_configuration(theta1: float, params: Params = None, branch: int = 1
                          ) -> FloatArray:
    """Assembled open-tree configuration ``[θ1, θ2, θ3]`` for a crank angle.

    B is the intersection of the circle of radius ``a3`` about A and the
    circle of radius ``a2`` about O2; `branch` picks one of the two.  With
    ``branch=1`` and the default (parallelogram) lengths, θ2 = θ1 and
    θ3 = -θ1.

    Raises
    ------
    AssemblyError
        If the two circles do not meet: the crank angle is outside the
        linkage's range of motion.
    """
    if branch not in (1, -1):
        raise SDREArgumentError(f"branch must be +1 or -1; received {branch!r}")
    unknown = sorted(set(params or {}) - set(FOURBAR_DEFAULTS))
    if unknown:
        raise SDREArgumentError(
            f"unknown parameter(s) {unknown} for FourBarModel; valid keys are "
            f"{sorted(FOURBAR_DEFAULTS)}")
    p = dict(FOURBAR_DEFAULTS)
    p.update(params or {})
    FourBarModel().validate(p)
    t1 = float(theta1)
    A = p["a1"] * _e(t1)
    AO2 = np.array([p["b"], 0.0]) - A
    dist = float(np.hypot(*AO2))
    along = (p["a3"] ** 2 - p["a2"] ** 2 + dist ** 2) / (2 * dist)
    if p["a3"] ** 2 < along ** 2:
        raise AssemblyError(
            f"theta1 = {math.degrees(t1):.4f} deg cannot be assembled: |AO2| = "
            f"{dist:.6f} m, coupler a3 = {p['a3']} m and rocker a2 = {p['a2']} m "
            "cannot meet")
    across = math.sqrt(p["a3"] ** 2 - along ** 2)
    u = AO2 / dist
    B = A + along * u - branch * across * np.array([-u[1], u[0]])
    t13 = math.atan2(*(B - A)[::-1])
    t2 = math.atan2(B[1], B[0] - p["b"])
    return np.array([t1, t2, t13 - t1])


def elastic_fourbar(params: Params = None, *, theta1: float = -math.pi / 2,
                    branch: int = 1, name: str = "fourbar", **kwargs: Any
                    ) -> ElasticJointPKM:
    """The elastic four-bar as an SDC plant (an :class:`ElasticJointPKM`).

    Parameters
    ----------
    params : dict, optional
        Values overriding :data:`FOURBAR_DEFAULTS` (unknown keys raise).
    theta1 : float, optional
        Crank angle [rad] of the configuration that fixes the assembly
        branch (default -π/2: hanging below the base).
    branch : {1, -1}, optional
        Assembly branch (see :func:`fourbar_configuration`).
    name : str, optional
        System name.
    **kwargs
        Passed to :class:`ElasticJointPKM` (``gravity_sdc``, ``cond_max``,
        ``angle_min``, ...).

    Returns
    -------
    ElasticJointPKM
        States ``theta1, dtheta1, phi1, dphi1``, input ``tau1`` [Nm].
    """
    q0 = fourbar_configuration(theta1, params, branch)
    return ElasticJointPKM(FourBarModel(), q0, params=params, name=name, **kwargs)


def fourbar_dae(params: Params = None, baumgarte: tuple[float, float] = (0.0, 0.0)
                ) -> LagrangeDAE:
    """The four-bar as an independent :class:`~sdrectl.plants.LagrangeDAE`.

    Built from the geometry only, as planar rigid bodies on revolute joints
    (projected Newton-Euler equations): it shares no code with
    :class:`FourBarModel`, so agreement between the two is a real check.
    """
    p = dict(FOURBAR_DEFAULTS)
    p.update(params or {})
    m = 3
    O1, O2 = (0.0, 0.0), (p["b"], 0.0)
    bodies = [
        PlanarBody(p["m1"], p["I1"], PlanarPoint(O1, [(p["a1"] / 2, [0], 0.0)], m),
                   [0], m, "crank"),
        PlanarBody(p["m2"], p["I2"], PlanarPoint(O2, [(p["a2"] / 2, [1], 0.0)], m),
                   [1], m, "rocker"),
        PlanarBody(p["m3"], p["I3"], PlanarPoint(
            O1, [(p["a1"], [0], 0.0), (p["a3"] / 2, [0, 2], 0.0)], m), [0, 2], m, "coupler"),
    ]
    via_coupler = PlanarPoint(O1, [(p["a1"], [0], 0.0), (p["a3"], [0, 2], 0.0)], m)
    via_rocker = PlanarPoint(O2, [(p["a2"], [1], 0.0)], m)
    tree = PlanarOpenTree(bodies, [via_coupler - via_rocker], m, p["g"])
    return LagrangeDAE(tree, [0], [p["k"]], [p["d"]], [p["Ir"] * p["r"] ** 2],
                       baumgarte=baumgarte)
