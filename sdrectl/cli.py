"""Command-line interface: ``sdrectl reproduce``, ``compare``, ``diagnose``,
``robustness``, ``study`` and ``precompile``.

Examples
--------
::

    sdrectl reproduce                       # both cases -> ./reproduce
    sdrectl reproduce --case nominal --out results --method adaptive
    sdrectl compare --controllers paper,sdre-trajgen-integral --jobs 2
    sdrectl diagnose --case model-error --t-final 2 --every 0.1
    sdrectl robustness --n 20 --t-final 2 --jobs 2
    sdrectl study --out study               # the interpretation study

One vocabulary across the commands:

* ``--case`` is ``nominal``, ``model-error`` or ``all`` (the default);
  ``robustness`` takes one case, ``model-error`` by default, since a sweep
  generalises the paper's model error around one case.
* ``--out DIR`` defaults to ``./COMMAND`` (``./reproduce``, ``./compare``,
  ``./robustness``, ``./study``), so that the commands never write into
  each other's directories.
* ``--jobs N`` is the number of worker processes (default 2; for
  ``robustness``, one per core).  ``--workers`` is its deprecated alias.
* ``paper`` names the paper's tracker in ``compare`` and ``robustness``;
  ``sdre_tracker`` is its deprecated alias.
* A refused name gets one message: ``invalid choice: 'x' (choose from
  a, b, c)``.

Every command takes ``--help``; ``sdrectl --version`` prints the version.

Exit status
-----------
0
    Success.
1
    ``diagnose`` found a step that was not stabilizable, or a worker
    process died.
2
    A one-line message on stderr: a bad argument, an unusable output
    directory (not creatable, not writable, a dangling symbolic link, or
    locked by another run), a corrupt ``--from-json`` file, more work than
    the guard allows without ``--force``, a simulation that failed (with a
    hint when the sample time is too large for RK4), or a failed write
    (a full disk).
130, 143
    Interrupted by SIGINT or SIGTERM: the worker processes are ended, the
    files being written are discarded, and the output directory keeps its
    previous complete results.

Building the parser imports no python-control (the names it offers are
copies of :mod:`sdrectl.paper`'s tables, kept equal by the tests), so every
``--help`` and ``--version`` answers at once.
"""

import argparse
import contextlib
import math
import os
import signal
import sys
import tempfile
import warnings
from typing import Any, Optional, Sequence

__all__ = ["main", "build_parser", "MAX_STEPS_PER_RUN"]

# --- The names the parser offers --------------------------------------------
# Copies of sdrectl.paper's tables, so that building the parser (and every
# --help) imports no python-control; tests/test_cli.py keeps them equal to
# the tables they copy.

_CASES = ("nominal", "model-error")
"""``sdrectl.paper.cases.CASES``."""

_CASE_CHOICES = _CASES + ("all",)

_READINGS = ("joint-deg", "joint-rad", "task-deg", "task-rad")
"""``sorted(sdrectl.paper.cases.READINGS)``."""

_DEFAULT_READING = "joint-rad"
"""``sdrectl.paper.cases.DEFAULT_READING``."""

_COMPARE_CONTROLLERS = (
    "paper", "sdre-trajgen", "sdre-trajgen-integral",
    "sdre-trajgen-integral-sampled", "sdre-trajgen-integral-sampled-sat",
    "lqr-initial", "pd-gravity",
    "sdre-trajgen-integral-sampled-sat+encoders",
    "sdre-trajgen-integral-sampled-sat+encoders-ekf",
    "sdre-trajgen-integral-sampled-sat+motor")
"""``sdrectl.paper.compare.CONTROLLERS``, in its order (the last three: the
recommended tracker on encoders, ``compare.SENSED``)."""

_RECOMMENDED = "sdre-trajgen-integral-sampled-sat"
"""``sdrectl.paper.compare.RECOMMENDED``."""

_ROBUSTNESS_CONTROLLERS = (
    "paper", "sdre-trajgen", "sdre-trajgen-integral",
    "sdre-trajgen-integral-sampled", "sdre-trajgen-integral-sampled-sat")
"""``sdrectl.paper.robustness.controller_names()``: the paper's tracker and
the SDRE controllers of ``compare``."""

_CONTROLLER_ALIASES = {"sdre_tracker": "paper"}
"""``sdrectl.paper.robustness.CONTROLLER_ALIASES``: deprecated names."""

_PAPER_DT = 0.01
"""The paper's sample time, s (``sdrectl.paper.loop.PAPER_DT``)."""

MAX_STEPS_PER_RUN = 100_000
"""RK4 steps per simulation allowed without ``--force``: 100 times the
paper's run (10 s at 0.01 s), which takes about a minute or two here."""

_STUDY_RUNS = 92
"""Simulations of the default study (23 readings x 2 cases x 2 runs)."""


