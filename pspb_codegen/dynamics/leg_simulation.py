"""The leg driven along a gait: a fixed-step RK4 of hip, knee and ankle under joint control.

The plant is the leg model (:mod:`.leg`, thigh–shank–foot hanging from a fixed
hip joint), its accelerations from the generated forward-dynamics kernel; an
optional load on the foot (a recorded force plate's, as a function of time:
the force and its moment about the ankle, wherever the ankle is) acts on it.
The controller is one of

* **computed torque**: ``τ = ID_believed(q, q̇, q̈_d + Kd (q̇_d − q̇) + Kp (q_d − q))``,
  the believed model's inverse dynamics (the true model unless told
  otherwise) with the load it knows; ``Kp``, ``Kd`` in 1/s² and 1/s, the same
  for every joint unless given per joint.  With the true model the tracking
  error obeys ``ë + Kd ė + Kp e = 0`` exactly;
* **PD**: ``τ = Kp (q_d − q) + Kd (q̇_d − q̇)`` per joint (N·m/rad, N·m·s/rad),
  no model: it lags under gravity, less with stiffer gains.

Integration: classical RK4 with fixed steps; each segment between the knots of
*all* joints' plans gets a whole number of equal steps (:func:`.hip.step_times`),
so a step never straddles a jump of a desired acceleration.

Why the loop is Python: the hip's RK4 loop is a cached numba function that
reads pre-sampled desired values, but here every stage needs the leg's
forward dynamics, a *generated* kernel, and a cached numba loop calling a
generated kernel keeps the old machine code after the kernel is rebuilt (the
trap in :mod:`.hip`'s docstring).  So the desired P, V, A of every stage time
are evaluated first in one vectorised call per joint, then a Python loop calls
the kernels as Python calls them, which always see the current build.
docs/dynamics.md gives its measured cost.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from ..common import SettingError
from .hip import DEFAULT_OMEGA, step_times
from .stability import MAX_STEPS, rk4_step_bound

LEG_MODES = ("computed-torque", "pd")
#: Default RK4 step of the leg, s (docs/dynamics.md: its convergence).
LEG_DEFAULT_DT = 1e-3
_RAD = math.pi / 180.0
_JOINTS = ("hip", "knee", "ankle")


@dataclass(frozen=True)
class LegController:
    """The leg's joint controller.

    Attributes
    ----------
    mode : str
        ``computed-torque`` or ``pd``.
    kp, kd : tuple of 3 floats, or None
        Per joint (hip, knee, ankle).  Computed torque: 1/s², 1/s (default
        ω², 2ω with ω = 20 rad/s: critically damped).  PD: N·m/rad, N·m·s/rad
        (default each joint's own inertia at the hanging posture, M_ii, times
        ω² and 2ω).
    believed : LegModel or None
        The model the computed-torque controller uses (default: the true one).

    Raises
    ------
    SettingError
        On construction: an unknown mode, a gain that is not finite and
        positive or not three, a believed model with PD.
    """

    mode: str = "computed-torque"
    kp: tuple[float, float, float] | None = None
    kd: tuple[float, float, float] | None = None
    believed: object | None = None

    def __post_init__(self) -> None:
        if self.mode not in LEG_MODES:
            raise SettingError(f"the leg's modes are {', '.join(LEG_MODES)}; got {self.mode!r}")
        for option, value in (("--kp", self.kp), ("--kd", self.kd)):
            if value is None:
                continue
            if len(value) != 3 or not all(math.isfinite(v) and v > 0 for v in value):
                raise SettingError(f"{option}: the leg takes one gain per joint (hip, knee, "
                                   f"ankle), each positive and finite; got {value}")
        if self.believed is not None and self.mode != "computed-torque":
            raise SettingError("a believed model is used by computed torque only")

    def gains(self, model) -> tuple[np.ndarray, np.ndarray]:
        """``(kp, kd)`` per joint with the documented defaults."""
        scale = np.ones(3) if self.mode != "pd" else np.diag(mass_matrix(model, np.zeros(3)))
        kp = np.asarray(self.kp, float) if self.kp is not None else scale * DEFAULT_OMEGA**2
        kd = np.asarray(self.kd, float) if self.kd is not None else scale * 2 * DEFAULT_OMEGA
        return kp, kd


@dataclass(frozen=True, eq=False)
class LegSimulation:
    """A simulated cycle of the leg; arrays ``(n, 3)`` (hip, knee, ankle) on the step ends.

    Attributes
    ----------
    t : ndarray (n,)
    q, qd, qdd : ndarray (n, 3)
        Actual angles, rates, accelerations, rad.
    torque : ndarray (n, 3)
        The controller's torques, N·m (on a knot: the segment's on its right).
    end_torque : ndarray (n - 1, 3)
        Each step's torque at its end seen from its own segment: ``torque[1:]``
        except where a step ends on a knot (a desired acceleration's jump steps
        the torque there).
    desired : ndarray (n, 3, 3)
        Desired P, V, A of each joint, rad (``desired[:, j, r]``).
    parameters : dict
        Model, controller, integrator.
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    torque: np.ndarray
    end_torque: np.ndarray
    desired: np.ndarray
    parameters: dict = field(default_factory=dict)

    @property
    def tracking_error(self) -> np.ndarray:
        """``q − q_d``, rad."""
        return self.q - self.desired[:, :, 0]

    @property
    def power(self) -> np.ndarray:
        return self.torque * self.qd

    def work(self) -> dict[str, dict[str, float]]:
        """Each joint's positive, negative and net work ``∫ τ q̇ dt``, J: the trapezoid on
        each step, its end from its own segment (O(dt²), as at a sign change of the power)."""
        dt = np.diff(self.t)
        start, end = self.power[:-1], self.end_torque * self.qd[1:]
        out = {}
        for j, joint in enumerate(_JOINTS):
            a, b = start[:, j], end[:, j]
            out[joint] = {
                "positive_J": float(np.sum(0.5 * (np.maximum(a, 0) + np.maximum(b, 0)) * dt)),
                "negative_J": float(np.sum(0.5 * (np.minimum(a, 0) + np.minimum(b, 0)) * dt)),
                "net_J": float(np.sum(0.5 * (a + b) * dt))}
        return out

    def summary(self) -> dict[str, dict[str, float]]:
        """Per joint: tracking RMSE and peak error (deg), peak and RMS torque (N·m), work (J)."""
        err = np.degrees(self.tracking_error)
        span = self.t[-1] - self.t[0]
        work = self.work()
        return {joint: {"tracking_rmse_deg": float(np.sqrt(np.mean(err[:, j] ** 2))),
                        "peak_error_deg": float(np.abs(err[:, j]).max()),
                        "peak_torque_Nm": float(np.abs(np.r_[self.torque[:, j],
                                                             self.end_torque[:, j]]).max()),
                        "rms_torque_Nm": math.sqrt(float(np.trapezoid(self.torque[:, j] ** 2,
                                                                      self.t)) / span),
                        **work[joint]}
                for j, joint in enumerate(_JOINTS)}


