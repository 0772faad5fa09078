"""Argument checks of sdrectl.paper.loop.simulate (horizon, step, substeps)."""

import math

import pytest

from sdrectl import SDREArgumentError
from sdrectl.paper.loop import simulate


@pytest.mark.parametrize("kwargs, message", [
    (dict(dt=0), "dt must be a positive, finite number of seconds; "
                 "received 0"),
    (dict(dt=-0.01), "dt must be a positive, finite number of seconds; "
                     "received -0.01"),
    (dict(dt="0.01"), None),
    (dict(dt="fast"), "dt must be a positive number of seconds; received "
                      "'fast'"),
    (dict(t_final=float("nan")), "t_final must be a positive, finite number "
                                 "of seconds; received nan"),
    (dict(t_final=float("inf")), "t_final must be a positive, finite"),
    (dict(t_final=1e308), r"t_final / dt = inf samples \(t_final 1e\+308 s, "
                          r"dt 0.01 s\): more than 1e\+09 cannot be "
                          "simulated"),
    (dict(t_final=0.015), r"t_final \(0.015 s\) must be a positive multiple "
                          r"of the sample time dt \(0.01 s\)"),
    (dict(substeps=0), "substeps must be a positive integer; received 0"),
    (dict(substeps=1.5), "substeps must be a positive integer; received "
                         "1.5"),
])
def test_bad_horizons_and_steps_are_named(kwargs, message):
    if message is None:                 # a numeric string is a number
        simulate(t_final=0.02, **kwargs)
        return
    with pytest.raises(SDREArgumentError, match=message):
        simulate(**kwargs)


# --- the fast paths of the loop ----------------------------------------------
import numpy as np  # noqa: E402

from sdrectl._linalg import COMPILED_DEFAULT, HAVE_NUMBA  # noqa: E402
from sdrectl.paper import reference  # noqa: E402
from sdrectl.paper.loop import build_loop, make_plant  # noqa: E402


@pytest.mark.skipif(not COMPILED_DEFAULT,
                    reason="numba missing or SDRECTL_COMPILED=0")
def test_loop_with_the_compiled_plant_step_matches_the_python_stages(
        monkeypatch):
    from sdrectl.plants.rrr2 import Elastic2RRR
    fast = simulate("nominal", t_final=2.0, diagnostics=False)
    again = simulate("nominal", t_final=2.0, diagnostics=False)
    monkeypatch.setattr(Elastic2RRR, "_zoh_step", lambda self, *args: None)
    slow = simulate("nominal", t_final=2.0, diagnostics=False)
    for name in ("x", "u", "pose"):
        np.testing.assert_array_equal(getattr(fast, name),
                                      getattr(again, name))   # deterministic
    # The loop amplifies rounding: starting 1 ulp away changes x and u by
    # about 3e-11 relative over the 10 s run, the floor for any two paths
    # that are not bit-identical.  The compiled step stays at that floor.
    for name, rtol in (("x", 1e-9), ("u", 1e-9), ("pose", 1e-10)):
        a, b = getattr(fast, name), getattr(slow, name)
        assert np.max(np.abs(a - b)) <= rtol * np.max(np.abs(b)), name
    assert not np.array_equal(fast.x, slow.x)   # the two paths did differ


@pytest.mark.parametrize("compiled", [False] + ([True] if HAVE_NUMBA else []))
def test_poses_of_a_run_equal_task_pose_per_sample(compiled):
    plant = make_plant(compiled=compiled)
    run = simulate("nominal", t_final=0.3)
    expected = np.column_stack([plant.task_pose(x) for x in run.x.T])
    np.testing.assert_array_equal(plant._task_poses(run.x), expected)
    np.testing.assert_array_equal(run.pose, expected)


def test_reference_table_is_shared_read_only_and_keyed_on_the_plant():
    from sdrectl.plants import elastic_2rrr
    block = build_loop("nominal").reference.outfcn
    assert build_loop("model-error").reference.outfcn.table is block.table
    assert not block.table.flags.writeable
    np.testing.assert_array_equal(
        block.table, [block.compute(t) for t in block.grid.tolist()])
    other = reference.reference_block(
        [f"r{i}" for i in range(6)], space="joint",
        plant=elastic_2rrr({"a5": 0.45}), dt=0.01).outfcn
    assert other.table is not block.table
    assert not np.array_equal(other.table, block.table)


def test_a_worker_per_case_writes_what_one_process_writes(tmp_path):
    import json
    import os
    from sdrectl.paper.run import reproduce
    docs = {}
    for jobs in (1, 2):           # 2 cases on 2 jobs: a worker per case
        out = tmp_path / f"jobs{jobs}"
        docs[jobs] = reproduce(("nominal", "model-error"), str(out),
                               t_final=0.2, progress=False, jobs=jobs)
        files = sorted(os.listdir(out))
        assert docs[jobs]["files"]["written"] == [
            f for f in files if not f.startswith(".")]
        timing = json.load(open(out / "timing.json"))
        assert 0 < timing["simulation_wall_time_s"] <= timing["wall_time_s"]
    assert json.dumps(docs[1]["cases"], sort_keys=True) == \
        json.dumps(docs[2]["cases"], sort_keys=True)
    assert docs[1]["files"] == docs[2]["files"]


def _float_leaves(tree, path=()):
    """Every float of a nested metrics document, keyed by its path."""
    if isinstance(tree, dict):
        for key, value in tree.items():
            yield from _float_leaves(value, path + (str(key),))
    elif isinstance(tree, (list, tuple)):
        for i, value in enumerate(tree):
            yield from _float_leaves(value, path + (str(i),))
    elif isinstance(tree, float):
        yield "/".join(path), tree


@pytest.mark.slow
@pytest.mark.skipif(not COMPILED_DEFAULT,
                    reason="numba missing or SDRECTL_COMPILED=0")
@pytest.mark.parametrize("case", ["nominal", "model-error"])
def test_the_fast_path_reproduces_the_paper_figures(case):
    """Issue 9: the warm-started, compiled loop (the default with numba)
    gives the reproduction's figures of the cold SLICOT solve to 1e-6."""
    from sdrectl.paper.metrics import compute_metrics
    fast = simulate(case, warm_start=True)
    cold = simulate(case, warm_start=False)
    assert fast.nsolves == cold.nsolves == fast.nsteps
    assert set(fast.log.as_array()["method"]) >= {"newton"}
    assert set(cold.log.as_array()["method"]) == {"slicot"}
    fast_m, cold_m = dict(_float_leaves(compute_metrics(fast))), dict(
        _float_leaves(compute_metrics(cold)))
    assert fast_m.keys() == cold_m.keys() and len(fast_m) > 20
    for key, value in cold_m.items():
        if "residual" in key:
            # rounding noise on both paths, ~1e-12: only its bound matters
            assert fast_m[key] <= 1e-8 and value <= 1e-8, key
        elif math.isfinite(value):
            assert fast_m[key] == pytest.approx(value, rel=1e-6,
                                                abs=1e-12), key
    for name in ("x", "u", "pose"):
        a, b = getattr(fast, name), getattr(cold, name)
        assert np.max(np.abs(a - b)) <= 1e-6 * np.max(np.abs(b)), name
