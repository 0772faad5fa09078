"""Sphinx configuration of the sdrectl documentation.

Build with ``python -m sphinx -W -b html docs docs/_build/html`` after
``python -m pip install -e ".[docs]"``.  The tutorial notebooks are rendered
from ``tutorials/`` as committed, without executing them
(``nb_execution_mode = "off"``): they are executed by the test suite.
"""

import os
import shutil
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(ROOT))
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("MPLBACKEND", "Agg")

import sdrectl  # noqa: E402

project = "sdrectl"
author = "sdrectl developers"
copyright = "2026, sdrectl developers"
release = sdrectl.__version__
version = release

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
    "numpydoc",
    "myst_nb",
]

source_suffix = {".rst": "restructuredtext", ".md": "myst-nb", ".ipynb": "myst-nb"}
exclude_patterns = ["_build", "**.ipynb_checkpoints", "Thumbs.db", ".DS_Store"]
templates_path = ["_templates"]

# --- tutorials: rendered as committed (no outputs), never executed here ---------
nb_execution_mode = "off"
TUTORIALS = HERE / "tutorials"


def _copy_tutorials():
    """Copy ``tutorials/NN_*.ipynb`` into the source tree (git-ignored):
    Sphinx only reads documents below its source directory."""
    TUTORIALS.mkdir(exist_ok=True)
    for stale in TUTORIALS.glob("*.ipynb"):
        stale.unlink()
    for nb in sorted((ROOT / "tutorials").glob("[0-9][0-9]_*.ipynb")):
        shutil.copy2(nb, TUTORIALS / nb.name)


_copy_tutorials()

# --- MyST -------------------------------------------------------------------
myst_enable_extensions = ["dollarmath", "amsmath", "colon_fence"]
myst_heading_anchors = 3

# --- API reference ------------------------------------------------------------
autosummary_generate = True
autosummary_imported_members = True
autodoc_default_options = {"members": False}
autodoc_typehints = "none"
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
numpydoc_xref_param_type = False
numpydoc_validation_checks = set()

# --- HTML ---------------------------------------------------------------------
html_theme = "pydata_sphinx_theme"
html_title = f"sdrectl {release}"
html_theme_options = {
    "navigation_with_keys": False,
    "show_toc_level": 2,
    "secondary_sidebar_items": ["page-toc"],
}
html_static_path = []


# --- data without a docstring of its own ----------------------------------------
def _drop_type_docstrings(app, what, name, obj, options, lines):
    """A constant documented without a ``#:`` comment or docstring gets the
    docstring of its *type* (``float``, ``dict``, ``ndarray``...); drop it."""
    import inspect
    if what in ("data", "attribute") and lines:
        own = inspect.cleandoc(type(obj).__doc__ or "")
        if own and "\n".join(lines).strip() == own.strip():
            lines.clear()


def setup(app):
    # before numpydoc (priority 500) reformats the docstring
    app.connect("autodoc-process-docstring", _drop_type_docstrings, priority=100)
