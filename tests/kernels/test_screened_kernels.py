"""The screened kernels behind the Python entry points.

Each Python entry calls ``_screened_NAME_into`` first: the checks of the
njit kernel ``_jit_NAME_into`` as arithmetic, 0.0 when they pass.  Only
when it refuses does the entry run the checked kernel, which raises naming
the culprit.  So the screen must refuse exactly what the checks refuse: a
screen that passes a bad input returns a wrong result without an error, one
that refuses a good input compiles and runs the checked kernel too.
"""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from conftest import REPO
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

TABLES = ("545-2", "656-c")  # interior values and 3 columns; coupled, 4 columns
NAMES = ("coefficients", "evaluate", "trajectory", "peaks", "segment_peaks")
SPOILED = (np.nan, np.inf, -np.inf)


def arguments(kernel, name, n_phases, n_t, rng):
    """Good arguments of ``NAME_into``: inputs, then out."""
    n_knots = kernel.N_SEGMENTS * n_phases + 1
    knots = np.cumsum(rng.uniform(0.1, 1.0, n_knots))
    states = rng.normal(size=(n_knots, kernel.STATE_COLUMNS))
    interior = rng.normal(size=n_phases * kernel.N_INTERIOR)
    t = rng.uniform(knots[0] - 0.5, knots[-1] + 0.5, n_t)
    coeffs = rng.normal(size=(n_knots - 1, kernel.MAX_DEGREE + 1))
    return {
        "coefficients": [knots, states, interior, np.empty((n_knots - 1, kernel.MAX_DEGREE + 1))],
        "evaluate": [coeffs, knots, t, np.empty((n_t, 4))],
        "trajectory": [knots, states, interior, t, np.empty((n_t, 4))],
        "peaks": [coeffs, knots, np.empty((4, 2))],
        "segment_peaks": [coeffs, knots, np.empty((n_knots - 1, 4, 2))],
    }[name]


def spoil(args, rng, how):
    """``args`` with one thing a check refuses (or, for "none", nothing)."""
    args = [a.copy() for a in args]
    if how == "value":
        a = args[rng.integers(len(args) - 1)]  # an input, not out
        if a.size:
            a.flat[rng.integers(a.size)] = SPOILED[rng.integers(3)]
    elif how == "order":
        knots = next(a for a in args if a.ndim == 1 and a.size > 2)
        i = rng.integers(1, knots.size)
        knots[i] = knots[i - 1] - rng.uniform(0.0, 1.0) * (rng.random() < 0.5)
    elif how == "shape":
        k = rng.integers(len(args))
        axis = rng.integers(args[k].ndim)
        args[k] = np.delete(args[k], 0, axis=axis) if args[k].shape[axis] else args[k]
    return args


def checks_refuse(kernel, name, args):
    try:
        getattr(kernel.njit_kernels, name + "_into")(*[a.copy() for a in args])
    except ValueError:
        return True
    return False


@pytest.mark.parametrize("table", TABLES)
@pytest.mark.parametrize("name", NAMES)
@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 2**32 - 1), n_phases=st.integers(1, 3), n_t=st.integers(1, 12),
       how=st.sampled_from(["none", "value", "order", "shape"]))
def test_the_screen_refuses_exactly_what_the_checks_refuse(table, name, seed, n_phases, n_t,
                                                           how, kernels):
    kernel = kernels[table]
    rng = np.random.default_rng(seed)
    args = spoil(arguments(kernel, name, n_phases, n_t, rng), rng, how)
    refused = checks_refuse(kernel, name, args)
    screened = getattr(kernel, "_" + name + "_screened").compiled()
    out = args[-1].copy()
    screen = screened(*args[:-1], out)
    if refused:
        assert screen == 1.0, how
    else:  # 0.0, or NaN for a result that is not finite (evaluate does not check coeffs)
        assert (screen == 0.0) == bool(np.isfinite(out).all()), how
        assert screen == 0.0 or np.isnan(screen), (how, screen)
    if not refused:  # the same result as the checked kernel, bit for bit
        expected = args[-1].copy()
        getattr(kernel.njit_kernels, name + "_into")(*args[:-1], expected)
        np.testing.assert_array_equal(out, expected)


def test_a_first_use_with_good_inputs_compiles_no_checked_kernel():
    # In a fresh process: the checked kernels stay uncompiled until an input is refused.
    script = """
import numpy as np, pspb_codegen
k = pspb_codegen.load("545-2")
knots = np.linspace(0.0, 1.0, 7); states = np.ones((7, 3)); interior = np.zeros(2)
t = np.linspace(0.0, 1.0, 11)
coeffs = k.coefficients(knots, states, interior)
k.coefficients_into(knots, states, interior, np.empty_like(coeffs))
k.evaluate(coeffs, knots, t); k.evaluate_into(coeffs, knots, t, np.empty((11, 4)))
k.trajectory(knots, states, interior, t)
k.trajectory_into(knots, states, interior, t, np.empty((11, 4)))
k.peaks(coeffs, knots); k.peaks_into(coeffs, knots, np.empty((4, 2)))
k.segment_peaks(coeffs, knots); k.segment_peaks_into(coeffs, knots, np.empty((6, 4, 2)))
names = ("coefficients", "evaluate", "trajectory", "peaks", "segment_peaks")
print([getattr(k, "_" + n + "_entry").call is k._not_compiled for n in names])
print([len(getattr(k, "_" + n + "_screened").call.signatures) for n in names])
try:
    k.trajectory(knots[::-1].copy(), states, interior, t)
except ValueError as error:
    print(error)
print(k._trajectory_entry.call is k._not_compiled)
"""
    result = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                            cwd=REPO, check=True)
    assert result.stdout.splitlines() == [
        str([True] * 5), str([1] * 5), "knots: not strictly increasing at entry 1", "False"]


def test_an_empty_list_is_converted_like_any_list(kernels):
    # numba cannot type an empty list at all (ValueError, not TypeError).
    kernel = kernels["656-1"]
    knots, states, t = np.linspace(0.0, 1.0, 7), np.ones((7, 4)), np.linspace(0.0, 1.0, 5)
    expected = kernel.trajectory(knots, states, np.empty(0), t)
    np.testing.assert_array_equal(kernel.trajectory(knots, states, [], t), expected)
    out = np.empty((5, 4))
    kernel.trajectory_into(knots, states, [], t, out)
    np.testing.assert_array_equal(out, expected)
    np.testing.assert_array_equal(kernel.coefficients(knots, states, []),
                                  kernel.coefficients(knots, states, np.empty(0)))
    batch = kernel.evaluate_batch(knots[None], states[None], [[]], t)
    np.testing.assert_array_equal(batch[0], expected)
    assert kernel.evaluate(kernel.coefficients(knots, states, []), knots, []).shape == (0, 4)
