"""Tests of the ``sdrectl`` command line (sdrectl.cli)."""

import errno
import json
import os
import re
import subprocess
import sys
import time

import pytest

from sdrectl.cli import MAX_STEPS_PER_RUN, main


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
    (["reproduce", "--t-final", "-1"], "argument --t-final: expected a positive number; received '-1'"),
    (["reproduce", "--t-final", "ten"], "argument --t-final: expected a positive number; received 'ten'"),
    (["reproduce", "--dt", "0"], "argument --dt: expected a positive number"),
    (["reproduce", "--substeps", "0"], "argument --substeps: expected a positive integer; received '0'"),
    (["reproduce", "--jobs", "two"], "argument --jobs: expected a positive integer"),
    (["reproduce", "--frobnicate"], "unrecognized arguments: --frobnicate"),
    (["reproduce", "--formats", "png,gif"], "argument --formats: expected a "
     "comma-separated list of png, svg, pdf; received 'png,gif'"),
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
    assert ("nominal: 2 of 7 printed figures agree with the paper's within a "
            "factor of 2 (factor = max(|r|, 1/|r|) of r = ours / paper, "
            "doubled if the signs differ); median factor " in captured.out)
    assert re.search(r"; worst [\d.e+]+: [^,]+, [^,]+, ours / paper = ",
                     captured.out)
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
    status = main(["diagnose", "--case", "nominal", "--t-final", "0.1",
                   "--every", "0.05"])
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



# ------------------------------------------------- start-up without control
@pytest.mark.parametrize("argv, expected", [
    (["--version"], "sdrectl 0.1.0"),
    (["--help"], "usage: sdrectl"),
    (["precompile", "--help"], "usage: sdrectl precompile"),
])
def test_help_and_version_do_not_import_python_control(argv, expected):
    code = ("import sys\n"
            "from sdrectl.cli import main\n"
            "try:\n"
            f"    main({argv!r})\n"
            "except SystemExit:\n"
            "    pass\n"
            "print('control imported:', 'control' in sys.modules)\n")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True,
                          text=True)
    assert expected in proc.stdout
    assert "control imported: False" in proc.stdout, proc.stdout


def test_reproduce_starts_its_workers_before_importing_python_control(
        tmp_path):
    out = tmp_path / "out"
    code = ("import sys\n"
            "import sdrectl._workers as w\n"
            "seen = []\n"
            "start = w.start_workers\n"
            "def spy(*args, **kwargs):\n"
            "    seen.append('control' in sys.modules)\n"
            "    return start(*args, **kwargs)\n"
            "w.start_workers = spy\n"
            "from sdrectl.cli import main\n"
            f"status = main(['reproduce', '--t-final', '0.02', '--quiet', "
            f"'--no-figures', '--out', {str(out)!r}])\n"
            "print('status', status, 'control before the workers:', seen)\n")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True,
                          text=True)
    assert "status 0 control before the workers: [False]" in proc.stdout, (
        proc.stdout + proc.stderr)
    assert (out / "metrics.json").is_file()


def test_the_cli_default_reading_is_the_package_default():
    from sdrectl.cli import _DEFAULT_READING, build_parser
    from sdrectl.paper.cases import DEFAULT_READING
    assert _DEFAULT_READING == DEFAULT_READING
    assert build_parser().parse_args(["reproduce"]).reading == DEFAULT_READING


# ----------------------------------------------------------------- precompile
def test_precompile_compiles_or_loads_every_kernel_group(capsys):
    from sdrectl import _linalg
    if not _linalg.COMPILED_DEFAULT:
        pytest.skip("the compiled path is off here (numba or SDRECTL_COMPILED)")
    assert main(["precompile"]) == 0
    lines = capsys.readouterr().out.splitlines()
    groups = ["small dense linear algebra", "warm-started Riccati solver",
              "2-RRR plant", "pointwise diagnostics"]
    assert [line.split(":")[0] for line in lines[:4]] == groups
    for line in lines[:4]:
        assert re.search(r": (compiled \d+, )?loaded \d+ from the cache in "
                         r"\d+\.\d s$|: skipped", line), line
    assert re.fullmatch(r"all kernel groups ready in \d+\.\d s; later runs "
                        r"load them from numba's cache", lines[4])


