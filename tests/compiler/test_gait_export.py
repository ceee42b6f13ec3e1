"""A gait's plan as C99 (compiler/gait_export.py) against the numba kernels, over two cycles."""

from __future__ import annotations

import ctypes
import json
import math
import os
import re
import shutil
import subprocess
import sys

import numpy as np
import pytest
from conftest import REPO

import pspb_codegen
from pspb_codegen.common import SettingError
from pspb_codegen.compiler.gait_export import EXACT_CYCLES, render_gait_c
from pspb_codegen.design import PlanSettings, load_reference, make_plan, plan_builtin

CFLAGS = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-O2"]
DOUBLE_P = ctypes.POINTER(ctypes.c_double)
needs_gcc = pytest.mark.skipif(shutil.which("gcc") is None, reason="needs gcc")
needs_gxx = pytest.mark.skipif(shutil.which("g++") is None, reason="needs g++")
#: Hostile for C and C++: comment ends, quotes, a trigraph, a backslash, a newline, non-ASCII.
HOSTILE = '*/ int evil(void) { return 1; } /* "??/\\\n é'


def gait_plans() -> dict[str, list]:
    """Two gaits of real plans: the paper's timing, and one 1.1 times slower from 0.25 s."""
    ref = load_reference(PlanSettings(reference="winter", timing="paper"))
    # A user's joint: another table on 12 segments of its own, not the timing's 6.
    toe = make_plan(ref, pspb_codegen.table("cubic-c2"), pspb_codegen.load("cubic-c2"),
                    knots=np.linspace(0.0, 1.0, 13))
    walk = [("hip", plan_builtin(ref, "656-1")), ("knee", plan_builtin(ref, "545-2")),
            ("ankle", plan_builtin(ref, "434-1")), ("toe", toe)]
    slow = []
    for joint, plan in walk:
        scaled = plan.time_scaled(1.1)
        slow.append((joint, scaled.with_inputs(knots=scaled.knots + 0.25)))
    return {"walk": walk, "slow_walk": slow}


def joints_of(plans) -> list[tuple[str, np.ndarray, np.ndarray]]:
    return [(joint, plan.knots, plan.coefficients) for joint, plan in plans]


def compile_gait(folder, files: dict[str, str]) -> ctypes.CDLL:
    """The files written to ``folder``, compiled with warnings as errors, loaded with ctypes."""
    folder.mkdir(parents=True, exist_ok=True)
    for file_name, text in files.items():
        (folder / file_name).write_text(text, encoding="utf-8")
    (source,) = [folder / n for n in files if n.endswith(".c")]
    obj = folder / "gait.o"
    subprocess.run(["gcc", *CFLAGS, "-c", str(source), "-o", str(obj)], check=True,
                   capture_output=True, text=True)
    if shutil.which("nm"):  # nothing from libm or libc
        undefined = subprocess.run(["nm", "-u", str(obj)], capture_output=True, text=True,
                                   check=True).stdout.split()
        assert undefined == [], undefined
    library = folder / f"lib{source.stem}.so"
    subprocess.run(["gcc", *CFLAGS, "-shared", "-fPIC", str(source), "-o", str(library)],
                   check=True, capture_output=True, text=True)
    lib = ctypes.CDLL(str(library))
    name = source.stem
    getattr(lib, f"{name}_evaluate").argtypes = [ctypes.c_double, DOUBLE_P]
    getattr(lib, f"{name}_evaluate").restype = None
    getattr(lib, f"{name}_evaluate_batch").argtypes = [DOUBLE_P, ctypes.c_size_t, DOUBLE_P]
    getattr(lib, f"{name}_evaluate_batch").restype = None
    getattr(lib, f"{name}_cycle_time").argtypes = [ctypes.c_double]
    getattr(lib, f"{name}_cycle_time").restype = ctypes.c_double
    return lib


def c_batch(lib, name: str, n_joints: int, t) -> np.ndarray:
    t = np.ascontiguousarray(t, dtype=float)
    out = np.full((len(t), n_joints, 4), -7.0)
    getattr(lib, f"{name}_evaluate_batch")(t.ctypes.data_as(DOUBLE_P), len(t),
                                           out.ctypes.data_as(DOUBLE_P))
    return out


def c_single(lib, name: str, n_joints: int, t: float) -> np.ndarray:
    out = np.full((n_joints, 4), -7.0)
    getattr(lib, f"{name}_evaluate")(t, out.ctypes.data_as(DOUBLE_P))
    return out


def cycle_time(t: float, start: float, duration: float) -> float:
    """The reduction the header documents, from ``math.fmod`` (exact), not from the C."""
    rest = math.fmod(t - start, duration)
    if rest < 0:
        rest = duration + rest  # backwards; rounds once
    if rest >= duration:
        rest = math.nextafter(duration, 0.0)
    return start + rest


