"""A recording's foot load on the plan: a wrench about the ankle, time-normalised per stride.

The gait plan has no pelvis path and its ankle is not where the recording's
was, so the recorded load is carried over as what it does to the foot: the
force and its moment about the ankle, each stride time-normalised to the
cycle and averaged over the strides on a plate (:func:`stance_load`), then
applied at the plan's ankle (:meth:`StanceLoad.load`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..common import SettingError

#: A stride's foot is on a force plate when the vertical force exceeds this, N.
CONTACT_N = 20.0


@dataclass(frozen=True, eq=False)
class StanceLoad:
    """The load on the foot over one cycle, from a recording's force plate.

    Held as a wrench on the foot: the force and its moment about the **ankle**,
    so that the plan's foot takes the load where the recording's foot took it
    (the plan's angles differ a little from the recording's: a load held at a
    point fixed relative to the hip would move the ankle's moment arm by as much).

    Attributes
    ----------
    fraction : ndarray (m,)
        Increasing, from 0 to 1 of the cycle.
    wrench : ndarray (m, 3)
        ``(fx, fy, m_ankle)``: force on the foot (N, lab axes), its moment about
        the ankle joint plus the free moment (N·m, CCW); zero in swing.
    source : str
        Where it comes from (the recording, how it was averaged).
    """

    fraction: np.ndarray
    wrench: np.ndarray
    source: str

    def __post_init__(self) -> None:
        f, wrench = np.asarray(self.fraction, float), np.asarray(self.wrench, float)
        if f.ndim != 1 or len(f) < 2 or np.any(np.diff(f) <= 0) or f[0] != 0 or f[-1] != 1:
            raise SettingError(f"{self.source}: a stance load needs increasing cycle "
                               "fractions from 0 to 1")
        if wrench.shape != (len(f), 3) or not np.isfinite(wrench).all():
            raise SettingError(f"{self.source}: a stance load is (fx, fy, m_ankle) per "
                               f"sample, finite; got shape {wrench.shape}")

    def at(self, fraction: np.ndarray) -> np.ndarray:
        """``(n, 3)`` at cycle fractions: a shape-preserving cubic (no overshoot at the
        force's steep rise and fall, zero where the recording is zero)."""
        from scipy.interpolate import PchipInterpolator

        return PchipInterpolator(self.fraction, self.wrench, axis=0)(np.clip(fraction, 0, 1))

    def load(self, fraction: np.ndarray, ankle: np.ndarray) -> np.ndarray:
        """``(n, 5)`` as the leg's kernels take it, the force at the ankle ``(n, 2)``
        (relative to the hip joint centre, m)."""
        wrench = self.at(fraction)
        return np.column_stack([wrench[:, :2], ankle, wrench[:, 2]])


def stance_load(time_s: np.ndarray, load: np.ndarray, ankle: np.ndarray, strides,
                source: str, samples: int = 101) -> StanceLoad | None:
    """A recording's foot load as a wrench about the ankle, each stride time-normalised to
    the cycle, averaged over the strides whose foot is on a plate.

    Parameters
    ----------
    time_s : ndarray (n,)
    load : ndarray (n, 5)
        ``(fx, fy, px, py, mz)`` per sample, the point relative to the hip
        joint centre (:func:`pspb_codegen.recordings.leg_inputs`).
    ankle : ndarray (n, 2)
        The leg model's ankle relative to the hip joint centre at each sample, m.
    strides : sequence
        Each with ``start_s`` and ``end_s``; strides outside ``time_s`` and
        strides whose foot never loads a plate (over :data:`CONTACT_N`) are
        left out.
    source : str

    Returns
    -------
    StanceLoad or None
        None when no stride qualifies.  The wrench is linear in what the
        recording measured, so its mean is the mean stride's load.
    """
    time_s, load, ankle = (np.asarray(x, float) for x in (time_s, load, ankle))
    arm = load[:, 2:4] - ankle
    wrench = np.column_stack([load[:, 0], load[:, 1],
                              load[:, 4] + arm[:, 0] * load[:, 1] - arm[:, 1] * load[:, 0]])
    fraction = np.linspace(0.0, 1.0, samples)
    cut = []
    for stride in strides:
        t = stride.start_s + fraction * (stride.end_s - stride.start_s)
        if t[0] >= time_s[0] and t[-1] <= time_s[-1]:
            one = np.column_stack([np.interp(t, time_s, wrench[:, c]) for c in range(3)])
            if np.abs(one[:, 1]).max() > CONTACT_N:
                cut.append(one)
    if not cut:
        return None
    return StanceLoad(fraction, np.mean(cut, axis=0),
                      f"{source}: the force plate's load, mean of {len(cut)} stride(s) on the "
                      "plate time-normalised to the cycle, held about the ankle")
