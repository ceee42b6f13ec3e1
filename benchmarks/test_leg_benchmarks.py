"""The leg model's inverse dynamics of one gait cycle (101 samples) from Python, beside its peers.

Rows of one group, measured in one run (issue 27's goals: the generated batch
kernel within 3x one ``trajectory_into`` of 656-1, and at least 50x faster
than a per-sample Newton–Euler loop):

- the generated kernel ``leg_inverse_dynamics_batch`` into a preallocated
  output, and ``pspb_codegen.dynamics.leg_inverse_dynamics`` (checks and
  allocation included);
- SymPy's ``lambdify`` of the same equations (``numpy`` module, vectorised
  over the samples);
- the per-sample loops a user writes: recursive Newton–Euler in numpy
  (``tests/independent_leg.py``), and pinocchio's ``rnea`` (its forward
  kinematics for the foot load included) when pinocchio is installed (an
  optional extra, pip ``pin``; the row is skipped without it);
- one 656-1 ``trajectory_into`` (coefficients and 101 samples), the yardstick;

and, in a group of their own, a cold build of the ten tables (in this process, no
cache) beside the leg model's derivation, CSE and rendering (goal: at most half).

Run: ``python -m pytest benchmarks/test_leg_benchmarks.py --benchmark-enable -q``.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

import pspb_codegen
from pspb_codegen.dynamics import LegModel, leg_inverse_dynamics
from pspb_codegen.gait.strides import paper_knots
from pspb_codegen.kernels import load_leg

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
from independent_leg import ADULT, inverse_dynamics_rows

TESTS = Path(__file__).resolve().parent.parent / "tests"

GROUP = "leg inverse dynamics, one gait cycle of 101 samples"
N = 101
T = np.linspace(0.0, 1.0, N)
MODEL = LegModel(*ADULT)


def _cycle():
    """A swing-like motion of hip, knee and ankle, a moving pelvis and a stance load."""
    w = 2 * np.pi
    q = np.column_stack([0.4 * np.sin(w * T), 0.6 * (1 - np.cos(w * T)), 0.2 * np.sin(2 * w * T)])
    qd = np.column_stack([0.4 * w * np.cos(w * T), 0.6 * w * np.sin(w * T),
                          0.4 * w * np.cos(2 * w * T)])
    qdd = np.column_stack([-0.4 * w * w * np.sin(w * T), 0.6 * w * w * np.cos(w * T),
                           -0.8 * w * w * np.sin(2 * w * T)])
    base = np.column_stack([0.5 * np.sin(w * T), 2 * np.cos(2 * w * T), 0.05 * np.sin(w * T),
                            0.05 * w * np.cos(w * T), -0.05 * w * w * np.sin(w * T)])
    stance = T < 0.6
    load = np.column_stack([60 * stance, 700 * stance, 0.1 * T, -0.9 + 0 * T, 2 * stance])
    return q, qd, qdd, base, load


Q, QD, QDD, BASE, LOAD = _cycle()
EXPECTED = inverse_dynamics_rows(ADULT, Q, QD, QDD, BASE, LOAD)


def fast(benchmark, function, *args):
    """A microsecond-scale call: 100 per round so the timer's cost does not dominate."""
    return benchmark.pedantic(function, args=args, iterations=100, rounds=300, warmup_rounds=5)


def check(tau):
    np.testing.assert_allclose(tau, EXPECTED, rtol=0, atol=1e-10 * np.abs(EXPECTED).max())


@pytest.mark.benchmark(group=GROUP)
def test_generated_batch_kernel(benchmark):
    kernel = load_leg()
    p = MODEL.parameters()
    out = np.empty((N, 3))
    kernel.leg_inverse_dynamics_batch(p, Q, QD, QDD, BASE, LOAD, out)
    check(out)
    fast(benchmark, kernel.leg_inverse_dynamics_batch, p, Q, QD, QDD, BASE, LOAD, out)


@pytest.mark.benchmark(group=GROUP)
def test_dynamics_api(benchmark):
    check(leg_inverse_dynamics(MODEL, Q, QD, QDD, BASE, LOAD))
    fast(benchmark, leg_inverse_dynamics, MODEL, Q, QD, QDD, BASE, LOAD)


@pytest.fixture(scope="module")
def lambdified():
    import sympy as sp

    from pspb_codegen.compiler.leg_model import derive_leg

    equations = derive_leg()
    s = equations.symbols
    arguments = [*s.parameters, *s.q, *s.qd, *s.qdd, *s.base, *s.load]
    function = sp.lambdify(arguments, list(equations.inverse_dynamics()), "numpy", cse=True)

    def run(p, q, qd, qdd, base, load):
        tau = function(*p, *q.T, *qd.T, *qdd.T, *base.T, *load.T)
        return np.column_stack(np.broadcast_arrays(*tau))

    return run


@pytest.mark.benchmark(group=GROUP)
def test_sympy_lambdify(benchmark, lambdified):
    p = MODEL.parameters()
    check(lambdified(p, Q, QD, QDD, BASE, LOAD))
    benchmark.pedantic(lambdified, args=(p, Q, QD, QDD, BASE, LOAD), iterations=10, rounds=100)


@pytest.mark.benchmark(group=GROUP)
def test_per_sample_newton_euler_loop(benchmark):
    check(inverse_dynamics_rows(ADULT, Q, QD, QDD, BASE, LOAD))
    benchmark.pedantic(inverse_dynamics_rows, args=(ADULT, Q, QD, QDD, BASE, LOAD),
                       iterations=1, rounds=30)


@pytest.mark.benchmark(group=GROUP)
def test_per_sample_pinocchio_rnea_loop(benchmark):
    pytest.importorskip("pinocchio")
    # the chain as tests/dynamics/test_leg_pinocchio.py writes it (nothing from the package)
    sys.path.insert(0, str(TESTS / "dynamics"))
    from test_leg_pinocchio import pinocchio_leg, rnea_rows

    model = pinocchio_leg(ADULT)
    data = model.createData()
    check(rnea_rows(model, data, Q, QD, QDD, BASE, LOAD))
    benchmark.pedantic(rnea_rows, args=(model, data, Q, QD, QDD, BASE, LOAD),
                       iterations=1, rounds=100)


@pytest.mark.benchmark(group=GROUP)
def test_yardstick_656_1_trajectory_into(benchmark):
    kernel = pspb_codegen.load("656-1")
    states = np.random.default_rng(2026).normal(size=(7, 4)) * [10.0, 50.0, 500.0, 5000.0]
    out = np.empty((N, 4))
    knots, interior = paper_knots(), np.empty(0)
    kernel.trajectory_into(knots, states, interior, T, out)
    fast(benchmark, kernel.trajectory_into, knots, states, interior, T, out)


BUILD = "cold build: the leg model beside the ten built-in tables (numba target, one process)"


@pytest.mark.benchmark(group=BUILD)
def test_build_the_ten_tables(benchmark):
    from pspb_codegen.compiler.driver import plan_build
    from pspb_codegen.spec.toml_tables import presets

    files = benchmark.pedantic(plan_build, args=(presets(),), kwargs={"leg": False},
                               rounds=2, iterations=1)
    assert "leg_model.py" not in files and len(files) == 11


@pytest.mark.benchmark(group=BUILD)
def test_build_the_leg_model(benchmark):
    from pspb_codegen.compiler.driver import NUMBA, compile_leg

    files = benchmark.pedantic(compile_leg, args=(NUMBA,), rounds=2, iterations=1)
    assert list(files) == ["leg_model.py"]
