# ---
# jupyter:
#   jupytext:
#     formats: ipynb,py:percent
#     text_representation:
#       extension: .py
#       format_name: percent
#       format_version: '1.3'
#       jupytext_version: 1.19.7
#   kernelspec:
#     display_name: Python 3
#     language: python
#     name: python3
# ---

# %% [markdown]
# # Composing SDRE controllers with python-control
#
# **What you will learn.** How to put an SDRE tracker into a python-control
# block diagram: a reference filter, the controller, an actuator saturation
# and measurement noise, all joined by `ct.interconnect` through *named
# signals* and simulated with `ct.input_output_response`.  You will read the
# controller's pointwise diagnostics log back as arrays and plot it, meet one
# trap of static blocks in front of the controller (and its fix), build the
# same loop in discrete time with `sdrectl.discretize`, and measure what the
# controller costs in Riccati solves, continuous adaptive against discrete.

# %%
import os
# SDRE solves thousands of tiny Riccati equations; BLAS threads only add
# overhead on matrices this small (set before numpy is first imported).
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
# %matplotlib inline
import time
import numpy as np
import matplotlib.pyplot as plt
import control as ct
import sdrectl

QUICK = os.environ.get("SDRECTL_QUICK") == "1"  # set by the test suite: short runs
plt.rcParams.update({"figure.dpi": 90, "axes.grid": True})


# %% [markdown]
# ## 1. The blocks
#
# A pendulum $\ddot\theta = -\sin\theta - 0.1\,\dot\theta + \tau$ (normalized:
# $m l^2 = 1$ kg m², $g/l = 1$ s⁻²) with the SDC choice
# $\sin\theta = \operatorname{sinc}(\theta/\pi)\,\theta$.  This `pend` is the
# controller's model.

# %%
def pend_A(x, p):
    return [[0, 1], [-np.sinc(x[0] / np.pi), -0.1]]

def pend_B(x, p):
    return [[0], [1]]

pend = sdrectl.sdresys(pend_A, pend_B, states=["theta", "omega"], inputs=["tau"],
                       name="pend")

# %% [markdown]
# The tracker follows $\theta$ (`H = [1, 0]`).  Its inputs are the model's
# state names plus the reference, here renamed `theta_ref`; its output is
# renamed `v`, so that a saturation block can turn `v` into the plant's `tau`.
# A second-order filter smooths the step reference `r` into `theta_ref`.

# %%
ctrl = sdrectl.sdre_tracker(pend, Q=[[100.0]], R=[[1.0]], H=[[1.0, 0.0]],
                            reference_names=["theta_ref"], outputs=["v"])
print("tracker:", ctrl.input_labels, "->", ctrl.output_labels)

wn = 3.0                                          # filter bandwidth [rad/s]
ref_filter = ct.ss(ct.tf([wn**2], [1, 2 * wn, wn**2]), inputs="r",
                   outputs="theta_ref", name="ref_filter")
tau_max = 2.0                                     # actuator limit [N m]
saturation = ct.nlsys(None, lambda t, x, u, p: np.clip(u, -tau_max, tau_max),
                      inputs=["v"], outputs=["tau"], name="saturation")

# %% [markdown]
# **Measurement noise.** The tracker reads signals named `theta` and `omega`;
# the noisy measurements must carry those names.  So the *simulated* plant
# publishes its true states under other names (`theta_true`, `omega_true`:
# `sdresys` accepts any output names when the outputs are the states), and one
# summing junction per state produces `theta = theta_true + n_theta`, and so on.
# (The alternative, renaming the tracker's inputs with
# `ctrl.update_names(inputs=...)`, works too.)

# %%
pend_true = sdrectl.sdresys(pend_A, pend_B, states=["theta", "omega"], inputs=["tau"],
                            outputs=["theta_true", "omega_true"], name="pend_true")
sensors = [ct.summing_junction([f"{s}_true", f"n_{s}"], s, name=f"sensor_{s}")
           for s in ("theta", "omega")]

