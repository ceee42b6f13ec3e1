"""The lab: joint moments and powers of a recorded walk (inverse dynamics of a recording).

Role
    What a gait lab computes from a recording: the leg model
    (:mod:`pspb_codegen.dynamics`, built from a segment table of
    :mod:`pspb_codegen.spec` and the body's mass and segment lengths) driven
    by the recording's joint angles, hip motion and ground reaction
    (:mod:`pspb_codegen.recordings`), giving each joint's moment and power
    over the trial, per stride, and their mean ± SD over the strides on a
    0–100 % cycle (:func:`recording_dynamics`).
In
    A :class:`~pspb_codegen.recordings.Recording` with a force plate, the
    body mass (and height), a segment table, the low-pass cut-off.
Out
    :class:`RecordingDynamics`: typed arrays.  Nothing here writes a file or
    formats text (``dynamics.json`` and the figures are
    :mod:`pspb_codegen.report`'s).
Where new things go
    New analyses of recorded motion that need both the recordings and the
    models (joint work, impulses, other segment chains).  A sibling of
    :mod:`pspb_codegen.design` in the layers: the two do not import each other.
    docs/inverse_dynamics.md documents the conventions and the checks.
"""

from .inverse_dynamics import (
    JOINTS,
    QUANTITIES,
    RecordingDynamics,
    recording_dynamics,
    segments_used,
)

__all__ = [
    "JOINTS",
    "QUANTITIES",
    "RecordingDynamics",
    "recording_dynamics",
    "segments_used",
]
