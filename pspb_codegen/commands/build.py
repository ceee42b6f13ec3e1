"""``build``: compile tables into kernel modules (numba) or C99 sources."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..common import EXIT_OK, EXIT_STALE, PathError, SettingError, TableError, usable_cpus
from ..spec import ConstraintTable, presets, tables_from


def register(commands: argparse._SubParsersAction) -> None:
    """Add the ``build`` parser."""
    build = commands.add_parser(
        "build",
        help="compile tables into kernel modules",
        description="Validate tables, derive their closed forms and emit one numba kernel "
        "module per table. Without FILEs, compiles the built-in tables (the paper's "
        "Tables I-VI). All tables are checked and rendered in memory first: if any "
        "fails, nothing is written. A file whose contents would not change is left "
        "untouched, so numba's compiled cache of it stays valid.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="exit status: 0 ok; 1 with --check when files are stale or missing; "
        "2 for an invalid table or bad usage",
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
    if args.files and out.resolve() == default.resolve():
        builtin = {t.module_name: t for t in presets()}
        for t in tables:
            if t.module_name in builtin:
                preset = builtin[t.module_name].name
                raise TableError(
                    f"would overwrite the kernel of the built-in table {preset} in {out}; "
                    "rename the table or choose another folder with --out",
                    source=t.source, table=t.name)

    def progress(index: int, total: int, table: ConstraintTable, seconds: float,
                 cached: bool) -> None:
        if not args.quiet:
            done = "from the build cache" if cached else f"derived and rendered in {seconds:.2f} s"
            print(f"[{index}/{total}] {table.name}: {done}", file=sys.stderr)

    cache = None if args.no_cache else BuildCache.from_environment()
    # Every file cached: no SymPy, no Jinja2, no compiler to import.
    files = cache.build(tables, args.target) if cache is not None else None
    if files is not None:
        for index, table in enumerate(tables, 1):
            progress(index, len(tables), table, 0.0, True)
    else:
        from ..compiler import plan_build

        files = plan_build(tables, progress, target=args.target, cache=cache, jobs=jobs)
    if args.check:
        problems = stale_files(files, out)
        for name, status in problems:
            print(f"{out / name}: {status}", file=sys.stderr)
        if problems:
            target = " --target c" if args.target == "c" else ""
            print(f"{len(problems)} file(s) out of date: run `python -m pspb_codegen build"
                  f"{target}`" + (f" {' '.join(args.files)} --out {out}" if args.files else ""),
                  file=sys.stderr)
            return EXIT_STALE
        if not args.quiet:
            print(f"{out}: {len(files)} file(s) up to date", file=sys.stderr)
        return EXIT_OK
    for name, status in write_files(files, out):
        if not args.quiet:
            print(f"{out / name}: {status}", file=sys.stderr)
    return EXIT_OK


