"""Construction of an SDRE controller block: arguments, signals, weights.

:func:`controller_spec` checks the arguments of
:class:`sdrectl.SDREController` (raising the errors the block documents, in
the order it always has), lays out its signals (the input names, the sizes
``n, m, p, q`` and where the freezing state lies in the input vector) and
sets up its weights and output map.  The result is a frozen
:class:`ControllerSpec`, which the block copies onto its own attributes:
the per-step code reads plain instance attributes, never the spec.

:func:`user_inputs` checks the arguments of the block's ``control`` and
assembles them into an input vector of that layout.
:func:`square_weight` and :func:`checked_frozen_weights` are the weight
checks, shared by the constant weights (here, once) and the values of
callable weights (by the block, at each solve).

This module must not import :mod:`sdrectl.controllers`.
"""

import math
from dataclasses import dataclass
from typing import Any, Optional, Sequence, Union

import numpy as np
import control as ct

from ._typing import ArrayLike, FloatArray, Params, Signals, Weight
from .exceptions import SDREArgumentError, SDREDimensionError
from .laws import _Design
from .policy import FailurePolicy
from . import riccati as _riccati
from .riccati import _METHODS as RICCATI_METHODS, validate_weights
from .system import SDRESystem, _check_name_and_params

__all__ = ["PATTERNS", "DESIGNS", "ControllerSpec", "controller_spec",
           "freezing_slice", "user_inputs", "square_weight",
           "checked_frozen_weights"]

PATTERNS = ("refgain", "trajgen")
DESIGNS = ("continuous", "sampled")
_FREEZE_AT = ("x", "xd")


@dataclass(frozen=True, eq=False)
class ControllerSpec:
    """Everything an SDRE block fixes at construction.

    ``H``, ``Q``, ``R`` are float arrays or the user's callables (``H`` None
    for the default, the model's ``C(x)`` (refgain) or the identity);
    ``design_weight`` is the precomputed :class:`sdrectl.laws._Design` of
    constant weights, else None.
    """

    pattern: str
    tracking: bool
    design: str
    freeze_at: str
    policy: FailurePolicy
    method: str
    rtol: float
    warm_start: bool
    diagnostics: Union[bool, str]
    discrete_model: bool
    dt: Union[float, bool]
    n: int
    m: int
    C_int: Optional[FloatArray]
    q: int
    H: Any
    p: int
    Q: Any
    R: Any
    limits: Optional[tuple[FloatArray, FloatArray]]
    weights_vary: bool
    design_weight: Optional[_Design]
    inputs: list[str]
    outputs: list[str]
    name: str
    model_params: dict[str, Any]
    freeze_slice: slice


