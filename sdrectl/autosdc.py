"""Automatic SDC factorization of a python-control system.

A control-affine plant ``f(x, u) = a(x) + b(x) u`` with an equilibrium
``f(x_e, u_e) = 0`` has the exact *mean-value* factorization

.. math::

    f(x, u) = A(x)\\,(x - x_e) + B(x)\\,(u - u_e), \\qquad
    A(x) = \\int_0^1 \\frac{\\partial F}{\\partial x}
           \\bigl(x_e + s\\,(x - x_e)\\bigr)\\,ds,

with ``F(x) = f(x, u_e)`` and ``B(x) = b(x)``, by the fundamental theorem of
calculus along the segment from ``x_e`` to ``x``.  The integral is taken by
Gauss–Legendre quadrature (:func:`mean_value_jacobian`), and a rank-one
correction (:func:`secant_correction`) makes ``A(x) (x - x_e) = F(x) -
F(x_e)`` hold to rounding whatever the quadrature error.
:func:`sdresys_from_nlsys` builds an :class:`~sdrectl.SDRESystem` this way
from a :class:`control.NonlinearIOSystem`; ``docs/autosdc.md`` explains the
construction, its cost and its limits.
"""

import importlib
import logging
import warnings
from functools import lru_cache
from typing import Any, Callable, Optional, Union

import numpy as np
import control as ct

from ._linalg import central_jacobian
from ._typing import ArrayLike, FloatArray, Params
from .exceptions import (SDCEvaluationError, SDREArgumentError,
                         SDREDimensionError, SDREError)
from .system import SDRESystem, _as_real_array, _finite_vector

__all__ = ["DEFAULT_NODES", "DERIVATIVES", "MeanValueSDRESystem",
           "gauss_legendre", "mean_value_jacobian", "secant_correction",
           "sdresys_from_nlsys"]

logger = logging.getLogger("sdrectl")

#: Gauss–Legendre nodes of the mean-value integral by default: exact for
#: dynamics polynomial of degree <= 16 in the state, and ``sin`` to rounding
#: over ``|x - x_e| <= pi``.
DEFAULT_NODES = 8

_EPS = np.finfo(float).eps


def _checked_nodes(nodes: Any) -> int:
    if isinstance(nodes, (bool, np.bool_)) or not isinstance(
            nodes, (int, np.integer)) or nodes < 1:
        raise SDREArgumentError(
            f"`nodes` must be an int >= 1 (the Gauss-Legendre points of the "
            f"mean-value integral); received {nodes!r}")
    return int(nodes)


@lru_cache(maxsize=32)
def _gauss_legendre(nodes: int) -> tuple[FloatArray, FloatArray]:
    t, w = np.polynomial.legendre.leggauss(nodes)
    s, w = (t + 1.0) / 2.0, w / 2.0
    s.setflags(write=False)
    w.setflags(write=False)
    return s, w


def gauss_legendre(nodes: int) -> tuple[FloatArray, FloatArray]:
    """Gauss–Legendre nodes and weights on ``[0, 1]``.

    Parameters
    ----------
    nodes : int
        Number of points (>= 1); the rule integrates polynomials of degree
        ``2 * nodes - 1`` exactly.

    Returns
    -------
    s, w : ndarray
        Read-only nodes in ``(0, 1)`` and weights summing to 1.

    Examples
    --------
    >>> from sdrectl.autosdc import gauss_legendre
    >>> s, w = gauss_legendre(2)
    >>> round(float(w @ s**3), 15)     # the integral of s**3 over [0, 1]
    0.25
    """
    return _gauss_legendre(_checked_nodes(nodes))


def mean_value_jacobian(fun_jac: Callable[[FloatArray], ArrayLike],
                        x: ArrayLike, x_e: ArrayLike,
                        nodes: int = DEFAULT_NODES) -> FloatArray:
    """Mean of a Jacobian along the segment from `x_e` to `x`.

    ``M = sum_k w_k J(x_e + s_k (x - x_e))``, the Gauss–Legendre value of
    ``int_0^1 J(x_e + s (x - x_e)) ds``.  When ``J`` is the Jacobian of
    ``F``, ``M (x - x_e) = F(x) - F(x_e)`` up to the quadrature error, which
    vanishes once ``J`` is a polynomial of degree ``<= 2 nodes - 1`` along the
    segment (:func:`secant_correction` removes it in any case).

    Parameters
    ----------
    fun_jac : callable
        ``fun_jac(z) -> (p, n) array``, the Jacobian at the point `z`.
    x, x_e : array_like
        End points of the segment, ``n`` entries each.
    nodes : int, optional
        Number of Gauss–Legendre points; default :data:`DEFAULT_NODES`.

    Returns
    -------
    ndarray, shape (p, n)
        At ``x = x_e``, ``J(x_e)`` itself (evaluated once).

    Raises
    ------
    SDREDimensionError
        If `x` and `x_e` differ in length or the Jacobians in shape.

    Examples
    --------
    ``sin(x) - sin(0) = M x`` with ``M`` the mean of ``cos`` over
    ``[0, x]``, which is ``sin(x) / x``:

    >>> import numpy as np
    >>> from sdrectl.autosdc import mean_value_jacobian
    >>> M = mean_value_jacobian(lambda z: [[np.cos(z[0])]], [2.0], [0.0])
    >>> bool(abs(M[0, 0] - np.sin(2.0) / 2.0) < 1e-12)
    True
    """
    x = np.asarray(x, dtype=float).reshape(-1)
    x_e = np.asarray(x_e, dtype=float).reshape(-1)
    if x.shape != x_e.shape:
        raise SDREDimensionError(
            f"mean_value_jacobian: x has {x.size} entries and x_e has "
            f"{x_e.size}; they must match")
    dx = x - x_e
    if not dx.any():
        return np.array(fun_jac(x_e.copy()), dtype=float)
    s, w = gauss_legendre(nodes)
    total = None
    for s_k, w_k in zip(s, w):
        J = np.asarray(fun_jac(x_e + s_k * dx), dtype=float)
        if total is not None and J.shape != total.shape:
            raise SDREDimensionError(
                f"mean_value_jacobian: the Jacobian has shape {J.shape} at "
                f"s = {s_k:.6g} and {total.shape} before; it must not change")
        total = w_k * J if total is None else total + w_k * J
    assert total is not None            # nodes >= 1
    return total


