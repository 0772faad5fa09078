"""``sdrectl reproduce`` under SIGINT, SIGTERM and SIGKILL: no process survives.

Each test starts the CLI in a subprocess whose environment carries a unique
tag (inherited by every worker it spawns), sends a signal at a chosen moment
and then looks through ``/proc`` for any process that still carries the tag.
The waits are generous (a loaded 2-core machine) but bounded.
"""

import json
import os
import re
import signal
import subprocess
import sys
import threading
import time
import uuid

import pytest

pytestmark = pytest.mark.skipif(not os.path.isdir("/proc/self"),
                                reason="needs /proc to find processes")

_EXIT_WAIT = 30.0
"""Seconds the parent may take to exit after the signal."""

_START_WAIT = 120.0
"""Seconds to wait for the moment at which the signal is sent."""


def _tagged(tag):
    """Pids of live processes whose environment holds `tag`."""
    needle = f"SDRECTL_TEST_TAG={tag}".encode()
    pids = []
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            with open(f"/proc/{entry}/environ", "rb") as fh:
                env = fh.read()
            with open(f"/proc/{entry}/stat", "rb") as fh:
                state = fh.read().rsplit(b")", 1)[1].split()[0]
        except OSError:
            continue
        if needle in env.split(b"\0") and state != b"Z":
            pids.append(int(entry))
    return pids


class _Run:
    """The CLI in a subprocess, its stderr read line by line in a thread."""

    def __init__(self, argv, cwd):
        self.tag = uuid.uuid4().hex
        env = dict(os.environ, SDRECTL_TEST_TAG=self.tag,
                   PYTHONPATH=os.pathsep.join(
                       [os.path.dirname(os.path.dirname(__file__))]
                       + os.environ.get("PYTHONPATH", "").split(os.pathsep)))
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "sdrectl.cli"] + argv, cwd=cwd, env=env,
            stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE, text=True)
        self.lines = []
        self.reader = threading.Thread(target=self._read, daemon=True)
        self.reader.start()

    def _read(self):
        for line in self.proc.stderr:
            self.lines.append(line)

    def wait_for(self, pattern):
        deadline = time.monotonic() + _START_WAIT
        while time.monotonic() < deadline:
            if any(re.search(pattern, line) for line in self.lines):
                return
            if self.proc.poll() is not None:
                break
            time.sleep(0.05)
        pytest.fail(f"never saw {pattern!r}; stderr: {''.join(self.lines)}")

    def finish(self, signum):
        self.proc.send_signal(signum)
        try:
            status = self.proc.wait(_EXIT_WAIT)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            pytest.fail(f"the parent did not exit within {_EXIT_WAIT} s of "
                        f"{signal.Signals(signum).name}")
        # stderr reaches EOF only when no process holds it any more
        self.reader.join(_EXIT_WAIT)
        assert not self.reader.is_alive(), "a process still holds stderr"
        deadline = time.monotonic() + 10.0
        while _tagged(self.tag) and time.monotonic() < deadline:
            time.sleep(0.1)
        assert _tagged(self.tag) == [], "processes of the run survived"
        return status


def _leftovers(out):
    """Files in `out` other than the lock file."""
    if not out.exists():
        return []
    return sorted(n for n in os.listdir(out) if n != ".sdrectl.lock")


def _assert_consistent(out):
    """No temporary file, and either no metrics.json or a complete run.

    A signal can arrive while the run moves its files in (then there is no
    metrics.json yet) or after it has committed (then the run is complete).
    """
    names = _leftovers(out)
    assert [n for n in names if n.startswith(".")] == []
    if "metrics.json" in names:
        with open(out / "metrics.json") as fh:
            written = json.load(fh)["files"]["written"]
        assert sorted(written) == names


@pytest.mark.parametrize("signum, status", [(signal.SIGINT, 130),
                                            (signal.SIGTERM, 143)])
def test_signal_during_start_up(signum, status, tmp_path):
    run = _Run(["reproduce", "--t-final", "0.1", "--out", "out"], tmp_path)
    time.sleep(0.3)                 # the parent is importing python-control
    code = run.finish(signum)
    # -signum: the handler may not be installed yet
    assert code in (status, -signum), "".join(run.lines)
    _assert_consistent(tmp_path / "out")


@pytest.mark.slow
@pytest.mark.parametrize("signum, status", [(signal.SIGINT, 130),
                                            (signal.SIGTERM, 143),
                                            (signal.SIGKILL, -9)])
def test_signal_mid_simulation_ends_every_worker(signum, status, tmp_path):
    run = _Run(["reproduce", "--case", "all", "--t-final", "2", "--jobs", "2",
                "--out", "out"], tmp_path)
    run.wait_for(r"^\[(nominal|model-error)[a-z ]*\]\s+\d+%")
    assert len(_tagged(run.tag)) >= 3       # the parent and two workers
    assert run.finish(signum) == status, "".join(run.lines)
    if signum != signal.SIGKILL:
        name = signal.Signals(signum).name
        assert run.lines[-1] == (f"sdrectl: interrupted by {name}: the run "
                                 "was stopped, its workers ended and its "
                                 "unfinished files discarded\n")
    assert _leftovers(tmp_path / "out") == []


