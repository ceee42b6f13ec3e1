"""Independent expected values for what ``report`` and ``simulate`` write.

Nothing here imports ``pspb_codegen``: the inputs are the shipped data and
specifications (the stride CSVs and ``strides.toml``, the preset TOML files)
and the definitions of docs/reference.md and docs/dynamics.md, written out
again with numpy and SciPy.

- the reference model: a plain least-squares Fourier fit with a linear drift,
  differentiated through complex exponentials;
- the trajectories: one dense ``numpy.linalg.solve`` per phase of the table's
  constraint system in physical local time (segments of an uncoupled table
  are independent blocks; a coupled table adds its continuity rows), every
  constraint value read off the reference where the constraint sits;
- the metrics: the formulas of docs/reference.md, ∫J² by Gauss-Legendre
  quadrature and peak jerk by dense sampling (the product uses exact
  polynomial integration and roots);
- the exact peaks of P, V, A, J: numpy's companion-matrix roots of the next
  derivative of each segment, plus both ends of every segment (the product's
  kernels isolate the roots top-down with Newton's method).
"""

from __future__ import annotations

import csv
import math
import tomllib
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path

import numpy as np

PACKAGE = Path(__file__).resolve().parent.parent / "pspb_codegen"
ORDERS = {"P": 0, "V": 1, "A": 2, "J": 3, "S": 4}
QUANTITIES = ("position", "velocity", "acceleration", "jerk")


# ---- strides and the Fourier reference (docs/reference.md) -------------------------------

