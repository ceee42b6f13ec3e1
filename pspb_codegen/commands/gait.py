"""``gait``: hip, knee and ankle from a lab recording, planned in sync, fitted, within limits."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..common import EXIT_OK, SettingError
from .options import TABLES_HELP, add_table_options, announce_fit_compile, table_choices

JOINTS = ("hip", "knee", "ankle")
DEFAULT_TABLE = "656-1"
#: The per-joint limits and their units; the last three need the leg model (--mass).
LIMIT_QUANTITIES = (("velocity", "deg/s"), ("acceleration", "deg/s²"), ("jerk", "deg/s³"),
                    ("torque", "N·m"), ("torque_rate", "N·m/s"), ("power", "W"))
LEG_QUANTITIES = ("torque", "torque_rate", "power")

EPILOG = f"""\
examples:
  python -m pspb_codegen gait --recording winter            Winter's markers (shipped)
  python -m pspb_codegen gait --recording csu --fit         the CSU lab's, force-plate events
  python -m pspb_codegen gait --recording trial.c3d --side left --cutoff 8
  python -m pspb_codegen gait --recording ik.mot --forces grf.mot --fit
  python -m pspb_codegen gait --recording winter --joints hip=656-1 knee=656-1 ankle=545-2 \\
      --fit --max-velocity hip=200 knee=400 --c-out controller/
  python -m pspb_codegen gait --recording csu --mass 67.2 --max-torque hip=40 knee=25
  python -m pspb_codegen gait --recording winter --mass 56.7 --height 1.73 --max-power knee=40
  python -m pspb_codegen gait --recording csu --mass 67.2 --simulate computed-torque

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

