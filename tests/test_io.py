"""Atomic output files (sdrectl._io)."""

import os
import subprocess
import sys

import matplotlib.pyplot as plt
import pytest

from sdrectl._io import (DirectoryBusyError, atomic_path, atomic_savefig,
                         atomic_write_json, atomic_write_text,
                         locked_directory, staged_outputs)


def test_text_and_json_are_written_whole(tmp_path):
    atomic_write_text(tmp_path / "a.md", "hello\n")
    atomic_write_json(tmp_path / "b.json", {"x": [1, 2]})
    assert (tmp_path / "a.md").read_text() == "hello\n"
    assert (tmp_path / "b.json").read_text() == '{\n  "x": [\n    1,\n    2\n  ]\n}\n'
    assert sorted(os.listdir(tmp_path)) == ["a.md", "b.json"]


def test_a_failed_write_leaves_the_old_file_and_no_temporary(tmp_path):
    target = tmp_path / "metrics.json"
    target.write_text("old")
    with pytest.raises(RuntimeError, match="disk full"):
        with atomic_path(target) as tmp:
            with open(tmp, "w") as fh:
                fh.write("half a fi")
            raise RuntimeError("disk full")
    assert target.read_text() == "old"
    assert os.listdir(tmp_path) == ["metrics.json"]


def test_unserialisable_json_never_touches_the_disk(tmp_path):
    with pytest.raises(TypeError, match="not JSON serializable"):
        atomic_write_json(tmp_path / "m.json", {"bad": object()})
    assert os.listdir(tmp_path) == []


def test_figures_keep_their_format(tmp_path):
    fig, ax = plt.subplots()
    ax.plot([0, 1], [0, 1])
    atomic_savefig(fig, tmp_path / "f.png", dpi=50)
    plt.close(fig)
    assert (tmp_path / "f.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert os.listdir(tmp_path) == ["f.png"]


def test_written_files_have_the_usual_permissions(tmp_path):
    old = os.umask(0o022)
    try:
        atomic_write_text(tmp_path / "r.md", "x")
    finally:
        os.umask(old)
    assert (tmp_path / "r.md").stat().st_mode & 0o777 == 0o644


_HOLD_LOCK = """
import sys, time
from sdrectl._io import locked_directory
with locked_directory(sys.argv[1]):
    print('locked', flush=True)
    time.sleep(60)
"""


def test_a_second_process_cannot_lock_a_locked_directory(tmp_path):
    holder = subprocess.Popen([sys.executable, "-c", _HOLD_LOCK,
                               str(tmp_path)], stdout=subprocess.PIPE,
                              text=True)
    try:
        assert holder.stdout.readline().strip() == "locked"
        with pytest.raises(DirectoryBusyError,
                           match=rf"another sdrectl run \(pid {holder.pid}\) "
                                 "is writing to"):
            with locked_directory(tmp_path):
                pass
    finally:
        holder.kill()
        holder.wait()
    with locked_directory(tmp_path):        # released when the holder died
        pass


def _stage_and_fail(out, fail_at):
    with staged_outputs(out, "record.json",
                        lambda n: n.endswith(".txt")) as stage:
        atomic_write_text(os.path.join(stage, "new.txt"), "new")
        if fail_at == "before-record":
            raise OSError(28, "No space left on device")
        atomic_write_text(os.path.join(stage, "record.json"), "{}")


def test_a_failed_stage_leaves_the_previous_run_untouched(tmp_path):
    (tmp_path / "old.txt").write_text("old")
    (tmp_path / "record.json").write_text('{"old": 1}')
    with pytest.raises(OSError, match="No space left"):
        _stage_and_fail(tmp_path, "before-record")
    assert sorted(os.listdir(tmp_path)) == ["old.txt", "record.json"]
    _stage_and_fail(tmp_path, None)
    assert sorted(os.listdir(tmp_path)) == ["new.txt", "record.json"]
    assert (tmp_path / "record.json").read_text() == "{}"


def test_a_stage_without_its_record_commits_nothing(tmp_path):
    with pytest.raises(FileNotFoundError, match="wrote no 'record.json'"):
        with staged_outputs(tmp_path, "record.json") as stage:
            atomic_write_text(os.path.join(stage, "a.txt"), "x")
    assert os.listdir(tmp_path) == []


def test_leftover_stages_of_a_killed_run_are_removed(tmp_path):
    (tmp_path / ".sdrectl-staging-dead").mkdir()
    (tmp_path / ".sdrectl-staging-dead" / "half.png").write_bytes(b"\x89P")
    with staged_outputs(tmp_path, "r.json") as stage:
        atomic_write_text(os.path.join(stage, "r.json"), "{}")
    assert os.listdir(tmp_path) == ["r.json"]


def test_the_lock_file_goes_with_the_lock(tmp_path):
    from sdrectl._io import LOCK_FILE, locked_directory
    with locked_directory(tmp_path):
        assert os.listdir(tmp_path) == [LOCK_FILE]
    assert os.listdir(tmp_path) == []
    with pytest.raises(RuntimeError):
        with locked_directory(tmp_path):
            raise RuntimeError("a failed run")
    assert os.listdir(tmp_path) == []


def test_a_lock_on_a_removed_lock_file_is_taken_again(tmp_path, monkeypatch):
    # The holder removes the file as it lets go; a process that opened the
    # file just before must not lock the removed file (a third process
    # would then lock a new one beside it): it opens the path again.
    from sdrectl import _io
    opened = []
    real_open = os.open

    def racing_open(path, *args):
        fd = real_open(path, *args)
        if not opened:                  # the holder lets go right now
            os.unlink(path)
        opened.append(fd)
        return fd
    monkeypatch.setattr(_io.os, "open", racing_open)
    with _io.locked_directory(tmp_path):
        lock = os.path.join(tmp_path, _io.LOCK_FILE)
        assert len(opened) == 2 and os.path.samestat(os.fstat(opened[1]),
                                                     os.stat(lock))
