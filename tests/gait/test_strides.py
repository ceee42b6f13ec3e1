"""Reading a stride (issue: a newcomer's trial): one stride per file, slow strides, CSV dialects.

Expected values are computed here, independently of the product: files are
written with the ``csv`` module and plain string formatting, knot times by
hand, and the concatenated strides are the shipped samples repeated with their
times continued.
"""

from __future__ import annotations

import csv
import io
import math
from importlib import resources
from pathlib import Path

import numpy as np
import pytest
from conftest import SHARED, run_cli

from pspb_codegen.gait.strides import (
    GaitDataError,
    builtin_stride,
    builtin_strides,
    gait_plan,
    parse_stride_csv,
    read_stride_csv,
)

REFERENCE = resources.files("pspb_codegen.gait.reference")
#: The shipped single strides (two in the package, one for tests only).
SINGLE = {
    "winter": REFERENCE.joinpath("winter_tableA1.csv"),
    "csu": REFERENCE.joinpath("csu_hbm_subject7.csv"),
    "opensim": SHARED / "gait" / "opensim_subject01_walk1.csv",
}
#: Their durations (the last time_s of each file), s.
DURATIONS = {"winter": 0.98712, "csu": 1.20325, "opensim": 1.23405}


def shipped_rows(name: str) -> tuple[list[str], list[list[str]]]:
    rows = list(csv.reader(io.StringIO(SINGLE[name].read_text(encoding="utf-8"))))
    return rows[0], rows[1:]


def repeated(name: str, copies: int) -> str:
    """The shipped stride ``copies`` times, times (and percent) continued, as CSV text.

    Each copy after the first drops its first row: it is the previous copy's last.
    """
    header, body = shipped_rows(name)
    t_col, p_col = header.index("time_s"), header.index("percent_cycle")
    duration = float(body[-1][t_col])
    out = [header]
    for copy in range(copies):
        for row in body[1 if copy else 0:]:
            row = list(row)
            row[t_col] = f"{float(row[t_col]) + copy * duration:.5f}"
            row[p_col] = f"{float(row[p_col]) + copy * 100:g}"
            out.append(row)
    text = io.StringIO()
    csv.writer(text, lineterminator="\n").writerows(out)
    return text.getvalue()


def sine_stride(duration: float, rows: int = 101, *, header: str = "time_s,hip_flexion_deg",
                sep: str = ",", decimal: str = ".", oscillations: int = 1) -> str:
    """A stride-like hip angle, ``oscillations`` full sines over ``duration`` seconds."""
    lines = [header]
    for i in range(rows):
        t = duration * i / (rows - 1)
        angle = 10 + 20 * math.sin(2 * math.pi * oscillations * i / (rows - 1))
        lines.append(f"{t:.6f}".replace(".", decimal) + sep
                     + f"{angle:.6f}".replace(".", decimal))
    return "\n".join(lines) + "\n"


# ---- item 1: one stride per file ---------------------------------------------------------

@pytest.mark.parametrize("name", sorted(SINGLE))
@pytest.mark.parametrize("copies", [2, 3])
def test_several_strides_in_one_file_are_refused_naming_how_many(name, copies):
    with pytest.raises(GaitDataError) as info:
        parse_stride_csv(repeated(name, copies), f"{name}_x{copies}.csv")
    message = str(info.value)
    total = copies * DURATIONS[name]
    assert message.startswith(f"{name}_x{copies}.csv: the recording holds {copies} strides, "
                              "not one")
    assert f"in {total:.3g} s" in message and f"{total / copies:.3g} s each" in message
    assert "python -m pspb_codegen gait --recording FILE" in message
    assert "docs/gait.md" in message and "\n" not in message


@pytest.mark.parametrize(("raw", "column", "start", "end"), [
    ("csu_hbm_subject7_raw.csv", "hip_flexion_deg_leg2d_ref", 7.2, 9.61),
    ("opensim_subject01_walk1_raw.csv", "hip_flexion_r_deg", 0.6182, 3.09),
])
def test_two_recorded_strides_are_refused(raw, column, start, end):
    """Two real consecutive strides (heel strikes from PROVENANCE.md, the next one a
    stride later), not copies of one: still two strides."""
    with (SHARED / "gait" / raw).open(encoding="utf-8") as f:
        rows = [r for r in csv.DictReader(f) if start <= float(r["time_s"]) <= end
                and r[column] not in ("", "nan", "NaN")]
    text = "time_s,hip\n" + "".join(f"{r['time_s']},{r[column]}\n" for r in rows)
    with pytest.raises(GaitDataError, match=r"the recording holds 2 strides, not one"):
        parse_stride_csv(text, raw)


