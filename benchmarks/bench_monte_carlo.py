"""Monte Carlo throughput: sfcore against the ABA ceiling, a hand-written loop and MuJoCo's rollout.

For each arm (SR-402DD, UR5, Panda), a 0.399 s line played back under torque noise at 1 ms, with
the end point recorded every step, at 100, 1000 and 10000 trials:

- sfcore:   ``sfcore.monte_carlo`` (noise generation, integration, end points, all included),
            with its default compiled ABA (``sfcore.aba``);
- ceiling:  the same ABA work (the lane kernel, `sfcore.aba_lanes`) as bare compiled calls laid out
            as sfcore's kernel runs it (one call
            per block of trials over the whole horizon, blocks over the threads), nothing else;
- Pinocchio ceiling: the same number of bare ``pinocchio.abaInParallel`` calls (the issue's
            ceiling; sfcore's own loop on Pinocchio's ABA is ``dynamics="pinocchio"``);
- loop:     what a user would write by hand, ``pin.aba`` + ``pin.forwardKinematics`` per trial
            per step in Python (run on 20 trials and reported as a rate);
- MuJoCo:   ``mujoco.rollout`` on the same URDF (see ``_mujoco_model.py``: model checked equal to
            Pinocchio's and its noisy end points to sfcore's before timing), the same noise drawn
            the same way, controls assembled, a tip-site sensor, one thread per core.

Then the controllers' rows (each controller's Monte Carlo against the feed-forward one, per
trial-step; computed torque with a delay takes the RNEA-then-ABA path; feed-forward under
signal-dependent noise the closed loop's path), the contention rows (UR5, 1000 trials, while
another process keeps one core busy: the default threads against one thread), the planning time
per simulated second for each direction source, and the prediction against sampling.

Throughput is in trial-steps per second, best of ``--repeats`` runs; ``spread`` is the slowest
over the best sfcore run; ``peak MB`` is tracemalloc's peak during one more sfcore run. GFLOP/s
counts `FLOPS_PER_JOINT` per joint and trial-step (counted off the kernel's code), beside the
machine's practical peak (a large matrix product on OpenBLAS).
Run: ``make bench`` or ``python benchmarks/bench_monte_carlo.py``.
"""

from __future__ import annotations

import sfcore  # first: it sets OMP_WAIT_POLICY before Pinocchio's OpenMP runtime loads

# isort: split
import argparse
import multiprocessing
import os
import time
import tracemalloc

import numba
import numpy as np
import pinocchio as pin
from _timing import timings

from sfcore.aba_lanes import aba_lane_rows
from sfcore.lanes import packed
from sfcore.noise import SignalDependentNoise
from sfcore.planning.potential_field import DIRECTIONS

try:
    import mujoco
    from _mujoco_model import check_equal, mujoco_model
    from mujoco import rollout
except ImportError:  # MuJoCo is an optional benchmark dependency
    mujoco = None


def line(arm: sfcore.Arm) -> sfcore.Trajectory:
    """A 0.399 s line (399 steps) from the arm's home or the paper's start."""
    if arm.name == "sr402dd":
        return sfcore.plan_straight_line(arm, (0.22, 0.0), (0.31, 0.225), 0.399)
    p0 = arm.position(arm.q_home)
    return sfcore.plan_straight_line(arm, p0, p0 + np.array([0.1, 0.1, -0.05]), 0.399)


class MujocoRun:
    """MuJoCo's rollout of the same noisy playback."""

    def __init__(self, arm: sfcore.Arm, traj: sfcore.Trajectory, threads: int):
        self.model = mujoco_model(arm, traj.dt)
        self.relative_error = check_equal(arm, self.model)
        self.datas = [mujoco.MjData(self.model) for _ in range(threads)]
        data = mujoco.MjData(self.model)
        data.qpos[:], data.qvel[:] = traj.q[0], traj.v[0]
        spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
        self.state = np.empty(mujoco.mj_stateSize(self.model, spec))
        mujoco.mj_getState(self.model, data, self.state, spec)
        self.arm, self.traj = arm, traj

    def __call__(self, trials: int, variance: float) -> np.ndarray:
        steps = self.traj.n_samples - 1
        noise = sfcore.GaussianNoise(variance, 0).sample(np.arange(trials), steps, self.arm.n)
        noise += self.traj.tau[:steps]
        _, sensors = rollout.rollout(self.model, self.datas, self.state[None], noise,
                                     control_spec=mujoco.mjtState.mjSTATE_QFRC_APPLIED,
                                     persistent_pool=True)
        return sensors  # (trials, steps, 3): the tip before each step, p[0] .. p[steps - 1]

    def check_against(self, variance: float) -> float:
        """Largest end-point difference [m] with sfcore over 20 noisy trials."""
        ours = sfcore.monte_carlo(self.arm, self.traj, variance, 20, seed=0, progress=False).p
        return float(np.abs(self(20, variance)[..., list(self.arm.axes_index)] - ours[:, :-1]).max())


