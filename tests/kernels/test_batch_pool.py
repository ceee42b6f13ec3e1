"""The batch's Python entries on numba's thread pool give what the njit kernels give.

From ``BATCH_POOL_WORK`` on, once its pooled loop is compiled (in a thread of
its own, on the first such batch), a batch runs on numba's pool: a ``prange``
over ranges of chunks that calls the loop over chunks by address
(``_BatchPool``).  Checked here, bit for bit, against the njit kernels (numba's
``prange`` chunk by chunk, which calls the loop by name: no code of the pool),
for 2-7 ranges; the ranges' scratch apart by a cache line; the batches the pool
must not take (too small, one thread, a pool busy with another caller, a forked
child of a process whose pool ran); a fork while the pooled loop compiles.
"""

from __future__ import annotations

import itertools
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from test_batch_threads import PROPERTY, random_batch

ENTRIES = ("evaluate_batch", "evaluate_batch_sum")


@pytest.fixture
def pooled(kernels, monkeypatch):
    """A function of a table: its kernel, numba's pool ready for both batch entries, and
    the list of what ``_BatchPool.ran`` answered since (True: the pool took the batch)."""

    import numba

    if numba.config.NUMBA_NUM_THREADS < 2:
        pytest.skip("numba has one thread: the pool takes no batch")

    def ready(table):
        kernel = kernels[table]
        pool = kernel._BATCH_POOL
        monkeypatch.setattr(pool, "enabled", True)
        for entry in ENTRIES:  # the first batch big enough starts compiling its pooled loop
            getattr(kernel, entry)(*random_batch(kernel, 200, 30, 0))
        pool.finish_compiling()
        assert len(pool.ready) == 2
        answers = []
        ran = pool.ran

        def spy(*arguments):
            answers.append(ran(*arguments))
            return answers[-1]

        monkeypatch.setattr(pool, "ran", spy)
        return kernel, answers

    return ready


@pytest.mark.parametrize("table", ["545-2", "656-c"])
@PROPERTY
@given(n_traj=st.integers(140, 400), n_t=st.integers(0, 9), threads=st.integers(2, 7),
       culprit=st.one_of(st.none(), st.floats(0, 0.999)))
def test_the_pool_gives_the_njit_kernels_results(pooled, monkeypatch, table, n_traj, n_t,
                                                 threads, culprit):
    kernel, answers = pooled(table)
    assert n_traj * (n_t + kernel.BATCH_TRAJECTORY_SAMPLES) >= kernel.BATCH_POOL_WORK
    knots_b, states_b, interior_b, t = random_batch(kernel, n_traj, n_t, n_traj)
    if culprit is not None:  # a NaN that a range other than the first may read
        states_b[int(culprit * n_traj), 1, 0] = np.nan
    # More ranges than numba has threads: each range still has its own scratch.
    monkeypatch.setattr(kernel._BATCH_POOL, "threads", lambda n: min(threads, n))
    for entry in ENTRIES:
        try:
            expected = getattr(kernel.njit_kernels, entry)(knots_b, states_b, interior_b, t)
        except ValueError as error:
            with pytest.raises(ValueError) as refused:
                getattr(kernel, entry)(knots_b, states_b, interior_b, t)
            assert str(refused.value) == f"trajectory {int(culprit * n_traj)}: {error}"
            continue
        got = getattr(kernel, entry)(knots_b, states_b, interior_b, t)
        np.testing.assert_array_equal(got, expected)
        into = np.full_like(expected, np.nan)
        getattr(kernel, entry + "_into")(knots_b, states_b, interior_b, t, into)
        np.testing.assert_array_equal(into, expected)
    assert answers and all(answers), answers  # every batch went through the pool


@pytest.mark.parametrize("shape", [(6, 7), (18, 7), (4, 1), (4, 101), (3, 9), (4, 0)])
def test_each_range_has_scratch_a_cache_line_from_the_next(kernels, shape):
    kernel = kernels["545-2"]
    scratch = kernel._thread_scratch(5, shape)
    rows = [scratch[thread, :shape[0]] for thread in range(5)]
    assert all(row.shape == shape and row.flags.c_contiguous for row in rows)
    spans = [(row.ctypes.data, row.nbytes) for row in rows]
    for (start, size), (next_start, _) in itertools.pairwise(spans):
        assert size == 0 or next_start - (start + size) >= 64, spans


