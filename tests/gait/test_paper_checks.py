"""What the paper's numbers can be (issue 16): the Wirtinger bound and the signed sum.

The product path is :mod:`pspb_codegen.gait.paper_checks` on the generated kernels'
samples (``pspb_codegen.load``).  Expected values come from an independent
route: every segment polynomial solved again with ``numpy.linalg.solve`` in
physical time (``tests/reference.py``), evaluated with NumPy, and the
integrals of Wirtinger's inequality taken by Simpson's rule on each segment.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from numpy.polynomial import polynomial as npoly
from reference import segment_values, solve_coupled_dense, solve_numpy
from scipy.integrate import simpson

import pspb_codegen
from pspb_codegen.gait import paper_checks as pc
from pspb_codegen.gait.paper import PAPER_RESULTS
from pspb_codegen.gait.strides import (
    PAPER_CYCLE,
    PAPER_TOE_OFF,
    FourierReference,
    builtin_stride,
    gait_plan,
    plan_inputs,
)

GRID = 101
PAPER_KNOTS = gait_plan(PAPER_CYCLE, PAPER_TOE_OFF)
#: The grid ratio RMSE(P)/RMSE(V) over the continuous one (integrals by Simpson),
#: largest over every scored table on every shipped stride and timing:
#: 1 + 4.2e-5 (csu, data timing, 545-1; docs/reference.md), rounded up.
GRID_SLACK = 1 + 1e-4
SETUPS = [(s, t) for s in ("winter", "csu") for t in ("paper", "data")]


# ---- the independent route ------------------------------------------------------

def independent_coeffs(table, knots, states, interior) -> np.ndarray:
    """Segment coefficients of ``tau**j`` by plain numpy solves (no kernels, no SymPy)."""
    if table.couplings:
        return solve_coupled_dense(table, knots, states, interior)
    n = len(table.segments)
    values = segment_values(table, states, interior, (len(knots) - 1) // n)
    out = np.zeros((len(knots) - 1, table.max_degree + 1))
    for i, ys in enumerate(values):
        segment = table.segments[i % n]
        out[i, :segment.degree + 1] = solve_numpy(segment, knots[i + 1] - knots[i], ys)
    return out


def independent_pvaj(coeffs, knots, t) -> np.ndarray:
    """P, V, A, J with NumPy; a time on an interior knot belongs to the right segment."""
    segment = np.clip(np.searchsorted(knots, t, side="right") - 1, 0, len(knots) - 2)
    out = np.empty((len(t), 4))
    for k, (s, x) in enumerate(zip(segment, t, strict=True)):
        for r in range(4):
            out[k, r] = npoly.polyval(x - knots[s], npoly.polyder(coeffs[s], r))
    return out


class Setup:
    """One shipped stride at one timing: the model, knots, grid and every table's plan."""

    def __init__(self, stride_name: str, timing: str):
        stride = builtin_stride(stride_name)
        fitted = FourierReference.fit(stride)
        if timing == "paper":
            self.model, self.knots = fitted.scaled(PAPER_CYCLE), PAPER_KNOTS
        else:
            self.model, self.knots = fitted, gait_plan(stride.duration, stride.toe_off)
        self.grid = np.linspace(0.0, self.knots[-1], GRID)
        self.reference = self.model.pvaj(self.grid)
        self.plans = {}
        for name in pspb_codegen.tables():
            table = pspb_codegen.table(name)
            states, interior = plan_inputs(table, self.model, self.knots)
            self.plans[name] = (table, states, interior)

    def product_samples(self, name: str) -> np.ndarray:
        _, states, interior = self.plans[name]
        return pspb_codegen.load(name).trajectory(self.knots, states, interior, self.grid)

    def independent_coeffs(self, name: str) -> np.ndarray:
        table, states, interior = self.plans[name]
        return independent_coeffs(table, self.knots, states, interior)


