"""``limits`` (and ``fit --max-*``) at the edges: absurd limit values, tables of degree ≤ 1.

Expected values come from routes that share no code with the product:
``independent.py`` (the stride CSV, a plain Fourier fit, a dense numpy solve of
the tables read from this file's TOML text), the hip model written out with
literal parameters (``independent_dynamics``) and the peaks of
``independent_limits``.  The commands run in this process through
``cli.main``; the low-degree tables are built with the real ``build`` command.
"""

from __future__ import annotations

import contextlib
import io
import json
import math
import re

import independent as ind
import numpy as np
import pytest
from conftest import run_cli
from independent_dynamics import INERTIA, MGC, RAD
from independent_fit import solve_inputs
from independent_limits import dynamic_peak, kinematic_peak

from pspb_codegen.cli import main

#: Three segments per phase, so the timing's knots are the usual seven.
LOW_DEGREE_TOML = """
[[table]]
name = "lin-3"
description = "straight lines between the knots: constant velocity per segment"
[[table.segment]]
degree = 1
start = ["P"]
end = ["P"]
[[table.segment]]
degree = 1
start = ["P"]
end = ["P"]
[[table.segment]]
degree = 1
start = ["P"]
end = ["P"]

[[table]]
name = "hold-3"
description = "a held position per segment (degree 0)"
[[table.segment]]
degree = 0
start = ["P"]
[[table.segment]]
degree = 0
start = ["P"]
[[table.segment]]
degree = 0
start = ["P"]
"""
ORDER = {"velocity": 1, "acceleration": 2, "jerk": 3}
UNITS = {"velocity": "deg/s", "acceleration": "deg/s²", "jerk": "deg/s³", "torque": "N·m",
         "torque_rate": "N·m/s", "power": "W"}
PEAK_KEYS = {"velocity": "peak_velocity_deg_s", "acceleration": "peak_acceleration_deg_s2",
             "jerk": "peak_jerk_deg_s3", "torque": "peak_torque_Nm",
             "torque_rate": "peak_torque_rate_Nm_s", "power": "peak_power_W"}


def planned(cycle: float = 1.0, table: str | dict = "656-1") -> ind.Piecewise:
    """A table (preset name or ``independent`` dict) on Winter, paper timing, on ``cycle`` s."""
    time, angle, _ = ind.stride("winter")
    reference = ind.Fourier.fit(time, angle).timed(cycle)
    knots = ind.gait_knots(cycle, 0.6)
    spec = ind.preset_tables()[table] if isinstance(table, str) else table
    return ind.Piecewise(knots, ind.solve_table(spec, knots, reference))


def cli(command: str, *args: str) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        status = main([command, *args])
    return status, out.getvalue(), err.getvalue()


def option(quantity: str) -> str:
    return "--max-" + quantity.replace("_", "-")


def refused(command: str, *args: str) -> str:
    """The one line of a refusal (exit 2, nothing on stdout)."""
    status, stdout, stderr = cli(command, *args)
    assert status == 2, stderr
    assert stdout == "" and len(stderr.splitlines()) == 1, stderr
    assert stderr.startswith("error: ")
    return stderr


def printed_cycle(message: str) -> tuple[str, list[float]]:
    """What an out-of-range refusal says of the shortest cycle: its qualifier and seconds."""
    found = re.search(r"the shortest cycle it allows is (about |at most |between )?"
                      r"([0-9.e+-]+) s(?: and ([0-9.e+-]+) s)?", message)
    assert found, message
    return (found.group(1) or "").strip(), [float(g) for g in found.groups()[1:] if g]


def same_to_4_digits(printed: float, log10_expected: float) -> bool:
    return abs(math.log10(printed) - log10_expected) < 2.5e-4


# ---- item 1: absurd limits are refused in one line, with the cycle they would need --------

KINEMATIC_ABSURD = [("velocity", "1e100"), ("velocity", "1e200"), ("velocity", "1e308"),
                    ("velocity", "1e-300"), ("acceleration", "5e-324"), ("jerk", "1e-300"),
                    ("jerk", "1e300")]


