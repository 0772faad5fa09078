"""Serial robots from a URDF through Pinocchio (sdrectl.plants.robot).

The suite's second CI stage installs the ``robots`` extra and runs these;
without Pinocchio the whole module is skipped with the reason below.
"""

import pickle
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp

pin = pytest.importorskip(
    "pinocchio", reason="Pinocchio is not installed: the robot tests need the "
    "'robots' extra (pip install -e '.[robots]')")

import control as ct  # noqa: E402

import sdrectl  # noqa: E402
from sdrectl import SDREArgumentError, SDREDimensionError  # noqa: E402
from sdrectl.plants import (ElasticJointRobot, RigidRobot,  # noqa: E402
                            elastic_joint_robot, feedforward_block,
                            rest_to_rest, rigid_robot, robot_feedforward,
                            scaled_robot_model)
from sdrectl.plants.robot import gauss_legendre_unit  # noqa: E402

DATA = Path(__file__).parent / "data"
RNG = np.random.default_rng(20261221)

# the 6-joint arm's elastic transmissions (link side after a 100:1 gear)
ARM_K = np.array([8000.0, 8000.0, 4000.0, 600.0, 600.0, 300.0])
ARM_JM = np.array([3e-4, 3e-4, 1.5e-4, 4e-5, 4e-5, 2e-5])
ARM_POSE = np.array([0.0, -1.2, 1.0, -1.4, -1.57, 0.0])


def load(name):
    return pin.buildModelFromUrdf(str(DATA / f"{name}.urdf"))


def elastic(name, **kw):
    model = load(name)
    n = model.nv
    args = dict(stiffness=np.linspace(300.0, 100.0, n),
                motor_inertia=np.linspace(2e-4, 1e-4, n),
                damping=np.linspace(0.5, 0.2, n),
                motor_damping=np.linspace(1e-4, 2e-4, n),
                gear_ratio=np.linspace(50.0, 80.0, n))
    args.update(kw)
    return elastic_joint_robot(model, **args)


def with_armature(name):
    model = load(name)
    model.armature = np.linspace(0.1, 0.3, model.nv)   # rotor inertias
    return model


def reference_rhs(plant, x, u):
    """Independent right-hand side: Pinocchio's ABA for the links, the
    motor equation written out here (physical coordinates)."""
    model = plant.model
    data = model.createData()
    n = model.nv
    if isinstance(plant, RigidRobot):
        q, v = x[:n], x[n:]
        return np.concatenate([v, pin.aba(model, data, q, v,
                                          u - plant._dv * v)])
    q, v, th, w = x[:n], x[n:2 * n], x[2 * n:3 * n], x[3 * n:]
    K, D = plant.stiffness, plant.damping
    r = plant.gear_ratio
    spring = K * (th - q) + D * (w - v)
    Jm = plant.motor_inertia / r ** 2             # back to the motor side
    bm = plant.motor_damping / r ** 2
    # motor side: J_m θ̈_m + b_m θ̇_m + spring / r = τ, θ_m = r θ
    ddtheta_m = (u - bm * (r * w) - spring / r) / Jm
    return np.concatenate([v, pin.aba(model, data, q, v, spring), w,
                           ddtheta_m / r])


def random_state(plant, scale=1.0):
    n = plant.njoints
    x = RNG.uniform(-1, 1, plant.nstates) * scale
    if isinstance(plant, ElasticJointRobot):
        x[2 * n:3 * n] = x[:n] + 0.05 * RNG.uniform(-1, 1, n)
    return x


ROBOTS = {
    "rigid planar2": lambda: rigid_robot(load("planar2"), damping=0.1),
    "rigid arm6": lambda: rigid_robot(load("arm6"), equilibrium=ARM_POSE),
    "rigid cartpole": lambda: rigid_robot(load("cartpole")),
    "rigid planar3 with armature": lambda: rigid_robot(with_armature("planar3")),
    "elastic planar2": lambda: elastic("planar2"),
    "elastic planar3": lambda: elastic("planar3", equilibrium=[0.3, -0.2, 0.1]),
    "elastic arm6": lambda: elastic("arm6"),
    "elastic arm7": lambda: elastic("arm7", equilibrium=np.full(7, 0.2)),
}


