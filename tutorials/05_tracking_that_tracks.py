# ---
# jupyter:
#   jupytext:
#     formats: ipynb,py:percent
#     text_representation:
#       extension: .py
#       format_name: percent
#       format_version: '1.3'
#       jupytext_version: 1.19.8
#   kernelspec:
#     display_name: Python 3
#     language: python
#     name: python3
# ---

# %% [markdown]
# # Tracking that tracks: feedforward and integral action on the robot
#
# **What you will learn.** Why the paper's SDRE tracker (Eqs. 50–52) settles
# with an offset; how to build, from python-control blocks, the tracker that
# `sdrectl compare` recommends: a trajectory generator that inverts the
# elastic-joint model (`sdrectl.paper.paper_feedforward`), the SDRE law
# `u = u_d − K(x)(x − x_d)` with integral action on the joint angles
# (`sdrectl.sdre_tracker(..., feedfwd_pattern='trajgen', integral_action=C)`),
# and the paper's 0.01 s RK4 sample-and-hold plant; and how it does against
# the paper's tracker on the paper's model-error case.

# %%
import os
# SDRE solves thousands of tiny Riccati equations; BLAS threads only add
# overhead on matrices this small (set before numpy is first imported).
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
# %matplotlib inline
import numpy as np
import matplotlib.pyplot as plt
import control as ct
import sdrectl
from sdrectl.paper import (PAPER_DT, make_model, make_plant, paper_feedforward,
                           weights)
from sdrectl.paper.loop import initial_state
from sdrectl.paper.metrics import tracking_errors
from sdrectl.paper.reference import reference_pose
from sdrectl.plants import feedforward_block

QUICK = os.environ.get("SDRECTL_QUICK") == "1"  # set by the test suite: short runs
T_FINAL = 2.0 if QUICK else 10.0
plt.rcParams.update({"figure.dpi": 90, "axes.grid": True})

# %% [markdown]
# ## 1. Why the paper's tracker stops short
#
# Eqs. (50)–(52) give `u = −K(x) x + G(x) z`.  At rest the loop settles where
# `A(x) x + B(x) u(x, z) = 0`, and for a robot holding its pose against
# gravity that point is not `y = z`: the law has no term that knows how much
# torque holding the pose takes.  A pendulum shows it: the same tracker
# with and without integral action, told to hold θ = π/2.

# %%
pend = sdrectl.sdresys(
    lambda x, p: [[0, 1], [-np.sinc(x[0] / np.pi), -0.1]],
    lambda x, p: [[0], [1]], states=["theta", "omega"], inputs=["tau"],
    name="pend")
t = np.linspace(0, 20, 401)
for label, ctrl in [
        ("refgain (paper)", sdrectl.sdre_tracker(pend, 100.0, 1.0, H=[[1.0, 0.0]])),
        ("refgain + integral", sdrectl.sdre_tracker(
            pend, np.diag([100.0, 100.0]), 1.0, H=[[1.0, 0.0]],
            integral_action=[[1.0, 0.0]]))]:
    loop = ct.interconnect([pend, ctrl], inputs=["r[0]"], outputs=["theta"])
    theta = ct.input_output_response(loop, t, np.pi / 2).outputs
    print(f"{label:20s} final error {np.pi / 2 - theta[-1]: .2e} rad")

# %% [markdown]
# ## 2. The blocks of the recommended loop
#
# * **plant**: the elastic 2-RRR with the paper's parameters, discretized the
#   way the paper simulates it: RK4 at 0.01 s with the torque held.
# * **model**: what the controller believes; here the paper's model-error
#   case, every inertia, stiffness and damping 10 % smaller.
# * **trajgen**: `x_d(t) = [q_p, q̇_p, φ, φ̇]` and `u_d(t)` from the inverse
#   dynamics of the *model* along the paper's reference (Eqs. 104–107):
#   inverse kinematics, the link torque of Eq. (22), the transmission
#   equation integrated for `φ`, and the rotor equation for the torque,
#   averaged over each held sample.  It is 10 % wrong here, on purpose.
# * **controller**: `u = u_d − K(x)(x − x_d) − K_I x_I`, with `K` from the
#   Riccati equation of the frozen, integrator-augmented SDC pair at every
#   sample, `x_I = ∫(q_p − q_pd)`.  The design is *sampled-data*: the frozen
#   pair is discretized for the zero-order hold of the 0.01 s sample before
#   the discrete Riccati equation is solved, which keeps high gains stable
#   under the hold.
# * **saturation**: the torque is limited to ±60 Nm; the controller knows the
#   limits (`u_limits`) and stops its integrators while they would push a
#   saturated torque further (anti-windup).
#
# They are joined by signal name: the feedforward block's outputs
# `xd[i]`, `ud[i]` are the controller's inputs, as in
# `ct.create_statefbk_iosystem`; the controller's outputs `tau1_cmd` ... feed
# the saturation, whose outputs `tau1` ... feed the plant.

# %%
case = "model-error"
plant = make_plant()
model = make_model(case)
sim_plant = sdrectl.discretize(plant, PAPER_DT, method="rk4", name="plant")
t = np.arange(int(round(T_FINAL / PAPER_DT)) + 1) * PAPER_DT
xd, ud = paper_feedforward(model, t, sampling="zoh")
trajgen = feedforward_block(t, xd, ud, dt=PAPER_DT, name="trajgen")

