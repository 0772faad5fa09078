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
# # Measured as it really is: encoders, noise and an SDRE estimator
#
# **What you will learn.** Every earlier tutorial let the controller read the
# robot's whole state exactly: twelve numbers, six of them velocities, with
# no noise.  A real elastic-joint robot has an encoder on each motor, at
# best one on each driven link, and no velocity sensor.  This tutorial
# builds that robot from python-control blocks: encoders as blocks
# (`sdrectl.sensors.sensor`: counts, noise, delay), with the noise as a
# seeded input of the loop; an SDRE estimator (`sdrectl.sdre_estimator`)
# in front of the recommended tracker of `sdrectl compare`; and the three
# sensing set-ups side by side — the exact full state, link and motor
# encoders, motor encoders only — with their estimation errors.  It ends
# with what limits the motor-only robot: how observable the links are
# through the springs, and the bias a 10 % stiffness error leaves.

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
from sdrectl import sensors
from sdrectl.diagnostics import pbh_observability_margins
from sdrectl.paper import compare
from sdrectl.paper.loop import PAPER_DT, make_model, make_plant
from sdrectl.paper.metrics import tracking_errors

QUICK = os.environ.get("SDRECTL_QUICK") == "1"  # set by the test suite: short runs
T_FINAL = 1.0 if QUICK else 10.0
plt.rcParams.update({"figure.dpi": 90, "axes.grid": True})

# %% [markdown]
# ## 1. An encoder is a block
#
# `sdrectl.sensors.sensor(plant, measured, ...)` reads some of a plant's
# outputs by name and returns what an instrument reports.  The robot's
# encoders have 2¹⁷ counts per revolution (4.8e-5 rad per count) and one
# count RMS of white noise; the reading is always a whole number of counts.
# The noise is an *input* of the block, `n[i]`, a standard white sequence
# drawn on the time grid from a seed by `sdrectl.sensors.noise`: the run is
# reproducible, and python-control's repeated evaluations of one time point
# see one value.

# %%
plant = make_plant()
sim_plant = sdrectl.discretize(plant, PAPER_DT, method="rk4", name="plant")
enc = sensors.sensor(sim_plant, compare.SENSING["encoders"],
                     resolution=compare.ENCODER_RESOLUTION,
                     noise_std=compare.ENCODER_NOISE, dt=PAPER_DT,
                     name="encoders")
print("inputs: ", enc.input_labels)
print("outputs:", enc.output_labels)
print(f"one count = {compare.ENCODER_RESOLUTION:.3g} rad; measurement "
      f"error std = sqrt(sigma^2 + q^2/12) = {np.sqrt(enc.variance()[0]):.3g} rad")

# %% [markdown]
# A slow motion of link 1 read by its encoder, and by the same encoder
# without noise: the noise-free reading is a staircase of counts; the
# noise makes it jump between neighbouring counts.

# %%
t = np.arange(201) * PAPER_DT
angle = 2.3 + 2e-4 * np.sin(2 * np.pi * t)
quiet = sensors.sensor(sim_plant, ["theta1"],
                       resolution=compare.ENCODER_RESOLUTION, dt=PAPER_DT)
noisy = sensors.sensor(sim_plant, ["theta1"],
                       resolution=compare.ENCODER_RESOLUTION,
                       noise_std=compare.ENCODER_NOISE, dt=PAPER_DT)
n = sensors.noise(t, noisy, seed=1)
fig, ax = plt.subplots(figsize=(8, 3))
ax.plot(t, (angle - 2.3) * 1e6, "k", label="true angle")
ax.step(t, (quiet.measurement.read(angle[None])[0] - 2.3) * 1e6, where="post",
        label="reading, no noise")
ax.step(t, (noisy.measurement.read(np.vstack([angle, n]))[0] - 2.3) * 1e6,
        where="post", alpha=0.6, label="reading, one count RMS of noise")
ax.set(xlabel="t [s]", ylabel="theta1 - 2.3 [µrad]",
       title="A 17-bit encoder reading a 200 µrad motion")
