"""The fit's inner least squares: many candidate knot sets scored, the free inputs solved for each.

For fixed knots a trajectory is linear in its inputs (states and interior
values), so its samples are ``base + Σ_j u_j response[j]``: ``base`` with
every free input zero, ``response[j]`` free input ``j`` alone (every other
input zero).  The fit (:mod:`pspb_codegen.design.fit_search`) searches the
knots; for each candidate the free inputs ``u`` are those minimising the
weighted squared error to the target (variable projection).

The work splits in two halves:

- the **table's** half: the coefficients of ``1 + n_free`` trajectories per
  candidate (the given inputs with the free ones zero, then each free input
  alone), by the module's ``_unchecked_coefficients_batch``, a loop over its
  closed forms;
- the **shared** half: those polynomials sampled (only the segments each
  input reaches, only the weighted orders), the equilibrated normal
  equations, their Cholesky solve and the error: the same for every table,
  compiled here once per machine (numba's cache) instead of once per table
  module.  The generated modules used to carry a copy of both halves each:
  5–7 s of compilation per table on first use (docs/performance.md, "Issues 27 and 29").

Both entry points check every input before any work and raise the kernel
module's ``KernelArgumentError`` (a ValueError), one line naming the argument.
"""

from __future__ import annotations

from dataclasses import dataclass
from types import ModuleType

import numpy as np

from .projection import FIT_RIDGE, project_batch, sample_responses

__all__ = ["FIT_RIDGE", "FitScorer", "fit_batch_error", "fit_dispatchers", "fit_response"]


def fit_response(kernel, knots, states, interior, free_states, free_interior, t):
    """Samples of one trajectory as an affine map of its free inputs, for fixed knots.

    Parameters
    ----------
    kernel : module
        The table's generated kernel module (:func:`pspb_codegen.load`).
    knots, states, interior : array_like
        As the module's ``trajectory`` takes them; the entries that are not
        free are used as given; the free ones are replaced (but must be finite).
    free_states : array_like of int, shape (n_s, 2)
        Rows ``(knot, derivative order)`` of the free states.
    free_interior : array_like of int, shape (n_i,)
        Indices of the free interior values.
    t : array_like, shape (n_t,)
        Sorted sample times.

    Returns
    -------
    base : ndarray, shape (n_t, 4)
        P, V, A, J with every free input zero.
    response : ndarray, shape (n_s + n_i, n_t, 4)
        The samples of each free input alone (states entries first), so that
        the trajectory is ``base + Σ_j u_j response[j]``.
    """
    error_type = kernel.KernelArgumentError
    knots_b = _real(error_type, "knots", knots, 1)[None]
    states_b = _real(error_type, "states", states, 2)[None]
    interior_b = _real(error_type, "interior", interior, 1)[None]
    inputs = _checked(kernel, knots_b, states_b, interior_b, free_states, free_interior, t)
    knots_b, _, interior_b, free_states, free_interior, t = inputs
    units = _unit_inputs(kernel.STATE_COLUMNS, knots_b.shape[1], interior_b.shape[1],
                         free_states, free_interior)
    coeffs = _unit_coefficients(kernel, *inputs[:5], *units)
    n_free, n_t = coeffs.shape[1] - 1, t.shape[0]
    base = np.empty((4, n_t))
    rows = np.zeros((n_free, 4, n_t))
    sample_responses(coeffs[0], knots_b[0], t, 4, np.empty(knots_b.shape[1] - 1, np.int64),
                      np.empty(knots_b.shape[1] - 1, np.int64), base, rows,
                      np.empty(n_free, np.int64), np.empty(n_free, np.int64))
    return base.T.copy(), rows.transpose(0, 2, 1).copy()


