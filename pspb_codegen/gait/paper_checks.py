"""What the paper's published numbers can be (issue 16): a bound and a metric.

Two checks on the paper's Tables VIII-X, as pure functions over plain arrays
and dicts (no kernels, no report state):

* **The Wirtinger bound.** A trajectory that passes through the reference at
  its knots has a position error ``e`` that vanishes at both ends of every
  segment, so Wirtinger's inequality on a segment of length ``T`` gives
  ``∫e² ≤ (T/π)² ∫e′²``; summed over the cycle,
  ``RMSE(P) ≤ (T_max/π)·RMSE(V)`` with ``T_max`` the longest segment.  A
  published (P, V) pair whose ratio exceeds the bound cannot be two RMSEs of
  such a trajectory against one reference.
* **Sum before square.** ``sqrt((Σe)²/N)`` and ``|Σe|/N`` keep the paper's
  RMSE/ADE ratio of exactly √N.  On a grid whose knots are grid points, the
  -1 and -2 variants of 4-3-4 and of 6-5-6 differ by symmetric bumps whose
  velocity sums to zero, so their velocity values tie, as the paper's do.

:func:`paper_checks_record` builds the ``metrics.json["paper_checks"]`` dict and
:func:`paper_checks_section` the report.md section from it.  The paper's published
figures are an argument (the report keeps them as ``PAPER_RESULTS``): this
module imports nothing from the report, which calls it.  docs/reference.md
gives the derivations.  Units: degrees and seconds.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from .metrics import QUANTITIES

SECTION_TITLE = "What the paper's numbers can be"
#: Pairs whose velocity values tie in the paper, and the pair that does not.
TIED_PAIRS = (("434-1", "434-2"), ("656-1", "656-2"))
UNTIED_PAIRS = (("545-1", "545-2"),)
#: Relative difference under which two signed-sum values are called a tie in
#: the prose (measured ties are ~1e-8 or closer, broken ones 1e-3 or more).
TIE_TOLERANCE = 1e-6

PaperResults = Mapping[str, Mapping[str, tuple[float, float]]]


def longest_segment(knots) -> float:
    """Length of the longest segment between consecutive knots (s)."""
    knots = np.asarray(knots, dtype=float)
    if knots.ndim != 1 or len(knots) < 2 or (np.diff(knots) <= 0).any():
        raise ValueError("knots must be a strictly increasing 1-D array of at least 2 times")
    return float(np.diff(knots).max())


def wirtinger_bound(knots) -> float:
    """``T_max/π`` (s): the largest ``RMSE(P)/RMSE(V)`` of a trajectory through its knots."""
    return longest_segment(knots) / math.pi


def rmse_ratio(position: float, velocity: float) -> float:
    """``position / velocity`` (s); infinite for a zero velocity error."""
    return position / velocity if velocity else math.inf


def paper_verdicts(paper_results: PaperResults, knots) -> dict[str, dict]:
    """The bound's verdict on each published table.

    Parameters
    ----------
    paper_results : mapping
        ``{table: {quantity: (rmse, ade)}}``, the paper's Tables VIII-X.
    knots : array_like
        The planned knots (s); the bound uses their longest segment.

    Returns
    -------
    dict
        ``{table: {"paper_ratio_s", "bound_s", "consistent"}}``.
    """
    bound = wirtinger_bound(knots)
    out = {}
    for name, row in paper_results.items():
        ratio = rmse_ratio(row["position"][0], row["velocity"][0])
        out[name] = {"paper_ratio_s": ratio, "bound_s": bound, "consistent": ratio <= bound}
    return out


def our_ratios(rmse: Mapping[str, Mapping[str, float]], knots) -> dict[str, dict]:
    """``{table: {"ratio_s", "bound_s"}}`` of our RMSEs (``rmse[table][quantity]``)."""
    bound = wirtinger_bound(knots)
    return {name: {"ratio_s": rmse_ratio(r["position"], r["velocity"]), "bound_s": bound}
            for name, r in rmse.items()}


def signed_sum(samples, reference) -> dict[str, dict[str, float]]:
    """The sum-before-square metrics of each column P, V, A, J.

    ``samples`` and ``reference`` are ``(N, 4)`` arrays on one grid; with
    ``e = samples - reference`` per column, returns
    ``{quantity: {"sum_rmse": sqrt((Σe)²/N), "sum_ade": |Σe|/N}}``.
    """
    samples, reference = np.asarray(samples, dtype=float), np.asarray(reference, dtype=float)
    if samples.shape != reference.shape or samples.ndim != 2 or samples.shape[1] < 4:
        raise ValueError(f"samples {samples.shape} and reference {reference.shape} must be "
                         "equal (N, 4) arrays")
    n = samples.shape[0]
    out = {}
    for r, name in enumerate(QUANTITIES):
        total = float(np.sum(samples[:, r] - reference[:, r]))
        out[name] = {"sum_rmse": math.sqrt(total * total / n), "sum_ade": abs(total) / n}
    return out


def knots_on_grid(knots, samples: int) -> bool:
    """Whether every knot is a point of ``linspace(knots[0], knots[-1], samples)``."""
    knots = np.asarray(knots, dtype=float)
    steps = (knots - knots[0]) / (knots[-1] - knots[0]) * (samples - 1)
    return bool(np.all(np.abs(steps - np.round(steps)) < 1e-9 * samples))


def relative_difference(a: float, b: float) -> float:
    """``|a - b| / max(|a|, |b|)``; 0 for two zeros."""
    scale = max(abs(a), abs(b))
    return abs(a - b) / scale if scale else 0.0


def paper_checks_record(knots, reference, samples: Mapping[str, np.ndarray],
                 rmse: Mapping[str, Mapping[str, float]],
                 paper_results: PaperResults) -> dict:
    """The JSON-ready ``metrics.json["paper_checks"]`` dict.

    Parameters
    ----------
    knots : array_like
        The planned knots (s).
    reference : array_like
        ``(N, 4)``: the reference's P, V, A, J on the report's grid.
    samples : mapping
        ``{table: (N, 4) array}``: each scored table's P, V, A, J on that grid.
    rmse : mapping
        ``{table: {"position": ..., "velocity": ...}}``: our RMSEs of each
        scored table (extra keys are ignored).
    paper_results : mapping
        ``{table: {quantity: (rmse, ade)}}``, the paper's Tables VIII-X.

    Returns
    -------
    dict
        ``{"wirtinger": {table: {"paper_ratio_s", "bound_s", "consistent"}}``
        for the paper's tables, ``"ours": {table: {"ratio_s", "bound_s"}}``
        for every scored table, ``"signed_sum": {table: {quantity:
        {"sum_rmse", "sum_ade", "paper_rmse", "paper_ade"}}}`` for the paper's
        tables that were scored}.
    """
    signed = {}
    for name in paper_results:
        if name in samples:
            values = signed_sum(samples[name], reference)
            signed[name] = {q: {**values[q], "paper_rmse": paper_results[name][q][0],
                                "paper_ade": paper_results[name][q][1]} for q in QUANTITIES}
    return {"wirtinger": paper_verdicts(paper_results, knots),
            "ours": our_ratios({n: rmse[n] for n in samples}, knots),
            "signed_sum": signed}


def _num(value: float) -> str:
    if value == 0 or not math.isfinite(value):
        return f"{value:g}"
    if abs(value) >= 1000:
        return f"{value:,.0f}"
    return f"{value:.6g}" if abs(value) < 1e-3 else f"{value:.4g}"


def _factor(value: float) -> str:
    return f"{value:,.0f}×" if value >= 100 else f"{value:.3g}×"


def _wirtinger_lines(checks: dict, t_max: float, paper_results: PaperResults,
                     samples: int) -> list[str]:
    verdicts, ours = checks["wirtinger"], checks["ours"]
    bound = t_max / math.pi
    lines = [
        "**A bound from Wirtinger's inequality.** Where a trajectory passes through the "
        "reference at its knots, the position error e vanishes at both ends of every segment, "
        "so on a segment of length T, ∫e² ≤ (T/π)²∫e′² (Wirtinger); summed over the cycle, "
        f"RMSE(P) ≤ (T_max/π)·RMSE(V). Here T_max = {t_max:.3f} s, so the bound is "
        f"{bound:.4f} s (the derivation, and the slack of the {samples}-sample grid: project "
        "documentation, *Gait references, metrics and the report*, docs/reference.md in the "
        "source repository).",
        "",
        "| paper table | RMSE P (°) | RMSE V (deg/s) | ratio P/V (s) | bound (s) | verdict |",
        "| --- | ---: | ---: | ---: | ---: | --- |",
    ]
    broken = []
    for name, v in verdicts.items():
        factor = v["paper_ratio_s"] / v["bound_s"]
        if not v["consistent"]:
            broken.append((name, factor))
        lines.append(f"| {name} | {_num(paper_results[name]['position'][0])} | "
                     f"{_num(paper_results[name]['velocity'][0])} | {_num(v['paper_ratio_s'])} | "
                     f"{v['bound_s']:.4f} | "
                     f"{'consistent' if v['consistent'] else 'breaks it ' + _factor(factor)} |")
    consistent = [n for n, v in verdicts.items() if v["consistent"]]
    lines.append("")
    if broken:
        low, high = min(f for _, f in broken), max(f for _, f in broken)
        lines.append(
            f"{len(broken)} of the {len(verdicts)} published tables break the bound, by "
            f"{_factor(low)} to {_factor(high)}"
            + (f"; consistent: {', '.join(consistent)}." if consistent else ".")
            + " For the tables that break it, the published P and V columns cannot both be "
            "RMSEs of a trajectory through the reference at its knots against one reference.")
    else:
        lines.append("Every published table is consistent with the bound.")
    if ours:
        ratios = [o["ratio_s"] for o in ours.values()]
        over = [n for n, o in ours.items() if o["ratio_s"] > o["bound_s"]]
        if len(ratios) == 1:
            ((name, only),) = ours.items()
            where = f"Our table's ratio on the grid ({name}) is {only['ratio_s']:.4f} s: "
            verdict = (f"above its bound ({only['bound_s']:.4f} s)." if over
                       else f"within its bound ({only['bound_s']:.4f} s).")
        else:
            where = (f"Our tables' ratios on the grid lie between {min(ratios):.4f} and "
                     f"{max(ratios):.4f} s: ")
            verdict = (f"above their bounds for {', '.join(over)}." if over
                       else "each respects its own bound (its longest segment's).")
        lines += ["", where + verdict]
    return lines


def _signed_lines(checks: dict, on_grid: bool, samples: int) -> list[str]:
    signed = checks["signed_sum"]
    if not signed:
        return []
    lines = [
        f"**Sum before square.** With e summed over the {samples} grid samples *before* "
        f"squaring, sqrt((Σe)²/N) and |Σe|/N keep the paper's RMSE/ADE ratio of exactly √{samples}."
        " Below, this metric on our trajectories (paper's RMSE in brackets):",
        "",
        "| table | position (°) | velocity (deg/s) | acceleration (deg/s²) | jerk (deg/s³) |",
        "| --- | ---: | ---: | ---: | ---: |",
    ]
    for name, row in signed.items():
        lines.append(f"| {name} | " + " | ".join(
            f"{_num(row[q]['sum_rmse'])} ({_num(row[q]['paper_rmse'])})" for q in QUANTITIES)
            + " |")
    grid_text = ("every knot is a grid point" if on_grid
                 else "not every knot is a grid point")
    lines += ["", f"On this grid {grid_text}. The -1 and -2 variants of 4-3-4 and of 6-5-6 "
              "differ only by a bump on each outer segment that is symmetric about the "
              "segment's midpoint, so its velocity is antisymmetric and sums to zero over the "
              "grid points of a segment whose ends are grid points; 5-4-5's variants differ by "
              "an asymmetric shape. Measured velocity values:", ""]
    tied = []
    for a, b in (*TIED_PAIRS, *UNTIED_PAIRS):
        if a in signed and b in signed:
            va, vb = signed[a]["velocity"]["sum_rmse"], signed[b]["velocity"]["sum_rmse"]
            rel = relative_difference(va, vb)
            tied.append(((a, b) in TIED_PAIRS) == (rel <= TIE_TOLERANCE))
            paper_a, paper_b = (signed[a]["velocity"]["paper_rmse"],
                                signed[b]["velocity"]["paper_rmse"])
            lines.append(f"- {a} {va:#.5g} and {b} {vb:#.5g} deg/s "
                         f"{'tie' if rel <= TIE_TOLERANCE else 'do not tie'} (relative "
                         f"difference {rel:.1e}); the paper: {_num(paper_a)} and {_num(paper_b)}.")
    lines += ["", *_unexplained(signed, bool(tied) and all(tied))]
    return lines


def _unexplained(signed: dict, as_paper: bool) -> list[str]:
    """What the metric does and does not reproduce; ``as_paper``: ties as in the paper."""
    text = ("On this grid a metric of this form reproduces the paper's pattern of ties. "
            if as_paper else "On this grid a metric of this form does not reproduce the "
            "paper's pattern of ties (it does on a grid whose knots are grid points). ")
    text += ("It does not reproduce the magnitudes; the paper's stride, knot states and "
             "sampling are not given.")
    present = [n for pair in TIED_PAIRS for n in pair if n in signed]
    factors = [signed[n]["velocity"]["paper_rmse"] / signed[n]["velocity"]["sum_rmse"]
               for n in present if signed[n]["velocity"]["sum_rmse"]]
    if factors:
        text += (f" Paper over ours, velocity of {', '.join(present)}: {min(factors):.3g}× "
                 f"to {max(factors):.3g}×.")
    if "434-1" in signed and "656-1" in signed and signed["656-1"]["velocity"]["sum_rmse"]:
        ours = signed["434-1"]["velocity"]["sum_rmse"] / signed["656-1"]["velocity"]["sum_rmse"]
        paper = (signed["434-1"]["velocity"]["paper_rmse"]
                 / signed["656-1"]["velocity"]["paper_rmse"])
        text += (f" 434-1's velocity value over 656-1's: {ours:.3g}× here, {paper:.3g}× "
                 "in the paper.")
    return [text]


def paper_checks_section(checks: dict, knots, samples: int,
                   paper_results: PaperResults) -> list[str]:
    """Markdown lines of the report section "What the paper's numbers can be".

    Parameters
    ----------
    checks : dict
        The output of :func:`paper_checks_record` (or its JSON round trip).
    knots : array_like
        The planned knots (s), as passed to :func:`paper_checks_record`.
    samples : int
        Points of the report's grid over ``[knots[0], knots[-1]]``.
    paper_results : mapping
        The paper's Tables VIII-X, as passed to :func:`paper_checks_record`.
    """
    t_max = longest_segment(knots)
    return [f"## {SECTION_TITLE}", "", *_wirtinger_lines(checks, t_max, paper_results, samples), "",
            *_signed_lines(checks, knots_on_grid(knots, samples), samples)]
