"""JSON records: the typed results as the files write them (the edge, and only the edge).

``metrics.json`` is :func:`metrics_record`, ``simulation.json`` is
:func:`simulation_record`, ``limits --json`` is :func:`limits_record`,
``fit.json`` is :func:`fit_record`;
:func:`plan_record` is a plan's inputs and coefficients.  Every value is a
plain ``float``/``int``/``str``/list/dict; nothing reads these dicts back to
compute.  Times computed from decimal inputs (knots ``toe_off · cycle``, a
CSV's duration) are written to 15 significant digits (:func:`decimal_times`),
so a knot at 0.68 s reads ``0.68``, not ``0.6799999999999999``.

How every text of the package writes a number is here too: :func:`fmt` (one
format: significant digits, thousands separated, ``—`` for a non-finite
value), :func:`counted` (``1 candidate``, ``2 candidates``), :func:`listed` and
:func:`between`.
"""

from __future__ import annotations

import math
from collections.abc import Iterable

import numpy as np

from ..design import (
    GRID_SAMPLES,
    LIMITED,
    CyclePeaks,
    FitResult,
    Limits,
    LimitsResult,
    Plan,
    Reference,
)
from ..dynamics import Simulation
from ..gait import QUANTITIES, error_summary
from ..spec import order_name
from .analysis import Analysis, TableAnalysis

#: Significant digits of a time computed from decimal inputs in a record: a double holds
#: 15 decimal digits exactly, so rounding to them removes only the binary noise of the
#: arithmetic (0.6 + 0.2 · 0.4 = 0.6799999999999999 → 0.68).
TIME_DIGITS = 15


def decimal_time(value: float) -> float:
    """``value`` rounded to :data:`TIME_DIGITS` significant digits."""
    return float(f"{value:.{TIME_DIGITS}g}")


def decimal_times(values: Iterable[float]) -> list[float]:
    """Each of ``values`` rounded as :func:`decimal_time` does, as a list."""
    return [decimal_time(v) for v in np.asarray(values, dtype=float).ravel()]


def fmt(value: float, digits: int = 4) -> str:
    """``value`` as every text of the package writes a number.

    Parameters
    ----------
    value : float
    digits : int
        Significant digits, trailing zeros kept (``0.5000``); a number of
        more integer digits than that is written whole (``12,346``).

    Returns
    -------
    str
        Thousands separated from 1,000 up, scientific below 0.001
        (``2.020e-04``), ``0`` for zero and ``—`` for a non-finite value
        (never ``nan`` or ``inf`` in prose).
    """
    if not math.isfinite(value):
        return "—"
    if value == 0:
        return "0"
    magnitude = abs(value)
    if magnitude < 1e-3:
        return f"{value:.{digits - 1}e}"
    # decimals after the point for `digits` significant ones, from the rounded magnitude
    exponent = int(f"{magnitude:.{digits - 1}e}".split("e")[1])
    return f"{value:,.{max(digits - 1 - exponent, 0)}f}"


def listed(names: Iterable[str], last: str = "and") -> str:
    """``a``, ``a and b``, ``a, b and c`` (``last="or"``: ``a, b or c``)."""
    names = list(names)
    return names[0] if len(names) == 1 else f"{', '.join(names[:-1])} {last} {names[-1]}"


def between(low: str, high: str) -> str:
    """One figure when both ends print alike (``93.8%``), else the range (``0.6%–93.8%``)."""
    return low if low == high else f"{low}–{high}"


def counted(count: int, noun: str, plural: str | None = None) -> str:
    """``"1 candidate"``, ``"2 candidates"``: a count and its noun, in the right number."""
    return f"{count:,} {noun if count == 1 else plural or noun + 's'}"


