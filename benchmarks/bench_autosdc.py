#!/usr/bin/env python
"""Benchmark: automatic (mean-value) SDC against hand-factored SDC.

One SDC evaluation ``model.sdc(x)`` (A, B and C, checked) per call, on the
same random states near the equilibrium, for three systems of
``tests/test_autosdc.py``: the damped pendulum (n = 2), python-control's
kinematic vehicle with its inputs made states (n = 5) and python-control's
PVTOL about hover (n = 6, written with ``math.sin``, so complex steps are
impossible and only central differences apply).  The automatic models
differ in the derivative (complex step, central differences, JAX if it is
installed and the function is written for it) and the number of
Gauss-Legendre nodes.

Every variant is timed in each pass, one after the other (interleaved), with
``time.thread_time_ns`` (CPU time of this thread, so that the other jobs on a
shared machine count less); the table gives the median over the passes of
the time per call and its ratio to the hand-factored model.  The accuracy
columns are, over the states,

* ``A err``: the largest entry difference from the exact mean-value matrix
  (relative to its largest entry); for the pendulum and the PVTOL the
  exact matrix is the hand factorization (the mean of ``cos`` over
  ``[0, theta]`` is ``sin(theta)/theta``), for the vehicle the complex-step
  quadrature with 24 nodes;
* ``identity``: ``max |A(x)(x - x_e) - (F(x) - F(x_e))|`` relative to
  ``max |F(x)|``, which the correction keeps at rounding.

Where JAX is installed, a fourth system, the pendulum written with
``jax.numpy``, shows the ``'jax'`` derivative (64-bit mode is switched on).
Run::

    python benchmarks/bench_autosdc.py [--n 200] [--repeats 5]
"""
import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

import sdrectl

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from test_autosdc import (PVTOL_HOVER, PVTOL_PARAMS, PVTOL_STATES,  # noqa: E402
                          WHEELBASE, VEHICLE_STATES, pendulum_by_hand,
                          pendulum_nlsys, pvtol_hand_A, pvtol_hand_B,
                          pvtol_model_update, pvtol_nlsys, vehicle_B,
                          vehicle_hand_A, vehicle_nlsys)


def jax_pendulum_nlsys():
    """The pendulum written with jax.numpy, or None without JAX."""
    try:
        import jax
    except ImportError:
        return None
    jax.config.update("jax_enable_x64", True)
    jnp = jax.numpy

    def update(t, x, u, p):
        return jnp.array([x[1], -p["g"] / p["l"] * jnp.sin(x[0])
                          - p["c"] * x[1] + u[0]])
    sys = pendulum_nlsys()
    return type(sys)(update, None, states=sys.state_labels,
                     inputs=sys.input_labels, params=sys.params,
                     name="jax_pendulum")


def systems():
    """``(label, nlsys, ueq, hand model, the hand model is the mean value,
    (offset, spread) of the states)``."""
    vehicle_hand = sdrectl.sdresys(
        vehicle_hand_A, vehicle_B, states=VEHICLE_STATES,
        inputs=["a", "ddelta"], params={"wheelbase": WHEELBASE})
    pvtol_hand = sdrectl.sdresys(
        pvtol_hand_A, pvtol_hand_B, states=PVTOL_STATES, inputs=["F1", "F2"],
        params=PVTOL_PARAMS)
    return [("pendulum, n = 2", pendulum_nlsys(), None, pendulum_by_hand(),
             True, (0.0, 1.0)),
            # driving at 10 m/s, steering angles of about 0.2 rad
            ("vehicle + actuators, n = 5", vehicle_nlsys(), None,
             vehicle_hand, False, ([0, 0, 0, 10.0, 0], [1, 1, 0.5, 1, 0.2])),
            ("PVTOL about hover, n = 6", pvtol_nlsys(pvtol_model_update),
             PVTOL_HOVER, pvtol_hand, True, (0.0, 0.5))] + (
        [] if jax_pendulum_nlsys() is None else
        [("pendulum in jax.numpy, n = 2", jax_pendulum_nlsys(), None,
          pendulum_by_hand(), True, (0.0, 1.0))])


def variants(system, ueq):
    """The automatic models that apply to `system`, by label."""
    out = {}
    for derivative in ("complex", "central", "jax"):
        for nodes in ((2, 4, 8) if derivative == "complex" else (8,)):
            try:
                out[f"auto, {derivative}, {nodes} nodes"] = \
                    sdrectl.sdresys_from_nlsys(system, ueq=ueq, nodes=nodes,
                                               derivative=derivative)
            except sdrectl.SDREArgumentError as exc:
                reason = str(exc).split(": ", 1)[-1][:60]
                print(f"    ({derivative}, {nodes} nodes: not available: "
                      f"{reason}...)")
    return out


def accuracy(model, reference, xs):
    a_err = ident = 0.0
    for x in xs:
        A = model.sdc(x).A
        A_ref = reference(x)
        a_err = max(a_err, np.abs(A - A_ref).max() / np.abs(A_ref).max())
        if isinstance(model, sdrectl.autosdc.MeanValueSDRESystem):
            F = np.abs(model.source.updfcn(0, x, model.ueq,
                                           model.params)).max()
            ident = max(ident, model.check_sdc(x) / max(F, 1e-300))
    return a_err, ident


def interleaved(models, xs, repeats):
    """Median CPU time per call [s] of each model's ``sdc``."""
    times = {name: [] for name in models}
    for _ in range(repeats):
        for name, model in models.items():
            t0 = time.thread_time_ns()
            for x in xs:
                model.sdc(x)
            times[name].append((time.thread_time_ns() - t0) / 1e9 / len(xs))
    return {name: statistics.median(t) for name, t in times.items()}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--n", type=int, default=200, help="states per pass")
    ap.add_argument("--repeats", type=int, default=5, help="passes")
    a = ap.parse_args(argv)
    rng = np.random.default_rng(0)
    print("SDC evaluation sdc(x): automatic mean-value vs hand-factored; "
          f"{a.n} states, {a.repeats} interleaved passes, median CPU time "
          "per call (time.thread_time_ns)\n")
    for label, system, ueq, hand, hand_is_mean_value, (offset, spread) \
            in systems():
        print(f"{label}")
        xs = [offset + np.multiply(spread, rng.standard_normal(system.nstates))
              for _ in range(a.n)]
        models = {"hand": hand, **variants(system, ueq)}
        if hand_is_mean_value:
            def reference(x):
                return hand.sdc(x).A
        else:
            exact = sdrectl.sdresys_from_nlsys(system, ueq=ueq, nodes=24,
                                               derivative="complex")

            def reference(x):
                return exact.sdc(x).A
        times = interleaved(models, xs, a.repeats)
        print(f"  {'model':<28} {'us/call':>9} {'ratio':>7} {'A err':>9} "
              f"{'identity':>9}")
        if not hand_is_mean_value:
            print("  (the hand factorization is another one: its 'A err' is "
                  "the non-uniqueness of the SDC form)")
        for name, model in models.items():
            a_err, ident = accuracy(model, reference, xs[:50])
            print(f"  {name:<28} {times[name] * 1e6:9.1f} "
                  f"{times[name] / times['hand']:7.1f} {a_err:9.1e} "
                  f"{ident if name != 'hand' else float('nan'):9.1e}")
        print()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
