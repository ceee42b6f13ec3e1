"""``simulate --plan fit.json`` and ``limits --plan fit.json``; what ``fit`` and ``report`` say.

The fitted plan is checked against routes that share no code with the
commands: the desired angle ``simulate`` follows is fit.json's recorded
coefficients evaluated with NumPy's polynomials, and the shortest cycle of a
velocity limit is the planned cycle times the exact peak |V| (roots of A, from
the recorded coefficients) over the limit (V scales as 1/s).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import REPO, run_cli

from pspb_codegen import cli


@pytest.fixture(scope="module")
def fitted(tmp_path_factory) -> Path:
    """fit.json of ``fit --table 656-1`` (Winter, paper timing, defaults)."""
    out = tmp_path_factory.mktemp("fit")
    run_cli("fit", "--table", "656-1", "--out", str(out), check=True)
    return out / "fit.json"


def piecewise(record: dict) -> list[tuple[float, float, np.polynomial.Polynomial]]:
    knots = record["fitted"]["knots_s"]
    return [(a, b, np.polynomial.Polynomial(c))
            for a, b, c in zip(knots[:-1], knots[1:], record["fitted"]["coefficients"],
                               strict=True)]


def position_at(record: dict, t: np.ndarray) -> np.ndarray:
    """P at ``t``, each time on the segment that starts at or before it (right-continuous)."""
    pieces = piecewise(record)
    starts = np.array([a for a, _, _ in pieces])
    index = np.clip(np.searchsorted(starts, t, side="right") - 1, 0, len(pieces) - 1)
    return np.array([pieces[i][2](x - pieces[i][0]) for i, x in zip(index, t, strict=True)])


def peak_velocity(record: dict) -> float:
    peak = 0.0
    for a, b, poly in piecewise(record):
        velocity = poly.deriv()
        candidates = [0.0, b - a, *(r.real for r in velocity.deriv().roots()
                                    if abs(r.imag) < 1e-12 and 0 <= r.real <= b - a)]
        peak = max(peak, *(abs(velocity(x)) for x in candidates))
    return peak


def test_simulate_follows_the_fitted_plan(fitted, tmp_path):
    record = json.loads(fitted.read_text())
    out = tmp_path / "sim"
    result = run_cli("simulate", "--plan", str(fitted), "--dt", "1e-3", "--out", str(out))
    assert result.returncode == 0, result.stderr
    sim = json.loads((out / "simulation.json").read_text())
    assert sim["parameters"]["table"] == "656-1"
    # (records write times to 15 significant digits)
    assert sim["parameters"]["knots_s"] == pytest.approx(record["fitted"]["knots_s"],
                                                          rel=1e-14, abs=1e-15)
    t = np.array(sim["grid"]["t"])
    np.testing.assert_allclose(sim["grid"]["desired_angle"], position_at(record, t),
                               rtol=0, atol=1e-9)
    assert sim["parameters"]["reference"]["name"] == record["reference"]["name"]


def test_limits_checks_the_fitted_plan(fitted, tmp_path):
    record = json.loads(fitted.read_text())
    result = run_cli("limits", "--plan", str(fitted), "--table", "656-1", "--max-velocity",
                     "150", "--json", str(tmp_path / "l.json"))
    assert result.returncode == 0, result.stderr
    found = json.loads((tmp_path / "l.json").read_text())
    cycle = record["fitted"]["knots_s"][-1] - record["fitted"]["knots_s"][0]
    assert found["shortest_cycle_s"] == pytest.approx(cycle * peak_velocity(record) / 150,
                                                      rel=1e-9)
    paper = run_cli("limits", "--table", "656-1", "--max-velocity", "150", "--json", "-")
    assert json.loads(paper.stdout)["shortest_cycle_s"] != pytest.approx(
        found["shortest_cycle_s"], rel=1e-6)


def edited(fitted: Path, tmp_path: Path, change) -> Path:
    record = json.loads(fitted.read_text())
    change(record)
    path = tmp_path / "edited.json"
    path.write_text(json.dumps(record))
    return path


def _drop(section, key):
    def change(record):
        del (record[section] if section else record)[key]
    return change


def _rename(record):
    record["table"] = "767-s"


def _flatten(record):
    record["reference"] = "winter"


PLAN_REFUSALS = [
    ("not json", lambda p, t: (t / "x.json", (t / "x.json").write_text("not json"))[0],
     "not a fit.json (not JSON: Expecting value: line 1 column 1 (char 0))"),
    ("no fitted", lambda p, t: edited(p, t, _drop("", "fitted")),
     "not a fit.json (no 'fitted' entry); give a fit.json that `fit` wrote"),
    ("no knots", lambda p, t: edited(p, t, _drop("fitted", "knots_s")),
     "not a fit.json (no 'knots_s' in 'fitted'); give a fit.json that `fit` wrote"),
    ("flat reference", lambda p, t: edited(p, t, _flatten),
     "not a fit.json ('reference' is not a section); give a fit.json that `fit` wrote"),
    ("user table", lambda p, t: edited(p, t, _rename),
     "table 767-s is not built-in; give the TOML it is defined in with --file and its "
     "kernels with --kernels"),
    ("missing", lambda p, t: t / "nothing.json", "no such file"),
]


@pytest.mark.parametrize("command", ["simulate", "limits"])
@pytest.mark.parametrize(("case", "make", "message"), PLAN_REFUSALS,
                         ids=[c for c, _, _ in PLAN_REFUSALS])
def test_a_plan_that_is_not_a_fit_json_is_refused_in_one_line(fitted, tmp_path, command,
                                                              case, make, message):
    path = make(fitted, tmp_path)
    extra = ["--max-velocity", "150", "--json", str(tmp_path / "o.json")] \
        if command == "limits" else ["--out", str(tmp_path / "o")]
    result = run_cli(command, "--plan", str(path), *extra)
    assert result.returncode == 2, result.stderr
    assert result.stderr == f"error: --plan {path}: {message}\n"
    assert not (tmp_path / "o").exists() and not (tmp_path / "o.json").exists()


@pytest.mark.parametrize(("args", "message"), [
    (["--table", "545-1"], "is a fit of table 656-1, not of --table 545-1"),
    (["--timing", "data"], "the stride and timing come from the fit; leave out --timing"),
    (["--reference", "csu", "--harmonics", "6"], "the stride and timing come from the fit; "
     "leave out --reference, --harmonics"),
])
def test_plan_options_that_contradict_the_fit_are_refused(fitted, tmp_path, args, message):
    result = run_cli("simulate", "--plan", str(fitted), *args, "--out", str(tmp_path / "o"))
    assert result.returncode == 2, result.stderr
    assert result.stderr == f"error: --plan {fitted}: {message}\n"


def test_simulate_and_limits_need_a_table_or_a_plan(tmp_path):
    for command in (["simulate"], ["limits", "--max-velocity", "150"]):
        result = run_cli(*command, "--out" if command[0] == "simulate" else "--json",
                         str(tmp_path / "o"))
        assert result.returncode == 2
        assert result.stderr == "error: --table NAME or --plan FIT.json is required\n"


def test_help_documents_the_plan_option():
    for command in ("simulate", "limits"):
        text = run_cli(command, "--help").stdout
        assert "--plan FIT.json" in text and "fit.json" in text, command


def test_fit_on_the_data_timing_does_not_speak_of_the_papers_knots(tmp_path, capsys):
    status = cli.main(["fit", "--table", "434-1", "--timing", "data", "--out",
                       str(tmp_path / "f")])
    assert status == 0
    out = capsys.readouterr().out
    assert "at the data timing's knots" in out and "paper" not in out, out


def test_the_first_fit_says_that_it_compiles(tmp_path, capsys, monkeypatch):
    import pspb_codegen.commands.options as options

    monkeypatch.setattr(options, "_numba_cached", lambda dispatcher: False)
    monkeypatch.setattr(options, "_ANNOUNCED", set())
    assert cli.main(["fit", "--table", "434-1", "--out", str(tmp_path / "f")]) == 0
    err = capsys.readouterr().err.splitlines()
    line = "compiling the fit kernels of 434-1 (first use: numba caches them; about 2–5 s)"
    assert line in err
    assert err.index(line) < next(i for i, e in enumerate(err) if e.endswith(": written"))
    monkeypatch.undo()
    # Compiled in this process now: said no more.
    assert cli.main(["fit", "--table", "434-1", "--out", str(tmp_path / "g")]) == 0
    assert "compiling" not in capsys.readouterr().err


def test_an_empty_numba_cache_is_told_apart_cheaply(tmp_path):
    # A process whose numba cache is an empty folder: nothing compiled, nothing on disk.
    code = ("import pspb_codegen; from pspb_codegen.commands.options import _numba_cached; "
            "from pspb_codegen.kernels import fit_dispatchers; k = pspb_codegen.load('656-1'); "
            "print([_numba_cached(f) for f in fit_dispatchers(k)])")
    empty = tmp_path / "numba"
    empty.mkdir()
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                            env={**os.environ, "NUMBA_CACHE_DIR": str(empty)}, cwd=REPO,
                            timeout=120)
    assert result.stdout.strip() == "[False, False]", result.stderr


def test_report_help_gives_the_measured_cost_of_fit():
    text = " ".join(run_cli("report", "--help").stdout.split())
    assert "0.3 s per table" not in text
    assert "first run" in text and "cache" in text


def test_a_plan_on_a_csv_stride_finds_it_or_takes_it_from_reference(tmp_path):
    shipped = REPO / "pspb_codegen" / "gait" / "reference"
    work = tmp_path / "work"
    work.mkdir()
    (work / "stride.csv").write_bytes((shipped / "winter_tableA1.csv").read_bytes())
    run_cli("fit", "--table", "434-1", "--reference", "stride.csv", "--out", "f", cwd=work,
            check=True)
    plan = work / "f" / "fit.json"
    # From the folder the fit ran in, the recorded relative path is found.
    assert run_cli("limits", "--plan", "f/fit.json", "--max-velocity", "150",
                   cwd=work).returncode == 0
    lost = run_cli("limits", "--plan", str(plan), "--max-velocity", "150", cwd=tmp_path)
    assert lost.returncode == 2
    assert lost.stderr == (f"error: --plan {plan}: its stride stride.csv is not found, from "
                           "here or beside it; give the CSV with --reference FILE\n")
    found = run_cli("limits", "--plan", str(plan), "--reference", "work/stride.csv",
                    "--max-velocity", "150", cwd=tmp_path)
    assert found.returncode == 0, found.stderr
    other = run_cli("limits", "--plan", str(plan), "--reference",
                    str(shipped / "csu_hbm_subject7.csv"), "--max-velocity", "150")
    assert other.returncode == 2
    assert "does not give the recorded reference (stride_duration_s" in other.stderr