the leg's torques (--mass KG; docs/gait.md, "Torques along the plan"):
  The planned hip, knee and ankle drive the leg model (thigh, shank, foot; segment
  fractions from Winter's table or --segments FILE) hanging from a FIXED hip joint: the
  plan has no pelvis path. Segment lengths from the recording's markers where they give
  them (2-D markers with a force plate, OpenSim with --height), else from --height
  (Winter's fractions). Swing (toe-off to heel strike): no load. Stance: the recorded
  force plate's load (the force and its moment about the ankle), each stride on the
  plate time-normalised to the cycle and averaged, on the plan's foot; pelvis upright.
  Without a force plate the stance is left out of
  the peaks, work and limits (a leg in the air is no stance). Torques: hip flexor, knee
  flexor, ankle dorsiflexor moments positive, N·m; power = torque × joint rate, W.
  --max-torque/--max-torque-rate/--max-power JOINT=VALUE (N·m, N·m/s, W) join the
  limits: the torque's motion part scales as 1/s² with the cycle and gravity's not, so
  a torque limit below a joint's static torque is met by no cycle and is refused.
  --simulate computed-torque|pd drives the leg along the plan with RK4 (hip fixed, the
  stance load as above; --dt, --kp, --kd, --initial-error; docs/dynamics.md, "The leg").

writes DIR/gait.json, DIR/gait.md, DIR/gait.png and DIR/gait_<joint>.png (with --mass
also DIR/gait_torques.png: torque and power per joint over the cycle; with --simulate
DIR/gait_simulation.png); with --c-out,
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
    for quantity, unit in LIMIT_QUANTITIES:
        group.add_argument(f"--max-{quantity.replace('_', '-')}", nargs="+", default=[],
                           metavar="JOINT=VALUE", dest=f"max_{quantity}",
                           help=f"peak |{quantity.replace('_', ' ')}|, {unit}"
                           + (" (needs --mass)" if quantity in LEG_QUANTITIES else ""))
    leg = gait.add_argument_group("the leg's torques")
    leg.add_argument("--mass", type=float, metavar="KG",
                     help="body mass: the leg's torques and powers along the plan")
    leg.add_argument("--height", type=float, metavar="M",
                     help="body height: segment lengths (Winter's fractions) when the "
                     "recording's markers do not give them")
    leg.add_argument("--segments", type=Path, metavar="FILE",
                     help="segment-parameter CSV with the columns of Winter's table "
                     "(default: Winter 2009, Table 4.1, shipped)")
    sim = gait.add_argument_group("the leg simulated along the plan (with --mass)")
    sim.add_argument("--simulate", choices=("computed-torque", "pd"), metavar="MODE",
                     help="drive the leg model along the plan with RK4 (hip fixed, the "
                     "stance load as above): computed-torque or pd; gait.json gets a "
                     "'simulation' section, DIR/gait_simulation.png")
    sim.add_argument("--dt", type=float, metavar="S",
                     help="largest RK4 step, s (default 0.001; each stretch "
                     "between knots gets equal steps; checked against RK4's stability bound)")
    sim.add_argument("--kp", type=float, metavar="GAIN",
                     help="proportional gain of every joint: computed torque 1/s² (default "
                     "400), pd N·m/rad (default each joint's own inertia M_ii × 400)")
    sim.add_argument("--kd", type=float, metavar="GAIN",
                     help="derivative gain of every joint: computed torque 1/s (default 40), "
                     "pd N·m·s/rad (default M_ii × 40)")
    sim.add_argument("--initial-error", type=float, metavar="DEG",
                     help="every joint's angle error at the start, degrees (default 0)")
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
    for quantity, _ in LIMIT_QUANTITIES:
        option = f"--max-{quantity.replace('_', '-')}"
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
            if quantity in LEG_QUANTITIES and args.mass is None:
                raise SettingError(f"{option} needs the leg model: give the body mass with "
                                   "--mass KG")
            limits.setdefault(joint, {})[quantity] = value
    return limits


def leg_settings(args: argparse.Namespace, joints):
    """The body's options checked (before any work); the segment table, or None without
    ``--mass``."""
    import math

    for option, value in (("--mass", args.mass), ("--height", args.height)):
        if value is not None and not (math.isfinite(value) and value > 0):
            raise SettingError(f"{option} must be a positive finite number, got {value:g}")
    if args.mass is None:
        given = [o for o, v in (("--height", args.height), ("--segments", args.segments))
                 if v is not None]
        if given:
            raise SettingError(f"{' and '.join(given)}: only with --mass KG (the leg's torques)")
        return None
    missing = [j for j in JOINTS if j not in joints]
    if missing:
        raise SettingError(f"--mass: the leg's torques need the hip, knee and ankle planned; "
                           f"--joints leaves out {', '.join(missing)}")
    from ..spec import read_segment_table, winter_segment_table

    return winter_segment_table() if args.segments is None else read_segment_table(args.segments)


def simulation_settings(args: argparse.Namespace, segments):
    """The simulation's options checked before any work: the controller, or None."""
    import math

    options = {"--dt": args.dt, "--kp": args.kp, "--kd": args.kd,
               "--initial-error": args.initial_error}
    if args.simulate is None:
        given = [o for o, v in options.items() if v is not None]
        if given:
            raise SettingError(f"{', '.join(given)}: only with --simulate MODE")
        return None
    if segments is None:
        raise SettingError("--simulate needs the leg model: give the body mass with --mass KG")
    for option, value in options.items():
        if value is not None and not math.isfinite(value):
            raise SettingError(f"{option} must be a finite number, got {value:g}")
    for option in ("--dt", "--kp", "--kd"):
        if options[option] is not None and not options[option] > 0:
            raise SettingError(f"{option} must be positive, got {options[option]:g}")
    from ..dynamics import LegController

    def every_joint(value):
        return None if value is None else (value, value, value)

    return LegController(mode=args.simulate, kp=every_joint(args.kp), kd=every_joint(args.kd))


def leg_model(args: argparse.Namespace, recording, data, segments):
    """The leg model and the stance load of the recording; what the lengths came from.

    Lengths from the recording's markers where :func:`~pspb_codegen.recordings.leg_inputs`
    gives them (a force plate needed), else from ``--height``; the load from its force plate.
    """
    from ..design import stance_load
    from ..dynamics import leg_joint_positions, leg_model_from_segments
    from ..recordings import RecordingError, leg_inputs
    from ..spec import WINTER_LENGTH_FRACTIONS

    try:
        inputs = leg_inputs(recording, side=args.side, cutoff_hz=args.cutoff,
                            height_m=args.height)
    except RecordingError as exc:
        inputs, why = None, str(exc)
    if inputs is not None:
        lengths = inputs.lengths_m
        model = leg_model_from_segments(segments, args.mass, lengths["thigh"],
                                        lengths["shank"], lengths["foot"],
                                        foot_axis=inputs.foot_axis)
        ankle = leg_joint_positions(model, inputs.q, inputs.base[:, 2])["ankle"]
        load = stance_load(inputs.time_s, inputs.load, ankle, data.strides, data.source)
        return model, load, inputs.geometry
    if args.height is None:
        raise SettingError(f"--mass: {data.source} gives no segment lengths ({why}); give the "
                           "body height with --height M")
    fractions = WINTER_LENGTH_FRACTIONS
    model = leg_model_from_segments(segments, args.mass, fractions["thigh"] * args.height,
                                    fractions["shank"] * args.height,
                                    fractions["foot_length"] * args.height)
    return model, None, (f"lengths from the height {args.height:g} m (Winter's fractions: "
                         f"thigh {fractions['thigh']} H, shank {fractions['shank']} H, foot "
                         f"{fractions['foot_length']} H along its forward axis); no force "
                         f"plate ({why.split(': ', 1)[-1]})")


def run(args: argparse.Namespace) -> int:
    """Check everything, read, plan, fit, write; return the exit status."""
    from ..common import check_output_set
    from ..design import gait_dynamics, gait_limits
    from ..recordings import gait_data, read
    from ..report import write_gait

    tables = joint_tables(args)
    limits = joint_limits(args, tables)
    segments = leg_settings(args, tables)
    controller = simulation_settings(args, segments)
    markers = pairs(args.markers, "--markers")
    names = list(dict.fromkeys(tables.values()))  # a table may serve several joints
    by_name = dict(zip(names, table_choices(args, names), strict=True))
    choices = {joint: by_name[name] for joint, name in tables.items()}
    check_output_set(args.out, ("gait.json", "gait.md", "gait.png",
                                *(f"gait_{joint}.png" for joint in tables),
                                *(("gait_torques.png",) if segments is not None else ()),
                                *(("gait_simulation.png",) if controller is not None else ())))
    if args.c_out is not None:
        check_output_set(args.c_out, ("gait.c", "gait.h"), "--c-out")
    # Read once: the strides, and with --mass the leg's inputs (force plate, lengths).
    recording = read(args.recording, format=args.format, forces=args.forces,
                     markers=markers or None)
    data = gait_data(recording, side=args.side, cutoff_hz=args.cutoff)
    leg = None if segments is None else leg_model(args, recording, data, segments)
    print(f"{data.source}: {len(data.strides)} complete {args.side} stride(s), mean cycle "
          f"{data.cycle_duration_s:.3f} s, toe-off at {data.toe_off_fraction:.3f}", file=sys.stderr)
    from ..design import JointCurve, plan_gait

    if args.fit:
        for choice in by_name.values():
            announce_fit_compile(choice.name, choice.kernel)
    curves = {j: JointCurve(data.mean[j], None if data.sd is None else data.sd[j])
              for j in tables}
    gait = plan_gait(curves, data.cycle_duration_s, data.toe_off_fraction,
                     choices, source=data.source, fit=args.fit, seed=args.seed,
                     progress=lambda line: print(line, file=sys.stderr))
    dynamics = None if leg is None else gait_dynamics(
        {j: p.plan for j, p in gait.joints.items()}, leg[0], gait.cycle_s,
        gait.shared_knots[1], load=leg[1])
    found = gait_limits(gait, limits, dynamics) if limits else None
    simulation = None if controller is None else simulate_gait(args, gait, leg, controller)
    body = None if leg is None else {
        "mass_kg": args.mass, "height_m": args.height,
        "segments": segments.source, "geometry": leg[2]}
    for path in write_gait(data, gait, found, args.out, c_out=args.c_out, dynamics=dynamics,
                           body=body, simulation=simulation):
        print(f"{path}: written", file=sys.stderr)
    for joint, plan in gait.joints.items():
        print(f"{joint}: {plan.plan.name}, {plan.plan.knots.size} knots", file=sys.stderr)
    if dynamics is not None:
        phases = "stance, swing" if dynamics.load is not None else "swing only, no force plate"
        for joint, peaks in dynamics.peaks().items():
            print(f"{joint}: peak torque {peaks['torque']:.1f} N·m, torque rate "
                  f"{peaks['torque_rate']:.0f} N·m/s, power {peaks['power']:.1f} W "
                  f"({phases}; hip fixed)")
    if simulation is not None:
        for joint, row in simulation.summary().items():
            print(f"{joint} ({args.simulate}): tracking RMSE {row['tracking_rmse_deg']:.3g}°, "
                  f"peak torque {row['peak_torque_Nm']:.1f} N·m, work +{row['positive_J']:.2f}"
                  f" / {row['negative_J']:.2f} J")
    if found is not None:
        print(f"shortest common cycle {found.shortest_cycle_s:.4g} s (planned "
              f"{found.planned_cycle_s:.4g} s); binding: {found.binding_joint} "
              f"({found.binding[found.binding_joint]})")
    return EXIT_OK


def simulate_gait(args: argparse.Namespace, gait, leg, controller):
    """The leg driven along the gait's plans by RK4 (``dynamics.simulate_leg``)."""
    from ..dynamics import LEG_DEFAULT_DT, simulate_leg

    model, load, _ = leg
    plans = [gait.joints[j].plan for j in JOINTS]
    forces = None if load is None else (lambda t: load.at(t / gait.cycle_s))  # about the ankle
    error = 0.0 if args.initial_error is None else args.initial_error
    return simulate_leg(plans, model, controller=controller,
                        dt=LEG_DEFAULT_DT if args.dt is None else args.dt,
                        initial_error_deg=(error, error, error), load=forces)
