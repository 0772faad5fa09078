"""Sensors as blocks: what a controller sees of a plant.

:func:`sensor` builds a python-control block that reads some of a plant's
outputs (by name) and returns what a real instrument would report: the
signal plus white noise, rounded to the instrument's resolution (an
encoder's counts), optionally one sample late.  It is joined to the plant
and to an estimator by signal name, like every other block
(:func:`sdrectl.interconnect`).

Noise is an input, not a random draw inside the block
-----------------------------------------------------
python-control evaluates a block's output function several times at one
time point and treats outputs that differ as an algebraic loop, and a run
must be reproducible.  The noise is therefore an exogenous input of the
block, as in python-control's Kalman-filter examples: one standard
(zero-mean, unit-variance) white sequence ``n[i]`` per measured signal,
which the block scales by its `noise_std`.  :func:`noise` draws those
sequences on a time grid from a seed; ``ct.input_output_response`` then
receives them as the loop's input ``U``.  The same seed gives the same
sequences whatever the standard deviations, so set-ups that differ only in
their sensors can be compared on common random numbers.  A Monte Carlo
sweep (:func:`sdrectl.montecarlo.montecarlo`) hands each sample its own
32-bit ``sample['seed']``: pass it to :func:`noise` in the sample's
``build`` function.

The measurement model
---------------------
For each measured signal ``s`` with resolution ``q`` and noise standard
deviation ``σ``::

    y[k] = q * round((s[k] + σ n[k]) / q)          (no delay)
    y[k] = q * round((s[k-1] + σ n[k-1]) / q)      (delay=True)

The noise is added before the rounding, as in an encoder whose read head
jitters: the reading is always a whole number of counts.  Rounding to the
nearest count makes the quantization error zero-mean with variance
``q²/12`` (uniform on ``[-q/2, q/2]`` when the noise or the motion spans
several counts), so the measurement error variance an estimator should be
told is ``σ² + q²/12`` (:func:`measurement_variance`).
"""

from typing import Any, Optional, Sequence, Union

import numpy as np
import control as ct

from ._arguments import per_entry
from ._typing import ArrayLike, FloatArray
from .exceptions import SDREArgumentError, SDREDimensionError
from .system import SDRESystem

__all__ = ["Sensor", "sensor", "noise", "measurement_variance",
           "counts_to_resolution", "MeasuredModel", "measured_model"]

_Labels = Union[str, Sequence[str]]


def counts_to_resolution(counts_per_rev: ArrayLike) -> FloatArray:
    """Angle of one count, rad, of an encoder with `counts_per_rev` counts.

    Examples
    --------
    >>> from sdrectl.sensors import counts_to_resolution
    >>> print(f"{float(counts_to_resolution(2**17)):.4g}")  # a 17-bit encoder
    4.794e-05
    """
    counts = np.asarray(counts_per_rev, dtype=float)
    if not np.all(np.isfinite(counts)) or np.any(counts <= 0):
        raise SDREArgumentError(
            f"counts_per_rev must be positive and finite; received "
            f"{counts_per_rev!r}")
    return 2 * np.pi / counts


def measurement_variance(resolution: ArrayLike = 0.0,
                         noise_std: ArrayLike = 0.0) -> FloatArray:
    """Variance of the measurement error: ``σ² + q²/12`` per signal.

    The covariance ``RN`` to give an estimator for a :func:`sensor` with
    these settings (its diagonal): white noise of standard deviation ``σ``
    plus the rounding to a resolution ``q``.

    Examples
    --------
    One count RMS of noise on a 17-bit encoder:

    >>> from sdrectl.sensors import counts_to_resolution, measurement_variance
    >>> q = counts_to_resolution(2**17)
    >>> round(float(measurement_variance(q, q) / q**2), 6)
    1.083333
    """
    q = np.asarray(resolution, dtype=float)
    s = np.asarray(noise_std, dtype=float)
    return s ** 2 + q ** 2 / 12


