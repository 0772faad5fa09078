"""State-dependent coefficient (SDC) systems as python-control I/O systems.

An SDC system is a nonlinear system written in the pseudo-linear form

.. math::

    \\dot x = A(x)\\,x + B(x)\\,u, \\qquad y = C(x)\\,x

(Eq. (43) and Eq. (49) of the paper), or, in discrete time,
``x[k+1] = A(x[k]) x[k] + B(x[k]) u[k]``.  :class:`SDRESystem` is a
:class:`control.NonlinearIOSystem` whose update and output functions are
built from the SDC matrices, so it works wherever python-control expects a
nonlinear system (``interconnect``, ``input_output_response``,
``linearize``, ``find_eqpt``), and it also exposes the matrices themselves
to the SDRE controllers in :mod:`sdrectl.controllers`.

Bad values
----------
Every matrix a callable returns is checked: a wrong shape or a ragged
sequence raises :class:`~sdrectl.SDREDimensionError`; complex, sparse,
string or object values raise :class:`~sdrectl.SDREArgumentError` (nothing
is cast silently); NaN or inf at a finite state raises
:class:`~sdrectl.SDCEvaluationError`, which names the callable and carries
the state (``.state``, ``.callable_name``).  It is an
:class:`~sdrectl.SDCDomainError`, so the SDRE controllers apply their
failure policy to it.  No NaN or inf leaves ``sdc``, ``dynamics``,
``output`` or ``check_sdc``.

Pickling and threads
--------------------
An :class:`SDRESystem` pickles whenever its callables do (module-level
functions or picklable callable objects; lambdas need ``cloudpickle``), and
a round trip gives bit-identical results.  The system keeps no state of its
own between calls, so one instance may be shared between threads if its
callables are thread-safe, with one caveat inherited from python-control:
``dynamics(t, x, u, params)`` and ``output(...)`` store `params` on the
system before evaluating it, so threads sharing a system must pass the same
parameters (or none) there.  :meth:`SDRESystem.sdc`,
:meth:`SDRESystem.check_sdc` and the controllers' evaluation take their
parameters explicitly and do not have that restriction.
"""

import math
from collections import namedtuple
from collections.abc import Mapping
from typing import Any, Optional, Sequence, Union, cast

import numpy as np
import control as ct
from scipy import sparse

from . import _pickling  # noqa: F401  (interconnected loops pickle)
from ._typing import ArrayLike, FloatArray, MatrixFunction, Params, Signals
from .exceptions import (SDCEvaluationError, SDREArgumentError,
                         SDREDimensionError)

__all__ = ["SDC", "SDRESystem", "sdresys"]

SDC = namedtuple("SDC", ["A", "B", "C"])
SDC.__doc__ = """State-dependent coefficient matrices ``(A, B, C)`` at one state."""


def _check_name_and_params(name: Any, params: Any) -> None:
    """`name` is a str or None, `params` a dict (mapping) or None."""
    if name is not None and not isinstance(name, str):
        raise SDREArgumentError(
            f"name must be a str or None; received {name!r} "
            f"({type(name).__name__})")
    if params is not None and not isinstance(params, Mapping):
        raise SDREArgumentError(
            f"params must be a dict of parameter values or None; received "
            f"{params!r} ({type(params).__name__})")


def _check_timebase(dt: Any) -> None:
    """python-control's timebases: 0, a positive sample time, True or None."""
    if dt is None or dt is True:
        return
    if not isinstance(dt, (bool, np.bool_)):
        try:
            value = float(dt)
        except (TypeError, ValueError):
            value = math.nan
        if math.isfinite(value) and value >= 0:
            return
    raise SDREArgumentError(
        f"dt must be 0 (continuous time), a positive sample time, True "
        f"(discrete, unspecified) or None; received {dt!r}")