loop = ct.interconnect([pend_true, ctrl, ref_filter, saturation, *sensors],
                       inputs=["r", "n_theta", "n_omega"],
                       outputs=["theta_true", "theta_ref", "v", "tau"], name="loop")
print(loop)

# %% [markdown]
# ## 2. Closed loop
#
# A step to $\pi/2$, then the swing-up to $\pi$ (upright), with white noise of
# 0.01 rad on $\theta$ and 0.05 rad/s on $\omega$, sampled every 10 ms.

# %%
T = 5.0 if QUICK else 10.0
t = np.linspace(0, T, int(100 * T) + 1)
r = np.where(t < 0.1 * T, 0.0, np.pi / 2) + np.where(t < 0.55 * T, 0.0, np.pi / 2)
rng = np.random.default_rng(0)
noise = np.vstack([0.01 * rng.standard_normal(t.size), 0.05 * rng.standard_normal(t.size)])

runs = {}                       # name -> (response, wall time, solves, evaluations)
def simulate(name, sys, ctrl, inputs):
    ctrl.reset()
    start = time.perf_counter()
    resp = ct.input_output_response(sys, t, inputs)
    runs[name] = (resp, time.perf_counter() - start, ctrl.nsolves, ctrl.nevals)
    return resp

resp = simulate("continuous, junctions", loop, ctrl, np.vstack([r, noise]))


# %%
def sig(resp, name):
    """One output signal of a response, by name."""
    return resp.outputs[resp.output_labels.index(name)]

def angle_label(resp):
    """Legend of the loop's first output: the true angle or the measured one."""
    name = resp.output_labels[0]
    return f"{name} ({'true' if name.endswith('_true') else 'measured, noise included'})"

def plot_loop(resp, title):
    fig, ax = plt.subplots(1, 2, figsize=(12, 3.6))
    ax[0].plot(t, r, "k:", label="r (step)")
    ax[0].plot(t, sig(resp, "theta_ref"), "k--", label="theta_ref (filtered)")
    ax[0].plot(t, resp.outputs[0], label=angle_label(resp))
    ax[0].set(xlabel="time t [s]", ylabel="angle [rad]", title=title)
    ax[1].plot(t, sig(resp, "v"), alpha=0.6, label="v (controller)")
    ax[1].plot(t, sig(resp, "tau"), label="tau (after saturation)")
    ax[1].set(xlabel="time t [s]", ylabel="torque [N m]", title="control")
    ax[0].legend(); ax[1].legend()
    plt.tight_layout(); plt.show()

plot_loop(resp, "tracking with noise and saturation")

# %% [markdown]
# ## 3. Reading the diagnostics log back
#
# Every Riccati solve appended one record to `ctrl.log`: the time, the frozen
# state and the pointwise checks.  `as_array()` gives a structured array.
# The integrator evaluates out of time order, so sort first.

# %%
log = ctrl.log.sorted()
table = log.as_array()
print(len(table), "records; columns:", table.dtype.names)
print(log.summary())


# %%
def plot_log(log, resp, title):
    fig, ax = plt.subplots(1, 2, figsize=(12, 3.6))
    ax[0].plot(log.t, log.x[:, 0], ".", ms=2, label="frozen state x[0] of each solve")
    ax[0].plot(t, resp.outputs[0], "k", lw=1, label=angle_label(resp))
    ax[0].set(xlabel="time t [s]", ylabel="angle [rad]", title=title)
    ax[1].semilogy(log.t, log.stabilizability_margin, ".", ms=2,
                   label="stabilizability margin, non-stable modes")
    ax[1].semilogy(log.t, log.min_damping, ".", ms=2, label="closed-loop min damping")
    ax[1].set(xlabel="time t [s]", ylabel="margin / damping [-]", title="pointwise checks")
    ax[0].legend(); ax[1].legend(fontsize=8)
    plt.tight_layout(); plt.show()

plot_log(log, resp, "where the controller solved")

