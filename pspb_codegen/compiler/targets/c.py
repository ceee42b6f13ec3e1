"""The C99 target: a header and a source per table, for firmware.

The IR and its common subexpressions are the numba target's; only the
printer and the templates differ.  The printer writes integer powers as
products, so the emitted code needs nothing from libm, allocates nothing and
keeps no state.  User text reaches the C files only inside block comments,
through the ``c_comment`` filter.
"""

from __future__ import annotations

import re

import sympy as sp
from sympy.printing.c import C99CodePrinter
from sympy.printing.precedence import PRECEDENCE

from ..render import Target


class PortableC99Printer(C99CodePrinter):
    """C99 printer that writes ``x**n`` (n a nonzero integer) as products, not ``pow``."""

    def _print_Pow(self, expr: sp.Pow) -> str:  # noqa: N802 - SymPy's printer protocol
        base, exponent = expr.as_base_exp()
        if exponent.is_Integer and exponent != 0:
            factor = self.parenthesize(base, PRECEDENCE["Mul"])
            product = "(" + "*".join([factor] * abs(int(exponent))) + ")"
            return product if exponent > 0 else f"(1.0/{product})"
        raise ValueError(f"no libm-free C for {expr}")  # the derivation never produces it


#: A ``?`` that could start a trigraph (``??=``, ``??/``, ...).
_TRIGRAPH_START = re.compile(r"\?(?=\?)")


def c_comment_text(text: str) -> str:
    """User text made inert inside a C block comment: one line, no ``*/``, ASCII only.

    And no trigraph: C99 reads ``??/`` as a backslash, which at the end of a
    comment line splices it with the next (``-Wall -Werror`` refuses the
    file), so a ``?`` followed by another gets a space after it.
    """
    escaped = text.encode("ascii", "backslashreplace").decode("ascii")
    one_line = " ".join(escaped.replace("*/", "* /").replace("/*", "/ *").split())
    return _TRIGRAPH_START.sub("? ", one_line)


C99 = Target(
    name="c",
    printer=PortableC99Printer,
    files=(("pspb_{table.identifier}.h", "c_header.h.j2"),
           ("pspb_{table.identifier}.c", "c_source.c.j2")),
    header="c_banner.j2",
    folder="c",
    leg_files=(("leg_model.h", "c_leg.h.j2"), ("leg_model.c", "c_leg.c.j2")),
    filters=(("c_comment", c_comment_text),),
)
