"""Stored expected values of the full reproduction (regression reference).

``sdrectl/data/expected_metrics.json`` holds, for the default reading and
the full 10 s horizon, the figures listed in :data:`KEYS` as they were
computed by :func:`sdrectl.paper.run.reproduce`, with the tolerances the
regression test applies.  Regenerate it (after a deliberate change of the
model or the controller) with::

    sdrectl reproduce --out /tmp/full --no-figures
    python -m sdrectl.paper.regression /tmp/full/metrics.json
"""

import json
import os
import sys
from typing import Any, Mapping

__all__ = ["KEYS", "TOLERANCE", "expected_values", "EXPECTED_PATH"]

EXPECTED_PATH = os.path.join(os.path.dirname(__file__), os.pardir, "data",
                             "expected_metrics.json")

_CASE_KEYS = (
    "metrics/settling/t_settle",
    "metrics/initial_error/x", "metrics/initial_error/y",
    "metrics/initial_error/orientation_deg",
    "metrics/max_error_after_settling/x", "metrics/max_error_after_settling/y",
    "metrics/max_error_after_settling/orientation_deg",
    "metrics/final_error/x", "metrics/final_error/y",
    "metrics/final_error/orientation_deg",
    "metrics/steady_state_offset/x", "metrics/steady_state_offset/y",
    "metrics/steady_state_offset/orientation_deg",
    "metrics/peak_startup_torque",
    "metrics/peak_torque/tau1", "metrics/peak_torque/tau2",
    "metrics/peak_torque/tau3",
    "metrics/max_deflection_deg/joint1", "metrics/max_deflection_deg/joint2",
    "metrics/max_deflection_deg/joint3",
    "metrics/stabilizability/held_at_every_step",
    "metrics/stabilizability/riccati_solves",
    "metrics/stabilizability/steps_checked",
    "metrics/stabilizability/controllable_dim_min",
)
KEYS = tuple(f"cases/{case}/{key}" for case in ("nominal", "model-error")
             for key in _CASE_KEYS)
"""Slash-separated paths into metrics.json that the regression test checks."""

TOLERANCE = {"rel": 1e-4, "abs": 1e-9}
"""Relative and absolute tolerance: loose enough for another BLAS, tight
enough to catch any change of the model, the controller or the metrics."""


def _lookup(document, dotted):
    value = document
    for key in dotted.split("/"):
        value = value[key]
    return value


def expected_values(document: Mapping[str, Any]) -> dict[str, Any]:
    """The regression reference built from a metrics.json document.

    Examples
    --------
    >>> from sdrectl.paper.regression import KEYS
    >>> len(KEYS), KEYS[0]
    (48, 'cases/nominal/metrics/settling/t_settle')
    """
    return {
        "description": "expected figures of `sdrectl reproduce` (default "
                       "reading, full horizon); regenerate with "
                       "`python -m sdrectl.paper.regression metrics.json`",
        "settings": {"reading": document["reading"]["name"],
                     "t_final": document["settings"]["t_final"],
                     "method": document["settings"]["method"],
                     "dt": document["settings"]["dt"],
                     "substeps": document["settings"]["substeps"]},
        "tolerance": dict(TOLERANCE),
        "values": {key: _lookup(document, key) for key in KEYS},
    }


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    with open(argv[0]) as fh:
        document = json.load(fh)
    with open(EXPECTED_PATH, "w") as fh:
        json.dump(expected_values(document), fh, indent=2)
        fh.write("\n")
    print(os.path.abspath(EXPECTED_PATH))


if __name__ == "__main__":
    main()
