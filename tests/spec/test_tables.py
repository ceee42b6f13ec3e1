"""Constraint tables: the data model, the TOML format, validation errors."""

from __future__ import annotations

from dataclasses import FrozenInstanceError
from fractions import Fraction

import pytest

import pspb_codegen
from pspb_codegen import Constraint, ConstraintTable, Segment, TableError
from pspb_codegen.spec.continuity import knot_continuity
from pspb_codegen.spec.toml_tables import parse_order, parse_tables

PAPER_LAYOUTS = {
    # Tables I-VI of the paper: (start, end, interior) orders per segment.
    "434-1": [("PVA", "PV", ""), ("PV", "PV", ""), ("PV", "PVA", "")],
    "434-2": [("PV", "PV", "P"), ("PV", "PV", ""), ("PV", "PV", "P")],
    "545-1": [("PVAJ", "PV", ""), ("PVA", "PV", ""), ("PVA", "PVA", "")],
    "545-2": [("PVA", "PVA", ""), ("PV", "PV", "P"), ("PVA", "PVA", "")],
    "656-1": [("PVAJ", "PVA", ""), ("PVA", "PVA", ""), ("PVA", "PVAJ", "")],
    "656-2": [("PVA", "PVA", "P"), ("PVA", "PVA", ""), ("PVA", "PVA", "P")],
}
DEGREES = {"434": (4, 3, 4), "545": (5, 4, 5), "656": (6, 5, 6)}


def one_segment(body: str, name: str = "t") -> str:
    return f'[[table]]\nname = "{name}"\n[[table.segment]]\n{body}\n'


def test_presets_are_the_papers_six_tables_then_the_coupled_ones():
    assert pspb_codegen.tables() == [*PAPER_LAYOUTS, "434-c", "545-c", "656-c", "cubic-c2"]
    for name, layout in PAPER_LAYOUTS.items():
        table = pspb_codegen.table(name)
        assert tuple(s.degree for s in table.segments) == DEGREES[name[:3]]
        for segment, (start, end, interior) in zip(table.segments, layout, strict=True):
            names = lambda cs: "".join("PVAJS"[c.order] for c in cs)  # noqa: E731
            assert (names(segment.start), names(segment.end), names(segment.interior)) == (
                start, end, interior)
            # Pm of the paper is the position at the segment's mid-point.
            assert all(c.at == Fraction(1, 2) for c in segment.interior)


def test_unknown_preset_lists_the_known_ones():
    with pytest.raises(KeyError, match="656-1"):
        pspb_codegen.table("999-9")


def test_spec_objects_are_frozen():
    table = pspb_codegen.table("434-1")
    with pytest.raises(FrozenInstanceError):
        table.name = "x"
    with pytest.raises(FrozenInstanceError):
        table.segments[0].degree = 9


def test_documented_example_parses(user_tables):
    table = user_tables["767-s"]
    assert [s.degree for s in table.segments] == [7, 6, 7]
    assert table.segments[1].interior == (Constraint(Fraction(1, 2), 0),)


@pytest.mark.parametrize(("text", "exact"), [
    ('"1/2"', Fraction(1, 2)), ("0.25", Fraction(1, 4)), ('"0.1"', Fraction(1, 10)),
    ("0.1", Fraction(1, 10)), ('"2/3"', Fraction(2, 3)),
])
def test_interior_fractions_stay_exact(text, exact):
    toml = one_segment(f'degree = 2\nstart = ["P"]\nend = ["P"]\n'
                       f'interior = [{{ at = {text}, order = "P" }}]')
    (table,) = parse_tables(toml, "x.toml")
    assert table.segments[0].interior[0].at == exact


@pytest.mark.parametrize(("value", "order"), [
    ("P", 0), ("V", 1), ("A", 2), ("J", 3), ("S", 4), ("s", 4), (5, 5), (8, 8), ("7", 7)])
def test_order_names_and_numbers(value, order):
    assert parse_order(value) == order


