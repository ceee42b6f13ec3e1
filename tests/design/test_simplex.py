"""``design.simplex.nelder_mead``: SciPy's bounded Nelder–Mead, step for step.

Pinned against ``scipy.optimize.minimize(method="Nelder-Mead", bounds=...)`` itself: the
same point, value and evaluation count, bit for bit, over random objectives and starts
(hypothesis), including starts on the bounds, objectives that are infinite somewhere (the
fit's penalised polish), non-smooth ones that shrink the simplex, and a budget that runs out.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import minimize

from pspb_codegen.design.simplex import nelder_mead


def objectives(kind: str, centre: np.ndarray, scales: np.ndarray):
    if kind == "quadratic":
        return lambda x: float(np.sum(scales * (x - centre) ** 2))
    if kind == "kinked":  # |.|: contractions fail, the simplex shrinks
        return lambda x: float(np.sum(scales * np.abs(x - centre)))
    if kind == "walled":  # inf beyond a plane, as the penalised polish
        return lambda x: (float(np.sum((x - centre) ** 2)) if x.sum() <= centre.sum() + 0.1
                          else np.inf)
    return lambda x: float(np.sum((1 - x[:-1]) ** 2 + 100 * (x[1:] - x[:-1] ** 2) ** 2)
                           + (x[0] - centre[0]) ** 2)  # rosenbrock-like


def both(f, x0, xatol, fatol, maxfev):
    n = len(x0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # ours says nothing where SciPy warns (inf − inf)
        ours = nelder_mead(f, x0, np.zeros(n), np.ones(n), xatol=xatol, fatol=fatol,
                           maxfev=maxfev)
    with np.errstate(invalid="ignore"):
        theirs = minimize(f, x0, method="Nelder-Mead", bounds=[(0.0, 1.0)] * n,
                          options={"xatol": xatol, "fatol": fatol, "maxfev": maxfev})
    return ours, theirs


@settings(max_examples=60, deadline=None)
@given(n=st.integers(1, 5), kind=st.sampled_from(["quadratic", "kinked", "walled", "rosen"]),
       seed=st.integers(0, 2**31 - 1), on_bound=st.booleans(),
       maxfev=st.sampled_from([7, 40, 2000]), tolerances=st.sampled_from([(1e-9, 1e-16),
                                                                          (1e-4, 1e-4)]))
def test_the_same_points_values_and_counts_as_scipy(n, kind, seed, on_bound, maxfev, tolerances):
    if kind == "rosen" and n == 1:
        n = 2
    rng = np.random.default_rng(seed)
    centre, scales = rng.uniform(-0.2, 1.2, n), rng.uniform(0.1, 10.0, n)
    x0 = rng.uniform(0.0, 1.0, n)
    if on_bound:  # a start at 1 steps outside the box (reflected), one at 0 by the zero step
        x0[rng.integers(n)] = rng.choice([0.0, 1.0])
    f = objectives(kind, centre, scales)
    if not np.isfinite(f(np.clip(x0, 0, 1))):
        x0 = np.zeros(n)
    ours, theirs = both(f, x0, *tolerances, maxfev)
    assert np.array_equal(ours.x, theirs.x), (ours.x, theirs.x)
    assert ours.fun == theirs.fun or (np.isnan(ours.fun) and np.isnan(theirs.fun))
    assert ours.evaluations == theirs.nfev


def test_it_finds_a_minimum_inside_the_box_and_one_on_its_edge():
    inside, _ = both(objectives("quadratic", np.array([0.3, 0.7]), np.ones(2)),
                     np.array([0.9, 0.1]), 1e-10, 1e-16, 2000)
    np.testing.assert_allclose(inside.x, [0.3, 0.7], atol=1e-8)
    edge, _ = both(objectives("quadratic", np.array([1.4, -0.3]), np.ones(2)),
                   np.array([0.5, 0.5]), 1e-10, 1e-16, 2000)
    np.testing.assert_allclose(edge.x, [1.0, 0.0], atol=1e-8)


@pytest.mark.parametrize("maxfev", [1, 3, 4])
def test_the_budget_is_never_exceeded(maxfev):
    calls = []
    result = nelder_mead(lambda x: calls.append(1) or float(x @ x), np.array([0.5, 0.5, 0.5]),
                         np.zeros(3), np.ones(3), xatol=1e-12, fatol=1e-16, maxfev=maxfev)
    assert len(calls) == result.evaluations == maxfev


def test_a_start_walled_off_everywhere_is_scipys_and_says_nothing():
    # Every vertex infinite (the penalised polish started where a limit rejects it): the stop
    # test meets inf − inf, which SciPy warns about; the result must still be SciPy's.
    def walled(x):
        return float(x @ x) if (x < 0.1).all() else np.inf

    ours, theirs = both(walled, np.array([0.5, 0.5]), 1e-9, 1e-16, 300)
    assert np.array_equal(ours.x, theirs.x) and ours.evaluations == theirs.nfev
