"""Logs of the pointwise diagnostics: a plain table, and a controller's log.

:class:`DiagnosticsLog` is a table with one record per Riccati solve: the
time, the frozen state and every field of
:class:`~sdrectl.diagnostics.PointwiseDiagnostics`, read back as NumPy
columns (``log.t``, ``log.x``, ``log.stabilizability_margin`` ...), as a
structured array, or summarised.

:class:`ControllerLog` is what an SDRE block keeps in ``ctrl.log``.
python-control's drivers ask a block for its output many more times than
a trajectory has points: ``interconnect`` resolves static blocks by
fixed-point passes (the early passes see half-propagated inputs, states
the plant never visits), an adaptive integrator evaluates Runge-Kutta
stages and rejected steps, and ``find_eqpt``, ``linearize`` and the phase
plots evaluate at many states at one time.  So the block records every
solve in ``ctrl.log.raw``, and ``ctrl.log.summary()`` says what ran and
what failed over all of them; the table ``ctrl.log`` itself shows the
latest trajectory, one record per time point in time order (see
:class:`ControllerLog` for the rule), also as ``ctrl.log.trajectory()``.
"""

import logging
import math
from dataclasses import fields
from typing import Any, Optional

import numpy as np
from numpy.typing import NDArray

from ._typing import ArrayLike
from .diagnostics import PointwiseDiagnostics
from .exceptions import SDREArgumentError, SDREDimensionError

__all__ = ["DiagnosticsLog", "ControllerLog", "LogSummary", "log_record"]

_DIAG_FIELDS = tuple(f.name for f in fields(PointwiseDiagnostics))
_RESERVED = frozenset(_DIAG_FIELDS) | {"t", "x"}


def _column_kind(values):
    present = [v for v in values if v is not None]
    complete = len(present) == len(values)
    flags = all(isinstance(v, (bool, np.bool_)) for v in present)
    if complete and flags:
        return "bool"
    if flags:                      # some unknown (None): 1.0, 0.0 or NaN
        return "float"
    if complete and all(isinstance(v, (int, np.integer))
                        and not isinstance(v, (bool, np.bool_))
                        for v in present):
        return "int"
    if all(isinstance(v, (int, float, np.integer, np.floating))
           and not isinstance(v, (bool, np.bool_)) for v in present):
        return "float"
    return "str"


def _column_array(values):
    kind = _column_kind(values)
    if kind == "bool":
        return np.array([bool(v) for v in values], dtype=bool)
    if kind == "int":
        return np.array(values, dtype=int)
    if kind == "float":
        return np.array([math.nan if v is None else float(v)
                         for v in values], dtype=float)  # bools: 1.0 / 0.0
    return np.array(["" if v is None else str(v) for v in values], dtype=str)


def _nan_reduce(reduce, values):
    values = np.asarray(values, dtype=float)
    values = values[~np.isnan(values)]
    return float(reduce(values)) if values.size else math.nan


def _all_or_none(column):
    """``all(column)`` as a bool, or None when there is nothing to judge."""
    return bool(np.all(column)) if len(column) else None


