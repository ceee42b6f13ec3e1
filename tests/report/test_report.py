"""Gait references, the metrics module and the reproduction report."""

from __future__ import annotations

import json
import math
import re

import numpy as np
import pytest
from conftest import SHARED, run_cli

import pspb_codegen
from pspb_codegen.gait import metrics
from pspb_codegen.gait.paper import PAPER_RESULTS
from pspb_codegen.gait.strides import (
    FourierReference,
    GaitDataError,
    Stride,
    builtin_stride,
    gait_plan,
    parse_stride_csv,
    read_stride_csv,
)
from pspb_codegen.report.analysis import ReportSettings, analyse
from pspb_codegen.report.prose import fmt, render_markdown
from pspb_codegen.report.records import metrics_record
from pspb_codegen.report.writing import write_report

OPENSIM = SHARED / "gait" / "opensim_subject01_walk1.csv"


# ---- metrics, against hand-computed values ---------------------------------

def test_error_metrics_by_hand():
    e = np.array([3.0, -4.0, 0.0, 1.0])
    assert metrics.rmse(e) == pytest.approx(math.sqrt(26 / 4))
    assert metrics.ade(e) == pytest.approx(math.sqrt(26) / 4)
    assert metrics.mae(e) == pytest.approx(2.0)
    assert metrics.max_error(e) == 4.0


def test_ade_is_rmse_over_sqrt_n():
    e = np.random.default_rng(0).normal(size=101)
    assert metrics.rmse(e) / metrics.ade(e) == pytest.approx(math.sqrt(101))


def test_documentation_papers_tables_have_rmse_over_ade_sqrt_101():
    """Documentation check only: a ratio of the paper's hard-coded numbers.

    It pins nothing we compute; it records why ADE is defined as RMSE/√N
    (every RMSE/ADE pair of the paper's Tables VIII-X has the ratio √101).
    """
    for quantities in PAPER_RESULTS.values():
        for rmse, ade in quantities.values():
            assert rmse / ade == pytest.approx(math.sqrt(101), rel=0.01)


def test_error_summary_per_column():
    actual = np.zeros((2, 4))
    reference = np.array([[1.0, 0, 0, 0], [1.0, 2.0, 0, 0]])
    summary = metrics.error_summary(actual, reference)
    assert summary["position"] == {"rmse": 1.0, "ade": pytest.approx(math.sqrt(2) / 2),
                                   "mae": 1.0, "max": 1.0}
    assert summary["velocity"]["max"] == 2.0 and summary["jerk"]["rmse"] == 0.0


def test_knot_jumps_are_right_minus_left_limits():
    knots = np.array([0.0, 2.0, 3.0])
    # segment 0: p = t**2 (at t=2: P 4, V 4, A 2, J 0); segment 1: 5 + 4 tau + 3 tau**2 + tau**3
    coeffs = np.array([[0.0, 0.0, 1.0, 0.0], [5.0, 4.0, 3.0, 1.0]])
    np.testing.assert_allclose(metrics.knot_jumps(coeffs, knots), [[1.0, 0.0, 4.0, 6.0]])


def test_integrated_squared_jerk_and_the_reports_exact_peaks_by_hand(kernels):
    knots = np.array([0.0, 2.0, 3.0, 4.0])
    coeffs = np.array([[0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0],    # J = 6 on [0, 2]: integral 72
                       [0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0],    # J = 24 tau on [0, 1]: 192
                       [0.0, 0.0, 0.0, 0.0, -2.5, 1.0, 0.0]])  # J = 60 tau**2 - 60 tau
    assert metrics.integrated_squared_jerk(coeffs[:2], knots[:3]) == pytest.approx(72 + 192)
    # what the report reads: the kernel's exact peaks; J's minimum -15 is inside segment 3
    peaks = kernels["656-1"].peaks(coeffs, knots)
    np.testing.assert_allclose(peaks[3], [-15.0, 24.0], rtol=1e-14)
    np.testing.assert_allclose(peaks[2], [-10.0, 12.0], rtol=1e-14)  # A = 6 t, 12 τ², 20 τ³ - 30 τ²


def test_windows_span_the_via_point():
    w = metrics.window_times(0.12)
    assert w[0] == pytest.approx(0.11) and w[-1] == pytest.approx(0.13) and len(w) == 21


# ---- the reference model ------------------------------------------------------

