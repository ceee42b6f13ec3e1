"""What ``gait`` writes: ``gait.json``, ``gait.md``, the figures, and the controller's C.

Every number comes from the recording's strides (:mod:`pspb_codegen.recordings`),
the gait's plans (:class:`~pspb_codegen.design.GaitPlan`), its limits
(:class:`~pspb_codegen.design.GaitLimits`), with ``--mass`` the leg's torques along
the plan (:class:`~pspb_codegen.design.GaitDynamics`) and with ``--simulate`` the
leg's RK4 run (:class:`~pspb_codegen.dynamics.LegSimulation`); nothing is read back
from a record.
Angles in degrees in the one convention of docs/gait.md (hip and knee flexion,
ankle dorsiflexion positive).
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np

from ..common import __version__
from ..design import (
    GaitDynamics,
    GaitLimits,
    GaitPlan,
    JointPlan,
    Plan,
)
from ..gait import QUANTITIES, error_summary
from ..recordings import CONVENTIONS
from .figures import SYMBOLS, pyplot, segment_curves
from .gait_leg_output import (
    draw_leg_simulation,
    draw_torques,
    dynamics_record,
    leg_markdown,
    peaks_record,
    quantity_units,
    simulation_markdown,
    simulation_section,
    unit_key,
)
from .records import fmt


def position_errors(plan: Plan, joint: JointPlan) -> dict[str, float]:
    """RMSE, ADE, MAE, max of the position against the joint's mean curve, at its samples."""
    samples = np.zeros((len(joint.grid), 4))
    samples[:, 0] = plan.evaluate(joint.grid)[:, 0]
    target = np.zeros_like(samples)
    target[:, 0] = joint.curve.mean_deg
    return error_summary(samples, target)["position"]


def reference_errors(plan: Plan, joint: JointPlan) -> dict[str, dict[str, float]]:
    """RMSE, ADE, MAE, max of P, V, A, J against the joint's periodic reference model.

    What the fit minimises; the mean curve's own drift (end minus start) is
    not in it: a gait that repeats cannot follow a drift, so against the
    samples (:func:`position_errors`) every plan keeps the model's residual.
    """
    model = plan.reference.model
    return error_summary(plan.evaluate(joint.grid), model.pvaj(joint.grid))


def within_sd(plan: Plan, joint: JointPlan) -> float | None:
    """Fraction of the mean curve's samples where the plan stays inside mean ± 1 SD."""
    if joint.curve.sd_deg is None:
        return None
    gap = np.abs(plan.evaluate(joint.grid)[:, 0] - joint.curve.mean_deg)
    return float(np.mean(gap <= joint.curve.sd_deg))


def cycle_closure(plan: Plan) -> list[float]:
    """P, V, A, J at the cycle's start minus at its end: the step walked again at heel strike."""
    ends = plan.evaluate(np.array([plan.knots[0], plan.knots[-1]]))
    return (ends[0] - ends[1]).tolist()


def plan_side(plan: Plan, joint: JointPlan) -> dict:
    """A joint's plan as ``gait.json`` gives it (``states[i][r]``: derivative r at knot i)."""
    errors = position_errors(plan, joint)
    vs_reference = reference_errors(plan, joint)
    return {"knots_s": plan.knots.tolist(),
            "states": plan.states[:, :plan.table.state_columns].tolist(),
            "interior": plan.interior.tolist(),
            "coefficients": plan.coefficients.tolist(),
            "rmse_deg": errors["rmse"], "position_vs_mean_deg": errors,
            "rmse_vs_reference_deg": vs_reference["position"]["rmse"],
            "vs_reference": vs_reference,
            "within_sd": within_sd(plan, joint),
            "closure_pvaj": cycle_closure(plan)}


