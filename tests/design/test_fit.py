"""What `fit` writes, against routes that share no code with it.

The fits run once per module through the command line's entry point
(``cli.main(["fit", ...])``, in this process to share numba's loaded kernels).
Every check reads ``fit.json`` and recomputes from it with ``independent.py``
(the stride CSV, a plain least-squares Fourier fit, the tables read from the
preset TOML) and the independent solver of ``independent_fit.py``: one
``numpy.linalg.solve`` per segment of the constraints the table defines, with
the values ``fit.json`` gives.  Nothing from ``pspb_codegen`` computes an expected value.
"""

from __future__ import annotations

import importlib
import json
import math

import independent as ind
import numpy as np
import pytest
from independent_fit import interior_times, reference, solve_inputs

from pspb_codegen.cli import main

TABLES = ("656-1", "545-2", "434-1")
#: Fitted position RMSE against the recorded samples, at most this times the paper knots'.
RATIO = {"winter": 0.15, "csu": 0.30}
KEYS = {"table", "free", "objective", "seed", "periodic", "reference", "initial", "fitted",
        "evaluations", "seconds", "limits", "at_planned"}
SIDE_KEYS = {"knots_s", "states", "interior", "metrics"}


def run_fit(out, *args: str) -> dict:
    assert main(["fit", *args, "--out", str(out)]) == 0
    return json.loads((out / "fit.json").read_text("utf-8"))


@pytest.fixture(scope="module")
def fits(tmp_path_factory):
    """fit.json of each table on both shipped strides, paper timing, defaults."""
    out = {}
    for stride in RATIO:
        for name in TABLES:
            folder = tmp_path_factory.mktemp(f"fit_{stride}_{name}")
            out[stride, name] = (run_fit(folder, "--table", name, "--reference", stride), folder)
    return out


@pytest.fixture(scope="module")
def csu_data(tmp_path_factory):
    """545-2 on CSU with its own timing and a long shortest segment."""
    return run_fit(tmp_path_factory.mktemp("fit_csu_data"), "--table", "545-2", "--reference",
                   "csu", "--timing", "data", "--min-segment", "0.1")


# ---- the numbers ---------------------------------------------------------------------------

@pytest.mark.parametrize("stride", list(RATIO))
@pytest.mark.parametrize("name", TABLES)
def test_fitted_rmse_against_the_recorded_samples(fits, stride, name):
    record, _ = fits[stride, name]
    _, _, t, angle = reference(stride)
    rmse = {}
    for side in ("initial", "fitted"):
        s = record[side]
        trajectory = solve_inputs(name, s["knots_s"], s["states"], s["interior"])
        rmse[side] = math.sqrt(np.mean((trajectory(t) - angle) ** 2))
    assert rmse["fitted"] <= RATIO[stride] * rmse["initial"], rmse


@pytest.mark.parametrize("stride", list(RATIO))
@pytest.mark.parametrize("name", TABLES)
def test_reported_metrics_equal_a_recomputation(fits, stride, name):
    record, _ = fits[stride, name]
    model, _, _, _ = reference(stride)
    grid = np.linspace(0.0, 1.0, 101)
    for side in ("initial", "fitted"):
        s = record[side]
        trajectory = solve_inputs(name, s["knots_s"], s["states"], s["interior"])
        for r, q in enumerate(ind.QUANTITIES):
            expected = ind.scores(trajectory(grid, r) - model(grid, r))
            for metric, value in expected.items():
                assert s["metrics"][q][metric] == pytest.approx(value, rel=1e-7), (side, q, metric)


@pytest.mark.parametrize("name", TABLES)
def test_initial_is_the_reports_plan(fits, name):
    record, _ = fits["winter", name]
    model, knots, _, _ = reference("winter")
    np.testing.assert_allclose(record["initial"]["knots_s"], knots, rtol=0, atol=1e-15)
    states = np.array(record["initial"]["states"])
    for r in range(states.shape[1]):
        np.testing.assert_allclose(states[:, r], model(knots, r), rtol=1e-10,
                                   atol=1e-10 * np.abs(model(knots, r)).max())


