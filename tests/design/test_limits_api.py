"""``pspb_codegen.limits``: the record ``limits --json`` writes, from Python, in milliseconds.

Pinned three ways:

- against the command: the same tables and limits through ``cli.main`` (in
  this process) with ``--json FILE``, read back as strict JSON, equal field
  for field (the function with ``dynamics=True``, which the command always
  asks for; without it, the kinematic fields equal and the dynamic ones
  ``None``);
- against an independent time scaling that shares no code with the product
  (``independent.py``: the stride CSV, a plain Fourier fit, a dense numpy
  solve of the preset TOML's constraints on the reference timed to the cycle;
  ``independent_limits``: companion-matrix roots, 20 001 samples per segment
  refined by SciPy's Brent): the closed form for kinematic limits, equality at
  the reported cycle and a violation 1 % shorter for a dynamic one, every
  peak at the shortest cycle re-solved there;
- by what it does not compute: without a dynamic limit the inverse-dynamics
  pass (:class:`~pspb_codegen.design.motion_peaks.MotionPeaks`) is never
  built (a wrapping mock counts it).
"""

from __future__ import annotations

import contextlib
import io
import json
import subprocess
import sys
from unittest import mock

import independent as ind
import pytest
from conftest import REPO
from independent_limits import dynamic_peak, kinematic_peak

import pspb_codegen
from pspb_codegen.cli import main

KINEMATIC = {"velocity": 1, "acceleration": 2, "jerk": 3}
DYNAMIC = ("torque", "torque_rate", "power")
KEYS = {"velocity": "velocity_deg_s", "acceleration": "acceleration_deg_s2",
        "jerk": "jerk_deg_s3", "torque": "torque_Nm", "torque_rate": "torque_rate_Nm_s",
        "power": "power_W"}
#: (table, stride options, limits): kinematic, dynamic and mixed sets, a coupled table, the
#: CSU stride on its own timing.
CASES = [
    ("656-1", {}, {"velocity": 150.0, "acceleration": 1500.0}),
    ("656-1", {}, {"torque": 40.0}),
    ("434-1", {}, {"jerk": 30000.0, "power": 100.0}),
    ("545-c", {"reference": "csu", "timing": "data"}, {"acceleration": 900.0}),
    ("545-2", {}, {"velocity": 250.0, "torque_rate": 1000.0}),
]


def options(stride: dict, limits: dict) -> list[str]:
    out = [x for k, v in stride.items() for x in ("--" + k, v)]
    return out + [x for q, v in limits.items() for x in ("--max-" + q.replace("_", "-"), str(v))]


def cli(*args: str) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        status = main(["limits", *args])
    return status, out.getvalue(), err.getvalue()


def strict(text: str) -> dict:
    def refuse(name):
        raise AssertionError(f"not strict JSON: {name}")
    return json.loads(text, parse_constant=refuse)


def planned(cycle: float, table: str = "656-1") -> ind.Piecewise:
    """``table`` on Winter, paper timing, the reference timed to ``cycle`` s (independent)."""
    time, angle, _ = ind.stride("winter")
    reference = ind.Fourier.fit(time, angle).timed(cycle)
    knots = ind.gait_knots(cycle, 0.6)
    return ind.Piecewise(knots, ind.solve_table(ind.preset_tables()[table], knots, reference))


@pytest.fixture(scope="module", params=range(len(CASES)),
                ids=[f"{t}-{'-'.join(lim)}" for t, _, lim in CASES])
def case(request, tmp_path_factory):
    table, stride, limits = CASES[request.param]
    path = tmp_path_factory.mktemp("api") / "limits.json"
    status, _, stderr = cli("--table", table, *options(stride, limits), "--json", str(path))
    assert status == 0, stderr
    return table, stride, limits, strict(path.read_text("utf-8"))


# ---- the command's record ---------------------------------------------------------------------

def test_the_api_with_dynamics_is_the_commands_json(case):
    table, stride, limits, written = case
    assert pspb_codegen.limits(table, **stride, **limits, dynamics=True) == written


