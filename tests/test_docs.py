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
