"""The reproduction report: every table against a real hip reference.

:func:`analyse` computes everything (a plain dict, the content of
``metrics.json``); :func:`render_markdown` and :mod:`pspb_codegen.figures`
present it; :func:`write_report` writes the files.  The paper's published
figures are kept here only to be printed beside ours, never to tune anything.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from itertools import pairwise
from pathlib import Path

import numpy as np

from . import __version__, metrics
from .continuity import knot_continuity
from .errors import SettingError
from .files import write_atomically
from .gait import (
    DEFAULT_HARMONICS,
    DEFAULT_TOE_OFF,
    PAPER_CYCLE,
    PAPER_TOE_OFF,
    FourierReference,
    Stride,
    builtin_stride,
    gait_plan,
    plan_inputs,
    read_stride_csv,
)
from .runtime import load
from .spec import order_name
from .toml_tables import table as builtin_table
from .toml_tables import tables as builtin_names

#: The paper's Tables VIII-X: (RMSE, ADE) of position, velocity, acceleration, jerk.
PAPER_RESULTS: dict[str, dict[str, tuple[float, float]]] = {
    "434-1": {"position": (0.4574, 0.0455), "velocity": (0.2141, 0.0213),
              "acceleration": (30.2723, 3.0122), "jerk": (7297.5864, 726.1370)},
    "434-2": {"position": (0.0172, 0.0017), "velocity": (0.2141, 0.0213),
              "acceleration": (149.1475, 14.8407), "jerk": (7403.6354, 736.6893)},
    "545-1": {"position": (10.9089, 1.0855), "velocity": (3.1170, 0.3102),
              "acceleration": (442.1972, 44.0003), "jerk": (52944.2011, 5268.1449)},
    "545-2": {"position": (0.1242, 0.0124), "velocity": (0.5167, 0.0514),
              "acceleration": (227.6179, 22.6488), "jerk": (66940.5884, 6660.8375)},
    "656-1": {"position": (0.6153, 0.0612), "velocity": (0.0022, 0.00022),
              "acceleration": (21.9663, 2.1857), "jerk": (3853.6152, 383.4491)},
    "656-2": {"position": (0.3128, 0.0311), "velocity": (0.0022, 0.00022),
              "acceleration": (41.238, 4.1033), "jerk": (4611.0020, 458.8118)},
}
GRID_SAMPLES = 101
#: Samples per segment for the smooth curves of the figures.
PLOT_SAMPLES = 60


@dataclass(frozen=True)
class ReportSettings:
    """What the report compares.

    ``reference`` is ``"winter"``, ``"csu"`` or a CSV path; ``timing`` is
    ``"paper"`` (1.0 s cycle, toe-off 0.6 s, the reference time-scaled) or
    ``"data"`` (the stride's own duration and toe-off).
    """

    reference: str = "winter"
    timing: str = "paper"
    tables: tuple[str, ...] = ()
    toe_off: float | None = None
    harmonics: int = DEFAULT_HARMONICS
    column: str | None = None
    cycle_duration: float | None = None


def load_stride(settings: ReportSettings) -> Stride:
    """The stride named by the settings (built-in or CSV)."""
    if settings.reference in ("winter", "csu"):
        return builtin_stride(settings.reference)
    return read_stride_csv(settings.reference, column=settings.column,
                           cycle_duration=settings.cycle_duration)


def plan_trajectory(settings: ReportSettings, name: str,
                    reference: tuple[FourierReference, dict] | None = None) -> dict:
    """Plan one table on the settings' stride: knots, states, coefficients.

    Returns a dict with ``table``, ``kernel``, ``knots``, ``states``,
    ``interior``, ``coeffs``, ``reference`` (the model on the planned timing)
    and ``reference_info`` (what ``metrics.json`` says about it).
    """
    model, info = reference or reference_model(settings)
    table = builtin_table(name)
    kernel = load(name)
    knots = np.array(info["knots_s"])
    states, interior = plan_inputs(table, model, knots)
    return {"table": table, "kernel": kernel, "knots": knots, "states": states,
            "interior": interior, "coeffs": kernel.coefficients(knots, states, interior),
            "reference": model, "reference_info": info}


def reference_model(settings: ReportSettings) -> tuple[FourierReference, dict]:
    """The fitted reference on the planned timing, and its description."""
    if settings.timing not in ("paper", "data"):
        raise SettingError(f"timing must be 'paper' or 'data', got {settings.timing!r}")
    stride = load_stride(settings)
    fitted = FourierReference.fit(stride, settings.harmonics)
    if settings.timing == "paper":
        cycle = PAPER_CYCLE
        toe_off = settings.toe_off if settings.toe_off is not None else PAPER_TOE_OFF
        model = fitted.scaled(cycle)
    else:
        cycle = stride.duration
        toe_off = settings.toe_off if settings.toe_off is not None else (
            stride.toe_off if stride.toe_off is not None else DEFAULT_TOE_OFF)
        model = fitted
    info = {
        "name": stride.name,
        "source": stride.source,
        "stride_duration_s": stride.duration,
        "data_toe_off_fraction": stride.toe_off,
        "timing": settings.timing,
        "cycle_duration_s": cycle,
        "toe_off_fraction": toe_off,
        "knots_s": gait_plan(cycle, toe_off).tolist(),
        "samples": GRID_SAMPLES,
        "model": "least-squares Fourier series plus linear drift",
        "harmonics": model.harmonics,
        "drift_deg": model.drift,
        "fit_residual_rms_deg": model.residual_rms,
        "fit_residual_max_deg": model.residual_max,
        "end_minus_start_deg": float(stride.angle[-1] - stride.angle[0]),
    }
    return model, info


def analyse(settings: ReportSettings,
            progress: Callable[[str], None] | None = None) -> dict:
    """Compute the whole report as a JSON-ready dict (units: degrees, seconds)."""
    reference = reference_model(settings)
    info = reference[1]
    grid = np.linspace(0.0, info["cycle_duration_s"], GRID_SAMPLES)
    tables = {}
    for name in settings.tables or tuple(builtin_names()):
        if progress:
            progress(name)
        tables[name] = analyse_table(plan_trajectory(settings, name, reference), grid)
    return {"generator": f"pspb_codegen {__version__}", "reference": info, "tables": tables}


def analyse_table(plan: dict, grid: np.ndarray) -> dict:
    """Metrics of one planned table (see :func:`plan_trajectory`)."""
    table, kernel, knots = plan["table"], plan["kernel"], plan["knots"]
    coeffs, reference = plan["coeffs"], plan["reference"]
    samples = kernel.evaluate(coeffs, knots, grid)
    result: dict = metrics.error_summary(samples, reference.pvaj(grid))
    via = []
    for k in range(1, len(knots) - 1):
        window = metrics.window_times(knots[k])
        errors = metrics.error_summary(kernel.evaluate(coeffs, knots, window),
                                       reference.pvaj(window))
        via.append({"knot": k, "time_s": float(knots[k]),
                    "kind": "toe-off" if k == len(table.segments) else "via point",
                    **{q: errors[q]["rmse"] for q in metrics.QUANTITIES}})
    jumps = metrics.knot_jumps(coeffs, knots)
    segment_of = np.clip(np.searchsorted(knots, grid, side="right") - 1, 0, len(knots) - 2)
    squared = (samples[:, 0] - reference.derivative(grid, 0)) ** 2
    result["position_error_share_by_segment"] = [
        float(squared[segment_of == i].sum() / squared.sum()) if squared.sum() else 0.0
        for i in range(len(knots) - 1)]
    result["via_points"] = via
    result["knot_jumps"] = {q: jumps[:, r].tolist() for r, q in enumerate(metrics.QUANTITIES)}
    result["integrated_squared_jerk_deg2_per_s5"] = metrics.integrated_squared_jerk(coeffs, knots)
    result["peak_jerk_deg_per_s3"] = metrics.peak_jerk(coeffs, knots)
    result["continuity"] = [
        {"knot": k.knot, "class": k.continuity_class,
         "both": [order_name(r) for r in k.both],
         "left_only": [order_name(r) for r in k.left_only],
         "right_only": [order_name(r) for r in k.right_only]}
        for k in knot_continuity(table)
    ]
    result["dynamics"] = _dynamics(kernel, coeffs, knots, reference)
    result["_curves"] = _curves(coeffs, knots, reference)
    return result


def _dynamics(kernel, coeffs, knots, reference: FourierReference) -> dict:
    """Torque the trajectory demands (motion mode) and PD tracking, with defaults."""
    from .dynamics import Controller, simulate

    demanded = simulate(kernel, coeffs, knots, controller=Controller(mode="motion"))
    tracked = simulate(kernel, coeffs, knots, controller=Controller(mode="pd"))
    error = np.degrees(tracked.grid_angle) - reference.derivative(tracked.grid_t, 0)
    return {"motion": demanded.summary(),
            "pd": {**tracked.summary(), "position_rmse_vs_reference_deg": metrics.rmse(error)}}


def _curves(coeffs: np.ndarray, knots: np.ndarray, reference: FourierReference) -> dict:
    """Dense samples of each segment over its own closed interval, for the figures.

    Segment ends are sampled from their own side, so a jump at a knot shows
    as a vertical step rather than being averaged away.
    """
    segments = []
    for i, (a, b) in enumerate(pairwise(knots)):
        tau = np.linspace(0.0, b - a, PLOT_SAMPLES)
        poly = np.polynomial.Polynomial(coeffs[i])
        segments.append((a + tau, np.stack([poly.deriv(r)(tau) for r in range(4)], axis=1)))
    dense = np.linspace(knots[0], knots[-1], 20 * PLOT_SAMPLES)
    return {"segments": segments, "reference_t": dense, "reference": reference.pvaj(dense)}


def public(result: dict) -> dict:
    """The report without its private plotting arrays (keys starting with ``_``)."""
    if isinstance(result, dict):
        return {k: public(v) for k, v in result.items() if not k.startswith("_")}
    if isinstance(result, list):
        return [public(v) for v in result]
    return result


def _fmt(value: float) -> str:
    if value == 0 or not math.isfinite(value):
        return f"{value:g}"
    magnitude = abs(value)
    if magnitude >= 1000:
        return f"{value:,.0f}"
    if magnitude >= 1:
        return f"{value:.3f}"
    return f"{value:.2e}" if magnitude < 1e-3 else f"{value:.4f}"


def render_markdown(report: dict, figures: Sequence[str] = ()) -> str:
    """The human-readable report."""
    ref = report["reference"]
    tables = report["tables"]
    lines = [
        "# PSPB reproduction report",
        "",
        f"Generated by {report['generator']}. Reference: **{ref['name']}** ({ref['source']}), "
        f"stride {ref['stride_duration_s']:.3f} s. Timing: **{ref['timing']}** — cycle "
        f"{ref['cycle_duration_s']:.3f} s, toe-off at {ref['toe_off_fraction']:.3f} of the cycle, "
        f"knots {', '.join(f'{k:.3f}' for k in ref['knots_s'])} s; metrics on {ref['samples']} "
        "samples over the cycle.",
        "",
        f"Reference model: {ref['model']}, {ref['harmonics']} harmonics; fit residual against "
        f"the recorded samples {ref['fit_residual_rms_deg']:.4f}° RMS, "
        f"{ref['fit_residual_max_deg']:.4f}° max; the stride ends "
        f"{ref['end_minus_start_deg']:+.3f}° from where it starts, absorbed by the drift term. "
        "Knot states (P, V, A, J) and interior values (Pm) are read off the model.",
        "",
        "ADE is the paper's definition, sqrt(Σe²)/N = RMSE/√N (every RMSE/ADE pair in its Tables "
        "VIII–X has the ratio √101 ≈ 10.05); MAE is the conventional mean absolute error.",
        "",
        "## Accuracy against the reference (the paper's Tables VIII–X)",
        "",
        "| table | quantity | RMSE (ours) | RMSE (paper) | ADE (ours) | ADE (paper) | MAE | max |",
        "| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: |",
    ]
    for name, result in tables.items():
        for q in metrics.QUANTITIES:
            paper = PAPER_RESULTS.get(name, {}).get(q)
            m = result[q]
            lines.append(
                f"| {name} | {q} ({metrics.UNITS[q]}) | {_fmt(m['rmse'])} | "
                f"{_fmt(paper[0]) if paper else '—'} | {_fmt(m['ade'])} | "
                f"{_fmt(paper[1]) if paper else '—'} | {_fmt(m['mae'])} | {_fmt(m['max'])} |")
    lines += ["", "## Accuracy at the via points (±0.01 s windows; the paper's Figs 7–9)", "",
              f"RMSE over {metrics.WINDOW_SAMPLES} samples spanning each window.", ""]
    first = next(iter(tables.values()))
    header = " | ".join(f"{v['time_s']:.3f} s ({v['kind']})" for v in first["via_points"])
    for q in ("position", "velocity", "acceleration"):
        lines += [f"**{q} ({metrics.UNITS[q]})**", "", f"| table | {header} |",
                  "| --- |" + " ---: |" * len(first["via_points"])]
        for name, result in tables.items():
            lines.append(f"| {name} | " + " | ".join(_fmt(v[q]) for v in result["via_points"])
                         + " |")
        lines.append("")
    lines += ["## Continuity at the knots", "",
              "Jump = right limit − left limit at each interior knot, from the coefficients. "
              "Structural class: the orders both neighbouring segments pin (see `show NAME`).", "",
              f"| table | quantity | {header} |",
              "| --- | --- |" + " ---: |" * len(first["via_points"])]
    for name, result in tables.items():
        for q in ("velocity", "acceleration", "jerk"):
            lines.append(f"| {name} | {q} | " + " | ".join(_fmt(j) for j in result["knot_jumps"][q])
                         + " |")
    lines += ["", "| table | ∫J² dt (deg²/s⁵) | peak |J| (deg/s³) | class at via points | "
              "class at the phase boundary |", "| --- | ---: | ---: | --- | --- |"]
    for name, result in tables.items():
        classes = result["continuity"]
        via_classes = ", ".join(f"C{c['class']}" for c in classes[:-1])
        lines.append(f"| {name} | {_fmt(result['integrated_squared_jerk_deg2_per_s5'])} | "
                     f"{_fmt(result['peak_jerk_deg_per_s3'])} | {via_classes} | "
                     f"C{classes[-1]['class']} |")
    lines += ["", "## Dynamics (docs/dynamics.md)", "",
              "Hip model of the paper's Table VII (trunk fixed, thigh a physical pendulum), "
              "RK4 at dt ≤ 1e-4 s. *Motion mode*: the torque the trajectory demands (inverse "
              "dynamics). *PD*: default gains (critically damped at 20 rad/s), no feedforward.",
              "", "| table | peak torque (N·m) | RMS torque (N·m) | peak torque rate (N·m/s) | "
              "positive work (J) | PD tracking RMSE (°) | PD motion vs reference, RMSE (°) |",
              "| --- | ---: | ---: | ---: | ---: | ---: | ---: |"]
    for name, result in tables.items():
        motion, pd = result["dynamics"]["motion"], result["dynamics"]["pd"]
        lines.append(f"| {name} | {motion['peak_torque_Nm']:.1f} | {motion['rms_torque_Nm']:.1f} "
                     f"| {motion['peak_torque_rate_Nm_per_s']:,.0f} | "
                     f"{motion['positive_work_J']:.2f} | {pd['tracking_rmse_deg']:.3f} | "
                     f"{pd['position_rmse_vs_reference_deg']:.3f} |")
    lines += ["", "## Findings", "", *findings(report), "",
              "## What differs from the paper, and why", "", *differences(report)]
    if figures:
        lines += ["", "## Figures", ""]
        lines += [f"![{Path(f).stem}]({Path(f).name})" for f in figures]
    return "\n".join(lines) + "\n"


def findings(report: dict) -> list[str]:
    """Short data-driven paragraphs; every number comes from ``report``."""
    tables = report["tables"]
    knots = report["reference"]["knots_s"]
    out = []
    by_position = sorted(tables, key=lambda n: tables[n]["position"]["rmse"])
    best, worst = by_position[0], by_position[-1]
    per_phase = len(next(iter(tables.values()))["continuity"])
    middle = [i for i in range(len(knots) - 1) if i % per_phase == 1]
    shares = {n: sum(tables[n]["position_error_share_by_segment"][i] for i in middle)
              for n in tables}
    spans = ", ".join(f"{knots[i]:.2f}–{knots[i + 1]:.2f} s" for i in middle)
    out.append(
        f"- **Position.** Best {best} ({_fmt(tables[best]['position']['rmse'])}° RMSE), "
        f"worst {worst} ({_fmt(tables[worst]['position']['rmse'])}°). Every table interpolates "
        "the reference at the knots; the error lives between them, mostly in the long middle "
        f"segments ({spans}), which carry "
        f"{min(shares.values()):.1%}–{max(shares.values()):.1%} of the squared position error. "
        "There the reference bends more than a degree-3 to 5 polynomial pinned only at its "
        "ends can follow.")
    for name, result in tables.items():
        via = result["continuity"][:-1]
        free = sorted({r for c in via for r in range(4)
                       if order_name(r) not in c["both"]})
        if not free:
            continue
        quantity = metrics.QUANTITIES[free[0]]
        mismatch = sorted({o for c in via for o in c["left_only"] + c["right_only"]})
        cause = (f"one side pins {', '.join(mismatch)} and the other leaves it free"
                 if order_name(free[0]) in mismatch
                 else f"neither side pins {order_name(free[0])}")
        boundary = len(result["continuity"]) - 1  # index of the phase boundary among knots
        largest = max(abs(j) for i, j in enumerate(result["knot_jumps"][quantity])
                      if i % len(result["continuity"]) != boundary)
        classes = ", ".join(f"C{c['class']}" for c in via)
        out.append(
            f"- **{name}: {quantity} jumps at the via points** (largest "
            f"{_fmt(largest)} {metrics.UNITS[quantity]}): {cause} there, so the two segments "
            f"disagree on {quantity} although both read their states from one smooth "
            f"reference. Structural class at the via points: {classes}.")
    by_jerk = sorted(tables, key=lambda n: tables[n]["integrated_squared_jerk_deg2_per_s5"])
    out.append(
        f"- **Smoothness.** Integrated squared jerk is lowest for {by_jerk[0]} "
        f"({_fmt(tables[by_jerk[0]]['integrated_squared_jerk_deg2_per_s5'])}) and highest for "
        f"{by_jerk[-1]} ({_fmt(tables[by_jerk[-1]]['integrated_squared_jerk_deg2_per_s5'])} "
        "deg²/s⁵). Jerk errors are in the thousands of deg/s³ for every table, as in the "
        "paper's Tables VIII–X.")
    by_rate = sorted(tables, key=lambda n: tables[n]["dynamics"]["motion"][
        "peak_torque_rate_Nm_per_s"])
    out.append(
        f"- **Torque.** The torque a trajectory demands jumps wherever its acceleration jumps, "
        f"so the peak torque rate is lowest for {by_rate[0]} "
        f"({tables[by_rate[0]]['dynamics']['motion']['peak_torque_rate_Nm_per_s']:,.0f} N·m/s) "
        f"and highest for {by_rate[-1]} "
        f"({tables[by_rate[-1]]['dynamics']['motion']['peak_torque_rate_Nm_per_s']:,.0f} "
        "N·m/s; rates are taken between the jumps, whose size the knot-jump table gives).")
    out += _continuity_finding(tables)
    pairs = [(a, b) for a, b in (("434-1", "434-2"), ("656-1", "656-2"))
             if a in tables and b in tables]
    if pairs:
        text = "; ".join(
            f"{a} {_fmt(tables[a]['velocity']['rmse'])} vs {b} "
            f"{_fmt(tables[b]['velocity']['rmse'])} deg/s" for a, b in pairs)
        out.append(
            "- **Variants that share their middle segment score alike.** The -1 and -2 variants "
            "of 4-3-4 and of 6-5-6 differ only in their outer segments, and the middle segments "
            f"dominate the errors, so their velocity RMSEs nearly coincide ({text}). This is a "
            "likely reason for the paper's identical velocity RMSEs for these pairs "
            "(0.2141 and 0.0022).")
    return out


#: Each coupled preset beside the paper's table of the same degrees that gives
#: the most at the via points.
COUPLED_COUNTERPARTS = {"434-c": "434-1", "545-c": "545-2", "656-c": "656-1"}


def _continuity_finding(tables: dict) -> list[str]:
    pairs = [(c, p) for c, p in COUPLED_COUNTERPARTS.items() if c in tables and p in tables]
    if not pairs:
        return []

    def row(name: str) -> str:
        r = tables[name]
        jumps = max(abs(j) for j in r["knot_jumps"]["acceleration"])
        return (f"{name}: position RMSE {_fmt(r['position']['rmse'])}°, largest acceleration "
                f"jump {_fmt(jumps)} deg/s², ∫J² {_fmt(r['integrated_squared_jerk_deg2_per_s5'])}"
                f", peak torque rate "
                f"{r['dynamics']['motion']['peak_torque_rate_Nm_per_s']:,.0f} N·m/s")

    lines = "; ".join(f"{row(c)} — against {row(p)}" for c, p in pairs)

    def which(better) -> str:
        names = [c for c, p in pairs if better(tables[c], tables[p])]
        return ", ".join(names) if names else "none"

    smoother = which(lambda c, p: c["integrated_squared_jerk_deg2_per_s5"]
                     < p["integrated_squared_jerk_deg2_per_s5"])
    gentler = which(lambda c, p: c["dynamics"]["motion"]["peak_torque_rate_Nm_per_s"]
                    < p["dynamics"]["motion"]["peak_torque_rate_Nm_per_s"])
    closer = which(lambda c, p: c["position"]["rmse"] < p["position"]["rmse"])
    return [
        "- **What continuity buys.** The coupled tables do not take V and A (and J, S) at the "
        "via points from the reference: they solve for them so that they are continuous. "
        f"Measured here: {lines}. Continuity removes the acceleration jumps, and with them the "
        f"steps in the demanded torque. Lower ∫J² than the counterpart: {smoother}; lower peak "
        f"torque rate: {gentler}; closer to the reference in position: {closer}. The solved "
        "via-point derivatives differ from the recorded ones, so a coupled trajectory trades "
        "fidelity to the recording for continuity."]


def differences(report: dict) -> list[str]:
    """What cannot match the paper, with the reason for each."""
    tables = report["tables"]
    ref = report["reference"]
    out = [
        "- **Reference data.** The paper's subject and recorded profile are not public; this "
        f"report uses {ref['name']} ({ref['source']}). Absolute numbers cannot match, and "
        "nothing here is tuned to make them match. Hip profiles of different labs differ by up "
        "to ~18° in level (angle definitions) but errors against a reference depend on its "
        "shape, not its level.",
        f"- **Timing.** `--timing {ref['timing']}`: cycle {ref['cycle_duration_s']:.3f} s, split "
        f"at {ref['toe_off_fraction']:.3f} of the cycle; the stride's own toe-off is "
        f"{ref['data_toe_off_fraction']} of its {ref['stride_duration_s']:.3f} s. The paper "
        "states a 1.0 s cycle with stance 0–0.6 s.",
        "- **Smaller errors in the paper.** The paper's velocity RMSEs (0.0022–3.1 deg/s) are "
        "far below ours. It does not say how its reference was obtained, filtered or sampled, "
        "so we cannot tell where the difference comes from; a reference smoother than a "
        "recorded stride between the via points would give smaller errors.",
    ]
    if "545-1" in tables:
        result = tables["545-1"]
        out.append(
            f"- **545-1 position: paper 10.9089°, ours {_fmt(result['position']['rmse'])}° "
            f"(max {_fmt(result['position']['max'])}°).** With every knot state taken from one "
            "smooth reference, 545-1 errs like the others. A 10.9° RMSE means the paper's "
            "trajectory left the hip profile by tens of degrees, which consistent inputs do not "
            "produce; its Table XI shows a discontinuous *position* at 0.12 s, which no table "
            "here can produce either (P is pinned on both sides of every knot). We suspect the "
            "paper's 545-1 inputs were inconsistent (different states on the two sides of a "
            "knot), but its text does not give enough detail to reproduce that.")
    return out


def write_report(report: dict, out: Path) -> list[Path]:
    """Write ``report.md``, ``metrics.json`` and the PNG figures into ``out``."""
    from .figures import draw_figures

    out.mkdir(parents=True, exist_ok=True)
    figures = draw_figures(report, out)
    written = [*figures]
    for name, text in (("metrics.json", json.dumps(public(report), indent=2) + "\n"),
                       ("report.md", render_markdown(report, [f.name for f in figures]))):
        write_atomically(out / name, text.encode("utf-8"))
        written.append(out / name)
    return written


def simulation_record(sim, plan: dict, table: str) -> dict:
    """The content of ``simulation.json``."""
    degrees = 180.0 / math.pi
    reference = plan["reference"]
    simulated = np.stack([sim.grid_angle, sim.grid_velocity, sim.grid_acceleration], 1) * degrees
    expected = reference.pvaj(sim.grid_t)[:, :3]
    scores = metrics.error_summary(np.c_[simulated, np.zeros(len(simulated))],
                                   np.c_[expected, np.zeros(len(expected))])
    return {
        "parameters": {**sim.parameters, "table": table, "reference": plan["reference_info"],
                       "knots_s": plan["knots"].tolist()},
        "grid": {"t": sim.grid_t.tolist(),
                 "desired_angle": (sim.grid_desired[:, 0] * degrees).tolist(),
                 "actual_angle": (sim.grid_angle * degrees).tolist(),
                 "torque": sim.grid_torque.tolist()},
        "summary": sim.summary(),
        "against_reference": {q: scores[q] for q in metrics.QUANTITIES[:3]},
        "units": {"angle": "deg", "t": "s", "torque": "N·m"},
    }
