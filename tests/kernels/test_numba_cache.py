"""A process that compiles the kernels and one that loads them from numba's cache agree bit for bit.

numba's on-disk cache holds the compiled code, but with FMA contraction in
the coefficient solve it compiled that function differently from the code
it later loaded (coefficients of 545-1 differed by 5.8e-11 absolute
between the two processes, each process reproducible on its own).  Here one
fresh process computes every entry point with an empty ``NUMBA_CACHE_DIR``
(it compiles), a second one with the filled cache (it loads), and their
bytes are compared.
"""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap

import numpy as np

CHILD = textwrap.dedent("""
    import sys
    import numpy as np
    import pspb_codegen
    rng = np.random.default_rng(0)
    knots = np.array([0.0, 0.12, 0.48, 0.6, 0.68, 0.92, 1.0])
    t = rng.uniform(0.0, 1.0, 301)
    results = {}
    for name in sys.argv[2:]:
        k = pspb_codegen.load(name)
        states = rng.normal(size=(len(knots), k.STATE_COLUMNS))
        interior = rng.normal(size=2 * k.N_INTERIOR)
        c = k.coefficients(knots, states, interior)
        results[name + " coefficients"] = c
        results[name + " evaluate"] = k.evaluate(c, knots, t)
        results[name + " trajectory"] = k.trajectory(knots, states, interior, t)
        results[name + " peaks"] = k.peaks(c, knots)
        results[name + " batch"] = k.evaluate_batch(knots[None], states[None],
                                                   interior[None], t)
    np.savez(sys.argv[1], **results)
""")


def test_compiled_and_cache_loaded_kernels_give_the_same_bits(tmp_path):
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "numba")}
    tables = ["545-1", "656-c"]
    for run in ("compiled", "loaded"):
        subprocess.run([sys.executable, "-c", CHILD, str(tmp_path / f"{run}.npz"), *tables],
                       env=env, check=True, timeout=600)
    compiled, loaded = np.load(tmp_path / "compiled.npz"), np.load(tmp_path / "loaded.npz")
    assert sorted(compiled.files) == sorted(loaded.files) and len(compiled.files) == 10
    for name in compiled.files:
        assert compiled[name].tobytes() == loaded[name].tobytes(), name
