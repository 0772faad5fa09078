"""Figures of merit of a reproduction run, defined as in the paper's Section 4.

Conventions
-----------
* Tracking error ``e = z - y`` (Eq. (47)): reference minus actual, for
  ``x_P`` and ``y_P`` in metres and the orientation ``θ135`` in degrees.
  The paper prints signed errors; the *maximum error* of a coordinate is its
  signed value at the time of the largest magnitude.
* **After settling.**  The robot starts with an initial misposition (about
  6.5 mm, 17.7 mm and 0.73 deg).  The error is the sum of the transient that
  misposition excites and of the tracking error the controller would have
  from a correct start.  To separate them, every case is simulated a second
  time from rest at the reference's initial pose (the *companion run*, same
  controller, same reference).  The difference ``δ(t) = e(t) − e_0(t)`` is
  the start-up transient; the settling time ``t_s`` is the last time any
  coordinate of ``|δ|`` exceeds ``band`` (2 %) of its initial value, the
  usual 2 % settling criterion applied to the transient only.  Without a
  companion run the criterion is applied to ``e`` itself (conservative).
  The maximum over ``t ≥ t_s`` is the paper's "maximum tracking error after
  settling"; the module also reports it for fixed window starts so the
  reader can see how much the choice matters.
* **Start-up torque**: the largest ``|u_i|`` over ``0 ≤ t ≤ t_s``.
* **Deflections**: ``q_p − φ`` (Fig. 5), largest magnitude per joint.
"""

from typing import TYPE_CHECKING, Any, Optional

import numpy as np

from .._typing import ArrayLike, FloatArray
from ..exceptions import SDREArgumentError

if TYPE_CHECKING:                       # loop imports this module
    from .loop import SimulationResult

__all__ = ["tracking_errors", "signed_extreme", "settling_time",
           "compute_metrics", "COORDINATES", "WINDOW_STARTS"]

COORDINATES = ("x", "y", "orientation_deg")
"""Names of the three error coordinates (m, m, deg)."""

WINDOW_STARTS = (0.5, 1.0, 2.0, 5.0)
"""Fixed window starts (s) reported next to the settling-time window."""


def tracking_errors(pose: ArrayLike, pose_ref: ArrayLike) -> FloatArray:
    """Tracking error ``e = z - y`` with the orientation in degrees.

    Parameters
    ----------
    pose, pose_ref : array_like, shape (3, N)
        Actual and reference ``(x_P, y_P, θ135)`` in m, m, rad.

    Returns
    -------
    ndarray, shape (3, N)
        Errors in m, m, deg.

    Examples
    --------
    >>> import numpy as np
    >>> from sdrectl.paper.metrics import tracking_errors
    >>> e = tracking_errors([[0.1], [0.2], [0.0]], [[0.1], [0.25], [np.pi/180]])
    >>> e.round(6).ravel().tolist()
    [0.0, 0.05, 1.0]
    """
    pose = np.asarray(pose, dtype=float)
    pose_ref = np.asarray(pose_ref, dtype=float)
    if pose.shape != pose_ref.shape or pose.shape[0] != 3:
        raise SDREArgumentError(
            f"pose and pose_ref must both have shape (3, N); received "
            f"{pose.shape} and {pose_ref.shape}")
    e = pose_ref - pose
    e[2] = np.rad2deg(e[2])
    return e


def signed_extreme(values: ArrayLike) -> tuple[float, int]:
    """Signed value of largest magnitude along the last axis, and its index.

    Examples
    --------
    >>> from sdrectl.paper.metrics import signed_extreme
    >>> signed_extreme([0.1, -0.3, 0.2])
    (-0.3, 1)
    """
    values = np.asarray(values, dtype=float)
    if values.size == 0:
        raise SDREArgumentError("signed_extreme of an empty window")
    i = int(np.argmax(np.abs(values)))
    return float(values[i]), i


