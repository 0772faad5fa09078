"""``ct.interconnect`` that solves a loop's static signals once per point.

python-control's :class:`control.InterconnectedSystem` finds the signals
between its blocks (``_compute_static_io``) by evaluating every block's
output function and re-evaluating until the inputs stop changing: two or
three passes over all blocks.  It does that in ``_out`` *and* again in
``_rhs``, and a discrete-time simulation calls both at every step with the
same ``(t, x, u)``, so each block's output function runs twice as often as
the answer needs.  :func:`interconnect` returns the same system, joined by
``ct.interconnect`` itself, whose class remembers the static signals of
the last ``(t, x, u)`` and hands them to the second call.

The answer is the one python-control computes, bit for bit: the blocks'
outputs must be functions of ``(t, x, u, params)`` only, which is what
python-control's repeated evaluation already assumes (and what its
algebraic-loop test checks).  New parameters (``_update_params``, called by
:func:`control.input_output_response` at its start) forget the remembered
signals.
"""

from typing import Any, Optional

import control as ct
import numpy as np

from . import _pickling

__all__ = ["interconnect", "ReusingInterconnectedSystem"]


class ReusingInterconnectedSystem(ct.InterconnectedSystem):
    """An :class:`control.InterconnectedSystem` that computes the static
    signals of one ``(t, x, u)`` once and reuses them.

    Made by :func:`interconnect`; it behaves as the system
    ``ct.interconnect`` returns in every other respect (and is one).
    """

    _static_io: Optional[tuple] = None

    def _compute_static_io(self, t, x, u):
        key = (t, x.dtype.str, x.shape, x.tobytes(), u.dtype.str, u.shape,
               u.tobytes())
        last = self._static_io
        if last is not None and last[0] == key:
            return last[1].copy(), last[2].copy()
        ulist, ylist = super()._compute_static_io(t, x, u)
        self._static_io = (key, ulist.copy(), ylist.copy())
        return ulist, ylist

    def _update_params(self, params):
        self._static_io = None
        super()._update_params(params)


_pickling.register(ReusingInterconnectedSystem, drop=("_static_io",))


def interconnect(syslist: Any, *args: Any, **kwargs: Any) -> ct.InputOutputSystem:
    """:func:`control.interconnect`, for simulations that evaluate each
    block's output half as often.

    Takes exactly the arguments of :func:`control.interconnect` (and raises
    its errors).  A nonlinear interconnection comes back as a
    :class:`ReusingInterconnectedSystem`, which gives the same responses
    bit for bit; a linear one (``control.LinearICSystem``) is returned
    unchanged.

    Returns
    -------
    control.InterconnectedSystem

    Examples
    --------
    >>> import numpy as np
    >>> import control as ct
    >>> import sdrectl
    >>> calls = []
    >>> def gain(t, x, u, params):
    ...     calls.append(t)
    ...     return -2.0 * u
    >>> plant = ct.nlsys(lambda t, x, u, params: x + 0.1 * u, None,
    ...                  inputs='u', outputs='y', states='y', dt=0.1,
    ...                  name='plant')
    >>> ctrl = ct.nlsys(None, gain, inputs='y', outputs='u', dt=0.1,
    ...                 name='ctrl')
    >>> loops = [f([plant, ctrl], outputs='y')
    ...          for f in (ct.interconnect, sdrectl.interconnect)]
    >>> counts, outputs = [], []
    >>> for loop in loops:
    ...     calls.clear()
    ...     r = ct.input_output_response(loop, np.arange(0, 1, 0.1), X0=1.0)
    ...     counts.append(len(calls))
    ...     outputs.append(r.outputs)
    >>> counts[0] >= 2 * counts[1]       # output evaluations
    True
    >>> bool(np.array_equal(outputs[0], outputs[1]))
    True
    """
    system = ct.interconnect(syslist, *args, **kwargs)
    if type(system) is ct.InterconnectedSystem:
        # ct.interconnect builds the system; only the class changes (the
        # subclass adds one attribute and two methods)
        system.__class__ = ReusingInterconnectedSystem
    return system
