"""A fit that repeats: the states at the cycle's end tied to those at its start.

A gait is walked cycle after cycle, so a planned trajectory must leave heel
strike as it arrives there.  With a periodic reference (a Fourier model with
no drift, :meth:`~pspb_codegen.gait.FourierReference.fit` with
``periodic=True``) every state read off the reference is already the same at
the cycle's end and its start; the fit's *free* derivative states are not:
least squares chooses the start's and the end's on their own (on Winter's
656-1 they differed by 12 deg/s and 1,750 deg/s²).  Here the end's free state
of order ``r`` is the same unknown as the start's: one column of the least
squares, the two responses added.

The search itself (:func:`~.fit_search.search`) runs on the batch kernels with
the ends free, which is fast; :func:`periodic_fit` then ties the ends at the
knots it found and polishes the moving knots on the tied objective
(Nelder–Mead, each candidate one ``fit_response`` call and one small least
squares in NumPy).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..kernels import fit_response
from .fit_search import POLISH_FATOL, POLISH_XATOL, FitProblem
from .simplex import nelder_mead

#: Candidates the tied polish may score (each one ``fit_response`` call).
PERIODIC_POLISH_MAXFEV = 600


@dataclass(frozen=True, eq=False)
class TiedSolution:
    """The tied least squares of one knot set.

    Attributes
    ----------
    knots : ndarray
    states, interior : ndarray
        Every input, the free ones solved with the end states tied (and an end
        state the table does not read set equal to its counterpart, so that
        ``states[0] == states[-1]`` column by column).
    objective : float
        As the fit's: ``Σ_r weights[r] Σ_s (x − target)[s, r]²``.
    """

    knots: np.ndarray
    states: np.ndarray
    interior: np.ndarray
    objective: float


def tied_variables(problem: FitProblem) -> list[list[int]]:
    """Per unknown, the free inputs (``fit_response``'s order) it stands for."""
    last = len(problem.plan.knots) - 1
    groups: dict[tuple, list[int]] = {}
    for j, (knot, order) in enumerate(problem.free_states.tolist()):
        key = ("state", 0 if knot == last else knot, order)
        groups.setdefault(key, []).append(j)
    n_states = len(problem.free_states)
    for e in range(len(problem.free_interior)):
        groups[("interior", e)] = [n_states + e]
    return list(groups.values())


def tied_solution(problem: FitProblem, knots: np.ndarray) -> TiedSolution:
    """The free inputs of ``knots`` by least squares, the cycle's end tied to its start."""
    knots = np.ascontiguousarray(knots, dtype=float)
    states, interior = (a[0] for a in problem.inputs(knots[None, :]))
    kernel = problem.plan.kernel
    base, response = fit_response(kernel, knots, states, interior, problem.free_states,
                                  problem.free_interior, problem.grid)
    scale = np.sqrt(problem.weights)  # (4,): each order's weight on the squared error
    residual = ((problem.target - base) * scale).ravel()
    variables = tied_variables(problem)
    if variables:
        design = np.stack([(response[group].sum(axis=0) * scale).ravel()
                           for group in variables], axis=1)
        values, *_ = np.linalg.lstsq(design, residual, rcond=None)
        residual = residual - design @ values
        n_states = len(problem.free_states)
        for group, value in zip(variables, values, strict=True):
            for j in group:
                if j < n_states:
                    states[problem.free_states[j, 0], problem.free_states[j, 1]] = value
                else:
                    interior[problem.free_interior[j - n_states]] = value
    close_the_cycle(problem, states)
    return TiedSolution(knots, states, interior, float(residual @ residual))


def close_the_cycle(problem: FitProblem, states: np.ndarray) -> None:
    """Set each end state the table does not read to its solved counterpart (in place).

    An unread state changes no coefficient; equal rows make the plan say what
    the trajectory does when it is walked again.
    """
    last = len(states) - 1
    free = {tuple(row) for row in problem.free_states.tolist()}
    for order in range(states.shape[1]):
        if (0, order) in free and (last, order) not in free:
            states[last, order] = states[0, order]
        elif (last, order) in free and (0, order) not in free:
            states[0, order] = states[last, order]


def periodic_fit(problem: FitProblem, knots: np.ndarray, *, polish: bool = True) -> TiedSolution:
    """The tied solution at ``knots``, the moving knots polished on the tied objective.

    ``knots``: where the (untied) search ended.  The polish runs Nelder–Mead
    in the problem's unit box from that point and keeps the better of the two.
    """
    start = tied_solution(problem, knots)
    if not (polish and problem.moving):
        return start

    def objective(point: np.ndarray) -> float:
        return tied_solution(problem, problem.knots(point[None, :])[0]).objective

    box = np.zeros(len(problem.moving)), np.ones(len(problem.moving))
    found = nelder_mead(objective, box_point(problem, knots), *box, xatol=POLISH_XATOL,
                        fatol=POLISH_FATOL, maxfev=PERIODIC_POLISH_MAXFEV)
    polished = tied_solution(problem, problem.knots(found.x[None, :])[0])
    return polished if polished.objective < start.objective else start


def box_point(problem: FitProblem, knots: np.ndarray) -> np.ndarray:
    """The unit-box coordinates of a knot set (the inverse of :meth:`FitProblem.knots`)."""
    point = []
    for a, b, inner in problem.stretches:
        q = len(inner)
        if not q:
            continue
        start, stop = problem.plan.knots[a], problem.plan.knots[b]
        slack = (stop - start) - (q + 1) * problem.min_segment
        offsets = knots[list(inner)] - start - problem.min_segment * np.arange(1, q + 1)
        point += list(np.clip(offsets / slack if slack > 0 else 0.0 * offsets, 0.0, 1.0))
    return np.array(point, dtype=float)
