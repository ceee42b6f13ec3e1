"""A gait of several joints: hip, knee and ankle planned in sync, fitted, held within limits.

Every joint follows its own mean curve (from a recording's strides) with its own
table, but the joints share one gait: the cycle's start, toe-off and end are
the same knots for all of them (the events of the recording), and only the
via points between those knots are a joint's own.  A gait repeats, so each
joint's reference is a periodic Fourier model (no drift) and its fit ties the
cycle's end states to its start's (:mod:`.periodic`): walked again, no joint
jumps in P, V, A or J at heel strike.

Limits are per joint (``--max-velocity hip=… knee=…``) and the gait is
time-scaled as a whole, so it stays in sync: the shortest common cycle is the
longest of the joints' shortest ones, read off the exact peaks
(a peak of derivative ``r`` scales as ``1/sʳ``), and the joint that sets it
is the binding one.  With the leg model (:mod:`.leg_plan`) the joints'
torque, torque rate and power join the limits: they do not scale as powers of
``s`` (gravity does not scale), and their shortest cycle comes from the time
scaling of the torque's motion and static parts, sample by sample.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass

import numpy as np

from ..common import SettingError
from ..gait import FourierReference, Stride, gait_plan
from .fitting import DEFAULT_MIN_SEGMENT, FitResult, fit_plan
from .leg_plan import LEG_LIMITED, LEG_UNITS, GaitDynamics, dynamic_need
from .limits import KINEMATIC, LIMIT_UNITS, kinematic_peaks, limit_option
from .planning import Plan, Reference, TableChoice, make_plan

#: Harmonics of each joint's periodic reference: the knee's and ankle's mean
#: curves have sharper turns than the hip's (8 leaves 0.3° of the knee unmodelled).
GAIT_HARMONICS = 12


@dataclass(frozen=True, eq=False)
class JointCurve:
    """One joint's mean curve over the gait cycle, with the spread of the strides.

    Attributes
    ----------
    mean_deg : ndarray (n,)
        At ``n`` evenly spaced points from 0 % to 100 % of the cycle.
    sd_deg : ndarray (n,) or None
        Standard deviation across strides; None for one stride.
    """

    mean_deg: np.ndarray
    sd_deg: np.ndarray | None = None


@dataclass(frozen=True, eq=False)
class JointPlan:
    """One joint of a gait: its paper-knot plan and, with a fit, the fitted one.

    Attributes
    ----------
    joint : str
    curve : JointCurve
    planned : Plan
        The table on the gait's knots (via points at 20 % and 80 % of each
        phase), every input read off the periodic reference.
    fit : FitResult or None
    """

    joint: str
    curve: JointCurve
    planned: Plan
    fit: FitResult | None = None

    @property
    def plan(self) -> Plan:
        """The plan the gait uses: the fitted one when there is one."""
        return self.fit.fitted if self.fit is not None else self.planned

    @property
    def grid(self) -> np.ndarray:
        """The mean curve's sample times, s."""
        return np.linspace(0.0, self.planned.cycle_duration, len(self.curve.mean_deg))


@dataclass(frozen=True, eq=False)
class GaitPlan:
    """Several joints planned on one gait.

    Attributes
    ----------
    cycle_s : float
        The gait cycle (mean stride duration), s.
    toe_off : float
        Toe-off as a fraction of the cycle (mean over the strides).
    joints : mapping of str to JointPlan
        In the order given.
    """

    cycle_s: float
    toe_off: float
    joints: Mapping[str, JointPlan]

    @property
    def shared_knots(self) -> np.ndarray:
        """The knots every joint has: the cycle's start, toe-off and end, s (a joint whose
        table has n segments per phase has n - 1 via points of its own in each phase)."""
        return np.array([0.0, self.toe_off * self.cycle_s, self.cycle_s])

    def c_sources(self, name: str = "gait", source: str = "") -> dict[str, str]:
        """The gait's plan as one C99 header and source for a controller
        (:func:`pspb_codegen.compiler.render_gait_c`): ``{"NAME.h": ..., "NAME.c": ...}``."""
        from ..compiler import render_gait_c

        return render_gait_c(name, [(joint, p.plan.knots, p.plan.coefficients)
                                    for joint, p in self.joints.items()], source=source)