def mass_matrix(model, q: np.ndarray) -> np.ndarray:
    """``M(q)`` (3 × 3) from the inverse dynamics: column i is τ(q, 0, e_i) − τ(q, 0, 0)."""
    from .leg import leg_inverse_dynamics

    q = np.broadcast_to(np.asarray(q, float), (4, 3))
    qdd = np.vstack([np.zeros(3), np.eye(3)])
    tau = leg_inverse_dynamics(model, np.ascontiguousarray(q), np.zeros((4, 3)), qdd)
    return (tau[1:] - tau[0]).T


def leg_stable_step(model, controller: LegController, q_path: np.ndarray) -> float:
    """The largest RK4 step that is stable for the closed loop linearised along a path.

    Computed torque with the true model: ``ë + Kd ė + Kp e = 0`` per joint,
    whatever the posture.  PD: ``M(q) ë + Kd ė + (Kp + ∂G/∂q) e = 0`` at each
    posture of ``q_path`` (``(m, 3)``, rad; the velocity terms left out), the
    smallest bound over the path.  A believed model other than the true one is
    taken as the true one here (the bound is then approximate).
    """
    kp, kd = controller.gains(model)
    systems = []
    if controller.mode == "computed-torque":
        systems.append((np.diag(kp), np.diag(kd)))
    else:
        from .leg import leg_inverse_dynamics

        h = 1e-6
        for q in np.asarray(q_path, float):
            zero = np.zeros((3, 3))
            up, down = q + h * np.eye(3), q - h * np.eye(3)
            stiffness = ((leg_inverse_dynamics(model, up, zero, zero)
                          - leg_inverse_dynamics(model, down, zero, zero)) / (2 * h)).T
            inverse = np.linalg.inv(mass_matrix(model, q))
            systems.append((inverse @ (np.diag(kp) + stiffness), inverse @ np.diag(kd)))
    bound = math.inf
    for stiffness, damping in systems:
        state = np.block([[np.zeros((3, 3)), np.eye(3)], [-stiffness, -damping]])
        for eigenvalue in np.linalg.eigvals(state):
            bound = min(bound, rk4_step_bound(complex(eigenvalue)))
    return bound


