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
# # The elastic-joint parallel robot of the paper
#
# **What you will learn.** How to build the paper's elastic-joint 2-RRR
# manipulator as an SDC plant (`sdrectl.plants.elastic_2rrr`) and draw it from
# its own kinematics; how to run the paper's two simulation cases, nominal and
# model error, with the reproduction API that `sdrectl reproduce` uses
# (`sdrectl.paper`); and how our numbers compare with the printed ones, with an
# honest account of where they differ and why.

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
import sdrectl.paper

QUICK = os.environ.get("SDRECTL_QUICK") == "1"  # set by the test suite: short runs
plt.rcParams.update({"figure.dpi": 90, "axes.grid": True})
from sdrectl.plants import elastic_2rrr, PAPER_INITIAL_QP, PAPER_PRINTED_POSE
from sdrectl.paper import CASES, DEFAULT_READING, READINGS, DEFAULT_T_FINAL, run_case

# %% [markdown]
# ## 1. The plant
#
# Five joint angles $q = (\theta_1, \dots, \theta_5)$, of which $\theta_1,
# \theta_2, \theta_3$ are driven through elastic transmissions; the closure of
# the loop K-M-R-S-N-L fixes $\theta_4, \theta_5$.  The state has 12 entries:
# actuated angles and rates, motor angles $\varphi$ and their rates.

# %%
robot = elastic_2rrr()
p = robot.params
print("states:", robot.state_labels)
print("inputs:", robot.input_labels, "[N m]")
print(f"links a1..a5 = {[p[f'a{i}'] for i in range(1, 6)]} m, base b1 = {p['b1']} m, "
      f"stiffness k = {p['k1']:g} N m/rad, gear ratio r = {p['r1']:g}")

# %% [markdown]
# The paper's initial configuration is $\theta_{1,2,3} = 135°, 85°, -90°$.
# The pose it prints for it does not follow from those angles and its own
# kinematic equations (92)–(94); sdrectl uses the equations:

# %%
q0 = robot.initial_configuration()
pose0 = robot.forward_kinematics(q0)
print("theta4, theta5 from the closure [deg]:", np.degrees(q0[3:]).round(3))
for label, pose in (("computed (Eqs. 92-94)", pose0), ("printed in the paper", PAPER_PRINTED_POSE)):
    print(f"{label:22s}: x_P = {pose[0]:.4f} m, y_P = {pose[1]:.4f} m, "
          f"theta135 = {np.degrees(pose[2]):.2f} deg")


# %% [markdown]
# A sketch of the mechanism from the plant's kinematics: the chains K-M-R and
# L-N-S, and the platform R-S-P.

# %%
def joints(q):
    """Joint and tool positions [m] of the full configuration q (5 angles)."""
    t1, t2, t3, t4, t5 = q
    e = lambda a: np.array([np.cos(a), np.sin(a)])
    K, L = np.zeros(2), np.array([p["b1"], 0.0])
    M = K + p["a1"] * e(t1)
    R = M + p["a3"] * e(t1 + t3)
    N = L + p["a2"] * e(t2)
    S = N + p["a4"] * e(t2 + t4)
    P = R + p["b5"] * e(t1 + t3 + t5 + p["gamma"])
    assert np.allclose(S, R + p["a5"] * e(t1 + t3 + t5))      # the loop closes
    assert np.allclose(P, robot.forward_kinematics(q)[:2])    # same tool point
    return dict(K=K, L=L, M=M, N=N, R=R, S=S, P=P)

def draw(ax, q, alpha=1.0, label=None):
    j = joints(q)
    chain = lambda *names: np.array([j[n] for n in names]).T
    ax.plot(*chain("K", "M", "R"), "o-", color="C0", lw=3, alpha=alpha)
    ax.plot(*chain("L", "N", "S"), "o-", color="C1", lw=3, alpha=alpha)
    ax.fill(*chain("R", "S", "P"), color="0.6", alpha=0.5 * alpha, label=label)
    ax.plot(*j["P"], "k*", ms=10, alpha=alpha)
    return j

fig, ax = plt.subplots(figsize=(5, 5))
for name, xy in draw(ax, q0).items():
    ax.annotate(name, xy, textcoords="offset points", xytext=(6, 4))
