"""report.md's findings on odd user tables: every sentence is true of the tables scored.

The tables are built with the real CLI (``build odd.toml --out DIR``) and scored with
``report --tables … --file odd.toml --kernels DIR``: one table of one segment; a degree-0
table (P pinned at each segment's start only), a degree-1 one, one that leaves P free at a
knot, beside a paper table.  Expected numbers come from ``independent.py`` (a dense numpy
solve of each table's constraints, read from the TOML text here, against a plain Fourier
fit of the stride); only the knot times are taken from ``metrics.json``, as inputs.
Nothing from ``pspb_codegen`` is imported.
"""

from __future__ import annotations

import json
import math
import re

import independent as ind
import numpy as np
import pytest
from conftest import run_cli

ODD_TOML = """
[[table]]
name = "one-seg"
description = "one quintic per phase"
[[table.segment]]
degree = 5
start = ["P", "V", "A"]
end = ["P", "V", "A"]

[[table]]
name = "step0"
description = "degree 0: a constant per segment, P pinned at its start only"
[[table.segment]]
degree = 0
start = ["P"]
[[table.segment]]
degree = 0
start = ["P"]
[[table.segment]]
degree = 0
start = ["P"]

[[table]]
name = "lin1"
description = "degree 1: straight lines through the knots"
[[table.segment]]
degree = 1
start = ["P"]
end = ["P"]
[[table.segment]]
degree = 1
start = ["P"]
end = ["P"]
[[table.segment]]
degree = 1
start = ["P"]
end = ["P"]

[[table]]
name = "vfree"
description = "the middle segment leaves P free at its end"
[[table.segment]]
degree = 3
start = ["P", "V"]
end = ["P", "V"]
[[table.segment]]
degree = 3
start = ["P", "V"]
end = ["V", "A"]
[[table.segment]]
degree = 3
start = ["P", "V"]
end = ["P", "V"]
"""
PAPER_656_1 = ind.preset_tables()["656-1"]
SPECS = {**ind.toml_tables(ODD_TOML), "656-1": PAPER_656_1}
MIXED = ("step0", "lin1", "vfree", "656-1")


def number(text: str) -> float:
    return float(text.replace(",", ""))


@pytest.fixture(scope="module")
def kernels(tmp_path_factory):
    folder = tmp_path_factory.mktemp("odd_tables")
    toml = folder / "odd.toml"
    toml.write_text(ODD_TOML, encoding="utf-8")
    run_cli("build", str(toml), "--out", str(folder / "k"), "-q", check=True)
    return toml, folder / "k"


def report(kernels, tmp_path_factory, *tables: str) -> tuple[dict, str]:
    toml, folder = kernels
    out = tmp_path_factory.mktemp("odd_report")
    run_cli("report", "--tables", *tables, "--file", str(toml), "--kernels", str(folder),
            "--out", str(out), check=True)
    return (json.loads((out / "metrics.json").read_text("utf-8")),
            (out / "report.md").read_text("utf-8"))


@pytest.fixture(scope="module")
def single(kernels, tmp_path_factory):
    return report(kernels, tmp_path_factory, "one-seg")


@pytest.fixture(scope="module")
def mixed(kernels, tmp_path_factory):
    return report(kernels, tmp_path_factory, *MIXED)


def expected(name: str, metrics: dict) -> dict:
    """Independent scores of one table at the knots the report placed (its via points)."""
    time, angle, _ = ind.stride("winter")
    reference = ind.Fourier.fit(time, angle).timed(1.0)  # paper timing: 1.0 s cycle
    via = [v["time_s"] for v in metrics["tables"][name]["via_points"]]
    knots = np.array([0.0, *via, 1.0])
    trajectory = ind.Piecewise(knots, ind.solve_table(SPECS[name], knots, reference))
    grid = np.linspace(0.0, 1.0, 101)
    error = trajectory(grid) - reference(grid)
    segment = trajectory.segment(grid)
    share = [float((error[segment == i] ** 2).sum() / (error**2).sum())
             for i in range(len(knots) - 1)]
    toe = int(np.argmin(np.abs(knots - 0.6)))  # toe-off at 0.6 of the paper's cycle
    longest = [max(phase, key=lambda i: knots[i + 1] - knots[i])
               for phase in (range(toe), range(toe, len(knots) - 1))]
    at_knots = max(np.abs(trajectory(knots, 0, side) - reference(knots)).max()
                   for side in ("left", "right"))
    inner = knots[1:-1]
    return {"rmse": math.sqrt(np.mean(error**2)), "longest_share": sum(share[i] for i in longest),
            "knot_error": float(at_knots),
            "position_jump": float(np.abs(trajectory(inner) - trajectory(inner, 0, "left")).max()),
            "jerk_rmse": math.sqrt(np.mean((trajectory(grid, 3) - reference(grid, 3)) ** 2))}


