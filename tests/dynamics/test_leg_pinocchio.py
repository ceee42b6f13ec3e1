"""The leg model's inverse dynamics against pinocchio's ``rnea`` (skipped without pinocchio).

pinocchio (pip ``pin``, about 480 MB) is an optional peer, not in the test
install.  The chain is written here from the conventions of
docs/leg_model.md only, with nothing from the package: the base motion is
three massless joints ahead of the hip (prismatic x and y for the hip's lab
acceleration, revolute z for the pelvis angle, its rate and acceleration), so
the moving hip is modelled, not approximated by tilting gravity.  The knee
turns about −z (``θ2 = θ1 − q_knee``), the hip and ankle about +z.  Each
segment frame's −y axis runs down the thigh and shank; the foot frame's x is
its forward axis.  The foot load is a spatial force about the world origin
(the hip: the prismatic joints sit at zero), moved into the foot joint's
frame.  The helpers also serve ``benchmarks/test_leg_benchmarks.py``.
"""

from __future__ import annotations

import numpy as np
import pytest
from independent_leg import ADULT

from pspb_codegen.dynamics import LegModel, leg_inverse_dynamics

pin = pytest.importorskip("pinocchio")

#: pinocchio's joint ids of hip, knee and ankle (0 is the universe, 1–3 the base).
LEG_JOINTS = (4, 5, 6)


def _body(mass, centre, izz):
    # Ixx and Iyy do not enter a planar motion; any positive values keep the inertia valid.
    return pin.Inertia(mass, np.array(centre, dtype=float), np.diag([izz, izz, izz]))


def pinocchio_leg(params):
    """The thigh–shank–foot chain on a moving, turning hip as a pinocchio ``Model``.

    Parameters
    ----------
    params : array_like, (13,)
        (m1, m2, m3, l1, l2, c1, c2, foot forward, foot up, I1, I2, I3, g).

    Returns
    -------
    pinocchio.Model
        Nine coordinates: hip x, hip y, pelvis angle, then hip, knee, ankle.
    """
    m1, m2, m3, l1, l2, c1, c2, cf, cu, i1, i2, i3, g = (float(v) for v in params)
    model = pin.Model()
    model.gravity.linear = np.array([0.0, -g, 0.0])
    here = pin.SE3.Identity()
    parent = 0
    for name, joint in (("base_x", pin.JointModelPX()), ("base_y", pin.JointModelPY()),
                        ("pelvis", pin.JointModelRZ())):
        parent = model.addJoint(parent, joint, here, name)
        model.appendBodyToJoint(parent, pin.Inertia.Zero(), here)
    chain = (("hip", pin.JointModelRZ(), 0.0, _body(m1, (0.0, -c1, 0.0), i1)),
             ("knee", pin.JointModelRevoluteUnaligned(np.array([0.0, 0.0, -1.0])), l1,
              _body(m2, (0.0, -c2, 0.0), i2)),
             ("ankle", pin.JointModelRZ(), l2, _body(m3, (cf, cu, 0.0), i3)))
    for name, joint, drop, body in chain:
        placement = pin.SE3(np.eye(3), np.array([0.0, -drop, 0.0]))
        parent = model.addJoint(parent, joint, placement, name)
        model.appendBodyToJoint(parent, body, pin.SE3.Identity())
    return model


def rnea_rows(model, data, q, qd, qdd, base, load):
    """pinocchio's ``rnea`` sample by sample, the loop a user writes: ``(n, 3)`` torques."""
    n = len(q)
    tau = np.empty((n, 3))
    zero = pin.Force.Zero()
    for i in range(n):
        ax, ay, phi, phid, phidd = base[i]
        fx, fy, px, py, mz = load[i]
        qi = np.array([0.0, 0.0, phi, *q[i]])
        vi = np.array([0.0, 0.0, phid, *qd[i]])
        ai = np.array([ax, ay, phidd, *qdd[i]])
        pin.forwardKinematics(model, data, qi)
        # The load about the world origin (the hip), then in the foot joint's frame.
        world = pin.Force(np.array([fx, fy, 0.0]), np.array([0.0, 0.0, px * fy - py * fx + mz]))
        fext = [zero] * (model.njoints - 1) + [data.oMi[LEG_JOINTS[-1]].actInv(world)]
        tau[i] = pin.rnea(model, data, qi, vi, ai, pin.StdVec_Force(fext))[3:]
    return tau


def _random_samples(rng, n):
    q = rng.uniform(-np.pi, np.pi, (n, 3))
    qd = rng.uniform(-12, 12, (n, 3))
    qdd = rng.uniform(-150, 150, (n, 3))
    base = np.column_stack([rng.uniform(-20, 20, (n, 2)), rng.uniform(-0.6, 0.6, n),
                            rng.uniform(-5, 5, n), rng.uniform(-60, 60, n)])
    load = np.column_stack([rng.uniform(-800, 800, n), rng.uniform(-200, 1500, n),
                            rng.uniform(-0.6, 0.6, n), rng.uniform(-1.2, -0.6, n),
                            rng.uniform(-30, 30, n)])
    return q, qd, qdd, base, load


def _random_params(rng):
    return np.concatenate([rng.uniform(0.2, 12, 3), rng.uniform(0.2, 0.6, 2),
                           rng.uniform(-0.3, 0.5, 4), rng.uniform(1e-3, 0.3, 3),
                           rng.uniform(1.0, 20.0, 1)])


@pytest.mark.parametrize("seed", range(8))
def test_inverse_dynamics_equals_pinocchio_rnea(seed):
    """Random legs, states, base motions and loads: to 1e-10 of the torques' scale."""
    rng = np.random.default_rng(seed)
    p = ADULT if seed == 0 else _random_params(rng)
    samples = _random_samples(rng, 50)
    model = pinocchio_leg(p)
    expected = rnea_rows(model, model.createData(), *samples)
    actual = leg_inverse_dynamics(LegModel(*p), *samples)
    np.testing.assert_allclose(actual, expected, rtol=0,
                               atol=1e-10 * max(1.0, np.abs(expected).max()))


def test_fixed_hip_without_load_equals_pinocchio_rnea():
    """The test bench: a fixed, upright hip and no load (base and load rows of zeros)."""
    rng = np.random.default_rng(99)
    q, qd, qdd, _, _ = _random_samples(rng, 50)
    zeros = np.zeros((50, 5))
    model = pinocchio_leg(ADULT)
    expected = rnea_rows(model, model.createData(), q, qd, qdd, zeros, zeros)
    actual = leg_inverse_dynamics(LegModel(*ADULT), q, qd, qdd)
    np.testing.assert_allclose(actual, expected, rtol=0,
                               atol=1e-10 * np.abs(expected).max())