def fit_batch_error(kernel, knots_b, states_b, interior_b, free_states, free_interior, t,
                    target, weights, solution_b):
    """Score many candidate knot sets, the free inputs solved by least squares for each.

    For each trajectory ``b`` the free inputs ``u`` (named as in
    :func:`fit_response`) minimise ``E = Σ_r weights[r] Σ_s (x[s, r] − target[s, r])²``
    over the samples ``x`` (n_t, 4) of P, V, A, J at the sorted times ``t``,
    the other inputs taken from ``states_b[b]`` and ``interior_b[b]``.  The
    normal equations are equilibrated to a unit diagonal plus
    :data:`FIT_RIDGE` and solved by Cholesky; ``E`` is evaluated from the
    samples, not from the normal equations.

    Parameters
    ----------
    kernel : module
        The table's generated kernel module.
    knots_b, states_b, interior_b : array_like
        The candidates, as the module's ``evaluate_batch`` takes them.
    free_states, free_interior, t : array_like
        As for :func:`fit_response`.
    target : array_like, shape (n_t, 4)
        The samples fitted.
    weights : array_like, shape (4,)
        Non-negative weight of each order; the orders after the last non-zero
        one are not evaluated.
    solution_b : ndarray, shape (n_traj, n_free)
        Writeable C-contiguous float64: receives each candidate's ``u``.

    Returns
    -------
    ndarray, shape (n_traj,)
        ``E`` of each candidate.
    """
    t = np.ascontiguousarray(_real(kernel.KernelArgumentError, "t", t, 1))
    knots_b, states_b, interior_b = _screened_batch(kernel, knots_b, states_b, interior_b, t)
    scorer = FitScorer.checked(kernel, knots_b.shape[1], interior_b.shape[1], free_states,
                               free_interior, t, target, weights)
    n_traj = knots_b.shape[0]
    if not (isinstance(solution_b, np.ndarray) and solution_b.dtype == np.float64
            and solution_b.flags.c_contiguous and solution_b.flags.writeable
            and solution_b.shape == (n_traj, scorer.n_free)):
        raise kernel.KernelArgumentError(
            f"solution_b: expected a writeable C-contiguous float64 array of shape "
            f"({n_traj}, {scorer.n_free}), got {_described(solution_b)}")
    return scorer.project(knots_b, states_b, interior_b, solution_b)


@dataclass(frozen=True, eq=False)
class FitScorer:
    """:func:`fit_batch_error` for the many batches of one fit: what they share checked once.

    A fit scores thousands of candidate batches with the same free inputs,
    times, target and weights; checking those and building the unit inputs
    (each free input alone) again for every batch cost more than the
    least squares of a single candidate.  Make one with :meth:`checked`;
    calling it checks only the batch.

    Attributes
    ----------
    kernel : module
        The table's generated kernel module.
    n_knots, n_interior : int
        The knots and interior values of every candidate.
    free_states, free_interior, t : ndarray
        As :func:`fit_response` takes them, checked.
    target : ndarray
        ``(4, n_t)``: the target's P, V, A, J, each order's samples contiguous.
    weights : ndarray
        ``(4,)``, non-negative.
    orders : int
        1 + the last weighted order (the orders after it are not evaluated).
    unit_states, unit_interior : ndarray
        ``(n_free, n_knots, columns)`` and ``(n_free, n_interior)``: free input
        ``j`` alone (the unit-input trajectories of :func:`fit_batch_error`).
    """

    kernel: ModuleType
    n_knots: int
    n_interior: int
    free_states: np.ndarray
    free_interior: np.ndarray
    t: np.ndarray
    target: np.ndarray
    weights: np.ndarray
    orders: int
    unit_states: np.ndarray
    unit_interior: np.ndarray

    @classmethod
    def checked(cls, kernel, n_knots: int, n_interior: int, free_states, free_interior, t,
                target, weights) -> FitScorer:
        """The scorer of candidates with ``n_knots`` knots and ``n_interior`` interior values.

        Raises
        ------
        KernelArgumentError
            The kernel module's (a ValueError): one line naming the argument.
        """
        error_type = kernel.KernelArgumentError
        free_states, free_interior, t = _fixed_inputs(kernel, n_knots, n_interior, free_states,
                                                      free_interior, t)
        target = _finite_array(error_type, "target", target, (t.shape[0], 4))
        weights = _finite_array(error_type, "weights", weights, (4,))
        if (weights < 0.0).any():
            raise error_type(f"weights: entry {int(np.argmax(weights < 0.0))} is negative")
        nonzero = np.flatnonzero(weights)
        units = _unit_inputs(kernel.STATE_COLUMNS, n_knots, n_interior, free_states,
                             free_interior)
        return cls(kernel, n_knots, n_interior, free_states, free_interior, t,
                   np.ascontiguousarray(target.T), weights,
                   int(nonzero[-1]) + 1 if nonzero.size else 1, *units)

    @property
    def n_free(self) -> int:
        """The free inputs solved for each candidate."""
        return self.unit_states.shape[0]

    def __call__(self, knots_b, states_b, interior_b) -> tuple[np.ndarray, np.ndarray]:
        """``(error, solution)`` of each candidate, as :func:`fit_batch_error` gives them.

        Raises
        ------
        KernelArgumentError
            As :func:`fit_batch_error`, for a batch it would refuse.
        """
        knots_b, states_b, interior_b = _screened_batch(self.kernel, knots_b, states_b,
                                                        interior_b, self.t)
        for name, given, expected in (("knots_b", knots_b.shape[1], self.n_knots),
                                      ("interior_b", interior_b.shape[1], self.n_interior)):
            if given != expected:  # a batch the module takes, but not this scorer's
                raise self.kernel.KernelArgumentError(
                    f"{name}: this scorer's candidates have {expected} columns, got {given}")
        solution = np.empty((knots_b.shape[0], self.n_free))
        return self.project(knots_b, states_b, interior_b, solution), solution

    def project(self, knots_b, states_b, interior_b, solution_b) -> np.ndarray:
        """The least squares of a checked batch: each candidate's error; ``u`` into
        ``solution_b``."""
        coeffs = _unit_coefficients(self.kernel, knots_b, states_b, interior_b,
                                    self.free_states, self.free_interior,
                                    self.unit_states, self.unit_interior)
        n_traj, n_t, n_free = knots_b.shape[0], self.t.shape[0], self.n_free
        n_segments = self.n_knots - 1
        error = np.empty(n_traj)
        project_batch(coeffs, knots_b, self.t, self.target, self.weights, self.orders,
                      solution_b, error, np.empty(n_segments, np.int64),
                      np.empty(n_segments, np.int64), np.empty((4, n_t)),
                      np.empty((n_free, 4, n_t)), np.empty(n_free, np.int64),
                      np.empty(n_free, np.int64), np.empty((n_free, n_free)),
                      np.empty(n_free), np.empty(n_free))
        return error