@pytest.mark.parametrize("stride", list(RATIO))
@pytest.mark.parametrize("name", TABLES)
def test_fixed_knots_order_and_shortest_segment(fits, stride, name):
    record, _ = fits[stride, name]
    knots = np.array(record["fitted"]["knots_s"])
    _, timing, _, _ = reference(stride)
    assert knots[[0, 3, 6]].tolist() == timing[[0, 3, 6]].tolist()
    assert np.all(np.diff(knots) >= 0.02 * 1.0 * (1 - 1e-12))
    assert not np.allclose(knots, timing, atol=1e-3)  # the via points did move


def test_csu_data_timing_and_min_segment(csu_data):
    model, timing, _, _ = reference("csu", "data")
    knots = np.array(csu_data["fitted"]["knots_s"])
    np.testing.assert_allclose(knots[[0, 3, 6]], timing[[0, 3, 6]], rtol=0, atol=1e-12)
    assert np.all(np.diff(knots) >= 0.1 * model.cycle * (1 - 1e-12))
    assert np.any(np.diff(timing) < 0.1 * model.cycle)  # the paper's knots would break it
    assert csu_data["fitted"]["metrics"]["position"]["rmse"] \
        < csu_data["initial"]["metrics"]["position"]["rmse"]
    assert csu_data["reference"]["timing"] == "data"


@pytest.mark.parametrize("stride", list(RATIO))
@pytest.mark.parametrize("name", TABLES)
def test_position_at_every_knot_is_the_references(fits, stride, name):
    record, _ = fits[stride, name]
    model, _, _, _ = reference(stride)
    s = record["fitted"]
    knots = np.array(s["knots_s"])
    expected = model(knots, 0)
    np.testing.assert_allclose(np.array(s["states"])[:, 0], expected, rtol=0, atol=1e-12)
    trajectory = solve_inputs(name, knots, s["states"], s["interior"])
    for side in ("left", "right"):
        np.testing.assert_allclose(trajectory(knots, 0, side), expected, rtol=0, atol=1e-9)
    interior = [(t, order) for t, order in interior_times(name, knots)]
    for value, (t, order) in zip(s["interior"], interior, strict=True):
        if order == 0:
            assert value == pytest.approx(float(model(t, 0)), abs=1e-12)


def test_interior_position_follows_the_moved_knots(csu_data):
    model, _, _, _ = reference("csu", "data")
    s = csu_data["fitted"]
    (t1, o1), (t2, o2) = interior_times("545-2", s["knots_s"])  # 545-2: P@1/2 of segment 2
    assert (o1, o2) == (0, 0)
    np.testing.assert_allclose(s["interior"], model(np.array([t1, t2]), 0), rtol=0, atol=1e-12)


@pytest.mark.parametrize("name", TABLES)
def test_free_derivatives_are_the_least_squares_optimum(fits, name):
    """At the fitted knots, no choice of the free derivatives follows the reference better."""
    record, _ = fits["winter", name]
    model, _, _, _ = reference("winter")
    s = record["fitted"]
    knots, states = np.array(s["knots_s"]), np.array(s["states"], dtype=float)
    interior = np.array(s["interior"], dtype=float)
    grid = np.linspace(0.0, 1.0, 101)
    segments = ind.preset_tables()[name]["segments"]
    free = sorted({(i + (at == 1), order) for i in range(len(knots) - 1)
                   for at, order in segments[i % 3][1] if order >= 1 and at in (0, 1)})
    base_states = states.copy()
    for i, r in free:
        base_states[i, r] = 0.0
    base = solve_inputs(name, knots, base_states, interior)(grid)
    columns = []
    for i, r in free:
        unit = np.zeros_like(states)
        unit[i, r] = 1.0
        columns.append(solve_inputs(name, knots, unit, np.zeros_like(interior))(grid))
    design = np.column_stack(columns)
    scale = np.linalg.norm(design, axis=0)
    u = np.linalg.lstsq(design / scale, model(grid) - base, rcond=None)[0] / scale
    best = math.sqrt(np.mean((design @ u + base - model(grid)) ** 2))
    fitted = math.sqrt(np.mean((solve_inputs(name, knots, states, interior)(grid)
                                - model(grid)) ** 2))
    assert best * (1 - 1e-9) <= fitted <= best * (1 + 1e-6)


