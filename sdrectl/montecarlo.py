"""Monte Carlo sweeps of closed loops, on this machine or a Dask cluster.

A sweep has three pieces, in the shape of Drake's ``MonteCarloSimulation``:

* ``build(sample) -> Trial``: builds one closed loop from one sample (a dict
  of parameters and initial errors) -- the system, its time grid and its
  initial state;
* ``reduce(trial, response) -> dict``: reduces one finished run to its scalar
  outputs;
* :func:`montecarlo`, the sweep.  It draws the samples, seeding each one
  from ``(seed, sample_id)`` alone, so that a sample, and therefore its row,
  does not depend on how many samples were drawn nor on which worker ran
  it.  It owns the parallelism, the progress bar, the failures and the
  checkpoint.

What travels to a worker is the *recipe* -- `build`, `reduce` (module-level
functions, or :func:`functools.partial` of them) and the sample -- not a
built loop: the worker builds and runs the loop itself, so nothing but
plain data and importable functions has to pickle.

Executor
--------
Every sweep runs on ``dask.distributed``.  Without `client`, it starts a
``distributed.LocalCluster`` of one single-threaded worker process per core
and closes it at the end; with ``client=`` (a ``distributed.Client`` or a
scheduler address such as ``'tcp://host:8786'``), the same tasks go to that
cluster.  One code path for both means the local run and the cluster run
give the same rows bit for bit, and that a worker process that dies has its
runs rescheduled by Dask in both cases (``concurrent.futures`` breaks the
whole pool instead).  ``workers=0`` runs the samples one after the other in
this process, without Dask (for debugging and for small examples).

BLAS threads
------------
The loops solve thousands of small Riccati equations, for which threaded
OpenBLAS is several times slower, and a different thread count may change
the last bits of a result.  Every worker therefore runs BLAS single-threaded:
the local pool sets ``OPENBLAS_NUM_THREADS=1`` (and the OpenMP and MKL
equivalents) in each worker's environment before it starts; on an existing
cluster, Dask's nannies set the same variables before they start a worker
(``distributed.nanny.pre-spawn-environ``), and a worker plugin checks it in
every worker (and limits the threads with ``threadpoolctl`` where that is
installed, for workers started without a nanny).

Faults
------
* A run that raises becomes a failed row (``ok`` False, the exception's type
  and one-line message); the sweep goes on.
* A worker process that dies has its runs retried by Dask on another
  worker; each sample is recorded once.  A sample that kills every worker it
  runs on (``distributed.scheduler.allowed-failures`` times) becomes a failed
  row of type ``KilledWorker``.
* With `checkpoint`, the finished rows are written to a JSON file atomically
  (every `checkpoint_interval` seconds, and when the sweep ends or is
  interrupted).  ``resume=True`` reads it and runs only the missing samples.

Examples
--------
A sweep of the inverted-pendulum example of this module, in this process:

>>> import functools
>>> from sdrectl.montecarlo import (montecarlo, pendulum_outputs,
...                                 pendulum_sampler, pendulum_trial)
>>> table = montecarlo(functools.partial(pendulum_trial, t_final=0.5),
...                    pendulum_sampler, n=4, seed=1, reduce=pendulum_outputs,
...                    workers=0, progress=False)
>>> table[['sample_id', 'ok']].values.tolist()
[[0, True], [1, True], [2, True], [3, True]]
>>> bool((table.final_abs_theta < table.theta0.abs()).all())
True
"""

import json
import logging
import math
import os
import socket
import time
import uuid
import warnings
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import (TYPE_CHECKING, Any, Callable, Mapping, Optional, Sequence,
                    Union)

import numpy as np
import control as ct

from ._io import atomic_write_json
from ._optional import available, require
from ._typing import ArrayLike, StrPath
from .exceptions import SDREArgumentError, SDREError

if TYPE_CHECKING:
    import pandas as pd
    from distributed import Client
    from distributed import WorkerPlugin as _WorkerPlugin
elif available("distributed"):  # an optional extra: workers=0 needs none
    from distributed import WorkerPlugin as _WorkerPlugin