@pytest.mark.parametrize(("quantity", "value"), KINEMATIC_ABSURD)
def test_absurd_kinematic_limit_is_refused_naming_the_cycle_it_needs(quantity, value, tmp_path):
    out = tmp_path / "out" / "limits.json"
    message = refused("limits", "--table", "656-1", option(quantity), value, "--json", str(out))
    assert not out.parent.exists()
    assert f"{option(quantity)} {float(value):g} {UNITS[quantity]} is out of range" in message
    assert "0.001–1000 × the planned cycle" in message
    order = ORDER[quantity]
    peak = kinematic_peak(planned(), order)
    # in logs: (peak / limit) ** (1 / r) overflows for these limits
    log10_cycle = (math.log10(peak) - math.log10(float(value))) / order
    qualifier, (cycle,) = printed_cycle(message)
    assert qualifier == "" and same_to_4_digits(cycle, log10_cycle), (cycle, log10_cycle)


def test_absurd_dynamic_limits_give_the_proven_or_the_asymptotic_cycle():
    """Generous: the proven upper end, where the top term of the bound reaches the limit
    (I Â/s², I Ĵ/s³, I Â V̂/s³). Tight: the slow-cycle asymptote K/s of the torque rate
    (K = max |m g c cos θ θ'|) and the power (K = max |m g c sin θ θ'|)."""
    trajectory = planned()
    v, a, j = (kinematic_peak(trajectory, r) * RAD for r in (1, 2, 3))
    tau = [np.linspace(0, trajectory.knots[i + 1] - trajectory.knots[i], 20001)
           for i in range(len(trajectory.knots) - 1)]
    pv = [(trajectory.on(i, t) * RAD, trajectory.on(i, t, 1) * RAD) for i, t in enumerate(tau)]
    rate_k = max(float(np.abs(MGC * np.cos(p) * w).max()) for p, w in pv)
    power_k = max(float(np.abs(MGC * np.sin(p) * w).max()) for p, w in pv)
    cases = {("torque", 1e100): ("at most", 0.5 * math.log10(INERTIA * a / 1e100)),
             ("torque", 1e308): ("at most", 0.5 * (math.log10(INERTIA * a) - 308)),
             ("torque_rate", 1e100): ("at most", math.log10(INERTIA * j / 1e100) / 3),
             ("power", 1e100): ("at most", math.log10(INERTIA * a * v / 1e100) / 3),
             ("torque_rate", 1e-300): ("about", math.log10(rate_k) + 300),
             ("power", 1e-300): ("about", math.log10(power_k) + 300)}
    for (quantity, value), (qualifier, log10_cycle) in cases.items():
        message = refused("limits", "--table", "656-1", option(quantity), repr(value))
        assert f"{option(quantity)} {value:g} {UNITS[quantity]} is out of range" in message
        found, (cycle,) = printed_cycle(message)
        assert found == qualifier, message
        tolerance = 2.5e-4 if qualifier == "at most" else 1e-3
        assert abs(math.log10(cycle) - log10_cycle) < tolerance, (quantity, value, message)


def test_the_range_ends_are_a_thousand_times_the_planned_cycle_either_way(tmp_path):
    """--max-velocity at peak/990 and peak·990 are taken (a 990 s and a 1/990 s cycle), at
    peak/1010 and peak·1010 refused."""
    peak = kinematic_peak(planned(), 1)
    for ratio in (990.0, 1 / 990.0):
        path = tmp_path / f"{ratio:.6g}.json"
        status, _, stderr = cli("limits", "--table", "656-1", "--max-velocity",
                                repr(peak / ratio), "--json", str(path))
        assert status == 0, stderr
        record = json.loads(path.read_text("utf-8"))
        assert record["shortest_cycle_s"] == pytest.approx(ratio, rel=1e-12)
    for ratio in (1010.0, 1 / 1010.0):
        message = refused("limits", "--table", "656-1", "--max-velocity", repr(peak / ratio))
        _, (cycle,) = printed_cycle(message)
        assert cycle == pytest.approx(ratio, rel=5e-4)


