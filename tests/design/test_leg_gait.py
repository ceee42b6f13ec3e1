"""The leg along a gait plan: torques, rates, powers, work, the limits' shortest cycle, gait.json.

Every number against routes that share no code with the product
(tests/independent_leg_gait.py): the torques by a numpy Newton–Euler of the three
segments, the plans' P, V, A, J from their coefficients by numpy's polynomials, rates by
central differences in time, work by Gauss–Legendre quadrature, the shortest cycle by a
scan over time-scaled cycles, the first crossings by numpy's polynomial roots.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from conftest import run_cli
from independent_leg_gait import ankle_position, newton_euler, parameters, polynomial_pvaj
from scipy.interpolate import PchipInterpolator

from pspb_codegen.common import SettingError
from pspb_codegen.design import (
    JointCurve,
    StanceLoad,
    gait_dynamics,
    gait_limits,
    plan_gait,
    resolve_tables,
    stance_load,
)
from pspb_codegen.design.leg_plan import first_crossing
from pspb_codegen.dynamics import LegModel
from pspb_codegen.gait import builtin_stride

JOINTS = ("hip", "knee", "ankle")
RAD = math.pi / 180.0
#: A 70 kg, 1.75 m body's leg with Winter's fractions (written out: not the product's body.py).
MODEL = LegModel(thigh_mass=7.0, shank_mass=3.255, foot_mass=1.015, thigh_length=0.42875,
                 shank_length=0.4305, thigh_com=0.18565, shank_com=0.18641,
                 foot_com_forward=0.0665, foot_com_up=-0.02,
                 thigh_inertia=7.0 * (0.323 * 0.42875) ** 2,
                 shank_inertia=3.255 * (0.302 * 0.4305) ** 2,
                 foot_inertia=1.015 * (0.475 * 0.14) ** 2)
P = parameters(MODEL)


def curves():
    """Hip, knee and ankle mean curves: Winter's hip and two walking-like shapes from it."""
    stride = builtin_stride("winter")
    hip = np.asarray(stride.angle)
    knee = 35.0 + 30.0 * np.sin(np.linspace(0, 2 * np.pi, len(hip)) - 2.0) ** 3 \
        + 0.3 * np.roll(hip, 20)
    ankle = 5.0 + 10.0 * np.sin(np.linspace(0, 4 * np.pi, len(hip)) + 0.5)
    return {"hip": JointCurve(hip), "knee": JointCurve(knee), "ankle": JointCurve(ankle)}, \
        stride.duration, stride.toe_off


@pytest.fixture(scope="module")
def gait():
    joints, cycle, toe_off = curves()
    tables = {"hip": "656-1", "knee": "545-2", "ankle": "434-1"}
    choices = dict(zip(tables, resolve_tables(list(tables.values())), strict=True))
    return plan_gait(joints, cycle, toe_off, choices, source="test curves")


def synthetic_load(cycle_toe_off: float) -> StanceLoad:
    """A walking-like ground reaction in stance (two humps), zero in swing."""
    f = np.linspace(0.0, 1.0, 101)
    s = np.clip(f / cycle_toe_off, 0.0, 1.0)
    on = (f < cycle_toe_off).astype(float)
    fy = on * 700.0 * (np.sin(np.pi * s) + 0.25 * np.sin(3 * np.pi * s))
    fx = on * 120.0 * np.sin(2 * np.pi * s) * -1.0
    moment = on * (fy * (0.15 * s - 0.03) + 2.0 * np.sin(np.pi * s))
    return StanceLoad(f, np.column_stack([fx, fy, moment]), "synthetic")


@pytest.fixture(scope="module")
def loaded(gait):
    load = synthetic_load(gait.toe_off)
    return load, gait_dynamics({j: p.plan for j, p in gait.joints.items()}, MODEL, gait.cycle_s,
                               gait.shared_knots[1], load=load)


@pytest.fixture(scope="module")
def swing(gait):
    return gait_dynamics({j: p.plan for j, p in gait.joints.items()}, MODEL, gait.cycle_s,
                         gait.shared_knots[1])


