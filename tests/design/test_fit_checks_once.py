"""Each of the fit's limit checks runs once per fit, on every route, with no state kept aside.

``prepare`` makes the fit's problem and its refusals before the search
(``check_reachable``, the mean-slope bound of a velocity limit); the problem
records the limits it passed, and ``fit_plan`` takes it as it is.  The
answer's exact check (``check_limits``) is the search's, reused by the fit and
``fit.json``.  Counted by wrapping the product's functions; the kept check's
peaks are recomputed independently (``independent_fit``, ``independent_limits``).
"""

from __future__ import annotations

import contextlib
import io
import json

import numpy as np
import pytest
from independent_fit import solve_inputs
from independent_limits import kinematic_peak

from pspb_codegen.cli import main

TABLE = "656-1"


@pytest.fixture
def calls(monkeypatch):
    """Count the problems made, the mean-slope checks and the exact checks of each knot set."""
    import pspb_codegen.design.fit_limits as fit_limits
    import pspb_codegen.design.fitting as fitting
    import pspb_codegen.design.limits as limits

    counted = {"problems": 0, "reachable": 0, "checked": []}
    problem, reachable, check = fitting.fit_problem, fit_limits.check_reachable, \
        limits.check_limits

    def counting_problem(*args, **kwargs):
        counted["problems"] += 1
        return problem(*args, **kwargs)

    def counting_reachable(*args, **kwargs):
        counted["reachable"] += 1
        return reachable(*args, **kwargs)

    def counting_check(plan, *args, **kwargs):
        counted["checked"].append(np.array(plan.knots))
        return check(plan, *args, **kwargs)

    monkeypatch.setattr(fitting, "fit_problem", counting_problem)
    monkeypatch.setattr(fit_limits, "check_reachable", counting_reachable)
    monkeypatch.setattr(fit_limits, "check_limits", counting_check)
    monkeypatch.setattr(limits, "check_limits", counting_check)
    return counted


def checks_of(calls: dict, knots) -> int:
    return sum(np.array_equal(k, knots) for k in calls["checked"])


def test_the_command_makes_one_problem_and_each_check_once(calls, tmp_path):
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        status = main(["fit", "--table", TABLE, "--max-velocity", "195", "--out", str(tmp_path)])
    assert status == 0, err.getvalue()
    fitted = json.loads((tmp_path / "fit.json").read_text("utf-8"))
    knots = fitted["fitted"]["knots_s"]
    assert (calls["problems"], calls["reachable"], checks_of(calls, knots)) == (1, 1, 1)
    trajectory = solve_inputs(TABLE, knots, fitted["fitted"]["states"],
                              fitted["fitted"]["interior"])
    assert fitted["at_planned"]["peak_velocity_deg_s"] == pytest.approx(
        kinematic_peak(trajectory, 1), rel=1e-9)
    assert kinematic_peak(trajectory, 1) <= 195.0 * (1 + 1e-12)


def test_a_direct_fit_plan_checks_once_and_keeps_nothing_aside(calls):
    from pspb_codegen.design import Limits, PlanSettings, fit_plan, load_reference, plan_builtin

    plan = plan_builtin(load_reference(PlanSettings()), TABLE)
    limits = Limits(velocity=195.0)
    result = fit_plan(plan, limits=limits)
    assert (calls["problems"], calls["reachable"]) == (1, 1)
    assert checks_of(calls, result.fitted.knots) == 1 and result.limit_check.feasible
    # A second fit of the same plan is a new fit: its checks run again (no memory of the first).
    with pytest.raises(Exception, match="cannot be met by any fit"):
        fit_plan(plan, limits=Limits(velocity=20.0))
    assert (calls["problems"], calls["reachable"]) == (2, 2)


