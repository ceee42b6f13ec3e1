"""Issue 29's fit rows: the first use of ``fit`` and of ``report --fit`` against their peers.

Run: ``python benchmarks/fit_timing.py [--table NAME] [--repeat N] [--skip-report]
[--warm-pairs N]``.
Each repeat runs, each in a fresh process, with ``NUMBA_CACHE_DIR`` pointed at
a new empty folder per pair (wall seconds of the whole process, interpreter
start included):

- ``fit --table NAME`` twice on one cache: the first compiles the fit kernels
  (and everything else the fit needs), the second loads them ("warm");
- ``report`` and ``report --fit``, each on its own empty cache ("first after a
  build": every kernel is new to numba), then each again on its cache ("warm").

The report pair is run in alternating order (``report`` first in odd
repeats, ``report --fit`` first in even ones), so that a slow or fast phase of
a shared machine falls on both.  Each ratio is taken within one repeat, then
the median over the repeats is printed beside issue 29's goal.  A script, not
a pytest benchmark: every row needs its own processes.

``--warm-pairs N`` adds N more pairs of the warm row on one filled cache,
``report`` and ``report --fit`` alternating which goes first: the warm
processes take 3–6 s each and this machine's phases move them by half of that,
so the warm ratio needs more pairs than the first-use ones.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

#: Issue 29's goals: (numerator, denominator) -> the largest ratio that meets it.
GOALS = {
    ("fit first", "fit warm"): 3.0,
    ("report --fit first", "report first"): 2.0,
    ("report --fit warm", "report warm"): 1.2,
}


def seconds_of(arguments: list[str], cache: Path) -> float:
    """Wall seconds of one ``python -m pspb_codegen ARGUMENTS`` process on ``cache``."""
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache)}
    start = time.perf_counter()
    done = subprocess.run([sys.executable, "-m", "pspb_codegen", *arguments], env=env,
                          capture_output=True, text=True)
    seconds = time.perf_counter() - start
    if done.returncode:
        raise SystemExit(f"{' '.join(arguments)} failed ({done.returncode}):\n{done.stderr}")
    return seconds


def one_repeat(k: int, table: str, report: bool, folder: Path) -> dict[str, float]:
    """The timings of repeat ``k`` (from 0), in fresh caches under ``folder``."""
    runs: dict[str, float] = {}
    fit_cache = folder / "numba-fit"
    for name in ("fit first", "fit warm"):
        runs[name] = seconds_of(["fit", "--table", table, "--out", str(folder / "fit")],
                                fit_cache)
    if not report:
        return runs
    variants = [("report", []), ("report --fit", ["--fit"])]
    if k % 2:
        variants.reverse()
    for stage in ("first", "warm"):
        for name, extra in variants:
            cache = folder / f"numba-{name.replace(' ', '')}"
            runs[f"{name} {stage}"] = seconds_of(
                ["report", *extra, "--out", str(folder / name.replace(" ", ""))], cache)
    return runs


def warm_pairs(pairs: int, folder: Path) -> list[float]:
    """``report --fit`` ÷ ``report`` of ``pairs`` warm pairs on one cache (filled first)."""
    cache = folder / "numba"
    seconds_of(["report", "--fit", "--out", str(folder / "fill")], cache)
    found = []
    for k in range(pairs):
        order = [("report", []), ("report --fit", ["--fit"])]
        if k % 2:
            order.reverse()
        runs = {name: seconds_of(["report", *extra, "--out", str(folder / "r")], cache)
                for name, extra in order}
        found.append(runs["report --fit"] / runs["report"])
        print(f"warm pair {k + 1}: report {runs['report']:.2f} s, report --fit "
              f"{runs['report --fit']:.2f} s: {found[-1]:.3f}", flush=True)
    return found


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--table", default="656-1", help="the table fitted (default 656-1)")
    parser.add_argument("--repeat", type=int, default=3, help="repeats (default 3)")
    parser.add_argument("--skip-report", action="store_true",
                        help="only the fit row (a repeat then takes seconds, not minutes)")
    parser.add_argument("--warm-pairs", type=int, default=0, metavar="N",
                        help="N more warm report / report --fit pairs on one cache (default 0)")
    args = parser.parse_args()
    if args.repeat < 1 or args.warm_pairs < 0:  # refused before any process runs
        parser.error(f"--repeat must be at least 1 and --warm-pairs at least 0, got "
                     f"{args.repeat} and {args.warm_pairs}")
    ratios: dict[tuple[str, str], list[float]] = {pair: [] for pair in GOALS}
    for k in range(args.repeat):
        with tempfile.TemporaryDirectory() as folder:
            runs = one_repeat(k, args.table, not args.skip_report, Path(folder))
        print(f"repeat {k + 1}: " + ", ".join(f"{name} {s:.1f} s" for name, s in runs.items()),
              flush=True)
        for top, bottom in ratios:
            if top in runs:
                ratios[top, bottom].append(runs[top] / runs[bottom])
    warm = ratios["report --fit warm", "report warm"]
    if args.warm_pairs:
        with tempfile.TemporaryDirectory() as folder:
            warm += warm_pairs(args.warm_pairs, Path(folder))
    print(f"\n{'ratio':42s} {'median':>7s} {'range':>13s} {'goal':>6s}")
    for (top, bottom), values in ratios.items():
        if not values:
            continue
        goal = GOALS[top, bottom]
        verdict = "met" if statistics.median(values) <= goal else "MISSED"
        print(f"{top + ' ÷ ' + bottom:42s} {statistics.median(values):6.2f}× "
              f"{min(values):5.2f}–{max(values):.2f}× ≤ {goal:.1f}×  {verdict}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
