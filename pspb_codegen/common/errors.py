"""The one base class of every error a *user* can cause.

A :class:`UserError` is a problem with what the user gave us: a malformed or
singular table, a stride that is not one stride in degrees, a setting out of
range, a path that cannot be written, a kernel that was never built.  The
command line prints its message as one line and exits with status 2.
Anything else is a bug in this package and keeps its traceback.

Messages are one sentence that names the culprit (file, table, segment,
constraint, option) and, where there is one, the fix.
"""

from __future__ import annotations

#: Exit statuses of the command line: success; ``build --check`` found stale
#: files; a :class:`UserError` (or bad usage, as argparse reports it).
EXIT_OK, EXIT_STALE, EXIT_USAGE = 0, 1, 2


class UserError(Exception):
    """A problem with the user's input, settings or paths (exit status 2)."""


class SettingError(UserError, ValueError):
    """A command-line option or API argument is out of range or contradictory."""


class PathError(UserError):
    """An output or input path cannot be used (a file where a folder is needed, not creatable…)."""


class TableError(UserError, ValueError):
    """A constraint table is malformed, inconsistent or singular.

    The string form is ``SOURCE: table NAME: segment N: what is wrong``,
    leaving out the parts that are unknown, so the CLI can print it as is.

    Attributes
    ----------
    problem : str
        What is wrong, in one sentence.
    source, table : str or None
        Where the table came from and its name.
    segment : int or None
        1-based segment number within the table.
    """

    def __init__(
        self,
        problem: str,
        *,
        source: str | None = None,
        table: str | None = None,
        segment: int | None = None,
    ) -> None:
        self.problem = problem
        self.source = source
        self.table = table
        self.segment = segment
        super().__init__(str(self))

    def __str__(self) -> str:
        parts = []
        if self.source:
            parts.append(self.source)
        if self.table is not None:
            parts.append(f"table {self.table}")
        if self.segment is not None:
            parts.append(f"segment {self.segment}")
        parts.append(self.problem)
        return ": ".join(parts)

    def located(self, *, source: str | None = None, table: str | None = None) -> TableError:
        """Return a copy with missing location fields filled in."""
        return TableError(
            self.problem,
            source=self.source or source,
            table=self.table if self.table is not None else table,
            segment=self.segment,
        )
