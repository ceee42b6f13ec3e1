"""The structured derivation of coupled phases, exactly: equal to the dense joint system."""

from __future__ import annotations

import random
from fractions import Fraction

import pytest
import sympy as sp

import pspb_codegen
from pspb_codegen.compiler.derive import (
    EVALUATED_ORDERS,
    LOCAL_TIME,
    coefficient_symbols,
    derive_coefficients,
    derive_evaluator,
)
from pspb_codegen.spec.model import coupled_matrix
from pspb_codegen.spec.toml_tables import parse_tables

#: P@0, P@1/2, A@1/2 and P@1 are dependent on a cubic (P(0) - 2P(1/2) + P(1) =
#: A(1/2)/4), so segment 1 cannot take the unknown P at its end as a given
#: value and takes V there instead; segment 2 takes P: each side of the knot
#: uses another unknown, and each unknown is fixed by the other side's row.
CROSSED = """
[[table]]
name = "crossed"
[[table.segment]]
degree = 3
start = ["P"]
interior = [{ at = "1/2", order = "P" }, { at = "1/2", order = "A" }]
[[table.segment]]
degree = 3
end = ["P", "V", "A"]
[[table.knot]]
at = 1
continuous = ["P", "V"]
"""


def _exact_dense(table, durations, values):
    """Normalised coefficients of one phase from the dense system of spec.coupled_matrix."""
    rows, _ = coupled_matrix(table, durations)
    rhs = [Fraction(v) * durations[i] ** c.order
           for i, segment in enumerate(table.segments)
           for c, v in zip(segment.constraints, values[i], strict=True)]
    rhs += [Fraction(0)] * (len(rows) - len(rhs))
    solution = sp.Matrix(rows).LUsolve(sp.Matrix(rhs))
    return [sp.Rational(x) for x in solution]


def _closed_form(phase, table, durations, values):
    """The same coefficients from the derived closed forms, exactly (normalised)."""
    point = {}
    for i, d in enumerate(durations):
        point[phase.durations[i]] = sp.Rational(d)
        point[phase.reciprocals[i]] = 1 / sp.Rational(d)
    for symbols, vs in zip(phase.values, values, strict=True):
        point.update({s: sp.Rational(v) for s, v in zip(symbols, vs, strict=True)})
    return [e.xreplace(point) * sp.Rational(durations[i]) ** j
            for i, coefficients in enumerate(phase.coefficients)
            for j, e in enumerate(coefficients)]


@pytest.mark.parametrize("name", ["434-c", "545-c", "656-c", "cubic-c2", "crossed"])
def test_structured_closed_form_equals_the_dense_system_exactly(name):
    tables = {t.name: t for t in parse_tables(CROSSED, "test")}
    table = tables[name] if name in tables else pspb_codegen.table(name)
    phase = derive_coefficients(table).phase
    rng = random.Random(name)
    for _ in range(3):
        durations = [Fraction(rng.randint(1, 40), rng.randint(1, 40)) for _ in table.segments]
        values = [[Fraction(rng.randint(-99, 99), rng.randint(1, 9)) for _ in s.constraints]
                  for s in table.segments]
        assert _closed_form(phase, table, durations, values) == \
            _exact_dense(table, durations, values)


def test_every_coefficient_reads_only_inputs_and_durations():
    """One level: no intermediate unknown is computed in floating point first."""
    for name in ("545-c", "656-c"):
        derived = derive_coefficients(pspb_codegen.table(name))
        allowed = {b.symbol for b in derived.bindings} | set(derived.phase.durations)
        for coefficients in derived.phase.coefficients:
            for e in coefficients:
                assert e.free_symbols <= allowed, (name, e.free_symbols - allowed)


def test_the_evaluator_is_sympys_horner_form():
    for degree in range(13):
        poly = sp.Add(*(c * LOCAL_TIME**j for j, c in enumerate(coefficient_symbols(degree))))
        expected = tuple(sp.horner(sp.diff(poly, LOCAL_TIME, r), wrt=LOCAL_TIME)
                         if r <= degree else sp.S.Zero for r in range(EVALUATED_ORDERS))
        assert derive_evaluator(degree) == expected, degree
