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
# # SDRE in ten minutes
#
# **What you will learn.** How to write a nonlinear plant in
# *state-dependent coefficient* (SDC) form $\dot x = A(x)\,x + B(x)\,u$ as an
# `sdrectl.SDRESystem`; how an SDRE regulator re-solves the Riccati equation of
# the frozen pair $(A(x), B(x))$ at every state, and why that can beat an LQR
# designed at the origin; and why the SDC form is *not unique*: two exact
# factorizations of the same plant give different gains, trajectories and
# costs, and `check_sdc` tells you whether a factorization is exact at all.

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
# ## 1. A plant in SDC form
#
# The scalar plant $\dot x = x^2 + u$.  Write the drift as $A(x)\,x$ with
# $A(x) = x$.  Passing the true drift `f=` lets `check_sdc` verify
# $A(x)\,x = f(x)$.

# %%
plant = sdrectl.sdresys(
    lambda x, p: [[x[0]]],          # A(x) = x, so that A(x) x = x**2
    lambda x, p: [[1.0]],           # B(x) = 1
    f=lambda x, p: [x[0] ** 2],     # the true drift, for check_sdc
    states=["x"], inputs=["u"], name="quadratic")
print(plant)
print("A(2) =", plant.sdc([2.0]).A, "   check_sdc(2) =", plant.check_sdc([2.0]))

# %% [markdown]
# ## 2. SDRE next to an LQR designed at the origin
#
# With $Q = R = 1$ the frozen Riccati equation $2a\,p - p^2 + 1 = 0$ at
# $a = A(x) = x$ gives $p = x + \sqrt{x^2+1}$, so the SDRE law is
# $u = -(x + \sqrt{x^2+1})\,x$.  The LQR designed at the origin sees
# $A(0) = 0$ and gives $u = -x$.

# %%
Q, R = [[1.0]], [[1.0]]
sdre = sdrectl.sdre_regulator(plant, Q, R)
print("SDRE block: u(2) =", sdre.control([2.0])[0],
      "  closed form:", -(2.0 + np.sqrt(2.0**2 + 1)) * 2.0)

A0, B0, _ = plant.sdc([0.0])
K_lqr, _, _ = ct.lqr(A0, B0, Q, R)
lqr = ct.nlsys(None, lambda t, x, u, p: -K_lqr @ u,
               inputs=["x"], outputs=["u"], name="lqr")
print("LQR gain designed at x = 0:", K_lqr)


# %% [markdown]
# Both controllers are python-control blocks whose input is named like the
# plant's state and whose output is named like the plant's input, so
# `ct.interconnect` joins them by name.  The LQR closed loop is
# $\dot x = x^2 - x$: it converges only for $x_0 < 1$ and escapes to infinity at
# $t = \ln\frac{x_0}{x_0-1}$ otherwise.

# %%
def regulate(ctrl, x0, T=2.8):
    loop = ct.interconnect([plant, ctrl], outputs=["x", "u"])
    return ct.input_output_response(loop, np.linspace(0, T, 281), initial_state=[x0])

x0s = [0.5, 1.05]
runs = {(c.name, x0): regulate(c, x0) for c in (sdre, lqr) for x0 in x0s}
print(f"LQR from x0 = 1.05 escapes at t = {np.log(1.05 / 0.05):.2f} s")

# %%
xs = np.linspace(0, 3, 61)
K_sdre = [sdrectl.care(*plant.sdc([x])[:2], Q, R).K[0, 0] for x in xs]

fig, ax = plt.subplots(1, 3, figsize=(13, 3.6))
for (name, x0), r in runs.items():
    style = dict(ls="-" if name == "sdre_regulator" else "--",
                 color="C0" if x0 == x0s[0] else "C3")
    label = f"{'SDRE' if name == 'sdre_regulator' else 'LQR'}, x0 = {x0}"
    ax[0].plot(r.time, r.outputs[0], label=label, **style)
    ax[1].plot(r.time, r.outputs[1], label=label, **style)
ax[0].set(xlabel="time t [s]", ylabel="state x [-]", ylim=(-0.1, 3), title="trajectories")
ax[1].set(xlabel="time t [s]", ylabel="control u [-]", ylim=(-6, 1), title="control")
ax[2].plot(xs, K_sdre, label="SDRE gain K(x) = x + sqrt(x^2 + 1)")
ax[2].axhline(K_lqr[0, 0], ls="--", color="k", label="LQR gain K(0)")
ax[2].set(xlabel="state x [-]", ylabel="feedback gain K [-]", title="gain")
for a in ax:
    a.legend(fontsize=8)
plt.tight_layout(); plt.show()

# %% [markdown]
# Near the origin $A(x) \approx A(0)$ and the two laws coincide: the SDRE *is*
# the LQR there.  Away from it the SDRE gain grows with $x$ and cancels the
# destabilizing $x^2$; its closed loop $\dot x = -x\sqrt{1+x^2}$ is globally
# stable.  The price: one Riccati solve per state the integrator visits.

