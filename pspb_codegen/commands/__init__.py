"""The subcommands of ``python -m pspb_codegen``, one module each.

Role
    The top of the import graph: parse a command's options, check every input
    before any work, call the layers below, say what was written.
In
    Parsed arguments (:mod:`pspb_codegen.cli` builds the parser from
    :data:`COMMANDS`).
Out
    An exit status (0, 1 for ``build --check`` with stale files, 2 for a
    :class:`~pspb_codegen.UserError`, printed as one line) and the command's files.
Where new things go
    A new command is a new module here plus one entry in :data:`COMMANDS`.
    Every module has ``register(subparsers)``, which adds the command's parser
    and names its handler with ``set_defaults(handler=...)``; a handler takes
    the parsed arguments and returns the exit status.  Handlers import what
    they need (SymPy, numba, Matplotlib) when they run, so ``--help`` stays
    instant.  Logic that is more than wiring belongs to the layer it serves.
"""

from __future__ import annotations

from . import bench, build, dynamics, fit, gait, limits, report, simulate, tables

#: Registration order is the order ``--help`` lists the commands in.
COMMANDS = (build, tables, report, fit, gait, dynamics, limits, simulate, bench)
