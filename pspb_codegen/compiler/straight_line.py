"""Closed forms into compiled code without numba's frontend: LLVM instructions emitted directly.

The block between the two marker lines below is copied verbatim into every
generated numba module (``target_numba.shared_block``; the modules stay
self-contained, nothing in them imports this package).  Each module prints
the closed forms of its table as plain Python functions
(``_closed_form_segment_1``, ``_closed_form_phase``) and binds the
njit-callable kernel of each with :func:`_straight_line`, which its
``_solve`` calls.

Why: numba types and lowers the operations of a jitted function one at a
time, about a millisecond each, so the 4416 operations of ``656-c``'s closed
form took 5-6 s to compile on first use; emitting them as LLVM instructions
takes milliseconds, and what remains is LLVM's own work (docs/performance.md,
"Process start").  The instructions are those numba emits for the same source
(tests/test_straight_line.py checks the coefficients bit for bit against the
same source compiled by numba).
"""

from __future__ import annotations

import ast
import inspect
import operator
import textwrap

from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

# ---- shared with the generated numba modules: begin ----
_FLOAT = ir.DoubleType()
_INDEX = ir.IntType(64)
_ARITHMETIC = {ast.Add: "fadd", ast.Sub: "fsub", ast.Mult: "fmul", ast.Div: "fdiv"}


def _straight_line(closed_form, alone=False):
    """The njit-callable kernel of a closed form, emitted as LLVM instructions.

    ``closed_form`` is a plain Python function as this module prints them:
    float arguments, assignments ``name = expression`` over ``+ - * /``,
    unary minus, numbers and integer powers, and one returned tuple.  numba
    types and lowers the operations of a jitted function one at a time, about
    a millisecond each: seconds on first use for the thousands of a coupled
    table (docs/performance.md, "Process start").  The kernel returned takes the
    arguments as one tuple of floats and returns the tuple.  Its instructions
    compute each expression in the source's order of evaluation, with no
    fast-math flags (so no FMA contraction) and integer powers by squaring as
    numba computes them: the bits numba gives the same source.  Assignments
    are emitted when first needed, not in source order: shorter live ranges,
    less work for LLVM's register allocator.

    ``alone``: emit the code as an LLVM function of its own that LLVM does not
    optimise (``optnone``: its code is CSE'd already).  numba compiles a copy
    of every callee into each kernel that calls it (five for a parallel
    batch); for thousands of operations the machine code of each copy then
    takes about 0.2 s to generate instead of 0.5 s, and runs about 5 %
    slower.  The source is read when a caller is compiled, never on import
    or on a load from numba's cache.
    """
    @intrinsic
    def kernel(typingctx, inputs):
        parameters, statements, results = _parsed(closed_form)
        if inputs != types.UniTuple(types.float64, len(parameters)):
            return None
        signature = types.UniTuple(types.float64, len(results))(inputs)

        def codegen(context, builder, signature, arguments):
            values = cgutils.unpack_tuple(builder, arguments[0], len(parameters))
            if alone:
                name = closed_form.__module__ + "." + closed_form.__name__
                function = builder.module.globals.get(name) or _function(
                    builder.module, name, parameters, statements, results)
                out = cgutils.alloca_once(builder, _FLOAT, size=len(results))
                builder.call(function, [out, *values])
                computed = [builder.load(builder.gep(out, [ir.Constant(_INDEX, j)]))
                            for j in range(len(results))]
            else:
                computed = _emit(builder, parameters, values, statements, results)
            return context.make_tuple(builder, signature.return_type, computed)

        return signature, codegen

    return kernel


def _function(module, name, parameters, statements, results):
    # void name(double *out, double inputs...): out[j] = result j.
    function_type = ir.FunctionType(ir.VoidType(), [_FLOAT.as_pointer()]
                                    + [_FLOAT] * len(parameters))
    function = ir.Function(module, function_type, name=name)
    function.linkage = "internal"
    function.attributes.add("noinline")
    function.attributes.add("optnone")
    builder = ir.IRBuilder(function.append_basic_block())
    out, *values = function.args
    for j, value in enumerate(_emit(builder, parameters, values, statements, results)):
        builder.store(value, builder.gep(out, [ir.Constant(_INDEX, j)]))
    builder.ret_void()
    return function


