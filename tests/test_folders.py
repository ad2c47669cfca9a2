"""Result folders (sfcore.runs.folders): all-new or all-old, and the checks before any work."""

import os
import stat
from pathlib import Path

import pytest

import sfcore
from sfcore.runs import load_config
from sfcore.runs.folders import check_output_folder, result_folder, write_atomic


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
    with pytest.raises(sfcore.runs.OutputFolderError, match="is a file"):
        check_output_folder(tmp_path / "file")
    with pytest.raises(sfcore.runs.OutputFolderError, match="inside"):
        check_output_folder(tmp_path / "file" / "run")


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


def test_a_full_disk_while_saving_keeps_the_previous_result_and_says_so(tmp_path, monkeypatch):
    """A write that fails for want of room (ENOSPC, simulated) while the result is saved: one
    named error that says the previous result is intact; it is, and nothing partial is left."""
    import errno

    from sfcore.runs import folders, run

    out = tmp_path / "r"
    cfg = load_config("paper_error_direction").with_overrides({"simulation.trials": 20})
    run.run_experiment(cfg, out, progress=False)
    before = (out / "results.json").read_bytes()

    def full(path, data):
        raise OSError(errno.ENOSPC, "No space left on device", str(path))

    monkeypatch.setattr(run, "write_atomic", full)
    with pytest.raises(sfcore.runs.OutputFolderError, match="No space left on device.*previous result in .* left as it was"):
        run.run_experiment(cfg, out, progress=False)
    assert (out / "results.json").read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == [".r.lock", "r"]
    with pytest.raises(sfcore.runs.OutputFolderError, match="no result was written"):
        run.run_experiment(cfg, tmp_path / "fresh", progress=False)
    assert not (tmp_path / "fresh").exists()
    assert folders.kept_message(tmp_path / "fresh").startswith("no result")


def test_what_a_killed_writer_left_is_cleaned_up_or_put_back(tmp_path):
    """SIGKILL mid-write leaves a hidden ``.NAME.XXXXXXXX.partial`` folder (never taken for a
    result: no reader looks at hidden names), or, mid-swap, the previous result set aside as
    ``.NAME.PID.old`` with no ``NAME``. The next writer removes the first and puts back the second."""
    from sfcore.runs.folders import clean_stale

    out = tmp_path / "r"
    (tmp_path / ".r.abcd_123.partial").mkdir()
    (tmp_path / ".r.abcd_123.partial" / "results.json").write_text("half")
    (tmp_path / ".r.4242.old").mkdir()
    (tmp_path / ".r.4242.old" / "results.json").write_text("previous")
    (tmp_path / ".r.b.abcdefgh.partial").mkdir()  # another folder's ("r.b"): left alone
    done = clean_stale(out)
    assert len(done) == 2 and any("put back" in line for line in done)
    assert (out / "results.json").read_text() == "previous"
    assert sorted(p.name for p in tmp_path.iterdir()) == [".r.b.abcdefgh.partial", "r"]
    (tmp_path / ".r.abcd_123.partial").mkdir()
    with pytest.warns(sfcore.SfcoreWarning, match="partial result of an interrupted run"):
        with result_folder(out) as staging:
            (staging / "results.json").write_text("new")
    assert (out / "results.json").read_text() == "new"


def test_one_writer_holds_a_folder_at_a_time(tmp_path):
    """Two writers of one folder: the second is refused at once, naming the first; released,
    the folder can be taken again. (Between processes: tests/test_cli.py.)"""
    from sfcore.runs.folders import folder_lock

    out = tmp_path / "r"
    with folder_lock(out):
        with pytest.raises(sfcore.runs.FolderBusyError, match=f"being written by process {os.getpid()}"):
            with folder_lock(out):
                pass
    with folder_lock(out):
        pass


def test_a_result_folder_is_as_readable_as_the_umask_says(tmp_path):
    """mkdtemp's staging folder is drwx------; the result is not (a group shares results)."""
    old = os.umask(0o022)
    try:
        with result_folder(tmp_path / "r") as staging:
            (staging / "a.txt").write_text("x")
    finally:
        os.umask(old)
    assert stat.S_IMODE((tmp_path / "r").stat().st_mode) == 0o755


def test_an_unwritable_or_root_output_folder_is_one_line_naming_it(tmp_path):
    with pytest.raises(sfcore.runs.OutputFolderError, match="root"):
        check_output_folder(Path("/"))
    if os.geteuid() != 0:
        locked = tmp_path / "ro"
        locked.mkdir()
        locked.chmod(0o500)
        try:
            with pytest.raises(sfcore.runs.OutputFolderError, match=f"{locked} is not writable"):
                check_output_folder(locked / "run")
        finally:
            locked.chmod(0o700)


def test_a_stop_that_a_compiled_call_turned_into_another_exception_is_still_a_stop(tmp_path):
    """A SIGTERM whose handler raised while numba's dispatcher was calling a compiled function
    comes out as ``SystemError: ... returned a result with an exception set`` (a CI run, session
    30): the old result stays, and the command sees the stop, not a bug."""
    import os
    import signal

    from sfcore.runs import folders

    out = tmp_path / "r"
    with folders.result_folder(out) as staging:
        (staging / "a.txt").write_text("old")

    def compiled_call_hit_by(sig):
        try:
            os.kill(os.getpid(), sig)
        except KeyboardInterrupt as exc:
            raise SystemError("CPUDispatcher(...) returned a result with an exception set") from exc

    with pytest.raises(KeyboardInterrupt, match="left as it was"), folders.interrupts_remembered():
        with folders.result_folder(out) as staging:
            (staging / "a.txt").write_text("new")
            compiled_call_hit_by(signal.SIGTERM)
    assert folders.last_signal == [signal.SIGTERM]
    assert (out / "a.txt").read_text() == "old" and [p.name for p in tmp_path.iterdir()] == ["r"]
    with pytest.raises(KeyboardInterrupt), folders.interrupts_remembered():  # outside a result folder too
        compiled_call_hit_by(signal.SIGINT)
    with pytest.raises(SystemError), folders.interrupts_remembered():  # with no stop, a bug is a bug
        raise SystemError("a bug")
