"""Lab recordings: C3D, OpenSim Storage and marker tables read, filtered, turned into
sagittal joint angles and cut into strides.

Role
    Where a gait comes from when it is not one hand-cut hip stride.  One
    reader per format returns a :class:`Recording` (markers, joint angles,
    force plates in one data model); the processing low-pass filters the
    markers, computes hip, knee and ankle angles in one convention, finds
    heel strikes and toe-offs, and cuts every complete stride of a side.
In
    A file (``.c3d``, ``.mot``/``.sto``, ``.csv``) or a shipped recording's name.
Out
    :class:`Recording`; then the strides of a side, each time-normalised to
    101 points, their mean ± SD per joint; and, for a recording with a force
    plate, the leg model's inputs (:func:`leg_inputs`: angles, their rates and
    accelerations, the hip's motion, the ground's load).
Where new things go
    A new format: a reader module returning a :class:`Recording`; a new marker
    set: its labels and angle definitions beside the others.  Nothing here
    plans or fits (that is :mod:`pspb_codegen.design`).
"""

from .filtering import DEFAULT_CUTOFF_HZ, TWO_PASS_CORRECTION, design_frequency_hz, lowpass
from .joint_strides import GaitData, gait_data, read_recording
from .leg_input import leg_inputs
from .leg_input_angles import GAIT2392_HEIGHT_M, GAIT2392_HIP_IN_PELVIS_M, height_geometry
from .leg_loads import BASE_COLUMNS, LOAD_COLUMNS, LegInputs, central_derivatives
from .reading import KNOWN_RECORDINGS, read
from .trial import (
    CONVENTIONS,
    JOINTS,
    SIDES,
    ForcePlate,
    JointAngles,
    MarkerSet,
    Recording,
    RecordingError,
)

__all__ = [
    "BASE_COLUMNS",
    "CONVENTIONS",
    "DEFAULT_CUTOFF_HZ",
    "GAIT2392_HEIGHT_M",
    "GAIT2392_HIP_IN_PELVIS_M",
    "JOINTS",
    "KNOWN_RECORDINGS",
    "LOAD_COLUMNS",
    "SIDES",
    "TWO_PASS_CORRECTION",
    "ForcePlate",
    "GaitData",
    "JointAngles",
    "LegInputs",
    "MarkerSet",
    "Recording",
    "RecordingError",
    "central_derivatives",
    "design_frequency_hz",
    "gait_data",
    "height_geometry",
    "leg_inputs",
    "lowpass",
    "read",
    "read_recording",
]