def _desired(trajectories: Sequence, t: np.ndarray) -> np.ndarray:
    """``(len(t), 3, 3)``: P, V, A of each joint at ``t``, rad (one call per joint)."""
    return np.stack([np.asarray(tr.evaluate(t), float)[:, :3] for tr in trajectories],
                    axis=1) * _RAD


def simulate_leg(trajectories: Sequence, model, *, controller: LegController | None = None,
                 dt: float = LEG_DEFAULT_DT,
                 initial_error_deg: Sequence[float] = (0.0, 0.0, 0.0),
                 load: Callable[[np.ndarray], np.ndarray] | None = None) -> LegSimulation:
    """Drive the leg model along three joints' trajectories with RK4.

    Parameters
    ----------
    trajectories : sequence of 3
        Hip, knee, ankle; each with ``evaluate(t)`` (``(n, 4)``: P, V, A, J in
        degrees) and ``knots`` (s), on one cycle (a :class:`~pspb_codegen.design.Plan`).
    model : LegModel
    controller : LegController, optional
        Default: computed torque with the true model, ω = 20 rad/s.
    dt : float
        Largest RK4 step, s; each stretch between knots gets equal steps.
    initial_error_deg : 3 floats
        Each joint's angle error at the start, degrees.
    load : callable, optional
        ``load(t)`` → ``(len(t), 3)``: the foot's load at times ``t``, the force
        ``(fx, fy)`` (N, lab axes) and its moment about the ankle (N·m, CCW),
        applied at the simulated ankle; known to the computed-torque controller.

    Raises
    ------
    SettingError
        Not three trajectories, a cycle they do not share, a step that is not
        positive, longer than a segment, more than ``MAX_STEPS`` steps, or
        beyond the RK4 stability bound of the gains.
    """
    controller = controller or LegController()
    knots = _shared_knots(trajectories)
    error = np.asarray(initial_error_deg, float)
    if error.shape != (3,) or not np.isfinite(error).all():
        raise SettingError(f"initial error: one finite angle per joint, got {initial_error_deg}")
    t, mids = step_times(knots, dt)
    if len(t) - 1 > MAX_STEPS:
        raise SettingError(f"dt = {dt:g} s takes {len(t) - 1:,} steps; at most {MAX_STEPS:,}")
    nodes = _desired(trajectories, t)
    path = _desired(trajectories, np.linspace(knots[0], knots[-1], 101))[:, :, 0]
    bound = leg_stable_step(model, controller, path)
    if dt >= bound:
        raise SettingError(f"dt = {dt:g} s is beyond RK4's stability bound of these gains "
                           f"({bound:.4g} s); take a smaller --dt or softer gains")
    ends = t[1:].copy()  # each step's end seen from its own segment (left of a knot)
    on_knot = np.isin(ends, knots[1:-1])
    ends[on_knot] = np.nextafter(ends[on_knot], -np.inf)
    mid_desired, end_desired = _desired(trajectories, mids), _desired(trajectories, ends)
    loads = (None, None, None) if load is None else tuple(
        np.asarray(load(x), float) for x in (t, mids, t[1:]))
    kp, kd = controller.gains(model)
    believed = controller.believed or model
    q, qd, qdd, tau, end_tau = _rk4(model, believed, controller.mode, kp, kd, t, nodes,
                                    mid_desired, end_desired, loads, on_knot,
                                    nodes[0, :, 0] + error * _RAD, nodes[0, :, 1])
    parameters = {
        "model": dict(model.__dict__),
        "controller": {"mode": controller.mode, "kp": kp.tolist(), "kd": kd.tolist(),
                       "gain_units": "1/s², 1/s" if controller.mode == "computed-torque"
                       else "N·m/rad, N·m·s/rad",
                       "believed_model": dict(believed.__dict__)},
        "integrator": {"method": "classical RK4, fixed steps per stretch between knots",
                       "dt_max_s": dt, "steps": len(t) - 1,
                       "dt_min_s": float(np.diff(t).min()), "stability_bound_s": bound},
        "initial_error_deg": error.tolist(),
        "load": "the recorded foot load" if load is not None else "none (the foot free)",
        "hip": "fixed (no pelvis motion)",
    }
    return LegSimulation(t, q, qd, qdd, tau, end_tau, nodes, parameters)


