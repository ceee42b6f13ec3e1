"""Stage 2 for continuity-coupled tables: a phase solved through its structure.

A derivative declared continuous at an inner knot is one unknown ``d`` shared
by the segments on both sides.  With the unknowns as extra constraints, each
segment is an *uncoupled* segment: its given constraints, then the unknowns at
its knots sorted by order (``V`` at both ends before ``A``), as many as make a
square nonsingular system (a Hermite-like closed form, exact rationals).  The
unknown rows it does not use are equations, "this segment's derivative ``r``
at the knot equals ``d``".  A ``d`` that neither side uses is no unknown at
all: its two equations become one, "both sides' derivative ``r`` agree".  What
is left is a small linear system in the knot derivatives that some segment
uses (for ``656-c`` V and A at the two via points: 4 × 4; for the clamped cubic
spline the two via-point velocities, the classical tridiagonal system), solved
exactly over the integer polynomials in the durations
(``DomainMatrix.solve_den``, fraction-free).

The kernels compute the knot derivatives first (each ``(sum_k p_k y_k) / q``
with canonical polynomials ``p_k``, ``q`` of the durations), then every
segment's coefficients from its uncoupled closed form.  Building ``656-c``
takes about 0.1 s this way; a dense solve of its 20 coefficients over the
field of rational functions took seconds.
"""

from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction
from functools import reduce

import sympy as sp

from .spec import Constraint, ConstraintTable, order_name


@dataclass(frozen=True)
class PhaseSolution:
    """Closed-form coefficients of a continuity-coupled phase, solved jointly.

    Attributes
    ----------
    durations, reciprocals : tuple of sympy.Symbol
        ``T1 .. Tn`` and ``h1 .. hn`` of the phase's segments.
    values : tuple of tuple of sympy.Symbol
        Per segment, one symbol per *given* constraint (``P_s_1``, ...).
    unknowns : tuple of (sympy.Symbol, sympy.Expr)
        The solved knot derivatives (``V_knot1``: V at knot 1), each in
        closed form in the inputs and durations.
    coefficients : tuple of tuple of sympy.Expr
        Per segment, ``a_0 .. a_degree`` in physical local time, in the
        segment's inputs, its ``T``/``h`` and the ``unknowns``' symbols.
    """

    durations: tuple[sp.Symbol, ...]
    reciprocals: tuple[sp.Symbol, ...]
    values: tuple[tuple[sp.Symbol, ...], ...]
    unknowns: tuple[tuple[sp.Symbol, sp.Expr], ...]
    coefficients: tuple[tuple[sp.Expr, ...], ...]


def rational(x: Fraction) -> sp.Rational:
    """A :class:`~fractions.Fraction` as an exact SymPy rational."""
    return sp.Rational(x.numerator, x.denominator)


def grouped_coefficient(j: int, weights, orders, values, duration: sp.Symbol,
                        reciprocal: sp.Symbol) -> sp.Expr:
    """``a_j = sum_k w_k T**(r_k - j) y_k``, grouped by the power of ``T``.

    Writing ``T**(r - j)`` as ``T**p`` or ``h**-p`` (never ``T * h``) keeps
    exact cancellations exact in floating point: ``a_1`` of a segment with a
    start velocity is that velocity, bit for bit.
    """
    groups: dict[int, list[sp.Expr]] = {}
    for weight, order, value in zip(weights, orders, values, strict=True):
        if weight:
            groups.setdefault(order - j, []).append(weight * value)
    return sp.Add(*((duration**p if p >= 0 else reciprocal ** (-p)) * sp.Add(*terms)
                    for p, terms in sorted(groups.items())))


@dataclass(frozen=True)
class _Row:
    constraint: Constraint
    value: sp.Symbol
    key: tuple[int, int] | None = None  # (knot, order) of an unknown knot derivative


