"""The command line: build, --check, list, show, errors, determinism, rebuilds."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
from conftest import REPO, numba_index_files, run_cli

GOOD = """
[[table]]
name = "good"
description = "a fine table"
[[table.segment]]
degree = 3
start = ["P", "V"]
end = ["P", "V"]
"""

BAD_SECOND_TABLE = GOOD + """
[[table]]
name = "broken"
[[table.segment]]
degree = 1
start = ["P"]
end = ["P"]
[[table.segment]]
degree = 4
start = ["P", "V"]
end = ["P", "V"]
"""


def write(folder: Path, name: str, text: str) -> Path:
    path = folder / name
    path.write_text(textwrap.dedent(text), encoding="utf-8")
    return path


def snapshot(folder: Path) -> dict[str, tuple[bytes, int]]:
    return {p.name: (p.read_bytes(), p.stat().st_mtime_ns) for p in sorted(folder.iterdir())
            if p.is_file()}


def test_invalid_table_exits_2_names_it_and_writes_nothing(tmp_path):
    toml = write(tmp_path, "tables.toml", BAD_SECOND_TABLE)
    out = tmp_path / "out"
    result = run_cli("build", str(toml), "--out", str(out))
    assert result.returncode == 2
    assert "Traceback" not in result.stderr
    assert (f"{toml.as_posix()}: table broken: segment 2: a degree-4 polynomial needs 5 "
            "constraints, the table gives 4") in result.stderr
    assert not out.exists(), "nothing may be written, not even the folder"


def test_invalid_table_leaves_an_existing_output_folder_untouched(tmp_path):
    toml = write(tmp_path, "tables.toml", GOOD)
    out = tmp_path / "out"
    run_cli("build", str(toml), "--out", str(out), check=True)
    before = snapshot(out)
    write(tmp_path, "tables.toml", GOOD.replace('end = ["P", "V"]', 'end = ["P", "P"]'))
    result = run_cli("build", str(toml), "--out", str(out))
    assert result.returncode == 2
    assert "table good: segment 1: duplicate constraint end P" in result.stderr
    assert snapshot(out) == before


def test_one_bad_file_among_several_writes_nothing(tmp_path):
    good = write(tmp_path, "good.toml", GOOD)
    bad = write(tmp_path, "bad.toml", '[[table]]\nname = "x"\n[[table.segment]]\ndegree =\n')
    out = tmp_path / "out"
    result = run_cli("build", str(good), str(bad), "--out", str(out))
    assert result.returncode == 2
    assert f"{bad.as_posix()}: TOML syntax error" in result.stderr and "line 4" in result.stderr
    assert not out.exists()


def test_tables_with_the_same_name_in_two_files_are_rejected(tmp_path):
    first = write(tmp_path, "a.toml", GOOD)
    second = write(tmp_path, "b.toml", GOOD)
    result = run_cli("build", str(first), str(second), "--out", str(tmp_path / "out"))
    assert result.returncode == 2
    assert f"{second.as_posix()}: table good: duplicate table name (also defined in " \
        f"{first.as_posix()})" in result.stderr


def test_unreadable_file_is_an_error_not_a_traceback(tmp_path):
    result = run_cli("build", str(tmp_path / "nope.toml"), "--out", str(tmp_path / "out"))
    assert result.returncode == 2
    assert "nope.toml: cannot read the file" in result.stderr
    assert "Traceback" not in result.stderr


def test_user_table_may_not_overwrite_a_preset_kernel(tmp_path):
    toml = write(tmp_path, "t.toml", GOOD.replace('"good"', '"656-1"'))
    before = (REPO / "generated" / "pspb_656_1.py").read_bytes()
    result = run_cli("build", str(toml))
    assert result.returncode == 2
    assert "would overwrite the kernel of the built-in table 656-1" in result.stderr
    assert (REPO / "generated" / "pspb_656_1.py").read_bytes() == before


def test_check_reports_stale_and_missing_files(tmp_path):
    toml = write(tmp_path, "tables.toml", GOOD)
    out = tmp_path / "out"
    assert run_cli("build", str(toml), "--out", str(out), "--check").returncode == 1
    run_cli("build", str(toml), "--out", str(out), check=True)
    ok = run_cli("build", str(toml), "--out", str(out), "--check")
    assert ok.returncode == 0, ok.stderr
    module = out / "pspb_good.py"
    original = module.read_text()
    planted = original.replace("h = 1.0 /", "h = 2.0 /")
    assert planted != original
    module.write_text(planted)
    stale = run_cli("build", str(toml), "--out", str(out), "--check")
    assert stale.returncode == 1
    assert f"{module}: stale" in stale.stderr
    module.unlink()
    missing = run_cli("build", str(toml), "--out", str(out), "--check")
    assert missing.returncode == 1 and f"{module}: missing" in missing.stderr
    assert not module.exists(), "--check must not write"


def test_check_says_when_another_sympy_wrote_the_files(tmp_path):
    """The header records SymPy's version; --check names it when it differs."""
    import sympy

    toml = write(tmp_path, "tables.toml", GOOD)
    out = tmp_path / "out"
    run_cli("build", str(toml), "--out", str(out), check=True)
    module = out / "pspb_good.py"
    original = module.read_text()
    recorded = f"# sympy: {sympy.__version__}\n"
    assert recorded in original
    module.write_text(original.replace(recorded, "# sympy: 0.0.1\n"))
    header_only = run_cli("build", str(toml), "--out", str(out), "--check")
    assert header_only.returncode == 1
    versions = f"generated with SymPy 0.0.1, this is SymPy {sympy.__version__}"
    assert f"{module}: stale: only the recorded SymPy version differs ({versions})" \
        in header_only.stderr
    module.write_text(original.replace(recorded, "# sympy: 0.0.1\n").replace("h = 1.0 /",
                                                                              "h = 2.0 /"))
    code_too = run_cli("build", str(toml), "--out", str(out), "--check")
    assert code_too.returncode == 1
    assert f"{module}: stale: {versions}; SymPy's common subexpressions" in code_too.stderr
    assert "the code is the same" not in code_too.stderr
    module.write_text(original.replace("h = 1.0 /", "h = 2.0 /"))
    same_sympy = run_cli("build", str(toml), "--out", str(out), "--check")
    assert f"{module}: stale\n" in same_sympy.stderr


