"""Body-segment parameter tables: masses, centres of mass and radii of gyration as fractions.

A table is a CSV with the columns of Winter's (2009) Table 4.1 as the
``demotu/BMC`` repository tabulates it (:data:`COLUMNS`): one row per segment,
its mass as a fraction of body mass, its centre of mass from the proximal and
the distal end as fractions of the segment's length, its radius of gyration
about the centre of mass and about each end as fractions of that length.
Winter's table ships with the package (``segment_tables/winter_dempster.csv``,
:func:`winter_segment_table`); any other table with the same columns can be
read with :func:`read_segment_table`.

The leg model needs the rows of :data:`LEG_SEGMENTS` (thigh, shank — Winter's
``Leg`` — and foot); those rows are checked strictly (every fraction a number
in (0, 1), the centre of mass from both ends adding up to 1); the table's other
rows need only hold numbers (``NaN`` where the table has no value).  Every
refusal is one line naming the file, the row and the column.

Segment lengths are not in the table: :data:`WINTER_LENGTH_FRACTIONS` holds
Winter's (2009, Fig. 4.1) fractions of body height, for when markers do not
give the lengths.

Pure Python (the spec layer imports no NumPy).
"""

from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

from ..common import UserError

#: The columns every segment table has, in Winter's (BMC's) spelling.
COLUMNS = ("Segment", "Definition", "Mass", "CM prox", "CM dist", "Rg CM", "Rg prox", "Rg dist")
#: The columns that hold fractions.
FRACTIONS = COLUMNS[2:]
#: The rows the leg model needs: thigh, shank (Winter's "Leg"), foot.
LEG_SEGMENTS = ("Thigh", "Leg", "Foot")
#: How far the two centre-of-mass fractions of a row may add up away from 1
#: (Winter's rows add up exactly; a row that does not names two different points).
COM_SUM_TOLERANCE = 0.01
#: Segment lengths as fractions of body height H, Winter (2009), Fig. 4.1: thigh
#: (hip to knee: 0.530 H - 0.285 H), shank (knee to ankle: 0.285 H - 0.039 H),
#: foot length (heel to toe), ankle height above the floor, foot breadth.
WINTER_LENGTH_FRACTIONS = {"thigh": 0.245, "shank": 0.246, "foot_length": 0.152,
                           "ankle_height": 0.039, "foot_breadth": 0.055}
#: The shipped table's name (``--segments`` default).
WINTER_TABLE = "winter_dempster.csv"


class SegmentError(UserError, ValueError):
    """A segment table that cannot be used: ``FILE: row N (SEGMENT), column C: what is wrong``."""


@dataclass(frozen=True)
class SegmentParameters:
    """One row of a segment table.

    Attributes
    ----------
    name, definition : str
        As the table spells them (``"Thigh"``, ``"GTR-KJC"``).
    mass : float
        Fraction of body mass.
    com_proximal, com_distal : float
        Centre of mass from the proximal (distal) end, fraction of the length.
    gyration_com, gyration_proximal, gyration_distal : float
        Radius of gyration about the centre of mass (the proximal, the distal
        end), fraction of the length; NaN where the table gives none.
    """

    name: str
    definition: str
    mass: float
    com_proximal: float
    com_distal: float
    gyration_com: float
    gyration_proximal: float
    gyration_distal: float

    def fractions(self) -> dict[str, float]:
        """The row's fractions by their column names (what records print)."""
        return {"mass": self.mass, "com_proximal": self.com_proximal,
                "com_distal": self.com_distal, "gyration_com": self.gyration_com,
                "gyration_proximal": self.gyration_proximal,
                "gyration_distal": self.gyration_distal}


@dataclass(frozen=True)
class SegmentTable:
    """A validated segment table.

    Attributes
    ----------
    source : str
        The file (or the shipped table's name).
    rows : tuple of SegmentParameters
        In the file's order.
    """

    source: str
    rows: tuple[SegmentParameters, ...]

    def segment(self, name: str) -> SegmentParameters:
        """The row named ``name`` (case-insensitive).

        Raises
        ------
        SegmentError
            No such row.
        """
        for row in self.rows:
            if row.name.lower() == name.lower():
                return row
        raise SegmentError(f"{self.source}: no {name!r} segment (segments: "
                           f"{', '.join(r.name for r in self.rows)})")

    def leg(self) -> dict[str, SegmentParameters]:
        """The thigh, shank and foot rows, keyed ``thigh``, ``shank``, ``foot``."""
        return dict(zip(("thigh", "shank", "foot"),
                        (self.segment(name) for name in LEG_SEGMENTS), strict=True))


