"""Correctness of the fast per-step path: warm Riccati, compiled SDC, threads.

Nothing here times anything; the speed is shown by benchmarks/.
"""

import sys
import threading

import numpy as np
import pytest

from sdrectl import riccati
from sdrectl._linalg import HAVE_NUMBA, _Problem, _gain_and_residual
from sdrectl.exceptions import RiccatiError, SDREArgumentError
from sdrectl.plants import elastic_2rrr
from sdrectl.riccati import WarmRiccati, care

from rrr2_states import trajectory_states


def paper_states(plant, count):
    """States in order along the paper's path (a replay, as in a run)."""
    out = []
    for s in np.linspace(0.0, 1.0, count):
        pose = [0.25 + 0.3 * s, 0.90 - 0.3 * s, np.radians(15 + 15 * s)]
        qp = plant.inverse_kinematics(pose)[:3]
        rate = 0.3 * np.sin(np.pi * s)
        out.append(np.concatenate([qp, [rate, -rate, 0.5 * rate],
                                   qp + 1e-3, [rate, -rate, 0.5 * rate]]))
    return out

ALGEBRAS = ["numpy"] + (["numba"] if HAVE_NUMBA else [])
needs_numba = pytest.mark.skipif(not HAVE_NUMBA, reason="numba missing")


@pytest.fixture(params=ALGEBRAS)
def algebra(request, monkeypatch):
    """Run a test with the numpy and with the compiled Newton algebra."""
    monkeypatch.setattr(riccati, "COMPILED", request.param == "numba")
    return request.param


def drifting_problems(n, m, steps, seed):
    """A random SDC-like sequence: A(t) drifts slowly, as along a run."""
    rng = np.random.default_rng([n, m, seed])
    A0 = rng.standard_normal((n, n)) / np.sqrt(n)
    A1 = rng.standard_normal((n, n)) / np.sqrt(n)
    B = rng.standard_normal((n, m))
    Q = np.diag(rng.uniform(0.1, 10.0, n))
    R = np.diag(rng.uniform(0.5, 2.0, m))
    return [(A0 + 0.3 * np.sin(0.05 * k) * A1, B, Q, R)
            for k in range(steps)]


def relative(X, Y):
    return np.linalg.norm(X - Y) / np.linalg.norm(Y)


@pytest.mark.parametrize("n, m, seed", [(4, 1, 0), (6, 2, 1), (12, 3, 2),
                                        (20, 4, 3)])
def test_warm_solver_agrees_with_care_on_random_sequences(algebra, n, m,
                                                          seed):
    solver = WarmRiccati()
    for A, B, Q, R in drifting_problems(n, m, 25, seed):
        sol = solver.solve(A, B, Q, R)
        reference = care(A, B, Q, R)
        assert relative(sol.X, reference.X) < 1e-8
        assert relative(sol.K, reference.K) < 1e-8
        assert sol.residual <= 1e-8
        assert np.max(sol.eigenvalues.real) < 0
    assert solver.methods.get("newton", 0) == 24     # all but the first
    assert solver.fallbacks == 0


@pytest.fixture(scope="module")
def replayed_problems():
    """Frozen problems along the paper's trajectory (joint-space weights)."""
    from sdrectl.paper import cases
    plant = elastic_2rrr(compiled=False)
    Q, R = cases.weights("nominal")
    H = np.zeros((6, 12))
    H[:, :6] = np.eye(6)
    Qx = H.T @ Q @ H
    return [(*plant.sdc_matrices(x, plant.params)[:2], Qx, R)
            for x in paper_states(plant, 100)]


def test_warm_solver_agrees_with_care_on_replayed_problems(algebra,
                                                           replayed_problems):
    solver = WarmRiccati()
    for A, B, Qx, R in replayed_problems:
        sol = solver.solve(A, B, Qx, R, validated=True)
        assert relative(sol.X, care(A, B, Qx, R).X) < 1e-8
    assert solver.fallbacks == 0