def test_repository_generated_folder_is_up_to_date():
    result = run_cli("build", "--check")
    assert result.returncode == 0, result.stderr


def test_builds_are_byte_identical_across_hash_seeds(tmp_path, user_kernel_dir):
    toml = user_kernel_dir.parent / "user_tables.toml"
    outputs = []
    for seed in ("0", "4242"):
        # The same command in two folders: a user table's banner names its --out as given.
        folder = tmp_path / f"seed{seed}"
        folder.mkdir()
        env = {"PYTHONHASHSEED": seed, "PSPB_CODEGEN_CACHE": "off"}  # derive, don't reuse
        run_cli("build", "--out", "out", "-q", env=env, check=True, cwd=folder)
        run_cli("build", str(toml), "--out", "out", "-q", env=env, check=True, cwd=folder)
        outputs.append({p.name: p.read_bytes() for p in (folder / "out").glob("*.py")})
    assert outputs[0] == outputs[1]
    assert len(outputs[0]) == 1 + 10 + 1 + 4  # __init__, presets, leg model, user tables
    # The presets built elsewhere equal the repository's generated/ folder (its __init__.py
    # names the last build's command, here the user tables').
    for name, data in outputs[0].items():
        if name != "__init__.py" and (REPO / "generated" / name).exists():
            assert (REPO / "generated" / name).read_bytes() == data, name


