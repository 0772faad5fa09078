"""PNG figures in the style of the paper's Figures 2–11 (plus two extras).

For each case the paper shows, in order: the x position of P, its y
position, the platform orientation, the transmission deflections and the
actuator torques (Figs. 2–6 nominal, 7–11 model error).  :func:`save_case_figures`
writes those five, numbered like the paper, and two figures the paper does
not have: the tracking errors (log scale, with the settling window marked)
and the pointwise stabilizability diagnostics along the run.
"""

import os

import numpy as np
# Figure objects without pyplot: no backend is selected or changed, so
# importing this module leaves a Jupyter user's inline backend alone.
from matplotlib.figure import Figure

from .metrics import tracking_errors

__all__ = ["save_case_figures", "FIGURE_KINDS"]

FIGURE_KINDS = ("x_position", "y_position", "orientation", "deflections",
                "torques")
"""The paper's five figures per case, in the paper's order."""

_JOINT_LABELS = ("joint K (1)", "joint L (2)", "joint M (3)")


def _new_axes(title):
    fig = Figure(figsize=(6.4, 4.0), dpi=110)
    ax = fig.subplots()
    ax.set_title(title, fontsize=10)
    ax.grid(True, alpha=0.3)
    ax.set_xlabel("time t [s]")
    return fig, ax


def _save(fig, path):
    fig.tight_layout()
    fig.savefig(path)
    return path


def _pose_figure(run, index, ylabel, title, path, deg=False):
    fig, ax = _new_axes(title)
    factor = np.rad2deg(1.0) if deg else 1.0
    ax.plot(run.t, factor * run.pose_ref[index], "k--", lw=1.2,
            label="reference")
    ax.plot(run.t, factor * run.pose[index], "C0", lw=1.4, label="actual")
    ax.set_ylabel(ylabel)
    ax.legend(loc="best", fontsize=9)
    return _save(fig, path)


def _joint_figure(run, values, ylabel, title, path):
    fig, ax = _new_axes(title)
    for i, row in enumerate(values):
        ax.plot(run.t, row, f"C{i}", lw=1.2, label=_JOINT_LABELS[i])
    ax.set_ylabel(ylabel)
    ax.legend(loc="best", fontsize=9)
    return _save(fig, path)


def _error_figure(run, metrics, title, path):
    e = np.abs(tracking_errors(run.pose, run.pose_ref))
    fig, ax = _new_axes(title)
    labels = ("|e_x| [m]", "|e_y| [m]", "|e_θ| [deg]")
    for i in range(3):
        ax.semilogy(run.t, np.maximum(e[i], 1e-12), f"C{i}", lw=1.1,
                    label=labels[i])
    if metrics is not None:
        ts = metrics["settling"]["t_settle"]
        ax.axvline(ts, color="k", ls=":", lw=1,
                   label=f"settled, t_s = {ts:.2f} s")
    ax.set_ylabel("tracking error |z − y| [m or deg]")
    ax.set_ylim(bottom=1e-7)
    ax.legend(loc="best", fontsize=8)
    return _save(fig, path)


def _diagnostics_figure(run, title, path):
    log = run.log
    fig = Figure(figsize=(6.4, 5.2), dpi=110)
    ax1, ax2 = fig.subplots(2, 1, sharex=True)
    ax1.set_title(title, fontsize=10)
    ax1.semilogy(log.t, log.stabilizability_margin, "C0", lw=1.1,
                 label="stabilizability margin (scaled PBH)")
    ax1.semilogy(log.t, log.pbh_controllability_margin, "C1", lw=1.0,
                 ls="--", label="PBH controllability margin")
    ax1.set_ylabel("margin [-]")
    ax1.grid(True, alpha=0.3)
    ax1.legend(loc="best", fontsize=8)
    ax2.plot(log.t, log.controllable_dim, "C2", lw=1.4,
             label="controllable dimension (staircase)")
    ax2.plot(log.t, log.naive_rank, "C3", lw=1.4, ls="--",
             label="naive rank of [B AB … A¹¹B]")
    ax2.set_ylabel("dimension / rank [-]")
    ax2.set_xlabel("time t [s]")
    ax2.set_ylim(0, 13)
    ax2.grid(True, alpha=0.3)
    ax2.legend(loc="lower right", fontsize=8)
    return _save(fig, path)


def save_case_figures(run, case, out_dir, metrics=None):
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

    Returns
    -------
    dict
        ``{kind: path}`` for the five paper figures and ``errors``,
        ``diagnostics``.
    """
    numbers = case.figures or (0, 0, 0, 0, 0)
    tag = case.name
    paths = {}

    def name(kind, number=None):
        prefix = f"fig{number:02d}_" if number else "fig_"
        return os.path.join(out_dir, f"{prefix}{tag}_{kind}.png")

    suffix = f" — {case.name} (cf. paper Fig. {{}})"
    paths["x_position"] = _pose_figure(
        run, 0, "x_P [m]", "Position of point P, horizontal"
        + suffix.format(numbers[0]), name("x_position", numbers[0]))
    paths["y_position"] = _pose_figure(
        run, 1, "y_P [m]", "Position of point P, vertical"
        + suffix.format(numbers[1]), name("y_position", numbers[1]))
    paths["orientation"] = _pose_figure(
        run, 2, "θ135 [deg]", "Orientation of the moving platform"
        + suffix.format(numbers[2]), name("orientation", numbers[2]),
        deg=True)
    paths["deflections"] = _joint_figure(
        run, np.rad2deg(run.deflection), "deflection q_p − φ [deg]",
        "Deflections" + suffix.format(numbers[3]),
        name("deflections", numbers[3]))
    paths["torques"] = _joint_figure(
        run, run.u, "torque u [Nm]", "Control inputs applied at joints"
        + suffix.format(numbers[4]), name("torques", numbers[4]))
    paths["errors"] = _error_figure(
        run, metrics, f"Tracking errors — {case.name}", name("errors"))
    if getattr(run, "log", None) is not None and len(run.log):
        paths["diagnostics"] = _diagnostics_figure(
            run, f"Pointwise stabilizability along the run — {case.name}",
            name("diagnostics"))
    return paths
