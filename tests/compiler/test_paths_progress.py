"""Progress while a table derives: which stage, which segment; said only when it takes long."""

from __future__ import annotations

import re
import threading
import time

from conftest import run_cli

import pspb_codegen
from pspb_codegen.compiler import Stages, compile_table, resolve_target

COUPLED = """
[[table]]
name = "c3"
[[table.segment]]
degree = 4
start = ["P", "V", "A"]
end = ["P"]
[[table.segment]]
degree = 3
start = ["P"]
end = ["P"]
[[table.segment]]
degree = 4
start = ["P"]
end = ["P", "V", "A"]
[[table.knot]]
at = 1
continuous = ["V", "A"]
[[table.knot]]
at = 2
continuous = ["V", "A"]

[[table]]
name = "plain"
[[table.segment]]
degree = 3
start = ["P", "V"]
end = ["P", "V"]
"""


def test_build_verbose_names_every_stage_and_segment_from_the_forked_workers(tmp_path):
    toml = tmp_path / "t.toml"
    toml.write_text(COUPLED, encoding="utf-8")
    result = run_cli("build", str(toml), "--out", str(tmp_path / "k"), "--no-cache",
                     "--jobs", "2", "-v")
    assert result.returncode == 0, result.stderr
    lines = result.stderr.splitlines()
    for expected in [
        "  c3: derivation: segment 1 of 3 eliminated on its own ...",
        "  c3: derivation: 4 continuity equations ...",
        "  c3: derivation: joint solve of the phase's 4 open coefficients for 10 inputs "
        "(fraction-free, over polynomials in 3 durations) ...",
        "  c3: derivation: segment 3 of 3: 5 coefficients combined per input ...",
        "  c3: common subexpressions: the coupled phase's 14 coefficients (3 segments) at "
        "once ...",
        "  c3: rendering: pspb_c3.py ...",
        "  plain: derivation: segment 1 of 1 ...",
        "  plain: common subexpressions: segment 1 of 1 ...",
    ]:
        assert expected in lines, (expected, result.stderr)
    timed = [line for line in lines if line.startswith("  c3: derivation: segment 1 of 3 ")]
    assert len(timed) == 2 and timed[1].endswith(" s")  # announced, then its time
    quiet = run_cli("build", str(toml), "--out", str(tmp_path / "k2"), "--no-cache")
    assert "derivation" not in quiet.stderr  # quick tables say nothing more by default
    loud, plain = ((tmp_path / k / "pspb_c3.py").read_text().split("\n", 1) for k in ("k", "k2"))
    assert loud[1] == plain[1]  # below the banner, whose rebuild command names its --out


def test_a_slow_step_is_announced_while_it_runs_then_every_later_one_at_once():
    said: list[tuple[float, str]] = []
    started = time.perf_counter()

    def say(line: str) -> None:
        said.append((time.perf_counter() - started, line))

    with Stages(say, "t", after=0.3, every=0.6) as stages:
        with stages.stage("quick"):
            pass
        with stages.stage("slow"):
            time.sleep(1.5)
        with stages.stage("after"):
            pass
    lines = [line for _, line in said]
    assert not any("quick" in line for line in lines)
    assert re.fullmatch(r"t: slow \(running for 0\.\d s\) \.\.\.", lines[0]), lines
    assert 0.3 <= said[0][0] < 1.5  # said while the step ran, not after it
    assert any(re.fullmatch(r"t: slow: still running after \d s", line) for line in lines)
    assert lines[-3].startswith("t: slow: 1.") and lines[-3].endswith(" s")
    assert lines[-2:] == ["t: after ...", lines[-1]] and lines[-1].startswith("t: after: 0.0")
    assert not any(t.name.startswith("pspb stages") for t in threading.enumerate())


def test_progress_does_not_change_the_files():
    table = pspb_codegen.table("545-c")
    said: list[str] = []
    targets = (resolve_target("python"), resolve_target("c"))
    loud = compile_table(table, targets, say=said.append, announce_after=0.0)
    assert compile_table(table, targets) == loud
    assert "545-c: rendering: pspb_545_c.h ..." in said
    assert sum(line.endswith(" ...") for line in said) == len(said) // 2
