"""Mid-sized batches on numba's warm pool: ``evaluate_batch`` of n × 101 samples of 656-1.

Four routes, timed in alternating rounds in one process (the order rotating,
the median of a block of calls per route and round):

- ``pool``: the Python entry, numba's pool ready (``_BatchPool``; the way a
  batch runs from its second call in a process on);
- ``threads``: the same entry with the pool switched off: the code before
  it (the calling thread alone under 2^18 samples of work, else threads
  started for the call);
- ``prange``: numba's warm pool over the same chunks, as the batch ran
  before it left numba's pool: NumPy allocates, then an njit ``prange`` over
  the chunks calls the module's loop over chunks by name, no checks;
- ``njit``: ``njit_kernels.evaluate_batch`` (its checks, then numba's
  ``prange``), for njit callers.

The goal (issue 29): ``pool`` ÷ ``prange`` ≤ 1.2 at 1000 × 101, and the first
call no slower than before.  ``--first-calls N`` then times N fresh processes
per side with an empty numba cache: load the module, the first
``evaluate_batch`` of 1000 × 101, the whole process until it exits (the
pooled loop compiles in a thread of its own, which the exit waits for);
``--before DIR`` names a checkout of the code before (e.g. ``git worktree add
/tmp/before c5a17b0``, its generated/ linked into its package) for the other
side, in alternation.

Run: ``NUMBA_NUM_THREADS=2 python benchmarks/batch_pool.py --rounds 15``
(add ``--first-calls 3 --before /tmp/before``).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

import numba
import numpy as np
from test_batch_benchmarks import make_batch

import pspb_codegen

SIZES = (300, 1000, 3000)
FIRST_CALL = """
import json, sys, time
started = time.perf_counter()
import numpy as np, pspb_codegen
k = pspb_codegen.load("656-1")
loaded = time.perf_counter()
n = 1000
rng = np.random.default_rng(7)
knots_b = np.linspace(0.0, 1.0, 7) + np.c_[np.zeros(n), rng.uniform(-0.02, 0.02, (n, 5)),
                                           np.zeros(n)]
k.evaluate_batch(knots_b, rng.normal(size=(n, 7, 4)), np.zeros((n, 0)),
                 np.linspace(0.0, 1.0, 101))
print(json.dumps([loaded - started, time.perf_counter() - loaded]))
"""


def routes(kernel) -> dict:
    """The four routes, each a function of the batch."""
    pool = kernel._BATCH_POOL

    buffers, parallel_loop = kernel._batch_buffers, kernel._unchecked_evaluate_batch_into

    @numba.njit
    def old_loop(knots_b, states_b, interior_b, t, out):
        dirt, scratch = buffers(knots_b)
        parallel_loop(knots_b, states_b, interior_b, t, out, dirt, scratch)
        return dirt.sum()

    def prange(knots_b, states_b, interior_b, t):
        out = np.empty((knots_b.shape[0], t.shape[0], 4))
        if old_loop(knots_b, states_b, interior_b, t, out) != 0.0:
            raise ValueError("not clean")
        return out

    def threads(*batch):
        pool.enabled = False
        try:
            return kernel.evaluate_batch(*batch)
        finally:
            pool.enabled = True

    return {"pool": kernel.evaluate_batch, "threads": threads, "prange": prange,
            "njit": kernel.njit_kernels.evaluate_batch}


def timed_rounds(kernel, n: int, rounds: int, calls: int) -> dict:
    """Per route, the median seconds of each round's block of ``calls`` calls."""
    batch = make_batch(n)
    found = routes(kernel)
    expected = found["njit"](*batch)
    for name, route in found.items():  # warm, and the same numbers on every route
        np.testing.assert_array_equal(route(*batch), expected, err_msg=name)
    kernel._BATCH_POOL.finish_compiling()
    assert kernel._BATCH_POOL.ready, "the pool is not ready"
    medians = {name: [] for name in found}
    names = list(found)
    for index in range(rounds):
        order = names[index % len(names):] + names[:index % len(names)]
        for name in order:
            route = found[name]
            times = []
            for _ in range(calls):
                started = time.perf_counter()
                route(*batch)
                times.append(time.perf_counter() - started)
            medians[name].append(float(np.median(times)))
    return medians


def first_calls(code_dirs: list[str], repeat: int) -> dict:
    """Per code folder, ``repeat`` fresh processes on an empty numba cache, alternating."""
    results = {folder: [] for folder in code_dirs}
    for index in range(repeat):
        for folder in code_dirs[::-1] if index % 2 else code_dirs:  # ABBA: no side always first
            with tempfile.TemporaryDirectory() as cache:
                env = {**os.environ, "NUMBA_CACHE_DIR": cache, "PYTHONPATH": folder}
                started = time.perf_counter()
                done = subprocess.run([sys.executable, "-c", FIRST_CALL], env=env, cwd=cache,
                                      capture_output=True, text=True, check=True)
                whole = time.perf_counter() - started
            load, first = json.loads(done.stdout.splitlines()[-1])
            results[folder].append((load, first, whole))
    return results


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=15, help="alternating rounds (15)")
    parser.add_argument("--calls", type=int, default=30, help="calls per route and round (30)")
    parser.add_argument("--sizes", type=int, nargs="+", default=SIZES,
                        help="trajectories per batch (300 1000 3000)")
    parser.add_argument("--first-calls", type=int, default=0, metavar="N",
                        help="N fresh processes per side, empty numba cache (0: none)")
    parser.add_argument("--before", metavar="DIR", help="a checkout of the code before")
    args = parser.parse_args()
    if min(args.rounds, args.calls, *args.sizes) < 1 or args.first_calls < 0:
        parser.error("--rounds, --calls and --sizes must be positive, --first-calls >= 0")
    if args.before and not os.path.isdir(os.path.join(args.before, "pspb_codegen")):
        parser.error(f"--before {args.before}: not a checkout of pspb_codegen")
    if args.before and not args.first_calls:
        parser.error("--before compares first calls: give --first-calls N too")
    kernel = pspb_codegen.load("656-1")
    print(f"numba threads {numba.config.NUMBA_NUM_THREADS}, load {os.getloadavg()[0]:.2f}")
    for n in args.sizes:
        medians = timed_rounds(kernel, n, args.rounds, args.calls)
        ratios = np.array(medians["pool"]) / np.array(medians["prange"])
        cells = "  ".join(f"{name} {np.median(v) * 1e3:.4f}" for name, v in medians.items())
        print(f"{n:5d} x 101 (ms, median of rounds): {cells}  pool/prange "
              f"{np.median(ratios):.3f} [{np.percentile(ratios, 10):.2f}, "
              f"{np.percentile(ratios, 90):.2f}]", flush=True)
    if args.first_calls:
        here = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
        folders = [here] + ([os.path.abspath(args.before)] if args.before else [])
        for folder, runs in first_calls(folders, args.first_calls).items():
            cells = ", ".join(f"{load:.2f} + {first:.2f} ({whole:.2f})"
                              for load, first, whole in runs)
            print(f"first 1000 x 101 call, empty cache, {folder}: load + first call "
                  f"(whole process) s: {cells}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