def _parsed(closed_form):
    """(parameter names, [(name, expression)], [result expression]) of a closed form.

    The source is read from the module's file, so it is checked to be what the
    function was compiled from: a file rebuilt after the import would
    otherwise give other closed forms than the module's own.
    """
    tree = ast.parse(textwrap.dedent(inspect.getsource(closed_form)))
    compiled = [c for c in compile(tree, "<closed form>", "exec").co_consts
                if isinstance(c, type(closed_form.__code__))]
    code = closed_form.__code__
    if len(compiled) != 1 or any(getattr(compiled[0], a) != getattr(code, a) for a in (
            "co_code", "co_consts", "co_names", "co_varnames")):
        raise RuntimeError(closed_form.__module__ + "." + closed_form.__name__
                           + ": its file changed after the module was imported; "
                           "import it again in a new process")
    function = tree.body[0]
    *assignments, returned = function.body
    return ([a.arg for a in function.args.args],
            [(a.targets[0].id, a.value) for a in assignments], returned.value.elts)


def _emit(builder, parameters, inputs, statements, results):
    """Emit the assignments in the order the results first need them; the results' values."""
    values = dict(zip(parameters, inputs, strict=True))
    for name, expression in _demand_order(statements, results):
        values[name] = _instructions(builder, expression, values)
    return [_instructions(builder, r, values) for r in results]


def _demand_order(statements, results):
    # Depth first from each result in turn, without recursion (a chain of
    # assignments can be longer than Python's recursion limit).
    expressions = dict(statements)
    order = []
    done = set()
    stack = [(n, False) for r in reversed(results) for n in reversed(_names(r))]
    while stack:
        name, ready = stack.pop()
        if name in done or name not in expressions:
            continue
        if ready:
            done.add(name)
            order.append((name, expressions[name]))
        else:
            stack.append((name, True))
            stack.extend((n, False) for n in reversed(_names(expressions[name])))
    return order


def _names(expression):
    return [n.id for n in ast.walk(expression) if isinstance(n, ast.Name)]


_FOLDED = {ast.Add: operator.add, ast.Sub: operator.sub, ast.Mult: operator.mul,
           ast.Div: operator.truediv, ast.Pow: operator.pow}


def _constant(node):
    # A constant subexpression as CPython folds it before numba sees the
    # bytecode ((1/6) is 1 / 6 in double precision, -3/2 is -1.5, 2*3 is
    # 6): a Python int or float, or None if node is not constant.
    if isinstance(node, ast.Constant) and type(node.value) in (int, float):
        return node.value
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub):
        value = _constant(node.operand)
        return None if value is None else -value
    if isinstance(node, ast.BinOp) and type(node.op) in _FOLDED:
        a, b = _constant(node.left), _constant(node.right)
        return None if a is None or b is None else _FOLDED[type(node.op)](a, b)
    return None


def _instructions(builder, node, values):
    """Emit the instructions of one expression; its value."""
    number = _constant(node)
    if number is not None:
        return ir.Constant(_FLOAT, float(number))
    if isinstance(node, ast.Name):
        return values[node.id]
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub):
        return builder.fneg(_instructions(builder, node.operand, values))
    if isinstance(node, ast.BinOp) and isinstance(node.op, ast.Pow):
        exponent = _constant(node.right)
        if type(exponent) is not int:
            raise NotImplementedError("closed form: power " + ast.unparse(node))
        return _power(builder, _instructions(builder, node.left, values), exponent)
    if isinstance(node, ast.BinOp) and type(node.op) in _ARITHMETIC:
        left = _instructions(builder, node.left, values)
        right = _instructions(builder, node.right, values)
        return getattr(builder, _ARITHMETIC[type(node.op)])(left, right)
    raise NotImplementedError("closed form: " + ast.unparse(node))


def _power(builder, base, exponent):
    # numba's order for a literal exponent: r = 1; for each bit from the
    # lowest, r *= base if it is set, then base *= base.
    result = None
    power = abs(exponent)
    while power:
        if power & 1:
            result = base if result is None else builder.fmul(result, base)
        power >>= 1
        if power:
            base = builder.fmul(base, base)
    if result is None:
        result = ir.Constant(_FLOAT, 1.0)
    if exponent < 0:
        result = builder.fdiv(ir.Constant(_FLOAT, 1.0), result)
    return result
# ---- shared with the generated numba modules: end ----
