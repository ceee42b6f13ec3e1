"""Stage 2 of the pipeline: SymPy derives the closed-form solution (the IR).

For a segment of duration ``T`` starting at ``t0`` we work in normalised time
``s = (t - t0) / T``.  A constraint "derivative ``r`` at ``s = f`` equals
``y``" reads ``sum_j M[k, j] c_j = T**r * y`` with the constant rational
matrix ``M[k, j] = j!/(j-r)! f**(j-r)``, so the normalised coefficients are
``c = M^-1 diag(T**r) y``.  The kernels use physical local time
``tau = t - t0`` (the basis of :class:`scipy.interpolate.PPoly`), whose
coefficients are ``a_j = c_j / T**j``.  With ``h = 1/T`` every coefficient is
therefore the exact expression

    a_j = h**j * sum_k Minv[j, k] * T**r_k * y_k

SymPy inverts ``M`` exactly.  The IR also records, once, where the kernels
read each input (:class:`InputBinding`), and the Horner forms of the
evaluator; :mod:`pspb_codegen.compiler.cse` and :mod:`pspb_codegen.compiler.render` take it from
here (see :mod:`pspb_codegen.compiler.driver` for the whole chain).
"""

from __future__ import annotations

from dataclasses import dataclass
from math import factorial

import sympy as sp

from ..spec import Constraint, ConstraintTable, Segment, order_name
from .coupled import PhaseSolution, derive_phase
from .progress import QUIET, Stages

#: Symbol of the segment duration and of its reciprocal in the closed forms.
DURATION = sp.Symbol("T", positive=True)
RECIPROCAL = sp.Symbol("h", positive=True)
#: Local time ``tau = t - t0`` and the coefficient symbols of the evaluator.
LOCAL_TIME = sp.Symbol("tau")
#: Derivative orders the evaluators return: P, V, A, J.
EVALUATED_ORDERS = 4


def value_symbol_name(constraint: Constraint, interior_index: int | None = None) -> str:
    """Name of the input variable that carries a constraint's value.

    ``P_s`` is the position at the segment's start, ``A_e`` the acceleration
    at its end and ``P_i0`` the first interior constraint.
    """
    name = order_name(constraint.order)
    if constraint.kind == "start":
        return f"{name}_s"
    if constraint.kind == "end":
        return f"{name}_e"
    return f"{name}_i{interior_index}"


@dataclass(frozen=True)
class InputBinding:
    """Where the kernels read one input of a phase: one record per given constraint.

    Attributes
    ----------
    symbol : sympy.Symbol
        The input's symbol in the closed forms (``P_s``, ``A_e_2``, ``V_i0``).
    segment : int
        Offset of the constraint's segment within the phase.
    array : {"states", "interior"}
        The kernel argument the value comes from.
    row : int or None
        ``states`` only: knot offset within the phase (``segment`` for a start
        constraint, ``segment + 1`` for an end one).
    column : int or None
        ``states`` only: the derivative order.
    slot : int or None
        ``interior`` only: index within the phase's interior values.
    """

    symbol: sp.Symbol
    segment: int
    array: str
    row: int | None = None
    column: int | None = None
    slot: int | None = None

    @property
    def name(self) -> str:
        """The variable name the kernels give the input."""
        return self.symbol.name


def input_bindings(table: ConstraintTable) -> tuple[InputBinding, ...]:
    """Every input of one phase, in (segment, constraint) order.

    A coupled table's symbols carry their segment's number (``P_s_1``): its
    phase is solved as one system, so names must be unique across segments.
    """
    bindings = []
    slot = 0
    for offset, segment in enumerate(table.segments):
        suffix = f"_{offset + 1}" if table.coupled else ""
        interior_index = 0
        for c in segment.constraints:
            if c.kind == "interior":
                name = value_symbol_name(c, interior_index)
                bindings.append(InputBinding(sp.Symbol(name + suffix, real=True), offset,
                                             "interior", slot=slot))
                interior_index += 1
                slot += 1
            else:
                row = offset if c.kind == "start" else offset + 1
                bindings.append(InputBinding(sp.Symbol(value_symbol_name(c) + suffix, real=True),
                                             offset, "states", row=row, column=c.order))
    return tuple(bindings)


@dataclass(frozen=True)
class SegmentSolution:
    """Closed-form coefficients of one segment.

    Attributes
    ----------
    segment : Segment
    inverse : sympy.Matrix
        Exact ``M^-1`` (rational entries).
    values : tuple of sympy.Symbol
        One symbol per constraint, in the segment's constraint order.
    coefficients : tuple of sympy.Expr
        ``a_0 .. a_degree`` in physical local time, in ``T``, ``h`` and ``values``.
    """

    segment: Segment
    inverse: sp.Matrix
    values: tuple[sp.Symbol, ...]
    coefficients: tuple[sp.Expr, ...]


