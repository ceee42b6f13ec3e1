"""What `simulate` writes, against an independent integration of docs/dynamics.md.

Three CLI runs (``simulate ... --out DIR``, read back from simulation.json)
cover the three modes, damping, model mismatch, initial error, a coarse dt
whose steps do not line up with the 101-sample grid (so the grid really is
interpolated), and the CSU stride with its own timing.  The trunk pitch is
not a CLI option: it is exercised through the documented Python entry
``pspb_codegen.dynamics.hip.simulate`` with the model and controller objects it
takes, on coefficients from the independent dense solve.  Expected values
come from ``independent_dynamics.py`` (SciPy DOP853 at rtol 1e-12, gains and
parameters as literals from docs/dynamics.md).
"""

from __future__ import annotations

import json
import math

import independent as ind
import independent_dynamics as dyn
import numpy as np
import pytest
from conftest import run_cli
from scipy.special import ellipj, ellipk

import pspb_codegen
from pspb_codegen.dynamics.hip import Controller, HipModel, simulate

RAD = math.pi / 180
#: name -> (CLI arguments, table, stride, timing, the same case for the independent route)
CLI_CASES = {
    "pd-coarse": (["--table", "545-1", "--mode", "pd", "--damping", "0.5", "--initial-error",
                   "2", "--dt", "7e-4"], "545-1", "winter", "paper",
                  dyn.Case(mode="pd", damping=0.5, angle_error_deg=2.0, dt=7e-4)),
    "ct-mismatch": (["--table", "656-1", "--mismatch", "0.2", "--damping", "0.3",
                     "--initial-error", "-1.5"], "656-1", "winter", "paper",
                    dyn.Case(damping=0.3, mismatch=0.2, angle_error_deg=-1.5)),
    "motion-csu": (["--table", "434-1", "--mode", "motion", "--damping", "0.7", "--reference",
                    "csu", "--timing", "data"], "434-1", "csu", "data",
                   dyn.Case(mode="motion", damping=0.7)),
}


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """Each CLI case run once: (simulation.json, trajectory, reference, expected)."""
    out = {}
    for key, (args, name, stride, timing, case) in CLI_CASES.items():
        folder = tmp_path_factory.mktemp(key)
        run_cli("simulate", *args, "--out", str(folder), check=True)
        data = json.loads((folder / "simulation.json").read_text())
        trajectory, reference, _ = ind.plan(name, stride, timing)
        out[key] = (data, trajectory, reference, dyn.expected(trajectory, case))
    return out


@pytest.mark.parametrize("key", CLI_CASES)
def test_simulation_summary_matches_an_independent_integration(key, runs):
    data, trajectory, _, expected = runs[key]
    dyn.check_summary(data["summary"], expected.summary, trajectory, CLI_CASES[key][4])


@pytest.mark.parametrize("key", CLI_CASES)
def test_simulation_grid_matches_an_independent_integration(key, runs):
    data, _, _, expected = runs[key]
    grid = data["grid"]
    np.testing.assert_allclose(grid["t"], expected.grid_t, rtol=0, atol=1e-15)
    np.testing.assert_allclose(grid["desired_angle"], expected.grid_desired, rtol=0, atol=1e-11)
    # RK4 and its Hermite interpolation: 1e-10 rad at dt = 7e-4, rounding at 1e-4
    np.testing.assert_allclose(grid["actual_angle"], expected.grid_angle, rtol=0, atol=1e-7)
    np.testing.assert_allclose(grid["torque"], expected.grid_torque, rtol=0, atol=1e-5)


@pytest.mark.parametrize("key", CLI_CASES)
def test_simulation_against_reference_matches(key, runs):
    data, _, reference, expected = runs[key]
    want = dyn.against_reference(expected, reference)
    for q, metrics in want.items():
        for metric, value in metrics.items():
            assert data["against_reference"][q][metric] == pytest.approx(value, rel=1e-7), (
                q, metric)


