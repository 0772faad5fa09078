"""Cost of one state-dependent estimator update, against a naive one.

Compares, side by side in one run on the same machine, the right-hand side
of an estimator (one call per integrator stage or sample):

* ``naive``: ``ct.lqe(A(x̂), G, C(x̂), QN, RN)`` at every update, then
  ``f(x̂, u) + L (y - h(x̂))``: what one writes with python-control alone;
* ``sdre_estimator(form='algebraic')``: the SDRE filter block, with the
  verified solver warm-started from the previous estimate (the compiled
  chord/Newton step of ``sdrectl._numba_kernels`` when numba is installed
  and ``sdrectl.riccati.COMPILED`` is on), with and without the pointwise
  diagnostics, and with the cold SLICOT solve (``warm_start=False``);
* ``sdre_estimator(form='differential')``: the covariance is a state, so
  an update solves no Riccati equation at all (diagnostics off).

Two plants: the paper's 2-RRR (12 states, ``sdrectl.plants.elastic_2rrr``,
compiled SDC) measured by its six encoders (``theta1..3``, ``phi1..3``),
replaying the 1001 states of the paper's nominal run with the torques it
applied; and a pendulum measured by its angle (2 states), replaying a
swing.  At every replayed state each contender runs once, in an order that
rotates from state to state, so that machine load affects them alike; the
table gives CPU-time medians (``time.thread_time_ns``) in microseconds and
the ratio naive / contender.

Run:  python benchmarks/bench_estimator.py [--passes 2]

Nothing here asserts on timings.
"""

import argparse
import os
import statistics
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np                                          # noqa: E402
import control as ct                                        # noqa: E402

import sdrectl                                              # noqa: E402
from sdrectl import riccati                                 # noqa: E402

ENCODERS = ["theta1", "theta2", "theta3", "phi1", "phi2", "phi3"]


class Measured(sdrectl.SDRESystem):
    """A plant in SDC form measured by some of its states (C a selection)."""

    def __init__(self, plant, measured):
        self.plant = plant
        rows = [plant.state_labels.index(s) for s in measured]
        self.S = np.eye(plant.nstates)[rows]
        super().__init__(states=plant.state_labels, inputs=plant.input_labels,
                         outputs=list(measured), params=plant.params,
                         name=f"{plant.name}_measured")

    def sdc_matrices(self, x, params):
        A, B, _ = self.plant.sdc_matrices(x, params)
        return A, B, self.S

    def sdc_C(self, x, params):
        return self.S


def robot_case():
    """2-RRR: the model, its replayed states and torques, QN, RN."""
    from sdrectl.paper import loop
    run = loop.simulate("nominal")
    model = Measured(loop.make_model("nominal", compiled=True), ENCODERS)
    # one count of a 2^17-count encoder (4.8e-5 rad) RMS per sample; the
    # torque noise a tenth of a newton-metre
    RN = (2 * np.pi / 2 ** 17) ** 2 * np.eye(6)
    QN = 0.01 * np.eye(3)
    return model, run.x.T.copy(), run.u.T.copy(), QN, RN


def pendulum_case():
    """Pendulum measured by its angle, replaying a 10 s swing."""
    pend = sdrectl.sdresys(
        lambda x, p: [[0.0, 1.0], [-np.sinc(x[0] / np.pi), -0.5]],
        lambda x, p: [[0.0], [1.0]], lambda x, p: [[1.0, 0.0]],
        states=["theta", "omega"], inputs=["tau"], outputs=["angle"],
        name="pendulum")
    T = np.linspace(0, 10, 1001)
    U = np.sin(T)
    resp = ct.input_output_response(pend, T, U, [2.0, 0.0])
    return pend, resp.states.T.copy(), U.reshape(-1, 1), 0.1, 1e-4


def naive_update(model, QN, RN):
    params = model.params

    def update(xhat, y, u):
        A, B, C = model.sdc_matrices(xhat, params)
        L, _, _ = ct.lqe(A, B, C, QN, RN)
        return A @ xhat + B @ u + L @ (y - C @ xhat)
    return update


