"""Writing output files: atomically, with the umask's mode, into checked folders.

Every file this package writes goes through :func:`write_atomically`: a reader
(or a run killed half-way) never sees half a file, and the old file stays
intact until the new one is complete.  Output folders are checked with
:func:`check_output_dir` / :func:`check_output_file` *before* any work, so a
bad ``--out`` is refused in one line instead of after minutes of scoring.
"""

from __future__ import annotations

import io
import json
import os
import tempfile
from pathlib import Path
from typing import Any

from .errors import PathError


def _umask() -> int:
    # os.umask can only be read by setting it; set it straight back.
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def write_atomically(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` through a temporary file and ``os.replace``.

    The file gets mode ``0o666 & ~umask`` (0644 under the usual umask 022),
    as ``open()`` would give it: :func:`tempfile.mkstemp` creates its file
    0600, which would leave every output unreadable to others.
    """
    path = Path(path)
    handle, temporary = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        os.fchmod(handle, 0o666 & ~_umask())
        with os.fdopen(handle, "wb") as stream:
            stream.write(data)
        os.replace(temporary, path)
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise


def json_text(value: Any) -> str:
    """Strict JSON (no ``NaN`` or ``Infinity``), indented, with a final newline.

    Raises
    ------
    ValueError
        If ``value`` holds a non-finite float: that is a bug upstream, since
        every setting and input is checked for finiteness before any work.
    """
    return json.dumps(value, indent=2, allow_nan=False) + "\n"


def write_json(path: Path, value: Any) -> None:
    """Write ``value`` as strict JSON (:func:`json_text`), atomically."""
    write_atomically(path, json_text(value).encode("utf-8"))


def figure_png(figure) -> bytes:
    """A Matplotlib figure rendered to PNG, in memory."""
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png")
    return buffer.getvalue()


def save_figure(figure, path: Path) -> Path:
    """Render a Matplotlib figure to PNG in memory, then write it atomically."""
    write_atomically(path, figure_png(figure))
    return path


def _first_existing(path: Path) -> Path:
    probe = path
    while not probe.exists() and probe != probe.parent:
        probe = probe.parent
    return probe


def check_output_dir(path: Path, option: str = "--out") -> Path:
    """Check that folder ``path`` exists or can be created, and can be written.

    Nothing is created: the folder is made when the first file is written
    (:func:`ensure_dir`), so a run refused later leaves nothing behind.

    Raises
    ------
    PathError
        If ``path`` is a file, lies below a file, or is not writable.
    """
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise PathError(f"{option} {path}: is a file, not a folder")
    existing = _first_existing(path.absolute())
    if not existing.is_dir():
        raise PathError(f"{option} {path}: cannot create a folder below the file {existing}")
    if not os.access(existing, os.W_OK | os.X_OK):
        raise PathError(f"{option} {path}: {existing} is not writable")
    return path


def check_output_file(path: Path, option: str = "--json") -> Path:
    """Check that file ``path`` can be written (its folder may still have to be made)."""
    path = Path(path)
    if path.is_dir():
        raise PathError(f"{option} {path}: is a folder, not a file")
    check_output_dir(path.parent, option=f"{option} {path}: folder")
    return path


def ensure_dir(path: Path) -> Path:
    """Create folder ``path`` (and its parents) if needed; return it."""
    path = Path(path)
    path.mkdir(parents=True, exist_ok=True)
    return path
