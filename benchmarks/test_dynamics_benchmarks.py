"""Benchmarks of the RK4 hip simulator against SciPy's solve_ivp (RK45).

Run: ``python -m pytest benchmarks --benchmark-enable -k dynamics``.  The
solve_ivp row uses the loosest RK45 tolerance that reaches the accuracy of
the RK4 row it is compared with (searched before timing), on the same
equations, both restarted at every knot.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest

from pspb_codegen.design.planning import PlanSettings, load_reference, plan_builtin
from pspb_codegen.dynamics import hip as dynamics
from pspb_codegen.dynamics.hip import Controller, HipModel, simulate

# The slow SciPy reference is shared with the test suite.
sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
from reference import reference_solution

GROUP = "hip simulation of one gait cycle, 545-1, PD control, 2° initial error"
MODEL = HipModel(damping=0.3)
CONTROLLER = Controller(mode="pd")
ERROR = (2.0, 0.0)


@pytest.fixture(scope="module")
def plan():
    return plan_builtin(load_reference(PlanSettings()), "545-1")


@pytest.fixture(scope="module")
def exact(plan):
    sim = simulate(plan.kernel, plan.coefficients, plan.knots, model=MODEL,
                   controller=CONTROLLER, initial_error_deg=ERROR)
    return reference_solution(plan, MODEL, CONTROLLER, sim.angle[0], sim.velocity[0])[0]


def run(plan, dt):
    return simulate(plan.kernel, plan.coefficients, plan.knots, model=MODEL,
                    controller=CONTROLLER, dt=dt, initial_error_deg=ERROR)


@pytest.mark.benchmark(group=GROUP)
@pytest.mark.parametrize("dt", [1e-4, 1e-3])
def test_rk4_simulate(benchmark, plan, exact, dt):
    """The whole ``simulate`` call: kernel evaluations, RK4, outputs, 101-sample grid."""
    sim = benchmark(run, plan, dt)
    assert abs(sim.angle[-1] - exact) < (1e-12 if dt == 1e-4 else 1e-9)


@pytest.mark.benchmark(group=GROUP)
def test_rk4_loop_only(benchmark, plan, exact):
    """The compiled RK4 loop at dt = 1e-4 on precomputed stage samples."""
    sim = run(plan, 1e-4)
    rad = math.pi / 180
    t, mids = dynamics.step_times(plan.knots, 1e-4)
    kernel, coeffs, knots = plan.kernel, plan.coefficients, plan.knots
    nodes = kernel.evaluate(coeffs, knots, t) * rad
    middle = kernel.evaluate(coeffs, knots, mids) * rad
    ends = kernel.evaluate(coeffs, knots, t[1:]) * rad
    on_knot = np.isin(t[1:], knots[1:-1])
    ends[on_knot] = kernel.evaluate(coeffs, knots, np.nextafter(t[1:][on_knot], -np.inf)) * rad
    ctrl = np.array([*CONTROLLER.gains(MODEL), 0.0, 0.0, 0.0, 0.0])
    x = benchmark(dynamics._rk4, t, nodes, middle, ends, sim.angle[0], sim.velocity[0], 1,
                  MODEL.vector(), ctrl)[0]
    assert abs(x[-1] - exact) < 1e-12


@pytest.fixture(scope="module")
def matched_rtol(plan, exact):
    """Loosest RK45 rtol whose error is no larger than RK4's at dt = 1e-3."""
    target = abs(run(plan, 1e-3).angle[-1] - exact)
    sim = run(plan, 1e-4)
    for rtol in (1e-6, 1e-7, 1e-8, 1e-9, 1e-10, 1e-11, 1e-12, 1e-13):
        end = reference_solution(plan, MODEL, CONTROLLER, sim.angle[0], sim.velocity[0],
                                 method="RK45", rtol=rtol, atol=rtol * 1e-2)
        if abs(end[0] - exact) <= target:
            return rtol
    pytest.fail("RK45 did not reach the RK4 accuracy")


@pytest.mark.benchmark(group=GROUP)
def test_solve_ivp_rk45_same_accuracy(benchmark, plan, exact, matched_rtol):
    sim = run(plan, 1e-4)
    end = benchmark.pedantic(
        reference_solution, args=(plan, MODEL, CONTROLLER, sim.angle[0], sim.velocity[0]),
        kwargs={"method": "RK45", "rtol": matched_rtol, "atol": matched_rtol * 1e-2},
        rounds=3, iterations=1)
    assert abs(end[0] - exact) <= abs(run(plan, 1e-3).angle[-1] - exact)
    benchmark.extra_info["rtol"] = matched_rtol
