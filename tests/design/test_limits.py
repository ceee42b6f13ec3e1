"""``limits``: what it writes, against routes that share no code with it.

The expected values are computed here from ``independent.py`` (the stride CSV,
a plain least-squares Fourier fit, a dense numpy solve of 656-1's constraint
system read from the preset TOML) and the hip model of docs/dynamics.md
written out with literal parameters (``independent_dynamics.py``):

- kinematic peaks: numpy's companion-matrix roots of the next derivative of
  each segment, both segment ends included;
- dynamic peaks: τ = I θ'' + m g c sin θ (and its rate, and τ θ') on 20 001
  samples per segment, each local maximum refined by SciPy's bounded Brent;
- a time-scaled cycle: the table solved again on the reference timed to that
  cycle (not the product's ``time_scaled``).

Every run is module-scoped and shared; the command runs in-process through
``cli.main`` (the kernels load once), and once in a fresh process.
"""

from __future__ import annotations

import contextlib
import io
import json
import math

import independent as ind
import pytest
from conftest import run_cli
from independent_dynamics import MGC, RAD
from independent_limits import dynamic_peak, kinematic_peak
from scipy.optimize import brentq

from pspb_codegen.cli import main

TABLE = "656-1"
KINEMATIC = {"velocity": 1, "acceleration": 2, "jerk": 3}
KEYS = {"velocity": "velocity_deg_s", "acceleration": "acceleration_deg_s2",
        "jerk": "jerk_deg_s3", "torque": "torque_Nm", "torque_rate": "torque_rate_Nm_s",
        "power": "power_W"}
PEAK_KEYS = {"cycle_s", *(f"peak_{k}" for k in KEYS.values())}
#: Kinematic runs: (options, the quantity that must bind).
KINEMATIC_RUNS = {
    "velocity": {"velocity": 150.0, "acceleration": 1500.0},
    "acceleration": {"velocity": 250.0, "acceleration": 1200.0, "jerk": 50000.0},
    "jerk": {"velocity": 250.0, "jerk": 20000.0},
}
#: Dynamic runs: one limit each.
DYNAMIC_RUNS = {"torque": 40.0, "torque_rate": 1000.0, "power": 100.0}


# ---- independent routes ---------------------------------------------------------------------

def planned(cycle: float = 1.0, table: str | dict = TABLE) -> ind.Piecewise:
    """A table (preset name, or ``independent`` table dict) on Winter, paper timing, on a
    cycle of ``cycle`` s (the reference timed to it)."""
    time, angle, _ = ind.stride("winter")
    reference = ind.Fourier.fit(time, angle).timed(cycle)
    knots = ind.gait_knots(cycle, 0.6)
    spec = ind.preset_tables()[table] if isinstance(table, str) else table
    return ind.Piecewise(knots, ind.solve_table(spec, knots, reference))


def all_peaks(trajectory: ind.Piecewise) -> dict[str, float]:
    out = {q: kinematic_peak(trajectory, r) for q, r in KINEMATIC.items()}
    out.update({q: dynamic_peak(trajectory, q) for q in DYNAMIC_RUNS})
    return out


def limit_options(limits: dict[str, float]) -> list[str]:
    return [x for q, v in limits.items() for x in ("--max-" + q.replace("_", "-"), str(v))]