def controller_spec(model: Any, Q: Weight, R: Weight, *, H: Optional[Weight],
                    pattern: str, integral_action: Optional[ArrayLike],
                    freeze_at: str, design: str,
                    u_limits: Optional[tuple[ArrayLike, ArrayLike]],
                    dt: Any, on_failure: str, method: str, rtol: float,
                    warm_start: Optional[bool],
                    diagnostics: Union[bool, str], cache_size: Any,
                    ref_labels: Signals, xd_labels: Signals,
                    ud_labels: Signals, outputs: Optional[Sequence[str]],
                    name: Optional[str], params: Params) -> ControllerSpec:
    """Check the arguments of :class:`sdrectl.SDREController`, lay out its
    signals and set up its weights (the parameters are the block's)."""
    _check_model(model)
    if pattern not in ("regulator",) + PATTERNS:
        raise SDREArgumentError(
            f"feedfwd_pattern must be one of {PATTERNS}; received "
            f"{pattern!r}")
    _check_factored_about_origin(model, pattern)
    if design not in DESIGNS:
        raise SDREArgumentError(
            f"design must be one of {DESIGNS}; received {design!r}")
    if freeze_at not in _FREEZE_AT:
        raise SDREArgumentError(
            f"freeze_at must be one of {_FREEZE_AT}; received "
            f"{freeze_at!r}")
    if freeze_at == "xd" and pattern != "trajgen":
        raise SDREArgumentError(
            "freeze_at='xd' needs the desired state: use "
            "feedfwd_pattern='trajgen'")
    if method not in RICCATI_METHODS:
        raise SDREArgumentError(
            f"method must be one of {RICCATI_METHODS}; received "
            f"{method!r}")
    if not isinstance(cache_size, (int, np.integer)) or cache_size < 1:
        raise SDREArgumentError(
            f"cache_size must be a positive int; received {cache_size!r}")
    _check_diagnostics(diagnostics)
    policy = FailurePolicy(on_failure)
    rtol = _positive_tolerance(rtol, "rtol")
    _check_name_and_params(name, params)
    discrete_model = ct.isdtime(model, strict=True)
    if warm_start is None:
        # the compiled warm step pays (2.5x per control step on the
        # 2-RRR); the numpy Newton and the discrete Hewer step do not
        warm_start = (_riccati.COMPILED and _riccati.HAVE_NUMBA
                      and design == "continuous" and method == "auto"
                      and not discrete_model)
    dt = _check_dt(dt, design, model, discrete_model)

    n, m = model.nstates, model.ninputs
    C_int = _integral_matrix(integral_action, n)
    q = 0 if C_int is None else C_int.shape[0]
    if q and pattern == "regulator":
        raise SDREArgumentError(
            "integral_action needs a tracker: use sdre_tracker with "
            "feedfwd_pattern='trajgen' (x_d = 0 regulates)")
    H = _output_map(H, model)
    p = _weighted_size(H, Q, ref_labels, pattern, model, q)
    if pattern == "refgain" and q > p:
        raise SDREDimensionError(
            f"with feedfwd_pattern='refgain' the integrators integrate "
            f"C x - r[:q], so integral_action can have at most {p} rows "
            f"(one per reference); received {q}")
    Q = _weight(Q, "Q", p + q, _q_size_note(p, q))
    R = _weight(R, "R", m)
    if not callable(Q) and not callable(R):
        Q, R = validate_weights(Q, R, p + q, m)
    limits = _limits(u_limits, m)
    weights_vary = any(callable(W) for W in (Q, R, H))
    # constant weights and output map: the design weight once
    design_weight = None
    if not weights_vary and not (H is None and pattern == "refgain"):
        design_weight = _Design(np.eye(n) if H is None else H, Q, C_int,
                                pattern, design, dt, discrete_model)

    inputs = _input_names(pattern, model, n, m, p, ref_labels, xd_labels,
                         ud_labels)
    tracking = pattern != "regulator"
    if name is None:
        name = "sdre_tracker" if tracking else "sdre_regulator"
    if outputs is None:
        outputs = list(model.input_labels)
    elif len(outputs) != m:
        raise SDREDimensionError(
            f"outputs must name the model's {m} inputs; received "
            f"{len(outputs)} names")
    # The model's parameters live in the block, not in its ``params``:
    # ct.interconnect merges every subsystem's params into one dict that
    # overrides each subsystem's own, so a model sharing parameter names
    # with the plant would silently become the plant (or the plant the
    # model) and a deliberate model error would vanish.
    model_params = dict(model.params)
    if params:
        model_params.update(params)
    return ControllerSpec(
        pattern=pattern, tracking=tracking, design=design,
        freeze_at=freeze_at, policy=policy, method=method, rtol=rtol,
        warm_start=bool(warm_start),
        diagnostics="lean" if diagnostics is True else diagnostics,
        discrete_model=discrete_model, dt=dt, n=n, m=m, C_int=C_int, q=q,
        H=H, p=p, Q=Q, R=R, limits=limits, weights_vary=weights_vary,
        design_weight=design_weight, inputs=inputs,
        outputs=list(outputs), name=name, model_params=model_params,
        freeze_slice=freezing_slice(pattern, freeze_at, n, m, p))


def _check_factored_about_origin(model: Any, pattern: str) -> None:
    """Refuse a law that assumes ``f(x, u) = A(x) x + B(x) u`` for a model
    factored about another equilibrium (``sdresys_from_nlsys(sys, xeq,
    ueq)``): there ``f = A(x) (x - x_e) + B(x) (u - u_e)``, and the
    regulator's ``u = -K(x) x`` would regulate to the wrong point."""
    if pattern == "trajgen":
        return
    xeq, ueq = getattr(model, "xeq", None), getattr(model, "ueq", None)
    if any(v is not None and np.any(np.asarray(v) != 0) for v in (xeq, ueq)):
        raise SDREArgumentError(
            f"model is factored about x_e = {np.asarray(xeq).tolist()}, "
            f"u_e = {np.asarray(ueq).tolist()}, not the origin, and the "
            f"{pattern!r} law assumes f = A(x) x + B(x) u: use sdre_tracker("
            "..., feedfwd_pattern='trajgen') with the constant reference "
            "x_d = model.xeq, u_d = model.ueq (u = u_e - K(x) (x - x_e) is "
            "the SDRE regulator about x_e)")


