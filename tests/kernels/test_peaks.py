"""Exact peaks (``peaks``, ``segment_peaks``) against independent references.

References share no code with the kernels: ``numpy``'s companion-matrix roots
of each derivative (every root's real part, clipped to the segment, is a
candidate: a spurious candidate is still a point of the segment, so it can
never push the reference beyond the true range), and SymPy's exact real-root
isolation on the rationals of the same coefficients.  Errors are measured
relative to each derivative's range over the trajectory.
"""

from __future__ import annotations

import ctypes
import shutil
import subprocess
from itertools import pairwise

import numpy as np
import pytest
from conftest import REPO, run_cli
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from numpy.polynomial import Polynomial
from reference import (
    exact_segment_peaks,
    normalised,
    peak_evaluation_scale,
    reference_segment_peaks,
)

import pspb_codegen
from pspb_codegen.spec.toml_tables import parse_tables

#: A table at the schema's highest degree (12), built by the tests.
DEGREE_12_TOML = """
[[table]]
name = "deg12"
description = "a degree-12 segment between two 5-jets and a mid-point position, then a quartic"
[[table.segment]]
degree = 12
start = ["P", "V", "A", "J", "S", 5]
end = ["P", "V", "A", "J", "S", 5]
interior = [{ at = "1/2", order = "P" }]
[[table.segment]]
degree = 4
start = ["P", "V", "A"]
end = ["P", "V"]
"""
#: Every preset and deg12 (its kernels are compiled afresh in every session,
#: so its tests draw coefficients directly -- ``peaks`` takes any -- instead
#: of compiling its ``coefficients`` too).
TABLES = [*pspb_codegen.tables(), "deg12"]
SPECS = {**{name: pspb_codegen.table(name) for name in pspb_codegen.tables()},
         "deg12": parse_tables(DEGREE_12_TOML, "tests/kernels/test_peaks.py")[0]}
EPS = np.finfo(float).eps
PROPERTY = settings(max_examples=30, deadline=None, derandomize=True,
                    suppress_health_check=[HealthCheck.function_scoped_fixture])
VALUES = st.one_of(st.just(0.0), st.floats(1e-6, 10).flatmap(lambda v: st.sampled_from([v, -v])))
DOUBLE_P = ctypes.POINTER(ctypes.c_double)


@pytest.fixture(scope="module")
def deg12(tmp_path_factory):
    """The degree-12 table, built by the CLI for both targets."""
    folder = tmp_path_factory.mktemp("deg12")
    toml = folder / "deg12.toml"
    toml.write_text(DEGREE_12_TOML)
    run_cli("build", str(toml), "--out", str(folder / "py"), "-q", check=True)
    run_cli("build", str(toml), "--target", "c", "--out", str(folder / "c"), "-q", check=True)
    return folder


@pytest.fixture(scope="module")
def modules(deg12):
    return {**{name: pspb_codegen.load(name) for name in pspb_codegen.tables()},
            "deg12": pspb_codegen.load("deg12", deg12 / "py")}


def whole(segment_values):
    """(4, 2) over every segment."""
    return np.stack([segment_values[:, :, 0].min(axis=0), segment_values[:, :, 1].max(axis=0)],
                    axis=1)


def tolerance(coeffs, knots, reference, factor=1e-9):
    """(4,): ``factor`` times each derivative's range over the trajectory,
    plus 16 ulps of its evaluation scale."""
    peak = whole(reference)
    return factor * (peak[:, 1] - peak[:, 0]) + 16 * EPS * peak_evaluation_scale(coeffs, knots)


def assert_close_to(got, expected, tol):
    """``got`` equals ``expected`` (..., 4, 2) to ``tol`` (4,)."""
    excess = np.abs(got - expected) - tol[:, None]
    assert (excess <= 0).all(), (np.argwhere(excess > 0), got[excess > 0], expected[excess > 0])


# --- random inputs ----------------------------------------------------------

