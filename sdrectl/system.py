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
"""

from collections import namedtuple

import numpy as np
import control as ct

from .exceptions import SDREArgumentError, SDREDimensionError

__all__ = ["SDC", "SDRESystem", "sdresys"]

SDC = namedtuple("SDC", ["A", "B", "C"])
SDC.__doc__ = """State-dependent coefficient matrices ``(A, B, C)`` at one state."""


def _count(spec, what):
    """Number of signals in a python-control signal specification."""
    if spec is None:
        raise SDREArgumentError(
            f"SDRESystem needs `{what}`: an int or a list of signal names; "
            "received None")
    if isinstance(spec, (int, np.integer)):
        return int(spec)
    if isinstance(spec, str):
        return 1
    return len(spec)


def _as_state_vector(x, n):
    """Return `x` as a finite float vector of length `n`, or raise."""
    x = np.asarray(x, dtype=float).reshape(-1)
    if x.shape != (n,):
        raise SDREDimensionError(
            f"state `x` must have {n} entries; received {x.size}")
    if not np.all(np.isfinite(x)):
        bad = np.flatnonzero(~np.isfinite(x)).tolist()
        raise SDREArgumentError(
            f"state `x` must be finite; entries {bad} are {x[bad].tolist()}")
    return x


def _checked(M, shape, label):
    """Return `M` as a float array of `shape`, or raise naming `label`."""
    M = np.asarray(M, dtype=float)
    if M.shape != shape:
        if M.ndim == 1 and shape[1] == 1 and M.shape == (shape[0],):
            return M.reshape(shape)
        raise SDREDimensionError(
            f"{label} must return an array of shape {shape}; "
            f"received shape {M.shape}")
    return M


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

    def __init__(self, A=None, B=None, C=None, f=None, *, params=None,
                 states=None, inputs=None, outputs=None, dt=0, name=None,
                 **kwargs):
        for label, fun in (("A", A), ("B", B), ("C", C), ("f", f)):
            if fun is not None and not callable(fun):
                raise SDREArgumentError(
                    f"`{label}` must be a callable ({label}(x, params)); "
                    f"received {type(fun).__name__}")
        self._A_fun, self._B_fun, self._C_fun, self._f_fun = A, B, C, f
        n = _count(states, "states")
        _count(inputs, "inputs")          # raises when inputs are missing
        if isinstance(states, (int, np.integer)):
            states = [f"x[{i}]" for i in range(n)]
        if C is None and not self._overrides("sdc_C"):
            if outputs is None:
                outputs = list(states)    # same names: connect by name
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
    def sdc_A(self, x, params):
        """SDC system matrix ``A(x)``, shape ``(nstates, nstates)``."""
        return self._A_fun(x, params)

    def sdc_B(self, x, params):
        """SDC input matrix ``B(x)``, shape ``(nstates, ninputs)``."""
        return self._B_fun(x, params)

    def sdc_C(self, x, params):
        """SDC output matrix ``C(x)``, shape ``(noutputs, nstates)``.

        The default is the identity (the outputs are the states).
        """
        if self._C_fun is None:
            return np.eye(self.nstates)
        return self._C_fun(x, params)

    def sdc_f(self, x, params):
        """True drift ``f(x)``; the SDC form must satisfy ``A(x) x = f(x)``."""
        if self._f_fun is None:
            raise SDREArgumentError(
                f"{self.name}: check_sdc needs the true drift; construct the "
                "system with `f=` or override `sdc_f`")
        return self._f_fun(x, params)

    def sdc_matrices(self, x, params):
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

    def _evaluate(self, x, params, need_C=True):
        n, m = self.nstates, self.ninputs
        A, B, C = self.sdc_matrices(x, params)
        A = _checked(A, (n, n), f"{self.name}: A(x)")
        B = _checked(B, (n, m), f"{self.name}: B(x)")
        if need_C:
            C = _checked(C, (self._ny, n), f"{self.name}: C(x)")
        return SDC(A, B, C)

    def sdc(self, x, params=None):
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
            If `x` has the wrong length or a callable returns the wrong shape.
        SDREArgumentError
            If `x` contains NaN or inf.

        Examples
        --------
        >>> import sdrectl
        >>> sys = sdrectl.sdresys(lambda x, p: [[x[0]]], lambda x, p: [[1.0]],
        ...                       states=1, inputs=1)
        >>> A, B, C = sys.sdc([0.5])
        >>> A.shape, B.shape, C.shape
        ((1, 1), (1, 1), (1, 1))
        """
        x = _as_state_vector(x, self.nstates)
        return self._evaluate(x, self._merged(params))

    def check_sdc(self, x, params=None):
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

        Examples
        --------
        >>> import sdrectl
        >>> sys = sdrectl.sdresys(lambda x, p: [[x[0]]], lambda x, p: [[1.0]],
        ...                       f=lambda x, p: [x[0]**2], states=1, inputs=1)
        >>> sys.check_sdc([1.5])
        0.0
        """
        x = _as_state_vector(x, self.nstates)
        params = self._merged(params)
        A = self._evaluate(x, params, need_C=False).A
        f = np.asarray(self.sdc_f(x, params), dtype=float).reshape(-1)
        if f.shape != (self.nstates,):
            raise SDREDimensionError(
                f"{self.name}: f(x) must return {self.nstates} entries; "
                f"received shape {f.shape}")
        return float(np.max(np.abs(A @ x - f)))

    # --- python-control callbacks -------------------------------------------
    def _update(self, t, x, u, params):
        x = _as_state_vector(x, self.nstates)
        A, B, _ = self._evaluate(x, params, need_C=False)
        return A @ x + B @ np.asarray(u, dtype=float).reshape(-1)

    def _output(self, t, x, u, params):
        if self._C_fun is None and not self._overrides("sdc_C"):
            return np.array(x, dtype=float).reshape(-1)
        x = _as_state_vector(x, self.nstates)
        C = _checked(self.sdc_C(x, params), (self._ny, self.nstates),
                     f"{self.name}: C(x)")
        return C @ x

    def __str__(self):
        kind = "discrete-time" if ct.isdtime(self, strict=True) else \
            "continuous-time"
        rhs = "x[k+1] = A(x) x + B(x) u" if kind == "discrete-time" else \
            "dx/dt = A(x) x + B(x) u"
        out = ct.InputOutputSystem.__str__(self)
        out += f"\nSDC form ({kind}): {rhs},  y = C(x) x"
        if self.params:
            out += f"\nParameters: {list(self.params)}"
        return out


def sdresys(A, B, C=None, *, f=None, **kwargs):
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