class _Interrupted(BaseException):
    """Raised by the SIGINT/SIGTERM handler of :func:`main`."""

    def __init__(self, signum):
        super().__init__(signum)
        self.signum = signum


def _invalid_choice(value, choices):
    """The one message of every refused name, option or command."""
    return (f"invalid choice: {value!r} (choose from "
            f"{', '.join(map(str, choices))})")


class _Parser(argparse.ArgumentParser):
    """argparse, with :func:`_invalid_choice` as its choice error."""

    def _check_value(self, action, value):
        if action.choices is not None and value not in action.choices:
            raise argparse.ArgumentError(
                action, _invalid_choice(value, action.choices))


def _controller(text):
    """A controller name; a deprecated alias becomes its new name."""
    name = text.strip()
    new = _CONTROLLER_ALIASES.get(name)
    if new is None:
        return name
    warnings.warn(f"the controller name {name!r} is deprecated: use {new!r}",
                  FutureWarning, stacklevel=2)
    return new


def _controller_list(text):
    """A comma-separated list of :data:`_COMPARE_CONTROLLERS`."""
    names = [_controller(n) for n in text.split(",") if n.strip()]
    if not names:
        raise argparse.ArgumentTypeError(
            f"expected a comma-separated list of controllers; received "
            f"{text!r}")
    for name in names:
        if name not in _COMPARE_CONTROLLERS:
            raise argparse.ArgumentTypeError(
                _invalid_choice(name, _COMPARE_CONTROLLERS))
    return list(dict.fromkeys(names))


class _DeprecatedOption(argparse.Action):
    """An old option name that stores into its replacement, with a warning."""

    def __init__(self, option_strings, dest, replacement, **kwargs):
        super().__init__(option_strings, dest, **kwargs)
        self.replacement = replacement

    def __call__(self, parser, namespace, values, option_string=None):
        warnings.warn(f"{option_string} is deprecated: use "
                      f"{self.replacement}", FutureWarning, stacklevel=2)
        setattr(namespace, self.dest, values)


def _positive_float(text):
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected a positive number; received {text!r}") from None
    if not math.isfinite(value) or value <= 0:
        raise argparse.ArgumentTypeError(
            f"expected a positive number; received {text!r}")
    return value


def _integer(text, low, kind):
    try:
        value = int(text)
    except ValueError:
        value = low - 1
    if value < low:
        raise argparse.ArgumentTypeError(
            f"expected a {kind} integer; received {text!r}")
    return value


def _positive_int(text):
    return _integer(text, 1, "positive")


def _nonnegative_int(text):
    return _integer(text, 0, "non-negative")


def _formats(text):
    formats = tuple(f.strip().lower() for f in text.split(",") if f.strip())
    bad = [f for f in formats if f not in ("png", "svg", "pdf")]
    if bad or not formats:
        raise argparse.ArgumentTypeError(
            f"expected a comma-separated list of png, svg, pdf; received {text!r}")
    return tuple(dict.fromkeys(formats))


_CASE_HELP = "which case of the paper (default: all: both cases)"


def _add_case(p):
    p.add_argument("--case", default="all", choices=_CASE_CHOICES,
                   help=_CASE_HELP)


def _add_out(p, command, what=""):
    p.add_argument("--out", default=command, metavar="DIR",
                   help=f"output directory{what} (default: ./{command}, "
                        "named after the command, like every command's)")


def _add_jobs(p, default=2, extra=""):
    p.add_argument("--jobs", type=_positive_int, default=default,
                   help="worker processes (default: "
                        f"{default or 'one per core'}){extra}")


def _add_quiet(p, what="no progress lines on stderr"):
    p.add_argument("--quiet", action="store_true", help=what)


def _add_t_final(p, what="simulated horizon (default: 10)"):
    p.add_argument("--t-final", type=_positive_float, default=10.0,
                   metavar="SECONDS", help=what)


def _add_simulation(p):
    _add_case(p)
    p.add_argument("--method", default="rk4", choices=("rk4", "adaptive"),
                   help="rk4: the paper's RK4 with the torque held over "
                        "each 0.01 s sample (default); adaptive: "
                        "continuous-time loop with solve_ivp (cross-check)")
    p.add_argument("--reading", default=_DEFAULT_READING, choices=_READINGS,
                   metavar="READING",
                   help="interpretation of the tracked output and units, "
                        f"one of {', '.join(_READINGS)} (default: "
                        f"{_DEFAULT_READING})")
    _add_t_final(p)
    p.add_argument("--dt", type=_positive_float, default=_PAPER_DT,
                   metavar="SECONDS", help="sample time (default: 0.01)")
    p.add_argument("--substeps", type=_positive_int, default=1,
                   help="RK4 steps per sample (default: 1)")
    _add_force(p)


def _add_force(p):
    p.add_argument("--force", action="store_true",
                   help="run even if the estimated work exceeds "
                        f"{MAX_STEPS_PER_RUN:,} RK4 steps per simulation "
                        "(100 times the paper's run)")


