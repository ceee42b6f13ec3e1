"""Slow, independent references for the generated kernels.

Nothing here uses the SymPy derivation: the constraint systems are set up
again in *physical* local time ``tau = t - t_i`` from the table's constraint
list and solved with exact rational Gaussian elimination (Fractions) or with
``numpy.linalg.solve``.
"""

from __future__ import annotations

import math
from fractions import Fraction
from math import factorial

import numpy as np
from numpy.polynomial import Polynomial

from pspb_codegen import ConstraintTable, Segment


def falling(j: int, r: int) -> int:
    """``j! / (j - r)!``: the factor of ``d^r/dtau^r tau**j``."""
    return factorial(j) // factorial(j - r) if j >= r else 0


def segment_values(table: ConstraintTable, states, interior, n_phases: int):
    """Constraint values of every segment, in constraint order, as floats.

    Mirrors the documented layout: start/end values come from the rows of
    the segment's two knots, interior values from ``interior`` in (phase,
    segment, constraint) order.
    """
    values = []
    position = 0
    for phase in range(n_phases):
        for offset, segment in enumerate(table.segments):
            row = phase * len(table.segments) + offset
            ys = []
            for c in segment.constraints:
                if c.kind == "start":
                    ys.append(float(states[row, c.order]))
                elif c.kind == "end":
                    ys.append(float(states[row + 1, c.order]))
                else:
                    ys.append(float(interior[position]))
                    position += 1
            values.append(ys)
    return values


def physical_row(segment: Segment, k: int, duration):
    c = segment.constraints[k]
    tau = c.at * duration
    return [falling(j, c.order) * tau ** (j - c.order) if j >= c.order else 0 * duration
            for j in range(segment.degree + 1)]


def solve_exact(segment: Segment, duration: Fraction, values: list[Fraction]) -> list[Fraction]:
    """Coefficients of ``tau**j`` by exact Gauss-Jordan elimination."""
    n = segment.degree + 1
    rows = [[*physical_row(segment, k, duration), values[k]] for k in range(n)]
    for col in range(n):
        pivot = next(r for r in range(col, n) if rows[r][col] != 0)
        rows[col], rows[pivot] = rows[pivot], rows[col]
        for r in range(n):
            if r != col and rows[r][col] != 0:
                factor = rows[r][col] / rows[col][col]
                rows[r] = [a - factor * b for a, b in zip(rows[r], rows[col], strict=True)]
    return [rows[j][n] / rows[j][j] for j in range(n)]


def solve_numpy(segment: Segment, duration: float, values: list[float]) -> np.ndarray:
    """Coefficients of ``tau**j`` by ``numpy.linalg.solve`` in physical time."""
    matrix = np.array([physical_row(segment, k, float(duration))
                       for k in range(segment.degree + 1)], dtype=float)
    return np.linalg.solve(matrix, np.asarray(values, dtype=float))


def derivative_exact(coeffs, tau: Fraction, order: int) -> Fraction:
    """Exact ``d^order/dtau^order`` of ``sum_j coeffs[j] tau**j`` at ``tau``."""
    return sum((Fraction(float(a)) * falling(j, order) * tau ** (j - order)
                for j, a in enumerate(coeffs) if j >= order), Fraction(0))


def natural_scale(segment: Segment, duration: float, values) -> float:
    """``max_k |y_k| T**r_k``: the size of the normalised right-hand side.

    Errors are judged relative to this, in normalised time: a residual of
    derivative ``r`` is multiplied by ``T**r`` before comparison.  Plain
    relative errors would be meaningless for a position built from a jerk of
    1 over a 1000 s segment (a term of 1e9).
    """
    return max(abs(y) * duration ** c.order
               for c, y in zip(segment.constraints, values, strict=True)) or 1.0


RAD = math.pi / 180


