"""The README's code must stay true: run its ten-line example."""

import pathlib
import re

import pytest

README = pathlib.Path(__file__).resolve().parents[1] / "README.md"


def test_ten_line_example_runs_and_reads_back_diagnostics(capsys):
    text = README.read_text(encoding="utf-8")
    code = re.search(r"## SDRE in ten lines\n\n```python\n(.*?)```", text,
                     re.S).group(1)
    namespace = {}
    exec(compile(code, str(README), "exec"), namespace)
    out = capsys.readouterr().out
    assert re.search(r"stabilizable at every record\s+True", out)
    ctrl, table, t = namespace["ctrl"], namespace["table"], namespace["t"]
    assert len(table) == t.size and ctrl.nsolves >= t.size
    theta = namespace["resp"].outputs[0]
    assert abs(theta[-1] - 3.141592653589793 / 2) < 1e-4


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
