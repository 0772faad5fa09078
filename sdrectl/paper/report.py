"""metrics.json and the Markdown table comparing our figures with the paper's.

The paper prints, for each case, the maximum tracking errors after settling,
the final errors (both signed, ``e = z − y``) and the order of the start-up
torque (docs/errata.md, R).  :func:`comparison_rows` puts each of our
figures beside the printed one with the ratio ``r = ours / paper``.  A figure *agrees* with the paper
within a factor of 2 only if it has the paper's sign and ``1/2 <= r <= 2``:
a final error of +5.85e-4 m against a printed −4.83e-4 m is a miss, not a
match.  :func:`factor_off` turns a ratio into the factor by which we are
off, ``max(|r|, 1/|r|)``, doubled for a sign disagreement (so a flipped sign
always counts as at least a factor of 2 off, and as a miss);
:func:`closeness` summarises a case.
"""

import math
import os
from typing import Any, Mapping, Sequence, Union

import numpy as np

from .._io import atomic_write_json, atomic_write_text
from .._typing import StrPath
from .cases import PAPER_RESULTS, Case, get_case
from .metrics import COORDINATES

__all__ = ["comparison_rows", "factor_off", "agrees", "closeness",
           "verdict", "comparison_table",
           "write_metrics_json", "write_comparison", "METRICS_FILE",
           "TABLE_FILE"]

METRICS_FILE = "metrics.json"
TABLE_FILE = "comparison.md"

_UNITS = {"x": "m", "y": "m", "orientation_deg": "deg"}
_LABELS = {"x": "x_P", "y": "y_P", "orientation_deg": "θ135"}

# (quantity, unit, ours, paper, ratio = ours / paper)
_Row = tuple[str, str, float, float, float]


def _ratio(ours, paper):
    if paper == 0 or not np.isfinite(ours):
        return math.nan
    return float(ours) / float(paper)


def comparison_rows(case: Union[str, Case], metrics: Mapping[str, Any]
                    ) -> list[_Row]:
    """Rows ``(quantity, unit, ours, paper, ratio)`` for one case.

    Examples
    --------
    >>> from sdrectl.paper.report import comparison_rows
    >>> m = {'max_error_after_settling': {'x': 1e-3, 'y': -1e-3,
    ...      'orientation_deg': 0.05}, 'final_error': {'x': 0.0, 'y': 0.0,
    ...      'orientation_deg': 0.0}, 'peak_startup_torque': 35.0}
    >>> rows = comparison_rows('nominal', m)
    >>> rows[-1]
    ('peak start-up torque', 'Nm', 35.0, 70.0, 0.5)
    """
    case = get_case(case)
    paper: Mapping[str, Any] = PAPER_RESULTS[case.name]
    rows = []
    for kind, label in (("max_error_after_settling", "max error after "
                         "settling"), ("final_error", "final error")):
        for c in COORDINATES:
            ours = metrics[kind][c]
            rows.append((f"{label}, {_LABELS[c]}", _UNITS[c], float(ours),
                         paper[kind][c], _ratio(ours, paper[kind][c])))
    ours = metrics["peak_startup_torque"]
    rows.append(("peak start-up torque", "Nm", float(ours),
                 paper["peak_startup_torque"],
                 _ratio(ours, paper["peak_startup_torque"])))
    return rows


def factor_off(ratio: float) -> float:
    """Factor by which a figure is off the paper, from ``r = ours / paper``.

    ``max(|r|, 1/|r|)`` if the signs agree, twice that if they do not, and
    ``inf`` for ``r = 0``; NaN stays NaN.

    Examples
    --------
    >>> from sdrectl.paper.report import factor_off
    >>> factor_off(0.5), factor_off(3.0), factor_off(-1.21), factor_off(0.0)
    (2.0, 3.0, 2.42, inf)
    """
    ratio = float(ratio)
    if math.isnan(ratio):
        return math.nan
    magnitude = abs(ratio)
    if magnitude == 0:
        return math.inf
    factor = max(magnitude, 1.0 / magnitude)
    return factor if ratio > 0 else 2.0 * factor