def secant_correction(M: ArrayLike, dx: ArrayLike, df: ArrayLike,
                      df_scale: Optional[ArrayLike] = None) -> FloatArray:
    r"""Make ``M dx = df`` hold to rounding, keeping the zeros of `M`.

    With ``r = df - M dx``, each row ``i`` whose residual is above rounding,
    ``|r_i| > 8 eps (df_scale_i + (|M| |dx|)_i)``, gets the smallest change
    within its own nonzero pattern ``S_i`` that makes it exact:

    .. math::

        M_i \leftarrow M_i + \frac{r_i}{\sum_{j \in S_i} dx_j^2}
        \,(dx_j)_{j \in S_i},

    (over all columns if ``dx`` vanishes on ``S_i``).  With every entry of
    `M` nonzero this is the rank-one update ``M + r dx^T / (dx^T dx)``.
    Two reasons for the differences:

    * the zeros of a mean Jacobian are structural (the dynamics do not
      depend on that state), and filling them with the quadrature or
      differencing error changes the structure: on the PVTOL of
      python-control's examples, fill-ins of about 1e-11 in the position
      columns split the zero eigenvalues of the integrators and claim a
      dependence on the positions that the dynamics do not have;
    * rows already exact to rounding are left alone: near ``dx = 0`` the
      correction would only amplify the rounding noise of `df` by
      ``1 / |dx|``.

    For a smooth ``F`` and the mean-value matrix of
    :func:`mean_value_jacobian`, ``r = O(|dx|^(2 nodes + 1))``, so the
    correction vanishes at ``dx = 0`` (``M(x_e)`` stays the Jacobian there)
    and changes ``M`` by no more than the quadrature error.

    Parameters
    ----------
    M : array_like, shape (p, n)
        Approximate secant matrix, for example from
        :func:`mean_value_jacobian`.
    dx : array_like, shape (n,)
        Step ``x - x_e``.
    df : array_like, shape (p,)
        Increment ``F(x) - F(x_e)`` that ``M dx`` must reproduce.
    df_scale : array_like, shape (p,), optional
        Magnitude of the values `df` was computed from, ``|F(x)| +
        |F(x_e)|``, which sets the rounding level; default ``|df|``.

    Returns
    -------
    ndarray, shape (p, n)
        `M` itself if no row needs a correction, else a new array.

    Examples
    --------
    >>> import numpy as np
    >>> from sdrectl.autosdc import secant_correction
    >>> M = secant_correction([[1.0, 1.0], [0.0, 2.0]], [1.0, 1.0], [3.0, 3.0])
    >>> M, M @ [1.0, 1.0]
    (array([[1.5, 1.5],
           [0. , 3. ]]), array([3., 3.]))
    """
    M = np.asarray(M, dtype=float)
    dx = np.asarray(dx, dtype=float).reshape(-1)
    df = np.asarray(df, dtype=float).reshape(-1)
    if M.shape != (df.size, dx.size):
        raise SDREDimensionError(
            f"secant_correction: M has shape {M.shape}; with {dx.size} "
            f"entries in dx and {df.size} in df it must be "
            f"({df.size}, {dx.size})")
    scale = np.abs(df) if df_scale is None else \
        np.asarray(df_scale, dtype=float).reshape(-1)
    r = df - M @ dx
    rows = np.flatnonzero(
        np.abs(r) > 8 * _EPS * (scale + np.abs(M) @ np.abs(dx)))
    if not rows.size:
        return M
    step = np.where(M[rows] != 0, dx, 0.0)
    weight = (step * step).sum(axis=1)
    empty = weight == 0
    step[empty] = dx
    weight[empty] = dx @ dx
    M = M.copy()
    M[rows] += (r[rows] / weight)[:, None] * step
    return M


