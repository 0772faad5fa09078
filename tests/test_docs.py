"""The documentation: its references resolve and the Sphinx site builds.

* Every test cited in ``docs/errata.md`` exists, so the errata page cannot
  point at a renamed or deleted test.
* No file of the repository refers to notes that are not part of it.
* ``python -m sphinx -W -b html docs <tmp>`` builds the site with warnings
  as errors (the ``docs`` extra installs what it needs).
"""

import ast
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
ERRATA = ROOT / "docs" / "errata.md"
NODE_ID = re.compile(r"`(tests/test_\w+\.py)::(\w+)`")


def defined_tests(path):
    tree = ast.parse(path.read_text(encoding="utf-8"))
    return {node.name for node in ast.walk(tree)
            if isinstance(node, ast.FunctionDef) and node.name.startswith("test_")}


def cited_tests(text):
    return sorted(set(NODE_ID.findall(text)))


def missing_tests(text):
    return [f"{f}::{name}" for f, name in cited_tests(text)
            if not (ROOT / f).exists() or name not in defined_tests(ROOT / f)]


def test_errata_cite_tests():
    assert len(cited_tests(ERRATA.read_text(encoding="utf-8"))) >= 20


def test_every_test_cited_by_the_errata_exists():
    assert missing_tests(ERRATA.read_text(encoding="utf-8")) == []


def test_a_renamed_test_is_detected():
    text = "see `tests/test_rrr2.py::test_printed_damping_is_without_r_squared` " \
           "and `tests/test_rrr2.py::test_no_such_test`"
    assert missing_tests(text) == ["tests/test_rrr2.py::test_no_such_test"]


@pytest.mark.parametrize("label", ["E1", "E2", "E3", "E4", "E5", "O1", "O2", "O3",
                                   "O4", "O5", "N1", "R"])
def test_errata_sections_exist(label):
    assert re.search(rf"^## {label} ", ERRATA.read_text(encoding="utf-8"), re.M)


def _repository_text_files():
    out = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True,
                         text=True, check=True).stdout.split()
    return [ROOT / f for f in out
            if f.endswith((".py", ".md", ".ipynb", ".toml", ".cff", ".txt", ".rst"))
            and f != "tests/test_docs.py"]


def test_no_reference_to_notes_outside_the_repository():
    if not (ROOT / ".git").exists():
        pytest.skip("not a git checkout: the file list comes from git ls-files")
    offenders = [str(p.relative_to(ROOT)) for p in _repository_text_files()
                 if p.exists() and re.search(r"READING[-_ ]NOTES|\.\./shared",
                                             p.read_text(encoding="utf-8"))]
    assert offenders == [], "cite docs/errata.md instead"


# ------------------------------------------------------------ API reference
API = ROOT / "docs" / "api"


def documented_entries():
    """``(module, name)`` of every autosummary entry of docs/api/*.rst."""
    entries, module, in_summary = [], None, False
    for rst in sorted(API.glob("*.rst")):
        for line in rst.read_text(encoding="utf-8").splitlines():
            if line.startswith(".. currentmodule::"):
                module, in_summary = line.split("::")[1].strip(), False
            elif line.startswith(".. autosummary::"):
                in_summary = True
            elif in_summary and line.startswith("   ") and not line.strip().startswith(":"):
                if line.strip():
                    entries.append((module, line.strip()))
            elif line.strip() and not line.startswith(" "):
                in_summary = False
    return entries


def public_modules():
    import importlib
    import pkgutil
    import sdrectl
    names = [m.name for m in pkgutil.walk_packages(sdrectl.__path__, "sdrectl.")
             if not any(part.startswith("_") for part in m.name.split("."))]
    return [importlib.import_module(n) for n in names]


def undocumented_names():
    import importlib
    documented = {}
    for module, name in documented_entries():
        obj = getattr(importlib.import_module(module), name)
        documented.setdefault(name, []).append(obj)
    missing = []
    for mod in public_modules():
        for name in getattr(mod, "__all__", []):
            obj = getattr(mod, name)
            if not any(o is obj for o in documented.get(name, [])):
                missing.append(f"{mod.__name__}.{name}")
    return missing


def test_api_reference_lists_every_public_name():
    assert undocumented_names() == [], \
        "add these names to an autosummary list in docs/api/*.rst"


def test_a_missing_api_entry_is_detected(monkeypatch):
    entries = [e for e in documented_entries() if e[1] != "pbh_margins"]
    monkeypatch.setattr(sys.modules[__name__], "documented_entries", lambda: entries)
    assert "sdrectl.diagnostics.pbh_margins" in undocumented_names()


def test_api_entries_resolve():
    import importlib
    entries = documented_entries()
    assert len(entries) > 100
    for module, name in entries:
        assert hasattr(importlib.import_module(module), name), f"{module}.{name}"


# ------------------------------------------------------------ the site
@pytest.mark.slow
def test_sphinx_builds_without_warnings(tmp_path):
    out = subprocess.run(
        [sys.executable, "-m", "sphinx", "-W", "--keep-going", "-E", "-q", "-b", "html",
         str(ROOT / "docs"), str(tmp_path / "html")],
        cwd=ROOT, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr[-5000:]
    for page in ("index", "getting_started", "user_guide", "reproduction", "errata",
                 "modelling", "changelog", "api/index", "tutorials/04_diagnostics_you_can_trust"):
        assert (tmp_path / "html" / f"{page}.html").exists(), page


def test_test_extra_installs_what_the_docs_build_needs():
    tomllib = pytest.importorskip("tomllib", reason="Python 3.11+ reads TOML")
    extras = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))[
        "project"]["optional-dependencies"]
    assert set(extras["docs"]) <= set(extras["test"]) or "sdrectl[docs]" in extras["test"]


# ------------------------------------------------------------ page tables
def table_rows_wider_than_header(text):
    """Rows of the Markdown tables in `text` with more cells than their
    header (an unescaped | in a cell splits it)."""
    bad, header = [], None
    for line in text.splitlines():
        if not line.startswith("|"):
            header = None
            continue
        if header is None:
            header = cells(line)
        elif cells(line) > header:
            bad.append(line[:80])
    return bad


def test_tables_of_the_pages_keep_their_columns():
    pages = sorted((ROOT / "docs").rglob("*.md")) + [ROOT / "README.md"]
    bad = {str(p.relative_to(ROOT)): rows for p in pages
           if "_build" not in p.parts
           and (rows := table_rows_wider_than_header(p.read_text(encoding="utf-8")))}
    assert bad == {}


def cells(row):
    return len(re.findall(r"(?<!\\)\|", row)) - 1


def test_a_failed_controller_is_one_cell_of_the_compare_table():
    """``sdrectl compare`` writes a failed run as its label and one cell with
    the error, whose own | (``max|psi|``) must not split the row."""
    from sdrectl.paper.compare import _cell
    assert cells("| x | " + _cell("failed: max|psi| = 1") + " |") == 2
    text = (ROOT / "docs" / "compare" / "compare.md").read_text(encoding="utf-8")
    failed = [row for row in text.splitlines() if row.startswith("|") and "failed:" in row]
    assert failed and all(cells(row) == 2 for row in failed), failed


def test_a_split_table_row_is_detected():
    text = "| a | b |\n|---|---|\n| x | failed: max|psi| = 1 |\n"
    assert table_rows_wider_than_header(text) == ["| x | failed: max|psi| = 1 |"]
    assert table_rows_wider_than_header(text.replace("max|psi|", r"max\|psi\|")) == []
