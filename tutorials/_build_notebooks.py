"""Write the tutorial notebooks, with no outputs, from the cell lists below.

The ``.ipynb`` files are the product; this script is how they are kept tidy
(short cells, outputs stripped, stable metadata).  Run it from anywhere::

    python tutorials/_build_notebooks.py            # all notebooks
    python tutorials/_build_notebooks.py 01 04      # some of them
    python tutorials/_build_notebooks.py --strip    # only strip outputs of
                                                    # the committed notebooks

Importing this module has no side effects (pytest imports it for doctests).
"""

import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent

KERNEL = {"display_name": "Python 3", "language": "python", "name": "python3"}

# First code cell shared by every notebook.  OPENBLAS_NUM_THREADS must be set
# before numpy is imported (``%matplotlib inline`` imports it).
PREAMBLE = '''\
import os
# SDRE solves thousands of tiny Riccati equations; BLAS threads only add
# overhead on matrices this small (set before numpy is first imported).
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
%matplotlib inline
import time
import numpy as np
import matplotlib.pyplot as plt
import control as ct
import sdrectl

QUICK = os.environ.get("SDRECTL_QUICK") == "1"  # set by the test suite: short runs
plt.rcParams.update({"figure.dpi": 90, "axes.grid": True})'''


# Notebooks using the reproduction API: sdrectl.paper selects matplotlib's
# Agg backend when imported, so import it before %matplotlib inline.
PREAMBLE_PAPER = PREAMBLE.replace(
    "%matplotlib inline",
    "import sdrectl.paper   # before %matplotlib inline: its import selects the Agg backend\n"
    "%matplotlib inline")


def md(text):
    return ("markdown", text.strip("\n"))


def code(text):
    return ("code", text.strip("\n"))


def _notebook(cells):
    import nbformat
    nb = nbformat.v4.new_notebook()
    nb.metadata = {"kernelspec": KERNEL,
                   "language_info": {"name": "python"}}
    for kind, src in cells:
        if kind == "markdown":
            nb.cells.append(nbformat.v4.new_markdown_cell(src))
        else:
            nb.cells.append(nbformat.v4.new_code_cell(src))
    for i, cell in enumerate(nb.cells):      # stable ids: clean diffs
        cell["id"] = f"c{i:02d}"
    return nb


def strip_outputs(path):
    """Remove outputs and execution counts from a notebook in place."""
    import nbformat
    nb = nbformat.read(path, as_version=4)
    for cell in nb.cells:
        if cell.cell_type == "code":
            cell.outputs = []
            cell.execution_count = None
        cell.metadata.pop("execution", None)
    nbformat.write(nb, path)


# ---------------------------------------------------------------- notebook 01

