"""Cost of the pointwise diagnostics per SDRE step, 12-state 2-RRR robot.

Run ``python benchmarks/bench_diagnostics.py [--repeats N] [--every K]``.

The 1001 states of the paper's nominal run (``sdrectl.paper.loop.simulate``)
are replayed: at each, ``A(x), B(x)`` come from the controller's model, the
weight is ``W = H'QH`` of the default reading and the Riccati solution from
:func:`sdrectl.care`, passed to :func:`pointwise_diagnostics` as the
controller passes it (``X``, closed-loop eigenvalues, residual).  Contenders:

* ``lean``: ``level='lean'`` (the default);
* ``full``: ``level='full'``;
* ``baseline``: ``pointwise_diagnostics`` as it was at the git revision
  ``--baseline-rev`` (before the levels and the balancing), loaded from git
  into this process; skipped if git or the revision is not available.

Each repeat calls every contender once per state, in an order that rotates
between states, and times the call in CPU time (``time.thread_time_ns``);
the table gives the medians and their ratios to the baseline (or to
``full``).  Nothing here asserts on timings.
"""

import argparse
import os
import subprocess
import time
import types

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

import sdrectl  # noqa: E402
from sdrectl import care  # noqa: E402
from sdrectl.diagnostics import pointwise_diagnostics  # noqa: E402
from sdrectl.paper import cases, loop  # noqa: E402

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


def contenders(baseline):
    def call(function, **options):
        return lambda A, B, W, sol: function(
            A, B, W, X=sol.X, cl_eigs=sol.eigenvalues,
            residual=sol.residual, **options)
    out = {"lean": call(pointwise_diagnostics, level="lean"),
           "full": call(pointwise_diagnostics, level="full")}
    if baseline is not None:
        out["baseline"] = call(baseline)
    return out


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
    args = parser.parse_args()
    problems = replayed_problems(args.every)
    functions = contenders(baseline_function(args.baseline_rev))
    medians = measure(problems, functions, args.repeats)
    reference = "baseline" if "baseline" in medians else "full"
    print(f"pointwise_diagnostics on the 12-state 2-RRR, {len(problems)} "
          f"replayed states x {args.repeats} repeats, sdrectl "
          f"{sdrectl.__version__}, CPU-time medians")
    print(f"{'contender':<12}{'µs/call':>10}{'vs ' + reference:>14}")
    for name, value in medians.items():
        print(f"{name:<12}{value:>10.0f}{value / medians[reference]:>14.2f}")
    lean = pointwise_diagnostics(*problems[0][:3], level="lean")
    full = pointwise_diagnostics(*problems[0][:3], level="full")
    print(f"(first state: lean and full agree on ok={lean.ok}, "
          f"stabilizable={lean.stabilizable == full.stabilizable}, margins "
          f"{lean.stabilizability_margin:.3g} / "
          f"{full.stabilizability_margin:.3g})")


if __name__ == "__main__":
    main()
