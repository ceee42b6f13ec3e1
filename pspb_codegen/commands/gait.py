"""``gait``: hip, knee and ankle from a lab recording, planned in sync, fitted, within limits."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..common import EXIT_OK, SettingError
from .options import TABLES_HELP, add_table_options, announce_fit_compile, table_choices

JOINTS = ("hip", "knee", "ankle")
DEFAULT_TABLE = "656-1"

EPILOG = f"""\
examples:
  python -m pspb_codegen gait --recording winter            Winter's markers (shipped)
  python -m pspb_codegen gait --recording csu --fit         the CSU lab's, force-plate events
  python -m pspb_codegen gait --recording trial.c3d --side left --cutoff 8
  python -m pspb_codegen gait --recording ik.mot --forces grf.mot --fit
  python -m pspb_codegen gait --recording winter --joints hip=656-1 knee=656-1 ankle=545-2 \\
      --fit --max-velocity hip=200 knee=400 --c-out controller/

recordings (--recording FILE or a shipped name: winter, csu):
  .c3d        markers (Helen Hayes names, or --markers for others), force plates if any
  .mot/.sto   OpenSim inverse kinematics (joint angles); --forces: its ground reactions
  .csv        2-D markers; Winter's and the CSU lab's layouts are recognised, others
              need --markers ROLE=COLUMN ... (roles trunk hip knee ankle heel toe)
  Markers are low-pass filtered (2nd-order Butterworth forward and backward, --cutoff the
  -3 dB point of both passes) before the angles. Heel strikes and toe-offs come from a
  force plate (20 N) where the foot is on one, else from the markers (Zeni et al. 2008).
  Angles: hip and knee flexion, ankle dorsiflexion positive (docs/gait.md).

the plan:
  Every joint shares the cycle's start, toe-off and end (the strides' mean); via points at
  20 % and 80 % of each phase are each joint's own. Each joint's reference is a periodic
  Fourier model of its mean curve, so the plan repeats with no step at heel strike. --fit
  moves each joint's via points and solves its free derivatives (events fixed, periodic).
  --max-velocity/--max-acceleration/--max-jerk JOINT=VALUE: the shortest cycle at which
  every joint respects its limits, all joints time-scaled together; the binding joint.

writes DIR/gait.json, DIR/gait.md, DIR/gait.png and DIR/gait_<joint>.png; with --c-out,
the plan as one C99 source and header (docs/embedded.md). All of them or none: they are
built beside DIR (and the --c-out folder) and moved in together at the end; other files
there are kept.

