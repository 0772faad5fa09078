"""The interpretation study: every reading of the paper's open choices, scored.

The paper leaves open what the six tracked outputs are, the units of Q, the
platform inertia I5zz and whether the springs start preloaded (READING-NOTES
items 4, 5, 7; :mod:`sdrectl.paper.cases`).  :func:`run_study` simulates
both cases under each reading (with the companion run that defines the
settling window), compares every printed figure with ours and scores the
reading by the geometric mean, over both cases and all seven printed
figures, of the factor by which we are off
(:func:`~sdrectl.paper.report.factor_off`: ``max(|r|, 1/|r|)`` with ``r``
the ratio ours / paper, doubled when the signs disagree).  A run that
diverges or fails is kept in the table with its error message.
"""

import math
import os
import sys
import time

import numpy as np

from .cases import CASES, READINGS, STUDY_VARIANTS, get_reading
from .loop import DEFAULT_T_FINAL
from .report import _fmt, _json_ready, comparison_rows, factor_off
from .run import _limit_blas_threads, case_entry

__all__ = ["study_readings", "run_study", "score", "study_table",
           "write_study", "load_study"]

I5ZZ_VALUES = (0.0, 4.0 * 0.5 ** 2 / 12, 2 * 4.0 * 0.5 ** 2 / 12)
"""I5zz values of the sensitivity runs, kg m²: none, m5 a5²/12 (default),
twice that."""


Q_SCALES = (10.0, 30.0, 100.0)
"""Factors on Q of the weight scan (evidence for the verdict, not readings)."""


def study_readings(variants=True, i5zz=True, q_scan=True):
    """The list of readings the study runs.

    The four main readings, each with the variants of
    :data:`~sdrectl.paper.cases.STUDY_VARIANTS` (preloaded springs, zero
    rate reference), I5zz sensitivity on the joint-space readings and a scan
    of the weight scale on ``joint-rad`` (:data:`Q_SCALES`).

    Examples
    --------
    >>> from sdrectl.paper.study import study_readings
    >>> [r.name for r in study_readings(False, False, False)]
    ['joint-rad', 'joint-deg', 'task-rad', 'task-deg']
    """
    out = []
    for name, reading in READINGS.items():
        out.append(reading)
        if variants:
            out += [reading.with_(**v) for v in STUDY_VARIANTS]
    if q_scan:
        for factor in Q_SCALES:
            out.append(READINGS["joint-rad"].with_(q_scale=factor))
    if i5zz:
        for name in ("joint-rad", "joint-deg"):
            for value in I5ZZ_VALUES:
                if math.isclose(value, I5ZZ_VALUES[1]):
                    continue
                out.append(READINGS[name].with_(I5zz=round(value, 6)))
    return out


def _study_task(task):
    """Worker: one simulation, failures returned rather than raised."""
    from .loop import simulate
    kwargs = dict(task)
    label = kwargs.pop("label")
    show = kwargs.pop("show_progress")
    start = time.perf_counter()
    reached = [0.0]

    def record(t):
        reached[0] = max(reached[0], float(t))

    try:
        run = simulate(on_failure="warn", progress=record, **kwargs)
    except Exception as exc:          # divergence, workspace exit, ...
        return {"failed": True, "error": f"{type(exc).__name__}: {exc}",
                "t_failed": reached[0],
                "wall_time": time.perf_counter() - start}
    if show:
        print(f"[study] {label}: {run.wall_time:.1f} s", file=sys.stderr,
              flush=True)
    return run


def score(entries):
    """Geometric-mean factor off the paper over all printed figures.

    Parameters
    ----------
    entries : dict
        ``{case name: metrics.json case entry}``.

    Returns
    -------
    float
        ``exp(mean(log factor))`` with the factor of
        :func:`~sdrectl.paper.report.factor_off` (a sign disagreement
        counts double); ``inf`` if a case failed.

    Examples
    --------
    >>> from sdrectl.paper.study import score
    >>> score({'a': {'comparison': [{'ratio': 2.0}, {'ratio': 0.5}]}})
    2.0
    >>> round(score({'a': {'comparison': [{'ratio': 2.0}, {'ratio': -0.5}]}}), 6)
    2.828427
    """
    logs = []
    for entry in entries.values():
        if entry.get("failed"):
            return math.inf
        for row in entry["comparison"]:
            factor = factor_off(row["ratio"])
            if not np.isfinite(factor):
                return math.inf
            logs.append(math.log(factor))
    return float(math.exp(np.mean(logs))) if logs else math.inf