def limits_cli(*args: str) -> tuple[int, str, str]:
    """``python -m pspb_codegen limits ARGS`` in this process: status, stdout, stderr."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        status = main(["limits", *args])
    return status, out.getvalue(), err.getvalue()


def run_limits(folder, limits: dict[str, float]) -> tuple[dict, str]:
    path = folder / "limits.json"
    status, stdout, stderr = limits_cli("--table", TABLE, *limit_options(limits),
                                        "--json", str(path))
    assert status == 0, stderr
    return read_json(path), stdout


def read_json(path) -> dict:
    return json.loads(path.read_text(), parse_constant=_no_constant)


def _no_constant(name: str):
    raise AssertionError(f"not strict JSON: {name}")


@pytest.fixture(scope="module")
def expected_planned() -> dict[str, float]:
    return all_peaks(planned())


@pytest.fixture(scope="module", params=list(KINEMATIC_RUNS))
def kinematic_run(request, tmp_path_factory):
    limits = KINEMATIC_RUNS[request.param]
    return request.param, limits, *run_limits(tmp_path_factory.mktemp("kin"), limits)


@pytest.fixture(scope="module", params=list(DYNAMIC_RUNS))
def dynamic_run(request, tmp_path_factory):
    limits = {request.param: DYNAMIC_RUNS[request.param]}
    return request.param, limits, *run_limits(tmp_path_factory.mktemp("dyn"), limits)


# ---- kinematic limits: closed form -------------------------------------------------------

def test_kinematic_shortest_cycle_is_the_closed_form_time_scaling(kinematic_run):
    binding, limits, record, _ = kinematic_run
    trajectory = planned()
    factors = {q: (kinematic_peak(trajectory, KINEMATIC[q]) / v) ** (1 / KINEMATIC[q])
               for q, v in limits.items()}
    assert max(factors, key=factors.get) == binding == record["binding"]
    assert record["shortest_cycle_s"] == pytest.approx(factors[binding] * 1.0, rel=1e-6)
    assert record["shortest_cycle_s"] == pytest.approx(factors[binding], rel=1e-12)


def test_peaks_at_the_shortest_cycle_are_those_of_the_re_solved_table(kinematic_run):
    binding, limits, record, _ = kinematic_run
    cycle = record["shortest_cycle_s"]
    expected = all_peaks(planned(cycle))
    shortest = record["at_shortest"]
    assert shortest["cycle_s"] == cycle
    for q, value in expected.items():
        assert shortest[f"peak_{KEYS[q]}"] == pytest.approx(value, rel=1e-8), q
    assert shortest[f"peak_{KEYS[binding]}"] == pytest.approx(limits[binding], rel=1e-12)
    for q, value in limits.items():
        assert expected[q] <= value * (1 + 1e-9), q


def test_peaks_and_feasibility_at_the_planned_cycle(kinematic_run, expected_planned):
    _, limits, record, _ = kinematic_run
    at = record["at_planned"]
    assert at["cycle_s"] == 1.0
    for q, value in expected_planned.items():
        assert at[f"peak_{KEYS[q]}"] == pytest.approx(value, rel=1e-8), q
    assert at["feasible"] is all(expected_planned[q] <= v for q, v in limits.items())
    assert at["feasible"] is False  # every run here asks for a slower cycle


# ---- dynamic limits: the search -----------------------------------------------------------

def test_dynamic_limit_holds_with_equality_at_the_reported_cycle(dynamic_run):
    quantity, limits, record, _ = dynamic_run
    limit, cycle = limits[quantity], record["shortest_cycle_s"]
    assert record["binding"] == quantity and cycle > 1.0
    at_cycle = dynamic_peak(planned(cycle), quantity)
    assert at_cycle == pytest.approx(limit, rel=1e-6)  # the issue asks for 1e-4
    assert record["at_shortest"][f"peak_{KEYS[quantity]}"] == pytest.approx(at_cycle, rel=1e-8)
    assert dynamic_peak(planned(0.99 * cycle), quantity) > limit  # 1 % shorter: violated


def test_dynamic_limit_holds_on_every_slower_cycle(dynamic_run):
    quantity, limits, record, _ = dynamic_run
    for factor in (1.001, 1.01, 1.1, 1.5, 3.0, 10.0, 100.0):
        assert dynamic_peak(planned(factor * record["shortest_cycle_s"]), quantity) \
            <= limits[quantity], factor


def test_dynamic_peaks_at_the_planned_cycle(dynamic_run, expected_planned):
    _, _, record, _ = dynamic_run
    for q, value in expected_planned.items():
        assert record["at_planned"][f"peak_{KEYS[q]}"] == pytest.approx(value, rel=1e-8), q


@pytest.mark.parametrize("table", ["434-1", "545-1", "656-c"])
def test_check_limits_at_the_planned_cycle(table, kernels):
    """The one call a fit makes.  434-1's acceleration (so its torque) jumps at the knots and
    its largest |power| is negative; 545-1's largest |torque| is negative."""
    from pspb_codegen.design.limits import Limits, check_limits
    from pspb_codegen.design.planning import PlanSettings, load_reference, plan_builtin

    plan = plan_builtin(load_reference(PlanSettings()), table)
    expected = all_peaks(planned(1.0, table))
    just_above = Limits(**{q: 1.000001 * v for q, v in expected.items()})
    check = check_limits(plan, just_above)
    for q, value in expected.items():
        assert check.peaks.of(q) == pytest.approx(value, rel=1e-8), q
        assert check.margins[q] == pytest.approx(1e-6 * value, rel=1e-2), q
    assert check.feasible
    for q, value in expected.items():  # one limit just below its peak: infeasible
        assert not check_limits(plan, Limits(**{q: 0.999999 * value})).feasible, q