def _independent(rows: list[tuple[Fraction, ...]]) -> list[int]:
    """Indices of a maximal independent set of rows, taken greedily in order (exact)."""
    pivots: list[tuple[int, list[Fraction]]] = []
    chosen = []
    for index, row in enumerate(rows):
        work = list(row)
        for col, pivot in pivots:
            if work[col]:
                factor = work[col] / pivot[col]
                work = [a - factor * b for a, b in zip(work, pivot, strict=True)]
        col = next((j for j, a in enumerate(work) if a), None)
        if col is not None:
            pivots.append((col, work))
            chosen.append(index)
    return chosen


@dataclass(frozen=True)
class _Segment:
    """One segment's closed form in its chosen rows, and the rows left over."""

    chosen: tuple[_Row, ...]
    inverse: sp.Matrix  # normalised coefficients c = inverse * (T**r v) of the chosen rows
    leftover: tuple[tuple[_Row, tuple[sp.Expr, ...]], ...]  # a row, its weights on T**r v


def _segment_form(index: int, table: ConstraintTable, values: tuple[sp.Symbol, ...],
                  unknown: dict[tuple[int, int], sp.Symbol]) -> _Segment:
    """Segment ``index`` as an uncoupled segment: given rows, then unknowns by order.

    Its given and unknown rows always determine it: a coefficient direction
    they leave open would be open in the whole phase, which ``spec`` has
    found nonsingular.
    """
    segment = table.segments[index]
    degree = segment.degree
    extra = sorted([(r, 0, index) for r in table.continuous_orders(index)]
                   + [(r, 1, index + 1) for r in table.continuous_orders(index + 1)])
    rows = [_Row(c, v) for c, v in zip(segment.constraints, values, strict=True)]
    rows += [_Row(Constraint(Fraction(at), r), unknown[(knot, r)], (knot, r))
             for r, at, knot in extra]
    exact = [r.constraint.row(degree) for r in rows]
    picked = _independent(exact)
    if len(picked) != degree + 1:  # impossible for a validated table (see above)
        raise AssertionError(f"segment {index + 1} of {table.name} is not determined")
    inverse = sp.Matrix([[rational(x) for x in exact[k]] for k in picked]).inv()
    leftover = tuple(
        (rows[k], tuple(sp.Matrix([[rational(x) for x in exact[k]]]) * inverse))
        for k in range(len(rows)) if k not in picked)
    return _Segment(tuple(rows[k] for k in picked), inverse, leftover)


def _linear_form(form: _Segment, weights: tuple[sp.Expr, ...], duration, ring) -> dict:
    """``T**r`` times a segment's derivative ``r`` at a leftover row: ``{symbol: polynomial}``."""
    return {row.value: ring.from_sympy(w) * duration**row.constraint.order
            for w, row in zip(weights, form.chosen, strict=True) if w}


def _combine(a: dict, scale_a, b: dict, scale_b) -> dict:
    """``scale_a * a + scale_b * b`` of two linear forms."""
    out = {s: scale_a * p for s, p in a.items()}
    for s, p in b.items():
        out[s] = out.get(s, 0) + scale_b * p
    return {s: p for s, p in out.items() if p}


def _equations(forms: list[_Segment], used: set, ring) -> list[dict]:
    """The continuity equations left over, as linear forms equal to zero.

    One per leftover row of a used unknown ("derivative r here = d"); one per
    pair of leftover rows of an unused one ("both sides agree").
    """
    durations = ring.gens
    equations, pending = [], {}
    for i, form in enumerate(forms):
        for row, weights in form.leftover:
            side = _linear_form(form, weights, durations[i], ring)
            power = row.constraint.order
            if row.key in used:
                equations.append(_combine(side, ring.one,
                                          {row.value: ring.one}, -durations[i] ** power))
            elif row.key in pending:
                other, j = pending.pop(row.key)
                equations.append(_combine(other, durations[i] ** power,
                                          side, -durations[j] ** power))
            else:
                pending[row.key] = (side, i)
    return equations


