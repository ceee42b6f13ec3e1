"""The compiler driver: constraint tables in, generated files out.

One module per stage, data flowing one way; each stage's output is the next
one's only input (the FFCx ``compiler.py`` layout).

Stage 1: spec (``spec``, ``toml_tables``)
    Input:  TOML text, or the built-in presets.
    Output: ``ConstraintTable``, frozen and validated (bad input is refused
            here, before any SymPy work).

Stage 2: derivation (``derive``)
    Input:  ``ConstraintTable``.
    Output: ``DerivedTable``, the IR: exact closed-form coefficients (SymPy)
            per segment or per coupled phase, one ``InputBinding`` per input
            (array, row, column or interior slot), the evaluator's Horner
            forms.

Stage 3: common subexpressions (``cse``)
    Input:  ``DerivedTable``.
    Output: ``ReducedTable``: straight-line blocks (``Block``) of SymPy
            expressions, the same for every target (run once per table).

Stage 4: rendering (``render``, one ``Target`` object per backend in
``target_numba`` and ``target_c``, layout in ``templates/*.j2``)
    Input:  ``ReducedTable`` and a ``Target``.
    Output: ``{file name: text}``: the target's printer prints the blocks,
            its templates lay them out, its header records the generator
            and SymPy versions and the body's SHA-256.

Stage 5: writing (``compiler.write_files``, ``files``)
    Input:  ``{file name: text}`` of a whole build, an output folder.
    Output: files, each written atomically and only if its bytes change.

Stage 6: runtime (``runtime``)
    Input:  table name, folder.
    Output: the imported kernel module.

:func:`compile_table` runs stages 2-4 for one table and any number of
targets (derivation and CSE once, shared by the targets); :func:`plan_build`
runs them for a list of tables and one target, all in memory, so that a
failure writes nothing; :func:`stale_files` compares the plan with a folder
(``build --check``) and :func:`write_files` writes it.  A new target is one
more :class:`~pspb_codegen.render.Target` in :data:`TARGETS`; a new consumer
of the IR (``show``, a report) calls
:func:`~pspb_codegen.derive.derive_coefficients` and
:func:`~pspb_codegen.cse.reduce_table` itself.
"""

from __future__ import annotations

import re
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from pathlib import Path

from .cse import reduce_table
from .derive import derive_coefficients
from .errors import SettingError
from .files import write_atomically
from .render import SYMPY_VERSION, Target, render_package_files, render_table
from .spec import ConstraintTable
from .target_c import C99
from .target_numba import NUMBA

#: Every target the compiler knows, by ``build --target`` name.
TARGETS: tuple[Target, ...] = (NUMBA, C99)

#: ``sympy: 1.14.0`` in the header of a generated file (``#`` or `` *`` comment).
_RECORDED_SYMPY = re.compile(r"^(?:#| \*) sympy: (\S+)$", re.MULTILINE)


def resolve_target(name: str | Target) -> Target:
    """The target of a ``build --target`` name (a :class:`Target` passes through)."""
    if isinstance(name, Target):
        return name
    for known in TARGETS:
        if known.name == name:
            return known
    raise SettingError(f"unknown target {name!r}; known: {', '.join(t.name for t in TARGETS)}")


def compile_table(table: ConstraintTable,
                  targets: Sequence[Target] = (NUMBA,)) -> dict[str, dict[str, str]]:
    """Derive a table once, reduce it once, render it for each target.

    Returns ``{target name: {file name: text}}``.
    """
    reduced = reduce_table(derive_coefficients(table))
    return {t.name: render_table(t, reduced) for t in targets}


def plan_build(tables: Iterable[ConstraintTable],
               progress: Callable[[int, int, ConstraintTable, float], None] | None = None,
               target: str | Target = "python") -> dict[str, str]:
    """Render every file of a build in memory: ``{file name: text}``.

    ``target`` is ``"python"`` (numba kernel modules and the package's
    ``__init__.py``) or ``"c"`` (a C99 header and source per table), or a
    :class:`Target`.  ``progress(index, total, table, seconds)`` is called
    after each table.  Nothing is written; a failure here leaves the output
    folder untouched.
    """
    chosen = resolve_target(target)
    tables = list(tables)
    files = render_package_files(chosen)
    for index, table in enumerate(tables, 1):
        started = time.perf_counter()
        files.update(compile_table(table, (chosen,))[chosen.name])
        if progress is not None:
            progress(index, len(tables), table, time.perf_counter() - started)
    return files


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
    if recorded is None or recorded == SYMPY_VERSION:
        return "stale"
    versions = f"generated with SymPy {recorded}, this is SymPy {SYMPY_VERSION}"
    if _without_sympy_line(on_disk) == _without_sympy_line(planned):
        return f"stale: only the recorded SymPy version differs ({versions}); the code is the same"
    return (f"stale: {versions}; SymPy's common subexpressions can differ between versions, "
            f"so install sympy=={recorded} to check against the same SymPy, or rebuild")


def _without_sympy_line(text: str) -> str:
    return _RECORDED_SYMPY.sub("", text, count=1)


def write_files(files: Mapping[str, str], directory: Path) -> list[tuple[str, str]]:
    """Write each file atomically, and only if its bytes change.

    An unchanged file keeps its mtime, which keeps numba's on-disk cache of
    its kernels valid.  Returns ``(name, "written" | "unchanged")``.
    """
    directory.mkdir(parents=True, exist_ok=True)
    results = []
    for name, text in sorted(files.items()):
        data = text.encode("utf-8")
        path = directory / name
        if path.is_file() and path.read_bytes() == data:
            results.append((name, "unchanged"))
            continue
        write_atomically(path, data)
        results.append((name, "written"))
    return results
