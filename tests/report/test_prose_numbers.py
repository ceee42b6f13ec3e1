"""Numbers written one way in what report, fit and limits write.

* Knot times in the JSON records are the decimal ones: 0.68, not 0.6799999999999999
  (docs/reference.md, *Records*): pinned against the decimal products of the inputs,
  computed here with :class:`decimal.Decimal`.
* Thousands are separated in every text (report.md, fit.md, limits' output).
* A count of one takes the singular: "1 candidate knot set", "1 harmonic".

Everything runs through the CLI; nothing from ``pspb_codegen`` is imported.
"""

from __future__ import annotations

import json
import re
from decimal import Decimal

import pytest
from conftest import run_cli

#: The paper's knots, as decimals: a 1.0 s cycle, toe-off at 0.6, via points at 20 % and
#: 80 % of each phase.
PAPER_KNOTS = [0.0, 0.12, 0.48, 0.6, 0.68, 0.92, 1.0]
#: Four or more digits in a row that do not follow a digit, a point or a letter: an
#: integer part without separators (decimals such as 0.123456 and names such as A1 pass).
UNSEPARATED = re.compile(r"(?<![\d.,\w])\d{4,}(?!\d)")
#: A count of one before a plural noun of the texts.
ONE_PLURAL = re.compile(r"(?<![\d.,])1 (candidates|harmonics|samples|tables|segments|knots|"
                        r"candidate knot sets|interior points)\b")


def decimal_knots(cycle: str, toe_off: str) -> list[float]:
    """The knots of a 3-segment phase from decimal inputs, exactly, then as floats."""
    cycle_, split = Decimal(cycle), Decimal(cycle) * Decimal(toe_off)
    swing = cycle_ - split
    return [float(k) for k in (Decimal(0), Decimal("0.2") * split, Decimal("0.8") * split, split,
                               split + Decimal("0.2") * swing, split + Decimal("0.8") * swing,
                               cycle_)]


@pytest.fixture(scope="module")
def data_report(tmp_path_factory):
    """656-1 on Winter's stride with its own timing (0.98712 s, toe-off 0.609), 1 harmonic."""
    out = tmp_path_factory.mktemp("numbers_report")
    run_cli("report", "--tables", "656-1", "--timing", "data", "--harmonics", "1",
            "--out", str(out), check=True)
    return (out / "metrics.json").read_text("utf-8"), (out / "report.md").read_text("utf-8")


@pytest.fixture(scope="module")
def one_candidate(tmp_path_factory):
    """A fit of the derivatives only: one candidate knot set, the paper's knots."""
    out = tmp_path_factory.mktemp("numbers_fit")
    run_cli("fit", "--table", "545-2", "--free", "derivatives", "--out", str(out), check=True)
    return (out / "fit.json").read_text("utf-8"), (out / "fit.md").read_text("utf-8")


def test_metrics_json_knots_are_the_decimal_ones(data_report):
    text, _ = data_report
    record = json.loads(text)
    # Winter's stride lasts 0.98712 s (its CSV's last time); its toe-off is 0.609
    knots = decimal_knots("0.98712", "0.609")
    assert record["reference"]["knots_s"] == knots
    assert [v["time_s"] for v in record["tables"]["656-1"]["via_points"]] == knots[1:-1]
    assert record["reference"]["cycle_duration_s"] == 0.98712
    assert "0.6783488639999999" not in text and "0.678348864," in text


def test_fit_json_knots_are_the_paper_ones(one_candidate):
    text, _ = one_candidate
    record = json.loads(text)
    assert record["evaluations"] == 1
    for side in ("initial", "fitted"):
        assert record[side]["knots_s"] == PAPER_KNOTS, side
    assert record["reference"]["knots_s"] == PAPER_KNOTS
    assert "0.6799999999999999" not in text


def test_one_candidate_and_one_harmonic_are_singular(one_candidate, data_report):
    _, fit_md = one_candidate
    _, report_md = data_report
    assert "1 candidate knot set scored in" in fit_md
    assert "1 harmonic;" in report_md and "the report's 101 samples" in fit_md
    for text in (fit_md, report_md):
        assert not ONE_PLURAL.search(text), ONE_PLURAL.search(text)


def test_thousands_are_separated_in_every_text(one_candidate, data_report, tmp_path):
    _, fit_md = one_candidate
    _, report_md = data_report
    limits = run_cli("limits", "--table", "656-1", "--max-jerk", "60000", "--max-torque", "40",
                     "--json", str(tmp_path / "limits.json"), check=True).stdout
    at_planned = json.loads((tmp_path / "limits.json").read_text("utf-8"))["at_planned"]
    assert at_planned["cycle_s"] == 1.0
    # each text has numbers of four digits and more: the check is not empty
    for name, text in (("fit.md", fit_md), ("report.md", report_md), ("limits", limits)):
        assert re.search(r"\d,\d{3}", text), name
        assert not ONE_PLURAL.search(text), name
        found = [m.group(0) for m in UNSEPARATED.finditer(text)]
        assert not found, (name, found)
