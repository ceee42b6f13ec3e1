"""From a Recording to strides of hip, knee and ankle: filtering, angles, events, cycles.

Recordings are built here from the shared files with csv/numpy and ezc3d (not the package's
readers); every figure is checked against numpy/scipy written here, or against the labs' own
numbers (PROVENANCE.md in the shared gait folder), never against the package's helpers.
"""

from __future__ import annotations

import csv
import dataclasses
import functools
import math

import numpy as np
import pytest
from conftest import SHARED
from scipy.signal import butter, filtfilt

from pspb_codegen.recordings import ForcePlate, JointAngles, MarkerSet, Recording, RecordingError
from pspb_codegen.recordings.filtering import lowpass
from pspb_codegen.recordings.joint_strides import gait_data

GAIT = SHARED / "gait"
pytestmark = pytest.mark.skipif(not (GAIT / "bmc_gait.c3d").is_file(),
                                reason="shared gait recordings not present")


# --- the recordings, built from the files without the package's readers ----------------------

def _columns(name: str) -> dict[str, np.ndarray]:
    with open(GAIT / name, newline="") as fh:
        rows = list(csv.DictReader(fh))
    return {k: np.array([float(r[k]) if r[k].strip() else np.nan for r in rows]) for k in rows[0]}


def _planar(name: str, roles: dict[str, str], unit: str, time: str, mass: float
            ) -> tuple[Recording, dict[str, np.ndarray]]:
    """A 2-D file's markers under the role names, x forward, y up, z = 0, metres."""
    c = _columns(name)
    scale = {"cm": 0.01, "m": 1.0}[unit]
    pos = {r: np.column_stack((c[f"{m}_x_{unit}"] * scale, c[f"{m}_y_{unit}"] * scale,
                               np.zeros(c[time].size))) for r, m in roles.items()}
    rate = round(1.0 / float(np.median(np.diff(c[time]))), 1)
    return Recording(str(GAIT / name), "csv", MarkerSet(rate, c[time], pos, 1, True), None, (),
                     mass, name.split("_")[0]), c


@functools.cache
def winter() -> tuple[Recording, dict[str, np.ndarray]]:
    return _planar("winter_tableA1_raw.csv",
                   {"trunk": "rib", "hip": "hip", "knee": "knee", "fibula": "fibula",
                    "ankle": "ankle", "heel": "heel", "mt5": "mt5", "toe": "toe"},
                   "cm", "time_s_69.9Hz", 55.7)


@functools.cache
def csu() -> tuple[Recording, dict[str, np.ndarray]]:
    recording, c = _planar("csu_hbm_subject7_raw.csv",
                           {"trunk": "sho", "hip": "gtro", "knee": "lek", "ankle": "lm",
                            "heel": "hee", "toe": "mt5", "mt5": "mt5"}, "m", "time_s", 67.2)
    n = c["time_s"].size
    force = np.column_stack((c["fp2_Fx_N"], c["fp2_Fy_N"], np.zeros(n)))
    plate = ForcePlate("fp2", 100.0, c["time_s"], force, np.full((n, 3), np.nan),
                       np.full(n, np.nan))
    return dataclasses.replace(recording, plates=(plate,)), c


@functools.cache
def bmc(plates: bool = True) -> Recording:
    ezc3d = pytest.importorskip("ezc3d")
    c = ezc3d.c3d(str(GAIT / "bmc_gait.c3d"), extract_forceplat_data=True)
    points = c["data"]["points"][:3] / 1000.0            # mm → m, 100 Hz, z up
    pos: dict[str, np.ndarray] = {}
    for i, label in enumerate(c["parameters"]["POINT"]["LABELS"]["value"]):
        pos[label if label not in pos else label + "_medial"] = points[:, i].T
    markers = MarkerSet(100.0, np.arange(points.shape[2]) / 100.0, pos, 2, False)
    fps = tuple(ForcePlate(f"FP{k + 1}", 1000.0, np.arange(p["force"].shape[1]) / 1000.0,
                           p["force"].T.copy(), p["center_of_pressure"].T / 1000.0,
                           p["Tz"][2] / 1000.0) for k, p in enumerate(c["data"]["platform"]))
    return Recording(str(GAIT / "bmc_gait.c3d"), "c3d", markers, None, fps if plates else (),
                     None, "helen-hayes")


def _mot(name: str) -> dict[str, np.ndarray]:
    lines = (GAIT / name).read_text().splitlines()
    k = next(i for i, line in enumerate(lines) if line.strip().lower() == "endheader")
    names = lines[k + 1].split()
    data = np.array([[float(v) for v in line.split()] for line in lines[k + 2:] if line.strip()])
    return {n: data[:, i] for i, n in enumerate(names)}