def from_normalised(b, knots):
    """Coefficients of tau**j from those of s**j (s = tau / T) on each segment."""
    durations = np.diff(knots)[:, None]
    return b / durations ** np.arange(b.shape[1])


def deg12_padding(n):
    """deg12's segments alternate degrees 12 and 4: zero the quartic's top."""
    mask = np.ones((n, 13))
    mask[1::2, 5:] = 0.0
    return mask


@st.composite
def cases(draw, name, table, module):
    """(coeffs, knots): segments of 1e-3 .. 1e3 s, random states; 1 or 2 phases."""
    n_phases = draw(st.integers(1, 2))
    n = n_phases * len(table.segments)
    if table.coupled:  # adjacent durations within a factor 10 (see test_kernels.py)
        scale = draw(st.floats(-3, 3))
        exponents = [scale + e for e in draw(st.lists(st.floats(-1, 0), min_size=n, max_size=n))]
    else:
        exponents = draw(st.lists(st.floats(-3, 3), min_size=n, max_size=n))
    knots = draw(st.floats(-100, 100)) + np.concatenate([[0.0], np.cumsum(10.0**np.array(
        exponents))])
    if name == "deg12":
        b = draw(arrays(np.float64, (n, 13), elements=VALUES))
        return from_normalised(b * deg12_padding(n), knots), knots
    states = draw(arrays(np.float64, (n + 1, table.state_columns), elements=VALUES))
    interior = draw(arrays(np.float64, (n_phases * table.interior_per_phase,), elements=VALUES))
    return module.coefficients(knots, states, interior), knots


