"""Command line: ``python -m pspb_codegen build | list | show``.

Errors in tables are printed as ``FILE: table NAME: segment N: problem``
with exit status 2 and no traceback; nothing is written when any table
fails.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from . import __version__
from .spec import ConstraintTable, TableError, knot_continuity, order_name
from .toml_tables import check_unique, presets, read_table_file

EXIT_OK, EXIT_STALE, EXIT_USAGE = 0, 1, 2

_DESCRIPTION = """\
Compile PSPB constraint tables (polynomial segments with polynomial blends)
into numba kernels (or C99): each table is validated, SymPy derives the
closed-form coefficients of every segment, and Jinja2 templates emit one
module per table with njit(cache=True) evaluators.  Then score the tables
against a real hip stride (report), drive a hip model with them (simulate)
and time them against the alternatives (bench).
"""

_EPILOG = """\
examples:
  python -m pspb_codegen build                 compile the built-in tables into generated/
  python -m pspb_codegen build --check         exit 1 if generated/ is stale (CI)
  python -m pspb_codegen build my.toml --out kernels/
  python -m pspb_codegen build --target c      C99 sources of the built-in tables, generated/c/
  python -m pspb_codegen list                  the tables and their constraint layouts
  python -m pspb_codegen show 656-1            closed forms and via-point continuity
  python -m pspb_codegen report --out report   the paper's Tables VIII-XIII on Winter's stride
  python -m pspb_codegen simulate --table 656-1
  python -m pspb_codegen bench --quick

then, in Python:
  import pspb_codegen
  k = pspb_codegen.load("656-1")               # or load("767-s", "kernels/")
  coeffs = k.coefficients(knots, states, interior)
  pvaj = k.evaluate(coeffs, knots, t)          # columns P, V, A, J

