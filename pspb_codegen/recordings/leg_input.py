"""From a recording to what the leg model's inverse dynamics takes: q, q̇, q̈, the base, the load.

The leg model (:mod:`pspb_codegen.dynamics`, docs/inverse_dynamics.md) is a
planar thigh–shank–foot chain hanging from the hip joint centre, seen from the
subject's right, x forward, y up, counter-clockwise positive.  Its inputs, per
sample:

- ``q`` (hip, knee, ankle) in radians: hip and knee flexion, ankle
  dorsiflexion positive — the angles of :mod:`.angles`, in the same
  convention (the leg model's absolute angles, from the downward vertical,
  are thigh θ1 = φ + hip, shank θ2 = θ1 − knee, foot θ3 = θ2 + ankle);
- ``base`` = (ax, ay, φ, φ̇, φ̈): the hip joint centre's lab acceleration
  (m/s²) and the pelvis (or trunk) angle φ the hip angle is measured from
  (rad, 0 upright, counter-clockwise positive) with its derivatives;
- ``load`` = (fx, fy, px, py, mz): the ground's force on the foot (N) at the
  point (px, py) relative to the hip joint centre (m), and a moment mz (N·m).

Every signal, markers and force plate alike, is low-pass filtered at the one
``cutoff_hz`` (:func:`.filtering.lowpass`: a 2nd-order Butterworth forward and
backward, the cut-off the −3 dB point of the pair) before it is
differentiated; rates and accelerations are central differences
(:func:`central_derivatives`).

Two routes:

*2-D markers with a force plate* (the CSU lab's trial): the hip joint centre
is the hip (greater trochanter) marker, φ the trunk line's angle (hip marker →
trunk marker) minus 90°; the segment lengths are the markers' mean distances
over the trial (hip–knee, knee–ankle, ankle–foot front marker), the foot's
centre-of-mass line is where its markers put it (the ankle → front-marker
direction in the heel–toe frame, mean over the trial).  The plate's load is
placed on the model's foot where the markers see it relative to the ankle:
the rigid model with mean lengths puts the ankle up to a centimetre away
from the ankle marker, and a centre of pressure taken relative to the hip
instead would move the ankle's moment arm by that much (some 0.03 N·m/kg at
the ankle in stance).

*Joint angles with ground reactions* (OpenSim inverse kinematics with its
``_grf.mot``): ``q`` from the file, φ = ``pelvis_tilt``; the hip joint centre
is the pelvis origin (``pelvis_tx``, ``pelvis_ty``, ``pelvis_tz``) plus the
hip's location in the pelvis, rotated by the pelvis' three rotations and
projected on the sagittal plane: by default gait2392's ``hip_r`` location,
(−0.0707, −0.0661, ±0.0835) m in the pelvis frame of its unscaled model (a
subject 1.80 m tall, 75.16 kg), scaled by height / 1.80 m
(:data:`GAIT2392_HIP_IN_PELVIS_M`).  Segment lengths from the height (Winter's
fractions, :data:`pspb_codegen.spec.WINTER_LENGTH_FRACTIONS`); the foot's
centre-of-mass line from gait2392's ankle → metatarsophalangeal joint
(:data:`GAIT2392_ANKLE_TO_MTP_M`, scaled the same way).  The forces are
filtered at their own rate and interpolated onto the angles' times; the
analysed span is where both files have data.
"""

from __future__ import annotations

import math

import numpy as np

from .angles import check_side, find_marker, sagittal_angles, segment_angle
from .filtering import DEFAULT_MAX_GAP_S, filtered_recording
from .leg_input_angles import angle_inputs
from .leg_loads import LegInputs, assemble, filtered_wrench, side_plates
from .trial import Recording, RecordingError


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=1, keepdims=True)


def _perpendicular(v: np.ndarray) -> np.ndarray:
    """Each (x, y) turned 90° counter-clockwise."""
    return np.column_stack((-v[:, 1], v[:, 0]))


def chain_ankle(q_absolute: np.ndarray, thigh_m: float, shank_m: float) -> np.ndarray:
    """The rigid model's ankle relative to the hip, (n, 2), from θ1 and θ2 (columns 0, 1).

    A segment at θ (counter-clockwise from the downward vertical) points along
    (sin θ, −cos θ).
    """
    t1, t2 = q_absolute[:, 0], q_absolute[:, 1]
    return np.column_stack((thigh_m * np.sin(t1) + shank_m * np.sin(t2),
                            -thigh_m * np.cos(t1) - shank_m * np.cos(t2)))


def _absolute(q: np.ndarray, phi: np.ndarray) -> np.ndarray:
    """θ1, θ2, θ3 from q and φ."""
    t1 = phi + q[:, 0]
    t2 = t1 - q[:, 1]
    return np.column_stack((t1, t2, t2 + q[:, 2]))


def _mean_distance(a: np.ndarray, b: np.ndarray, what: str, source: str) -> float:
    d = np.linalg.norm(a - b, axis=1)
    d = d[np.isfinite(d)]
    if d.size == 0 or not np.mean(d) > 0:
        raise RecordingError(f"{source}: the {what} markers are never seen apart")
    return float(np.mean(d))


