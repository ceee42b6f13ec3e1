"""Writing output files: atomically, into checked places, as whole sets.

Every file this package writes goes through :func:`write_atomically`, which never
leaves half a file and writes each path as what it names (:func:`output_target`):
a file is replaced, a device written through, a FIFO refused.  A command's
several files are built in :func:`staged_folders` and moved into place together:
an interrupt, a full disk or a bug leaves the old set as it was.  Output paths
are checked (:func:`check_output_dir`, :func:`check_output_file`,
:func:`check_output_set`) *before* any work.
"""

from __future__ import annotations

import errno
import io
import json
import os
import re
import shutil
import signal
import stat
import sys
import tempfile
import threading
from collections.abc import Iterator
from contextlib import contextmanager, suppress
from pathlib import Path
from typing import Any

from .errors import PathError

#: The path that means standard output (``--json -``).
STDOUT = "-"

#: An open descriptor of a process, where /dev/stdout, /dev/fd/N and /proc/self/fd/N lead.
_DESCRIPTOR = re.compile(r"/proc/(\d+)/fd/\d+")

#: The kinds of file :func:`output_target` refuses, as its message names them.
_REFUSED = ((stat.S_ISFIFO, "a FIFO (a pipe)"), (stat.S_ISSOCK, "a socket"),
            (stat.S_ISBLK, "a block device"))

#: The files written since :func:`forget_written`: what an interrupted command says it kept.
_written: list[str] = []


class WriteError(PathError, OSError):
    """The system refused a write (disk full): one line like any :class:`PathError`, and
    an ``OSError`` for callers that treat a failed write as lost speed (the build cache)."""


def written_files() -> tuple[str, ...]:
    """The files written (or moved into place) since :func:`forget_written`."""
    return tuple(_written)


def forget_written() -> None:
    """Start a new record of written files (a command starting)."""
    _written.clear()


def _umask() -> int:
    mask = os.umask(0o022)  # it can only be read by setting it: set it straight back
    os.umask(mask)
    return mask


def output_target(path: Path | str, label: str | None = None) -> tuple[str, Path]:
    """How writing ``path`` works: ``(how, where)``.

    ``how`` is ``"stdout"`` (the path ``-``), ``"through"`` (a character device,
    or a descriptor this process has open, as ``/dev/stdout`` or a link to
    ``/proc/self/fd/1``: written through, appended, never replaced),
    ``"replace"`` (a regular file, through any symlinks: ``where`` is the file,
    replaced atomically, the links kept) or ``"create"``.

    Raises
    ------
    PathError
        For a folder, a FIFO, a socket, a block device, a dangling symlink or
        a symlink loop; the message starts with ``label`` (default: the path).
    """
    label = label or str(path)
    if os.fspath(path) == STDOUT:
        return "stdout", Path(STDOUT)
    path = Path(path)
    try:
        info = path.stat()  # follows symlinks
    except (FileNotFoundError, NotADirectoryError):  # (below a file: the folder check says)
        if path.is_symlink():
            raise PathError(f"{label}: is a symlink to {os.readlink(path)}, which does not "
                            "exist; refusing to write through a dangling link (remove it, "
                            "or create its target)") from None
        return "create", path
    except OSError as exc:  # a symlink loop, a name too long
        raise PathError(f"{label}: cannot be used as an output ({exc.strerror})") from None
    mine = stat.S_ISREG(info.st_mode) or stat.S_ISFIFO(info.st_mode)
    if stat.S_ISCHR(info.st_mode) or (mine and _own_descriptor(path)):
        return "through", path  # replacing what the shell opened for us would lose it
    if stat.S_ISREG(info.st_mode):
        return "replace", Path(os.path.realpath(path))
    if stat.S_ISDIR(info.st_mode):
        raise PathError(f"{label}: is a folder, not a file")
    kind = next((text for test, text in _REFUSED if test(info.st_mode)), "a special file")
    hint = "; give - to write to standard output" if stat.S_ISFIFO(info.st_mode) else ""
    raise PathError(f"{label}: is {kind}, not a regular file; refusing to replace it{hint}")


def _own_descriptor(path: Path) -> bool:
    """Whether symlinks lead ``path`` to a descriptor this process has open."""
    probe = str(path)
    for _ in range(40):  # as many links as the kernel follows
        probe = os.path.join(os.path.realpath(os.path.dirname(probe) or "."),
                             os.path.basename(probe))
        found = _DESCRIPTOR.fullmatch(probe)
        if found or not os.path.islink(probe):
            return bool(found) and found.group(1) == str(os.getpid())
        probe = os.path.join(os.path.dirname(probe), os.readlink(probe))
    return False


def _write_through(path: Path, data: bytes) -> None:
    """Write ``data`` into a device, a descriptor or standard output, after what is there."""
    if os.fspath(path) == STDOUT:
        sys.stdout.flush()  # what was printed before comes first
        sys.stdout.buffer.write(data)
        sys.stdout.buffer.flush()
        return
    with open(path, "ab") as stream:  # a file behind a descriptor: after what was printed
        stream.write(data)


