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
# # Diagnostics you can trust
#
# **What you will learn.** An SDRE controller solves a Riccati equation for
# the frozen pair $(A(x), B(x))$ at every state, and that only makes sense if
# the pair is stabilizable.  You will meet the tests in `sdrectl.diagnostics`
# (`naive_controllability_rank`, `controllability_staircase`, `pbh_margins`,
# `stabilizability`, `pointwise_diagnostics`), see why the textbook rank of
# $[B\ AB \cdots A^{n-1}B]$ calls the paper's perfectly controllable 12-state
# robot uncontrollable, read the sound tests along a closed-loop trajectory,
# and watch what happens as the robot approaches a drive singularity: the
# shrinking margin, the warning on the `sdrectl` logger, the log entry, and
# the three failure policies `on_failure='raise' | 'hold' | 'warn'`.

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
import logging
import warnings
from sdrectl import diagnostics as dg
from sdrectl.plants import elastic_2rrr

# %% [markdown]
# ## 1. Four questions about a frozen pair
#
# * `naive_controllability_rank(A, B)`: `matrix_rank` of the Krylov matrix,
#   the textbook test (for comparison only);
# * `controllability_staircase(A, B)`: dimension of the controllable subspace
#   by orthogonal reduction (SLICOT `AB01ND`), backward stable;
# * `pbh_margins(A, B)`: for each eigenvalue $\lambda$,
#   $\sigma_{\min}([A-\lambda I,\ B]) / \|[A,\ B]\|_2$, the relative distance
#   to making that mode uncontrollable.  By default (`balance=True`) it is
#   the larger of the margins of two pairs equivalent to $(A, B)$: the
#   *normalised* pair ($B$ scaled to the norm of $A$, which takes the units
#   of the input out) and its *balancing* (a diagonal similarity, which
#   takes the units of the states out); neither can invent a rank drop, and
#   `balance=False` gives the raw margin;
# * `stabilizability(A, B)`: the smallest PBH margin over the modes that are
#   not asymptotically stable, compared with `PBH_MARGIN_TOL`.
#
# A diagonal pair with eigenvalues 1…12 is controllable (distinct
# eigenvalues, every mode touched by $B$), yet the naive rank already fails:

# %%
A = np.diag(np.arange(1.0, 13.0))
B = np.ones((12, 1))
print("naive rank:", dg.naive_controllability_rank(A, B),
      "| staircase:", dg.controllability_staircase(A, B),
      "| smallest PBH margin:", f"{dg.pbh_margins(A, B).min():.3g}")

# %% [markdown]
# Controllable and stabilizable are different questions.  Below, the mode at
# $-1$ is not touched by $B$ (margin 0, staircase dimension 1), but it is
# stable, so the pair is stabilizable and the Riccati equation is solvable.
# Flip the signs and it is not.

# %%
B2 = [[0.0], [1.0]]
for A2 in (np.diag([-1.0, 2.0]), np.diag([1.0, -2.0])):
    print(f"eig {np.diag(A2)}: staircase {dg.controllability_staircase(A2, B2)}, "
          f"PBH margins {dg.pbh_margins(A2, B2, np.diag(A2)).round(3)}, "
          f"stabilizable {dg.stabilizability(A2, B2)}")

# %% [markdown]
# `pointwise_diagnostics` runs all of them (plus detectability of
# $(Q^{1/2}, A)$, the Riccati residual and the closed-loop damping when given
# the solution).  Its `ok` is what the controllers check at every solve, and
# `failed_checks()` says why it is False:

# %%
d = dg.pointwise_diagnostics(np.diag([1.0, -2.0]), B2, np.eye(2))
print("ok:", d.ok, "|", d.failed_checks())

# %% [markdown]
# ## 2. Why the naive rank misleads on the 12-state robot
#
# The paper's elastic-joint 2-RRR at its initial configuration
# (notebook 03 builds and draws it):

# %%
# cond_max lifted far above its default so that section 4 can walk right up
# to the drive singularity; the end of section 4 shows the guard at work.
robot = elastic_2rrr(cond_max=1e12)
x0 = robot.initial_state()
A, B, _ = robot.sdc(x0)
krylov = ct.ctrb(A, B)                                  # [B, AB, ..., A^11 B]
sv = np.linalg.svd(krylov, compute_uv=False)
rank_tol = sv.max() * max(krylov.shape) * np.finfo(float).eps   # matrix_rank's default
eigs = np.linalg.eigvals(A)
margins = dg.pbh_margins(A, B, eigs)

