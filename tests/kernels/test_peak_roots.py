"""The package's peaks (``peak_roots.piecewise_peaks``) and every module's ``peaks``: the same code.

The generated modules copy ``peak_roots.py``'s marked block verbatim; the
package's report, limits and fit call ``piecewise_peaks``.  Both must give
the same numbers bit for bit, and both must be right: the values are also
checked against an independent route (numpy's polynomial roots on each
segment, in plain float arithmetic).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pspb_codegen.compiler.targets.numba import shared_block
from pspb_codegen.kernels.peak_roots import piecewise_peaks


def _random_cycle(kernel, rng):
    n_knots = 2 * kernel.N_SEGMENTS + 1
    knots = np.cumsum(rng.uniform(0.05, 0.4, n_knots))
    coeffs = rng.normal(0.0, 10.0, (n_knots - 1, kernel.MAX_DEGREE + 1))
    return coeffs, knots


def _independent_peaks(coeffs, knots):
    # Candidates: both ends of each segment and the real roots of derivative
    # r + 1 inside it (numpy.roots); the extreme of the polynomial there.
    out = np.empty((4, 2))
    for r in range(4):
        values = []
        for i in range(len(knots) - 1):
            p = np.polynomial.Polynomial(coeffs[i]).deriv(r) if r else np.polynomial.Polynomial(
                coeffs[i])
            duration = knots[i + 1] - knots[i]
            candidates = [0.0, duration]
            slope = p.deriv()
            if slope.degree() > 0:
                roots = slope.roots()
                candidates += [x.real for x in roots
                               if abs(x.imag) < 1e-9 and 0.0 < x.real < duration]
            values += [p(x) for x in candidates]
        out[r] = min(values), max(values)
    return out


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**32 - 1))
def test_the_package_and_every_module_give_the_same_peaks(seed, kernels, all_tables):
    rng = np.random.default_rng(seed)
    for name in all_tables:
        kernel = kernels[name]
        coeffs, knots = _random_cycle(kernel, rng)
        ours = piecewise_peaks(coeffs, knots)
        assert np.array_equal(ours, kernel.peaks(coeffs, knots)), name
        expected = _independent_peaks(coeffs, knots)
        for r in range(4):
            scale = np.abs(expected[r]).max()
            np.testing.assert_allclose(ours[r], expected[r], rtol=0, atol=1e-9 * scale,
                                       err_msg=f"{name}, derivative {r}")


def test_many_trajectories_at_once_equal_one_by_one(kernels):
    kernel = kernels["656-1"]
    rng = np.random.default_rng(3)
    cycles = [_random_cycle(kernel, rng) for _ in range(5)]
    coeffs_b = np.stack([c for c, _ in cycles])
    knots_b = np.stack([k for _, k in cycles])
    many = piecewise_peaks(coeffs_b, knots_b)
    assert many.shape == (5, 4, 2)
    for s, (coeffs, knots) in enumerate(cycles):
        assert np.array_equal(many[s], kernel.peaks(coeffs, knots))


@pytest.mark.parametrize(("coeffs", "knots", "message"), [
    (np.zeros((2, 5)), np.array([0.0, 1.0]), "do not fit"),
    (np.zeros(5), np.float64(1.0), "do not fit"),
    (np.full((1, 5), np.nan), np.array([0.0, 1.0]), "must be finite"),
    (np.zeros((1, 5)), np.array([1.0, 0.0]), "increasing"),
])
def test_bad_arguments_are_refused(coeffs, knots, message):
    with pytest.raises(ValueError, match=message):
        piecewise_peaks(coeffs, knots)


def test_every_module_holds_the_shared_block_verbatim(kernels, all_tables):
    block = shared_block("kernels/peak_roots.py")
    assert "def _one_segment_peaks(" in block and "def _refine_root(" in block
    for name in all_tables:
        source = Path(kernels[name].__file__).read_text(encoding="utf-8")
        assert block in source, name