def freezing_slice(pattern: str, freeze_at: str, n: int, m: int,
                   p: int) -> slice:
    """Where the freezing state lies in the block's input vector."""
    if pattern == "trajgen":
        return slice(0, n) if freeze_at == "xd" else slice(n + m, None)
    if pattern == "refgain":
        return slice(p, None)
    return slice(0, None)


def user_inputs(name: str, pattern: str, n: int, m: int, p: int, q: int,
                x: ArrayLike, z: Optional[ArrayLike],
                xd: Optional[ArrayLike], ud: Optional[ArrayLike],
                xi: Optional[ArrayLike]) -> tuple[FloatArray, FloatArray]:
    """The input vector and integrator state of a block named `name` from
    the arguments of :meth:`sdrectl.SDREController.control`."""
    x = _user_vector(x, n, "x", name)
    parts = {"z": z, "xd": xd, "ud": ud}
    what = {"z": "reference z", "xd": "desired state xd",
            "ud": "desired input ud"}
    wanted = {"regulator": (), "refgain": ("z",),
              "trajgen": ("xd", "ud")}[pattern]
    for label, value in parts.items():
        if label in wanted and value is None:
            raise SDREArgumentError(
                f"{name}: the {pattern} pattern needs the {what[label]}")
        if label not in wanted and value is not None:
            raise SDREArgumentError(
                f"{name}: the {pattern} pattern takes no {what[label]}")
    if pattern == "trajgen":
        inputs = np.concatenate([
            _user_vector(xd, n, "the desired state xd", name),
            _user_vector(ud, m, "the desired input ud", name), x])
    elif pattern == "refgain":
        inputs = np.concatenate([
            _user_vector(z, p, "the reference z", name), x])
    else:
        inputs = x
    xi = (np.zeros(q) if xi is None
          else _user_vector(xi, q, "the integrator state xi", name))
    return inputs, xi


def _user_vector(v: Any, size: int, label: str, name: str) -> FloatArray:
    # Any: user_inputs has checked that the parts its pattern needs are given
    v = np.asarray(v, dtype=float).reshape(-1)
    if v.size != size:
        raise SDREDimensionError(
            f"{name}: {label} must have {size} entries; received {v.size}")
    return v


def square_weight(W: ArrayLike, label: str, size: int, *, note: str = "",
                  frozen: bool = False) -> FloatArray:
    """A constant weight as a float ``(size, size)`` array (scalars if 1).

    `note` says where `size` comes from; `frozen`: `W` is a callable's
    value at one state (``label`` is then ``'Q(x)'`` or ``'R(x)'``), so the
    messages do not offer a callable instead.
    """
    alternative = "" if frozen else f" or a callable {label}(x, params)"
    W = np.asarray(W)
    if W.ndim == 0:
        if size != 1:
            raise SDREDimensionError(
                f"a scalar {label} needs a problem of size 1; here {label} "
                f"must be ({size}, {size}){note}; received the scalar "
                f"{W.item()!r}")
        W = W.reshape(1, 1)
    try:
        W = np.asarray(W, dtype=float)
    except (TypeError, ValueError) as exc:
        raise SDREArgumentError(
            f"{label} must be a real ({size}, {size}) array{alternative}"
            f"{note}; received {type(W).__name__}: {exc}") from None
    if W.shape != (size, size):
        raise SDREDimensionError(
            f"{label} must be a ({size}, {size}) array{alternative}{note}; "
            f"received shape {W.shape}")
    return W


def checked_frozen_weights(Q: ArrayLike, R: ArrayLike, H: ArrayLike, p: int,
                           q: int, n: int, m: int
                           ) -> tuple[FloatArray, FloatArray, FloatArray]:
    """The values of callable weights at one state, checked: ``Q`` of size
    ``p + q``, ``R`` of size ``m``, ``H`` of shape ``(p, n)``."""
    Q = square_weight(Q, "Q(x)", p + q, note=_q_size_note(p, q), frozen=True)
    R = square_weight(R, "R(x)", m, frozen=True)
    H = np.asarray(H, dtype=float)
    if H.shape != (p, n):
        raise SDREDimensionError(
            f"H(x) must have shape ({p}, {n}) to match Q; received "
            f"{H.shape}")
    Q, R = validate_weights(Q, R, p + q, m, names=("Q(x)", "R(x)"))
    return Q, R, H


