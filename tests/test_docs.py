"""The documentation: its references resolve and the Sphinx site builds.

* Every test cited in ``docs/errata.md`` exists, so the errata page cannot
  point at a renamed or deleted test.
* No file of the repository refers to notes that are not part of it.
* ``python -m sphinx -W -b html docs <tmp>`` builds the site with warnings
  as errors (the ``docs`` extra installs what it needs), once for all the
  checks of the built site: every tutorial page shows its outputs, the
  reproduction page the figures of ``sdrectl reproduce``, the user guide
  its three figures; no page loads a script from elsewhere (MathJax is
  served by the site); pages without sub-pages have no left sidebar.
* Every image a page refers to exists; every Markdown table row keeps the
  columns of its header.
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
REPRODUCTION_PAGE = "paper"        # docs/paper.md, "Reproduction" in the header
LEAF_PAGES = ["index", "getting_started", "user_guide", "robustness", "performance",
              "robots", "modelling", "changelog", "compare/compare"]


def reproduction_figures():
    import runpy
    return runpy.run_path(str(ROOT / "tools" / "docs_figures.py"))["REPRODUCTION_FIGURES"]


def tutorial_pages_without_outputs(html):
    return [p.name for p in sorted((html / "tutorials").glob("[0-9][0-9]_*.html"))
            if 'class="cell_output' not in p.read_text(encoding="utf-8")]


def images_shown(page):
    return re.findall(r'<img[^>]*src="([^"]+)"', page.read_text(encoding="utf-8"))


def external_scripts(page):
    return re.findall(r'<script[^>]*src="((?:https?:)?//[^"]+)"',
                      page.read_text(encoding="utf-8"))


def primary_sidebar_shown(page):
    """True where the left sidebar is shown on a wide screen."""
    tag = re.search(r'<div[^>]*class="bd-sidebar-primary[^"]*"',
                    page.read_text(encoding="utf-8"))
    return tag is not None and "hide-on-wide" not in tag.group(0)


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    """The site, built once for the tests below (warnings are errors)."""
    html = tmp_path_factory.mktemp("site") / "html"
    out = subprocess.run(
        [sys.executable, "-m", "sphinx", "-W", "--keep-going", "-E", "-q", "-b", "html",
         str(ROOT / "docs"), str(html)],
        cwd=ROOT, capture_output=True, text=True)
    return html, out


@pytest.mark.slow
def test_sphinx_builds_without_warnings(site):
    html, out = site
    assert out.returncode == 0, out.stderr[-5000:]
    for page in ("index", "getting_started", "user_guide", REPRODUCTION_PAGE,
                 "reproduction", "errata", "modelling", "robustness", "performance",
                 "contributing", "changelog", "api/index",
                 "tutorials/04_diagnostics_you_can_trust"):
        assert (html / f"{page}.html").exists(), page


@pytest.mark.slow
def test_every_tutorial_page_shows_its_outputs(site):
    html, _ = site
    pages = sorted((html / "tutorials").glob("[0-9][0-9]_*.html"))
    assert len(pages) == len(list((ROOT / "tutorials").glob("[0-9][0-9]_*.ipynb")))
    assert tutorial_pages_without_outputs(html) == []


@pytest.mark.slow
def test_the_reproduction_page_shows_the_figures_of_sdrectl_reproduce(site):
    html, _ = site
    shown = [Path(src).name for src in images_shown(html / f"{REPRODUCTION_PAGE}.html")]
    assert set(reproduction_figures()) <= set(shown)
    assert all((html / "_images" / name).exists() for name in shown)


@pytest.mark.slow
def test_the_user_guide_shows_one_figure_per_concept(site):
    html, _ = site
    shown = {Path(src).name for src in images_shown(html / "user_guide.html")}
    assert {"sdre_loop.png", "integral_action.png",
            "fig_nominal_diagnostics.png"} <= shown


@pytest.mark.slow
def test_the_site_works_offline(site):
    html, _ = site
    pages = sorted(html.rglob("*.html"))
    assert [(p.name, s) for p in pages for s in external_scripts(p)] == []
    assert (html / "_static" / "mathjax" / "tex-chtml.js").exists()
    assert 'src="_static/mathjax/tex-chtml.js"' in (html / "user_guide.html").read_text(
        encoding="utf-8")


@pytest.mark.slow
def test_leaf_pages_have_no_left_sidebar(site):
    html, _ = site
    assert [p for p in LEAF_PAGES if primary_sidebar_shown(html / f"{p}.html")] == []
    assert primary_sidebar_shown(html / "tutorials.html")      # it has sub-pages


def test_the_site_checks_detect_what_they_look_for(tmp_path):
    (tmp_path / "tutorials").mkdir()
    (tmp_path / "tutorials" / "01_a.html").write_text('<div class="cell docutils">')
    (tmp_path / "tutorials" / "02_b.html").write_text('<div class="cell_output docutils">')
    assert tutorial_pages_without_outputs(tmp_path) == ["01_a.html"]
    page = tmp_path / "p.html"
    page.write_text('<script src="https://cdn.example/tex.js"></script>'
                    '<script src="_static/x.js"></script><img alt="a" src="_images/f.png"/>'
                    '<div id="s" class="bd-sidebar-primary bd-sidebar">')
    assert external_scripts(page) == ["https://cdn.example/tex.js"]
    assert images_shown(page) == ["_images/f.png"] and primary_sidebar_shown(page)


def test_every_image_a_page_refers_to_exists():
    pages = sorted((ROOT / "docs").rglob("*.md")) + [ROOT / "README.md", ROOT / "CONTRIBUTING.md"]
    missing = [(str(p.relative_to(ROOT)), src) for p in pages if "_build" not in p.parts
               for src in re.findall(r"!\[[^\]]*\]\(([^)]+)\)", p.read_text(encoding="utf-8"))
               if "://" not in src and not (p.parent / src).exists()]
    assert missing == []


def test_the_reproduction_figures_are_those_sdrectl_reproduce_writes():
    """Each committed figure has the name ``save_case_figures`` gives it, so
    ``tools/docs_figures.py reproduction`` copies it from a fresh run."""
    from sdrectl.paper.cases import CASES
    from sdrectl.paper.figures import FIGURE_KINDS
    written = {f"fig{n:02d}_{case.name}_{kind}.png"
               for case in CASES.values() for n, kind in zip(case.figures, FIGURE_KINDS)}
    written |= {f"fig_{case.name}_{kind}.png" for case in CASES.values()
                for kind in ("errors", "diagnostics")}
    figures = reproduction_figures()
    assert set(figures) <= written
    assert all((ROOT / "docs" / "images" / "reproduction" / f).exists() for f in figures)
    page = (ROOT / "docs" / f"{REPRODUCTION_PAGE}.md").read_text(encoding="utf-8")
    assert all(f"images/reproduction/{f}" in page for f in figures)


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
    text = (ROOT / "docs" / "compare" / "compare.md").read_text(encoding="utf-8")
    failed = [row for row in text.splitlines() if row.startswith("|") and "failed:" in row]
    assert failed and all(cells(row) == 2 for row in failed), failed


def test_a_split_table_row_is_detected():
    text = "| a | b |\n|---|---|\n| x | failed: max|psi| = 1 |\n"
    assert table_rows_wider_than_header(text) == ["| x | failed: max|psi| = 1 |"]
    assert table_rows_wider_than_header(text.replace("max|psi|", r"max\|psi\|")) == []
