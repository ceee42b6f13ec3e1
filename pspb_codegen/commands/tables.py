"""``list`` and ``show``: what the tables are, in words and closed forms.

``show`` prints the IR as the compiler derives it
(:func:`~pspb_codegen.compiler.derive_coefficients`, and for coupled phases the
common subexpressions of :func:`~pspb_codegen.compiler.reduce_table`).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from ..common import EXIT_OK, TableError
from ..spec import ConstraintTable, knot_continuity, order_name, tables_from
from .build import program


def register(commands: argparse._SubParsersAction) -> None:
    """Add the ``list`` and ``show`` parsers."""
    listing = commands.add_parser(
        "list", prog=f"{program()} list", help="list tables and their constraint layouts",
        description="List the built-in tables (or those of FILEs) with the constraints "
        "of every segment.",
    )
    listing.add_argument("files", nargs="*", metavar="TABLE.toml")

    show = commands.add_parser(
        "show", prog=f"{program()} show",
        help="print a table's closed form and via-point continuity",
        description="Print each segment's closed-form coefficients, as derived by SymPy, "
        "and for every knot which derivative orders both neighbouring segments pin "
        "(continuous when the knot states are consistent) and which one side leaves "
        "free (the mismatch at the via point). A table whose derivation takes more "
        "than 2 s names each step on stderr as it runs.",
    )
    show.add_argument("name", metavar="NAME", help="table name, e.g. 656-1")
    show.add_argument("--file", metavar="TABLE.toml", type=Path,
                      help="look the table up in this file instead of the built-in ones")
    listing.set_defaults(handler=list_command)
    show.set_defaults(handler=show_command)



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
    from ..compiler import Stages, derive_coefficients, reduce_table

    candidates = tables_from([args.file] if args.file else [])
    matches = [t for t in candidates if t.name == args.name]
    if not matches:
        known = ", ".join(t.name for t in candidates)
        raise TableError(f"no table {args.name!r}; known: {known}",
                         source=str(args.file) if args.file else None)
    table = matches[0]
    with Stages(_say, table.name) as stages:  # a large coupled table takes minutes
        derived = derive_coefficients(table, stages)
        block = reduce_table(derived, stages).blocks[0] if derived.phase is not None else None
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
    if block is not None:
        _show_phase(table, block)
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


def _say(line: str) -> None:
    sys.stderr.write(f"  {line}\n")  # one write: the workers' lines do not interleave
    sys.stderr.flush()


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
