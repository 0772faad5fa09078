"""The README's code must stay true: run its ten-line example."""

import pathlib
import re

README = pathlib.Path(__file__).resolve().parents[1] / "README.md"


def test_ten_line_example_runs_and_reads_back_diagnostics(capsys):
    text = README.read_text(encoding="utf-8")
    code = re.search(r"## SDRE in ten lines\n\n```python\n(.*?)```", text,
                     re.S).group(1)
    namespace = {}
    exec(compile(code, str(README), "exec"), namespace)
    assert "'all_stabilizable': True" in capsys.readouterr().out
    ctrl, table = namespace["ctrl"], namespace["table"]
    assert len(table) == ctrl.nsolves > 0
    theta = namespace["resp"].outputs[0]
    assert abs(theta[-1] - 3.141592653589793 / 2) < 0.1


def test_quick_start_is_two_commands_matching_ci():
    text = README.read_text(encoding="utf-8")
    block = re.search(r"## Quick start.*?```bash\n(.*?)```", text,
                      re.S).group(1)
    commands = [line for line in block.splitlines() if line.strip()]
    assert len(commands) == 2
    ci = (README.parent / ".ci" / "run").read_text(encoding="utf-8")
    for command in commands:
        assert command in ci
