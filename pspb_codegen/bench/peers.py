"""Timing comparisons: the generated kernels against the routes users would
otherwise take (``python -m pspb_codegen bench``; ``benchmarks/`` holds the
pytest-benchmark suite, which reuses the peers defined here).

Every peer computes the same gait cycle (coefficients + 101 samples of P, V,
A, J on the paper's knots) and is checked against the kernel before it is
timed.  Figures are medians of repeated runs in one process, so ratios are
measured side by side.
"""

from __future__ import annotations

import math
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import textwrap
import time
import timeit
from collections.abc import Callable
from pathlib import Path

import numpy as np

from ..gait import PAPER_TABLE_XIV, paper_knots
from ..kernels import default_directory, load
from ..spec import ConstraintTable
from ..spec import table as builtin_table
from ..spec import tables as builtin_names

#: The paper's Table XIV: executed time of each technique, MATLAB, seconds.
KNOTS = paper_knots()
TIMES = np.linspace(0.0, 1.0, 101)


def cycle_inputs(table: ConstraintTable, seed: int = 2026):
    """Knots, states and interior values of one paper-grid gait cycle (degrees)."""
    rng = np.random.default_rng(seed)
    states = rng.normal(size=(len(KNOTS), max(table.state_columns, 4))) * [
        10.0, 50.0, 500.0, 5000.0, *[5e4] * (max(table.state_columns, 4) - 4)]
    interior = rng.normal(size=2 * table.interior_per_phase) * 10.0
    return KNOTS, states, interior


def evaluate_numpy(coeffs: np.ndarray, knots: np.ndarray, t: np.ndarray) -> np.ndarray:
    """P, V, A, J of piecewise coefficients with NumPy (right-continuous at knots)."""
    segment = np.clip(np.searchsorted(knots, t, side="right") - 1, 0, len(knots) - 2)
    tau = t - knots[segment]
    out = np.empty((len(t), 4))
    c = coeffs[segment]  # (n_t, degree + 1)
    for r in range(4):
        acc = np.zeros(len(t))
        for j in range(c.shape[1] - 1, r - 1, -1):
            acc = acc * tau + c[:, j] * math.perm(j, r)
        out[:, r] = acc
    return out


def _segment_inputs(table: ConstraintTable, states, interior):
    n = len(table.segments)
    values, position = [], 0
    for i in range(len(KNOTS) - 1):
        segment = table.segments[i % n]
        ys = []
        for c in segment.constraints:
            if c.kind == "start":
                ys.append(states[i, c.order])
            elif c.kind == "end":
                ys.append(states[i + 1, c.order])
            else:
                ys.append(interior[position])
                position += 1
        values.append((segment, ys))
    return values


def numpy_solve_peer(table: ConstraintTable) -> Callable:
    """Coefficients by ``numpy.linalg.solve`` per segment at run time, in physical time."""
    def cycle(knots, states, interior, t):
        coeffs = np.zeros((len(knots) - 1, table.max_degree + 1))
        for i, (segment, ys) in enumerate(_segment_inputs(table, states, interior)):
            duration = knots[i + 1] - knots[i]
            matrix = np.array([[math.perm(j, c.order) * (float(c.at) * duration) ** (j - c.order)
                                if j >= c.order else 0.0 for j in range(segment.degree + 1)]
                               for c in segment.constraints])
            coeffs[i, :segment.degree + 1] = np.linalg.solve(matrix, ys)
        return evaluate_numpy(coeffs, knots, t)
    return cycle


def lambdify_peer(table: ConstraintTable, modules: str = "numpy") -> Callable:
    """SymPy's ``lambdify`` of the same closed forms, evaluated with NumPy."""
    import sympy as sp

    from ..compiler import DURATION, RECIPROCAL, derive_coefficients

    solutions = derive_coefficients(table).segments
    functions = [sp.lambdify((DURATION, RECIPROCAL, *s.values), list(s.coefficients),
                             modules=modules) for s in solutions]

    def cycle(knots, states, interior, t):
        coeffs = np.zeros((len(knots) - 1, table.max_degree + 1))
        n = len(table.segments)
        for i, (segment, ys) in enumerate(_segment_inputs(table, states, interior)):
            duration = knots[i + 1] - knots[i]
            coeffs[i, :segment.degree + 1] = functions[i % n](duration, 1.0 / duration, *ys)
        return evaluate_numpy(coeffs, knots, t)
    return cycle


