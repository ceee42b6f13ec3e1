"""2-D (sagittal) marker tables in CSV: Winter's Table A.1, the CSU lab's trial, or any
table with a mapping of the package's marker roles to its columns.

A marker ``stem`` is two columns ``stem_x_UNIT`` and ``stem_y_UNIT`` with UNIT
``m``, ``cm`` or ``mm``; x points forward, y up.  The positions are stored under
the ROLE names (:data:`ROLES`, then :data:`OPTIONAL_ROLES`), whatever the file
calls them.  A force plate is three columns ``NAME_Fx_N``, ``NAME_Fy_N``,
``NAME_Mz_Nm``: the load on the foot, its moment about the lab's origin.
"""

from __future__ import annotations

import csv
import io
import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .source_files import read_text, sampling_rate
from .trial import ForcePlate, MarkerSet, Recording, RecordingError

#: The 2-D marker roles every table must give: a trunk marker above the hip (Winter's
#: rib, CSU's shoulder), the greater trochanter, knee, ankle, heel, and the foot's
#: front marker (Winter's toe, CSU's 5th metatarsal head).
ROLES = ("trunk", "hip", "knee", "ankle", "heel", "toe")
#: Roles a table may also give.
OPTIONAL_ROLES = ("fibula", "mt5")
_METRES = {"m": 1.0, "cm": 1e-2, "mm": 1e-3}
_LOADED_N = 10.0


@dataclass(frozen=True)
class _Layout:
    """A known table: its time column, the column stem of each role, what it states."""

    marker_set: str
    time: str
    stems: Mapping[str, str]
    body_mass_kg: float | None = None
    extra: tuple[str, ...] = ()


_KNOWN = (
    _Layout("winter", "time_s_69.9Hz",
            {"trunk": "rib", "hip": "hip", "knee": "knee", "ankle": "ankle", "heel": "heel",
             "toe": "toe", "fibula": "fibula", "mt5": "mt5"}, 55.7),
    _Layout("csu", "time_s",
            {"trunk": "sho", "hip": "gtro", "knee": "lek", "ankle": "lm", "heel": "hee",
             "toe": "mt5", "mt5": "mt5"}, 67.2, ("hip_flexion_deg_leg2d_ref",)),
)


def read_marker_csv(path: str | Path, mapping: Mapping[str, str] | None = None) -> Recording:
    """Read a CSV table of sagittal marker coordinates.

    Parameters
    ----------
    path : str or Path
    mapping : mapping of str to str, optional
        Role → the file's column stem (``{"hip": "gtro", …}``); needed unless
        the table is Winter's or the CSU lab's, recognised by their columns.

    Returns
    -------
    Recording
        Format ``"csv"``, planar markers (x forward, y up, z = 0) in metres
        under the role names, NaN where a cell is empty or NaN; the table's
        force plates (centre of pressure from the moment, NaN below 10 N);
        marker set ``"winter"``, ``"csu"`` or ``"mapped"``.

    Raises
    ------
    RecordingError
        Unknown columns and no mapping, a mapping with an unknown role, a
        missing role or a stem without columns, a cell that is not a number,
        uneven time.
    """
    source = str(path)
    header, rows = _table(path, source)
    layout = _layout(header, mapping, source)
    missing = [c for c in (layout.time, *layout.extra) if c not in header]
    if missing:
        raise RecordingError(f"{source}: no {', '.join(missing)} column")

    def column(name: str) -> np.ndarray:
        return _numbers(rows, header.index(name), name, source)

    time = column(layout.time)
    rate = sampling_rate(time, [row[header.index(layout.time)] for _, row in rows], source,
                         layout.time)
    time = time[0] + np.arange(len(time)) / rate
    positions = {}
    for role, stem in layout.stems.items():
        x_name, y_name, scale = _marker_columns(stem, header, role, source)
        xy = np.column_stack([column(x_name), column(y_name), np.zeros(len(time))]) * scale
        xy[np.isnan(xy).any(axis=1)] = np.nan  # a marker is seen in both coordinates or neither
        positions[role] = xy
    plates = tuple(_plate(name, column, time, rate) for name in _plate_names(header))
    return Recording(
        source=source, format="csv",
        markers=MarkerSet(rate_hz=rate, time_s=time, positions=positions, vertical_axis=1,
                          planar=True),
        angles=None, plates=plates, body_mass_kg=layout.body_mass_kg,
        marker_set=layout.marker_set, extra={name: column(name) for name in layout.extra})