def _shared_knots(trajectories: Sequence) -> np.ndarray:
    """Every joint's knots in one sorted set; the joints must share the cycle."""
    if len(trajectories) != 3:
        raise SettingError(f"the leg needs three trajectories (hip, knee, ankle), got "
                           f"{len(trajectories)}")
    starts = {float(tr.knots[0]) for tr in trajectories}
    ends = {float(tr.knots[-1]) for tr in trajectories}
    if len(starts) != 1 or len(ends) != 1:
        raise SettingError("the hip, knee and ankle trajectories must share the cycle's start "
                           f"and end; got starts {sorted(starts)}, ends {sorted(ends)}")
    return np.unique(np.concatenate([np.asarray(tr.knots, float) for tr in trajectories]))


def _rk4(model, believed, mode, kp, kd, t, nodes, mids, ends, loads, on_knot, q0, qd0):
    """Classical RK4 over the step ends ``t``; the torque and acceleration at each step end
    from that step's first stage (the last from the final state), and each step's torque
    at its end from its own segment (one more stage where it ends on a knot).

    The kernels are called one sample at a time, straight on the generated module
    (``load_leg()``, fetched once per run: a rebuilt file is imported again by the
    next run), into preallocated outputs: through :func:`.leg.leg_forward_dynamics`'s
    checks a step cost about 10× more (docs/dynamics.md).
    """
    from ..kernels import load_leg

    kernel = load_leg()
    forward, inverse = kernel.leg_forward_dynamics, kernel.leg_inverse_dynamics
    params, b_params = model.parameters(), believed.parameters()
    ct = mode == "computed-torque"
    node_load, mid_load, end_load = loads
    base = np.zeros(5)  # the hip fixed
    no_load = np.zeros(5)

    def at_ankle(of, x, wrench):  # the wrench about the ankle, as the kernels take it
        if wrench is None:
            return no_load
        thigh, shank = x[0], x[0] - x[1]
        return np.array([wrench[0], wrench[1],
                         of.thigh_length * math.sin(thigh) + of.shank_length * math.sin(shank),
                         -of.thigh_length * math.cos(thigh) - of.shank_length * math.cos(shank),
                         wrench[2]])

    def stage(x, w, desired, wrench):
        load = at_ankle(model, x, wrench)
        tau = np.empty(3)
        if ct:
            command = desired[:, 2] + kd * (desired[:, 1] - w) + kp * (desired[:, 0] - x)
            known = load if believed is model else at_ankle(believed, x, wrench)
            inverse(b_params, x, w, command, base, known, tau)
        else:
            tau[:] = kp * (desired[:, 0] - x) + kd * (desired[:, 1] - w)
        acc = np.empty(3)
        forward(params, x, w, tau, base, load, acc)
        return tau, acc

    def at(loads_, k):
        return None if loads_ is None else loads_[k]

    n = len(t)
    q, qd, qdd, tau = (np.empty((n, 3)) for _ in range(4))
    end_tau = np.empty((n - 1, 3))
    x, w = np.asarray(q0, float).copy(), np.asarray(qd0, float).copy()
    for k in range(n - 1):
        h = t[k + 1] - t[k]
        q[k], qd[k] = x, w
        tau[k], a1 = stage(x, w, nodes[k], at(node_load, k))
        qdd[k] = a1
        x2, w2 = x + 0.5 * h * w, w + 0.5 * h * a1
        a2 = stage(x2, w2, mids[k], at(mid_load, k))[1]
        x3, w3 = x + 0.5 * h * w2, w + 0.5 * h * a2
        a3 = stage(x3, w3, mids[k], at(mid_load, k))[1]
        x4, w4 = x + h * w3, w + h * a3
        a4 = stage(x4, w4, ends[k], at(end_load, k))[1]
        x = x + h / 6.0 * (w + 2.0 * w2 + 2.0 * w3 + w4)
        w = w + h / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
        if on_knot[k]:
            end_tau[k] = stage(x, w, ends[k], at(end_load, k))[0]
    q[-1], qd[-1] = x, w
    tau[-1], qdd[-1] = stage(x, w, ends[-1], at(end_load, n - 2))
    end_tau[~on_knot] = tau[1:][~on_knot]
    return q, qd, qdd, tau, end_tau
