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
evaluator; :mod:`pspb_codegen.cse` and :mod:`pspb_codegen.render` take it from
here (see :mod:`pspb_codegen.compiler` for the whole chain).
"""

from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction

import sympy as sp

from .spec import Constraint, ConstraintTable, Segment, order_name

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
class PhaseSolution:
    """Closed-form coefficients of a continuity-coupled phase, solved jointly.

    Attributes
    ----------
    durations, reciprocals : tuple of sympy.Symbol
        ``T1 .. Tn`` and ``h1 .. hn`` of the phase's segments.
    values : tuple of tuple of sympy.Symbol
        Per segment, one symbol per *given* constraint (``P_s_1``, ...).
    coefficients : tuple of tuple of sympy.Expr
        Per segment, ``a_0 .. a_degree`` in physical local time.
    """

    durations: tuple[sp.Symbol, ...]
    reciprocals: tuple[sp.Symbol, ...]
    values: tuple[tuple[sp.Symbol, ...], ...]
    coefficients: tuple[tuple[sp.Expr, ...], ...]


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


def derive_coefficients(table: ConstraintTable) -> DerivedTable:
    """Derive the IR of a table: closed forms, input bindings and evaluator."""
    bindings = input_bindings(table)
    values = tuple(tuple(b.symbol for b in bindings if b.segment == offset)
                   for offset in range(len(table.segments)))
    evaluator = derive_evaluator(table.max_degree)
    if table.coupled:
        return DerivedTable(table, bindings, (), derive_phase(table, values), evaluator)
    segments = tuple(derive_segment(s, v) for s, v in zip(table.segments, values, strict=True))
    return DerivedTable(table, bindings, segments, None, evaluator)


def _rational(x) -> sp.Rational:
    return sp.Rational(x.numerator, x.denominator)


def derive_phase(table: ConstraintTable,
                 values: tuple[tuple[sp.Symbol, ...], ...]) -> PhaseSolution:
    """Solve a coupled phase jointly, in closed form in the segment durations.

    Each segment's given constraints fix its normalised coefficients up to a
    null space: ``c_i = Q_i w_i + N_i z_i`` (exact rational ``Q_i``, ``N_i``;
    ``w_i`` the given values scaled by ``T_i**r``; ``values[i]`` holds the
    input symbols of segment ``i``).  The continuity conditions
    are then a small system ``C(T) z = E(T) y``, which SymPy solves exactly
    over the field of rational functions of the durations (``DomainMatrix``:
    far faster than simplifying ``Matrix`` expressions).
    """
    from sympy.polys.matrices import DomainMatrix

    count = len(table.segments)
    durations = sp.symbols(f"T1:{count + 1}", positive=True)
    reciprocals = sp.symbols(f"h1:{count + 1}", positive=True)
    particular, nullspaces = [], []
    for i, (segment, symbols) in enumerate(zip(table.segments, values, strict=True)):
        given = sp.Matrix([[_rational(x) for x in c.row(segment.degree)]
                           for c in segment.constraints]).reshape(
            len(segment.constraints), segment.degree + 1)
        scaled = sp.Matrix([durations[i] ** c.order * v
                            for c, v in zip(segment.constraints, symbols, strict=True)])
        right_inverse = given.T * (given * given.T).inv()
        particular.append(right_inverse * scaled)
        basis = given.nullspace()
        nullspaces.append(sp.Matrix.hstack(*basis) if basis else
                          sp.zeros(segment.degree + 1, 0))
    sizes = [n.cols for n in nullspaces]
    offsets = [sum(sizes[:i]) for i in range(count)]
    inputs = [v for vs in values for v in vs]
    rows, rhs = [], []
    for coupling in table.couplings:
        i = coupling.knot - 1
        for r in coupling.orders:
            end = sp.Matrix([[_rational(x) for x in Constraint(Fraction(1), r).row(
                table.segments[i].degree)]]) * durations[i + 1] ** r
            start = sp.Matrix([[_rational(x) for x in Constraint(Fraction(0), r).row(
                table.segments[i + 1].degree)]]) * durations[i] ** r
            row = [sp.S.Zero] * sum(sizes)
            for j, value in enumerate(end * nullspaces[i]):
                row[offsets[i] + j] += value
            for j, value in enumerate(start * nullspaces[i + 1]):
                row[offsets[i + 1] + j] -= value
            rows.append(row)
            residual = sp.expand((start * particular[i + 1])[0] - (end * particular[i])[0])
            rhs.append([residual.coeff(v) for v in inputs])
    # Everything from here on in the field of rational functions of the
    # durations: each coefficient becomes sum_k (p_k / q_k) y_k with p, q
    # canonical polynomials (no nested fractions left for the printer).
    field = sp.QQ.frac_field(*durations)

    def to_field(matrix: sp.Matrix) -> DomainMatrix:
        return DomainMatrix.from_Matrix(matrix).convert_to(field)

    free = to_field(sp.Matrix(rows)).inv() * to_field(sp.Matrix(rhs))
    coefficients = []
    for i, segment in enumerate(table.segments):
        weights = sp.Matrix([[particular[i][j].coeff(v) for v in inputs]
                             for j in range(segment.degree + 1)])
        total = to_field(weights)
        if sizes[i]:
            rows_i = free.extract(list(range(offsets[i], offsets[i] + sizes[i])),
                                  list(range(len(inputs))))
            total = total + to_field(nullspaces[i]) * rows_i
        matrix = total.to_Matrix()
        coefficients.append(tuple(
            reciprocals[i] ** j * sp.Add(*(matrix[j, k] * v for k, v in enumerate(inputs)))
            for j in range(segment.degree + 1)))
    return PhaseSolution(tuple(durations), tuple(reciprocals), values, tuple(coefficients))


def coefficient_symbols(max_degree: int) -> tuple[sp.Symbol, ...]:
    """Symbols ``c0 .. c<max_degree>`` of the evaluator."""
    return tuple(sp.Symbol(f"c{j}", real=True) for j in range(max_degree + 1))


def derive_evaluator(max_degree: int) -> tuple[sp.Expr, ...]:
    """Horner forms of P, V, A, J of ``sum_j c_j tau**j`` (degree ``max_degree``)."""
    poly = sp.Add(*(c * LOCAL_TIME**j for j, c in enumerate(coefficient_symbols(max_degree))))
    return tuple(
        sp.horner(sp.diff(poly, LOCAL_TIME, r), wrt=LOCAL_TIME) if r <= max_degree else sp.S.Zero
        for r in range(EVALUATED_ORDERS)
    )

