"""The runtime: generated kernel modules loaded, and what the package evaluates beside them.

Role
    :func:`load` imports a table's generated module, :func:`load_leg` the
    leg model's (numba's cache needs one stable module name per file; a
    stale or foreign module is refused);
    :func:`evaluate` samples P, V, A, J of a piecewise polynomial in NumPy, with
    nothing to compile (the analyses use it); :func:`piecewise_peaks` finds the
    exact peaks with the root finding every generated module copies;
    :func:`to_ppoly` hands a trajectory to SciPy;
    :func:`fit_batch_error` and :func:`fit_response` are the fit's inner least
    squares, on a table's batch kernel (a kernel shared by every table);
    :class:`FitScorer` the same for the many batches of one fit.
In
    A table (or its name) and a folder; ``coeffs``/``knots`` as the kernels
    return them.
Out
    Kernel modules (their API: docs/kernels.md), samples, peaks, ``PPoly``.
Where new things go
    Anything that runs or reads generated kernels without planning a gait.
    Nothing here imports the compiler: kernels are files, not objects handed over.

Names are imported on first use: ``import pspb_codegen`` (``load``,
``to_ppoly``) imports neither NumPy nor numba.
"""

from ..common import lazy_names

#: Public name -> the module of this package that defines it.
_DEFINED_IN = {
    "KernelNotBuiltError": "loading",
    "default_directory": "loading",
    "installed_directory": "loading",
    "load": "loading",
    "load_leg": "loading",
    "load_table": "loading",
    "module_name_for": "loading",
    "FitScorer": "least_squares",
    "NUMPY_EVALUATOR": "evaluation",
    "evaluate": "evaluation",
    "fit_batch_error": "least_squares",
    "fit_dispatchers": "least_squares",
    "fit_response": "least_squares",
    "piecewise_peaks": "peak_roots",
    "to_ppoly": "ppoly",
}

__all__ = sorted(_DEFINED_IN)


__getattr__ = lazy_names(__name__, _DEFINED_IN)
