"""Stage 1, the spec: constraint tables, validated exactly before any SymPy work.

Role
    The data model of a PSPB table (:class:`ConstraintTable` of
    :class:`Segment` s pinned by :class:`Constraint` s), the TOML format and the
    built-in presets (``presets/``, the paper's Tables I-VI and the coupled
    tables), and what a table's constraints say about continuity at its knots.
In
    TOML text or a file; a preset's name.
Out
    Frozen, validated :class:`ConstraintTable` objects: a table that exists can
    be compiled (every segment's constraint matrix is square and nonsingular,
    decided on rationals).  A bad table raises :class:`~pspb_codegen.TableError`
    naming the file, table, segment and constraint.
Where new things go
    A new kind of constraint or table property: :mod:`.model` (and its TOML
    spelling in :mod:`.toml_tables`, its documentation in docs/tables.md); a new
    built-in table: a TOML file in ``presets/``.  Body-segment parameter tables
    (:mod:`.segments`, Winter's shipped in ``segment_tables/``) are spec too:
    validated data the leg model is built from.  Nothing here imports SymPy,
    NumPy or any other layer of the package.
"""

from .continuity import KnotContinuity, knot_continuity
from .model import (
    Constraint,
    ConstraintTable,
    Coupling,
    Segment,
    check_name,
    coupled_matrix,
    module_name,
    order_name,
)
from .segments import (
    LEG_SEGMENTS,
    WINTER_LENGTH_FRACTIONS,
    SegmentError,
    SegmentParameters,
    SegmentTable,
    parse_segment_table,
    read_segment_table,
    winter_segment_table,
)
from .toml_tables import (
    check_unique,
    parse_order,
    parse_tables,
    presets,
    read_table_file,
    table,
    tables,
    tables_from,
)

__all__ = [
    "LEG_SEGMENTS",
    "WINTER_LENGTH_FRACTIONS",
    "Constraint",
    "ConstraintTable",
    "Coupling",
    "KnotContinuity",
    "Segment",
    "SegmentError",
    "SegmentParameters",
    "SegmentTable",
    "check_name",
    "check_unique",
    "coupled_matrix",
    "knot_continuity",
    "module_name",
    "order_name",
    "parse_order",
    "parse_segment_table",
    "parse_tables",
    "presets",
    "read_segment_table",
    "read_table_file",
    "table",
    "tables",
    "tables_from",
    "winter_segment_table",
]