@pytest.fixture(scope="module")
def gaits(tmp_path_factory):
    """name -> (plans, start, duration, compiled library); None when gcc is missing."""
    built = {}
    for name, plans in gait_plans().items():
        lib = None
        if shutil.which("gcc"):
            lib = compile_gait(tmp_path_factory.mktemp(name), render_gait_c(
                name, joints_of(plans), source="tests/compiler/test_gait_export.py"))
        knots = plans[0][1].knots
        built[name] = (plans, float(knots[0]), float(knots[-1] - knots[0]), lib)
    return built


def sample_times(plans, start: float, duration: float) -> np.ndarray:
    """Two consecutive cycles densely, every knot of both, one ulp before each, negative times."""
    knots = np.unique(np.concatenate([plan.knots for _, plan in plans]))
    on_knots = np.concatenate([knots + m * duration for m in (0, 1, -1, -2)])
    dense = start + np.linspace(0.0, 2 * duration, 2001)
    backwards = start - np.linspace(0.0, 2 * duration, 801)
    times = np.concatenate([dense, backwards, on_knots, np.nextafter(on_knots, -np.inf),
                            np.nextafter(on_knots, np.inf)])
    return times


def numba_reference(plans, times, start: float, duration: float) -> np.ndarray:
    reduced = np.array([cycle_time(t, start, duration) for t in times])
    return np.stack([plan.kernel.evaluate(plan.coefficients, plan.knots, reduced)
                     for _, plan in plans], axis=1)


def joint_range(plans) -> np.ndarray:
    """``(n_joints, 4)``: max - min of P, V, A, J of each joint over its cycle."""
    ranges = []
    for _, plan in plans:
        t = np.linspace(plan.knots[0], plan.knots[-1], 4001)
        values = plan.kernel.evaluate(plan.coefficients, plan.knots, t)
        ranges.append(np.ptp(values, axis=0))
    return np.array(ranges)


@needs_gcc
@pytest.mark.parametrize("name", ["walk", "slow_walk"])
def test_c_agrees_with_numba_over_two_cycles(name, gaits):
    plans, start, duration, lib = gaits[name]
    times = sample_times(plans, start, duration)
    out = c_batch(lib, name, len(plans), times)
    expected = numba_reference(plans, times, start, duration)
    error = np.abs(out - expected) / np.maximum(joint_range(plans), np.finfo(float).tiny)
    worst = np.unravel_index(np.argmax(error), error.shape)
    assert error.max() <= 1e-12, (error.max(), times[worst[0]], worst)
    # The batch is the single-time function, time after time.
    for k in (0, 7, len(times) - 1):
        assert np.array_equal(c_single(lib, name, len(plans), times[k]), out[k])


@needs_gcc
def test_consecutive_cycles_give_identical_values(gaits):
    plans, start, duration, lib = gaits["walk"]
    assert (start, duration) == (0.0, 1.0)
    t = np.arange(1024) / 1024  # t + m is exact, so is its reduction
    first = c_batch(lib, "walk", len(plans), t)
    for m in (1.0, 2.0, -1.0, -2.0, 12345.0):
        assert np.array_equal(c_batch(lib, "walk", len(plans), t + m), first), m


@needs_gcc
@pytest.mark.parametrize("name", ["walk", "slow_walk"])
def test_cycle_time_is_exact_within_the_bound(name, gaits):
    _, start, duration, lib = gaits[name]
    reduce_c = getattr(lib, f"{name}_cycle_time")
    rng = np.random.default_rng(25)
    edge = EXACT_CYCLES - 2  # whole + a fraction of a cycle stays below the bound
    cycles = np.concatenate([np.arange(-4, 5), [-edge, edge], rng.integers(-edge, edge, 200)])
    times = []
    for k in cycles:
        whole = start + float(k) * duration
        times += [whole, math.nextafter(whole, -math.inf), math.nextafter(whole, math.inf),
                  whole + rng.uniform(0, duration)]
    for t in times:
        assert reduce_c(t) == cycle_time(t, start, duration), t
        assert start <= reduce_c(t) <= start + duration


@needs_gcc
@pytest.mark.parametrize("name", ["walk", "slow_walk"])
def test_beyond_the_bound_and_non_finite_times(name, gaits):
    plans, start, duration, lib = gaits[name]
    reduce_c = getattr(lib, f"{name}_cycle_time")
    bound = EXACT_CYCLES * duration
    for t in (bound, -bound, 3.3e9, -7.1e12, 2.0**60 + 2.0**8, 1e300, -1.7976931348623157e308):
        assert start <= reduce_c(t) <= start + duration, t
        assert np.isfinite(c_single(lib, name, len(plans), t)).all(), t
        # As accurate as t itself: within a few ulps of t of the exact reduction.
        exact = cycle_time(t, start, duration)
        gap = min(abs(reduce_c(t) - exact), duration - abs(reduce_c(t) - exact))
        assert gap <= 4 * math.ulp(t) + 4 * math.ulp(duration), t
    for t in (math.nan, math.inf, -math.inf):
        assert math.isnan(reduce_c(t))
        assert np.isnan(c_single(lib, name, len(plans), t)).all(), t


