"""Plant small bugs in the product one at a time and see which tests catch them.

    python tests/mutants.py                 # every plant
    python tests/mutants.py pitch-sign ade  # some of them
    python tests/mutants.py --list

Each plant is an exact text replacement in one product file.  The script
applies it, runs the tests named for it (``pytest -q``, no ``-x``, so that
every catching test is listed), prints the failing tests, and restores the
file with ``git checkout -- FILE`` whatever happens.  A plant whose target
text is gone (the code moved) is reported as such, not as caught.  See
docs/testing.md, section Mutation.  Not collected by pytest (no ``test_``).
"""

from __future__ import annotations

import argparse
import re
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
REPORT = ["tests/report/test_pinned_report.py"]
SIMULATE = ["tests/dynamics/test_pinned_dynamics.py", "tests/report/test_pinned_report.py::"
            "test_winter_dynamics_match_an_independent_integration"]
BOTH = [*REPORT, "tests/dynamics/test_pinned_dynamics.py"]
LIMITS = ["tests/design/test_limits.py"]
FIT = ["tests/design/test_fit.py", "tests/kernels/test_least_squares.py"]
FIT_LIMITS = ["tests/design/test_fit_limits.py"]

# The end of the loop body of _unchecked_evaluate_batch_chunks (not of the sums' loop).
BATCH_LOOP_END = ("            _solve(knots_b[b], states_b[b], interior_b[b], n_phases, coeffs)\n"
                  "            _evaluate_flat(coeffs, knots_b[b], t, out[b])\n")
BATCH_LOOP_REST = ("                for r in range(STATE_COLUMNS):\n"
                   "                    total += states_b[b, i, r] - states_b[b, i, r]\n"
                   "            for i in range(interior_b.shape[1]):\n"
                   "                total += interior_b[b, i] - interior_b[b, i]\n"
                   + BATCH_LOOP_END)