ax.plot([0, p["b1"]], [0, 0], "k^", ms=12)
ax.set(xlabel="x [m]", ylabel="y [m]", aspect="equal", title="2-RRR at the initial pose")
plt.show()

# %% [markdown]
# ## 2. The paper's two cases
#
# `sdrectl reproduce` calls `sdrectl.paper.reproduce`, which runs
# `run_case` for each case: the closed loop (the tracker on the controller's
# model, the RK4 sample-and-hold plant at 10 ms, the reference of Eqs.
# (104)–(107)) from the paper's initial configuration, plus a *companion* run
# started on the reference, which defines the settling window.  The nominal
# case uses the plant's own parameters; in the model-error case the controller's
# model has inertia, stiffness and damping 10 % smaller.

# %%
T_FINAL = 2.0 if QUICK else DEFAULT_T_FINAL      # QUICK: a short horizon only
print("reading:", DEFAULT_READING, "-", READINGS[DEFAULT_READING].description)
results = {}
for name, case in CASES.items():
    start = time.perf_counter()
    results[name] = run_case(name, t_final=T_FINAL)      # (entry, run)
    print(f"{case.title}: {T_FINAL:g} s simulated in {time.perf_counter() - start:.1f} s wall")

# %%
fig, axs = plt.subplots(1, 2, figsize=(11, 5))
for ax, (name, (entry, run)) in zip(axs, results.items()):
    draw(ax, robot.full_configuration(run.x[:, 0]), alpha=0.35, label="initial")
    draw(ax, robot.full_configuration(run.x[:, -1]), label=f"final, t = {run.t[-1]:g} s")
    ax.plot(*run.pose_ref[:2], "k--", lw=1, label="reference path of P")
    ax.plot(*run.pose[:2], "C3", lw=1, label="path of P")
    ax.set(xlabel="x [m]", ylabel="y [m]", aspect="equal", title=name)
    ax.legend(fontsize=8, loc="lower left")
plt.tight_layout(); plt.show()


# %% [markdown]
# The time histories, as in the paper's Figs. 2–6 (nominal) and 7–11 (model
# error), plus the tracking error $e = z - y$ on a log scale:

# %%
def plot_case(name, entry, run):
    t, deg = run.t, np.degrees
    fig, ax = plt.subplots(2, 3, figsize=(14, 6.5))
    for i, (label, f) in enumerate((("x_P [m]", 1), ("y_P [m]", 1), ("theta135 [deg]", deg(1)))):
        ax.flat[i].plot(t, f * run.pose_ref[i], "k--", label="reference")
        ax.flat[i].plot(t, f * run.pose[i], label="robot")
        ax.flat[i].set(xlabel="time t [s]", ylabel=label)
        ax.flat[i].legend(fontsize=8)
    err = np.abs(run.pose_ref - run.pose) * np.array([[1], [1], [deg(1)]])
    for e, label in zip(err, ("x_P [m]", "y_P [m]", "theta135 [deg]")):
        ax.flat[3].semilogy(t, e, label=label)
    ax.flat[3].axvline(entry["metrics"]["settling"]["t_settle"], color="k", ls=":",
                       label="settled")
    ax.flat[3].set(xlabel="time t [s]", ylabel="|tracking error| [m or deg]")
    ax.flat[3].legend(fontsize=8)
    for k, (data, label) in enumerate(((deg(run.deflection), "deflection q_p - phi [deg]"),
                                       (run.u, "torque tau [N m]"))):
        for i, row in enumerate(data):
            ax.flat[4 + k].plot(t, row, label=f"joint {i + 1}")
        ax.flat[4 + k].set(xlabel="time t [s]", ylabel=label)
        ax.flat[4 + k].legend(fontsize=8)
    fig.suptitle(CASES[name].title)
    plt.tight_layout(); plt.show()

for name, (entry, run) in results.items():
    plot_case(name, entry, run)

# %% [markdown]
# ## 3. Our numbers beside the paper's
#
# The paper's printed values are `sdrectl.paper.PAPER_RESULTS` (Section 4 of
# the paper).  Ours are computed above by `run_case`, with the definitions of
# `sdrectl.paper.metrics` ("after settling" = after the companion-run
# settling time; errors are signed, $e = z - y$).

