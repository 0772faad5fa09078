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
* updates: naive; "old fast" = compiled SDC + the warm Newton of the
  previous release (``care`` warm-started from the last ``X``, two or
  three Schur forms per solve) + ``G`` with numpy; "new fast" = compiled
  SDC + ``WarmRiccati`` through the controllers' lean entry (chord steps
  on the previous Schur form, ``G`` in the same compiled call) + ``u``;
  "+ diagnostics" adds the default-level diagnostics; "floor" is the
  compiled work of that update alone (the SDC, the warm step's kernel and
  the diagnostics kernel called directly, without the Python layer that
  verifies, falls back, records and logs): no update with these
  algorithms can cost less;
* the tracker block itself as the closed loop calls it: one control step
  of the paper's loop (joined by ``sdrectl.interconnect``) is one output
  evaluation (``ct.interconnect`` makes six, all but one answered from the
  block's cache), with the cold SLICOT solve (``warm_start=False``) and
  warm.

It then reports the accuracy of the old and new fast updates against the
verified cold solve (``care``, SLICOT) over the whole replay: the largest
relative error of ``P`` and of ``u = -K x + G z``, the histogram of the
Newton/chord iterations per solve, and how many warm solves fell back.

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

from sdrectl import diagnostics, riccati, sdre_tracker      # noqa: E402
from sdrectl.diagnostics import pointwise_diagnostics       # noqa: E402
from sdrectl.paper import cases, loop                       # noqa: E402
from sdrectl.riccati import WarmRiccati, care               # noqa: E402

EVALS_PER_STEP = 1
"""Output evaluations of the tracker per control step in the paper's loop
(``sdrectl.interconnect``; ``ct.interconnect`` makes six)."""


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


class OldWarm:
    """The warm solver of the previous release: ``care`` warm-started from
    the previous ``X`` (Newton--Kleinman, a fresh Schur form per Newton
    step and one to verify), polished to 1e-12 as ``WarmRiccati`` was."""

    def __init__(self):
        self.X = None
        self.iterations = {}

    def reset(self):
        self.__init__()

    def solve(self, A, B, Q, R):
        sol = riccati._solve(A, B, Q, R, None, "auto", self.X, 1e-8, False,
                             True, 1e-12)
        self.X = sol.X
        if sol.method == "newton":
            self.iterations[sol.iterations] = \
                self.iterations.get(sol.iterations, 0) + 1
        return sol


def contenders(slow, fast, Q, R, H, refs):
    """Name -> callable(i, x); each returns something so nothing is
    skipped."""
    p_slow, p_fast = slow.params, fast.params
    Hx = H if not callable(H) else None
    assert Hx is not None, "the nominal case tracks in joint space"
    Qx, R = riccati.validate_weights(Hx.T @ Q @ Hx, R, Hx.shape[1],
                                     R.shape[0])
    HtQ = np.ascontiguousarray(Hx.T @ Q)
    frozen = {}                         # the state's (A, B), set per state
    old = OldWarm()
    old_full = OldWarm()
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

    def old_update(i, x):
        A, B, _ = fast.sdc_matrices(x, p_fast)
        sol = old.solve(A, B, Qx, R)
        G = reference_gain(A, B, R, sol.K, Hx, Q)
        return sol, -sol.K @ x + G @ refs[i]

    def new_update(i, x):
        A, B, _ = fast.sdc_matrices(x, p_fast)
        sol, G = warm._solve_lean(A, B, Qx, R, HtQ)
        if G is None:                   # the first (cold) solve
            G = reference_gain(A, B, R, sol.K, Hx, Q)
        return sol, -sol.K @ x + G @ refs[i]

    def with_diagnostics(solver, lean):
        def update(i, x):
            A, B, _ = fast.sdc_matrices(x, p_fast)
            if lean:
                sol, G = solver._solve_lean(A, B, Qx, R, HtQ)
            else:
                sol, G = solver.solve(A, B, Qx, R), None
            if G is None:
                G = reference_gain(A, B, R, sol.K, Hx, Q)
            diag = pointwise_diagnostics(A, B, Qx, R=R, X=sol.X,
                                         cl_eigs=sol.eigenvalues,
                                         residual=sol.residual)
            return sol, -sol.K @ x + G @ refs[i], diag
        return update

    def naive(i, x):
        A, B, _ = slow.sdc_matrices(x, p_slow)
        return ct.lqr(A, B, Qx, R)

    floor = WarmRiccati()
    n, m = Qx.shape[0], R.shape[0]
    Ct = np.ascontiguousarray(
        diagnostics._state_weight_factor(np.zeros((n, n)), Qx)[0].T)
    S, empty = np.zeros((n, m)), np.zeros((0, 0))

    def kernels_only(i, x):
        """The floor of the fast update with diagnostics: the compiled SDC,
        the warm step's kernel and the diagnostics kernel, called with no
        Python layer around them (no verification bookkeeping, fallback,
        records or log)."""
        A, B, _ = fast.sdc_matrices(x, p_fast)
        if floor._state is None:             # the first (cold) solve
            return floor._solve_lean(A, B, Qx, R, HtQ)
        X0, T0, U0 = floor._state
        out = riccati._kernels().warm_care_step(
            A, B, Qx, R, S, X0, empty if T0 is None else T0,
            empty if U0 is None else U0, HtQ, floor._target,
            riccati.NEWTON_MAX_ITER, riccati._CHORD_GAIN_COMPILED,
            riccati._NEWTON_PATIENCE)
        if out[0] != 0:
            frozen["floor_failures"] = frozen.get("floor_failures", 0) + 1
        floor._state = (out[1], out[5], out[6])
        figures = diagnostics._kernels().figures(
            A, B, Ct, 0.0, True, False, True, False)
        return out, figures, -out[2] @ x + out[7] @ refs[i]

    def block_step(block):
        xi = np.zeros(0)

        def step(i, x):
            inputs = np.concatenate([refs[i], x])
            for _ in range(EVALS_PER_STEP):
                u = block._output(0.01 * i, xi, inputs, None)
            return u
        return step

    blocks = {
        name: sdre_tracker(fast, Q, R, H=Hx, warm_start=warm_start,
                           diagnostics=diagnostics, name=name)
        for name, warm_start, diagnostics in [
            ("cold", False, False), ("warm", True, False),
            ("warm_diag", True, True)]}

    A_ = lambda: frozen["A"]            # noqa: E731
    B_ = lambda: frozen["B"]            # noqa: E731
    pieces = {
        "SDC A(x), B(x), Python path":
            lambda i, x: slow.sdc_matrices(x, p_slow),
        "SDC A(x), B(x), compiled (numba)":
            lambda i, x: fast.sdc_matrices(x, p_fast),
        "ct.lqr(A, B, Qx, R) alone": lambda i, x: ct.lqr(A_(), B_(), Qx, R),
        "raw slycot sb02md": lambda i, x: sb02md(A_(), B_()),
        "raw slycot sb02od (failures counted)":
            lambda i, x: sb02od(A_(), B_()),
        "scipy solve_continuous_are":
            lambda i, x: scipy.linalg.solve_continuous_are(A_(), B_(), Qx,
                                                           R),
        "care, cold (validates Q, R)": lambda i, x: care(A_(), B_(), Qx, R),
        "care, cold, validated=True":
            lambda i, x: care(A_(), B_(), Qx, R, validated=True),
        "old warm solve (care from the last X)":
            lambda i, x: frozen["old"].solve(A_(), B_(), Qx, R),
        "WarmRiccati.solve (verified)":
            lambda i, x: frozen["warm"].solve(A_(), B_(), Qx, R,
                                              validated=True),
        "WarmRiccati lean entry, G included":
            lambda i, x: frozen["lean"]._solve_lean(A_(), B_(), Qx, R, HtQ),
        "reference gain G (Eqs. 51-52), numpy":
            lambda i, x: reference_gain(A_(), B_(), R, frozen["K"], Hx, Q),
        "pointwise diagnostics (default level)":
            lambda i, x: pointwise_diagnostics(
                A_(), B_(), Qx, R=R, X=frozen["X"],
                cl_eigs=frozen["eigs"], residual=frozen["res"]),
    }
    updates = {
        "naive update: Python SDC + ct.lqr": naive,
        "old fast update: compiled SDC + old warm + G": old_update,
        "new fast update: compiled SDC + WarmRiccati + G": new_update,
        "old fast update + default diagnostics":
            with_diagnostics(old_full, False),
        "new fast update + default diagnostics":
            with_diagnostics(warm_full, True),
        "floor: the kernels of the above alone": kernels_only,
        f"tracker step ({EVALS_PER_STEP} evals), cold care, no diag.":
            block_step(blocks["cold"]),
        f"tracker step ({EVALS_PER_STEP} evals), warm, no diag.":
            block_step(blocks["warm"]),
        f"tracker step ({EVALS_PER_STEP} evals), warm, default diag.":
            block_step(blocks["warm_diag"]),
    }
    solvers = ((old, old_full, warm, warm_full, floor)
               + tuple(blocks.values()))
    return pieces, updates, frozen, solvers, Qx, R, HtQ


def measure(states, slow, pieces, updates, frozen, solvers, passes):
    names = list(pieces) + list(updates)
    samples = {name: [] for name in names}
    functions = dict(pieces, **updates)
    p = slow.params
    for _ in range(passes):
        for solver in solvers:
            solver.reset()
        frozen.update(warm=WarmRiccati(), lean=WarmRiccati(), old=OldWarm())
        for i, x in enumerate(states):
            A, B, _ = slow.sdc_matrices(x, p)
            frozen["A"], frozen["B"] = A, B
            sol = care(A, B, frozen["Qx"], frozen["R"])
            frozen.update(K=sol.K, X=sol.X, eigs=sol.eigenvalues,
                          res=sol.residual)
            shift = i % len(names)
            for name in names[shift:] + names[:shift]:
                start = time.thread_time_ns()
                functions[name](i, x)
                samples[name].append(time.thread_time_ns() - start)
    return {name: statistics.median(v) / 1e3 for name, v in samples.items()}


def accuracy(states, refs, slow, fast, Q, R, H, Qx, HtQ):
    """Largest relative errors of P and u of the old and new fast updates
    vs cold care, and the solvers (for their counters)."""
    old, warm = OldWarm(), WarmRiccati()
    worst = {"old": [0.0, 0.0], "new": [0.0, 0.0]}
    for x, z in zip(states, refs):
        A, B, _ = slow.sdc_matrices(x, slow.params)
        cold = care(A, B, Qx, R)
        u_cold = -cold.K @ x + reference_gain(A, B, R, cold.K, H, Q) @ z
        Af, Bf, _ = fast.sdc_matrices(x, fast.params)
        sol_old = old.solve(Af, Bf, Qx, R)
        sol_new, G = warm._solve_lean(Af, Bf, Qx, R, HtQ)
        if G is None:
            G = reference_gain(Af, Bf, R, sol_new.K, H, Q)
        answers = {
            "old": (sol_old, -sol_old.K @ x
                    + reference_gain(Af, Bf, R, sol_old.K, H, Q) @ z),
            "new": (sol_new, -sol_new.K @ x + G @ z)}
        for key, (sol, u) in answers.items():
            worst[key][0] = max(worst[key][0], np.linalg.norm(sol.X - cold.X)
                                / np.linalg.norm(cold.X))
            worst[key][1] = max(worst[key][1], np.linalg.norm(u - u_cold)
                                / max(np.linalg.norm(u_cold), 1e-300))
    return worst, old, warm


def history_effect(states, fast, Qx, R):
    """Same state solved after two different histories: relative gap."""
    worst = 0.0
    for i in range(2, len(states), 50):
        a, b = WarmRiccati(), WarmRiccati()
        for j in (i - 1, i):
            A, B, _ = fast.sdc_matrices(states[j], fast.params)
            sol_a = a._solve_lean(A, B, Qx, R)[0]
        for j in (i - 2, i):
            A, B, _ = fast.sdc_matrices(states[j], fast.params)
            sol_b = b._solve_lean(A, B, Qx, R)[0]
        worst = max(worst, np.linalg.norm(sol_a.X - sol_b.X)
                    / np.linalg.norm(sol_a.X))
    return worst


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--passes", type=int, default=2,
                        help="passes over the 1001 replayed states")
    args = parser.parse_args()
    states, refs, slow, fast, Q, R, H = replay()
    pieces, updates, frozen, solvers, Qx, Rv, HtQ = contenders(
        slow, fast, Q, R, H, refs)
    frozen.update(Qx=Qx, R=Rv)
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
    old_new = (medians["old fast update: compiled SDC + old warm + G"]
               / medians["new fast update: compiled SDC + WarmRiccati + G"])
    print(f"new fast update is {old_new:.2f}x the old one (same run)")
    worst, old, warm = accuracy(states, refs, slow, fast, Q, Rv, H, Qx,
                                HtQ)
    for key, solver in (("old", old), ("new", warm)):
        P, u = worst[key]
        print(f"\n{key} fast update vs verified cold care over the replay: "
              f"max rel. error of P {P:.2e}, of u {u:.2e}")
        print(f"  iterations per warm solve: "
              f"{dict(sorted(solver.iterations.items()))}")
        if hasattr(solver, "schur_forms"):
            print(f"  Schur forms per warm solve: "
                  f"{dict(sorted(solver.schur_forms.items()))}")
    print(f"raw sb02od raised on {frozen.get('sb02od_failures', 0)} of "
          f"{len(states) * args.passes} calls")
    print(f"WarmRiccati: {warm.calls} solves, methods {warm.methods}, "
          f"{warm.fallbacks} fallbacks")
    print(f"floor row: {frozen.get('floor_failures', 0)} kernel steps not "
          f"verified (the full path would have fallen back)")
    budget = naive / 4
    print(f"4x the naive update is {budget:.0f} µs; the floor of the fast "
          f"update with diagnostics is "
          f"{medians['floor: the kernels of the above alone']:.0f} µs")
    for block in solvers[5:]:
        print(f"tracker block {block.name!r}: {block.nsolves} solves for "
              f"{block.nevals} evaluations")
    print(f"warm start, same state after two histories: max rel. gap of P "
          f"{history_effect(states, fast, Qx, Rv):.2e}")


if __name__ == "__main__":
    main()