The table format is documented in docs/tables.md, the kernel API in docs/kernels.md.
"""


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="python -m pspb_codegen",
        description=_DESCRIPTION,
        epilog=_EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"pspb_codegen {__version__}")
    commands = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)

    build = commands.add_parser(
        "build",
        help="compile tables into kernel modules",
        description="Validate tables, derive their closed forms and emit one numba kernel "
        "module per table. Without FILEs, compiles the built-in tables (the paper's "
        "Tables I-VI). All tables are checked and rendered in memory first: if any "
        "fails, nothing is written. A file whose contents would not change is left "
        "untouched, so numba's compiled cache of it stays valid.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="exit status: 0 ok; 1 with --check when files are stale or missing; "
        "2 for an invalid table or bad usage",
    )
    build.add_argument("files", nargs="*", metavar="TABLE.toml",
                       help="TOML files of constraint tables (see docs/tables.md)")
    build.add_argument("--out", metavar="DIR", type=Path,
                       help="output folder (default: the package's generated/ folder, "
                       "generated/c/ for --target c)")
    build.add_argument("--target", choices=("python", "c"), default="python",
                       help="python: numba kernel modules (default); c: a C99 header and "
                       "source per table, for firmware (docs/embedded.md)")
    build.add_argument("--check", action="store_true",
                       help="build in memory only; exit 1 and name each file of DIR that "
                       "is stale or missing")
    build.add_argument("-q", "--quiet", action="store_true", help="print errors only")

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

    report = commands.add_parser(
        "report", help="score the tables against a real hip trajectory",
        description="Plan every table on a real hip stride (two phases, stance then swing, "
        "via points at 20 %% and 80 %% of each), score it against the stride's smooth "
        "reference model (RMSE, the paper's ADE, MAE, max; accuracy in ±0.01 s windows at "
        "the via points; jumps at the knots; jerk) and write report.md, metrics.json and "
        "PNG figures.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="examples:\n"
        "  python -m pspb_codegen report                          Winter's stride, paper timing\n"
        "  python -m pspb_codegen report --reference csu --timing data\n"
        "  python -m pspb_codegen report --reference my.csv --column hip_deg --toe-off 0.62\n"
        "  python -m pspb_codegen report --reference pct.csv --cycle-duration 1.1\n\n"
        "A CSV needs a header, a time column in seconds (time_s or time) or a\n"
        "percent-of-cycle column (percent_cycle or percent, with --cycle-duration), and\n"
        "one angle column in degrees covering one stride, heel strike to heel strike.",
    )
    report.add_argument("--reference", default="winter", metavar="winter|csu|FILE",
                        help="the stride to score against (default: winter)")
    report.add_argument("--timing", choices=("paper", "data"), default="paper",
                        help="paper: 1.0 s cycle, toe-off at 0.6 s, reference time-scaled "
                        "(default); data: the stride's own duration and toe-off")
    report.add_argument("--tables", nargs="+", metavar="NAME",
                        help="tables to score (default: all built-in ones, the paper's six "
                        "and the four coupled)")
    report.add_argument("--out", type=Path, default=Path("report"), metavar="DIR",
                        help="output folder (default: report/)")
    report.add_argument("--toe-off", type=float, metavar="FRACTION",
                        help="toe-off as a fraction of the cycle (default: the data's own "
                        "when known, else 0.6)")
    report.add_argument("--column", metavar="NAME", help="angle column of a CSV reference")
    report.add_argument("--cycle-duration", type=float, metavar="SECONDS",
                        help="stride duration, for a CSV with a percent-of-cycle column")
    report.add_argument("--harmonics", type=int, default=8, metavar="H",
                        help="harmonics of the reference's Fourier model (default: 8)")

    simulate = commands.add_parser(
        "simulate", help="drive the hip model along a table's trajectory",
        description="Plan a table on a hip stride (as `report` does), then drive the hip "
        "model of docs/dynamics.md (trunk fixed, thigh a physical pendulum, the paper's "
        "Table VII) along it with a fixed-step RK4, and write simulation.json and "
        "simulation.png: desired and actual angle, joint torque, tracking error.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="modes:\n"
        "  computed-torque  feedforward through the believed model + PD feedback;\n"
        "                   --kp [1/s²], --kd [1/s] (default 400, 40: critically damped)\n"
        "  pd               pure PD; --kp [N·m/rad], --kd [N·m·s/rad] (default I·400, I·40)\n"
        "  motion           prescribed motion, torque by inverse dynamics (the paper's\n"
        "                   motion mode)\n\n"
        "examples:\n"
        "  python -m pspb_codegen simulate --table 656-1\n"
        "  python -m pspb_codegen simulate --table 545-1 --mode pd --initial-error 2\n"
        "  python -m pspb_codegen simulate --table 434-1 --mismatch 0.1 --damping 0.5",
    )
    bench = commands.add_parser(
        "bench", help="time the kernels against the peers (our Table XIV)",
        description="For each of the paper's six presets, time one gait cycle (coefficients "
        "+ 101 samples of P, V, A, J on the paper's knots) with the generated kernel and with "
        "the routes one would otherwise take: numpy.linalg.solve per segment, SymPy lambdify "
        "of the same closed forms, pure Python, and SciPy's BPoly.from_derivatives where it "
        "can express the table. Every route is checked against the kernel first; medians, "
        "min–max and ratios come from the same run, beside the paper's MATLAB times "
        "(Table XIV). The full suite, with batches, threads and a C reference, is "
        "`python -m pytest benchmarks --benchmark-enable` (docs/performance.md).",
    )
    bench.add_argument("--quick", action="store_true",
                       help="shorter runs, no process-start timing (a few seconds in all)")
    bench.add_argument("--json", type=Path, metavar="FILE", help="also write the results here")
    simulate.add_argument("--table", required=True, metavar="NAME", help="built-in table")
    simulate.add_argument("--reference", default="winter", metavar="winter|csu|FILE")
    simulate.add_argument("--timing", choices=("paper", "data"), default="paper")
    simulate.add_argument("--mode", choices=("computed-torque", "pd", "motion"),
                          default="computed-torque")
    simulate.add_argument("--dt", type=float, default=1e-4, metavar="SECONDS",
                          help="largest RK4 step (default 1e-4; each segment gets equal steps)")
    simulate.add_argument("--kp", type=float, help="proportional gain (units: see modes)")
    simulate.add_argument("--kd", type=float, help="derivative gain (units: see modes)")
    simulate.add_argument("--damping", type=float, default=0.0, metavar="N·m·s/rad",
                          help="viscous joint damping of the model (default 0)")
    simulate.add_argument("--mismatch", type=float, default=0.0, metavar="FRACTION",
                          help="the controller believes a thigh mass (1 + FRACTION) times "
                          "the true one (default 0)")
    simulate.add_argument("--initial-error", type=float, default=0.0, metavar="DEG",
                          help="initial angle error in degrees (default 0)")
    simulate.add_argument("--out", type=Path, default=Path("simulation"), metavar="DIR",
                          help="output folder (default: simulation/)")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; return the exit status."""
    args = _parser().parse_args(argv)
    try:
        if args.command == "build":
            return _build(args)
        if args.command == "list":
            return _list(_tables_from(args.files))
        if args.command == "report":
            return _report(args)
        if args.command == "simulate":
            return _simulate(args)
        if args.command == "bench":
            return _bench(args)
        return _show(args)
    except (TableError, ValueError) as exc:
        # TableError and GaitDataError are ValueErrors that name the file.
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_USAGE


