"""The batch's Python entries on several threads give what one thread gives.

``evaluate_batch`` and ``evaluate_batch_sum`` split a large batch's chunks
between Python threads (``_run_batch``).  Each thread must cover its own
contiguous range of chunks with its own scratch, whatever the number of
threads: checked here against the njit kernels (numba's parallel loop, a
route that shares no thread code with the entries), bit for bit, for thread
counts forced above the machine's.  A process that ran a threaded batch keeps
no thread and has not started numba's thread pool, so it may still fork.
These are the batches that numba's pool does not take (``_BatchPool``:
tests/kernels/test_batch_pool.py): here it is switched off for every table.
"""

from __future__ import annotations

import itertools
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

PROPERTY = settings(max_examples=10, deadline=None,
                    suppress_health_check=[HealthCheck.function_scoped_fixture])


@pytest.fixture(autouse=True)
def no_pool(kernels, monkeypatch):
    """Every batch on the entries' own threads, as where numba's pool is not ready."""
    for kernel in kernels.values():
        monkeypatch.setattr(kernel._BATCH_POOL, "enabled", False)


def random_batch(kernel, n_traj, n_t, seed):
    rng = np.random.default_rng(seed)
    knots_b = np.cumsum(rng.uniform(0.1, 0.3, (n_traj, 2 * kernel.N_SEGMENTS + 1)), axis=1)
    states_b = rng.normal(size=(n_traj, knots_b.shape[1], kernel.STATE_COLUMNS))
    interior_b = rng.normal(size=(n_traj, 2 * kernel.N_INTERIOR))
    t = np.linspace(knots_b.min(), knots_b.max(), n_t)
    return knots_b, states_b, interior_b, t


@pytest.mark.parametrize("table", ["545-2", "656-c"])
@PROPERTY
@given(n_traj=st.integers(1, 300), n_t=st.integers(1, 9), threads=st.integers(2, 7),
       culprit=st.one_of(st.none(), st.floats(0, 0.999)))
def test_threads_give_the_njit_kernels_results(kernels, monkeypatch, table, n_traj, n_t,
                                               threads, culprit):
    kernel = kernels[table]
    knots_b, states_b, interior_b, t = random_batch(kernel, n_traj, n_t, n_traj)
    if culprit is not None:  # a NaN that a thread other than the first may read
        states_b[int(culprit * n_traj), 1, 0] = np.nan
    monkeypatch.setattr(kernel, "_batch_threads", lambda n, _: min(threads, n))
    for entry in ("evaluate_batch", "evaluate_batch_sum"):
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


@pytest.mark.parametrize("entry", ["evaluate_batch", "evaluate_batch_sum"])
@pytest.mark.parametrize("n_traj, threads", [(1000, 2), (300, 7), (5, 3)])
def test_each_thread_gets_its_chunks_and_scratch_of_its_own(kernels, monkeypatch, entry, n_traj,
                                                            threads):
    # What a race would only sometimes show: the threads' ranges of chunks tile them all, and
    # no two threads' scratch arrays share memory or even a 64-byte cache line.
    kernel = kernels["545-2"]
    chunks = getattr(kernel, f"_{entry}_chunks")
    real = chunks.compiled()
    calls = []

    def recorder(*arguments):
        # (knots_b, states_b, interior_b, t, out, dirt, *scratch, first, stop)
        dirt, scratch, first, stop = arguments[5], arguments[6:-2], arguments[-2], arguments[-1]
        calls.append((first, stop, dirt.shape[0], [(a.ctypes.data, a.nbytes) for a in scratch]))
        real(*arguments)

    compiled = type(chunks).compiled
    monkeypatch.setattr(type(chunks), "compiled",
                        lambda self: recorder if self is chunks else compiled(self))
    monkeypatch.setattr(kernel, "_batch_threads", lambda n, _: min(threads, n))
    batch = random_batch(kernel, n_traj, 5, 3)
    np.testing.assert_array_equal(getattr(kernel, entry)(*batch),
                                  getattr(kernel.njit_kernels, entry)(*batch))
    assert len(calls) == min(threads, n_traj)
    n_chunks = calls[0][2]
    assert n_chunks == min(n_traj, kernel.BATCH_CHUNKS)
    ranges = sorted((first, stop) for first, stop, _, _ in calls)
    assert [first for first, _ in ranges] == [0, *(stop for _, stop in ranges[:-1])]
    assert ranges[-1][1] == n_chunks and all(first < stop for first, stop in ranges)
    for kind in range(len(calls[0][3])):
        spans = sorted(call[3][kind] for call in calls)
        for (start, size), (next_start, _) in itertools.pairwise(spans):
            assert next_start - (start + size) >= 64, (kind, spans)


def test_the_thread_count_follows_the_work_and_numba(kernels):
    kernel = kernels["656-1"]
    import numba

    # Work counted as samples plus 32 per trajectory, against 2 ** 18.
    assert kernel._batch_threads(1000, 100) == 1  # 132 000
    assert kernel._batch_threads(8191, 0) == 1  # 262 112
    many = min(numba.get_num_threads(), 8192)
    assert kernel._batch_threads(8192, 0) == many  # 262 144
    assert kernel._batch_threads(2, 1 << 18) == min(many, 2)  # one thread per trajectory at most
    numba.set_num_threads(1)
    try:
        assert kernel._batch_threads(100_000, 101) == 1
    finally:
        numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)