# %% [markdown]
# The margins are relative distances to losing the property (notebook 04).
# The log holds the checks of the default level `'lean'`; level `'full'`
# (`sdrectl.config`) adds the naive rank and the PBH margin of every mode.
# The stabilizability margin only looks at modes that are not asymptotically
# stable: it is infinite (not drawn) while the frozen pendulum is
# asymptotically stable, and finite only where a frozen mode is not, as at
# the upright position itself, where $A(x)$ has an eigenvalue at 0.

# %% [markdown]
# **A trap.** python-control resolves static blocks by fixed-point (Jacobi)
# iteration, starting with every internal signal at zero.  With a summing
# junction between plant and tracker, the tracker is called once with a
# half-propagated input, $x = 0 + \text{noise}$: a state the plant never
# visited.  Each such call costs a Riccati solve.  `ctrl.log` keeps one record
# per accepted time point (the converged evaluation), so these solves do not
# show there; `ctrl.log.raw` has every solve.  (Without noise the
# half-propagated input is exactly $0$, which the solution cache absorbs.)

# %%
raw = ctrl.log.raw.sorted()
# the noise the sensors added at each solve's time (inputs are interpolated linearly)
noise_at = np.column_stack([np.interp(raw.t, t, n) for n in noise])
phantom = np.all(np.abs(raw.x - noise_at) < 1e-9, axis=1)   # x = 0 + noise exactly
print(f"{phantom.sum()} of {len(raw)} solves ({phantom.mean():.0%}) were at phantom states; "
      f"the log has {len(log)} accepted records")


# %% [markdown]
# **Or resolve the signals in order.** `sdrectl.interconnect` takes the
# arguments of `ct.interconnect` and builds the same system, but it evaluates
# each block after the blocks that feed it, re-evaluating a block only where
# its inputs changed: here the sensors before the tracker, so the tracker
# only ever sees finished measurements.  (The one "phantom" solve left is at
# t = 0, where the pendulum really is at rest at x = 0.)

# %%
def phantoms(ctrl):
    """How many of the tracker's solves were at x = 0 + noise, and of how many."""
    raw = ctrl.log.raw.sorted()
    noise_at = np.column_stack([np.interp(raw.t, t, n) for n in noise])
    return int(np.all(np.abs(raw.x - noise_at) < 1e-9, axis=1).sum()), len(raw)

# cold solves: the tracker's answer is then a function of its inputs alone
cold = sdrectl.sdre_tracker(pend, Q=[[100.0]], R=[[1.0]], H=[[1.0, 0.0]],
                            reference_names=["theta_ref"], outputs=["v"],
                            warm_start=False)
joined = {}
for name, join in (("ct.interconnect", ct.interconnect),
                   ("sdrectl.interconnect", sdrectl.interconnect)):
    system = join([pend_true, cold, ref_filter, saturation, *sensors],
                  inputs=["r", "n_theta", "n_omega"],
                  outputs=["theta_true", "theta_ref", "v", "tau"])
    cold.reset()
    joined[name] = (ct.input_output_response(system, t, np.vstack([r, noise])),
                    phantoms(cold))
for name, (_, (bad, total)) in joined.items():
    print(f"{name:20s} {total:5d} solves, {bad:5d} at phantom states")
(a, _), (b, _) = joined.values()
print("the same response, bit for bit:", np.array_equal(a.outputs, b.outputs))

# %% [markdown]
# With the default warm start the tracker's answers also depend on its own
# history, at the 1e-10 level of the warm solves: the phantom solves of
# `ct.interconnect` shift the later answers by that much, and this noisy,
# saturated loop's adaptive integrator magnifies such differences (warm
# against cold solves, through the same `ct.interconnect`, differ by up to
# 0.4 N m in `v`).  Compare joins with cold solves, as here.
#
# **The other fix:** let the block that feeds the tracker compute its outputs from
# its own state and the external inputs only.  Here: fold the sensor into the
# simulated plant.  The plant's outputs are then the measured states, under the
# state names the tracker expects.  (The controller's model `pend` is not
# touched: simulated plant and model are separate objects.)

