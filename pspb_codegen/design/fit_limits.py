"""Actuator limits inside ``fit``: screen every candidate, check the answer exactly.

``fit --max-velocity …`` (or ``fit(..., limits=Limits(...))``) returns the
best fit whose trajectory respects the limits at the planned cycle (the
stride's own duration, not time-scaled).  The limits constrain the knot
search: differential evolution keeps feasible candidates over infeasible
ones (SciPy's ``constraints``, Lampinen's rule), the Nelder–Mead polish
rejects infeasible points, and the free derivatives stay those of the
candidate's least-squares solution.

- velocity, acceleration, jerk: every candidate's exact peaks (the kernel's
  ``peaks``), so the screen is the check;
- torque, torque rate, power: every candidate's inverse dynamics on
  :data:`~.motion_peaks.SAMPLES_PER_SEGMENT` samples of each segment
  (:func:`~.motion_peaks.sampled_peaks`, batched), held to the limit less
  :data:`SCREEN_MARGIN` of it, because sampling can only under-read a peak
  (measured on 656-1: by 6e-7 to 6e-6 of it); the answer is then checked with
  the refined peaks of :func:`~.limits.check_limits`, once: the search's check of
  its answer is the fit's (:attr:`~.fit_search.SearchResult.check`).

:func:`check_reachable` refuses, before any search, a velocity limit that the
positions the fit must pass through already break (mean value theorem);
:func:`check_before_search` runs it once per plan, whether ``prepare`` or
``fit_plan`` asks first.
"""

from __future__ import annotations

from dataclasses import dataclass
from itertools import pairwise
from weakref import WeakKeyDictionary

import numpy as np

from ..common import SettingError
from ..dynamics import HipModel
from ..kernels import piecewise_peaks
from .fit_search import FitProblem
from .limits import KINEMATIC, LIMIT_UNITS, LimitCheck, Limits, check_limits, limit_option
from .motion_peaks import DYNAMIC, sampled_peaks
from .planning import Plan

#: A dynamic limit is screened against ``limit × (1 − SCREEN_MARGIN)``: above the
#: sampled pass's shortfall, so the refined check confirms what the screen accepts.
SCREEN_MARGIN = 1e-4


@dataclass(frozen=True, eq=False)
class LimitScreen:
    """The limits of one fit, applied to whole populations of candidates.

    Attributes
    ----------
    problem : FitProblem
    limits : Limits
    model : HipModel
        The hip model of the dynamic limits (docs/dynamics.md).
    """

    problem: FitProblem
    limits: Limits
    model: HipModel

    def violations(self, knots_b: np.ndarray, solution: np.ndarray) -> np.ndarray:
        """``(n_limits, S)``: peak ÷ limit − 1 of each candidate (≤ 0: accepted), in the
        order of :meth:`Limits.given`; dynamic limits less :data:`SCREEN_MARGIN`."""
        given = self.limits.given()
        states, interior = self.problem.completed_inputs(knots_b, solution)
        kernel = self.problem.plan.kernel
        coefficients = np.empty((len(knots_b), *self.problem.plan.coefficients.shape))
        for s, knots in enumerate(knots_b):
            kernel.coefficients_into(knots, states[s], interior[s], coefficients[s])
        kinematic = (np.abs(piecewise_peaks(coefficients, knots_b)).max(axis=2)
                     if any(q in KINEMATIC for q in given) else None)
        dynamic = (sampled_peaks(coefficients, knots_b, self.model)
                   if any(q in DYNAMIC for q in given) else None)
        rows = []
        for quantity, limit in given.items():
            if quantity in KINEMATIC:
                rows.append(kinematic[:, KINEMATIC[quantity]] / limit - 1.0)
            else:
                peak = dynamic[DYNAMIC.index(quantity)]
                rows.append(peak / (limit * (1.0 - SCREEN_MARGIN)) - 1.0)
        return np.array(rows)

    def check(self, plan: Plan) -> LimitCheck:
        """``plan``'s exact peaks against the limits (:func:`~.limits.check_limits`;
        ``.feasible``: it meets every one)."""
        return check_limits(plan, self.limits, self.model)


def check_reachable(problem: FitProblem, limits: Limits) -> None:
    """Refuse a velocity limit no fit can meet, before the search.

    Every fit passes through the reference at the knots that do not move, so
    between two of them its velocity reaches at least the mean slope (mean
    value theorem).

    Raises
    ------
    SettingError
        Naming the option, the two knots and the slope.
    """
    if limits.velocity is None:
        return
    plan = problem.plan
    moving = set(problem.moving)
    fixed = [i for i in range(len(plan.knots)) if i not in moving]
    knots, positions = plan.knots, plan.states[:, 0]
    slopes = [(abs(positions[b] - positions[a]) / (knots[b] - knots[a]), a, b)
              for a, b in pairwise(fixed)]
    slope, a, b = max(slopes)
    if slope > limits.velocity:
        raise SettingError(
            f"{limit_option('velocity')} {limits.velocity:g} cannot be met by any fit of table "
            f"{plan.name} on its {plan.cycle_duration:.4g} s cycle: it passes through the stride "
            f"at {knots[a]:.4g} s ({positions[a]:.4g}°) and {knots[b]:.4g} s "
            f"({positions[b]:.4g}°), so its velocity reaches at least {slope:.4g} "
            f"{LIMIT_UNITS['velocity']} between them")


#: The (moving knots, limits) each plan has passed :func:`check_before_search` with, so
#: that ``fit_plan`` on a plan from ``prepare`` (the command's route) does not check it
#: again.  Weak: an entry goes with its plan.
_PASSED: WeakKeyDictionary[Plan, tuple[tuple[int, ...], Limits]] = WeakKeyDictionary()


def check_before_search(problem: FitProblem, limits: Limits) -> None:
    """The limits' refusals before any search (:func:`check_reachable`), once per plan,
    moving knots and limits.

    Raises
    ------
    SettingError
        As :func:`check_reachable`.
    """
    key = (problem.moving, limits)
    if _PASSED.get(problem.plan) == key:
        return
    check_reachable(problem, limits)
    _PASSED[problem.plan] = key


def unmet_message(plan: Plan, limits: Limits, model: HipModel, evaluations: int,
                  check: LimitCheck | None = None) -> str:
    """The one line of a fit none of whose candidates met the limits; ``plan`` is the closest
    (``check``: its :func:`~.limits.check_limits`, if already made)."""
    check = check if check is not None else check_limits(plan, limits, model)
    quantity = min(check.margins, key=lambda q: check.margins[q] / limits.given()[q])
    peak = check.peaks.of(quantity)
    return (f"no fit of table {plan.name} respects the limits on its {plan.cycle_duration:.4g} s "
            f"cycle: the closest of {evaluations} candidates peaks at {quantity.replace('_', ' ')} "
            f"{peak:.4g} {LIMIT_UNITS[quantity]} "
            f"({limit_option(quantity)} {limits.given()[quantity]:g}); "
            "`python -m pspb_codegen limits` gives the shortest cycle the unfitted table can "
            "follow")
