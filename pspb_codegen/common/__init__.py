"""What every layer shares: user errors, output files, forked work, the version.

Role
    The bottom of the import graph: these modules import nothing of the
    package, so any layer may use them.
In
    Messages, paths, bytes, callables.
Out
    :class:`UserError` and its kinds (one line, exit status 2 on the command
    line), atomic writes (sets of files moved into place together) into paths
    checked before any work, work run in
    forked processes when that is safe, names imported on first use.
Where new things go
    Only what at least two layers need and that knows nothing of tables,
    kernels or gaits; anything with domain knowledge belongs to its layer.
"""

from .errors import (
    EXIT_OK,
    EXIT_STALE,
    EXIT_USAGE,
    PathError,
    SettingError,
    TableError,
    UserError,
)
from .files import (
    STDOUT,
    WriteError,
    check_output_dir,
    check_output_file,
    check_output_set,
    figure_png,
    forget_written,
    json_text,
    output_target,
    save_figure,
    staged_folders,
    write_atomically,
    write_json,
    written_files,
)
from .forking import fork_is_safe, run_costliest_first, run_forked, usable_cpus
from .lazy import lazy_names
from .version import __version__

__all__ = [
    "EXIT_OK",
    "EXIT_STALE",
    "EXIT_USAGE",
    "STDOUT",
    "PathError",
    "SettingError",
    "TableError",
    "UserError",
    "WriteError",
    "__version__",
    "check_output_dir",
    "check_output_file",
    "check_output_set",
    "figure_png",
    "forget_written",
    "fork_is_safe",
    "json_text",
    "lazy_names",
    "output_target",
    "run_costliest_first",
    "run_forked",
    "save_figure",
    "staged_folders",
    "usable_cpus",
    "write_atomically",
    "write_json",
    "written_files",
]
