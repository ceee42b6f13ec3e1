"""``fit --max-*``: the best fit that respects actuator limits, against independent routes.

Every expected value is recomputed from ``fit.json`` without pspb_codegen: the
trajectory by ``independent_fit.solve_inputs`` (one ``numpy.linalg.solve`` per
segment of the preset TOML's constraints), its kinematic peaks from numpy's
polynomial roots and its torque, torque rate and power from the hip model with
literal parameters, densely sampled and refined (``independent_limits``).
The fits run in this process through ``cli.main`` (the kernels load once).
"""

from __future__ import annotations

import contextlib
import io
import json
import math
from itertools import pairwise

import numpy as np
import pytest
from conftest import REPO
from independent_fit import reference, solve_inputs
from independent_limits import dynamic_peak, kinematic_peak

from pspb_codegen.cli import main

TABLE = "656-1"
KINEMATIC_LIMITS = {"velocity": 195.0, "jerk": 1.2e5}
TORQUE_LIMIT = 70.0
PEAK_KEYS = {"velocity": "peak_velocity_deg_s", "acceleration": "peak_acceleration_deg_s2",
             "jerk": "peak_jerk_deg_s3", "torque": "peak_torque_Nm",
             "torque_rate": "peak_torque_rate_Nm_s", "power": "peak_power_W"}
ORDER = {"velocity": 1, "acceleration": 2, "jerk": 3}


