"""Bad settings and inputs are refused before any work, in one line (issue 14).

Every refusal is checked through the real command line: exit status 2, the
exact one-line message, no traceback, no warning, nothing written.  The RK4
stability bound is checked against an independent route (the spectral radius
of the RK4 step matrix of a finite-difference Jacobian) and against the
simulator itself, stepping just inside and just outside it.
"""

from __future__ import annotations

import json
import math
import warnings

import numpy as np
import pytest
from conftest import run_cli

import pspb_codegen.dynamics.hip as dynamics
from pspb_codegen.common.errors import SettingError
from pspb_codegen.design.planning import PlanSettings, load_reference, plan_builtin
from pspb_codegen.dynamics.hip import Controller, HipModel, simulate
from pspb_codegen.dynamics.stability import rk4_step_bound, stable_step


def refused(args, message, tmp_path, command="simulate"):
    """Run a command that must be refused; check the one line and that nothing was written."""
    out = tmp_path / "out"
    table = ["--table", "656-1"] if command == "simulate" else ["--tables", "656-1"]
    result = run_cli(command, *table, *args, "--out", str(out))
    assert result.returncode == 2, result.stderr
    assert result.stderr == f"error: {message}\n", result.stderr
    assert result.stdout == ""
    assert not out.exists(), "nothing may be written"


SIMULATE_REFUSALS = [
    (["--kp", "nan"], "--kp must be a positive number, got nan"),
    (["--kd", "inf"], "--kd must be a positive number, got inf"),
    (["--kp", "0"], "--kp must be a positive number, got 0"),
    (["--kd", "-2"], "--kd must be a positive number, got -2"),
    (["--damping", "nan"], "hip model: damping must be finite, got nan"),
    (["--damping", "-1"], "--damping must not be negative, got -1"),
    (["--mismatch", "-1"], "--mismatch must be a fraction above -1, got -1"),
    (["--initial-error", "inf"], "--initial-error must be within ±180°, got inf° "
     "(velocity 0 deg/s)"),
    (["--dt", "0"], "--dt must be a positive number of seconds, got 0"),
    (["--dt", "nan"], "--dt must be a positive number of seconds, got nan"),
    (["--dt", "0.2"], "--dt 0.2 s is larger than the shortest segment (0.08 s): choose --dt "
     "from 1e-06 s to 0.08 s"),
    (["--dt", "1e-7"], "--dt 1e-07 s would take 10,000,000 RK4 steps over the 1 s cycle (at "
     "most 1,000,000): choose --dt from 1e-06 s to 0.08 s"),
    (["--mode", "pd", "--dt", "0.05", "--kp", "1e6"], "--dt 0.05 s gives RK4 steps of up to "
     "0.048 s, beyond the stability bound of --mode pd with --kp 1e+06 --kd 83.3, 0.00416 s: "
     "the largest stable --dt is 0.00416 s"),
    (["--mode", "pd", "--kp", "1e12"], "--dt 0.0001 s gives RK4 steps of up to 0.0001 s, "
     "beyond the stability bound of --mode pd with --kp 1e+12 --kd 83.3, 4.08e-06 s: the "
     "largest stable --dt is 4.08e-06 s"),
    (["--kp", "1e14"], "--mode computed-torque with --kp 1e+14 --kd 40 needs RK4 steps of at "
     "most 2.83e-07 s to be stable, more than 1,000,000 steps over the 1 s cycle: lower "
     "--kp/--kd"),
    (["--mode", "motion", "--kp", "5"], "--kp is not used by --mode motion (the motion is "
     "prescribed: no feedback, no believed model); leave it out"),
    (["--mode", "motion", "--initial-error", "0"], "--initial-error is not used by --mode "
     "motion (the motion is prescribed: no feedback, no believed model); leave it out"),
    (["--mode", "pd", "--mismatch", "0.1"], "--mismatch is not used by --mode pd (PD control "
     "uses no model of the thigh); leave it out"),
    (["--units", "rad"], "--units is for a CSV reference; the built-in stride 'winter' does "
     "not take it"),
    (["--kernels", "k"], "--kernels names the folder of the kernels of --file tables; give "
     "their TOML with --file"),
]


