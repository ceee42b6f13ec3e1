"""``forking.run_forked`` and its two users (``build --jobs``, the report's figures).

Each check runs in a fresh process: this one may have started numba's thread
pool, where ``run_forked`` (rightly) refuses to fork.
"""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap

from conftest import REPO


def run_probe(code: str, *args: str) -> dict:
    result = subprocess.run([sys.executable, "-c", textwrap.dedent(code), *args],
                            capture_output=True, text=True, cwd=REPO, timeout=300)
    assert result.returncode == 0, result.stderr
    return json.loads(result.stdout.strip().splitlines()[-1])


def test_results_come_from_children_and_failures_come_back():
    report = run_probe("""
        import json, os, threading
        from pspb_codegen.common.forking import fork_is_safe, run_forked
        parent = os.getpid()
        tasks = [lambda k=k: (k * k, os.getpid()) for k in range(7)]
        done = list(run_forked(tasks, 2))
        out = {"safe": fork_is_safe(), "indices": sorted(i for i, _, _ in done),
               "values": {i: v[0] for i, v, _ in done},
               "pids": sorted({v[1] for _, v, _ in done}), "parent": parent}

        def bad():
            raise ValueError("task says no")

        class Unpicklable(Exception):
            def __reduce__(self):
                raise TypeError("no")

        def worse():
            raise Unpicklable("lambda inside")

        for name, task in (("raised", bad), ("unpicklable", worse)):
            try:
                list(run_forked([tasks[0], task, tasks[1]], 2))
                out[name] = "not raised"
            except Exception as error:
                out[name] = [type(error).__name__, str(error)]
        out["children_left"] = len(__import__("multiprocessing").active_children())
        out["serial"] = [v[1] for _, v, _ in run_forked(tasks[:3], 1)]
        print(json.dumps(out))
    """)
    assert report["safe"] is True
    assert report["indices"] == list(range(7))
    assert report["values"] == {str(k): k * k for k in range(7)}
    # two children did the work, each several tasks; none of it ran in the parent
    assert len(report["pids"]) == 2 and report["parent"] not in report["pids"]
    assert report["raised"] == ["ValueError", "task says no"]
    assert report["unpicklable"][0] == "RuntimeError"
    assert "task 1 failed in its worker process" in report["unpicklable"][1]
    assert "Unpicklable: lambda inside" in report["unpicklable"][1]
    assert report["children_left"] == 0
    assert report["serial"] == [report["parent"]] * 3  # jobs=1: here, in order


def test_no_fork_once_numbas_thread_pool_has_started():
    report = run_probe("""
        import json, os
        import numba, numpy as np
        from pspb_codegen.common.forking import fork_is_safe, run_forked

        @numba.njit(parallel=True)
        def total(x):
            s = 0.0
            for i in numba.prange(x.size):
                s += x[i]
            return s

        before = fork_is_safe()
        total(np.ones(1000))
        pids = {v for _, v, _ in run_forked([os.getpid] * 3, 2)}
        print(json.dumps({"before": before, "after": fork_is_safe(),
                          "here": pids == {os.getpid()}}))
    """)
    assert report == {"before": True, "after": False, "here": True}


def test_report_figures_drawn_in_children_are_the_serial_ones(tmp_path):
    report = run_probe("""
        import json, sys
        from pathlib import Path
        from pspb_codegen.report.figures import draw_figures
        from pspb_codegen.common.forking import fork_is_safe
        from pspb_codegen.design.planning import load_reference, resolve_tables
        from pspb_codegen.report.analysis import ReportSettings, analyse
        settings = ReportSettings(tables=("434-1", "656-c"), fit=False, files=(), kernels=None)
        analysis = analyse(settings, choices=resolve_tables(["434-1", "656-c"], [], None),
                           reference=load_reference(settings))
        out = {"safe": fork_is_safe()}
        for jobs in (1, 2):
            folder = Path(sys.argv[1]) / str(jobs)
            folder.mkdir()
            out[jobs] = {p.name: p.read_bytes().hex() for p in draw_figures(analysis, folder, jobs)}
        print(json.dumps(out))
    """, str(tmp_path))
    assert report["safe"] is True
    assert list(report["1"]) == ["position.png", "velocity.png", "acceleration.png",
                                 "jerk.png", "via_point_rmse.png"]
    assert report["1"] == report["2"]


def test_report_scores_from_workers_are_the_serial_ones():
    """analyse(jobs=2) scores the tables in forked workers; metrics.json is byte-identical."""
    report = run_probe("""
        import json
        from pspb_codegen.common.files import json_text
        from pspb_codegen.common.forking import fork_is_safe
        from pspb_codegen.design.planning import load_reference, resolve_tables
        from pspb_codegen.report.records import metrics_record
        from pspb_codegen.report.analysis import ReportSettings, analyse
        names = ("434-1", "656-c", "545-2")
        settings = ReportSettings(tables=names, fit=False, files=(), kernels=None)
        reference = load_reference(settings)
        safe = fork_is_safe()
        seen = []
        texts = [json_text(metrics_record(analyse(
            settings, seen.append if jobs == 2 else None,
            choices=resolve_tables(names, [], None), reference=reference, jobs=jobs)))
            for jobs in (1, 2)]
        print(json.dumps({"safe": safe, "same": texts[0] == texts[1], "seen": seen,
                          "tables": list(json.loads(texts[1])["tables"])}))
    """)
    assert report["safe"] is True and report["same"] is True
    assert report["tables"] == ["434-1", "656-c", "545-2"]  # the settings' order
    # progress: one line per table as it finishes, counted in that order
    assert [m.rsplit(" ", 1)[1] for m in report["seen"]] == ["(1/3)", "(2/3)", "(3/3)"]
    assert sorted(m.split()[1] for m in report["seen"]) == ["434-1", "545-2", "656-c"]
