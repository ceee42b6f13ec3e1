"""A gait of several joints: shared events, periodic plans and fits, limits for the whole gait.

Every figure is checked against the independent routes of tests/independent*.py: each
segment's coefficients one ``numpy.linalg.solve`` of the preset TOML's constraints with the
states the plan gives, the peaks numpy's companion-matrix roots.
"""

from __future__ import annotations

import independent as ind
import numpy as np
import pytest
from independent_fit import solve_inputs
from independent_limits import kinematic_peak

import pspb_codegen
from pspb_codegen.common import SettingError
from pspb_codegen.design import (
    JointCurve,
    PlanSettings,
    TableChoice,
    fit_plan,
    gait_limits,
    load_reference,
    plan_builtin,
    plan_gait,
    resolve_tables,
)
from pspb_codegen.gait import FourierReference, builtin_stride
from pspb_codegen.report.gait_output import plan_side

TABLES = {"hip": "656-1", "knee": "545-2", "ankle": "434-1"}


def curves() -> tuple[dict[str, JointCurve], float, float]:
    """Three joints' mean curves over one cycle: Winter's hip and two others shaped from it
    (a shift in phase and a larger, sharper swing), with a made-up spread."""
    stride = builtin_stride("winter")
    hip = np.asarray(stride.angle)
    knee = 30.0 + 1.8 * np.roll(hip, 25) - 0.6 * np.roll(hip, 60)
    ankle = 0.5 * np.roll(hip, -15) - 5.0
    spread = np.full_like(hip, 1.5)
    return ({"hip": JointCurve(hip, spread), "knee": JointCurve(knee, 2.0 * spread),
             "ankle": JointCurve(ankle, None)}, stride.duration, stride.toe_off)


@pytest.fixture(scope="module")
def gait():
    joints, cycle, toe_off = curves()
    choices = dict(zip(TABLES, resolve_tables(list(TABLES.values())), strict=True))
    return plan_gait(joints, cycle, toe_off, choices, source="test curves", fit=True)


def independent(plan, name):
    return solve_inputs(name, plan.knots, plan.states, plan.interior)


def test_every_joint_shares_the_cycle_start_toe_off_and_end(gait):
    for joint in gait.joints.values():
        for plan in (joint.planned, joint.plan):
            assert plan.knots[[0, 3, 6]] == pytest.approx(gait.shared_knots, abs=1e-15)
    assert gait.shared_knots[1] == pytest.approx(gait.toe_off * gait.cycle_s)


@pytest.mark.parametrize("joint", TABLES)
def test_the_fit_repeats_without_a_step(gait, joint):
    plan = gait.joints[joint].plan
    states = plan.states[:, :plan.table.state_columns]
    span = np.ptp(states, axis=0)
    assert np.all(np.abs(states[-1] - states[0]) <= 1e-9 * span)
    # The trajectory itself, solved independently from those states, walked again:
    trajectory = independent(plan, TABLES[joint])
    pinned = max(c.order for c in plan.table.segments[0].start)
    for r in range(pinned + 1):
        start = trajectory(np.array([plan.knots[0]]), r)[0]
        end = trajectory(np.array([plan.knots[-1]]), r, side="left")[0]
        assert abs(end - start) <= 1e-9 * max(1.0, np.ptp(states[:, r])), r


@pytest.mark.parametrize("joint", TABLES)
def test_the_fit_follows_the_mean_curve_far_better_than_the_paper_knots(gait, joint):
    plans = gait.joints[joint]
    grid = plans.grid
    mean = plans.curve.mean_deg
    rmse = {}
    for label, plan in (("paper", plans.planned), ("fitted", plans.plan)):
        samples = independent(plan, TABLES[joint])(grid)
        rmse[label] = float(np.sqrt(np.mean((samples - mean) ** 2)))
        assert plan_side(plan, plans)["rmse_deg"] == pytest.approx(rmse[label], rel=1e-9)
    assert rmse["fitted"] <= 0.15 * rmse["paper"], rmse


def test_within_sd_is_the_share_of_samples_inside_the_band(gait):
    for joint in ("hip", "knee"):
        plans = gait.joints[joint]
        samples = independent(plans.plan, TABLES[joint])(plans.grid)
        inside = np.abs(samples - plans.curve.mean_deg) <= plans.curve.sd_deg
        assert plan_side(plans.plan, plans)["within_sd"] == pytest.approx(inside.mean())
    assert plan_side(gait.joints["ankle"].plan, gait.joints["ankle"])["within_sd"] is None


