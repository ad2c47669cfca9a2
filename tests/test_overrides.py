"""Changing a config from outside (sfcore.runs.overrides): dotted keys, --set values, sweep grids."""

import pytest

import sfcore
from sfcore.runs.overrides import located, parse_assignments, parse_grid, parse_value, set_dotted


def test_values_parse_as_toml_and_a_bare_word_is_a_string():
    assert parse_value("20") == 20 and parse_value("1e-3") == 1e-3 and parse_value("true") is True
    assert parse_value("[1, 2]") == [1, 2] and parse_value('"rk4"') == "rk4" and parse_value("rk4") == "rk4"


def test_assignments_and_grids():
    assert parse_assignments(["noise.variance=[100, 100]", "simulation.trials = 20"]) == {
        "noise.variance": [100, 100], "simulation.trials": 20}
    assert parse_grid(["motions.planned.k_s=10,35", "noise.variance=[1,2],[3,4]"]) == {
        "motions.planned.k_s": [10, 35], "noise.variance": [[1, 2], [3, 4]]}  # commas inside brackets stay
    with pytest.raises(sfcore.runs.ConfigError, match="KEY=VALUE"):
        parse_assignments(["noise.variance"])
    with pytest.raises(sfcore.runs.ConfigError, match="KEY=V1,V2"):
        parse_grid(["motions.planned.k_s="])


def test_a_dotted_key_is_set_only_where_it_exists():
    data = {"": {"name": "x"}, "noise": {"seed": 0}}
    set_dotted(data, "noise.seed", 3)
    set_dotted(data, "name", "y")
    assert data == {"": {"name": "y"}, "noise": {"seed": 3}}
    with pytest.raises(sfcore.runs.UnknownConfigKeyError, match=r"noise.sed is not a key of the config; the keys there are \['seed'\]"):
        set_dotted(data, "noise.sed", 1)
    with pytest.raises(sfcore.runs.UnknownConfigKeyError, match="there is no 'nosuch'"):
        set_dotted(data, "nosuch.key", 1)
    assert located(None, "noise.seed") == "<config>: noise.seed"
