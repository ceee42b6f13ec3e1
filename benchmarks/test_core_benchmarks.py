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
from pspb_codegen.compiler.driver import plan_build
from pspb_codegen.gait.strides import paper_knots
from pspb_codegen.spec.toml_tables import presets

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
    # The tables alone (the leg model's build is timed in test_leg_benchmarks.py).
    files = benchmark.pedantic(plan_build, args=(tables,), kwargs={"leg": False}, rounds=3,
                               iterations=1, warmup_rounds=1)
    assert len(files) == 1 + len(tables)


PEAKS = "656-1 exact peaks of P, V, A, J over one gait cycle (6 segments)"


@pytest.fixture(scope="module")
def cycle_coeffs(kernel):
    coeffs = kernel.coefficients(KNOTS, STATES, INTERIOR)
    kernel.peaks(coeffs, KNOTS)  # compile (or load from cache) before timing
    kernel.peaks_into(coeffs, KNOTS, np.empty((4, 2)))
    return coeffs


def numpy_roots_peaks(coeffs, knots):
    """The peer: numpy's companion-matrix roots of each derivative, per segment."""
    out = np.array([[np.inf, -np.inf]] * 4)
    for i in range(len(knots) - 1):
        duration = knots[i + 1] - knots[i]
        poly = np.polynomial.Polynomial(coeffs[i] * duration ** np.arange(coeffs.shape[1]))
        for r in range(4):
            derivative = poly.deriv(r)
            s = np.concatenate([[0.0, 1.0], np.clip(derivative.deriv().roots().real, 0, 1)])
            values = derivative(s) / duration**r
            out[r] = min(out[r, 0], values.min()), max(out[r, 1], values.max())
    return out


def assert_same_peaks(got, expected):
    """Equal to 1e-9 of each derivative's range."""
    excess = np.abs(got - expected) - 1e-9 * (expected[:, 1] - expected[:, 0])[:, None]
    assert (excess <= 0).all(), np.argwhere(excess > 0)


@pytest.mark.benchmark(group=PEAKS)
def test_peaks(benchmark, kernel, cycle_coeffs):
    assert_same_peaks(fast(benchmark, kernel.peaks, cycle_coeffs, KNOTS),
                      numpy_roots_peaks(cycle_coeffs, KNOTS))


@pytest.mark.benchmark(group=PEAKS)
def test_peaks_into_preallocated(benchmark, kernel, cycle_coeffs):
    out = np.empty((4, 2))
    fast(benchmark, kernel.peaks_into, cycle_coeffs, KNOTS, out)
    assert_same_peaks(out, numpy_roots_peaks(cycle_coeffs, KNOTS))


@pytest.mark.benchmark(group=PEAKS)
def test_peaks_by_numpy_roots(benchmark, cycle_coeffs):
    benchmark(numpy_roots_peaks, cycle_coeffs, KNOTS)


@pytest.mark.benchmark(group=PEAKS)
def test_dense_samples_10001_not_exact(benchmark, kernel, cycle_coeffs):
    """What peaks replaces: the range of 10 001 samples (evaluate_into), which
    can only fall short of the exact peaks."""
    t = np.linspace(KNOTS[0], KNOTS[-1], 10001)
    out = np.empty((len(t), 4))

    def sampled():
        kernel.evaluate_into(cycle_coeffs, KNOTS, t, out)
        return np.stack([out.min(axis=0), out.max(axis=0)], axis=1)

    got = benchmark(sampled)
    exact = kernel.peaks(cycle_coeffs, KNOTS)
    assert (got[:, 0] >= exact[:, 0]).all() and (got[:, 1] <= exact[:, 1]).all()
