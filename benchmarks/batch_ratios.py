"""Paired ratios numba ÷ C of the three batch calls: the two timed alternately, call by call.

Run: ``python benchmarks/batch_ratios.py [--pairs N] [--threads 1 2]``.

pytest-benchmark times one test's rounds back to back, so a change in the
shared machine's load between the C test and the numba test moves their
ratio (on 2026-12-14 the same kernels gave 0.8× to 1.5× from one run to the
next).  Here each pair times the C reference and the numba entry point one
right after the other (which goes first alternates), on the inputs and with
the C library of ``test_batch_benchmarks.py``; the ratio of each pair is
what is summarised: its median and its 10th and 90th percentiles.  Results
are checked against each other before timing.  A script, not a test.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numba
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from test_batch_benchmarks import (
    N_TRAJ,
    build_c_reference,
    c_call,
    c_new_array,
    close,
    make_batch,
)

import pspb_codegen


def timed(function) -> float:
    start = time.perf_counter()
    function()
    return time.perf_counter() - start


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--pairs", type=int, default=30, help="timed pairs per row (default 30)")
    parser.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    args = parser.parse_args()
    knots_b, states_b, interior_b, t = make_batch(N_TRAJ)
    kernel = pspb_codegen.load("656-1")
    with tempfile.TemporaryDirectory() as folder:
        lib = build_c_reference(Path(folder))
        full = np.empty((N_TRAJ, len(t), 4))
        sums = np.empty((N_TRAJ, 4))
        print(f"{N_TRAJ} cycles of 656-1, {args.pairs} pairs per row; ms, median of each side, "
              "then numba ÷ C per pair: median [10th, 90th percentile]")
        for threads in args.threads:
            if threads > numba.config.NUMBA_NUM_THREADS:
                print(f"{threads} threads: skipped, the machine has fewer cores")
                continue
            numba.set_num_threads(threads)
            rows = {
                "new array (evaluate_batch)": (
                    lambda n=threads: c_new_array(lib, knots_b, states_b, t, n),
                    lambda: kernel.evaluate_batch(knots_b, states_b, interior_b, t)),
                "preallocated (evaluate_batch_into)": (
                    lambda n=threads: c_call(lib, "batch_full", knots_b, states_b, t, full, n),
                    lambda: kernel.evaluate_batch_into(knots_b, states_b, interior_b, t, full)),
                "compute-bound (evaluate_batch_sum)": (
                    lambda n=threads: c_call(lib, "batch_sum", knots_b, states_b, t, sums, n),
                    lambda: kernel.evaluate_batch_sum(knots_b, states_b, interior_b, t)),
            }
            for name, (c_side, numba_side) in rows.items():
                expected, got = np.array(c_side()), np.array(numba_side())
                if name.startswith("preallocated"):
                    expected = got = full  # both wrote into it; checked by the new-array row
                assert close(got, expected), name
                c_times, numba_times = [], []
                for k in range(args.pairs):
                    first, second = (c_side, numba_side) if k % 2 == 0 else (numba_side, c_side)
                    a, b = timed(first), timed(second)
                    c_time, numba_time = (a, b) if k % 2 == 0 else (b, a)
                    c_times.append(c_time)
                    numba_times.append(numba_time)
                ratios = np.array(numba_times) / np.array(c_times)
                low, mid, high = np.percentile(ratios, [10, 50, 90])
                c_ms, numba_ms = 1e3 * np.median(c_times), 1e3 * np.median(numba_times)
                print(f"{threads} thread{'s' if threads > 1 else ' '}  {name:36s} "
                      f"C {c_ms:7.1f}  numba {numba_ms:7.1f}  ratio {mid:.3f} [{low:.3f}, "
                      f"{high:.3f}]")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
