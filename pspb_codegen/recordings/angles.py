"""Sagittal hip, knee and ankle angles, in degrees, in one convention for every source.

Segment angles are measured in the sagittal plane from the forward
horizontal, counter-clockwise seen with forward to the right and up (Winter's
definition, θ = atan2 of proximal − distal; the foot's of heel → toe).  Then

- hip = thigh − trunk (2-D: the trochanter → rib/shoulder line) or thigh −
  the pelvis' long axis (3-D: the perpendicular, pointing up, to the sacrum →
  ASIS-midpoint line); zero when the thigh is parallel to it, flexion positive;
- knee = thigh − shank, zero when straight, flexion positive;
- ankle = 90° + foot − shank, the foot's axis heel → toe; zero when the
  shank is perpendicular to the heel–toe line, dorsiflexion positive.

The 3-D neutral of the hip is the thigh perpendicular to the ASIS–sacrum line:
with the usual anterior pelvic tilt (ASIS lower than the sacrum) a vertical
thigh reads as a few degrees of flexion, as in the clinical convention.  The
ankle's neutral depends on the heights of the heel and toe markers on the
shoe (a marker-set offset, the same for every stride).

Joint-angle files (:class:`JointAngles`) are already in this convention and
are taken as given.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from .trial import JOINTS, SIDES, Recording, RecordingError

#: The convention every angle here is in, as the outputs state it.
CONVENTION = (
    "sagittal angles in degrees; segments from the forward horizontal, counter-clockwise "
    "with forward to the right and up; hip = thigh - trunk (2-D) or thigh - pelvis "
    "(3-D: perpendicular to the sacrum-to-ASIS-midpoint line), flexion positive; "
    "knee = thigh - shank, flexion positive, 0 straight; ankle = 90 + foot - shank "
    "(foot heel-to-toe), dorsiflexion positive, 0 with the shank perpendicular to the "
    "heel-toe line")
#: A pelvis travelling less than this over the trial is on a treadmill: the
#: progression direction is then taken from the feet.
MIN_TRAVEL_M = 0.5

#: The Helen Hayes label prefix of each side.
SIDE_PREFIX = {"right": "R", "left": "L"}


@dataclass(frozen=True, eq=False)
class AngleSeries:
    """One side's joint angles over a recording.

    Attributes
    ----------
    source : str
    side : str
    time_s : ndarray (n,)
        The marker (or joint-angle file's) time base.
    rate_hz : float
    degrees : mapping of str to ndarray (n,)
        Per joint of :data:`JOINTS`, in :data:`CONVENTION`; NaN where a
        needed marker is unseen.
    plane : str
        How the sagittal plane was found.
    """

    source: str
    side: str
    time_s: np.ndarray
    rate_hz: float
    degrees: Mapping[str, np.ndarray]
    plane: str


@dataclass(frozen=True, eq=False)
class SagittalPlane:
    """The plane angles are measured in: forward (unit, horizontal, lab axes) and up."""

    forward: np.ndarray
    vertical_axis: int
    how: str

    def project(self, xyz: np.ndarray) -> np.ndarray:
        """(n, 3) lab positions → (n, 2) forward and up coordinates."""
        return np.column_stack((xyz @ self.forward, xyz[:, self.vertical_axis]))


#: The shipped 2-D marker sets hold one leg's markers: which one (their PROVENANCE.md).
ONE_LEG = {"winter": "right", "csu": "right"}


def check_side(recording: Recording, side: str) -> str:
    """The side, refused in one line unless it is one of :data:`SIDES` and one the
    recording holds (a shipped 2-D marker set holds one leg, :data:`ONE_LEG`)."""
    if side not in SIDES:
        raise RecordingError(f"{recording.source}: side must be one of {', '.join(SIDES)}, "
                             f"not {side!r}")
    leg = ONE_LEG.get(recording.marker_set)
    if leg is not None and side != leg:
        raise RecordingError(f"{recording.source}: this 2-D recording holds the {leg} leg's "
                             f"markers only, not the {side} one's")
    return side


def find_marker(recording: Recording, name: str, markers: Mapping[str, str] | None = None, *,
                required: bool = True) -> np.ndarray | None:
    """A marker's (n, 3) positions, by its Helen Hayes or role name (``markers`` maps to labels).

    Returns None for an optional marker (``required=False``) absent or never seen.

    Raises
    ------
    RecordingError
        A required marker absent from the file, or NaN throughout.
    """
    label = markers.get(name, name) if markers else name
    shown = name if label == name else f"{label} (for {name})"
    positions = recording.markers.positions if recording.markers is not None else {}
    xyz = positions.get(label)
    if xyz is None:
        if required:
            raise RecordingError(f"{recording.source}: no marker {shown} "
                                 f"(markers: {', '.join(sorted(positions)) or 'none'})")
        return None
    xyz = np.asarray(xyz, dtype=float)
    if not np.isfinite(xyz).any():
        if required:
            raise RecordingError(f"{recording.source}: marker {shown} is never seen "
                                 "(NaN throughout)")
        return None
    return xyz


def _has_label(recording: Recording, name: str, markers: Mapping[str, str] | None) -> bool:
    label = markers.get(name, name) if markers else name
    return recording.markers is not None and label in recording.markers.positions


def sacrum(recording: Recording, markers: Mapping[str, str] | None = None) -> np.ndarray:
    """The sacrum: VSAC (or SACR), else the midpoint of RPSI and LPSI."""
    for name in ("VSAC", "SACR"):
        xyz = find_marker(recording, name, markers, required=False)
        if xyz is not None:
            return xyz
    rpsi = find_marker(recording, "RPSI", markers, required=False)
    lpsi = find_marker(recording, "LPSI", markers, required=False)
    if rpsi is not None and lpsi is not None:
        return (rpsi + lpsi) / 2.0
    for name in ("VSAC", "SACR", "RPSI", "LPSI"):
        if _has_label(recording, name, markers):
            find_marker(recording, name, markers)  # present but never seen: say so
    raise RecordingError(f"{recording.source}: no sacrum marker (VSAC, SACR, or RPSI and LPSI)")


def pelvis_centre(recording: Recording, markers: Mapping[str, str] | None = None) -> np.ndarray:
    """Mean of the two ASIS markers and the sacrum, (n, 3)."""
    rasi = find_marker(recording, "RASI", markers)
    lasi = find_marker(recording, "LASI", markers)
    return (rasi + lasi + sacrum(recording, markers)) / 3.0


def _horizontal(xyz: np.ndarray, vertical_axis: int) -> np.ndarray:
    flat = np.array(xyz, dtype=float)
    flat[:, vertical_axis] = 0.0
    return flat


def sagittal_plane(recording: Recording, markers: Mapping[str, str] | None = None
                   ) -> SagittalPlane:
    """The sagittal plane: progression direction and vertical.

    2-D files: x forward.  3-D: the pelvis centre's horizontal travel from
    its first to its last seen frame (sign and direction); under
    :data:`MIN_TRAVEL_M` (a treadmill), the mean horizontal heel → toe
    direction of the feet instead.
    """
    ms = recording.markers
    if ms is None:
        raise RecordingError(f"{recording.source}: no markers to find the sagittal plane from")
    if ms.planar:
        return SagittalPlane(np.eye(3)[0], ms.vertical_axis, "2-D file (x forward)")
    pelvis = _horizontal(pelvis_centre(recording, markers), ms.vertical_axis)
    seen = np.flatnonzero(np.isfinite(pelvis).all(axis=1))
    if seen.size < 2:
        raise RecordingError(f"{recording.source}: the pelvis markers (RASI, LASI, sacrum) "
                             "are never seen together")
    travel = pelvis[seen[-1]] - pelvis[seen[0]]
    distance = float(np.linalg.norm(travel))
    if distance >= MIN_TRAVEL_M:
        return SagittalPlane(travel / distance, ms.vertical_axis,
                             f"pelvis travel ({distance:.2f} m)")
    total = np.zeros(3)
    for prefix in SIDE_PREFIX.values():
        heel = find_marker(recording, prefix + "HEE", markers, required=False)
        toe = find_marker(recording, prefix + "TOE", markers, required=False)
        if heel is None or toe is None:
            continue
        foot = _horizontal(toe - heel, ms.vertical_axis)
        foot = foot[np.isfinite(foot).all(axis=1)]
        lengths = np.linalg.norm(foot, axis=1)
        total += (foot[lengths > 0] / lengths[lengths > 0, None]).sum(axis=0)
    if not np.linalg.norm(total) > 0:
        raise RecordingError(f"{recording.source}: the pelvis travels {distance:.2f} m and no "
                             "heel and toe markers give the walking direction")
    return SagittalPlane(total / np.linalg.norm(total), ms.vertical_axis,
                         f"feet heel-to-toe direction (pelvis travels {distance:.2f} m)")


def hip_joint_centre(rasi: np.ndarray, lasi: np.ndarray, sacrum_xyz: np.ndarray, side: str,
                     vertical_axis: int) -> np.ndarray:
    """Hip joint centre by Harrington et al. (2007, J Biomech 40:595–602), (n, 3) metres.

    In the pelvis frame (origin at the ASIS midpoint, x anterior, y superior,
    z to the right; PW the inter-ASIS width, PD the ASIS-midpoint-to-sacrum
    depth, mm): x = −0.24 PD − 9.9, y = −0.30 PW − 10.9, z = ±(0.33 PW + 7.3).
    PW and PD are the medians over the seen frames (the pelvis is rigid; a
    per-frame width would pass marker noise into the centre).
    """
    mid = (rasi + lasi) / 2.0
    across = rasi - lasi
    z = across / np.linalg.norm(across, axis=1, keepdims=True)
    ahead = mid - sacrum_xyz
    x = ahead - np.sum(ahead * z, axis=1, keepdims=True) * z
    x /= np.linalg.norm(x, axis=1, keepdims=True)
    y = np.cross(z, x)
    # z × x points up in a right-handed lab; keep it superior whatever the lab's handedness.
    y *= np.where(y[:, vertical_axis:vertical_axis + 1] < 0, -1.0, 1.0)
    width_mm = 1000.0 * float(np.nanmedian(np.linalg.norm(across, axis=1)))
    depth_mm = 1000.0 * float(np.nanmedian(np.sum(ahead * x, axis=1)))
    sign = 1.0 if side == "right" else -1.0
    offset_mm = ((-0.24 * depth_mm - 9.9) * x + (-0.30 * width_mm - 10.9) * y
                 + sign * (0.33 * width_mm + 7.3) * z)
    return mid + offset_mm / 1000.0


def segment_angle(proximal: np.ndarray, distal: np.ndarray) -> np.ndarray:
    """Angle of proximal − distal from the forward horizontal, degrees, (n, 2) sagittal inputs."""
    d = proximal - distal
    return np.degrees(np.arctan2(d[:, 1], d[:, 0]))


def _wrap(degrees: np.ndarray) -> np.ndarray:
    """Into [−180°, 180°): a joint angle is a difference of two segment angles."""
    return (degrees + 180.0) % 360.0 - 180.0


def _joint_centre(recording: Recording, lateral: str, markers: Mapping[str, str] | None
                  ) -> np.ndarray:
    """Midpoint of the lateral and medial markers when the medial one is there, else lateral.

    Chosen per label, not per frame: switching frame by frame between the
    midpoint and the lateral marker would make the centre jump by half the
    joint's width.
    """
    outer = find_marker(recording, lateral, markers)
    inner = find_marker(recording, lateral + "_medial", markers, required=False)
    return outer if inner is None else (outer + inner) / 2.0


def _angles(thigh: np.ndarray, trunk: np.ndarray, shank: np.ndarray, foot: np.ndarray
            ) -> dict[str, np.ndarray]:
    return {"hip": _wrap(thigh - trunk), "knee": _wrap(thigh - shank),
            "ankle": _wrap(90.0 + foot - shank)}


def _planar_angles(recording: Recording, markers: Mapping[str, str] | None
                   ) -> dict[str, np.ndarray]:
    plane = sagittal_plane(recording, markers)
    at = {role: plane.project(find_marker(recording, role, markers))
          for role in ("trunk", "hip", "knee", "ankle", "heel", "toe")}
    thigh = segment_angle(at["hip"], at["knee"])
    return _angles(thigh, segment_angle(at["trunk"], at["hip"]),
                   segment_angle(at["knee"], at["ankle"]), segment_angle(at["toe"], at["heel"]))


def _helen_hayes_angles(recording: Recording, side: str, markers: Mapping[str, str] | None
                        ) -> tuple[dict[str, np.ndarray], str]:
    plane = sagittal_plane(recording, markers)
    p = SIDE_PREFIX[side]
    rasi, lasi = find_marker(recording, "RASI", markers), find_marker(recording, "LASI", markers)
    sac = sacrum(recording, markers)
    hjc = hip_joint_centre(rasi, lasi, sac, side, plane.vertical_axis)
    knee = plane.project(_joint_centre(recording, p + "KNE", markers))
    ankle = plane.project(_joint_centre(recording, p + "ANK", markers))
    heel = plane.project(find_marker(recording, p + "HEE", markers))
    toe = plane.project(find_marker(recording, p + "TOE", markers))
    thigh = segment_angle(plane.project(hjc), knee)
    # The pelvis' long axis: perpendicular (pointing up) to sacrum → ASIS midpoint.
    pelvis = segment_angle(plane.project((rasi + lasi) / 2.0), plane.project(sac)) + 90.0
    return (_angles(thigh, pelvis, segment_angle(knee, ankle), segment_angle(toe, heel)),
            plane.how)


def sagittal_angles(recording: Recording, side: str = "right", *,
                    markers: Mapping[str, str] | None = None) -> AngleSeries:
    """Hip, knee and ankle angles of one side, in :data:`CONVENTION`.

    Computed from the recording as given: filter it first
    (:func:`.filtering.filtered_recording`) for filtered angles.

    Parameters
    ----------
    recording : Recording
        2-D role markers (``trunk``, ``hip``, ``knee``, ``ankle``, ``heel``,
        ``toe``: the one side the file holds, whichever ``side`` is asked),
        Helen Hayes markers (3-D), or joint angles (taken as given).
    side : {"right", "left"}
    markers : mapping of str to str, optional
        File labels standing for the Helen Hayes (or role) names,
        e.g. ``{"VSAC": "SACR", "RTOE": "RMT2"}``.

    Raises
    ------
    RecordingError
        A needed marker absent or never seen, a joint missing from a
        joint-angle file, or a recording with neither markers nor angles.
    """
    check_side(recording, side)
    if recording.angles is not None:
        ja = recording.angles
        missing = [j for j in JOINTS if (side, j) not in ja.degrees]
        if missing:
            raise RecordingError(f"{recording.source}: no {side} {', '.join(missing)} angle in "
                                 "the joint-angle file")
        degrees = {j: np.asarray(ja.degrees[(side, j)], dtype=float) for j in JOINTS}
        return AngleSeries(recording.source, side, np.asarray(ja.time_s, dtype=float),
                           ja.rate_hz, degrees, "joint-angle file (as given)")
    ms = recording.markers
    if ms is None:
        raise RecordingError(f"{recording.source}: neither markers nor joint angles")
    if ms.planar:
        degrees, plane = _planar_angles(recording, markers), "2-D file (x forward)"
    else:
        degrees, plane = _helen_hayes_angles(recording, side, markers)
    return AngleSeries(recording.source, side, np.asarray(ms.time_s, dtype=float), ms.rate_hz,
                       degrees, plane)
