"""``ct.interconnect`` that solves a loop's static signals once per point,
in one pass where the blocks allow it.

python-control's :class:`control.InterconnectedSystem` finds the signals
between its blocks (``_compute_static_io``) by evaluating every block's
output function and re-evaluating all of them until the inputs stop
changing: a fixed-point (Jacobi) iteration of two or three passes over all
blocks, whose first pass sees zeros for every internal signal.  It does
that in ``_out`` *and* again in ``_rhs``, and a discrete-time simulation
calls both at every step with the same ``(t, x, u)``.  :func:`interconnect`
returns the same system, joined by ``ct.interconnect`` itself, whose class

* remembers the static signals of the last ``(t, x, u)`` and hands them to
  the second call;
* evaluates the blocks in signal-flow order (:func:`_evaluation_order`:
  a block after the blocks that feed it; a loop is cut at a block with
  states, whose output is usually a function of its state alone) and
  updates the internal signals after each block (a Gauss--Seidel sweep).
  A block is evaluated again only if its inputs changed since its last
  evaluation; the sweep ends when no block's inputs changed, i.e. when
  every block was last evaluated at the inputs the signals now give it:
  python-control's own convergence test, without the extra pass that
  re-evaluates every block to find out.  In the paper's loop (reference,
  plant, tracker) that is four output evaluations per point instead of
  nine, and the tracker never sees the half-propagated inputs of a first
  pass.  If the sweeps do not settle within python-control's cycle limit
  the point is solved by python-control's iteration, which raises its
  ``algebraic loop detected`` if it does not settle either.  (A sweep
  carries a signal further than a pass does, so a loop of direct
  feedthrough that needs more passes than python-control allows gets its
  fixed point here instead of that error.)

The answer is the one python-control computes, bit for bit: the signals
are computed by python-control's own expression
(``connect_map @ y + input_map @ u``), and each block's outputs are those
of its last evaluation at its final inputs, which is what
python-control's repeated evaluation already assumes of a block (a
function of ``(t, x, u, params)`` only, the same bits for the same
inputs).  Where a loop of direct feedthrough has several fixed points the
two orders could settle on different ones; python-control's answer is
then an accident of its order too.  A warm-started SDRE block is a function
of its inputs only up to its warm start: where python-control's passes make
it solve at half-propagated inputs, its later answers differ at the 1e-10
level of the warm solves, and the response by as much as the loop
magnifies that (tutorial 02).  With cold solves (``warm_start=False``), or
where those passes only hit the block's cache (the paper's loop), the
responses are the same bits.  New parameters (``_update_params``, called
by :func:`control.input_output_response` at its start) forget the
remembered signals.
"""

from typing import Any, Optional

import control as ct
import numpy as np

from . import _pickling

__all__ = ["interconnect", "ReusingInterconnectedSystem"]


class ReusingInterconnectedSystem(ct.InterconnectedSystem):
    """An :class:`control.InterconnectedSystem` that computes the static
    signals of one ``(t, x, u)`` once, in signal-flow order, and reuses
    them.

    Made by :func:`interconnect`; it behaves as the system
    ``ct.interconnect`` returns in every other respect (and is one).
    """

    _static_io: Optional[tuple] = None
    _order: Optional[list] = None

    def _compute_static_io(self, t, x, u):
        key = (t, x.dtype.str, x.shape, x.tobytes(), u.dtype.str, u.shape,
               u.tobytes())
        last = self._static_io
        if last is not None and last[0] == key:
            return last[1].copy(), last[2].copy()
        found = self._static_io_in_order(t, x, u)
        if found is None:
            found = super()._compute_static_io(t, x, u)
        ulist, ylist = found
        self._static_io = (key, ulist.copy(), ylist.copy())
        return ulist, ylist

    def _static_io_in_order(self, t, x, u):
        """``(ulist, ylist)`` as python-control's ``_compute_static_io``
        gives them, by Gauss--Seidel sweeps in :func:`_evaluation_order`;
        None if the sweeps do not settle within python-control's cycle
        limit."""
        if self._order is None:
            self._order = _evaluation_order(self)
        noutputs = self.connect_map.shape[1]
        external = np.dot(self.input_map, u)
        ulist = external
        ylist = np.zeros(noutputs + self.connect_map.shape[0])
        seen: list = [None] * len(self._order)
        for _ in range(len(self.syslist) + 1):
            settled = True
            for k, (sys, states, inputs, outputs) in enumerate(self._order):
                uk = ulist[inputs]
                if seen[k] is not None and (seen[k] == uk).all():
                    continue
                settled = False
                ylist[outputs] = sys._out(t, x[states], uk).reshape((-1,))
                seen[k] = uk              # a view of an array never written
                ulist = self.connect_map @ ylist[:noutputs] + external
            if settled:
                ylist[noutputs:] = ulist
                return ulist, ylist
        return None

    def _update_params(self, params):
        self._static_io = None
        super()._update_params(params)


def _evaluation_order(system):
    """The blocks of `system` as ``(block, state slice, input slice, output
    slice)`` in signal-flow order: each block after the blocks whose outputs
    it reads, where the connections allow; a loop is cut at its block with
    the most states (the earliest of those), whose output presumably needs
    its state only.  Any order gives the same signals, only in more
    evaluations; this one needs one sweep where the blocks that are cut have
    no direct feedthrough."""
    blocks: list[tuple] = []
    owner_of_output: list[int] = []
    state, inp, out = 0, 0, 0
    for index, sys in enumerate(system.syslist):
        blocks.append((sys, slice(state, state + sys.nstates),
                       slice(inp, inp + sys.ninputs),
                       slice(out, out + sys.noutputs)))
        owner_of_output += [index] * sys.noutputs
        state += sys.nstates
        inp += sys.ninputs
        out += sys.noutputs
    connect = np.asarray(system.connect_map)
    feeds: list[set[int]] = [set() for _ in blocks]   # the blocks k reads
    for k, (_, _, inputs, _) in enumerate(blocks):
        rows = connect[inputs]
        for j in np.flatnonzero(rows.any(axis=0)):
            if owner_of_output[j] != k:
                feeds[k].add(owner_of_output[j])
    order: list = []
    left = list(range(len(blocks)))
    while left:
        ready = [k for k in left if feeds[k].issubset(order)]
        if not ready:                     # a loop: cut it at a dynamic block
            most = max(system.syslist[k].nstates for k in left)
            ready = [next(k for k in left
                          if system.syslist[k].nstates == most)]
        order += ready
        left = [k for k in left if k not in ready]
    return [blocks[k] for k in order]


_pickling.register(ReusingInterconnectedSystem,
                   drop=("_static_io", "_order"))


def interconnect(syslist: Any, *args: Any, **kwargs: Any) -> ct.InputOutputSystem:
    """:func:`control.interconnect`, for simulations that evaluate each
    block's output about once per point.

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