#: name -> (file, old text, new text, tests to run, what the bug is)
PLANTS: dict[str, tuple[str, str, str, list[str], str]] = {
    # ---- the six of issue 15 ----
    "pitch-sign": ("pspb_codegen/dynamics/hip.py", "gravity = math.sin(x + pitch)",
                   "gravity = math.sin(x - pitch)", SIMULATE,
                   "sign of the trunk pitch in the RK4's gravity term"),
    "work-abs": ("pspb_codegen/dynamics/hip.py", "positive = np.maximum(power, 0.0)",
                 "positive = np.abs(power)", SIMULATE,
                 "positive work counts negative power"),
    "hermite-slope": ("pspb_codegen/dynamics/hip.py", "h10 * h * dy[i]", "h10 * dy[i]", SIMULATE,
                      "unscaled slope in the Hermite interpolation of the grid"),
    "pd-rate-gains": ("pspb_codegen/dynamics/hip.py",
                      "return ctrl[0] * (desired[:, 1] - w) + ctrl[1] * (desired[:, 2] - acc)",
                      "return ctrl[1] * (desired[:, 1] - w) + ctrl[0] * (desired[:, 2] - acc)",
                      SIMULATE, "PD torque-rate gains swapped"),
    "kd-halved": ("pspb_codegen/dynamics/hip.py", "scale * 2.0 * DEFAULT_OMEGA",
                  "scale * DEFAULT_OMEGA", SIMULATE, "default derivative gain halved"),
    "report-stretch": ("pspb_codegen/report/analysis.py",
                       "error_summary(samples, model.pvaj(grid))",
                       "error_summary(samples, model.pvaj(grid * 1.001))", REPORT,
                       "report scores against the reference at 0.1 % stretched times"),
    # ---- metrics ----
    "ade-n-1": ("pspb_codegen/gait/metrics.py", "np.sqrt(np.sum(e**2)) / e.size",
                "np.sqrt(np.sum(e**2)) / (e.size - 1)", BOTH, "ADE divides by N − 1"),
    "mae-n+1": ("pspb_codegen/gait/metrics.py",
                "float(np.mean(np.abs(np.asarray(error, dtype=float))))",
                "float(np.sum(np.abs(np.asarray(error, dtype=float)))"
                " / (np.asarray(error).size + 1))", BOTH, "MAE divides by N + 1"),
    "jump-sign": ("pspb_codegen/gait/metrics.py", "jumps[k - 1, r] = right - left",
                  "jumps[k - 1, r] = left - right", REPORT, "knot jumps left minus right"),
    "isj-short": ("pspb_codegen/gait/metrics.py",
                  "total += float(npoly.polyval(knots[i + 1] - knots[i], squared))",
                  "total += float(npoly.polyval(0.999 * (knots[i + 1] - knots[i]), squared))",
                  REPORT, "∫J² stops 0.1 % short of each segment's end"),
    "peaks-first-segment": ("pspb_codegen/report/analysis.py",
                            "peaks=piecewise_peaks(coeffs, knots),",
                            "peaks=piecewise_peaks(coeffs[:1], knots[:2]),",
                            REPORT, "the report's exact peaks of the first segment only"),
    "window-20": ("pspb_codegen/gait/metrics.py", "WINDOW_SAMPLES = 21", "WINDOW_SAMPLES = 20",
                  REPORT, "via-point windows of 20 samples"),
    # ---- report ----
    "share-abs": ("pspb_codegen/report/analysis.py",
                  "squared = (samples[:, 0] - model.derivative(grid, 0)) ** 2",
                  "squared = np.abs(samples[:, 0] - model.derivative(grid, 0))", REPORT,
                  "error shares of |e| instead of e²"),
    "reference-stretch": ("pspb_codegen/design/planning.py", "model = fitted.scaled(cycle)",
                          "model = fitted.scaled(cycle * 1.001)", REPORT,
                          "paper timing scales the reference to 1.001 s, not 1.0 s"),
    "window-reversed": ("pspb_codegen/report/analysis.py", "model.pvaj(window))",
                        "model.pvaj(window[::-1]))", REPORT,
                        "via-point windows scored against the reversed reference"),
    "end-minus-start": ("pspb_codegen/design/planning.py",
                        "return float(self.stride.angle[-1] - self.stride.angle[0])",
                        "return float(self.stride.angle[0] - self.stride.angle[-1])",
                        REPORT, "end − start of the stride with the wrong sign"),
    "data-toe-off": ("pspb_codegen/design/planning.py",
                     "toe_off = settings.toe_off if settings.toe_off is not None else "
                     "PAPER_TOE_OFF",
                     "toe_off = settings.toe_off if settings.toe_off is not None else "
                     "stride.toe_off", REPORT, "paper timing keeps the data's toe-off"),
    "pd-vs-desired": ("pspb_codegen/report/analysis.py",
                      "pd_error = np.degrees(tracked.grid_angle)",
                      "pd_error = np.degrees(tracked.grid_desired[:, 0])", SIMULATE,
                      "PD motion vs reference uses the desired angle"),
    "sim-velocity": ("pspb_codegen/report/records.py",
                     "np.stack([sim.grid_angle, sim.grid_velocity, sim.grid_acceleration], 1)",
                     "np.stack([sim.grid_angle, sim.grid_desired[:, 1], sim.grid_acceleration],"
                     " 1)", SIMULATE, "simulation.json scores the desired velocity"),
    # ---- dynamics ----
    "rms-mean": ("pspb_codegen/dynamics/hip.py",
                 "rms = math.sqrt(float(np.trapezoid(self.torque**2, self.t)) / (self.t[-1] - "
                 "self.t[0]))", "rms = math.sqrt(float(np.mean(self.torque**2)))", SIMULATE,
                 "RMS torque as a plain mean over the step ends"),
    "peak-no-left": ("pspb_codegen/dynamics/hip.py",
                     "np.abs(np.r_[self.torque, self.knot_left_torque]).max()",
                     "np.abs(self.torque).max()", SIMULATE,
                     "peak torque without the left limits at knots"),
    "ct-rate-sin": ("pspb_codegen/dynamics/hip.py", "ctrl[3] * np.cos(x + ctrl[5]) * w",
                    "ctrl[3] * np.sin(x + ctrl[5]) * w", SIMULATE,
                    "computed-torque rate: sin for cos"),
    "motion-damping": ("pspb_codegen/dynamics/hip.py", "+ model.damping * v\n",
                       "+ model.damping * a\n", SIMULATE,
                       "motion-mode damping torque b·A instead of b·V"),
    "rk4-stage": ("pspb_codegen/dynamics/hip.py", "x4 = xk + h * w3", "x4 = xk + h * w2", SIMULATE,
                  "RK4's fourth stage from the second stage's velocity"),
    "gravity": ("pspb_codegen/dynamics/hip.py", "GRAVITY = 9.81", "GRAVITY = 9.80665", SIMULATE,
                "standard gravity instead of the documented 9.81"),
    "mismatch-sign": ("pspb_codegen/commands/simulate.py",
                      "believed=model.scaled(1.0 + mismatch)",
                      "believed=model.scaled(1.0 - mismatch)", SIMULATE,
                      "--mismatch believes a lighter thigh"),
    # ---- limits ----
    "limit-exponent": ("pspb_codegen/design/limits.py", "factor = (peak / limit) ** (1.0 / order)",
                       "factor = (peak / limit) ** (1.0 / 2)", LIMITS,
                       "every kinematic peak scaled as 1/s²"),
    "limit-search-end": ("pspb_codegen/design/limits.py",
                         'LimitSolution(quantity, limit, float(factor), "search"',
                         'LimitSolution(quantity, limit, float(met), "search"', LIMITS,
                         "the search reports the scan point above the root, not the root"),
    "limit-scan-coarse": ("pspb_codegen/design/limits.py", "SCAN_RATIO = 2.0 ** (1.0 / 16.0)",
                          "SCAN_RATIO = 2.0", LIMITS,
                          "the scan steps by factors of 2 (misses a narrow re-crossing)"),
    "limit-gravity-end": ("pspb_codegen/design/limits.py", "where = int(np.argmax(sines))",
                          "where = 0", LIMITS,
                          "static gravity torque at the smallest angle, not the largest"),
    "limit-feasible": ("pspb_codegen/report/records.py", '"feasible": result.at_planned.feasible',
                       '"feasible": result.at_shortest.feasible', LIMITS,
                       "at_planned.feasible taken from the shortest cycle"),
    "limit-margin": ("pspb_codegen/report/limits_text.py", "margins[q] / limit:+.1%",
                     "margins[q] / (limit + 1):+.1%", LIMITS,
                     "printed margin in % of limit + 1"),
    "motion-scaling": ("pspb_codegen/design/motion_peaks.py", "factor ** np.arange(4.0)",
                       "factor ** np.array([0.0, 1.0, 1.0, 3.0])", LIMITS,
                       "time-scaled acceleration divided by s, not s²"),
    "motion-no-refine": ("pspb_codegen/design/motion_peaks.py", "REFINE_STEPS = 60",
                         "REFINE_STEPS = 0", LIMITS,
                         "dynamic peaks from the samples, no refinement"),
    "motion-power-sign": ("pspb_codegen/design/motion_peaks.py", "out = torque * scaled[:, 1]",
                          "out = np.maximum(torque * scaled[:, 1], 0)", LIMITS,
                          "peak power counts only positive power"),
    "motion-left-limit": ("pspb_codegen/design/motion_peaks.py", "tau[:, -1] = durations  #",
                          "tau[:, -1] = durations * (1 - 1e-3)  #", LIMITS,
                          "dynamic peaks miss the left limits at the knots"),
    # ---- fit ----
    "fit-toe-off-moves": ("pspb_codegen/design/fitting.py",
                          "fixed = sorted({0, toe, len(knots) - 1})",
                          "fixed = sorted({0, toe - 1, len(knots) - 1})", FIT,
                          "the fit moves toe-off and keeps the knot before it"),
    "fit-min-segment": ("pspb_codegen/design/fit_search.py",
                        "start + self.min_segment * np.arange(1, q + 1) + slack * u",
                        "start + self.min_segment * np.arange(0, q) + slack * u", FIT,
                        "the first segment of each phase may be shorter than --min-segment"),
    "fit-p-free": ("pspb_codegen/design/fitting.py",
                   "states |= {(i, c.order) for c in segment.start if c.order >= 1}",
                   "states |= {(i, c.order) for c in segment.start if c.order >= 0}", FIT,
                   "P at the segment starts is fitted, not read off the reference"),
    "fit-interior-at": ("pspb_codegen/design/fit_search.py",
                        "t = knots_b[:, i] + at * (knots_b[:, i + 1] - knots_b[:, i])",
                        "t = self.plan.knots[i] + at * (knots_b[:, i + 1] - knots_b[:, i])",
                        FIT, "interior positions read at the unmoved segment start"),
    "fit-metric-grid": ("pspb_codegen/report/records.py", "grid = plan.reference.grid(samples)",
                        "grid = plan.reference.grid(samples + 1)", FIT,
                        "fit.json metrics on 102 samples"),
    "fit-ridge": ("pspb_codegen/kernels/projection.py", "FIT_RIDGE = 1e-10", "FIT_RIDGE = 1e-2",
                  FIT, "the inner least squares over-regularised"),
    "fit-gram-overlap": ("pspb_codegen/kernels/projection.py", "stop = min(hi[j], hi[k])",
                         "stop = min(hi[j], hi[k]) - 1", FIT,
                         "the normal equations miss one sample of each overlap"),
    "fit-derivative": ("pspb_codegen/kernels/projection.py", "falling *= k - m",
                       "falling *= k - m + 1", FIT,
                       "the fit samples its derivatives with the wrong factorials"),
    # ---- fit --max-* ----
    "fit-limit-margin": ("pspb_codegen/design/fit_limits.py", "(1.0 - SCREEN_MARGIN)",
                         "(1.0 + SCREEN_MARGIN)", FIT_LIMITS,
                         "dynamic limits screened 1e-4 above the limit instead of below"),
    "fit-limit-order": ("pspb_codegen/design/fit_limits.py", "kinematic[:, KINEMATIC[quantity]]",
                        "kinematic[:, KINEMATIC[quantity] - 1]", FIT_LIMITS,
                        "a kinematic limit checked against the derivative below it"),
    "fit-slope-min": ("pspb_codegen/design/fit_limits.py", "slope, a, b = max(slopes)",
                      "slope, a, b = min(slopes)", FIT_LIMITS,
                      "the mean-slope refusal takes the gentlest stretch"),
    "fit-polish-unconstrained": ("pspb_codegen/design/fit_search.py",
                                 "return float(error[0]) if (violation <= 0).all() else np.inf",
                                 "return float(error[0])", FIT_LIMITS,
                                 "the polish ignores the limits"),
    "sum-rows-jerk": ("generated/pspb_656_1.py", "            row3[s] = 6*c3 + tau",
                      "            row3[s] = 5*c3 + tau", ["tests/kernels/test_kernels.py"],
                      "the vectorised row evaluator of the batch sums gets J wrong (656-1)"),
    "batch-unclean-ignored": ("generated/pspb_656_1.py",
                              "        if b == 0 and _batch_is_clean(knots_b, states_b,"
                              " interior_b):",
                              "        if b == 0:", ["tests/kernels/test_kernels.py"],
                              "a batch is taken as clean once its first trajectory is"),
    "batch-interior-unread": ("generated/pspb_545_2.py",
                              "total += interior_b[b, i] - interior_b[b, i]\n" + BATCH_LOOP_END,
                              "total += 0.0\n" + BATCH_LOOP_END,
                              ["tests/kernels/test_batch_checks.py"],
                              "evaluate_batch's loop does not check the interior values"),
    "batch-knot-order-unread": ("generated/pspb_656_1.py",
                                "                    total += 1.0\n" + BATCH_LOOP_REST,
                                "                    total += 0.0\n" + BATCH_LOOP_REST,
                                ["tests/kernels/test_batch_checks.py"],
                                "evaluate_batch's loop takes any knots as increasing"),
    "batch-thread-ranges": ("generated/pspb_545_2.py",
                            "thread * n_chunks // n_threads, (thread + 1) * n_chunks // n_threads)",
                            "thread * n_chunks // n_threads, thread * n_chunks // n_threads"
                            " + n_chunks // n_threads)",
                            ["tests/kernels/test_batch_threads.py"],
                            "the batch's threads leave the chunks of the remainder undone"),
    "batch-shared-scratch": ("generated/pspb_545_2.py",
                             "*(s[thread, :shape[0]] for s, shape in scratch),",
                             "*(s[0, :shape[0]] for s, shape in scratch),",
                             ["tests/kernels/test_batch_threads.py"],
                             "the batch's threads share one scratch array"),
    "thread-scratch-unpadded": ("generated/pspb_545_2.py",
                                "np.empty((n_threads, rows + padding, columns))",
                                "np.empty((n_threads, rows, columns))",
                                ["tests/kernels/test_batch_threads.py",
                                 "tests/kernels/test_batch_pool.py"],
                                "the threads' scratch rows share a cache line at their ends"),
    "pool-ranges": ("generated/pspb_545_2.py",
                    "samples[thread, :4],\n"
                    "                                 thread * n_chunks // n_threads,",
                    "samples[thread, :4],\n                                 "
                    "thread * n_chunks // n_threads + (thread > 0),",
                    ["tests/kernels/test_batch_pool.py"],
                    "the pooled sums skip the first chunk of every range but the first"),
    "pool-shared-scratch": ("generated/pspb_545_2.py",
                            "coeffs[thread, :knots_b.shape[1] - 1],\n"
                            "                                 thread * n_chunks",
                            "coeffs[0, :knots_b.shape[1] - 1],\n"
                            "                                 thread * n_chunks",
                            ["tests/kernels/test_batch_pool.py"],
                            "the pooled batch's ranges share one scratch array"),
    "pool-kept-in-forked-child": ("generated/pspb_656_1.py",
                                  "os.register_at_fork(before=self.finish_compiling, "
                                  "after_in_child=self._forked)",
                                  "os.register_at_fork(before=self.finish_compiling)",
                                  ["tests/kernels/test_batch_pool.py"],
                                  "a forked child enters the numba pool it did not inherit"),
    "pool-fork-while-compiling": ("generated/pspb_656_1.py",
                                  "os.register_at_fork(before=self.finish_compiling, "
                                  "after_in_child=self._forked)",
                                  "os.register_at_fork(after_in_child=self._forked)",
                                  ["tests/kernels/test_batch_pool.py"],
                                  "a fork does not wait for the pooled loop's compile (the "
                                  "child hangs: the test's 120 s timeout)"),
    "pool-on-workqueue": ("generated/pspb_656_1.py",
                          'if numba.threading_layer() == "workqueue":',
                          "if False:",
                          ["tests/kernels/test_batch_pool.py"],
                          "batches use numba's pool on its workqueue layer (two at once: abort)"),
    "pool-fork-under-compiler-lock": ("generated/pspb_656_1.py",
                                      "if global_compiler_lock.is_locked():",
                                      "if False:",
                                      ["tests/kernels/test_batch_pool.py"],
                                      "a fork by the holder of numba's compiler lock waits for "
                                      "a compile that waits for it (the test's 120 s timeout)"),
    "pool-empty-times": ("generated/pspb_545_2.py",
                         "padding = -(-8 // columns) if columns else 0",
                         "padding = -(-8 // columns)",
                         ["tests/kernels/test_batch_pool.py"],
                         "the pooled sums divide by zero on an empty t"),
    "helpers-inherit-nrt": ("generated/pspb_656_1.py",
                            '_KERNEL = {"cache": True, "error_model": "numpy", "fastmath": False,'
                            ' "_nrt": True}',
                            '_KERNEL = {"cache": True, "error_model": "numpy", "fastmath": False}',
                            ["tests/kernels/test_batch_threads.py"],
                            "helpers take NRT from their first caller (the batch's loops: none)"),
    "kernels-inherit-fastmath": ("generated/pspb_656_1.py",
                                 '_KERNEL = {"cache": True, "error_model": "numpy",'
                                 ' "fastmath": False, "_nrt": True}',
                                 '_KERNEL = {"cache": True, "error_model": "numpy",'
                                 ' "_nrt": True}',
                                 ["tests/kernels/test_batch_threads.py"],
                                 "kernels take fastmath (no NaN) from a user's fastmath caller"),
    "batch-ctrl-c-early": ("generated/pspb_656_1.py",
                           "            except KeyboardInterrupt as error:\n"
                           "                interrupted = error\n",
                           "            except KeyboardInterrupt as error:\n"
                           "                raise error\n",
                           ["tests/kernels/test_batch_threads.py"],
                           "Ctrl-C returns while the batch's threads still write"),
    "batch-culprit-off-by-one": ("generated/pspb_656_1.py",
                                 'raise KernelArgumentError("trajectory ", b, ": "',
                                 'raise KernelArgumentError("trajectory ", b + 1, ": "',
                                 ["tests/kernels/test_batch_checks.py",
                                  "tests/kernels/test_kernels.py"],
                                 "a refused batch names the trajectory after the culprit"),
    "evaluation-left-knot": ("pspb_codegen/kernels/evaluation.py", 'side="right"', 'side="left"',
                             ["tests/kernels/test_evaluation.py"],
                             "the package's evaluator gives a time on a knot to the left segment"),
    "evaluation-acceleration-halved": ("pspb_codegen/kernels/evaluation.py", "2.0 * a", "a",
                                       ["tests/kernels/test_evaluation.py", *REPORT],
                                       "the package's evaluator returns f''/2 as the acceleration"),
    "peaks-end-dropped": ("pspb_codegen/kernels/peak_roots.py",
                          "for p in range(-1, counts[r + 1]):",
                          "for p in range(0, counts[r + 1]):", ["tests/kernels/test_peak_roots.py"],
                          "the shared peaks forget each segment's end value"),
    # ---- the closed forms' path into compiled code ----
    "straight-line-constant-rounding": ("pspb_codegen/compiler/straight_line.py",
                                        "ast.Div: operator.truediv",
                                        "ast.Div: lambda a, b: a * (1.0 / b)",
                                        ["tests/compiler/test_straight_line.py::"
                                         "test_every_construct_gives_numbas_bits"],
                                        "constant fractions folded as a * (1/b), not as a / b"),
    "straight-line-stale-source": ("pspb_codegen/compiler/straight_line.py",
                                   '"co_code", "co_consts", "co_names", "co_varnames")):',
                                   ')):', ["tests/compiler/test_straight_line.py"],
                                   "a closed form whose file changed after the import is "
                                   "compiled from the new source"),
    "straight-line-power-bits": ("generated/pspb_656_1.py",
                                 "result = base if result is None else builder.fmul(result, base)",
                                 "result = base", ["tests/kernels/test_kernels.py"],
                                 "integer powers keep only their highest bit (656-1)"),
    "straight-line-alone-sub": ("generated/pspb_656_c.py", 'ast.Sub: "fsub"', 'ast.Sub: "fadd"',
                                ["tests/compiler/test_coupled.py"],
                                "differences emitted as sums in 656-c's unoptimised closed form"),
    # ---- the screened kernels behind the Python entries ----
    "screen-interior-unread": ("generated/pspb_545_2.py",
                               "        dirt += interior[i] - interior[i]\n"
                               "    for j in range(t.shape[0]):",
                               "        dirt += 0.0\n    for j in range(t.shape[0]):",
                               ["tests/kernels/test_screened_kernels.py",
                                "tests/kernels/test_kernels.py"],
                               "trajectory's screen passes interior values that are not finite"),
    "screen-columns-strict": ("generated/pspb_545_2.py",
                              "or states.shape[1] < STATE_COLUMNS\n"
                              "            or interior.shape[0] != n_phases * N_INTERIOR\n"
                              "            or out.shape[0] != n_knots - 1",
                              "or states.shape[1] <= STATE_COLUMNS\n"
                              "            or interior.shape[0] != n_phases * N_INTERIOR\n"
                              "            or out.shape[0] != n_knots - 1",
                              ["tests/kernels/test_screened_kernels.py"],
                              "coefficients' screen refuses states with just the columns needed"),
    "screen-peaks-order-unread": ("generated/pspb_656_c.py",
                                  "        dirt += 0.0 if knots[i - 1] < knots[i] else 1.0\n"
                                  "    flat = coeffs.reshape(coeffs.size)  # one loop that LLVM"
                                  " vectorises, not one per row\n"
                                  "    for i in range(flat.shape[0]):\n"
                                  "        dirt += flat[i] - flat[i]\n"
                                  "    if dirt != 0.0:  # NaN too\n"
                                  "        return 1.0\n"
                                  "    q = np.empty((_PEAK_ROWS, _PEAK_ROWS))\n"
                                  "    roots = np.empty((_PEAK_ROWS, _PEAK_ROWS))\n"
                                  "    counts = np.empty(_PEAK_ROWS, np.int64)\n"
                                  "    one = ",
                                  "        dirt += 0.0\n"
                                  "    flat = coeffs.reshape(coeffs.size)  # one loop that LLVM"
                                  " vectorises, not one per row\n"
                                  "    for i in range(flat.shape[0]):\n"
                                  "        dirt += flat[i] - flat[i]\n"
                                  "    if dirt != 0.0:  # NaN too\n"
                                  "        return 1.0\n"
                                  "    q = np.empty((_PEAK_ROWS, _PEAK_ROWS))\n"
                                  "    roots = np.empty((_PEAK_ROWS, _PEAK_ROWS))\n"
                                  "    counts = np.empty(_PEAK_ROWS, np.int64)\n"
                                  "    one = ",
                                  ["tests/kernels/test_screened_kernels.py",
                                   "tests/kernels/test_peaks.py"],
                                  "peaks' screen takes any knots as increasing (656-c)"),
    # ---- a gait that repeats ----
    "periodic-untied": ("pspb_codegen/design/periodic.py",
                        'key = ("state", 0 if knot == last else knot, order)',
                        'key = ("state", knot, order)', ["tests/design/test_joints.py"],
                        "the periodic fit solves the cycle's end states on their own"),
    "gait-limit-order": ("pspb_codegen/design/joints.py",
                         "need = {q: (peaks[joint][q] / value) ** (1.0 / KINEMATIC[q])",
                         "need = {q: (peaks[joint][q] / value) ** (1.0 / (KINEMATIC[q] + 1))",
                         ["tests/design/test_joints.py"],
                         "a gait's shortest cycle takes the wrong root of its peaks"),
    # ---- work in forked processes ----
    "costliest-first-order": ("pspb_codegen/common/forking.py",
                              "        yield order[k], result, seconds",
                              "        yield k, result, seconds",
                              ["tests/compiler/test_build_cache.py", *REPORT],
                              "results of cost-ordered work filed under another task's index"),
}


