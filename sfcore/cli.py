"""The ``sfcore`` command line.

``sfcore run CONFIG`` runs an experiment config (``configs/paper_hitting.toml`` is the paper's
section V, the main job), ``sfcore sweep`` a grid of them, ``sfcore validate`` checks a config and
``sfcore show`` prints a finished run. ``sfcore paper``, ``error-direction``, ``singular`` and
``figures`` are the paper's reference experiments without a config; ``sfcore hit`` plans a hit for
an example arm; ``sfcore robots`` lists the loadable arms.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from collections.abc import Sequence
from pathlib import Path

from .exceptions import SfcoreError


def _cmd_paper(args: argparse.Namespace) -> None:
    from .experiments import hitting_study

    report = hitting_study(trials=args.trials, counts=(50,), seed=args.seed,
                           integrator=args.integrator, progress=False if args.json else None)
    print(json.dumps(report.to_dict(), indent=2) if args.json else report.format())


def _cmd_error_direction(args: argparse.Namespace) -> None:
    from .experiments import PAPER, error_direction_study

    clouds = error_direction_study(trials=args.trials, seed=args.seed, integrator=args.integrator,
                                   progress=False if args.json else None)
    if args.json:
        print(json.dumps({
            "times_s": clouds.times.tolist(),
            "std_major_mm": (1e3 * clouds.std_major).tolist(),
            "std_minor_mm": (1e3 * clouds.std_minor).tolist(),
            "angle_to_u1_deg": clouds.angle_to_u1.tolist(),
        }, indent=2))
        return
    print(f"Section III-B: straight line {PAPER.p0} -> {PAPER.pf} m in {PAPER.duration} s, noise "
          f"variance {PAPER.noise_var_direction:g} N^2m^2 per joint, {args.trials} trials, "
          f"seed {args.seed}, {args.integrator}")
    print(clouds.table())


def _cmd_singular(args: argparse.Namespace) -> None:
    from .experiments import PAPER, reference_line, singular_directions
    from .model import Arm

    arm = Arm.sr402dd()
    line = reference_line(arm)
    print(f"SR-402DD (l1 = l2 = 0.2 m, theta2 < 0), straight line {PAPER.p0} -> {PAPER.pf} m, "
          "N = J M^-1 block of eq. (7)")
    print(singular_directions(arm, line, (0.0, *PAPER.sample_times)))


def _planar_axes(name: str) -> str:
    """``"xyz"``, or the two world axes an arm moves in when all its joints turn about one
    world axis (the SR-402DD about z: ``"xy"``).
    """
    import numpy as np
    import pinocchio as pin

    from .model import Arm

    arm = Arm.from_example(name)
    pin.computeJointJacobians(arm.model, arm.data, arm.pin_q(arm.q_home))
    axes = []
    for j in range(1, arm.model.njoints):
        motion = np.asarray(pin.getJointJacobian(arm.model, arm.data, j, pin.WORLD)[:, arm.model.joints[j].idx_v])
        axes.append(motion[3:] / max(np.linalg.norm(motion[3:]), 1e-12))
    common = axes[0]
    if all(np.linalg.norm(np.cross(common, a)) < 1e-9 for a in axes):
        k = int(np.argmax(np.abs(common)))
        if abs(abs(common[k]) - 1.0) < 1e-9:
            return "".join(c for i, c in enumerate("xyz") if i != k)
    return "xyz"


def _cmd_hit(args: argparse.Namespace) -> None:
    import numpy as np

    from .exceptions import PlanningError, UnreachableError
    from .experiments import singular_directions
    from .ik import solve_ik
    from .model import Arm
    from .planning import plan_hitting
    from .statistics import mean_tangent_angle

    pin_axes = args.axes or _planar_axes(args.robot)
    arm = Arm.from_example(args.robot, axes=pin_axes, num_threads=1)
    start = arm.position(arm.q_home)
    if args.offset is not None:
        if len(args.offset) != arm.m:
            raise UnreachableError(f"--offset needs {arm.m} numbers for the axes {arm.axes!r}, got {len(args.offset)}")
        target = start + np.asarray(args.offset)
    else:  # a reachable ball about 0.1-0.2 m from the home end point: the first of a few tries
        base = np.array([0.1, 0.15, -0.05])[: arm.m]
        tries = [sign * scale * base for scale in (1.0, 0.5) for sign in (1, -1)]
        tries += [scale * np.roll(base, 1) * sign for scale in (1.0, 0.5) for sign in (1, -1)]
        for offset in tries:
            try:
                solve_ik(arm, start + offset, arm.q_home, tol=1e-8)
            except UnreachableError:
                continue
            target = start + offset
            break
        else:
            raise UnreachableError(f"no ball tried near the home end point {np.round(start, 4)} is in reach; "
                                   "give one with --offset")
    plan = plan_hitting(arm, target, q0=arm.q_home, block_normalized=args.block_normalized,
                        direction=args.direction)
    print(f"{arm}: potential-field hit from {np.round(start, 4)} to {np.round(target, 4)} m "
          f"(Table I gains, gravity compensated, direction {args.direction})")
    hit = "none" if plan.hit_time is None else f"{plan.hit_time:.3f} s"
    print(f"status {plan.status}, hit time {hit}, stop time {plan.duration:.3f} s")
    if plan.hit_time is not None:
        mean, worst = mean_tangent_angle(arm, plan, direction="gramian" if args.direction == "gramian" else "N")
        print(f"angle error direction / tangent before the hit: mean {mean:.1f} deg, max {worst:.1f} deg")
        times = tuple(np.linspace(0.0, plan.hit_time, 5))
        print(singular_directions(arm, plan, times))
    if plan.status != "ok":
        raise PlanningError(f"the plan ended with status {plan.status!r} at t = {plan.duration:.3f} s "
                            "(see `sfcore hit --help` for the statuses)")


def _cmd_figures(args: argparse.Namespace) -> None:
    import time

    from .viz.paper import write_paper_figures

    start = time.perf_counter()
    written = write_paper_figures(args.out, trials=args.trials, seed=args.seed, html=not args.no_html)
    for path in written:
        print(path)
    print(f"{len(written)} files in {time.perf_counter() - start:.1f} s")


def _load(args: argparse.Namespace):  # noqa: ANN202
    from .config import load_config

    cfg = load_config(args.config)
    overrides = {}
    if getattr(args, "set_values", None):
        from .config import ConfigError, parse_value

        for item in args.set_values:
            key, sep, value = item.partition("=")
            if not sep or not key.strip():
                raise ConfigError(f"--set {item!r} should look like KEY=VALUE, e.g. noise.variance=[100,100]")
            overrides[key.strip()] = parse_value(value.strip())
    if getattr(args, "trials", None) is not None:
        overrides["simulation.trials"] = args.trials
    if getattr(args, "seed", None) is not None:
        overrides["noise.seed"] = args.seed
    return cfg.with_overrides(overrides) if overrides else cfg


def _cmd_run(args: argparse.Namespace) -> None:
    from .batch import format_results, run_experiment

    cfg = _load(args)
    out = Path(args.out) if args.out else Path("results") / cfg.name
    results = run_experiment(cfg, out, progress=None if not args.json else False)
    if args.json:
        print(json.dumps(results, indent=2))
    else:
        print(format_results(results))
        print(f"\nresults in {out}/ ({results['elapsed_s']:.1f} s)")


def _parse_sets(items: list[str]) -> dict[str, list]:
    from .config import ConfigError, parse_value

    grid: dict[str, list] = {}
    for item in items:
        key, sep, values = item.partition("=")
        if not sep or not key or not values:
            raise ConfigError(f"--set {item!r} should look like KEY=V1,V2,... e.g. motions.planned.k_s=10,35")
        grid[key.strip()] = [parse_value(v.strip()) for v in _split_values(values)]
    return grid


def _split_values(text: str) -> list[str]:
    """Split on commas that are not inside brackets, so that vectors can be swept."""
    parts, depth, current = [], 0, ""
    for char in text:
        depth += char == "["
        depth -= char == "]"
        if char == "," and depth == 0:
            parts.append(current)
            current = ""
        else:
            current += char
    return [*parts, current]


def _cmd_sweep(args: argparse.Namespace) -> None:
    from .batch import sweep

    cfg = _load(args)
    grid = _parse_sets(args.set)
    out = Path(args.out) if args.out else Path("results") / f"{cfg.name}_sweep"
    result = sweep(cfg, grid, out, workers=args.workers, scheduler=args.scheduler,
                   scheduler_timeout=args.scheduler_timeout)
    if args.json:
        print(json.dumps({"table": str(result.table), "ran": result.ran, "skipped": result.skipped,
                          "rows": result.rows}, indent=2))
        return
    keys = list(grid)
    metrics = [k for k in result.rows[0] if k.endswith(".batting_average")] if result.rows else []
    print("  ".join(f"{k:>22}" for k in keys + metrics))
    for row in result.rows:
        cells = [f"{row[k]!s:>22}" for k in keys] + [f"{100 * row[k]:21.1f}%" for k in metrics]
        print("  ".join(cells))
    print(f"\n{result.ran} cases run, {result.skipped} already done; table {result.table}")


def _cmd_validate(args: argparse.Namespace) -> None:
    from .batch import build_arm, check_memory, check_output_folder, task_points, validate_task

    cfg = _load(args)
    arm = build_arm(cfg)
    validate_task(cfg, arm)
    _, start, target = task_points(cfg, arm)
    need = check_memory(cfg, arm.m, arm.n)
    out = Path(args.out) if getattr(args, "out", None) else Path("results") / cfg.name
    check_output_folder(out)
    print(f"{args.config}: valid. {arm} start {start.round(4).tolist()} target {target.round(4).tolist()}, "
          f"motions {[m.name for m in cfg.motions]}, {cfg.simulation.trials} trials (at most "
          f"{need / 2**20:.0f} MiB per motion), output {out}/ writable; sha256 {cfg.digest()[:12]}")


def _cmd_show(args: argparse.Namespace) -> None:
    from .batch import format_results, load_results

    results = load_results(args.result_dir)
    print(json.dumps(results, indent=2) if args.json else format_results(results))


def _cmd_predict(args: argparse.Namespace) -> None:
    from .experiments import batting_prediction_cases, format_prediction_rows, prediction_validation

    print(f"Predicted / Monte Carlo error covariance, SR-402DD, {args.trials} trials, seed {args.seed}")
    print("(ratios of variances along the principal axis and across it; angle between principal axes)")
    print(format_prediction_rows(prediction_validation(args.trials, args.seed)))
    if not args.no_figures:
        from .viz.paper import write_prediction_figures

        for path in write_prediction_figures(args.out, trials=args.trials, seed=args.seed):
            print(path)
    print(f"\nPredicted and Monte Carlo batting averages ({args.batting_trials} trials, hit radius 8 mm)")
    print(f"{'case':34}{'linear':>9}{'unscented':>11}  Monte Carlo")
    for case in batting_prediction_cases(args.batting_trials, args.seed):
        print(f"{case.case:34}{100 * case.predicted_linear:8.1f}%{100 * case.predicted_unscented:10.1f}%  "
              f"{case.monte_carlo}")


def _cmd_tune(args: argparse.Namespace) -> None:
    from .config import parse_value
    from .tuning import tune_gains

    cfg = _load(args)
    overrides = {}
    for item in args.set or []:
        key, _, value = item.partition("=")
        overrides[key.strip()] = parse_value(value.strip())
    if overrides:
        cfg = cfg.with_overrides(overrides)
    result = tune_gains(cfg, motion=args.motion, generations=args.generations, population=args.population,
                        method=args.method, seed=args.search_seed, trials=args.trials, workers=args.workers)
    print(result.format())


def _cmd_robots(args: argparse.Namespace) -> None:
    import warnings

    from .model import Arm
    from .robots import EXAMPLE_ARMS, shipped_urdfs

    for arm in EXAMPLE_ARMS.values():
        print(f"{arm.name:16} tip {arm.tip:24} {arm.description}")
    if not args.all:
        print("\n(`sfcore robots --all` tries every other URDF of example-robot-data by its file name)")
        return
    print("\nother URDF files of example-robot-data, by name:")
    for name in shipped_urdfs():
        if name in EXAMPLE_ARMS:
            continue
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            try:
                loaded = Arm.from_example(name)
                verdict = f"serial arm, n = {loaded.n}, tip {loaded.tip}"
            except SfcoreError as exc:
                verdict = f"not loadable as is: {type(exc).__name__}: {str(exc).split(';')[0][:90]}"
        print(f"  {name:32} {verdict}")


def _cmd_suite(args: argparse.Namespace) -> None:
    from .suite import SUITE_ARMS, format_suite, run_suite

    arms = [a for a in SUITE_ARMS if not args.arms or a[0] in args.arms]
    rows = run_suite(args.out, trials=args.trials, arms=arms)
    print(format_suite(rows))
    print(f"\nresults in {args.out}/ (one folder per arm; rerun to resume)")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``sfcore`` command."""
    parser = argparse.ArgumentParser(
        prog="sfcore",
        description="Plan arm motions whose disturbance-induced end-point error runs along the path.",
    )
    from . import __version__

    parser.add_argument("--version", action="version", version=f"sfcore {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)

    def common(p: argparse.ArgumentParser, trials: int) -> None:
        p.add_argument("--trials", type=int, default=trials,
                       help=f"number of Monte Carlo trials (default {trials})")
        p.add_argument("--seed", type=int, default=0, help="noise seed (default 0)")
        p.add_argument("--integrator", choices=("euler", "rk4"), default="euler",
                       help="semi-implicit Euler (default) or RK4 at the 1 ms control period")
        p.add_argument("--json", action="store_true", help="print JSON instead of a table")

    p = sub.add_parser("paper", help="section V: planned motion vs straight line, batting averages")
    common(p, 1000)
    p.set_defaults(func=_cmd_paper)
    p = sub.add_parser("error-direction", help="section III-B: error clouds vs the singular vector")
    common(p, 500)
    p.set_defaults(func=_cmd_error_direction)
    p = sub.add_parser("singular", help="SR-402DD singular vectors along the straight line")
    p.set_defaults(func=_cmd_singular)
    p = sub.add_parser("hit", help="plan a hitting motion for an example arm and report it",
                       description="Plan a potential-field hit (Table I gains) from the arm's home posture to a "
                                   "ball near its end point and report it; exits 1 unless the status is 'ok' "
                                   "(statuses: ok, not_reached, not_stopped, joint_limit).",
                       epilog="example: sfcore hit ur5 --direction gramian")
    p.add_argument("robot", help="an arm name from `sfcore robots`, e.g. ur5")
    p.add_argument("--offset", type=float, nargs="+", metavar="D",
                   help="target minus the home end point [m], one number per output axis (default: "
                        "0.1 0.15 -0.05, shortened until the ball is in reach)")
    p.add_argument("--axes", help="output axes (default: xyz, or the plane of a planar arm such as sr402dd)")
    p.add_argument("--direction", choices=("N", "gramian", "propagated"), default="N",
                   help="source of the singular-direction force (default N, the paper's)")
    p.add_argument("--block-normalized", action="store_true",
                   help="take u_N1 from the block-normalised N (not the paper's eq. 7)")
    p.set_defaults(func=_cmd_hit)
    p = sub.add_parser("figures", help="write the paper's figures (PNG, SVG) and the meshcat scene (HTML)")
    p.add_argument("--out", default="results/figures", help="output folder (default results/figures)")
    p.add_argument("--trials", type=int, default=500, help="Monte Carlo trials (default 500)")
    p.add_argument("--seed", type=int, default=0, help="noise seed (default 0)")
    p.add_argument("--no-html", action="store_true", help="skip the meshcat scene")
    p.set_defaults(func=_cmd_figures)
    p = sub.add_parser("run", help="run an experiment config (plan, Monte Carlo, results folder)")
    p.add_argument("config", help="a TOML experiment config, e.g. configs/paper_hitting.toml")
    p.add_argument("--out", help="result folder (default results/<name>)")
    p.add_argument("--trials", type=int, help="override simulation.trials")
    p.add_argument("--seed", type=int, help="override noise.seed")
    p.add_argument("--json", action="store_true", help="print results.json instead of a table")
    p.add_argument("--set", action="append", dest="set_values", metavar="KEY=VALUE",
                   help="override a config key, e.g. --set motions.planned.k_s=20 (repeatable)")
    p.set_defaults(func=_cmd_run)
    p = sub.add_parser("sweep", help="run a config over a grid of keys, resumably, in parallel")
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
    p = sub.add_parser("validate", help="check a config and the task it describes")
    p.add_argument("config")
    p.add_argument("--out", help="the result folder `run` would write (default results/NAME)")
    p.add_argument("--trials", type=int, help="check with this many trials")
    p.set_defaults(func=_cmd_validate)
    p = sub.add_parser("show", help="print the results of a finished run")
    p.add_argument("result_dir")
    p.add_argument("--json", action="store_true", help="print results.json")
    p.set_defaults(func=_cmd_show)
    p = sub.add_parser("predict", help="predicted error covariance and batting averages against Monte Carlo")
    p.add_argument("--trials", type=int, default=2000,
                   help="Monte Carlo trials of the covariance check (default 2000)")
    p.add_argument("--batting-trials", type=int, default=1000,
                   help="Monte Carlo trials per batting case (default 1000)")
    p.add_argument("--seed", type=int, default=0, help="noise seed (default 0)")
    p.add_argument("--out", default="results/prediction",
                   help="folder of the figure and scene (default results/prediction)")
    p.add_argument("--no-figures", action="store_true", help="print the tables only")
    p.set_defaults(func=_cmd_predict)
    p = sub.add_parser("tune", help="search the planner's gains for the highest predicted batting average")
    p.add_argument("config", help="a config with a potential_field motion")
    p.add_argument("--motion", help="the motion to tune (default: the first potential_field one)")
    p.add_argument("--set", action="append", metavar="KEY=VALUE",
                   help="override a config key, e.g. noise.variance=[100,100]")
    p.add_argument("--generations", type=int, default=8, help="differential-evolution generations (default 8)")
    p.add_argument("--population", type=int, default=6, help="population multiplier (default 6)")
    p.add_argument("--method", choices=("unscented", "linear"), default="unscented", help="prediction method")
    p.add_argument("--search-seed", type=int, default=0, help="seed of the search (default 0)")
    p.add_argument("--workers", type=int, help="processes evaluating candidates (default: one per core)")
    p.add_argument("--trials", type=int, help="Monte Carlo trials of the confirmation")
    p.add_argument("--seed", type=int, help="override noise.seed")
    p.set_defaults(func=_cmd_tune)
    p = sub.add_parser("robots", help="list the arms loadable by name")
    p.add_argument("--all", action="store_true", help="also try every other URDF file of example-robot-data")
    p.set_defaults(func=_cmd_robots)
    p = sub.add_parser("suite", help="the arm suite: a hitting task per arm against the time-matched line",
                       description="Calibrate the noise of each arm's task so that the time-matched straight "
                                   "line is predicted to hit 40 %% of the time, run Table I's plan and the aligned "
                                   "hit beside their fair baselines, print one table. Resumable.",
                       epilog="example: sfcore suite --trials 300 --arms ur5 panda")
    p.add_argument("--trials", type=int, default=1000, help="Monte Carlo trials per motion (default 1000)")
    p.add_argument("--out", default="results/suite", help="result folder (default results/suite)")
    p.add_argument("--arms", nargs="*", help="only these arms")
    p.set_defaults(func=_cmd_suite)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``sfcore`` console script.

    Every failure is one line on stderr, ``sfcore: error: ...``, and a non-zero exit: 1 for an
    error, 130 for Ctrl-C (what was kept is said), 2 for bad arguments (argparse). A closed
    pipe (``sfcore show ... | head``) ends the command quietly.
    """
    parser = build_parser()
    argv = sys.argv[1:] if argv is None else list(argv)
    if not argv:
        parser.print_help()
        return 0
    args = parser.parse_args(argv)
    if getattr(args, "trials", None) is not None and args.trials < 1:
        print("sfcore: error: --trials must be a positive integer", file=sys.stderr)
        return 2
    try:
        args.func(args)
        sys.stdout.flush()
    except SfcoreError as exc:
        print(f"sfcore: error: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        kept = {"run": "an earlier result folder is left as it was; no partial one is written",
                "sweep": "finished cases are kept; rerun the same command to resume"}
        print(f"sfcore: interrupted; {kept.get(args.command, 'nothing was written')}", file=sys.stderr)
        return 130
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