def random_case(name, table, module, rng):
    """Seeded numpy draw of the same kind, for the tests without hypothesis."""
    n = int(rng.integers(1, 3)) * len(table.segments)
    knots = rng.uniform(-5, 5) + np.concatenate([[0.0], np.cumsum(10 ** (
        rng.uniform(-3, 3, n) if not table.coupled else rng.uniform(-3, 3) + rng.uniform(-1, 0, n)
    ))])
    if name == "deg12":
        return from_normalised(rng.normal(size=(n, 13)) * 5 * deg12_padding(n), knots), knots
    states = rng.normal(size=(n + 1, table.state_columns)) * 5
    interior = rng.normal(size=(n // len(table.segments)) * table.interior_per_phase)
    return module.coefficients(knots, states, interior), knots


# --- agreement --------------------------------------------------------------

@pytest.mark.parametrize("name", TABLES)
@PROPERTY
@given(data=st.data())
def test_peaks_match_numpy_roots(name, data, modules):
    """Random values and durations 1e-3 .. 1e3 s: every peak to 1e-9 of the range."""
    module = modules[name]
    coeffs, knots = data.draw(cases(name, SPECS[name], module))
    reference = reference_segment_peaks(coeffs, knots)
    per_segment = module.segment_peaks(coeffs, knots)
    assert per_segment.shape == (len(knots) - 1, 4, 2)
    assert_close_to(per_segment, reference, tolerance(coeffs, knots, reference))
    peaks = module.peaks(coeffs, knots)
    assert peaks.shape == (4, 2)
    np.testing.assert_array_equal(peaks, whole(per_segment))


@pytest.mark.parametrize("name", TABLES)
def test_peaks_match_exact_real_roots(name, modules):
    """Seeded cases against SymPy's exact root isolation on the same rationals."""
    rng = np.random.default_rng(sum(map(ord, name)))
    for _ in range(2):
        coeffs, knots = random_case(name, SPECS[name], modules[name], rng)
        exact = exact_segment_peaks(coeffs, knots)
        assert_close_to(modules[name].segment_peaks(coeffs, knots), exact,
                        tolerance(coeffs, knots, exact))


@pytest.mark.parametrize("name", pspb_codegen.tables())
def test_no_dense_sample_exceeds_the_peaks(name, modules):
    """evaluate() at 2000 times per segment, and just left of every knot, stays
    within the peaks, and comes close to them."""
    module = modules[name]
    rng = np.random.default_rng(7 + sum(map(ord, name)))
    for _ in range(3):
        coeffs, knots = random_case(name, SPECS[name], module, rng)
        peaks = module.peaks(coeffs, knots)
        t = np.concatenate([*(np.linspace(a, b, 2000) for a, b in pairwise(knots)),
                            np.nextafter(knots[1:], -np.inf)])
        samples = module.evaluate(coeffs, knots, t)
        tol = tolerance(coeffs, knots, reference_segment_peaks(coeffs, knots), factor=1e-12)
        assert (samples <= peaks[:, 1] + tol).all()
        assert (samples >= peaks[:, 0] - tol).all()
        # A sample lies within 1/4000 of a segment of every extremum.
        gap = 1e-3 * (peaks[:, 1] - peaks[:, 0])
        assert (peaks[:, 1] - samples.max(axis=0) <= gap).all()
        assert (samples.min(axis=0) - peaks[:, 0] <= gap).all()


def test_one_sided_limits_at_knots_count(modules):
    """Jumps in P, V, A and J: some extremes exist only on one side of a knot."""
    module = modules["434-1"]
    knots = np.array([0.0, 1.0, 2.0, 3.0])
    coeffs = np.zeros((3, 5))
    coeffs[0, 3] = 1.0    # P = tau^3: A 0 -> 6 (its left limit at t = 1), J = 6
    coeffs[1, 4] = -0.25  # P = -tau^4 / 4: J 0 -> -6 (its left limit at t = 2)
    coeffs[2, 2] = -5.0   # P = -5 tau^2 + 5/3 tau^3: V 0 -> -5, A -10 -> 0, J = 10
    coeffs[2, 3] = 5.0 / 3.0
    expected = np.array([[-10.0 / 3.0, 1.0], [-5.0, 3.0], [-10.0, 6.0], [-6.0, 10.0]])
    np.testing.assert_allclose(module.peaks(coeffs, knots), expected, rtol=1e-15, atol=1e-15)
    # evaluate() takes the right-hand segment at a knot, so samples on the
    # knots miss the left-hand extremes: peaks has them from the limits.
    on_knots = module.evaluate(coeffs, knots, knots)
    assert on_knots[:, 2].max() == 0.0 and on_knots[:, 3].min() == 0.0


def test_real_434_1_jumps_are_counted_on_both_sides(modules):
    """A 434-1 trajectory: A and J jump at inner knots; peaks bound both sides."""
    module = modules["434-1"]
    coeffs, knots = random_case("434-1", SPECS["434-1"], module, np.random.default_rng(434))
    durations = np.diff(knots)
    left = np.array([[normalised(coeffs[i], durations[i]).deriv(r)(1.0) / durations[i] ** r
                      for r in range(4)] for i in range(len(durations))])
    right = coeffs[:, :4] * [1.0, 1.0, 2.0, 6.0]  # r! c_r
    jumps = np.abs(left[:-1] - right[1:])
    assert (jumps[:, 2:].max(axis=0) > 1e-3).all(), "the case must have jumps in A and J"
    peaks = module.peaks(coeffs, knots)
    tol = tolerance(coeffs, knots, reference_segment_peaks(coeffs, knots), factor=1e-12)
    for side in (left, right):
        assert (side.max(axis=0) <= peaks[:, 1] + tol).all()
        assert (side.min(axis=0) >= peaks[:, 0] - tol).all()
    limits = np.concatenate([left, right])
    assert any((np.abs(limits[:, r] - peaks[r, side]) <= tol[r]).any()
               for r in (2, 3) for side in (0, 1)), "a peak of A or J must be on a knot here"


def chebyshev_with_tilt(k):
    """T_12(x) -+ 0.3 (x - x_k)^2 in s = (x + 1) / 2: its peak on [0, 1] is T_12's
    extremum x_k = cos(k pi / 12), exactly +1 (k even) or -1 (k odd)."""
    x = Polynomial([-1.0, 2.0])
    tilt = 0.3 * (x - np.cos(k * np.pi / 12)) ** 2
    t12 = np.polynomial.Chebyshev.basis(12)(x)
    return (t12 - tilt if k % 2 == 0 else t12 + tilt).coef


@pytest.mark.parametrize("duration", [1e-3, 1.0, 1e3])
def test_degree_12_finds_every_extremum(duration, modules):
    """T_12 has 12 real roots (so has every derivative); a tilt makes each of
    its 13 extrema, in turn, the peak of the segment."""
    module = modules["deg12"]
    knots = 5.0 + np.array([0.0, duration, 2 * duration])
    for k in range(13):
        b = np.zeros((2, 13))
        b[0] = chebyshev_with_tilt(k)
        b[1, :5] = [0.5, -1.0, 2.0, 0.25, -1.5]
        coeffs = from_normalised(b, knots)
        got = module.segment_peaks(coeffs, knots)
        reference = reference_segment_peaks(coeffs, knots)
        assert_close_to(got, reference, tolerance(coeffs, knots, reference))
        # To the monomial basis' conditioning: T_12's terms sum to 7e8.
        assert abs(got[0, 0, int(k % 2 == 0)] - (1.0 if k % 2 == 0 else -1.0)) < 1e-6, k


def test_multiple_roots_and_constant_derivatives(modules):
    """(s - 1/2)^4 and (s - 1/2)^3: tangencies of every order; a constant; zero."""
    module = modules["656-1"]
    knots = np.array([0.0, 1.0, 2.0, 3.0])
    coeffs = np.zeros((3, 7))
    coeffs[0, :5] = Polynomial.fromroots([0.5] * 4).coef
    coeffs[1, :4] = Polynomial.fromroots([0.5] * 3).coef
    coeffs[2, 0] = 2.5
    got = module.segment_peaks(coeffs, knots)
    np.testing.assert_allclose(got[0], [[0.0, 0.0625], [-0.5, 0.5], [0.0, 3.0], [-12.0, 12.0]],
                               atol=1e-15)
    np.testing.assert_allclose(got[1], [[-0.125, 0.125], [0.0, 0.75], [-3.0, 3.0], [6.0, 6.0]],
                               atol=1e-15)
    np.testing.assert_array_equal(got[2], [[2.5, 2.5], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0]])


def test_into_variants_fill_and_return_out(modules):
    module = modules["545-2"]
    coeffs, knots = random_case("545-2", SPECS["545-2"], module, np.random.default_rng(5))
    out = np.full((4, 2), np.nan)
    assert module.peaks_into(coeffs, knots, out) is out
    np.testing.assert_array_equal(out, module.peaks(coeffs, knots))
    per_segment = np.full((len(knots) - 1, 4, 2), np.nan)
    assert module.segment_peaks_into(coeffs, knots, per_segment) is per_segment
    np.testing.assert_array_equal(per_segment, module.segment_peaks(coeffs, knots))


@pytest.mark.parametrize(("args", "message"), [
    ((np.zeros((3, 6)), np.array([0.0, 1.0, 2.0, 3.0])), r"coeffs: expected shape \(3, 7\)"),
    ((np.zeros((3, 7)), np.array([0.0, 1.0, 1.0, 3.0])), "knots: not strictly increasing"),
    ((np.zeros((2, 7)), np.array([0.0, 1.0, 3.0])), "knots: expected N_SEGMENTS"),
    ((np.where(np.eye(3, 7) > 0, np.nan, 0.0), np.array([0.0, 1.0, 2.0, 3.0])),
     r"coeffs: entry \[0, 0\] is not finite"),
])
def test_bad_inputs_raise_value_error(args, message, modules):
    for function in (modules["656-1"].peaks, modules["656-1"].segment_peaks):
        with pytest.raises(ValueError, match=message):
            function(*args)


def test_bad_out_shapes_raise_value_error(modules):
    knots, coeffs, module = np.array([0.0, 1.0, 2.0, 3.0]), np.zeros((3, 7)), modules["656-1"]
    with pytest.raises(ValueError, match=r"out: expected shape \(4, 2\)"):
        module.peaks_into(coeffs, knots, np.empty((4, 3)))
    with pytest.raises(ValueError, match=r"out: expected shape \(3, 4, 2\)"):
        module.segment_peaks_into(coeffs, knots, np.empty((2, 4, 2)))


# --- the C target -----------------------------------------------------------

@pytest.fixture(scope="module")
def c_library(tmp_path_factory, deg12):
    """The committed C sources of the presets and deg12's, in one library."""
    if shutil.which("gcc") is None:
        pytest.skip("needs gcc")
    library = tmp_path_factory.mktemp("c_peaks") / "libpeaks.so"
    sources = [*sorted((REPO / "generated" / "c").glob("*.c")), deg12 / "c" / "pspb_deg12.c"]
    subprocess.run(["gcc", "-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-O2",
                    "-fPIC", "-shared", "-o", str(library), *map(str, sources)],
                   check=True, capture_output=True, text=True)
    lib = ctypes.CDLL(str(library))
    for name in TABLES:
        for function in ("peaks", "segment_peaks"):
            getattr(lib, f"pspb_{name.replace('-', '_')}_{function}").argtypes = [
                DOUBLE_P, DOUBLE_P, ctypes.c_size_t, DOUBLE_P]
    return lib


def c_call(lib, name, function, coeffs, knots, shape):
    out = np.full(shape, -7.0)
    status = getattr(lib, f"pspb_{name.replace('-', '_')}_{function}")(
        coeffs.ctypes.data_as(DOUBLE_P), knots.ctypes.data_as(DOUBLE_P), len(knots),
        out.ctypes.data_as(DOUBLE_P))
    return status, out


@pytest.mark.parametrize("name", TABLES)
def test_c_peaks_equal_numba(name, c_library, modules):
    """The same peaks to 1e-12 of the range (FMA contraction may differ)."""
    module = modules[name]
    rng = np.random.default_rng(99 + sum(map(ord, name)))
    for _ in range(20):
        coeffs, knots = random_case(name, SPECS[name], module, rng)
        expected = module.segment_peaks(coeffs, knots)
        tol = tolerance(coeffs, knots, expected, factor=1e-12)
        status, got = c_call(c_library, name, "segment_peaks", coeffs, knots, expected.shape)
        assert status == 0
        assert_close_to(got, expected, tol)
        status, got = c_call(c_library, name, "peaks", coeffs, knots, (4, 2))
        assert status == 0
        assert_close_to(got, module.peaks(coeffs, knots), tol)


def test_c_peaks_error_codes_leave_out_untouched(c_library):
    knots, coeffs = np.array([0.0, 1.0, 2.0, 3.0]), np.zeros((3, 7))
    bad = coeffs.copy()
    bad[2, 6] = np.inf
    for function, shape in (("peaks", (4, 2)), ("segment_peaks", (3, 4, 2))):
        status, out = c_call(c_library, "656-1", function, bad, knots, shape)
        assert status == -6 and (out == -7.0).all()
        assert c_call(c_library, "656-1", function, coeffs, knots[::-1].copy(), shape)[0] == -3
        assert c_call(c_library, "656-1", function, coeffs, knots[:3].copy(), shape)[0] == -2
        call = getattr(c_library, f"pspb_656_1_{function}")
        assert call(None, knots.ctypes.data_as(DOUBLE_P), 4, out.ctypes.data_as(DOUBLE_P)) == -1
        assert call(coeffs.ctypes.data_as(DOUBLE_P), knots.ctypes.data_as(DOUBLE_P), 4,
                    None) == -1
