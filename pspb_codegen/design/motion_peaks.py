"""Peak torque, torque rate and power a planned motion demands, at any uniform time scaling.

The hip model's inverse dynamics (motion mode, docs/dynamics.md) along a plan
time-scaled by ``s`` (knots × s, derivative ``r`` ÷ sʳ) is, at the same point
``u`` of the unscaled motion,

    τ(u; s)  = I A(u)/s² + m g c sin(P(u) + φ) + b V(u)/s
    τ'(u; s) = I J(u)/s³ + m g c cos(P(u) + φ) V(u)/s + b A(u)/s²
    p(u; s)  = τ(u; s) V(u)/s

so one set of samples of the unscaled P, V, A, J serves every ``s``.  None of
these is a polynomial (the sine), so their peaks are found by a dense pass
and a refinement: :data:`SAMPLES_PER_SEGMENT` samples of every closed
segment (its two ends included, so both one-sided limits at every knot count
where the acceleration, hence the torque, jumps), then every sample that is a
local maximum of the absolute value is refined by a golden-section search
over its two neighbouring sample intervals, evaluated from the segment's
polynomial itself.  See docs/limits.md for how exact that is.

Also here: :func:`peak_bound` and :func:`log_crossing`, the polynomial in 1/s
that bounds each dynamic peak from the exact kinematic ones and where it falls
to a limit (the search's proven upper end, in logs so that no limit
overflows); :func:`acceleration_jump`, the torque's steps at the knots.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..dynamics import HipModel, inverse_dynamics
from ..gait import knot_jumps
from ..kernels import piecewise_peaks
from .planning import Plan

#: Dynamic quantities, in the order :meth:`MotionPeaks.peaks` returns them.
DYNAMIC = ("torque", "torque_rate", "power")
#: Samples of each closed segment in the dense pass (both ends included).
SAMPLES_PER_SEGMENT = 256
#: Golden-section steps per candidate: the bracket of two sample spacings
#: shrinks by 0.618**60 ≈ 3e-13, far below where rounding sets the value.
REFINE_STEPS = 60
_GOLDEN = (math.sqrt(5.0) - 1.0) / 2.0
_RAD = math.pi / 180.0


@dataclass(frozen=True, eq=False)
class MotionPeaks:
    """The unscaled motion of a plan, ready to give its dynamic peaks at any scaling.

    Build with :meth:`of`.  Attributes are read-only arrays.

    Attributes
    ----------
    model : HipModel
    derivatives : ndarray
        ``(4, n_segments, width)``: coefficients of ``d^r P / dτ^r`` (rad, local
        time τ of each segment), ``r = 0..3``.
    tau : ndarray
        ``(n_segments, SAMPLES_PER_SEGMENT)``: local sample times, ends included.
    samples : ndarray
        ``(4, n_segments, SAMPLES_PER_SEGMENT)``: P, V, A, J at ``tau``, rad.
    """

    model: HipModel
    derivatives: np.ndarray
    tau: np.ndarray
    samples: np.ndarray

    @classmethod
    def of(cls, plan: Plan, model: HipModel) -> MotionPeaks:
        """Sample the plan's segments (its own time, ``s = 1``)."""
        derivatives = segment_derivatives(np.asarray(plan.coefficients, dtype=float) * _RAD)
        durations = np.diff(np.asarray(plan.knots, dtype=float))
        tau = np.linspace(0.0, 1.0, SAMPLES_PER_SEGMENT)[None, :] * durations[:, None]
        tau[:, -1] = durations  # the segment's own end: its left limit at the next knot
        segments = np.broadcast_to(np.arange(len(durations))[:, None], tau.shape)
        return cls(model, derivatives, tau, _horner(derivatives, segments, tau))

    def pvaj(self, segments: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """``(4, *tau.shape)``: P, V, A, J (rad) of the given segments at local times ``tau``."""
        return _horner(self.derivatives, segments, tau)

    def values(self, quantity: str, pvaj: np.ndarray, factor: float) -> np.ndarray:
        """``quantity`` at unscaled states ``pvaj`` (``(4, ...)``, rad) on a cycle scaled by
        ``factor``: N·m, N·m/s or W."""
        shape = pvaj.shape[1:]
        scaled = pvaj.reshape(4, -1).T / factor ** np.arange(4.0)
        torque, rate = inverse_dynamics(scaled, self.model)
        if quantity == "torque":
            out = torque
        elif quantity == "torque_rate":
            out = rate
        elif quantity == "power":
            out = torque * scaled[:, 1]
        else:
            raise ValueError(f"unknown dynamic quantity {quantity!r}; known: {DYNAMIC}")
        return out.reshape(shape)

    def peak(self, quantity: str, factor: float = 1.0) -> float:
        """max |quantity| over the cycle scaled by ``factor`` (dense pass + refinement)."""
        size = np.abs(self.values(quantity, self.samples, factor))
        inner = size[:, 1:-1]
        candidates = (inner >= size[:, :-2]) & (inner >= size[:, 2:]) & (inner > 0)
        segment, k = np.nonzero(candidates)
        best = float(size.max())
        if segment.size:
            lo, hi = self.tau[segment, k], self.tau[segment, k + 2]
            best = max(best, float(self._golden(quantity, factor, segment, lo, hi).max()))
        return best

    def peaks(self, factor: float = 1.0) -> tuple[float, float, float]:
        """Peak |torque| (N·m), |torque rate| (N·m/s) and |power| (W) at ``factor``."""
        return tuple(self.peak(q, factor) for q in DYNAMIC)

    def _golden(self, quantity: str, factor: float, segment: np.ndarray, a: np.ndarray,
                b: np.ndarray) -> np.ndarray:
        """Golden-section maxima of |quantity| over ``[a, b]`` of each candidate at once."""
        def size(tau: np.ndarray) -> np.ndarray:
            return np.abs(self.values(quantity, self.pvaj(segment, tau), factor))

        c, d = b - _GOLDEN * (b - a), a + _GOLDEN * (b - a)
        fc, fd = size(c), size(d)
        for _ in range(REFINE_STEPS):
            left = fc >= fd  # a maximum lies in [a, d]
            b = np.where(left, d, b)
            a = np.where(left, a, c)
            x = np.where(left, b - _GOLDEN * (b - a), a + _GOLDEN * (b - a))
            fx = size(x)
            c, fc, d, fd = (np.where(left, x, d), np.where(left, fx, fd),
                            np.where(left, c, x), np.where(left, fc, fx))
        return np.maximum(fc, fd)


def acceleration_jump(plan: Plan) -> float:
    """Largest jump of the acceleration at a knot, deg/s² (the torque steps by ``I`` times
    it, ÷ s²); 0 when it is only rounding (below 1e-9 of the peak acceleration)."""
    jumps = np.abs(knot_jumps(plan.coefficients, plan.knots)[:, 2])
    largest = float(jumps.max()) if jumps.size else 0.0
    peak = float(np.abs(piecewise_peaks(plan.coefficients, plan.knots)[2]).max())
    return largest if largest > 1e-9 * peak else 0.0


def segment_derivatives(coefficients: np.ndarray) -> np.ndarray:
    """``(4, *coefficients.shape)``: coefficients of the derivatives 0..3 of each
    segment polynomial (ascending powers of its local time, zero-padded)."""
    width = coefficients.shape[-1]
    out = np.zeros((4, *coefficients.shape))
    power = np.arange(width, dtype=float)
    for r in range(min(4, width)):  # a degree-d segment has no derivative above d: zeros
        # d^r/dτ^r τ^(j+r) = (j+r)!/j! τ^j
        falling = np.prod([power[r:] - k for k in range(r)], axis=0) if r else 1.0
        out[r, ..., :width - r] = coefficients[..., r:] * falling
    return out


def peak_bound(quantity: str, model: HipModel, velocity: float, acceleration: float,
               jerk: float, gravity: float, cosine: float) -> list[float]:
    """Coefficients of a polynomial in ``x = 1/s`` bounding |quantity| at every scaling ``s``.

    From the peak magnitudes of V, A, J (rad) and the largest ``m g c |sin|`` and
    ``m g c |cos|`` over the angles (N·m); docs/limits.md, *The search*.
    """
    torque = [gravity, model.damping * velocity, model.inertia * acceleration]
    if quantity == "torque":
        return torque
    if quantity == "torque_rate":
        return [0.0, cosine * velocity, model.damping * acceleration, model.inertia * jerk]
    return [0.0, *(c * velocity for c in torque)]  # power: |τ| |V|/s


def log_crossing(bound: list[float], limit: float) -> float:
    """``log s`` where ``Σ bound[k] / s^k`` (non-negative coefficients, ``bound[0] < limit``)
    falls to ``limit``; ``-inf`` if the bound does not depend on ``s``.

    Solved in ``y = log(1/s)`` so that no limit, however large or small, overflows: each
    term ``b_k x^k`` reaches ``limit − b_0`` alone at ``x_k``, so the root lies in
    ``[min x_k / n, min x_k]`` (``n`` terms), where every term is at most ``limit − b_0``.
    """
    terms = [(k, math.log(b)) for k, b in enumerate(bound) if k and b > 0]
    if not terms:
        return -math.inf
    room = math.log(limit - bound[0])
    top = min((room - log_b) / k for k, log_b in terms)
    if len(terms) == 1:
        return -top

    def excess(y: float) -> float:  # Σ b_k e^{k y} / (limit − b_0) − 1, increasing in y
        return sum(math.exp(log_b + k * y - room) for k, log_b in terms) - 1.0

    from scipy.optimize import brentq  # not at import: records imports this module

    # top + 1e-12: rounding in k·top can leave the excess a hair below 0 at top itself
    return -brentq(excess, top - math.log(len(terms)), top + 1e-12, xtol=1e-15, rtol=1e-15)


def sampled_peaks(coefficients: np.ndarray, knots: np.ndarray, model: HipModel,
                  samples: int = SAMPLES_PER_SEGMENT) -> np.ndarray:
    """``(3, S)``: max |torque|, |torque rate|, |power| of ``S`` trajectories at once, over
    ``samples`` points of every closed segment (no refinement: a lower bound of each peak,
    short of it by the curvature between samples).

    ``coefficients`` ``(S, n_segments, width)`` in degrees, ``knots`` ``(S, n_knots)``;
    the trajectories' own time (``s = 1``).
    """
    derivatives = segment_derivatives(np.asarray(coefficients, dtype=float) * _RAD)
    durations = np.diff(np.asarray(knots, dtype=float), axis=1)
    tau = durations[..., None] * np.linspace(0.0, 1.0, samples)  # (S, n_segments, samples)
    pvaj = derivatives[..., -1][..., None] * np.ones_like(tau)
    for j in range(derivatives.shape[-1] - 2, -1, -1):
        pvaj = pvaj * tau + derivatives[..., j][..., None]
    torque, rate = inverse_dynamics(pvaj.reshape(4, -1).T, model)
    power = torque * pvaj.reshape(4, -1)[1]
    peaks = np.abs(np.stack([torque, rate, power])).reshape(3, len(tau), -1)
    return peaks.max(axis=2)


def _horner(derivatives: np.ndarray, segments: np.ndarray, tau: np.ndarray) -> np.ndarray:
    rows = derivatives[:, segments]  # (4, *tau.shape, width)
    out = rows[..., -1].copy()
    for j in range(rows.shape[-1] - 2, -1, -1):
        out = out * tau + rows[..., j]
    return out