def replace_atomically(target: Path, data: bytes) -> None:
    """Write ``data`` to a temporary file beside ``target`` and ``os.replace`` it over.

    ``target`` is a regular file or a new path.  The file gets mode
    ``0o666 & ~umask`` (0644 under umask 022), as ``open()`` would give it:
    :func:`tempfile.mkstemp`'s 0600 would leave every output unreadable to others.
    """
    handle, temporary = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.",
                                         suffix=".tmp")
    try:
        os.fchmod(handle, 0o666 & ~_umask())
        with os.fdopen(handle, "wb") as stream:
            stream.write(data)
        os.replace(temporary, target)
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise


def write_atomically(path: Path | str, data: bytes, *, make_parents: bool = False) -> None:
    """Write ``data`` to ``path``, all of it or nothing, as :func:`output_target` says.

    ``make_parents`` creates missing folders above ``path`` (removed again if
    the write fails).

    Raises
    ------
    PathError
        For a path that is not a regular file, a new path or a character device.
    WriteError
        When the system refuses the write (disk full, permissions).
    """
    how, target = output_target(path)
    made: list[Path] = []
    try:
        if how in ("stdout", "through"):
            _write_through(target, data)
        else:
            if make_parents:
                made = make_folders(target.parent)
            replace_atomically(target, data)
    except BaseException as exc:
        remove_empty(made)
        if not isinstance(exc, OSError) or isinstance(exc, WriteError | BrokenPipeError):
            raise  # (a closed pipe is __main__'s to quieten)
        raise WriteError(f"{path}: cannot be written ({exc.strerror or exc}); "
                         "the old file, if any, is unchanged") from exc
    _written.append(str(path))


def _missing(folder: Path) -> list[Path]:
    """``folder`` and its parents that do not exist, outermost first."""
    missing, probe = [], Path(folder)
    while not probe.exists() and probe != probe.parent:
        missing.insert(0, probe)
        probe = probe.parent
    return missing


def make_folders(folder: Path) -> list[Path]:
    """Create ``folder`` and its missing parents; those created, outermost first."""
    missing = _missing(folder)
    for made in missing:
        made.mkdir(exist_ok=True)
    return missing


def remove_empty(folders: list[Path]) -> None:
    """Remove the folders :func:`make_folders` created, innermost first, if still empty."""
    for folder in reversed(folders):
        with suppress(OSError):  # not empty: neither is any folder above it
            folder.rmdir()


def json_text(value: Any) -> str:
    """Strict JSON (no ``NaN`` or ``Infinity``), indented, with a final newline.

    Raises
    ------
    ValueError
        If ``value`` holds a non-finite float: that is a bug upstream, since
        every setting and input is checked for finiteness before any work.
    """
    return json.dumps(value, indent=2, allow_nan=False) + "\n"


def write_json(path: Path | str, value: Any, *, make_parents: bool = False) -> None:
    """Write ``value`` as strict JSON (:func:`json_text`), atomically."""
    write_atomically(path, json_text(value).encode("utf-8"), make_parents=make_parents)


def figure_png(figure) -> bytes:
    """A Matplotlib figure rendered to PNG, in memory."""
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png")
    return buffer.getvalue()


def save_figure(figure, path: Path) -> Path:
    """Render a Matplotlib figure to PNG in memory, then write it atomically."""
    write_atomically(path, figure_png(figure))
    return path


def check_output_dir(path: Path, option: str = "--out") -> Path:
    """Check that folder ``path`` exists or can be created, and can be written (nothing is
    created): else a :class:`PathError` (a file, below a file, a dangling link, read-only)."""
    path = Path(path)
    if path.is_symlink() and not path.exists():
        raise PathError(f"{option} {path}: is a symlink to {os.readlink(path)}, which does "
                        "not exist")
    if path.exists() and not path.is_dir():
        raise PathError(f"{option} {path}: is a file, not a folder")
    missing = _missing(path.absolute())
    existing = missing[0].parent if missing else path.absolute()
    if not existing.is_dir():
        raise PathError(f"{option} {path}: cannot create a folder below the file {existing}")
    if not os.access(existing, os.W_OK | os.X_OK):
        raise PathError(f"{option} {path}: {existing} is not writable")
    try:  # os.access says yes to root also where nothing can be made (/proc, /sys)
        os.rmdir(tempfile.mkdtemp(dir=existing, prefix=".pspb-probe."))
    except OSError as exc:
        raise PathError(f"{option} {path}: {existing} is not writable "
                        f"({exc.strerror or exc})") from None
    return path


def check_output_file(path: Path | str, option: str = "--json") -> Path:
    """Check that file ``path`` can be written (its folder may still have to be made):
    as :func:`output_target` (``-`` and a character device are fine) and, for a file,
    :func:`check_output_dir` of its folder (a symlink's target's)."""
    how, target = output_target(path, f"{option} {path}")
    if how in ("replace", "create"):
        check_output_dir(target.parent, option=f"{option} {path}: folder")
    return Path(path)