def test_the_batches_the_pool_does_not_take(pooled, monkeypatch):
    import numba

    kernel, answers = pooled("656-1")
    big = random_batch(kernel, 300, 40, 1)
    expected = kernel.njit_kernels.evaluate_batch(*big)
    # Too small: under BATCH_POOL_WORK (30 * (100 + 32) = 3960 < 4096).
    small = random_batch(kernel, 30, 100, 2)
    np.testing.assert_array_equal(kernel.evaluate_batch(*small),
                                  kernel.njit_kernels.evaluate_batch(*small))
    # One thread for this caller: its own threads' route (here the calling thread).
    numba.set_num_threads(1)
    try:
        np.testing.assert_array_equal(kernel.evaluate_batch(*big), expected)
    finally:
        numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
    # Another caller's batch on the pool: this one runs on threads of its own.
    pool = kernel._BATCH_POOL
    assert pool._busy.acquire(blocking=False)
    try:
        np.testing.assert_array_equal(kernel.evaluate_batch(*big), expected)
    finally:
        pool._busy.release()
    np.testing.assert_array_equal(kernel.evaluate_batch(*big), expected)  # the pool again
    assert answers == [False, False, False, True]


FORKED = """
import json, os, sys, threading, numpy as np, pspb_codegen
from pspb_codegen.common.forking import fork_is_safe
k = pspb_codegen.load("656-1")
k._BATCH_POOL.threads = lambda n_traj: 2  # two ranges even on a machine of one CPU
rng = np.random.default_rng(3)
def batch(n):
    return (np.cumsum(np.full((n, 7), 0.2), axis=1), rng.normal(size=(n, 7, 4)),
            np.zeros((n, 0)), np.linspace(0.2, 1.4, 101))
small, big = batch(20), batch(400)
k.evaluate_batch(*small)
out = {"after_small": [threading.active_count(), fork_is_safe()]}
first = k.evaluate_batch(*big)  # starts compiling the pooled loop
k._BATCH_POOL.finish_compiling()
answers = []
ran = k._BATCH_POOL.ran
k._BATCH_POOL.ran = lambda *a: answers.append(ran(*a)) or answers[-1]
second = k.evaluate_batch(*big)
out["pooled"] = answers[:]
out["same"] = bool(np.array_equal(first, second))
out["after_pool"] = fork_is_safe()
read, write = os.pipe()
pid = os.fork()
if pid == 0:  # the child: numba's pool did not survive the fork; its own threads run it
    os.close(read)
    answers.clear()
    again = k.evaluate_batch(*big)
    os.write(write, json.dumps([answers, bool(np.array_equal(again, first))]).encode())
    os._exit(0)
os.close(write)
_, status = os.waitpid(pid, 0)
out["child"] = [os.waitstatus_to_exitcode(status), json.loads(os.read(read, 1000) or b"null")]
print(json.dumps(out))
"""


def test_a_forked_child_of_a_pooled_process_runs_its_batches_on_its_own_threads():
    probe = subprocess.run([sys.executable, "-c", textwrap.dedent(FORKED)],
                           capture_output=True, text=True, timeout=120,
                           env={**os.environ, "NUMBA_NUM_THREADS": "2"})
    assert probe.returncode == 0, probe.stderr
    import json

    report = json.loads(probe.stdout.splitlines()[-1])
    # A batch too small for the pool starts no thread and keeps the process forkable.
    assert report["after_small"] == [1, True]
    assert report["pooled"] == [True] and report["same"] is True
    assert report["after_pool"] is False  # numba's pool runs now
    # GNU OpenMP's threads are gone in the child: numba would stop it, were it to use them.
    assert report["child"] == [0, [[False], True]]


FORK_WHILE_COMPILING = """
import os, numpy as np, numba, pspb_codegen
k = pspb_codegen.load("656-1")
n = 400
k.evaluate_batch(np.cumsum(np.full((n, 7), 0.2), axis=1), np.ones((n, 7, 4)), np.zeros((n, 0)),
                 np.linspace(0.2, 1.4, 101))
compiling = any(thread.is_alive() for thread in k._BATCH_POOL.compiling.values())
pid = os.fork()  # numba's compiler lock must not be held by a thread the child has not got
if pid == 0:
    numba.njit(lambda x: x + 1)(1)  # the child compiles
    os._exit(0)
_, status = os.waitpid(pid, 0)
print(compiling, os.waitstatus_to_exitcode(status))
"""


