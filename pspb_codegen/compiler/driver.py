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

Stage 5: writing (``build_files``, ``files``; re-exported here)
    Input:  ``{file name: text}`` of a whole build, an output folder.
    Output: files, each written atomically and only if its bytes change;
            or, for ``build --check``, the stale ones.

Stage 6: runtime (``runtime``)
    Input:  table name, folder.
    Output: the imported kernel module.

:func:`compile_table` runs stages 2-4 for one table and any number of
targets (derivation and CSE once, shared by the targets); :func:`plan_build`
runs them for a list of tables and one target, all in memory, so that a
failure writes nothing, taking what it can from the build cache
(:mod:`~pspb_codegen.compiler.build_cache`); :func:`stale_files` compares the plan with a folder
(``build --check``) and :func:`write_files` writes it.  A new target is one
more :class:`~pspb_codegen.compiler.render.Target` in :data:`TARGETS`; a new consumer
of the IR (``show``, a report) calls
:func:`~pspb_codegen.compiler.derive.derive_coefficients` and
:func:`~pspb_codegen.compiler.cse.reduce_table` itself.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable, Iterator, Sequence
from functools import partial

from ..common import SettingError, run_costliest_first
from ..spec import ConstraintTable
from .build_cache import BuildCache, Rebuild, builds_leg
from .cse import reduce_table
from .derive import derive_coefficients
from .leg_model import derive_leg, reduce_leg
from .progress import ANNOUNCE_AFTER, Say, Stages
from .render import Target, render_leg, render_package_files, render_table
from .targets.c import C99
from .targets.numba import NUMBA
from .writing import recorded_sympy_version, stale_files, write_files

__all__ = ["TARGETS", "compile_leg", "compile_table", "compile_tables", "plan_build",
           "recorded_sympy_version", "resolve_target", "stale_files", "write_files"]

#: Every target the compiler knows, by ``build --target`` name.
TARGETS: tuple[Target, ...] = (NUMBA, C99)


def resolve_target(name: str | Target) -> Target:
    """The target of a ``build --target`` name (a :class:`Target` passes through)."""
    if isinstance(name, Target):
        return name
    for known in TARGETS:
        if known.name == name:
            return known
    raise SettingError(f"unknown target {name!r}; known: {', '.join(t.name for t in TARGETS)}")


def compile_table(table: ConstraintTable, targets: Sequence[Target] = (NUMBA,),
                  rebuild: str | None = None, say: Say | None = None,
                  announce_after: float = ANNOUNCE_AFTER) -> dict[str, dict[str, str]]:
    """Derive a table once, reduce it once, render it for each target.

    Returns ``{target name: {file name: text}}``.  ``rebuild``: the command
    the banners give (default: the built-in tables' ``build``).  ``say`` is
    told the table's steps (:class:`~.progress.Stages`): a step once it has
    run ``announce_after`` seconds, every later one as it starts (0: all of
    them as they start).  Neither changes anything but the banners' command.
    """
    with Stages(say, table.name, announce_after) as stages:
        reduced = reduce_table(derive_coefficients(table, stages), stages)
        return {t.name: render_table(t, reduced, rebuild, stages) for t in targets}


def compile_leg(target: Target) -> dict[str, str]:
    """The leg model derived (Kane's method), reduced and rendered for one target.

    ``{file name: text}``: ``leg_model.py`` (numba) or ``leg_model.h`` and
    ``leg_model.c`` (C99); :mod:`~pspb_codegen.compiler.leg_model`.
    """
    return render_leg(target, reduce_leg(derive_leg()))


