"""Stage 3 of the pipeline: common subexpressions, once per table, for every target.

``sympy.cse`` turns the closed forms of the IR into straight-line blocks of
SymPy expressions.  The result does not depend on the target: the driver
runs this step once per table and prints its blocks with each target's
printer, and ``show`` prints the same blocks.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from .derive import DURATION, RECIPROCAL, DerivedTable, InputBinding
from .progress import QUIET, Stages


@dataclass(frozen=True)
class Duration:
    """A segment's duration and its reciprocal as one block uses them.

    Attributes
    ----------
    segment : int
        Offset of the segment within the phase.
    duration, reciprocal : sympy.Symbol
        ``T`` and ``h`` (``T2`` and ``h2`` in a coupled phase).
    uses_duration, uses_reciprocal : bool
        Whether the block's code reads them (only those are emitted).
    """

    segment: int
    duration: sp.Symbol
    reciprocal: sp.Symbol
    uses_duration: bool
    uses_reciprocal: bool


@dataclass(frozen=True)
class Block:
    """Straight-line code that computes the coefficients of one or more segments.

    An uncoupled table has one block per segment; a coupled one a single
    block for the whole phase (continuity couples its segments).

    Attributes
    ----------
    segments : tuple of int
        Offsets, within the phase, of the segments the block computes.
    durations : tuple of Duration
    bindings : tuple of InputBinding
        The inputs the block reads, in (segment, constraint) order.
    subexpressions : tuple of (sympy.Symbol, sympy.Expr)
        ``x0 = ...``, ``x1 = ...`` in order of dependence.
    coefficients : tuple of (int, int, sympy.Expr)
        ``(segment offset, j, a_j)``.
    padding : tuple of (int, int)
        ``(segment offset, j)`` of the zeros above each segment's degree.
    """

    segments: tuple[int, ...]
    durations: tuple[Duration, ...]
    bindings: tuple[InputBinding, ...]
    subexpressions: tuple[tuple[sp.Symbol, sp.Expr], ...]
    coefficients: tuple[tuple[int, int, sp.Expr], ...]
    padding: tuple[tuple[int, int], ...]


@dataclass(frozen=True)
class ReducedTable:
    """The IR after common-subexpression elimination: what every target prints."""

    derived: DerivedTable
    blocks: tuple[Block, ...]


def reduce_table(derived: DerivedTable, stages: Stages = QUIET) -> ReducedTable:
    """Run ``sympy.cse`` over each block of a derived table.

    ``order="canonical"`` and numbered symbols make the result independent of
    hash seeds; it can still differ between SymPy versions, which is why the
    generated headers record SymPy's version.  ``stages`` is told each block.
    """
    table = derived.table
    if derived.phase is not None:
        phase = derived.phase
        segments = tuple(range(len(table.segments)))
        expressions = tuple((i, j, e) for i, coefficients in enumerate(phase.coefficients)
                            for j, e in enumerate(coefficients))
        durations = tuple(zip(segments, phase.durations, phase.reciprocals, strict=True))
        with stages.stage(f"common subexpressions: the coupled phase's {len(expressions)} "
                          f"coefficients ({len(segments)} segments) at once"):
            blocks = (_block(derived, segments, durations, expressions),)
    else:
        blocks = []
        for i, solution in enumerate(derived.segments):
            with stages.stage(f"common subexpressions: segment {i + 1} of "
                              f"{len(derived.segments)}"):
                blocks.append(_block(derived, (i,), ((i, DURATION, RECIPROCAL),),
                                     tuple((i, j, e) for j, e in
                                           enumerate(solution.coefficients))))
    return ReducedTable(derived, tuple(blocks))


def _block(derived: DerivedTable, segments: tuple[int, ...],
           durations: tuple[tuple[int, sp.Symbol, sp.Symbol], ...],
           expressions: tuple[tuple[int, int, sp.Expr], ...]) -> Block:
    replacements, reduced = sp.cse([e for _, _, e in expressions],
                                   symbols=sp.numbered_symbols("x"), order="canonical")
    used = set().union(*(e.free_symbols for e in reduced),
                       *(e.free_symbols for _, e in replacements))
    table = derived.table
    return Block(
        segments=segments,
        durations=tuple(Duration(i, t, h, t in used, h in used) for i, t, h in durations),
        bindings=tuple(b for b in derived.bindings if b.segment in segments),
        subexpressions=tuple(replacements),
        coefficients=tuple((i, j, e) for (i, j, _), e in zip(expressions, reduced, strict=True)),
        padding=tuple((i, j) for i in segments
                      for j in range(table.segments[i].degree + 1, table.max_degree + 1)),
    )