# %%
print(f"SDRE: {sdre.nsolves} Riccati solves for {sdre.nevals} evaluations in the runs above")
print(sdre.log.summary()["all_ok"], "= every solve passed its pointwise checks")

# %% [markdown]
# ## 3. The SDC form is not unique
#
# For a *scalar* plant it is: $a(x) = f(x)/x$ for $x \ne 0$, so $x^2 = x\cdot x$
# is the only factorization.  A plausible-looking alternative such as
# $A(x) = 2x$ (the derivative, not the quotient) is simply wrong, and
# `check_sdc` says so:

# %%
wrong = sdrectl.sdresys(lambda x, p: [[2 * x[0]]], lambda x, p: [[1.0]],
                        f=lambda x, p: [x[0] ** 2], states=["x"], inputs=["u"])
print("A(x) = 2x:  max |A(x)x - f(x)| at x = 3:", wrong.check_sdc([3.0]))

# %% [markdown]
# With two or more states there are infinitely many exact factorizations: if
# $A_1(x)\,x = f(x)$, so does $A_1(x) + N(x)$ for any $N$ with $N(x)\,x = 0$,
# and so does every blend $\alpha A_1 + (1-\alpha) A_2$ of two exact ones.
#
# Take the Van der Pol oscillator with a force input,
# $\dot x_1 = x_2$, $\dot x_2 = -x_1 + \mu(1 - x_1^2)\,x_2 + u$.  The term
# $\mu x_1^2 x_2$ can be read as $(\mu x_1^2)\cdot x_2$, a state-dependent
# **damping** (column 2 of $A$), or as $(\mu x_1 x_2)\cdot x_1$, a
# state-dependent **stiffness** (column 1).

# %%
mu = 1.0

def vdp_f(x, p):
    return [x[1], -x[0] + mu * (1 - x[0] ** 2) * x[1]]

def A1(x, p):   # mu x1^2 x2 = (mu x1^2) * x2: a damping term
    return [[0, 1], [-1, mu * (1 - x[0] ** 2)]]

def A2(x, p):   # mu x1^2 x2 = (mu x1 x2) * x1: a stiffness term
    return [[0, 1], [-1 - mu * x[0] * x[1], mu]]

def vdp(A, name):
    return sdrectl.sdresys(A, lambda x, p: [[0.0], [1.0]], f=vdp_f,
                           states=["x1", "x2"], inputs=["u"], name=name)

vdp1, vdp2 = vdp(A1, "vdp_A1"), vdp(A2, "vdp_A2")
samples = np.random.default_rng(1).uniform(-5, 5, size=(1000, 2))
for sys in (vdp1, vdp2):
    err = max(sys.check_sdc(x) for x in samples)
    print(f"{sys.name}: max |A(x)x - f(x)| over 1000 random states = {err:.1e}")

# %% [markdown]
# Both are exact.  At the same state they are different matrices, so the frozen
# Riccati equations and the gains differ:

# %%
Qv, Rv = np.eye(2), [[1.0]]
x0 = np.array([-4.0, 4.0])
for sys in (vdp1, vdp2):
    A, B, _ = sys.sdc(x0)
    sol = sdrectl.care(A, B, Qv, Rv)
    print(f"{sys.name}: A(x0) = {A.tolist()}  K(x0) = {sol.K.round(3).tolist()}"
          f"  u(x0) = {(-sol.K @ x0)[0]:.3g}")

# %% [markdown]
# The simulated plant is the same in both runs; only the controller's model
# (its factorization) differs.  The cost is
# $J = \int_0^T x^\top Q x + u^\top R u \,dt$.

# %%
T_vdp = 10.0
t_vdp = np.linspace(0, T_vdp, 1001)

def run_vdp(model):
    ctrl = sdrectl.sdre_regulator(model, Qv, Rv)
    loop = ct.interconnect([vdp1, ctrl], outputs=["x1", "x2", "u"])
    r = ct.input_output_response(loop, t_vdp, initial_state=x0)
    x, u = r.outputs[:2], r.outputs[2]
    J = np.trapezoid(np.sum(x * (Qv @ x), axis=0) + Rv[0][0] * u ** 2, r.time)
    return r, J, ctrl

vdp_runs = {m.name: run_vdp(m) for m in (vdp1, vdp2)}
for name, (r, J, ctrl) in vdp_runs.items():
    print(f"{name}: cost J = {J:8.2f}   max |u| = {np.abs(r.outputs[2]).max():6.2f}"
          f"   Riccati solves = {ctrl.nsolves}")

# %%
fig, ax = plt.subplots(1, 2, figsize=(11, 3.8))
for name, (r, J, _) in vdp_runs.items():
    ax[0].plot(r.outputs[0], r.outputs[1], label=f"{name} (J = {J:.1f})")
    ax[1].plot(r.time, r.outputs[2], label=name)
