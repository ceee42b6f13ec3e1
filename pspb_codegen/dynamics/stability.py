"""How large an RK4 step the hip simulator may take: stability and step count.

The simulator (:mod:`pspb_codegen.dynamics.hip`) integrates the closed loop of
``docs/dynamics.md`` with the classical explicit RK4.  Linearised about any
angle θ, the closed loop is ``e'' + c e' + k(θ) e = 0`` in the tracking error
``e``, with

* computed torque through the believed model (Î, m̂gĉ, b̂, φ̂)::

      k(θ) = (Î Kp + m g c cos(θ + φ) − m̂gĉ cos(θ + φ̂)) / I
      c    = (Î Kd + b − b̂) / I

* pure PD (torque units)::

      k(θ) = (Kp + m g c cos(θ + φ)) / I
      c    = (Kd + b) / I

* motion mode: nothing is integrated (the motion is prescribed), no bound.

RK4 applied to ``x' = λ x`` multiplies ``x`` by
``R(hλ) = 1 + hλ + (hλ)²/2 + (hλ)³/6 + (hλ)⁴/24`` per step; a step ``h`` is
stable when ``|R(hλ)| ≤ 1`` for both eigenvalues ``λ`` of
``λ² + c λ + k = 0`` at every angle (``cos`` anywhere in [−1, 1]).
:func:`rk4_step_bound` finds the largest such ``h`` for one eigenvalue
exactly (the first root of the polynomial ``|R(s u)|² − 1`` along the
eigenvalue's direction ``u``); :func:`stable_step` takes the smallest over
the eigenvalues of the stiffness range.  Physically unstable modes
(``Re λ > 0``, a gravity torque stronger than the feedback) grow whatever
the step and set no bound.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from itertools import pairwise

import numpy as np

from ..common import SettingError

#: Most RK4 steps one simulated cycle may take (1e-6 s steps over a 1 s cycle: the
#: ``simulate`` command then takes ~4 s and ~470 MB; docs/dynamics.md).
MAX_STEPS = 1_000_000
#: Stiffness values sampled across the range that gravity spans.
_STIFFNESS_SAMPLES = 65


def rk4_step_bound(eigenvalue: complex) -> float:
    """Largest ``h`` with ``|R(s·eigenvalue)| ≤ 1`` for all ``0 < s ≤ h`` (``inf`` for 0).

    For a real negative eigenvalue this is 2.7853/|λ|; on the imaginary axis
    2√2/|λ|.
    """
    size = abs(eigenvalue)
    if size == 0:
        return math.inf
    if eigenvalue.real > 0:
        return math.inf  # grows for any step: a physical instability, not a numerical one
    u = eigenvalue / size
    a = np.array([u**j / math.factorial(j) for j in range(5)])  # R(s u) = sum a_j s^j
    squared = np.convolve(a, np.conj(a)).real  # |R(s u)|^2, ascending powers of s
    squared[0] -= 1.0
    roots = np.roots(squared[1:][::-1])  # the constant term is 0: divide by s
    for s in sorted(r.real for r in roots if abs(r.imag) <= 1e-7 * abs(r) and r.real > 0):
        # The first root beyond which |R| exceeds 1 (double roots at 0 only touch 1).
        if abs(np.polyval(a[::-1], s * (1 + 1e-6))) > 1:
            return s / size
    return math.inf


def closed_loop(mode: str, kp: float, kd: float, model: Sequence[float],
                believed: Sequence[float]) -> tuple[float, float, float]:
    """``(k_min, k_max, c)`` of the linearised closed loop over every angle.

    ``model`` and ``believed`` are ``HipModel.vector()``: ``[I, m g c, b, φ]``.
    """
    inertia, mgc, damping, pitch = model
    b_inertia, b_mgc, b_damping, b_pitch = believed
    if mode == "computed-torque":
        spread = abs(mgc - b_mgc) if pitch == b_pitch else mgc + b_mgc
        centre = b_inertia * kp / inertia
        return (centre - spread / inertia, centre + spread / inertia,
                (b_inertia * kd + damping - b_damping) / inertia)
    return (kp - mgc) / inertia, (kp + mgc) / inertia, (kd + damping) / inertia


def stable_step(mode: str, kp: float, kd: float, model: Sequence[float],
                believed: Sequence[float]) -> float:
    """The largest stable RK4 step of the closed loop, s (``inf`` in motion mode)."""
    if mode == "motion":
        return math.inf
    k_min, k_max, c = closed_loop(mode, kp, kd, model, believed)
    bound = math.inf
    for k in np.linspace(k_min, k_max, _STIFFNESS_SAMPLES):
        for root in np.roots([1.0, c, k]):
            bound = min(bound, rk4_step_bound(complex(root)))
    return bound


def segment_steps(knots: np.ndarray, dt: float) -> np.ndarray:
    """RK4 steps per segment (``ceil(T/dt)``, as ``dynamics.step_times`` takes them)."""
    return np.array([math.ceil((b - a) / dt - 1e-9) for a, b in pairwise(knots)])


def check_steps(knots: np.ndarray, dt: float, stable: float, loop: str) -> None:
    """Refuse a ``--dt`` the simulator cannot use, in one line that gives the usable range.

    Parameters
    ----------
    knots : ndarray
        The trajectory's knots, s.
    dt : float
        The requested largest step, s.
    stable : float
        :func:`stable_step` of the closed loop.
    loop : str
        The closed loop in words, for the message (mode and gains).

    Raises
    ------
    SettingError
        For a non-finite or non-positive ``dt``, one longer than the shortest
        segment, one that takes more than :data:`MAX_STEPS` steps, or one
        whose steps exceed the stability bound.
    """
    if not (math.isfinite(dt) and dt > 0):
        raise SettingError(f"--dt must be a positive number of seconds, got {dt:g}")
    durations = np.diff(knots)
    cycle, shortest = float(knots[-1] - knots[0]), float(durations.min())
    smallest = cycle / (MAX_STEPS - len(durations))  # then sum(ceil(T/dt)) <= MAX_STEPS
    largest = min(shortest, stable)
    if smallest > largest:
        raise SettingError(
            f"{loop} needs RK4 steps of at most {stable:.3g} s to be stable, more than "
            f"{MAX_STEPS:,} steps over the {cycle:.3g} s cycle: lower --kp/--kd")
    usable = f"choose --dt from {smallest:.3g} s to {largest:.3g} s"
    if dt > shortest:
        raise SettingError(f"--dt {dt:g} s is larger than the shortest segment "
                           f"({shortest:.6g} s): {usable}")
    steps = segment_steps(knots, dt)
    if steps.sum() > MAX_STEPS:
        raise SettingError(f"--dt {dt:g} s would take {int(steps.sum()):,} RK4 steps over the "
                           f"{cycle:.3g} s cycle (at most {MAX_STEPS:,}): {usable}")
    used = float((durations / steps).max())
    if used > stable:
        raise SettingError(
            f"--dt {dt:g} s gives RK4 steps of up to {used:.3g} s, beyond the stability bound "
            f"of {loop}, {stable:.3g} s: the largest stable --dt is {stable:.3g} s")


def check_run(knots: np.ndarray, dt: float, mode: str, kp: float, kd: float,
              model: Sequence[float], believed: Sequence[float],
              initial_error_deg: Sequence[float] = (0.0, 0.0)) -> None:
    """Everything :func:`~pspb_codegen.dynamics.hip.simulate` checks before it integrates.

    ``kp``, ``kd`` are the gains in force (``Controller.gains``); ``model``
    and ``believed`` are ``HipModel.vector()``.

    Raises
    ------
    SettingError
        For an initial error that is not finite or beyond ±180°, an initial
        error in motion mode (the motion is prescribed), or a ``dt`` that
        :func:`check_steps` refuses.
    """
    angle, velocity = initial_error_deg
    if not (math.isfinite(angle) and abs(angle) <= 180 and math.isfinite(velocity)):
        raise SettingError(f"--initial-error must be within ±180°, got {angle:g}° "
                           f"(velocity {velocity:g} deg/s)")
    if mode == "motion" and (angle or velocity):
        raise SettingError("--initial-error is not used by --mode motion (the motion is "
                           "prescribed)")
    check_steps(knots, dt, stable_step(mode, kp, kd, model, believed),
                f"--mode {mode} with --kp {kp:.3g} --kd {kd:.3g}")