def test_the_shortest_common_cycle_and_its_binding_joint(gait):
    limits = {"hip": {"velocity": 150.0}, "knee": {"acceleration": 3000.0, "jerk": 9e4},
              "ankle": {"velocity": 80.0}}
    found = gait_limits(gait, limits)
    need = {}
    for joint, given in limits.items():
        trajectory = independent(gait.joints[joint].plan, TABLES[joint])
        order = {"velocity": 1, "acceleration": 2, "jerk": 3}
        need[joint] = max((kinematic_peak(trajectory, order[q]) / v) ** (1 / order[q])
                          for q, v in given.items())
        assert found.factors[joint] == pytest.approx(need[joint], rel=1e-9)
    binding = max(need, key=need.get)
    assert found.binding_joint == binding
    assert found.shortest_cycle_s == pytest.approx(need[binding] * gait.cycle_s, rel=1e-9)
    # All joints scaled together: at the common cycle the binding limit holds with
    # equality and every other joint within its own.
    for joint, given in limits.items():
        scaled = gait.joints[joint].plan.time_scaled(found.factor)
        peaks = np.abs(scaled.kernel.peaks(scaled.coefficients, scaled.knots)).max(axis=1)
        for q, value in given.items():
            r = {"velocity": 1, "acceleration": 2, "jerk": 3}[q]
            assert peaks[r] <= value * (1 + 1e-9)
            if joint == binding and q == found.binding[joint]:
                assert peaks[r] == pytest.approx(value, rel=1e-9)


@pytest.mark.parametrize(("limits", "message"), [
    ({"elbow": {"velocity": 1.0}}, "joint 'elbow', which the gait does not have"),
    ({"hip": {"torque": 1.0}}, "a gait's limits are velocity, acceleration, jerk"),
    ({"hip": {"velocity": -1.0}}, "must be a positive finite number"),
    ({"hip": {"velocity": float("nan")}}, "must be a positive finite number"),
    ({}, "no limit given"),
    ({"hip": {"velocity": 1e100}}, "is out of range: the shortest cycle it allows is"),
    ({"knee": {"jerk": 1e-300}}, r"1e-300 deg/s³ is out of range"),
])
def test_bad_limits_are_refused(gait, limits, message):
    with pytest.raises(SettingError, match=message):
        gait_limits(gait, limits)


def test_a_periodic_reference_repeats_every_derivative():
    model = FourierReference.fit(builtin_stride("winter"), 8, periodic=True)
    assert model.drift == 0.0 and model.periodic
    for r in range(6):
        start, end = model.derivative(np.array([0.0, model.duration]), r)
        assert abs(end - start) <= 1e-12 * max(1.0, abs(start)) * 10 ** r


def test_todays_fit_steps_at_heel_strike_and_the_periodic_one_does_not():
    """The issue's numbers: Winter's 656-1 fitted without --periodic jumps by about 12 deg/s
    and 1,750 deg/s² when the cycle is walked again."""
    for periodic in (False, True):
        reference = load_reference(PlanSettings(reference="winter", timing="data",
                                                periodic=periodic))
        fitted = fit_plan(plan_builtin(reference, "656-1"), periodic=periodic).fitted
        trajectory = independent(fitted, "656-1")
        jump = [trajectory(np.array([fitted.knots[-1]]), r, side="left")[0]
                - trajectory(np.array([0.0]), r)[0] for r in range(3)]
        if periodic:
            assert np.abs(jump).max() < 1e-6
        else:
            assert abs(jump[1]) > 5.0 and abs(jump[2]) > 500.0


def test_a_periodic_fit_needs_a_periodic_reference():
    plan = plan_builtin(load_reference(PlanSettings(reference="winter")), "656-1")
    with pytest.raises(SettingError, match="needs a periodic reference"):
        fit_plan(plan, periodic=True)


def test_tables_of_other_segment_counts_share_the_events(user_kernel_dir, user_tables):
    """A table of two segments per phase has one via point of its own in each phase, one of
    a single segment none: the cycle's start, toe-off and end stay every joint's."""
    joints, cycle, toe_off = curves()
    two = TableChoice(user_tables["t_only"], pspb_codegen.load("t_only", user_kernel_dir))
    one = TableChoice(user_tables["snap8"], pspb_codegen.load("snap8", user_kernel_dir))
    (three,) = resolve_tables(["656-1"])
    gait = plan_gait({"hip": joints["hip"], "knee": joints["knee"], "ankle": joints["ankle"]},
                     cycle, toe_off, {"hip": three, "knee": two, "ankle": one}, source="x")
    split = toe_off * cycle
    assert gait.joints["knee"].plan.knots == pytest.approx(
        [0.0, 0.5 * split, split, split + 0.5 * (cycle - split), cycle])
    assert gait.joints["ankle"].plan.knots == pytest.approx([0.0, split, cycle])
    for joint in gait.joints.values():
        plan = joint.plan
        assert plan.knots[plan.toe_off_knot] == pytest.approx(gait.shared_knots[1])


def test_independent_route_reads_the_same_tables():
    assert set(TABLES.values()) <= set(ind.preset_tables())
