"""Reading constraint tables: the TOML format and the built-in presets.

The presets (the paper's Tables I-VI) are themselves TOML files shipped in
``pspb_codegen/spec/preset_tables/``, read by the same parser as user tables, so there is
one way to define a table.  ``docs/tables.md`` documents the format.
"""

from __future__ import annotations

import tomllib
from collections.abc import Iterable, Mapping, Sequence
from fractions import Fraction
from functools import cache
from importlib import resources
from pathlib import Path

from ..common import TableError
from .model import MAX_ORDER, ORDER_NAMES, Constraint, ConstraintTable, Coupling, Segment

_TABLE_KEYS = {"name", "description", "segment", "knot"}
_KNOT_KEYS = {"at", "continuous"}
_SEGMENT_KEYS = {"degree", "start", "end", "interior"}
_INTERIOR_KEYS = {"at", "order"}
PRESET_PACKAGE = "pspb_codegen.spec.preset_tables"


def parse_tables(text: str, source: str) -> tuple[ConstraintTable, ...]:
    """Parse every ``[[table]]`` of a TOML document.

    Parameters
    ----------
    text : str
        The TOML document.
    source : str
        Where it came from; used in error messages and generated headers.

    Raises
    ------
    TableError
        On a TOML syntax error (with its line) or any invalid table.  Tables
        are all-or-nothing: one bad table fails the whole document.
    """
    try:
        document = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise TableError(f"TOML syntax error: {exc}", source=source) from None
    unknown = set(document) - {"table"}
    if unknown:
        raise TableError(
            f"unknown top-level key(s) {', '.join(sorted(unknown))}; tables go in [[table]]",
            source=source,
        )
    entries = document.get("table")
    if not isinstance(entries, list) or not entries:
        raise TableError("no [[table]] entries found", source=source)
    tables = tuple(_parse_table(entry, source, index) for index, entry in enumerate(entries, 1))
    check_unique(tables)
    return tables


def read_table_file(path: str | Path) -> tuple[ConstraintTable, ...]:
    """Read and validate the tables of one TOML file.

    The path as given (normalised, with ``/`` separators) becomes the tables'
    ``source``, so generated headers do not depend on the working directory.
    """
    source = Path(path).as_posix()
    try:
        text = Path(path).read_text(encoding="utf-8")
    except OSError as exc:
        raise TableError(f"cannot read the file: {exc.strerror}", source=source) from None
    except UnicodeDecodeError:
        raise TableError("the file is not UTF-8 text", source=source) from None
    return parse_tables(text, source)


def check_unique(tables: Iterable[ConstraintTable]) -> None:
    """Reject two tables whose names, or generated module names, coincide."""
    by_module: dict[str, ConstraintTable] = {}
    for t in tables:
        other = by_module.get(t.module_name)
        if other is not None:
            same = other.name == t.name
            problem = (
                "duplicate table name"
                if same
                else f"its module name {t.module_name} collides with table {other.name}"
            )
            raise TableError(
                f"{problem} (also defined in {other.source or 'the same file'})",
                source=t.source,
                table=t.name,
            )
        by_module[t.module_name] = t


@cache
def presets() -> tuple[ConstraintTable, ...]:
    """The built-in tables, in a stable order (file name, then file order)."""
    found: list[ConstraintTable] = []
    folder = resources.files(PRESET_PACKAGE)
    # The paper's tables first, then the others by file name.
    for entry in sorted(folder.iterdir(), key=lambda e: (e.name != "paper.toml", e.name)):
        if entry.name.endswith(".toml"):
            source = f"pspb_codegen/spec/preset_tables/{entry.name}"
            found.extend(parse_tables(entry.read_text(encoding="utf-8"), source))
    check_unique(found)
    return tuple(found)

def tables_from(files: Sequence[str | Path]) -> list[ConstraintTable]:
    """The tables of ``files`` (checked for unique names), or the built-in ones."""
    if not files:
        return list(presets())
    found = [t for path in files for t in read_table_file(path)]
    check_unique(found)
    return found


def tables() -> list[str]:
    """Names of the built-in tables."""
    return [t.name for t in presets()]


def table(name: str) -> ConstraintTable:
    """Return a built-in table by name.

    Raises
    ------
    KeyError
        If there is no such table; the message lists the known names.
    """
    for t in presets():
        if t.name == name:
            return t
    raise KeyError(f"no built-in table {name!r}; known tables: {', '.join(tables())}")


