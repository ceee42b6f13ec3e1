"""metrics.json holds each table's plan: its knots, states, interior values and coefficients."""

from __future__ import annotations

import json

import numpy as np
from conftest import run_cli
from independent_fit import solve_inputs


def test_metrics_json_holds_each_plan_and_its_coefficients_solve_its_states(tmp_path):
    run_cli("report", "--tables", "656-1", "545-2", "--out", str(tmp_path), check=True)
    data = json.loads((tmp_path / "metrics.json").read_text(encoding="utf-8"))
    for name, entry in data["tables"].items():
        plan = entry["plan"]
        assert plan["table"] == name
        assert plan["knots_s"] == data["reference"]["knots_s"]
        trajectory = solve_inputs(name, plan["knots_s"], plan["states"], plan["interior"])
        coefficients = np.array(plan["coefficients"])
        for row, expected in zip(coefficients, trajectory.coeffs, strict=True):
            scale = np.abs(expected).max()
            assert np.allclose(row[:len(expected)], expected, rtol=0, atol=1e-9 * scale)
            assert not row[len(expected):].any()
