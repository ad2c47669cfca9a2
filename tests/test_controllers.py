"""The controller kinds (sfcore.runs.controllers): each built-in kind is an entry with its own
keys, built from a config into its law; another kind's key and pd's half-given gains are refused."""

import pytest

import sfcore
from sfcore.runs import Scenario, load_config
from sfcore.runs.controllers import CONTROLLERS, ComputedTorqueOptions, PDOptions


def test_each_built_in_kind_is_registered_with_its_own_keys():
    assert list(CONTROLLERS)[:4] == ["feedforward", "pd", "computed_torque", "lqr"]
    assert CONTROLLERS["computed_torque"].keys == {"delay", "saturate", "allow_unstable", "frequency_hz", "damping"}
    assert CONTROLLERS["lqr"].keys >= {"state_weight", "torque_weight"} and "kp" not in CONTROLLERS["lqr"].keys


@pytest.mark.parametrize("kind, cls", [("pd", sfcore.PD), ("computed_torque", sfcore.ComputedTorque),
                                       ("lqr", sfcore.LQR)])
def test_a_config_builds_its_kinds_law(kind, cls):
    cfg = load_config("paper_hitting").with_overrides({"controller.kind": kind})
    assert type(cfg.controller).__name__.lower().startswith(kind.replace("_", "")[:2])
    assert isinstance(Scenario(cfg).controller, cls)


def test_the_options_are_the_kinds_own_and_feed_forward_without_saturation_is_none():
    cfg = load_config("paper_hitting").with_overrides({"controller.kind": "computed_torque",
                                                       "controller.frequency_hz": 5.0})
    assert isinstance(cfg.controller, ComputedTorqueOptions) and cfg.controller.frequency_hz == 5.0
    assert not hasattr(cfg.controller, "kp")  # no other kind's keys
    assert Scenario(load_config("paper_hitting")).controller is None


def test_another_kinds_key_and_half_given_pd_gains_are_refused_before_work():
    base = load_config("paper_hitting")
    with pytest.raises(sfcore.runs.ConfigValueError, match="controller.kp does not apply to kind = 'lqr'"):
        base.with_overrides({"controller.kind": "lqr", "controller.kp": 1.0})
    with pytest.raises(sfcore.runs.ConfigValueError, match="give both kp and kd"):
        base.with_overrides({"controller.kind": "pd", "controller.kp": 1.0})
    with pytest.raises(sfcore.runs.ConfigValueError, match="torque_weight must be > 0"):
        base.with_overrides({"controller.kind": "lqr", "controller.torque_weight": 0.0})
    assert isinstance(base.with_overrides({"controller.kind": "pd"}).controller, PDOptions)