class LogSummary(dict):
    """Summary of a log: a ``dict`` of figures that prints as a table.

    Keys are documented in :meth:`DiagnosticsLog.summary`.  ``all_*``
    entries are None (not True) when nothing was checked.
    """

    _LABELS = (
        ("records", "records", "{}"),
        ("failures", "failed pointwise checks", "{}"),
        ("all_ok", "every check passed", "{}"),
        ("all_stabilizable", "stabilizable at every record", "{}"),
        ("all_detectable", "detectable at every record", "{}"),
        ("all_controllable", "controllable at every record", "{}"),
        ("t_min", "first time [s]", "{:.6g}"),
        ("t_max", "last time [s]", "{:.6g}"),
        ("min_stabilizability_margin", "smallest stabilizability margin",
         "{:.3g}"),
        ("min_detectability_margin", "smallest detectability margin",
         "{:.3g}"),
        ("min_pbh_controllability_margin", "smallest PBH margin (all modes)",
         "{:.3g}"),
        ("margin_tol", "margin tolerance", "{:.3g}"),
        ("min_margin_over_tol", "smallest margin / tolerance", "{:.3g}"),
        ("max_riccati_residual", "largest Riccati residual", "{:.3g}"),
        ("min_damping", "smallest closed-loop damping ratio", "{:.3g}"),
        ("max_cl_real", "largest closed-loop Re(eig) or |eig|", "{:.6g}"),
        ("solves", "Riccati solves", "{}"),
        ("checked_solves", "solves with diagnostics", "{}"),
        ("unchecked_solves", "solves without diagnostics", "{}"),
        ("lightly_damped", "records with damping below damping_tol", "{}"),
        ("fallbacks", "solves that fell back to another Riccati solver",
         "{}"),
        ("trajectory_records", "records on the latest trajectory", "{}"),
        ("unaccepted_solves",
         "solves off the latest trajectory (passes, stages, other runs)",
         "{}"),
        ("passes", "simulation passes", "{}"),
    )

    def verdict(self) -> str:
        """The plain answer first: every check passed, or which failed,
        where and by how much.

        Examples
        --------
        >>> from sdrectl.log import LogSummary
        >>> LogSummary(records=3, failures=0, all_ok=True,
        ...            min_margin_over_tol=2.5e6, lightly_damped=0).verdict()
        'every check passed at all 3 records (smallest margin 2.5e+06 x its tolerance)'
        """
        records, failures = self.get("records", 0), self.get("failures", 0)
        if not records or self.get("all_ok") is None:
            return ""
        if failures:
            kinds = ", ".join(f"{n} {label}"
                              for label, n in self.get("failed", {}).items())
            first, last = self.get("failure_times") or (math.nan, math.nan)
            where = (f"t = {first:.6g} s" if first == last
                     else f"t = {first:.6g} to {last:.6g} s")
            line = (f"{failures} of {records} records FAILED a check, at "
                    f"{where}: {kinds}")
        else:
            line = f"every check passed at all {records} records"
        ratio = self.get("min_margin_over_tol", math.nan)
        if math.isfinite(ratio):     # inf: no mode needed a margin
            line += f" (smallest margin {ratio:.3g} x its tolerance)"
        damped = self.get("lightly_damped", 0)
        if damped:
            line += (f"; {damped} lightly damped (closed-loop damping ratio "
                     f"down to {self.get('min_damping', math.nan):.2g}, "
                     "a warning only)")
        return line

    def _headline(self):
        """What ran, in words, for a controller's log (else '')."""
        if "view" not in self:
            return ""
        where = ("on the latest trajectory" if self["view"] == "trajectory"
                 else "in all")
        return (f"{self['solves']} Riccati solves, {self['checked_solves']} "
                f"checked; {self['records']} records {where}, "
                f"{self['failures']} failed")

    def _empty_text(self):
        solves = self.get("solves")
        if solves and not self.get("checked_solves", 0):
            return (f"{solves} Riccati solves, none checked: the "
                    "pointwise diagnostics were off, so nothing is "
                    "known about stabilizability or detectability")
        if self.get("view") == "trajectory":
            return (f"no trajectory yet: no simulation pass has spanned two "
                    f"times ({solves} Riccati solves, "
                    f"{self['checked_solves']} checked; summary() reports "
                    "every record)")
        return "empty log: nothing was solved or checked"

    def __str__(self):
        if not self.get("records"):
            return self._empty_text()
        rows = []
        for key, label, fmt in self._LABELS:
            if key not in self:
                continue
            value = self[key]
            if isinstance(value, float) and math.isnan(value):
                text = "n/a"
            elif value is None:
                text = "not checked"
            else:
                text = fmt.format(value)
            rows.append((label, text))
        width = max(len(label) for label, _ in rows)
        table = [f"{label:<{width}}  {text}" for label, text in rows]
        lead = [line for line in (self.verdict(), self._headline()) if line]
        return "\n".join(lead + table)


