"""The interpretation study: every reading of the paper's open choices, scored.

The paper leaves open what the six tracked outputs are, the units of Q, the
platform inertia I5zz and whether the springs start preloaded (docs/errata.md,
O1–O3 and E5; :mod:`sdrectl.paper.cases`).  :func:`run_study` simulates
both cases under each reading (with the companion run that defines the
settling window), compares every printed figure with ours and scores the
reading by the geometric mean, over both cases and all seven printed
figures, of the factor by which we are off
(:func:`~sdrectl.paper.report.factor_off`: ``max(|r|, 1/|r|)`` with ``r``
the ratio ours / paper, doubled when the signs disagree).  A run that
diverges or fails is kept in the table with its error message.

Cost: the default study is 23 readings × 2 cases × 2 runs = 92 simulations
of 10 s each.  Each costs about what one simulation of ``sdrectl
reproduce`` costs, so the study costs 23 times ``sdrectl reproduce``.
Measured with ``jobs=2`` on a shared 2-core machine: 598 s for the default
study, 223 s for ``t_final=1`` under a load of 10 (10 to 30 minutes in
all, depending on the load).

Warnings raised in a run (the tracker's ``on_failure='warn'`` policy) are
counted and kept with the run (``n_warnings`` and the first distinct
``warnings`` of each case entry) and summarised in one line per run,
instead of being printed one by one with their source line.
"""

import json
import logging
import math
import os
import time
import warnings
from typing import Any, Mapping, Optional, Sequence, Union

import numpy as np

from .._io import (atomic_write_json, atomic_write_text, locked_directory,
                   staged_outputs)
from .._typing import StrPath
from .._workers import log_to_stderr, run_tasks
from ..exceptions import SDREArgumentError, SDREError
from .cases import CASES, READINGS, STUDY_VARIANTS, Reading, get_reading
from .loop import DEFAULT_T_FINAL
from .report import _fmt, _json_ready, comparison_rows, factor_off
from .run import case_entry

__all__ = ["study_readings", "run_study", "score", "study_table",
           "write_study", "load_study", "STUDY_FILE", "STUDY_TABLE_FILE"]

STUDY_FILE = "study.json"
"""The study's commit record (written last)."""

STUDY_TABLE_FILE = "study.md"

_KEPT_WARNINGS = 3
"""Distinct warning messages kept per run."""

logger = logging.getLogger("sdrectl.study")

I5ZZ_VALUES = (0.0, 4.0 * 0.5 ** 2 / 12, 2 * 4.0 * 0.5 ** 2 / 12)
"""I5zz values of the sensitivity runs, kg m²: none, m5 a5²/12 (default),
twice that."""


Q_SCALES = (10.0, 30.0, 100.0)
"""Factors on Q of the weight scan (evidence for the verdict, not readings)."""


def study_readings(variants: bool = True, i5zz: bool = True,
                   q_scan: bool = True) -> list[Reading]:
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
    """Worker: one simulation, with its warnings; failures returned, not raised.

    Returns ``{'run': SimulationResult or None, 'failure': dict or None,
    'warnings': [distinct messages], 'n_warnings': int, 'wall_time': s}``.
    """
    from .loop import simulate
    kwargs = dict(task)
    kwargs.pop("label")
    kwargs.pop("show_progress", None)
    start = time.perf_counter()
    reached = [0.0]

    def record(t):
        reached[0] = max(reached[0], float(t))

    out: dict[str, Any] = {"run": None, "failure": None}
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            out["run"] = simulate(on_failure="warn", progress=record,
                                  **kwargs)
        except Exception as exc:          # divergence, workspace exit, ...
            out["failure"] = {"failed": True,
                              "error": f"{type(exc).__name__}: {exc}",
                              "t_failed": reached[0]}
    distinct: list[str] = []
    for w in caught:
        text = f"{w.category.__name__}: {w.message}"
        if text not in distinct and len(distinct) < _KEPT_WARNINGS:
            distinct.append(text)
    out.update(warnings=distinct, n_warnings=len(caught),
               wall_time=time.perf_counter() - start)
    return out