def test_unchanged_files_are_not_rewritten(tmp_path):
    toml = write(tmp_path, "tables.toml", GOOD)
    out = tmp_path / "out"
    first = run_cli("build", str(toml), "--out", str(out), check=True)
    assert "pspb_good.py: written" in first.stderr
    before = snapshot(out)
    second = run_cli("build", str(toml), "--out", str(out), check=True)
    assert "pspb_good.py: unchanged" in second.stderr
    assert snapshot(out) == before  # same bytes *and* same mtime: numba's cache survives
    assert not [p for p in out.iterdir() if p.name.endswith(".tmp")]


def test_generated_header_names_generator_table_source_and_hash(tmp_path):
    import hashlib

    import sympy

    toml = write(tmp_path, "tables.toml", GOOD)
    run_cli("build", str(toml), "--out", str(tmp_path / "out"), check=True)
    text = (tmp_path / "out" / "pspb_good.py").read_text()
    lines = text.splitlines(keepends=True)
    assert lines[0].startswith("# Generated by pspb_codegen 0.1.0")
    assert lines[1] == "# table: 'good'\n"
    assert lines[2] == f"# source: {toml.as_posix()!r}\n"
    assert lines[3] == f"# sympy: {sympy.__version__}\n"
    digest = hashlib.sha256("".join(lines[5:]).encode()).hexdigest()
    assert lines[4] == f"# content-sha256: {digest}\n"
    assert "20" not in lines[0] and "time" not in "".join(lines[:5]).lower()


def test_descriptions_reach_generated_code_inert(tmp_path):
    hostile = (
        '[[table]]\nname = "hostile"\n'
        "description = \"\\\"\\\"\\\"\\nimport os\\nos.system('touch PWNED')\\n'''\\n"
        "{{ 7*7 }} {% raw %} \\\\ \\u0000 # end\"\n"
        '[[table.segment]]\ndegree = 1\nstart = ["P"]\nend = ["P"]\n'
    )
    toml = write(tmp_path, "hostile.toml", hostile)
    out = tmp_path / "out"
    run_cli("build", str(toml), "--out", str(out), check=True)
    probe = (
        "import pspb_codegen, sys\n"
        f"m = pspb_codegen.load('hostile', {str(out)!r})\n"
        "sys.stdout.write(repr(m.DESCRIPTION))\n"
    )
    result = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True,
                            cwd=tmp_path, check=True)
    description = eval(result.stdout)  # a repr we printed ourselves
    assert description == ("\"\"\"\nimport os\nos.system('touch PWNED')\n'''\n"
                           "{{ 7*7 }} {% raw %} \\ \x00 # end")
    assert not (tmp_path / "PWNED").exists()


def test_help_teaches_each_command():
    top = run_cli("--help")
    assert top.returncode == 0
    for word in ("build", "list", "show", "examples:", "docs/tables.md", "load("):
        assert word in top.stdout
    build = run_cli("build", "--help")
    assert "--check" in build.stdout and "--out" in build.stdout and "exit status" in build.stdout
    for command in ("report", "simulate"):
        text = run_cli(command, "--help").stdout
        for word in ("--file TABLE.toml", "--kernels DIR", "--units", "build TABLE.toml --out",
                     "heel strike to heel strike"):
            assert word in text, (command, word)
    simulate_help = run_cli("simulate", "--help").stdout
    assert "An option a mode does not use is refused" in simulate_help
    assert "largest stable --dt" in simulate_help
    assert "installed" in build.stdout
    assert "closed-form" in run_cli("show", "--help").stdout
    assert "constraints" in run_cli("list", "--help").stdout


def test_no_help_shows_argparse_escapes():
    # argparse %-formats option help but prints descriptions as written, so
    # a "%%" meant for one shows up doubled in the other.
    from pspb_codegen.cli import command_parsers, parser

    top = parser()
    for name, command in [("", top), *command_parsers(top).items()]:
        assert "%%" not in command.format_help(), name