BAD_SEGMENTS = [
    # (segment body, words the message must contain)
    ('degree = 4\nstart = ["P", "V"]\nend = ["P", "V"]', ["needs 5 constraints", "gives 4"]),
    ('degree = 2\nstart = ["P", "V", "A"]\nend = ["P", "V"]', ["needs 3 constraints", "gives 5"]),
    ('degree = 2\nstart = ["P", "P"]\nend = ["P"]', ["duplicate constraint start P"]),
    ('degree = 1\nstart = ["V"]\nend = ["V"]', ["singular", "end V"]),
    ('degree = 3\nstart = ["P"]\nend = ["P"]\n'
     'interior = [{ at = "1/3", order = "V" }, { at = "2/3", order = "A" }]',
     ["singular", "A@2/3"]),
    ('degree = 2\nstart = ["P"]\nend = ["P"]\ninterior = [{ at = "3/2", order = "P" }]',
     ["interior position 3/2", "outside (0, 1)"]),
    ('degree = 2\nstart = ["P"]\nend = ["P"]\ninterior = [{ at = 0, order = "P" }]',
     ["interior position 0", "outside (0, 1)"]),
    ('degree = 2\nstart = ["P"]\nend = ["P"]\ninterior = [{ at = "1", order = "P" }]',
     ["outside (0, 1)"]),
    ('degree = 2\nstart = ["P"]\nend = ["P"]\ninterior = [{ at = "half", order = "P" }]',
     ["'half' is not a number"]),
    ('degree = 1\nstart = ["P"]\nend = ["X"]', ["unknown derivative order 'X'"]),
    ('degree = 1\nstart = ["P"]\nend = [9]', ["order 9 is outside 0..8"]),
    ('degree = 13\nstart = ["P"]\nend = ["P"]', ["degree 13 is outside", "0..12"]),
    ('degree = -1\nstart = []\nend = []', ["degree -1 is outside"]),
    ('degree = "4"\nstart = ["P"]\nend = ["P"]', ["degree '4' is not an integer"]),
    ('degree = 2\nstart = ["P", "J"]\nend = ["P"]', ["order 3", "identically zero"]),
    ('start = ["P"]\nend = ["P"]', ["missing degree"]),
    ('degree = 1\nstart = ["P"]\nend = ["P"]\nfinal = ["V"]', ["unknown segment key(s) final"]),
    ('degree = 1\nstart = "P"\nend = ["P"]', ["start must be a list"]),
]


@pytest.mark.parametrize(("body", "words"), BAD_SEGMENTS)
def test_bad_segment_is_located_and_explained(body, words):
    # The bad segment is the second one, after a valid one.
    toml = ('[[table]]\nname = "bad-1"\n[[table.segment]]\ndegree = 1\nstart = ["P"]\n'
            f'end = ["P"]\n[[table.segment]]\n{body}\n')
    with pytest.raises(TableError) as info:
        parse_tables(toml, "my/tables.toml")
    message = str(info.value)
    assert message.startswith("my/tables.toml: table bad-1: segment 2: "), message
    for word in words:
        assert word in message, message
    assert info.value.segment == 2 and info.value.table == "bad-1"


@pytest.mark.parametrize(("toml", "words"), [
    ('[[table]]\nname = "empty"\n', ["table empty", "no segments"]),
    ('[[table]]\nname = "a b"\n[[table.segment]]\ndegree = 0\nstart = ["P"]\n',
     ["'a b' is not allowed"]),
    ('[[table]]\nname = "x;import os"\n[[table.segment]]\ndegree = 0\nstart = ["P"]\n',
     ["is not allowed"]),
    ('[[table]]\nname = "../up"\n[[table.segment]]\ndegree = 0\nstart = ["P"]\n',
     ["is not allowed"]),
    ('[[table]]\ndescription = "no name"\n', ["entry 1 has no name"]),
    ('[[table]]\nname = "d"\ndescription = 3\n[[table.segment]]\ndegree = 0\nstart = ["P"]\n',
     ["description must be a string"]),
    ('[[table]]\nname = "k"\ncolour = "red"\n', ["unknown table key(s) colour"]),
    ('[table]\nname = "k"\n', ["no [[table]] entries"]),
    ("", ["no [[table]] entries"]),
    ('tables = 1\n', ["unknown top-level key(s) tables"]),
    ('[[table]]\nname = "ok"\n[[table.segment]]\ndegree = 0\nstart = ["P"]\n'
     '[[table]]\nname = "ok"\n[[table.segment]]\ndegree = 0\nend = ["P"]\n',
     ["table ok", "duplicate table name"]),
    ('[[table]]\nname = "a-1"\n[[table.segment]]\ndegree = 0\nstart = ["P"]\n'
     '[[table]]\nname = "a_1"\n[[table.segment]]\ndegree = 0\nend = ["P"]\n',
     ["table a_1", "module name pspb_a_1 collides with table a-1"]),
])
def test_bad_table_is_named_and_explained(toml, words):
    with pytest.raises(TableError) as info:
        parse_tables(toml, "f.toml")
    message = str(info.value)
    assert message.startswith("f.toml: "), message
    for word in words:
        assert word in message, message