def agrees(ratio: float) -> bool:
    """True if the figure has the paper's sign and is within a factor of 2.

    Examples
    --------
    >>> from sdrectl.paper.report import agrees
    >>> agrees(1.9), agrees(-1.0), agrees(2.5)
    (True, False, False)
    """
    ratio = float(ratio)
    return bool(0.5 <= ratio <= 2.0)


def closeness(rows: Sequence[_Row]) -> dict[str, Any]:
    """Factor-off summary of comparison rows.

    Returns
    -------
    dict
        ``worst_factor`` and ``median_factor`` (of :func:`factor_off`: a
        sign disagreement counts double), ``within_factor_2`` (count of
        figures with the paper's sign within a factor of 2),
        ``sign_disagreements`` (count of negative ratios), ``disagreeing``
        (their quantities), ``n``.

    Examples
    --------
    >>> from sdrectl.paper.report import closeness
    >>> closeness([('a', 'm', 1.0, 2.0, 0.5), ('b', 'm', -3.0, 1.0, -3.0),
    ...            ('c', 'm', -1.0, 1.0, -1.0)])
    {'worst_factor': 6.0, 'median_factor': 2.0, 'within_factor_2': 1, 'sign_disagreements': 2, 'disagreeing': ['b', 'c'], 'n': 3}
    """
    kept = [r for r in rows if np.isfinite(r[4])]
    if not kept:
        return {"worst_factor": math.nan, "median_factor": math.nan,
                "within_factor_2": 0, "sign_disagreements": 0,
                "disagreeing": [], "n": 0}
    factors = np.array([factor_off(r[4]) for r in kept])
    opposite = [r[0] for r in kept if r[4] < 0]
    return {"worst_factor": float(np.max(factors)),
            "median_factor": float(np.median(factors)),
            "within_factor_2": int(sum(agrees(r[4]) for r in kept)),
            "sign_disagreements": len(opposite),
            "disagreeing": opposite,
            "n": len(kept)}


def verdict(closeness: Mapping[str, Any]) -> str:
    """One plain sentence on how close a case gets to the paper.

    Examples
    --------
    >>> from sdrectl.paper.report import verdict
    >>> verdict({'worst_factor': 3.0, 'median_factor': 1.5,
    ...          'within_factor_2': 5, 'n': 7, 'sign_disagreements': 0})
    'close: 5 of 7 printed figures within a factor of 2 and of the same sign (median factor off 1.5, worst 3)'
    >>> verdict({'worst_factor': 2.4, 'median_factor': 1.2,
    ...          'within_factor_2': 6, 'n': 7, 'sign_disagreements': 1,
    ...          'disagreeing': ['final error, y_P']})
    'close: 6 of 7 printed figures within a factor of 2 and of the same sign (median factor off 1.2, worst 2.4); opposite sign: final error, y_P'
    """
    w, n = closeness.get("within_factor_2", 0), closeness.get("n", 0)
    kind = ("reproduced" if w == n and n else
            "close" if w * 2 > n else "not reproduced")
    text = (f"{kind}: {w} of {n} printed figures within a factor of 2 and "
            f"of the same sign (median factor off "
            f"{_fmt(closeness.get('median_factor'))}, worst "
            f"{_fmt(closeness.get('worst_factor'))})")
    if closeness.get("sign_disagreements"):
        names = closeness.get("disagreeing")
        text += ("; opposite sign: " + ", ".join(names) if names else
                 f"; {closeness['sign_disagreements']} sign disagreement(s)")
    return text


def _agreement_cell(ratio):
    if not np.isfinite(ratio):
        return "—"
    if ratio < 0:
        return "no: opposite sign"
    if ratio == 0:
        return "no: ours is 0"
    if agrees(ratio):
        return "yes"
    return f"no: {_fmt(factor_off(ratio))}× off"


def _fmt(value):
    if value is None or (isinstance(value, float) and not np.isfinite(value)):
        return "—"
    if value == 0:
        return "0"
    if abs(value) >= 1e-2 and abs(value) < 1e3:
        return f"{value:.4g}"
    return f"{value:.4e}"


