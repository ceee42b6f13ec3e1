"""Error and smoothness metrics of a trajectory against a reference.

The functions take plain arrays: samples, or the ``coeffs``/``knots`` of the
kernel API (``coeffs[i, j]`` multiplies ``(t - knots[i])**j``).

ADE follows the paper: ``sqrt(sum e**2) / N``.  Every RMSE/ADE pair of its
Tables VIII-X has the ratio sqrt(101) ~ 10.05 for N = 101 samples, which pins
this definition; it is *not* the conventional mean absolute error, which is
reported separately as ``mae``.
"""

from __future__ import annotations

import numpy as np
from numpy.polynomial import polynomial as npoly

QUANTITIES = ("position", "velocity", "acceleration", "jerk")
UNITS = {"position": "deg", "velocity": "deg/s", "acceleration": "deg/s²", "jerk": "deg/s³"}
#: Half-width of the windows around via points (the paper's "0.01 s before and after").
WINDOW = 0.01
#: Samples across a window (the paper's 101-sample grid has only 3 in it).
WINDOW_SAMPLES = 21


def rmse(error) -> float:
    """Root mean square error."""
    e = np.asarray(error, dtype=float)
    return float(np.sqrt(np.mean(e**2)))


def ade(error) -> float:
    """The paper's "average difference error": ``sqrt(sum e**2) / N`` = RMSE / sqrt(N)."""
    e = np.asarray(error, dtype=float)
    return float(np.sqrt(np.sum(e**2)) / e.size)


def mae(error) -> float:
    """Mean absolute error (conventional; not the paper's ADE)."""
    return float(np.mean(np.abs(np.asarray(error, dtype=float))))


def max_error(error) -> float:
    """Largest absolute error."""
    return float(np.max(np.abs(np.asarray(error, dtype=float))))


def error_summary(actual, reference) -> dict[str, dict[str, float]]:
    """RMSE, ADE, MAE and max error of each column P, V, A, J.

    ``actual`` and ``reference`` are ``(n, 4)`` arrays of samples.
    """
    actual, reference = np.asarray(actual), np.asarray(reference)
    out = {}
    for r, name in enumerate(QUANTITIES):
        e = actual[:, r] - reference[:, r]
        out[name] = {"rmse": rmse(e), "ade": ade(e), "mae": mae(e), "max": max_error(e)}
    return out


def window_times(centre: float, half_width: float = WINDOW,
                 samples: int = WINDOW_SAMPLES) -> np.ndarray:
    """Evenly spaced times over ``[centre - half_width, centre + half_width]``."""
    return np.linspace(centre - half_width, centre + half_width, samples)


def _polynomial(coeffs: np.ndarray, i: int, order: int) -> np.ndarray:
    return npoly.polyder(coeffs[i], order) if order else coeffs[i]


def knot_jumps(coeffs, knots) -> np.ndarray:
    """Right limit minus left limit of P, V, A, J at each interior knot.

    Returns ``(len(knots) - 2, 4)``; computed from the coefficients, not from
    samples, so a jump is a jump and not a steep slope.
    """
    coeffs, knots = np.asarray(coeffs, dtype=float), np.asarray(knots, dtype=float)
    jumps = np.empty((len(knots) - 2, 4))
    for k in range(1, len(knots) - 1):
        duration = knots[k] - knots[k - 1]
        for r in range(4):
            left = npoly.polyval(duration, _polynomial(coeffs, k - 1, r))
            right = _polynomial(coeffs, k, r)[0]
            jumps[k - 1, r] = right - left
    return jumps


def integrated_squared_jerk(coeffs, knots) -> float:
    """``∫ J(t)**2 dt`` over ``[knots[0], knots[-1]]``, exactly per segment."""
    coeffs, knots = np.asarray(coeffs, dtype=float), np.asarray(knots, dtype=float)
    total = 0.0
    for i in range(len(knots) - 1):
        jerk = _polynomial(coeffs, i, 3)
        squared = npoly.polyint(npoly.polymul(jerk, jerk))
        total += float(npoly.polyval(knots[i + 1] - knots[i], squared))
    return total
