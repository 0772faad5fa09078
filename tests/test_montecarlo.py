"""Tests of the Monte Carlo sweep (sdrectl.montecarlo) and the robot's family.

The cluster tests use a real ``distributed.LocalCluster`` with two worker
processes, started and closed here.  The engine's properties are tested on
the module's inverted-pendulum example (a few ms per run); the robot's
family (sdrectl.paper.robustness) on short horizons.
"""

import json
import logging
import os
import signal
import socket
import subprocess
import sys
import textwrap
import threading
import time
from functools import partial

import numpy as np
import pandas as pd
import pytest

distributed = pytest.importorskip("distributed")

import sdrectl  # noqa: E402
from sdrectl._io import LOCK_FILE  # noqa: E402
from sdrectl.cli import main  # noqa: E402
from sdrectl.exceptions import SDREArgumentError  # noqa: E402
from sdrectl.montecarlo import (  # noqa: E402
    BLAS_ENVIRONMENT, CheckpointError, SchedulerUnreachableError,
    draw_samples, montecarlo, pendulum_outputs, pendulum_sampler,
    pendulum_trial)
from sdrectl.paper.loop import simulate  # noqa: E402
from sdrectl.paper.metrics import tracking_errors  # noqa: E402
from sdrectl.paper.robustness import (  # noqa: E402
    ModelErrorFamily, build_trial, reduce_run, run_robustness, sample_family)

N = 16
SEED = 11
BUILD = partial(pendulum_trial, t_final=2.0)
SWEEP = dict(n=N, seed=SEED, reduce=pendulum_outputs, progress=False)
RUN_COLUMNS = ("wall_time", "cpu_time", "worker")  # what two runs differ in
REPO = os.path.dirname(os.path.dirname(os.path.abspath(sdrectl.__file__)))


def _results(table):
    """The table without its timing and worker columns."""
    return table.drop(columns=list(RUN_COLUMNS))


def _free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def cluster():
    with distributed.LocalCluster(
            n_workers=2, threads_per_worker=1, processes=True,
            dashboard_address=":0", env=dict(BLAS_ENVIRONMENT),
            silence_logs=logging.ERROR) as cl:
        yield cl


@pytest.fixture
def client(cluster):
    with distributed.Client(cluster.scheduler_address) as c:
        yield c


@pytest.fixture(scope="module")
def local_table():
    """The 16-sample sweep on the default local pool (2 worker processes)."""
    return montecarlo(BUILD, pendulum_sampler, workers=2, **SWEEP)


# --- the same table whatever ran it ---------------------------------------

def test_local_and_cluster_tables_are_bit_identical(local_table, cluster):
    remote = montecarlo(BUILD, pendulum_sampler,
                        client=cluster.scheduler_address, **SWEEP)
    assert local_table["ok"].all() and len(local_table) == N
    assert local_table.sample_id.tolist() == list(range(N))
    pd.testing.assert_frame_equal(_results(local_table), _results(remote),
                                  check_exact=True)
    assert remote.worker.str.startswith("tcp://").all()
    assert remote.worker.nunique() == 2


def test_in_process_run_matches_and_samples_do_not_depend_on_n(local_table):
    serial = montecarlo(BUILD, pendulum_sampler, n=3, seed=SEED,
                        reduce=pendulum_outputs, workers=0, progress=False)
    pd.testing.assert_frame_equal(_results(serial),
                                  _results(local_table.head(3)),
                                  check_exact=True)


def test_table_columns_and_values(local_table):
    assert list(local_table.columns) == [
        "sample_id", "seed", "gain", "theta0", "final_abs_theta",
        "peak_torque", "nsolves", "ok", "failure_type", "failure_message",
        "wall_time", "cpu_time", "worker"]
    assert (local_table.failure_type == "").all()
    assert (local_table.nsolves == 201).all()          # one solve per step
    assert (local_table.final_abs_theta < local_table.theta0.abs()).all()
    assert local_table.seed.nunique() == N


