"""The numba target: one kernel module per table, and the output folder's ``__init__.py``.

Expressions are printed by SymPy's Python code printer; every piece of user
text (descriptions, sources) enters the generated code only through the
``pyrepr`` filter, i.e. as a ``repr`` literal, which is valid and inert.

:data:`PUBLIC_KERNELS` is the table of the module's public kernels: each entry
makes a pair of Python entry points, ``NAME`` (allocates its output with
NumPy) and ``NAME_into`` (fills the caller's), which convert or refuse their
arguments by the entry's :class:`KernelArgument` specs, plus
``njit_kernels.NAME`` and ``njit_kernels.NAME_into`` for njit callers.  The
kernel group's template defines the njit functions ``_jit_NAME`` and
``_jit_NAME_into``.  A new kernel is one more entry.
"""

from __future__ import annotations

import ast
from dataclasses import dataclass
from functools import partial
from importlib import resources

from sympy.printing.pycode import PythonCodePrinter

from ..render import BlockCode, Target


@dataclass(frozen=True)
class KernelArgument:
    """An array argument of a public kernel, as its Python entry checks it.

    Attributes
    ----------
    name : str
        The parameter's name.
    ndim : int
        Its number of dimensions (the kernels take C-contiguous float64 arrays).
    shape : str
        Its shape as messages show it; ``{state_columns}``, ``{n_coeffs}`` and
        ``{n_interior}`` are replaced by the table's numbers.
    """

    name: str
    ndim: int
    shape: str


@dataclass(frozen=True)
class PublicKernel:
    """A public pair ``NAME(inputs)`` / ``NAME_into(inputs, out)`` of the numba module.

    Attributes
    ----------
    name : str
        The allocating entry's name; the other is ``NAME_into``.
    inputs : tuple of KernelArgument
        The arguments before ``out``.
    out : KernelArgument
        The output, which ``NAME`` allocates.
    out_shape : str
        Python expression of ``out``'s shape in terms of the inputs (arrays
        of the right dimensions) and the module's constants.
    summary : str
        First line of ``NAME``'s docstring.
    runner : str
        Empty, or the module's Python function through which ``NAME`` and
        ``NAME_into`` run: ``runner(chunks, checked, inputs, out, out_shape,
        scratch_shapes)`` with the entries of the group's unchecked loop
        over chunks ``_unchecked_NAME_chunks`` and of the checked
        ``_jit_NAME_into`` (which names the culprit).  For kernels whose
        checks cost more to compile than the work (the batch).
    scratch_shapes : tuple of str
        Python expressions (in terms of the inputs) of the shapes of the 2-D
        scratch arrays that the runner gives each thread; the loop takes
        them after ``out`` and the dirt per chunk, then its range of chunks.
    """

    name: str
    inputs: tuple[KernelArgument, ...]
    out: KernelArgument
    out_shape: str
    summary: str
    runner: str = ""
    scratch_shapes: tuple[str, ...] = ()


KNOTS = KernelArgument("knots", 1, "(n_knots,)")
STATES = KernelArgument("states", 2, "(n_knots, >= {state_columns})")
INTERIOR = KernelArgument("interior", 1, "(n_phases * {n_interior},)")
TIMES = KernelArgument("t", 1, "(n_t,)")
COEFFS = KernelArgument("coeffs", 2, "(n_knots - 1, {n_coeffs})")
KNOTS_B = KernelArgument("knots_b", 2, "(n_traj, n_knots)")
STATES_B = KernelArgument("states_b", 3, "(n_traj, n_knots, >= {state_columns})")
INTERIOR_B = KernelArgument("interior_b", 2, "(n_traj, n_phases * {n_interior})")
SAMPLES_OUT = KernelArgument("out", 2, "(n_t, 4)")
BATCH = (KNOTS_B, STATES_B, INTERIOR_B, TIMES)
#: Each batch thread's coefficients (n_knots - 1, MAX_DEGREE + 1) (numba_batch.py.j2).
BATCH_COEFFS = "(knots_b.shape[1] - 1, MAX_DEGREE + 1)"

