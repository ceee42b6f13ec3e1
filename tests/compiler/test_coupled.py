"""Continuity-coupled tables: joint solution, SciPy's clamped spline, continuity."""

from __future__ import annotations

from fractions import Fraction

import numpy as np
import pytest
from conftest import run_cli
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from reference import derivative_exact, solve_coupled_dense
from scipy.interpolate import CubicSpline

import pspb_codegen
from pspb_codegen import TableError
from pspb_codegen.spec.toml_tables import parse_tables

COUPLED = ["434-c", "545-c", "656-c", "cubic-c2"]
PROPERTY = settings(max_examples=40, deadline=None,
                    suppress_health_check=[HealthCheck.function_scoped_fixture])


@st.composite
def phase_inputs(draw, table):
    """Two phases; one scale 1e-3..1e3 s per draw, durations within a factor 10."""
    n = 2 * len(table.segments)
    scale = draw(st.floats(-3, 3))
    durations = [10 ** (scale + r) for r in draw(st.lists(st.floats(-1, 0), min_size=n,
                                                          max_size=n))]
    knots = draw(st.floats(-10, 10)) + np.concatenate([[0.0], np.cumsum(durations)])
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    # Physically scaled states: derivative r of a motion of size ~10 over T.
    typical = np.array([10.0 / durations[0] ** r for r in range(table.state_columns)])
    states = rng.normal(size=(n + 1, table.state_columns)) * typical
    interior = rng.normal(size=2 * table.interior_per_phase) * 10
    return knots, states, interior


@pytest.mark.parametrize("name", COUPLED)
@PROPERTY
@given(data=st.data())
def test_coupled_presets_match_a_dense_solve_of_the_full_system(name, data, kernels):
    table, kernel = pspb_codegen.table(name), kernels[name]
    knots, states, interior = data.draw(phase_inputs(table))
    coeffs = kernel.coefficients(knots, states, interior)
    expected = solve_coupled_dense(table, knots, states, interior)
    powers = np.diff(knots)[:, None] ** np.arange(coeffs.shape[1])  # normalised coefficients
    scale = np.abs(expected * powers).max()
    assert np.abs((coeffs - expected) * powers).max() <= 1e-9 * scale


@pytest.mark.parametrize("name", COUPLED)
@PROPERTY
@given(data=st.data())
def test_every_coupled_order_is_continuous_at_every_coupled_knot(name, data, kernels):
    table, kernel = pspb_codegen.table(name), kernels[name]
    knots, states, interior = data.draw(phase_inputs(table))
    coeffs = kernel.coefficients(knots, states, interior)
    n = len(table.segments)
    for phase in range(2):
        for coupling in table.couplings:
            left = phase * n + coupling.knot - 1
            duration = Fraction(knots[left + 1]) - Fraction(knots[left])
            for r in coupling.orders:
                from_left = derivative_exact(coeffs[left], duration, r)
                from_right = derivative_exact(coeffs[left + 1], Fraction(0), r)
                size = max(abs(float(from_left)), abs(float(from_right)),
                           10.0 / float(duration) ** r)
                assert abs(float(from_left - from_right)) <= 1e-9 * size, (coupling.knot, r)


@PROPERTY
@given(data=st.data())
def test_cubic_c2_is_scipys_clamped_cubic_spline_on_each_phase(data, kernels):
    table, kernel = pspb_codegen.table("cubic-c2"), kernels["cubic-c2"]
    knots, states, interior = data.draw(phase_inputs(table))
    t = np.linspace(knots[0], knots[-1], 301)
    out = kernel.trajectory(knots, states, interior, t)
    for phase in range(2):
        k = knots[3 * phase:3 * phase + 4]
        spline = CubicSpline(k, states[3 * phase:3 * phase + 4, 0],
                             bc_type=((1, states[3 * phase, 1]), (1, states[3 * phase + 3, 1])))
        inside = (t >= k[0]) & (t < k[-1]) if phase == 0 else (t >= k[0])
        for r in range(3):
            expected = spline(t[inside], nu=r)
            size = np.abs(expected).max() + np.abs(states[:, min(r, 1)]).max()
            assert np.abs(out[inside, r] - expected).max() <= 1e-9 * size, r