def test_a_table_of_samples_and_another_seed():
    samples = [{"gain": 1.0, "theta0": 0.2}, {"gain": 1.2, "theta0": -0.1}]
    table = montecarlo(partial(pendulum_trial, t_final=0.2), samples,
                       reduce=pendulum_outputs, workers=0, progress=False)
    assert table.gain.tolist() == [1.0, 1.2]
    other = draw_samples(pendulum_sampler, n=2, seed=SEED + 1)
    assert other != draw_samples(pendulum_sampler, n=2, seed=SEED)


def test_workers_run_blas_single_threaded(client):
    montecarlo(partial(pendulum_trial, t_final=0.05), pendulum_sampler, n=2,
               reduce=pendulum_outputs, client=client, progress=False)
    env = client.run(lambda: os.environ.get("OPENBLAS_NUM_THREADS"))
    assert set(env.values()) == {"1"}
    plugins = client.run(lambda dask_worker: sorted(dask_worker.plugins))
    assert all("sdrectl-single-threaded-blas" in p for p in plugins.values())


# --- faults ---------------------------------------------------------------

def test_a_sample_that_raises_becomes_a_failed_row(client):
    # gain 0: the controller's model has no input, the upright pendulum is
    # not stabilizable, and the tracker raises (on_failure='raise').
    samples = [{"gain": 1.0, "theta0": 0.3}, {"gain": 0.0, "theta0": 0.3},
               {"gain": 0.8, "theta0": -0.3}]
    table = montecarlo(partial(pendulum_trial, t_final=0.2), samples,
                       reduce=pendulum_outputs, client=client,
                       progress=False)
    assert table.ok.tolist() == [True, False, True]
    bad = table.iloc[1]
    assert bad.failure_type == "RiccatiError"
    assert "stabiliz" in bad.failure_message
    assert "\n" not in bad.failure_message
    assert np.isnan(bad.final_abs_theta) and np.isnan(bad.peak_torque)
    assert np.isfinite(table.final_abs_theta[[0, 2]]).all()


def _bad_outputs(trial, response):
    return {"trajectory": np.asarray(response.outputs)}


def test_a_reduction_that_returns_an_array_is_a_failed_row():
    table = montecarlo(partial(pendulum_trial, t_final=0.05),
                       pendulum_sampler, n=1, reduce=_bad_outputs, workers=0,
                       progress=False)
    assert not table.ok[0]
    assert "must be scalars" in table.failure_message[0]


def _kill_a_busy_worker(client, killed):
    """Kill (SIGKILL) a worker process while it is running a sample."""
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        busy = [w for w, tasks in client.processing().items() if tasks]
        if busy and any(client.processing().values()):
            time.sleep(0.05)                # let it get into the run
            pids = client.run(os.getpid, workers=busy[:1])
            for address, pid in pids.items():
                os.kill(pid, signal.SIGKILL)
                killed.append(address)
            return
        time.sleep(0.05)


@pytest.mark.slow
def test_a_killed_worker_loses_no_row_and_duplicates_none(local_table,
                                                          cluster, client):
    killed = []
    killer = threading.Thread(target=_kill_a_busy_worker,
                              args=(client, killed))
    killer.start()
    table = montecarlo(BUILD, pendulum_sampler, client=client, **SWEEP)
    killer.join()
    assert killed, "no worker was killed"
    assert table.sample_id.tolist() == list(range(N))
    assert table.ok.all()
    pd.testing.assert_frame_equal(_results(table), _results(local_table),
                                  check_exact=True)
    client.wait_for_workers(2, timeout=60)      # the nanny restarted it


@pytest.mark.slow
def test_a_sample_that_kills_its_worker_becomes_a_failed_row(cluster,
                                                             client):
    def build(sample):          # defined here: cloudpickle ships it by value
        if sample["theta0"] > 0.5:
            os._exit(3)         # the worker process dies
        return pendulum_trial(sample, t_final=0.1)

    # One sample, alone on the cluster, and no retry: the scheduler gives up
    # at the first death (other tasks assigned to a dying worker would
    # count it too; the default retries them, see the test above).
    scheduler = cluster.scheduler           # in this process
    allowed, scheduler.allowed_failures = scheduler.allowed_failures, 0
    try:
        table = montecarlo(build, [{"gain": 1.0, "theta0": 0.9}],
                           reduce=pendulum_outputs, client=client,
                           progress=False)
    finally:
        scheduler.allowed_failures = allowed
    assert table.ok.tolist() == [False]
    assert table.failure_type[0] == "KilledWorker"
    assert "workers died" in table.failure_message[0]
    client.wait_for_workers(2, timeout=60)


