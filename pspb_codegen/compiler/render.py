"""Stage 4 of the pipeline: a reduced table printed and laid out for one target.

Python decides *what* to emit (printed expressions, which durations a block
reads); the Jinja2 templates in ``templates/`` decide *how it is laid out*.
A target is data (:class:`Target`): this module knows no target by name, and
the targets (:mod:`pspb_codegen.compiler.targets.numba`, :mod:`pspb_codegen.compiler.targets.c`)
know nothing of each other.  Output is a pure function of the table, the
generator version and SymPy's version: no timestamps, no dependence on hash
seeds, so it is byte-identical between runs and machines.
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable
from dataclasses import dataclass
from functools import cache
from importlib import resources
from typing import Any

import jinja2
import sympy as sp
from sympy.printing.codeprinter import CodePrinter

from ..common import __version__
from ..spec import order_name
from .cse import Block, Duration, ReducedTable
from .derive import LOCAL_TIME, InputBinding, coefficient_symbols
from .leg_model import BASE_FIELDS, JOINTS, LOAD_FIELDS, PARAMETERS, LegBlock, ReducedLeg
from .progress import QUIET, Stages

TEMPLATE_PACKAGE = "pspb_codegen.templates"
#: How the leg model's banners name it, and the module it is derived in.
LEG_MODEL_NAME = "leg model (thigh, shank, foot)"
LEG_MODEL_SOURCE = "pspb_codegen/compiler/leg_model.py"
#: The SymPy whose CSE and printers produced the code; generated headers record it.
SYMPY_VERSION = sp.__version__


@dataclass(frozen=True)
class Target:
    """One backend, declared as data.

    Attributes
    ----------
    name : str
        The value of ``build --target``.
    printer : callable
        Makes the SymPy code printer of the target's expressions.
    files : tuple of (str, str)
        Per table, ``(file name, template)``; the name is a :meth:`str.format`
        pattern of ``table`` (``"{table.module_name}.py"``).
    header : str
        Template of the banner above each file: it gets ``version``,
        ``sympy_version``, ``table_name``, ``source`` and ``content_hash``
        (the SHA-256 of the body below it).
    folder : str
        Default output folder, relative to the package's ``generated/``.
    package_files : tuple of (str, str)
        ``(file name, template)`` written once per output folder.
    filters : tuple of (str, callable)
        Jinja2 filters of the target's templates (making user text inert,
        counting a block's operations).
    context : tuple of (str, object)
        Template variables of this target only, added to every table's
        context (the numba target's table of public kernels).
    leg_files : tuple of (str, str)
        ``(file name, template)`` of the leg model's files, written with
        the built-in tables (:func:`render_leg`); empty: the target has none.
    """

    name: str
    printer: Callable[[], CodePrinter]
    files: tuple[tuple[str, str], ...]
    header: str
    folder: str = ""
    package_files: tuple[tuple[str, str], ...] = ()
    filters: tuple[tuple[str, Callable[[str], str]], ...] = ()
    context: tuple[tuple[str, Any], ...] = ()
    leg_files: tuple[tuple[str, str], ...] = ()


@cache
def template_environment(
        filters: tuple[tuple[str, Callable[[str], str]], ...] = ()) -> jinja2.Environment:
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
    env.filters.update({name: _strict(function) for name, function in filters})
    return env


def _strict(function: Callable[[str], str]) -> Callable[[Any], str]:
    # repr() of an undefined value is the text "Undefined"; refuse it instead.
    def strict(value: Any) -> str:
        if isinstance(value, jinja2.Undefined):
            str(value)  # StrictUndefined raises here, naming the missing variable
        return function(value)
    return strict


@dataclass(frozen=True)
class BlockCode:
    """A :class:`~pspb_codegen.compiler.cse.Block` with its expressions printed."""

    segments: tuple[int, ...]
    layout: str
    durations: tuple[Duration, ...]
    bindings: tuple[InputBinding, ...]
    subexpressions: tuple[tuple[str, str], ...]
    coefficients: tuple[tuple[int, int, str], ...]
    padding: tuple[tuple[int, int], ...]

    @property
    def inputs(self) -> tuple[str, ...]:
        """Names the block's expressions read: the durations it uses, then its inputs."""
        durations = [str(symbol) for d in self.durations
                     for symbol, used in ((d.duration, d.uses_duration),
                                          (d.reciprocal, d.uses_reciprocal))
                     if used]
        return (*durations, *(b.name for b in self.bindings))


def block_code(block: Block, layout: str, printer: CodePrinter) -> BlockCode:
    """Print a block's expressions with a target's printer."""
    return BlockCode(
        segments=block.segments,
        layout=layout,
        durations=block.durations,
        bindings=block.bindings,
        subexpressions=tuple((str(lhs), printer.doprint(rhs))
                             for lhs, rhs in block.subexpressions),
        coefficients=tuple((i, j, printer.doprint(e)) for i, j, e in block.coefficients),
        padding=block.padding,
    )


def table_context(reduced: ReducedTable, printer: CodePrinter) -> dict[str, Any]:
    """Everything the templates of any target get: the printed IR and the table's layout."""
    derived = reduced.derived
    table = derived.table
    return {
        "table": table,
        "version": __version__,
        "blocks": [block_code(b, table.segments[b.segments[0]].layout(), printer)
                   for b in reduced.blocks],
        "layouts": [s.layout() for s in table.segments],
        "couplings": tuple((c.knot, ",".join(order_name(r) for r in c.orders))
                           for c in table.couplings),
        "labels": [tuple(c.label() for c in s.constraints) for s in table.segments],
        "degrees": tuple(s.degree for s in table.segments),
        "max_degree": table.max_degree,
        "state_columns": table.state_columns,
        "n_interior": table.interior_per_phase,
        "coefficient_names": [c.name for c in coefficient_symbols(table.max_degree)],
        "local_time": LOCAL_TIME.name,
        "evaluator": [printer.doprint(e) if e != 0 else "0.0" for e in derived.evaluator],
    }


def render_table(target: Target, reduced: ReducedTable, rebuild: str | None = None,
                 stages: Stages = QUIET) -> dict[str, str]:
    """``{file name: text}`` of one table for one target: header, then body.

    The header names the generator and SymPy versions, the table's source
    and the SHA-256 of the body, so an edited file can be told from a
    generated one, and the command that rebuilds the file: ``rebuild``
    (a user table's ``build FILE --out DIR``), else the header's default,
    the built-in tables' ``build``.  ``stages`` is told each file.
    """
    env = template_environment(target.filters)
    table = reduced.derived.table
    context = {**table_context(reduced, target.printer()), **dict(target.context)}
    files = {}
    for pattern, template in target.files:
        name = pattern.format(table=table)
        with stages.stage(f"rendering: {name}"):
            body = env.get_template(template).render(context)
            header = env.get_template(target.header).render(
                version=__version__,
                sympy_version=SYMPY_VERSION,
                table_name=table.name,
                source=table.source,
                content_hash=hashlib.sha256(body.encode("utf-8")).hexdigest(),
                **({"rebuild": rebuild} if rebuild else {}),
            )
        files[name] = header + body
    return files


def render_package_files(target: Target, rebuild: str | None = None) -> dict[str, str]:
    """``{file name: text}`` of the files a target writes once per output folder.

    ``rebuild``: the command their banner gives (default: the built-in tables').
    """
    env = template_environment(target.filters)
    extra = {"rebuild": rebuild} if rebuild else {}
    return {name: env.get_template(template).render(version=__version__, **extra)
            for name, template in target.package_files}


@dataclass(frozen=True)
class LegBlockCode:
    """A :class:`~pspb_codegen.compiler.leg_model.LegBlock` with its expressions printed.

    ``arguments``: ``(array name, (symbol name, ...))`` in the kernel's
    argument order, each symbol bound to the array entry of its position.
    """

    name: str
    arguments: tuple[tuple[str, tuple[str, ...]], ...]
    subexpressions: tuple[tuple[str, str], ...]
    outputs: tuple[str, ...]

    @property
    def parameters(self) -> tuple[str, ...]:
        """Every symbol the block reads, in argument order: the core function's parameters."""
        return tuple(name for _, names in self.arguments for name in names)


def leg_block_code(block: LegBlock, printer: CodePrinter) -> LegBlockCode:
    """Print a leg block's expressions with a target's printer."""
    return LegBlockCode(
        name=block.name,
        arguments=tuple((array, tuple(str(s) for s in symbols))
                        for array, symbols in block.arguments),
        subexpressions=tuple((str(lhs), printer.doprint(rhs))
                             for lhs, rhs in block.subexpressions),
        outputs=tuple(printer.doprint(e) for e in block.outputs),
    )


def render_leg(target: Target, reduced: ReducedLeg, rebuild: str | None = None) -> dict[str, str]:
    """``{file name: text}`` of the leg model's files for one target (its ``leg_files``).

    The same banner as a table's, naming the model and the module it is
    derived in; the body gets the two printed blocks and the argument layout.
    """
    env = template_environment(target.filters)
    printer = target.printer()
    context = {
        **dict(target.context),
        "version": __version__,
        "inverse": leg_block_code(reduced.inverse, printer),
        "forward": leg_block_code(reduced.forward, printer),
        "parameters": PARAMETERS,
        "base_fields": BASE_FIELDS,
        "load_fields": LOAD_FIELDS,
        "joints": JOINTS,
    }
    files = {}
    for name, template in target.leg_files:
        body = env.get_template(template).render(context)
        header = env.get_template(target.header).render(
            version=__version__,
            sympy_version=SYMPY_VERSION,
            table_name=LEG_MODEL_NAME,
            source=LEG_MODEL_SOURCE,
            content_hash=hashlib.sha256(body.encode("utf-8")).hexdigest(),
            **({"rebuild": rebuild} if rebuild else {}),
        )
        files[name] = header + body
    return files