@pytest.mark.parametrize("flag, message", [
    ("HAVE_NUMBA", "numba is not installed (the optional 'fast' extra): "
                   "nothing to compile"),
    ("COMPILED_DEFAULT", "SDRECTL_COMPILED=0 turns the compiled kernels "
                         "off: nothing to compile"),
])
def test_precompile_without_the_compiled_path_says_so(flag, message,
                                                      monkeypatch, capsys):
    from sdrectl import _linalg
    # Either switch alone turns the compiled path off: the other one is set
    # to what it would be on a machine with numba.
    monkeypatch.setattr(_linalg, "HAVE_NUMBA", flag != "HAVE_NUMBA")
    monkeypatch.setattr(_linalg, "COMPILED_DEFAULT", False)
    assert main(["precompile"]) == 0
    out = capsys.readouterr().out
    assert len(out.splitlines()) == 1 and message in out


def test_precompile_with_sdrectl_compiled_0_compiles_nothing():
    code = ("import sys\n"
            "from sdrectl.cli import main\n"
            "status = main(['precompile'])\n"
            "print('status', status, 'numba imported:', 'numba' in "
            "sys.modules)\n")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True,
                          text=True, env=dict(os.environ, SDRECTL_COMPILED="0"))
    lines = proc.stdout.splitlines()
    assert len(lines) == 2 and "nothing to compile" in lines[0], proc.stdout
    assert lines[1] == "status 0 numba imported: False"


def test_version(capsys):
    import sdrectl
    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0
    assert capsys.readouterr().out == f"sdrectl {sdrectl.__version__}\n"


def test_lazy_package_names_still_work():
    import sdrectl
    from sdrectl.controllers import sdre_tracker
    assert sdrectl.sdre_tracker is sdre_tracker
    assert sdrectl.diagnostics.__name__ == "sdrectl.diagnostics"
    names = {}
    exec("from sdrectl import *", names)
    assert {"care", "sdre_tracker", "SDREArgumentError"} <= set(names)
    with pytest.raises(AttributeError, match="has no attribute 'bogus'"):
        sdrectl.bogus
    import sdrectl.discretize               # the submodule, imported ...
    from sdrectl.discretize import discretize
    assert sdrectl.discretize is discretize     # ... keeps the function