def _reproduce_arguments(rep):
    _add_simulation(rep)
    _add_out(rep, "reproduce", " (created; locked while the run writes)")
    _add_jobs(rep)
    rep.add_argument("--no-figures", action="store_true",
                     help="skip the figures")
    rep.add_argument("--formats", type=_formats, default=("png",),
                     metavar="LIST",
                     help="figure file formats, comma-separated, of png, "
                          "svg, pdf (default: png)")
    _add_quiet(rep)


def _diagnose_arguments(diag):
    _add_simulation(diag)
    diag.add_argument("--every", type=_positive_float, default=0.5,
                      metavar="SECONDS",
                      help="print one row per this much simulated time "
                           "(default: 0.5)")


def _study_arguments(st):
    _add_out(st, "study")
    _add_t_final(st, "simulated horizon of every run (default: 10); the "
                     "cost grows in proportion")
    _add_jobs(st, extra="; more than the number of cores does not help")
    st.add_argument("--doc", metavar="FILE", default=None,
                    help="also write the reproduction document (e.g. "
                         "docs/reproduction.md)")
    st.add_argument("--from-json", metavar="FILE", default=None,
                    help="do not simulate: rewrite the tables (and --doc) "
                         "from a study.json of an earlier run")
    _add_quiet(st, "no progress lines (one per finished run) on stderr; the "
                   "final summary and errors are still printed")
    _add_force(st)


def _compare_arguments(c):
    _add_case(c)
    _add_out(c, "compare")
    c.add_argument("--controllers", type=_controller_list,
                   default=list(_COMPARE_CONTROLLERS), metavar="NAMES",
                   help="comma-separated controllers, of "
                        f"{', '.join(_COMPARE_CONTROLLERS)} (default: all)")
    _add_t_final(c, "simulated horizon, a multiple of the paper's 0.01 s "
                    "sample (default: 10)")
    _add_jobs(c)
    _add_quiet(c)
    _add_force(c)


def _robustness_arguments(rob):
    rob.add_argument("--case", default="model-error", choices=_CASES,
                     help="the case whose weights the loop uses and whose "
                          "model factor the family is centred on (default: "
                          "model-error, factors 0.9: a sweep generalises the "
                          "paper's model error, so it takes one case, not "
                          "all)")
    rob.add_argument("--controller", type=_controller, default="paper",
                     choices=_ROBUSTNESS_CONTROLLERS, metavar="NAME",
                     help="the controller under test, one of "
                          f"{', '.join(_ROBUSTNESS_CONTROLLERS)} (default: "
                          f"paper, the paper's tracker; {_RECOMMENDED} is "
                          "the one `sdrectl compare` recommends)")
    rob.add_argument("--n", type=_positive_int, default=200,
                     help="number of samples (default: 200)")
    rob.add_argument("--spread", type=float, default=0.1,
                     help="relative half-width of the factors (default: 0.1)")
    rob.add_argument("--seed", type=_nonnegative_int, default=0,
                     help="seed of the sweep (default: 0)")
    _add_t_final(rob, "horizon (default: 10)")
    _add_out(rob, "robustness")
    rob.add_argument("--scheduler", metavar="ADDRESS", default=None,
                     help="Dask scheduler, e.g. tcp://host:8786 (default: a "
                          "local pool)")
    _add_jobs(rob, default=None, extra="; the local pool's, so not with "
                                       "--scheduler")
    rob.add_argument("--workers", dest="jobs", type=_positive_int,
                     action=_DeprecatedOption, replacement="--jobs",
                     help=argparse.SUPPRESS)
    rob.add_argument("--resume", action="store_true",
                     help="finish the interrupted sweep in --out")
    rob.add_argument("--no-plots", action="store_true",
                     help="skip the PNG plots")
    _add_quiet(rob, "no progress bar")


def _version():
    from . import __version__
    return __version__


_OVERVIEW = """\
sdrectl extends python-control with State-Dependent Riccati Equation (SDRE)
control: SDRE regulators and trackers as python-control I/O blocks, verified
Riccati solvers and pointwise diagnostics (import sdrectl).  Its commands
run the elastic-joint 2-RRR parallel robot of Kilicaslan (2015): the paper's
Section 4, better controllers, and Monte Carlo sweeps."""

_COMMANDS = (
    ("reproduce", "simulate the paper's two cases and write metrics.json, "
                  "comparison.md and the figures of Figs. 2-11",
     "sdrectl reproduce --out results"),
    ("compare", "run the paper's cases with better controllers and "
                "tabulate them against the paper",
     "sdrectl compare --controllers paper,sdre-trajgen-integral"),
    ("diagnose", "run the loop and print its pointwise diagnostics",
     "sdrectl diagnose --case model-error --t-final 2 --every 0.1"),
    ("robustness", "Monte Carlo sweep over model errors, on this machine "
                   "or a Dask cluster",
     "sdrectl robustness --n 20 --t-final 2 --jobs 2"),
    ("study", "run the interpretation study of the paper's open choices",
     "sdrectl study --t-final 1"),
    ("precompile", "compile the numba kernels of the 'fast' extra, once",
     "sdrectl precompile"),
)