@functools.cache
def opensim(forces: bool = True) -> tuple[Recording, dict[str, np.ndarray]]:
    ik = _mot("opensim_subject01_walk1_ik.mot")
    # OpenSim: knee flexion negative; hip flexion and ankle dorsiflexion positive.
    degrees = {(side, j): sign * ik[f"{column}_{side[0]}"] for side in ("right", "left")
               for j, column, sign in (("hip", "hip_flexion", 1), ("knee", "knee_angle", -1),
                                       ("ankle", "ankle_angle", 1))}
    angles = JointAngles(1.0 / float(np.median(np.diff(ik["time"]))), ik["time"], degrees, ik)
    g = _mot("opensim_subject01_walk1_grf.mot")
    plates = tuple(
        ForcePlate(p + "ground_force", 600.0, g["time"],
                   np.column_stack([g[f"{p}ground_force_v{a}"] for a in "xyz"]),
                   np.column_stack([g[f"{p}ground_force_p{a}"] for a in "xyz"]),
                   g[f"{p}ground_torque_y"], foot)
        for p, foot in (("", "right"), ("1_", "left")))
    return Recording(str(GAIT / "opensim_subject01_walk1_ik.mot"), "mot", None, angles,
                     plates if forces else (), 72.6, ""), ik


# --- an independent Winter filter and Winter angles ------------------------------------------

def own_lowpass(y: np.ndarray, rate: float, cutoff: float = 6.0) -> np.ndarray:
    """Winter's two-pass filter, written out: each pass at the warped cut-off / (√2−1)^¼."""
    design = math.atan(math.tan(math.pi * cutoff / rate) / (math.sqrt(2) - 1) ** 0.25)
    b, a = butter(2, design * rate / math.pi, fs=rate)
    return filtfilt(b, a, y)


def own_angle(p: tuple[np.ndarray, np.ndarray], d: tuple[np.ndarray, np.ndarray]) -> np.ndarray:
    return np.degrees(np.arctan2(p[1] - d[1], p[0] - d[0]))


def own_joints(trunk, hip, knee, ankle, heel, toe) -> dict[str, np.ndarray]:
    thigh, shank = own_angle(hip, knee), own_angle(knee, ankle)
    return {"hip": thigh - own_angle(trunk, hip), "knee": thigh - shank,
            "ankle": 90.0 + own_angle(toe, heel) - shank}


# --- filtering ---------------------------------------------------------------------------------

@pytest.mark.parametrize(("rate", "cutoff"), [(100.0, 6.0), (69.9, 6.0), (60.0, 6.0),
                                              (1000.0, 20.0), (100.0, 30.0)])
