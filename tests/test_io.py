"""Atomic output files (sdrectl._io)."""

import os

import matplotlib.pyplot as plt
import pytest

from sdrectl._io import (atomic_path, atomic_savefig, atomic_write_json,
                         atomic_write_text)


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
