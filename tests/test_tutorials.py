"""The tutorial notebooks and their jupytext sources stay in step.

Each ``tutorials/NN_*.ipynb`` is paired with a percent-format script
``tutorials/NN_*.py`` (``tutorials/jupytext.toml``).  The script is what a
reviewer reads; the notebook is what a user opens.  Both are committed, so
an edit made on one side only must fail here; the notebook is committed
without outputs so that its diff is the diff of its source.
"""

import ast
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


# ------------------------------------------- the executed copies of the site
EXECUTED = TUTORIALS.parent / "docs" / "tutorials"


def executed_copy_problems(executed, py):
    """Why the site's executed copy of a tutorial is stale or incomplete."""
    if not executed.exists():
        return [f"{executed.name} has no executed copy in docs/tutorials/"]
    problems = pair_differences(executed, py)
    nb = nbformat.read(executed, as_version=4)
    code = [c for c in nb.cells if c.cell_type == "code"]
    problems += [f"code cell {i} was not executed" for i, c in enumerate(code)
                 if c.execution_count is None]
    problems += [f"code cell {i} raised {o.get('ename')}" for i, c in enumerate(code)
                 for o in c.outputs if o.output_type == "error"]
    if not any(c.outputs for c in code):
        problems.append("no cell has an output")
    return problems


@pytest.mark.parametrize("py", SCRIPTS, ids=lambda p: p.stem)
def test_the_site_shows_an_up_to_date_executed_copy(py):
    problems = executed_copy_problems(EXECUTED / py.with_suffix(".ipynb").name, py)
    assert problems == [], (
        f"{problems}: run `python tools/execute_tutorials.py {py.stem[:2]}` "
        "and commit docs/tutorials/")


def test_a_stale_executed_copy_is_detected(tmp_path):
    py = SCRIPTS[0]
    edited = tmp_path / py.name
    edited.write_text(py.read_text().replace("# %%\n", "# %%\nx_edited = 1\n", 1))
    assert executed_copy_problems(EXECUTED / py.with_suffix(".ipynb").name, edited)
    nb = nbformat.read(EXECUTED / py.with_suffix(".ipynb").name, as_version=4)
    for cell in nb.cells:
        if cell.cell_type == "code":
            cell.outputs, cell.execution_count = [], None
    unexecuted = tmp_path / py.with_suffix(".ipynb").name
    nbformat.write(nb, unexecuted)
    assert "no cell has an output" in executed_copy_problems(unexecuted, py)
    assert executed_copy_problems(tmp_path / "missing.ipynb", py)


# ------------------------------- the notebooks extra covers what they import
def _optional_import(node):
    """A ``try`` whose handler catches ImportError: its imports may fail."""
    names = {"ImportError", "ModuleNotFoundError"}
    return isinstance(node, ast.Try) and any(
        isinstance(h.type, ast.Name) and h.type.id in names
        or isinstance(h.type, ast.Tuple) and names & {e.id for e in h.type.elts
                                                      if isinstance(e, ast.Name)}
        for h in node.handlers)


def imported_modules(py):
    """Top-level names of the modules a tutorial needs: what it imports (not
    the stdlib, not sdrectl), except inside ``try: ... except ImportError``."""
    import sys
    names, todo = set(), [ast.parse(py.read_text(encoding="utf-8"))]
    while todo:
        node = todo.pop()
        if isinstance(node, ast.Import):
            names |= {alias.name.split(".")[0] for alias in node.names}
        elif isinstance(node, ast.ImportFrom) and node.level == 0:
            names.add(node.module.split(".")[0])
        if _optional_import(node):
            todo += node.handlers + node.orelse + node.finalbody
        else:
            todo += list(ast.iter_child_nodes(node))
    return names - set(sys.stdlib_module_names) - {"sdrectl"}


# modules whose distribution's metadata does not list them (Pinocchio's
# wheel installs into a prefix of its own): module -> distribution
PROVIDED_BY = {"pinocchio": "pin"}


