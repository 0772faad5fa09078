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
# # Your robot from a URDF: elastic joints, tracking and diagnostics
#
# **What you will learn.** How to turn a robot description (URDF) into an
# sdrectl plant through Pinocchio (`sdrectl.plants.rigid_robot`,
# `sdrectl.plants.elastic_joint_robot`); why its states are counted from an
# equilibrium pose; how to check the model before trusting it; and how to
# track a joint-space motion with the recommended loop of `sdrectl compare`
# (feedforward from the inverse dynamics, the `'trajgen'` SDRE with integral
# action, the sampled-data design, a torque limit), with and without a 10 %
# model error.
#
# This notebook needs Pinocchio: `python -m pip install -e ".[robots]"` in the
# sdrectl checkout.  It loads
# the UR5 of `example-robot-data` when that package is installed (about
# 450 MB), and otherwise the 6-joint arm with UR5-like proportions that the
# test suite ships (`tests/data/arm6.urdf`).

# %%
import os
# SDRE solves many small Riccati equations; BLAS threads only add overhead
# on matrices this small (set before numpy is first imported).
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
import importlib.util
if importlib.util.find_spec("pinocchio") is None:
    raise ModuleNotFoundError(
        "this tutorial needs Pinocchio: run python -m pip install -e "
        "'.[robots]' in the sdrectl checkout")
# %matplotlib inline
from pathlib import Path
import numpy as np
import matplotlib.pyplot as plt
import control as ct
import pinocchio as pin
import sdrectl
from sdrectl.plants import (elastic_joint_robot, feedforward_block, rest_to_rest,
                            robot_feedforward, scaled_robot_model)

QUICK = os.environ.get("SDRECTL_QUICK") == "1"  # set by the test suite: short runs
T_FINAL = 0.5 if QUICK else 3.0
plt.rcParams.update({"figure.dpi": 90, "axes.grid": True})

# %% [markdown]
# ## 1. Load the robot
#
# Any `pinocchio.Model` with revolute or prismatic joints will do; the usual
# way to get one is `pin.buildModelFromUrdf(path)`.

# %%
def find_test_urdf(name="arm6.urdf"):
    for folder in (Path.cwd(), *Path.cwd().parents):
        path = folder / "tests" / "data" / name
        if path.exists():
            return path
    raise FileNotFoundError(f"tests/data/{name} (run this notebook from the repository)")


try:
    import example_robot_data
    model = example_robot_data.load("ur5").model
    source = "the UR5 of example-robot-data"
except ImportError:
    model = pin.buildModelFromUrdf(str(find_test_urdf()))
    source = "the 6-joint test arm (tests/data/arm6.urdf)"
print(f"{source}: {model.nq} joints {list(model.names)[1:]}")

# %% [markdown]
# ## 2. Add elastic joints
#
# Spong's model: each link is driven by its motor through a torsional spring
# `K` (and damper `D`), after a gear of ratio `r`.  The motor's inertia and
# torque are motor-side quantities; sdrectl reflects them through the gear
# (`J = r² J_m`, torque times `r`), and the motor states `theta_<joint>` are
# the motor angles divided by `r`.
#
# **Why the states are counted from an equilibrium.** At `q = 0` this arm
# holds itself out horizontally: gravity pulls, so `x = 0` is not at rest and
# no smooth SDC form `ẋ = A(x) x + B(x) u` exists in physical coordinates.
# The plant is therefore written about a pose `q_e` held at rest (the springs
# preloaded, the motors giving the holding torque): its state is
# `x - x_e`, its input `τ - τ_e`.  Then `A(x) x + B(x) u` is the dynamics
# exactly, the gravity block of `A` is the gravity Jacobian averaged between
# `q_e` and `q` (no division by an angle), and the trajgen tracker, whose law
# uses only `x - x_d` and `u_d`, is unaffected.  We take the start of the
# motion as `q_e`.

# %%
q_start = np.array([0.0, -1.2, 1.0, -1.4, -1.57, 0.0])
q_goal = q_start + np.array([0.6, -0.4, 0.5, 0.3, 0.4, 0.5])
stiffness = np.array([8000.0, 8000.0, 4000.0, 600.0, 600.0, 300.0])   # Nm/rad
motor_inertia = np.array([3e-4, 3e-4, 1.5e-4, 4e-5, 4e-5, 2e-5])      # kg m², motor side
gear = 100.0


def make_arm(model, factor=1.0, name="arm"):
    return elastic_joint_robot(
        scaled_robot_model(model, factor), factor * stiffness, factor * motor_inertia,
        damping=factor * stiffness / 500, gear_ratio=gear, equilibrium=q_start, name=name)


plant = make_arm(model)
print(plant.nstates, "states:", plant.state_labels[:2], "...", plant.state_labels[-1])
print("inputs:", plant.input_labels)
print("holding torque at q_e (motor side) [Nm]:", np.round(plant.equilibrium_input, 4))

# %% [markdown]
# ## 3. Check the model before trusting it
#
# Three checks that take a second: the SDC reproduces the dynamics
# (`check_sdc`), the dynamics agree with Pinocchio's own forward dynamics
# (ABA) fed with the spring torque, and the frozen pair at the equilibrium
# is controllable with elastic modes where we expect them.

# %%
rng = np.random.default_rng(1)
x = 0.3 * rng.standard_normal(plant.nstates)
u = 0.1 * rng.standard_normal(plant.ninputs)
print(f"max |A(x) x - f(x)| = {plant.check_sdc(x):.1e}")
xp, up = plant.to_physical(x, u)
n = plant.njoints
q, v, th, w = np.split(xp, 4)
spring = plant.stiffness * (th - q) + plant.damping * (w - v)
ddq = pin.aba(plant.model, plant.model.createData(), q, v, spring)
print(f"link accelerations vs Pinocchio's ABA: {np.abs(plant.dynamics(0, x, u)[n:2*n] - ddq).max():.1e}")
A, B, _ = plant.sdc(np.zeros(plant.nstates))
print("elastic modes at q_e [rad/s]:", np.round(np.sort(np.abs(np.linalg.eigvals(A).imag))[::2][-6:], 1))
ok, margin = sdrectl.diagnostics.stabilizability(A, B)
print(f"(A, B) at q_e stabilizable: {ok}, PBH margin {margin:.3g}")

# %% [markdown]
# ## 4. The reference and its feedforward
#
# A rest-to-rest motion whose first four derivatives vanish at both ends
# (`rest_to_rest`), inverted through the model (`robot_feedforward`): link
# torque from Pinocchio's RNEA, spring deflections from the transmission
# equation, motor torque from the motor equation, averaged over each held
# sample (`sampling='zoh'`).  With a model error the feedforward is computed
# on the *controller's* model, so it is wrong on purpose.

# %%
DT = 0.01
t = np.arange(int(round(T_FINAL / DT)) + 1) * DT
reference = rest_to_rest(t, q_start, q_goal, duration=2.0, t_start=0.05)


def build_loop(ctrl_model, u_max=1.0):
    xd, ud = robot_feedforward(ctrl_model, t, *reference, sampling="zoh")
    trajgen = feedforward_block(t, xd, ud, dt=DT, name="trajgen")
    H = np.hstack([np.eye(2 * n), np.zeros((2 * n, 2 * n))])        # weigh q, q̇
    C = np.hstack([np.eye(n), np.zeros((n, 3 * n))])                # integrate q errors
    Q = np.diag(np.r_[np.full(n, 1e4), np.full(n, 1e2), np.full(n, 1e5)])
    # the torque limit is on the physical motor torque; the plant's input is
    # counted from the holding torque
    lo = -u_max - ctrl_model.equilibrium_input
    hi = u_max - ctrl_model.equilibrium_input
    commands = [f"{s}_cmd" for s in plant.input_labels]
    ctrl = sdrectl.sdre_tracker(
        ctrl_model, Q, np.eye(n), H=H, feedfwd_pattern="trajgen", integral_action=C,
        design="sampled", dt=DT, u_limits=(lo, hi), outputs=commands, name="controller")
    saturation = ct.nlsys(None, lambda t, x, u, p: np.clip(u, lo, hi), inputs=commands,
                          outputs=list(plant.input_labels), dt=DT, name="saturation")
    sim = sdrectl.discretize(plant, DT, method="rk4", substeps=2, name="plant")
    loop = sdrectl.interconnect([sim, trajgen, ctrl, saturation],
                                outputs=list(plant.state_labels) + list(plant.input_labels))
    return loop, ctrl, xd, ud


# %% [markdown]
# ## 5. Track it, with and without a model error

# %%
runs = {}
for label, factor in (("exact model", 1.0), ("10 % model error", 0.9)):
    ctrl_model = make_arm(model, factor, name="model")
    loop, ctrl, xd, ud = build_loop(ctrl_model)
    resp = ct.input_output_response(loop, t, initial_state=np.zeros(plant.nstates + n))
    x, u = resp.outputs[:plant.nstates], resp.outputs[plant.nstates:]
    runs[label] = (x, u, xd, ctrl)
    e = x[:n] - xd[:n]
    torque = u + plant.equilibrium_input[:, None]
    print(f"{label:18s} max |q - q_d| {np.abs(e).max():.2e} rad, "
          f"final {np.abs(e[:, -1]).max():.2e} rad, peak motor torque "
          f"{np.abs(torque).max():.3f} Nm, {ctrl.nsolves} Riccati solves "
          f"in {t.size} steps")

fig, axes = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
for label, (x, u, xd, ctrl) in runs.items():
    axes[0].semilogy(t, np.abs(x[:n] - xd[:n]).max(axis=0) + 1e-16, label=label)
    axes[1].plot(t, (u + plant.equilibrium_input[:, None]).T)
axes[0].set_ylabel("max |q - q_d| [rad]")
axes[0].legend()
axes[1].set_ylabel("motor torques [Nm]")
axes[-1].set_xlabel("t [s]")
plt.show()

# %% [markdown]
# ## 6. What the controller checked
#
# One Riccati solve per sample (fewer while the robot waits at rest: the
# block's cache answers identical inputs), each checked pointwise.

# %%
print(runs["10 % model error"][3].log.summary())

# %% [markdown]
# ## Your own robot
#
# * `model = pin.buildModelFromUrdf("my_robot.urdf")`; a URDF `continuous`
#   joint becomes a joint with two configuration coordinates, which sdrectl
#   refuses: declare it `revolute` with limits.
# * `plant = elastic_joint_robot(model, K, J_m, gear_ratio=r, equilibrium=q_e)`
#   (or `rigid_robot(model)`), check it as in section 3, and reuse
#   `build_loop`.
# * `docs/robots.md` lists the equations, the state layout and the
#   conventions; `benchmarks/bench_robot.py` measures the cost per step.
