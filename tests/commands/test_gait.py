"""``gait`` end to end: what it writes, against routes that share no code with it.

The independent routes: the joint angles of the shipped 2-D markers computed here with
numpy's atan2 and SciPy's own Butterworth, every plan's trajectory solved segment by segment
from the states ``gait.json`` gives (``independent_fit.solve_inputs``), the peaks by numpy's
polynomial roots, the C compiled with gcc and compared with the numba kernels.
"""

from __future__ import annotations

import csv
import ctypes
import json
import math
import shutil
import subprocess

import independent as ind
import numpy as np
import pytest
from conftest import SHARED, run_cli
from independent_fit import solve_inputs
from scipy.signal import butter, filtfilt

import pspb_codegen

OPENSIM = SHARED / "gait" / "opensim_subject01_walk1_ik.mot"
GRF = SHARED / "gait" / "opensim_subject01_walk1_grf.mot"
C3D = SHARED / "gait" / "bmc_gait.c3d"
TOP_KEYS = {"generator", "recording", "side", "cutoff_hz", "convention", "cycle_s",
            "toe_off_fraction", "shared_knots_s", "strides", "joints", "limits"}
JOINT_KEYS = {"convention", "mean_deg", "sd_deg", "table", "reference", "paper_knots", "fitted"}
ORDER = {"velocity": 1, "acceleration": 2, "jerk": 3}
CSU_LIMITS = {"hip": {"velocity": 150.0}, "knee": {"velocity": 350.0, "acceleration": 6000.0}}


def gait(out, *args: str) -> dict:
    run_cli("gait", *args, "--out", str(out), check=True)
    return json.loads((out / "gait.json").read_text(encoding="utf-8"))


@pytest.fixture(scope="module")
def csu(tmp_path_factory):
    """The CSU lab's markers and force plate: three joints fitted, limited, exported to C."""
    out = tmp_path_factory.mktemp("gait_csu")
    limits = [f"{j}={v}" for j, given in CSU_LIMITS.items() for q, v in given.items()
              if q == "velocity"]
    record = gait(out / "out", "--recording", "csu", "--joints", "hip=656-1", "knee=656-1",
                  "ankle=545-2", "--fit", "--max-velocity", *limits,
                  "--max-acceleration", "knee=6000", "--c-out", str(out / "c"))
    return out, record


@pytest.fixture(scope="module")
def winter(tmp_path_factory):
    out = tmp_path_factory.mktemp("gait_winter")
    return gait(out / "out", "--recording", "winter")


def test_the_record_has_the_documented_schema(csu):
    _, record = csu
    assert set(record) == TOP_KEYS
    assert set(record["joints"]) == {"hip", "knee", "ankle"}
    for joint in record["joints"].values():
        assert set(joint) == JOINT_KEYS
        assert len(joint["mean_deg"]) == 101 and len(joint["sd_deg"]) == 101
    assert record["joints"]["ankle"]["convention"] == "dorsiflexion positive"
    assert record["cutoff_hz"] == 6.0 and record["side"] == "right"


def test_csu_strides_come_from_the_force_plate(csu):
    _, record = csu
    strides = record["strides"]
    assert [s["events"] for s in strides] == ["force plate"] * 2
    # PROVENANCE.md: heel strikes at 7.200 and 8.404 s, toe-off at 7.986 s.
    assert strides[0]["start_s"] == pytest.approx(7.200, abs=0.01)
    assert strides[0]["end_s"] == pytest.approx(8.404, abs=0.01)
    assert strides[0]["toe_off_s"] == pytest.approx(7.986, abs=0.01)
    assert record["cycle_s"] == pytest.approx(np.mean([s["duration_s"] for s in strides]))


def stride_means(time, angle, strides) -> np.ndarray:
    """Mean over the strides of ``angle`` resampled to 101 points of each stride."""
    curves = [np.interp(np.linspace(s["start_s"], s["end_s"], 101), time, angle)
              for s in strides]
    return np.mean(curves, axis=0)


