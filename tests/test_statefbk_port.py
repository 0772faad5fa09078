"""python-control's state-feedback tests, ported to the SDRE blocks.

On an LTI plant the SDRE controller is the LQR controller, so
:func:`sdrectl.create_sdre_iosystem` must build what
:func:`control.create_statefbk_iosystem` builds with the gain of
:func:`control.lqr` (or :func:`control.dlqr`): the same gains, the same
closed-loop dynamics and outputs, the same signal names and timebase.  The
cases follow ``control/tests/statefbk_test.py`` (``test_statefbk_iosys``,
``test_statefbk_iosys_unused``, ``test_lqr_integral_continuous`` and
``_discrete``, ``test_refgain_pattern``, the label tests) and the
``control_indices`` forms of ``control/tests/stochsys_test.py``
(``test_indices``); the estimator cases are not here.
"""

import warnings

import control as ct
import numpy as np
import pytest

import sdrectl

TOL = 1e-12


def _lti(A, B, dt=0, inputs=None):
    """The same LTI plant as a ``ct.ss`` with full state output and as an
    SDRESystem."""
    A, B = np.asarray(A, dtype=float), np.asarray(B, dtype=float)
    n, m = B.shape
    states = [f"x[{i}]" for i in range(n)]
    inputs = inputs or [f"u[{i}]" for i in range(m)]
    sys = ct.ss(A, B, np.eye(n), np.zeros((n, m)), dt=dt, states=states,
                inputs=inputs, outputs=states, name="sys")
    sdc = sdrectl.sdresys(lambda x, p: A, lambda x, p: B, dt=dt,
                          states=states, inputs=inputs, name="sys")
    return sys, sdc


def _random_plant(n, m, seed, discrete=False):
    rng = np.random.default_rng(seed)
    A = rng.standard_normal((n, n))
    A = 0.5 * A / max(abs(np.linalg.eigvals(A))) if discrete else A - np.eye(n)
    return A, rng.standard_normal((n, m))


LIN2 = ([[0.0, 1.0], [-2.0, -0.5]], [[0.0], [1.0]])
DIST = ([[0.0, 1.0], [-2.0, -0.5]], [[0.0, 0.3], [1.0, 1.0]])
# stochsys_test.test_indices: inputs 0:3 controls, 3:5 disturbances
STOCH = ([[-1, 1, 0, 0], [0, -2, 1, 0], [0, 0, -3, 1], [0, 0, 0, -4]],
         [[0, 0, 0, 0, 0], [1, 0, 0, 0, 0], [0, 1, 0, .1, 0],
          [0, 0, 1, 0, .1]])
C1 = np.array([[1.0, 0.0]])

CASES = {
    # test_statefbk_iosys (no estimator): nstates, ninputs, nintegrators
    "trajgen 2x1": dict(plant=LIN2),
    "trajgen 4x2": dict(plant=_random_plant(4, 2, 1)),
    "trajgen 2x1 integral": dict(plant=LIN2, integral_action=C1),
    "trajgen 4x2 two integrals": dict(plant=_random_plant(4, 2, 2),
                                      integral_action=np.eye(2, 4)),
    "labels xd ud": dict(plant=LIN2, xd_labels="xr[{i}]",
                         ud_labels=["uff"]),
    "labels xd list": dict(plant=LIN2, xd_labels=["a", "b"]),
    # test_lqr_integral_continuous / _discrete
    "integral continuous 4x4": dict(plant=_random_plant(4, 2, 3),
                                    integral_action=np.eye(2, 4)),
    "integral discrete 4x4": dict(plant=_random_plant(4, 2, 4, True),
                                  integral_action=np.eye(2, 4), dt=0.1),
    "trajgen discrete": dict(plant=_random_plant(2, 1, 5, True), dt=0.1),
    "trajgen dt=True": dict(plant=_random_plant(2, 1, 6, True), dt=True),
    "integral dt=True": dict(plant=_random_plant(3, 1, 7, True), dt=True,
                             integral_action=np.eye(1, 3)),
    # test_refgain_pattern: u = Kf r - K x, one reference per input
    "refgain 2x1": dict(plant=LIN2, pattern="refgain", H=C1),
    "refgain 4x2": dict(plant=_random_plant(4, 2, 8), pattern="refgain",
                        H=np.eye(2, 4)),
    "refgain labels": dict(plant=LIN2, pattern="refgain", H=C1,
                           ref_labels=["w"]),
    # test_statefbk_iosys_unused: an extra input stays a loop input
    "unused d after u": dict(plant=DIST, inputs=["u[0]", "d"],
                             control_indices=[0]),
    "unused d before u": dict(plant=(DIST[0], np.fliplr(DIST[1])),
                              inputs=["d", "u[0]"], control_indices=[1]),
    "unused d by name": dict(plant=DIST, inputs=["u[0]", "d"],
                             control_indices=["u[0]"]),
    "unused d integral": dict(plant=DIST, inputs=["u[0]", "d"],
                              control_indices=[0], integral_action=C1),
    "unused d discrete": dict(plant=(_random_plant(2, 1, 10, True)[0],
                                     DIST[1]), inputs=["u[0]", "d"],
                              control_indices=[0], dt=0.1),
    # stochsys_test.test_indices: the control_indices forms
    "indices slice": dict(plant=STOCH, control_indices=slice(0, 3)),
    "indices int": dict(plant=STOCH, control_indices=3),
    "indices list": dict(plant=STOCH, control_indices=[0, 1, 4]),
    "indices names": dict(plant=STOCH,
                          control_indices=["u[0]", "u[1]", "u[4]"]),
    "indices negative int": dict(plant=STOCH, control_indices=-2),
}