def _bridge(values: np.ndarray, max_gap: int) -> np.ndarray:
    """Unseen stretches of at most ``max_gap`` samples inside the seen span, linearly
    interpolated between the raw samples either side (n, k)."""
    out = np.array(values, dtype=float)
    for k in range(out.shape[1]):
        y = out[:, k]
        seen = np.isfinite(y)
        if seen.all() or seen.sum() < 2:
            continue
        edges = np.diff(np.concatenate(([0], (~seen).astype(np.int8), [0])))
        for start, end in zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1),
                              strict=True):
            if start > 0 and end < y.size and end - start <= max_gap:
                y[start:end] = np.interp(np.arange(start, end), [start - 1, end],
                                         [y[start - 1], y[end]])
    return out


def _bridged(recording: Recording) -> Recording:
    """The recording with its markers' short gaps bridged before any filtering.

    The angles of ``gait`` filter each seen run on its own and bridge the gaps
    after (:mod:`.filtering`); differentiated twice, the ends of short runs
    between gaps become spikes in the accelerations (on the CSU trial, 0.2 N·m/kg
    at the hip near 7.4 s).  Bridged first, the filter runs across them.
    """
    import dataclasses

    ms = recording.markers
    max_gap = math.floor(DEFAULT_MAX_GAP_S * ms.rate_hz + 1e-9)
    positions = {label: _bridge(xyz, max_gap) for label, xyz in ms.positions.items()}
    return dataclasses.replace(recording, markers=dataclasses.replace(ms, positions=positions))


def _planar_inputs(recording: Recording, side: str, cutoff_hz: float) -> LegInputs:
    """The 2-D marker route (module docstring)."""
    filtered = filtered_recording(_bridged(recording), cutoff_hz)
    ms = filtered.markers
    angles = sagittal_angles(filtered, side)
    at = {role: find_marker(filtered, role)[:, :2]
          for role in ("trunk", "hip", "knee", "ankle", "heel", "toe")}
    front_role = "mt5" if "mt5" in ms.positions else "toe"
    front = find_marker(filtered, front_role)[:, :2]
    q = np.radians(np.column_stack([angles.degrees[j] for j in ("hip", "knee", "ankle")]))
    phi = np.radians(segment_angle(at["trunk"], at["hip"]) - 90.0)
    lengths = {"thigh": _mean_distance(at["hip"], at["knee"], "hip and knee", recording.source),
               "shank": _mean_distance(at["knee"], at["ankle"], "knee and ankle",
                                       recording.source),
               "foot": _mean_distance(front, at["ankle"], f"ankle and {front_role}",
                                      recording.source)}
    forward = _unit(at["toe"] - at["heel"])
    segment = _unit(front - at["ankle"])
    axis = np.column_stack((np.sum(segment * forward, axis=1),
                            np.sum(segment * _perpendicular(forward), axis=1)))
    axis = np.nanmean(axis, axis=0)
    axis /= np.linalg.norm(axis)
    rate, time = ms.rate_hz, np.asarray(ms.time_s, dtype=float)
    wrench = filtered_wrench(recording, side, 0, ms.vertical_axis, time, cutoff_hz)
    # The load placed on the model's foot where the markers see it relative to the
    # ankle (module docstring): the origin moves with the model's ankle error.
    model_ankle = at["hip"] + chain_ankle(_absolute(q, phi), lengths["thigh"], lengths["shank"])
    point = model_ankle - at["ankle"]
    return assemble(recording.source, side, cutoff_hz, rate, time, q, phi, at["hip"],
                     wrench, point, lengths, (float(axis[0]), float(axis[1])),
                     f"markers: mean segment lengths over the trial; foot line ankle to "
                     f"{front_role}", "the hip (greater trochanter) marker")


def leg_inputs(recording: Recording, *, side: str = "right", cutoff_hz: float = 6.0,
               height_m: float | None = None,
               hip_in_pelvis_m: tuple[float, float, float] | None = None) -> LegInputs:
    """The leg model's inputs from a recording with a force plate.

    Parameters
    ----------
    recording : Recording
        2-D markers (the roles of :mod:`.marker_csv`) with a force plate, or
        joint angles with pelvis coordinates and ground reactions (OpenSim).
    side : {"right", "left"}
    cutoff_hz : float
        Low-pass cut-off of every signal (−3 dB of the forward-backward pair).
    height_m : float, optional
        Body height: needed for joint-angle recordings (lengths, hip offset).
    hip_in_pelvis_m : (x, y, z), optional
        The hip joint centre in the pelvis frame (metres, OpenSim's axes),
        instead of gait2392's scaled by height.

    Raises
    ------
    RecordingError
        No force plate (or none for the side), a needed marker or pelvis
        coordinate missing, no height for a joint-angle file, a 3-D marker
        recording, a cut-off outside (0, rate / 2).
    """
    check_side(recording, side)
    if recording.angles is not None:
        return angle_inputs(recording, side, cutoff_hz, height_m, hip_in_pelvis_m)
    if recording.markers is None:
        raise RecordingError(f"{recording.source}: neither markers nor joint angles")
    if not recording.markers.planar:
        raise RecordingError(f"{recording.source}: joint moments from 3-D markers (C3D) are "
                             "not supported yet: give a 2-D marker CSV or OpenSim inverse "
                             "kinematics with its forces")
    side_plates(recording, side)  # refused before the filtering
    return _planar_inputs(recording, side, cutoff_hz)
