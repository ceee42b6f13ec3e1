"""The leg model's generated kernels against an independent Newton–Euler, the hip model and C.

Expected values come from ``tests/independent_leg.py`` (plain numpy, written
from the conventions of docs/leg_model.md), from the hip model's own torque
(one link), from an RK4 written here (energy) and from the C kernels
compiled with the system compiler.
"""

from __future__ import annotations

import ctypes
import math
import shutil
import subprocess

import numpy as np
import pytest
from conftest import REPO
from hypothesis import given, settings
from hypothesis import strategies as st
from independent_leg import ADULT, energy, inverse_dynamics, mass_matrix

from pspb_codegen.common import SettingError
from pspb_codegen.dynamics import (
    HipModel,
    LegModel,
    leg_forward_dynamics,
    leg_inverse_dynamics,
    leg_joint_positions,
)
from pspb_codegen.dynamics import inverse_dynamics as hip_inverse_dynamics
from pspb_codegen.kernels import load_leg

MODEL = LegModel(*ADULT)

angles = st.floats(-math.pi, math.pi)
rates = st.floats(-12.0, 12.0)
accelerations = st.floats(-150.0, 150.0)


def vector(element, size):
    return st.lists(element, min_size=size, max_size=size).map(np.array)


bases = st.tuples(st.floats(-20, 20), st.floats(-20, 20), st.floats(-0.6, 0.6),
                  st.floats(-5, 5), st.floats(-60, 60)).map(np.array)
loads = st.tuples(st.floats(-800, 800), st.floats(-200, 1500), st.floats(-0.6, 0.6),
                  st.floats(-1.2, -0.6), st.floats(-30, 30)).map(np.array)
params = st.tuples(*(st.floats(0.2, 12) for _ in range(3)),
                   *(st.floats(0.2, 0.6) for _ in range(2)),
                   *(st.floats(-0.3, 0.5) for _ in range(4)),
                   *(st.floats(1e-3, 0.3) for _ in range(3)),
                   st.floats(1.0, 20.0)).map(np.array)


def close(actual, expected, scale):
    """Equal to 1e-10 of the problem's scale (torques reach 1e3 N·m: rounding is 1e-13 of it)."""
    np.testing.assert_allclose(actual, expected, rtol=0, atol=1e-10 * max(1.0, scale))


@settings(max_examples=200, deadline=None)
@given(params, vector(angles, 3), vector(rates, 3), vector(accelerations, 3), bases, loads)
def test_inverse_equals_newton_euler(p, q, qd, qdd, base, load):
    model = LegModel(*p)
    expected = inverse_dynamics(p, q, qd, qdd, base, load)
    close(leg_inverse_dynamics(model, q, qd, qdd, base, load), expected,
          np.abs(expected).max())


@settings(max_examples=200, deadline=None)
@given(params, vector(angles, 3), vector(rates, 3), vector(accelerations, 3), bases, loads)
def test_forward_equals_newton_euler(p, q, qd, qdd, base, load):
    """The forward kernel returns the accelerations that the Newton–Euler torques produce."""
    model = LegModel(*p)
    tau = inverse_dynamics(p, q, qd, qdd, base, load)
    m = mass_matrix(p, q, base)
    # the error of a solve is the residual's over M's smallest eigenvalue
    scale = (np.abs(tau).max() + 1.0) / np.linalg.eigvalsh(m).min()
    close(leg_forward_dynamics(model, q, qd, tau, base, load), qdd, 1e-3 * scale)


def test_mass_matrix_of_the_kernel_is_newton_eulers():
    """Unit accelerations through the forward kernel: the columns of M⁻¹."""
    rng = np.random.default_rng(5)
    for _ in range(20):
        q = rng.uniform(-2, 2, 3)
        m = mass_matrix(ADULT, q)
        zero = np.zeros(3)
        bias = leg_forward_dynamics(MODEL, q, zero, zero)  # q'' is affine in tau
        inverse = np.column_stack([leg_forward_dynamics(MODEL, q, zero, e) - bias
                                   for e in np.eye(3)])
        np.testing.assert_allclose(inverse @ m, np.eye(3), atol=1e-11)


