"""JSON records: the typed results as the files write them (the edge, and only the edge).

``metrics.json`` is :func:`metrics_record`, ``simulation.json`` is
:func:`simulation_record`, ``limits --json`` is :func:`limits_record`,
``fit.json`` is :func:`fit_record`;
:func:`plan_record` is a plan's inputs and coefficients.  Every value is a
plain ``float``/``int``/``str``/list/dict; nothing reads these dicts back to
compute.
"""

from __future__ import annotations

import math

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


def reference_record(reference: Reference, samples: int = GRID_SAMPLES) -> dict:
    """What ``metrics.json`` says about the reference and the timing."""
    stride, model = reference.stride, reference.model
    return {
        "name": stride.name,
        "source": stride.source,
        "stride_duration_s": stride.duration,
        "data_toe_off_fraction": stride.toe_off,
        "timing": reference.timing,
        "cycle_duration_s": reference.cycle_duration,
        "toe_off_fraction": reference.toe_off,
        "knots_s": reference.knots.tolist(),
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
    return {"table": plan.name, "knots_s": plan.knots.tolist(), "states": plan.states.tolist(),
            "interior": plan.interior.tolist(), "coefficients": plan.coefficients.tolist()}


def table_record(result: TableAnalysis) -> dict:
    """One table's entry of ``metrics.json``."""
    return {
        **{q: dict(result.errors[q]) for q in QUANTITIES},
        "position_error_share_by_segment": list(result.position_error_share),
        "via_points": [{"knot": v.knot, "time_s": v.time, "kind": v.kind, **v.rmse}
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
    --json``) are ``null`` for a fit without limits.
    """
    def side(plan: Plan) -> dict:
        return {"knots_s": plan.knots.tolist(),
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
                **cycle_peaks_record(result.limit_check.peaks),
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
                       "knots_s": plan.knots.tolist()},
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


def cycle_peaks_record(peaks: CyclePeaks) -> dict:
    """``{"cycle_s", "peak_velocity_deg_s", ...}`` of one cycle."""
    return {"cycle_s": peaks.cycle, **{f"peak_{LIMIT_KEYS[q]}": peaks.of(q) for q in LIMITED}}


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
        "at_planned": {**cycle_peaks_record(result.at_planned.peaks),
                       "feasible": result.at_planned.feasible},
    }
