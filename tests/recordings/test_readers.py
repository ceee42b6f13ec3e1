"""The readers of lab recordings (C3D, OpenSim Storage, CSV, by name), checked against values
computed here from the same files with csv, numpy or plain ezc3d calls; bad or damaged files
give a one-line RecordingError naming the file, nothing else."""

from __future__ import annotations

import csv
import faulthandler
import shutil

import ezc3d
import numpy as np
import pytest
from conftest import REPO, SHARED
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from pspb_codegen.recordings import ForcePlate, Recording, RecordingError
from pspb_codegen.recordings.c3d import read_c3d
from pspb_codegen.recordings.marker_csv import read_marker_csv
from pspb_codegen.recordings.opensim import read_forces, read_kinematics, read_mot
from pspb_codegen.recordings.reading import KNOWN_RECORDINGS, read

GAIT = SHARED / "gait"
C3D, WINTER, CSU = (GAIT / n for n in ("bmc_gait.c3d", "winter_tableA1_raw.csv",
                                       "csu_hbm_subject7_raw.csv"))
IK, GRF = (GAIT / f"opensim_subject01_walk1_{n}.mot" for n in ("ik", "grf"))
DATA = REPO / "pspb_codegen" / "recordings" / "data"
pytestmark = pytest.mark.skipif(not C3D.is_file(), reason="shared gait recordings not present")


def refused(call, source, *words: str) -> None:
    """Run ``call``; it must raise a one-line RecordingError starting with ``source``."""
    with pytest.raises(RecordingError) as caught:
        call()
    message = str(caught.value)
    assert "\n" not in message and message.startswith(f"{source}: "), message
    assert all(word in message for word in words), message


def csv_columns(path) -> dict[str, np.ndarray]:
    with open(path, newline="", encoding="utf-8-sig") as fh:
        rows = list(csv.DictReader(fh))
    return {k: np.array([float(r[k]) if r[k].strip() else np.nan for r in rows]) for k in rows[0]}


def mot_columns(path) -> dict[str, np.ndarray]:
    lines = path.read_text().splitlines()
    k = next(i for i, line in enumerate(lines) if line.strip() == "endheader")
    return dict(zip(lines[k + 1].split(), np.loadtxt(lines[k + 2:]).T, strict=True))


# --- C3D ---------------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def bmc() -> tuple[Recording, dict]:
    return read_c3d(C3D), ezc3d.c3d(str(C3D), extract_forceplat_data=True)


@pytest.fixture(scope="module")
def intel(tmp_path_factory):
    """The trial as ezc3d writes it: Intel floats where the original has DEC integers."""
    path = tmp_path_factory.mktemp("c3d") / "intel.c3d"
    ezc3d.c3d(str(C3D)).write(str(path))
    return path


def test_c3d_intel_floats_read_alike(bmc, intel):
    again = read_c3d(intel)
    for name, xyz in bmc[0].markers.positions.items():
        np.testing.assert_allclose(again.markers.positions[name], xyz, atol=1e-6)
    np.testing.assert_allclose(again.plates[1].force_N, bmc[0].plates[1].force_N)


def test_c3d_markers_in_metres_nan_where_unseen(bmc):
    recording, c = bmc
    labels = list(c["parameters"]["POINT"]["LABELS"]["value"])
    points, residuals = c["data"]["points"], c["data"]["meta_points"]["residuals"][0]
    m = recording.markers
    assert (recording.format, m.rate_hz, m.vertical_axis, m.planar) == ("c3d", 100.0, 2, False)
    assert recording.marker_set == "helen-hayes" and len(m.positions) == len(labels) == 33
    np.testing.assert_allclose(m.time_s, np.arange(487) / 100.0)
    knee = labels.index("RKNE")
    for frame in (133, 200, 326):
        np.testing.assert_allclose(m.positions["RKNE"][frame], points[:3, knee, frame] / 1000.0)
    seen = np.zeros(487, bool)
    for i, label in enumerate(labels):
        if labels.index(label) == i:  # repeated labels: the next test
            np.testing.assert_array_equal(np.isnan(m.positions[label]).all(1), residuals[i] < 0)
        seen |= residuals[i] >= 0
    # the PROVENANCE: markers seen in frames 133–326 only
    assert np.flatnonzero(seen)[[0, -1]].tolist() == [133, 326]
    assert np.isfinite(m.positions["RKNE"][133:327]).all()
    assert all(np.isnan(p[:133]).all() and np.isnan(p[327:]).all() for p in m.positions.values())


