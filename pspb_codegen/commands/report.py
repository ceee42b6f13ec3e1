"""``report``: score the tables against a real hip stride."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..common import EXIT_OK
from .options import (
    STRIDE_HELP,
    TABLES_HELP,
    add_stride_options,
    add_table_options,
    announce_fit_compile,
    stride_settings,
    table_choices,
)

EPILOG = f"""\
examples:
  python -m pspb_codegen report                          Winter's stride, paper timing
  python -m pspb_codegen report --reference csu --timing data
  python -m pspb_codegen report --reference my.csv --column hip_deg --toe-off 0.62
  python -m pspb_codegen report --reference pct.csv --cycle-duration 1.1
  python -m pspb_codegen report --reference rad.csv --units rad
  python -m pspb_codegen build my.toml --out k/
  python -m pspb_codegen report --tables 565-u 656-1 --file my.toml --kernels k/
  python -m pspb_codegen report --fit                    also fit each table (docs/fitting.md)

{STRIDE_HELP}

{TABLES_HELP}"""


#: The files ``report`` writes into ``--out`` (report/figures.py names the figures; with
#: --fit also fit_position.png), each checked before any work: a folder or a special file
#: in one's place is refused.
OUTPUTS = ("position.png", "velocity.png", "acceleration.png", "jerk.png",
           "via_point_rmse.png", "metrics.json", "report.md")


def register(commands: argparse._SubParsersAction) -> None:
    """Add the ``report`` parser."""
    report = commands.add_parser(
        "report", help="score the tables against a real hip trajectory",
        description="Plan every table on a real hip stride (two phases, stance then swing, "
        "via points at 20 % and 80 % of each), score it against the stride's smooth "
        "reference model (RMSE, the paper's ADE, MAE, max; accuracy in ±0.01 s windows at "
        "the via points; jumps at the knots; jerk) and write report.md, metrics.json and "
        "PNG figures.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog=EPILOG,
    )
    report.add_argument("--tables", nargs="+", metavar="NAME",
                        help="tables to score, built-in or from --file (default: all built-in "
                        "ones, the paper's six and the four coupled, and every --file table)")
    report.add_argument("--fit", action="store_true",
                        help="also fit every table (as `fit --table NAME` with its defaults, "
                        "each in the worker process that scored it) and add a section with "
                        "each fitted result beside its result at the timing's knots (the first "
                        "run after a build compiles each table's fit kernels, named on standard "
                        "error before the work starts; numba caches them for later runs)")
    report.add_argument("--time-axis", choices=("seconds", "percent"), default="seconds",
                        help="the figures' time axis: seconds, or percent of the gait cycle "
                        "(default: seconds)")
    report.add_argument("--out", type=Path, default=Path("report"), metavar="DIR",
                        help="output folder (default: report/)")
    add_table_options(report)
    add_stride_options(report)
    report.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    """Plan, score and write the report; return the exit status."""
    from ..common import check_output_set, usable_cpus
    from ..design import load_reference
    from ..report import ReportSettings, analyse, write_report

    settings = ReportSettings(tables=tuple(args.tables or ()), fit=args.fit,
                              files=tuple(str(f) for f in args.file),
                              kernels=None if args.kernels is None else str(args.kernels),
                              **stride_settings(args))
    check_output_set(args.out, OUTPUTS + (("fit_position.png",) if args.fit else ()))
    choices = table_choices(args, settings.tables)
    reference = load_reference(settings)
    jobs = usable_cpus()
    workers = min(jobs, len(choices))
    tables = f"{len(choices)} table" + ("s" if len(choices) > 1 else "")
    place = f" in {workers} worker processes" if workers > 1 else ""
    doing = "scoring and fitting" if args.fit else "scoring"
    print(f"{doing} {tables}{place} (the first report after a build compiles each table's "
          "kernels, seconds per table)", file=sys.stderr)
    for choice in choices if args.fit else ():  # a line per table whose fit kernels compile
        announce_fit_compile(choice.name, choice.kernel)
    result = analyse(settings, progress=lambda message: print(message, file=sys.stderr),
                     choices=choices, reference=reference, jobs=jobs)
    for path in write_report(result, args.out, jobs=jobs, time_axis=args.time_axis):
        print(f"{path}: written", file=sys.stderr)
    return EXIT_OK
