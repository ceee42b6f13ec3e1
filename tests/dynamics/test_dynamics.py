"""Hip dynamics: RK4 against SciPy, convergence order, energy, inverse dynamics."""

from __future__ import annotations

import json
import math
import subprocess
import sys
import textwrap

import numpy as np
import pytest
from conftest import run_cli
from reference import reference_solution

import pspb_codegen
from pspb_codegen.design.planning import PlanSettings, load_reference, plan_builtin
from pspb_codegen.dynamics.hip import Controller, HipModel, inverse_dynamics, simulate, step_times

RAD = math.pi / 180


@pytest.fixture(scope="module")
def plans(kernels):
    reference = load_reference(PlanSettings())
    return {name: plan_builtin(reference, name) for name in ("545-1", "656-1")}


@pytest.mark.parametrize(("name", "controller", "error"), [
    ("545-1", Controller(mode="pd"), 2.0),
    ("656-1", Controller(mode="computed-torque", believed=HipModel().scaled(1.2)), -3.0),
])
def test_rk4_matches_solve_ivp_dop853(plans, name, controller, error):
    plan = plans[name]
    model = HipModel(damping=0.3)
    sim = simulate(plan.kernel, plan.coefficients, plan.knots, model=model,
                   controller=controller, initial_error_deg=(error, 0.0))
    expected = reference_solution(plan, model, controller, sim.angle[0], sim.velocity[0])
    assert abs(sim.angle[-1] - expected[0]) <= 1e-8
    assert abs(sim.velocity[-1] - expected[1]) <= 1e-6
    assert abs(sim.tracking_error[0] - error * RAD) < 1e-15


def test_rk4_converges_with_order_four(plans):
    plan = plans["545-1"]
    controller, model = Controller(mode="pd"), HipModel(damping=0.3)
    sim = simulate(plan.kernel, plan.coefficients, plan.knots, model=model,
                   controller=controller, initial_error_deg=(2.0, 0.0))
    exact = reference_solution(plan, model, controller, sim.angle[0], sim.velocity[0])[0]
    errors = [abs(simulate(plan.kernel, plan.coefficients, plan.knots, model=model,
                           controller=controller, dt=dt,
                           initial_error_deg=(2.0, 0.0)).angle[-1] - exact)
              for dt in (8e-3, 4e-3, 2e-3)]
    ratios = [errors[0] / errors[1], errors[1] / errors[2]]
    assert all(12 < r < 20 for r in ratios), (errors, ratios)


def test_unforced_undamped_pendulum_conserves_energy(plans):
    plan = plans["656-1"]
    model = HipModel()
    sim = simulate(plan.kernel, plan.coefficients, plan.knots, model=model,
                   controller=Controller(mode="pd", kp=0.0, kd=0.0),
                   initial_error_deg=(25.0, 0.0))
    assert np.abs(sim.torque).max() == 0.0
    energy = (0.5 * model.inertia * sim.velocity**2
              + model.gravity_moment * (1 - np.cos(sim.angle)))
    assert np.abs(energy / energy[0] - 1).max() <= 1e-9
    assert np.ptp(sim.angle) > 0.5  # it really swung


def test_motion_mode_torque_is_the_analytic_inverse_dynamics(plans):
    plan = plans["545-1"]
    model = HipModel(damping=0.7, trunk_pitch_deg=5.0)
    sim = simulate(plan.kernel, plan.coefficients, plan.knots, model=model,
                   controller=Controller(mode="motion"))
    t = sim.t
    desired = plan.kernel.evaluate(plan.coefficients, plan.knots, t) * RAD
    inertia = 15.961 * ((0.323 * 0.5287) ** 2 + 0.3183**2)
    expected = (inertia * desired[:, 2] + 15.961 * 9.81 * 0.3183 * np.sin(desired[:, 0] + 5 * RAD)
                + 0.7 * desired[:, 1])
    np.testing.assert_allclose(sim.torque, expected, rtol=1e-12, atol=1e-12)
    np.testing.assert_array_equal(sim.angle, desired[:, 0])
    rate = inverse_dynamics(desired, model)[1]
    step = 1e-7
    ahead = plan.kernel.evaluate(plan.coefficients, plan.knots, t[1:-1] + step) * RAD
    behind = plan.kernel.evaluate(plan.coefficients, plan.knots, t[1:-1] - step) * RAD
    numeric = (inverse_dynamics(ahead, model)[0] - inverse_dynamics(behind, model)[0]) / (2 * step)
    smooth = np.abs(numeric - rate[1:-1]) < 1e-3 * np.abs(rate).max()
    assert smooth.mean() > 0.99  # only samples next to knots (jumps in A) may differ


def test_peak_torque_includes_both_sides_of_each_knot(plans):
    plan = plans["545-1"]  # its desired acceleration, hence the torque, jumps at knots
    peaks = [simulate(plan.kernel, plan.coefficients, plan.knots, dt=dt,
                      controller=Controller(mode="motion")).summary()["peak_torque_Nm"]
             for dt in (2e-3, 1e-4)]
    assert peaks[0] == pytest.approx(peaks[1], rel=1e-6)
    sim = simulate(plan.kernel, plan.coefficients, plan.knots,
                   controller=Controller(mode="motion"))
    assert len(sim.knot_left_torque) == 5
    assert np.abs(sim.knot_left_torque - sim.torque[np.isin(sim.t, plan.knots[1:-1])]).max() > 1