def independent_states(gait, t):
    """(4, n, 3): P, V, A, J of each joint (rad), from the plans' coefficients by numpy."""
    return np.stack([polynomial_pvaj(gait.joints[j].plan.coefficients, gait.joints[j].plan.knots,
                                     t) for j in JOINTS], axis=2).transpose(1, 0, 2) * RAD


def independent_load(load: StanceLoad, fraction, q):
    """The wrench about the ankle applied at the (independently computed) ankle."""
    wrench = PchipInterpolator(load.fraction, load.wrench, axis=0)(fraction)
    return np.column_stack([wrench[:, :2], ankle_position(P, q), wrench[:, 2]])


def independent_torque(gait, t, load=None, factor=1.0):
    """Torques at the fractions t / cycle of the cycle ``factor`` × the planned one."""
    q, qd, qdd, _ = independent_states(gait, t)
    forces = None if load is None else independent_load(load, t / gait.cycle_s, q)
    return newton_euler(P, q, qd / factor, qdd / factor**2, forces)


def test_torques_along_the_plan_equal_an_independent_newton_euler(gait, loaded, swing):
    load, dyn = loaded
    expected = independent_torque(gait, dyn.t, load)
    scale = np.abs(expected).max()
    assert np.abs(dyn.torque - expected).max() <= 1e-9 * scale
    free = independent_torque(gait, swing.t)
    assert np.abs(swing.torque - free).max() <= 1e-9 * np.abs(free).max()
    q, qd, _, _ = independent_states(gait, dyn.t)
    assert np.abs(dyn.power - expected * qd).max() <= 1e-9 * np.abs(expected * qd).max()
    # The static part is the torque of the same posture held still.
    assert np.allclose(dyn.static, newton_euler(P, q, 0 * q, 0 * q,
                                                independent_load(load, dyn.t / gait.cycle_s, q)),
                       rtol=0, atol=1e-9 * scale)


def test_the_samples_take_both_sides_of_every_knot(gait, swing):
    for joint in gait.joints.values():
        for knot in joint.plan.knots[1:-1]:
            assert knot in swing.t and np.nextafter(knot, -np.inf) in swing.t


def test_torque_rates_are_the_time_derivative_of_the_torque(gait, loaded):
    load, dyn = loaded
    knots = np.unique(np.concatenate([p.plan.knots for p in gait.joints.values()]))
    h = 1e-5
    t = dyn.t[(np.abs(dyn.t[:, None] - knots[None, :]).min(axis=1) > 10 * h)]
    rate = (independent_torque(gait, t + h, load) - independent_torque(gait, t - h, load)) / (2 * h)
    got = dyn.torque_rate[np.isin(dyn.t, t)]
    assert np.abs(got - rate).max() <= 2e-6 * np.abs(rate).max()


def test_work_per_phase_equals_a_gauss_legendre_quadrature(gait, loaded):
    load, dyn = loaded
    toe, end = gait.shared_knots[1], gait.cycle_s
    # Gauss–Legendre on every stretch between the plans' knots and the load's nodes, where
    # the power is smooth (a polynomial motion, the load a cubic between its nodes).
    breaks = np.unique(np.concatenate([*(p.plan.knots for p in gait.joints.values()),
                                       load.fraction * end]))
    nodes, weights = np.polynomial.legendre.leggauss(12)
    for phase, (a, b) in (("stance", (0.0, toe)), ("swing", (toe, end))):
        edges = np.unique(np.r_[a, breaks[(breaks > a) & (breaks < b)], b])
        lo, hi = edges[:-1, None], edges[1:, None]
        t = (0.5 * (hi - lo) * nodes + 0.5 * (hi + lo)).ravel()
        w = (0.5 * (hi - lo) * weights).ravel()
        qd = independent_states(gait, t)[1]
        power = independent_torque(gait, t, load) * qd
        work = dyn.work(phase)
        for j, joint in enumerate(JOINTS):
            assert work[joint]["net_J"] == pytest.approx(w @ power[:, j], rel=1e-4, abs=1e-4)
            assert work[joint]["positive_J"] == pytest.approx(
                w @ np.maximum(power[:, j], 0), rel=1e-3, abs=1e-3)