@pytest.fixture(params=list(ROBOTS), scope="module")
def robot(request):
    return ROBOTS[request.param]()


# ----------------------------------------------------------- validation
def test_rhs_equals_pinocchio_aba_and_the_motor_equation(robot):
    for _ in range(5):
        x = random_state(robot)
        u = RNG.normal(size=robot.ninputs)
        xp, up = robot.to_physical(x, u)
        ref = reference_rhs(robot, xp, up)
        got = robot.dynamics(0.0, x, u)          # A(x) x + B(x) u
        assert np.abs(got - ref).max() <= 1e-10 * np.abs(ref).max()
        assert np.abs(robot.physical_dynamics(xp, up) - ref).max() <= \
            1e-12 * np.abs(ref).max()


def test_sdc_form_reproduces_the_dynamics(robot):
    for _ in range(5):
        x = random_state(robot, scale=2.0)
        u = RNG.normal(size=robot.ninputs)
        A, B, C = robot.sdc(x)
        f = robot.physical_dynamics(*robot.to_physical(x, u))
        assert np.abs(A @ x + B @ u - f).max() <= 1e-10 * np.abs(f).max()
        assert robot.check_sdc(x) <= 1e-10 * np.abs(robot.sdc_f(x, {})).max()
        np.testing.assert_array_equal(C, np.eye(robot.nstates))


def test_the_origin_is_the_equilibrium(robot):
    np.testing.assert_allclose(
        robot.dynamics(0.0, np.zeros(robot.nstates), np.zeros(robot.ninputs)),
        0.0, atol=1e-12)
    xe, ue = robot.equilibrium_state, robot.equilibrium_input
    np.testing.assert_allclose(robot.physical_dynamics(xe, ue), 0.0,
                               atol=1e-12)


def test_physical_coordinates_round_trip(robot):
    x = random_state(robot)
    u = RNG.normal(size=robot.ninputs)
    xs, us = robot.from_physical(*robot.to_physical(x, u))
    np.testing.assert_allclose(xs, x, rtol=0, atol=1e-12)
    np.testing.assert_allclose(us, u, rtol=0, atol=1e-12)
    cols = np.column_stack([x, 2 * x])
    np.testing.assert_allclose(robot.from_physical(robot.to_physical(cols)),
                               cols, atol=1e-12)


@pytest.mark.parametrize("nodes", [1, 2, 5, 8])
def test_gravity_factorization_is_exact_for_any_number_of_nodes(nodes):
    plant = elastic("arm6", gravity_nodes=nodes, equilibrium=ARM_POSE)
    for _ in range(5):
        x = random_state(plant, scale=1.5)
        f = plant.sdc_f(x, {})
        assert plant.check_sdc(x) <= 1e-10 * np.abs(f).max()


def test_gravity_factorization_is_the_jacobian_at_the_equilibrium():
    plant = elastic("arm6", equilibrium=ARM_POSE)
    model, data = plant.model, plant.model.createData()
    dg = pin.computeGeneralizedGravityDerivatives(model, data, ARM_POSE)
    M = plant.mass_matrix(ARM_POSE)
    A = plant.sdc(np.zeros(24)).A
    K = np.diag(plant.stiffness)
    np.testing.assert_allclose(A[6:12, :6], -np.linalg.solve(M, dg + K),
                               rtol=1e-12, atol=1e-12)


def test_gauss_legendre_unit_integrates_polynomials_exactly():
    s, w = gauss_legendre_unit(4)
    for k in range(8):
        assert w @ s ** k == pytest.approx(1.0 / (k + 1), rel=1e-14)


