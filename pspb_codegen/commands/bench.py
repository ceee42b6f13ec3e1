"""``bench``: time the kernels against the peers (the paper's Table XIV)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..common import EXIT_OK


def register(commands: argparse._SubParsersAction) -> None:
    """Add the ``bench`` parser."""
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
    bench.add_argument("--json", type=Path, metavar="FILE",
                       help="also write the results here, atomically (- for standard output, "
                       "the table then on standard error; a folder, a FIFO or a dangling "
                       "symlink is refused before any timing)")
    bench.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    """Time the six presets and print the table (and write --json)."""
    from ..bench import format_table
    from ..bench import run as time_presets
    from ..common import STDOUT, check_output_file, write_json

    if args.json:
        check_output_file(args.json)
    result = time_presets(quick=args.quick,
                          progress=lambda name: print(f"timing {name}", file=sys.stderr))
    to_stdout = args.json is not None and str(args.json) == STDOUT
    # With --json -, standard output carries the JSON alone.
    print(format_table(result), file=sys.stderr if to_stdout else sys.stdout)
    if args.json:
        write_json(args.json, result, make_parents=True)
        print(f"{'standard output' if to_stdout else args.json}: written", file=sys.stderr)
    return EXIT_OK