# %%
for name, (entry, run) in results.items():
    print(f"{name}  (horizon {run.t[-1]:g} s, settled at t = "
          f"{entry['metrics']['settling']['t_settle']:.2f} s)")
    print(f"  {'quantity':34s} {'unit':>4s} {'ours':>11s} {'paper':>11s} {'ratio':>8s}")
    for row in entry["comparison"]:
        print(f"  {row['quantity']:34s} {row['unit']:>4s} {row['ours']:11.4g} "
              f"{row['paper']:11.4g} {row['ratio']:8.3g}")
    print("  verdict:", entry["verdict"], "\n")
if QUICK:
    print("QUICK run: the horizon is too short for these numbers to mean anything;"
          " run the notebook without SDRECTL_QUICK for the full comparison.")


# %% [markdown]
# **Where they differ, and why.** The verdicts above say how close we get;
# `docs/reproduction.md` holds the full interpretation study.  The main
# reasons, each checked below or there:
#
# 1. *No integral action.* The tracker of Eqs. (50)–(52) leaves an offset at
#    rest and a lag during the motion.  Both shrink as the weight grows, while
#    the start-up torque grows with it: no single weight matches both the
#    printed errors and the printed torque (first table below).
# 2. *What is tracked.* $Q$ is 6×6 but the reference of Eq. (107) has three
#    entries, so the tracked output $y = H(x)\,x$ is not stated.  Joint or task
#    space, radians or degrees (degrees multiply the angular weights by
#    $(180/\pi)^2 \approx 3283$): the readings differ by orders of magnitude,
#    and some drive the robot out of its workspace (second table).
# 3. *The initial pose.* The printed pose does not follow from the printed
#    angles (section 1), so the initial misposition differs.
# 4. *Errata.* Eq. (51) is printed with the wrong sign (with it the robot
#    diverges), the printed Coriolis matrix is incomplete and $G(4,2)$ repeats
#    $G(2,2)$; sdrectl derives them from the Lagrangian.  The code behind the
#    paper's figures differs from its text in at least one place we cannot see.
#
# The spring preload at the start, the rate reference and the unstated
# platform inertia $I_{5zz}$ move the figures by less than 1 % (the study).

# %%
def row(entry, quantity):
    return next(r for r in entry["comparison"] if r["quantity"] == quantity)

base = READINGS[DEFAULT_READING]
print(f"{'Q x':>5s} {'final e_x [m] (ratio)':>24s} {'max e_y [m] (ratio)':>24s} "
      f"{'start-up torque [N m] (ratio)':>30s}")
for k in ((1.0, 30.0) if QUICK else (1.0, 10.0, 30.0, 100.0)):
    entry, _ = run_case("nominal", base.with_(q_scale=k), t_final=T_FINAL)
    cells = [row(entry, q) for q in ("final error, x_P", "max error after settling, y_P",
                                     "peak start-up torque")]
    print(f"{k:5g} " + " ".join(f"{c['ours']:14.3g} ({c['ratio']:7.3g})" for c in cells))

# %%
print(f"{'reading':11s} {'within x2':>9s} {'median factor':>14s} {'worst factor':>13s}")
for reading in READINGS:
    try:
        entry, _ = run_case("nominal", reading, t_final=T_FINAL)
    except sdrectl.SDREError as exc:     # a failed check (on_failure='raise') or divergence
        print(f"{reading:11s} run stopped, {type(exc).__name__}: {str(exc)[:90]}...")
        continue
    c = entry["closeness"]
    print(f"{reading:11s} {c['within_factor_2']:>6d}/{c['n']} {c['median_factor']:14.3g} "
          f"{c['worst_factor']:13.3g}")

# %% [markdown]
# ## Where next
#
# * [04 Diagnostics you can trust](04_diagnostics_you_can_trust.ipynb): why a
#   naive controllability test fails on this robot, and what happens near a
#   drive singularity.
# * [02 Composing with python-control](02_composing_with_python_control.ipynb):
#   the building blocks `sdrectl.paper.build_loop` uses.
# * From the shell: `sdrectl reproduce --out results` writes `metrics.json`,
#   `comparison.md` and the paper-style figures; `sdrectl study` runs the
#   interpretation study.