def test_five_nodes_leave_the_rank_one_touch_up_at_rounding():
    """The correction makes the identity exact; with the default five nodes
    it only has rounding to fix within a radian of the equilibrium."""
    plant = rigid_robot(load("arm6"), equilibrium=ARM_POSE)
    dyn = plant._dyn
    for _ in range(10):
        q = ARM_POSE + RNG.uniform(-1, 1, 6)
        dq = q - ARM_POSE
        G = sum(w * dyn.gravity_jacobian(ARM_POSE + s * dq)
                for s, w in zip(dyn.nodes, dyn.weights))
        rho = dyn.gravity(q) - dyn.gravity(ARM_POSE) - G @ dq
        assert np.abs(rho).max() <= 1e-9 * np.abs(dyn.gravity(q)).max()


def test_free_undamped_elastic_robot_conserves_energy():
    plant = elastic("planar3", damping=0.0, motor_damping=0.0,
                    equilibrium=[0.2, 0.1, -0.1])
    x0 = plant.to_physical(random_state(plant))
    u = np.zeros(3)                                # no motor torque at all
    sol = solve_ivp(lambda t, x: plant.physical_dynamics(x, u), (0.0, 2.0),
                    x0, method="DOP853", rtol=1e-12, atol=1e-12,
                    dense_output=True)
    assert sol.success
    E = [plant.energy(x) for x in sol.sol(np.linspace(0, 2, 201)).T]
    # relative to the sum of the magnitudes of the four energies at the start
    # (the potential's zero, the world frame's height, is arbitrary)
    q, v, th, w = np.split(x0, 4)
    scale = (0.5 * v @ plant.mass_matrix(q) @ v
             + abs(plant.potential_energy(q))
             + 0.5 * np.sum(plant.stiffness * (th - q) ** 2)
             + 0.5 * np.sum(plant.motor_inertia * w ** 2))
    assert np.ptp(E) <= 1e-8 * scale
    assert np.ptp(E) > 0.0                         # it did move


def test_rigid_robot_conserves_energy():
    plant = rigid_robot(load("arm6"))
    x0 = random_state(plant)
    u = np.zeros(6)
    sol = solve_ivp(lambda t, x: plant.physical_dynamics(x, u), (0.0, 1.0),
                    x0, method="DOP853", rtol=1e-12, atol=1e-12)
    E = [plant.energy(x) for x in sol.y.T]
    assert np.ptp(E) <= 1e-8 * abs(E[0])


# planar2.urdf: lengths, masses, COM distances, inertias about the COM
L1, M1, LC1, I1 = 0.5, 2.0, 0.25, 0.05
M2, LC2, I2 = 1.5, 0.2, 0.03
GRAV = 9.81


def planar2_closed_form(q, v):
    """M, C (Christoffel), g of a 2-link arm in a vertical plane, angles
    from the horizontal."""
    c2, s2 = np.cos(q[1]), np.sin(q[1])
    a = I1 + I2 + M1 * LC1 ** 2 + M2 * (L1 ** 2 + LC2 ** 2 + 2 * L1 * LC2 * c2)
    b = I2 + M2 * (LC2 ** 2 + L1 * LC2 * c2)
    d = I2 + M2 * LC2 ** 2
    M = np.array([[a, b], [b, d]])
    h = -M2 * L1 * LC2 * s2
    C = np.array([[h * v[1], h * (v[0] + v[1])], [-h * v[0], 0.0]])
    g = GRAV * np.array([(M1 * LC1 + M2 * L1) * np.cos(q[0])
                         + M2 * LC2 * np.cos(q[0] + q[1]),
                         M2 * LC2 * np.cos(q[0] + q[1])])
    return M, C, g