def _epilog():
    import textwrap
    lines = ["commands, with one example each (sdrectl COMMAND --help "
             "describes a command):"]
    for name, summary, example in _COMMANDS:
        text = textwrap.wrap(summary, 79 - 15)
        lines.append(f"  {name:<12} {text[0]}")
        lines += [f"{'':15}{line}" for line in text[1:]]
        lines.append(f"{'':15}$ {example}")
    return "\n".join(lines)


def build_parser() -> argparse.ArgumentParser:
    """The argparse parser of the ``sdrectl`` command.

    Building it imports nothing heavy (no python-control), so every
    ``--help`` answers at once.

    Examples
    --------
    >>> from sdrectl.cli import build_parser
    >>> args = build_parser().parse_args(['diagnose', '--t-final', '1'])
    >>> args.case, args.t_final, args.dt
    ('all', 1.0, 0.01)
    """
    parser = _Parser(prog="sdrectl", description=_OVERVIEW, epilog=_epilog(),
                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--version", action="version",
                        version=f"sdrectl {_version()}")
    sub = parser.add_subparsers(
        dest="command", metavar="COMMAND", parser_class=_Parser,
        help=f"one of {', '.join(name for name, _, _ in _COMMANDS)}")
    sub.required = True

    rep = sub.add_parser(
        "reproduce",
        description="Simulate the paper's cases (run + companion run from "
                    "the reference start, for the settling window) and write "
                    "metrics.json, comparison.md, timing.json and the PNG "
                    "figures of Figs. 2-11 into --out.  The files appear "
                    "only when all are written, metrics.json last; outputs "
                    "of an earlier run that this run does not write (say, "
                    "of another --case) are removed.  A second run into the "
                    "same directory fails at once.")
    _reproduce_arguments(rep)

    cmp_ = sub.add_parser(
        "compare",
        description="Run the paper's two cases from the paper's initial "
                    "state in its 0.01 s RK4 sample-and-hold loop with the "
                    "paper's tracker, SDRE trajectory-feedforward trackers "
                    "(with integral action, sampled-data design, saturation), "
                    "an LQR designed once, a motor-side PD, and the "
                    "recommended tracker measured by encoders with an SDRE "
                    "or extended Kalman estimator, and write compare.md, "
                    "compare.json, one log-scale error plot and one "
                    "estimation-error plot per case into --out.  Each "
                    "controller costs two "
                    "10 s simulations per case (run and companion).")
    _compare_arguments(cmp_)

    diag = sub.add_parser(
        "diagnose",
        description="Run the closed loop and print, along it, the sound "
                    "controllability test (staircase dimension, PBH "
                    "margin), the naive Krylov rank, the stabilizability "
                    "margin and the Riccati residual.")
    _diagnose_arguments(diag)

    rob = sub.add_parser(
        "robustness",
        description="Run the paper's loop for --n samples of the model-error "
                    "family (model inertia, stiffness and damping factors and "
                    "initial errors, uniform within --spread) and write "
                    "runs.csv, summary.md and PNG plots into --out.  The "
                    "finished runs are kept in --out/checkpoint.json as they "
                    "come: after an interruption, --resume finishes the "
                    "sweep.  Needs the 'montecarlo' extra: "
                    "python -m pip install -e \".[montecarlo]\" in the "
                    "sdrectl checkout.")
    _robustness_arguments(rob)

    st = sub.add_parser(
        "study",
        description="Run every reading of the paper's open choices for both "
                    f"cases ({_STUDY_RUNS} simulations of --t-final seconds) "
                    "and tabulate the metrics against the paper.  Cost: "
                    "each simulation costs about as much as one run of "
                    "`sdrectl reproduce` with the same --t-final, so the "
                    "study costs 23 times `sdrectl reproduce --case all`. "
                    "Measured with --jobs 2 on a shared 2-core machine "
                    "(Python 3.11, one BLAS thread per worker): 598 s for "
                    "the default 10 s study, and 223 s for --t-final 1 "
                    "under a load of 10; plan for 10 to 30 min.")
    _study_arguments(st)

    sub.add_parser(
        "precompile",
        description="Compile (or load from numba's on-disk cache) every "
                    "numba kernel of sdrectl's compiled path: the small "
                    "dense linear algebra, the warm-started Riccati solver, "
                    "the 2-RRR plant and the pointwise diagnostics.  From "
                    "an empty cache this takes one to two minutes of CPU; "
                    "afterwards every process loads the kernels in about a "
                    "second, so run it once after installing (or upgrading) "
                    "sdrectl with the 'fast' extra.  Prints, for each group, "
                    "how many kernels were compiled or loaded and the time. "
                    "Does nothing when numba is not installed or "
                    "SDRECTL_COMPILED=0.")
    return parser