def test_c3d_repeated_labels_keep_both_markers(bmc):
    recording, c = bmc
    labels = list(c["parameters"]["POINT"]["LABELS"]["value"])
    descriptions = list(c["parameters"]["POINT"]["DESCRIPTIONS"]["value"])
    points = c["data"]["points"][:3] / 1000.0
    positions = recording.markers.positions
    for label in ("RKNE", "RANK", "LKNE", "LANK", "RFOO", "LFOO"):
        first, second = (i for i, name in enumerate(labels) if name == label)
        suffix = descriptions[second].rsplit(".", 1)[-1].lower()  # 'R.Knee.Medial'
        np.testing.assert_allclose(positions[label][200], points[:, first, 200])
        np.testing.assert_allclose(positions[f"{label}_{suffix}"][200], points[:, second, 200])
    assert "RFOO_lateral" in positions and "RKNE_medial" in positions
    gap = np.linalg.norm(positions["RKNE"] - positions["RKNE_medial"], axis=1)
    assert np.nanmin(gap) > 0.05  # the two knee markers sit a knee's width apart


def test_c3d_force_plates(bmc):
    recording, c = bmc
    corners = c["parameters"]["FORCE_PLATFORM"]["CORNERS"]["value"] / 1000.0  # (3, 4, plates)
    assert [p.name for p in recording.plates] == ["FP1", "FP2"]
    for k, (plate, raw) in enumerate(zip(recording.plates, c["data"]["platform"], strict=True)):
        assert plate.rate_hz == 1000.0 and plate.foot is None and plate.force_N.shape == (4870, 3)
        np.testing.assert_allclose(plate.time_s[[0, -1]], [0.0, 4.869])
        np.testing.assert_allclose(plate.force_N[:, 2].max(), raw["force"][2].max())
        assert 700 < plate.force_N[:, 2].max() < 900  # about the subject's weight, upwards
        loaded = raw["force"][2] >= 10
        np.testing.assert_array_equal(np.isnan(plate.cop_m).all(1), ~loaded)
        np.testing.assert_allclose(plate.cop_m[loaded], raw["center_of_pressure"].T[loaded] / 1e3)
        np.testing.assert_allclose(plate.free_moment_Nm[loaded], raw["Tz"][2][loaded] / 1000.0)
        firm = raw["force"][2] > 100  # the centre of pressure lies on the plate
        low, high = corners[:2, :, k].min(1), corners[:2, :, k].max(1)
        assert ((plate.cop_m[firm, :2] >= low) & (plate.cop_m[firm, :2] <= high)).all()
        assert np.abs(plate.free_moment_Nm[loaded]).max() < 20


def test_c3d_marker_mapping(bmc):
    recording = read(C3D, markers={"PELVIS_R": "RASI"})
    np.testing.assert_array_equal(recording.markers.positions["PELVIS_R"],
                                  bmc[0].markers.positions["RASI"])
    assert "RASI" not in recording.markers.positions and recording.marker_set == ""
    refused(lambda: read_c3d(C3D, {"RASI": "R_ASIS"}), C3D, "R_ASIS", "RKNE")
    refused(lambda: read_c3d(C3D, {"RASI": "LASI"}), C3D, "already has a marker RASI")


# --- OpenSim -----------------------------------------------------------------------------------

