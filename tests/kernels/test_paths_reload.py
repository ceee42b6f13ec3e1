"""``load()`` after the folder was rebuilt in the same process (a notebook): the new kernels.

numba's cache is keyed to the file (its modification time and size) and the module name, so
the module is imported again under the same name from the rebuilt file; the kernels then
compiled or taken from the cache must be the new ones, also in a fresh process.
"""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest
from conftest import run_cli

import pspb_codegen

HERMITE = """
[[table]]
name = "reload-me"
description = "version aaaa"
[[table.segment]]
degree = 3
start = ["P", "V"]
end = ["P", "V"]
"""
#: Another cubic: start P, V, A and end P.
SECOND = HERMITE.replace('end = ["P", "V"]', 'end = ["P"]').replace(
    'start = ["P", "V"]', 'start = ["P", "V", "A"]')
KNOTS = np.array([0.0, 1.0])
STATES = np.array([[1.0, 0.0, 0.0], [2.0, 0.0, 0.0]])
#: The coefficients of both, by hand: Hermite 1 + 3 t^2 - 2 t^3; the other 1 + t^3.
FIRST_COEFFS, SECOND_COEFFS = [1.0, 0.0, 3.0, -2.0], [1.0, 0.0, 0.0, 1.0]


def build(toml, text, out):
    toml.write_text(text, encoding="utf-8")
    run_cli("build", str(toml), "--out", str(out), "-q", "--no-cache", check=True)


@pytest.fixture
def folder(tmp_path):
    return tmp_path / "k", tmp_path / "t.toml"


def test_load_gives_the_rebuilt_kernels_and_the_old_module_keeps_its_own(folder):
    out, toml = folder
    build(toml, HERMITE, out)
    first = pspb_codegen.load("reload-me", out)
    np.testing.assert_allclose(first.coefficients(KNOTS, STATES, np.empty(0))[0], FIRST_COEFFS,
                               atol=1e-15)
    assert pspb_codegen.load("reload-me", out) is first  # unchanged: the same module
    build(toml, SECOND, out)
    second = pspb_codegen.load("reload-me", out)
    assert second is not first and second.__name__ == first.__name__
    assert second.CONSTRAINTS == (("start P", "start V", "start A", "end P"),)
    np.testing.assert_allclose(second.coefficients(KNOTS, STATES, np.empty(0))[0],
                               SECOND_COEFFS, atol=1e-15)
    np.testing.assert_allclose(first.coefficients(KNOTS, STATES, np.empty(0))[0],
                               FIRST_COEFFS, atol=1e-15)  # compiled before, still its own
    assert pspb_codegen.load("reload-me", out) is second
    # A fresh process, with numba's cache of both versions on disk, computes the new ones.
    child = textwrap.dedent(f"""
        import numpy as np, pspb_codegen
        k = pspb_codegen.load("reload-me", {str(out)!r})
        print(repr(k.coefficients(np.array([0.0, 1.0]), np.array({STATES.tolist()!r}),
                                  np.empty(0))[0].tolist()))
    """)
    printed = subprocess.run([sys.executable, "-c", child], capture_output=True, text=True,
                             check=True, env=os.environ.copy()).stdout
    np.testing.assert_allclose(eval(printed), SECOND_COEFFS, atol=1e-15)


def test_a_rebuild_of_the_same_size_within_the_same_second_is_seen(folder):
    """Python's ``.pyc`` check compares whole seconds and sizes: not enough here."""
    out, toml = folder
    build(toml, HERMITE, out)
    assert pspb_codegen.load("reload-me", out).DESCRIPTION == "version aaaa"
    module = out / "pspb_reload_me.py"
    stat = module.stat()
    build(toml, HERMITE.replace("aaaa", "bbbb"), out)
    # 1 us later: the same whole second for the .pyc, another time for numba's stamp
    os.utime(module, ns=(stat.st_atime_ns, stat.st_mtime_ns + 1000))
    assert module.stat().st_size == stat.st_size
    assert pspb_codegen.load("reload-me", out).DESCRIPTION == "version bbbb"