else:                           # pragma: no cover
    _WorkerPlugin = object

__all__ = ["Trial", "montecarlo", "draw_samples", "sample_rng", "run_sample",
           "require_packages", "SweepError", "SchedulerUnreachableError",
           "CheckpointError", "RESERVED_COLUMNS", "BLAS_ENVIRONMENT", "pendulum_trial",
           "pendulum_sampler", "pendulum_outputs"]

BLAS_ENVIRONMENT = {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1",
                    "MKL_NUM_THREADS": "1"}
"""Environment of every worker: single-threaded BLAS (module docstring)."""

RESERVED_COLUMNS = ("sample_id", "seed", "ok", "failure_type",
                    "failure_message", "wall_time", "cpu_time", "worker")
"""Columns the sweep adds to every row (samples and outputs may not use
them)."""

_CHECKPOINT_FORMAT = "sdrectl-montecarlo/1"

# build(sample) -> Trial (or anything with run()); reduce(trial, response)
# -> outputs; a sampler(rng) -> sample values.
_Build = Callable[[dict[str, Any]], Any]
_Reduce = Callable[[Any, Any], Mapping[str, Any]]
_Samples = Union[Callable[[np.random.Generator], dict[str, Any]],
                 Sequence[Mapping[str, Any]], "pd.DataFrame"]


class SweepError(SDREError, RuntimeError):
    """A sweep could not finish (its finished rows are in the checkpoint)."""


class SchedulerUnreachableError(SweepError, ConnectionError):
    """No Dask scheduler answered at the given address in time."""


class CheckpointError(SDREError, ValueError):
    """A checkpoint cannot be used: it belongs to another sweep, or resuming
    was not asked for."""


@dataclass
class Trial:
    """One closed loop, ready to run: what a sweep's `build` returns.

    Attributes
    ----------
    system : control.InputOutputSystem
        The closed loop.
    timepts : array_like
        Time grid of ``ct.input_output_response``.
    X0 : array_like, optional
        Initial state (default 0).
    U : array_like, optional
        Input (default 0).
    options : dict, optional
        More keywords of ``ct.input_output_response``.
    context : object, optional
        Anything `reduce` needs besides the response (the blocks, the
        sample, ...).
    """

    system: ct.InputOutputSystem
    timepts: ArrayLike
    X0: ArrayLike = 0.0
    U: ArrayLike = 0.0
    options: dict[str, Any] = field(default_factory=dict)
    context: Any = None

    def run(self) -> ct.TimeResponseData:
        """Simulate: ``ct.input_output_response`` of the loop."""
        return ct.input_output_response(self.system, self.timepts, self.U,
                                        self.X0, **self.options)


# --- samples ---------------------------------------------------------------

def sample_rng(seed: int, sample_id: int) -> np.random.Generator:
    """The random generator of one sample: a function of seed and id only.

    Examples
    --------
    >>> from sdrectl.montecarlo import sample_rng
    >>> float(sample_rng(7, 3).random()) == float(sample_rng(7, 3).random())
    True
    """
    return np.random.default_rng(
        np.random.SeedSequence(int(seed), spawn_key=(int(sample_id),)))


def _sample_seed(seed, sample_id):
    """A 32-bit seed for whatever randomness the run itself needs."""
    ss = np.random.SeedSequence(int(seed), spawn_key=(int(sample_id), 1))
    return int(ss.generate_state(1, np.uint32)[0])


def _plain(value):
    """A JSON-ready Python scalar (numpy scalars become float/int/bool)."""
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return float(value)
    if value is None or isinstance(value, str):
        return value
    raise SDREArgumentError(
        f"sample and output values must be scalars (float, int, bool, str); "
        f"received {type(value).__name__} {value!r}")


def _check_names(mapping, what):
    clash = sorted(set(mapping) & set(RESERVED_COLUMNS))
    if clash:
        raise SDREArgumentError(
            f"{what} may not use the reserved column names {clash} "
            f"(reserved: {list(RESERVED_COLUMNS)})")
    return {str(k): _plain(v) for k, v in mapping.items()}


