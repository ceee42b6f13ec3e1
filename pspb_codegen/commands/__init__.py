"""The subcommands of ``python -m pspb_codegen``, one module each.

Every module has ``register(subparsers)``, which adds the command's parser
and names its handler with ``set_defaults(handler=...)``; a handler takes the
parsed arguments and returns the exit status.  Handlers import what they need
(SymPy, numba, Matplotlib) when they run, so ``--help`` stays instant.  A new
command is a new module here plus one entry in :data:`COMMANDS`.
"""

from __future__ import annotations

from . import bench, build, fit, limits, report, simulate, tables

#: Registration order is the order ``--help`` lists the commands in.
COMMANDS = (build, tables, report, fit, limits, simulate, bench)