def test_the_readme_commands_table_matches_the_parsers():
    # One row per command, and every option a row names is one its parser
    # takes: the table is what a newcomer reads before any --help.
    import re

    from pspb_codegen.cli import command_parsers, parser

    readme = (REPO / "README.md").read_text(encoding="utf-8")
    section = readme.split("## Commands", 1)[1].split("\n## ", 1)[0]
    rows = re.findall(r"^\| `python -m pspb_codegen (\w+)([^`]*)` \|", section, re.MULTILINE)
    parsers = command_parsers(parser())
    named = [command for command, _ in rows]
    # build has a row per target and for --check; every other command one row.
    assert sorted(set(named)) == sorted(parsers), named
    others = [c for c in named if c != "build"]
    assert len(others) == len(set(others)), named
    for command, usage in rows:
        known = {o for a in parsers[command]._actions for o in a.option_strings}
        for option in re.findall(r"--[a-z][a-z-]*", usage):
            assert option in known, (command, option)


def test_an_unknown_option_shows_the_commands_usage():
    result = run_cli("fit", "--table", "656-1", "--samples", "0")
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert lines[0].startswith("usage: python -m pspb_codegen fit ")
    assert lines[-1] == ("python -m pspb_codegen fit: error: unrecognized arguments: "
                         "--samples 0")


def test_list_shows_every_preset_layout():
    result = run_cli("list", check=True)
    for name in ("434-1", "434-2", "545-1", "545-2", "656-1", "656-2"):
        assert f"{name}  (pspb_codegen/spec/preset_tables/paper.toml)" in result.stdout
    assert "segment 1: deg 6: start P,V,A,J | end P,V,A" in result.stdout
    assert "segment 1: deg 4: start P,V | end P,V | P@1/2" in result.stdout


def test_show_prints_closed_forms_and_the_via_point_mismatch():
    result = run_cli("show", "545-1", check=True)
    assert "a0 = P_s" in result.stdout
    assert "segment 2: deg 4: start P,V,A | end P,V" in result.stdout
    assert "knot 1 (via point, segment 1 -> 2): C1" in result.stdout
    assert "mismatch: pinned only on the left: -; only on the right: A" in result.stdout
    smooth = run_cli("show", "656-1", check=True).stdout
    assert "knot 1 (via point, segment 1 -> 2): C2" in smooth
    assert "knot 3 (phase boundary, segment 3 -> 1): C3" in smooth


def test_show_unknown_table_is_an_error():
    result = run_cli("show", "nope")
    assert result.returncode == 2 and "no table 'nope'; known: 434-1" in result.stderr


def test_show_and_list_read_user_files(tmp_path):
    toml = write(tmp_path, "t.toml", GOOD)
    assert "a3 = " in run_cli("show", "good", "--file", str(toml), check=True).stdout
    assert "good  (" in run_cli("list", str(toml), check=True).stdout


def test_rebuilding_a_table_changes_what_a_fresh_process_computes(tmp_path):
    """(g) numba's cache must not serve the old kernel after a rebuild."""
    out = tmp_path / "out"
    probe = textwrap.dedent(f"""
        import numpy as np, pspb_codegen
        k = pspb_codegen.load("swap", {str(out)!r})
        states = np.array([[1.0, 5.0], [3.0, 7.0]])
        print(k.coefficients(np.array([0.0, 1.0]), states, np.empty(0))[0].tolist())
    """)

    def compute() -> str:
        return subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True,
                              check=True, cwd=tmp_path).stdout.strip()

    table = '[[table]]\nname = "swap"\n[[table.segment]]\ndegree = 1\n{}\n'
    toml = write(tmp_path, "swap.toml", table.format('start = ["P"]\nend = ["P"]'))
    run_cli("build", str(toml), "--out", str(out), check=True)
    assert compute() == "[1.0, 2.0]"
    assert compute() == "[1.0, 2.0]"  # from numba's cache this time
    assert numba_index_files(out, "pspb_swap"), "the kernel was not cached"
    write(tmp_path, "swap.toml", table.format('start = ["P", "V"]'))
    run_cli("build", str(toml), "--out", str(out), check=True)
    assert compute() == "[1.0, 5.0]"


