"""The typed plan: settings, reference, Plan and its rebuilds, and the JSON edge."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import run_cli

import pspb_codegen
from pspb_codegen.common.errors import SettingError
from pspb_codegen.design.planning import (
    PlanSettings,
    load_reference,
    make_plan,
    plan_builtin,
)
from pspb_codegen.gait.strides import builtin_stride, paper_knots
from pspb_codegen.report.analysis import ReportSettings, analyse_table
from pspb_codegen.report.records import plan_record, reference_record

#: A 4-segment table (cubic Hermite segments: P and V at both ends of each).
HERMITE4_TOML = """
[[table]]
name = "hermite4"
description = "four cubic Hermite segments per phase"
""" + """
[[table.segment]]
degree = 3
start = ["P", "V"]
end = ["P", "V"]
""" * 4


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
    # Records may round times to 15 digits (0.6783488639999999 -> 0.678348864).
    np.testing.assert_allclose(record["knots_s"], data.knots, rtol=1e-15, atol=0)
    assert record["cycle_duration_s"] == 0.98712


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
    # Two segments per phase, two phases (not three phases across toe-off).
    assert plan.interior_orders == (1, 2, 0, 1) * 2 and len(plan.interior) == 8
    assert pspb_codegen.table("434-1").interior_per_phase == 0


# ---- the issue of a newcomer's trial: names in any case, any segments per phase ----------

@pytest.mark.parametrize(("given", "name"), [("CSU", "csu"), ("Winter", "winter")])
def test_builtin_reference_names_in_any_case(given, name):
    reference = load_reference(PlanSettings(reference=given, timing="data"))
    assert reference.stride.name == name
    np.testing.assert_array_equal(reference.stride.angle, builtin_stride(name).angle)
    assert reference.toe_off == {"csu": 0.653, "winter": 0.609}[name]
    with pytest.raises(SettingError, match=f"--column is for a CSV reference; the built-in "
                       f"stride '{given}' does not take it"):
        PlanSettings(reference=given, column="hip")


@pytest.fixture(scope="module")
def hermite4(tmp_path_factory):
    folder = tmp_path_factory.mktemp("hermite4")
    (folder / "h.toml").write_text(HERMITE4_TOML, encoding="utf-8")
    run_cli("build", str(folder / "h.toml"), "--out", str(folder / "k"), "-q", check=True)
    (table,) = pspb_codegen.read_table_file(folder / "h.toml")
    return table, pspb_codegen.load("hermite4", folder / "k")


#: Knots by hand on the paper's timing (1 s, toe-off 0.6 s): n - 1 via points per phase,
#: evenly from 20 % to 80 % of it (one at 50 % for two segments, none for one).
HAND_KNOTS = {
    1: [0.0, 0.6, 1.0],
    2: [0.0, 0.3, 0.6, 0.8, 1.0],
    4: [0.0, 0.12, 0.3, 0.48, 0.6, 0.68, 0.8, 0.92, 1.0],
}


def test_tables_of_2_and_4_segments_are_planned_on_their_own_phases(winter, kernels,
                                                                     all_tables, hermite4):
    cases = {2: (all_tables["odd_interior"], kernels["odd_interior"]), 4: hermite4,
             1: (all_tables["snap8"], kernels["snap8"])}
    grid = winter.grid()
    for n, (table, kernel) in cases.items():
        plan = make_plan(winter, table, kernel)
        np.testing.assert_allclose(plan.knots, HAND_KNOTS[n], rtol=0, atol=1e-15)
        assert plan.toe_off_knot == n and plan.toe_off_time == 0.6 and plan.phase_knots == (
            0, n, 2 * n)
        for r in range(4):
            np.testing.assert_allclose(plan.states[:, r],
                                       winter.model.derivative(HAND_KNOTS[n], r), rtol=1e-12)
        # The report names the knot at 0.6 s toe-off, every other inner knot a via point.
        labels = {round(v.time, 12): v.kind for v in analyse_table(plan, grid).via_points}
        assert labels == {round(t, 12): "toe-off" if t == 0.6 else "via point"
                          for t in HAND_KNOTS[n][1:-1]}
    # hermite4 pins P and V on both sides of every knot: the trajectory meets the model there.
    plan = make_plan(winter, *hermite4)
    np.testing.assert_allclose(values_at_knots(plan, 2), winter.model.pvaj(plan.knots)[:, :2],
                               rtol=1e-9, atol=1e-9)


def test_three_segment_plans_keep_the_reference_knots(winter, kernels):
    plan = plan_builtin(winter, "656-1")
    assert plan.knots is winter.knots and winter.knots_for(3) is winter.knots
    assert plan.toe_off_knot == 3 and winter.toe_off_time == 0.6
    data = load_reference(PlanSettings(timing="data", reference="csu"))
    split, cycle = 0.653 * data.cycle_duration, data.cycle_duration
    np.testing.assert_allclose(data.knots_for(2), [0, 0.5 * split, split,
                                                   split + 0.5 * (cycle - split), cycle])
    assert data.toe_off_time == pytest.approx(split, abs=1e-15)
