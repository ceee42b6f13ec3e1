"""Generated kernels against the constraints and against independent solves.

Every preset and the user tables of ``conftest.py`` are drawn with random
values and segment durations from 1e-3 s to 1e3 s (hypothesis).  Errors are
measured in normalised time (see ``reference.natural_scale``).
"""

from __future__ import annotations

from fractions import Fraction
from itertools import pairwise

import independent
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from reference import (
    derivative_exact,
    falling,
    natural_scale,
    segment_values,
    solve_exact,
    solve_numpy,
)
from scipy.interpolate import BPoly

import pspb_codegen

TABLES = [*pspb_codegen.tables(), "767-s", "odd_interior", "snap8", "t_only"]
#: Tables whose segments are solved one at a time (the coupled ones have
#: their own dense reference in test_coupled.py).
UNCOUPLED = [name for name in TABLES
             if name not in pspb_codegen.tables() or not pspb_codegen.table(name).coupled]
PROPERTY = settings(max_examples=40, deadline=None,
                    suppress_health_check=[HealthCheck.function_scoped_fixture])
# Zero or 1e-6 <= |value| <= 10: values near the underflow threshold lose
# relative precision in any floating-point evaluation (h**6 * 1e-308 is
# subnormal), which says nothing about the kernels.
VALUES = st.one_of(
    st.just(0.0),
    st.floats(1e-6, 10).flatmap(lambda v: st.sampled_from([v, -v])),
)


@st.composite
def inputs(draw, table, max_phases=2):
    """Knots, states and interior values for ``table`` over 1 or 2 phases."""
    n_phases = draw(st.integers(1, max_phases))
    n_segments = n_phases * len(table.segments)
    if table.coupled:
        # One scale per draw (1e-3 .. 1e3 s), segments within a factor 10 of
        # each other: the joint system's conditioning grows with the ratio of
        # adjacent durations (docs/tables.md gives the measured effect).
        scale = draw(st.floats(-3, 3))
        exponents = [scale + r for r in draw(st.lists(st.floats(-1, 0), min_size=n_segments,
                                                      max_size=n_segments))]
    else:
        exponents = draw(st.lists(st.floats(-3, 3), min_size=n_segments, max_size=n_segments))
    start = draw(st.floats(-100, 100))
    knots = start + np.concatenate([[0.0], np.cumsum([10.0**e for e in exponents])])
    # Durations stay in [1e-3, 1e3] up to the rounding of the knots themselves.
    extra_columns = draw(st.integers(0, 2))
    states = draw(arrays(np.float64, (n_segments + 1, table.state_columns + extra_columns),
                         elements=VALUES))
    interior = draw(arrays(np.float64, (n_phases * table.interior_per_phase,), elements=VALUES))
    return n_phases, knots, states, interior


def durations(knots):
    """Exact durations defined by float knots."""
    return [Fraction(b) - Fraction(a) for a, b in pairwise(knots)]


def per_segment(table, knots, states, interior, n_phases):
    segments = [table.segments[i % len(table.segments)] for i in range(len(knots) - 1)]
    return zip(segments, durations(knots), segment_values(table, states, interior, n_phases),
               strict=True)


@pytest.mark.parametrize("name", TABLES)
@PROPERTY
@given(data=st.data())
def test_every_constraint_holds(name, data, kernels, all_tables):
    """(a) Each constraint holds to 1e-9 of its natural scale."""
    table, kernel = all_tables[name], kernels[name]
    n_phases, knots, states, interior = data.draw(inputs(table))
    coeffs = kernel.coefficients(knots, states, interior)
    assert coeffs.shape == (len(knots) - 1, table.max_degree + 1)
    rows = list(per_segment(table, knots, states, interior, n_phases))
    scales = [natural_scale(s, float(d), v) for s, d, v in rows]
    if table.coupled:  # a coupled segment depends on every value of its phase
        n = len(table.segments)
        scales = [max(scales[i - i % n:i - i % n + n]) for i in range(len(scales))]
    for i, (segment, duration, values) in enumerate(rows):
        scale = scales[i]
        assert not coeffs[i, segment.degree + 1:].any(), "padding must be zero"
        for c, y in zip(segment.constraints, values, strict=True):
            got = derivative_exact(coeffs[i, :segment.degree + 1], c.at * duration, c.order)
            residual = abs(float(got - Fraction(y))) * float(duration) ** c.order
            assert residual <= 1e-9 * scale, (i, c.label(), residual, scale)


@pytest.mark.parametrize("name", UNCOUPLED)
@PROPERTY
@given(data=st.data())
def test_agrees_with_exact_rationals_and_numpy_solve(name, data, kernels, all_tables):
    """(b) Coefficients agree with exact Gaussian elimination and with numpy."""
    table, kernel = all_tables[name], kernels[name]
    n_phases, knots, states, interior = data.draw(inputs(table))
    coeffs = kernel.coefficients(knots, states, interior)
    for i, (segment, duration, values) in enumerate(
            per_segment(table, knots, states, interior, n_phases)):
        scale = natural_scale(segment, float(duration), values)
        exact = solve_exact(segment, duration, [Fraction(y) for y in values])
        approx = solve_numpy(segment, float(duration), values)
        for j, a_exact in enumerate(exact):
            weight = float(duration) ** j  # compare normalised coefficients
            assert abs(float(Fraction(coeffs[i, j]) - a_exact)) * weight <= 1e-12 * scale, (i, j)
            assert abs(approx[j] - float(a_exact)) * weight <= 1e-8 * scale, (i, j)


@pytest.mark.parametrize("name", TABLES)
@PROPERTY
@given(data=st.data())
def test_evaluate_matches_the_coefficients(name, data, kernels, all_tables):
    """evaluate() is the polynomial of coefficients(), derivative by derivative."""
    table, kernel = all_tables[name], kernels[name]
    _, knots, states, interior = data.draw(inputs(table))
    coeffs = kernel.coefficients(knots, states, interior)
    fractions = data.draw(st.lists(st.floats(0, 1), min_size=1, max_size=20))
    t = knots[0] + (knots[-1] - knots[0]) * np.array(fractions)
    out = kernel.evaluate(coeffs, knots, t)
    assert out.shape == (len(t), 4)
    for row, x in enumerate(t):
        i = min(max(np.searchsorted(knots, x, side="right") - 1, 0), len(knots) - 2)
        tau = Fraction(x) - Fraction(knots[i])
        for r in range(4):
            exact = derivative_exact(coeffs[i], tau, r)
            # Horner's error bound: a few ulps of the sum of |terms|.
            size = sum(abs(float(a)) * falling(j, r) * abs(float(tau)) ** (j - r)
                       for j, a in enumerate(coeffs[i]) if j >= r)
            assert abs(out[row, r] - float(exact)) <= 1e-13 * size + 1e-300, (row, r)


@pytest.mark.parametrize("name", ["434-1", "656-1"])
@PROPERTY
@given(data=st.data())
def test_agrees_with_scipy_bpoly(name, data, kernels, all_tables):
    """(c) 434-1 and 656-1 take all knot derivatives from both sides, as BPoly does."""
    table, kernel = all_tables[name], kernels[name]
    n_phases, knots, states, interior = data.draw(inputs(table))
    n = len(table.segments)
    counts = []  # how many derivatives each knot contributes
    for i in range(len(knots)):
        left = len(table.segments[(i - 1) % n].end) if i > 0 else 0
        right = len(table.segments[i % n].start) if i < len(knots) - 1 else 0
        assert not (left and right) or left == right
        counts.append(max(left, right))
    bpoly = BPoly.from_derivatives(knots, [states[i, :k] for i, k in enumerate(counts)])
    t = np.linspace(knots[0], knots[-1], 101)
    out = kernel.trajectory(knots, states, interior, t)
    segment = np.clip(np.searchsorted(knots, t, side="right") - 1, 0, len(knots) - 2)
    for r in range(4):
        expected = bpoly(t, nu=r)
        for row, i in enumerate(segment):
            base = table.segments[i % n]
            duration = knots[i + 1] - knots[i]
            values = segment_values(table, states, interior, n_phases)[i]
            scale = natural_scale(base, duration, values) / duration**r
            assert abs(out[row, r] - expected[row]) <= 1e-8 * scale, (r, row)


