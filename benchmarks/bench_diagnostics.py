"""Cost of the pointwise diagnostics per SDRE step, 12-state 2-RRR robot.

Run ``python benchmarks/bench_diagnostics.py [--repeats N] [--every K]``.

The 1001 states of the paper's nominal run (``sdrectl.paper.loop.simulate``)
are replayed: at each, ``A(x), B(x)`` come from the controller's model, the
weight is ``W = H'QH`` of the default reading and the Riccati solution from
:func:`sdrectl.care`, passed to :func:`pointwise_diagnostics` as the
controller passes it (``X``, closed-loop eigenvalues, residual).  Contenders:

* ``lean``, ``full``: ``level='lean'`` (the default) and ``level='full'``
  on the compiled path (``sdrectl.diagnostics.COMPILED``, numba), and
  ``lean-ref``, ``full-ref`` on the numpy/SLICOT reference path;
* ``baseline``: ``pointwise_diagnostics`` as it was at the git revision
  ``--baseline-rev`` (before the levels and the balancing), loaded from git
  into this process; skipped if git or the revision is not available;
* ``lean@REV``, ``full@REV`` with ``--compare-rev REV``: the compiled path
  of an earlier revision (its ``diagnostics.py`` and
  ``_numba_diagnostics.py``, loaded from git into this process; its kernels
  compile into a temporary directory on the first run).

Each repeat calls every contender once per state, in an order that rotates
between states, and times the call in CPU time (``time.thread_time_ns``);
the table gives the medians and their ratios to the baseline (or to
``full``), and each compiled level against its reference.  A second table
times the pieces (eigenvalues by ``dgeev`` and by the plain-loop port
the kernels use, staircase, the PBH pair, one real and one
complex shifted singular value, the Krylov rank; the pair kernel of the
figures, which shifts the pair itself in its workspace, against ``gesdd``
of the shifted matrix), reference and compiled alternating, and a third
the public functions (``stabilizability``, ``detectability``,
``pbh_margins``, ``pbh_observability_margins``) per
replayed state, reference and compiled interleaved.  Nothing here asserts
on timings.
"""

import argparse
import importlib.util
import os
import subprocess
import sys
import tempfile
import time
import types

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

import sdrectl  # noqa: E402
from sdrectl import care  # noqa: E402
from sdrectl import diagnostics  # noqa: E402
from sdrectl.diagnostics import pointwise_diagnostics  # noqa: E402
from sdrectl.paper import cases, loop  # noqa: E402

COMPILED = diagnostics.COMPILED and diagnostics.HAVE_NUMBA
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def replayed_problems(every):
    """``(A, B, W, sol)`` at every `every`-th state of the nominal run."""
    run = loop.simulate("nominal", diagnostics=False)
    model = loop.make_model("nominal")
    H, _, _ = loop.tracked_output(None, model)
    Q, R = cases.weights("nominal")
    W = H.T @ Q @ H
    problems = []
    for x in run.x.T[::every]:
        A, B, _ = model.sdc(x)
        problems.append((A, B, W, care(A, B, W, R)))
    return problems


def baseline_function(revision):
    """``pointwise_diagnostics`` of sdrectl at `revision`, or None."""
    try:
        source = subprocess.run(
            ["git", "show", f"{revision}:sdrectl/diagnostics.py"], cwd=ROOT,
            check=True, capture_output=True, text=True).stdout
    except (OSError, subprocess.CalledProcessError):
        return None
    module = types.ModuleType("sdrectl._diagnostics_baseline")
    module.__package__ = "sdrectl"       # its relative imports use ours
    try:
        exec(compile(source, f"{revision}:sdrectl/diagnostics.py", "exec"),
             module.__dict__)
    except ImportError:
        return None
    return module.pointwise_diagnostics


def revision_function(revision):
    """The compiled ``pointwise_diagnostics`` of sdrectl at `revision`, or
    None (no git, no such revision, no compiled path there)."""
    sources = {}
    for name in ("diagnostics", "_numba_diagnostics"):
        try:
            sources[name] = subprocess.run(
                ["git", "show", f"{revision}:sdrectl/{name}.py"], cwd=ROOT,
                check=True, capture_output=True, text=True).stdout
        except (OSError, subprocess.CalledProcessError):
            return None
    # the kernels need a file of their own for numba's cache
    folder = os.path.join(tempfile.gettempdir(),
                          f"sdrectl_bench_{revision}_{os.getuid()}")
    os.makedirs(folder, exist_ok=True)
    path = os.path.join(folder, "kernels_at_revision.py")
    text = sources["_numba_diagnostics"].replace("from ._", "from sdrectl._")
    if not os.path.exists(path) or open(path).read() != text:
        with open(path, "w") as file:
            file.write(text)
    spec = importlib.util.spec_from_file_location(
        f"sdrectl_kernels_at_{revision}", path)
    kernels = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = kernels     # numba's cache imports it by name
    spec.loader.exec_module(kernels)
    module = types.ModuleType(f"sdrectl._diagnostics_at_{revision}")
    module.__package__ = "sdrectl"
    exec(compile(sources["diagnostics"], f"{revision}:sdrectl/diagnostics.py",
                 "exec"), module.__dict__)
    module._KERNELS = kernels
    module.COMPILED = True
    return module.pointwise_diagnostics