def test_cli_help(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["robustness", "--help"])
    assert exc.value.code == 0
    out = capsys.readouterr().out
    for option in ("--scheduler", "--resume", "--spread", "--jobs"):
        assert option in out


_DRIVER = textwrap.dedent("""
    import signal
    import sys
    import time
    from sdrectl.montecarlo import (montecarlo, pendulum_outputs,
                                    pendulum_sampler, pendulum_trial)

    def slow_trial(*args, **kwargs):
        # BUILD's trial, held back so that the sweep is still running when
        # the test interrupts it (a trial alone takes well under 0.1 s)
        time.sleep(0.25)
        return pendulum_trial(*args, t_final=2.0, **kwargs)

    if __name__ == "__main__":
        # the test's Ctrl-C must reach the sweep even where this process
        # inherits SIGINT ignored (a shell's background job does)
        signal.signal(signal.SIGINT, signal.default_int_handler)
        address, path = sys.argv[1], sys.argv[2]
        n, seed = int(sys.argv[3]), int(sys.argv[4])
        montecarlo(slow_trial, pendulum_sampler,
                   n=n, seed=seed, reduce=pendulum_outputs, client=address,
                   checkpoint=path, checkpoint_interval=0, progress=False)
""")


def _rows_in(path):
    try:
        with open(path) as fh:
            return json.load(fh)
    except (OSError, ValueError):
        return None