@pytest.fixture(scope="module")
def setups() -> dict[tuple[str, str], Setup]:
    return {key: Setup(*key) for key in SETUPS}


def rmse_of(samples, reference) -> dict[str, float]:
    e = np.asarray(samples) - np.asarray(reference)
    return {"position": float(np.sqrt(np.mean(e[:, 0] ** 2))),
            "velocity": float(np.sqrt(np.mean(e[:, 1] ** 2)))}


def checks_of(setup: Setup) -> dict:
    samples = {n: setup.product_samples(n) for n in setup.plans}
    rmse = {n: rmse_of(s, setup.reference) for n, s in samples.items()}
    return pc.paper_checks_record(setup.knots, setup.reference, samples, rmse, PAPER_RESULTS)


# ---- the bound --------------------------------------------------------------------

def continuous_integrals(setup: Setup, coeffs) -> np.ndarray:
    """``(n_segments, 2)``: ∫e² and ∫e′² on each segment, Simpson on 4001 points."""
    out = []
    for i in range(len(setup.knots) - 1):
        tau = np.linspace(0.0, setup.knots[i + 1] - setup.knots[i], 4001)
        t = setup.knots[i] + tau
        e = npoly.polyval(tau, coeffs[i]) - setup.model.derivative(t, 0)
        de = npoly.polyval(tau, npoly.polyder(coeffs[i])) - setup.model.derivative(t, 1)
        out.append((simpson(e**2, x=tau), simpson(de**2, x=tau)))
    return np.array(out)


@pytest.mark.parametrize("key", SETUPS, ids=lambda k: "-".join(k))
def test_wirtinger_bound_holds_for_every_scored_table(setups, key):
    setup = setups[key]
    checks = checks_of(setup)
    t_max = float(np.diff(setup.knots).max())
    assert set(checks["ours"]) == set(setup.plans)
    for name, ours in checks["ours"].items():
        assert ours["bound_s"] == pytest.approx(t_max / math.pi, rel=1e-15)
        coeffs = setup.independent_coeffs(name)
        # Independent: the report's ratio from numpy-solved polynomials on the grid.
        expected = rmse_of(independent_pvaj(coeffs, setup.knots, setup.grid), setup.reference)
        assert ours["ratio_s"] == pytest.approx(expected["position"] / expected["velocity"],
                                                rel=1e-9)
        # Wirtinger itself, segment by segment, on the continuous error.
        integrals = continuous_integrals(setup, coeffs)
        durations = np.diff(setup.knots)
        assert (integrals[:, 0] <= (durations / math.pi) ** 2 * integrals[:, 1]).all(), name
        continuous = math.sqrt(integrals[:, 0].sum() / integrals[:, 1].sum())
        assert continuous <= ours["bound_s"]
        # The 101-sample grid samples the integrals: within the measured slack.
        assert ours["ratio_s"] <= GRID_SLACK * continuous
        assert ours["ratio_s"] <= ours["bound_s"], name


@pytest.mark.parametrize("key", SETUPS, ids=lambda k: "-".join(k))
def test_434_2_is_the_only_paper_table_consistent_with_the_bound(setups, key):
    knots = setups[key].knots
    verdicts = pc.paper_verdicts(PAPER_RESULTS, knots)
    bound = float(np.diff(knots).max()) / math.pi
    for name, row in PAPER_RESULTS.items():
        ratio = row["position"][0] / row["velocity"][0]
        assert verdicts[name] == {"paper_ratio_s": pytest.approx(ratio, rel=1e-15),
                                  "bound_s": pytest.approx(bound, rel=1e-15),
                                  "consistent": ratio <= bound}
    assert [n for n, v in verdicts.items() if v["consistent"]] == ["434-2"]


