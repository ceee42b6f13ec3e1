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

    ``kind`` is ``"toe-off"`` at the reference's toe-off, else ``"via
    point"``; ``rmse`` maps each of ``metrics.QUANTITIES`` to its RMSE over
    the window.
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
    knot_position_error : float
        Largest |P − reference| at the knots, over both one-sided limits at
        each, deg: zero to rounding for a table that pins P at both ends of
        every segment.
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
    knot_position_error: float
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

    def longest_segments(self) -> list[int]:
        """Index of the longest segment of each gait phase (stance, then swing)."""
        knots = self.plan.knots
        toe = next(v.knot for v in self.via_points if v.kind == "toe-off")
        return [max(phase, key=lambda i: knots[i + 1] - knots[i])
                for phase in (range(toe), range(toe, len(knots) - 1))]

    def knot_class(self, knot: int) -> KnotContinuity:
        """The structural continuity at interior knot ``knot`` of the cycle.

        The table tiles the cycle: knot ``k`` is knot ``(k - 1) % n + 1`` of its
        phase of ``n`` segments, wherever the gait's toe-off falls.
        """
        return self.continuity[(knot - 1) % len(self.continuity)]

    def lowest_jump(self) -> tuple[int, list[int], list[int]] | None:
        """The lowest order of P, V, A, J that some interior knot does not pin on both sides.

        Returns
        -------
        tuple or None
            ``(order, knots, one_sided)``: the order, the interior knots of the
            cycle where it is not pinned on both sides (so it jumps there, in
            general), and those of them where one side pins it; ``None`` when
            every interior knot pins all four on both sides.
        """
        at = {v.knot: self.knot_class(v.knot) for v in self.via_points}
        free = [r for r in range(len(QUANTITIES)) if any(r not in c.both for c in at.values())]
        if not free:
            return None
        knots = [k for k, c in at.items() if free[0] not in c.both]
        return free[0], knots, [k for k in knots
                                if free[0] in at[k].left_only + at[k].right_only]

    def free_position(self) -> dict[str, list[int]]:
        """The segments (numbered from 1, as in the TOML) that leave P free at their
        ``"start"`` and at their ``"end"``; both empty when P is pinned at every knot."""
        segments = self.plan.table.segments
        return {side: [i + 1 for i, s in enumerate(segments)
                       if not any(c.at == at and c.order == 0 for c in s.constraints)]
                for at, side in ((0, "start"), (1, "end"))}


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

    def knot_groups(self) -> list[list[str]]:
        """The tables' names grouped by their knots (the knots follow a table's segments
        per phase), in settings order: one group when every table has the same knots."""
        groups: dict[tuple[float, ...], list[str]] = {}
        for name, result in self.tables.items():
            groups.setdefault(tuple(result.plan.knots), []).append(name)
        return list(groups.values())


def analyse(settings: ReportSettings, progress: Callable[[str], None] | None = None, *,
            choices: Sequence[TableChoice] | None = None,
            reference: Reference | None = None, jobs: int = 1) -> Analysis:
    """Plan and score every table of the settings (default: all built-in ones).

    ``choices`` and ``reference`` are :func:`~.planning.resolve_tables` and
    :func:`~.planning.load_reference` of the settings, when the caller has
    already made them (the CLI does, to check everything before any work).
    ``progress(message)`` is called as each table is scored (with a fit, also as
    each starts fitting, in the worker that fits it).  ``jobs`` > 1
    scores the tables in that many forked processes
    (:func:`~pspb_codegen.common.forking.run_forked`): the first report after a
    build compiles each table's kernels there, in parallel, and this process
    takes their plans as they computed them.  With ``settings.fit`` each
    worker fits its tables too (:func:`~.fit.fit_plan` with its defaults)
    right after scoring them, so the fits, and the first compile of each
    table's fit kernels, run in parallel as well.  The scores and the fits do
    not depend on ``jobs`` (tested).
    """
    if choices is None:
        choices = resolve_tables(settings.tables, settings.files, settings.kernels)
    reference = reference or load_reference(settings)
    grid = reference.grid()
    fitting = (progress or _silent) if settings.fit else None
    tasks = [partial(_portable_scores, choice, reference, grid, fitting) for choice in choices]
    costs = [choice.table.compile_cost for choice in choices]
    scored, fitted = {}, {}
    done = "scored and fitted" if settings.fit else "scored"
    for index, (result, fit), _ in run_costliest_first(tasks, costs, jobs):
        scored[index], fitted[index] = result, fit
        if progress:
            progress(f"{done} {choices[index].name} ({len(scored)}/{len(choices)})")
    # The workers' plans, with their kernels again (a module does not pickle).
    tables = {choice.name: replace(scored[i], plan=_with_kernel(scored[i].plan, choice))
              for i, choice in enumerate(choices)}
    fits = {choice.name: replace(fitted[i], initial=tables[choice.name].plan,
                                 fitted=_with_kernel(fitted[i].fitted, choice))
            for i, choice in enumerate(choices) if fitted[i] is not None}
    samples = {name: t.plan.evaluate(grid) for name, t in tables.items()}
    rmses = {name: {q: t.errors[q]["rmse"] for q in ("position", "velocity")}
             for name, t in tables.items()}
    checks = paper_checks_record(reference.knots, reference.model.pvaj(grid), samples, rmses,
                                 PAPER_RESULTS)
    for name, t in tables.items():  # our bound is each table's: its knots, its longest segment
        own = paper_checks_record(t.plan.knots, reference.model.pvaj(grid),
                                  {name: samples[name]}, {name: rmses[name]}, {})
        checks["ours"][name] = own["ours"][name]
    return Analysis(f"pspb_codegen {__version__}", reference, len(grid), tables, checks, fits)