def test_numba_and_numpy_newton_agree(monkeypatch, replayed_problems):
    if not HAVE_NUMBA:
        pytest.skip("numba missing")
    results, warm = {}, {}
    for flag in (False, True):
        monkeypatch.setattr(riccati, "COMPILED", flag)
        previous = replayed_problems[0]
        X0 = care(*previous).X
        results[flag] = []
        for A, B, Q, R in replayed_problems[1:]:
            results[flag].append(care(A, B, Q, R, X0=X0).X)
            X0 = results[flag][-1]
        solver = WarmRiccati()
        warm[flag] = [solver.solve(A, B, Q, R).X
                      for A, B, Q, R in replayed_problems]
    # care(X0=...): the same algorithm in numpy and numba, equal to rounding
    for X_numpy, X_numba in zip(results[False], results[True]):
        assert relative(X_numba, X_numpy) < 1e-12
    # WarmRiccati: compiled, it also reuses the previous Schur form (chord
    # steps), so the iterates differ; both stop at residual <= 1e-12, which
    # leaves each up to ~5e-10 from SLICOT's X on these problems (cond ~ 500)
    for X_numpy, X_numba in zip(warm[False], warm[True]):
        assert relative(X_numba, X_numpy) < 2e-9


def test_fallback_when_the_warm_start_does_not_stabilize(algebra):
    A, B, Q, R = drifting_problems(6, 2, 1, 7)[0]
    solver = WarmRiccati()
    solver.solve(A, B, Q, R)
    # the previous solution's gain cannot stabilize a much more unstable A
    sol = solver.solve(A + 3.0 * np.eye(6), B, Q, R)
    assert sol.method == "slicot"
    assert "newton from X0" in sol.attempts[0]
    assert "not_stabilizing" in sol.attempts[0]
    assert solver.fallbacks == 1
    assert solver.methods == {"slicot": 2}


def test_fallback_when_the_newton_step_breaks(algebra, monkeypatch):
    problems = drifting_problems(5, 2, 2, 3)
    solver = WarmRiccati()
    solver.solve(*problems[0])

    if algebra == "numpy":
        def broken(*args, **kwargs):
            raise riccati._SolverFailed("simulated dtrsyl breakdown")
        monkeypatch.setattr(riccati, "_newton_correction", broken)
        message = "simulated dtrsyl breakdown"
    else:
        from sdrectl import _numba_kernels as nk

        def broken(A, B, Q, R, S, X0, T0, U0, HtQ, *args):
            none = np.zeros((0, 0))
            return (nk.LAPACK_FAILED, X0, B.T.copy(), 1.0,
                    np.zeros(len(A), complex), none, none,
                    np.zeros((B.shape[1], HtQ.shape[1])), 0, 1)
        monkeypatch.setattr(nk, "warm_care_step", broken)
        message = ("the compiled Newton step's Schur form (dgees) did not "
                   "converge")
    sol = solver.solve(*problems[1])
    assert sol.method == "slicot"
    assert message in sol.attempts[0]
    assert solver.fallbacks == 1
    assert relative(sol.X, care(*problems[1]).X) < 1e-10


def test_a_stalled_warm_start_is_not_accepted(algebra, monkeypatch):
    problems = drifting_problems(5, 2, 2, 4)
    solver = WarmRiccati()
    solver.solve(*problems[0])
    monkeypatch.setattr(riccati, "NEWTON_MAX_ITER", 0)  # cannot improve
    sol = solver.solve(*problems[1])
    assert sol.method == "slicot"
    assert "cause: residual" in sol.attempts[0]


def test_warm_solver_counts_reset_and_shape_change():
    solver = WarmRiccati()
    A, B, Q, R = drifting_problems(4, 1, 1, 0)[0]
    solver.solve(A, B, Q, R)
    A6, B6, Q6, R6 = drifting_problems(6, 2, 1, 0)[0]
    sol = solver.solve(A6, B6, Q6, R6)        # old X0 has the wrong shape
    assert sol.method == "slicot" and solver.calls == 2
    solver.reset()
    assert (solver.calls, solver.fallbacks, solver.methods) == (0, 0, {})


