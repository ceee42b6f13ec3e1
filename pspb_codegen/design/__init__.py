"""Design: a table laid on a gait as a plan, fitted to it, held within actuator limits.

Role
    :func:`make_plan` puts a table on a stride's reference
    (:class:`PlanSettings` -> :class:`Reference` -> :class:`Plan`: knots,
    states, interior values, coefficients); :func:`fit` chooses the via-point
    times and free derivatives that follow the stride best (a global search of
    the knots, the free derivatives solved by least squares for each candidate
    knot set on the batch kernels), optionally within
    :class:`Limits`; :func:`shortest_cycle` finds the fastest uniformly
    time-scaled cycle that respects them, from the exact peaks (velocity,
    acceleration, jerk) or the hip model's inverse dynamics (torque, torque
    rate, power).  A gait of several joints (:func:`plan_gait`) shares its
    events' knots between the joints, repeats without a step
    (:mod:`.periodic`) and is time-scaled as a whole under per-joint limits
    (:func:`gait_limits`).
In
    Settings (a table, a stride, a timing), loaded kernels
    (:mod:`pspb_codegen.kernels`), the hip model (:mod:`pspb_codegen.dynamics`).
Out
    Typed results: :class:`Plan`, :class:`FitResult`, :class:`LimitsResult`.
    Nothing here writes a file or formats text (that is :mod:`pspb_codegen.report`).
Where new things go
    New ways to choose a trajectory's free parameters and new constraints on
    them (docs/fitting.md, docs/limits.md).
"""

from .fitting import FitResult, FitSettings, fit, fit_plan, fit_problem, prepare
from .joints import (
    GAIT_HARMONICS,
    GaitLimits,
    GaitPlan,
    JointCurve,
    JointPlan,
    gait_limits,
    joint_reference,
    plan_gait,
)
from .leg_plan import (
    LEG_JOINTS,
    LEG_LIMITED,
    LEG_UNITS,
    GaitDynamics,
    gait_dynamics,
)
from .limits import (
    KINEMATIC,
    LIMIT_UNITS,
    LIMITED,
    CyclePeaks,
    LimitCheck,
    Limits,
    LimitsResult,
    check_limits,
    cycle_peaks,
    limit_option,
    shortest_cycle,
)
from .planning import (
    GRID_SAMPLES,
    TIMINGS,
    Plan,
    PlanSettings,
    Reference,
    TableChoice,
    load_reference,
    load_stride,
    make_plan,
    plan_builtin,
    resolve_tables,
)
from .recorded_load import StanceLoad, stance_load

__all__ = [
    "GAIT_HARMONICS",
    "GRID_SAMPLES",
    "KINEMATIC",
    "LEG_JOINTS",
    "LEG_LIMITED",
    "LEG_UNITS",
    "LIMITED",
    "LIMIT_UNITS",
    "TIMINGS",
    "CyclePeaks",
    "FitResult",
    "FitSettings",
    "GaitDynamics",
    "GaitLimits",
    "GaitPlan",
    "JointCurve",
    "JointPlan",
    "LimitCheck",
    "Limits",
    "LimitsResult",
    "Plan",
    "PlanSettings",
    "Reference",
    "StanceLoad",
    "TableChoice",
    "check_limits",
    "cycle_peaks",
    "fit",
    "fit_plan",
    "fit_problem",
    "gait_dynamics",
    "gait_limits",
    "joint_reference",
    "limit_option",
    "load_reference",
    "load_stride",
    "make_plan",
    "plan_builtin",
    "plan_gait",
    "prepare",
    "resolve_tables",
    "shortest_cycle",
    "stance_load",
]
