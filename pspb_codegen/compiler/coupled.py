"""Stage 2 for continuity-coupled tables: a phase solved through its structure.

Each segment is eliminated on its own, with exact rationals: its given
constraints fix its normalised coefficients up to the ones they leave open,
``c = W (T**r y, z)`` (``z``: the coefficients at the non-pivot columns of the
given rows' echelon form, the highest ones).  Only the open coefficients of
the phase are then solved jointly, from the continuity conditions — a small
block-bidiagonal system (each knot couples two neighbours) over the integer
polynomials in the durations, solved fraction-free
(``DomainMatrix.solve_den``), with no rational-function arithmetic.

Every coefficient is finally combined per input in exact polynomial
arithmetic, ``a_j = (sum_k p_jk y_k) / q_j`` with canonical expanded
polynomials: as accurate as the former dense solve over the field of rational
functions, whose form it keeps.  Forms with an intermediate level computed in
floating point (the knot derivatives first, then each segment's Hermite-like
closed form; or the open coefficients first) were cheaper to reduce and print,
but lost up to 1e-3 (knot derivatives) or 1e-12 (open coefficients) of a
segment's largest coefficient at duration ratios of 1e6, where this form and
the former one keep 2e-15.
"""

from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction
from functools import reduce

import sympy as sp