class DiagnosticsLog:
    """Time-stamped table of the pointwise diagnostics of Riccati solves.

    Columns are ``t``, ``x`` (2-D, one row per record), every field of
    :class:`~sdrectl.diagnostics.PointwiseDiagnostics`, and every extra
    keyword given to :meth:`append` (missing extra values read as NaN, or
    ``''`` for text).

    Examples
    --------
    >>> import numpy as np
    >>> from sdrectl.log import DiagnosticsLog
    >>> from sdrectl.diagnostics import pointwise_diagnostics
    >>> A, B = np.array([[0., 1.], [0., 0.]]), np.array([[0.], [1.]])
    >>> d = pointwise_diagnostics(A, B, np.eye(2), residual=1e-15)
    >>> log = DiagnosticsLog()
    >>> for t in (0.1, 0.0, 0.1):
    ...     _ = log.append(t, [1.0, 0.0], d, solve_time=2e-4)
    >>> len(log), len(log.sorted())
    (3, 2)
    >>> log.sorted().t
    array([0. , 0.1])
    >>> log['stabilizability_margin'].shape
    (3,)
    >>> log.summary()['all_stabilizable']
    True
    """

    # the extra names of the last append, checked (a class default too, for
    # logs pickled before it existed)
    _last_extra: Optional[tuple[str, ...]] = None

    def __init__(self) -> None:
        self._rows: list[dict[str, Any]] = []
        self._extra_names: list[str] = []
        self._state_size: Optional[int] = None
        self._last_extra = None

    # The records as a list of dicts; ControllerLog overrides this with a
    # view, so every method below reads records through it.
    @property
    def _records(self):
        return self._rows

    # -- building
    def append(self, t: float, x: ArrayLike, diag: PointwiseDiagnostics,
               **extra: Any) -> int:
        """Add the record of one solve and return its index.

        Parameters
        ----------
        t : float
            Time of the solve.
        x : array_like, shape (n,)
            State at which ``A(x)``, ``B(x)`` were frozen.
        diag : PointwiseDiagnostics
        **extra
            Further figures (numbers, booleans or strings), e.g.
            ``solve_time=...`` or ``action='held'``.

        Returns
        -------
        int
        """
        if not isinstance(diag, PointwiseDiagnostics):
            raise SDREArgumentError(
                f"diag must be a PointwiseDiagnostics; received "
                f"{type(diag).__name__}")
        x = np.array(x, dtype=float).ravel()
        if self._state_size is None:
            self._state_size = x.size
        elif x.size != self._state_size:
            raise SDREDimensionError(
                f"x must have {self._state_size} entries like the earlier "
                f"records; received {x.size}")
        names = tuple(extra)
        if names != self._last_extra:
            # a controller gives the same extra names with every record
            if not _RESERVED.isdisjoint(extra):
                raise SDREArgumentError(
                    f"extra field names "
                    f"{sorted(_RESERVED.intersection(extra))} clash with "
                    f"built-in columns")
            for name in extra:
                if name not in self._extra_names:
                    self._extra_names.append(name)
            self._last_extra = names
        record = diag.as_dict()             # a fresh dict: ours to extend
        record["t"] = float(t)
        record["x"] = x
        record.update(extra)
        self._rows.append(record)
        return len(self._rows) - 1

    def clear(self) -> None:
        """Remove every record."""
        self._rows.clear()
        self._extra_names.clear()
        self._state_size = None
        self._last_extra = None

    def _from_records(self, records):
        log = DiagnosticsLog()
        log._rows = list(records)
        log._extra_names = [name for name in self._extra_names
                            if any(name in r for r in log._rows)]
        log._state_size = self._state_size if records else None
        return log

    # -- access
    @property
    def columns(self) -> tuple[str, ...]:
        """Names of all columns, in order."""
        return ("t", "x") + _DIAG_FIELDS + tuple(self._extra_names)

    def __len__(self):
        return len(self._records)

    def __iter__(self):
        for i in range(len(self)):
            yield self[i]

    def __getitem__(self, key):
        if isinstance(key, str):
            return self.column(key)
        records = self._records
        if isinstance(key, slice):
            return self._from_records(records[key])
        record = records[key]
        full = {name: record.get(name) for name in self.columns}
        full["x"] = record["x"].copy()
        return full

    def __getattr__(self, name):
        if name.startswith("_"):
            raise AttributeError(name)
        if name in self.columns:
            return self.column(name)
        raise AttributeError(
            f"{type(self).__name__!r} object has no attribute {name!r}")

    def column(self, name: str) -> NDArray[Any]:
        """Return one column as a NumPy array (``x`` is 2-D)."""
        if name not in self.columns:
            raise KeyError(f"no column {name!r}; columns are {self.columns}")
        records = self._records
        if name == "x":
            if not records:
                return np.empty((0, self._state_size or 0))
            return np.vstack([r["x"] for r in records])
        values = [r.get(name) for r in records]
        if name == "t":
            return np.array(values, dtype=float)
        return _column_array(values)

    def to_dict(self) -> dict[str, NDArray[Any]]:
        """Return ``{column name: array}`` for every column."""
        return {name: self.column(name) for name in self.columns}

    def as_array(self) -> NDArray[np.void]:
        """Return the log as a NumPy structured array, one row per record.

        ``x`` is a sub-array field of shape ``(n,)``.
        """
        columns = self.to_dict()
        n_state = self._state_size or 0
        dtype: list[tuple[Any, ...]] = []
        for name, values in columns.items():
            if name == "x":
                dtype.append(("x", float, (n_state,)))
            else:
                dtype.append((name, values.dtype))
        table = np.empty(len(self), dtype=dtype)
        for name, values in columns.items():
            table[name] = values.reshape(len(self), n_state) \
                if name == "x" else values
        return table

    # -- derived logs
    def sorted(self) -> "DiagnosticsLog":
        """New log sorted by ``t`` with exact duplicates (same t and x) removed.

        The sort is stable, so of several records with the same ``t`` and
        ``x`` the one appended first is kept.  Records with the same ``t``
        but a different ``x`` (e.g. rejected integrator steps) are kept.
        """
        records = self._records
        order = np.argsort([r["t"] for r in records], kind="stable")
        seen = set()
        kept = []
        for i in order:
            record = records[i]
            key = (record["t"], record["x"].tobytes())
            if key not in seen:
                seen.add(key)
                kept.append(record)
        return self._from_records(kept)

    def failures(self) -> "DiagnosticsLog":
        """New log holding only the records whose ``ok`` is False."""
        return self._from_records([r for r in self._records if not r["ok"]])

    def summary(self) -> LogSummary:
        """Counts and extreme figures over all records.

        Returns
        -------
        LogSummary
            A ``dict`` (printing as a table) with ``records``,
            ``failures``, ``all_ok``, ``all_stabilizable``,
            ``all_detectable``, ``all_controllable`` (None when the log is
            empty: nothing was checked), ``t_min``, ``t_max``,
            ``min_stabilizability_margin``, ``min_detectability_margin``,
            ``min_pbh_controllability_margin``, ``margin_tol``,
            ``min_margin_over_tol`` (the smaller of the two margins divided
            by their tolerance: how far the worst record is from being
            declared unstabilizable or undetectable), ``max_riccati_residual``,
            ``min_damping``, ``max_cl_real`` and ``lightly_damped`` (how many
            records have a closed-loop damping ratio below their
            ``damping_tol``).  NaN figures (unknown) are
            ignored; a figure with no known value is NaN.
        """
        ok = self.column("ok")
        t = self.column("t")
        stab = _nan_reduce(np.min, self.column("stabilizability_margin"))
        det = _nan_reduce(np.min, self.column("detectability_margin"))
        tol = _nan_reduce(np.max, self.column("margin_tol"))
        return LogSummary(
            records=len(self),
            failures=int(np.sum(~ok)),
            all_ok=_all_or_none(ok),
            all_stabilizable=_all_or_none(self.column("stabilizable")),
            all_detectable=_all_or_none(self.column("detectable")),
            all_controllable=_all_or_none(self.column("controllable")),
            t_min=_nan_reduce(np.min, t),
            t_max=_nan_reduce(np.max, t),
            min_stabilizability_margin=stab,
            min_detectability_margin=det,
            min_pbh_controllability_margin=_nan_reduce(
                np.min, self.column("pbh_controllability_margin")),
            margin_tol=tol,
            min_margin_over_tol=_nan_reduce(np.min, [stab, det]) / tol,
            max_riccati_residual=_nan_reduce(
                np.max, self.column("riccati_residual")),
            min_damping=_nan_reduce(np.min, self.column("min_damping")),
            max_cl_real=_nan_reduce(np.max, self.column("max_cl_real")),
            lightly_damped=int(np.nansum(np.asarray(
                self.column("lightly_damped"), dtype=float))),
            **self._failure_figures(ok, t),
        )

    def _failure_figures(self, ok, t):
        """How many records failed each check (as
        :meth:`~sdrectl.diagnostics.PointwiseDiagnostics.failed_checks`
        names them), and over which times."""
        if not len(self) or ok.all():
            return {"failed": {}, "failure_times": None}
        residual_bad = (self.column("riccati_residual")
                        > self.column("residual_tol"))
        explained = np.zeros(len(self), dtype=bool)
        failed = {}
        for check in ("stabilizab", "detectab"):
            passed = self.column(f"{check}le").astype(bool)
            untested = np.isnan(self.column(f"{check}ility_margin"))
            for label, bad in ((f"not {check}le", ~passed & ~untested),
                               (f"{check}ility not tested", ~passed & untested)):
                if bad.any():
                    failed[label] = int(bad.sum())
            explained |= ~passed
        if residual_bad.any():
            failed["Riccati residual above tolerance"] = int(residual_bad.sum())
        other = int(np.sum(~ok & ~explained & ~residual_bad))
        if other:
            failed["closed loop not stable"] = other
        times = t[~ok]
        return {"failed": failed,
                "failure_times": (float(np.min(times)), float(np.max(times)))}

    # -- display
    def __repr__(self):
        if not len(self):
            return f"{type(self).__name__}(0 records)"
        s = self.summary()
        return (f"{type(self).__name__}({s['records']} records, t in "
                f"[{s['t_min']:.6g}, {s['t_max']:.6g}], "
                f"failures={s['failures']}, "
                f"min stabilizability margin="
                f"{s['min_stabilizability_margin']:.3g}, "
                f"max residual={s['max_riccati_residual']:.3g})")

    def __str__(self, max_rows=10):
        lines = [repr(self)]
        records = self._records
        if not records:
            return lines[0]
        lines.append(f"{'t':>12} {'ok':>5} {'stab.margin':>12} "
                     f"{'det.margin':>12} {'residual':>10} {'max_cl':>10}")
        rows = list(range(len(records)))
        if len(rows) > max_rows:
            half = max_rows // 2
            rows = rows[:half] + [None] + rows[-half:]
        for i in rows:
            if i is None:
                lines.append(f"{'...':>12}")
                continue
            r = records[i]
            lines.append(f"{r['t']:12.6g} {str(r['ok']):>5} "
                         f"{r['stabilizability_margin']:12.3g} "
                         f"{r['detectability_margin']:12.3g} "
                         f"{r['riccati_residual']:10.3g} "
                         f"{r['max_cl_real']:10.3g}")
        return "\n".join(lines)


