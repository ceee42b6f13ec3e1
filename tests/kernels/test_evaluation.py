"""The package's NumPy evaluator against exact rationals and every kernel module's evaluate.

``pspb_codegen.kernels.evaluation.evaluate`` is what plans, the report and
``simulate`` sample trajectories with; the kernels' ``evaluate`` is what users
call.  Both must give the exact value of each segment's polynomial (computed
here with Fractions, segment chosen by the documented rule) to a few ulps of
the sum of its terms, and so agree with each other.
"""

from __future__ import annotations

from fractions import Fraction

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from reference import derivative_exact, evaluation_scale

import pspb_codegen
from pspb_codegen.kernels import evaluation

PROPERTY = settings(max_examples=30, deadline=None,
                    suppress_health_check=[HealthCheck.function_scoped_fixture])


def exact(coeffs, knots, t):
    """P, V, A, J with Fractions; the segment of t by the rule of docs/kernels.md."""
    out = np.empty((len(t), 4))
    for s, time in enumerate(t):
        inside = [i for i in range(len(knots) - 1) if knots[i] <= time < knots[i + 1]]
        i = inside[0] if inside else (0 if time < knots[0] else len(knots) - 2)
        tau = Fraction(float(time)) - Fraction(float(knots[i]))
        for r in range(4):
            out[s, r] = float(derivative_exact(coeffs[i], tau, r))
    return out


@PROPERTY
@given(table=st.sampled_from(pspb_codegen.tables()), seed=st.integers(0, 2**32 - 1),
       scale=st.floats(-2, 2))
def test_the_numpy_evaluator_is_exact_and_agrees_with_the_kernel(kernels, table, seed, scale):
    kernel = kernels[table]
    rng = np.random.default_rng(seed)
    n = 2 * kernel.N_SEGMENTS + 1
    knots = np.cumsum(np.concatenate([[rng.uniform(-1, 1)], rng.uniform(0.2, 1.0, n - 1)]))
    knots *= 10.0 ** scale
    coeffs = rng.normal(size=(n - 1, kernel.MAX_DEGREE + 1)) * 10.0 ** rng.uniform(-3, 3)
    # Inside, on every knot, one ulp either side of it, and outside on both ends.
    t = np.concatenate([np.linspace(knots[0] - 0.3 * (knots[-1] - knots[0]),
                                    knots[-1] + 0.3 * (knots[-1] - knots[0]), 41),
                        knots, np.nextafter(knots, -np.inf), np.nextafter(knots, np.inf)])
    expected = exact(coeffs, knots, t)
    tolerance = 1e-13 * evaluation_scale(coeffs, knots, t) + 1e-300
    ours = evaluation.evaluate(coeffs, knots, t)
    theirs = kernel.evaluate(coeffs, knots, t)
    assert (np.abs(ours - expected) <= tolerance).all()
    assert (np.abs(theirs - expected) <= tolerance).all()


@pytest.mark.parametrize("knot", [1, 2, 3])
def test_a_time_on_a_knot_takes_the_segment_on_its_right(knot):
    knots = np.array([0.0, 1.0, 2.0, 3.0, 4.0])
    coeffs = np.zeros((4, 2))
    coeffs[:, 0] = [10.0, 20.0, 30.0, 40.0]  # constant value per segment
    assert evaluation.evaluate(coeffs, knots, [float(knot)])[0, 0] == 10.0 * (knot + 1)
    assert evaluation.evaluate(coeffs, knots, [4.0])[0, 0] == 40.0  # the last knot: last segment