#: Joints of values that must reach C exactly: -0.0, the smallest subnormal, the largest double.
EDGE_VALUES = [-0.0, 5e-324, 1.7976931348623157e308, -1e-300]
LITERALS = [
    ("edge", np.array([-0.0, 5e-324, 1e-300, 0.5, 1.0]),
     np.array([[1.0, 2.0, 3.0, 4.0], EDGE_VALUES]).T),
    ("steps", np.array([-0.0, 0.25, 0.5, 1.0]), np.array([[1.0], [2.0], [3.0]])),
]


@needs_gcc
def test_literals_read_back_exactly_and_knots_take_the_right_segment(tmp_path):
    files = render_gait_c("edges", LITERALS)
    assert "#define EDGES_CYCLE_START (-0.0)" in files["edges.h"]
    lib = compile_gait(tmp_path, files)
    knots = LITERALS[0][1]
    out = c_batch(lib, "edges", 2, knots[:-1])
    # At a knot, tau is 0: V is the coefficient itself, bit for bit (the sign of -0.0 too).
    assert out[:, 0, 1].tobytes() == np.array(EDGE_VALUES).tobytes()
    assert out[:, 0, 0].tolist() == [1.0, 2.0, 3.0, 4.0]
    # A piecewise constant: on an interior knot the right segment, one ulp before the left;
    # just before the start is the end of the cycle before.
    steps = {0.25: 2.0, math.nextafter(0.25, 0): 1.0, 0.5: 3.0, 1.0: 1.0,
             math.nextafter(1.0, 0): 3.0, -1e-300: 3.0, -0.75: 2.0, 1.5: 3.0}
    for t, value in steps.items():
        assert c_single(lib, "edges", 2, t)[1].tolist() == [value, 0.0, 0.0, 0.0], t


def test_output_is_deterministic_and_uses_no_libm_or_allocation():
    joints = [(n, list(k), [list(r) for r in c]) for n, k, c in LITERALS]
    files = render_gait_c("edges", LITERALS, source="here")
    assert files == render_gait_c("edges", joints, source="here")  # arrays or lists
    script = ("import json, sys\nfrom pspb_codegen.compiler.gait_export import render_gait_c\n"
              "print(json.dumps(render_gait_c('edges', json.loads(sys.argv[1]), source='here')))")
    other_seed = subprocess.run(
        [sys.executable, "-c", script, json.dumps(joints)], check=True,
        capture_output=True, text=True, env={**os.environ, "PYTHONHASHSEED": "12345"}, cwd=REPO)
    assert json.loads(other_seed.stdout) == files
    assert sorted(files) == ["edges.c", "edges.h"]
    for text in files.values():
        for forbidden in ("#include <math.h>", "malloc", "__DATE__", "__TIME__"):
            assert forbidden not in text, forbidden
        code = re.sub(r"/\*.*?\*/", "", text, flags=re.DOTALL)  # the comments name fmod
        for call in ("free", "pow", "fmod", "floor", "trunc", "nextafter"):
            assert not re.search(rf"\b{call}\s*\(", code), call
        for line in text.splitlines():  # no mutable state: statics are constants or functions
            assert not line.lstrip().startswith("static ") or (
                line.startswith("static const ") or (line.startswith("static") and "(" in line))
        assert " * source: here\n" in text and " * table: gait edges\n" in text
        assert re.search(r"content-sha256: [0-9a-f]{64}\n", text)


@needs_gcc
def test_hostile_names_stay_inert(tmp_path):
    joints = [(HOSTILE, np.array([0.0, 1.0]), np.array([[1.0, 2.0]])),
              ("knee", np.array([0.0, 1.0]), np.array([[3.0]]))]
    lib = compile_gait(tmp_path, render_gait_c("hostile", joints, source="a??/" + HOSTILE))
    names = (ctypes.c_char_p * 2).in_dll(lib, "hostile_joint_names")
    assert list(names) == [HOSTILE.encode("utf-8"), b"knee"]
    symbols = subprocess.run(["nm", str(tmp_path / "gait.o")], capture_output=True,
                             text=True).stdout if shutil.which("nm") else ""
    assert "evil" not in symbols