class ControllerLog(DiagnosticsLog):
    """The log of an SDRE block: every solve, and the latest trajectory.

    python-control's drivers ask a block for its output at many more
    points than a trajectory has: ``input_output_response`` at Runge-Kutta
    stages, rejected steps and interconnect's fixed-point passes before its
    final sweep over the returned times; ``find_eqpt``, ``linearize`` and
    the phase-plane plots at many states at one time.  The log therefore
    keeps two things:

    * :attr:`raw`, every record (one per checked solve, and one per
      failure), in the order they happened.  :meth:`summary` and
      :meth:`failures` read it by default: they say what ran and what
      failed, whichever driver ran.
    * the **latest trajectory** (:meth:`trajectory`), which ``len(log)``,
      the columns (``log.t``, ``log.x``, ...), :meth:`as_array` and
      :meth:`sorted` read: one record per time point of the latest
      simulation pass, in time order, the record of the *last* evaluation
      at that time, with ``t`` the evaluation's time.  A pass is a run of
      evaluations whose times never decrease: a time earlier than the one
      before starts a new pass (a new simulation, python-control's final
      sweep over the returned times, a rejected step).  Passes at a single
      time (``find_eqpt``, ``linearize``, the vector field of a phase
      plot) are not trajectories: they stay in :attr:`raw` and do not
      replace the latest trajectory.  So ``log.x`` lies on the trajectory
      the latest simulation returned.  A simulation that starts where the
      previous one ended (a discrete-time run continued) continues its
      trajectory.  Calls made by the user (``ctrl.control(...)``,
      ``ctrl.frozen_gains(...)``) are each kept too.

    Attributes
    ----------
    raw : DiagnosticsLog
        One record per checked Riccati solve and per failure, including
        those at states that no trajectory point used.
    solves : int
        Riccati solves counted by the block.
    unchecked_solves : int
        Solves made with the diagnostics off (they leave no record).
    """

    def __init__(self) -> None:
        # No DiagnosticsLog.__init__: the rows, extra names and state size
        # are those of `raw` (the properties below), not a table of its own.
        self.raw = DiagnosticsLog()
        self.solves = 0
        self.unchecked_solves = 0
        self._trace_t: list[float] = []
        self._trace_index: list[Optional[int]] = []
        self._trace_direct: list[bool] = []
        self._view: Optional[tuple[list[int], list[dict[str, Any]]]] = None

    @property
    def _records(self):
        return self._accepted_view()[1]

    # Read-only: those of `raw` (the setters say so to whoever assigns).
    @property
    def _extra_names(self) -> list[str]:
        return self.raw._extra_names

    @_extra_names.setter
    def _extra_names(self, value: list[str]) -> None:
        raise AttributeError("a ControllerLog's extra names are those of "
                             "its raw log")

    @property
    def _state_size(self) -> Optional[int]:
        return self.raw._state_size

    @_state_size.setter
    def _state_size(self, value: Optional[int]) -> None:
        raise AttributeError("a ControllerLog's state size is that of its "
                             "raw log")

    # -- building (used by the controller)
    def append(self, t: float, x: ArrayLike, diag: PointwiseDiagnostics,
               **extra: Any) -> int:
        """Record a solve in :attr:`raw` and return its index.

        Call :meth:`note_evaluation` with the index to make it the answer
        of an evaluation.
        """
        self._view = None
        return self.raw.append(t, x, diag, **extra)

    def note_solve(self) -> None:
        """Count a Riccati solve."""
        self.solves += 1

    def note_unchecked_solve(self) -> None:
        """Count a solve made with the diagnostics off."""
        self.unchecked_solves += 1

    def note_evaluation(self, t: float, index: Optional[int],
                        direct: bool = False) -> None:
        """The block's output at time `t` came from raw record `index`.

        ``index`` is None for an evaluation with no record (diagnostics
        off, or an answer without a solve).  ``direct`` marks a call made
        by the user (``ctrl.control(...)``, ``ctrl.frozen_gains(...)``)
        rather than by a simulation: each of those is kept in the view.
        """
        self._view = None
        self._trace_t.append(float(t))
        self._trace_index.append(index)
        self._trace_direct.append(bool(direct))

    def clear(self) -> None:
        """Remove every record and the evaluation trace."""
        self.raw.clear()
        self.solves = 0
        self.unchecked_solves = 0
        self._trace_t.clear()
        self._trace_index.clear()
        self._trace_direct.clear()
        self._view = None

    # -- passes and the latest trajectory
    def _passes(self, t):
        """``(start, end)`` of each pass of the simulation times `t`."""
        if not t.size:
            return []
        starts = np.concatenate(([0], np.flatnonzero(t[1:] < t[:-1]) + 1))
        ends = np.append(starts[1:], t.size)
        return list(zip(starts.tolist(), ends.tolist()))

    def _latest_trajectory(self, sim, t):
        """Positions in `sim` of the latest pass that spans two times."""
        for start, end in reversed(self._passes(t)):
            if t[end - 1] > t[start]:       # times never decrease in a pass
                return sim[start:end]
        return sim[:0]

    def _accepted(self):
        """``(t, index)`` of the trajectory view, in time order."""
        direct = np.asarray(self._trace_direct, dtype=bool)
        t_all = np.asarray(self._trace_t, dtype=float)
        sim = np.flatnonzero(~direct)
        kept = [(t_all[i], i, self._trace_index[i])
                for i in np.flatnonzero(direct)]
        last = {}
        for i in self._latest_trajectory(sim, t_all[sim]):
            last[t_all[i]] = i            # the last evaluation at each time
        kept += [(tt, i, self._trace_index[i]) for tt, i in last.items()]
        kept.sort(key=lambda item: (item[0], item[1]))
        return [(tt, index) for tt, _, index in kept if index is not None]

    def _accepted_view(self):
        """``(raw indices, records)`` of the view, computed once per change."""
        if self._view is None:
            rows = self.raw._rows
            accepted = self._accepted()
            records = []
            for t, index in accepted:
                record = dict(rows[index])
                record["t"] = float(t)
                records.append(record)
            self._view = (sorted({index for _, index in accepted}), records)
        return self._view

    def accepted_indices(self) -> list[int]:
        """Indices into :attr:`raw` of the records of the trajectory view."""
        return list(self._accepted_view()[0])

    def trajectory(self) -> DiagnosticsLog:
        """The latest trajectory (and the direct calls) as a plain table.

        The records ``len(log)`` and the columns read; see
        :class:`ControllerLog` for the rule.
        """
        return self._from_records(self._records)

    def passes(self) -> int:
        """Simulation passes so far: runs of evaluations whose times never
        decrease (each simulation makes several)."""
        t = np.asarray(self._trace_t, dtype=float)
        return len(self._passes(t[~np.asarray(self._trace_direct,
                                               dtype=bool)]))

    def failures(self) -> DiagnosticsLog:
        """Every failed record in :attr:`raw`, trajectory or not, with the
        time of its solve."""
        return self.raw.failures()

    def summary(self, view: str = "all") -> LogSummary:
        """What ran and what failed.

        Parameters
        ----------
        view : {'all', 'trajectory'}, optional
            ``'all'`` (default): the figures of :meth:`DiagnosticsLog.summary`
            over every record of :attr:`raw`, whichever driver made it
            (simulations, ``find_eqpt``, ``linearize``, phase plots).
            ``'trajectory'``: over the latest trajectory only
            (:meth:`trajectory`).

        Returns
        -------
        LogSummary
            Those figures (``all_ok`` is True when every check that ran in
            the view passed, None when none ran), plus ``view``,
            ``solves`` (all Riccati solves), ``checked_solves`` (those
            with diagnostics), ``unchecked_solves``, ``fallbacks`` (solves
            whose Riccati layer abandoned a solver before the one that
            succeeded), ``trajectory_records`` (the records of
            :meth:`trajectory`), ``unaccepted_solves`` (solves no
            trajectory point used: the cost of fixed-point passes,
            integrator stages, rejected steps and earlier runs) and
            ``passes``.
        """
        if view == "all":
            out = self.raw.summary()
        elif view == "trajectory":
            out = super().summary()
        else:
            raise SDREArgumentError(
                f"view must be 'all' or 'trajectory'; received {view!r}")
        out["view"] = view
        out["solves"] = self.solves
        out["checked_solves"] = self.solves - self.unchecked_solves
        out["unchecked_solves"] = self.unchecked_solves
        accepted = set(self.accepted_indices())
        out["fallbacks"] = sum(1 for r in self.raw._rows
                               if r.get("fallback"))
        out["trajectory_records"] = len(self)
        out["unaccepted_solves"] = sum(
            1 for i, r in enumerate(self.raw._rows)
            if i not in accepted and r.get("action") == "solved")
        out["passes"] = self.passes()
        return out