@pytest.mark.parametrize("kwargs, match", [
    ({"rtol": -1.0}, "rtol must be a positive finite number"),
    ({"polish": 0.0}, "polish must be a positive number"),
    ({"polish": "tight"}, "polish must be a positive number"),
])
def test_warm_solver_rejects_bad_options(kwargs, match):
    with pytest.raises(SDREArgumentError, match=match):
        WarmRiccati(**kwargs)


def test_validated_weights_skip_only_the_expensive_checks():
    A, B, Q, R = drifting_problems(4, 1, 1, 0)[0]
    asymmetric = Q.copy()
    asymmetric[0, 1] += 1.0
    with pytest.raises(SDREArgumentError, match="Q must be symmetric"):
        care(A, B, asymmetric, R)
    care(A, B, 0.5 * (asymmetric + asymmetric.T), R, validated=True)
    with pytest.raises(Exception, match=r"Q must be 4x4"):
        care(A, B, np.eye(3), R, validated=True)
    with pytest.raises(SDREArgumentError, match="R contains NaN"):
        care(A, B, Q, [[np.nan]], validated=True)


def test_unsolvable_problem_still_raises_with_the_warm_start():
    A = np.diag([1.0, 2.0])
    B = np.array([[1.0], [0.0]])              # mode 2 unreachable, unstable
    solver = WarmRiccati()
    with pytest.raises(RiccatiError, match="not stabilizable"):
        solver.solve(A, B, np.eye(2), np.eye(1))


# ----------------------------------------------------------- compiled SDC

@needs_numba
@pytest.mark.parametrize("gravity_sdc", ["paper", "norm"])
def test_numba_and_python_sdc_agree_on_random_states(gravity_sdc):
    fast = elastic_2rrr(compiled=True, gravity_sdc=gravity_sdc)
    slow = elastic_2rrr(compiled=False, gravity_sdc=gravity_sdc)
    for x in trajectory_states(slow, 40, seed=5):
        A_fast = fast.sdc(x).A
        A_slow = slow.sdc(x).A
        assert np.max(np.abs(A_fast - A_slow)) <= \
            1e-13 * np.max(np.abs(A_slow))
        assert np.array_equal(fast.sdc(x).B, slow.sdc(x).B)


@needs_numba
@pytest.mark.parametrize("q_p, error", [
    ([0.3, 1.2, 0.0], "divides column 3"),        # gravity SDC undefined
    ([3.0, 0.1, -1.5], "cannot be assembled"),     # outside the workspace
])
def test_compiled_sdc_hands_bad_states_to_the_python_errors(q_p, error):
    from sdrectl.exceptions import AssemblyError, SDCDomainError
    fast = elastic_2rrr(compiled=True)
    x = np.concatenate([q_p, np.zeros(9)])
    with pytest.raises((AssemblyError, SDCDomainError), match=error):
        fast.sdc(x)


def test_compiled_needs_numba(monkeypatch):
    from sdrectl.plants import rrr2
    monkeypatch.setattr(rrr2, "HAVE_NUMBA", False)
    monkeypatch.setattr(rrr2, "COMPILED_DEFAULT", False)
    assert elastic_2rrr().compiled is False
    with pytest.raises(SDREArgumentError, match="compiled=True needs numba"):
        elastic_2rrr(compiled=True)


# ------------------------------------------------- dependent joints, threads

