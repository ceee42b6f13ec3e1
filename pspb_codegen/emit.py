"""Former home of the emission stage, kept only for :func:`emit_module`'s callers.

Emission is now :mod:`pspb_codegen.render` driven by
:mod:`pspb_codegen.compiler`; call :func:`pspb_codegen.compiler.compile_table`
instead.  This module goes once nothing imports it (``bench.build_time``).
"""

from __future__ import annotations

from .compiler import compile_table
from .spec import ConstraintTable
from .target_numba import NUMBA


def emit_module(table: ConstraintTable) -> str:
    """Full text of a table's numba kernel module (derived, reduced and rendered)."""
    return compile_table(table, (NUMBA,))[NUMBA.name][f"{table.module_name}.py"]
