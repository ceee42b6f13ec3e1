"""Recorded gait strides, their smooth reference model, and the gait plan.

A :class:`Stride` is one recorded hip angle from heel strike to heel strike
(a CSV's text is read by :mod:`.stride_csv`; :func:`check_stride` refuses
what is not one stride, several repeated ones included).
:class:`FourierReference` fits it with a least-squares Fourier series plus a
linear drift term (no stride is exactly periodic) and gives P, V, A, J (and
higher derivatives) at any time.  :func:`gait_plan` places the knots of the
two phases, stance then swing, with any number of segments per phase
(:func:`via_fractions`), and :func:`plan_inputs` reads the knot states
and interior values of a table off the reference.

Units: degrees and seconds throughout.
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass, replace
from importlib import resources
from numbers import Integral
from pathlib import Path

import numpy as np

from ..common import SettingError
from ..spec import ConstraintTable
from .stride_csv import GaitDataError, read_columns

#: Durations of one walking stride, heel strike to heel strike, s: 6 s admits slow
#: (exoskeleton-assisted) gait; several strides are refused by :func:`strides_in`.
STRIDE_DURATION = (0.4, 6.0)
#: Harmonics searched for the oscillation a stride file repeats (:func:`strides_in`).
STRIDE_SEARCH_HARMONICS = 24
#: k > 1 strides: harmonic k dominates and its multiples carry this share of the power
#: (shipped strides repeated: over 0.998; one ankle stride, 2nd harmonic dominant: 0.63).
REPEAT_POWER_SHARE = 0.9
#: One stride ends within this many degrees of where it started.
STRIDE_CLOSURE_DEG = 5.0
#: A hip swings tens of degrees over a stride; a range below this (in the file's
#: units) means the values are radians, above ``RADIAN_RANGE_MAX`` they are not radians.
DEGREE_RANGE_MIN = 3.0
RADIAN_RANGE_MAX = 3.0
ANGLE_UNITS = ("deg", "rad")
#: Via points at 20 % and 80 % of each phase (the paper's 0.12 s and 0.48 s of a 0.6 s
#: stance); with other than 3 segments per phase, evenly between them (:func:`via_fractions`).
VIA_FRACTIONS = (0.2, 0.8)
DEFAULT_TOE_OFF = 0.6
DEFAULT_HARMONICS = 8
PAPER_CYCLE = 1.0
PAPER_TOE_OFF = 0.6


@dataclass(frozen=True, eq=False)
class Stride:
    """One recorded stride.

    Attributes
    ----------
    name : str
    time : ndarray
        Seconds since heel strike, strictly increasing, from 0.
    angle : ndarray
        Hip flexion angle in degrees (flexion positive).
    toe_off : float or None
        Toe-off as a fraction of the cycle, when the data say.
    source : str
    """

    name: str
    time: np.ndarray
    angle: np.ndarray
    toe_off: float | None
    source: str

    @property
    def duration(self) -> float:
        return float(self.time[-1] - self.time[0])


def builtin_strides() -> dict[str, str]:
    """Names (lower case; :func:`builtin_stride` takes any case) and descriptions."""
    meta = _builtin_metadata()
    return {name: entry["description"] for name, entry in meta.items()}


def _builtin_metadata() -> dict:
    folder = resources.files("pspb_codegen.gait.reference")
    return tomllib.loads(folder.joinpath("strides.toml").read_text("utf-8"))


def builtin_stride(name: str) -> Stride:
    """A shipped stride: ``"winter"`` (default reference) or ``"csu"``, in any case."""
    meta = _builtin_metadata()
    if name.lower() not in meta:
        raise GaitDataError(f"no built-in stride {name!r}; known: {', '.join(meta)}")
    name = name.lower()
    entry = meta[name]
    folder = resources.files("pspb_codegen.gait.reference")
    text = folder.joinpath(entry["file"]).read_text("utf-8")
    stride = parse_stride_csv(text, f"pspb_codegen/gait/reference/{entry['file']}", name=name)
    return Stride(stride.name, stride.time, stride.angle, entry["toe_off"], stride.source)


def read_stride_csv(path: str | Path, *, column: str | None = None,
                    cycle_duration: float | None = None, units: str = "deg") -> Stride:
    """Read a user's stride from CSV.

    The file (UTF-8, a byte-order mark allowed; columns separated by commas,
    tabs or semicolons) needs a header row, a time column in seconds
    (``time_s`` or ``time``) or a percent-of-cycle column (``percent_cycle``
    or ``percent``, then ``cycle_duration`` is required), and one angle
    column: ``column``, else the only other column, else ``hip_flexion_deg``,
    in degrees (``units="rad"``: radians, converted); names in any case.  It
    must cover exactly one stride, heel strike to heel strike
    (:func:`check_stride`).

    Raises
    ------
    GaitDataError
        For an unreadable file, a row of another width than the header, a
        missing, ambiguous or repeated column, non-numeric or non-finite values,
        non-increasing time, fewer than 20 samples, or data that is not one
        stride in the given units.
    """
    source = Path(path).as_posix()
    try:
        text = Path(path).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise GaitDataError(f"{source}: cannot read the file as UTF-8 text ({exc})") from None
    return parse_stride_csv(text, source, column=column, cycle_duration=cycle_duration,
                            name=Path(path).stem, units=units)


def parse_stride_csv(text: str, source: str, *, column: str | None = None,
                     cycle_duration: float | None = None, name: str = "stride",
                     units: str = "deg") -> Stride:
    """Parse the text of a stride CSV (see :func:`read_stride_csv`)."""
    if units not in ANGLE_UNITS:
        raise SettingError(f"--units must be 'deg' or 'rad', got {units!r}")
    time, angle, angle_name = read_columns(text, source, column=column,
                                           cycle_duration=cycle_duration)

    def fail(problem: str) -> GaitDataError:
        return GaitDataError(f"{source}: {problem}")

    angle = _degrees(angle, units, angle_name, fail)
    stride = Stride(name, time - time[0], angle, None, source)
    check_stride(stride)
    return stride


def _degrees(angle: np.ndarray, units: str, name: str, fail) -> np.ndarray:
    """The angle column in degrees; refuse values that cannot be in ``units``."""
    low, high = float(angle.min()), float(angle.max())
    span = high - low
    if units == "deg" and span < DEGREE_RANGE_MIN:
        raise fail(f"column {name!r} spans only {span:.3g} (from {low:.3g} to {high:.3g}), "
                   "too little for a hip in degrees: if the values are radians, pass "
                   "--units rad")
    if units == "rad" and span > RADIAN_RANGE_MAX:
        raise fail(f"column {name!r} spans {span:.3g} (from {low:.3g} to {high:.3g}), more "
                   "than a hip moves in radians: if the values are degrees, drop --units rad")
    return np.degrees(angle) if units == "rad" else angle


def check_stride(stride: Stride) -> None:
    """Refuse a recording that is not one walking stride, heel strike to heel strike.

    Raises
    ------
    GaitDataError
        If the angle repeats (:func:`strides_in` finds several strides), the
        duration is outside :data:`STRIDE_DURATION` or the last angle is
        more than :data:`STRIDE_CLOSURE_DEG` from the first; the message says
        what was found.
    """
    count = strides_in(stride)
    if count > 1:  # before the duration: several strides may also be too long
        raise GaitDataError(
            f"{stride.source}: the recording holds {count} strides, not one: its angle repeats "
            f"{count} times in {stride.duration:.3g} s ({stride.duration / count:.3g} s each); "
            "a stride file holds one stride, heel strike to heel strike: cut one out, or give "
            "the lab recording to `python -m pspb_codegen gait --recording FILE`, which cuts "
            "the strides itself (docs/gait.md)")
    low, high = STRIDE_DURATION
    if not low <= stride.duration <= high:
        found = ("shorter than one walking stride" if stride.duration < low
                 else "longer than one walking stride (is time in seconds?)")
        raise GaitDataError(
            f"{stride.source}: the recording lasts {stride.duration:.3g} s, {found}; a stride, "
            f"heel strike to heel strike, lasts {low:g}–{high:g} s: give exactly one stride")
    start, end = float(stride.angle[0]), float(stride.angle[-1])
    if abs(end - start) > STRIDE_CLOSURE_DEG:
        raise GaitDataError(
            f"{stride.source}: the recording ends {end - start:+.1f}° from where it starts "
            f"({start:.1f}° at 0 s, {end:.1f}° at {stride.duration:.3g} s); one stride, heel "
            f"strike to heel strike, returns within {STRIDE_CLOSURE_DEG:g}° of its start: "
            "give exactly one stride")


def strides_in(stride: Stride) -> int:
    """How many strides the samples hold: the number of full oscillations the angle repeats.

    A least-squares Fourier fit with drift over the whole record (up to
    :data:`STRIDE_SEARCH_HARMONICS` harmonics, a quarter of the samples);
    ``k > 1`` when harmonic ``k`` has the most power and its multiples carry
    :data:`REPEAT_POWER_SHARE` of it, as in ``k`` copies of one stride (one
    stride whose second harmonic dominates, like an ankle's, stays 1).
    """
    harmonics = min(STRIDE_SEARCH_HARMONICS, len(stride.time) // 4)
    if harmonics < 2:  # too few samples to tell one oscillation from several
        return 1
    coef, *_ = np.linalg.lstsq(_fourier_design(stride.time / stride.duration, harmonics),
                               stride.angle, rcond=None)
    power = coef[2::2] ** 2 + coef[3::2] ** 2
    k = int(np.argmax(power)) + 1
    return k if k > 1 and power[k - 1::k].sum() >= REPEAT_POWER_SHARE * power.sum() else 1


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
        design = _fourier_design(stride.time / stride.duration, harmonics, not periodic)
        coef, *_ = np.linalg.lstsq(design, stride.angle, rcond=None)
        residual = stride.angle - design @ coef
        if periodic:  # the same layout as with a drift, the drift zero
            coef = np.concatenate([coef[:1], [0.0], coef[1:]])
        return cls(stride.duration, float(coef[0]), float(coef[1]), coef[2::2].copy(),
                   coef[3::2].copy(), float(np.sqrt(np.mean(residual**2))),
                   float(np.abs(residual).max()), stride, periodic)

    def scaled(self, duration: float) -> FourierReference:
        """The same motion time-scaled to another cycle duration."""
        return replace(self, duration=duration)

    @property
    def description(self) -> str:
        """What the model is, as the report and the records say it."""
        return PERIODIC_REFERENCE_MODEL if self.periodic else REFERENCE_MODEL

    def derivative(self, t, order: int = 0) -> np.ndarray:
        """``d^order angle / dt^order`` at times ``t`` (degrees, seconds)."""
        t = np.asarray(t, dtype=float)
        x = t / self.duration
        h = np.arange(1, self.harmonics + 1)
        w = 2 * np.pi * h / self.duration  # rad/s
        phase = np.multiply.outer(x, 2 * np.pi * h) + order * np.pi / 2
        periodic = (np.cos(phase) * self.cosines * w**order).sum(-1) \
            + (np.sin(phase) * self.sines * w**order).sum(-1)
        if order == 0:
            return self.mean + self.drift * (x - 0.5) + periodic
        if order == 1:
            return self.drift / self.duration + periodic
        return periodic

    def pvaj(self, t) -> np.ndarray:
        """``(len(t), 4)``: P, V, A, J at times ``t``."""
        return np.stack([self.derivative(t, r) for r in range(4)], axis=-1)


def via_fractions(segments: int) -> tuple[float, ...]:
    """Where the ``segments - 1`` via points of a phase sit, as fractions of it.

    Evenly from 20 % to 80 % of the phase (3 segments: the paper's 20 % and
    80 %; 4: 20, 50, 80 %), one at 50 % for 2 segments, none for 1.
    """
    if isinstance(segments, bool) or not isinstance(segments, Integral) or segments < 1:
        raise SettingError(f"segments per phase must be a whole number, at least 1, "
                           f"got {segments!r}")
    if segments == 2:
        return (0.5,)
    return tuple(float(f) for f in np.linspace(*VIA_FRACTIONS, segments - 1)) \
        if segments > 2 else ()


def gait_plan(duration: float, toe_off: float, segments: int = 3) -> np.ndarray:
    """Knots of a two-phase cycle: stance ``[0, toe_off·T]``, then swing.

    Each phase has ``segments`` segments, its via points at
    :func:`via_fractions`; knot ``segments`` is toe-off.
    """
    if not 0 < toe_off < 1:
        raise SettingError(f"toe-off must be a fraction of the cycle in (0, 1), got {toe_off}")
    fractions = via_fractions(segments)
    split = toe_off * duration
    swing = duration - split
    return np.array([0.0, *(f * split for f in fractions), split,
                     *(split + f * swing for f in fractions), duration])


def paper_knots() -> np.ndarray:
    """The paper's knots: a 1.0 s cycle, toe-off at 0.6 s (0, 0.12, 0.48, 0.6, 0.68, 0.92, 1)."""
    return gait_plan(PAPER_CYCLE, PAPER_TOE_OFF)


def plan_inputs(table: ConstraintTable, reference: FourierReference,
                knots: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Knot states and interior values of ``table`` read off the reference.

    ``states[i, r]`` is derivative ``r`` of the reference at knot ``i``;
    interior values are the reference's derivative at each interior point,
    in (phase, segment, constraint) order.
    """
    n_segments = len(table.segments)
    if (len(knots) - 1) % n_segments:
        raise SettingError(f"{len(knots)} knots do not tile table {table.name}: its "
                           f"{n_segments} segments per phase need a multiple of {n_segments} "
                           f"segments ({2 * n_segments + 1} knots for stance and swing)")
    columns = max(table.state_columns, 4)
    states = np.stack([reference.derivative(knots, r) for r in range(columns)], axis=1)
    interior = []
    for i in range(len(knots) - 1):
        segment = table.segments[i % n_segments]
        for c in segment.interior:
            at = knots[i] + float(c.at) * (knots[i + 1] - knots[i])
            interior.append(float(reference.derivative(at, c.order)))
    return states, np.array(interior, dtype=float)
