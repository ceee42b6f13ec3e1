"""The first and the warm ``report`` of the ten built-in tables, against issue 13's targets.

Run: ``python benchmarks/report_timing.py [--repeat N]``.  Each repeat runs
``python -m pspb_codegen report --out DIR`` twice in fresh processes with
``NUMBA_CACHE_DIR`` pointed at a new empty folder: the first run compiles
every kernel it needs ("first report after a build": the generated modules
are new to numba), the second loads them from that cache ("warm").  Wall
seconds of each whole process, interpreter start included.  Every first
report must write the same files as the first one of repeat 1, every warm
report the same as its warm one (byte for byte); whether first and warm
agree is printed (they may differ in the last bit: docs/performance.md,
"Compiled and cached kernels").  A script, not a pytest benchmark: every row
needs its own processes.
"""

from __future__ import annotations

import argparse
import filecmp
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

TARGETS = {"first": 20.0, "warm": 5.0}  # seconds (issue 13)


def report_seconds(out: Path, cache: Path) -> float:
    """Wall seconds of one ``report`` process writing into ``out``."""
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache)}
    start = time.perf_counter()
    subprocess.run([sys.executable, "-m", "pspb_codegen", "report", "--out", str(out)],
                   env=env, check=True, capture_output=True)
    return time.perf_counter() - start


def same_files(a: Path, b: Path) -> bool:
    names = sorted(p.name for p in a.iterdir())
    if names != sorted(p.name for p in b.iterdir()):
        return False
    _, mismatch, errors = filecmp.cmpfiles(a, b, names, shallow=False)
    return not mismatch and not errors


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3, help="pairs of runs (default 3)")
    args = parser.parse_args()
    runs: dict[str, list[float]] = {"first": [], "warm": []}
    with tempfile.TemporaryDirectory() as kept:
        kept = Path(kept)
        for k in range(args.repeat):
            with tempfile.TemporaryDirectory() as folder:
                folder = Path(folder)
                cache = folder / "numba"
                cache.mkdir()
                for name in runs:
                    out = kept / f"{name}-1" if k == 0 else folder / name
                    runs[name].append(report_seconds(out, cache))
                    if k > 0 and not same_files(out, kept / f"{name}-1"):
                        print(f"repeat {k + 1}: its {name} report differs from repeat 1's",
                              file=sys.stderr)
                        return 1
            print(f"run {k + 1}: first {runs['first'][-1]:.1f} s, warm {runs['warm'][-1]:.1f} s",
                  flush=True)
        agree = same_files(kept / "first-1", kept / "warm-1")
    print(f"first and warm reports byte-identical: {'yes' if agree else 'no'}")
    for name, seconds in runs.items():
        median = statistics.median(seconds)
        verdict = "met" if median <= TARGETS[name] else "MISSED"
        print(f"{name:5s} report: median {median:5.1f} s (min {min(seconds):.1f}, max "
              f"{max(seconds):.1f}); target <= {TARGETS[name]:.0f} s: {verdict}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
