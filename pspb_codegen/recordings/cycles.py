"""Every complete stride of a side, each joint time-normalised to 101 points, and their mean ± SD.

A stride runs from a heel strike to the next heel strike of the same foot,
with exactly one toe-off between them (none, or two, means an event was
missed), and every joint angle seen from the sample at or before its start
to the sample at or after its end.  Strides cut by the ends of the visible
frames, or holding unseen frames, are not strides.

A stride takes its three events from one method: from the plates when both
heel strikes are plate events (the toe-off too when a plate saw it), else
from the markers (Zeni), even where a plate saw one of its heel strikes.
Zeni's heel strike is biased (some tens of ms early) where the plate is not:
a stride from a plate strike to a Zeni strike would be short by that bias
(bmc_gait.c3d's right stride: 0.919 s mixed, 0.971 s from the markers).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from .angles import AngleSeries
from .events import FORCE_PLATE, MARKERS, GaitEvents
from .trial import JOINTS, RecordingError

#: Points of a time-normalised stride: 0 %, 1 %, …, 100 %.
POINTS = 101
#: The percent-of-cycle axis of every normalised curve.
PERCENT = np.linspace(0.0, 100.0, POINTS)


@dataclass(frozen=True, eq=False)
class Stride:
    """One complete stride.

    Attributes
    ----------
    start_s, end_s : float
        Heel strike and the next heel strike of the same foot.
    toe_off_s : float
    duration_s : float
    toe_off_fraction : float
        (toe-off − start) / duration.
    events : str
        ``"force plate"`` if both heel strikes came from a plate, else ``"markers"``.
    degrees : mapping of str to ndarray (101,)
        Per joint, at 0 %, 1 %, …, 100 % of the stride (linear interpolation
        of the filtered angle).
    """

    start_s: float
    end_s: float
    toe_off_s: float
    duration_s: float
    toe_off_fraction: float
    events: str
    degrees: Mapping[str, np.ndarray]


def _seen_throughout(angles: AngleSeries, start: float, end: float) -> bool:
    """Every joint finite from the sample at or before ``start`` to the one at or after ``end``."""
    t = angles.time_s
    first = int(np.searchsorted(t, start, side="right")) - 1
    last = int(np.searchsorted(t, end, side="left"))
    if first < 0 or last >= t.size:
        return False
    return all(np.isfinite(angles.degrees[j][first:last + 1]).all() for j in JOINTS)


def _times(values: np.ndarray) -> str:
    return ", ".join(f"{v:.3f}" for v in values) or "none"


def cut_strides(angles: AngleSeries, events: GaitEvents) -> tuple[Stride, ...]:
    """Every complete stride of the side, in time order.

    Raises
    ------
    RecordingError
        No complete stride: the message names the file and side and lists
        the events found and the span where the angles are seen.
    """
    strikes, offs = events.heel_strikes_s, events.toe_offs_s
    strides = []
    for k in range(len(strikes) - 1):
        start, end = float(strikes[k]), float(strikes[k + 1])
        between = offs[(offs > start) & (offs < end)]
        if between.size != 1:
            continue
        both_plate = (events.heel_strike_sources[k] == FORCE_PLATE
                      and events.heel_strike_sources[k + 1] == FORCE_PLATE)
        if not both_plate:
            start = events.marker_time(start, events.marker_heel_strikes_s)
            end = events.marker_time(end, events.marker_heel_strikes_s)
            marked = events.marker_toe_offs_s
            marked = marked[(marked > start) & (marked < end)]
            between = marked if marked.size == 1 else between
        if not (start < between[0] < end) or not _seen_throughout(angles, start, end):
            continue
        duration = end - start
        at = start + duration * PERCENT / 100.0
        strides.append(Stride(
            start_s=start, end_s=end, toe_off_s=float(between[0]), duration_s=duration,
            toe_off_fraction=(float(between[0]) - start) / duration,
            events=FORCE_PLATE if both_plate else MARKERS,
            degrees={j: np.interp(at, angles.time_s, angles.degrees[j]) for j in JOINTS}))
    if not strides:
        seen = np.all([np.isfinite(angles.degrees[j]) for j in JOINTS], axis=0)
        span = (f"{angles.time_s[seen][0]:.3f}–{angles.time_s[seen][-1]:.3f} s"
                if seen.any() else "never")
        raise RecordingError(
            f"{angles.source}: no complete {angles.side} stride (heel strikes at "
            f"{_times(strikes)} s, toe-offs at {_times(offs)} s; all angles seen {span})")
    return tuple(strides)


def stride_statistics(strides: tuple[Stride, ...]
                      ) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray] | None]:
    """Mean (101,) per joint across strides, and the sample SD (ddof 1), None for one stride."""
    stacked = {j: np.stack([s.degrees[j] for s in strides]) for j in JOINTS}
    mean = {j: curves.mean(axis=0) for j, curves in stacked.items()}
    if len(strides) < 2:
        return mean, None
    return mean, {j: curves.std(axis=0, ddof=1) for j, curves in stacked.items()}
