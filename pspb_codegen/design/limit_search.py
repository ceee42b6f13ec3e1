"""The shortest cycle one limit allows: the type, and the search for a dynamic limit.

Split from :mod:`.limits` (which re-exports both): :func:`search` steps down
from a proven upper end of the time-scaling factor ``s`` to the first
violation, then solves the crossing by Brent's method; it knows nothing of
plans or the hip model, only a peak as a function of ``s``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

#: The search for a dynamic limit steps down from its proven upper end by this
#: factor until the limit is violated (2**(1/16) ≈ 4.4 % of the cycle per step).
SCAN_RATIO = 2.0 ** (1.0 / 16.0)
#: Relative tolerance of the cycle found by the search (Brent's method).
RELATIVE_TOLERANCE = 1e-10
#: A scan that finds no violation this far below its upper end stops: the
#: limit does not bound the cycle.
SCAN_FLOOR = 1e-9

@dataclass(frozen=True)
class LimitSolution:
    """The shortest cycle one limit allows.

    Attributes
    ----------
    quantity, limit : str, float
    factor : float
        Its time-scaling factor ``s`` (shortest cycle / planned cycle).
    method : str
        ``"closed form"`` or ``"search"``.
    bracket, upper : tuple of float, float
        Search: the factors ``(a, b)`` the root was solved in (violated at ``a``,
        met at ``b``) and the proven upper end (the limit holds at every
        ``s ≥ upper``); closed form: ``(s, s)`` and ``s``.
    evaluations : int
        Peak evaluations the search made (0 for a closed form).
    """

    quantity: str
    limit: float
    factor: float
    method: str
    bracket: tuple[float, float]
    upper: float
    evaluations: int


def search(peak: Callable[[float], float], limit: float, upper: float,
           quantity: str = "", floor: float | None = None) -> LimitSolution:
    """The smallest ``s`` with ``peak(s') ≤ limit`` for every ``s' ≥ s`` (as far as a scan
    in steps of :data:`SCAN_RATIO` below the proven ``upper`` end can tell).

    ``peak(s) ≤ limit`` must hold for every ``s ≥ upper``.  Steps down from
    ``upper`` to the first violation ``a``, then solves ``peak(s) = limit`` on
    ``[a, a·SCAN_RATIO]`` by Brent's method.  Once the limit has held down to
    below ``floor`` (default :data:`SCAN_FLOOR` × ``upper``) the scan stops:
    factor 0, bracket ``(0, lowest s that held)``.
    """
    count = 0
    floor = SCAN_FLOOR * upper if floor is None else floor

    def excess(s: float) -> float:
        nonlocal count
        count += 1
        return peak(s) - limit

    from scipy.optimize import brentq

    met = upper
    while True:
        if met < floor:
            return LimitSolution(quantity, limit, 0.0, "search", (0.0, met), upper, count)
        below = met / SCAN_RATIO
        if excess(below) > 0:
            break
        met = below
    factor = brentq(excess, below, met, xtol=RELATIVE_TOLERANCE * below,
                    rtol=RELATIVE_TOLERANCE)
    return LimitSolution(quantity, limit, float(factor), "search", (below, met), upper, count)
