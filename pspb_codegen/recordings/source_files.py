"""Reading a recording's file: its bytes or text, refused in one line, and its sampling rate.

What every reader (:mod:`.c3d`, :mod:`.opensim`, :mod:`.marker_csv`) needs
before it parses anything.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from .trial import RecordingError

_NUMBER = re.compile(r"[+-]?\d*\.?(\d*)")


def read_bytes(path: str | Path, what: str) -> bytes:
    """The bytes of a recording file.

    Raises
    ------
    RecordingError
        A missing file, a folder, an empty file, one that cannot be read; the
        message names the file (and ``what`` it should be).
    """
    source, file = str(path), Path(path)
    if file.is_dir():
        raise RecordingError(f"{source}: is a folder, not {what}")
    try:
        raw = file.read_bytes()
    except FileNotFoundError:
        raise RecordingError(f"{source}: no such file") from None
    except OSError as exc:
        raise RecordingError(f"{source}: cannot be read ({exc.strerror or exc})") from None
    if not raw:
        raise RecordingError(f"{source}: the file is empty")
    return raw


def read_text(path: str | Path, what: str) -> str:
    """The text of a recording file (UTF-8, a byte-order mark allowed).

    Parameters
    ----------
    path : str or Path
    what : str
        What the file should be, for the messages (``"an OpenSim Storage file"``).

    Raises
    ------
    RecordingError
        A missing file, a folder, an empty file, bytes that are not UTF-8 text.
    """
    source = str(path)
    raw = read_bytes(path, what)
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise RecordingError(f"{source}: not UTF-8 text (byte {exc.start}): not {what}") from None
    if not text.strip():
        raise RecordingError(f"{source}: the file is empty")
    return text


def sampling_rate(time: np.ndarray, printed: Sequence[str], source: str, column: str) -> float:
    """The rate of a time column, refused unless its samples are evenly spaced.

    Even means: every step and every sample within 1e-6 of a step of the
    uniform grid through the first and last samples, or within the rounding
    of the digits the times are printed with (OpenSim prints 600 Hz as
    0.0017, 0.0033…), but never further than a quarter of a step (a dropped
    sample always counts).

    Parameters
    ----------
    time : ndarray (n,)
    printed : sequence of str
        The times as the file writes them (for the rounding).
    source, column : str
        For the messages.
    """
    if len(time) < 2:
        raise RecordingError(f"{source}: {len(time)} row(s): a sampling rate needs two samples")
    if not np.isfinite(time).all():
        raise RecordingError(f"{source}: the {column} column has missing or non-finite times")
    step = (time[-1] - time[0]) / (len(time) - 1)
    if not step > 0:
        raise RecordingError(f"{source}: the {column} column does not increase")
    digits = [_NUMBER.fullmatch(t.strip()) for t in printed]
    # writers drop trailing zeros (0, 0.005, 0.0067): the longest decimals tell the rounding
    rounding = 0.0 if None in digits else 0.5 * 10.0 ** -max(len(d[1]) for d in digits)
    slack = min(max(2.02 * rounding, 1e-6 * step), 0.25 * step)
    off_grid = np.abs(time - (time[0] + step * np.arange(len(time))))
    steps = np.abs(np.diff(time) - step)
    if steps.max() > slack:  # point at the step furthest from the usual one
        usual = float(np.median(np.diff(time)))
        k = int(np.argmax(np.abs(np.diff(time) - usual))) + 1
        raise RecordingError(f"{source}: not sampled at a constant rate: {column} goes from "
                             f"{time[k - 1]:.6g} to {time[k]:.6g} s (data rows {k}–{k + 1}), "
                             f"the usual step being {usual:.6g} s; resample it")
    if off_grid.max() > slack:
        k = int(np.argmax(off_grid))
        raise RecordingError(f"{source}: not sampled at a constant rate: {column} = {time[k]:.6g}"
                             f" s (data row {k + 1}) is off the {1 / step:.6g} Hz grid; "
                             "resample it")
    return float(1.0 / step)