def test_planar_two_link_arm_equals_its_closed_form():
    model = load("planar2")
    model.gravity.linear = np.array([0.0, 0.0, -GRAV])
    plant = rigid_robot(model)
    data = model.createData()
    for _ in range(5):
        q, v = RNG.uniform(-3, 3, 2), RNG.uniform(-2, 2, 2)
        tau = RNG.normal(size=2)
        M, C, g = planar2_closed_form(q, v)
        np.testing.assert_allclose(plant.mass_matrix(q), M, rtol=1e-13)
        np.testing.assert_allclose(plant.gravity_torque(q), g, rtol=1e-13,
                                   atol=1e-13)
        np.testing.assert_allclose(
            pin.computeCoriolisMatrix(model, data, q, v), C, atol=1e-13)
        x = np.concatenate([q, v])
        f = np.concatenate([v, np.linalg.solve(M, tau - C @ v - g)])
        u = tau - plant.equilibrium_input
        np.testing.assert_allclose(plant.dynamics(0.0, x, u), f, rtol=1e-11,
                                   atol=1e-11)


def test_gear_ratio_reflects_motor_side_quantities():
    a = elastic("planar2", gear_ratio=1.0, motor_inertia=0.5,
                motor_damping=0.2)
    b = elastic("planar2", gear_ratio=10.0, motor_inertia=0.005,
                motor_damping=0.002)
    np.testing.assert_allclose(a.motor_inertia, b.motor_inertia)
    np.testing.assert_allclose(a.motor_damping, b.motor_damping)
    x = random_state(a)
    u = RNG.normal(size=2)
    # the same link-side system, torque 10 x smaller at the motor
    np.testing.assert_allclose(a.dynamics(0, x, u),
                               b.dynamics(0, x, u / 10.0), rtol=1e-12)
    np.testing.assert_allclose(b.equilibrium_input * 10, a.equilibrium_input)


def test_signal_names_come_from_the_joints():
    plant = elastic("planar2")
    assert plant.state_labels == [
        "q_joint1", "q_joint2", "dq_joint1", "dq_joint2", "theta_joint1",
        "theta_joint2", "dtheta_joint1", "dtheta_joint2"]
    assert plant.input_labels == ["tau_joint1", "tau_joint2"]
    assert rigid_robot(load("cartpole")).state_labels == [
        "q_slide", "q_hinge", "dq_slide", "dq_hinge"]
    assert "equilibrium q_e" in str(plant)


def test_plants_pickle_bit_identically():
    plant = elastic("arm6", equilibrium=ARM_POSE)
    clone = pickle.loads(pickle.dumps(plant))
    x = random_state(plant)
    u = RNG.normal(size=6)
    np.testing.assert_array_equal(clone.dynamics(0, x, u),
                                  plant.dynamics(0, x, u))
    np.testing.assert_array_equal(clone.sdc(x).A, plant.sdc(x).A)


def test_scaled_robot_model_scales_masses_and_inertias():
    model = load("arm6")
    scaled = scaled_robot_model(model, 0.9)
    q = RNG.uniform(-1, 1, 6)
    a, b = rigid_robot(model), rigid_robot(scaled)
    np.testing.assert_allclose(b.mass_matrix(q), 0.9 * a.mass_matrix(q),
                               rtol=1e-12)
    np.testing.assert_allclose(b.gravity_torque(q), 0.9 * a.gravity_torque(q),
                               rtol=1e-12, atol=1e-12)
    assert model.inertias[2].mass == pytest.approx(8.393)   # not modified


