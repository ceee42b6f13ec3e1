"""The package's layout is its architecture: a folder per stage, import contracts that hold
and that fail on a planted reversed import (import-linter, configured in pyproject.toml)."""

from __future__ import annotations

import importlib
import os
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import grimp
import pytest
from conftest import REPO

import pspb_codegen

PACKAGE = REPO / "pspb_codegen"
#: The stages and concerns, one folder each (docs/architecture.md).
SUBPACKAGES = ("bench", "commands", "common", "compiler", "design", "dynamics", "gait", "lab",
               "kernels", "recordings", "report", "spec")
TOP_LEVEL = {"__init__.py", "__main__.py", "cli.py"}


def lint_imports(root: Path) -> subprocess.CompletedProcess:
    """``lint-imports`` on the package below ``root``, with the contracts of its pyproject.toml."""
    script = Path(sys.executable).with_name("lint-imports")
    command = [str(script)] if script.exists() else [shutil.which("lint-imports") or "lint-imports"]
    return subprocess.run([*command, "--no-cache", "--config", str(root / "pyproject.toml")],
                          cwd=root, capture_output=True, text=True, timeout=300,
                          env={**os.environ, "PYTHONPATH": str(root), "COLUMNS": "500"})


def broken_contracts(output: str) -> list[str]:
    """The names of the contracts ``lint-imports`` reports broken."""
    return [line.removesuffix("BROKEN").strip() for line in output.splitlines()
            if line.endswith("BROKEN")]


def test_the_import_contracts_hold():
    result = lint_imports(REPO)
    assert result.returncode == 0, result.stdout + result.stderr
    assert "0 broken" in result.stdout


#: (file, text appended to it, the contract it breaks, the import named in the report)
PLANTS = {
    "reversed layers": ("spec/model.py", "from ..report import analyse\n",
                        "Layers", "pspb_codegen.spec.model -> pspb_codegen.report"),
    "compiler imports design": ("compiler/derive.py", "from ..design import fit\n",
                                "Layers", "pspb_codegen.compiler.derive -> pspb_codegen.design"),
    "lazy reversed import": ("kernels/loading.py",
                             "\n\ndef _planted():\n    from ..gait import Stride\n"
                             "    return Stride\n",
                             "Layers", "pspb_codegen.kernels.loading -> pspb_codegen.gait"),
    "siblings of one layer": ("gait/metrics.py", "from ..dynamics import HipModel\n",
                              "Layers", "pspb_codegen.gait.metrics -> pspb_codegen.dynamics"),
    "private module": ("design/planning.py", "from ..kernels.loading import load_table\n",
                       "kernels/ is used from outside only through its public names",
                       "pspb_codegen.design.planning -> pspb_codegen.kernels.loading"),
    "top-level package": ("report/prose.py", "import pspb_codegen\n",
                          "No module imports the top-level package",
                          "pspb_codegen.report.prose -> pspb_codegen"),
    "cycle": ("design/limits.py", "from .fitting import fit\n",
              "No import cycles inside a package", ".limits -> .fitting"),
    "drawing outside report": ("dynamics/hip.py", "import matplotlib\n",
                               "Only report/ draws", "pspb_codegen.dynamics.hip -> matplotlib"),
    "numerics in the spec": ("spec/continuity.py", "import numpy\n",
                             "Tables and the shared helpers are cheap",
                             "pspb_codegen.spec.continuity -> numpy"),
}


@pytest.fixture(scope="module")
def package_copy(tmp_path_factory) -> Path:
    """A copy of the package and its contracts, to plant imports into."""
    root = tmp_path_factory.mktemp("contracts")
    shutil.copytree(PACKAGE, root / "pspb_codegen", ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copy(REPO / "pyproject.toml", root)
    return root


@pytest.mark.parametrize("plant", PLANTS)
def test_a_planted_import_breaks_its_contract(plant, package_copy):
    file, text, contract, culprit = PLANTS[plant]
    path = package_copy / "pspb_codegen" / file
    original = path.read_text(encoding="utf-8")
    path.write_text(original + text, encoding="utf-8")
    try:
        result = lint_imports(package_copy)
    finally:
        path.write_text(original, encoding="utf-8")
    assert result.returncode == 1, result.stdout + result.stderr
    broken = broken_contracts(result.stdout)
    assert len(broken) >= 1 and all(b for b in broken)
    assert any(b.startswith(contract) for b in broken), broken
    assert culprit in result.stdout, result.stdout


def test_every_module_lives_in_a_subpackage():
    assert {p.name for p in PACKAGE.glob("*.py")} == TOP_LEVEL
    folders = {p.name for p in PACKAGE.iterdir() if p.is_dir() and p.name != "__pycache__"}
    assert folders == set(SUBPACKAGES)


def test_no_module_is_over_400_lines():
    long = {str(p.relative_to(REPO)): n for p in PACKAGE.rglob("*.py")
            if (n := len(p.read_text(encoding="utf-8").splitlines())) > 400}
    assert long == {}


def test_every_package_folder_is_shipped():
    """pyproject.toml lists its packages: a folder it forgets would be missing from the wheel."""
    listed = set(tomllib.loads((REPO / "pyproject.toml").read_text("utf-8"))
                 ["tool"]["setuptools"]["packages"])
    found = {".".join(p.parent.relative_to(REPO).parts) for p in PACKAGE.rglob("__init__.py")}
    assert found <= listed
    assert listed - found == {"pspb_codegen.templates", "pspb_codegen.generated"}


@pytest.mark.parametrize("name", SUBPACKAGES)
def test_each_subpackage_says_what_comes_in_and_goes_out(name):
    package = importlib.import_module(f"pspb_codegen.{name}")
    doc = package.__doc__ or ""
    for heading in ("Role\n", "In\n", "Out\n", "Where new things go\n"):
        assert heading in doc, (name, heading)
    if name != "commands":
        assert len(set(package.__all__)) == len(package.__all__)
        assert [n for n in package.__all__ if not hasattr(package, n)] == []


def test_the_public_api_is_unchanged():
    # The names of the package before it was split into subpackages (issue 25), and
    # read_recording (issue 26).
    assert sorted(pspb_codegen.__all__) == [
        "Constraint", "ConstraintTable", "KernelNotBuiltError", "PathError", "Segment",
        "SettingError", "TableError", "UserError", "__version__", "fit", "limits", "load",
        "parse_tables", "read_recording", "read_table_file", "table", "tables", "to_ppoly"]
    assert [n for n in pspb_codegen.__all__ if not hasattr(pspb_codegen, n)] == []


def test_importing_the_package_stays_cheap():
    code = ("import sys, pspb_codegen; pspb_codegen.load; pspb_codegen.to_ppoly; "
            "print(sorted(m for m in ('numpy', 'sympy', 'numba', 'jinja2', 'scipy') "
            "if m in sys.modules))")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                            check=True, cwd=REPO)
    assert result.stdout.strip() == "[]"


def test_targets_import_nothing_of_the_package_but_render():
    graph = grimp.build_graph("pspb_codegen", cache_dir=None)
    for target in ("numba", "c"):
        module = f"pspb_codegen.compiler.targets.{target}"
        imported = graph.find_modules_directly_imported_by(module)
        assert {m for m in imported if m.startswith("pspb_codegen")} == {
            "pspb_codegen.compiler.render"}
    render = (PACKAGE / "compiler" / "render.py").read_text(encoding="utf-8")
    assert "derive_coefficients" not in render
