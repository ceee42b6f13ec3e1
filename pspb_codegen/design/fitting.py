"""Fit a table to a stride: via-point times and free derivatives that follow it best.

The paper (and ``report``) put the via points at 20 % and 80 % of each phase
and read every derivative off the reference.  ``fit`` instead chooses them:

* the knots at the cycle's start, toe-off and end stay where the timing puts
  them; the others move, in order, every segment at least ``min_segment`` of
  the cycle long;
* the trajectory passes through the reference at every knot: P at each knot
  and every position-order interior constraint are read off the reference at
  their (moved) times;
* with ``free="derivatives"`` or ``"both"``, every derivative state the table
  reads and every interior constraint of order ≥ 1 is free, solved by linear
  least squares for each candidate knot set (the trajectory is linear in
  them); ``"knots"`` reads them off the reference at the moved knots;
* continuity-coupled tables fit their knot times only (continuity solves the rest);
* ``limits`` (:class:`~.limits.Limits`, ``fit --max-velocity …``): the best
  fit whose trajectory respects them on the stride's own cycle
  (:mod:`pspb_codegen.design.fit_limits`), or a :class:`~.errors.SettingError` if no
  candidate does;
* ``objective="position"`` minimises the position RMSE on the report's
  101-sample grid against the report's reference model; ``"pvaj"`` the sum
  over P, V, A, J of (RMSE ÷ RMS of that derivative of the reference)².

:func:`fit` is the Python API and returns the fitted :class:`~.planning.Plan`
(its kernel, ``to_ppoly`` and the C target take its arrays);
:func:`fit_result` also returns the starting plan, the candidates scored and
the time.  The search itself is :mod:`pspb_codegen.design.fit_search`; the files
``fit.json``, ``fit.png`` and ``fit.md`` come from :mod:`pspb_codegen.report.fit_output`.
Importing this module imports neither SciPy nor numba (the search does).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from itertools import pairwise
from numbers import Integral
from pathlib import Path
from types import ModuleType
from typing import TYPE_CHECKING

import numpy as np

from ..common import SettingError
from ..kernels import KernelNotBuiltError
from ..spec import ConstraintTable
from .fit_search import FitProblem, SearchResult, search
from .planning import Plan, PlanSettings, load_reference, make_plan, resolve_tables

if TYPE_CHECKING:  # limits imports SciPy: only when a fit has limits
    from ..dynamics import HipModel
    from .limits import LimitCheck, Limits

FREE = ("knots", "derivatives", "both")
OBJECTIVES = ("position", "pvaj")
DEFAULT_MIN_SEGMENT = 0.02


@dataclass(frozen=True)
class FitSettings(PlanSettings):
    """What ``fit`` fits: the plan settings, the table, and what is free.

    Attributes
    ----------
    table : str
        Table name: built-in, or defined in ``file``.
    file : Path or None
        A TOML file of tables (``--file``); its kernels are in ``kernels``.
    kernels : Path or None
        Folder the table was built into (``build TABLE.toml --out DIR``).
    free : str
        ``"knots"``, ``"derivatives"`` or ``"both"``.
    objective : str
        ``"position"`` or ``"pvaj"``.
    min_segment : float
        Shortest segment as a fraction of the cycle, in (0, 1).
    seed : int
        Seed of the global search.
    limits : Limits or None
        Actuator limits the fit must respect on the planned cycle.

    Raises
    ------
    SettingError
        On construction, for a value out of range (named as the command line
        spells it).
    """

    table: str = ""
    file: Path | None = None
    kernels: Path | None = None
    free: str = "both"
    objective: str = "position"
    min_segment: float = DEFAULT_MIN_SEGMENT
    seed: int = 0
    limits: Limits | None = None

    def __post_init__(self) -> None:
        super().__post_init__()
        if not self.table:
            raise SettingError("--table NAME is required")
        if self.free not in FREE:
            raise SettingError(f"--free must be one of {', '.join(FREE)}, got {self.free!r}")
        if self.objective not in OBJECTIVES:
            raise SettingError(f"--objective must be one of {', '.join(OBJECTIVES)}, "
                               f"got {self.objective!r}")
        if not (isinstance(self.min_segment, float | int) and math.isfinite(self.min_segment)
                and 0 < self.min_segment < 1):
            raise SettingError(f"--min-segment must be a fraction of the cycle in (0, 1), "
                               f"got {self.min_segment}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, Integral) or self.seed < 0:
            raise SettingError(f"--seed must be a non-negative integer, got {self.seed}")
        if self.limits is not None:
            from .limits import Limits  # SciPy: only for a fit with limits

            if not isinstance(self.limits, Limits):
                raise SettingError(f"limits must be a pspb_codegen.design.Limits, got "
                                   f"{type(self.limits).__name__}")
        if self.kernels is not None and self.file is None:
            raise SettingError("--kernels DIR goes with --file TABLE.toml (the built-in "
                               "tables' kernels are in the package)")


def resolve_table(name: str, file: Path | None = None,
                  kernels: Path | None = None) -> tuple[ConstraintTable, ModuleType]:
    """The table ``name`` and its kernel module, as every command resolves them
    (:func:`~.planning.resolve_tables`), checked to carry the batch kernels the fit uses.

    Raises
    ------
    UserError
        As :func:`~.planning.resolve_tables`; :class:`KernelNotBuiltError` if the
        kernel module predates the batch kernels.
    """
    (choice,) = resolve_tables([name], [file] if file is not None else (), kernels)
    table, kernel = choice.table, choice.kernel
    if not hasattr(kernel, "evaluate_batch_into"):
        raise KernelNotBuiltError(f"the kernel module of {name} has no batch kernels: rebuild "
                                  "it with `python -m pspb_codegen build`")
    return table, kernel


def effective_free(table: ConstraintTable, free: str) -> str:
    """What is free for ``table``: a coupled table fits its knots only."""
    if not table.coupled:
        return free
    if free == "derivatives":
        raise SettingError(f"table {table.name} is continuity-coupled: its inner derivatives are "
                           "solved, not given, so only its knots can be fitted (--free knots)")
    return "knots"


def fit_problem(plan: Plan, free: str = "both", objective: str = "position",
                min_segment: float = DEFAULT_MIN_SEGMENT, limits: Limits | None = None,
                model: HipModel | None = None) -> FitProblem:
    """The fit of ``plan``'s table on its reference, checked before any work.

    Parameters
    ----------
    plan : Plan
        The starting plan (the timing's knots, inputs read off the reference).
    free, objective, min_segment
        As in :class:`FitSettings`; a coupled table fits its knots only.
    limits, model : Limits, HipModel, optional
        Their refusals before any search (:func:`~.fit_limits.check_reachable`)
        are made here, once; the problem records them (``.checked``).

    Raises
    ------
    SettingError
        If ``min_segment`` cannot fit the knots, nothing is free, or no fit can meet a limit.
    """
    asked = (free, objective, min_segment)
    free = effective_free(plan.table, free)
    knots = plan.knots
    cycle = plan.cycle_duration
    toe = plan.toe_off_knot
    fixed = sorted({0, toe, len(knots) - 1})
    shortest = min_segment * cycle
    stretches = []
    for a, b in pairwise(fixed):
        inner = tuple(range(a + 1, b)) if free != "derivatives" else ()
        segments = b - a
        if free != "derivatives" and segments * shortest > knots[b] - knots[a] + 1e-12 * cycle:
            phase = "stance" if a == 0 else "swing"
            raise SettingError(
                f"--min-segment {min_segment:g} cannot fit the knots: {phase} "
                f"({knots[b] - knots[a]:.4g} s) has {segments} segments, which need "
                f"{segments * shortest:.4g} s at {min_segment:g} of the {cycle:.4g} s cycle")
        stretches.append((a, b, inner))
    moving = tuple(i for _, _, inner in stretches for i in inner)
    free_states, free_interior = free_inputs(plan) if free != "knots" else ((), ())
    if free == "derivatives" and not (free_states or free_interior):
        raise SettingError(f"table {plan.name} reads no derivative at its knots or interior "
                           "points: nothing to fit with --free derivatives")
    grid = plan.reference.grid()
    target = plan.reference.model.pvaj(grid)
    if objective == "position":
        weights = np.array([1.0 / len(grid), 0.0, 0.0, 0.0])
    else:
        rms = np.sqrt(np.mean(target**2, axis=0))
        weights = 1.0 / (len(grid) * rms**2)
    segments = plan.table.segments
    interior_spec = tuple((i, float(c.at), c.order) for i in range(len(knots) - 1)
                          for c in segments[i % len(segments)].interior)
    problem = FitProblem(plan, moving, tuple(stretches), shortest,
                         np.array(free_states, dtype=np.int64).reshape(-1, 2),
                         np.array(free_interior, dtype=np.int64), grid, target, weights,
                         interior_spec, asked)
    if limits is None:
        return problem
    from ..dynamics import HipModel
    from .fit_limits import check_reachable  # SciPy: only for a fit with limits

    check_reachable(problem, limits, model := model or HipModel())
    return replace(problem, checked=(limits, model))


def free_inputs(plan: Plan) -> tuple[tuple[tuple[int, int], ...], tuple[int, ...]]:
    """The derivative states ``(knot, order)`` the table reads; its interior values of order ≥ 1."""
    segments = plan.table.segments
    n = len(segments)
    states = set()
    for i in range(len(plan.knots) - 1):
        segment = segments[i % n]
        states |= {(i, c.order) for c in segment.start if c.order >= 1}
        states |= {(i + 1, c.order) for c in segment.end if c.order >= 1}
    interior = tuple(e for e, order in enumerate(plan.interior_orders) if order >= 1)
    return tuple(sorted(states)), interior


@dataclass(frozen=True, eq=False)
class FitResult:
    """A fit: where it started, what it found, and what it cost.

    Attributes
    ----------
    initial, fitted : Plan
        The timing's plan (inputs read off the reference) and the fitted one.
    free : str
        What was free (``"knots"`` for a coupled table whatever was asked).
    objective : str
    min_segment : float
        Shortest allowed segment as a fraction of the cycle.
    seed : int
    initial_objective, fitted_objective : float
        The objective at the start (inputs off the reference) and fitted.
    evaluations : int
        Candidate knot sets scored (each one trajectory, its free inputs solved).
    seconds : float
        The search's own time (the compiled kernel loaded before the clock starts).
    periodic : bool
        Whether the cycle's end states are tied to its start's
        (:mod:`~pspb_codegen.design.periodic`).
    limits : Limits or None
        The limits the fit respects.
    limit_check : LimitCheck or None
        The fitted plan's exact peaks against them (``feasible`` is true).
    model : HipModel or None
        The hip model of the dynamic limits (``None`` without limits).
    """

    initial: Plan
    fitted: Plan
    free: str
    objective: str
    min_segment: float
    seed: int
    initial_objective: float
    fitted_objective: float
    evaluations: int
    seconds: float
    periodic: bool = False
    limits: Limits | None = None
    limit_check: LimitCheck | None = None
    model: HipModel | None = None


def fit_plan(plan: Plan | FitProblem, *, free: str = "both", objective: str = "position",
             min_segment: float = DEFAULT_MIN_SEGMENT, seed: int = 0,
             limits: Limits | None = None, model: HipModel | None = None,
             periodic: bool = False,
             progress: Callable[[str], None] | None = None) -> FitResult:
    """Fit ``plan``'s table on its reference, starting from ``plan`` (see :func:`fit_problem`).

    ``plan`` may be :func:`prepare`'s problem (used as made and checked, for the same
    arguments).  With ``limits``, the best fit that respects them on the plan's cycle
    (``model``: the hip model of torque, torque rate and power; default
    :class:`~.dynamics.HipModel`).  ``periodic``: the free states at the cycle's end are
    those at its start (:func:`~.periodic.periodic_fit`); the plan's reference must be
    periodic (``PlanSettings(periodic=True)``); ``progress``: as :func:`~.fit_search.search`'s.

    Raises
    ------
    SettingError
        As :func:`fit_problem`; with limits, one no fit can meet (before the
        search when it is provable, else after it, naming the closest peak).
    """
    if limits is not None:
        from ..dynamics import HipModel
        from .fit_limits import LimitScreen, unmet_message

        model = model or HipModel()
    problem = _problem_for(plan, free, objective, min_segment, limits, model)
    plan = problem.plan  # the checks above run once, here or in prepare
    if periodic and plan.reference.model.drift != 0.0:
        raise SettingError(f"a periodic fit of table {plan.name} needs a periodic reference "
                           "(PlanSettings(periodic=True)): this one drifts by "
                           f"{plan.reference.model.drift:.3g}° over the cycle")
    screen = None if limits is None else LimitScreen(problem, limits, model)
    found = search(problem, seed, screen, progress)
    fitted = problem.plan_at(found.knots)
    if not found.feasible:
        raise SettingError(unmet_message(fitted, limits, model, found.evaluations, found.check))
    check = found.check  # the search's exact check of its answer: not made again
    if periodic:
        found, fitted = _tied(problem, found, polish=limits is None)
        if screen is not None:
            check = screen.check(fitted)
            if not check.feasible:
                raise SettingError(unmet_message(fitted, limits, model, found.evaluations, check))
    grid = problem.grid
    sq = ((plan.evaluate(grid) - problem.target) ** 2).sum(axis=0)
    return FitResult(plan, fitted, effective_free(plan.table, free), objective, min_segment, seed,
                     float(problem.weights @ sq), found.objective, found.evaluations,
                     found.seconds, periodic, limits, check, model)


def _problem_for(start: Plan | FitProblem, free: str, objective: str, min_segment: float,
                 limits: Limits | None, model: HipModel | None) -> FitProblem:
    """``start`` if it is the (checked) problem of these arguments, else its plan's, made now."""
    if isinstance(start, FitProblem):
        checked = limits is None or start.checked == (limits, model)
        if start.settings == (free, objective, min_segment) and checked:
            return start
        start = start.plan
    return fit_problem(start, free, objective, min_segment, limits, model)


