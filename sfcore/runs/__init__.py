"""The application wing: experiment configs, runs, sweeps, tuning, the arm suite, the paper's
analyses and the command line, all on top of the core (``sfcore``), which never imports it.

Data flows one way: a TOML config (`config`) becomes a
`Scenario` (the arm loaded once, the task solved once, motions
planned by name), which a run (`run`) simulates and summarises into
`RunResults` in a result folder written whole
(`folders`); sweeps, tuning and the suite are many runs. Their errors (`errors`: a config that
cannot be used, a sweep that cannot run, a folder that cannot be written) are `sfcore.SfcoreError`.
"""

from .arms import QuickHit, hit_near_home, planar_axes, reachable_offset, robot_catalog
from .config import CONFIG_DIR, SCHEMA, ExperimentConfig, from_dict, load_config, packaged_configs
from .errors import (
    ConfigError,
    ConfigSyntaxError,
    ConfigTypeError,
    ConfigValueError,
    FolderBusyError,
    MissingConfigKeyError,
    OutputFolderError,
    SweepError,
    UnknownConfigKeyError,
)
from .folders import result_folder, write_atomic
from .paper import section_iii_b, section_v, singular_directions
from .results import RESULTS_SCHEMA, RunResults
from .run import run_experiment
from .scenario import Scenario
from .suite import SUITE_ARMS, SuiteResult, run_suite
from .sweep import SweepResult, sweep
from .tuning import TuningResult, tune_gains

__all__ = [
    "ConfigError", "ConfigSyntaxError", "ConfigTypeError", "ConfigValueError", "FolderBusyError",
    "MissingConfigKeyError", "OutputFolderError", "SweepError", "UnknownConfigKeyError",
    "CONFIG_DIR", "RESULTS_SCHEMA", "SCHEMA", "SUITE_ARMS", "ExperimentConfig", "QuickHit", "RunResults",
    "Scenario", "SuiteResult", "SweepResult", "TuningResult", "from_dict", "hit_near_home", "load_config",
    "packaged_configs", "planar_axes", "reachable_offset", "result_folder", "robot_catalog", "run_experiment",
    "run_suite", "section_iii_b", "section_v", "singular_directions", "sweep", "tune_gains", "write_atomic",
]
