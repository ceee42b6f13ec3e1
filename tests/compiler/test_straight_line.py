"""The closed forms' path into compiled code (pspb_codegen/compiler/straight_line.py).

``_straight_line`` emits a closed form's operations as LLVM instructions
instead of letting numba type and lower them.  Its claim is exact: the
kernel gives the bits numba gives when it compiles the same source itself,
inline or as a function of its own (``alone``).  Checked here against
``numba.njit`` of the same functions, on every construct the printer emits
and on real closed forms of the generated modules.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numba import njit

from pspb_codegen.compiler.straight_line import _straight_line
from pspb_codegen.compiler.targets.numba import shared_block


def every_construct(a, b, c):
    # What SymPy's Python printer writes: integer powers (high, low, one,
    # negative), unary minus, integer and float numbers, constant fractions
    # ((1/6), (5/3), -3/2), and sums, differences, products and quotients;
    # and constant products and powers CPython folds before numba sees them.
    x0 = a**7 + 2*3*b - 2**-2*c
    x1 = (1/6)*b + (5/3)*c
    x2 = -3/2*c + x0*x1
    x3 = b**2 - a**(-3)
    return (
        x2,
        -a*x1 + 24*x3,
        (x0 - 5*b)/(c**13 + 2.5),
        a**1 - -x2,
        x3*x3/(1/3),
        a,
    )


def constant_result(a):
    return (
        a,
        0,
        (1/6),
    )


def power_of_a_non_integer(a):
    x0 = a**0.5
    return (
        x0,
    )


def call(a):
    x0 = abs(a)
    return (
        x0,
    )


def through(kernel, arity):
    """An njit function calling ``kernel`` with a tuple of ``arity`` floats."""
    if arity == 1:
        return njit(lambda a: kernel((a,)))
    return njit(lambda a, b, c: kernel((a, b, c)))


BY_NUMBA = njit(every_construct)
INLINE = through(_straight_line(every_construct), 3)
ALONE = through(_straight_line(every_construct, alone=True), 3)

finite = st.floats(-1e3, 1e3, allow_nan=False).filter(lambda x: abs(x) > 1e-3)


@settings(max_examples=200, deadline=None)
@given(finite, finite, finite)
def test_every_construct_gives_numbas_bits(a, b, c):
    expected = BY_NUMBA(a, b, c)
    for ours in (INLINE, ALONE):
        got = ours(a, b, c)
        assert np.array_equal(np.array(got), np.array(expected), equal_nan=True), (got, expected)


def test_constants_and_plain_inputs_pass_through():
    got = through(_straight_line(constant_result), 1)(2.5)
    assert got == (2.5, 0.0, 1 / 6)


@pytest.mark.parametrize("function, construct", [
    (power_of_a_non_integer, r"power a \*\* 0\.5"),
    (call, r"closed form: abs\(a\)"),
])
def test_what_it_cannot_emit_is_named(function, construct):
    with pytest.raises(Exception, match=construct):
        through(_straight_line(function), 1)(2.0)


def test_a_chain_longer_than_the_recursion_limit(tmp_path, monkeypatch):
    # Each assignment needs the one before: emitted in the order of need,
    # without recursing once per assignment.
    n = sys.getrecursionlimit() + 500
    lines = ["def chain(a):", "    x0 = a + 1"]
    lines += [f"    x{i} = x{i - 1} + 1" for i in range(1, n)]
    lines += ["    return (", f"        x{n - 1},", "    )"]
    (tmp_path / "long_chain.py").write_text("\n".join(lines) + "\n", encoding="utf-8")
    monkeypatch.syspath_prepend(str(tmp_path))
    from long_chain import chain

    for alone in (False, True):
        assert through(_straight_line(chain, alone=alone), 1)(0.5) == (n + 0.5,)


def test_real_closed_forms_give_numbas_bits(kernels):
    # A coupled phase (434-c, inline) and an uncoupled segment (656-1); their
    # inputs drawn over six decades of durations.
    rng = np.random.default_rng(5)
    for name, function in (("434-c", "_closed_form_phase"), ("656-1", "_closed_form_segment_3")):
        closed_form = getattr(kernels[name], function)
        arity = closed_form.__code__.co_argcount
        by_numba = njit(closed_form)
        parameters = ", ".join(f"v{i}" for i in range(arity))
        scope = {"kernel": getattr(kernels[name], function.replace("_closed_form", ""))}
        exec(f"def run({parameters}):\n    return kernel(({parameters},))", scope)
        ours = njit(scope["run"])
        for _ in range(200):
            values = rng.normal(size=arity) * 10
            values[:3] = 10 ** rng.uniform(-3, 3, size=3)  # durations or reciprocals first
            assert np.array_equal(np.array(ours(*values)), np.array(by_numba(*values))), name


def test_every_module_holds_the_shared_block_verbatim(kernels, all_tables):
    block = shared_block("compiler/straight_line.py")
    assert "def _straight_line(" in block and "def _power(" in block
    for name in all_tables:
        source = Path(kernels[name].__file__).read_text(encoding="utf-8")
        assert block in source, name


def test_a_file_rebuilt_after_the_import_is_refused(tmp_path, monkeypatch):
    # The kernel reads the closed form's source from the file: if the file
    # changed after the import, that source is not the function's.
    module = tmp_path / "rebuilt_form.py"
    module.write_text("def form(a):\n    x0 = a + 1\n    return (\n        x0,\n    )\n",
                      encoding="utf-8")
    monkeypatch.syspath_prepend(str(tmp_path))
    from rebuilt_form import form

    kernel = _straight_line(form)
    module.write_text("def form(a):\n    x0 = a - 1\n    return (\n        x0,\n    )\n",
                      encoding="utf-8")
    with pytest.raises(Exception, match="its file changed after the module was imported"):
        through(kernel, 1)(2.0)
