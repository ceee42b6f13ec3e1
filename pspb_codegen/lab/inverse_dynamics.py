"""A recording's joint moments and powers: over the trial, per stride, mean ± SD over strides.

The chain: :func:`pspb_codegen.recordings.leg_inputs` (filtered angles, their
rates and accelerations, the hip's motion, the plate's load, segment lengths)
→ :func:`pspb_codegen.dynamics.leg_model_from_segments` (the segment table's
fractions × body mass and those lengths) →
:func:`pspb_codegen.dynamics.leg_inverse_dynamics` (the generated kernels) →
moments per kg, powers τ·q̇ per kg; the strides are those
:func:`pspb_codegen.recordings.gait_data` cuts (the same events as ``gait``),
each time-normalised to 101 points.

Conventions (docs/inverse_dynamics.md): moments of the proximal segment on
the distal one, hip flexor, knee flexor and ankle dorsiflexor positive, N·m/kg;
power W/kg, positive where the moment does work on the joint's motion.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from .. import recordings
from ..common import SettingError
from ..dynamics import LegModel, leg_inverse_dynamics, leg_model_from_segments
from ..recordings import LegInputs, Recording, RecordingError, leg_inputs
from ..spec import SegmentTable, winter_segment_table

JOINTS = ("hip", "knee", "ankle")
#: What is given per joint, with its unit.
QUANTITIES = {"angle_deg": "deg", "moment_Nm_kg": "N·m/kg", "power_W_kg": "W/kg"}
_POINTS = 101


@dataclass(frozen=True, eq=False)
class StrideCycle:
    """One stride's curves on 0, 1, …, 100 % of its cycle.

    Attributes
    ----------
    start_s, end_s, toe_off_s : float
    events : str
        ``"force plate"`` or ``"markers"``.
    curves : mapping of str to mapping of str to ndarray (101,)
        ``curves[quantity][joint]``, quantities of :data:`QUANTITIES`.
    """

    start_s: float
    end_s: float
    toe_off_s: float
    events: str
    curves: Mapping[str, Mapping[str, np.ndarray]]


@dataclass(frozen=True, eq=False)
class RecordingDynamics:
    """A recording's inverse dynamics.

    Attributes
    ----------
    source, side : str
    mass_kg : float
    height_m : float or None
    cutoff_hz : float
    segments : SegmentTable
    model : LegModel
    inputs : LegInputs
    time_s : ndarray (n,)
    series : mapping of str to mapping of str to ndarray (n,)
        ``series[quantity][joint]`` over the trial; NaN where an input is
        (an unseen marker, the trial's last samples for the differences).
    strides : tuple of StrideCycle
    percent : ndarray (101,)
    mean, sd : mapping of str to mapping of str to ndarray (101,)
        Over the strides; ``sd`` None with one stride.
    toe_off_fraction : float
        Mean over the strides.
    """

    source: str
    side: str
    mass_kg: float
    height_m: float | None
    cutoff_hz: float
    segments: SegmentTable
    model: LegModel
    inputs: LegInputs
    time_s: np.ndarray
    series: Mapping[str, Mapping[str, np.ndarray]]
    strides: tuple[StrideCycle, ...]
    percent: np.ndarray
    mean: Mapping[str, Mapping[str, np.ndarray]]
    sd: Mapping[str, Mapping[str, np.ndarray]] | None
    toe_off_fraction: float


def _positive(value: float | None, option: str, unit: str, *, required: bool) -> float | None:
    if value is None:
        if required:
            raise SettingError(f"{option} is required ({unit})")
        return None
    if not (math.isfinite(value) and value > 0):
        raise SettingError(f"{option} must be a positive number of {unit}, not {value!r}")
    return float(value)


def check_body(mass_kg: float | None, height_m: float | None) -> tuple[float, float | None]:
    """The body mass (required) and height (optional), refused unless positive and finite."""
    return (_positive(mass_kg, "--mass", "kg", required=True),
            _positive(height_m, "--height", "m", required=False))


def segments_used(segments: SegmentTable) -> dict:
    """The table's leg fractions as the records give them (``dynamics.json["segments"]``)."""
    return {"source": segments.source,
            **{key: {"segment": row.name, "definition": row.definition, **row.fractions()}
               for key, row in segments.leg().items()}}


def _torques(model: LegModel, inputs: LegInputs) -> np.ndarray:
    """(n, 3) N·m where every input is finite, NaN elsewhere (the kernels take finite rows)."""
    stacked = np.column_stack((inputs.q, inputs.qd, inputs.qdd, inputs.base, inputs.load))
    good = np.isfinite(stacked).all(axis=1)
    tau = np.full((inputs.time_s.size, 3), np.nan)
    if good.any():
        tau[good] = leg_inverse_dynamics(model, inputs.q[good], inputs.qd[good],
                                         inputs.qdd[good], inputs.base[good], inputs.load[good])
    return tau


def _normalised(t: np.ndarray, values: np.ndarray, start: float, end: float) -> np.ndarray:
    at = start + (end - start) * np.linspace(0.0, 1.0, _POINTS)
    return np.interp(at, t, values, left=np.nan, right=np.nan)


def _strides(recording: Recording, side: str, cutoff_hz: float, time: np.ndarray,
             series: Mapping[str, Mapping[str, np.ndarray]]) -> tuple[StrideCycle, ...]:
    """The strides ``gait`` cuts that the moments cover without a gap."""
    data = recordings.gait_data(recording, side=side, cutoff_hz=cutoff_hz)
    cycles = []
    for stride in data.strides:
        curves = {q: {j: _normalised(time, series[q][j], stride.start_s, stride.end_s)
                      for j in JOINTS} for q in QUANTITIES}
        if all(np.isfinite(c).all() for per in curves.values() for c in per.values()):
            cycles.append(StrideCycle(stride.start_s, stride.end_s, stride.toe_off_s,
                                      stride.events, curves))
    if not cycles:
        raise RecordingError(
            f"{recording.source}: no complete {side} stride where the joint moments are known "
            f"(strides {', '.join(f'{s.start_s:.3f}–{s.end_s:.3f} s' for s in data.strides)}; "
            f"moments over {time[0]:.3f}–{time[-1]:.3f} s)")
    return tuple(cycles)


def _statistics(strides: tuple[StrideCycle, ...]):
    stacked = {q: {j: np.stack([s.curves[q][j] for s in strides]) for j in JOINTS}
               for q in QUANTITIES}
    mean = {q: {j: c.mean(axis=0) for j, c in per.items()} for q, per in stacked.items()}
    if len(strides) < 2:
        return mean, None
    return mean, {q: {j: c.std(axis=0, ddof=1) for j, c in per.items()}
                  for q, per in stacked.items()}


def recording_dynamics(recording: Recording, *, mass_kg: float, side: str = "right",
                       cutoff_hz: float = 6.0, height_m: float | None = None,
                       segments: SegmentTable | None = None,
                       hip_in_pelvis_m: tuple[float, float, float] | None = None
                       ) -> RecordingDynamics:
    """Joint moments and powers of one side of a recording with a force plate.

    Parameters
    ----------
    recording : Recording
        2-D markers with a force plate (the CSU lab's trial), or OpenSim
        inverse kinematics with its ground reactions.
    mass_kg : float
        Body mass.
    side : {"right", "left"}
    cutoff_hz : float
        Low-pass cut-off of markers (angles) and plate alike.
    height_m : float, optional
        Body height: needed without markers (segment lengths, the hip's
        place in the pelvis); with markers the lengths come from them.
    segments : SegmentTable, optional
        Default: Winter's (:func:`pspb_codegen.spec.winter_segment_table`).
    hip_in_pelvis_m : (x, y, z), optional
        The hip joint centre in the pelvis frame for a joint-angle recording.

    Raises
    ------
    SettingError
        A mass or height that is not positive and finite.
    RecordingError
        What :func:`pspb_codegen.recordings.leg_inputs` and
        :func:`pspb_codegen.recordings.gait_data` refuse; no stride covered
        by the moments.
    """
    mass, height = check_body(mass_kg, height_m)
    table = segments if segments is not None else winter_segment_table()
    inputs = leg_inputs(recording, side=side, cutoff_hz=cutoff_hz, height_m=height,
                        hip_in_pelvis_m=hip_in_pelvis_m)
    lengths = inputs.lengths_m
    model = leg_model_from_segments(table, mass, lengths["thigh"], lengths["shank"],
                                    lengths["foot"], foot_axis=inputs.foot_axis)
    tau = _torques(model, inputs)
    series = {"angle_deg": {j: np.degrees(inputs.q[:, k]) for k, j in enumerate(JOINTS)},
              "moment_Nm_kg": {j: tau[:, k] / mass for k, j in enumerate(JOINTS)},
              "power_W_kg": {j: tau[:, k] * inputs.qd[:, k] / mass
                             for k, j in enumerate(JOINTS)}}
    strides = _strides(recording, side, cutoff_hz, inputs.time_s, series)
    mean, sd = _statistics(strides)
    toe_off = float(np.mean([(s.toe_off_s - s.start_s) / (s.end_s - s.start_s)
                             for s in strides]))
    return RecordingDynamics(
        source=recording.source, side=side, mass_kg=mass, height_m=height,
        cutoff_hz=float(cutoff_hz), segments=table, model=model, inputs=inputs,
        time_s=inputs.time_s, series=series, strides=strides,
        percent=np.linspace(0.0, 100.0, _POINTS), mean=mean, sd=sd, toe_off_fraction=toe_off)
