"""From a recording to the strides of one side: filter, angles, events, strides, mean ± SD.

The chain: :func:`.filtering.filtered_recording` (markers, or a joint-angle
file's angles, at ``cutoff_hz``) → :func:`.angles.sagittal_angles` →
:func:`.events.gait_events` (plates where the foot is on one, else Zeni's
marker events) → :func:`.cycles.cut_strides` → mean and SD per joint.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .angles import CONVENTION, check_side, sagittal_angles
from .cycles import PERCENT, Stride, cut_strides, stride_statistics
from .events import GaitEvents, gait_events
from .filtering import DEFAULT_CUTOFF_HZ, filtered_recording
from .reading import read
from .trial import Recording, RecordingError


@dataclass(frozen=True, eq=False)
class GaitData:
    """One side of a recording, as strides of hip, knee and ankle.

    Attributes
    ----------
    source : str
        The file.
    side : str
    cutoff_hz : float
        Low-pass cut-off of the markers (or joint angles), the −3 dB point of
        the two passes together.
    convention : str
        The angle convention (:data:`.angles.CONVENTION`).
    plane : str
        How the sagittal plane was found.
    time_s : ndarray (n,)
        The angles' time base.
    angles : mapping of str to ndarray (n,)
        Filtered angle per joint, degrees; NaN where unseen.
    events : GaitEvents
        Every heel strike and toe-off found, with its origin.
    strides : tuple of Stride
        The complete strides, in time order.
    percent : ndarray (101,)
        0, 1, …, 100.
    mean : mapping of str to ndarray (101,)
    sd : mapping of str to ndarray (101,) or None
        Sample SD across strides; None with one stride.
    cycle_duration_s : float
        Mean stride duration.
    toe_off_fraction : float
        Mean toe-off, as a fraction of the stride.
    body_mass_kg : float or None
    """

    source: str
    side: str
    cutoff_hz: float
    convention: str
    plane: str
    time_s: np.ndarray
    angles: Mapping[str, np.ndarray]
    events: GaitEvents
    strides: tuple[Stride, ...]
    percent: np.ndarray
    mean: Mapping[str, np.ndarray]
    sd: Mapping[str, np.ndarray] | None
    cycle_duration_s: float
    toe_off_fraction: float
    body_mass_kg: float | None


def gait_data(recording: Recording, *, side: str = "right",
              cutoff_hz: float = DEFAULT_CUTOFF_HZ,
              markers: Mapping[str, str] | None = None) -> GaitData:
    """Filter a recording, compute one side's joint angles, find its events, cut its strides.

    Parameters
    ----------
    recording : Recording
        Markers (2-D roles or Helen Hayes) with or without force plates, or
        joint angles with force plates (OpenSim's IK result with its forces
        file).
    side : {"right", "left"}
    cutoff_hz : float
        Low-pass cut-off (−3 dB of the zero-lag pair), applied to the markers,
        or to the joint angles of a joint-angle file.
    markers : mapping of str to str, optional
        File labels standing for the Helen Hayes (or role) names.

    Raises
    ------
    RecordingError
        A bad side or cut-off, a needed marker missing, no way to find
        events (joint angles without plates or markers), no complete stride.
    """
    check_side(recording, side)
    if recording.markers is None and not recording.plates:
        raise RecordingError(f"{recording.source}: no force plate and no markers to find heel "
                             "strikes and toe-offs from (give the forces file)")
    if recording.markers is None and all(p.foot is None for p in recording.plates):
        raise RecordingError(f"{recording.source}: the force plates do not say whose foot they "
                             "measure and there are no markers to tell")
    filtered = filtered_recording(recording, cutoff_hz)
    angles = sagittal_angles(filtered, side, markers=markers)
    events = gait_events(filtered, side, markers=markers)
    strides = cut_strides(angles, events)
    mean, sd = stride_statistics(strides)
    return GaitData(
        source=recording.source, side=side, cutoff_hz=float(cutoff_hz), convention=CONVENTION,
        plane=angles.plane, time_s=angles.time_s, angles=angles.degrees, events=events,
        strides=strides, percent=PERCENT.copy(), mean=mean, sd=sd,
        cycle_duration_s=float(np.mean([s.duration_s for s in strides])),
        toe_off_fraction=float(np.mean([s.toe_off_fraction for s in strides])),
        body_mass_kg=recording.body_mass_kg)


def read_recording(source: str | Path, *, format: str | None = None,
                   forces: str | Path | None = None, side: str = "right",
                   cutoff_hz: float = DEFAULT_CUTOFF_HZ,
                   markers: Mapping[str, str] | None = None) -> GaitData:
    """A recording read and cut into one side's strides: what ``gait`` plans on.

    Parameters
    ----------
    source : str or Path
        A ``.c3d``, ``.mot``/``.sto`` or ``.csv`` file, or a shipped recording
        (``"winter"``, ``"csu"``).
    format : {"c3d", "mot", "csv"}, optional
        Instead of the file's suffix.
    forces : str or Path, optional
        The ground-reaction ``.mot`` of an OpenSim kinematics file.
    side : {"right", "left"}
    cutoff_hz : float
        The markers' (or angles') low-pass cut-off: the −3 dB point of the
        forward and backward passes together.
    markers : mapping of str to str, optional
        A C3D's labels for the Helen Hayes names, or a CSV's column stems for
        the 2-D roles (trunk, hip, knee, ankle, heel, toe).

    Examples
    --------
    >>> data = pspb_codegen.read_recording("csu")      # doctest: +SKIP
    >>> len(data.strides), data.mean["knee"].shape     # doctest: +SKIP
    (2, (101,))
    """
    recording = read(source, format=format, forces=forces, markers=markers)
    return gait_data(recording, side=side, cutoff_hz=cutoff_hz)
