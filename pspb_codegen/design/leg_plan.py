"""The leg along a gait plan: each joint's torque, torque rate and power, and how they scale.

A :class:`~.joints.GaitPlan` gives the hip, knee and ankle angles over one
cycle (P, V, A, J of each joint's plan).  The leg model
(:class:`~pspb_codegen.dynamics.LegModel`, thigh–shank–foot hanging from the
hip joint) turns them into joint torques by its inverse dynamics.  The plan
has no pelvis path, so the hip joint is **fixed** (no base motion): in swing
the leg moves under gravity alone, and in stance, when a recording gives its
force plate, the recorded load on the foot (time-normalised to the plan's
cycle, :class:`StanceLoad`) acts on the plan's foot: the recorded force and
its moment about the ankle.  The pelvis is upright.

The cycle is time-scaled as a whole by ``s`` (knots × s, the gait's limits):
the motion's part of the torque, ``D = M(q) q̈ + C(q, q̇)``, scales as
``1/s²`` and the static part ``S = τ(q, 0, 0)`` (gravity and the load) does
not, so at a sample of the planned cycle

    τ(s) = D/s² + S,   τ̇(s) = Ḋ/s³ + Ṡ/s,   P(s) = τ(s) q̇/s = D q̇/s³ + S q̇/s.

:func:`dynamic_need` reads the shortest ``s`` at which a limit holds for that
cycle and every slower one off these forms sample by sample (the torque in
closed form; the torque rate and power, ``|a u³ + b u|`` with ``u = 1/s``, by
a bracketed bisection on the monotone branch that first reaches the limit).
A torque limit below the static torque ``max |S|`` is met by no cycle
(:class:`~pspb_codegen.common.SettingError`).  Peaks are sampled:
:data:`DYNAMICS_SAMPLES` points over the cycle and both sides of every knot of
every joint (where the acceleration, and so the torque, may step).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from ..common import SettingError
from ..dynamics import LegModel, leg_inverse_dynamics, leg_joint_positions
from .recorded_load import StanceLoad

#: The leg's joints, in the order of its coordinates q.
LEG_JOINTS = ("hip", "knee", "ankle")
#: Limited quantities of the leg's joints and their units.
LEG_LIMITED = ("torque", "torque_rate", "power")
LEG_UNITS = {"torque": "N·m", "torque_rate": "N·m/s", "power": "W"}
#: Evenly spaced samples of the cycle at which torques are evaluated (plus both
#: sides of every knot).
DYNAMICS_SAMPLES = 1001
#: Time step of the central differences that give the torque rates along the path, s.
RATE_STEP = 1e-5
#: Bisection steps of :func:`first_crossing` (each halves a bracket; 200 reach rounding).
_BISECTIONS = 200
_RAD = math.pi / 180.0


@dataclass(frozen=True, eq=False)
class GaitDynamics:
    """The leg's joint torques along a gait's plan, on its planned cycle.

    Arrays are ``(n, 3)`` in the order hip, knee, ankle (``(n,)`` for ``t``);
    SI units (rad, N·m, W).  ``torque = motion + static``.

    Attributes
    ----------
    model : LegModel
    cycle_s : float
    t : ndarray (n,)
        Sample times, s: evenly spaced plus both sides of every knot (a time on a
        knot belongs to its right segment; its left side is one ulp earlier).
    q, qd, qdd : ndarray (n, 3)
    motion, motion_rate : ndarray (n, 3)
        ``D = M q̈ + C`` (scales as 1/s²) and its rate along the path.
    static, static_rate : ndarray (n, 3)
        ``S = τ(q, 0, 0)``: gravity and the load, and its rate along the path.
    toe_off_s : float
        Stance is ``t < toe_off_s``, swing the rest.
    load : StanceLoad or None
        The foot's load; without it the stance samples are the leg's in the air,
        which no real stance is, so peaks, work and limits take the swing only.
    """

    model: LegModel
    cycle_s: float
    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    motion: np.ndarray
    motion_rate: np.ndarray
    static: np.ndarray
    static_rate: np.ndarray
    toe_off_s: float
    load: StanceLoad | None = None

    def phase(self, name: str | None = None) -> np.ndarray:
        """The samples of ``stance``, ``swing``, or (None) those the limits take: every
        one with a load, the swing's without."""
        if name is None:
            name = "cycle" if self.load is not None else "swing"
        masks = {"stance": self.t < self.toe_off_s, "swing": self.t >= self.toe_off_s,
                 "cycle": np.ones(len(self.t), dtype=bool)}
        return masks[name]

    @property
    def torque(self) -> np.ndarray:
        return self.motion + self.static

    @property
    def torque_rate(self) -> np.ndarray:
        return self.motion_rate + self.static_rate

    @property
    def power(self) -> np.ndarray:
        return self.torque * self.qd

    def scaled(self, quantity: str, factor: float) -> np.ndarray:
        """``(n, 3)``: a quantity on the cycle ``factor`` × the planned one, at the same
        fractions of the cycle."""
        u = 1.0 / factor
        a, b = self.scaling_terms(quantity)
        return a * u**2 + b if quantity == "torque" else a * u**3 + b * u

    def scaling_terms(self, quantity: str) -> tuple[np.ndarray, np.ndarray]:
        """``(a, b)`` of the quantity's time scaling: torque ``a u² + b``, torque rate
        and power ``a u³ + b u``, with ``u = 1/s``."""
        if quantity == "torque":
            return self.motion, self.static
        if quantity == "torque_rate":
            return self.motion_rate, self.static_rate
        if quantity == "power":
            return self.motion * self.qd, self.static * self.qd
        raise SettingError(f"the leg's limited quantities are {', '.join(LEG_LIMITED)}; "
                           f"got {quantity}")

    def peaks(self, factor: float = 1.0, phase: str | None = None
              ) -> dict[str, dict[str, float]]:
        """Each joint's peak |torque|, |torque rate| and |power| on the cycle ``factor`` ×
        the planned one (sampled), over ``phase`` (:meth:`phase`)."""
        mask = self.phase(phase)
        values = {q: np.abs(self.scaled(q, factor)[mask]).max(axis=0) for q in LEG_LIMITED}
        return {joint: {q: float(values[q][i]) for q in LEG_LIMITED}
                for i, joint in enumerate(LEG_JOINTS)}

    def static_peaks(self) -> dict[str, float]:
        """Each joint's largest |static torque| over the samples the limits take: no cycle,
        however slow, needs less."""
        peak = np.abs(self.static[self.phase()]).max(axis=0)
        return {joint: float(peak[i]) for i, joint in enumerate(LEG_JOINTS)}

    def work(self, phase: str | None = None) -> dict[str, dict[str, float]]:
        """Each joint's positive, negative and net work over ``phase`` of the planned
        cycle, J (trapezoid on the samples)."""
        mask = self.phase(phase)
        out = {}
        for i, joint in enumerate(LEG_JOINTS):
            p = self.power[mask, i]
            dt = np.diff(self.t[mask])
            pos, neg = np.maximum(p, 0.0), np.minimum(p, 0.0)
            out[joint] = {"positive_J": float(np.sum(0.5 * (pos[1:] + pos[:-1]) * dt)),
                          "negative_J": float(np.sum(0.5 * (neg[1:] + neg[:-1]) * dt)),
                          "net_J": float(np.sum(0.5 * (p[1:] + p[:-1]) * dt))}
        return out


