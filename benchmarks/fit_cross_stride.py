"""Cross-stride study of ``fit``: do knots fitted on one stride carry over to another?

Run: ``python benchmarks/fit_cross_stride.py [--timing paper|data]``.  For each
table and each shipped stride (the *target*), the position RMSE against the
target's reference model on the report's 101 samples of

* the paper's knots (20 % and 80 % of each phase), states read off the target;
* the paper's knots, derivatives solved by least squares (``fit --free derivatives``);
* the target's own fit (``fit`` with its defaults);
* the knots fitted on the *other* stride, carried over as fractions of each
  phase, with the derivatives read off the target ("borrowed, read") and
  solved on the target ("borrowed, solved"; not for coupled tables).

Prints a Markdown table (docs/fitting.md).
"""

from __future__ import annotations

import argparse

import numpy as np

from pspb_codegen.design.fitting import fit_plan, fit_problem
from pspb_codegen.design.planning import Plan, PlanSettings, load_reference, make_plan, plan_builtin
from pspb_codegen.report.records import plan_errors
from pspb_codegen.spec.toml_tables import tables

STRIDES = ("winter", "csu")


def fractions(plan: Plan) -> np.ndarray:
    """Each knot as a fraction of its phase (stance: 0..1 up to toe-off, then swing 0..1)."""
    toe, end = plan.toe_off_time, plan.knots[-1]
    return np.where(plan.knots <= toe, plan.knots / toe, (plan.knots - toe) / (end - toe))


def from_fractions(plan: Plan, f: np.ndarray) -> np.ndarray:
    """The knots of ``plan``'s timing at phase fractions ``f`` (toe-off stays toe-off)."""
    toe, end = plan.toe_off_time, plan.knots[-1]
    stance = np.arange(len(f)) <= len(plan.table.segments)
    return np.where(stance, f * toe, toe + f * (end - toe))


def rmse(plan: Plan) -> float:
    return plan_errors(plan)["position"]["rmse"]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--timing", choices=("paper", "data"), default="paper")
    timing = parser.parse_args().timing
    references = {s: load_reference(PlanSettings(reference=s, timing=timing)) for s in STRIDES}
    print(f"Position RMSE (°), {timing} timing, against the target stride's reference model.")
    print()
    print("| table | target | paper knots | paper knots, derivatives solved | own fit | "
          "borrowed knots, read | borrowed knots, solved | own ÷ paper | borrowed (solved) "
          "÷ paper |")
    print("| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: |")
    for name in tables():
        plans = {s: plan_builtin(references[s], name) for s in STRIDES}
        fits = {s: fit_plan(plans[s]) for s in STRIDES}
        for target, source in (("winter", "csu"), ("csu", "winter")):
            plan = plans[target]
            knots = from_fractions(plan, fractions(fits[source].fitted))
            borrowed = make_plan(plan.reference, plan.table, plan.kernel, knots)
            coupled = plan.table.coupled
            solved = None if coupled else rmse(fit_problem(borrowed, "derivatives")
                                               .plan_at(knots))
            paper_solved = None if coupled else rmse(fit_problem(plan, "derivatives")
                                                     .plan_at(plan.knots))
            paper, own = rmse(plan), rmse(fits[target].fitted)

            def cell(value: float | None) -> str:
                return "—" if value is None else f"{value:.4f}"

            print(f"| {name} | {target} | {paper:.4f} | {cell(paper_solved)} | {own:.4f} | "
                  f"{rmse(borrowed):.4f} | {cell(solved)} | {own / paper:.3f} | "
                  f"{'—' if solved is None else f'{solved / paper:.3f}'} |")


if __name__ == "__main__":
    main()
