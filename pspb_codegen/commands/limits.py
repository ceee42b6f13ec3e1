"""``limits``: the shortest cycle a hip actuator can follow under its limits.

Also :func:`limits`, the same from Python (``pspb_codegen.limits``): the
command and the function go through one path, :func:`solve_limits` (the
table planned, then :func:`~pspb_codegen.design.shortest_cycle`) and
:func:`~pspb_codegen.report.limits_record`, so the function returns what
``limits --json`` writes.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import TYPE_CHECKING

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

if TYPE_CHECKING:  # NumPy and the planning stack: only when a call needs them
    from ..design import LimitsResult, Plan
    from ..dynamics import HipModel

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

From Python, pspb_codegen.limits("656-1", velocity=150) returns the record --json
writes (the torque, torque-rate and power peaks only with a limit on one of them or
dynamics=True; the command always computes them).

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


#: The stride arguments of :func:`solve_limits` and their defaults (those of
#: :class:`~pspb_codegen.design.PlanSettings`): a :class:`~pspb_codegen.design.Plan` brings its own.
_STRIDE_DEFAULTS = {"reference": "winter", "timing": "paper", "toe_off": None, "column": None,
                    "cycle_duration": None, "units": None, "harmonics": 8, "file": None,
                    "kernels": None}


def solve_limits(table: str | Plan, *, reference: str = "winter", timing: str = "paper",
                 velocity: float | None = None, acceleration: float | None = None,
                 jerk: float | None = None, torque: float | None = None,
                 torque_rate: float | None = None, power: float | None = None,
                 dynamics: bool = False, toe_off: float | None = None,
                 column: str | None = None, cycle_duration: float | None = None,
                 units: str | None = None, harmonics: int = 8,
                 file: str | Path | None = None, kernels: str | Path | None = None,
                 model: HipModel | None = None) -> LimitsResult:
    """``limits`` short of its output: plan ``table`` on a stride, then
    :func:`~pspb_codegen.design.shortest_cycle` (the command's and :func:`limits`' one path).

    Parameters
    ----------
    table : str or Plan
        A table name (built-in, or defined in ``file``), planned on the stride
        as ``report`` and ``limits --table`` plan it; or a plan already made
        (``pspb_codegen.fit``'s, ``make_plan``'s), which brings
        its own stride: the stride arguments must then be left as they are.
    reference, timing, toe_off, column, cycle_duration, units, harmonics
        The stride options (:class:`~pspb_codegen.design.PlanSettings`).
    velocity, acceleration, jerk, torque, torque_rate, power
        The limits (:class:`~pspb_codegen.design.Limits`; deg/s, deg/s², deg/s³, N·m, N·m/s, W); at
        least one.
    dynamics : bool
        Also compute the torque, torque rate and power peaks when none of them
        is limited (they cost an inverse-dynamics pass per cycle).
    file, kernels
        A TOML file of tables and the folder its kernels were built into.
    model : HipModel, optional
        The hip model of the dynamic quantities (default :class:`~pspb_codegen.dynamics.HipModel`).

    Raises
    ------
    UserError
        Before any work, in one line as the command says it: no limit, a limit
        that is not a positive finite number, an unknown table, a stride
        option out of range, a stride argument beside a plan; then as
        :func:`~pspb_codegen.design.shortest_cycle`.
    """
    from ..common import SettingError
    from ..design import (
        Limits,
        Plan,
        PlanSettings,
        load_reference,
        make_plan,
        resolve_tables,
        shortest_cycle,
    )

    limits = Limits(velocity=velocity, acceleration=acceleration, jerk=jerk, torque=torque,
                    torque_rate=torque_rate, power=power)
    stride = {"reference": reference, "timing": timing, "toe_off": toe_off, "column": column,
              "cycle_duration": cycle_duration, "units": units, "harmonics": harmonics,
              "file": file, "kernels": kernels}
    if isinstance(table, Plan):
        given = [name for name, value in stride.items() if value != _STRIDE_DEFAULTS[name]]
        if given:
            raise SettingError(f"a plan brings its own stride and table: {', '.join(given)} "
                               "cannot be given with it")
        plan = table
    else:
        settings = PlanSettings(reference=reference, timing=timing, toe_off=toe_off,
                                column=column, cycle_duration=cycle_duration, units=units,
                                harmonics=harmonics)
        (choice,) = resolve_tables([table], [] if file is None else [file], kernels)
        plan = make_plan(load_reference(settings), choice.table, choice.kernel)
    return shortest_cycle(plan, limits, model, dynamics=dynamics)


def limits(table: str | Plan, *, reference: str = "winter", timing: str = "paper",
           velocity: float | None = None, acceleration: float | None = None,
           jerk: float | None = None, torque: float | None = None,
           torque_rate: float | None = None, power: float | None = None,
           dynamics: bool = False, toe_off: float | None = None, column: str | None = None,
           cycle_duration: float | None = None, units: str | None = None,
           harmonics: int = 8, file: str | Path | None = None,
           kernels: str | Path | None = None, model: HipModel | None = None) -> dict:
    """The shortest uniformly time-scaled cycle of a table under actuator limits, as the
    record ``limits --json`` writes (``pspb_codegen.limits``).

    Parameters
    ----------
    table : str or Plan
        A table name (built-in, or one of ``file``), planned on the stride as
        ``limits --table`` plans it; or a :class:`~pspb_codegen.design.Plan`
        (``pspb_codegen.fit(...)``'s, say), which brings its own stride: leave
        the stride arguments as they are.
    reference, timing, toe_off, column, cycle_duration, units, harmonics
        The stride options of the command (``--reference`` …).
    velocity, acceleration, jerk, torque, torque_rate, power
        The limits, magnitudes in deg/s, deg/s², deg/s³, N·m, N·m/s, W
        (``--max-velocity`` …); at least one.
    dynamics : bool
        Also compute the torque, torque-rate and power peaks when none of them
        is limited.  Without it (the default) a call with kinematic limits only
        costs the exact kinematic peaks, and those peaks are ``None``; the
        command always computes them (``dynamics=True``).
    file, kernels
        ``--file TABLE.toml`` and ``--kernels DIR``.
    model : HipModel, optional
        The hip model of the dynamic quantities (the command's default).

    Returns
    -------
    dict
        ``table``, ``limits``, ``shortest_cycle_s``, ``binding``,
        ``at_shortest``, ``at_planned`` (with ``feasible``): the schema of
        docs/limits.md, plain numbers, ``None`` where the JSON has ``null``.

    Raises
    ------
    UserError
        Before any work, with the command's one-line messages: no limit, a
        limit that is not a positive finite number, an unknown table, a bad
        stride option; a limit no cycle can meet or out of range
        (docs/limits.md).

    Examples
    --------
    >>> pspb_codegen.limits("656-1", velocity=150, acceleration=1500)["shortest_cycle_s"]
    ... # doctest: +SKIP
    1.3184547557504119
    """
    from ..report import limits_record

    return limits_record(solve_limits(
        table, reference=reference, timing=timing, velocity=velocity,
        acceleration=acceleration, jerk=jerk, torque=torque, torque_rate=torque_rate,
        power=power, dynamics=dynamics, toe_off=toe_off, column=column,
        cycle_duration=cycle_duration, units=units, harmonics=harmonics, file=file,
        kernels=kernels, model=model))


def run(args: argparse.Namespace) -> int:
    """Validate, plan, solve, print (and write the JSON); return the exit status."""
    from ..common import STDOUT, check_output_file, write_json
    from ..design import Limits, PlanSettings
    from ..report import limits_record, render_limits

    values = limit_values(args)
    Limits(**values)  # the limits refused first, as solve_limits would
    if args.plan is None and args.table is None:
        raise SettingError("--table NAME or --plan FIT.json is required")
    stride = {} if args.plan is not None else stride_settings(args)
    if stride:
        PlanSettings(**stride)  # a bad stride option refused before the output is checked
    if args.json is not None:
        check_output_file(args.json)
    if args.plan is not None:
        table = saved_plan(args, [args.file] if args.file else [], args.kernels)
    else:
        table = args.table
        stride.update(file=args.file, kernels=args.kernels)
    # The command prints and writes every peak: the dynamic ones cost ~10 ms, the process
    # start far more.
    result = solve_limits(table, **values, **stride, dynamics=True)
    to_stdout = args.json is not None and str(args.json) == STDOUT
    # With --json -, standard output carries the JSON alone.
    (sys.stderr if to_stdout else sys.stdout).write(render_limits(result))
    if args.json is not None:
        write_json(args.json, limits_record(result), make_parents=True)
        print(f"{'standard output' if to_stdout else args.json}: written", file=sys.stderr)
    return EXIT_OK
