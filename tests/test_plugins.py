"""A config's ``plugins`` (sfcore.runs.plugins): files beside the config made absolute in the
resolved config, imported once; a missing file, an unknown module or a plugin that raises is a
ConfigError naming ``plugins``, before any work."""

import pytest

import sfcore
from sfcore.runs import load_config

BASE = """
plugins = {plugins}
[robot]
example = "sr402dd"
axes = "xy"
[task]
start = [0.22, 0.0]
target = [0.30, 0.20]
[motions.line]
kind = "straight_line"
[noise]
variance = 25.0
"""


def config(tmp_path, plugins):
    path = tmp_path / "c.toml"
    path.write_text(BASE.format(plugins=plugins))
    return path


def test_a_file_beside_the_config_is_made_absolute_and_imported_once(tmp_path):
    (tmp_path / "count.py").write_text("import builtins\nbuiltins.sfcore_plugin_runs = "
                                       "getattr(builtins, 'sfcore_plugin_runs', 0) + 1\n")
    cfg = load_config(config(tmp_path, '["count.py"]'))
    assert cfg.raw[""]["plugins"] == [str((tmp_path / "count.py").resolve())]
    load_config(config(tmp_path, '["count.py"]'))
    import builtins

    assert builtins.sfcore_plugin_runs == 1
    assert "plugins" not in load_config("paper_hitting").raw[""]  # the digest of configs without plugins kept


@pytest.mark.parametrize("plugins, message", [('["nowhere.py"]', "no such file"),
                                              ('["no_such_module_x"]', "no module 'no_such_module_x'"),
                                              ('["raises.py"]', "importing it raised ValueError: broken")])
def test_a_plugin_that_cannot_be_imported_is_named(tmp_path, plugins, message):
    (tmp_path / "raises.py").write_text("raise ValueError('broken')\n")
    with pytest.raises(sfcore.runs.ConfigError, match=r"plugins \(.*\): " + message):
        load_config(config(tmp_path, plugins))