def log_record(logger: logging.Logger, t: float, diag: PointwiseDiagnostics
               ) -> None:
    """Emit one diagnostics record to a :mod:`logging` logger.

    ``DEBUG`` for a record whose ``ok`` is True, ``WARNING`` naming every
    failed check with its figures otherwise.

    Parameters
    ----------
    logger : logging.Logger
        Typically ``logging.getLogger('sdrectl')``.
    t : float
    diag : PointwiseDiagnostics

    Examples
    --------
    >>> import logging, numpy as np
    >>> from sdrectl.log import log_record
    >>> from sdrectl.diagnostics import pointwise_diagnostics
    >>> d = pointwise_diagnostics(np.diag([1.0, -1.0]), [[0.0], [1.0]],
    ...                           np.eye(2))
    >>> d.failed_checks()
    ['not stabilizable (PBH margin 0 <= 1e-08)']
    >>> log_record(logging.getLogger('sdrectl'), 0.5, d)
    """
    if diag.ok:
        logger.debug(
            "t=%.6g: SDRE pointwise diagnostics ok (stabilizability margin "
            "%.3g, detectability margin %.3g, residual %.3g)", t,
            diag.stabilizability_margin, diag.detectability_margin,
            diag.riccati_residual)
    else:
        logger.warning("t=%.6g: SDRE pointwise check failed: %s", t,
                       "; ".join(diag.failed_checks()))
