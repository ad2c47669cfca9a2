"""The public API and the command line."""

import json
import subprocess
import sys

import sfcore
from sfcore.runs.cli import main


def test_all_names_exist():
    for name in sfcore.__all__:
        assert hasattr(sfcore, name), name
    assert len(set(sfcore.__all__)) == len(sfcore.__all__)


def test_py_typed_is_shipped():
    from importlib.resources import files

    assert files("sfcore").joinpath("py.typed").is_file()
    assert files("sfcore").joinpath("urdf/sr402dd.urdf").is_file()


def test_cli_singular(capsys):
    assert main(["singular"]) == 0
    out = capsys.readouterr().out
    assert "u_N1" in out and "(+0.8623, +0.5063)" in out


def test_cli_robots(capsys):
    assert main(["robots"]) == 0
    out = capsys.readouterr().out
    for name in ("ur5", "panda", "sr402dd"):
        assert name in out


def test_cli_paper_json(capsys, tmp_path):
    assert main(["paper", "--trials", "60", "--json", "--out", str(tmp_path)]) == 0
    report = json.loads(capsys.readouterr().out)
    assert set(report) == {"paper_error_direction", "paper_hitting"}
    hitting = report["paper_hitting"]["motions"]
    assert hitting["planned"]["batting_average_at"]["50"]["trials"] == 50
    assert 0 <= hitting["straight_line"]["batting_average"] <= 1 and hitting["straight_line"]["trials"] == 60
    assert len(report["paper_error_direction"]["motions"]["straight_line"]["error_clouds"]["times_s"]) == 5
    assert (tmp_path / "paper_hitting" / "results.json").is_file()


def test_cli_error_direction_json(capsys):
    assert main(["error-direction", "--trials", "50", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert len(report["angle_to_u1_deg"]) == 5


def test_cli_rejects_bad_trials(capsys):
    assert main(["paper", "--trials", "0"]) == 2
    assert "--trials" in capsys.readouterr().err


def test_python_dash_m():
    out = subprocess.run([sys.executable, "-m", "sfcore", "--help"], capture_output=True, text=True, check=True)
    assert "paper" in out.stdout
