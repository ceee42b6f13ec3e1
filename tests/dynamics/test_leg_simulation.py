"""The leg simulated along a gait plan: RK4 of hip, knee and ankle under joint control.

Independent routes (tests/independent_leg_gait.py and here): the closed-form error of a
critically damped loop, a numpy Newton–Euler of the three segments for the torques, numpy's
polynomials for the plans, Gauss–Legendre quadrature for the work, RK4's stability bound of
a real double eigenvalue (2.7853/|λ|).
"""

from __future__ import annotations

import json
import math
from itertools import pairwise
from types import SimpleNamespace

import numpy as np
import pytest
from conftest import run_cli
from independent_leg_gait import ankle_position, newton_euler, parameters, polynomial_pvaj

import pspb_codegen.kernels as kernels
from pspb_codegen.common import SettingError
from pspb_codegen.design import JointCurve, plan_gait, resolve_tables
from pspb_codegen.dynamics import LegController, LegModel, simulate_leg
from pspb_codegen.dynamics.leg_simulation import leg_stable_step
from pspb_codegen.gait import builtin_stride

JOINTS = ("hip", "knee", "ankle")
RAD = math.pi / 180.0
MODEL = LegModel(7.0, 3.255, 1.015, 0.42875, 0.4305, 0.18565, 0.18641, 0.0665, -0.02,
                 0.1338, 0.0549, 0.0045)
P = parameters(MODEL)
OMEGA = 20.0  # the controllers' default bandwidth


@pytest.fixture(scope="module")
def plans():
    stride = builtin_stride("winter")
    hip = np.asarray(stride.angle)
    phase = np.linspace(0, 2 * np.pi, len(hip))
    knee = 35.0 + 30.0 * np.sin(phase - 2.0) ** 3 + 0.3 * np.roll(hip, 20)
    ankle = 5.0 + 10.0 * np.sin(2 * phase + 0.5)
    tables = {"hip": "656-1", "knee": "545-2", "ankle": "434-1"}
    choices = dict(zip(tables, resolve_tables(list(tables.values())), strict=True))
    gait = plan_gait({"hip": JointCurve(hip), "knee": JointCurve(knee),
                      "ankle": JointCurve(ankle)}, stride.duration, stride.toe_off, choices,
                     source="test curves")
    return [gait.joints[j].plan for j in JOINTS]


def plan_states(plans, t):
    """(4, n, 3): P, V, A, J (rad) from the plans' coefficients, by numpy."""
    return np.stack([polynomial_pvaj(p.coefficients, p.knots, t) for p in plans],
                    axis=2).transpose(1, 0, 2) * RAD


def wrench(t):
    """A made-up foot load over the first 0.6 s: force and moment about the ankle."""
    on = (t < 0.6).astype(float)
    s = np.clip(t / 0.6, 0, 1)
    return np.column_stack([on * -80 * np.sin(2 * np.pi * s), on * 650 * np.sin(np.pi * s),
                            on * 30 * np.sin(np.pi * s) * (s - 0.3)])


def test_computed_torque_errors_decay_as_the_closed_form_and_converge_at_rk4s_order(plans):
    error0 = np.array([2.0, 1.0, -1.0])
    deviation = []
    for dt in (2e-3, 1e-3):
        sim = simulate_leg(plans, MODEL, dt=dt, initial_error_deg=error0)
        # e'' + 2ω e' + ω² e = 0, e(0) = e0, e'(0) = 0.
        t = sim.t - sim.t[0]
        exact = (error0 * RAD)[None, :] * ((1 + OMEGA * t) * np.exp(-OMEGA * t))[:, None]
        deviation.append(np.abs(sim.tracking_error - exact).max())
    assert deviation[1] < 1e-8
    assert 10 < deviation[0] / deviation[1] < 40  # RK4: 16 per halving


def test_with_the_true_model_the_torques_are_the_newton_euler_torques(plans):
    sim = simulate_leg(plans, MODEL, dt=1e-3, load=wrench)
    assert np.abs(np.degrees(sim.tracking_error)).max() < 1e-7
    q, qd, qdd, _ = plan_states(plans, sim.t[:-1])
    load = wrench(sim.t[:-1])
    expected = newton_euler(P, q, qd, qdd, np.column_stack(
        [load[:, :2], ankle_position(P, q), load[:, 2]]))
    # The step ends: on a knot a step's first stage sees the segment on its right.
    assert np.abs(sim.torque[:-1] - expected).max() <= 1e-6 * np.abs(expected).max()


def test_the_work_per_joint_is_the_integral_of_torque_times_rate(plans):
    knots = np.unique(np.concatenate([p.knots for p in plans]))
    # Gauss–Legendre on small pieces of every segment: the positive and negative parts
    # have kinks where the power changes sign.
    edges = np.unique(np.concatenate([np.linspace(a, b, 401) for a, b in pairwise(knots)]))
    nodes, weights = np.polynomial.legendre.leggauss(6)
    lo, hi = edges[:-1, None], edges[1:, None]
    t = (0.5 * (hi - lo) * nodes + 0.5 * (hi + lo)).ravel()
    w = (0.5 * (hi - lo) * weights).ravel()
    q, qd, qdd, _ = plan_states(plans, t)
    power = newton_euler(P, q, qd, qdd) * qd
    errors = []
    for dt in (1e-3, 5e-4):
        work = simulate_leg(plans, MODEL, dt=dt).work()
        for j, joint in enumerate(JOINTS):
            scale = w @ np.abs(power[:, j])
            for key, part in (("net_J", power[:, j]), ("positive_J", np.maximum(power[:, j], 0)),
                              ("negative_J", np.minimum(power[:, j], 0))):
                assert abs(work[joint][key] - w @ part) <= 1e-4 * scale, (joint, key)
        errors.append([abs(work[j]["net_J"] - w @ power[:, i]) for i, j in enumerate(JOINTS)])
    # The trapezoid's error falls as dt² (4 per halving).
    assert all(2.5 < a / b < 6 for a, b in zip(*errors, strict=True))


