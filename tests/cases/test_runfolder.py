"""Staged run folders: checks before the work, atomic publication, --overwrite, Ctrl-C."""

import errno
import gc
import os
import signal

import pytest

from _fs import make_unwritable

from piezokit import _interrupt
from piezokit.cases import runfolder as RF
from piezokit.errors import ParameterError


def _leftovers(parent):
    return sorted(p.name for p in parent.iterdir() if p.name.startswith("."))


def test_staged_folder_appears_only_when_complete(tmp_path):
    target = tmp_path / "run"
    with RF.staged_folder(target) as st:
        assert st.path.parent == tmp_path and st.path.name.startswith(".run.tmp-")
        (st.path / "a.txt").write_text("a")
        assert not target.exists()  # nothing at the target while the work runs
    assert (target / "a.txt").read_text() == "a"
    assert _leftovers(tmp_path) == []


def test_failure_inside_leaves_nothing(tmp_path):
    target = tmp_path / "run"
    with pytest.raises(RuntimeError, match="boom"):
        with RF.staged_folder(target) as st:
            (st.path / "half.png").write_text("x")
            raise RuntimeError("boom")
    assert not target.exists() and _leftovers(tmp_path) == []


def test_keyboard_interrupt_inside_leaves_old_folder_untouched(tmp_path):
    target = tmp_path / "run"
    target.mkdir()
    (target / "old.txt").write_text("old")
    with pytest.raises(KeyboardInterrupt):
        with RF.staged_folder(target, overwrite=True) as st:
            (st.path / "new.txt").write_text("new")
            raise KeyboardInterrupt
    assert sorted(os.listdir(target)) == ["old.txt"] and _leftovers(tmp_path) == []


def test_non_empty_target_refused_and_users_files_kept(tmp_path):
    target = tmp_path / "run"
    target.mkdir()
    (target / "notes.txt").write_text("mine")
    with pytest.raises(ParameterError, match=r"^--out: .* exists and is not empty; .*--overwrite"):
        RF.staged_folder(target).__enter__()
    assert (target / "notes.txt").read_text() == "mine" and _leftovers(tmp_path) == []


def test_empty_target_folder_is_used(tmp_path):
    target = tmp_path / "run"
    target.mkdir()
    with RF.staged_folder(target) as st:
        (st.path / "m.json").write_text("{}")
    assert os.listdir(target) == ["m.json"]


def test_overwrite_replaces_the_folder_as_a_whole(tmp_path):
    target = tmp_path / "run"
    target.mkdir()
    (target / "old_only.txt").write_text("old")
    (target / "both.txt").write_text("old")
    with RF.staged_folder(target, overwrite=True) as st:
        (st.path / "both.txt").write_text("new")
        assert (target / "old_only.txt").exists()  # the old folder stays whole until the end
    assert sorted(os.listdir(target)) == ["both.txt"]  # never a mix of old and new
    assert (target / "both.txt").read_text() == "new"
    assert _leftovers(tmp_path) == []


@pytest.mark.parametrize("make, match", [
    (lambda p: (p / "f").write_text("x") and p / "f", r"^--out: .*f is a file; expected a folder$"),
    (lambda p: (p / "f").write_text("x") and p / "f" / "sub" / "run",
     r"^--out: .*run is inside a file \(.*f is not a folder\)$"),
])
def test_out_that_is_or_lies_in_a_file(tmp_path, make, match):
    target = make(tmp_path)
    with pytest.raises(ParameterError, match=match):
        RF.stage(target)
    assert sorted(os.listdir(tmp_path)) == ["f"]


def test_overwrite_never_replaces_the_working_folder(tmp_path, monkeypatch):
    work = tmp_path / "work"
    work.mkdir()
    (work / "thesis.tex").write_text("mine")
    monkeypatch.chdir(work)
    for target, overwrite in ((work, True), (tmp_path, True), (work, False)):  # "--out ." and a parent
        with pytest.raises(ParameterError, match=r"^--out: .* holds the working folder"):
            RF.stage(target, overwrite=overwrite)
    assert os.listdir(work) == ["thesis.tex"]


def test_symbolic_link_is_refused(tmp_path):
    real = tmp_path / "real"
    real.mkdir()
    (tmp_path / "link").symlink_to(real)
    with pytest.raises(ParameterError, match=r"^--out: .*link is a symbolic link"):
        RF.stage(tmp_path / "link")


def test_full_file_system_is_reported_before_the_work(tmp_path, monkeypatch):
    def full(folder):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(RF, "_probe", full)
    with pytest.raises(ParameterError, match=r"^--out: cannot write in .*: the file system is full"):
        RF.stage(tmp_path / "run")
    assert os.listdir(tmp_path) == []


def test_probe_really_writes(tmp_path):
    # the probe is a real write: on /dev/full-like failures of write() it raises
    class Full:
        def __init__(self, *a, **k):
            pass

        def __enter__(self):
            return self

        def __exit__(self, *a):
            return False

        def write(self, b):
            raise OSError(errno.ENOSPC, "No space left on device")

    RF._probe(tmp_path)  # works on a normal folder and leaves nothing
    assert os.listdir(tmp_path) == []
    import builtins

    real_open = builtins.open
    try:
        builtins.open = Full
        with pytest.raises(OSError):
            RF._probe(tmp_path)
    finally:
        builtins.open = real_open


def test_read_only_parent_is_reported_before_the_work(tmp_path):
    parent = tmp_path / "ro"
    parent.mkdir()
    undo = make_unwritable(parent)
    if undo is None:
        pytest.skip("cannot make a folder unwritable here (root ignores chmod and chattr +i is unavailable)")
    try:
        with pytest.raises(ParameterError, match=r"^--out: cannot write in .*ro: (permission denied|"
                                                 r"Operation not permitted)"):
            RF.stage(parent / "run")
        assert os.listdir(parent) == []
    finally:
        undo()


def test_interrupt_dropped_by_a_finalizer_is_not_lost(tmp_path):
    """Python drops a KeyboardInterrupt raised inside __del__; the record still stops the commit."""
    if signal.getsignal(signal.SIGINT) is not signal.default_int_handler:
        pytest.skip("SIGINT is not handled by Python in this process")

    class Finalized:
        def __del__(self):
            signal.raise_signal(signal.SIGINT)  # handled here, inside the finalizer
            for _ in range(3):  # give the handler a few bytecodes to run in
                pass

    target = tmp_path / "run"
    with pytest.raises(KeyboardInterrupt):
        with _interrupt.catch_interrupts():
            with RF.staged_folder(target) as st:
                (st.path / "m.json").write_text("{}")
                obj = Finalized()
                del obj
                gc.collect()
                assert _interrupt.interrupted()  # swallowed, but recorded
    assert not target.exists() and _leftovers(tmp_path) == []


def test_interrupt_during_commit_is_held_until_the_rename_is_done(tmp_path, monkeypatch):
    target = tmp_path / "run"
    target.mkdir()
    (target / "old.txt").write_text("old")
    real_rename = os.rename
    calls = []

    def rename(a, b):
        real_rename(a, b)
        calls.append(b)
        if len(calls) == 1:  # the old folder was just moved away: the worst moment for Ctrl-C
            signal.raise_signal(signal.SIGINT)

    monkeypatch.setattr(RF.os, "rename", rename)
    with pytest.raises(KeyboardInterrupt):
        with _interrupt.catch_interrupts():
            with RF.staged_folder(target, overwrite=True) as st:
                (st.path / "new.txt").write_text("new")
    assert sorted(os.listdir(target)) == ["new.txt"] and _leftovers(tmp_path) == []
