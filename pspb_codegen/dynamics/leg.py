"""The planar leg (thigh, shank, foot): inverse and forward dynamics through generated kernels.

The equations are derived by SymPy and compiled like the constraint tables
(``pspb_codegen/compiler/leg_model.py``, ``generated/leg_model.py``); this
module gives them a model object and checked NumPy entry points.
Conventions (``docs/leg_model.md``): lab x forward, y up, seen from the
subject's right, counter-clockwise positive; ``q = (hip, knee, ankle)`` in
rad, hip flexion, knee flexion and ankle dorsiflexion positive; absolute
segment angles from the downward vertical ``θ1 = φ + q_hip``,
``θ2 = θ1 − q_knee``, ``θ3 = θ2 + q_ankle`` (``φ`` the pelvis angle).  At
``q = 0`` the leg hangs straight and the foot's forward axis points +x,
perpendicular to the shank; its up axis points from the ankle to the knee.
Torques are the generalised forces of ``q`` (the proximal segment's moment
on the distal one, in the coordinate's sign), so power is ``τ·q̇``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from ..common import SettingError
from ..kernels import load_leg

#: Columns of ``base``: hip acceleration in the lab (m/s²), pelvis angle (rad, CCW,
#: 0 upright), its rate (rad/s) and acceleration (rad/s²).
BASE_FIELDS = ("ax", "ay", "pelvis_angle", "pelvis_rate", "pelvis_acceleration")
#: Columns of ``load``: force on the foot (N), its point relative to the hip joint
#: centre in lab axes (m), free moment (N·m, CCW).
LOAD_FIELDS = ("fx", "fy", "px", "py", "mz")
JOINTS = ("hip", "knee", "ankle")


@dataclass(frozen=True)
class LegModel:
    """Segment parameters of the planar leg, SI units.

    Attributes
    ----------
    thigh_mass, shank_mass, foot_mass : float
        kg.
    thigh_length, shank_length : float
        Hip to knee, knee to ankle, m.
    thigh_com, shank_com : float
        Centre of mass from the proximal joint along the segment, m.
    foot_com_forward, foot_com_up : float
        The foot's centre of mass from the ankle in the foot frame
        (forward, up), m; either may be negative.
    thigh_inertia, shank_inertia, foot_inertia : float
        Moment of inertia about each segment's own centre of mass, kg·m².
    gravity : float
        m/s², acting −y.

    Raises
    ------
    SettingError
        On construction: a value that is not finite, a mass, length,
        inertia or gravity that is not positive (centres of mass may be any
        finite number).
    """

    thigh_mass: float
    shank_mass: float
    foot_mass: float
    thigh_length: float
    shank_length: float
    thigh_com: float
    shank_com: float
    foot_com_forward: float
    foot_com_up: float
    thigh_inertia: float
    shank_inertia: float
    foot_inertia: float
    gravity: float = 9.81

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, (int, float, np.floating,
                                                                 np.integer)):
                raise SettingError(f"leg model: {f.name} must be a number, got {value!r}")
            if not math.isfinite(value):
                raise SettingError(f"leg model: {f.name} must be finite, got {value}")
        for name in ("thigh_mass", "shank_mass", "foot_mass", "thigh_length", "shank_length",
                     "thigh_inertia", "shank_inertia", "foot_inertia", "gravity"):
            if not getattr(self, name) > 0:
                raise SettingError(f"leg model: {name} must be positive, got "
                                   f"{getattr(self, name):g}")

    def parameters(self) -> np.ndarray:
        """The kernels' parameter vector (13,), in the order of the fields above.

        ``thigh_mass, shank_mass, foot_mass, thigh_length, shank_length,
        thigh_com, shank_com, foot_com_forward, foot_com_up, thigh_inertia,
        shank_inertia, foot_inertia, gravity`` (the generated module's
        ``PARAMETERS``).
        """
        return np.array([float(getattr(self, f.name)) for f in fields(self)])


def leg_inverse_dynamics(model: LegModel, q, qd, qdd, base=None, load=None) -> np.ndarray:
    """Joint torques ``τ = M(q) q̈ + h(q, q̇, base) − Jᵀ·load``, N·m.

    Parameters
    ----------
    model : LegModel
    q, qd, qdd : array_like, (3,) or (n, 3)
        Hip, knee, ankle angles (rad), rates, accelerations.
    base : array_like, (5,) or (n, 5), optional
        :data:`BASE_FIELDS` per sample; ``None``: a fixed, upright pelvis.
    load : array_like, (5,) or (n, 5), optional
        :data:`LOAD_FIELDS` per sample; ``None``: no load.

    Returns
    -------
    numpy.ndarray
        ``(3,)`` for one sample, ``(n, 3)`` for ``n``.

    Raises
    ------
    SettingError
        A wrong shape, rows that do not match, or a value that is not
        finite, naming the argument; before anything is computed.
    """
    return _run(model, "leg_inverse_dynamics", (("q", q), ("qd", qd), ("qdd", qdd)),
                base, load)


def leg_forward_dynamics(model: LegModel, q, qd, tau, base=None, load=None) -> np.ndarray:
    """Joint accelerations ``q̈ = M⁻¹(τ − h + Jᵀ·load)``, rad/s².

    Arguments and shapes as :func:`leg_inverse_dynamics`, with the torques
    ``tau`` (N·m) in place of ``qdd``.
    """
    return _run(model, "leg_forward_dynamics", (("q", q), ("qd", qd), ("tau", tau)),
                base, load)


def leg_joint_positions(model: LegModel, q, pelvis_angle=0.0) -> dict[str, np.ndarray]:
    """Knee, ankle and foot centre of mass relative to the hip joint centre, lab axes, m.

    Parameters
    ----------
    model : LegModel
    q : array_like, (3,) or (n, 3)
    pelvis_angle : float or array_like (n,)
        rad, CCW, 0 upright.

    Returns
    -------
    dict
        ``{"knee", "ankle", "foot_com"}``: each ``(2,)`` or ``(n, 2)`` (x, y).
    """
    angles, single = _rows("q", q, 3)
    phi = np.asarray(pelvis_angle, dtype=float)
    if phi.ndim > 1 or (phi.ndim == 1 and phi.shape[0] != angles.shape[0]):
        raise SettingError(f"pelvis_angle: expected a number or ({angles.shape[0]},), "
                        f"got shape {phi.shape}")
    if not np.all(np.isfinite(phi)):
        raise SettingError("pelvis_angle holds a NaN or an infinity")
    theta1 = phi + angles[:, 0]
    theta2 = theta1 - angles[:, 1]
    theta3 = theta2 + angles[:, 2]
    knee = model.thigh_length * np.stack([np.sin(theta1), -np.cos(theta1)], axis=1)
    ankle = knee + model.shank_length * np.stack([np.sin(theta2), -np.cos(theta2)], axis=1)
    forward = np.stack([np.cos(theta3), np.sin(theta3)], axis=1)
    up = np.stack([-np.sin(theta3), np.cos(theta3)], axis=1)
    foot = ankle + model.foot_com_forward * forward + model.foot_com_up * up
    points = {"knee": knee, "ankle": ankle, "foot_com": foot}
    return {k: v[0] if single else v for k, v in points.items()}


def _rows(name: str, value, width: int) -> tuple[np.ndarray, bool]:
    """``value`` as a C-contiguous (n, width) float array, and whether it was one sample."""
    if value is None:
        raise SettingError(f"{name}: expected an array of shape ({width},) or (n, {width}), "
                           "got None")
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise SettingError(f"{name}: expected an array of real numbers of shape ({width},) or "
                        f"(n, {width}), got a {type(value).__name__}") from None
    if array.ndim not in (1, 2) or array.shape[-1] != width:
        raise SettingError(f"{name}: expected shape ({width},) or (n, {width}), got {array.shape}")
    if not np.all(np.isfinite(array)):
        raise SettingError(f"{name} holds a NaN or an infinity")
    return np.ascontiguousarray(array.reshape(-1, width)), array.ndim == 1


def _run(model: LegModel, kernel: str, motion, base, load) -> np.ndarray:
    if not isinstance(model, LegModel):
        raise SettingError(f"model: expected a LegModel, got a {type(model).__name__}")
    arrays = []
    singles = set()
    for name, value in motion:
        array, single = _rows(name, value, 3)
        arrays.append(array)
        singles.add(single)
    n = arrays[0].shape[0]
    for name, value, width in (("base", base, 5), ("load", load, 5)):
        if value is None:
            arrays.append(np.zeros((n, width)))
            continue
        array, single = _rows(name, value, width)
        arrays.append(array)
        singles.add(single)
    for (name, _), array in zip((*motion, ("base", 0), ("load", 0)), arrays, strict=True):
        if array.shape[0] != n:
            raise SettingError(f"{name}: {array.shape[0]} rows, but q has {n}")
    if len(singles) > 1:
        raise SettingError(f"{kernel}: give every argument as one sample (1-D) or all as "
                        "n samples (2-D), not a mix")
    out = np.empty((n, 3))
    getattr(load_leg(), f"{kernel}_batch")(model.parameters(), *arrays, out)
    return out[0] if singles == {True} else out
