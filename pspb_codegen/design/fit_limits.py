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
:func:`~.fitting.fit_problem` runs it and the problem records the limits it
passed (:attr:`~.fit_search.FitProblem.checked`), so ``prepare`` then
``fit_plan`` (the command's route) runs it once, with no state kept elsewhere.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from itertools import pairwise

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


#: The derivative orders each quantity's value at a knot reads (the damping term's order
#: is added when the model has damping): P, V, A, J are orders 0-3.
_READS = {"velocity": {1}, "acceleration": {2}, "jerk": {3}, "torque": {0, 2},
          "torque_rate": {0, 1, 3}, "power": {0, 1, 2}}
#: A value pinned at a knot refuses a limit only when it exceeds it by more than this
#: (relative): the candidates read the same reference as the plan, to rounding.
PINNED_MARGIN = 1e-9


def check_reachable(problem: FitProblem, limits: Limits, model: HipModel | None = None) -> None:
    """Refuse, before the search, a limit that no fit can meet whatever its knots.

    Two sound bounds (each holds for every candidate the search could try):

    - velocity: every fit passes through the reference at the knots that do
      not move, so between two of them its velocity reaches at least the mean
      slope (mean value theorem);
    - every quantity: at a knot that does not move, the states the table pins
      there and the fit does not free (all of them with ``--free knots``, P
      only otherwise) are read off the reference, the same for every
      candidate; where they give the quantity on one side of the knot
      (:func:`pinned_values`), its peak is at least that value's magnitude.

    The static gravity torque is **not** such a bound: on the fit's own cycle
    the swing's inertia can offset gravity (docs/limits.md).

    Raises
    ------
    SettingError
        Naming the option, and the two knots and the slope or the knot and the
        pinned value.
    """
    _check_mean_slope(problem, limits)
    given = limits.given()
    broken = [(abs(value) / given[q], q, time, value, orders) for q, time, value, orders
              in pinned_values(problem, model or HipModel(), given)
              if abs(value) > given[q] * (1.0 + PINNED_MARGIN)]
    if not broken:
        return
    _, quantity, time, value, orders = max(broken, key=lambda b: b[0])  # the worst one
    plan, names = problem.plan, ", ".join("PVAJ"[r] for r in sorted(orders))
    raise SettingError(
        f"{limit_option(quantity)} {given[quantity]:g} {LIMIT_UNITS[quantity]} cannot be met "
        f"by any fit of table {plan.name} on its {plan.cycle_duration:.4g} s cycle: at "
        f"{time:.4g} s, a knot that does not move, every fit reads {names} off the stride "
        "(the table pins them there and the fit does not free them), so its "
        f"{quantity.replace('_', ' ')} there is {abs(value):.4g} {LIMIT_UNITS[quantity]} "
        "whatever the other knots do")


def pinned_values(problem: FitProblem, model: HipModel, quantities) -> list[tuple]:
    """``(quantity, time, value, orders)`` of each of ``quantities`` that every candidate has
    at a knot that does not move, on one side of it: the segment on that side pins every
    order the quantity reads there (``orders``) and none is free."""
    from ..dynamics import inverse_dynamics

    plan = problem.plan
    segments = plan.table.segments
    free = {(int(k), int(r)) for k, r in problem.free_states}
    moving = set(problem.moving)
    found = []
    for i in (i for i in range(len(plan.knots)) if i not in moving):
        sides = ([segments[(i - 1) % len(segments)].end] if i > 0 else []) + (
            [segments[i % len(segments)].start] if i < len(plan.knots) - 1 else [])
        for constraints in sides:
            pinned = {c.order for c in constraints} - {r for k, r in free if k == i}
            pvaj = np.zeros(4)
            pvaj[:min(4, plan.states.shape[1])] = plan.states[i, :4]
            torque, rate = (v[0] for v in inverse_dynamics(np.radians(pvaj)[None, :], model))
            values = {"velocity": pvaj[1], "acceleration": pvaj[2], "jerk": pvaj[3],
                      "torque": torque, "torque_rate": rate,
                      "power": torque * math.radians(pvaj[1])}
            for quantity in quantities:
                reads = _READS[quantity] | ({DAMPED[quantity]} if model.damping
                                            and quantity in DAMPED else set())
                if reads <= pinned:
                    found.append((quantity, float(plan.knots[i]), float(values[quantity]),
                                  reads))
    return found


#: The order the damping term adds to each dynamic quantity (b·V in τ, b·A in τ').
DAMPED = {"torque": 1, "torque_rate": 2, "power": 1}


def _check_mean_slope(problem: FitProblem, limits: Limits) -> None:
    """The velocity's mean-slope bound between the knots that do not move."""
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
