"""What `report` writes, against values computed by routes that share no code with it.

The report runs once per module through the CLI (``report --out DIR``); the
expected values come from ``independent.py``: the stride CSV, a plain
least-squares Fourier fit, a dense numpy solve of each table's constraint
system read from the preset TOML, and the metric definitions of
docs/reference.md.  Nothing from ``pspb_codegen`` is imported here.
"""

from __future__ import annotations

import json
import math
import re

import independent as ind
import independent_dynamics as dyn
import numpy as np
import pytest
from conftest import run_cli

TABLES = list(ind.preset_tables())
#: Position RMSE (deg) of every table on Winter's stride with the paper's timing: a
#: property of the data, the plan and the metric.  The tolerance (1e-5 relative) is
#: far inside what a 1 % timing error changes (at least 0.57 %, see
#: test_pinned_figures_detect_a_one_percent_timing_error).
WINTER_POSITION_RMSE = {
    "434-1": 1.023021, "434-2": 1.022883, "545-1": 1.520285, "545-2": 0.6425004,
    "656-1": 0.7221224, "656-2": 0.7221222, "434-c": 1.895106, "545-c": 0.7429978,
    "656-c": 2.473381, "cubic-c2": 1.773820,
}
PINNED_REL = 1e-5
#: Second run: another stride, its own timing, fewer harmonics.
CSU_TABLES = ("434-1", "545-2", "656-c")


@pytest.fixture(scope="module")
def winter(tmp_path_factory):
    out = tmp_path_factory.mktemp("report_winter")
    run_cli("report", "--out", str(out), check=True)
    return json.loads((out / "metrics.json").read_text()), (out / "report.md").read_text()


@pytest.fixture(scope="module")
def csu(tmp_path_factory):
    out = tmp_path_factory.mktemp("report_csu")
    run_cli("report", "--reference", "csu", "--timing", "data", "--harmonics", "6",
            "--tables", *CSU_TABLES, "--out", str(out), check=True)
    return json.loads((out / "metrics.json").read_text())


@pytest.fixture(scope="module")
def expected_winter():
    out = {}
    for name in TABLES:
        trajectory, reference, _ = ind.plan(name)
        out[name] = (trajectory, reference, ind.table_metrics(trajectory, reference))
    return out


def assert_scores(actual: dict, expected: dict, rel: float = 1e-9) -> None:
    for q in ind.QUANTITIES:
        for metric in ("rmse", "ade", "mae", "max"):
            assert actual[q][metric] == pytest.approx(expected[q][metric], rel=rel), (q, metric)


def assert_table(actual: dict, expected: dict) -> None:
    assert_scores(actual, expected)
    for got, want in zip(actual["via_points"], expected["via_points"], strict=True):
        for q in ind.QUANTITIES:  # small errors near the knots: relative 1e-7
            assert got[q] == pytest.approx(want[q], rel=1e-7), q
    for r, q in enumerate(ind.QUANTITIES):
        scale = expected[q]["max"]  # jumps that vanish are rounding-sized
        np.testing.assert_allclose(actual["knot_jumps"][q], expected["knot_jumps"][q],
                                   rtol=1e-9, atol=1e-11 * scale, err_msg=str(r))
    np.testing.assert_allclose(actual["position_error_share_by_segment"],
                               expected["position_error_share_by_segment"], rtol=0, atol=1e-12)
    for key in ("integrated_squared_jerk_deg2_per_s5", "peak_jerk_deg_per_s3"):
        assert actual[key] == pytest.approx(expected[key], rel=1e-8), key
    for q in ind.QUANTITIES:  # the exact peaks, to 1e-9 of each derivative's range
        span = expected["peaks"][q]["max"] - expected["peaks"][q]["min"]
        for side in ("min", "max"):
            assert actual["peaks"][q][side] == pytest.approx(
                expected["peaks"][q][side], rel=0, abs=1e-9 * span), (q, side)


@pytest.mark.parametrize("name", TABLES)
def test_winter_metrics_match_an_independent_solve(name, winter, expected_winter):
    """P, V, A, J scores, via-point windows, knot jumps, error shares and jerk of each table."""
    assert_table(winter[0]["tables"][name], expected_winter[name][2])


def test_csu_metrics_with_data_timing_and_six_harmonics(csu):
    assert set(csu["tables"]) == set(CSU_TABLES)
    reference = csu["reference"]
    time, _, toe_off = ind.stride("csu")
    assert reference["cycle_duration_s"] == pytest.approx(time[-1], rel=1e-12)
    np.testing.assert_allclose(reference["knots_s"], ind.gait_knots(time[-1], toe_off),
                               rtol=1e-12)
    for name in CSU_TABLES:
        trajectory, model, _ = ind.plan(name, "csu", "data", harmonics=6)
        assert_table(csu["tables"][name], ind.table_metrics(trajectory, model))


def test_reference_description_matches_the_data(winter):
    reference = winter[0]["reference"]
    time, angle, toe_off = ind.stride("winter")
    fit = ind.Fourier.fit(time, angle)
    residual = angle - fit(time)
    assert reference["stride_duration_s"] == pytest.approx(time[-1], rel=1e-12)
    assert reference["data_toe_off_fraction"] == toe_off
    assert (reference["cycle_duration_s"], reference["toe_off_fraction"]) == (1.0, 0.6)
    np.testing.assert_allclose(reference["knots_s"], ind.gait_knots(1.0, 0.6), rtol=1e-12)
    assert reference["drift_deg"] == pytest.approx(fit.drift, rel=1e-9)
    assert reference["fit_residual_rms_deg"] == pytest.approx(
        math.sqrt(np.mean(residual**2)), rel=1e-8)
    assert reference["fit_residual_max_deg"] == pytest.approx(np.abs(residual).max(), rel=1e-8)
    assert reference["end_minus_start_deg"] == pytest.approx(angle[-1] - angle[0], abs=1e-12)
    assert (reference["harmonics"], reference["samples"]) == (8, 101)


