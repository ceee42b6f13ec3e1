"""First use of a kernel module: a fresh process, an empty numba cache, one first call.

Run: ``python benchmarks/first_use.py [TABLE] [--repeat N] [--kernels DIR]``
(the entry points of the kernel API, then the fit's ``pspb_codegen.kernels.fit_batch_error``
and ``fit_response`` on the module; ``--kernels``: a folder built with ``build --out DIR``).
For each entry point, a new process with ``NUMBA_CACHE_DIR`` pointed at an empty folder
imports pspb_codegen, NumPy and numba (timed: "imports"), loads the table's
module and makes the first call (timed: "first call", i.e. numba's compile
of that entry point and its helpers); then a second process does the same on
the now-filled cache ("warm").  Wall and CPU seconds.  A script, not a
pytest benchmark: every row needs its own process.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile

# The first call of each entry point, on a loaded module ``k`` (also used by
# compile_breakdown.py): inputs, then ``calls[name]()``.
FIRST_CALLS = r"""
knots = np.linspace(0.0, 1.0, 2 * k.N_SEGMENTS + 1)
states = np.ones((len(knots), k.STATE_COLUMNS))
interior = np.zeros(2 * k.N_INTERIOR)
t = np.linspace(0.0, 1.0, 101)
coeffs = np.zeros((len(knots) - 1, k.MAX_DEGREE + 1))
free_states = np.array([[1, 1]] if k.STATE_COLUMNS > 1 else [], dtype=np.int64).reshape(-1, 2)
free_interior = np.zeros(0, dtype=np.int64)
target = np.zeros((len(t), 4))
weights = np.array([1.0, 0.0, 0.0, 0.0])
solution = np.empty((1, len(free_states)))
calls = {
    "trajectory": lambda: k.trajectory(knots, states, interior, t),
    "coefficients": lambda: k.coefficients(knots, states, interior),
    "evaluate": lambda: k.evaluate(coeffs, knots, t),
    "peaks": lambda: k.peaks(coeffs, knots),
    "evaluate_batch": lambda: k.evaluate_batch(knots[None], states[None], interior[None], t),
    "fit_batch_error": lambda: pspb_codegen.kernels.fit_batch_error(
        k, knots[None], states[None], interior[None], free_states, free_interior, t, target,
        weights, solution),
    "fit_response": lambda: pspb_codegen.kernels.fit_response(
        k, knots, states, interior, free_states, free_interior, t),
}
"""

CHILD = r"""
import json, sys, time
wall, cpu = time.perf_counter(), time.process_time()
import numpy as np, numba, pspb_codegen
imports = (time.perf_counter() - wall, time.process_time() - cpu)
wall, cpu = time.perf_counter(), time.process_time()
k = pspb_codegen.load(sys.argv[1], *sys.argv[3:4])
""" + FIRST_CALLS + r"""
calls[sys.argv[2]]()
first = (time.perf_counter() - wall, time.process_time() - cpu)
print(json.dumps({"imports": imports, "first_call": first}))
"""

ENTRIES = ("trajectory", "coefficients", "evaluate", "peaks", "evaluate_batch",
           "fit_batch_error", "fit_response")


def run(table: str, entry: str, cache: str, kernels: str | None = None) -> dict:
    env = {**os.environ, "NUMBA_CACHE_DIR": cache}
    folder = [kernels] if kernels else []
    out = subprocess.run([sys.executable, "-c", CHILD, table, entry, *folder], env=env,
                         check=True, capture_output=True, text=True).stdout
    return json.loads(out)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("table", nargs="?", default="656-1")
    parser.add_argument("--repeat", type=int, default=2)
    parser.add_argument("--kernels", metavar="DIR",
                        help="the kernel folder (default: the package's)")
    args = parser.parse_args()
    print(f"{'entry point':16s} {'imports s':>10s} {'cold first call s':>22s} "
          f"{'warm first call s':>22s}   (wall / CPU, best of {args.repeat})")
    for entry in ENTRIES:
        rows = []
        for _ in range(args.repeat):
            with tempfile.TemporaryDirectory() as cache:
                rows.append((run(args.table, entry, cache, args.kernels),
                             run(args.table, entry, cache, args.kernels)))
        cold = min(rows, key=lambda r: r[0]["first_call"][0])[0]
        warm = min(rows, key=lambda r: r[1]["first_call"][0])[1]
        print(f"{entry:16s} {cold['imports'][0]:5.2f}/{cold['imports'][1]:4.2f} "
              f"{cold['first_call'][0]:15.2f}/{cold['first_call'][1]:4.2f} "
              f"{warm['first_call'][0]:17.2f}/{warm['first_call'][1]:4.2f}")


if __name__ == "__main__":
    main()