NB01 = [
    md(r"""
# SDRE in ten minutes

**What you will learn.** How to write a nonlinear plant in
*state-dependent coefficient* (SDC) form $\dot x = A(x)\,x + B(x)\,u$ as an
`sdrectl.SDRESystem`; how an SDRE regulator re-solves the Riccati equation of
the frozen pair $(A(x), B(x))$ at every state, and why that can beat an LQR
designed at the origin; and why the SDC form is *not unique*: two exact
factorizations of the same plant give different gains, trajectories and
costs, and `check_sdc` tells you whether a factorization is exact at all.
"""),
    code(PREAMBLE),
    md(r"""
## 1. A plant in SDC form

The scalar plant $\dot x = x^2 + u$.  Write the drift as $A(x)\,x$ with
$A(x) = x$.  Passing the true drift `f=` lets `check_sdc` verify
$A(x)\,x = f(x)$.
"""),
    code(r'''
plant = sdrectl.sdresys(
    lambda x, p: [[x[0]]],          # A(x) = x, so that A(x) x = x**2
    lambda x, p: [[1.0]],           # B(x) = 1
    f=lambda x, p: [x[0] ** 2],     # the true drift, for check_sdc
    states=["x"], inputs=["u"], name="quadratic")
print(plant)
print("A(2) =", plant.sdc([2.0]).A, "   check_sdc(2) =", plant.check_sdc([2.0]))
'''),
    md(r"""
## 2. SDRE next to an LQR designed at the origin

With $Q = R = 1$ the frozen Riccati equation $2a\,p - p^2 + 1 = 0$ at
$a = A(x) = x$ gives $p = x + \sqrt{x^2+1}$, so the SDRE law is
$u = -(x + \sqrt{x^2+1})\,x$.  The LQR designed at the origin sees
$A(0) = 0$ and gives $u = -x$.
"""),
    code(r'''
Q, R = [[1.0]], [[1.0]]
sdre = sdrectl.sdre_regulator(plant, Q, R)
print("SDRE block: u(2) =", sdre.control([2.0])[0],
      "  closed form:", -(2.0 + np.sqrt(2.0**2 + 1)) * 2.0)

A0, B0, _ = plant.sdc([0.0])
K_lqr, _, _ = ct.lqr(A0, B0, Q, R)
lqr = ct.nlsys(None, lambda t, x, u, p: -K_lqr @ u,
               inputs=["x"], outputs=["u"], name="lqr")
print("LQR gain designed at x = 0:", K_lqr)
'''),
    md(r"""
Both controllers are python-control blocks whose input is named like the
plant's state and whose output is named like the plant's input, so
`ct.interconnect` joins them by name.  The LQR closed loop is
$\dot x = x^2 - x$: it converges only for $x_0 < 1$ and escapes to infinity at
$t = \ln\frac{x_0}{x_0-1}$ otherwise.
"""),
    code(r'''
def regulate(ctrl, x0, T=2.8):
    loop = ct.interconnect([plant, ctrl], outputs=["x", "u"])
    return ct.input_output_response(loop, np.linspace(0, T, 281), initial_state=[x0])

x0s = [0.5, 1.05]
runs = {(c.name, x0): regulate(c, x0) for c in (sdre, lqr) for x0 in x0s}
print(f"LQR from x0 = 1.05 escapes at t = {np.log(1.05 / 0.05):.2f} s")
'''),
    code(r'''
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
'''),
    md(r"""
Near the origin $A(x) \approx A(0)$ and the two laws coincide: the SDRE *is*
the LQR there.  Away from it the SDRE gain grows with $x$ and cancels the
destabilizing $x^2$; its closed loop $\dot x = -x\sqrt{1+x^2}$ is globally
stable.  The price: one Riccati solve per state the integrator visits.
"""),
    code(r'''
print(f"SDRE: {sdre.nsolves} Riccati solves for {sdre.nevals} evaluations in the runs above")
print(sdre.log.summary()["all_ok"], "= every solve passed its pointwise checks")
'''),
    md(r"""
## 3. The SDC form is not unique

For a *scalar* plant it is: $a(x) = f(x)/x$ for $x \ne 0$, so $x^2 = x\cdot x$
is the only factorization.  A plausible-looking alternative such as
$A(x) = 2x$ (the derivative, not the quotient) is simply wrong, and
`check_sdc` says so:
"""),
    code(r'''
wrong = sdrectl.sdresys(lambda x, p: [[2 * x[0]]], lambda x, p: [[1.0]],
                        f=lambda x, p: [x[0] ** 2], states=["x"], inputs=["u"])
print("A(x) = 2x:  max |A(x)x - f(x)| at x = 3:", wrong.check_sdc([3.0]))
'''),
    md(r"""
With two or more states there are infinitely many exact factorizations: if
$A_1(x)\,x = f(x)$, so does $A_1(x) + N(x)$ for any $N$ with $N(x)\,x = 0$,
and so does every blend $\alpha A_1 + (1-\alpha) A_2$ of two exact ones.

Take the Van der Pol oscillator with a force input,
$\dot x_1 = x_2$, $\dot x_2 = -x_1 + \mu(1 - x_1^2)\,x_2 + u$.  The term
$\mu x_1^2 x_2$ can be read as $(\mu x_1^2)\cdot x_2$, a state-dependent
**damping** (column 2 of $A$), or as $(\mu x_1 x_2)\cdot x_1$, a
state-dependent **stiffness** (column 1).
"""),
    code(r'''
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
'''),
    md(r"""
Both are exact.  At the same state they are different matrices, so the frozen
Riccati equations and the gains differ:
"""),
    code(r'''
Qv, Rv = np.eye(2), [[1.0]]
x0 = np.array([-4.0, 4.0])
for sys in (vdp1, vdp2):
    A, B, _ = sys.sdc(x0)
    sol = sdrectl.care(A, B, Qv, Rv)
    print(f"{sys.name}: A(x0) = {A.tolist()}  K(x0) = {sol.K.round(3).tolist()}"
          f"  u(x0) = {(-sol.K @ x0)[0]:.3g}")
'''),
    md(r"""
The simulated plant is the same in both runs; only the controller's model
(its factorization) differs.  The cost is
$J = \int_0^T x^\top Q x + u^\top R u \,dt$.
"""),
    code(r'''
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
'''),
    code(r'''
fig, ax = plt.subplots(1, 2, figsize=(11, 3.8))
for name, (r, J, _) in vdp_runs.items():
    ax[0].plot(r.outputs[0], r.outputs[1], label=f"{name} (J = {J:.1f})")
    ax[1].plot(r.time, r.outputs[2], label=name)
ax[0].plot(*x0, "ko", label="x0")
ax[0].set(xlabel="position x1 [-]", ylabel="velocity x2 [-]", title="phase plane")
ax[1].set(xlabel="time t [s]", ylabel="control u [-]", title="control")
ax[0].legend(); ax[1].legend()
plt.tight_layout(); plt.show()
'''),
    md(r"""
Every blend $A_\alpha = \alpha A_1 + (1-\alpha) A_2$ is exact as well, so the
factorization is a design parameter you can tune:
"""),
    code(r'''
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
'''),
    md(r"""
Why the damping reading wins here: at $x_0 = (-4, 4)$, $A_1$ shows the
controller a plant that is already heavily damped ($A_{22} = \mu(1-x_1^2)$),
so the Riccati solution leaves it alone.  $A_2$ hides the same physics in a
"stiffness" $-1-\mu x_1 x_2$ that is *positive* (unstable) at $x_0$, and the
frozen model asks for a large control to fight it.  Rule of thumb: put each
nonlinear term where it has physical meaning, check it with `check_sdc`, and
check that $(A(x), B(x))$ stays stabilizable along the way (notebook 04).

## Where next

* [02 Composing with python-control](02_composing_with_python_control.ipynb):
  the SDRE tracker in a block diagram with a reference filter, saturation,
  noise, and a discrete-time loop.
* [03 The elastic-joint parallel robot](03_elastic_joint_parallel_robot.ipynb):
  the paper's 2-RRR manipulator, reproduced.
* [04 Diagnostics you can trust](04_diagnostics_you_can_trust.ipynb):
  controllability along a trajectory, and what happens when it is lost.
* API: `help(sdrectl.SDRESystem)`, `help(sdrectl.sdre_regulator)`.
"""),
]