def test_the_api_without_dynamics_gives_the_same_kinematic_answer(case):
    table, stride, limits, written = case
    record = pspb_codegen.limits(table, **stride, **limits)
    dynamic_limit = any(q in DYNAMIC for q in limits)
    for key in ("table", "limits", "shortest_cycle_s", "binding"):
        assert record[key] == written[key], key
    for at in ("at_shortest", "at_planned"):
        for q, key in KEYS.items():
            expected = written[at][f"peak_{key}"] if q in KINEMATIC or dynamic_limit else None
            assert record[at][f"peak_{key}"] == expected, (at, q)
        assert record[at]["cycle_s"] == written[at]["cycle_s"]
    assert record["at_planned"]["feasible"] is written["at_planned"]["feasible"]
    # the record stays strict JSON: None is null
    assert strict(json.dumps(record, allow_nan=False)) == record


def test_a_plan_gives_the_record_of_its_table():
    from pspb_codegen.design import PlanSettings, load_reference, plan_builtin

    plan = plan_builtin(load_reference(PlanSettings(reference="csu")), "656-1")
    assert pspb_codegen.limits(plan, velocity=150.0, torque=40.0) == pspb_codegen.limits(
        "656-1", reference="csu", velocity=150.0, torque=40.0)
    with pytest.raises(pspb_codegen.SettingError, match=r"^a plan brings its own stride and "
                       r"table: reference, harmonics cannot be given with it$"):
        pspb_codegen.limits(plan, reference="csu", harmonics=6, velocity=150.0)


# ---- an independent time scaling -----------------------------------------------------------

@pytest.mark.parametrize("table, limits", [
    ("656-1", {"velocity": 150.0, "acceleration": 1500.0}),
    ("656-1", {"velocity": 250.0, "acceleration": 1200.0, "jerk": 50000.0}),
    ("434-1", {"velocity": 250.0, "jerk": 20000.0}),
])
def test_kinematic_limits_are_the_closed_form_of_independent_peaks(table, limits):
    record = pspb_codegen.limits(table, **limits)
    unscaled = planned(1.0, table)
    factors = {q: (kinematic_peak(unscaled, KINEMATIC[q]) / v) ** (1 / KINEMATIC[q])
               for q, v in limits.items()}
    binding = max(factors, key=factors.get)
    assert record["binding"] == binding
    assert record["shortest_cycle_s"] == pytest.approx(factors[binding], rel=1e-12)
    at = planned(record["shortest_cycle_s"], table)  # solved again on the re-timed reference
    for q, r in KINEMATIC.items():
        assert record["at_shortest"][f"peak_{KEYS[q]}"] == pytest.approx(
            kinematic_peak(at, r), rel=1e-8), q
        assert record["at_planned"][f"peak_{KEYS[q]}"] == pytest.approx(
            kinematic_peak(unscaled, r), rel=1e-8), q


@pytest.mark.parametrize("quantity, limit", [("torque", 40.0), ("power", 100.0)])
def test_a_dynamic_limit_holds_with_equality_at_the_reported_cycle(quantity, limit):
    record = pspb_codegen.limits("656-1", **{quantity: limit})
    cycle = record["shortest_cycle_s"]
    assert record["binding"] == quantity and cycle > 1.0
    at_cycle = dynamic_peak(planned(cycle), quantity)
    assert at_cycle == pytest.approx(limit, rel=1e-6)
    assert record["at_shortest"][f"peak_{KEYS[quantity]}"] == pytest.approx(at_cycle, rel=1e-8)
    assert dynamic_peak(planned(0.99 * cycle), quantity) > limit
    for q in DYNAMIC:  # a dynamic limit computes every dynamic peak
        assert record["at_planned"][f"peak_{KEYS[q]}"] == pytest.approx(
            dynamic_peak(planned(1.0), q), rel=1e-8), q


# ---- what it does not compute ---------------------------------------------------------------

