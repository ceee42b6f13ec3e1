"""Stage 5 of the pipeline: a planned build against its output folder.

:func:`stale_files` compares the files a build would write with a folder
(``build --check``); :func:`write_files` writes them, atomically and only
when their bytes change.  Cheap to import (no SymPy, no Jinja2): a ``build``
whose files all come from the build cache never imports the compiler.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from importlib import metadata
from pathlib import Path

from ..common import staged_folders, write_atomically

#: ``sympy: 1.14.0`` in the header of a generated file (``#`` or `` *`` comment).
_RECORDED_SYMPY = re.compile(r"^(?:#| \*) sympy: (\S+)$", re.MULTILINE)


def installed_sympy_version() -> str:
    """The installed SymPy's version, read from its metadata (SymPy is not imported)."""
    return metadata.version("sympy")


def recorded_sympy_version(text: str) -> str | None:
    """The SymPy version a generated file's header records (``None`` if it records none)."""
    header = text[:1000]  # the banner; a body cannot fake it
    match = _RECORDED_SYMPY.search(header)
    return match.group(1) if match else None


def stale_files(files: Mapping[str, str], directory: Path) -> list[tuple[str, str]]:
    """``(name, problem)`` for each planned file that differs on disk.

    ``problem`` is ``"missing"`` or starts with ``"stale"``; when the file on
    disk was generated with another SymPy (the version its header records),
    it says so, and whether that is the only difference.
    """
    problems = []
    for name, text in sorted(files.items()):
        path = directory / name
        if not path.is_file():
            problems.append((name, "missing"))
            continue
        on_disk = path.read_bytes().decode("utf-8", errors="replace")
        if on_disk != text:
            problems.append((name, _staleness(on_disk, text)))
    return problems


def _staleness(on_disk: str, planned: str) -> str:
    recorded = recorded_sympy_version(on_disk)
    running = recorded_sympy_version(planned) or installed_sympy_version()
    if recorded is None or recorded == running:
        return "stale"
    versions = f"generated with SymPy {recorded}, this is SymPy {running}"
    if _without_sympy_line(on_disk) == _without_sympy_line(planned):
        return f"stale: only the recorded SymPy version differs ({versions}); the code is the same"
    return (f"stale: {versions}; SymPy's common subexpressions can differ between versions, "
            f"so install sympy=={recorded} to check against the same SymPy, or rebuild")


def _without_sympy_line(text: str) -> str:
    return _RECORDED_SYMPY.sub("", text, count=1)


def write_files(files: Mapping[str, str], directory: Path) -> list[tuple[str, str]]:
    """Write the files whose bytes change, all together or none of them.

    The changed files are written into a staging folder beside ``directory``
    and moved into place together at the end (:func:`~pspb_codegen.common.staged_folders`):
    an interrupt or a full disk while they are written leaves the folder as
    it was, never a mix of new and old kernels.  An unchanged file is not
    touched and keeps its mtime, which keeps numba's on-disk cache of its
    kernels valid.  Returns ``(name, "written" | "unchanged")``.
    """
    nested = sorted(name for name in files if Path(name).name != name)
    if nested:
        raise ValueError(f"write_files writes one folder's files, not {nested[0]!r}")
    results, changed = [], {}
    for name, text in sorted(files.items()):
        data = text.encode("utf-8")
        path = directory / name
        unchanged = path.is_file() and path.read_bytes() == data
        results.append((name, "unchanged" if unchanged else "written"))
        if not unchanged:
            changed[name] = data
    if changed or not directory.is_dir():
        with staged_folders(directory) as (stage,):
            for name, data in changed.items():
                write_atomically(stage / name, data)
    return results
