"""Where a first call's compile time goes: numba's compile events and LLVM's share.

Run: ``python benchmarks/compile_breakdown.py [TABLE] [ENTRY] [--kernels DIR]``
(default 656-1 trajectory; ENTRY one of those of ``first_use.py``, the fit
kernels ``fit_batch_error`` and ``fit_response`` included; ``--kernels``: a
folder built with ``build --out DIR``, to compare a template change with the
package's kernels).  A new process with
``NUMBA_CACHE_DIR`` pointed at an empty folder loads the table's module and
makes that entry point's first call, as ``first_use.py`` does, and reports:

- numba's target set-up (``target_context.refresh()``, which a load from the
  cache pays as well), timed apart before the call;
- each compiled function's self time: its ``numba:compile`` event minus the
  compiles of the callees it triggered (each is compiled once, into its own
  library, and linked into its callers' libraries);
- LLVM: the optimisation and machine code of every library
  (``CPUCodeLibrary.finalize``), included in the self times above, and the
  largest libraries' share: numba links every callee's library into its
  caller's and optimises the whole again, so a deep call tree pays LLVM at
  each level.

Wall seconds.  A script, not a pytest benchmark: it needs a fresh process.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile

from first_use import ENTRIES, FIRST_CALLS

CHILD = r"""
import sys, time
import numpy as np, numba, pspb_codegen
from numba.core import codegen, event
from numba.core.registry import cpu_target

start = time.perf_counter()
k = pspb_codegen.load(sys.argv[1], *sys.argv[3:4])
loaded = time.perf_counter()
cpu_target.target_context.refresh()
ready = time.perf_counter()
""" + FIRST_CALLS + r"""

class SelfTimes(event.Listener):
    def __init__(self):
        self.open = []  # [name, start, seconds in nested compiles]
        self.rows = []

    def on_start(self, ev):
        self.open.append([ev.data["dispatcher"].py_func.__qualname__, time.perf_counter(), 0.0])

    def on_end(self, ev):
        name, began, nested = self.open.pop()
        seconds = time.perf_counter() - began
        self.rows.append((seconds - nested, name))
        if self.open:
            self.open[-1][2] += seconds


llvm = [0.0, 0]
llvm_of = {}  # library name -> seconds
finalize = codegen.CPUCodeLibrary.finalize


def timed_finalize(library):
    began = time.perf_counter()
    try:
        return finalize(library)
    finally:
        seconds = time.perf_counter() - began
        llvm[0] += seconds
        llvm[1] += 1
        llvm_of[library.name] = llvm_of.get(library.name, 0.0) + seconds


codegen.CPUCodeLibrary.finalize = timed_finalize
listener = SelfTimes()
with event.install_listener("numba:compile", listener):
    began = time.perf_counter()
    calls[sys.argv[2]]()
    done = time.perf_counter()
print(f"load {loaded - start:.2f} s, numba's target set-up {ready - loaded:.2f} s, "
      f"first call {done - began:.2f} s")
print(f"LLVM (optimisation and machine code of {llvm[1]} libraries): {llvm[0]:.2f} s")
print("compile self time of each function:")
for seconds, name in sorted(listener.rows, reverse=True):
    print(f"  {seconds:6.3f} s  {name}")
print("LLVM of the largest libraries (each with the callees linked into it):")
for name, seconds in sorted(llvm_of.items(), key=lambda item: -item[1])[:8]:
    print(f"  {seconds:6.3f} s  {name[:100]}")
"""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("table", nargs="?", default="656-1")
    parser.add_argument("entry", nargs="?", default="trajectory", choices=ENTRIES)
    parser.add_argument("--kernels", metavar="DIR",
                        help="the kernel folder (default: the package's)")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache}
        folder = [args.kernels] if args.kernels else []
        subprocess.run([sys.executable, "-c", CHILD, args.table, args.entry, *folder], env=env,
                       check=True)


if __name__ == "__main__":
    main()
