"""Stage 3 of the pipeline: emission of kernel modules from the IR.

Python decides *what* to emit (common subexpressions, printed expressions,
input bindings); the Jinja2 templates in ``templates/`` decide *how it is
laid out*.  Output is a pure function of the table and the generator version:
no timestamps, no dependence on hash seeds, so it is byte-identical between
runs and machines.
"""

from __future__ import annotations

import hashlib
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from functools import cache
from importlib import resources
from pathlib import Path

import jinja2
import sympy as sp
from sympy.printing.pycode import PythonCodePrinter

from . import __version__
from .derive import (
    LOCAL_TIME,
    DerivedTable,
    SegmentSolution,
    coefficient_symbols,
    derive_coefficients,
    derive_evaluator,
)
from .files import write_atomically
from .spec import ConstraintTable, order_name

TEMPLATE_PACKAGE = "pspb_codegen.templates"
PACKAGE_INIT = "__init__.py"


@cache
def template_environment() -> jinja2.Environment:
    """The Jinja2 environment of the templates shipped with the package.

    The templates live in the repository's ``templates/`` folder, which the
    build maps onto the package ``pspb_codegen.templates``; an installed
    package therefore finds them through :mod:`importlib.resources`.
    """
    folder = resources.files(TEMPLATE_PACKAGE)
    env = jinja2.Environment(
        loader=jinja2.FunctionLoader(lambda name: folder.joinpath(name).read_text("utf-8")),
        undefined=jinja2.StrictUndefined,
        trim_blocks=True,
        lstrip_blocks=True,
        keep_trailing_newline=True,
        autoescape=False,
    )
    # repr() of a str, int or tuple is a valid and inert Python literal: user
    # text (descriptions, sources) reaches generated code only through it.
    env.filters["pyrepr"] = repr
    return env


def _printer() -> PythonCodePrinter:
    return PythonCodePrinter({"fully_qualified_modules": False, "standard": "python3"})


@dataclass(frozen=True)
class SegmentCode:
    """Printed code of one segment, ready for the template."""

    number: int
    offset: int
    layout: str
    inputs: tuple[tuple[str, str, int], ...]
    subexpressions: tuple[tuple[str, str], ...]
    coefficients: tuple[str, ...]
    padding: tuple[int, ...]


def segment_code(solution: SegmentSolution, offset: int, interior_offset: int,
                 max_degree: int, printer=None) -> SegmentCode:
    """Run CSE on a segment's closed form and print it (Python by default)."""
    printer = printer or _printer()
    replacements, reduced = sp.cse(
        list(solution.coefficients), symbols=sp.numbered_symbols("x"), order="canonical"
    )
    inputs = []
    interior_index = interior_offset
    for constraint, symbol in zip(solution.segment.constraints, solution.values, strict=True):
        if constraint.kind == "interior":
            inputs.append((symbol.name, "interior", interior_index))
            interior_index += 1
        else:
            inputs.append((symbol.name, constraint.kind, constraint.order))
    segment = solution.segment
    return SegmentCode(
        number=offset + 1,
        offset=offset,
        layout=segment.layout(),
        inputs=tuple(inputs),
        subexpressions=tuple((str(lhs), printer.doprint(rhs)) for lhs, rhs in replacements),
        coefficients=tuple(printer.doprint(e) for e in reduced),
        padding=tuple(range(segment.degree + 1, max_degree + 1)),
    )


@dataclass(frozen=True)
class PhaseCode:
    """Printed code of a continuity-coupled phase, solved jointly."""

    durations: tuple[tuple[int, bool], ...]  # (segment offset, whether T_i itself is used)
    inputs: tuple[tuple[str, str, int, int], ...]  # (name, kind, index, segment offset)
    subexpressions: tuple[tuple[str, str], ...]
    coefficients: tuple[tuple[int, int, str], ...]  # (segment offset, j, expression)
    padding: tuple[tuple[int, int], ...]


def phase_code(derived: DerivedTable, printer=None) -> PhaseCode:
    """Run CSE over every coefficient of a coupled phase at once and print it."""
    printer = printer or _printer()
    phase, table = derived.phase, derived.table
    flat = [(i, j, e) for i, coeffs in enumerate(phase.coefficients) for j, e in enumerate(coeffs)]
    replacements, reduced = sp.cse([e for _, _, e in flat], symbols=sp.numbered_symbols("x"),
                                   order="canonical")
    used = set().union(*(e.free_symbols for e in reduced),
                       *(e.free_symbols for _, e in replacements))
    inputs = []
    for i, (segment, symbols) in enumerate(zip(table.segments, phase.values, strict=True)):
        interior_index = sum(len(s.interior) for s in table.segments[:i])
        for constraint, symbol in zip(segment.constraints, symbols, strict=True):
            if constraint.kind == "interior":
                inputs.append((symbol.name, "interior", interior_index, i))
                interior_index += 1
            else:
                inputs.append((symbol.name, constraint.kind, constraint.order, i))
    return PhaseCode(
        durations=tuple((i, phase.durations[i] in used) for i in range(len(table.segments))),
        inputs=tuple(inputs),
        subexpressions=tuple((str(lhs), printer.doprint(rhs)) for lhs, rhs in replacements),
        coefficients=tuple((i, j, printer.doprint(e))
                           for (i, j, _), e in zip(flat, reduced, strict=True)),
        padding=tuple((i, j) for i, s in enumerate(table.segments)
                      for j in range(s.degree + 1, table.max_degree + 1)),
    )


