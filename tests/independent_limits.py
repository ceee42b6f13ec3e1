"""Independent peaks of a trajectory, for test_limits.py and test_fit_limits.py.

- kinematic: numpy's companion-matrix roots of the next derivative of each
  segment, both segment ends included (``independent.exact_peaks``);
- dynamic: τ = I θ'' + m g c sin θ (and its rate, and τ θ'), the hip model of
  docs/dynamics.md with literal parameters, on 20 001 samples per segment,
  each local maximum refined by SciPy's bounded Brent.
"""

from __future__ import annotations

import independent as ind
import numpy as np
from independent_dynamics import INERTIA, MGC, RAD
from scipy.optimize import minimize_scalar


def kinematic_peak(trajectory: ind.Piecewise, order: int) -> float:
    return float(np.abs(ind.exact_peaks(trajectory)[order]).max())


def dynamic(trajectory: ind.Piecewise, quantity: str, i: int, tau):
    """Motion-mode torque (N·m), its rate (N·m/s) or power (W) on segment ``i``."""
    p, v, a, j = (trajectory.on(i, tau, r) * RAD for r in range(4))
    torque = INERTIA * a + MGC * np.sin(p)
    if quantity == "torque":
        return torque
    if quantity == "torque_rate":
        return INERTIA * j + MGC * np.cos(p) * v
    return torque * v


def dynamic_peak(trajectory: ind.Piecewise, quantity: str) -> float:
    """max |quantity|: dense samples (segment ends included), local maxima refined."""
    best = 0.0
    for i in range(len(trajectory.knots) - 1):
        duration = trajectory.knots[i + 1] - trajectory.knots[i]
        tau = np.linspace(0.0, duration, 20001)
        size = np.abs(dynamic(trajectory, quantity, i, tau))
        best = max(best, float(size.max()))
        inner = np.flatnonzero((size[1:-1] >= size[:-2]) & (size[1:-1] >= size[2:])) + 1
        for k in inner:
            found = minimize_scalar(lambda x, i=i: -abs(float(dynamic(trajectory, quantity, i,
                                                                      x))),
                                    bounds=(tau[k - 1], tau[k + 1]), method="bounded",
                                    options={"xatol": 1e-13 * duration})
            best = max(best, -found.fun)
    return best
