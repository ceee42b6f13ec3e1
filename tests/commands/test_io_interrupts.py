"""Interrupts and failures leave no mixed output set (the issue's Ctrl-C during ``report``).

Each command runs into a folder that holds an older set of its files (and a
file of the user's), then is interrupted or fails at a controlled point: a
``KeyboardInterrupt`` raised from inside (a figure or prose function
monkeypatched), a real SIGINT sent to a subprocess while it scores, a full disk
on the Nth file written.  The old set must be intact byte for byte, no new
file anywhere, nothing left beside the folder, one line on standard error and
exit status 130 (interrupt) or 2 (a write the system refused).
"""

from __future__ import annotations

import errno
import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import REPO

from pspb_codegen import cli

REPORT_FILES = ("position.png", "velocity.png", "acceleration.png", "jerk.png",
                "via_point_rmse.png", "metrics.json", "report.md")


def old_set(folder: Path, names) -> dict[str, bytes]:
    """Fill ``folder`` with an older set of ``names`` and a file of the user's; the snapshot."""
    folder.mkdir(parents=True)
    for name in names:
        (folder / name).write_bytes(f"old {name}".encode())
    (folder / "mine.txt").write_bytes(b"the user's")
    return snapshot(folder)


def snapshot(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


def interrupt(*_args, **_kwargs):
    raise KeyboardInterrupt


def run_main(capsys, *argv: str) -> tuple[int | str, str]:
    """``cli.main(argv)``: its status and standard error; an interrupt that escapes it is
    returned as the status ``"escaped"`` (pytest would take it for the user's Ctrl-C)."""
    try:
        status = cli.main(list(argv))
    except KeyboardInterrupt:
        status = "escaped"
    return status, capsys.readouterr().err


def test_an_interrupted_report_leaves_the_older_report_intact(tmp_path, monkeypatch, capsys):
    import pspb_codegen.report.writing as writing

    out = tmp_path / "report"
    before = old_set(out, REPORT_FILES)
    # The prose comes after the figures: before the fix, new PNGs beside the old report.md.
    monkeypatch.setattr(writing, "render_markdown", interrupt)
    status, err = run_main(capsys, "report", "--tables", "656-1", "--out", str(out))
    assert snapshot(out) == before
    assert status == 130
    assert err.splitlines()[-1] == "interrupted; nothing written"
    assert "Traceback" not in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["report"]


@pytest.mark.parametrize("failing", [2, 6])
def test_a_full_disk_during_a_report_leaves_the_older_report_intact(tmp_path, monkeypatch,
                                                                    capsys, failing):
    out = tmp_path / "report"
    before = old_set(out, REPORT_FILES)
    real_fdopen = os.fdopen
    opened = []

    def fdopen(handle, *args, **kwargs):
        stream = real_fdopen(handle, *args, **kwargs)
        if os.readlink(f"/proc/self/fd/{handle}").startswith(str(tmp_path)):
            opened.append(handle)
            if len(opened) == failing:
                stream.close()
                raise OSError(errno.ENOSPC, "No space left on device")
        return stream

    monkeypatch.setattr(os, "fdopen", fdopen)
    try:
        status, err = run_main(capsys, "report", "--tables", "656-1", "--out", str(out))
    except OSError as exc:  # before the fix: a traceback
        status, err = "raised", repr(exc)
    assert snapshot(out) == before
    assert status == 2
    last = err.splitlines()[-1]
    assert last.startswith("error: ") and "No space left on device" in last, err
    assert "Traceback" not in err
    assert snapshot(out) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["report"]


@pytest.mark.parametrize("to", ["process", "group"])
def test_a_sigint_while_report_scores_prints_one_line_and_writes_nothing(tmp_path, to):
    # "group": what Ctrl-C in a terminal does, the forked workers interrupted too.
    out = tmp_path / "report"
    before = old_set(out, REPORT_FILES)
    process = subprocess.Popen(
        [sys.executable, "-m", "pspb_codegen", "report", "--tables", "656-1", "545-1",
         "--out", str(out)], cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
        text=True, start_new_session=True)
    first = process.stderr.readline()  # "scoring 2 tables ...": the work has begun
    assert first.startswith("scoring"), first
    if to == "group":
        scored = process.stderr.readline()  # one table done: the workers are running
        assert scored.startswith("scored"), scored
        os.killpg(process.pid, signal.SIGINT)
    else:
        process.send_signal(signal.SIGINT)
    _, rest = process.communicate(timeout=120)
    assert process.returncode == 130, rest
    assert rest.splitlines()[-1] == "interrupted; nothing written", rest
    assert "Traceback" not in rest
    assert snapshot(out) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["report"]


def test_an_interrupted_simulation_leaves_the_older_one(tmp_path, monkeypatch, capsys):
    import pspb_codegen.report as report

    out = tmp_path / "sim"
    before = old_set(out, ("simulation.json", "simulation.png"))
    # simulation.json is written before the figure is drawn.
    monkeypatch.setattr(report, "draw_simulation", interrupt)
    status, err = run_main(capsys, "simulate", "--table", "656-1", "--dt", "1e-3",
                           "--out", str(out))
    assert snapshot(out) == before
    assert (status, err) == (130, "interrupted; nothing written\n")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["sim"]


def test_an_interrupted_fit_leaves_the_older_one(tmp_path, monkeypatch, capsys):
    import pspb_codegen.report.fit_output as fit_output

    out = tmp_path / "fit"
    before = old_set(out, ("fit.json", "fit.png", "fit.md"))
    real_draw = fit_output.draw_fit

    def draw_then_interrupt(result, path):
        real_draw(result, path)  # fit.png complete: before the fix, beside the old fit.json
        raise KeyboardInterrupt

    monkeypatch.setattr(fit_output, "draw_fit", draw_then_interrupt)
    status, err = run_main(capsys, "fit", "--table", "434-1", "--out", str(out))
    assert snapshot(out) == before
    assert status == 130
    assert err.splitlines()[-1] == "interrupted; nothing written"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["fit"]


def test_an_interrupted_gait_leaves_both_older_folders(tmp_path, monkeypatch, capsys):
    import pspb_codegen.report.gait_output as gait_output

    out, c_out = tmp_path / "gait", tmp_path / "c"
    before = old_set(out, ("gait.json", "gait.md", "gait.png", "gait_hip.png"))
    c_before = old_set(c_out, ("gait.c", "gait.h"))
    # gait.png is drawn before each joint's figure.
    monkeypatch.setattr(gait_output, "draw_joint", interrupt)
    status, err = run_main(capsys, "gait", "--recording", "winter", "--joints", "hip=656-1",
                           "--out", str(out), "--c-out", str(c_out))
    assert snapshot(out) == before and snapshot(c_out) == c_before
    assert status == 130
    assert err.splitlines()[-1] == "interrupted; nothing written"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["c", "gait"]


def test_every_command_turns_ctrl_c_into_one_line_and_status_130(monkeypatch, capsys):
    import pspb_codegen.commands.tables as tables

    monkeypatch.setattr(tables, "list_command", interrupt)
    status, err = run_main(capsys, "list")
    assert (status, err) == (130, "interrupted; nothing written\n")
