"""Python backend: each kernel as a straight-line function over Python floats.

The SX algorithm is walked instruction by instruction, as CasADi's own C generator does,
and written out with the same names and argument order as the C entry points: `params`
(read by attribute name), layouts as sequences of floats (returned as lists), plain arrays
as NumPy (column-major, as CasADi). The arithmetic is C's: where Python raises (x / 0,
sqrt(-1), exp(1000), sin(inf)) the helpers return the IEEE result, so the two backends take
the same decisions on any input.
"""
import re

import casadi as ca

from .banner import banner
from .kernels import layout_of
from .numerics import PRECISION_CONSTANTS
from .parameters import BY_NAME

_BINARY = {
    ca.OP_ADD: "({0} + {1})", ca.OP_SUB: "({0} - {1})", ca.OP_MUL: "({0} * {1})",
    ca.OP_DIV: "_div({0}, {1})", ca.OP_POW: "_pow({0}, {1})", ca.OP_CONSTPOW: "_pow({0}, {1})",
    ca.OP_ATAN2: "atan2({0}, {1})", ca.OP_FMAX: "_fmax({0}, {1})", ca.OP_FMIN: "_fmin({0}, {1})",
    ca.OP_LT: "float({0} < {1})", ca.OP_LE: "float({0} <= {1})", ca.OP_EQ: "float({0} == {1})",
    ca.OP_NE: "float({0} != {1})", ca.OP_AND: "float(bool({0}) and bool({1}))",
    ca.OP_OR: "float(bool({0}) or bool({1}))", ca.OP_IF_ELSE_ZERO: "({1} if {0} else 0.0)",
    ca.OP_COPYSIGN: "copysign({0}, {1})", ca.OP_HYPOT: "hypot({0}, {1})",
}
_UNARY = {
    ca.OP_NEG: "(-{0})", ca.OP_SQ: "({0} * {0})", ca.OP_TWICE: "(2.0 * {0})", ca.OP_INV: "_div(1.0, {0})",
    ca.OP_SQRT: "_sqrt({0})", ca.OP_SIN: "_sin({0})", ca.OP_COS: "_cos({0})", ca.OP_TAN: "_tan({0})",
    ca.OP_EXP: "_exp({0})", ca.OP_EXPM1: "_expm1({0})", ca.OP_FABS: "fabs({0})", ca.OP_NOT: "float(not {0})",
    ca.OP_ASSIGN: "{0}",
    ca.OP_FLOOR: "floor({0})", ca.OP_CEIL: "ceil({0})", ca.OP_SIGN: "_sign({0})",
}

ARITHMETIC = '''"""C's arithmetic for the generated Python kernels: where Python raises (x / 0, sqrt(-1), exp(1000),
sin(inf)), the IEEE result."""
from math import copysign, cos, exp, expm1, fabs, inf, nan, sin, sqrt, tan

import numpy as np


def _div(x, y):
    """x / y, and C's inf or NaN for y = 0."""
    if y:
        return x / y
    return nan if x != x or x == 0.0 else copysign(inf, x) * copysign(1.0, y)


def _sqrt(x):
    return sqrt(x) if x >= 0.0 else nan


def _exp(x):
    return exp(x) if x < 709.0 else (inf if x == x else nan)


def _expm1(x):
    return expm1(x) if x < 709.0 else (inf if x == x else nan)


def _pow(x, y):
    try:
        return x ** y
    except OverflowError:
        return inf
    except ZeroDivisionError:
        return inf


def _sin(x):
    return sin(x) if fabs(x) < inf else nan


def _cos(x):
    return cos(x) if fabs(x) < inf else nan


def _tan(x):
    return tan(x) if fabs(x) < inf else nan


def _fmax(x, y):
    """The C backend's fmax: a comparison."""
    return x if x > y else y


def _fmin(x, y):
    """The C backend's fmin: a comparison."""
    return x if x < y else y


def _sign(x):
    return float((x > 0) - (x < 0)) if x == x else x


def _values(x, n, name):
    """A layout as n Python floats."""
    values = [float(v) for v in x]
    if len(values) != n:
        raise ValueError(f"{name}: expected {n} values, got {len(values)}")
    return values


def _nonzeros(x, n, name):
    """An array flattened column-major, as n Python floats."""
    flat = np.asarray(x, dtype=float).reshape(-1, order="F")
    if flat.size != n:
        raise ValueError(f"{name}: expected {n} values, got {flat.size}")
    return flat.tolist()


def _dense(values, shape):
    return np.array(values).reshape(shape, order="F")
'''
_FROM_MATH = ("atan2", "ceil", "copysign", "fabs", "floor", "hypot", "inf", "nan")
_FROM_ARITHMETIC = ("_cos", "_dense", "_div", "_exp", "_expm1", "_fmax", "_fmin", "_nonzeros", "_pow", "_sign", "_sin",
                    "_sqrt", "_tan", "_values")