def _tables_from(files: Sequence[str]) -> list[ConstraintTable]:
    if not files:
        return list(presets())
    found = [t for path in files for t in read_table_file(path)]
    check_unique(found)
    return found


def _build(args: argparse.Namespace) -> int:
    # Imported here: SymPy and Jinja2 are only needed to build.
    from .compiler import plan_build, stale_files, write_files
    from .runtime import default_directory

    tables = _tables_from(args.files)
    default = default_directory() / ("c" if args.target == "c" else "")
    out = args.out if args.out is not None else default
    if args.files and out.resolve() == default.resolve():
        builtin = {t.module_name: t for t in presets()}
        for t in tables:
            if t.module_name in builtin:
                preset = builtin[t.module_name].name
                raise TableError(
                    f"would overwrite the kernel of the built-in table {preset} in {out}; "
                    "rename the table or choose another folder with --out",
                    source=t.source, table=t.name)

    def progress(index: int, total: int, table: ConstraintTable, seconds: float) -> None:
        if not args.quiet:
            print(f"[{index}/{total}] {table.name}: derived and rendered in {seconds:.2f} s",
                  file=sys.stderr)

    files = plan_build(tables, progress, target=args.target)
    if args.check:
        problems = stale_files(files, out)
        for name, status in problems:
            print(f"{out / name}: {status}", file=sys.stderr)
        if problems:
            target = " --target c" if args.target == "c" else ""
            print(f"{len(problems)} file(s) out of date: run `python -m pspb_codegen build"
                  f"{target}`" + (f" {' '.join(args.files)} --out {out}" if args.files else ""),
                  file=sys.stderr)
            return EXIT_STALE
        if not args.quiet:
            print(f"{out}: {len(files)} file(s) up to date", file=sys.stderr)
        return EXIT_OK
    for name, status in write_files(files, out):
        if not args.quiet:
            print(f"{out / name}: {status}", file=sys.stderr)
    return EXIT_OK


def _report(args: argparse.Namespace) -> int:
    from .report import ReportSettings, analyse, write_report
    from .toml_tables import tables as builtin_names

    known = builtin_names()
    unknown = [name for name in args.tables or () if name not in known]
    if unknown:
        raise ValueError(f"unknown table(s) {', '.join(unknown)}; known: {', '.join(known)}")
    if args.toe_off is not None and not 0 < args.toe_off < 1:
        raise ValueError(f"--toe-off must be a fraction in (0, 1), got {args.toe_off}")
    if args.harmonics < 1:
        raise ValueError(f"--harmonics must be at least 1, got {args.harmonics}")
    settings = ReportSettings(reference=args.reference, timing=args.timing,
                              tables=tuple(args.tables or ()), toe_off=args.toe_off,
                              harmonics=args.harmonics, column=args.column,
                              cycle_duration=args.cycle_duration)
    result = analyse(settings, progress=lambda name: print(f"scoring {name}", file=sys.stderr))
    for path in write_report(result, args.out):
        print(f"{path}: written", file=sys.stderr)
    return EXIT_OK


def _bench(args: argparse.Namespace) -> int:
    from .bench import format_table, run, write_json

    result = run(quick=args.quick, progress=lambda name: print(f"timing {name}",
                                                                 file=sys.stderr))
    print(format_table(result))
    if args.json:
        write_json(result, args.json)
        print(f"{args.json}: written", file=sys.stderr)
    return EXIT_OK