def _lqr(sys, A, B, Q, R, C_int, dt):
    if C_int is None:
        return (ct.dlqr if dt else ct.lqr)(A, B, Q, R)[0]
    aug = ct.ss(A, B, np.eye(len(A)), 0, dt=dt)
    return (ct.dlqr if dt else ct.lqr)(aug, Q, R, integral_action=C_int)[0]


def _refgain(A, B, K, H, Q, R):
    """Eqs. (51)-(52) on a continuous LTI plant:
    G = -R^-1 B^T [(A - BK)^T]^-1 H^T Q."""
    Acl = A - B @ K
    return -np.linalg.solve(R, B.T @ np.linalg.solve(Acl.T, H.T @ Q))


def _build(case):
    A, B = (np.asarray(M, dtype=float) for M in case["plant"])
    dt = case.get("dt", 0)
    sys, sdc = _lti(A, B, dt=dt, inputs=case.get("inputs"))
    n = A.shape[0]
    indices = case.get("control_indices")
    controlled = ct.iosys._process_indices(indices, "control",
                                           sys.input_labels, sys.ninputs)
    Bc = B[:, controlled]
    m = Bc.shape[1]
    C_int = case.get("integral_action")
    q = 0 if C_int is None else C_int.shape[0]
    pattern = case.get("pattern", "trajgen")
    H = case.get("H")
    p = n if H is None else H.shape[0]
    Q = np.diag(np.arange(1.0, p + q + 1))
    R = np.diag(np.arange(1.0, m + 1)) / 2
    labels = {k: case[k] for k in ("xd_labels", "ud_labels", "ref_labels")
              if k in case}
    if pattern == "refgain":
        K = _lqr(sys, A, Bc, H.T @ Q @ H, R, None, dt)
        options = dict(feedfwd_gain=_refgain(A, Bc, K, H, Q, R))
    else:
        K = _lqr(sys, A, Bc, Q, R, C_int, dt)
        options = {}
    ctrl_ct, cl_ct = ct.create_statefbk_iosystem(
        sys, K, feedfwd_pattern=pattern, integral_action=C_int,
        control_indices=indices, **options, **labels)
    with warnings.catch_warnings():
        warnings.simplefilter("error")          # no warning on an ss-like plant
        ctrl, cl = sdrectl.create_sdre_iosystem(
            sdc, Q, R, H=H, feedfwd_pattern=pattern, integral_action=C_int,
            control_indices=indices, warm_start=False, **labels)
    return dict(A=A, K=K, ctrl=ctrl, cl=cl, ctrl_ct=ctrl_ct, cl_ct=cl_ct,
                options=options, n=n)


@pytest.fixture(params=list(CASES), ids=list(CASES))
def built(request):
    return _build(CASES[request.param])


def test_gains_match_lqr(built):
    ctrl, n = built["ctrl"], built["n"]
    x = np.linspace(0.3, -0.2, n)
    K, G = ctrl.frozen_gains(x)
    np.testing.assert_allclose(K, built["K"], rtol=TOL, atol=TOL)
    if "feedfwd_gain" in built["options"]:
        np.testing.assert_allclose(G, built["options"]["feedfwd_gain"],
                                   rtol=TOL, atol=TOL)


