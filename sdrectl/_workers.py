"""Worker processes that never outlive the run that started them.

:func:`run_tasks` runs ``function(task)`` for a list of tasks in spawned
worker processes and returns the results in task order.  It is a small pool
written for one property: whatever happens to the parent, no worker
survives it and none blocks on a pipe.

* Each worker has its own pipe and gets one task at a time, so there is no
  shared queue lock that a killed process could leave held (the hang of a
  ``ProcessPoolExecutor`` shut down after a signal).
* On any exception in the parent (``KeyboardInterrupt``, the CLI's
  ``SIGTERM`` handler, a failed task), ``finally`` terminates every worker
  (SIGTERM, then SIGKILL after a bounded wait) and joins it.
* If the parent dies without running ``finally`` (``SIGKILL``), the kernel
  kills the workers (Linux ``PR_SET_PDEATHSIG``); elsewhere a watch thread
  in each worker exits when its parent is gone.
* Workers never see ``SIGINT``: it is blocked while they are started (and
  ignored in them), so a Ctrl-C at a terminal, which reaches the whole
  process group, is handled once, by the parent.
* An exception in a task is sent back and re-raised in the parent with the
  worker's traceback as a note; if it cannot be pickled, a ``RuntimeError``
  with its type and message takes its place.

Warnings in the workers (and in the parent, through
:func:`log_warnings`) go through the ``logging`` module as one line each,
without the source line that :func:`warnings.showwarning` prints.

BLAS threads
------------
The per-step work is on 12×12 matrices, for which a threaded OpenBLAS is
several times *slower* than one thread (thread start-up dominates).  Workers
are therefore started with ``OPENBLAS_NUM_THREADS=1`` (and the OpenMP/MKL
equivalents) unless the user has set them.
"""

import importlib
import logging
import multiprocessing
import os
import pickle
import signal
import sys
import threading
import time
import traceback
import warnings
from contextlib import contextmanager
from multiprocessing.connection import wait as _wait_for
from typing import (Callable, Iterable, Iterator, Optional, Sequence, TypeVar,
                    cast)

_Task = TypeVar("_Task")
_Result = TypeVar("_Result")

__all__ = ["run_tasks", "start_workers", "WorkerPool", "WorkerError",
           "log_warnings", "log_to_stderr", "BLAS_THREAD_VARIABLES"]

BLAS_THREAD_VARIABLES = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS",
                         "MKL_NUM_THREADS")

_STOP_TIMEOUT = 3.0
"""Seconds a worker gets to exit after SIGTERM before SIGKILL."""

logger = logging.getLogger("sdrectl")


class WorkerError(RuntimeError):
    """A worker process died (was killed, crashed) before returning a result."""


def _one_line_warning(message, category, filename, lineno, file=None,
                      line=None):
    logger.warning("%s: %s", category.__name__, message)


class _Formatter(logging.Formatter):
    """Information as is; ``sdrectl: warning: ...`` from warnings up."""

    def format(self, record):
        text = super().format(record)
        if record.levelno >= logging.WARNING:
            text = f"sdrectl: {record.levelname.lower()}: {text}"
        return text


class _StderrHandler(logging.StreamHandler):
    """Writes to whatever ``sys.stderr`` is at the time of each record."""

    def __init__(self):
        super().__init__(sys.stderr)

    @property
    def stream(self):
        return sys.stderr

    @stream.setter
    def stream(self, value):
        pass


def log_to_stderr() -> None:
    """Give the ``sdrectl`` logger a stderr handler, unless logging is set up.

    Does nothing if the ``sdrectl`` logger or the root logger already has a
    handler (the application's configuration wins).
    """
    if logger.handlers or logging.getLogger().handlers:
        return
    handler = _StderrHandler()
    handler.setFormatter(_Formatter("%(message)s"))
    logger.addHandler(handler)
    logger.propagate = False
    if logger.level == logging.NOTSET:
        logger.setLevel(logging.INFO)


def log_warnings() -> None:
    """Send :mod:`warnings` to the ``sdrectl`` logger, one line per warning.

    Replaces :func:`warnings.showwarning` (so no source line is printed) and
    calls :func:`log_to_stderr`.  For programs (the CLI, the workers), not
    for a library call.
    """
    warnings.showwarning = _one_line_warning
    log_to_stderr()


def _limit_blas_threads():
    for name in BLAS_THREAD_VARIABLES:
        os.environ.setdefault(name, "1")