def _primitive(equation: dict, rationals, integers) -> dict:
    """An equation over the integers, divided by the gcd of its coefficients.

    Integer polynomials make the fraction-free solve three times faster than
    rational ones, and a primitive row keeps the closed forms small.
    """
    scale = reduce(sp.ilcm, (int(c.denominator) for p in equation.values()
                             for c in p.coeffs()), 1)
    rows = {s: integers.convert_from(p * scale, rationals) for s, p in equation.items()}
    common = reduce(integers.gcd, rows.values())
    if common.LC < 0:
        common = -common
    return {s: integers.exquo(p, common) for s, p in rows.items()}


def _solve(equations: list[dict], solved: list[sp.Symbol], inputs: list[sp.Symbol], ring
           ) -> tuple[tuple[sp.Symbol, sp.Expr], ...]:
    """``A x = B y`` in closed form: ``x_m = (sum_k p_mk y_k) / q_m``.

    ``p_mk`` and ``q_m`` are canonical polynomials of the durations (expanded,
    their common factor cancelled, ``q_m`` with a positive leading
    coefficient), from one fraction-free solve.  This form is as accurate as
    the dense closed form it replaces: expanded, the polynomials keep one
    sign where the factored ``adj(A) (B y) / det`` cancels between terms
    (for ``656-c`` at duration ratios of 1e6: 1e-15 against 5e-9 of the
    coefficients' scale, measured against exact rationals).
    """
    from sympy.polys.matrices import DomainMatrix

    size = len(solved)
    matrix = DomainMatrix([[e.get(s, ring.zero) for s in solved] for e in equations],
                          (size, size), ring)
    rhs = DomainMatrix([[-e.get(y, ring.zero) for y in inputs] for e in equations],
                       (size, len(inputs)), ring)
    numerators, det = matrix.solve_den(rhs)
    closed = []
    for symbol, row in zip(solved, numerators.to_list(), strict=True):
        common = reduce(ring.gcd, [p for p in row if p], det)
        if ring.exquo(det, common).LC < 0:
            common = -common
        numerator = sp.Add(*(ring.to_sympy(ring.exquo(p, common)) * y
                             for p, y in zip(row, inputs, strict=True) if p))
        closed.append((symbol, numerator / ring.to_sympy(ring.exquo(det, common))))
    return tuple(closed)


def derive_phase(table: ConstraintTable,
                 values: tuple[tuple[sp.Symbol, ...], ...]) -> PhaseSolution:
    """Solve a coupled phase through its structure (see the module docstring).

    ``values[i]`` holds the input symbols of segment ``i``, one per given
    constraint.
    """
    count = len(table.segments)
    durations = sp.symbols(f"T1:{count + 1}", positive=True)
    reciprocals = sp.symbols(f"h1:{count + 1}", positive=True)
    unknown = {(c.knot, r): sp.Symbol(f"{order_name(r)}_knot{c.knot}", real=True)
               for c in table.couplings for r in c.orders}
    forms = [_segment_form(i, table, values[i], unknown) for i in range(count)]
    used = {row.key for form in forms for row in form.chosen if row.key is not None}
    solved = [unknown[k] for k in unknown if k in used]
    rationals, ring = sp.QQ[durations], sp.ZZ[durations]
    equations = [_primitive(e, rationals, ring) for e in _equations(forms, used, rationals)]
    inputs = [v for vs in values for v in vs]
    closed = _solve(equations, solved, inputs, ring)
    coefficients = []
    for i, form in enumerate(forms):
        orders = [row.constraint.order for row in form.chosen]
        chosen = [row.value for row in form.chosen]
        coefficients.append(tuple(
            grouped_coefficient(j, form.inverse.row(j), orders, chosen, durations[i],
                                reciprocals[i])
            for j in range(table.segments[i].degree + 1)))
    return PhaseSolution(tuple(durations), tuple(reciprocals), values, tuple(closed),
                         tuple(coefficients))