def test_fourier_reference_recovers_a_known_signal():
    duration = 1.2
    t = np.linspace(0, duration, 101)
    x = t / duration
    angle = 5 + 0.7 * (x - 0.5) + 10 * np.cos(2 * np.pi * x) - 3 * np.sin(6 * np.pi * x)
    ref = FourierReference.fit(Stride("synthetic", t, angle, None, "test"), harmonics=4)
    assert ref.residual_max < 1e-10
    assert ref.drift == pytest.approx(0.7)
    w1, w3 = 2 * np.pi / duration, 6 * np.pi / duration
    tt = np.array([0.1, 0.55])
    np.testing.assert_allclose(ref.derivative(tt, 1),
                               0.7 / duration - 10 * w1 * np.sin(w1 * tt)
                               - 3 * w3 * np.cos(w3 * tt), rtol=1e-9)
    np.testing.assert_allclose(ref.derivative(tt, 3),
                               10 * w1**3 * np.sin(w1 * tt) + 3 * w3**3 * np.cos(w3 * tt),
                               rtol=1e-9)
    scaled = ref.scaled(1.0)
    np.testing.assert_allclose(scaled.derivative(tt / duration, 2),
                               ref.derivative(tt, 2) * duration**2, rtol=1e-9)


def test_shipped_strides_and_their_fit():
    winter = builtin_stride("winter")
    assert winter.duration == pytest.approx(0.98712) and winter.toe_off == 0.609
    csu = builtin_stride("csu")
    assert csu.toe_off == 0.653 and len(csu.time) == 101
    ref = FourierReference.fit(winter)
    assert ref.residual_rms < 0.05  # degrees, 8 harmonics


def test_gait_plan_puts_via_points_at_20_and_80_percent_of_each_phase():
    np.testing.assert_allclose(gait_plan(1.0, 0.6), [0, 0.12, 0.48, 0.6, 0.68, 0.92, 1.0])


# ---- the CSV loader -----------------------------------------------------------

def hip(i: int, rows: int = 101) -> float:
    """A stride-like hip angle in degrees: back where it started after ``rows`` samples."""
    return 10 + 20 * math.sin(2 * math.pi * i / (rows - 1))


def csv_text(rows=101, header="time_s,hip_flexion_deg",
             make=lambda i: f"{i * 0.01},{hip(i):.4f}"):
    return header + "\n" + "\n".join(make(i) for i in range(rows)) + "\n"


@pytest.mark.parametrize(("text", "kwargs", "message"), [
    (csv_text(header="t,angle"), {}, "no time column"),
    (csv_text(header="time_s,a,b", make=lambda i: f"{i},{i},{i}"), {},
     r"several angle columns \(a, b\): choose one with --column"),
    (csv_text(), {"column": "knee"}, "no column 'knee'"),
    (csv_text(make=lambda i: f"{i * 0.01},{'nan' if i == 7 else i}"), {},
     "line 9: column 'hip_flexion_deg' is not finite"),
    (csv_text(make=lambda i: f"{0.5 if i == 5 else i * 0.01},{i}"), {},
     "time is not strictly increasing"),
    (csv_text(rows=10), {}, "only 10 samples; at least 20"),
    (csv_text(make=lambda i: f"{i * 0.01},x{i}"), {}, "'x0' is not a number"),
    (csv_text(header="percent_cycle,hip_flexion_deg"), {}, "--cycle-duration"),
    (csv_text(header="time_s", make=lambda i: f"{i * 0.01}"), {}, "no angle column"),
    (csv_text(), {"cycle_duration": 1.0}, "--cycle-duration is only for files"),
    # issue 14: one stride, in degrees, every row the header's width
    (csv_text(make=lambda i: f"{i * 0.01},{hip(i)}" + (",3" if i == 7 else "")), {},
     "line 9: 3 field.s., the header has 2"),
    (csv_text(make=lambda i: f"{i * 0.01}" if i == 50 else f"{i * 0.01},{hip(i)}"), {},
     "line 52: 1 field.s., the header has 2"),
    (csv_text(rows=30, make=lambda i: f"{i * 0.01},{hip(i)}"), {},
     "the recording lasts 0.29 s, shorter than one walking stride; a stride, heel strike to "
     "heel strike, lasts 0.4–6 s: give exactly one stride"),
    (csv_text(make=lambda i: f"{i * 0.1},{hip(i)}"), {},
     r"the recording lasts 10 s, longer than one walking stride \(is time in seconds\?\)"),
    (csv_text(make=lambda i: f"{i * 0.01},{hip(i) + 0.15 * i}"), {},
     r"the recording ends \+15.0° from where it starts \(10.0° at 0 s, 25.0° at 1 s\); one "
     "stride, heel strike to heel strike, returns within 5° of its start"),
    (csv_text(make=lambda i: f"{i * 0.01},{math.radians(hip(i))}"), {},
     r"column 'hip_flexion_deg' spans only 0.698 \(from -0.175 to 0.524\), too little for a "
     "hip in degrees: if the values are radians, pass --units rad"),
    (csv_text(), {"units": "rad"},
     r"spans 40 \(from -10 to 30\), more than a hip moves in radians: if the values are "
     "degrees, drop --units rad"),
    (csv_text(header="percent_cycle,hip_flexion_deg", make=lambda i: f"{i / 2},{hip(i)}"),
     {"cycle_duration": 1.0}, "column 'percent_cycle' runs from 0 to 50; one stride runs "
     "from 0 to 100 % of the cycle"),
])
def test_bad_csv_gives_its_error(text, kwargs, message):
    with pytest.raises(GaitDataError, match=message) as info:
        parse_stride_csv(text, "subject.csv", **kwargs)
    assert str(info.value).startswith("subject.csv: ")


