"""The command line as users meet it: one-line errors, interrupts, pipes, whole result folders."""

import hashlib
import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from sfcore.runs.cli import main

ROOT = Path(__file__).parent.parent
CONFIG = ROOT / "configs" / "paper_hitting.toml"


def sfcore(*args, **kwargs):
    return subprocess.Popen([sys.executable, "-m", "sfcore", *map(str, args)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, cwd=ROOT, **kwargs)


def digest(folder: Path) -> dict:
    return {str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(folder.rglob("*")) if p.is_file()}


def test_ctrl_c_during_run_leaves_the_previous_result_untouched(tmp_path):
    out = tmp_path / "paper"
    first = sfcore("run", CONFIG, "--out", out, "--trials", "50")
    assert first.wait(timeout=300) == 0, first.stderr.read()
    before = digest(out)
    # rerun with many trials and interrupt it once the Monte Carlo is under way
    second = sfcore("run", CONFIG, "--out", out, "--trials", "20000", "--force")
    time.sleep(6.0)
    second.send_signal(signal.SIGINT)
    _, err = second.communicate(timeout=120)
    assert second.returncode == 130
    assert messages(err) == [err.strip().splitlines()[-1]] and messages(err)[0].startswith("sfcore: interrupted;"), err
    assert digest(out) == before
    assert f"the previous result in {out} is left as it was" in err
    assert visible(tmp_path) == ["paper"]  # no staging folder left behind


def messages(err: str) -> list[str]:
    """The command's own messages on standard error, without its progress lines (sfcore.runs.progress)
    and the note of a first compile: one line each."""
    return [line for line in err.splitlines() if line.startswith("sfcore: ") and not line.startswith("sfcore: compiling")]


def visible(folder: Path) -> list[str]:
    """What is in a folder but the lock files of result folders (``.NAME.lock``, kept empty)."""
    return sorted(p.name for p in folder.iterdir() if not p.name.endswith(".lock"))


def test_sigterm_is_treated_as_ctrl_c(tmp_path):
    """A scheduler's or `timeout`'s SIGTERM: exit code 143, what was kept said, the previous
    result intact and nothing partial left; with no previous result, it says none was written."""
    out = tmp_path / "paper"
    first = sfcore("run", CONFIG, "--out", out, "--trials", "50")
    assert first.wait(timeout=300) == 0, first.stderr.read()
    before = digest(out)
    second = sfcore("run", CONFIG, "--out", out, "--trials", "20000", "--force")
    time.sleep(6.0)
    second.send_signal(signal.SIGTERM)
    _, err = second.communicate(timeout=120)
    assert second.returncode == 143, err
    assert len(messages(err)) == 1 and messages(err)[0].startswith("sfcore: interrupted;") and "left as it was" in err, err
    assert digest(out) == before and visible(tmp_path) == ["paper"]
    fresh = sfcore("run", CONFIG, "--out", tmp_path / "new", "--trials", "20000")
    time.sleep(6.0)
    fresh.send_signal(signal.SIGTERM)
    _, err = fresh.communicate(timeout=120)
    assert fresh.returncode == 143 and "no result was written" in err, err
    assert not (tmp_path / "new").exists()


def test_two_runs_writing_one_folder_the_second_is_refused_naming_the_first(tmp_path):
    out = tmp_path / "paper"
    first = sfcore("run", CONFIG, "--out", out, "--trials", "3000")
    lock = tmp_path / ".paper.lock"
    deadline = time.time() + 60
    while time.time() < deadline and not (lock.is_file() and lock.read_text()):
        time.sleep(0.1)
    second = sfcore("run", CONFIG, "--out", out, "--trials", "50")
    _, err = second.communicate(timeout=120)
    assert second.returncode == 1
    assert f"is being written by process {first.pid}" in err and err.count("\n") == 1, err
    assert first.wait(timeout=600) == 0, first.stderr.read()
    results = json.loads((out / "results.json").read_text())
    assert results["trials"] == 3000  # the first run's result, whole
    assert lock.read_text() == ""  # released


def test_show_into_a_closed_pipe_is_quiet(tmp_path):
    out = tmp_path / "r"
    assert main(["run", str(ROOT / "configs" / "paper_error_direction.toml"), "--out", str(out), "--trials", "20"]) == 0
    shell = subprocess.run(f"{sys.executable} -m sfcore show {out} --json | head -1", shell=True, cwd=ROOT,
                           capture_output=True, text=True, timeout=120)
    assert shell.stdout.strip() == "{" and "Traceback" not in shell.stderr and "Error" not in shell.stderr


def test_one_line_errors_before_any_work(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)  # the default results/ folder: not the checkout's, where `make run` wrote one
    blocker = tmp_path / "file"
    blocker.write_text("x")
    cases = [
        (["run", str(CONFIG), "--out", str(blocker)], "is a file"),
        (["run", str(CONFIG), "--out", str(blocker / "below")], "which is a file"),
        (["run", str(CONFIG), "--trials", "10000000"], "GiB"),
        (["validate", str(CONFIG), "--trials", "10000000"], "fewer trials"),
        (["show", str(tmp_path / "nope")], "does not exist"),
    ]
    for argv, message in cases:
        started = time.perf_counter()
        assert main(argv) == 1
        err = capsys.readouterr().err
        assert err.startswith("sfcore: error:") and message in err and err.count("\n") == 1, err
        assert time.perf_counter() - started < 5.0  # refused before planning or simulating


def test_show_reports_a_corrupt_or_incomplete_result(tmp_path, capsys):
    (tmp_path / "results.json").write_text("{not json")
    assert main(["show", str(tmp_path)]) == 1
    assert "corrupt" in capsys.readouterr().err
    (tmp_path / "results.json").write_text(json.dumps({"name": "x"}))
    assert main(["show", str(tmp_path)]) == 1
    assert "incomplete" in capsys.readouterr().err


def test_bare_sfcore_prints_help(capsys):
    assert main([]) == 0
    assert "usage: sfcore" in capsys.readouterr().out


def test_validate_fails_with_file_and_key_on_what_run_would_reject(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)  # validate checks the default results/ folder, which `make run` fills in the checkout
    text = CONFIG.read_text()
    cases = [
        (text.replace("variance = [25.0, 25.0]", "variance = [25.0, 25.0, 25.0]"), "noise.variance"),
        (text.replace("period = 0.001 ", "period = 0.0015"), "noise.period"),
        (text.replace("target = [0.30, 0.20]", "target = [0.9, 0.9]"), "task.target"),
        (text.replace('example = "sr402dd"', 'urdf = "nowhere.urdf"'), "robot.urdf"),
    ]
    for number, (mutated, key) in enumerate(cases):
        path = tmp_path / f"case{number}.toml"
        path.write_text(mutated)
        assert mutated != text, key
        assert main(["validate", str(path)]) == 1
        err = capsys.readouterr().err
        assert err.startswith(f"sfcore: error: {path}") and key in err and err.count("\n") == 1, err
        assert main(["run", str(path), "--out", str(tmp_path / "out"), "--trials", "5"]) == 1
        assert key in capsys.readouterr().err


def test_an_unreachable_scheduler_fails_within_its_timeout(tmp_path, capsys):
    started = time.perf_counter()
    code = main(["sweep", str(ROOT / "configs" / "sweep_gains.toml"), "--set", "motions.planned.k_s=10",
                 "--out", str(tmp_path / "s"), "--scheduler", "tcp://127.0.0.1:9", "--scheduler-timeout", "2"])
    assert code == 1 and time.perf_counter() - started < 15
    err = capsys.readouterr().err
    assert err.startswith("sfcore: error: cannot reach the Dask scheduler") and err.count("\n") == 1, err


def test_hit_picks_axes_and_a_reachable_ball_and_fails_loudly(capsys):
    assert main(["hit", "sr402dd"]) == 0  # planar: axes xy, no z offset
    assert "axes='xy'" in capsys.readouterr().out
    assert main(["hit", "double_pendulum"]) == 0
    assert "axes='yz'" in capsys.readouterr().out
    assert main(["hit", "kinova"]) == 1  # Table I's gains drive its light wrist into a joint limit
    captured = capsys.readouterr()
    assert "hit time none" in captured.out and captured.err.startswith("sfcore: error: the plan ended with status")


def test_suite_runs_resumes_and_reports_per_arm(tmp_path, capsys):
    out = tmp_path / "suite"
    assert main(["suite", "--trials", "40", "--out", str(out), "--arms", "panda"]) == 0
    text = capsys.readouterr().out
    assert "panda" in text and "windup - its line" in text and "optimised - line" in text
    from sfcore.runs.suite import format_suite

    assert "UnreachableError: no ball" in format_suite([{"arm": "x", "error": "UnreachableError: no ball"}])
    first = (out / "panda" / "results.json").read_bytes()
    assert main(["suite", "--trials", "40", "--out", str(out), "--arms", "panda"]) == 0
    assert (out / "panda" / "results.json").read_bytes() == first  # finished tasks are not run again


def test_run_takes_set_overrides(tmp_path, capsys):
    config = ROOT / "configs" / "paper_error_direction.toml"
    assert main(["run", str(config), "--set", "noise.seed=3", "--trials", "10", "--out", str(tmp_path / "r"), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["noise"]["seed"] == 3
    assert main(["run", str(config), "--set", "nosuch=1", "--out", str(tmp_path / "r")]) == 1
    assert "nosuch" in capsys.readouterr().err


def test_cli_run_validate_show_sweep(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["run", str(ROOT / "configs" / "paper_error_direction.toml"), "--out", str(out), "--trials", "30", "--json"]) == 0
    results = json.loads(capsys.readouterr().out)
    assert results["trials"] == 30 and "straight_line" in results["motions"]
    assert main(["show", str(out)]) == 0
    assert "straight_line" in capsys.readouterr().out
    assert main(["validate", str(ROOT / "configs" / "panda_hitting.toml")]) == 0
    assert "valid" in capsys.readouterr().out
    assert main(["sweep", str(ROOT / "configs" / "sweep_gains.toml"), "--set", "motions.planned.k_s=10,35",
                 "--trials", "10", "--out", str(tmp_path / "sw")]) == 0
    assert "2 cases run" in capsys.readouterr().out
    assert main(["sweep", str(ROOT / "configs" / "sweep_gains.toml"), "--set", "k_s"]) == 1
    assert "KEY=V1,V2" in capsys.readouterr().err
    assert main(["show", str(tmp_path)]) == 1


def test_every_subcommand_has_a_description_and_an_example_that_parses():
    import shlex

    from sfcore.runs.cli import EXAMPLES, build_parser

    parser = build_parser()
    subcommands = next(a for a in parser._actions if a.dest == "command").choices
    assert set(subcommands) == set(EXAMPLES)
    for name, sub in subcommands.items():
        text = sub.format_help()
        assert sub.description and "example: sfcore " in text, name
        parser.parse_args(shlex.split(EXAMPLES[name])[1:])  # the example is a valid command line


def test_run_under_a_controller_records_it_and_the_prediction(tmp_path):
    out = tmp_path / "pd"
    run = sfcore("run", CONFIG, "--out", out, "--trials", "50", "--set", "controller.kind=computed_torque",
                 "--set", "controller.frequency_hz=3")
    assert run.wait(timeout=300) == 0, run.stderr.read()
    results = json.loads((out / "results.json").read_text())
    assert results["controller"]["kind"] == "computed_torque" and results["controller"]["frequency_hz"] == 3.0
    for motion in results["motions"].values():
        assert motion["predicted_batting_average"] is None or 0.0 <= motion["predicted_batting_average"] <= 1.0
    assert json.loads((out / "config.json").read_text())["controller"]["kind"] == "computed_torque"


def test_every_command_that_writes_refuses_an_unusable_folder_before_any_work(tmp_path, capsys):
    """`figures`, `predict`, `speed-accuracy`, `feedback bandwidth` and `suite` did their Monte
    Carlo first and then failed on a raw ``[Errno 17]`` (or, the suite, per arm with exit 0)."""
    blocker = tmp_path / "file"
    blocker.write_text("x")
    commands = [["figures"], ["predict"], ["speed-accuracy", "--arms", "sr402dd"], ["paper"],
                ["feedback", "bandwidth", "--arms", "sr402dd"], ["suite", "--arms", "sr402dd"],
                ["sweep", str(CONFIG), "--set", "noise.seed=1,2"], ["run", str(CONFIG)]]
    for command in commands:
        for out, message in ((blocker, "is a file"), (blocker / "below", "which is a file")):
            started = time.perf_counter()
            assert main([*command, "--out", str(out)]) == 1, command
            err = capsys.readouterr().err
            assert err.startswith("sfcore: error: the output folder") and message in err, (command, err)
            assert err.count("\n") == 1 and time.perf_counter() - started < 5.0, command
    assert blocker.read_text() == "x"


def test_worker_counts_below_one_are_refused(tmp_path, capsys):
    """`sfcore sweep --workers 0` ran its cases as if given 1."""
    for argv in (["sweep", str(CONFIG), "--set", "noise.seed=1,2", "--workers", "0", "--out", str(tmp_path / "w")],
                 ["tune", str(CONFIG), "--workers", "-1"]):
        assert main(argv) == 2
        assert "--workers must be a positive integer" in capsys.readouterr().err
    assert not (tmp_path / "w").exists()
    from sfcore.exceptions import InvalidInputError
    from sfcore.runs.config import load_config
    from sfcore.runs.sweep import sweep

    with pytest.raises(InvalidInputError, match="workers"):
        sweep(load_config(CONFIG), {"noise.seed": [1]}, tmp_path / "w", workers=0)
    assert not (tmp_path / "w").exists()


def test_suite_set_takes_controller_keys_only(tmp_path):
    bad = sfcore("suite", "--arms", "sr402dd", "--set", "noise.variance=3", "--out", tmp_path / "s")
    _, err = bad.communicate(timeout=120)
    assert bad.returncode != 0 and "controller keys and" in err
    bad = sfcore("suite", "--arms", "sr402dd", "--set", "controller.kind=mpc", "--out", tmp_path / "s")
    _, err = bad.communicate(timeout=120)
    assert bad.returncode != 0 and "controller.kind" in err and not (tmp_path / "s").exists()
    assert "suite --set: controller.kind must be one of" in err and "paper_hitting.toml" not in err


def test_predict_trials_sets_the_batting_cases_too(monkeypatch):
    """`sfcore predict --trials 200` still ran 1000 trials per batting case."""
    from sfcore.runs import paper

    seen = {}

    class Quiet:
        def format(self):
            return ""

    monkeypatch.setattr(paper, "prediction_validation", lambda trials, seed, progress: seen.update(cov=trials) or Quiet())
    monkeypatch.setattr(paper, "batting_prediction_cases", lambda trials, seed, progress: seen.update(bat=trials) or Quiet())
    assert main(["predict", "--trials", "200", "--no-figures"]) == 0
    assert seen == {"cov": 200, "bat": 200}
    assert main(["predict", "--trials", "200", "--batting-trials", "50", "--no-figures"]) == 0
    assert seen == {"cov": 200, "bat": 50}
    assert main(["predict", "--no-figures"]) == 0
    assert seen == {"cov": 2000, "bat": 1000}


def test_an_unknown_arm_in_the_suite_is_refused_before_any_work(tmp_path, capsys):
    """`sfcore suite --arms nosuch` exited 0 with empty tables."""
    assert main(["suite", "--arms", "nosuch", "--out", str(tmp_path / "s")]) == 1
    err = capsys.readouterr().err
    assert "unknown robot 'nosuch'" in err and not (tmp_path / "s").exists()


def test_a_result_of_another_config_is_replaced_only_when_asked(tmp_path, capsys):
    """`--out` over another config's result replaced it without a word; files that are no result
    at all would have gone too. A rerun of the same config replaces its own."""
    out = tmp_path / "r"
    quick = ["run", "paper_error_direction", "--out", str(out)]
    assert main([*quick, "--trials", "20"]) == 0
    before = (out / "results.json").read_text()
    capsys.readouterr()
    assert main([*quick, "--trials", "30"]) == 1
    err = capsys.readouterr().err
    assert "holds the result of another config ('paper_error_direction'" in err and "--force" in err
    assert (out / "results.json").read_text() == before
    assert main([*quick, "--trials", "20"]) == 0  # the same config: a rerun
    assert main([*quick, "--trials", "30", "--force"]) == 0
    assert json.loads((out / "results.json").read_text())["trials"] == 30
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "notes.txt").write_text("keep me")
    assert main(["run", "paper_error_direction", "--trials", "20", "--out", str(mine)]) == 1
    assert "not an sfcore result" in capsys.readouterr().err and (mine / "notes.txt").is_file()
    assert main(["validate", "paper_error_direction", "--trials", "20", "--out", str(out)]) == 1  # as run would
