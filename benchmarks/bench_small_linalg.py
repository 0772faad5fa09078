"""Small dense Schur forms: the plain-loop port vs LAPACK, per call.

Contenders, interleaved sample by sample (CPU-time medians, µs per call):

* ``ours``      -- :func:`sdrectl._small_linalg.schur` (with vectors),
* ``dgees``     -- :func:`sdrectl._numba_kernels.schur_lapack`, LAPACK
  dgees through SciPy's cython_lapack pointer (the warm Riccati's Schur
  form before the port replaced it),
* ``ours eig``  -- :func:`sdrectl._small_linalg.eigvals`,
* ``dgees N``   -- ``_numba_kernels.schur_lapack(A, False)`` (eigenvalues
  only),
* ``scipy``     -- ``scipy.linalg.schur`` from Python (wrapper included).

A second table: :func:`sdrectl._small_linalg.eigvals_balanced` vs ``dgeev``
through the pointer (:func:`sdrectl._numba_diagnostics.eigvals`, the
compiled diagnostics' eigenvalues before the port).  The warm Riccati
solve with the port wired in is timed by ``benchmarks/bench_update.py``.

The compiled contenders run ``REPS`` calls inside one numba loop per sample,
so the figures are the cost inside a compiled caller.  Ratios are
``dgees / ours``: above 1 means the port is faster.

Run ``OPENBLAS_NUM_THREADS=1 python benchmarks/bench_small_linalg.py``.
"""

import sys
import time

import numba
import numpy as np
import scipy.linalg

from sdrectl import _numba_kernels as nk
from sdrectl import _numba_diagnostics as nd
from sdrectl import _small_linalg as sl

SAMPLES = 21


@numba.njit
def _loop_ours(A, reps):
    s = 0.0
    for _ in range(reps):
        T, U, wr, wi, info = sl.schur(A, True)
        s += U[0, 0]
    return s


@numba.njit
def _loop_dgees(A, reps):
    s = 0.0
    for _ in range(reps):
        T, U, wr, wi, info = nk.schur_lapack(A, True)
        s += U[0, 0]
    return s


@numba.njit
def _loop_ours_eig(A, reps):
    s = 0.0
    for _ in range(reps):
        wr, wi, info = sl.eigvals(A)
        s += wr[0]
    return s


@numba.njit
def _loop_dgees_eig(A, reps):
    s = 0.0
    for _ in range(reps):
        T, U, wr, wi, info = nk.schur_lapack(A, False)
        s += wr[0]
    return s


@numba.njit
def _loop_ours_bal(A, reps):
    s = 0.0
    for _ in range(reps):
        wr, wi, info = sl.eigvals_balanced(A)
        s += wr[0]
    return s


@numba.njit
def _loop_dgeev(A, reps):
    s = 0.0
    for _ in range(reps):
        w, info = nd.eigvals(A)
        s += w[0].real
    return s


def _scipy(A, reps):
    for _ in range(reps):
        scipy.linalg.schur(A)


CONTENDERS = {"ours": _loop_ours, "dgees": _loop_dgees,
              "ours eig": _loop_ours_eig, "dgees N": _loop_dgees_eig,
              "scipy": _scipy}
EIG_CONTENDERS = {"ours bal": _loop_ours_bal, "dgeev": _loop_dgeev}


def measure(mats, reps, contenders=CONTENDERS):
    """Median µs per call of every contender over ``mats`` (cycled)."""
    times = {name: [] for name in contenders}
    for A in mats[:2]:
        for f in contenders.values():
            f(A, 1)
    for s in range(SAMPLES):
        A = mats[s % len(mats)]
        for name, f in contenders.items():
            t0 = time.thread_time_ns()
            f(A, reps)
            times[name].append((time.thread_time_ns() - t0) / reps / 1e3)
    return {name: float(np.median(v)) for name, v in times.items()}


def _row(label, m):
    return (f"{label:>14} {m['ours']:9.1f} {m['dgees']:9.1f} "
            f"{m['dgees'] / m['ours']:7.2f} {m['ours eig']:9.1f} "
            f"{m['dgees N']:9.1f} {m['dgees N'] / m['ours eig']:7.2f} "
            f"{m['scipy']:9.1f}")


def _eig_table(rng, quick):
    print("\nEigenvalues with dgebal's scaling: eigvals_balanced vs dgeev "
          "(_numba_diagnostics.eigvals), µs per call")
    print(f"{'n':>14} {'ours bal':>9} {'dgeev':>9} {'ratio':>7}")
    for n in (4, 8, 12, 16, 24, 48):
        mats = [rng.standard_normal((n, n)) for _ in range(5)]
        reps = max(5, int(20000 / n ** 2.5)) if not quick else 5
        m = measure(mats, reps, EIG_CONTENDERS)
        print(f"{'random ' + str(n):>14} {m['ours bal']:9.1f} "
              f"{m['dgeev']:9.1f} {m['dgeev'] / m['ours bal']:7.2f}",
              flush=True)


def robot_closed_loops(count, t_final=10.0):
    """12x12 closed loops ``A - B K`` along the paper's nominal run, with
    ``K`` the CARE gain of ``Q_x = H' Q H`` (the tracked output's weight),
    and the open loops ``A``."""
    from sdrectl.paper import cases, loop
    from sdrectl.riccati import care
    model = loop.make_model("nominal", compiled=True)
    run = loop.simulate("nominal", diagnostics=False, t_final=t_final)
    reading = cases.get_reading(None)
    H = loop.tracked_output(reading, model)[0]
    Q, R = cases.weights("nominal")
    Qx = H.T @ (reading.q_scale * Q) @ H
    out, opens = [], []
    for k in np.linspace(0, run.x.shape[1] - 1, count).astype(int):
        A, B = model.sdc_matrices(run.x[:, k], {})[:2]
        opens.append(np.ascontiguousarray(A))
        out.append(np.ascontiguousarray(A - B @ care(A, B, Qx, R).K))
    return out, opens


def _robot_rows(mats, opens):
    print(_row("robot A-BK 12", measure(mats, 200)))
    m = measure(opens, 200, EIG_CONTENDERS)
    print(f"robot open-loop A (12): eigvals_balanced {m['ours bal']:.1f} "
          f"µs, dgeev {m['dgeev']:.1f} µs, "
          f"ratio {m['dgeev'] / m['ours bal']:.2f}")


def main():
    quick = "--quick" in sys.argv
    print("Schur form with vectors / eigenvalues only, µs per call "
          f"(CPU-time medians of {SAMPLES} interleaved samples)")
    print(f"{'n':>14} {'ours':>9} {'dgees':>9} {'ratio':>7} "
          f"{'ours eig':>9} {'dgees N':>9} {'ratio':>7} {'scipy':>9}")
    rng = np.random.default_rng(0)
    for n in (4, 8, 12, 16, 24, 48):
        mats = [rng.standard_normal((n, n)) for _ in range(5)]
        reps = max(5, int(20000 / n ** 2.5)) if not quick else 5
        print(_row(f"random {n}", measure(mats, reps)), flush=True)
    _eig_table(rng, quick)
    if not quick:
        _robot_rows(*robot_closed_loops(11))


if __name__ == "__main__":
    main()
