"""The paper's two simulation cases and the readings of its open choices, as data.

A *case* (:class:`Case`) is what the paper states: the weights, and whether
the controller's model has the robot's inertia and elastic parameters 10 %
smaller than the plant's (Section 4).  A *reading* (:class:`Reading`) is one
way of filling in what the paper leaves open (docs/errata.md, O1–O3 and
E5):

* ``space``: the tracked output ``y = H(x) x`` of the 6×6 weight ``Q``:
  ``'joint'`` — actuated joint angles and rates ``[q_p, q̇_p]``, with the
  reference of Eqs. (104)–(106) mapped by inverse kinematics and Eq. (38);
  ``'task'`` — the platform pose ``[x_P, y_P, θ135]`` and its rate.
* ``angle_unit``: ``'rad'`` or ``'deg'`` for the angular entries of ``y``
  and ``z`` (degrees multiply their weights by ``(180/π)² ≈ 3283``).
* ``rate_reference``: ``'derivative'`` (the rate entries of ``z`` are the
  time derivative of the reference) or ``'zero'`` (Eq. (107) lists only
  three entries; the rate references are then 0).
* ``initial``: ``'rest'`` (at rest with unloaded springs, ``φ = q_p``) or
  ``'equilibrium'`` (at rest with the springs preloaded against gravity).
* ``I5zz``: the platform's centroidal inertia, never given by the paper;
  ``None`` keeps the plant's documented default.
* ``start``: ``'printed-angles'`` (θ1, θ2, θ3 = 135°, 85°, −90° as printed)
  or ``'printed-pose'`` (the configuration whose pose is the printed
  initial pose (0.2501 m, 0.8729 m, 13.54°); the printed angles give
  (0.2435 m, 0.8823 m, 15.73°) instead; docs/errata.md, E5).

Examples
--------
>>> from sdrectl.paper.cases import CASES, READINGS, DEFAULT_READING
>>> CASES['model-error'].q_position, CASES['model-error'].model_scale
(50000.0, 0.9)
>>> READINGS[DEFAULT_READING].space in ('joint', 'task')
True
"""

from dataclasses import asdict, dataclass, replace
from typing import Any, Optional, Union

import numpy as np

from .._typing import FloatArray
from ..exceptions import SDREArgumentError

__all__ = ["Case", "Reading", "CASES", "READINGS", "DEFAULT_READING",
           "PAPER_RESULTS", "STUDY_READINGS", "get_case", "get_reading",
           "weights"]

DEG = 180.0 / np.pi


@dataclass(frozen=True)
class Case:
    """One simulation case of the paper (Section 4).

    Attributes
    ----------
    name : str
        Key in :data:`CASES`.
    title : str
        Human-readable description.
    q_position : float
        Weight on the three position-like tracked outputs (``Q`` upper block).
    q_rate : float
        Weight on the three rate-like tracked outputs (``Q`` lower block).
    r : float
        Input weight, ``R = r I3``.
    model_scale : float
        Factor applied to the inertia, stiffness and damping parameters of
        the controller's model (1: nominal, 0.9: the model-error case).
    figures : tuple of int
        Numbers of the paper's figures for x_P, y_P, θ135, deflections and
        torques.
    """

    name: str
    title: str
    q_position: float
    q_rate: float = 1.0
    r: float = 1.0
    model_scale: float = 1.0
    figures: tuple[int, ...] = ()

    def as_dict(self) -> dict[str, Any]:
        """The case as a JSON-ready ``dict``."""
        return asdict(self)


@dataclass(frozen=True)
class Reading:
    """One interpretation of the paper's open choices (module docstring).

    Attributes
    ----------
    name : str
        Key in :data:`READINGS`.
    space : {'joint', 'task'}
    angle_unit : {'rad', 'deg'}
    rate_reference : {'derivative', 'zero'}
    initial : {'rest', 'equilibrium'}
    start : {'printed-angles', 'printed-pose'}
    I5zz : float or None
        Platform inertia, kg m²; None: the plant's default.
    q_scale : float
        Factor on the whole of ``Q`` (1: as printed).  Used by the study to
        show how the figures scale with the weight, not as a reading of
        the paper.
    description : str
    """

    name: str
    space: str = "joint"
    angle_unit: str = "rad"
    rate_reference: str = "derivative"
    initial: str = "rest"
    start: str = "printed-angles"
    I5zz: Optional[float] = None
    q_scale: float = 1.0
    description: str = ""

    def __post_init__(self) -> None:
        for attr, allowed in (("space", ("joint", "task")),
                              ("angle_unit", ("rad", "deg")),
                              ("rate_reference", ("derivative", "zero")),
                              ("initial", ("rest", "equilibrium")),
                              ("start", ("printed-angles", "printed-pose"))):
            if getattr(self, attr) not in allowed:
                raise SDREArgumentError(
                    f"Reading.{attr} must be one of {allowed}; received "
                    f"{getattr(self, attr)!r}")

    def output_scale(self) -> FloatArray:
        """Factor on each of the six tracked outputs (degrees on angles).

        Examples
        --------
        >>> from sdrectl.paper.cases import Reading
        >>> Reading('r', space='task', angle_unit='deg').output_scale().round(2)
        array([ 1. ,  1. , 57.3,  1. ,  1. , 57.3])
        """
        scale = np.ones(6)
        if self.angle_unit == "deg":
            angular = [0, 1, 2, 3, 4, 5] if self.space == "joint" else [2, 5]
            scale[angular] = DEG
        return scale

    def with_(self, **changes: Any) -> "Reading":
        """Copy with some fields changed (and a derived name if none given)."""
        if "name" not in changes:
            tag = ",".join(f"{k}={v}" for k, v in changes.items())
            changes["name"] = f"{self.name}[{tag}]"
        return replace(self, **changes)

    def as_dict(self) -> dict[str, Any]:
        """The reading as a JSON-ready ``dict``."""
        return asdict(self)


