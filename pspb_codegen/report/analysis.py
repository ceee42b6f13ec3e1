"""The report's numbers: every table planned on a hip stride and scored.

:func:`analyse` plans each table (:mod:`pspb_codegen.design.planning`) and returns an
:class:`Analysis`, typed, in degrees and seconds.  Nothing here formats text:
:mod:`pspb_codegen.report.prose` writes the prose, :mod:`pspb_codegen.report.figures`
draws, :mod:`pspb_codegen.report.records` makes ``metrics.json``.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from functools import partial

import numpy as np

from ..common import SettingError, __version__, run_costliest_first
from ..design import (
    FitResult,
    Plan,
    PlanSettings,
    Reference,
    TableChoice,
    fit_plan,
    load_reference,
    resolve_tables,
)
from ..dynamics import Controller, simulate
from ..gait import (
    PAPER_RESULTS,
    QUANTITIES,
    error_summary,
    integrated_squared_jerk,
    knot_jumps,
    paper_checks_record,
    rmse,
    window_times,
)
from ..kernels import NUMPY_EVALUATOR, piecewise_peaks
from ..spec import KnotContinuity, knot_continuity
from ..spec import tables as builtin_names


@dataclass(frozen=True)
class ReportSettings(PlanSettings):
    """What the report compares: the plan settings, and which tables.

    ``tables`` empty means every built-in table and every table of
    ``files``; ``files`` and ``kernels`` are ``--file`` and ``--kernels``
    (:func:`~.planning.resolve_tables`).
    ``fit`` also fits each table (:func:`~.fit.fit_plan` with its defaults) for
    ``report --fit``.

    Raises
    ------
    SettingError
        As :class:`~.planning.PlanSettings`, and for an unknown table name
        (without ``files``; with them, :func:`~.planning.resolve_tables`
        checks the names).
    """

    tables: tuple[str, ...] = ()
    files: tuple[str, ...] = ()
    kernels: str | None = None
    fit: bool = False

    def __post_init__(self) -> None:
        super().__post_init__()
        known = builtin_names()
        unknown = [name for name in self.tables if name not in known]
        if unknown and not self.files:
            raise SettingError(f"unknown table(s) {', '.join(unknown)}; "
                               f"known: {', '.join(known)}")


@dataclass(frozen=True)
class ViaPoint:
    """Accuracy in the ±``metrics.WINDOW`` s window around one interior knot.

    ``kind`` is ``"via point"`` or ``"toe-off"``; ``rmse`` maps each of
    ``metrics.QUANTITIES`` to its RMSE over the window.
    """

    knot: int
    time: float
    kind: str
    rmse: Mapping[str, float]


@dataclass(frozen=True, eq=False)
class TableAnalysis:
    """The scores of one planned table.

    Attributes
    ----------
    plan : Plan
        What was scored.
    errors : mapping
        ``errors[quantity]`` is ``{"rmse", "ade", "mae", "max"}`` on the grid
        (:func:`metrics.error_summary`).
    position_error_share : tuple of float
        Each segment's share of the squared position error on the grid.
    via_points : tuple of ViaPoint
        One per interior knot.
    knot_jumps : ndarray
        ``(interior knots, 4)``: right minus left limit of P, V, A, J.
    integrated_squared_jerk : float
        ∫J² dt over the cycle, deg²/s⁵.
    peaks : ndarray
        ``(4, 2)``: exact min and max of P, V, A, J over the cycle (the
        kernel's ``peaks``: real roots of the next derivative, both one-sided
        limits at every knot), deg, deg/s, deg/s², deg/s³.
    continuity : tuple of KnotContinuity
        The table's structural continuity at the knots of one phase.
    motion, pd : mapping
        :meth:`Simulation.summary` of the hip model in motion mode (the
        torque the trajectory demands) and under default PD control.
    pd_position_rmse : float
        RMSE of the PD-tracked angle against the reference, deg.
    """

    plan: Plan
    errors: Mapping[str, Mapping[str, float]]
    position_error_share: tuple[float, ...]
    via_points: tuple[ViaPoint, ...]
    knot_jumps: np.ndarray
    integrated_squared_jerk: float
    peaks: np.ndarray
    continuity: tuple[KnotContinuity, ...]
    motion: Mapping[str, float]
    pd: Mapping[str, float]
    pd_position_rmse: float

    @property
    def peak_jerk(self) -> float:
        """max |J| over the cycle, deg/s³, exact."""
        return float(np.abs(self.peaks[3]).max())

    def jumps(self, quantity: str) -> np.ndarray:
        """The jumps of one of ``metrics.QUANTITIES`` at the interior knots."""
        return self.knot_jumps[:, QUANTITIES.index(quantity)]


@dataclass(frozen=True, eq=False)
class Analysis:
    """The whole report: the reference and each table's scores, in settings order.

    ``paper_checks`` is :func:`~pspb_codegen.gait.strides.paper_checks_record` of the scored
    tables: what the paper's published numbers can be (issue 16).  ``fits``
    (``report --fit``) holds each table's :class:`~.fit.FitResult`, else is empty.
    """

    generator: str
    reference: Reference
    samples: int
    tables: Mapping[str, TableAnalysis]
    paper_checks: Mapping[str, Mapping]
    fits: Mapping[str, FitResult] = field(default_factory=dict)


def analyse(settings: ReportSettings, progress: Callable[[str], None] | None = None, *,
            choices: Sequence[TableChoice] | None = None,
            reference: Reference | None = None, jobs: int = 1) -> Analysis:
    """Plan and score every table of the settings (default: all built-in ones).

    ``choices`` and ``reference`` are :func:`~.planning.resolve_tables` and
    :func:`~.planning.load_reference` of the settings, when the caller has
    already made them (the CLI does, to check everything before any work).
    ``progress(message)`` is called as each table is scored.  ``jobs`` > 1
    scores the tables in that many forked processes
    (:func:`~pspb_codegen.common.forking.run_forked`): the first report after a
    build compiles each table's kernels there, in parallel, and this process
    takes their plans as they computed them.  The scores do not depend on
    ``jobs`` (tested).
    """
    if choices is None:
        choices = resolve_tables(settings.tables, settings.files, settings.kernels)
    reference = reference or load_reference(settings)
    grid = reference.grid()
    tasks = [partial(_portable_scores, choice, reference, grid) for choice in choices]
    costs = [choice.table.compile_cost for choice in choices]
    scored = {}
    for index, result, _ in run_costliest_first(tasks, costs, jobs):
        scored[index] = result
        if progress:
            progress(f"scored {choices[index].name} ({len(scored)}/{len(choices)})")
    # The workers' plans, with their kernels again (a module does not pickle).
    tables = {choice.name: replace(scored[i], plan=replace(scored[i].plan, kernel=choice.kernel))
              for i, choice in enumerate(choices)}
    checks = paper_checks_record(
        reference.knots, reference.model.pvaj(grid),
        {name: t.plan.evaluate(grid) for name, t in tables.items()},
        {name: {q: t.errors[q]["rmse"] for q in ("position", "velocity")}
         for name, t in tables.items()}, PAPER_RESULTS)
    fits = {}
    for name, result in tables.items() if settings.fit else ():
        if progress:
            progress(f"fitting {name}")
        fits[name] = fit_plan(result.plan)
    return Analysis(f"pspb_codegen {__version__}", reference, len(grid), tables, checks, fits)


def _portable_scores(choice: TableChoice, reference: Reference,
                     grid: np.ndarray) -> TableAnalysis:
    """:func:`analyse_table` of one table, its plan without the kernel (a module, which
    cannot be pickled back from a worker process); :func:`analyse` puts the kernel back.
    So the parent computes no plan again: a warm report loaded every table's kernels
    twice, and forking cost it 0.4 s instead of saving time."""
    scores = analyse_table(choice.plan(reference), grid)
    return replace(scores, plan=replace(scores.plan, kernel=None))


def analyse_table(plan: Plan, grid: np.ndarray) -> TableAnalysis:
    """Score one plan on ``grid`` against its reference."""
    knots, coeffs, model = plan.knots, plan.coefficients, plan.reference.model
    samples = plan.evaluate(grid)
    via = []
    for k in range(1, len(knots) - 1):
        window = window_times(knots[k])
        errors = error_summary(plan.evaluate(window), model.pvaj(window))
        via.append(ViaPoint(k, float(knots[k]),
                            "toe-off" if k == len(plan.table.segments) else "via point",
                            {q: errors[q]["rmse"] for q in QUANTITIES}))
    segment_of = np.clip(np.searchsorted(knots, grid, side="right") - 1, 0, len(knots) - 2)
    squared = (samples[:, 0] - model.derivative(grid, 0)) ** 2
    share = tuple(float(squared[segment_of == i].sum() / squared.sum()) if squared.sum() else 0.0
                  for i in range(len(knots) - 1))
    demanded = simulate(NUMPY_EVALUATOR, coeffs, knots, controller=Controller(mode="motion"))
    tracked = simulate(NUMPY_EVALUATOR, coeffs, knots, controller=Controller(mode="pd"))
    pd_error = np.degrees(tracked.grid_angle) - model.derivative(tracked.grid_t, 0)
    return TableAnalysis(
        plan=plan,
        errors=error_summary(samples, model.pvaj(grid)),
        position_error_share=share,
        via_points=tuple(via),
        knot_jumps=knot_jumps(coeffs, knots),
        integrated_squared_jerk=integrated_squared_jerk(coeffs, knots),
        peaks=piecewise_peaks(coeffs, knots),
        continuity=knot_continuity(plan.table),
        motion=demanded.summary(),
        pd=tracked.summary(),
        pd_position_rmse=rmse(pd_error),
    )