def test_csu_hip_follows_the_labs_own_angle(csu):
    """Done when: within 0.3° RMS of ``hip_flexion_deg_leg2d_ref`` (its own filter differs)."""
    _, record = csu
    with open(SHARED / "gait" / "csu_hbm_subject7_raw.csv", newline="", encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    time = np.array([float(r["time_s"]) for r in rows])
    lab = np.array([float(r["hip_flexion_deg_leg2d_ref"]) for r in rows])
    mean = stride_means(time, lab, record["strides"])
    ours = np.array(record["joints"]["hip"]["mean_deg"])
    assert np.sqrt(np.mean((ours - mean) ** 2)) < 0.3


def winter_angles() -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Winter's hip, knee and ankle computed here from the raw markers (cm, 69.9 Hz)."""
    with open(SHARED / "gait" / "winter_tableA1_raw.csv", newline="", encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    printed = np.array([float(r["time_s_69.9Hz"]) for r in rows])  # rounded to 10 µs
    rate = (len(printed) - 1) / (printed[-1] - printed[0])
    time = printed[0] + np.arange(len(printed)) / rate
    # The -3 dB point of both passes at 6 Hz: each pass at a pre-warped 6 Hz / 0.802.
    correction = (math.sqrt(2.0) - 1.0) ** 0.25
    wn = 2.0 * math.atan(math.tan(math.pi * 6.0 / rate) / correction) / math.pi
    b, a = butter(2, wn)

    def marker(name):
        return np.stack([filtfilt(b, a, np.array([float(r[f"{name}_{c}_cm"]) for r in rows]))
                         for c in "xy"], axis=1)

    def angle(proximal, distal):
        d = marker(proximal) - marker(distal)
        return np.degrees(np.arctan2(d[:, 1], d[:, 0]))

    trunk, thigh = angle("rib", "hip"), angle("hip", "knee")
    shank, foot = angle("knee", "ankle"), angle("toe", "heel")
    return time, {"hip": thigh - trunk, "knee": thigh - shank, "ankle": 90.0 + foot - shank}


def test_winter_angles_are_the_markers_own(winter):
    time, angles = winter_angles()
    for joint, series in angles.items():
        expected = stride_means(time, series, winter["strides"])
        assert np.array(winter["joints"][joint]["mean_deg"]) == pytest.approx(expected,
                                                                               abs=1e-6), joint
    assert winter["joints"]["hip"]["sd_deg"] is None  # one stride


@pytest.mark.parametrize("joint", ["hip", "knee", "ankle"])
def test_the_fit_follows_each_mean_curve_and_repeats(csu, joint):
    _, record = csu
    entry = record["joints"][joint]
    mean, sd = np.array(entry["mean_deg"]), np.array(entry["sd_deg"])
    rmse = {}
    for side in ("paper_knots", "fitted"):
        plan = entry[side]
        trajectory = solve_inputs(entry["table"], plan["knots_s"], plan["states"],
                                  plan["interior"])
        samples = trajectory(np.linspace(0.0, record["cycle_s"], 101))
        rmse[side] = float(np.sqrt(np.mean((samples - mean) ** 2)))
        assert plan["rmse_deg"] == pytest.approx(rmse[side], rel=1e-9)
        assert plan["within_sd"] == pytest.approx(np.mean(np.abs(samples - mean) <= sd))
        assert plan["knots_s"][0] == 0.0 and plan["knots_s"][-1] == record["cycle_s"]
        assert plan["knots_s"][3] == pytest.approx(record["shared_knots_s"][1], abs=1e-12)
    assert rmse["fitted"] <= 0.15 * rmse["paper_knots"], rmse
    states = np.array(entry["fitted"]["states"])
    assert np.all(np.abs(states[-1] - states[0]) <= 1e-9 * np.ptp(states, axis=0))


def test_the_shortest_common_cycle_and_the_binding_joint(csu):
    _, record = csu
    need = {}
    for joint, given in CSU_LIMITS.items():
        entry = record["joints"][joint]
        fitted = entry["fitted"]
        trajectory = solve_inputs(entry["table"], fitted["knots_s"], fitted["states"],
                                  fitted["interior"])
        peaks = np.abs(ind.exact_peaks(trajectory)).max(axis=1)
        need[joint] = max((peaks[ORDER[q]] / v) ** (1 / ORDER[q]) for q, v in given.items())
    binding = max(need, key=need.get)
    limits = record["limits"]
    assert limits["binding_joint"] == binding
    assert limits["shortest_cycle_s"] == pytest.approx(need[binding] * record["cycle_s"],
                                                       rel=1e-9)
    assert "ankle" not in limits["limits"]


@pytest.mark.skipif(shutil.which("gcc") is None, reason="needs gcc")
def test_the_c_export_is_the_fitted_plan_over_two_cycles(csu, tmp_path):
    out, record = csu
    library = tmp_path / "libgait.so"
    subprocess.run(["gcc", "-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-O2",
                    "-shared", "-fPIC", str(out / "c" / "gait.c"), "-o", str(library)],
                   check=True)
    lib = ctypes.CDLL(str(library))
    lib.gait_evaluate.argtypes = [ctypes.c_double, ctypes.POINTER(ctypes.c_double)]
    cycle = record["cycle_s"]
    times = np.linspace(0.0, 2.0 * cycle, 803)[:-1]
    for j, joint in enumerate(("hip", "knee", "ankle")):
        entry = record["joints"][joint]
        kernel = pspb_codegen.load(entry["table"])
        fitted = entry["fitted"]
        coeffs = np.array(fitted["coefficients"])
        knots = np.array(fitted["knots_s"])
        expected = kernel.evaluate(coeffs, knots, np.array([math.fmod(t, cycle) for t in times]))
        span = np.ptp(expected, axis=0)
        for t, row in zip(times, expected, strict=True):
            buffer = (ctypes.c_double * 12)()
            lib.gait_evaluate(t, buffer)
            got = np.array(buffer[4 * j:4 * j + 4])
            assert np.all(np.abs(got - row) <= 1e-12 * span), (joint, t)


def test_the_opensim_trial_gives_the_stride_its_force_plate_covers(tmp_path):
    record = gait(tmp_path / "out", "--recording", str(OPENSIM), "--forces", str(GRF))
    (stride,) = record["strides"]
    assert stride["start_s"] == pytest.approx(0.618, abs=0.005)
    assert stride["end_s"] == pytest.approx(1.852, abs=0.005)
    assert stride["events"] == "force plate"
    for joint in record["joints"].values():
        assert joint["sd_deg"] is None and joint["paper_knots"]["within_sd"] is None
    ranges = {j: np.ptp(e["mean_deg"]) for j, e in record["joints"].items()}
    assert 25 <= ranges["hip"] <= 55 and 50 <= ranges["knee"] <= 75 and 18 <= ranges["ankle"] <= 45


def periodic_model(mean: np.ndarray, harmonics: int):
    """A least-squares Fourier series without drift of samples over one cycle, as a callable of
    the fraction of the cycle."""
    x = np.linspace(0.0, 1.0, len(mean))

    def columns(u):
        h = np.arange(1, harmonics + 1)
        return np.column_stack([np.ones_like(u), np.cos(2 * np.pi * np.outer(u, h)),
                                np.sin(2 * np.pi * np.outer(u, h))])

    coef, *_ = np.linalg.lstsq(columns(x), mean, rcond=None)
    return lambda u: columns(np.asarray(u, dtype=float)) @ coef


def test_on_a_drifting_stride_the_fit_follows_the_periodic_model(tmp_path):
    """bmc_gait.c3d's one stride ends 1.3-1.9° from where it starts: no periodic plan can
    follow that at the samples, but against the mean curve's periodic model (recomputed here)
    the fit is at most 0.15x the paper knots' RMSE."""
    record = gait(tmp_path / "out", "--recording", str(C3D), "--fit")
    grid = np.linspace(0.0, 1.0, 101)
    for joint, entry in record["joints"].items():
        model = periodic_model(np.array(entry["mean_deg"]), entry["reference"]["harmonics"])
        rmse = {}
        for side in ("paper_knots", "fitted"):
            plan = entry[side]
            trajectory = solve_inputs(entry["table"], plan["knots_s"], plan["states"],
                                      plan["interior"])
            error = trajectory(grid * record["cycle_s"]) - model(grid)
            rmse[side] = float(np.sqrt(np.mean(error ** 2)))
            assert plan["rmse_vs_reference_deg"] == pytest.approx(rmse[side], rel=1e-6)
        assert rmse["fitted"] <= 0.15 * rmse["paper_knots"], (joint, rmse)
        drift = entry["mean_deg"][-1] - entry["mean_deg"][0]
        assert entry["reference"]["mean_end_minus_start_deg"] == pytest.approx(drift)


def test_the_c3d_trial_gives_its_one_complete_right_stride(tmp_path):
    record = gait(tmp_path / "out", "--recording", str(C3D))
    (stride,) = record["strides"]
    assert stride["start_s"] == pytest.approx(2.03, abs=0.02)
    assert stride["end_s"] == pytest.approx(3.00, abs=0.02)
    assert stride["toe_off_fraction"] == pytest.approx(0.65, abs=0.02)
    ranges = {j: np.ptp(e["mean_deg"]) for j, e in record["joints"].items()}
    assert 25 <= ranges["hip"] <= 55 and 50 <= ranges["knee"] <= 75 and 18 <= ranges["ankle"] <= 45


def test_the_shipped_recordings_have_walking_ranges_of_motion(csu, winter):
    for record in (csu[1], winter):
        ranges = {j: np.ptp(e["mean_deg"]) for j, e in record["joints"].items()}
        assert 25 <= ranges["hip"] <= 55, ranges
        assert 50 <= ranges["knee"] <= 75, ranges
        assert 18 <= ranges["ankle"] <= 45, ranges


def truncated_csu(tmp_path):
    lines = (SHARED / "gait" / "csu_hbm_subject7_raw.csv").read_text("utf-8").splitlines()
    path = tmp_path / "short.csv"
    path.write_text("\n".join(lines[:60]) + "\n", encoding="utf-8")
    return path


def blind_winter(tmp_path):
    """Winter's markers with the knee never seen."""
    text = (SHARED / "gait" / "winter_tableA1_raw.csv").read_text("utf-8").splitlines()
    header = text[0].split(",")
    rows = [line.split(",") for line in text[1:]]
    for name in ("knee_x_cm", "knee_y_cm"):
        k = header.index(name)
        for row in rows:
            row[k] = ""
    path = tmp_path / "blind.csv"
    path.write_text("\n".join(",".join(r) for r in [header, *rows]) + "\n", encoding="utf-8")
    return path


BAD = {
    "unknown format": (lambda p: [str(p / "trial.txt")], "unknown kind of recording"),
    "no complete stride": (lambda p: [str(truncated_csu(p))], "no complete"),
    "a marker missing throughout": (lambda p: [str(blind_winter(p))], "knee"),
    "another trial type": (lambda p: [str(GRF)], "no joint-angle columns"),
    "unknown joint": (lambda p: ["winter", "--joints", "elbow=656-1"], "unknown joint"),
    "negative limit": (lambda p: ["winter", "--max-velocity", "hip=-3"], "positive finite"),
    "limit of a joint not planned": (lambda p: ["winter", "--joints", "hip=656-1",
                                                "--max-velocity", "knee=300"],
                                     "the gait's joints are hip"),
    "cut-off above half the rate": (lambda p: ["winter", "--cutoff", "40"], "half"),
    "forces with a csv": (lambda p: ["winter", "--forces", str(GRF)], "only with"),
    "unknown table": (lambda p: ["winter", "--joints", "hip=999-9"], "unknown table"),
    "a side the recording lacks": (lambda p: ["csu", "--side", "left"], "right leg's markers"),
}


@pytest.mark.parametrize("case", BAD)
def test_bad_input_is_refused_in_one_line_and_writes_nothing(case, tmp_path):
    make, message = BAD[case]
    (tmp_path / "trial.txt").write_text("not a recording\n", encoding="utf-8")
    args = make(tmp_path)
    out = tmp_path / "out"
    result = run_cli("gait", "--recording", *args, "--out", str(out))
    assert result.returncode == 2, result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), result.stderr
    assert message in lines[0], lines[0]
    assert not out.exists()
