"""Two `sfcore which-motion` study folders side by side, motion by motion: each motion's sampled
r95 with its interval, hit time and status in both, and the second's r95 over the first's. For a
change that moves every plan (session 29's adjoint gradient against the differences' plans):
``python benchmarks/compare_studies.py OLD_DIR NEW_DIR [--motions best_motion best_free]``.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path


def _row(motion: dict) -> str:
    low, high = motion["r95_ci95_mm"]
    return f"{motion['hit_time_s']:6.3f} {motion['r95_mm']:8.3g} ({low:.3g}-{high:.3g})"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("old", type=Path)
    parser.add_argument("new", type=Path)
    parser.add_argument("--motions", nargs="*", default=["best_motion", "best_free"])
    args = parser.parse_args()
    print(f"{'arm':15}{'motion':12}{'old: t_h   r95 [mm] (95 % CI)':>34}{'new: t_h   r95 [mm] (95 % CI)':>34}"
          f"{'new/old':>9}")
    for folder in sorted(p for p in args.new.iterdir() if (p / "results.json").exists()):
        old_file = args.old / folder.name / "results.json"
        if not old_file.exists():
            continue
        old = json.loads(old_file.read_text())["motions"]
        new = json.loads((folder / "results.json").read_text())["motions"]
        for name in args.motions:
            if name not in old or name not in new:
                continue
            ratio = new[name]["r95_mm"] / old[name]["r95_mm"]
            flags = "" if new[name]["status"] == "ok" else f"  {new[name]['status']}"
            print(f"{folder.name:15}{name:12}{_row(old[name]):>34}{_row(new[name]):>34}{ratio:9.2f}{flags}")


if __name__ == "__main__":
    main()