def _is_discretized(model: Any) -> bool:
    return (isinstance(getattr(model, "continuous", None), SDRESystem)
            and hasattr(model, "integrator"))


def _check_model(model: Any) -> None:
    if isinstance(model, SDRESystem):
        return
    if _is_discretized(model):
        raise SDREArgumentError(
            "the controller model is a discretized system "
            f"({model.name!r}, from sdrectl.discretize), which has no "
            "SDC form; build the controller on its continuous model "
            "(`model.continuous`) with dt=model.dt, and choose "
            "design='sampled' (ZOH discretization of the frozen pair and "
            "the discrete Riccati equation) or design='continuous' (the "
            "paper's continuous Riccati equation, held between samples)")
    raise SDREArgumentError(
        "the controller model must be an sdrectl.SDRESystem (it "
        f"supplies A(x) and B(x)); received {type(model).__name__}")


def _check_diagnostics(diagnostics: Any) -> None:
    """``diagnostics`` is True, False, 'lean' or 'full' (not 1 or 0)."""
    if isinstance(diagnostics, (bool, np.bool_)) or (
            isinstance(diagnostics, str) and diagnostics in ("lean", "full")):
        return
    raise SDREArgumentError(
        "diagnostics must be True, False, 'lean' or 'full'; received "
        f"{diagnostics!r} ({type(diagnostics).__name__})")


def _positive_tolerance(value: Any, label: str) -> float:
    """A finite positive real number, as a float."""
    if not isinstance(value, (bool, np.bool_)):
        try:
            tol = float(value)
        except (TypeError, ValueError):
            tol = math.nan
        if math.isfinite(tol) and tol > 0:
            return tol
    raise SDREArgumentError(
        f"{label} must be a finite positive number; received {value!r}")


def _check_dt(dt: Any, design: str, model: SDRESystem,
              discrete_model: bool) -> Union[float, bool]:
    if dt is True and discrete_model and model.dt is True:
        return True         # python-control's unspecified sample time
    if dt is True or dt is None:
        raise SDREArgumentError(
            f"dt must be 0 or a sample time in seconds (True only on a "
            f"model with dt=True); received {dt!r}")
    try:
        dt = float(dt)
    except (TypeError, ValueError):
        raise SDREArgumentError(
            f"dt must be 0 or a positive sample time in seconds; "
            f"received {dt!r}") from None
    if not np.isfinite(dt) or dt < 0:
        raise SDREArgumentError(
            f"dt must be 0 or a positive sample time in seconds; "
            f"received {dt!r}")
    if discrete_model and dt == 0:
        # the discrete model's sample time; True (unspecified) stays True,
        # as python-control keeps it
        return True if model.dt is True else float(model.dt)
    if design == "sampled" and not discrete_model and dt == 0:
        raise SDREArgumentError(
            "design='sampled' discretizes the frozen pair for the sample "
            "time: give dt > 0")
    return dt


def _integral_matrix(C: Optional[ArrayLike], n: int) -> Optional[FloatArray]:
    if C is None:
        return None
    C = np.atleast_2d(_real_array(C, "integral_action",
                                  f"a (q, {n}) matrix of real numbers"))
    if C.ndim != 2 or C.shape[1] != n or C.shape[0] < 1:
        raise SDREDimensionError(
            f"integral_action must be a (q, {n}) matrix: the integrators "
            f"integrate C (x - x_d), a function of the model's {n} states; "
            f"received shape {C.shape}")
    if not np.all(np.isfinite(C)):
        raise SDREArgumentError(
            f"integral_action must be finite; received {C.tolist()}")
    return C


def _real_array(value: Any, label: str, expected: str) -> FloatArray:
    """`value` as a float array, or an error naming `label`."""
    try:
        return np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise SDREArgumentError(
            f"{label} must be {expected}; received "
            f"{value!r} ({type(value).__name__}: {exc})") from None


def _output_map(H: Optional[Weight], model: SDRESystem) -> Any:
    if H is None:
        return None
    if callable(H):
        return H
    H = _real_array(H, "H", f"a (p, {model.nstates}) array of real numbers "
                    "or a callable H(x, params)")
    if H.ndim != 2 or H.shape[1] != model.nstates:
        raise SDREDimensionError(
            f"H must be a (p, {model.nstates}) array or a callable "
            f"H(x, params); received shape {H.shape}")
    if not np.all(np.isfinite(H)):
        raise SDREArgumentError(
            f"H must be finite; received {H.tolist()}")
    return H


