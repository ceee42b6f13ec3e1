"""Output folders where nothing can be made are refused before any work (issue 28).

As root, ``os.access`` says yes everywhere, also in ``/proc`` and ``/sys``
where no folder can be made; the check makes (and removes) an empty folder.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from pspb_codegen import cli


def _no_derivation(monkeypatch):
    def derive(*args, **kwargs):
        raise AssertionError("the build derived tables before refusing its --out")

    import pspb_codegen.compiler as compiler

    monkeypatch.setattr(compiler, "plan_build", derive, raising=False)


@pytest.mark.skipif(not Path("/proc/self").is_dir(), reason="needs Linux's /proc")
@pytest.mark.parametrize("target", ["python", "c"])
def test_build_into_proc_is_refused_before_deriving(monkeypatch, capsys, target):
    _no_derivation(monkeypatch)
    status = cli.main(["build", "--no-cache", "--target", target, "--out", "/proc/pspb-nothing"])
    err = capsys.readouterr().err
    assert status == 2
    assert err.count("\n") == 1 and "/proc is not writable" in err
    assert not os.path.exists("/proc/pspb-nothing")


def test_a_folder_that_refuses_new_entries_is_refused(monkeypatch, tmp_path, capsys):
    # What /proc does to root, without root: mkdtemp fails although os.access says yes.
    def refuse(*args, **kwargs):
        raise PermissionError(1, "Operation not permitted")

    monkeypatch.setattr("pspb_codegen.common.files.tempfile.mkdtemp", refuse)
    _no_derivation(monkeypatch)
    status = cli.main(["build", "--no-cache", "--out", str(tmp_path / "kernels")])
    assert status == 2
    assert "is not writable (Operation not permitted)" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []
