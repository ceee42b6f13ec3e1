"""The fit's inner least squares (``pspb_codegen.kernels.fit_batch_error``, ``fit_response``).

Expected values come from ``independent_fit.solve_inputs`` (one ``numpy.linalg.solve``
per segment of the constraints in the preset TOML) and ``numpy.linalg.lstsq`` on the
weighted design matrix: nothing from ``pspb_codegen`` computes them.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from independent_fit import reference, solve_inputs

import pspb_codegen
from pspb_codegen.kernels import FitScorer, fit_batch_error, fit_response

T = np.linspace(0.0, 1.0, 101)


def problem(name: str, seed: int):
    """Knots, states, interior, free states and interior of a table, off Winter's stride."""
    model, knots, _, _ = reference("winter")
    rng = np.random.default_rng(seed)
    columns = pspb_codegen.load(name).STATE_COLUMNS
    states = np.stack([model(knots, r) for r in range(columns)], axis=1)
    states *= rng.uniform(0.5, 1.5, states.shape)
    interior = rng.normal(size=2 * pspb_codegen.load(name).N_INTERIOR)
    free_states = np.array([[i, r] for i in range(len(knots)) for r in range(1, min(3, columns))],
                           dtype=np.int64)
    free_interior = np.arange(min(1, len(interior)), dtype=np.int64)
    return model, knots, states, interior, free_states, free_interior


def independent_samples(name, knots, states, interior):
    return solve_inputs(name, knots, states, interior).pvaj(T)


def independent_least_squares(name, knots, states, interior, free_states, free_interior,
                              target, weights):
    """The minimum by lstsq on the samples of each free input alone (independent solver)."""
    n_s = len(free_states)
    zero_s, zero_i = states.copy(), interior.copy()
    zero_s[free_states[:, 0], free_states[:, 1]] = 0.0
    zero_i[free_interior] = 0.0
    base = independent_samples(name, knots, zero_s, zero_i)
    columns = []
    for j in range(n_s + len(free_interior)):
        unit_s, unit_i = np.zeros_like(states), np.zeros_like(interior)
        if j < n_s:
            unit_s[free_states[j, 0], free_states[j, 1]] = 1.0
        else:
            unit_i[free_interior[j - n_s]] = 1.0
        columns.append((independent_samples(name, knots, unit_s, unit_i)
                        * np.sqrt(weights)).ravel())
    design = np.stack(columns, axis=1)
    residual = ((target - base) * np.sqrt(weights)).ravel()
    u, *_ = np.linalg.lstsq(design, residual, rcond=None)
    return float(np.sum((design @ u - residual) ** 2))


@pytest.mark.parametrize("name", ["545-2", "656-1", "434-1"])
def test_fit_response_is_the_affine_map_of_the_trajectory(name):
    kernel = pspb_codegen.load(name)
    _, knots, states, interior, free_states, free_interior = problem(name, 5)
    base, response = fit_response(kernel, knots, states, interior, free_states,
                                  free_interior, T)
    u = np.r_[[states[i, r] for i, r in free_states], interior[free_interior]]
    expected = independent_samples(name, knots, states, interior)
    affine = base + np.einsum("j,jsr->sr", u, response)
    for r in range(4):
        scale = np.abs(expected[:, r]).max()
        np.testing.assert_allclose(affine[:, r], expected[:, r], rtol=0, atol=1e-9 * scale,
                                   err_msg=f"{name} order {r}")


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 2**32 - 1), name=st.sampled_from(["545-2", "656-1", "434-2"]),
       weights=st.sampled_from([(1.0, 0.0, 0.0, 0.0), (1.0, 1e-4, 0.0, 0.0),
                                (1.0, 1e-3, 1e-6, 1e-9), (0.0, 1.0, 0.0, 0.0)]))