def gait_limits_record(limits: GaitLimits) -> dict:
    """``gait.json["limits"]``: the shortest common cycle, the binding joint, every joint's."""
    at_shortest = limits.peaks_at(limits.factor)
    return {
        "limits": {j: {f"{q}_{unit_key(q)}": v for q, v in given.items()}
                   for j, given in limits.limits.items()},
        "shortest_cycle_s": limits.shortest_cycle_s,
        "planned_cycle_s": limits.planned_cycle_s,
        "factor": limits.factor,
        "binding_joint": limits.binding_joint,
        "binding": limits.binding[limits.binding_joint],
        "joints": {j: {"shortest_cycle_s": limits.factors[j] * limits.planned_cycle_s
                       if j in limits.factors else None,
                       "binding": limits.binding.get(j),
                       "at_planned": peaks_record(limits.peaks_at(1.0)[j]),
                       "at_shortest": peaks_record(at_shortest[j])}
                   for j in limits.planned_peaks},
    }


def gait_record(data, gait: GaitPlan, limits: GaitLimits | None,
                dynamics: GaitDynamics | None = None, body: Mapping | None = None,
                simulation=None) -> dict:
    """The content of ``gait.json`` (``dynamics`` and ``simulation`` only when computed)."""
    joints = {}
    for name, joint in gait.joints.items():
        joints[name] = {
            "convention": CONVENTIONS[name],
            "mean_deg": np.asarray(joint.curve.mean_deg).tolist(),
            "sd_deg": None if joint.curve.sd_deg is None
            else np.asarray(joint.curve.sd_deg).tolist(),
            "table": joint.planned.name,
            "reference": {"model": joint.planned.reference.model.description,
                          "harmonics": joint.planned.reference.model.harmonics,
                          "residual_rms_deg": joint.planned.reference.model.residual_rms,
                          "mean_end_minus_start_deg": float(joint.curve.mean_deg[-1]
                                                            - joint.curve.mean_deg[0])},
            "paper_knots": plan_side(joint.planned, joint),
            "fitted": None if joint.fit is None else plan_side(joint.fit.fitted, joint),
        }
    return {
        "generator": f"pspb_codegen {__version__}",
        "recording": data.source,
        "side": data.side,
        "cutoff_hz": data.cutoff_hz,
        "convention": data.convention,
        "cycle_s": gait.cycle_s,
        "toe_off_fraction": gait.toe_off,
        "shared_knots_s": gait.shared_knots.tolist(),
        "strides": [{"start_s": s.start_s, "end_s": s.end_s, "toe_off_s": s.toe_off_s,
                     "duration_s": s.duration_s, "toe_off_fraction": s.toe_off_fraction,
                     "events": s.events} for s in data.strides],
        "joints": joints,
        "limits": None if limits is None else gait_limits_record(limits),
        **({"dynamics": dynamics_record(dynamics, body or {})} if dynamics is not None else {}),
        **({"simulation": simulation_section(simulation)} if simulation is not None else {}),
    }


def _rmse_pair(plan: Plan, joint: JointPlan) -> str:
    samples = position_errors(plan, joint)["rmse"]
    model = reference_errors(plan, joint)["position"]["rmse"]
    return f"{_number(samples)} ({_number(model)})"


def _number(value: float | None, digits: int = 4) -> str:
    return "—" if value is None else fmt(value, digits)


