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


def _entries(name, rows=3, cols=1, label=""):
    """TeX names of a matrix's entries, column-major: name_{label rc}, or name_{label r} for a column."""
    return tuple(f"{name}_{{{label}{r + 1}{c + 1}}}" if cols > 1 else f"{name}_{{{label}{r + 1}}}"
                 for c in range(cols) for r in range(rows))


def _column(name, col):
    """TeX names of column `col` (1-based) of the 3 x 3 matrix `name`: name_{1col}, name_{2col}, name_{3col}."""
    return tuple(f"{name}_{{{r + 1}{col}}}" for r in range(3))


def _entry(number, title, build, inputs, outputs):
    """One documented equation: CasADi build(*SX) -> expression, shown in SymPy, one display formula per entry.

    inputs: tuples of the TeX names of each argument's entries, column-major (a 1-tuple: a scalar; 3: a
    column; 9: a 3 x 3 matrix); outputs: the TeX names of the result's entries, column-major."""
    shape = {1: (1, 1), 3: (3, 1), 9: (3, 3)}
    sx = [ca.SX.sym(f"x{k}", *shape[len(names)]) for k, names in enumerate(inputs)]
    f = ca.Function("doc", sx, [ca.densify(build(*sx))])
    (value,) = sympy_outputs(f, [[sp.Symbol(n) for n in names] for names in inputs])
    assert len(outputs) == value.rows * value.cols, title
    formulas = [f"$$\n{outputs[c * value.rows + r]} = {sp.latex(sp.simplify(value[r, c]))}\n$$\n"
                for r in range(value.rows) for c in range(value.cols)]
    return f"### ({number}) {title}\n\n" + "\n".join(formulas)


_C_HAT = _entries("\\hat{C}", 3, 3)
_K = ("k",)


def derivation_markdown():
    """The text of docs/derivation.md."""
    entries = [
        _entry(2, "DCM from heading $A$, pitch $\\theta$, roll $\\gamma$",
               frames.dcm_from_euler, [("A",), ("\\theta",), ("\\gamma",)], _entries("C", 3, 3)),
        _entry(3, "Poisson kinematics, $\\dot{C} = \\Omega_b C$", kinematics.dcm_rate,
               [_entries("C", 3, 3), _entries("\\omega")], _entries("\\dot{C}", 3, 3)),
        _entry(8, "column 3 from the accelerometer (12)", position_sensors.up_column_from_accel,
               [_entries("a"), ("g",)], _column("\\hat{d}", 3)),
        _entry(9, "column 2 from the magnetometer (13)", position_sensors.second_column_from_second_vector,
               [_entries("m"), _column("\\hat{C}", 3), ("H",), ("Z",)], _column("\\hat{d}", 2)),
        _entry(14, "accelerometer stage, $K_a = k I$",
               lambda C, a, g, k: correction.accel_stage(C, a, k * ca.SX.eye(3), g),
               [_C_HAT, _entries("a"), ("g",), _K], _entries("C^{a}", 3, 3, "\\mathrm{cor},")),
        _entry(15, "magnetometer stage, $K_m = k I$",
               lambda C, m, H, Z, k: correction.mag_stage(C, m, k * ca.SX.eye(3), H, Z),
               [_C_HAT, _entries("m"), ("H",), ("Z",), _K], _entries("C^{m}", 3, 3, "\\mathrm{cor},")),
        _entry(17, "first-order error after both stages, $K_a = K_m = k I$",
               lambda da, dm, g, H, Z, k: errors.corrected_dcm_error_first_order(
                   k * ca.SX.eye(3), k * ca.SX.eye(3), da, dm, g, H, Z),
               [_entries("\\Delta a"), _entries("\\Delta m"), ("g",), ("H",), ("Z",), _K],
               _entries("\\Delta C", 3, 3, "\\mathrm{cor},")),
        _entry("17, exact", "$\\partial c_3 / \\partial a$ of the two stages (cross term $-K_m K_a / g$), "
                            "$K_a = K_m = k I$",
               lambda g, H, Z, k: errors.two_stage_error_jacobians_closed_form(
                   k * ca.SX.eye(3), k * ca.SX.eye(3), g, H, Z)[1],
               [("g",), ("H",), ("Z",), _K],
               tuple(f"\\frac{{\\partial C_{{\\mathrm{{cor}},{r}3}}}}{{\\partial a_{{{c}}}}}"
                     for c in (1, 2, 3) for r in (1, 2, 3))),
        _entry("method 2", "horizontal field $m_\\perp = m - (m \\cdot u)\\, u$", position_sensors.horizontal_field,
               [_entries("m"), _entries("u")], _entries("m", label="\\perp,")),
    ]
    head = banner("<!--", "-->", "the derivation, equation by equation")
    intro = (
        "# Derivation\n\n"
        "Each formula is the CasADi model in `derive/`, walked into SymPy and printed, one matrix entry at a "
        "time, row by row (entry $rc$: row $r$, column $c$). Numbers are the paper's equation numbers, written out in "
        "[paper.md](paper.md). "
        "Guards against degenerate input (a zero norm, a vanishing reference component) are shown "
        "taking their regular branch. "
        f"Schemes generated: DCM {', '.join(schemes.DCM_SCHEMES)}; quaternion {', '.join(schemes.QUATERNION_SCHEMES)}.\n\n"
    )
    return head + intro + "\n".join(entries)
