"""PNG figures of the report (matplotlib, off-screen).

* ``position.png`` ... ``jerk.png``: each table's trajectory against the
  reference, via points marked (the paper's Tables XI-XIII);
* ``via_point_rmse.png``: RMSE in the ±0.01 s windows around each via point
  for P, V, A (the paper's Figs 7-9);
* ``fit_position.png`` (``report --fit``): each table's fitted trajectory
  beside its paper-knot one and the reference.

Every figure function takes ``time_axis``: ``"seconds"`` (the default) or
``"percent"`` of the gait cycle (0 at heel strike, 100 at the next).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from functools import partial
from itertools import pairwise
from pathlib import Path

import numpy as np

from ..common import SettingError, figure_png, run_forked, save_figure, write_atomically
from ..design import Plan
from ..dynamics import Simulation
from ..gait import QUANTITIES, UNITS, WINDOW
from .analysis import Analysis
from .records import fmt, plan_errors, start_label

SYMBOLS = {"position": "P", "velocity": "V", "acceleration": "A", "jerk": "J"}
#: Samples per segment for the smooth curves of the figures.
PLOT_SAMPLES = 60
#: The x axes a figure can have, and their labels.
TIME_AXES = {"seconds": "time in the gait cycle (s)", "percent": "gait cycle (%)"}
#: A panel title's height, given: no panel here has labels above it, so matplotlib's search
#: for a height clear of them (every tick label's extent, every panel, every draw) finds 1.0
#: anyway.  Given, it is not searched: a third of ``fit_position.png``'s drawing time, a
#: fifth to a third of the other figures', the PNGs byte for byte the same.
TITLE_Y = 1.0
#: Legend of a trajectory drawn segment by segment, in words a reader knows.
TRAJECTORY_LABEL = "PSPB trajectory (a gap at a knot: it jumps there)"


def pyplot():
    """Matplotlib's pyplot, off-screen, with the figures' common style."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plt.rcParams.update({"font.size": 9, "axes.titlesize": 9, "legend.fontsize": 8,
                         "figure.dpi": 150, "axes.grid": True, "grid.alpha": 0.3})
    return plt


def check_time_axis(time_axis: str) -> None:
    """Refuse a ``time_axis`` other than those of :data:`TIME_AXES`.

    Raises
    ------
    SettingError
        Naming the option as the command line spells it, ``--time-axis``.
    """
    if time_axis not in TIME_AXES:
        raise SettingError(f"--time-axis must be {' or '.join(TIME_AXES)}, got {time_axis!r}")


def time_scale(time_axis: str, start: float,
               cycle: float) -> Callable[[np.ndarray], np.ndarray]:
    """``x(t)``: times in s as the figure's x axis puts them (s, or % of the cycle)."""
    check_time_axis(time_axis)
    if time_axis == "seconds":
        return lambda t: t
    return lambda t: 100.0 * (np.asarray(t) - start) / cycle


def draw_figures(analysis: Analysis, out: Path, jobs: int = 1,
                 time_axis: str = "seconds") -> list[Path]:
    """Draw every figure of the report into ``out``; return the paths written.

    The figures are rendered in memory first (with ``jobs`` > 1, in forked
    processes: :func:`~pspb_codegen.common.forking.run_forked`), then written, each
    atomically: a failure while drawing writes none of them.  ``time_axis``:
    ``"seconds"`` or ``"percent"`` of the gait cycle; with fits
    (``report --fit``), ``fit_position.png`` too.

    Raises
    ------
    SettingError
        For an unknown ``time_axis``, before anything is drawn.
    """
    check_time_axis(time_axis)
    plt = pyplot()
    tasks = [*(partial(_profile_figure, plt, analysis, r, time_axis)
               for r in range(len(QUANTITIES))),
             partial(_via_point_figure, plt, analysis, time_axis)]
    if analysis.fits:
        tasks.append(partial(_fit_figure, plt, analysis, time_axis))
    rendered = {index: figure for index, figure, _ in run_forked(tasks, jobs)}
    written = []
    for index in range(len(tasks)):
        name, png = rendered[index]
        write_atomically(out / name, png)
        written.append(out / name)
    return written


def segment_curves(plan: Plan) -> list[tuple[np.ndarray, np.ndarray]]:
    """Dense ``(t, pvaj)`` samples of each segment over its own closed interval.

    Segment ends are sampled from their own side, so a jump at a knot shows
    as a vertical step rather than being averaged away.
    """
    segments = []
    for i, (a, b) in enumerate(pairwise(plan.knots)):
        tau = np.linspace(0.0, b - a, PLOT_SAMPLES)
        poly = np.polynomial.Polynomial(plan.coefficients[i])
        segments.append((a + tau, np.stack([poly.deriv(r)(tau) for r in range(4)], axis=1)))
    return segments


def _panels(plt, count: int):
    """A figure of ``count`` panels: two columns, one when there is a single panel (a
    single table would leave the right half empty)."""
    columns = 1 if count == 1 else 2
    rows = math.ceil(count / columns)
    fig, axes = plt.subplots(rows, columns, figsize=(10, 2.4 * rows + 0.6) if columns == 2
                             else (10, 3.4), sharex=True, squeeze=False)
    for ax in axes.flat[count:]:
        ax.set_visible(False)
    return fig, axes, rows, columns