print(f"singular values of the Krylov matrix: {sv.max():.1e} ... {sv.min():.1e}")
print("numpy matrix_rank:", np.linalg.matrix_rank(krylov),
      "| naive_controllability_rank:", dg.naive_controllability_rank(A, B))
print("staircase dimension:", dg.controllability_staircase(A, B))
print(f"smallest PBH margin: {margins.min():.2e} (threshold {dg.PBH_MARGIN_TOL:g})")
print("stabilizable, margin:", dg.stabilizability(A, B))

# %%
fig, ax = plt.subplots(1, 2, figsize=(12, 3.6))
ax[0].semilogy(np.arange(1, 13), sv, "o")
ax[0].axhline(rank_tol, color="C3", ls="--", label="matrix_rank threshold")
ax[0].set(xlabel="index i", ylabel="singular value sigma_i [-]",
          title="Krylov matrix [B AB ... A^11 B]")
ax[1].semilogy(np.abs(eigs), margins, "o")
ax[1].axhline(dg.PBH_MARGIN_TOL, color="C3", ls="--", label="PBH_MARGIN_TOL")
ax[1].set(xlabel="mode frequency |lambda| [rad/s]", ylabel="scaled PBH margin [-]",
          title="PBH margin of every mode")
ax[0].legend(); ax[1].legend()
plt.tight_layout(); plt.show()

# %% [markdown]
# The columns $A^k B$ grow like $|\lambda_{\max}|^k$: the elastic modes near
# 140 rad/s make $A^{11}B$ some twenty decades larger than $B$.
# `matrix_rank` treats every singular value below
# $\sigma_{\max}\cdot n\cdot\varepsilon$ as rounding noise, so it throws away
# the six directions carried by the slow rigid-body modes, which are perfectly
# real.  The staircase never forms powers of $A$; the PBH test asks each mode
# separately.  Both say: controllable.

# %%
blocks = [B]
for _ in range(11):
    blocks.append(A @ blocks[-1])
growth = [np.linalg.norm(b) / np.linalg.norm(B) for b in blocks]
print("||A^k B|| / ||B|| for k = 0, 3, 6, 9, 11:",
      ", ".join(f"{growth[k]:.0e}" for k in (0, 3, 6, 9, 11)))

# %% [markdown]
# ## 3. Along a closed-loop trajectory
#
# The tracker logs these figures at every solve.  The paper's nominal case
# (reproduction API in `sdrectl.paper`; notebook 03) — each record is one
# Riccati solve, one per 10 ms sample.  At its default level `'lean'` the log
# skips the naive rank and the PBH test of the stable modes; the defaults
# registry `sdrectl.config` switches this run to `'full'`, for the comparison:

# %%
from sdrectl.paper.loop import simulate

with sdrectl.config.defaults({"diagnostics.level": "full"}):
    run = simulate("nominal", t_final=1.0 if QUICK else 5.0)
log = run.log
print(log)

# %%
fig, ax = plt.subplots(1, 2, figsize=(12, 3.6))
ax[0].step(log.t, log.controllable_dim, where="post", label="staircase dimension")
ax[0].step(log.t, log.naive_rank, where="post", label="naive Krylov rank")
ax[0].set(xlabel="time t [s]", ylabel="rank [-]", ylim=(0, 13),
          title="controllable subspace along the run")
for col in ("pbh_controllability_margin", "stabilizability_margin", "detectability_margin"):
    ax[1].semilogy(log.t, log[col], label=col)
ax[1].axhline(dg.PBH_MARGIN_TOL, color="C3", ls="--", label="PBH_MARGIN_TOL")
ax[1].set(xlabel="time t [s]", ylabel="scaled margin [-]", title="margins along the run")
ax[0].legend(); ax[1].legend(fontsize=8)
plt.tight_layout(); plt.show()
print(f"max Riccati residual {log.summary()['max_riccati_residual']:.1e}, "
      f"all ok: {log.summary()['all_ok']}")

# %%
print("naive rank over the run:", sorted(set(log.naive_rank.tolist())),
      "| staircase dimension:", sorted(set(log.controllable_dim.tolist())),
      f"| smallest margin / threshold: {log.summary()['min_stabilizability_margin'] / dg.PBH_MARGIN_TOL:.0f}")