def fit_dispatchers(kernel) -> tuple:
    """The numba functions a fit compiles on first use: ``kernel``'s part, then the shared one.

    For telling whether numba's cache holds them (``fit`` says when it
    compiles); an entry is ``None`` where the module has no such function.
    """
    return getattr(kernel, "_unchecked_coefficients_batch", None), project_batch


def _checked(kernel, knots_b, states_b, interior_b, free_states, free_interior, t):
    """The inputs as arrays (float64, the indices int64), every one checked: the batch
    (:func:`_screened_batch`), then the free inputs and the order of the times."""
    t = np.ascontiguousarray(_real(kernel.KernelArgumentError, "t", t, 1))
    knots_b, states_b, interior_b = _screened_batch(kernel, knots_b, states_b, interior_b, t)
    free_states, free_interior, t = _fixed_inputs(kernel, knots_b.shape[1], interior_b.shape[1],
                                                  free_states, free_interior, t)
    return knots_b, states_b, interior_b, free_states, free_interior, t


def _screened_batch(kernel, knots_b, states_b, interior_b, t):
    """The batch as float64 arrays (knots and interior C-contiguous), checked.

    Screened in NumPy first; a batch that fails the screen goes to the
    module's ``evaluate_batch_into``, whose checks name the argument and the
    trajectory (and raise, unless a sum of finite values overflowed).
    """
    error_type = kernel.KernelArgumentError
    knots_b = np.ascontiguousarray(_real(error_type, "knots_b", knots_b, 2))
    states_b = _real(error_type, "states_b", states_b, 3)
    interior_b = np.ascontiguousarray(_real(error_type, "interior_b", interior_b, 2))
    if not _batch_passes(kernel, knots_b, states_b, interior_b, t):
        kernel.evaluate_batch_into(knots_b, states_b, interior_b, t,
                                   np.empty((knots_b.shape[0], t.shape[0], 4)))
    return knots_b, states_b, interior_b


def _fixed_inputs(kernel, n_knots, n_interior, free_states, free_interior, t):
    """The free inputs (int64) and the sorted times, checked against ``n_knots`` knots and
    ``n_interior`` interior values (the times' shape and finiteness: by the batch's checks)."""
    error_type = kernel.KernelArgumentError
    t = np.ascontiguousarray(_real(error_type, "t", t, 1))
    free_states = _indices(error_type, "free_states", free_states, 2)
    free_interior = _indices(error_type, "free_interior", free_interior, 1)
    if free_states.shape[1] != 2:
        raise error_type("free_states: expected shape (n, 2) of (knot, derivative order)")
    bad = ((free_states[:, 0] < 0) | (free_states[:, 0] >= n_knots)
           | (free_states[:, 1] < 0) | (free_states[:, 1] >= kernel.STATE_COLUMNS))
    if bad.any():
        raise error_type(f"free_states: entry {int(np.argmax(bad))} is outside the states")
    bad = (free_interior < 0) | (free_interior >= n_interior)
    if bad.any():
        raise error_type(f"free_interior: entry {int(np.argmax(bad))} is outside interior")
    with np.errstate(invalid="ignore"):
        unsorted = ~(t[:-1] <= t[1:]) & np.isfinite(t[:-1]) & np.isfinite(t[1:])
    if unsorted.any():
        raise error_type(f"t: must be sorted for a fit (entry {int(np.argmax(unsorted)) + 1})")
    return free_states, free_interior, t


