"""Options that several commands share: user tables and their kernels, the stride and its timing."""

from __future__ import annotations

import argparse
from pathlib import Path

STRIDE_HELP = """\
A CSV stride needs a header, a time column in seconds (time_s or time) or a
percent-of-cycle column (percent_cycle or percent, with --cycle-duration), and
one angle column in degrees (--units rad for radians) covering one stride,
heel strike to heel strike: 0.4-3 s long, ending within 5 degrees of where it
starts; every row as wide as the header."""


def add_stride_options(parser: argparse.ArgumentParser) -> None:
    """``--reference``, ``--timing``, ``--toe-off``, ``--column``, ``--cycle-duration``,
    ``--harmonics``: which stride a table is planned on, and when."""
    group = parser.add_argument_group("stride and timing")
    group.add_argument("--reference", default="winter", metavar="winter|csu|FILE",
                       help="the stride to plan on and score against (default: winter)")
    group.add_argument("--timing", choices=("paper", "data"), default="paper",
                       help="paper: 1.0 s cycle, toe-off at 0.6 s, reference time-scaled "
                       "(default); data: the stride's own duration and toe-off")
    group.add_argument("--toe-off", type=float, metavar="FRACTION",
                       help="toe-off as a fraction of the cycle (default: the data's own "
                       "when known, else 0.6)")
    group.add_argument("--column", metavar="NAME", help="angle column of a CSV reference")
    group.add_argument("--cycle-duration", type=float, metavar="SECONDS",
                       help="stride duration, 0.4-3 s, for a CSV whose only time column is "
                       "percent of the cycle (refused when the CSV has a time column)")
    group.add_argument("--units", choices=("deg", "rad"),
                       help="units of a CSV's angle column (default: deg)")
    group.add_argument("--harmonics", type=int, default=8, metavar="H",
                       help="harmonics of the reference's Fourier model (default: 8)")


def stride_settings(args: argparse.Namespace) -> dict:
    """The keyword arguments of :class:`~pspb_codegen.design.PlanSettings` from ``args``."""
    return {"reference": args.reference, "timing": args.timing, "toe_off": args.toe_off,
            "harmonics": args.harmonics, "column": args.column,
            "cycle_duration": args.cycle_duration, "units": args.units}


TABLES_HELP = """\
Your own tables: --file TABLE.toml (repeatable) adds its tables to the
built-in ones; build their kernels first with
`python -m pspb_codegen build TABLE.toml --out DIR` and pass --kernels DIR
(without --kernels, the package's kernel folder, where `build TABLE.toml`
writes in a source checkout). Built-in tables always use the package's kernels."""


def add_table_options(parser: argparse.ArgumentParser) -> None:
    """``--file`` and ``--kernels``: user tables beside the built-in ones.

    Read them with :func:`table_choices`, which checks the files, the names
    and the kernels before any work.
    """
    group = parser.add_argument_group("your own tables")
    group.add_argument("--file", action="append", type=Path, default=[], metavar="TABLE.toml",
                       help="TOML file of your tables (repeatable); they can be named "
                       "wherever a built-in table can")
    group.add_argument("--kernels", type=Path, metavar="DIR",
                       help="folder the --file tables were built into (`build TABLE.toml "
                       "--out DIR`)")


def table_choices(args: argparse.Namespace, names) -> tuple:
    """:func:`~pspb_codegen.design.planning.resolve_tables` of ``names`` and the table options."""
    from ..design import resolve_tables

    return resolve_tables(names, args.file, args.kernels)


#: (option destination, quantity, metavar, help)
LIMIT_OPTIONS = (
    ("max_velocity", "velocity", "DEG_S", "peak |angular velocity|, deg/s"),
    ("max_acceleration", "acceleration", "DEG_S2", "peak |angular acceleration|, deg/s²"),
    ("max_jerk", "jerk", "DEG_S3", "peak |jerk|, deg/s³"),
    ("max_torque", "torque", "NM", "peak |hip torque|, N·m"),
    ("max_torque_rate", "torque_rate", "NM_S", "peak |torque rate| between torque steps, N·m/s"),
    ("max_power", "power", "W", "peak |mechanical power| τ·θ', W"),
)


def add_limit_options(parser: argparse.ArgumentParser, title: str) -> None:
    """The ``--max-velocity`` … ``--max-power`` options, in one group named ``title``."""
    group = parser.add_argument_group(title)
    for dest, _, metavar, text in LIMIT_OPTIONS:
        group.add_argument("--" + dest.replace("_", "-"), dest=dest, type=float,
                           metavar=metavar, help=text)


def limit_values(args: argparse.Namespace) -> dict:
    """The keyword arguments of :class:`~pspb_codegen.design.limits.Limits` the options give
    (``None`` where not given)."""
    return {quantity: getattr(args, dest) for dest, quantity, _, _ in LIMIT_OPTIONS}
