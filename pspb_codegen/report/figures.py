"""PNG figures of the report (matplotlib, off-screen).

* ``position.png`` ... ``jerk.png``: each table's trajectory against the
  reference, via points marked (the paper's Tables XI-XIII);
* ``via_point_rmse.png``: RMSE in the ±0.01 s windows around each via point
  for P, V, A (the paper's Figs 7-9).
"""

from __future__ import annotations

import math
from functools import partial
from itertools import pairwise
from pathlib import Path

import numpy as np

from ..common import figure_png, run_forked, save_figure, write_atomically
from ..design import Plan
from ..dynamics import Simulation
from ..gait import QUANTITIES, UNITS, WINDOW
from .analysis import Analysis

SYMBOLS = {"position": "P", "velocity": "V", "acceleration": "A", "jerk": "J"}
#: Samples per segment for the smooth curves of the figures.
PLOT_SAMPLES = 60


def pyplot():
    """Matplotlib's pyplot, off-screen, with the figures' common style."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plt.rcParams.update({"font.size": 9, "axes.titlesize": 9, "legend.fontsize": 8,
                         "figure.dpi": 150, "axes.grid": True, "grid.alpha": 0.3})
    return plt


def draw_figures(analysis: Analysis, out: Path, jobs: int = 1) -> list[Path]:
    """Draw every figure of the report into ``out``; return the paths written.

    The figures are rendered in memory first (with ``jobs`` > 1, in forked
    processes: :func:`~pspb_codegen.common.forking.run_forked`), then written, each
    atomically: a failure while drawing writes none of them.
    """
    plt = pyplot()
    tasks = [*(partial(_profile_figure, plt, analysis, r) for r in range(len(QUANTITIES))),
             partial(_via_point_figure, plt, analysis)]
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


def _profile_figure(plt, analysis: Analysis, r: int) -> tuple[str, bytes]:
    quantity = QUANTITIES[r]
    tables = analysis.tables
    ref = analysis.reference
    columns = 2
    rows = math.ceil(len(tables) / columns)
    fig, axes = plt.subplots(rows, columns, figsize=(10, 2.4 * rows + 0.6), sharex=True,
                             squeeze=False)
    knots = ref.knots
    reference_t = np.linspace(knots[0], knots[-1], 20 * PLOT_SAMPLES)
    for ax, (name, result) in zip(axes.flat, tables.items(), strict=False):
        reference = result.plan.reference.model.pvaj(reference_t)
        ax.plot(reference_t, reference[:, r], color="black", lw=1.2,
                ls="--", label="reference")
        for i, (t, values) in enumerate(segment_curves(result.plan)):
            ax.plot(t, values[:, r], color="tab:red", lw=1.4,
                    label="PSPB trajectory (each segment to its own ends)" if i == 0 else None)
        for k in knots[1:-1]:
            ax.axvline(k, color="tab:blue", lw=0.8, ls=":", alpha=0.8)
        ax.plot(knots[1:-1], np.interp(knots[1:-1], reference_t, reference[:, r]),
                "o", color="tab:blue", ms=3.5, label="via points / toe-off")
        ax.set_title(f"{name}: RMSE {result.errors[quantity]['rmse']:.4g} {UNITS[quantity]}")
        ax.set_ylabel(f"{SYMBOLS[quantity]} ({UNITS[quantity]})")
    handles, labels = axes.flat[0].get_legend_handles_labels()
    height = fig.get_size_inches()[1]  # title and legend a fixed distance from the top
    fig.legend(handles, labels, loc="upper center", ncol=3, frameon=False,
               bbox_to_anchor=(0.5, 1 - 0.42 / height))
    for ax in axes.flat[len(tables):]:
        ax.set_visible(False)
    for index, ax in enumerate(axes.flat[:len(tables)]):
        if index + columns >= len(tables):  # lowest visible panel of its column
            ax.tick_params(labelbottom=True)
            ax.set_xlabel("time in the gait cycle (s)")
    fig.suptitle(f"Hip {quantity}: PSPB trajectories against the {ref.stride.name} reference "
                 f"({ref.timing} timing)", y=1 - 0.12 / height, va="top")
    _fixed_layout(fig, rows, columns)
    png = figure_png(fig)
    plt.close(fig)
    return f"{quantity}.png", png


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


def _via_point_figure(plt, analysis: Analysis) -> tuple[str, bytes]:
    tables = analysis.tables
    names = list(tables)
    first = tables[names[0]].via_points
    labels = [f"{v.time:.2f} s\n{v.kind}" for v in first]
    quantities = ("position", "velocity", "acceleration")
    fig, axes = plt.subplots(len(quantities), 1, figsize=(10, 8.4), sharex=True)
    x = np.arange(len(first))
    width = 0.8 / len(names)
    for ax, quantity in zip(axes, quantities, strict=True):
        for n, name in enumerate(names):
            values = [max(v.rmse[quantity], 1e-12) for v in tables[name].via_points]
            ax.bar(x + (n - (len(names) - 1) / 2) * width, values, width, label=name)
        ax.set_yscale("log")
        ax.set_ylabel(f"RMSE of {SYMBOLS[quantity]}\n({UNITS[quantity]})")
        ax.set_title(f"{quantity}: RMSE within ±{WINDOW:g} s of each via point")
    axes[0].legend(ncol=len(names), loc="lower center", bbox_to_anchor=(0.5, 1.12),
                   frameon=False)
    axes[-1].set_xticks(x, labels)
    fig.suptitle("Accuracy at the via points (log scale; values below 1e-12 drawn at 1e-12)",
                 y=0.995)
    fig.tight_layout()
    png = figure_png(fig)
    plt.close(fig)
    return "via_point_rmse.png", png


def draw_simulation(sim: Simulation, table: str, path: Path) -> Path:
    """Desired vs actual angle, joint torque and tracking error of one simulation."""
    plt = pyplot()
    degrees = 180.0 / math.pi
    mode = sim.parameters["controller"]["mode"]
    fig, axes = plt.subplots(3, 1, figsize=(10, 7.5), sharex=True)
    axes[0].plot(sim.t, sim.desired[:, 0] * degrees, color="black", ls="--", lw=1.2,
                 label="desired (PSPB trajectory)")
    axes[0].plot(sim.t, sim.angle * degrees, color="tab:red", lw=1.2, label="simulated")
    axes[0].set_ylabel("hip angle (deg)")
    axes[0].legend(frameon=False)
    axes[1].plot(sim.t, sim.torque, color="tab:blue", lw=1.2)
    axes[1].set_ylabel("joint torque (N·m)")
    axes[2].plot(sim.t, sim.tracking_error * degrees, color="tab:purple", lw=1.2)
    axes[2].set_ylabel("tracking error (deg)")
    axes[2].set_xlabel("time in the gait cycle (s)")
    summary = sim.summary()
    fig.suptitle(f"{table}, {mode}: tracking RMSE {summary['tracking_rmse_deg']:.3g}°, "
                 f"peak torque {summary['peak_torque_Nm']:.1f} N·m, "
                 f"positive work {summary['positive_work_J']:.2f} J")
    fig.tight_layout()
    save_figure(fig, path)
    plt.close(fig)
    return path
