"""Hip dynamics: a thigh pendulum at the hip, driven along a PSPB trajectory.

Model (``docs/dynamics.md``): the trunk is held fixed; the thigh is a physical
pendulum about the hip joint,

    I θ'' = τ − m g c sin(θ + φ) − b θ'

with θ the hip flexion angle (flexion positive, 0 = thigh along the trunk
line), φ a fixed trunk pitch, I = m (k L)² + m c² the thigh's inertia about
the hip, and b an optional viscous joint damping.

Control: computed torque (feedforward from the desired P, V, A through the
controller's *believed* model, plus PD feedback in acceleration units), pure
PD (torque units), or the paper's motion mode (prescribed motion, torque by
inverse dynamics).

Integration: a hand-written fixed-step classical RK4 in numba.  Each segment
of the trajectory gets a whole number of equal steps, so the steps' ends fall
on the knots, where the desired acceleration may jump.  The generated kernel
evaluates the desired P, V, A, J at every stage time (t, t + h/2, t + h) in one
vectorised call; the cached RK4 loop then reads those samples, with no Python
per step.  Calling the kernel from *inside* a cached loop would not be safe:
numba's cache of a function does not notice when a kernel it calls is rebuilt.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from itertools import pairwise

import numpy as np
from numba import njit

from ..common import SettingError
from .stability import check_run

GRAVITY = 9.81
MODES = ("computed-torque", "pd", "motion")
#: Default closed-loop bandwidth of the feedback: critically damped at 20 rad/s.
DEFAULT_OMEGA = 20.0
#: Default RK4 step; see the convergence study in docs/dynamics.md.
DEFAULT_DT = 1e-4


@dataclass(frozen=True)
class HipModel:
    """Parameters of the hip model (SI units).

    Masses, lengths and centre-of-mass distances are the paper's Table VII;
    the thigh's radius of gyration about its centre of mass, 0.323 of its
    length, is Winter (2009), Table 4.1.  The trunk is fixed, so its
    parameters are recorded but do not enter the equation of motion.
    """

    thigh_mass: float = 15.961
    thigh_length: float = 0.5287
    thigh_com: float = 0.3183  # hip joint to the thigh's centre of mass
    thigh_gyration_ratio: float = 0.323
    trunk_mass: float = 17.761
    trunk_length: float = 0.7050
    trunk_com: float = 0.2965
    damping: float = 0.0  # N·m·s/rad
    gravity: float = GRAVITY
    trunk_pitch_deg: float = 0.0

    def __post_init__(self) -> None:
        for name, value in self.__dict__.items():
            if not math.isfinite(value):
                raise SettingError(f"hip model: {name} must be finite, got {value}")
        if self.damping < 0:
            raise SettingError(f"--damping must not be negative, got {self.damping:g}")
        if min(self.thigh_mass, self.thigh_length, self.thigh_com, self.gravity) <= 0:
            raise SettingError("hip model: thigh mass, length, centre of mass and gravity "
                               "must be positive")

    @property
    def inertia(self) -> float:
        """Thigh inertia about the hip joint, kg·m² (parallel-axis theorem)."""
        k = self.thigh_gyration_ratio * self.thigh_length
        return self.thigh_mass * (k * k + self.thigh_com**2)

    @property
    def gravity_moment(self) -> float:
        """``m g c``, N·m: the gravity torque at 90° from hanging."""
        return self.thigh_mass * self.gravity * self.thigh_com

    def scaled(self, factor: float) -> HipModel:
        """The same model with the thigh's mass scaled (a mismatched belief)."""
        return replace(self, thigh_mass=self.thigh_mass * factor)

    def vector(self) -> np.ndarray:
        """``[I, m g c, b, φ]`` as the compiled loop reads it."""
        return np.array([self.inertia, self.gravity_moment, self.damping,
                         math.radians(self.trunk_pitch_deg)])