def test_times_on_knots_belong_to_the_right_segment(kernels):
    kernel = kernels["656-1"]
    knots = np.array([0.0, 0.12, 0.48, 0.6, 0.68, 0.92, 1.0])
    states = np.random.default_rng(1).normal(size=(7, 4))
    coeffs = kernel.coefficients(knots, states, np.empty(0))
    out = kernel.evaluate(coeffs, knots, knots)
    for i in range(len(knots) - 1):
        # tau = 0 on segment i: P, V, A, J are r! * a_r exactly.
        assert list(out[i]) == [coeffs[i, 0], coeffs[i, 1], 2 * coeffs[i, 2], 6 * coeffs[i, 3]]
    # The last knot belongs to the last segment: its end values.
    np.testing.assert_allclose(out[-1], states[-1], rtol=1e-9, atol=1e-9)


def test_knots_belong_to_the_right_segment_where_derivatives_jump(kernels):
    """Right-continuity, a second route: 545-1 on Winter's stride, where A and J jump.

    The expected one-sided limits come from an independent dense solve
    (``independent.py``); every entry point is evaluated on the knots and one
    ulp before them.
    """
    trajectory, reference, knots = independent.plan("545-1")
    kernel = kernels["545-1"]
    states = np.stack([reference(knots, r) for r in range(4)], axis=1)
    coeffs = trajectory.padded(kernel.MAX_DEGREE + 1)
    inner = knots[1:-1]
    right, left = trajectory.pvaj(inner), np.stack(
        [trajectory(inner, r, "left") for r in range(4)], axis=1)
    # The sides really differ at every knot: A or J jumps by > 100 deg/s², deg/s³.
    assert (np.abs(right - left)[:, 2:].max(axis=1) > 100).all()
    before = np.nextafter(inner, -np.inf)
    routes = {
        "evaluate": lambda t: kernel.evaluate(coeffs, knots, t),
        "trajectory": lambda t: kernel.trajectory(knots, states, np.empty(0), t),
        "evaluate_batch": lambda t: kernel.evaluate_batch(knots[None], states[None],
                                                          np.empty((1, 0)), t)[0],
    }
    scale = np.abs(right).max(axis=0)
    for name, route in routes.items():
        np.testing.assert_allclose(route(inner), right, rtol=0, atol=1e-9 * scale.max(),
                                   err_msg=name)
        np.testing.assert_allclose(route(before), left, rtol=0, atol=1e-9 * scale.max(),
                                   err_msg=name)


def test_times_outside_the_knots_extrapolate_the_end_segments(kernels):
    kernel = kernels["434-1"]
    knots = np.array([1.0, 1.2, 1.5, 2.0])
    states = np.random.default_rng(2).normal(size=(4, 3))
    coeffs = kernel.coefficients(knots, states, np.empty(0))
    t = np.array([-3.0, 0.5, 2.5, 7.0])
    out = kernel.evaluate(coeffs, knots, t)
    for row, (x, i) in enumerate(zip(t, [0, 0, 2, 2], strict=True)):
        poly = np.polynomial.Polynomial(coeffs[i])
        for r in range(4):
            expected = poly.deriv(r)(x - knots[i])
            assert out[row, r] == pytest.approx(expected, rel=1e-12, abs=1e-12)


def test_unsorted_times_give_the_same_samples(kernels):
    kernel = kernels["545-2"]
    knots = np.array([0.0, 0.12, 0.48, 0.6, 0.68, 0.92, 1.0])
    rng = np.random.default_rng(3)
    states = rng.normal(size=(7, 3))
    interior = rng.normal(size=2)
    t = np.linspace(-0.1, 1.1, 121)
    order = rng.permutation(len(t))
    sorted_out = kernel.trajectory(knots, states, interior, t)
    shuffled = kernel.trajectory(knots, states, interior, t[order])
    np.testing.assert_array_equal(shuffled, sorted_out[order])


