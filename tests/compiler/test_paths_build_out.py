"""``build``'s output folder and table names, refused in one line before any derivation.

We run as root, whom a read-only folder (mode 0555) does not stop; a read-only file system
does.  So the read-only cases bind-mount a folder read-only in a mount namespace of the
build's own (``unshare -m``): nothing outside that process sees the mount, not even the
repository's ``generated/``, which one case makes read-only for ``build my.toml``.
"""

from __future__ import annotations

import shutil
import subprocess
import sys

import pytest
from conftest import REPO, run_cli

GOOD = """
[[table]]
name = "good"
[[table.segment]]
degree = 3
start = ["P", "V"]
end = ["P", "V"]
"""
TARGETS = [[], ["--target", "c"]]


def _can_mount_read_only() -> bool:
    if shutil.which("unshare") is None:
        return False
    probe = subprocess.run(["unshare", "-m", "--propagation", "private", "sh", "-c",
                            "mount --bind -o ro / / 2>/dev/null || mount -o remount,ro,bind "
                            "/ 2>/dev/null; touch /.pspb_probe 2>/dev/null && exit 1; exit 0"],
                           capture_output=True)
    return probe.returncode == 0


needs_mount = pytest.mark.skipif(not _can_mount_read_only(),
                                 reason="needs unshare -m and a read-only bind mount")


def refused(result: subprocess.CompletedProcess) -> str:
    """The one line of a refusal: exit 2, ``error: ...``, before any table was derived."""
    assert result.returncode == 2, result.stderr
    lines = result.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), result.stderr
    assert "Traceback" not in result.stderr
    return lines[0]


def read_only_build(folder, *args: str) -> subprocess.CompletedProcess:
    """``python -m pspb_codegen ARGS`` with ``folder`` bind-mounted read-only, for it alone."""
    command = " ".join(["mount --bind -o ro", str(folder), str(folder), "&&",
                        sys.executable, "-m", "pspb_codegen", *args])
    return subprocess.run(["unshare", "-m", "--propagation", "private", "sh", "-c", command],
                          capture_output=True, text=True, cwd=REPO, timeout=600)


@pytest.fixture
def toml(tmp_path):
    path = tmp_path / "good.toml"
    path.write_text(GOOD, encoding="utf-8")
    return path


@pytest.mark.parametrize("target", TARGETS)
def test_out_that_is_a_file_or_below_one(target, toml, tmp_path):
    afile = tmp_path / "afile"
    afile.write_text("keep me")
    line = refused(run_cli("build", str(toml), "--out", str(afile), "--no-cache", *target))
    assert line == f"error: --out {afile}: is a file, not a folder"
    below = afile / "sub"
    line = refused(run_cli("build", str(toml), "--out", str(below), "--no-cache", *target))
    assert line == f"error: --out {below}: cannot create a folder below the file {afile}"
    assert afile.read_text() == "keep me"
    # --check only reads, but a file is no folder to compare with either
    refused(run_cli("build", str(toml), "--out", str(afile), "--check", *target))


@needs_mount
@pytest.mark.parametrize("target", TARGETS)
def test_out_on_a_read_only_file_system(target, toml, tmp_path):
    mounted = tmp_path / "ro"
    mounted.mkdir()
    for out in (mounted, mounted / "new" / "kernels"):
        line = refused(read_only_build(mounted, "build", str(toml), "--out", str(out),
                                       "--no-cache", *target))
        assert line == f"error: --out {out}: {mounted} is on a read-only file system"
    assert list(mounted.iterdir()) == []
    # --check writes nothing, so it may compare with a read-only folder
    check = read_only_build(mounted, "build", str(toml), "--out", str(mounted), "--check",
                            *target)
    assert check.returncode == 1 and "missing" in check.stderr, check.stderr


@needs_mount
@pytest.mark.parametrize("target", TARGETS)
def test_a_read_only_generated_folder(target, toml):
    generated = REPO / "generated"
    before = sorted(p.name for p in generated.iterdir())
    line = refused(read_only_build(generated, "build", str(toml), "--no-cache", *target))
    folder = generated / "c" if target else generated
    assert line == (f"error: the default output folder {folder}: {folder} is on a read-only "
                    "file system; choose another folder with --out DIR")
    refused(read_only_build(generated, "build", "--no-cache", *target))  # the built-in ones
    assert sorted(p.name for p in generated.iterdir()) == before


@pytest.mark.parametrize("out", [None, "elsewhere"])
def test_a_user_table_named_like_a_built_in_one_is_refused_at_build(out, tmp_path):
    toml = tmp_path / "t.toml"
    toml.write_text(GOOD.replace('"good"', '"656_1"'), encoding="utf-8")
    args = ["--out", str(tmp_path / out)] if out else []
    line = refused(run_cli("build", str(toml), "--no-cache", *args))
    assert line.startswith(f"error: {toml.as_posix()}: table 656_1: ")
    if out:
        assert ("has the module name pspb_656_1 of the built-in table 656-1, which report, "
                "simulate, fit and limits would take for it; rename the table") in line
        assert not (tmp_path / out).exists()
    else:
        assert "would overwrite the kernel of the built-in table 656-1" in line


def test_the_built_in_file_itself_may_be_built_elsewhere(tmp_path):
    paper = "pspb_codegen/spec/preset_tables/paper.toml"
    result = run_cli("build", paper, "--out", str(tmp_path / "k"), "-q")
    assert result.returncode == 0, result.stderr
    assert (tmp_path / "k" / "pspb_656_1.py").is_file()


@pytest.mark.parametrize(("target", "name"), [([], "pspb_good.py"), (["--target", "c"],
                                                                      "pspb_good.h")])
def test_a_folder_where_a_file_goes(target, name, toml, tmp_path):
    out = tmp_path / "k"
    (out / name).mkdir(parents=True)
    line = refused(run_cli("build", str(toml), "--out", str(out), "--no-cache", *target))
    assert line == f"error: --out {out}: {out / name} exists and is not a file; move it away"
    assert sorted(p.name for p in out.iterdir()) == [name]