# --- the source system's functions, evaluated with named errors -------------------
#: Derivative options of :func:`sdresys_from_nlsys`.
DERIVATIVES = ("auto", "complex", "central", "jax")

_COMPLEX_STEP = 1e-20           # Im f(x + i h e_j) / h: no cancellation, any h
_AFFINE_RTOL = 1e-8             # tolerated defect of f(x, u1 + u2) - ... + f(x, 0)


class _NoComplexStep(Exception):
    """The function does not propagate a complex state (internal signal)."""


def _show(v: ArrayLike) -> str:
    return np.array2string(np.asarray(v), precision=6, separator=", ")


class _Function:
    """The update or output function of an nlsys as ``g(x, u, params)``.

    Calls are made at ``t = 0`` (the system is checked to be time
    invariant); every failure names the function, the state and the input.
    """

    def __init__(self, system: ct.NonlinearIOSystem, kind: str,
                 size: int, labels: list[str]) -> None:
        self.fun = system.updfcn if kind == "update" else system.outfcn
        self.kind, self.size, self.labels = kind, size, labels
        self.name = system.name

    def _raised(self, exc: Exception, x: Any, u: Any) -> SDCEvaluationError:
        return SDCEvaluationError(
            f"{self.name}: the {self.kind} function raised "
            f"{type(exc).__name__} at x = {_show(x)}, u = {_show(u)}: {exc}",
            state=np.real(x), callable_name=f"{self.kind} function",
            system=self.name)

    def __call__(self, x: FloatArray, u: FloatArray, params: dict[str, Any],
                 t: float = 0.0) -> FloatArray:
        try:
            value = self.fun(t, x, u, params)
        except SDREError:
            raise
        except Exception as exc:
            raise self._raised(exc, x, u) from exc
        value = _as_real_array(value, f"{self.name}: the {self.kind} function")
        value = value.reshape(-1)
        if value.size != self.size:
            raise SDREDimensionError(
                f"{self.name}: the {self.kind} function must return "
                f"{self.size} values {self.labels}; received {value.size} "
                f"at x = {_show(x)}")
        if not np.isfinite(value).all():
            bad = [self.labels[i] for i in np.flatnonzero(~np.isfinite(value))]
            raise SDCEvaluationError(
                f"{self.name}: the {self.kind} function returned NaN or inf "
                f"in {bad} at x = {_show(x)}, u = {_show(u)}",
                state=x, callable_name=f"{self.kind} function",
                system=self.name)
        return value


def _complex_jacobian(g: _Function, x: FloatArray, u: FloatArray,
                      params: dict[str, Any]) -> FloatArray:
    """Complex-step Jacobian ``Im g(x + i h e_j) / h`` (n calls), or raise
    :class:`_NoComplexStep` if `g` does not propagate a complex state."""
    J = np.empty((g.size, x.size))
    z = x.astype(complex)
    for j in range(x.size):
        z[j] = complex(x[j], _COMPLEX_STEP)
        try:
            value = np.asarray(g.fun(0.0, z, u, params))
            if value.dtype.kind != "c":
                raise _NoComplexStep(
                    f"it returned {value.dtype} values: the imaginary part of "
                    "the state was dropped (a float array, math.* or a cast)")
            J[:, j] = value.imag.reshape(-1)
        except _NoComplexStep:
            raise
        except Exception as exc:
            raise _NoComplexStep(
                f"it raised {type(exc).__name__} ({exc})") from exc
        z[j] = x[j]
    J /= _COMPLEX_STEP
    if not np.isfinite(J).all():
        raise _NoComplexStep("its complex-step derivative is not finite")
    return J


def _central_jacobian(g: _Function, x: FloatArray, u: FloatArray,
                      params: dict[str, Any]) -> FloatArray:
    """Central-difference Jacobian (2 n calls), relative step eps^(1/3)."""
    return central_jacobian(lambda z: g(z, u, params), x).reshape(g.size,
                                                                    x.size)


class _JaxJacobian:
    """``jax.jacfwd`` of a function written with ``jax.numpy``, compiled
    once per function (``jax.jit``; the state, the input and the parameter
    values are its arguments)."""

    def __init__(self, name: str) -> None:
        try:
            self.jax = importlib.import_module("jax")
        except ImportError:
            raise SDREArgumentError(
                f"{name}: derivative='jax' needs JAX, which is not installed "
                "(pip install jax); 'auto' (complex step, else central "
                "differences) works on NumPy code without it") from None
        if not self.jax.config.read("jax_enable_x64"):
            raise SDREArgumentError(
                f"{name}: derivative='jax' needs 64-bit JAX: call "
                "jax.config.update('jax_enable_x64', True) first (float32 "
                "Jacobians are good to about 1e-7 only)")
        self._compiled: dict[int, Any] = {}

    def _jacobian_of(self, g: _Function) -> Any:
        jax = self.jax
        if id(g) not in self._compiled:
            def traced(z: Any, u: Any, params: Any) -> Any:
                return jax.numpy.reshape(
                    jax.numpy.asarray(g.fun(0.0, z, u, params)), (-1,))
            self._compiled[id(g)] = jax.jit(jax.jacfwd(traced))
        return self._compiled[id(g)]

    def __call__(self, g: _Function, x: FloatArray, u: FloatArray,
                 params: dict[str, Any]) -> FloatArray:
        try:
            J = self._jacobian_of(g)(x, u, params)
        except Exception as exc:
            raise SDREArgumentError(
                f"{g.name}: derivative='jax' could not trace the {g.kind} "
                f"function at x = {_show(x)} ({type(exc).__name__}: "
                f"{str(exc).splitlines()[0]}); it must be written with "
                "jax.numpy, with numeric parameters, or use 'auto'") from exc
        return np.asarray(J, dtype=float).reshape(g.size, x.size)


