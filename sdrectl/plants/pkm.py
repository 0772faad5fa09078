r"""Generic elastic-joint parallel kinematic machine (paper Section 2).

A closed-chain robot is cut open into an *open tree* with ``m`` joint
angles ``q = [q_p; q_s]`` (``n`` actuated, ``m - n`` dependent) and
``m - n`` loop-closure constraints ``psi(q) = 0`` (Eq. 4) with Jacobian
``J = [J_p, J_s]`` (Eqs. 5, 6, 14).  Each actuated joint is driven through a
torsional spring ``k_i`` and damper ``d_i`` by a rotor of reflected inertia
``I_i^r r_i^2`` (Eqs. 3, 8-13).

:class:`ElasticJointPKM` turns any such open tree (an :class:`OpenTreeModel`)
into a :class:`sdrectl.SDRESystem` with the paper's state
``x = [q_p, qdot_p, phi, phidot]`` (Eq. 32, ``4n`` states) and SDC matrices
``A(x)``, ``B(x)`` of Eqs. (26)-(34).

Elimination of the multipliers (Eqs. 15-25)
-------------------------------------------
With ``S = -J_s^{-1} J_p`` and the velocity map ``W = [I; S]`` (Eq. 15,
``qdot = W qdot_p``), Eq. (16) is ``qddot = W qddot_p + Wdot qdot_p`` with
``Wdot = [0; -J_s^{-1} Jdot W]``.  Because ``J W = 0``, pre-multiplying
Eq. (7) by ``W^T`` removes ``J^T lambda`` and gives Eq. (22) with

.. math::

    N = W^T M W, \qquad
    V = W^T (M \dot W + C W) + D, \qquad
    E = K + W^T G .

Expanding the products reproduces Eqs. (23), (24) and (25) term by term
(``W^T = [I, -J_p^T J_s^{-T}]``), so the paper's formulas are correct; the
``W^T(...)W`` form is used here because it is shorter, makes ``N``
symmetric positive definite by construction and needs one inverse of
``J_s`` only.  The rotor equations (8) are unchanged, and Eqs. (27)-(30)
give (``C_T = 0``, ``D_T = (I^r)^{-1}``)::

    A = [[0,        I,        0,         0       ],
         [-N⁻¹E,   -N⁻¹V,     N⁻¹K,      N⁻¹D    ],
         [0,        0,        0,         I       ],
         [Iʳ⁻¹K,    Iʳ⁻¹D,   -Iʳ⁻¹K,    -Iʳ⁻¹D   ]]
    B = [0; 0; 0; Iʳ⁻¹]

Gravity SDC
-----------
The gravity vector ``g(q) = dV/dq`` does not vanish at ``q_p = 0``, so an
exact SDC ``g = G(q) q_p`` must divide by something.  The model supplies
``g`` split into ``n`` columns (``g = Gsplit @ ones``); with
``gravity_sdc='paper'`` (default, Eqs. 76-81) column ``j`` is divided by
``q_p[j]``, and :class:`~sdrectl.SDCDomainError` is raised when
``|q_p[j]| < angle_min`` for a column that is not identically zero.  With
``gravity_sdc='norm'`` the division-free-per-joint alternative
``G = g q_p^T / (q_p^T q_p)`` is used; it is singular only at ``q_p = 0``.

Validation
----------
The options ``angle_min``, ``assembly_tol`` (finite, > 0), ``cond_max``
(finite, >= 1) and ``newton_maxiter`` (int >= 1) are checked when the plant
is built, and the reduced mass matrix ``N`` must be positive definite at
the reference configuration (for every parameter set used), so a robot
without masses is rejected with that reason instead of a singular-matrix
error.  A NaN or inf joint angle or state is an
:class:`~sdrectl.SDREArgumentError` naming the argument, never reported as
a drive singularity.

Pickling and threads
--------------------
Plants pickle (they hold the model, plain parameter dicts and arrays), and
a round trip reproduces ``dynamics`` and ``sdc`` bit for bit.  Besides
python-control's stored parameters (see :mod:`sdrectl.system`), a plant
caches two things between calls: the constants of the last parameter set,
replaced as one tuple so that concurrent calls with different parameter
sets never mix one set's key with another's constants; and the Newton warm
start and memo of the dependent joints, whose sharing between threads is
described in the Notes of :class:`ElasticJointPKM`.
"""

from typing import Any, Mapping, Optional

import numpy as np

from ..exceptions import (AssemblyError, SDCDomainError, SDREArgumentError,
                          SDREDimensionError, SingularConfigurationError)
from .._typing import ArrayLike, FloatArray, Params, Signals
from ..system import SDC, SDRESystem, _finite_vector

__all__ = ["OpenTreeModel", "ElasticJointPKM"]


