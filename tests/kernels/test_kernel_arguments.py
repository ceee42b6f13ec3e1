"""Kernel arguments from Python: converted or refused in one line, never a new compile.

Every public entry point takes C-contiguous float64 arrays on its fast path;
lists, tuples, integer and float32 arrays, Fortran order and read-only arrays
are converted, anything else (wrong dimensions, complex or text values, a
wrong output) raises KernelArgumentError naming the argument.  The dispatcher
behind each entry keeps its one compiled signature.
"""

from __future__ import annotations

import numpy as np
import pytest

import pspb_codegen

KNOTS = np.array([0.0, 0.12, 0.48, 0.6, 0.68, 0.92, 1.0])
STATES = np.random.default_rng(11).normal(size=(7, 3))
INTERIOR = np.array([0.3, -0.2])
T = np.linspace(0.0, 1.0, 11)


@pytest.fixture(scope="module")
def kernel():
    return pspb_codegen.load("545-2")  # 3 state columns, 1 interior value per phase


def one_line_error(call, *names):
    """The KernelArgumentError of ``call``: a ValueError, one line, naming ``names``."""
    with pytest.raises(ValueError) as info:
        call()
    message = str(info.value)
    assert type(info.value).__name__ == "KernelArgumentError"
    assert "\n" not in message and "Typing" not in message and "numba" not in message
    for name in names:
        assert name in message, message
    return message


REFUSED = [
    ("scalar t", lambda k: k.trajectory(KNOTS, STATES, INTERIOR, 0.5),
     ("t: expected a 1-D array (n_t,)", "got a float", "pass [t]")),
    ("0-d t", lambda k: k.evaluate(k.coefficients(KNOTS, STATES, INTERIOR), KNOTS,
                                   np.float64(0.5)), ("t: expected a 1-D array",)),
    ("1-D states", lambda k: k.coefficients(KNOTS, STATES[:, 0], INTERIOR),
     ("states: expected a 2-D array (n_knots, >= 3)", "got a 1-D float64 array of shape (7,)")),
    ("2-D knots", lambda k: k.trajectory(KNOTS[None], STATES, INTERIOR, T),
     ("knots: expected a 1-D array (n_knots,)", "shape (1, 7)")),
    ("3-D states_b", lambda k: k.evaluate_batch(KNOTS[None], STATES, INTERIOR[None], T),
     ("states_b: expected a 3-D array (n_traj, n_knots, >= 3)",)),
    ("complex knots", lambda k: k.trajectory(KNOTS + 0j, STATES, INTERIOR, T),
     ("knots:", "complex128")),
    ("text knots", lambda k: k.coefficients(["a"] * 7, STATES, INTERIOR), ("knots:", "<U1")),
    ("ragged states", lambda k: k.coefficients(KNOTS, [[1.0, 2.0, 3.0], [1.0]], INTERIOR),
     ("states:", "not a rectangular array")),
    ("None", lambda k: k.coefficients(KNOTS, STATES, None), ("interior:", "got None")),
    ("empty lists", lambda k: k.coefficients([], [], []), ("states: expected a 2-D array",)),
    ("list empty interior", lambda k: k.coefficients(list(KNOTS), STATES.tolist(), []),
     ("interior: expected 2 values, got 0",)),
    ("float32 out", lambda k: k.trajectory_into(KNOTS, STATES, INTERIOR, T,
                                                np.empty((11, 4), np.float32)),
     ("out: expected a writeable C-contiguous 2-D float64 array (n_t, 4)", "float32")),
    ("Fortran out", lambda k: k.evaluate_batch_into(KNOTS[None], STATES[None], INTERIOR[None], T,
                                                    np.empty((4, 11, 1)).T),
     ("out:", "not C-contiguous")),
    ("list out", lambda k: k.peaks_into(k.coefficients(KNOTS, STATES, INTERIOR), KNOTS,
                                        [[0.0] * 2] * 4), ("out:", "got a list")),
    ("wrong out shape", lambda k: k.segment_peaks_into(k.coefficients(KNOTS, STATES, INTERIOR),
                                                       KNOTS, np.empty((5, 4, 2))),
     ("out: expected shape (6, 4, 2), got (5, 4, 2)",)),
    ("not finite", lambda k: k.trajectory(np.r_[KNOTS[:3], np.nan, KNOTS[4:]], STATES,
                                          INTERIOR, T), ("knots: entry 3 is not finite",)),
]


@pytest.mark.parametrize(("case", "call", "names"), REFUSED, ids=[c[0] for c in REFUSED])
def test_bad_arguments_give_one_line_naming_them(case, call, names, kernel):
    one_line_error(lambda: call(kernel), *names)