def block_update(block):
    def update(xhat, y, u):
        return block._update(0.0, xhat, np.concatenate([y, u]), None)
    return update


def differential_update(block, P):
    def update(xhat, y, u):
        x = np.concatenate([xhat, P.ravel()])
        return block._update(0.0, x, np.concatenate([y, u]), None)
    return update


def contenders(model, QN, RN, xhat0):
    blocks = {
        "sdre_estimator algebraic, warm, diagnostics": sdrectl.sdre_estimator(
            model, QN, RN, form="algebraic", warm_start=True),
        "sdre_estimator algebraic, warm": sdrectl.sdre_estimator(
            model, QN, RN, form="algebraic", warm_start=True,
            diagnostics=False),
        "sdre_estimator algebraic, cold SLICOT": sdrectl.sdre_estimator(
            model, QN, RN, form="algebraic", warm_start=False,
            diagnostics=False),
    }
    diff = sdrectl.sdre_estimator(model, QN, RN, diagnostics=False)
    P = diff.initial_state(xhat0)[model.nstates:].reshape(model.nstates, -1)
    updates = {"naive: ct.lqe per update": naive_update(model, QN, RN)}
    updates.update({name: block_update(b) for name, b in blocks.items()})
    updates["sdre_estimator differential (no Riccati)"] = \
        differential_update(diff, P)
    return updates, list(blocks.values()) + [diff]


def measure(model, states, inputs, QN, RN, passes):
    updates, blocks = contenders(model, QN, RN, states[0])
    names = list(updates)
    samples = {name: [] for name in names}
    rng = np.random.default_rng(0)
    S = model.sdc_matrices(states[0], model.params)[2]
    for _ in range(passes):
        for block in blocks:
            block.reset()
        for i, (x, u) in enumerate(zip(states, inputs)):
            # the estimate a little off the state, the measurement exact
            xhat = x + 1e-4 * rng.normal(size=x.size)
            y = S @ x
            shift = i % len(names)
            for name in names[shift:] + names[:shift]:
                start = time.thread_time_ns()
                updates[name](xhat, y, u)
                samples[name].append(time.thread_time_ns() - start)
    return {name: statistics.median(v) / 1e3 for name, v in samples.items()}


def accuracy(model, states, inputs, QN, RN):
    """Largest relative gap of the algebraic block's update to the naive
    one over the replay (warm start)."""
    naive = naive_update(model, QN, RN)
    block = block_update(sdrectl.sdre_estimator(model, QN, RN,
                                                form="algebraic",
                                                warm_start=True,
                                                diagnostics=False))
    S = model.sdc_matrices(states[0], model.params)[2]
    worst = 0.0
    for x, u in zip(states, inputs):
        xhat = x + 1e-4
        a, b = naive(xhat, S @ x, u), block(xhat, S @ x, u)
        worst = max(worst, np.linalg.norm(a - b) / np.linalg.norm(a))
    return worst


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--passes", type=int, default=2)
    args = parser.parse_args()
    print(f"numba compiled kernels: "
          f"{riccati.HAVE_NUMBA and riccati.COMPILED}")
    for label, case in (("pendulum (2 states, 1 encoder)", pendulum_case),
                        ("2-RRR (12 states, 6 encoders)", robot_case)):
        model, states, inputs, QN, RN = case()
        result = measure(model, states, inputs, QN, RN, args.passes)
        naive = result["naive: ct.lqe per update"]
        print(f"\n{label}: {len(states)} replayed states x {args.passes} "
              "passes, CPU medians")
        print(f"{'estimator update':48s} {'µs':>8s} {'naive / this':>13s}")
        for name, value in result.items():
            print(f"{name:48s} {value:8.1f} {naive / value:13.2f}")
        print(f"largest relative gap of the warm algebraic update to the "
              f"naive one: {accuracy(model, states, inputs, QN, RN):.2e}")


if __name__ == "__main__":
    main()
