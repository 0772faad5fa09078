"""The four-bar of the modelling guide, validated as the 2-RRR is.

* by hand: on the parallelogram the reduced dynamics is a pendulum whose
  inertia and gravity torque are written in the module docstring;
* by the independent Lagrange-multiplier DAE (``fourbar_dae``), on a general
  four-bar whose reduced inertia depends on the configuration;
* by energy: conserved without damping, decreasing with it;
* as a python-control block: an open-loop run against the DAE's block, and an
  SDRE tracker loop.
"""

import math

import numpy as np
import pytest
import control as ct
from scipy.integrate import solve_ivp

import sdrectl
from sdrectl.plants import (FOURBAR_DEFAULTS, FourBarModel, elastic_fourbar,
                            fourbar_configuration, fourbar_dae)

P = FOURBAR_DEFAULTS
#: A four-bar that is not a parallelogram (Grashof crank-rocker: the crank
#: turns fully), so that its reduced inertia varies with the crank angle.
GENERAL = {"a1": 0.2, "a2": 0.45, "a3": 0.5, "b": 0.55, "m3": 1.5, "I3": 0.04}


def states(plant, count, seed, centre=-math.pi / 2, spread=0.6, vel=1.5):
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(count):
        th = centre + rng.uniform(-spread, spread)
        out.append(np.array([th, rng.normal(0, vel), th + rng.normal(0, 0.01),
                             rng.normal(0, vel)]))
    return out


def pendulum_rate(x, u, p=P):
    """The parallelogram by hand (module docstring)."""
    th, w, phi, wphi = x
    N = p["I1"] + p["m1"] * p["a1"] ** 2 / 4 + p["I2"] + p["m2"] * p["a2"] ** 2 / 4 \
        + p["m3"] * p["a1"] ** 2
    tau_g = p["g"] * p["a1"] * (p["m1"] / 2 + p["m2"] / 2 + p["m3"]) * math.cos(th)
    transmission = p["k"] * (phi - th) + p["d"] * (wphi - w)
    return np.array([w, (transmission - tau_g) / N, wphi,
                     (u - transmission) / (p["Ir"] * p["r"] ** 2)])


def dae_reduced_rate(dae, plant, x, u):
    zd = dae.rhs(0.0, dae.state_from_plant(plant, x), [u])
    return zd[[0, 3, 6, 7]]


@pytest.fixture(scope="module")
def parallelogram():
    return elastic_fourbar()


@pytest.fixture(scope="module")
def general():
    return elastic_fourbar(GENERAL, theta1=-math.pi / 3)


# ----------------------------------------------------------------- by hand
def test_parallelogram_configuration_by_hand(parallelogram):
    for th in np.linspace(-2.8, -0.3, 6):
        q = parallelogram.full_configuration([th, 0.0, th, 0.0])
        np.testing.assert_allclose(q, [th, th, -th], atol=1e-12)


def test_parallelogram_is_a_pendulum(parallelogram):
    rng = np.random.default_rng(0)
    for x in states(parallelogram, 8, seed=1):
        u = rng.normal(0, 5)
        np.testing.assert_allclose(parallelogram.dynamics(0, x, [u]),
                                   pendulum_rate(x, u), rtol=1e-11, atol=1e-9)
        red = parallelogram.reduced_dynamics(x)
        assert red["V"][0, 0] == pytest.approx(P["d"], abs=1e-12)   # no velocity term


def test_sdc_is_exact(parallelogram, general):
    for plant in (parallelogram, general):
        for x in states(plant, 5, seed=2):
            assert plant.check_sdc(x) <= 1e-12 * max(1.0, np.abs(plant.sdc_f(x, {})).max())
            A, B, _ = plant.sdc(x)
            np.testing.assert_allclose(A @ x + B @ [2.0], plant.dynamics(0, x, [2.0]),
                                       rtol=1e-12, atol=1e-9)


