"""The C99 target against the numba kernels and its error codes (to_ppoly: test_interop.py)."""

from __future__ import annotations

import ctypes
import shutil
import subprocess
import zlib

import numpy as np
import pytest
from conftest import REPO, USER_TABLES_TOML, run_cli
from reference import evaluation_scale, random_inputs

import pspb_codegen

TABLES = [*pspb_codegen.tables(), "767-s", "odd_interior", "snap8", "t_only"]
CFLAGS = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-O2"]
DOUBLE_P = ctypes.POINTER(ctypes.c_double)
#: Only the tests that compile C need gcc; the others run everywhere.
needs_gcc = pytest.mark.skipif(shutil.which("gcc") is None, reason="needs gcc")


@pytest.fixture(scope="module")
def c_library(tmp_path_factory):
    """Every table under test emitted by the CLI, compiled into one shared library."""
    folder = tmp_path_factory.mktemp("c_target")
    toml = folder / "user.toml"
    toml.write_text(USER_TABLES_TOML)
    out = folder / "src"
    run_cli("build", "--target", "c", "--out", str(out), "-q", check=True)
    run_cli("build", str(toml), "--target", "c", "--out", str(out), "-q", check=True)
    sources = sorted(out.glob("pspb_*.c"))  # the tables; the leg (libm) is tested apart
    assert len(sources) == len(TABLES)
    objects = []
    for source in sources:  # each file on its own, with warnings as errors
        obj = folder / (source.stem + ".o")
        subprocess.run(["gcc", *CFLAGS, "-fPIC", "-c", str(source), "-o", str(obj)],
                       check=True, capture_output=True, text=True)
        if shutil.which("nm"):  # no undefined symbols: nothing from libm or libc
            undefined = subprocess.run(["nm", "-u", str(obj)], capture_output=True, text=True,
                                       check=True).stdout.split()
            assert undefined == [], (source.name, undefined)
        objects.append(str(obj))
    library = folder / "libpspb.so"
    subprocess.run(["gcc", "-shared", "-o", str(library), *objects], check=True)
    lib = ctypes.CDLL(str(library))
    for name in TABLES:
        ident = name.replace("-", "_")
        coefficients = getattr(lib, f"pspb_{ident}_coefficients")
        coefficients.argtypes = [DOUBLE_P, ctypes.c_size_t, DOUBLE_P, ctypes.c_size_t, DOUBLE_P,
                                 ctypes.c_size_t, DOUBLE_P]
        evaluate = getattr(lib, f"pspb_{ident}_evaluate")
        evaluate.argtypes = [DOUBLE_P, DOUBLE_P, ctypes.c_size_t, DOUBLE_P, ctypes.c_size_t,
                             DOUBLE_P]
    return lib


def ptr(array):
    return array.ctypes.data_as(DOUBLE_P) if array is not None else None


def c_coefficients(lib, name, knots, states, interior, max_degree):
    coeffs = np.full((len(knots) - 1, max_degree + 1), -7.0)
    status = getattr(lib, f"pspb_{name.replace('-', '_')}_coefficients")(
        ptr(knots), len(knots), ptr(states), states.shape[1], ptr(interior), len(interior),
        ptr(coeffs))
    return status, coeffs


def c_evaluate(lib, name, coeffs, knots, t):
    out = np.full((len(t), 4), -7.0)
    status = getattr(lib, f"pspb_{name.replace('-', '_')}_evaluate")(
        ptr(coeffs), ptr(knots), len(knots), ptr(t), len(t), ptr(out))
    return status, out


@needs_gcc
@pytest.mark.parametrize("name", TABLES)
def test_c_agrees_with_numba(name, c_library, kernels, all_tables):
    table, kernel = all_tables[name], kernels[name]
    # crc32, not hash(): str hashes change with PYTHONHASHSEED, so would the cases
    rng = np.random.default_rng(zlib.crc32(name.encode()))
    for _ in range(25):
        knots, states, interior = random_inputs(table, rng, n_phases=int(rng.integers(1, 3)))
        status, coeffs = c_coefficients(c_library, name, knots, states, interior,
                                        table.max_degree)
        assert status == 0
        expected = kernel.coefficients(knots, states, interior)
        scale = np.abs(expected).max(axis=1, keepdims=True)
        assert (np.abs(coeffs - expected) <= 1e-12 * scale).all()
        t = np.concatenate([knots, rng.uniform(knots[0] - 1, knots[-1] + 1, 40)])
        # Evaluation on the same coefficients, so that it is judged on its own.
        status, out = c_evaluate(c_library, name, expected, knots, t)
        assert status == 0
        reference = kernel.evaluate(expected, knots, t)
        excess = np.abs(out - reference) - 1e-12 * evaluation_scale(expected, knots, t)
        assert (excess <= 0).all(), (np.argwhere(excess > 0), out[excess > 0],
                                     reference[excess > 0])


GOOD = np.array([0.0, 0.12, 0.48, 0.6])


