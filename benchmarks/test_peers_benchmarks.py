"""One gait cycle of each of the paper's presets: the kernel against its peers.

Run: ``python -m pytest benchmarks --benchmark-enable -k peers``.  The peers
(``pspb_codegen.bench.peers``) are the routes one would otherwise take; each is
checked against the kernel on the same inputs before it is timed.  Also the
build of each table and a fresh process's start, cold (JIT) and warm (cache).
"""

from __future__ import annotations

import pytest

import pspb_codegen
from pspb_codegen.bench import peers as bench

PAPER = [name for name in pspb_codegen.tables() if not pspb_codegen.table(name).coupled]
PEERS = {
    "kernel": bench.kernel_peer,
    "numpy_solve": bench.numpy_solve_peer,
    "lambdify": bench.lambdify_peer,
    "pure_python": bench.pure_python_peer,
    "bpoly": bench.bpoly_peer,
}


@pytest.mark.parametrize("peer", list(PEERS))
@pytest.mark.parametrize("name", PAPER)
def test_peers_one_gait_cycle(benchmark, name, peer):
    table = pspb_codegen.table(name)
    cycle = PEERS[peer](table)
    if cycle is None:
        pytest.skip(f"{peer} cannot express {name}")
    benchmark.group = f"one gait cycle of {name} (coefficients + 101 samples of P, V, A, J)"
    args = (*bench.cycle_inputs(table), bench.TIMES)
    expected = bench.kernel_peer(table)(*args).copy()
    assert bench.agree(cycle(*args), expected)
    if peer == "kernel":  # microsecond calls: 100 per round
        result = benchmark.pedantic(cycle, args=args, iterations=100, rounds=500,
                                    warmup_rounds=10)
    else:
        result = benchmark(cycle, *args)
    assert bench.agree(result, expected)


@pytest.mark.benchmark(group="build of one table (SymPy + render, no JIT)")
@pytest.mark.parametrize("name", pspb_codegen.tables())
def test_peers_build_one_table(benchmark, name):
    from pspb_codegen.compiler.driver import compile_table

    table = pspb_codegen.table(name)
    files = benchmark.pedantic(compile_table, args=(table,), rounds=3, iterations=1)
    assert "def coefficients(" in files["python"][f"{table.module_name}.py"]


@pytest.mark.benchmark(group="process start + first 656-1 call (wall time)")
def test_peers_process_start(benchmark):
    timings = benchmark.pedantic(bench.process_start, rounds=3, iterations=1)
    benchmark.extra_info.update(timings)
    # The warm start is served from numba's cache, so it must beat the cold one.
    assert 0 < timings["warm_s"] < timings["cold_s"]
