"""Pickling of python-control's interconnected systems.

``ct.interconnect`` returns an :class:`control.InterconnectedSystem` whose
update and output functions are closures over the system itself, so the
standard pickler refuses it ("Can't pickle local object").  Those closures
only forward to the system's own methods, so this module registers (with
:mod:`copyreg`, for that exact class) a reduction that pickles the system's
state without them and rebuilds the two functions as picklable callables.
A whole closed loop of picklable blocks then survives a round trip and
gives bit-identical results; sdrectl's Monte Carlo sweeps and worker
processes rely on it.  Importing any sdrectl module that builds systems
registers it.
"""

import copyreg

import control as ct

__all__ = []


class _InterconnectedUpdate:
    """``updfcn`` of an InterconnectedSystem (what python-control's closure
    does), picklable."""

    def __init__(self, system):
        self.system = system

    def __call__(self, t, x, u, params):
        self.system._update_params(params)
        return self.system._rhs(t, x, u)


class _InterconnectedOutput(_InterconnectedUpdate):
    """``outfcn`` of an InterconnectedSystem, picklable."""

    def __call__(self, t, x, u, params):
        self.system._update_params(params)
        return self.system._out(t, x, u)


def _restore(cls, state):
    system = cls.__new__(cls)
    system.__dict__.update(state)
    system.updfcn = _InterconnectedUpdate(system)
    system.outfcn = _InterconnectedOutput(system)
    return system


def _reducer(drop):
    skip = ("updfcn", "outfcn") + tuple(drop)

    def reduce(system):
        state = {k: v for k, v in system.__dict__.items() if k not in skip}
        return _restore, (type(system), state)
    return reduce


def register(cls, drop=()):
    """Pickle instances of exactly `cls` (an InterconnectedSystem class)
    this way, leaving out the attributes named in `drop` (caches)."""
    copyreg.pickle(cls, _reducer(drop))


register(ct.InterconnectedSystem)
