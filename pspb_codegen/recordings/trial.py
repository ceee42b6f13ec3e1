"""What a recording holds once read: markers, joint angles, force plates, in one data model.

Every reader (:mod:`.c3d`, :mod:`.opensim`, :mod:`.marker_csv`) returns a
:class:`Recording`; everything downstream (filtering, angles, events, strides)
reads only this model, never a file format.

Units and conventions, whatever the source:

- time in seconds, lengths in metres, forces in newtons, moments in N·m;
- marker and force-plate vectors in the lab's own axes, with
  :attr:`MarkerSet.vertical_axis` saying which axis points up (the
  progression direction is found from the pelvis' motion, not assumed);
- a marker not seen in a frame is NaN in all three coordinates of that frame;
- joint angles read directly (OpenSim inverse kinematics) are converted on
  reading to the package's one convention: hip and knee flexion positive,
  ankle dorsiflexion positive, zero at the anatomical neutral (docs/gait.md).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from ..common import UserError

#: The joints every recording is read for, and the sides.
JOINTS = ("hip", "knee", "ankle")
SIDES = ("right", "left")
#: Each joint's sign convention, as every output states it (docs/gait.md).
CONVENTIONS = {"hip": "flexion positive", "knee": "flexion positive",
               "ankle": "dorsiflexion positive"}


class RecordingError(UserError, ValueError):
    """A recording file that cannot be read or used: the message names the file and what
    is wrong, in one line (``FILE: what is wrong``)."""


@dataclass(frozen=True, eq=False)
class MarkerSet:
    """Marker trajectories sampled at a constant rate.

    Attributes
    ----------
    rate_hz : float
    time_s : ndarray (n,)
        Sample times, ``first + k / rate_hz``.
    positions : mapping of str to ndarray (n, 3)
        Per marker label, metres, in the lab's axes; NaN where the marker was
        not seen.  A 2-D (sagittal) recording has x forward, y up and z = 0.
    vertical_axis : int
        Index of the lab axis that points up (1: y, 2: z).
    planar : bool
        True for a 2-D recording (sagittal coordinates only).
    """

    rate_hz: float
    time_s: np.ndarray
    positions: Mapping[str, np.ndarray]
    vertical_axis: int
    planar: bool


@dataclass(frozen=True, eq=False)
class ForcePlate:
    """One force plate's ground reaction, sampled at a constant rate.

    Attributes
    ----------
    name : str
        As the file names it (``"FP1"``, ``"ground_force"``, ``"fp2"``).
    rate_hz : float
    time_s : ndarray (m,)
    force_N : ndarray (m, 3)
        The force the ground exerts on the foot, lab axes (those of the
        markers when the file has both).
    cop_m : ndarray (m, 3)
        Centre of pressure, metres; NaN where the plate is unloaded or the file
        gives none.
    free_moment_Nm : ndarray (m,)
        Moment about the vertical axis at the centre of pressure; NaN where not
        given.
    foot : str or None
        ``"right"`` or ``"left"`` when the file says whose foot it measures
        (OpenSim's ground-reaction columns), else None (found from the markers).
    """

    name: str
    rate_hz: float
    time_s: np.ndarray
    force_N: np.ndarray  # noqa: N815 (the unit in the name, as the records spell it)
    cop_m: np.ndarray
    free_moment_Nm: np.ndarray  # noqa: N815
    foot: str | None = None


@dataclass(frozen=True, eq=False)
class JointAngles:
    """Joint angles read directly from a file (OpenSim inverse kinematics).

    Attributes
    ----------
    rate_hz : float
    time_s : ndarray (n,)
    degrees : mapping of (side, joint) to ndarray (n,)
        ``("right", "knee")`` etc., in the package's convention (hip and knee
        flexion, ankle dorsiflexion positive).
    coordinates : mapping of str to ndarray (n,)
        Every column of the file as it is there (OpenSim's names and signs;
        rotations in degrees, translations in metres), for what needs the
        pelvis' motion.
    """

    rate_hz: float
    time_s: np.ndarray
    degrees: Mapping[tuple[str, str], np.ndarray]
    coordinates: Mapping[str, np.ndarray]


@dataclass(frozen=True, eq=False)
class Recording:
    """A lab recording as read: what it holds, from which file.

    Attributes
    ----------
    source : str
        The file (as the user gave it).
    format : str
        ``"c3d"``, ``"mot"`` or ``"csv"``.
    markers : MarkerSet or None
    angles : JointAngles or None
        Only for files that hold joint angles rather than markers.
    plates : tuple of ForcePlate
        Empty when the recording has no force plate.
    body_mass_kg : float or None
        When the file (or its shipped provenance) states it.
    marker_set : str
        Which marker set the labels were recognised as (``"helen-hayes"``,
        ``"winter"``, ``"csu"``, ``"mapped"``) or ``""`` for angle files.
    extra : mapping of str to ndarray
        Columns a file carries beside its markers that tests and docs compare
        with (e.g. the CSU lab's own hip angle), by their file names.
    """

    source: str
    format: str
    markers: MarkerSet | None
    angles: JointAngles | None
    plates: tuple[ForcePlate, ...] = ()
    body_mass_kg: float | None = None
    marker_set: str = ""
    extra: Mapping[str, np.ndarray] = field(default_factory=dict)
