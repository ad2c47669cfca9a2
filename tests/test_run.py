"""One run of a config (sfcore.runs.run): the result folder, its keys, the fair baselines."""

import json
from pathlib import Path

import numpy as np
import pytest

from sfcore.runs import RESULTS_SCHEMA, RunResults, load_config, run_experiment

CONFIGS = Path(__file__).parent.parent / "configs"


def test_run_writes_a_result_folder(tmp_path):
    cfg = load_config(CONFIGS / "paper_hitting.toml").with_overrides(
        {"simulation.trials": 100, "outputs.figures": False, "outputs.html": False})
    results = run_experiment(cfg, tmp_path / "run", progress=False)
    for name in ("config.json", "results.json", "arrays.npz"):
        assert (tmp_path / "run" / name).is_file()
    assert RunResults.load(tmp_path / "run") == json.loads(json.dumps(results.to_dict()))
    assert json.loads((tmp_path / "run" / "config.json").read_text()) == cfg.raw
    arrays = np.load(tmp_path / "run" / "arrays.npz")
    assert arrays["planned.miss_distance"].shape == (100,)
    # the paper's motions pass the ball once: their first passes are their closest approaches
    for name, motion in results["motions"].items():
        assert motion["first_pass_apart_trials"] == 0 and motion["first_pass_r95_mm"] == motion["r95_mm"], name
        assert np.array_equal(arrays[f"{name}.first_pass_miss"], arrays[f"{name}.miss_distance"])
    assert results["motions"]["planned"]["batting_average_at"]["50"]["trials"] == 50
    assert set(results["motions"]["planned"]) >= {k.split(".")[2].split(" ")[0] for k in RESULTS_SCHEMA
                                                  if k.startswith("motions.NAME.") and "baseline" not in k
                                                  and "matched" not in k and "clouds" not in k and "error" not in k}


def test_every_planned_motion_gets_its_fair_baselines(tmp_path):
    cfg = load_config(CONFIGS / "paper_hitting.toml").with_overrides({"simulation.trials": 200})
    results = run_experiment(cfg, tmp_path / "r", progress=False)
    motions = results["motions"]
    assert list(motions) == ["planned", "planned_k_s_zero", "planned_time_matched", "aligned",
                             "aligned_time_matched", "straight_line"]
    matched = motions["planned_time_matched"]
    assert matched["baseline"] == "time_matched" and matched["matched_to"] == "planned"
    # the retimed line passes the ball at the planned hit time, within one control period
    assert abs(matched["hit_time_s"] - motions["planned"]["hit_time_s"]) <= cfg.simulation.dt
    assert motions["planned_k_s_zero"]["baseline"] == "k_s_zero"
    d = matched["difference_from_matched"]
    assert matched["difference_ci95"][0] <= d <= matched["difference_ci95"][1]
    assert d == pytest.approx(motions["planned"]["batting_average"] - matched["batting_average"])
    for m in motions.values():
        assert 0 <= m["cloud_angle_to_tangent_deg"] <= 90 and len(m["normal_std_mm"]) == 1
        assert 0 <= m["cloud_mean_angle_to_tangent_deg"] <= 90
    assert "straight_line" not in {m.get("baseline") for m in motions.values()}  # the paper's line is the config's


def test_error_clouds_are_reported_at_the_configured_times(tmp_path):
    cfg = load_config("paper_error_direction").with_overrides({"simulation.trials": 100})
    clouds = run_experiment(cfg, progress=False)["motions"]["straight_line"]["error_clouds"]
    assert clouds["times_s"] == pytest.approx(list(cfg.outputs.cloud_times))
    assert all(angle <= 5.0 for angle in clouds["angle_to_u1_deg"])  # section III-B: along u_N1
    assert "angle to u_N1" in run_experiment(cfg, progress=False).format()


