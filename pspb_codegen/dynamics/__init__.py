"""Dynamics: the paper's hip model (trunk + thigh, Table VII) driven along a trajectory.

Role
    :class:`HipModel` (a thigh pendulum at the hip), its :func:`inverse_dynamics`
    (torque and torque rate from P, V, A, J), and :func:`simulate`: a
    hand-written fixed-step RK4 in numba under computed-torque, PD or
    prescribed-motion control (:class:`Controller`), with the step checked
    against the RK4 stability bound of the closed loop (:func:`check_run`).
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
from .stability import check_run, rk4_step_bound, stable_step

__all__ = [
    "DEFAULT_DT",
    "DEFAULT_OMEGA",
    "GRAVITY",
    "MODES",
    "Controller",
    "HipModel",
    "Simulation",
    "check_run",
    "inverse_dynamics",
    "rk4_step_bound",
    "simulate",
    "stable_step",
    "step_times",
]
