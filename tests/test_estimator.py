"""Tests of the state-dependent estimator block (sdrectl.estimator)."""

import pickle

import numpy as np
import pytest
import control as ct

import sdrectl
from sdrectl import sdre_estimator, sdresys


# --- plants used below --------------------------------------------------------
def lti_pair(seed=0, n=3, m=1, p=2):
    """A random stable LTI plant whose (C, A) is observable (stable, so
    that two simulations that differ by rounding stay 1e-10 apart)."""
    rng = np.random.default_rng(seed)
    while True:
        A = rng.normal(size=(n, n))
        A -= (max(np.linalg.eigvals(A).real) + 0.5) * np.eye(n)
        B = rng.normal(size=(n, m))
        C = rng.normal(size=(p, n))
        if np.linalg.matrix_rank(ct.obsv(A, C)) == n:
            return A, B, C


def as_sdre(A, B, C, dt=0, outputs=None):
    """The LTI plant as a constant-coefficient SDRESystem."""
    n, m = B.shape
    p = C.shape[0]
    return sdresys(lambda x, q: A, lambda x, q: B, lambda x, q: C,
                   states=[f"x[{i}]" for i in range(n)],
                   inputs=[f"u[{i}]" for i in range(m)],
                   outputs=outputs or [f"y[{i}]" for i in range(p)], dt=dt,
                   name="sys")


def weights(m, p):
    return 0.3 * np.eye(m) + 0.05, np.diag(np.linspace(0.1, 0.2, p))


# --- LTI: the differential form is python-control's estimator -----------------
@pytest.mark.parametrize("seed, n, m, p", [(0, 2, 1, 1), (1, 3, 1, 2),
                                           (2, 4, 2, 2)])
def test_differential_form_equals_python_control_on_lti(seed, n, m, p):
    A, B, C = lti_pair(seed, n, m, p)
    QN, RN = weights(m, p)
    ref = ct.create_estimator_iosystem(ct.ss(A, B, C, 0, name="sys"), QN, RN)
    est = sdre_estimator(as_sdre(A, B, C), QN, RN)
    assert est.state_labels == ref.state_labels
    assert est.input_labels == ref.input_labels
    assert est.output_labels == ref.output_labels
    rng = np.random.default_rng(seed)
    for _ in range(3):
        x = rng.normal(size=n + n * n)
        x[n:] = (lambda M: (M @ M.T).ravel())(x[n:].reshape(n, n))
        u = rng.normal(size=p + m)
        np.testing.assert_allclose(est.dynamics(0, x, u),
                                   ref.dynamics(0, x, u), rtol=1e-12,
                                   atol=1e-12)
    T = np.linspace(0, 3, 61)
    U = np.vstack([np.sin(T + k) for k in range(p + m)])
    _, P0, _ = ct.lqe(A, B, C, QN, RN)
    X0 = np.concatenate([rng.normal(size=n), 2 * P0.ravel()])
    opts = dict(solve_ivp_kwargs=dict(rtol=1e-11, atol=1e-12))
    # the diagnostics do not change the numbers; without them it is faster
    est = sdre_estimator(as_sdre(A, B, C), QN, RN, diagnostics=False)
    a = ct.input_output_response(est, T, U, X0, **opts)
    b = ct.input_output_response(ref, T, U, X0, **opts)
    np.testing.assert_allclose(a.states, b.states, rtol=0, atol=1e-10)
    np.testing.assert_allclose(a.outputs, b.outputs, rtol=0, atol=1e-10)


@pytest.mark.parametrize("indices", [
    dict(control_indices=[0]), dict(control_indices=1),
    dict(disturbance_indices=1), dict(disturbance_indices=["u[1]"]),
    dict(control_indices=["u[0]"])])