# %% [markdown]
# The naive rank calls the robot uncontrollable at every sample; the sound
# tests say controllable at every sample, with margins far above the
# threshold: the smallest stabilizability margin is about 0.05, some
# $5\cdot10^6$ times `PBH_MARGIN_TOL` (the ratio printed above).  That
# figure comes from the balanced pair.  The stiff joints make the rows of
# $[A, B]$ differ by orders of magnitude, and the raw margins
# (`balance=False`, or
# `sdrectl.config.defaults['diagnostics.balance'] = False`) of the same run
# are only about $3\cdot10^{-7}$, 27 times the threshold: a verdict that
# depends on the units of the state.
#
# ## 4. Approaching a drive singularity
#
# The dependent joints $q_s = (\theta_4, \theta_5)$ follow from the loop closure
# through $J_s = \partial\psi/\partial q_s$.  When the links NS and RS become
# collinear, $J_s$ is singular (a *drive singularity*): the actuated joints
# no longer determine the platform's motion.  Starting from the paper's pose
# and opening $\theta_3$, the chain stretches until it cannot close; find that
# limit $\theta_3^*$ by bisection:

# %%
qp0 = np.radians([135.0, 85.0, -90.0])

def assembles(d3):
    try:
        robot.full_configuration(qp0 + [0, 0, d3])
        return True
    except (sdrectl.AssemblyError, sdrectl.SingularConfigurationError):
        return False      # outside the workspace, or too close to the singularity

lo, hi = 0.0, np.radians(30.0)
for _ in range(60):
    lo, hi = ((lo + hi) / 2, hi) if assembles((lo + hi) / 2) else (lo, (lo + hi) / 2)
print(f"theta3* = {np.degrees(qp0[2] + lo):.6f} deg")

def state_at(eps):
    """Robot at rest, theta3 = theta3* - eps [rad], springs unloaded."""
    return robot.initial_state(preload="none", q_p=qp0 + [0, 0, lo - eps])


# %% [markdown]
# Now walk towards it and look at the frozen problem of the tracker (the
# paper's joint-space weights: $y = [q_p, \dot q_p]$,
# $Q = \mathrm{diag}(3\cdot10^4 I_3, I_3)$, $R = I_3$):

# %%
H = np.zeros((6, 12)); H[:3, :3] = np.eye(3); H[3:, 3:6] = np.eye(3)
Q = np.diag([3e4] * 3 + [1.0] * 3); R = np.eye(3)
epsilons, rows = [], []
for eps in np.logspace(-1, -14, 14):
    try:
        x = state_at(eps)
    except sdrectl.SingularConfigurationError as exc:   # the plant's own guard (cond_max)
        print(f"eps = {eps:.0e}: the plant refuses: cond(J_s) = {exc.cond:.2e}")
        break
    A, B, _ = robot.sdc(x)
    try:
        sol = sdrectl.care(A, B, H.T @ Q @ H, R)
    except sdrectl.RiccatiError as exc:                  # care says why
        print(f"eps = {eps:.0e}: no verified solution, cause "
              f"{exc.cause!r}, stabilizability margin "
              f"{exc.details['stabilizability_margin']:.1e}")
        break
    epsilons.append(eps)
    rows.append((robot.drive_condition(robot.full_configuration(x)),
                 dg.stabilizability(A, B)[1], np.linalg.norm(sol.K), sol.residual,
                 dg.controllability_staircase(A, B)))
cond_js, stab_margin, gain, residual, stair = map(np.array, zip(*rows))
slope = lambda y: np.polyfit(np.log(epsilons), np.log(y), 1)[0]
print(f"log-log slopes in eps: cond(J_s) {slope(cond_js):+.2f}, "
      f"stabilizability margin {slope(stab_margin):+.2f}, ||K|| {slope(gain):+.2f}")
print("staircase dimension along the walk:", stair.tolist())
print(f"largest Riccati residual along the walk: {residual.max():.1e}")

# %%
plt.figure(figsize=(6.5, 3.8))
plt.loglog(epsilons, cond_js, "o-", label="cond(J_s)")
plt.loglog(epsilons, stab_margin, "s-", label="stabilizability margin")
plt.loglog(epsilons, gain, "^-", label="||K|| (gain norm, mixed units)")
plt.axhline(dg.PBH_MARGIN_TOL, color="C3", ls="--", label="PBH_MARGIN_TOL")
plt.gca().invert_xaxis()
plt.xlabel("distance to the singularity theta3* - theta3 [rad]")
plt.ylabel("value [-]")
plt.title("approaching the drive singularity")
plt.legend(fontsize=8); plt.tight_layout(); plt.show()

