"""The batch's Python entries check their inputs as strictly as the njit kernels do.

``evaluate_batch`` and friends check the shapes in NumPy and run the unchecked
parallel loop, which checks the values as it reads them (``_run_batch``); a
batch that fails either goes to the checked njit kernel.  So every batch, good
or spoiled in one place, must give what the checked kernel alone
(``njit_kernels``) gives: the same array bit for bit, or a KernelArgumentError
with the same message.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

PROPERTY = settings(max_examples=8, deadline=None,
                    suppress_health_check=[HealthCheck.function_scoped_fixture])


def spoil(kind, knots_b, states_b, interior_b, t, where):
    """One input spoiled by ``kind`` at a position chosen by ``where`` (0 <= where < 1)."""
    n_traj, n_knots = knots_b.shape
    b = int(where * n_traj)
    i = int(where * n_knots)
    if kind == "knot nan":
        knots_b[b, i] = np.nan
    elif kind == "last knot inf":  # still increasing: only the finiteness check refuses it
        knots_b[b, -1] = np.inf
    elif kind == "repeated knot":
        knots_b[b, max(i, 1)] = knots_b[b, max(i, 1) - 1]
    elif kind == "first knot after the second":
        knots_b[b, 0] = knots_b[b, 1] + 0.5
    elif kind == "state nan":
        states_b[b, i, int(where * 4) % states_b.shape[2]] = np.nan
    elif kind == "state inf in an unused column":  # not checked, not used: fine
        states_b = np.concatenate([states_b, np.zeros((*states_b.shape[:2], 1))], axis=2)
        states_b[b, i, -1] = np.inf
    elif kind == "interior inf" and interior_b.shape[1]:
        interior_b[b, int(where * interior_b.shape[1])] = -np.inf
    elif kind == "t nan":
        t[int(where * len(t))] = np.nan
    elif kind == "huge but finite":  # sums of these would overflow; x - x does not
        states_b[b] = 1e308
    elif kind == "one knot too many":
        knots_b = np.concatenate([knots_b, knots_b[:, -1:] + 1.0], axis=1)
    elif kind == "states one row short":
        states_b = states_b[:, :-1].copy()
    elif kind == "states one column short":
        states_b = states_b[:, :, :-1].copy()
    elif kind == "interior one value long":
        interior_b = np.concatenate([interior_b, np.zeros((n_traj, 1))], axis=1)
    elif kind == "states of one trajectory less":
        states_b = states_b[1:].copy()
    return knots_b, states_b, interior_b, t


KINDS = ["none", "knot nan", "last knot inf", "repeated knot", "first knot after the second",
         "state nan", "state inf in an unused column", "interior inf", "t nan", "huge but finite",
         "one knot too many", "states one row short", "states one column short",
         "interior one value long", "states of one trajectory less"]


#: Spoils of one trajectory's values (the others are of shapes or of the shared times).
VALUE_SPOILS = {"knot nan", "last knot inf", "repeated knot", "first knot after the second",
                "state nan", "interior inf"}


def outcome(call):
    try:
        return "ok", call()
    except ValueError as error:
        return "refused", str(error)


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("table", ["545-2", "656-1"])
@pytest.mark.parametrize("entry", ["evaluate_batch", "evaluate_batch_sum"])
@PROPERTY
@given(n_traj=st.integers(1, 6), where=st.floats(0, 0.999))
def test_the_python_entries_give_what_the_checked_kernel_gives(kernels, table, n_traj, kind,
                                                                  where, entry):
    kernel = kernels[table]
    rng = np.random.default_rng(n_traj)
    knots_b = np.cumsum(rng.uniform(0.1, 0.3, (n_traj, 2 * kernel.N_SEGMENTS + 1)), axis=1)
    states_b = rng.normal(size=(n_traj, knots_b.shape[1], kernel.STATE_COLUMNS))
    interior_b = rng.normal(size=(n_traj, 2 * kernel.N_INTERIOR))
    t = np.linspace(knots_b.min(), knots_b.max(), 7)
    inputs = spoil(kind, knots_b, states_b, interior_b, t, where)

    python = outcome(lambda: getattr(kernel, entry)(*inputs))
    checked = outcome(lambda: getattr(kernel.njit_kernels, entry)(*inputs))
    if kind == "huge but finite" and checked[0] == "ok" and not np.isfinite(checked[1]).all():
        # The inputs pass, the result overflows: the Python entries refuse it, naming the
        # first trajectory whose result is not finite; the njit kernels return it.
        first = int(np.argwhere(~np.isfinite(checked[1]))[0][0])
        assert python[0] == "refused" and python[1].startswith(
            f"{entry}: the result is not finite: out[{first}, "), python
        return
    assert python[0] == checked[0], (kind, python, checked)
    if python[0] == "ok":
        np.testing.assert_array_equal(python[1], checked[1])
        shape = (n_traj, len(t), 4) if entry == "evaluate_batch" else (n_traj, 4)
        into = outcome(lambda: getattr(kernel, entry + "_into")(*inputs, np.empty(shape)))
        np.testing.assert_array_equal(into[1], checked[1])
    elif kind in VALUE_SPOILS:
        # The Python entries find the culprit's trajectory (the njit kernels do not say).
        assert python[1] == f"trajectory {int(where * n_traj)}: {checked[1]}"
    else:
        assert python[1] == checked[1]
    if kind in ("none", "state inf in an unused column", "huge but finite"):
        assert python[0] == "ok", (kind, python)  # huge: when the result stays finite


@pytest.mark.parametrize("entry, shape", [("evaluate_batch_into", (2, 7, 3)),
                                          ("evaluate_batch_sum_into", (3, 4))])
def test_a_wrong_out_is_refused_by_name(kernels, entry, shape):
    kernel = kernels["656-1"]
    knots_b = np.tile(np.linspace(0.0, 1.0, 7), (2, 1))
    with pytest.raises(ValueError, match=r"out: expected shape \(2, "):
        getattr(kernel, entry)(knots_b, np.zeros((2, 7, 4)), np.zeros((2, 0)),
                               np.linspace(0, 1, 7), np.zeros(shape))