def segments_code(derived: DerivedTable, printer=None) -> list[SegmentCode]:
    """Printed code of every segment of a table."""
    segments = []
    interior_offset = 0
    for offset, solution in enumerate(derived.segments):
        segments.append(segment_code(solution, offset, interior_offset,
                                     derived.table.max_degree, printer))
        interior_offset += len(solution.segment.interior)
    return segments


def module_body(derived: DerivedTable) -> str:
    """Render a table's kernel module, without its header."""
    table = derived.table
    printer = _printer()
    segments = segments_code(derived, printer)
    phase = phase_code(derived, printer) if derived.phase is not None else None
    evaluator = derive_evaluator(table.max_degree)
    return template_environment().get_template("numba_module.py.j2").render(
        table=table,
        source=table.source,
        version=__version__,
        segments=segments,
        phase=phase,
        layouts=[s.layout() for s in table.segments],
        couplings=[(c.knot, ",".join(order_name(r) for r in c.orders)) for c in table.couplings],
        labels=[tuple(c.label() for c in s.constraints) for s in table.segments],
        degrees=tuple(s.degree for s in table.segments),
        max_degree=table.max_degree,
        state_columns=table.state_columns,
        n_interior=table.interior_per_phase,
        coefficient_names=[c.name for c in coefficient_symbols(table.max_degree)],
        local_time=LOCAL_TIME.name,
        evaluator=[printer.doprint(e) if e != 0 else "0.0" for e in evaluator],
    )


def emit_module(table: ConstraintTable, derived: DerivedTable | None = None) -> str:
    """Full text of a table's kernel module: header, then body.

    The header names the generator version, the table's source and the
    SHA-256 of the body, so an edited file can be told from a generated one.
    """
    derived = derived or derive_coefficients(table)
    body = module_body(derived)
    header = template_environment().get_template("header.py.j2").render(
        version=__version__,
        table_name=table.name,
        source=table.source,
        content_hash=hashlib.sha256(body.encode("utf-8")).hexdigest(),
    )
    return header + body


def package_init() -> str:
    """Text of the ``__init__.py`` that makes an output folder a package."""
    return template_environment().get_template("package_init.py.j2").render(version=__version__)


TARGETS = ("python", "c")


def plan_build(tables: Iterable[ConstraintTable], progress=None,
               target: str = "python") -> dict[str, str]:
    """Render every file of a build in memory: ``{file name: text}``.

    ``target`` is ``"python"`` (numba kernel modules and the package's
    ``__init__.py``) or ``"c"`` (a C99 header and source per table).
    ``progress(index, total, table, seconds)`` is called after each table.
    Nothing is written; a failure here leaves the output folder untouched.
    """
    import time

    if target not in TARGETS:
        raise ValueError(f"unknown target {target!r}; known: {', '.join(TARGETS)}")
    tables = list(tables)
    files = {PACKAGE_INIT: package_init()} if target == "python" else {}
    for index, table in enumerate(tables, 1):
        started = time.perf_counter()
        if target == "python":
            files[f"{table.module_name}.py"] = emit_module(table)
        else:
            from .emit_c import emit_c

            files.update(emit_c(table))
        if progress is not None:
            progress(index, len(tables), table, time.perf_counter() - started)
    return files


def stale_files(files: Mapping[str, str], directory: Path) -> list[tuple[str, str]]:
    """``(name, "missing" | "stale")`` for each planned file that differs on disk."""
    problems = []
    for name, text in sorted(files.items()):
        path = directory / name
        if not path.is_file():
            problems.append((name, "missing"))
        elif path.read_bytes() != text.encode("utf-8"):
            problems.append((name, "stale"))
    return problems


def write_files(files: Mapping[str, str], directory: Path) -> list[tuple[str, str]]:
    """Write each file atomically, and only if its bytes change.

    An unchanged file keeps its mtime, which keeps numba's on-disk cache of
    its kernels valid.  Returns ``(name, "written" | "unchanged")``.
    """
    directory.mkdir(parents=True, exist_ok=True)
    results = []
    for name, text in sorted(files.items()):
        data = text.encode("utf-8")
        path = directory / name
        if path.is_file() and path.read_bytes() == data:
            results.append((name, "unchanged"))
            continue
        write_atomically(path, data)
        results.append((name, "written"))
    return results
