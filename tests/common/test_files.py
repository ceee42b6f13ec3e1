"""Output files: the umask's mode, atomic replacement, strict JSON, checked folders."""

from __future__ import annotations

import math
import os
import stat
from pathlib import Path

import pytest

from pspb_codegen.common.errors import PathError, UserError
from pspb_codegen.common.files import (
    check_output_dir,
    check_output_file,
    json_text,
    save_figure,
    write_atomically,
)


@pytest.fixture
def umask():
    """Set the process umask for one test, then restore it."""
    saved = os.umask(0o022)
    os.umask(saved)

    def set_mask(mask: int) -> None:
        os.umask(mask)

    yield set_mask
    os.umask(saved)


@pytest.mark.parametrize(("mask", "mode"), [(0o022, 0o644), (0o077, 0o600), (0o002, 0o664)])
def test_written_files_get_the_umasks_mode(tmp_path, umask, mask, mode):
    umask(mask)
    path = tmp_path / "out.txt"
    write_atomically(path, b"text")
    assert stat.S_IMODE(path.stat().st_mode) == mode
    # as open() would have made it
    umask(mask)
    with open(tmp_path / "plain.txt", "wb") as stream:
        stream.write(b"x")
    assert stat.S_IMODE((tmp_path / "plain.txt").stat().st_mode) == mode


def test_an_interrupted_write_keeps_the_old_file_and_leaves_no_temporary(tmp_path, monkeypatch):
    path = tmp_path / "metrics.json"
    path.write_bytes(b"old")

    def interrupted(*_args):
        raise KeyboardInterrupt

    monkeypatch.setattr(os, "replace", interrupted)
    with pytest.raises(KeyboardInterrupt):
        write_atomically(path, b"new contents")
    assert path.read_bytes() == b"old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["metrics.json"]


def test_a_figure_that_fails_half_way_leaves_the_old_png_intact(tmp_path):
    path = tmp_path / "position.png"
    path.write_bytes(b"old png")

    class Failing:
        def savefig(self, stream, format):
            stream.write(b"\x89PNG half")
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        save_figure(Failing(), path)
    assert path.read_bytes() == b"old png"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["position.png"]


def test_a_real_figure_is_a_complete_png(tmp_path, umask):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    umask(0o022)
    fig, ax = plt.subplots()
    ax.plot([0, 1], [0, 1])
    path = save_figure(fig, tmp_path / "f.png")
    plt.close(fig)
    data = path.read_bytes()
    assert data.startswith(b"\x89PNG\r\n\x1a\n") and data.endswith(b"IEND\xaeB`\x82")
    assert stat.S_IMODE(path.stat().st_mode) == 0o644


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_json_is_strict(bad):
    with pytest.raises(ValueError):
        json_text({"rmse": [1.0, bad]})
    assert json_text({"rmse": 1.5}) == '{\n  "rmse": 1.5\n}\n'


def test_an_output_folder_is_checked_without_being_created(tmp_path):
    target = tmp_path / "a" / "b"
    assert check_output_dir(target) == target
    assert not (tmp_path / "a").exists()


def test_an_output_folder_that_is_a_file_is_refused(tmp_path):
    afile = tmp_path / "report"
    afile.write_text("x")
    with pytest.raises(PathError, match="is a file, not a folder"):
        check_output_dir(afile)
    with pytest.raises(PathError, match="below the file"):
        check_output_dir(afile / "sub")
    with pytest.raises(UserError, match="is a folder, not a file"):
        check_output_file(tmp_path, "--json")
    with pytest.raises(PathError, match=r"folder .*report: is a file"):
        check_output_file(afile / "bench.json")


@pytest.mark.skipif(os.geteuid() == 0, reason="root may write anywhere")
def test_an_unwritable_folder_is_refused(tmp_path):
    locked = tmp_path / "locked"
    locked.mkdir(mode=0o500)
    with pytest.raises(PathError, match="not writable"):
        check_output_dir(Path(locked) / "out")