def _count(spec, what):
    """Number of signals in a python-control signal specification (>= 1)."""
    if spec is None:
        raise SDREArgumentError(
            f"SDRESystem needs `{what}`: an int or a list of signal names; "
            "received None")
    if isinstance(spec, (bool, np.bool_)) or not (
            isinstance(spec, (int, np.integer, str)) or hasattr(spec, "__len__")):
        raise SDREArgumentError(
            f"`{what}` must be an int >= 1 or a list of signal names; "
            f"received {spec!r} ({type(spec).__name__})")
    count = 1 if isinstance(spec, str) else \
        int(spec) if isinstance(spec, (int, np.integer)) else len(spec)
    if count < 1:
        raise SDREArgumentError(
            f"`{what}` must be an int >= 1 or a non-empty list of signal "
            f"names; received {spec!r}")
    return count


def _nonfinite_entries(a):
    """Indices and values of the first few non-finite entries of `a`."""
    idx = np.argwhere(~np.isfinite(a))[:4]
    return ", ".join(f"{tuple(int(i) for i in ij)}: {a[tuple(ij)]}"
                     for ij in idx)


def _finite_vector(v, size, what="state `x`", names=None,
                   check_finite=True):
    """`v` as a float vector of `size` entries (finite unless not
    `check_finite`), or raise naming it as `what` and listing `names`."""
    try:
        v = np.asarray(v, dtype=float).reshape(-1)
    except (TypeError, ValueError) as exc:
        raise SDREArgumentError(
            f"{what} must be a vector of {size} real numbers; received "
            f"{type(v).__name__} ({exc})") from None
    if v.shape != (size,):
        listed = "" if names is None else f" {list(names)}"
        raise SDREDimensionError(
            f"{what} must have {size} entries{listed}; received {v.size}")
    if check_finite and not np.isfinite(v).all():
        bad = np.flatnonzero(~np.isfinite(v)).tolist()
        raise SDREArgumentError(
            f"{what} must be finite; entries {bad} are {v[bad].tolist()}")
    return v


def _as_real_array(M, label):
    """`M` as a real float ndarray, or raise naming `label` (no shape check).

    Rejects sparse matrices, ragged sequences, strings, objects and complex
    values instead of letting numpy cast them (a complex ``A(x)`` would
    otherwise lose its imaginary part with only a ``ComplexWarning``).
    """
    if type(M) is np.ndarray and M.dtype == np.float64:
        return M                        # fast path: every time step
    if sparse.issparse(M):
        raise SDREArgumentError(
            f"{label} must return a dense array; received a scipy.sparse "
            f"{type(M).__name__} (convert it with .toarray())")
    if isinstance(M, (str, bytes)):
        raise SDREArgumentError(
            f"{label} must return a real array; received the string {M!r}")
    try:
        M = np.asarray(M)
    except ValueError as exc:           # ragged nested sequences
        raise SDREDimensionError(
            f"{label} must return a rectangular array; received a ragged "
            f"{type(M).__name__} ({exc})") from None
    if np.iscomplexobj(M):
        raise SDREArgumentError(
            f"{label} must return real values; received dtype {M.dtype} "
            "(complex SDC matrices are not supported)")
    if not (np.issubdtype(M.dtype, np.number) or M.dtype == np.bool_):
        raise SDREArgumentError(
            f"{label} must return an array of real numbers; received dtype "
            f"{M.dtype} ({type(M).__name__})")
    return np.asarray(M, dtype=float)


def _checked(M, shape, label):
    """Return `M` as a real float array of `shape`, or raise naming `label`.

    Finiteness is checked separately (:func:`_require_finite`), where the
    state is known.
    """
    M = _as_real_array(M, label)
    if M.shape != shape:
        if M.ndim == 1 and shape[1] == 1 and M.shape == (shape[0],):
            return M.reshape(shape)
        raise SDREDimensionError(
            f"{label} must return an array of shape {shape}; "
            f"received shape {M.shape}")
    return M


def _require_finite(M, system, callable_name, x):
    """Raise :class:`SDCEvaluationError` unless every entry of `M` is finite."""
    if np.isfinite(M).all():
        return M
    raise SDCEvaluationError(
        f"{system}: {callable_name} returned NaN or inf at the finite state "
        f"x = {np.array2string(np.asarray(x), precision=6)} (entries "
        f"{_nonfinite_entries(np.atleast_1d(M))})",
        state=x, callable_name=callable_name, system=system)