def comparison_table(case: Union[str, Case], metrics: Mapping[str, Any]
                     ) -> str:
    """Markdown table of one case: quantity, ours, paper, ratio.

    Examples
    --------
    >>> from sdrectl.paper.report import comparison_table
    >>> m = {'max_error_after_settling': {'x': 1e-3, 'y': -1e-3,
    ...      'orientation_deg': 0.05}, 'final_error': {'x': 0.0, 'y': 0.0,
    ...      'orientation_deg': 0.0}, 'peak_startup_torque': 35.0}
    >>> print(comparison_table('nominal', m).splitlines()[-1])
    | peak start-up torque | Nm | 35 | 70 | 0.5 | yes |
    >>> print(comparison_table('nominal', m).splitlines()[6])
    | final error, y_P | m | 0 | -4.8338e-04 | 0 | no: ours is 0 |
    """
    lines = ["| quantity | unit | ours | paper | ours / paper | "
             "same sign, within 2×? |",
             "|---|---|---|---|---|---|"]
    for name, unit, ours, paper, ratio in comparison_rows(case, metrics):
        lines.append(f"| {name} | {unit} | {_fmt(ours)} | {_fmt(paper)} | "
                     f"{_fmt(ratio)} | {_agreement_cell(ratio)} |")
    return "\n".join(lines)


