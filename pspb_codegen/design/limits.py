"""Actuator limits: the shortest cycle a hip actuator can follow (the paper's §3.4).

A plan time-scaled by ``s`` (:meth:`~.planning.Plan.time_scaled`: knots × s,
derivative ``r`` ÷ sʳ) is the same motion, faster (``s < 1``) or slower.
:func:`shortest_cycle` finds the smallest ``s`` at which every given limit
holds, for that cycle and for every slower one:

- velocity, acceleration, jerk: the exact peaks of the kernel's ``peaks``
  scale as 1/s, 1/s², 1/s³, so ``s = (peak / limit)^(1/r)`` in closed form;
- torque, torque rate, power (the hip model's inverse dynamics, motion mode):
  not polynomials and not powers of ``s`` (gravity does not scale), so a
  1-D search on ``s``: an upper end proven from the exact kinematic peaks
  (above it the limit holds at every slower cycle), a downward scan in
  steps of :data:`~.limit_search.SCAN_RATIO` to the first violation, then Brent's method to
  :data:`~.limit_search.RELATIVE_TOLERANCE`.

Each limit's own shortest cycle must lie within :data:`FACTOR_RANGE` of the
planned one, else it is refused (in logs, before any search when the closed
form or the proven end says so).  :func:`check_limits` answers "does this plan
respect these limits at its planned cycle" (what a fit needs).

The dynamic peaks cost a dense inverse-dynamics pass (~7 ms a cycle, the
kinematic ones 0.01 ms): :func:`shortest_cycle` computes them only for a
dynamic limit or ``dynamics=True``, else they are ``None``.  Typed results
only; :mod:`pspb_codegen.report` prints them and makes their JSON.  Degrees,
seconds, N·m, W.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, fields
from functools import cached_property
from numbers import Real

import numpy as np

from ..common import SettingError
from ..dynamics import HipModel
from ..kernels import piecewise_peaks
from .limit_search import LimitSolution, search
from .motion_peaks import DYNAMIC, MotionPeaks, acceleration_jump, log_crossing, peak_bound
from .planning import Plan

#: Derivative order of each kinematic quantity: its peak scales as 1/s**order.
KINEMATIC = {"velocity": 1, "acceleration": 2, "jerk": 3}
LIMITED = (*KINEMATIC, *DYNAMIC)
LIMIT_UNITS = {"velocity": "deg/s", "acceleration": "deg/s²", "jerk": "deg/s³", "torque": "N·m",
         "torque_rate": "N·m/s", "power": "W"}
#: Each limit's shortest cycle must lie within these factors of the planned cycle:
#: outside, it is a slip (a 1e100 deg/s actuator; a 1e-300 deg/s one needs a 2e302 s
#: cycle), and the time-scaled plan would overflow.
FACTOR_RANGE = (1e-3, 1e3)
_RAD = math.pi / 180.0


def limit_option(quantity: str) -> str:
    """The command-line option of a limit: ``torque_rate`` -> ``--max-torque-rate``."""
    return "--max-" + quantity.replace("_", "-")


@dataclass(frozen=True)
class Limits:
    """Actuator limits on the magnitude of each quantity; ``None`` = not limited.

    Raises
    ------
    SettingError
        On construction: no limit given, or one that is not a positive finite
        number (the message names the option).
    """

    velocity: float | None = None  # deg/s
    acceleration: float | None = None  # deg/s²
    jerk: float | None = None  # deg/s³
    torque: float | None = None  # N·m
    torque_rate: float | None = None  # N·m/s
    power: float | None = None  # W

    def __post_init__(self) -> None:
        given = {f.name: getattr(self, f.name) for f in fields(self)
                 if getattr(self, f.name) is not None}
        if not given:
            raise SettingError("no limit given: pass at least one of "
                               + ", ".join(limit_option(q) for q in LIMITED))
        for name, value in given.items():
            if not (isinstance(value, Real) and not isinstance(value, bool)
                    and math.isfinite(value) and value > 0):
                shown = value if isinstance(value, Real) else repr(value)
                raise SettingError(f"{limit_option(name)} must be a positive finite number "
                                   f"({LIMIT_UNITS[name]}), got {shown}")
            # Stored as float, so that a limit given as 150 is recorded as the command's 150.0.
            object.__setattr__(self, name, float(value))

    def given(self) -> dict[str, float]:
        """The limits that are set, in :data:`LIMITED` order."""
        # LIMITED, not dataclasses.fields(): the same names in the same order, without the
        # introspection (a few µs a call, and an answer asks several times).
        return {q: float(value) for q in LIMITED if (value := getattr(self, q)) is not None}


@dataclass(frozen=True)
class CyclePeaks:
    """Peak magnitudes over one cycle: kinematic ones exact, dynamic ones to ~1e-11.

    ``cycle`` in s; then deg/s, deg/s², deg/s³, N·m, N·m/s, W.  The dynamic
    ones are ``None`` when they were not computed (:func:`cycle_peaks` with
    ``dynamics=False``).
    """

    cycle: float
    velocity: float
    acceleration: float
    jerk: float
    torque: float | None
    torque_rate: float | None
    power: float | None

    def of(self, quantity: str) -> float | None:
        """The peak of ``quantity`` (``None``: a dynamic peak not computed)."""
        value = getattr(self, quantity)
        return None if value is None else float(value)


@dataclass(frozen=True)
class LimitCheck:
    """The peaks of one cycle against the limits."""

    peaks: CyclePeaks
    limits: Limits

    @property
    def margins(self) -> dict[str, float]:
        """Limit minus peak of every given limit (negative: violated)."""
        return {q: value - self.peaks.of(q) for q, value in self.limits.given().items()}

    @property
    def feasible(self) -> bool:
        """Whether every given limit holds on this cycle."""
        return all(m >= 0 for m in self.margins.values())


@dataclass(frozen=True, eq=False)
class LimitsResult:
    """The shortest cycle of a plan under its limits, and the peaks on either side.

    Attributes
    ----------
    plan, limits, model : Plan, Limits, HipModel
        The planned (unscaled) plan, the limits, the hip model.
    solutions : mapping
        One :class:`LimitSolution` per given limit.
    binding : str
        The quantity whose limit sets the shortest cycle.
    factor : float
        Shortest cycle / planned cycle.
    at_shortest, at_planned : LimitCheck
        The plan time-scaled to the shortest cycle (re-planned through the
        kernel), and as planned.
    """

    plan: Plan
    limits: Limits
    model: HipModel
    solutions: Mapping[str, LimitSolution]
    binding: str
    factor: float
    at_shortest: LimitCheck
    at_planned: LimitCheck

    @cached_property
    def largest_acceleration_jump(self) -> float:
        """Largest jump of the planned acceleration at a knot, deg/s² (the torque steps by
        ``I`` times it ÷ s²); on demand: 0.7 ms on 656-1, read by a torque-rate note only."""
        return acceleration_jump(self.plan)

    @property
    def shortest_cycle(self) -> float:
        """The shortest cycle duration, s."""
        return self.factor * self.plan.cycle_duration


def kinematic_peaks(plan: Plan) -> np.ndarray:
    """``(4, 2)`` exact min/max of P, V, A, J of a plan (the kernel's ``peaks``, bit for bit)."""
    return piecewise_peaks(plan.coefficients, plan.knots)


def cycle_peaks(plan: Plan, model: HipModel | None = None, *,
                dynamics: bool = True, kinematic: np.ndarray | None = None) -> CyclePeaks:
    """Every peak magnitude of one planned cycle; without ``dynamics``, the kinematic ones
    only (the torque, torque rate and power ``None``: no inverse-dynamics pass).

    ``kinematic``: the plan's :func:`kinematic_peaks`, when the caller has them
    (the same numbers, one pass of ~20 µs fewer).
    """
    kinematic = kinematic_peaks(plan) if kinematic is None else kinematic
    exact = np.abs(kinematic).max(axis=1)
    dynamic = (MotionPeaks.of(plan, model or HipModel()).peaks() if dynamics
               else (None, None, None))
    return CyclePeaks(plan.cycle_duration, *map(float, exact[1:]), *dynamic)


def check_limits(plan: Plan, limits: Limits, model: HipModel | None = None, *,
                 dynamics: bool = True, kinematic: np.ndarray | None = None) -> LimitCheck:
    """Whether ``plan`` respects ``limits`` at its planned cycle (``.feasible``), with peaks.

    ``dynamics=False``: the torque, torque rate and power peaks only if one of
    them is limited (a fit's check needs them all: ``fit.json`` records them).
    ``kinematic``: the plan's :func:`kinematic_peaks`, if already computed.
    """
    needed = dynamics or any(q in DYNAMIC for q in limits.given())
    return LimitCheck(cycle_peaks(plan, model, dynamics=needed, kinematic=kinematic), limits)


def gravity_torque_range(plan: Plan, model: HipModel,
                         kinematic: np.ndarray | None = None) -> tuple[float, float, float]:
    """``(G, angle, C)``: the largest static gravity torque ``m g c |sin(θ + φ)|`` over the
    angles the plan passes through (N·m), the angle where it is reached (deg), and the
    largest ``m g c |cos(θ + φ)|`` (N·m).

    Exact: the angle is continuous, so it sweeps the whole interval between
    its exact extremes.  ``kinematic``: the plan's :func:`kinematic_peaks`, if already
    computed.
    """
    low, high = (kinematic_peaks(plan) if kinematic is None else kinematic)[0] * _RAD
    phi = math.radians(model.trunk_pitch_deg)
    quarter = math.pi / 2
    # The interval's ends and every multiple of 90° inside it (shifted by the pitch).
    inside = range(math.ceil((low + phi) / quarter), math.floor((high + phi) / quarter) + 1)
    angles = np.array([low + phi, high + phi, *(k * quarter for k in inside)])
    sines, cosines = np.abs(np.sin(angles)), np.abs(np.cos(angles))
    where = int(np.argmax(sines))
    return (model.gravity_moment * float(sines[where]), math.degrees(angles[where] - phi),
            model.gravity_moment * float(cosines.max()))


def check_achievable(plan: Plan, limits: Limits, model: HipModel,
                     kinematic: np.ndarray | None = None) -> None:
    """Refuse a limit no cycle can meet (with every slower one), before any search.

    Only torque can be out of reach: as the cycle slows, the torque tends to
    the static gravity torque along the stride, which no duration removes.
    (Torque rate, power and the kinematic peaks tend to zero.)

    ``kinematic``: the plan's :func:`kinematic_peaks`, if already computed.

    Raises
    ------
    SettingError
        Naming the option, the minimum achievable and why.
    """
    if limits.torque is None:
        return
    gravity, angle, _ = gravity_torque_range(plan, model, kinematic)
    if limits.torque <= gravity:
        raise SettingError(
            f"--max-torque {limits.torque:g} N·m cannot be met by any cycle duration (and "
            f"every slower one): holding the thigh at {angle:.2f}° against gravity alone "
            f"takes m g c |sin θ| = {gravity:.4f} N·m, which the peak torque of table "
            f"{plan.name} approaches as the cycle slows; the limit must exceed {gravity:.4f} N·m")


def _seconds(log_seconds: float) -> str:
    """``exp(log_seconds)`` s to 4 significant digits, however large or small."""
    exponent = math.floor(log_seconds / math.log(10))
    mantissa = float(f"{math.exp(log_seconds - exponent * math.log(10)):.4g}")
    if mantissa >= 10:
        mantissa, exponent = mantissa / 10, exponent + 1
    return f"{mantissa * 10.0**exponent:.4g} s" if -4 <= exponent < 6 else \
        f"{mantissa:.4g}e{exponent:+03d} s"


def _out_of_range(plan: Plan, quantity: str, limit: float, cycle: str,
                  hint: str = "") -> SettingError:
    """The refusal of a limit whose shortest cycle is outside :data:`FACTOR_RANGE`."""
    low, high = FACTOR_RANGE
    return SettingError(
        f"{limit_option(quantity)} {limit:g} {LIMIT_UNITS[quantity]} is out of range for table "
        f"{plan.name}: the shortest cycle it allows is {cycle} (the planned cycle is "
        f"{plan.cycle_duration:.4g} s); limits are taken when their shortest cycle is "
        f"{low:g}–{high:g} × the planned cycle{hint}")


def _start(plan: Plan, model: HipModel, quantity: str, limit: float,
           motion: MotionPeaks | None, kinematic: np.ndarray) -> LimitSolution | float:
    """A kinematic limit's closed form, or a dynamic one's proven upper end (0: it does not
    bound the cycle); refused when its factor is provably outside :data:`FACTOR_RANGE`
    (decided in logs: ``(peak / limit) ** (1 / r)`` overflows for absurd limits).
    ``kinematic``: the plan's :func:`kinematic_peaks`."""
    low, high = FACTOR_RANGE
    log_cycle = math.log(plan.cycle_duration)
    if quantity in KINEMATIC:
        order = KINEMATIC[quantity]
        peak = float(np.abs(kinematic[order]).max())
        if peak > 0:
            log_factor = (math.log(peak) - math.log(limit)) / order
            if not math.log(low) <= log_factor <= math.log(high):
                raise _out_of_range(plan, quantity, limit, _seconds(log_factor + log_cycle),
                                    f" (for this table, {limit_option(quantity)} "
                                    f"{peak / high**order:.4g} to {peak / low**order:.4g} "
                                    f"{LIMIT_UNITS[quantity]})")
        factor = (peak / limit) ** (1.0 / order)
        return LimitSolution(quantity, limit, factor, "closed form", (factor, factor), factor, 0)
    velocity, acceleration, jerk = np.abs(kinematic[1:]).max(axis=1) * _RAD
    gravity, _, cosine = gravity_torque_range(plan, model, kinematic)
    bound = peak_bound(quantity, model, velocity, acceleration, jerk, gravity, cosine)
    # A hair above the bound's crossing, so rounding cannot put the proven end on the
    # wrong side.
    log_upper = log_crossing(bound, limit) + 1e-9
    if log_upper == -math.inf:
        return 0.0
    if log_upper < math.log(low):
        raise _out_of_range(plan, quantity, limit, "at most " + _seconds(log_upper + log_cycle))
    if log_upper > math.log(high) and motion.peak(quantity, high) > limit:
        if quantity == "torque":  # tends to G, not to 0: no 1/s law to extrapolate
            cycle = (f"between {_seconds(math.log(high) + log_cycle)} and "
                     + _seconds(log_upper + log_cycle))
        else:  # torque rate and power fall as K/s on slow cycles: K from s = high
            log_k = math.log(high) + math.log(motion.peak(quantity, high))
            cycle = "about " + _seconds(log_k - math.log(limit) + log_cycle)
        raise _out_of_range(plan, quantity, limit, cycle)
    return math.exp(log_upper)


def _finish(plan: Plan, quantity: str, limit: float, start: LimitSolution | float,
            motion: MotionPeaks | None) -> LimitSolution:
    """One limit's solution: ``start`` (from :func:`_start`) itself, or the search from its
    proven upper end, held to :data:`FACTOR_RANGE`."""
    if isinstance(start, LimitSolution):
        return start
    if start == 0:  # the bound does not depend on s
        return LimitSolution(quantity, limit, 0.0, "search", (0.0, 0.0), 0.0, 0)
    low, high = FACTOR_RANGE
    found = search(lambda s: motion.peak(quantity, s), limit, start, quantity, floor=low)
    if not low <= found.factor <= high:  # factor 0: the limit held down to below the range
        at = math.log(found.factor or found.bracket[1]) + math.log(plan.cycle_duration)
        raise _out_of_range(plan, quantity, limit, ("" if found.factor else "at most ")
                            + _seconds(at))
    return found


def shortest_cycle(plan: Plan, limits: Limits, model: HipModel | None = None, *,
                   dynamics: bool = False) -> LimitsResult:
    """The shortest uniformly time-scaled cycle of ``plan`` that meets every limit.

    The torque, torque rate and power (the hip model's inverse dynamics) are
    computed only when one of them is limited or ``dynamics`` is true;
    otherwise their peaks at the shortest and the planned cycle are ``None``
    and the answer costs the exact kinematic peaks alone.

    Raises
    ------
    SettingError
        If a limit cannot be met (:func:`check_achievable`), if its own shortest
        cycle is outside :data:`FACTOR_RANGE` × the planned one (before any
        search when the closed form or the proven bound says so), or if no
        limit bounds the cycle (every limited quantity is zero: any duration does).
    """
    model = model or HipModel()
    # The planned cycle's exact peaks once: every closed form, the gravity bound and the
    # check at the planned cycle read them (each pass ~20 µs, a kinematic call's tenth).
    kinematic = kinematic_peaks(plan)
    check_achievable(plan, limits, model, kinematic)
    given = limits.given()
    # The dense inverse-dynamics pass only for a dynamic limit: a kinematic one never reads it.
    motion = MotionPeaks.of(plan, model) if any(q in DYNAMIC for q in given) else None
    started = {q: _start(plan, model, q, value, motion, kinematic) for q, value in given.items()}
    solutions = {q: _finish(plan, q, given[q], start, motion) for q, start in started.items()}
    binding = max(solutions, key=lambda q: solutions[q].factor)
    factor = solutions[binding].factor
    if not factor > 0:
        raise SettingError(f"the limits do not bound the cycle of table {plan.name}: the "
                           "limited quantities stay within them at every duration")
    return LimitsResult(plan, limits, model, solutions, binding, factor,
                        check_limits(plan.time_scaled(factor), limits, model, dynamics=dynamics),
                        check_limits(plan, limits, model, dynamics=dynamics,
                                     kinematic=kinematic))
