"""Fixed-step discretization of continuous-time plants.

python-control cannot interconnect continuous- and discrete-time blocks.
The paper integrates its robot with fourth-order Runge-Kutta at a 0.01 s
step and holds the control between samples; :func:`discretize` turns a
continuous plant into the discrete-time system that does exactly that, so
it can be joined with a discrete-time SDRE block by ``ct.interconnect``.
"""

import numpy as np
import control as ct

from .exceptions import SDREArgumentError

__all__ = ["discretize", "INTEGRATORS"]


def _euler(f, t, x, h):
    return x + h * f(t, x)


def _heun(f, t, x, h):
    k1 = f(t, x)
    k2 = f(t + h, x + h * k1)
    return x + 0.5 * h * (k1 + k2)


def _rk4(f, t, x, h):
    k1 = f(t, x)
    k2 = f(t + 0.5 * h, x + 0.5 * h * k1)
    k3 = f(t + 0.5 * h, x + 0.5 * h * k2)
    k4 = f(t + h, x + h * k3)
    return x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


INTEGRATORS = {"euler": _euler, "heun": _heun, "rk4": _rk4}


def discretize(plant, dt, method="rk4", substeps=1, name=None):
    """Zero-order-hold discretization of a continuous-time I/O system.

    The input is held constant over each sample interval of length `dt`,
    and the state is advanced by `substeps` steps of a fixed-step
    integrator.  ``discretize(plant, 0.01, 'rk4')`` is the paper's
    simulation scheme (Section 4).

    Parameters
    ----------
    plant : control.NonlinearIOSystem
        Continuous-time system (for example an :class:`sdrectl.SDRESystem`).
    dt : float
        Sampling period in seconds, ``dt > 0``.
    method : {'rk4', 'heun', 'euler'}, optional
        Integrator; default ``'rk4'``.
    substeps : int, optional
        Integrator steps per sample (``h = dt / substeps``); default 1.
    name : str, optional
        Name of the new system; default ``plant.name + '$discretized'``.

    Returns
    -------
    control.NonlinearIOSystem
        Discrete-time system with timebase `dt` and the plant's signal names
        and parameters.  Its attribute ``continuous`` is the original plant.

    Raises
    ------
    SDREArgumentError
        On a non-positive `dt`, a non-integer or non-positive `substeps`,
        an unknown `method`, or a plant that is not continuous-time.

    Examples
    --------
    >>> import numpy as np, control as ct, sdrectl
    >>> decay = ct.nlsys(lambda t, x, u, p: -x + u, None, states=1,
    ...                  inputs=1, outputs=1)
    >>> d = sdrectl.discretize(decay, 0.1)
    >>> float(d.dynamics(0, [1.0], [0.0])[0])   # RK4 of exp(-0.1)
    0.9048375
    """
    if not isinstance(plant, ct.NonlinearIOSystem):
        raise SDREArgumentError(
            "discretize needs a control.NonlinearIOSystem; received "
            f"{type(plant).__name__}")
    if not ct.isctime(plant, strict=True):
        raise SDREArgumentError(
            f"discretize needs a continuous-time plant; {plant.name!r} has "
            f"dt={plant.dt!r}")
    if not np.isscalar(dt) or not np.isfinite(dt) or dt <= 0:
        raise SDREArgumentError(
            f"dt must be a positive number of seconds; received {dt!r}")
    if not isinstance(substeps, (int, np.integer)) or substeps < 1:
        raise SDREArgumentError(
            f"substeps must be a positive int; received {substeps!r}")
    try:
        step = INTEGRATORS[method]
    except KeyError:
        raise SDREArgumentError(
            f"method must be one of {sorted(INTEGRATORS)}; received "
            f"{method!r}") from None
    h = float(dt) / int(substeps)

    def update(t, x, u, params):
        u = np.asarray(u, dtype=float)

        def f(tau, xi):
            return np.asarray(plant.updfcn(tau, xi, u, params),
                              dtype=float).reshape(-1)

        x = np.asarray(x, dtype=float)
        for k in range(substeps):
            x = step(f, t + k * h, x, h)
        return x

    def output(t, x, u, params):
        if plant.outfcn is None:        # python-control: outputs = states
            return np.array(x, dtype=float)
        return plant.outfcn(t, x, u, params)

    sys = ct.nlsys(
        update, output, inputs=plant.input_labels,
        outputs=plant.output_labels, states=plant.state_labels,
        params=plant.params, dt=float(dt),
        name=name or f"{plant.name}$discretized")
    sys.continuous = plant
    sys.integrator = (method, int(substeps))
    return sys
