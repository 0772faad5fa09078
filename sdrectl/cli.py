"""Command-line interface: ``sdrectl reproduce``, ``sdrectl diagnose``, ``sdrectl study``.

Examples
--------
::

    sdrectl reproduce                       # both cases -> ./reproduction
    sdrectl reproduce --case nominal --out results --method adaptive
    sdrectl diagnose --case model-error --t-final 2 --every 0.1
    sdrectl study --out study               # the interpretation study

Every command takes ``--help``.  Bad arguments and unwritable output
directories end with exit status 2 and a one-line message on stderr.
"""

import argparse
import math
import os
import sys

__all__ = ["main", "build_parser"]

_CASE_CHOICES = ("nominal", "model-error", "all")


def _positive_float(text):
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected a positive number, got {text!r}") from None
    if not math.isfinite(value) or value <= 0:
        raise argparse.ArgumentTypeError(
            f"expected a positive number, got {text!r}")
    return value


def _positive_int(text):
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected a positive integer, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(
            f"expected a positive integer, got {text!r}")
    return value


def _readings():
    from .paper.cases import READINGS
    return sorted(READINGS)


def _add_common(p, default_t_final):
    from .paper.cases import DEFAULT_READING
    p.add_argument("--case", default="all", choices=_CASE_CHOICES,
                   help="which case of the paper (default: all)")
    p.add_argument("--method", default="rk4", choices=("rk4", "adaptive"),
                   help="rk4: the paper's RK4 with the torque held over "
                        "each 0.01 s sample (default); adaptive: "
                        "continuous-time loop with solve_ivp (cross-check)")
    p.add_argument("--reading", default=DEFAULT_READING, choices=_readings(),
                   help="interpretation of the tracked output and units "
                        f"(default: {DEFAULT_READING})")
    p.add_argument("--t-final", type=_positive_float, default=default_t_final,
                   metavar="SECONDS",
                   help=f"simulated horizon (default: {default_t_final:g})")
    p.add_argument("--dt", type=_positive_float, default=0.01,
                   metavar="SECONDS", help="sample time (default: 0.01)")
    p.add_argument("--substeps", type=_positive_int, default=1,
                   help="RK4 steps per sample (default: 1)")


