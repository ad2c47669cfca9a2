"""Result folders (sfcore.runs.folders): all-new or all-old, and the checks before any work."""

import pytest

import sfcore
from sfcore.runs import load_config
from sfcore.runs.folders import check_memory, check_output_folder, memory_estimate, result_folder, write_atomic


def test_a_failed_write_leaves_the_old_folder_and_no_staging(tmp_path):
    out = tmp_path / "run"
    with result_folder(out) as staging:
        write_atomic(staging / "results.json", "old")
    with pytest.raises(RuntimeError), result_folder(out) as staging:
        write_atomic(staging / "results.json", "new")
        raise RuntimeError("the run failed half way")
    assert (out / "results.json").read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["run"]
    with result_folder(out) as staging:
        write_atomic(staging / "results.json", "new")
    assert (out / "results.json").read_text() == "new" and [p.name for p in tmp_path.iterdir()] == ["run"]


def test_an_output_folder_in_the_way_is_refused(tmp_path):
    (tmp_path / "file").write_text("x")
    with pytest.raises(sfcore.OutputFolderError, match="is a file"):
        check_output_folder(tmp_path / "file")
    with pytest.raises(sfcore.OutputFolderError, match="inside"):
        check_output_folder(tmp_path / "file" / "run")


def test_memory_is_estimated_and_too_many_trials_refused():
    cfg = load_config("paper_error_direction")
    assert memory_estimate(cfg, 2, 2) >= 8 * 500 * 401 * 2  # the end points of one motion
    huge = cfg.with_overrides({"simulation.trials": 10_000_000})
    with pytest.raises(sfcore.ResourceError, match="fewer trials"):
        check_memory(huge.with_overrides({"motions.straight_line.duration": 400.0}), 2, 2)


def test_a_ctrl_c_whose_exception_was_dropped_still_keeps_the_old_result(tmp_path):
    """Python raises Ctrl-C's KeyboardInterrupt where the main thread is; inside a callback from C
    (numba compiling, LLVM's object cache) it is printed and dropped, and the run went on to
    replace the previous result. The command line's handler also sets a flag, read before the
    result is committed."""
    import os
    import signal

    from sfcore.runs import folders

    out = tmp_path / "r"
    with folders.result_folder(out) as staging:
        (staging / "a.txt").write_text("old")
    with folders.interrupts_remembered():
        try:
            os.kill(os.getpid(), signal.SIGINT)  # the handler raises here; as if a C callback ate it:
        except KeyboardInterrupt:
            pass
        with pytest.raises(KeyboardInterrupt):
            with folders.result_folder(out) as staging:
                (staging / "a.txt").write_text("new")
    assert (out / "a.txt").read_text() == "old" and [p.name for p in tmp_path.iterdir()] == ["r"]
    folders.check_interrupted()  # the flag does not outlive the command
