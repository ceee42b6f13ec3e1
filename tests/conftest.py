"""Shared fixtures: compiled kernels are loaded once per session.

numba compiles each kernel the first time it is called and caches the
machine code next to the generated module, so the suite pays compilation
once per machine, not once per test.
"""

from __future__ import annotations

import atexit
import hashlib
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest

import pspb_codegen
from pspb_codegen.spec.toml_tables import parse_tables

REPO = Path(__file__).resolve().parent.parent
SHARED = REPO.parent / "shared"

# The build cache of the tests and of every process they start: a fresh
# folder per session, never the user's ~/.cache/pspb_codegen.
TEST_CACHE_HOME = tempfile.mkdtemp(prefix="pspb-tests-cache-")
os.environ["XDG_CACHE_HOME"] = TEST_CACHE_HOME
os.environ.pop("PSPB_CODEGEN_CACHE", None)
atexit.register(shutil.rmtree, TEST_CACHE_HOME, ignore_errors=True)

#: User tables (not presets) exercised like the presets.
USER_TABLES_TOML = """
[[table]]
name = "767-s"
description = "documented example: a 7-6-7 blend with jerk at the phase ends"
[[table.segment]]
degree = 7
start = ["P", "V", "A", "J"]
end = ["P", "V", "A", "J"]
[[table.segment]]
degree = 6
start = ["P", "V", "A"]
end = ["P", "V", "A"]
interior = [{ at = "1/2", order = "P" }]
[[table.segment]]
degree = 7
start = ["P", "V", "A", "J"]
end = ["P", "V", "A", "J"]

[[table]]
name = "odd_interior"
description = "interior constraints of several orders at uneven fractions"
[[table.segment]]
degree = 5
start = ["P", "V"]
end = ["P"]
interior = [{ at = 0.25, order = "V" }, { at = "2/3", order = "A" }, { at = "0.9", order = "P" }]
[[table.segment]]
degree = 2
start = ["P"]
end = ["P"]
interior = [{ at = "1/3", order = "V" }]

[[table]]
name = "t_only"
description = "start V, end P: a_0 = P_e - T V_s reads T and no h; then a segment that reads h only"
[[table.segment]]
degree = 1
start = ["V"]
end = ["P"]
[[table.segment]]
degree = 2
start = ["P", "V"]
end = ["V"]

[[table]]
name = "snap8"
description = "one segment with snap and order-5 constraints, degree 9"
[[table.segment]]
degree = 9
start = ["P", "V", "A", "J", "S"]
end = ["P", "V", "A", "J", 5]
"""


@pytest.fixture(scope="session")
def user_tables():
    return {t.name: t for t in parse_tables(USER_TABLES_TOML, "tests/conftest.py")}


@pytest.fixture(scope="session")
def user_kernel_dir(tmp_path_factory, user_tables):
    """The user tables built with the real CLI into a session folder."""
    folder = tmp_path_factory.mktemp("user_kernels")
    toml = folder / "user_tables.toml"
    toml.write_text(USER_TABLES_TOML, encoding="utf-8")
    run_cli("build", str(toml), "--out", str(folder / "out"), "-q", check=True)
    return folder / "out"


@pytest.fixture(scope="session")
def all_tables(user_tables):
    """Every table under test: the presets, then the user tables."""
    return {**{name: pspb_codegen.table(name) for name in pspb_codegen.tables()}, **user_tables}


@pytest.fixture(scope="session")
def kernels(user_kernel_dir, user_tables):
    """Kernel module of every table under test, by name."""
    loaded = {name: pspb_codegen.load(name) for name in pspb_codegen.tables()}
    loaded.update({name: pspb_codegen.load(name, user_kernel_dir) for name in user_tables})
    return loaded


def run_cli(*args: str, check: bool = False, env: dict | None = None,
            cwd: Path | None = None) -> subprocess.CompletedProcess:
    """Run ``python -m pspb_codegen ARGS`` in a fresh process."""
    result = subprocess.run(
        [sys.executable, "-m", "pspb_codegen", *args],
        capture_output=True, text=True, env={**os.environ, **(env or {})},
        cwd=cwd or REPO, timeout=600,
    )
    if check and result.returncode != 0:
        raise AssertionError(f"pspb_codegen {' '.join(args)} failed:\n{result.stderr}")
    return result


def numba_index_files(folder: Path, stem: str) -> list[Path]:
    """numba's cache index files (``*.nbi``) of the functions of ``folder/stem.py``.

    numba keeps them in ``folder/__pycache__``, or, when ``NUMBA_CACHE_DIR``
    is set, in ``$NUMBA_CACHE_DIR/<folder name>_<sha1 of the folder's absolute
    path>`` (numba's ``UserProvidedCacheLocator``).
    """
    places = [folder / "__pycache__"]
    cache_dir = os.environ.get("NUMBA_CACHE_DIR")
    if cache_dir:
        for path in {os.path.abspath(folder), str(Path(folder).resolve())}:
            digest = hashlib.sha1(path.encode()).hexdigest()
            places.append(Path(cache_dir) / f"{os.path.basename(path)}_{digest}")
    return sorted(p for place in places for p in place.glob(f"{stem}.*.nbi"))
