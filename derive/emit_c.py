"""C99 backend: CasADi's code generator for the arithmetic, typed entry points around it.

CasADi writes each kernel as `casadi_fN(const casadi_real** arg, casadi_real** res, ...)` plus
metadata functions. Only the straight-line bodies are kept (as static functions, so the
compiler inlines each into its one caller), with CasADi's helpers replaced by static ones
(fmax and fmin as comparisons: no library call); every kernel gets a typed, named entry point:
layouts as pointers to their structs, the parameters read from `sepahrs_params` by name, plain
arrays with their sizes. Reordering or renaming an argument in the model changes the types
and names the runtime must pass: its build fails instead of passing the wrong data.

The single-precision file is the same code with every maths call renamed to its `f` form
and every literal given an `f` suffix, so nothing is promoted to double.
"""
import os
import re
import tempfile

import casadi as ca

from .kernels import layout_of
from .numerics import PRECISION_CONSTANTS
from .parameters import BY_NAME

PRECISIONS = ("double", "float")

_MATH_CALL = re.compile(
    r"\b(sin|cos|tan|asin|acos|atan|atan2|sinh|cosh|tanh|sqrt|fabs|fmax|fmin|fmod|exp|log|pow|floor|ceil|copysign|erf|hypot|log1p|expm1)\("
)
_FLOAT_LITERAL = re.compile(r"(?<![\w.])(\d+\.\d*(?:[eE][+-]?\d+)?|\d+[eE][+-]?\d+)(?![\w.])")
_BODY = re.compile(r"/\* (\w+):\(.*?\)->\(.*?\) \*/\n"
                   r"static int (casadi_f\d+)\(const casadi_real\*\* arg, casadi_real\*\* res, casadi_int\* iw, "
                   r"casadi_real\* w, int mem\) \{\n(.*?)\n  return 0;\n\}\n", re.S)
_HELPER = re.compile(r"^#define casadi_(\w+) CASADI_PREFIX\(\w+\)$", re.M)
_OPTIONAL_INPUT = re.compile(r"arg\[(\d+)\]\? arg\[\1\]\[(\d+)\] : 0")
_OPTIONAL_OUTPUT = re.compile(r"if \(res\[(\d+)\]!=0\) ")

# CasADi's helpers, as static functions (inlined). fmax and fmin are comparisons, one instruction each
# (maxsd, minsd, vmaxnm...), not C99's library calls: the model gives them no NaN where the result is used
# (inputs are checked first), and the Python backend makes the same comparisons.
HELPERS = {
    "sq": "static casadi_real casadi_sq(casadi_real x) { return x * x; }",
    "fabs": "static casadi_real casadi_fabs(casadi_real x) { return fabs(x); }",
    "fmax": "static casadi_real casadi_fmax(casadi_real x, casadi_real y) { return x > y ? x : y; }",
    "fmin": "static casadi_real casadi_fmin(casadi_real x, casadi_real y) { return x < y ? x : y; }",
    "sign": "static casadi_real casadi_sign(casadi_real x) { return x < 0 ? -1 : x > 0 ? 1 : x; }",
    "expm1": "static casadi_real casadi_expm1(casadi_real x) { return expm1(x); }",
    "inf": "#define casadi_inf INFINITY",
}


def casadi_code(functions):
    """CasADi's C for the functions (double precision, no NULL-checked metadata needed)."""
    options = {"casadi_real": "double", "casadi_int": "int", "with_mem": False, "verbose": False}
    with tempfile.TemporaryDirectory() as tmp:
        cwd = os.getcwd()
        os.chdir(tmp)
        try:
            generator = ca.CodeGenerator("kernels.c", options)
            for f in functions:
                generator.add(f)
            generator.generate()
            return open("kernels.c").read()
        finally:
            os.chdir(cwd)


def kernel_bodies(code):
    """({function name: straight-line body}, [helpers used]) of CasADi's C; every argument pointer valid."""
    bodies = {}
    for name, _, body in _BODY.findall(code):
        assert not re.search(r"\bcasadi_f\d|\biw\b|\bw\[", body), f"{name}: not a straight-line body"
        bodies[name] = _OPTIONAL_OUTPUT.sub("", _OPTIONAL_INPUT.sub(r"arg[\1][\2]", body))
    helpers = [h for h in _HELPER.findall(code) if not re.fullmatch(r"[fs]\d+", h)]
    helpers += ["inf"] * any("casadi_inf" in body for body in bodies.values())
    unknown = sorted(set(helpers) - set(HELPERS))
    assert not unknown, f"CasADi uses helpers emit_c.py does not define: {unknown}"
    return bodies, helpers


def c_type(name):
    """The C type of a layout name (`filter_next` -> sepahrs_filter), or None."""
    layout = layout_of(name)
    return None if layout is None else f"sepahrs_{layout.name}"


def declarations(kernel):
    """The C parameters of a kernel's entry point, in order: params, the other inputs, the outputs."""
    f = kernel.function
    out = ["const sepahrs_params *params"] if kernel.parameters else []
    for i in range(len(kernel.parameters), f.n_in()):
        name, size = f.name_in(i), f.nnz_in(i)
        out.append(f"const {c_type(name)} *{name}" if c_type(name) else
                   f"sepahrs_real {name}" if size == 1 else f"const sepahrs_real {name}[{size}]")
    for j in range(f.n_out()):
        name, size = f.name_out(j), f.nnz_out(j)
        out.append(f"{c_type(name)} *{name}" if c_type(name) else
                   f"sepahrs_real *{name}" if size == 1 else f"sepahrs_real {name}[{size}]")
    return out