PROBE = """
import threading, numpy as np, pspb_codegen
from pspb_codegen.common.forking import fork_is_safe
k = pspb_codegen.load("656-1")
k._BATCH_POOL.enabled = False  # the threads' route, as before the pool is ready
n = 4000
knots_b = np.cumsum(np.full((n, 7), 0.2), axis=1)
states_b = np.random.default_rng(1).normal(size=(n, 7, 4))
t = np.linspace(0.2, 1.4, 101)
threads = k._batch_threads(n, len(t))  # the rule itself must not start numba's pool
k._batch_threads = lambda n_traj, n_t: 2  # two threads even on a machine of one CPU
out = k.evaluate_batch(knots_b, states_b, np.zeros((n, 0)), t)
sums = k.evaluate_batch_sum(knots_b, states_b, np.zeros((n, 0)), t)
np.testing.assert_allclose(sums, out.sum(axis=1), rtol=1e-12, atol=1e-9)
print(threads, threading.active_count(), fork_is_safe())
"""


def test_a_threaded_batch_leaves_no_thread_and_lets_the_process_fork():
    probe = subprocess.run([sys.executable, "-c", textwrap.dedent(PROBE)], check=True,
                           capture_output=True, text=True)
    threads, alive, forkable = probe.stdout.split()
    import numba

    assert int(threads) == numba.config.NUMBA_NUM_THREADS
    assert (alive, forkable) == ("1", "True")


FIRST_CALLER = """
import numpy as np, pspb_codegen
k = pspb_codegen.load("656-1")
knots, states, t = np.linspace(0.0, 1.0, 7), np.ones((7, 4)), np.linspace(0.0, 1.0, 5)
k.evaluate_batch(knots[None], states[None], np.zeros((1, 0)), t)
(compiled,) = k._evaluate_flat.overloads.values()  # it takes a view: NRT counts it
print("NRT_decref" in compiled.library.get_llvm_str())
"""


def test_a_helper_first_compiled_by_the_batch_keeps_reference_counting(tmp_path):
    # numba compiles a callee with its first caller's flags unless it sets them itself;
    # the batch's loops run without NRT, and a helper compiled (and cached) without it
    # frees arrays early in every later caller that has it.
    probe = subprocess.run([sys.executable, "-c", textwrap.dedent(FIRST_CALLER)], check=True,
                           capture_output=True, text=True,
                           env={**os.environ, "NUMBA_CACHE_DIR": str(tmp_path)})
    assert probe.stdout.split() == ["True"]


FAST_CALLER = """
import numpy as np, numba, pspb_codegen
k = pspb_codegen.load("656-1")
nk = k.njit_kernels

@numba.njit(fastmath=True)
def users_kernel(knots, states, interior, t, knots_b, states_b, interior_b):
    return (nk.coefficients(knots, states, interior).sum()
            + nk.evaluate_batch(knots_b, states_b, interior_b, t).sum())

knots, t = np.linspace(0.0, 1.0, 7), np.linspace(0.0, 1.0, 5)
states = np.ones((7, 4))
users_kernel(knots, states, np.empty(0), t, knots[None], states[None], np.zeros((1, 0)))
states[2, 1] = np.nan
for name, call in (("coefficients", lambda: k.coefficients(knots, states, np.empty(0))),
                   ("evaluate_batch", lambda: k.evaluate_batch(knots[None], states[None],
                                                               np.zeros((1, 0)), t))):
    try:
        call()
        print(name, "accepted")
    except ValueError as error:
        print(name, "refused:", error)
"""


def test_a_fast_math_caller_does_not_switch_the_checks_off(tmp_path):
    # The same inheritance for fastmath: compiled first under a user's fastmath=True (which
    # assumes no NaN), a kernel would lose its finiteness checks, here and in every later
    # process that loads it from numba's cache.
    probe = subprocess.run([sys.executable, "-c", textwrap.dedent(FAST_CALLER)], check=True,
                           capture_output=True, text=True,
                           env={**os.environ, "NUMBA_CACHE_DIR": str(tmp_path)})
    assert probe.stdout.splitlines() == [
        "coefficients refused: states: entry [2, 1] is not finite",
        "evaluate_batch refused: trajectory 0: states: entry [2, 1] is not finite"]


def test_every_compiled_function_sets_the_flags_numba_would_inherit(kernels):
    from numba.core.registry import CPUDispatcher

    from pspb_codegen.kernels import peak_roots

    modules = [kernels[name] for name in ("434-1", "545-c", "656-1", "656-c")] + [peak_roots]
    for module in modules:
        dispatchers = {name: value for name, value in vars(module).items()
                       if isinstance(value, CPUDispatcher)}
        assert len(dispatchers) >= 5, module.__name__  # peak_roots has 5, a table 50 or more
        for name, dispatcher in dispatchers.items():
            unset = {"error_model", "fastmath", "_nrt"} - set(dispatcher.targetoptions)
            assert not unset, (module.__name__, name, unset)


def test_ctrl_c_while_waiting_still_waits_for_every_thread(kernels):
    import signal
    import threading
    import time

    kernel = kernels["656-1"]
    finished, already = threading.Event(), threading.Event()
    already.set()

    def ctrl_c_then_finish():  # in this order, however loaded the machine
        time.sleep(0.05)
        os.kill(os.getpid(), signal.SIGINT)  # a real SIGINT: it interrupts the wait
        time.sleep(0.3)
        finished.set()

    with pytest.raises(KeyboardInterrupt):
        threading.Thread(target=ctrl_c_then_finish).start()
        kernel._wait_for_all([already, finished])
    assert finished.is_set()  # it waited for the thread, then raised