def draw_samples(samples: _Samples, n: Optional[int] = None, seed: int = 0
                 ) -> list[dict[str, Any]]:
    """The sweep's samples: dicts with ``sample_id``, ``seed`` and the values.

    Parameters
    ----------
    samples : callable or sequence of dict or pandas.DataFrame
        A sampler ``samples(rng) -> dict`` (called once per sample with
        :func:`sample_rng` ``(seed, sample_id)``), or a table of samples.
    n : int, optional
        Number of samples; required with a sampler, and at most the table's
        length with a table (default all of it).
    seed : int, optional
        Seed of the sweep.

    Returns
    -------
    list of dict

    Examples
    --------
    >>> from sdrectl.montecarlo import draw_samples
    >>> a = draw_samples(lambda rng: {'k': rng.uniform()}, n=3, seed=5)
    >>> b = draw_samples(lambda rng: {'k': rng.uniform()}, n=5, seed=5)
    >>> a == b[:3], sorted(a[0])
    (True, ['k', 'sample_id', 'seed'])
    >>> draw_samples([{'k': 1.0}, {'k': 2.0}])[1]['k']
    2.0
    """
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) \
            or seed < 0:
        raise SDREArgumentError(
            f"seed must be a non-negative integer; received {seed!r}")
    if not (callable(samples) or hasattr(samples, "to_dict")
            or isinstance(samples, Sequence)) or isinstance(samples, str):
        raise SDREArgumentError(
            f"samples must be a sampler samples(rng) -> dict, a sequence of "
            f"dicts or a pandas.DataFrame; received "
            f"{type(samples).__name__} {samples!r}")
    if callable(samples):
        if n is None:
            raise SDREArgumentError("n (the number of samples) is required "
                                    "with a sampler")
        sampler = samples
        table: list[Mapping[str, Any]] = []
    else:
        sampler = None
        table = (samples.to_dict("records") if hasattr(samples, "to_dict")
                 else list(samples))
        n = len(table) if n is None else n
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise SDREArgumentError(
            f"n must be a positive integer; received {n!r}")
    if sampler is None and n > len(table):
        raise SDREArgumentError(
            f"n ({n}) exceeds the number of samples in the table "
            f"({len(table)})")
    out = []
    for i in range(int(n)):
        values = (table[i] if sampler is None
                  else sampler(sample_rng(seed, i)))
        if not isinstance(values, dict):
            raise SDREArgumentError(
                f"a sample must be a dict of scalars; sample {i} is a "
                f"{type(values).__name__}")
        out.append({"sample_id": i, "seed": _sample_seed(seed, i),
                    **_check_names(values, f"sample {i}")})
    return out


# --- one run (in the worker) ----------------------------------------------

def _one_line(text, limit=500):
    text = " ".join(str(text).split())
    return text if len(text) <= limit else text[:limit - 3] + "..."


def _worker_name():
    try:
        from distributed import get_worker
        return get_worker().address
    except (ImportError, ValueError):
        return f"{socket.gethostname()}:{os.getpid()}"


def run_sample(sample: Mapping[str, Any], build: _Build, reduce: _Reduce
               ) -> dict[str, Any]:
    """Build, run and reduce one sample; never raises an ``Exception``.

    Returns the sample's row: the sample, the outputs of `reduce`, ``ok``,
    ``failure_type`` and ``failure_message`` (empty when ``ok``),
    ``wall_time`` and ``cpu_time`` (s; the run's thread CPU time: a wall
    time well above it says the machine was busy) and ``worker``.  A run
    that raises gives a row with ``ok`` False and no outputs.

    Examples
    --------
    >>> from sdrectl.montecarlo import run_sample
    >>> def build(sample):
    ...     raise ArithmeticError('singular')
    >>> row = run_sample({'sample_id': 0, 'seed': 1}, build, None)
    >>> row['ok'], row['failure_type'], row['failure_message']
    (False, 'ArithmeticError', 'singular')
    """
    start, cpu = time.perf_counter(), time.thread_time()
    try:
        trial = build(dict(sample))
        outputs = _check_names(reduce(trial, trial.run()), "outputs")
        failure = ("", "")
    except Exception as exc:            # a failed run is a row, not a crash
        outputs = {}
        failure = (type(exc).__name__, _one_line(exc))
    return {**sample, **outputs, "ok": not failure[0],
            "failure_type": failure[0], "failure_message": failure[1],
            "wall_time": time.perf_counter() - start,
            "cpu_time": time.thread_time() - cpu, "worker": _worker_name()}


