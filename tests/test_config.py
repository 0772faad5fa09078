"""Tests of sdrectl.config: the defaults registry."""

import pytest

from sdrectl import config
from sdrectl.exceptions import SDREArgumentError


@pytest.fixture(autouse=True)
def _fresh_defaults():
    config.reset_defaults()
    yield
    config.reset_defaults()


def test_package_defaults():
    assert config.defaults == {
        "diagnostics.level": "lean", "diagnostics.margin_tol": 1e-8,
        "diagnostics.residual_tol": 1e-8, "diagnostics.damping_tol": 0.05,
        "diagnostics.balance": True, "diagnostics.full_every": 0,
        "riccati.rtol": 1e-8}


def test_set_and_reset():
    config.set_defaults("diagnostics", level="full", margin_tol=1e-6)
    assert config.defaults["diagnostics.level"] == "full"
    assert config.defaults["diagnostics.margin_tol"] == 1e-6
    config.reset_defaults()
    assert config.defaults["diagnostics.level"] == "lean"


def test_item_assignment_is_checked_too():
    config.defaults["riccati.rtol"] = 1e-10
    assert config.defaults["riccati.rtol"] == 1e-10
    with pytest.raises(SDREArgumentError, match="riccati.rtol must be a "
                                                "positive finite number"):
        config.defaults["riccati.rtol"] = 0


def test_context_manager_restores_even_on_error():
    with pytest.raises(RuntimeError):
        with config.defaults({"diagnostics.level": "full"}):
            assert config.defaults["diagnostics.level"] == "full"
            raise RuntimeError
    assert config.defaults["diagnostics.level"] == "lean"


@pytest.mark.parametrize("call, message", [
    (lambda: config.set_defaults("diagnostic", level="full"),
     r"unknown module 'diagnostic'; modules with settings are "
     r"\['diagnostics', 'riccati'\]"),
    (lambda: config.set_defaults("diagnostics", levle="full"),
     r"unknown diagnostics setting\(s\) \['levle'\]; the diagnostics "
     r"settings are \['balance', 'damping_tol', 'full_every', 'level', "
     r"'margin_tol', 'residual_tol'\]"),
    (lambda: config.set_defaults(3, level="full"), "module must be a str"),
    (lambda: config.set_defaults("diagnostics", level="often"),
     r"diagnostics.level must be one of \('lean', 'full'\)"),
    (lambda: config.set_defaults("diagnostics", damping_tol=-0.1),
     r"damping_tol must be a number in \[0, 1\]"),
    (lambda: config.set_defaults("diagnostics", balance=1),
     "diagnostics.balance must be True or False"),
    (lambda: config.set_defaults("diagnostics", full_every=-1),
     r"diagnostics.full_every must be a whole number >= 0; received -1"),
    (lambda: config.set_defaults("diagnostics", full_every=2.5),
     r"diagnostics.full_every must be a whole number >= 0; received 2.5"),
    (lambda: config.set_defaults("diagnostics", full_every=True),
     r"diagnostics.full_every must be a whole number >= 0; received True"),
    (lambda: config.set_defaults("diagnostics", full_every="10"),
     r"diagnostics.full_every must be a whole number >= 0; received '10'"),
    (lambda: config.defaults["diagnostics.lvl"],
     "unknown setting 'diagnostics.lvl'"),
    (lambda: config.defaults.__setitem__("x.y", 1), "unknown setting 'x.y'"),
    (lambda: config.defaults.__delitem__("riccati.rtol"), "cannot be deleted"),
    (lambda: config.defaults.pop("riccati.rtol"), "cannot be deleted"),
    (lambda: config.defaults.clear(), "cannot be deleted"),
    (lambda: config.defaults({"diagnostics.levels": "full"}).__enter__(),
     "unknown setting"),
])
def test_errors_name_what_was_wrong(call, message):
    with pytest.raises(SDREArgumentError, match=message):
        call()
    assert config.defaults["diagnostics.level"] == "lean"


def test_failed_set_changes_nothing():
    with pytest.raises(SDREArgumentError):
        config.set_defaults("diagnostics", level="full", margin_tol="x")
    assert config.defaults["diagnostics.level"] == "lean"


def test_care_reads_its_rtol_default():
    import numpy as np
    from sdrectl import care
    from sdrectl.exceptions import RiccatiError
    config.set_defaults("riccati", rtol=1e-30)       # unattainable
    with pytest.raises(RiccatiError):
        care(np.array([[0.0, 1.0], [0.0, 0.0]]), np.array([[0.0], [1.0]]),
             np.eye(2), np.eye(1))