# ---------------------------------------------------------- help = behaviour
@pytest.mark.parametrize("command", ["reproduce", "compare", "diagnose"])
def test_default_case_is_all_and_the_one_the_help_names(command, capsys):
    from sdrectl.cli import build_parser
    args = build_parser().parse_args([command])
    with pytest.raises(SystemExit):
        main([command, "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert f"which case of the paper (default: {args.case}: both cases)" \
        in text
    assert args.case == "all"


def test_study_help_documents_every_option_and_the_cost(capsys):
    with pytest.raises(SystemExit):
        main(["study", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    for option in ("--t-final SECONDS simulated horizon of every run",
                   "--jobs JOBS worker processes",
                   "--quiet no progress lines", "--force run even if"):
        assert option in text, option
    assert "92 simulations" in text and "min" in text


# ---------------------------------------------------- one-line errors, exit 2
def _one_line_error(capsys, argv, status=2):
    assert main(argv) == status
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("sdrectl: error: ")
    return lines[0]


@pytest.mark.parametrize("argv, message", [
    (["reproduce", "--t-final", "1e308"],
     "--t-final 1e+308 s with --dt 0.01 s is more samples than can be counted"),
    (["reproduce", "--dt", "1e-5"],
     "estimated 1e+06 RK4 steps per simulation (t-final 10 s / dt 1e-05 s x 1 "
     "substep(s)), 4 simulation(s): 1e+03 times the paper's run of 1000 "
     "steps, above the limit of 100,000; pass --force to run it anyway"),
    (["reproduce", "--case", "nominal", "--substeps", "100000"],
     "estimated 1e+08 RK4 steps per simulation (t-final 10 s / dt 0.01 s x "
     "100000 substep(s)), 2 simulation(s)"),
    (["diagnose", "--t-final", "2000"], "estimated 2e+05 RK4 steps"),
    (["study", "--t-final", "1001"], "estimated 1e+05 RK4 steps per "
     "simulation (t-final 1001 s / dt 0.01 s x 1 substep(s)), 92 "
     "simulation(s)"),
])
def test_too_much_work_is_refused_before_anything_runs(argv, message, capsys,
                                                       tmp_path):
    out = tmp_path / "out"
    start = time.perf_counter()
    line = _one_line_error(capsys, argv + ["--out", str(out)]
                           if argv[0] != "diagnose" else argv)
    assert message in line
    assert time.perf_counter() - start < 60          # nothing was simulated
    assert not out.exists()


def test_force_passes_the_work_guard_to_the_simulation(capsys):
    line = _one_line_error(capsys, ["diagnose", "--t-final", "1e308",
                                    "--dt", "1", "--force"])
    assert line == ("sdrectl: error: t_final / dt = 1e+308 samples (t_final "
                    "1e+308 s, dt 1.0 s): more than 1e+09 cannot be "
                    "simulated")


def test_the_guard_allows_the_paper_run_with_room():
    assert MAX_STEPS_PER_RUN >= 100 * 1000


@pytest.mark.parametrize("dt", ["0.05", "0.5"])
def test_a_step_too_large_for_rk4_says_so(dt, capsys, tmp_path):
    line = _one_line_error(capsys, [
        "reproduce", "--case", "nominal", "--dt", dt, "--t-final", "1",
        "--jobs", "1", "--quiet", "--no-figures", "--out", str(tmp_path)])
    assert "the simulation failed: AssemblyError: " in line
    assert (f"the RK4 step --dt / --substeps = {float(dt):g} s is larger than "
            "the paper's 0.01 s and probably too large for RK4") in line
    assert _outputs(tmp_path) == []


def test_out_is_a_dangling_symlink(tmp_path, capsys):
    link = tmp_path / "results"
    link.symlink_to(tmp_path / "gone")
    line = _one_line_error(capsys, ["reproduce", "--out", str(link),
                                    "--t-final", "0.01"])
    assert line.endswith(f"output path {str(link)!r} is a symbolic link to "
                         f"{str(tmp_path / 'gone')!r}, which does not exist")


@pytest.mark.parametrize("content, message", [
    ("{bad", "is not valid JSON: Expecting property name enclosed in double "
             "quotes at line 1 column 2"),
    ("", "is not valid JSON: Expecting value at line 1 column 1"),
    ("[1, 2]", "the top level: expected dict, found list"),
    ('{"readings": [], "t_final": 10, "best": "x", "wall_time_s": 1}',
     "'readings' is empty"),
    ('{"readings": [{}], "t_final": 10}', "no 'best' entry at the top level"),
    ('{"readings": [{"reading": {}, "cases": {}, "score": 1}], '
     '"t_final": 10, "best": "x", "wall_time_s": 1}',
     "readings[0]['reading']['name']: expected str, found NoneType"),
    ('{"readings": [{"reading": {"name": "a", "q_scale": 1}, '
     '"cases": {"nominal": {"metrics": {}}}, "score": 1}], '
     '"t_final": 10, "best": "x", "wall_time_s": 1}',
     "readings[0]['cases']['nominal'] has no 'comparison' entry"),
])
def test_study_from_a_corrupt_json_is_refused_before_out_is_created(
        content, message, tmp_path, capsys):
    source = tmp_path / "study.json"
    source.write_text(content)
    out = tmp_path / "never"
    line = _one_line_error(capsys, ["study", "--from-json", str(source),
                                    "--out", str(out)])
    assert message in line
    assert str(source) in line
    assert not out.exists()


def test_study_from_a_missing_json(tmp_path, capsys):
    line = _one_line_error(capsys, ["study", "--from-json",
                                    str(tmp_path / "nope.json"), "--out",
                                    str(tmp_path / "never")])
    assert "--from-json: no such file" in line
    assert not (tmp_path / "never").exists()


# ------------------------------------------ atomic, reproducible, locked runs
def _outputs(directory):
    # a killed run leaves its (unlocked) lock file; a finished one does not
    return sorted(n for n in os.listdir(directory) if n != ".sdrectl.lock")


def _quick(out, *extra):
    return ["reproduce", "--t-final", "0.05", "--jobs", "1", "--quiet",
            "--out", str(out)] + list(extra)


def test_reruns_are_identical_and_stale_outputs_are_removed(tmp_path,
                                                           capsys):
    out = tmp_path / "out"
    assert main(_quick(out, "--case", "nominal", "--formats", "png,svg")) == 0
    first = json.load(open(out / "metrics.json"))
    assert sorted(first["files"]["written"]) == _outputs(out)
    assert {"fig02_nominal_x_position.png",
            "fig02_nominal_x_position.svg"} <= set(_outputs(out))
    (out / "notes.txt").write_text("mine")          # not an sdrectl output
    assert main(_quick(out, "--case", "model-error", "--no-figures")) == 0
    # the nominal figures of the first run are gone, the user's file stays
    assert _outputs(out) == ["comparison.md", "metrics.json", "notes.txt",
                             "timing.json"]
    second = (out / "metrics.json").read_bytes()
    timing = json.load(open(out / "timing.json"))
    assert main(_quick(out, "--case", "model-error", "--no-figures")) == 0
    assert (out / "metrics.json").read_bytes() == second
    assert b"wall_time" not in second
    assert timing["cases"]["model-error"]["wall_time_s"] > 0
    assert json.load(open(out / "timing.json")) != timing
    capsys.readouterr()


def _disk_full_after(after):
    """A savefig that writes half a file and, after `after` figures, fails
    the way a full disk does."""
    calls = []

    def savefig(fig, path, *args, **kwargs):
        calls.append(path)
        with open(path, "wb") as fh:
            fh.write(b"\x89PNG\r\n\x1a\n" + b"\0" * 100)
        if len(calls) > after:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(path))

    return savefig


@pytest.mark.parametrize("after", [0, 5])
def test_a_full_disk_leaves_the_previous_results_whole(after, tmp_path,
                                                       capsys, monkeypatch):
    out = tmp_path / "out"
    assert main(_quick(out, "--case", "model-error", "--no-figures")) == 0
    before = {n: (out / n).read_bytes() for n in _outputs(out)}
    from matplotlib.figure import Figure
    monkeypatch.setattr(Figure, "savefig", _disk_full_after(after))
    line = _one_line_error(capsys, _quick(out, "--case", "nominal"))
    assert line == (f"sdrectl: error: No space left on device while writing "
                    f"the results into {str(out)!r}; nothing of this run was "
                    "committed, the directory keeps its previous results")
    assert {n: (out / n).read_bytes() for n in _outputs(out)} == before
    assert [n for n in os.listdir(out) if n.startswith(".")] == []


_HOLD = """
import sys, time
from sdrectl._io import locked_directory
with locked_directory(sys.argv[1]):
    print('locked', flush=True)
    time.sleep(120)
"""


def test_a_second_run_into_a_busy_directory_fails_at_once(tmp_path, capsys):
    out = tmp_path / "out"
    out.mkdir()
    holder = subprocess.Popen([sys.executable, "-c", _HOLD, str(out)],
                              stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "locked"
        for argv in (_quick(out, "--case", "nominal"),
                     ["study", "--out", str(out), "--t-final", "0.01"]):
            line = _one_line_error(capsys, argv)
            assert line == (f"sdrectl: error: another sdrectl run (pid "
                            f"{holder.pid}) is writing to {str(out)!r}; wait "
                            "for it to finish or choose another output "
                            "directory")
    finally:
        holder.kill()
        holder.wait()
    assert _outputs(out) == []


# ------------------------------------------------------------ study progress
def _warn_then_fail(case, reading, **kwargs):
    import warnings
    warnings.warn("SDRE solve failed at t = 0.01 s; held the torque",
                  RuntimeWarning)
    warnings.warn("SDRE solve failed at t = 0.02 s; held the torque",
                  RuntimeWarning)
    kwargs["progress"](0.03)
    raise RuntimeError("diverged")


def test_study_progress_counts_total_failures_and_summarises_warnings(
        monkeypatch, capsys, caplog):
    import logging
    import sdrectl.paper.loop
    from sdrectl.paper.study import run_study
    monkeypatch.setattr(sdrectl.paper.loop, "simulate", _warn_then_fail)
    caplog.set_level(logging.INFO, logger="sdrectl")
    study = run_study(readings=["joint-rad"], cases=("nominal",),
                      t_final=0.05, jobs=1, progress=True)
    assert capsys.readouterr().err == ""    # no warning printed as such
    lines = [r.getMessage() for r in caplog.records]
    assert lines[0] == ("[study] 1 readings x 1 cases: 2 simulations on 1 "
                        "worker(s)")
    assert lines[1].startswith("[study] 1 of 2 done (1 failed): joint-rad / "
                               "nominal, ")
    assert lines[1].endswith(", FAILED: RuntimeError: diverged, 2 "
                             "warning(s), first: RuntimeWarning: SDRE solve "
                             "failed at t = 0.01 s; held the torque")
    assert lines[2].startswith("[study] 2 of 2 done (2 failed): joint-rad / "
                               "nominal companion, ")
    assert caplog.records[3].levelname == "WARNING"
    assert lines[3] == ("[study] 2 of 2 runs done, 2 "
                        "failed; 4 warning(s) in 2 run(s) (counted per case "
                        "in study.json)")
    assert len(lines) == 4              # no source lines, nothing else
    entry = study["readings"][0]["cases"]["nominal"]
    assert entry["failed"] and entry["t_failed"] == 0.03
    assert entry["n_warnings"] == 4 and len(entry["warnings"]) == 2
    assert study["jobs"] == 1           # the document quotes it


def test_study_round_trip_through_from_json(tmp_path, capsys):
    from sdrectl.paper.study import run_study, write_study
    study = run_study(readings=["joint-rad"], t_final=0.05, jobs=1,
                      progress=False)
    paths = write_study(study, tmp_path / "a")
    assert _outputs(tmp_path / "a") == ["study.json", "study.md"]
    status = main(["study", "--from-json", paths[0], "--out",
                   str(tmp_path / "b"), "--doc", str(tmp_path / "doc.md")])
    assert status == 0
    assert ((tmp_path / "b" / "study.md").read_text()
            == (tmp_path / "a" / "study.md").read_text())
    doc = (tmp_path / "doc.md").read_text()
    assert "# Reproduction of the paper's Section 4" in doc
    assert "s of wall time (--jobs 1); a loaded" in doc
    # a structurally valid file with a broken entry deep inside
    broken = json.load(open(paths[0]))
    del broken["readings"][0]["cases"]["nominal"]["metrics"]["settling"]
    (tmp_path / "broken.json").write_text(json.dumps(broken))
    capsys.readouterr()
    line = _one_line_error(capsys, ["study", "--from-json",
                                    str(tmp_path / "broken.json"), "--out",
                                    str(tmp_path / "c"), "--doc",
                                    str(tmp_path / "doc2.md")])
    assert "is not a study written by `sdrectl study` (KeyError: " \
           "'settling')" in line
    assert not (tmp_path / "doc2.md").exists()
    assert not (tmp_path / "c").exists()        # the failed run removed it


def test_warnings_are_one_line_without_source(tmp_path):
    code = ("import warnings, logging\n"
            "logging.getLogger().handlers.clear()\n"
            "from sdrectl._workers import log_warnings\n"
            "log_warnings()\n"
            "warnings.warn('held the torque', RuntimeWarning)\n"
            "logging.getLogger('sdrectl.study').info('[study] 1 of 2 done')\n")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True,
                          text=True, cwd=tmp_path)
    assert proc.stderr == ("sdrectl: warning: RuntimeWarning: held the "
                           "torque\n[study] 1 of 2 done\n")


def test_a_case_whose_metrics_fail_is_kept_as_a_failure(monkeypatch):
    from sdrectl import SDCDomainError
    import sdrectl.paper.study as study_module
    from sdrectl.paper.study import run_study

    def singular(case, run, companion):
        raise SDCDomainError("gravity SDC G(q) divides column 2 by theta2")

    monkeypatch.setattr(study_module, "case_entry", singular)
    study = run_study(readings=["joint-rad"], cases=("nominal",),
                      t_final=0.02, jobs=1, progress=False)
    entry = study["readings"][0]["cases"]["nominal"]
    assert entry["failed"] and entry["t_failed"] == pytest.approx(0.02)
    assert entry["error"] == ("metrics: SDCDomainError: gravity SDC G(q) "
                              "divides column 2 by theta2")


@pytest.fixture
def small_tmpfs(tmp_path):
    """A 300 kB tmpfs (needs root and mount rights; skipped otherwise)."""
    mount = tmp_path / "tmpfs"
    mount.mkdir()
    proc = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=300k",
                           "tmpfs", str(mount)], capture_output=True)
    if proc.returncode != 0:
        pytest.skip("cannot mount a tmpfs here")
    try:
        yield mount
    finally:
        subprocess.run(["umount", str(mount)], check=True)


def test_a_really_full_disk_leaves_the_previous_results_whole(small_tmpfs,
                                                              capsys):
    out = small_tmpfs / "out"
    assert main(_quick(out, "--case", "nominal", "--no-figures")) == 0
    before = {n: (out / n).read_bytes() for n in _outputs(out)}
    line = _one_line_error(capsys, _quick(out, "--case", "all"))
    assert "No space left on device while writing the results" in line
    assert {n: (out / n).read_bytes() for n in _outputs(out)} == before
    assert sorted(os.listdir(out)) == sorted(before)


# ------------------------------------------------------- one vocabulary, fast
COMMANDS = ["reproduce", "compare", "diagnose", "robustness", "study",
            "precompile"]
REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _help_cpu_seconds(argv):
    """CPU time (user + system) of ``python -m sdrectl.cli ARGV`` and its
    output, measured as the change of this process's children's usage."""
    import resource
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    proc = subprocess.run([sys.executable, "-m", "sdrectl.cli", *argv],
                          capture_output=True, text=True,
                          env=dict(os.environ, PYTHONPATH=REPO))
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime
                                                - before.ru_stime)
    return cpu, proc