def sample_times(plans, cycle_s: float, samples: int = DYNAMICS_SAMPLES) -> np.ndarray:
    """Evenly spaced times over the cycle and both sides of every plan's interior knots."""
    knots = np.unique(np.concatenate([np.asarray(p.knots, float)[1:-1] for p in plans]))
    t = np.concatenate([np.linspace(0.0, cycle_s, samples), knots,
                        np.nextafter(knots, -np.inf)])
    return np.unique(t)


def joint_states(plans, t: np.ndarray) -> np.ndarray:
    """``(4, n, 3)``: P, V, A, J of the joints (rad) at ``t``, from each plan's degrees."""
    return np.stack([np.asarray(p.evaluate(t), float) for p in plans], axis=2) \
        .transpose(1, 0, 2) * _RAD


def gait_dynamics(plans: Mapping[str, object], model: LegModel, cycle_s: float,
                  toe_off_s: float, *, load: StanceLoad | None = None,
                  samples: int = DYNAMICS_SAMPLES) -> GaitDynamics:
    """The leg's torques along the plans of its three joints (hip fixed).

    Parameters
    ----------
    plans : mapping of joint to plan
        ``hip``, ``knee`` and ``ankle``, each with ``evaluate(t)`` (``(n, 4)``:
        P, V, A, J in degrees) and ``knots`` (s) on the same cycle.
    model : LegModel
    cycle_s, toe_off_s : float
        The cycle and its toe-off, s.
    load : StanceLoad, optional
        The foot's load over the cycle; None: no load (swing all the way).

    Raises
    ------
    SettingError
        A joint of the leg without a plan.
    """
    missing = [j for j in LEG_JOINTS if j not in plans]
    if missing:
        raise SettingError(f"the leg's torques need a plan of the hip, knee and ankle; "
                           f"{', '.join(missing)} not planned")
    ordered = [plans[j] for j in LEG_JOINTS]
    t = sample_times(ordered, cycle_s, samples)
    q, qd, qdd, qddd = joint_states(ordered, t)
    forces = None if load is None else load.load(t / cycle_s, _ankle(model, q))
    zero = np.zeros_like(q)
    static = leg_inverse_dynamics(model, q, zero, zero, load=forces)
    motion = leg_inverse_dynamics(model, q, qd, qdd, load=forces) - static
    # Rates along the path by central differences of the (smooth) dynamics along the
    # plan's own Taylor step: d/dt of D(q, q̇, q̈) is ∂D/∂q q̇ + ∂D/∂q̇ q̈ + M q⃛.
    h = RATE_STEP
    ahead = [np.asarray(x) for x in (q + h * qd, qd + h * qdd, qdd + h * qddd)]
    behind = [np.asarray(x) for x in (q - h * qd, qd - h * qdd, qdd - h * qddd)]
    motion_rate = (_motion(model, *ahead) - _motion(model, *behind)) / (2 * h)
    if forces is None:
        static_ahead = leg_inverse_dynamics(model, ahead[0], zero, zero)
        static_behind = leg_inverse_dynamics(model, behind[0], zero, zero)
    else:
        static_ahead = leg_inverse_dynamics(
            model, ahead[0], zero, zero, load=load.load((t + h) / cycle_s,
                                                        _ankle(model, ahead[0])))
        static_behind = leg_inverse_dynamics(
            model, behind[0], zero, zero, load=load.load((t - h) / cycle_s,
                                                         _ankle(model, behind[0])))
    static_rate = (static_ahead - static_behind) / (2 * h)
    return GaitDynamics(model, float(cycle_s), t, q, qd, qdd, motion, motion_rate, static,
                        static_rate, float(toe_off_s), load)


