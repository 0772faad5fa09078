"""Tests of the ``sdrectl`` command line (sdrectl.cli)."""

import json
import os
import subprocess
import sys

import pytest

from sdrectl.cli import main


@pytest.mark.parametrize("argv", [["--help"], ["reproduce", "--help"],
                                  ["diagnose", "--help"], ["study", "--help"]])
def test_help(argv, capsys):
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 0
    out = capsys.readouterr().out
    assert "usage: sdrectl" in out
    if len(argv) == 2:
        assert "--case" in out or "--out" in out


@pytest.mark.parametrize("argv, message", [
    ([], "required: COMMAND"),
    (["bogus"], "invalid choice: 'bogus'"),
    (["reproduce", "--case", "bogus"], "argument --case: invalid choice: 'bogus'"),
    (["reproduce", "--method", "euler"], "argument --method: invalid choice: 'euler'"),
    (["reproduce", "--reading", "joint-furlongs"], "argument --reading: invalid choice"),
    (["reproduce", "--t-final", "-1"], "argument --t-final: expected a positive number, got '-1'"),
    (["reproduce", "--t-final", "ten"], "argument --t-final: expected a positive number, got 'ten'"),
    (["reproduce", "--dt", "0"], "argument --dt: expected a positive number"),
    (["reproduce", "--substeps", "0"], "argument --substeps: expected a positive integer, got '0'"),
    (["reproduce", "--jobs", "two"], "argument --jobs: expected a positive integer"),
    (["reproduce", "--frobnicate"], "unrecognized arguments: --frobnicate"),
    (["diagnose", "--case", "bogus"], "argument --case: invalid choice: 'bogus'"),
    (["diagnose", "--every", "0"], "argument --every: expected a positive number"),
])
def test_bad_arguments_exit_2_with_a_message(argv, message, capsys):
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert message in err
    assert "usage: sdrectl" in err


def test_horizon_not_a_multiple_of_dt(capsys, tmp_path):
    status = main(["reproduce", "--t-final", "0.015", "--out", str(tmp_path)])
    assert status == 2
    assert "must be a multiple of --dt" in capsys.readouterr().err


def test_out_is_a_file(tmp_path, capsys):
    target = tmp_path / "file"
    target.write_text("x")
    assert main(["reproduce", "--out", str(target), "--t-final", "0.01"]) == 2
    assert "exists and is not a directory" in capsys.readouterr().err


def test_out_cannot_be_created(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    status = main(["reproduce", "--out", str(blocker / "sub"),
                   "--t-final", "0.01"])
    assert status == 2
    err = capsys.readouterr().err
    assert err.startswith("sdrectl: error: cannot create output directory")


@pytest.mark.skipif(hasattr(os, "geteuid") and os.geteuid() == 0,
                    reason="root can write to read-only directories")
def test_out_not_writable(tmp_path, capsys):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    try:
        assert main(["reproduce", "--out", str(ro), "--t-final", "0.01"]) == 2
        assert "not writable" in capsys.readouterr().err
    finally:
        ro.chmod(0o700)


def test_study_doc_in_unwritable_place(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    status = main(["study", "--out", str(tmp_path / "s"),
                   "--doc", str(blocker / "sub" / "doc.md")])
    assert status == 2
    assert "cannot create output directory" in capsys.readouterr().err


def test_reproduce_quick(tmp_path, capsys):
    out = tmp_path / "out"
    status = main(["reproduce", "--case", "nominal", "--t-final", "0.2",
                   "--out", str(out), "--jobs", "1"])
    assert status == 0
    captured = capsys.readouterr()
    assert "[nominal] 100% (t = 0.20 / 0.20 s)" in captured.err
    assert "[nominal companion]  50%" in captured.err
    assert "stabilizable at every step: True" in captured.out
    doc = json.load(open(out / "metrics.json"))
    assert list(doc["cases"]) == ["nominal"]
    assert doc["settings"]["t_final"] == 0.2
    assert (out / "comparison.md").exists()
    assert (out / "fig02_nominal_x_position.png").exists()
    assert (out / "fig06_nominal_torques.png").exists()


def test_reproduce_quiet_no_figures(tmp_path, capsys):
    status = main(["reproduce", "--case", "model-error", "--t-final", "0.05",
                   "--out", str(tmp_path), "--jobs", "1", "--quiet",
                   "--no-figures"])
    assert status == 0
    assert capsys.readouterr().err == ""
    assert not list(tmp_path.glob("*.png"))
    doc = json.load(open(tmp_path / "metrics.json"))
    assert list(doc["cases"]) == ["model-error"]


def test_diagnose_prints_the_pointwise_figures(capsys):
    status = main(["diagnose", "--t-final", "0.1", "--every", "0.05"])
    assert status == 0
    out = capsys.readouterr().out
    assert "ctrl dim" in out and "naive rank" in out
    assert "stab margin" in out and "residual" in out
    rows = [line for line in out.splitlines() if not line.startswith("#")
            and line.strip() and not line.lstrip().startswith("t [s]")]
    assert len(rows) == 3                   # t = 0, 0.05, 0.1
    first = rows[0].split()
    assert float(first[0]) == 0.0 and first[1] == "12"
    assert int(first[3]) < 12               # the naive rank under-reports
    assert "# stabilizable at every step: True" in out


def test_console_script_entry_point(tmp_path):
    """``python -m sdrectl.cli`` behaves like the console script."""
    proc = subprocess.run(
        [sys.executable, "-m", "sdrectl.cli", "reproduce", "--case", "bogus"],
        capture_output=True, text=True, cwd=tmp_path)
    assert proc.returncode == 2
    assert "invalid choice: 'bogus'" in proc.stderr