@dataclass(frozen=True)
class Controller:
    """The joint controller.

    ``kp``/``kd`` are in 1/s² and 1/s for computed torque (acceleration
    feedback, scaled by the believed inertia) and in N·m/rad and N·m·s/rad for
    pure PD.  ``believed`` is the model the controller uses (computed torque
    mode); by default the true one.  Refused on construction, naming the
    option: an unknown mode, a gain that is not finite or negative, and a
    gain or a believed model the mode does not use (motion mode has no
    feedback, PD no model).
    """

    mode: str = "computed-torque"
    kp: float | None = None
    kd: float | None = None
    believed: HipModel | None = None

    def __post_init__(self) -> None:
        if self.mode not in MODES:
            raise SettingError(f"mode must be one of {', '.join(MODES)}, got {self.mode!r}")
        for option, value in (("--kp", self.kp), ("--kd", self.kd)):
            if value is None:
                continue
            if self.mode == "motion":
                raise SettingError(f"{option} is not used by --mode motion (the motion is "
                                   "prescribed, there is no feedback)")
            if not (math.isfinite(value) and value >= 0):  # 0: no feedback (an experiment)
                raise SettingError(f"{option} must be finite and not negative, got {value:g}")
        if self.believed is not None and self.mode != "computed-torque":
            raise SettingError(f"--mismatch is not used by --mode {self.mode} (only computed "
                               "torque uses a believed model)")

    def gains(self, model: HipModel) -> tuple[float, float]:
        """The gains in force, with the documented defaults."""
        scale = 1.0 if self.mode != "pd" else model.inertia
        kp = self.kp if self.kp is not None else scale * DEFAULT_OMEGA**2
        kd = self.kd if self.kd is not None else scale * 2.0 * DEFAULT_OMEGA
        return kp, kd


@dataclass(frozen=True, eq=False)
class Simulation:
    """A simulated cycle.

    Arrays on the integration grid (``t``) and on the paper's 101-sample grid
    (``grid_t``); angles in rad, torques in N·m.
    """

    t: np.ndarray
    angle: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    torque: np.ndarray
    torque_rate: np.ndarray
    desired: np.ndarray  # (len(t), 4): P, V, A, J desired, rad
    grid_t: np.ndarray
    grid_angle: np.ndarray
    grid_velocity: np.ndarray
    grid_acceleration: np.ndarray
    grid_torque: np.ndarray
    grid_desired: np.ndarray
    knot_left_torque: np.ndarray  # left limits at the interior knots (torque may jump)
    knot_left_torque_rate: np.ndarray
    parameters: dict = field(default_factory=dict)

    @property
    def tracking_error(self) -> np.ndarray:
        return self.angle - self.desired[:, 0]

    def summary(self) -> dict[str, float]:
        """Tracking RMSE (deg), peak/RMS torque, peak torque rate, positive work."""
        power = self.torque * self.velocity
        positive = np.maximum(power, 0.0)
        work = float(np.sum(0.5 * (positive[1:] + positive[:-1]) * np.diff(self.t)))
        rms = math.sqrt(float(np.trapezoid(self.torque**2, self.t)) / (self.t[-1] - self.t[0]))
        return {
            "tracking_rmse_deg": math.degrees(math.sqrt(float(np.mean(self.tracking_error**2)))),
            "peak_torque_Nm": float(np.abs(np.r_[self.torque, self.knot_left_torque]).max()),
            "rms_torque_Nm": rms,
            "peak_torque_rate_Nm_per_s": float(
                np.abs(np.r_[self.torque_rate, self.knot_left_torque_rate]).max()),
            "positive_work_J": work,
        }


