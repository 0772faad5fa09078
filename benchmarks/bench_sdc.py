#!/usr/bin/env python
"""Benchmark: evaluation of the 2-RRR SDC matrices A(x), B(x).

This is the controller's hot path (one evaluation per SDRE step).  Two
implementations are timed side by side, in one run, on the same states:

* ``fast``  -- :meth:`sdrectl.plants.Elastic2RRR.sdc_matrices`: generated
  closed-form open-tree terms (math module, no per-call symbolic work),
  cached parameter constants, warm-started Newton for ``q_s``, the
  projection form ``N = W^T M W`` and one linear solve;
* ``naive`` -- a straightforward implementation: M, C, G, J, Jdot
  lambdified from sympy (derived without simplification, as one would
  write it first), ``q_s`` from :func:`scipy.optimize.fsolve` started at the
  reference configuration, Eqs. (23)-(30) transcribed literally with
  ``np.linalg.inv`` and ``np.block``.

Both must agree (checked before timing).  The states follow the paper's
reference trajectory with small perturbations, so consecutive calls move
``q_p`` as an SDRE loop would.  Run::

    python benchmarks/bench_sdc.py [--n 2000] [--repeats 5]

Needs sympy (a development dependency) for the naive baseline.
"""
import argparse
import math
import statistics
import time

import numpy as np
from scipy.optimize import fsolve

from sdrectl.plants import RRR2_DEFAULTS, elastic_2rrr


def states_along_trajectory(plant, n, seed=0):
    rng = np.random.default_rng(seed)
    xs = []
    for s in np.linspace(0, 1, n):
        pose = [0.25 + 0.3 * s, 0.9 - 0.3 * s, math.radians(15 + 15 * s)]
        qp = plant.inverse_kinematics(pose)[:3]
        xs.append(np.concatenate([qp, rng.normal(0, 0.5, 3),
                                  qp + rng.normal(0, 1e-3, 3),
                                  rng.normal(0, 0.5, 3)]))
    return xs


def build_naive(params):
    """Straightforward implementation (see the module docstring)."""
    import sympy as sp

    q = sp.symbols("q1:6")
    qd = sp.symbols("qd1:6")
    p = {k: sp.Float(v) for k, v in params.items()}
    t1, t2, t3, t4, t5 = q

    def e(a):
        return sp.Matrix([sp.cos(a), sp.sin(a)])

    Mp = p["a1"] * e(t1)
    Rp = Mp + p["a3"] * e(t1 + t3)
    Lp = sp.Matrix([p["b1"], 0])
    Np = Lp + p["a2"] * e(t2)
    bodies = [(p["m1"], p["I1zz"], p["a1"] / 2 * e(t1), t1),
              (p["m3"], p["I3zz"], Mp + p["a3"] / 2 * e(t1 + t3), t1 + t3),
              (p["m5"], p["I5zz"], Rp + p["c5"] * e(t1 + t3 + t5 + p["kappa"]),
               t1 + t3 + t5),
              (p["m3A"], p["I3zzA"], Mp, t1),
              (p["m2"], p["I2zz"], Lp + p["a2"] / 2 * e(t2), t2),
              (p["m4"], p["I4zz"], Np + p["a4"] / 2 * e(t2 + t4), t2 + t4)]
    qv = sp.Matrix(q)
    M = sp.zeros(5, 5)
    V = 0
    for m, I, r, a in bodies:
        Jv = r.jacobian(qv)
        Jw = sp.Matrix([[sp.diff(a, v) for v in q]])
        M += m * Jv.T * Jv + I * Jw.T * Jw
        V += m * p["g"] * r[1]
    C = sp.zeros(5, 5)
    for i in range(5):
        for j in range(5):
            C[i, j] = sum((sp.diff(M[i, j], q[k]) + sp.diff(M[i, k], q[j])
                           - sp.diff(M[j, k], q[i])) * qd[k] / 2 for k in range(5))
    gv = sp.Matrix([sp.diff(V, v) for v in q])
    psi = Rp + p["a5"] * e(t1 + t3 + t5) - Np - p["a4"] * e(t2 + t4)
    J = psi.jacobian(qv)
    Jd = sum((sp.diff(J, q[k]) * qd[k] for k in range(5)), sp.zeros(2, 5))
    # paper's column assignment of the gravity terms (Eqs. 76-81)
    g1 = sp.expand(gv[0])
    g11 = g1.coeff(sp.cos(t1)) * sp.cos(t1)
    G = sp.Matrix([[g11 / t1, 0, (g1 - g11) / t3],
                   [0, gv[1] / t2, 0],
                   [0, 0, gv[2] / t3],
                   [0, gv[3] / t2, 0],
                   [0, 0, gv[4] / t3]])
    f_M = sp.lambdify([q], M, "numpy")
    f_C = sp.lambdify([q, qd], C, "numpy")
    f_G = sp.lambdify([q], G, "numpy")
    f_psi = sp.lambdify([q], psi, "numpy")
    f_J = sp.lambdify([q], J, "numpy")
    f_Jd = sp.lambdify([q, qd], Jd, "numpy")
    k = np.array([params[f"k{i}"] for i in (1, 2, 3)])
    d = np.array([params[f"d{i}"] for i in (1, 2, 3)])
    ir = np.array([params[f"Ir{i}"] * params[f"r{i}"] ** 2 for i in (1, 2, 3)])
    K, D, Ir = np.diag(k), np.diag(d), np.diag(ir)
    Z, I3 = np.zeros((3, 3)), np.eye(3)

    def naive(x, qs0):
        qp = x[:3]
        qs = fsolve(lambda s: np.asarray(f_psi(np.r_[qp, s]), float).ravel(),
                    qs0, xtol=1e-12)
        qv_ = np.r_[qp, qs]
        Jm = np.asarray(f_J(qv_), float)
        Jp, Js = Jm[:, :3], Jm[:, 3:]
        iJs = np.linalg.inv(Js)
        qdv = np.r_[x[3:6], -iJs @ Jp @ x[3:6]]
        Mm = np.asarray(f_M(qv_), float)
        Cm = np.asarray(f_C(qv_, qdv), float)
        Gm = np.asarray(f_G(qv_), float)
        Jdm = np.asarray(f_Jd(qv_, qdv), float)
        Jpd, Jsd = Jdm[:, :3], Jdm[:, 3:]
        Mpp, Mps, Msp, Mss = Mm[:3, :3], Mm[:3, 3:], Mm[3:, :3], Mm[3:, 3:]
        Cpp, Cps, Csp, Css = Cm[:3, :3], Cm[:3, 3:], Cm[3:, :3], Cm[3:, 3:]
        iJsT = np.linalg.inv(Js.T)
        H = Jpd - Jsd @ iJs @ Jp
        N = Mpp - Mps @ iJs @ Jp - Jp.T @ iJsT @ (Msp - Mss @ iJs @ Jp)   # (23)
        Vm = (-Mps @ iJs @ H + Cpp - Cps @ iJs @ Jp + D
              - Jp.T @ iJsT @ (-Mss @ iJs @ H + Csp - Css @ iJs @ Jp))   # (24)
        E = K + Gm[:3] - Jp.T @ iJsT @ Gm[3:]                          # (25)
        Minv = np.linalg.inv(np.block([[N, Z], [Z, Ir]]))                 # (30)
        AV = -Minv @ np.block([[Vm, -D], [-D, D]])                        # (28)
        AE = -Minv @ np.block([[E, -K], [-K, K]])                         # (29)
        A = np.block([[Z, I3, Z, Z],
                      [AE[:3, :3], AV[:3, :3], AE[:3, 3:], AV[:3, 3:]],
                      [Z, Z, Z, I3],
                      [AE[3:, :3], AV[3:, :3], AE[3:, 3:], AV[3:, 3:]]])  # (33)
        B = np.vstack([Z, Minv[:3, 3:], Z, Minv[3:, 3:]])                 # (34)
        return A, B

    return naive


