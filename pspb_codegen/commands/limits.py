"""``limits``: the shortest cycle a hip actuator can follow under its limits."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..common import EXIT_OK, SettingError
from .options import (
    PLAN_HELP,
    STRIDE_HELP,
    add_limit_options,
    add_plan_option,
    add_stride_options,
    limit_values,
    saved_plan,
    stride_settings,
)

EPILOG = f"""\
The whole cycle is uniformly time-scaled (knots × s, derivative r ÷ s^r: the same
motion faster or slower). Velocity, acceleration and jerk limits are met in closed
form from the exact peaks (peak V ∝ 1/s, A ∝ 1/s², J ∝ 1/s³); torque, torque rate
and power come from the hip model's inverse dynamics (motion mode, docs/dynamics.md)
and are found by a search on s solved to 1e-10 relative. "Shortest" is the smallest
cycle at which the limits hold for it and for every slower cycle. A torque limit must
exceed the static gravity torque along the stride, which no duration removes. See
docs/limits.md.

examples:
  python -m pspb_codegen limits --table 656-1 --max-velocity 150 --max-acceleration 1500
  python -m pspb_codegen limits --table 656-1 --max-torque 40 --json limits.json
  python -m pspb_codegen limits --table 545-c --reference csu --timing data --max-power 60
  python -m pspb_codegen limits --table 767-s --file my.toml --kernels kernels/ --max-jerk 3e4
  python -m pspb_codegen limits --plan fit/fit.json --max-torque 40     a fitted plan
  python -m pspb_codegen limits --table 656-1 --max-velocity 150 --json - | jq .binding

--json FILE writes the JSON atomically (a symlink's target is replaced, the link kept);
--json - writes it to standard output, and the text then goes to standard error; a
character device (/dev/null) is written through; a folder, a FIFO, a socket or a
dangling symlink is refused before any work.

{PLAN_HELP}

{STRIDE_HELP}"""


def register(commands: argparse._SubParsersAction) -> None:
    """Add the ``limits`` parser."""
    parser = commands.add_parser(
        "limits", help="shortest cycle that respects actuator limits",
        description="Plan a table on a hip stride (as `report` does) and find the shortest "
        "cycle duration at which the given actuator limits hold when the whole cycle is "
        "uniformly time-scaled; print the binding limit, the peaks at the shortest and at "
        "the planned cycle, and each limit's margin at the planned cycle.",
        formatter_class=argparse.RawDescriptionHelpFormatter, epilog=EPILOG)
    parser.add_argument("--table", metavar="NAME",
                        help="the table (built-in, or defined in --file; or the table of "
                        "--plan)")
    parser.add_argument("--file", type=Path, metavar="TABLE.toml",
                        help="read the table from this TOML file instead of the built-ins")
    parser.add_argument("--kernels", type=Path, metavar="DIR",
                        help="folder the table's kernel was built into (`build --out DIR`; "
                        "default: the built-in generated/)")
    add_limit_options(parser, "limits (at least one; magnitudes, positive)")
    parser.add_argument("--json", type=Path, metavar="FILE",
                        help="also write the result as JSON (schema in docs/limits.md; - for "
                        "standard output)")
    add_plan_option(parser)
    add_stride_options(parser)
    parser.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    """Validate, plan, solve, print (and write the JSON); return the exit status."""
    from ..common import STDOUT, check_output_file, write_json
    from ..design import Limits, PlanSettings, load_reference, make_plan, shortest_cycle
    from ..dynamics import HipModel
    from ..report import limits_record, render_limits

    limits = Limits(**limit_values(args))
    if args.plan is None and args.table is None:
        raise SettingError("--table NAME or --plan FIT.json is required")
    settings = None if args.plan is not None else PlanSettings(**stride_settings(args))
    if args.json is not None:
        check_output_file(args.json)
    from ..design import resolve_tables

    files = [args.file] if args.file else []
    if args.plan is not None:
        plan = saved_plan(args, files, args.kernels)
    else:
        (choice,) = resolve_tables([args.table], files, args.kernels)
        plan = make_plan(load_reference(settings), choice.table, choice.kernel)
    model = HipModel()
    result = shortest_cycle(plan, limits, model)
    to_stdout = args.json is not None and str(args.json) == STDOUT
    # With --json -, standard output carries the JSON alone.
    (sys.stderr if to_stdout else sys.stdout).write(render_limits(result))
    if args.json is not None:
        write_json(args.json, limits_record(result), make_parents=True)
        print(f"{'standard output' if to_stdout else args.json}: written", file=sys.stderr)
    return EXIT_OK