def test_signal_names_and_timebase_match(built):
    ctrl, ctrl_ct, cl, cl_ct = (built[k] for k in ("ctrl", "ctrl_ct", "cl",
                                                   "cl_ct"))
    assert ctrl.input_labels == ctrl_ct.input_labels
    assert ctrl.output_labels == ctrl_ct.output_labels
    assert ctrl.nstates == ctrl_ct.nstates
    # the reference inputs in order, then the plant inputs the controller
    # does not drive: in the plant's order here, in the order its
    # interconnect met them in python-control (u[1], u[2], u[0] for
    # control_indices=-2)
    k = ctrl.ninputs - built["n"]
    assert cl.input_labels[:k] == cl_ct.input_labels[:k]
    assert sorted(cl.input_labels[k:]) == sorted(cl_ct.input_labels[k:])
    assert cl.output_labels == cl_ct.output_labels
    assert cl.nstates == cl_ct.nstates
    for ours, theirs in ((ctrl.dt, ctrl_ct.dt), (cl.dt, cl_ct.dt)):
        assert ours == theirs and (ours is True) == (theirs is True)


def test_closed_loop_responses_match(built):
    """The right-hand side and outputs at random points, and a
    discrete-time simulation, agree to rounding."""
    cl, cl_ct = built["cl"], built["cl_ct"]
    rng = np.random.default_rng(0)
    for _ in range(5):
        x = rng.standard_normal(cl.nstates)
        u = rng.standard_normal(cl.ninputs)
        v = _by_name(u, cl_ct.input_labels, cl.input_labels)
        for ours, theirs in ((cl._rhs(0.0, x, v), cl_ct._rhs(0.0, x, u)),
                             (cl._out(0.0, x, v), cl_ct._out(0.0, x, u))):
            np.testing.assert_allclose(ours, theirs, rtol=TOL,
                                       atol=TOL * np.abs(theirs).max())
    if ct.isdtime(cl, strict=True):
        k = np.arange(30)
        U = np.sin(0.3 * k + np.arange(cl.ninputs)[:, None])
        X0 = np.linspace(1.0, -1.0, cl.nstates)
        dt = 1 if cl.dt is True else cl.dt
        ours = ct.input_output_response(
            cl, k * dt, _by_name(U, cl_ct.input_labels, cl.input_labels), X0)
        theirs = ct.input_output_response(cl_ct, k * dt, U, X0)
        np.testing.assert_allclose(ours.outputs, theirs.outputs, rtol=TOL,
                                   atol=TOL * np.abs(theirs.outputs).max())


def _by_name(u, names, order):
    """The entries (rows) of `u`, named `names`, in the order `order`."""
    return u[[names.index(name) for name in order]]


def test_a_dt_true_controller_joins_a_sampled_plant():
    """python-control: dt=True is compatible with every sample time."""
    A, B = _random_plant(2, 1, 6, True)
    _, model = _lti(A, B, dt=True)
    ctrl, cl = sdrectl.create_sdre_iosystem(model, np.eye(2), 1.0)
    assert ctrl.dt is True and cl.dt is True
    _, plant = _lti(A, B, dt=0.5)
    loop = ct.interconnect([plant, ctrl], outputs=["x[0]", "x[1]"])
    assert loop.dt == 0.5
    resp = ct.input_output_response(loop, np.arange(20) * 0.5,
                                    X0=[1.0, -1.0])
    assert abs(resp.outputs[:, -1]).max() < abs(resp.outputs[:, 0]).max()


def test_a_disturbance_input_reaches_the_plant():
    """The workaround of before (a controller driving every input) left
    ``d`` at 0; with control_indices it is the loop's input."""
    sys, sdc = _lti(*DIST, inputs=["u[0]", "d"])
    ctrl, cl = sdrectl.create_sdre_iosystem(sdc, np.eye(2), 1.0,
                                            control_indices=[0])
    assert cl.input_labels == ["d"] and ctrl.output_labels == ["u[0]"]
    t = np.linspace(0, 30, 301)
    resp = ct.input_output_response(cl, t, np.ones_like(t), X0=[0.0, 0.0])
    K = ct.lqr(np.asarray(DIST[0]), np.asarray(DIST[1])[:, :1], np.eye(2),
               1.0)[0]
    Acl = np.asarray(DIST[0]) - np.asarray(DIST[1])[:, :1] @ K
    steady = -np.linalg.solve(Acl, np.asarray(DIST[1])[:, 1])
    np.testing.assert_allclose(resp.states[:, -1], steady, rtol=1e-3)