def settling_time(t: ArrayLike, transient: ArrayLike, band: float = 0.02) -> float:
    """Last time any row of ``|transient|`` exceeds `band` × its initial size.

    Parameters
    ----------
    t : array_like, shape (N,)
    transient : array_like, shape (k, N)
        Start-up transient per coordinate (rows whose initial value is
        zero are ignored).
    band : float, optional
        Relative band; default 0.02 (2 % settling).

    Returns
    -------
    float
        Settling time in s (``t[0]`` if every row starts inside its band;
        ``t[-1]`` if some row never settles).

    Examples
    --------
    >>> import numpy as np
    >>> from sdrectl.paper.metrics import settling_time
    >>> t = np.linspace(0, 5, 501)
    >>> settling_time(t, np.exp(-t)[None, :])   # first sample after ln(50)
    3.92
    """
    t = np.asarray(t, dtype=float)
    d = np.atleast_2d(np.asarray(transient, dtype=float))
    if d.shape[1] != t.size:
        raise SDREArgumentError(
            f"transient must have one column per time ({t.size}); received "
            f"shape {d.shape}")
    last = 0
    for row in d:
        limit = band * abs(row[0])
        if limit == 0.0:
            continue
        outside = np.flatnonzero(np.abs(row) > limit)
        if outside.size:
            last = max(last, int(outside[-1]) + 1)
    return float(t[min(last, t.size - 1)])


def _per_coordinate(values, names=COORDINATES):
    return {name: float(v) for name, v in zip(names, values)}


def _window_extremes(t, e, start):
    window = t >= start - 1e-12
    out = {}
    for name, row in zip(COORDINATES, e):
        value, i = signed_extreme(row[window])
        out[name] = value
        out[name + "_t"] = float(t[window][i])
    return out


def _rank_range(values):
    """(min, max) of a rank column, or (None, None) if it was not computed.

    The lean diagnostics level records -1 for the naive Krylov rank.
    """
    values = np.asarray(values, dtype=int)
    values = values[values >= 0]
    if values.size == 0:
        return None, None
    return int(values.min()), int(values.max())


def _argmin(values):
    """Index of the smallest non-NaN value (0 if every value is NaN)."""
    finite = ~np.isnan(values)
    return int(np.nanargmin(values)) if finite.any() else 0


def _first_setting(log, name, default=None):
    values = np.asarray(log.column(name))
    return values[0].item() if values.size else default


def _stabilizability(log, nsolves, nsteps):
    """Figures of the pointwise checks logged along the run.

    Margins are also given relative to their tolerance (``*_ratio``: 27 is
    27 times the decision line), and the closed loop's damping against the
    ``lightly_damped`` threshold of :mod:`sdrectl.diagnostics`.
    """
    if log is None or len(log) == 0:
        return {"checked": False, "steps": int(nsteps),
                "riccati_solves": int(nsolves)}
    t = log.t
    stab = np.asarray(log.stabilizable, dtype=bool)
    margin = np.asarray(log.stabilizability_margin, dtype=float)
    det_margin = np.asarray(log.detectability_margin, dtype=float)
    pbh = np.asarray(log.pbh_controllability_margin, dtype=float)
    resid = np.asarray(log.riccati_residual, dtype=float)
    cdim = np.asarray(log.controllable_dim, dtype=int)
    damping = np.asarray(log.min_damping, dtype=float)
    light = np.asarray(log.lightly_damped, dtype=bool)
    naive_min, naive_max = _rank_range(log.naive_rank)
    imin, jmin, kmin = _argmin(margin), _argmin(det_margin), _argmin(damping)
    margin_tol = float(_first_setting(log, "margin_tol"))
    return {
        "checked": True,
        "level": str(_first_setting(log, "level", "full")),
        "held_at_every_step": bool(np.all(stab)),
        "steps_checked": int(len(log)),
        "steps_not_stabilizable": int(np.sum(~stab)),
        "steps": int(nsteps),
        "riccati_solves": int(nsolves),
        "margin_tol": margin_tol,
        "min_stabilizability_margin": float(margin[imin]),
        "min_stabilizability_margin_t": float(t[imin]),
        "min_stabilizability_ratio": float(margin[imin] / margin_tol),
        "median_stabilizability_margin": float(np.nanmedian(margin)),
        "min_detectability_margin": float(det_margin[jmin]),
        "min_detectability_margin_t": float(t[jmin]),
        "min_detectability_ratio": float(det_margin[jmin] / margin_tol),
        "min_pbh_controllability_margin": (
            float(np.nanmin(pbh)) if np.any(np.isfinite(pbh)) else None),
        "controllable_dim_min": int(cdim.min()),
        "controllable_dim_max": int(cdim.max()),
        "naive_rank_min": naive_min,
        "naive_rank_max": naive_max,
        "max_riccati_residual": float(np.nanmax(resid)),
        "min_closed_loop_damping": float(damping[kmin]),
        "min_closed_loop_damping_t": float(t[kmin]),
        "damping_tol": float(_first_setting(log, "damping_tol")),
        "steps_lightly_damped": int(np.sum(light)),
        "max_closed_loop_eig": float(np.nanmax(log.max_cl_real)),
    }


