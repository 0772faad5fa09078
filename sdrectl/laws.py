r"""Frozen SDRE control laws: the gains at one state, with nothing stateful.

An SDRE controller freezes its model's SDC pair ``(A(x), B(x))`` at a
state, solves a Riccati equation for that pair and applies the resulting
*linear* law.  This module is that step and only that step; the block in
:mod:`sdrectl.controllers` adds the cache, the failure policy and the log.

Patterns (named as in :func:`control.create_statefbk_iosystem`)
---------------------------------------------------------------
``'refgain'`` (the paper's tracker, Eqs. 50–52)
    ``u = -K x + G z``: ``P`` solves the Riccati equation with the state
    weight ``H^T Q H`` (Eq. 50), ``s = -[(A - BK)^T]^{-1} H^T Q z`` (Eq. 51,
    sign corrected) and ``u = -R^{-1} B^T (P x - s)`` (Eq. 52).  It tracks a
    reference exactly only where holding it needs no input; elsewhere it
    settles with an offset (the frozen closed loop's equilibrium is not
    ``H x = z``).
``'trajgen'``
    ``u = u_d - K (x - x_d)``: the desired state ``x_d`` and input ``u_d``
    come from a trajectory generator (a model inversion), and ``K`` is the
    frozen LQ gain of the weighted error ``H (x - x_d)``.
Integral action (both patterns)
    The controller integrates ``e_I = C (x - x_d)`` (trajgen) or
    ``e_I = C x - r[:q]`` (refgain), with ``C`` the ``(q, n)``
    ``integral_action`` matrix, and the Riccati equation is solved for the
    augmented pair

    .. math::  A_a = \begin{bmatrix} A & 0 \\ C & 0 \end{bmatrix}, \quad
               B_a = \begin{bmatrix} B \\ 0 \end{bmatrix}

    (discrete designs: ``[[A, 0], [C, I]]``, the summer of
    :func:`control.dlqr`), with ``Q`` the weight of the augmented vector
    ``[H x; x_I]`` as :func:`control.lqr` takes it with ``integral_action``.

Designs
-------
``'continuous'``
    The continuous-time Riccati equation of the frozen pair, also when the
    block is sampled and its output held between samples (the paper's
    choice).
``'sampled'``
    The frozen pair is discretized exactly for a zero-order hold of the
    sample time (the matrix exponential of ``[[A, B], [0, 0]] dt``) and the
    discrete Riccati equation is solved for it: the gain is then optimal
    for the sampled-data loop at that state.

A discrete-time model is always designed with the discrete equation.
"""

from dataclasses import dataclass
from typing import Optional

import numpy as np
import scipy.linalg

from ._typing import FloatArray
from .riccati import RiccatiSolution, WarmRiccati, care, dare

__all__ = ["FrozenLaw", "augment_with_integrators", "zoh_pair",
           "reference_gain", "frozen_law"]


@dataclass(frozen=True)
class FrozenLaw:
    """The linear law of one frozen state.

    Attributes
    ----------
    K : ndarray, shape (m, n + q)
        State-feedback gain; columns ``n:`` act on the integrator states.
    G : ndarray, shape (m, p) or None
        Reference gain of the ``'refgain'`` pattern (None otherwise).
    solution : RiccatiSolution
        The verified Riccati solution the gains come from.
    A, B : ndarray
        The design pair (augmented, and discretized for a sampled design):
        what the pointwise diagnostics examine.
    W : ndarray
        The design's state weight ``blkdiag(H^T Q_y H, Q_I)``.
    discrete : bool
        Whether the design equation was the discrete one.
    """

    K: np.ndarray
    G: Optional[np.ndarray]
    solution: RiccatiSolution
    A: np.ndarray
    B: np.ndarray
    W: np.ndarray
    discrete: bool


