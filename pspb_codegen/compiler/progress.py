"""Progress inside one table's compilation: which stage, which segment, while it runs.

A large coupled table can take minutes in one stage (the joint solve, the
combination per input, SymPy's CSE), and ``build`` only reports a table when
it is done.  :class:`Stages` names each step as it runs — ``derivation:
joint solve of 36 open coefficients``, ``common subexpressions: the phase's
40 coefficients`` — but only for a table that is slow: a step is announced
once it has run ``after`` seconds (and from then on every step of that table
as it starts, with its time when it ends, and a reminder every ``every``
seconds), so the quick tables of a build print nothing more.  ``after=0``
(``build -v``) announces every step as it starts.  A watcher thread does the
waiting, so the stage itself is not interrupted; it is joined when the table
is done (the build forks its workers from a process with no thread of ours).
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager

#: Where progress goes: one line at a time (``build`` prints it to stderr).
Say = Callable[[str], None]
#: Seconds a step runs before it is announced, then between reminders.
ANNOUNCE_AFTER, REMIND_EVERY = 2.0, 30.0


class Stages:
    """The steps of one table's compilation, announced when they take long.

    Parameters
    ----------
    say : callable or None
        Gets each line (``None``: say nothing, time nothing).
    table : str
        The table's name, the first word of each line.
    after, every : float
        Seconds before a step is announced (0: at once), and between
        reminders that it still runs.
    """

    def __init__(self, say: Say | None, table: str = "", after: float = ANNOUNCE_AFTER,
                 every: float = REMIND_EVERY) -> None:
        self._say, self._table, self._after, self._every = say, table, after, every
        self._lock = threading.Lock()
        self._step: str | None = None
        self._started = self._said = 0.0
        self._announced = False
        self._loud = after <= 0  # every step of the table is announced as it starts
        self._done = threading.Event()
        self._watcher: threading.Thread | None = None

    def __enter__(self) -> Stages:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        """Stop the watcher thread (the table is done)."""
        self._done.set()
        if self._watcher is not None:
            self._watcher.join()
            self._watcher = None

    @contextmanager
    def stage(self, step: str) -> Iterator[None]:
        """Run the body as the step ``step`` (``"derivation: segment 2 of 3"``)."""
        if self._say is None:
            yield
            return
        with self._lock:
            self._step, self._started = step, time.perf_counter()
            self._announced = self._loud
            if self._announced:
                self._tell(f"{step} ...")
        if not self._loud and self._watcher is None:
            self._watcher = threading.Thread(target=self._watch, daemon=True,
                                             name=f"pspb stages {self._table}")
            self._watcher.start()
        try:
            yield
        finally:
            with self._lock:
                if self._announced:
                    self._tell(f"{step}: {time.perf_counter() - self._started:.1f} s")
                self._step = None

    def _tell(self, text: str) -> None:
        # Under the lock: one line at a time, with the time it was said.
        self._said = time.perf_counter()
        assert self._say is not None
        self._say(f"{self._table}: {text}")

    def _watch(self) -> None:
        while not self._done.wait(0.25):
            with self._lock:
                if self._step is None:
                    continue
                now = time.perf_counter()
                if not self._announced and now - self._started >= self._after:
                    self._announced = self._loud = True
                    self._tell(f"{self._step} (running for {now - self._started:.1f} s) ...")
                elif self._announced and now - self._said >= self._every:
                    self._tell(f"{self._step}: still running after "
                               f"{now - self._started:.0f} s")


#: Says nothing, times nothing: the default of every stage function.
QUIET = Stages(None)