def contenders(baseline, previous=None, revision=None):
    def call(function, compiled=None, **options):
        def run(A, B, W, sol):
            if compiled is not None:
                diagnostics.COMPILED = compiled
            try:
                return function(A, B, W, X=sol.X, cl_eigs=sol.eigenvalues,
                                residual=sol.residual, **options)
            finally:
                diagnostics.COMPILED = COMPILED
        return run
    out = {"lean-ref": call(pointwise_diagnostics, False, level="lean"),
           "full-ref": call(pointwise_diagnostics, False, level="full")}
    if COMPILED:
        out["lean"] = call(pointwise_diagnostics, True, level="lean")
        out["full"] = call(pointwise_diagnostics, True, level="full")
    if previous is not None:
        out[f"lean@{revision}"] = call(previous, level="lean")
        out[f"full@{revision}"] = call(previous, level="full")
    if baseline is not None:
        out["baseline"] = call(baseline)
    return out


def public_functions(C):
    """``{name: callable(A, B)}`` of the public PBH functions."""
    return {
        "stabilizability": lambda A, B: diagnostics.stabilizability(A, B),
        "detectability": lambda A, B: diagnostics.detectability(A, C),
        "pbh_margins": lambda A, B: diagnostics.pbh_margins(A, B),
        "pbh_observability_margins":
            lambda A, B: diagnostics.pbh_observability_margins(A, C),
    }


def measure_public(problems, repeats):
    """``{name: (reference µs, compiled µs)}``, interleaved per state."""
    C, _ = diagnostics._state_weight_factor(problems[0][0], problems[0][2])
    table = {}
    for name, function in public_functions(C).items():
        samples = ([], [])
        function(*problems[0][:2])
        for repeat in range(repeats):
            for index, (A, B, _, _) in enumerate(problems):
                order = (0, 1) if (repeat + index) % 2 == 0 else (1, 0)
                for which in order:
                    diagnostics.COMPILED = bool(which)
                    start = time.thread_time_ns()
                    function(A, B)
                    samples[which].append(time.thread_time_ns() - start)
        diagnostics.COMPILED = COMPILED
        table[name] = tuple(float(np.median(v)) / 1e3 for v in samples)
    return table


def pieces(problem):
    """``{piece: (reference, compiled)}`` callables on one replayed state."""
    from sdrectl import _numba_diagnostics as nd
    A, B, W, _ = problem
    eigs = np.linalg.eigvals(A)
    AB = diagnostics._pbh_pair(A, B, True)
    lam = eigs[np.argmax(eigs.real)]
    lam = lam if lam.imag else eigs[np.argmax(np.abs(eigs.imag))]
    real = eigs[np.abs(eigs.imag) == 0][0].real
    shift = np.eye(*AB.shape)
    Mc, Mr = AB - lam * shift, AB - real * shift
    work = nd._pair_workspace(*AB.shape)
    tol = A.shape[0] ** 2 * np.finfo(float).eps
    return {
        "eigvals(A), dgeev": (lambda: np.linalg.eigvals(A),
                              lambda: nd.eigvals(A)),
        "eigvals(A), port": (lambda: np.linalg.eigvals(A),
                             lambda: nd.eigenvalues(A)),
        "staircase": (lambda: diagnostics.controllability_staircase(A, B),
                      lambda: nd.staircase(A, B, tol)),
        "PBH pair (balanced)": (lambda: diagnostics._pbh_pair(A, B, True),
                                lambda: nd.pbh_pair(A, B, True)),
        "||[A, B]||_2": (lambda: diagnostics._singular_values(AB)[0],
                         lambda: nd.sigma_max(AB)),
        "sigma_min real shift": (
            lambda: diagnostics._singular_values(Mr)[-1],
            lambda: nd.sigma_min(Mr)),
        "sigma_min complex shift": (
            lambda: diagnostics._singular_values(Mc)[-1],
            lambda: nd.sigma_min(Mc)),
        "  same, pair kernel: norm": (
            lambda: diagnostics._singular_values(AB)[0],
            lambda: nd._pair_sigma(AB, 0.0, 0.0, True, work)),
        "  real shift": (
            lambda: diagnostics._singular_values(AB - real * shift)[-1],
            lambda: nd._pair_sigma(AB, real, 0.0, False, work)),
        "  complex shift": (
            lambda: diagnostics._singular_values(AB - lam * shift)[-1],
            lambda: nd._pair_sigma(AB, lam.real, lam.imag, False, work)),
        "naive Krylov rank": (
            lambda: diagnostics.naive_controllability_rank(A, B),
            lambda: nd.naive_rank(A, B)),
    }