def test_search_finds_the_last_crossing_of_a_non_monotone_peak():
    """Synthetic peak 1/s² plus a bump above the limit at s ∈ (2.9, 3.1): the limit holds
    just above the 1/s² crossing (s = 1) but not on every slower cycle, so the answer is
    where the bump falls back below it, between 3 and 3.1."""
    from pspb_codegen.design.limits import search

    def peak(s: float) -> float:
        return 1.0 / s**2 + max(0.0, 1.5 * (1 - ((s - 3.0) / 0.1) ** 2))

    found = search(peak, 1.0, upper=10.0)
    assert found.factor == pytest.approx(brentq(lambda s: peak(s) - 1.0, 3.0, 3.1, xtol=1e-15),
                                         rel=1e-9)
    assert found.bracket[1] < 10.0 and found.evaluations > 2


# ---- the JSON schema and the printed summary --------------------------------------------------

def check_schema(limits: dict, record: dict) -> None:
    """The issue's schema, exactly; strict JSON (no NaN) was checked on reading."""
    assert set(record) == {"table", "limits", "shortest_cycle_s", "binding", "at_shortest",
                           "at_planned"}
    assert record["table"] == TABLE
    assert record["limits"] == {KEYS[q]: limits.get(q) for q in KEYS}
    assert record["binding"] in KEYS
    assert set(record["at_shortest"]) == PEAK_KEYS
    assert set(record["at_planned"]) == PEAK_KEYS | {"feasible"}
    assert record["at_shortest"]["cycle_s"] == record["shortest_cycle_s"]
    for value in (record["shortest_cycle_s"], *record["at_shortest"].values()):
        assert isinstance(value, float) and math.isfinite(value)


def test_json_schema_of_kinematic_runs(kinematic_run):
    check_schema(kinematic_run[1], kinematic_run[2])


def test_json_schema_of_dynamic_runs(dynamic_run):
    check_schema(dynamic_run[1], dynamic_run[2])


def test_printed_summary_names_the_binding_limit_and_the_margins(kinematic_run,
                                                                   expected_planned):
    binding, limits, record, stdout = kinematic_run
    assert f"binding limit: {binding} (--max-{binding}" in stdout
    assert f"shortest cycle: {record['shortest_cycle_s']:.6f} s" in stdout
    rows = {line.split(" (")[0]: line.split() for line in stdout.splitlines()
            if line.split(" (")[0] in KEYS}
    for q, value in limits.items():
        cells = rows[q]
        margin = float(cells[-2].replace(",", ""))
        assert margin == pytest.approx(value - expected_planned[q], rel=1e-5), q
        assert cells[-1] == f"({(value - expected_planned[q]) / value:+.1%})"
    assert "the planned cycle violates" in stdout


# ---- what "shortest" means when the peak torque is not monotone ----------------------------

def test_documentation_peak_torque_dips_below_its_slow_limit():
    """Why a torque limit is refused below the static gravity torque G = m g c sin(max θ):
    the peak torque of 656-1 falls below G around a 3 s cycle but tends back to G as the
    cycle slows, so a limit between the dip and G holds on a window of cycles, not on every
    slower one (docs/limits.md)."""
    gravity = MGC * math.sin(ind.exact_peaks(planned())[0, 1] * RAD)
    assert dynamic_peak(planned(3.0), "torque") < 0.85 * gravity
    assert dynamic_peak(planned(30.0), "torque") > 0.99 * gravity


def test_torque_below_the_static_gravity_torque_says_the_minimum(tmp_path):
    """In a fresh process, as a user runs it."""
    gravity = MGC * math.sin(ind.exact_peaks(planned())[0, 1] * RAD)
    out = tmp_path / "out" / "limits.json"
    result = run_cli("limits", "--table", TABLE, "--max-torque", "18", "--json", str(out))
    assert result.returncode == 2 and not out.parent.exists()
    assert f"the limit must exceed {gravity:.4f} N·m" in result.stderr
    assert len(result.stderr.splitlines()) == 1 and result.stdout == ""


