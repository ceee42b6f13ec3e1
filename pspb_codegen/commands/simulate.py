"""``simulate``: drive the hip model along a table's trajectory."""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from ..common import EXIT_OK, SettingError
from .options import (
    PLAN_HELP,
    STRIDE_HELP,
    TABLES_HELP,
    add_plan_option,
    add_stride_options,
    add_table_options,
    saved_plan,
    stride_settings,
    table_choices,
)

#: The files ``simulate`` writes into ``--out``, checked before any work.
OUTPUTS = ("simulation.json", "simulation.png")

#: Options each mode does not use (refused, never ignored), and why.
UNUSED = {"motion": (("kp", "kd", "mismatch", "initial_error"),
                     "the motion is prescribed: no feedback, no believed model"),
          "pd": (("mismatch",), "PD control uses no model of the thigh"),
          "computed-torque": ((), "")}


def register(commands: argparse._SubParsersAction) -> None:
    """Add the ``simulate`` parser."""
    simulate = commands.add_parser(
        "simulate", help="drive the hip model along a table's trajectory",
        description="Plan a table on a hip stride (as `report` does), then drive the hip "
        "model of docs/dynamics.md (trunk fixed, thigh a physical pendulum, the paper's "
        "Table VII) along it with a fixed-step RK4, and write simulation.json and "
        "simulation.png: desired and actual angle, joint torque, tracking error.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="modes:\n"
        "  computed-torque  feedforward through the believed model + PD feedback;\n"
        "                   --kp [1/s²], --kd [1/s] (default 400, 40: critically damped);\n"
        "                   --mismatch, --initial-error\n"
        "  pd               pure PD; --kp [N·m/rad], --kd [N·m·s/rad] (default I·400, I·40);\n"
        "                   --initial-error\n"
        "  motion           prescribed motion, torque by inverse dynamics (the paper's\n"
        "                   motion mode); takes none of --kp, --kd, --mismatch,\n"
        "                   --initial-error\n"
        "An option a mode does not use is refused. Gains must be positive. --dt must keep\n"
        "RK4 stable for the gains (the largest stable --dt is in the message when it\n"
        "does not; docs/dynamics.md derives the bound) and take at most 1,000,000 steps.\n\n"
        "examples:\n"
        "  python -m pspb_codegen simulate --table 656-1\n"
        "  python -m pspb_codegen simulate --table 545-1 --mode pd --initial-error 2\n"
        "  python -m pspb_codegen simulate --table 434-1 --mismatch 0.1 --damping 0.5\n"
        "  python -m pspb_codegen simulate --table 767-s --file my.toml --kernels k/\n"
        "  python -m pspb_codegen simulate --plan fit/fit.json     the fitted plan of `fit`\n\n"
        f"{PLAN_HELP}\n\n{STRIDE_HELP}\n\n{TABLES_HELP}",
    )
    simulate.add_argument("--table", metavar="NAME",
                          help="table: built-in, or from --file (or the table of --plan)")
    simulate.add_argument("--mode", choices=("computed-torque", "pd", "motion"),
                          default="computed-torque")
    simulate.add_argument("--dt", type=float, default=1e-4, metavar="SECONDS",
                          help="largest RK4 step (default 1e-4; each segment gets equal steps)")
    simulate.add_argument("--kp", type=float, help="proportional gain (units: see modes)")
    simulate.add_argument("--kd", type=float, help="derivative gain (units: see modes)")
    simulate.add_argument("--damping", type=float, default=0.0, metavar="N·m·s/rad",
                          help="viscous joint damping of the model (default 0)")
    simulate.add_argument("--mismatch", type=float, metavar="FRACTION",
                          help="the controller believes a thigh mass (1 + FRACTION) times "
                          "the true one (default 0)")
    simulate.add_argument("--initial-error", type=float, metavar="DEG",
                          help="initial angle error in degrees (default 0)")
    simulate.add_argument("--out", type=Path, default=Path("simulation"), metavar="DIR",
                          help="output folder (default: simulation/)")
    add_plan_option(simulate)
    add_table_options(simulate)
    add_stride_options(simulate)
    simulate.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    """Plan the table, simulate, write simulation.json/.png; return the exit status."""
    from ..common import check_output_set, staged_folders, write_json
    from ..design import PlanSettings, load_reference
    from ..dynamics import Controller, HipModel, check_run, simulate
    from ..kernels import NUMPY_EVALUATOR
    from ..report import draw_simulation, simulation_record

    # Everything is checked before any work: settings, paths, table and kernel, stride, step.
    unused, why = UNUSED[args.mode]
    for name in unused:
        if getattr(args, name) is not None:
            raise SettingError(f"--{name.replace('_', '-')} is not used by --mode {args.mode} "
                               f"({why}); leave it out")
    for option, value in (("--kp", args.kp), ("--kd", args.kd)):
        if value is not None and not (math.isfinite(value) and value > 0):
            raise SettingError(f"{option} must be a positive number, got {value:g}")
    mismatch = 0.0 if args.mismatch is None else args.mismatch
    if not (math.isfinite(mismatch) and mismatch > -1):
        raise SettingError(f"--mismatch must be a fraction above -1, got {mismatch:g}")
    model = HipModel(damping=args.damping)
    controller = Controller(mode=args.mode, kp=args.kp, kd=args.kd,
                            believed=model.scaled(1.0 + mismatch)
                            if args.mode == "computed-torque" else None)
    error = (0.0 if args.initial_error is None else args.initial_error, 0.0)
    if args.plan is None and args.table is None:
        raise SettingError("--table NAME or --plan FIT.json is required")
    settings = None if args.plan is not None else PlanSettings(**stride_settings(args))
    check_output_set(args.out, OUTPUTS)
    if args.plan is not None:
        plan = saved_plan(args, args.file, args.kernels)
    else:
        (choice,) = table_choices(args, [args.table])
        plan = choice.plan(load_reference(settings))
    check_run(plan.knots, args.dt, args.mode, *controller.gains(model), model.vector(),
              (controller.believed or model).vector(), error)
    sim = simulate(NUMPY_EVALUATOR, plan.coefficients, plan.knots, model=model,
                   controller=controller, dt=args.dt, initial_error_deg=error)
    with staged_folders(args.out) as (stage,):  # both files, or neither
        write_json(stage / "simulation.json", simulation_record(sim, plan))
        draw_simulation(sim, plan.name, stage / "simulation.png")
    for name in OUTPUTS:
        print(f"{args.out / name}: written", file=sys.stderr)
    summary = sim.summary()
    print(f"{plan.name} ({args.mode}): tracking RMSE {summary['tracking_rmse_deg']:.3g}°, "
          f"peak torque {summary['peak_torque_Nm']:.1f} N·m, RMS {summary['rms_torque_Nm']:.1f} "
          f"N·m, peak rate {summary['peak_torque_rate_Nm_per_s']:.0f} N·m/s, positive work "
          f"{summary['positive_work_J']:.2f} J")
    return EXIT_OK