def _fail(message):
    print(f"sdrectl: error: {message}", file=sys.stderr, flush=True)
    return 2


def _writable_dir(path, create=True):
    """Create `path` if needed; return an error message or None."""
    if os.path.islink(path) and not os.path.exists(path):
        return (f"output path {path!r} is a symbolic link to "
                f"{os.readlink(path)!r}, which does not exist")
    if os.path.exists(path) and not os.path.isdir(path):
        return f"output path {path!r} exists and is not a directory"
    if not create:
        return None
    try:
        os.makedirs(path, exist_ok=True)
    except OSError as exc:
        return f"cannot create output directory {path!r}: {exc.strerror}"
    if not os.path.isdir(path):
        return f"output path {path!r} is not a directory"
    try:
        fd, probe = tempfile.mkstemp(prefix=".sdrectl-write-test-", dir=path)
        os.close(fd)
        os.remove(probe)
    except OSError as exc:
        return f"output directory {path!r} is not writable: {exc.strerror}"
    return None


def _cases(choice):
    return ["nominal", "model-error"] if choice == "all" else [choice]


def _check_work(t_final, dt, substeps, runs, force):
    """Refuse (message) a run whose RK4 step count exceeds the guard."""
    samples = t_final / dt
    steps = samples * substeps
    if not math.isfinite(steps):
        return (f"--t-final {t_final:g} s with --dt {dt:g} s is more samples "
                "than can be counted")
    if steps > MAX_STEPS_PER_RUN and not force:
        return (f"estimated {steps:.3g} RK4 steps per simulation (t-final "
                f"{t_final:g} s / dt {dt:g} s x {substeps} substep(s)), "
                f"{runs} simulation(s): {steps / 1000:.3g} times the "
                f"paper's run of 1000 steps, above the limit of "
                f"{MAX_STEPS_PER_RUN:,}; pass --force to run it anyway")
    return None


def _check_horizon(t_final, dt, dt_name="--dt"):
    """Refuse (message) a horizon that is not a whole number of samples."""
    steps = t_final / dt
    if round(steps) < 1 or abs(steps - round(steps)) > 1e-6 * max(1.0, steps):
        return (f"--t-final ({t_final:g} s) must be a multiple of {dt_name} "
                f"({dt:g} s)")
    return None


def _check_run(args, runs):
    return (_check_work(args.t_final, args.dt, args.substeps, runs,
                        args.force) or _check_horizon(args.t_final, args.dt))


def _summary_lines(name, entry):
    """What ``reproduce`` prints for one case: closeness, then stabilizability."""
    from .paper.report import factor_off
    c = entry.get("closeness", {})
    rows = [r for r in entry.get("comparison", [])
            if r.get("ratio") is not None
            and not math.isnan(factor_off(r["ratio"]))]
    lines = [f"{name}: {c.get('within_factor_2', 0)} of {c.get('n', 0)} "
             f"printed figures agree with the paper's within a factor of 2 "
             f"(factor = max(|r|, 1/|r|) of r = ours / paper, doubled if "
             f"the signs differ); median factor "
             f"{c.get('median_factor', math.nan):.3g}"]
    if rows:
        worst = max(rows, key=lambda r: factor_off(r["ratio"]))
        lines[0] += (f"; worst {factor_off(worst['ratio']):.3g}: "
                     f"{worst['quantity']}, ours / paper = "
                     f"{worst['ratio']:.3g}")
    if c.get("sign_disagreements"):
        lines[0] += f"; {c['sign_disagreements']} sign disagreement(s)"
    st = entry["metrics"]["stabilizability"]
    lines.append(f"{name}: stabilizable at every step: "
                 f"{st.get('held_at_every_step')} "
                 f"({st['riccati_solves']} Riccati solves)")
    return lines


def _cmd_reproduce(args):
    from ._workers import start_workers
    problem = (_check_run(args, 2 * len(_cases(args.case)))
               or _writable_dir(args.out))
    if problem:
        return _fail(problem)
    cases = _cases(args.case)
    # The workers start before this process imports python-control (the
    # import of sdrectl.paper.run), so that the imports run side by side.
    jobs = min(args.jobs, 2 * len(cases))
    pool = (start_workers(jobs, preload=("sdrectl.paper.run",)) if jobs > 1
            else contextlib.nullcontext())
    with pool as workers:
        from .paper.run import reproduce
        document = reproduce(
            cases, args.out, reading=args.reading, method=args.method,
            t_final=args.t_final, dt=args.dt, substeps=args.substeps,
            progress=not args.quiet, jobs=args.jobs,
            figures=not args.no_figures, formats=args.formats,
            workers=workers)
    for name, entry in document["cases"].items():
        for line in _summary_lines(name, entry):
            print(line)
    print(f"results in {os.path.abspath(args.out)}")
    return 0