@pytest.mark.parametrize("argv", [["--help"]] + [[c, "--help"]
                                                 for c in COMMANDS])
def test_every_help_takes_under_a_second_of_cpu(argv):
    import resource
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    subprocess.run([sys.executable, "-c", "pass"], check=True)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    startup = (after.ru_utime - before.ru_utime) + (after.ru_stime
                                                    - before.ru_stime)
    cpu, proc = _help_cpu_seconds(argv)
    assert proc.returncode == 0, proc.stderr
    assert "usage: sdrectl" in proc.stdout
    # Python's own start-up is the floor; the help may add little to it.
    assert cpu < 1.0, (f"{' '.join(argv)}: {cpu:.2f} s of CPU (python "
                       f"start-up {startup:.2f} s)")


@pytest.mark.parametrize("command", COMMANDS)
def test_no_help_imports_python_control(command):
    code = ("import sys\n"
            "from sdrectl.cli import main\n"
            "try:\n"
            f"    main([{command!r}, '--help'])\n"
            "except SystemExit:\n"
            "    pass\n"
            "print('heavy:', sorted(m for m in ('control', 'scipy', "
            "'sdrectl.paper', 'matplotlib') if m in sys.modules))\n")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True,
                          text=True, env=dict(os.environ, PYTHONPATH=REPO))
    assert "heavy: []" in proc.stdout, proc.stdout + proc.stderr