def augment_with_integrators(A: FloatArray, B: FloatArray, C: FloatArray,
                             discrete: bool = False) -> tuple[FloatArray, FloatArray]:
    """The augmented SDC pair of integral action.

    Parameters
    ----------
    A : ndarray, shape (n, n)
    B : ndarray, shape (n, m)
    C : ndarray, shape (q, n)
        ``integral_action``: the integrators integrate ``C x`` (less its
        reference).
    discrete : bool, optional
        ``x_I[k+1] = x_I[k] + C x[k]`` instead of ``x_I' = C x``.

    Returns
    -------
    Aa : ndarray, shape (n + q, n + q)
    Ba : ndarray, shape (n + q, m)

    Examples
    --------
    >>> import numpy as np
    >>> from sdrectl.laws import augment_with_integrators
    >>> Aa, Ba = augment_with_integrators(np.zeros((2, 2)), np.ones((2, 1)),
    ...                                   np.array([[1.0, 0.0]]))
    >>> Aa.tolist(), Ba.ravel().tolist()
    ([[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [1.0, 0.0, 0.0]], [1.0, 1.0, 0.0])
    """
    n, m = B.shape
    q = C.shape[0]
    lower = np.hstack([C, np.eye(q) if discrete else np.zeros((q, q))])
    Aa = np.vstack([np.hstack([A, np.zeros((n, q))]), lower])
    Ba = np.vstack([B, np.zeros((q, m))])
    return Aa, Ba


def zoh_pair(A: FloatArray, B: FloatArray, dt: float) -> tuple[FloatArray, FloatArray]:
    """Exact zero-order-hold discretization of the pair ``(A, B)``.

    ``Ad = e^{A dt}``, ``Bd = ∫_0^dt e^{A s} ds B``, from one matrix
    exponential of ``[[A, B], [0, 0]] dt`` (the same as
    :func:`control.c2d` with ``method='zoh'``).

    Examples
    --------
    >>> import numpy as np
    >>> from sdrectl.laws import zoh_pair
    >>> Ad, Bd = zoh_pair(np.array([[0.0]]), np.array([[1.0]]), 0.5)
    >>> float(Ad[0, 0]), float(Bd[0, 0])
    (1.0, 0.5)
    """
    n, m = B.shape
    M = np.zeros((n + m, n + m))
    M[:n, :n] = A
    M[:n, n:] = B
    E = scipy.linalg.expm(M * dt)
    return E[:n, :n], E[:n, n:]


def reference_gain(A: FloatArray, B: FloatArray, R: FloatArray, X: FloatArray, K: FloatArray,
                   HtQ: FloatArray, discrete: bool) -> FloatArray:
    """Reference gain ``G`` of ``u = -K x + G z`` (Eqs. (51)–(52)).

    Continuous time, from the costate ``lambda = P x - s`` of the LQ
    tracking problem: ``sdot = -(A - B K)^T s - H^T Q z``, whose steady
    state is ``s = -[(A - B K)^T]^{-1} H^T Q z``; Eq. (51) of the paper
    prints it without the minus sign, and with the printed sign the
    reference pushes the plant away from ``z``.  Then
    ``u = -R^{-1} B^T (P x - s)``.  In discrete time the steady state of
    ``v = (A - B K)^T v + H^T Q z`` gives
    ``u = -K x + (R + B^T P B)^{-1} B^T v``.

    Parameters
    ----------
    A, B, R, X, K : ndarray
        Design pair, input weight, Riccati solution and its gain.
    HtQ : ndarray, shape (n, p)
        ``H^T Q``.
    discrete : bool
    """
    Acl = A - B @ K
    if discrete:
        v = np.linalg.solve(np.eye(A.shape[0]) - Acl.T, HtQ)
        return np.linalg.solve(R + B.T @ X @ B, B.T @ v)
    s = -np.linalg.solve(Acl.T, HtQ)
    return np.linalg.solve(R, B.T @ s)