def run(name: str) -> tuple[str, list[str]]:
    """Apply one plant, run its tests, restore the file; (status, failing tests)."""
    path, old, new, tests, _ = PLANTS[name]
    file = REPO / path
    text = file.read_text("utf-8")
    if text.count(old) != 1:
        return "target not found (the code moved?)", []
    file.write_text(text.replace(old, new), "utf-8")
    try:
        result = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider",
                                 *tests], cwd=REPO, capture_output=True, text=True)
    finally:
        subprocess.run(["git", "checkout", "--", path], cwd=REPO, check=True)
    failed = sorted(set(re.findall(r"^FAILED (\S+)", result.stdout, re.MULTILINE)))
    errors = re.findall(r"^ERROR (\S+)", result.stdout, re.MULTILINE)
    if errors:
        return "errors: " + ", ".join(errors), failed
    return ("caught" if failed else "NOT CAUGHT"), failed


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("names", nargs="*", help="plants to try (default: all)")
    parser.add_argument("--list", action="store_true", help="list the plants")
    args = parser.parse_args()
    if args.list:
        for name, plant in PLANTS.items():
            print(f"{name:16s} {plant[0]}: {plant[4]}")
        return 0
    if subprocess.run(["git", "diff", "--quiet", "--", "pspb_codegen"], cwd=REPO).returncode:
        print("pspb_codegen/ has local changes: commit or stash them first", file=sys.stderr)
        return 2
    missed = 0
    for name in args.names or PLANTS:
        status, failed = run(name)
        missed += status != "caught"
        short = sorted({f.split("::")[-1].split("[")[0] for f in failed})
        print(f"{name}: {status}: {', '.join(short)}", flush=True)
    return 1 if missed else 0


if __name__ == "__main__":
    sys.exit(main())