def joint_reference(joint: str, curve: JointCurve, cycle_s: float, toe_off: float,
                    source: str, harmonics: int = GAIT_HARMONICS) -> Reference:
    """A joint's mean curve as a periodic reference on the gait's timing."""
    mean = np.asarray(curve.mean_deg, dtype=float)
    if mean.ndim != 1 or len(mean) < 2 * harmonics + 2 or not np.isfinite(mean).all():
        raise SettingError(f"{source}: the {joint}'s mean curve must be {2 * harmonics + 2} or "
                           f"more finite samples over the cycle, got {mean.shape}")
    time = np.linspace(0.0, cycle_s, len(mean))
    stride = Stride(name=f"{joint} mean", time=time, angle=mean, toe_off=toe_off, source=source)
    model = FourierReference.fit(stride, harmonics, periodic=True)
    return Reference(stride, model, "data", toe_off, gait_plan(cycle_s, toe_off))


def plan_gait(curves: Mapping[str, JointCurve], cycle_s: float, toe_off: float,
              tables: Mapping[str, TableChoice], *, source: str, fit: bool = False,
              seed: int = 0, min_segment: float = DEFAULT_MIN_SEGMENT,
              progress: Callable[[str], None] | None = None) -> GaitPlan:
    """Plan (and with ``fit``, fit) every joint on the gait's shared events.

    Parameters
    ----------
    curves : mapping of joint name to JointCurve
    cycle_s, toe_off : float
        The gait's cycle (s) and toe-off fraction: the knots all joints share.
    tables : mapping of joint name to TableChoice
        Each joint's table and kernel; every joint of ``curves`` needs one.
    source : str
        Where the curves come from (the recording), for messages and records.
    fit : bool
        Fit each joint's via-point times and free derivatives (events fixed),
        periodic.
    """
    missing = [j for j in curves if j not in tables]
    if missing:
        raise SettingError(f"no table for joint(s) {', '.join(missing)}")
    joints = {}
    for joint, curve in curves.items():
        reference = joint_reference(joint, curve, cycle_s, toe_off, source)
        planned = make_plan(reference, tables[joint].table, tables[joint].kernel)
        fitted = None
        if fit:
            if progress:
                progress(f"{joint}: fitting {planned.name}")
            fitted = fit_plan(planned, seed=seed, min_segment=min_segment, periodic=True)
        joints[joint] = JointPlan(joint, curve, planned, fitted)
    return GaitPlan(float(cycle_s), float(toe_off), joints)


@dataclass(frozen=True)
class GaitLimits:
    """The shortest common cycle of a gait under per-joint limits.

    Attributes
    ----------
    limits : mapping of joint to mapping of quantity to float
        As given: ``{"hip": {"velocity": 250.0, "torque": 60.0}, ...}`` (deg/s,
        deg/s², deg/s³, N·m, N·m/s, W).
    planned_peaks : mapping of joint to mapping of quantity to float
        Peak magnitudes of V, A, J on the planned cycle (exact).
    factors : mapping of joint to float
        Each joint's own shortest cycle ÷ the planned cycle.
    binding : mapping of joint to str
        The quantity that binds each joint.
    factor : float
        The gait's: the largest of ``factors`` (all joints scaled together).
    binding_joint : str
    planned_cycle_s : float
    dynamics : GaitDynamics or None
        The leg's torques along the plan, when the limits hold torque, torque
        rate or power (or the gait was given a leg model).
    """

    limits: Mapping[str, Mapping[str, float]]
    planned_peaks: Mapping[str, Mapping[str, float]]
    factors: Mapping[str, float]
    binding: Mapping[str, str]
    factor: float
    binding_joint: str
    planned_cycle_s: float
    dynamics: GaitDynamics | None = None

    @property
    def shortest_cycle_s(self) -> float:
        return self.factor * self.planned_cycle_s

    def peaks_at(self, factor: float) -> dict[str, dict[str, float]]:
        """Each joint's peaks on the cycle ``factor`` × the planned one: V, A, J by their
        ``1/sʳ`` scaling, and with the leg model torque, torque rate and power."""
        dynamic = self.dynamics.peaks(factor) if self.dynamics is not None else {}
        return {joint: {**{q: value / factor ** KINEMATIC[q] for q, value in peaks.items()},
                        **dynamic.get(joint, {})}
                for joint, peaks in self.planned_peaks.items()}