def _ankle(model: LegModel, q: np.ndarray) -> np.ndarray:
    """The ankle relative to the hip joint centre, pelvis upright (the plan has no pelvis)."""
    return leg_joint_positions(model, q)["ankle"]


def _motion(model: LegModel, q, qd, qdd) -> np.ndarray:
    """``M(q) q̈ + C(q, q̇)``: the torque less its static part (the load cancels)."""
    zero = np.zeros_like(q)
    return leg_inverse_dynamics(model, q, qd, qdd) - leg_inverse_dynamics(model, q, zero, zero)


def dynamic_need(dynamics: GaitDynamics, joint: str, quantity: str, limit: float) -> float:
    """The shortest cycle ÷ the planned one at which ``|quantity|`` of ``joint`` stays
    within ``limit`` on that cycle and every slower one (0 when it never binds).

    Raises
    ------
    SettingError
        A torque limit below the joint's static torque (gravity and the load),
        which no cycle meets.
    """
    i, mask = LEG_JOINTS.index(joint), dynamics.phase()
    t = dynamics.t[mask]
    a, b = (x[mask, i] for x in dynamics.scaling_terms(quantity))
    if quantity == "torque":
        static = float(np.abs(b).max())
        if static > limit:
            k = int(np.abs(b).argmax())
            raise SettingError(
                f"--max-torque {joint}={limit:g} N·m is below the {joint}'s static torque "
                f"{static:.4g} N·m (gravity{' and the recorded load' if dynamics.load else ''}"
                f" at {100 * t[k] / dynamics.cycle_s:.0f} % of the cycle): no cycle, "
                "however slow, meets it")
        moving = np.abs(a) > 0
        if not moving.any():
            return 0.0
        # |a u² + b| ≤ L on [0, u*] and linear in u²: u*² = (L − sign(a) b) / |a|.
        u2 = (limit - np.sign(a[moving]) * b[moving]) / np.abs(a[moving])
        return float(1.0 / math.sqrt(u2.min()))
    u = first_crossing(a, b, limit)
    return float(1.0 / u.min()) if np.isfinite(u).any() else 0.0