def test_simulation_parameters_are_the_documented_defaults(runs):
    """Gains and model as written in docs/dynamics.md (literals, not read from the product)."""
    pd = runs["pd-coarse"][0]["parameters"]
    model = pd["model"]
    assert (model["thigh_mass"], model["thigh_length"], model["thigh_com"]) == (
        15.961, 0.5287, 0.3183)
    assert model["inertia_about_hip_kg_m2"] == pytest.approx(2.083, abs=5e-4)
    assert pd["controller"]["kp"] == pytest.approx(400 * dyn.INERTIA, rel=1e-12)
    assert pd["controller"]["kd"] == pytest.approx(40 * dyn.INERTIA, rel=1e-12)
    assert model["damping"] == 0.5 and pd["initial_error"]["angle_deg"] == 2.0
    ct = runs["ct-mismatch"][0]["parameters"]
    assert (ct["controller"]["kp"], ct["controller"]["kd"]) == (400.0, 40.0)
    assert ct["controller"]["believed_model"]["thigh_mass"] == pytest.approx(15.961 * 1.2)
    assert ct["integrator"]["dt_max_s"] == 1e-4 and ct["integrator"]["steps"] == 10_000
    csu = runs["motion-csu"][0]["parameters"]
    time, _, toe_off = ind.stride("csu")
    np.testing.assert_allclose(csu["knots_s"], ind.gait_knots(time[-1], toe_off), rtol=1e-12)


# ---- trunk pitch, through the Python entry --------------------------------------------

API_CASES = {
    "pd-pitch": ("545-2", dyn.Case(mode="pd", damping=0.4, pitch_deg=8.0, angle_error_deg=1.0,
                                   velocity_error_deg=-5.0)),
    "ct-pitch": ("656-c", dyn.Case(damping=0.2, pitch_deg=-6.0, mismatch=0.15,
                                   angle_error_deg=2.0)),
    "motion-pitch": ("545-1", dyn.Case(mode="motion", damping=0.7, pitch_deg=5.0)),
}


def run_api(name: str, case: dyn.Case, trajectory: ind.Piecewise):
    kernel = pspb_codegen.load(name)
    model = HipModel(damping=case.damping, trunk_pitch_deg=case.pitch_deg)
    # Only computed torque has a believed model; the others refuse one.
    believed = model.scaled(1 + case.mismatch) if case.mode == "computed-torque" else None
    controller = Controller(mode=case.mode, kp=case.kp, kd=case.kd, believed=believed)
    return simulate(kernel, trajectory.padded(kernel.MAX_DEGREE + 1), trajectory.knots,
                    model=model, controller=controller, dt=case.dt,
                    initial_error_deg=(case.angle_error_deg, case.velocity_error_deg))


@pytest.mark.parametrize("key", API_CASES)
def test_trunk_pitch_and_damping_match_an_independent_integration(key):
    name, case = API_CASES[key]
    trajectory = ind.plan(name)[0]
    sim = run_api(name, case, trajectory)
    expected = dyn.expected(trajectory, case)
    dyn.check_summary(sim.summary(), expected.summary, trajectory, case)
    if case.mode != "motion":
        assert abs(sim.angle[-1] - expected.end_state[0]) <= 1e-9
        assert abs(sim.velocity[-1] - expected.end_state[1]) <= 1e-7


# ---- RK4 order, a second route: the free pendulum's exact solution --------------------

def pendulum_angle(amplitude: float, t: float) -> float:
    """Undamped free pendulum released at rest: sin(θ/2) = k sn(K − ω₀t | k²)."""
    k = math.sin(amplitude / 2)
    omega = math.sqrt(dyn.MGC / dyn.INERTIA)
    sn = ellipj(ellipk(k * k) - omega * t, k * k)[0]
    return 2 * math.asin(k * sn)


def test_rk4_is_fourth_order_on_the_exact_free_pendulum():
    """No SciPy integrator: Jacobi's closed form of a 60° swing, released at rest."""
    trajectory = ind.plan("656-1")[0]
    knots = trajectory.knots
    amplitude = 60 * RAD
    start = (amplitude / RAD - trajectory(knots[0])[0], -trajectory(knots[0], 1)[0])
    exact = pendulum_angle(amplitude, knots[-1] - knots[0])
    errors = []
    for dt in (8e-3, 4e-3, 2e-3, 1e-4):
        case = dyn.Case(mode="pd", kp=0.0, kd=0.0, angle_error_deg=start[0],
                        velocity_error_deg=start[1], dt=dt)
        sim = run_api("656-1", case, trajectory)
        assert np.abs(sim.torque).max() == 0.0
        errors.append(abs(sim.angle[-1] - exact))
    ratios = [errors[0] / errors[1], errors[1] / errors[2]]
    assert all(14 < r < 18 for r in ratios), (errors, ratios)
    assert errors[-1] < 1e-11  # the default step is at rounding level