def test_forward_of_inverse_returns_the_accelerations():
    rng = np.random.default_rng(7)
    n = 500
    q, qd, qdd = rng.uniform(-3, 3, (n, 3)), rng.uniform(-10, 10, (n, 3)), rng.uniform(
        -100, 100, (n, 3))
    base = rng.uniform(-10, 10, (n, 5))
    load = np.column_stack([rng.uniform(-500, 500, (n, 2)), rng.uniform(-1, 1, (n, 2)),
                            rng.uniform(-20, 20, n)])
    tau = leg_inverse_dynamics(MODEL, q, qd, qdd, base, load)
    np.testing.assert_allclose(leg_forward_dynamics(MODEL, q, qd, tau, base, load), qdd,
                               rtol=0, atol=1e-10 * np.abs(qdd).max())


def test_batched_kernels_equal_the_single_sample_ones():
    kernel = load_leg()
    rng = np.random.default_rng(11)
    n = 37
    q, qd, third = (rng.normal(size=(n, 3)) for _ in range(3))
    base, load = rng.normal(size=(n, 5)), rng.normal(size=(n, 5)) * 100
    p = MODEL.parameters()
    for single, batch in ((kernel.leg_inverse_dynamics, kernel.leg_inverse_dynamics_batch),
                          (kernel.leg_forward_dynamics, kernel.leg_forward_dynamics_batch)):
        out = np.empty((n, 3))
        batch(p, q, qd, third, base, load, out)
        rows = np.array([single(p, q[i], qd[i], third[i], base[i], load[i], np.empty(3))
                         for i in range(n)])
        assert np.array_equal(out, rows)  # the same code: bit for bit


@pytest.mark.parametrize("pitch_deg", [0.0, 12.0, -20.0])
def test_one_link_equals_the_hip_model(pitch_deg):
    """Knee and ankle locked (zero motion) behind a massless shank and foot: the hip model."""
    hip = HipModel(trunk_pitch_deg=pitch_deg)
    thigh_inertia = hip.thigh_mass * (hip.thigh_gyration_ratio * hip.thigh_length) ** 2
    tiny = 1e-15
    leg = LegModel(hip.thigh_mass, tiny, tiny, hip.thigh_length, 0.4, hip.thigh_com, 0.2,
                   0.05, 0.0, thigh_inertia, tiny, tiny, hip.gravity)
    t = np.linspace(0, 1, 101)
    p = 0.6 * np.sin(2 * np.pi * t)
    v = 0.6 * 2 * np.pi * np.cos(2 * np.pi * t)
    a = -(2 * np.pi) ** 2 * p
    expected, _ = hip_inverse_dynamics(np.column_stack([p, v, a, 0 * t]), hip)
    zeros = np.zeros_like(t)
    base = np.column_stack([zeros, zeros, zeros + math.radians(pitch_deg), zeros, zeros])
    tau = leg_inverse_dynamics(leg, np.column_stack([p, zeros, zeros]),
                               np.column_stack([v, zeros, zeros]),
                               np.column_stack([a, zeros, zeros]), base)
    np.testing.assert_allclose(tau[:, 0], expected, rtol=0, atol=1e-10 * np.abs(expected).max())


def _rk4_energy_error(dt):
    """Largest energy error of an unforced, undamped swing of 1 s, RK4 at step dt."""
    kernel = load_leg()
    p = MODEL.parameters()
    zero3, zero5 = np.zeros(3), np.zeros(5)
    out = np.empty(3)

    def f(state):
        kernel.leg_forward_dynamics(p, state[:3].copy(), state[3:].copy(), zero3, zero5,
                                    zero5, out)
        return np.concatenate([state[3:], out])

    state = np.array([0.8, 1.1, -0.3, 0.0, 2.0, 1.0])
    e0 = energy(ADULT, state[:3], state[3:])
    worst = 0.0
    for _ in range(round(1.0 / dt)):
        k1 = f(state)
        k2 = f(state + dt / 2 * k1)
        k3 = f(state + dt / 2 * k2)
        k4 = f(state + dt * k3)
        state = state + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        worst = max(worst, abs(energy(ADULT, state[:3], state[3:]) - e0))
    return worst


