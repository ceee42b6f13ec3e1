"""``pspb_codegen.limits`` in-process, against one 656-1 ``trajectory_into`` of the same run.

Run: ``python -m pytest benchmarks/test_limits_benchmarks.py --benchmark-enable -s``
(``-s`` shows the ratio table the last test prints).  Issue 29's goal: one
call with velocity and acceleration limits ≤ 500 × one ``trajectory_into``
(101 samples of P, V, A, J), each ratio from one run.  Rows:

- the yardstick: ``trajectory_into`` on the paper's knots, 100 calls a round;
- ``limits(plan, velocity=…, acceleration=…)``: a plan made once (as a user
  looping over limits would), the kinematic answer alone;
- ``limits("656-1", …)``: the table planned on Winter's stride on every call
  and then the same answer; the stride's text, its parse and check and its
  Fourier fit come from ``gait/strides.py``'s caches (keyed by the file's time,
  size and inode and by content), the plan itself is made again;
- the same with those caches emptied before each call (not timed): what a call
  on a stride not seen before costs, the CSV read and checked and the model
  fitted;
- ``dynamics=True``: the same with the torque, torque-rate and power peaks,
  what every call cost before they were computed only on demand;
- ``torque=40``: a dynamic limit, the bracketed search;
- the two V/A rows again, alternated round by round with 100 ``trajectory_into``
  (``test_alternated_with_trajectory_into``): the machine runs in slow and fast
  phases, and the rows above take their yardstick from its own test, seconds
  earlier; alternated, a phase falls on both sides of the ratio.

Every call is warmed up first (the kernel loaded, numba's compiled code read
from its cache); the first call's own cost, in a fresh process, is
``test_first_call_in_a_fresh_process`` (``extra_info``).  Every row's answer is
checked against the others before it is timed.
"""

from __future__ import annotations

import json
import statistics
import subprocess
import sys
import time

import numpy as np
import pytest

import pspb_codegen
from pspb_codegen.design import PlanSettings, load_reference, plan_builtin, planning
from pspb_codegen.gait import fourier, strides
from pspb_codegen.gait.strides import paper_knots

GROUP = "656-1 limits, in-process (one call) and one trajectory_into"
KINEMATIC = {"velocity": 150.0, "acceleration": 1500.0}
#: Issue 29's goal for the calls with V and A limits: at most this many trajectory_into.
GOAL = 500
#: What the loading and the planning keep between calls (emptied for the "uncached" row).
CACHES = (strides._file_text, strides._parse_metadata, strides._checked_stride,
          fourier._least_squares, strides._layout, strides._via_fractions,
          planning._interior_orders)
#: Rounds of the alternated measurement (each: 100 trajectory_into, one call of each row).
ALTERNATED_ROUNDS = 400
SHORTEST = 1.3184547557507145  # 197.768…/150: the closed form of docs/limits.md
FIRST_CALL = """
import json, time
t0 = time.perf_counter()
import pspb_codegen
t1 = time.perf_counter()
record = pspb_codegen.limits("656-1", velocity=150.0, acceleration=1500.0)
t2 = time.perf_counter()
pspb_codegen.limits("656-1", velocity=150.0, acceleration=1500.0)
t3 = time.perf_counter()
print(json.dumps({"import_s": t1 - t0, "first_call_s": t2 - t1, "second_call_s": t3 - t2,
                  "shortest_cycle_s": record["shortest_cycle_s"]}))
"""


@pytest.fixture(scope="module")
def medians() -> dict[str, float]:
    """Each timed row's median (s), for the ratios of the last test."""
    return {}


@pytest.fixture(scope="module")
def plan():
    return plan_builtin(load_reference(PlanSettings()), "656-1")


def empty_caches() -> None:
    for cache in CACHES:
        cache.cache_clear()


def timed(benchmark, medians, name, function, *args, iterations=1, rounds=200, setup=None,
          **kwargs):
    result = benchmark.pedantic(function, args=args, kwargs=kwargs, iterations=iterations,
                                rounds=rounds, warmup_rounds=3, setup=setup)
    if benchmark.stats is not None:  # None in the untimed smoke run
        medians[name] = benchmark.stats.stats.median
    return result


def yardstick_inputs() -> tuple:
    """``(kernel, (knots, states, interior, t, out))`` of the yardstick, 656-1 on the paper's
    knots."""
    kernel = pspb_codegen.load("656-1")
    knots, t = paper_knots(), np.linspace(0.0, 1.0, 101)
    states = np.random.default_rng(2026).normal(size=(7, 4)) * [10.0, 50.0, 500.0, 5000.0]
    return kernel, (knots, states, np.empty(0), t, np.empty((101, 4)))


@pytest.mark.benchmark(group=GROUP)
def test_trajectory_into(benchmark, medians):
    kernel, inputs = yardstick_inputs()
    timed(benchmark, medians, "trajectory_into", kernel.trajectory_into, *inputs,
          iterations=100, rounds=1000)
    knots, states, interior, t, out = inputs
    np.testing.assert_allclose(out, kernel.trajectory(knots, states, interior, t), rtol=1e-12)


