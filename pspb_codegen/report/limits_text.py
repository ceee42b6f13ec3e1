"""What ``limits`` prints: a :class:`~.limits.LimitsResult` as a few lines of text.

Numbers are written by :func:`~.records.fmt` (six significant digits here: a
limit's margin can be a small part of it), as in every other text; a dynamic
peak that was not computed (``shortest_cycle(..., dynamics=False)`` without a
dynamic limit) is ``—``.
"""

from __future__ import annotations

import math

from ..design import LIMIT_UNITS, LIMITED, LimitsResult, limit_option
from .records import fmt


def _number(value: float | None) -> str:
    """Six significant digits; ``—`` for a peak not computed (a dynamic one nobody asked for)."""
    return "—" if value is None else fmt(value, 6)


def render_limits(result: LimitsResult) -> str:
    """The binding limit, the shortest cycle, the peaks at it and at the planned cycle,
    and each limit's margin at the planned cycle."""
    plan, given = result.plan, result.limits.given()
    planned, shortest = result.at_planned, result.at_shortest
    reference = plan.reference
    lines = [
        f"{plan.name} on {reference.stride.name} ({reference.timing} timing): planned cycle "
        f"{plan.cycle_duration:.6g} s",
        f"binding limit: {result.binding} ({limit_option(result.binding)} "
        f"{given[result.binding]:g} {LIMIT_UNITS[result.binding]})",
        f"shortest cycle: {result.shortest_cycle:.6f} s ({result.factor:.6f} × the planned "
        f"cycle;", "  every slower, uniformly time-scaled cycle meets every limit too)",
        "",
    ]
    rows = [("quantity", "limit", f"at shortest ({result.shortest_cycle:.4f} s)",
             f"at planned ({plan.cycle_duration:.4g} s)", "margin at planned")]
    margins = planned.margins
    for q in LIMITED:
        limit = given.get(q)
        margin = "—" if limit is None else (f"{_number(margins[q])} "
                                            f"({margins[q] / limit:+.1%})")
        rows.append((f"{q.replace('_', ' ')} ({LIMIT_UNITS[q]})",
                     "—" if limit is None else _number(limit),
                     _number(shortest.peaks.of(q)), _number(planned.peaks.of(q)), margin))
    widths = [max(len(row[i]) for row in rows) for i in range(5)]
    for row in rows:
        lines.append("  ".join([row[0].ljust(widths[0]),
                                *(cell.rjust(w) for cell, w in zip(row[1:], widths[1:],
                                                                   strict=True))]).rstrip())
    violated = [q for q, m in margins.items() if m < 0]
    lines += ["", "the planned cycle meets every limit" if not violated else
              "the planned cycle violates " + ", ".join(limit_option(q) for q in violated)]
    if "torque_rate" in given and result.largest_acceleration_jump > 0:
        jump = result.model.inertia * math.radians(result.largest_acceleration_jump)
        lines.append(
            f"note: the acceleration of {plan.name} jumps at its knots, so its torque steps "
            f"there (by up to {_number(jump / result.factor**2)} N·m at the shortest cycle); "
            "the torque rate is taken between the steps")
    return "\n".join(lines) + "\n"