def test_a_fresh_process_writes_what_the_in_process_run_wrote(tmp_path, kinematic_run):
    _, limits, record, stdout = kinematic_run
    path = tmp_path / "limits.json"
    result = run_cli("limits", "--table", TABLE, *limit_options(limits), "--json", str(path),
                     check=True)
    assert read_json(path) == record and result.stdout == stdout


# ---- bad input: one line, exit 2, nothing written -----------------------------------------

BAD = {
    "no limit": ([], "no limit given"),
    "zero": (["--max-torque", "0"], "--max-torque must be a positive finite number"),
    "negative": (["--max-velocity", "-5"], "--max-velocity must be a positive finite number"),
    "nan": (["--max-jerk", "nan"], "--max-jerk must be a positive finite number"),
    "infinite": (["--max-power", "inf"], "--max-power must be a positive finite number"),
    "unknown table": (["--table", "nope", "--max-jerk", "1"], "unknown table(s) nope"),
    "kernels without file": (["--max-jerk", "1", "--kernels", "{tmp}"],
                             "--kernels names the folder of the kernels of --file tables"),
    "bad toe-off": (["--max-jerk", "1", "--toe-off", "1.5"], "--toe-off must be a fraction"),
}


@pytest.mark.parametrize("case", list(BAD))
def test_bad_input_exits_2_in_one_line_and_writes_nothing(case, tmp_path):
    options, message = BAD[case]
    options = [o.replace("{tmp}", str(tmp_path)) for o in options]
    table = [] if "--table" in options else ["--table", TABLE]
    out = tmp_path / "out" / "limits.json"
    status, stdout, stderr = limits_cli(*table, *options, "--json", str(out))
    assert status == 2, stderr
    assert message in stderr and len(stderr.splitlines()) == 1 and stdout == ""
    assert not out.parent.exists()


def test_json_path_that_is_a_folder_is_refused(tmp_path):
    status, _, stderr = limits_cli("--table", TABLE, "--max-jerk", "1", "--json", str(tmp_path))
    assert status == 2 and "is a folder, not a file" in stderr


def test_a_table_from_a_file_with_its_kernels(user_kernel_dir):
    """767-s (degrees 7-6-7, an interior P) from the session's TOML, built with `build --out`;
    the expected peaks from an independent solve of the same TOML text."""
    toml = user_kernel_dir.parent / "user_tables.toml"
    spec = ind.toml_tables(toml.read_text("utf-8"))["767-s"]
    limits = {"velocity": 120.0, "jerk": 40000.0}
    path = user_kernel_dir.parent / "limits_767.json"
    status, _, stderr = limits_cli("--table", "767-s", "--file", str(toml), "--kernels",
                                   str(user_kernel_dir), *limit_options(limits), "--json",
                                   str(path))
    assert status == 0, stderr
    record, trajectory = read_json(path), planned(1.0, spec)
    factors = {q: (kinematic_peak(trajectory, KINEMATIC[q]) / v) ** (1 / KINEMATIC[q])
               for q, v in limits.items()}
    binding = max(factors, key=factors.get)
    assert record["binding"] == binding and record["table"] == "767-s"
    assert record["shortest_cycle_s"] == pytest.approx(factors[binding], rel=1e-9)
    assert record["at_planned"]["peak_torque_Nm"] == pytest.approx(
        dynamic_peak(trajectory, "torque"), rel=1e-8)


def test_a_file_table_may_not_take_a_builtin_name(tmp_path):
    """--file with a table named like a built-in one (whose kernel it would take)."""
    toml = tmp_path / "t.toml"
    toml.write_text('[[table]]\nname = "656-1"\n[[table.segment]]\ndegree = 3\n'
                    'start = ["P", "V"]\nend = ["P", "V"]\n', encoding="utf-8")
    status, _, stderr = limits_cli("--table", TABLE, "--file", str(toml), "--max-jerk", "1")
    assert status == 2 and "has the name of a built-in table" in stderr


def test_help_teaches_the_options_and_the_definition():
    out = io.StringIO()
    with contextlib.redirect_stdout(out), pytest.raises(SystemExit) as exit_:
        main(["limits", "--help"])
    assert exit_.value.code == 0
    for word in ("--max-velocity", "--max-torque-rate", "--max-power", "--file", "--kernels",
                 "--json", "--reference", "every slower cycle", "examples:", "docs/limits.md"):
        assert word in out.getvalue(), word
