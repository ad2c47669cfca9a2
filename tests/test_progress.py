"""Progress lines (sfcore.runs.progress): a start, a heartbeat while the stage runs, an end."""

import io
import time

import pytest

from sfcore.runs.progress import stage


def test_a_stage_says_it_starts_that_it_still_runs_and_how_long_it_took():
    out = io.StringIO()
    with stage("planning windup (windup)", stream=out, heartbeat=0.05):
        time.sleep(0.18)
    lines = out.getvalue().splitlines()
    assert lines[0] == "planning windup (windup) ..."
    assert 2 <= sum("still running" in line for line in lines) <= 4
    assert lines[-1].startswith("planning windup (windup): 0.")


def test_a_disabled_stage_prints_nothing_and_an_error_still_ends_the_stage():
    out = io.StringIO()
    with stage("quiet", enabled=False, stream=out):
        pass
    assert out.getvalue() == ""
    with pytest.raises(KeyboardInterrupt), stage("interrupted", stream=out, heartbeat=10.0):
        raise KeyboardInterrupt
    assert out.getvalue().splitlines()[-1].startswith("interrupted: ")