def test_the_parsers_names_are_the_packages():
    from sdrectl import cli
    from sdrectl.paper import cases, compare, loop, robustness
    assert cli._CASES == tuple(cases.CASES)
    assert cli._READINGS == tuple(sorted(cases.READINGS))
    assert cli._DEFAULT_READING == cases.DEFAULT_READING
    assert cli._COMPARE_CONTROLLERS == compare.CONTROLLERS
    assert cli._RECOMMENDED == compare.RECOMMENDED
    assert cli._ROBUSTNESS_CONTROLLERS == robustness.controller_names()
    assert cli._CONTROLLER_ALIASES == robustness.CONTROLLER_ALIASES
    assert cli._PAPER_DT == loop.PAPER_DT


def test_top_level_help_describes_the_toolbox_and_every_command(capsys):
    import shlex
    from sdrectl.cli import _COMMANDS, build_parser
    with pytest.raises(SystemExit):
        main(["--help"])
    text = capsys.readouterr().out
    assert "python-control" in text and "State-Dependent Riccati" in text
    assert "reproduce the paper's Section 4." not in text
    assert [name for name, _, _ in _COMMANDS] == COMMANDS
    for name, summary, example in _COMMANDS:
        assert f"  {name} " in text and f"$ {example}\n" in text
        args = build_parser().parse_args(shlex.split(example)[1:])
        assert args.command == name         # every example parses