def test_load_explains_a_missing_kernel(tmp_path):
    import pspb_codegen

    with pytest.raises(pspb_codegen.KernelNotBuiltError, match="run `python -m pspb_codegen build"):
        pspb_codegen.load("absent", tmp_path)
    with pytest.raises(ValueError, match="not allowed"):
        pspb_codegen.load("../etc", tmp_path)


def test_non_editable_install_finds_templates_and_kernels(tmp_path):
    """A wheel in a venv's site-packages: templates/, generated/ and generated/c/ ship; build
    does not write into the installed package; --check passes for both targets."""
    import sysconfig

    wheel_dir = tmp_path / "wheel"
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation",
                    "-q", "-w", str(wheel_dir), str(REPO)], check=True, capture_output=True)
    (wheel,) = wheel_dir.glob("pspb_codegen-*.whl")
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", "--system-site-packages",
                    str(venv)], check=True, capture_output=True)
    python = venv / "bin" / "python"
    site = Path(subprocess.run([str(python), "-c", "import sysconfig; print(sysconfig.get_paths()"
                                "['purelib'])"], capture_output=True, text=True,
                               check=True).stdout.strip())
    # The dependencies come from this test's environment (a plain path entry: its editable
    # pspb_codegen finder is a .pth hook there and is not run), the project from the wheel.
    (site / "deps.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    subprocess.run([sys.executable, "-m", "pip", "install", "--no-deps", "--no-build-isolation",
                    "-q", "--target", str(site), str(wheel)], check=True, capture_output=True)
    probe = textwrap.dedent("""
        import numpy as np, pspb_codegen, sys
        from pspb_codegen.compiler.driver import compile_table
        assert pspb_codegen.__file__.startswith(sys.argv[1]), pspb_codegen.__file__
        files = compile_table(pspb_codegen.table("434-2"))["python"]
        assert "def coefficients(" in files["pspb_434_2.py"]
        k = pspb_codegen.load("434-1")
        assert k.__file__.startswith(sys.argv[1]), k.__file__
        # Compiled from site-packages: the closed forms' source is read there.
        states = np.arange(21.0).reshape(7, 3)
        coeffs = k.coefficients(np.linspace(0.0, 1.0, 7), states, np.zeros(0))
        assert (coeffs[:, 0] == states[:-1, 0]).all() and np.isfinite(coeffs).all(), coeffs
        print(k.TABLE_NAME)
    """)
    env = {key: value for key, value in os.environ.items() if key != "PYTHONPATH"}

    def run(*args):
        return subprocess.run([str(python), *args], capture_output=True, text=True, env=env,
                              cwd=tmp_path, timeout=600)

    result = run("-c", probe, str(site))
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == "434-1"
    installed = site / "pspb_codegen" / "generated"
    assert sorted(p.name for p in (installed / "c").iterdir()) == sorted(
        p.name for p in (REPO / "generated" / "c").iterdir())
    before = {p: p.stat().st_mtime_ns for p in installed.rglob("*")}
    toml = write(tmp_path, "t.toml", GOOD)
    for args, what in (([], "rebuilt kernels"), ([str(toml)], "your tables' kernels")):
        refused = run("-m", "pspb_codegen", "build", *args)
        assert refused.returncode == 2, refused.stderr
        hint = " then load(name, DIR) in Python or --kernels DIR" if args else ""
        assert refused.stderr == (
            f"error: pspb_codegen is installed (not a source checkout): {what} do not go into "
            f"the package ({installed}), which a reinstall replaces; choose a folder with "
            f"--out DIR,{hint} (docs/kernels.md, 'Where kernels go')\n")
    assert {p: p.stat().st_mtime_ns for p in installed.rglob("*")} == before
    for target in ("python", "c"):
        check = run("-m", "pspb_codegen", "build", "--check", "--target", target)
        assert check.returncode == 0, check.stderr
    built = run("-m", "pspb_codegen", "build", str(toml), "--out", str(tmp_path / "k"), "-q")
    assert built.returncode == 0 and (tmp_path / "k" / "pspb_good.py").is_file(), built.stderr


