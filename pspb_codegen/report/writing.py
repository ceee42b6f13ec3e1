"""The reproduction report: every table against a real hip reference.

The report comes in parts, one job each:

* :mod:`pspb_codegen.design.planning` plans each table on the stride (:class:`~.planning.Plan`);
* :mod:`pspb_codegen.report.analysis` scores the plans (:func:`~.report_analysis.analyse`
  returns a typed :class:`~.report_analysis.Analysis`);
* :mod:`pspb_codegen.report.prose` renders the analysis as ``report.md``,
  :mod:`pspb_codegen.report.figures` draws it, :mod:`pspb_codegen.report.records` turns it into
  ``metrics.json``;
* :func:`write_report`, here, writes the files.
"""

from __future__ import annotations

from pathlib import Path

from ..common import ensure_dir, json_text, write_atomically
from .analysis import Analysis
from .figures import draw_figures
from .prose import render_markdown
from .records import metrics_record


def write_report(analysis: Analysis, out: Path, jobs: int = 1) -> list[Path]:
    """Write ``report.md``, ``metrics.json`` and the PNG figures into ``out``.

    ``jobs`` > 1 draws the figures in that many forked processes.
    """
    ensure_dir(out)
    figures = draw_figures(analysis, out, jobs)
    written = [*figures]
    for name, text in (("metrics.json", json_text(metrics_record(analysis))),
                       ("report.md", render_markdown(analysis, [f.name for f in figures]))):
        write_atomically(out / name, text.encode("utf-8"))
        written.append(out / name)
    return written
