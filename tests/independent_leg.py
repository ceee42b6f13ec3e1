"""An independent planar thigh–shank–foot model: recursive Newton–Euler in plain numpy.

Written from the conventions of docs/leg_model.md only: nothing here imports
``pspb_codegen`` or SymPy.  Lab x forward, y up, CCW positive; absolute
segment angles from the downward vertical θ1 = φ + q_hip, θ2 = θ1 − q_knee,
θ3 = θ2 + q_ankle; the thigh and shank run along (sin θ, −cos θ); the foot's
forward axis is (cos θ3, sin θ3), its up axis (−sin θ3, cos θ3).  The
torques are each joint's moment on the distal segment in the sign of its
coordinate: the hip's and ankle's CCW moment, minus the knee's.

``params`` is the 13-vector (m1, m2, m3, l1, l2, c1, c2, foot forward, foot
up, I1, I2, I3, g); ``base`` (ax, ay, φ, φ', φ''); ``load`` (fx, fy, px,
py, mz) with p relative to the hip.
"""

from __future__ import annotations

import numpy as np


def _cross(a, b):
    return a[0] * b[1] - a[1] * b[0]


def _perp(r):
    """k × r: the planar cross product of a unit CCW rate with r."""
    return np.array([-r[1], r[0]])


def kinematics(params, q, qd, qdd, base):
    """Angles, rates and accelerations of the segments; positions (relative to the hip)
    and accelerations of the joints and centres of mass."""
    l1, l2, c1, c2, cf, cu = params[3:9]
    ax, ay, phi, phid, phidd = base
    theta = np.array([phi + q[0], phi + q[0] - q[1], phi + q[0] - q[1] + q[2]])
    omega = np.array([phid + qd[0], phid + qd[0] - qd[1], phid + qd[0] - qd[1] + qd[2]])
    alpha = np.array([phidd + qdd[0], phidd + qdd[0] - qdd[1],
                      phidd + qdd[0] - qdd[1] + qdd[2]])
    down = [np.array([np.sin(t), -np.cos(t)]) for t in theta[:2]]
    forward = np.array([np.cos(theta[2]), np.sin(theta[2])])
    up = np.array([-np.sin(theta[2]), np.cos(theta[2])])

    def carried(a_ref, k, r):
        # a point fixed on segment k at r from a reference point of that segment
        return a_ref + alpha[k] * _perp(r) - omega[k] ** 2 * r

    hip = np.zeros(2)
    a_hip = np.array([ax, ay])
    knee = hip + l1 * down[0]
    a_knee = carried(a_hip, 0, l1 * down[0])
    ankle = knee + l2 * down[1]
    a_ankle = carried(a_knee, 1, l2 * down[1])
    r3 = cf * forward + cu * up
    centres = [hip + c1 * down[0], knee + c2 * down[1], ankle + r3]
    a_centres = [carried(a_hip, 0, c1 * down[0]), carried(a_knee, 1, c2 * down[1]),
                 carried(a_ankle, 2, r3)]
    return {"theta": theta, "omega": omega, "alpha": alpha, "hip": hip, "knee": knee,
            "ankle": ankle, "centres": centres, "a_centres": a_centres}


def inverse_dynamics(params, q, qd, qdd, base=None, load=None):
    """Joint torques (hip, knee, ankle) of one sample, by recursive Newton–Euler."""
    base = np.zeros(5) if base is None else np.asarray(base, dtype=float)
    load = np.zeros(5) if load is None else np.asarray(load, dtype=float)
    m = params[0:3]
    inertia = params[9:12]
    g = params[12]
    k = kinematics(params, q, qd, qdd, base)
    gravity = [np.array([0.0, -mi * g]) for mi in m]
    force = np.array(load[0:2])
    point = np.array(load[2:4])  # relative to the hip, as the positions here
    mz = load[4]
    centre, accel, alpha = k["centres"], k["a_centres"], k["alpha"]
    # foot: the shank's force f_a and moment n_a on it at the ankle
    f_a = m[2] * accel[2] - force - gravity[2]
    n_a = (inertia[2] * alpha[2] - _cross(k["ankle"] - centre[2], f_a)
           - _cross(point - centre[2], force) - mz)
    # shank: the thigh's force f_k and moment n_k on it at the knee; -f_a, -n_a at the ankle
    f_k = m[1] * accel[1] + f_a - gravity[1]
    n_k = (inertia[1] * alpha[1] + n_a - _cross(k["knee"] - centre[1], f_k)
           + _cross(k["ankle"] - centre[1], f_a))
    # thigh: the pelvis's force and moment at the hip; -f_k, -n_k at the knee
    f_h = m[0] * accel[0] + f_k - gravity[0]
    n_h = (inertia[0] * alpha[0] + n_k - _cross(k["hip"] - centre[0], f_h)
           + _cross(k["knee"] - centre[0], f_k))
    # generalised forces: the knee angle grows as the shank turns clockwise
    return np.array([n_h, -n_k, n_a])


def inverse_dynamics_rows(params, q, qd, qdd, base=None, load=None):
    """:func:`inverse_dynamics` row by row: ``(n, 3)``; the per-sample loop a user writes."""
    n = len(q)
    base = np.zeros((n, 5)) if base is None else base
    load = np.zeros((n, 5)) if load is None else load
    return np.array([inverse_dynamics(params, q[i], qd[i], qdd[i], base[i], load[i])
                     for i in range(n)])


def mass_matrix(params, q, base=None):
    """M(q) column by column: the torques of unit accelerations minus those of none."""
    zero = np.zeros(3)
    base = np.zeros(5) if base is None else np.array(base, dtype=float)
    still = base.copy()
    still[[0, 1, 3, 4]] = 0.0  # only the pelvis angle stays
    params_0 = np.array(params, dtype=float)
    params_0[12] = 0.0
    bias = inverse_dynamics(params_0, q, zero, zero, still)
    return np.column_stack([inverse_dynamics(params_0, q, zero, np.eye(3)[j], still) - bias
                            for j in range(3)])


def energy(params, q, qd):
    """Kinetic plus potential energy of the leg on a fixed, upright hip, J."""
    k = kinematics(params, q, qd, np.zeros(3), np.zeros(5))
    m = params[0:3]
    inertia = params[9:12]
    g = params[12]
    omega = k["omega"]
    # velocities of the centres by the same carrying rule (rate × r, no centripetal term)
    theta = k["theta"]
    l1, l2, c1, c2, cf, cu = params[3:9]
    down = [np.array([np.sin(t), -np.cos(t)]) for t in theta[:2]]
    r3 = cf * np.array([np.cos(theta[2]), np.sin(theta[2])]) + cu * np.array(
        [-np.sin(theta[2]), np.cos(theta[2])])
    v_knee = omega[0] * _perp(l1 * down[0])
    v_ankle = v_knee + omega[1] * _perp(l2 * down[1])
    velocities = [omega[0] * _perp(c1 * down[0]), v_knee + omega[1] * _perp(c2 * down[1]),
                  v_ankle + omega[2] * _perp(r3)]
    kinetic = sum(0.5 * m[i] * velocities[i] @ velocities[i] + 0.5 * inertia[i] * omega[i] ** 2
                  for i in range(3))
    potential = sum(m[i] * g * k["centres"][i][1] for i in range(3))
    return kinetic + potential


#: A leg of a 75 kg, 1.75 m adult from Winter's segment table (rounded).
ADULT = np.array([7.5, 3.49, 1.09, 0.43, 0.43, 0.186, 0.186, 0.06, -0.04,
                  0.135, 0.051, 0.0043, 9.81])