def test_pd_errors_shrink_as_the_gains_grow(plans):
    soft = simulate_leg(plans, MODEL, controller=LegController(mode="pd"), dt=1e-3)
    kp, kd = LegController(mode="pd").gains(MODEL)
    stiff = simulate_leg(plans, MODEL, controller=LegController(
        mode="pd", kp=tuple(16 * kp), kd=tuple(4 * kd)), dt=5e-4)
    for joint in JOINTS:
        a, b = soft.summary()[joint], stiff.summary()[joint]
        assert b["tracking_rmse_deg"] < 0.5 * a["tracking_rmse_deg"], joint
    # PD's default gains: each joint's own inertia at the hanging posture × ω², × 2ω.
    q0 = np.zeros((1, 3))
    inertia = [newton_euler({**P, "g": 0.0}, q0, q0, np.eye(3)[[j]])[0, j] for j in range(3)]
    assert np.allclose(kp, np.array(inertia) * OMEGA**2, rtol=1e-9)
    assert np.allclose(kd, np.array(inertia) * 2 * OMEGA, rtol=1e-9)


def test_every_stage_calls_the_kernel_module_of_this_run(plans, monkeypatch):
    real = kernels.load_leg()
    calls = []

    def counting(*args):
        calls.append(1)
        return real.leg_forward_dynamics(*args)

    fake = SimpleNamespace(leg_forward_dynamics=counting,
                           leg_inverse_dynamics=real.leg_inverse_dynamics)
    monkeypatch.setattr(kernels, "load_leg", lambda directory=None: fake)
    sim = simulate_leg(plans, MODEL, dt=2e-3)
    knots = np.unique(np.concatenate([p.knots for p in plans]))
    # Four stages a step, the final state's, and each knot's end seen from its left.
    assert len(calls) == 4 * (len(sim.t) - 1) + 1 + len(knots) - 2


def test_the_step_bound_of_computed_torque_is_rk4s_for_a_double_real_eigenvalue(plans):
    bound = leg_stable_step(MODEL, LegController(), np.zeros((1, 3)))
    assert bound == pytest.approx(2.785293563405 / OMEGA, rel=1e-6)


BAD = {
    "step beyond the stability bound": (dict(controller=LegController(
        kp=(1e8,) * 3, kd=(2e4,) * 3), dt=1e-3), "stability bound"),
    "step longer than a segment": (dict(dt=0.5), "shortest segment"),
    "two gains": (dict(controller_kp=(1.0, 2.0)), "one gain per joint"),
    "negative gain": (dict(controller_kp=(1.0, -2.0, 3.0)), "positive"),
    "unknown mode": (dict(controller_mode="motion"), "modes are"),
    "initial error of two joints": (dict(initial_error_deg=(1.0, 2.0)), "per joint"),
}


@pytest.mark.parametrize("case", BAD)
def test_bad_settings_are_refused_in_one_line(plans, case):
    settings, message = BAD[case]
    with pytest.raises(SettingError, match=message) as info:
        kwargs = {k: v for k, v in settings.items() if not k.startswith("controller_")}
        extra = {k[len("controller_"):]: v for k, v in settings.items()
                 if k.startswith("controller_")}
        if extra:
            kwargs["controller"] = LegController(**extra)
        simulate_leg(plans, MODEL, **kwargs)
    assert "\n" not in str(info.value)


def test_the_trajectories_must_share_the_cycle(plans):
    short = SimpleNamespace(knots=plans[2].knots * 0.9, evaluate=plans[2].evaluate)
    with pytest.raises(SettingError, match="share the cycle"):
        simulate_leg([plans[0], plans[1], short], MODEL)


def test_gait_simulate_writes_the_run_into_gait_json(tmp_path):
    out = tmp_path / "out"
    result = run_cli("gait", "--recording", "csu", "--mass", "67.2", "--simulate",
                     "computed-torque", "--initial-error", "1", "--out", str(out), check=True)
    record = json.loads((out / "gait.json").read_text(encoding="utf-8"))
    sim = record["simulation"]
    assert sim["parameters"]["controller"]["mode"] == "computed-torque"
    t = np.asarray(sim["t_s"])
    for joint in JOINTS:
        got = np.asarray(sim["joints"][joint]["angle_deg"]) \
            - np.asarray(sim["joints"][joint]["desired_deg"])
        exact = 1.0 * (1 + OMEGA * t) * np.exp(-OMEGA * t)
        assert np.abs(got - exact).max() < 1e-6, joint
        # Once the error has died out, the torque is the plan's own (gait.json's dynamics).
        dyn = record["dynamics"]
        late = t > 0.6
        expected = np.interp(t[late], dyn["t_s"], dyn["joints"][joint]["torque_Nm"])
        torque = np.asarray(sim["joints"][joint]["torque_Nm"])[late]
        assert np.abs(torque - expected).max() <= 2e-3 * np.abs(expected).max(), joint
        assert f"{joint} (computed-torque): tracking RMSE" in result.stdout
    assert (out / "gait_simulation.png").stat().st_size > 10_000
