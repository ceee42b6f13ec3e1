"""Exact peaks of piecewise polynomials: the root finding every numba module shares.

The block between the two marker lines below is the peaks algorithm of the
generated numba modules: the numba target copies it verbatim into every
module (``target_numba.shared_block``; the modules stay self-contained,
nothing in them imports this package), and this package's own analyses
(``report``, ``limits``, the limit screen of ``fit``) call
:func:`piecewise_peaks`, which runs the same functions.  The modules'
``peaks`` and :func:`piecewise_peaks` therefore give the same numbers bit for
bit (tests/test_peak_roots.py), while numba compiles the package's copy once
per machine instead of once per table: a ``report`` of the ten built-in
tables used to compile ten copies of these functions, 1.45 s of CPU each
(docs/performance.md).

The algorithm (docs/kernels.md, "Peaks"): each segment is worked in
normalised time s = tau / T on [0, 1].  Its derivatives q_k (k = d-1 .. 1)
get their real roots in (0, 1) from the top down: the roots of q_(k+1) split
[0, 1] into pieces on which q_k is monotone, and a piece whose ends differ in
sign holds exactly one root of q_k, refined by Newton's method safeguarded
with bisection.  The extrema of derivative r are then among the segment's two
ends (both one-sided limits at every knot) and the roots of q_(r+1).
"""

from __future__ import annotations

import numpy as np
from numba import njit

# The generated modules' options for compiled-only helpers (their preamble
# defines the same dicts under the same names, and says why every flag is set).
_HELPER = {"cache": True, "error_model": "numpy", "fastmath": False, "_nrt": True,
           "no_cpython_wrapper": True, "no_cfunc_wrapper": True}
_CONTRACT = {**_HELPER, "fastmath": {"contract"}}

# Rows of the scratch tables at least: the extrema of J need the roots of q_4.
MIN_ROWS = 5

# ---- shared with the generated numba modules: begin ----
# Enough for full precision: a bisection step at least every second step.
_MAX_ROOT_STEPS = 200
# Newton has converged when its step is within 4 ulps of the root: any
# further step would only follow the rounding noise of the polynomial.
_RESOLUTION = 8.881784197001252e-16  # 4 * 2.0 ** -52


@njit(**_CONTRACT)
def _horner(a, m, x):
    # Value of sum_{i <= m} a[i] x**i.
    value = a[m]
    for i in range(m - 1, -1, -1):
        value = value * x + a[i]
    return value


@njit(**_CONTRACT)
def _horner_slope(a, m, x):
    # Value and slope of sum_{i <= m} a[i] x**i.
    value = a[m]
    slope = 0.0
    for i in range(m - 1, -1, -1):
        slope = slope * x + value
        value = value * x + a[i]
    return value, slope


@njit(**_HELPER)
def _refine_root(a, m, lo, hi, f_lo, f_hi):
    # The root of q (coefficients a[:m + 1]) in (lo, hi), where q is
    # monotone and q(lo) = f_lo, q(hi) = f_hi have opposite signs, to full
    # precision.  Start from the secant point (regula falsi).
    negative_lo = f_lo < 0.0
    x = lo + (hi - lo) * (f_lo / (f_lo - f_hi))
    if not lo < x < hi:
        x = 0.5 * (lo + hi)
    step = hi - lo
    last_step = step
    for _ in range(_MAX_ROOT_STEPS):
        f, slope = _horner_slope(a, m, x)
        if f == 0.0:
            return x
        if (f < 0.0) == negative_lo:
            lo = x
        else:
            hi = x
        newton = slope != 0.0
        if newton:
            dx = f / slope
            x_new = x - dx
            if abs(dx) <= _RESOLUTION * x:  # converged (x > lo >= 0)
                return x
            # Accept Newton only inside the bracket and when it converges
            # at least as fast as bisection would.
            newton = lo < x_new < hi and abs(dx) <= 0.5 * abs(last_step)
        if newton:
            last_step = step
            step = dx
        else:
            x_new = 0.5 * (lo + hi)
            if x_new <= lo or x_new >= hi:  # the bracket is two neighbouring floats
                return x
            last_step = step
            step = hi - lo
        x = x_new
    return x


