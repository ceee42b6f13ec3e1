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

What is read or fitted once is kept, never state that can go stale: a
shipped file's text is read again when its time, size or inode change, and
the parsed, checked stride and the Fourier fit are cached by their input's
content, in small bounded caches whose values are immutable (read-only
arrays, tuples; callers get fresh, writable copies).  A planned call by
table name then costs the plan, not the stride (docs/limits.md).

Units: degrees and seconds throughout.
"""

from __future__ import annotations

import functools
import os
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass
from importlib import resources
from importlib.resources.abc import Traversable
from numbers import Integral
from pathlib import Path
from types import MappingProxyType

import numpy as np

from ..common import SettingError
from ..spec import Constraint, ConstraintTable
from .fourier import (
    FourierReference,
    _fourier_design,
)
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


@dataclass(frozen=True)
class _ShippedStride:
    """One entry of ``reference/strides.toml``."""

    file: str
    toe_off: float
    description: str


def builtin_strides() -> dict[str, str]:
    """Names (lower case; :func:`builtin_stride` takes any case) and descriptions."""
    return {name: entry.description for name, entry in _builtin_metadata().items()}


@functools.cache
def _reference_folder() -> Traversable:
    """The folder of the shipped strides.

    Cached for the process: where an imported package lies does not change
    (only the ~10 µs lookup is saved, not the files' contents).
    """
    return resources.files("pspb_codegen.gait.reference")


def _shipped_text(file: str) -> str:
    """The text of a file of ``reference/``, read again only when the file changes."""
    entry = _shipped_path(file)
    if not isinstance(entry, Path):  # a zipped package has no stat: read it every time
        return entry.read_text("utf-8")
    status = os.stat(entry)
    return _file_text(str(entry), status.st_mtime_ns, status.st_size, status.st_ino)


@functools.lru_cache(maxsize=8)
def _shipped_path(file: str) -> Traversable:
    """Where a file of ``reference/`` lies (a path, not its contents: fixed, like the
    folder)."""
    return _reference_folder().joinpath(file)


@functools.lru_cache(maxsize=8)
def _file_text(path: str, mtime_ns: int, size: int, inode: int) -> str:
    """``path``'s text, cached under its time, size and inode (an edit or a replacement
    changes the key, so the cache cannot go stale; a read costs ~13 µs, a stat ~3 µs)."""
    return Path(path).read_text("utf-8")


def _builtin_metadata() -> Mapping[str, _ShippedStride]:
    """The shipped strides by name, as ``strides.toml`` says."""
    return _parse_metadata(_shipped_text("strides.toml"))


@functools.lru_cache(maxsize=4)
def _parse_metadata(text: str) -> Mapping[str, _ShippedStride]:
    """``strides.toml`` parsed: cached by its text, read-only (a mapping proxy of frozen
    entries), since each plan asks for it several times."""
    return MappingProxyType({name: _ShippedStride(entry["file"], entry["toe_off"],
                                                  entry["description"])
                             for name, entry in tomllib.loads(text).items()})


def builtin_stride(name: str) -> Stride:
    """A shipped stride: ``"winter"`` (default reference) or ``"csu"``, in any case."""
    meta = _builtin_metadata()
    if name.lower() not in meta:
        raise GaitDataError(f"no built-in stride {name!r}; known: {', '.join(meta)}")
    name = name.lower()
    entry = meta[name]
    stride = parse_stride_csv(_shipped_text(entry.file),
                              f"pspb_codegen/gait/reference/{entry.file}", name=name)
    return Stride(stride.name, stride.time, stride.angle, entry.toe_off, stride.source)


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
    """Parse the text of a stride CSV (see :func:`read_stride_csv`).

    Each call returns a stride of its own (writable arrays); the parse and
    :func:`check_stride` run once per distinct text and arguments.
    """
    if units not in ANGLE_UNITS:
        raise SettingError(f"--units must be 'deg' or 'rad', got {units!r}")
    checked = _checked_stride(text, source, column, cycle_duration, name, units)
    return Stride(checked.name, checked.time.copy(), checked.angle.copy(), checked.toe_off,
                  checked.source)


@functools.lru_cache(maxsize=16)
def _checked_stride(text: str, source: str, column: str | None, cycle_duration: float | None,
                    name: str, units: str) -> Stride:
    """:func:`parse_stride_csv`'s work, cached by its inputs (the text itself, so nothing
    can go stale; a refusal is not cached and is raised again).  The arrays are made
    read-only: the cached stride is shared, the callers get copies."""
    time, angle, angle_name = read_columns(text, source, column=column,
                                           cycle_duration=cycle_duration)

    def fail(problem: str) -> GaitDataError:
        return GaitDataError(f"{source}: {problem}")

    angle = _degrees(angle, units, angle_name, fail)
    stride = Stride(name, time - time[0], angle, None, source)
    check_stride(stride)
    for values in (stride.time, stride.angle):
        values.flags.writeable = False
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


def via_fractions(segments: int) -> tuple[float, ...]:
    """Where the ``segments - 1`` via points of a phase sit, as fractions of it.

    Evenly from 20 % to 80 % of the phase (3 segments: the paper's 20 % and
    80 %; 4: 20, 50, 80 %), one at 50 % for 2 segments, none for 1.
    """
    if isinstance(segments, bool) or not isinstance(segments, Integral) or segments < 1:
        raise SettingError(f"segments per phase must be a whole number, at least 1, "
                           f"got {segments!r}")
    return _via_fractions(int(segments))


@functools.lru_cache(maxsize=16)
def _via_fractions(segments: int) -> tuple[float, ...]:
    """:func:`via_fractions` of a valid count, cached (a tuple: immutable): every plan
    places its knots with it, and ``linspace`` costs ~10 µs."""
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
    columns, interiors = _layout(table)
    states = np.stack(reference.derivatives(knots, range(columns)), axis=1)
    interior = []
    for i in range(len(knots) - 1):
        for c in interiors[i % n_segments]:
            at = knots[i] + float(c.at) * (knots[i + 1] - knots[i])
            interior.append(float(reference.derivative(at, c.order)))
    return states, np.array(interior, dtype=float)


@functools.lru_cache(maxsize=64)
def _layout(table: ConstraintTable) -> tuple[int, tuple[tuple[Constraint, ...], ...]]:
    """The state columns :func:`plan_inputs` fills (at least P, V, A, J) and each segment's
    interior constraints.

    Cached by the table (frozen: its layout cannot change): the spec derives both anew on
    every access, by Fraction comparisons (~60 µs a 656-1 plan), the key's hash costs ~8 µs.
    """
    return max(table.state_columns, 4), tuple(segment.interior for segment in table.segments)