{TABLES_HELP}"""


def register(commands: argparse._SubParsersAction) -> None:
    """Add the ``gait`` parser."""
    gait = commands.add_parser(
        "gait", help="hip, knee and ankle from a recording: planned in sync, fitted, limited",
        description="Read a lab recording (C3D, OpenSim Storage or a 2-D marker CSV), cut "
        "it into strides of one side, and plan the hip, knee and ankle on their mean curves "
        "with one shared set of events; optionally fit each joint, find the shortest common "
        "cycle under per-joint limits, and export the plan as C for a controller.",
        formatter_class=argparse.RawDescriptionHelpFormatter, epilog=EPILOG)
    gait.add_argument("--recording", required=True, metavar="FILE|NAME",
                      help="the recording: a .c3d, .mot/.sto or .csv file, or winter/csu")
    gait.add_argument("--forces", type=Path, metavar="FILE",
                      help="the ground-reaction .mot that goes with an OpenSim kinematics file")
    gait.add_argument("--format", choices=("c3d", "mot", "csv"),
                      help="the recording's format (default: from its suffix)")
    gait.add_argument("--markers", nargs="+", default=[], metavar="NAME=LABEL",
                      help="marker names: Helen Hayes names to a C3D's labels (RASI=L_ASIS), "
                      "or a CSV's roles to its column stems (hip=gt)")
    gait.add_argument("--side", choices=("right", "left"), default="right",
                      help="the side whose strides are cut (default: right)")
    gait.add_argument("--cutoff", type=float, default=6.0, metavar="HZ",
                      help="low-pass cut-off of the markers and angles, the -3 dB point of "
                      "the two passes (default: 6)")
    gait.add_argument("--joints", nargs="+", default=[], metavar="JOINT=TABLE",
                      help=f"each joint's table (default: {DEFAULT_TABLE} for hip, knee and "
                      "ankle); joints left out are not planned when any is given")
    gait.add_argument("--fit", action="store_true",
                      help="fit each joint's via-point times and free derivatives (periodic)")
    gait.add_argument("--seed", type=int, default=0, metavar="N",
                      help="seed of the fits' global search (default: 0)")
    group = gait.add_argument_group("per-joint limits (JOINT=VALUE, magnitudes)")
    for quantity, unit in (("velocity", "deg/s"), ("acceleration", "deg/s²"),
                           ("jerk", "deg/s³")):
        group.add_argument(f"--max-{quantity}", nargs="+", default=[], metavar="JOINT=VALUE",
                           dest=f"max_{quantity}", help=f"peak |{quantity}|, {unit}")
    gait.add_argument("--c-out", type=Path, metavar="DIR",
                      help="also write the plan as C99 (gait.c, gait.h) into DIR")
    gait.add_argument("--out", type=Path, default=Path("gait"), metavar="DIR",
                      help="output folder (default: gait/)")
    add_table_options(gait)
    gait.set_defaults(handler=run)


def pairs(values: list[str], option: str) -> dict[str, str]:
    """``NAME=VALUE`` words as a dict, refused in one line when malformed or repeated."""
    out: dict[str, str] = {}
    for word in values:
        name, sep, value = word.partition("=")
        if not sep or not name or not value:
            raise SettingError(f"{option} takes NAME=VALUE words, got {word!r}")
        if name in out:
            raise SettingError(f"{option}: {name} given twice")
        out[name] = value
    return out


def joint_tables(args: argparse.Namespace) -> dict[str, str]:
    """``--joints`` as joint -> table name, checked."""
    chosen = pairs(args.joints, "--joints") or dict.fromkeys(JOINTS, DEFAULT_TABLE)
    unknown = [j for j in chosen if j not in JOINTS]
    if unknown:
        raise SettingError(f"--joints: unknown joint(s) {', '.join(unknown)}; the joints are "
                           f"{', '.join(JOINTS)}")
    return chosen


def joint_limits(args: argparse.Namespace, joints) -> dict[str, dict[str, float]]:
    """The ``--max-*`` options as joint -> quantity -> value, checked."""
    limits: dict[str, dict[str, float]] = {}
    for quantity in ("velocity", "acceleration", "jerk"):
        option = f"--max-{quantity}"
        for joint, text in pairs(getattr(args, f"max_{quantity}"), option).items():
            if joint not in joints:
                raise SettingError(f"{option} {joint}=…: the gait's joints are "
                                   f"{', '.join(joints)}")
            try:
                value = float(text)
            except ValueError:
                raise SettingError(f"{option} {joint}={text}: not a number") from None
            if not (value > 0 and value < float("inf")):
                raise SettingError(f"{option} {joint}={text}: a limit must be a positive "
                                   "finite number")
            limits.setdefault(joint, {})[quantity] = value
    return limits


def run(args: argparse.Namespace) -> int:
    """Check everything, read, plan, fit, write; return the exit status."""
    from ..common import check_output_set
    from ..design import gait_limits
    from ..recordings import read_recording
    from ..report import write_gait

    tables = joint_tables(args)
    limits = joint_limits(args, tables)
    markers = pairs(args.markers, "--markers")
    names = list(dict.fromkeys(tables.values()))  # a table may serve several joints
    by_name = dict(zip(names, table_choices(args, names), strict=True))
    choices = {joint: by_name[name] for joint, name in tables.items()}
    check_output_set(args.out, ("gait.json", "gait.md", "gait.png",
                                *(f"gait_{joint}.png" for joint in tables)))
    if args.c_out is not None:
        check_output_set(args.c_out, ("gait.c", "gait.h"), "--c-out")
    data = read_recording(args.recording, format=args.format, forces=args.forces,
                          side=args.side, cutoff_hz=args.cutoff, markers=markers or None)
    print(f"{data.source}: {len(data.strides)} complete {args.side} stride(s), mean cycle "
          f"{data.cycle_duration_s:.3f} s, toe-off at {data.toe_off_fraction:.3f}", file=sys.stderr)
    from ..design import JointCurve, plan_gait

    if args.fit:
        for choice in by_name.values():
            announce_fit_compile(choice.name, choice.kernel, periodic=True)
    curves = {j: JointCurve(data.mean[j], None if data.sd is None else data.sd[j])
              for j in tables}
    gait = plan_gait(curves, data.cycle_duration_s, data.toe_off_fraction,
                     choices, source=data.source, fit=args.fit, seed=args.seed,
                     progress=lambda line: print(line, file=sys.stderr))
    found = gait_limits(gait, limits) if limits else None
    for path in write_gait(data, gait, found, args.out, c_out=args.c_out):
        print(f"{path}: written", file=sys.stderr)
    for joint, plan in gait.joints.items():
        print(f"{joint}: {plan.plan.name}, {plan.plan.knots.size} knots", file=sys.stderr)
    if found is not None:
        print(f"shortest common cycle {found.shortest_cycle_s:.4g} s (planned "
              f"{found.planned_cycle_s:.4g} s); binding: {found.binding_joint} "
              f"({found.binding[found.binding_joint]})")
    return EXIT_OK