def variants(array):
    """The same values as a list, a tuple of rows, int64 (when exact), float32 (when
    exact), Fortran order, a strided view and a read-only array."""
    forms = {
        "list": array.tolist(),
        "tuple": tuple(map(tuple, array)) if array.ndim == 2 else tuple(array),
        "fortran": np.asfortranarray(array),
        "strided": np.repeat(array, 2, axis=-1)[..., ::2],
        "read-only": np.array(array),
    }
    forms["read-only"].flags.writeable = False
    if np.array_equal(array, np.round(array)):
        forms["int64"] = array.astype(np.int64)
    if np.array_equal(array, array.astype(np.float32)):
        forms["float32"] = array.astype(np.float32)
    return forms


# Values exact in float32 and as integers too, so every form holds the same numbers.
EXACT_KNOTS = np.array([0.0, 1.0, 3.0, 4.0, 6.0, 7.0, 8.0])
EXACT_STATES = np.array([[1.0, -2.0, 0.5], [0.0, 3.0, -1.0], [2.0, 0.25, 0.0], [1.0, 1.0, 1.0],
                         [-1.0, 0.0, 2.0], [0.5, -0.5, 0.0], [3.0, 2.0, 1.0]])
EXACT_INTERIOR = np.array([1.0, -2.0])
EXACT_T = np.array([0.0, 0.5, 2.0, 3.0, 5.25, 8.0])


def entry_signatures(kernel):
    """Compiled signatures of every Python entry's dispatcher (numba's own count)."""
    return {name: len(entry.call.signatures) for name, entry in vars(kernel).items()
            if name.endswith(("_entry", "_screened")) and hasattr(entry.call, "signatures")}


@pytest.mark.parametrize("which", ["knots", "states", "interior", "t"])
def test_converted_inputs_give_the_same_numbers_and_no_new_compile(which, kernel):
    args = {"knots": EXACT_KNOTS, "states": EXACT_STATES, "interior": EXACT_INTERIOR,
            "t": EXACT_T}
    expected = kernel.trajectory(*args.values())
    coeffs = kernel.coefficients(EXACT_KNOTS, EXACT_STATES, EXACT_INTERIOR)
    peaks = kernel.peaks(coeffs, EXACT_KNOTS)
    before = entry_signatures(kernel)
    assert before["_trajectory_screened"] == 1
    for form, value in variants(args[which]).items():
        changed = {**args, which: value}
        got = kernel.trajectory(*changed.values())
        np.testing.assert_array_equal(got, expected, err_msg=f"{which} as {form}")
        out = np.empty((len(EXACT_T), 4))
        assert kernel.trajectory_into(*changed.values(), out) is out
        np.testing.assert_array_equal(out, expected, err_msg=f"{which} as {form}")
        if which != "t":
            np.testing.assert_array_equal(kernel.coefficients(
                changed["knots"], changed["states"], changed["interior"]), coeffs)
        if which == "knots":
            np.testing.assert_array_equal(kernel.peaks(coeffs.tolist(), value), peaks)
        batch = kernel.evaluate_batch(*([v] for v in list(changed.values())[:3]), changed["t"])
        np.testing.assert_array_equal(batch[0], expected, err_msg=f"{which} as {form}")
    # Still one signature per dispatcher: nothing was compiled for a new dtype or layout.
    after = entry_signatures(kernel)
    assert after == {name: 1 for name in after}, after


def test_the_njit_kernels_keep_compiling_for_njit_callers(kernel):
    """The Python entries' dispatchers are fixed; njit_kernels are ordinary njit functions."""
    from numba import njit

    evaluate, coefficients = kernel.njit_kernels.evaluate, kernel.njit_kernels.coefficients

    @njit
    def strided_velocity(knots, states, interior, t):
        return evaluate(coefficients(knots, states, interior), knots, t[::2])[:, 1]

    got = strided_velocity(KNOTS, np.asfortranarray(STATES), INTERIOR, T)
    expected = kernel.trajectory(KNOTS, STATES, INTERIOR, T[::2])[:, 1]
    # To rounding: LLVM may contract to FMA differently in another caller.
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-13 * abs(expected).max())


def test_entry_points_return_their_out_and_allocate_with_numpy(kernel):
    coeffs = kernel.coefficients(KNOTS, STATES, INTERIOR)
    for name, args in [("coefficients", (KNOTS, STATES, INTERIOR)),
                       ("evaluate", (coeffs, KNOTS, T)),
                       ("trajectory", (KNOTS, STATES, INTERIOR, T)),
                       ("peaks", (coeffs, KNOTS)), ("segment_peaks", (coeffs, KNOTS)),
                       ("evaluate_batch", (KNOTS[None], STATES[None], INTERIOR[None], T)),
                       ("evaluate_batch_sum", (KNOTS[None], STATES[None], INTERIOR[None], T))]:
        result = getattr(kernel, name)(*args)
        assert result.dtype == np.float64 and result.flags.c_contiguous and result.flags.owndata
        out = np.full_like(result, np.nan)
        assert getattr(kernel, name + "_into")(*args, out) is out
        np.testing.assert_array_equal(out, result)
        jitted = getattr(kernel.njit_kernels, name)(*args)
        np.testing.assert_allclose(jitted, result, rtol=1e-13, atol=1e-13 * abs(result).max())
