"""Cost of one SDRE controller update on the 2-RRR, piece by piece.

The 1001 states of the paper's nominal 10 s run (``sdrectl.paper.loop.
simulate('nominal')``) are replayed in order, with the controller's model
(``make_model('nominal')``), the paper's weights and the tracked-output map
``H``.  At every state each contender runs once, in an order that rotates
from state to state, so that machine load affects them alike; the table
gives CPU-time medians (``time.thread_time_ns``) and ratios to the naive
update, ``ct.lqr(A(x), B(x), H'QH, R)`` with the Python SDC.

Contenders:

* SDC: ``sdc_matrices`` on the Python path and compiled (numba);
* Riccati: ``ct.lqr`` alone, raw SLICOT ``sb02md`` and ``sb02od``,
  ``scipy.linalg.solve_continuous_are``, ``care`` cold (validating the
  weights, and ``validated=True``) and ``WarmRiccati.solve`` (warm-started
  Newton--Kleinman from the previous state, verified);
* the tracker's reference gain ``G`` of Eqs. (51)-(52) (one linear solve);
* the pointwise diagnostics at their default level;
* updates: naive; "fast" = compiled SDC + ``WarmRiccati`` + gain ``G``;
  "fast + diagnostics" adds the default-level diagnostics.

It then reports the accuracy of the fast update against the verified cold
solve (``care``, SLICOT) over the whole replay: the largest relative error
of ``P`` and of ``u = -K x + G z``, and how many warm solves fell back.

Run:  python benchmarks/bench_update.py [--passes 2]

Needs numba for the compiled rows.  Nothing here asserts on timings.
"""

import argparse
import os
import statistics
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np                                          # noqa: E402
import scipy.linalg                                         # noqa: E402
import slycot                                               # noqa: E402
import control as ct                                        # noqa: E402

from sdrectl.diagnostics import pointwise_diagnostics       # noqa: E402
from sdrectl.paper import cases, loop                       # noqa: E402
from sdrectl.riccati import WarmRiccati, care               # noqa: E402


def replay():
    """States, references, models (Python and compiled), weights, H."""
    run = loop.simulate("nominal")
    fast_model = loop.make_model("nominal", compiled=True)
    slow_model = loop.make_model("nominal", compiled=False)
    Q, R = cases.weights("nominal")
    H, _, _ = loop.tracked_output(None, slow_model)
    return run.x.T.copy(), run.z.T.copy(), slow_model, fast_model, Q, R, H


def reference_gain(A, B, R, K, H, Q):
    """``G`` of Eqs. (51)-(52): ``u = -K x + G z``."""
    s = -np.linalg.solve((A - B @ K).T, H.T @ Q)
    return np.linalg.solve(R, B.T @ s)


def contenders(slow, fast, Q, R, H):
    """Name -> callable(x); each returns something so nothing is skipped."""
    p_slow, p_fast = slow.params, fast.params
    Hx = H if not callable(H) else None
    assert Hx is not None, "the nominal case tracks in joint space"
    Qx = Hx.T @ Q @ Hx
    frozen = {}                         # the state's (A, B), set per state
    warm = WarmRiccati()
    warm_full = WarmRiccati()

    def sb02md(A, B):
        G = B @ np.linalg.solve(R, B.T)
        return slycot.sb02md(A.shape[0], A.copy(), G, Qx.copy(), "C")[0]

    def sb02od(A, B):
        try:
            return slycot.sb02od(12, 3, A, B, Qx, R, "C")[0]
        except slycot.exceptions.SlycotArithmeticError:
            frozen["sb02od_failures"] = frozen.get("sb02od_failures", 0) + 1
            return None

    def fast_update(x):
        A, B, _ = fast.sdc_matrices(x, p_fast)
        sol = warm.solve(A, B, Qx, R, validated=True)
        return sol, reference_gain(A, B, R, sol.K, Hx, Q)

    def fast_update_diagnostics(x):
        A, B, _ = fast.sdc_matrices(x, p_fast)
        sol = warm_full.solve(A, B, Qx, R, validated=True)
        G = reference_gain(A, B, R, sol.K, Hx, Q)
        diag = pointwise_diagnostics(A, B, Qx, R=R, X=sol.X,
                                     cl_eigs=sol.eigenvalues,
                                     residual=sol.residual)
        return sol, G, diag

    def naive(x):
        A, B, _ = slow.sdc_matrices(x, p_slow)
        return ct.lqr(A, B, Qx, R)

    A_ = lambda: frozen["A"]            # noqa: E731
    B_ = lambda: frozen["B"]            # noqa: E731
    pieces = {
        "SDC A(x), B(x), Python path":
            lambda x: slow.sdc_matrices(x, p_slow),
        "SDC A(x), B(x), compiled (numba)":
            lambda x: fast.sdc_matrices(x, p_fast),
        "ct.lqr(A, B, Qx, R) alone": lambda x: ct.lqr(A_(), B_(), Qx, R),
        "raw slycot sb02md": lambda x: sb02md(A_(), B_()),
        "raw slycot sb02od (failures counted)": lambda x: sb02od(A_(), B_()),
        "scipy solve_continuous_are":
            lambda x: scipy.linalg.solve_continuous_are(A_(), B_(), Qx, R),
        "care, cold (validates Q, R)": lambda x: care(A_(), B_(), Qx, R),
        "care, cold, validated=True":
            lambda x: care(A_(), B_(), Qx, R, validated=True),
        "WarmRiccati.solve (verified)":
            lambda x: frozen["warm"].solve(A_(), B_(), Qx, R,
                                           validated=True),
        "reference gain G (Eqs. 51-52)":
            lambda x: reference_gain(A_(), B_(), R, frozen["K"], Hx, Q),
        "pointwise diagnostics (default level)":
            lambda x: pointwise_diagnostics(
                A_(), B_(), Qx, R=R, X=frozen["X"],
                cl_eigs=frozen["eigs"], residual=frozen["res"]),
    }
    updates = {
        "naive update: Python SDC + ct.lqr": naive,
        "fast update: compiled SDC + WarmRiccati + G": fast_update,
        "fast update + default diagnostics": fast_update_diagnostics,
    }
    return pieces, updates, frozen, (warm, warm_full), Qx