# ------------------------------------------------------- against the DAE
@pytest.mark.parametrize("which", ["parallelogram", "general"])
def test_sdc_matches_dae(which, request):
    plant = request.getfixturevalue(which)
    params = {} if which == "parallelogram" else GENERAL
    dae = fourbar_dae(params)
    centre = -math.pi / 2 if which == "parallelogram" else -math.pi / 3
    rng = np.random.default_rng(3)
    worst = 0.0
    for x in states(plant, 20, seed=4, centre=centre):
        u = rng.normal(0, 5)
        ref = dae_reduced_rate(dae, plant, x, u)
        worst = max(worst, np.max(np.abs(plant.dynamics(0, x, [u]) - ref))
                    / np.max(np.abs(ref)))
        assert plant.energy(x) == pytest.approx(
            dae.energy(dae.state_from_plant(plant, x)), rel=1e-12)
    assert worst <= 1e-10


def test_general_fourbar_inertia_varies(general):
    N = [general.reduced_dynamics([th, 0, th, 0])["N"][0, 0]
         for th in np.linspace(-2.5, -0.5, 5)]
    assert np.ptp(N) > 1e-3            # unlike the parallelogram: a real test of C


def test_mdot_minus_2c_is_skew(general):
    model, c = FourBarModel(), FourBarModel().constants(dict(P, **GENERAL))
    q = fourbar_configuration(-1.0, GENERAL)
    qd = np.array([0.7, -0.4, 1.1])
    h = 1e-6
    Mdot = (model.mass_matrix(q + h * qd, c) - model.mass_matrix(q - h * qd, c)) / (2 * h)
    C = model.dynamics_terms(q, qd, c)[1]
    S = Mdot - 2 * C
    np.testing.assert_allclose(S, -S.T, atol=1e-8)


def test_closure_jacobian_and_its_derivative(general):
    model, c = FourBarModel(), FourBarModel().constants(dict(P, **GENERAL))
    q = fourbar_configuration(-1.0, GENERAL)
    qd = np.array([0.7, -0.4, 1.1])
    h = 1e-6
    J = model.closure(q, c)[1]
    J_fd = np.column_stack([(model.closure(q + h * e, c)[0] - model.closure(q - h * e, c)[0])
                            / (2 * h) for e in np.eye(3)])
    np.testing.assert_allclose(J, J_fd, atol=1e-8)
    Jdot_fd = (model.closure(q + h * qd, c)[1] - model.closure(q - h * qd, c)[1]) / (2 * h)
    np.testing.assert_allclose(model.dynamics_terms(q, qd, c)[3], Jdot_fd, atol=1e-8)


# ------------------------------------------------------------------ energy
def _run(plant, x0, u, T):
    return solve_ivp(lambda t, x: plant.dynamics(t, x, [u]), (0, T), x0,
                     method="DOP853", rtol=1e-10, atol=1e-12, t_eval=np.linspace(0, T, 101))


@pytest.mark.parametrize("params, theta1, u", [
    ({"d": 0.0}, -math.pi / 2, 0.0),
    (dict(GENERAL, d=0.0), -math.pi / 3, 0.0),
    (dict(GENERAL, d=0.0), -math.pi / 3, 1.5),       # constant torque: E - u phi
])
def test_energy_is_conserved_without_damping(params, theta1, u):
    plant = elastic_fourbar(params, theta1=theta1)
    x0 = np.array([theta1 + 0.4, 0.5, theta1 + 0.41, -0.3])
    sol = _run(plant, x0, u, 0.5)
    E = np.array([plant.energy(x) - u * x[2] for x in sol.y.T])
    assert sol.success
    assert np.max(np.abs(E - E[0])) <= 1e-8 * abs(E[0])
    assert np.ptp(sol.y[0]) > 0.3                     # it swung


def test_energy_decreases_with_damping():
    plant = elastic_fourbar({"d": 2.0})
    x0 = np.array([-1.2, 0.0, -1.2, 0.0])
    sol = _run(plant, x0, 0.0, 0.5)
    E = np.array([plant.energy(x) for x in sol.y.T])
    assert np.all(np.diff(E) <= 1e-9 * np.abs(E).max())
    assert E[-1] < E[0] - 1e-3


