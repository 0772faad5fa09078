"""Worker processes of the CLI runs (sdrectl._workers)."""

import math
import multiprocessing
import os

import pytest

from sdrectl._workers import WorkerError, run_tasks, start_workers


def test_results_come_back_in_task_order_and_are_reported_as_they_finish():
    seen = []
    results = run_tasks(abs, [-3, 1, -2, 5, -4], jobs=2,
                        on_result=lambda i, r: seen.append((i, r)))
    assert results == [3, 1, 2, 5, 4]
    assert sorted(seen) == [(0, 3), (1, 1), (2, 2), (3, 5), (4, 4)]
    assert multiprocessing.active_children() == []


def test_a_failing_task_raises_its_own_exception_and_stops_the_workers():
    with pytest.raises(ValueError, match="math domain error") as info:
        run_tasks(math.sqrt, [4.0, -1.0, 9.0, 16.0], jobs=2,
                  label=lambda t: f"sqrt({t})")
    notes = getattr(info.value, "__notes__", None)
    if notes is not None:                           # Python >= 3.11
        assert "in the worker running sqrt(-1.0)" in notes[0]
    assert multiprocessing.active_children() == []


def test_a_worker_that_dies_is_an_error_not_a_hang():
    with pytest.raises(WorkerError, match=r"a worker process died \(exit "
                                          r"code 3\) while running 3"):
        run_tasks(os._exit, [3, 3], jobs=2)
    assert multiprocessing.active_children() == []


def test_one_job_runs_in_this_process():
    pids = run_tasks(_pid, [None, None], jobs=1)
    assert pids == [os.getpid()] * 2


def _pid(_):
    return os.getpid()


@pytest.mark.parametrize("jobs", [1, 2])
def test_prepare_runs_once_here_before_any_task(jobs):
    order = []
    results = run_tasks(abs, [-1, -2], jobs=jobs,
                        prepare=lambda: order.append("prepare"),
                        on_result=lambda i, r: order.append(i))
    assert results == [1, 2]
    assert order[0] == "prepare" and sorted(order[1:]) == [0, 1]
    assert multiprocessing.active_children() == []


# ------------------------------------------------ workers started in advance
def _loaded(name):
    import sys
    return name in sys.modules, os.getpid()


def test_started_workers_preload_and_serve_several_runs():
    with start_workers(2, preload=("json",)) as pool:
        pids = {p.pid for p in multiprocessing.active_children()}
        assert len(pool) == 2 and len(pids) == 2
        first = run_tasks(_loaded, ["json", "json"], jobs=2, workers=pool)
        assert all(loaded for loaded, _ in first)
        assert {pid for _, pid in first} <= pids
        assert run_tasks(abs, [-1, -2, -3], jobs=2, workers=pool) == [1, 2, 3]
        assert {p.pid for p in multiprocessing.active_children()} == pids
    assert multiprocessing.active_children() == []


def test_a_failure_on_started_workers_stops_them_for_good():
    with start_workers(2) as pool:
        with pytest.raises(ValueError, match="math domain error"):
            run_tasks(math.sqrt, [4.0, -1.0, 9.0], jobs=2, workers=pool)
        assert pool.stopped and multiprocessing.active_children() == []
        with pytest.raises(RuntimeError, match="pool was stopped"):
            run_tasks(abs, [-1, -2], jobs=2, workers=pool)
    assert multiprocessing.active_children() == []


def test_a_preload_that_fails_is_the_error_of_the_first_task():
    with start_workers(2, preload=("sdrectl_no_such_module",)) as pool:
        with pytest.raises(ModuleNotFoundError, match="sdrectl_no_such"):
            run_tasks(abs, [-1, -2], jobs=2, workers=pool)
    assert multiprocessing.active_children() == []


def test_an_exception_in_the_block_stops_the_started_workers():
    with pytest.raises(KeyboardInterrupt):
        with start_workers(2):
            assert len(multiprocessing.active_children()) == 2
            raise KeyboardInterrupt
    assert multiprocessing.active_children() == []