def reference_record(reference: Reference, samples: int = GRID_SAMPLES) -> dict:
    """What ``metrics.json`` says about the reference and the timing."""
    stride, model = reference.stride, reference.model
    return {
        "name": stride.name,
        "source": stride.source,
        "stride_duration_s": decimal_time(stride.duration),
        "data_toe_off_fraction": stride.toe_off,
        "timing": reference.timing,
        "cycle_duration_s": decimal_time(reference.cycle_duration),
        "toe_off_fraction": reference.toe_off,
        "knots_s": decimal_times(reference.knots),
        "samples": samples,
        "model": model.description,
        "harmonics": model.harmonics,
        "drift_deg": model.drift,
        "fit_residual_rms_deg": model.residual_rms,
        "fit_residual_max_deg": model.residual_max,
        "end_minus_start_deg": reference.end_minus_start,
    }


def plan_record(plan: Plan) -> dict:
    """A plan's inputs and coefficients (``states[i][r]``: derivative ``r`` at knot ``i``)."""
    return {"table": plan.name, "knots_s": decimal_times(plan.knots),
            "states": plan.states.tolist(),
            "interior": plan.interior.tolist(), "coefficients": plan.coefficients.tolist()}


def table_record(result: TableAnalysis) -> dict:
    """One table's entry of ``metrics.json``."""
    return {
        **{q: dict(result.errors[q]) for q in QUANTITIES},
        "position_error_share_by_segment": list(result.position_error_share),
        "knot_position_error_max_deg": result.knot_position_error,
        "via_points": [{"knot": v.knot, "time_s": decimal_time(v.time), "kind": v.kind,
                        **v.rmse}
                       for v in result.via_points],
        "knot_jumps": {q: result.jumps(q).tolist() for q in QUANTITIES},
        "integrated_squared_jerk_deg2_per_s5": result.integrated_squared_jerk,
        "peak_jerk_deg_per_s3": result.peak_jerk,
        "peaks": {q: {"min": float(low), "max": float(high)}
                  for q, (low, high) in zip(QUANTITIES, result.peaks, strict=True)},
        "continuity": [
            {"knot": k.knot, "class": k.continuity_class,
             "both": [order_name(r) for r in k.both],
             "left_only": [order_name(r) for r in k.left_only],
             "right_only": [order_name(r) for r in k.right_only]}
            for k in result.continuity],
        "dynamics": {"motion": dict(result.motion),
                     "pd": {**result.pd,
                            "position_rmse_vs_reference_deg": result.pd_position_rmse}},
        "plan": plan_record(result.plan),
    }


def metrics_record(analysis: Analysis) -> dict:
    """The content of ``metrics.json`` (with ``report --fit``, a ``fit`` entry per table)."""
    record = {"generator": analysis.generator,
              "reference": reference_record(analysis.reference, analysis.samples),
              "tables": {name: table_record(r) for name, r in analysis.tables.items()},
              "paper_checks": analysis.paper_checks}
    if analysis.fits:
        record["fit"] = {name: fit_record(f) for name, f in analysis.fits.items()}
    return record


def plan_errors(plan: Plan, samples: int = GRID_SAMPLES) -> dict:
    """RMSE, ADE, MAE, max of P, V, A, J against the plan's reference on the report's grid."""
    grid = plan.reference.grid(samples)
    return error_summary(plan.evaluate(grid), plan.reference.model.pvaj(grid))


def fit_record(result: FitResult) -> dict:
    """The content of ``fit.json``: the starting and fitted inputs, their errors, the cost.

    ``states[i][r]`` is derivative ``r`` at knot ``i`` for every column the
    table uses (entries the table does not read are the reference's values).
    ``limits`` and ``at_planned`` (the fitted cycle's peaks, as in ``limits
    --json``) are ``null`` for a fit without limits.  The timing's knots are
    rounded (:func:`decimal_times`), in both plans; a knot the search moved is
    written as it found it, so ``fitted.knots_s`` is the fitted plan's knots.
    """
    timing = result.initial.knots

    def side(plan: Plan) -> dict:
        knots = [decimal_time(k) if k == t else float(k)
                 for k, t in zip(plan.knots, timing, strict=True)]
        return {"knots_s": knots,
                "states": plan.states[:, :plan.table.state_columns].tolist(),
                "interior": plan.interior.tolist()}

    return {"table": result.fitted.name, "free": result.free, "objective": result.objective,
            "seed": result.seed, "periodic": result.periodic,
            "reference": reference_record(result.initial.reference),
            "initial": {**side(result.initial), "metrics": plan_errors(result.initial)},
            "fitted": {**side(result.fitted),
                       "coefficients": result.fitted.coefficients.tolist(),
                       "metrics": plan_errors(result.fitted)},
            "evaluations": result.evaluations, "seconds": result.seconds,
            "limits": None if result.limits is None else limit_values_record(result.limits),
            "at_planned": None if result.limit_check is None else {
                **cycle_peaks_record(result.limit_check.peaks, planned=True),
                "feasible": result.limit_check.feasible}}