def gait_markdown(data, gait: GaitPlan, limits: GaitLimits | None,
                  figures: list[str], dynamics: GaitDynamics | None = None,
                  simulation=None) -> str:
    """``gait.md``: the strides, each joint's plan and fit, the limits, the figures."""
    n = len(data.strides)
    lines = [
        f"# Gait of {data.source} ({data.side} side)",
        "",
        f"Generated by pspb_codegen {__version__}. {n} complete stride{'s' if n != 1 else ''}; "
        f"markers low-pass filtered at {data.cutoff_hz:g} Hz (2nd-order Butterworth forward "
        "and backward, the cut-off the −3 dB point of both passes); angles in degrees, hip and "
        "knee flexion and ankle dorsiflexion positive (docs/gait.md).",
        "",
        f"Mean cycle {gait.cycle_s:.4g} s, toe-off at {gait.toe_off:.3f} of it: the knots every "
        f"joint shares are {', '.join(f'{k:.4g}' for k in gait.shared_knots)} s.",
        "",
        "| stride | start (s) | end (s) | duration (s) | toe-off | events |",
        "| ---: | ---: | ---: | ---: | ---: | --- |",
    ]
    for i, s in enumerate(data.strides, 1):
        lines.append(f"| {i} | {s.start_s:.3f} | {s.end_s:.3f} | {s.duration_s:.3f} | "
                     f"{s.toe_off_fraction:.3f} | {s.events} |")
    lines += ["", "## Joints", "",
              "RMSE of the position against each joint's mean curve at its samples, and in "
              "brackets against the mean curve's periodic reference model (what the plans "
              "follow: a gait that repeats cannot follow the mean curve's drift, end − start, "
              "so against the samples every plan keeps the model's residual); *within SD*: the "
              "share of the cycle inside mean ± 1 SD of the strides (— for one stride); "
              "*closure*: the step in P, V, A, J when the cycle is walked again.", "",
              "| joint | table | range of motion (°) | end − start of the mean (°) | paper knots: "
              "RMSE (°) | fitted: RMSE (°) | fitted: within SD | closure P, V, A, J |",
              "| --- | --- | ---: | ---: | ---: | ---: | ---: | --- |"]
    for name, joint in gait.joints.items():
        mean = np.asarray(joint.curve.mean_deg)
        paper = _rmse_pair(joint.planned, joint)
        fitted = "—" if joint.fit is None else _rmse_pair(joint.fit.fitted, joint)
        closure = cycle_closure(joint.plan)
        lines.append(f"| {name} | {joint.planned.name} | {mean.max() - mean.min():.1f} | "
                     f"{mean[-1] - mean[0]:+.2f} | {paper} | {fitted} | "
                     f"{_number(None if joint.fit is None else within_sd(joint.plan, joint), 3)} "
                     f"| {', '.join(f'{c:.1e}' for c in closure)} |")
    if limits is not None:
        lines += ["", "## Limits", "",
                  f"Shortest common cycle **{limits.shortest_cycle_s:.4g} s** (planned "
                  f"{limits.planned_cycle_s:.4g} s), all joints time-scaled together; binding: "
                  f"**{limits.binding_joint}** ({limits.binding[limits.binding_joint]}).", "",
                  "| joint | limits | its own shortest cycle (s) |", "| --- | --- | ---: |"]
        for name, given in limits.limits.items():
            text = ", ".join(f"{q.replace('_', ' ')} {v:g} {quantity_units(q)}"
                             for q, v in given.items())
            own = limits.factors[name] * limits.planned_cycle_s
            lines.append(f"| {name} | {text} | {own:.4g} |")
    if dynamics is not None:
        lines += ["", *leg_markdown(dynamics)]
    if simulation is not None:
        lines += ["", *simulation_markdown(simulation)]
    lines += ["", "## Figures", "", *(f"![{f}]({f})" for f in figures), ""]
    return "\n".join(lines)


