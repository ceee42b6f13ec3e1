"""A build's files appear together or not at all (issue 28: interrupts leave nothing mixed).

``write_files`` stages the changed files beside the folder and moves them in
at the end; these tests interrupt and fail it part-way through and look at
the folder with plain ``os``/``pathlib`` calls.
"""

from __future__ import annotations

import os

import pytest

from pspb_codegen.common import files as common_files
from pspb_codegen.compiler import write_files

OLD = {"a.py": "old a\n", "b.py": "old b\n", "c.py": "old c\n"}
NEW = {"a.py": "new a\n", "b.py": "new b\n", "c.py": "new c\n"}


def _folder(tmp_path):
    folder = tmp_path / "generated"
    folder.mkdir()
    for name, text in OLD.items():
        (folder / name).write_text(text)
    (folder / "mine.txt").write_text("a file the build does not write\n")
    return folder


def _contents(folder):
    return {p.name: p.read_text() for p in folder.iterdir()}


def _failing_after(count, error, monkeypatch):
    """Make the ``count``-th staged write raise ``error`` (the first ones succeed)."""
    real = common_files.write_atomically
    calls = []

    def write(path, data, **kwargs):
        calls.append(path)
        if len(calls) == count:
            raise error
        return real(path, data, **kwargs)

    monkeypatch.setattr("pspb_codegen.compiler.writing.write_atomically", write)
    return calls


@pytest.mark.parametrize("error", [KeyboardInterrupt(), OSError(28, "No space left on device")])
def test_an_interrupt_or_full_disk_part_way_leaves_the_old_set(tmp_path, monkeypatch, error):
    folder = _folder(tmp_path)
    before = _contents(folder)
    calls = _failing_after(3, error, monkeypatch)
    with pytest.raises(type(error)):
        write_files(NEW, folder)
    assert len(calls) == 3  # two new files had been written somewhere before the failure
    assert _contents(folder) == before
    assert sorted(os.listdir(tmp_path)) == ["generated"]  # no staging folder left behind


def test_a_whole_set_lands_and_keeps_other_files(tmp_path):
    folder = _folder(tmp_path)
    result = write_files(NEW, folder)
    assert result == [(name, "written") for name in sorted(NEW)]
    assert _contents(folder) == {**NEW, "mine.txt": "a file the build does not write\n"}
    assert sorted(os.listdir(tmp_path)) == ["generated"]


def test_unchanged_files_keep_their_mtime_and_are_not_rewritten(tmp_path):
    folder = _folder(tmp_path)
    old_stat = (folder / "a.py").stat()
    planned = {**OLD, "b.py": "new b\n"}
    result = dict(write_files(planned, folder))
    assert result == {"a.py": "unchanged", "b.py": "written", "c.py": "unchanged"}
    stat = (folder / "a.py").stat()
    assert (stat.st_ino, stat.st_mtime_ns) == (old_stat.st_ino, old_stat.st_mtime_ns)
    assert (folder / "b.py").read_text() == "new b\n"


def test_a_missing_folder_is_made(tmp_path):
    folder = tmp_path / "new" / "generated"
    write_files(NEW, folder)
    assert _contents(folder) == NEW


def test_a_folder_where_the_leg_model_goes_is_refused_first(tmp_path, monkeypatch, capsys):
    from pspb_codegen import cli

    def derive(*args, **kwargs):
        raise AssertionError("derived before refusing")

    import pspb_codegen.compiler as compiler

    monkeypatch.setattr(compiler, "plan_build", derive, raising=False)
    out = tmp_path / "kernels"
    (out / "leg_model.py").mkdir(parents=True)
    assert cli.main(["build", "--no-cache", "--out", str(out)]) == 2
    assert "leg_model.py exists and is not a file" in capsys.readouterr().err
    assert [p.name for p in out.iterdir()] == ["leg_model.py"]