ax.legend(fontsize=8)
plt.show()

# %% [markdown]
# ## 2. The estimator, and the weights chosen once
#
# The controller needs all twelve states; an estimator reconstructs them
# from the readings and the applied torques.  `sdrectl.sdre_estimator` is
# the nonlinear counterpart of `ct.create_estimator_iosystem`: the same
# arguments, signal names (`xhat[i]`, `P[i,j]`) and state layout, with its
# gain computed from the model's SDC pair at the estimate (or, with
# `jacobian=True`, from its Jacobians: the EKF).  Its model is the
# *controller's* model, 10 % wrong in the model-error case, whose outputs
# are the encoders' readings (`sdrectl.sensors.measured_model`).
#
# The covariances are physical, and the same for every set-up and case
# (`sdrectl.paper.compare.estimator_weights`):
#
# * `RN = diag(σ² + q²/12)`: one count of noise and the rounding;
# * `QN = (2.5 Nm)² I`: a torque the model does not explain, entering like
#   the torques.  The 10 % smaller model explains the motor accelerations
#   of a torque τ as those of τ/0.9, an 11 % torque error: 2.4 Nm at the
#   tracker's RMS torque of 21.7 Nm.

# %%
model = make_model("model-error")
QN, RN, P0 = compare.estimator_weights(enc, model)
print("sqrt(QN) [Nm]:", np.sqrt(np.diag(QN)))
print("sqrt(RN) [rad]:", np.sqrt(np.diag(RN)).round(8))
system, _, _ = compare.build_compare_loop(
    f"{compare.RECOMMENDED}+encoders", "model-error", t_final=0.1)
print([sys.name for sys in system.syslist])
print("loop inputs:", system.input_labels)

# %% [markdown]
# ## 3. Three set-ups side by side
#
# The recommended tracker (`sdre-trajgen-integral-sampled-sat`: trajectory
# feedforward from the model, integral action, sampled-data design, 60 Nm
# saturation) on the paper's model-error case, seeing
#
# * `full`: the exact state (today's `sdrectl compare` row);
# * `encoders`: link and motor encoders, the rest estimated;
# * `motor`: motor encoders only, the links estimated through the springs.
#
# `compare.run_controller` builds each loop from blocks joined by name and
# runs it with `ct.input_output_response`; the encoder noise is drawn from
# `compare.NOISE_SEED`.

# %%
setups = {"full": compare.RECOMMENDED,
          "encoders": f"{compare.RECOMMENDED}+encoders",
          "motor": f"{compare.RECOMMENDED}+motor"}
runs = {}
for label, name in setups.items():
    run, failed = compare.run_controller(name, "model-error", t_final=T_FINAL)
    assert failed is None, failed
    runs[label] = run
    e = tracking_errors(run.pose, run.pose_ref)[:, -1]
    print(f"{label:9s} final e = {e[0]:+.2e} m, {e[1]:+.2e} m, "
          f"{e[2]:+.2e} deg;  peak |u| = "
          f"{np.max(np.abs(run.u)):.1f} Nm")

# %%
fig, axes = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
for label, run in runs.items():
    e = np.abs(tracking_errors(run.pose, run.pose_ref))   # m, m, deg
    for k, ax in enumerate(axes):
        ax.semilogy(run.t, np.maximum(e[k], 1e-12), label=label, lw=1)
for ax, ylabel in zip(axes, ["|e_x| [m]", "|e_y| [m]", "|e_θ| [deg]"]):
    ax.set_ylabel(ylabel)
axes[0].legend(fontsize=8)
axes[0].set_title("Tracking error, model-error case")
axes[-1].set_xlabel("t [s]")
plt.show()

# %% [markdown]
# The estimation error `x̂ − x` of the link angles and rates: with link
# encoders the angles are known to about a count and the rates to a few
# mrad/s; with motor encoders only, the link angles are inferred from the
# motor angles through the springs, and are about twice as noisy.

