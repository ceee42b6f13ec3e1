"""Heel strikes and toe-offs of one side: from force plates where the foot is on one, else markers.

Force plates: heel strike where the vertical force crosses
:data:`CONTACT_THRESHOLD_N` upwards, toe-off where it crosses it downwards,
interpolated linearly between samples.  A plate whose :attr:`ForcePlate.foot`
is None is assigned, contact by contact, to the foot whose heel (else ankle)
marker is nearest the centre of pressure at the contact's start; in a 2-D
file, which holds one side's markers, every contact is that side's.

Markers (Zeni et al. 2008, Gait & Posture 27:710–714): heel strike at the
maxima of the heel's forward distance from the pelvis centre (2-D: from the
hip marker), toe-off at the minima of the toe's; maxima closer than
:data:`MIN_STRIKE_SPACING_S` are one, and each is placed between samples by
the parabola through its three samples.

A marker event within half that spacing of a plate event of the same kind is
the same event: the plate's time is listed (a plate measures contact; Zeni's
estimate is typically some tens of ms early or late: bmc_gait.c3d's right heel
strike is 2.084 s on the plate, 2.032 s by the markers), and the marker
estimates are kept beside, for the strides that need them (:mod:`.cycles`).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from .angles import SIDE_PREFIX, check_side, find_marker, pelvis_centre, sagittal_plane
from .trial import SIDES, ForcePlate, Recording

#: Vertical force above which a foot is on the plate, N.
CONTACT_THRESHOLD_N = 20.0
#: Two heel strikes (or toe-offs) of one foot are at least this far apart, s.
MIN_STRIKE_SPACING_S = 0.4
#: Unloaded spells shorter than this inside a contact are noise around the threshold, s.
_MIN_UNLOADED_S = 0.05
#: Complete contacts shorter than this are not a foot's stance (a graze, a blip), s.
_MIN_CONTACT_S = 0.1
#: A Zeni maximum less prominent than this (m) is marker noise, not a step.
_MIN_PROMINENCE_M = 0.02
#: The centre of pressure at a contact's start: median over its first this long, s.
_COP_WINDOW_S = 0.05
#: A marker and a plate event of the same kind closer than this are one event, s.
SAME_EVENT_S = MIN_STRIKE_SPACING_S / 2.0
FORCE_PLATE, MARKERS = "force plate", "markers"


@dataclass(frozen=True, eq=False)
class GaitEvents:
    """One side's events, in seconds, sorted, each with where it came from.

    Attributes
    ----------
    source : str
    side : str
    heel_strikes_s, toe_offs_s : ndarray
        Each from a plate where the foot was on one, else from the markers.
    heel_strike_sources, toe_off_sources : tuple of str
        ``"force plate"`` or ``"markers"``, one per event.
    marker_heel_strikes_s, marker_toe_offs_s : ndarray
        Every marker (Zeni) estimate, those a plate event replaced included:
        a stride not bounded by two plate heel strikes takes all its events
        from these (:mod:`.cycles`), so that its duration never mixes the two
        methods' different biases.  Empty without markers.
    """

    source: str
    side: str
    heel_strikes_s: np.ndarray
    heel_strike_sources: tuple[str, ...]
    toe_offs_s: np.ndarray
    toe_off_sources: tuple[str, ...]
    marker_heel_strikes_s: np.ndarray
    marker_toe_offs_s: np.ndarray

    def marker_time(self, t: float, marker_times: np.ndarray) -> float:
        """The marker estimate of the event at ``t`` (``t`` itself when markers saw none)."""
        if marker_times.size:
            nearest = marker_times[np.argmin(np.abs(marker_times - t))]
            if abs(nearest - t) < SAME_EVENT_S:
                return float(nearest)
        return float(t)


def _crossing(t: np.ndarray, f: np.ndarray, i: int, level: float) -> float:
    """Time between samples i and i+1 where f crosses ``level`` (linear)."""
    return float(t[i] + (level - f[i]) / (f[i + 1] - f[i]) * (t[i + 1] - t[i]))


def plate_contacts(plate: ForcePlate, vertical_axis: int,
                   threshold_n: float = CONTACT_THRESHOLD_N
                   ) -> list[tuple[float | None, float | None]]:
    """(heel strike, toe-off) of each contact on a plate; None where the record cuts it.

    A contact loaded at the plate record's first sample has no heel strike,
    one still loaded at its last no toe-off.  Unloaded spells shorter than
    0.05 s are bridged and complete contacts shorter than 0.1 s dropped
    (noise around the threshold).
    """
    t = np.asarray(plate.time_s, dtype=float)
    f = np.nan_to_num(np.asarray(plate.force_N, dtype=float)[:, vertical_axis])
    loaded = f >= threshold_n
    change = np.flatnonzero(np.diff(loaded.astype(np.int8)))
    contacts: list[list[float | None]] = []
    if loaded[0]:
        contacts.append([None, None])
    for i in change:
        if loaded[i + 1]:
            contacts.append([_crossing(t, f, i, threshold_n), None])
        elif contacts:
            contacts[-1][1] = _crossing(t, f, i, threshold_n)
    merged: list[list[float | None]] = []
    for on, off in contacts:
        if merged and merged[-1][1] is not None and on is not None \
                and on - merged[-1][1] < _MIN_UNLOADED_S:
            merged[-1][1] = off
        else:
            merged.append([on, off])
    return [(on, off) for on, off in merged
            if on is None or off is None or off - on >= _MIN_CONTACT_S]


def _foot_on_plate(recording: Recording, plate: ForcePlate, start: float,
                   markers: Mapping[str, str] | None) -> str | None:
    """Whose foot a contact is: the heel (else ankle) marker nearest the centre of pressure."""
    ms = recording.markers
    t = np.asarray(plate.time_s, dtype=float)
    window = (t >= start) & (t <= start + _COP_WINDOW_S)
    cop = np.asarray(plate.cop_m, dtype=float)[window]
    cop = cop[np.isfinite(cop).all(axis=1)]
    if cop.size == 0:
        return None
    horizontal = [k for k in range(3) if k != ms.vertical_axis]
    centre = np.median(cop, axis=0)[horizontal]
    best, best_distance = None, np.inf
    for side in SIDES:
        xyz = None
        for name in ("HEE", "ANK"):
            xyz = find_marker(recording, SIDE_PREFIX[side] + name, markers, required=False)
            if xyz is not None:
                break
        if xyz is None:
            continue
        at = np.array([np.interp(start, ms.time_s, xyz[:, k], left=np.nan, right=np.nan)
                       for k in horizontal])
        distance = float(np.linalg.norm(at - centre))
        if distance < best_distance:
            best, best_distance = side, distance
    return best


def force_plate_events(recording: Recording, side: str, *,
                       markers: Mapping[str, str] | None = None,
                       threshold_n: float = CONTACT_THRESHOLD_N
                       ) -> tuple[list[float], list[float]]:
    """Heel strikes and toe-offs of ``side`` on the recording's plates (seconds, sorted)."""
    ms = recording.markers
    strikes: list[float] = []
    offs: list[float] = []
    for plate in recording.plates:
        if ms is not None:
            vertical = ms.vertical_axis
        else:
            # No markers (an OpenSim forces file): the axis carrying the body's weight.
            vertical = int(np.argmax(np.nansum(np.abs(plate.force_N), axis=0)))
        for on, off in plate_contacts(plate, vertical, threshold_n):
            foot = plate.foot
            if foot is None and ms is not None:
                start = on if on is not None else float(plate.time_s[0])
                foot = side if ms.planar else _foot_on_plate(recording, plate, start, markers)
            if foot != side:
                continue
            if on is not None:
                strikes.append(on)
            if off is not None:
                offs.append(off)
    return sorted(strikes), sorted(offs)