@pytest.mark.parametrize("compiled", [False] + ([True] if HAVE_NUMBA else []))
def test_sdc_is_a_function_of_the_state_only(compiled):
    # today's main differed at 1e-12 after other states (Newton warm start)
    states = paper_states(elastic_2rrr(compiled=False), 12)
    reference = [elastic_2rrr(compiled=compiled).sdc(x).A for x in states]
    with_history = elastic_2rrr(compiled=compiled)
    for x in states[::-1] + states:
        with_history.sdc(x + 1e-3)            # other states in between
    for x, A in zip(states, reference):
        assert np.array_equal(with_history.sdc(x).A, A)


def test_threads_sharing_one_plant_get_the_fresh_answers():
    # today's main raised "ValueError: matmul" here (a warm start set to
    # None between another thread's check and its use) and differed from
    # a fresh plant at 1e-12
    plant = elastic_2rrr(compiled=False)
    states = paper_states(plant, 16)
    expected = [elastic_2rrr(compiled=False).sdc(x).A for x in states]
    failures = []

    def work(offset):
        for _ in range(40):
            for k in range(offset, len(states), 4):
                try:
                    A = plant.sdc(states[k]).A
                except Exception as exc:        # noqa: BLE001 - recorded
                    failures.append(repr(exc))
                    continue
                if not np.array_equal(A, expected[k]):
                    failures.append(f"state {k} differs")

    interval = sys.getswitchinterval()
    sys.setswitchinterval(1e-6)
    try:
        threads = [threading.Thread(target=work, args=(i,)) for i in range(4)]
        for thread in threads:
            thread.start()
        for thread in threads:
            thread.join()
    finally:
        sys.setswitchinterval(interval)
    assert failures == []


