"""Bounds on what a table may say, beyond its mathematics: name lengths, interior positions.

Both are refused when a table is validated, before anything is derived or
written: a name too long for the file names made from it, and interior
positions whose closed forms would not survive double precision.
"""

from __future__ import annotations

from collections.abc import Iterable
from fractions import Fraction

#: Longest table name.  The longest file name made from it, numba's cache file of
#: a kernel loaded from a folder of the user's
#: (``_pspb_kernels_<hash>_pspb_NAME.<function>-<line>.py311.1.nbc``), has 87
#: characters besides the name today: 187 at most, within the 255 bytes a file
#: name may have, with room for longer kernel names.
MAX_NAME_LENGTH = 100
#: Interior positions are at least this far from the segment's ends and from
#: each other ...
MIN_POSITION_GAP = Fraction(1, 1000)
#: ... and have a denominator of at most this.  The closed form's constants
#: grow like 1/spacing**degree and are printed as exact ratios p/q: a closer or
#: finer position gives constants that overflow double precision (``at =
#: "1e-300"``: 1e600 for a quartic) or C literals that do.
MAX_POSITION_DENOMINATOR = 10**6


def short(value: object) -> str:
    """``repr(value)`` for a one-line message, cut short."""
    text = repr(value)
    return text if len(text) <= 40 else text[:30] + "..." + text[-6:]


def position_text(at: Fraction) -> str:
    """An exact position for a one-line message, cut short (``1e-300`` has 301 digits)."""
    text = str(at)
    return text if len(text) <= 24 else f"{float(at):.6g}"


def name_length_problem(name: str) -> str | None:
    """What is wrong with the length of a table name, or ``None``."""
    if len(name) <= MAX_NAME_LENGTH:
        return None
    return (f"table name {short(name)} has {len(name)} characters, at most {MAX_NAME_LENGTH} "
            "are allowed: the file names made from it (pspb_NAME.py, numba's cache files) "
            "must fit the 255-byte limit of a file name")


def position_problem(label: str, at: Fraction, positions: Iterable[Fraction]) -> str | None:
    """What is wrong with interior position ``at`` (of constraint ``label``), or ``None``.

    ``positions``: every position of the segment's constraints (0 and 1 for its ends).
    """
    rule = (f"interior positions must be at least {MIN_POSITION_GAP} from the segment's ends "
            f"and from each other, with a denominator of at most {MAX_POSITION_DENOMINATOR}, "
            "or the closed form's constants overflow double precision")
    others = [p for p in positions if p != at] + [Fraction(0), Fraction(1)]
    near = min(others, key=lambda p: abs(p - at))
    if abs(near - at) < MIN_POSITION_GAP:
        what = {0: "the segment's start", 1: "the segment's end"}.get(
            near, f"the interior position {position_text(near)}")
        return f"interior position of {label} is closer than {MIN_POSITION_GAP} to {what}: {rule}"
    if at.denominator > MAX_POSITION_DENOMINATOR:
        return (f"interior position of {label} has the denominator "
                f"{position_text(Fraction(at.denominator))}: {rule}; round it (to 6 decimals, "
                "say)")
    return None