# ----------------------------------------------------------- bad inputs
BAD = [
    (lambda: rigid_robot("arm6.urdf"), SDREArgumentError,
     "model must be a pinocchio.Model"),
    (lambda: rigid_robot(load("wheel")), SDREArgumentError,
     r"nq == nv.*spin \(JointModelRUBZ, nq=2, nv=1\)"),
    (lambda: elastic_joint_robot(load("planar2"), -1.0, 1e-3),
     SDREArgumentError, r"stiffness must be finite and > 0"),
    (lambda: elastic_joint_robot(load("planar2"), [1.0, 2.0, 3.0], 1e-3),
     SDREDimensionError, r"stiffness must be a scalar or have 2 entries"),
    (lambda: elastic_joint_robot(load("planar2"), 100.0, 0.0),
     SDREArgumentError, r"motor_inertia must be finite and > 0"),
    (lambda: elastic_joint_robot(load("planar2"), 100.0, 1e-3,
                                 damping=np.nan),
     SDREArgumentError, r"damping must be finite and >= 0"),
    (lambda: elastic_joint_robot(load("planar2"), 100.0, 1e-3,
                                 gear_ratio="ten"),
     SDREArgumentError, r"gear_ratio must be a number or 2 numbers"),
    (lambda: rigid_robot(load("planar2"), equilibrium=[0.0]),
     SDREDimensionError, r"equilibrium, the link pose q_e, must have 2"),
    (lambda: rigid_robot(load("planar2"), gravity_nodes=0),
     SDREArgumentError, r"gravity_nodes must be an int >= 1"),
    (lambda: scaled_robot_model(load("planar2"), -0.9),
     SDREArgumentError, r"factor must be a finite number > 0"),
    (lambda: rest_to_rest([0.0, 1.0], [0.0], [1.0, 2.0], 1.0),
     SDREDimensionError, "same length"),
    (lambda: rigid_robot(load("planar2")).to_physical(np.zeros(3)),
     SDREDimensionError, r"x must have 4 rows"),
    (lambda: rigid_robot(load("planar2")).from_physical(np.zeros(4), 1.0),
     SDREDimensionError, r"u must have 2 rows"),
    (lambda: rest_to_rest([0.0, 1.0], [0.0], [1.0], 0.0),
     SDREArgumentError, "duration must be finite and > 0"),
]


@pytest.mark.parametrize("make, exc, match", BAD)
def test_bad_inputs_are_refused_with_a_reason(make, exc, match):
    with pytest.raises(exc, match=match):
        make()


def test_a_massless_robot_is_refused_with_a_reason():
    model = load("planar2")
    for i in range(1, model.njoints):
        model.inertias[i] = pin.Inertia.Zero()
    plant = rigid_robot(model)
    with pytest.raises(SDREArgumentError, match="not positive definite"):
        plant.sdc(np.zeros(4))


# ---------------------------------------------------------- feedforward
def reference(plant, t, q_start, q_end):
    return rest_to_rest(t, q_start, q_end, 0.8, 0.1)


@pytest.mark.parametrize("damping", [0.0, 0.5])
def test_elastic_feedforward_is_a_trajectory_of_the_plant(damping):
    plant = elastic("planar3", damping=damping, equilibrium=[0.2, 0.1, 0.0])
    t = np.linspace(0.0, 1.0, 101)
    q0 = np.array([0.2, 0.1, 0.0])
    ref = reference(plant, t, q0, q0 + [0.5, -0.4, 0.3])
    xd, ud, dxd = robot_feedforward(plant, t, *ref, derivative=True)
    worst = 0.0
    for i in range(t.size):
        f = plant.dynamics(t[i], xd[:, i], ud[:, i])
        worst = max(worst, np.abs(f - dxd[:, i]).max())
    assert worst <= 1e-7 * np.abs(dxd).max()
    np.testing.assert_allclose(xd[:3] + q0[:, None], ref[0], atol=1e-15)


def test_feedforward_holds_the_equilibrium_at_rest():
    plant = elastic("arm6", equilibrium=ARM_POSE)
    t = np.linspace(0.0, 0.1, 6)
    z = np.zeros((6, t.size))
    xd, ud = robot_feedforward(plant, t, ARM_POSE[:, None] + z, z, z, z, z)
    np.testing.assert_allclose(xd, 0.0, atol=1e-12)
    np.testing.assert_allclose(ud, 0.0, atol=1e-12)


def test_rigid_feedforward_is_the_inverse_dynamics():
    plant = rigid_robot(load("arm6"), damping=0.2, equilibrium=ARM_POSE)
    t = np.linspace(0.0, 1.0, 21)
    ref = reference(plant, t, ARM_POSE, ARM_POSE + 0.3)
    xd, ud, dxd = robot_feedforward(plant, t, *ref[:3], derivative=True)
    for i in range(t.size):
        np.testing.assert_allclose(plant.dynamics(0, xd[:, i], ud[:, i]),
                                   dxd[:, i], atol=1e-10)


