"""The ``sfcore`` command line: it parses, dispatches to the wing and prints what it gets back.

``sfcore run CONFIG`` runs an experiment config (a file, or a shipped config by name:
``sfcore run paper_hitting`` is the paper's section V, the main job), ``sfcore sweep`` a grid of
them, ``sfcore validate`` checks a config and ``sfcore show`` prints a finished run. ``sfcore
paper``, ``error-direction``, ``singular``, ``figures`` and ``predict`` are the paper's analyses,
read from its two shipped configs; ``sfcore hit`` plans a hit for a named arm; ``sfcore robots``
lists the loadable arms and ``sfcore configs`` the shipped configs.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..exceptions import SfcoreError


def _print(result: Any, as_json: bool) -> None:
    """A result as its table, or as JSON."""
    print(json.dumps(result.to_dict(), indent=2) if as_json else result.format())  # type: ignore[attr-defined]


def _paper_overrides(args: argparse.Namespace) -> dict[str, object]:
    overrides: dict[str, object] = {"noise.seed": args.seed, "simulation.integrator": args.integrator}
    if args.trials is not None:
        overrides["simulation.trials"] = args.trials
    return overrides


def _cmd_paper(args: argparse.Namespace) -> None:
    from .config import load_config
    from .paper import SECTION_III_B, SECTION_V
    from .run import run_experiment

    everything = {}
    for name in (SECTION_III_B, SECTION_V):
        cfg = load_config(name).with_overrides(_paper_overrides(args))
        out = Path(args.out) / name
        results = everything[name] = run_experiment(cfg, out, progress=False if args.json else None)
        if not args.json:
            print(results.format())
            print(f"\nresults in {out}/ ({results['elapsed_s']:.1f} s)\n")
    if args.json:
        print(json.dumps({name: results.to_dict() for name, results in everything.items()}, indent=2))


def _cmd_error_direction(args: argparse.Namespace) -> None:
    from .config import load_config
    from .paper import SECTION_III_B
    from .planners import StraightLineMotion
    from .run import run_experiment

    cfg = load_config(SECTION_III_B).with_overrides(_paper_overrides(args))
    results = run_experiment(cfg, progress=False if args.json else None)
    clouds = results["motions"]["straight_line"]["error_clouds"]
    if args.json:
        print(json.dumps(clouds, indent=2))
        return
    from ..display import cloud_table

    line = cfg.motion("straight_line", StraightLineMotion)
    variance = (getattr(cfg.noise, "variance", None) or (0.0,))[0]  # the paper's constant noise
    print(f"Section III-B ({cfg.path}): straight line {list(cfg.task.start or ())} -> {list(line.end or ())} m in "
          f"{line.duration} s, noise variance {variance:g} N^2m^2 per joint, {cfg.simulation.trials} "
          f"trials, seed {cfg.noise.seed}, {cfg.simulation.integrator}")
    print(cloud_table(clouds["times_s"], clouds["std_major_mm"], clouds["std_minor_mm"], clouds["angle_to_u1_deg"]))


def _cmd_singular(args: argparse.Namespace) -> None:
    from .paper import SECTION_III_B, sample_times, singular_directions
    from .scenario import Scenario

    scenario = Scenario.load(args.config or SECTION_III_B)
    motion = args.motion or scenario.config.motions[0].name
    trajectory = scenario.plan(motion)
    times = sample_times(scenario) or tuple(np.linspace(0.0, trajectory.duration, 6)[1:])
    print(f"{scenario.arm}: motion {motion!r} of {scenario.config.where}, N = J M^-1 block of eq. (7)")
    _print(singular_directions(scenario.arm, trajectory, (0.0, *times)), args.json)


def _cmd_hit(args: argparse.Namespace) -> None:
    from .arms import hit_near_home
    from .config import parse_assignments

    hit = hit_near_home(args.robot, axes=args.axes, offset=args.offset, direction=args.direction,
                        block_normalized=args.block_normalized, overrides=parse_assignments(args.set_values))
    _print(hit, args.json)
    hit.require_ok()


def _cmd_figures(args: argparse.Namespace) -> None:
    import time

    from .paper import write_paper_figures

    start = time.perf_counter()
    written = write_paper_figures(args.out, trials=args.trials, seed=args.seed, html=not args.no_html)
    for path in written:
        print(path)
    print(f"{len(written)} files in {time.perf_counter() - start:.1f} s")


def _load(args: argparse.Namespace):  # noqa: ANN202
    from .config import load_config, parse_assignments

    cfg = load_config(args.config)
    overrides = parse_assignments(getattr(args, "set_values", None))
    if getattr(args, "trials", None) is not None:
        overrides["simulation.trials"] = args.trials
    if getattr(args, "seed", None) is not None:
        overrides["noise.seed"] = args.seed
    return cfg.with_overrides(overrides) if overrides else cfg


def _cmd_run(args: argparse.Namespace) -> None:
    from .run import run_experiment

    cfg = _load(args)
    out = Path(args.out) if args.out else Path("results") / cfg.name
    results = run_experiment(cfg, out, progress=None if not args.json else False, replace=args.force,
                             scheduler=args.scheduler, scheduler_timeout=args.scheduler_timeout)
    if args.json:
        print(results.to_json())
    else:
        print(results.format())
        print(f"\nresults in {out}/ ({results['elapsed_s']:.1f} s)")


def _cmd_sweep(args: argparse.Namespace) -> None:
    from .config import parse_grid
    from .sweep import sweep

    cfg = _load(args)
    out = Path(args.out) if args.out else Path("results") / f"{cfg.name}_sweep"
    result = sweep(cfg, parse_grid(args.set), out, workers=args.workers, scheduler=args.scheduler,
                   scheduler_timeout=args.scheduler_timeout)
    _print(result, args.json)


def _cmd_validate(args: argparse.Namespace) -> None:
    from .run import prepare

    cfg = _load(args)
    out = Path(args.out) if getattr(args, "out", None) else Path("results") / cfg.name
    scenario, need = prepare(cfg, out, replace=args.force)
    print(f"{args.config}: valid. {scenario.arm} start {scenario.start.round(4).tolist()} target "
          f"{scenario.target.round(4).tolist()}, motions {[m.name for m in cfg.motions]}, {cfg.simulation.trials} "
          f"trials (at most {need / 2**20:.0f} MiB per motion), output {out}/ writable; sha256 {cfg.digest()[:12]}")


def _cmd_show(args: argparse.Namespace) -> None:
    from .results import RunResults

    results = RunResults.load(args.result_dir)
    print(results.to_json() if args.json else results.format())


def _cmd_predict(args: argparse.Namespace) -> None:
    from .paper import batting_prediction_cases, prediction_validation

    trials = args.trials or 2000
    batting = args.batting_trials or args.trials or 1000  # --trials alone sets both
    print(prediction_validation(trials, args.seed, progress=None).format())
    if not args.no_figures:
        from ..viz import save
        from .feedback_study import closest_approach_figure
        from .paper import section_v, write_prediction_figures

        for path in write_prediction_figures(args.out, trials=trials, seed=args.seed):
            print(path)
        for path in save(closest_approach_figure(section_v(), trials, args.seed),
                         Path(args.out) / "prediction_closest_approach"):
            print(path)
    print()
    print(batting_prediction_cases(batting, args.seed, progress=None).format())


def _cmd_tune(args: argparse.Namespace) -> None:
    from .config import parse_assignments
    from .tuning import tune_gains

    cfg = _load(args)
    overrides = parse_assignments(args.set)
    if overrides:
        cfg = cfg.with_overrides(overrides)
    method = args.method or ("unscented" if cfg.controller.kind == "feedforward" else "linear")
    result = tune_gains(cfg, motion=args.motion, generations=args.generations, population=args.population,
                        method=method, seed=args.search_seed, trials=args.trials, workers=args.workers)
    print(result.format())


def _cmd_robots(args: argparse.Namespace) -> None:
    from .arms import robot_catalog

    print(robot_catalog(args.all))


def _study_overrides(set_values: list[str] | None, command: str,
                     allowed: Sequence[str] = ()) -> dict[str, dict[str, Any]]:
    """A study's ``--set``: controller keys (and ``allowed`` others), checked like a run's before any
    work against a task of the paper's; returns them by table, e.g. ``{"controller": {...}, "noise": {...}}``.
    """
    from .config import load_config, parse_assignments
    from .errors import ConfigError

    overrides = parse_assignments(set_values)
    foreign = sorted(k for k in overrides if not k.startswith("controller.") and k not in allowed)
    if foreign:
        what = "controller keys" + (f" and {list(allowed)}" if allowed else "")
        raise ConfigError(f"{command} --set takes {what} only (the tasks are the study's), got {foreign}")
    if overrides:
        template = load_config("paper_hitting")
        try:
            template.with_overrides(overrides)
        except ConfigError as exc:  # the user gave no file: name the option, not the template's path
            raise ConfigError(f"{command} --set: {str(exc).removeprefix(f'{template.path}: ')}") from None
    tables: dict[str, dict[str, Any]] = {"controller": {}, "noise": {}}
    for dotted, value in overrides.items():
        table, name = dotted.split(".", 1)
        tables[table][name] = value
    return tables


def _cmd_suite(args: argparse.Namespace) -> None:
    from .suite import run_suite, suite_arms

    tables = _study_overrides(args.set_values, "suite", ("noise.kind", "noise.torque_fraction"))
    controller, noise = tables["controller"], tables["noise"]
    out = args.out or "results/suite" + "".join(f"_{k}={v}" for k, v in sorted({**controller, **noise}.items()))
    arms = suite_arms(args.arms)
    print(run_suite(out, trials=args.trials, arms=arms, figures=args.figures, controller=controller,
                    noise=noise).format())


def _cmd_which_motion(args: argparse.Namespace) -> None:
    from .suite import suite_arms
    from .which_motion import run_which_motion

    controller = _study_overrides(args.set_values, "which-motion")["controller"]
    out = args.out or ("results/which_motion" + ("_speed" if args.speed else "")
                       + ("_free_start" if args.free_start else "")
                       + "".join(f"_{k}={v}" for k, v in sorted(controller.items())))
    print(run_which_motion(out, trials=args.trials, arms=suite_arms(args.arms), controller=controller,
                           speed=args.speed, free_start=args.free_start).format())


def _cmd_feedback(args: argparse.Namespace) -> None:
    import json

    from .feedback_study import STUDY_ARMS, bandwidth_study, format_bandwidth, prediction_agreement

    if args.study == "agreement":
        arms = [a for a in STUDY_ARMS if not args.arms or a[0] in args.arms]
        print(prediction_agreement(arms, trials=args.trials or 10_000, noise=args.noise, mode=args.mode).format())
        return
    from ..viz import fig_bandwidth, save

    study = bandwidth_study(args.out, trials=args.trials or 1000, arms=args.arms or ("sr402dd", "ur5", "panda"),
                            frequencies=args.frequencies)
    print(format_bandwidth(study))
    out = Path(args.out)
    (out / "bandwidth.json").write_text(json.dumps(study, indent=2))
    for path in save(fig_bandwidth(study), out / "bandwidth"):
        print(path)


def _cmd_speed_accuracy(args: argparse.Namespace) -> None:
    import json

    from ..viz import fig_speed_accuracy, save
    from .speed_accuracy import SPEED_ARMS, format_speed_accuracy, speed_accuracy

    arms = [a for a in SPEED_ARMS if not args.arms or a[0] in args.arms]
    study = speed_accuracy(arms, trials=args.trials, optimised=not args.no_optimised)
    print(format_speed_accuracy(study))
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "speed_accuracy.json").write_text(json.dumps(study, indent=2))
    for path in save(fig_speed_accuracy(study), out / "speed_accuracy"):
        print(path)


def _cmd_configs(args: argparse.Namespace) -> None:
    from .config import CONFIG_DIR, load_config, packaged_configs

    for name in packaged_configs():
        cfg = load_config(name)
        print(f"{name:24} {cfg.robot.example or cfg.robot.urdf}: {[m.name for m in cfg.motions]}")
    print(f"\n(in {CONFIG_DIR}; `sfcore run NAME` runs one, `sfcore run PATH` a file of your own)")


#: One example per subcommand, shown by its ``--help``.
EXAMPLES = {
    "paper": "sfcore paper --trials 200 --out results",
    "error-direction": "sfcore error-direction --trials 500",
    "singular": "sfcore singular paper_hitting --motion planned",
    "hit": "sfcore hit ur5 --direction gramian --set k_s=10",
    "figures": "sfcore figures --out results/figures --trials 200",
    "run": "sfcore run paper_hitting --trials 200 --set motions.planned.k_s=20",
    "sweep": "sfcore sweep sweep_gains --set motions.planned.k_s=0,35 --set motions.planned.k_h=40,75 --workers 2",
    "validate": "sfcore validate configs/ur5_hitting.toml --trials 100000",
    "show": "sfcore show results/paper_hitting",
    "predict": "sfcore predict --trials 500 --no-figures",
    "tune": "sfcore tune paper_hitting --set 'noise.variance=[100.0, 100.0]'",
    "robots": "sfcore robots --all",
    "suite": "sfcore suite --trials 300 --arms ur5 panda",
    "which-motion": "sfcore which-motion --trials 500 --arms sr402dd ur5",
    "configs": "sfcore configs",
    "feedback": "sfcore feedback agreement --arms sr402dd --trials 1000",
    "speed-accuracy": "sfcore speed-accuracy --arms sr402dd --trials 300 --no-optimised",
}


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``sfcore`` command."""
    parser = argparse.ArgumentParser(
        prog="sfcore",
        description="Plan arm motions whose disturbance-induced end-point error runs along the path.",
    )
    from .. import __version__

    parser.add_argument("--version", action="version", version=f"sfcore {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)

    def command(name: str, help: str, **kwargs: Any) -> argparse.ArgumentParser:  # noqa: A002
        """A subcommand whose ``--help`` has a description (default: its help line) and an example."""
        kwargs.setdefault("description", help[0].upper() + help[1:] + ".")
        kwargs.setdefault("epilog", f"example: {EXAMPLES[name]}")
        return sub.add_parser(name, help=help, **kwargs)  # type: ignore[arg-type]

    def paper_options(p: argparse.ArgumentParser, what: str) -> None:
        p.add_argument("--trials", type=int, help=f"Monte Carlo trials (default: the config's, {what})")
        p.add_argument("--seed", type=int, default=0, help="noise seed (default 0)")
        p.add_argument("--integrator", choices=("euler", "rk4"), default="euler",
                       help="semi-implicit Euler (default) or RK4 at the 1 ms control period")
        p.add_argument("--json", action="store_true", help="print JSON instead of a table")

    p = command("paper", help="the paper's two experiments (sections III-B and V) from their shipped configs",
                       description="Run the shipped configs paper_error_direction (section III-B) and paper_hitting "
                                   "(section V) and print their tables; `sfcore configs` shows where they are.")
    paper_options(p, "500 and 1000")
    p.add_argument("--out", default="results", help="parent of the two result folders (default results)")
    p.set_defaults(func=_cmd_paper)
    p = command("error-direction", help="section III-B: error clouds vs the singular vector")
    paper_options(p, "500")
    p.set_defaults(func=_cmd_error_direction)
    p = command("singular", help="singular vectors and values along a config's motion (default: section III-B)")
    p.add_argument("config", nargs="?", help="a config (default: the shipped paper_error_direction)")
    p.add_argument("--motion", help="which motion (default: the config's first)")
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")
    p.set_defaults(func=_cmd_singular)
    p = command("hit", help="plan a hitting motion for an example arm and report it",
                       description="Plan a potential-field hit (Table I gains) from the arm's home posture to a "
                                   "ball near its end point and report it; exits 1 unless the status is 'ok' "
                                   "(statuses: ok, not_reached, not_stopped, joint_limit).",
                       )
    p.add_argument("robot", help="an arm name from `sfcore robots`, e.g. ur5")
    p.add_argument("--offset", type=float, nargs="+", metavar="D",
                   help="target minus the home end point [m], one number per output axis (default: "
                        "0.1 0.15 -0.05, shortened until the ball is in reach)")
    p.add_argument("--axes", help="output axes (default: xyz, or the plane of a planar arm such as sr402dd)")
    p.add_argument("--direction", choices=("N", "gramian", "propagated"), default="N",
                   help="source of the singular-direction force (default N, the paper's)")
    p.add_argument("--block-normalized", action="store_true",
                   help="take u_N1 from the block-normalised N (not the paper's eq. 7)")
    p.add_argument("--set", action="append", dest="set_values", metavar="KEY=VALUE",
                   help="change a gain or planner option, e.g. --set k_s=10 --set time_limit=3 (repeatable; "
                        "k_s, k_h, k_d, their _after, stop_speed, time_limit, ball_diameter, gramian_horizon, "
                        "null_damping)")
    p.add_argument("--json", action="store_true", help="print JSON instead of a report")
    p.set_defaults(func=_cmd_hit)
    p = command("figures", help="write the paper's figures (PNG, SVG) and the meshcat scene (HTML)")
    p.add_argument("--out", default="results/figures", help="output folder (default results/figures)")
    p.add_argument("--trials", type=int, default=500, help="Monte Carlo trials (default 500)")
    p.add_argument("--seed", type=int, default=0, help="noise seed (default 0)")
    p.add_argument("--no-html", action="store_true", help="skip the meshcat scene")
    p.set_defaults(func=_cmd_figures)
    p = command("run", help="run an experiment config (plan, Monte Carlo, results folder)")
    p.add_argument("config", help="a TOML experiment config, or a shipped one by name (`sfcore configs`), "
                                   "e.g. paper_hitting")
    p.add_argument("--out", help="result folder (default results/<name>)")
    p.add_argument("--trials", type=int, help="override simulation.trials")
    p.add_argument("--seed", type=int, help="override noise.seed")
    p.add_argument("--json", action="store_true", help="print results.json instead of a table")
    p.add_argument("--force", action="store_true",
                   help="replace the output folder even if it holds another config's result (a rerun of the same "
                        "config always replaces its own)")
    p.add_argument("--set", action="append", dest="set_values", metavar="KEY=VALUE",
                   help="override a config key, e.g. --set motions.planned.k_s=20 (repeatable)")
    p.add_argument("--scheduler", help="a Dask scheduler address, tcp://HOST:PORT: each motion's trials run on its "
                                       "workers, with a local run's numbers")
    p.add_argument("--scheduler-timeout", type=float, default=10.0,
                   help="seconds to try to reach the scheduler before failing (default 10)")
    p.set_defaults(func=_cmd_run)
    p = command("sweep", help="run a config over a grid of keys, resumably, in parallel")
    p.add_argument("config", help="the base TOML config")
    p.add_argument("--set", action="append", required=True, metavar="KEY=V1,V2,...",
                   help="a dotted key and the values to sweep; repeat for a grid")
    p.add_argument("--out", help="sweep folder (default results/<name>_sweep)")
    p.add_argument("--workers", type=int, default=1, help="local worker processes (default 1)")
    p.add_argument("--scheduler", help="a Dask scheduler address, tcp://HOST:PORT, instead of local processes")
    p.add_argument("--scheduler-timeout", type=float, default=10.0,
                   help="seconds to try to reach the scheduler before failing (default 10)")
    p.add_argument("--trials", type=int, help="override simulation.trials")
    p.add_argument("--seed", type=int, help="override noise.seed")
    p.add_argument("--json", action="store_true", help="print the rows as JSON")
    p.set_defaults(func=_cmd_sweep)
    p = command("validate", help="check a config and the task it describes")
    p.add_argument("config")
    p.add_argument("--out", help="the result folder `run` would write (default results/NAME)")
    p.add_argument("--trials", type=int, help="check with this many trials")
    p.add_argument("--force", action="store_true", help="as run --force: the output folder may be replaced")
    p.add_argument("--set", action="append", dest="set_values", metavar="KEY=VALUE",
                   help="override a config key as run does, e.g. --set controller.kind=pd (repeatable)")
    p.set_defaults(func=_cmd_validate)
    p = command("show", help="print the results of a finished run")
    p.add_argument("result_dir")
    p.add_argument("--json", action="store_true", help="print results.json")
    p.set_defaults(func=_cmd_show)
    p = command("predict", help="predicted error covariance and batting averages against Monte Carlo")
    p.add_argument("--trials", type=int,
                   help="Monte Carlo trials of the covariance check and (unless --batting-trials) of each batting "
                        "case (default 2000 and 1000)")
    p.add_argument("--batting-trials", type=int,
                   help="Monte Carlo trials per batting case (default: --trials, else 1000)")
    p.add_argument("--seed", type=int, default=0, help="noise seed (default 0)")
    p.add_argument("--out", default="results/prediction",
                   help="folder of the figure and scene (default results/prediction)")
    p.add_argument("--no-figures", action="store_true", help="print the tables only")
    p.set_defaults(func=_cmd_predict)
    p = command("tune", help="search the planner's gains for the highest predicted batting average")
    p.add_argument("config", help="a config with a potential_field motion")
    p.add_argument("--motion", help="the motion to tune (default: the first potential_field one)")
    p.add_argument("--set", action="append", metavar="KEY=VALUE",
                   help="override a config key, e.g. noise.variance=[100,100]")
    p.add_argument("--generations", type=int, default=8, help="differential-evolution generations (default 8)")
    p.add_argument("--population", type=int, default=6, help="population multiplier (default 6)")
    p.add_argument("--method", choices=("unscented", "linear"),
                   help="prediction method (default unscented; linear under a controller)")
    p.add_argument("--search-seed", type=int, default=0, help="seed of the search (default 0)")
    p.add_argument("--workers", type=int, help="processes evaluating candidates (default: one per core)")
    p.add_argument("--trials", type=int, help="Monte Carlo trials of the confirmation")
    p.add_argument("--seed", type=int, help="override noise.seed")
    p.set_defaults(func=_cmd_tune)
    p = command("robots", help="list the arms loadable by name")
    p.add_argument("--all", action="store_true", help="also try every other URDF file of example-robot-data")
    p.set_defaults(func=_cmd_robots)
    p = command("suite", help="the arm suite: a hitting task per arm against the time-matched line",
                       description="Calibrate the noise of each arm's task so that the time-matched straight "
                                   "line hits 40 % of the time (predicted, then sampled), run Table I's plan, the "
                                   "aligned hit and the optimised hit beside their fair baselines, print one table. "
                                   "Resumable.",
                       epilog="example: sfcore suite --trials 300 --arms ur5 panda")
    p.add_argument("--trials", type=int, default=1000, help="Monte Carlo trials per motion (default 1000)")
    p.add_argument("--out", help="result folder (default results/suite, or results/suite_KEY=VALUE... with --set)")
    p.add_argument("--arms", nargs="*",
                   help="only these arms; any arm `sfcore robots --all` loads (default: the suite's ten)")
    p.add_argument("--set", action="append", dest="set_values", metavar="controller.KEY=VALUE",
                   help="run every arm under this controller, e.g. --set controller.kind=computed_torque "
                        "--set controller.frequency_hz=2 (the noise is recalibrated under it)")
    p.add_argument("--figures", action="store_true",
                   help="write each arm's figures (among them the error along the paths of the line, the optimised "
                        "hit and the wind-up swing) into its folder")
    p.set_defaults(func=_cmd_suite)
    p = command("which-motion", help="at physical noise, the best motion against the best-timed line and the aligned "
                                     "hit, arm by arm",
                description="On each suite arm at the actuator noise (1 % of the effort limits plus 5 % of the "
                            "command, saturation on): the straight line, the aligned hit and the best motion (the "
                            "optimiser), each at its own best hit time in 0.05-2.0 s within the URDF's limits, "
                            "judged by r95 with its interval and by the batting average where the line hits 50 %. "
                            "Resumable.",
                epilog="example: sfcore which-motion --trials 500 --arms sr402dd ur5")
    p.add_argument("--trials", type=int, default=2000, help="Monte Carlo trials per motion (default 2000)")
    p.add_argument("--speed", action="store_true",
                   help="each motion at the speed the hit needs at the ball: the suite's mean speed, plus or "
                        "minus 20 %%")
    p.add_argument("--free-start", action="store_true",
                   help="also the best motion with its start posture free within the joint limits (a run-up at "
                        "least the task's distance; the wind-up swing one of its starts)")
    p.add_argument("--out", help="result folder (default results/which_motion, or results/which_motion_KEY=VALUE...)")
    p.add_argument("--arms", nargs="*", help="only these arms (default: the suite's ten)")
    p.add_argument("--set", action="append", dest="set_values", metavar="controller.KEY=VALUE",
                   help="run every motion under this controller, e.g. --set controller.kind=computed_torque "
                        "--set controller.frequency_hz=5")
    p.set_defaults(func=_cmd_which_motion)
    p = command("feedback", help="under feedback: the prediction against Monte Carlo, or batting against bandwidth",
                description="agreement: the closed-loop prediction against Monte Carlo on the SR-402DD, the UR5 "
                            "and the Panda under every controller at 2 and 8 Hz. bandwidth: the suite's tasks of "
                            "those arms under feed-forward and computed torque at each bandwidth (resumable), "
                            "the best planner against the time-matched line, a table and a figure.")
    p.add_argument("study", choices=("agreement", "bandwidth"))
    p.add_argument("--trials", type=int, help="Monte Carlo trials per case (default 10000; bandwidth: 1000)")
    p.add_argument("--arms", nargs="*", help="only these arms (sr402dd, ur5, panda)")
    p.add_argument("--noise", choices=("constant", "signal_dependent"), default="constant",
                   help="agreement: the noise model (signal_dependent: 5 %% of the command, or calibrated, its "
                        "variance at the motion's RMS torque)")
    p.add_argument("--mode", choices=("physical", "calibrated"), default="physical",
                   help="agreement: physical noise (1 %% of each effort limit) and the radius scaled to a predicted "
                        "90 %% (default), or the ball kept and the noise scaled to 90 %% at the hit sample")
    p.add_argument("--frequencies", type=float, nargs="*", default=[1.0, 2.0, 5.0, 10.0],
                   help="bandwidth: computed torque's bandwidths [Hz] (default 1 2 5 10)")
    p.add_argument("--out", default="results/bandwidth", help="bandwidth: result folder (default results/bandwidth)")
    p.set_defaults(func=_cmd_feedback)
    p = command("speed-accuracy", help="batting average against the hit speed, constant and signal-dependent noise",
                description="On the SR-402DD, the UR5 and the Panda: the aligned hit and the time-matched line at "
                            "0.5-4 times the mean speed under constant noise and signal-dependent noise of the same "
                            "variance at the mean speed, and the optimised hit's chosen speed; a table and a figure.")
    p.add_argument("--trials", type=int, default=1000, help="Monte Carlo trials per point (default 1000)")
    p.add_argument("--arms", nargs="*", help="only these arms (sr402dd, ur5, panda)")
    p.add_argument("--no-optimised", action="store_true", help="leave out the optimised hits (faster)")
    p.add_argument("--out", default="results/speed_accuracy", help="folder of the JSON and the figure")
    p.set_defaults(func=_cmd_speed_accuracy)
    p = command("configs", help="the configs shipped with sfcore (the paper's experiments, UR5, Panda, a sweep)")
    p.set_defaults(func=_cmd_configs)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``sfcore`` console script.

    Every failure is one line on stderr, ``sfcore: error: ...``, and a non-zero exit: 1 for an
    error, 130 for Ctrl-C and 143 for SIGTERM (what was kept is said), 2 for bad arguments (argparse). A closed
    pipe (``sfcore show ... | head``) ends the command quietly.
    """
    parser = build_parser()
    argv = sys.argv[1:] if argv is None else list(argv)
    if not argv:
        parser.print_help()
        return 0
    args = parser.parse_args(argv)
    for option in ("trials", "batting_trials", "workers"):
        if getattr(args, option, None) is not None and getattr(args, option) < 1:
            print(f"sfcore: error: --{option.replace('_', '-')} must be a positive integer", file=sys.stderr)
            return 2
    from .folders import check_interrupted, interrupts_remembered, last_signal

    try:
        if getattr(args, "out", None):  # every command that writes: an unusable folder fails before any work
            from .folders import check_output_folder

            check_output_folder(Path(args.out))
        with interrupts_remembered():
            args.func(args)
            check_interrupted()  # a Ctrl-C whose exception a C callback dropped still interrupts
        sys.stdout.flush()
    except SfcoreError as exc:
        print(f"sfcore: error: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt as exc:  # Ctrl-C, or SIGTERM (folders.interrupts_remembered)
        kept = {"sweep": "finished cases are kept; rerun the same command to resume",
                "suite": "finished arms are kept; rerun the same command to resume",
                "which-motion": "finished arms are kept; rerun the same command to resume"}
        said = str(exc) or kept.get(args.command, "no result was written")
        print(f"sfcore: interrupted; {said}", file=sys.stderr)
        return 128 + (last_signal[0] if last_signal else signal.SIGINT)
    except BrokenPipeError:
        # the reader went away (e.g. `| head`): say nothing, and keep Python from complaining at exit
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 0
    except MemoryError as exc:
        print(f"sfcore: error: out of memory ({exc or 'no detail'}); use fewer trials", file=sys.stderr)
        return 1
    except OSError as exc:
        print(f"sfcore: error: {exc}", file=sys.stderr)
        return 1
    except Exception as exc:  # a bug of ours: still one line, the traceback on request
        if os.environ.get("SFCORE_DEBUG"):
            raise
        print(f"sfcore: error: unexpected {type(exc).__name__}: {exc} (a bug: please report it; "
              "SFCORE_DEBUG=1 shows the traceback)", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