def _tied(problem: FitProblem, found: SearchResult, *, polish: bool) -> tuple[SearchResult, Plan]:
    """The search's answer with the cycle's end tied to its start (and polished so)."""
    from .periodic import periodic_fit

    start = time.perf_counter()
    tied = periodic_fit(problem, found.knots, polish=polish)
    fitted = problem.plan.with_inputs(knots=tied.knots, states=tied.states,
                                      interior=tied.interior)
    return replace(found, knots=tied.knots, objective=tied.objective, check=None,
                   seconds=found.seconds + time.perf_counter() - start), fitted


def prepare(settings: FitSettings) -> FitProblem:
    """The fit's problem (starting plan ``.plan``), every refusal made; no search yet."""
    table, kernel = resolve_table(settings.table, settings.file, settings.kernels)
    reference = load_reference(settings)  # a FitSettings is a PlanSettings
    plan = make_plan(reference, table, kernel)
    return fit_problem(plan, settings.free, settings.objective, settings.min_segment,
                       settings.limits)


def fit_result(settings: FitSettings) -> FitResult:
    """Run the fit the settings describe (:func:`prepare`, then :func:`fit_plan`)."""
    return fit_plan(prepare(settings), free=settings.free, objective=settings.objective,
                    min_segment=settings.min_segment, seed=settings.seed,
                    limits=settings.limits, periodic=settings.periodic)