# %%
def with_sensor_noise(plant):
    """The plant, with outputs = states + noise inputs n_<state>."""
    m = plant.ninputs
    return ct.nlsys(lambda t, x, u, p: plant.updfcn(t, x, u[:m], p),
                    lambda t, x, u, p: x + u[m:],
                    states=plant.state_labels, outputs=plant.state_labels,
                    inputs=plant.input_labels + [f"n_{s}" for s in plant.state_labels],
                    params=plant.params, name=plant.name + "_sensed")

sensed = with_sensor_noise(pend)
loop2 = ct.interconnect([sensed, ctrl, ref_filter, saturation],
                        inputs=["r", "n_theta", "n_omega"],
                        outputs=["theta", "theta_ref", "v", "tau"], name="loop2")
resp2 = simulate("continuous, sensed plant", loop2, ctrl, np.vstack([r, noise]))
plot_log(ctrl.log.sorted(), resp2, "after the fix")

# %% [markdown]
# (`theta` is now the *measured* angle, noise included.)
#
# ## 4. The same loop in discrete time
#
# python-control cannot mix continuous and discrete blocks.
# `sdrectl.discretize(plant, dt)` integrates the plant with RK4 over each
# sample with the input held, as the paper does; the tracker built with
# `dt=` is a discrete-time block whose gain is held between samples.  It still
# solves the *continuous* Riccati equation of its continuous model.  The
# filter is sampled with `ct.sample_system`; static blocks get the same `dt`.

# %%
dt = 0.01
dctrl = sdrectl.sdre_tracker(pend, Q=[[100.0]], R=[[1.0]], H=[[1.0, 0.0]],
                             reference_names=["theta_ref"], outputs=["v"], dt=dt)
dloop = ct.interconnect(
    [sdrectl.discretize(sensed, dt), dctrl, ct.sample_system(ref_filter, dt),
     ct.nlsys(None, saturation.outfcn, inputs=["v"], outputs=["tau"], dt=dt)],
    inputs=["r", "n_theta", "n_omega"], outputs=["theta", "theta_ref", "v", "tau"],
    name="dloop")
dresp = simulate("discrete, dt = 10 ms", dloop, dctrl, np.vstack([r, noise]))
plot_loop(dresp, "discrete-time loop, dt = 10 ms")
print(f"max |theta_discrete - theta_continuous| = {np.abs(dresp.outputs[0] - resp2.outputs[0]).max():.3g} rad")

# %% [markdown]
# ## 5. What the controller costs
#
# `nsolves` counts Riccati solves, `nevals` calls of the control law (cache hits
# included).  Without noise the adaptive integrator takes long steps; with
# noise (an input that kinks every 10 ms) it takes many short ones.  The
# discrete loop solves once per sample, whatever the input.

# %%
simulate("continuous, no noise", loop2, ctrl, np.vstack([r, 0 * noise]))
simulate("discrete, no noise", dloop, dctrl, np.vstack([r, 0 * noise]))

print(f"{'loop':28s} {'wall [s]':>9s} {'solves':>7s} {'evals':>7s} {'solves per sim. s':>18s}")
for name, (_, wall, nsolves, nevals) in runs.items():
    print(f"{name:28s} {wall:9.2f} {nsolves:7d} {nevals:7d} {nsolves / T:18.0f}")

# %% [markdown]
# Notes: the continuous loop's solve count depends on the integrator's
# tolerances and on how smooth the inputs are; the discrete loop's is fixed at
# at most one per sample (a state seen before is a cache hit), plus one at
# the zero state that python-control's first pass feeds in.  With numba
# installed (the `fast` extra) the tracker warm-starts each solve from the
# last solution by default, which makes solves cheaper but not fewer;
# `warm_start=False` forces the cold SLICOT solve.
#
# ## Where next
#
# * [03 The elastic-joint parallel robot](03_elastic_joint_parallel_robot.ipynb):
#   the same building blocks on the paper's 12-state robot.
# * [04 Diagnostics you can trust](04_diagnostics_you_can_trust.ipynb):
#   what the margins in the log mean, and the failure policies.
# * `help(sdrectl.create_sdre_iosystem)` builds a plant–controller loop in one
#   call; `help(sdrectl.discretize)` lists the integrators.