@needs_gxx
def test_header_compiles_as_cxx_with_c_linkage(tmp_path):
    header = render_gait_c("walk", LITERALS)["walk.h"]
    assert 'extern "C" {' in header
    # Redeclaring with C linkage is an error if the header gave the names C++ linkage.
    user = ('#include "walk.h"\n'
            'extern "C" void walk_evaluate(double t, double out[][4]);\n'
            'extern "C" void walk_evaluate_batch(const double *t, size_t n,\n'
            '                                    double (*out)[WALK_JOINTS][4]);\n'
            'extern "C" double walk_cycle_time(double t);\n'
            'extern "C" const char *const walk_joint_names[WALK_JOINTS];\n'
            'static_assert(WALK_JOINTS == 2, "two joints");\n'
            'double first(double t) {\n'
            '    double out[WALK_JOINTS][4];\n'
            '    walk_evaluate(t, out);\n'
            '    return out[0][0] + WALK_CYCLE_START + WALK_CYCLE_DURATION;\n'
            '}\n')
    (tmp_path / "user.cpp").write_text(user)

    def compiles(text: str) -> subprocess.CompletedProcess:
        (tmp_path / "walk.h").write_text(text)
        return subprocess.run(["g++", "-fsyntax-only", "-Wall", "-Wextra", "-Werror", "-pedantic",
                               "-x", "c++", str(tmp_path / "user.cpp")], capture_output=True,
                              text=True)

    result = compiles(header)
    assert result.returncode == 0, result.stderr
    # The check has teeth: without the guard the same file does not compile.
    unguarded = re.sub(r'#ifdef __cplusplus\n(extern "C" \{|\})\n#endif\n', "", header)
    assert "__cplusplus" not in unguarded
    assert compiles(unguarded).returncode != 0


GOOD_KNOTS = np.array([0.0, 0.5, 1.0])
GOOD_COEFFS = np.zeros((2, 3))


@pytest.mark.parametrize(("name", "joints", "message"), [
    ("1walk", [("hip", GOOD_KNOTS, GOOD_COEFFS)], "must be a C identifier"),
    ("walk-2", [("hip", GOOD_KNOTS, GOOD_COEFFS)], "must be a C identifier"),
    ("_walk", [("hip", GOOD_KNOTS, GOOD_COEFFS)], "must be a C identifier"),
    ("wälk", [("hip", GOOD_KNOTS, GOOD_COEFFS)], "must be a C identifier"),
    ("walk\n", [("hip", GOOD_KNOTS, GOOD_COEFFS)], "must be a C identifier"),
    ("walk", [], "no joints"),
    ("walk", [("hip", np.array([0.0, np.nan, 1.0]), GOOD_COEFFS)], "knots must be finite"),
    ("walk", [("hip", np.array([0.0, 0.5, np.inf]), GOOD_COEFFS)], "knots must be finite"),
    ("walk", [("hip", np.array([0.0, 0.5, 0.5]), GOOD_COEFFS)], "strictly increasing"),
    ("walk", [("hip", np.array([0.0, 1.0, 0.5]), GOOD_COEFFS)], "strictly increasing"),
    ("walk", [("hip", np.array([0.0]), np.zeros((0, 3)))], "at least 2 knots"),
    ("walk", [("hip", np.array([[0.0], [0.5], [1.0]]), GOOD_COEFFS)], "1-D sequence"),
    ("walk", [("hip", ["0", "0.5", "1"], GOOD_COEFFS)], "1-D sequence"),
    ("walk", [("hip", GOOD_KNOTS, np.zeros(2))], "coeffs must be"),
    ("walk", [("hip", GOOD_KNOTS, GOOD_COEFFS),
              ("knee", np.array([0.1, 0.5, 1.0]), GOOD_COEFFS)], "share one cycle"),
    ("walk", [("hip", GOOD_KNOTS, GOOD_COEFFS),
              ("knee", np.array([0.0, 0.5, 1.25]), GOOD_COEFFS)], "share one cycle"),
    ("walk", [("hip", GOOD_KNOTS, np.zeros((3, 3)))], "2 rows"),
    ("walk", [("hip", GOOD_KNOTS, [[1.0, 2.0], [1.0]])], "2 rows"),
    ("walk", [("hip", GOOD_KNOTS, np.array([[1.0, np.inf], [0.0, 0.0]]))], "coeffs must be finite"),
    ("walk", [("hip", GOOD_KNOTS, GOOD_COEFFS), ("hip", GOOD_KNOTS, GOOD_COEFFS)], "given twice"),
    ("walk", [("", GOOD_KNOTS, GOOD_COEFFS)], "non-empty name"),
])
def test_refusals_are_one_line(name, joints, message):
    with pytest.raises(SettingError, match=message) as caught:
        render_gait_c(name, joints)
    assert "\n" not in str(caught.value)