def fit(table: str, *, reference: str = "winter", timing: str = "paper",
        toe_off: float | None = None, column: str | None = None,
        cycle_duration: float | None = None, units: str | None = None, harmonics: int = 8,
        free: str = "both",
        objective: str = "position", min_segment: float = DEFAULT_MIN_SEGMENT, seed: int = 0,
        file: str | Path | None = None, kernels: str | Path | None = None,
        limits: Limits | None = None, periodic: bool = False) -> Plan:
    """Fit a table's via-point times and free derivatives to a stride; the fitted plan.

    The arguments are those of ``python -m pspb_codegen fit`` (see
    :class:`FitSettings` and :class:`~.planning.PlanSettings`); ``limits``
    (:class:`~pspb_codegen.design.Limits`) are its ``--max-*`` options, ``periodic`` its
    ``--periodic`` (a reference without drift, the cycle's end states tied to its
    start's, so the gait repeats without a step).  The plan's
    ``knots``, ``states``, ``interior`` and ``coefficients`` go to its
    kernel, :func:`~pspb_codegen.to_ppoly` or the C target as they are.

    Examples
    --------
    >>> plan = pspb_codegen.fit("656-1")                       # doctest: +SKIP
    >>> plan.evaluate(plan.reference.grid())[:, 0]             # doctest: +SKIP
    >>> from pspb_codegen.design import Limits
    >>> pspb_codegen.fit("656-1", limits=Limits(velocity=190))  # doctest: +SKIP
    """
    return fit_result(FitSettings(
        reference=reference, timing=timing, toe_off=toe_off, column=column,
        cycle_duration=cycle_duration, units=units, harmonics=harmonics, table=table,
        file=None if file is None else Path(file), kernels=None if kernels is None
        else Path(kernels), free=free, objective=objective, min_segment=min_segment,
        seed=seed, limits=limits, periodic=periodic)).fitted