def test_control_and_disturbance_indices_as_python_control(indices):
    A, B, C = lti_pair(8, 3, 2, 2)
    QN, RN = np.array([[0.2]]), np.diag([0.1, 0.2])
    ref = ct.create_estimator_iosystem(ct.ss(A, B, C, 0, name="sys"), QN,
                                       RN, **indices)
    est = sdre_estimator(as_sdre(A, B, C), QN, RN, **indices)
    assert est.input_labels == ref.input_labels == ["y[0]", "y[1]", "u[0]"]
    rng = np.random.default_rng(8)
    x = np.concatenate([rng.normal(size=3), np.eye(3).ravel()])
    u = rng.normal(size=3)
    np.testing.assert_allclose(est.dynamics(0, x, u), ref.dynamics(0, x, u),
                               rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("indices, message", [
    (dict(control_indices=["tau", "w"]), r"'w' is not an input of the "
     r"model \(\['tau'\]\)"),
    (dict(control_indices=3), "must count at most the model's 1 inputs"),
    (dict(control_indices=[0], disturbance_indices=[0]), "not both"),
    (dict(disturbance_indices=1.5), "must be an int, a slice or a list"),
])
def test_bad_control_and_disturbance_indices(indices, message):
    with pytest.raises(sdrectl.SDREArgumentError, match=message):
        sdre_estimator(pendulum(), 0.1, 1e-4, **indices)


def test_differential_form_default_initial_covariance_is_lqe():
    A, B, C = lti_pair(3)
    QN, RN = weights(1, 2)
    est = sdre_estimator(as_sdre(A, B, C), QN, RN)
    _, P, _ = ct.lqe(A, B, C, QN, RN)
    x0 = est.initial_state([1.0, 2.0, 3.0])
    np.testing.assert_allclose(x0[3:].reshape(3, 3), P, rtol=1e-9)
    assert x0[:3].tolist() == [1.0, 2.0, 3.0]


# --- LTI: the algebraic form's gain is lqe's -----------------------------------
@pytest.mark.parametrize("seed, n, m, p", [(0, 2, 1, 1), (1, 3, 1, 2),
                                           (2, 4, 2, 2), (4, 5, 2, 1)])
@pytest.mark.parametrize("warm_start", [False, True])
def test_algebraic_gain_equals_lqe(seed, n, m, p, warm_start):
    A, B, C = lti_pair(seed, n, m, p)
    QN, RN = weights(m, p)
    G = np.random.default_rng(seed).normal(size=(n, m))
    est = sdre_estimator(as_sdre(A, B, C), QN, RN, G=G, form="algebraic",
                         warm_start=warm_start)
    W = G @ QN @ G.T            # ct.lqe refuses the rounding asymmetry
    L, _, _ = ct.lqe(A, np.eye(n), C, (W + W.T) / 2, RN)
    for x in ([0.1] * n, [1.0] * n):
        np.testing.assert_allclose(est.gain(x), L, rtol=1e-8, atol=1e-10)
    assert est.state_labels == [f"xhat[{i}]" for i in range(n)]
    assert est.log.summary()["all_stabilizable"] is True


def test_algebraic_update_is_the_steady_state_filter():
    A, B, C = lti_pair(5)
    QN, RN = weights(1, 2)
    est = sdre_estimator(as_sdre(A, B, C), QN, RN, form="algebraic")
    L, _, _ = ct.lqe(A, B, C, QN, RN)
    xhat, y, u = np.array([0.3, -1.0, 2.0]), np.array([0.5, 0.1]), [0.7]
    expected = A @ xhat + B @ u + L @ (y - C @ xhat)
    np.testing.assert_allclose(est.dynamics(0, xhat, np.r_[y, u]), expected,
                               rtol=1e-9)


# --- LTI: the discrete form is python-control's discrete estimator -----------
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_discrete_form_equals_python_control(seed):
    A, B, C = lti_pair(seed, 3, 1, 2)
    sysd = ct.c2d(ct.ss(A, B, C, 0, name="sys"), 0.1)
    QN, RN = weights(1, 2)
    ref = ct.create_estimator_iosystem(sysd, QN, RN)
    est = sdre_estimator(as_sdre(sysd.A, sysd.B, sysd.C, dt=0.1), QN, RN)
    assert est.dt == 0.1
    assert (est.state_labels, est.input_labels, est.output_labels) == \
        (ref.state_labels, ref.input_labels, ref.output_labels)
    T = np.arange(40) * 0.1
    U = np.vstack([np.sin(T + k) for k in range(3)])
    X0 = np.concatenate([[1.0, -1.0, 0.5], np.eye(3).ravel()])
    a = ct.input_output_response(est, T, U, X0)
    b = ct.input_output_response(ref, T, U, X0)
    np.testing.assert_allclose(a.states, b.states, rtol=0, atol=1e-10)


def test_discrete_algebraic_gain_is_the_predictor_gain_of_dlqe():
    A, B, C = lti_pair(1, 3, 1, 2)
    sysd = ct.c2d(ct.ss(A, B, C, 0), 0.05)
    QN, RN = weights(1, 2)
    est = sdre_estimator(as_sdre(sysd.A, sysd.B, sysd.C, dt=0.05), QN, RN,
                         form="algebraic")
    L, P, _ = ct.dlqe(sysd.A, sysd.B, sysd.C, QN, RN)
    # dlqe's gain is the predictor's, A P C^T (RN + C P C^T)^-1, the one
    # python-control's discrete estimator corrects with
    CPC = sysd.C @ P @ sysd.C.T
    np.testing.assert_allclose(
        L, sysd.A @ P @ sysd.C.T @ np.linalg.inv(RN + CPC), rtol=1e-9)
    np.testing.assert_allclose(est.gain([1.0, 0.0, 0.0]), L, rtol=1e-8,
                               atol=1e-10)


# --- create_sdre_iosystem(..., estimator=) is create_statefbk_iosystem's ------
def plant_pair(dt=0):
    """An LTI plant measured by two outputs, as ct.ss and as SDRESystem."""
    A, B, C = lti_pair(7, 3, 1, 2)
    if dt:
        sysd = ct.c2d(ct.ss(A, B, C, 0), dt)
        A, B, C = sysd.A, sysd.B, sysd.C
    return ct.ss(A, B, C, 0, dt=dt, name="sys", inputs=["u[0]"],
                 outputs=["y[0]", "y[1]"],
                 states=["x[0]", "x[1]", "x[2]"]), as_sdre(A, B, C, dt=dt)


def closed_loops(pattern, dt=0, integral=False):
    """``(ours, python-control's)`` closed loops and our controller."""
    ss_sys, plant = plant_pair(dt)
    QN, RN = weights(1, 2)
    Q, R = np.diag([1.0, 2.0, 3.0]), np.array([[0.5]])
    C_int = np.array([[1.0, 0.0, 0.0]]) if integral else None
    if integral:
        Q = np.diag([1.0, 2.0, 3.0, 4.0])
    est = sdre_estimator(plant, QN, RN, diagnostics=False)
    ref_est = ct.create_estimator_iosystem(ss_sys, QN, RN)
    if pattern == "regulator":
        ctrl, ours = sdrectl.create_sdre_iosystem(plant, Q, R, estimator=est,
                                                  warm_start=False,
                                                  diagnostics=False)
    elif pattern == "trajgen":
        ctrl, ours = sdrectl.create_sdre_iosystem(
            plant, Q, R, feedfwd_pattern=pattern, integral_action=C_int,
            estimator=est, warm_start=False, diagnostics=False, H=np.eye(3))
    else:       # one reference (python-control's kf is m x m): H x = r
        H, Qy = np.array([[1.0, 0.0, 0.0]]), np.array([[3.0]])
        ctrl, ours = sdrectl.create_sdre_iosystem(
            plant, Qy, R, H=H, feedfwd_pattern=pattern, estimator=est,
            warm_start=False, diagnostics=False)
        Q = H.T @ Qy @ H
    lqr = ct.dlqr if dt else ct.lqr
    K, _, _ = lqr(ss_sys, Q, R, integral_action=C_int)
    extra = {}
    if pattern == "refgain":
        extra["feedfwd_gain"] = ctrl.frozen_gains([1.0, 1.0, 1.0])[1]
    ref_ctrl, ref = ct.create_statefbk_iosystem(
        ss_sys, K, estimator=ref_est, integral_action=C_int,
        feedfwd_pattern="trajgen" if pattern == "regulator" else pattern,
        **extra)
    return ours, ref, ctrl, ref_ctrl


@pytest.mark.parametrize("pattern, integral", [
    ("regulator", False), ("trajgen", False), ("trajgen", True),
    ("refgain", False)])
@pytest.mark.parametrize("dt", [0, 0.1])
def test_create_sdre_iosystem_with_estimator_equals_python_control(
        pattern, integral, dt):
    ours, ref, ctrl, _ = closed_loops(pattern, dt, integral)
    n, q = 3, int(integral)
    # states: plant, estimator, integrators (python-control: plant,
    # integrators, estimator)
    order = list(range(n)) + list(range(n + q, ref.nstates)) \
        + list(range(n, n + q))
    def bare(labels):                   # without the subsystem prefix
        return [s.rsplit("_", 1)[-1] for s in labels[:ref.nstates - q]]
    assert bare(ours.state_labels) == bare([ref.state_labels[i]
                                            for i in order])
    assert ours.state_labels[-1] == ("sdre_tracker_xI[0]" if q else
                                     "sdre_estimator_P[2,2]")
    assert ours.output_labels == ref.output_labels
    assert ctrl.input_labels[-n:] == [f"xhat[{i}]" for i in range(n)]
    m = ref.ninputs if pattern != "regulator" else 0
    if m:
        assert ours.input_labels == ref.input_labels
    P0 = np.eye(n)
    X_ref = np.concatenate([[1.0, -0.5, 0.3], np.zeros(q), [0.0, 0.2, 0.0],
                            P0.ravel()])
    rng = np.random.default_rng(1)
    for _ in range(3):                  # the closed loops' right-hand sides
        X = X_ref + 0.1 * rng.normal(size=X_ref.size)
        U = rng.normal(size=ref.ninputs) if m else np.zeros(ref.ninputs)
        np.testing.assert_allclose(ours.dynamics(0, X[order], U[:m]),
                                   ref.dynamics(0, X, U)[order], rtol=1e-10,
                                   atol=1e-10)
    T = np.arange(0, 3, dt) if dt else np.linspace(0, 3, 31)
    U = np.vstack([np.sin(T + k) for k in range(ref.ninputs)]) * bool(m)
    opts = {} if dt else dict(solve_ivp_kwargs=dict(rtol=1e-8, atol=1e-10))
    a = ct.input_output_response(ours, T, U[:m] if m else 0, X_ref[order],
                                 **opts)
    b = ct.input_output_response(ref, T, U, X_ref, **opts)
    # discrete: the same steps; continuous: each run's own integration
    # error (rtol 1e-8, kinks of the interpolated input at every point),
    # the right-hand sides above being equal to 1e-10
    tol = 1e-10 if dt else 1e-5
    np.testing.assert_allclose(a.states, b.states[order], rtol=0, atol=tol)
    np.testing.assert_allclose(a.outputs, b.outputs, rtol=0, atol=tol)


def test_python_controls_own_estimator_can_feed_an_sdre_controller():
    ss_sys, plant = plant_pair()
    QN, RN = weights(1, 2)
    theirs = ct.create_estimator_iosystem(ss_sys, QN, RN)
    ours = sdre_estimator(plant, QN, RN, diagnostics=False)
    loops = [sdrectl.create_sdre_iosystem(plant, np.eye(3), 0.5, estimator=e,
                                          warm_start=False)[1]
             for e in (ours, theirs)]
    X = np.concatenate([[1.0, -0.5, 0.3, 0.0, 0.2, 0.0], np.eye(3).ravel()])
    np.testing.assert_allclose(loops[0].dynamics(0, X, []),
                               loops[1].dynamics(0, X, []), rtol=1e-12,
                               atol=1e-12)


# --- a nonlinear pendulum measured by its angle ------------------------------
DAMPING = 0.5


def pendulum_A(x, params):
    # theta'' = -sin(theta) - b omega + tau, with sin(theta) = sinc * theta
    return [[0.0, 1.0], [-np.sinc(x[0] / np.pi), -DAMPING]]


def pendulum_B(x, params):
    return [[0.0], [1.0]]


def pendulum_C(x, params):
    return [[1.0, 0.0]]


def pendulum(dt=0):
    plant = sdresys(pendulum_A, pendulum_B, pendulum_C,
                    states=["theta", "omega"], inputs=["tau"],
                    outputs=["angle"], name="pendulum")
    return sdrectl.discretize(plant, dt) if dt else plant


def noisy(plant):
    """The pendulum driven by ``u + w`` and measured as ``angle + v``."""
    return ct.interconnect(
        [plant, ct.summing_junction(["u", "w"], "tau", name="torque"),
         ct.summing_junction(["angle", "v"], "y", name="sensor")],
        inputs=["u", "w", "v"], outputs=["y"], name="noisy",
        dt=plant.dt)


@pytest.mark.parametrize("form, jacobian", [
    ("differential", False), ("algebraic", False), ("differential", True),
    ("algebraic", True)])
def test_pendulum_estimate_converges_from_a_wrong_initial_estimate(
        form, jacobian):
    plant = pendulum()
    est = sdre_estimator(plant, QN=0.1, RN=1e-4, form=form,
                         jacobian=jacobian, control_labels=["tau"])
    loop = ct.interconnect([plant, est], inputs=["tau"],
                           outputs=["xhat[0]", "xhat[1]"])
    T = np.linspace(0, 8, 81)
    # a large swing (the nonlinearity matters), the estimate at rest
    x0 = np.concatenate([[2.0, 0.0], est.initial_state([0.0, 0.0])])
    resp = ct.input_output_response(
        loop, T, np.sin(T), x0,
        solve_ivp_kwargs=dict(rtol=1e-7, atol=1e-9))
    error = np.abs(resp.states[:2] - resp.outputs)
    assert error[:, 0].max() == 2.0
    assert error[:, T >= 6].max() < 1e-4
    assert np.abs(resp.states[0]).max() > 1.5        # a large swing
    summary = est.log.summary()
    assert summary["all_stabilizable"] is True       # (C, A) detectable
    assert est.log.measurement_detectable.all()
    assert (est.log.measurement_detectability_margin > 1e-3).all()


def linearized_covariance(dt, QN, RN, theta):
    """The a priori steady-state error covariance of the discrete Kalman
    filter of the pendulum linearized at the angle `theta` (ZOH over dt)."""
    A = [[0, 1], [-np.cos(theta), -DAMPING]]
    sysd = ct.c2d(ct.ss(A, [[0], [1]], [[1, 0]], 0), dt)
    _, P, _ = ct.dlqe(sysd.A, sysd.B, sysd.C, QN, RN)
    return P


def linear_filter_rms(dt, QN, RN, W, V, window):
    """RMS error of the steady Kalman filter of the pendulum linearized at
    rest, run on the linearized plant with the noise sequences W, V."""
    sysd = ct.c2d(ct.ss([[0, 1], [-1, -DAMPING]], [[0], [1]], [[1, 0]], 0),
                  dt)
    A, B, C = sysd.A, sysd.B[:, 0], sysd.C[0]
    L = ct.dlqe(A, sysd.B, sysd.C, QN, RN)[0][:, 0]
    x, xhat, errors = np.zeros(2), np.zeros(2), []
    for w, v in zip(W, V):
        errors.append(x - xhat)
        xhat = A @ xhat + L * (C @ x + v - C @ xhat)
        x = A @ x + B * w
    return np.sqrt(np.mean(np.array(errors)[window] ** 2, axis=0))


@pytest.mark.parametrize("form, jacobian", [
    ("differential", False), ("algebraic", False),
    pytest.param("differential", True, marks=pytest.mark.slow),
    pytest.param("algebraic", True, marks=pytest.mark.slow)])
def test_pendulum_rms_estimation_error_is_below_the_linearized_bound(
        form, jacobian):
    """Noise as seeded exogenous inputs: a process noise torque ``w`` of
    covariance QN per sample and an angle noise ``v`` of covariance RN.
    The bound: near an angle theta the pendulum is its linearization
    there, whose steady Kalman filter has the a priori error covariance
    P(theta) (dlqe of the ZOH pair); over the angles the swing visits, the
    RMS error is about sqrt(max P_ii(theta)).  An RMS over 1000
    correlated samples spreads: for the linear filter its 99.9th
    percentile is 1.35 sqrt(P_ii) (190 windows of a 200000-step linear
    simulation), so the bound is 1.5 sqrt(max P_ii(theta)).  This seed's
    noise is a bad draw (the linear filter itself gets 1.28 and 1.41 on
    it), so the test also compares with that filter run on the same noise,
    the draw's luck removed: the nonlinear estimators are within 2 % of
    it, the test allows 10 %.  An estimate that is not corrected (the
    plant's own swing, below) is far above both.
    """
    dt, QN, RN = 0.02, 1e-3, 1e-4
    plant = pendulum(dt)
    est = sdre_estimator(plant, QN, RN, form=form, jacobian=jacobian,
                         measurement_labels=["y"], control_labels=["u"],
                         diagnostics=False)
    loop = ct.interconnect([noisy(plant), est], inputs=["u", "w", "v"],
                           outputs=["xhat[0]", "xhat[1]"], dt=dt)
    T = np.arange(0, 25, dt)
    rng = np.random.default_rng(20)
    U = np.vstack([0.5 * np.sin(T),
                   rng.normal(scale=np.sqrt(QN), size=T.size),
                   rng.normal(scale=np.sqrt(RN), size=T.size)])
    x0 = np.concatenate([[1.0, 0.0], est.initial_state([0.0, 0.0])])
    resp = ct.input_output_response(loop, T, U, x0)
    steady = T >= 5
    error = resp.states[:2, steady] - resp.outputs[:, steady]
    rms = np.sqrt(np.mean(error ** 2, axis=1))
    swing = np.abs(resp.states[0]).max()
    worst = np.max([np.diag(linearized_covariance(dt, QN, RN, theta))
                    for theta in np.linspace(0, swing, 16)], axis=0)
    bound = 1.5 * np.sqrt(worst)
    assert np.all(rms < bound), (rms, bound)
    linear = linear_filter_rms(dt, QN, RN, U[1], U[2], steady)
    assert np.all(rms < 1.1 * linear), (rms, linear)
    # the test can fail: without the correction the error is far larger
    open_loop = np.sqrt(np.mean((resp.states[:2, steady]) ** 2, axis=1))
    assert np.all(open_loop > 5 * bound)


# --- an unobservable measurement -------------------------------------------------
def integrator_measured_by_its_velocity():
    """x' = v, v' = -v + u, measured by v only: x is unobservable and not
    stable (a free integrator), so (C, A) is not detectable anywhere."""
    return sdresys(lambda x, p: [[0.0, 1.0], [0.0, -1.0]],
                   lambda x, p: [[0.0], [1.0]], lambda x, p: [[0.0, 1.0]],
                   states=["x", "v"], inputs=["u"], outputs=["speed"])


def test_unobservable_measurement_is_refused_by_the_algebraic_form():
    est = sdre_estimator(integrator_measured_by_its_velocity(), 1.0, 0.1,
                         form="algebraic")
    with pytest.raises(sdrectl.RiccatiError, match="sdre_estimator: .*"
                       "at t=0, xhat="):
        est.dynamics(0, [1.0, 0.0], [0.0, 0.0])
    assert est.log.raw.action.tolist() == ["raised"]


def test_unobservable_measurement_is_logged_as_not_detectable():
    est = sdre_estimator(integrator_measured_by_its_velocity(), 1.0, 0.1,
                         on_failure="warn")
    with pytest.warns(RuntimeWarning, match="not detectable"):
        est.dynamics(0, [1.0, 0.0] + [1.0, 0, 0, 1.0], [0.0, 0.0])
    log = est.log.raw
    assert log.measurement_detectable.tolist() == [False]
    assert log.measurement_detectability_margin[0] < 1e-8
    assert log.action.tolist() == ["warned"]
    assert est.log.summary()["all_stabilizable"] is False


def test_the_default_differential_form_raises_when_not_detectable():
    est = sdre_estimator(integrator_measured_by_its_velocity(), 1.0, 0.1)
    with pytest.raises(sdrectl.RiccatiError, match="not detectable"):
        est.dynamics(0, [1.0, 0.0] + [1.0, 0, 0, 1.0], [0.0, 0.0])


def near_unobservable(eps):
    """Two undamped oscillators (their modes must be observed) measured as
    ``y = theta1 + (cos(theta1) + eps) theta2``: at theta1 = pi/2 the
    second is barely seen."""
    def A(x, p):
        return [[0, 1, 0, 0], [-np.sinc(x[0] / np.pi), 0, 0, 0],
                [0, 0, 0, 1], [0, 0, -4.0, 0]]

    return sdresys(A, lambda x, p: [[0.0], [1.0], [0.0], [1.0]],
                   lambda x, p: [[1.0, 0.0, np.cos(x[0]) + eps, 0.0]],
                   states=["theta1", "omega1", "theta2", "omega2"],
                   inputs=["tau"], outputs=["y"])


def test_a_near_unobservable_estimate_shows_in_the_log():
    est = sdre_estimator(near_unobservable(1e-7), 0.1, 1e-4,
                         form="algebraic", on_failure="hold")
    est.gain([0.0, 0.0, 0.0, 0.0], t=0.0)
    est.gain([np.pi / 2, 0.0, 0.0, 0.0], t=1.0)
    margins = est.log.measurement_detectability_margin
    assert margins[0] > 1e-2
    assert margins[1] < 1e-6                    # barely observable there
    assert est.log.raw.action.tolist()[0] == "solved"


# --- bad inputs -----------------------------------------------------------------
@pytest.mark.parametrize("kwargs, error, message", [
    (dict(QN=np.eye(2)), sdrectl.SDREDimensionError,
     r"QN must have shape \(1, 1\) \(covariance of the 1 process noise "
     r"inputs \(the model's inputs, G = B\(x\)\)\); received shape \(2, 2\)"),
    (dict(RN=np.eye(2)), sdrectl.SDREDimensionError,
     r"RN must have shape \(1, 1\) \(covariance of the 1 measurements "
     r"\['angle'\]\); received shape \(2, 2\)"),
    (dict(G=np.ones((3, 1))), sdrectl.SDREDimensionError,
     r"G must have shape \(2, 1\) \(noise input matrix: 2 rows"),
    (dict(G=np.eye(2)), sdrectl.SDREDimensionError,
     r"QN must have shape \(2, 2\)"),
    (dict(RN=0.0), sdrectl.SDREArgumentError, "RN must be .*positive "
     "definite"),
    (dict(RN=-1.0), sdrectl.SDREArgumentError, "RN"),
    (dict(QN=-1.0), sdrectl.SDREArgumentError, "QN must be .*semidefinite"),
    (dict(P0=np.eye(3)), sdrectl.SDREDimensionError,
     r"P0 must have shape \(2, 2\)"),
    (dict(P0=[[1.0, 2.0], [0.0, 1.0]]), sdrectl.SDREArgumentError,
     "P0 must be symmetric"),
    (dict(form="steady"), sdrectl.SDREArgumentError,
     r"form must be one of \('differential', 'algebraic'\); received "
     "'steady'"),
    (dict(on_failure="ignore"), sdrectl.SDREArgumentError, "on_failure"),
    (dict(measurement_labels=["a", "b"]), sdrectl.SDREDimensionError,
     "measurement_labels must name 1 signals; received 2"),
    (dict(estimate_labels="xhat"), sdrectl.SDREArgumentError,
     "estimate_labels must be a list of 2 names or a format string"),
    (dict(covariance_labels="P[{i}]"), sdrectl.SDREArgumentError,
     "covariance_labels must be .* with '{i}' and '{j}'"),
])
def test_bad_arguments_are_refused_with_a_message(kwargs, error, message):
    args = dict(QN=0.1, RN=1e-4)
    args.update(kwargs)
    with pytest.raises(error, match=message):
        sdre_estimator(pendulum(), **args)


def test_an_unknown_option_is_refused_and_the_signature_lists_the_options():
    import inspect
    with pytest.raises(TypeError, match="unexpected keyword argument 'Q'"):
        sdre_estimator(pendulum(), 0.1, 1e-4, Q=1.0)
    parameters = inspect.signature(sdre_estimator).parameters
    assert list(parameters)[:5] == ["model", "QN", "RN", "P0", "G"]
    assert parameters["form"].default == "differential"
    assert parameters["measurement_labels"].default is None


def test_a_model_that_is_not_an_sdre_system_is_refused():
    with pytest.raises(sdrectl.SDREArgumentError,
                       match="must be an sdrectl.SDRESystem .* received "
                       "StateSpace"):
        sdre_estimator(ct.ss([[0.0]], [[1.0]], [[1.0]], 0), 1.0, 1.0)


def test_a_callable_G_of_the_wrong_shape_is_refused_when_evaluated():
    est = sdre_estimator(pendulum(), 0.1, 1e-4, form="algebraic",
                         G=lambda x, p: np.ones((2, 2)))
    with pytest.raises(sdrectl.SDREDimensionError,
                       match=r"G\(x\) must return shape \(2, 1\)"):
        est.gain([0.1, 0.0])


def test_unknown_measured_signal_names_are_refused_when_joined():
    plant = pendulum()
    est = sdre_estimator(plant, 0.1, 1e-4, measurement_labels=["encoder"])
    with pytest.raises(sdrectl.SDREArgumentError,
                       match=r"inputs \['encoder'\] are neither outputs of "
                       r"the plant 'pendulum' \(\['angle'\]\)"):
        sdrectl.create_sdre_iosystem(plant, np.eye(2), 1.0, estimator=est)


def test_an_estimator_of_another_plant_is_refused():
    plant = pendulum()
    other = sdresys(pendulum_A, pendulum_B, pendulum_C,
                    states=["q", "dq"], inputs=["torque"], outputs=["q_m"])
    est = sdre_estimator(other, 0.1, 1e-4)
    with pytest.raises(sdrectl.SDREArgumentError,
                       match=r"inputs \['q_m', 'torque'\] are neither"):
        sdrectl.create_sdre_iosystem(plant, np.eye(2), 1.0, estimator=est)


def test_a_continuous_estimator_with_a_discrete_plant_is_refused():
    plant = pendulum()
    est = sdre_estimator(plant, 0.1, 1e-4)
    with pytest.raises(sdrectl.SDREArgumentError,
                       match="has dt=0 but the simulated plant .* has "
                       "dt=0.01: a continuous estimator cannot be joined to "
                       "a discrete plant"):
        sdrectl.create_sdre_iosystem(plant, np.eye(2), 1.0, estimator=est,
                                     dt=0.01)


def test_a_discrete_estimator_with_another_sample_time_is_refused():
    plant = pendulum()
    est = sdre_estimator(pendulum(0.02), 0.1, 1e-4)
    with pytest.raises(sdrectl.SDREArgumentError,
                       match="has dt=0.02 but the simulated plant"):
        sdrectl.create_sdre_iosystem(plant, np.eye(2), 1.0, estimator=est,
                                     dt=0.01)


# --- the paper's sampled loop with an estimator -------------------------------
def test_sampled_design_with_a_discretized_estimator_regulates():
    plant = pendulum()
    est = sdre_estimator(pendulum(0.02), 0.01, 1e-4, form="algebraic")
    ctrl, clsys = sdrectl.create_sdre_iosystem(
        plant, np.eye(2), 1.0, dt=0.02, design="sampled", estimator=est)
    assert clsys.state_labels[-2:] == ["sdre_estimator_xhat[0]",
                                       "sdre_estimator_xhat[1]"]
    T = np.arange(0, 8, 0.02)
    resp = ct.input_output_response(clsys, T, 0, [1.0, 0.0, 0.0, 0.0])
    assert np.abs(resp.states[:, -1]).max() < 1e-2
    assert np.abs(resp.states[:2, -1] - resp.states[2:, -1]).max() < 1e-4
    assert ctrl.log.summary()["all_ok"] is True


# --- pickling ---------------------------------------------------------------------
@pytest.mark.parametrize("form, jacobian", [
    ("differential", False), ("algebraic", False), ("algebraic", True)])
def test_pickled_estimator_and_closed_loop_give_identical_results(
        form, jacobian):
    plant = sdresys(pendulum_A, pendulum_B, pendulum_C,
                    states=["theta", "omega"], inputs=["tau"],
                    outputs=["angle"], name="pendulum")
    est = sdre_estimator(plant, 0.1, 1e-4, form=form, jacobian=jacobian)
    ctrl, clsys = sdrectl.create_sdre_iosystem(plant, np.eye(2), 1.0,
                                               estimator=est)
    clones = pickle.loads(pickle.dumps((est, clsys)))
    T = np.linspace(0, 3, 31)
    x0 = np.concatenate([[1.0, 0.0], est.initial_state([0.0, 0.0])])
    runs = [ct.input_output_response(loop, T, 0, x0).states
            for loop in (clsys, clones[1])]
    assert np.array_equal(runs[0], runs[1])
    u = [0.3, 0.1]
    xe = est.initial_state([0.2, 0.1])
    assert np.array_equal(est.dynamics(0, xe, u), clones[0].dynamics(0, xe, u))


# --- the cache, the policy and the log -------------------------------------------
@pytest.mark.parametrize("form", ["differential", "algebraic"])
def test_repeated_inputs_are_answered_from_the_cache_bit_for_bit(form):
    est = sdre_estimator(pendulum(), 0.1, 1e-4, form=form)
    x = est.initial_state([0.3, -0.2])
    first = est.dynamics(0.0, x, [0.25, 0.5])
    again = est.dynamics(0.0, x, [0.25, 0.5])
    assert np.array_equal(first, again)
    assert est.nsolves == 1 and len(est.log.raw) == 1
    est.dynamics(0.0, x, [0.26, 0.5])       # another measurement, same gain
    assert est.nsolves == 1
    log = est.log
    # the innovation of the evaluation that computed the gain
    assert log.raw.innovation_norm.tolist() == [pytest.approx(0.05)]
    assert set(log.columns) >= {
        "measurement_detectable", "measurement_detectability_margin",
        "noise_stabilizable", "noise_stabilizability_margin",
        "innovation_norm", "gain_norm", "riccati_residual", "max_cl_real"}
    assert log.raw.max_cl_real[0] < 0                 # A - L C is stable here
    if form == "algebraic":
        assert log.raw.riccati_residual[0] < 1e-8
    else:
        assert np.isnan(log.raw.riccati_residual[0])


def test_hold_keeps_the_last_good_gain_where_the_pair_is_not_detectable():
    est = sdre_estimator(near_unobservable(0.0), 0.1, 1e-4,
                         form="algebraic", on_failure="hold")
    good = est.gain([0.0, 0.0, 0.0, 0.0], t=0.0)
    held = est.gain([np.pi / 2, 0.0, 0.0, 0.0], t=1.0)
    assert np.array_equal(good, held)
    assert est.log.raw.action.tolist() == ["solved", "held"]
    assert est.log.raw.measurement_detectable.tolist() == [True, False]
