"""``list`` and ``show``: what the tables are, in words and closed forms."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..listing import list_command, show_command


def register(commands: argparse._SubParsersAction) -> None:
    """Add the ``list`` and ``show`` parsers."""
    listing = commands.add_parser(
        "list", help="list tables and their constraint layouts",
        description="List the built-in tables (or those of FILEs) with the constraints "
        "of every segment.",
    )
    listing.add_argument("files", nargs="*", metavar="TABLE.toml")

    show = commands.add_parser(
        "show", help="print a table's closed form and via-point continuity",
        description="Print each segment's closed-form coefficients, as derived by SymPy, "
        "and for every knot which derivative orders both neighbouring segments pin "
        "(continuous when the knot states are consistent) and which one side leaves "
        "free (the mismatch at the via point).",
    )
    show.add_argument("name", metavar="NAME", help="table name, e.g. 656-1")
    show.add_argument("--file", metavar="TABLE.toml", type=Path,
                      help="look the table up in this file instead of the built-in ones")
    listing.set_defaults(handler=list_command)
    show.set_defaults(handler=show_command)