def build_parser():
    """The argparse parser of the ``sdrectl`` command."""
    parser = argparse.ArgumentParser(
        prog="sdrectl",
        description="SDRE control of an elastic-joint 2-RRR parallel robot: "
                    "reproduce the paper's Section 4.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True

    rep = sub.add_parser(
        "reproduce", help="simulate the paper's cases and write "
                          "metrics.json, comparison.md and figures",
        description="Simulate the paper's cases (run + companion run from "
                    "the reference start, for the settling window) and write "
                    "metrics.json, comparison.md and the PNG figures of "
                    "Figs. 2-11 into --out.")
    _add_common(rep, 10.0)
    rep.add_argument("--out", default="reproduction", metavar="DIR",
                     help="output directory (created; default: "
                          "./reproduction)")
    rep.add_argument("--jobs", type=_positive_int, default=2,
                     help="worker processes (default: 2)")
    rep.add_argument("--no-figures", action="store_true",
                     help="skip the PNG figures")
    rep.add_argument("--quiet", action="store_true",
                     help="no progress lines on stderr")

    diag = sub.add_parser(
        "diagnose", help="run the loop and print the pointwise diagnostics",
        description="Run the closed loop and print, along it, the sound "
                    "controllability test (staircase dimension, PBH "
                    "margin), the naive Krylov rank, the stabilizability "
                    "margin and the Riccati residual.")
    _add_common(diag, 10.0)
    diag.set_defaults(case="nominal")
    diag.add_argument("--every", type=_positive_float, default=0.5,
                      metavar="SECONDS",
                      help="print one row per this much simulated time "
                           "(default: 0.5)")

    st = sub.add_parser(
        "study", help="run the interpretation study (all readings)",
        description="Run every reading of the paper's open choices for both "
                    "cases and tabulate the metrics against the paper.")
    st.add_argument("--out", default="study", metavar="DIR",
                    help="output directory (default: ./study)")
    st.add_argument("--t-final", type=_positive_float, default=10.0,
                    metavar="SECONDS")
    st.add_argument("--jobs", type=_positive_int, default=2)
    st.add_argument("--doc", metavar="FILE", default=None,
                    help="also write the reproduction document (e.g. "
                         "docs/reproduction.md)")
    st.add_argument("--from-json", metavar="FILE", default=None,
                    help="do not simulate: rewrite the tables (and --doc) "
                         "from a study.json of an earlier run")
    st.add_argument("--quiet", action="store_true")
    return parser


def _fail(message):
    print(f"sdrectl: error: {message}", file=sys.stderr)
    return 2


def _writable_dir(path):
    """Create `path` if needed; return an error message or None."""
    if os.path.exists(path) and not os.path.isdir(path):
        return f"output path {path!r} exists and is not a directory"
    try:
        os.makedirs(path, exist_ok=True)
    except OSError as exc:
        return f"cannot create output directory {path!r}: {exc.strerror}"
    if not os.path.isdir(path):
        return f"output path {path!r} is not a directory"
    probe = os.path.join(path, ".sdrectl-write-test")
    try:
        with open(probe, "w") as fh:
            fh.write("")
        os.remove(probe)
    except OSError as exc:
        return f"output directory {path!r} is not writable: {exc.strerror}"
    return None


def _cases(choice):
    from .paper.cases import CASES
    return list(CASES) if choice == "all" else [choice]


def _check_horizon(args):
    steps = args.t_final / args.dt
    if abs(steps - round(steps)) > 1e-6 * max(1.0, steps):
        return (f"--t-final ({args.t_final:g} s) must be a multiple of --dt "
                f"({args.dt:g} s)")
    return None


def _cmd_reproduce(args):
    from .paper.run import reproduce
    problem = _check_horizon(args) or _writable_dir(args.out)
    if problem:
        return _fail(problem)
    document = reproduce(
        _cases(args.case), args.out, reading=args.reading,
        method=args.method, t_final=args.t_final, dt=args.dt,
        substeps=args.substeps, progress=not args.quiet, jobs=args.jobs,
        figures=not args.no_figures)
    for name, entry in document["cases"].items():
        c = entry["closeness"]
        st = entry["metrics"]["stabilizability"]
        print(f"{name}: worst factor vs paper {c['worst_factor']:.3g}, "
              f"median {c['median_factor']:.3g}; stabilizable at every step: "
              f"{st.get('held_at_every_step')} "
              f"({st['riccati_solves']} Riccati solves)")
    print(f"results in {os.path.abspath(args.out)}")
    return 0


def _cmd_diagnose(args):
    import numpy as np
    from .paper.loop import simulate
    problem = _check_horizon(args)
    if problem:
        return _fail(problem)
    status = 0
    for case in _cases(args.case):
        run = simulate(case, args.reading, method=args.method,
                       t_final=args.t_final, dt=args.dt,
                       substeps=args.substeps, on_failure="warn")
        log = run.log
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
    problem = _writable_dir(args.out)
    if not problem and args.from_json and not os.path.isfile(args.from_json):
        problem = f"--from-json: no such file {args.from_json!r}"
    if not problem and args.doc:
        problem = _writable_dir(os.path.dirname(os.path.abspath(args.doc)))
    if problem:
        return _fail(problem)
    if args.from_json:
        study = load_study(args.from_json)
    else:
        study = run_study(t_final=args.t_final, jobs=args.jobs,
                          progress=not args.quiet)
    paths = write_study(study, args.out, doc=args.doc)
    for p in paths:
        print(p)
    return 0


def main(argv=None):
    """Entry point of the ``sdrectl`` console script.

    Parameters
    ----------
    argv : list of str, optional
        Arguments (default ``sys.argv[1:]``).

    Returns
    -------
    int
        Exit status: 0 on success, 2 on bad arguments or an unusable output
        directory, 1 if ``diagnose`` found a step that was not stabilizable.
    """
    parser = build_parser()
    args = parser.parse_args(argv)
    handlers = {"reproduce": _cmd_reproduce, "diagnose": _cmd_diagnose,
                "study": _cmd_study}
    return handlers[args.command](args)


if __name__ == "__main__":      # pragma: no cover
    sys.exit(main())
