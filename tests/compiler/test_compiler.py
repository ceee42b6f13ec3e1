"""The compiler driver: stages, targets, input bindings, shared CSE, headers, structure."""

from __future__ import annotations

import os
import stat

import pytest
import sympy
from conftest import REPO

import pspb_codegen
from pspb_codegen.common.errors import SettingError
from pspb_codegen.compiler import cse
from pspb_codegen.compiler import driver as compiler
from pspb_codegen.compiler.derive import derive_coefficients

PACKAGE = REPO / "pspb_codegen"


def test_cse_runs_once_per_block_for_all_targets(monkeypatch):
    """Both targets print the same reduced table: CSE is not repeated per target."""
    calls = []
    real = cse.sp.cse

    def counting(*args, **kwargs):
        calls.append(1)
        return real(*args, **kwargs)

    monkeypatch.setattr(cse.sp, "cse", counting)
    table = pspb_codegen.table("434-1")
    files = compiler.compile_table(table, compiler.TARGETS)
    assert set(files) == {"python", "c"}
    assert set(files["c"]) == {"pspb_434_1.h", "pspb_434_1.c"}
    assert len(calls) == len(table.segments)  # one block per segment, once


def test_input_bindings_name_array_row_column_and_slot(user_tables):
    """Written out by hand for a table with interior constraints in two segments."""
    derived = derive_coefficients(user_tables["odd_interior"])
    got = [(b.name, b.segment, b.array, b.row, b.column, b.slot) for b in derived.bindings]
    assert got == [
        ("P_s", 0, "states", 0, 0, None),
        ("V_s", 0, "states", 0, 1, None),
        ("P_e", 0, "states", 1, 0, None),
        ("V_i0", 0, "interior", None, None, 0),
        ("A_i1", 0, "interior", None, None, 1),
        ("P_i2", 0, "interior", None, None, 2),
        ("P_s", 1, "states", 1, 0, None),
        ("P_e", 1, "states", 2, 0, None),
        ("V_i0", 1, "interior", None, None, 3),
    ]
    # Each solution's inputs are its segment's bindings, in order.
    for i, solution in enumerate(derived.segments):
        assert solution.values == tuple(b.symbol for b in derived.bindings if b.segment == i)


def test_coupled_bindings_carry_the_segment_number():
    derived = derive_coefficients(pspb_codegen.table("545-c"))
    names = [b.name for b in derived.bindings]
    assert len(set(names)) == len(names)
    assert "P_i0_2" in names and "P_s_1" in names
    assert derived.phase.values == tuple(
        tuple(b.symbol for b in derived.bindings if b.segment == i) for i in range(3))


def test_blocks_emit_only_the_durations_they_read(user_tables):
    files = compiler.compile_table(user_tables["t_only"], compiler.TARGETS)
    python, c = files["python"]["pspb_t_only.py"], files["c"]["pspb_t_only.c"]
    solve = python.split("def _solve(")[1].split("# segment 1")[1].split("return out")[0]
    first, second = solve.split("# segment 2")
    assert "        T = knots[k + 1] - knots[k]\n" in first and "h = " not in first
    assert "        h = 1.0 / (knots[k + 2] - knots[k + 1])\n" in second and "T = " not in second
    assert "const double T = knots[k + 1] - knots[k];" in c
    assert "const double h = 1.0 / (knots[k + 2] - knots[k + 1]);" in c
    assert "(void)T" not in c and "(void)h" not in c and "+ 0]" not in c and "(k)" not in c


def test_constants_are_tuples():
    coupled = compiler.compile_table(pspb_codegen.table("cubic-c2"))["python"]
    assert "COUPLINGS = ((1, 'V,A'), (2, 'V,A'))\n" in coupled["pspb_cubic_c2.py"]
    plain = compiler.compile_table(pspb_codegen.table("656-1"))["python"]["pspb_656_1.py"]
    assert "COUPLINGS = ()\n" in plain


def test_c_continuation_lines_align_with_the_parenthesis(user_tables):
    for table in (user_tables["odd_interior"], pspb_codegen.table("434-1")):
        files = compiler.compile_table(table, (compiler.resolve_target("c"),))["c"]
        for text in files.values():
            lines = text.splitlines()
            for i, line in enumerate(lines):
                if line.startswith("int pspb_") and line.endswith(","):
                    column = line.index("(") + 1
                    follower = lines[i + 1]
                    assert len(follower) - len(follower.lstrip()) == column, follower


def test_headers_record_the_sympy_version():
    files = compiler.compile_table(pspb_codegen.table("434-2"), compiler.TARGETS)
    for texts in files.values():
        for text in texts.values():
            assert compiler.recorded_sympy_version(text) == sympy.__version__
    assert compiler.recorded_sympy_version("# table: 'x'\n") is None


def test_unknown_target_is_a_setting_error():
    with pytest.raises(SettingError, match="unknown target 'fortran'; known: python, c"):
        compiler.plan_build([], target="fortran")


def test_written_files_get_the_umask_mode(tmp_path):
    previous = os.umask(0o027)
    try:
        compiler.write_files({"a.txt": "x\n"}, tmp_path)
    finally:
        os.umask(previous)
    assert stat.S_IMODE((tmp_path / "a.txt").stat().st_mode) == 0o640


def test_templates_are_at_most_400_lines():
    for template in (REPO / "templates").glob("*.j2"):
        assert len(template.read_text(encoding="utf-8").splitlines()) <= 400, template.name