from ..spec import Constraint, ConstraintTable
from .progress import QUIET, Stages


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
        Per segment, ``a_0 .. a_degree`` in physical local time, in the
        segment's inputs, its ``T``/``h`` and the ``unknowns``' symbols.
    """

    durations: tuple[sp.Symbol, ...]
    reciprocals: tuple[sp.Symbol, ...]
    values: tuple[tuple[sp.Symbol, ...], ...]
    coefficients: tuple[tuple[sp.Expr, ...], ...]


def rational(x: Fraction) -> sp.Rational:
    """A :class:`~fractions.Fraction` as an exact SymPy rational."""
    return sp.Rational(x.numerator, x.denominator)


@dataclass(frozen=True)
class _Segment:
    """One segment's normalised coefficients ``c = W (T**r y, z)`` in its given values ``y``.

    ``z`` are the coefficients its given constraints leave open (``free``), at
    the columns that are no pivot of their row echelon form (the highest ones).
    """

    values: tuple[sp.Symbol, ...]
    orders: tuple[int, ...]
    free: tuple[sp.Symbol, ...]
    weights: sp.Matrix


def _segment_form(index: int, table: ConstraintTable,
                  values: tuple[sp.Symbol, ...]) -> _Segment:
    segment = table.segments[index]
    degree = segment.degree
    given = sp.Matrix([[rational(x) for x in c.row(degree)] for c in segment.constraints]
                      ).reshape(len(segment.constraints), degree + 1)
    _, pivots = given.rref()
    open_columns = [j for j in range(degree + 1) if j not in pivots]
    rows = list(range(given.rows))
    inverse = given.extract(rows, list(pivots)).inv() if pivots else sp.zeros(0, 0)
    weights = sp.zeros(degree + 1, given.rows + len(open_columns))
    for a, p in enumerate(pivots):
        weights[p, :given.rows] = inverse[a, :]
        if open_columns:
            weights[p, given.rows:] = -inverse[a, :] * given.extract(rows, open_columns)
    for b, j in enumerate(open_columns):
        weights[j, given.rows + b] = 1
    free = tuple(sp.Symbol(f"c{j}_{index + 1}", real=True) for j in open_columns)
    return _Segment(values, tuple(c.order for c in segment.constraints), free, weights)


def _derivative_form(form: _Segment, at: int, order: int, degree: int, duration, scale,
                     ring) -> dict:
    """``scale * T**order * p^(order)(at)`` of a segment as ``{symbol: polynomial}``."""
    row = sp.Matrix([[rational(x) for x in Constraint(Fraction(at), order).row(degree)]])
    weights = row * form.weights
    powers = [*form.orders, *[0] * len(form.free)]
    symbols = [*form.values, *form.free]
    return {s: ring.from_sympy(w) * duration**p * scale
            for w, p, s in zip(weights, powers, symbols, strict=True) if w}


def _combine(a: dict, b: dict) -> dict:
    """``a - b`` of two linear forms."""
    out = dict(a)
    for s, p in b.items():
        out[s] = out.get(s, 0) - p
    return {s: p for s, p in out.items() if p}


def _equations(table: ConstraintTable, forms: list[_Segment], ring) -> list[dict]:
    """Per continuous order ``r`` at knot ``k``: ``T_(k+1)^r D_r(1) c_k = T_k^r D_r(0) c_(k+1)``."""
    durations = ring.gens
    equations = []
    for coupling in table.couplings:
        i = coupling.knot - 1
        left, right = table.segments[i], table.segments[i + 1]
        for r in coupling.orders:
            end = _derivative_form(forms[i], 1, r, left.degree, durations[i],
                                   durations[i + 1] ** r, ring)
            start = _derivative_form(forms[i + 1], 0, r, right.degree, durations[i + 1],
                                     durations[i] ** r, ring)
            equations.append(_combine(end, start))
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


def _solve(equations: list[dict], forms: list[_Segment], inputs: list[sp.Symbol], ring,
           stages: Stages = QUIET) -> tuple[tuple[sp.Expr, ...], ...]:
    """Every coefficient in closed form: ``a_j = (sum_k p_jk y_k) / q_j``.

    One fraction-free solve gives the open coefficients ``z = N / det``; each
    coefficient ``c_j = W (T**r y, z)`` is then combined per input in exact
    polynomial arithmetic, its common factor cancelled.  Expanded per input,
    the polynomials keep one sign where a two-level form (``z`` first, then
    ``W (T**r y, z)`` in floating point) cancels between terms: at duration
    ratios of 1e6 that lost up to 1e-12 of a segment's largest coefficient.
    """
    from sympy.polys.matrices import DomainMatrix

    solved = [z for form in forms for z in form.free]
    size = len(solved)
    matrix = DomainMatrix([[e.get(s, ring.zero) for s in solved] for e in equations],
                          (size, size), ring)
    rhs = DomainMatrix([[-e.get(y, ring.zero) for y in inputs] for e in equations],
                       (size, len(inputs)), ring)
    with stages.stage(f"derivation: joint solve of the phase's {size} open coefficients "
                      f"for {len(inputs)} inputs (fraction-free, over polynomials in "
                      f"{len(ring.gens)} durations)"):
        numerators, det = matrix.solve_den(rhs)
    open_rows = dict(zip(solved, numerators.to_list(), strict=True))
    phase = []
    for i, form in enumerate(forms):
        with stages.stage(f"derivation: segment {i + 1} of {len(forms)}: {form.weights.rows} "
                          "coefficients combined per input"):
            phase.append(_combined(i, form, inputs, open_rows, det, ring))
    return tuple(phase)


def _combined(i: int, form: _Segment, inputs: list[sp.Symbol], open_rows: dict, det, ring
              ) -> tuple[sp.Expr, ...]:
    """Segment ``i``'s coefficients ``(sum_k p_jk y_k) / q_j``, from the solved open ones."""
    gens = ring.gens
    coefficients = []
    for j in range(form.weights.rows):
        weights = form.weights.row(j)
        scale = reduce(sp.ilcm, (sp.Rational(w).q for w in weights), 1)
        polys = dict.fromkeys(inputs, ring.zero)
        for w, y, r in zip(weights, form.values, form.orders, strict=False):
            if w:
                polys[y] += ring.from_sympy(w * scale) * gens[i] ** r * det
        for w, z in zip(weights[len(form.values):], form.free, strict=True):
            if w:
                for y, p in zip(inputs, open_rows[z], strict=True):
                    polys[y] += ring.from_sympy(w * scale) * p
        present = [p for p in polys.values() if p]
        denominator = det * scale * gens[i] ** j
        common = reduce(ring.gcd, present, denominator)
        if ring.exquo(denominator, common).LC < 0:
            common = -common
        numerator = sp.Add(*(ring.to_sympy(ring.exquo(p, common)) * y
                             for y, p in polys.items() if p))
        coefficients.append(numerator / ring.to_sympy(ring.exquo(denominator, common)))
    return tuple(coefficients)


def derive_phase(table: ConstraintTable, values: tuple[tuple[sp.Symbol, ...], ...],
                 stages: Stages = QUIET) -> PhaseSolution:
    """Solve a coupled phase through its structure (see the module docstring).

    ``values[i]`` holds the input symbols of segment ``i``, one per given
    constraint; ``stages`` is told each step.
    """
    count = len(table.segments)
    durations = sp.symbols(f"T1:{count + 1}", positive=True)
    reciprocals = sp.symbols(f"h1:{count + 1}", positive=True)
    forms = []
    for i in range(count):
        with stages.stage(f"derivation: segment {i + 1} of {count} eliminated on its own"):
            forms.append(_segment_form(i, table, values[i]))
    rationals, ring = sp.QQ[durations], sp.ZZ[durations]
    with stages.stage(f"derivation: {sum(len(c.orders) for c in table.couplings)} "
                      "continuity equations"):
        equations = [_primitive(e, rationals, ring)
                     for e in _equations(table, forms, rationals)]
    inputs = [v for vs in values for v in vs]
    coefficients = _solve(equations, forms, inputs, ring, stages)
    return PhaseSolution(tuple(durations), tuple(reciprocals), values, coefficients)
