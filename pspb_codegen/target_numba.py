"""The numba target: one kernel module per table, and the output folder's ``__init__.py``.

Expressions are printed by SymPy's Python code printer; every piece of user
text (descriptions, sources) enters the generated code only through the
``pyrepr`` filter, i.e. as a ``repr`` literal, which is valid and inert.
"""

from __future__ import annotations

from functools import partial

from sympy.printing.pycode import PythonCodePrinter

from .render import Target

NUMBA = Target(
    name="python",
    printer=partial(PythonCodePrinter, {"fully_qualified_modules": False, "standard": "python3"}),
    files=(("{table.module_name}.py", "numba_module.py.j2"),),
    header="header.py.j2",
    package_files=(("__init__.py", "package_init.py.j2"),),
    filters=(("pyrepr", repr),),
)
