"""``dynamics``: joint moments and powers from a lab recording (inverse dynamics)."""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from ..common import EXIT_OK, SettingError

EPILOG = """\
examples:
  python -m pspb_codegen dynamics --recording csu --mass 67.2
      the CSU lab's treadmill trial (shipped): 2-D markers and force plate 2
  python -m pspb_codegen dynamics --recording trial.csv --mass 70 --cutoff 8 --out dyn/
      a 2-D marker CSV of the same layout (STEM_x_m, STEM_y_m, NAME_Fx_N, NAME_Fy_N,
      NAME_Mz_Nm about the lab origin)
  python -m pspb_codegen dynamics --recording subject01_walk1_ik.mot \\
      --forces subject01_walk1_grf.mot --mass 72.6 --height 1.80
      OpenSim inverse kinematics with its ground reactions (the right foot's columns
      unprefixed, the left's 1_)
  python -m pspb_codegen dynamics --recording csu --mass 67.2 --segments my_table.csv

conventions (docs/inverse_dynamics.md):
  A planar thigh-shank-foot leg seen from the subject's right: x forward, y up,
  counter-clockwise positive. Angles in degrees, hip and knee flexion and ankle
  dorsiflexion positive (docs/gait.md). Moments are the proximal segment's on the
  distal one, hip flexor, knee flexor and ankle dorsiflexor positive, in N·m per kg
  of body mass; power is moment x joint angular velocity, W/kg, positive where the
  joint's moment generates energy. OpenSim reports the knee negative in flexion and
  the CSU lab's 2-D code reports ankle plantarflexion positive: negate those to
  compare.

inputs:
  Markers (or joint angles) and force plate are low-pass filtered alike: 2nd-order
  Butterworth forward and backward, --cutoff the -3 dB point of both passes
  (default 6 Hz, below half the sampling rate); rates and accelerations by central
  differences. Segment masses, centres of mass and radii of gyration are fractions
  from the segment table (default: Winter 2009 Table 4.1, Dempster's parameters;
  --segments FILE: a CSV with the columns Segment, Definition, Mass, CM prox,
  CM dist, Rg CM, Rg prox, Rg dist and the rows Thigh, Leg (the shank) and Foot),
  times --mass. Segment lengths: from the markers (mean over the trial), else from
  --height (thigh 0.245 H, shank 0.246 H, Winter 2009 Fig. 4.1). Without markers the
  hip joint centre is the pelvis origin plus gait2392's hip location in the pelvis,
  (-0.0707, -0.0661, 0.0835) m, scaled by --height / 1.80 m (or --hip-offset X Y Z).
  Strides are cut as gait cuts them (force-plate heel strikes and toe-offs at 20 N,
  else Zeni et al. 2008 from the markers).

writes DIR/dynamics.json (the trial's time, angles, moments and powers per joint,
each stride, mean and SD over the strides on 0-100 % of the cycle, the segment
fractions and the model used), DIR/dynamics_moments.png and DIR/dynamics_powers.png
(per joint: every stride thin, mean +- SD band). All of them or none: built beside
DIR and moved in together; other files there are kept."""


def register(commands: argparse._SubParsersAction) -> None:
    """Add the ``dynamics`` parser."""
    parser = commands.add_parser(
        "dynamics", help="joint moments and powers of hip, knee and ankle from a recording",
        description="Inverse dynamics of a lab recording: the hip, knee and ankle moments "
        "and powers of one leg over the trial and per stride, with the recorded ground "
        "reaction, through the SymPy-derived leg model's compiled kernels.",
        formatter_class=argparse.RawDescriptionHelpFormatter, epilog=EPILOG)
    parser.add_argument("--recording", required=True, metavar="FILE|NAME",
                        help="a 2-D marker .csv with a force plate, an OpenSim .mot, or csu")
    parser.add_argument("--forces", type=Path, metavar="FILE",
                        help="the ground-reaction .mot that goes with an OpenSim .mot")
    parser.add_argument("--side", choices=("right", "left"), default="right",
                        help="the leg (default: right)")
    parser.add_argument("--mass", type=float, metavar="KG",
                        help="body mass, kg (required)")
    parser.add_argument("--height", type=float, metavar="M",
                        help="body height, m (required without markers: segment lengths and "
                        "the hip's place in the pelvis)")
    parser.add_argument("--hip-offset", nargs=3, type=float, metavar=("X", "Y", "Z"),
                        help="the hip joint centre in the pelvis frame, m (OpenSim's axes: x "
                        "forward, y up, z right), for joint-angle recordings (default: "
                        "gait2392's, scaled by --height / 1.80 m)")
    parser.add_argument("--segments", type=Path, metavar="FILE",
                        help="segment-parameter CSV (default: Winter's, shipped)")
    parser.add_argument("--cutoff", type=float, default=6.0, metavar="HZ",
                        help="low-pass cut-off of markers (angles) and plate, the -3 dB point "
                        "of the two passes (default: 6)")
    parser.add_argument("--out", type=Path, default=Path("dynamics"), metavar="DIR",
                        help="output folder (default: dynamics/)")
    parser.set_defaults(handler=run)


def _check_numbers(args: argparse.Namespace) -> None:
    """The numbers, refused in one line before anything is read."""
    if args.mass is None:
        raise SettingError("--mass KG is required: the moments are per kg of body mass and "
                           "the segment masses are fractions of it")
    for option, value, unit in (("--mass", args.mass, "kg"), ("--height", args.height, "m")):
        if value is not None and not (math.isfinite(value) and value > 0):
            raise SettingError(f"{option} must be a positive number of {unit}, not {value:g}")
    if not (math.isfinite(args.cutoff) and args.cutoff > 0):
        raise SettingError(f"--cutoff must be a positive number of Hz, not {args.cutoff:g}")
    if args.hip_offset is not None and not all(math.isfinite(v) for v in args.hip_offset):
        raise SettingError("--hip-offset takes three finite numbers (metres)")


def run(args: argparse.Namespace) -> int:
    """Check everything, read, compute, write; return the exit status."""
    from ..common import check_output_set
    from ..lab import recording_dynamics
    from ..recordings import read
    from ..report import DYNAMICS_FILES, write_dynamics
    from ..spec import read_segment_table, winter_segment_table

    _check_numbers(args)
    segments = (winter_segment_table() if args.segments is None
                else read_segment_table(args.segments))
    check_output_set(args.out, DYNAMICS_FILES)
    recording = read(args.recording, forces=args.forces)
    if args.hip_offset is not None and recording.angles is None:
        raise SettingError(f"--hip-offset is for joint-angle recordings; {recording.source} "
                           "has markers, and its hip marker is the hip joint centre")
    result = recording_dynamics(recording, mass_kg=args.mass, side=args.side,
                                cutoff_hz=args.cutoff, height_m=args.height,
                                segments=segments,
                                hip_in_pelvis_m=None if args.hip_offset is None
                                else tuple(args.hip_offset))
    print(f"{result.source}: {len(result.strides)} {args.side} stride(s); segment lengths "
          + ", ".join(f"{k} {v:.3f} m" for k, v in result.inputs.lengths_m.items()),
          file=sys.stderr)
    for path in write_dynamics(result, args.out):
        print(f"{path}: written", file=sys.stderr)
    for joint in ("hip", "knee", "ankle"):
        moment = result.mean["moment_Nm_kg"][joint]
        power = result.mean["power_W_kg"][joint]
        print(f"{joint}: mean-cycle moment {moment.min():+.3f} to {moment.max():+.3f} N·m/kg, "
              f"power {power.min():+.3f} to {power.max():+.3f} W/kg")
    return EXIT_OK
