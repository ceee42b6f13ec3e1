"""Stage 3, second target: the same tables emitted as portable C99.

The derivation (IR) and the common-subexpression step are shared with the
numba target; only the printer and the templates differ.  The C printer
writes integer powers as products, so the emitted code needs nothing from
libm, allocates nothing and keeps no state.
"""

from __future__ import annotations

import hashlib

import sympy as sp
from sympy.printing.c import C99CodePrinter
from sympy.printing.precedence import PRECEDENCE

from . import __version__
from .derive import coefficient_symbols, derive_coefficients, derive_evaluator
from .emit import phase_code, segments_code, template_environment
from .spec import ConstraintTable, order_name


class PortableC99Printer(C99CodePrinter):
    """C99 printer that writes ``x**n`` (n a nonzero integer) as products, not ``pow``."""

    def _print_Pow(self, expr: sp.Pow) -> str:  # noqa: N802 - SymPy's printer protocol
        base, exponent = expr.as_base_exp()
        if exponent.is_Integer and exponent != 0:
            factor = self.parenthesize(base, PRECEDENCE["Mul"])
            product = "(" + "*".join([factor] * abs(int(exponent))) + ")"
            return product if exponent > 0 else f"(1.0/{product})"
        raise ValueError(f"no libm-free C for {expr}")  # the derivation never produces it


def emit_c(table: ConstraintTable) -> dict[str, str]:
    """``{"pspb_ID.h": ..., "pspb_ID.c": ...}`` for one table."""
    derived = derive_coefficients(table)
    printer = PortableC99Printer()
    evaluator = derive_evaluator(table.max_degree)
    ident = table.identifier  # 656-1 -> 656_1
    context = {
        "table": table,
        "ident": ident,
        "guard": f"PSPB_{ident.upper()}_H",
        "segments": segments_code(derived, printer),
        "phase": phase_code(derived, printer) if derived.phase is not None else None,
        "layouts": [s.layout() for s in table.segments],
        "couplings": [(c.knot, ",".join(order_name(r) for r in c.orders))
                      for c in table.couplings],
        "max_degree": table.max_degree,
        "state_columns": table.state_columns,
        "n_interior": table.interior_per_phase,
        "coefficient_names": [c.name for c in coefficient_symbols(table.max_degree)],
        "evaluator": [printer.doprint(e) if e != 0 else "0.0" for e in evaluator],
        "description": _c_comment_text(table.description),
    }
    env = template_environment()
    files = {}
    for suffix, template in (("h", "c_header.h.j2"), ("c", "c_source.c.j2")):
        body = env.get_template(template).render(**context)
        digest = hashlib.sha256(body.encode("utf-8")).hexdigest()
        header = env.get_template("c_banner.j2").render(
            version=__version__, table_name=table.name, source=_c_comment_text(table.source),
            content_hash=digest)
        files[f"pspb_{ident}.{suffix}"] = header + body
    return files


def _c_comment_text(text: str) -> str:
    """User text made inert inside a C block comment: one line, no ``*/``, ASCII only."""
    escaped = text.encode("ascii", "backslashreplace").decode("ascii")
    return " ".join(escaped.replace("*/", "* /").replace("/*", "/ *").split())