def test_each_limit_is_held_to_the_range_not_only_the_binding_one():
    """--max-jerk 1e100 beside a velocity limit that binds at 1.32 s: the jerk limit alone
    would allow a 1e-32 s cycle; refused (it is a typo, and its row would print 100 digits)."""
    message = refused("limits", "--table", "656-1", "--max-velocity", "150", "--max-jerk",
                      "1e100")
    assert "--max-jerk 1e+100 deg/s³ is out of range" in message


# ---- item 2: tables of degree ≤ 1 ---------------------------------------------------------

@pytest.fixture(scope="module")
def low_kernels(tmp_path_factory):
    """The TOML and the folder its tables were built into by the real ``build``."""
    folder = tmp_path_factory.mktemp("low_degree")
    toml = folder / "low.toml"
    toml.write_text(LOW_DEGREE_TOML, encoding="utf-8")
    run_cli("build", str(toml), "--out", str(folder / "k"), "-q", check=True)
    return toml, folder / "k"


def low_args(low_kernels, table: str) -> list[str]:
    toml, kernels = low_kernels
    return ["--table", table, "--file", str(toml), "--kernels", str(kernels)]


def spec(table: str) -> dict:
    return ind.toml_tables(LOW_DEGREE_TOML)[table]


def test_degree_1_velocity_limit_is_the_closed_form(low_kernels, tmp_path):
    trajectory = planned(1.0, spec("lin-3"))
    path = tmp_path / "limits.json"
    status, _, stderr = cli("limits", *low_args(low_kernels, "lin-3"), "--max-velocity",
                            "150", "--json", str(path))
    assert status == 0, stderr
    record = json.loads(path.read_text("utf-8"))
    # straight lines through the reference at the knots
    time, angle, _ = ind.stride("winter")
    knots = ind.gait_knots(1.0, 0.6)
    slopes = np.abs(np.diff(ind.Fourier.fit(time, angle).timed(1.0)(knots)) / np.diff(knots))
    assert kinematic_peak(trajectory, 1) == pytest.approx(slopes.max(), rel=1e-12)
    assert record["binding"] == "velocity"
    assert record["shortest_cycle_s"] == pytest.approx(slopes.max() / 150, rel=1e-12)
    at = record["at_planned"]
    assert at["peak_acceleration_deg_s2"] == 0 and at["peak_jerk_deg_s3"] == 0
    assert at["peak_velocity_deg_s"] == pytest.approx(slopes.max(), rel=1e-12)
    for q in ("torque", "torque_rate", "power"):
        assert at[PEAK_KEYS[q]] == pytest.approx(dynamic_peak(trajectory, q), rel=1e-8), q


def test_degree_1_torque_rate_falls_as_one_over_the_cycle(low_kernels, tmp_path):
    """With no acceleration, τ' = m g c cos θ θ'/s exactly: the shortest cycle is peak/limit,
    and the independent peak there equals the limit."""
    peak = dynamic_peak(planned(1.0, spec("lin-3")), "torque_rate")
    path = tmp_path / "limits.json"
    status, _, stderr = cli("limits", *low_args(low_kernels, "lin-3"), "--max-torque-rate",
                            "40", "--json", str(path))
    assert status == 0, stderr
    cycle = json.loads(path.read_text("utf-8"))["shortest_cycle_s"]
    assert cycle == pytest.approx(peak / 40, rel=1e-8)
    assert dynamic_peak(planned(cycle, spec("lin-3")), "torque_rate") == pytest.approx(
        40, rel=1e-8)


@pytest.mark.parametrize(("table", "quantity"), [("lin-3", "acceleration"), ("lin-3", "jerk"),
                                                 ("hold-3", "velocity"), ("hold-3", "power"),
                                                 ("hold-3", "torque_rate")])
def test_a_quantity_the_table_does_not_have_does_not_bound_the_cycle(low_kernels, table,
                                                                     quantity):
    message = refused("limits", *low_args(low_kernels, table), option(quantity), "100")
    assert f"the limits do not bound the cycle of table {table}" in message