def measure_pieces(problem, repeats):
    table = {}
    for name, (reference, compiled) in pieces(problem).items():
        compiled()
        samples = ([], [])
        for i in range(repeats):
            order = (0, 1) if i % 2 == 0 else (1, 0)
            for which in order:
                function = (reference, compiled)[which]
                start = time.thread_time_ns()
                function()
                samples[which].append(time.thread_time_ns() - start)
        table[name] = tuple(float(np.median(v)) / 1e3 for v in samples)
    return table


def measure(problems, functions, repeats):
    """Median CPU µs per call of every function, interleaved."""
    names = list(functions)
    samples = {name: [] for name in names}
    for repeat in range(repeats):
        for index, problem in enumerate(problems):
            shift = (repeat + index) % len(names)
            for name in names[shift:] + names[:shift]:
                start = time.thread_time_ns()
                functions[name](*problem)
                samples[name].append(time.thread_time_ns() - start)
    return {name: float(np.median(v)) / 1e3 for name, v in samples.items()}


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--every", type=int, default=1,
                        help="use every k-th of the 1001 states (default 1)")
    parser.add_argument("--baseline-rev", default="0db7bea",
                        help="git revision of the baseline (default 0db7bea)")
    parser.add_argument("--compare-rev", default=None,
                        help="also time the compiled path of this revision")
    args = parser.parse_args()
    problems = replayed_problems(args.every)
    previous = (revision_function(args.compare_rev)
                if args.compare_rev and COMPILED else None)
    functions = contenders(baseline_function(args.baseline_rev), previous,
                           args.compare_rev)
    for function in functions.values():         # compile or load the cache
        function(*problems[0])
    medians = measure(problems, functions, args.repeats)
    reference = "baseline" if "baseline" in medians else "full"
    print(f"pointwise_diagnostics on the 12-state 2-RRR, {len(problems)} "
          f"replayed states x {args.repeats} repeats, sdrectl "
          f"{sdrectl.__version__}, CPU-time medians")
    print(f"{'contender':<16}{'µs/call':>10}{'vs ' + reference:>14}"
          f"{'ref / this':>12}{'@rev / this':>13}")
    for name, value in medians.items():
        own = medians.get(name + "-ref")
        speedup = f"{own / value:>12.2f}" if own else f"{'':>12}"
        old = medians.get(f"{name}@{args.compare_rev}")
        versus = f"{old / value:>13.2f}" if old else f"{'':>13}"
        print(f"{name:<16}{value:>10.0f}{value / medians[reference]:>14.2f}"
              f"{speedup}{versus}")
    if COMPILED:
        table = measure_pieces(problems[len(problems) // 2], 400)
        print(f"\npieces at state {len(problems) // 2} (µs, medians of 400 "
              f"alternating calls)")
        print(f"{'piece':<26}{'reference':>10}{'compiled':>10}{'ratio':>8}")
        for name, (ref, fast) in table.items():
            print(f"{name:<26}{ref:>10.1f}{fast:>10.1f}{ref / fast:>8.1f}")
        table = measure_public(problems, args.repeats)
        print(f"\npublic functions, {len(problems)} states x {args.repeats} "
              f"repeats (µs, medians, interleaved)")
        print(f"{'function':<26}{'reference':>10}{'compiled':>10}{'ratio':>8}")
        for name, (ref, fast) in table.items():
            print(f"{name:<26}{ref:>10.1f}{fast:>10.1f}{ref / fast:>8.1f}")
    lean = pointwise_diagnostics(*problems[0][:3], level="lean")
    full = pointwise_diagnostics(*problems[0][:3], level="full")
    print(f"(first state: lean and full agree on ok={lean.ok}, "
          f"stabilizable={lean.stabilizable == full.stabilizable}, margins "
          f"{lean.stabilizability_margin:.3g} / "
          f"{full.stabilizability_margin:.3g})")


if __name__ == "__main__":
    main()