def _finish_panels(fig, axes, count: int, rows: int, columns: int, xlabel: str,
                   title: str, legend_columns: int = 3) -> bytes:
    """x labels under the lowest panel of each column, the legend, the title; the PNG."""
    for index, ax in enumerate(axes.flat[:count]):
        if index + columns >= count:  # lowest visible panel of its column
            ax.tick_params(labelbottom=True)
            ax.set_xlabel(xlabel)
    handles, labels = axes.flat[0].get_legend_handles_labels()
    height = fig.get_size_inches()[1]  # title and legend a fixed distance from the top
    fig.legend(handles, labels, loc="upper center", ncol=legend_columns, frameon=False,
               bbox_to_anchor=(0.5, 1 - 0.42 / height))
    fig.suptitle(title, y=1 - 0.12 / height, va="top")
    _fixed_layout(fig, rows, columns)
    return figure_png(fig)


def _profile_figure(plt, analysis: Analysis, r: int, time_axis: str) -> tuple[str, bytes]:
    quantity = QUANTITIES[r]
    tables = analysis.tables
    ref = analysis.reference
    x = time_scale(time_axis, ref.knots[0], ref.cycle_duration)
    fig, axes, rows, columns = _panels(plt, len(tables))
    reference_t = np.linspace(ref.knots[0], ref.knots[-1], 20 * PLOT_SAMPLES)
    for ax, (name, result) in zip(axes.flat, tables.items(), strict=False):
        knots = result.plan.knots  # the table's: its segments per phase place them
        reference = result.plan.reference.model.pvaj(reference_t)
        ax.plot(x(reference_t), reference[:, r], color="black", lw=1.2,
                ls="--", label="reference")
        for i, (t, values) in enumerate(segment_curves(result.plan)):
            ax.plot(x(t), values[:, r], color="tab:red", lw=1.4,
                    label=TRAJECTORY_LABEL if i == 0 else None)
        for k in knots[1:-1]:
            ax.axvline(x(k), color="tab:blue", lw=0.8, ls=":", alpha=0.8)
        ax.plot(x(knots[1:-1]), np.interp(knots[1:-1], reference_t, reference[:, r]),
                "o", color="tab:blue", ms=3.5, label="reference at the via points and toe-off")
        ax.set_title(f"{name}: RMSE {fmt(result.errors[quantity]['rmse'])} {UNITS[quantity]}",
                     y=TITLE_Y)
        ax.set_ylabel(f"{SYMBOLS[quantity]} ({UNITS[quantity]})")
    png = _finish_panels(
        fig, axes, len(tables), rows, columns, TIME_AXES[time_axis],
        f"Hip {quantity}: PSPB trajectories against the {ref.stride.name} reference "
        f"({ref.timing} timing)")
    plt.close(fig)
    return f"{quantity}.png", png


def _fit_figure(plt, analysis: Analysis, time_axis: str) -> tuple[str, bytes]:
    """``fit_position.png``: per table, P of the reference, the paper-knot plan and the
    fitted one, each plan's knots marked at the plan's own P there."""
    ref = analysis.reference
    x = time_scale(time_axis, ref.knots[0], ref.cycle_duration)
    fits = analysis.fits
    fig, axes, rows, columns = _panels(plt, len(fits))
    t = np.linspace(ref.knots[0], ref.knots[-1], 20 * PLOT_SAMPLES)
    for ax, (name, result) in zip(axes.flat, fits.items(), strict=False):
        ax.plot(x(t), ref.model.derivative(t, 0), color="black", lw=1.2, ls="--",
                label="reference")
        start = start_label(result)
        for plan, colour, marker, label in ((result.initial, "tab:blue", "s", start),
                                            (result.fitted, "tab:red", "o", "fitted knots")):
            for i, (ts, values) in enumerate(segment_curves(plan)):
                ax.plot(x(ts), values[:, 0], color=colour, lw=1.3,
                        label=f"PSPB trajectory, {label}" if i == 0 else None)
            for k in plan.knots[1:-1]:
                ax.axvline(x(k), color=colour, lw=0.7, ls=":", alpha=0.9)
            ax.plot(x(plan.knots), plan.evaluate(plan.knots)[:, 0], marker, color=colour,
                    ms=4, mfc="none" if marker == "s" else colour,
                    label=f"{label} (dotted lines)")
        before, after = (plan_errors(p)["position"]["rmse"] for p in (result.initial,
                                                                       result.fitted))
        ax.set_title(f"{name}: position RMSE {fmt(before)} deg at the {start}, "
                     f"{fmt(after)} fitted", y=TITLE_Y)
        ax.set_ylabel("P (deg)")
    png = _finish_panels(
        fig, axes, len(fits), rows, columns, TIME_AXES[time_axis],
        f"Hip position fitted to the {ref.stride.name} stride ({ref.timing} timing): "
        f"each table at the {'paper' if ref.timing == 'paper' else 'data-timing'} knots and "
        "fitted", legend_columns=5)
    plt.close(fig)
    return "fit_position.png", png


