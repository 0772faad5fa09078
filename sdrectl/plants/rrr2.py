r"""The elastic-joint 2-RRR planar parallel manipulator (paper Section 4).

Geometry (Fig. 1, checked against the closure Eqs. 57-58 and the mass
matrix Eqs. 59-67).  The base joints are K = (0, 0) and L = (b1, 0); y points
up and gravity acts along -y.

* link 1 (KM, length a1) at angle θ1 from K, driven at K;
* link 3 (MR, a3) at relative angle θ3 from link 1, driven at M by a motor
  of mass m3A carried at the end M of link 1;
* link 5, the platform, at relative angle θ5 from link 3 at R; S at a5
  along RS (absolute angle θ135 = θ1 + θ3 + θ5); its centre of mass G at
  c5 from R, at angle κ from RS; the tool point P at b5 from R, at angle
  γ from RS;
* link 2 (LN, a2) at angle θ2 from L, driven at L;
* link 4 (NS, a4) at relative angle θ4 from link 2; the loop is cut at S.

Open-tree joints ``q = [θ1, θ2, θ3, θ4, θ5]`` (Eq. 53), actuated
``q_p = [θ1, θ2, θ3]`` (Eq. 55), dependent ``q_s = [θ4, θ5]`` (Eq. 56).

State, inputs and outputs of the plant (all SI, angles in rad)::

    states  = theta1 theta2 theta3  dtheta1 dtheta2 dtheta3
              phi1 phi2 phi3        dphi1 dphi2 dphi3       (Eq. 32)
    inputs  = tau1 tau2 tau3        [Nm], after the gearbox (Eq. 8)
    outputs = the states

Parameters (``RRR2_DEFAULTS``; a plain dict of floats, units in
``RRR2_UNITS``)::

    a1..a5  0.5 m        link lengths KM, LN, MR, NS, RS
    b1      0.8 m        base length KL
    b5      0.3 m        RP          gamma  20 deg (in rad)  angle PRS
    c5      0.25 m       RG          kappa   7 deg (in rad)  angle GRS
    m1..m4  3 kg         m5  4 kg    m3A  0.5 kg (motor of joint M, at M)
    I1zz..I4zz  m a^2/12 = 0.0625 kg m^2   (uniform links, paper)
    I5zz    m5 a5^2/12 = 0.08333 kg m^2    (NOT given by the paper: choice)
    I3zzA   0 kg m^2     (paper: "small dimensions")
    Ir1, Ir2, Ir3  7e-5, 8e-5, 9e-5 kg m^2 (rotor inertias, before r^2)
    r1..r3  100          gear ratios (I^r = Ir r^2, Eq. 13)
    k1..k3  5000 Nm/rad  transmission stiffness
    d1..d3  0.0355, 0.0379, 0.0402 Nms/rad (printed values, see below)
    g       9.81 m/s^2

The model-error case of the paper ("inertia and elastic parameters 10 %
smaller") is ``scaled_params(inertia=0.9, stiffness=0.9, damping=0.9)``:
masses, link inertias and rotor inertias (``rotors=False`` to keep those),
k and d times 0.9; lengths, angles, gear ratios and g unchanged.

Errata and choices
------------------
Every difference from the printed paper, each checked by a test in
``tests/test_rrr2.py`` (``docs/errata.md`` collects them, with the
controller's, as E1-E5 and O1-O5):

1. **M (Eqs. 59-67)** is derived here from the Lagrangian
   (``tools/derive_rrr2.py``, sympy); the printed entries agree with it.
2. **C (Eqs. 68-75)** is *not* used.  The printed matrix has no rows 1 and
   2 (the Coriolis/centrifugal torques on θ1 and θ2 are not zero); in row 3
   the ``a3 c5 m5 sin(θ5+κ)`` θ̇5 terms are missing and the printed C(3,3)
   and C(3,5) add θ̇1θ̇3 and θ̇1θ̇5 products that the Lagrangian does not
   have; the printed C(4,4) adds a θ̇2θ̇4 product; C(5,3), C(5,5) add
   θ̇1θ̇3, θ̇1θ̇5, θ̇3θ̇5 products.  So the printed ``C q̇`` is not the
   Coriolis vector (it is right only for a single nonzero θ̇1, θ̇2 or θ̇3).
   The Christoffel form derived from M is used instead (``Ṁ - 2C`` is
   skew-symmetric); it agrees with an independent Newton-Euler
   formulation (:mod:`sdrectl.plants.dae`) to rounding.
3. **G (Eqs. 76-81)** follows the paper's assignment of terms to columns,
   but G(4,2) is derived from the potential:
   ``m4 a4 cos θ24 g / (2 θ2)``; the printed G(4,2) repeats G(2,2).
   The division by θ_j is guarded (``angle_min``); ``gravity_sdc='norm'``
   is a division-per-joint-free alternative.
4. **I5zz** is not given; default ``m5 a5^2 / 12`` (a uniform bar RS).
5. **Damping**: the printed d_i equal ``2 * 0.03 * sqrt(k_i Ir_i)`` with the
   rotor inertia *without* ``r_i^2``, although Eq. (13) puts ``Ir_i r_i^2``
   in the dynamics (which would give ``d_i`` ≈ 3.55-4.02 Nms/rad).  The
   printed values are the defaults.
6. **Initial pose**: θ = (135°, 85°, -90°) gives θ4 = 51.437°,
   θ5 = -29.268° as printed, but Eqs. (92)-(94) then give
   P = (0.24353, 0.88230) m, θ135 = 15.732°, not the printed
   (0.2501, 0.8729) m, 13.54°.  The printed θ135 is not even the sum of the
   printed angles (135 - 90 - 29.27 = 15.73).  No alternative reading of
   the geometry reproduces it (:func:`initial_pose_readings`: γ -> -γ, P
   measured from S, orientation taken along RP).  But the printed pose is
   reproduced to all printed digits by θ1 = 135°, θ3 = -90° and
   **θ2 = 82.725°** (then θ4 = 56.25°, θ5 = -31.46°): one unknown fits
   three numbers, so the printed pose was most likely computed for a
   different θ2 than the printed 85°.  We keep 85° (which reproduces the
   printed θ4, θ5) and Eqs. (92)-(94) as printed.
7. **Initial state**: "initially the system is at rest" does not say whether
   the springs are preloaded.  :meth:`Elastic2RRR.initial_state` returns the
   static equilibrium (``phi = q_p + K^{-1} tau_g``, default) or, with
   ``preload='none'``, ``phi = q_p`` (links released from rest).
8. ``I3zzA`` (stator inertia of motor 3 on link 1) rotates with link 1 and
   enters M(1,1) only; the paper takes it as 0.
9. **Stability of the start**: held by constant torques, the paper's start
   is an *unstable* equilibrium (linearisation eigenvalues up to
   +7.39 1/s), and a drive singularity (R, S, N aligned) lies a few degrees
   of q_p away from it (e.g. θ = 138.5°, 80.8°, -83.4°).  An open-loop
   simulation from it topples within a second; the unheld robot (u = 0)
   reaches the singularity after about 0.21 s.  The plant raises
   :class:`~sdrectl.SingularConfigurationError` there
   (``cond(J_s) > cond_max = 1e4``; along the paper's reference trajectory
   cond(J_s) < 3).
10. Gravity potential is zero at y = 0 (height of K and L).  Angles are in
    radians everywhere (γ and κ too); the paper's degrees are converted.
"""