class OpenTreeModel:
    """Interface of an open-tree model used by :class:`ElasticJointPKM`.

    Subclasses describe one robot.  All methods receive ``c``, the object
    returned by :meth:`constants` for the current parameter values (it is
    computed once per parameter set and cached by the plant).

    Attributes
    ----------
    joint_names : tuple of str
        Names of the ``m`` open-tree joints ``q``.
    actuated : tuple of int
        Indices of the ``n`` actuated joints ``q_p`` in ``q``.
    param_defaults : dict
        Default values of every parameter (plain floats).
    param_units : dict
        Unit and description of every parameter, for documentation.
    inertia_params : tuple of str
        Names of the mass and inertia parameters (quoted when the reduced
        mass matrix is singular); optional.
    """

    joint_names: tuple[str, ...] = ()
    actuated: tuple[int, ...] = ()
    param_defaults: dict[str, float] = {}
    param_units: dict[str, str] = {}
    inertia_params: tuple[str, ...] = ()

    def constants(self, params: Mapping[str, float]) -> Any:
        """Precompute whatever the other methods need from `params`."""
        raise NotImplementedError

    def closure(self, q: FloatArray, c: Any) -> tuple[FloatArray, FloatArray]:
        """Closure residual ``psi (m-n,)`` and Jacobian ``J (m-n, m)``."""
        raise NotImplementedError

    def closure_flat(self, q: ArrayLike, c: Any) -> list[float]:
        """Closure as one flat sequence ``[psi..., J row-major...]``.

        `q` may be a list of floats.  Override for speed (used by the Newton
        solver when there are two dependent joints); the default calls
        :meth:`closure`.
        """
        psi, J = self.closure(np.asarray(q, dtype=float), c)
        return list(np.asarray(psi, float).ravel()) + \
            list(np.asarray(J, float).ravel())

    def dynamics_terms(self, q: FloatArray, qd: FloatArray, c: Any
                       ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """``(M (m, m), C (m, m), Gsplit (m, n), Jdot (m-n, m))``.

        ``C`` is an SDC Coriolis matrix (``C qd`` equals the Coriolis and
        centrifugal vector); ``Gsplit @ ones(n)`` is the gravity vector;
        column ``j`` of ``Gsplit`` is divided by ``q_p[j]`` in the paper's
        gravity SDC.
        """
        raise NotImplementedError

    def transmission(self, c: Any) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Diagonals ``(k, d, Ir)`` of ``K``, ``D`` and ``I^r`` (Eq. 13,
        rotor inertia times gear ratio squared), each ``(n,)``."""
        raise NotImplementedError

    def mass_matrix(self, q: FloatArray, c: Any) -> FloatArray:
        """Open-tree mass matrix ``M(q)``."""
        return self.dynamics_terms(q, np.zeros_like(q), c)[0]

    def gravity_vector(self, q: FloatArray, c: Any) -> FloatArray:
        """Gravity vector ``dV/dq``."""
        return self.dynamics_terms(q, np.zeros_like(q), c)[2].sum(axis=1)

    def potential_energy(self, q: FloatArray, c: Any) -> float:
        """Gravitational potential energy [J]."""
        raise NotImplementedError

    def validate(self, params: Mapping[str, Any]) -> None:
        """Raise :class:`~sdrectl.SDREArgumentError` for invalid values."""

    def dependent_start(self, qp: FloatArray, c: Any, branch: float
                        ) -> Optional[FloatArray]:
        """A deterministic starting guess for the dependent joints, or None.

        Return ``q_s`` (``(m - n,)``) close to the closure solution at the
        actuated angles `qp` on the assembly branch `branch` (the sign of
        ``det J_s``), computed from `qp` alone (e.g. a closed-form inverse).
        Newton's method then polishes it, so the dependent joints, and every
        matrix built from them, are a function of `qp` only.  The default
        ``None`` makes the plant warm-start Newton from its last solution,
        which is faster to write but leaves a history dependence at rounding
        level (see :class:`ElasticJointPKM`, Notes).
        """
        return None


def _index(idx):
    """Slice if `idx` is contiguous (faster indexing), else an index array."""
    idx = np.asarray(idx, dtype=int)
    if idx.size and np.all(np.diff(idx) == 1):
        return slice(int(idx[0]), int(idx[-1]) + 1)
    return idx


def _inv_det(Js):
    """Inverse, determinant and 1-norm condition number of a small matrix.

    Closed form for 1x1 and 2x2 (the common cases; numpy's LAPACK calls
    cost several microseconds each), LAPACK otherwise.  A singular matrix
    gives an infinite condition number and a NaN inverse.
    """
    k = Js.shape[0]
    if k == 2:
        (a, b), (c, d) = Js.tolist()
        det = a * d - b * c
        if det == 0.0:
            return np.full((2, 2), np.nan), 0.0, float("inf")
        inv = np.array([[d, -b], [-c, a]]) / det
        # ||Js^-1||_1 = ||Js||_inf / |det| for a 2x2 matrix
        n1 = max(abs(a) + abs(c), abs(b) + abs(d))
        ninf = max(abs(a) + abs(b), abs(c) + abs(d))
        return inv, det, n1 * ninf / abs(det)
    if k == 1:
        a = float(Js[0, 0])
        if a == 0.0:
            return np.full((1, 1), np.nan), 0.0, float("inf")
        return np.array([[1.0 / a]]), a, 1.0
    try:
        inv = np.linalg.inv(Js)
    except np.linalg.LinAlgError:
        return np.full(Js.shape, np.nan), 0.0, float("inf")
    cond = np.abs(Js).sum(axis=0).max() * np.abs(inv).sum(axis=0).max()
    return inv, float(np.linalg.det(Js)), float(cond)


def _real_option(value, name, *, lower, closed=False, upper=None,
                 meaning=""):
    """`value` as a float in ``(lower, upper)`` (``[lower, ...)`` if
    `closed`), or raise naming the option."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(
            value, (int, float, np.integer, np.floating)):
        raise SDREArgumentError(
            f"{name} must be a real number{meaning}; received {value!r} "
            f"({type(value).__name__})")
    v = float(value)
    ok = (v >= lower if closed else v > lower) and \
        (upper is None or v < upper)
    if not (ok and np.isfinite(v)):
        bound = f"{'>=' if closed else '>'} {lower:g}"
        raise SDREArgumentError(
            f"{name} must be finite and {bound}{meaning}; received {value!r}")
    return v