class SDRESystem(ct.NonlinearIOSystem):
    """Nonlinear I/O system in state-dependent coefficient (SDC) form.

    The update function is ``A(x) @ x + B(x) @ u`` and the output function
    ``C(x) @ x`` (Eqs. (43) and (49)).  The SDC matrices are given either
    as callables or, in subclasses, by overriding :meth:`sdc_A`,
    :meth:`sdc_B`, :meth:`sdc_C` (and optionally :meth:`sdc_matrices` to
    evaluate them together, and :meth:`sdc_f` for the true drift).

    Parameters
    ----------
    A : callable, optional
        ``A(x, params) -> (n, n) array``.  Required unless a subclass
        overrides :meth:`sdc_A`.
    B : callable, optional
        ``B(x, params) -> (n, m) array``.  Required unless a subclass
        overrides :meth:`sdc_B`.
    C : callable, optional
        ``C(x, params) -> (p, n) array``.  Default: the identity, so the
        outputs are the states.
    f : callable, optional
        True drift ``f(x, params) -> (n,) array`` with ``f(x) = A(x) x``.
        Only used by :meth:`check_sdc`.
    params : dict, optional
        Default parameter values, passed to the callables and merged with
        the ``params`` given to simulations exactly as in
        :class:`control.NonlinearIOSystem`.
    states, inputs : int or list of str
        Number or names of the states and inputs (required).
    outputs : int or list of str, optional
        Number or names of the outputs.  Default: the state names when no
        `C` is given; required when `C` is given.
    dt : None, True or float, optional
        Timebase: 0 (default) for continuous time, ``dt > 0`` for a
        discrete-time system ``x[k+1] = A(x)x + B(x)u``.
    name : str, optional
        System name.

    See Also
    --------
    sdresys, control.NonlinearIOSystem, sdrectl.sdre_regulator

    Examples
    --------
    The scalar system ``xdot = x**2 + u`` in SDC form ``A(x) = x``:

    >>> import numpy as np, control as ct, sdrectl
    >>> sys = sdrectl.SDRESystem(
    ...     A=lambda x, p: [[x[0]]], B=lambda x, p: [[1.0]],
    ...     f=lambda x, p: [x[0]**2], states=['x'], inputs=['u'])
    >>> sys.sdc([2.0]).A
    array([[2.]])
    >>> float(sys.dynamics(0, [2.0], [1.0])[0])
    5.0
    >>> sys.check_sdc([3.0])
    0.0
    """

    def __init__(self, A: Optional[MatrixFunction] = None,
                 B: Optional[MatrixFunction] = None,
                 C: Optional[MatrixFunction] = None,
                 f: Optional[MatrixFunction] = None, *, params: Params = None,
                 states: Signals = None, inputs: Signals = None,
                 outputs: Signals = None, dt: Union[float, bool, None] = 0,
                 name: Optional[str] = None, **kwargs: Any) -> None:
        _check_name_and_params(name, params)
        _check_timebase(dt)
        for label, fun in (("A", A), ("B", B), ("C", C), ("f", f)):
            if fun is not None and not callable(fun):
                raise SDREArgumentError(
                    f"`{label}` must be a callable ({label}(x, params)); "
                    f"received {type(fun).__name__}")
        # Any: the checks below guarantee a callable wherever one is called
        self._A_fun: Any = A
        self._B_fun: Any = B
        self._C_fun: Any = C
        self._f_fun: Any = f
        n = _count(states, "states")
        _count(inputs, "inputs")          # raises when inputs are missing
        if isinstance(states, (int, np.integer)):
            states = [f"x[{i}]" for i in range(n)]
        if C is None and not self._overrides("sdc_C"):
            if outputs is None:
                outputs = list(cast(Sequence[str], states))  # connect by name
            elif _count(outputs, "outputs") != n:
                raise SDREDimensionError(
                    f"without C(x) the outputs are the {n} states; "
                    f"received {_count(outputs, 'outputs')} output names")
        elif outputs is None:
            raise SDREArgumentError(
                "SDRESystem with an output map C(x) needs `outputs`: "
                "an int or a list of output names; received None")
        if A is None and not self._overrides("sdc_A") \
                and not self._overrides("sdc_matrices"):
            raise SDREArgumentError(
                "SDRESystem needs the SDC matrix A(x): pass `A=` or "
                "override `sdc_A`")
        if B is None and not self._overrides("sdc_B") \
                and not self._overrides("sdc_matrices"):
            raise SDREArgumentError(
                "SDRESystem needs the SDC matrix B(x): pass `B=` or "
                "override `sdc_B`")
        super().__init__(
            self._update, self._output, params=params, states=states,
            inputs=inputs, outputs=outputs, dt=dt, name=name, **kwargs)
        self._ny = _count(outputs, "outputs")

    def _overrides(self, method):
        return getattr(type(self), method) is not getattr(SDRESystem, method)

    # --- SDC matrices: override these in subclasses ----------------------
    def sdc_A(self, x: FloatArray, params: dict[str, Any]) -> ArrayLike:
        """SDC system matrix ``A(x)``, shape ``(nstates, nstates)``."""
        return self._A_fun(x, params)

    def sdc_B(self, x: FloatArray, params: dict[str, Any]) -> ArrayLike:
        """SDC input matrix ``B(x)``, shape ``(nstates, ninputs)``."""
        return self._B_fun(x, params)

    def sdc_C(self, x: FloatArray, params: dict[str, Any]) -> ArrayLike:
        """SDC output matrix ``C(x)``, shape ``(noutputs, nstates)``.

        The default is the identity (the outputs are the states).
        """
        if self._C_fun is None:
            return np.eye(self.nstates)
        return self._C_fun(x, params)

    def sdc_f(self, x: FloatArray, params: dict[str, Any]) -> ArrayLike:
        """True drift ``f(x)``; the SDC form must satisfy ``A(x) x = f(x)``."""
        if self._f_fun is None:
            raise SDREArgumentError(
                f"{self.name}: check_sdc needs the true drift; construct the "
                "system with `f=` or override `sdc_f`")
        return self._f_fun(x, params)

    def sdc_matrices(self, x: FloatArray, params: dict[str, Any]) -> Any:
        """Evaluate ``(A, B, C)`` together.

        Override this when the three matrices share work (for a robot, the
        inverse of the mass matrix).  The default calls :meth:`sdc_A`,
        :meth:`sdc_B` and :meth:`sdc_C`.
        """
        return self.sdc_A(x, params), self.sdc_B(x, params), \
            self.sdc_C(x, params)

    # --- public evaluation -------------------------------------------------
    def _merged(self, params):
        merged = dict(self.params)
        if params:
            merged.update(params)
        return merged

    def _matrices(self, x, params, need_C):
        """SDC matrices at a checked state: shapes and types checked, not
        finiteness."""
        n, m = self.nstates, self.ninputs
        A, B, C = self.sdc_matrices(x, params)
        if not (type(A) is np.ndarray and A.dtype == np.float64
                and A.shape == (n, n)):
            A = _checked(A, (n, n), f"{self.name}: A(x)")
        if not (type(B) is np.ndarray and B.dtype == np.float64
                and B.shape == (n, m)):
            B = _checked(B, (n, m), f"{self.name}: B(x)")
        if need_C:
            C = _checked(C, (self._ny, n), f"{self.name}: C(x)")
        return A, B, C

    def _evaluate(self, x, params, need_C=True):
        """Checked ``SDC(A, B, C)`` at the finite state `x` (controller entry).

        Raises :class:`~sdrectl.SDCEvaluationError` when a matrix has NaN or
        inf entries (naming the matrix and the state).
        """
        A, B, C = self._matrices(x, params, need_C)
        _require_finite(A, self.name, "A(x)", x)
        _require_finite(B, self.name, "B(x)", x)
        if need_C:
            _require_finite(C, self.name, "C(x)", x)
        return SDC(A, B, C)

    def sdc(self, x: ArrayLike, params: Params = None) -> "SDC":
        """SDC matrices at the state `x`.

        Parameters
        ----------
        x : array_like
            State, length ``nstates``.  Must be finite.
        params : dict, optional
            Parameter values, merged over the system's defaults.

        Returns
        -------
        SDC
            Named triple ``(A, B, C)`` of float arrays.

        Raises
        ------
        SDREDimensionError
            If `x` has the wrong length or a callable returns the wrong
            shape (or a ragged sequence).
        SDREArgumentError
            If `x` contains NaN or inf, or a callable returns something that
            is not a dense real array (complex, sparse, strings, objects).
        SDCEvaluationError
            If a callable returns NaN or inf at the (finite) state `x`.

        Examples
        --------
        >>> import sdrectl
        >>> sys = sdrectl.sdresys(lambda x, p: [[x[0]]], lambda x, p: [[1.0]],
        ...                       states=1, inputs=1)
        >>> A, B, C = sys.sdc([0.5])
        >>> A.shape, B.shape, C.shape
        ((1, 1), (1, 1), (1, 1))
        """
        x = _finite_vector(x, self.nstates)
        return self._evaluate(x, self._merged(params))

    def check_sdc(self, x: ArrayLike, params: Params = None) -> float:
        """Largest deviation ``max |A(x) x - f(x)|`` of the SDC from the drift.

        Parameters
        ----------
        x : array_like
            State at which to check the factorisation.
        params : dict, optional
            Parameter values, merged over the system's defaults.

        Returns
        -------
        float
            Absolute deviation (0 for an exact factorisation).

        Raises
        ------
        SDREArgumentError
            If no true drift was given (`f=` or :meth:`sdc_f`).
        SDCEvaluationError
            If ``A(x)`` or ``f(x)`` returns NaN or inf, or the deviation
            overflows (never a NaN result).

        Examples
        --------
        >>> import sdrectl
        >>> sys = sdrectl.sdresys(lambda x, p: [[x[0]]], lambda x, p: [[1.0]],
        ...                       f=lambda x, p: [x[0]**2], states=1, inputs=1)
        >>> sys.check_sdc([1.5])
        0.0
        """
        x = _finite_vector(x, self.nstates)
        params = self._merged(params)
        A = self._evaluate(x, params, need_C=False).A
        f = _as_real_array(self.sdc_f(x, params), f"{self.name}: f(x)")
        f = f.reshape(-1) if f.size == self.nstates else f
        if f.shape != (self.nstates,):
            raise SDREDimensionError(
                f"{self.name}: f(x) must return {self.nstates} entries; "
                f"received shape {f.shape}")
        _require_finite(f, self.name, "f(x)", x)
        return float(np.max(np.abs(
            _require_finite(A @ x - f, self.name, "A(x) x - f(x)", x))))

    # --- python-control callbacks -------------------------------------------
    def _update(self, t, x, u, params):
        x = _finite_vector(x, self.nstates)
        # finiteness of u is checked below, only if dx is not finite
        u = _finite_vector(u, self.ninputs, f"{self.name}: input `u`",
                           self.input_labels, check_finite=False)
        A, B, _ = self._matrices(x, params, need_C=False)
        dx = A @ x + B @ u
        if not np.isfinite(dx).all():
            # NaN/inf in A or B always reaches dx (0 * inf is NaN), so one
            # check on the hot path; find the culprit only on failure
            _require_finite(A, self.name, "A(x)", x)
            _require_finite(B, self.name, "B(x)", x)
            _finite_vector(u, self.ninputs, f"{self.name}: input `u`")
            _require_finite(dx, self.name, "A(x) x + B(x) u (overflow)", x)
        return dx

    def _output(self, t, x, u, params):
        x = _finite_vector(x, self.nstates)
        if self._C_fun is None and not self._overrides("sdc_C"):
            return x.copy()
        C = _checked(self.sdc_C(x, params), (self._ny, self.nstates),
                     f"{self.name}: C(x)")
        return _require_finite(C @ x, self.name, "C(x)", x)

    def __str__(self) -> str:
        kind = "discrete-time" if ct.isdtime(self, strict=True) else \
            "continuous-time"
        rhs = "x[k+1] = A(x) x + B(x) u" if kind == "discrete-time" else \
            "dx/dt = A(x) x + B(x) u"
        out = ct.InputOutputSystem.__str__(self)
        out += f"\nSDC form ({kind}): {rhs},  y = C(x) x"
        if self.params:
            out += f"\nParameters: {list(self.params)}"
        return out