def hand_loop(arm: sfcore.Arm, traj: sfcore.Trajectory, trials: int) -> float:
    """Seconds per trial-step of the per-trial Python loop."""
    model, data = arm.model, arm.model.createData()
    steps = traj.n_samples - 1
    noise = np.random.default_rng(1).standard_normal((trials, steps, arm.n)) * 3.0
    start = time.perf_counter()
    for trial in range(trials):
        qk, vk = traj.q[0].copy(), traj.v[0].copy()
        ends = np.empty((steps + 1, 3))
        for k in range(steps):
            acc = pin.aba(model, data, arm.pin_q(qk), vk, traj.tau[k] + noise[trial, k])
            vk = vk + traj.dt * acc
            qk = qk + traj.dt * vk
            pin.forwardKinematics(model, data, arm.pin_q(qk))
            ends[k + 1] = pin.updateFramePlacement(model, data, arm.tip_id).translation
    return (time.perf_counter() - start) / (trials * steps)


@packed
@numba.njit(cache=True, nogil=True)
def _bare_block(first: int, last: int, q: np.ndarray, v: np.ndarray, tau: np.ndarray, out: np.ndarray, steps: int,
                dynamics: tuple) -> None:  # pragma: no cover - compiled
    rot, trans, rev, idx, inertias, armature, base = dynamics
    for _ in range(steps):
        aba_lane_rows(q, v, tau, out, first, last, rot, trans, rev, idx, inertias, armature, base)


def compiled_ceiling(arm: sfcore.Arm, traj: sfcore.Trajectory, trials: int, repeats: int) -> float:
    """Best time of the bare compiled ABA over the same trials and steps [s], laid out as sfcore's
    kernel runs it (`sfcore.stepping.integrate_horizon`): one compiled call per block of trials
    over the whole horizon, the blocks spread over the threads from a queue; nothing but the ABA.
    """
    from concurrent.futures import ThreadPoolExecutor

    from sfcore.stepping import HORIZON_BLOCK

    rng = np.random.default_rng(0)
    q = traj.q[0] + 0.01 * rng.standard_normal((trials, arm.n))
    v, tau = rng.standard_normal((trials, arm.n)), rng.standard_normal((trials, arm.n))
    out = np.empty((trials, arm.n))
    steps = traj.n_samples - 1
    edges = list(range(0, trials, HORIZON_BLOCK)) + [trials]
    blocks = list(zip(edges[:-1], edges[1:]))
    with ThreadPoolExecutor(arm.num_threads) as pool:
        def run() -> None:
            for future in [pool.submit(_bare_block, lo, hi, q, v, tau, out, steps, arm.dynamics.arrays)
                           for lo, hi in blocks]:
                future.result()

        return min(timings(repeats, run))


def peak_gflops(threads: int, repeats: int = 3) -> float:
    """The machine's practical double-precision peak [GFLOP/s]: a 2000 x 2000 matrix product on
    OpenBLAS (its AVX-512 kernels, all cores), 2 n^3 flops."""
    a = np.random.default_rng(0).standard_normal((2000, 2000))
    return 2 * 2000**3 / min(timings(repeats, lambda: a @ a)) / 1e9


#: Floating-point operations of `sfcore.aba._aba_rows` (and of its lane transcription,
#: `sfcore.aba_lanes`, per lane) per revolute joint and trial-step,
#: counted off its code: 143 outwards (the turn's cos and sin 6, velocities 37, I v 66,
#: v x* I v 30, bias 4), 443 inwards (pivot and divisions 9, the upper triangle of
#: I^A - U U^T / D 42, bias force 60, the two plane turns of B I^a B^T 170, the shift by r 120,
#: the force to the parent 42), 56 outwards again; plus 27 for the Euler step, the tip position
#: and the next torque. The sines and cosines are not counted. (The kernel before the turned
#: frames of 2026-12-16 counted 1080: four general 3x3 rotations of the inertia's blocks.)
FLOPS_PER_JOINT = 669


