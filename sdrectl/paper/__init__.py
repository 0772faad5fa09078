"""Reproduction of the paper's Section 4: the elastic 2-RRR tracking SDRE loop.

The paper is S. Kılıçaslan, "Tracking control of elastic joint parallel
robots via state-dependent Riccati equation", *Turkish Journal of Electrical
Engineering & Computer Sciences* 23 (2015) 522–538, doi:10.3906/elk-1301-170
(https://doi.org/10.3906/elk-1301-170).  Equation numbers in sdrectl's
docstrings are the paper's; where the printed equations are wrong or
incomplete, sdrectl follows the documentation's *Errata* page
(``docs/errata.md``).

Modules
-------
reference
    Eqs. (104)–(107) and their derivatives; the reference as a block; the
    joint trajectory and the feedforward (x_d, u_d) along it.
cases
    The paper's two cases and the readings of its open choices, as data.
loop
    The closed loop ``reference -> sdre_tracker <- plant`` by
    ``ct.interconnect`` and its simulation (RK4 sample-and-hold or adaptive).
metrics, report, figures
    Figures of merit, metrics.json and the comparison table, PNG figures.
run
    :func:`reproduce`, the function behind ``sdrectl reproduce``.
study, document
    The interpretation study and ``docs/reproduction.md``.
regression
    The stored expected values of the full run.

Examples
--------
>>> from sdrectl.paper import simulate
>>> run = simulate('nominal', t_final=0.02)
>>> run.nsolves, run.u.shape
(3, (3, 3))
"""

from .cases import (CASES, DEFAULT_READING, PAPER_RESULTS,  # noqa: F401
                    READINGS, Case, Reading, get_case, get_reading, weights)
from .loop import (DEFAULT_T_FINAL, PAPER_DT, SimulationResult,  # noqa: F401
                   build_loop, make_model, make_plant, simulate)
from .metrics import compute_metrics  # noqa: F401
from .reference import (paper_feedforward,  # noqa: F401
                        paper_joint_trajectory, reference_block,
                        reference_pose, reference_rate)
from .run import reproduce, run_case  # noqa: F401

__all__ = ["CASES", "READINGS", "DEFAULT_READING", "PAPER_RESULTS", "Case",
           "Reading", "get_case", "get_reading", "weights", "build_loop",
           "make_model", "make_plant", "simulate", "SimulationResult",
           "compute_metrics", "paper_feedforward", "paper_joint_trajectory",
           "reference_block", "reference_pose",
           "reference_rate", "reproduce", "run_case", "PAPER_DT",
           "DEFAULT_T_FINAL"]