# ---------------------------------------------------------------- notebook 02

NB02 = [
    md(r"""
# Composing SDRE controllers with python-control

**What you will learn.** How to put an SDRE tracker into a python-control
block diagram: a reference filter, the controller, an actuator saturation
and measurement noise, all joined by `ct.interconnect` through *named
signals* and simulated with `ct.input_output_response`.  You will read the
controller's pointwise diagnostics log back as arrays and plot it, meet one
trap of static blocks in front of the controller (and its fix), build the
same loop in discrete time with `sdrectl.discretize`, and measure what the
controller costs in Riccati solves, continuous adaptive against discrete.
"""),
    code(PREAMBLE),
    md(r"""
## 1. The blocks

A pendulum $\ddot\theta = -\sin\theta - 0.1\,\dot\theta + \tau$ (normalized:
$m l^2 = 1$ kg m², $g/l = 1$ s⁻²) with the SDC choice
$\sin\theta = \operatorname{sinc}(\theta/\pi)\,\theta$.  This `pend` is the
controller's model.
"""),
    code(r'''
def pend_A(x, p):
    return [[0, 1], [-np.sinc(x[0] / np.pi), -0.1]]

def pend_B(x, p):
    return [[0], [1]]

pend = sdrectl.sdresys(pend_A, pend_B, states=["theta", "omega"], inputs=["tau"],
                       name="pend")
'''),
    md(r"""
The tracker follows $\theta$ (`H = [1, 0]`).  Its inputs are the model's
state names plus the reference, here renamed `theta_ref`; its output is
renamed `v`, so that a saturation block can turn `v` into the plant's `tau`.
A second-order filter smooths the step reference `r` into `theta_ref`.
"""),
    code(r'''
ctrl = sdrectl.sdre_tracker(pend, Q=[[100.0]], R=[[1.0]], H=[[1.0, 0.0]],
                            reference_names=["theta_ref"], outputs=["v"])
print("tracker:", ctrl.input_labels, "->", ctrl.output_labels)

wn = 3.0                                          # filter bandwidth [rad/s]
ref_filter = ct.ss(ct.tf([wn**2], [1, 2 * wn, wn**2]), inputs="r",
                   outputs="theta_ref", name="ref_filter")
tau_max = 2.0                                     # actuator limit [N m]
saturation = ct.nlsys(None, lambda t, x, u, p: np.clip(u, -tau_max, tau_max),
                      inputs=["v"], outputs=["tau"], name="saturation")
'''),
    md(r"""
**Measurement noise.** The tracker reads signals named `theta` and `omega`;
the noisy measurements must carry those names.  So the *simulated* plant
publishes its true states under other names (`theta_true`, `omega_true`:
`sdresys` accepts any output names when the outputs are the states), and one
summing junction per state produces `theta = theta_true + n_theta`, and so on.
(The alternative, renaming the tracker's inputs with
`ctrl.update_names(inputs=...)`, works too.)
"""),
    code(r'''
pend_true = sdrectl.sdresys(pend_A, pend_B, states=["theta", "omega"], inputs=["tau"],
                            outputs=["theta_true", "omega_true"], name="pend_true")
sensors = [ct.summing_junction([f"{s}_true", f"n_{s}"], s, name=f"sensor_{s}")
           for s in ("theta", "omega")]

loop = ct.interconnect([pend_true, ctrl, ref_filter, saturation, *sensors],
                       inputs=["r", "n_theta", "n_omega"],
                       outputs=["theta_true", "theta_ref", "v", "tau"], name="loop")
print(loop)
'''),
    md(r"""
## 2. Closed loop

A step to $\pi/2$, then the swing-up to $\pi$ (upright), with white noise of
0.01 rad on $\theta$ and 0.05 rad/s on $\omega$, sampled every 10 ms.
"""),
    code(r'''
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
'''),
    code(r'''
def sig(resp, name):
    """One output signal of a response, by name."""
    return resp.outputs[resp.output_labels.index(name)]

def plot_loop(resp, title):
    fig, ax = plt.subplots(1, 2, figsize=(12, 3.6))
    ax[0].plot(t, r, "k:", label="r (step)")
    ax[0].plot(t, sig(resp, "theta_ref"), "k--", label="theta_ref (filtered)")
    ax[0].plot(t, resp.outputs[0], label="theta (true)")
    ax[0].set(xlabel="time t [s]", ylabel="angle [rad]", title=title)
    ax[1].plot(t, sig(resp, "v"), alpha=0.6, label="v (controller)")
    ax[1].plot(t, sig(resp, "tau"), label="tau (after saturation)")
    ax[1].set(xlabel="time t [s]", ylabel="torque [N m]", title="control")
    ax[0].legend(); ax[1].legend()
    plt.tight_layout(); plt.show()

plot_loop(resp, "tracking with noise and saturation")
'''),
    md(r"""
## 3. Reading the diagnostics log back

Every Riccati solve appended one record to `ctrl.log`: the time, the frozen
state and the pointwise checks.  `as_array()` gives a structured array.
The integrator evaluates out of time order, so sort first.
"""),
    code(r'''
log = ctrl.log.sorted()
table = log.as_array()
print(len(table), "records; columns:", table.dtype.names)
print(log.summary())
'''),
    code(r'''
def plot_log(log, resp, title):
    fig, ax = plt.subplots(1, 2, figsize=(12, 3.6))
    ax[0].plot(log.t, log.x[:, 0], ".", ms=2, label="frozen state x[0] of each solve")
    ax[0].plot(t, resp.outputs[0], "k", lw=1, label="true theta(t)")
    ax[0].set(xlabel="time t [s]", ylabel="angle [rad]", title=title)
    ax[1].semilogy(log.t, log.pbh_controllability_margin, ".", ms=2,
                   label="PBH controllability margin, all modes")
    ax[1].semilogy(log.t, log.stabilizability_margin, ".", ms=2,
                   label="stabilizability margin, non-stable modes")
    ax[1].semilogy(log.t, log.min_damping, ".", ms=2, label="closed-loop min damping")
    ax[1].set(xlabel="time t [s]", ylabel="margin / damping [-]", title="pointwise checks")
    ax[0].legend(); ax[1].legend(fontsize=8)
    plt.tight_layout(); plt.show()

plot_log(log, resp, "where the controller solved")
'''),
    md(r"""
The margins are relative distances to losing the property (notebook 04).
The stabilizability margin only looks at modes that are not asymptotically
stable; it is infinite (not drawn) while the frozen pendulum is stable, and
appears near the upright position, where $A(x)$ has an eigenvalue at 0.
"""),
    md(r"""
**A trap.** Many solves happened at states near $\theta = 0$ while the
pendulum was at $\pi/2$ or $\pi$.  python-control resolves static blocks by
fixed-point (Jacobi) iteration, starting with every internal signal at zero.
With a summing junction between plant and tracker, the tracker is called
once with a half-propagated input, $x = 0 + \text{noise}$: a state the plant
never visited.  Each costs a Riccati solve and a log record.  (Without noise
the half-propagated input is exactly $0$, which the solution cache absorbs.)
"""),
    code(r'''
# the noise the sensors added at each solve's time (inputs are interpolated linearly)
noise_at = np.column_stack([np.interp(log.t, t, n) for n in noise])
phantom = np.all(np.abs(log.x - noise_at) < 1e-9, axis=1)   # x = 0 + noise exactly
print(f"{phantom.sum()} of {len(log)} solves ({phantom.mean():.0%}) were at phantom states")
'''),
    md(r"""
**The fix:** let the block that feeds the tracker compute its outputs from
its own state and the external inputs only.  Here: fold the sensor into the
simulated plant.  The plant's outputs are then the measured states, under the
state names the tracker expects.  (The controller's model `pend` is not
touched: simulated plant and model are separate objects.)
"""),
    code(r'''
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
'''),
    md(r"""
(`theta` is now the *measured* angle, noise included.)

## 4. The same loop in discrete time

python-control cannot mix continuous and discrete blocks.
`sdrectl.discretize(plant, dt)` integrates the plant with RK4 over each
sample with the input held, as the paper does; the tracker built with
`dt=` is a discrete-time block whose gain is held between samples.  It still
solves the *continuous* Riccati equation of its continuous model.  The
filter is sampled with `ct.sample_system`; static blocks get the same `dt`.
"""),
    code(r'''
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
'''),
    md(r"""
## 5. What the controller costs

`nsolves` counts Riccati solves, `nevals` calls of the control law (cache hits
included).  Without noise the adaptive integrator takes long steps; with
noise (an input that kinks every 10 ms) it takes many short ones.  The
discrete loop solves once per sample, whatever the input.
"""),
    code(r'''
simulate("continuous, no noise", loop2, ctrl, np.vstack([r, 0 * noise]))
simulate("discrete, no noise", dloop, dctrl, np.vstack([r, 0 * noise]))

print(f"{'loop':28s} {'wall [s]':>9s} {'solves':>7s} {'evals':>7s} {'solves per sim. s':>18s}")
for name, (_, wall, nsolves, nevals) in runs.items():
    print(f"{name:28s} {wall:9.2f} {nsolves:7d} {nevals:7d} {nsolves / T:18.0f}")
'''),
    md(r"""
Notes: the continuous loop's solve count depends on the integrator's
tolerances and on how smooth the inputs are; the discrete loop's is fixed at
at most one per sample (a state seen before is a cache hit), plus one at
the zero state that python-control's first pass feeds in.  `warm_start=True` makes each solve cheaper (Newton from the last
solution) but not fewer.

## Where next

* [03 The elastic-joint parallel robot](03_elastic_joint_parallel_robot.ipynb):
  the same building blocks on the paper's 12-state robot.
* [04 Diagnostics you can trust](04_diagnostics_you_can_trust.ipynb):
  what the margins in the log mean, and the failure policies.
* `help(sdrectl.create_sdre_iosystem)` builds a plant–controller loop in one
  call; `help(sdrectl.discretize)` lists the integrators.
"""),
]

