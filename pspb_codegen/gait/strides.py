"""Recorded gait strides, their smooth reference model, and the gait plan.

A :class:`Stride` is one recorded hip angle from heel strike to heel strike.
:class:`FourierReference` fits it with a least-squares Fourier series plus a
linear drift term (no stride is exactly periodic) and gives P, V, A, J (and
higher derivatives) at any time.  :func:`gait_plan` places the knots of the
two phases, stance then swing, and :func:`plan_inputs` reads the knot states
and interior values of a table off the reference.

Units: degrees and seconds throughout.
"""

from __future__ import annotations

import csv
import math
import tomllib
from dataclasses import dataclass, replace
from importlib import resources
from pathlib import Path

import numpy as np

from ..common import SettingError, UserError
from ..spec import ConstraintTable

TIME_COLUMNS = ("time_s", "time")
PERCENT_COLUMNS = ("percent_cycle", "percent")
DEFAULT_ANGLE_COLUMN = "hip_flexion_deg"
MIN_SAMPLES = 20
#: Durations of one walking stride, heel strike to heel strike, s (with a wide margin).
STRIDE_DURATION = (0.4, 3.0)
#: One stride ends within this many degrees of where it started.
STRIDE_CLOSURE_DEG = 5.0
#: A hip swings tens of degrees over a stride; a range below this (in the file's
#: units) means the values are radians, above ``RADIAN_RANGE_MAX`` they are not radians.
DEGREE_RANGE_MIN = 3.0
RADIAN_RANGE_MAX = 3.0
ANGLE_UNITS = ("deg", "rad")
#: Via points at 20 % and 80 % of each phase (the paper's 0.12 s and 0.48 s of a 0.6 s stance).
VIA_FRACTIONS = (0.2, 0.8)
DEFAULT_TOE_OFF = 0.6
DEFAULT_HARMONICS = 8
PAPER_CYCLE = 1.0
PAPER_TOE_OFF = 0.6


class GaitDataError(UserError, ValueError):
    """A stride file cannot be used; the message names the file and the problem."""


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
    """Names and descriptions of the shipped strides."""
    meta = _builtin_metadata()
    return {name: entry["description"] for name, entry in meta.items()}


def _builtin_metadata() -> dict:
    folder = resources.files("pspb_codegen.gait.reference")
    return tomllib.loads(folder.joinpath("strides.toml").read_text("utf-8"))


def builtin_stride(name: str) -> Stride:
    """A shipped stride: ``"winter"`` (default reference) or ``"csu"``."""
    meta = _builtin_metadata()
    if name not in meta:
        raise GaitDataError(f"no built-in stride {name!r}; known: {', '.join(meta)}")
    entry = meta[name]
    folder = resources.files("pspb_codegen.gait.reference")
    text = folder.joinpath(entry["file"]).read_text("utf-8")
    stride = parse_stride_csv(text, f"pspb_codegen/gait/reference/{entry['file']}", name=name)
    return Stride(stride.name, stride.time, stride.angle, entry["toe_off"], stride.source)


def read_stride_csv(path: str | Path, *, column: str | None = None,
                    cycle_duration: float | None = None, units: str = "deg") -> Stride:
    """Read a user's stride from CSV.

    The file needs a header row, a time column in seconds (``time_s`` or
    ``time``) or a percent-of-cycle column (``percent_cycle`` or
    ``percent``, then ``cycle_duration`` is required), and one angle column:
    ``column``, else the only other column, else ``hip_flexion_deg``, in
    degrees (``units="rad"``: radians, converted).  It must cover exactly one
    stride, heel strike to heel strike (:func:`check_stride`).

    Raises
    ------
    GaitDataError
        For an unreadable file, a row of another width than the header, a
        missing or ambiguous column, non-numeric or non-finite values,
        non-increasing time, fewer than 20 samples, or data that is not one
        stride in the given units.
    """
    source = Path(path).as_posix()
    try:
        text = Path(path).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise GaitDataError(f"{source}: cannot read the file ({exc})") from None
    return parse_stride_csv(text, source, column=column, cycle_duration=cycle_duration,
                            name=Path(path).stem, units=units)