@pytest.mark.parametrize("quantity,limits", [
    ("torque", {"hip": 30.0, "knee": 14.0, "ankle": 3.5}),
    ("torque_rate", {"hip": 400.0, "knee": 300.0, "ankle": 60.0}),
    ("power", {"hip": 40.0, "knee": 25.0, "ankle": 6.0}),
])
def test_the_shortest_cycle_matches_an_independent_scan(gait, swing, quantity, limits):
    found = gait_limits(gait, {j: {quantity: v} for j, v in limits.items()}, swing)
    t = swing.t[swing.t >= gait.shared_knots[1]]  # no force plate: the swing's samples
    for j, joint in enumerate(JOINTS):
        def peak(factor, j=j):
            if quantity == "torque":
                return np.abs(independent_torque(gait, t, factor=factor)[:, j]).max()
            if quantity == "power":
                qd = independent_states(gait, t)[1]
                return np.abs(independent_torque(gait, t, factor=factor)[:, j] * qd[:, j]
                              / factor).max()
            h = 1e-5  # torque rate on the scaled cycle: d/dt' at t' = factor t
            ahead = independent_torque(gait, t + h, factor=factor)[:, j]
            behind = independent_torque(gait, t - h, factor=factor)[:, j]
            near = np.abs(t[:, None] - np.concatenate([p.plan.knots for p in
                                                       gait.joints.values()])).min(axis=1)
            return np.abs(((ahead - behind) / (2 * h * factor))[near > 10 * h]).max()

        limit = limits[joint]
        # Downward from a cycle that surely meets the limit to the first that does not …
        factor = 4.0
        assert peak(factor) <= limit
        while peak(factor / 1.02) <= limit:
            factor /= 1.02
        low, high = factor / 1.02, factor
        for _ in range(36):  # … then bisection
            mid = 0.5 * (low + high)
            low, high = (low, mid) if peak(mid) <= limit else (mid, high)
        tolerance = 1e-6 if quantity != "torque_rate" else 1e-4
        assert found.factors[joint] == pytest.approx(high, rel=tolerance), joint
    binding = max(found.factors, key=found.factors.get)
    assert found.binding_joint == binding and found.factor == found.factors[binding]
    peaks = found.peaks_at(found.factor)[binding]
    assert peaks[quantity] == pytest.approx(limits[binding], rel=1e-6)


def test_kinematic_and_torque_limits_bind_together(gait, swing):
    kinematic = gait_limits(gait, {"hip": {"velocity": 150.0}})
    both = gait_limits(gait, {"hip": {"velocity": 150.0, "torque": 1e6}}, swing)
    assert both.factors["hip"] == pytest.approx(kinematic.factors["hip"], rel=1e-12)
    assert both.binding["hip"] == "velocity"


def test_a_torque_limit_below_the_static_torque_is_refused(gait, loaded):
    _, dyn = loaded
    static = newton_euler(P, dyn.q, 0 * dyn.q, 0 * dyn.q,
                          independent_load(dyn.load, dyn.t / gait.cycle_s, dyn.q))
    knee = float(np.abs(static[:, 1]).max())
    with pytest.raises(SettingError, match="static torque") as info:
        gait_limits(gait, {"knee": {"torque": 0.99 * knee}}, dyn)
    assert "\n" not in str(info.value) and "no cycle" in str(info.value)
    found = gait_limits(gait, {"knee": {"torque": 1.01 * knee}}, dyn)
    assert found.factors["knee"] > 1.0  # just above it: a slow cycle, but one


def test_leg_limits_need_the_model(gait):
    with pytest.raises(SettingError, match="--mass"):
        gait_limits(gait, {"hip": {"torque": 50.0}})
    with pytest.raises(SettingError, match="positive finite"):
        gait_limits(gait, {"hip": {"power": -1.0}}, None)


def test_first_crossings_equal_numpys_polynomial_roots():
    rng = np.random.default_rng(7)
    a = rng.normal(size=400) * 10.0 ** rng.uniform(-3, 3, 400)
    b = rng.normal(size=400) * 10.0 ** rng.uniform(-3, 3, 400)
    a[:20], b[20:40] = 0.0, 0.0
    limit = 2.5
    got = first_crossing(a, b, limit)
    for k in range(len(a)):
        roots = np.concatenate([np.roots([a[k], 0.0, b[k], -s * limit]) if a[k] else
                                np.roots([b[k], -s * limit]) for s in (1, -1)])
        positive = [r.real for r in roots if abs(r.imag) < 1e-9 * abs(r) and r.real > 0]
        assert got[k] == pytest.approx(min(positive), rel=1e-9), (a[k], b[k])