def _failed_row(sample, exc):
    return {**sample, "ok": False, "failure_type": type(exc).__name__,
            "failure_message": _one_line(exc), "wall_time": math.nan,
            "cpu_time": math.nan, "worker": ""}


# --- the table -------------------------------------------------------------

def _columns(rows, sample_keys):
    """Column order: id, seed, sample, outputs (first seen), bookkeeping."""
    head = ["sample_id", "seed"] + [k for k in sample_keys
                                    if k not in ("sample_id", "seed")]
    tail = ["ok", "failure_type", "failure_message", "wall_time", "cpu_time",
            "worker"]
    outputs = []
    seen = set(head) | set(tail)
    for row in rows:
        for k in row:
            if k not in seen:
                seen.add(k)
                outputs.append(k)
    return head + outputs + tail


def _table(rows, sample_keys):
    pd = _pandas()
    rows = sorted(rows, key=lambda r: r["sample_id"])
    columns = _columns(rows, sample_keys)
    records = [[r.get(c, math.nan) for c in columns] for r in rows]
    return pd.DataFrame.from_records(records, columns=columns)


# --- checkpoint ------------------------------------------------------------

class _Checkpoint:
    """The finished rows and the sweep's identity, in one atomic JSON file."""

    def __init__(self, path, identity, interval):
        self.path, self.identity = os.fspath(path), identity
        self.interval = float(interval)
        self._last = -math.inf

    def load(self, resume, samples):
        """Finished rows by id (empty without a file); check they match."""
        if not os.path.exists(self.path):
            return {}
        if not resume:
            raise CheckpointError(
                f"checkpoint {self.path!r} already exists; pass resume=True "
                f"to finish that sweep, or use another checkpoint path")
        try:
            with open(self.path, encoding="utf-8") as fh:
                document = json.load(fh)
        except (OSError, ValueError) as exc:
            raise CheckpointError(
                f"cannot read checkpoint {self.path!r}: {exc}") from None
        if document.get("format") != _CHECKPOINT_FORMAT:
            raise CheckpointError(
                f"{self.path!r} is not a sweep checkpoint (format "
                f"{document.get('format')!r}, expected "
                f"{_CHECKPOINT_FORMAT!r})")
        stored = document.get("identity")
        if stored != self.identity:
            diff = sorted(k for k in set(stored or {}) | set(self.identity)
                          if (stored or {}).get(k) != self.identity.get(k))
            raise CheckpointError(
                f"checkpoint {self.path!r} belongs to another sweep: "
                + "; ".join(f"{k} was {(stored or {}).get(k)!r}, now "
                            f"{self.identity.get(k)!r}" for k in diff))
        done = {}
        by_id = {s["sample_id"]: s for s in samples}
        for row in document["rows"]:
            sample = by_id.get(row["sample_id"])
            if sample is None and row["sample_id"] >= len(samples):
                done[row["sample_id"]] = row    # a larger sweep's row: kept
                continue
            if sample is None or any(row.get(k) != v
                                     for k, v in sample.items()):
                raise CheckpointError(
                    f"checkpoint {self.path!r}: the stored sample "
                    f"{row['sample_id']} differs from the one drawn now")
            done[row["sample_id"]] = row
        return done

    def save(self, rows, status, n, force=False):
        now = time.monotonic()
        if not force and now - self._last < self.interval:
            return
        rows = sorted(rows, key=lambda r: r["sample_id"])
        atomic_write_json(self.path, {
            "format": _CHECKPOINT_FORMAT, "identity": self.identity,
            "n": n, "status": status, "rows": rows}, indent=None)
        self._last = time.monotonic()