def gait_limits(gait: GaitPlan, limits: Mapping[str, Mapping[str, float]],
                dynamics: GaitDynamics | None = None) -> GaitLimits:
    """The shortest common cycle under per-joint limits.

    Parameters
    ----------
    gait : GaitPlan
    limits : mapping of joint to mapping of quantity to float
        Velocity, acceleration, jerk (deg/s, deg/s², deg/s³) and, with
        ``dynamics``, torque, torque rate, power (N·m, N·m/s, W).
    dynamics : GaitDynamics, optional
        The leg's torques along ``gait`` (:func:`~.leg_plan.gait_dynamics`).

    Raises
    ------
    SettingError
        A limit for a joint the gait does not have, an unknown quantity, a
        value that is not a positive finite number, a torque, torque-rate or
        power limit without ``dynamics``, a torque limit below the joint's
        static torque, a limit whose shortest cycle is absurd.
    """
    _check_given(gait, limits, dynamics)
    peaks, factors, binding = {}, {}, {}
    for joint, plan in ((j, p.plan) for j, p in gait.joints.items()):
        exact = np.abs(kinematic_peaks(plan)).max(axis=1)
        peaks[joint] = {q: float(exact[r]) for q, r in KINEMATIC.items()}
        given = limits.get(joint, {})
        if given:
            need = {}
            for q, value in given.items():
                if q in KINEMATIC:
                    need[q] = (peaks[joint][q] / value) ** (1.0 / KINEMATIC[q])
                    _check_range(joint, q, value, need[q], peaks[joint][q], gait.cycle_s)
                else:
                    need[q] = dynamic_need(dynamics, joint, q, value)
                    _check_dynamic_range(joint, q, value, need[q], gait.cycle_s)
            binding[joint] = max(need, key=need.get)
            factors[joint] = need[binding[joint]]
    joint = max(factors, key=factors.get)
    return GaitLimits({j: dict(g) for j, g in limits.items() if g}, peaks, factors, binding,
                      factors[joint], joint, gait.cycle_s, dynamics)


def _check_given(gait: GaitPlan, limits: Mapping[str, Mapping[str, float]],
                 dynamics: GaitDynamics | None) -> None:
    """Refuse, in one line, a limit the gait cannot take (before any search)."""
    for joint, given in limits.items():
        if joint not in gait.joints:
            raise SettingError(f"limit for joint {joint!r}, which the gait does not have "
                               f"(joints: {', '.join(gait.joints)})")
        for quantity, value in given.items():
            if quantity not in (*KINEMATIC, *LEG_LIMITED):
                raise SettingError(f"a gait's limits are {', '.join((*KINEMATIC, *LEG_LIMITED))}; "
                                   f"got {quantity}")
            if not (np.isfinite(value) and value > 0):
                raise SettingError(f"{limit_option(quantity)} {joint}={value}: a limit must be a "
                                   f"positive finite number ({_unit(quantity)})")
            if quantity in LEG_LIMITED and dynamics is None:
                raise SettingError(f"a gait's limits are {', '.join(KINEMATIC)}; "
                                   f"{limit_option(quantity)} {joint}=… needs the leg's "
                                   "model (the body mass: --mass KG)")
    if not any(limits.values()):
        raise SettingError("no limit given")


def _unit(quantity: str) -> str:
    return LIMIT_UNITS[quantity] if quantity in KINEMATIC else LEG_UNITS[quantity]


#: A limit is taken when its shortest cycle is this many times the planned one, or more …
SHORTEST_FACTOR = 1e-3
#: … and at most this many (as ``limits`` takes them).
LONGEST_FACTOR = 1e3


def _check_range(joint: str, quantity: str, value: float, factor: float, peak: float,
                 cycle_s: float) -> None:
    """Refuse a limit whose shortest cycle is absurd, giving the cycle and the sane range."""
    if SHORTEST_FACTOR <= factor <= LONGEST_FACTOR:
        return
    r = KINEMATIC[quantity]
    low, high = peak / LONGEST_FACTOR ** r, peak / SHORTEST_FACTOR ** r
    raise SettingError(
        f"{limit_option(quantity)} {joint}={value:g} {LIMIT_UNITS[quantity]} is out of range: "
        f"the shortest cycle it allows is {factor * cycle_s:.4g} s (the planned cycle is "
        f"{cycle_s:.4g} s); limits are taken when their shortest cycle is "
        f"{SHORTEST_FACTOR:g}–{LONGEST_FACTOR:g} × the planned one (for the {joint}, "
        f"{limit_option(quantity)} {low:.4g} to {high:.4g} {LIMIT_UNITS[quantity]})")


def _check_dynamic_range(joint: str, quantity: str, value: float, factor: float,
                         cycle_s: float) -> None:
    """Refuse a torque, torque-rate or power limit whose shortest cycle is absurd."""
    if SHORTEST_FACTOR <= factor <= LONGEST_FACTOR:
        return
    raise SettingError(
        f"{limit_option(quantity)} {joint}={value:g} {LEG_UNITS[quantity]} is out of "
        f"range: the shortest cycle it allows is {factor * cycle_s:.4g} s (the planned cycle "
        f"is {cycle_s:.4g} s); limits are taken when their shortest cycle is "
        f"{SHORTEST_FACTOR:g}–{LONGEST_FACTOR:g} × the planned one")