@needs_numba
def test_precompile_and_the_environment_switch(monkeypatch):
    import subprocess
    from sdrectl import _numba_kernels
    from sdrectl.plants import _rrr2_numba
    _rrr2_numba.precompile()
    _numba_kernels.precompile()
    code = ("from sdrectl.plants import elastic_2rrr; "
            "from sdrectl import riccati; "
            "print(elastic_2rrr().compiled, riccati.COMPILED)")
    env = dict(__import__("os").environ, SDRECTL_COMPILED="0")
    out = subprocess.run([sys.executable, "-c", code], env=env,
                         capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["False", "False"]


# ------------------------------------- the controllers' lean warm entry

def reference_G(A, B, R, K, HtQ):
    """Eqs. (51)-(52) in numpy (sdrectl.laws.reference_gain)."""
    from sdrectl.laws import reference_gain
    return reference_gain(A, B, R, None, K, HtQ, False)


@needs_numba
def test_lean_entry_agrees_with_care_and_reuses_the_schur_form(
        replayed_problems):
    H = np.zeros((6, 12))
    H[:, :6] = np.eye(6)
    from sdrectl.paper import cases
    Qy, _ = cases.weights("nominal")
    HtQ = np.ascontiguousarray(H.T @ Qy)
    solver = WarmRiccati()
    for k, (A, B, Qx, R) in enumerate(replayed_problems):
        Qx, R = riccati.validate_weights(Qx, R, 12, 3)
        sol, G = solver._solve_lean(A, B, Qx, R, HtQ)
        reference = care(A, B, Qx, R)
        assert relative(sol.X, reference.X) < 1e-8
        assert relative(sol.K, reference.K) < 1e-8
        assert sol.residual <= 1e-8 and np.max(sol.eigenvalues.real) < 0
        # the reported eigenvalues are those of the returned gain's loop
        np.testing.assert_allclose(
            np.sort_complex(sol.eigenvalues),
            np.sort_complex(np.linalg.eigvals(A - B @ sol.K)), rtol=1e-9)
        if k == 0:
            assert G is None and sol.method == "slicot"     # cold start
        else:
            assert sol.method == "newton" and not sol.attempts
            np.testing.assert_allclose(
                G, reference_G(A, B, R, reference.K, HtQ), rtol=1e-8,
                atol=1e-8 * np.abs(G).max())
    assert solver.fallbacks == 0
    assert sum(solver.iterations.values()) == len(replayed_problems) - 1


@needs_numba
@pytest.mark.parametrize("n, m, seed", [(4, 1, 10), (12, 3, 11),
                                        (20, 4, 12)])
def test_lean_entry_agrees_with_care_on_random_sequences(n, m, seed):
    solver = WarmRiccati()
    HtQ = np.ascontiguousarray(np.random.default_rng(seed).standard_normal(
        (n, 2)))
    for A, B, Q, R in drifting_problems(n, m, 25, seed):
        sol, G = solver._solve_lean(A, B, Q, R, HtQ)
        reference = care(A, B, Q, R)
        assert relative(sol.X, reference.X) < 1e-8
        if G is not None:
            assert relative(G, reference_G(A, B, R, reference.K, HtQ)) < 1e-8
    assert solver.methods == {"slicot": 1, "newton": 24}


@needs_numba
def test_lean_entry_falls_back_and_says_why():
    A, B, Q, R = drifting_problems(6, 2, 1, 7)[0]
    solver = WarmRiccati()
    solver._solve_lean(A, B, Q, R)
    solver._solve_lean(A + 0.01, B, Q, R)        # now holds a Schur form
    # the old X and Schur form are far from the answer for a much more
    # unstable A: no verified stabilizing iterate -> SLICOT, counted
    sol, G = solver._solve_lean(A + 3.0 * np.eye(6), B, Q, R)
    assert sol.method == "slicot" and G is None
    assert "newton from X0" in sol.attempts[0]
    assert solver.fallbacks == 1
    assert relative(sol.X, care(A + 3.0 * np.eye(6), B, Q, R).X) < 1e-10
    # and the next solve warm-starts from the fallback's answer
    assert solver._solve_lean(A + 3.01 * np.eye(6), B, Q, R)[0].method \
        == "newton"


@needs_numba
def test_lean_entry_checks_what_it_skips():
    A, B, Q, R = drifting_problems(4, 1, 2, 0)[0]
    solver = WarmRiccati()
    solver._solve_lean(A, B, Q, R)
    bad = A.copy()
    bad[1, 2] = np.nan
    with pytest.raises(SDREArgumentError, match="A contains NaN"):
        solver._solve_lean(bad, B, Q, R)
    # a non-contiguous or integer A goes through the checked path
    sol, G = solver._solve_lean(np.asfortranarray(A + 0.01), B, Q, R)
    assert sol.method == "newton" and G is None


@needs_numba
@pytest.mark.parametrize("n, seed", [(1, 0), (2, 1), (3, 2), (7, 3),
                                     (12, 4), (24, 5)])
def test_quasi_triangular_lyapunov_agrees_with_dtrsyl(n, seed):
    from sdrectl import _numba_kernels as nk
    rng = np.random.default_rng(seed)
    for shift in (0.0, 3.0):                    # complex pairs, then stable
        T = nk.schur_lapack(rng.standard_normal((n, n)) - shift * np.eye(n),
                     True)[0]
        C = rng.standard_normal((n, n))
        C = C + C.T
        Y, info = nk.lyapunov_quasi_triangular(T, C)
        Y_ref, info_ref = nk.lyapunov_on_schur(T, C)
        assert info == info_ref == 0
        assert relative(Y, Y_ref) < 1e-11
        assert np.array_equal(Y, Y.T)


@needs_numba
def test_quasi_triangular_lyapunov_reports_a_singular_block():
    from sdrectl import _numba_kernels as nk
    T = np.array([[1.0, 2.0], [0.0, -1.0]])     # eigenvalues 1 and -1
    assert nk.lyapunov_quasi_triangular(T, np.eye(2))[1] == 1


def quasi_triangular(n, seed, standard=True, shift=0.0):
    """A random upper quasi-triangular T with 1x1 and 2x2 diagonal blocks;
    the 2x2 blocks standardised ([[a, b], [c, a]], bc < 0, as schur gives
    them) or, with ``standard=False``, not: unequal diagonals, or equal
    ones with real eigenvalues (bc > 0)."""
    rng = np.random.default_rng([n, seed])
    T = np.triu(rng.standard_normal((n, n)))
    k = 0
    while k < n:
        if k + 1 < n and rng.random() < 0.6:
            a = -shift - rng.uniform(0.1, 2.0)
            b, c = rng.uniform(0.2, 3.0), -rng.uniform(0.2, 3.0)
            d = a
            if not standard:
                if rng.random() < 0.5:
                    d = a - rng.uniform(0.1, 1.0)
                else:
                    c = -c
            T[k:k + 2, k:k + 2] = [[a, b], [c, d]]
            k += 2
        else:
            T[k, k] = -shift - rng.uniform(0.1, 2.0)
            k += 1
    return T


@needs_numba
@pytest.mark.parametrize("standard", [True, False])
@pytest.mark.parametrize("n", list(range(1, 21)))
def test_quasi_triangular_lyapunov_agrees_with_scipy(n, standard):
    import scipy.linalg
    from sdrectl import _numba_kernels as nk
    for seed in range(3):
        T = quasi_triangular(n, seed, standard, shift=0.5 * seed)
        C = np.random.default_rng([n, seed, 1]).standard_normal((n, n))
        C = C + C.T
        Y, info = nk.lyapunov_quasi_triangular(T, C)
        assert info == 0
        reference = scipy.linalg.solve_continuous_lyapunov(T.T, C)
        # forward error within the equation's condition (2 |T| |Y| / |C|)
        kappa = 2 * np.linalg.norm(T) * np.linalg.norm(Y) / np.linalg.norm(C)
        assert relative(Y, reference) < 1e-15 * kappa + 1e-13
        assert np.array_equal(Y, Y.T)
        backward = np.linalg.norm(T.T @ Y + Y @ T - C) / (
            2 * np.linalg.norm(T) * np.linalg.norm(Y) + np.linalg.norm(C))
        assert backward < 1e-14


@needs_numba
@pytest.mark.parametrize("s, beta1, beta2", [
    (-1.0, 2.0, 3.0), (-0.5, 1.0, 1.0), (-1e-3, 5.0, 5.0 + 1e-9),
    (-20.0, 0.1, 300.0), (-3.0, 1e-4, 1e-4)])
def test_closed_form_pair_solve_matches_the_kronecker_system(s, beta1,
                                                              beta2):
    from sdrectl import _numba_kernels as nk
    rng = np.random.default_rng(7)
    for _ in range(5):
        # blocks [[a, b], [c, a]] with bc = -beta^2, a + d = s
        a = s * rng.uniform(0.2, 0.8)
        b1 = rng.uniform(0.3, 3.0) * beta1
        b2 = rng.uniform(0.3, 3.0) * beta2
        T = np.zeros((4, 4))
        T[:2, :2] = [[a, b1], [-beta1 ** 2 / b1, a]]
        T[2:, 2:] = [[s - a, b2], [-beta2 ** 2 / b2, s - a]]
        Tii, Tjj = T[:2, :2], T[2:, 2:]
        M = np.kron(np.eye(2), Tii.T) + np.kron(Tjj.T, np.eye(2))
        rhs = rng.standard_normal(4)
        got = rhs.copy()
        assert nk._standard_pair_solve(T, 0, 2, got)
        reference = np.linalg.solve(M, rhs)
        cond = np.linalg.cond(M)
        assert relative(got, reference) < 1e-14 * cond + 1e-14
        # not backward stable as elimination is, but within eps cond(M)
        backward = np.linalg.norm(M @ got - rhs) / (
            np.linalg.norm(M, 2) * np.linalg.norm(got))
        assert backward < 1e-15 * cond + 1e-15


@needs_numba
@pytest.mark.parametrize("n, m, seed", [(1, 1, 0), (5, 2, 1), (12, 3, 2),
                                        (17, 4, 3)])
def test_workspace_residual_agrees_with_the_reference_formula(n, m, seed):
    from sdrectl import _numba_kernels as nk
    rng = np.random.default_rng([n, m, seed])
    A = rng.standard_normal((n, n))
    B = rng.standard_normal((n, m))
    Q = np.eye(n) + 0.1 * np.ones((n, n))
    R0 = rng.standard_normal((m, m))
    R = R0 @ R0.T + np.eye(m)
    S = 0.1 * rng.standard_normal((n, m))
    X = rng.standard_normal((n, n))                 # not symmetric
    reference, res = _gain_and_residual(_Problem(A, B, Q, R, S, False), X,
                                        with_matrix=True)
    Xs, K, r = reference.X, reference.K, reference.residual
    LU, piv = np.empty((m, m)), np.empty(m, dtype=np.int64)
    nk._lu_factor(R, LU, piv)
    work = [np.empty((n, n)), np.empty((m, n)), np.empty((m, n)),
            np.empty((n, n)), np.empty((n, n))]
    r_ws = nk._gain_residual(A, B, Q, LU, piv, S, X, np.linalg.norm(Q),
                             *work)
    assert np.array_equal(work[0], Xs)
    assert relative(work[2], K) < 1e-13
    assert relative(work[4], res) < 1e-13
    assert abs(r_ws - r) <= 1e-13 * r


@needs_numba
def test_warm_step_verifies_what_it_returns(replayed_problems):
    """On the replay, each answer of the compiled warm step is consistent
    in the problem's own coordinates: the residual of the returned X, the
    gain, the eigenvalues of that gain's closed loop and its Schur form
    (kept for the next step); the same call twice gives the same bits."""
    from sdrectl import _numba_kernels as nk
    problems = [(A, B, *riccati.validate_weights(Qx, R, 12, 3))
                for A, B, Qx, R in replayed_problems]
    A, B, Q, R = problems[0]
    S, HtQ = np.zeros((12, 3)), np.zeros((12, 0))
    X, T, U = care(A, B, Q, R).X, np.zeros((0, 0)), np.zeros((0, 0))
    schurs = 0
    for A, B, Q, R in problems[1:]:
        args = (A, B, Q, R, S, X, T, U, HtQ, 1e-12, riccati.NEWTON_MAX_ITER,
                riccati._CHORD_GAIN_COMPILED, riccati._NEWTON_PATIENCE)
        out = nk.warm_care_step(*args)
        again = nk.warm_care_step(*args)
        for x, y in zip(out, again):
            assert np.array_equal(x, y)
        status, X, K, residual, eigenvalues, T, U, G, iterations, n = out
        schurs += n
        assert status == nk.OK and residual <= 1e-12
        reference = _gain_and_residual(_Problem(A, B, Q, R, S, False), X)
        K_ref, r_ref = reference.K, reference.residual
        assert np.array_equal(X, X.T)
        assert relative(K, K_ref) < 1e-12 and r_ref <= 2e-12
        loop = A - B @ K
        np.testing.assert_allclose(np.sort_complex(eigenvalues),
                                   np.sort_complex(np.linalg.eigvals(loop)),
                                   rtol=1e-9)
        assert np.linalg.norm(U @ T @ U.T - loop) <= 1e-12 * np.linalg.norm(
            loop)
        assert relative(X, care(A, B, Q, R).X) < 1e-9
    assert schurs >= len(problems) - 1          # one to verify each answer


def test_warm_solver_with_a_cross_weight(algebra):
    problems = drifting_problems(6, 2, 15, 8)
    S = 0.1 * np.random.default_rng(8).standard_normal((6, 2))
    solver = WarmRiccati()
    for A, B, Q, R in problems:
        sol = solver.solve(A, B, Q, R, S=S)
        assert relative(sol.X, care(A, B, Q, R, S=S).X) < 1e-8
    assert solver.methods == {"slicot": 1, "newton": 14}