class _NoCheckpoint:
    def load(self, resume, samples):
        return {}

    def save(self, rows, status, n, force=False):
        pass


# --- optional packages and arguments ---------------------------------------

_PROGRESS_FEATURE = "the progress bar of a sweep (progress=False needs none)"


def _distributed():
    return require("distributed", "montecarlo",
                   "a Monte Carlo sweep on Dask (workers=0 runs without it, "
                   "in this process)")


def _pandas():
    return require("pandas", "montecarlo", "the table of a Monte Carlo sweep")


def require_packages(client: Any = None, workers: Optional[int] = None,
                     progress: bool = True) -> None:
    """Import what a sweep with these settings needs, before it starts.

    Raises
    ------
    sdrectl._optional.MissingDependencyError
        A package of the ``montecarlo`` extra is missing; the message says
        how to install it.
    """
    _pandas()
    if client is not None or workers != 0:
        _distributed()
    if progress:
        require("tqdm", "montecarlo", _PROGRESS_FEATURE)


def _seconds(name, value, *, zero):
    """`value` as seconds: positive (or >= 0 with `zero`), not NaN."""
    ok = (not isinstance(value, bool) and isinstance(value, (int, float,
                                                             np.number))
          and (value >= 0 if zero else value > 0))
    if not ok:
        kind = "a non-negative" if zero else "a positive"
        raise SDREArgumentError(
            f"{name} must be {kind} number of seconds; received {value!r}")
    return float(value)


def _check_client(client):
    if client is None or isinstance(client, str):
        return
    if not isinstance(client, _distributed().Client):
        raise SDREArgumentError(
            f"client must be a distributed.Client, the address of a Dask "
            f"scheduler such as 'tcp://host:8786', or None (a local "
            f"cluster); received {type(client).__name__} {client!r}")


def _check_checkpoint(path):
    if path is None:
        return None
    if not isinstance(path, (str, os.PathLike)):
        raise SDREArgumentError(
            f"checkpoint must be a file path (str or os.PathLike); received "
            f"{type(path).__name__} {path!r}")
    path = os.fspath(path)
    directory = os.path.dirname(os.path.abspath(path))
    if os.path.isdir(path):
        raise SDREArgumentError(
            f"checkpoint {path!r} is a directory; give the path of a JSON "
            f"file")
    if not os.path.isdir(directory):
        raise SDREArgumentError(
            f"checkpoint {path!r}: its directory {directory!r} does not "
            f"exist (create it first)")
    return path


def _check_settings(settings):
    try:
        return json.loads(json.dumps(settings))
    except (TypeError, ValueError) as exc:
        raise SDREArgumentError(
            f"settings must be JSON-ready (dicts, lists, str, numbers, bool, "
            f"None), to be stored in the checkpoint; {exc}") from None


# --- executors -------------------------------------------------------------

class _SingleThreadedBLAS(_WorkerPlugin):
    """Dask worker plugin: single-threaded BLAS in every worker (module)."""

    name = "sdrectl-single-threaded-blas"

    def setup(self, worker):
        os.environ.update(BLAS_ENVIRONMENT)      # for the worker's children
        try:
            from threadpoolctl import threadpool_limits
        except ImportError:
            if not _blas_started_single():
                warnings.warn(
                    f"worker {worker.address}: BLAS may run multi-threaded "
                    f"(OPENBLAS_NUM_THREADS was not 1 when it started, and "
                    f"threadpoolctl is not installed); start the workers "
                    f"with a nanny (the default) or with "
                    f"OPENBLAS_NUM_THREADS=1", RuntimeWarning)
        else:
            self._limits = threadpool_limits(1)


def _blas_started_single():
    return os.environ.get("OPENBLAS_NUM_THREADS") == "1"


