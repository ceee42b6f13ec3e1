"""Segment tables: the shipped one is Winter's, and every bad table is refused in one line."""

from __future__ import annotations

import csv
import io

import pytest
from conftest import SHARED

from pspb_codegen.spec import (
    LEG_SEGMENTS,
    WINTER_LENGTH_FRACTIONS,
    SegmentError,
    parse_segment_table,
    read_segment_table,
    winter_segment_table,
)

SHARED_TABLE = SHARED / "gait" / "winter_segment_parameters.csv"
HEADER = "Segment,Definition,Mass,CM prox,CM dist,Rg CM,Rg prox,Rg dist"
ROWS = {"Foot": "Foot,LMAL-MT2,0.0145,0.5,0.5,0.475,0.69,0.69",
        "Leg": "Leg,KJC-MMAL,0.0465,0.433,0.567,0.302,0.528,0.643",
        "Thigh": "Thigh,GTR-KJC,0.1,0.433,0.567,0.323,0.54,0.653"}


def table(*rows: str, header: str = HEADER) -> str:
    return "\n".join((header, *rows)) + "\n"


@pytest.mark.skipif(not SHARED_TABLE.exists(), reason="shared/gait not present")
def test_the_shipped_table_is_the_shared_one_read_with_csv():
    with open(SHARED_TABLE, newline="", encoding="utf-8") as f:
        expected = {row["Segment"]: row for row in csv.DictReader(f)}
    shipped = winter_segment_table()
    assert [r.name for r in shipped.rows] == list(expected)
    for row in shipped.rows:
        given = expected[row.name]
        for value, column in ((row.mass, "Mass"), (row.com_proximal, "CM prox"),
                              (row.com_distal, "CM dist"), (row.gyration_com, "Rg CM")):
            assert value == pytest.approx(float(given[column]), nan_ok=True)


def test_the_leg_rows():
    leg = winter_segment_table().leg()
    assert (leg["thigh"].mass, leg["shank"].mass, leg["foot"].mass) == (0.1, 0.0465, 0.0145)
    assert (leg["thigh"].com_proximal, leg["shank"].gyration_com) == (0.433, 0.302)
    assert leg["shank"].name == "Leg" and LEG_SEGMENTS == ("Thigh", "Leg", "Foot")


def test_winters_length_fractions():
    """Winter (2009), Fig. 4.1: hip 0.530 H, knee 0.285 H, ankle 0.039 H above the floor."""
    assert WINTER_LENGTH_FRACTIONS["thigh"] == pytest.approx(0.530 - 0.285)
    assert WINTER_LENGTH_FRACTIONS["shank"] == pytest.approx(0.285 - 0.039)
    assert WINTER_LENGTH_FRACTIONS["ankle_height"] == 0.039
    assert WINTER_LENGTH_FRACTIONS["foot_length"] == 0.152


def test_other_rows_may_hold_nan_and_columns_any_order():
    header = "Rg dist,Segment,Mass,Definition,CM prox,CM dist,Rg CM,Rg prox"
    rows = [",".join((r.split(",")[7], r.split(",")[0], r.split(",")[2], r.split(",")[1],
                      *r.split(",")[3:7])) for r in ROWS.values()]
    parsed = parse_segment_table(table(*rows, "NaN,Thorax,0.216,C7T1-T12L1-DIAP,0.82,0.18,"
                                       "NaN,NaN", header=header), "t.csv")
    assert parsed.segment("thigh").gyration_distal == 0.653
    assert parsed.segment("Thorax").mass == 0.216


@pytest.mark.parametrize(("text", "message"), [
    (table(ROWS["Foot"], ROWS["Leg"]), "t.csv: no 'Thigh' segment"),
    (table(ROWS["Foot"], ROWS["Leg"], ROWS["Thigh"].replace("0.1,", "1.2,", 1)),
     "t.csv: row 4 (Thigh), column Mass: 1.2 is not a fraction in (0, 1)"),
    (table(ROWS["Foot"], ROWS["Leg"].replace(",0.302,", ",0,"), ROWS["Thigh"]),
     "t.csv: row 3 (Leg), column Rg CM: 0.0 is not a fraction in (0, 1)"),
    (table(ROWS["Foot"].replace(",0.475,", ",NaN,"), ROWS["Leg"], ROWS["Thigh"]),
     "t.csv: row 2 (Foot), column Rg CM: nan is not a fraction in (0, 1)"),
    (table(ROWS["Foot"], ROWS["Leg"].replace("0.0465", "heavy"), ROWS["Thigh"]),
     "t.csv: row 3 (Leg), column Mass: 'heavy' is not a number"),
    (table(ROWS["Foot"], ROWS["Leg"], ROWS["Thigh"].replace("0.567", "0.467", 1)),
     "t.csv: row 4 (Thigh), columns CM prox and CM dist: they add up to 0.9, not 1"),
    (table(*(r.rsplit(",", 1)[0] for r in ROWS.values()), header=HEADER.rsplit(",", 1)[0]),
     "t.csv: no column Rg dist"),
    (table(ROWS["Foot"], ROWS["Foot"], ROWS["Leg"], ROWS["Thigh"]),
     "t.csv: row 3: segment 'Foot' is given twice"),
    (table(ROWS["Foot"] + ",1", ROWS["Leg"], ROWS["Thigh"]),
     "t.csv: row 2 has 9 cells for 8 columns"),
    ("", "t.csv: the file is empty"),
])
def test_bad_tables_are_refused_in_one_line(text, message):
    with pytest.raises(SegmentError) as caught:
        parse_segment_table(text, "t.csv")
    assert str(caught.value).startswith(message)
    assert "\n" not in str(caught.value)


def test_reading_a_file(tmp_path):
    path = tmp_path / "mine.csv"
    path.write_text(table(*ROWS.values()), encoding="utf-8")
    assert read_segment_table(path).segment("Foot").mass == 0.0145
    with pytest.raises(SegmentError, match="no such file"):
        read_segment_table(tmp_path / "absent.csv")
    path.write_bytes(b"\xff\xfe")
    with pytest.raises(SegmentError, match="not UTF-8"):
        read_segment_table(path)
    rewritten = io.StringIO()
    csv.writer(rewritten).writerows([HEADER.split(",")])
    path.write_text(rewritten.getvalue(), encoding="utf-8")
    with pytest.raises(SegmentError, match="no 'Thigh' segment"):
        read_segment_table(path)
