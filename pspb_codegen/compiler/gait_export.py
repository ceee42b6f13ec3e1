"""A gait's plan as one C99 header and source, for a controller.

A gait is several joints moving in sync over one cycle, each a piecewise
polynomial in the kernels' layout: ``knots`` ``(n_segments + 1,)`` strictly
increasing, ``coeffs`` ``(n_segments, degree + 1)`` with ``coeffs[i, j]``
multiplying ``(t - knots[i])**j``.  :func:`render_gait_c` writes them as
``static const double`` arrays (``repr`` of each float: shortest text that
round-trips exactly) and emits ``<name>_evaluate``: P, V, A, J of every joint
at a time reduced into the cycle, by Horner forms in the numba kernels' order.

Python decides what to emit (checks, printed numbers, Horner forms, the
constants of the time reduction); ``templates/c_gait.h.j2`` and
``templates/c_gait.c.j2`` lay it out, under the C target's banner.  The
arrays come in as anything iterable of numbers (NumPy arrays included): the
compiler imports no NumPy (an import contract), and the design layer calls
this with plain arrays.
"""

from __future__ import annotations

import hashlib
import math
import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

from ..common import SettingError, __version__
from .render import SYMPY_VERSION, template_environment
from .targets.c import C99

#: A C identifier that is not reserved (no leading underscore), ASCII only.
_C_NAME = re.compile(r"[A-Za-z][A-Za-z0-9_]*\Z")
#: Bits of the cycle duration's high part: ``k * hi`` is exact for ``k <= 2**26``.
_HIGH_BITS = 26
#: Times within this many cycles of the start are reduced exactly.
EXACT_CYCLES = 2 ** _HIGH_BITS
#: A ``?`` that could start a trigraph (``??=``, ``??/``, ...).
_TRIGRAPH_START = re.compile(r"\?(?=\?)")
#: Values per line in the emitted arrays.
_PER_LINE = 4


@dataclass(frozen=True)
class JointCode:
    """One joint, checked and printed for the templates.

    Attributes
    ----------
    index : int
        Position in the gait (``out[index]``).
    name : str
        The user's name.
    literal : str
        ``name`` as a C string literal.
    comment : str
        ``name`` for a comment (through ``c_comment`` in the templates).
    n_segments, degree : int
    knots : tuple of str
        Lines of the knots' initializer.
    rows : tuple of tuple of str
        Per segment, lines of its coefficients' initializer.
    evaluator : tuple of str
        C expressions of P, V, A, J in ``c[j]`` and ``tau``.
    """

    index: int
    name: str
    literal: str
    comment: str
    n_segments: int
    degree: int
    knots: tuple[str, ...]
    rows: tuple[tuple[str, ...], ...]
    evaluator: tuple[str, ...]

    @property
    def uses_tau(self) -> bool:
        """Whether the evaluator reads the local time (not for a constant)."""
        return self.degree > 0


def render_gait_c(name: str, joints: Sequence[tuple[str, Any, Any]], *,
                  source: str = "") -> dict[str, str]:
    """``{f"{name}.h": text, f"{name}.c": text}``: a gait's plan for a controller.

    Parameters
    ----------
    name : str
        C identifier of the gait: the files, ``<name>_evaluate`` and the
        ``<NAME>_*`` macros are named after it.
    joints : sequence of (str, array_like, array_like)
        ``(joint name, knots, coeffs)`` per joint, in output order; knots
        ``(n_segments + 1,)`` finite and strictly increasing, the same first
        and last knot for every joint; coeffs ``(n_segments, degree + 1)``,
        finite.  Segment counts and degrees may differ between joints.
    source : str, optional
        Where the plan came from, recorded in the banner.

    Returns
    -------
    dict of str to str
        Byte-identical for the same input.

    Raises
    ------
    SettingError
        One line naming the culprit: a name that is not a C identifier, no
        joints, a joint name that is empty or repeated, knots not finite or
        not increasing, coefficients of the wrong shape or not finite, joints
        whose cycle start or end differ.
    """
    if not isinstance(name, str) or not _C_NAME.match(name):
        raise SettingError(f"a gait's name must be a C identifier (a letter, then letters, "
                           f"digits or '_'), got {name!r}")
    if len(joints) == 0:
        raise SettingError(f"gait {name}: no joints; give at least one (name, knots, coeffs)")
    checked = [_joint(name, index, joint) for index, joint in enumerate(joints)]
    seen: set[str] = set()
    for joint_name, _, _ in checked:
        if joint_name in seen:
            raise SettingError(f"gait {name}: joint {joint_name!r} is given twice")
        seen.add(joint_name)
    first, first_knots, _ = checked[0]
    start, end = first_knots[0], first_knots[-1]
    for joint_name, knots, _ in checked[1:]:
        if knots[0] != start or knots[-1] != end:
            raise SettingError(
                f"gait {name}: joint {joint_name!r} runs from {knots[0]!r} to {knots[-1]!r} s, "
                f"joint {first!r} from {start!r} to {end!r} s; all joints share one cycle")
    duration = end - start
    if not (duration > 0 and math.isfinite(duration)):
        raise SettingError(f"gait {name}: the cycle from {start!r} to {end!r} s has no "
                           f"finite positive duration in double precision")
    context = {
        "name": name,
        "upper": name.upper(),
        "joints": [_joint_code(i, *joint) for i, joint in enumerate(checked)],
        "reduction": _reduction(start, duration),
    }
    return _render(name, source, context)


