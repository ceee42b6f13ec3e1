"""``report --fit`` and ``fit``: what they say while they work, and whose knots they name.

* ``report --fit`` fits each table in the worker that scored it: the fits are the ones
  :func:`~pspb_codegen.design.fit_plan` gives in one process, byte for byte in
  ``metrics.json``'s and ``fit.json``'s terms (a fresh process, so that the workers fork).
* It says, on standard error, a line per table whose fit kernels compile, then a line as
  each table starts fitting and one as each is done (issue 28).
* The fit's tables (``fit.md``, the report's ``--fit`` section) name the timing the fit
  started from: "paper knots" only on the paper's timing (issue 28).
"""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap

import pytest
from conftest import REPO, run_cli

from pspb_codegen import cli


def run_probe(code: str) -> dict:
    """The JSON on the last line a fresh ``python -c CODE`` prints."""
    result = subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True,
                            text=True, cwd=REPO, timeout=600)
    assert result.returncode == 0, result.stderr
    return json.loads(result.stdout.strip().splitlines()[-1])


def test_the_fits_from_workers_are_those_of_one_process():
    report = run_probe("""
        import json
        from pspb_codegen.common.files import json_text
        from pspb_codegen.common.forking import fork_is_safe
        from pspb_codegen.design import fit_plan, load_reference, resolve_tables
        from pspb_codegen.report import fit_record
        from pspb_codegen.report.analysis import ReportSettings, analyse
        names = ("434-1", "545-2")
        settings = ReportSettings(tables=names, fit=True)
        reference = load_reference(settings)
        choices = resolve_tables(names, [], None)
        safe = fork_is_safe()
        # Without the search's own time, which differs from run to run.
        def record(result):
            out = fit_record(result)
            out.pop("seconds")
            return json_text(out)
        direct = {c.name: record(fit_plan(c.plan(reference))) for c in choices}
        forked = analyse(settings, choices=choices, reference=reference, jobs=2)
        print(json.dumps({"safe": safe, "direct": direct,
                          "forked": {n: record(r) for n, r in forked.fits.items()},
                          "initial_is_scored": all(forked.fits[n].initial is forked.tables[n].plan
                                                   for n in names)}))
    """)
    assert report["safe"] is True  # else the workers' route was not tried
    assert list(report["forked"]) == ["434-1", "545-2"]  # the settings' order
    assert report["forked"] == report["direct"]
    assert report["initial_is_scored"] is True


@pytest.fixture()
def uncached(monkeypatch):
    """``fit``/``report --fit`` as on a machine where numba has cached no fit kernel."""
    import pspb_codegen.commands.options as options

    monkeypatch.setattr(options, "_numba_cached", lambda dispatcher: False)
    monkeypatch.setattr(options, "_ANNOUNCED", set())


def _record_titles(monkeypatch, path):
    """Append every axes title and figure title to ``path`` (figures may be drawn in a
    forked process, which inherits the patch but not a list)."""
    import matplotlib.axes
    import matplotlib.figure

    def recorder(original):
        def record(self, text, *args, **kwargs):
            with open(path, "a", encoding="utf-8") as file:
                file.write(str(text).replace("\n", " ") + "\n")
            return original(self, text, *args, **kwargs)
        return record

    monkeypatch.setattr(matplotlib.axes.Axes, "set_title",
                        recorder(matplotlib.axes.Axes.set_title))
    monkeypatch.setattr(matplotlib.figure.Figure, "suptitle",
                        recorder(matplotlib.figure.Figure.suptitle))


def test_report_fit_says_what_it_compiles_and_fits(tmp_path, capsys, uncached, monkeypatch):
    titles = tmp_path / "titles.txt"
    _record_titles(monkeypatch, titles)
    out = tmp_path / "r"
    assert cli.main(["report", "--fit", "--tables", "434-1", "--timing", "data",
                     "--out", str(out)]) == 0
    err = capsys.readouterr().err.splitlines()
    assert err[0].startswith("scoring and fitting 1 table"), err
    compiling = next(i for i, e in enumerate(err)
                     if e.startswith("compiling the fit kernels of 434-1"))
    fitting = err.index("fitting 434-1")
    done = err.index("scored and fitted 434-1 (1/1)")
    assert compiling < fitting < done < next(i for i, e in enumerate(err)
                                             if e.endswith(": written"))
    # The section's tables name the data timing's knots, never the paper's.
    text = (out / "report.md").read_text(encoding="utf-8")
    section = text[text.index("## Fitted via points"):]
    header = next(line for line in section.splitlines() if line.startswith("| table |"))
    assert "position RMSE, data-timing knots (°)" in header, header
    assert "fitted ÷ data timing" in header and "velocity RMSE, data timing" in header
    assert "paper" not in header
    # And so does fit_position.png: its panel titles, legend and figure title.
    drawn = [t for t in titles.read_text(encoding="utf-8").splitlines() if "fitted" in t]
    assert any("at the data-timing knots" in t for t in drawn), drawn
    assert not [t for t in drawn if "paper" in t], drawn


def test_report_without_fit_says_scoring_only(tmp_path, capsys, uncached):
    assert cli.main(["report", "--tables", "434-1", "--out", str(tmp_path / "r")]) == 0
    err = [e for e in capsys.readouterr().err.splitlines() if not e.endswith(": written")]
    assert err[0].startswith("scoring 1 table") and "scored 434-1 (1/1)" in err, err
    assert not [e for e in err if "fit" in e], err


@pytest.mark.parametrize("timing, label, word", [
    ("paper", "paper knots", "paper"),
    ("data", "data-timing knots", "data timing"),
])
def test_fit_md_names_the_timing_the_fit_started_from(tmp_path, timing, label, word):
    # One candidate (derivatives free, knots fixed): the text is what is pinned here.
    run_cli("fit", "--table", "434-1", "--timing", timing, "--free", "derivatives",
            "--out", str(tmp_path / "f"), check=True)
    lines = (tmp_path / "f" / "fit.md").read_text(encoding="utf-8").splitlines()
    errors = next(line for line in lines if line.startswith("| quantity |"))
    assert errors == (f"| quantity | RMSE, {label} | RMSE, fitted | fitted ÷ {word} | "
                      f"max, {label} | max, fitted |")
    knots = next(line for line in lines if line.startswith("| knot | phase |"))
    assert knots == (f"| knot | phase | {word} (s) | fitted (s) | {word}, fraction | "
                     "fitted, fraction |")
    if timing == "data":
        assert not [line for line in lines if "paper" in line and line.startswith("|")]