def measure(states, slow, pieces, updates, frozen, solvers, passes):
    names = list(pieces) + list(updates)
    samples = {name: [] for name in names}
    functions = dict(pieces, **updates)
    p = slow.params
    for _ in range(passes):
        for solver in solvers:
            solver.reset()
        frozen["warm"] = WarmRiccati()
        for i, x in enumerate(states):
            A, B, _ = slow.sdc_matrices(x, p)
            frozen["A"], frozen["B"] = A, B
            sol = care(A, B, frozen["Qx"], frozen["R"])
            frozen.update(K=sol.K, X=sol.X, eigs=sol.eigenvalues,
                          res=sol.residual)
            shift = i % len(names)
            for name in names[shift:] + names[:shift]:
                start = time.thread_time_ns()
                functions[name](x)
                samples[name].append(time.thread_time_ns() - start)
    return {name: statistics.median(v) / 1e3 for name, v in samples.items()}


def accuracy(states, refs, slow, fast, Q, R, H, Qx):
    """Largest relative errors of P and u of the fast update vs cold care."""
    warm = WarmRiccati()
    worst_P = worst_u = 0.0
    for x, z in zip(states, refs):
        A, B, _ = slow.sdc_matrices(x, slow.params)
        cold = care(A, B, Qx, R)
        u_cold = -cold.K @ x + reference_gain(A, B, R, cold.K, H, Q) @ z
        Af, Bf, _ = fast.sdc_matrices(x, fast.params)
        sol = warm.solve(Af, Bf, Qx, R, validated=True)
        u = -sol.K @ x + reference_gain(Af, Bf, R, sol.K, H, Q) @ z
        worst_P = max(worst_P, np.linalg.norm(sol.X - cold.X)
                      / np.linalg.norm(cold.X))
        worst_u = max(worst_u, np.linalg.norm(u - u_cold)
                      / max(np.linalg.norm(u_cold), 1e-300))
    return worst_P, worst_u, warm


def history_effect(states, fast, Qx, R):
    """Same state solved after two different histories: relative gap."""
    worst = 0.0
    for i in range(2, len(states), 50):
        a, b = WarmRiccati(), WarmRiccati()
        for j in (i - 1, i):
            A, B, _ = fast.sdc_matrices(states[j], fast.params)
            sol_a = a.solve(A, B, Qx, R, validated=True)
        for j in (i - 2, i):
            A, B, _ = fast.sdc_matrices(states[j], fast.params)
            sol_b = b.solve(A, B, Qx, R, validated=True)
        worst = max(worst, np.linalg.norm(sol_a.X - sol_b.X)
                    / np.linalg.norm(sol_a.X))
    return worst


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--passes", type=int, default=2,
                        help="passes over the 1001 replayed states")
    args = parser.parse_args()
    states, refs, slow, fast, Q, R, H = replay()
    pieces, updates, frozen, solvers, Qx = contenders(slow, fast, Q, R, H)
    frozen.update(Qx=Qx, R=R)
    fast.sdc_matrices(states[0], fast.params)        # compile / load cache
    medians = measure(states, slow, pieces, updates, frozen, solvers,
                      args.passes)
    naive = medians["naive update: Python SDC + ct.lqr"]
    print(f"2-RRR controller update, {len(states)} replayed states x "
          f"{args.passes} passes; CPU-time medians, "
          f"OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS')}")
    print(f"{'piece / update':48s} {'µs':>8s} {'naive / this':>13s}")
    for name, value in medians.items():
        if name in updates and name == next(iter(updates)):
            print("-" * 71)
        print(f"{name:48s} {value:8.1f} {naive / value:13.2f}")
    worst_P, worst_u, warm = accuracy(states, refs, slow, fast, Q, R, H, Qx)
    print(f"\nfast update vs verified cold care over the replay: "
          f"max rel. error of P {worst_P:.2e}, of u {worst_u:.2e}")
    print(f"raw sb02od raised on {frozen.get('sb02od_failures', 0)} of "
          f"{len(states) * args.passes} calls")
    print(f"WarmRiccati: {warm.calls} solves, methods {warm.methods}, "
          f"{warm.fallbacks} fallbacks")
    print(f"warm start, same state after two histories: max rel. gap of P "
          f"{history_effect(states, fast, Qx, R):.2e}")


if __name__ == "__main__":
    main()