def _dask_client(address, timeout):
    Client = _distributed().Client
    try:
        return Client(address, timeout=f"{float(timeout)}s")
    except (OSError, TimeoutError) as exc:
        raise SchedulerUnreachableError(
            f"no Dask scheduler answered at {address!r} within "
            f"{float(timeout):g} s ({_one_line(exc)})") from None
    except ValueError as exc:
        raise SchedulerUnreachableError(
            f"not a Dask scheduler address: {address!r} "
            f"({_one_line(exc)})") from None


@contextmanager
def _executor(client, workers, connect_timeout):
    """Yield a ``distributed.Client``, or None to run in this process."""
    if client is not None and workers is not None:
        raise SDREArgumentError(
            "workers sets the size of the local pool; it cannot be combined "
            "with client= (size an existing cluster with its own workers)")
    if client is None and workers == 0:
        yield None
        return
    if client is not None and not isinstance(client, str):
        _register_blas_plugin(client)
        yield client
        return
    if isinstance(client, str):
        own = _dask_client(client, connect_timeout)
        cluster = None
    else:
        distributed = _distributed()
        Client, LocalCluster = distributed.Client, distributed.LocalCluster
        if workers is None:
            workers = os.cpu_count() or 1
        # dashboard ':0': a free port; None still binds the scheduler's HTTP
        # routes to 8787, which another cluster on the machine may hold.
        cluster = LocalCluster(
            n_workers=int(workers), threads_per_worker=1, processes=True,
            dashboard_address=":0", env=dict(BLAS_ENVIRONMENT),
            silence_logs=logging.ERROR)
        own = Client(cluster)
    try:
        _register_blas_plugin(own)
        yield own
    finally:
        own.close()
        if cluster is not None:
            cluster.close()


def _register_blas_plugin(client):
    client.register_plugin(_SingleThreadedBLAS(),
                           name=_SingleThreadedBLAS.name)


def _check_workers(workers):
    if workers is None:
        return None
    if isinstance(workers, bool) or not isinstance(workers,
                                                   (int, np.integer)) \
            or workers < 0:
        raise SDREArgumentError(
            f"workers must be a non-negative integer (0: in this process); "
            f"received {workers!r}")
    return int(workers)


def _serial_rows(todo, build, reduce):
    for sample in todo:
        yield run_sample(sample, build, reduce)


def _dask_rows(client, todo, build, reduce):
    """Submit every sample; yield rows as they complete (any order)."""
    as_completed = _distributed().as_completed
    from distributed.scheduler import KilledWorker
    token = uuid.uuid4().hex[:12]
    futures = client.map(run_sample, todo, build=build, reduce=reduce,
                         key=[f"sdrectl-mc-{token}-{s['sample_id']}"
                              for s in todo], pure=False)
    sample_of = {f.key: s for f, s in zip(futures, todo)}
    try:
        for future in as_completed(futures):
            if future.status == "finished":
                yield future.result()
            elif future.status == "error":
                exc = future.exception()
                if not isinstance(exc, KilledWorker):
                    raise exc
                yield _failed_row(sample_of[future.key], exc)
            else:
                raise ConnectionError(
                    f"a run came back {future.status!r}")
    finally:
        if client.status == "running":     # not with the scheduler gone
            client.cancel(futures)


class _NoBar:
    def update(self, n):
        pass

    def close(self):
        pass


def _progress_bar(progress, total, initial):
    if not progress:
        return _NoBar()
    tqdm = require("tqdm", "montecarlo", _PROGRESS_FEATURE).tqdm
    return tqdm(total=total, initial=initial, unit="run", desc="runs",
                dynamic_ncols=True)


