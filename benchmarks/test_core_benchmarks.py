"""Benchmarks of the compiler core (issue: one gait cycle <= 1 us, build <= 3 s).

Run: ``python -m pytest benchmarks --benchmark-enable``.  In the default test
run they execute once each, untimed (``--benchmark-disable``), so they keep
working.  Every row is checked against the others before it is timed.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.interpolate import BPoly

import pspb_codegen
from pspb_codegen.compiler import plan_build
from pspb_codegen.gait import paper_knots
from pspb_codegen.toml_tables import presets

# The paper's gait cycle: stance 0-0.6 s, swing 0.6-1.0 s, via points at 20 %
# and 80 % of each phase; 101 samples at 0.01 s.
KNOTS = paper_knots()
T = np.linspace(0.0, 1.0, 101)
STATES = np.random.default_rng(2026).normal(size=(7, 4)) * [10.0, 50.0, 500.0, 5000.0]
INTERIOR = np.empty(0)


@pytest.fixture(scope="module")
def kernel():
    k = pspb_codegen.load("656-1")
    k.trajectory(KNOTS, STATES, INTERIOR, T)  # compile (or load from cache) before timing
    return k


@pytest.fixture(scope="module")
def expected(kernel):
    return kernel.trajectory(KNOTS, STATES, INTERIOR, T)


def bpoly_cycle():
    """SciPy's route for the same table: 656-1 takes all knot derivatives from both sides."""
    counts = [4, 3, 3, 4, 3, 3, 4]
    poly = BPoly.from_derivatives(KNOTS, [STATES[i, :n] for i, n in enumerate(counts)])
    return np.stack([poly(T, nu=r) for r in range(4)], axis=1)


def fast(benchmark, function, *args):
    """Time a microsecond-scale call: 100 calls per round, so the timer's own
    cost and resolution do not dominate; the figures are per call."""
    return benchmark.pedantic(function, args=args, iterations=100, rounds=1000,
                              warmup_rounds=10)


def assert_same(got, expected):
    """Equal to 1e-9 of each column's (P, V, A, J) size."""
    excess = np.abs(got - expected) - 1e-9 * np.abs(expected).max(axis=0)
    assert (excess <= 0).all(), np.argwhere(excess > 0)


@pytest.mark.benchmark(group="656-1 gait cycle (coefficients + 101 samples of P, V, A, J)")
def test_trajectory_into_preallocated(benchmark, kernel, expected):
    out = np.empty((101, 4))
    fast(benchmark, kernel.trajectory_into, KNOTS, STATES, INTERIOR, T, out)
    assert_same(out, expected)


@pytest.mark.benchmark(group="656-1 gait cycle (coefficients + 101 samples of P, V, A, J)")
def test_trajectory_allocating(benchmark, kernel, expected):
    assert_same(fast(benchmark, kernel.trajectory, KNOTS, STATES, INTERIOR, T), expected)


@pytest.mark.benchmark(group="656-1 gait cycle (coefficients + 101 samples of P, V, A, J)")
def test_coefficients_then_evaluate(benchmark, kernel, expected):
    def cycle():
        return kernel.evaluate(kernel.coefficients(KNOTS, STATES, INTERIOR), KNOTS, T)

    assert_same(fast(benchmark, cycle), expected)


@pytest.mark.benchmark(group="656-1 gait cycle (coefficients + 101 samples of P, V, A, J)")
def test_scipy_bpoly_from_derivatives(benchmark, expected):
    assert_same(benchmark(bpoly_cycle), expected)


@pytest.mark.benchmark(group="build (SymPy + render, no JIT)")
@pytest.mark.parametrize("which", ["paper", "coupled"])
def test_build_presets(benchmark, which):
    """The paper's six presets (target <= 3 s), and the four coupled ones."""
    tables = [t for t in presets() if t.coupled == (which == "coupled")]
    assert len(tables) == (6 if which == "paper" else 4)
    files = benchmark.pedantic(plan_build, args=(tables,), rounds=3, iterations=1,
                               warmup_rounds=1)
    assert len(files) == 1 + len(tables)