def stride(name: str) -> tuple[np.ndarray, np.ndarray, float]:
    """Time (s, from 0), hip angle (deg) and toe-off fraction of a shipped stride."""
    meta = tomllib.loads((PACKAGE / "gait" / "reference" / "strides.toml").read_text("utf-8"))[name]
    with open(PACKAGE / "gait" / "reference" / meta["file"], newline="", encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    time = np.array([float(r["time_s"]) for r in rows])
    angle = np.array([float(r["hip_flexion_deg"]) for r in rows])
    return time - time[0], angle, float(meta["toe_off"])


@dataclass(frozen=True)
class Fourier:
    """``θ = a0 + d (x − ½) + Σ Re[c_h e^{2πihx}]``, ``x = t / cycle``."""

    a0: float
    drift: float
    c: np.ndarray  # complex c_h = a_h − i b_h, h = 1..H
    cycle: float

    @classmethod
    def fit(cls, time: np.ndarray, angle: np.ndarray, harmonics: int = 8) -> Fourier:
        x = time / (time[-1] - time[0])
        h = np.arange(1, harmonics + 1)
        design = np.column_stack([np.ones_like(x), x - 0.5, np.cos(2 * np.pi * np.outer(x, h)),
                                  np.sin(2 * np.pi * np.outer(x, h))])
        coef = np.linalg.lstsq(design, angle, rcond=None)[0]
        cos, sin = coef[2:2 + harmonics], coef[2 + harmonics:]
        return cls(coef[0], coef[1], cos - 1j * sin, float(time[-1] - time[0]))

    def timed(self, cycle: float) -> Fourier:
        """The same motion on another cycle duration (uniform time scaling)."""
        return Fourier(self.a0, self.drift, self.c, cycle)

    def __call__(self, t, order: int = 0) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        omega = 2 * np.pi * np.arange(1, len(self.c) + 1) / self.cycle
        periodic = np.real(np.exp(1j * np.multiply.outer(t, omega)) @ (self.c * (1j * omega)
                                                                       ** order))
        if order == 0:
            return self.a0 + self.drift * (t / self.cycle - 0.5) + periodic
        return periodic + (self.drift / self.cycle if order == 1 else 0.0)


# ---- tables, read from the preset TOML (docs/tables.md) -----------------------------------

def _order(value) -> int:
    return value if isinstance(value, int) else ORDERS[value.upper()]


def _fraction(value) -> Fraction:
    return Fraction(value) if isinstance(value, str) else Fraction(str(value))


def preset_tables() -> dict[str, dict]:
    """``name -> {"segments": [(degree, [(at, order), ...])], "couplings": {knot: orders}}``."""
    out = {}
    for path in sorted((PACKAGE / "spec" / "preset_tables").glob("*.toml")):
        out.update(toml_tables(path.read_text("utf-8")))
    return out


def toml_tables(text: str) -> dict[str, dict]:
    """The tables of one TOML text, as :func:`preset_tables` gives them."""
    out = {}
    for entry in tomllib.loads(text)["table"]:
        segments = []
        for s in entry["segment"]:
            pins = [(Fraction(0), _order(o)) for o in s.get("start", [])]
            pins += [(Fraction(1), _order(o)) for o in s.get("end", [])]
            pins += [(_fraction(c["at"]), _order(c["order"])) for c in s.get("interior", [])]
            segments.append((s["degree"], pins))
        couplings = {k["at"]: [_order(o) for o in k["continuous"]]
                     for k in entry.get("knot", [])}
        out[entry["name"]] = {"segments": segments, "couplings": couplings}
    return out


def gait_knots(cycle: float, toe_off: float) -> np.ndarray:
    """Stance then swing, via points at 20 % and 80 % of each phase."""
    s = toe_off * cycle
    w = cycle - s
    return np.array([0, 0.2 * s, 0.8 * s, s, s + 0.2 * w, s + 0.8 * w, cycle])


def _row(degree: int, tau: float, order: int) -> np.ndarray:
    """``d^order/dτ^order τ^j`` at ``τ``, ``j = 0..degree``."""
    return np.array([math.perm(j, order) * tau ** (j - order) if j >= order else 0.0
                     for j in range(degree + 1)])


def solve_table(table: dict, knots: np.ndarray, reference) -> list[np.ndarray]:
    """Coefficients of ``τ^j`` of every segment, one dense solve per phase."""
    segments = table["segments"]
    n = len(segments)
    width = [d + 1 for d, _ in segments]
    offset = np.r_[0, np.cumsum(width)]
    out = []
    for phase in range((len(knots) - 1) // n):
        local = knots[phase * n:phase * n + n + 1]
        rows, rhs = [], []
        for i, (degree, pins) in enumerate(segments):
            duration = local[i + 1] - local[i]
            for at, order in pins:
                row = np.zeros(offset[-1])
                row[offset[i]:offset[i + 1]] = _row(degree, float(at) * duration, order)
                rows.append(row)
                rhs.append(float(reference(local[i] + float(at) * duration, order)))
        for knot, orders in table["couplings"].items():
            i = knot - 1
            for r in orders:
                row = np.zeros(offset[-1])
                row[offset[i]:offset[i + 1]] = _row(segments[i][0], local[i + 1] - local[i], r)
                row[offset[i + 1]:offset[i + 2]] -= _row(segments[i + 1][0], 0.0, r)
                rows.append(row)
                rhs.append(0.0)
        solution = np.linalg.solve(np.array(rows), np.array(rhs))
        out += [solution[offset[i]:offset[i + 1]] for i in range(n)]
    return out


@dataclass(frozen=True)
class Piecewise:
    """A piecewise polynomial; a time on a knot belongs to the segment on its right."""

    knots: np.ndarray
    coeffs: list[np.ndarray]

    def segment(self, t, side: str = "right") -> np.ndarray:
        i = np.searchsorted(self.knots, t, side=side) - 1
        return np.clip(i, 0, len(self.coeffs) - 1)

    def on(self, i: int, tau, order: int = 0):
        """Derivative ``order`` of segment ``i`` at local time ``tau`` (Horner)."""
        c = self.coeffs[i]
        total = 0.0 * np.asarray(tau, dtype=float)
        for j in range(len(c) - 1, order - 1, -1):
            total = total * tau + math.perm(j, order) * c[j]
        return total

    def __call__(self, t, order: int = 0, side: str = "right") -> np.ndarray:
        t = np.atleast_1d(np.asarray(t, dtype=float))
        seg = self.segment(t, side)
        return np.array([self.on(i, x - self.knots[i], order) for i, x in zip(seg, t,
                                                                                strict=True)])

    def pvaj(self, t) -> np.ndarray:
        return np.stack([self(t, r) for r in range(4)], axis=1)

    def padded(self, width: int) -> np.ndarray:
        """The kernel API's ``coeffs`` layout, zero-padded to ``width`` columns."""
        out = np.zeros((len(self.coeffs), width))
        for i, c in enumerate(self.coeffs):
            out[i, :len(c)] = c
        return out


def plan(name: str, stride_name: str = "winter", timing: str = "paper",
         harmonics: int = 8) -> tuple[Piecewise, Fourier, np.ndarray]:
    """The trajectory of table ``name`` planned on a stride, its reference and knots."""
    time, angle, toe_off = stride(stride_name)
    reference = Fourier.fit(time, angle, harmonics)
    if timing == "paper":
        reference, toe_off = reference.timed(1.0), 0.6
    knots = gait_knots(reference.cycle, toe_off)
    return Piecewise(knots, solve_table(preset_tables()[name], knots, reference)), reference, \
        knots


# ---- metrics (docs/reference.md) ----------------------------------------------------------

def scores(error) -> dict[str, float]:
    e = np.asarray(error, dtype=float)
    return {"rmse": math.sqrt(np.mean(e**2)), "ade": math.sqrt(np.sum(e**2)) / e.size,
            "mae": float(np.mean(np.abs(e))), "max": float(np.max(np.abs(e)))}


def table_metrics(trajectory: Piecewise, reference: Fourier, stretch: float = 0.0) -> dict:
    """What metrics.json says of one table, except dynamics.

    ``stretch`` scores against the reference at times ``t (1 + stretch)``:
    the timing error the pinned figures must be able to detect.
    """
    knots = trajectory.knots
    grid = np.linspace(0, knots[-1], 101)

    def ref(t, r):
        return reference(np.asarray(t) * (1 + stretch), r)

    out = {q: scores(trajectory(grid, r) - ref(grid, r)) for r, q in enumerate(QUANTITIES)}
    out["via_points"] = []
    for k in range(1, len(knots) - 1):
        window = np.linspace(knots[k] - 0.01, knots[k] + 0.01, 21)
        out["via_points"].append({q: scores(trajectory(window, r) - ref(window, r))["rmse"]
                                  for r, q in enumerate(QUANTITIES)})
    inner = knots[1:-1]
    out["knot_jumps"] = {q: (trajectory(inner, r) - trajectory(inner, r, "left")).tolist()
                         for r, q in enumerate(QUANTITIES)}
    squared = (trajectory(grid) - ref(grid, 0)) ** 2
    seg = trajectory.segment(grid)
    out["position_error_share_by_segment"] = [squared[seg == i].sum() / squared.sum()
                                              for i in range(len(knots) - 1)]
    nodes, weights = np.polynomial.legendre.leggauss(12)  # exact to degree 23
    integral, peak = 0.0, 0.0
    for i in range(len(knots) - 1):
        duration = knots[i + 1] - knots[i]
        tau = 0.5 * duration * (nodes + 1)
        integral += 0.5 * duration * float(weights @ trajectory.on(i, tau, 3) ** 2)
        dense = np.linspace(0, duration, 40001)
        peak = max(peak, float(np.abs(trajectory.on(i, dense, 3)).max()))
    out["integrated_squared_jerk_deg2_per_s5"] = integral
    out["peak_jerk_deg_per_s3"] = peak
    out["peaks"] = {q: dict(zip(("min", "max"), row, strict=True))
                    for q, row in zip(QUANTITIES, exact_peaks(trajectory), strict=True)}
    return out


def exact_peaks(trajectory: Piecewise) -> np.ndarray:
    """``(4, 2)``: min and max of P, V, A, J over the knots' span.

    Each segment's extremes of derivative ``r`` lie at its two ends (so both
    one-sided limits at every knot count) or at real roots of derivative
    ``r + 1`` inside it.
    """
    out = np.array([[np.inf, -np.inf]] * 4)
    poly = np.polynomial.Polynomial
    for i, c in enumerate(trajectory.coeffs):
        duration = trajectory.knots[i + 1] - trajectory.knots[i]
        for r in range(4):
            p = poly(c).deriv(r)
            points = [0.0, duration]
            slope = p.deriv()
            if slope.degree() > 0 and np.any(slope.coef):
                points += [z.real for z in slope.roots()
                           if abs(z.imag) < 1e-9 * max(1.0, abs(z)) and 0 < z.real < duration]
            values = p(np.array(points))
            out[r] = min(out[r, 0], values.min()), max(out[r, 1], values.max())
    return out
