"""The search behind ``fit``: knot times found globally, free inputs by least squares.

For fixed knots the samples of a trajectory are an affine function of its
inputs (the closed forms are linear in them), so the free derivative states
are a linear least-squares problem (variable projection): only the knot
times are searched.  A :class:`FitProblem` holds everything one candidate
needs; its :meth:`~FitProblem.score` sends a whole population of knot sets to
its :class:`~pspb_codegen.kernels.FitScorer` (the table's module gives their
coefficients, a kernel shared by every table solves the inner least squares of
every candidate), which returns each one's error.  :func:`search` runs a
differential evolution (:func:`~.evolution.evolve`: seeded, a whole population
per kernel call) over the knots, then polishes the best with Nelder–Mead
(:func:`~.simplex.nelder_mead`, SciPy's algorithm step for step).

Knots are searched in a unit box: the moving knots between two fixed ones
(cycle start, toe-off, end) are ``start + m·j + slack·u_(j)``, with ``u`` the
sorted box coordinates of that stretch, ``m`` the shortest allowed segment and
``slack`` what is left of the stretch.  Every point of the box is therefore a
valid knot set, in order and with every segment at least ``m`` long.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING

import numpy as np

from ..kernels import FitScorer
from .evolution import Generation, evolve
from .planning import Plan
from .simplex import nelder_mead

if TYPE_CHECKING:  # limits imports the hip model (numba): only for a fit with limits
    from ..dynamics import HipModel
    from .limits import LimitCheck, Limits

#: Differential evolution (:func:`~.evolution.evolve`, rand/1 with binomial crossover):
#: population per dimension, generations, relative tolerance.  ``rand/1`` explores more than
#: SciPy's default ``best1bin``, which on these objectives (flat valleys with a kink wherever a
#: knot crosses a sample) converged into the wrong one of two nearly equal minima in 5 of 36
#: fits (six tables × two strides × three seeds), once 3 % above the best; ``rand1bin`` found
#: the best in all 36 (to 2e-12) for about 2.3 times the candidates.
POPSIZE = 10
MAX_GENERATIONS = 300
TOLERANCE = 1e-6
#: Nelder–Mead polish: tolerances on the box coordinates and on the objective.
POLISH_XATOL = 1e-9
POLISH_FATOL = 1e-16
POLISH_MAXFEV = 2000


@dataclass(frozen=True, eq=False)
class FitProblem:
    """One table on one reference: what is free, what is fixed, what is minimised.

    Attributes
    ----------
    plan : Plan
        The starting plan (the timing's knots, every input read off the
        reference); its table, kernel and reference are the fit's.
    moving : tuple of int
        Indices of the knots that move (all but cycle start, toe-off, end);
        empty when only the derivatives are free.
    stretches : tuple of (int, int, tuple of int)
        ``(first fixed knot, next fixed knot, moving knots between them)``.
    min_segment : float
        Shortest allowed segment, s.
    free_states : ndarray
        ``(n, 2)`` int64 ``(knot, order)`` of the free derivative states.
    free_interior : ndarray
        ``(n,)`` int64 indices of the free interior values.
    grid, target : ndarray
        The report's sample times and the reference's P, V, A, J there.
    weights : ndarray
        ``(4,)``: the objective is ``Σ_r weights[r] Σ_s (x − target)[s, r]²``.
    interior_spec : tuple of (int, float, int)
        Per interior value: its segment, its place in it (0..1), its order.
    settings : tuple or None
        ``(free, objective, min_segment)`` as asked of
        :func:`~.fitting.fit_problem` (a coupled table's ``free`` as given, not
        its effective ``"knots"``).
    checked : (Limits, HipModel) or None
        The limits (and hip model) whose refusals before the search
        (:func:`~.fit_limits.check_reachable`) this problem has passed;
        :func:`~.fitting.fit_plan` makes them again only for others.
    """

    plan: Plan
    moving: tuple[int, ...]
    stretches: tuple[tuple[int, int, tuple[int, ...]], ...]
    min_segment: float
    free_states: np.ndarray
    free_interior: np.ndarray
    grid: np.ndarray
    target: np.ndarray
    weights: np.ndarray
    interior_spec: tuple[tuple[int, float, int], ...]
    settings: tuple[str, str, float] | None = None
    checked: tuple[Limits, HipModel] | None = None

    @property
    def n_free(self) -> int:
        """Number of free inputs solved by least squares."""
        return len(self.free_states) + len(self.free_interior)

    def knots(self, box: np.ndarray) -> np.ndarray:
        """``(S, n_knots)`` knot sets of ``(S, len(moving))`` box coordinates."""
        box = np.atleast_2d(box)
        out = np.empty((len(box), len(self.plan.knots)))
        out[:] = self.plan.knots
        for columns, inner, offsets, slack in self._stretch_maps:
            out[:, inner] = offsets + slack * np.sort(np.clip(box[:, columns], 0.0, 1.0), axis=1)
        return out

    @cached_property
    def _stretch_maps(self) -> tuple[tuple[slice, np.ndarray, np.ndarray, float], ...]:
        """Per stretch with moving knots: its box columns, its knots, their lowest times
        (``start + m·j``) and its slack (:meth:`knots`)."""
        maps, column = [], 0
        for a, b, inner in self.stretches:
            q = len(inner)
            if not q:
                continue
            start, stop = self.plan.knots[a], self.plan.knots[b]
            slack = (stop - start) - (q + 1) * self.min_segment
            maps.append((slice(column, column + q), np.array(inner),
                         start + self.min_segment * np.arange(1, q + 1), slack))
            column += q
        return tuple(maps)

    def inputs(self, knots_b: np.ndarray,
               scoring: bool = False) -> tuple[np.ndarray, np.ndarray]:
        """States ``(S, n_knots, columns)`` and interior values ``(S, n)`` off the reference.

        Derivative ``r`` at every knot, and every interior constraint at its
        (moved) time, the values :func:`~pspb_codegen.gait.strides.plan_inputs` reads
        (to 1e-13: :meth:`~pspb_codegen.gait.FourierReference.fast_derivatives`);
        the kernel replaces the free entries by their least-squares solution.
        ``scoring``: only what the kernel reads is read, the rest left zero:
        when the derivatives are free, P alone (at the fixed knots, it is read
        once), and no free interior value.
        """
        model = self.plan.reference.model
        columns = self.plan.states.shape[1]
        states = np.zeros((*knots_b.shape, columns))
        if scoring and len(self.free_states):
            states[:, :, 0] = self._knot_positions
            moving = list(self.moving)
            states[:, moving, 0] = model.fast_derivatives(knots_b[:, moving], (0,))[..., 0]
        else:
            states[:] = model.fast_derivatives(knots_b, range(columns))
        interior = np.zeros((len(knots_b), len(self.interior_spec)))
        for order, entries, segment, at in self._interior_reads[scoring]:
            t = knots_b[:, segment] + at * (knots_b[:, segment + 1] - knots_b[:, segment])
            interior[:, entries] = model.fast_derivatives(t, (order,))[..., 0]
        return states, interior

    @cached_property
    def _interior_reads(self) -> dict[bool, list[tuple[int, np.ndarray, np.ndarray, np.ndarray]]]:
        """Per derivative order, the interior values :meth:`inputs` reads (entries, their
        segments, their places in them); ``[True]`` without the free ones (scoring)."""
        reads = {}
        for scoring in (False, True):
            skipped = set(self.free_interior.tolist()) if scoring else set()
            reads[scoring] = []
            for order in sorted({order for _, _, order in self.interior_spec}):
                entries = [e for e, (_, _, o) in enumerate(self.interior_spec)
                           if o == order and e not in skipped]
                if entries:
                    reads[scoring].append((order, np.array(entries),
                                           np.array([self.interior_spec[e][0] for e in entries]),
                                           np.array([self.interior_spec[e][1] for e in entries])))
        return reads

    @cached_property
    def _knot_positions(self) -> np.ndarray:
        """P of the reference at the plan's knots (where the fixed ones stay)."""
        return self.plan.reference.model.fast_derivatives(self.plan.knots, (0,))[:, 0]

    def score(self, knots_b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Objective ``(S,)`` of each knot set and its least-squares free inputs ``(S, n_free)``."""
        knots_b = np.ascontiguousarray(knots_b, dtype=float)
        states, interior = self.inputs(knots_b, scoring=True)
        return self.scorer(knots_b, states, interior)

    @cached_property
    def scorer(self) -> FitScorer:
        """The inner least squares of its candidates (checked once, made on first use)."""
        return FitScorer.checked(self.plan.kernel, len(self.plan.knots),
                                 len(self.plan.interior), self.free_states, self.free_interior,
                                 self.grid, self.target, self.weights)

    def completed_inputs(self, knots_b: np.ndarray,
                         solution: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """States and interior values of each knot set (as :meth:`inputs`) with the free
        entries set to their least-squares ``solution`` (``(S, n_free)``, from :meth:`score`)."""
        states, interior = self.inputs(knots_b)
        n_states = len(self.free_states)
        if n_states:
            states[:, self.free_states[:, 0], self.free_states[:, 1]] = solution[:, :n_states]
        if len(self.free_interior):
            interior[:, self.free_interior] = solution[:, n_states:]
        return states, interior

    def plan_at(self, knots: np.ndarray) -> Plan:
        """The plan of one knot set, its free inputs solved."""
        knots_b = np.ascontiguousarray(knots, dtype=float)[None, :]
        states, interior = self.completed_inputs(knots_b, self.score(knots_b)[1])
        return self.plan.with_inputs(knots=knots_b[0], states=states[0], interior=interior[0])


def _every_generations(say, message: Callable[[], str], stop=None):
    """An :func:`~.evolution.evolve` callback: ``say(message())`` every
    :data:`PROGRESS_GENERATIONS` generations (if ``say``), then ``stop(generation)``."""

    def callback(generation: Generation) -> bool:
        if say and generation.number % PROGRESS_GENERATIONS == 0:
            say(message())
        return bool(stop(generation)) if stop is not None else False

    return callback


@dataclass(frozen=True)
class SearchResult:
    """What :func:`search` found.

    Attributes
    ----------
    knots : ndarray
        The best knot set (with limits: the best one they accepted; if none,
        the one that came closest).
    objective : float
        Its objective.
    evaluations : int
        Candidate knot sets scored.
    seconds : float
        The search's time.
    feasible : bool
        Whether the limits accepted ``knots`` (always, without limits).
    check : LimitCheck or None
        With limits, the exact check of the plan at ``knots``
        (:meth:`~.fit_limits.LimitScreen.check`), if the search made it; the
        fit reuses it rather than checking the answer again.
    """

    knots: np.ndarray
    objective: float
    evaluations: int
    seconds: float
    feasible: bool = True
    check: LimitCheck | None = None


class Scores:
    """Objective and limit violations of box points, each point scored once.

    Both come from one call of the batch kernel per new point, kept for the
    last :data:`MEMORY` points: the search asks again for points it has scored
    (the final population ranked, the polish revisiting a vertex, the answer).
    """

    MEMORY = 4096

    def __init__(self, problem: FitProblem, screen=None) -> None:
        self.problem, self.screen = problem, screen
        self.evaluations = 0
        self._seen: dict[bytes, tuple[float, np.ndarray]] = {}

    def __call__(self, box: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(S,)`` objective and ``(n_limits, S)`` violations (≤ 0: accepted) of ``(S, N)``."""
        box = np.ascontiguousarray(np.atleast_2d(box), dtype=float)
        keys = [row.tobytes() for row in box]
        if len(self._seen) > self.MEMORY:
            # Forgotten before asking what is new: a batch of seen and new points, cleared in
            # between, looked up its seen ones after they were gone (KeyError, found on
            # 656-1 --max-velocity 195 --max-jerk 1.2e5 --seed 2).
            self._seen.clear()
        new = [i for i, key in enumerate(keys) if key not in self._seen]
        if new:
            knots_b = self.problem.knots(box[new]) if box.shape[1] else np.repeat(
                self.problem.plan.knots[None, :], len(new), axis=0)
            error, solution = self.problem.score(knots_b)
            violation = (self.screen.violations(knots_b, solution) if self.screen is not None
                         else np.zeros((0, len(new))))
            self.evaluations += len(new)
            self._seen.update(zip([keys[i] for i in new],
                                  zip(error.tolist(), violation.T, strict=True), strict=True))
            if len(new) == len(keys):  # a new population (the evolution's trials): as scored
                return error, violation
        found = [self._seen[key] for key in keys]
        # Shaped from the limits, not stacked: the batch may be empty.
        n_limits = 0 if self.screen is None else len(self.screen.limits.given())
        violation = np.empty((n_limits, len(found)))
        for j, (_, column) in enumerate(found):
            violation[:, j] = column
        return np.array([f[0] for f in found]), violation

    def penalised(self, z: np.ndarray) -> float:
        """The objective of one point, ``inf`` where a limit rejects it (for the polish)."""
        error, violation = self(z[None, :])
        return float(error[0]) if (violation <= 0).all() else np.inf


#: A search with limits says how far it is every this many generations (``progress``).
PROGRESS_GENERATIONS = 100


def search(problem: FitProblem, seed: int, screen=None,
           progress: Callable[[str], None] | None = None) -> SearchResult:
    """Minimise the objective over the moving knots; the free inputs solved inside.

    Differential evolution over the unit box (:func:`~.evolution.evolve`: each
    generation scored in one kernel call), seeded, then a Nelder–Mead polish
    of its best point (:func:`~.simplex.nelder_mead`).  Without moving knots, one
    evaluation at the plan's knots.

    ``screen`` (a :class:`~.fit_limits.LimitScreen`, optional) constrains the
    search: a first differential evolution looks for the feasible region alone
    (the summed relative excess of the limits), the constrained one starts from
    its population, and the polish rejects infeasible points.  The answer is
    the best point the screen's exact check accepts, tried in order of
    objective: the polished point, then the final population.  If the screen
    accepts no candidate, the result is the closest one, ``feasible=False``.
    ``progress(message)``, if given, hears how a search with limits goes (one
    line per stage and every :data:`PROGRESS_GENERATIONS` generations: such a
    search can take seconds); a search without limits takes a fraction of a
    second and says nothing.
    """
    problem.score(problem.plan.knots[None, :])  # load the compiled kernel before the clock
    scores = Scores(problem, screen)
    start = time.perf_counter()
    if not problem.moving:
        objective, _ = scores(np.zeros((1, 0)))
        check = None if screen is None else screen.check(problem.plan_at(problem.plan.knots))
        return SearchResult(problem.plan.knots, float(objective[0]), scores.evaluations,
                            time.perf_counter() - start, check is None or check.feasible, check)

    def answer(point: np.ndarray, feasible: bool, check=None) -> SearchResult:
        return SearchResult(problem.knots(point[None, :])[0],
                            float(scores(point[None, :])[0][0]), scores.evaluations,
                            time.perf_counter() - start, feasible, check)

    dimension = len(problem.moving)
    options = {"popsize": POPSIZE, "max_generations": MAX_GENERATIONS}
    init = None
    say = progress if progress is not None and screen is not None else None
    if screen is not None:
        if say:
            say("looking for knots within the limits")
        # First find the limits' feasible region (the selection rule alone, which ranks
        # infeasible points by their violations only among themselves, stalled there on 656-1
        # with two limits), then start the constrained search from that population.
        found = evolve(
            lambda x: (np.clip(scores(x)[1], 0.0, None).sum(axis=0), np.zeros((0, len(x)))),
            dimension, seed, tol=0.0, callback=_every_generations(
                say, lambda: f"{scores.evaluations} candidates scored, none within the "
                             "limits yet", lambda generation: generation.best_energy <= 0),
            **options)
        if found.best_energy > 0:  # the limits rejected every candidate: return the closest
            return answer(found.best, False)
        if say:
            say(f"found knots within the limits after {scores.evaluations} candidates; "
                "fitting among such knots")
        init = found.population
    result = evolve(scores, dimension, seed, tol=TOLERANCE, init=init,
                    callback=_every_generations(
                        say, lambda: f"{scores.evaluations} candidates scored"), **options)
    error, violation = scores(result.population)
    accepted = np.flatnonzero((violation <= 0).all(axis=0))
    if not accepted.size:  # cannot happen (a feasible member is never replaced): be safe
        return answer(result.population[int(np.argmin(violation.max(axis=0)))], False)
    ranked = list(result.population[accepted[np.argsort(error[accepted], kind="stable")]])
    polished = nelder_mead(scores.penalised, ranked[0], np.zeros(dimension), np.ones(dimension),
                           xatol=POLISH_XATOL, fatol=POLISH_FATOL, maxfev=POLISH_MAXFEV)
    if polished.fun <= scores(ranked[0][None, :])[0][0]:
        ranked.insert(0, polished.x)
    if screen is None:
        return answer(ranked[0], True)
    # The screen under-reads dynamic peaks by a hair: the first candidate the exact check
    # accepts is the answer (almost always the first one).
    checks = []
    for point in ranked:
        checks.append(screen.check(problem.plan_at(problem.knots(point[None, :])[0])))
        if checks[-1].feasible:
            return answer(point, True, checks[-1])
    return answer(ranked[0], False, checks[0])