import math
from typing import Any, Mapping, Optional

import numpy as np

from .._linalg import COMPILED_DEFAULT, HAVE_NUMBA
from .._optional import missing_message
from .._typing import ArrayLike, FloatArray, Params
from ..exceptions import (AssemblyError, SDREArgumentError,
                          SDREDimensionError, SingularConfigurationError)
from ..system import _finite_vector
from . import _rrr2_generated as _gen
from .dae import LagrangeDAE, PlanarBody, PlanarOpenTree, PlanarPoint
from .pkm import ElasticJointPKM, OpenTreeModel

__all__ = ["RRR2_DEFAULTS", "RRR2_UNITS", "RRR2Model", "Elastic2RRR",
           "elastic_2rrr", "default_params", "scaled_params",
           "PAPER_INITIAL_QP", "PAPER_PRINTED_POSE", "initial_pose_readings"]

RRR2_DEFAULTS = {
    "a1": 0.5, "a2": 0.5, "a3": 0.5, "a4": 0.5, "a5": 0.5,
    "b1": 0.8, "b5": 0.3, "c5": 0.25,
    "gamma": math.radians(20.0), "kappa": math.radians(7.0),
    "m1": 3.0, "m2": 3.0, "m3": 3.0, "m4": 3.0, "m5": 4.0, "m3A": 0.5,
    "I1zz": 3.0 * 0.5 ** 2 / 12, "I2zz": 3.0 * 0.5 ** 2 / 12,
    "I3zz": 3.0 * 0.5 ** 2 / 12, "I4zz": 3.0 * 0.5 ** 2 / 12,
    "I5zz": 4.0 * 0.5 ** 2 / 12, "I3zzA": 0.0,
    "Ir1": 7e-5, "Ir2": 8e-5, "Ir3": 9e-5,
    "r1": 100.0, "r2": 100.0, "r3": 100.0,
    "k1": 5000.0, "k2": 5000.0, "k3": 5000.0,
    "d1": 0.0355, "d2": 0.0379, "d3": 0.0402,
    "g": 9.81,
}

RRR2_UNITS = {
    **{f"a{i}": "m, link length" for i in range(1, 6)},
    "b1": "m, base length KL", "b5": "m, RP", "c5": "m, RG",
    "gamma": "rad, angle PRS", "kappa": "rad, angle GRS",
    **{f"m{i}": f"kg, mass of link {i}" for i in range(1, 6)},
    "m3A": "kg, motor + gearbox of joint M, carried at M",
    **{f"I{i}zz": f"kg m^2, inertia of link {i} about its centre of mass"
       for i in range(1, 6)},
    "I3zzA": "kg m^2, inertia of the motor of joint M (rotates with link 1)",
    **{f"Ir{i}": f"kg m^2, rotor {i} inertia about its axis" for i in range(1, 4)},
    **{f"r{i}": f"-, gear ratio {i}" for i in range(1, 4)},
    **{f"k{i}": f"Nm/rad, stiffness of transmission {i}" for i in range(1, 4)},
    **{f"d{i}": f"Nms/rad, damping of transmission {i}" for i in range(1, 4)},
    "g": "m/s^2, gravitational acceleration (along -y)",
}

#: Actuated angles of the paper's initial configuration [rad].
PAPER_INITIAL_QP = np.radians([135.0, 85.0, -90.0])
#: Pose printed in the paper for it: x_P [m], y_P [m], θ135 [rad].
PAPER_PRINTED_POSE = np.array([0.2501, 0.8729, math.radians(13.54)])