def _portable_scores(choice: TableChoice, reference: Reference, grid: np.ndarray,
                     fit: Callable[[str], None] | None = None
                     ) -> tuple[TableAnalysis, FitResult | None]:
    """:func:`analyse_table` of one table and, with ``fit`` (a progress callback, called
    with ``"fitting NAME"`` in the process that fits: a forked worker prints to the
    parent's standard error), its :func:`~.fit.fit_plan`,
    their plans without the kernel (a module, which cannot be pickled back from a worker
    process); :func:`analyse` puts the kernel back.  So the parent computes no plan again
    (a warm report loaded every table's kernels twice, and forking cost it 0.4 s instead of
    saving time), and fits nothing itself (the fits ran one after the other in the parent,
    after the scoring: a warm ``report --fit`` took 1.46× a warm ``report``)."""
    scores = analyse_table(choice.plan(reference), grid)
    if fit is not None:
        fit(f"fitting {choice.name}")
    result = fit_plan(scores.plan) if fit is not None else None
    scores = replace(scores, plan=replace(scores.plan, kernel=None))
    if result is None:
        return scores, None
    # The starting plan is the scored one: analyse hands the fit that one again.
    return scores, replace(result, initial=scores.plan,
                           fitted=replace(result.fitted, kernel=None))


def _silent(message: str) -> None:
    """A progress callback that says nothing."""


def _with_kernel(plan: Plan, choice: TableChoice) -> Plan:
    """A worker's plan with its table's kernel again."""
    return replace(plan, kernel=choice.kernel)


def analyse_table(plan: Plan, grid: np.ndarray) -> TableAnalysis:
    """Score one plan on ``grid`` against its reference."""
    knots, coeffs, model = plan.knots, plan.coefficients, plan.reference.model
    samples = plan.evaluate(grid)
    reference = plan.reference
    toe_off = knots[0] + reference.toe_off * reference.cycle_duration
    via = []
    for k in range(1, len(knots) - 1):
        window = window_times(knots[k])
        errors = error_summary(plan.evaluate(window), model.pvaj(window))
        # Toe-off by time, the stride's: knots placed for another number of segments per
        # phase than the table's (make_plan's knots=) would put the table's phase end elsewhere.
        kind = "toe-off" if np.isclose(knots[k], toe_off, rtol=0, atol=1e-9) else "via point"
        via.append(ViaPoint(k, float(knots[k]), kind, {q: errors[q]["rmse"] for q in QUANTITIES}))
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
        knot_position_error=_knot_position_error(coeffs, knots, model.derivative(knots, 0)),
        via_points=tuple(via),
        knot_jumps=knot_jumps(coeffs, knots),
        integrated_squared_jerk=integrated_squared_jerk(coeffs, knots),
        peaks=piecewise_peaks(coeffs, knots),
        continuity=knot_continuity(plan.table),
        motion=demanded.summary(),
        pd=tracked.summary(),
        pd_position_rmse=rmse(pd_error),
    )


def _knot_position_error(coeffs: np.ndarray, knots: np.ndarray, angle: np.ndarray) -> float:
    """max |P − reference| over both one-sided limits at every knot (``angle``: the
    reference there), deg; segment ``i``'s limits are its value at 0 and at its length."""
    durations = np.diff(knots)
    starts = coeffs[:, 0]
    ends = (coeffs * durations[:, None] ** np.arange(coeffs.shape[1])).sum(axis=1)
    return float(max(np.abs(starts - angle[:-1]).max(), np.abs(ends - angle[1:]).max()))