def test_opensim_kinematics_in_the_package_convention():
    columns = mot_columns(IK)
    recording = read_kinematics(IK)
    a = recording.angles
    assert (recording.format, recording.markers, a.rate_hz) == ("mot", None, 60.0)
    np.testing.assert_allclose(a.time_s, columns["time"], atol=1e-8)
    for name, side in (("right", "r"), ("left", "l")):
        np.testing.assert_array_equal(a.degrees[(name, "knee")], -columns[f"knee_angle_{side}"])
        np.testing.assert_array_equal(a.degrees[(name, "hip")], columns[f"hip_flexion_{side}"])
        np.testing.assert_array_equal(a.degrees[(name, "ankle")], columns[f"ankle_angle_{side}"])
    assert a.degrees[("right", "knee")].max() > 50  # swing flexion is positive now
    assert set(a.coordinates) == set(columns) - {"time"}
    for name, values in a.coordinates.items():
        np.testing.assert_array_equal(values, columns[name])


def test_opensim_radians_are_converted(tmp_path):
    columns = mot_columns(IK)
    table = np.column_stack([v if n == "time" or n.endswith(("_tx", "_ty", "_tz"))
                             else np.radians(v) for n, v in columns.items()])
    path = tmp_path / "ik_radians.mot"
    np.savetxt(path, table, fmt="%.12g", delimiter="\t", comments="",
               header="Coordinates\ninDegrees=no\nendheader\n" + "\t".join(columns))
    a = read_kinematics(path).angles
    np.testing.assert_allclose(a.degrees[("right", "knee")], -columns["knee_angle_r"], atol=1e-8)
    np.testing.assert_allclose(a.coordinates["pelvis_tilt"], columns["pelvis_tilt"], atol=1e-8)
    np.testing.assert_allclose(a.coordinates["pelvis_tx"], columns["pelvis_tx"], atol=1e-12)


def test_opensim_ground_reactions():
    columns = mot_columns(GRF)
    right, left = read_forces(GRF)
    assert (right.name, right.foot, left.name, left.foot) == ("ground_force", "right",
                                                              "1_ground_force", "left")
    assert right.rate_hz == pytest.approx(600.0) and len(right.time_s) == len(columns["time"])
    # the file prints times to 4 decimals: the reader's grid is within that rounding
    assert np.abs(right.time_s - columns["time"]).max() <= 5e-5 + 1e-12
    for plate, prefix in ((right, ""), (left, "1_")):
        stem = f"{prefix}ground_force_"
        loaded = columns[f"{stem}vy"] >= 10
        np.testing.assert_array_equal(np.isnan(plate.cop_m).all(1), ~loaded)
        for k, axis in enumerate("xyz"):
            np.testing.assert_array_equal(plate.force_N[:, k], columns[f"{stem}v{axis}"])
            np.testing.assert_array_equal(plate.cop_m[loaded, k], columns[f"{stem}p{axis}"][loaded])
        np.testing.assert_array_equal(plate.free_moment_Nm, columns[f"{prefix}ground_torque_y"])
    # right heel strike: the vertical force crosses 20 N upwards near 0.618 s (PROVENANCE)
    def crossing(t, f):
        k = next(i for i in range(1, len(f)) if f[i - 1] < 20 <= f[i])
        return t[k - 1] + (20 - f[k - 1]) / (f[k] - f[k - 1]) * (t[k] - t[k - 1])

    found = crossing(right.time_s, right.force_N[:, 1])
    assert found == pytest.approx(crossing(columns["time"], columns["ground_force_vy"]), abs=1e-4)
    assert found == pytest.approx(0.618, abs=2e-3)


def test_read_mot_attaches_the_plates_on_their_own_time_base():
    recording = read_mot(IK, forces=GRF)
    assert [p.foot for p in recording.plates] == ["right", "left"]
    assert (recording.angles.time_s[0], *recording.plates[0].time_s[[0, -1]]) == (0.5, 0, 2.5)
    assert read(IK, forces=GRF).plates[1].name == "1_ground_force"
    assert read_mot(IK).plates == ()


# --- CSV marker tables ----------------------------------------------------------------------

