"""Options that several commands share: the stride and its timing."""

from __future__ import annotations

import argparse

STRIDE_HELP = """\
A CSV stride needs a header, a time column in seconds (time_s or time) or a
percent-of-cycle column (percent_cycle or percent, with --cycle-duration), and
one angle column in degrees covering one stride, heel strike to heel strike."""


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
                       help="stride duration, for a CSV with a percent-of-cycle column")
    group.add_argument("--harmonics", type=int, default=8, metavar="H",
                       help="harmonics of the reference's Fourier model (default: 8)")


def stride_settings(args: argparse.Namespace) -> dict:
    """The keyword arguments of :class:`~pspb_codegen.planning.PlanSettings` from ``args``."""
    return {"reference": args.reference, "timing": args.timing, "toe_off": args.toe_off,
            "harmonics": args.harmonics, "column": args.column,
            "cycle_duration": args.cycle_duration}
