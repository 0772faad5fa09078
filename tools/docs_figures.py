#!/usr/bin/env python
"""Draw the figures of the documentation site (committed PNGs).

Run from the repository root after a change that alters them::

    python tools/docs_figures.py               # all of them
    python tools/docs_figures.py guide         # the user guide's two drawings
    python tools/docs_figures.py reproduction  # the paper-style figures
    python tools/docs_figures.py reproduction --from results  # of a finished run

* ``guide``: ``docs/images/sdre_loop.png`` (the SDRE loop's block diagram)
  and ``docs/images/integral_action.png`` (the pendulum of the README
  tracked with and without integral action).
* ``reproduction``: runs ``sdrectl reproduce`` (both cases, the default
  reading) into a temporary directory and copies the figures listed in
  :data:`REPRODUCTION_FIGURES` to ``docs/images/reproduction/``, unchanged:
  the site shows what the command draws.

``tests/test_docs.py`` checks that every image a page refers to exists and
that the reproduction page shows each of :data:`REPRODUCTION_FIGURES`.
"""

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("MPLBACKEND", "Agg")

ROOT = Path(__file__).resolve().parents[1]
IMAGES = ROOT / "docs" / "images"

REPRODUCTION_FIGURES = (
    "fig02_nominal_x_position.png",
    "fig04_nominal_orientation.png",
    "fig05_nominal_deflections.png",
    "fig06_nominal_torques.png",
    "fig_nominal_errors.png",
    "fig_nominal_diagnostics.png",
    "fig11_model-error_torques.png",
    "fig_model-error_errors.png",
)
"""The figures of ``sdrectl reproduce`` that the reproduction page shows
(file names as the command writes them: the paper's figure number, the
case, the kind)."""


# ------------------------------------------------------------------ guide
def _box(ax, xy, w, h, title, body, colour):
    from matplotlib.patches import FancyBboxPatch
    x, y = xy
    ax.add_patch(FancyBboxPatch((x, y), w, h, boxstyle="round,pad=0.02",
                                fc=colour, ec="0.2", lw=1.2))
    ax.text(x + w / 2, y + h - 0.12, title, ha="center", va="top",
            fontsize=11, weight="bold")
    ax.text(x + w / 2, y + h / 2 - 0.1, body, ha="center", va="center",
            fontsize=9, linespacing=1.5)


def _arrow(ax, start, end, label=None, offset=(0, 0.08), **kw):
    ax.annotate("", xy=end, xytext=start,
                arrowprops=dict(arrowstyle="-|>", lw=1.4, color="0.15",
                                shrinkA=0, shrinkB=0, **kw))
    if label:
        mx, my = (start[0] + end[0]) / 2, (start[1] + end[1]) / 2
        ax.text(mx + offset[0], my + offset[1], label, ha="center",
                va="bottom", fontsize=9, family="monospace")


def block_diagram(path):
    """The SDRE loop: the tracker freezes the SDC pair at the measured
    state, solves the Riccati equation, checks it, applies the law."""
    from matplotlib.figure import Figure
    fig = Figure(figsize=(9.0, 3.9))
    ax = fig.add_axes((0, 0, 1, 1))
    ax.set_xlim(0, 9.0)
    ax.set_ylim(0, 3.9)
    ax.axis("off")
    _box(ax, (1.55, 1.45), 3.2, 2.05, "SDRE controller",
         "1. freeze A(x), B(x) at the measured x\n"
         "2. solve the Riccati equation → P(x)\n"
         "3. check: residual, stabilizability\n"
         "4. u = −R⁻¹BᵀP x (+ reference terms)", "#dbe9f6")
    _box(ax, (6.0, 1.75), 2.5, 1.45, "plant",
         "ẋ = A(x) x + B(x) u\n(an SDRESystem)", "#f6e3d5")
    _box(ax, (1.85, 0.1), 2.6, 0.8, "ctrl.log",
         "one record per time point", "#e4f1de")
    _arrow(ax, (0.2, 2.6), (1.5, 2.6), "r[0]")
    _arrow(ax, (4.8, 2.45), (5.95, 2.45), "u (tau)")
    # feedback of the state, drawn under the blocks
    ax.plot([8.55, 8.8, 8.8, 5.35, 5.35], [2.45, 2.45, 1.15, 1.15, 1.15],
            color="0.15", lw=1.4)
    _arrow(ax, (5.35, 1.15), (5.35, 1.15))
    ax.plot([5.35, 5.35], [1.15, 1.85], color="0.15", lw=1.4)
    _arrow(ax, (5.35, 1.85), (4.8, 1.85))
    ax.text(7.05, 1.22, "x (theta, omega): signals joined by name",
            ha="center", va="bottom", fontsize=9, family="monospace")
    _arrow(ax, (3.15, 1.4), (3.15, 0.95), "diagnostics", offset=(0.6, -0.05))
    fig.savefig(path, dpi=110)