ax[0].plot(*x0, "ko", label="x0")
ax[0].set(xlabel="position x1 [-]", ylabel="velocity x2 [-]", title="phase plane")
ax[1].set(xlabel="time t [s]", ylabel="control u [-]", title="control")
ax[0].legend(); ax[1].legend()
plt.tight_layout(); plt.show()

# %% [markdown]
# Every blend $A_\alpha = \alpha A_1 + (1-\alpha) A_2$ is exact as well, so the
# factorization is a design parameter you can tune:

# %%
alphas = np.linspace(0, 1, 3 if QUICK else 11)
costs = []
for a in alphas:
    blend = vdp(lambda x, p, a=a: a * np.array(A1(x, p)) + (1 - a) * np.array(A2(x, p)),
                f"blend_{round(100 * a)}")
    assert blend.check_sdc(x0) < 1e-12
    costs.append(run_vdp(blend)[1])

plt.figure(figsize=(5, 3.2))
plt.semilogy(alphas, costs, "o-")
plt.xlabel("blend alpha [-]  (0: A2 stiffness, 1: A1 damping)")
plt.ylabel("cost J [-]")
plt.title("cost of the SDRE regulator from x0 = (-4, 4)")
plt.tight_layout(); plt.show()

# %% [markdown]
# Why the damping reading wins here: at $x_0 = (-4, 4)$, $A_1$ shows the
# controller a plant that is already heavily damped ($A_{22} = \mu(1-x_1^2)$),
# so the Riccati solution leaves it alone.  $A_2$ hides the same physics in a
# "stiffness" $-1-\mu x_1 x_2$ that is *positive* (unstable) at $x_0$, and the
# frozen model asks for a large control to fight it.  Rule of thumb: put each
# nonlinear term where it has physical meaning, check it with `check_sdc`, and
# check that $(A(x), B(x))$ stays stabilizable along the way (notebook 04).
#
# ## 4. Let sdrectl factor it for you
#
# If your plant is already a python-control system whose update function is
# control-affine, $f(x, u) = a(x) + b(x)\,u$, `sdrectl.sdresys_from_nlsys`
# writes the SDC form for you: the *mean-value* factorization
# $A(x) = \int_0^1 \frac{\partial a}{\partial x}(s\,x)\,ds$, which satisfies
# $A(x)\,x = a(x)$ by the fundamental theorem of calculus (the docs page
# *Automatic SDC factorization* has the details, and the case of an
# equilibrium other than the origin).  Your NumPy code is used as it is.  For
# a pendulum, the mean of $\cos$ over $[0, \theta]$ is $\sin\theta/\theta$:
# the hand-made sinc form.

# %%
def pendulum_update(t, x, u, params):
    return [x[1], -np.sin(x[0]) + u[0]]

pend = sdrectl.sdresys_from_nlsys(ct.nlsys(
    pendulum_update, states=["theta", "omega"], inputs=["tau"], name="pendulum"))
gap = max(abs(pend.sdc([th, 0.0]).A[1, 0] + np.sinc(th / np.pi))
          for th in np.linspace(-3, 3, 61))
print(f"automatic A21(theta) against the hand-made -sinc(theta): max difference {gap:.1e}")

# %% [markdown]
# For the Van der Pol oscillator the mean value splits $\mu x_1^2 x_2$ between
# its factors: one third "damping" and two thirds "stiffness", which is
# exactly the blend $\alpha = 1/3$ of $A_1$ and $A_2$.  It is a sound default,
# not the best choice: the blends above cost more or less.

# %%
def vdp_update(t, x, u, params):
    return [x[1], -x[0] + mu * (1 - x[0] ** 2) * x[1] + u[0]]

vdp_auto = sdrectl.sdresys_from_nlsys(ct.nlsys(
    vdp_update, states=["x1", "x2"], inputs=["u"], name="vdp_auto"))
blend_third = np.array(A1(x0, None)) / 3 + 2 * np.array(A2(x0, None)) / 3
print("A_auto(x0) =", vdp_auto.sdc(x0).A.round(6).tolist(),
      "  blend alpha = 1/3:", blend_third.round(6).tolist())
J_auto = run_vdp(vdp_auto)[1]
print(f"cost of the automatic factorization J = {J_auto:.2f}; "
      f"the blends above: {min(costs):.2f} to {max(costs):.2f}")

# %% [markdown]
# ## Where next
#
# * [02 Composing with python-control](02_composing_with_python_control.ipynb):
#   the SDRE tracker in a block diagram with a reference filter, saturation,
#   noise, and a discrete-time loop.
# * [03 The elastic-joint parallel robot](03_elastic_joint_parallel_robot.ipynb):
#   the paper's 2-RRR manipulator, reproduced.
# * [04 Diagnostics you can trust](04_diagnostics_you_can_trust.ipynb):
#   controllability along a trajectory, and what happens when it is lost.
# * API: `help(sdrectl.SDRESystem)`, `help(sdrectl.sdre_regulator)`,
#   `help(sdrectl.sdresys_from_nlsys)`.
