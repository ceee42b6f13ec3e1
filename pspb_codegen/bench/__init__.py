"""Timing comparisons: the generated kernels against the routes users would otherwise take.

Role
    ``python -m pspb_codegen bench``: one gait cycle of each paper preset
    (coefficients and 101 samples of P, V, A, J) by the kernel and by its peers
    (a NumPy linear solve, SymPy's ``lambdify``, pure Python, SciPy's
    ``BPoly``), each checked against the kernel before it is timed, beside the
    paper's Table XIV.  ``benchmarks/`` (pytest-benchmark) reuses the peers.
In
    The built-in tables, their built kernels.
Out
    A dict of medians, and its table as text.
Where new things go
    A new peer: a ``*_peer`` function in :mod:`.peers`, registered in its
    ``run``.
"""

from .peers import (
    agree,
    bpoly_peer,
    build_time,
    cycle_inputs,
    format_table,
    kernel_peer,
    lambdify_peer,
    numpy_solve_peer,
    process_start,
    pure_python_peer,
    run,
)

__all__ = [
    "agree",
    "bpoly_peer",
    "build_time",
    "cycle_inputs",
    "format_table",
    "kernel_peer",
    "lambdify_peer",
    "numpy_solve_peer",
    "process_start",
    "pure_python_peer",
    "run",
]