def _cmd_compare(args):
    names = args.controllers
    problem = (_check_work(args.t_final, _PAPER_DT, 1,
                           2 * len(names) * len(_cases(args.case)),
                           args.force)
               or _check_horizon(args.t_final, _PAPER_DT,
                                 "the paper's sample time")
               or _writable_dir(args.out))
    if problem:
        return _fail(problem)
    from .paper.compare import compare

    def progress(index, total, task, failed):
        if not args.quiet:
            state = f"failed: {failed}" if failed else "done"
            print(f"[compare] {index + 1} of {total}: {task['name']} on "
                  f"{task['case']}{' (companion)' if task['on_reference'] else ''}"
                  f" {state}", file=sys.stderr, flush=True)

    document = compare(_cases(args.case), args.out, controllers=names,
                       t_final=args.t_final, jobs=args.jobs,
                       progress=progress)
    best = document["recommended"]
    for case, block in document["cases"].items():
        entry = block["controllers"].get(best)
        if entry is None or entry["failed"]:
            continue
        factors = [f for f in entry["factor_vs_paper"] if f is not None]
        exact = 7 - len(factors)
        print(f"{case}: {best}: the printed errors are "
              f"{min(factors):.3g}x to {max(factors):.3g}x smaller than the "
              f"paper's (factor = |paper| / |ours|)"
              + (f", {exact} of them exactly zero" if exact else "")
              + "; peak start-up torque "
              f"{entry['peak_startup_torque']:.1f} Nm (paper "
              f"{block['paper_printed']['peak_startup_torque']:g} Nm)")
    print(f"results in {os.path.abspath(args.out)}")
    return 0


def _cmd_diagnose(args):
    problem = _check_run(args, len(_cases(args.case)))
    if problem:
        return _fail(problem)
    import numpy as np
    from .paper.loop import simulate
    status = 0
    for case in _cases(args.case):
        run = simulate(case, args.reading, method=args.method,
                       t_final=args.t_final, dt=args.dt,
                       substeps=args.substeps, on_failure="warn")
        log = run.log
        if log is None:     # pragma: no cover - simulate's tracker keeps one
            raise RuntimeError("the simulation kept no diagnostics log")
        print(f"# case {case}, reading {args.reading}, method "
              f"{args.method}: {len(log)} pointwise checks, "
              f"{run.nsolves} Riccati solves")
        print(f"{'t [s]':>8} {'ctrl dim':>8} {'PBH ctrl':>10} "
              f"{'naive rank':>10} {'stabilizable':>12} {'stab margin':>11} "
              f"{'residual':>10} {'min damping':>11}")
        next_t = -np.inf
        for i, t in enumerate(log.t):
            if t + 1e-9 < next_t and i != len(log) - 1:
                continue
            next_t = t + args.every
            print(f"{t:8.3f} {int(log.controllable_dim[i]):8d} "
                  f"{log.pbh_controllability_margin[i]:10.3e} "
                  f"{int(log.naive_rank[i]):10d} "
                  f"{str(bool(log.stabilizable[i])):>12} "
                  f"{log.stabilizability_margin[i]:11.3e} "
                  f"{log.riccati_residual[i]:10.2e} "
                  f"{log.min_damping[i]:11.3e}")
        stab = np.asarray(log.stabilizable, dtype=bool)
        print(f"# stabilizable at every step: {bool(stab.all())} "
              f"({int((~stab).sum())} failures); min stabilizability margin "
              f"{np.nanmin(log.stabilizability_margin):.3e}; naive rank "
              f"{int(np.min(log.naive_rank))}-{int(np.max(log.naive_rank))} "
              f"vs controllable dimension "
              f"{int(np.min(log.controllable_dim))}-"
              f"{int(np.max(log.controllable_dim))} of 12")
        if not stab.all():
            status = 1
    return status


def _cmd_study(args):
    from .paper.study import load_study, run_study, write_study
    study = None
    if args.from_json:
        if not os.path.isfile(args.from_json):
            return _fail(f"--from-json: no such file {args.from_json!r}")
        study = load_study(args.from_json)
    else:
        problem = _check_work(args.t_final, _PAPER_DT, 1, _STUDY_RUNS,
                              args.force)
        if problem:
            return _fail(problem)
    problem = _writable_dir(args.out, create=False)
    if not problem and args.doc:
        problem = _writable_dir(os.path.dirname(os.path.abspath(args.doc)))
    problem = problem or _writable_dir(args.out)
    if problem:
        return _fail(problem)
    from ._io import locked_directory
    with locked_directory(args.out):
        if study is None:
            study = run_study(t_final=args.t_final, jobs=args.jobs,
                              progress=not args.quiet)
        try:
            paths = write_study(study, args.out, doc=args.doc)
        except (KeyError, TypeError, ValueError, AttributeError,
                IndexError) as exc:
            if not args.from_json:
                raise
            return _fail(f"--from-json {args.from_json!r} is not a study "
                         f"written by `sdrectl study` ({type(exc).__name__}"
                         f": {exc})")
    for p in paths:
        print(p)
    return 0