def _count_option(value, name, meaning=""):
    if isinstance(value, (bool, np.bool_)) or \
            not isinstance(value, (int, np.integer)) or value < 1:
        raise SDREArgumentError(
            f"{name} must be an int >= 1{meaning}; received {value!r} "
            f"({type(value).__name__})")
    return int(value)


class _Consts:
    __slots__ = ("model", "k", "d", "ir", "K", "D", "A0", "B", "KD")


class ElasticJointPKM(SDRESystem):
    r"""Elastic-joint parallel robot in SDC form (paper Section 2).

    Parameters
    ----------
    model : OpenTreeModel
        Open tree, constraints and transmissions of the robot.
    q0 : (m,) array_like
        An assembled configuration of the open tree.  It fixes the
        *assembly branch* (sign of ``det J_s``) on which the dependent joints
        are solved, and is the initial warm start of Newton's method.
    params : dict, optional
        Parameter values overriding ``model.param_defaults``; unknown keys
        raise :class:`~sdrectl.SDREArgumentError`.
    gravity_sdc : {'paper', 'norm'}
        Gravity SDC factorisation (see the module docstring).
    angle_min : float
        Smallest ``|q_p[j]|`` [rad] the ``'paper'`` gravity SDC divides by
        (default ``1e-6``); below it :class:`~sdrectl.SDCDomainError`.
    cond_max : float
        Largest 1-norm condition number of ``J_s`` accepted (default
        ``1e4``); above it :class:`~sdrectl.SingularConfigurationError`
        (drive singularity).  Close to a drive singularity the constraint
        forces, hence the accelerations, grow without bound and an adaptive
        integrator stalls (the unheld 2-RRR falling from the paper's start
        took ~1e6 right-hand-side calls to creep from cond 5e4 to 1.4e6), so
        the default is strict; along the paper's trajectory cond(J_s) < 3.
    assembly_tol : float
        Largest closure residual ``max |psi|`` accepted [m] (default
        ``1e-9``).
    states, inputs, outputs, name
        As for :class:`sdrectl.SDRESystem`.  Defaults: states
        ``[<qp names>, d<qp names>, phi1.., dphi1..]``, inputs
        ``tau1..taun`` [Nm], outputs = states.

    Notes
    -----
    The dependent joints ``q_s`` are solved from ``psi(q_p, q_s) = 0`` by
    Newton's method and iterated to full precision (until the step is below
    ``1e-11`` rad or the residual is at rounding level, then one more step).
    Newton starts from :meth:`OpenTreeModel.dependent_start` when the model
    supplies it (the 2-RRR does, in closed form): ``q_s``, and so ``A(x)``,
    ``B(x)`` and the dynamics, are then a function of ``q_p`` alone, bit for
    bit, whatever was evaluated before.  Otherwise Newton is warm-started
    from the last solution (plus the first-order predictor ``S dq_p`` of
    Eq. 15), and the result depends on that history at rounding level
    (about 1e-16 rad in ``q_s``).  The last solution is memoised: the same
    ``q_p`` twice costs no iteration.  The warm-start state and the memo
    are immutable tuples replaced in one assignment, so threads may share
    a plant (or a controller's model); each thread then sees some earlier
    solution as its warm start, which again only matters at rounding level
    for a model without ``dependent_start``.  A solution whose
    ``sign(det J_s)`` differs from that of `q0` (a branch jump) is re-solved
    from `q0`'s ``q_s``; if that fails too, :class:`~sdrectl.AssemblyError`
    is raised.

    Parameters passed through python-control (``params=`` of
    :func:`control.input_output_response`, or an interconnection's
    parameters) are merged as usual; keys that are not parameters of this
    plant are ignored there, since an interconnection hands every
    subsystem the parameters of all of them.  Direct calls (``sdc``,
    ``check_sdc``, ``energy``, ...) reject unknown keys.  Constants derived
    from the parameters are cached and recomputed whenever a value changes.

    Examples
    --------
    Any :class:`OpenTreeModel` will do; here the 2-RRR's:

    >>> import numpy as np
    >>> from sdrectl.plants import ElasticJointPKM, RRR2Model, elastic_2rrr
    >>> q0 = elastic_2rrr().reference_configuration
    >>> pkm = ElasticJointPKM(RRR2Model(), q0, name='pkm')
    >>> pkm.nstates, pkm.input_labels
    (12, ['tau1', 'tau2', 'tau3'])
    >>> np.round(np.degrees(pkm.dependent_joints(q0[:3])), 3)
    array([ 51.437, -29.268])
    >>> x, u = pkm.static_equilibrium(q0[:3])
    >>> bool(np.max(np.abs(pkm.dynamics(0, x, u))) < 1e-9)
    True

    """

    _NEWTON_TOL = 1e-11

    def __init__(self, model: OpenTreeModel, q0: ArrayLike, params: Params = None, *,
                 gravity_sdc: str = "paper", angle_min: float = 1e-6,
                 cond_max: float = 1e4, assembly_tol: float = 1e-9,
                 states: Signals = None, inputs: Signals = None,
                 outputs: Signals = None, name: Optional[str] = None,
                 newton_maxiter: int = 50) -> None:
        self.model = model
        self._m = len(model.joint_names)
        self._n = len(model.actuated)
        m, n = self._m, self._n
        p = np.asarray(model.actuated, dtype=int)
        s = np.setdiff1d(np.arange(m), p)
        self._p_arr, self._s_arr = p, s
        self._p, self._s = _index(p), _index(s)
        self._p_first = bool(np.array_equal(p, np.arange(len(p))))
        self._eye_n = np.eye(len(p))
        if gravity_sdc not in ("paper", "norm"):
            raise SDREArgumentError(
                f"gravity_sdc must be 'paper' or 'norm'; received {gravity_sdc!r}")
        self.gravity_sdc = gravity_sdc
        self.angle_min = _real_option(
            angle_min, "angle_min", lower=0.0,
            meaning=" (smallest |q_p| [rad] the gravity SDC divides by)")
        self.cond_max = _real_option(
            cond_max, "cond_max", lower=1.0, closed=True,
            meaning=" (largest condition number of J_s; cond >= 1 always)")
        self.assembly_tol = _real_option(
            assembly_tol, "assembly_tol", lower=0.0,
            meaning=" (largest closure residual max|psi| [m] accepted)")
        self.newton_maxiter = _count_option(
            newton_maxiter, "newton_maxiter",
            " (Newton iterations for the dependent joints)")
        full = dict(model.param_defaults)
        if params:
            self._check_keys(params)
            full.update(params)
        model.validate(full)
        jn = list(model.joint_names)
        qp_names = [jn[i] for i in p]
        if states is None:
            states = qp_names + ["d" + v for v in qp_names] + \
                [f"phi{i + 1}" for i in range(n)] + \
                [f"dphi{i + 1}" for i in range(n)]
        if inputs is None:
            inputs = [f"tau{i + 1}" for i in range(n)]
        # (params object, copy of its values, constants), replaced as one
        # tuple so that a thread never pairs one set's key with another's
        # constants
        self._cache = (None, None, None)
        super().__init__(params=full, states=states, inputs=inputs,
                         outputs=outputs, name=name)
        if self.nstates != 4 * n or self.ninputs != n:
            raise SDREDimensionError(
                f"an elastic-joint PKM with n={n} actuated joints has {4 * n} "
                f"states and {n} inputs; received {self.nstates} states and "
                f"{self.ninputs} inputs")
        self._qp_memo = None
        self._eye_x = np.eye(4 * n)
        self.set_reference_configuration(q0)

    # ------------------------------------------------------------------
    # parameters
    def _check_keys(self, params):
        if params is None:
            return
        if not isinstance(params, dict):
            raise SDREArgumentError(
                f"params must be a dict; received {type(params).__name__}")
        bad = sorted(set(params) - set(self.model.param_defaults))
        if bad:
            raise SDREArgumentError(
                f"unknown parameter(s) {bad} for {type(self.model).__name__}; "
                f"valid keys are {sorted(self.model.param_defaults)}")

    def _user_params(self, params):
        """Validate user-supplied `params` and merge them over the defaults."""
        self._check_keys(params)
        merged = dict(self.params)
        if params:
            merged.update(params)
        return merged

    def _consts(self, params):
        """Constants for `params`, cached on the parameter values."""
        cache_obj, cache_params, cache_val = self._cache
        if params is cache_obj:
            return cache_val
        try:
            same = params == cache_params
        except (ValueError, TypeError):
            same = False
        if same:
            self._cache = (params, cache_params, cache_val)
            return cache_val
        defaults = self.params
        vals = {k: params.get(k, defaults[k]) for k in self.model.param_defaults}
        self.model.validate(vals)
        mc = self.model.constants(vals)
        k, d, ir = (np.asarray(v, dtype=float).reshape(self._n)
                    for v in self.model.transmission(mc))
        n = self._n
        c = _Consts()
        c.model, c.k, c.d, c.ir = mc, k, d, ir
        c.K, c.D = np.diag(k), np.diag(d)
        c.KD = np.hstack([c.K, c.D])
        A0 = np.zeros((4 * n, 4 * n))
        A0[:n, n:2 * n] = np.eye(n)
        A0[2 * n:3 * n, 3 * n:] = np.eye(n)
        A0[3 * n:, :n] = np.diag(k / ir)                 # B_E
        A0[3 * n:, n:2 * n] = np.diag(d / ir)            # B_V
        A0[3 * n:, 2 * n:3 * n] = -np.diag(k / ir)       # D_E
        A0[3 * n:, 3 * n:] = -np.diag(d / ir)            # D_V
        c.A0 = A0
        B = np.zeros((4 * n, n))
        B[3 * n:] = np.diag(1.0 / ir)
        c.B = B
        if hasattr(self, "_q0"):
            self._check_inertia(self._q0, c)
        self._cache = (params, dict(params), c)
        return c

    # ------------------------------------------------------------------
    # closure
    def set_reference_configuration(self, q0: ArrayLike, params: Params = None) -> None:
        """Set the assembled configuration that fixes the assembly branch.

        Raises
        ------
        AssemblyError
            If ``max |psi(q0)|`` exceeds ``assembly_tol``.
        SingularConfigurationError
            If `q0` is at a drive singularity.
        """
        q0 = _finite_vector(q0, self._m, "q0, the open-tree joint angles,",
                            self.model.joint_names)
        c = self._consts(self._user_params(params))
        psi, J = self.model.closure(q0, c.model)
        res = float(np.max(np.abs(psi)))
        if not res <= self.assembly_tol:
            raise AssemblyError(
                f"configuration q = {np.array2string(q0, precision=6)} is not "
                f"assembled: closure residual max|psi| = {res:.3e} exceeds "
                f"assembly_tol = {self.assembly_tol:.1e}")
        _, det = self._check_cond(J[:, self._s], q0)
        self._check_inertia(q0, c)
        self._q0 = q0.copy()
        self._branch = float(np.sign(det))
        # One immutable tuple each, replaced (never mutated) in one
        # assignment, so that threads sharing the plant never see half of an
        # update: (q_s, q_p, S or None) and (key, q, J, constants).
        self._warm_state = (q0[self._s_arr].copy(), q0[self._p_arr].copy(),
                            None)
        self._qp_memo = None

    @property
    def reference_configuration(self) -> FloatArray:
        """Configuration fixing the assembly branch (copy)."""
        return self._q0.copy()

    def _check_inertia(self, q, c):
        """Raise unless the reduced mass matrix ``N = W^T M W`` (Eq. 23) is
        positive definite at `q` (else the accelerations are undefined)."""
        _, J = self.model.closure(q, c.model)
        J = np.asarray(J, dtype=float)
        Jsi = _inv_det(J[:, self._s])[0]
        W = np.zeros((self._m, self._n))
        W[self._p] = self._eye_n
        W[self._s] = -(Jsi @ J[:, self._p])
        N = W.T @ np.asarray(self.model.mass_matrix(q, c.model), float) @ W
        if not np.isfinite(N).all():
            return          # J_s singular here: reported where it matters
        ev = np.linalg.eigvalsh(0.5 * (N + N.T))
        if ev[-1] > 0 and ev[0] > 1e-12 * ev[-1]:
            return
        keys = getattr(self.model, "inertia_params", ())
        which = f" ({', '.join(keys)})" if keys else ""
        raise SDREArgumentError(
            f"{type(self.model).__name__}: the reduced mass matrix "
            f"N = W^T M W (Eq. 23) is not positive definite at the reference "
            f"configuration (eigenvalues "
            f"{np.array2string(ev, precision=3)}): some motion of the "
            f"actuated joints moves no mass or inertia, so the robot's "
            f"accelerations are undefined; give the links positive masses "
            f"and inertias{which}")

    def _check_cond(self, Js, q):
        """Inverse of ``J_s``; raise at a drive singularity."""
        Jsi, det, cond = _inv_det(Js)
        if not cond <= self.cond_max:
            names = self.model.joint_names
            conf = ", ".join(f"{nm}={np.degrees(v):.4f} deg"
                             for nm, v in zip(names, q))
            err = SingularConfigurationError(
                f"drive singularity: J_s is ill-conditioned, 1-norm condition "
                f"number {cond:.3e} > cond_max = {self.cond_max:.1e} at "
                f"configuration ({conf})")
            err.cond = float(cond)
            err.configuration = np.array(q, dtype=float)
            raise err
        return Jsi, det

    def _newton(self, qp, start, c):
        """Newton iterations from `start`; return ``(q, psi, J, converged)``.

        Iterates until the step is below ``_NEWTON_TOL`` rad or the residual
        is at rounding level, then takes one more step, so that the result
        is converged to rounding and does not depend on `start`.  Steps are
        limited to 0.5 rad.  ``psi`` and ``J`` are those of the last
        iterate before the final (rounding-size) step.  If not
        `converged`, ``q`` is the last iterate (for the error message).
        Nothing is stored on the plant, so threads may share it.
        """
        if self._m - self._n == 2 and not isinstance(self._s, np.ndarray):
            return self._newton2(qp, start, c)
        q = np.empty(self._m)
        q[self._p] = qp
        q[self._s] = start
        s = self._s
        closure = self.model.closure
        extra = False
        for _ in range(self.newton_maxiter):
            psi, J = closure(q, c)
            Jsi, det, cond = _inv_det(J[:, s])
            if not cond < 1e16:
                return q, psi, J, False
            delta = Jsi @ psi
            big = float(np.abs(delta).max())
            if big > 0.5:                       # damp wild steps
                delta *= 0.5 / big
            q[s] -= delta
            if extra:
                return q, psi, J, True
            # converged: step below tolerance, or residual at rounding level
            # (near a drive singularity the step itself is cond * eps noise)
            if big < self._NEWTON_TOL or \
                    float(np.abs(psi).max()) <= 8e-16 * float(np.abs(J).max()):
                extra = True
        return q, psi, J, False

    def _newton2(self, qp, start, c):
        """:meth:`_newton` for two contiguous dependent joints, in Python
        floats (numpy calls on 2x2 matrices cost microseconds each)."""
        m = self._m
        i0 = self._s.start
        i1 = i0 + 1
        ql = [0.0] * m
        for i, v in zip(range(m)[self._p], qp.tolist()):
            ql[i] = v
        ql[i0], ql[i1] = (float(v) for v in start)
        flat = self.model.closure_flat
        tol = self._NEWTON_TOL
        extra = False
        for _ in range(self.newton_maxiter):
            f = flat(ql, c)
            p0, p1 = f[0], f[1]
            a, b = f[2 + i0], f[2 + i1]
            cc, d = f[2 + m + i0], f[2 + m + i1]
            det = a * d - b * cc
            n1 = max(abs(a) + abs(cc), abs(b) + abs(d))
            ninf = max(abs(a) + abs(b), abs(cc) + abs(d))
            if not (det != 0.0 and n1 * ninf < 1e16 * abs(det)):
                return (np.array(ql), np.array(f[:2]),
                        np.array(f[2:]).reshape(2, m), False)
            d0 = (d * p0 - b * p1) / det
            d1 = (a * p1 - cc * p0) / det
            big = max(abs(d0), abs(d1))
            if big > 0.5:                       # damp wild steps
                d0 *= 0.5 / big
                d1 *= 0.5 / big
            ql[i0] -= d0
            ql[i1] -= d1
            if extra:
                return (np.array(ql), np.array(f[:2]),
                        np.array(f[2:]).reshape(2, m), True)
            if big < tol or max(abs(p0), abs(p1)) <= \
                    8e-16 * max(map(abs, f[2:])):
                extra = True
        return (np.array(ql), np.array(f[:2]), np.array(f[2:]).reshape(2, m),
                False)

    def _sign_det(self, J):
        return float(np.sign(_inv_det(J[:, self._s])[1]))

    def _assemble(self, qp, c):
        """Full configuration and closure Jacobian for actuated angles `qp`."""
        key = qp.tolist()
        memo = self._qp_memo
        if memo is not None and memo[3] is c and memo[0] == key:
            return memo[1], memo[2]
        start = self.model.dependent_start(qp, c.model, self._branch)
        if start is None:
            start = self._warm_start(qp)
        q, psi, J, ok = self._newton(qp, start, c.model)
        if not ok or self._sign_det(J) != self._branch:
            # failed, or jumped to the other assembly branch: restart from
            # the reference configuration
            q2, psi2, J2, ok2 = self._newton(qp, self._q0[self._s_arr],
                                             c.model)
            if ok2 and self._sign_det(J2) == self._branch:
                q, psi, J = q2, psi2, J2
            elif ok:
                self._check_cond(J[:, self._s], q)
                raise AssemblyError(
                    f"q_p = {np.array2string(np.asarray(qp), precision=6)}: "
                    f"the closure solution lies on the other assembly branch "
                    f"(sign det J_s = {self._sign_det(J):+.0f}, reference "
                    f"{self._branch:+.0f}); the robot cannot reach it without "
                    f"crossing a drive singularity")
            else:
                # near a drive singularity Newton stalls: report that
                self._check_cond(J2[:, self._s], q2)
                res = float(np.max(np.abs(psi2)))
                raise AssemblyError(
                    f"q_p = {np.array2string(np.asarray(qp), precision=6)} "
                    f"cannot be assembled: closure residual max|psi| = "
                    f"{res:.3e} after {self.newton_maxiter} Newton iterations "
                    f"(assembly_tol = {self.assembly_tol:.1e}); the actuated "
                    f"joints are outside the workspace")
        res = float(np.abs(psi).max())
        if not res <= self.assembly_tol:
            raise AssemblyError(
                f"q_p = {np.array2string(np.asarray(qp), precision=6)}: Newton "
                f"converged to closure residual {res:.3e} > assembly_tol = "
                f"{self.assembly_tol:.1e}")
        self._warm_state = (q[self._s_arr], np.array(qp, dtype=float), None)
        self._qp_memo = (key, q, J, c)
        return q, J

    def _warm_start(self, qp):
        """Last solution plus the first-order predictor ``S dq_p`` (Eq. 15).

        The predictor only speeds up convergence; the converged result
        depends on it at rounding level only.
        """
        qs, qp_last, S = self._warm_state      # one read: thread-safe
        if S is not None:
            dqp = qp - qp_last
            if float(np.abs(dqp).max()) < 0.1:
                return qs + S @ dqp
        return qs

    def _qp_from(self, x, what="x"):
        x = np.asarray(x, dtype=float).reshape(-1)
        n = self._n
        if x.size == 4 * n:
            qp = x[:n]
        elif x.size == n:
            qp = x
        else:
            raise SDREDimensionError(
                f"{what} must be the state ({4 * n} entries) or the actuated "
                f"joint angles q_p ({n} entries); received {x.size} entries")
        # a NaN or inf angle is a bad argument, not a drive singularity
        return _finite_vector(qp, n, "q_p" if what == "q_p" else
                              f"{what}: the actuated joint angles q_p")

    def dependent_joints(self, q_p: ArrayLike, params: Params = None) -> FloatArray:
        """Dependent joint angles ``q_s`` [rad] closing the loops at `q_p`.

        `q_p` may also be a full state ``x``.  Raises
        :class:`~sdrectl.AssemblyError` if `q_p` cannot be assembled on the
        reference branch.
        """
        c = self._consts(self._user_params(params))
        q, _ = self._assemble(self._qp_from(q_p, "q_p"), c)
        return q[self._s_arr].copy()

    def full_configuration(self, x: ArrayLike, params: Params = None) -> FloatArray:
        """All ``m`` open-tree joint angles ``q`` [rad] at state (or ``q_p``) `x`."""
        c = self._consts(self._user_params(params))
        q, _ = self._assemble(self._qp_from(x), c)
        return q.copy()

    def velocity_map(self, q: ArrayLike, params: Params = None) -> FloatArray:
        """``W = [I; -J_s^{-1} J_p]`` (Eq. 15) at full configuration `q`,
        so that ``qdot = W qdot_p``."""
        c = self._consts(self._user_params(params))
        q = self._check_q(q)
        _, J = self.model.closure(q, c.model)
        return self._W(J, q)[0]

    def _W(self, J, q):
        Jsi, _ = self._check_cond(J[:, self._s], q)
        S = -(Jsi @ J[:, self._p])
        memo = self._qp_memo
        if memo is not None and memo[1] is q:
            self._warm_state = (q[self._s_arr], q[self._p_arr], S)
        if self._p_first:
            W = np.concatenate((self._eye_n, S))
        else:
            W = np.empty((self._m, self._n))
            W[self._p] = self._eye_n
            W[self._s] = S
        return W, Jsi

    def full_velocity(self, x: ArrayLike, params: Params = None) -> FloatArray:
        """All ``m`` joint rates ``qdot = W qdot_p`` [rad/s] (Eq. 15)."""
        x = self._state(x)
        c = self._consts(self._user_params(params))
        q, J = self._assemble(x[:self._n], c)
        W, _ = self._W(J, q)
        return W @ x[self._n:2 * self._n]

    def constraint_residual(self, q: ArrayLike, params: Params = None) -> FloatArray:
        """Closure residual ``psi(q)`` (Eq. 4) of a full configuration."""
        c = self._consts(self._user_params(params))
        return np.asarray(self.model.closure(self._check_q(q), c.model)[0],
                          dtype=float).copy()

    def drive_condition(self, q: ArrayLike, params: Params = None) -> float:
        """1-norm condition number of ``J_s`` at full configuration `q`."""
        c = self._consts(self._user_params(params))
        J = self.model.closure(self._check_q(q), c.model)[1]
        return float(_inv_det(J[:, self._s])[2])

    def _check_q(self, q):
        return _finite_vector(q, self._m, "q, the open-tree joint angles,",
                              self.model.joint_names)

    def _state(self, x):
        return _finite_vector(x, 4 * self._n, "state x", self.state_labels)

    # ------------------------------------------------------------------
    # reduced dynamics and SDC matrices
    def _reduced(self, x, c):
        """W, Wdot, M, C, Gsplit, N, V at state `x` (Eqs. 15-24)."""
        n = self._n
        q, J = self._assemble(x[:n], c)
        W, Jsi = self._W(J, q)
        qd = W @ x[n:2 * n]
        M, C, Gs, Jdot = self.model.dynamics_terms(q, qd, c.model)
        X = -(Jsi @ (Jdot @ W))             # Wdot = [0; X] (Eq. 16)
        WT = W.T
        N = WT @ (M @ W)                                      # Eq. (23)
        V = WT @ (M[:, self._s] @ X + C @ W) + c.D            # Eq. (24)
        return q, qd, W, X, M, C, Gs, N, V

    def _gravity_sdc(self, qp, Gs, q):
        """SDC gravity matrix ``G(q)`` (m, n) with ``G q_p = g(q)``."""
        if self.gravity_sdc == "norm":
            nn = float(qp @ qp)
            if nn < self.angle_min ** 2:
                raise SDCDomainError(
                    f"gravity SDC 'norm' divides by |q_p|^2 = {nn:.3e} rad^2 "
                    f"(|q_p| < angle_min = {self.angle_min:.1e} rad) at "
                    f"q_p = {np.array2string(qp, precision=6)}")
            return np.outer(Gs.sum(axis=1), qp) / nn
        if min(map(abs, qp.tolist())) < self.angle_min:
            used = np.any(Gs != 0.0, axis=0) & (np.abs(qp) < self.angle_min)
            if used.any():
                j = int(np.flatnonzero(used)[0])
                name = self.model.joint_names[self._p_arr[j]]
                raise SDCDomainError(
                    f"gravity SDC G(q) divides column {j + 1} by {name} = "
                    f"{qp[j]:.3e} rad, |{name}| < angle_min = "
                    f"{self.angle_min:.1e} rad (Eqs. 76-81 are undefined at "
                    f"{name} = 0); use gravity_sdc='norm' or move away from "
                    f"{name} = 0")
            return Gs / np.where(Gs.any(axis=0), qp, 1.0)
        return Gs / qp

    def sdc_matrices(self, x: FloatArray, params: dict[str, Any]) -> Any:
        """``(A(x), B(x), C(x))`` of Eqs. (31)-(34), evaluated jointly.

        ``A`` rows ``n:2n`` are ``-N^{-1} [E, V, -K, -D]`` (Eqs. 28-29),
        rows ``3n:4n`` the constant rotor rows; ``B = [0; 0; 0; (I^r)^{-1}]``
        (Eq. 30: ``C_T = 0``).
        """
        c = self._consts(params)
        n = self._n
        x = np.asarray(x, dtype=float)
        q, qd, W, X, M, C, Gs, N, V = self._reduced(x, c)
        E = c.K + W.T @ self._gravity_sdc(x[:n], Gs, q)        # Eq. (25)
        A = c.A0.copy()
        A[n:2 * n] = np.linalg.solve(N, np.concatenate((-E, -V, c.KD), axis=1))
        return A, c.B.copy(), self._eye_x.copy()

    def sdc_A(self, x: FloatArray, params: dict[str, Any]) -> ArrayLike:
        """SDC system matrix ``A(x)`` (Eq. 33)."""
        return self.sdc_matrices(x, params)[0]

    def sdc_B(self, x: FloatArray, params: dict[str, Any]) -> ArrayLike:
        """SDC input matrix ``B(x)`` (Eq. 34); constant for this model."""
        return self._consts(params).B.copy()

    def sdc_f(self, x: FloatArray, params: dict[str, Any]) -> ArrayLike:
        """True drift ``f(x)`` (uses the gravity vector, no division)."""
        c = self._consts(params)
        n = self._n
        x = np.asarray(x, dtype=float)
        qp, dqp, phi, dphi = x[:n], x[n:2 * n], x[2 * n:3 * n], x[3 * n:]
        q, qd, W, X, M, C, Gs, N, V = self._reduced(x, c)
        spring = c.k * (qp - phi)
        damper = c.d * (dqp - dphi)
        rhs = -(V - c.D) @ dqp - damper - spring - W.T @ Gs.sum(axis=1)
        return np.concatenate([dqp, np.linalg.solve(N, rhs), dphi,
                               (damper + spring) / c.ir])

    def reduced_dynamics(self, x: ArrayLike, params: Params = None) -> dict[str, Any]:
        """The matrices of Eqs. (15)-(25) at state `x`, as a dict.

        Keys ``q, qd, W, Wdot, M, C, N, V, E, gravity_torque``.
        """
        x = self._state(x)
        c = self._consts(self._user_params(params))
        q, qd, W, X, M, C, Gs, N, V = self._reduced(x, c)
        E = c.K + W.T @ self._gravity_sdc(x[:self._n], Gs, q)
        Wd = np.zeros_like(W)
        Wd[self._s] = X
        return dict(q=q, qd=qd, W=W, Wdot=Wd, M=M, C=C, N=N, V=V, E=E,
                    gravity_torque=W.T @ Gs.sum(axis=1))

    def sdc(self, x: ArrayLike, params: Params = None) -> SDC:
        """SDC matrices ``(A, B, C)`` at `x` (unknown param keys raise)."""
        self._check_keys(params)
        return super().sdc(x, params)

    def check_sdc(self, x: ArrayLike, params: Params = None) -> float:
        """``max |A(x) x - f(x)|`` (unknown param keys raise)."""
        self._check_keys(params)
        return super().check_sdc(x, params)

    def _update_params(self, params):
        # python-control hands an interconnection's subsystems the union of
        # all parameters: keep only ours.
        if params:
            params = {k: v for k, v in params.items() if k in self.params}
        super()._update_params(params)

    # ------------------------------------------------------------------
    # physics helpers
    def energy(self, x: ArrayLike, params: Params = None) -> float:
        """Total mechanical energy [J] at state `x`.

        ``E = 1/2 qdot^T M qdot + 1/2 phidot^T I^r phidot
        + 1/2 (q_p - phi)^T K (q_p - phi) + V_gravity(q)``.
        """
        x = self._state(x)
        c = self._consts(self._user_params(params))
        n = self._n
        q, J = self._assemble(x[:n], c)
        W, _ = self._W(J, q)
        qd = W @ x[n:2 * n]
        M = self.model.mass_matrix(q, c.model)
        defl = x[:n] - x[2 * n:3 * n]
        return float(0.5 * qd @ M @ qd + 0.5 * np.sum(c.ir * x[3 * n:] ** 2)
                     + 0.5 * np.sum(c.k * defl ** 2)
                     + self.model.potential_energy(q, c.model))

    def deflections(self, x: ArrayLike) -> FloatArray:
        """Transmission deflections ``q_p - phi`` [rad] (Fig. 5)."""
        x = self._state(x)
        n = self._n
        return x[:n] - x[2 * n:3 * n]

    def gravity_torques(self, q_p: ArrayLike, params: Params = None) -> FloatArray:
        """Actuated-joint torques [Nm] that hold the robot against gravity,
        ``tau_g = W^T g(q)`` (from Eq. 22 at rest)."""
        c = self._consts(self._user_params(params))
        q, J = self._assemble(self._qp_from(q_p, "q_p"), c)
        W, _ = self._W(J, q)
        return W.T @ self.model.gravity_vector(q, c.model)

    def static_equilibrium(self, q_p: ArrayLike, params: Params = None
                           ) -> tuple[FloatArray, FloatArray]:
        """Rest state holding the links at `q_p`, and its holding torque.

        At rest Eqs. (22) and (8) give ``K (phi - q_p) = W^T g = u``, so the
        springs are preloaded by ``phi = q_p + K^{-1} tau_g``.

        Returns
        -------
        x : (4n,) ndarray
            ``[q_p, 0, q_p + K^{-1} tau_g, 0]``.
        u : (n,) ndarray
            Holding torque ``tau_g`` [Nm].
        """
        c = self._consts(self._user_params(params))
        qp = np.array(self._qp_from(q_p, "q_p"), dtype=float)
        tau = self.gravity_torques(qp, params)
        n = self._n
        x = np.zeros(4 * n)
        x[:n] = qp
        x[2 * n:3 * n] = qp + tau / c.k
        # holding torque from the rounded preload, so that the rotor
        # equations balance exactly: u = K (phi - q_p)
        u = c.k * (x[2 * n:3 * n] - qp)
        return x, u