@pytest.mark.parametrize("name", TABLES)
def test_all_entry_points_agree(name, kernels, all_tables):
    table, kernel = all_tables[name], kernels[name]
    rng = np.random.default_rng(4)
    n_traj, n_phases = 5, 2
    n_knots = n_phases * len(table.segments) + 1
    knots_b = np.cumsum(rng.uniform(0.05, 0.5, size=(n_traj, n_knots)), axis=1)
    states_b = rng.normal(size=(n_traj, n_knots, table.state_columns + 1))
    interior_b = rng.normal(size=(n_traj, n_phases * table.interior_per_phase))
    t = np.linspace(0.0, 2.0, 57)
    batch = kernel.evaluate_batch(knots_b, states_b, interior_b, t)
    assert batch.shape == (n_traj, len(t), 4)
    # FMA contraction is allowed, and LLVM may contract differently where a
    # helper is inlined: agreement is to rounding of each column's size, not
    # bit for bit.
    def same(a, b):
        excess = np.abs(a - b) - 1e-13 * np.abs(b).max(axis=0)
        assert (excess <= 0).all(), np.argwhere(excess > 0)

    sums = kernel.evaluate_batch_sum(knots_b, states_b, interior_b, t)
    for b in range(n_traj):
        args = knots_b[b], states_b[b], interior_b[b]
        coeffs = kernel.coefficients(*args)
        single = kernel.evaluate(coeffs, knots_b[b], t)
        same(batch[b], single)
        # the sums come from their own evaluator (rows, vectorised): to rounding of the terms
        excess = np.abs(sums[b] - single.sum(axis=0)) - 1e-13 * np.abs(single).sum(axis=0)
        assert (excess <= 0).all(), (sums[b], single.sum(axis=0))
        same(kernel.trajectory(*args, t), single)
        out = np.full((len(t), 4), np.nan)
        kernel.trajectory_into(*args, t, out)
        same(out, single)
        into = np.full_like(coeffs, np.nan)
        assert kernel.coefficients_into(*args, into) is into
        same(into, coeffs)
        out[:] = np.nan
        assert kernel.evaluate_into(coeffs, knots_b[b], t, out) is out
        same(out, single)


def test_extra_state_columns_are_ignored_even_when_not_finite(kernels):
    kernel = kernels["434-1"]
    knots = np.array([0.0, 0.2, 0.4, 1.0])
    states = np.random.default_rng(5).normal(size=(4, 5))
    reference = kernel.coefficients(knots, states[:, :3].copy(), np.empty(0))
    states[:, 3:] = np.nan
    np.testing.assert_array_equal(kernel.coefficients(knots, states, np.empty(0)), reference)


def test_kernels_are_callable_from_user_njit_code(kernels):
    from numba import njit

    jitted = kernels["656-2"].njit_kernels
    evaluate, coefficients = jitted.evaluate, jitted.coefficients

    @njit
    def peak_velocity(knots, states, interior, t):
        return np.abs(evaluate(coefficients(knots, states, interior), knots, t)[:, 1]).max()

    knots = np.array([0.0, 0.12, 0.48, 0.6])
    states = np.random.default_rng(6).normal(size=(4, 3))
    interior = np.array([0.3, -0.2])
    t = np.linspace(0, 0.6, 61)
    expected = np.abs(kernels["656-2"].trajectory(knots, states, interior, t)[:, 1]).max()
    assert peak_velocity(knots, states, interior, t) == expected


GOOD_KNOTS = np.array([0.0, 0.12, 0.48, 0.6, 0.68, 0.92, 1.0])


def bad(**changes):
    args = {"knots": GOOD_KNOTS.copy(), "states": np.zeros((7, 3)), "interior": np.zeros(2)}
    args.update(changes)
    return args


@pytest.mark.parametrize(("args", "message"), [
    (bad(knots=np.array([0.0, 0.12, 0.1, 0.6])), "not strictly increasing at entry 2"),
    (bad(knots=np.array([0.0, 0.12, 0.12, 0.6])), "not strictly increasing at entry 2"),
    (bad(knots=np.array([0.0, 0.12, 0.48, 0.6, 0.7])), "expected N_SEGMENTS \\* k \\+ 1"),
    (bad(knots=np.array([0.0, 0.12])), "got 2"),
    (bad(knots=np.array([0.0, np.nan, 0.48, 0.6])), "knots: entry 1 is not finite"),
    (bad(knots=np.array([0.0, 0.12, 0.48, np.inf])), "knots: entry 3 is not finite"),
    (bad(states=np.zeros((6, 3))), "at least 7 rows"),
    (bad(states=np.zeros((7, 2))), "at least 3 columns, got 2"),
    (bad(states=np.where(np.eye(7, 3) > 0, np.nan, 0.0)), r"states: entry \[0, 0\]"),
    (bad(interior=np.zeros(3)), "interior: expected 2 values, got 3"),
    (bad(interior=np.array([0.0, np.inf])), "interior: entry 1 is not finite"),
])
def test_bad_coefficient_inputs_raise_value_error(args, message, kernels):
    kernel = kernels["545-2"]  # 3 state columns, 1 interior value per phase
    with pytest.raises(ValueError, match=message):
        kernel.coefficients(args["knots"], args["states"], args["interior"])
    with pytest.raises(ValueError, match=message):
        kernel.trajectory(args["knots"], args["states"], args["interior"], np.zeros(3))


