"""The reproduction report: every table against a real hip reference.

The report comes in parts, one job each:

* :mod:`pspb_codegen.design.planning` plans each table on the stride (:class:`~.planning.Plan`);
* :mod:`pspb_codegen.report.analysis` scores the plans (:func:`~.report_analysis.analyse`
  returns a typed :class:`~.report_analysis.Analysis`);
* :mod:`pspb_codegen.report.prose` renders the analysis as ``report.md``,
  :mod:`pspb_codegen.report.figures` draws it, :mod:`pspb_codegen.report.records` turns it into
  ``metrics.json``;
* :func:`write_report`, here, writes the files, as one set.
"""

from __future__ import annotations

from pathlib import Path

from ..common import json_text, staged_folders, write_atomically
from .analysis import Analysis
from .figures import draw_figures
from .prose import render_markdown
from .records import metrics_record


def write_report(analysis: Analysis, out: Path, jobs: int = 1,
                 time_axis: str = "seconds") -> list[Path]:
    """Write ``report.md``, ``metrics.json`` and the PNG figures into ``out``; their paths.

    ``jobs`` > 1 draws the figures in that many forked processes; ``time_axis``
    (``"seconds"`` or ``"percent"`` of the cycle) is the figures'.  The files
    are built in a staging folder beside ``out`` and moved into it together
    (:func:`~pspb_codegen.common.staged_folders`): an interrupt or a failure
    leaves an older report in ``out`` as it was, and files of ``out`` that the
    report does not write are kept.
    """
    out = Path(out)
    with staged_folders(out) as (stage,):
        figures = draw_figures(analysis, stage, jobs, time_axis)
        names = [f.name for f in figures]
        for name, text in (("metrics.json", json_text(metrics_record(analysis))),
                           ("report.md", render_markdown(analysis, names))):
            write_atomically(stage / name, text.encode("utf-8"))
            names.append(name)
    return [out / name for name in names]