def test_percent_column_with_cycle_duration():
    stride = parse_stride_csv(csv_text(header="percent_cycle,hip_flexion_deg",
                                       make=lambda i: f"{i},{hip(i)}"), "p.csv",
                              cycle_duration=1.45)
    assert stride.duration == pytest.approx(1.45)


def test_radians_with_units_rad_are_the_same_stride_in_degrees():
    degrees = parse_stride_csv(csv_text(make=lambda i: f"{i * 0.01},{hip(i)!r}"), "d.csv")
    radians = parse_stride_csv(csv_text(make=lambda i: f"{i * 0.01},{math.radians(hip(i))!r}"),
                               "r.csv", units="rad")
    np.testing.assert_allclose(radians.angle, degrees.angle, rtol=1e-13)
    np.testing.assert_allclose([hip(i) for i in range(101)], degrees.angle, rtol=0)


def test_prose_never_says_none_or_nan(kernels, tmp_path):
    """A CSV stride has no recorded toe-off: the report says so in words."""
    stride = tmp_path / "walk.csv"
    stride.write_text(csv_text(make=lambda i: f"{i * 0.011},{hip(i)}"))
    analysis = analyse(ReportSettings(reference=str(stride), timing="data", tables=("656-1",)))
    text = render_markdown(analysis)
    assert "records no toe-off" in text and "`--toe-off`" in text
    for word in ("None", "nan", "NaN", "inf"):
        assert not re.search(rf"\b{word}\b", text), word
    # docs/ is not installed: no links to it, and every mention says where it is.
    assert "](docs/" not in text
    assert text.count("docs/") == len(re.findall(r"docs/\w+\.md in the source repository", text))
    assert "project documentation, *Hip dynamics*" in text
    assert fmt(math.nan) == "—" and fmt(math.inf) == "—" and fmt(0.0) == "0"


def test_unreadable_file(tmp_path):
    with pytest.raises(GaitDataError, match="cannot read the file"):
        read_stride_csv(tmp_path / "missing.csv")


