"""Shared helpers of the benchmark scripts."""

import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def timings(repeats, fn):
    """``repeats`` wall-clock timings of ``fn()`` [s], after one untimed warm-up call."""
    fn()
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return times


def best_of(repeats, fn):
    """The shortest of ``repeats`` timings of ``fn()`` [s]: the least disturbed run."""
    return min(timings(repeats, fn))


def snippet_in(tree, snippet, *args):
    """The JSON that ``snippet`` (Python source, given ``args`` as ``sys.argv[1:]``) prints last,
    run in a fresh process on the sfcore of ``tree`` (a checkout)."""
    env = os.environ | {"PYTHONPATH": str(tree)}
    done = subprocess.run([sys.executable, "-c", snippet, *map(str, args)], cwd=tree, env=env, capture_output=True,
                          text=True, check=True)
    return json.loads(done.stdout.strip().splitlines()[-1])


def interleaved_rounds(baseline, rounds, measure):
    """``measure(tree) -> {case: value}`` on a temporary git worktree of commit ``baseline`` and
    on this checkout, in turn, ``rounds`` times (so that a change in the machine's load hits
    both); returns ``{"baseline": {case: [values]}, "this": {case: [values]}}``."""
    rows = {"baseline": {}, "this": {}}
    with tempfile.TemporaryDirectory() as scratch:
        tree = Path(scratch) / "baseline"
        subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", "-q", str(tree), baseline], check=True)
        try:
            for _ in range(rounds):
                for label, checkout in (("baseline", tree), ("this", ROOT)):
                    for case, value in measure(checkout).items():
                        rows[label].setdefault(case, []).append(value)
        finally:
            subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(tree)], check=False)
    return rows