def test_a_prepared_problem_is_taken_as_it_is_or_made_again_for_other_settings(calls):
    from pspb_codegen.common import SettingError
    from pspb_codegen.design import Limits, fit_plan, prepare
    from pspb_codegen.design.fitting import FitSettings

    with pytest.raises(SettingError, match="cannot be met by any fit of table 545-c"):
        prepare(FitSettings(table="545-c", limits=Limits(velocity=20.0)))
    assert (calls["problems"], calls["reachable"]) == (1, 1)  # refused before any search
    problem = prepare(FitSettings(table="545-c"))  # no limits: nothing to check yet
    assert (calls["problems"], calls["reachable"]) == (2, 1)
    with pytest.raises(SettingError, match="cannot be met by any fit of table 545-c"):
        fit_plan(problem, limits=Limits(velocity=20.0))  # other limits: made and checked again
    assert (calls["problems"], calls["reachable"]) == (3, 2)
    assert not calls["checked"]


# ---- refusals before the search: only what no candidate can meet -------------------------

def independent_torque_at(time: float) -> float:
    """Motion-mode torque of Winter's stride (paper timing) at ``time``, from a plain Fourier
    fit: what every ``--free knots`` fit of 656-1 has at a knot that does not move."""
    import independent as ind
    from independent_dynamics import INERTIA, MGC, RAD

    angle_time, angle, _ = ind.stride("winter")
    reference = ind.Fourier.fit(angle_time, angle).timed(1.0)
    return float(INERTIA * reference(time, 2) * RAD + MGC * np.sin(reference(time, 0) * RAD))


def test_a_torque_limit_no_free_knots_fit_can_meet_is_refused_before_the_search(
        calls, tmp_path, monkeypatch):
    import pspb_codegen.design.fitting as fitting

    monkeypatch.setattr(fitting, "search", lambda *a, **k: pytest.fail("the search ran"))
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        status = main(["fit", "--table", TABLE, "--free", "knots", "--max-torque", "18",
                       "--out", str(tmp_path / "out")])
    stderr = err.getvalue()
    assert status == 2 and out.getvalue() == "" and len(stderr.splitlines()) == 1, stderr
    expected = independent_torque_at(0.6)  # toe-off: the largest pinned torque (70.0 N·m)
    assert ("--max-torque 18 N·m cannot be met by any fit of table 656-1 on its 1 s cycle: "
            "at 0.6 s, a knot that does not move, every fit reads P, A off the stride") in stderr
    assert f"so its torque there is {expected:.4g} N·m" in stderr
    assert (calls["problems"], calls["reachable"]) == (1, 1)
    assert not (tmp_path / "out").exists()


def test_the_pinned_bound_is_sound_and_only_refuses_what_it_proves():
    """Every --free knots candidate has the pinned torque at toe-off (an independent solve of
    a candidate); a limit just above it, and 18 N·m with the derivatives free (which a 3 s
    stride meets, test_edge_fit.py), pass the checks before the search."""
    from independent_fit import solve_inputs
    from independent_limits import dynamic_peak

    from pspb_codegen.common import SettingError
    from pspb_codegen.design import Limits, PlanSettings, fit_problem, load_reference, plan_builtin

    plan = plan_builtin(load_reference(PlanSettings()), TABLE)
    pinned = independent_torque_at(0.6)
    fit_problem(plan, "knots", limits=Limits(torque=pinned * 1.001))  # not refused
    with pytest.raises(SettingError, match=f"its torque there is {pinned:.4g} N·m"):
        fit_problem(plan, "knots", limits=Limits(torque=pinned * 0.999))
    fit_problem(plan, "both", limits=Limits(torque=18.0))  # nothing pinned but P: not refused
    problem = fit_problem(plan, "knots")
    for box in ([0.1, 0.9, 0.2, 0.8], [0.5, 0.5, 0.95, 0.05]):
        candidate = problem.plan_at(problem.knots(np.array([box]))[0])
        trajectory = solve_inputs(TABLE, candidate.knots, candidate.states, candidate.interior)
        assert dynamic_peak(trajectory, "torque") >= pinned * (1 - 1e-9)
