"""Differential evolution over the unit box, each generation a handful of array operations.

The fit's global search (:mod:`.fit_search`) scores a whole population per
call of the batch kernel.  SciPy's ``differential_evolution`` (``vectorized=True``,
``updating="deferred"``, strategy ``rand1bin``) runs the same algorithm, but
draws each member's partners (a shuffle per member) and compares each trial
with its parent (constraints included) in Python, one member at a time: for
the fit's populations of 10 × the knots that moved, that cost as much as
scoring the population (docs/fitting.md, "The search").  :func:`evolve` does
every step over the whole population at once:

- **start**: a Latin hypercube (each coordinate's ``[0, 1)`` cut into one
  stratum per member, a uniform point in each, the strata shuffled per
  coordinate), or a given population;
- **mutation** (``rand/1``, dithered): member ``i``'s mutant is
  ``x[r0] + F (x[r1] − x[r2])`` with ``r0, r1, r2`` distinct and not ``i``,
  ``F`` drawn from ``mutation`` once per generation;
- **binomial crossover**: each coordinate from the mutant with probability
  ``recombination``, one random coordinate always; a coordinate outside
  ``[0, 1]`` is drawn again, uniformly;
- **selection** (Lampinen's rule, as SciPy's): a feasible trial replaces a
  feasible parent if its energy is lower or equal, and always replaces an
  infeasible one; an infeasible trial replaces a parent only if no
  constraint's violation is larger (so never a feasible one);
- **stop**: after ``max_generations``, when ``callback(state)`` says so, or once
  every member is feasible and the energies' standard deviation is at most
  ``tol`` × |their mean|.

Seeded by ``seed`` (a :class:`numpy.random.Generator`'s), the result depends on
nothing else.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

#: ``score(points)`` of an ``(S, N)`` population: energies ``(S,)`` and constraint
#: values ``(M, S)``, a member feasible where all ``M`` are ≤ 0 (``M`` may be 0).
Score = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]


@dataclass(frozen=True)
class Generation:
    """Where an evolution stands after a generation (what ``callback`` is shown).

    Attributes
    ----------
    number : int
        Generations done (1 after the first).
    best : ndarray
        ``(N,)``: the best member (the lowest energy among the feasible
        members; without any, the lowest summed violation).
    best_energy : float
        Its energy (``inf`` for an infeasible member).
    best_violation : float
        Its summed violation (0 when feasible).
    population, energies, violations : ndarray
        ``(S, N)``, ``(S,)`` and ``(M, S)``: every member, as scored.
    """

    number: int
    best: np.ndarray
    best_energy: float
    best_violation: float
    population: np.ndarray
    energies: np.ndarray
    violations: np.ndarray


def evolve(score: Score, dimension: int, seed: int, *, popsize: int, max_generations: int,
           tol: float, init: np.ndarray | None = None, mutation: tuple[float, float] = (0.5, 1.0),
           recombination: float = 0.7,
           callback: Callable[[Generation], bool] | None = None) -> Generation:
    """Minimise ``score``'s energy over ``[0, 1]^dimension`` subject to its constraints.

    Parameters
    ----------
    score : callable
        ``score(points)`` → ``(energies, constraint values)`` (see :data:`Score`).
    dimension : int
        Coordinates of a point (≥ 1).
    seed : int
        Seed of the random generator.
    popsize : int
        Members per coordinate: the population has ``popsize × dimension``
        members (at least 5), unless ``init`` gives it.
    max_generations : int
        Generations at most.
    tol : float
        Relative tolerance of the energies' spread (0: never converged by it).
    init : ndarray, optional
        ``(S, dimension)`` starting population (values in ``[0, 1]``), else a
        Latin hypercube.
    mutation, recombination : float
        The dither range of ``F`` and the crossover probability.
    callback : callable, optional
        Called after each generation; returning True stops the evolution.

    Returns
    -------
    Generation
        The last generation.
    """
    rng = np.random.default_rng(seed)
    population = (_latin_hypercube(rng, max(5, popsize * dimension), dimension) if init is None
                  else np.array(init, dtype=float))
    members = len(population)
    energies, violations = _scored(score, population)
    state = _generation(0, population, energies, violations)
    everyone = np.arange(members)
    for number in range(1, max_generations + 1):
        scale = rng.uniform(*mutation)
        # Three distinct partners per member, none the member itself: the three smallest of a
        # row of random keys, in their order.
        keys = rng.random((members, members))
        keys[everyone, everyone] = np.inf
        r0, r1, r2 = np.argsort(keys, axis=1)[:, :3].T
        mutant = population[r0] + scale * (population[r1] - population[r2])
        crossed = rng.random((members, dimension)) < recombination
        crossed[everyone, rng.integers(dimension, size=members)] = True
        trial = np.where(crossed, mutant, population)
        outside = (trial < 0.0) | (trial > 1.0)
        trial[outside] = rng.random(np.count_nonzero(outside))
        trial_energies, trial_violations = _scored(score, trial)
        accept = _accepted(trial_energies, trial_violations, energies, violations)
        population = np.where(accept[:, None], trial, population)
        energies = np.where(accept, trial_energies, energies)
        violations = np.where(accept[None, :], trial_violations, violations)
        state = _generation(number, population, energies, violations)
        if callback is not None and callback(state):
            break
        if np.isfinite(energies).all() and np.std(energies) <= tol * abs(np.mean(energies)):
            break
    return state


def _latin_hypercube(rng: np.random.Generator, members: int, dimension: int) -> np.ndarray:
    """``(members, dimension)`` points, one per stratum of ``[0, 1)`` in every coordinate."""
    samples = (rng.uniform(size=(members, dimension)) + np.arange(members)[:, None]) / members
    return np.stack([samples[rng.permutation(members), j] for j in range(dimension)], axis=1)


def _scored(score: Score, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Energies (``inf`` where infeasible) and the violations ``max(0, value)`` of ``points``."""
    energies, values = score(points)
    violations = np.clip(np.asarray(values, dtype=float).reshape(-1, len(points)), 0.0, None)
    feasible = ~(violations.sum(axis=0) > 0.0)
    return np.where(feasible, np.asarray(energies, dtype=float), np.inf), violations


def _accepted(energy_trial: np.ndarray, cv_trial: np.ndarray, energy_parent: np.ndarray,
              cv_parent: np.ndarray) -> np.ndarray:
    """Lampinen's selection, member by member (see the module's docstring)."""
    feasible_trial = ~(cv_trial.sum(axis=0) > 0.0)
    feasible_parent = ~(cv_parent.sum(axis=0) > 0.0)
    both = feasible_trial & feasible_parent
    return ((both & (energy_trial <= energy_parent)) | (feasible_trial & ~feasible_parent)
            | (~feasible_trial & (cv_trial <= cv_parent).all(axis=0)))


def _generation(number: int, population: np.ndarray, energies: np.ndarray,
                violations: np.ndarray) -> Generation:
    summed = violations.sum(axis=0)
    feasible = ~(summed > 0.0)
    best = (int(np.flatnonzero(feasible)[np.argmin(energies[feasible])]) if feasible.any()
            else int(np.argmin(summed)))
    return Generation(number, population[best].copy(), float(energies[best]),
                      float(summed[best]), population, energies, violations)