#: Margins of a panel figure, inches: left (tick labels and y label), right, top (title and
#: legend), bottom (x tick labels and label), and between panels (a title above each).
_MARGINS = {"left": 0.85, "right": 0.15, "top": 0.95, "bottom": 0.55, "between_rows": 0.5,
            "between_columns": 0.8}


def _fixed_layout(fig, rows: int, columns: int) -> None:
    """Lay the panels out with fixed margins: what ``tight_layout`` finds for these figures,
    without the extra draw it costs (0.4 s of a figure's 0.95 s).  The y tick labels are
    kept narrow enough for the margin by scientific notation beyond 1e4."""
    for ax in fig.axes:
        ax.ticklabel_format(axis="y", style="sci", scilimits=(-3, 4), useMathText=True)
    width, height = fig.get_size_inches()
    m = _MARGINS
    panel_height = (height - m["top"] - m["bottom"] - (rows - 1) * m["between_rows"]) / rows
    panel_width = (width - m["left"] - m["right"] - (columns - 1) * m["between_columns"]) / columns
    fig.subplots_adjust(left=m["left"] / width, right=1 - m["right"] / width,
                        top=1 - m["top"] / height, bottom=m["bottom"] / height,
                        hspace=m["between_rows"] / panel_height,
                        wspace=m["between_columns"] / panel_width)


def _via_point_figure(plt, analysis: Analysis, time_axis: str) -> tuple[str, bytes]:
    tables = analysis.tables
    names = list(tables)
    ref = analysis.reference
    scale = time_scale(time_axis, ref.knots[0], ref.cycle_duration)
    # One slot per interior knot of any table (tables of other segments per phase have
    # other knots), each table's bar in the slots of its own knots.
    slots = sorted({(round(v.time, 9), v.kind) for t in tables.values() for v in t.via_points})
    when = "{:.2f} s" if time_axis == "seconds" else "{:.1f} % of the cycle"
    labels = [f"{when.format(scale(time))}\n{kind}" for time, kind in slots]
    quantities = ("position", "velocity", "acceleration")
    fig, axes = plt.subplots(len(quantities), 1, figsize=(10, 8.4), sharex=True)
    x = np.arange(len(slots))
    width = 0.8 / len(names)
    for ax, quantity in zip(axes, quantities, strict=True):
        for n, name in enumerate(names):
            via = tables[name].via_points
            where = [slots.index((round(v.time, 9), v.kind)) for v in via]
            values = [max(v.rmse[quantity], 1e-12) for v in via]
            ax.bar(x[where] + (n - (len(names) - 1) / 2) * width, values, width, label=name)
        ax.set_yscale("log")
        ax.set_ylabel(f"RMSE of {SYMBOLS[quantity]}\n({UNITS[quantity]})")
        ax.set_title(f"{quantity}: RMSE within ±{WINDOW:g} s of each via point", y=TITLE_Y)
    axes[0].legend(ncol=len(names), loc="lower center", bbox_to_anchor=(0.5, 1.12),
                   frameon=False)
    axes[-1].set_xticks(x, labels)
    fig.suptitle("Accuracy at the via points (log scale; values below 1e-12 drawn at 1e-12)",
                 y=0.995)
    fig.tight_layout()
    png = figure_png(fig)
    plt.close(fig)
    return "via_point_rmse.png", png


def draw_simulation(sim: Simulation, table: str, path: Path,
                    time_axis: str = "seconds") -> Path:
    """Desired vs actual angle, joint torque and tracking error of one simulation.

    ``time_axis``: ``"seconds"`` or ``"percent"`` of the simulated cycle.
    """
    x = time_scale(time_axis, sim.t[0], sim.t[-1] - sim.t[0])
    plt = pyplot()
    degrees = 180.0 / math.pi
    mode = sim.parameters["controller"]["mode"]
    fig, axes = plt.subplots(3, 1, figsize=(10, 7.5), sharex=True)
    axes[0].plot(x(sim.t), sim.desired[:, 0] * degrees, color="black", ls="--", lw=1.2,
                 label="desired (PSPB trajectory)")
    axes[0].plot(x(sim.t), sim.angle * degrees, color="tab:red", lw=1.2, label="simulated")
    axes[0].set_ylabel("hip angle (deg)")
    axes[0].legend(frameon=False)
    axes[1].plot(x(sim.t), sim.torque, color="tab:blue", lw=1.2)
    axes[1].set_ylabel("joint torque (N·m)")
    axes[2].plot(x(sim.t), sim.tracking_error * degrees, color="tab:purple", lw=1.2)
    axes[2].set_ylabel("tracking error (deg)")
    axes[2].set_xlabel(TIME_AXES[time_axis])
    summary = sim.summary()
    fig.suptitle(f"{table}, {mode}: tracking RMSE {summary['tracking_rmse_deg']:.3g}°, "
                 f"peak torque {summary['peak_torque_Nm']:.1f} N·m, "
                 f"positive work {summary['positive_work_J']:.2f} J")
    fig.tight_layout()
    save_figure(fig, path)
    plt.close(fig)
    return path