def test_paper_ratios_and_break_factors_at_the_paper_timing():
    verdicts = pc.paper_verdicts(PAPER_RESULTS, PAPER_KNOTS)
    assert pc.wirtinger_bound(PAPER_KNOTS) == pytest.approx(0.36 / math.pi)
    factors = {n: v["paper_ratio_s"] / v["bound_s"] for n, v in verdicts.items()}
    # The figures: ratios 2.14, 0.080, 3.50, 0.24, 280, 142 s against 0.115 s.
    assert factors["434-2"] < 1 < factors["545-2"] < 3 < factors["434-1"]
    assert 2000 < factors["656-1"] < 2500 and 1000 < factors["656-2"] < 1500


# ---- the signed sum ---------------------------------------------------------------

def test_signed_sum_by_hand():
    reference = np.zeros((4, 4))
    samples = np.array([[1.0, 3, 0, -1], [2, -3, 0, -1], [-1, 1, 0, -1], [0, 0, 0, -1]])
    values = pc.signed_sum(samples, reference)
    assert values["position"] == {"sum_rmse": pytest.approx(math.sqrt(4 / 4)),
                                  "sum_ade": pytest.approx(2 / 4)}
    assert values["velocity"]["sum_rmse"] == pytest.approx(1 / 2)
    assert values["acceleration"] == {"sum_rmse": 0.0, "sum_ade": 0.0}
    assert values["jerk"]["sum_rmse"] / values["jerk"]["sum_ade"] == pytest.approx(math.sqrt(4))
    with pytest.raises(ValueError, match="equal"):
        pc.signed_sum(samples, np.zeros((3, 4)))


def random_trajectories(pair, knots, grid, rng, trials=6):
    """Velocity sums of both tables of ``pair`` on random states and interior values."""
    a, b = (pspb_codegen.load(n) for n in pair)
    reference = np.zeros((len(grid), 4))
    for _ in range(trials):
        states = rng.normal(size=(len(knots), 4)) * [10.0, 100.0, 1e3, 1e4]
        phases = (len(knots) - 1) // a.N_SEGMENTS
        va = a.trajectory(knots, states, rng.normal(size=a.N_INTERIOR * phases) * 10, grid)
        vb = b.trajectory(knots, states, rng.normal(size=b.N_INTERIOR * phases) * 10, grid)
        yield (pc.signed_sum(va, reference)["velocity"]["sum_rmse"],
               pc.signed_sum(vb, reference)["velocity"]["sum_rmse"])


@pytest.mark.parametrize("pair", pc.TIED_PAIRS, ids="/".join)
def test_velocity_ties_on_a_grid_whose_knots_are_grid_points(pair):
    grid = np.linspace(0.0, PAPER_CYCLE, GRID)
    assert pc.knots_on_grid(PAPER_KNOTS, GRID)
    for va, vb in random_trajectories(pair, PAPER_KNOTS, grid, np.random.default_rng(16)):
        assert pc.relative_difference(va, vb) <= 1e-9, (va, vb)


@pytest.mark.parametrize("pair", pc.TIED_PAIRS, ids="/".join)
@pytest.mark.parametrize(("knot", "shift"), [(1, 0.003), (4, -0.004)])
def test_velocity_ties_break_when_a_knot_leaves_the_grid(pair, knot, shift):
    knots = PAPER_KNOTS.copy()
    knots[knot] += shift
    grid = np.linspace(0.0, PAPER_CYCLE, GRID)
    assert not pc.knots_on_grid(knots, GRID)
    for va, vb in random_trajectories(pair, knots, grid, np.random.default_rng(16)):
        assert pc.relative_difference(va, vb) > 1e-6, (va, vb)


def test_545_pair_does_not_tie():
    grid = np.linspace(0.0, PAPER_CYCLE, GRID)
    for va, vb in random_trajectories(("545-1", "545-2"), PAPER_KNOTS, grid,
                                      np.random.default_rng(16)):
        assert pc.relative_difference(va, vb) > 1e-4, (va, vb)