def _simulate(args: argparse.Namespace) -> int:
    import json

    from .dynamics import Controller, HipModel, simulate
    from .figures import draw_simulation
    from .files import write_atomically
    from .report import ReportSettings, plan_trajectory, simulation_record
    from .toml_tables import tables as builtin_names

    if args.table not in builtin_names():
        raise ValueError(f"unknown table {args.table!r}; known: {', '.join(builtin_names())}")
    for name in ("kp", "kd", "damping"):
        value = getattr(args, name)
        if value is not None and value < 0:
            raise ValueError(f"--{name} must not be negative, got {value}")
    if not args.mismatch > -1:
        raise ValueError(f"--mismatch must be above -1, got {args.mismatch}")
    settings = ReportSettings(reference=args.reference, timing=args.timing,
                              tables=(args.table,))
    plan = plan_trajectory(settings, args.table)
    model = HipModel(damping=args.damping)
    controller = Controller(mode=args.mode, kp=args.kp, kd=args.kd,
                            believed=model.scaled(1.0 + args.mismatch))
    sim = simulate(plan["kernel"], plan["coeffs"], plan["knots"], model=model,
                   controller=controller, dt=args.dt, initial_error_deg=(args.initial_error, 0))
    result = simulation_record(sim, plan, args.table)
    args.out.mkdir(parents=True, exist_ok=True)
    write_atomically(args.out / "simulation.json",
                     (json.dumps(result, indent=2) + "\n").encode("utf-8"))
    figure = draw_simulation(sim, args.table, args.out / "simulation.png")
    for path in (args.out / "simulation.json", figure):
        print(f"{path}: written", file=sys.stderr)
    summary = result["summary"]
    print(f"{args.table} ({args.mode}): tracking RMSE {summary['tracking_rmse_deg']:.3g}°, "
          f"peak torque {summary['peak_torque_Nm']:.1f} N·m, RMS {summary['rms_torque_Nm']:.1f} "
          f"N·m, peak rate {summary['peak_torque_rate_Nm_per_s']:.0f} N·m/s, positive work "
          f"{summary['positive_work_J']:.2f} J")
    return EXIT_OK


def _show_phase(table: ConstraintTable, block) -> None:
    print("The segments of a phase are solved jointly (continuity couples them):")
    for coupling in table.couplings:
        print(f"  knot {coupling.knot}: {_names(coupling.orders)} continuous")
    print("Ti, hi = 1/Ti: duration of segment i; X_s_i, X_e_i: given values of segment i.")
    print("Common subexpressions first (sympy.cse):\n")
    replacements, reduced = block.subexpressions, [e for _, _, e in block.coefficients]
    for lhs, rhs in replacements:
        print(f"  {lhs} = {rhs}")
    position = 0
    for number, segment in enumerate(table.segments, 1):
        print(f"\nsegment {number}: {segment.layout()}")
        for j in range(segment.degree + 1):
            print(f"  a{j} = {reduced[position]}")
            position += 1
    print()


def _names(orders: Sequence[int]) -> str:
    return ",".join(order_name(r) for r in orders) or "-"


def _list(tables: Sequence[ConstraintTable]) -> int:
    for t in tables:
        print(f"{t.name}  ({t.source})")
        if t.description:
            print(f"    {t.description}")
        for number, segment in enumerate(t.segments, 1):
            print(f"    segment {number}: {segment.layout()}")
        for coupling in t.couplings:
            print(f"    knot {coupling.knot}: {_names(coupling.orders)} continuous "
                  "(solved jointly)")
        print(f"    states: {t.state_columns} column(s) per knot; "
              f"interior values per phase: {t.interior_per_phase}")
    return EXIT_OK


def _show(args: argparse.Namespace) -> int:
    from .cse import reduce_table
    from .derive import derive_coefficients

    candidates = _tables_from([args.file] if args.file else [])
    matches = [t for t in candidates if t.name == args.name]
    if not matches:
        known = ", ".join(t.name for t in candidates)
        print(f"error: no table {args.name!r}; known: {known}", file=sys.stderr)
        return EXIT_USAGE
    table = matches[0]
    derived = derive_coefficients(table)
    print(f"table {table.name}  ({table.source})")
    if table.description:
        print(f"  {table.description}")
    print("\nOn segment i, p(t) = sum_j a_j (t - t_i)**j with T = t_(i+1) - t_i and h = 1/T.")
    print("X_s, X_e: value of X (P, V, A, J, ...) at the segment's start and end knot;")
    print("X_iK: the K-th interior constraint of the segment.\n")
    for number, solution in enumerate(derived.segments, 1):
        print(f"segment {number}: {solution.segment.layout()}")
        for j, expr in enumerate(solution.coefficients):
            print(f"  a{j} = {expr}")
        print()
    if derived.phase is not None:
        _show_phase(table, reduce_table(derived).blocks[0])
    print("continuity at the knots of one phase (the last is the phase boundary when tiled):")
    for k in knot_continuity(table):
        where = "phase boundary" if k.knot == len(table.segments) else "via point"
        cls = f"C{k.continuity_class}" if k.continuity_class >= 0 else "not even C0"
        print(f"  knot {k.knot} ({where}, segment {k.left} -> {k.right}): {cls}")
        print(f"    pinned by both sides (continuous): {_names(k.both)}")
        if k.left_only or k.right_only:
            print(f"    mismatch: pinned only on the left: {_names(k.left_only)}; "
                  f"only on the right: {_names(k.right_only)} (these generally jump)")
        if k.free:
            print(f"    pinned by neither side: {_names(k.free)}")
    return EXIT_OK