def check_output_set(folder: Path, names, option: str = "--out") -> Path:
    """Check folder ``folder`` (:func:`check_output_dir`) and each file ``names`` a command
    writes into it (:func:`output_target`: a folder or a FIFO in its place is refused)."""
    check_output_dir(folder, option)
    for name in names:
        output_target(Path(folder) / name, f"{option} {folder}: {Path(folder) / name}")
    return Path(folder)


@contextmanager
def staged_folders(*folders: Path | None) -> Iterator[list[Path | None]]:
    """Temporary folders beside ``folders``; their files move into place together at the end.

    Yields one staging folder per folder (``None`` for ``None``), beside it
    (after symlinks: the same file system, so files move by ``os.replace``), or
    hidden inside it when its parent cannot be written.
    Leaving the block normally moves every file into its folder (made if
    missing) by the rules of :func:`output_target`, keeping the folder's other
    files; if a move fails, those done are undone.  Leaving by an exception
    (an interrupt, a full disk, a bug) removes the staging folders: nothing
    changed.  Ctrl-C during the moves waits for them, then is raised.
    """
    mark, done = len(_written), False
    stages: list[Path | None] = []
    made: list[Path] = []
    try:
        for folder in folders:
            if folder is None:
                stages.append(None)
                continue
            real = Path(os.path.realpath(folder))
            made += make_folders(real.parent)
            # Beside the folder; inside it when only the folder may be written (`--out .`).
            home = real if real.is_dir() and not os.access(real.parent, os.W_OK | os.X_OK) \
                else real.parent
            try:
                stages.append(Path(tempfile.mkdtemp(dir=home, prefix=f".{real.name}.",
                                                    suffix=".staging")))
            except OSError as exc:
                raise WriteError(f"{folder}: no staging folder can be made beside it "
                                 f"({exc.strerror}); nothing written") from exc
        yield stages
        del _written[mark:]  # the staged copies; the moves record the real ones
        with _interrupts_deferred():
            _commit([(Path(f), s) for f, s in zip(folders, stages, strict=True)
                     if f is not None and s is not None])
            done = True  # a Ctrl-C held back is raised after this: the files stay
    except BaseException:
        if not done:
            del _written[mark:]
        raise
    finally:
        for stage in stages:
            if stage is not None:
                shutil.rmtree(stage, ignore_errors=True)
        remove_empty(made)


@contextmanager
def _interrupts_deferred() -> Iterator[None]:
    """Hold a Ctrl-C (SIGINT) until the block is done, then raise it."""
    if threading.current_thread() is not threading.main_thread():
        yield  # only the main thread may set a handler (and Python runs them there)
        return
    caught: list[int] = []
    previous = signal.signal(signal.SIGINT, lambda number, _frame: caught.append(number))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, signal.SIG_DFL if previous is None else previous)
    if caught:
        raise KeyboardInterrupt


def _commit(pairs: list[tuple[Path, Path]]) -> None:
    """Move the files of each ``(folder, staging folder)`` into the folder; all or none."""
    # Every target is classified before anything moves: one name taken by a folder or a
    # special file since the check before the work refuses the whole set.
    moves = []
    for folder, stage in pairs:
        real = Path(os.path.realpath(folder))
        if real.exists() and not real.is_dir():
            raise PathError(f"{folder}: is a file, not a folder; nothing written")
        for source in sorted(p for p in stage.iterdir() if p.is_file()):
            shown = folder / source.name
            how, target = output_target(real / source.name, str(shown))
            moves.append((how, source, target, shown))
    undo: list[tuple[Path, Path | bytes | None, list[Path]]] = []
    try:
        for how, source, target, shown in moves:
            try:
                if how == "through":
                    _write_through(target, source.read_bytes())
                else:
                    made = make_folders(target.parent)
                    kept = _keep(target, source) if how == "replace" else None
                    undo.append((target, kept, made))
                    _move(source, target)
            except OSError as exc:
                raise WriteError(f"{shown}: cannot be moved into place ({exc.strerror or exc})"
                                 "; the old files are restored") from exc
            _written.append(str(shown))
    except BaseException:
        for target, kept, made in reversed(undo):
            if isinstance(kept, Path):
                os.replace(kept, target)
            elif isinstance(kept, bytes):
                replace_atomically(target, kept)
            else:
                target.unlink(missing_ok=True)
            remove_empty(made)
        raise


def _keep(target: Path, source: Path) -> Path | bytes:
    """The old ``target``, to put back if the set fails: a hard link, else its bytes."""
    backup = source.parent / f".old.{source.name}"
    try:
        os.link(target, backup)
    except OSError:
        return target.read_bytes()
    return backup


def _move(source: Path, target: Path) -> None:
    """``os.replace``, or a copy when a symlink led ``target`` to another file system."""
    try:
        os.replace(source, target)
    except OSError as exc:
        if exc.errno != errno.EXDEV:
            raise
        replace_atomically(target, source.read_bytes())