def prototype(kernel):
    return f"void {kernel.full_name}({', '.join(declarations(kernel))})"


def header_comment(kernel):
    """The entry point's comment: what it computes, its inputs and outputs, the parameters it reads."""
    f = kernel.function
    def sized(name, size):
        return name if size == 1 or c_type(name) else f"{name}[{size}]"
    plain = [sized(f.name_in(i), f.nnz_in(i)) for i in range(len(kernel.parameters), f.n_in())]
    outs = [sized(f.name_out(j), f.nnz_out(j)) for j in range(f.n_out())]
    lines = [f"{kernel.name}: {kernel.doc}.", f"({', '.join(plain)}) -> ({', '.join(outs)})"]
    params = [n for n in kernel.parameters if n in BY_NAME]
    if params:
        lines.append("reads params->" + ", ".join(params))
    return "/* " + "\n * ".join(lines) + " */"


def _body_function(kernel, body):
    return (f"static void {kernel.name}_body(const casadi_real **arg, casadi_real **res)\n{{\n{body}\n}}\n")


def _entry_point(kernel, precision):
    """The typed entry point: the argument arrays of the body, filled by name; the body inlines here."""
    f = kernel.function
    lines, inputs = [], []
    for i, name in enumerate(f.name_in(i) for i in range(f.n_in())):
        if i < len(kernel.parameters):
            if name in PRECISION_CONSTANTS:
                lines.append(f"    static const casadi_real {name} = {PRECISION_CONSTANTS[name][precision]!r};")
                inputs.append(f"&{name}")
            elif BY_NAME[name].kind == "bool":
                lines.append(f"    const casadi_real {name} = params->{name} ? 1 : 0;")
                inputs.append(f"&{name}")
            else:
                inputs.append(f"&params->{name}")
        elif c_type(name):
            inputs.append(f"(const casadi_real *){name}")
        else:
            inputs.append(f"&{name}" if f.nnz_in(i) == 1 else name)
    outputs = [f"(casadi_real *){f.name_out(j)}" if c_type(f.name_out(j)) else f.name_out(j) for j in range(f.n_out())]
    lines.append(f"    const casadi_real *arg[{len(inputs)}];")
    lines.append(f"    casadi_real *res[{len(outputs)}];")
    lines += [f"    arg[{i}] = {value};" for i, value in enumerate(inputs)]
    lines += [f"    res[{j}] = {value};" for j, value in enumerate(outputs)]
    lines.append(f"    {kernel.name}_body(arg, res);")
    return prototype(kernel) + "\n{\n" + "\n".join(lines) + "\n}\n"


def _single_precision(code):
    """Rename maths calls to their float forms and suffix literals with f."""
    return _FLOAT_LITERAL.sub(r"\1f", _MATH_CALL.sub(r"\1f(", code))


def precision_guard(basename, precision):
    """An #error unless the file is compiled with the precision its name says (SEPAHRS_FLOAT or not), and with
    IEEE NaN and inf (the kernels' checks test for them; -ffast-math would fold them away)."""
    test = "#ifndef SEPAHRS_FLOAT" if precision == "float" else "#ifdef SEPAHRS_FLOAT"
    flag = "with -DSEPAHRS_FLOAT" if precision == "float" else "without -DSEPAHRS_FLOAT"
    return (f'{test}\n#error "{basename}_{precision}.c is the {precision} build: compile it {flag}"\n#endif\n'
            "#if defined(__FINITE_MATH_ONLY__) && __FINITE_MATH_ONLY__\n"
            f'#error "{basename}_{precision}.c needs IEEE NaN and inf: compile it without -ffast-math or '
            '-ffinite-math-only"\n#endif\n')


def group_source(basename, kernels, precision, extra=""):
    """The text of <basename>_<precision>.c: the bodies and entry points of a group's kernels (+ extra code)."""
    bodies, helpers = kernel_bodies(casadi_code([k.function for k in kernels]))
    parts = [precision_guard(basename, precision), f'#include "{basename}.h"\n', "#include <math.h>\n",
             "#define casadi_real sepahrs_real\n", "\n".join(HELPERS[h] for h in helpers) + "\n"]
    for kernel in kernels:
        parts.append(_body_function(kernel, bodies[kernel.full_name]))
        parts.append(_entry_point(kernel, precision))
    if extra:
        parts.append(extra)
    code = "\n".join(parts)
    return _single_precision(code) if precision == "float" else code


def group_header(basename, title, kernels, extra=""):
    """The text of <basename>.h: the entry points' prototypes, for either precision."""
    guard = basename.upper() + "_H"
    lines = [f"#ifndef {guard}", f"#define {guard}", "", '#include "sepahrs_model.h"', "", "#ifdef __cplusplus",
             'extern "C" {', "#endif", "", f"/* {title} */", ""]
    for kernel in kernels:
        lines += [header_comment(kernel), prototype(kernel) + ";", ""]
    if extra:
        lines += [extra]
    lines += ["#ifdef __cplusplus", "}", "#endif", "", f"#endif /* {guard} */", ""]
    return "\n".join(lines)