def _cmd_robustness(args):
    from .paper import robustness
    try:
        family = robustness.ModelErrorFamily(
            case=args.case, spread=args.spread, t_final=args.t_final,
            controller=args.controller)
        problem = _writable_dir(args.out)
        if problem:
            return _fail(problem)
        table, _ = robustness.run_robustness(
            family, args.n, args.seed, args.out, client=args.scheduler,
            workers=args.jobs, resume=args.resume,
            progress=not args.quiet, plots=not args.no_plots)
    except (_Interrupted, KeyboardInterrupt) as exc:
        signum = getattr(exc, "signum", signal.SIGINT)
        print(f"sdrectl: interrupted by {signal.Signals(signum).name}; the "
              f"finished runs are kept in {args.out!r}: add --resume to "
              f"finish the sweep", file=sys.stderr, flush=True)
        return 128 + int(signum)
    except robustness.USER_ERRORS as exc:
        return _fail(exc)
    except robustness.SweepError as exc:      # lost the scheduler
        print(f"sdrectl: {exc}", file=sys.stderr, flush=True)
        return 1
    print(f"{int(table.ok.sum())} of {len(table)} runs succeeded; results in "
          f"{os.path.abspath(args.out)}")
    return 0


def _kernel_counts():
    """(signatures, cache hits) summed over the numba dispatchers of the
    loaded sdrectl modules: the new signatures that were not cache hits
    were compiled."""
    from numba.core.registry import CPUDispatcher
    signatures = hits = 0
    for name, module in list(sys.modules.items()):
        if module is None or not name.startswith("sdrectl."):
            continue
        for value in list(vars(module).values()):
            if isinstance(value, CPUDispatcher):
                signatures += len(value.signatures)
                hits += sum(value.stats.cache_hits.values())
    return signatures, hits


def _cmd_precompile(args):
    import importlib
    import time
    from . import _linalg
    from ._kernel_cache import PRECOMPILE_GROUPS, mark_warm
    if not _linalg.HAVE_NUMBA:
        from ._optional import install_hint
        print("sdrectl precompile: numba is not installed (the optional "
              "'fast' extra): nothing to compile, the numpy/SLICOT path is "
              f"used; {install_hint('fast')} in the sdrectl checkout "
              "installs it")
        return 0
    if not _linalg.COMPILED_DEFAULT:
        print("sdrectl precompile: SDRECTL_COMPILED=0 turns the compiled "
              "kernels off: nothing to compile")
        return 0
    start = time.perf_counter()
    for label, module_name, entry in PRECOMPILE_GROUPS:
        t0 = time.perf_counter()
        module = importlib.import_module(module_name)
        if module_name == "sdrectl.diagnostics" and not module._use_kernels():
            print(f"{label}: skipped (its kernels need slycot)", flush=True)
            continue
        signatures, hits = _kernel_counts()
        getattr(module, entry)()
        new_signatures, new_hits = _kernel_counts()
        loaded = new_hits - hits
        compiled = max(0, new_signatures - signatures - loaded)
        state = (f"compiled {compiled}, loaded {loaded} from the cache"
                 if compiled else f"loaded {loaded} from the cache")
        print(f"{label}: {state} in {time.perf_counter() - t0:.1f} s",
              flush=True)
    mark_warm()
    print(f"all kernel groups ready in {time.perf_counter() - start:.1f} s; "
          "later runs load them from numba's cache")
    return 0


def _step_hint(args):
    dt, substeps = getattr(args, "dt", None), getattr(args, "substeps", 1)
    if dt is None or dt / substeps <= _PAPER_DT * (1 + 1e-9):
        return ""
    return (f"; the RK4 step --dt / --substeps = {dt / substeps:g} s is "
            f"larger than the paper's {_PAPER_DT:g} s and probably too large "
            "for RK4 on this stiff plant: use a smaller --dt or more "
            "--substeps")


def _error_message(exc, args):
    """The one-line message for an expected failure, or None for a bug."""
    from ._io import DirectoryBusyError
    from ._workers import WorkerError
    from .exceptions import SDREArgumentError, SDREError
    if isinstance(exc, DirectoryBusyError):
        return 2, str(exc)
    if isinstance(exc, SDREArgumentError):
        return 2, str(exc)
    if isinstance(exc, SDREError):
        return 2, (f"the simulation failed: {type(exc).__name__}: {exc}"
                   + _step_hint(args))
    if isinstance(exc, WorkerError):
        return 1, str(exc)
    if isinstance(exc, OSError):
        name = os.fspath(exc.filename) if exc.filename else ""
        if ".sdrectl-staging-" in name:
            return 2, (f"{exc.strerror or exc} while writing the results "
                       f"into {args.out!r}; nothing of this run was "
                       "committed, the directory keeps its previous results")
        return 2, f"{exc.strerror or exc}" + (f": {name!r}" if name else "")
    return None


