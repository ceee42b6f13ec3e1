"""The ``list`` and ``show`` commands: what a table is, in words and closed forms."""

from __future__ import annotations

import argparse
from collections.abc import Sequence

from .continuity import knot_continuity
from .errors import EXIT_OK, TableError
from .spec import ConstraintTable, order_name
from .toml_tables import check_unique, presets, read_table_file


def tables_from(files: Sequence[str]) -> list[ConstraintTable]:
    """The tables of ``files`` (checked for unique names), or the built-in ones."""
    if not files:
        return list(presets())
    found = [t for path in files for t in read_table_file(path)]
    check_unique(found)
    return found


def list_command(args: argparse.Namespace) -> int:
    """``list``: each table's segments, couplings and input sizes."""
    for t in tables_from(args.files):
        print(f"{t.name}  ({t.source})")
        if t.description:
            print(f"    {t.description}")
        for number, segment in enumerate(t.segments, 1):
            print(f"    segment {number}: {segment.layout()}")
        for coupling in t.couplings:
            print(f"    knot {coupling.knot}: {_names(coupling.orders)} continuous "
                  "(solved jointly)")
        print(f"    states: {t.state_columns} column(s) per knot; "
              f"interior values per phase: {t.interior_per_phase}")
    return EXIT_OK


def show_command(args: argparse.Namespace) -> int:
    """``show``: closed forms of every segment and the continuity at each knot."""
    from .cse import reduce_table
    from .derive import derive_coefficients

    candidates = tables_from([args.file] if args.file else [])
    matches = [t for t in candidates if t.name == args.name]
    if not matches:
        known = ", ".join(t.name for t in candidates)
        raise TableError(f"no table {args.name!r}; known: {known}",
                         source=str(args.file) if args.file else None)
    table = matches[0]
    derived = derive_coefficients(table)
    print(f"table {table.name}  ({table.source})")
    if table.description:
        print(f"  {table.description}")
    print("\nOn segment i, p(t) = sum_j a_j (t - t_i)**j with T = t_(i+1) - t_i and h = 1/T.")
    print("X_s, X_e: value of X (P, V, A, J, ...) at the segment's start and end knot;")
    print("X_iK: the K-th interior constraint of the segment.\n")
    for number, solution in enumerate(derived.segments, 1):
        print(f"segment {number}: {solution.segment.layout()}")
        for j, expr in enumerate(solution.coefficients):
            print(f"  a{j} = {expr}")
        print()
    if derived.phase is not None:
        _show_phase(table, reduce_table(derived).blocks[0])
    print("continuity at the knots of one phase (the last is the phase boundary when tiled):")
    for k in knot_continuity(table):
        where = "phase boundary" if k.knot == len(table.segments) else "via point"
        cls = f"C{k.continuity_class}" if k.continuity_class >= 0 else "not even C0"
        print(f"  knot {k.knot} ({where}, segment {k.left} -> {k.right}): {cls}")
        print(f"    pinned by both sides (continuous): {_names(k.both)}")
        if k.left_only or k.right_only:
            print(f"    mismatch: pinned only on the left: {_names(k.left_only)}; "
                  f"only on the right: {_names(k.right_only)} (these generally jump)")
        if k.free:
            print(f"    pinned by neither side: {_names(k.free)}")
    return EXIT_OK


def _show_phase(table: ConstraintTable, block) -> None:
    print("The segments of a phase are solved jointly (continuity couples them):")
    for coupling in table.couplings:
        print(f"  knot {coupling.knot}: {_names(coupling.orders)} continuous")
    print("Ti, hi = 1/Ti: duration of segment i; X_s_i, X_e_i: given values of segment i.")
    print("Common subexpressions first (sympy.cse):\n")
    replacements, reduced = block.subexpressions, [e for _, _, e in block.coefficients]
    for lhs, rhs in replacements:
        print(f"  {lhs} = {rhs}")
    position = 0
    for number, segment in enumerate(table.segments, 1):
        print(f"\nsegment {number}: {segment.layout()}")
        for j in range(segment.degree + 1):
            print(f"  a{j} = {reduced[position]}")
            position += 1
    print()


def _names(orders: Sequence[int]) -> str:
    return ",".join(order_name(r) for r in orders) or "-"
