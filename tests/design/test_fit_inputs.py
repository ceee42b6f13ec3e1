"""What the fit's search reads off the reference (``FourierReference.fast_derivatives``).

The search evaluates the reference's Fourier model at every candidate's knots by a
running product of ``e^{iθ}``; pinned here against the model's own
``FourierReference.derivative`` (a cosine and a sine per harmonic), over times inside and
just outside the cycle, every order the tables read, and both strides.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pspb_codegen.design import PlanSettings, load_reference


@pytest.mark.parametrize("stride", ["winter", "csu"])
@settings(max_examples=25, deadline=None)
@given(times=st.lists(st.floats(-0.05, 1.05), min_size=1, max_size=30),
       shape=st.sampled_from([(-1,), (1, -1), (-1, 1)]))
def test_the_reference_read_at_the_knots_is_the_models(stride, times, shape):
    model = load_reference(PlanSettings(reference=stride)).model
    t = np.array(times).reshape(shape) * model.duration
    values = model.fast_derivatives(t, (0, 1, 2, 3))
    assert values.shape == (*t.shape, 4)
    for r in range(4):
        expected = model.derivative(t, r)
        scale = np.max(np.abs(model.derivative(np.linspace(0, model.duration, 201), r)))
        np.testing.assert_allclose(values[..., r], expected, rtol=0, atol=1e-13 * scale)


def test_the_memo_of_scored_points_survives_being_forgotten_mid_batch(monkeypatch):
    # A batch of points already scored and new ones, arriving when the memo is full: it was
    # cleared between telling them apart and looking the seen ones up (a KeyError, found on
    # fit --table 656-1 --max-velocity 195 --max-jerk 1.2e5 --seed 2).  The values must be
    # those of scoring every point afresh.
    from pspb_codegen.design.fit_search import Scores
    from pspb_codegen.design.fitting import fit_problem
    from pspb_codegen.design.planning import plan_builtin

    problem = fit_problem(plan_builtin(load_reference(PlanSettings()), "434-1"))
    monkeypatch.setattr(Scores, "MEMORY", 3)
    rng = np.random.default_rng(2)
    seen, fresh = rng.random((4, len(problem.moving))), rng.random((2, len(problem.moving)))
    scores = Scores(problem)
    scores(seen)
    mixed = np.vstack([seen[:2], fresh, seen[2:]])
    error, violation = scores(mixed)
    expected, _ = problem.score(problem.knots(mixed))
    assert np.array_equal(error, expected) and violation.shape == (0, 6)