def test_zoh_torque_gives_the_rotors_the_momentum_change_of_the_reference():
    """Held over ``[t_i, t_i+1)``, the 'zoh' torque satisfies the motor
    equation integrated over the interval, ``r u h = J Δθ̇ + B Δθ + ∫ τ_L``,
    with ``∫ τ_L`` computed here independently: Gauss quadrature of RNEA
    along the exact polynomial reference."""
    plant = elastic("planar2", damping=0.0)
    dt = 0.01
    t = np.arange(41) * dt
    q0, q1 = np.array([0.0, 0.0]), np.array([0.4, -0.3])
    ref = reference(plant, t, q0, q1)
    xd, ud = robot_feedforward(plant, t, *ref, sampling="zoh")
    xp, up = plant.to_physical(xd, ud)
    model, data = plant.model, plant.model.createData()
    s, w = gauss_legendre_unit(8)
    r, J, B = plant.gear_ratio, plant.motor_inertia, plant.motor_damping
    for i in range(t.size - 1):
        ts = t[i] + dt * s
        qs, dqs, ddqs = reference(plant, ts, q0, q1)[:3]
        integral = dt * sum(
            wk * pin.rnea(model, data, qs[:, k], dqs[:, k], ddqs[:, k])
            for k, wk in enumerate(w))
        momentum = J * (xp[6:, i + 1] - xp[6:, i]) \
            + B * (xp[4:6, i + 1] - xp[4:6, i]) + integral
        np.testing.assert_allclose(r * up[:, i] * dt, momentum, rtol=1e-8,
                                   atol=1e-11)
    # the last sample keeps its point value
    _, point = robot_feedforward(plant, t, *ref)
    assert ud[:, -1] == pytest.approx(point[:, -1], abs=0)


FF_BAD = [
    (lambda p, t, r: robot_feedforward("plant", t, *r), SDREArgumentError,
     "needs a robot from rigid_robot"),
    (lambda p, t, r: robot_feedforward(p, t, *r[:3]), SDREArgumentError,
     "up to its fourth derivative"),
    (lambda p, t, r: robot_feedforward(p, t, r[0][:1], *r[1:]),
     SDREDimensionError, r"q must have shape \(2, 11\)"),
    (lambda p, t, r: robot_feedforward(p, t[::-1], *r), SDREArgumentError,
     "strictly increasing"),
    (lambda p, t, r: robot_feedforward(p, t, *r, sampling="hold"),
     SDREArgumentError, "sampling must be one of"),
    (lambda p, t, r: robot_feedforward(rigid_robot(p.model), t, *r[:3],
                                       sampling="zoh"),
     SDREArgumentError, "sampling='zoh' is for the elastic robot"),
]


@pytest.mark.parametrize("call, exc, match", FF_BAD)
def test_feedforward_refuses_bad_input_with_a_reason(call, exc, match):
    plant = elastic("planar2")
    t = np.linspace(0, 1, 11)
    with pytest.raises(exc, match=match):
        call(plant, t, reference(plant, t, [0.0, 0.0], [0.1, 0.1]))