def test_unforced_rk4_keeps_its_energy_to_fourth_order():
    errors = [_rk4_energy_error(dt) for dt in (1e-2, 5e-3, 2.5e-3)]
    ratios = [errors[0] / errors[1], errors[1] / errors[2]]
    assert all(14 < r < 34 for r in ratios), (errors, ratios)


def test_joint_positions_follow_the_convention():
    points = leg_joint_positions(MODEL, [0.0, 0.0, 0.0])
    l1, l2, cf, cu = ADULT[3], ADULT[4], ADULT[7], ADULT[8]
    np.testing.assert_allclose(points["knee"], [0, -l1], atol=1e-15)
    np.testing.assert_allclose(points["ankle"], [0, -l1 - l2], atol=1e-15)
    np.testing.assert_allclose(points["foot_com"], [cf, -l1 - l2 + cu], atol=1e-15)
    # hip flexion 90°: the thigh points forward
    flexed = leg_joint_positions(MODEL, [math.pi / 2, 0, 0])
    np.testing.assert_allclose(flexed["knee"], [l1, 0], atol=1e-15)


@pytest.mark.parametrize(("call", "message"), [
    (lambda: leg_inverse_dynamics(MODEL, [0, 0], [0, 0, 0], [0, 0, 0]),
     "q: expected shape (3,) or (n, 3), got (2,)"),
    (lambda: leg_inverse_dynamics(MODEL, np.zeros((4, 3)), np.zeros((3, 3)), np.zeros((4, 3))),
     "qd: 3 rows, but q has 4"),
    (lambda: leg_inverse_dynamics(MODEL, [0, math.nan, 0], [0, 0, 0], [0, 0, 0]),
     "q holds a NaN or an infinity"),
    (lambda: leg_forward_dynamics(MODEL, [0, 0, 0], [0, 0, 0], [0, 0, 0], base=np.zeros(4)),
     "base: expected shape (5,) or (n, 5), got (4,)"),
    (lambda: leg_forward_dynamics(MODEL, [0, 0, 0], [0, 0, 0], "x"),
     "tau: expected an array of real numbers"),
    (lambda: LegModel(*ADULT[:2], 0.0, *ADULT[3:]), "leg model: foot_mass must be positive"),
    (lambda: LegModel(*ADULT[:5], math.inf, *ADULT[6:]), "leg model: thigh_com must be finite"),
])
def test_bad_input_is_refused_in_one_line(call, message):
    with pytest.raises(SettingError) as error:
        call()
    assert message in str(error.value) and "\n" not in str(error.value)


def test_the_kernels_own_checks_name_the_argument():
    kernel = load_leg()
    p = MODEL.parameters()
    z3, z5 = np.zeros(3), np.zeros(5)
    with pytest.raises(ValueError, match=r"leg_inverse_dynamics: load: expected shape \(5,\)"):
        kernel.leg_inverse_dynamics(p, z3, z3, z3, z5, z3, np.empty(3))
    with pytest.raises(ValueError, match="base holds a NaN"):
        kernel.leg_forward_dynamics(p, z3, z3, z3, z5 + math.nan, z5, np.empty(3))
    with pytest.raises(ValueError, match="masses and inertias"):
        kernel.leg_forward_dynamics(-p, z3, z3, z3, z5, z5, np.empty(3))
    with pytest.raises(ValueError, match="out: expected a 2-D float array"):
        kernel.leg_inverse_dynamics_batch(p, z3[None], z3[None], z3[None], z5[None], z5[None],
                                          np.empty((1, 3), dtype=np.float32))
    out = np.full(3, 7.0)  # refused: out untouched
    with pytest.raises(ValueError):
        kernel.leg_inverse_dynamics(p, z3 + math.inf, z3, z3, z5, z5, out)
    assert np.all(out == 7.0)