def _extrema(t: np.ndarray, signal: np.ndarray, rate_hz: float) -> list[float]:
    """Maxima of a signal, seen run by seen run, refined to sub-sample time by a parabola."""
    from scipy.signal import find_peaks  # SciPy on first use: importing the package stays cheap

    found: list[float] = []
    seen = np.isfinite(signal)
    edges = np.diff(np.concatenate(([0], seen.astype(np.int8), [0])))
    distance = max(1, round(MIN_STRIKE_SPACING_S * rate_hz))
    for start, end in zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1), strict=True):
        y = signal[start:end]
        if y.size < 3:
            continue
        for k in find_peaks(y, distance=distance, prominence=_MIN_PROMINENCE_M)[0]:
            before, at, after = y[k - 1], y[k], y[k + 1]
            curvature = before - 2.0 * at + after
            shift = 0.5 * (before - after) / curvature if curvature < 0 else 0.0
            found.append(float(t[start + k] + shift / rate_hz))
    return found


def marker_events(recording: Recording, side: str, *,
                  markers: Mapping[str, str] | None = None) -> tuple[list[float], list[float]]:
    """Heel strikes and toe-offs by Zeni et al. (2008) from the (filtered) markers, seconds."""
    ms = recording.markers
    plane = sagittal_plane(recording, markers)
    if ms.planar:
        pelvis, heel, toe = (find_marker(recording, role, markers)
                             for role in ("hip", "heel", "toe"))
    else:
        pelvis = pelvis_centre(recording, markers)
        heel = find_marker(recording, SIDE_PREFIX[side] + "HEE", markers)
        toe = find_marker(recording, SIDE_PREFIX[side] + "TOE", markers)
    t = np.asarray(ms.time_s, dtype=float)
    heel_ahead = (heel - pelvis) @ plane.forward
    toe_ahead = (toe - pelvis) @ plane.forward
    return _extrema(t, heel_ahead, ms.rate_hz), _extrema(t, -toe_ahead, ms.rate_hz)


