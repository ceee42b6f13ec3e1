"""The compiled half of the fit's least squares, the same for every table (compiled once).

:mod:`.least_squares` checks the inputs and gets each candidate's
coefficients from the table's module; the kernels here sample them and solve
the least squares.  ``coeffs[b]`` holds ``1 + n_free`` piecewise polynomials
on the knots ``knots_b[b]`` (row ``0`` the candidate with its free inputs
zero, row ``1 + j`` free input ``j`` alone); the samples are linear in the
inputs, so candidate ``b``'s samples are ``base + Σ_j u_j response[j]``.

Every array is the caller's (allocated by NumPy: huge pages, nothing for
numba to compile, no reference counting); nothing here raises.  Samples are
held with the times contiguous per order (``[r, s]``), so that the sums
vectorise.
"""

from __future__ import annotations

import numpy as np
from numba import njit

#: Ridge added to the equilibrated normal equations (unit diagonal): keeps a free input that
#: the samples barely see from running away, and is far below anything the samples determine.
FIT_RIDGE = 1e-10

# Entry points (called from Python) and helpers (called only from compiled code: no wrapper
# to compile).  "contract" only: FMA, no reassociation of the sums.
_KERNEL = {"cache": True, "error_model": "numpy", "fastmath": {"contract"}, "nogil": True,
           "_nrt": False}
_HELPER = {**_KERNEL, "no_cpython_wrapper": True, "no_cfunc_wrapper": True}
# The normal equations' sums may be reassociated: LLVM then vectorises them.
_SUMS = {**_HELPER, "fastmath": {"contract", "reassoc"}}


@njit(**_KERNEL)
def sample_responses(coeffs, knots, t, orders, first, last, base, rows, lo, hi):
    """One candidate's samples: base into ``base[r, s]``, response j into ``rows[j, r, s]``.

    ``coeffs`` (1 + n_free, n_segments, degree + 1); the leading ``orders`` of
    P, V, A, J; ``t`` sorted.  Response j is written only on ``[lo[j], hi[j])``,
    the samples of the segments it reaches (zero elsewhere); ``first`` and
    ``last`` (n_segments,) are scratch.
    """
    _fill_responses(coeffs, knots, t, orders, first, last, base, rows, lo, hi)


@njit(**_KERNEL)
def project_batch(coeffs, knots_b, t, target, weights, orders, solution, error, first, last,
                  base, rows, lo, hi, gram, rhs, scale):
    """For each candidate b: the free inputs minimising the weighted squared error, and that error.

    ``coeffs`` (n_traj, 1 + n_free, n_segments, degree + 1), ``knots_b``
    (n_traj, n_knots), ``t`` (n_t,) sorted, ``target`` (4, n_t), ``weights``
    (4,), ``orders`` 1 + the last weighted order.  Writes ``u`` into
    ``solution[b]`` and ``Σ_r weights[r] Σ_s (base + Σ_j u_j response[j] − target)[r, s]²``
    into ``error[b]``.  The rest is scratch, as :func:`sample_responses` and
    ``gram`` (n_free, n_free), ``rhs`` and ``scale`` (n_free,).
    """
    n_free = solution.shape[1]
    for b in range(knots_b.shape[0]):
        _fill_responses(coeffs[b], knots_b[b], t, orders, first, last, base, rows, lo, hi)
        difference = base  # target - base, in place
        for r in range(orders):
            for s in range(t.shape[0]):
                difference[r, s] = target[r, s] - base[r, s]
        _normal_equations(rows, difference, weights, orders, lo, hi, gram, rhs)
        _cholesky_solve(gram, rhs, scale, solution[b])
        for j in range(n_free):  # difference becomes minus the residual
            u = solution[b, j]
            for r in range(orders):
                for s in range(lo[j], hi[j]):
                    difference[r, s] -= u * rows[j, r, s]
        total = 0.0
        for r in range(orders):
            acc = 0.0
            for s in range(t.shape[0]):
                acc += difference[r, s] * difference[r, s]
            total += weights[r] * acc
        error[b] = total


@njit(**_SUMS)
def _normal_equations(rows, difference, weights, orders, lo, hi, gram, rhs):
    # gram = R^T W R and rhs = R^T W difference over the weighted orders.  Response j is zero
    # outside [lo[j], hi[j]): only the overlaps are summed.
    n_free = rhs.shape[0]
    for j in range(n_free):
        acc = 0.0
        for r in range(orders):
            w = weights[r]
            for s in range(lo[j], hi[j]):
                acc += w * rows[j, r, s] * difference[r, s]
        rhs[j] = acc
        for k in range(j + 1):
            start = max(lo[j], lo[k])
            stop = min(hi[j], hi[k])
            acc = 0.0
            for r in range(orders):
                w = weights[r]
                for s in range(start, stop):
                    acc += w * rows[j, r, s] * rows[k, r, s]
            gram[j, k] = acc