def reference_solution(plan, model, controller, x0, w0, method="DOP853", rtol=1e-12,
                       atol=1e-14):
    """SciPy's solve_ivp on the hip equations, restarted at every knot.

    The right-hand side is written out again here from docs/dynamics.md, and
    the desired trajectory is evaluated from the coefficients with numpy.
    Returns the state (angle, velocity) at the end of the cycle, in rad.
    """
    from scipy.integrate import solve_ivp

    coeffs, knots = plan.coefficients, plan.knots
    believed = controller.believed or model
    inertia = model.thigh_mass * ((model.thigh_gyration_ratio * model.thigh_length) ** 2
                                  + model.thigh_com**2)
    # Default gains as docs/dynamics.md gives them, not read from the product.
    default = (400 * inertia, 40 * inertia) if controller.mode == "pd" else (400.0, 40.0)
    kp = controller.kp if controller.kp is not None else default[0]
    kd = controller.kd if controller.kd is not None else default[1]
    mgc = model.thigh_mass * model.gravity * model.thigh_com
    b_inertia = believed.thigh_mass * ((believed.thigh_gyration_ratio * believed.thigh_length)
                                       ** 2 + believed.thigh_com**2)
    b_mgc = believed.thigh_mass * believed.gravity * believed.thigh_com

    def rhs(t, y, segment):
        x, w = y
        # Evaluate the segment's own polynomial, also at its right end.
        tau_local = t - knots[segment]
        poly = np.polynomial.Polynomial(coeffs[segment])
        p, v, a = (poly(tau_local) * RAD, poly.deriv(1)(tau_local) * RAD,
                   poly.deriv(2)(tau_local) * RAD)
        if controller.mode == "computed-torque":
            torque = (b_inertia * (a + kd * (v - w) + kp * (p - x)) + b_mgc * math.sin(x)
                      + believed.damping * w)
        else:
            torque = kp * (p - x) + kd * (v - w)
        return [w, (torque - mgc * math.sin(x) - model.damping * w) / inertia]

    y = np.array([x0, w0])
    for segment in range(len(knots) - 1):
        sol = solve_ivp(rhs, (knots[segment], knots[segment + 1]), y, method=method,
                        rtol=rtol, atol=atol, args=(segment,))
        y = sol.y[:, -1]
    return y


def evaluation_scale(coeffs, knots, t) -> np.ndarray:
    """``(len(t), 4)``: the sum of |terms| of P, V, A, J at each time.

    Two correct evaluations of a polynomial (with or without FMA, Horner or
    not) may differ by a few ulps of this sum, not of the result, which can
    be far smaller after cancellation (a 1000 s segment has terms of 1e9).
    """
    coeffs, knots, t = np.asarray(coeffs), np.asarray(knots), np.asarray(t)
    segment = np.clip(np.searchsorted(knots, t, side="right") - 1, 0, len(knots) - 2)
    tau = np.abs(t - knots[segment])
    scale = np.zeros((len(t), 4))
    for r in range(4):
        for j in range(r, coeffs.shape[1]):
            scale[:, r] += np.abs(coeffs[segment, j]) * falling(j, r) * tau ** (j - r)
    return scale


def solve_coupled_dense(table: ConstraintTable, knots, states, interior) -> np.ndarray:
    """Coefficients of a continuity-coupled table by one dense solve per phase.

    Physical local time, every segment's coefficients unknown at once; rows:
    the given constraints, then ``p_i^(r)(T_i) - p_(i+1)^(r)(0) = 0`` for each
    continuous order.  Independent of the SymPy derivation.
    """
    n = len(table.segments)
    phases = (len(knots) - 1) // n
    values = segment_values(table, states, interior, phases)
    width = sum(s.degree + 1 for s in table.segments)
    offsets = [sum(s.degree + 1 for s in table.segments[:i]) for i in range(n)]
    max_degree = table.max_degree
    out = np.zeros((len(knots) - 1, max_degree + 1))
    for phase in range(phases):
        base = phase * n
        durations = np.diff(knots[base:base + n + 1])
        rows, rhs = [], []
        for i, segment in enumerate(table.segments):
            for k, _c in enumerate(segment.constraints):
                row = np.zeros(width)
                row[offsets[i]:offsets[i] + segment.degree + 1] = physical_row(
                    segment, k, float(durations[i]))
                rows.append(row)
                rhs.append(values[base + i][k])
        for coupling in table.couplings:
            i = coupling.knot - 1
            left = table.segments[i]
            for r in coupling.orders:
                row = np.zeros(width)
                for j in range(r, left.degree + 1):
                    row[offsets[i] + j] = falling(j, r) * durations[i] ** (j - r)
                row[offsets[i + 1] + r] -= falling(r, r)
                rows.append(row)
                rhs.append(0.0)
        solution = np.linalg.solve(np.array(rows), np.array(rhs))
        for i, segment in enumerate(table.segments):
            size = segment.degree + 1
            out[base + i, :size] = solution[offsets[i]:offsets[i] + size]
    return out


