"""Independent routes for the leg along a gait plan (tests/design/test_leg_gait.py,
tests/dynamics/test_leg_simulation.py): no product code.

- :func:`newton_euler`: the thigh–shank–foot chain's joint torques on a fixed hip,
  distal to proximal, each segment's Newton and Euler equations in plain numpy, the
  segment accelerations written out by hand (not the product's SymPy derivation);
- :func:`polynomial_pvaj`: a plan's P, V, A, J from its coefficients by numpy's own
  polynomial derivatives (not the kernels' or ``kernels/evaluation.py``).
"""

from __future__ import annotations

import numpy as np

#: The map from joint angles to absolute segment angles (thigh, shank, foot), pelvis upright.
SEGMENT_ANGLES = np.array([[1.0, 0.0, 0.0], [1.0, -1.0, 0.0], [1.0, -1.0, 1.0]])


def _down(theta):
    """Unit vector along a segment, pointing down at θ = 0 (CCW from the downward vertical)."""
    return np.stack([np.sin(theta), -np.cos(theta)], axis=-1)


def _turned(theta):
    """d/dθ of :func:`_down`: the segment's direction turned +90°."""
    return np.stack([np.cos(theta), np.sin(theta)], axis=-1)


def _cross(a, b):
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def parameters(model) -> dict:
    """The short names of a LegModel's fields (read as plain attributes)."""
    return {"m1": model.thigh_mass, "m2": model.shank_mass, "m3": model.foot_mass,
            "L1": model.thigh_length, "L2": model.shank_length, "c1": model.thigh_com,
            "c2": model.shank_com, "fa": model.foot_com_forward, "fu": model.foot_com_up,
            "I1": model.thigh_inertia, "I2": model.shank_inertia, "I3": model.foot_inertia,
            "g": model.gravity}


def ankle_position(p: dict, q) -> np.ndarray:
    """The ankle relative to the hip, (n, 2)."""
    th = np.atleast_2d(q) @ SEGMENT_ANGLES.T
    return p["L1"] * _down(th[:, 0]) + p["L2"] * _down(th[:, 1])


def newton_euler(p: dict, q, qd, qdd, load=None) -> np.ndarray:
    """Joint torques (n, 3): hip flexor, knee flexor, ankle dorsiflexor moments positive.

    ``load`` (n, 5): force (fx, fy) on the foot at (px, py) relative to the hip, plus a
    free moment mz.  Distal to proximal: the foot's equations give the ankle's force and
    moment, the shank's the knee's, the thigh's the hip's; the generalised forces of
    (hip, knee, ankle) are (M_hip, −M_knee, M_ankle) since θ_shank = θ_thigh − q_knee.
    """
    q, qd, qdd = (np.atleast_2d(np.asarray(x, float)) for x in (q, qd, qdd))
    th, w, al = q @ SEGMENT_ANGLES.T, qd @ SEGMENT_ANGLES.T, qdd @ SEGMENT_ANGLES.T

    def relative_acceleration(length, i):  # of the point length·down(θ_i) about its origin
        return length * (al[:, i, None] * _turned(th[:, i]) - w[:, i, None] ** 2 * _down(th[:, i]))

    knee, a_knee = p["L1"] * _down(th[:, 0]), relative_acceleration(p["L1"], 0)
    ankle = knee + p["L2"] * _down(th[:, 1])
    a_ankle = a_knee + relative_acceleration(p["L2"], 1)
    c1, a1 = p["c1"] * _down(th[:, 0]), relative_acceleration(p["c1"], 0)
    c2, a2 = knee + p["c2"] * _down(th[:, 1]), a_knee + relative_acceleration(p["c2"], 1)
    forward, up = _turned(th[:, 2]), -_down(th[:, 2])
    c3 = ankle + p["fa"] * forward + p["fu"] * up
    a3 = (a_ankle + p["fa"] * (al[:, 2, None] * up - w[:, 2, None] ** 2 * forward)
          + p["fu"] * (-al[:, 2, None] * forward - w[:, 2, None] ** 2 * up))
    gravity = np.array([0.0, -p["g"]])
    load = np.zeros((len(q), 5)) if load is None else np.atleast_2d(np.asarray(load, float))
    force, point, free = load[:, :2], load[:, 2:4], load[:, 4]
    f_ankle = p["m3"] * (a3 - gravity) - force          # shank on foot
    m_ankle = (p["I3"] * al[:, 2] - _cross(ankle - c3, f_ankle) - _cross(point - c3, force)
               - free)
    f_knee = p["m2"] * (a2 - gravity) + f_ankle          # thigh on shank
    m_knee = p["I2"] * al[:, 1] + m_ankle - _cross(knee - c2, f_knee) + _cross(ankle - c2, f_ankle)
    f_hip = p["m1"] * (a1 - gravity) + f_knee             # pelvis on thigh
    m_hip = p["I1"] * al[:, 0] + m_knee - _cross(-c1, f_hip) + _cross(knee - c1, f_knee)
    return np.stack([m_hip, -m_knee, m_ankle], axis=1)


def polynomial_pvaj(coefficients, knots, t) -> np.ndarray:
    """(len(t), 4): P, V, A, J of a piecewise polynomial whose segment i has the
    coefficients ``coefficients[i, j]`` of (t − knots[i])**j; a time on a knot belongs
    to the segment on its right (the last knot to the last segment)."""
    coefficients, knots, t = (np.asarray(x, float) for x in (coefficients, knots, t))
    segment = np.clip(np.searchsorted(knots, t, side="right") - 1, 0, len(knots) - 2)
    out = np.empty((len(t), 4))
    for i in np.unique(segment):
        rows = segment == i
        poly = np.polynomial.Polynomial(coefficients[i])
        for r in range(4):
            out[rows, r] = poly.deriv(r)(t[rows] - knots[i]) if r else poly(t[rows] - knots[i])
    return out
