"""Project-wide pytest configuration.

* Tutorial notebooks read ``SDRECTL_QUICK`` and shorten their horizons when
  it is ``'1'``; the suite sets it here, before nbmake starts any kernel, so
  that ``python -m pytest`` runs every notebook top to bottom in quick mode.
  Run a notebook in Jupyter to get its full version.
* The SDRE loops solve many small (12 x 12) Riccati equations; threaded
  OpenBLAS makes those 3-10x slower on a 2-core machine, so the suite (and
  the notebook kernels it starts) runs BLAS single-threaded.  This must be
  set before numpy is first imported.
"""

import os

os.environ.setdefault("SDRECTL_QUICK", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("MPLBACKEND", "Agg")

import matplotlib  # noqa: E402

matplotlib.use("Agg")

# The tutorials' jupytext scripts (tutorials/NN_*.py) are the notebooks'
# sources, not modules: --doctest-modules would import them and run the
# notebooks a second time.  nbmake runs the .ipynb files.
collect_ignore_glob = ["tutorials/*.py"]

# Notebooks that need an optional extra: where its module is missing (the
# suite's first CI stage), they are skipped with the reason in the report,
# never failed and never silently dropped; where it is installed they run.
OPTIONAL_NOTEBOOKS = {
    "08_your_robot_from_a_urdf.ipynb": ("pinocchio", "the 'robots' extra"),
}


def pytest_collection_modifyitems(config, items):
    import importlib.util

    import pytest

    for item in items:
        need = OPTIONAL_NOTEBOOKS.get(item.path.name)
        if need and item.path.suffix == ".ipynb" \
                and importlib.util.find_spec(need[0]) is None:
            item.add_marker(pytest.mark.skip(
                reason=f"{item.path.name} needs {need[0]} ({need[1]}: "
                       f"pip install -e '.[robots]')"))
