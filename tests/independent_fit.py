"""The independent route for test_fit.py: fit.json recomputed without pspb_codegen.

The tables come from the preset TOML (``independent.preset_tables``), the
reference from the stride CSV (``independent.Fourier``); each segment is one
``numpy.linalg.solve`` of the constraints the table defines, with the values
``fit.json`` gives.
"""

from __future__ import annotations

import math

import independent as ind
import numpy as np


def power_row(degree: int, tau: float, order: int) -> np.ndarray:
    """``d^order/dτ^order τ^j`` at ``τ``, ``j = 0..degree``."""
    return np.array([math.perm(j, order) * tau ** (j - order) if j >= order else 0.0
                     for j in range(degree + 1)])


def solve_inputs(name: str, knots, states, interior, spec: dict | None = None) -> ind.Piecewise:
    """The trajectory of an uncoupled table from its knot states and interior values.

    ``spec``: the table as ``independent.toml_tables`` reads it (default: the preset ``name``).
    """
    segments = (spec or ind.preset_tables()[name])["segments"]
    states = np.asarray(states)
    coeffs, slot = [], 0
    for i in range(len(knots) - 1):
        degree, pins = segments[i % len(segments)]
        duration = knots[i + 1] - knots[i]
        rows, values = [], []
        for at, order in pins:
            rows.append(power_row(degree, float(at) * duration, order))
            if at == 0:
                values.append(states[i, order])
            elif at == 1:
                values.append(states[i + 1, order])
            else:
                values.append(interior[slot])
                slot += 1
        coeffs.append(np.linalg.solve(np.array(rows), np.array(values)))
    return ind.Piecewise(np.asarray(knots, dtype=float), coeffs)


def reference(stride: str, timing: str = "paper") -> tuple[ind.Fourier, np.ndarray, np.ndarray,
                                                           np.ndarray]:
    """Model, timing's knots, recorded sample times on the planned cycle, recorded angles."""
    time, angle, toe_off = ind.stride(stride)
    model = ind.Fourier.fit(time, angle)
    if timing == "paper":
        scale = 1.0 / (time[-1] - time[0])
        return model.timed(1.0), ind.gait_knots(1.0, 0.6), time * scale, angle
    return model, ind.gait_knots(model.cycle, toe_off), time, angle


def interior_times(name: str, knots) -> list[tuple[float, int]]:
    """Time and order of every interior constraint, in (segment, constraint) order."""
    segments = ind.preset_tables()[name]["segments"]
    out = []
    for i in range(len(knots) - 1):
        for at, order in segments[i % len(segments)][1]:
            if 0 < at < 1:
                out.append((knots[i] + float(at) * (knots[i + 1] - knots[i]), order))
    return out