def _joint(gait: str, index: int,
           joint: tuple[str, Any, Any]) -> tuple[str, list[float], list[list[float]]]:
    """A joint's name, knots and coefficient rows as Python floats, checked."""
    try:
        joint_name, knots_in, coeffs_in = joint
    except (TypeError, ValueError):
        raise SettingError(f"gait {gait}: joint {index} must be (name, knots, coeffs), "
                           f"got {type(joint).__name__}") from None
    if not isinstance(joint_name, str) or not joint_name:
        raise SettingError(f"gait {gait}: joint {index} needs a non-empty name, "
                           f"got {joint_name!r}")
    where = f"gait {gait}: joint {joint_name!r}"
    knots = _floats(knots_in, f"{where}: knots")
    if len(knots) < 2:
        raise SettingError(f"{where}: needs at least 2 knots (one segment), got {len(knots)}")
    if not all(math.isfinite(k) for k in knots):
        raise SettingError(f"{where}: knots must be finite, got {_first_bad(knots)!r}")
    for i in range(len(knots) - 1):
        if not knots[i] < knots[i + 1]:
            raise SettingError(f"{where}: knots must be strictly increasing, knot {i + 1} is "
                               f"{knots[i + 1]!r} after {knots[i]!r}")
    try:
        rows = [_floats(row, f"{where}: coeffs") for row in coeffs_in]
    except TypeError:
        raise SettingError(f"{where}: coeffs must be (n_segments, degree + 1) numbers") from None
    widths = {len(row) for row in rows}
    if len(rows) != len(knots) - 1 or len(widths) != 1 or 0 in widths:
        raise SettingError(f"{where}: coeffs must be {len(knots) - 1} rows (one per segment) "
                           f"of degree + 1 >= 1 numbers each, got rows of {sorted(widths)} "
                           f"numbers, {len(rows)} rows")
    for i, row in enumerate(rows):
        if not all(math.isfinite(c) for c in row):
            raise SettingError(f"{where}: coeffs must be finite, segment {i} has "
                               f"{_first_bad(row)!r}")
    return joint_name, knots, rows


def _floats(values: Iterable[Any], what: str) -> list[float]:
    """``values`` as a list of Python floats (``float()`` of NumPy scalars too).

    Sequences and text are refused, not converted: ``float()`` takes a
    one-element array and the string ``"1"``.
    """
    try:
        if not any(isinstance(v, (str, bytes)) or hasattr(v, "__len__") for v in values):
            return [float(v) for v in values]
    except (TypeError, ValueError):
        pass
    raise SettingError(f"{what} must be a 1-D sequence of numbers")


def _first_bad(values: list[float]) -> float:
    return next(v for v in values if not math.isfinite(v))


def c_double(value: float) -> str:
    """A double as C text: ``repr`` round-trips exactly and is a valid C99 constant.

    ``repr`` gives ``1.0``, ``-0.0``, ``5e-324``, ``1.7976931348623157e+308``:
    each a C floating constant (non-finite values are refused before this).
    """
    text = repr(float(value))
    return text if "." in text or "e" in text else text + ".0"


def c_string(text: str) -> str:
    """``text`` as a C string literal of its UTF-8 bytes, inert in C and C++.

    Printable ASCII stays, except ``"`` ``\\`` and ``?`` (no trigraphs), which
    are escaped; every other byte is a three-digit octal escape, which cannot
    run into the next character.
    """
    out = []
    for byte in text.encode("utf-8"):
        char = chr(byte)
        if char in '"\\?':
            out.append("\\" + char)
        elif 0x20 <= byte < 0x7F:
            out.append(char)
        else:
            out.append(f"\\{byte:03o}")
    return '"' + "".join(out) + '"'


