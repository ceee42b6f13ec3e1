"""A command's files appear together or not at all (common.staged_folders).

Each test leaves an older set in the output folder, then makes the new set
fail at one point (an exception while building it, a full disk on the Nth
file, a move that fails, Ctrl-C during the moves) and checks the folder
byte for byte, and that nothing is left beside it.
"""

from __future__ import annotations

import errno
import os
import signal
from pathlib import Path

import pytest

from pspb_codegen.common import (
    PathError,
    forget_written,
    staged_folders,
    write_atomically,
    written_files,
)

OLD = {"report.md": b"old report", "metrics.json": b"old metrics", "position.png": b"old png"}
NEW = {"report.md": b"new report", "metrics.json": b"new metrics", "position.png": b"new png",
       "jerk.png": b"new jerk"}


def snapshot(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


@pytest.fixture
def out(tmp_path) -> Path:
    folder = tmp_path / "report"
    folder.mkdir()
    for name, data in OLD.items():
        (folder / name).write_bytes(data)
    (folder / "notes.txt").write_bytes(b"mine")  # not the command's: always kept
    return folder


def write_set(stage: Path, files=NEW) -> None:
    for name, data in files.items():
        write_atomically(stage / name, data)


def test_a_complete_set_replaces_the_old_one_and_keeps_other_files(out):
    forget_written()
    with staged_folders(out) as (stage,):
        assert stage.parent == out.parent and stage != out
        write_set(stage)
        assert snapshot(out) == {**OLD, "notes.txt": b"mine"}, "nothing moves before the end"
    assert snapshot(out) == {**NEW, "notes.txt": b"mine"}
    assert sorted(p.name for p in out.parent.iterdir()) == ["report"]
    assert sorted(written_files()) == sorted(str(out / name) for name in NEW)


def test_a_failure_while_building_leaves_the_old_set(out):
    forget_written()
    with pytest.raises(KeyboardInterrupt), staged_folders(out) as (stage,):
        write_set(stage, {"position.png": b"new png"})
        raise KeyboardInterrupt
    assert snapshot(out) == {**OLD, "notes.txt": b"mine"}
    assert sorted(p.name for p in out.parent.iterdir()) == ["report"]
    assert written_files() == ()


@pytest.mark.parametrize("failing", [1, 2, 4])
def test_a_full_disk_on_the_nth_file_leaves_the_old_set(out, monkeypatch, failing):
    opened = []
    real_fdopen = os.fdopen

    def fdopen(handle, mode="r", *args, **kwargs):
        stream = real_fdopen(handle, mode, *args, **kwargs)
        opened.append(1)
        if len(opened) == failing:
            stream.close()
            raise OSError(errno.ENOSPC, "No space left on device")
        return stream

    monkeypatch.setattr(os, "fdopen", fdopen)
    with pytest.raises(PathError, match="No space left on device"), \
            staged_folders(out) as (stage,):
        write_set(stage)
    assert snapshot(out) == {**OLD, "notes.txt": b"mine"}
    assert sorted(p.name for p in out.parent.iterdir()) == ["report"]


def test_a_move_that_fails_puts_the_moved_files_back(out, monkeypatch):
    real_replace = os.replace
    moves = []

    def replace(source, target):
        forward = ".staging" in str(source) and not Path(source).name.startswith(".old.")
        if forward and ".staging" not in str(target):  # a move into place, not a restore
            moves.append(target)
            if len(moves) == 3:
                raise OSError(errno.ENOSPC, "No space left on device")
        real_replace(source, target)

    monkeypatch.setattr(os, "replace", replace)
    with pytest.raises(PathError, match="cannot be moved into place"), \
            staged_folders(out) as (stage,):
        write_set(stage)
    assert len(moves) == 3
    assert snapshot(out) == {**OLD, "notes.txt": b"mine"}
    assert sorted(p.name for p in out.parent.iterdir()) == ["report"]


def test_two_folders_move_together(tmp_path, out, monkeypatch):
    c_out = tmp_path / "c"
    real_replace = os.replace

    def replace(source, target):
        if Path(target).parent == c_out:
            raise OSError(errno.EIO, "Input/output error")
        real_replace(source, target)

    monkeypatch.setattr(os, "replace", replace)
    with pytest.raises(PathError), staged_folders(out, c_out) as (stage, c_stage):
        write_set(stage)
        write_atomically(c_stage / "gait.c", b"int x;")
    assert snapshot(out) == {**OLD, "notes.txt": b"mine"}
    assert not c_out.exists()
    monkeypatch.setattr(os, "replace", real_replace)
    with staged_folders(out, None, c_out) as (stage, nothing, c_stage):
        assert nothing is None
        write_set(stage)
        write_atomically(c_stage / "gait.c", b"int x;")
    assert snapshot(c_out) == {"gait.c": b"int x;"}
    assert snapshot(out) == {**NEW, "notes.txt": b"mine"}


def test_a_new_folder_and_its_parents_appear_only_with_the_set(tmp_path):
    out = tmp_path / "a" / "b" / "report"
    with pytest.raises(RuntimeError), staged_folders(out) as (stage,):
        write_set(stage)
        raise RuntimeError("a bug")
    assert list(tmp_path.iterdir()) == []
    with staged_folders(out) as (stage,):
        write_set(stage)
    assert snapshot(out) == NEW
    assert sorted(p.name for p in out.parent.iterdir()) == ["report"]


def test_a_folder_made_where_a_file_goes_after_the_check_refuses_the_whole_set(out):
    with pytest.raises(PathError, match=r"metrics\.json: is a folder"), \
            staged_folders(out) as (stage,):
        write_set(stage)
        (out / "metrics.json").unlink()
        (out / "metrics.json").mkdir()
    assert (out / "report.md").read_bytes() == b"old report"
    assert (out / "position.png").read_bytes() == b"old png"
    assert not (out / "jerk.png").exists()


def test_symlinks_in_the_folder_keep_their_links(tmp_path, out):
    elsewhere = tmp_path / "kept"
    elsewhere.mkdir()
    (elsewhere / "report.md").write_bytes(b"old report")
    (out / "report.md").unlink()
    (out / "report.md").symlink_to(elsewhere / "report.md")
    with staged_folders(out) as (stage,):
        write_set(stage)
    assert (out / "report.md").is_symlink()
    assert (elsewhere / "report.md").read_bytes() == b"new report"


def test_ctrl_c_during_the_moves_waits_for_them_then_is_raised(out, monkeypatch):
    real_replace = os.replace
    sent = []

    def replace(source, target):
        if ".staging" in str(source) and ".staging" not in str(target) and not sent:
            sent.append(1)  # the first move into place
            os.kill(os.getpid(), signal.SIGINT)  # handled at once: deferred, not raised
        real_replace(source, target)

    monkeypatch.setattr(os, "replace", replace)
    handler = signal.getsignal(signal.SIGINT)
    forget_written()
    with pytest.raises(KeyboardInterrupt), staged_folders(out) as (stage,):
        write_set(stage)
    assert sent
    assert snapshot(out) == {**NEW, "notes.txt": b"mine"}
    assert len(written_files()) == len(NEW)
    assert signal.getsignal(signal.SIGINT) is handler


def test_a_folder_whose_parent_cannot_be_written_stages_inside_itself(out, monkeypatch):
    real_access = os.access
    parent = os.path.realpath(out.parent)

    def access(path, mode, **kwargs):  # the parent read-only, as `--out .` in a home
        return False if os.path.realpath(path) == parent else real_access(path, mode, **kwargs)

    monkeypatch.setattr(os, "access", access)
    with staged_folders(out) as (stage,):
        assert stage.parent == out and stage.name.startswith(".")
        write_set(stage)
    assert snapshot(out) == {**NEW, "notes.txt": b"mine"}
    assert sorted(p.name for p in out.parent.iterdir()) == ["report"]


@pytest.mark.skipif(os.geteuid() == 0, reason="root may write anywhere")
def test_a_read_only_parent_still_gets_its_report(out):
    out.parent.chmod(0o555)
    try:
        with staged_folders(out) as (stage,):
            write_set(stage)
    finally:
        out.parent.chmod(0o755)
    assert snapshot(out) == {**NEW, "notes.txt": b"mine"}