def _imports(body):
    """The import lines of the names a module's body uses."""
    def used(names):
        return ", ".join(n for n in names if re.search(rf"\b{n}\b", body))
    from_math = used(_FROM_MATH)
    return (f"from math import {from_math}\n\n" if from_math else "") + f"from .arithmetic import {used(_FROM_ARITHMETIC)}\n"


def _literal(value):
    value = float(value)
    if value != value:
        return "nan"
    return ("inf" if value > 0 else "(-inf)") if abs(value) == float("inf") else repr(value)


def _signature_doc(kernel):
    f = kernel.function
    def sized(name, rows, cols):
        return name if layout_of(name) or rows * cols == 1 else f"{name}[{rows}x{cols}]"
    first = len(kernel.parameters)
    ins = ", ".join(sized(f.name_in(i), f.size1_in(i), f.size2_in(i)) for i in range(first, f.n_in()))
    outs = ", ".join(sized(f.name_out(i), f.size1_out(i), f.size2_out(i)) for i in range(f.n_out()))
    reads = f"; reads params.{', '.join(n for n in kernel.parameters if n in BY_NAME)}" if any(
        n in BY_NAME for n in kernel.parameters) else ""
    return f"{kernel.doc}: ({ins}) -> ({outs}){reads}."


def _input_value(kernel, f, index, nonzero):
    """The expression of one input entry."""
    name = f.name_in(index)
    if index < len(kernel.parameters):
        if name in PRECISION_CONSTANTS:
            return _literal(PRECISION_CONSTANTS[name]["double"])
        if BY_NAME[name].kind == "bool":
            return f"(1.0 if params.{name} else 0.0)"
        return f"float(params.{name})"
    return f"{name}[{nonzero}]"


def python_function(kernel):
    """Source of one kernel as a Python function."""
    f = kernel.function
    first = len(kernel.parameters)
    names_in = ["params"] * bool(first) + [f.name_in(i) for i in range(first, f.n_in())]
    lines = [f"def {kernel.full_name}({', '.join(names_in)}):", f'    """{_signature_doc(kernel)}"""']
    for i in range(first, f.n_in()):
        name = f.name_in(i)
        convert = "_values" if layout_of(name) else "_nonzeros"
        lines.append(f"    {name} = {convert}({name}, {f.nnz_in(i)}, {name!r})")
    for j in range(f.n_out()):
        lines.append(f"    out{j} = [0.0] * {f.nnz_out(j)}")
    for k in range(f.n_instructions()):
        op = f.instruction_id(k)
        inputs, outputs = f.instruction_input(k), f.instruction_output(k)
        if op == ca.OP_INPUT:
            lines.append(f"    w{outputs[0]} = {_input_value(kernel, f, inputs[0], inputs[1])}")
        elif op == ca.OP_OUTPUT:
            lines.append(f"    out{outputs[0]}[{outputs[1]}] = w{inputs[0]}")
        elif op == ca.OP_CONST:
            lines.append(f"    w{outputs[0]} = {_literal(f.instruction_constant(k))}")
        elif op in _BINARY:
            lines.append(f"    w{outputs[0]} = " + _BINARY[op].format(f"w{inputs[0]}", f"w{inputs[1]}"))
        elif op in _UNARY:
            lines.append(f"    w{outputs[0]} = " + _UNARY[op].format(f"w{inputs[0]}"))
        else:
            raise NotImplementedError(f"{f.name()}: CasADi operation {op} has no Python form")
    results = [f"out{j}" if layout_of(f.name_out(j)) else f"_dense(out{j}, ({f.size1_out(j)}, {f.size2_out(j)}))"
               for j in range(f.n_out())]
    lines.append(f"    return {', '.join(results)}")
    return "\n".join(lines) + "\n"


def python_module(title, kernels):
    """The text of one module holding a group's kernels."""
    head = banner("#", "", title)
    names = ", ".join(repr(k.full_name) for k in kernels)
    body = "\n\n".join(python_function(k) for k in kernels)
    return f"{head}{_imports(body)}\n__all__ = [{names}]\n\n\n{body}"


def arithmetic_module():
    """The text of generated/python/arithmetic.py, the helpers every kernel module imports."""
    return banner("#", "", "the arithmetic helpers of the Python kernels") + ARITHMETIC
