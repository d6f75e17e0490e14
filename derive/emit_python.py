"""Python backend: each CasADi Function as a straight-line NumPy function.

The SX algorithm is walked instruction by instruction, as CasADi's own C
generator does, and written out with the same names and argument order as the
C. Scalars are Python floats (fast per sample); arrays in and out are NumPy,
matrices column-major like CasADi.
"""
import casadi as ca

from .banner import banner

_BINARY = {
    ca.OP_ADD: "({0} + {1})", ca.OP_SUB: "({0} - {1})", ca.OP_MUL: "({0} * {1})",
    ca.OP_DIV: "({0} / {1})", ca.OP_POW: "({0} ** {1})", ca.OP_CONSTPOW: "({0} ** {1})",
    ca.OP_ATAN2: "atan2({0}, {1})", ca.OP_FMAX: "_fmax({0}, {1})", ca.OP_FMIN: "_fmin({0}, {1})",
    ca.OP_LT: "float({0} < {1})", ca.OP_LE: "float({0} <= {1})", ca.OP_EQ: "float({0} == {1})",
    ca.OP_NE: "float({0} != {1})", ca.OP_AND: "float(bool({0}) and bool({1}))",
    ca.OP_OR: "float(bool({0}) or bool({1}))", ca.OP_IF_ELSE_ZERO: "({1} if {0} else 0.0)",
    ca.OP_COPYSIGN: "copysign({0}, {1})", ca.OP_FMOD: "fmod({0}, {1})", ca.OP_HYPOT: "hypot({0}, {1})",
}
_UNARY = {
    ca.OP_NEG: "(-{0})", ca.OP_SQ: "({0} * {0})", ca.OP_TWICE: "(2.0 * {0})", ca.OP_INV: "(1.0 / {0})",
    ca.OP_SQRT: "sqrt({0})", ca.OP_SIN: "sin({0})", ca.OP_COS: "cos({0})", ca.OP_TAN: "tan({0})",
    ca.OP_ASIN: "asin({0})", ca.OP_ACOS: "acos({0})", ca.OP_ATAN: "atan({0})", ca.OP_EXP: "exp({0})",
    ca.OP_LOG: "log({0})", ca.OP_FABS: "fabs({0})", ca.OP_NOT: "float(not {0})", ca.OP_ASSIGN: "{0}",
    ca.OP_FLOOR: "floor({0})", ca.OP_CEIL: "ceil({0})", ca.OP_SIGN: "_sign({0})",
    ca.OP_TANH: "tanh({0})", ca.OP_SINH: "sinh({0})", ca.OP_COSH: "cosh({0})",
}

_PRELUDE = '''import numpy as np
from math import acos, asin, atan, atan2, ceil, copysign, cos, cosh, exp, fabs, floor, fmod, hypot, log, sin, sinh, sqrt, tan, tanh


def _fmax(x, y):
    """C fmax: the number wins over a NaN."""
    return x if (x >= y or y != y) else y


def _fmin(x, y):
    """C fmin: the number wins over a NaN."""
    return x if (x <= y or y != y) else y


def _sign(x):
    return (x > 0) - (x < 0) if x == x else x


def _nonzeros(x, n, name):
    """x flattened column-major, as n Python floats."""
    flat = np.asarray(x, dtype=float).reshape(-1, order="F")
    if flat.size != n:
        raise ValueError(f"{name}: expected {n} values, got {flat.size}")
    return flat.tolist()


def _dense(values, shape):
    return np.array(values).reshape(shape, order="F")
'''


def _literal(value):
    return repr(float(value))


def _signature_doc(f):
    ins = ", ".join(f"{f.name_in(i)}[{f.size1_in(i)}x{f.size2_in(i)}]" for i in range(f.n_in()))
    outs = ", ".join(f"{f.name_out(i)}[{f.size1_out(i)}x{f.size2_out(i)}]" for i in range(f.n_out()))
    return f"({ins}) -> ({outs})"


def python_function(f):
    """Source of one Function as a Python function."""
    names_in = [f.name_in(i) for i in range(f.n_in())]
    lines = [f"def {f.name()}({', '.join(names_in)}):", f'    """{_signature_doc(f)}"""']
    for i, name in enumerate(names_in):
        lines.append(f"    {name} = _nonzeros({name}, {f.nnz_in(i)}, {name!r})")
    for i in range(f.n_out()):
        lines.append(f"    out{i} = [0.0] * {f.nnz_out(i)}")
    for k in range(f.n_instructions()):
        op = f.instruction_id(k)
        inputs, outputs = f.instruction_input(k), f.instruction_output(k)
        if op == ca.OP_INPUT:
            lines.append(f"    w{outputs[0]} = {names_in[inputs[0]]}[{inputs[1]}]")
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
    results = [f"_dense(out{i}, ({f.size1_out(i)}, {f.size2_out(i)}))" for i in range(f.n_out())]
    lines.append(f"    return {', '.join(results)}")
    return "\n".join(lines) + "\n"


def layout_constants(layouts):
    """LAYOUTS = {vector: {part: (offset, size)}}, as the C header's SEPAHRS_<VECTOR>_<PART>."""
    entries = ",\n".join(f"    {vector!r}: {{{', '.join(f'{p!r}: ({o}, {n})' for p, o, n in rows)}}}"
                          for vector, rows in layouts.items())
    return f"# Vector layouts of the filter kernels: {{vector: {{part: (offset, size)}}}}.\nLAYOUTS = {{\n{entries},\n}}\n"


def generate_python(functions, layouts):
    """The text of one module holding every Function and the vector layouts."""
    head = banner("#", "", "NumPy kernels, the same names and argument order as the C")
    names = ", ".join(repr(f.name()) for f in functions)
    body = "\n\n".join(python_function(f) for f in functions)
    return f"{head}{_PRELUDE}\n__all__ = [{names}]\n\n{layout_constants(layouts)}\n\n{body}"