def first_crossing(a: np.ndarray, b: np.ndarray, limit: float) -> np.ndarray:
    """Per sample, the smallest ``u > 0`` with ``|a u³ + b u| = limit`` (inf: none).

    ``g(u) = a u³ + b u`` starts at 0.  With ``a`` and ``b`` of one sign ``|g|``
    rises monotonically; with opposite signs it rises to ``(2/3)|b| u_e`` at
    ``u_e = √(−b / 3a)``, falls to 0 at ``u_0 = √(−b/a)`` and then rises for
    good.  The first crossing is on the first of those monotone branches that
    reaches the limit, found by bisection on a bracket where ``|g|`` goes from
    below to above it.
    """
    a, b = np.asarray(a, float), np.asarray(b, float)
    lo, hi = np.zeros_like(a), np.full_like(a, np.inf)
    big_a, big_b = np.abs(a) > 0, np.abs(b) > 0
    same = (np.sign(a) * np.sign(b) >= 0)
    with np.errstate(divide="ignore", invalid="ignore"):
        # One sign (or one term): |g| ≥ |a| u³ and ≥ |b| u, so the crossing is below both.
        hi_same = np.minimum(np.where(big_a, np.cbrt(limit / np.abs(a)), np.inf),
                             np.where(big_b, limit / np.abs(b), np.inf))
        u_e = np.sqrt(np.where(same, 0.0, -b / (3 * a)))
        u_0 = math.sqrt(3.0) * u_e
        hump = (2.0 / 3.0) * np.abs(b) * u_e
        # Beyond 2 u_0, |g| ≥ (3/4)|a| u³.
        hi_far = np.maximum(2 * u_0, np.cbrt(4 * limit / (3 * np.abs(a))))
    early = ~same & (hump >= limit)
    far = ~same & ~early
    hi = np.where(same, hi_same, np.where(early, u_e, hi_far))
    lo = np.where(far, u_0, lo)
    hi = np.where(np.isfinite(hi), hi, np.inf)
    found = np.isfinite(hi)
    lo, hi = lo[found], hi[found]
    aa, bb = a[found], b[found]
    for _ in range(_BISECTIONS):
        mid = 0.5 * (lo + hi)
        over = np.abs(aa * mid**3 + bb * mid) >= limit
        hi, lo = np.where(over, mid, hi), np.where(over, lo, mid)
    out = np.full_like(a, np.inf)
    out[found] = hi
    return out
