"""Convergence study of the RK4 hip simulator (the default dt comes from it).

Run: ``python benchmarks/dynamics_convergence.py``.  For each dt, the
end-of-cycle angle error against SciPy's DOP853 at rtol 1e-12 (restarted at
each knot), for PD control of 545-1 (acceleration jumps at its via points)
with a 2° initial error and 0.3 N·m·s/rad damping.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))

from reference import reference_solution

from pspb_codegen.design.planning import PlanSettings, load_reference, plan_builtin
from pspb_codegen.dynamics.hip import Controller, HipModel, simulate


def main() -> None:
    plan = plan_builtin(load_reference(PlanSettings()), "545-1")
    model, controller = HipModel(damping=0.3), Controller(mode="pd")
    first = simulate(plan.kernel, plan.coefficients, plan.knots, model=model,
                     controller=controller, initial_error_deg=(2.0, 0.0))
    exact = reference_solution(plan, model, controller, first.angle[0], first.velocity[0])[0]
    print("| dt (s) | steps | end-of-cycle angle error (rad) | ratio to the next dt |")
    print("| --- | ---: | ---: | ---: |")
    rows = []
    for dt in (4e-3, 2e-3, 1e-3, 5e-4, 2.5e-4, 1e-4, 5e-5):
        sim = simulate(plan.kernel, plan.coefficients, plan.knots, model=model,
                       controller=controller, dt=dt, initial_error_deg=(2.0, 0.0))
        rows.append((dt, len(sim.t) - 1, abs(sim.angle[-1] - exact)))
    for i, (dt, steps, error) in enumerate(rows):
        ratio = rows[i][2] / rows[i + 1][2] if i + 1 < len(rows) else math.nan
        print(f"| {dt:g} | {steps} | {error:.3e} | {ratio:.1f} |")


if __name__ == "__main__":
    main()
