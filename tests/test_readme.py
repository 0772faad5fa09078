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


def test_quick_start_is_two_commands_matching_ci():
    text = README.read_text(encoding="utf-8")
    block = re.search(r"## Quick start.*?```bash\n(.*?)```", text,
                      re.S).group(1)
    commands = [line for line in block.splitlines() if line.strip()]
    assert len(commands) == 2
    ci = (README.parent / ".ci" / "run").read_text(encoding="utf-8")
    for command in commands:
        assert command in ci