def fit_cli(*args: str) -> tuple[int, str, str]:
    """``python -m pspb_codegen fit ARGS`` in this process: status, stdout, stderr."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        status = main(["fit", *args])
    return status, out.getvalue(), err.getvalue()


def options(limits: dict[str, float]) -> list[str]:
    return [x for q, v in limits.items() for x in ("--max-" + q.replace("_", "-"), repr(v))]


def run(folder, *args: str) -> dict:
    status, _, stderr = fit_cli("--table", TABLE, *args, "--out", str(folder))
    assert status == 0, stderr
    return json.loads((folder / "fit.json").read_text("utf-8"))


def trajectory(record: dict, name: str = TABLE):
    fitted = record["fitted"]
    return solve_inputs(name, fitted["knots_s"], fitted["states"], fitted["interior"])


def recorded_rmse(record: dict) -> float:
    _, _, t, angle = reference("winter")
    return math.sqrt(np.mean((trajectory(record)(t) - angle) ** 2))


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """fit.json without limits, with the kinematic limits, with the torque limit."""
    folder = tmp_path_factory.mktemp
    return {"free": run(folder("free")),
            "kinematic": run(folder("kinematic"), *options(KINEMATIC_LIMITS)),
            "torque": run(folder("torque"), "--max-torque", str(TORQUE_LIMIT))}


def test_the_unconstrained_fit_breaks_both_limits(runs):
    """Otherwise the limits below would not be tested at all."""
    free = trajectory(runs["free"])
    assert kinematic_peak(free, 1) > 1.005 * KINEMATIC_LIMITS["velocity"]
    assert dynamic_peak(free, "torque") > 1.02 * TORQUE_LIMIT
    assert runs["free"]["limits"] is None and runs["free"]["at_planned"] is None


def test_kinematic_limits_hold_and_the_binding_one_is_reached(runs):
    fitted = trajectory(runs["kinematic"])
    velocity, jerk = kinematic_peak(fitted, 1), kinematic_peak(fitted, 3)
    assert velocity <= KINEMATIC_LIMITS["velocity"] * (1 + 1e-9)
    # the best fit presses against the limit the unconstrained fit breaks
    assert velocity >= KINEMATIC_LIMITS["velocity"] * (1 - 1e-6)
    assert jerk <= KINEMATIC_LIMITS["jerk"] * (1 + 1e-9)


def test_the_torque_limit_holds_within_the_screen_margin(runs):
    torque = dynamic_peak(trajectory(runs["torque"]), "torque")
    assert TORQUE_LIMIT * (1 - 3e-4) <= torque <= TORQUE_LIMIT


@pytest.mark.parametrize("run_name", ["kinematic", "torque"])
def test_reported_peaks_are_the_independent_ones(runs, run_name):
    record = runs[run_name]
    fitted = trajectory(record)
    at = record["at_planned"]
    assert at["feasible"] is True and at["cycle_s"] == pytest.approx(1.0, rel=1e-12)
    for q, r in ORDER.items():
        assert at[PEAK_KEYS[q]] == pytest.approx(kinematic_peak(fitted, r), rel=1e-9), q
    for q in ("torque", "torque_rate", "power"):
        assert at[PEAK_KEYS[q]] == pytest.approx(dynamic_peak(fitted, q), rel=1e-7), q
    given = KINEMATIC_LIMITS if run_name == "kinematic" else {"torque": TORQUE_LIMIT}
    assert record["limits"] == {k.removeprefix("peak_"): given.get(q)
                                for q, k in PEAK_KEYS.items()}


@pytest.mark.parametrize("run_name", ["kinematic", "torque"])
def test_limits_cost_accuracy_but_stay_far_better_than_the_paper_knots(runs, run_name):
    record, free = runs[run_name], runs["free"]
    constrained = recorded_rmse(record)
    assert constrained >= recorded_rmse(free) * (1 - 1e-9)
    _, _, t, angle = reference("winter")
    s = record["initial"]
    paper = solve_inputs(TABLE, s["knots_s"], s["states"], s["interior"])
    assert constrained <= 0.1 * math.sqrt(np.mean((paper(t) - angle) ** 2))


@pytest.mark.parametrize("run_name", ["kinematic", "torque"])
def test_written_coefficients_are_the_independent_solve(runs, run_name):
    record = runs[run_name]
    expected = trajectory(record)
    coefficients = np.asarray(record["fitted"]["coefficients"])
    for i, c in enumerate(expected.coeffs):
        scale = np.abs(c).max()
        np.testing.assert_allclose(coefficients[i, :len(c)], c, rtol=0, atol=1e-9 * scale)


def test_a_velocity_limit_below_the_mean_slope_is_refused_before_the_search(tmp_path):
    """The fit passes through the stride at cycle start, toe-off and end: between two of
    them its velocity reaches the mean slope (mean value theorem)."""
    model, knots, _, _ = reference("winter")
    fixed = [knots[0], knots[3], knots[-1]]
    slope = max(abs(model(b) - model(a)) / (b - a) for a, b in pairwise(fixed))
    out = tmp_path / "out"
    status, stdout, stderr = fit_cli("--table", TABLE, "--max-velocity", "20", "--out", str(out))
    assert status == 2 and stdout == "" and len(stderr.splitlines()) == 1
    assert f"at least {slope:.4g} deg/s" in stderr and "--max-velocity 20 cannot" in stderr
    assert not out.exists()


def test_limits_no_candidate_meets_exit_2_naming_the_closest_peak(tmp_path):
    out = tmp_path / "out"
    status, stdout, stderr = fit_cli("--table", TABLE, "--max-velocity", "150", "--out",
                                     str(out))
    *said, error = stderr.splitlines()
    assert status == 2 and stdout == "", stderr
    assert error.startswith("error: no fit of table 656-1 respects the limits on its 1 s cycle")
    assert "(--max-velocity 150)" in error and "`python -m pspb_codegen limits`" in error
    assert not out.exists()
    # The search said how it went: its stage, then the candidates scored every 100
    # generations of 40, after the first population's 40.
    assert said[0] == "656-1: looking for knots within the limits", said
    counted = [int(line.split()[1]) for line in said[1:]]
    assert said[1:] == [f"656-1: {n} candidates scored, none within the limits yet"
                        for n in counted]
    assert counted and all(n == 40 + 4000 * (k + 1) for k, n in enumerate(counted)), counted


@pytest.mark.parametrize("value", ["0", "-5", "nan", "inf"])
def test_bad_limit_values_exit_2_in_one_line(tmp_path, value):
    out = tmp_path / "out"
    status, stdout, stderr = fit_cli("--table", TABLE, "--max-torque", value, "--out", str(out))
    assert status == 2 and stdout == "" and len(stderr.splitlines()) == 1
    assert "--max-torque must be a positive finite number (N·m)" in stderr
    assert not out.exists()


def test_free_derivatives_only_with_limits(tmp_path):
    """No knot moves: the one least-squares fit is checked against the limits."""
    status, _, stderr = fit_cli("--table", "434-1", "--free", "derivatives", "--max-velocity",
                                "1000", "--out", str(tmp_path / "wide"))
    assert status == 0, stderr
    record = json.loads((tmp_path / "wide" / "fit.json").read_text("utf-8"))
    peak = kinematic_peak(trajectory(record, "434-1"), 1)
    assert record["at_planned"]["peak_velocity_deg_s"] == pytest.approx(peak, rel=1e-9)
    status, _, stderr = fit_cli("--table", "434-1", "--free", "derivatives", "--max-velocity",
                                f"{0.999 * peak:.6f}", "--out", str(tmp_path / "tight"))
    assert status == 2 and "no fit of table 434-1 respects the limits" in stderr
    assert not (tmp_path / "tight").exists()


def test_python_api_takes_limits():
    import pspb_codegen
    from pspb_codegen.common.errors import SettingError
    from pspb_codegen.design.limits import Limits

    plan = pspb_codegen.fit(TABLE, limits=Limits(acceleration=2000.0))
    independent = solve_inputs(TABLE, plan.knots, plan.states, plan.interior)
    assert kinematic_peak(independent, 2) <= 2000.0 * (1 + 1e-9)
    with pytest.raises(SettingError, match=r"pspb_codegen\.design\.Limits"):
        pspb_codegen.fit(TABLE, limits={"velocity": 100})


def test_help_teaches_the_limit_options():
    out = io.StringIO()
    with contextlib.redirect_stdout(out), pytest.raises(SystemExit):
        main(["fit", "--help"])
    text = out.getvalue()
    for option in ("--max-velocity", "--max-acceleration", "--max-jerk", "--max-torque",
                   "--max-torque-rate", "--max-power"):
        assert option in text
    assert "actuator limits" in text and "`limits`" in text


def test_documentation_quotes_the_mean_slope_refusal():
    """docs/limits.md quotes the refusal of `--max-velocity 20`; its slope, recomputed."""

    model, knots, _, _ = reference("winter")
    slope = abs(model(knots[-1]) - model(knots[3])) / (knots[-1] - knots[3])
    text = (REPO / "docs" / "limits.md").read_text("utf-8")
    assert f"at least {float(slope):.4g} deg/s between them" in text


def test_an_answer_the_exact_check_refuses_is_never_returned(monkeypatch):
    """With the screen let 0.1 % over the torque limit, the best candidates it accepts break
    the limit; the fit then returns one the exact check accepts, or says none does — never
    a trajectory over the limit (checked independently)."""
    import pspb_codegen.design.fit_limits as fit_limits
    from pspb_codegen.common.errors import SettingError
    from pspb_codegen.design.fitting import FitSettings, fit_plan, prepare
    from pspb_codegen.design.limits import Limits

    monkeypatch.setattr(fit_limits, "SCREEN_MARGIN", -1e-3)
    plan = prepare(FitSettings(table=TABLE))
    try:
        result = fit_plan(plan, limits=Limits(torque=TORQUE_LIMIT))
    except SettingError as error:
        assert "no fit of table 656-1 respects the limits" in str(error)
        return
    fitted = result.fitted
    independent = solve_inputs(TABLE, fitted.knots, fitted.states, fitted.interior)
    assert dynamic_peak(independent, "torque") <= TORQUE_LIMIT * (1 + 1e-9)


def test_a_table_from_a_file_fits_within_its_limit(user_kernel_dir, tmp_path):
    """767-s (degrees 7-6-7, an interior P) from the session's TOML, built with `build --out`:
    its fit under --max-velocity 195 (its free fit peaks at 197.8 deg/s), checked with an
    independent solve of the same TOML text."""
    import independent as ind

    toml = user_kernel_dir.parent / "user_tables.toml"
    spec = ind.toml_tables(toml.read_text("utf-8"))["767-s"]
    status, stdout, stderr = fit_cli("--table", "767-s", "--file", str(toml), "--kernels",
                                     str(user_kernel_dir), "--max-velocity", "195", "--out",
                                     str(tmp_path / "fit"))
    assert status == 0, stderr
    assert "--max-velocity 195: peak 195 deg/s" in stdout
    record = json.loads((tmp_path / "fit" / "fit.json").read_text("utf-8"))
    fitted = record["fitted"]
    trajectory = solve_inputs("767-s", fitted["knots_s"], fitted["states"], fitted["interior"],
                              spec)
    velocity = kinematic_peak(trajectory, 1)
    assert 195.0 * (1 - 1e-6) <= velocity <= 195.0 * (1 + 1e-9)
    assert record["at_planned"]["peak_velocity_deg_s"] == pytest.approx(velocity, rel=1e-9)