def draw_joint(data, joint: JointPlan, name: str, path: Path) -> Path:
    """``gait_<joint>.png``: every stride thin, mean ± SD, the paper-knot plan and the fit."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(9, 4.2))
    percent = np.linspace(0.0, 100.0, len(joint.curve.mean_deg))
    for i, stride in enumerate(data.strides):
        ax.plot(percent, stride.degrees[name], color="0.6", lw=0.7,
                label="strides" if i == 0 else None)
    mean = np.asarray(joint.curve.mean_deg)
    if joint.curve.sd_deg is not None:
        sd = np.asarray(joint.curve.sd_deg)
        ax.fill_between(percent, mean - sd, mean + sd, color="0.85", label="mean ± 1 SD")
    ax.plot(percent, mean, color="black", lw=1.4, label="mean")
    scale = 100.0 / joint.planned.cycle_duration
    for plan, colour, label in ((joint.planned, "tab:blue", "paper knots"),
                                *(((joint.fit.fitted, "tab:red", "fitted"),) if joint.fit else ())):
        for i, (ts, values) in enumerate(segment_curves(plan)):
            ax.plot(ts * scale, values[:, 0], color=colour, lw=1.2, label=label if i == 0 else None)
        ax.plot(plan.knots * scale, plan.states[:, 0], "o", color=colour, ms=3.5)
    toe = joint.planned.toe_off_time * scale
    ax.axvline(toe, color="0.3", lw=0.8, ls="--", label="toe-off")
    ax.set_xlabel("gait cycle (%)")
    ax.set_ylabel(f"{name} ({CONVENTIONS[name]}, deg)")
    ax.set_title(f"{name}: {joint.planned.name} on {len(data.strides)} stride(s) of "
                 f"{data.source}", loc="left")
    ax.legend(loc="best", ncol=3, frameon=False)
    fig.tight_layout()
    from ..common import save_figure

    save_figure(fig, path)
    plt.close(fig)
    return path


def draw_gait(gait: GaitPlan, path: Path) -> Path:
    """``gait.png``: every joint's P, V, A, J over one cycle, one column per derivative."""
    plt = pyplot()
    fig, axes = plt.subplots(len(gait.joints), 4, figsize=(13, 2.6 * len(gait.joints)),
                             sharex=True, squeeze=False)
    for row, (name, joint) in enumerate(gait.joints.items()):
        plan = joint.plan
        for r, q in enumerate(QUANTITIES):
            ax = axes[row, r]
            for ts, values in segment_curves(plan):
                ax.plot(100.0 * ts / gait.cycle_s, values[:, r], color="tab:red", lw=1.1)
            ax.axvline(100.0 * gait.toe_off, color="0.3", lw=0.7, ls="--")
            ax.set_title(f"{name} {SYMBOLS[q]}", loc="left")
        axes[row, 0].set_ylabel(f"{name} (deg, /s, /s², /s³)")
    for ax in axes[-1]:
        ax.set_xlabel("gait cycle (%)")
    tables = ", ".join(f"{j} {p.plan.name}" for j, p in gait.joints.items())
    fig.suptitle(f"The gait's plan: {tables} over a {gait.cycle_s:.3g} s cycle (toe-off dashed)")
    fig.tight_layout(rect=(0, 0, 1, 0.96))
    from ..common import save_figure

    save_figure(fig, path)
    plt.close(fig)
    return path


def write_gait(data, gait: GaitPlan, limits: GaitLimits | None, out: Path, *,
               c_out: Path | None = None, name: str = "gait",
               dynamics: GaitDynamics | None = None, body: Mapping | None = None,
               simulation=None) -> list[Path]:
    """Write ``gait.json``, ``gait.md``, the figures and, with ``c_out``, the C; their paths.

    ``dynamics`` (the leg's torques) adds ``gait_torques.png`` and a ``dynamics``
    section, ``body`` the settings it records (mass, height, segment table, where
    the lengths came from); ``simulation`` (a leg RK4 run) adds
    ``gait_simulation.png`` and a ``simulation`` section.

    Everything is built in staging folders beside ``out`` and ``c_out`` and moved
    into place together (:func:`~pspb_codegen.common.staged_folders`): an interrupt
    or a failure leaves both folders as they were; their other files are kept.
    """
    from ..common import json_text, staged_folders, write_atomically

    figures = {"gait.png": lambda p: draw_gait(gait, p)}
    for joint_name, joint in gait.joints.items():
        figures[f"gait_{joint_name}.png"] = (
            lambda p, j=joint, n=joint_name: draw_joint(data, j, n, p))
    if dynamics is not None:
        figures["gait_torques.png"] = lambda p: draw_torques(dynamics, p)
    if simulation is not None:
        figures["gait_simulation.png"] = lambda p: draw_leg_simulation(simulation, p)
    record = gait_record(data, gait, limits, dynamics, body, simulation)
    files = {"gait.json": json_text(record).encode("utf-8"),
             "gait.md": gait_markdown(data, gait, limits, list(figures), dynamics,
                                      simulation).encode("utf-8")}
    sources = gait.c_sources(name, str(data.source)) if c_out is not None else {}
    out = Path(out)
    with staged_folders(out, c_out) as (stage, c_stage):
        for file, draw in figures.items():
            draw(stage / file)
        for file, content in files.items():
            write_atomically(stage / file, content)
        for file, text in sources.items():
            write_atomically(c_stage / file, text.encode("utf-8"))
    return [*(out / file for file in (*figures, *files)),
            *(Path(c_out) / file for file in sources)]
