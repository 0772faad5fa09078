"""Project-wide pytest configuration.

Tutorial notebooks read ``SDRECTL_QUICK`` and shorten their horizons when it
is ``'1'``; the suite sets it here, before nbmake starts any kernel, so that
``python -m pytest`` runs every notebook top to bottom in quick mode.  Run a
notebook in Jupyter to get its full version.
"""

import os

import matplotlib

os.environ.setdefault("SDRECTL_QUICK", "1")
os.environ.setdefault("MPLBACKEND", "Agg")
matplotlib.use("Agg")