def _json_ready(value):
    if isinstance(value, dict):
        return {str(k): _json_ready(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_ready(v) for v in value]
    if isinstance(value, (np.bool_, bool)):
        return bool(value)
    if isinstance(value, (np.integer,)):
        return int(value)
    if isinstance(value, (np.floating, float)):
        value = float(value)
        return value if math.isfinite(value) else None
    if isinstance(value, np.ndarray):
        return _json_ready(value.tolist())
    return value


def write_metrics_json(document: Mapping[str, Any], out_dir: StrPath) -> str:
    """Write `document` (a dict) as ``metrics.json``; return the path.

    Non-finite numbers become ``null`` so the file is strict JSON.
    """
    path = os.path.join(out_dir, METRICS_FILE)
    atomic_write_json(path, _json_ready(document), allow_nan=False)
    return path


def _settings_lines(document):
    s = document.get("settings", {})
    reading = document.get("reading", {})
    lines = [
        f"- reading: **{reading.get('name', '?')}** — "
        f"{reading.get('description', '')} (initial state: "
        f"{reading.get('initial', '?')}, rate reference: "
        f"{reading.get('rate_reference', '?')})",
        f"- integration: {s.get('method', '?')}, dt = {s.get('dt', '?')} s, "
        f"{s.get('substeps', '?')} RK4 substep(s) per sample; horizon "
        f"{s.get('t_final', '?')} s",
    ]
    return lines


def _g(value):
    return "—" if value is None else f"{value:.3g}"


def _checks_sentence(st):
    """What the pointwise checks found, with margins against their line."""
    if not st.get("checked"):
        return "The pointwise checks were not logged for this run."
    text = (f"Stabilizable at every step: **{st.get('held_at_every_step')}** "
            f"({st.get('steps_checked')} checks at level "
            f"'{st.get('level', '?')}', {st.get('riccati_solves')} Riccati "
            f"solves).  Smallest stabilizability margin "
            f"{_fmt(st.get('min_stabilizability_margin'))} at t = "
            f"{_fmt(st.get('min_stabilizability_margin_t'))} s, "
            f"{_g(st.get('min_stabilizability_ratio'))} times its tolerance "
            f"{_g(st.get('margin_tol'))}; smallest detectability margin "
            f"{_fmt(st.get('min_detectability_margin'))} "
            f"({_g(st.get('min_detectability_ratio'))} times the "
            f"tolerance).  Margins are scaled PBH margins of the normalised, "
            f"balanced pair (`sdrectl.diagnostics`).")
    light = st.get("steps_lightly_damped")
    if light is not None:
        text += (f"  Closed-loop damping: smallest damping ratio "
                 f"{_fmt(st.get('min_closed_loop_damping'))} (t = "
                 f"{_fmt(st.get('min_closed_loop_damping_t'))} s); "
                 + (f"**lightly damped** (ζ < {_fmt(st.get('damping_tol'))}) "
                    f"at {light} of {st.get('steps_checked')} steps, a "
                    f"warning, not a failed check."
                    if light else
                    f"never below {_fmt(st.get('damping_tol'))}."))
    if st.get("naive_rank_min") is not None:
        text += (f"  Naive Krylov rank {st['naive_rank_min']}–"
                 f"{st['naive_rank_max']} against the staircase's controllable "
                 f"dimension {st.get('controllable_dim_min')}.")
    else:
        text += (f"  Controllable dimension (staircase) "
                 f"{st.get('controllable_dim_min')}–"
                 f"{st.get('controllable_dim_max')}.")
    return text


_FIGURE_CAPTIONS = (
    ("x_position", "x position of P"), ("y_position", "y position of P"),
    ("orientation", "platform orientation"),
    ("deflections", "transmission deflections, with a zoomed window"),
    ("torques", "actuator torques"),
    ("errors", "Cartesian pose errors e = z − y"),
    ("diagnostics", "pointwise checks along the run"))


def _figure_lines(figures):
    """Markdown images of the figures of one case (nothing if none)."""
    if not figures:
        return []
    lines = ["Figures:", ""]
    for kind, caption in _FIGURE_CAPTIONS:
        if kind in figures:
            lines.append(f"![{caption}]({figures[kind]})")
            lines.append("")
    return lines


def write_comparison(document: Mapping[str, Any], out_dir: StrPath) -> str:
    """Write ``comparison.md`` (tables for every case in `document`)."""
    lines = ["# Reproduction of the paper's Section 4: our figures beside "
             "the printed ones", ""]
    lines += _settings_lines(document)
    lines.append("- errors are e = z − y (Eq. 47), signed value at the "
                 "largest magnitude; 'after settling' = t ≥ t_s (see "
                 "`settling` in metrics.json)")
    lines.append("")
    for name, entry in document.get("cases", {}).items():
        m = entry["metrics"]
        st = m["stabilizability"]
        lines.append(f"## {entry['case']['title']}")
        lines.append("")
        lines.append(comparison_table(name, m))
        lines.append("")
        c = entry.get("closeness", {})
        lines.append(f"**Verdict: {entry.get('verdict', verdict(c))}.**")
        lines.append("")
        lines.append(
            f"Settling time t_s = {m['settling']['t_settle']:.2f} s; "
            f"closeness: worst factor {_fmt(c.get('worst_factor'))}, median "
            f"factor {_fmt(c.get('median_factor'))}, "
            f"{c.get('within_factor_2', 0)}/{c.get('n', 0)} within a factor "
            f"of 2 with the paper's sign, {c.get('sign_disagreements', 0)} "
            f"sign disagreement(s).")
        off = m.get("steady_state_offset")
        if off is not None:
            fin = m["final_error"]
            keys = ("x", "y", "orientation_deg")
            settled = all(np.isclose(off[k], fin[k], rtol=1e-2, atol=1e-9)
                          for k in keys)
            lines.append(
                "Closed-loop equilibrium near the final state: offset "
                f"(e_x, e_y, e_θ) = ({_fmt(off['x'])} m, {_fmt(off['y'])} m, "
                f"{_fmt(off['orientation_deg'])} deg) against the simulated "
                f"final error ({_fmt(fin['x'])} m, {_fmt(fin['y'])} m, "
                f"{_fmt(fin['orientation_deg'])} deg): "
                + ("equal to 1 %, so the final error is the steady-state "
                   "offset that Eqs. (50)–(52) keep without integral action."
                   if settled else
                   "not equal: the run had not settled onto the equilibrium "
                   "(or none was found)."))
        defl = ", ".join(f"{v:.4f}" for v in m["max_deflection_deg"].values())
        lines.append(f"Max deflections (joints 1–3): {defl} deg.")
        lines.append(_checks_sentence(st))
        lines.append("")
        lines += _figure_lines(entry.get("figures", {}))
    path = os.path.join(out_dir, TABLE_FILE)
    atomic_write_text(path, "\n".join(lines))
    return path