def simulation_record(sim: Simulation, plan: Plan) -> dict:
    """The content of ``simulation.json``: the run, its grid, and its scores."""
    degrees = 180.0 / math.pi
    simulated = np.stack([sim.grid_angle, sim.grid_velocity, sim.grid_acceleration], 1) * degrees
    expected = plan.reference.model.pvaj(sim.grid_t)[:, :3]
    scores = error_summary(np.c_[simulated, np.zeros(len(simulated))],
                                   np.c_[expected, np.zeros(len(expected))])
    return {
        "parameters": {**sim.parameters, "table": plan.name,
                       "reference": reference_record(plan.reference),
                       "knots_s": decimal_times(plan.knots)},
        "grid": {"t": sim.grid_t.tolist(),
                 "desired_angle": (sim.grid_desired[:, 0] * degrees).tolist(),
                 "actual_angle": (sim.grid_angle * degrees).tolist(),
                 "torque": sim.grid_torque.tolist()},
        "summary": sim.summary(),
        "against_reference": {q: scores[q] for q in QUANTITIES[:3]},
        "units": {"angle": "deg", "t": "s", "torque": "N·m"},
    }


#: Key suffix (unit) of each limited quantity in ``limits --json``.
LIMIT_KEYS = {"velocity": "velocity_deg_s", "acceleration": "acceleration_deg_s2",
              "jerk": "jerk_deg_s3", "torque": "torque_Nm", "torque_rate": "torque_rate_Nm_s",
              "power": "power_W"}


def cycle_peaks_record(peaks: CyclePeaks, planned: bool = False) -> dict:
    """``{"cycle_s", "peak_velocity_deg_s", ...}`` of one cycle.

    ``planned``: the cycle is the timing's (decimal inputs), rounded as
    :func:`decimal_time` does; a cycle a search found is written as found.
    """
    cycle = decimal_time(peaks.cycle) if planned else peaks.cycle
    return {"cycle_s": cycle, **{f"peak_{LIMIT_KEYS[q]}": peaks.of(q) for q in LIMITED}}


def limit_values_record(limits: Limits) -> dict:
    """``{"velocity_deg_s": …, …}`` of every limit; ``null`` where not given."""
    return {LIMIT_KEYS[q]: getattr(limits, q) for q in LIMITED}


def limits_record(result: LimitsResult) -> dict:
    """The content of ``limits --json``; a limit not given is ``null``."""
    return {
        "table": result.plan.name,
        "limits": limit_values_record(result.limits),
        "shortest_cycle_s": result.shortest_cycle,
        "binding": result.binding,
        "at_shortest": cycle_peaks_record(result.at_shortest.peaks),
        "at_planned": {**cycle_peaks_record(result.at_planned.peaks, planned=True),
                       "feasible": result.at_planned.feasible},
    }


def start_word(result) -> str:
    """The fit's starting knots in one word or two, for column headers: ``paper`` or
    ``data timing`` (``--timing data``: the knots are the stride's own, not the paper's)."""
    return "paper" if result.initial.reference.timing == "paper" else "data timing"


def start_label(result) -> str:
    """The starting plan in headers and legends: ``paper knots`` or ``data-timing knots``."""
    return "paper knots" if result.initial.reference.timing == "paper" else "data-timing knots"