def test_solved_state_entries_are_ignored(kernels):
    kernel = kernels["434-c"]
    knots = np.array([0.0, 0.12, 0.48, 0.6])
    states = np.random.default_rng(3).normal(size=(4, 3))
    reference = kernel.coefficients(knots, states, np.empty(0))
    states[1:3, 1:] = 1e6  # V and A at the via points: solved for, not read
    np.testing.assert_array_equal(kernel.coefficients(knots, states, np.empty(0)), reference)


def test_show_reports_the_continuity_class_at_every_knot():
    text = run_cli("show", "656-c", check=True).stdout
    assert "knot 1 (via point, segment 1 -> 2): C4" in text
    assert "knot 2 (via point, segment 2 -> 3): C4" in text
    assert "knot 3 (phase boundary, segment 3 -> 1): C3" in text
    assert "knot 1: V,A,J,S continuous" in run_cli("list", check=True).stdout
    assert "C2" in run_cli("show", "cubic-c2", check=True).stdout


COUPLED_TOML = '''
[[table]]
name = "c"
[[table.segment]]
degree = 3
start = ["P", "V"]
end = ["P"]
[[table.segment]]
degree = 3
start = ["P"]
end = ["P", "V"]
[[table.knot]]
at = 1
continuous = {orders}
'''


@pytest.mark.parametrize(("orders", "extra", "words"), [
    ('["V", "A"]', 'end_v', ["knot 1: V is declared continuous but segment 1 also gives end V"]),
    ('["V"]', "", ["7 equations (6 given constraints + 1 continuity conditions) for 8"]),
    ('["V", "A", "J"]', "", ["9 equations", "for 8 coefficients"]),
    ('["V", "X"]', "", ["knot 1: unknown derivative order 'X'"]),
])
def test_coupling_errors_name_the_table_knot_and_order(orders, extra, words):
    toml = COUPLED_TOML.format(orders=orders)
    if extra == "end_v":
        toml = toml.replace('end = ["P"]\n', 'end = ["P", "V"]\n', 1)
    with pytest.raises(TableError) as info:
        parse_tables(toml, "c.toml")
    message = str(info.value)
    assert message.startswith("c.toml: table c: "), message
    for word in words:
        assert word in message, message


def test_coupling_at_an_outer_knot_and_singular_coupling_are_rejected():
    outer = COUPLED_TOML.format(orders='["V", "A"]').replace("at = 1", "at = 2")
    with pytest.raises(TableError, match="knot 2: continuity can only be declared at an inner"):
        parse_tables(outer, "c.toml")
    singular = ('[[table]]\nname = "s"\n[[table.segment]]\ndegree = 1\nstart = ["V"]\n'
                '[[table.segment]]\ndegree = 1\nend = ["V"]\n'
                '[[table.knot]]\nat = 1\ncontinuous = ["P", "V"]\n')
    with pytest.raises(TableError, match="table s: the coupled system is singular"):
        parse_tables(singular, "s.toml")


def test_user_coupled_table_builds_and_runs(tmp_path):
    toml = tmp_path / "c.toml"
    toml.write_text(COUPLED_TOML.format(orders='["V", "A"]'))
    out = tmp_path / "kernels"
    run_cli("build", str(toml), "--out", str(out), check=True)
    kernel = pspb_codegen.load("c", out)
    knots = np.array([0.0, 1.0, 3.0])
    states = np.array([[0.0, 1.0], [1.0, 0.0], [0.0, -1.0]])
    coeffs = kernel.coefficients(knots, states, np.empty(0))
    spline = CubicSpline(knots, states[:, 0], bc_type=((1, 1.0), (1, -1.0)))
    t = np.linspace(0, 3, 31)
    np.testing.assert_allclose(kernel.evaluate(coeffs, knots, t)[:, :3],
                               np.stack([spline(t, nu=r) for r in range(3)], 1), atol=1e-12)
