"""The leg's part of what ``gait --mass`` and ``gait --simulate`` write.

``gait.json``'s ``dynamics`` and ``simulation`` sections, ``gait.md``'s sections on
them, and the figures ``gait_torques.png`` and ``gait_simulation.png``: from the
leg's torques along the plan (:class:`~pspb_codegen.design.GaitDynamics`) and its
RK4 run (:class:`~pspb_codegen.dynamics.LegSimulation`). Hip flexor, knee flexor
and ankle dorsiflexor moments positive; power = torque × joint rate.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np

from ..design import KINEMATIC, LEG_JOINTS, LEG_LIMITED, LEG_UNITS, LIMIT_UNITS, GaitDynamics
from .figures import pyplot
from .records import fmt


def unit_key(quantity: str) -> str:
    return {"velocity": "deg_s", "acceleration": "deg_s2", "jerk": "deg_s3", "torque": "Nm",
            "torque_rate": "Nm_s", "power": "W"}[quantity]


def peaks_record(peaks: Mapping[str, float]) -> dict:
    return {f"{q}_{unit_key(q)}": peaks[q] for q in (*KINEMATIC, *LEG_LIMITED) if q in peaks}


def dynamics_record(dynamics: GaitDynamics, body: Mapping[str, object]) -> dict:
    """``gait.json["dynamics"]``: the leg model, its load, each joint's torque, torque rate
    and power over the planned cycle, their peaks per phase, the work."""
    phases = ("stance", "swing") if dynamics.load is not None else ("swing",)
    return {
        **body,
        "model": dict(dynamics.model.__dict__),
        "hip": "fixed: the plan has no pelvis path (no base motion)",
        "load": None if dynamics.load is None else dynamics.load.source,
        "load_samples": None if dynamics.load is None else {
            "fraction": dynamics.load.fraction.tolist(),
            **{name: dynamics.load.wrench[:, c].tolist()
               for c, name in enumerate(("fx_N", "fy_N", "moment_about_ankle_Nm"))}},
        "limits_over": "the cycle" if dynamics.load is not None else
        "the swing (no force plate: a stance without its load is no stance)",
        "convention": "hip flexor, knee flexor, ankle dorsiflexor moments positive; "
                      "power = torque × joint rate",
        "t_s": dynamics.t.tolist(),
        "joints": {joint: {"torque_Nm": dynamics.torque[:, i].tolist(),
                           "torque_rate_Nm_s": dynamics.torque_rate[:, i].tolist(),
                           "power_W": dynamics.power[:, i].tolist()}
                   for i, joint in enumerate(LEG_JOINTS)},
        "peaks": {joint: {phase: peaks_record(dynamics.peaks(1.0, phase)[joint])
                          if phase in phases else None for phase in ("stance", "swing")}
                  for joint in LEG_JOINTS},
        "static_torque_Nm": dynamics.static_peaks(),
        "work_J": {joint: {phase: dynamics.work(phase)[joint] for phase in phases}
                   for joint in LEG_JOINTS},
    }


def simulation_section(sim) -> dict:
    """``gait.json["simulation"]``: the leg's RK4 run along the plan, summary and series."""
    step = max(1, (len(sim.t) - 1) // 1000)  # at most ~1,000 samples of each series
    keep = np.r_[np.arange(0, len(sim.t) - 1, step), len(sim.t) - 1]
    return {"parameters": sim.parameters,
            "summary": sim.summary(),
            "t_s": sim.t[keep].tolist(),
            "joints": {joint: {"angle_deg": np.degrees(sim.q[keep, i]).tolist(),
                               "desired_deg": np.degrees(sim.desired[keep, i, 0]).tolist(),
                               "torque_Nm": sim.torque[keep, i].tolist()}
                       for i, joint in enumerate(LEG_JOINTS)}}


def quantity_units(quantity: str) -> str:
    return LIMIT_UNITS.get(quantity) or LEG_UNITS[quantity]


def leg_markdown(dynamics: GaitDynamics) -> list[str]:
    """``gait.md``'s section on the leg's torques along the plan."""
    load = dynamics.load
    lines = ["## Torques along the plan", "",
             "The leg model (thigh, shank, foot) driven by the planned hip, knee and ankle, "
             "hanging from a **fixed** hip joint (the plan has no pelvis path). Swing: no load. "
             + ("Stance: " + load.source + " (the pelvis upright)."
                if load is not None else "No force plate: the stance is left out (a leg in the "
                "air is no stance)."),
             "Hip flexor, knee flexor, ankle dorsiflexor moments positive; power = torque × "
             f"joint rate. Sampled at {len(dynamics.t):,} times (both sides of every knot).", "",
             "| joint | phase | peak torque (N·m) | peak torque rate (N·m/s) | peak power (W) | "
             "positive work (J) | negative work (J) |",
             "| --- | --- | ---: | ---: | ---: | ---: | ---: |"]
    phases = ("stance", "swing") if load is not None else ("swing",)
    for joint in LEG_JOINTS:
        for phase in phases:
            peaks, work = dynamics.peaks(1.0, phase)[joint], dynamics.work(phase)[joint]
            lines.append(f"| {joint} | {phase} | {fmt(peaks['torque'])} | "
                         f"{fmt(peaks['torque_rate'])} | {fmt(peaks['power'])} | "
                         f"{fmt(work['positive_J'])} | {fmt(work['negative_J'])} |")
    static = dynamics.static_peaks()
    lines += ["", "Static torque (gravity" + (" and the load" if load is not None else "")
              + ", the least any cycle needs): "
              + ", ".join(f"{j} {fmt(v)} N·m" for j, v in static.items()) + "."]
    return lines


def simulation_markdown(sim) -> list[str]:
    """``gait.md``'s section on the leg's simulation."""
    par = sim.parameters
    lines = ["## The leg simulated along the plan", "",
             f"{par['controller']['mode']}, RK4 with {par['integrator']['steps']:,} steps "
             f"(at most {par['integrator']['dt_max_s']:g} s), hip fixed, load: {par['load']}.",
             "", "| joint | tracking RMSE (°) | peak error (°) | peak torque (N·m) | RMS torque "
             "(N·m) | positive work (J) | negative work (J) |",
             "| --- | ---: | ---: | ---: | ---: | ---: | ---: |"]
    for joint, row in sim.summary().items():
        lines.append(f"| {joint} | {fmt(row['tracking_rmse_deg'])} | {fmt(row['peak_error_deg'])} "
                     f"| {fmt(row['peak_torque_Nm'])} | {fmt(row['rms_torque_Nm'])} | "
                     f"{fmt(row['positive_J'])} | {fmt(row['negative_J'])} |")
    return lines


def draw_torques(dynamics: GaitDynamics, path: Path) -> Path:
    """``gait_torques.png``: each joint's torque and power over the cycle, stance shaded."""
    plt = pyplot()
    fig, axes = plt.subplots(2, 3, figsize=(13, 6), sharex=True)
    percent = 100.0 * dynamics.t / dynamics.cycle_s
    toe = 100.0 * dynamics.toe_off_s / dynamics.cycle_s
    limited = dynamics.phase()
    for i, joint in enumerate(LEG_JOINTS):
        for row, (values, label) in enumerate(((dynamics.torque[:, i], "torque (N·m)"),
                                               (dynamics.power[:, i], "power (W)"))):
            ax = axes[row, i]
            shown = np.where(limited, values, np.nan)
            ax.plot(percent, shown, color="tab:red", lw=1.2)
            if dynamics.load is None:
                ax.plot(percent, np.where(limited, np.nan, values), color="0.6", lw=0.8,
                        ls=":", label="stance without its load (left out)")
                ax.legend(frameon=False, loc="best", fontsize=8)
            ax.axvspan(0.0, toe, color="0.92", zorder=0)
            ax.axhline(0.0, color="0.4", lw=0.6)
            ax.set_title(f"{joint} {label}", loc="left")
    for ax in axes[-1]:
        ax.set_xlabel("gait cycle (%) — stance shaded")
    load = "recorded load in stance" if dynamics.load is not None else "no force plate"
    fig.suptitle(f"The leg along the plan: hip fixed, {load}; flexor/dorsiflexor moments "
                 "positive")
    fig.tight_layout(rect=(0, 0, 1, 0.95))
    from ..common import save_figure

    save_figure(fig, path)
    plt.close(fig)
    return path


def draw_leg_simulation(sim, path: Path) -> Path:
    """``gait_simulation.png``: each joint's desired and simulated angle, torque, error."""
    plt = pyplot()
    fig, axes = plt.subplots(3, 3, figsize=(13, 8), sharex=True)
    for i, joint in enumerate(LEG_JOINTS):
        axes[0, i].plot(sim.t, np.degrees(sim.desired[:, i, 0]), color="black", ls="--",
                        lw=1.1, label="desired (plan)")
        axes[0, i].plot(sim.t, np.degrees(sim.q[:, i]), color="tab:red", lw=1.1,
                        label="simulated")
        axes[0, i].set_title(f"{joint} angle (deg)", loc="left")
        axes[1, i].plot(sim.t, sim.torque[:, i], color="tab:blue", lw=1.1)
        axes[1, i].set_title(f"{joint} torque (N·m)", loc="left")
        axes[2, i].plot(sim.t, np.degrees(sim.tracking_error[:, i]), color="tab:purple", lw=1.1)
        axes[2, i].set_title(f"{joint} tracking error (deg)", loc="left")
        axes[2, i].set_xlabel("time (s)")
    axes[0, 0].legend(frameon=False)
    fig.suptitle(f"The leg simulated along the plan: {sim.parameters['controller']['mode']}, "
                 "RK4, hip fixed")
    fig.tight_layout(rect=(0, 0, 1, 0.95))
    from ..common import save_figure

    save_figure(fig, path)
    plt.close(fig)
    return path
