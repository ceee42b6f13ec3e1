"""Benchmarks of a whole ``build`` process (issue 13: cold <= 3 s, cached check < 1 s).

Run: ``python -m pytest benchmarks/test_build_benchmarks.py --benchmark-enable``.  Each row
is a fresh ``python -m pspb_codegen`` process over all ten built-in tables, interpreter
start and imports included, with the build cache in a temporary folder (never the
user's).  Every row must succeed (``build --check`` exits 0 against the repository's
``generated/``) before it counts.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent


def _cli(cache_home: Path, *args: str) -> subprocess.CompletedProcess:
    env = {**os.environ, "XDG_CACHE_HOME": str(cache_home)}
    env.pop("PSPB_CODEGEN_CACHE", None)
    result = subprocess.run([sys.executable, "-m", "pspb_codegen", *args], env=env, cwd=REPO,
                            capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stderr
    return result


@pytest.mark.benchmark(group="build process, all ten presets")
@pytest.mark.parametrize("target", ["python", "c"])
def test_cold_build_process(benchmark, tmp_path, target):
    """Derive, CSE and render every table (no cache): ``build --no-cache --check``."""
    result = benchmark.pedantic(_cli, args=(tmp_path, "build", "--target", target,
                                            "--no-cache", "--check"),
                                rounds=3, iterations=1)
    assert result.stderr.count("derived and rendered in") == 10
    assert not (tmp_path / "pspb_codegen").exists()  # --no-cache: nothing stored


@pytest.mark.benchmark(group="build process, all ten presets")
@pytest.mark.parametrize("target", ["python", "c"])
def test_cached_check_process(benchmark, tmp_path, target):
    """``build --check`` with nothing changed: every file from the build cache."""
    _cli(tmp_path, "build", "--target", target, "--check")  # fill the cache
    result = benchmark.pedantic(_cli, args=(tmp_path, "build", "--target", target, "--check"),
                                rounds=5, iterations=1)
    assert result.stderr.count("from the build cache") == 10