def ceiling(arm: sfcore.Arm, traj: sfcore.Trajectory, trials: int, repeats: int) -> float:
    """Best time of the bare Pinocchio ABA calls [s]."""
    rng = np.random.default_rng(0)
    q = np.asfortranarray(arm.pin_q(traj.q[0] + 0.01 * rng.standard_normal((trials, arm.n))).T)
    v = np.asfortranarray(rng.standard_normal((arm.n, trials)))
    tau = np.asfortranarray(rng.standard_normal((arm.n, trials)))
    out = np.empty((arm.n, trials), order="F")
    threads, pool, steps = arm.num_threads, arm.pool, traj.n_samples - 1

    def run() -> None:
        for _ in range(steps):
            pin.abaInParallel(threads, pool, q, v, tau, out)

    return min(timings(repeats, run))


def _busy() -> None:
    while True:
        pass


def throughput(args: argparse.Namespace, threads: int) -> None:
    print(f"Monte Carlo, threads = {threads} (OMP_WAIT_POLICY={os.environ.get('OMP_WAIT_POLICY')}), "
          f"best of {args.repeats}, trial-steps/s\n")
    peak = peak_gflops(threads)
    print(f"the machine's practical peak (2000 x 2000 matrix product, OpenBLAS, {threads} threads): "
          f"{peak:.1f} GFLOP/s; sfcore's GFLOP/s count {FLOPS_PER_JOINT} flops per joint and trial-step\n")
    print(f"{'arm':9} {'trials':>6} {'sfcore':>10} {'spread':>6} {'ceiling':>10} {'of ceil.':>8} "
          f"{'pin ceil.':>10} {'x pin':>6} {'MuJoCo':>10} {'x MuJoCo':>8} {'hand loop':>10} {'x loop':>7} "
          f"{'GFLOP/s':>8} {'of peak':>7} {'peak MB':>8}")
    arms = [sfcore.Arm.sr402dd(), sfcore.Arm.from_example("ur5"), sfcore.Arm.from_example("panda")]
    for arm in arms:
        traj = line(arm)
        steps = traj.n_samples - 1
        variance = 9.0 if arm.name == "sr402dd" else 1.0
        mj = MujocoRun(arm, traj, threads) if mujoco is not None else None
        if mj is not None:
            print(f"  {arm.name}: MuJoCo model agrees with Pinocchio to {mj.relative_error:.1e} (M, q̈), "
                  f"end points of 20 noisy trials to {mj.check_against(variance):.1e} m")
        loop = 1.0 / hand_loop(arm, traj, 20)
        for trials in args.trials:
            work = trials * steps
            ours = timings(args.repeats, lambda: sfcore.monte_carlo(arm, traj, variance, trials,
                                                                    seed=0, progress=False))
            top = work / compiled_ceiling(arm, traj, trials, args.repeats)
            pin_top = work / ceiling(arm, traj, trials, args.repeats)
            rate = work / min(ours)
            tracemalloc.start()
            sfcore.monte_carlo(arm, traj, variance, trials, seed=0, progress=False)
            held = tracemalloc.get_traced_memory()[1] / 2**20
            tracemalloc.stop()
            gflops = rate * arm.n * FLOPS_PER_JOINT / 1e9
            row = (f"{arm.name:9} {trials:6d} {rate:10.3e} {max(ours) / min(ours):6.2f} {top:10.3e} "
                   f"{rate / top:8.0%} {pin_top:10.3e} {rate / pin_top:6.2f} ")
            if mj is not None:
                theirs = work / min(timings(args.repeats, lambda: mj(trials, variance)))
                row += f"{theirs:10.3e} {rate / theirs:8.2f} "
            else:
                row += f"{'-':>10} {'-':>8} "
            print(row + f"{loop:10.3e} {rate / loop:7.1f} {gflops:8.2f} {gflops / peak:7.1%} {held:8.1f}", flush=True)


def contention(args: argparse.Namespace, threads: int) -> None:
    print(f"\nContention: UR5, 1000 trials, one core kept busy by another process, best of {args.repeats}")
    traj_arm = sfcore.Arm.from_example("ur5")
    traj = line(traj_arm)
    work = 1000 * (traj.n_samples - 1)
    busy = multiprocessing.Process(target=_busy, daemon=True)
    busy.start()
    try:
        time.sleep(0.5)
        options = {f"default ({threads} threads)": sfcore.Arm.from_example("ur5", num_threads=threads),
                   "1 thread": sfcore.Arm.from_example("ur5", num_threads=1)}
        runs: dict[str, list[float]] = {label: [] for label in options}
        for _ in range(args.repeats):  # interleaved, so that both see the same machine
            for label, arm in options.items():
                runs[label] += timings(1, lambda arm=arm: sfcore.monte_carlo(arm, traj, 1.0, 1000, seed=0,
                                                                            progress=False))
        for label, times in runs.items():
            print(f"  {label:22} {work / min(times):10.3e} trial-steps/s best, {work / np.median(times):10.3e} "
                  f"median (spread {max(times) / min(times):.2f})")
    finally:
        busy.terminate()
        busy.join()