def step_times(knots: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Step ends and midpoints: each segment split into ``ceil(T/dt)`` equal steps."""
    if not dt > 0:
        raise SettingError(f"dt must be positive, got {dt}")
    shortest = float(np.min(np.diff(knots)))
    if dt > shortest:
        raise SettingError(f"dt = {dt} s is larger than the shortest segment ({shortest:.6g} s)")
    nodes = [np.array([knots[0]])]
    for a, b in pairwise(knots):
        n = math.ceil((b - a) / dt - 1e-9)
        ends = a + (b - a) * np.arange(1, n + 1) / n
        ends[-1] = b  # exactly: a step end a rounding error before a knot would be
        nodes.append(ends)  # evaluated on the wrong side of a jump
    t = np.concatenate(nodes)
    return t, 0.5 * (t[1:] + t[:-1])


@njit(cache=True, fastmath={"contract"}, inline="always")
def _stage(mode, x, w, p, v, a, inertia, mgc, damping, pitch, kp, kd, b_inertia, b_mgc,
           b_damping, b_pitch):
    """Torque and acceleration at state (x, w) for the desired P, V, A (p, v, a).

    Scalars, not arrays, and inlined: reading the parameters from arrays in
    every stage doubled the cost of a step.  One sine serves the true and the
    believed gravity terms when both use the same trunk pitch.
    """
    gravity = math.sin(x + pitch)
    if mode == 0:  # computed torque through the believed model
        believed = gravity if b_pitch == pitch else math.sin(x + b_pitch)
        tau = b_inertia * (a + kd * (v - w) + kp * (p - x)) + b_mgc * believed + b_damping * w
    else:  # pure PD
        tau = kp * (p - x) + kd * (v - w)
    return tau, (tau - mgc * gravity - damping * w) / inertia


@njit(cache=True, fastmath={"contract"})
def _rk4(t, nodes, mids, ends, x0, w0, mode, model, ctrl):
    """Classical RK4 over the step ends ``t``.

    Desired (P, V, A) samples: ``nodes[k]`` at ``t[k]`` (from the right),
    ``mids[k]`` at the midpoint of step k, ``ends[k]`` at ``t[k + 1]`` from the
    left, so a jump of the desired acceleration at a knot never leaks into the
    step that ends there.  ``model`` is ``HipModel.vector()``, ``ctrl`` is
    ``[kp, kd]`` followed by the believed model's vector.  Returns angle,
    velocity, acceleration and torque at the step ends (the last two from each
    step's first stage, at no extra cost).
    """
    inertia, mgc, damping, pitch = model[0], model[1], model[2], model[3]
    kp, kd, b_inertia, b_mgc, b_damping, b_pitch = ctrl[0], ctrl[1], ctrl[2], ctrl[3], \
        ctrl[4], ctrl[5]
    n = t.shape[0]
    x = np.empty(n)
    w = np.empty(n)
    acc = np.empty(n)
    tau = np.empty(n)
    xk = x0
    wk = w0
    for k in range(n - 1):
        h = t[k + 1] - t[k]
        x[k] = xk
        w[k] = wk
        tau_k, a1 = _stage(mode, xk, wk, nodes[k, 0], nodes[k, 1], nodes[k, 2], inertia, mgc,
                           damping, pitch, kp, kd, b_inertia, b_mgc, b_damping, b_pitch)
        tau[k] = tau_k
        acc[k] = a1
        pm, vm, am = mids[k, 0], mids[k, 1], mids[k, 2]
        x2 = xk + 0.5 * h * wk
        w2 = wk + 0.5 * h * a1
        a2 = _stage(mode, x2, w2, pm, vm, am, inertia, mgc, damping, pitch, kp, kd, b_inertia,
                    b_mgc, b_damping, b_pitch)[1]
        x3 = xk + 0.5 * h * w2
        w3 = wk + 0.5 * h * a2
        a3 = _stage(mode, x3, w3, pm, vm, am, inertia, mgc, damping, pitch, kp, kd, b_inertia,
                    b_mgc, b_damping, b_pitch)[1]
        x4 = xk + h * w3
        w4 = wk + h * a3
        a4 = _stage(mode, x4, w4, ends[k, 0], ends[k, 1], ends[k, 2], inertia, mgc, damping,
                    pitch, kp, kd, b_inertia, b_mgc, b_damping, b_pitch)[1]
        xk = xk + h / 6.0 * (wk + 2.0 * w2 + 2.0 * w3 + w4)
        wk = wk + h / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
    x[n - 1] = xk
    w[n - 1] = wk
    tau[n - 1], acc[n - 1] = _stage(mode, xk, wk, ends[n - 2, 0], ends[n - 2, 1],
                                    ends[n - 2, 2], inertia, mgc, damping, pitch, kp, kd,
                                    b_inertia, b_mgc, b_damping, b_pitch)
    return x, w, acc, tau


@njit(cache=True)
def _torques(x, w, desired, mode, model, ctrl):
    """Torque and acceleration at arbitrary states (the 101-sample grid)."""
    n = x.shape[0]
    tau = np.empty(n)
    acc = np.empty(n)
    for k in range(n):
        tau[k], acc[k] = _stage(mode, x[k], w[k], desired[k, 0], desired[k, 1],
                                desired[k, 2], model[0], model[1], model[2], model[3],
                                ctrl[0], ctrl[1], ctrl[2], ctrl[3], ctrl[4], ctrl[5])
    return tau, acc


def _torque_rate(x, w, acc, desired, mode, ctrl):
    """Time derivative of the control law along the solution (closed form)."""
    if mode == 0:
        return (ctrl[2] * (desired[:, 3] + ctrl[1] * (desired[:, 2] - acc)
                           + ctrl[0] * (desired[:, 1] - w))
                + ctrl[3] * np.cos(x + ctrl[5]) * w + ctrl[4] * acc)
    return ctrl[0] * (desired[:, 1] - w) + ctrl[1] * (desired[:, 2] - acc)


def inverse_dynamics(desired: np.ndarray, model: HipModel) -> tuple[np.ndarray, np.ndarray]:
    """Motion mode: torque and torque rate that make the model follow ``desired`` exactly.

    ``desired`` is ``(n, 4)``: P, V, A, J in rad.
    """
    p, v, a, j = desired.T
    phi = math.radians(model.trunk_pitch_deg)
    tau = model.inertia * a + model.gravity_moment * np.sin(p + phi) + model.damping * v
    rate = model.inertia * j + model.gravity_moment * np.cos(p + phi) * v + model.damping * a
    return tau, rate


def _hermite(t_nodes, y, dy, t):
    """Cubic Hermite interpolation of nodal values and slopes (O(h⁴), like RK4)."""
    i = np.clip(np.searchsorted(t_nodes, t, side="right") - 1, 0, len(t_nodes) - 2)
    h = t_nodes[i + 1] - t_nodes[i]
    s = (t - t_nodes[i]) / h
    h00, h10 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s
    h01, h11 = -2 * s**3 + 3 * s**2, s**3 - s**2
    return h00 * y[i] + h10 * h * dy[i] + h01 * y[i + 1] + h11 * h * dy[i + 1]


def simulate(kernel, coeffs: np.ndarray, knots: np.ndarray, *,
             model: HipModel | None = None, controller: Controller | None = None,
             dt: float = DEFAULT_DT, initial_error_deg: tuple[float, float] = (0.0, 0.0),
             grid_samples: int = 101) -> Simulation:
    """Drive the hip model along a trajectory (angles of the trajectory in degrees).

    Parameters
    ----------
    kernel
        What evaluates the trajectory: a generated kernel module
        (``pspb_codegen.load(name)``), or :mod:`pspb_codegen.kernels.evaluation`
        (NumPy, nothing to compile) — anything with their
        ``evaluate(coeffs, knots, t)``.
    coeffs, knots
        The trajectory, as ``kernel.coefficients`` returns it, in degrees.
    model, controller
        Defaults: :class:`HipModel` and computed torque with the true model.
    dt
        Upper bound of the RK4 step, s; each segment is split into equal steps.
    initial_error_deg
        (angle, velocity) error at the start, in deg and deg/s.
    """
    model = model or HipModel()
    controller = controller or Controller()
    kp, kd = controller.gains(model)
    believed = controller.believed or model
    knots = np.asarray(knots, dtype=float)
    check_run(knots, dt, controller.mode, kp, kd, model.vector(), believed.vector(),
              initial_error_deg)
    t, mids = step_times(knots, dt)
    rad = math.pi / 180.0
    nodes = kernel.evaluate(coeffs, knots, t) * rad
    grid_t = np.linspace(knots[0], knots[-1], grid_samples)
    grid_desired = kernel.evaluate(coeffs, knots, grid_t) * rad
    # A time on a knot belongs to the segment on its right; one ulp earlier it
    # belongs to the left one, whose end the step that ends there has to see.
    ends = t[1:].copy()
    on_knot = np.isin(ends, knots[1:-1])
    ends[on_knot] = np.nextafter(ends[on_knot], -np.inf)
    end_desired = kernel.evaluate(coeffs, knots, ends) * rad
    at_knots = np.flatnonzero(np.isin(t, knots[1:-1]))  # their left limits: end_desired[i-1]
    if controller.mode == "motion":
        x, w, acc = nodes[:, 0].copy(), nodes[:, 1].copy(), nodes[:, 2].copy()
        tau, rate = inverse_dynamics(nodes, model)
        gx, gw, ga = grid_desired[:, 0], grid_desired[:, 1], grid_desired[:, 2]
        grid_tau = inverse_dynamics(grid_desired, model)[0]
        left_tau, left_rate = inverse_dynamics(end_desired[at_knots - 1], model)
    else:
        mode = 0 if controller.mode == "computed-torque" else 1
        ctrl = np.array([kp, kd, believed.inertia, believed.gravity_moment, believed.damping,
                         math.radians(believed.trunk_pitch_deg)])
        mid_desired = kernel.evaluate(coeffs, knots, mids) * rad
        x, w, acc, tau = _rk4(t, nodes, mid_desired, end_desired,
                              nodes[0, 0] + initial_error_deg[0] * rad,
                              nodes[0, 1] + initial_error_deg[1] * rad, mode, model.vector(),
                              ctrl)
        rate = _torque_rate(x, w, acc, nodes, mode, ctrl)
        gx = _hermite(t, x, w, grid_t)
        gw = _hermite(t, w, acc, grid_t)
        grid_tau, ga = _torques(gx, gw, grid_desired, mode, model.vector(), ctrl)
        left = end_desired[at_knots - 1]
        left_tau, left_acc = _torques(x[at_knots], w[at_knots], left, mode, model.vector(), ctrl)
        left_rate = _torque_rate(x[at_knots], w[at_knots], left_acc, left, mode, ctrl)
    parameters = {
        "model": {**model.__dict__, "inertia_about_hip_kg_m2": model.inertia},
        "controller": {"mode": controller.mode, "kp": kp, "kd": kd,
                       "gain_units": ("1/s², 1/s" if controller.mode == "computed-torque"
                                      else "N·m/rad, N·m·s/rad"),
                       "believed_model": {**believed.__dict__,
                                          "inertia_about_hip_kg_m2": believed.inertia}},
        "integrator": {"method": "classical RK4, fixed steps per segment", "dt_max_s": dt,
                       "steps": len(t) - 1, "dt_min_s": float(np.diff(t).min()),
                       "dt_used_max_s": float(np.diff(t).max())},
        "initial_error": {"angle_deg": initial_error_deg[0],
                          "velocity_deg_per_s": initial_error_deg[1]},
    }
    return Simulation(t, x, w, acc, tau, rate, nodes, grid_t, gx, gw, ga, grid_tau,
                      grid_desired, left_tau, left_rate, parameters)