@dataclass(frozen=True)
class DerivedTable:
    """The IR handed to emission.

    Attributes
    ----------
    table : ConstraintTable
    bindings : tuple of InputBinding
        Where the kernels read each input of a phase.
    segments : tuple of SegmentSolution
        The per-segment solutions of an uncoupled table (empty if coupled).
    phase : PhaseSolution or None
        The joint solution of a coupled table.
    evaluator : tuple of sympy.Expr
        Horner forms of P, V, A, J in the coefficients and local time.
    """

    table: ConstraintTable
    bindings: tuple[InputBinding, ...]
    segments: tuple[SegmentSolution, ...]
    phase: PhaseSolution | None
    evaluator: tuple[sp.Expr, ...]


def derive_segment(segment: Segment, values: tuple[sp.Symbol, ...]) -> SegmentSolution:
    """Solve one segment's constraint system exactly.

    ``values`` holds one input symbol per constraint, in the segment's order.
    """
    matrix = sp.Matrix([[sp.Rational(x.numerator, x.denominator) for x in row]
                        for row in segment.matrix()])
    inverse = matrix.inv()
    coefficients = tuple(
        _coefficient(j, inverse.row(j), segment.constraints, values)
        for j in range(segment.degree + 1)
    )
    return SegmentSolution(segment, inverse, values, coefficients)


def _coefficient(
    j: int,
    inverse_row: sp.Matrix,
    constraints: tuple[Constraint, ...],
    values: tuple[sp.Symbol, ...],
) -> sp.Expr:
    """``a_j = sum_k Minv[j, k] T**(r_k - j) y_k``, grouped by the power of ``T``.

    Writing ``T**(r - j)`` as ``T**p`` or ``h**-p`` (never ``T * h``) keeps
    exact cancellations exact in floating point: ``a_1`` of a segment with a
    start velocity is that velocity, bit for bit.
    """
    groups: dict[int, list[sp.Expr]] = {}
    for weight, c, v in zip(inverse_row, constraints, values, strict=True):
        if weight:
            groups.setdefault(c.order - j, []).append(weight * v)
    return sp.Add(*(_power(p) * sp.Add(*terms) for p, terms in sorted(groups.items())))


def _power(p: int) -> sp.Expr:
    return DURATION**p if p >= 0 else RECIPROCAL ** (-p)


def derive_coefficients(table: ConstraintTable, stages: Stages = QUIET) -> DerivedTable:
    """Derive the IR of a table: closed forms, input bindings and evaluator.

    ``stages`` is told each step (:class:`~.progress.Stages`: a segment, a
    step of the joint solve of a coupled phase).
    """
    bindings = input_bindings(table)
    values = tuple(tuple(b.symbol for b in bindings if b.segment == offset)
                   for offset in range(len(table.segments)))
    evaluator = derive_evaluator(table.max_degree)
    if table.coupled:
        return DerivedTable(table, bindings, (), derive_phase(table, values, stages), evaluator)
    count = len(table.segments)
    segments = []
    for number, (segment, symbols) in enumerate(zip(table.segments, values, strict=True), 1):
        with stages.stage(f"derivation: segment {number} of {count}"):
            segments.append(derive_segment(segment, symbols))
    return DerivedTable(table, bindings, tuple(segments), None, evaluator)


def coefficient_symbols(max_degree: int) -> tuple[sp.Symbol, ...]:
    """Symbols ``c0 .. c<max_degree>`` of the evaluator."""
    return tuple(sp.Symbol(f"c{j}", real=True) for j in range(max_degree + 1))


def derive_evaluator(max_degree: int) -> tuple[sp.Expr, ...]:
    """Horner forms of P, V, A, J of ``sum_j c_j tau**j`` (degree ``max_degree``).

    Built directly, ``k_r + tau*(k_(r+1) + tau*(...))`` with ``k_j = j!/(j-r)! c_j``:
    the same expressions as ``sympy.horner`` of the derivatives (tested), at a
    hundredth of its cost.
    """
    symbols = coefficient_symbols(max_degree)
    forms = []
    for r in range(EVALUATED_ORDERS):
        form = sp.S.Zero
        for j in range(max_degree, r - 1, -1):
            term = factorial(j) // factorial(j - r) * symbols[j]
            form = term if j == max_degree else term + LOCAL_TIME * form
        forms.append(form)
    return tuple(forms)