def test_lowpass_is_minus_3_db_at_the_cutoff(rate: float, cutoff: float) -> None:
    # The filter's frequency response, measured: the DFT of its impulse response.
    n = 200_000 if rate > 500 else 40_000
    impulse = np.zeros(n)
    impulse[n // 2] = 1.0
    response = np.abs(np.fft.rfft(lowpass(impulse, rate, cutoff)))
    freq = np.fft.rfftfreq(n, 1.0 / rate)
    gain = np.interp(cutoff, freq, response)
    assert gain == pytest.approx(1.0 / math.sqrt(2.0), abs=2e-4)
    assert response[0] == pytest.approx(1.0, abs=1e-9)
    # Second order, twice: −24 dB per octave, so two octaves up it is down by ~48 dB.
    if 4 * cutoff < rate / 2:
        assert np.interp(4 * cutoff, freq, response) < 10 ** (-40 / 20)
    # Zero lag: the impulse response is symmetric about the impulse.
    h = lowpass(impulse, rate, cutoff)[n // 2 - 300:n // 2 + 301]
    np.testing.assert_allclose(h, h[::-1], atol=1e-12)


def test_lowpass_gaps_runs_and_ends() -> None:
    rate = 100.0
    t = np.arange(400) / rate
    truth = np.sin(2 * math.pi * 1.0 * t) + 0.3 * np.cos(2 * math.pi * 0.5 * t)
    y = truth.copy()
    y[:5] = np.nan                       # leading unseen: stays NaN
    y[100:105] = np.nan                  # 0.05 s inside: bridged after filtering
    y[200:222] = np.nan                  # 0.22 s: longer than 0.1 s, stays NaN
    y[222:224] = 7.0                     # a 2-sample run between long gaps: left unfiltered
    y[224:250] = np.nan
    y[-7:] = np.nan                      # trailing unseen: stays NaN
    out = lowpass(y, rate, 6.0)
    assert np.isnan(out[:5]).all() and np.isnan(out[-7:]).all()
    assert np.isnan(out[200:222]).all() and np.isnan(out[224:250]).all()
    assert np.isfinite(out[5:200]).all()
    assert np.abs(out[100:105] - truth[100:105]).max() < 0.01
    assert (out[222:224] == 7.0).all()
    # Each run is filtered on its own: a step across a long gap does not leak.
    step = np.concatenate((np.zeros(150), np.full(30, np.nan), np.ones(150)))
    filtered = lowpass(step, rate, 6.0)
    assert np.abs(filtered[:150]).max() < 1e-9 and np.abs(filtered[180:] - 1).max() < 1e-9
    # Columns are filtered one by one, like a lone column.
    both = lowpass(np.column_stack((y, 2 * y)), rate, 6.0)
    np.testing.assert_allclose(both[:, 1], 2 * out, rtol=1e-12, equal_nan=True)
    # The seen span far from any gap is the plain two-pass filter of that run.
    run = truth[5:100]
    np.testing.assert_allclose(out[20:85], own_lowpass(run, rate)[15:80], atol=1e-9)


@pytest.mark.parametrize("cutoff", [0.0, -1.0, 50.0, 60.0, math.nan])
def test_lowpass_refuses_a_cutoff_outside_zero_to_half_the_rate(cutoff: float) -> None:
    with pytest.raises(RecordingError, match="cut-off") as caught:
        lowpass(np.zeros(50), 100.0, cutoff)
    assert "\n" not in str(caught.value)
    _one_line_from(csu()[0], "cut-off", cutoff_hz=cutoff)


# --- angles --------------------------------------------------------------------------------

def test_winter_angles_match_an_independent_computation_and_winters_hip() -> None:
    recording, c = winter()
    data = gait_data(recording)
    at = {m: (own_lowpass(c[f"{m}_x_cm"], 69.9), own_lowpass(c[f"{m}_y_cm"], 69.9))
          for m in ("rib", "hip", "knee", "ankle", "heel", "toe")}
    expected = own_joints(at["rib"], at["hip"], at["knee"], at["ankle"], at["heel"], at["toe"])
    for joint, series in expected.items():
        np.testing.assert_allclose(data.angles[joint], series, atol=1e-6, err_msg=joint)
    # Winter's own filtered hip (thigh minus trunk): 0.16° RMS measured.
    assert np.sqrt(np.mean((data.angles["hip"] - c["hip_flexion_deg_filt"]) ** 2)) < 0.3
    assert data.plane.startswith("2-D") and data.body_mass_kg == 55.7


def test_csu_angles_match_an_independent_computation_and_the_labs_hip() -> None:
    recording, c = csu()
    data = gait_data(recording)
    t = c["time_s"]

    def filled(name: str) -> np.ndarray:
        seen = np.isfinite(c[name])
        return own_lowpass(np.interp(t, t[seen], c[name][seen]), 100.0)

    at = {m: (filled(f"{m}_x_m"), filled(f"{m}_y_m"))
          for m in ("sho", "gtro", "lek", "lm", "hee", "mt5")}
    expected = own_joints(at["sho"], at["gtro"], at["lek"], at["lm"], at["hee"], at["mt5"])
    unseen = t[np.isnan(np.column_stack([c[k] for k in c])).any(axis=1)]
    far = np.min(np.abs(t[:, None] - unseen[None, :]), axis=1) >= 0.3
    for joint, series in expected.items():
        ours = data.angles[joint]
        assert np.isfinite(ours).all(), joint        # every gap is under 0.1 s: bridged
        assert np.abs(ours - series)[far].max() < 1e-3, joint
        assert np.abs(ours - series).max() < 2.0, joint
    # The lab's own hip (thigh relative to the shoulder-trochanter line, its 6 Hz filter).
    assert np.sqrt(np.mean((data.angles["hip"] - c["hip_flexion_deg_leg2d_ref"]) ** 2)) < 0.3


def _own_helen_hayes_right(rec: Recording) -> dict[str, np.ndarray]:
    """Right joints of bmc_gait.c3d, written out: Harrington HJC, sagittal projection."""
    seen = slice(133, 327)                  # every marker used: one run, frames 133–326
    m = {}
    for k in ("RASI", "LASI", "VSAC", "RKNE", "RKNE_medial", "RANK", "RANK_medial", "RHEE",
              "RTOE"):
        m[k] = np.full(rec.markers.positions[k].shape, np.nan)
        m[k][seen] = np.column_stack([own_lowpass(rec.markers.positions[k][seen, i], 100.0)
                                      for i in range(3)])
    rasi, lasi, sac = m["RASI"], m["LASI"], m["VSAC"]
    pelvis = (rasi + lasi + sac) / 3
    travel = pelvis[326, :2] - pelvis[133, :2]
    forward = np.append(travel / np.linalg.norm(travel), 0.0)
    mid = (rasi + lasi) / 2
    right = (rasi - lasi) / np.linalg.norm(rasi - lasi, axis=1)[:, None]
    back = mid - sac
    ant = back - np.einsum("ij,ij->i", back, right)[:, None] * right
    ant /= np.linalg.norm(ant, axis=1)[:, None]
    up = np.cross(right, ant)
    pw = np.nanmedian(np.linalg.norm(rasi - lasi, axis=1)) * 1000
    pd = np.nanmedian(np.einsum("ij,ij->i", back, ant)) * 1000
    hjc = mid + ((-0.24 * pd - 9.9) * ant + (-0.30 * pw - 10.9) * up
                 + (0.33 * pw + 7.3) * right) / 1000

    def sag(xyz):
        return xyz @ forward, xyz[:, 2]

    kjc, ajc = (m["RKNE"] + m["RKNE_medial"]) / 2, (m["RANK"] + m["RANK_medial"]) / 2
    thigh, shank = own_angle(sag(hjc), sag(kjc)), own_angle(sag(kjc), sag(ajc))
    return {"hip": thigh - own_angle(sag(mid), sag(sac)) - 90.0, "knee": thigh - shank,
            "ankle": 90.0 + own_angle(sag(m["RTOE"]), sag(m["RHEE"])) - shank}


def test_helen_hayes_angles_match_an_independent_computation() -> None:
    data = gait_data(bmc())
    expected = _own_helen_hayes_right(bmc())
    for joint, series in expected.items():
        np.testing.assert_allclose(data.angles[joint], series, atol=1e-6, equal_nan=True,
                                   err_msg=joint)
    assert data.plane.startswith("pelvis travel")
    knee = data.angles["knee"]          # markers seen in frames 133–326 only
    assert np.isnan(knee[:133]).all() and np.isfinite(knee[133:327]).all()


def test_signs_peaks_fall_where_walking_puts_them() -> None:
    # A sign flip in one joint moves its extremes to the wrong phase.
    for data in (gait_data(winter()[0]), gait_data(csu()[0]), gait_data(bmc()),
                 gait_data(opensim()[0])):
        mean = data.mean
        assert 60 <= np.argmax(mean["knee"]) <= 80 and mean["knee"].max() > 50, data.source
        assert mean["knee"][0] < 15, data.source
        assert 45 <= np.argmin(mean["hip"]) <= 65 and mean["hip"][0] > 10, data.source
        assert 55 <= np.argmin(mean["ankle"]) <= 75 and mean["ankle"].min() < -5, data.source


# --- events and strides -----------------------------------------------------------------------

def test_csu_events_from_the_force_plate() -> None:
    data = gait_data(csu()[0])
    strikes = data.events.heel_strikes_s
    assert np.min(np.abs(strikes - 7.200)) <= 0.01 and np.min(np.abs(strikes - 8.404)) <= 0.01
    assert np.min(np.abs(data.events.toe_offs_s - 7.986)) <= 0.01
    first = data.strides[0]
    assert (first.start_s, first.end_s, first.toe_off_s) == pytest.approx((7.2, 8.404, 7.986),
                                                                           abs=0.01)
    assert first.duration_s == pytest.approx(first.end_s - first.start_s)
    assert first.events == "force plate" and len(data.strides) == 2
    assert data.sd is not None and all(v.shape == (101,) for v in data.sd.values())
    assert data.body_mass_kg == 67.2 and data.percent[-1] == 100.0
    # The plate's own 20 N crossings, interpolated here.
    fy, t = csu()[1]["fp2_Fy_N"], csu()[1]["time_s"]
    i = np.flatnonzero((fy[:-1] < 20) & (fy[1:] >= 20))
    np.testing.assert_allclose(strikes, t[i] + (20 - fy[i]) / (fy[i + 1] - fy[i]) * 0.01,
                               atol=1e-9)


def test_bmc_gait_has_one_complete_right_stride() -> None:
    for recording in (bmc(), bmc(plates=False)):
        data = gait_data(recording)
        assert len(data.strides) == 1 and data.sd is None
        (stride,) = data.strides
        assert stride.start_s == pytest.approx(2.03, abs=0.02)
        assert stride.end_s == pytest.approx(3.00, abs=0.02)
        assert stride.toe_off_fraction == pytest.approx(0.65, abs=0.02)
        assert stride.events == "markers"
    # With the plates, the right heel strike on plate 2 (at 2.083 s, the plate's 20 N
    # crossing) is the listed event; the stride keeps the markers' pair (one method a stride).
    events = gait_data(bmc()).events
    k = int(np.argmin(np.abs(events.heel_strikes_s - 2.08)))
    assert events.heel_strikes_s[k] == pytest.approx(2.083, abs=0.002)
    assert events.heel_strike_sources[k] == "force plate"
    left = gait_data(bmc(), side="left").events
    assert "force plate" in left.heel_strike_sources        # plate 1, the left foot, 2.568 s
    assert np.min(np.abs(left.heel_strikes_s - 2.568)) < 0.002


def test_opensim_stride_from_its_forces_file() -> None:
    recording, ik = opensim()
    data = gait_data(recording)
    (stride,) = data.strides
    assert (stride.start_s, stride.end_s, stride.toe_off_s) == pytest.approx(
        (0.618, 1.852, 1.4086), abs=0.002)
    assert stride.events == "force plate" and data.sd is None
    rate = 1.0 / float(np.median(np.diff(ik["time"])))
    np.testing.assert_allclose(data.angles["knee"], own_lowpass(-ik["knee_angle_r"], rate),
                               atol=1e-9)
    percent = np.linspace(0, 1, 101)
    np.testing.assert_allclose(
        data.mean["hip"],
        np.interp(stride.start_s + percent * stride.duration_s, ik["time"],
                  own_lowpass(ik["hip_flexion_r"], rate)), atol=1e-9)


@pytest.mark.parametrize("name", ["winter", "csu", "bmc", "opensim"])
def test_ranges_of_motion_of_the_mean_stride(name: str) -> None:
    recording = {"winter": lambda: winter()[0], "csu": lambda: csu()[0], "bmc": bmc,
                 "opensim": lambda: opensim()[0]}[name]()
    mean = gait_data(recording).mean
    assert 50 <= np.ptp(mean["knee"]) <= 75
    assert 25 <= np.ptp(mean["hip"]) <= 55
    assert 18 <= np.ptp(mean["ankle"]) <= 45


# --- bad inputs -----------------------------------------------------------------------------

def _one_line_from(recording: Recording, *texts: str, **kwargs) -> None:
    with pytest.raises(RecordingError) as caught:
        gait_data(recording, **kwargs)
    message = str(caught.value)
    assert message.startswith(recording.source + ":") and "\n" not in message, message
    for text in texts:
        assert text in message, message


def _with(recording: Recording, positions: dict[str, np.ndarray]) -> Recording:
    return dataclasses.replace(recording, markers=dataclasses.replace(recording.markers,
                                                                      positions=positions))


def test_a_marker_missing_throughout_is_refused_by_name() -> None:
    recording, _ = csu()
    positions = dict(recording.markers.positions, heel=np.full((301, 3), np.nan))
    _one_line_from(_with(recording, positions), "heel", "never seen")
    gone = {k: v for k, v in bmc().markers.positions.items() if k != "RHEE"}
    _one_line_from(_with(bmc(), gone), "no marker RHEE")


def test_other_labels_stand_for_the_helen_hayes_names() -> None:
    c3d = bmc()
    renamed = {("SACR_SKIN" if k == "VSAC" else k): v for k, v in c3d.markers.positions.items()}
    other = _with(c3d, renamed)
    _one_line_from(other, "VSAC")
    mapped = gait_data(other, markers={"VSAC": "SACR_SKIN"})
    np.testing.assert_allclose(mapped.mean["hip"], gait_data(c3d).mean["hip"], atol=1e-12)


def test_no_complete_stride_is_refused_with_what_was_found() -> None:
    recording, _ = winter()
    t = recording.markers.time_s
    short = {k: np.where((t < 0.9)[:, None], v, np.nan)
             for k, v in recording.markers.positions.items()}
    _one_line_from(_with(recording, short), "no complete right stride", "heel strikes at 0.3")


def test_angles_without_plates_or_markers_and_a_bad_side_are_refused() -> None:
    _one_line_from(opensim(forces=False)[0], "no force plate and no markers")
    recording = opensim()[0]
    anonymous = tuple(dataclasses.replace(p, foot=None) for p in recording.plates)
    _one_line_from(dataclasses.replace(recording, plates=anonymous), "whose foot")
    _one_line_from(csu()[0], "side", side="middle")