# %% [markdown]
# The condition number of $J_s$ grows like $\varepsilon^{-1/2}$ and the
# stabilizability margin shrinks faster, about like $\varepsilon^{0.7}$ (the
# slopes above); the gain grows with them.  The staircase still reports 12
# and the Riccati residual stays small: a solver that "succeeds" is not
# enough.  The margin is the figure to watch; below `PBH_MARGIN_TOL` the
# frozen pair counts as not stabilizable and the pointwise check fails.
# Closest to the singularity the solvers may miss `rtol` altogether; `care`
# then raises `RiccatiError` and says why (`cause`, with the margin in
# `details`), and the walk stops there.
#
# ### What the user sees: logger, log, policy
#
# Attach a handler to the `sdrectl` logger (it emits a WARNING for every failed
# check), then ask three trackers, one per policy, for the control along the
# walk, exactly as a simulation would.  The reference is the current joint
# position, `z = H x`.

# %%
messages = []
class Collect(logging.Handler):
    def emit(self, record):
        messages.append(record.getMessage())
logger = logging.getLogger("sdrectl")
logger.addHandler(Collect())
logger.propagate = False          # keep this notebook's output tidy

walk = [1e-1, 1e-4, 1e-8, 1e-12]
trackers = {}
for policy in ("raise", "hold", "warn"):
    ctrl = trackers[policy] = sdrectl.sdre_tracker(robot, Q, R, H=H, on_failure=policy)
    for k, eps in enumerate(walk):
        x = state_at(eps)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            try:
                u = ctrl.control(x, H @ x, t=float(k))
                outcome = f"u = {np.round(u, 1)}"
            except sdrectl.RiccatiError as exc:
                outcome = f"RiccatiError ({exc.cause})"
        note = f"  + RuntimeWarning" if caught else ""
        print(f"{policy:5s} eps = {eps:.0e}: {outcome}{note}")

# %%
print("logger 'sdrectl' received:")
for m in dict.fromkeys(messages):     # one line per distinct message
    print("  WARNING", m)
print("\nthe failed record in each tracker's log:")
for policy, ctrl in trackers.items():
    f = ctrl.log.failures()
    print(f"  {policy:5s}: t = {f.t}, ok = {f.ok}, action = {f.action}, cause = {f.cause}, "
          f"stabilizability margin = {f.stabilizability_margin}")

# %% [markdown]
# * `'raise'` (default) stops with `RiccatiError(cause='pointwise_check')`: right
#   for design studies, where you want to know.
# * `'hold'` keeps the last good gain: the check already fails at $10^{-8}$
#   (margin about 9e-9, just below the tolerance), so the controls at $10^{-8}$
#   and $10^{-12}$ are the gain of $10^{-4}$ applied to the new state.  It
#   rides through short excursions; the log says `held`.
# * `'warn'` issues a `RuntimeWarning` and *uses* the dubious solution, with
#   its large gain; the log says `warned`.
#
# ### Beyond `cond_max`: the model refuses
#
# The plant's SDC refuses states where $\mathrm{cond}(J_s)$ exceeds `cond_max`
# (default $10^4$) with a `SingularConfigurationError`.  Lower `cond_max` on the
# controller's model to stop earlier.  The same policies apply: `'raise'`
# re-raises the model's own error, `'hold'` keeps the last good gain.

# %%
cautious = elastic_2rrr(cond_max=1e3)
for policy in ("raise", "hold"):
    ctrl = sdrectl.sdre_tracker(cautious, Q, R, H=H, on_failure=policy)
    for k, eps in enumerate([1e-1, 1e-8]):            # cond(J_s) ~ 4 and ~ 1e4
        x = state_at(eps)
        try:
            u = ctrl.control(x, H @ x, t=float(k))
            outcome = f"u = {np.round(u, 1)}"
        except sdrectl.SingularConfigurationError as exc:
            outcome = f"SingularConfigurationError, cond = {exc.cond:.3g}"
        print(f"{policy:5s} eps = {eps:.0e}: {outcome}")
    print(f"      log: action = {ctrl.log.action}, cause = {ctrl.log.cause}")

# %% [markdown]
# **In practice:** plot `log.stabilizability_margin` of every run; keep
# reference trajectories well inside the workspace (monitor
# `robot.drive_condition`); never decide controllability with a Krylov rank.
#
# ## Where next
#
# * [01 SDRE in ten minutes](01_sdre_in_ten_minutes.ipynb): the SDC choice
#   changes $(A(x), B(x))$, and with it every margin above.
# * [02 Composing with python-control](02_composing_with_python_control.ipynb):
#   reading `ctrl.log` after a simulation.
# * [03 The elastic-joint parallel robot](03_elastic_joint_parallel_robot.ipynb):
#   the paper's cases, whose logs these diagnostics come from.
# * `sdrectl diagnose --case nominal` prints the same figures from the command
#   line; `help(sdrectl.diagnostics)` documents the tolerances.
