"""Output: typed results turned into what people read — Markdown, JSON, PNG figures.

Role
    The edge of the package.  :func:`analyse` scores every table planned on a
    stride (an :class:`Analysis`); the prose (:mod:`.prose`: ``report.md``,
    :mod:`.limits_text`, the fit's Markdown in :mod:`.fit_output`), the records
    (:mod:`.records`: ``metrics.json``, ``simulation.json``, ``fit.json``,
    ``limits --json``) and the figures (:mod:`.figures`, Matplotlib, the only
    module of the package that draws) render results; :func:`write_report` and
    :func:`write_fit` write the files.
In
    :class:`~pspb_codegen.design.Plan`, :class:`~pspb_codegen.design.FitResult`,
    :class:`~pspb_codegen.design.LimitsResult`,
    :class:`~pspb_codegen.dynamics.Simulation`.
Out
    Files and text.  Every number printed comes from those results; nothing
    here reads a record back to compute.
Where new things go
    A new output of an existing result: a function here; a new number: its
    computation in the layer that owns it, then its record and prose here.
"""

from .analysis import Analysis, ReportSettings, TableAnalysis, analyse
from .dynamics_output import DYNAMICS_FILES, dynamics_record, write_dynamics
from .figures import draw_figures, draw_simulation
from .fit_output import write_fit
from .gait_output import gait_record, write_gait
from .limits_text import render_limits
from .prose import render_markdown
from .records import (
    fit_record,
    limits_record,
    metrics_record,
    plan_errors,
    plan_record,
    reference_record,
    simulation_record,
)
from .writing import write_report

__all__ = [
    "DYNAMICS_FILES",
    "Analysis",
    "ReportSettings",
    "TableAnalysis",
    "analyse",
    "draw_figures",
    "draw_simulation",
    "dynamics_record",
    "fit_record",
    "gait_record",
    "limits_record",
    "metrics_record",
    "plan_errors",
    "plan_record",
    "reference_record",
    "render_limits",
    "render_markdown",
    "simulation_record",
    "write_dynamics",
    "write_fit",
    "write_gait",
    "write_report",
]
