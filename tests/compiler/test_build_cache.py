"""The build cache: hits, misses, what the key covers, bad entries, turned off, unwritable."""

from __future__ import annotations

import dataclasses
import json
import os
import shutil
import subprocess
import sys
import textwrap

import pytest
from conftest import REPO, run_cli

import pspb_codegen
from pspb_codegen.common.errors import SettingError
from pspb_codegen.compiler import build_cache
from pspb_codegen.compiler import driver as compiler
from pspb_codegen.compiler.build_cache import BuildCache, cache_directory, generator_fingerprint
from pspb_codegen.spec.toml_tables import parse_tables

TOML = """
[[table]]
name = "cached"
description = "a table for the cache tests"
[[table.segment]]
degree = 3
start = ["P", "V"]
end = ["P", "V"]
"""


@pytest.fixture
def table():
    (t,) = parse_tables(TOML, "cache.toml")
    return t


@pytest.fixture
def cache(tmp_path):
    return BuildCache(tmp_path / "cache", generator_fingerprint())


@pytest.fixture
def counted(monkeypatch):
    """Count the tables plan_build derives (as opposed to takes from the cache)."""
    calls = []
    real = compiler.compile_table

    def counting(table, targets, *options):  # options: rebuild command, progress
        calls.append(table.name)
        return real(table, targets, *options)

    monkeypatch.setattr(compiler, "compile_table", counting)
    return calls


def test_miss_then_hit_gives_the_same_files(table, cache, counted):
    first = compiler.plan_build([table], cache=cache)
    second = compiler.plan_build([table], cache=cache)
    assert counted == ["cached"]  # derived once, then served
    assert second == first == compiler.plan_build([table])  # and equal to an uncached build
    assert cache.build([table], "python") == first
    assert len(list(cache.directory.glob("*.json"))) == 2  # the table, the folder's __init__


def test_a_miss_for_one_table_derives_only_that_one(table, cache, counted):
    other = pspb_codegen.table("434-2")
    compiler.plan_build([table], cache=cache)
    assert cache.build([table, other], "python") is None
    compiler.plan_build([table, other], cache=cache)
    assert counted == ["cached", "434-2"]


def test_the_key_follows_the_table_content(table, cache):
    key = cache.key("python", table)
    (same,) = parse_tables(TOML, "cache.toml")
    assert cache.key("python", same) == key
    changes = [
        dataclasses.replace(table, description="another text"),  # in the docstring
        dataclasses.replace(table, source="elsewhere.toml"),      # in the header
        dataclasses.replace(table, name="cached2"),
        parse_tables(TOML.replace('end = ["P", "V"]', 'end = ["P", "A"]'), "cache.toml")[0],
        parse_tables(TOML.replace("degree = 3", "degree = 4").replace(
            'end = ["P", "V"]', 'end = ["P", "V"]\ninterior = [{ at = "1/3", order = "P" }]'),
            "cache.toml")[0],
    ]
    keys = {cache.key("python", t) for t in changes}
    assert len(keys) == len(changes) and key not in keys
    assert cache.key("c", table) != key  # and the target


def test_the_key_follows_generator_version_sympy_version_and_templates(
        table, tmp_path, monkeypatch):
    base = BuildCache(tmp_path, generator_fingerprint()).key("python", table)

    def key_with(**patch) -> str:
        with monkeypatch.context() as m:
            for name, value in patch.items():
                m.setattr(build_cache, name, value)
            return BuildCache(tmp_path, generator_fingerprint()).key("python", table)

    assert key_with() == base
    assert key_with(__version__="9.9.9") != base
    real_version = build_cache.metadata.version
    fake = type("M", (), {"version": staticmethod(
        lambda name: "0.0.1" if name == "sympy" else real_version(name))})
    assert key_with(metadata=fake) != base
    templates = tmp_path / "templates"
    shutil.copytree(REPO / "templates", templates)
    fake_resources = type("R", (), {"files": staticmethod(lambda package: templates)})
    assert key_with(resources=fake_resources) == base  # the same templates, copied
    kernels = templates / "numba_kernels.py.j2"
    kernels.write_text(kernels.read_text() + "{# one more comment #}\n")
    assert key_with(resources=fake_resources) != base


