"""The build cache: a table's rendered files, reused while nothing they depend on changes.

What is cached is the *rendered text* of one table for one target (and, as
its own entry, a target's once-per-folder files).  That text is a pure
function of

- the table's canonical form: name, description and source (they are
  printed in the generated header and docstring), segments with their exact
  constraints, couplings;
- the target (``python`` or ``c``);
- the generator: its version, the SHA-256 of its modules and of every
  template (a checkout edited without a version bump must not be served old
  code);
- the SymPy and Jinja2 versions and the Python implementation;
- the rebuild command the banners give, for a user table (its TOML and
  ``--out``);

(the leg model's files, an entry per target, depend on the target and the
generator only: :meth:`BuildCache.leg_key`)

and the key is the SHA-256 of all of them, so a hit needs neither SymPy nor
Jinja2: a ``build --check`` with nothing changed never imports the compiler.
Caching the IR instead (a pickled ``ReducedTable``) would still need SymPy's
printers and the templates to render it, i.e. most of a cold build's import
time, and unpickling trusts the file.

An entry is a JSON file ``<key>.json`` holding the key again, the files and
their SHA-256.  An entry that does not parse, holds another key or fails its
checksum is ignored (a miss), and the fresh result overwrites it.  Entries
are written atomically; a cache folder that cannot be written only costs the
speed.  The folder is ``$XDG_CACHE_HOME/pspb_codegen`` (default
``~/.cache/pspb_codegen``); ``PSPB_CODEGEN_CACHE=off`` (or ``build
--no-cache``) turns the cache off.
"""

from __future__ import annotations

import hashlib
import json
import os
import sys
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from importlib import metadata, resources
from pathlib import Path

from ..common import SettingError, __version__, write_atomically
from ..spec import ConstraintTable, presets

#: Environment variable that turns the cache off (``off``) or on (``on``, the default).
CACHE_SETTING = "PSPB_CODEGEN_CACHE"
_OFF = ("off", "0", "no", "false")
_ON = ("", "on", "1", "yes", "true")
#: Layout of an entry; part of every key.
ENTRY_FORMAT = 1
#: The targets that emit the leg model (``Target.leg_files`` not empty).  Listed
#: here because a cache hit must not import the targets (they import SymPy);
#: tests/compiler/test_leg_build.py checks it against them.
LEG_TARGETS = ("python", "c")
#: Version of the leg model's entry (part of its key, beside the generator's sources).
LEG_FORMAT = 1
#: The rebuild command of a table's banners (of the folder's files for ``None``);
#: ``None``: the default, the built-in tables' ``build``.
Rebuild = Callable[[ConstraintTable | None], str | None]


def _default(table: ConstraintTable | None) -> None:
    return None


def builds_leg(tables: Iterable[ConstraintTable], rebuild: Rebuild | None = None,
               leg: bool | None = None) -> bool:
    """Whether a build holds the leg model's files.

    ``leg`` when given; by default the built-in build does (``build`` and
    ``build --out DIR`` without TOML files: built-in tables only, the
    default banners' command) and a build of user tables does not.
    """
    if leg is not None:
        return leg
    builtin = presets()
    return rebuild is None and all(t in builtin for t in tables)


def cache_directory(environ: Mapping[str, str] = os.environ) -> Path | None:
    """The cache folder the environment asks for, or ``None`` when the cache is off.

    Raises
    ------
    SettingError
        If ``PSPB_CODEGEN_CACHE`` is neither on nor off.
    """
    setting = environ.get(CACHE_SETTING, "").strip().lower()
    if setting in _OFF:
        return None
    if setting not in _ON:
        raise SettingError(f"{CACHE_SETTING}={environ[CACHE_SETTING]!r}: use 'off' to turn "
                           "the build cache off, or 'on'")
    base = environ.get("XDG_CACHE_HOME", "")
    if not os.path.isabs(base):  # the XDG spec: a relative value is ignored
        home = environ.get("HOME") or os.path.expanduser("~")
        if not os.path.isabs(home):
            return None  # no home to cache in: build without a cache
        base = os.path.join(home, ".cache")
    return Path(base) / "pspb_codegen"


def generator_fingerprint() -> dict[str, str]:
    """Everything of the generator its output depends on, besides the table and target."""
    digest = hashlib.sha256()
    # Every module of the package, in every subpackage, by its path in it (the
    # same in a checkout and an install); not the generated kernels, which a
    # wheel puts inside the package: they are the output, not the generator.
    package = Path(__file__).resolve().parents[1]
    templates = resources.files("pspb_codegen.templates")
    sources = [(f"pspb_codegen/{p.relative_to(package).as_posix()}", p.read_bytes())
               for p in package.rglob("*.py")
               if p.relative_to(package).parts[0] not in ("generated", "templates")]
    sources += [(f"templates/{t.name}", t.read_bytes()) for t in templates.iterdir()
                if t.name.endswith(".j2")]
    for name, data in sorted(sources):
        digest.update(f"{name}\0{len(data)}\0".encode())
        digest.update(data)
    return {
        "version": __version__,
        "sources": digest.hexdigest(),
        "sympy": metadata.version("sympy"),
        "jinja2": metadata.version("jinja2"),
        "python": sys.implementation.cache_tag or sys.version,
    }