def test_every_entry_point_is_cached_on_disk(tmp_path):
    """numba must be able to cache every kernel (a NumbaWarning says it cannot)."""
    toml = write(tmp_path, "t.toml", GOOD)
    out = tmp_path / "out"
    run_cli("build", str(toml), "--out", str(out), check=True)
    probe = textwrap.dedent(f"""
        import warnings, numpy as np, pspb_codegen
        from numba.core.errors import NumbaWarning
        warnings.simplefilter("error", NumbaWarning)
        k = pspb_codegen.load("good", {str(out)!r})
        knots, states, interior = np.array([0.0, 1.0]), np.ones((2, 2)), np.empty(0)
        t = np.linspace(0, 1, 5)
        c = k.coefficients(knots, states, interior)
        k.coefficients_into(knots, states, interior, c)
        k.evaluate_into(c, knots, t, k.evaluate(c, knots, t))
        k.trajectory_into(knots, states, interior, t, k.trajectory(knots, states, interior, t))
        b = (knots[None], states[None], interior[None, :0].reshape(1, 0), t)
        k.evaluate_batch_into(*b, k.evaluate_batch(*b))
        k.evaluate_batch_sum(*b)
        k.peaks(c, knots)
        k.segment_peaks_into(c, knots, k.segment_peaks(c, knots))
        k.njit_kernels.coefficients(knots, states, interior)  # an njit allocating kernel
        k.njit_kernels.evaluate_batch_into(*b, k.evaluate_batch(*b))  # checked, then parallel
        try:  # a refused input: the checked kernel behind the Python entry
            k.trajectory(knots[::-1].copy(), states, interior, t)
        except ValueError:
            pass
    """)
    subprocess.run([sys.executable, "-c", probe], check=True, capture_output=True, cwd=tmp_path)
    cached = {p.name.split(".")[1].split("-")[0] for p in numba_index_files(out, "pspb_good")}
    # The Python entry points run the screened kernels (one signature each), the checked
    # _jit_NAME_into for a refused input; the batch's, the unchecked loops over chunks.
    for name in ("_screened_coefficients_into", "_screened_evaluate_into",
                 "_screened_trajectory_into", "_screened_peaks_into",
                 "_screened_segment_peaks_into", "_jit_trajectory_into",
                 "_unchecked_evaluate_batch_chunks", "_unchecked_evaluate_batch_sum_chunks",
                 "_unchecked_evaluate_batch_into",
                 "_jit_coefficients", "_jit_coefficients_into", "_jit_evaluate_batch_into"):
        assert name in cached, (name, sorted(cached))


def test_report_time_axis_reaches_the_figures(tmp_path, monkeypatch):
    """``--time-axis percent``: the figures' x axis is the gait cycle in percent."""
    from pspb_codegen.cli import main
    from pspb_codegen.report import writing

    seen = []
    real = writing.draw_figures

    def spy(analysis, out, jobs=1, time_axis="seconds"):
        seen.append(time_axis)
        return real(analysis, out, jobs, time_axis)

    monkeypatch.setattr(writing, "draw_figures", spy)
    assert main(["report", "--tables", "656-1", "--time-axis", "percent",
                 "--out", str(tmp_path / "r")]) == 0
    assert seen == ["percent"]
    assert run_cli("report", "--time-axis", "hours").returncode == 2
