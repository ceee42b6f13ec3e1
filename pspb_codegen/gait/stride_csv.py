"""The text of a stride CSV: its dialect, header and columns, as numbers.

What a spreadsheet or a lab script writes varies: a UTF-8 byte-order mark
(Excel's default), commas, tabs or semicolons (then decimal commas), header
names in any case.  :func:`read_columns` accepts all of these and returns the
time and angle columns as written (seconds or percent turned into seconds,
the angle in the file's units); whether they are one stride is
:func:`pspb_codegen.gait.strides.check_stride`'s question.
"""

from __future__ import annotations

import csv
import math

import numpy as np

from ..common import UserError

TIME_COLUMNS = ("time_s", "time")
PERCENT_COLUMNS = ("percent_cycle", "percent")
DEFAULT_ANGLE_COLUMN = "hip_flexion_deg"
#: Column separators: the one the header uses most, commas on a tie (Excel writes ';'
#: where ',' is the decimal mark; with ';' or a tab, a decimal comma is read as a point).
SEPARATORS = (",", "\t", ";")
#: What a stride CSV may look like, for the refusals that must say it.
ACCEPTED_CSV = ("a header row with a time column, time_s or time (seconds), or a percent-of-"
                "cycle column, percent_cycle or percent, with --cycle-duration; names in any "
                "case; columns separated by commas, tabs or semicolons")
MIN_SAMPLES = 20


class GaitDataError(UserError, ValueError):
    """A stride file cannot be used; the message names the file and the problem."""


def read_columns(text: str, source: str, *, column: str | None = None,
                 cycle_duration: float | None = None) -> tuple[np.ndarray, np.ndarray, str]:
    """Time (s) and angle (the file's units) of a stride CSV, and the angle column's name.

    Parameters
    ----------
    text : str
        The file's text.
    source : str
        Where it comes from, for the messages.
    column : str, optional
        The angle column (any case); by default the only column besides the
        time columns, else ``hip_flexion_deg``.
    cycle_duration : float, optional
        Seconds of the stride, for a file that gives time as percent of the cycle.

    Raises
    ------
    GaitDataError
        One line, ``SOURCE: problem``: an empty file, two columns of one name
        (in any case), a row of another width than the header, no time column
        (the message says what is accepted), a missing or ambiguous angle
        column, non-numeric or non-finite values, fewer than
        :data:`MIN_SAMPLES` samples, time not strictly increasing.
    """
    lines = text.removeprefix("\ufeff").splitlines()  # Excel's UTF-8 byte-order mark
    first = next((line for line in lines if line.strip()), "")
    sep = max(SEPARATORS, key=first.count)
    rows = [row for row in csv.reader(lines, delimiter=sep) if row and any(c.strip() for c in row)]
    if not rows:
        raise GaitDataError(f"{source}: the file is empty")
    header = [h.strip() for h in rows[0]]
    names = [h.lower() for h in header]  # matched in any case, quoted as written
    body = rows[1:]

    def fail(problem: str) -> GaitDataError:
        return GaitDataError(f"{source}: {problem}")

    for i, name_i in enumerate(names):
        if name_i in names[:i]:
            raise fail(f"two columns are named {header[names.index(name_i)]!r} and "
                       f"{header[i]!r}: names are read in any case; rename one")
    for line, row in enumerate(rows[1:], 2):
        if len(row) != len(header):
            raise fail(f"line {line}: {len(row)} field(s), the header has {len(header)}")

    time_name = next((c for c in TIME_COLUMNS if c in names), None)
    percent_name = next((c for c in PERCENT_COLUMNS if c in names), None)
    if time_name is None and percent_name is None:
        raise fail(f"no time column among {', '.join(map(repr, header))}; a stride CSV has "
                   f"{ACCEPTED_CSV}")
    if time_name is None and cycle_duration is None:
        raise fail(f"the file gives time as {_quoted(header, names, percent_name)} (percent "
                   "of the cycle): give the stride's duration with --cycle-duration SECONDS")
    if time_name is not None and cycle_duration is not None:
        raise fail(f"the file has a time column ({_quoted(header, names, time_name)}); "
                   "--cycle-duration is only for files that give time as percent of the cycle")
    if cycle_duration is not None and not (math.isfinite(cycle_duration) and cycle_duration > 0):
        raise fail(f"cycle duration must be a positive number of seconds, got {cycle_duration}")
    others = [n for n in names if n not in TIME_COLUMNS + PERCENT_COLUMNS]
    if column is not None:
        if column.strip().lower() not in names:
            raise fail(f"no column {column!r} (columns: {', '.join(header)}; any case)")
        angle_name = column.strip().lower()
    elif len(others) == 1:
        angle_name = others[0]
    elif DEFAULT_ANGLE_COLUMN in others:
        angle_name = DEFAULT_ANGLE_COLUMN
    elif not others:
        raise fail("no angle column besides the time column")
    else:
        listed = ", ".join(header[names.index(n)] for n in others)
        raise fail(f"several angle columns ({listed}): choose one with --column NAME")

    def numbers(lower: str) -> np.ndarray:
        index = names.index(lower)
        col = header[index]
        values = []
        for line, row in enumerate(body, 2):
            try:
                values.append(float(row[index] if sep == "," else row[index].replace(",", ".")))
            except (ValueError, IndexError):
                cell = row[index] if index < len(row) else ""
                raise fail(f"line {line}: column {col!r}: {cell!r} is not a number") from None
        array = np.array(values, dtype=float)
        bad = np.flatnonzero(~np.isfinite(array))
        if bad.size:
            raise fail(f"line {bad[0] + 2}: column {col!r} is not finite ({array[bad[0]]}); "
                       f"{bad.size} such value(s)")
        return array

    if len(body) < MIN_SAMPLES:
        raise fail(f"only {len(body)} samples; at least {MIN_SAMPLES} are needed for a stride")
    if time_name is not None:
        time = numbers(time_name)
    else:
        percent = numbers(percent_name)
        if not (-0.5 <= percent[0] <= 5 and 95 <= percent[-1] <= 100.5):
            raise fail(f"column {_quoted(header, names, percent_name)} runs from "
                       f"{percent[0]:g} to {percent[-1]:g}; one stride runs from 0 to 100 % of "
                       "the cycle")
        time = (percent - percent[0]) / (percent[-1] - percent[0]) * cycle_duration \
            if percent[-1] != percent[0] else percent
    angle = numbers(angle_name)
    steps = np.diff(time)
    if (steps <= 0).any():
        line = int(np.flatnonzero(steps <= 0)[0]) + 3
        raise fail(f"line {line}: time is not strictly increasing")
    return time, angle, header[names.index(angle_name)]


def _quoted(header: list[str], names: list[str], lower: str) -> str:
    """A column's name as the file writes it, quoted."""
    return repr(header[names.index(lower)])
