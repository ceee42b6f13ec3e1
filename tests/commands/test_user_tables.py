"""User tables wherever a built-in one works: --file TABLE.toml and --kernels DIR (issue 14)."""

from __future__ import annotations

import json
import math
import re

import numpy as np
import pytest
from conftest import USER_TABLES_TOML, run_cli

from pspb_codegen.common.errors import PathError, SettingError, TableError
from pspb_codegen.design.planning import PlanSettings, load_reference, resolve_tables
from pspb_codegen.kernels.loading import KernelNotBuiltError

OTHER_767 = USER_TABLES_TOML.replace('degree = 6\nstart = ["P", "V", "A"]',
                                     'degree = 5\nstart = ["P", "V"]', 1)


@pytest.fixture(scope="module")
def user_toml(user_kernel_dir):
    return user_kernel_dir.parent / "user_tables.toml"


def test_user_and_builtin_tables_mix(user_toml, user_kernel_dir):
    choices = resolve_tables(("767-s", "656-1"), [user_toml], user_kernel_dir)
    assert [c.name for c in choices] == ["767-s", "656-1"]
    assert choices[0].kernel.__file__ == str((user_kernel_dir / "pspb_767_s.py").resolve())
    assert choices[1].kernel.TABLE_NAME == "656-1" and choices[1].table.source.startswith(
        "pspb_codegen/spec/preset_tables/")
    everything = [c.name for c in resolve_tables((), [user_toml], user_kernel_dir)]
    assert everything[:10] == ["434-1", "434-2", "545-1", "545-2", "656-1", "656-2", "434-c",
                               "545-c", "656-c", "cubic-c2"]
    assert everything[10:] == ["767-s", "odd_interior", "t_only", "snap8"]


def test_user_table_plans_like_a_builtin(user_toml, user_kernel_dir):
    (choice,) = resolve_tables(("767-s",), [user_toml], user_kernel_dir)
    plan = choice.plan(load_reference(PlanSettings()))
    # Each segment meets the states its start constraints pin (numpy, not the kernel).
    for i in range(len(plan.knots) - 1):
        poly = np.polynomial.Polynomial(plan.coefficients[i])
        for r in (c.order for c in plan.table.segments[i % 3].start):
            assert poly.deriv(r)(0.0) == pytest.approx(plan.states[i, r], rel=1e-9, abs=1e-9)


def test_resolver_refusals(user_toml, user_kernel_dir, tmp_path):
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(KernelNotBuiltError) as info:
        resolve_tables(("767-s",), [user_toml], empty)
    assert str(info.value) == (f"{user_toml.as_posix()}: table 767-s: no kernel in --kernels "
                               f"{empty.as_posix()}; `python -m pspb_codegen build "
                               f"{user_toml.as_posix()} --out {empty.as_posix()}` makes it")
    other = tmp_path / "other.toml"
    other.write_text(OTHER_767)
    with pytest.raises(KernelNotBuiltError, match="built from another version of table 767-s "
                       f"than the one in {re.escape(other.as_posix())}; rebuild it with"):
        resolve_tables(("767-s",), [other], user_kernel_dir)
    clash = tmp_path / "clash.toml"
    clash.write_text(USER_TABLES_TOML.replace('name = "snap8"', 'name = "656-1"'))
    with pytest.raises(TableError, match=r"clash\.toml: table 656-1: has the name of a "
                       "built-in table; rename it"):
        resolve_tables((), [clash], user_kernel_dir)
    with pytest.raises(SettingError, match=r"unknown table\(s\) nope; known: 434-1, .*cubic-c2 "
                       r"\(built-in\); from --file: 767-s, odd_interior, t_only, snap8"):
        resolve_tables(("nope",), [user_toml], user_kernel_dir)
    with pytest.raises(SettingError, match=r"table\(s\) named twice: 656-1"):
        resolve_tables(("656-1", "656-1"))
    with pytest.raises(SettingError, match="give their TOML with --file"):
        resolve_tables(("656-1",), (), user_kernel_dir)
    with pytest.raises(PathError, match=r"--kernels .*missing: no such folder"):
        resolve_tables(("767-s",), [user_toml], tmp_path / "missing")


def test_report_scores_user_and_builtin_tables_together(user_toml, user_kernel_dir, tmp_path):
    out = tmp_path / "report"
    result = run_cli("report", "--tables", "767-s", "656-1", "--file", str(user_toml),
                     "--kernels", str(user_kernel_dir), "--out", str(out))
    assert result.returncode == 0, result.stderr
    data = json.loads((out / "metrics.json").read_text())
    assert list(data["tables"]) == ["767-s", "656-1"]
    assert "| 767-s | position (deg) |" in (out / "report.md").read_text()
    # The reported RMSE against the reference, recomputed with numpy from the plan.
    (choice,) = resolve_tables(("767-s",), [user_toml], user_kernel_dir)
    reference = load_reference(PlanSettings())
    plan = choice.plan(reference)
    grid = reference.grid()
    segment = np.clip(np.searchsorted(plan.knots, grid, side="right") - 1, 0,
                      len(plan.knots) - 2)
    ours = np.array([np.polynomial.Polynomial(plan.coefficients[s])(t - plan.knots[s])
                     for s, t in zip(segment, grid, strict=True)])
    rmse = math.sqrt(np.mean((ours - reference.model.derivative(grid, 0)) ** 2))
    assert data["tables"]["767-s"]["position"]["rmse"] == pytest.approx(rmse, rel=1e-9)


def test_simulate_takes_a_user_table(user_toml, user_kernel_dir, tmp_path):
    out = tmp_path / "sim"
    result = run_cli("simulate", "--table", "odd_interior", "--file", str(user_toml),
                     "--kernels", str(user_kernel_dir), "--out", str(out))
    assert result.returncode == 0, result.stderr
    assert json.loads((out / "simulation.json").read_text())["parameters"]["table"] == \
        "odd_interior"
    missing = run_cli("simulate", "--table", "767-s", "--file", str(user_toml), "--kernels",
                      str(tmp_path), "--out", str(tmp_path / "bad"))
    assert missing.returncode == 2
    assert missing.stderr == (f"error: {user_toml.as_posix()}: table 767-s: no kernel in "
                              f"--kernels {tmp_path.as_posix()}; `python -m pspb_codegen build "
                              f"{user_toml.as_posix()} --out {tmp_path.as_posix()}` makes it\n")
    assert not (tmp_path / "bad").exists()