def random_inputs(table, rng, n_phases=2):
    """Knots (durations 1e-3 .. 1e3 s), states and interior values of ``n_phases`` phases."""
    n = n_phases * len(table.segments)
    knots = rng.uniform(-5, 5) + np.concatenate([[0.0], np.cumsum(10 ** rng.uniform(-3, 3, n))])
    states = np.ascontiguousarray(rng.normal(size=(n + 1, table.state_columns + 1)) * 5)
    interior = rng.normal(size=n_phases * table.interior_per_phase)
    return knots, states, interior


# Peaks: the extrema of P, V, A, J per segment, two routes sharing no code
# with the kernels' root isolation (tests/kernels/test_peaks.py).

def normalised(row, duration: float):
    """The segment's polynomial in s = tau / T (numpy's Polynomial)."""
    return Polynomial(np.asarray(row) * duration ** np.arange(len(row)))


def reference_segment_peaks(coeffs, knots):
    """(n, 4, 2) from numpy's roots of derivative r + 1, plus both segment ends."""
    out = np.empty((len(knots) - 1, 4, 2))
    for i in range(len(knots) - 1):
        duration = knots[i + 1] - knots[i]
        poly = normalised(coeffs[i], duration)
        for r in range(4):
            derivative = poly.deriv(r)
            candidates = np.concatenate([[0.0, 1.0],
                                         np.clip(derivative.deriv().roots().real, 0.0, 1.0)])
            values = derivative(candidates) / duration**r
            out[i, r] = values.min(), values.max()
    return out


def exact_segment_peaks(coeffs, knots):
    """(n, 4, 2) by exact real-root isolation (SymPy) on the rationals of the inputs."""
    import sympy as sp  # slow to import; only this reference needs it

    tau = sp.Symbol("tau")
    out = np.empty((len(knots) - 1, 4, 2))
    for i in range(len(knots) - 1):
        duration = sp.Rational(Fraction(knots[i + 1]) - Fraction(knots[i]))
        poly = sp.Poly(sum(sp.Rational(Fraction(c)) * tau**j for j, c in enumerate(coeffs[i])),
                       tau, domain=sp.QQ)
        for r in range(4):
            derivative = poly.diff((tau, r)) if r else poly
            points = [sp.S.Zero, duration]
            slope = derivative.diff(tau)
            if slope.degree() > 0:
                for (a, b), _ in slope.intervals(inf=0, sup=duration,
                                                 eps=duration / sp.Integer(10) ** 25):
                    points.append((a + b) / 2)
            values = [float(derivative.eval(x)) for x in points]
            out[i, r] = min(values), max(values)
    return out


def peak_evaluation_scale(coeffs, knots):
    """(4,): the largest sum of |terms| of each derivative on any segment.

    Any floating-point evaluation of a polynomial in the monomial basis may
    be off by a few ulps of this sum (not of the value): the rounding floor
    of every comparison of peaks.
    """
    scale = np.zeros(4)
    for i in range(len(knots) - 1):
        terms = Polynomial(np.abs(normalised(coeffs[i], knots[i + 1] - knots[i]).coef))
        for r in range(4):
            scale[r] = max(scale[r], terms.deriv(r)(1.0) / (knots[i + 1] - knots[i]) ** r)
    return scale