@pytest.mark.parametrize("command", ["reproduce", "compare", "robustness",
                                     "study"])
def test_out_defaults_to_the_command_name(command, capsys):
    from sdrectl.cli import build_parser
    assert build_parser().parse_args([command]).out == command
    with pytest.raises(SystemExit):
        main([command, "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert f"(default: ./{command}, named after the command" in text


def _parse_warns(argv):
    """Parse `argv`; the FutureWarnings it raised, as strings."""
    import warnings
    from sdrectl.cli import build_parser
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        args = build_parser().parse_args(argv)
    return args, [str(w.message) for w in caught
                  if issubclass(w.category, FutureWarning)]


@pytest.mark.parametrize("argv, names", [
    (["compare", "--controllers", "paper"], ["paper"]),
    (["compare", "--controllers", "paper,sdre-trajgen"],
     ["paper", "sdre-trajgen"]),
    (["robustness", "--controller", "paper"], "paper"),
    (["robustness"], "paper"),
])
def test_one_controller_name_for_the_papers_tracker(argv, names):
    args, warned = _parse_warns(argv)
    value = args.controllers if argv[0] == "compare" else args.controller
    assert value == names and warned == []


@pytest.mark.parametrize("argv", [
    ["compare", "--controllers", "sdre_tracker"],
    ["robustness", "--controller", "sdre_tracker"],
])
def test_sdre_tracker_is_a_deprecated_alias_of_paper(argv):
    args, warned = _parse_warns(argv)
    value = args.controllers if argv[0] == "compare" else args.controller
    assert value in ("paper", ["paper"])
    assert warned == ["the controller name 'sdre_tracker' is deprecated: use "
                      "'paper'"]


@pytest.mark.parametrize("command", ["reproduce", "compare", "robustness",
                                     "study"])
def test_one_worker_option(command):
    args, warned = _parse_warns([command, "--jobs", "3"])
    assert args.jobs == 3 and warned == []


def test_workers_is_a_deprecated_alias_of_jobs(capsys):
    args, warned = _parse_warns(["robustness", "--workers", "3"])
    assert args.jobs == 3
    assert warned == ["--workers is deprecated: use --jobs"]
    with pytest.raises(SystemExit):
        main(["robustness", "--help"])
    assert "--workers" not in capsys.readouterr().out   # one option shown


def test_deprecated_names_warn_on_one_line_each(tmp_path):
    # the warnings come while parsing; the run is then refused at once
    proc = subprocess.run(
        [sys.executable, "-m", "sdrectl.cli", "robustness", "--workers", "1",
         "--controller", "sdre_tracker", "--t-final", "0.015", "--out",
         str(tmp_path / "r")], capture_output=True, text=True,
        env=dict(os.environ, PYTHONPATH=REPO))
    assert proc.returncode == 2
    lines = proc.stderr.splitlines()
    assert lines[:2] == [
        "sdrectl: warning: FutureWarning: --workers is deprecated: use --jobs",
        "sdrectl: warning: FutureWarning: the controller name 'sdre_tracker' "
        "is deprecated: use 'paper'"]
    assert len(lines) == 3 and "must be a multiple of dt" in lines[2]


@pytest.mark.parametrize("argv, value, choices", [
    (["bogus"], "bogus", "reproduce, compare, diagnose, robustness, study, "
                         "precompile"),
    (["reproduce", "--case", "bogus"], "bogus", "nominal, model-error, all"),
    (["diagnose", "--method", "euler"], "euler", "rk4, adaptive"),
    (["diagnose", "--reading", "joint-furlongs"], "joint-furlongs",
     "joint-deg, joint-rad, task-deg, task-rad"),
    (["compare", "--case", "bogus"], "bogus", "nominal, model-error, all"),
    (["compare", "--controllers", "paper,magic"], "magic",
     "paper, sdre-trajgen, sdre-trajgen-integral, "
     "sdre-trajgen-integral-sampled, sdre-trajgen-integral-sampled-sat, "
     "lqr-initial, pd-gravity, sdre-trajgen-integral-sampled-sat+encoders, "
     "sdre-trajgen-integral-sampled-sat+encoders-ekf, "
     "sdre-trajgen-integral-sampled-sat+motor"),
    (["robustness", "--case", "all"], "all", "nominal, model-error"),
    (["robustness", "--controller", "pd-gravity"], "pd-gravity",
     "paper, sdre-trajgen, sdre-trajgen-integral, "
     "sdre-trajgen-integral-sampled, sdre-trajgen-integral-sampled-sat"),
])
def test_one_choice_list_format(argv, value, choices, capsys):
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert err.splitlines()[-1].endswith(
        f": invalid choice: {value!r} (choose from {choices})"), err


# ---------------------------------------------------------------- compare
@pytest.mark.parametrize("t_final", ["0.005", "0.015"])
def test_compare_refuses_a_horizon_off_the_sample_grid(t_final, capsys,
                                                       tmp_path):
    out = tmp_path / "c"
    line = _one_line_error(capsys, ["compare", "--controllers", "paper",
                                    "--case", "nominal", "--t-final",
                                    t_final, "--out", str(out)])
    assert line == (f"sdrectl: error: --t-final ({float(t_final):g} s) must "
                    "be a multiple of the paper's sample time (0.01 s)")
    assert not out.exists()


def test_a_failed_run_removes_the_directory_it_created(capsys, tmp_path,
                                                       monkeypatch):
    from sdrectl.paper import run
    from sdrectl.exceptions import RiccatiError

    def failing(*args, **kwargs):
        raise RiccatiError("no solution")
    monkeypatch.setattr(run, "reproduce", failing)
    made, kept = tmp_path / "new" / "out", tmp_path / "kept"
    kept.mkdir()
    for out in (made, kept):
        line = _one_line_error(capsys, _quick(out, "--no-figures"))
        assert "RiccatiError: no solution" in line
    assert not made.exists() and (tmp_path / "new").is_dir()
    assert kept.is_dir() and os.listdir(kept) == []