def _parse_table(entry: object, source: str, index: int) -> ConstraintTable:
    if not isinstance(entry, Mapping):
        raise TableError(f"[[table]] entry {index} is not a table", source=source)
    name = entry.get("name")
    label = name if isinstance(name, str) else f"#{index}"
    if name is None:
        raise TableError(f"[[table]] entry {index} has no name", source=source)
    _reject_unknown(entry, _TABLE_KEYS, "table", source=source, table=label)
    description = entry.get("description", "")
    if not isinstance(description, str):
        raise TableError("description must be a string", source=source, table=label)
    raw_segments = entry.get("segment", [])
    if not isinstance(raw_segments, list):
        raise TableError("segment must be an array of tables ([[table.segment]])",
                         source=source, table=label)
    segments = []
    for number, raw in enumerate(raw_segments, 1):
        try:
            segments.append(_parse_segment(raw))
        except TableError as exc:
            raise TableError(exc.problem, source=source, table=label, segment=number) from None
    couplings = tuple(_parse_knot(raw, source, label)
                      for raw in _as_list(entry.get("knot", []), "knot"))
    try:
        return ConstraintTable(name=name, segments=tuple(segments), description=description,
                               source=source, couplings=couplings)
    except TableError as exc:
        raise exc.located(source=source, table=label) from None


def _parse_knot(raw: object, source: str, table: str) -> Coupling:
    if not isinstance(raw, Mapping) or set(raw) != _KNOT_KEYS:
        raise TableError(f"[[table.knot]] entries look like {{ at = 1, continuous = [\"V\", "
                         f"\"A\"] }}, got {raw!r}", source=source, table=table)
    at = raw["at"]
    if isinstance(at, bool) or not isinstance(at, int):
        raise TableError(f"knot {at!r}: 'at' must be the knot's index within the phase "
                         "(1 = between segments 1 and 2)", source=source, table=table)
    try:
        orders = tuple(parse_order(o) for o in _as_list(raw["continuous"], "continuous"))
    except TableError as exc:
        raise TableError(f"knot {at}: {exc.problem}", source=source, table=table) from None
    return Coupling(at, orders)


def _parse_segment(raw: object) -> Segment:
    if not isinstance(raw, Mapping):
        raise TableError("[[table.segment]] entry is not a table")
    _reject_unknown(raw, _SEGMENT_KEYS, "segment")
    if "degree" not in raw:
        raise TableError("missing degree")
    constraints = [
        Constraint(at, parse_order(order))
        for key, at in (("start", Fraction(0)), ("end", Fraction(1)))
        for order in _as_list(raw.get(key, []), key)
    ]
    for item in _as_list(raw.get("interior", []), "interior"):
        if not isinstance(item, Mapping) or set(item) != _INTERIOR_KEYS:
            raise TableError(f"interior entries look like {{ at = \"1/2\", order = \"P\" }}, "
                             f"got {item!r}")
        at = parse_fraction(item["at"])
        if not 0 < at < 1:
            raise TableError(f"interior position {at} is outside (0, 1); "
                             "use start/end for the segment's ends")
        constraints.append(Constraint(at, parse_order(item["order"])))
    return Segment(degree=raw["degree"], constraints=tuple(constraints))


def _as_list(value: object, key: str) -> list:
    if not isinstance(value, list):
        raise TableError(f"{key} must be a list, got {value!r}")
    return value


def _reject_unknown(mapping: Mapping, allowed: set[str], what: str, **where) -> None:
    unknown = set(mapping) - allowed
    if unknown:
        raise TableError(
            f"unknown {what} key(s) {', '.join(sorted(unknown))} "
            f"(allowed: {', '.join(sorted(allowed))})",
            **where,
        )


def parse_order(value: object) -> int:
    """Parse an order given as a name (``"A"``) or an integer (``2``).

    Raises
    ------
    TableError
        If the name is unknown or the integer is outside ``0..MAX_ORDER``.
    """
    if isinstance(value, bool):
        raise TableError(f"order {value!r} is not a name or an integer")
    if isinstance(value, int):
        order = value
    elif isinstance(value, str) and value.strip().upper() in ORDER_NAMES:
        order = ORDER_NAMES[value.strip().upper()]
    elif isinstance(value, str) and value.strip().isdigit():
        order = int(value.strip())
    else:
        known = ", ".join(ORDER_NAMES)
        raise TableError(
            f"unknown derivative order {value!r} (use {known} or an integer 0..{MAX_ORDER})"
        )
    if not 0 <= order <= MAX_ORDER:
        raise TableError(f"derivative order {order} is outside 0..{MAX_ORDER}")
    return order


def parse_fraction(value: object) -> Fraction:
    """Parse an interior position, keeping it exact.

    ``"1/2"`` and ``"0.25"`` are read as written; a float such as ``0.1`` is read
    through its shortest decimal representation, so it means 1/10 exactly.
    """
    if isinstance(value, bool):
        raise TableError(f"interior position {value!r} is not a number")
    try:
        if isinstance(value, float):
            return Fraction(repr(value))
        if isinstance(value, int | str | Fraction):
            return Fraction(value)
    except (ValueError, ZeroDivisionError):
        pass
    raise TableError(f"interior position {value!r} is not a number or a fraction like \"1/2\"")