def test_bad_csv_through_the_cli_exits_2(tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text(csv_text(rows=5))
    result = run_cli("report", "--reference", str(bad), "--out", str(tmp_path / "out"))
    assert result.returncode == 2 and "only 5 samples" in result.stderr
    assert "Traceback" not in result.stderr and not (tmp_path / "out").exists()
    unknown = run_cli("report", "--tables", "nope", "--out", str(tmp_path / "out"))
    assert unknown.returncode == 2 and "unknown table(s) nope" in unknown.stderr


# ---- the report ---------------------------------------------------------------

@pytest.fixture(scope="module")
def winter_report(kernels):
    return analyse(ReportSettings(reference="winter", timing="paper"))


def test_report_metrics_json_structure(winter_report, tmp_path):
    written = write_report(winter_report, tmp_path)
    names = {p.name for p in written}
    assert {"report.md", "metrics.json", "position.png", "velocity.png", "acceleration.png",
            "jerk.png", "via_point_rmse.png"} <= names
    for png in tmp_path.glob("*.png"):
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 20_000
    data = json.loads((tmp_path / "metrics.json").read_text())
    assert data["reference"]["name"] == "winter"
    assert set(data["tables"]) == set(pspb_codegen.tables())
    for result in data["tables"].values():
        for q in metrics.QUANTITIES:
            assert set(result[q]) == {"rmse", "ade", "mae", "max"}
            assert len(result["knot_jumps"][q]) == 5
        assert len(result["via_points"]) == 5
    assert "What differs from the paper" in (tmp_path / "report.md").read_text()


def test_documentation_report_prints_the_papers_545_1_figure(winter_report):
    """Documentation check only: the paper's 10.9089° (a constant the report prints, as the
    paper prints it).

    Our own figures are pinned in test_pinned_report.py.
    """
    assert "10.9089" in render_markdown(winter_report)


def test_continuity_findings(winter_report):
    tables = metrics_record(winter_report)["tables"]
    via = [0, 1, 3, 4]  # interior knots that are via points (2 is toe-off)
    acceleration_scale = max(abs(r["acceleration"]["max"]) for r in tables.values())
    for name in ("656-1", "656-2"):
        jumps = np.abs(np.array(tables[name]["knot_jumps"]["acceleration"])[via])
        assert (jumps < 1e-9 * acceleration_scale).all(), (name, jumps)
    for name in ("434-1", "434-2", "545-1", "545-2"):
        jumps = np.abs(np.array(tables[name]["knot_jumps"]["acceleration"])[via])
        assert jumps.max() > 100, (name, jumps)  # deg/s²
    # Position and velocity are pinned on both sides everywhere: no jumps.
    for result in tables.values():
        assert np.abs(result["knot_jumps"]["position"]).max() < 1e-9
        assert np.abs(result["knot_jumps"]["velocity"]).max() < 1e-9


def test_via_point_accuracy_is_consistent_with_the_samples(winter_report):
    # At a knot the trajectory interpolates the reference, so errors in a window
    # around it are far below the errors over the whole cycle.
    for result in metrics_record(winter_report)["tables"].values():
        assert max(v["position"] for v in result["via_points"]) < result["position"]["max"]


@pytest.mark.parametrize("settings", [
    ReportSettings(reference="csu", timing="data"),
    ReportSettings(reference="winter", timing="data", tables=("656-1",)),
])
def test_report_runs_on_both_shipped_strides(settings, kernels):
    report = metrics_record(analyse(settings))
    ref = report["reference"]
    assert ref["cycle_duration_s"] == pytest.approx(ref["stride_duration_s"])
    assert ref["toe_off_fraction"] == ref["data_toe_off_fraction"]
    for result in report["tables"].values():
        assert 0 < result["position"]["rmse"] < 5


@pytest.mark.skipif(not OPENSIM.exists(), reason="shared/gait is not beside the repository")
def test_report_on_the_opensim_stride_through_the_cli(tmp_path):
    out = tmp_path / "opensim"
    result = run_cli("report", "--reference", str(OPENSIM), "--timing", "data", "--toe-off",
                     "0.641", "--tables", "434-1", "656-1", "--out", str(out))
    assert result.returncode == 0, result.stderr
    data = json.loads((out / "metrics.json").read_text())
    assert data["reference"]["stride_duration_s"] == pytest.approx(1.234, abs=1e-3)
    assert data["reference"]["toe_off_fraction"] == 0.641
    assert set(data["tables"]) == {"434-1", "656-1"}


def test_default_report_shows_the_wirtinger_verdicts_and_the_ties(winter_report, tmp_path):
    # Expected values written out from the paper's Tables VIII-IX (literals, not the
    # product's PAPER_RESULTS) and the paper timing's longest segment, 0.48 - 0.12 s.
    published = {"434-1": (0.4574, 0.2141), "434-2": (0.0172, 0.2141),
                 "545-1": (10.9089, 3.1170), "545-2": (0.1242, 0.5167),
                 "656-1": (0.6153, 0.0022), "656-2": (0.3128, 0.0022)}
    bound = 0.36 / math.pi
    write_report(winter_report, tmp_path)
    checks = json.loads((tmp_path / "metrics.json").read_text())["paper_checks"]
    for name, (p, v) in published.items():
        row = checks["wirtinger"][name]
        assert row["paper_ratio_s"] == pytest.approx(p / v, rel=1e-12)
        assert row["bound_s"] == pytest.approx(bound, rel=1e-12)
        assert row["consistent"] is (name == "434-2")
    for name, row in checks["ours"].items():
        assert row["ratio_s"] <= row["bound_s"] * (1 + 1e-4), name
    signed = checks["signed_sum"]
    for a, b in (("434-1", "434-2"), ("656-1", "656-2")):
        va, vb = signed[a]["velocity"]["sum_rmse"], signed[b]["velocity"]["sum_rmse"]
        assert va == pytest.approx(vb, rel=1e-7)
    assert signed["545-1"]["velocity"]["sum_rmse"] != pytest.approx(
        signed["545-2"]["velocity"]["sum_rmse"], rel=0.1)
    text = (tmp_path / "report.md").read_text()
    assert "## What the paper's numbers can be" in text
    assert "5 of the 6 published tables break the bound" in text and "consistent: 434-2" in text
    assert "434-1 0.11774 and 434-2 0.11774 deg/s tie" in text
