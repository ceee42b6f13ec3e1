"""Stage 1 of the pipeline: the constraint-table specification.

A :class:`ConstraintTable` is an ordered list of :class:`Segment` objects
(one gait *phase*); each segment is a polynomial of a given degree pinned by
``degree + 1`` :class:`Constraint` objects.  Everything here is frozen and
validated on construction, so a table that exists is a table that can be
compiled: the constraint matrix of every segment is square and nonsingular,
decided exactly on rational numbers.

Nothing in this module imports SymPy; building and validating a table is
cheap enough to do at import time of a user's script.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from fractions import Fraction
from math import factorial

from ..common import TableError
from .bounds import name_length_problem, position_problem, position_text, short

#: Names accepted for derivative orders (P = position ... S = snap).
ORDER_NAMES: dict[str, int] = {"P": 0, "V": 1, "A": 2, "J": 3, "S": 4}
#: Highest derivative order a constraint may pin.
MAX_ORDER = 8
#: Allowed polynomial degrees, inclusive.  Above 12 the monomial basis on
#: [0, 1] is too ill-conditioned for double-precision kernels to be trusted.
MIN_DEGREE, MAX_DEGREE = 0, 12

_NAME_RE = re.compile(r"^[A-Za-z0-9_-]+$")
_START, _END = Fraction(0), Fraction(1)


def identifier(name: str) -> str:
    """A table name with every character outside ``[0-9A-Za-z]`` turned into ``_``.

    The one rule for every identifier derived from a table name: Python module
    names, C symbol prefixes and file names.
    """
    return re.sub(r"[^0-9A-Za-z]", "_", name)


def module_name(name: str) -> str:
    """Name of the generated kernel module of table ``name``, e.g. ``pspb_656_1``."""
    return f"pspb_{identifier(name)}"


def check_name(name: object, source: str | None = None) -> None:
    """Raise :class:`TableError` unless ``name`` is a valid table name (letters, digits,
    ``-`` and ``_``, at most :data:`~.bounds.MAX_NAME_LENGTH` of them)."""
    if not isinstance(name, str) or not _NAME_RE.match(name):
        raise TableError(
            f"table name {short(name)} is not allowed: use letters, digits, '-' and '_' only",
            source=source,
        )
    problem = name_length_problem(name)
    if problem:
        raise TableError(problem, source=source)


def order_name(order: int) -> str:
    """Return the short name of a derivative order (``P``, ``V``, ... or ``D5``)."""
    for name, value in ORDER_NAMES.items():
        if value == order:
            return name
    return f"D{order}"


@dataclass(frozen=True, order=True)
class Constraint:
    """One pinned derivative of a segment.

    Attributes
    ----------
    at : Fraction
        Normalised position within the segment: 0 (start), 1 (end) or an
        interior fraction strictly between them.
    order : int
        Derivative order (0 = position P, 1 = velocity V, 2 = A, 3 = J, 4 = S).
    """

    at: Fraction
    order: int

    @property
    def kind(self) -> str:
        """``"start"``, ``"end"`` or ``"interior"``."""
        if self.at == _START:
            return "start"
        if self.at == _END:
            return "end"
        return "interior"

    def label(self) -> str:
        """Human-readable label, e.g. ``start A`` or ``P@1/2``."""
        if self.kind == "interior":
            return f"{order_name(self.order)}@{self.at}"
        return f"{self.kind} {order_name(self.order)}"

    def row(self, degree: int) -> tuple[Fraction, ...]:
        """Row of the normalised constraint matrix.

        Entry ``j`` is ``d^r/ds^r s^j`` at ``s = at``, i.e.
        ``j!/(j-r)! * at**(j-r)`` (zero for ``j < r``).
        """
        return tuple(
            Fraction(factorial(j), factorial(j - self.order)) * self.at ** (j - self.order)
            if j >= self.order
            else Fraction(0)
            for j in range(degree + 1)
        )


@dataclass(frozen=True)
class Segment:
    """A polynomial segment and the constraints that pin it.

    Constraints keep the order in which they were declared: start ones, then
    end ones, then interior ones (the order of the ``interior`` array).
    """

    degree: int
    constraints: tuple[Constraint, ...]

    def __post_init__(self) -> None:
        _validate_segment(self)

    @property
    def free(self) -> int:
        """Coefficients its own constraints leave open (filled by continuity)."""
        return self.degree + 1 - len(self.constraints)

    @property
    def start(self) -> tuple[Constraint, ...]:
        return tuple(c for c in self.constraints if c.kind == "start")

    @property
    def end(self) -> tuple[Constraint, ...]:
        return tuple(c for c in self.constraints if c.kind == "end")

    @property
    def interior(self) -> tuple[Constraint, ...]:
        return tuple(c for c in self.constraints if c.kind == "interior")

    def matrix(self) -> tuple[tuple[Fraction, ...], ...]:
        """The exact normalised constraint matrix ``M`` (one row per constraint)."""
        return tuple(c.row(self.degree) for c in self.constraints)

    def layout(self) -> str:
        """Compact layout, e.g. ``deg 4: start P,V,A | end P,V``."""

        def names(cs: tuple[Constraint, ...]) -> str:
            return ",".join(order_name(c.order) for c in cs) or "-"

        text = f"deg {self.degree}: start {names(self.start)} | end {names(self.end)}"
        if self.interior:
            text += " | " + " ".join(c.label() for c in self.interior)
        return text


@dataclass(frozen=True)
class Coupling:
    """Orders declared continuous at an inner knot of a phase.

    Instead of being given, derivative ``r`` at knot ``knot`` (between
    segments ``knot`` and ``knot + 1``, 1-based) is left unknown and required
    equal on both sides; all segments of a phase are then solved jointly.
    """

    knot: int
    orders: tuple[int, ...]


@dataclass(frozen=True)
class ConstraintTable:
    """A validated constraint table: the segments of one phase.

    A table *tiles*: a trajectory over ``k`` phases has ``k * len(segments)``
    segments and ``k * len(segments) + 1`` knots (a gait cycle is two phases,
    stance then swing).

    Attributes
    ----------
    name : str
        Letters, digits, ``-`` and ``_`` only.
    segments : tuple of Segment
    description : str
        Free text; it reaches generated code only as an inert string literal.
    source : str
        Where the table was defined (a TOML path, or ``preset``).
    """

    name: str
    segments: tuple[Segment, ...]
    description: str = ""
    source: str = field(default="", compare=False)
    couplings: tuple[Coupling, ...] = ()

    def __post_init__(self) -> None:
        check_name(self.name, self.source)
        if not self.segments:
            raise TableError("the table has no segments", source=self.source, table=self.name)
        try:
            _validate_couplings(self)
        except TableError as exc:
            raise exc.located(source=self.source, table=self.name) from None

    @property
    def coupled(self) -> bool:
        """Whether the segments of a phase are solved jointly."""
        return bool(self.couplings)

    @property
    def compile_cost(self) -> tuple[bool, int]:
        """A sort key of how long the table takes to derive and to compile (coupled tables,
        then higher total degree, cost more): parallel work starts with the costly ones."""
        return self.coupled, sum(segment.degree for segment in self.segments)

    def continuous_orders(self, knot: int) -> tuple[int, ...]:
        """Orders declared continuous at inner knot ``knot`` of a phase."""
        return next((c.orders for c in self.couplings if c.knot == knot), ())

    @property
    def identifier(self) -> str:
        """The name as an identifier, see :func:`identifier`."""
        return identifier(self.name)

    @property
    def module_name(self) -> str:
        """Name of the generated Python module, e.g. ``pspb_656_1``."""
        return module_name(self.name)

    @property
    def max_degree(self) -> int:
        return max(s.degree for s in self.segments)

    @property
    def state_columns(self) -> int:
        """Columns of ``states`` the kernels read: highest knot order + 1."""
        orders = [c.order for s in self.segments for c in s.start + s.end]
        return max(orders, default=0) + 1

    @property
    def interior_per_phase(self) -> int:
        return sum(len(s.interior) for s in self.segments)


def _validate_segment(segment: Segment) -> None:
    degree = segment.degree
    if isinstance(degree, bool) or not isinstance(degree, int):
        raise TableError(f"degree {degree!r} is not an integer")
    if not MIN_DEGREE <= degree <= MAX_DEGREE:
        raise TableError(
            f"degree {degree} is outside the supported range {MIN_DEGREE}..{MAX_DEGREE}"
        )
    if len(segment.constraints) > degree + 1:
        raise _count_error(segment)
    seen: set[Constraint] = set()
    for c in segment.constraints:
        if not 0 <= c.at <= 1:
            raise TableError(f"interior position {c.at} of {c.label()} is outside (0, 1)")
        if c.kind == "interior":
            problem = position_problem(f"{order_name(c.order)}@{position_text(c.at)}", c.at,
                                       [other.at for other in segment.constraints])
            if problem:
                raise TableError(problem)
        if c in seen:
            raise TableError(f"duplicate constraint {c.label()}")
        seen.add(c)
        if c.order > degree:
            raise TableError(
                f"constraint {c.label()} asks for derivative order {c.order} of a degree-{degree} "
                "polynomial, which is identically zero"
            )
    dependent = _first_dependent_row(segment.matrix())
    if dependent is not None:
        c = segment.constraints[dependent]
        raise TableError(
            f"the constraints do not determine a unique polynomial (singular system): "
            f"{c.label()} depends on the constraints listed before it"
        )


#: Durations at which a coupled system is tested for singularity, exactly:
#: distinct, non-round rationals, so no accidental symmetry makes a regular
#: system look singular.
_GENERIC_DURATIONS = (Fraction(7, 5), Fraction(11, 13), Fraction(17, 19), Fraction(23, 29),
                      Fraction(31, 37), Fraction(41, 43), Fraction(47, 53), Fraction(59, 61))


def _validate_couplings(table: ConstraintTable) -> None:
    segments = table.segments
    seen_knots: set[int] = set()
    for coupling in table.couplings:
        where = f"knot {coupling.knot}"
        if not 1 <= coupling.knot < len(segments):
            raise TableError(f"{where}: continuity can only be declared at an inner knot of "
                             f"the phase (1..{len(segments) - 1})")
        if coupling.knot in seen_knots:
            raise TableError(f"{where}: declared twice")
        seen_knots.add(coupling.knot)
        if len(set(coupling.orders)) != len(coupling.orders) or not coupling.orders:
            raise TableError(f"{where}: continuous orders must be distinct and not empty")
        left, right = segments[coupling.knot - 1], segments[coupling.knot]
        for r in coupling.orders:
            name = order_name(r)
            if r in {c.order for c in left.end}:
                raise TableError(f"{where}: {name} is declared continuous but segment "
                                 f"{coupling.knot} also gives end {name}")
            if r in {c.order for c in right.start}:
                raise TableError(f"{where}: {name} is declared continuous but segment "
                                 f"{coupling.knot + 1} also gives start {name}")
            if r > min(left.degree, right.degree):
                raise TableError(f"{where}: {name} continuity between degrees {left.degree} "
                                 f"and {right.degree} is not possible")
    if not table.couplings:
        for number, segment in enumerate(segments, 1):
            if segment.free:
                error = _count_error(segment, hint=" (or declare orders continuous at its "
                                     "knots with [[table.knot]])")
                raise TableError(error.problem, segment=number)
        return
    unknowns = sum(s.degree + 1 for s in segments)
    given = sum(len(s.constraints) for s in segments)
    continuity = sum(len(c.orders) for c in table.couplings)
    if given + continuity != unknowns:
        raise TableError(
            f"the coupled system has {given + continuity} equations ({given} given constraints "
            f"+ {continuity} continuity conditions) for {unknowns} coefficients")
    rows, labels = coupled_matrix(table, _GENERIC_DURATIONS[:len(segments)])
    dependent = _first_dependent_row(rows)
    if dependent is not None:
        raise TableError(f"the coupled system is singular (decided exactly at generic "
                         f"durations): {labels[dependent]} depends on the equations before it")


def coupled_matrix(table: ConstraintTable, durations) -> tuple[list[tuple], list[str]]:
    """The joint system of one phase in normalised coefficients, with row labels.

    Columns: the normalised coefficients of segment 1, then 2, ...  Rows: the
    given constraints of each segment, then for each continuous order r at
    knot k: ``D_r(1)·c_k T_(k+1)^r - D_r(0)·c_(k+1) T_k^r = 0`` (continuity of
    the physical derivative, multiplied through by ``T_k^r T_(k+1)^r``).
    """
    offsets = [sum(s.degree + 1 for s in table.segments[:i]) for i in range(len(table.segments))]
    width = sum(s.degree + 1 for s in table.segments)
    rows, labels = [], []
    for i, segment in enumerate(table.segments):
        for c in segment.constraints:
            row = [Fraction(0)] * width
            row[offsets[i]:offsets[i] + segment.degree + 1] = c.row(segment.degree)
            rows.append(tuple(row))
            labels.append(f"segment {i + 1}: {c.label()}")
    for coupling in table.couplings:
        i = coupling.knot - 1
        left, right = table.segments[i], table.segments[i + 1]
        for r in coupling.orders:
            row = [Fraction(0)] * width
            end = Constraint(Fraction(1), r).row(left.degree)
            start = Constraint(Fraction(0), r).row(right.degree)
            for j, value in enumerate(end):
                row[offsets[i] + j] += value * durations[i + 1] ** r
            for j, value in enumerate(start):
                row[offsets[i + 1] + j] -= value * durations[i] ** r
            rows.append(tuple(row))
            labels.append(f"knot {coupling.knot}: {order_name(r)} continuity")
    return rows, labels


def _count_error(segment: Segment, hint: str = "") -> TableError:
    given = ", ".join(c.label() for c in segment.constraints) or "none"
    return TableError(
        f"a degree-{segment.degree} polynomial needs {segment.degree + 1} constraints, "
        f"the table gives {len(segment.constraints)} ({given}){hint}"
    )


def _first_dependent_row(rows: tuple[tuple[Fraction, ...], ...]) -> int | None:
    """Index of the first row linearly dependent on earlier rows, else None.

    Exact incremental Gaussian elimination on rationals: each row is reduced
    against the pivots found so far; a row that reduces to zero is dependent.
    """
    pivots: list[tuple[int, list[Fraction]]] = []
    for index, row in enumerate(rows):
        work = list(row)
        for col, pivot_row in pivots:
            if work[col]:
                factor = work[col] / pivot_row[col]
                work = [a - factor * b for a, b in zip(work, pivot_row, strict=True)]
        col = next((j for j, a in enumerate(work) if a), None)
        if col is None:
            return index
        pivots.append((col, work))
    return None