def _unit_inputs(columns: int, n_knots: int, n_interior: int, free_states: np.ndarray,
                 free_interior: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(n_free, n_knots, columns)`` states and ``(n_free, n_interior)`` interior values:
    row ``j`` is free input ``j`` at 1, every other input 0 (states entries first)."""
    n_s, n_free = free_states.shape[0], free_states.shape[0] + free_interior.shape[0]
    states = np.zeros((n_free, n_knots, columns))
    states[np.arange(n_s), free_states[:, 0], free_states[:, 1]] = 1.0
    interior = np.zeros((n_free, n_interior))
    interior[np.arange(n_s, n_free), free_interior] = 1.0
    return states, interior


def _unit_coefficients(kernel, knots_b, states_b, interior_b, free_states, free_interior,
                       unit_states, unit_interior):
    """The coefficients ``(n_traj, 1 + n_free, n_segments, degree + 1)`` of checked inputs.

    Entry ``[b, 0]`` is candidate ``b`` with its free inputs zero, ``[b, 1 + j]``
    free input ``j`` alone on the same knots (``unit_*``: :func:`_unit_inputs`).
    """
    (n_traj, n_knots), n_interior = knots_b.shape, interior_b.shape[1]
    n_rows, columns = 1 + unit_states.shape[0], kernel.STATE_COLUMNS
    states = np.empty((n_traj, n_rows, n_knots, columns))
    states[:, 1:] = unit_states
    states[:, 0] = states_b[:, :n_knots, :columns]
    states[:, 0, free_states[:, 0], free_states[:, 1]] = 0.0
    interior = np.empty((n_traj, n_rows, n_interior))
    interior[:, 1:] = unit_interior
    interior[:, 0] = interior_b
    interior[:, 0, free_interior] = 0.0
    n_all = n_traj * n_rows
    coeffs = np.empty((n_traj, n_rows, n_knots - 1, kernel.MAX_DEGREE + 1))
    kernel._unchecked_coefficients_batch(
        np.repeat(knots_b, n_rows, axis=0), states.reshape(n_all, n_knots, columns),
        interior.reshape(n_all, n_interior), coeffs.reshape(n_all, n_knots - 1, -1))
    return coeffs


def _batch_passes(kernel, knots_b, states_b, interior_b, t) -> bool:
    """Whether the module's batch checks pass (NumPy; a sum that overflows says no).

    The shapes and the times as the module's own Python entries screen them
    (``_batch_shapes_pass``), then the values those leave to the loops.
    """
    if not kernel._batch_shapes_pass(knots_b, states_b, interior_b, t):
        return False
    read = states_b[:, :knots_b.shape[1], :kernel.STATE_COLUMNS]
    with np.errstate(invalid="ignore", over="ignore"):  # a sum with an inf or NaN is not finite
        finite = all(np.isfinite(x.sum()) for x in (knots_b, read, interior_b))
        return bool(finite and (knots_b[:, 1:] > knots_b[:, :-1]).all())


def _real(error_type, name, value, ndim):
    """``value`` as a float64 array of real numbers with ``ndim`` dimensions, or refused."""
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise error_type(f"{name}: expected a {ndim}-D array of real numbers, "
                         f"got {_described(value)}") from None
    if array.ndim != ndim:
        raise error_type(f"{name}: expected a {ndim}-D array of real numbers, "
                         f"got {_described(value)}")
    return array


def _finite_array(error_type, name, value, shape):
    """``value`` as a C-contiguous float64 array of ``shape``, every entry finite."""
    array = np.ascontiguousarray(_real(error_type, name, value, len(shape)))
    if array.shape != shape:
        expected = "(" + ", ".join(str(n) for n in shape) + ("," if len(shape) == 1 else "") + ")"
        raise error_type(f"{name}: expected shape {expected}, got {array.shape}")
    bad = ~np.isfinite(array)
    if bad.any():
        index = ", ".join(str(int(i)) for i in np.argwhere(bad)[0])
        raise error_type(f"{name}: entry [{index}] is not finite")
    return array


def _indices(error_type, name, value, ndim):
    """``value`` as a C-contiguous int64 array with ``ndim`` dimensions, or refused."""
    array = np.asarray(value)
    if array.size == 0:
        array = array.astype(np.int64)
    if array.dtype.kind not in "iu" or array.ndim != ndim:
        raise error_type(f"{name}: expected a {ndim}-D array of integers, got {_described(value)}")
    return np.ascontiguousarray(array, dtype=np.int64)


def _described(value) -> str:
    if isinstance(value, np.ndarray):
        return f"a {value.ndim}-D {value.dtype} array of shape {value.shape}"
    return f"a {type(value).__name__}"