_INERTIA_KEYS = ("m1", "m2", "m3", "m4", "m5", "m3A",
                 "I1zz", "I2zz", "I3zz", "I4zz", "I5zz", "I3zzA")
_ROTOR_KEYS = ("Ir1", "Ir2", "Ir3")
_POSITIVE = ("a1", "a2", "a3", "a4", "a5", "b1", "Ir1", "Ir2", "Ir3",
             "r1", "r2", "r3", "k1", "k2", "k3")
_NONNEG = ("b5", "c5", "m1", "m2", "m3", "m4", "m5", "m3A", "I1zz", "I2zz",
           "I3zz", "I4zz", "I5zz", "I3zzA", "d1", "d2", "d3")


def default_params() -> dict[str, float]:
    """A fresh copy of the paper's parameters, :data:`RRR2_DEFAULTS`.

    Examples
    --------
    >>> from sdrectl.plants import default_params
    >>> p = default_params()
    >>> p['k1'], p['d1'], round(p['I5zz'], 5)
    (5000.0, 0.0355, 0.08333)
    """
    return dict(RRR2_DEFAULTS)


def scaled_params(base: Params = None, inertia: float = 1.0, stiffness: float = 1.0,
                  damping: float = 1.0, rotors: bool = True) -> dict[str, float]:
    """Parameters with inertias, stiffnesses and dampings scaled.

    The paper's model-error case uses ``inertia=stiffness=damping=0.9``:
    "mass/inertia parameters, spring and damping constants ... 10 % smaller".

    Parameters
    ----------
    base : dict, optional
        Parameters to scale (default :data:`RRR2_DEFAULTS`).
    inertia : float
        Factor on the link masses and inertias ``m1..m5, m3A, I1zz..I5zz,
        I3zzA`` and, if `rotors`, the rotor inertias ``Ir1..Ir3``.
    stiffness, damping : float
        Factors on ``k1..k3`` and ``d1..d3``.
    rotors : bool
        Whether the rotor inertias count as "inertia" (default True).

    Returns
    -------
    dict

    Examples
    --------
    >>> from sdrectl.plants import scaled_params
    >>> p = scaled_params(inertia=0.9, stiffness=0.9, damping=0.9)
    >>> round(p['m5'], 6), round(p['k1'], 6), round(p['d3'], 6)
    (3.6, 4500.0, 0.03618)
    """
    out = dict(RRR2_DEFAULTS if base is None else base)
    keys = _INERTIA_KEYS + (_ROTOR_KEYS if rotors else ())
    for k in keys:
        out[k] = out[k] * inertia
    for i in (1, 2, 3):
        out[f"k{i}"] = out[f"k{i}"] * stiffness
        out[f"d{i}"] = out[f"d{i}"] * damping
    return out


class _C:
    """Constants of one parameter set."""
    __slots__ = ("p", "geo", "a1", "a2", "a3", "a4", "a5", "b1", "b5", "c5",
                 "gamma", "kappa", "k", "d", "ir", "params")