def frozen_law(A: FloatArray, B: FloatArray, H: FloatArray, Q: FloatArray, R: FloatArray, *,
               integral: Optional[FloatArray] = None, pattern: str = "trajgen",
               design: str = "continuous", dt: float = 0.0,
               discrete_model: bool = False, method: str = "auto",
               rtol: float = 1e-8, X0: Optional[FloatArray] = None,
               validated: bool = False, solver: Optional[WarmRiccati] = None
               ) -> FrozenLaw:
    """Solve the frozen problem at one state and return its :class:`FrozenLaw`.

    Parameters
    ----------
    A, B : ndarray
        The model's SDC pair at the state, ``(n, n)`` and ``(n, m)``.
    H : ndarray, shape (p, n)
        Weighted output map (tracked output for ``'refgain'``).
    Q : ndarray, shape (p + q, p + q)
        Weight of ``[H x; x_I]`` (``q = 0`` without integral action).
    R : ndarray, shape (m, m)
    integral : ndarray, shape (q, n), optional
        ``integral_action``.
    pattern : {'trajgen', 'refgain', 'regulator'}
        ``'refgain'`` also computes the reference gain ``G``.
    design : {'continuous', 'sampled'}
    dt : float
        Sample time (``design='sampled'``).
    discrete_model : bool
        The model is itself discrete-time (``x[k+1] = A x + B u``).
    method, rtol, X0 : optional
        Passed to :func:`sdrectl.care` / :func:`sdrectl.dare`.
    validated : bool, optional
        ``Q`` and ``R`` were validated once (constant weights), so the
        solver need not check them again (:func:`sdrectl.care`).
    solver : sdrectl.riccati.WarmRiccati, optional
        A warm-started solver to use instead of a cold ``care``/``dare``
        (its ``discrete`` must match the design).

    Returns
    -------
    FrozenLaw

    Raises
    ------
    RiccatiError
        If the frozen problem has no verified stabilizing solution.

    Examples
    --------
    The double integrator with ``Q = I``, ``R = 1``:

    >>> import numpy as np
    >>> from sdrectl.laws import frozen_law
    >>> A, B = np.array([[0., 1.], [0., 0.]]), np.array([[0.], [1.]])
    >>> law = frozen_law(A, B, np.eye(2), np.eye(2), np.eye(1))
    >>> law.K.round(6).tolist()
    [[1.0, 1.732051]]
    """
    return _Design(H, Q, integral, pattern, design, dt, discrete_model).law(
        A, B, R, method=method, rtol=rtol, X0=X0, validated=validated,
        solver=solver)


class _Design:
    """What :func:`frozen_law` computes from ``H``, ``Q`` and the options
    alone (the weight ``W``, ``H_a^T Q``): done once by a controller whose
    weights are constant, then :meth:`law` per state."""

    __slots__ = ("sampled", "discrete", "dt", "integral", "refgain", "W",
                 "HtQ")

    def __init__(self, H, Q, integral, pattern, design, dt, discrete_model):
        self.sampled = design == "sampled" and not discrete_model
        self.discrete = discrete_model or self.sampled
        self.dt = dt
        n = H.shape[1]
        p = H.shape[0]
        q = 0 if integral is None else integral.shape[0]
        self.integral = integral if q else None
        if q:
            Ha = np.zeros((p + q, n + q))
            Ha[:p, :n] = H
            Ha[p:, n:] = np.eye(q)
            W = Ha.T @ Q @ Ha
        else:
            Ha, W = H, H.T @ Q[:p, :p] @ H
        self.W = np.ascontiguousarray(0.5 * (W + W.T))
        self.refgain = pattern == "refgain"
        # the reference enters only the output rows: z_a = [z; 0]
        self.HtQ = (np.ascontiguousarray(Ha.T @ Q[:, :p]) if self.refgain
                    else None)

    def law(self, A, B, R, *, method="auto", rtol=1e-8, X0=None,
            validated=False, solver=None):
        """The :class:`FrozenLaw` of the SDC pair ``(A, B)``."""
        discrete, W = self.discrete, self.W
        if self.sampled:
            A, B = zoh_pair(A, B, self.dt)
        if self.integral is not None:
            A, B = augment_with_integrators(A, B, self.integral, discrete)
        G = None
        if solver is not None and validated and not discrete:
            sol, G = solver._solve_lean(A, B, W, R, self.HtQ)
        elif solver is not None:
            sol = solver.solve(A, B, W, R, validated=validated)
        else:
            solve = dare if discrete else care
            sol = solve(A, B, W, R, method=method, rtol=rtol, X0=X0,
                        validated=validated)
        if self.HtQ is not None and G is None:          # refgain
            G = reference_gain(A, B, R, sol.X, sol.K, self.HtQ, discrete)
        return _frozen(sol.K, G, sol, A, B, W, discrete)


def _frozen(K, G, solution, A, B, W, discrete):
    """``FrozenLaw(K, G, solution, A, B, W, discrete)`` without the frozen
    dataclass's ``__init__`` (one ``object.__setattr__`` per field), as
    :func:`sdrectl.riccati._fast_solution` builds its solutions."""
    law = object.__new__(FrozenLaw)
    law.__dict__.update(K=K, G=G, solution=solution, A=A, B=B, W=W,
                        discrete=discrete)
    return law
