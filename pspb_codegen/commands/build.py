"""``build``: compile tables into kernel modules (numba) or C99 sources."""

from __future__ import annotations

import argparse
import os
import shlex
import sys
from pathlib import Path

from ..common import (
    EXIT_OK,
    EXIT_STALE,
    PathError,
    SettingError,
    TableError,
    check_output_dir,
    usable_cpus,
)
from ..spec import ConstraintTable, presets, tables_from

#: The console script ``pyproject.toml`` installs (``[project.scripts]``).
SCRIPT = "pspb-codegen"
#: How generated banners and messages spell the command: the same bytes however it was run.
MODULE_COMMAND = "python -m pspb_codegen"


def program() -> str:
    """How this command line was invoked: the console script's name, or ``python -m ...``."""
    script = Path(sys.argv[0]).name.removesuffix(".exe") if sys.argv and sys.argv[0] else ""
    return SCRIPT if script == SCRIPT else MODULE_COMMAND


def register(commands: argparse._SubParsersAction) -> None:
    """Add the ``build`` parser."""
    build = commands.add_parser(
        "build",
        prog=f"{program()} build",
        help="compile tables into kernel modules",
        description="Validate tables, derive their closed forms and emit one numba kernel "
        "module per table. Without FILEs, compiles the built-in tables: the paper's "
        "Tables I-VI (434-1, 434-2, 545-1, 545-2, 656-1, 656-2) and the continuity-coupled "
        "434-c, 545-c, 656-c and cubic-c2 (`list` shows them). All tables are checked and "
        "rendered in memory first: if any fails, nothing is written. A file whose contents "
        "would not change is left untouched, so numba's compiled cache of it stays valid.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="exit status: 0 ok; 1 with --check when files are stale or missing; "
        "2 for an invalid table, an output folder that cannot be written, or bad usage\n\n"
        f"`{SCRIPT} build ...` (the console script pip installs) is the same as "
        f"`{MODULE_COMMAND} build ...`.",
    )
    build.add_argument("files", nargs="*", metavar="TABLE.toml",
                       help="TOML files of constraint tables (see docs/tables.md)")
    build.add_argument("--out", metavar="DIR", type=Path,
                       help="output folder (default: the package's generated/ folder, "
                       "generated/c/ for --target c, in a source checkout; an installed "
                       "package is not written into: give --out)")
    build.add_argument("--target", choices=("python", "c"), default="python",
                       help="python: numba kernel modules (default); c: a C99 header and "
                       "source per table, for firmware (docs/embedded.md)")
    build.add_argument("--check", action="store_true",
                       help="build in memory only; exit 1 and name each file of DIR that "
                       "is stale or missing")
    build.add_argument("--no-cache", action="store_true",
                       help="derive every table again instead of reusing the build cache "
                       "($XDG_CACHE_HOME/pspb_codegen, default ~/.cache/pspb_codegen; "
                       "PSPB_CODEGEN_CACHE=off does the same)")
    build.add_argument("--jobs", type=int, default=None, metavar="N",
                       help="derive up to N tables at once in forked processes (default: "
                       "the CPUs this process may use; 1: one after the other)")
    build.add_argument("-v", "--verbose", action="store_true",
                       help="name every step of every table (derivation per segment, joint "
                       "solve, common subexpressions, rendering) as it starts; by default "
                       "only the steps of a table once one of them runs for 2 s")
    build.add_argument("-q", "--quiet", action="store_true", help="print errors only")
    build.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    """Build (or, with --check, compare) every table; return the exit status."""
    from ..compiler import BuildCache, stale_files, write_files
    from ..kernels import default_directory, installed_directory

    jobs = args.jobs if args.jobs is not None else usable_cpus()
    if jobs < 1:
        raise SettingError(f"--jobs must be a positive integer, got {args.jobs}")
    tables = tables_from(args.files)
    default = default_directory() / ("c" if args.target == "c" else "")
    out = args.out if args.out is not None else default
    if args.out is None and not args.check and installed_directory():
        what = "your tables' kernels" if args.files else "rebuilt kernels"
        load_hint = " then load(name, DIR) in Python or --kernels DIR" if args.files else ""
        raise PathError(
            f"pspb_codegen is installed (not a source checkout): {what} do not go into the "
            f"package ({default}), which a reinstall replaces; choose a folder with --out DIR,"
            f"{load_hint} (docs/kernels.md, 'Where kernels go')")
    if args.files:
        _refuse_builtin_names(tables, out, out.resolve() == default.resolve())
    _check_out(out, args.out is not None, args.check)
    option = "--out" if args.out is not None else "the output folder"
    if not args.check:
        _check_planned_files(_file_names(tables, args.target, not args.files), out, option)
    rebuild = _rebuild_commands(args) if args.files else None

    def progress(index: int, total: int, table: ConstraintTable, seconds: float,
                 cached: bool) -> None:
        if not args.quiet:
            done = "from the build cache" if cached else f"derived and rendered in {seconds:.2f} s"
            _say(f"[{index}/{total}] {table.name}: {done}", indent="")

    cache = None if args.no_cache else BuildCache.from_environment()
    # Every file cached: no SymPy, no Jinja2, no compiler to import.
    files = cache.build(tables, args.target, rebuild) if cache is not None else None
    if files is not None:
        for index, table in enumerate(tables, 1):
            progress(index, len(tables), table, 0.0, True)
    else:
        from ..compiler import plan_build

        files = plan_build(tables, progress, target=args.target, cache=cache, jobs=jobs,
                           rebuild=rebuild, say=None if args.quiet else _say,
                           announce_after=0.0 if args.verbose else 2.0)
    if args.check:
        problems = stale_files(files, out)
        for name, status in problems:
            print(f"{out / name}: {status}", file=sys.stderr)
        if problems:
            target = " --target c" if args.target == "c" else ""
            mine = f" {' '.join(args.files)}{target} --out {out}" if args.files else target
            print(f"{len(problems)} file(s) out of date: run `{program()} build{mine}`",
                  file=sys.stderr)
            return EXIT_STALE
        if not args.quiet:
            print(f"{out}: {len(files)} file(s) up to date", file=sys.stderr)
        return EXIT_OK
    _check_planned_files(files, out, option)  # the names as planned, should they differ
    for name, status in write_files(files, out):
        if not args.quiet:
            print(f"{out / name}: {status}", file=sys.stderr)
    return EXIT_OK


