"""The typed plan: settings, reference, Plan and its rebuilds, and the JSON edge."""

from __future__ import annotations

import numpy as np
import pytest

import pspb_codegen
from pspb_codegen.common.errors import SettingError
from pspb_codegen.design.planning import (
    PlanSettings,
    load_reference,
    make_plan,
    plan_builtin,
)
from pspb_codegen.gait.strides import paper_knots
from pspb_codegen.report.analysis import ReportSettings
from pspb_codegen.report.records import plan_record, reference_record


@pytest.fixture(scope="module")
def winter():
    return load_reference(PlanSettings())


def values_at_knots(plan, orders: int) -> np.ndarray:
    """Derivatives 0..orders-1 at every knot from the right (the last from the left), by numpy."""
    rows = []
    for i in range(len(plan.knots)):
        segment, tau = (i, 0.0) if i < len(plan.knots) - 1 else (i - 1, np.diff(plan.knots)[-1])
        poly = np.polynomial.Polynomial(plan.coefficients[segment])
        rows.append([poly.deriv(r)(tau) for r in range(orders)])
    return np.array(rows)


@pytest.mark.parametrize(("kwargs", "message"), [
    ({"timing": "lab"}, "timing must be 'paper' or 'data'"),
    ({"toe_off": 1.0}, r"--toe-off must be a fraction in \(0, 1\)"),
    ({"toe_off": float("nan")}, "--toe-off must be a fraction"),
    ({"harmonics": 0}, "--harmonics must be at least 1"),
    ({"harmonics": 2.5}, "--harmonics must be at least 1"),
    ({"cycle_duration": 1.1}, "--cycle-duration is for a CSV reference"),
    ({"column": "hip"}, "--column is for a CSV reference"),
])
def test_bad_settings_are_refused_on_construction(kwargs, message):
    with pytest.raises(SettingError, match=message):
        PlanSettings(**kwargs)
    with pytest.raises(SettingError, match=message):
        ReportSettings(**kwargs)


def test_unknown_report_tables_are_refused():
    with pytest.raises(SettingError, match=r"unknown table\(s\) nope, 9-9; known: 434-1"):
        ReportSettings(tables=("656-1", "nope", "9-9"))


def test_reference_timing(winter):
    np.testing.assert_array_equal(winter.knots, paper_knots())
    assert winter.cycle_duration == 1.0 and winter.toe_off == 0.6 and winter.timing == "paper"
    data = load_reference(PlanSettings(timing="data"))
    assert data.cycle_duration == pytest.approx(0.98712) and data.toe_off == 0.609
    assert data.knots[3] == pytest.approx(0.609 * 0.98712)
    record = reference_record(data)
    assert record["knots_s"] == data.knots.tolist() and record["cycle_duration_s"] == 0.98712


def test_plan_reads_its_states_off_the_reference(winter, kernels):
    plan = plan_builtin(winter, "545-2")
    assert plan.name == "545-2" and plan.phase_knots == (0, 3, 6)
    assert plan.cycle_duration == 1.0 and plan.toe_off_time == 0.6
    assert plan.toe_off == pytest.approx(0.6)
    t = np.array([0.0, 0.12, 0.3, 1.0])
    for r in range(4):
        np.testing.assert_allclose(plan.states[:, r], winter.model.derivative(plan.knots, r))
    # 545-2 pins P and V on both sides of every knot.
    np.testing.assert_allclose(values_at_knots(plan, 2), plan.states[:, :2], rtol=1e-9,
                               atol=1e-9)
    # The plan samples in NumPy (evaluation.py), the kernel in numba: the same to rounding.
    np.testing.assert_allclose(plan.evaluate(t),
                               kernels["545-2"].evaluate(plan.coefficients, plan.knots, t),
                               rtol=1e-13, atol=1e-13)
    # Interior P at the middle of each middle segment, from the model.
    middles = [0.5 * (plan.knots[1] + plan.knots[2]), 0.5 * (plan.knots[4] + plan.knots[5])]
    np.testing.assert_allclose(plan.interior, winter.model.derivative(middles, 0))


def test_with_inputs_recomputes_the_coefficients(winter, kernels):
    plan = plan_builtin(winter, "656-1")
    moved = plan.knots.copy()
    moved[1], moved[4] = 0.2, 0.75
    states = plan.states * 1.5
    rebuilt = plan.with_inputs(knots=moved, states=states)
    np.testing.assert_array_equal(rebuilt.knots, moved)
    np.testing.assert_array_equal(rebuilt.interior, plan.interior)
    # 656-1 pins P, V and A on both sides of every knot.
    np.testing.assert_allclose(values_at_knots(rebuilt, 3), states[:, :3], rtol=1e-9, atol=1e-8)
    assert rebuilt.reference is plan.reference and plan.knots[1] == pytest.approx(0.12)
    record = plan_record(rebuilt)
    assert record["knots_s"][1] == 0.2 and record["states"][2][1] == states[2, 1]
    assert np.array(record["coefficients"]).shape == rebuilt.coefficients.shape


@pytest.mark.parametrize("name", ["545-c", "odd_interior", "434-2"])
def test_time_scaling_is_the_same_motion(winter, kernels, all_tables, name):
    plan = make_plan(winter, all_tables[name], kernels[name])
    factor = 1.7
    slow = plan.time_scaled(factor)
    assert slow.cycle_duration == pytest.approx(factor * plan.cycle_duration)
    assert slow.toe_off == pytest.approx(plan.toe_off)
    assert slow.reference.cycle_duration == pytest.approx(factor)
    # p(t) on the slow cycle is p(t / s) of the planned one: a_j -> a_j / s**j.
    powers = factor ** np.arange(plan.coefficients.shape[1])
    np.testing.assert_allclose(slow.coefficients, plan.coefficients / powers,
                               rtol=1e-9, atol=1e-9 * np.abs(plan.coefficients).max())
    t = np.linspace(0.0, 1.0, 9)
    np.testing.assert_allclose(slow.reference.model.pvaj(factor * t),
                               plan.reference.model.pvaj(t) / factor ** np.arange(4), rtol=1e-9,
                               atol=1e-9)
    with pytest.raises(SettingError, match="positive"):
        plan.time_scaled(0.0)


def test_interior_orders_follow_the_interior_values(winter, kernels, all_tables):
    plan = make_plan(winter, all_tables["odd_interior"], kernels["odd_interior"])
    assert plan.interior_orders == (1, 2, 0, 1) * 3 and len(plan.interior) == 12
    assert pspb_codegen.table("434-1").interior_per_phase == 0