def _number(cell: str, where: str) -> float:
    try:
        value = float(cell.strip())
    except ValueError:
        raise SegmentError(f"{where}: {cell.strip()!a} is not a number") from None
    if math.isinf(value):
        raise SegmentError(f"{where}: {cell.strip()} is not a finite number")
    return value


def _row(cells: list[str], header: list[str], line: int, source: str) -> SegmentParameters:
    name = cells[header.index("Segment")].strip()
    values = {}
    for column in FRACTIONS:
        where = f"{source}: row {line} ({name}), column {column}"
        values[column] = _number(cells[header.index(column)], where)
    return SegmentParameters(name, cells[header.index("Definition")].strip(),
                             *(values[c] for c in FRACTIONS))


def _check_leg_row(row: SegmentParameters, line: int, source: str) -> None:
    """A row the leg model uses: every fraction in (0, 1), the two COM fractions summing to 1."""
    for column, value in zip(FRACTIONS, (row.mass, row.com_proximal, row.com_distal,
                                         row.gyration_com, row.gyration_proximal,
                                         row.gyration_distal), strict=True):
        if not 0.0 < value < 1.0:  # NaN fails too
            raise SegmentError(f"{source}: row {line} ({row.name}), column {column}: {value!r} "
                               "is not a fraction in (0, 1)")
    total = row.com_proximal + row.com_distal
    if abs(total - 1.0) > COM_SUM_TOLERANCE:
        raise SegmentError(f"{source}: row {line} ({row.name}), columns CM prox and CM dist: "
                           f"they add up to {total:.4g}, not 1 (both measure one point along "
                           "the segment)")


def parse_segment_table(text: str, source: str) -> SegmentTable:
    """A segment table from its CSV text, validated.

    Parameters
    ----------
    text : str
        The CSV, header first (:data:`COLUMNS`, any order, more allowed).
    source : str
        Names the table in messages.

    Raises
    ------
    SegmentError
        A missing column, a row of the wrong length, a cell that is not a
        number, a repeated segment, a segment of :data:`LEG_SEGMENTS` missing
        or with a fraction outside (0, 1).
    """
    try:
        lines = [(n, row) for n, row in enumerate(csv.reader(io.StringIO(text)), 1)
                 if any(c.strip() for c in row)]
    except csv.Error as exc:
        raise SegmentError(f"{source}: not a readable CSV table ({exc})") from None
    if not lines:
        raise SegmentError(f"{source}: the file is empty")
    header = [c.strip() for c in lines[0][1]]
    missing = [c for c in COLUMNS if c not in header]
    if missing:
        raise SegmentError(f"{source}: no column {', '.join(missing)} (a segment table has "
                           f"the columns {', '.join(COLUMNS)})")
    rows, numbers = [], {}
    for line, cells in lines[1:]:
        if len(cells) != len(header):
            raise SegmentError(f"{source}: row {line} has {len(cells)} cells for "
                               f"{len(header)} columns")
        row = _row(cells, header, line, source)
        if row.name.lower() in numbers:
            raise SegmentError(f"{source}: row {line}: segment {row.name!r} is given twice")
        numbers[row.name.lower()] = line
        rows.append(row)
    table = SegmentTable(source, tuple(rows))
    for name in LEG_SEGMENTS:
        if name.lower() not in numbers:
            raise SegmentError(f"{source}: no {name!r} segment: the leg model needs "
                               f"{', '.join(LEG_SEGMENTS)} (Leg is the shank)")
        _check_leg_row(table.segment(name), numbers[name.lower()], source)
    return table


def read_segment_table(path: str | Path) -> SegmentTable:
    """Read and validate a segment-table CSV file.

    Raises
    ------
    SegmentError
        The file cannot be read, is not UTF-8, or fails :func:`parse_segment_table`.
    """
    source, file = str(path), Path(path)
    if file.is_dir():
        raise SegmentError(f"{source}: is a folder, not a segment table")
    try:
        raw = file.read_bytes()
    except FileNotFoundError:
        raise SegmentError(f"{source}: no such file") from None
    except OSError as exc:
        raise SegmentError(f"{source}: cannot be read ({exc.strerror or exc})") from None
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise SegmentError(f"{source}: not UTF-8 text (byte {exc.start})") from None
    return parse_segment_table(text, source)


def winter_segment_table() -> SegmentTable:
    """The shipped table: Dempster's parameters as Winter (2009, Table 4.1) tabulates them."""
    text = resources.files("pspb_codegen.spec.segment_tables").joinpath(WINTER_TABLE) \
        .read_text(encoding="utf-8")
    return parse_segment_table(text, WINTER_TABLE)
