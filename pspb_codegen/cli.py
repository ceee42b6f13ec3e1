"""Command line: ``python -m pspb_codegen COMMAND``.

Each subcommand lives in :mod:`pspb_codegen.commands`, whose modules add
their parser and name their handler (``set_defaults(handler=...)``);
:func:`main` parses and calls it.  A user error (:class:`UserError`: a bad
table, stride, setting or path) is printed as one line, e.g.
``FILE: table NAME: segment N: problem``, with exit status 2 and no
traceback; nothing is written when it happens, since every command checks its
inputs before any work.  Ctrl-C (SIGINT) prints one line, what was written
before it if anything (every command's files move into place together, so
usually nothing), with exit status 130 and no traceback; a forked worker
interrupted with its parent leaves quietly.  Every other exception is a bug
and propagates with its traceback.
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
import threading
from collections.abc import Callable, Sequence

from .commands import COMMANDS
from .commands.build import program
from .common import EXIT_USAGE, UserError, __version__, forget_written, written_files

#: Exit status after Ctrl-C, as a shell reports a process killed by SIGINT (128 + 2).
EXIT_INTERRUPTED = 130

_DESCRIPTION = """\
Compile PSPB constraint tables (polynomial segments with polynomial blends)
into numba kernels (or C99): each table is validated, SymPy derives the
closed-form coefficients of every segment, and Jinja2 templates emit one
module per table with njit(cache=True) evaluators.  Then score the tables
against a real hip stride (report), drive a hip model with them (simulate),
find the shortest cycle an actuator's limits allow (limits) and time them
against the alternatives (bench).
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
  python -m pspb_codegen fit --table 656-1       via-point times and derivatives fitted to a stride
  python -m pspb_codegen simulate --table 656-1
  python -m pspb_codegen limits --table 656-1 --max-torque 40
  python -m pspb_codegen bench --quick

then, in Python:
  import pspb_codegen
  k = pspb_codegen.load("656-1")               # or load("767-s", "kernels/")
  coeffs = k.coefficients(knots, states, interior)
  pvaj = k.evaluate(coeffs, knots, t)          # columns P, V, A, J

The table format is documented in docs/tables.md, the kernel API in docs/kernels.md.
"""


def parser() -> argparse.ArgumentParser:
    """The argument parser of ``python -m pspb_codegen``, every subcommand registered."""
    top = argparse.ArgumentParser(
        prog=program(),
        description=_DESCRIPTION,
        epilog=_EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    top.add_argument("--version", action="version", version=f"pspb_codegen {__version__}")
    commands = top.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for command in COMMANDS:
        command.register(commands)
    return top


def command_parsers(top: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    """The parser of each subcommand of :func:`parser`'s result, by name."""
    commands = next(a for a in top._actions if isinstance(a, argparse._SubParsersAction))
    return dict(commands.choices)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; return the exit status.

    A :class:`~pspb_codegen.common.errors.UserError` (bad table, stride, setting or
    path) is printed as one line with exit status 2; Ctrl-C as one line
    (:func:`interrupted_line`) with exit status 130; any other exception is a
    bug and keeps its traceback.
    """
    top = parser()
    args, unknown = top.parse_known_args(argv)
    if unknown:
        # Refused by the command's own parser, so that the usage shown is the
        # command's options, not the list of commands.
        command_parsers(top)[args.command].error(
            "unrecognized arguments: " + " ".join(unknown))
    forget_written()
    restore = _quiet_workers()
    try:
        return args.handler(args)
    except UserError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print(interrupted_line(), file=sys.stderr)
        return EXIT_INTERRUPTED
    finally:
        restore()


def interrupted_line() -> str:
    """What Ctrl-C prints: nothing written, or the files complete before it."""
    kept = written_files()
    if not kept:
        return "interrupted; nothing written"
    shown = ", ".join(kept[:3]) + (f" and {len(kept) - 3} more" if len(kept) > 3 else "")
    return f"interrupted; kept {len(kept)} file(s) written before it: {shown}"


def _quiet_workers() -> Callable[[], None]:
    """Make SIGINT end forked workers silently (their parent reports it); the undo.

    Ctrl-C reaches every process of the terminal's group: the command's
    process raises ``KeyboardInterrupt`` as usual, while a worker forked by
    ``common.run_forked`` (which inherits the handler) exits at once with
    status 130 instead of printing its own traceback.
    """
    if threading.current_thread() is not threading.main_thread() or \
            signal.getsignal(signal.SIGINT) is not signal.default_int_handler:
        return lambda: None
    parent = os.getpid()

    def on_interrupt(number, frame):
        if os.getpid() != parent:
            os._exit(EXIT_INTERRUPTED)
        signal.default_int_handler(number, frame)

    signal.signal(signal.SIGINT, on_interrupt)
    return lambda: signal.signal(signal.SIGINT, signal.default_int_handler)