def test_a_run_with_streamed_statistics_reports_the_full_arrays_numbers():
    """Issue 21: ``[simulation] keep = "statistics"`` keeps each trial's closest approach and the
    clouds the summary reads, and results.json is the same, number for number."""
    cfg = load_config("paper_hitting").with_overrides({"simulation.trials": 200, "outputs.cloud_times": [0.05, 0.1],
                                                       "outputs.figures": False, "outputs.html": False,
                                                       "outputs.batting_average_at": [50]})
    full = run_experiment(cfg, progress=False).to_dict()
    streamed = run_experiment(cfg.with_overrides({"simulation.keep": "statistics"}), progress=False).to_dict()
    assert streamed["motions"] == full["motions"] and len(full["motions"]) >= 5
    assert streamed["config_sha256"] != full["config_sha256"]
    assert cfg.with_overrides({"simulation.keep": "all"}).digest() == cfg.digest()  # the default keeps digests


def test_streamed_statistics_refuse_figures_before_work():
    from sfcore.runs import ConfigValueError

    cfg = load_config("paper_hitting")
    with pytest.raises(ConfigValueError, match=r"simulation.keep.*outputs.figures = true"):
        cfg.with_overrides({"simulation.keep": "statistics", "outputs.figures": True})


def test_a_motion_whose_planner_fails_is_its_own_cell_and_the_others_still_run(tmp_path, monkeypatch):
    """Issue 30: in the suite, one motion that raised (a redundant UR5 whose joints ran away) lost
    the arm's whole row. Now its cell holds the error, and every other motion is planned, sampled
    and compared; the table says which failed and why."""
    from sfcore import UnreachableError
    from sfcore.runs.scenario import Scenario

    planned = Scenario.plan_motion

    def aligned_fails(self, motion):
        if motion.name == "aligned":
            raise UnreachableError("the redundant arm could not follow the path: its joints run away at t = 0.1 s")
        return planned(self, motion)

    monkeypatch.setattr(Scenario, "plan_motion", aligned_fails)
    cfg = load_config(CONFIGS / "paper_hitting.toml").with_overrides({"simulation.trials": 50})
    results = run_experiment(cfg, tmp_path / "r", progress=False)
    motions = results["motions"]
    assert motions["aligned"] == {"kind": "aligned", "status": "error", "error": "UnreachableError: "
                                  + str(motions["aligned"]["error"]).split(": ", 1)[1]}
    assert "joints run away" in motions["aligned"]["error"] and "motions.aligned" in motions["aligned"]["error"]
    assert "aligned_time_matched" not in motions  # a baseline of nothing
    for name in ("planned", "planned_k_s_zero", "planned_time_matched", "straight_line"):
        assert motions[name]["trials"] == 50
    assert motions["planned_time_matched"]["difference_from_matched"] is not None
    text = RunResults.load(tmp_path / "r").format()
    assert "aligned" in text and "not planned" in text and "joints run away" in text


def test_a_run_whose_every_motion_fails_raises_the_first_error(tmp_path, monkeypatch):
    from sfcore import UnreachableError
    from sfcore.runs.scenario import Scenario

    def fails(self, motion):
        raise UnreachableError(f"{motion.name} cannot be reached")

    monkeypatch.setattr(Scenario, "plan_motion", fails)
    cfg = load_config(CONFIGS / "paper_hitting.toml").with_overrides({"simulation.trials": 20})
    with pytest.raises(UnreachableError, match="planned cannot be reached"):
        run_experiment(cfg, tmp_path / "r", progress=False)
    assert not (tmp_path / "r" / "results.json").exists()


def test_a_run_through_a_pipe_says_what_it_does_stage_by_stage(tmp_path, capsys):
    """Issue 32: piped to a file, a run printed nothing for minutes (its bars are for a terminal).
    Each planning stage and each Monte Carlo now has a line when it starts and one when it ends,
    on standard error, and a long stage one every 5 s (sfcore.runs.progress)."""
    cfg = load_config(CONFIGS / "paper_hitting.toml").with_overrides(
        {"simulation.trials": 50, "outputs.figures": False, "outputs.html": False})
    run_experiment(cfg, tmp_path / "r")  # progress=None: lines, since stderr is no terminal here
    err = capsys.readouterr().err.splitlines()
    for stage in ("planning planned (potential_field)", "planning planned_time_matched (baseline)",
                  "Monte Carlo planned: 50 trials", "Monte Carlo straight_line: 50 trials"):
        assert f"{stage} ..." in err and any(line.startswith(f"{stage}: ") for line in err), (stage, err)
    run_experiment(cfg, tmp_path / "r", progress=False)
    assert capsys.readouterr().err == ""
