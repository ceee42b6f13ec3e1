"""P, V, A, J of a piecewise polynomial in NumPy: the package's own evaluations.

The kernel modules' ``evaluate`` is numba code compiled per table (about 1 s
on first use, docs/performance.md); the package's analyses — a plan's samples
(:meth:`~pspb_codegen.design.planning.Plan.evaluate`), the report, ``simulate`` —
evaluate here instead, with nothing to compile.  The segment rule is the
kernels': a time on an interior knot belongs to the segment on its right, and
times outside the knots extrapolate the first and last segments.  Both agree
to rounding (tests/test_evaluation.py, which checks both against exact
rationals).
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np


def evaluate(coeffs: np.ndarray, knots: np.ndarray, t: np.ndarray) -> np.ndarray:
    """``(len(t), 4)``: P, V, A, J at the times ``t``.

    Parameters
    ----------
    coeffs : array (n_knots - 1, degree + 1)
        Row i: the coefficients of ``(t - knots[i])**j``, as a kernel's
        ``coefficients`` returns them.
    knots : array (n_knots,)
        Strictly increasing.
    t : array (n_t,)
        Any finite times.
    """
    coeffs = np.asarray(coeffs, dtype=float)
    knots = np.asarray(knots, dtype=float)
    t = np.asarray(t, dtype=float)
    segment = np.clip(np.searchsorted(knots, t, side="right") - 1, 0, len(knots) - 2)
    tau = t - knots[segment]
    rows = coeffs[segment]
    # Horner's scheme for the value and the first three Taylor coefficients
    # at tau together: after the loop v = f', a = f''/2, j = f'''/6.
    p = rows[:, -1].copy()
    v = np.zeros_like(p)
    a = np.zeros_like(p)
    j = np.zeros_like(p)
    for k in range(rows.shape[1] - 2, -1, -1):
        j = j * tau + a
        a = a * tau + v
        v = v * tau + p
        p = p * tau + rows[:, k]
    return np.stack([p, v, 2.0 * a, 6.0 * j], axis=1)


#: This evaluator in the shape of a kernel module (its ``evaluate``), for the
#: analyses that take one: ``simulate(NUMPY_EVALUATOR, coeffs, knots)`` needs
#: nothing compiled.
NUMPY_EVALUATOR = SimpleNamespace(evaluate=evaluate)
