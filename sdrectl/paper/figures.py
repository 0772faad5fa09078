"""Figures in the style of the paper's Figures 2–11 (plus two extras).

For each case the paper shows, in order: the x position of P, its y
position, the platform orientation, the transmission deflections and the
actuator torques (Figs. 2–6 nominal, 7–11 model error).
:func:`save_case_figures` writes those five, numbered like the paper, and two
figures the paper does not have: the Cartesian pose errors and the pointwise
checks along the run.

* The deflection figure has a second panel over a short window (0.5 s from
  the largest deflection), drawn sample by sample, so that the frequency and
  the decay of the lightly damped elastic oscillation can be read; the full
  run alone shows it as a solid band.
* The error figure has one panel per unit: ``e_x``, ``e_y`` in m and
  ``e_θ`` in deg, signed (``e = z − y``, Eq. (47)), with the settling time.
* The diagnostics figure draws the margins with their decision tolerance,
  the closed-loop damping with the ``lightly_damped`` threshold, and a narrow
  strip with the number of modes the margins are taken over, which explains
  their jumps.

Figures are written at :data:`DPI` dots per inch, in PNG and optionally SVG
or PDF (``formats``), each file atomically
(:func:`sdrectl._io.atomic_savefig`).
"""

import os
from typing import TYPE_CHECKING, Any, Mapping, Optional, Sequence

import numpy as np
# Figure objects without pyplot: no backend is selected or changed, so
# importing this module leaves a Jupyter user's inline backend alone.
from matplotlib.figure import Figure

from .._io import atomic_savefig
from .._typing import StrPath
from ..exceptions import SDREArgumentError
from .cases import Case
from .metrics import tracking_errors

if TYPE_CHECKING:
    from .loop import SimulationResult

__all__ = ["save_case_figures", "FIGURE_KINDS", "FORMATS", "DPI"]

FIGURE_KINDS = ("x_position", "y_position", "orientation", "deflections",
                "torques")
"""The paper's five figures per case, in the paper's order."""

FORMATS = ("png", "svg", "pdf")
"""File formats :func:`save_case_figures` can write."""

DPI = 200
"""Resolution of the raster (PNG) figures, dots per inch."""

ZOOM_WINDOW = 0.5
"""Length (s) of the zoomed window of the deflection figure."""

_JOINT_LABELS = ("joint K (1)", "joint L (2)", "joint M (3)")


def _check_formats(formats):
    if isinstance(formats, str):
        formats = (formats,)
    formats = tuple(str(f).lower().lstrip(".") for f in formats)
    bad = [f for f in formats if f not in FORMATS]
    if not formats or bad:
        raise SDREArgumentError(
            f"formats must be a non-empty sequence of {FORMATS}; received "
            f"{formats!r}")
    return tuple(dict.fromkeys(formats))


def _style(ax, ylabel=None, xlabel=True):
    ax.grid(True, alpha=0.3)
    if ylabel:
        ax.set_ylabel(ylabel)
    if xlabel:
        ax.set_xlabel("time t [s]")


def _new_axes(title):
    fig = Figure(figsize=(6.4, 4.0))
    ax = fig.subplots()
    ax.set_title(title, fontsize=10)
    _style(ax)
    return fig, ax


def _save(fig, path, formats):
    """Write `fig` once per format; return the path of the first."""
    root = os.path.splitext(path)[0]
    paths = [f"{root}.{fmt}" for fmt in formats]
    for p, fmt in zip(paths, formats):
        atomic_savefig(fig, p, dpi=DPI, format=fmt)
    return paths[0]


def _pose_figure(run, index, ylabel, title, deg=False):
    fig, ax = _new_axes(title)
    factor = np.rad2deg(1.0) if deg else 1.0
    ax.plot(run.t, factor * run.pose_ref[index], "k--", lw=1.2,
            label="reference")
    ax.plot(run.t, factor * run.pose[index], "C0", lw=1.4, label="actual")
    ax.set_ylabel(ylabel)
    ax.legend(loc="best", fontsize=9)
    fig.tight_layout()
    return fig


def _joint_figure(run, values, ylabel, title):
    fig, ax = _new_axes(title)
    for i, row in enumerate(values):
        ax.plot(run.t, row, f"C{i}", lw=1.2, label=_JOINT_LABELS[i])
    ax.set_ylabel(ylabel)
    ax.legend(loc="best", fontsize=9)
    fig.tight_layout()
    return fig


