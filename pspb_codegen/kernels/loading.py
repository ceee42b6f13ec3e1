"""Stage 4 of the pipeline: importing generated kernel modules.

numba's ``cache=True`` keys its on-disk cache to the file that defines a
function and to the module's name, so every generated module must always be
imported from the same file under the same name.  :func:`load` guarantees
that: the default folder is the package ``pspb_codegen.generated``; any other
folder gets a module name derived from its resolved path.

Each generated module is self-contained (its kernels call only functions
defined in the same file), so when ``build`` rewrites the file, numba sees the
new modification time and recompiles everything that depends on it.  And
:func:`load` sees it too: a file rebuilt since this process imported it is
imported again, under the same name, as a new module (a notebook that runs
``build`` again gets the new kernels; the old module keeps its own).
"""

from __future__ import annotations

import contextlib
import hashlib
import importlib
import importlib.machinery
import importlib.util
import sys
from pathlib import Path
from types import ModuleType

from ..common import UserError
from ..spec import ConstraintTable, check_name, module_name

GENERATED_PACKAGE = "pspb_codegen.generated"
#: Module name -> the (inode, mtime in ns, size) of the file load() imported it from.
_IMPORTED: dict[str, tuple[int, int, int]] = {}


class KernelNotBuiltError(UserError, LookupError):
    """The kernel module of a table has not been generated (yet)."""


def default_directory() -> Path:
    """Folder of the package ``pspb_codegen.generated`` (``generated/`` in the repo)."""
    spec = importlib.util.find_spec(GENERATED_PACKAGE)
    if spec is None or not spec.submodule_search_locations:
        raise KernelNotBuiltError(
            f"the package {GENERATED_PACKAGE} is missing: is pspb_codegen installed?"
        )
    return Path(next(iter(spec.submodule_search_locations)))


def installed_directory() -> bool:
    """Whether the default kernel folder lies inside an installed (non-editable) package.

    In a source checkout (editable install) the folder is the repository's
    ``generated/``, beside the package; a wheel puts it inside the package,
    ``site-packages/pspb_codegen/generated``.  ``build`` does not write there
    by default: a reinstall would delete the kernels, and the folder may
    belong to another user or to the system.
    """
    folder = default_directory().resolve()
    package = Path(__file__).resolve().parents[1]  # pspb_codegen/, above kernels/
    return folder.is_relative_to(package)


def module_name_for(name: str) -> str:
    """Generated module name of a table name (``656-1`` -> ``pspb_656_1``)."""
    check_name(name)
    return module_name(name)


def load(name: str, directory: str | Path | None = None) -> ModuleType:
    """Return the kernel module of a table.

    Parameters
    ----------
    name : str
        Table name, e.g. ``"656-1"``.
    directory : str or Path, optional
        Folder the table was built into (``build --out DIR``).  By default,
        the package ``pspb_codegen.generated``, which holds the presets.

    Returns
    -------
    module
        With the Python entry points ``coefficients``, ``evaluate``,
        ``trajectory``, ``evaluate_batch``, ``evaluate_batch_sum``, ``peaks``,
        ``segment_peaks`` and their ``*_into`` variants, the same names as njit
        functions in ``njit_kernels`` (see ``docs/kernels.md``) and the
        table's metadata constants.

    Raises
    ------
    KernelNotBuiltError
        If the folder holds no module for that table.

    Notes
    -----
    The same module is returned while its file is unchanged.  A file that
    ``build`` rewrote since (another inode, modification time or size) is
    imported again, from its source, under the same module name: numba's
    cache, keyed to that name and the file's time and size, then compiles or
    loads the new kernels.  A module object you kept keeps its old kernels.
    """
    module_name = module_name_for(name)
    folder = default_directory() if directory is None else Path(directory).resolve()
    path = folder / f"{module_name}.py"
    if not path.is_file():
        hint = "" if directory is None else f" TABLES.toml --out {folder}"
        raise KernelNotBuiltError(
            f"no kernel module for table {name!r} in {folder} (expected {path.name}); "
            f"run `python -m pspb_codegen build{hint}`"
        )
    if directory is None:
        package = importlib.import_module(GENERATED_PACKAGE)
        module = _import_file(path, f"{GENERATED_PACKAGE}.{module_name}")
        setattr(package, module_name, module)  # as the import system does for a submodule
    else:
        module = _import_file(path, _stable_name(folder, module_name))
    if getattr(module, "TABLE_NAME", None) != name:
        raise KernelNotBuiltError(
            f"{path} holds table {getattr(module, 'TABLE_NAME', None)!r}, not {name!r}"
        )
    return module


#: The leg model's module in a kernel folder (``build`` writes it with the built-in tables).
LEG_MODULE = "leg_model"