def bullet(text: str, title: str) -> str:
    return next(line for line in text.splitlines() if line.startswith(f"- **{title}"))


def findings(text: str) -> str:
    return text.split("## Findings", 1)[1].split("\n## ", 1)[0]


def assert_no_same_figure_extremes(text: str) -> None:
    """No "lowest for X … highest for X", no "best X, worst X", no range a–a."""
    for line in findings(text).splitlines():
        assert not re.search(r"lowest for (\S+) .*highest for \1 ", line), line
        assert not re.search(r"[Bb]est (\S+) .*worst \1 ", line), line
        assert not re.search(r"(?<![\d.])([\d.,]+%?)–\1(?![\d.])", line), line
        assert "()" not in line, line


def test_one_table_of_one_segment(single):
    metrics, text = single
    want = expected("one-seg", metrics)
    position = bullet(text, "Position.")
    printed = re.search(r"Position RMSE of one-seg: ([\d.,]+)°\.", position)
    assert printed and number(printed.group(1)) == pytest.approx(want["rmse"], rel=1e-3)
    assert "one-seg pins P at both ends of each of its segments" in position
    share = re.search(r"which carry ([\d.]+)% of the squared position error", position)
    assert share and float(share.group(1)) == pytest.approx(100 * want["longest_share"],
                                                           abs=0.051)
    # the polynomial there is the table's: degree 5, pinned at its ends only
    assert "a degree-5 polynomial pinned only at its ends can follow" in position
    assert "degree-3 to 5" not in text
    assert "Integrated squared jerk of one-seg: " in bullet(text, "Smoothness.")
    assert "the peak torque rate of one-seg: " in bullet(text, "Torque.")
    assert_no_same_figure_extremes(text)
    # the Wirtinger bound of our table is its own: its longest segment over π
    via = [v["time_s"] for v in metrics["tables"]["one-seg"]["via_points"]]
    longest = np.diff([0.0, *via, 1.0]).max()
    assert metrics["paper_checks"]["ours"]["one-seg"]["bound_s"] == pytest.approx(
        longest / math.pi, rel=1e-12)


def test_degree_0_and_1_and_a_table_that_leaves_p_free(mixed):
    metrics, text = mixed
    want = {name: expected(name, metrics) for name in MIXED}
    position = bullet(text, "Position.")
    assert "Every table" not in position and "interpolates" not in position
    assert "lin1 and 656-1 pin P at both ends of each of their segments" in position
    for name, where in (("step0", "the end of every segment"), ("vfree", "the end of segment 2")):
        printed = re.search(rf"{name} leaves P free at {where}, so it misses the reference by up "
                            r"to ([\d.,]+)° at a knot", position)
        assert printed, name
        assert want[name]["knot_error"] > 1  # degrees: the sentence is about a real miss
        assert number(printed.group(1)) == pytest.approx(want[name]["knot_error"], rel=1e-3)
        jump = re.search(rf"- \*\*{name}: position jumps at [^*]+\*\* \(largest ([\d.,]+) deg\)",
                         text)
        assert jump and number(jump.group(1)) == pytest.approx(want[name]["position_jump"],
                                                               rel=1e-3), name
    best = min(MIXED, key=lambda n: want[n]["rmse"])
    worst = max(MIXED, key=lambda n: want[n]["rmse"])
    extremes = re.search(r"Position RMSE is lowest for (\S+) \(([\d.]+)\) and highest for (\S+) "
                         r"\(([\d.]+)°\)", position)
    assert extremes and (extremes.group(1), extremes.group(3)) == (best, worst)
    assert number(extremes.group(2)) == pytest.approx(want[best]["rmse"], rel=1e-3)
    assert number(extremes.group(4)) == pytest.approx(want[worst]["rmse"], rel=1e-3)
    # what each table puts on its long segments: degree and where it is pinned
    assert "a polynomial of degree 1, 3 or 5 pinned only at its ends (lin1, vfree, 656-1)" \
        in position
    assert "a constant pinned only at its start (step0)" in position
    smoothness = bullet(text, "Smoothness.")
    assert "step0 and lin1 have no segment of degree 3 or more" in smoothness
    jerk = re.search(r"Jerk RMSE against the reference: ([\d,]+)–([\d,]+) deg/s³", smoothness)
    values = [want[n]["jerk_rmse"] for n in MIXED]
    assert jerk and number(jerk.group(1)) == pytest.approx(min(values), rel=1e-3)
    assert number(jerk.group(2)) == pytest.approx(max(values), rel=1e-3)
    assert_no_same_figure_extremes(text)
