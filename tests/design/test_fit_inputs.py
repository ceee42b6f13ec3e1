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