def test_continuity_classes_follow_the_tables_constraints(winter):
    """Which orders both sides of each knot pin, read off the preset TOML."""
    for name, spec in ind.preset_tables().items():
        segments = spec["segments"]
        for entry in winter[0]["tables"][name]["continuity"]:
            k = entry["knot"]
            coupled = set(spec["couplings"].get(k, [])) if k < len(segments) else set()
            left = {o for at, o in segments[k - 1][1] if at == 1} | coupled
            right = {o for at, o in segments[k % len(segments)][1] if at == 0} | coupled
            letters = "PVAJS"
            assert entry["both"] == [letters[o] for o in sorted(left & right)]
            assert entry["left_only"] == [letters[o] for o in sorted(left - right)]
            assert entry["right_only"] == [letters[o] for o in sorted(right - left)]
            both = left & right
            assert entry["class"] == next(n for n in range(-1, 6) if n + 1 not in both)


@pytest.mark.parametrize("name", TABLES)
def test_winter_dynamics_match_an_independent_integration(name, winter, expected_winter):
    """The report's motion-mode torque and default-PD tracking (zero damping, pitch 0)."""
    trajectory, reference, _ = expected_winter[name]
    dynamics = winter[0]["tables"][name]["dynamics"]
    for mode in ("motion", "pd"):
        case = dyn.Case(mode=mode)
        result = dyn.expected(trajectory, case)
        dyn.check_summary(dynamics[mode], result.summary, trajectory, case)
    error = result.grid_angle - reference(result.grid_t)  # the PD run
    assert dynamics["pd"]["position_rmse_vs_reference_deg"] == pytest.approx(
        math.sqrt(np.mean(error**2)), rel=1e-8)


# ---- pinned figures ---------------------------------------------------------------------

def test_winter_position_rmse_is_pinned(winter, expected_winter):
    for name, value in WINTER_POSITION_RMSE.items():
        assert winter[0]["tables"][name]["position"]["rmse"] == pytest.approx(
            value, rel=PINNED_REL), name
        assert expected_winter[name][2]["position"]["rmse"] == pytest.approx(
            value, rel=PINNED_REL), name


@pytest.mark.parametrize("stretch", [0.01, -0.01])
def test_pinned_figures_detect_a_one_percent_timing_error(stretch, expected_winter):
    """Scored against the reference at 1 % stretched times, every pinned figure fails."""
    for name, value in WINTER_POSITION_RMSE.items():
        trajectory, reference, _ = expected_winter[name]
        stretched = ind.table_metrics(trajectory, reference, stretch)["position"]["rmse"]
        assert abs(stretched / value - 1) > 100 * PINNED_REL, (name, stretched)


# ---- report.md prints the same numbers ---------------------------------------------------

def numbers(cell: str) -> float:
    return float(cell.replace(",", "").strip())


def test_report_md_peak_columns_print_the_independent_peaks(winter, expected_winter):
    text = winter[1].split("## Exact peaks", 1)[1].split("\n## ", 1)[0]
    rows = {cells[0]: cells[1:] for line in text.splitlines() if line.startswith("| ")
            for cells in [[c.strip() for c in line.strip("|").split("|")]]}
    assert list(rows["table"]) == [f"{q} ({u})" for q, u in zip(
        ind.QUANTITIES, ("deg", "deg/s", "deg/s²", "deg/s³"), strict=True)]
    for name in TABLES:
        expected = expected_winter[name][2]["peaks"]
        for q, cell in zip(ind.QUANTITIES, rows[name], strict=True):
            low, high = (numbers(part) for part in cell.split("…"))
            for printed, side in ((low, "min"), (high, "max")):  # 4 significant digits
                assert printed == pytest.approx(expected[q][side], rel=1e-3, abs=6e-5), (
                    name, q, side)


def test_report_md_tables_print_the_independent_values(winter, expected_winter):
    text = winter[1]
    lines = [line for line in text.splitlines() if line.startswith("|")]
    header = next(line for line in lines if "RMSE (ours)" in line)
    columns = [c.strip() for c in header.strip("|").split("|")]
    wanted = {"RMSE (ours)": "rmse", "ADE (ours)": "ade", "MAE": "mae", "max": "max"}
    seen = 0
    for line in lines:
        cells = [c.strip() for c in line.strip("|").split("|")]
        if len(cells) != len(columns) or cells[0] not in expected_winter:
            continue
        quantity = re.match(r"\w+", cells[1]).group(0)
        if quantity not in ind.QUANTITIES:
            continue
        expected = expected_winter[cells[0]][2][quantity]
        for column, metric in wanted.items():
            printed = numbers(cells[columns.index(column)])
            # printed with 3-4 significant digits
            assert printed == pytest.approx(expected[metric], rel=2e-3, abs=1e-6), (
                cells[0], quantity, column)
        seen += 1
    assert seen == 4 * len(TABLES)
    time, angle, _ = ind.stride("winter")
    fit = ind.Fourier.fit(time, angle)
    printed = re.search(r"fit residual against the recorded samples ([\d.]+)° RMS", text)
    rms = math.sqrt(np.mean((angle - fit(time)) ** 2))
    assert printed and float(printed.group(1)) == pytest.approx(rms, abs=5e-5)