@njit(**_HELPER)
def _fill_responses(coeffs, knots, t, orders, first, last, base, rows, lo, hi):
    # As sample_responses: the base on every segment, each response on the segments whose
    # coefficients are not all zero (those its input reaches).
    n_segments = knots.shape[0] - 1
    _sample_ranges(knots, t, first, last)
    # j = -1 is the base.  One call site of _evaluate_segments, whose segment bounds are
    # never literals: one compiled copy (numba compiles one per literal argument).
    for j in range(-1, rows.shape[0]):
        a = 0
        b = n_segments - 1
        out = base
        if j >= 0:
            a = n_segments
            b = -1
            for i in range(n_segments):
                for c in range(coeffs.shape[2]):
                    if coeffs[1 + j, i, c] != 0.0:
                        a = min(a, i)
                        b = max(b, i)
            out = rows[j]
            if b < a:  # an input no segment reads
                lo[j] = 0
                hi[j] = 0
                continue
            lo[j] = first[a]
            hi[j] = last[b]
        _evaluate_segments(coeffs[1 + j], knots, t, first, last, a, b, orders, out)


@njit(**_HELPER, inline="always")
def _sample_ranges(knots, t, first, last):
    # The samples of segment i are t[first[i]:last[i]] (t sorted); the end segments also
    # take the times outside the knots, as the evaluators do.
    n_segments = knots.shape[0] - 1
    s = 0
    for i in range(n_segments):
        first[i] = s
        if i == n_segments - 1:
            s = t.shape[0]
        else:
            while s < t.shape[0] and t[s] < knots[i + 1]:
                s += 1
        last[i] = s


@njit(**_HELPER)
def _evaluate_segments(coeffs, knots, t, first, last, a, b, orders, out):
    # Derivatives 0 .. orders - 1 at the samples of segments a..b into out[r, s]: Horner's
    # rule on the coefficients of the r-th derivative, c_k * k! / (k - r)!, one step over all
    # of a segment's samples at a time (a loop LLVM vectorises).  Zero coefficients above a
    # segment's degree are skipped (exactly: 0 * x + c is c).
    degree = coeffs.shape[1] - 1
    for i in range(a, b + 1):
        start = knots[i]
        top = degree
        while top > 0 and coeffs[i, top] == 0.0:
            top -= 1
        for r in range(orders):
            if top < r:
                for s in range(first[i], last[i]):
                    out[r, s] = 0.0
                continue
            lead = coeffs[i, top] * _falling(top, r)
            for s in range(first[i], last[i]):
                out[r, s] = lead
            for k in range(top - 1, r - 1, -1):
                c = coeffs[i, k] * _falling(k, r)
                for s in range(first[i], last[i]):
                    out[r, s] = out[r, s] * (t[s] - start) + c


@njit(**_HELPER, inline="always")
def _falling(k, r):
    # k! / (k - r)!: the factor of c_k in the r-th derivative.
    f = 1.0
    for m in range(r):
        f *= k - m
    return f


@njit(**_HELPER)
def _cholesky_solve(gram, rhs, scale, u):
    # Solve gram u = rhs (its lower triangle given), equilibrated to a unit diagonal plus
    # FIT_RIDGE first; gram and rhs are overwritten.
    n = u.shape[0]
    for j in range(n):
        scale[j] = 1.0 / np.sqrt(gram[j, j]) if gram[j, j] > 0.0 else 1.0
    for j in range(n):
        for k in range(j + 1):
            gram[j, k] *= scale[j] * scale[k]
        gram[j, j] += FIT_RIDGE
        rhs[j] *= scale[j]
    for j in range(n):  # Cholesky, lower triangle in place
        for k in range(j):
            gram[j, j] -= gram[j, k] * gram[j, k]
        pivot = np.sqrt(gram[j, j])
        gram[j, j] = pivot
        for i in range(j + 1, n):
            acc = gram[i, j]
            for k in range(j):
                acc -= gram[i, k] * gram[j, k]
            gram[i, j] = acc / pivot
    for j in range(n):  # forward, then back substitution
        acc = rhs[j]
        for k in range(j):
            acc -= gram[j, k] * u[k]
        u[j] = acc / gram[j, j]
    for j in range(n - 1, -1, -1):
        acc = u[j]
        for k in range(j + 1, n):
            acc -= gram[k, j] * u[k]
        u[j] = acc / gram[j, j]
    for j in range(n):
        u[j] *= scale[j]
