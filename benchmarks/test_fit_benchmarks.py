"""``fit``: the generated fit kernel against the plain SciPy route a user would write.

Run: ``NUMBA_NUM_THREADS=1 python -m pytest benchmarks/test_fit_benchmarks.py
--benchmark-enable``.  One candidate evaluation is: knots → the reference's P at
them → the inner least squares of the free derivatives → the position error on
the report's 101 samples.  The plain route (:func:`plain_error`) does it as one
would without the kernels: one ``numpy.linalg.solve`` per segment for the map
from its constraint values to its coefficients, the 101 × n design matrix
assembled in NumPy, ``scipy.linalg.lstsq``.  Both score the same 40 candidates
(one population of the fit's differential evolution, 10 × 4) and are checked to agree
before they are timed; pytest-benchmark prints their ratio in the group's table.
The whole fit of 656-1 is timed against Nelder–Mead from the paper's knots (and,
with timing enabled, against differential evolution on the plain route) and its
RMSE checked to be at least as good.
"""

from __future__ import annotations

import math

import numba
import numpy as np
import pytest
import scipy.linalg
import scipy.optimize

from pspb_codegen.design.fitting import fit_plan, fit_problem
from pspb_codegen.design.planning import PlanSettings, load_reference, plan_builtin

NAME = "656-1"
POPULATION = 40


@pytest.fixture(scope="module")
def plan():
    numba.set_num_threads(1)  # one core, as the issue asks
    return plan_builtin(load_reference(PlanSettings()), NAME)


@pytest.fixture(scope="module")
def problem(plan):
    return fit_problem(plan)


@pytest.fixture(scope="module")
def candidates(problem):
    box = np.random.default_rng(11).uniform(0, 1, (POPULATION, len(problem.moving)))
    return problem.knots(box)


def powers(degree: int, tau: np.ndarray, order: int) -> np.ndarray:
    """``d^order/dτ^order τ^j`` at each ``τ``, ``j = 0..degree`` (rows: τ)."""
    tau = np.atleast_1d(tau)
    out = np.zeros((len(tau), degree + 1))
    for j in range(order, degree + 1):
        out[:, j] = math.perm(j, order) * tau ** (j - order)
    return out


def plain_error(plan, knots: np.ndarray) -> float:
    """Position MSE of one knot set, the free derivatives by least squares, in NumPy/SciPy."""
    model, table = plan.reference.model, plan.table
    grid = plan.reference.grid()
    target = model.derivative(grid, 0)
    segment_of = np.clip(np.searchsorted(knots, grid, side="right") - 1, 0, len(knots) - 2)

    def key(i: int, c) -> tuple:  # a knot state (shared by both sides), or an interior value
        return (i + (c.at == 1), c.order) if c.kind != "interior" else (i, c.at, c.order)

    n = len(table.segments)
    free = sorted({key(i, c) for i in range(len(knots) - 1)
                   for c in table.segments[i % n].constraints if c.order >= 1})
    column = {k: j for j, k in enumerate(free)}
    design = np.zeros((len(grid), len(free)))
    base = np.zeros(len(grid))
    for i in range(len(knots) - 1):
        segment = table.segments[i % n]
        duration = knots[i + 1] - knots[i]
        matrix = np.vstack([powers(segment.degree, float(c.at) * duration, c.order)
                            for c in segment.constraints])
        inverse = np.linalg.solve(matrix, np.eye(len(segment.constraints)))
        rows = segment_of == i
        samples = powers(segment.degree, grid[rows] - knots[i], 0) @ inverse
        for k, c in enumerate(segment.constraints):
            if c.order == 0:  # P off the reference where the constraint sits
                base[rows] += samples[:, k] * model.derivative(knots[i] + float(c.at)
                                                               * duration, 0)
            else:
                design[rows, column[key(i, c)]] += samples[:, k]
    u = scipy.linalg.lstsq(design, target - base)[0]
    return float(np.mean((design @ u + base - target) ** 2))


def kernel_errors(problem, knots_b: np.ndarray) -> np.ndarray:
    return problem.score(knots_b)[0]


def plain_errors(plan, knots_b: np.ndarray) -> np.ndarray:
    return np.array([plain_error(plan, k) for k in knots_b])


GROUP = f"fit of {NAME}: {POPULATION} candidates (knots → inner least squares → error)"