def pure_python_peer(table: ConstraintTable) -> Callable:
    """The same closed forms and Horner evaluation in plain Python (``math`` only)."""
    import sympy as sp

    from ..compiler import DURATION, RECIPROCAL, derive_coefficients

    solutions = derive_coefficients(table).segments
    functions = [sp.lambdify((DURATION, RECIPROCAL, *s.values), list(s.coefficients),
                             modules="math") for s in solutions]

    def cycle(knots, states, interior, t):
        knots_list, n = list(knots), len(table.segments)
        coeffs = []
        for i, (_segment, ys) in enumerate(_segment_inputs(table, states, interior)):
            duration = knots_list[i + 1] - knots_list[i]
            coeffs.append([float(x) for x in functions[i % n](duration, 1.0 / duration, *ys)])
        rows, i = [], 0
        for x in t.tolist():
            while i < len(coeffs) - 1 and x >= knots_list[i + 1]:
                i += 1
            while i > 0 and x < knots_list[i]:
                i -= 1
            tau, c = x - knots_list[i], coeffs[i]
            row = []
            for r in range(4):
                acc = 0.0
                for j in range(len(c) - 1, r - 1, -1):
                    acc = acc * tau + c[j] * math.perm(j, r)
                row.append(acc)
            rows.append(row)
        return np.array(rows)
    return cycle


def bpoly_peer(table: ConstraintTable) -> Callable | None:
    """``scipy.interpolate.BPoly.from_derivatives``, for tables it can express.

    It takes the same number of derivatives from a knot for both of its
    segments, so only tables pinning equal orders on both sides of every knot
    (and no interior constraints) qualify: 434-1 and 656-1 among the presets.
    """
    from scipy.interpolate import BPoly

    n = len(table.segments)
    counts = []
    for i in range(len(KNOTS)):
        left = table.segments[(i - 1) % n].end if i > 0 else None
        right = table.segments[i % n].start if i < len(KNOTS) - 1 else None
        orders = [tuple(c.order for c in side) for side in (left, right) if side is not None]
        if len(set(orders)) > 1 or orders[0] != tuple(range(len(orders[0]))):
            return None
        counts.append(len(orders[0]))
    if table.coupled or table.interior_per_phase:
        return None

    def cycle(knots, states, interior, t):
        poly = BPoly.from_derivatives(knots, [states[i, :k] for i, k in enumerate(counts)])
        return np.stack([poly(t, nu=r) for r in range(4)], axis=1)
    return cycle


def kernel_peer(table: ConstraintTable) -> Callable:
    """The generated kernel, one preallocated call (``trajectory_into``)."""
    kernel = load(table.name)
    out = np.empty((len(TIMES), 4))

    def cycle(knots, states, interior, t):
        kernel.trajectory_into(knots, states, interior, t, out)
        return out
    return cycle


def agree(got: np.ndarray, expected: np.ndarray, tolerance: float = 1e-8) -> bool:
    """Equal to ``tolerance`` of each column's (P, V, A, J) size."""
    return bool((np.abs(got - expected) <= tolerance * np.abs(expected).max(axis=0) + 1e-300)
                .all())


def measure(function: Callable, args: tuple, budget: float) -> dict[str, float]:
    """Median, min and max seconds per call, spending about ``budget`` seconds."""
    once = timeit.timeit(lambda: function(*args), number=1)
    number = max(1, int(0.02 / max(once, 1e-9)))
    repeats = max(3, min(200, int(budget / max(once * number, 1e-9))))
    runs = [t / number for t in timeit.repeat(lambda: function(*args), number=number,
                                               repeat=repeats)]
    return {"median_s": statistics.median(runs), "min_s": min(runs), "max_s": max(runs),
            "calls": number * repeats}