def load_leg(directory: str | Path | None = None) -> ModuleType:
    """Return the leg model's kernel module (``leg_model.py``, docs/leg_model.md).

    Parameters
    ----------
    directory : str or Path, optional
        A folder built with ``build --out DIR`` (without TOML files: only the
        built-in build writes the leg model).  By default, the package
        ``pspb_codegen.generated``.

    Returns
    -------
    module
        With ``leg_inverse_dynamics``, ``leg_forward_dynamics`` and their
        ``*_batch`` twins, ``njit_kernels`` and the constants ``PARAMETERS``,
        ``BASE_FIELDS``, ``LOAD_FIELDS``.

    Raises
    ------
    KernelNotBuiltError
        If the folder holds no leg model, or a file that is not one.

    Notes
    -----
    The same stale-file rule as :func:`load`: a file rebuilt since this
    process imported it is imported again, under the same name.
    """
    if directory is None:
        # The package's folder without find_spec once it is imported: the
        # dynamics call this per batch, and find_spec costs tens of microseconds.
        package = sys.modules.get(GENERATED_PACKAGE)
        folder = (Path(next(iter(package.__path__))) if package is not None
                  else default_directory())
    else:
        folder = Path(directory).resolve()
    path = folder / f"{LEG_MODULE}.py"
    if not path.is_file():
        hint = "" if directory is None else f" --out {folder}"
        raise KernelNotBuiltError(f"no leg model in {folder} (expected {path.name}); run "
                                  f"`python -m pspb_codegen build{hint}` (without TOML files)")
    if directory is None:
        package = importlib.import_module(GENERATED_PACKAGE)
        module = _import_file(path, f"{GENERATED_PACKAGE}.{LEG_MODULE}")
        setattr(package, LEG_MODULE, module)
    else:
        module = _import_file(path, _stable_name(folder, LEG_MODULE))
    if getattr(module, "MODEL_NAME", None) != "leg":
        raise KernelNotBuiltError(f"{path} is not a leg model kernel module")
    return module


def load_table(table: ConstraintTable, directory: str | Path | None = None) -> ModuleType:
    """:func:`load` the kernel of a user table, checked against the table.

    Raises
    ------
    KernelNotBuiltError
        If ``directory`` (default: the package's ``generated/``) holds no
        kernel of the table, or one built from another version of it (other
        degrees or constraints); the message gives the ``build`` command that
        makes it.
    """
    if directory is not None:
        build = f"`python -m pspb_codegen build {table.source} --out {Path(directory).as_posix()}`"
    elif installed_directory():
        build = f"`python -m pspb_codegen build {table.source} --out DIR` with --kernels DIR"
    else:
        build = f"`python -m pspb_codegen build {table.source}`"
    folder = default_directory() if directory is None else Path(directory)
    if not (folder / f"{table.module_name}.py").is_file():
        where = (f"--kernels {Path(directory).as_posix()}" if directory is not None
                 else f"the package's kernel folder {folder} (no --kernels given)")
        raise KernelNotBuiltError(f"{table.source}: table {table.name}: no kernel in {where}; "
                                  f"{build} makes it")
    kernel = load(table.name, directory)
    layout = (tuple(s.degree for s in table.segments),
              tuple(tuple(c.label() for c in s.constraints) for s in table.segments))
    if (getattr(kernel, "SEGMENT_DEGREES", None), getattr(kernel, "CONSTRAINTS", None)) != layout:
        raise KernelNotBuiltError(f"{kernel.__file__}: built from another version of table "
                                  f"{table.name} than the one in {table.source}; rebuild it "
                                  f"with {build}")
    return kernel


def _stable_name(folder: Path, module_name: str) -> str:
    digest = hashlib.sha256(str(folder).encode("utf-8")).hexdigest()[:12]
    return f"_pspb_kernels_{digest}_{module_name}"


def _import_file(path: Path, qualified: str) -> ModuleType:
    """The module of ``path`` under the name ``qualified``: imported once per version of the file.

    A module this function imported from the same file (inode, modification
    time in ns, size) is returned as it is; any other, or none, is replaced by
    a new import.  A re-import compiles the current source rather than trust
    the ``.pyc``, whose check (whole seconds and size) misses a rebuild of the
    same size within a second, and removes that ``.pyc`` for the next process.
    """
    stat = path.stat()
    stamp = (stat.st_ino, stat.st_mtime_ns, stat.st_size)
    existing = sys.modules.get(qualified)
    if existing is not None and _IMPORTED.get(qualified) == stamp:
        return existing
    again = existing is not None or qualified in _IMPORTED
    loader = (_SourceLoader if again else importlib.machinery.SourceFileLoader)(
        qualified, str(path))
    spec = importlib.util.spec_from_file_location(qualified, path, loader=loader)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[qualified] = module
    try:
        spec.loader.exec_module(module)
    except BaseException:
        if existing is None:
            del sys.modules[qualified]
        else:
            sys.modules[qualified] = existing
        raise
    _IMPORTED[qualified] = stamp
    return module


class _SourceLoader(importlib.machinery.SourceFileLoader):
    """Compiles the file's current source, never its cached bytecode."""

    def get_code(self, fullname: str):
        """The code object of the source as it is now (importlib's loader protocol)."""
        path = self.get_filename(fullname)
        # A stale .pyc would fool the next process too; it may not be ours to remove.
        with contextlib.suppress(NotImplementedError, OSError):
            Path(importlib.util.cache_from_source(path)).unlink(missing_ok=True)
        return self.source_to_code(self.get_data(path), path)
