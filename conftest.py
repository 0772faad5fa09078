"""Project-wide pytest configuration.

* Tutorial notebooks read ``SDRECTL_QUICK`` and shorten their horizons when
  it is ``'1'``; the suite sets it here, before nbmake starts any kernel, so
  that ``python -m pytest`` runs every notebook top to bottom in quick mode.
  Run a notebook in Jupyter to get its full version.
* The SDRE loops solve many small (12 x 12) Riccati equations; threaded
  OpenBLAS makes those 3-10x slower on a 2-core machine, so the suite (and
  the notebook kernels it starts) runs BLAS single-threaded.  This must be
  set before numpy is first imported.
* ``--doctest-modules`` imports every module of ``sdrectl``.  The modules of
  the compiled fast path import numba at their top, so where the ``fast``
  extra is not installed they are not collected; the run says so in its
  header and its closing summary (``.ci/run`` installs the extras and runs
  what they enable in its second stage).
"""

import importlib.util
import os
import pathlib
import re

os.environ.setdefault("SDRECTL_QUICK", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("MPLBACKEND", "Agg")

import matplotlib  # noqa: E402

matplotlib.use("Agg")

# The tutorials' jupytext scripts (tutorials/NN_*.py) are the notebooks'
# sources, not modules: --doctest-modules would import them and run the
# notebooks a second time.  nbmake runs the .ipynb files.
collect_ignore_glob = ["tutorials/*.py"]

# The optional packages some modules import at import time, and the extra
# that provides each: those modules are found by their top-level import line.
EXTRAS = {"numba": "fast", "pinocchio": "robots"}
ROOT = pathlib.Path(__file__).resolve().parent


def _importing(module):
    pattern = re.compile(rf"^(import|from) {module}\b", re.M)
    return sorted(str(path.relative_to(ROOT))
                  for path in (ROOT / "sdrectl").rglob("*.py")
                  if pattern.search(path.read_text(encoding="utf-8")))


NEEDS_EXTRA = {module: (extra, _importing(module)) for module, extra in EXTRAS.items()}
MISSING_EXTRAS = {module: extra for module, extra in EXTRAS.items()
                  if importlib.util.find_spec(module) is None}
collect_ignore = [path for module in MISSING_EXTRAS
                  for path in NEEDS_EXTRA[module][1]]


def _missing_extras_line():
    def one(module, extra):
        files = NEEDS_EXTRA[module][1]
        what = (f"{', '.join(files)} not collected, and the tests that need it "
                "skipped" if files else "the tests and notebooks that need it "
                "skipped")
        return (f"{module} missing: {what} (python -m pip install -e "
                f"\".[{extra}]\" adds them)")
    return "; ".join(one(module, extra) for module, extra in MISSING_EXTRAS.items())


def pytest_report_header(config):
    if MISSING_EXTRAS:
        return "optional extras: " + _missing_extras_line()
    return None


def pytest_terminal_summary(terminalreporter):
    if MISSING_EXTRAS:
        terminalreporter.write_line("optional extras: " + _missing_extras_line())


# Notebooks that need an optional extra: where its module is missing (the
# suite's first CI stage), they are skipped with the reason in the report,
# never failed and never silently dropped; where it is installed they run.
OPTIONAL_NOTEBOOKS = {"08_your_robot_from_a_urdf.ipynb": "pinocchio"}


def pytest_collection_modifyitems(config, items):
    import pytest

    for item in items:
        module = OPTIONAL_NOTEBOOKS.get(item.path.name)
        if item.path.suffix == ".ipynb" and module in MISSING_EXTRAS:
            extra = MISSING_EXTRAS[module]
            item.add_marker(pytest.mark.skip(
                reason=f"{item.path.name} needs {module} (the {extra!r} extra: "
                       f"python -m pip install -e \".[{extra}]\")"))