# %%
fig, axes = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
for label in ("encoders", "motor"):
    run = runs[label]
    err = run.estimate - run.x
    axes[0].semilogy(run.t, np.max(np.abs(err[0:3]), axis=0), label=label)
    axes[1].semilogy(run.t, np.max(np.abs(err[3:6]), axis=0), label=label)
axes[0].axhline(compare.ENCODER_RESOLUTION, color="k", ls=":", lw=1,
                label="one count")
axes[0].set_ylabel("max |θ̂ − θ| [rad]")
axes[1].set_ylabel("max |dθ̂ − dθ| [rad/s]")
axes[0].legend(fontsize=8)
axes[0].set_title("Estimation error of the link side")
axes[-1].set_xlabel("t [s]")
plt.show()

# %% [markdown]
# ## 4. What limits the motor-only robot
#
# **Observability through the springs.** With motor encoders only, the
# link angles reach the measurement through the spring torques
# `k (φ − θ)` alone.  The PBH test (`sdrectl.diagnostics`) measures how
# far each mode of the frozen pair `(C, A(x))` is from unobservable:
# `σ_min([A − λI; C])`, scaled.  Along the run, the motor-only pair is
# observable everywhere: the springs are stiff, and its weakest mode keeps
# a margin within a factor of about 2.5 of the link encoders'.
# Observability is not what limits the motor-only robot.

# %%
def weakest_observability(run, measured, stride=10):
    labels = list(plant.state_labels)
    C = np.eye(12)[[labels.index(m) for m in measured]]
    return np.array([np.min(pbh_observability_margins(model.sdc(x).A, C))
                     for x in run.x[:, ::stride].T])


stride = 10
t_obs = runs["motor"].t[::stride]
fig, ax = plt.subplots(figsize=(8, 3))
for label in ("encoders", "motor"):
    margin = weakest_observability(runs[label], compare.SENSING[label], stride)
    print(f"{label:9s} smallest PBH observability margin along the run: "
          f"{margin.min():.2e}")
    ax.semilogy(t_obs, margin, label=label)
ax.set(xlabel="t [s]", ylabel="smallest PBH margin",
       title="How observable the weakest mode is, along the run")
ax.legend(fontsize=8)
plt.show()

# %% [markdown]
# **The bias of the 10 % model error.**  The estimator's model has
# stiffness, inertias and masses all 10 % small.  On the link side that
# scaling cancels (gravity and spring torques scale together, so the model
# predicts the true static deflection); on the motor side it does not: the
# model needs only `0.9 τ` to hold a deflection that takes `τ`.  Had the
# estimator trusted the motor equation, it would have put the links off by
# `(1/0.9 − 1) τ/k ≈ 0.11 τ/k`.  With the torque uncertainty `QN` it puts
# most of the disagreement into the *motor* angles, which the encoders see,
# and leaves the links, which nothing sees, within about a count.  The mean
# estimation error over the second half of the run, against that bound:

# %%
run = runs["motor"]
half = run.t >= run.t[-1] / 2
err = run.estimate - run.x
k = plant.params["k1"]
print("link-angle bias  [rad]:", err[0:3, half].mean(axis=1).round(7))
print("motor-angle bias [rad]:", err[6:9, half].mean(axis=1).round(7))
print("bound 0.11 tau/k [rad]:",
      ((1 / 0.9 - 1) * np.abs(run.u[:, -1]) / k).round(7))
e = tracking_errors(run.pose, run.pose_ref)[:, half]
print("pose error mean:", e.mean(axis=1).round(7), " std:", e.std(axis=1).round(7))

# %% [markdown]
# On this robot the motor-only set-up is limited by the encoder noise as it
# comes through the springs (its pose noise is about twice that of the
# `encoders` set-up), not by observability and hardly by the model error.
# `sdrectl compare` reports all three set-ups (and the EKF baseline) for
# both cases against the paper's printed figures; `docs/compare/compare.md`
# has the table and `docs/sensing.md` the discussion.