CASES = {
    "nominal": Case(
        "nominal", "Nominal model, Q = diag(3e4 I3, I3), R = I3",
        q_position=3e4, figures=(2, 3, 4, 5, 6)),
    "model-error": Case(
        "model-error",
        "Model with inertia, stiffness and damping 10 % smaller, "
        "Q = diag(5e4 I3, I3), R = I3",
        q_position=5e4, model_scale=0.9, figures=(7, 8, 9, 10, 11)),
}

# The paper's printed results (Section 4; docs/errata.md, R).  Errors are
# e = z - y (Eq. (47)); the printed signs are kept.  Orientation in degrees.
PAPER_RESULTS = {
    "nominal": {
        "max_error_after_settling": {"x": 6.4148e-4, "y": -1.0342e-3,
                                     "orientation_deg": 0.0421},
        "final_error": {"x": -5.5811e-5, "y": -4.8338e-4,
                        "orientation_deg": 7.4787e-3},
        "peak_startup_torque": 70.0,
    },
    "model-error": {
        "max_error_after_settling": {"x": 5.5602e-4, "y": -1.5532e-3,
                                     "orientation_deg": 0.0742},
        "final_error": {"x": -7.5572e-5, "y": -1.0111e-3,
                        "orientation_deg": 0.057},
        "peak_startup_torque": 80.0,
    },
}

READINGS = {
    "joint-rad": Reading(
        "joint-rad", "joint", "rad",
        description="y = [q_p, dq_p] in rad, rad/s; z from inverse "
                    "kinematics and Eq. (38)"),
    "joint-deg": Reading(
        "joint-deg", "joint", "deg",
        description="y = [q_p, dq_p] in deg, deg/s"),
    "task-rad": Reading(
        "task-rad", "task", "rad",
        description="y = [x_P, y_P, th135, rates] in m, rad; H(x) the SDC "
                    "factorisation closest to the output Jacobian"),
    "task-deg": Reading(
        "task-deg", "task", "deg",
        description="y = [x_P, y_P, th135, rates] in m, deg"),
}

DEFAULT_READING = "joint-rad"
"""Reading used by ``sdrectl reproduce`` (chosen by the interpretation study,
see ``docs/reproduction.md``)."""

# Sensitivity variants run by the study around every main reading.
STUDY_VARIANTS = (
    {"initial": "equilibrium"},
    {"rate_reference": "zero"},
    {"start": "printed-pose"},
)
STUDY_READINGS = tuple(READINGS)


def get_case(name: Union[str, Case]) -> Case:
    """Look a case up by name, with a clear error on an unknown one.

    Examples
    --------
    >>> from sdrectl.paper.cases import get_case
    >>> get_case('nominal').q_position
    30000.0
    """
    if isinstance(name, Case):
        return name
    try:
        return CASES[name]
    except KeyError:
        raise SDREArgumentError(
            f"unknown case {name!r}; choose one of {sorted(CASES)}") from None


def get_reading(name: Union[str, Reading, None] = None) -> Reading:
    """Look a reading up by name (default :data:`DEFAULT_READING`)."""
    if isinstance(name, Reading):
        return name
    name = DEFAULT_READING if name is None else name
    try:
        return READINGS[name]
    except KeyError:
        raise SDREArgumentError(
            f"unknown reading {name!r}; choose one of "
            f"{sorted(READINGS)}") from None


def weights(case: Union[str, Case]) -> tuple[FloatArray, FloatArray]:
    """``Q = diag(q_position I3, q_rate I3)`` and ``R = r I3`` of a case.

    Examples
    --------
    >>> from sdrectl.paper.cases import weights
    >>> Q, R = weights('nominal')
    >>> Q.diagonal().tolist(), R.diagonal().tolist()
    ([30000.0, 30000.0, 30000.0, 1.0, 1.0, 1.0], [1.0, 1.0, 1.0])
    """
    case = get_case(case)
    Q = np.diag([case.q_position] * 3 + [case.q_rate] * 3)
    R = case.r * np.eye(3)
    return Q, R