@pytest.mark.benchmark(group=GROUP)
def test_fit_candidates_kernel(benchmark, problem, plan, candidates):
    expected = plain_errors(plan, candidates)
    errors = benchmark.pedantic(kernel_errors, args=(problem, candidates), rounds=200,
                                iterations=1, warmup_rounds=5)
    np.testing.assert_allclose(errors, expected, rtol=1e-7)
    if benchmark.stats:
        benchmark.extra_info["per_candidate_us"] = \
            benchmark.stats.stats.median / POPULATION * 1e6


@pytest.mark.benchmark(group=GROUP)
def test_fit_candidates_plain_scipy(benchmark, problem, plan, candidates):
    expected = kernel_errors(problem, candidates)
    errors = benchmark.pedantic(plain_errors, args=(plan, candidates), rounds=5, iterations=1)
    np.testing.assert_allclose(errors, expected, rtol=1e-7)
    if benchmark.stats:
        benchmark.extra_info["per_candidate_us"] = \
            benchmark.stats.stats.median / POPULATION * 1e6


def nelder_mead_from_paper_knots(plan) -> tuple[float, int]:
    """The local route: Nelder–Mead over the four moving knots from the paper's, plain errors."""
    moving = [1, 2, 4, 5]

    def objective(x):
        knots = plan.knots.copy()
        knots[moving] = x
        if np.any(np.diff(knots) < 0.02):  # order and the shortest segment
            return 1e6
        return plain_error(plan, knots)

    result = scipy.optimize.minimize(objective, plan.knots[moving], method="Nelder-Mead",
                                     options={"xatol": 1e-9, "fatol": 1e-14, "maxfev": 4000})
    return math.sqrt(result.fun), result.nfev


@pytest.mark.benchmark(group="Nelder–Mead from the paper's knots, plain route (RMSE check)")
@pytest.mark.parametrize("name", ["545-2", "434-1"])
def test_fit_beats_nelder_mead_from_the_paper_knots(benchmark, name):
    other = plan_builtin(load_reference(PlanSettings()), name)
    assert plain_error(other, other.knots) == pytest.approx(
        fit_problem(other).score(other.knots[None, :])[0][0], rel=1e-7)
    rmse, evaluations = benchmark.pedantic(nelder_mead_from_paper_knots, args=(other,),
                                           rounds=1, iterations=1)
    ours = math.sqrt(fit_plan(other).fitted_objective)
    benchmark.extra_info.update({"rmse_deg": rmse, "evaluations": evaluations,
                                 "fit_rmse_deg": ours})
    assert ours <= rmse * (1 + 1e-9), (ours, rmse)


GROUP_WHOLE = f"whole fit of {NAME} (position objective, free knots and derivatives, 1 thread)"


@pytest.fixture(scope="module")
def ours(plan):
    return fit_plan(plan)


@pytest.mark.benchmark(group=GROUP_WHOLE)
def test_fit_whole_global_fit(benchmark, plan, ours):
    result = benchmark.pedantic(fit_plan, args=(plan,), rounds=5, iterations=1,
                                warmup_rounds=1)
    assert result.fitted_objective == ours.fitted_objective  # seeded: the same every time
    benchmark.extra_info.update({"rmse_deg": math.sqrt(result.fitted_objective),
                                 "evaluations": result.evaluations,
                                 "search_seconds": result.seconds})


@pytest.mark.benchmark(group=GROUP_WHOLE)
def test_fit_nelder_mead_from_the_paper_knots_plain(benchmark, plan, ours):
    rmse, evaluations = benchmark.pedantic(nelder_mead_from_paper_knots, args=(plan,),
                                           rounds=1, iterations=1)
    benchmark.extra_info.update({"rmse_deg": rmse, "evaluations": evaluations})
    assert math.sqrt(ours.fitted_objective) <= rmse * (1 + 1e-9), (ours.fitted_objective, rmse)


@pytest.mark.benchmark(group=GROUP_WHOLE)
def test_fit_differential_evolution_plain(benchmark, plan, problem, ours):
    if benchmark.disabled:
        pytest.skip("seconds of plain DE: run with --benchmark-enable")

    def plain_fit():
        result = scipy.optimize.differential_evolution(
            lambda z: plain_error(plan, problem.knots(z[None, :])[0]),
            [(0.0, 1.0)] * len(problem.moving), rng=0, tol=1e-6, maxiter=300)
        return math.sqrt(result.fun), result.nfev

    rmse, evaluations = benchmark.pedantic(plain_fit, rounds=1, iterations=1)
    benchmark.extra_info.update({"rmse_deg": rmse, "evaluations": evaluations})
    assert math.sqrt(ours.fitted_objective) <= rmse * (1 + 1e-6)