@pytest.mark.parametrize("name", sorted(SINGLE))
def test_the_shipped_single_strides_are_accepted(name):
    path = SINGLE[name]
    stride = read_stride_csv(path if isinstance(path, Path) else Path(str(path)))
    header, body = shipped_rows(name)
    assert stride.duration == pytest.approx(DURATIONS[name], abs=1e-12)
    np.testing.assert_array_equal(stride.angle, [float(r[header.index("hip_flexion_deg")])
                                                 for r in body])
    assert repeated(name, 1) == SINGLE[name].read_text(encoding="utf-8").replace("\r\n", "\n")


def test_a_stride_whose_second_harmonic_dominates_is_still_one_stride():
    """An ankle-like curve (Winter's ankle: 2nd harmonic 10.1°, 1st 7.5°) is one stride."""
    def ankle(x: float) -> float:
        return 7.5 * math.sin(2 * math.pi * x) + 10 * math.sin(4 * math.pi * x + 1)

    text = "time_s,ankle_deg\n" + "".join(f"{i / 100:.2f},{ankle(i / 100):.5f}\n"
                                          for i in range(101))
    assert parse_stride_csv(text, "ankle.csv").duration == pytest.approx(1.0)


def test_two_strides_through_the_cli_exit_2_in_one_line(tmp_path):
    two = tmp_path / "two.csv"
    two.write_text(repeated("opensim", 2), encoding="utf-8")
    result = run_cli("report", "--reference", str(two), "--out", str(tmp_path / "out"))
    assert result.returncode == 2 and "Traceback" not in result.stderr
    assert result.stderr.startswith(f"error: {two.as_posix()}: the recording holds 2 strides")
    assert result.stderr.count("\n") == 1 and not (tmp_path / "out").exists()


# ---- item 2: slow strides ----------------------------------------------------------------

@pytest.mark.parametrize("duration", [3.5, 5.0, 6.0])
def test_slow_exoskeleton_strides_up_to_6_s_are_accepted(duration):
    assert parse_stride_csv(sine_stride(duration), "slow.csv").duration == pytest.approx(duration)


def test_beyond_6_s_is_refused_and_two_slow_strides_still_are():
    with pytest.raises(GaitDataError, match=r"lasts 7 s, longer than one walking stride \(is "
                       r"time in seconds\?\); a stride, heel strike to heel strike, lasts "
                       "0.4–6 s"):
        parse_stride_csv(sine_stride(7.0), "long.csv")
    with pytest.raises(GaitDataError, match="holds 2 strides, not one"):
        parse_stride_csv(sine_stride(5.0, 201, oscillations=2), "two_slow.csv")


# ---- item 3: CSV dialects ----------------------------------------------------------------

def test_a_utf8_bom_is_read_like_no_bom(tmp_path):
    plain = sine_stride(1.0, header="time,angle")
    bom = tmp_path / "excel.csv"
    bom.write_bytes(b"\xef\xbb\xbf" + plain.encode("utf-8"))
    stride = read_stride_csv(bom)
    assert stride.duration == pytest.approx(1.0)
    np.testing.assert_allclose(stride.angle[25], 30.0, atol=1e-6)
    # The shipped layout (percent first): the BOM must not hide the percent column.
    shipped = tmp_path / "shipped.csv"
    shipped.write_bytes(b"\xef\xbb\xbf" + repeated("winter", 1).encode("utf-8"))
    assert read_stride_csv(shipped).duration == pytest.approx(DURATIONS["winter"])
    assert parse_stride_csv("\ufeff" + plain, "text.csv").duration == pytest.approx(1.0)


@pytest.mark.parametrize(("sep", "decimal"), [("\t", "."), (";", "."), (";", ",")])
def test_tab_and_semicolon_separated_files(sep, decimal):
    text = sine_stride(1.2, header=f"time_s{sep}hip_flexion_deg", sep=sep, decimal=decimal)
    stride = parse_stride_csv(text, "lab.csv")
    assert stride.duration == pytest.approx(1.2)
    np.testing.assert_allclose(stride.angle[25], 30.0, atol=1e-6)


