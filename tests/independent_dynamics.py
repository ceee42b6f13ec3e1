"""Independent expected values for the hip dynamics (docs/dynamics.md).

The equation, the model parameters (the paper's Table VII, Winter's radius
of gyration) and the default gains are written here as literals from
docs/dynamics.md, never read from the product.  SciPy's ``solve_ivp``
(DOP853, rtol 1e-12) integrates each segment of the trajectory on its own,
so the desired acceleration never jumps inside an integration, and carries
the two integrals the summary needs (∫τ² dt and ∫max(τθ', 0) dt) as extra
state components.  Nothing here imports ``pspb_codegen``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pytest
from independent import Piecewise, scores
from scipy.integrate import solve_ivp

RAD = math.pi / 180
THIGH_MASS, THIGH_LENGTH, THIGH_COM, GYRATION = 15.961, 0.5287, 0.3183, 0.323
GRAVITY = 9.81
INERTIA = THIGH_MASS * ((GYRATION * THIGH_LENGTH) ** 2 + THIGH_COM**2)  # 2.083 kg·m²
MGC = THIGH_MASS * GRAVITY * THIGH_COM
#: Default gains, docs/dynamics.md "Control": computed torque in 1/s², 1/s ...
CT_KP, CT_KD = 400.0, 40.0
#: ... and pure PD in N·m/rad, N·m·s/rad (the same bandwidth).
PD_KP, PD_KD = 400.0 * INERTIA, 40.0 * INERTIA


@dataclass(frozen=True)
class Case:
    """One simulation: mode, model and controller settings, initial error."""

    mode: str = "computed-torque"  # or "pd", "motion"
    damping: float = 0.0  # N·m·s/rad
    pitch_deg: float = 0.0
    mismatch: float = 0.0  # believed thigh mass (1 + mismatch) m
    angle_error_deg: float = 0.0
    velocity_error_deg: float = 0.0
    dt: float = 1e-4
    kp: float | None = None
    kd: float | None = None

    def gains(self) -> tuple[float, float]:
        kp, kd = (PD_KP, PD_KD) if self.mode == "pd" else (CT_KP, CT_KD)
        return (kp if self.kp is None else self.kp), (kd if self.kd is None else self.kd)


def _control(case: Case, x, w, p, v, a, j):
    """Torque, acceleration and torque rate at state (x, w); desired p..j in rad."""
    phi = case.pitch_deg * RAD
    kp, kd = case.gains()
    scale = 1.0 + case.mismatch
    if case.mode == "motion":
        x, w = p, v
        tau = INERTIA * a + MGC * math.sin(p + phi) + case.damping * v
        return tau, a, INERTIA * j + MGC * math.cos(p + phi) * v + case.damping * a, x, w
    if case.mode == "pd":
        tau = kp * (p - x) + kd * (v - w)
    else:
        tau = (scale * INERTIA * (a + kd * (v - w) + kp * (p - x))
               + scale * MGC * math.sin(x + phi) + case.damping * w)
    acc = (tau - MGC * math.sin(x + phi) - case.damping * w) / INERTIA
    if case.mode == "pd":
        rate = kp * (v - w) + kd * (a - acc)
    else:
        rate = (scale * INERTIA * (j + kd * (a - acc) + kp * (v - w))
                + scale * MGC * math.cos(x + phi) * w + case.damping * acc)
    return tau, acc, rate, x, w


def step_grid(a: float, b: float, dt: float) -> np.ndarray:
    """A segment split into ⌈T/dt⌉ equal steps (docs/dynamics.md, Integrator)."""
    n = math.ceil((b - a) / dt - 1e-9)
    t = a + (b - a) * np.arange(n + 1) / n
    t[-1] = b
    return t


@dataclass(frozen=True)
class Expected:
    summary: dict
    grid_t: np.ndarray
    grid_desired: np.ndarray  # deg
    grid_angle: np.ndarray  # deg
    grid_torque: np.ndarray
    grid_pva: np.ndarray  # (101, 3) simulated P, V, A in deg
    end_state: np.ndarray  # rad, rad/s


def expected(trajectory: Piecewise, case: Case, grid_samples: int = 101) -> Expected:
    """Integrate the case along ``trajectory`` (deg) and summarise it."""
    knots = trajectory.knots
    state = np.array([trajectory(knots[0])[0] * RAD + case.angle_error_deg * RAD,
                      trajectory(knots[0], 1)[0] * RAD + case.velocity_error_deg * RAD, 0, 0])
    grid_t = np.linspace(knots[0], knots[-1], grid_samples)
    grid_segment = trajectory.segment(grid_t)
    torques, rates, errors, grid_rows = [], [], [], {}
    for i in range(len(knots) - 1):
        c = [np.asarray(trajectory.coeffs[i]) * RAD]
        for _ in range(3):
            c.append(np.polynomial.polynomial.polyder(c[-1]))

        def desired(t, i=i, c=c):
            tau = t - knots[i]
            return [float(np.polynomial.polynomial.polyval(tau, ck)) for ck in c]

        def rhs(t, y, desired=desired):
            tau, acc, _, _, w = _control(case, y[0], y[1], *desired(t))
            power = tau * w
            return [w, acc, tau * tau, power if power > 0 else 0.0]

        sol = solve_ivp(rhs, (knots[i], knots[i + 1]), state, method="DOP853", rtol=1e-12,
                        atol=1e-12, dense_output=True)
        state = sol.y[:, -1]
        t = step_grid(knots[i], knots[i + 1], case.dt)
        for k, (tk, yk) in enumerate(zip(t, sol.sol(t).T, strict=True)):
            tau, _, rate, x, _ = _control(case, yk[0], yk[1], *desired(tk))
            torques.append(tau)
            rates.append(rate)
            if k < len(t) - 1 or i == len(knots) - 2:  # each step end once
                errors.append(x - desired(tk)[0])
        for row in np.flatnonzero(grid_segment == i):
            tk = grid_t[row]
            y = sol.sol(tk)
            tau, acc, _, x, w = _control(case, y[0], y[1], *desired(tk))
            grid_rows[row] = (desired(tk)[0], x, tau, x, w, acc)
    rows = np.array([grid_rows[r] for r in range(grid_samples)])
    cycle = knots[-1] - knots[0]
    summary = {
        "tracking_rmse_deg": math.sqrt(np.mean(np.square(errors))) / RAD,
        "peak_torque_Nm": float(np.max(np.abs(torques))),
        "rms_torque_Nm": math.sqrt(state[2] / cycle),
        "peak_torque_rate_Nm_per_s": float(np.max(np.abs(rates))),
        "positive_work_J": float(state[3]),
    }
    return Expected(summary, grid_t, rows[:, 0] / RAD, rows[:, 1] / RAD, rows[:, 2],
                    rows[:, 3:] / RAD, state[:2])


def against_reference(result: Expected, reference) -> dict:
    """``against_reference`` of simulation.json: simulated P, V, A vs the reference model."""
    return {q: scores(result.grid_pva[:, r] - reference(result.grid_t, r))
            for r, q in enumerate(("position", "velocity", "acceleration"))}


def jump_allowance(trajectory: Piecewise, case: Case, quantity: str) -> float:
    """How far a trapezoid rule on the step grid may be from the exact integral.

    The summary integrates τ² and max(τθ', 0) over the step ends.  Where the
    torque jumps (at knots, for the modes with acceleration feedforward) a
    trapezoid errs by up to ½ h × |jump of the integrand|; elsewhere by O(h²).
    Returns that first-order allowance for ∫τ² or ∫max(τθ', 0), from the
    jumps of the desired acceleration (θ = θd at the knots within rounding of
    the torque's jump, for the cases tested).
    """
    if case.mode == "pd":
        return 0.0
    scale = 1.0 + case.mismatch if case.mode == "computed-torque" else 1.0
    total = 0.0
    for k in trajectory.knots[1:-1]:
        jump = scale * INERTIA * abs(trajectory(k, 2) - trajectory(k, 2, "left"))[0] * RAD
        v = abs(trajectory(k, 1)[0]) * RAD
        tau = abs(INERTIA * trajectory(k, 2)[0] * RAD) + MGC + case.damping * v
        total += 0.5 * case.dt * (jump * (2 * tau + jump) if quantity == "square"
                                  else jump * v)
    return total


def check_summary(actual: dict, expected: dict, trajectory, case) -> None:
    """Summary figures; integrals within the trapezoid rule's allowance at torque jumps."""
    smooth = 2e-6 * (case.dt / 1e-4) ** 2  # O(h²) of a trapezoid over the step ends
    for key in ("tracking_rmse_deg", "peak_torque_Nm", "peak_torque_rate_Nm_per_s"):
        assert actual[key] == pytest.approx(expected[key], rel=1e-7, abs=1e-12), key
    cycle = trajectory.knots[-1] - trajectory.knots[0]
    square = expected["rms_torque_Nm"] ** 2 * cycle
    allowance = jump_allowance(trajectory, case, "square") + smooth * square
    assert abs(actual["rms_torque_Nm"] ** 2 * cycle - square) <= allowance, "rms_torque_Nm"
    allowance = jump_allowance(trajectory, case, "work") + smooth * expected[
        "positive_work_J"]
    assert abs(actual["positive_work_J"] - expected["positive_work_J"]) <= allowance