def process_start(name: str = "656-1") -> dict[str, float]:
    """Wall time of a fresh process importing a kernel and making one call.

    Cold: the module copied to an empty folder, so numba compiles it; warm:
    the same process start again, served from numba's on-disk cache.
    """
    folder = Path(tempfile.mkdtemp(prefix="pspb_bench_"))
    try:
        module = f"pspb_{name.replace('-', '_')}.py"
        shutil.copy(default_directory() / module, folder / module)
        probe = textwrap.dedent(f"""
            import numpy as np, pspb_codegen
            k = pspb_codegen.load({name!r}, {str(folder)!r})
            knots = np.array({KNOTS.tolist()!r})
            states = np.zeros((7, k.STATE_COLUMNS)); states[:, 0] = 1.0
            k.trajectory(knots, states, np.zeros(2 * k.N_INTERIOR), np.linspace(0, 1, 101))
        """)
        timings = {}
        for label in ("cold_s", "warm_s"):
            started = time.perf_counter()
            subprocess.run([sys.executable, "-c", probe], check=True)
            timings[label] = time.perf_counter() - started
        return timings
    finally:
        shutil.rmtree(folder, ignore_errors=True)


def build_time(table: ConstraintTable) -> float:
    """Seconds to derive and render one table (SymPy + Jinja2, no JIT)."""
    from ..compiler import compile_table

    started = time.perf_counter()
    compile_table(table)
    return time.perf_counter() - started


def run(quick: bool = False, progress: Callable[[str], None] | None = None,
        names: list[str] | None = None) -> dict:
    """Measure every row for the paper's presets (or ``names``); a JSON-ready dict."""
    budget = 0.2 if quick else 1.0
    names = names or [n for n in builtin_names() if not builtin_table(n).coupled]
    results = {}
    for name in names:
        if progress:
            progress(name)
        table = builtin_table(name)
        args = (*cycle_inputs(table), TIMES)
        ours = kernel_peer(table)
        expected = ours(*args).copy()
        peers = {"pspb kernel (trajectory_into)": ours,
                 "numpy.linalg.solve per segment": numpy_solve_peer(table),
                 "sympy.lambdify + NumPy": lambdify_peer(table),
                 "pure Python": pure_python_peer(table)}
        bpoly = bpoly_peer(table)
        if bpoly is not None:
            peers["scipy BPoly.from_derivatives"] = bpoly
        rows = {}
        for label, peer in peers.items():
            if not agree(peer(*args), expected):
                raise AssertionError(f"{label} disagrees with the kernel on {name}")
            rows[label] = measure(peer, args, budget)
        reference = rows["pspb kernel (trajectory_into)"]["median_s"]
        for row in rows.values():
            row["ratio_to_kernel"] = row["median_s"] / reference
        results[name] = {"rows": rows, "build_s": build_time(table),
                         "paper_table_xiv_s": PAPER_TABLE_XIV[name[:3]]}
    start = {} if quick else process_start()
    return {"machine": {"cpus": os.cpu_count(), "python": sys.version.split()[0]},
            "quick": quick, "presets": results, "process_start": start}


def format_table(result: dict) -> str:
    """The printed report: per preset, each row's median, min–max and ratio."""
    lines = []
    for name, entry in result["presets"].items():
        lines.append(f"{name}  (paper's Table XIV, MATLAB: {entry['paper_table_xiv_s'] * 1e3:.1f} "
                     f"ms; build here: {entry['build_s'] * 1e3:.0f} ms)")
        for label, row in entry["rows"].items():
            lines.append(f"  {label:34s} median {_time(row['median_s'])}  "
                         f"[{_time(row['min_s'])} – {_time(row['max_s'])}]  "
                         f"×{row['ratio_to_kernel']:.1f}  "
                         f"({entry['paper_table_xiv_s'] / row['median_s']:,.0f}× faster than "
                         "the paper)")
    if result["process_start"]:
        start = result["process_start"]
        lines.append(f"process start + first call of 656-1: cold (JIT) {start['cold_s']:.2f} s, "
                     f"warm (cached) {start['warm_s']:.2f} s")
    return "\n".join(lines)


def _time(seconds: float) -> str:
    for unit, scale in (("s", 1.0), ("ms", 1e-3), ("µs", 1e-6)):
        if seconds >= scale:
            return f"{seconds / scale:7.2f} {unit}"
    return f"{seconds / 1e-9:7.0f} ns"
