"""What an output path names decides how it is written (issue: outputs that never clobber).

A regular file or a new path is replaced atomically; through a symlink, the
target is replaced and the link kept; a character device is written through
(never replaced: as root, ``os.replace`` would turn ``/dev/null`` into a
regular file); ``-`` is standard output; a folder, a FIFO, a socket, a block
device or a dangling symlink is refused in one line naming the path.  The
character and block devices are made with ``mknod`` in the test's folder (a
copy of ``/dev/null``'s numbers), never the machine's own ``/dev/null``.
"""

from __future__ import annotations

import os
import socket
import stat
import tempfile
from pathlib import Path

import pytest

from pspb_codegen.common import (
    PathError,
    check_output_file,
    check_output_set,
    write_atomically,
)

ROOT = os.geteuid() == 0


@pytest.fixture
def null_device(tmp_path) -> Path:
    """A character device that discards what it is given: ``/dev/null``'s numbers (1, 3)
    made in the test's folder when root may, else ``/dev/null`` itself (which a user who
    is not root cannot replace anyway)."""
    if not ROOT:
        return Path("/dev/null")
    path = tmp_path / "null"
    os.mknod(path, stat.S_IFCHR | 0o666, os.makedev(1, 3))
    return path


def test_a_character_device_is_written_through_not_replaced(null_device):
    before = os.stat(null_device)
    write_atomically(null_device, b'{"json": true}\n')
    after = os.stat(null_device)
    assert stat.S_ISCHR(after.st_mode), "the device was replaced by a regular file"
    assert (after.st_ino, after.st_rdev) == (before.st_ino, before.st_rdev)
    assert check_output_file(null_device) == null_device


def test_a_symlink_to_a_regular_file_keeps_the_link_and_replaces_the_target(tmp_path):
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    target = elsewhere / "limits.json"
    target.write_bytes(b"old")
    link = tmp_path / "link.json"
    link.symlink_to(target)
    write_atomically(link, b"new")
    assert link.is_symlink() and os.readlink(link) == str(target)
    assert target.read_bytes() == b"new"
    assert sorted(p.name for p in elsewhere.iterdir()) == ["limits.json"]  # no temporary


def test_a_symlink_to_a_character_device_writes_through(tmp_path, null_device):
    link = tmp_path / "out.json"
    link.symlink_to(null_device)
    write_atomically(link, b"x")
    assert link.is_symlink() and stat.S_ISCHR(os.stat(null_device).st_mode)


def test_a_dangling_symlink_is_refused_and_left_alone(tmp_path):
    link = tmp_path / "out.json"
    link.symlink_to(tmp_path / "missing" / "file.json")
    message = (f"{link}: is a symlink to {tmp_path / 'missing' / 'file.json'}, which does not "
               "exist; refusing to write through a dangling link (remove it, or create its "
               "target)")
    with pytest.raises(PathError) as caught:
        write_atomically(link, b"x")
    assert str(caught.value) == message
    with pytest.raises(PathError, match=r"^--json "):
        check_output_file(link)
    assert link.is_symlink() and not (tmp_path / "missing").exists()


def _fifo(folder: Path) -> Path:
    path = folder / "fifo"
    os.mkfifo(path)
    return path


def _socket(folder: Path) -> Path:
    # A short folder of its own: a socket's path is limited to about 100 bytes.
    short = Path(tempfile.mkdtemp(prefix="pspb-sock-"))
    path = short / "s"
    server = socket.socket(socket.AF_UNIX)
    server.bind(str(path))
    server.close()
    return path


def _block_device(folder: Path) -> Path:
    if not ROOT:
        pytest.skip("making a block device needs root")
    path = folder / "block"
    os.mknod(path, stat.S_IFBLK | 0o600, os.makedev(7, 0))
    return path


def _folder(folder: Path) -> Path:
    path = folder / "metrics.json"
    path.mkdir()
    return path


@pytest.mark.parametrize(("make", "kind"), [
    (_fifo, "a FIFO (a pipe)"), (_socket, "a socket"), (_block_device, "a block device"),
    (_folder, "a folder")])
def test_special_files_are_refused_in_one_line_naming_the_path(tmp_path, make, kind):
    path = make(tmp_path)
    before = os.lstat(path)
    hint = "; give - to write to standard output" if "FIFO" in kind else ""
    message = f"is {kind}, not a regular file; refusing to replace it{hint}" \
        if kind != "a folder" else "is a folder, not a file"
    with pytest.raises(PathError) as caught:
        write_atomically(path, b"x")
    assert str(caught.value) == f"{path}: {message}"
    with pytest.raises(PathError) as caught:
        check_output_file(path, "--json")
    assert str(caught.value).startswith(f"--json {path}: is {kind}")
    assert "\n" not in str(caught.value)
    after = os.lstat(path)
    assert (after.st_ino, after.st_mode) == (before.st_ino, before.st_mode)


def test_a_symlink_to_a_fifo_is_refused(tmp_path):
    fifo = _fifo(tmp_path)
    link = tmp_path / "out.json"
    link.symlink_to(fifo)
    with pytest.raises(PathError, match="is a FIFO"):
        write_atomically(link, b"x")
    assert link.is_symlink()


def test_a_link_to_this_process_s_own_descriptor_is_written_through_after_its_text(tmp_path):
    path = tmp_path / "stdout.txt"
    with open(path, "w") as stream:
        stream.write("printed before\n")
        stream.flush()
        link = tmp_path / "link"
        link.symlink_to(f"/proc/self/fd/{stream.fileno()}")
        write_atomically(link, b"{}\n")
        assert os.fstat(stream.fileno()).st_ino == path.stat().st_ino, "replaced"
    assert path.read_text() == "printed before\n{}\n"
    assert link.is_symlink()


def test_dash_is_standard_output(capsysbinary):
    write_atomically("-", b'{"a": 1}\n')
    assert capsysbinary.readouterr().out == b'{"a": 1}\n'
    assert check_output_file(Path("-")) == Path("-")


def test_a_new_file_may_need_its_folders_made_and_removed_again(tmp_path, monkeypatch):
    path = tmp_path / "a" / "b" / "limits.json"
    write_atomically(path, b"x", make_parents=True)
    assert path.read_bytes() == b"x"

    def full(*_args):
        raise OSError(28, "No space left on device")

    other = tmp_path / "c" / "d" / "limits.json"
    monkeypatch.setattr(os, "replace", full)
    with pytest.raises(PathError, match=r"limits.json: cannot be written \(No space left"):
        write_atomically(other, b"x", make_parents=True)
    assert not (tmp_path / "c").exists()


def test_a_set_refuses_a_folder_or_a_special_file_where_one_of_its_files_goes(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "metrics.json").mkdir()
    with pytest.raises(PathError) as caught:
        check_output_set(out, ("report.md", "metrics.json"))
    assert str(caught.value) == (f"--out {out}: {out / 'metrics.json'}: is a folder, not a "
                                 "file")
    assert check_output_set(tmp_path / "new", ("report.md",)) == tmp_path / "new"
    assert not (tmp_path / "new").exists()