@pytest.mark.benchmark(group=GROUP)
def test_limits_of_a_plan_kinematic(benchmark, medians, plan):
    record = timed(benchmark, medians, "plan", pspb_codegen.limits, plan, **KINEMATIC)
    assert record["shortest_cycle_s"] == pytest.approx(SHORTEST, rel=1e-12)
    assert record["at_planned"]["peak_torque_Nm"] is None


@pytest.mark.benchmark(group=GROUP)
def test_limits_of_a_table_name_kinematic(benchmark, medians, plan):
    record = timed(benchmark, medians, "name", pspb_codegen.limits, "656-1", **KINEMATIC)
    assert record == pspb_codegen.limits(plan, **KINEMATIC)


@pytest.mark.benchmark(group=GROUP)
def test_limits_of_a_table_name_uncached(benchmark, medians, plan):
    record = timed(benchmark, medians, "name, caches emptied", pspb_codegen.limits, "656-1",
                   **KINEMATIC, setup=empty_caches, rounds=100)
    assert record == pspb_codegen.limits(plan, **KINEMATIC)


@pytest.mark.benchmark(group=GROUP)
def test_limits_of_a_plan_with_every_dynamic_peak(benchmark, medians, plan):
    record = timed(benchmark, medians, "dynamics", pspb_codegen.limits, plan, **KINEMATIC,
                   dynamics=True, rounds=30)
    assert record["shortest_cycle_s"] == pytest.approx(SHORTEST, rel=1e-12)
    assert record["at_planned"]["peak_torque_Nm"] == pytest.approx(71.60591578734034, rel=1e-9)


@pytest.mark.benchmark(group=GROUP)
def test_limits_of_a_plan_torque(benchmark, medians, plan):
    record = timed(benchmark, medians, "torque", pspb_codegen.limits, plan, torque=40.0,
                   rounds=10)
    assert record["binding"] == "torque"
    assert record["shortest_cycle_s"] == pytest.approx(1.3254889161422123, rel=1e-9)


def test_first_call_in_a_fresh_process(benchmark):
    """Import, then the first and the second call, in a fresh process (numba's cache as it
    is: run once with an empty ``NUMBA_CACHE_DIR`` for the compile)."""
    found = benchmark.pedantic(lambda: json.loads(subprocess.run(
        [sys.executable, "-c", FIRST_CALL], capture_output=True, text=True, check=True,
        timeout=900).stdout), rounds=1, iterations=1)
    benchmark.extra_info.update(found)
    print("\nfresh process: " + ", ".join(f"{k} {v:.4g}" for k, v in found.items()))
    assert found["shortest_cycle_s"] == pytest.approx(SHORTEST, rel=1e-12)


def alternated(rounds: int, plan) -> dict[str, float]:
    """Medians (s) over ``rounds`` rounds of: 100 ``trajectory_into`` (per call), one
    ``limits("656-1", …)``, one ``limits(plan, …)``."""
    kernel, inputs = yardstick_inputs()
    into, clock = kernel.trajectory_into, time.perf_counter
    samples: dict[str, list[float]] = {"trajectory_into": [], "name": [], "plan": []}
    for _ in range(rounds):
        t0 = clock()
        for _ in range(100):
            into(*inputs)
        t1 = clock()
        pspb_codegen.limits("656-1", **KINEMATIC)
        t2 = clock()
        pspb_codegen.limits(plan, **KINEMATIC)
        t3 = clock()
        samples["trajectory_into"].append((t1 - t0) / 100)
        samples["name"].append(t2 - t1)
        samples["plan"].append(t3 - t2)
    return {name: statistics.median(values) for name, values in samples.items()}


def test_alternated_with_trajectory_into(benchmark, plan):
    """The V/A rows' ratios with the yardstick measured in the same rounds (printed and in
    ``extra_info``; one round, untimed, when benchmarks are disabled)."""
    rounds = 1 if benchmark.disabled else ALTERNATED_ROUNDS
    alternated(3, plan)  # warm, as the other rows are
    found = benchmark.pedantic(alternated, args=(rounds, plan), rounds=1, iterations=1)
    yardstick = found["trajectory_into"]
    benchmark.extra_info.update(found, ratio_name=found["name"] / yardstick,
                                ratio_plan=found["plan"] / yardstick)
    if not benchmark.disabled:
        print(f"\nalternated, {rounds} rounds (medians): trajectory_into "
              f"{yardstick * 1e6:.3f} µs; limits('656-1', V, A) {found['name'] * 1e3:.4g} ms "
              f"= {found['name'] / yardstick:,.0f} ×; limits(plan, V, A) "
              f"{found['plan'] * 1e3:.4g} ms = {found['plan'] / yardstick:,.0f} × "
              f"(goal ≤ {GOAL} ×)")


def test_ratios_to_trajectory_into(medians):
    """The goal's ratios, each from this run (printed; nothing timed when disabled)."""
    if "trajectory_into" not in medians:
        pytest.skip("benchmarks disabled: nothing was timed")
    yardstick = medians["trajectory_into"]
    print(f"\ntrajectory_into: {yardstick * 1e6:.3f} µs (median); issue 29's goal for the "
          f"V/A calls (plan, name): ≤ {GOAL} ×")
    for name, value in medians.items():
        if name != "trajectory_into":
            print(f"limits ({name}): {value * 1e3:.4g} ms = {value / yardstick:,.0f} × "
                  "trajectory_into")