def _weighted_size(H: Any, Q: Weight, ref_labels: Signals, pattern: str,
                   model: SDRESystem, q: int) -> int:
    """Rows of the weighted output: states, rows of H or of C(x)."""
    if H is None:
        if pattern == "refgain":
            return model.noutputs
        return model.nstates
    if not callable(H):
        return H.shape[0]
    if not callable(Q):
        return np.shape(Q)[0] - q if np.ndim(Q) == 2 else 0
    if ref_labels is None or isinstance(ref_labels, str):
        raise SDREArgumentError(
            "with callables for both H and Q the number of tracked "
            "outputs is unknown; pass ref_labels as a list of names")
    return len(ref_labels)          # type: ignore[arg-type]


def _weight(W: Weight, label: str, size: int, note: str = "") -> Any:
    if callable(W):
        return W
    return square_weight(W, label, size, note=note)


def _q_size_note(p: int, q: int) -> str:
    """Where Q's size comes from, when integral action enlarges it."""
    return (f" (size p + q = {p} + {q}: the weight of [H x; x_I], with {p} "
            f"weighted outputs and {q} integrators)" if q else "")


def _limits(u_limits: Optional[tuple[ArrayLike, ArrayLike]], m: int
            ) -> Optional[tuple[FloatArray, FloatArray]]:
    if u_limits is None:
        return None
    try:
        lo, hi = u_limits
    except (TypeError, ValueError):
        raise SDREArgumentError(
            f"u_limits must be a pair (lower, upper) of scalars or length-{m} "
            f"arrays; received {u_limits!r}") from None
    lo, hi = _bound(lo, "lower", m), _bound(hi, "upper", m)
    if np.any(np.isnan(lo)) or np.any(np.isnan(hi)) or np.any(lo >= hi):
        raise SDREArgumentError(
            f"u_limits must have lower < upper in every input; received "
            f"{lo.tolist()} and {hi.tolist()}")
    return lo, hi


def _bound(value: ArrayLike, which: str, m: int) -> FloatArray:
    """One side of ``u_limits``: a scalar or m numbers, as m floats."""
    try:
        bound = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise SDREArgumentError(
            f"the {which} u_limits must be numbers; received {value!r}"
        ) from None
    if bound.ndim > 1 or bound.size not in (1, m):
        raise SDREDimensionError(
            f"the {which} u_limits must be a scalar or {m} numbers (one "
            f"per input); received shape {bound.shape}")
    return np.broadcast_to(bound.reshape(-1), (m,)).copy()


def _labels(spec: Signals, default_fmt: str, size: int, what: str
            ) -> list[str]:
    """Signal names from None, a ``'{i}'`` format string or a list."""
    spec = default_fmt if spec is None else spec
    if isinstance(spec, str):
        if "{i}" not in spec:
            raise SDREArgumentError(
                f"{what} must be a list of {size} names or a format string "
                f"with '{{i}}'; received {spec!r}")
        return [spec.format(i=i) for i in range(size)]
    names = [str(s) for s in spec]      # type: ignore[union-attr]
    if len(names) != size:
        raise SDREDimensionError(
            f"{what} must name {size} signal{'' if size == 1 else 's'}; "
            f"received {len(names)}: {names}")
    return names


def _input_names(pattern: str, model: SDRESystem, n: int, m: int, p: int,
                 ref_labels: Signals, xd_labels: Signals, ud_labels: Signals
                 ) -> list[str]:
    """The block's input names: the exogenous signals of its pattern
    (``r``, or ``xd`` and ``ud``), then the model's states."""
    states = list(model.state_labels)
    if pattern == "trajgen":
        if ref_labels is not None:
            raise SDREArgumentError(
                "ref_labels belongs to feedfwd_pattern='refgain'; the "
                "trajgen pattern takes xd_labels and ud_labels")
        xd = _labels(xd_labels, "xd[{i}]", n, "xd_labels")
        ud = _labels(ud_labels, "ud[{i}]", m, "ud_labels")
        return xd + ud + states
    if xd_labels is not None or ud_labels is not None:
        raise SDREArgumentError(
            "xd_labels and ud_labels belong to feedfwd_pattern='trajgen'")
    if pattern == "refgain":
        return _labels(ref_labels, "r[{i}]", p,
                       "ref_labels (alias reference_names)") + states
    if ref_labels is not None:
        raise SDREArgumentError(
            "ref_labels is only meaningful for a tracker")
    return states