def plan_build(tables: Iterable[ConstraintTable],
               progress: Callable[[int, int, ConstraintTable, float, bool], None] | None = None,
               target: str | Target = "python",
               cache: BuildCache | None = None, jobs: int = 1, rebuild: Rebuild | None = None,
               say: Say | None = None,
               announce_after: float = ANNOUNCE_AFTER,
               leg: bool | None = None) -> dict[str, str]:
    """Render every file of a build in memory: ``{file name: text}``.

    ``target`` is ``"python"`` (numba kernel modules and the package's
    ``__init__.py``) or ``"c"`` (a C99 header and source per table), or a
    :class:`Target`.  ``progress(index, total, table, seconds, cached)`` is
    called after each table, in the order they finish.  With a ``cache``
    (:class:`~pspb_codegen.compiler.build_cache.BuildCache`), a table whose files are
    in it is not derived again, and the others are stored in it.  ``jobs``
    > 1 derives the tables the cache lacks in that many forked processes
    (:func:`compile_tables`).  Nothing is written to the output folder; a
    failure here leaves it untouched.  The result does not depend on ``jobs``
    or on the cache (tested).  ``rebuild(table)`` (``rebuild(None)`` for the
    folder's files) is the command the banners give, ``None`` for the
    built-in tables' default.  ``say`` and ``announce_after``: the progress
    inside a table as it is derived (:func:`compile_table`).  ``leg``: whether
    the build holds the leg model's files (:func:`compile_leg`, from the
    cache like a table's); by default the built-in build does (built-in
    tables only, default banners: ``build`` and ``build --out DIR`` without
    TOML files) and a user-table build does not
    (:func:`~pspb_codegen.compiler.build_cache.builds_leg`).
    """
    chosen = resolve_target(target)
    tables = list(tables)
    command = rebuild or _no_command
    files = _cached(cache, cache.key(chosen.name, rebuild=command(None)) if cache else "",
                    lambda: render_package_files(chosen, command(None)))[0]
    if builds_leg(tables, rebuild, leg) and chosen.leg_files:
        files.update(_cached(cache, cache.leg_key(chosen.name) if cache else "",
                             lambda: compile_leg(chosen))[0])
    finished = 0

    def done(table: ConstraintTable, seconds: float, hit: bool) -> None:
        nonlocal finished
        finished += 1
        if progress is not None:
            progress(finished, len(tables), table, seconds, hit)

    rendered: dict[int, dict[str, str]] = {}
    missing = []
    for index, table in enumerate(tables):
        started = time.perf_counter()
        found = (cache.load(cache.key(chosen.name, table, command(table)))
                 if cache is not None else None)
        if found is None:
            missing.append(index)
            continue
        rendered[index] = dict(found)
        done(table, time.perf_counter() - started, True)
    for index, table_files, seconds in compile_tables(
            [tables[i] for i in missing], chosen, jobs, command, say, announce_after):
        index = missing[index]
        if cache is not None:
            cache.store(cache.key(chosen.name, tables[index], command(tables[index])),
                        table_files)
        rendered[index] = table_files
        done(tables[index], seconds, False)
    for index in range(len(tables)):
        files.update(rendered[index])
    return files


def compile_tables(tables: Sequence[ConstraintTable], target: Target, jobs: int = 1,
                   rebuild: Rebuild | None = None, say: Say | None = None,
                   announce_after: float = ANNOUNCE_AFTER,
                   ) -> Iterator[tuple[int, dict[str, str], float]]:
    """Compile tables for one target: ``(index in tables, files, seconds)`` as each finishes.

    The most costly tables (coupled, then by total degree) start first; with
    ``jobs`` > 1, in up to ``jobs`` processes forked from this one (they
    inherit its imported SymPy; :func:`~pspb_codegen.common.forking.run_costliest_first`,
    which falls back to this process where forking is not safe); ``say``
    then gets the progress lines of each from its process.
    """
    command = rebuild or _no_command
    tasks = [partial(compile_table, table, (target,), command(table), say, announce_after)
             for table in tables]
    costs = [table.compile_cost for table in tables]
    for index, files, seconds in run_costliest_first(tasks, costs, jobs):
        yield index, files[target.name], seconds


def _no_command(table: ConstraintTable | None) -> None:
    return None


def _cached(cache: BuildCache | None, key: str,
            make: Callable[[], dict[str, str]]) -> tuple[dict[str, str], bool]:
    """``(files, hit)``: from the cache if there, else made (and stored)."""
    found = cache.load(key) if cache is not None else None
    if found is not None:
        return dict(found), True
    files = make()
    if cache is not None:
        cache.store(key, files)
    return files, False
