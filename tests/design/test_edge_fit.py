"""``fit --max-*`` at the edges: what is checked once, what is (not) refused, what the doc says.

Expected values come from routes that share no code with the product:
``independent_fit.solve_inputs`` (one ``numpy.linalg.solve`` per segment of the
preset TOML's constraints, with the values ``fit.json`` gives) and the peaks of
``independent_limits``.  The fits run in this process through ``cli.main``.
"""

from __future__ import annotations

import contextlib
import io
import json

import independent as ind
import numpy as np
import pytest
from conftest import REPO
from independent_dynamics import MGC, RAD
from independent_fit import solve_inputs
from independent_limits import dynamic_peak, kinematic_peak

from pspb_codegen.cli import main

TABLE = "656-1"


def fit_cli(*args: str) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        status = main(["fit", *args])
    return status, out.getvalue(), err.getvalue()


@pytest.fixture
def counted(monkeypatch):
    """Count the mean-slope checks and the exact limit checks of each knot set."""
    import pspb_codegen.design.fit_limits as fit_limits
    import pspb_codegen.design.limits as limits

    calls = {"reachable": 0, "checked": []}
    reachable, check = fit_limits.check_reachable, limits.check_limits

    def counting_reachable(*args, **kwargs):
        calls["reachable"] += 1
        return reachable(*args, **kwargs)

    def counting_check(plan, *args, **kwargs):
        calls["checked"].append(np.array(plan.knots))
        return check(plan, *args, **kwargs)

    monkeypatch.setattr(fit_limits, "check_reachable", counting_reachable)
    monkeypatch.setattr(fit_limits, "check_limits", counting_check)
    monkeypatch.setattr(limits, "check_limits", counting_check)
    return calls


def checks_of(calls: dict, knots) -> int:
    return sum(np.array_equal(k, knots) for k in calls["checked"])


# ---- item 4: each check runs once ------------------------------------------------------------

def test_the_command_checks_reachability_and_the_answer_once(counted, tmp_path):
    status, _, stderr = fit_cli("--table", TABLE, "--max-velocity", "195", "--out",
                                str(tmp_path))
    assert status == 0, stderr
    record = json.loads((tmp_path / "fit.json").read_text("utf-8"))
    assert (counted["reachable"], checks_of(counted, record["fitted"]["knots_s"])) == (1, 1)
    # the check that was kept is the answer's: its peaks, recomputed independently
    fitted = record["fitted"]
    trajectory = solve_inputs(TABLE, fitted["knots_s"], fitted["states"], fitted["interior"])
    assert record["at_planned"]["peak_velocity_deg_s"] == pytest.approx(
        kinematic_peak(trajectory, 1), rel=1e-9)
    assert record["at_planned"]["peak_torque_Nm"] == pytest.approx(
        dynamic_peak(trajectory, "torque"), rel=1e-7)


def test_the_api_routes_check_once_too(counted):
    from pspb_codegen.design import Limits, PlanSettings, fit_plan, load_reference, plan_builtin
    from pspb_codegen.design.fitting import FitSettings, fit_result

    limits = Limits(velocity=195.0)
    result = fit_result(FitSettings(table=TABLE, limits=limits))  # prepare, then fit_plan
    assert (counted["reachable"], checks_of(counted, result.fitted.knots)) == (1, 1)
    assert result.limit_check.feasible
    counted["reachable"], counted["checked"] = 0, []
    direct = fit_plan(plan_builtin(load_reference(PlanSettings()), TABLE), limits=limits)
    assert (counted["reachable"], checks_of(counted, direct.fitted.knots)) == (1, 1)
    np.testing.assert_array_equal(direct.fitted.knots, result.fitted.knots)
    assert direct.limit_check.peaks == result.limit_check.peaks


def test_a_refused_velocity_limit_is_checked_before_the_search_once(counted, tmp_path):
    status, stdout, stderr = fit_cli("--table", "545-c", "--max-velocity", "20", "--out",
                                     str(tmp_path / "out"))
    assert status == 2 and stdout == "" and len(stderr.splitlines()) == 1, stderr
    assert "cannot be met by any fit of table 545-c" in stderr
    assert counted["reachable"] == 1 and not counted["checked"]
    assert not (tmp_path / "out").exists()


# ---- item 3: the static gravity torque is no bound on a fit's own cycle -------------------

def test_a_torque_limit_below_the_static_gravity_torque_can_hold_on_a_slow_stride(tmp_path):
    """`limits` refuses --max-torque 18 for 656-1 (G = 20.21 N·m: no cycle *and every slower
    one* meets it), but a fit holds its limits on the stride's own cycle only: on Winter's
    stride walked in 3 s the fitted trajectory peaks at ~16 N·m. So the fit must not refuse
    a limit below G before its search; checked independently on the fitted trajectory."""
    time, angle, _ = ind.stride("winter")
    csv = tmp_path / "slow.csv"
    percent = 100 * time / time[-1]
    csv.write_text("percent_cycle,hip_flexion_deg\n" + "".join(
        f"{p:.6f},{a:.6f}\n" for p, a in zip(percent, angle, strict=True)), encoding="utf-8")
    out = tmp_path / "fit"
    status, _, stderr = fit_cli("--table", TABLE, "--reference", str(csv), "--cycle-duration",
                                "3", "--timing", "data", "--max-torque", "18", "--out", str(out))
    assert status == 0, stderr
    fitted = json.loads((out / "fit.json").read_text("utf-8"))["fitted"]
    assert fitted["knots_s"][-1] == pytest.approx(3.0)
    trajectory = solve_inputs(TABLE, fitted["knots_s"], fitted["states"], fitted["interior"])
    assert dynamic_peak(trajectory, "torque") <= 18.0
    # it passes angles where holding the thigh still takes 5 % more than the limit
    assert MGC * np.sin(ind.exact_peaks(trajectory)[0, 1] * RAD) > 1.05 * 18.0


# ---- item 5: what docs/fitting.md says is refused is refused ---------------------------

def test_documented_stride_refusals_are_the_real_ones(tmp_path):
    """docs/fitting.md claimed an "angle range outside 5°–180°" refusal, which no code makes;
    it now names the stride checks of docs/reference.md, and the one tried here (a stride
    ending 6° from its start) is refused in one line before the search."""
    text = " ".join((REPO / "docs" / "fitting.md").read_text("utf-8").split())
    assert "5°–180°" not in text and "half its range" not in text
    assert "ends more than 5° from where it starts" in text and "spans less than 3°" in text
    time, angle, _ = ind.stride("winter")
    drifting = angle + 6.0 * time / time[-1]
    csv = tmp_path / "drift.csv"
    csv.write_text("time_s,hip_flexion_deg\n" + "".join(
        f"{t:.6f},{a:.6f}\n" for t, a in zip(time, drifting, strict=True)), encoding="utf-8")
    status, stdout, stderr = fit_cli("--table", TABLE, "--reference", str(csv), "--out",
                                     str(tmp_path / "out"))
    assert status == 2 and stdout == "" and len(stderr.splitlines()) == 1, stderr
    assert "from where it starts" in stderr
    assert not (tmp_path / "out").exists()
