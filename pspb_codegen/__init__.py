"""pspb_codegen: a symbolic-codegen compiler for PSPB trajectories.

The folders are the architecture (docs/architecture.md); data flows one way,
from the bottom of this list to its top, and ``lint-imports`` holds every
import to it (the contracts in ``pyproject.toml``):

=================  ==================================================================
``commands/``      the command line, one module per subcommand (:mod:`.cli` parses)
``report/``        typed results -> report.md, JSON records, PNG figures
``bench/``         the kernels timed against the routes users would otherwise take
``design/``        a table planned on a stride, fitted to it, within actuator limits
``dynamics/``      the hip model (Table VII), its inverse dynamics, RK4 simulation
``gait/``          strides, their reference model, metrics, the paper's numbers
``recordings/``    lab recordings (C3D, OpenSim, marker CSV) -> filtered angles, strides
``compiler/``      stages 2-5: derivation (SymPy), CSE, rendering per target, writing
``kernels/``       the runtime: :func:`load` a generated module; NumPy evaluation,
                   exact peaks, SciPy ``PPoly``
``spec/``          stage 1: constraint tables (TOML, presets), validated exactly
``common/``        user errors, atomic files, forked work, the version
=================  ==================================================================

This module only re-exports the public API.  Importing it is cheap: SymPy,
NumPy and numba are imported by the stages that need them, on first use.
"""

from .common import PathError, SettingError, TableError, UserError, __version__
from .kernels import KernelNotBuiltError, load, to_ppoly
from .spec import Constraint, ConstraintTable, Segment, parse_tables, read_table_file, table, tables

__all__ = [
    "Constraint",
    "ConstraintTable",
    "KernelNotBuiltError",
    "PathError",
    "Segment",
    "SettingError",
    "TableError",
    "UserError",
    "__version__",
    "fit",
    "limits",
    "load",
    "parse_tables",
    "read_recording",
    "read_table_file",
    "table",
    "tables",
    "to_ppoly",
]


def __getattr__(name: str):
    # ``fit`` needs NumPy, SciPy and the planning stack: import it on first use
    # so that ``import pspb_codegen`` (and a cached ``build --check``) stays cheap.
    if name == "fit":
        from .design import fit

        return fit
    if name == "limits":  # the same record as `limits --json`, through the command's path
        from .commands.limits import limits

        return limits
    if name == "read_recording":  # NumPy, SciPy and ezc3d, on first use too
        from .recordings import read_recording

        return read_recording
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