# ------------------------------------------------------------- tracking
def arm_tracking(error=1.0, t_final=0.5, dt=0.01):
    """The recommended loop (trajgen, integral action, sampled design) on
    the elastic 6-joint arm; the controller's model and feedforward carry
    `error` times the masses, inertias, stiffness and damping."""
    model = load("arm6")
    plant = elastic_joint_robot(model, ARM_K, ARM_JM, gear_ratio=100.0,
                                damping=ARM_K / 500, equilibrium=ARM_POSE,
                                name="arm")
    ctrl_model = elastic_joint_robot(
        scaled_robot_model(model, error), ARM_K * error, ARM_JM * error,
        gear_ratio=100.0, damping=ARM_K / 500 * error, equilibrium=ARM_POSE,
        name="model")
    t = np.arange(int(round(t_final / dt)) + 1) * dt
    goal = ARM_POSE + np.array([0.6, -0.4, 0.5, 0.3, 0.4, 0.5])
    ref = rest_to_rest(t, ARM_POSE, goal, 1.5, 0.05)
    xd, ud = robot_feedforward(ctrl_model, t, *ref, sampling="zoh")
    trajgen = feedforward_block(t, xd, ud, dt=dt)
    H = np.hstack([np.eye(12), np.zeros((12, 12))])
    C = np.hstack([np.eye(6), np.zeros((6, 18))])
    Q = np.diag(np.r_[np.full(6, 1e4), np.full(6, 1e2), np.full(6, 1e5)])
    ctrl = sdrectl.sdre_tracker(
        ctrl_model, Q, np.eye(6), H=H, feedfwd_pattern="trajgen",
        integral_action=C, design="sampled", dt=dt, name="controller")
    sim = sdrectl.discretize(plant, dt, method="rk4", substeps=2,
                             name="plant")
    loop = sdrectl.interconnect(
        [sim, trajgen, ctrl],
        outputs=list(plant.state_labels) + list(plant.input_labels))
    resp = ct.input_output_response(loop, t, initial_state=np.zeros(30))
    x, u = resp.outputs[:24], resp.outputs[24:]
    return t, x, u, xd, ud, plant, ctrl


# the nominal bound is the plant's RK4 discretization (two 5 ms substeps
# per sample); measured 4.6e-7 and 4.2e-6 rad
@pytest.mark.parametrize("error, bound", [(1.0, 2e-6), (0.9, 2e-5)])
def test_elastic_arm_tracks_a_rest_to_rest_motion(error, bound):
    t, x, u, xd, ud, plant, ctrl = arm_tracking(error)
    e = np.abs(x[:6] - xd[:6]).max()
    assert e <= bound
    assert np.abs(x[:6, -1] - xd[:6, 0]).max() > 0.01    # it did move
    # one Riccati solve per step at most (fewer where the robot waits at
    # rest during the first five samples and the cache sees the same inputs)
    assert len(ctrl.log) == t.size
    assert t.size - 5 <= ctrl.nsolves <= t.size
    summary = ctrl.log.summary()
    assert summary["all_ok"]
    # the torque stays close to the feedforward's
    assert np.abs(u - ud).max() <= 0.05 * np.abs(
        ud + plant.equilibrium_input[:, None]).max()


def test_the_example_of_the_robots_page_runs(capsys, monkeypatch):
    """docs/robots.md, "A first example" (the module's runnable example)."""
    import re
    page = Path(__file__).resolve().parents[1] / "docs" / "robots.md"
    code = re.search(r"## A first example\n.*?```python\n(.*?)```",
                     page.read_text(encoding="utf-8"), re.S).group(1)
    monkeypatch.chdir(page.parents[1])
    namespace = {}
    exec(compile(code, str(page), "exec"), namespace)
    out = capsys.readouterr().out
    assert "['q_joint1', 'q_joint2'] ['tau_joint1', 'tau_joint2']" in out
    assert namespace["error"] < 1e-5
    assert namespace["arm"].check_sdc(np.full(8, 0.3)) < 1e-10
    assert namespace["ctrl"].nsolves <= namespace["t"].size


@pytest.mark.parametrize("make", [
    lambda: rigid_robot(load("planar2"), damping=0.05, equilibrium=[0.3, 0.2]),
    lambda: elastic("planar2", equilibrium=[0.3, 0.2])], ids=["rigid", "elastic"])
def test_the_sdre_regulator_holds_the_equilibrium_pose(make):
    """The origin of the system is the pose q_e held at rest, so the plain
    regulator brings the robot there, against gravity."""
    plant = make()
    n = plant.njoints
    Q = np.diag(np.r_[np.full(n, 100.0), np.ones(plant.nstates - n)])
    ctrl, loop = sdrectl.create_sdre_iosystem(plant, Q, np.eye(n), dt=0.02,
                                             design="sampled", substeps=4)
    x0 = np.zeros(plant.nstates)
    x0[:n] = [0.4, -0.3]
    t = np.arange(151) * 0.02
    resp = ct.input_output_response(loop, t, X0=x0)
    xp = plant.to_physical(resp.states[:, -1])
    np.testing.assert_allclose(xp[:n], [0.3, 0.2], atol=1e-4)
    assert np.abs(resp.states[:, -1]).max() <= 1e-3 * np.abs(x0).max()