def parse_stride_csv(text: str, source: str, *, column: str | None = None,
                     cycle_duration: float | None = None, name: str = "stride",
                     units: str = "deg") -> Stride:
    """Parse the text of a stride CSV (see :func:`read_stride_csv`)."""
    if units not in ANGLE_UNITS:
        raise SettingError(f"--units must be 'deg' or 'rad', got {units!r}")
    rows = [row for row in csv.reader(text.splitlines()) if row and any(c.strip() for c in row)]
    if not rows:
        raise GaitDataError(f"{source}: the file is empty")
    header = [h.strip() for h in rows[0]]
    body = rows[1:]

    def fail(problem: str) -> GaitDataError:
        return GaitDataError(f"{source}: {problem}")

    for line, row in enumerate(rows[1:], 2):
        if len(row) != len(header):
            raise fail(f"line {line}: {len(row)} field(s), the header has {len(header)}")

    time_name = next((c for c in TIME_COLUMNS if c in header), None)
    percent_name = next((c for c in PERCENT_COLUMNS if c in header), None)
    if time_name is None and percent_name is None:
        raise fail(f"no time column: expected one of {', '.join(TIME_COLUMNS + PERCENT_COLUMNS)} "
                   f"(columns: {', '.join(header)})")
    if time_name is None and cycle_duration is None:
        raise fail(f"the file gives time as {percent_name!r} (percent of the cycle): "
                   "give the stride's duration with --cycle-duration SECONDS")
    if time_name is not None and cycle_duration is not None:
        raise fail(f"the file has a time column ({time_name!r}); --cycle-duration is only "
                   "for files that give time as percent of the cycle")
    if cycle_duration is not None and not (math.isfinite(cycle_duration) and cycle_duration > 0):
        raise fail(f"cycle duration must be a positive number of seconds, got {cycle_duration}")
    others = [h for h in header if h not in TIME_COLUMNS + PERCENT_COLUMNS]
    if column is not None:
        if column not in header:
            raise fail(f"no column {column!r} (columns: {', '.join(header)})")
        angle_name = column
    elif len(others) == 1:
        angle_name = others[0]
    elif DEFAULT_ANGLE_COLUMN in others:
        angle_name = DEFAULT_ANGLE_COLUMN
    elif not others:
        raise fail("no angle column besides the time column")
    else:
        raise fail(f"several angle columns ({', '.join(others)}): choose one with --column NAME")

    def numbers(col: str) -> np.ndarray:
        index = header.index(col)
        values = []
        for line, row in enumerate(body, 2):
            try:
                values.append(float(row[index]))
            except (ValueError, IndexError):
                cell = row[index] if index < len(row) else ""
                raise fail(f"line {line}: column {col!r}: {cell!r} is not a number") from None
        array = np.array(values, dtype=float)
        bad = np.flatnonzero(~np.isfinite(array))
        if bad.size:
            raise fail(f"line {bad[0] + 2}: column {col!r} is not finite ({array[bad[0]]}); "
                       f"{bad.size} such value(s)")
        return array

    if len(body) < MIN_SAMPLES:
        raise fail(f"only {len(body)} samples; at least {MIN_SAMPLES} are needed for a stride")
    if time_name is not None:
        time = numbers(time_name)
    else:
        percent = numbers(percent_name)
        if not (-0.5 <= percent[0] <= 5 and 95 <= percent[-1] <= 100.5):
            raise fail(f"column {percent_name!r} runs from {percent[0]:g} to {percent[-1]:g}; "
                       "one stride runs from 0 to 100 % of the cycle")
        time = (percent - percent[0]) / (percent[-1] - percent[0]) * cycle_duration \
            if percent[-1] != percent[0] else percent
    angle = numbers(angle_name)
    steps = np.diff(time)
    if (steps <= 0).any():
        line = int(np.flatnonzero(steps <= 0)[0]) + 3
        raise fail(f"line {line}: time is not strictly increasing")
    stride = Stride(name, time - time[0], _degrees(angle, units, angle_name, fail), None, source)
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
        If the duration is outside :data:`STRIDE_DURATION` or the last angle
        is more than :data:`STRIDE_CLOSURE_DEG` from the first; the message
        says what was found.
    """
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
        x = stride.time / stride.duration
        columns = [np.ones_like(x)] + ([] if periodic else [x - 0.5])
        for h in range(1, harmonics + 1):
            columns += [np.cos(2 * np.pi * h * x), np.sin(2 * np.pi * h * x)]
        design = np.stack(columns, axis=1)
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


def gait_plan(duration: float, toe_off: float) -> np.ndarray:
    """Knots of a two-phase cycle: stance ``[0, toe_off·T]``, then swing.

    Via points sit at 20 % and 80 % of each phase.
    """
    if not 0 < toe_off < 1:
        raise SettingError(f"toe-off must be a fraction of the cycle in (0, 1), got {toe_off}")
    split = toe_off * duration
    a, b = VIA_FRACTIONS
    swing = duration - split
    return np.array([0.0, a * split, b * split, split, split + a * swing, split + b * swing,
                     duration])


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
        raise SettingError(f"{len(knots)} knots do not tile table {table.name} "
                         f"({n_segments} segments per phase)")
    columns = max(table.state_columns, 4)
    states = np.stack([reference.derivative(knots, r) for r in range(columns)], axis=1)
    interior = []
    for i in range(len(knots) - 1):
        segment = table.segments[i % n_segments]
        for c in segment.interior:
            at = knots[i] + float(c.at) * (knots[i + 1] - knots[i])
            interior.append(float(reference.derivative(at, c.order)))
    return states, np.array(interior, dtype=float)