def test_the_record_has_the_documented_schema(fits):
    record, folder = fits["winter", "656-1"]
    assert set(record) == KEYS
    assert set(record["initial"]) == SIDE_KEYS
    assert set(record["fitted"]) == SIDE_KEYS | {"coefficients"}
    assert (record["table"], record["free"], record["objective"], record["seed"]) \
        == ("656-1", "both", "position", 0)
    assert np.array(record["fitted"]["states"]).shape == (7, 4)
    assert np.array(record["fitted"]["coefficients"]).shape == (6, 7)
    # a global search: well beyond one population of differential evolution (10 × 4)
    assert record["evaluations"] > 10 * 40 and 0 < record["seconds"] < 30
    png = (folder / "fit.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    markdown = (folder / "fit.md").read_text("utf-8")
    fitted = record["fitted"]["metrics"]["position"]["rmse"]
    assert f"{fitted:.4g}" in markdown
    stance = (record["fitted"]["knots_s"][1] - 0.0) / 0.6
    assert f"{stance:.4f}" in markdown  # the moved knot as a fraction of its phase


def test_coefficients_are_those_of_the_states(fits):
    record, _ = fits["csu", "545-2"]
    s = record["fitted"]
    trajectory = solve_inputs("545-2", s["knots_s"], s["states"], s["interior"])
    expected = trajectory.padded(6)
    actual = np.array(s["coefficients"])
    for j in range(expected.shape[1]):  # columns differ in scale by T^j
        np.testing.assert_allclose(actual[:, j], expected[:, j], rtol=1e-8,
                                   atol=1e-9 * np.abs(expected[:, j]).max(), err_msg=str(j))


# ---- the Python API, report --fit ----------------------------------------------------------

def test_api_returns_the_fitted_plan_and_is_reproducible(fits):
    import pspb_codegen

    record, _ = fits["winter", "434-1"]
    plan = pspb_codegen.fit("434-1")
    np.testing.assert_array_equal(plan.knots, record["fitted"]["knots_s"])
    again = pspb_codegen.fit("434-1", seed=0)
    np.testing.assert_array_equal(again.knots, plan.knots)
    ppoly = pspb_codegen.to_ppoly(plan.coefficients, plan.knots)
    t = np.linspace(0, 1, 57)
    np.testing.assert_allclose(ppoly(t), plan.evaluate(t)[:, 0], rtol=1e-12, atol=1e-12)


def test_free_knots_reads_every_state_off_the_reference(tmp_path):
    record = run_fit(tmp_path, "--table", "656-1", "--free", "knots", "--objective", "pvaj")
    model, _, _, _ = reference("winter")
    s = record["fitted"]
    states = np.array(s["states"])
    for r in range(4):
        expected = model(np.array(s["knots_s"]), r)
        np.testing.assert_allclose(states[:, r], expected, rtol=1e-10,
                                   atol=1e-10 * np.abs(expected).max())
    grid = np.linspace(0.0, 1.0, 101)

    def objective(side: dict) -> float:
        trajectory = solve_inputs("656-1", side["knots_s"], side["states"], side["interior"])
        return sum((ind.scores(trajectory(grid, r) - model(grid, r))["rmse"]
                    / math.sqrt(np.mean(model(grid, r) ** 2))) ** 2 for r in range(4))

    assert objective(s) < 0.5 * objective(record["initial"])


def test_free_derivatives_keeps_the_knots(tmp_path):
    record = run_fit(tmp_path, "--table", "545-2", "--free", "derivatives")
    assert record["fitted"]["knots_s"] == record["initial"]["knots_s"]
    assert record["evaluations"] == 1


def test_report_fit_section(fits, tmp_path):
    assert main(["report", "--fit", "--tables", "656-1", "--out", str(tmp_path)]) == 0
    metrics = json.loads((tmp_path / "metrics.json").read_text("utf-8"))
    record, _ = fits["winter", "656-1"]
    entry = metrics["fit"]["656-1"]
    assert entry["fitted"]["knots_s"] == record["fitted"]["knots_s"]
    assert entry["fitted"]["metrics"] == record["fitted"]["metrics"]
    text = (tmp_path / "report.md").read_text("utf-8")
    section = text.split("## Fitted via points")[1].split("\n## ")[0]
    row = next(line for line in section.splitlines() if line.startswith("| 656-1 |"))
    assert f"{record['fitted']['metrics']['position']['rmse']:.4g}" in row
    assert f"{record['initial']['metrics']['position']['rmse']:.4g}" in row


# ---- bad input -----------------------------------------------------------------------------

def radians_csv(path):
    time, angle, _ = ind.stride("winter")
    path.write_text("time_s,hip_rad\n" + "".join(f"{t},{math.radians(a)}\n"
                                                 for t, a in zip(time, angle, strict=True)))
    return str(path)


def half_stride_csv(path):
    time, angle, _ = ind.stride("winter")
    keep = time <= 0.6 * time[-1]
    path.write_text("time_s,hip\n" + "".join(f"{t},{a}\n" for t, a in zip(time[keep],
                                                                           angle[keep],
                                                                           strict=True)))
    return str(path)


BAD = {
    "unknown table": (["--table", "999-9"], "unknown table(s) 999-9"),
    "min segment too long": (["--table", "656-1", "--min-segment", "0.26"],
                             "--min-segment 0.26 cannot fit the knots: stance"),
    "min segment zero": (["--table", "656-1", "--min-segment", "0"], "--min-segment"),
    "min segment nan": (["--table", "656-1", "--min-segment", "nan"], "--min-segment"),
    "toe-off inf": (["--table", "656-1", "--toe-off", "inf"], "--toe-off"),
    "negative seed": (["--table", "656-1", "--seed", "-3"], "--seed"),
    "coupled derivatives": (["--table", "545-c", "--free", "derivatives"],
                            "continuity-coupled"),
    "kernels without file": (["--table", "656-1", "--kernels", "."], "--kernels DIR"),
    "file table named like a built-in": (["--table", "434-1", "--file",
                                          "pspb_codegen/spec/preset_tables/paper.toml"],
                                         "has the name of a built-in table"),
}


@pytest.mark.parametrize("case", list(BAD))
def test_bad_input_is_refused_before_any_work(case, tmp_path, capsys, monkeypatch):
    args, message = BAD[case]
    _refused(args, message, tmp_path, capsys, monkeypatch)


@pytest.mark.parametrize("make, message", [(radians_csv, "pass --units rad"),
                                           (half_stride_csv, "give exactly one stride")])
def test_a_stride_that_is_not_one_stride_in_degrees(make, message, tmp_path, capsys,
                                                     monkeypatch):
    _refused(["--table", "656-1", "--reference", make(tmp_path / "stride.csv")], message,
             tmp_path, capsys, monkeypatch)


def test_a_stride_in_radians_fits_with_units_rad(tmp_path):
    """--units rad reaches the fit's stride loading: the radians copy of Winter's stride, paper
    timing, fits the knots the degrees stride fits (same samples, same search)."""
    csv = radians_csv(tmp_path / "stride.csv")
    args = ["--table", "434-1", "--free", "knots"]
    radians = run_fit(tmp_path / "rad", *args, "--reference", csv, "--units", "rad")
    degrees = run_fit(tmp_path / "deg", *args)
    np.testing.assert_allclose(radians["fitted"]["knots_s"], degrees["fitted"]["knots_s"],
                               rtol=0, atol=1e-6)


def _refused(args, message, tmp_path, capsys, monkeypatch):
    fit_module = importlib.import_module("pspb_codegen.design.fitting")

    def no_search(*_args, **_kwargs):
        raise AssertionError("the search started")

    monkeypatch.setattr(fit_module, "search", no_search)
    out = tmp_path / "out"
    assert main(["fit", *args, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: ") and "\n" not in err and message in err, err
    assert not out.exists()


def test_fit_periodic_closes_the_cycle(tmp_path):
    """``--periodic``: the fitted states at the cycle's end are those at its start, and the
    trajectory solved independently from them has no step in P, V, A, J when walked again."""
    record = run_fit(tmp_path, "--table", "656-1", "--timing", "data", "--periodic")
    assert record["periodic"] is True
    assert record["reference"]["drift_deg"] == 0.0
    assert "periodic" in record["reference"]["model"]
    fitted = record["fitted"]
    states = np.array(fitted["states"])
    assert np.all(np.abs(states[-1] - states[0]) <= 1e-9 * np.ptp(states, axis=0))
    trajectory = solve_inputs("656-1", fitted["knots_s"], states, fitted["interior"])
    knots = fitted["knots_s"]
    for r in range(4):
        step = (trajectory(np.array([knots[-1]]), r, side="left")[0]
                - trajectory(np.array([knots[0]]), r)[0])
        assert abs(step) <= 1e-9 * np.ptp(states[:, r]), r
