"""Continuity at the knots of a table: which orders both neighbouring segments pin.

Used by ``show`` and the report's continuity findings; the compiler does not
need it (it is a property of the table, read off its constraints).
"""

from __future__ import annotations

from dataclasses import dataclass

from .model import ConstraintTable

#: Orders the continuity report always covers (P, V, A, J), pinned or not.
REPORTED_ORDERS = 4


@dataclass(frozen=True)
class KnotContinuity:
    """Which derivative orders the two segments meeting at a knot pin.

    Both sides read the same row of ``states``, so an order pinned by both
    is continuous whenever that row is consistent; an order pinned by one
    side only is left to the other side's polynomial and generally jumps
    there (the paper's "mismatch at the via point").

    Attributes
    ----------
    knot : int
        Knot index within one phase (``len(segments)`` is the phase
        boundary, i.e. knot 0 of the next phase when the table tiles).
    left, right : int
        1-based numbers of the segments ending and starting there.
    both, left_only, right_only, free : tuple of int
        Orders pinned by both sides, by one side only, or by neither
        (``free`` lists only orders below ``REPORTED_ORDERS``).
    """

    knot: int
    left: int
    right: int
    both: tuple[int, ...]
    left_only: tuple[int, ...]
    right_only: tuple[int, ...]
    free: tuple[int, ...]

    @property
    def continuity_class(self) -> int:
        """Largest ``n`` with orders ``0..n`` all pinned by both sides (-1 if none)."""
        n = -1
        while n + 1 in self.both:
            n += 1
        return n


def knot_continuity(table: ConstraintTable) -> tuple[KnotContinuity, ...]:
    """Continuity at every knot where two segments meet, for one phase.

    The last entry is the phase boundary: the last segment meeting the
    first segment of the next phase when the table tiles.
    """
    count = len(table.segments)
    report = []
    for knot in range(1, count + 1):
        left = table.segments[knot - 1]
        right = table.segments[knot % count]
        coupled = set(table.continuous_orders(knot)) if knot < count else set()
        pinned_left = {c.order for c in left.end} | coupled
        pinned_right = {c.order for c in right.start} | coupled
        everything = pinned_left | pinned_right | set(range(REPORTED_ORDERS))
        report.append(
            KnotContinuity(
                knot=knot,
                left=knot,
                right=knot % count + 1,
                both=tuple(sorted(pinned_left & pinned_right)),
                left_only=tuple(sorted(pinned_left - pinned_right)),
                right_only=tuple(sorted(pinned_right - pinned_left)),
                free=tuple(sorted(everything - pinned_left - pinned_right)),
            )
        )
    return tuple(report)