def test_computed_torque_with_the_exact_model_tracks_to_rounding(plans):
    for plan in plans.values():
        sim = simulate(plan.kernel, plan.coefficients, plan.knots,
                       model=HipModel(damping=0.4), controller=Controller())
        assert np.abs(sim.tracking_error).max() < 1e-12
        assert sim.summary()["tracking_rmse_deg"] < 1e-10


def test_model_mismatch_and_initial_error_show_up_as_tracking_error(plans):
    plan = plans["656-1"]
    mismatched = simulate(plan.kernel, plan.coefficients, plan.knots,
                          controller=Controller(believed=HipModel().scaled(1.3)))
    assert mismatched.summary()["tracking_rmse_deg"] > 1e-3
    started_off = simulate(plan.kernel, plan.coefficients, plan.knots,
                           initial_error_deg=(2.0, 0.0))
    error = np.abs(started_off.tracking_error) / RAD
    assert error[0] == pytest.approx(2.0) and error[-1] < 1e-3  # decays at 20 rad/s


@pytest.mark.parametrize(("kwargs", "message"), [
    ({"dt": 0.0}, "--dt must be a positive number of seconds"),
    ({"dt": -1e-3}, "--dt must be a positive number of seconds"),
    ({"dt": 0.1}, "larger than the shortest segment"),
])
def test_bad_simulation_inputs(plans, kwargs, message):
    plan = plans["656-1"]
    with pytest.raises(ValueError, match=message):
        simulate(plan.kernel, plan.coefficients, plan.knots, **kwargs)
    with pytest.raises(ValueError, match="--kp must be finite and not negative, got -1"):
        Controller(mode="pd", kp=-1.0)
    with pytest.raises(ValueError, match="mode must be one of"):
        Controller(mode="bang-bang")


def test_steps_end_on_every_knot():
    knots = np.array([0.0, 0.1234, 0.5, 0.61])
    t, mids = step_times(knots, 1e-3)
    assert set(knots) <= set(t)
    assert np.diff(t).max() <= 1e-3 + 1e-15 and len(mids) == len(t) - 1


def test_simulate_cli_writes_json_and_png(tmp_path):
    out = tmp_path / "sim"
    result = run_cli("simulate", "--table", "545-1", "--mode", "pd", "--initial-error", "1",
                     "--out", str(out))
    assert result.returncode == 0, result.stderr
    data = json.loads((out / "simulation.json").read_text())
    assert set(data["grid"]) == {"t", "desired_angle", "actual_angle", "torque"}
    assert all(len(v) == 101 for v in data["grid"].values())
    assert set(data["summary"]) == {"tracking_rmse_deg", "peak_torque_Nm", "rms_torque_Nm",
                                    "peak_torque_rate_Nm_per_s", "positive_work_J"}
    params = data["parameters"]
    assert params["model"]["thigh_mass"] == 15.961 and params["controller"]["mode"] == "pd"
    assert params["integrator"]["dt_max_s"] == 1e-4
    assert (out / "simulation.png").read_bytes()[:4] == b"\x89PNG"
    # Each refusal, its exact line and "nothing written": tests/commands/test_inputs.py.
    unknown = run_cli("simulate", "--table", "nope", "--out", str(tmp_path / "bad"))
    assert unknown.returncode == 2 and "unknown table(s) nope; known: 434-1" in unknown.stderr
    assert not (tmp_path / "bad").exists()


def test_simulation_uses_the_rebuilt_kernel(tmp_path):
    """The cached RK4 never calls a kernel itself, so a rebuild cannot leave it stale."""
    table = ('[[table]]\nname = "lift"\n[[table.segment]]\ndegree = 3\nstart = ["P", "V"]\n'
             'end = ["P", "{}"]\n')
    toml = tmp_path / "lift.toml"
    out = tmp_path / "kernels"
    probe = textwrap.dedent(f"""
        import numpy as np, pspb_codegen
        from pspb_codegen.dynamics.hip import simulate, Controller
        k = pspb_codegen.load("lift", {str(out)!r})
        knots = np.array([0.0, 0.5])
        states = np.array([[0.0, 0.0, 0.0], [20.0, 0.0, 0.0]])
        sim = simulate(k, k.coefficients(knots, states, np.empty(0)), knots,
                       controller=Controller(mode="motion"))
        print(round(float(sim.torque[len(sim.t) // 4]), 9))
    """)

    def torque() -> str:
        return subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True,
                              check=True, cwd=tmp_path).stdout.strip()

    toml.write_text(table.format("V"))
    run_cli("build", str(toml), "--out", str(out), check=True)
    first = torque()
    assert torque() == first
    toml.write_text(table.format("A"))  # end A = 0 instead of end V = 0: another cubic
    run_cli("build", str(toml), "--out", str(out), check=True)
    assert torque() != first


def test_dynamics_parameters_are_the_papers_table_vii():
    model = HipModel()
    assert (model.thigh_mass, model.thigh_length, model.thigh_com) == (15.961, 0.5287, 0.3183)
    assert (model.trunk_mass, model.trunk_length, model.trunk_com) == (17.761, 0.7050, 0.2965)
    assert model.inertia == pytest.approx(15.961 * ((0.323 * 0.5287) ** 2 + 0.3183**2))
    assert pspb_codegen.table("656-1").name == "656-1"
