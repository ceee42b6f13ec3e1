"""The report's figures: one table's panel, the time axis, the fitted trajectories, the legend.

Each figure is kept as it is handed to ``figure_png`` (patched here to return it instead
of rendering), and what it draws is compared with ``independent.py``: the Fourier
reference and a dense numpy solve of 656-1 at the paper's knots.  The fitted curve is
compared with the fit's own coefficients evaluated here with NumPy's polynomials (the
fit is the product's; drawing it is what is under test).
"""

from __future__ import annotations

import re

import independent as ind
import numpy as np
import pytest

from pspb_codegen.common import SettingError
from pspb_codegen.report import figures
from pspb_codegen.report.analysis import ReportSettings, analyse

FIGURES = ("position", "velocity", "acceleration", "jerk")


@pytest.fixture(scope="module")
def analysis():
    """656-1 alone on Winter's stride, paper timing, fitted (``report --fit``)."""
    return analyse(ReportSettings(tables=("656-1",), fit=True))


@pytest.fixture
def drawn(monkeypatch, tmp_path):
    """``draw(analysis, **keywords)``: the figures ``draw_figures`` makes, by file name."""
    kept = []

    def keep(fig) -> bytes:
        kept.append(fig)
        return b"\x89PNG\r\n\x1a\n"

    monkeypatch.setattr(figures, "figure_png", keep)

    def draw(analysis, **keywords) -> dict:
        paths = figures.draw_figures(analysis, tmp_path, **keywords)
        return {p.stem: fig for p, fig in zip(paths, kept, strict=True)}

    return draw


def visible(fig) -> list:
    return [ax for ax in fig.axes if ax.get_visible()]


def curves(ax, colour: str) -> list:
    """The solid curves of one colour (knot lines are dotted, markers have no line)."""
    return [line for line in ax.get_lines()
            if line.get_color() == colour and line.get_linestyle() == "-"]


@pytest.fixture(scope="module")
def paper_plan():
    trajectory, reference, knots = ind.plan("656-1")
    return trajectory, reference, knots


def test_a_single_table_fills_the_figure(analysis, drawn):
    """One table: one panel across the figure, not the left half of two columns."""
    for name, fig in drawn(analysis).items():
        if name in FIGURES:
            (ax,) = visible(fig)
            assert ax.get_position().width > 0.8, name


@pytest.mark.parametrize(("time_axis", "label", "scale"), [
    ("seconds", "time in the gait cycle (s)", 1.0), ("percent", "gait cycle (%)", 100.0)])
def test_the_time_axis(analysis, drawn, paper_plan, time_axis, label, scale):
    """Seconds or percent of the 1.0 s paper cycle; the curves are the independent ones."""
    trajectory, reference, knots = paper_plan
    figs = drawn(analysis, time_axis=time_axis)
    for r, name in enumerate(FIGURES):
        (ax,) = visible(figs[name])
        assert ax.get_xlabel() == label
        dashed = next(line for line in ax.get_lines() if line.get_linestyle() == "--")
        x = dashed.get_xdata()
        assert (x[0], x[-1]) == pytest.approx((0.0, scale))
        span = np.abs(reference(x / scale, r)).max()
        np.testing.assert_allclose(dashed.get_ydata(), reference(x / scale, r),
                                   rtol=0, atol=1e-9 * span)
        segments = curves(ax, "tab:red")
        assert len(segments) == len(knots) - 1
        for i, line in enumerate(segments):  # each segment on its own closed interval
            tau = line.get_xdata() / scale - knots[i]
            np.testing.assert_allclose(line.get_ydata(), trajectory.on(i, tau, r),
                                       rtol=0, atol=1e-8 * span)
    (fit_panel,) = visible(figs["fit_position"])
    assert fit_panel.get_xlabel() == label
    ticks = [t.get_text() for t in visible(figs["via_point_rmse"])[-1].get_xticklabels()]
    when = [f"{k:.2f} s" if time_axis == "seconds" else f"{100 * k:.1f} % of the cycle"
            for k in knots[1:-1]]
    assert [t.split("\n")[0] for t in ticks] == when


def test_the_fit_figure(analysis, drawn, paper_plan):
    """``report --fit`` draws each table's fitted trajectory beside its paper-knot one."""
    trajectory, reference, knots = paper_plan
    fig = drawn(analysis)["fit_position"]
    (ax,) = visible(fig)
    assert ax.get_xlabel() == "time in the gait cycle (s)"
    paper = curves(ax, "tab:blue")
    assert len(paper) == len(knots) - 1
    for i, line in enumerate(paper):
        tau = line.get_xdata() - knots[i]
        np.testing.assert_allclose(line.get_ydata(), trajectory.on(i, tau), rtol=0, atol=1e-8)
    fitted = analysis.fits["656-1"].fitted
    lines = curves(ax, "tab:red")
    assert len(lines) == len(fitted.knots) - 1
    for i, line in enumerate(lines):
        tau = line.get_xdata() - fitted.knots[i]
        np.testing.assert_allclose(line.get_ydata(),
                                   np.polynomial.Polynomial(fitted.coefficients[i])(tau),
                                   rtol=0, atol=1e-8)
    grid = np.linspace(0, 1, 101)
    segment = np.clip(np.searchsorted(fitted.knots, grid, side="right") - 1, 0, len(lines) - 1)
    fitted_p = [np.polynomial.Polynomial(fitted.coefficients[s])(t - fitted.knots[s])
                for s, t in zip(segment, grid, strict=True)]
    rmse = [np.sqrt(np.mean((p - reference(grid)) ** 2)) for p in (trajectory(grid), fitted_p)]
    printed = re.search(r"656-1: position RMSE ([\d.e+-]+) deg at the paper knots, "
                        r"([\d.e+-]+) fitted", ax.get_title())
    assert printed
    assert float(printed.group(1)) == pytest.approx(rmse[0], rel=1e-3)
    assert float(printed.group(2)) == pytest.approx(rmse[1], rel=1e-3)
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert "PSPB trajectory, paper knots" in labels and "PSPB trajectory, fitted knots" in labels


def test_no_fit_figure_without_fits(drawn):
    names = drawn(analyse(ReportSettings(tables=("434-1", "656-1"))))
    assert set(names) == {*FIGURES, "via_point_rmse"}
    for name in FIGURES:
        assert len(visible(names[name])) == 2  # two tables: two columns


def test_the_legend_says_what_a_gap_means(analysis, drawn):
    labels = [t.get_text() for t in drawn(analysis)["position"].legends[0].get_texts()]
    assert not any("own ends" in label for label in labels)
    assert "PSPB trajectory (a gap at a knot: it jumps there)" in labels
    assert "reference at the via points and toe-off" in labels


def test_an_unknown_time_axis_is_refused_before_drawing(analysis, tmp_path):
    with pytest.raises(SettingError, match="--time-axis must be seconds or percent, got 'hours'"):
        figures.draw_figures(analysis, tmp_path, time_axis="hours")
    assert not list(tmp_path.iterdir())