def test_a_fork_waits_for_the_pooled_loop_being_compiled(tmp_path):
    # An empty numba cache: the pooled loop takes a while to compile, in its own thread.
    probe = subprocess.run([sys.executable, "-c", textwrap.dedent(FORK_WHILE_COMPILING)],
                           capture_output=True, text=True, timeout=120,
                           env={**os.environ, "NUMBA_CACHE_DIR": str(tmp_path),
                                "NUMBA_NUM_THREADS": "2"})
    assert probe.returncode == 0, probe.stderr
    assert probe.stdout.split() == ["True", "0"]


WORKQUEUE = """
import sys, threading, numpy as np, pspb_codegen
tables = [pspb_codegen.load(name) for name in ("656-1", "545-2")]
def batch(k, n):
    rng = np.random.default_rng(n)
    knots_b = np.cumsum(rng.uniform(0.1, 0.3, (n, 2 * k.N_SEGMENTS + 1)), axis=1)
    return (knots_b, rng.normal(size=(n, knots_b.shape[1], k.STATE_COLUMNS)),
            rng.normal(size=(n, 2 * k.N_INTERIOR)), np.linspace(0.2, 1.4, 101))
batches = [batch(k, 300) for k in tables]
expected = []
for k, b in zip(tables, batches):  # not the njit kernels: numba's prange has no layer (tbb)
    expected.append(k.evaluate_batch(*b))  # its own threads; then it compiles its pooled loop
    k._BATCH_POOL.finish_compiling()
wrong = []
def caller(k, b, e):
    for _ in range(200):  # two batches at once, over and over
        if not np.array_equal(k.evaluate_batch(*b), e):
            wrong.append(k.TABLE_NAME)
threads = [threading.Thread(target=caller, args=a) for a in zip(tables, batches, expected)]
for t in threads:
    t.start()
for t in threads:
    t.join()
print(sum(len(k._BATCH_POOL.ready) for k in tables), len(wrong))
"""


@pytest.mark.parametrize("layer, ready", [("workqueue", 0), ("tbb", 0)])
def test_no_pool_on_a_layer_that_cannot_take_it(layer, ready):
    # workqueue stops the process when two parallel calls overlap; tbb is not installed
    # here (if it were, it could take them: skipped), so its compile fails and says so once.
    import importlib.util

    if layer == "tbb" and importlib.util.find_spec("tbb") is not None:
        pytest.skip("TBB is installed: the pool runs on it")
    probe = subprocess.run([sys.executable, "-c", textwrap.dedent(WORKQUEUE)],
                           capture_output=True, text=True, timeout=300,
                           env={**os.environ, "NUMBA_THREADING_LAYER": layer,
                                "NUMBA_NUM_THREADS": "2"})
    assert probe.returncode == 0, probe.stderr[-2000:]
    assert probe.stdout.split() == [str(ready), "0"]
    assert "Traceback" not in probe.stderr
    warned = probe.stderr.count("RuntimeWarning: pspb_codegen: batches run on their own threads")
    assert warned == (2 if layer == "tbb" else 0), probe.stderr  # one per table: its module


def test_a_fork_by_a_thread_holding_numbas_compiler_lock_does_not_wait():
    # The compile the hook would wait for waits for that lock: none is under way.
    probe = subprocess.run([sys.executable, "-c", textwrap.dedent("""
        import os, numpy as np, pspb_codegen
        from numba.core.compiler_lock import global_compiler_lock
        k = pspb_codegen.load("656-1")
        n = 400
        with global_compiler_lock:
            k.evaluate_batch(np.cumsum(np.full((n, 7), 0.2), axis=1), np.ones((n, 7, 4)),
                             np.zeros((n, 0)), np.linspace(0.2, 1.4, 101))
            pid = os.fork()
            if pid == 0:
                os._exit(0)
        _, status = os.waitpid(pid, 0)
        print(os.waitstatus_to_exitcode(status))
    """)], capture_output=True, text=True, timeout=120,
        env={**os.environ, "NUMBA_NUM_THREADS": "2"})
    assert probe.returncode == 0, probe.stderr
    assert probe.stdout.split() == ["0"]