class _InputSubsetSystem(SDRESystem):
    """The SDC model of `model` driven by some of its inputs only.

    ``B(x)`` keeps the columns `indices` of the model's; the other inputs
    are left out (a disturbance the controller does not drive: the
    ``control_indices`` of :func:`sdrectl.create_sdre_iosystem`, as in
    :func:`control.create_statefbk_iosystem`).  States, outputs,
    parameters, timebase and ``C(x)`` are the model's.

    Examples
    --------
    >>> import sdrectl
    >>> from sdrectl.system import _InputSubsetSystem
    >>> plant = sdrectl.sdresys(lambda x, p: [[-1.0]], lambda x, p: [[1.0, 2.0]],
    ...                         states=['x'], inputs=['u', 'd'])
    >>> sub = _InputSubsetSystem(plant, [0])
    >>> sub.input_labels, sub.sdc([1.0]).B
    (['u'], array([[1.]]))
    """

    def __init__(self, model: SDRESystem, indices: Sequence[int]) -> None:
        self.full = model
        self.indices = [int(i) for i in indices]
        super().__init__(
            states=list(model.state_labels),
            inputs=[model.input_labels[i] for i in self.indices],
            outputs=list(model.output_labels), params=dict(model.params),
            dt=model.dt, name=model.name)

    def sdc_matrices(self, x: FloatArray, params: dict[str, Any]) -> Any:
        A, B, C = self.full.sdc_matrices(x, params)
        B = _checked(B, (self.nstates, self.full.ninputs),
                     f"{self.full.name}: B(x)")
        return A, B[:, self.indices], C

    def sdc_A(self, x: FloatArray, params: dict[str, Any]) -> ArrayLike:
        return self.full.sdc_A(x, params)

    def sdc_B(self, x: FloatArray, params: dict[str, Any]) -> ArrayLike:
        return self.sdc_matrices(x, params)[1]

    def sdc_C(self, x: FloatArray, params: dict[str, Any]) -> ArrayLike:
        return self.full.sdc_C(x, params)

    def sdc_f(self, x: FloatArray, params: dict[str, Any]) -> ArrayLike:
        return self.full.sdc_f(x, params)


