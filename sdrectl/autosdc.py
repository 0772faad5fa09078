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

from functools import lru_cache
from typing import Any, Callable, Optional

import numpy as np

from ._typing import ArrayLike, FloatArray
from .exceptions import SDREArgumentError, SDREDimensionError

__all__ = ["DEFAULT_NODES", "gauss_legendre", "mean_value_jacobian",
           "secant_correction"]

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
    """Make ``M dx = df`` hold to rounding by a rank-one correction.

    Returns ``M + r dx^T / (dx^T dx)`` with ``r = df - M dx``, which
    satisfies ``(M + r dx^T / dx^T dx) dx = df`` exactly in exact
    arithmetic.  The correction is skipped (`M` is returned as it is) when
    every entry of ``r`` is already at rounding level,
    ``|r_i| <= 8 eps (df_scale_i + (|M| |dx|)_i)``: it would only amplify
    the rounding noise of `df` by ``1 / |dx|`` near ``dx = 0``.  For a
    smooth ``F`` and the mean-value matrix of :func:`mean_value_jacobian`,
    ``r = O(|dx|^(2 nodes + 1))``, so the correction is continuous, vanishes
    at ``dx = 0`` (``M(x_e)`` stays the Jacobian there) and changes ``M`` by
    no more than the quadrature error.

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

    Examples
    --------
    >>> import numpy as np
    >>> from sdrectl.autosdc import secant_correction
    >>> M = secant_correction([[1.0, 0.0]], [1.0, 1.0], [3.0])
    >>> M, M @ [1.0, 1.0]
    (array([[2., 1.]]), array([3.]))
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
    if np.all(np.abs(r) <= 8 * _EPS * (scale + np.abs(M) @ np.abs(dx))):
        return M
    return M + np.outer(r, dx / (dx @ dx))