def noise(timepts: ArrayLike, n: Union[int, "Sensor"], seed: int
          ) -> FloatArray:
    """Standard white-noise sequences for a sensor's noise inputs.

    Parameters
    ----------
    timepts : array_like
        The time grid of the simulation (``ct.input_output_response``).
    n : int or Sensor
        Number of sequences, or a sensor (its :attr:`Sensor.nnoise`).
    seed : int
        Seed of ``numpy.random.default_rng``; in a Monte Carlo sweep, the
        sample's ``sample['seed']``.

    Returns
    -------
    ndarray, shape (n, len(timepts))
        Independent standard normal samples, one row per noise input.  Row
        ``i`` depends on the seed and on ``i`` only, not on `n`, so adding
        a sensor channel leaves the other channels' noise unchanged.

    Examples
    --------
    >>> from sdrectl.sensors import noise
    >>> a = noise([0.0, 0.1, 0.2], 2, seed=3)
    >>> a.shape, bool((a == noise([0.0, 0.1, 0.2], 2, seed=3)).all())
    ((2, 3), True)
    >>> bool((a[0] == noise([0.0, 0.1, 0.2], 1, seed=3)[0]).all())
    True
    """
    t = np.asarray(timepts, dtype=float)
    if t.ndim != 1:
        raise SDREDimensionError(
            f"timepts must be a 1-D time grid; received shape {t.shape}")
    count = n.nnoise if isinstance(n, Sensor) else n
    if isinstance(count, bool) or not isinstance(count, (int, np.integer)) \
            or count < 0:
        raise SDREArgumentError(
            f"n must be a number of noise inputs (an int >= 0) or a Sensor; "
            f"received {n!r}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) \
            or seed < 0:
        raise SDREArgumentError(
            f"seed must be a non-negative integer; received {seed!r}")
    rows = [np.random.default_rng(np.random.SeedSequence(
        int(seed), spawn_key=(i,))).standard_normal(t.size)
        for i in range(int(count))]
    return np.array(rows, dtype=float).reshape(int(count), t.size)


def _per_signal(value, n, what, allow_zero):
    """A length-`n` float vector from a scalar or a sequence, checked."""
    return per_entry(value, n, what, "measured signal", allow_zero=allow_zero)


def _resolution(resolution, counts_per_rev, n):
    if resolution is not None and counts_per_rev is not None:
        raise SDREArgumentError(
            "give the quantization as resolution (signal units per count) "
            "or as counts_per_rev, not both")
    if counts_per_rev is not None:
        counts = _per_signal(counts_per_rev, n, "counts_per_rev", False)
        return counts_to_resolution(counts)
    if resolution is None:
        return None
    return _per_signal(resolution, n, "resolution", False)


def _measured_names(plant, measured):
    if not isinstance(plant, ct.InputOutputSystem):
        raise SDREArgumentError(
            f"plant must be a python-control I/O system; received "
            f"{type(plant).__name__}")
    if isinstance(measured, str):
        measured = [measured]
    try:
        names = [str(m) for m in measured]
    except TypeError:
        raise SDREArgumentError(
            f"measured must be a list of the plant's output names; "
            f"received {measured!r}") from None
    if not names:
        raise SDREArgumentError("measured names no signal; give at least "
                                "one of the plant's output names")
    repeated = sorted({m for m in names if names.count(m) > 1})
    if repeated:
        raise SDREArgumentError(f"measured names {repeated} more than once")
    outputs = list(plant.output_labels)
    unknown = [m for m in names if m not in outputs]
    if unknown:
        states = [m for m in unknown if m in plant.state_labels]
        hint = (f"; {states} are states of {plant.name!r} but not outputs: "
                "blocks are joined by output names, so give the plant these "
                "outputs" if states else "")
        raise SDREArgumentError(
            f"measured signals {unknown} are not outputs of {plant.name!r} "
            f"(its outputs: {outputs}){hint}")
    return names


def _labels(pattern, names, what):
    if isinstance(pattern, str):
        return [pattern.format(name=m, i=i) for i, m in enumerate(names)]
    labels = [str(s) for s in pattern]
    if len(labels) != len(names):
        raise SDREDimensionError(
            f"{what} must be a format string or one name per measured "
            f"signal ({len(names)}); received {len(labels)} names")
    return labels


class _Measurement:
    """``q round((s + σ n) / q)``: the output (or update) function."""

    def __init__(self, n, resolution, noise_std, delay):
        self.n = int(n)
        self.resolution = resolution
        self.noise_std = noise_std
        self.delay = bool(delay)

    def read(self, u):
        u = np.asarray(u, dtype=float)
        y = u[:self.n]
        if self.noise_std is not None:
            y = y + self.noise_std * u[self.n:]
        if self.resolution is not None:
            # floor(v + 1/2): round half up, the same on every platform
            y = self.resolution * np.floor(y / self.resolution + 0.5)
        return y

    def update(self, t, x, u, params):
        return self.read(u) if self.delay else np.zeros(0)

    def output(self, t, x, u, params):
        if self.delay:
            return np.array(x, dtype=float)
        return self.read(u)


class Sensor(ct.NonlinearIOSystem):
    """A measurement block (see :func:`sensor`, which builds it).

    Attributes
    ----------
    measured : list of str
        The plant outputs it reads.
    resolution : ndarray or None
        Signal units per count of each signal (None: not quantized).
    noise_std : ndarray or None
        Noise standard deviation of each signal (None: no noise inputs).
    delay : bool
        Whether the reading is one sample late.
    nnoise : int
        Number of noise inputs.
    noise_labels : list of str
        Their names.
    """

    def __init__(self, measured: list[str], resolution: Optional[FloatArray],
                 noise_std: Optional[FloatArray], delay: bool,
                 dt: Union[float, bool, None], outputs: list[str],
                 noise_labels: list[str], name: Optional[str]) -> None:
        law = _Measurement(len(measured), resolution, noise_std, delay)
        states = [f"{y}_prev" for y in outputs] if delay else 0
        super().__init__(law.update, law.output,
                         inputs=list(measured) + list(noise_labels),
                         outputs=outputs, states=states, dt=dt, name=name)
        self.measured = list(measured)
        self.resolution = resolution
        self.noise_std = noise_std
        self.delay = bool(delay)
        self.noise_labels = list(noise_labels)
        self.nnoise = len(noise_labels)
        self.measurement = law

    def variance(self) -> FloatArray:
        """Measurement error variance of each signal, ``σ² + q²/12``."""
        q = 0.0 if self.resolution is None else self.resolution
        s = 0.0 if self.noise_std is None else self.noise_std
        return np.broadcast_to(measurement_variance(q, s),
                               (len(self.measured),)).copy()


def sensor(plant: ct.InputOutputSystem, measured: _Labels, *,
           resolution: Optional[ArrayLike] = None,
           counts_per_rev: Optional[ArrayLike] = None,
           noise_std: Optional[ArrayLike] = None, delay: bool = False,
           dt: Union[float, bool, None] = None,
           outputs: _Labels = "{name}_meas",
           noise_labels: _Labels = "n[{i}]",
           name: Optional[str] = "sensor") -> Sensor:
    """A measurement block for some of a plant's outputs.

    Parameters
    ----------
    plant : control.InputOutputSystem
        The measured system; only its output names are used.
    measured : str or list of str
        The plant outputs that are measured (the sensor's first inputs, so
        that it joins the plant by name).  Names that are not outputs of
        `plant` raise an error naming them.
    resolution : float or array_like, optional
        Quantization step of each signal, in the signal's units (rad per
        count for an encoder).  Default: not quantized.
    counts_per_rev : float or array_like, optional
        Instead of `resolution`, an encoder's counts per revolution: the
        resolution is ``2π / counts_per_rev`` rad.
    noise_std : float or array_like, optional
        Standard deviation of the white measurement noise of each signal,
        in the signal's units.  When given, the block has one noise input
        per measured signal (`noise_labels`), a standard white sequence
        that the block multiplies by `noise_std` (draw it with
        :func:`noise`).  Default: no noise and no noise inputs.
    delay : bool, optional
        Report each reading one sample late (the reading taken at sample
        ``k`` is output at ``k + 1``).  The block then has one state per
        signal, the held reading (``'<output>_prev'``), and needs `dt`.
    dt : float or True, optional
        Sample time: the block is discrete-time (a sampled sensor).
        Default None: python-control's default timebase (a stateless
        block that adapts to the loop it joins).
    outputs : str or list of str, optional
        Names of the readings: a format string with ``{name}`` (the
        measured signal) and ``{i}`` (its index), or a list.  Default
        ``'{name}_meas'``.
    noise_labels : str or list of str, optional
        Names of the noise inputs, a format string with ``{i}`` and
        ``{name}`` or a list.  Default ``'n[{i}]'``; give each sensor of one
        loop its own.
    name : str, optional
        System name.

    Returns
    -------
    Sensor
        A ``control.NonlinearIOSystem``: inputs the measured signals then
        the noise inputs, outputs the readings.

    See Also
    --------
    noise, measurement_variance

    Examples
    --------
    A pendulum's angle read by a 12-bit encoder with one count RMS of
    noise, sampled at 10 ms.  The noise is an input of the loop, drawn on
    the time grid from a seed, so that the run is reproducible:

    >>> import numpy as np, control as ct, sdrectl
    >>> from sdrectl.sensors import sensor, noise
    >>> pendulum = ct.nlsys(
    ...     lambda t, x, u, p: [x[1], -np.sin(x[0])], lambda t, x, u, p: x[:1],
    ...     states=['theta', 'omega'], outputs=['theta'],
    ...     inputs=0, dt=0, name='pendulum')
    >>> plant = sdrectl.discretize(pendulum, 0.01, name='plant')
    >>> enc = sensor(plant, ['theta'], counts_per_rev=2**12,
    ...              noise_std=2 * np.pi / 2**12, dt=0.01, name='encoder')
    >>> enc.input_labels, enc.output_labels
    (['theta', 'n[0]'], ['theta_meas'])
    >>> loop = sdrectl.interconnect([plant, enc], inputs=['n[0]'],
    ...                             outputs=['theta', 'theta_meas'])
    >>> t = np.arange(101) * 0.01
    >>> U = noise(t, enc, seed=42)
    >>> resp = ct.input_output_response(loop, t, U, X0=[0.5, 0.0])
    >>> theta, reading = resp.outputs
    >>> counts = reading / enc.resolution[0]
    >>> bool(np.allclose(counts, np.round(counts), rtol=0, atol=1e-9))
    True
    >>> again = ct.input_output_response(loop, t, U, X0=[0.5, 0.0])
    >>> bool((again.outputs == resp.outputs).all())  # same seed, same run
    True
    >>> bool(np.std(reading - theta) < 3 * np.sqrt(enc.variance()[0]))
    True
    """
    names = _measured_names(plant, measured)
    n = len(names)
    q = _resolution(resolution, counts_per_rev, n)
    std = None if noise_std is None else _per_signal(noise_std, n,
                                                     "noise_std", True)
    if not isinstance(delay, (bool, np.bool_)):
        raise SDREArgumentError(f"delay must be True or False; received "
                                f"{delay!r}")
    if dt is not None and dt is not True:
        if isinstance(dt, bool) or not isinstance(
                dt, (int, float, np.integer, np.floating)) \
                or not np.isfinite(dt) or dt <= 0:
            raise SDREArgumentError(
                f"dt must be a positive sample time in seconds (or True); "
                f"received {dt!r}")
        dt = float(dt)
    if delay and (dt is None or dt == 0):
        raise SDREArgumentError(
            "a one-sample delay needs a sample time: give dt (the sensor's "
            "sample time, s)")
    out = _labels(outputs, names, "outputs")
    clash = sorted(set(out) & set(names))
    if clash:
        raise SDREArgumentError(
            f"the sensor's outputs {clash} have the names of the signals it "
            "reads; name the readings differently (outputs=)")
    nl = [] if std is None else _labels(noise_labels, names, "noise_labels")
    return Sensor(names, q, std, bool(delay), dt, out, nl, name)


class MeasuredModel(SDRESystem):
    """A model whose outputs are what a sensor reads (:func:`measured_model`).

    The states, inputs, parameters, ``A(x)``, ``B(x)`` and dynamics are the
    base model's; ``C(x)`` keeps the rows of the measured outputs.

    Attributes
    ----------
    base : SDRESystem
        The model it measures.
    rows : ndarray of int
        Indices of the measured outputs among the base model's outputs.
    """

    def __init__(self, base: SDRESystem, rows: Sequence[int],
                 outputs: list[str], name: Optional[str]) -> None:
        self.base = base
        self.rows = np.asarray(rows, dtype=int)
        super().__init__(params=dict(base.params),
                         states=list(base.state_labels),
                         inputs=list(base.input_labels), outputs=outputs,
                         dt=base.dt, name=name)

    def sdc_matrices(self, x: FloatArray, params: dict[str, Any]) -> Any:
        A, B, C = self.base.sdc_matrices(x, params)
        return A, B, np.asarray(C, dtype=float)[self.rows]

    def sdc_C(self, x: FloatArray, params: dict[str, Any]) -> Any:
        return self.sdc_matrices(x, params)[2]

    def sdc_f(self, x: FloatArray, params: dict[str, Any]) -> Any:
        return self.base.sdc_f(x, params)

    def _zoh_step(self, *args: Any) -> Optional[FloatArray]:
        # the base model's compiled sample step (sdrectl.discretize), if any
        fast = getattr(self.base, "_zoh_step", None)
        return None if fast is None else fast(*args)


def measured_model(model: SDRESystem, sensor: Sensor,
                   name: Optional[str] = None) -> MeasuredModel:
    """The estimator's model of what `sensor` reads of `model`.

    An estimator (:func:`sdrectl.sdre_estimator`) takes its measurements to
    be its model's outputs ``y = C(x) x``.  This keeps the outputs of
    `model` that `sensor` measures, named as the sensor's readings, so that
    the estimator's measurement inputs join the sensor by name.  The model
    does not know the sensor's rounding, noise or delay: give the
    estimator ``RN = diag(sensor.variance())``.

    Parameters
    ----------
    model : SDRESystem
        The estimator's model of the plant (its outputs include the
        signals the sensor measures).
    sensor : Sensor
    name : str, optional
        Default ``'<model name>_measured'``.

    Returns
    -------
    MeasuredModel

    Examples
    --------
    >>> import numpy as np, sdrectl
    >>> from sdrectl.sensors import sensor, measured_model
    >>> pend = sdrectl.sdresys(
    ...     lambda x, p: [[0, 1], [-np.sinc(x[0] / np.pi), 0]],
    ...     lambda x, p: [[0], [1]], states=['theta', 'omega'],
    ...     inputs=['tau'], name='pendulum')
    >>> enc = sensor(pend, ['theta'], counts_per_rev=4096, noise_std=1e-3)
    >>> model = measured_model(pend, enc)
    >>> model.output_labels, model.sdc([0.2, 1.0]).C.tolist()
    (['theta_meas'], [[1.0, 0.0]])
    """
    if not isinstance(model, SDRESystem):
        raise SDREArgumentError(
            f"model must be an sdrectl.SDRESystem (it supplies C(x)); "
            f"received {type(model).__name__}")
    if not isinstance(sensor, Sensor):
        raise SDREArgumentError(
            f"sensor must be a Sensor (sdrectl.sensors.sensor); received "
            f"{type(sensor).__name__}")
    outputs = list(model.output_labels)
    missing = [m for m in sensor.measured if m not in outputs]
    if missing:
        raise SDREArgumentError(
            f"the sensor measures {missing}, which are not outputs of the "
            f"model {model.name!r} (its outputs: {outputs})")
    rows = [outputs.index(m) for m in sensor.measured]
    return MeasuredModel(model, rows, list(sensor.output_labels),
                         f"{model.name}_measured" if name is None else name)