# ------------------------------------------------------- python-control
def test_open_loop_response_matches_dae_block(general):
    dae = fourbar_dae(GENERAL)
    daesys = dae.as_iosystem(joint_names=list(FourBarModel.joint_names))
    assert daesys.output_labels == general.state_labels
    x0, u0 = general.static_equilibrium([-math.pi / 3])
    T = np.linspace(0, 0.3, 31)
    U = u0[0] + 0.5 * np.sin(2 * np.pi * 3 * T)
    # max_step: from rest the first trial step would otherwise take the
    # integrator's stages to configurations far outside the linkage's range
    kw = dict(solve_ivp_method="DOP853",
              solve_ivp_kwargs=dict(rtol=1e-10, atol=1e-12, max_step=0.02))
    r_sdc = ct.input_output_response(general, T, U, x0, **kw)
    r_dae = ct.input_output_response(daesys, T, U, dae.state_from_plant(general, x0), **kw)
    assert np.max(np.abs(r_sdc.outputs - r_dae.outputs)) <= 1e-8
    assert np.ptp(r_sdc.outputs[0]) > 1e-2


def test_sdre_tracker_moves_the_crank(parallelogram):
    """The paper's sample-and-hold loop (RK4 plant, tracker at the same dt)."""
    target, dt = -math.pi / 3, 0.01
    ctrl = sdrectl.sdre_tracker(parallelogram, Q=[[1e3]], R=[[1.0]],
                                H=[[1.0, 0.0, 0.0, 0.0]], dt=dt,
                                reference_names=["theta1_ref"])
    loop = ct.interconnect([sdrectl.discretize(parallelogram, dt), ctrl],
                           inputs=["theta1_ref"], outputs=["theta1", "tau1"])
    x0 = parallelogram.static_equilibrium([-math.pi / 2])[0]
    t = np.arange(0, 301) * dt
    resp = ct.input_output_response(loop, t, np.full(t.size, target), x0)
    assert ctrl.nsolves == t.size and ctrl.log.summary()["all_ok"]
    # the refgain tracker needs a holding torque and settles short of the
    # target (its documented offset), but most of the way there
    assert abs(resp.outputs[0, -1] - target) < 0.1 * abs(target + math.pi / 2)


# ---------------------------------------------------------------- errors
@pytest.mark.parametrize("params, match", [
    ({"m1": -1.0}, r"'m1' \(kg, crank mass\) must be >= 0; received -1.0"),
    ({"a3": 0.0}, r"'a3' \(m, coupler length AB\) must be > 0; received 0.0"),
    ({"k": "stiff"}, r"'k' .* must be a finite real number; received 'stiff'"),
    ({"g": float("nan")}, r"'g' .* must be a finite real number; received nan"),
    ({"mass": 1.0}, r"unknown parameter\(s\) \['mass'\] for FourBarModel"),
])
def test_bad_parameters(params, match):
    with pytest.raises(sdrectl.SDREArgumentError, match=match):
        elastic_fourbar(params)


def test_bad_branch():
    with pytest.raises(sdrectl.SDREArgumentError, match=r"branch must be \+1 or -1; received 0"):
        fourbar_configuration(-1.0, branch=0)


def test_angle_out_of_range_cannot_be_assembled():
    # a rocker too short to reach the coupler when the crank points away
    params = {"a1": 0.3, "a2": 0.1, "a3": 0.2, "b": 0.5}
    with pytest.raises(sdrectl.AssemblyError, match=r"theta1 = 180.0000 deg cannot be assembled"):
        fourbar_configuration(math.pi, params)


def test_drive_singularity_is_refused(parallelogram):
    with pytest.raises(sdrectl.SingularConfigurationError, match="drive singularity"):
        parallelogram.full_configuration([-1e-6, 0.0, -1e-6, 0.0])
