"""Batch benchmarks: 100 000 trajectories of 656-1 on 1 and 2 threads, against a C
reference (the generated C99 kernel, gcc -O3 -march=native -fopenmp, same threads).

Three groups, each timed side by side in one run: ``evaluate_batch`` (a new
output array per call: NumPy's ``np.empty`` then the kernel, for numba and C
alike), ``evaluate_batch_into`` (a preallocated output), and the
compute-bound ``evaluate_batch_sum``.  Run:
``python -m pytest benchmarks/test_batch_benchmarks.py --benchmark-enable``.
Every row is checked against the C reference before timing.
"""

from __future__ import annotations

import ctypes
import shutil
import subprocess
from pathlib import Path

import numba
import numpy as np
import pytest

import pspb_codegen
from pspb_codegen.gait.strides import paper_knots

HERE = Path(__file__).resolve().parent
N_TRAJ = 100_000
GROUP_NEW = "batch of 100 000 gait cycles of 656-1 into a new array (evaluate_batch)"
GROUP_INTO = "batch of 100 000 gait cycles of 656-1 into a preallocated array (evaluate_batch_into)"
GROUP_SUM = "batch of 100 000 gait cycles of 656-1, compute-bound (evaluate_batch_sum)"
DOUBLE_P = ctypes.POINTER(ctypes.c_double)


@pytest.fixture(scope="module")
def batch(request):
    """Inputs: jittered paper knots and random states, as a batch optimiser would."""
    timing = request.config.getoption("benchmark_enable") or not request.config.getoption(
        "benchmark_disable")
    return make_batch(N_TRAJ if timing else 1000)  # the untimed smoke run keeps CI fast


def make_batch(n: int):
    """``n`` jittered paper cycles of 656-1: knots_b, states_b, interior_b, t."""
    rng = np.random.default_rng(7)
    base = paper_knots()
    knots_b = base + np.c_[np.zeros(n), rng.uniform(-0.02, 0.02, (n, 5)), np.zeros(n)]
    states_b = rng.normal(size=(n, 7, 4)) * [10.0, 50.0, 500.0, 5000.0]
    interior_b = np.zeros((n, 0))
    t = np.linspace(0.0, 1.0, 101)
    return knots_b, states_b, interior_b, t


@pytest.fixture(scope="module")
def kernel():
    return pspb_codegen.load("656-1")


@pytest.fixture(scope="module")
def c_reference(tmp_path_factory):
    if shutil.which("gcc") is None:
        pytest.skip("needs gcc")
    return build_c_reference(tmp_path_factory.mktemp("c_reference"))


def build_c_reference(folder: Path) -> ctypes.CDLL:
    """The C reference library (generated 656-1 kernel + c_reference/batch.c), built in
    ``folder`` with gcc -O3 -march=native -fopenmp, its two entry points typed."""
    generated = Path(pspb_codegen.kernels.loading.default_directory()) / "c"
    library = folder / "libbatch.so"
    subprocess.run(["gcc", "-O3", "-march=native", "-fopenmp", "-shared", "-fPIC",
                    f"-I{generated}",
                    str(HERE / "c_reference" / "batch.c"), str(generated / "pspb_656_1.c"),
                    "-o", str(library)], check=True, capture_output=True)
    lib = ctypes.CDLL(str(library))
    for name in ("batch_full", "batch_sum"):
        getattr(lib, name).argtypes = [DOUBLE_P, DOUBLE_P, ctypes.c_size_t, ctypes.c_size_t,
                                       ctypes.c_size_t, DOUBLE_P, ctypes.c_size_t, DOUBLE_P,
                                       ctypes.c_int]
    return lib


def c_call(lib, name, knots_b, states_b, t, out, threads=1):
    p = lambda a: a.ctypes.data_as(DOUBLE_P)  # noqa: E731
    status = getattr(lib, name)(p(knots_b), p(states_b), knots_b.shape[0], knots_b.shape[1],
                                states_b.shape[2], p(t), len(t), p(out), threads)
    assert status == 0
    return out