def test_fit_batch_error_equals_an_independent_least_squares(seed, name, weights):
    kernel = pspb_codegen.load(name)
    model, knots, states, interior, free_states, free_interior = problem(name, seed % 1000)
    rng = np.random.default_rng(seed)
    knots_b = np.repeat(knots[None], 4, axis=0)
    knots_b[:, [1, 2, 4, 5]] += rng.uniform(-0.03, 0.03, (4, 4))
    states_b = np.repeat(states[None], 4, axis=0)
    interior_b = np.repeat(interior[None], 4, axis=0)
    weights = np.array(weights)
    target = np.stack([model(T, r) for r in range(4)], axis=1)
    solution = np.empty((4, len(free_states) + len(free_interior)))
    error = fit_batch_error(kernel, knots_b, states_b, interior_b, free_states, free_interior,
                            T, target, weights, solution)
    for b in range(4):
        expected = independent_least_squares(name, knots_b[b], states_b[b], interior_b[b],
                                                free_states, free_interior, target, weights)
        # The ridge (1e-10 on the equilibrated normal equations) may only raise the minimum,
        # and by far less than the minimum itself.
        assert expected * (1 - 1e-9) - 1e-12 <= error[b] <= expected * (1 + 1e-6) + 1e-9, (
            b, error[b], expected)
        completed_s, completed_i = states_b[b].copy(), interior_b[b].copy()
        n_s = len(free_states)
        completed_s[free_states[:, 0], free_states[:, 1]] = solution[b, :n_s]
        completed_i[free_interior] = solution[b, n_s:]
        samples = independent_samples(name, knots_b[b], completed_s, completed_i)
        recomputed = float(np.sum(weights * (samples - target) ** 2))
        # The solution itself is not compared: it may differ where the samples barely see an
        # input; what it gives is.
        np.testing.assert_allclose(recomputed, error[b], rtol=1e-8, atol=1e-12)


def test_batch_of_one_equals_each_candidate_alone():
    kernel = pspb_codegen.load("656-2")
    model, knots, states, interior, free_states, free_interior = problem("656-2", 3)
    rng = np.random.default_rng(3)
    knots_b = np.repeat(knots[None], 7, axis=0)
    knots_b[:, [1, 2, 4, 5]] += rng.uniform(-0.03, 0.03, (7, 4))
    states_b, interior_b = np.repeat(states[None], 7, 0), np.repeat(interior[None], 7, 0)
    target = np.stack([model(T, r) for r in range(4)], axis=1)
    weights = np.array([1.0, 1e-4, 0.0, 0.0])
    n_free = len(free_states) + len(free_interior)
    together = np.empty((7, n_free))
    error = fit_batch_error(kernel, knots_b, states_b, interior_b, free_states, free_interior,
                            T, target, weights, together)
    for b in range(7):
        alone = np.empty((1, n_free))
        one = fit_batch_error(kernel, knots_b[b:b + 1], states_b[b:b + 1], interior_b[b:b + 1],
                              free_states, free_interior, T, target, weights, alone)
        assert one[0] == error[b] and (alone[0] == together[b]).all()


def _arguments(name="545-2"):
    kernel = pspb_codegen.load(name)
    model, knots, states, interior, free_states, free_interior = problem(name, 1)
    target = np.stack([model(T, r) for r in range(4)], axis=1)
    n_free = len(free_states) + len(free_interior)
    return kernel, dict(knots_b=knots[None].copy(), states_b=states[None].copy(),
                        interior_b=interior[None].copy(), free_states=free_states,
                        free_interior=free_interior, t=T.copy(), target=target,
                        weights=np.array([1.0, 0.0, 0.0, 0.0]),
                        solution_b=np.empty((1, n_free)))


def _nan_at(key, index):
    def change(arguments):
        arguments[key][index] = np.nan
    return change