def no_trigraphs(text: str) -> str:
    """``text`` with a space after each ``?`` that precedes another: no ``??x`` trigraph.

    ``c_comment`` makes text inert in a block comment but keeps ``??/``, which
    C99 reads as a backslash: at the end of a banner line it splices lines and
    ``-Wall -Werror`` refuses the file.
    """
    return _TRIGRAPH_START.sub("? ", text)


def _lines(values: Sequence[float]) -> tuple[str, ...]:
    """An initializer's values, ``_PER_LINE`` to a line, comma-separated across lines."""
    texts = [c_double(v) for v in values]
    chunks = [texts[i:i + _PER_LINE] for i in range(0, len(texts), _PER_LINE)]
    return tuple(", ".join(chunk) + ("," if i < len(chunks) - 1 else "")
                 for i, chunk in enumerate(chunks))


def horner(degree: int, order: int) -> str:
    """C Horner form of derivative ``order`` of ``sum_j c[j] tau**j``, ``j <= degree``.

    The numba kernels' form and order of operations (their evaluator as SymPy
    prints it): ``c[0] + tau*(c[1] + tau*(c[2] + c[3]*tau))``, and for the
    derivatives the falling factorials in front, ``2*c[2] + 6*c[3]*tau``.
    """
    terms = []
    for j in range(order, degree + 1):
        factor = math.perm(j, order)
        terms.append(f"c[{j}]" if factor == 1 else f"{factor}*c[{j}]")
    if not terms:
        return "0.0"
    if len(terms) == 1:
        return terms[0]
    text = f"{terms[-2]} + {terms[-1]}*tau"
    for term in reversed(terms[:-2]):
        text = f"{term} + tau*({text})"
    return text


def _joint_code(index: int, joint_name: str, knots: list[float],
                rows: list[list[float]]) -> JointCode:
    degree = len(rows[0]) - 1
    return JointCode(
        index=index,
        name=joint_name,
        literal=c_string(joint_name),
        comment=no_trigraphs(joint_name),
        n_segments=len(rows),
        degree=degree,
        knots=_lines(knots),
        rows=tuple(_lines(row) for row in rows),
        evaluator=tuple(horner(degree, r) for r in range(4)),
    )


def split_duration(duration: float) -> tuple[float, float]:
    """``(hi, lo)`` with ``hi + lo == duration`` exactly, ``hi`` its top 26 significant bits.

    For integers ``0 <= k <= 2**26``, ``k * hi`` (26 + 26 bits) and
    ``k * lo`` (26 + 27 bits) are exact doubles, so ``(x - k*hi) - k*lo`` is
    ``x - k*duration`` with a single rounding: none at all when the result
    is a remainder of the division, which is always representable.
    """
    mantissa, exponent = math.frexp(duration)
    hi = math.ldexp(math.floor(math.ldexp(mantissa, _HIGH_BITS)), exponent - _HIGH_BITS)
    return hi, duration - hi


def _reduction(start: float, duration: float) -> dict[str, str]:
    """The C constants of the time reduction (templates/c_gait.c.j2, ``reduce_time``)."""
    hi, lo = split_duration(duration)
    return {
        "start": c_double(start),
        "start_macro": f"({c_double(start)})" if c_double(start)[0] == "-" else c_double(start),
        "duration": c_double(duration),
        "duration_hi": c_double(hi),
        "duration_lo": c_double(lo),
        "last": c_double(math.nextafter(duration, 0.0)),
        "exact_cycles": c_double(float(EXACT_CYCLES)),
        "exact_span": c_double(EXACT_CYCLES * duration),  # exact: a power of two times
        "integral": c_double(2.0 ** 52),
    }


def _render(name: str, source: str, context: dict[str, Any]) -> dict[str, str]:
    """The two files, each under the C target's banner (versions, source, body's SHA-256)."""
    env = template_environment(C99.filters)
    files = {}
    for suffix in ("h", "c"):
        body = env.get_template(f"c_gait.{suffix}.j2").render(context)
        banner = env.get_template(C99.header).render(
            version=__version__,
            sympy_version=SYMPY_VERSION,
            table_name=f"gait {name}",
            rebuild="python -m pspb_codegen gait ... --c-out DIR",
            source=no_trigraphs(source) or "(not given)",
            content_hash=hashlib.sha256(body.encode("utf-8")).hexdigest(),
        )
        files[f"{name}.{suffix}"] = banner + body
    return files