PUBLIC_KERNELS = (
    PublicKernel("coefficients", (KNOTS, STATES, INTERIOR),
                 KernelArgument("out", 2, "(n_knots - 1, {n_coeffs})"),
                 "(knots.shape[0] - 1, MAX_DEGREE + 1)",
                 "Coefficients (n_segments, MAX_DEGREE + 1) of the trajectory."),
    PublicKernel("evaluate", (COEFFS, KNOTS, TIMES), SAMPLES_OUT, "(t.shape[0], 4)",
                 "P, V, A, J (columns) at each time of ``t`` (rows): (n_t, 4)."),
    PublicKernel("trajectory", (KNOTS, STATES, INTERIOR, TIMES), SAMPLES_OUT, "(t.shape[0], 4)",
                 "``evaluate(coefficients(knots, states, interior), knots, t)`` in one call."),
    PublicKernel("evaluate_batch", BATCH, KernelArgument("out", 3, "(n_traj, n_t, 4)"),
                 "(knots_b.shape[0], t.shape[0], 4)",
                 "P, V, A, J of many trajectories, in parallel: (n_traj, n_t, 4).",
                 runner="_run_batch", scratch_shapes=(BATCH_COEFFS,)),
    PublicKernel("evaluate_batch_sum", BATCH, KernelArgument("out", 2, "(n_traj, 4)"),
                 "(knots_b.shape[0], 4)",
                 "P, V, A, J of many trajectories summed over ``t``, in parallel: (n_traj, 4).",
                 runner="_run_batch", scratch_shapes=(BATCH_COEFFS, "(4, t.shape[0])")),
    PublicKernel("peaks", (COEFFS, KNOTS), KernelArgument("out", 2, "(4, 2)"), "(4, 2)",
                 "Exact (min, max) of P, V, A, J over [knots[0], knots[-1]]: (4, 2)."),
    PublicKernel("segment_peaks", (COEFFS, KNOTS), KernelArgument("out", 3, "(n_knots - 1, 4, 2)"),
                 "(knots.shape[0] - 1, 4, 2)",
                 "Exact (min, max) of P, V, A, J on each segment: (n_segments, 4, 2)."),
)


def shared_block(module_file: str) -> str:
    """The marked block of a package module that every generated module copies.

    ``module_file`` is the module's path in the package:
    ``kernels/peak_roots.py`` (the peaks algorithm) and
    ``compiler/straight_line.py`` (the closed forms' path into compiled code).
    Read as text, not imported: that would import numba into every build.
    """
    text = resources.files("pspb_codegen").joinpath(*module_file.split("/")).read_text("utf-8")
    begin = "# ---- shared with the generated numba modules: begin ----\n"
    end = "# ---- shared with the generated numba modules: end ----\n"
    return text[text.index(begin) + len(begin):text.index(end)].strip("\n")


def python_comment_text(text: str) -> str:
    """User text made inert in a ``#`` comment: one line, control characters escaped."""
    one_line = " ".join(text.split())  # every line break Python knows is whitespace to split
    return "".join(c if c.isprintable() else repr(c)[1:-1] for c in one_line)


def operation_count(block: BlockCode) -> int:
    """Arithmetic operations of a printed block: what its closed form compiles to."""
    texts = [rhs for _, rhs in block.subexpressions] + [rhs for _, _, rhs in block.coefficients]
    return sum(isinstance(node, (ast.BinOp, ast.UnaryOp))
               for text in texts for node in ast.walk(ast.parse(text, mode="eval")))


#: A closed form of more operations than this is compiled as an LLVM function
#: of its own, unoptimised (``straight_line._straight_line``, ``alone``).
COMPILED_ALONE_ABOVE = 1000


NUMBA = Target(
    name="python",
    printer=partial(PythonCodePrinter, {"fully_qualified_modules": False, "standard": "python3"}),
    files=(("{table.module_name}.py", "numba_module.py.j2"),),
    header="header.py.j2",
    package_files=(("__init__.py", "package_init.py.j2"),),
    leg_files=(("leg_model.py", "numba_leg.py.j2"),),
    filters=(("pyrepr", repr), ("pycomment", python_comment_text),
             ("operations", operation_count)),
    context=(("public_kernels", PUBLIC_KERNELS),
             ("peak_roots", shared_block("kernels/peak_roots.py")),
             ("straight_line_block", shared_block("compiler/straight_line.py")),
             ("compiled_alone_above", COMPILED_ALONE_ABOVE)),
)
