"""to_ppoly: the kernels' coefficients as a SciPy PPoly (no C compiler involved)."""

from __future__ import annotations

import numpy as np
import pytest
from reference import evaluation_scale, random_inputs

import pspb_codegen
from pspb_codegen import to_ppoly

TABLES = [*pspb_codegen.tables(), "767-s", "odd_interior", "snap8"]


@pytest.mark.parametrize("name", TABLES)
def test_to_ppoly_round_trip(name, kernels, all_tables):
    table, kernel = all_tables[name], kernels[name]
    knots, states, interior = random_inputs(table, np.random.default_rng(11))
    coeffs = kernel.coefficients(knots, states, interior)
    poly = to_ppoly(coeffs, knots)
    t = np.concatenate([knots, np.random.default_rng(12).uniform(knots[0] - 1, knots[-1] + 1,
                                                                 50)])
    expected = kernel.evaluate(coeffs, knots, t)
    scale = evaluation_scale(coeffs, knots, t)
    for r in range(4):
        assert (np.abs(poly(t, nu=r) - expected[:, r]) <= 1e-12 * scale[:, r]).all(), r
    assert (np.abs(poly.derivative(2)(t) - expected[:, 2]) <= 1e-12 * scale[:, 2]).all()
    np.testing.assert_array_equal(poly.x, knots)
    # Back from SciPy's layout to the kernels' layout, exactly.
    np.testing.assert_array_equal(poly.c[::-1].T, coeffs)


def test_to_ppoly_rejects_mismatched_shapes():
    with pytest.raises(ValueError, match="coeffs must have shape"):
        to_ppoly(np.zeros((3, 4)), np.array([0.0, 1.0, 2.0]))
