from types import SimpleNamespace

import numpy as np
import pytest

import sfcore
from sfcore.runs import Scenario, load_config

Q0_PAPER = np.array([0.988, -1.977])  # DESIGN.md: the posture at p0 = (0.22, 0) on theta2 < 0

# The paper's numbers, read from its shipped configs (the one description of its experiments).
_V, _III_B = load_config("paper_hitting"), load_config("paper_error_direction")
PAPER = SimpleNamespace(
    p0=tuple(_V.task.start), ph=tuple(_V.task.target), pf=tuple(_V.motion("straight_line").end),
    duration=_V.motion("straight_line").duration, ball_diameter=_V.task.ball_diameter, hit_radius=_V.task.hit_radius,
    sample_times=tuple(_III_B.outputs.cloud_times),
)


def random_states(rng, count, n):
    """``(q, v, a)`` of ``count`` random states of an ``n``-joint arm, shape ``(count, n)`` each:
    postures over a whole turn, velocities [rad/s] and accelerations or torques of a few units,
    what the kernel tests compare across algorithms."""
    return rng.uniform(-np.pi, np.pi, (count, n)), rng.normal(0, 2, (count, n)), rng.normal(0, 5, (count, n))


@pytest.fixture(scope="session")
def sr402dd():
    return sfcore.Arm.sr402dd()


@pytest.fixture(scope="session")
def ur5():
    return sfcore.Arm.from_example("ur5")


@pytest.fixture(scope="session")
def section_v():
    """The paper's section V (the shipped paper_hitting config)."""
    return Scenario(_V)


@pytest.fixture(scope="session")
def section_iii_b():
    """The paper's section III-B (the shipped paper_error_direction config)."""
    return Scenario(_III_B)


@pytest.fixture(scope="session")
def line(section_iii_b):
    return section_iii_b.plan("straight_line")


@pytest.fixture(scope="session")
def plan(section_v):
    return section_v.plan("planned")


@pytest.fixture
def rng():
    return np.random.default_rng(12345)


#: Tests that took 1.4 s or more on the 2-core VM (`pytest --durations=60`, 2026-12-16), every
#: parametrisation of each: `make test-fast` (``-m "not slow"``) leaves them out. The rest is the
#: unit tests, under a minute.
SLOW = (
    "tests/test_aba.py::test_monte_carlo_agrees_between_engines",
    "tests/test_api.py::test_cli_paper_json",
    "tests/test_arms.py::test_a_hit_is_planned_on_every_serial_arm_that_loads",
    "tests/test_cli.py::test_an_unreachable_scheduler_fails_within_its_timeout",
    "tests/test_cli.py::test_ctrl_c_during_run_leaves_the_previous_result_untouched",
    "tests/test_cli.py::test_run_under_a_controller_records_it_and_the_prediction",
    "tests/test_cli.py::test_show_into_a_closed_pipe_is_quiet",
    "tests/test_cli.py::test_sigterm_is_treated_as_ctrl_c",
    "tests/test_cli.py::test_suite_runs_resumes_and_reports_per_arm",
    "tests/test_cli.py::test_suite_set_takes_controller_keys_only",
    "tests/test_cli.py::test_two_runs_writing_one_folder_the_second_is_refused_naming_the_first",
    "tests/test_controllability.py::test_modal_gramian_matches_van_loan",
    "tests/test_docs.py::test_commands_of_a_page_run",
    "tests/test_docs.py::test_python_blocks_of_a_page_run_in_order",
    "tests/test_docs.py::test_the_site_builds_strictly",
    "tests/test_docs.py::test_the_maths_renders_offline_from_disk",
    "tests/test_docs.py::test_the_site_links_pages_as_files_so_that_it_works_from_disk",
    "tests/test_feedback_study.py::test_bandwidth_study_table_and_figure",
    "tests/test_feedback_study.py::test_the_closed_loop_prediction_agrees_with_monte_carlo_on_the_line",
    "tests/test_feedback_study.py::test_the_prediction_agrees_under_signal_dependent_noise_on_the_line",
    "tests/test_hostile_inputs.py::test_what_validate_passes_run_does_not_reject",
    "tests/test_optimised.py::test_optimised_beats_the_time_matched_line_on_a_3d_arm",
    "tests/test_optimised.py::test_the_plan_keeps_its_promises",
    "tests/test_paper.py::test_predicted_batting_averages_within_5_points",
    "tests/test_prediction.py::test_3d_hit_probability",
    "tests/test_readme.py::test_the_prediction_page_quotes_the_ur5_batting_averages",
    "tests/test_readme.py::test_the_readme_quotes_what_make_run_prints",
    "tests/test_readme.py::test_the_paper_page_quotes_the_panda_beyond_the_paper",
    "tests/test_run.py::test_every_planned_motion_gets_its_fair_baselines",
    "tests/test_speed_accuracy.py::test_a_small_speed_accuracy_run_on_the_reference_arm",
    "tests/test_sweep.py::test_a_dask_cluster_without_workers_stops_the_sweep_with_a_named_error",
    "tests/test_sweep.py::test_dask_and_local_processes_agree",
    "tests/test_sweep.py::test_sweep_of_16_cases_with_table_and_heatmap",
    "tests/test_tuning.py::test_the_answer_does_not_depend_on_the_number_of_worker_processes",
    "tests/test_tuning.py::test_tuning_improves_the_predicted_batting_average",
    "tests/test_viz.py::test_browser_renders_the_scene",
    "tests/test_viz.py::test_paper_figures_are_written",
    "tests/test_viz.py::test_predicted_ellipses_have_their_colour_and_a_legend_entry",
    "tests/test_viz.py::test_scene_for_a_3d_arm",
    "tests/test_windup.py::test_the_error_runs_along_the_swing_and_it_beats_the_line",
)


def pytest_collection_modifyitems(config, items):
    for item in items:
        if item.nodeid.split("[")[0] in SLOW:
            item.add_marker(pytest.mark.slow)
