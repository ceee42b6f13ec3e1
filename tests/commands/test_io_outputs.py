"""Through the real command line: outputs that never clobber a device, a link or a folder.

The issue's cases: ``limits --json /dev/null`` turned /dev/null into a regular
file (as root), ``--json link`` with ``link -> /proc/self/fd/1`` replaced the
link (now written through: the command's own standard output), ``mkdir
out/metrics.json`` left part of a report.  Devices are made with
``mknod`` in the test's folder (never the machine's /dev/null); every refusal
is one line, exit status 2, before any work, nothing written.
"""

from __future__ import annotations

import json
import os
import stat
import subprocess
import sys
import time
from pathlib import Path

import pytest
from conftest import REPO, run_cli

ROOT = os.geteuid() == 0
LIMITS = ("limits", "--table", "656-1", "--max-velocity", "150")


@pytest.fixture
def null_device(tmp_path) -> Path:
    """``/dev/null``'s numbers made in the test's folder when root may, else /dev/null
    itself (which a user who is not root cannot replace)."""
    if not ROOT:
        return Path("/dev/null")
    path = tmp_path / "null"
    os.mknod(path, stat.S_IFCHR | 0o666, os.makedev(1, 3))
    return path


def refused(result, message: str) -> None:
    assert result.returncode == 2, result.stderr
    assert result.stderr == f"error: {message}\n"
    assert result.stdout == ""


def test_limits_json_into_a_character_device_writes_through(null_device):
    inode = os.stat(null_device).st_ino
    result = run_cli(*LIMITS, "--json", str(null_device))
    assert result.returncode == 0, result.stderr
    assert stat.S_ISCHR(os.stat(null_device).st_mode), "the device became a regular file"
    assert os.stat(null_device).st_ino == inode
    assert f"{null_device}: written" in result.stderr


@pytest.mark.parametrize("into", ["pipe", "file"])
def test_limits_json_through_a_link_to_standard_output_writes_after_the_text(tmp_path, into):
    # The issue's `link -> /proc/self/fd/1`: the command's own standard output, whether a
    # pipe or a file the shell opened (which replacing would cut off), is written through.
    link = tmp_path / "link"
    link.symlink_to("/proc/self/fd/1")
    if into == "pipe":
        result = run_cli(*LIMITS, "--json", str(link))
        printed = result.stdout
    else:
        with open(tmp_path / "stdout.txt", "w") as stdout:
            result = subprocess.run([sys.executable, "-m", "pspb_codegen", *LIMITS, "--json",
                                     str(link)], stdout=stdout, stderr=subprocess.PIPE,
                                    text=True, cwd=REPO, timeout=600)
        printed = (tmp_path / "stdout.txt").read_text()
    assert result.returncode == 0, result.stderr
    assert link.is_symlink() and os.readlink(link) == "/proc/self/fd/1"
    text, brace, rest = printed.partition("\n{")
    assert "shortest" in text
    assert json.loads(brace[1:] + rest)["table"] == "656-1"


def test_limits_json_through_a_link_to_a_regular_file_replaces_the_file(tmp_path):
    target = tmp_path / "kept" / "limits.json"
    target.parent.mkdir()
    target.write_text("old")
    link = tmp_path / "link.json"
    link.symlink_to(target)
    result = run_cli(*LIMITS, "--json", str(link))
    assert result.returncode == 0, result.stderr
    assert link.is_symlink() and os.readlink(link) == str(target)
    assert json.loads(target.read_text())["table"] == "656-1"
    assert sorted(p.name for p in target.parent.iterdir()) == ["limits.json"]


def test_limits_json_dash_is_standard_output_alone(tmp_path):
    result = run_cli(*LIMITS, "--json", "-", cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    assert json.loads(result.stdout)["binding"] == "velocity"
    assert "shortest" in result.stderr  # the text went to standard error
    assert list(tmp_path.iterdir()) == [], "no file named '-'"


def test_limits_json_into_a_fifo_is_refused_before_any_work(tmp_path):
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    result = run_cli(*LIMITS, "--json", str(fifo))
    refused(result, f"--json {fifo}: is a FIFO (a pipe), not a regular file; refusing to "
            "replace it; give - to write to standard output")
    assert stat.S_ISFIFO(os.lstat(fifo).st_mode)


def test_limits_json_through_a_dangling_link_is_refused(tmp_path):
    link = tmp_path / "link.json"
    link.symlink_to(tmp_path / "gone.json")
    result = run_cli(*LIMITS, "--json", str(link))
    refused(result, f"--json {link}: is a symlink to {tmp_path / 'gone.json'}, which does not "
            "exist; refusing to write through a dangling link (remove it, or create its "
            "target)")
    assert link.is_symlink() and not (tmp_path / "gone.json").exists()


def test_bench_json_into_a_fifo_is_refused_before_any_timing(tmp_path):
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    start = time.perf_counter()
    result = run_cli("bench", "--quick", "--json", str(fifo))
    refused(result, f"--json {fifo}: is a FIFO (a pipe), not a regular file; refusing to "
            "replace it; give - to write to standard output")
    assert time.perf_counter() - start < 20
    assert stat.S_ISFIFO(os.lstat(fifo).st_mode)


#: (command line without --out, the file replaced by a folder, the option that names it)
FOLDER_IN_THE_WAY = [
    (("report", "--tables", "656-1"), "metrics.json", "--out"),
    (("fit", "--table", "434-1"), "fit.json", "--out"),
    (("simulate", "--table", "656-1"), "simulation.png", "--out"),
    (("gait", "--recording", "winter", "--joints", "hip=656-1"), "gait_hip.png", "--out"),
]


@pytest.mark.parametrize(("args", "name", "option"), FOLDER_IN_THE_WAY,
                         ids=[a[0] for a, _, _ in FOLDER_IN_THE_WAY])
def test_a_folder_where_a_file_must_go_is_refused_before_any_work(tmp_path, args, name,
                                                                  option):
    out = tmp_path / "out"
    (out / name).mkdir(parents=True)
    (out / "old.txt").write_text("old")
    result = run_cli(*args, option, str(out))
    refused(result, f"{option} {out}: {out / name}: is a folder, not a file")
    assert sorted(p.name for p in out.iterdir()) == sorted([name, "old.txt"])
    assert list((out / name).iterdir()) == []
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


def test_gait_c_out_with_a_folder_where_the_header_goes_is_refused(tmp_path):
    c_out = tmp_path / "c"
    (c_out / "gait.h").mkdir(parents=True)
    result = run_cli("gait", "--recording", "winter", "--joints", "hip=656-1",
                     "--out", str(tmp_path / "out"), "--c-out", str(c_out))
    refused(result, f"--c-out {c_out}: {c_out / 'gait.h'}: is a folder, not a file")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["c"]