@njit(**_CONTRACT)
def _one_segment_peaks(c, duration, q, roots, counts, out):
    # Normalised derivatives q[k, :] (coefficients of s**i in d^k/ds^k),
    # up to the segment's effective degree d.
    rows = q.shape[0]
    d = c.shape[0] - 1
    while d > 0 and c[d] == 0.0:
        d -= 1
    scale = 1.0
    for j in range(d + 1):
        q[0, j] = c[j] * scale
        scale *= duration
    for k in range(1, rows):
        if k > d:
            q[k, 0] = 0.0
        for i in range(d - k + 1):
            q[k, i] = (i + 1) * q[k - 1, i + 1]
    for k in range(rows):
        counts[k] = 0
    # Roots of q_k in (0, 1) from those of q_(k+1); q_d is constant.
    for k in range(d - 1, 0, -1):
        m = d - k
        a = 0.0
        f_a = q[k, 0]
        count = 0
        for p in range(counts[k + 1] + 1):
            b = roots[k + 1, p] if p < counts[k + 1] else 1.0
            f_b = _horner(q[k], m, b)
            if f_a == 0.0:
                if a > 0.0:  # an interior zero: keep it as a piece boundary
                    roots[k, count] = a
                    count += 1
            elif f_b != 0.0 and (f_a < 0.0) != (f_b < 0.0):
                roots[k, count] = _refine_root(q[k], m, a, b, f_a, f_b)
                count += 1
            a = b
            f_a = f_b
        counts[k] = count
    # Extrema of derivative r: the ends and the roots of q_(r+1).  (Comparisons,
    # not min/max: numba compiles an implementation of each builtin per type.)
    h = 1.0 / duration
    h_r = 1.0
    for r in range(4):
        m = d - r if d > r else 0
        low = q[r, 0]
        high = low
        for p in range(-1, counts[r + 1]):
            value = _horner(q[r], m, 1.0 if p < 0 else roots[r + 1, p])
            if value < low:
                low = value
            if value > high:
                high = value
        out[r, 0] = low * h_r
        out[r, 1] = high * h_r
        h_r *= h
# ---- shared with the generated numba modules: end ----


@njit(cache=True, error_model="numpy", fastmath=False, _nrt=True)
def _peaks_of_each(coeffs_b, knots_b, out_b):
    # out_b[s]: the (4, 2) peaks of trajectory s; scratch shared by all.
    rows = max(coeffs_b.shape[2], MIN_ROWS)
    q = np.empty((rows, rows))
    roots = np.empty((rows, rows))
    counts = np.empty(rows, np.int64)
    one = np.empty((4, 2))
    for s in range(knots_b.shape[0]):
        out = out_b[s]
        for i in range(knots_b.shape[1] - 1):
            _one_segment_peaks(coeffs_b[s, i], knots_b[s, i + 1] - knots_b[s, i], q, roots,
                               counts, one)
            for r in range(4):
                if i == 0 or one[r, 0] < out[r, 0]:
                    out[r, 0] = one[r, 0]
                if i == 0 or one[r, 1] > out[r, 1]:
                    out[r, 1] = one[r, 1]


def piecewise_peaks(coeffs: np.ndarray, knots: np.ndarray) -> np.ndarray:
    """Exact (min, max) of P, V, A, J over ``[knots[0], knots[-1]]``: (..., 4, 2).

    The same numbers as the ``peaks`` of the module whose ``coefficients``
    gave ``coeffs`` (row ``r`` is the minimum and maximum of derivative r);
    leading dimensions are many trajectories at once.

    Parameters
    ----------
    coeffs : ndarray, shape (..., n_knots - 1, n_coeffs)
        ``coeffs[..., i, j]`` is the coefficient of ``(t - knots[..., i])**j``
        on segment i.
    knots : ndarray, shape (..., n_knots)
        Strictly increasing.

    Raises
    ------
    ValueError
        If the shapes do not match or an entry is not finite.
    """
    coeffs = np.asarray(coeffs, dtype=np.float64)
    knots = np.asarray(knots, dtype=np.float64)
    if (knots.ndim < 1 or coeffs.ndim != knots.ndim + 1 or knots.shape[-1] < 2
            or coeffs.shape[:-1] != (*knots.shape[:-1], knots.shape[-1] - 1)):
        raise ValueError(f"piecewise_peaks: coefficients of shape {coeffs.shape} do not fit "
                         f"knots of shape {knots.shape}")
    if not (np.isfinite(coeffs).all() and np.isfinite(knots).all()
            and (np.diff(knots) > 0).all()):
        raise ValueError("piecewise_peaks: coefficients and knots must be finite, the knots "
                         "increasing")
    lead = knots.shape[:-1]
    out = np.empty((*lead, 4, 2))
    _peaks_of_each(np.ascontiguousarray(coeffs.reshape(-1, *coeffs.shape[-2:])),
                   np.ascontiguousarray(knots.reshape(-1, knots.shape[-1])),
                   out.reshape(-1, 4, 2))
    return out