def _agree(J_test: FloatArray, J_ref: FloatArray, gx: FloatArray,
           x: FloatArray) -> bool:
    """Whether two Jacobians agree to the accuracy of central differences,
    row by row (the rows may carry different units)."""
    scale = np.abs(J_ref).max(axis=1) + np.abs(gx) / max(1.0, np.abs(x).max())
    return bool(np.all(np.abs(J_test - J_ref).max(axis=1)
                       <= 1e-6 * scale + 1e-300))


class _Derivative:
    """The Jacobian of one source function, by the chosen method.

    ``'auto'`` uses complex steps when they agree with central differences
    at the check points (an ``abs``, a comparison or a float cast in the
    user's code makes them wrong or impossible), else central differences;
    a complex step that fails later, at a state the checks did not visit,
    falls back to central differences for that evaluation.
    """

    def __init__(self, g: _Function, requested: str,
                 points: list[FloatArray], u: FloatArray,
                 params: dict[str, Any]) -> None:
        self.g, self.requested = g, requested
        self.jax = _JaxJacobian(g.name) if requested == "jax" else None
        self.method = requested
        if self.jax is not None:
            self.jax(g, points[0], u, params)       # fail here, not later
        if requested in ("auto", "complex"):
            reason = self._complex_step_fails(points, u, params)
            if reason is None:
                self.method = "complex"
            elif requested == "complex":
                raise SDREArgumentError(
                    f"{g.name}: derivative='complex' cannot differentiate "
                    f"the {g.kind} function: {reason}; use 'central' or "
                    "'auto'")
            else:
                self.method = "central"
                logger.info("%s: %s function: central differences, since "
                            "the complex step fails: %s", g.name, g.kind,
                            reason)

    def _complex_step_fails(self, points: list[FloatArray], u: FloatArray,
                            params: dict[str, Any]) -> Optional[str]:
        for x in points:
            try:
                with warnings.catch_warnings():
                    warnings.simplefilter("error", np.exceptions.ComplexWarning)
                    J = _complex_jacobian(self.g, x, u, params)
            except _NoComplexStep as exc:
                return f"at x = {_show(x)} {exc}"
            J_ref = _central_jacobian(self.g, x, u, params)
            if not _agree(J, J_ref, self.g(x, u, params), x):
                return (f"at x = {_show(x)} it differs from central "
                        f"differences by {np.abs(J - J_ref).max():.3g} (abs(), "
                        "comparisons or casts in the function)")
        return None

    def __call__(self, x: FloatArray, u: FloatArray,
                 params: dict[str, Any]) -> FloatArray:
        if self.jax is not None:
            return self.jax(self.g, x, u, params)
        if self.method == "complex":
            try:
                return _complex_jacobian(self.g, x, u, params)
            except _NoComplexStep as exc:
                if self.requested == "complex":
                    raise SDCEvaluationError(
                        f"{self.g.name}: derivative='complex': the "
                        f"{self.g.kind} function at x = {_show(x)}: {exc}",
                        state=x, callable_name=f"{self.g.kind} function",
                        system=self.g.name) from exc
        return _central_jacobian(self.g, x, u, params)


# --- the system ---------------------------------------------------------------------
def _checked_source(system: Any) -> ct.NonlinearIOSystem:
    if not isinstance(system, ct.NonlinearIOSystem):
        hint = " (convert it with ct.ss(sys))" \
            if isinstance(system, ct.TransferFunction) else ""
        raise SDREArgumentError(
            "sdresys_from_nlsys needs a control.NonlinearIOSystem; received "
            f"{type(system).__name__}{hint}")
    if isinstance(system, ct.InterconnectedSystem) or not callable(
            getattr(system, "updfcn", None)):
        raise SDREArgumentError(
            f"sdresys_from_nlsys needs a system with its own update "
            f"function; {system.name!r} is {type(system).__name__} without "
            "one (convert the plant before interconnecting it)")
    if not system.nstates or not system.ninputs:
        raise SDREArgumentError(
            f"sdresys_from_nlsys needs states and inputs; {system.name!r} "
            f"has {system.nstates} states and {system.ninputs} inputs")
    return system


#: A check point: a state and two input increments.
_Point = tuple[FloatArray, FloatArray, FloatArray]