def compute_metrics(run: "SimulationResult",
                    companion: Optional["SimulationResult"] = None,
                    band: float = 0.02) -> dict[str, Any]:
    """All figures of merit of one run (see the module docstring).

    Parameters
    ----------
    run : SimulationResult
        From :func:`sdrectl.paper.loop.simulate`: needs ``t``, ``pose``,
        ``pose_ref``, ``u``, ``deflection``, ``log``, ``nsolves``,
        ``nsteps``.
    companion : SimulationResult, optional
        The same loop started on the reference (no initial error); used to
        isolate the start-up transient for the settling time.
    band : float, optional
        Settling band, default 0.02.

    Returns
    -------
    dict
        JSON-ready figures; keys ``settling``, ``initial_error``,
        ``max_error_after_settling``, ``max_error_by_window_start``,
        ``final_error``, ``peak_startup_torque``, ``peak_torque``,
        ``max_deflection_deg``, ``stabilizability``, ``t_final``.
    """
    t = np.asarray(run.t, dtype=float)
    e = tracking_errors(run.pose, run.pose_ref)
    if companion is not None:
        e0 = tracking_errors(companion.pose, companion.pose_ref)
        if e0.shape != e.shape or not np.allclose(companion.t, t):
            raise SDREArgumentError(
                "the companion run must share the run's time grid")
        transient, how = e - e0, "companion"
    else:
        e0, transient, how = None, e, "error itself (no companion run)"
    ts = settling_time(t, transient, band)
    u = np.asarray(run.u, dtype=float)
    startup = t <= ts + 1e-12
    peak_start, i_start = signed_extreme(np.max(np.abs(u[:, startup]), 0))
    peak_joint = int(np.argmax(np.abs(u[:, startup][:, i_start])))
    peak_all = np.abs(u).max(axis=1)
    defl = np.rad2deg(np.asarray(run.deflection, dtype=float))
    metrics = {
        "t_final": float(t[-1]),
        "settling": {
            "definition": f"last time the start-up transient (from the "
                          f"{how}) exceeds {band:.0%} of its initial value",
            "band": band,
            "t_settle": ts,
            "companion_max_error": (_window_extremes(t, e0, t[0])
                                    if e0 is not None else None),
        },
        "initial_error": _per_coordinate(e[:, 0]),
        "max_error_after_settling": _window_extremes(t, e, ts),
        "max_error_by_window_start": {
            f"{s:g}": _window_extremes(t, e, s) for s in WINDOW_STARTS
            if s < t[-1]},
        "final_error": _per_coordinate(e[:, -1]),
        "peak_startup_torque": abs(peak_start),
        "peak_startup_torque_joint": peak_joint + 1,
        "peak_startup_torque_t": float(t[startup][i_start]),
        "peak_torque": {f"tau{i + 1}": float(v)
                        for i, v in enumerate(peak_all)},
        "max_deflection_deg": {
            f"joint{i + 1}": float(np.max(np.abs(row)))
            for i, row in enumerate(defl)},
        "stabilizability": _stabilizability(
            getattr(run, "log", None), getattr(run, "nsolves", 0),
            getattr(run, "nsteps", t.size)),
    }
    return metrics