def test_winter_table():
    c, recording = csv_columns(WINTER), read_marker_csv(WINTER)
    m = recording.markers
    assert (recording.format, recording.marker_set, recording.body_mass_kg, m.planar,
            m.vertical_axis, recording.plates) == ("csv", "winter", 55.7, True, 1, ())
    assert m.rate_hz == pytest.approx(69.9, rel=1e-3)
    assert list(m.positions) == ["trunk", "hip", "knee", "ankle", "heel", "toe", "fibula", "mt5"]
    for role, stem in (("trunk", "rib"), ("hip", "hip"), ("toe", "toe"), ("mt5", "mt5")):
        for row in (0, 50, 105):
            expected = [c[f"{stem}_x_cm"][row] / 100, c[f"{stem}_y_cm"][row] / 100, 0.0]
            np.testing.assert_allclose(m.positions[role][row], expected)
    assert np.abs(m.time_s - c["time_s_69.9Hz"]).max() < 1e-5


def test_csu_table_and_its_plate():
    c, recording = csv_columns(CSU), read_marker_csv(CSU)
    m, (plate,) = recording.markers, recording.plates
    assert (recording.marker_set, recording.body_mass_kg, m.rate_hz) == ("csu", 67.2, 100.0)
    stems = {"trunk": "sho", "hip": "gtro", "knee": "lek", "ankle": "lm", "heel": "hee",
             "toe": "mt5"}
    for role, stem in stems.items():
        np.testing.assert_array_equal(m.positions[role][:, 0], c[f"{stem}_x_m"])
        np.testing.assert_array_equal(m.positions[role][:, 1], c[f"{stem}_y_m"])
        assert np.isnan(m.positions[role]).all(1).sum() == np.isnan(c[f"{stem}_x_m"]).sum()
    assert sum(np.isnan(m.positions[r]).all(1).sum() for r in stems) == 11  # PROVENANCE
    np.testing.assert_array_equal(recording.extra["hip_flexion_deg_leg2d_ref"],
                                  c["hip_flexion_deg_leg2d_ref"])
    assert (plate.name, plate.foot) == ("fp2", None) and np.isnan(plate.free_moment_Nm).all()
    np.testing.assert_array_equal(plate.force_N, np.column_stack(
        [c["fp2_Fx_N"], c["fp2_Fy_N"], np.zeros(len(c["time_s"]))]))
    loaded = c["fp2_Fy_N"] >= 10
    expected = c["fp2_Mz_Nm"][loaded] / c["fp2_Fy_N"][loaded]
    np.testing.assert_allclose(plate.cop_m[loaded, 0], expected)
    assert np.isnan(plate.cop_m[~loaded]).all() and (plate.cop_m[loaded, 1:] == 0).all()
    # Mz is about the lab's origin, so the centre of pressure must lie under the foot
    firm = c["fp2_Fy_N"] > 300
    x, heel, toe = plate.cop_m[firm, 0], c["hee_x_m"][firm], c["mt5_x_m"][firm]
    assert np.nanmin(x - np.fmin(heel, toe)) > -0.02 and np.nanmax(x - np.fmax(heel, toe)) < 0.12


def test_mapping_units_bom_and_missing_cells(tmp_path):
    path = tmp_path / "lab.csv"
    path.write_text("\ufefftime_s,sh_x_mm,sh_y_mm,gt_x_mm,gt_y_mm,kn_x_mm,kn_y_mm,an_x_mm,an_y_mm,"
                    "he_x_mm,he_y_mm,to_x_mm,to_y_mm\n"
                    "0.00,1,1400,2,900,3,500,4,100,5,50,6,20\n"
                    "0.01,11,1401,12,901,,501,14,101,15,51,16,21\n"
                    "0.02,21,1402,22,NaN,23,502,24,102,25,52,26,22\n", encoding="utf-8")
    mapping = {"trunk": "sh", "hip": "gt", "knee": "kn", "ankle": "an", "heel": "he", "toe": "to"}
    recording = read(path, markers=mapping)
    m = recording.markers
    assert (recording.marker_set, recording.body_mass_kg, m.rate_hz) == ("mapped", None, 100.0)
    np.testing.assert_allclose(m.positions["trunk"], [[0.001, 1.4, 0], [0.011, 1.401, 0],
                                                      [0.021, 1.402, 0]])
    seen = np.isfinite(np.column_stack([m.positions[r][:, 0] for r in ("knee", "hip", "toe")]))
    np.testing.assert_array_equal(seen, [[1, 1, 1], [0, 1, 1], [1, 0, 1]])
    bom = tmp_path / "csu_bom.csv"
    bom.write_bytes(b"\xef\xbb\xbf" + CSU.read_bytes())
    np.testing.assert_array_equal(read_marker_csv(bom).markers.positions["hip"],
                                  read_marker_csv(CSU).markers.positions["hip"])