def test_bad_evaluation_inputs_raise_value_error(kernels):
    kernel = kernels["545-2"]
    states, interior = np.zeros((7, 3)), np.zeros(2)
    coeffs = kernel.coefficients(GOOD_KNOTS, states, interior)
    with pytest.raises(ValueError, match=r"t: entry 1 is not finite"):
        kernel.evaluate(coeffs, GOOD_KNOTS, np.array([0.0, np.nan]))
    with pytest.raises(ValueError, match=r"coeffs: expected shape \(6, 6\), got \(5, 6\)"):
        kernel.evaluate(coeffs[:5], GOOD_KNOTS, np.zeros(2))
    with pytest.raises(ValueError, match=r"out: expected shape \(2, 4\)"):
        kernel.evaluate_into(coeffs, GOOD_KNOTS, np.zeros(2), np.zeros((3, 4)))
    with pytest.raises(ValueError, match=r"out: expected shape \(6, 6\)"):
        kernel.coefficients_into(GOOD_KNOTS, states, interior, np.zeros((6, 5)))
    with pytest.raises(ValueError, match="not strictly increasing"):
        kernel.evaluate(coeffs, GOOD_KNOTS[::-1].copy(), np.zeros(2))
    with pytest.raises(ValueError, match=r"out: expected shape \(2, 4\)"):
        kernel.trajectory_into(GOOD_KNOTS, states, interior, np.zeros(2), np.zeros((2, 3)))


def test_bad_batch_inputs_raise_value_error(kernels):
    kernel = kernels["545-2"]
    knots_b = np.tile(GOOD_KNOTS, (3, 1))
    states_b, interior_b = np.zeros((3, 7, 3)), np.zeros((3, 2))
    t = np.linspace(0, 1, 5)
    assert kernel.evaluate_batch(knots_b, states_b, interior_b, t).shape == (3, 5, 4)
    with pytest.raises(ValueError, match="same first dimension"):
        kernel.evaluate_batch(knots_b, states_b[:2], interior_b, t)
    # The values of all trajectories are checked in one pass, then the
    # culprit is found for the message: both batch kernels.
    for batch in (kernel.evaluate_batch, kernel.evaluate_batch_sum):
        knots_b[2, 3] = knots_b[2, 2]
        with pytest.raises(ValueError, match="not strictly increasing at entry 3"):
            batch(knots_b, states_b, interior_b, t)
        knots_b[2, 3] = 0.6
        states_b[1, 4, 1] = np.nan
        with pytest.raises(ValueError, match=r"states: entry \[4, 1\]"):
            batch(knots_b, states_b, interior_b, t)
        states_b[1, 4, 1] = 0.0
        interior_b[2, 1] = np.inf
        with pytest.raises(ValueError, match="interior: entry 1 is not finite"):
            batch(knots_b, states_b, interior_b, t)
        interior_b[2, 1] = 0.0


def test_a_bad_trajectory_deep_in_a_large_batch_is_found(kernels):
    # 1000 trajectories (256 chunks of 3-4 in the parallel loop), the culprit late.
    kernel = kernels["656-1"]
    n = 1000
    knots_b = np.tile(np.linspace(0.0, 1.0, 7), (n, 1))
    states_b, interior_b = np.zeros((n, 7, 4)), np.zeros((n, 0))
    t = np.linspace(0, 1, 11)
    states_b[777, 5, 2] = np.nan
    for batch in (kernel.evaluate_batch, kernel.evaluate_batch_sum):
        with pytest.raises(ValueError,
                           match=r"^trajectory 777: states: entry \[5, 2\] is not finite$"):
            batch(knots_b, states_b, interior_b, t)
    # The checked njit kernels, which check the whole batch before any work.
    for batch in (kernel.njit_kernels.evaluate_batch, kernel.njit_kernels.evaluate_batch_sum):
        with pytest.raises(ValueError, match=r"^states: entry \[5, 2\] is not finite$"):
            batch(knots_b, states_b, interior_b, t)
