"""Accuracy of the coupled presets' kernels at extreme duration ratios.

Run: ``python benchmarks/coupled_accuracy.py [CASES]``.  For each coupled preset, CASES
(default 60) random two-phase inputs with every segment duration drawn independently
from 1e-3 to 1e3 s (adjacent ratios up to 1e6), physically scaled states; the largest
error of the normalised coefficients ``a_j T**j``, relative to their largest magnitude,
of the generated kernel and of a dense ``numpy.linalg.solve`` of the full system, both
against the exact solution (rational arithmetic on the same binary inputs).
"""

from __future__ import annotations

import sys
from fractions import Fraction
from pathlib import Path

import numpy as np
import sympy as sp

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))

from reference import segment_values, solve_coupled_dense

import pspb_codegen
from pspb_codegen.spec.model import coupled_matrix


def exact_normalised(table, knots, states, interior) -> np.ndarray:
    """Normalised coefficients ``a_j T**j`` of every segment, solved on rationals."""
    n = len(table.segments)
    phases = (len(knots) - 1) // n
    values = segment_values(table, states, interior, phases)
    out = np.zeros((len(knots) - 1, table.max_degree + 1))
    for phase in range(phases):
        base = phase * n
        durations = [Fraction(knots[base + i + 1]) - Fraction(knots[base + i])
                     for i in range(n)]
        rows, _ = coupled_matrix(table, durations)
        rhs = [Fraction(values[base + i][k]) * durations[i] ** c.order
               for i, s in enumerate(table.segments) for k, c in enumerate(s.constraints)]
        rhs += [Fraction(0)] * (len(rows) - len(rhs))
        solution = sp.Matrix(rows).LUsolve(sp.Matrix(rhs))
        offset = 0
        for i, s in enumerate(table.segments):
            out[base + i, :s.degree + 1] = [float(x) for x in
                                            solution[offset:offset + s.degree + 1]]
            offset += s.degree + 1
    return out


def main(cases: int) -> None:
    print("| table | kernel vs exact | dense numpy solve vs exact |")
    print("| --- | ---: | ---: |")
    for name in ("434-c", "545-c", "656-c", "cubic-c2"):
        table, kernel = pspb_codegen.table(name), pspb_codegen.load(name)
        rng = np.random.default_rng(1)
        n = 2 * len(table.segments)
        worst = {"kernel": 0.0, "dense": 0.0}
        for _ in range(cases):
            durations = 10 ** rng.uniform(-3, 3, size=n)
            knots = np.concatenate([[0.0], np.cumsum(durations)])
            typical = np.array([10.0 / durations[0] ** r for r in range(table.state_columns)])
            states = rng.normal(size=(n + 1, table.state_columns)) * typical
            interior = rng.normal(size=2 * table.interior_per_phase) * 10
            exact = exact_normalised(table, knots, states, interior)
            powers = np.diff(knots)[:, None] ** np.arange(table.max_degree + 1)
            for route, coeffs in (("kernel", kernel.coefficients(knots, states, interior)),
                                  ("dense", solve_coupled_dense(table, knots, states, interior))):
                error = np.abs(coeffs * powers - exact).max() / np.abs(exact).max()
                worst[route] = max(worst[route], error)
        print(f"| `{name}` | {worst['kernel']:.1e} | {worst['dense']:.1e} |")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 60)