def _check_points(x_e: FloatArray, u_e: FloatArray, samples: int,
                  radius: float, seed: int
                  ) -> list[_Point]:
    """Random ``(x, du1, du2)`` about the equilibrium, reproducibly."""
    rng = np.random.default_rng(seed)
    sx = radius * np.maximum(1.0, np.abs(x_e))
    su = radius * np.maximum(1.0, np.abs(u_e))
    return [(x_e + sx * rng.standard_normal(x_e.size),
             su * rng.standard_normal(u_e.size),
             su * rng.standard_normal(u_e.size)) for _ in range(samples)]


class MeanValueSDRESystem(SDRESystem):
    """The mean-value SDC form of a control-affine python-control system.

    Built by :func:`sdresys_from_nlsys`, which documents the arguments.
    With ``F(x) = f(x, u_e)`` and ``h`` the output function,

    * ``f(x, u) = A(x) (x - x_e) + B(x) (u - u_e)`` (continuous time; in
      discrete time the left-hand side is ``f(x, u) - x_e``), with ``A(x)``
      the corrected mean of ``dF/dx`` over the segment from ``x_e`` to ``x``
      and ``B(x) = b(x)``;
    * ``y - y_e = C(x) (x - x_e)``, ``y_e = h(x_e, u_e)``, or ``C = I``
      when the source has no output function.

    :meth:`dynamics` and :meth:`output` evaluate the source's own functions
    (the factorization reproduces them to rounding; :meth:`check_sdc`
    measures it), so a simulation of this system is a simulation of the
    source.  About the origin (the default) the SDC form is the usual
    ``A(x) x + B(x) u``, and the regulator ``sdre_regulator`` applies; it
    refuses a model factored about another equilibrium (so does the
    ``'refgain'`` tracker): there regulate with the ``'trajgen'`` tracker and the
    constant reference ``x_d = x_e``, ``u_d = u_e``, whose law
    ``u = u_e - K(x) (x - x_e)`` is the SDRE regulator in error coordinates.

    The equilibrium is checked with the default parameters.  Parameters
    given later (to :meth:`sdc`, or a controller's ``params``) are passed
    to the source's functions, and ``A(x) (x - x_e) = F(x) - F(x_e)`` still
    holds; if they move the equilibrium, the constant ``f(x_e, u_e)`` is
    what the SDC form then leaves out.

    Attributes
    ----------
    source : control.NonlinearIOSystem
        The system it was built from.
    xeq, ueq, yeq : ndarray
        The equilibrium and its output.
    nodes : int
        Gauss–Legendre points of the mean-value integrals.
    derivative : str
        How the update function is differentiated: ``'complex'``,
        ``'central'`` or ``'jax'`` (``'auto'`` resolved).
    output_derivative : str or None
        The same for the output function (None without one).
    """

    def __init__(self, system: ct.NonlinearIOSystem,
                 xeq: Optional[ArrayLike] = None,
                 ueq: Optional[ArrayLike] = None, *,
                 nodes: int = DEFAULT_NODES, derivative: str = "auto",
                 samples: int = 4, radius: float = 1.0, seed: int = 0,
                 eq_tol: float = 1e-8, name: Optional[str] = None) -> None:
        system = _checked_source(system)
        self.nodes = _checked_nodes(nodes)
        if derivative not in DERIVATIVES:
            raise SDREArgumentError(
                f"derivative must be one of {DERIVATIVES}; received "
                f"{derivative!r}")
        if isinstance(samples, (bool, np.bool_)) or not isinstance(
                samples, (int, np.integer)) or samples < 1:
            raise SDREArgumentError(
                f"`samples` must be an int >= 1 (random points of the "
                f"checks); received {samples!r}")
        if isinstance(radius, (bool, np.bool_)) or not isinstance(
                radius, (int, float, np.integer, np.floating)) or not (
                np.isfinite(radius) and radius > 0):
            raise SDREArgumentError(
                f"`radius` must be a finite number > 0; received {radius!r}")
        n, m = system.nstates, system.ninputs
        states, inputs = list(system.state_labels), list(system.input_labels)
        self.source = system
        self.xeq = _finite_vector(np.zeros(n) if xeq is None else xeq, n,
                                  "`xeq`", states).copy()
        self.ueq = _finite_vector(np.zeros(m) if ueq is None else ueq, m,
                                  "`ueq`", inputs).copy()
        self._discrete = bool(ct.isdtime(system, strict=True))
        self._f = _Function(system, "update", n, states)
        has_output = system.outfcn is not None
        self._h = _Function(system, "output", system.noutputs,
                            list(system.output_labels)) if has_output else None
        params = dict(system.params)
        super().__init__(
            params=params, states=states, inputs=inputs,
            outputs=list(system.output_labels), dt=system.dt,
            name=system.name if name is None else name)
        points = _check_points(self.xeq, self.ueq, int(samples),
                               float(radius), seed)
        self._check_time_invariant(points[0], params)
        self._check_affine(points, params)
        self._check_equilibrium(params, eq_tol)
        if self._h is not None:
            self._check_no_feedthrough(points, params)
        where = [self.xeq] + [x for x, _, _ in points]
        self._df = _Derivative(self._f, derivative, where, self.ueq, params)
        self.derivative = self._df.method
        self._dh: Optional[_Derivative] = None
        self.output_derivative: Optional[str] = None
        if self._h is not None:
            self._dh = _Derivative(self._h, derivative, where, self.ueq,
                                   params)
            self.output_derivative = self._dh.method
        self.yeq = self.xeq.copy() if self._h is None else \
            self._h(self.xeq, self.ueq, params)

    # --- construction checks ----------------------------------------------------
    def _require_unchanged(self, g: _Function, before: FloatArray,
                           after: FloatArray, x: FloatArray, on: str,
                           why: str) -> None:
        if not np.allclose(before, after, rtol=1e-12, atol=0):
            raise SDREArgumentError(
                f"{self.source.name}: the {g.kind} function depends on {on} "
                f"(at x = {_show(x)} it changes by "
                f"{np.abs(after - before).max():.3g}); {why}")

    def _check_time_invariant(self, point: _Point,
                              params: dict[str, Any]) -> None:
        x, du, _ = point
        u = self.ueq + du
        for g in (self._f, self._h):
            if g is not None:
                self._require_unchanged(
                    g, g(x, u, params, 0.0), g(x, u, params, 1.0), x,
                    "the time t from t = 0 to t = 1",
                    "an SDC form A(x), B(x) needs a time-invariant system")

    def _check_affine(self, points: list[_Point],
                      params: dict[str, Any]) -> None:
        f, u_e = self._f, self.ueq
        for x, du1, du2 in points:
            values = [f(x, u_e + du1 + du2, params), f(x, u_e + du1, params),
                      f(x, u_e + du2, params), f(x, u_e, params)]
            defect = values[0] - values[1] - values[2] + values[3]
            scale = np.abs(values).sum(axis=0)
            bad = np.flatnonzero(np.abs(defect) > _AFFINE_RTOL * scale)
            if bad.size:
                i = bad[np.argmax(np.abs(defect[bad]) / scale[bad])]
                raise SDREArgumentError(
                    f"{self.source.name} is not control-affine: "
                    "f(x, u_e + du1 + du2) - f(x, u_e + du1) - f(x, u_e + du2)"
                    f" + f(x, u_e) is {defect[i]:.3g} (relative "
                    f"{abs(defect[i]) / scale[i]:.2g}) in "
                    f"{[f.labels[k] for k in bad]} at x = {_show(x)}, "
                    f"u_e + du1 = {_show(u_e + du1)}, u_e + du2 = "
                    f"{_show(u_e + du2)}; sdresys_from_nlsys needs "
                    "f(x, u) = a(x) + b(x) u.  An input saturation, a product "
                    "of inputs or a function of u such as tan(u) is not: "
                    "model a saturation as a separate block, or make the "
                    "input a state whose rate is the new input")

    def _B_columns(self, x: FloatArray, Fx: FloatArray,
                   params: dict[str, Any]) -> FloatArray:
        """``b(x)`` from differences of the (affine) update in each input,
        with steps ``max(1, |u_e,j|)``: exact but for rounding."""
        B = np.empty((self.nstates, self.ninputs))
        for j in range(self.ninputs):
            u = self.ueq.copy()
            u[j] += max(1.0, abs(u[j]))
            B[:, j] = (self._f(x, u, params) - Fx) / (u[j] - self.ueq[j])
        return B

    def _check_equilibrium(self, params: dict[str, Any],
                           eq_tol: float) -> None:
        x_e, u_e = self.xeq, self.ueq
        F_e = self._f(x_e, u_e, params)
        residual = F_e - x_e if self._discrete else F_e
        # the size of the terms that cancel at an equilibrium
        scale = np.abs(self._f(x_e, np.zeros_like(u_e), params)) + \
            np.abs(self._B_columns(x_e, F_e, params)) @ np.abs(u_e) + \
            (np.abs(x_e) if self._discrete else 0.0)
        bad = np.flatnonzero(np.abs(residual) > eq_tol * np.maximum(1.0, scale))
        if bad.size:
            lhs = "f(x_e, u_e) - x_e" if self._discrete else "f(x_e, u_e)"
            raise SDREArgumentError(
                f"{self.source.name}: (x_e, u_e) = ({_show(x_e)}, "
                f"{_show(u_e)}) is not an equilibrium: {lhs} = "
                f"{_show(residual)}, non-zero in "
                f"{[self._f.labels[k] for k in bad]}; pass the xeq= and "
                "ueq= of an equilibrium (ct.find_eqpt(sys, x0, u0) finds "
                "one)")

    def _check_no_feedthrough(self, points: list[_Point],
                              params: dict[str, Any]) -> None:
        h = self._h
        assert h is not None
        for x, du, _ in points:
            self._require_unchanged(
                h, h(x, self.ueq, params), h(x, self.ueq + du, params), x,
                "the input u",
                "the SDC output y = C(x) x has no direct feedthrough")

    # --- the SDC matrices -----------------------------------------------------------
    def _mean_value(self, g: _Function, dg: _Derivative, x: FloatArray,
                    params: dict[str, Any]) -> tuple[FloatArray, FloatArray]:
        """Corrected mean-value matrix of ``g(., u_e)`` at `x`, and ``g(x)``."""
        u_e = self.ueq
        gx, ge = g(x, u_e, params), g(self.xeq, u_e, params)
        M = mean_value_jacobian(lambda z: dg(z, u_e, params), x, self.xeq,
                                self.nodes)
        return secant_correction(M, x - self.xeq, gx - ge,
                                 np.abs(gx) + np.abs(ge)), gx

    def _A_and_B(self, x: FloatArray, params: dict[str, Any]
                 ) -> tuple[FloatArray, FloatArray]:
        A, Fx = self._mean_value(self._f, self._df, x, params)
        return A, self._B_columns(x, Fx, params)

    def _C(self, x: FloatArray, params: dict[str, Any]) -> FloatArray:
        if self._h is None:
            return np.eye(self.nstates)
        assert self._dh is not None
        return self._mean_value(self._h, self._dh, x, params)[0]

    def sdc_A(self, x: FloatArray, params: dict[str, Any]) -> ArrayLike:
        """Mean-value ``A(x)`` about the equilibrium (corrected)."""
        return self._mean_value(self._f, self._df, x, params)[0]

    def sdc_B(self, x: FloatArray, params: dict[str, Any]) -> ArrayLike:
        """``B(x) = b(x)``, the input matrix of the affine update."""
        return self._B_columns(x, self._f(x, self.ueq, params), params)

    def sdc_C(self, x: FloatArray, params: dict[str, Any]) -> ArrayLike:
        """Mean-value ``C(x)`` of the output function, or the identity."""
        return self._C(x, params)

    def sdc_matrices(self, x: FloatArray, params: dict[str, Any]) -> Any:
        """``A(x), B(x), C(x)``, sharing the evaluation of ``f(x, u_e)``."""
        return (*self._A_and_B(x, params), self._C(x, params))

    def _matrices(self, x: FloatArray, params: dict[str, Any],
                  need_C: bool) -> Any:
        # C costs as much as A: skip it when the controller does not need it
        A, B = self._A_and_B(x, params)
        return A, B, self._C(x, params) if need_C else None

    def check_sdc(self, x: ArrayLike, params: Params = None) -> float:
        """Largest deviation ``max |A(x)(x - x_e) - (F(x) - F(x_e))|``.

        ``F(x) = f(x, u_e)``; 0 up to rounding for this construction, at
        every state where the source can be evaluated.

        Examples
        --------
        >>> import numpy as np, control as ct, sdrectl
        >>> sys = ct.nlsys(lambda t, x, u, p: [x[1], -np.sin(x[0]) + u[0]],
        ...                states=2, inputs=1)
        >>> bool(sdrectl.sdresys_from_nlsys(sys).check_sdc([3.0, 1.0]) < 1e-15)
        True
        """
        x = _finite_vector(x, self.nstates)
        params = self._merged(params)
        A = self._evaluate(x, params, need_C=False).A
        F, F_e = self._f(x, self.ueq, params), self._f(self.xeq, self.ueq,
                                                       params)
        return float(np.max(np.abs(A @ (x - self.xeq) - (F - F_e))))

    # --- python-control callbacks: the source's own functions --------------------
    def _update(self, t: float, x: Any, u: Any, params: Any) -> FloatArray:
        x = _finite_vector(x, self.nstates)
        u = _finite_vector(u, self.ninputs, f"{self.name}: input `u`",
                           self.input_labels)
        return self._f(x, u, params, t)

    def _output(self, t: float, x: Any, u: Any, params: Any) -> FloatArray:
        x = _finite_vector(x, self.nstates)
        if self._h is None:
            return x.copy()
        u = _finite_vector(u, self.ninputs, f"{self.name}: input `u`",
                           self.input_labels)
        return self._h(x, u, params, t)

    def __str__(self) -> str:
        kind = "x[k+1] - x_e" if self._discrete else "dx/dt"
        return (ct.InputOutputSystem.__str__(self)
                + f"\nMean-value SDC form of {self.source.name!r}: {kind} = "
                "A(x) (x - x_e) + B(x) (u - u_e),  y - y_e = C(x) (x - x_e)"
                f"\nabout x_e = {_show(self.xeq)}, u_e = {_show(self.ueq)}; "
                f"{self.nodes} Gauss-Legendre nodes, derivative "
                f"{self.derivative!r}"
                + (f"\nParameters: {list(self.params)}" if self.params else ""))