def time_calls(fun, xs, repeats):
    """Median over `repeats` passes of the per-call time [s]."""
    per_call = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for x in xs:
            fun(x)
        per_call.append((time.perf_counter() - t0) / len(xs))
    return statistics.median(per_call), per_call


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--n", type=int, default=1000, help="states per pass")
    ap.add_argument("--repeats", type=int, default=5, help="passes")
    a = ap.parse_args(argv)

    plant = elastic_2rrr()
    params = dict(plant.params)
    xs = states_along_trajectory(plant, a.n)
    t0 = time.perf_counter()
    naive = build_naive(RRR2_DEFAULTS)
    t_build = time.perf_counter() - t0
    qs0 = plant.reference_configuration[3:]

    # agreement first
    worst = 0.0
    for x in xs[:: max(1, a.n // 50)]:
        A1, B1, _ = plant.sdc_matrices(x, params)
        A2, B2 = naive(x, qs0)
        worst = max(worst, np.max(np.abs(A1 - A2)) / np.max(np.abs(A2)),
                    np.max(np.abs(B1 - B2)) / np.max(np.abs(B2)))
    assert worst < 1e-9, worst

    fast_t, _ = time_calls(lambda x: plant.sdc_matrices(x, params), xs, a.repeats)
    same = [xs[0]] * a.n
    memo_t, _ = time_calls(lambda x: plant.sdc_matrices(x, params), same, a.repeats)
    n_naive = max(50, a.n // 10)
    naive_t, _ = time_calls(lambda x: naive(x, qs0), xs[:n_naive], a.repeats)

    print("SDC matrices A(x), B(x) of the 2-RRR (12 states, 3 inputs)")
    print(f"  states: {a.n} along the paper's trajectory, {a.repeats} passes, "
          "median per call")
    print(f"  agreement fast vs naive (max rel. entry difference): {worst:.1e}")
    print(f"  fast,  new q_p each call (warm Newton) : {fast_t * 1e6:8.1f} us")
    print(f"  fast,  same state (q_s memoised)       : {memo_t * 1e6:8.1f} us")
    print(f"  naive, sympy-lambdify + fsolve + inv   : {naive_t * 1e6:8.1f} us"
          f"   (lambdify build {t_build:.1f} s, not timed)")
    print(f"  speed ratio naive / fast               : {naive_t / fast_t:8.1f} x")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
