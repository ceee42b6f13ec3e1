"""The stride a table is planned on and its timing: :class:`PlanSettings`, :func:`load_stride`.

Split from :mod:`.planning` (which re-exports both) to keep each module short;
the chain is described there.
"""

from __future__ import annotations

from dataclasses import dataclass
from numbers import Integral

from ..common import SettingError
from ..gait import (
    ANGLE_UNITS,
    DEFAULT_HARMONICS,
    STRIDE_DURATION,
    Stride,
    builtin_stride,
    builtin_strides,
    read_stride_csv,
)

TIMINGS = ("paper", "data")


def builtin_name(reference: str) -> str | None:
    """The built-in stride ``reference`` names (in any case: ``CSU`` is ``csu``), else None."""
    name = str(reference).lower()
    return name if name in builtin_strides() else None


@dataclass(frozen=True)
class PlanSettings:
    """Which stride a table is planned on, and on which timing.

    Attributes
    ----------
    reference : str
        ``"winter"``, ``"csu"`` (in any case) or the path of a stride CSV.
    timing : str
        ``"paper"``: a 1.0 s cycle with toe-off at 0.6 of it, the reference
        time-scaled to it; ``"data"``: the stride's own duration and toe-off.
    toe_off : float or None
        Toe-off as a fraction of the cycle, overriding the timing's.
    harmonics : int
        Harmonics of the reference's Fourier model.
    column : str or None
        Angle column of a CSV reference.
    cycle_duration : float or None
        Stride duration of a CSV that gives time as percent of the cycle.
    units : str or None
        Units of a CSV's angle column: ``"deg"`` (the default) or ``"rad"``.
    periodic : bool
        A reference that repeats: no drift term, every state the same at the
        cycle's end and its start (``fit --periodic``).

    Raises
    ------
    SettingError
        On construction, for a value out of range; the message names the
        option as the command line spells it.
    """

    reference: str = "winter"
    timing: str = "paper"
    toe_off: float | None = None
    harmonics: int = DEFAULT_HARMONICS
    column: str | None = None
    cycle_duration: float | None = None
    units: str | None = None
    periodic: bool = False

    def __post_init__(self) -> None:
        if self.timing not in TIMINGS:
            raise SettingError(f"timing must be 'paper' or 'data', got {self.timing!r}")
        if self.toe_off is not None and not 0 < self.toe_off < 1:
            raise SettingError(f"--toe-off must be a fraction in (0, 1), got {self.toe_off}")
        if isinstance(self.harmonics, bool) or not isinstance(self.harmonics, Integral) \
                or self.harmonics < 1:
            raise SettingError(f"--harmonics must be at least 1, got {self.harmonics}")
        if self.units not in (None, *ANGLE_UNITS):
            raise SettingError(f"--units must be 'deg' or 'rad', got {self.units!r}")
        low, high = STRIDE_DURATION
        if self.cycle_duration is not None and not low <= self.cycle_duration <= high:
            raise SettingError(f"--cycle-duration must be {low:g}–{high:g} s (one walking "
                               f"stride), got {self.cycle_duration:g}")
        if builtin_name(self.reference) is not None:
            for option, value in (("--column", self.column),
                                  ("--cycle-duration", self.cycle_duration),
                                  ("--units", self.units)):
                if value is not None:
                    raise SettingError(f"{option} is for a CSV reference; the built-in stride "
                                       f"{self.reference!r} does not take it")


def load_stride(settings: PlanSettings) -> Stride:
    """The stride named by the settings (built-in or CSV)."""
    name = builtin_name(settings.reference)
    if name is not None:
        return builtin_stride(name)
    return read_stride_csv(settings.reference, column=settings.column,
                           cycle_duration=settings.cycle_duration,
                           units=settings.units or "deg")
