"""The README stays a true front page.

* Its ten-line example runs, tracks and says so; the getting-started page
  opens with the same example.
* It stays short (at most 170 lines) and its links resolve.
* CI runs its two quick-start commands verbatim, first, in a fresh venv.
"""

import pathlib
import re

import pytest

README = pathlib.Path(__file__).resolve().parents[1] / "README.md"


def first_example(text, heading):
    """The first ```python block after `heading`."""
    return re.search(re.escape(heading) + r"\n.*?```python\n(.*?)```", text,
                     re.S).group(1)


def test_ten_line_example_tracks_and_says_so(capsys):
    code = first_example(README.read_text(encoding="utf-8"), "## SDRE in ten lines")
    assert len([line for line in code.splitlines() if line.strip()]) <= 12
    namespace = {}
    exec(compile(code, str(README), "exec"), namespace)
    out = capsys.readouterr().out
    assert "reached pi/2: True" in out
    assert re.search(r"stabilizable at every record\s+True", out)
    ctrl, t = namespace["ctrl"], namespace["t"]
    assert len(ctrl.log) == t.size and ctrl.nsolves >= t.size
    theta = namespace["resp"].outputs[0]
    assert abs(theta[-1] - 3.141592653589793 / 2) < 1e-4


def test_getting_started_opens_with_the_readme_example():
    guide = (README.parent / "docs" / "getting_started.md").read_text(encoding="utf-8")
    readme = README.read_text(encoding="utf-8")
    assert first_example(guide, "## A first SDRE loop") == \
        first_example(readme, "## SDRE in ten lines")


def test_readme_is_a_front_page():
    lines = README.read_text(encoding="utf-8").splitlines()
    assert len(lines) <= 170, f"README.md has {len(lines)} lines; move details to docs/"


def test_readme_links_resolve():
    text = README.read_text(encoding="utf-8")
    targets = [t for t in re.findall(r"\]\(([^)#]+)", text) if "://" not in t]
    assert len(targets) >= 8
    assert [t for t in targets if not (README.parent / t).exists()] == []


def test_the_offset_the_readme_states_for_the_plain_tracker():
    """'Without integral_action ... stops 0.0064 rad short of pi/2.'"""
    import control as ct
    import numpy as np
    import sdrectl
    text = README.read_text(encoding="utf-8")
    claimed = float(re.search(r"stops (\d\.\d+) rad short", text).group(1))
    pend = sdrectl.sdresys(
        lambda x, p: [[0, 1], [-np.sinc(x[0] / np.pi), -0.1]],
        lambda x, p: [[0], [1]], states=["theta", "omega"], inputs=["tau"])
    plain = sdrectl.sdre_tracker(pend, Q=100.0, R=1.0, H=[[1.0, 0.0]])
    loop = ct.interconnect([pend, plain], inputs=["r[0]"], outputs=["theta"])
    t = np.linspace(0, 20, 401)
    theta = ct.input_output_response(loop, t, np.pi / 2).outputs
    assert np.pi / 2 - theta[-1] == pytest.approx(claimed, abs=5e-5)


def quick_start_commands(text):
    block = re.search(r"## Quick start.*?```bash\n(.*?)```", text,
                      re.S).group(1)
    return [line for line in block.splitlines() if line.strip()]


def ci_commands(text):
    """The commands .ci/run executes, in order (no comments, no echo)."""
    return [line.strip() for line in text.splitlines()
            if line.strip() and not line.lstrip().startswith(("#", "echo "))]


CI = (README.parent / ".ci" / "run").read_text(encoding="utf-8")


def test_quick_start_is_two_commands():
    commands = quick_start_commands(README.read_text(encoding="utf-8"))
    assert len(commands) == 2
    assert "sdrectl reproduce" in commands[0]
    assert "python -m pytest" in commands[1]


def test_ci_runs_the_quick_start_first_in_a_fresh_venv():
    """Stage 1 is the README's two commands verbatim, back to back, in a
    virtual environment .ci/run has just created: nothing is installed
    before or between them that the README does not install."""
    readme = quick_start_commands(README.read_text(encoding="utf-8"))
    ci = ci_commands(CI)
    first = ci.index(readme[0])
    assert ci[first + 1] == readme[1], "something runs between the two commands"
    before = ci[:first]
    assert any(re.search(r"-m venv ", c) for c in before)
    assert any(c.startswith("source ") and "/bin/activate" in c for c in before)
    assert not [c for c in before if "pip install" in c or c.startswith("pip ")]


def test_ci_adds_the_extras_only_after_the_quick_start():
    readme = quick_start_commands(README.read_text(encoding="utf-8"))
    ci = ci_commands(CI)
    after = ci[ci.index(readme[1]) + 1:]
    extras = [i for i, c in enumerate(after) if re.search(r"pip install .*\[fast", c)]
    assert extras, "stage 2 does not install the fast extra"
    assert any("python -m pytest" in c for c in after[extras[0]:])


def test_ci_order_check_catches_an_install_between_the_commands():
    readme = quick_start_commands(README.read_text(encoding="utf-8"))
    bad = CI.replace(readme[1], 'python -m pip install -e ".[fast]"\n' + readme[1])
    ci = ci_commands(bad)
    assert ci[ci.index(readme[0]) + 1] != readme[1]


def _table_rows(text, first_cell):
    return [[c.strip() for c in line.strip().strip("|").split("|")]
            for line in text.splitlines()
            if line.startswith(f"| {first_cell}")]


def _same(cell, value):
    shown = float(cell)
    if abs(shown) < 1e-12 and abs(value) < 1e-12:    # rounding level both
        return True
    return shown == pytest.approx(value, rel=5e-3)


def test_the_readme_results_are_the_committed_comparison():
    """The README's numbers are those of docs/compare/compare.json, which
    `sdrectl compare` wrote: a rerun that moves them fails here."""
    import json
    data = json.loads((README.parent / "docs" / "compare" / "compare.json")
                      .read_text(encoding="utf-8"))
    text = README.read_text(encoding="utf-8")
    recommended = data["recommended"]
    sensed = {"links and motors": "+encoders", "motors only": "+motor"}
    checked = 0
    for label, case in (("nominal", "nominal"), ("model 10 % off", "model-error")):
        runs = data["cases"][case]["controllers"]
        for row in _table_rows(text, label):
            if row[1] == f"`{recommended}`":
                run = runs[recommended]
                expected = [run["max_error_after_settling"][0],
                            run["max_error_after_settling"][2],
                            run["final_error"][0], run["peak_startup_torque"]]
            elif row[1] in sensed:
                run = runs[recommended + sensed[row[1]]]
                expected = [run["max_error_after_settling"][0],
                            run["max_error_after_settling"][2],
                            run["final_error"][0], run["final_error"][2],
                            run["peak_startup_torque"]]
            else:
                continue
            assert len(row) == 2 + len(expected), row
            for cell, value in zip(row[2:], expected):
                assert _same(cell, value), (label, row[1], cell, value)
            checked += 1
    assert checked == 6