# ------------------------------------------- stretch: the 2-RRR from a URDF
def rrr2_from_urdf():
    """The paper's 2-RRR as an open tree (tests/data/rrr2_open_tree.urdf,
    RRR2_DEFAULTS) closed at S by one of Pinocchio's rigid constraints."""
    from sdrectl.plants import RRR2_DEFAULTS
    p = RRR2_DEFAULTS
    model = load("rrr2_open_tree")
    model.gravity.linear = np.array([0.0, -p["g"], 0.0])
    at = lambda a: pin.SE3(np.eye(3), np.array([a, 0.0, 0.0]))  # noqa: E731
    closure = pin.RigidConstraintModel(
        pin.ContactType.CONTACT_3D, model, model.getJointId("theta5"),
        at(p["a5"]), model.getJointId("theta4"), at(p["a4"]),
        pin.ReferenceFrame.LOCAL)
    models = pin.StdVec_RigidConstraintModel()
    models.append(closure)
    datas = pin.StdVec_RigidConstraintData()
    datas.append(closure.createData())
    data = model.createData()
    pin.initConstraintDynamics(model, data, models, datas)
    order = [list(model.names).index(f"theta{i}") - 1 for i in range(1, 6)]
    return model, data, models, datas, order


def test_the_2rrr_from_a_urdf_agrees_with_the_hand_built_plant():
    """Pinocchio's constraint dynamics of the URDF open tree, fed with the
    transmission torques, gives the 2-RRR plant's link accelerations
    (sdrectl.plants.rrr2, paper Section 2 machinery) to 1e-8 relative.
    The closure is a 3-D point contact whose z row is void (a planar
    robot); the proximal solver handles the redundancy."""
    from sdrectl.plants import RRR2_DEFAULTS, elastic_2rrr
    p = RRR2_DEFAULTS
    model, data, models, datas, order = rrr2_from_urdf()
    prox = pin.ProximalSettings(1e-14, 1e-12, 50)
    plant = elastic_2rrr()
    k = np.array([p[f"k{i}"] for i in (1, 2, 3)])
    d = np.array([p[f"d{i}"] for i in (1, 2, 3)])
    x0 = plant.initial_state()
    for _ in range(10):
        x = x0.copy()
        x[:3] += RNG.uniform(-0.05, 0.05, 3)
        x[3:6] = RNG.uniform(-1, 1, 3)
        x[6:9] = x[:3] + RNG.uniform(-1e-3, 1e-3, 3)
        x[9:] = x[3:6] + RNG.uniform(-0.1, 0.1, 3)
        q, v, tau = np.zeros(5), np.zeros(5), np.zeros(5)
        q[order] = plant.full_configuration(x)
        v[order] = plant.full_velocity(x)
        tau[order[:3]] = k * (x[6:9] - x[:3]) + d * (x[9:] - x[3:6])
        # the hand-built plant's configuration closes the URDF's loop
        pin.forwardKinematics(model, data, q)
        S5 = data.oMi[model.getJointId("theta5")].act(np.array([p["a5"], 0, 0]))
        S4 = data.oMi[model.getJointId("theta4")].act(np.array([p["a4"], 0, 0]))
        assert np.abs(S5 - S4).max() < 1e-12
        ddq = np.asarray(pin.constraintDynamics(model, data, q, v, tau,
                                                models, datas, prox))
        ref = plant.dynamics(0.0, x, np.zeros(3))[3:6]
        assert np.abs(ddq[order[:3]] - ref).max() <= 1e-8 * np.abs(ref).max()