# ---------------------------------------------------------------- notebook 04

NB04 = [
    md(r"""
# Diagnostics you can trust

**What you will learn.** An SDRE controller solves a Riccati equation for
the frozen pair $(A(x), B(x))$ at every state, and that only makes sense if
the pair is stabilizable.  You will meet the tests in `sdrectl.diagnostics`
(`naive_controllability_rank`, `controllability_staircase`, `pbh_margins`,
`stabilizability`, `pointwise_diagnostics`), see why the textbook rank of
$[B\ AB \cdots A^{n-1}B]$ calls the paper's perfectly controllable 12-state
robot uncontrollable, read the sound tests along a closed-loop trajectory,
and watch what happens as the robot approaches a drive singularity: the
shrinking margin, the warning on the `sdrectl` logger, the log entry, and
the three failure policies `on_failure='raise' | 'hold' | 'warn'`.
"""),
    code(PREAMBLE_PAPER + r'''
import logging
import warnings
from sdrectl import diagnostics as dg
from sdrectl.plants import elastic_2rrr'''),
    md(r"""
## 1. Four questions about a frozen pair

* `naive_controllability_rank(A, B)`: `matrix_rank` of the Krylov matrix,
  the textbook test (for comparison only);
* `controllability_staircase(A, B)`: dimension of the controllable subspace
  by orthogonal reduction (SLICOT `AB01ND`), backward stable;
* `pbh_margins(A, B)`: for each eigenvalue $\lambda$,
  $\sigma_{\min}([A-\lambda I,\ B]) / \|[A,\ B]\|_2$, the relative distance
  to making that mode uncontrollable;
* `stabilizability(A, B)`: the smallest PBH margin over the modes that are
  not asymptotically stable, compared with `PBH_MARGIN_TOL`.

A diagonal pair with eigenvalues 1…12 is controllable (distinct
eigenvalues, every mode touched by $B$), yet the naive rank already fails:
"""),
    code(r'''
A = np.diag(np.arange(1.0, 13.0))
B = np.ones((12, 1))
print("naive rank:", dg.naive_controllability_rank(A, B),
      "| staircase:", dg.controllability_staircase(A, B),
      "| smallest PBH margin:", f"{dg.pbh_margins(A, B).min():.3g}")
'''),
    md(r"""
Controllable and stabilizable are different questions.  Below, the mode at
$-1$ is not touched by $B$ (margin 0, staircase dimension 1), but it is
stable, so the pair is stabilizable and the Riccati equation is solvable.
Flip the signs and it is not.
"""),
    code(r'''
B2 = [[0.0], [1.0]]
for A2 in (np.diag([-1.0, 2.0]), np.diag([1.0, -2.0])):
    print(f"eig {np.diag(A2)}: staircase {dg.controllability_staircase(A2, B2)}, "
          f"PBH margins {dg.pbh_margins(A2, B2, np.diag(A2)).round(3)}, "
          f"stabilizable {dg.stabilizability(A2, B2)}")
'''),
    md(r"""
`pointwise_diagnostics` runs all of them (plus detectability of
$(Q^{1/2}, A)$, the Riccati residual and the closed-loop damping when given
the solution).  Its `ok` is what the controllers check at every solve, and
`failed_checks()` says why it is False:
"""),
    code(r'''
d = dg.pointwise_diagnostics(np.diag([1.0, -2.0]), B2, np.eye(2))
print("ok:", d.ok, "|", d.failed_checks())
'''),
    md(r"""
## 2. Why the naive rank misleads on the 12-state robot

The paper's elastic-joint 2-RRR at its initial configuration
(notebook 03 builds and draws it):
"""),
    code(r'''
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
'''),
    code(r'''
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
'''),
    md(r"""
The columns $A^k B$ grow like $|\lambda_{\max}|^k$: the elastic modes near
140 rad/s make $A^{11}B$ some twenty decades larger than $B$.
`matrix_rank` treats every singular value below
$\sigma_{\max}\cdot n\cdot\varepsilon$ as rounding noise, so it throws away
the six directions carried by the slow rigid-body modes, which are perfectly
real.  The staircase never forms powers of $A$; the PBH test asks each mode
separately, relative to $\|[A, B]\|$.  Both say: controllable.
"""),
    code(r'''
blocks = [B]
for _ in range(11):
    blocks.append(A @ blocks[-1])
growth = [np.linalg.norm(b) / np.linalg.norm(B) for b in blocks]
print("||A^k B|| / ||B|| for k = 0, 3, 6, 9, 11:",
      ", ".join(f"{growth[k]:.0e}" for k in (0, 3, 6, 9, 11)))
'''),
    md(r"""
## 3. Along a closed-loop trajectory

The tracker logs these figures at every solve.  The paper's nominal case
(reproduction API in `sdrectl.paper`; notebook 03) — each record is one
Riccati solve, one per 10 ms sample:
"""),
    code(r'''
from sdrectl.paper.loop import simulate

run = simulate("nominal", t_final=1.0 if QUICK else 5.0)
log = run.log
print(log)
'''),
    code(r'''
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
'''),
    code(r'''
print("naive rank over the run:", sorted(set(log.naive_rank.tolist())),
      "| staircase dimension:", sorted(set(log.controllable_dim.tolist())),
      f"| smallest margin / threshold: {log.summary()['min_stabilizability_margin'] / dg.PBH_MARGIN_TOL:.0f}")
'''),
    md(r"""
The naive rank calls the robot uncontrollable at every sample; the sound
tests say controllable, with margins well above the threshold.  The dips
of the stabilizability margin are samples where a lightly damped elastic
mode of the frozen $A(x)$ has $\mathrm{Re}\,\lambda \ge 0$ and joins the modes
that must be controllable; its margin is smaller.  Small margins are normal here:
they are relative to $\|[A, B]\|$, which the stiff joints make large.

## 4. Approaching a drive singularity

The dependent joints $q_s = (\theta_4, \theta_5)$ follow from the loop closure
through $J_s = \partial\psi/\partial q_s$.  When the links NS and RS become
collinear, $J_s$ is singular (a *drive singularity*): the actuated joints
no longer determine the platform's motion.  Starting from the paper's pose
and opening $\theta_3$, the chain stretches until it cannot close; find that
limit $\theta_3^*$ by bisection:
"""),
    code(r'''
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
'''),
    md(r"""
Now walk towards it and look at the frozen problem of the tracker (the
paper's joint-space weights: $y = [q_p, \dot q_p]$,
$Q = \mathrm{diag}(3\cdot10^4 I_3, I_3)$, $R = I_3$):
"""),
    code(r'''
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
    epsilons.append(eps)
    sol = sdrectl.care(A, B, H.T @ Q @ H, R)
    rows.append((robot.drive_condition(robot.full_configuration(x)),
                 dg.stabilizability(A, B)[1], np.linalg.norm(sol.K), sol.residual,
                 dg.controllability_staircase(A, B)))
cond_js, stab_margin, gain, residual, stair = map(np.array, zip(*rows))
slope = lambda y: np.polyfit(np.log(epsilons), np.log(y), 1)[0]
print(f"log-log slopes in eps: cond(J_s) {slope(cond_js):+.2f}, "
      f"stabilizability margin {slope(stab_margin):+.2f}, ||K|| {slope(gain):+.2f}")
print("staircase dimension along the walk:", stair.tolist())
print(f"largest Riccati residual along the walk: {residual.max():.1e}")
'''),
    code(r'''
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
'''),
    md(r"""
The condition number of $J_s$ grows like $\varepsilon^{-1/2}$ and the
stabilizability margin shrinks like $\varepsilon^{1/2}$ (the slopes above);
the gain grows with them.  The staircase still reports 12 and the Riccati residual stays
tiny: a solver that "succeeds" is not enough.  The margin is the figure to
watch; below `PBH_MARGIN_TOL` the frozen pair counts as not stabilizable and
the pointwise check fails.

### What the user sees: logger, log, policy

Attach a handler to the `sdrectl` logger (it emits a WARNING for every failed
check), then ask three trackers, one per policy, for the control along the
walk, exactly as a simulation would.  The reference is the current joint
position, `z = H x`.
"""),
    code(r'''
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
'''),
    code(r'''
print("logger 'sdrectl' received:")
for m in dict.fromkeys(messages):     # one line per distinct message
    print("  WARNING", m)
print("\nthe failed record in each tracker's log:")
for policy, ctrl in trackers.items():
    f = ctrl.log.failures()
    print(f"  {policy:5s}: t = {f.t}, ok = {f.ok}, action = {f.action}, cause = {f.cause}, "
          f"stabilizability margin = {f.stabilizability_margin}")
'''),
    md(r"""
* `'raise'` (default) stops with `RiccatiError(cause='pointwise_check')`: right
  for design studies, where you want to know.
* `'hold'` keeps the last good gain: the control at $10^{-12}$ is the gain of
  $10^{-8}$ applied to the new state.  It rides through short excursions;
  the log says `held`.
* `'warn'` issues a `RuntimeWarning` and *uses* the dubious solution, with
  its large gain; the log says `warned`.

### Beyond `cond_max`: the model refuses

The plant's SDC refuses states where $\mathrm{cond}(J_s)$ exceeds `cond_max`
(default $10^4$) with a `SingularConfigurationError`.  Lower `cond_max` on the
controller's model to stop earlier.  The same policies apply: `'raise'`
re-raises the model's own error, `'hold'` keeps the last good gain.
"""),
    code(r'''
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
'''),
    md(r"""
**In practice:** plot `log.stabilizability_margin` of every run; keep
reference trajectories well inside the workspace (monitor
`robot.drive_condition`); never decide controllability with a Krylov rank.

## Where next

* [01 SDRE in ten minutes](01_sdre_in_ten_minutes.ipynb): the SDC choice
  changes $(A(x), B(x))$, and with it every margin above.
* [02 Composing with python-control](02_composing_with_python_control.ipynb):
  reading `ctrl.log` after a simulation.
* [03 The elastic-joint parallel robot](03_elastic_joint_parallel_robot.ipynb):
  the paper's cases, whose logs these diagnostics come from.
* `sdrectl diagnose --case nominal` prints the same figures from the command
  line; `help(sdrectl.diagnostics)` documents the tolerances.
"""),
]