def _say(line: str, indent: str = "  ") -> None:
    # A table's progress, from whichever process derives it: one write per line,
    # flushed, so that the lines of the workers and of this process do not interleave.
    sys.stderr.write(f"{indent}{line}\n")
    sys.stderr.flush()


def _refuse_builtin_names(tables: list[ConstraintTable], out: Path, into_default: bool) -> None:
    """A user table named like a built-in one: refused at build, not when it is used.

    ``report``, ``simulate``, ``fit`` and ``limits`` refuse such a ``--file``
    table; in the default folder it would overwrite the built-in kernel.  A
    table that *is* the built-in one (its own preset file) may go elsewhere.
    """
    builtin = {t.module_name: t for t in presets()}
    for t in tables:
        preset = builtin.get(t.module_name)
        if preset is None:
            continue
        if into_default:
            raise TableError(
                f"would overwrite the kernel of the built-in table {preset.name} in {out}; "
                "rename the table", source=t.source, table=t.name)
        if t != preset:
            raise TableError(
                f"has the module name {t.module_name} of the built-in table {preset.name}, "
                "which report, simulate, fit and limits would take for it; rename the table",
                source=t.source, table=t.name)


def _check_out(out: Path, given: bool, check: bool) -> None:
    """Refuse an output folder that cannot be used, before anything is derived.

    A file, a path below a file (also for ``--check``, which only reads), or a
    folder that cannot be written: read-only, or on a read-only file system
    (``os.access`` asks the kernel, which knows both, even for root).
    """
    option = "--out" if given else "the default output folder"
    hint = "" if given else "; choose another folder with --out DIR"
    try:
        check_output_dir(out, option=option)
    except PathError as error:
        if "not writable" not in str(error):
            raise PathError(f"{error}{hint}") from None
        if check:
            return  # --check writes nothing
        existing = _first_existing(out.absolute())
        if _read_only_file_system(existing):
            raise PathError(f"{option} {out}: {existing} is on a read-only file system"
                            f"{hint}") from None
        raise PathError(f"{error}{hint}") from None


def _first_existing(path: Path) -> Path:
    while not path.exists() and path != path.parent:
        path = path.parent
    return path


def _read_only_file_system(path: Path) -> bool:
    try:
        return bool(os.statvfs(path).f_flag & os.ST_RDONLY)
    except (AttributeError, OSError):  # no statvfs: os.access has spoken
        return False


def _file_names(tables: list[ConstraintTable], target: str, leg_model: bool) -> list[str]:
    """The files a build will write, known before anything is derived (the targets' names)."""
    leg = [] if not leg_model else ["leg_model.h", "leg_model.c"] if target == "c" \
        else ["leg_model.py"]
    if target == "c":
        return [f"pspb_{t.identifier}.{suffix}" for t in tables for suffix in ("h", "c")] + leg
    return ["__init__.py", *(f"{t.module_name}.py" for t in tables), *leg]


def _check_planned_files(files, out: Path, option: str) -> None:
    """Refuse, before writing any, a planned file whose name a folder (or else) holds."""
    for name in sorted(files):
        path = out / name
        if path.exists() and not path.is_file():
            raise PathError(f"{option} {out}: {path} exists and is not a file; move it away")


def _rebuild_commands(args: argparse.Namespace):
    """The rebuild command of each user table's banners (and of the folder's files).

    ``python -m pspb_codegen build TABLE.toml [--target c] [--out DIR]``, with
    the table's own file and the folder as given: the same bytes for the same
    command line, however it was invoked.
    """
    target = " --target c" if args.target == "c" else ""
    out = f" --out {shlex.quote(args.out.as_posix())}" if args.out is not None else ""

    def command(table: ConstraintTable | None) -> str:
        source = "TABLE.toml" if table is None else shlex.quote(table.source)
        return f"{MODULE_COMMAND} build {source}{target}{out}"

    return command