def sdresys(A: MatrixFunction, B: MatrixFunction, C: Optional[MatrixFunction] = None,
            *, f: Optional[MatrixFunction] = None, **kwargs: Any) -> SDRESystem:
    """Create an :class:`SDRESystem`, in the style of :func:`control.nlsys`.

    Parameters
    ----------
    A, B : callable
        SDC matrices ``A(x, params)`` and ``B(x, params)``.
    C : callable, optional
        Output matrix ``C(x, params)``; default identity.
    f : callable, optional
        True drift, used by :meth:`SDRESystem.check_sdc`.
    **kwargs
        ``states``, ``inputs``, ``outputs``, ``params``, ``dt``, ``name``:
        as for :class:`SDRESystem`.

    Returns
    -------
    SDRESystem

    Examples
    --------
    A pendulum ``theta'' = -sin(theta) + u`` with the SDC choice
    ``sin(theta) = (sin(theta)/theta) theta``:

    >>> import numpy as np, sdrectl
    >>> pend = sdrectl.sdresys(
    ...     lambda x, p: [[0, 1], [-np.sinc(x[0] / np.pi), 0]],
    ...     lambda x, p: [[0], [1]],
    ...     states=['theta', 'omega'], inputs=['tau'], name='pendulum')
    >>> pend.output_labels
    ['theta', 'omega']
    """
    return SDRESystem(A, B, C, f, **kwargs)
