"""The leg model's inputs from joint angles with ground reactions (OpenSim), :mod:`.leg_input`'s
second route: the hip joint centre from the pelvis' motion, lengths from the height.
"""

from __future__ import annotations

import math

import numpy as np

from ..spec import WINTER_LENGTH_FRACTIONS
from .angles import sagittal_angles
from .filtering import filtered_recording, lowpass
from .leg_loads import LegInputs, assemble, cut, filtered_wrench, side_plates
from .trial import Recording, RecordingError

#: gait2392's hip joint centre in its pelvis frame (x forward, y up, z right), metres,
#: for its unscaled model of a subject :data:`GAIT2392_HEIGHT_M` tall (the right hip;
#: the left one mirrors z).
GAIT2392_HIP_IN_PELVIS_M = (-0.0707, -0.0661, 0.0835)
#: The height of gait2392's unscaled model (OpenSim documentation: "about 1.8 m
#: tall and ... a mass of 75.16 kg").
GAIT2392_HEIGHT_M = 1.80
#: gait2392's ankle (talus origin) to its metatarsophalangeal joint in the foot's
#: frame at zero ankle angle (forward, up), metres: the subtalar joint at
#: (−0.04877, −0.04195) in the talus, the MTP joint at (0.1788, −0.002) in the
#: calcaneus.  Winter's foot segment runs from the malleolus to the metatarsal
#: head; this is its direction and length for a joint-angle recording.
GAIT2392_ANKLE_TO_MTP_M = (-0.04877 + 0.1788, -0.04195 - 0.002)
_PELVIS = ("pelvis_tilt", "pelvis_list", "pelvis_rotation", "pelvis_tx", "pelvis_ty",
           "pelvis_tz")



def _rotation(tilt: np.ndarray, list_: np.ndarray, rotation: np.ndarray) -> np.ndarray:
    """(n, 3, 3): gait2392's pelvis rotation, body-fixed z (tilt), x (list), y (rotation)."""
    def rz(a):
        c, s = np.cos(a), np.sin(a)
        o, i = np.zeros_like(a), np.ones_like(a)
        return np.stack([np.stack([c, -s, o], -1), np.stack([s, c, o], -1),
                         np.stack([o, o, i], -1)], -2)

    def rx(a):
        c, s = np.cos(a), np.sin(a)
        o, i = np.zeros_like(a), np.ones_like(a)
        return np.stack([np.stack([i, o, o], -1), np.stack([o, c, -s], -1),
                         np.stack([o, s, c], -1)], -2)

    def ry(a):
        c, s = np.cos(a), np.sin(a)
        o, i = np.zeros_like(a), np.ones_like(a)
        return np.stack([np.stack([c, o, s], -1), np.stack([o, i, o], -1),
                         np.stack([-s, o, c], -1)], -2)

    return rz(tilt) @ rx(list_) @ ry(rotation)


def height_geometry(height_m: float) -> tuple[dict[str, float], tuple[float, float]]:
    """Segment lengths from body height (Winter's fractions; the foot from gait2392 scaled).

    Returns
    -------
    lengths : dict
        ``thigh`` 0.245 H, ``shank`` 0.246 H, ``foot`` gait2392's ankle → MTP
        length × H / 1.80 m.
    foot_axis : (float, float)
        The unit direction of that line in the foot frame.
    """
    forward, up = GAIT2392_ANKLE_TO_MTP_M
    scale = height_m / GAIT2392_HEIGHT_M
    foot = math.hypot(forward, up)
    return ({"thigh": WINTER_LENGTH_FRACTIONS["thigh"] * height_m,
             "shank": WINTER_LENGTH_FRACTIONS["shank"] * height_m, "foot": foot * scale},
            (forward / foot, up / foot))


def angle_inputs(recording: Recording, side: str, cutoff_hz: float, height_m: float | None,
                  hip_in_pelvis_m: tuple[float, float, float] | None) -> LegInputs:
    """The joint-angle route (module docstring)."""
    source = recording.source
    coordinates = recording.angles.coordinates
    missing = [c for c in _PELVIS if c not in coordinates]
    if missing:
        raise RecordingError(f"{source}: no {', '.join(missing)} column: the hip joint "
                             "centre's motion comes from the pelvis'")
    if height_m is None:
        raise RecordingError(f"{source}: a joint-angle recording needs the body height "
                             "(--height): the segment lengths and the hip's place in the "
                             "pelvis scale with it")
    plates = side_plates(recording, side)
    filtered = filtered_recording(recording, cutoff_hz)
    angles = sagittal_angles(filtered, side)
    rate = angles.rate_hz
    time = np.asarray(angles.time_s, dtype=float)
    pelvis = {c: lowpass(coordinates[c], rate, cutoff_hz, source=source) for c in _PELVIS}
    if hip_in_pelvis_m is None:
        scale = height_m / GAIT2392_HEIGHT_M
        x, y, z = GAIT2392_HIP_IN_PELVIS_M
        offset = np.array([x, y, z if side == "right" else -z]) * scale
        how = (f"gait2392's hip in the pelvis ({x}, {y}, {'+' if side == 'right' else '-'}{z})"
               f" m x {height_m:g} / {GAIT2392_HEIGHT_M:g} m")
    else:
        offset = np.asarray(hip_in_pelvis_m, dtype=float)
        how = f"the given hip in the pelvis ({', '.join(f'{v:g}' for v in offset)}) m"
    rotation = _rotation(*(np.radians(pelvis[c]) for c in _PELVIS[:3]))
    hip = np.column_stack([pelvis[c] for c in _PELVIS[3:]]) + rotation @ offset
    q = np.radians(np.column_stack([angles.degrees[j] for j in ("hip", "knee", "ankle")]))
    phi = np.radians(pelvis["pelvis_tilt"])
    start = max(float(p.time_s[0]) for p in plates)
    end = min(float(p.time_s[-1]) for p in plates)
    span = (time >= start - 1e-9) & (time <= end + 1e-9)
    if span.sum() < 3:
        raise RecordingError(f"{source}: the angles ({time[0]:g}–{time[-1]:g} s) and the "
                             f"forces ({start:g}–{end:g} s) hardly overlap")
    wrench = filtered_wrench(recording, side, 0, 1, time, cutoff_hz)
    lengths, axis = height_geometry(height_m)
    keep = np.flatnonzero(span)
    # Differentiated over the whole angle record, then cut to the forces' span:
    # the filter and the differences see no artificial end inside the span.
    inputs = assemble(source, side, cutoff_hz, rate, time, q, phi, hip[:, :2], wrench,
                       np.zeros((time.size, 2)), lengths, axis,
                       f"height {height_m:g} m: thigh {WINTER_LENGTH_FRACTIONS['thigh']} H, "
                       f"shank {WINTER_LENGTH_FRACTIONS['shank']} H (Winter 2009, Fig. 4.1), "
                       "foot line gait2392's ankle to MTP scaled", how)
    return cut(inputs, keep)