def test_the_stance_load_is_the_strides_mean_wrench_about_the_ankle():
    class Stride:
        def __init__(self, start, end):
            self.start_s, self.end_s = start, end

    time = np.linspace(0.0, 3.0, 3001)
    rng = np.random.default_rng(3)
    q = np.column_stack([0.3 * np.sin(2 * np.pi * time), 0.4 + 0.3 * np.cos(2 * np.pi * time),
                         0.1 * np.sin(4 * np.pi * time)])
    ankle = ankle_position(P, q)
    force = np.column_stack([50 * np.sin(3 * time), 600 + 100 * np.cos(5 * time)])
    point = ankle + rng.normal(scale=0.05, size=(len(time), 2))
    free = 3.0 * np.sin(time)
    load = np.column_stack([force, point, free])
    strides = [Stride(0.2, 1.2), Stride(1.2, 2.3), Stride(2.9, 3.5)]  # the last is outside
    got = stance_load(time, load, ankle, strides, "test")
    arm = point - ankle
    about_ankle = free + arm[:, 0] * force[:, 1] - arm[:, 1] * force[:, 0]
    f = np.linspace(0, 1, 101)
    expected = np.mean([[np.interp(s.start_s + f * (s.end_s - s.start_s), time, c)
                         for c in (force[:, 0], force[:, 1], about_ankle)]
                        for s in strides[:2]], axis=0).T
    assert np.allclose(got.wrench, expected, rtol=0, atol=1e-9)
    assert "2 stride(s)" in got.source
    assert stance_load(time, 0 * load, ankle, strides, "test") is None  # never on a plate


# --- the command ---------------------------------------------------------------------------

@pytest.fixture(scope="module")
def csu_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("leg_gait")
    result = run_cli("gait", "--recording", "csu", "--mass", "67.2", "--max-torque", "hip=80",
                     "knee=70", "--max-power", "ankle=400", "--out", str(out), check=True)
    return result, json.loads((out / "gait.json").read_text(encoding="utf-8")), out


def test_gait_json_torques_equal_an_independent_newton_euler(csu_run):
    result, record, out = csu_run
    dyn = record["dynamics"]
    model = LegModel(**dyn["model"])
    p = parameters(model)
    t = np.asarray(dyn["t_s"])
    q = np.stack([polynomial_pvaj(record["joints"][j]["paper_knots"]["coefficients"],
                                  record["joints"][j]["paper_knots"]["knots_s"], t)
                  for j in JOINTS], axis=2).transpose(1, 0, 2) * RAD
    samples = dyn["load_samples"]
    wrench = PchipInterpolator(samples["fraction"], np.column_stack(
        [samples["fx_N"], samples["fy_N"], samples["moment_about_ankle_Nm"]]), axis=0)(
        t / record["cycle_s"])
    load = np.column_stack([wrench[:, :2], ankle_position(p, q[0]), wrench[:, 2]])
    tau = newton_euler(p, q[0], q[1], q[2], load)
    for j, joint in enumerate(JOINTS):
        got = np.asarray(dyn["joints"][joint]["torque_Nm"])
        assert np.abs(got - tau[:, j]).max() <= 1e-8 * np.abs(tau).max(), joint
        assert np.allclose(dyn["joints"][joint]["power_W"], tau[:, j] * q[1][:, j],
                           rtol=0, atol=1e-8 * np.abs(tau * q[1]).max())
        stance = t < record["shared_knots_s"][1]
        assert dyn["peaks"][joint]["stance"]["torque_Nm"] == pytest.approx(
            np.abs(tau[stance, j]).max(), rel=1e-9)
        assert dyn["peaks"][joint]["swing"]["torque_Nm"] == pytest.approx(
            np.abs(tau[~stance, j]).max(), rel=1e-9)
        assert f"{joint}: peak torque {np.abs(tau[:, j]).max():.1f} N·m" in result.stdout
    # A walking ankle: a plantarflexor (negative) moment peak of 1.2-2 N·m/kg in stance.
    assert -2.0 < tau[:, 2].min() / 67.2 < -1.2
    assert dyn["mass_kg"] == 67.2 and "markers" in dyn["geometry"].lower()
    assert (out / "gait_torques.png").stat().st_size > 10_000


