"""C for C++ callers, hostile text in C comments, the rebuild command in banners, and how
``build`` introduces itself (``--help``, the console script, the files its docs leave)."""

from __future__ import annotations

import shlex
import shutil
import subprocess
import sys
from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest
from conftest import REPO, run_cli

import pspb_codegen
from pspb_codegen.compiler import compile_table, resolve_target
from pspb_codegen.spec import Constraint, ConstraintTable, Segment

CFLAGS = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-O2"]
CXXFLAGS = ["-std=c++11", "-Wall", "-Wextra", "-Werror", "-pedantic", "-O2"]
needs_gcc = pytest.mark.skipif(shutil.which("gcc") is None, reason="needs gcc")
needs_gxx = pytest.mark.skipif(shutil.which("g++") is None, reason="needs g++")
GOOD = """
[[table]]
name = "good"
[[table.segment]]
degree = 3
start = ["P", "V"]
end = ["P", "V"]
"""
KNOTS = [0.0, 0.12, 0.48, 0.6, 0.68, 0.92, 1.0]
POSITIONS = [10.0, 5.0, -10.0, -5.0, 10.0, 25.0, 10.0]
CALLER = """\
#include "pspb_656_1.h"
#include <cstdio>

int main() {
    const double knots[7] = {KNOTS};
    double states[7 * PSPB_656_1_STATE_COLUMNS] = {0.0};
    const double positions[7] = {POSITIONS};
    for (int i = 0; i < 7; ++i) states[i * PSPB_656_1_STATE_COLUMNS] = positions[i];
    double coeffs[6 * (PSPB_656_1_MAX_DEGREE + 1)];
    const double t[2] = {0.3, 0.75};
    double out[8], peaks[8];
    int status = pspb_656_1_coefficients(knots, 7, states, PSPB_656_1_STATE_COLUMNS,
                                         nullptr, 0, coeffs);
    status |= pspb_656_1_evaluate(coeffs, knots, 7, t, 2, out);
    status |= pspb_656_1_peaks(coeffs, knots, 7, peaks);
    std::printf("%d %.17g %.17g\\n", status, out[0], out[4]);
    return 0;
}
""".replace("KNOTS", ", ".join(map(repr, KNOTS))).replace(
    "POSITIONS", ", ".join(map(repr, POSITIONS)))


@pytest.fixture(scope="module")
def c_sources(tmp_path_factory):
    out = tmp_path_factory.mktemp("c_for_cxx") / "src"
    run_cli("build", "--target", "c", "--out", str(out), "-q", check=True)
    return out


@needs_gcc
@needs_gxx
@pytest.mark.parametrize("source_as", ["C", "C++"])
def test_a_cxx_caller_compiles_and_links_against_a_table(source_as, c_sources, tmp_path):
    caller = tmp_path / "main.cpp"
    caller.write_text(CALLER)
    source = c_sources / "pspb_656_1.c"
    obj = tmp_path / "pspb_656_1.o"
    compile_source = (["gcc", *CFLAGS, "-c", str(source)] if source_as == "C"
                      else ["g++", "-x", "c++", *CXXFLAGS, "-c", str(source)])
    subprocess.run([*compile_source, "-I", str(c_sources), "-o", str(obj)], check=True,
                   capture_output=True, text=True)
    program = tmp_path / "caller"
    linked = subprocess.run(["g++", *CXXFLAGS, "-I", str(c_sources), str(caller), str(obj),
                             "-o", str(program)], capture_output=True, text=True)
    assert linked.returncode == 0, linked.stderr
    status, at_03, at_075 = subprocess.run([str(program)], capture_output=True, text=True,
                                           check=True).stdout.split()
    k = pspb_codegen.load("656-1")
    states = np.zeros((7, k.STATE_COLUMNS))
    states[:, 0] = POSITIONS
    expected = k.trajectory(np.array(KNOTS), states, np.empty(0), np.array([0.3, 0.75]))
    assert int(status) == 0
    assert float(at_03) == pytest.approx(expected[0, 0], rel=1e-12)
    assert float(at_075) == pytest.approx(expected[1, 0], rel=1e-12)


