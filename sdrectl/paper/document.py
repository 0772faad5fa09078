"""Write ``docs/reproduction.md`` from a study (``sdrectl study --doc ...``).

Every number in the document comes from the study passed in; the prose
around them states the definitions and what the numbers show.
"""

import os
from typing import Any, Mapping

from .._io import atomic_write_text
from .._typing import StrPath
from .cases import CASES, DEFAULT_READING
from .report import _fmt, comparison_table, verdict
from .study import study_markdown

__all__ = ["write_document"]


def _record(study, name):
    for rec in study["readings"]:
        if rec["reading"]["name"] == name:
            return rec
    return None


def _stab_line(entry):
    st = entry["metrics"]["stabilizability"]
    return (f"stabilizable at every one of {st['steps_checked']} steps: "
            f"**{st['held_at_every_step']}**; {st['riccati_solves']} Riccati "
            f"solves; smallest stabilizability margin "
            f"{_fmt(st['min_stabilizability_margin'])} (t = "
            f"{_fmt(st['min_stabilizability_margin_t'])} s); the naive rank "
            f"of the controllability matrix is {st['naive_rank_min']}–"
            f"{st['naive_rank_max']} while the staircase finds "
            f"{st['controllable_dim_min']} controllable states")


def _default_section(study):
    rec = _record(study, DEFAULT_READING)
    lines = [f"## Our figures beside the paper's (default reading "
             f"`{DEFAULT_READING}`)", ""]
    if rec is None:
        return lines + ["(the default reading was not part of this study)",
                        ""]
    for case, entry in rec["cases"].items():
        lines += [f"### {CASES[case].title}", ""]
        if entry.get("failed"):
            lines += [f"failed: {entry['error']}", ""]
            continue
        m = entry["metrics"]
        lines += [comparison_table(case, m), "",
                  f"Verdict: {verdict(entry['closeness'])}.  Settling time "
                  f"t_s = {m['settling']['t_settle']:.2f} s.  Max deflections "
                  + ", ".join(f"{v:.3f}" for v in
                              m["max_deflection_deg"].values())
                  + f" deg.  {_stab_line(entry)}.", ""]
        by = m["max_error_by_window_start"]
        lines += ["Sensitivity of the 'max error after settling' to the "
                  "window start:", "",
                  "| window t ≥ | e_x [m] | e_y [m] | e_θ [deg] |",
                  "|---|---|---|---|",
                  f"| t_s = {m['settling']['t_settle']:.2f} s | "
                  f"{_fmt(m['max_error_after_settling']['x'])} | "
                  f"{_fmt(m['max_error_after_settling']['y'])} | "
                  f"{_fmt(m['max_error_after_settling']['orientation_deg'])} |"]
        for start, ext in by.items():
            lines.append(f"| {start} s | {_fmt(ext['x'])} | {_fmt(ext['y'])} "
                         f"| {_fmt(ext['orientation_deg'])} |")
        lines.append("")
    return lines


def _scan_lines(study):
    rows = [r for r in study["readings"] if r["reading"]["q_scale"] != 1.0]
    base = _record(study, "joint-rad")
    if not rows or base is None:
        return []
    rows = [base] + sorted(rows, key=lambda r: r["reading"]["q_scale"])
    lines = ["### Evidence: one weight cannot match both the errors and the "
             "torque", "",
             "Scaling the whole of Q (joint-space reading, radians) moves "
             "the errors and the start-up torque in opposite directions. "
             "The paper's final errors need a much larger weight than its "
             "start-up torque allows:", "",
             "| Q × | case | final e_x (ratio) | final e_y (ratio) | final "
             "e_θ (ratio) | max e_y (ratio) | start-up τ (ratio) |",
             "|---|---|---|---|---|---|---|"]
    for rec in rows:
        for case, entry in rec["cases"].items():
            if entry.get("failed"):
                lines.append(f"| {rec['reading']['q_scale']:g} | {case} | "
                             f"failed at t = {entry['t_failed']:.2f} s | | | "
                             "| |")
                continue
            c = {row["quantity"]: row for row in entry["comparison"]}

            def cell(key):
                row = c[key]
                return f"{_fmt(row['ours'])} ({_fmt(row['ratio'])})"
            lines.append(
                f"| {rec['reading']['q_scale']:g} | {case} | "
                f"{cell('final error, x_P')} | {cell('final error, y_P')} | "
                f"{cell('final error, θ135')} | "
                f"{cell('max error after settling, y_P')} | "
                f"{cell('peak start-up torque')} |")
    return lines + [""]