@needs_gcc
@pytest.mark.parametrize(("knots", "states", "interior", "code"), [
    (np.array([0.0, 0.2, 0.1, 0.6]), np.zeros((4, 3)), np.zeros(1), -3),
    (np.array([0.0, 0.2, 0.2, 0.6]), np.zeros((4, 3)), np.zeros(1), -3),
    (np.array([0.0, 0.2, 0.6]), np.zeros((3, 3)), np.zeros(1), -2),
    (np.array([0.0, 0.1, 0.2, 0.3, 0.6]), np.zeros((5, 3)), np.zeros(1), -2),
    (GOOD, np.zeros((4, 2)), np.zeros(1), -4),
    (GOOD, np.zeros((4, 3)), np.zeros(2), -5),
    (np.array([0.0, np.nan, 0.48, 0.6]), np.zeros((4, 3)), np.zeros(1), -6),
    (GOOD, np.where(np.eye(4, 3) > 0, np.inf, 0.0), np.zeros(1), -6),
    (GOOD, np.zeros((4, 3)), np.array([np.nan]), -6),
])
def test_c_error_codes(knots, states, interior, code, c_library):
    # 545-2: 3 state columns, 1 interior value per phase.
    status, coeffs = c_coefficients(c_library, "545-2", knots, np.ascontiguousarray(states),
                                    interior, 5)
    assert status == code
    assert (coeffs == -7.0).all(), "nothing may be written on error"


@needs_gcc
def test_c_evaluate_error_codes_and_null(c_library):
    status, coeffs = c_coefficients(c_library, "545-2", GOOD, np.zeros((4, 3)), np.zeros(1), 5)
    assert status == 0
    assert c_evaluate(c_library, "545-2", coeffs, GOOD, np.array([0.1, np.inf]))[0] == -6
    assert c_evaluate(c_library, "545-2", coeffs, GOOD[::-1].copy(), np.zeros(2))[0] == -3
    evaluate = c_library.pspb_545_2_evaluate
    assert evaluate(None, ptr(GOOD), 4, None, 0, None) == -1
    coefficients = c_library.pspb_545_2_coefficients
    assert coefficients(ptr(GOOD), 4, None, 3, ptr(np.zeros(1)), 1, ptr(coeffs)) == -1


def test_c_sources_use_no_libm_and_no_allocation():
    sources = sorted((REPO / "generated" / "c").glob("*.[ch]"))
    assert {s.name for s in sources} >= {"leg_model.c", "leg_model.h", "pspb_656_1.c"}
    for source in sources:
        text = source.read_text()
        # The tables need no libm; the leg model needs sin and cos (docs/leg_model.md).
        libm = () if source.name.startswith("leg_model.") else ("#include <math.h>", "pow(")
        for forbidden in (*libm, "malloc", "free(", "static double"):
            assert forbidden not in text, (source.name, forbidden)
    # The fixture checks the compiled objects: no undefined symbols at all.


@needs_gcc
def test_embedded_example_builds_with_its_makefile(tmp_path, kernels):
    if shutil.which("make") is None:
        pytest.skip("needs make")
    example = tmp_path / "example"
    shutil.copytree(REPO / "docs" / "embedded_example", example)
    run_cli("build", "--target", "c", "--out", str(tmp_path / "pspb"), "-q", check=True)
    subprocess.run(["make", "-s", "TABLE=656_1", f"PSPB_DIR={tmp_path / 'pspb'}"], cwd=example,
                   check=True, capture_output=True)
    printed = subprocess.run([str(example / "example")], check=True, capture_output=True,
                             text=True).stdout.split()
    rows = np.array(printed, dtype=float).reshape(3, 5)
    states = np.array([[12.9, -52.0, 560.0, 15000.0], [11.2, -34.0, -1660.0, -11000.0],
                       [-5.6, -20.0, 110.0, 1700.0], [-3.3, 100.0, 2000.0, 5200.0],
                       [9.9, 194.0, -640.0, -57000.0], [17.8, -83.0, 170.0, 20000.0],
                       [12.4, -52.0, 560.0, 15000.0]])
    knots = np.array([0.0, 0.12, 0.48, 0.6, 0.68, 0.92, 1.0])
    expected = kernels["656-1"].trajectory(knots, states, np.empty(0), rows[:, 0])
    np.testing.assert_allclose(rows[:, 1:], expected, rtol=1e-12, atol=1e-9)


@needs_gcc
def test_descriptions_and_sources_reach_c_inert(tmp_path):
    hostile = ('[[table]]\nname = "hostile"\n'
               'description = "*/ int evil(void) { return 1; } /* \\u00e9\\n#include <stdio.h>"\n'
               '[[table.segment]]\ndegree = 1\nstart = ["P"]\nend = ["P"]\n')
    toml = tmp_path / "h*o.toml"
    toml.write_text(hostile)
    out = tmp_path / "c"
    run_cli("build", str(toml), "--target", "c", "--out", str(out), check=True)
    obj = tmp_path / "h.o"
    subprocess.run(["gcc", *CFLAGS, "-c", str(out / "pspb_hostile.c"), "-o", str(obj)],
                   check=True, capture_output=True)
    symbols = subprocess.run(["nm", str(obj)], capture_output=True, text=True).stdout
    assert "evil" not in symbols and "pspb_hostile_evaluate" in symbols
