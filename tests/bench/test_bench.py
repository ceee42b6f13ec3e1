"""The bench command's peers and report (timings themselves live in benchmarks/)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from conftest import run_cli

import pspb_codegen
from pspb_codegen.bench import peers as bench

PAPER = [n for n in pspb_codegen.tables() if not pspb_codegen.table(n).coupled]


@pytest.mark.parametrize("name", PAPER)
def test_every_peer_computes_the_same_cycle(name, kernels):
    table = pspb_codegen.table(name)
    args = (*bench.cycle_inputs(table), bench.TIMES)
    expected = kernels[name].trajectory(*args)
    peers = [bench.numpy_solve_peer(table), bench.lambdify_peer(table),
             bench.pure_python_peer(table)]
    bpoly = bench.bpoly_peer(table)
    assert (bpoly is not None) == (name in ("434-1", "656-1"))
    for peer in [*peers, *([bpoly] if bpoly else [])]:
        assert bench.agree(peer(*args), expected)
    assert not bench.agree(expected * (1 + 1e-6), expected)  # the check can fail


def test_run_and_report_format(kernels):
    result = bench.run(quick=True, names=["656-1"])
    rows = result["presets"]["656-1"]["rows"]
    assert rows["pspb kernel (trajectory_into)"]["ratio_to_kernel"] == 1.0
    assert set(rows) == {"pspb kernel (trajectory_into)", "numpy.linalg.solve per segment",
                         "sympy.lambdify + NumPy", "pure Python", "scipy BPoly.from_derivatives"}
    for row in rows.values():
        assert row["min_s"] <= row["median_s"] <= row["max_s"]
    text = bench.format_table(result)
    assert "656-1  (paper's Table XIV, MATLAB: 14.6 ms" in text
    json.dumps(result)  # JSON-ready
    assert np.isfinite(result["presets"]["656-1"]["build_s"])


def test_bench_help():
    result = run_cli("bench", "--help")
    assert result.returncode == 0 and "--quick" in result.stdout and "--json" in result.stdout