@pytest.fixture
def inverse_dynamics_passes():
    """Count the inverse-dynamics passes (every dynamic peak starts with ``MotionPeaks.of``)."""
    from pspb_codegen.design.motion_peaks import MotionPeaks

    with mock.patch.object(MotionPeaks, "of", wraps=MotionPeaks.of) as counted:
        yield counted


def test_kinematic_limits_never_run_the_inverse_dynamics(inverse_dynamics_passes):
    record = pspb_codegen.limits("656-1", velocity=150.0, acceleration=1500.0)
    assert inverse_dynamics_passes.call_count == 0
    assert record["at_shortest"]["peak_torque_Nm"] is None
    asked = pspb_codegen.limits("656-1", velocity=150.0, acceleration=1500.0, dynamics=True)
    assert inverse_dynamics_passes.call_count == 2  # at the shortest and the planned cycle
    assert asked["shortest_cycle_s"] == record["shortest_cycle_s"]
    assert asked["at_shortest"]["peak_torque_Nm"] == pytest.approx(
        dynamic_peak(planned(record["shortest_cycle_s"]), "torque"), rel=1e-8)


def test_the_text_of_a_kinematic_answer_leaves_the_dynamic_peaks_out():
    from pspb_codegen.commands.limits import solve_limits
    from pspb_codegen.report import render_limits

    text = render_limits(solve_limits("656-1", velocity=150.0))
    torque_row = next(line for line in text.splitlines() if line.startswith("torque (N·m)"))
    assert torque_row.split()[2:] == ["—"] * 4


def test_accessing_the_function_imports_no_numerics():
    """``import pspb_codegen`` and ``pspb_codegen.limits`` stay cheap; the call imports NumPy."""
    code = ("import sys, pspb_codegen; f = pspb_codegen.limits; "
            "print(sorted(m for m in ('numpy', 'scipy', 'sympy', 'numba') if m in sys.modules))")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                            cwd=REPO, timeout=300, check=True)
    assert result.stdout.strip() == "[]"


# ---- bad arguments: the command's one-line messages ---------------------------------------

@pytest.mark.parametrize("arguments, keywords", [
    (["--table", "no-such-table", "--max-velocity", "150"],
     {"table": "no-such-table", "velocity": 150.0}),
    (["--table", "656-1", "--max-torque", "0"], {"table": "656-1", "torque": 0.0}),
    (["--table", "656-1", "--max-velocity", "-5"], {"table": "656-1", "velocity": -5.0}),
    (["--table", "656-1", "--max-jerk", "nan"], {"table": "656-1", "jerk": float("nan")}),
    (["--table", "656-1", "--max-power", "inf"], {"table": "656-1", "power": float("inf")}),
    (["--table", "656-1"], {"table": "656-1"}),
    (["--table", "656-1", "--max-torque", "18"], {"table": "656-1", "torque": 18.0}),
    (["--table", "656-1", "--max-velocity", "150", "--toe-off", "1.5"],
     {"table": "656-1", "velocity": 150.0, "toe_off": 1.5}),
    (["--table", "656-1", "--max-velocity", "150", "--reference", "no/such.csv"],
     {"table": "656-1", "velocity": 150.0, "reference": "no/such.csv"}),
])
def test_bad_arguments_are_refused_with_the_commands_message(arguments, keywords,
                                                             inverse_dynamics_passes):
    status, stdout, stderr = cli(*arguments)
    assert status == 2 and stdout == "" and len(stderr.splitlines()) == 1, stderr
    table = keywords.pop("table")
    with pytest.raises(pspb_codegen.UserError) as refused:
        pspb_codegen.limits(table, **keywords)
    assert stderr == f"error: {refused.value}\n"
    assert inverse_dynamics_passes.call_count == 0  # refused before any work


def test_a_limit_that_is_not_a_number_is_refused_in_one_line():
    with pytest.raises(pspb_codegen.SettingError,
                       match=r"^--max-velocity must be a positive finite number \(deg/s\), "
                       r"got '150'$"):
        pspb_codegen.limits("656-1", velocity="150")
