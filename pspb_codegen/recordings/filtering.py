"""Zero-lag low-pass filtering of markers and joint angles (Winter's two-pass Butterworth).

The filter is a 2nd-order Butterworth run forward then backward
(:func:`scipy.signal.filtfilt`): no phase lag, and the magnitude response of the
pair is the square of one pass's.  ``cutoff_hz`` is the −3 dB point of the
PAIR: each pass is designed higher, by Winter's correction (Winter 2009,
section 3.4.4), so that the combined response is exactly 1/√2 at ``cutoff_hz``.

Unseen samples (NaN) are never filtered across: each contiguous run of seen
samples is filtered on its own, then gaps up to ``max_gap_s`` inside the seen
span are bridged by a cubic through the filtered samples either side.  Runs
shorter than :data:`MIN_RUN_SAMPLES` are left as they are (unfiltered): too
short for the filter to mean anything, and refusing them would refuse a whole
trial for one marker's flicker.
"""

from __future__ import annotations

import dataclasses
import itertools
import math

import numpy as np

from .trial import JointAngles, MarkerSet, Recording, RecordingError

#: The cut-off used when none is given (Winter's usual choice for walking markers).
DEFAULT_CUTOFF_HZ = 6.0
#: Unseen stretches up to this long, inside the seen span, are interpolated after filtering.
DEFAULT_MAX_GAP_S = 0.1
#: Winter's correction for a 2nd-order filter run twice.  One pass has
#: |H|² = 1 / (1 + (w / w_design)⁴) (Butterworth, order 2, in the pre-warped
#: frequency w = tan(π f / fs)); two passes give |H|² of one pass.  Asking
#: |H|² = 1/√2 at the cut-off: (w_c / w_design)⁴ = √2 − 1, so
#: w_design = w_c / (√2 − 1)^(1/4) = w_c / 0.802.
TWO_PASS_CORRECTION = (math.sqrt(2.0) - 1.0) ** 0.25
#: Runs of seen samples shorter than this are left unfiltered (a 2nd-order
#: filter has three coefficients; fewer samples than that plus one say nothing).
MIN_RUN_SAMPLES = 4
_ORDER = 2


def _check_cutoff(rate_hz: float, cutoff_hz: float, source: str) -> None:
    """Refuse a cut-off outside (0, rate/2), NaN included, in one line."""
    if not (rate_hz > 0 and math.isfinite(rate_hz)):
        raise RecordingError(f"{source}: sampling rate must be positive, not {rate_hz!r} Hz")
    if not (0.0 < cutoff_hz < rate_hz / 2.0):
        raise RecordingError(
            f"{source}: low-pass cut-off must be above 0 and below half the sampling rate "
            f"({rate_hz / 2.0:g} Hz), not {cutoff_hz!r} Hz")


def design_frequency_hz(rate_hz: float, cutoff_hz: float) -> float:
    """Frequency each of the two passes is designed at, so that the pair is −3 dB at the cut-off.

    Winter's ``cutoff / 0.802``, applied (as Winter does) to the pre-warped
    frequency tan(π f / fs) of the bilinear transform, which makes the
    combined response exactly 1/√2 at ``cutoff_hz``; for f ≪ fs it is
    ``cutoff_hz / 0.802``.  Always below half the rate, since atan < π/2.
    """
    warped = math.tan(math.pi * cutoff_hz / rate_hz) / TWO_PASS_CORRECTION
    return math.atan(warped) * rate_hz / math.pi


def _seen_runs(seen: np.ndarray) -> list[tuple[int, int]]:
    """Start (inclusive) and end (exclusive) of each contiguous run of True."""
    edges = np.diff(np.concatenate(([0], seen.astype(np.int8), [0])))
    return list(zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1), strict=True))


