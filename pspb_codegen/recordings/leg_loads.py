"""The leg model's inputs as arrays: their data model, differences, the plate's load.

What both routes of :mod:`.leg_input` share (the 2-D markers' and the joint angles'):
:class:`LegInputs`, central differences, a force plate's sagittal wrench about the lab
origin, filtered at the one cut-off and put on the motion's times.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from .filtering import lowpass
from .trial import ForcePlate, Recording, RecordingError

#: Where no force-plate sample says the foot is loaded, below this vertical force (N),
#: the load is zero (a plate's noise about zero load is not a load on the foot).
UNLOADED_N = 10.0
#: The columns of ``base`` and ``load``, as the leg model takes them.
BASE_COLUMNS = ("ax_m_s2", "ay_m_s2", "pelvis_rad", "pelvis_rad_s", "pelvis_rad_s2")
LOAD_COLUMNS = ("fx_N", "fy_N", "px_m", "py_m", "mz_Nm")


@dataclass(frozen=True, eq=False)
class LegInputs:
    """One side of a recording as the leg model's inputs, sample by sample.

    Attributes
    ----------
    source, side : str
    cutoff_hz : float
        The one low-pass cut-off of markers (or angles) and force plate.
    rate_hz : float
    time_s : ndarray (n,)
    q, qd, qdd : ndarray (n, 3)
        Hip, knee, ankle in rad, rad/s, rad/s² (flexion, flexion, dorsiflexion positive).
    base : ndarray (n, 5)
        :data:`BASE_COLUMNS`.
    load : ndarray (n, 5)
        :data:`LOAD_COLUMNS`: zero where the foot is off the plates.
    lengths_m : mapping of str to float
        ``thigh`` (hip–knee), ``shank`` (knee–ankle), ``foot`` (ankle to the
        metatarsal head: Winter's foot segment).
    foot_axis : tuple of float
        Unit (forward, up) direction of the foot segment (ankle → metatarsal
        head) in the foot's frame: its centre of mass lies on this line.
    geometry : str
        Where the lengths and the foot's line came from.
    hip_centre : str
        How the hip joint centre was found.
    """

    source: str
    side: str
    cutoff_hz: float
    rate_hz: float
    time_s: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    base: np.ndarray
    load: np.ndarray
    lengths_m: Mapping[str, float]
    foot_axis: tuple[float, float]
    geometry: str
    hip_centre: str


def central_derivatives(x: np.ndarray, rate_hz: float) -> tuple[np.ndarray, np.ndarray]:
    """First and second derivatives along axis 0 by central differences.

    (x[i+1] − x[i−1]) / 2h and (x[i+1] − 2 x[i] + x[i−1]) / h²; at the two
    ends, one-sided second-order differences (:func:`numpy.gradient`).  A NaN
    sample makes its neighbours' derivatives NaN.
    """
    h = 1.0 / rate_hz
    x = np.asarray(x, dtype=float)
    first = np.gradient(x, h, axis=0, edge_order=2)
    second = np.gradient(first, h, axis=0, edge_order=2)
    second[1:-1] = (x[2:] - 2.0 * x[1:-1] + x[:-2]) / h**2
    return first, second


def plate_wrench(plate: ForcePlate, forward: int, vertical: int) -> np.ndarray:
    """(n, 3): the sagittal force (forward, up) and its moment about the lab origin.

    The moment of a force at the centre of pressure; the plate's free moment
    is about the vertical axis, out of the sagittal plane, and left out.
    Zero where the plate is unloaded (no centre of pressure, or a vertical
    force under :data:`UNLOADED_N`).
    """
    force = np.asarray(plate.force_N, dtype=float)
    cop = np.asarray(plate.cop_m, dtype=float)
    fx, fy = force[:, forward], force[:, vertical]
    px, py = cop[:, forward], cop[:, vertical]
    loaded = np.isfinite(px) & np.isfinite(py) & np.isfinite(fx) & (fy >= UNLOADED_N)
    out = np.zeros((force.shape[0], 3))
    out[loaded, 0], out[loaded, 1] = fx[loaded], fy[loaded]
    out[loaded, 2] = px[loaded] * fy[loaded] - py[loaded] * fx[loaded]
    return out


def side_plates(recording: Recording, side: str) -> list[ForcePlate]:
    """The plates that measure ``side``'s foot: those that say so, or all (a 2-D file's)."""
    if not recording.plates:
        raise RecordingError(f"{recording.source}: no force plate: joint moments need the "
                             "ground reaction (for an OpenSim .mot, give its forces file)")
    said = [p for p in recording.plates if p.foot == side]
    if said:
        return said
    if recording.markers is not None and recording.markers.planar:
        return list(recording.plates)  # a 2-D file holds one leg: every contact is its foot
    raise RecordingError(f"{recording.source}: no force plate measures the {side} foot "
                         f"(plates: {', '.join(p.name for p in recording.plates)})")


def filtered_wrench(recording: Recording, side: str, forward: int, vertical: int,
                     time_s: np.ndarray, cutoff_hz: float) -> np.ndarray:
    """The side's plates' summed wrench about the origin, filtered, on ``time_s`` (n, 3)."""
    total = np.zeros((time_s.size, 3))
    for plate in side_plates(recording, side):
        wrench = lowpass(plate_wrench(plate, forward, vertical), plate.rate_hz, cutoff_hz,
                         source=recording.source)
        t = np.asarray(plate.time_s, dtype=float)
        for k in range(3):
            total[:, k] += np.interp(time_s, t, wrench[:, k], left=np.nan, right=np.nan)
    return total


def cut(inputs: LegInputs, keep: np.ndarray) -> LegInputs:
    return dataclasses.replace(
        inputs, time_s=inputs.time_s[keep], q=inputs.q[keep], qd=inputs.qd[keep],
        qdd=inputs.qdd[keep], base=inputs.base[keep], load=inputs.load[keep])


def assemble(source: str, side: str, cutoff_hz: float, rate: float, time: np.ndarray,
              q: np.ndarray, phi: np.ndarray, hip: np.ndarray, wrench: np.ndarray,
              shift: np.ndarray, lengths: dict[str, float], axis: tuple[float, float],
              geometry: str, hip_centre: str) -> LegInputs:
    """Differentiate and pack.  ``wrench`` is (fx, fy, moment about the origin); the
    load's point is origin − hip + ``shift``."""
    qd, qdd = central_derivatives(q, rate)
    phid, phidd = central_derivatives(phi, rate)
    _, hip_acc = central_derivatives(hip, rate)
    base = np.column_stack((hip_acc, phi, phid, phidd))
    point = -hip + shift
    load = np.column_stack((wrench[:, 0], wrench[:, 1], point, wrench[:, 2]))
    return LegInputs(source=source, side=side, cutoff_hz=float(cutoff_hz), rate_hz=float(rate),
                     time_s=time, q=q, qd=qd, qdd=qdd, base=base, load=load,
                     lengths_m=lengths, foot_axis=axis, geometry=geometry,
                     hip_centre=hip_centre)