def integral_action(path):
    """|theta - pi/2| of the README's pendulum, with and without integral
    action (the same tracker otherwise)."""
    import numpy as np
    import control as ct
    from matplotlib.figure import Figure
    sys.path.insert(0, str(ROOT))
    import sdrectl
    pend = sdrectl.sdresys(
        lambda x, p: [[0, 1], [-np.sinc(x[0] / np.pi), -0.1]],
        lambda x, p: [[0], [1]], states=["theta", "omega"], inputs=["tau"],
        name="pend")
    t = np.linspace(0, 20, 801)
    r = np.pi / 2 * (t > 1)
    trackers = {
        "without integral action (the paper's law, Eqs. 50–52)":
            sdrectl.sdre_tracker(pend, Q=100.0, R=1.0, H=[[1.0, 0.0]]),
        "with integral_action=[[1, 0]]":
            sdrectl.sdre_tracker(pend, Q=np.diag([100.0, 100.0]), R=1.0,
                                 H=[[1.0, 0.0]], integral_action=[[1.0, 0.0]]),
    }
    fig = Figure(figsize=(7.0, 3.6))
    ax = fig.add_subplot()
    for label, ctrl in trackers.items():
        loop = ct.interconnect([pend, ctrl], inputs=["r[0]"],
                               outputs=["theta"])
        theta = ct.input_output_response(loop, t, r).outputs
        error = np.abs(r - theta)
        ax.semilogy(t[t > 1], error[t > 1], lw=1.4,
                    label=f"{label}: final {error[-1]:.1e} rad")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("|θ − r| [rad]")
    ax.set_title("Pendulum told to hold θ = π/2 from t = 1 s", fontsize=10)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(loc="lower left", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


# ----------------------------------------------------------- reproduction
def _copy_figures(results, dest):
    if not (results / "metrics.json").exists():
        raise SystemExit(f"{results} holds no finished `sdrectl reproduce` run "
                         "(no metrics.json)")
    for name in REPRODUCTION_FIGURES:
        shutil.copyfile(results / name, dest / name)


def reproduction(dest, results=None):
    """Copy :data:`REPRODUCTION_FIGURES` from the run in `results`, or from
    a run of ``sdrectl reproduce`` made here (both cases, the defaults)."""
    dest.mkdir(parents=True, exist_ok=True)
    if results is not None:
        _copy_figures(Path(results), dest)
    else:
        with tempfile.TemporaryDirectory() as tmp:
            out = Path(tmp) / "results"
            env = dict(os.environ, PYTHONPATH=str(ROOT))
            subprocess.run([sys.executable, "-c",
                            "import sys; from sdrectl.cli import main; "
                            "sys.exit(main())", "reproduce", "--out", str(out)],
                           check=True, env=env, cwd=ROOT)
            _copy_figures(out, dest)
    for stale in set(p.name for p in dest.glob("*.png")) - set(REPRODUCTION_FIGURES):
        (dest / stale).unlink()


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("which", nargs="*", choices=["guide", "reproduction"],
                        help="which figures (default: all)")
    parser.add_argument("--from", dest="results", metavar="DIR",
                        help="copy the reproduction figures from this finished "
                             "`sdrectl reproduce --out DIR` run instead of "
                             "running it (about 15 s on an idle 2-core machine)")
    args = parser.parse_args(argv)
    which = args.which or ["guide", "reproduction"]
    if "guide" in which:
        block_diagram(IMAGES / "sdre_loop.png")
        integral_action(IMAGES / "integral_action.png")
    if "reproduction" in which:
        reproduction(IMAGES / "reproduction", args.results)


if __name__ == "__main__":
    main()