class _StudyProgress:
    """``[study] 12 of 92 done (1 failed): label, 3.1 s, 4 warnings (...)``."""

    def __init__(self, tasks, show):
        self.tasks, self.show = tasks, show
        self.done = self.failed = self.warned = self.n_warnings = 0

    def __call__(self, index, result):
        self.done += 1
        self.failed += result["failure"] is not None
        self.warned += result["n_warnings"] > 0
        self.n_warnings += result["n_warnings"]
        if not self.show:
            return
        line = (f"[study] {self.done} of {len(self.tasks)} done"
                f" ({self.failed} failed): {self.tasks[index]['label']}, "
                f"{result['wall_time']:.1f} s")
        if result["failure"] is not None:
            line += f", FAILED: {result['failure']['error'][:120]}"
        if result["n_warnings"]:
            line += (f", {result['n_warnings']} warning(s), first: "
                     f"{result['warnings'][0][:120]}")
        logger.info(line)

    def summary(self):
        return (f"[study] {self.done} of {len(self.tasks)} runs done, "
                f"{self.failed} failed; {self.n_warnings} warning(s) in "
                f"{self.warned} run(s) (counted per case in study.json)")


def _entry_or_failure(case, pair):
    """The case entry, or a failure record if its metrics cannot be formed.

    The steady-state offset evaluates the tracker at the final state, which
    can fail (say, at a singular configuration of a short horizon); one such
    case must not discard the whole study.
    """
    try:
        return case_entry(case, pair[0]["run"], pair[1]["run"])
    except SDREError as exc:
        return {"failed": True,
                "error": f"metrics: {type(exc).__name__}: {exc}",
                "t_failed": float(pair[0]["run"].t[-1])}


def score(entries: Mapping[str, Mapping[str, Any]]) -> float:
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


def run_study(readings: Optional[Sequence[Union[str, Reading]]] = None,
              cases: Sequence[str] = tuple(CASES),
              t_final: float = DEFAULT_T_FINAL, jobs: int = 2,
              progress: bool = True) -> dict[str, Any]:
    """Simulate every reading for every case and score it.

    Parameters
    ----------
    readings : list, optional
        Readings (default :func:`study_readings`).
    cases : sequence of str, optional
    t_final : float, optional
        Horizon of every run, s.
    jobs : int, optional
        Worker processes.
    progress : bool, optional
        Log one line per finished run ("k of N done (f failed)") on the
        ``sdrectl.study`` logger; the final summary line is logged always.

    Returns
    -------
    dict
        ``readings`` (list of per-reading records with ``reading``,
        ``cases`` and ``score``), ``best`` (name of the best-scoring
        reading), ``t_final``, ``wall_time_s``, ``jobs``.
    """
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
    log_to_stderr()
    if progress:
        logger.info(f"[study] {len(readings)} readings x {len(cases)} "
                    f"cases: {len(tasks)} simulations on {jobs} worker(s)")
    start = time.perf_counter()
    tracker = _StudyProgress(tasks, progress)
    results = run_tasks(_study_task, tasks, jobs, on_result=tracker,
                        label=lambda task: task["label"])
    (logger.warning if tracker.failed else logger.info)(tracker.summary())
    records: list[dict[str, Any]] = []
    k = 0
    for reading in readings:
        entries = {}
        for case in cases:
            pair = results[k:k + 2]
            k += 2
            failed = [r["failure"] for r in pair if r["failure"] is not None]
            if failed:
                entries[case] = dict(failed[0])
            else:
                entries[case] = _entry_or_failure(case, pair)
            messages = []
            for r in pair:
                messages += [m for m in r["warnings"] if m not in messages]
            entries[case]["n_warnings"] = sum(r["n_warnings"] for r in pair)
            entries[case]["warnings"] = messages[:_KEPT_WARNINGS]
        records.append({"reading": reading.as_dict(), "cases": entries,
                        "score": score(entries)})
    candidates = [r for r in records if r["reading"]["q_scale"] == 1.0]
    main = [r for r in candidates if r["reading"]["name"] in READINGS]
    best = min(candidates, key=lambda r: r["score"])
    best_main = min(main, key=lambda r: r["score"]) if main else best
    return {"readings": records, "best": best["reading"]["name"],
            "best_main": best_main["reading"]["name"],
            "t_final": t_final, "wall_time_s": time.perf_counter() - start,
            "jobs": jobs}


def _case_cells(entry):
    if entry.get("failed"):
        return ["failed"] * 7
    return [f"{_fmt(row['ours'])} ({_fmt(row['ratio'])}"
            + (", opposite sign)" if row["ratio"] < 0 else ")")
            for row in entry["comparison"]]


