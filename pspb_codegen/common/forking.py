"""Run independent pieces of work in forked processes, when that is safe.

``build`` derives tables and ``report`` draws figures in parallel this way:
each piece is a function of no arguments, run in a child forked from this
process (so it sees everything this process has imported and computed,
nothing is pickled but its result), with at most ``jobs`` children at once.
Where forking is not safe the pieces run here, one after the other, with
the same results.
"""

from __future__ import annotations

import os
import sys
import time
import traceback
from collections.abc import Callable, Iterator, Sequence
from typing import TypeVar

T = TypeVar("T")


def usable_cpus() -> int:
    """The CPUs this process may run on (its affinity where the OS tells it)."""
    if hasattr(os, "sched_getaffinity"):
        return len(os.sched_getaffinity(0))
    return os.cpu_count() or 1


def fork_is_safe() -> bool:
    """Whether a fork of this process can run Python code safely.

    Not where there is no ``os.fork``, and not once numba's parallel thread
    pool has started (its threads do not survive a fork; numba's own
    ``_is_initialized`` flag says so, and an unknown numba is taken as
    started).
    """
    if not hasattr(os, "fork"):
        return False
    parallel = sys.modules.get("numba.np.ufunc.parallel")
    return parallel is None or getattr(parallel, "_is_initialized", True) is False


def run_forked(tasks: Sequence[Callable[[], T]],
               jobs: int) -> Iterator[tuple[int, T, float]]:
    """``(index, result, seconds)`` of each task, in the order they finish.

    With ``jobs`` > 1, more than one task and :func:`fork_is_safe`, up to
    ``jobs`` children are forked once; each is handed the index of the next
    task not yet started whenever it is free (the tasks themselves are
    inherited, only indices and results cross the pipe), so what one task
    leaves cached in a child serves the next.  Otherwise the tasks run here,
    in order.  An exception in a task is raised here after the children are
    stopped (if it cannot be pickled, a ``RuntimeError`` carrying the child's
    traceback).
    """
    if jobs <= 1 or len(tasks) <= 1 or not fork_is_safe():
        for index, task in enumerate(tasks):
            started = time.perf_counter()
            result = task()
            yield index, result, time.perf_counter() - started
        return
    import multiprocessing
    from multiprocessing.connection import wait

    context = multiprocessing.get_context("fork")
    upcoming = iter(range(len(tasks)))
    workers = {}  # parent's end of a pipe -> (its process, the index it runs)
    try:
        for _ in range(min(jobs, len(tasks))):
            ours, theirs = context.Pipe()
            process = context.Process(target=_worker, args=(tasks, theirs), daemon=True)
            process.start()
            theirs.close()
            index = next(upcoming)
            ours.send(index)
            workers[ours] = (process, index)
        while workers:
            for ours in wait(list(workers)):
                process, index = workers[ours]
                try:
                    status, value, seconds = ours.recv()
                except EOFError:
                    raise RuntimeError(f"task {index}'s worker process exited (status "
                                       f"{process.exitcode}) before it finished") from None
                if status == "raised":
                    raise value
                if status == "error":
                    raise RuntimeError(f"task {index} failed in its worker process:\n{value}")
                following = next(upcoming, None)
                ours.send(following)
                if following is None:
                    del workers[ours]
                    _reap(process)
                    ours.close()
                else:
                    workers[ours] = (process, following)
                yield index, value, seconds
    finally:
        for ours, (process, _) in workers.items():
            process.terminate()
            _reap(process)
            ours.close()


def _reap(process) -> None:
    """Join a finished worker and release it now.

    ``close()`` runs the process object's finaliser here; left to the garbage
    collector, it runs wherever a collection happens, and a Ctrl-C that lands
    inside it is printed as "Exception ignored" and lost: the command went on
    and wrote its files.
    """
    process.join()
    process.close()


def _worker(tasks: Sequence[Callable[[], T]], pipe) -> None:
    """In a child: run the task of each index received, send back ``(status, value,
    seconds)``, until ``None`` arrives."""
    import pickle

    while (index := pipe.recv()) is not None:
        started = time.perf_counter()
        try:
            outcome = ("ok", tasks[index](), time.perf_counter() - started)
        except Exception as error:  # every failure goes back to the parent
            try:
                pickle.dumps(error)
                outcome = ("raised", error, 0.0)
            except Exception:  # an exception that cannot be pickled
                outcome = ("error", traceback.format_exc(), 0.0)
        pipe.send(outcome)
    pipe.close()


def run_costliest_first(tasks: Sequence[Callable[[], T]], costs: Sequence,
                        jobs: int) -> Iterator[tuple[int, T, float]]:
    """:func:`run_forked` with the costliest tasks started first (``costs``: a sort key
    per task, e.g. :attr:`~pspb_codegen.spec.model.ConstraintTable.compile_cost`), so that the
    long ones do not come last; indices are the positions in ``tasks``."""
    order = sorted(range(len(tasks)), key=lambda i: costs[i], reverse=True)
    for k, result, seconds in run_forked([tasks[i] for i in order], jobs):
        yield order[k], result, seconds