def _collect(rows, todo, build, reduce, client, store, bar, total):
    """Run `todo`, adding each row to `rows` and to the checkpoint.

    Whatever ends the loop -- the last row, Ctrl-C, a lost scheduler -- the
    rows finished so far are written to the checkpoint before it returns.
    """
    status = "interrupted"
    try:
        stream = (_serial_rows(todo, build, reduce) if client is None
                  else _dask_rows(client, todo, build, reduce))
        for row in stream:
            if row["sample_id"] in rows:
                continue            # a retried run reported twice
            rows[row["sample_id"]] = row
            bar.update(1)
            store.save(rows.values(), "running", total)
        status = "complete"
    except (OSError, TimeoutError) as exc:
        raise SweepError(
            f"lost the Dask scheduler after "
            f"{sum(i < total for i in rows)} of {total} runs "
            f"({_one_line(exc)}); the finished rows are kept in the "
            f"checkpoint: resume to finish") from exc
    finally:
        bar.close()
        store.save(rows.values(), status, total, force=True)


def montecarlo(build: _Build, samples: _Samples, *, reduce: _Reduce,
               n: Optional[int] = None, seed: int = 0,
               client: Union["Client", str, None] = None,
               workers: Optional[int] = None,
               checkpoint: Optional[StrPath] = None, resume: bool = False,
               settings: Optional[Mapping[str, Any]] = None,
               progress: bool = True, checkpoint_interval: float = 5.0,
               connect_timeout: float = 5.0) -> "pd.DataFrame":
    """Run a Monte Carlo sweep: one closed-loop run, and one row, per sample.

    Parameters
    ----------
    build : callable
        ``build(sample) -> Trial`` (or any object with a ``run()`` method
        returning the response that `reduce` takes).  `sample` is a dict
        with ``sample_id``, ``seed`` (a 32-bit seed for the run's own
        randomness, such as its sensor noise: ``sdrectl.sensors.noise(t,
        sensor, sample['seed'])``) and the sampled values.  Must pickle by reference
        (a module-level function or a ``functools.partial`` of one) unless
        ``workers=0``.
    samples : callable or sequence of dict or pandas.DataFrame
        A sampler ``samples(rng) -> dict`` or a table (:func:`draw_samples`).
    reduce : callable
        ``reduce(trial, response) -> dict`` of scalar outputs.
    n : int, optional
        Number of samples (required with a sampler).
    seed : int, optional
        Seed of the sweep; sample ``i`` is drawn from
        :func:`sample_rng` ``(seed, i)``.  Default 0.
    client : distributed.Client or str, optional
        An existing Dask cluster, or its scheduler's address
        (``'tcp://host:8786'``).  Default: a local cluster.
    workers : int, optional
        Worker processes of the local cluster (default one per core);
        ``0`` runs the samples in this process.  Only without `client`.
    checkpoint : str or path, optional
        JSON file of the finished rows (written atomically), in an existing
        directory.
    resume : bool, optional
        Finish the sweep in `checkpoint`: rows already there are kept, not
        rerun.  The checkpoint must come from the same sweep (same `seed`,
        `settings` and samples); a larger `n` extends it, a smaller one
        returns its first `n` rows (the checkpoint keeps them all).
    settings : dict, optional
        JSON-ready description (dicts, lists, str, numbers, bool, None) of
        `build` and `reduce` (case, horizon, controller, ...): stored in
        the checkpoint, and checked on resume.
    progress : bool, optional
        Show a progress bar with count and ETA (tqdm).  Default True.
    checkpoint_interval : float, optional
        Seconds between checkpoint writes, ``>= 0``; 0 writes after every
        row.  Default 5.
    connect_timeout : float, optional
        Seconds to wait for a scheduler given by address, ``> 0``.
        Default 5.

    Returns
    -------
    pandas.DataFrame
        One row per sample, sorted by ``sample_id``: ``sample_id``,
        ``seed``, the sample's values, the outputs of `reduce` (NaN in
        failed rows), ``ok``, ``failure_type``, ``failure_message``,
        ``wall_time`` and ``cpu_time`` (s) and ``worker`` (the Dask
        worker's address, or ``host:pid``).

    Raises
    ------
    sdrectl.SDREArgumentError
        A bad argument (checked before anything runs), named in the message.
    sdrectl._optional.MissingDependencyError
        A package of the ``montecarlo`` extra is missing
        (:func:`require_packages`); the message gives the command that
        installs it.
    SchedulerUnreachableError
        No scheduler at `client` within `connect_timeout`.
    CheckpointError
        `checkpoint` exists without `resume`, or belongs to another sweep.
    SweepError
        The scheduler was lost during the sweep (the finished rows are in
        the checkpoint).
    KeyboardInterrupt
        After writing the finished rows to the checkpoint.

    Examples
    --------
    See the module docstring.
    """
    workers = _check_workers(workers)
    checkpoint = _check_checkpoint(checkpoint)
    checkpoint_interval = _seconds("checkpoint_interval",
                                   checkpoint_interval, zero=True)
    connect_timeout = _seconds("connect_timeout", connect_timeout,
                               zero=False)
    settings = _check_settings(settings)
    require_packages(client, workers, progress)
    _check_client(client)
    drawn = draw_samples(samples, n, seed)
    sample_keys = list(drawn[0])
    # Sample i depends on (seed, i) only, so n is not part of the identity:
    # resuming with a larger n extends a sweep, with a smaller one reads
    # the first n rows of it.
    identity = {"seed": int(seed), "settings": settings}
    store = (_NoCheckpoint() if checkpoint is None
             else _Checkpoint(checkpoint, identity, checkpoint_interval))
    done = store.load(resume, drawn)
    todo = [s for s in drawn if s["sample_id"] not in done]
    rows = dict(done)
    if todo:
        with _executor(client, workers, connect_timeout) as dask_client:
            _collect(rows, todo, build, reduce, dask_client, store,
                     _progress_bar(progress, len(drawn),
                                   len(drawn) - len(todo)),
                     len(drawn))
    else:
        store.save(rows.values(), "complete", len(drawn), force=True)
    return _table([r for r in rows.values() if r["sample_id"] < len(drawn)],
                  sample_keys)


