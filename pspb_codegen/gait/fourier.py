"""The smooth reference model of a stride: a least-squares Fourier series plus a drift.

:class:`FourierReference` fits a :class:`~.strides.Stride` (its samples) and
gives P, V, A, J and higher derivatives at any time.  The least squares is
cached by its input's content (read-only results, fresh copies to callers:
docs/limits.md), so a stride fitted again costs a look-up.

Units: degrees and seconds.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np

from ..common import SettingError
from .stride_csv import GaitDataError

if TYPE_CHECKING:
    from .strides import Stride

#: Harmonics of the reference model by default.
DEFAULT_HARMONICS = 8


def _array_key(values: np.ndarray) -> tuple[str, tuple[int, ...], bytes]:
    """An array as an immutable, hashable value: dtype, shape, bytes (:func:`_from_key`)."""
    values = np.asarray(values)
    return values.dtype.str, values.shape, values.tobytes()


def _from_key(key: tuple[str, tuple[int, ...], bytes]) -> np.ndarray:
    """The read-only array of :func:`_array_key`, the same values in the same dtype."""
    dtype, shape, data = key
    return np.frombuffer(data, dtype=dtype).reshape(shape)


@functools.lru_cache(maxsize=32)
def _least_squares(time: tuple, angle: tuple, harmonics: int,
                   periodic: bool) -> tuple[np.ndarray, float, float]:
    """:meth:`FourierReference.fit`'s least squares: the coefficients (read-only; with the
    drift's slot, zero when ``periodic``), the residual's RMS and largest magnitude.

    Cached by the samples' bytes (content, so nothing can go stale), since every plan by a
    stride's name fits the same stride again (~0.3 ms).
    """
    time, angle = _from_key(time), _from_key(angle)
    duration = float(time[-1] - time[0])  # Stride.duration
    design = _fourier_design(time / duration, harmonics, not periodic)
    coef, *_ = np.linalg.lstsq(design, angle, rcond=None)
    residual = angle - design @ coef
    if periodic:  # the same layout as with a drift, the drift zero
        coef = np.concatenate([coef[:1], [0.0], coef[1:]])
    coef.flags.writeable = False
    return coef, float(np.sqrt(np.mean(residual**2))), float(np.abs(residual).max())


def _fourier_design(x: np.ndarray, harmonics: int, drift: bool = True) -> np.ndarray:
    """Columns 1, (x - 1/2) with ``drift``, then cos and sin of each harmonic of x in [0, 1]."""
    columns = [np.ones_like(x)] + ([x - 0.5] if drift else [])
    for h in range(1, harmonics + 1):
        columns += [np.cos(2 * np.pi * h * x), np.sin(2 * np.pi * h * x)]
    return np.stack(columns, axis=1)


#: What :class:`FourierReference` is, as the report and its records name it.
REFERENCE_MODEL = "least-squares Fourier series plus linear drift"
#: The same without the drift term (``periodic=True``): a gait that repeats.
PERIODIC_REFERENCE_MODEL = "least-squares Fourier series (periodic: no drift term)"


@dataclass(frozen=True, eq=False)
class FourierReference:
    """Least-squares Fourier series plus a linear drift, over one cycle.

    ``angle(t) = a0 + d (t/T - 1/2) + sum_h [a_h cos(2 pi h t/T) + b_h sin(2 pi h t/T)]``

    The drift ``d`` absorbs the difference between the end and the start of
    the stride (no stride is exactly periodic), so V, A and J are periodic and
    the fit is not forced to wiggle to close the loop.

    Attributes
    ----------
    duration : float
        Cycle duration ``T`` in seconds.
    mean, drift : float
    cosines, sines : ndarray
        ``a_h``, ``b_h`` for ``h = 1 .. harmonics``.
    residual_rms, residual_max : float
        Fit residual against the samples, in degrees.
    """

    duration: float
    mean: float
    drift: float
    cosines: np.ndarray
    sines: np.ndarray
    residual_rms: float
    residual_max: float
    stride: Stride
    periodic: bool = False

    @property
    def harmonics(self) -> int:
        return len(self.cosines)

    @classmethod
    def fit(cls, stride: Stride, harmonics: int = DEFAULT_HARMONICS, *,
            periodic: bool = False) -> FourierReference:
        """Fit a stride by linear least squares.

        ``periodic``: no drift term (``drift = 0``), so P, V, A, J and every
        higher derivative are equal at the cycle's end and its start: what a
        gait that repeats needs (the stride's open-loop drift goes into the
        residual instead of becoming a step at every heel strike).
        """
        if harmonics < 1:
            raise SettingError("harmonics must be at least 1")
        if 2 * harmonics + 2 > len(stride.time):
            raise GaitDataError(f"{stride.source}: {harmonics} harmonics need at least "
                                f"{2 * harmonics + 2} samples, the stride has {len(stride.time)}")
        coef, rms, worst = _least_squares(_array_key(stride.time), _array_key(stride.angle),
                                          harmonics, periodic)
        return cls(stride.duration, float(coef[0]), float(coef[1]), coef[2::2].copy(),
                   coef[3::2].copy(), rms, worst, stride, periodic)

    def scaled(self, duration: float) -> FourierReference:
        """The same motion time-scaled to another cycle duration."""
        return replace(self, duration=duration)

    @property
    def description(self) -> str:
        """What the model is, as the report and the records say it."""
        return PERIODIC_REFERENCE_MODEL if self.periodic else REFERENCE_MODEL

    def derivative(self, t, order: int = 0) -> np.ndarray:
        """``d^order angle / dt^order`` at times ``t`` (degrees, seconds)."""
        (values,) = self.derivatives(t, (order,))
        return values

    def derivatives(self, t, orders) -> list[np.ndarray]:
        """:meth:`derivative` of each of ``orders`` at times ``t``, in one pass.

        Every order's phases go into one array, so that ``cos``, ``sin`` and the
        sums over the harmonics run once for all of them (a plan reads four
        orders at its knots: ~40 µs one by one); each element goes through the
        same operations as with one order alone, so the values are bit for bit
        those of one order at a time (tests/gait/test_stride_cache.py).
        """
        t = np.asarray(t, dtype=float)
        orders = tuple(orders)
        if not orders:
            return []
        x = t / self.duration
        h = np.arange(1, self.harmonics + 1)
        w = 2 * np.pi * h / self.duration  # rad/s
        lead = (len(orders),) + (1,) * x.ndim  # orders first, then t's axes
        phase = np.multiply.outer(x, 2 * np.pi * h) \
            + np.array([order * np.pi / 2 for order in orders]).reshape((*lead, 1))
        scale = np.stack([w**order for order in orders]).reshape((*lead, len(h)))
        periodic = (np.cos(phase) * self.cosines * scale).sum(-1) \
            + (np.sin(phase) * self.sines * scale).sum(-1)
        return [self._with_trend(x, order, wave)
                for order, wave in zip(orders, periodic, strict=True)]

    def fast_derivatives(self, t, orders) -> np.ndarray:
        """``(*t.shape, len(orders))``: :meth:`derivatives` to 1e-15 of the amplitudes, cheaply.

        For a caller that reads the model at thousands of times (the fit's search
        reads it at every candidate's knots): ``e^{ihθ}`` for every harmonic ``h``
        is the running product of ``e^{iθ}``, one complex exponential per time
        instead of a cosine and a sine per harmonic and order (its rounding grows
        like ``h`` ulps), and derivative ``r`` of ``a cos φ + b sin φ`` is
        ``Re((hω)^r i^r (a − ib) e^{iφ})``.  Not bit for bit :meth:`derivatives`
        (tests/design/test_fit_inputs.py bounds the difference).
        """
        t = np.asarray(t, dtype=float)
        flat = t.ravel()
        w = 2 * np.pi * np.arange(1, self.harmonics + 1) / self.duration
        turns = np.empty((flat.size, self.harmonics), dtype=complex)
        turns[:] = np.exp((2j * np.pi / self.duration) * flat)[:, None]
        turns = np.cumprod(turns, axis=1)
        out = np.empty((flat.size, len(orders)))
        for k, r in enumerate(orders):
            periodic = (turns @ ((self.cosines - 1j * self.sines) * w**r * 1j**r)).real
            out[:, k] = self._with_trend(flat / self.duration, r, periodic)
        return out.reshape(*t.shape, len(orders))

    def _with_trend(self, x: np.ndarray, order: int, periodic: np.ndarray) -> np.ndarray:
        """Derivative ``order`` at ``x = t / T`` from its periodic part: the mean and the
        drift added where they do not vanish."""
        if order == 0:
            return self.mean + self.drift * (x - 0.5) + periodic
        if order == 1:
            return self.drift / self.duration + periodic
        return periodic

    def pvaj(self, t) -> np.ndarray:
        """``(len(t), 4)``: P, V, A, J at times ``t``."""
        return np.stack(self.derivatives(t, range(4)), axis=-1)