BAD = {
    "free state past the knots": (lambda a: a.update(free_states=np.array([[7, 1]])),
                                  "free_states: entry 0 is outside the states"),
    "free state as floats": (lambda a: a.update(free_states=np.array([[1.0, 1.0]])),
                             "free_states: expected a 2-D array of integers"),
    "free interior past the end": (lambda a: a.update(free_interior=np.array([0, 2])),
                                   "free_interior: entry 1 is outside interior"),
    "unsorted times": (lambda a: a.update(t=T[::-1].copy()), "t: must be sorted for a fit"),
    "a time not finite": (_nan_at("t", 5), "t: entry 5 is not finite"),
    "target of the wrong shape": (lambda a: a.update(target=np.zeros((101, 3))),
                                  "target: expected shape (101, 4)"),
    "target not finite": (_nan_at("target", (3, 2)), "target: entry [3, 2] is not finite"),
    "negative weight": (lambda a: a.update(weights=np.array([1.0, -1.0, 0, 0])),
                        "weights: entry 1 is negative"),
    "solution of the wrong shape": (lambda a: a.update(solution_b=np.empty((2, 3))),
                                    "solution_b: expected a writeable C-contiguous float64"),
    "knots not increasing": (lambda a: a["knots_b"].__setitem__((0, 2), 0.05),
                             "knots: not strictly increasing at entry 2"),
    "a state not finite": (_nan_at("states_b", (0, 3, 0)), "states: entry [3, 0] is not finite"),
    "too few knots": (lambda a: a.update(knots_b=a["knots_b"][:, :5].copy()), "knots: expected"),
    "batch sizes differ": (lambda a: a.update(states_b=np.repeat(a["states_b"], 2, axis=0)),
                           "same first dimension"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_input_is_refused_naming_the_argument(case):
    change, message = BAD[case]
    kernel, arguments = _arguments()
    change(arguments)
    solution = arguments["solution_b"]
    before = solution.copy()
    with pytest.raises(kernel.KernelArgumentError) as raised:
        fit_batch_error(kernel, **arguments)
    text = str(raised.value)
    assert message in text and "\n" not in text, text
    if solution.shape == before.shape:
        assert np.array_equal(solution, before, equal_nan=True)  # nothing written


# FitScorer: the same least squares for the many batches of one fit, its fixed arguments
# checked once.  Pinned against fit_batch_error (itself pinned above against lstsq and the
# independent solver): the scorer must give exactly its numbers, and refuse what it refuses.

def _scorer_of(kernel, arguments):
    return FitScorer.checked(kernel, arguments["knots_b"].shape[1],
                             arguments["interior_b"].shape[1], arguments["free_states"],
                             arguments["free_interior"], arguments["t"], arguments["target"],
                             arguments["weights"])


@pytest.mark.parametrize("name", ["545-2", "656-1", "434-2"])
def test_the_scorer_gives_fit_batch_errors_numbers_bit_for_bit(name):
    kernel, arguments = _arguments(name)
    rng = np.random.default_rng(5)
    knots = arguments["knots_b"][0]
    knots_b = np.repeat(knots[None], 9, axis=0)
    knots_b[:, 1:-1] += rng.uniform(-0.02, 0.02, (9, len(knots) - 2))
    states_b = np.repeat(arguments["states_b"], 9, axis=0) * rng.uniform(0.5, 1.5, (9, 1, 1))
    interior_b = np.repeat(arguments["interior_b"], 9, axis=0)
    for weights in ([1.0, 0.0, 0.0, 0.0], [1.0, 1e-3, 1e-6, 0.0]):
        scorer = _scorer_of(kernel, {**arguments, "weights": np.array(weights)})
        error, solution = scorer(knots_b, states_b, interior_b)
        expected = np.empty_like(solution)
        assert np.array_equal(error, fit_batch_error(
            kernel, knots_b, states_b, interior_b, arguments["free_states"],
            arguments["free_interior"], arguments["t"], arguments["target"],
            np.array(weights), expected))
        assert np.array_equal(solution, expected)


@pytest.mark.parametrize("case", ["free state past the knots", "unsorted times",
                                  "target not finite", "negative weight"])
def test_the_scorer_refuses_bad_fixed_arguments_when_made(case):
    change, message = BAD[case]
    kernel, arguments = _arguments()
    change(arguments)
    with pytest.raises(kernel.KernelArgumentError, match=message.replace("[", r"\[")):
        _scorer_of(kernel, arguments)


@pytest.mark.parametrize("case", ["knots not increasing", "a state not finite", "too few knots",
                                  "batch sizes differ"])
def test_the_scorer_refuses_a_bad_batch_naming_the_argument(case):
    change, message = BAD[case]
    kernel, arguments = _arguments()
    scorer = _scorer_of(kernel, arguments)
    change(arguments)
    with pytest.raises(kernel.KernelArgumentError) as raised:
        scorer(arguments["knots_b"], arguments["states_b"], arguments["interior_b"])
    text = str(raised.value)
    assert message in text, text
    assert "\n" not in text


def test_the_scorer_refuses_a_batch_of_other_candidates_naming_the_argument():
    # 10 knots: a batch the 545-2 module takes (three phases), not this 7-knot scorer's.
    kernel, arguments = _arguments()
    scorer = _scorer_of(kernel, arguments)
    knots = np.linspace(0.0, 1.5, 10)[None]
    states = np.zeros((1, 10, kernel.STATE_COLUMNS))
    with pytest.raises(kernel.KernelArgumentError) as raised:
        scorer(knots, states, np.zeros((1, 3 * kernel.N_INTERIOR)))
    assert str(raised.value) == "knots_b: this scorer's candidates have 7 columns, got 10"
