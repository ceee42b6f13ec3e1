"""Nelder–Mead in a box, step for step as SciPy's ``minimize(method="Nelder-Mead", bounds=...)``.

The fit polishes the best knots its evolution found with Nelder–Mead
(:mod:`.fit_search`, :mod:`.periodic`).  That was the only use of
``scipy.optimize`` left on a fit's path, and importing it took 0.13–0.34 s in
every process that fits (``report --fit``'s workers each paid it).  This is
the same algorithm, written out: the standard coefficients (reflection 1,
expansion 2, contraction ½, shrink ½), the initial simplex ``x0`` with each
coordinate in turn scaled by 1.05 (0.00025 where it is zero), every vertex
clipped into the box (reflected off an upper bound first), the same
tie-breaking sort, the same stop (the vertices within ``xatol`` of the best
and their values within ``fatol``, or ``maxfev`` evaluations, counted as SciPy
counts them).  ``tests/design/test_simplex.py`` checks it against SciPy's,
result for result.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

REFLECT, EXPAND, CONTRACT, SHRINK = 1.0, 2.0, 0.5, 0.5
#: Initial simplex: a coordinate times 1 + NONZERO_STEP, or ZERO_STEP where it is zero.
NONZERO_STEP, ZERO_STEP = 0.05, 0.00025


@dataclass(frozen=True)
class Polished:
    """What :func:`nelder_mead` found: the best vertex, its value, the evaluations made."""

    x: np.ndarray
    fun: float
    evaluations: int


class _EvaluationsSpentError(Exception):
    """Raised by the counted objective when ``maxfev`` evaluations are spent."""


def nelder_mead(objective: Callable[[np.ndarray], float], x0: np.ndarray, lower: np.ndarray,
                upper: np.ndarray, *, xatol: float, fatol: float, maxfev: int) -> Polished:
    """Minimise ``objective`` from ``x0`` in the box ``[lower, upper]``.

    Parameters
    ----------
    objective : callable
        ``objective(x)`` of an ``(N,)`` point (given a copy), a float.
    x0 : ndarray
        ``(N,)`` start, clipped into the box.
    lower, upper : ndarray
        ``(N,)`` bounds.
    xatol, fatol : float
        Stop once every vertex is within ``xatol`` of the best, coordinate by
        coordinate, and every value within ``fatol`` of the best's.
    maxfev : int
        Evaluations at most.

    Returns
    -------
    Polished
    """
    count = [0]

    def f(x: np.ndarray) -> float:
        if count[0] >= maxfev:
            raise _EvaluationsSpentError
        count[0] += 1
        return float(objective(np.copy(x)))

    x0 = np.clip(np.asarray(x0, dtype=float).ravel(), lower, upper)
    n = len(x0)
    simplex = np.empty((n + 1, n))
    simplex[0] = x0
    for k in range(n):
        y = x0.copy()
        y[k] = (1 + NONZERO_STEP) * y[k] if y[k] != 0 else ZERO_STEP
        simplex[k + 1] = y
    simplex = np.clip(np.where(simplex > upper, 2 * upper - simplex, simplex), lower, upper)
    values = np.full(n + 1, np.inf)
    try:
        for k in range(n + 1):
            values[k] = f(simplex[k])
    except _EvaluationsSpentError:
        pass
    simplex, values = _sorted(simplex, values)
    iterations = 1
    # SciPy's own loop bound: maxiter defaults to infinity once maxfev is given.
    while count[0] < maxfev:
        try:
            # inf − inf (vertices the penalised polish walls off) is NaN: not converged, as in
            # SciPy, which warns about it; said nothing here.
            with np.errstate(invalid="ignore"):
                spread = np.max(np.abs(values[0] - values[1:]))
            if np.max(np.abs(simplex[1:] - simplex[0])) <= xatol and spread <= fatol:
                break
            _step(f, simplex, values, lower, upper)
            iterations += 1
        except _EvaluationsSpentError:
            pass
        simplex, values = _sorted(simplex, values)
    return Polished(simplex[0], float(np.min(values)), count[0])


def _step(f, simplex: np.ndarray, values: np.ndarray, lower: np.ndarray,
          upper: np.ndarray) -> None:
    """One iteration on the sorted ``simplex`` (its worst vertex replaced, or all shrunk)."""
    n = simplex.shape[1]
    centroid = np.add.reduce(simplex[:-1], 0) / n
    worst = simplex[-1]
    reflected = np.clip((1 + REFLECT) * centroid - REFLECT * worst, lower, upper)
    f_reflected = f(reflected)
    if f_reflected < values[0]:
        expanded = np.clip((1 + REFLECT * EXPAND) * centroid - REFLECT * EXPAND * worst,
                           lower, upper)
        f_expanded = f(expanded)
        if f_expanded < f_reflected:
            simplex[-1], values[-1] = expanded, f_expanded
        else:
            simplex[-1], values[-1] = reflected, f_reflected
        return
    if f_reflected < values[-2]:
        simplex[-1], values[-1] = reflected, f_reflected
        return
    if f_reflected < values[-1]:  # outside contraction
        point = np.clip((1 + CONTRACT * REFLECT) * centroid - CONTRACT * REFLECT * worst,
                        lower, upper)
        f_point = f(point)
        accepted = f_point <= f_reflected
    else:  # inside contraction
        point = np.clip((1 - CONTRACT) * centroid + CONTRACT * worst, lower, upper)
        f_point = f(point)
        accepted = f_point < values[-1]
    if accepted:
        simplex[-1], values[-1] = point, f_point
        return
    for j in range(1, n + 1):
        simplex[j] = np.clip(simplex[0] + SHRINK * (simplex[j] - simplex[0]), lower, upper)
        values[j] = f(simplex[j])


def _sorted(simplex: np.ndarray, values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    order = np.argsort(values)  # SciPy's (unstable) order, for the same ties
    return np.take(simplex, order, 0), np.take(values, order, 0)