def run_study(readings=None, cases=tuple(CASES), t_final=DEFAULT_T_FINAL,
              jobs=2, progress=True):
    """Simulate every reading for every case and score it.

    Returns
    -------
    dict
        ``readings`` (list of per-reading records with ``reading``,
        ``cases`` and ``score``), ``best`` (name of the best-scoring
        reading), ``t_final``, ``wall_time_s``.
    """
    from concurrent.futures import ProcessPoolExecutor
    import multiprocessing

    readings = study_readings() if readings is None else [
        get_reading(r) for r in readings]
    tasks = []
    for reading in readings:
        for case in cases:
            for companion in (False, True):
                tasks.append(dict(
                    case=case, reading=reading, t_final=t_final,
                    on_reference=companion, show_progress=progress,
                    label=f"{reading.name} / {case}"
                          + (" companion" if companion else "")))
    if progress:
        print(f"[study] {len(readings)} readings x {len(cases)} cases: "
              f"{len(tasks)} simulations on {jobs} worker(s)",
              file=sys.stderr, flush=True)
    start = time.perf_counter()
    if jobs > 1:
        _limit_blas_threads()
        context = multiprocessing.get_context("spawn")
        with ProcessPoolExecutor(max_workers=jobs, mp_context=context) as pool:
            results = list(pool.map(_study_task, tasks))
    else:
        results = [_study_task(t) for t in tasks]
    records, k = [], 0
    for reading in readings:
        entries = {}
        for case in cases:
            run, companion = results[k], results[k + 1]
            k += 2
            failed = [r for r in (run, companion) if isinstance(r, dict)]
            if failed:
                entries[case] = {"failed": True, "error": failed[0]["error"],
                                 "t_failed": failed[0]["t_failed"]}
            else:
                entry = case_entry(case, run, companion)
                entries[case] = entry
        records.append({"reading": reading.as_dict(), "cases": entries,
                        "score": score(entries)})
    candidates = [r for r in records if r["reading"]["q_scale"] == 1.0]
    main = [r for r in candidates if r["reading"]["name"] in READINGS]
    best = min(candidates, key=lambda r: r["score"])
    best_main = min(main, key=lambda r: r["score"]) if main else best
    return {"readings": records, "best": best["reading"]["name"],
            "best_main": best_main["reading"]["name"],
            "t_final": t_final, "wall_time_s": time.perf_counter() - start}


def _case_cells(entry):
    if entry.get("failed"):
        return ["failed"] * 7
    return [f"{_fmt(row['ours'])} ({_fmt(row['ratio'])}"
            + (", opposite sign)" if row["ratio"] < 0 else ")")
            for row in entry["comparison"]]


def _score_key(record):
    value = record["score"]
    return math.inf if value is None else value


def study_table(study, case):
    """Markdown table of one case: a row per reading, ``ours (ratio)`` cells."""
    header = ["reading", "max e_x", "max e_y", "max e_θ [deg]", "final e_x",
              "final e_y", "final e_θ [deg]", "start-up τ [Nm]",
              "stabilizable", "score"]
    lines = ["| " + " | ".join(header) + " |",
             "|" + "---|" * len(header)]
    for rec in sorted(study["readings"], key=_score_key):
        entry = rec["cases"].get(case, {"failed": True})
        stab = ("—" if entry.get("failed") else
                str(entry["metrics"]["stabilizability"]
                    .get("held_at_every_step")))
        cells = [rec["reading"]["name"]] + _case_cells(entry) + \
            [stab, _fmt(rec["score"])]
        lines.append("| " + " | ".join(cells) + " |")
    paper = ["**paper**"] + [
        _fmt(row[3]) for row in comparison_rows(case, {
            "max_error_after_settling": {"x": 1, "y": 1,
                                         "orientation_deg": 1},
            "final_error": {"x": 1, "y": 1, "orientation_deg": 1},
            "peak_startup_torque": 1})] + ["—", "1"]
    lines.append("| " + " | ".join(paper) + " |")
    return "\n".join(lines)


def _failures(study):
    out = []
    for rec in study["readings"]:
        for case, entry in rec["cases"].items():
            if entry.get("failed"):
                out.append(f"- {rec['reading']['name']} / {case}: failed at "
                           f"t = {entry['t_failed']:.2f} s: "
                           f"{entry['error'][:200]}")
    return out


def study_markdown(study):
    """The study as Markdown: one table per case, then the failures."""
    lines = [f"Horizon {study['t_final']:g} s; cells are `ours (ours / "
             "paper)`; score = geometric mean over both cases and the seven "
             "printed figures of the factor off the paper, max(|r|, 1/|r|), "
             "doubled where the sign is opposite (1 is a perfect match). "
             f"Best reading: **{study['best']}**.", ""]
    for case in CASES:
        lines += [f"### {CASES[case].title}", "", study_table(study, case),
                  ""]
    failures = _failures(study)
    if failures:
        lines += ["Runs that failed:", ""] + failures + [""]
    return "\n".join(lines)


def load_study(path):
    """Read a ``study.json`` written by :func:`write_study`."""
    import json
    with open(path, encoding="utf-8") as fh:
        return json.load(fh)


def write_study(study, out_dir, doc=None):
    """Write ``study.json`` and ``study.md`` (and the document `doc`)."""
    os.makedirs(out_dir, exist_ok=True)
    slim = _json_ready(study)
    path_json = os.path.join(out_dir, "study.json")
    import json
    with open(path_json, "w", encoding="utf-8") as fh:
        json.dump(slim, fh, indent=1, allow_nan=False)
    path_md = os.path.join(out_dir, "study.md")
    with open(path_md, "w", encoding="utf-8") as fh:
        fh.write(study_markdown(study))
    paths = [path_json, path_md]
    if doc:
        from .document import write_document
        paths.append(write_document(study, doc))
    return paths