def _score_key(record):
    value = record["score"]
    return math.inf if value is None else value


def study_table(study: Mapping[str, Any], case: str) -> str:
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


def _require(value, kind, where):
    if not isinstance(value, kind) or isinstance(value, bool) and \
            kind is not bool:
        expected = (" or ".join(k.__name__ for k in kind)
                    if isinstance(kind, tuple) else kind.__name__)
        raise SDREArgumentError(
            f"{where}: expected {expected}, found {type(value).__name__}")
    return value


def _check_structure(study, path):
    """Check the parts of a study.json that the tables and document read."""
    number = (int, float)
    top = _require(study, dict, f"{path}: the top level")
    for key, kind in (("readings", list), ("t_final", number),
                      ("best", str), ("wall_time_s", number)):
        if key not in top:
            raise SDREArgumentError(f"{path}: no {key!r} entry at the top "
                                    "level")
        _require(top[key], kind, f"{path}: {key!r}")
    if not top["readings"]:
        raise SDREArgumentError(f"{path}: 'readings' is empty")
    for i, rec in enumerate(top["readings"]):
        where = f"{path}: readings[{i}]"
        _require(rec, dict, where)
        for key in ("reading", "cases", "score"):
            if key not in rec:
                raise SDREArgumentError(f"{where} has no {key!r} entry")
        _require(rec["reading"], dict, f"{where}['reading']")
        _require(rec["reading"].get("name"), str, f"{where}['reading']"
                 "['name']")
        _require(rec["reading"].get("q_scale"), number,
                 f"{where}['reading']['q_scale']")
        _require(rec["cases"], dict, f"{where}['cases']")
        if rec["score"] is not None:
            _require(rec["score"], number, f"{where}['score']")
        for case, entry in rec["cases"].items():
            here = f"{where}['cases'][{case!r}]"
            _require(entry, dict, here)
            keys = (("error", "t_failed") if entry.get("failed") else
                    ("metrics", "comparison", "closeness"))
            for key in keys:
                if key not in entry:
                    raise SDREArgumentError(f"{here} has no {key!r} entry")
            if not entry.get("failed"):
                rows = _require(entry["comparison"], list,
                                f"{here}['comparison']")
                for row in rows:
                    _require(row, dict, f"{here}['comparison'] row")


def load_study(path: StrPath) -> dict[str, Any]:
    """Read and check a ``study.json`` written by :func:`write_study`.

    Raises
    ------
    SDREArgumentError
        If the file is not JSON, or not shaped like a study (the message
        names the file and the first entry that is missing or wrong).
    OSError
        If it cannot be read.
    """
    with open(path, encoding="utf-8") as fh:
        try:
            study = json.load(fh)
        except json.JSONDecodeError as exc:
            raise SDREArgumentError(
                f"{path} is not valid JSON: {exc.msg} at line {exc.lineno} "
                f"column {exc.colno}") from None
        except UnicodeDecodeError as exc:
            raise SDREArgumentError(
                f"{path} is not UTF-8 text: {exc.reason}") from None
    _check_structure(study, path)
    return study


def is_study_output(name):
    """True for the file names :func:`write_study` writes."""
    return name in (STUDY_FILE, STUDY_TABLE_FILE)


def write_study(study: Mapping[str, Any], out_dir: StrPath,
                doc: Optional[StrPath] = None) -> list[StrPath]:
    """Write ``study.md`` and ``study.json`` (and the document `doc`).

    Everything is rendered before anything is written; the document is
    written first, then ``study.md``, then ``study.json`` last, each file
    atomically, under the lock of `out_dir`
    (:func:`sdrectl._io.staged_outputs`).
    """
    os.makedirs(out_dir, exist_ok=True)
    slim = _json_ready(study)
    table = study_markdown(study)
    paths = []
    with locked_directory(out_dir):
        if doc:
            from .document import write_document
            paths.append(write_document(study, doc))
        with staged_outputs(out_dir, STUDY_FILE, is_study_output) as stage:
            atomic_write_text(os.path.join(stage, STUDY_TABLE_FILE), table)
            atomic_write_json(os.path.join(stage, STUDY_FILE), slim,
                              indent=1, allow_nan=False)
    return [os.path.join(out_dir, STUDY_FILE),
            os.path.join(out_dir, STUDY_TABLE_FILE)] + paths