@pytest.mark.parametrize("header", ["Time,Angle", "TIME_S,Hip", "Time_s,HIP_FLEXION_DEG"])
def test_header_names_in_any_case(header):
    assert parse_stride_csv(sine_stride(1.0, header=header), "c.csv").duration == \
        pytest.approx(1.0)


def test_percent_and_column_names_in_any_case():
    text = "Percent_Cycle,Hip_Flexion_Deg,Knee_Deg\n" + "\n".join(
        f"{i},{10 + 20 * math.sin(2 * math.pi * i / 100):.5f},{i % 7}" for i in range(101))
    stride = parse_stride_csv(text, "p.csv", column="hip_flexion_deg", cycle_duration=1.1)
    assert stride.duration == pytest.approx(1.1)
    default = parse_stride_csv(text, "p.csv", cycle_duration=1.1)  # hip_flexion_deg, any case
    np.testing.assert_array_equal(default.angle, stride.angle)


@pytest.mark.parametrize("text", [
    sine_stride(1.0, header="t|angle", sep="|"),
    sine_stride(1.0, header="seconds,angle"),
])
def test_no_time_column_says_what_is_accepted(text):
    with pytest.raises(GaitDataError) as info:
        parse_stride_csv(text, "odd.csv")
    message = str(info.value)
    for accepted in ("time_s", "time", "percent_cycle", "percent", "--cycle-duration",
                     "any case", "commas, tabs or semicolons"):
        assert accepted in message, accepted
    assert "\n" not in message


def test_headers_equal_but_for_case_are_refused():
    with pytest.raises(GaitDataError, match="two columns are named 'Hip' and 'hip'"):
        parse_stride_csv("time,Hip,hip\n" + "\n".join(f"{i / 100},{i},{i}" for i in range(30)),
                         "dup.csv")


# ---- item 4: built-in names in any case --------------------------------------------------

@pytest.mark.parametrize(("given", "name"), [("CSU", "csu"), ("Winter", "winter"),
                                             ("WINTER", "winter")])
def test_builtin_stride_names_in_any_case(given, name):
    stride = builtin_stride(given)
    assert stride.name == name and set(builtin_strides()) == {"winter", "csu"}
    _, body = shipped_rows(name)
    np.testing.assert_array_equal(stride.angle, [float(r[2]) for r in body])
    with pytest.raises(GaitDataError, match="no built-in stride 'nope'; known: winter, csu"):
        builtin_stride("nope")


# ---- item 5: any number of segments per phase --------------------------------------------

@pytest.mark.parametrize(("segments", "stance", "swing"), [
    (1, [], []),
    (2, [0.3], [0.8]),
    (3, [0.12, 0.48], [0.68, 0.92]),
    (4, [0.12, 0.3, 0.48], [0.68, 0.8, 0.92]),
    (5, [0.12, 0.24, 0.36, 0.48], [0.68, 0.76, 0.84, 0.92]),
])
def test_gait_plan_places_n_minus_1_via_points_per_phase(segments, stance, swing):
    knots = gait_plan(1.0, 0.6, segments)
    np.testing.assert_allclose(knots, [0.0, *stance, 0.6, *swing, 1.0], rtol=0, atol=1e-15)
    assert knots[segments] == 0.6 and len(knots) == 2 * segments + 1


def test_three_segments_keep_the_papers_knots_exactly():
    """Bit for bit what the plan always gave: 20 % and 80 % of each phase."""
    for duration, toe in ((1.0, 0.6), (0.98712, 0.609), (1.20325, 0.653)):
        split, swing = toe * duration, duration - toe * duration
        expected = [0.0, 0.2 * split, 0.8 * split, split, split + 0.2 * swing,
                    split + 0.8 * swing, duration]
        assert gait_plan(duration, toe).tolist() == expected
        assert gait_plan(duration, toe, 3).tolist() == expected


@pytest.mark.parametrize("segments", [0, -1, 2.5, True])
def test_gait_plan_refuses_a_bad_segment_count(segments):
    with pytest.raises(ValueError, match="segments per phase must be a whole number, at least 1"):
        gait_plan(1.0, 0.6, segments)