def zoom_window(t, values, length=ZOOM_WINDOW):
    """``(start, stop)`` of the zoomed window: `length` s at the largest value.

    The window starts a tenth of its length before the sample of largest
    magnitude (over all rows) and is shifted to stay inside ``t``.

    Examples
    --------
    >>> import numpy as np
    >>> from sdrectl.paper.figures import zoom_window
    >>> t = np.linspace(0, 10, 1001)
    >>> zoom_window(t, [np.exp(-(t - 3) ** 2)])
    (2.95, 3.45)
    """
    t = np.asarray(t, dtype=float)
    values = np.atleast_2d(np.asarray(values, dtype=float))
    peak = t[int(np.argmax(np.max(np.abs(values), axis=0)))]
    length = min(length, t[-1] - t[0])
    start = min(max(peak - 0.1 * length, t[0]), t[-1] - length)
    return round(float(start), 12), round(float(start + length), 12)


def _deflection_figure(run, title):
    defl = np.rad2deg(run.deflection)
    fig = Figure(figsize=(6.4, 6.0))
    full, zoom = fig.subplots(2, 1, gridspec_kw={"height_ratios": [1, 1]})
    full.set_title(title, fontsize=10)
    start, stop = zoom_window(run.t, defl)
    window = (run.t >= start - 1e-12) & (run.t <= stop + 1e-12)
    for i, row in enumerate(defl):
        full.plot(run.t, row, f"C{i}", lw=0.8, label=_JOINT_LABELS[i])
        zoom.plot(run.t[window], row[window], f"C{i}", lw=1.0, marker=".",
                  ms=4)
    full.axvspan(start, stop, color="0.85", zorder=0,
                 label=f"zoomed below ({stop - start:g} s)")
    _style(full, "deflection q_p − φ [deg]")
    full.legend(loc="upper right", fontsize=8, ncol=2)
    zoom.set_title(f"zoom: t = {start:.2f} … {stop:.2f} s, one dot per "
                   f"sample (dt = {run.t[1] - run.t[0]:g} s)", fontsize=9)
    _style(zoom, "deflection q_p − φ [deg]")
    fig.tight_layout()
    return fig


def _error_figure(run, metrics, title):
    e = tracking_errors(run.pose, run.pose_ref)
    fig = Figure(figsize=(6.4, 5.6))
    top, bottom = fig.subplots(2, 1, sharex=True)
    top.set_title(title, fontsize=10)
    top.plot(run.t, 1e3 * e[0], "C0", lw=1.1, label="e_x = x_P,ref − x_P")
    top.plot(run.t, 1e3 * e[1], "C1", lw=1.1, label="e_y = y_P,ref − y_P")
    bottom.plot(run.t, e[2], "C2", lw=1.1,
                label="e_θ = θ135,ref − θ135")
    _style(top, "position error [mm]", xlabel=False)
    _style(bottom, "orientation error [deg]")
    for ax in (top, bottom):
        ax.axhline(0.0, color="k", lw=0.6)
        if metrics is not None:
            ts = metrics["settling"]["t_settle"]
            ax.axvline(ts, color="k", ls=":", lw=1,
                       label=f"settled, t_s = {ts:.2f} s")
        ax.legend(loc="best", fontsize=8)
    fig.tight_layout()
    return fig


def _constant_text(log):
    """The checks that are constant along the run, as one line of text."""
    def span(values, name):
        values = np.asarray(values)
        known = values[values >= 0]
        if known.size == 0:
            return f"{name}: not computed (level 'lean')"
        lo, hi = int(known.min()), int(known.max())
        return f"{name}: {lo}" + (f"–{hi}" if hi != lo else "") + \
            (" at every step" if hi == lo else "")
    return (span(log.controllable_dim, "Controllable dimension (staircase)")
            + "; " + span(log.naive_rank, "naive Krylov rank (unreliable)"))


