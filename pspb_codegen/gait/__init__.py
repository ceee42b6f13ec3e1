"""Human gait: recorded strides, their smooth reference, the scores, the paper's numbers.

Role
    What a trajectory is compared with, and how.  :class:`Stride` is one
    recorded hip angle from heel strike to heel strike (built-in ones in
    ``reference/``, with their provenance, or a CSV); :class:`FourierReference`
    is its smooth model (P, V, A, J at any time); :func:`gait_plan` places the
    knots of stance and swing, ``n - 1`` via points in each for a table of
    ``n`` segments per phase (:func:`via_fractions`).  A stride file holds one
    stride (:func:`strides_in` counts the strides a file repeats) and may be
    comma-, tab- or semicolon-separated, with a byte-order mark and header
    names in any case (``stride_csv.py``).  A built-in stride is read, parsed,
    checked and fitted once while its files are unchanged (small bounded caches
    of immutable values, keyed by the files' time, size and inode and by
    content; every call gets fresh arrays).  The metrics (RMSE, the paper's
    ADE, via-point windows, knot jumps, ∫J²) take plain arrays; :data:`PAPER_RESULTS` are the
    paper's published figures, printed beside ours and never computed with,
    and :func:`paper_checks_record` says what they can be.
In
    CSV files or a built-in stride's name; samples or ``coeffs``/``knots``.
Out
    Strides, reference models, knot times and states, error summaries.
Where new things go
    Readers of new gait data, new reference models, new scores.  Nothing here
    knows a kernel or a plan: planning a table on a stride is
    :mod:`pspb_codegen.design`.
"""

from .fourier import DEFAULT_HARMONICS, REFERENCE_MODEL, FourierReference
from .metrics import (
    QUANTITIES,
    UNITS,
    WINDOW,
    WINDOW_SAMPLES,
    ade,
    error_summary,
    integrated_squared_jerk,
    knot_jumps,
    mae,
    rmse,
    window_times,
)
from .paper import PAPER_RESULTS, PAPER_TABLE_XIV
from .paper_checks import paper_checks_record, paper_checks_section
from .strides import (
    ANGLE_UNITS,
    DEFAULT_TOE_OFF,
    PAPER_CYCLE,
    PAPER_TOE_OFF,
    STRIDE_DURATION,
    GaitDataError,
    Stride,
    builtin_stride,
    builtin_strides,
    gait_plan,
    paper_knots,
    parse_stride_csv,
    plan_inputs,
    read_stride_csv,
    strides_in,
    via_fractions,
)

__all__ = [
    "ANGLE_UNITS",
    "DEFAULT_HARMONICS",
    "DEFAULT_TOE_OFF",
    "PAPER_CYCLE",
    "PAPER_RESULTS",
    "PAPER_TABLE_XIV",
    "PAPER_TOE_OFF",
    "QUANTITIES",
    "REFERENCE_MODEL",
    "STRIDE_DURATION",
    "UNITS",
    "WINDOW",
    "WINDOW_SAMPLES",
    "FourierReference",
    "GaitDataError",
    "Stride",
    "ade",
    "builtin_stride",
    "builtin_strides",
    "error_summary",
    "gait_plan",
    "integrated_squared_jerk",
    "knot_jumps",
    "mae",
    "paper_checks_record",
    "paper_checks_section",
    "paper_knots",
    "parse_stride_csv",
    "plan_inputs",
    "read_stride_csv",
    "rmse",
    "strides_in",
    "via_fractions",
    "window_times",
]
