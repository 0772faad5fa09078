"""sdrectl: State-Dependent Riccati Equation control on top of python-control.

The package extends python-control with

* :class:`SDRESystem` / :func:`sdresys`: nonlinear systems in
  state-dependent coefficient form ``xdot = A(x) x + B(x) u``;
* :func:`care` / :func:`dare`: verified Riccati solvers (SLICOT first);
* :func:`sdre_regulator`, :func:`sdre_tracker`,
  :func:`create_sdre_iosystem`: SDRE controllers as I/O blocks;
* :mod:`sdrectl.diagnostics`: pointwise controllability, stabilizability
  and detectability tests, logged during simulations;
* :func:`discretize`: the paper's RK4 sample-and-hold plant;
* :mod:`sdrectl.plants`: the elastic-joint parallel robot of the paper.
"""

from .exceptions import *  # noqa: F401,F403
from .system import SDC, SDRESystem, sdresys  # noqa: F401
from .riccati import RiccatiSolution, care, dare  # noqa: F401
from .diagnostics import PointwiseDiagnostics  # noqa: F401
from .log import ControllerLog, DiagnosticsLog  # noqa: F401
from .controllers import (SDREController, create_sdre_iosystem,  # noqa: F401
                          sdre_regulator, sdre_tracker)
from .discretize import discretize  # noqa: F401

__version__ = "0.1.0"