# --- by name and by format ----------------------------------------------------------------------

def test_shipped_recordings_by_name():
    assert KNOWN_RECORDINGS == ("winter", "csu")
    for name, file in (("Winter", WINTER), ("CSU", CSU)):
        assert (DATA / file.name).read_bytes() == file.read_bytes()
        shipped, direct = read(name), read_marker_csv(file)
        assert shipped.source == name and shipped.marker_set == name.lower()
        for role, xyz in direct.markers.positions.items():
            np.testing.assert_array_equal(shipped.markers.positions[role], xyz)
    provenance = (DATA / "PROVENANCE.md").read_text()
    assert all(w in provenance for w in (WINTER.name, CSU.name, "CC BY 4.0", "Apache-2.0"))


def test_format_from_the_option_or_the_suffix(tmp_path):
    shutil.copy(IK, tmp_path / "ik.txt"), shutil.copy(IK, tmp_path / "ik.sto")
    assert read(tmp_path / "ik.txt", format="MOT").angles.rate_hz == 60.0
    assert read(tmp_path / "ik.sto").format == "mot"
    refused(lambda: read(tmp_path / "ik.txt"), tmp_path / "ik.txt", ".c3d", "winter")
    refused(lambda: read(IK, format="trc"), IK, "unknown format", "c3d, mot or csv")
    refused(lambda: read(WINTER, forces=GRF), WINTER, "kinematics")
    refused(lambda: read(IK, markers={"hip": "gtro"}), IK, "marker mapping")
    refused(lambda: read("csu", forces=GRF), "csu", "kinematics")


# --- refusals ----------------------------------------------------------------------------------

def test_missing_folder_and_empty_files(tmp_path):
    (tmp_path / "empty.c3d").write_bytes(b"")
    (tmp_path / "empty.mot").write_text("")
    (tmp_path / "empty.csv").write_text("\n\n")
    (tmp_path / "folder.c3d").mkdir()
    cases = [(stem + suffix, word) for stem, word in (("none", "no such file"), ("empty", "empty"))
             for suffix in (".c3d", ".mot", ".csv")] + [("folder.c3d", "folder")]
    for name, word in cases:
        refused(lambda n=name: read(tmp_path / n), tmp_path / name, word)
    refused(lambda: read_forces(tmp_path), tmp_path, "folder")


def test_bad_csv_tables(tmp_path):
    path = tmp_path / "other.csv"
    path.write_text("t,a_x,a_y\n0,1,2\n0.01,1,2\n")
    refused(lambda: read(path), path, "mapping", "trunk", "toe", "a_x")
    mapping = {"trunk": "rib", "hip": "hip", "knee": "knee", "ankle": "ankle", "heel": "heel",
               "toe": "big_toe"}
    refused(lambda: read_marker_csv(WINTER, mapping), WINTER, "big_toe", "rib_x_cm")
    refused(lambda: read_marker_csv(WINTER, {**mapping, "nose": "x"}), WINTER, "nose")
    refused(lambda: read_marker_csv(WINTER, {"hip": "hip"}), WINTER, "trunk")
    text = CSU.read_text().splitlines()
    broken = tmp_path / "broken.csv"
    broken.write_text("\n".join([text[0], text[1].replace("0.66164", "abc"), *text[2:]]))
    refused(lambda: read(broken), broken, "line 2", "sho_x_m", "'abc'")
    gap = tmp_path / "gap.csv"
    gap.write_text("\n".join([text[0], *text[1:50], *text[51:]]))
    refused(lambda: read(gap), gap, "constant rate")