def _filter_column(y: np.ndarray, b: np.ndarray, a: np.ndarray, max_gap: int) -> np.ndarray:
    """Filter one series run by run, then bridge the short interior gaps."""
    from scipy.interpolate import CubicSpline
    from scipy.signal import filtfilt  # SciPy on first use: importing the package stays cheap

    out = np.full(y.shape, np.nan)
    runs = _seen_runs(np.isfinite(y))
    default_pad = 3 * max(len(a), len(b))
    for start, end in runs:
        n = end - start
        if n < MIN_RUN_SAMPLES:
            out[start:end] = y[start:end]
        else:
            # filtfilt's odd extension needs padlen < n: shorten it for short runs.
            out[start:end] = filtfilt(b, a, y[start:end], padlen=min(default_pad, n - 1))
    for (_, gap_start), (gap_end, _) in itertools.pairwise(runs):
        if gap_end - gap_start > max_gap:
            continue
        # A cubic through up to four filtered samples each side of the gap
        # (linear when fewer are there): local, so a long gap elsewhere cannot bend it.
        left = np.arange(max(gap_start - 4, 0), gap_start)
        right = np.arange(gap_end, min(gap_end + 4, y.size))
        left, right = left[np.isfinite(out[left])], right[np.isfinite(out[right])]
        knots = np.concatenate((left, right))
        gap = np.arange(gap_start, gap_end)
        if knots.size >= 4:
            out[gap] = CubicSpline(knots, out[knots])(gap)
        else:
            out[gap] = np.interp(gap, knots, out[knots])
    return out


def lowpass(values: np.ndarray, rate_hz: float, cutoff_hz: float = DEFAULT_CUTOFF_HZ, *,
            max_gap_s: float = DEFAULT_MAX_GAP_S, source: str = "lowpass") -> np.ndarray:
    """Low-pass filter samples with a zero-lag 2nd-order Butterworth, −3 dB at ``cutoff_hz``.

    Parameters
    ----------
    values : array_like (n,) or (n, k)
        Samples along axis 0 (each column filtered on its own); NaN where unseen.
    rate_hz : float
        Sampling rate.
    cutoff_hz : float
        −3 dB point of the forward and backward passes together (each pass is
        designed at :func:`design_frequency_hz`).
    max_gap_s : float
        Unseen stretches up to this long, with seen samples on both sides,
        are interpolated (cubic) after filtering; longer ones, and unseen
        samples before the first or after the last seen one, stay NaN.
    source : str
        Names the data in error messages (the file).

    Returns
    -------
    ndarray
        Same shape as ``values``, float.

    Raises
    ------
    RecordingError
        ``cutoff_hz`` not in (0, rate_hz / 2).
    """
    from scipy.signal import butter  # SciPy on first use: importing the package stays cheap

    _check_cutoff(rate_hz, cutoff_hz, source)
    y = np.asarray(values, dtype=float)
    b, a = butter(_ORDER, design_frequency_hz(rate_hz, cutoff_hz), fs=rate_hz)
    max_gap = math.floor(max_gap_s * rate_hz + 1e-9)
    if y.ndim == 1:
        return _filter_column(y, b, a, max_gap)
    flat = y.reshape(y.shape[0], -1)
    out = np.column_stack([_filter_column(flat[:, k], b, a, max_gap)
                           for k in range(flat.shape[1])])
    return out.reshape(y.shape)


def filtered_recording(recording: Recording, cutoff_hz: float = DEFAULT_CUTOFF_HZ, *,
                       max_gap_s: float = DEFAULT_MAX_GAP_S) -> Recording:
    """The recording with its markers and joint angles low-pass filtered (plates untouched).

    A marker unseen in a frame is NaN in all three coordinates, so the
    coordinates' runs coincide and a bridged gap is bridged in all three.
    Force plates are left raw: their events are threshold crossings.
    """
    markers, angles = recording.markers, recording.angles
    if markers is not None:
        positions = {label: lowpass(xyz, markers.rate_hz, cutoff_hz, max_gap_s=max_gap_s,
                                    source=recording.source)
                     for label, xyz in markers.positions.items()}
        markers = MarkerSet(rate_hz=markers.rate_hz, time_s=markers.time_s, positions=positions,
                            vertical_axis=markers.vertical_axis, planar=markers.planar)
    if angles is not None:
        degrees = {key: lowpass(series, angles.rate_hz, cutoff_hz, max_gap_s=max_gap_s,
                                source=recording.source)
                   for key, series in angles.degrees.items()}
        angles = JointAngles(rate_hz=angles.rate_hz, time_s=angles.time_s, degrees=degrees,
                             coordinates=angles.coordinates)
    if markers is None and angles is None and not cutoff_hz > 0.0:
        # Nothing to filter, but a cut-off that is no cut-off is still refused.
        raise RecordingError(f"{recording.source}: low-pass cut-off must be above 0, "
                             f"not {cutoff_hz!r} Hz")
    return dataclasses.replace(recording, markers=markers, angles=angles)
