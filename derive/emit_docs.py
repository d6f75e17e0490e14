"""Documentation backend: docs/derivation.md, the key equations as SymPy LaTeX.

The CasADi expressions are walked into SymPy (the same instruction walk as the
Python backend), so the document shows what the models compute, not a copy.
"""
import casadi as ca
import sympy as sp

from . import correction, errors, frames, kinematics, position_sensors, schemes
from .banner import banner

_SYMPY_BINARY = {
    ca.OP_ADD: lambda a, b: a + b, ca.OP_SUB: lambda a, b: a - b, ca.OP_MUL: lambda a, b: a * b,
    ca.OP_DIV: lambda a, b: a / b, ca.OP_POW: lambda a, b: a**b, ca.OP_CONSTPOW: lambda a, b: a**b,
    ca.OP_ATAN2: sp.atan2,
    # Guards against degenerate input (see numerics.py) are shown taking their regular branch.
    ca.OP_LT: lambda a, b: True, ca.OP_LE: lambda a, b: True,
    ca.OP_IF_ELSE_ZERO: lambda c, x: x if c else 0,
}
_SYMPY_UNARY = {
    ca.OP_NEG: lambda a: -a, ca.OP_SQ: lambda a: a**2, ca.OP_TWICE: lambda a: 2 * a, ca.OP_SQRT: sp.sqrt,
    ca.OP_SIN: sp.sin, ca.OP_COS: sp.cos, ca.OP_ASSIGN: lambda a: a,
    ca.OP_NOT: lambda c: not c,
}


def sympy_outputs(f, inputs):
    """Evaluate Function f on SymPy inputs (flat column-major lists); outputs as Matrices."""
    work, outs = {}, [[0] * f.nnz_out(i) for i in range(f.n_out())]
    for k in range(f.n_instructions()):
        op, i, o = f.instruction_id(k), f.instruction_input(k), f.instruction_output(k)
        if op == ca.OP_INPUT:
            work[o[0]] = inputs[i[0]][i[1]]
        elif op == ca.OP_OUTPUT:
            outs[o[0]][o[1]] = work[i[0]]
        elif op == ca.OP_CONST:
            work[o[0]] = sp.nsimplify(f.instruction_constant(k))
        elif op in _SYMPY_BINARY:
            work[o[0]] = _SYMPY_BINARY[op](work[i[0]], work[i[1]])
        elif op in _SYMPY_UNARY:
            work[o[0]] = _SYMPY_UNARY[op](work[i[0]])
        else:
            raise NotImplementedError(f"{f.name()}: operation {op} has no SymPy form in the docs")
    return [sp.Matrix(f.size1_out(j), f.size2_out(j), lambda r, c, j=j: outs[j][c * f.size1_out(j) + r])
            for j in range(f.n_out())]


def _matrix_symbols(name, rows, cols):
    """Flat column-major SymPy symbols name_{rc}."""
    return [sp.Symbol(f"{name}_{{{r + 1}{c + 1}}}" if cols > 1 else f"{name}_{{{r + 1}}}")
            for c in range(cols) for r in range(rows)]


def _entry(number, title, build, inputs):
    """One documented equation: CasADi build(*SX) -> expression, shown in SymPy."""
    sx = [ca.SX.sym(n, r, c) for n, r, c in inputs]
    f = ca.Function("doc", sx, [ca.densify(build(*sx))])
    symbols = [_matrix_symbols(latex_name, r, c) if r * c > 1 else [sp.Symbol(latex_name)]
               for latex_name, r, c in ((n, r, c) for n, r, c in inputs)]
    (value,) = sympy_outputs(f, symbols)
    value = value.applyfunc(sp.simplify)
    return f"### ({number}) {title}\n\n$$\n{sp.latex(value)}\n$$\n"


_C_HAT = ("\\hat{C}", 3, 3)
_K = ("k", 1, 1)


def derivation_markdown():
    """The text of docs/derivation.md."""
    entries = [
        _entry(2, "DCM from heading A, pitch theta, roll gamma",
               lambda e: frames.dcm_from_euler(e[0], e[1], e[2]), [("A_theta_gamma", 3, 1)]),
        _entry(3, "Poisson kinematics, dC/dt = Omega_b C", kinematics.dcm_rate, [("C", 3, 3), ("\\omega", 3, 1)]),
        _entry(8, "column 3 from the accelerometer (12)", position_sensors.up_column_from_accel,
               [("a", 3, 1), ("g", 1, 1)]),
        _entry(9, "column 2 from the magnetometer (13)", position_sensors.second_column_from_second_vector,
               [("m", 3, 1), ("\\hat{C}_{3}", 3, 1), ("H", 1, 1), ("Z", 1, 1)]),
        _entry(14, "accelerometer stage, K_a = k I", lambda C, a, g, k: correction.accel_stage(C, a, k * ca.SX.eye(3), g),
               [_C_HAT, ("a", 3, 1), ("g", 1, 1), _K]),
        _entry(15, "magnetometer stage, K_m = k I",
               lambda C, m, H, Z, k: correction.mag_stage(C, m, k * ca.SX.eye(3), H, Z),
               [_C_HAT, ("m", 3, 1), ("H", 1, 1), ("Z", 1, 1), _K]),
        _entry(17, "first-order error after both stages, K_a = K_m = k I",
               lambda da, dm, g, H, Z, k: errors.corrected_dcm_error_first_order(
                   k * ca.SX.eye(3), k * ca.SX.eye(3), da, dm, g, H, Z),
               [("\\Delta a", 3, 1), ("\\Delta m", 3, 1), ("g", 1, 1), ("H", 1, 1), ("Z", 1, 1), _K]),
        _entry("17, exact", "d c3 / d a of the two stages (cross term -K_m K_a / g), K_a = K_m = k I",
               lambda g, H, Z, k: errors.two_stage_error_jacobians_closed_form(
                   k * ca.SX.eye(3), k * ca.SX.eye(3), g, H, Z)[1],
               [("g", 1, 1), ("H", 1, 1), ("Z", 1, 1), _K]),
        _entry("method 2", "horizontal field m_perp = m - (m . u) u", position_sensors.horizontal_field,
               [("m", 3, 1), ("u", 3, 1)]),
    ]
    head = banner("<!--", "-->", "the derivation, equation by equation")
    intro = (
        "# Derivation\n\n"
        "Each block is the CasADi model in `derive/`, walked into SymPy and printed. "
        "Numbers are the paper's equation numbers (`../shared/spec/paper.md`). "
        "Guards against degenerate input (a zero norm, a vanishing reference component) are shown "
        "taking their regular branch. "
        f"Schemes generated: DCM {', '.join(schemes.DCM_SCHEMES)}; quaternion {', '.join(schemes.QUATERNION_SCHEMES)}.\n\n"
    )
    return head + intro + "\n".join(entries)