def _table(path: str | Path, source: str) -> tuple[list[str], list[tuple[int, list[str]]]]:
    """The header and the numbered data rows, every row as long as the header."""
    try:
        rows = [(n, row) for n, row in enumerate(csv.reader(io.StringIO(
            read_text(path, "a CSV marker table"), newline="")), 1) if any(c.strip() for c in row)]
    except csv.Error as exc:
        raise RecordingError(f"{source}: not a readable CSV table ({exc})") from None
    if not rows:
        raise RecordingError(f"{source}: the file is empty")
    header = [c.strip() for c in rows[0][1]]
    if len(set(header)) < len(header):
        raise RecordingError(f"{source}: repeated column names in the header")
    if len(rows) < 2:
        raise RecordingError(f"{source}: a header but no data rows")
    for n, row in rows[1:]:
        if len(row) != len(header):
            raise RecordingError(f"{source}: line {n} has {len(row)} cells for "
                                 f"{len(header)} columns")
    return header, rows[1:]


def _numbers(rows: list[tuple[int, list[str]]], j: int, name: str, source: str) -> np.ndarray:
    """One column as floats; an empty cell is NaN."""
    out = np.empty(len(rows))
    for i, (n, row) in enumerate(rows):
        cell = row[j].strip()
        try:
            out[i] = float(cell) if cell else np.nan
        except ValueError:
            raise RecordingError(f"{source}: line {n}, column {name}: {cell!a} is not a "
                                 "number") from None
    return out


def _layout(header: list[str], mapping: Mapping[str, str] | None, source: str) -> _Layout:
    """The known layout the columns match, or the one the mapping describes."""
    found = ", ".join(ascii(c)[1:-1] for c in header[:30]) + (" …" if len(header) > 30 else "")
    roles = f"{', '.join(ROLES)} (optional: {', '.join(OPTIONAL_ROLES)})"
    if mapping is None:
        for layout in _KNOWN:
            if layout.time in header and all(_marker_columns(stem, header) for stem in
                                             layout.stems.values()):
                return layout
        raise RecordingError(f"{source}: unknown columns: give a marker mapping of the roles "
                             f"{roles} to column stems (STEM_x_m, STEM_y_m); columns: {found}")
    unknown = [r for r in mapping if r not in ROLES + OPTIONAL_ROLES]
    absent = [r for r in ROLES if r not in mapping]
    if unknown or absent:
        what = f"unknown role(s) {', '.join(map(ascii, unknown))}" if unknown else \
            f"no column stem for {', '.join(absent)}"
        raise RecordingError(f"{source}: the marker mapping has {what}: the roles are {roles}")
    times = [c for c in header if c == "time_s"] + [
        c for c in header if re.fullmatch(r"time_s_[\d.]+Hz", c)] + [
        c for c in header if c.lower().startswith("time")]
    if not times:
        raise RecordingError(f"{source}: no time column (time_s, in seconds); columns: {found}")
    return _Layout("mapped", times[0], {r: mapping[r] for r in ROLES + OPTIONAL_ROLES
                                         if r in mapping})


def _marker_columns(stem: str, header: list[str], role: str | None = None,
                    source: str = "") -> tuple[str, str, float] | None:
    """The x and y columns of a marker stem and their unit in metres (None if absent,
    refused when a ``role`` needs them)."""
    for unit, metres in _METRES.items():
        x, y = f"{stem}_x_{unit}", f"{stem}_y_{unit}"
        if x in header and y in header:
            return x, y, metres
    if role is None:
        return None
    raise RecordingError(f"{source}: the marker mapping takes {role} from {stem!a}, but there "
                         f"are no columns {ascii(stem)[1:-1]}_x_m and _y_m (or _cm, _mm); "
                         f"columns: {', '.join(ascii(c)[1:-1] for c in header[:30])}")


def _plate_names(header: list[str]) -> list[str]:
    return [c[:-len("_Fx_N")] for c in header if c.endswith("_Fx_N") and
            {c[:-5] + "_Fy_N", c[:-5] + "_Mz_Nm"} <= set(header)]


def _plate(name: str, column: Callable[[str], np.ndarray], time: np.ndarray,
           rate: float) -> ForcePlate:
    """A 2-D plate: (Fx, Fy) on the foot and Mz about the origin, so the load acts on
    the ground (y = 0) at x = Mz / Fy."""
    fx, fy, mz = column(f"{name}_Fx_N"), column(f"{name}_Fy_N"), column(f"{name}_Mz_Nm")
    loaded = fy >= _LOADED_N
    cop = np.full((len(time), 3), np.nan)
    cop[loaded] = np.column_stack([mz[loaded] / fy[loaded], np.zeros((loaded.sum(), 2))])
    return ForcePlate(name=name, rate_hz=rate, time_s=time,
                      force_N=np.column_stack([fx, fy, np.zeros(len(time))]), cop_m=cop,
                      free_moment_Nm=np.full(len(time), np.nan))
