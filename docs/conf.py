"""Sphinx configuration of the sdrectl documentation.

Build with ``python -m sphinx -W -b html docs docs/_build/html`` after
``python -m pip install -e ".[docs]"``.

* The tutorials are rendered from their executed copies,
  ``docs/tutorials/NN_*.ipynb``, with their outputs and plots; the build
  does not execute them (``nb_execution_mode = "off"``; the test suite
  already runs each tutorial once).  ``python tools/execute_tutorials.py``
  writes the copies, and ``tests/test_tutorials.py`` fails while a copy's
  cells differ from its tutorial, so published outputs cannot go stale
  silently.  (Stored outputs rather than myst-nb's ``cache`` mode: the
  site shows the full versions, not the quick ones, and CI's build of the
  site does not execute every notebook a second time.)
* The maths is typeset by MathJax 3 served from the site itself
  (``sphinx-mathjax-offline`` copies it into ``_static/mathjax``), so the
  site works offline; it never loads a script from a CDN.
"""

import os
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
    # MathJax from the site's own _static/ instead of a CDN (sets mathjax_path)
    "sphinx-mathjax-offline",
    "numpydoc",
    "myst_nb",
]

source_suffix = {".rst": "restructuredtext", ".md": "myst-nb", ".ipynb": "myst-nb"}
exclude_patterns = ["_build", "**.ipynb_checkpoints", "Thumbs.db", ".DS_Store"]
templates_path = ["_templates"]

# --- tutorials: their executed copies in docs/tutorials/, never executed here --
nb_execution_mode = "off"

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
    # the header holds this many top-level pages, the rest go under "More":
    # with the short titles of index.md's toctree it stays on one row
    "header_links_before_dropdown": 6,
}
# Pages without sub-pages get no left sidebar: it would only hold an empty
# "Section Navigation" box and take 230 px from wide tables.
LEAF_PAGES = ["index", "getting_started", "user_guide", "modelling", "robots",
              "estimation", "autosdc", "sensing",
              "robustness", "performance", "contributing", "changelog",
              "compare/compare"]
html_sidebars = {page: [] for page in LEAF_PAGES}
html_static_path = ["_static"]
# long code lines in the tutorials wrap instead of being cut off
html_css_files = ["sdrectl.css"]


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
