"""Finite inputs, results that overflow: the Python entry points refuse them in one line.

The inputs pass every check, yet the closed forms overflow double precision: knots 1e-50 apart
(the closed forms divide by powers of the durations), states of 1e300, times far outside the
knots.  Each entry point raises its module's ``KernelArgumentError`` (a ``ValueError``)
naming itself, ``out`` and the first entry that is not finite, instead of handing back NaN or
infinity.
"""

from __future__ import annotations

import numpy as np
import pytest

import pspb_codegen

KNOTS = np.array([0.0, 0.12, 0.48, 0.6, 0.68, 0.92, 1.0])
T = np.linspace(0.0, 1.0, 101)
MESSAGE = (r"the result is not finite: out\[{index}\] = (nan|inf|-inf) \(\d+ of \d+ entries\), "
           r"though every input is; the inputs overflow double precision")


@pytest.fixture(scope="module")
def k():
    return pspb_codegen.load("656-1")


@pytest.fixture(scope="module")
def states(k):
    values = np.zeros((7, k.STATE_COLUMNS))
    values[:, 0] = [10, 5, -10, -5, 10, 25, 10]
    return values


def refused(call, name: str, index: str) -> str:
    with pytest.raises(ValueError, match=f"^{name}: " + MESSAGE.format(index=index)) as info:
        call()
    assert type(info.value).__name__ == "KernelArgumentError"  # each module's own
    assert "\n" not in str(info.value)
    return str(info.value)


@pytest.mark.parametrize("case", ["knots x 1e-50", "states x 1e300"])
def test_coefficients_and_trajectory_that_overflow(case, k, states):
    knots, values, t = ((KNOTS * 1e-50, states, T * 1e-50) if case == "knots x 1e-50"
                        else (KNOTS, states * 1e300, T))
    interior = np.empty(0)
    refused(lambda: k.coefficients(knots, values, interior), "coefficients", r"\d+, \d+")
    out = np.empty((6, k.MAX_DEGREE + 1))
    refused(lambda: k.coefficients_into(knots, values, interior, out), "coefficients",
            r"\d+, \d+")
    refused(lambda: k.trajectory(knots, values, interior, t), "trajectory", r"\d+, \d")
    samples = np.empty((101, 4))
    refused(lambda: k.trajectory_into(knots, values, interior, t, samples), "trajectory",
            r"\d+, \d")
    # converted inputs (a list) go the same way
    refused(lambda: k.trajectory(knots.tolist(), values, interior, t), "trajectory", r"\d+, \d")


def test_evaluate_and_peaks_of_finite_coefficients_that_overflow(k, states):
    coeffs = k.coefficients(KNOTS, states, np.empty(0)) * 1e290
    assert np.isfinite(coeffs).all()
    refused(lambda: k.evaluate(coeffs, KNOTS, np.array([0.5, 1e60])), "evaluate", "1, 0")
    # P(knots[1]) = 1.7e308 + 0.12 * 1e308 of the first segment overflows
    steep = np.zeros_like(coeffs)
    steep[0, :2] = 1.7e308, 1e308
    refused(lambda: k.peaks(steep, KNOTS), "peaks", r"0, 1")
    refused(lambda: k.segment_peaks(steep, KNOTS), "segment_peaks", r"0, 0, 1")


def test_batches_name_the_trajectory_whose_result_overflows(k, states):
    knots_b = np.tile(KNOTS, (5, 1))
    states_b = np.tile(states, (5, 1, 1))
    states_b[3] *= 1e300
    interior_b = np.empty((5, 0))
    refused(lambda: k.evaluate_batch(knots_b, states_b, interior_b, T), "evaluate_batch",
            r"3, \d+, \d")
    refused(lambda: k.evaluate_batch_sum(knots_b, states_b, interior_b, T),
            "evaluate_batch_sum", r"3, \d")
    # an input that is not finite is still named as an input, before any result
    states_b[1, 2, 0] = np.nan
    with pytest.raises(k.KernelArgumentError,
                       match=r"^trajectory 1: states: entry \[2, 0\] is not finite$"):
        k.evaluate_batch(knots_b, states_b, interior_b, T)


def test_results_that_fit_are_untouched_and_the_njit_kernels_unchanged(k, states):
    good = k.trajectory(KNOTS, states, np.empty(0), T)
    assert np.isfinite(good).all()
    # njit callers get the kernels as they were: no result check in compiled code
    assert not np.isfinite(k.njit_kernels.trajectory(KNOTS, states * 1e300, np.empty(0),
                                                     T)).all()
