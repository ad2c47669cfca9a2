"""What the cross-kernel test compares (tests/test_kernels.py): run in a fresh process under one
``OPENBLAS_CORETYPE`` and thread count, it writes a JSON file of every result whose choice a
search or a tie could make differently on another CPU. Usage: ``python kernel_fingerprint.py OUT.json``.

- every serial arm's home posture (`sfcore.posture`'s search and its mirror rule);
- the Table I hit near every serial arm's home: status, hit time, mean angle;
- the paper's section V run (``make run``'s config, 400 trials): each motion's status, hit time,
  hits, the closest approach's predicted hits, angles and printed table;
- a two-arm suite (calibration by bisection, then the optimised hit's Nelder-Mead), 200 trials.
"""

import json
import sys
import tempfile
import warnings
from pathlib import Path

import sfcore
from sfcore.robots import EXAMPLE_ARMS, shipped_urdfs
from sfcore.runs import load_config, run_experiment
from sfcore.runs.arms import hit_near_home
from sfcore.runs.suite import run_suite


def _closest_hits(m):
    """The closest approach's predicted hits out of its draws (sfcore.approach), or None."""
    closest = m.get("predicted_closest_approach")
    return None if not closest else round(closest["batting_average"] * closest["draws"])


def _motions(motions):
    return {name: {"status": m["status"], "hit_time_s": m.get("hit_time_s"), "hits": m.get("hits"),
                   "predicted_hits": _closest_hits(m),
                   "angles_deg": [m.get(k) for k in ("mean_tangent_angle_deg", "cloud_angle_to_tangent_deg",
                                                     "cloud_mean_angle_to_tangent_deg")]}
            for name, m in motions.items()}


def fingerprint() -> dict:
    out: dict = {"homes": {}, "hits": {}}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for name in sorted(set(shipped_urdfs()) | set(EXAMPLE_ARMS)):
            try:
                out["homes"][name] = sfcore.Arm.from_example(name).q_home.tolist()
            except sfcore.SfcoreError:
                continue
            try:
                hit = hit_near_home(name)
            except sfcore.SfcoreError as exc:
                out["hits"][name] = {"error": type(exc).__name__}
                continue
            out["hits"][name] = {"status": hit.plan.status, "hit_time_s": hit.plan.hit_time,
                                 "angle_deg": None if hit.angles is None else float(hit.angles[0])}
    cfg = load_config("paper_hitting")
    cfg = cfg.with_overrides({"simulation.trials": 400})
    results = run_experiment(cfg, progress=False)
    out["paper"] = {"motions": _motions(results["motions"]), "table": results.format()}
    with tempfile.TemporaryDirectory() as folder:
        suite = run_suite(Path(folder) / "suite", trials=200, arms=(("sr402dd", "xy"), ("so101", "xyz")),
                          progress=False)
    out["suite"] = {row["arm"]: ({"error": row["error"]} if "error" in row else
                                 {"variance": row["variance"], "motions": _motions(row["motions"])})
                    for row in suite.rows}
    return out


if __name__ == "__main__":
    Path(sys.argv[1]).write_text(json.dumps(fingerprint(), indent=1))
