"""Joining a plant, an estimator and a state-feedback block.

:func:`closed_loop_with_estimator` is the wiring of
:func:`sdrectl.create_sdre_iosystem` with ``estimator=`` (re-exported by
:mod:`sdrectl.estimator`).  It lives below both :mod:`sdrectl.controllers`
and :mod:`sdrectl.estimator`, so that neither imports the other back.
"""

from typing import Optional

import control as ct

from .exceptions import SDREArgumentError
from .interconnect import interconnect

__all__ = ["closed_loop_with_estimator"]


def closed_loop_with_estimator(plant: ct.InputOutputSystem,
                               ctrl: ct.InputOutputSystem,
                               estimator: ct.InputOutputSystem, nstates: int,
                               name: Optional[str] = None
                               ) -> ct.InputOutputSystem:
    """Join a plant, an estimator and a state-feedback block, as
    :func:`control.create_statefbk_iosystem` does with ``estimator=``.

    The controller's last `nstates` inputs (its state inputs) are renamed
    to the estimator's outputs, so that it reads the estimates; every input
    of the estimator must be a plant output (a measurement) or a
    controller output (a control).  The closed loop's states are the
    plant's, the estimator's, then the controller's (its integrators); its
    inputs are the controller's exogenous inputs and any unconnected
    input; its outputs the plant's outputs, then the controls.  Used by
    :func:`sdrectl.create_sdre_iosystem`; the estimator may be an
    :class:`SDREEstimator` or :func:`control.create_estimator_iosystem`'s.

    Raises
    ------
    SDREArgumentError
        If the estimator's timebase is not the plant's, its number of
        outputs is not `nstates`, or one of its inputs is neither a plant
        output nor a controller output.
    """
    if not isinstance(estimator, ct.InputOutputSystem):
        raise SDREArgumentError(
            "estimator must be an I/O system (sdrectl.sdre_estimator or "
            "control.create_estimator_iosystem); received "
            f"{type(estimator).__name__}")
    discrete = ct.isdtime(plant, strict=True)
    if discrete != ct.isdtime(estimator, strict=True) or (
            discrete and estimator.dt != plant.dt):
        raise SDREArgumentError(
            f"estimator {estimator.name!r} has dt={estimator.dt!r} but the "
            f"simulated plant {plant.name!r} has dt={plant.dt!r}: a "
            + ("continuous estimator cannot be joined to a discrete plant; "
               "build the estimator on the discrete model (sdrectl."
               "discretize(model, dt)) or on a discrete-time SDRESystem"
               if discrete else "discrete estimator needs a discrete plant "
               "with the same sample time (create_sdre_iosystem's dt=)"))
    if estimator.noutputs != nstates:
        raise SDREArgumentError(
            f"estimator {estimator.name!r} must output the {nstates} state "
            f"estimates the controller reads; it has {estimator.noutputs} "
            f"outputs {estimator.output_labels}")
    known = set(plant.output_labels) | set(ctrl.output_labels)
    unknown = [s for s in estimator.input_labels if s not in known]
    if unknown:
        raise SDREArgumentError(
            f"estimator {estimator.name!r} inputs {unknown} are neither "
            f"outputs of the plant {plant.name!r} "
            f"({list(plant.output_labels)}) nor controls "
            f"({list(ctrl.output_labels)}); name its inputs like the "
            "plant's signals (measurement_labels=, control_labels=)")
    exogenous = list(ctrl.input_labels[:ctrl.ninputs - nstates])
    ctrl.update_names(inputs=exogenous + list(estimator.output_labels))
    return interconnect(
        [plant, estimator, ctrl], inputs=exogenous or None, add_unused=True,
        outputs=list(plant.output_labels) + list(ctrl.output_labels),
        name=name or f"{plant.name}_{ctrl.name}")