@pytest.mark.slow
def test_an_interrupted_sweep_resumes(local_table, cluster, client,
                                      tmp_path):
    script = tmp_path / "driver.py"
    script.write_text(_DRIVER)
    checkpoint = tmp_path / "checkpoint.json"
    env = dict(os.environ, PYTHONPATH=REPO)
    proc = subprocess.Popen(
        [sys.executable, str(script), cluster.scheduler_address,
         str(checkpoint), str(N), str(SEED)], env=env,
        stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None:
        doc = _rows_in(checkpoint)
        if doc and len(doc["rows"]) >= 3:
            break
        time.sleep(0.05)
    assert proc.poll() is None, "the sweep ended before it was interrupted"
    proc.send_signal(signal.SIGINT)                  # Ctrl-C
    _, err = proc.communicate(timeout=60)
    assert proc.returncode != 0 and "KeyboardInterrupt" in err, err
    partial_doc = _rows_in(checkpoint)
    assert partial_doc["status"] == "interrupted"
    finished = pd.DataFrame(partial_doc["rows"])
    assert 3 <= len(finished) < N

    table = montecarlo(BUILD, pendulum_sampler, client=client,
                       checkpoint=checkpoint, resume=True, **SWEEP)
    assert table.sample_id.tolist() == list(range(N))
    pd.testing.assert_frame_equal(_results(table), _results(local_table),
                                  check_exact=True)
    kept = table.set_index("sample_id").loc[finished.sample_id]
    # The finished rows were not redone: same worker and wall time.
    assert kept.worker.tolist() == finished.worker.tolist()
    assert kept.wall_time.tolist() == finished.wall_time.tolist()
    assert _rows_in(checkpoint)["status"] == "complete"


def test_resume_refuses_another_sweeps_checkpoint(tmp_path):
    path = tmp_path / "c.json"
    small = partial(pendulum_trial, t_final=0.05)
    kw = dict(n=2, reduce=pendulum_outputs, workers=0, progress=False,
              checkpoint=path)
    montecarlo(small, pendulum_sampler, seed=1, **kw)
    with pytest.raises(CheckpointError, match="already exists; pass resume"):
        montecarlo(small, pendulum_sampler, seed=1, **kw)
    with pytest.raises(CheckpointError, match="seed was 1, now 2"):
        montecarlo(small, pendulum_sampler, seed=2, resume=True, **kw)
    done = montecarlo(small, pendulum_sampler, seed=1, resume=True, **kw)
    assert len(done) == 2
    # A larger n extends the sweep (the first rows are kept), a smaller one
    # reads its first rows; the checkpoint keeps every row.
    kw.pop("n")
    more = montecarlo(small, pendulum_sampler, seed=1, n=3, resume=True, **kw)
    pd.testing.assert_frame_equal(more.head(2), done)
    fewer = montecarlo(small, pendulum_sampler, seed=1, n=1, resume=True,
                       **kw)
    pd.testing.assert_frame_equal(fewer, done.head(1))
    assert len(json.loads(path.read_text())["rows"]) == 3
    path.write_text("{}")
    with pytest.raises(CheckpointError, match="not a sweep checkpoint"):
        montecarlo(small, pendulum_sampler, seed=1, n=2, resume=True, **kw)


def test_an_unreachable_scheduler_is_a_clear_error():
    address = f"tcp://127.0.0.1:{_free_port()}"
    with pytest.raises(SchedulerUnreachableError,
                       match=f"no Dask scheduler answered at '{address}' "
                             f"within 1 s"):
        montecarlo(BUILD, pendulum_sampler, client=address,
                   connect_timeout=1, **SWEEP)


@pytest.mark.parametrize("kwargs, message", [
    (dict(n=0), "n must be a positive integer; received 0"),
    (dict(n=-3), "n must be a positive integer; received -3"),
    (dict(n=2.5), "n must be a positive integer; received 2.5"),
    (dict(n=None), "n .the number of samples. is required"),
    (dict(n=2, seed=-1), "seed must be a non-negative integer"),
    (dict(n=2, workers=-1), "workers must be a non-negative integer"),
    (dict(n=2, workers=1, client="tcp://127.0.0.1:1"),
     "cannot be combined with client="),
    (dict(n=2, workers=0, checkpoint="no/such/dir/c.json"),
     r"checkpoint 'no/such/dir/c.json': its directory '.*no/such/dir' does "
     r"not exist"),
    (dict(n=2, workers=0, checkpoint=3), "checkpoint must be a file path"),
    (dict(n=2, workers=0, settings={"f": object()}),
     r"settings must be JSON-ready .*; Object of type object is not JSON"),
    (dict(n=2, client=123), "client must be a distributed.Client, the "
                            "address of a Dask scheduler .*; received int 123"),
    (dict(n=2, client="tcp://127.0.0.1:1", connect_timeout=float("nan")),
     "connect_timeout must be a positive number of seconds; received nan"),
    (dict(n=2, client="tcp://127.0.0.1:1", connect_timeout=-1),
     "connect_timeout must be a positive number of seconds; received -1"),
    (dict(n=2, client="tcp://127.0.0.1:1", connect_timeout="5"),
     "connect_timeout must be a positive number of seconds; received '5'"),
    (dict(n=2, workers=0, checkpoint_interval=-1),
     "checkpoint_interval must be a non-negative number of seconds; "
     "received -1"),
    (dict(n=2, workers=0, checkpoint_interval=float("nan")),
     "checkpoint_interval must be a non-negative number"),
    (dict(n=2, workers=0, samples=None),
     "samples must be a sampler samples.rng. -> dict, a sequence of dicts or "
     "a pandas.DataFrame; received NoneType None"),
    (dict(n=2, workers=0, samples="abc"), "samples must be a sampler"),
])
def test_bad_sweep_arguments(kwargs, message, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    samples = kwargs.pop("samples", pendulum_sampler)
    with pytest.raises(SDREArgumentError, match=message):
        montecarlo(BUILD, samples, reduce=pendulum_outputs,
                   progress=False, **kwargs)
    assert os.listdir(tmp_path) == []           # refused before anything ran


@pytest.mark.parametrize("samples, message", [
    (lambda rng: [1.0], "a sample must be a dict of scalars"),
    (lambda rng: {"ok": 1.0}, r"reserved column names \['ok'\]"),
    (lambda rng: {"x": np.zeros(2)}, "must be scalars"),
    ([{"gain": 1.0}], r"n \(5\) exceeds the number of samples"),
])
def test_bad_samples(samples, message):
    with pytest.raises(SDREArgumentError, match=message):
        draw_samples(samples, n=5)


# --- the robot's model-error family ---------------------------------------

def test_spread_zero_is_the_papers_model_error_case():
    family = ModelErrorFamily(spread=0.0, t_final=0.1)
    sample = {"sample_id": 0, "seed": 0,
              **sample_family(family, np.random.default_rng(3))}
    trial = build_trial(family, sample)
    row = reduce_run(trial, trial.run())
    run = simulate("model-error", t_final=0.1)
    e = tracking_errors(run.pose, run.pose_ref)
    assert row["peak_torque"] == np.max(np.abs(run.u))
    assert row["final_error_x"] == abs(e[0, -1])
    assert row["final_error_orientation_deg"] == abs(e[2, -1])
    assert row["nsolves"] == run.nsolves
    assert row["min_stabilizability_margin"] == \
        run.log.summary()["min_stabilizability_margin"]


def test_the_model_factors_reach_the_controllers_model():
    family = ModelErrorFamily(spread=0.1, t_final=0.01)
    sample = {"sample_id": 0, "seed": 0, "inertia": 0.85, "stiffness": 1.05,
              "damping": 0.95, "initial_error1": 1.1, "initial_error2": 0.9,
              "initial_error3": 1.0}
    trial = build_trial(family, sample)
    model = trial.context["tracker"].model
    plant = trial.context["plant"]
    assert model.params["k1"] == plant.params["k1"] * 1.05
    assert model.params["m5"] == plant.params["m5"] * 0.85
    assert model.params["d2"] == plant.params["d2"] * 0.95
    paper = simulate("model-error", t_final=0.01).x[:3, 0]
    ref = trial.X0[:3]
    assert ref[2] == paper[2] and ref[0] != paper[0]


@pytest.mark.parametrize("kwargs, message", [
    (dict(spread=-0.1), r"spread must be a number in \[0, 1\) \(the factors "
                        r"stay positive\); received -0.1"),
    (dict(spread=1.0), r"spread must be a number in \[0, 1\)"),
    (dict(case="bogus"), "unknown case 'bogus'"),
    (dict(controller="pid"), "unknown controller 'pid'"),
    (dict(t_final=0.015), "must be a multiple of dt"),
    (dict(t_final=0), "t_final must be a positive number"),
])
def test_bad_family(kwargs, message):
    with pytest.raises(SDREArgumentError, match=message):
        ModelErrorFamily(**kwargs)


def test_a_sweep_begun_as_sdre_tracker_resumes_as_paper(tmp_path):
    family = ModelErrorFamily(t_final=0.01)
    kw = dict(out_dir=tmp_path, workers=0, progress=False, plots=False)
    first, _ = run_robustness(family, n=1, **kw)
    path = tmp_path / "checkpoint.json"
    old = json.loads(path.read_text())      # as the old name wrote it
    old["identity"]["settings"]["controller"] = "sdre_tracker"
    path.write_text(json.dumps(old))
    table, _ = run_robustness(family, n=2, resume=True, **kw)
    assert table.ok.tolist() == [True, True]
    assert table.wall_time[0] == first.wall_time[0]     # not rerun
    with pytest.raises(CheckpointError,
                       match=r"another sweep: settings was \{.*'controller': "
                             r"'sdre_tracker'.*now \{.*'controller': "
                             r"'sdre-trajgen'"):
        run_robustness(ModelErrorFamily(t_final=0.01,
                                        controller="sdre-trajgen"),
                       n=2, resume=True, **kw)


def test_the_papers_tracker_is_paper_and_sdre_tracker_its_old_name():
    assert ModelErrorFamily().controller == "paper"
    with pytest.warns(FutureWarning, match="the controller name "
                                           "'sdre_tracker' is deprecated: "
                                           "use 'paper'"):
        family = ModelErrorFamily(controller="sdre_tracker")
    assert family == ModelErrorFamily(controller="paper")
    assert family.as_dict()["controller"] == "paper"


@pytest.mark.slow
def test_robustness_outputs(cluster, tmp_path):
    family = ModelErrorFamily(spread=0.2, t_final=0.1)
    table, paths = run_robustness(family, n=4, seed=2, out_dir=tmp_path,
                                  client=cluster.scheduler_address,
                                  progress=False)
    assert sorted(paths) == ["ecdf", "parquet", "scatter", "summary",
                             "table", "worst_run"]
    for p in paths.values():
        assert os.path.getsize(p) > 0
    assert len(table) == 4 and table.ok.all()
    csv = pd.read_csv(paths["table"])
    assert np.array_equal(csv.final_position_error,
                          table.final_position_error)
    pd.testing.assert_frame_equal(pd.read_parquet(paths["parquet"]), table,
                                  check_dtype=False)
    text = open(paths["summary"]).read()
    assert "**4 of 4 runs succeeded (100.0 %).**" in text
    assert "it reproduces its row: True" in text
    assert not [f for f in os.listdir(tmp_path)         # no temporary files
                if f.startswith(".") and f != LOCK_FILE]


# --- the command line -------------------------------------------------------

@pytest.mark.parametrize("argv, message", [
    (["--n", "0"], "argument --n: expected a positive integer; received '0'"),
    (["--jobs", "0"], "argument --jobs: expected a positive integer"),
    (["--workers", "0"], "argument --workers: expected a positive integer"),
    (["--case", "bogus"], "argument --case: invalid choice: 'bogus'"),
    (["--seed", "-1"], "argument --seed: expected a non-negative integer; "
                       "received '-1'"),
])
def test_cli_bad_arguments_exit_2(argv, message, capsys, tmp_path):
    out = tmp_path / "r"
    with pytest.raises(SystemExit) as exc:
        main(["robustness", "--out", str(out)] + argv)
    assert exc.value.code == 2
    assert message in capsys.readouterr().err
    assert not out.exists()


@pytest.mark.parametrize("argv, message", [
    (["--spread", "-0.1"], "spread must be a number in [0, 1) (the factors "
                           "stay positive); received -0.1"),
    (["--t-final", "0.015"], "t_final (0.015 s) must be a multiple of dt"),
])
def test_cli_bad_settings_one_line_exit_2(argv, message, capsys, tmp_path):
    assert main(["robustness", "--out", str(tmp_path)] + argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("sdrectl: error: ") and err.count("\n") == 1
    assert message in err


@pytest.mark.parametrize("exists", [False, True])
def test_cli_unreachable_scheduler(exists, capsys, tmp_path):
    address = f"tcp://127.0.0.1:{_free_port()}"
    out = tmp_path / "r"
    if exists:
        out.mkdir()
    status = main(["robustness", "--scheduler", address, "--out",
                   str(out), "--t-final", "0.01", "--n", "1"])
    assert status == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert err.startswith(f"sdrectl: error: no Dask scheduler answered at "
                          f"'{address}'")
    # no lock file left behind, nor the directory this run created
    assert os.listdir(out) == [] if exists else not out.exists()


def test_cli_out_is_a_file(capsys, tmp_path):
    target = tmp_path / "file"
    target.write_text("x")
    assert main(["robustness", "--out", str(target), "--n", "1"]) == 2
    err = capsys.readouterr().err
    assert err == (f"sdrectl: error: output path {str(target)!r} exists and "
                   f"is not a directory\n")


@pytest.mark.slow
def test_cli_sigterm_keeps_the_finished_runs_and_resume_finishes(
        cluster, capsys, tmp_path):
    out = str(tmp_path / "r")
    argv = ["robustness", "--n", "6", "--t-final", "0.3", "--out", out,
            "--scheduler", cluster.scheduler_address, "--quiet",
            "--no-plots"]
    proc = subprocess.Popen([sys.executable, "-m", "sdrectl.cli", *argv],
                            env=dict(os.environ, PYTHONPATH=REPO),
                            stderr=subprocess.PIPE, text=True)
    checkpoint = os.path.join(out, "checkpoint.json")
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None:
        doc = _rows_in(checkpoint)
        if doc and doc["rows"]:
            break
        time.sleep(0.05)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 143
    assert "interrupted by SIGTERM; the finished runs are kept" in err
    doc = _rows_in(checkpoint)
    assert doc["status"] == "interrupted" and 1 <= len(doc["rows"]) < 6
    assert main(argv + ["--resume"]) == 0
    assert "6 of 6 runs succeeded" in capsys.readouterr().out
    table = pd.read_parquet(os.path.join(out, "runs.parquet"))
    assert table.sample_id.tolist() == list(range(6))


def test_cli_directory_of_a_running_sweep(capsys, tmp_path):
    holder = subprocess.Popen(
        [sys.executable, "-c",
         "import sys, time; from sdrectl._io import locked_directory\n"
         "with locked_directory(sys.argv[1]):\n"
         "    print('locked', flush=True); time.sleep(60)", str(tmp_path)],
        env=dict(os.environ, PYTHONPATH=REPO), stdout=subprocess.PIPE,
        text=True)
    try:
        assert holder.stdout.readline().strip() == "locked"
        assert main(["robustness", "--out", str(tmp_path), "--n", "1"]) == 2
    finally:
        holder.kill()
        holder.wait()
    err = capsys.readouterr().err
    assert err.startswith("sdrectl: error: another sdrectl run (pid ")
    assert err.count("\n") == 1


def test_cli_sweep_then_resume(cluster, capsys, tmp_path):
    out = str(tmp_path / "r")
    argv = ["robustness", "--n", "2", "--t-final", "0.02", "--seed", "4",
            "--out", out, "--scheduler", cluster.scheduler_address,
            "--quiet", "--no-plots"]
    assert main(argv) == 0
    first = pd.read_csv(os.path.join(out, "runs.csv"))
    assert "2 of 2 runs succeeded" in capsys.readouterr().out
    assert main(argv) == 2
    assert "already holds a sweep (2 of 2 runs); add --resume" in \
        capsys.readouterr().err
    assert main(argv + ["--resume"]) == 0
    again = pd.read_csv(os.path.join(out, "runs.csv"))
    pd.testing.assert_frame_equal(first, again)      # nothing was rerun
    assert main(argv[:-2] + ["--resume", "--seed", "5"]) == 2
    assert "seed was 4, now 5" in capsys.readouterr().err
    # The robot's runs on the cluster are bit for bit those of this process.
    family = ModelErrorFamily(t_final=0.02)
    here = montecarlo(partial(build_trial, family),
                      partial(sample_family, family), n=2, seed=4,
                      reduce=reduce_run, workers=0, progress=False)
    there = pd.read_parquet(os.path.join(out, "runs.parquet"))
    pd.testing.assert_frame_equal(_results(here), _results(there),
                                  check_exact=True, check_dtype=False)


def test_a_compare_controller_runs_on_the_sampled_model():
    from sdrectl.paper.compare import RECOMMENDED
    family = ModelErrorFamily(spread=0.1, t_final=0.05,
                              controller=RECOMMENDED)
    sample = {"sample_id": 0, "seed": 0, "inertia": 0.85, "stiffness": 1.05,
              "damping": 0.95, "initial_error1": 1.0, "initial_error2": 1.0,
              "initial_error3": 1.0}
    trial = build_trial(family, sample)
    ctrl = trial.context["tracker"]
    assert ctrl.pattern == "trajgen" and ctrl.model.params["m5"] == \
        trial.context["plant"].params["m5"] * 0.85
    row = reduce_run(trial, trial.run())
    assert row["peak_torque"] <= 60.0 + 1e-12 and row["nsolves"] == 6
    with pytest.raises(SDREArgumentError, match="dt must be 0.01 s"):
        build_trial(ModelErrorFamily(spread=0.1, t_final=0.04, dt=0.02,
                                     controller=RECOMMENDED), sample)