def planning(args: argparse.Namespace, busy_core: bool = False) -> None:
    print(f"\nPlanning: UR5 hit (configs/ur5_hitting.toml's task), best of {args.repeats}"
          + (", one core kept busy by another process" if busy_core else ""))
    busy = multiprocessing.Process(target=_busy, daemon=True) if busy_core else None
    if busy is not None:
        busy.start()
        time.sleep(0.5)
    try:
        _planning_rows(args)
    finally:
        if busy is not None:
            busy.terminate()
            busy.join()


def _planning_rows(args: argparse.Namespace) -> None:
    arm = sfcore.Arm.from_example("ur5")
    p0 = arm.position(arm.q_home)
    for direction in DIRECTIONS:
        plan = None

        def run() -> None:
            nonlocal plan
            plan = sfcore.plan_potential_field(arm, p0 + np.array([0.10, 0.15, -0.05]), q0=arm.q_home,
                                       direction=direction, gramian_horizon=0.1)

        best = min(timings(args.repeats, run))
        assert plan is not None
        print(f"  {direction:10} {best:7.3f} s for {plan.duration:.3f} s of motion ({plan.status}): "
              f"{best / plan.duration:.3f} s per simulated second")


def controllers(args: argparse.Namespace) -> None:
    """Monte Carlo under each controller against the feed-forward playback, same line and trials,
    timings interleaved (FF, PD, CT, LQR, FF, ...) so that a change in the machine's load hits all.
    """
    print(f"\nControllers: 1000 trials of the line, 2 Hz gains, best (median) of {args.repeats} interleaved runs; "
          f"cost per trial-step against feed-forward")
    print(f"{'arm':9} {'controller':16} {'trial-steps/s':>14} {'x feed-forward':>15} {'median x':>9}")
    for arm in (sfcore.Arm.sr402dd(), sfcore.Arm.from_example("ur5"), sfcore.Arm.from_example("panda")):
        traj = line(arm)
        signal = SignalDependentNoise.matching(1.0, traj.tau)
        kinds = {"feedforward": (None, None), "pd": (sfcore.PD.from_bandwidth(arm, traj.q[0], 2.0), None),
                 "computed_torque": (sfcore.ComputedTorque(frequency_hz=2.0), None),
                 "lqr": (sfcore.LQR.from_bandwidth(arm, traj.q[0], 2.0), None),
                 "ct, 2 ms delay": (sfcore.ComputedTorque(frequency_hz=2.0, delay=0.002), None),
                 "ff, signal-dep.": (None, signal)}
        times: dict[str, list[float]] = {k: [] for k in kinds}
        for controller, noise in kinds.values():  # warm-up: compile
            sfcore.monte_carlo(arm, traj, 1.0, 100, seed=0, progress=False, controller=controller, noise=noise)
        for _ in range(args.repeats):
            for kind, (controller, noise) in kinds.items():
                start = time.perf_counter()
                sfcore.monte_carlo(arm, traj, 1.0, 1000, seed=0, progress=False, controller=controller, noise=noise)
                times[kind].append(time.perf_counter() - start)
        work = 1000 * (traj.n_samples - 1)
        for kind in kinds:
            print(f"{arm.name:9} {kind:16} {work / min(times[kind]):14.3e} "
                  f"{min(times[kind]) / min(times['feedforward']):15.2f} "
                  f"{np.median(times[kind]) / np.median(times['feedforward']):9.2f}", flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, nargs="+", default=[100, 1000, 10000])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--skip", nargs="*", default=[],
                        choices=["throughput", "contention", "planning", "controllers"])
    args = parser.parse_args()
    threads = os.cpu_count() or 1
    print(f"load average {os.getloadavg()[0]:.2f} at start, {threads} cores\n")
    if "throughput" not in args.skip:
        throughput(args, threads)
    if "controllers" not in args.skip:
        controllers(args)
    if "contention" not in args.skip:
        contention(args, threads)
    if "planning" not in args.skip:
        planning(args)
        planning(args, busy_core=True)


if __name__ == "__main__":
    main()