def extra_distributions(extra, extras=None):
    """Canonical names of the distributions ``pip install -e ".[extra]"``
    installs: sdrectl's dependencies, the extra's (sdrectl[...] expanded),
    and, through the installed metadata, their dependencies in turn."""
    import importlib.metadata as md
    import tomllib
    from packaging.requirements import Requirement
    from packaging.utils import canonicalize_name
    project = tomllib.loads((TUTORIALS.parent / "pyproject.toml").read_text(
        encoding="utf-8"))["project"]
    extras = project["optional-dependencies"] if extras is None else extras
    todo = [Requirement(r) for r in project["dependencies"] + extras[extra]]
    seen = set()
    while todo:
        req = todo.pop()
        if req.name == "sdrectl":
            todo += [Requirement(r) for e in req.extras for r in extras[e]]
            continue
        name = canonicalize_name(req.name)
        if (name, tuple(sorted(req.extras))) in seen:
            continue
        seen.add((name, tuple(sorted(req.extras))))
        try:
            requires = md.requires(name) or []
        except md.PackageNotFoundError:
            continue                     # not installed here: no further metadata
        for dep in map(Requirement, requires):
            if dep.marker is None or any(dep.marker.evaluate({"extra": e})
                                         for e in ("", *req.extras)):
                todo.append(dep)
    return {name for name, _ in seen}


def modules_not_provided(py, distributions):
    import importlib.metadata as md
    from packaging.utils import canonicalize_name
    providers = md.packages_distributions()
    return sorted(m for m in imported_modules(py)
                  if not {canonicalize_name(d) for d in providers.get(m, [])
                          + [PROVIDED_BY.get(m, m)]} & distributions)


def test_tutorials_import_third_party_modules():
    assert {"numpy", "control", "matplotlib", "pandas", "IPython",
            "distributed"} <= set().union(*map(imported_modules, SCRIPTS))


@pytest.mark.parametrize("py", SCRIPTS, ids=lambda p: p.stem)
def test_the_notebooks_extra_provides_what_the_tutorial_imports(py):
    assert modules_not_provided(py, extra_distributions("notebooks")) == [], \
        "add the distribution to the notebooks extra in pyproject.toml"


def test_an_import_that_may_fail_is_not_required(tmp_path):
    py = tmp_path / "t.py"
    py.write_text("import numpy\ntry:\n    import example_robot_data\n"
                  "except ImportError:\n    import scipy\n")
    assert imported_modules(py) == {"numpy", "scipy"}


def test_an_extra_missing_an_import_is_detected():
    """The notebooks extra as it was (JupyterLab and jupytext only) lacks the
    Monte Carlo tools tutorial 06 imports."""
    narrow = {"notebooks": ["jupyterlab>=4", "jupytext>=1.16"]}
    tutorial_06 = next(p for p in SCRIPTS if p.name.startswith("06_"))
    missing = modules_not_provided(tutorial_06, extra_distributions("notebooks", narrow))
    assert {"pandas", "distributed"} <= set(missing)


def test_a_text_only_refresh_refuses_changed_code(tmp_path):
    import runpy
    tool = runpy.run_path(str(TUTORIALS.parent / "tools" / "execute_tutorials.py"))
    source = NOTEBOOKS[0]
    executed = EXECUTED / source.name
    nb = nbformat.read(source, as_version=4)
    text = next(c for c in nb.cells if c.cell_type == "markdown")
    text.source += "\n\nA new sentence."
    edited_text = tmp_path / "text.ipynb"
    nbformat.write(nb, edited_text)
    refreshed = tool["refresh_text"](edited_text, executed)
    assert any(c.source.endswith("A new sentence.") for c in refreshed.cells)
    assert all(
        c.outputs == r.outputs for c, r in zip(
            [c for c in refreshed.cells if c.cell_type == "code"],
            [c for c in nbformat.read(executed, as_version=4).cells if c.cell_type == "code"]))
    code = next(c for c in nb.cells if c.cell_type == "code")
    code.source += "\nx_edited = 1"
    edited_code = tmp_path / "code.ipynb"
    nbformat.write(nb, edited_code)
    with pytest.raises(SystemExit, match="code cells changed"):
        tool["refresh_text"](edited_code, executed)