class RRR2Model(OpenTreeModel):
    """Open tree of the 2-RRR (generated Lagrangian code, see
    ``tools/derive_rrr2.py``)."""

    joint_names = ("theta1", "theta2", "theta3", "theta4", "theta5")
    actuated = (0, 1, 2)
    param_defaults = RRR2_DEFAULTS
    param_units = RRR2_UNITS
    inertia_params = _INERTIA_KEYS

    def validate(self, params: Mapping[str, Any]) -> None:
        for k, v in params.items():
            if isinstance(v, bool) or not isinstance(v, (int, float, np.floating,
                                                         np.integer)):
                raise SDREArgumentError(
                    f"parameter {k!r} must be a real scalar "
                    f"({RRR2_UNITS.get(k, '')}); received {v!r}")
            if not math.isfinite(v):
                raise SDREArgumentError(
                    f"parameter {k!r} must be finite; received {v!r}")
        for k in _POSITIVE:
            if not params[k] > 0:
                raise SDREArgumentError(
                    f"parameter {k!r} ({RRR2_UNITS[k]}) must be > 0; "
                    f"received {params[k]!r}")
        for k in _NONNEG:
            if not params[k] >= 0:
                raise SDREArgumentError(
                    f"parameter {k!r} ({RRR2_UNITS[k]}) must be >= 0; "
                    f"received {params[k]!r}")

    def constants(self, params: Mapping[str, float]) -> Any:
        c: Any = _C()
        c.p = tuple(float(params[k]) for k in _gen.CONST_NAMES)
        for k in ("a1", "a2", "a3", "a4", "a5", "b1", "b5", "c5", "gamma",
                  "kappa"):
            setattr(c, k, float(params[k]))
        c.geo = (c.a1, c.a2, c.a3, c.a4, c.a5, c.b1)
        c.k = np.array([params[f"k{i}"] for i in (1, 2, 3)], dtype=float)
        c.d = np.array([params[f"d{i}"] for i in (1, 2, 3)], dtype=float)
        c.ir = np.array([params[f"Ir{i}"] * params[f"r{i}"] ** 2
                         for i in (1, 2, 3)], dtype=float)
        c.params = dict(params)
        return c

    def closure(self, q: FloatArray, c: Any) -> tuple[FloatArray, FloatArray]:
        a = np.array(_gen.closure(_floats(q), c.p))
        return a[:2], a[2:].reshape(2, 5)

    def closure_flat(self, q: ArrayLike, c: Any) -> list[float]:
        return _gen.closure(_floats(q), c.p)

    def dynamics_terms(self, q: FloatArray, qd: FloatArray, c: Any
                       ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        a = np.array(_gen.dynamics_terms(_floats(q), _floats(qd), c.p))
        return (a[:25].reshape(5, 5), a[25:50].reshape(5, 5),
                a[50:65].reshape(5, 3), a[65:].reshape(2, 5))

    def transmission(self, c: Any) -> tuple[FloatArray, FloatArray, FloatArray]:
        return c.k, c.d, c.ir

    def dependent_start(self, qp: FloatArray, c: Any, branch: float
                        ) -> Optional[FloatArray]:
        """Closed-form ``q_s`` (circle intersection), wrapped to [-pi, pi).

        Makes the plant's dependent joints a function of ``q_p`` alone;
        ``None`` where the closed form has no solution (Newton then reports
        why).
        """
        try:
            return _closure_closed_form(qp.tolist(), c, branch)
        except (AssemblyError, SingularConfigurationError):
            return None

    def mass_matrix(self, q: FloatArray, c: Any) -> FloatArray:
        return np.array(_gen.mass_matrix(_floats(q), c.p)).reshape(5, 5)

    def gravity_vector(self, q: FloatArray, c: Any) -> FloatArray:
        return np.array(_gen.gravity_vector(_floats(q), c.p))

    def potential_energy(self, q: FloatArray, c: Any) -> float:
        return float(_gen.gravity_potential(_floats(q), c.p)[0])


def _joint_array(q):
    """`q` as a finite float array ``(..., 5)`` of open-tree angles."""
    try:
        q = np.asarray(q, dtype=float)
    except (TypeError, ValueError) as exc:
        raise SDREArgumentError(
            f"q must be real joint angles; received {type(q).__name__} "
            f"({exc})") from None
    if q.ndim == 0 or q.shape[-1] != 5:
        raise SDREDimensionError(
            f"q must have the 5 open-tree joint angles "
            f"{list(RRR2Model.joint_names)} along its last axis; received "
            f"shape {q.shape}")
    if not np.isfinite(q).all():
        raise SDREArgumentError(
            f"q must be finite; {int(np.sum(~np.isfinite(q)))} entries are "
            f"NaN or inf")
    return q


_KERNELS = None


def _kernels():
    """:mod:`sdrectl.plants._rrr2_numba`, imported at first use (it imports
    numba); a ``from . import`` in a method costs a call of importlib's
    ``_handle_fromlist`` at every control step."""
    global _KERNELS
    if _KERNELS is None:
        from . import _rrr2_numba
        _KERNELS = _rrr2_numba
    return _KERNELS


def _floats(v):
    """Python floats for the generated code (much faster than numpy scalars)."""
    return v.tolist() if isinstance(v, np.ndarray) else [float(t) for t in v]


def _wrap(a):
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


def _closure_closed_form(qp, c, branch):
    """q_s by circle intersection (S at a5 from R and a4 from N)."""
    t1, t2, t3 = qp
    Rx = c.a1 * math.cos(t1) + c.a3 * math.cos(t1 + t3)
    Ry = c.a1 * math.sin(t1) + c.a3 * math.sin(t1 + t3)
    Nx = c.b1 + c.a2 * math.cos(t2)
    Ny = c.a2 * math.sin(t2)
    dx, dy = Rx - Nx, Ry - Ny
    d2 = dx * dx + dy * dy
    d = math.sqrt(d2)
    # angle at N between NR and NS
    cs = (c.a4 ** 2 + d2 - c.a5 ** 2) / (2 * c.a4 * d)
    if abs(cs) > 1:
        raise AssemblyError(
            f"q_p = {np.array2string(np.asarray(qp), precision=6)} cannot be "
            f"assembled: |NR| = {d:.6f} m, links NS = {c.a4} m and RS = "
            f"{c.a5} m cannot meet (closure residual > 0)")
    base = math.atan2(dy, dx)
    out = []
    for sg in (1.0, -1.0):
        th24 = base + sg * math.acos(cs)
        Sx, Sy = Nx + c.a4 * math.cos(th24), Ny + c.a4 * math.sin(th24)
        th135 = math.atan2(Sy - Ry, Sx - Rx)
        if math.copysign(1.0, math.sin(th24 - th135)) == branch:
            return np.array([_wrap(th24 - t2), _wrap(th135 - t1 - t3)])
        out.append((th24, th135))
    raise SingularConfigurationError(  # pragma: no cover - degenerate
        "closure solution on the requested branch not found")


class Elastic2RRR(ElasticJointPKM):
    """The elastic-joint 2-RRR plant; create it with :func:`elastic_2rrr`.

    Adds the kinematics of Eqs. (35)-(40) and (92)-(103) to
    :class:`~sdrectl.plants.ElasticJointPKM`, and a compiled evaluation of
    ``A(x)``, ``B(x)`` (see `compiled`).

    Parameters
    ----------
    *args, **kwargs
        As for :class:`~sdrectl.plants.ElasticJointPKM`.
    compiled : bool or None, optional
        Evaluate :meth:`sdc_matrices` (hence the dynamics) with the numba
        kernel of :mod:`sdrectl.plants._rrr2_numba`: about 10 µs instead of
        about 190 µs per state, equal to the Python path to ~1e-15
        relative.  ``None`` (default) uses it if numba is installed and
        the environment variable ``SDRECTL_COMPILED`` is not ``0``.  The
        first call on a machine compiles it (about 12 s of CPU), later
        processes load it from numba's cache (about 0.4 s); see
        :func:`sdrectl.plants._rrr2_numba.precompile`.  States the
        kernel cannot evaluate (a drive singularity, the other branch, the
        gravity SDC's excluded angles) go to the Python path, which raises
        the documented error.
    """

    def __init__(self, *args: Any, compiled: Optional[bool] = None, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        if compiled is None:
            compiled = COMPILED_DEFAULT
        elif compiled and not HAVE_NUMBA:
            raise SDREArgumentError(
                missing_message("numba", "fast", "compiled=True"))
        self.compiled = bool(compiled)

    def sdc_matrices(self, x: FloatArray, params: dict[str, Any]) -> Any:
        """``(A(x), B(x), C(x))``; compiled when :attr:`compiled` is set."""
        if self.compiled:
            c = self._consts(params)
            A = c.A0.copy()
            _rrr2_numba = _kernels()
            status = _rrr2_numba.sdc_rows(
                np.ascontiguousarray(x, dtype=float), c.model.p, c.model.geo,
                c.k, c.d, self._branch, self._NEWTON_TOL, self.newton_maxiter,
                self.cond_max, self.angle_min, self.gravity_sdc == "norm", A)
            if status == _rrr2_numba.OK:
                return A, c.B.copy(), self._eye_x.copy()
        return super().sdc_matrices(x, params)

    def _zoh_step(self, method: str, x: FloatArray, u: FloatArray, h: float,
                  substeps: int, params: dict[str, Any]) -> Optional[FloatArray]:
        """`substeps` integrator steps from `x` with `u` held, compiled.

        Used by :func:`sdrectl.discretize`: the whole sample in one call of
        :func:`sdrectl.plants._rrr2_numba.rk4_kernel` (the four stages'
        dependent-joint Newton, SDC and ``A(x) x + B u``), equal to the
        Python stages to rounding.  ``None`` when the compiled path is off,
        for another method than ``'rk4'``, or when a stage is a state the
        kernel does not evaluate; the caller then takes the Python stages,
        which raise the documented error (or evaluate the state).
        """
        if not self.compiled or method != "rk4":
            return None
        _rrr2_numba = _kernels()
        c = self._consts(params)
        out = np.empty(x.size)
        status = _rrr2_numba.rk4_kernel(
            x, u, h, substeps, c.model.p, c.model.geo, c.k, c.d, c.A0, c.B,
            self._branch, self._NEWTON_TOL, self.newton_maxiter,
            self.cond_max, self.angle_min, self.gravity_sdc == "norm", out)
        return out if status == _rrr2_numba.OK else None

    def _c(self, params):
        return self._consts(self._user_params(params)).model

    # --- kinematics ---------------------------------------------------
    def forward_kinematics(self, q: ArrayLike, params: Params = None) -> FloatArray:
        """Pose ``(x_P [m], y_P [m], θ135 [rad])`` of Eqs. (92)-(94).

        `q` is ``(..., 5)`` (vectorised over leading axes).

        Examples
        --------
        >>> import numpy as np
        >>> from sdrectl.plants import elastic_2rrr
        >>> plant = elastic_2rrr()
        >>> q0 = plant.initial_configuration()
        >>> np.round(np.degrees(q0[3:]), 2)
        array([ 51.44, -29.27])
        >>> xp, yp, th = plant.forward_kinematics(q0)
        >>> round(float(xp), 4), round(float(yp), 4), round(float(np.degrees(th)), 2)
        (0.2435, 0.8823, 15.73)
        """
        c = self._c(params)
        q = _joint_array(q)
        t1, t3, t5 = q[..., 0], q[..., 2], q[..., 4]
        t13, t135 = t1 + t3, t1 + t3 + t5
        xp = c.a1 * np.cos(t1) + c.a3 * np.cos(t13) + c.b5 * np.cos(t135 + c.gamma)
        yp = c.a1 * np.sin(t1) + c.a3 * np.sin(t13) + c.b5 * np.sin(t135 + c.gamma)
        return np.stack([xp, yp, t135], axis=-1)

    def task_pose(self, x: ArrayLike, params: Params = None) -> FloatArray:
        """Pose ``[x_P, y_P, θ135]`` at state (or ``q_p``) `x`."""
        return self.forward_kinematics(self.full_configuration(x, params), params)

    def _task_poses(self, X: ArrayLike) -> FloatArray:
        """Poses ``(3, N)`` of the states ``X (12, N)`` (a run's columns).

        :meth:`task_pose` of each column, with the dependent joints from
        the compiled kernel when :attr:`compiled` is set (the Python Newton
        for any state it does not evaluate) and one vectorised
        :meth:`forward_kinematics`.
        """
        X = np.asarray(X, dtype=float)
        Q = np.empty((X.shape[1], 5))
        if self.compiled:
            from . import _rrr2_numba
            c = self._consts(self._user_params(None))
            W, Jsi, qd = np.empty((5, 3)), np.empty((2, 2)), np.empty(5)
            args = (c.model.p, c.model.geo, self._branch, self._NEWTON_TOL,
                    self.newton_maxiter, self.cond_max)
            rows = np.ascontiguousarray(X.T)        # the states, contiguous
            finite = np.isfinite(rows).all(axis=1)
            for i in range(X.shape[1]):
                x = rows[i]
                if not finite[i] or _rrr2_numba._assembly_kernel(
                        x, *args, Q[i], W, Jsi, qd) != _rrr2_numba.OK:
                    Q[i] = self.full_configuration(x)
        else:
            for i in range(X.shape[1]):
                Q[i] = self.full_configuration(X[:, i])
        return self.forward_kinematics(Q).T

    def task_jacobian(self, q: ArrayLike, params: Params = None) -> FloatArray:
        """Manipulator Jacobian ``J_m (3, 5)`` of Eqs. (95)-(103)."""
        c = self._c(params)
        t1, t3, t5 = self._check_q(q)[[0, 2, 4]].tolist()
        t13, t135g = t1 + t3, t1 + t3 + t5 + c.gamma
        s1, s13, sg = math.sin(t1), math.sin(t13), math.sin(t135g)
        c1, c13, cg = math.cos(t1), math.cos(t13), math.cos(t135g)
        return np.array([
            [-c.a1 * s1 - c.a3 * s13 - c.b5 * sg, 0.0,
             -c.a3 * s13 - c.b5 * sg, 0.0, -c.b5 * sg],
            [c.a1 * c1 + c.a3 * c13 + c.b5 * cg, 0.0,
             c.a3 * c13 + c.b5 * cg, 0.0, c.b5 * cg],
            [1.0, 0.0, 1.0, 0.0, 1.0]])

    J_m = task_jacobian

    def task_rate(self, x: ArrayLike, params: Params = None) -> FloatArray:
        """Pose rate ``L̇ = J_m q̇`` (Eq. 36) at state `x`."""
        q = self.full_configuration(x, params)
        return self.task_jacobian(q, params) @ self.full_velocity(x, params)

    def constraint_jacobian(self, q: ArrayLike, params: Params = None) -> FloatArray:
        """Constraint Jacobian ``J (2, 5)`` of Eqs. (82)-(91)."""
        return self.model.closure(self._check_q(q), self._c(params))[1]

    def inverse_kinematics(self, pose: ArrayLike, branch: Optional[tuple[int, int]] = None,
                           params: Params = None) -> FloatArray:
        """All five joint angles [rad] placing the platform at `pose`.

        Parameters
        ----------
        pose : (3,) array_like
            ``[x_P (m), y_P (m), θ135 (rad)]``.
        branch : (int, int), optional
            Signs of ``(θ3, θ4)``, i.e. the working modes of the chains
            K-M-R and L-N-S.  Default ``(-1, +1)``, the paper's initial
            configuration (θ3 = -90°, θ4 = 51.44°).

        Raises
        ------
        AssemblyError
            If the pose is outside the workspace.
        SDREDimensionError, SDREArgumentError
            If `pose` does not have 3 entries, or has NaN or inf entries.

        Examples
        --------
        >>> import numpy as np
        >>> from sdrectl.plants import elastic_2rrr
        >>> plant = elastic_2rrr()
        >>> q = plant.inverse_kinematics([0.25, 0.90, np.radians(15)])
        >>> np.allclose(plant.forward_kinematics(q), [0.25, 0.90, np.radians(15)])
        True
        """
        c = self._c(params)
        pair = (-1, 1) if branch is None else branch
        if not (isinstance(pair, (tuple, list, np.ndarray)) and len(pair) == 2
                and all(not isinstance(v, (bool, np.bool_)) and v in (-1, 1)
                        for v in pair)):
            raise SDREArgumentError(
                f"branch must be a pair of signs (+-1, +-1) for (theta3, "
                f"theta4); received {branch!r}")
        s13, s24 = pair
        xp, yp, th = _finite_vector(
            pose, 3, "pose [x_P (m), y_P (m), theta135 (rad)]").tolist()
        Rx = xp - c.b5 * math.cos(th + c.gamma)
        Ry = yp - c.b5 * math.sin(th + c.gamma)
        Sx, Sy = Rx + c.a5 * math.cos(th), Ry + c.a5 * math.sin(th)

        def two_link(px, py, l1, l2, sign, label):
            d2 = px * px + py * py
            cc = (d2 - l1 * l1 - l2 * l2) / (2 * l1 * l2)
            if abs(cc) > 1:
                raise AssemblyError(
                    f"pose {np.array2string(np.asarray(pose, float), precision=6)}"
                    f" is outside the workspace: chain {label} would need a "
                    f"reach of {math.sqrt(d2):.6f} m, available "
                    f"[{abs(l1 - l2):.6f}, {l1 + l2:.6f}] m")
            b = sign * math.acos(cc)
            a = math.atan2(py, px) - math.atan2(l2 * math.sin(b),
                                                l1 + l2 * math.cos(b))
            return float(_wrap(a)), b

        t1, t3 = two_link(Rx, Ry, c.a1, c.a3, s13, "K-M-R")
        t2, t4 = two_link(Sx - c.b1, Sy, c.a2, c.a4, s24, "L-N-S")
        t5 = float(_wrap(th - t1 - t3))
        return np.array([t1, t2, t3, t4, t5])

    def joint_velocity(self, q: ArrayLike, pose_rate: ArrayLike, params: Params = None
                       ) -> FloatArray:
        """Joint rates ``q̇ = J_c^{-1} [0; L̇]`` of Eqs. (38)-(40).

        Raises
        ------
        SingularConfigurationError
            At a kinematic singularity (``J_c`` ill-conditioned).
        SDREDimensionError, SDREArgumentError
            If `q` (5 entries) or `pose_rate` (3) has the wrong length or
            NaN or inf entries.
        """
        q = self._check_q(q)
        rate = _finite_vector(pose_rate, 3, "pose_rate [dx_P (m/s), dy_P "
                              "(m/s), dtheta135 (rad/s)]")
        Jc = np.vstack([self.constraint_jacobian(q, params),
                        self.task_jacobian(q, params)])
        cond = np.linalg.cond(Jc, 1)
        if not cond <= self.cond_max:
            err = SingularConfigurationError(
                f"kinematic singularity: J_c = [J; J_m] has 1-norm condition "
                f"number {cond:.3e} > cond_max = {self.cond_max:.1e} at q = "
                f"{np.array2string(np.degrees(q), precision=4)} deg")
            err.cond, err.configuration = float(cond), q.copy()
            raise err
        h = np.concatenate([np.zeros(2), rate])
        return np.linalg.solve(Jc, h)

    # --- paper's initial configuration -------------------------------
    def initial_configuration(self, q_p: Optional[ArrayLike] = None,
                              params: Params = None) -> FloatArray:
        """Full configuration for actuated angles `q_p` (default the
        paper's 135°, 85°, -90°) on the reference assembly branch."""
        qp = PAPER_INITIAL_QP if q_p is None else _finite_vector(q_p, 3, "q_p")
        return self.full_configuration(qp, params)

    def initial_state(self, preload: str = "static", q_p: Optional[ArrayLike] = None,
                      params: Params = None) -> FloatArray:
        """Rest state at `q_p` (default the paper's initial angles).

        Parameters
        ----------
        preload : {'static', 'none'}
            ``'static'`` (default): springs preloaded so that the robot is
            in static equilibrium, ``phi = q_p + K^{-1} tau_g`` (it stays at
            rest under the holding torque ``tau_g``).  ``'none'``:
            ``phi = q_p``, undeflected springs (the links sag when released).

        Examples
        --------
        >>> from sdrectl.plants import elastic_2rrr
        >>> plant = elastic_2rrr()
        >>> x0 = plant.initial_state()
        >>> x0.shape, plant.state_labels[:3]
        ((12,), ['theta1', 'theta2', 'theta3'])
        """
        qp = PAPER_INITIAL_QP if q_p is None else _finite_vector(q_p, 3, "q_p")
        if preload == "static":
            return self.static_equilibrium(qp, params)[0]
        if preload == "none":
            x = np.zeros(12)
            x[:3] = qp
            x[6:9] = qp
            return x
        raise SDREArgumentError(
            f"preload must be 'static' or 'none'; received {preload!r}")

    # --- independent reference formulation ---------------------------
    def dae(self, params: Params = None, baumgarte: tuple[float, float] = (0.0, 0.0)
            ) -> LagrangeDAE:
        """Independent Lagrange-multiplier model (:mod:`sdrectl.plants.dae`)
        with the same parameters, built from the geometry only."""
        return rrr2_dae(self._user_params(params), baumgarte=baumgarte)


def rrr2_dae(params: Params = None, baumgarte: tuple[float, float] = (0.0, 0.0)
             ) -> LagrangeDAE:
    """The 2-RRR as a :class:`~sdrectl.plants.dae.LagrangeDAE`.

    Built from the geometry of Fig. 1 as planar rigid bodies (projected
    Newton-Euler), sharing no code with the symbolic model.
    """
    p = dict(RRR2_DEFAULTS)
    if params:
        p.update(params)
    m = 5
    a1, a2, a3, a4, a5 = (p[f"a{i}"] for i in range(1, 6))
    kap = p["kappa"]
    O = (0.0, 0.0)
    L = (p["b1"], 0.0)
    bodies = [
        PlanarBody(p["m1"], p["I1zz"], PlanarPoint(O, [(a1 / 2, [0], 0)], m), [0], m, "1"),
        PlanarBody(p["m3"], p["I3zz"], PlanarPoint(O, [(a1, [0], 0), (a3 / 2, [0, 2], 0)], m),
                   [0, 2], m, "3"),
        PlanarBody(p["m5"], p["I5zz"], PlanarPoint(
            O, [(a1, [0], 0), (a3, [0, 2], 0), (p["c5"], [0, 2, 4], kap)], m),
            [0, 2, 4], m, "5"),
        PlanarBody(p["m3A"], p["I3zzA"], PlanarPoint(O, [(a1, [0], 0)], m), [0], m, "3A"),
        PlanarBody(p["m2"], p["I2zz"], PlanarPoint(L, [(a2 / 2, [1], 0)], m), [1], m, "2"),
        PlanarBody(p["m4"], p["I4zz"], PlanarPoint(L, [(a2, [1], 0), (a4 / 2, [1, 3], 0)], m),
                   [1, 3], m, "4"),
    ]
    S1 = PlanarPoint(O, [(a1, [0], 0), (a3, [0, 2], 0), (a5, [0, 2, 4], 0)], m)
    S2 = PlanarPoint(L, [(a2, [1], 0), (a4, [1, 3], 0)], m)
    tree = PlanarOpenTree(bodies, [S1 - S2], m, p["g"])
    k = [p[f"k{i}"] for i in (1, 2, 3)]
    d = [p[f"d{i}"] for i in (1, 2, 3)]
    ir = [p[f"Ir{i}"] * p[f"r{i}"] ** 2 for i in (1, 2, 3)]
    return LagrangeDAE(tree, [0, 1, 2], k, d, ir, baumgarte=baumgarte)


def elastic_2rrr(params: Params = None, *, q_p0: Optional[ArrayLike] = None,
                 branch: int = 1, gravity_sdc: str = "paper", name: str = "rrr2",
                 **kwargs: Any) -> "Elastic2RRR":
    """The paper's elastic-joint 2-RRR manipulator as an SDC plant.

    Parameters
    ----------
    params : dict, optional
        Overrides of :data:`RRR2_DEFAULTS` (see the module docstring for keys
        and units).  Unknown keys raise :class:`~sdrectl.SDREArgumentError`.
    q_p0 : (3,) array_like, optional
        Actuated angles [rad] of the reference configuration fixing the
        assembly branch (default the paper's 135°, 85°, -90°).
    branch : {+1, -1}
        Sign of ``det J_s = a4 a5 sin(θ24 - θ135)`` of the assembly mode
        (``+1`` is the paper's).
    gravity_sdc : {'paper', 'norm'}
        Gravity SDC factorisation (see :mod:`sdrectl.plants.pkm`).
    name : str
        System name.
    **kwargs
        ``angle_min``, ``cond_max``, ``assembly_tol``, ``newton_maxiter``,
        ``states``, ``inputs``, ``outputs`` of
        :class:`~sdrectl.plants.ElasticJointPKM` (validated there), and
        ``compiled`` of :class:`Elastic2RRR`.

    Returns
    -------
    Elastic2RRR

    Examples
    --------
    >>> import numpy as np, control as ct
    >>> from sdrectl.plants import elastic_2rrr
    >>> plant = elastic_2rrr()
    >>> plant.nstates, plant.ninputs, plant.input_labels
    (12, 3, ['tau1', 'tau2', 'tau3'])
    >>> x0 = plant.initial_state()
    >>> A, B, C = plant.sdc(x0)
    >>> A.shape, B.shape
    ((12, 12), (12, 3))
    >>> u0 = plant.gravity_torques(x0)
    >>> bool(np.max(np.abs(plant.dynamics(0, x0, u0))) < 1e-9)
    True
    """
    model = RRR2Model()
    full = dict(RRR2_DEFAULTS)
    if params is not None and not isinstance(params, dict):
        raise SDREArgumentError(
            f"params must be a dict of parameter values; received "
            f"{type(params).__name__}")
    if params:
        bad = sorted(set(params) - set(RRR2_DEFAULTS))
        if bad:
            raise SDREArgumentError(
                f"unknown parameter(s) {bad} for the 2-RRR; valid keys are "
                f"{sorted(RRR2_DEFAULTS)}")
        full.update(params)
    model.validate(full)
    if isinstance(branch, bool) or branch not in (1, -1):
        raise SDREArgumentError(f"branch must be +1 or -1; received {branch!r}")
    qp = PAPER_INITIAL_QP if q_p0 is None else _finite_vector(
        q_p0, 3, "q_p0, the actuated angles [rad] of the reference "
        "configuration,")
    qs = _closure_closed_form(qp, model.constants(full), float(branch))
    q0 = np.concatenate([qp, qs])
    return Elastic2RRR(model, q0, params=params, gravity_sdc=gravity_sdc,
                       name=name, **kwargs)


def initial_pose_readings(params: Params = None) -> dict[str, Any]:
    """Pose of the paper's initial configuration under alternative readings.

    Returns a dict ``reading -> (x_P, y_P, θ135 [deg])`` used to document
    item 6 of the module's errata (``docs/errata.md``, E5): none reproduces
    the printed (0.2501, 0.8729, 13.54°).
    """
    p = dict(RRR2_DEFAULTS)
    if params:
        p.update(params)
    plant = elastic_2rrr(p)
    q = plant.initial_configuration()
    t1, t3, t5 = q[0], q[2], q[4]
    t13, t135 = t1 + t3, t1 + t3 + t5
    a1, a3, a5, b5, g = p["a1"], p["a3"], p["a5"], p["b5"], p["gamma"]
    R = np.array([a1 * math.cos(t1) + a3 * math.cos(t13),
                  a1 * math.sin(t1) + a3 * math.sin(t13)])
    S = R + a5 * np.array([math.cos(t135), math.sin(t135)])

    def e(a):
        return np.array([math.cos(a), math.sin(a)])

    out = {
        "Eqs. 92-94 as printed": (*(R + b5 * e(t135 + g)), math.degrees(t135)),
        "gamma -> -gamma": (*(R + b5 * e(t135 - g)), math.degrees(t135)),
        "P measured from S": (*(S + b5 * e(t135 + math.pi - g)), math.degrees(t135)),
        "P from S, -gamma": (*(S + b5 * e(t135 + math.pi + g)), math.degrees(t135)),
        "printed rounded angles (51.44, -29.27)": None,
    }
    qr = np.radians([135, 85, -90, 51.44, -29.27])
    out["printed rounded angles (51.44, -29.27)"] = tuple(
        plant.forward_kinematics(qr) * [1, 1, 180 / math.pi])
    out["orientation = angle of RP"] = (*(R + b5 * e(t135 + g)),
                                       math.degrees(t135 + g))
    return out


def precompile_for_workers(jobs, ntasks):
    """Compile the 2-RRR's numba kernels here if workers are about to start.

    So that worker processes load numba's cache instead of each compiling
    the kernels (about 100 s of CPU per process on a fresh machine).  Does
    nothing when the compiled path is off (numba missing or
    ``SDRECTL_COMPILED=0``), when the work runs in this process anyway,
    or when numba's cache is known to hold them already
    (:mod:`sdrectl._kernel_cache`, written here and by ``sdrectl
    precompile``).
    """
    from .._linalg import COMPILED_DEFAULT
    if COMPILED_DEFAULT and jobs > 1 and ntasks > 1:
        import importlib
        from .._kernel_cache import PRECOMPILE_GROUPS, is_warm, mark_warm
        if is_warm():           # the workers load them from the cache
            return
        for _, module, entry in PRECOMPILE_GROUPS:
            getattr(importlib.import_module(module), entry)()
        mark_warm()