@pytest.mark.parametrize("signum, status", [(signal.SIGINT, 130),
                                            (signal.SIGTERM, 143)])
def test_signal_while_writing_leaves_no_partial_result(signum, status,
                                                       tmp_path):
    run = _Run(["reproduce", "--case", "nominal", "--t-final", "0.05",
                "--jobs", "1", "--out", "out"], tmp_path)
    run.wait_for(r"^writing the results into")
    code = run.finish(signum)
    # 0: the run finished before the signal
    assert code in (0, status), "".join(run.lines)
    _assert_consistent(tmp_path / "out")
    if code == 0:
        assert "metrics.json" in _leftovers(tmp_path / "out")


def test_sigterm_ends_a_study_and_its_workers(tmp_path):
    run = _Run(["study", "--t-final", "0.05", "--jobs", "2", "--out", "s"],
                tmp_path)
    run.wait_for(r"^\[study\] 1 of 92 done \(0 failed\)")
    assert run.finish(signal.SIGTERM) == 143, "".join(run.lines)
    assert _leftovers(tmp_path / "s") == []


@pytest.mark.parametrize("signum, status", [(signal.SIGINT, 130),
                                            (signal.SIGTERM, 143)])
def test_a_signal_whose_exception_was_swallowed_still_sets_the_status(
        signum, status, monkeypatch, capsys):
    """A signal that lands in a finalizer raises where Python only prints
    "Exception ignored"; the handler has already ignored further signals,
    so the command runs on: it must still end with the signal's status."""
    from sdrectl import cli

    class SignalledInFinalizer:
        def __del__(self):
            os.kill(os.getpid(), signum)

    def command(args):
        SignalledInFinalizer()          # collected at once: __del__ runs
        return 0

    monkeypatch.setattr(cli, "_cmd_precompile", command)
    before = signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)
    assert cli.main(["precompile"]) == status
    err = capsys.readouterr().err
    assert (f"interrupted by {signal.Signals(signum).name} at a point where "
            "it could not stop the command, which finished") in err
    assert (signal.getsignal(signal.SIGINT),
            signal.getsignal(signal.SIGTERM)) == before
    monkeypatch.setattr(cli, "_cmd_precompile", lambda args: 0)
    assert cli.main(["precompile"]) == 0        # the next call starts clean


def _signals():
    return signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)


@pytest.mark.parametrize("signum, status", [(signal.SIGINT, 130),
                                            (signal.SIGTERM, 143)])
def test_an_error_after_a_swallowed_signal_is_reported_as_the_signal(
        signum, status, monkeypatch, capsys):
    """The code a swallowed signal interrupted (a finalizer) is left half
    done, and the command fails later because of it: that failure is the
    interruption's, not a bug to print a traceback for."""
    from sdrectl import cli

    class SignalledInFinalizer:
        def __del__(self):
            os.kill(os.getpid(), signum)

    def command(args):
        SignalledInFinalizer()
        raise RuntimeError("state left half updated")

    monkeypatch.setattr(cli, "_cmd_precompile", command)
    before = _signals()
    assert cli.main(["precompile"]) == status
    err = capsys.readouterr().err
    assert (f"sdrectl: interrupted by {signal.Signals(signum).name}: the run "
            "was stopped, its workers ended and its unfinished files "
            "discarded (it surfaced as RuntimeError: state left half "
            "updated)") in err
    assert _signals() == before


def test_a_signal_while_an_error_is_reported_sets_the_status(monkeypatch,
                                                            capsys):
    from sdrectl import cli

    def command(args):
        raise OSError(28, "No space left on device")

    def message(exc, args):
        os.kill(os.getpid(), signal.SIGTERM)
        return 2, "never printed"

    monkeypatch.setattr(cli, "_cmd_precompile", command)
    monkeypatch.setattr(cli, "_error_message", message)
    before = _signals()
    assert cli.main(["precompile"]) == 143
    err = capsys.readouterr().err
    assert "never printed" not in err
    assert "sdrectl: interrupted by SIGTERM: the run was stopped" in err
    assert _signals() == before


def test_a_signal_after_the_command_finished_still_sets_the_status(
        monkeypatch, capsys):
    """A signal that lands while main restores the caller's handlers is
    recorded, not raised out of main (which would exit with status 1)."""
    from sdrectl import cli
    restore = cli._restore_signal_handlers

    def signalled_then_restore(previous):
        os.kill(os.getpid(), signal.SIGTERM)
        restore(previous)

    monkeypatch.setattr(cli, "_cmd_precompile", lambda args: 0)
    monkeypatch.setattr(cli, "_restore_signal_handlers",
                        signalled_then_restore)
    before = _signals()
    assert cli.main(["precompile"]) == 143
    assert ("interrupted by SIGTERM at a point where it could not stop the "
            "command, which finished") in capsys.readouterr().err
    assert _signals() == before
    monkeypatch.setattr(cli, "_restore_signal_handlers", restore)
    assert cli.main(["precompile"]) == 0