def _diagnostics_figure(run, title):
    log = run.log
    fig = Figure(figsize=(6.4, 6.4))
    margins, damping, modes = fig.subplots(
        3, 1, sharex=True, gridspec_kw={"height_ratios": [3, 2, 1]})
    margins.set_title(title, fontsize=10)
    tol = float(np.asarray(log.margin_tol)[0])
    for name, colour in (("stabilizability", "C0"), ("detectability", "C1")):
        values = np.asarray(log.column(name + "_margin"), dtype=float)
        smallest = np.nanmin(values)
        margins.semilogy(log.t, values, colour, lw=1.1,
                         label=f"{name} margin (min {smallest:.2g} = "
                               f"{smallest / tol:.2g} × tolerance)")
    margins.axhline(tol, color="C3", ls="--", lw=1.2,
                    label=f"tolerance {tol:g}: margins below count as 0")
    margins.set_ylim(tol / 10, 2.0)
    _style(margins, "scaled PBH margin [-]", xlabel=False)
    margins.legend(loc="center right", fontsize=7)

    zeta = np.asarray(log.min_damping, dtype=float)
    zeta_tol = float(np.asarray(log.damping_tol)[0])
    damping.plot(log.t, zeta, "C4", lw=1.1, label="min closed-loop ζ")
    damping.axhline(zeta_tol, color="C3", ls="--", lw=1.2,
                    label=f"lightly damped below ζ = {zeta_tol:g}")
    light = np.asarray(log.lightly_damped, dtype=bool)
    damping.set_ylim(0, max(1.3 * zeta_tol, 1.1 * np.nanmax(zeta)))
    damping.legend(loc="upper right", fontsize=7,
                   title=f"flagged at {int(light.sum())} of {len(log)} "
                         f"steps", title_fontsize=7)
    _style(damping, "damping ratio [-]", xlabel=False)

    modes.step(log.t, log.nonstable_modes, "C5", lw=1.1, where="post")
    _style(modes, "modes\ntested")
    modes.set_title("modes tested: eigenvalues of A(x) with Re λ ≥ −tol",
                    fontsize=7, loc="left")
    modes.yaxis.get_major_locator().set_params(integer=True)
    fig.text(0.01, 0.005,
             "Jumps in the margins: a mode of the frozen A(x) crosses "
             "Re λ = −tol and enters or leaves the set the margins are "
             "minima over (bottom strip).  " + _constant_text(log) + ".",
             fontsize=7, va="bottom", wrap=True)
    fig.tight_layout(rect=(0, 0.06, 1, 1))
    return fig


def save_case_figures(run: "SimulationResult", case: Case, out_dir: StrPath,
                      metrics: Optional[Mapping[str, Any]] = None,
                      formats: Sequence[str] = ("png",)) -> dict[str, str]:
    """Write the figures of one case and return their paths.

    Parameters
    ----------
    run : SimulationResult
        Needs ``t``, ``pose``, ``pose_ref``, ``deflection``, ``u`` and
        ``log``.
    case : Case
        Supplies the paper's figure numbers and the file-name prefix.
    out_dir : str
        Existing, writable directory.
    metrics : dict, optional
        From :func:`compute_metrics`; marks the settling time.
    formats : sequence of {'png', 'svg', 'pdf'}, optional
        File formats to write, each figure once per format (default PNG
        only).  PNGs are written at :data:`DPI` dpi.

    Returns
    -------
    dict
        ``{kind: path}`` for the five paper figures and ``errors``,
        ``diagnostics``, in the first of `formats` (the others are written
        beside them with the same name).
    """
    formats = _check_formats(formats)
    numbers = case.figures or (0, 0, 0, 0, 0)
    tag = case.name
    paths = {}

    def name(kind, number=None):
        prefix = f"fig{number:02d}_" if number else "fig_"
        return os.path.join(out_dir, f"{prefix}{tag}_{kind}.{formats[0]}")

    suffix = f" — {case.name} (cf. paper Fig. {{}})"
    figures = {
        "x_position": _pose_figure(
            run, 0, "x_P [m]", "Position of point P, horizontal"
            + suffix.format(numbers[0])),
        "y_position": _pose_figure(
            run, 1, "y_P [m]", "Position of point P, vertical"
            + suffix.format(numbers[1])),
        "orientation": _pose_figure(
            run, 2, "θ135 [deg]", "Orientation of the moving platform"
            + suffix.format(numbers[2]), deg=True),
        "deflections": _deflection_figure(
            run, "Deflections" + suffix.format(numbers[3])),
        "torques": _joint_figure(
            run, run.u, "torque u [Nm]", "Control inputs applied at joints"
            + suffix.format(numbers[4])),
        "errors": _error_figure(
            run, metrics, f"Cartesian pose errors e = z − y — {case.name}"),
    }
    log = getattr(run, "log", None)
    if log is not None and len(log):
        figures["diagnostics"] = _diagnostics_figure(
            run, f"Pointwise checks along the run — {case.name}")
    for i, kind in enumerate(FIGURE_KINDS):
        paths[kind] = _save(figures[kind], name(kind, numbers[i]), formats)
    for kind in ("errors", "diagnostics"):
        if kind in figures:
            paths[kind] = _save(figures[kind], name(kind), formats)
    return paths