_raised = None
"""The signal :func:`_on_signal` saw, until :func:`main` returns."""

_settled = False
"""True once :func:`main` has its exit status: a signal is then recorded,
not raised, since nothing is left to stop."""


def _on_signal(signum, frame):
    global _raised
    # The cleanup that follows (ending the workers, discarding temporary
    # files) must not be interrupted by a second signal.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    _raised = signum
    if not _settled:
        raise _Interrupted(signum)


def _install_signal_handlers(previous):
    """Handlers that turn SIGINT and SIGTERM into :class:`_Interrupted`;
    the handlers they replace go into the dict `previous` one by one, so
    that a signal landing in between still finds them recorded."""
    if sys.modules.get("threading") is not None:
        import threading
        if threading.current_thread() is not threading.main_thread():
            return
    for signum in (signal.SIGINT, signal.SIGTERM):
        previous[signum] = signal.getsignal(signum)
        signal.signal(signum, _on_signal)


def _restore_signal_handlers(previous):
    for signum, handler in previous.items():
        if handler is not None:         # None: installed outside Python
            signal.signal(signum, handler)


def _interrupted(signum, cause=None):
    """Report an interrupted run on stderr; its exit status."""
    because = (f" (it surfaced as {type(cause).__name__}: {cause})"
               if cause is not None else "")
    print(f"sdrectl: interrupted by {signal.Signals(signum).name}: the run "
          "was stopped, its workers ended and its unfinished files "
          f"discarded{because}", file=sys.stderr, flush=True)
    return 128 + int(signum)


def _interrupted_too_late(signum):
    """Report a signal that could not stop the command; its exit status."""
    print(f"sdrectl: interrupted by {signal.Signals(signum).name} at a point "
          "where it could not stop the command, which finished",
          file=sys.stderr, flush=True)
    return 128 + int(signum)


def _run_command(handler, args):
    """``handler(args)``; a failed command removes the output directory it
    created, if nothing was written into it."""
    out = getattr(args, "out", None)
    fresh = out is not None and not os.path.lexists(out)
    status = 1
    try:
        status = handler(args)
    finally:
        if out is not None and fresh and status != 0:
            with contextlib.suppress(OSError):      # not empty: kept
                os.rmdir(out)
    return status


def _dispatch(argv):
    """Parse `argv`, run its command; the exit status (see :func:`main`)."""
    args = None
    try:
        from ._workers import log_warnings
        log_warnings()          # a deprecated option warns while parsed
        args = build_parser().parse_args(argv)
        handlers = {"reproduce": _cmd_reproduce, "diagnose": _cmd_diagnose,
                    "compare": _cmd_compare, "precompile": _cmd_precompile,
                    "study": _cmd_study, "robustness": _cmd_robustness}
        status = _run_command(handlers[args.command], args)
    except (_Interrupted, KeyboardInterrupt) as exc:
        return _interrupted(getattr(exc, "signum", signal.SIGINT))
    except Exception as exc:
        if _raised is not None:
            # The handler's exception was swallowed where Python ignores
            # exceptions (a finalizer, a weakref callback) and left the
            # code it interrupted half done: this error is its consequence.
            return _interrupted(_raised, exc)
        known = _error_message(exc, args)
        if known is None:
            raise
        status, message = known
        print(f"sdrectl: error: {message}", file=sys.stderr, flush=True)
        return status
    if _raised is not None:
        # The handler's exception was swallowed (as above), and the
        # signals were then ignored: the command ran to its end.
        return _interrupted_too_late(_raised)
    return status


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Entry point of the ``sdrectl`` console script.

    Parameters
    ----------
    argv : list of str, optional
        Arguments (default ``sys.argv[1:]``).

    Returns
    -------
    int
        Exit status: 0 on success; 2 on bad arguments, an unusable or locked
        output directory, a failed simulation or write (one line on
        stderr); 1 if ``diagnose`` found a step that was not stabilizable or
        a worker died; 130 or 143 after SIGINT or SIGTERM, wherever the
        signal lands before this function returns.
    """
    global _raised, _settled
    _raised, _settled = None, False
    status: Optional[int] = None
    previous: dict[int, Any] = {}
    try:
        try:
            _install_signal_handlers(previous)
            status = _dispatch(argv)
        finally:
            _settled = True
    except _Interrupted as exc:
        # raised while _dispatch reported its outcome, or just after it
        status = (_interrupted(exc.signum) if status is None
                  else _interrupted_too_late(exc.signum))
    finally:
        _restore_signal_handlers(previous)
    if _raised is not None and status != 128 + int(_raised):
        status = _interrupted_too_late(_raised)
    _raised, _settled = None, False
    return status


if __name__ == "__main__":      # pragma: no cover
    sys.exit(main())