# --- a small example: the inverted pendulum ------------------------------

def pendulum_sampler(rng: np.random.Generator) -> dict[str, float]:
    """Sample of the pendulum example: input-gain error and initial angle."""
    return {"gain": float(rng.uniform(0.5, 1.5)),
            "theta0": float(rng.uniform(-1.0, 1.0))}


def _pendulum(gain, name):
    from .system import sdresys
    # theta'' = sin(theta) - 0.1 theta' + gain u, sin(theta) = sinc theta
    return sdresys(
        lambda x, p: [[0.0, 1.0], [np.sinc(x[0] / np.pi), -0.1]],
        lambda x, p: [[0.0], [gain]], states=["theta", "omega"],
        inputs=["tau"], name=name)


def pendulum_trial(sample: Mapping[str, Any], t_final: float = 2.0,
                   dt: float = 0.01) -> Trial:
    """Closed loop of the pendulum example: SDRE regulator, model-gain error.

    The plant's input gain is 1; the controller's model has
    ``sample['gain']`` (0 makes it unstabilizable: the run raises).  Starts
    at rest at ``sample['theta0']`` rad from upright.
    """
    from .controllers import sdre_regulator
    from .discretize import discretize
    from .interconnect import interconnect
    plant = discretize(_pendulum(1.0, "plant"), dt)
    ctrl = sdre_regulator(_pendulum(float(sample["gain"]), "model"),
                          np.diag([10.0, 1.0]), [[1.0]], dt=dt,
                          on_failure="raise", diagnostics=False,
                          name="ctrl")
    system = interconnect([plant, ctrl], outputs=["theta", "tau"])
    timepts = np.arange(int(round(t_final / dt)) + 1) * dt
    return Trial(system, timepts, X0=[float(sample["theta0"]), 0.0],
                 context=ctrl)


def pendulum_outputs(trial: Trial, response: ct.TimeResponseData
                     ) -> dict[str, float]:
    """Outputs of the pendulum example: final angle, peak torque, solves."""
    theta, tau = np.asarray(response.outputs)
    return {"final_abs_theta": float(abs(theta[-1])),
            "peak_torque": float(np.max(np.abs(tau))),
            "nsolves": int(trial.context.nsolves)}