def _merge(plate: list[float], marker: list[float]) -> tuple[np.ndarray, tuple[str, ...]]:
    """Plate events, and the marker events no plate event stands for."""
    kept = [(t, FORCE_PLATE) for t in plate]
    kept += [(t, MARKERS) for t in marker if not any(abs(t - p) < SAME_EVENT_S for p in plate)]
    kept.sort()
    return np.array([t for t, _ in kept], dtype=float), tuple(s for _, s in kept)


def gait_events(recording: Recording, side: str = "right", *,
                markers: Mapping[str, str] | None = None,
                threshold_n: float = CONTACT_THRESHOLD_N) -> GaitEvents:
    """Heel strikes and toe-offs of one side, from the plates and (where none) the markers.

    Give the filtered recording (:func:`.filtering.filtered_recording`):
    Zeni's extrema are found on the markers as given.

    Parameters
    ----------
    recording : Recording
    side : {"right", "left"}
    markers : mapping of str to str, optional
        File labels standing for the Helen Hayes (or role) names.
    threshold_n : float
        Vertical force of a contact.

    Raises
    ------
    RecordingError
        A needed marker absent or never seen, or a bad side.
    """
    check_side(recording, side)
    plate_on, plate_off = force_plate_events(recording, side, markers=markers,
                                             threshold_n=threshold_n)
    marker_on: list[float] = []
    marker_off: list[float] = []
    if recording.markers is not None:
        marker_on, marker_off = marker_events(recording, side, markers=markers)
    strikes, strike_sources = _merge(plate_on, marker_on)
    offs, off_sources = _merge(plate_off, marker_off)
    return GaitEvents(recording.source, side, strikes, strike_sources, offs, off_sources,
                      np.array(marker_on, dtype=float), np.array(marker_off, dtype=float))