def test_toml_syntax_error_gives_the_line():
    toml = '[[table]]\nname = "x"\n[[table.segment]]\ndegree = 1\nstart = ["P",\nend = ]\n'
    with pytest.raises(TableError, match=r"x\.toml: TOML syntax error: .*line 6"):
        parse_tables(toml, "x.toml")


def test_python_api_validates_like_toml():
    short = Segment(2, (Constraint(Fraction(0), 0), Constraint(Fraction(1), 0)))
    assert short.free == 1  # allowed in a segment: continuity may fill it
    with pytest.raises(TableError, match="segment 1: a degree-2 polynomial needs 3 constraints, "
                                         "the table gives 2"):
        ConstraintTable("short", (short,))
    with pytest.raises(TableError, match="needs 2 constraints, the table gives 3"):
        Segment(1, (Constraint(Fraction(0), 0), Constraint(Fraction(1), 0),
                    Constraint(Fraction(0), 1)))
    segment = Segment(1, (Constraint(Fraction(0), 0), Constraint(Fraction(1), 0)))
    with pytest.raises(TableError, match="not allowed"):
        ConstraintTable("bad name", (segment,))
    assert ConstraintTable("ok", (segment,)).module_name == "pspb_ok"


def test_singularity_is_decided_exactly():
    def cubic(at_a: Fraction) -> Segment:
        return Segment(3, (Constraint(Fraction(0), 0), Constraint(Fraction(1), 0),
                           Constraint(Fraction(1, 2), 0), Constraint(at_a, 2)))

    # P at 0, 1/2, 1 and A at 1/3 pin a cubic uniquely ...
    assert len(cubic(Fraction(1, 3)).matrix()) == 4
    # ... but A at 1/2 is implied: P(0) - 2 P(1/2) + P(1) = A(1/2) / 4 exactly.
    with pytest.raises(TableError, match=r"singular.*A@1/2 depends"):
        cubic(Fraction(1, 2))
    # On a quadratic A is constant and V(1) - V(0) = A.
    with pytest.raises(TableError, match=r"singular.*A@1/2"):
        Segment(2, (Constraint(Fraction(0), 1), Constraint(Fraction(1), 1),
                    Constraint(Fraction(1, 2), 2)))


@pytest.mark.parametrize(("name", "via_both", "via_left", "via_right", "boundary_both"), [
    # knot 1 (via point) and the phase boundary
    ("434-1", "PV", "", "", "PVA"),
    ("434-2", "PV", "", "", "PV"),
    ("545-1", "PV", "", "A", "PVA"),
    ("545-2", "PV", "A", "", "PVA"),
    ("656-1", "PVA", "", "", "PVAJ"),
    ("656-2", "PVA", "", "", "PVA"),
])
def test_knot_continuity_matches_the_papers_analysis(name, via_both, via_left, via_right,
                                                     boundary_both):
    table = pspb_codegen.table(name)
    report = knot_continuity(table)
    letters = lambda orders: "".join("PVAJS"[r] for r in orders)  # noqa: E731
    first = report[0]
    assert (letters(first.both), letters(first.left_only), letters(first.right_only)) == (
        via_both, via_left, via_right)
    assert letters(report[-1].both) == boundary_both
    assert first.continuity_class == len(via_both) - 1