@pytest.mark.parametrize(("args", "message"), SIMULATE_REFUSALS,
                         ids=[" ".join(a) for a, _ in SIMULATE_REFUSALS])
def test_simulate_refuses_bad_settings_in_one_line(args, message, tmp_path):
    refused(args, message, tmp_path)


def test_report_refuses_bad_stride_settings_in_one_line(tmp_path):
    refused(["--cycle-duration", "0.2", "--reference", "x.csv"],
            "--cycle-duration must be 0.4–6 s (one walking stride), got 0.2", tmp_path, "report")


def test_the_library_refuses_what_the_command_line_refuses(kernels):
    with pytest.raises(SettingError, match="--kp is not used by --mode motion"):
        Controller(mode="motion", kp=5.0)
    with pytest.raises(SettingError, match="--mismatch is not used by --mode pd"):
        Controller(mode="pd", believed=HipModel())
    with pytest.raises(SettingError, match="--kd must be finite and not negative, got nan"):
        Controller(kd=math.nan)
    with pytest.raises(SettingError, match="hip model: thigh_mass must be finite"):
        HipModel(thigh_mass=math.inf)
    plan = plan_builtin(load_reference(PlanSettings()), "656-1")
    with pytest.raises(SettingError, match=r"the largest stable --dt is 0\.00416 s"):
        simulate(plan.kernel, plan.coefficients, plan.knots, dt=0.05,
                 controller=Controller(mode="pd", kp=1e6))
    with pytest.raises(SettingError, match="--initial-error is not used by --mode motion"):
        simulate(plan.kernel, plan.coefficients, plan.knots, initial_error_deg=(1.0, 0.0),
                 controller=Controller(mode="motion"))


# ---- the stability bound, by routes that share no code with the product --------------

def test_rk4_bound_on_the_axes():
    assert rk4_step_bound(-1.0 + 0j) == pytest.approx(2.785293563405, rel=1e-10)
    assert rk4_step_bound(-4.0 + 0j) == pytest.approx(2.785293563405 / 4, rel=1e-10)
    assert rk4_step_bound(1e-9 + 3j) == math.inf  # a growing mode: no numerical bound
    assert rk4_step_bound(-1e-6 + 1j) == pytest.approx(2 * math.sqrt(2), rel=1e-5)


def rk4_spectral_radius(jacobian: np.ndarray, h: float) -> float:
    step, term = np.eye(2), np.eye(2)
    for j in range(1, 5):
        term = term @ (h * jacobian) / j
        step = step + term
    return float(np.abs(np.linalg.eigvals(step)).max())


def largest_stable_h(mode, kp, kd, model, believed) -> float:
    """Bisect the largest h whose RK4 step matrix has spectral radius <= 1 at every angle;
    the Jacobian of the closed loop (docs/dynamics.md, written out again) by central
    differences about a desired angle at rest."""
    def acceleration(theta, omega, desired):
        if mode == "computed-torque":
            tau = (believed.inertia * (-kd * omega + kp * (desired - theta))
                   + believed.gravity_moment * math.sin(theta) + believed.damping * omega)
        else:
            tau = kp * (desired - theta) - kd * omega
        return (tau - model.gravity_moment * math.sin(theta) - model.damping * omega) \
            / model.inertia

    e = 1e-6
    jacobians = [np.array([[0.0, 1.0],
                           [(acceleration(d + e, 0, d) - acceleration(d - e, 0, d)) / (2 * e),
                            (acceleration(d, e, d) - acceleration(d, -e, d)) / (2 * e)]])
                 for d in np.linspace(-math.pi, math.pi, 721)]
    low, high = 0.0, 10.0
    for _ in range(60):
        mid = 0.5 * (low + high)
        if max(rk4_spectral_radius(j, mid) for j in jacobians) <= 1 + 1e-12:
            low = mid
        else:
            high = mid
    return low


