"""Planning: a table laid on a hip stride, as one typed object.

Every consumer that puts a table on a gait cycle (``report``, ``simulate``,
and the coming ``fit`` and ``limits``) plans it here, in one chain:

=====================  ==============================  ===========================
stage                  input                           output
=====================  ==============================  ===========================
:class:`PlanSettings`  the user's options              validated settings
:func:`load_stride`    settings                        :class:`~.gait.Stride`
:func:`load_reference` settings                        :class:`Reference`: smooth
                                                       model on the planned timing,
                                                       the timing's knots
:func:`make_plan`      reference, table, kernel        :class:`Plan`: knots,
                       (knots)                         states, interior,
                                                       coefficients
=====================  ==============================  ===========================

:class:`PlanSettings` and :func:`load_stride` live in :mod:`.timing` (re-exported
here).  The knots follow the table: ``n`` segments per phase put ``n - 1`` via
points in stance and in swing (:meth:`Reference.knots_for`).

A :class:`Plan` is rebuilt, never edited: :meth:`Plan.with_inputs` (moved
knots, solved states: a fit) and :meth:`Plan.time_scaled` (the same motion
faster or slower: actuator limits) recompute the coefficients through the
kernel.  JSON is made from these objects at the edge only
(:mod:`pspb_codegen.report.records`); nothing here reads a number back from a dict.

Units: degrees and seconds.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from types import ModuleType

import numpy as np

from ..common import PathError, SettingError, TableError
from ..gait import (
    DEFAULT_TOE_OFF,
    PAPER_CYCLE,
    PAPER_TOE_OFF,
    FourierReference,
    Stride,
    gait_plan,
    plan_inputs,
)
from ..kernels import evaluate, load, load_table
from ..spec import ConstraintTable, check_unique, presets, read_table_file
from ..spec import table as builtin_table
from .timing import TIMINGS, PlanSettings, load_stride

__all__ = ["GRID_SAMPLES", "TIMINGS", "Plan", "PlanSettings", "Reference", "TableChoice",
           "load_reference", "load_stride", "make_plan", "plan_builtin", "resolve_tables"]

#: Samples of the grid a plan is scored on (the paper's 101 over one cycle).
GRID_SAMPLES = 101


@dataclass(frozen=True, eq=False)
class Reference:
    """The smooth reference a table is planned on, with its timing.

    Attributes
    ----------
    stride : Stride
        The recorded stride.
    model : FourierReference
        Its Fourier model on the planned timing (time-scaled to the cycle
        with ``timing="paper"``).
    timing : str
        ``"paper"`` or ``"data"``, as in :class:`PlanSettings`.
    toe_off : float
        Toe-off as a fraction of the cycle.
    knots : ndarray
        The timing's knots for 3 segments per phase (:func:`~.gait.gait_plan`):
        cycle start, via points at 20 % and 80 % of each phase, toe-off, cycle
        end; :meth:`knots_for` places them for any number of segments.
    """

    stride: Stride
    model: FourierReference
    timing: str
    toe_off: float
    knots: np.ndarray

    @property
    def cycle_duration(self) -> float:
        """Planned cycle duration, s."""
        return self.model.duration

    @property
    def toe_off_time(self) -> float:
        """Time of toe-off (the end of stance), s."""
        return float(self.knots[(len(self.knots) - 1) // 2])

    def knots_for(self, segments: int) -> np.ndarray:
        """The timing's knots for a table of ``segments`` segments per phase.

        ``segments - 1`` via points per phase (:func:`~.gait.via_fractions`);
        with 3, :attr:`knots` themselves.
        """
        if len(self.knots) == 2 * segments + 1:
            return self.knots
        return gait_plan(self.cycle_duration, self.toe_off, segments)

    @property
    def end_minus_start(self) -> float:
        """Last recorded angle minus the first, deg (absorbed by the model's drift)."""
        return float(self.stride.angle[-1] - self.stride.angle[0])

    def grid(self, samples: int = GRID_SAMPLES) -> np.ndarray:
        """Evenly spaced times over the cycle, both ends included."""
        return np.linspace(0.0, self.cycle_duration, samples)

    def scaled(self, factor: float) -> Reference:
        """The same motion on a cycle ``factor`` times as long."""
        return replace(self, model=self.model.scaled(self.cycle_duration * factor),
                       knots=self.knots * factor)


def load_reference(settings: PlanSettings) -> Reference:
    """Load the stride, fit its model and place the knots of the settings' timing."""
    stride = load_stride(settings)
    fitted = FourierReference.fit(stride, settings.harmonics, periodic=settings.periodic)
    if settings.timing == "paper":
        cycle = PAPER_CYCLE
        toe_off = settings.toe_off if settings.toe_off is not None else PAPER_TOE_OFF
        model = fitted.scaled(cycle)
    else:
        cycle = stride.duration
        toe_off = settings.toe_off if settings.toe_off is not None else (
            stride.toe_off if stride.toe_off is not None else DEFAULT_TOE_OFF)
        model = fitted
    return Reference(stride, model, settings.timing, toe_off, gait_plan(cycle, toe_off))


@dataclass(frozen=True, eq=False)
class Plan:
    """One table planned on a reference: everything its kernel needs, and what it gave.

    Build it with :func:`make_plan` (or :func:`plan_builtin`); derive others
    with :meth:`with_inputs` and :meth:`time_scaled`.  Treat the arrays as
    read-only: a plan is replaced, not edited.

    Attributes
    ----------
    table : ConstraintTable
    kernel : module
        The table's generated kernel module (:func:`pspb_codegen.load`).
    reference : Reference
        The reference the plan follows (its knots are the timing's, which
        a fitted plan may have moved away from).
    knots : ndarray
        ``(n_knots,)``, s.
    states : ndarray
        ``(n_knots, columns)``: ``states[i, r]`` is derivative ``r`` at knot ``i``.
    interior : ndarray
        Interior constraint values in (phase, segment, constraint) order.
    coefficients : ndarray
        ``kernel.coefficients(knots, states, interior)``.
    """

    table: ConstraintTable
    kernel: ModuleType
    reference: Reference
    knots: np.ndarray
    states: np.ndarray
    interior: np.ndarray
    coefficients: np.ndarray

    @property
    def name(self) -> str:
        return self.table.name

    @property
    def cycle_duration(self) -> float:
        """Duration of the planned cycle, s."""
        return float(self.knots[-1] - self.knots[0])

    @property
    def phase_knots(self) -> tuple[int, ...]:
        """Indices of the knots that start or end a phase (cycle start, toe-off, end)."""
        return tuple(range(0, len(self.knots), len(self.table.segments)))

    @property
    def toe_off_knot(self) -> int:
        """Index of the toe-off knot (the end of stance): the table's segments per phase."""
        return len(self.table.segments)

    @property
    def toe_off_time(self) -> float:
        """Time of toe-off (the end of the first phase), s."""
        return float(self.knots[self.toe_off_knot])

    @property
    def toe_off(self) -> float:
        """Toe-off as a fraction of the cycle."""
        return (self.toe_off_time - float(self.knots[0])) / self.cycle_duration

    @property
    def interior_orders(self) -> tuple[int, ...]:
        """Derivative order of each entry of ``interior``."""
        return _interior_orders(self.table, len(self.knots) - 1)

    def evaluate(self, t) -> np.ndarray:
        """``(len(t), 4)``: P, V, A, J of the trajectory at times ``t``."""
        # NumPy, not the kernel's evaluate: nothing to compile (evaluation.py).
        return evaluate(self.coefficients, self.knots, t)

    def with_inputs(self, *, knots: np.ndarray | None = None, states: np.ndarray | None = None,
                    interior: np.ndarray | None = None) -> Plan:
        """The same table and reference with other inputs; coefficients recomputed.

        Inputs not given are kept.  The kernel checks the shapes and values
        (``ValueError``).
        """
        knots = self.knots if knots is None else _float_array(knots)
        states = self.states if states is None else _float_array(states)
        interior = self.interior if interior is None else _float_array(interior)
        return replace(self, knots=knots, states=states, interior=interior,
                       coefficients=self.kernel.coefficients(knots, states, interior))

    def time_scaled(self, factor: float) -> Plan:
        """The same motion on a cycle ``factor`` times as long.

        Knots are multiplied by ``factor``, derivative ``r`` of every state
        and interior value divided by ``factor**r``; the reference is
        time-scaled with them.
        """
        if not (math.isfinite(factor) and factor > 0):
            raise SettingError(f"a time-scaling factor must be positive, got {factor}")
        orders = np.arange(self.states.shape[1])
        # No interior values, no orders to look up (their cache hashes the table, ~8 µs).
        interior_orders = np.array(self.interior_orders if self.interior.size else (),
                                   dtype=float)
        scaled = replace(self, reference=self.reference.scaled(factor))
        return scaled.with_inputs(knots=self.knots * factor,
                                  states=self.states / factor**orders,
                                  interior=self.interior / factor**interior_orders)


def make_plan(reference: Reference, table: ConstraintTable, kernel: ModuleType,
              knots: np.ndarray | None = None) -> Plan:
    """Plan ``table`` on ``reference``: states and interior values read off its model.

    Parameters
    ----------
    reference : Reference
    table : ConstraintTable
    kernel : module
        The table's kernel module (``pspb_codegen.load(table.name[, folder])``).
    knots : ndarray, optional
        Where to put the knots; by default the reference's timing's for the
        table's segments per phase (:meth:`Reference.knots_for`).
    """
    knots = reference.knots_for(len(table.segments)) if knots is None else _float_array(knots)
    states, interior = plan_inputs(table, reference.model, knots)
    return Plan(table, kernel, reference, knots, states, interior,
                kernel.coefficients(knots, states, interior))


def plan_builtin(reference: Reference, name: str) -> Plan:
    """:func:`make_plan` for a built-in table and its kernel in ``generated/``."""
    return make_plan(reference, builtin_table(name), load(name))


@dataclass(frozen=True, eq=False)
class TableChoice:
    """A table to plan and its loaded, checked kernel (from :func:`resolve_tables`)."""

    table: ConstraintTable
    kernel: ModuleType

    @property
    def name(self) -> str:
        return self.table.name

    def plan(self, reference: Reference) -> Plan:
        """:func:`make_plan` of this table on ``reference``."""
        return make_plan(reference, self.table, self.kernel)


def resolve_tables(names: Sequence[str] = (), files: Sequence[str | Path] = (),
                   kernels: str | Path | None = None) -> tuple[TableChoice, ...]:
    """The tables a command plans: built-in ones and those of ``--file``, with their kernels.

    What ``--tables``/``--table``, ``--file`` and ``--kernels`` mean for every
    command that plans tables (``report``, ``simulate``, the coming ``fit``
    and ``limits``); all checked before any work.

    Parameters
    ----------
    names : sequence of str
        Tables to plan, in order; empty means every built-in table and every
        table of ``files``.
    files : sequence of path
        TOML files of user tables (``--file``).
    kernels : path, optional
        Folder their kernels were built into (``build FILE --out DIR``);
        by default the package's ``generated/``.  Built-in tables always use
        the package's kernels.

    Raises
    ------
    TableError
        For a bad file, or a user table named like a built-in one.
    SettingError
        For an unknown or repeated name, or ``kernels`` without ``files``.
    PathError
        If ``kernels`` is not a folder.
    KernelNotBuiltError
        If a kernel is missing (the message gives the ``build`` command that
        makes it) or was built from another version of its table.
    """
    if kernels is not None:
        if not files:
            raise SettingError("--kernels names the folder of the kernels of --file tables; "
                               "give their TOML with --file")
        if not Path(kernels).is_dir():
            raise PathError(f"--kernels {kernels}: no such folder")
    builtin = {t.name: t for t in presets()}
    user: dict[str, ConstraintTable] = {}
    found = [t for path in files for t in read_table_file(path)]
    check_unique(found)
    for t in found:
        if t.name in builtin or t.module_name in {b.module_name for b in builtin.values()}:
            raise TableError("has the name of a built-in table; rename it",
                             source=t.source, table=t.name)
        user[t.name] = t
    names = tuple(names) or (*builtin, *user)
    unknown = [n for n in names if n not in builtin and n not in user]
    if unknown:
        mine = f"; from --file: {', '.join(user)}" if user else ""
        raise SettingError(f"unknown table(s) {', '.join(unknown)}; known: "
                           f"{', '.join(builtin)} (built-in){mine}")
    repeated = sorted({n for n in names if names.count(n) > 1})
    if repeated:
        raise SettingError(f"table(s) named twice: {', '.join(repeated)}")
    return tuple(TableChoice(builtin[n], load(n)) if n in builtin
                 else TableChoice(user[n], load_table(user[n], kernels)) for n in names)


@functools.lru_cache(maxsize=64)
def _interior_orders(table: ConstraintTable, intervals: int) -> tuple[int, ...]:
    """:attr:`Plan.interior_orders` of ``table`` over ``intervals`` knot intervals.

    Cached by the table (frozen: the orders cannot change), since the spec filters each
    segment's interior constraints anew on every access (Fraction comparisons, ~20 µs for
    656-1, per time-scaled plan) and the key's hash costs ~8 µs.
    """
    per_segment = [tuple(c.order for c in s.interior) for s in table.segments]
    return tuple(order for i in range(intervals) for order in per_segment[i % len(per_segment)])


def _float_array(values) -> np.ndarray:
    return np.ascontiguousarray(values, dtype=float)