def test_bad_storage_files(tmp_path):
    lines = IK.read_text().splitlines()
    k = lines.index("endheader")
    cases = {
        "no_end.mot": [*lines[:k], *lines[k + 1:]],
        "no_time.mot": [*lines[:k + 1], lines[k + 1].replace("time", "tyme"), *lines[k + 2:]],
        "gap.mot": [line for i, line in enumerate(lines) if i != k + 40],
        "short.mot": lines[:-5],
    }
    knee = lines[k + 1].split("\t").index("knee_angle_r")
    cases["no_knee.mot"] = [line.replace("nColumns=24", "nColumns=23") for line in lines[:k + 1]] \
        + ["\t".join(c for j, c in enumerate(line.split("\t")) if j != knee)
           for line in lines[k + 1:]]
    words = {"no_end.mot": "endheader", "no_time.mot": "'time'", "gap.mot": "nRows=211",
             "short.mot": "nRows=211", "no_knee.mot": "knee_angle_r"}
    for name, body in cases.items():
        (tmp_path / name).write_text("\n".join(body) + "\n")
        refused(lambda n=name: read(tmp_path / n), tmp_path / name, words[name])
    refused(lambda: read_kinematics(GRF), GRF, "hip_flexion_r")
    refused(lambda: read_forces(IK), IK, "ground_force_vx")
    uneven = tmp_path / "uneven.mot"
    uneven.write_text("endheader\ntime\thip_flexion_r\tknee_angle_r\tankle_angle_r\n"
                      + "".join(f"{t}\t1\t2\t3\n" for t in (0, 0.01, 0.02, 0.04, 0.05)))
    refused(lambda: read(uneven), uneven, "constant rate", "from 0.02 to 0.04 s", "rows 3–4")


def test_bad_c3d_files(tmp_path):
    data = C3D.read_bytes()
    # FORCE_PLATFORM:CHANNEL (name, offset, type, 2 dimensions, int16 values) wired to
    # analog channel 99 of 28: ezc3d would index past its channels
    wrong = bytearray(data)
    at = data.index(b"CHANNEL", 512) + 7 + 2 + 2 + 2
    wrong[at:at + 2] = (99).to_bytes(2, "little")
    for name, content, word in (("text.c3d", b"not C3D\n" * 80, "not a readable C3D file"),
                                ("cut.c3d", data[:200_000], "truncated"),
                                ("params.c3d", data[:600], "parameter section"),
                                ("wrong.c3d", bytes(wrong), "channels [99")):
        (tmp_path / name).write_bytes(content)
        refused(lambda n=name: read(tmp_path / n), tmp_path / name, word)


# --- damaged copies --------------------------------------------------------------------------

FILES = {"bmc.c3d": (C3D, read), "intel.c3d": (None, read), "ik.mot": (IK, read),
         "grf.mot": (GRF, read_forces), "winter.csv": (DATA / WINTER.name, read),
         "csu.csv": (DATA / CSU.name, read)}


@pytest.mark.parametrize("name", list(FILES))
@settings(max_examples=30, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_damaged_copies_are_read_or_refused(name, data, tmp_path, intel):
    file, reader = FILES[name]
    original = (file or intel).read_bytes()
    head = 5120 if name.endswith(".c3d") else len(original)  # where C3D keeps its structure
    if data.draw(st.booleans(), label="truncate"):
        damaged = original[:data.draw(st.integers(0, len(original) - 1), label="length")]
    else:
        damaged = bytearray(original)
        limit = data.draw(st.sampled_from([head, len(original)]), label="region")
        for at in data.draw(st.lists(st.integers(0, limit - 1), min_size=1, max_size=8),
                            label="offsets"):
            damaged[at] = data.draw(st.integers(0, 255), label="byte")
    path = tmp_path / name
    path.write_bytes(bytes(damaged))
    faulthandler.dump_traceback_later(120, exit=True)  # a hang fails the run instead of stalling it
    try:
        got = reader(path)
        assert isinstance(got, Recording) or all(isinstance(p, ForcePlate) for p in got)
    except RecordingError as exc:
        assert "\n" not in str(exc) and str(exc).startswith(f"{path}: ")
    finally:
        faulthandler.cancel_dump_traceback_later()
