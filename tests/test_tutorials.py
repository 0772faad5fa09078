"""The tutorial notebooks and their jupytext sources stay in step.

Each ``tutorials/NN_*.ipynb`` is paired with a percent-format script
``tutorials/NN_*.py`` (``tutorials/jupytext.toml``).  The script is what a
reviewer reads; the notebook is what a user opens.  Both are committed, so
an edit made on one side only must fail here; the notebook is committed
without outputs so that its diff is the diff of its source.
"""

from pathlib import Path

import jupytext
import nbformat
import pytest

TUTORIALS = Path(__file__).resolve().parents[1] / "tutorials"
NOTEBOOKS = sorted(TUTORIALS.glob("[0-9][0-9]_*.ipynb"))
SCRIPTS = sorted(TUTORIALS.glob("[0-9][0-9]_*.py"))


def _cells(nb):
    return [(cell.cell_type, cell.source) for cell in nb.cells]


def pair_differences(ipynb, py):
    """Human-readable differences between a notebook and its paired script."""
    nb = nbformat.read(ipynb, as_version=4)
    script = jupytext.read(py)
    left, right = _cells(nb), _cells(script)
    problems = []
    if len(left) != len(right):
        problems.append(f"{ipynb.name} has {len(left)} cells, {py.name} has {len(right)}")
    for i, (a, b) in enumerate(zip(left, right)):
        if a != b:
            problems.append(f"cell {i} differs: {a[0]} {a[1][:60]!r} vs {b[0]} {b[1][:60]!r}")
            break
    return problems


def output_problems(ipynb):
    """Outputs or execution counts left in a committed notebook."""
    nb = nbformat.read(ipynb, as_version=4)
    return [f"cell {i} has outputs or an execution count"
            for i, cell in enumerate(nb.cells)
            if cell.cell_type == "code" and (cell.outputs or cell.execution_count is not None)]


def test_there_are_tutorials():
    assert len(NOTEBOOKS) >= 4


@pytest.mark.parametrize("ipynb", NOTEBOOKS, ids=lambda p: p.stem)
def test_notebook_has_a_paired_script_in_sync(ipynb):
    py = ipynb.with_suffix(".py")
    assert py.exists(), f"{ipynb.name} has no paired script: run `jupytext --sync {ipynb.name}`"
    assert pair_differences(ipynb, py) == [], (
        f"{ipynb.name} and {py.name} differ: edit one side and run "
        f"`jupytext --sync tutorials/{py.name}`")


@pytest.mark.parametrize("py", SCRIPTS, ids=lambda p: p.stem)
def test_script_has_a_paired_notebook(py):
    assert py.with_suffix(".ipynb").exists(), \
        f"{py.name} has no notebook: run `jupytext --sync tutorials/{py.name}`"


@pytest.mark.parametrize("ipynb", NOTEBOOKS, ids=lambda p: p.stem)
def test_notebook_is_committed_without_outputs(ipynb):
    assert output_problems(ipynb) == [], (
        f"{ipynb.name}: clear the outputs before committing "
        "(Jupyter: Edit > Clear Outputs of All Cells)")


@pytest.mark.parametrize("ipynb", NOTEBOOKS, ids=lambda p: p.stem)
def test_notebook_declares_the_pairing(ipynb):
    nb = nbformat.read(ipynb, as_version=4)
    assert nb.metadata.get("jupytext", {}).get("formats") == "ipynb,py:percent"


def test_an_edit_on_one_side_only_is_detected(tmp_path):
    ipynb, py = NOTEBOOKS[0], NOTEBOOKS[0].with_suffix(".py")
    edited = tmp_path / py.name
    edited.write_text(py.read_text().replace("# %%\n", "# %%\nx_edited = 1\n", 1))
    assert pair_differences(ipynb, edited)
    appended = tmp_path / ("appended_" + py.name)
    appended.write_text(py.read_text() + "\n# %%\nprint('new cell')\n")
    assert any("cells" in p for p in pair_differences(ipynb, appended))


def test_outputs_are_detected(tmp_path):
    nb = nbformat.read(NOTEBOOKS[0], as_version=4)
    cell = next(c for c in nb.cells if c.cell_type == "code")
    cell.outputs = [nbformat.v4.new_output("stream", text="hello\n")]
    path = tmp_path / "with_outputs.ipynb"
    nbformat.write(nb, path)
    assert output_problems(path)


@pytest.mark.parametrize("py", SCRIPTS, ids=lambda p: p.stem)
def test_script_is_not_collected_by_pytest(py):
    # --doctest-modules would import the script and run the tutorial twice;
    # pytest matches collect_ignore_glob against paths relative to conftest.py
    import fnmatch
    import runpy
    root = TUTORIALS.parent
    patterns = runpy.run_path(str(root / "conftest.py")).get("collect_ignore_glob", [])
    assert any(fnmatch.fnmatch(str(py), str(root / pattern)) for pattern in patterns), patterns