@pytest.mark.parametrize("damage", ["garbage", "truncated", "edited", "not a dict", "empty"])
def test_a_corrupt_entry_is_ignored_and_rewritten(table, cache, counted, damage):
    files = compiler.plan_build([table], cache=cache)
    key = cache.key("python", table)
    path = cache.path(key)
    text = path.read_text()
    path.write_text({
        "garbage": "\x00\x01 not json",
        "truncated": text[: len(text) // 2],
        "edited": text.replace("h = 1.0 /", "h = 2.0 /"),  # the checksum no longer holds
        "not a dict": "[1, 2, 3]",
        "empty": "",
    }[damage])
    assert cache.load(key) is None
    assert compiler.plan_build([table], cache=cache) == files
    assert counted == ["cached", "cached"]  # derived again
    assert cache.load(key) is not None  # and rewritten
    assert json.loads(path.read_text())["key"] == key


def test_a_foreign_entry_under_the_right_name_is_ignored(table, cache, counted):
    other = dataclasses.replace(table, description="another text")
    compiler.plan_build([other], cache=cache)
    # The other table's (valid, checksummed) entry, put where this table's belongs.
    shutil.copy(cache.path(cache.key("python", other)), cache.path(cache.key("python", table)))
    assert cache.load(cache.key("python", table)) is None
    files = compiler.plan_build([table], cache=cache)
    assert "a table for the cache tests" in files["pspb_cached.py"]
    assert counted == ["cached", "cached"]


def test_the_cache_folder_follows_xdg_and_can_be_turned_off(tmp_path):
    assert cache_directory({"XDG_CACHE_HOME": str(tmp_path)}) == tmp_path / "pspb_codegen"
    home = {"HOME": "/home/u"}
    assert cache_directory(home) == build_cache.Path("/home/u/.cache/pspb_codegen")
    # A relative XDG_CACHE_HOME is ignored, as the XDG spec says.
    assert cache_directory({**home, "XDG_CACHE_HOME": "rel"}) == \
        build_cache.Path("/home/u/.cache/pspb_codegen")
    for off in ("off", "OFF", "0", "no", "false"):
        assert cache_directory({"PSPB_CODEGEN_CACHE": off}) is None
        assert BuildCache.from_environment({"PSPB_CODEGEN_CACHE": off}) is None
    assert cache_directory({"PSPB_CODEGEN_CACHE": "on", **home}) is not None
    with pytest.raises(SettingError, match="PSPB_CODEGEN_CACHE='maybe': use 'off'"):
        cache_directory({"PSPB_CODEGEN_CACHE": "maybe"})


def _build(tmp_path, *args, env=None):
    toml = tmp_path / "cache.toml"
    toml.write_text(TOML, encoding="utf-8")
    return run_cli("build", str(toml), "--out", str(tmp_path / "out"), *args,
                   env={"XDG_CACHE_HOME": str(tmp_path / "xdg"), **(env or {})})


def test_cli_fills_the_cache_and_checks_from_it(tmp_path):
    first = _build(tmp_path)
    assert first.returncode == 0, first.stderr
    assert "[1/1] cached: derived and rendered in" in first.stderr
    entries = list((tmp_path / "xdg" / "pspb_codegen").glob("*.json"))
    assert len(entries) == 2
    check = _build(tmp_path, "--check")
    assert check.returncode == 0, check.stderr
    assert "[1/1] cached: from the build cache" in check.stderr
    # A stale file is still found when the plan comes from the cache.
    module = tmp_path / "out" / "pspb_cached.py"
    module.write_text(module.read_text().replace("h = 1.0 /", "h = 2.0 /"))
    stale = _build(tmp_path, "--check")
    assert stale.returncode == 1 and f"{module}: stale" in stale.stderr


def test_cli_without_the_cache_writes_no_entry(tmp_path):
    bad = _build(tmp_path, env={"PSPB_CODEGEN_CACHE": "maybe"})
    assert bad.returncode == 2 and len(bad.stderr.strip().splitlines()) == 1, bad.stderr
    assert "PSPB_CODEGEN_CACHE='maybe'" in bad.stderr
    assert not (tmp_path / "out").exists()  # refused before any work
    for args, env in ((("--no-cache",), None), ((), {"PSPB_CODEGEN_CACHE": "off"})):
        result = _build(tmp_path, *args, env=env)
        assert result.returncode == 0, result.stderr
        assert "derived and rendered" in result.stderr
        assert not (tmp_path / "xdg").exists()


def test_an_unwritable_cache_folder_does_not_fail_the_build(tmp_path):
    blocker = tmp_path / "xdg"
    blocker.write_text("a file where the cache folder would go\n")
    result = _build(tmp_path)
    assert result.returncode == 0, result.stderr
    assert (tmp_path / "out" / "pspb_cached.py").is_file()
    again = _build(tmp_path, "--check")
    assert again.returncode == 0 and "derived and rendered" in again.stderr


def test_a_cached_check_imports_neither_sympy_nor_jinja2(tmp_path):
    assert _build(tmp_path).returncode == 0
    probe = textwrap.dedent(f"""
        import sys
        from pspb_codegen.cli import main
        status = main(["build", {str(tmp_path / "cache.toml")!r}, "--out",
                       {str(tmp_path / "out")!r}, "--check", "-q"])
        print(status, sorted(m for m in ("sympy", "jinja2", "numpy") if m in sys.modules))
    """)
    result = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True,
                            env={**os.environ, "XDG_CACHE_HOME": str(tmp_path / "xdg")},
                            cwd=REPO)
    assert result.stdout.split("\n")[0] == "0 []", result.stdout + result.stderr


