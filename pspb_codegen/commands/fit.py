"""``fit``: choose the via-point times and free derivatives that best follow a stride."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..common import EXIT_OK
from .options import (
    STRIDE_HELP,
    add_limit_options,
    add_stride_options,
    announce_fit_compile,
    knots_words,
    limit_values,
    stride_settings,
)

#: The files ``fit`` writes into ``--out``, checked before any work.
OUTPUTS = ("fit.json", "fit.png", "fit.md")

EPILOG = f"""\
examples:
  python -m pspb_codegen fit --table 656-1                 Winter's stride, paper timing
  python -m pspb_codegen fit --table 545-2 --reference csu --timing data --out fit_csu
  python -m pspb_codegen fit --table 434-1 --free knots --objective pvaj --min-segment 0.05
  python -m pspb_codegen fit --table 767-s --file my.toml --kernels kernels/
  python -m pspb_codegen fit --table 656-1 --max-velocity 195 --max-torque 70

what moves:
  The knots at the cycle's start, toe-off and end stay where the timing puts them; the
  others move, in order, every segment at least --min-segment of the cycle long. P at
  every knot (and every position-order interior constraint) is read off the reference at
  its moved time, so the trajectory passes through the stride there.
  --free derivatives|both: every derivative state the table reads, and every interior
  constraint of order >= 1, is solved by least squares for each candidate (not searched).
  --free knots: they are read off the reference at the moved knots.
  Continuity-coupled tables (434-c, ...) fit their knot times only.
  --periodic: the reference's Fourier model has no drift term and the free states at the
  cycle's end are the same unknowns as its start's, so P, V, A, J (every state the table
  pins) are equal there: the gait repeats without a step at heel strike. The search runs
  with the ends free, then the ends are tied and the moving knots polished (Nelder-Mead).

actuator limits (--max-*, any of them):
  The fit returns the best candidate whose trajectory respects every limit on the
  stride's own cycle (the free derivatives stay each candidate's least-squares ones).
  Velocity, acceleration and jerk are checked with the exact peaks of every
  candidate; torque, torque rate and power (the hip model of docs/dynamics.md, motion
  mode) on 256 samples per segment held 1e-4 inside the limit, and the answer with the
  refined peaks. If none does, one line names the closest peak, exit status 2; run
  `limits` for the shortest cycle the table can follow. Refused before the search: a
  velocity limit below the mean slope between two knots that do not move, and any limit
  that a value pinned at such a knot breaks (with --free knots the table's states there
  are the stride's: 656-1 then needs 70 N·m at toe-off whatever its other knots, so
  --max-torque 18 is refused at once). A torque limit
  below the static gravity torque is not refused when the derivatives are free: on the
  stride's own cycle the swing's inertia can offset gravity. See docs/limits.md.

objectives (on the report's 101 samples, against the report's reference model):
  position  the position RMSE
  pvaj      the sum over P, V, A, J of (RMSE / RMS of that derivative of the reference)^2

writes DIR/fit.json (inputs before and after, coefficients, errors, candidates scored,
seconds), DIR/fit.png (P, V, A, J: reference, paper knots, fitted) and DIR/fit.md, all
three or none (built beside DIR, moved in together; other files of DIR are kept). Then
`simulate --plan DIR/fit.json` and `limits --plan DIR/fit.json` use the fitted plan.
The first fit compiles its kernels (about 2-5 s, said on standard error; a later table's
first fit about 0.3 s: the least squares is shared by every table); numba caches them,
later fits load them in < 0.1 s.

{STRIDE_HELP}"""


def register(commands: argparse._SubParsersAction) -> None:
    """Add the ``fit`` parser."""
    fit = commands.add_parser(
        "fit", help="fit a table's via-point times and derivatives to a stride",
        description="Design a trajectory from the data: move the via-point knots and solve "
        "the free derivative states so that a table follows a hip stride as closely as it "
        "can. A global search (SciPy's differential evolution, seeded, each generation "
        "scored in one call of the table's batch fit kernel) over the knot times, then a "
        "Nelder-Mead polish; the derivatives by linear least squares inside it.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog=EPILOG,
    )
    fit.add_argument("--table", required=True, metavar="NAME",
                     help="table to fit: built-in (see `list`), or one of --file")
    fit.add_argument("--file", type=Path, metavar="TABLE.toml",
                     help="look the table up in this file (built with `build TABLE.toml "
                     "--out DIR`)")
    fit.add_argument("--kernels", type=Path, metavar="DIR",
                     help="the folder --file's tables were built into")
    fit.add_argument("--free", choices=("knots", "derivatives", "both"), default="both",
                     help="what is fitted (default: both)")
    fit.add_argument("--objective", choices=("position", "pvaj"), default="position",
                     help="what is minimised (default: position)")
    fit.add_argument("--min-segment", type=float, default=0.02, metavar="FRACTION",
                     help="shortest segment, as a fraction of the cycle (default: 0.02)")
    fit.add_argument("--seed", type=int, default=0, metavar="N",
                     help="seed of the global search (default: 0)")
    fit.add_argument("--periodic", action="store_true",
                     help="a gait that repeats: the reference without drift, every state at "
                     "the cycle's end equal to its start's (no step at heel strike when the "
                     "cycle is walked again)")
    fit.add_argument("--out", type=Path, default=Path("fit"), metavar="DIR",
                     help="output folder (default: fit/)")
    add_limit_options(fit, "actuator limits on the planned cycle (optional; magnitudes, "
                      "positive)")
    add_stride_options(fit)
    fit.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    """Check everything, fit, write fit.json/.png/.md; return the exit status."""
    from ..common import check_output_set
    from ..design import FitSettings, fit_plan, prepare
    from ..report import plan_errors, write_fit

    given = {q: v for q, v in limit_values(args).items() if v is not None}
    limits = None
    if given:
        from ..design import Limits

        limits = Limits(**given)
    settings = FitSettings(table=args.table, file=args.file, kernels=args.kernels,
                           free=args.free, objective=args.objective,
                           min_segment=args.min_segment, seed=args.seed, limits=limits,
                           periodic=args.periodic, **stride_settings(args))
    check_output_set(args.out, OUTPUTS)
    problem = prepare(settings)  # every refusal before the search, each made once
    plan = problem.plan
    if plan.table.coupled and settings.free != "knots":
        print(f"note: {plan.name} is continuity-coupled: fitting its knot times only",
              file=sys.stderr)
    announce_fit_compile(plan.name, plan.kernel)
    result = fit_plan(problem, free=settings.free, objective=settings.objective,
                      min_segment=settings.min_segment, seed=settings.seed, limits=limits,
                      periodic=settings.periodic,
                      progress=lambda message: print(f"{plan.name}: {message}", file=sys.stderr))
    for path in write_fit(result, args.out):
        print(f"{path}: written", file=sys.stderr)
    before = plan_errors(result.initial)["position"]["rmse"]
    after = plan_errors(result.fitted)["position"]["rmse"]
    print(f"{plan.name}: position RMSE {before:.4g}° at {knots_words(settings.timing)}, "
          f"{after:.4g}° fitted "
          f"(knots {', '.join(f'{k:.4f}' for k in result.fitted.knots)} s); "
          f"{result.evaluations} candidates in {result.seconds:.2f} s")
    if result.limit_check is not None:
        from ..design import LIMIT_UNITS, limit_option

        peaks = result.limit_check.peaks
        print("limits met on the planned cycle: " + "; ".join(
            f"{limit_option(q)} {value:g}: peak {peaks.of(q):.6g} {LIMIT_UNITS[q]}"
            for q, value in result.limits.given().items()))
    return EXIT_OK
