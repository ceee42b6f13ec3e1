"""pspb_codegen: a symbolic-codegen compiler for PSPB trajectories.

Pipeline, one module per stage, data flowing one way:

1. :mod:`pspb_codegen.spec` / :mod:`pspb_codegen.toml_tables` -- constraint tables
   (frozen, validated; presets and TOML);
2. :mod:`pspb_codegen.derive` -- SymPy derives each segment's closed form (IR);
3. :mod:`pspb_codegen.cse` -- common subexpressions, once per table;
4. :mod:`pspb_codegen.render` -- a target object (numba, C99) prints them and
   Jinja2 templates lay out its files; :mod:`pspb_codegen.compiler` drives
   stages 2-4 and writes the files;
5. :mod:`pspb_codegen.runtime` -- :func:`load` imports a generated module.

Consumers plan a table on a hip stride (:mod:`pspb_codegen.planning`), score it
(``report``), simulate it, or fit its via points and derivatives to the stride
(:func:`fit`, :mod:`pspb_codegen.fitting`).

Importing this package is cheap: SymPy and numba are imported only by the
stages that need them.
"""

__version__ = "0.1.0"

from .errors import PathError, SettingError, UserError
from .interop import to_ppoly
from .runtime import KernelNotBuiltError, load
from .spec import Constraint, ConstraintTable, Segment, TableError
from .toml_tables import parse_tables, read_table_file, table, tables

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
    "load",
    "parse_tables",
    "read_table_file",
    "table",
    "tables",
    "to_ppoly",
]


def __getattr__(name: str):
    # ``fit`` needs NumPy, SciPy and the planning stack: import it on first use
    # so that ``import pspb_codegen`` (and a cached ``build --check``) stays cheap.
    if name == "fit":
        from .fitting import fit

        return fit
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