def sdresys_from_nlsys(system: ct.NonlinearIOSystem,
                       xeq: Optional[ArrayLike] = None,
                       ueq: Optional[ArrayLike] = None, *,
                       nodes: int = DEFAULT_NODES, derivative: str = "auto",
                       samples: int = 4, radius: float = 1.0, seed: int = 0,
                       eq_tol: float = 1e-8,
                       name: Optional[str] = None) -> MeanValueSDRESystem:
    """SDC form of a control-affine python-control system, automatically.

    The update function must be control-affine, ``f(x, u) = a(x) + b(x) u``,
    and ``(x_e, u_e)`` an equilibrium.  The result is an
    :class:`~sdrectl.SDRESystem` with the same states, inputs, outputs and
    parameters, whose SDC matrices are the mean-value factorization

    * ``A(x) = int_0^1 dF/dx(x_e + s (x - x_e)) ds``, ``F(x) = f(x, u_e)``,
      by Gauss–Legendre quadrature with `nodes` points, plus the rank-one
      correction of :func:`secant_correction`, so that ``A(x) (x - x_e) =
      F(x) - F(x_e)`` holds to rounding whatever the quadrature error;
    * ``B(x) = b(x)``, from differences of ``f`` in each input;
    * ``C(x)`` from the output function ``h`` as ``A`` from ``F``, so that
      ``y - y_e = C(x) (x - x_e)``; the identity when the system has no
      output function (its outputs are its states).

    Then ``f(x, u) = A(x) (x - x_e) + B(x) (u - u_e)`` exactly (in discrete
    time ``f(x, u) - x_e``).  The construction is exact for polynomial
    dynamics of degree ``<= 2 nodes`` even before the correction, and gives
    the familiar ``sin(theta) = sinc(theta/pi) theta`` for a pendulum.  See
    :class:`MeanValueSDRESystem` for what the returned system evaluates and
    how to regulate about a non-zero equilibrium.

    Parameters
    ----------
    system : control.NonlinearIOSystem
        A continuous- or discrete-time system with its own update function
        ``updfcn(t, x, u, params)`` written in NumPy, time-invariant, and an
        optional output function without direct feedthrough.
    xeq, ueq : array_like, optional
        The equilibrium; default the origin (zeros).
    nodes : int, optional
        Gauss–Legendre points of the mean-value integral; each costs one
        Jacobian.  Default :data:`DEFAULT_NODES` (8).
    derivative : {'auto', 'complex', 'central', 'jax'}, optional
        How Jacobians are taken.  ``'complex'``: complex steps, exact to
        rounding, ``n`` calls per Jacobian; refused if the function does not
        propagate a complex state (``math.sin``, a float array, ``abs``, a
        comparison).  ``'central'``: central differences, about 1e-10
        relative, ``2 n`` calls.  ``'auto'`` (default): complex steps when
        they agree with central differences at the check points, else
        central differences.  ``'jax'``: ``jax.jacfwd``, for functions
        written with ``jax.numpy`` (JAX installed, 64-bit mode on).
    samples : int, optional
        Random states (and inputs) at which the system is checked to be
        control-affine, time-invariant and free of feedthrough, and the
        derivative method is validated.  Default 4.
    radius : float, optional
        The check points are ``x_e + radius max(1, |x_e|) N(0, 1)`` (and
        likewise for ``u``); shrink it for a model defined only near its
        equilibrium.  Default 1.
    seed : int, optional
        Seed of the check points.  Default 0.
    eq_tol : float, optional
        Largest accepted ``|f(x_e, u_e)|``, relative to the terms that
        cancel there (and at least 1).  Default 1e-8.
    name : str, optional
        Name of the new system; default the name of `system`.

    Returns
    -------
    MeanValueSDRESystem

    Raises
    ------
    SDREArgumentError
        If `system` is not a nonlinear I/O system with an update function,
        is not control-affine, depends on time, has direct feedthrough, or
        if ``(x_e, u_e)`` is not an equilibrium, or the requested derivative
        cannot be taken.
    SDREDimensionError
        If `xeq`, `ueq` or a function's value has the wrong length.
    SDCEvaluationError
        If a function raises or returns NaN or inf, at construction or
        later; the message names the state and the input.

    See Also
    --------
    mean_value_jacobian, secant_correction, sdrectl.sdresys

    Examples
    --------
    A damped pendulum as a plain python-control system; the automatic SDC
    is the hand-made ``A21 = -sin(theta) / theta``:

    >>> import numpy as np, control as ct, sdrectl
    >>> def pendulum(t, x, u, params):
    ...     return [x[1], -np.sin(x[0]) - 0.1 * x[1] + u[0]]
    >>> sys = ct.nlsys(pendulum, states=['theta', 'omega'], inputs=['tau'],
    ...                name='pendulum')
    >>> pend = sdrectl.sdresys_from_nlsys(sys)
    >>> A, B, C = pend.sdc([2.0, 0.5])
    >>> bool(np.allclose(A, [[0, 1], [-np.sin(2.0) / 2.0, -0.1]], rtol=1e-14))
    True
    >>> B.T, pend.derivative
    (array([[0., 1.]]), 'complex')
    >>> ctrl = sdrectl.sdre_regulator(pend, Q=np.eye(2), R=1.0)
    >>> loop = ct.interconnect([pend, ctrl], outputs=['theta'])
    >>> resp = ct.input_output_response(loop, np.linspace(0, 10, 101),
    ...                                 initial_state=[3.0, 0.0])
    >>> bool(abs(np.ravel(resp.outputs)[-1]) < 1e-2)
    True
    """
    return MeanValueSDRESystem(system, xeq, ueq, nodes=nodes,
                               derivative=derivative, samples=samples,
                               radius=radius, seed=seed, eq_tol=eq_tol,
                               name=name)