needs_cc = pytest.mark.skipif(shutil.which("cc") is None, reason="needs a C compiler")
DOUBLE_P = ctypes.POINTER(ctypes.c_double)


@pytest.fixture(scope="module")
def c_leg(tmp_path_factory):
    """generated/c/leg_model.c compiled with warnings as errors into a shared library."""
    folder = tmp_path_factory.mktemp("c_leg")
    library = folder / "libleg.so"
    subprocess.run(["cc", "-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-O2",
                    "-fPIC", "-shared", str(REPO / "generated" / "c" / "leg_model.c"),
                    "-o", str(library), "-lm"], check=True, capture_output=True, text=True)
    lib = ctypes.CDLL(str(library))
    for name in ("inverse_dynamics", "forward_dynamics"):
        getattr(lib, f"pspb_leg_{name}_batch").argtypes = [
            DOUBLE_P, ctypes.c_size_t, *([DOUBLE_P] * 6)]
        getattr(lib, f"pspb_leg_{name}").argtypes = [DOUBLE_P] * 7
    return lib


def _ptr(a):
    return a.ctypes.data_as(DOUBLE_P)


@needs_cc
@pytest.mark.parametrize("name", ["inverse_dynamics", "forward_dynamics"])
def test_c_kernels_agree_with_numba(c_leg, name):
    rng = np.random.default_rng(13)
    n = 300
    q, qd, third = rng.uniform(-3, 3, (n, 3)), rng.uniform(-10, 10, (n, 3)), rng.uniform(
        -100, 100, (n, 3))
    base = rng.uniform(-10, 10, (n, 5))
    load = np.column_stack([rng.uniform(-500, 500, (n, 2)), rng.uniform(-1, 1, (n, 2)),
                            rng.uniform(-20, 20, n)])
    p = MODEL.parameters()
    expected = np.empty((n, 3))
    getattr(load_leg(), f"leg_{name}_batch")(p, q, qd, third, base, load, expected)
    out = np.full((n, 3), -7.0)
    status = getattr(c_leg, f"pspb_leg_{name}_batch")(_ptr(p), n, _ptr(q), _ptr(qd),
                                                     _ptr(third), _ptr(base), _ptr(load),
                                                     _ptr(out))
    assert status == 0
    np.testing.assert_allclose(out, expected, rtol=0, atol=1e-12 * np.abs(expected).max())
    one = np.full(3, -7.0)
    assert getattr(c_leg, f"pspb_leg_{name}")(_ptr(p), _ptr(q[0]), _ptr(qd[0]), _ptr(third[0]),
                                              _ptr(base[0]), _ptr(load[0]), _ptr(one)) == 0
    np.testing.assert_array_equal(one, out[0])


@needs_cc
def test_c_kernels_refuse_before_writing(c_leg):
    p = MODEL.parameters()
    z3, z5 = np.zeros(3), np.zeros(5)
    out = np.full(3, -7.0)
    bad = z5.copy()
    bad[2] = math.nan
    assert c_leg.pspb_leg_inverse_dynamics(_ptr(p), _ptr(z3), _ptr(z3), _ptr(z3), _ptr(bad),
                                           _ptr(z5), _ptr(out)) == -6
    assert c_leg.pspb_leg_forward_dynamics(_ptr(-p), _ptr(z3), _ptr(z3), _ptr(z3), _ptr(z5),
                                           _ptr(z5), _ptr(out)) == -7
    assert c_leg.pspb_leg_forward_dynamics(_ptr(p), None, _ptr(z3), _ptr(z3), _ptr(z5),
                                           _ptr(z5), _ptr(out)) == -1
    assert np.all(out == -7.0)