@pytest.mark.parametrize("pair", [*pc.TIED_PAIRS, *pc.UNTIED_PAIRS], ids="/".join)
def test_bump_velocity_sums_to_zero_by_the_independent_route(setups, pair):
    """The mechanism itself: Σ over the grid of v_a − v_b vanishes for the tied pairs only."""
    setup = setups["winter", "paper"]
    va, vb = (independent_pvaj(setup.independent_coeffs(n), setup.knots, setup.grid)[:, 1]
              for n in pair)
    ratio = abs(np.sum(va - vb)) / np.sum(np.abs(va - vb))
    assert (ratio < 1e-10) == (pair in pc.TIED_PAIRS), ratio


@pytest.mark.parametrize("key", SETUPS, ids=lambda k: "-".join(k))
def test_paper_checks_values_and_shape(setups, key):
    setup = setups[key]
    checks = json.loads(json.dumps(checks_of(setup)))
    assert set(checks) == {"wirtinger", "ours", "signed_sum"}
    assert set(checks["wirtinger"]) == set(PAPER_RESULTS) == set(checks["signed_sum"])
    for name, row in checks["signed_sum"].items():
        samples = independent_pvaj(setup.independent_coeffs(name), setup.knots, setup.grid)
        e = samples - setup.reference
        for r, q in enumerate(("position", "velocity", "acceleration", "jerk")):
            total = e[:, r].sum()
            # A cancelling sum: compare at the size of its terms, not of the result.
            scale = np.abs(e[:, r]).sum()
            assert abs(row[q]["sum_rmse"] - abs(total) / math.sqrt(GRID)) <= 1e-9 * scale
            assert abs(row[q]["sum_ade"] - abs(total) / GRID) <= 1e-9 * scale / GRID
            assert (row[q]["paper_rmse"], row[q]["paper_ade"]) == tuple(PAPER_RESULTS[name][q])


def test_winter_paper_timing_ties_and_the_section(setups):
    setup = setups["winter", "paper"]
    checks = json.loads(json.dumps(checks_of(setup)))
    velocity = {n: r["velocity"]["sum_rmse"] for n, r in checks["signed_sum"].items()}
    for a, b in pc.TIED_PAIRS:
        # Rounding of a sum that cancels to ~1e-4 of its terms: 1e-8, not 1e-9, relative.
        assert pc.relative_difference(velocity[a], velocity[b]) < 1e-7
    assert pc.relative_difference(velocity["545-1"], velocity["545-2"]) > 0.1
    assert velocity["656-1"] < velocity["434-1"] / 100
    text = "\n".join(pc.paper_checks_section(checks, setup.knots, GRID, PAPER_RESULTS))
    assert text.startswith("## What the paper's numbers can be\n")
    assert "T_max = 0.360 s, so the bound is 0.1146 s" in text
    assert text.count("| breaks it ") == 5 and "| 434-2 | 0.0172 | 0.2141 |" in text
    assert "5 of the 6 published tables break the bound" in text
    assert "each respects its own bound" in text and "every knot is a grid point" in text
    assert f"- 434-1 {velocity['434-1']:#.5g} and 434-2 {velocity['434-2']:#.5g} deg/s tie" in text
    assert "- 545-1" in text and "deg/s do not tie" in text
    assert "reproduces the paper's pattern of ties" in text


def test_section_off_the_grid_says_the_ties_break(setups):
    setup = setups["csu", "data"]
    assert not pc.knots_on_grid(setup.knots, GRID)
    text = "\n".join(pc.paper_checks_section(checks_of(setup), setup.knots, GRID, PAPER_RESULTS))
    assert "not every knot is a grid point" in text
    assert "does not reproduce the paper's pattern of ties" in text
    assert "deg/s tie (" not in text and text.count("do not tie (") == 3


def test_bad_knots_are_refused():
    for knots in ([0.0], [0.0, 0.5, 0.5], [[0.0, 1.0]]):
        with pytest.raises(ValueError, match="strictly increasing"):
            pc.wirtinger_bound(knots)