def canonical_table(table: ConstraintTable) -> dict:
    """The table as plain data: everything its rendered files depend on, exactly."""
    return {
        "name": table.name,
        "description": table.description,
        "source": table.source,
        "segments": [{"degree": s.degree,
                      "constraints": [[str(c.at), c.order] for c in s.constraints]}
                     for s in table.segments],
        "couplings": [[c.knot, list(c.orders)] for c in table.couplings],
    }


def _digest(value: object) -> str:
    text = json.dumps(value, sort_keys=True, ensure_ascii=False, separators=(",", ":"),
                      allow_nan=False)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


@dataclass(frozen=True)
class BuildCache:
    """Rendered files by key, in one folder.

    Attributes
    ----------
    directory : Path
        Where the entries live (created on the first write).
    generator : dict
        :func:`generator_fingerprint`, computed once per build.
    """

    directory: Path
    generator: Mapping[str, str]

    @classmethod
    def from_environment(cls, environ: Mapping[str, str] = os.environ) -> BuildCache | None:
        """The user's cache (:func:`cache_directory`), or ``None`` when it is off."""
        directory = cache_directory(environ)
        return None if directory is None else cls(directory, generator_fingerprint())

    def key(self, target: str, table: ConstraintTable | None = None,
            rebuild: str | None = None) -> str:
        """The key of a table's files for a target (``table=None``: the folder's files).

        ``rebuild``: the command their banner gives, when not the default one.
        """
        value = {"format": ENTRY_FORMAT, "target": target, "generator": self.generator,
                 "table": None if table is None else canonical_table(table)}
        if rebuild is not None:  # the built-in tables' keys stay as they were
            value["rebuild"] = rebuild
        return _digest(value)

    def leg_key(self, target: str) -> str:
        """The key of the leg model's files for a target (they depend on nothing else)."""
        return _digest({"format": ENTRY_FORMAT, "target": target, "generator": self.generator,
                        "leg": LEG_FORMAT})

    def path(self, key: str) -> Path:
        """The entry file of a key."""
        return self.directory / f"{key}.json"

    def load(self, key: str) -> dict[str, str] | None:
        """The files stored under ``key``, or ``None`` (missing, unreadable, corrupt, foreign)."""
        try:
            entry = json.loads(self.path(key).read_bytes().decode("utf-8"))
        except (OSError, ValueError):
            return None
        if not isinstance(entry, dict) or entry.get("key") != key:
            return None
        files = entry.get("files")
        if not isinstance(files, dict) or not all(
                isinstance(k, str) and isinstance(v, str) for k, v in files.items()):
            return None
        if entry.get("sha256") != _digest(files):
            return None
        return files

    def store(self, key: str, files: Mapping[str, str]) -> bool:
        """Store ``files`` under ``key``, atomically; ``False`` if the folder cannot be written."""
        entry = {"format": ENTRY_FORMAT, "key": key, "sha256": _digest(dict(files)),
                 "files": dict(files)}
        try:
            self.directory.mkdir(parents=True, exist_ok=True)
            write_atomically(self.path(key),
                             json.dumps(entry, sort_keys=True, allow_nan=False).encode("utf-8"))
        except OSError:
            return False
        return True

    def build(self, tables: Iterable[ConstraintTable], target: str,
              rebuild: Rebuild | None = None, leg: bool | None = None) -> dict[str, str] | None:
        """Every file of a build from the cache, or ``None`` unless every entry is there.

        ``rebuild(table)`` (``rebuild(None)`` for the folder's files): the
        command the banners give, or ``None`` for the default.  ``leg``: the
        build holds the leg model's entry (by default the built-in build does:
        :func:`builds_leg`, as in :func:`~pspb_codegen.compiler.driver.plan_build`).
        """
        command = rebuild or _default
        files = self.load(self.key(target, rebuild=command(None)))
        if files is None:
            return None
        files = dict(files)
        tables = list(tables)
        if builds_leg(tables, rebuild, leg) and target in LEG_TARGETS:
            cached = self.load(self.leg_key(target))
            if cached is None:
                return None
            files.update(cached)
        for table in tables:
            cached = self.load(self.key(target, table, command(table)))
            if cached is None:
                return None
            files.update(cached)
        return files
