"""Names a package offers without importing their modules until they are asked for."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from importlib import import_module
from typing import Any


def lazy_names(package: str, defined_in: Mapping[str, str]) -> Callable[[str], Any]:
    """A module ``__getattr__`` (PEP 562) for ``package``: each public name imported from the
    module of the package that defines it (``defined_in[name]``) the first time it is used.

    For packages whose modules import SymPy, Jinja2, NumPy or numba, so that importing the
    package, or a cheap name of it, does not.
    """
    def attribute(name: str) -> Any:
        if name not in defined_in:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        return getattr(import_module(f"{package}.{defined_in[name]}"), name)

    return attribute
