"""``design.evolution.evolve``: the fit's differential evolution, against SciPy's and known optima.

* On test functions with known minima it finds them; on a constrained toy problem it finds
  the constrained optimum (worked by hand: the closest point of a disc's complement);
* on three tables' fits it finds the same optimum as SciPy's ``differential_evolution``
  (``rand1bin``, ``updating="deferred"``, the algorithm it restates), both polished by
  Nelder–Mead; this is the property the fit relies on (fit_search's docstring: the best of two
  nearly equal minima);
* its selection is Lampinen's rule, case by case; its start a Latin hypercube; a seed
  reproduces it.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import differential_evolution, minimize

from pspb_codegen.design.evolution import _accepted, _latin_hypercube, evolve


def unconstrained(f):
    return lambda x: (np.array([f(p) for p in x]), np.zeros((0, len(x))))


@pytest.mark.parametrize("name, f, where, value", [
    ("shifted sphere", lambda p: float(np.sum((p - 0.3) ** 2)), [0.3, 0.3, 0.3], 0.0),
    ("rosenbrock in the box", lambda p: float((1 - 2 * p[0]) ** 2
                                              + 100 * (2 * p[1] - (2 * p[0]) ** 2) ** 2),
     [0.5, 0.5], 0.0),
    ("rastrigin, shifted", lambda p: float(20 + np.sum((4 * p - 2.2) ** 2
                                                       - 10 * np.cos(2 * np.pi * (4 * p - 2.2)))),
     [0.55, 0.55], 0.0),
])
def test_known_minima_are_found(name, f, where, value):
    result = evolve(unconstrained(f), len(where), 1, popsize=15, max_generations=600, tol=1e-10)
    np.testing.assert_allclose(result.best, where, atol=2e-3)
    assert result.best_energy == pytest.approx(value, abs=1e-5)


def test_a_constrained_optimum_is_found():
    # min x + y over the unit box outside the disc of radius 0.5 about the origin:
    # x + y ≥ 0.5 there, with equality at (0.5, 0) and (0, 0.5).
    def score(points):
        return points.sum(axis=1), (0.25 - (points**2).sum(axis=1))[None, :]

    result = evolve(score, 2, 3, popsize=20, max_generations=500, tol=1e-9)
    assert result.best_violation == 0.0
    assert result.best_energy == pytest.approx(0.5, abs=1e-4)
    ours = minimize(lambda p: p.sum() if (p**2).sum() >= 0.25 else np.inf, result.best,
                    method="Nelder-Mead", bounds=[(0, 1)] * 2, options={"xatol": 1e-10})
    assert ours.fun == pytest.approx(0.5, abs=1e-8)


@pytest.mark.parametrize("name", ["656-1", "545-c", "434-2"])
def test_a_fit_finds_scipys_optimum(name):
    from pspb_codegen.design.fit_search import MAX_GENERATIONS, POPSIZE, TOLERANCE, Scores
    from pspb_codegen.design.fitting import fit_problem
    from pspb_codegen.design.planning import PlanSettings, load_reference, plan_builtin

    problem = fit_problem(plan_builtin(load_reference(PlanSettings()), name))
    dimension = len(problem.moving)
    scores = Scores(problem)

    def polished(x):
        return minimize(scores.penalised, x, method="Nelder-Mead", bounds=[(0, 1)] * dimension,
                        options={"xatol": 1e-9, "fatol": 1e-16, "maxfev": 2000}).fun

    theirs = differential_evolution(lambda x: scores(np.atleast_2d(x.T))[0],
                                    [(0.0, 1.0)] * dimension, rng=0, strategy="rand1bin",
                                    popsize=POPSIZE, maxiter=MAX_GENERATIONS, tol=TOLERANCE,
                                    polish=False, vectorized=True, updating="deferred")
    ours = evolve(scores, dimension, 0, popsize=POPSIZE, max_generations=MAX_GENERATIONS,
                  tol=TOLERANCE)
    assert ours.number < MAX_GENERATIONS  # converged, not cut off
    assert polished(ours.best) == pytest.approx(polished(theirs.x), rel=1e-9)


def test_selection_is_lampinens_rule():
    # members: both feasible better / worse; trial feasible, parent not; trial infeasible,
    # parent feasible; both infeasible, trial no worse in every constraint / worse in one.
    energy_trial = np.array([1.0, 3.0, 5.0, np.inf, np.inf, np.inf])
    energy_parent = np.array([2.0, 2.0, np.inf, 1.0, np.inf, np.inf])
    cv_trial = np.array([[0, 0, 0, 0.1, 0.1, 0.3], [0, 0, 0, 0, 0.2, 0.1]])
    cv_parent = np.array([[0, 0, 0.5, 0, 0.1, 0.2], [0, 0, 0.5, 0, 0.3, 0.3]])
    assert _accepted(energy_trial, cv_trial, energy_parent, cv_parent).tolist() == \
        [True, False, True, False, True, False]


def test_the_start_is_a_latin_hypercube_and_a_seed_reproduces_the_search():
    points = _latin_hypercube(np.random.default_rng(4), 40, 3)
    for j in range(3):
        assert sorted(np.floor(points[:, j] * 40).astype(int).tolist()) == list(range(40))
    f = unconstrained(lambda p: float(np.sum(np.abs(p - 0.6))))
    first, again = (evolve(f, 3, 9, popsize=10, max_generations=50, tol=0.0) for _ in range(2))
    assert np.array_equal(first.population, again.population)
    assert not np.array_equal(first.population, evolve(f, 3, 10, popsize=10, max_generations=50,
                                                       tol=0.0).population)
