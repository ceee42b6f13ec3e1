"""What validation refuses besides the mathematics: names too long for a file name, interior
positions whose closed forms overflow double precision; refused in one line, nothing written."""

from __future__ import annotations

from fractions import Fraction

import pytest
from conftest import run_cli

from pspb_codegen.common.errors import TableError
from pspb_codegen.spec import Constraint, ConstraintTable, Segment, parse_tables

MAX_NAME_LENGTH = 100  # pspb_codegen.spec.bounds, as documented


def quartic(at: str, second: str | None = None) -> str:
    interior = f'{{ at = "{at}", order = "P" }}'
    if second is not None:
        interior += f', {{ at = "{second}", order = "V" }}'
    degree = 4 if second is None else 5
    return (f'[[table]]\nname = "q"\n[[table.segment]]\ndegree = {degree}\n'
            f'start = ["P", "V"]\nend = ["P", "V"]\ninterior = [{interior}]\n')


def refusal(text: str) -> str:
    with pytest.raises(TableError) as info:
        parse_tables(text, "t.toml")
    return str(info.value)


def test_a_name_longer_than_the_limit_is_refused_with_the_limit():
    cubic = Segment(3, (Constraint(Fraction(0), 0), Constraint(Fraction(0), 1),
                        Constraint(Fraction(1), 0), Constraint(Fraction(1), 1)))
    assert ConstraintTable("n" * MAX_NAME_LENGTH, (cubic,)).name == "n" * 100
    with pytest.raises(TableError) as info:
        ConstraintTable("n" * 300, (cubic,))
    message = str(info.value)
    assert "has 300 characters, at most 100 are allowed" in message
    assert "255-byte limit of a file name" in message and "\n" not in message
    assert len(message) < 300  # the name is cut short in the message


@pytest.mark.parametrize(("at", "second", "words"), [
    ("1e-300", None, "interior position of P@1e-300 is closer than 1/1000 to the segment's "
                     "start"),
    ("0.9999", None, "closer than 1/1000 to the segment's end"),
    ("1/2", "0.5005", "interior position of P@1/2 is closer than 1/1000 to the interior "
                      "position 1001/2000"),
    ("0.1234567", None, "interior position of P@1234567/10000000 has the denominator 10000000"),
])
def test_interior_positions_that_overflow_double_precision_are_refused(at, second, words):
    message = refusal(quartic(at, second))
    assert message.startswith("t.toml: table q: segment 1: ")
    assert words in message
    assert ("interior positions must be at least 1/1000 from the segment's ends and from each "
            "other, with a denominator of at most 1000000") in message
    assert "\n" not in message


@pytest.mark.parametrize("at", ["1/1000", "0.999", "0.123456", "1/3"])
def test_positions_within_the_rule_are_accepted(at):
    (table,) = parse_tables(quartic(at), "t.toml")
    assert table.segments[0].interior[0].at == Fraction(at)


def test_two_orders_may_share_one_position():
    (table,) = parse_tables(quartic("1/2", "1/2"), "t.toml")
    assert [c.at for c in table.segments[0].interior] == [Fraction(1, 2)] * 2


@pytest.mark.parametrize("case", ["long name", "tiny position"])
def test_build_refuses_them_in_one_line_before_writing_anything(case, tmp_path):
    text = (quartic("1/2").replace('"q"', '"' + "x" * 200 + '"') if case == "long name"
            else quartic("1e-300"))
    toml = tmp_path / "t.toml"
    toml.write_text(text, encoding="utf-8")
    out = tmp_path / "out"
    result = run_cli("build", str(toml), "--out", str(out))
    assert result.returncode == 2, result.stderr
    lines = result.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), result.stderr
    assert not out.exists()  # not even __init__.py