# The weights and the limit of the recommended controller, as
# `sdrectl compare` sets them (`sdrectl.paper.compare.SPECS`):
from sdrectl.paper.compare import RECOMMENDED, SPECS
q_factor, q_integral, u_max = 100.0, 1e6, 60.0
spec = SPECS[RECOMMENDED]
assert (q_factor, q_integral, u_max) == (spec["q_factor"], spec["q_integral"],
                                         spec["u_max"])
Q, R = weights(case)                              # the paper's Q and R of this case
Qa = np.block([[q_factor * Q, np.zeros((6, 3))],
               [np.zeros((3, 6)), q_integral * np.eye(3)]])
C = np.hstack([np.eye(3), np.zeros((3, 9))])      # integrate the joint-angle errors
H = np.hstack([np.eye(6), np.zeros((6, 6))])      # weigh [q_p, q̇_p] as the paper does
print(f"{RECOMMENDED}: Q = {q_factor:g} × the paper's on [q_p, q̇_p], "
      f"{q_integral:g} on each integral, R = the paper's, |u| ≤ {u_max:g} Nm")
commands = [f"{name}_cmd" for name in plant.input_labels]
controller = sdrectl.sdre_tracker(
    model, Qa, R, H=H, feedfwd_pattern="trajgen", integral_action=C,
    design="sampled", dt=PAPER_DT, u_limits=(-u_max, u_max),
    outputs=commands, name="controller")
saturation = ct.nlsys(None, lambda t, x, u, p: np.clip(u, -u_max, u_max),
                      inputs=commands, outputs=list(plant.input_labels),
                      dt=PAPER_DT, name="saturation")
print(controller)

# %% [markdown]
# The loop's state is the plant's 12 states (`q_p`, `q̇_p`, `φ`, `φ̇`) followed
# by the controller's own: the three integrators `xI[0..2]` of the
# joint-angle errors that `integral_action=C` adds.  The paper's initial
# state covers the plant; the integrators start empty, hence the
# `np.zeros(3)` appended to it.

# %%
loop = ct.interconnect([sim_plant, trajgen, controller, saturation],
                       outputs=list(plant.state_labels) + list(plant.input_labels),
                       name="recommended")
x0 = initial_state(plant)          # the paper's start: 135°, 85°, −90°, at rest
xI0 = np.zeros(3)                  # the controller's integrators start at zero
resp = ct.input_output_response(loop, t, initial_state=np.concatenate([x0, xI0]))
x, u = resp.outputs[:12], resp.outputs[12:]

# %% [markdown]
# ## 3. Against the paper's tracker
#
# The same plant, model and initial state with the paper's tracker, run by
# `sdrectl.paper.simulate` (the loop `sdrectl reproduce` runs).

# %%
from sdrectl.paper import simulate
paper_run = simulate(case, t_final=T_FINAL)
pose_ref = reference_pose(t)
e_ours = tracking_errors(np.column_stack([plant.task_pose(xi) for xi in x.T]), pose_ref)
e_paper = tracking_errors(paper_run.pose, paper_run.pose_ref)

fig, axes = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
for ax, k, unit in zip(axes, range(3), ["x_P [m]", "y_P [m]", "θ135 [deg]"]):
    ax.semilogy(t, np.abs(e_paper[k]) + 1e-16, label="paper's tracker (Eqs. 50–52)")
    ax.semilogy(t, np.abs(e_ours[k]) + 1e-16, label=RECOMMENDED)
    ax.set_ylabel(f"|e| {unit}")
axes[0].legend()
axes[-1].set_xlabel("t [s]")
fig.suptitle("Tracking error, model-error case (log scale)")
plt.show()

for label, e in (("paper's tracker", e_paper), (RECOMMENDED, e_ours)):
    print(f"{label:34s} final error x, y, θ: {e[0, -1]: .2e} m {e[1, -1]: .2e} m "
          f"{e[2, -1]: .2e} deg")
print(f"peak torque: ours {np.abs(u).max():.1f} Nm, paper's tracker "
      f"{np.abs(paper_run.u).max():.1f} Nm")

# %% [markdown]
# ## 4. What the controller checked along the way
#
# Every sample solved one Riccati equation of the 15-state augmented pair and
# checked it pointwise: `controller.log` holds one record per sample.

# %%
print(controller.log.summary())

# %% [markdown]
# The summary counts the records whose smallest closed-loop damping ratio is
# below `damping_tol` (default 0.05): about a quarter of the 10 s run, all of
# the test suite's short run.  In the log's table those records have
# `lightly_damped = True`:

# %%
records = controller.log.as_array()
print(f"{int(records['lightly_damped'].sum())} of {len(records)} records "
      f"lightly damped; smallest closed-loop damping ratio "
      f"{np.nanmin(records['min_damping']):.3f}")

# %% [markdown]
# The smallest damping ratio, about 0.04, belongs to an elastic mode of the
# transmissions near 90 rad/s, which the plant itself damps hardly at all
# (ζ ≈ 3e-4 in the frozen `A(x)` of the model); the controller raises its
# damping a hundredfold but not to 0.05.  The flag is a warning, not a
# failed check (`ok` stays True), and the paper's tracker leaves the same
# modes far less damped (ζ ≈ 0.003).

# %% [markdown]
# ## Where next
#
# * `sdrectl compare --out compare` runs every controller (the paper's, the
#   SDRE variants, an LQR designed once and a motor-side PD) on both cases and
#   writes the tables that the documentation's *The paper, reproduced* page
#   quotes (*Beyond the paper*).
# * Tutorial 02 explains the `interconnect` passes behind the log's
#   "accepted time points"; tutorial 04 what the margins mean.