@pytest.mark.parametrize(("mode", "kp", "kd", "mismatch"), [
    ("pd", 1e6, 83.3, 0.0),
    ("pd", 50.0, 30.0, 0.0),
    ("computed-torque", 400.0, 40.0, 0.0),
    ("computed-torque", 2500.0, 10.0, 0.5),
    ("computed-torque", 100.0, 200.0, -0.5),
])
def test_stable_step_matches_the_rk4_step_matrix(mode, kp, kd, mismatch):
    model = HipModel(damping=0.3)
    believed = model.scaled(1 + mismatch)
    ours = stable_step(mode, kp, kd, model.vector(), believed.vector())
    assert ours == pytest.approx(largest_stable_h(mode, kp, kd, model, believed), rel=2e-3)


@pytest.mark.parametrize("kp", [1e6, 1e8])
def test_the_bound_separates_stable_from_divergent_runs(kernels, monkeypatch, kp):
    """The simulator itself: steps just inside the bound stay on the trajectory, steps
    just outside it blow up (the check is switched off to see it)."""
    monkeypatch.setattr(dynamics, "check_run", lambda *args: None)
    model, controller = HipModel(), Controller(mode="pd", kp=kp)
    bound = stable_step("pd", kp, model.inertia * 40, model.vector(), model.vector())
    plan = plan_builtin(load_reference(PlanSettings()), "656-1")
    plan = plan.with_inputs(knots=np.linspace(0, 1, 7))  # equal segments: equal steps
    segment = 1 / 6
    results = {}
    for factor in (0.97, 1.1):
        steps = math.ceil(segment / (factor * bound))
        with warnings.catch_warnings(), np.errstate(all="ignore"):
            warnings.simplefilter("ignore")
            sim = simulate(plan.kernel, plan.coefficients, plan.knots, model=model,
                           controller=controller, dt=segment / steps,
                           initial_error_deg=(1.0, 0.0))
        results[factor] = float(np.nanmax(np.abs(sim.tracking_error)))
        assert (segment / steps <= bound) == (factor < 1)
    assert results[0.97] < math.radians(1.01)
    assert not results[1.1] < 1e3  # inf, nan or huge


def test_a_stable_run_writes_strict_json_without_warnings(tmp_path):
    out = tmp_path / "sim"
    result = run_cli("simulate", "--table", "656-1", "--mode", "pd", "--kp", "1e6",
                     "--dt", "0.004", "--out", str(out), env={"PYTHONWARNINGS": "error"})
    assert result.returncode == 0, result.stderr
    assert "Warning" not in result.stderr
    text = (out / "simulation.json").read_text()
    json.loads(text, parse_constant=lambda c: pytest.fail(f"{c} in simulation.json"))
    assert json.loads(text)["parameters"]["integrator"]["dt_used_max_s"] <= 0.00416


def test_every_json_writer_is_strict():
    """Every JSON the package writes is strict: each json.dump(s) call passes allow_nan=False.

    Outputs go through files.json_text; the build cache's entries (text only) dump their own.
    """
    from pathlib import Path

    import pspb_codegen
    from pspb_codegen.common.files import json_text

    package = Path(pspb_codegen.__file__).parent
    for path in package.rglob("*.py"):
        text = path.read_text(encoding="utf-8")
        calls = text.split("json.dump")[1:]
        strict = [call for call in calls if "allow_nan=False" in call.split("\n\n")[0][:300]]
        assert len(strict) == len(calls), path
    assert "json.dump" in (package / "common" / "files.py").read_text(encoding="utf-8")
    with pytest.raises(ValueError, match="Out of range float values are not JSON compliant"):
        json_text({"x": [1.0, math.nan]})