def _jobs(study):
    """`` (--jobs N)`` of the run, if its study.json says (older ones do
    not)."""
    jobs = study.get("jobs")
    return f" (--jobs {jobs})" if isinstance(jobs, int) else ""


def write_document(study: Mapping[str, Any], path: StrPath) -> StrPath:
    """Write the reproduction document to `path` and return the path."""
    best, best_main = study["best"], study.get("best_main", study["best"])
    rec_best = _record(study, best)
    rec_default = _record(study, DEFAULT_READING)
    lines = [
        "# Reproduction of the paper's Section 4",
        "",
        "Generated by `sdrectl study --doc docs/reproduction.md` "
        f"(horizon {study['t_final']:g} s, RK4 with the torque held over "
        "each 0.01 s sample; this run's study took "
        f"{study['wall_time_s']:.0f} s of wall time{_jobs(study)}; a loaded "
        "2-core machine took 598 s: plan for 10 to 30 min)."
        "  `sdrectl reproduce` writes the same "
        "figures for the default reading into `metrics.json` and "
        "`comparison.md`, with the PNG figures in the style of Figs. 2–11 "
        "([The paper, reproduced](paper.md) shows them).",
        "",
        "## Definitions", "",
        "- Error e = z − y (Eq. 47), x_P and y_P in m, θ135 in deg; a "
        "'maximum' is the signed value at the largest magnitude, as the paper "
        "prints them.",
        "- **After settling**: each case is also simulated from rest at the "
        "reference's initial pose (the *companion run*, no initial error). "
        "The difference of the two error histories is the start-up transient "
        "caused by the initial misposition; t_s is the last time it exceeds "
        "2 % of its initial value in any coordinate (the usual 2 % settling "
        "criterion, applied to the transient only, so that the tracking error "
        "itself does not define its own window).  The tables below also give "
        "the maximum for fixed window starts.",
        "- **Final error**: at the end of the horizon (10 s: the 5 s motion "
        "and 5 s at rest; the paper does not state its horizon).",
        "- **Start-up torque**: largest |u_i| over 0 ≤ t ≤ t_s.",
        "- **Stabilizability** is checked at every sample by the scaled PBH "
        "test on the non-stable modes of (A(x), B(x)) "
        "(`sdrectl.diagnostics`); the naive `matrix_rank` of "
        "[B AB … A¹¹B] is logged beside it and is wrong here "
        "([errata](errata.md), N1).",
        "",
    ]
    lines += _default_section(study)
    lines += ["## Interpretation study", "",
              "Readings ([errata](errata.md), O1–O3 and E5): tracked output in "
              "joint space ([q_p, q̇_p], reference by inverse kinematics and "
              "Eq. (38)) or task space ([pose, pose rate], H(x) the exact SDC "
              "factorisation closest to the output Jacobian); angles in rad "
              "or deg (deg multiplies the angular weights by (180/π)²); "
              "springs unloaded (`rest`) or preloaded against gravity "
              "(`equilibrium`); rate reference the derivative of Eqs. "
              "(104)–(106) or zero; I5zz = 0, m5 a5²/12 (default) or twice "
              "that.", "",
              f"Best-scoring reading: **{best}**; best of the four main "
              f"readings: **{best_main}**; default of `sdrectl reproduce`: "
              f"**{DEFAULT_READING}**.", ""]
    if rec_best is not None and rec_default is not None:
        lines += [f"Score of the best reading {_fmt(rec_best['score'])}, of "
                  f"the default {_fmt(rec_default['score'])} (geometric-mean "
                  "factor off the paper).", ""]
    lines += [study_markdown(study), ""]
    lines += _scan_lines(study)
    lines += ["## Discussion", "", _discussion(study), ""]
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    atomic_write_text(path, "\n".join(lines))
    return path


_DISCUSSION = os.path.join(os.path.dirname(os.path.dirname(__file__)),
                           "data", "reproduction_discussion.md")


def _discussion(study):
    """The computed verdict, then the developers' written discussion."""
    rec = _record(study, DEFAULT_READING)
    parts = []
    if rec is not None and not any(e.get("failed")
                                   for e in rec["cases"].values()):
        nom = rec["cases"]["nominal"]
        parts.append(
            f"**How close the default gets.** Nominal case: "
            f"{verdict(nom['closeness'])}. Model-error case: "
            f"{verdict(rec['cases']['model-error']['closeness'])}. "
            "This is not a reproduction of the printed numbers, and no "
            "reading in the study is one.")
    if os.path.exists(_DISCUSSION):
        with open(_DISCUSSION, encoding="utf-8") as fh:
            parts.append(fh.read().strip())
    return "\n\n".join(parts)
