"""Dynamics: the paper's hip model (trunk + thigh, Table VII) driven along a trajectory.

Role
    :class:`HipModel` (a thigh pendulum at the hip), its :func:`inverse_dynamics`
    (torque and torque rate from P, V, A, J), and :func:`simulate`: a
    hand-written fixed-step RK4 in numba under computed-torque, PD or
    prescribed-motion control (:class:`Controller`), with the step checked
    against the RK4 stability bound of the closed loop (:func:`check_run`).
    The planar leg (thigh, shank, foot): :class:`LegModel`,
    :func:`leg_inverse_dynamics`, :func:`leg_forward_dynamics` and
    :func:`leg_joint_positions`, through the generated kernels of
    ``generated/leg_model.py`` (docs/leg_model.md).
In
    Anything with a kernel's ``evaluate`` (a generated module, or
    :data:`pspb_codegen.kernels.NUMPY_EVALUATOR`) and ``coeffs``/``knots``
    in degrees and seconds.
Out
    :class:`Simulation`: states, torques, tracking errors, work.
Where new things go
    New plants and integrators.  Nothing here plans a gait or reads a table:
    peaks along a planned motion and actuator limits are
    :mod:`pspb_codegen.design`.  docs/dynamics.md documents the model.
"""

from .body import leg_model_from_segments
from .hip import (
    DEFAULT_DT,
    DEFAULT_OMEGA,
    GRAVITY,
    MODES,
    Controller,
    HipModel,
    Simulation,
    inverse_dynamics,
    simulate,
    step_times,
)
from .leg import (
    BASE_FIELDS,
    JOINTS,
    LOAD_FIELDS,
    LegModel,
    leg_forward_dynamics,
    leg_inverse_dynamics,
    leg_joint_positions,
)
from .leg_simulation import (
    LEG_DEFAULT_DT,
    LEG_MODES,
    LegController,
    LegSimulation,
    simulate_leg,
)
from .stability import check_run, rk4_step_bound, stable_step

__all__ = [
    "BASE_FIELDS",
    "DEFAULT_DT",
    "DEFAULT_OMEGA",
    "GRAVITY",
    "JOINTS",
    "LEG_DEFAULT_DT",
    "LEG_MODES",
    "LOAD_FIELDS",
    "MODES",
    "Controller",
    "HipModel",
    "LegController",
    "LegModel",
    "LegSimulation",
    "Simulation",
    "check_run",
    "inverse_dynamics",
    "leg_forward_dynamics",
    "leg_inverse_dynamics",
    "leg_joint_positions",
    "leg_model_from_segments",
    "rk4_step_bound",
    "simulate",
    "simulate_leg",
    "stable_step",
    "step_times",
]