# ---------------------------------------------------------------- notebook 03

NB03 = [
    md(r"""
# The elastic-joint parallel robot of the paper

**What you will learn.** How to build the paper's elastic-joint 2-RRR
manipulator as an SDC plant (`sdrectl.plants.elastic_2rrr`) and draw it from
its own kinematics; how to run the paper's two simulation cases, nominal and
model error, with the reproduction API that `sdrectl reproduce` uses
(`sdrectl.paper`); and how our numbers compare with the printed ones, with an
honest account of where they differ and why.
"""),
    code(PREAMBLE_PAPER + r'''
from sdrectl.plants import elastic_2rrr, PAPER_INITIAL_QP, PAPER_PRINTED_POSE
from sdrectl.paper import CASES, DEFAULT_READING, READINGS, DEFAULT_T_FINAL, run_case'''),
    md(r"""
## 1. The plant

Five joint angles $q = (\theta_1, \dots, \theta_5)$, of which $\theta_1,
\theta_2, \theta_3$ are driven through elastic transmissions; the closure of
the loop K-M-R-S-N-L fixes $\theta_4, \theta_5$.  The state has 12 entries:
actuated angles and rates, motor angles $\varphi$ and their rates.
"""),
    code(r'''
robot = elastic_2rrr()
p = robot.params
print("states:", robot.state_labels)
print("inputs:", robot.input_labels, "[N m]")
print(f"links a1..a5 = {[p[f'a{i}'] for i in range(1, 6)]} m, base b1 = {p['b1']} m, "
      f"stiffness k = {p['k1']:g} N m/rad, gear ratio r = {p['r1']:g}")
'''),
    md(r"""
The paper's initial configuration is $\theta_{1,2,3} = 135°, 85°, -90°$.
The pose it prints for it does not follow from those angles and its own
kinematic equations (92)–(94); sdrectl uses the equations:
"""),
    code(r'''
q0 = robot.initial_configuration()
pose0 = robot.forward_kinematics(q0)
print("theta4, theta5 from the closure [deg]:", np.degrees(q0[3:]).round(3))
for label, pose in (("computed (Eqs. 92-94)", pose0), ("printed in the paper", PAPER_PRINTED_POSE)):
    print(f"{label:22s}: x_P = {pose[0]:.4f} m, y_P = {pose[1]:.4f} m, "
          f"theta135 = {np.degrees(pose[2]):.2f} deg")
'''),
    md(r"""
A sketch of the mechanism from the plant's kinematics: the chains K-M-R and
L-N-S, and the platform R-S-P.
"""),
    code(r'''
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
'''),
    md(r"""
## 2. The paper's two cases

`sdrectl reproduce` calls `sdrectl.paper.reproduce`, which runs
`run_case` for each case: the closed loop (the tracker on the controller's
model, the RK4 sample-and-hold plant at 10 ms, the reference of Eqs.
(104)–(107)) from the paper's initial configuration, plus a *companion* run
started on the reference, which defines the settling window.  The nominal
case uses the plant's own parameters; in the model-error case the controller's
model has inertia, stiffness and damping 10 % smaller.
"""),
    code(r'''
T_FINAL = 2.0 if QUICK else DEFAULT_T_FINAL      # QUICK: a short horizon only
print("reading:", DEFAULT_READING, "-", READINGS[DEFAULT_READING].description)
results = {}
for name, case in CASES.items():
    start = time.perf_counter()
    results[name] = run_case(name, t_final=T_FINAL)      # (entry, run)
    print(f"{case.title}: {T_FINAL:g} s simulated in {time.perf_counter() - start:.1f} s wall")
'''),
    code(r'''
fig, axs = plt.subplots(1, 2, figsize=(11, 5))
for ax, (name, (entry, run)) in zip(axs, results.items()):
    draw(ax, robot.full_configuration(run.x[:, 0]), alpha=0.35, label="initial")
    draw(ax, robot.full_configuration(run.x[:, -1]), label=f"final, t = {run.t[-1]:g} s")
    ax.plot(*run.pose_ref[:2], "k--", lw=1, label="reference path of P")
    ax.plot(*run.pose[:2], "C3", lw=1, label="path of P")
    ax.set(xlabel="x [m]", ylabel="y [m]", aspect="equal", title=name)
    ax.legend(fontsize=8, loc="lower left")
plt.tight_layout(); plt.show()
'''),
    md(r"""
The time histories, as in the paper's Figs. 2–6 (nominal) and 7–11 (model
error), plus the tracking error $e = z - y$ on a log scale:
"""),
    code(r'''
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
'''),
    md(r"""
## 3. Our numbers beside the paper's

The paper's printed values are `sdrectl.paper.PAPER_RESULTS` (Section 4 of
the paper).  Ours are computed above by `run_case`, with the definitions of
`sdrectl.paper.metrics` ("after settling" = after the companion-run
settling time; errors are signed, $e = z - y$).
"""),
    code(r'''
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
'''),
    md(r"""
**Where they differ, and why.** The verdicts above say how close we get;
`docs/reproduction.md` holds the full interpretation study.  The main
reasons, each checked below or there:

1. *No integral action.* The tracker of Eqs. (50)–(52) leaves an offset at
   rest and a lag during the motion.  Both shrink as the weight grows, while
   the start-up torque grows with it: no single weight matches both the
   printed errors and the printed torque (first table below).
2. *What is tracked.* $Q$ is 6×6 but the reference of Eq. (107) has three
   entries, so the tracked output $y = H(x)\,x$ is not stated.  Joint or task
   space, radians or degrees (degrees multiply the angular weights by
   $(180/\pi)^2 \approx 3283$): the readings differ by orders of magnitude,
   and some drive the robot out of its workspace (second table).
3. *The initial pose.* The printed pose does not follow from the printed
   angles (section 1), so the initial misposition differs.
4. *Errata.* Eq. (51) is printed with the wrong sign (with it the robot
   diverges), the printed Coriolis matrix is incomplete and $G(4,2)$ repeats
   $G(2,2)$; sdrectl derives them from the Lagrangian.  The code behind the
   paper's figures differs from its text in at least one place we cannot see.

The spring preload at the start, the rate reference and the unstated
platform inertia $I_{5zz}$ move the figures by less than 1 % (the study).
"""),
    code(r'''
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
'''),
    code(r'''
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
'''),
    md(r"""
## Where next

* [04 Diagnostics you can trust](04_diagnostics_you_can_trust.ipynb): why a
  naive controllability test fails on this robot, and what happens near a
  drive singularity.
* [02 Composing with python-control](02_composing_with_python_control.ipynb):
  the building blocks `sdrectl.paper.build_loop` uses.
* From the shell: `sdrectl reproduce --out results` writes `metrics.json`,
  `comparison.md` and the paper-style figures; `sdrectl study` runs the
  interpretation study.
"""),
]

# @@NOTEBOOKS@@


def _notebooks():
    books = {
        "01": ("01_sdre_in_ten_minutes.ipynb", "NB01"),
        "02": ("02_composing_with_python_control.ipynb", "NB02"),
        "03": ("03_elastic_joint_parallel_robot.ipynb", "NB03"),
        "04": ("04_diagnostics_you_can_trust.ipynb", "NB04"),
    }
    return {k: (name, globals()[var]) for k, (name, var) in books.items()
            if var in globals()}


def main(argv):
    import nbformat
    if "--strip" in argv:
        for path in sorted(HERE.glob("*.ipynb")):
            strip_outputs(path)
            print("stripped", path.name)
        return
    books = _notebooks()
    for key in (argv or sorted(books)):
        name, cells = books[key]
        nb = _notebook(cells)
        nbformat.validate(nb)
        nbformat.write(nb, HERE / name)
        print("wrote", name)


if __name__ == "__main__":
    main(sys.argv[1:])
