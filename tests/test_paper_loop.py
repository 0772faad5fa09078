"""Argument checks of sdrectl.paper.loop.simulate (horizon, step, substeps)."""

import pytest

from sdrectl import SDREArgumentError
from sdrectl.paper.loop import simulate


@pytest.mark.parametrize("kwargs, message", [
    (dict(dt=0), "dt must be a positive, finite number of seconds; "
                 "received 0"),
    (dict(dt=-0.01), "dt must be a positive, finite number of seconds; "
                     "received -0.01"),
    (dict(dt="0.01"), None),
    (dict(dt="fast"), "dt must be a positive number of seconds; received "
                      "'fast'"),
    (dict(t_final=float("nan")), "t_final must be a positive, finite number "
                                 "of seconds; received nan"),
    (dict(t_final=float("inf")), "t_final must be a positive, finite"),
    (dict(t_final=1e308), r"t_final / dt = inf samples \(t_final 1e\+308 s, "
                          r"dt 0.01 s\): more than 1e\+09 cannot be "
                          "simulated"),
    (dict(t_final=0.015), r"t_final \(0.015 s\) must be a positive multiple "
                          r"of the sample time dt \(0.01 s\)"),
    (dict(substeps=0), "substeps must be a positive integer; received 0"),
    (dict(substeps=1.5), "substeps must be a positive integer; received "
                         "1.5"),
])
def test_bad_horizons_and_steps_are_named(kwargs, message):
    if message is None:                 # a numeric string is a number
        simulate(t_final=0.02, **kwargs)
        return
    with pytest.raises(SDREArgumentError, match=message):
        simulate(**kwargs)