def test_degree_0_torque_is_gravity_alone(low_kernels):
    """Held positions: the torque is m g c sin θ at every duration, so a limit below its
    largest value is refused with the static gravity torque, one above it does not bound."""
    angles = ind.exact_peaks(planned(1.0, spec("hold-3")))[0] * RAD
    gravity = MGC * float(np.abs(np.sin(angles)).max())
    message = refused("limits", *low_args(low_kernels, "hold-3"), "--max-torque",
                      repr(0.99 * gravity))
    assert f"the limit must exceed {gravity:.4f} N·m" in message
    message = refused("limits", *low_args(low_kernels, "hold-3"), "--max-torque",
                      repr(1.01 * gravity))
    assert "the limits do not bound the cycle of table hold-3" in message


def test_degree_1_with_damping_refuses_a_torque_limit_needing_a_very_slow_cycle(low_kernels):
    """τ = m g c sin θ + b θ'/s on straight lines: just above G, the limit needs b V̂/(L − G)
    at most (the proven end), and more than 1000 × the planned cycle."""
    from pspb_codegen.common import SettingError
    from pspb_codegen.design import (
        Limits,
        PlanSettings,
        load_reference,
        make_plan,
        resolve_tables,
        shortest_cycle,
    )
    from pspb_codegen.dynamics import HipModel

    toml, kernels = low_kernels
    (choice,) = resolve_tables(["lin-3"], [toml], kernels)
    plan = make_plan(load_reference(PlanSettings()), choice.table, choice.kernel)
    trajectory = planned(1.0, spec("lin-3"))
    gravity = MGC * float(np.abs(np.sin(ind.exact_peaks(trajectory)[0] * RAD)).max())
    limit = gravity * (1 + 1e-7)
    with pytest.raises(SettingError) as error:
        shortest_cycle(plan, Limits(torque=limit), HipModel(damping=2.0))
    message = str(error.value)
    assert len(message.splitlines()) == 1
    qualifier, (low, high) = printed_cycle(message)
    assert qualifier == "between" and low == 1000
    velocity = kinematic_peak(trajectory, 1) * RAD
    assert high == pytest.approx(2.0 * velocity / (limit - gravity), rel=1e-3)


def test_fit_of_a_degree_1_table_within_dynamic_limits(low_kernels, tmp_path):
    """fit --max-torque-rate --max-power on lin-3 (the batch screen samples its segments):
    the fitted trajectory, solved again independently, meets both."""
    folder = tmp_path / "free"
    status, _, stderr = cli("fit", *low_args(low_kernels, "lin-3"), "--out", str(folder))
    assert status == 0, stderr
    free = json.loads((folder / "fit.json").read_text("utf-8"))["fitted"]
    free_peaks = {q: dynamic_peak(solve_inputs("lin-3", free["knots_s"], free["states"],
                                               free["interior"], spec("lin-3")), q)
                  for q in ("torque_rate", "power")}
    limits = {q: 0.97 * float(v) for q, v in free_peaks.items()}
    folder = tmp_path / "limited"
    status, _, stderr = cli("fit", *low_args(low_kernels, "lin-3"), "--max-torque-rate",
                            repr(limits["torque_rate"]), "--max-power", repr(limits["power"]),
                            "--out", str(folder))
    assert status == 0, stderr
    record = json.loads((folder / "fit.json").read_text("utf-8"))
    fitted = record["fitted"]
    trajectory = solve_inputs("lin-3", fitted["knots_s"], fitted["states"], fitted["interior"],
                              spec("lin-3"))
    for q, limit in limits.items():
        peak = dynamic_peak(trajectory, q)
        assert peak <= limit, q
        assert record["at_planned"][PEAK_KEYS[q]] == pytest.approx(peak, rel=1e-7), q
    assert record["at_planned"]["peak_acceleration_deg_s2"] == 0


def test_fit_of_a_degree_0_table_within_a_power_limit(low_kernels, tmp_path):
    """Held positions: no velocity, so no power; the screen and the check say 0."""
    status, _, stderr = cli("fit", *low_args(low_kernels, "hold-3"), "--max-power", "1",
                            "--out", str(tmp_path / "fit"))
    assert status == 0, stderr
    record = json.loads((tmp_path / "fit" / "fit.json").read_text("utf-8"))
    assert record["at_planned"]["peak_power_W"] == 0
    assert record["at_planned"]["peak_velocity_deg_s"] == 0