def _die_with_parent(parent_pid):
    """Make the kernel (or a watch thread) end this process with its parent."""
    try:
        import ctypes
        libc = ctypes.CDLL(None, use_errno=True)
        PR_SET_PDEATHSIG = 1
        armed = libc.prctl(PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0) == 0
    except (OSError, AttributeError):
        armed = False
    if os.getppid() != parent_pid:      # the parent died before we armed it
        os._exit(1)
    if armed:
        return

    def watch():
        while os.getppid() == parent_pid:
            time.sleep(0.5)
        os._exit(1)

    threading.Thread(target=watch, daemon=True, name="parent-watch").start()


def _picklable(exc):
    try:
        pickle.loads(pickle.dumps(exc))
        return exc
    except Exception:
        return RuntimeError(f"{type(exc).__name__}: {exc}")


def _worker_main(conn, preload, parent_pid):
    """Worker loop: import the `preload` modules, then receive
    ``(function, task)`` and send ``('ok', result)`` or ``('error', exc, tb)``."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if hasattr(signal, "pthread_sigmask"):
        signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})
    _die_with_parent(parent_pid)
    log_warnings()
    failed = None
    try:
        for name in preload:
            importlib.import_module(name)
    except Exception as exc:            # reported with the first task
        failed = ("error", _picklable(exc), traceback.format_exc())
    try:
        while True:
            message = conn.recv()
            if message is None:
                return
            if failed is not None:
                conn.send(failed)
                continue
            function, task = message
            try:
                reply = ("ok", function(task))
            except Exception as exc:
                reply = ("error", _picklable(exc), traceback.format_exc())
            conn.send(reply)
    except (EOFError, BrokenPipeError):   # the parent is gone
        os._exit(1)


@contextmanager
def _sigint_blocked():
    """Block SIGINT while workers start, so that they inherit it blocked.

    A SIGINT that arrives meanwhile stays pending and is delivered to the
    parent when the block is lifted; none is lost.
    """
    if (not hasattr(signal, "pthread_sigmask")
            or threading.current_thread() is not threading.main_thread()):
        yield
        return
    old = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


class _Worker:
    def __init__(self, context, preload):
        self.conn, child = context.Pipe()
        self.process = context.Process(
            target=_worker_main, args=(child, tuple(preload), os.getpid()),
            daemon=True, name="sdrectl-worker")
        self.process.start()
        child.close()
        self.index: Optional[int] = None    # the task it is running

    def stop(self, graceful):
        if graceful and self.process.is_alive() and self.index is None:
            try:
                self.conn.send(None)
            except OSError:
                pass
            self.process.join(_STOP_TIMEOUT)
        if self.process.is_alive():
            self.process.terminate()
            self.process.join(_STOP_TIMEOUT)
        if self.process.is_alive():
            self.process.kill()
            self.process.join(_STOP_TIMEOUT)
        self.conn.close()


def _start(count, preload):
    """`count` workers (SIGINT blocked while they start); on any failure,
    the ones already started are stopped."""
    _limit_blas_threads()
    context = multiprocessing.get_context("spawn")
    workers = []
    try:
        with _sigint_blocked():
            for _ in range(count):
                workers.append(_Worker(context, preload))
    except BaseException:
        for worker in workers:
            worker.stop(False)
        raise
    return workers


class WorkerPool:
    """Worker processes started ahead of their tasks, by :func:`start_workers`.

    Pass it to :func:`run_tasks` as `workers`.  If a run on it fails (or is
    interrupted), its workers are stopped and the pool cannot be used again.
    """

    def __init__(self, workers: list["_Worker"]) -> None:
        self._workers = workers
        self.stopped = False

    def __len__(self):
        return len(self._workers)

    def _stop(self, graceful):
        for worker in self._workers:
            worker.stop(graceful)
        self.stopped = True


@contextmanager
def start_workers(jobs: int, preload: Sequence[str] = ()
                  ) -> Iterator[WorkerPool]:
    """Start `jobs` worker processes now, for :func:`run_tasks` calls to come.

    So that their start-up (a Python process and the import of `preload`,
    say the module of the task functions, which imports python-control)
    overlaps whatever this process does before it has tasks for them.  The
    workers are stopped when the ``with`` block ends, however it ends.

    Parameters
    ----------
    jobs : int
        Worker processes to start (at least 1).
    preload : sequence of str, optional
        Modules each worker imports as soon as it starts.

    Yields
    ------
    WorkerPool

    Examples
    --------
    >>> from sdrectl._workers import run_tasks, start_workers
    >>> with start_workers(2) as pool:
    ...     run_tasks(abs, [-1, 2, -3], 2, workers=pool)
    [1, 2, 3]
    """
    pool = WorkerPool(_start(max(1, int(jobs)), preload))
    graceful = False
    try:
        yield pool
        graceful = True
    finally:
        if not pool.stopped:
            pool._stop(graceful)


def _raise_remote(exc, remote_traceback, label):
    add_note = getattr(exc, "add_note", None)      # Python >= 3.11
    if add_note is not None:
        add_note(f"in the worker running {label}:\n{remote_traceback}")
    raise exc


def run_tasks(function: Callable[[_Task], _Result], tasks: Iterable[_Task],
              jobs: int = 1,
              on_result: Optional[Callable[[int, _Result], object]] = None,
              label: Callable[[_Task], object] = str,
              prepare: Optional[Callable[[], object]] = None,
              workers: Optional[WorkerPool] = None) -> list[_Result]:
    """``[function(t) for t in tasks]``, in up to `jobs` worker processes.

    Parameters
    ----------
    function : callable
        A module-level function (it is pickled by reference).
    tasks : sequence
        Picklable arguments, one call each.
    jobs : int, optional
        Worker processes; with 1 (or a single task) everything runs in this
        process.
    on_result : callable, optional
        ``on_result(index, result)``, called in this process as each task
        finishes (in completion order).
    label : callable, optional
        ``label(task)`` names a task in error messages.
    prepare : callable, optional
        Called in this process once the workers are started and before any
        task is sent, so that its work overlaps the workers' start-up (for
        one, compiling what the workers will load from a cache); called
        first when everything runs in this process.
    workers : WorkerPool, optional
        Use (up to `jobs` of) these workers, started earlier by
        :func:`start_workers`, instead of starting new ones.  They are left
        running if all tasks succeed, and stopped otherwise.

    Returns
    -------
    list
        Results in task order.

    Raises
    ------
    Exception
        The first exception raised by a task (the other workers are then
        stopped), or :class:`WorkerError` if a worker process died.

    Examples
    --------
    >>> from sdrectl._workers import run_tasks
    >>> run_tasks(abs, [-1, 2, -3])
    [1, 2, 3]
    """
    tasks = list(tasks)
    jobs = max(1, int(jobs))
    if jobs == 1 or len(tasks) <= 1:
        if prepare is not None:
            prepare()
        results = []
        for i, task in enumerate(tasks):
            results.append(function(task))
            if on_result is not None:
                on_result(i, results[-1])
        return results
    pool = workers
    if pool is not None and pool.stopped:
        raise RuntimeError("the worker pool was stopped by an earlier "
                           "failure")
    count = min(jobs, len(tasks))
    started: list[_Worker] = []
    # every slot is filled before the return
    results = cast("list[_Result]", [None] * len(tasks))
    graceful = False
    try:
        if pool is None:
            started = _start(count, (function.__module__,))
        else:
            started = pool._workers[:count]
        if prepare is not None:
            prepare()
        queue = iter(range(len(tasks)))
        done = 0
        for worker in started:
            worker.index = next(queue, None)
            if worker.index is not None:
                worker.conn.send((function, tasks[worker.index]))
        while done < len(tasks):
            busy = [w for w in started if w.index is not None]
            ready = _wait_for([w.conn for w in busy]
                              + [w.process.sentinel for w in busy])
            for worker in busy:
                index = worker.index
                if index is None or (worker.conn not in ready and
                                     worker.process.sentinel not in ready):
                    continue
                try:
                    message = worker.conn.recv()
                except (EOFError, OSError):
                    worker.process.join(_STOP_TIMEOUT)
                    raise WorkerError(
                        f"a worker process died (exit code "
                        f"{worker.process.exitcode}) while running "
                        f"{label(tasks[index])}") from None
                worker.index = None
                if message[0] == "error":
                    _raise_remote(message[1], message[2], label(tasks[index]))
                results[index] = message[1]
                done += 1
                if on_result is not None:
                    on_result(index, message[1])
                worker.index = next(queue, None)
                if worker.index is not None:
                    worker.conn.send((function, tasks[worker.index]))
        graceful = True
        return results
    finally:
        if pool is None:
            for worker in started:
                worker.stop(graceful)
        elif not graceful:
            pool._stop(False)