def test_gait_json_limits_name_the_binding_joint_and_its_peaks(csu_run):
    _, record, _ = csu_run
    limits = record["limits"]
    joint = limits["binding_joint"]
    quantity = limits["binding"]
    unit = {"torque": "Nm", "power": "W"}[quantity]
    given = limits["limits"][joint][f"{quantity}_{unit}"]
    assert limits["joints"][joint]["at_shortest"][f"{quantity}_{unit}"] == pytest.approx(
        given, rel=1e-6)
    assert limits["shortest_cycle_s"] == pytest.approx(limits["factor"] * record["cycle_s"])


def test_without_a_force_plate_only_the_swing_is_limited(tmp_path):
    out = tmp_path / "out"
    result = run_cli("gait", "--recording", "winter", "--mass", "56.7", "--height", "1.73",
                     "--out", str(out), check=True)
    dyn = json.loads((out / "gait.json").read_text(encoding="utf-8"))["dynamics"]
    assert dyn["load"] is None and dyn["load_samples"] is None
    assert all(dyn["peaks"][j]["stance"] is None for j in JOINTS)
    assert "swing" in dyn["limits_over"] and "swing only" in result.stdout
    assert "height 1.73 m" in dyn["geometry"]


BAD = {
    "unknown joint": (["--mass", "70", "--max-torque", "elbow=30"], "the gait's joints are"),
    "zero limit": (["--mass", "70", "--max-torque", "hip=0"], "positive finite"),
    "negative limit": (["--mass", "70", "--max-power", "knee=-5"], "positive finite"),
    "not a number": (["--mass", "70", "--max-torque-rate", "knee=fast"], "not a number"),
    "torque without mass": (["--max-torque", "hip=30"], "--mass"),
    "height without mass": (["--height", "1.7"], "only with --mass"),
    "negative mass": (["--mass", "-70"], "--mass must be a positive"),
    "leg without all joints": (["--mass", "70", "--joints", "hip=656-1"], "leaves out knee"),
    "simulate without mass": (["--simulate", "pd"], "--mass"),
    "dt without simulate": (["--mass", "70", "--dt", "0.001"], "only with --simulate"),
    "bad segment table": (["--mass", "70", "--segments", "NOFILE.csv"], "no such file"),
    "below the static torque": (["--mass", "67.2", "--max-torque", "ankle=20"], "static torque"),
}


@pytest.mark.parametrize("case", BAD)
def test_bad_leg_input_is_refused_in_one_line_and_writes_nothing(case, tmp_path):
    extra, message = BAD[case]
    out = tmp_path / "out"
    result = run_cli("gait", "--recording", "csu", *extra, "--out", str(out))
    assert result.returncode == 2, result.stderr
    lines = [line for line in result.stderr.strip().splitlines()
             if not line.startswith("csu:")]  # the reading's progress line
    assert len(lines) == 1 and lines[0].startswith("error: "), result.stderr
    assert message in lines[0], lines[0]
    assert not out.exists()


def test_gait_with_mass_reads_the_recording_once(tmp_path, monkeypatch):
    # The strides and the leg's inputs (force plate, segment lengths) come from one read.
    import pspb_codegen.recordings as recordings
    from pspb_codegen.cli import main

    real, calls = recordings.read, []

    def read(*args, **kwargs):
        calls.append(args)
        return real(*args, **kwargs)

    monkeypatch.setattr(recordings, "read", read)
    # read_recording's own binding too, so that reading through it would count.
    monkeypatch.setattr("pspb_codegen.recordings.joint_strides.read", read)
    assert main(["gait", "--recording", "csu", "--mass", "67.2",
                 "--out", str(tmp_path / "g")]) == 0
    assert len(calls) == 1, calls
    record = json.loads((tmp_path / "g" / "gait.json").read_text(encoding="utf-8"))
    assert record["dynamics"]["load"] is not None  # the stance load came from that read