@needs_gcc
def test_a_source_or_description_ending_in_a_trigraph_compiles_with_werror(tmp_path):
    cubic = Segment(3, (Constraint(Fraction(0), 0), Constraint(Fraction(0), 1),
                        Constraint(Fraction(1), 0), Constraint(Fraction(1), 1)))
    table = ConstraintTable("tri", (cubic,), description="what??/", source="odd??/")
    files = compile_table(table, (resolve_target("c"),))["c"]
    for name, text in files.items():
        (tmp_path / name).write_text(text)
    assert "??" not in files["pspb_tri.c"] and "??" not in files["pspb_tri.h"]
    compiled = subprocess.run(["gcc", *CFLAGS, "-c", str(tmp_path / "pspb_tri.c"), "-o",
                               str(tmp_path / "tri.o")], capture_output=True, text=True)
    assert compiled.returncode == 0, compiled.stderr


def _rebuild_command(text: str) -> str:
    # The command between the backticks of a banner's first lines.
    return " ".join(text[:400].split("`")[1].replace("\n *", " ").split())


@pytest.mark.parametrize("target", [[], ["--target", "c"]])
def test_user_table_banners_give_the_command_that_rebuilds_them(target, tmp_path):
    folder = tmp_path / "my tables"
    folder.mkdir()
    toml = folder / "t.toml"
    toml.write_text(GOOD, encoding="utf-8")
    out = tmp_path / "k"
    run_cli("build", str(toml), *target, "--out", str(out), "-q", check=True)
    file_name = "pspb_good.h" if target else "pspb_good.py"
    command = _rebuild_command((out / file_name).read_text())
    assert command == shlex.join(["python", "-m", "pspb_codegen", "build", toml.as_posix(),
                                  *target, "--out", out.as_posix()])
    # the banner's command, run as written, rebuilds exactly these bytes
    check = run_cli(*shlex.split(command)[3:], "--check")
    assert check.returncode == 0, check.stderr
    if not target:
        assert _rebuild_command((out / "__init__.py").read_text()) == (
            f"python -m pspb_codegen build TABLE.toml --out {shlex.quote(out.as_posix())}")
    # the built-in tables keep theirs
    builtin = "pspb_656_1.h" if target else "pspb_656_1.py"
    folder = REPO / "generated" / ("c" if target else "")
    expected = "python -m pspb_codegen build" + (" --target c" if target else "")
    assert _rebuild_command((folder / builtin).read_text()) == expected


def test_build_help_names_every_built_in_table_and_the_console_script():
    text = run_cli("build", "--help", check=True).stdout
    assert text.startswith("usage: python -m pspb_codegen build")
    flat = " ".join(text.split())
    for name in pspb_codegen.tables():
        assert name in flat, name
    assert "pspb-codegen build" in flat


def test_the_console_script_names_itself_in_its_usage():
    script = Path(sys.executable).with_name("pspb-codegen")
    if not script.is_file():
        pytest.skip("the console script is not installed")
    result = subprocess.run([str(script), "build", "--help"], capture_output=True, text=True,
                            check=True)
    assert result.stdout.startswith("usage: pspb-codegen build")
    wrong = subprocess.run([str(script), "build", "--jobs", "x"], capture_output=True,
                           text=True)
    assert wrong.returncode == 2 and wrong.stderr.startswith("usage: pspb-codegen build")


def test_the_embedded_example_leaves_nothing_untracked():
    if shutil.which("git") is None or not (REPO / ".git").exists():
        pytest.skip("needs the git checkout")
    for built in ("docs/embedded_example/example", "docs/embedded_example/pspb/pspb_656_1.c"):
        ignored = subprocess.run(["git", "check-ignore", "-q", built], cwd=REPO)
        assert ignored.returncode == 0, built


def test_the_build_cache_keeps_each_folders_banner(tmp_path):
    toml = tmp_path / "t.toml"
    toml.write_text(GOOD, encoding="utf-8")
    for out in (tmp_path / "one", tmp_path / "two"):  # the second may come from the cache
        run_cli("build", str(toml), "--out", str(out), "-q", check=True)
        assert _rebuild_command((out / "pspb_good.py").read_text()).endswith(
            f"--out {out.as_posix()}")
