"""``dynamics`` end to end: what it writes, and every refusal (exit 2, one line, nothing written).

The numbers it writes are checked against Winter's method written in the tests
(tests/independent_winter_dynamics.py) on the CSU recording; the lab layer's
own tests (tests/lab/test_recording_dynamics.py) hold the finer checks.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from conftest import SHARED, run_cli
from independent_winter_dynamics import winter_moments

CSU = SHARED / "gait" / "csu_hbm_subject7_raw.csv"
TABLE = SHARED / "gait" / "winter_segment_parameters.csv"
OPENSIM = SHARED / "gait" / "opensim_subject01_walk1_ik.mot"
GRF = SHARED / "gait" / "opensim_subject01_walk1_grf.mot"
FILES = ("dynamics.json", "dynamics_moments.png", "dynamics_powers.png")

needs_shared = pytest.mark.skipif(not CSU.exists(), reason="shared/gait not present")


@pytest.fixture(scope="module")
def csu(tmp_path_factory):
    out = tmp_path_factory.mktemp("dynamics_csu") / "out"
    result = run_cli("dynamics", "--recording", "csu", "--mass", "67.2", "--out", str(out),
                     check=True)
    return out, json.loads((out / "dynamics.json").read_text(encoding="utf-8")), result


def test_it_writes_the_documented_record_and_figures(csu):
    out, record, result = csu
    assert sorted(p.name for p in out.iterdir()) == sorted(FILES)
    for name in FILES[1:]:
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert {"recording", "mass_kg", "cutoff_hz", "segments", "time_s", "joints",
            "strides"} <= set(record)
    assert record["recording"] == "csu" and record["mass_kg"] == 67.2
    assert record["cutoff_hz"] == 6.0
    assert record["segments"]["thigh"]["mass"] == 0.1
    assert record["segments"]["shank"]["segment"] == "Leg"
    n = len(record["time_s"])
    for joint in ("hip", "knee", "ankle"):
        entry = record["joints"][joint]
        for key in ("angle_deg", "moment_Nm_kg", "power_W_kg"):
            assert len(entry[key]) == n
            assert len(entry["cycle"]["mean"][key]) == 101
            assert len(entry["cycle"]["sd"][key]) == 101
    assert [s["events"] for s in record["strides"]] == ["force plate"] * 2
    assert record["strides"][0]["start_s"] == pytest.approx(7.200, abs=0.01)
    assert "ankle: mean-cycle moment" in result.stdout


@needs_shared
def test_the_written_moments_follow_winters_method(csu):
    _, record, _ = csu
    reference = winter_moments(CSU, TABLE, 67.2, rigid=True)
    t = np.array(record["time_s"])
    keep = (t >= t[0] + 0.1) & (t <= t[-1] - 0.1)
    for joint, bound in (("hip", 0.025), ("knee", 0.015), ("ankle", 0.015)):
        written = np.array(record["joints"][joint]["moment_Nm_kg"], dtype=float)
        assert np.sqrt(np.mean((written[keep] - reference.moments[joint][keep]) ** 2)) < bound


@needs_shared
def test_segments_option_changes_the_result(csu, tmp_path):
    _, base, _ = csu
    rows = TABLE.read_text(encoding="utf-8").splitlines()
    heavier = [row.replace("Foot,LMAL-MT2,0.0145,", "Foot,LMAL-MT2,0.029,") for row in rows]
    table = tmp_path / "heavy.csv"
    table.write_text("\n".join(heavier) + "\n", encoding="utf-8")
    out = tmp_path / "out"
    run_cli("dynamics", "--recording", "csu", "--mass", "67.2", "--segments", str(table),
            "--out", str(out), check=True)
    record = json.loads((out / "dynamics.json").read_text(encoding="utf-8"))
    assert record["segments"]["foot"]["mass"] == 0.029
    swing = slice(70, 95)  # % of the cycle
    for joint in ("knee", "ankle"):
        before = np.array(base["joints"][joint]["cycle"]["mean"]["moment_Nm_kg"])[swing]
        after = np.array(record["joints"][joint]["cycle"]["mean"]["moment_Nm_kg"])[swing]
        assert np.mean(after - before) > 0.005, joint


def csu_without_ankle(tmp_path):
    lines = CSU.read_text(encoding="utf-8").splitlines()
    header = lines[0].split(",")
    drop = {header.index("lm_x_m"), header.index("lm_y_m")}
    path = tmp_path / "no_ankle.csv"
    path.write_text("\n".join(",".join(c for k, c in enumerate(line.split(","))
                                       if k not in drop) for line in lines) + "\n",
                    encoding="utf-8")
    return path


def bad_table(tmp_path, old: str, new: str):
    path = tmp_path / "bad.csv"
    path.write_text(TABLE.read_text(encoding="utf-8").replace(old, new), encoding="utf-8")
    return path


REFUSALS = {
    "no mass": (lambda tmp: ["--recording", "csu"], "--mass KG is required"),
    "zero mass": (lambda tmp: ["--recording", "csu", "--mass", "0"],
                  "--mass must be a positive number of kg"),
    "negative height": (lambda tmp: ["--recording", "csu", "--mass", "67", "--height", "-1.7"],
                        "--height must be a positive number of m"),
    "missing segment": (lambda tmp: ["--recording", "csu", "--mass", "67", "--segments",
                                     str(bad_table(tmp, "\nLeg,", "\nShank,"))],
                        "bad.csv: no 'Leg' segment"),
    "fraction outside": (lambda tmp: ["--recording", "csu", "--mass", "67", "--segments",
                                      str(bad_table(tmp, "Thigh,GTR-KJC,0.1,",
                                                    "Thigh,GTR-KJC,1.5,"))],
                         "bad.csv: row 9 (Thigh), column Mass: 1.5 is not a fraction"),
    "no force plate": (lambda tmp: ["--recording", "winter", "--mass", "55.7"],
                       "winter: no force plate"),
    "no forces file": (lambda tmp: ["--recording", str(OPENSIM), "--mass", "72.6",
                                    "--height", "1.8"], "no force plate"),
    "no height": (lambda tmp: ["--recording", str(OPENSIM), "--forces", str(GRF),
                               "--mass", "72.6"], "needs the body height (--height)"),
    "no ankle marker": (lambda tmp: ["--recording", str(csu_without_ankle(tmp)),
                                     "--mass", "67"], "unknown columns"),
    "cutoff at half the rate": (lambda tmp: ["--recording", "csu", "--mass", "67",
                                             "--cutoff", "50"],
                                "below half the sampling rate (50 Hz), not 50.0 Hz"),
    "hip offset with markers": (lambda tmp: ["--recording", "csu", "--mass", "67",
                                             "--hip-offset", "-0.07", "-0.07", "0.08"],
                                "--hip-offset is for joint-angle recordings"),
    "3-D markers": (lambda tmp: ["--recording", str(SHARED / "gait" / "bmc_gait.c3d"),
                                 "--mass", "70"], "not supported yet"),
}


@needs_shared
@pytest.mark.parametrize("case", sorted(REFUSALS))
def test_refusals_exit_2_in_one_line_writing_nothing(case, tmp_path):
    make_args, message = REFUSALS[case]
    out = tmp_path / "out"
    result = run_cli("dynamics", *make_args(tmp_path), "--out", str(out))
    assert result.returncode == 2, result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), result.stderr
    assert message in lines[0], lines[0]
    assert not out.exists()


def test_help_teaches_conventions_and_examples():
    result = run_cli("dynamics", "--help", check=True)
    text = " ".join(result.stdout.split())
    for phrase in ("dorsiflexor positive", "N·m per kg", "W/kg", "-3 dB",
                   "--recording csu --mass 67.2", "--forces subject01_walk1_grf.mot",
                   "OpenSim reports the knee negative in flexion", "gait2392",
                   "(default: 6)", "Winter 2009 Table 4.1"):
        assert phrase in text, phrase