def test_forked_jobs_build_what_one_process_builds(tmp_path):
    """plan_build with jobs=2 (forked workers, in a fresh process without numba) returns
    the files of jobs=1, in the same order, with some tables from the cache and the
    others derived; progress names each table once."""
    probe = textwrap.dedent("""
        import json, sys
        from pathlib import Path
        from pspb_codegen.compiler import driver as compiler
        from pspb_codegen.common import forking
        from pspb_codegen.compiler.build_cache import BuildCache, generator_fingerprint
        from pspb_codegen.spec.toml_tables import presets
        tables = list(presets())
        serial = compiler.plan_build(tables, jobs=1)
        cache = BuildCache(Path(sys.argv[1]), generator_fingerprint())
        compiler.plan_build(tables[::3], cache=cache)
        seen = []
        forked = compiler.plan_build(tables, lambda i, n, t, s, hit: seen.append([i, t.name, hit]),
                                     cache=cache, jobs=2)
        print(json.dumps({"safe": forking.fork_is_safe(), "same": forked == serial,
                          "order": list(forked) == list(serial), "seen": seen,
                          "names": [t.name for t in tables]}))
    """)
    result = subprocess.run([sys.executable, "-c", probe, str(tmp_path / "cache")],
                            capture_output=True, text=True, cwd=REPO, timeout=300)
    assert result.returncode == 0, result.stderr
    report = json.loads(result.stdout)
    assert report["safe"] and report["same"] and report["order"]
    names = report["names"]
    assert [i for i, _, _ in report["seen"]] == list(range(1, len(names) + 1))
    assert sorted(name for _, name, _ in report["seen"]) == sorted(names)
    assert {name for _, name, hit in report["seen"] if hit} == set(names[::3])


def test_jobs_must_be_positive(tmp_path):
    result = _build(tmp_path, "--jobs", "0")
    assert result.returncode == 2 and result.stderr.strip().splitlines() == [
        "error: --jobs must be a positive integer, got 0"]
    assert not (tmp_path / "out").exists()
