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


class UserError(Exception):
    """A problem with the user's input, settings or paths (exit status 2)."""


class SettingError(UserError, ValueError):
    """A command-line option or API argument is out of range or contradictory."""


class PathError(UserError):
    """An output or input path cannot be used (a file where a folder is needed, not creatable…)."""