def c_new_array(lib, knots_b, states_b, t, threads):
    """The C reference of ``evaluate_batch``: a new NumPy array, filled by C."""
    out = np.empty((knots_b.shape[0], len(t), 4))
    return c_call(lib, "batch_full", knots_b, states_b, t, out, threads)


def skip_unless(threads):
    if threads > numba.config.NUMBA_NUM_THREADS:
        pytest.skip("machine has fewer cores")


def numba_threads(function, threads):
    """``function`` run with numba on ``threads`` threads."""
    def run(*args):
        numba.set_num_threads(threads)
        try:
            return function(*args)
        finally:
            numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
    return run


def close(got, expected):
    """Equal to 1e-12 of each column's size: FMA contraction differs between the two."""
    scale = np.abs(expected).reshape(-1, 4).max(axis=0)
    return bool((np.abs(got - expected).reshape(-1, 4) <= 1e-12 * scale).all())


@pytest.fixture(scope="module")
def expected_full(batch, c_reference):
    knots_b, states_b, _, t = batch
    return c_call(c_reference, "batch_full", knots_b, states_b, t,
                  np.empty((knots_b.shape[0], len(t), 4)))


@pytest.fixture(scope="module")
def expected_sum(batch, c_reference):
    knots_b, states_b, _, t = batch
    return c_call(c_reference, "batch_sum", knots_b, states_b, t,
                  np.empty((knots_b.shape[0], 4)))


THREADS = pytest.mark.parametrize("threads", [1, 2])


@pytest.mark.benchmark(group=GROUP_NEW)
@THREADS
def test_batch_new_array_c_reference(benchmark, batch, c_reference, expected_full, threads):
    skip_unless(threads)
    knots_b, states_b, _, t = batch
    assert close(benchmark(c_new_array, c_reference, knots_b, states_b, t, threads),
                 expected_full)


@pytest.mark.benchmark(group=GROUP_NEW)
@THREADS
def test_batch_new_array_numba(benchmark, batch, kernel, expected_full, threads):
    skip_unless(threads)
    run = numba_threads(kernel.evaluate_batch, threads)
    run(*batch)  # compiled before timing
    assert close(benchmark(run, *batch), expected_full)


@pytest.mark.benchmark(group=GROUP_INTO)
@THREADS
def test_batch_into_c_reference(benchmark, batch, c_reference, expected_full, threads):
    skip_unless(threads)
    knots_b, states_b, _, t = batch
    out = np.empty_like(expected_full)
    benchmark(c_call, c_reference, "batch_full", knots_b, states_b, t, out, threads)
    assert close(out, expected_full)


@pytest.mark.benchmark(group=GROUP_INTO)
@THREADS
def test_batch_into_numba(benchmark, batch, kernel, expected_full, threads):
    skip_unless(threads)
    out = np.empty_like(expected_full)
    run = numba_threads(kernel.evaluate_batch_into, threads)
    run(*batch, out)
    benchmark(run, *batch, out)
    assert close(out, expected_full)


@pytest.mark.benchmark(group=GROUP_SUM)
@THREADS
def test_batch_sum_c_reference(benchmark, batch, c_reference, expected_sum, threads):
    skip_unless(threads)
    knots_b, states_b, _, t = batch
    out = np.empty_like(expected_sum)
    benchmark(c_call, c_reference, "batch_sum", knots_b, states_b, t, out, threads)
    assert close(out, expected_sum)


@pytest.mark.benchmark(group=GROUP_SUM)
@THREADS
def test_batch_sum_numba(benchmark, batch, kernel, expected_sum, threads):
    skip_unless(threads)
    run = numba_threads(kernel.evaluate_batch_sum, threads)
    run(*batch)
    assert close(benchmark(run, *batch), expected_sum)
