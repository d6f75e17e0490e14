"""C99 backend: CasADi's code generator, in double and in single precision.

CasADi writes `casadi_real` code with double-precision maths calls and
literals; the single-precision variant is the same code with `casadi_real`
set to float, every maths call renamed to its `f` form and every literal
given an `f` suffix, so nothing is promoted to double.
"""
import os
import re
import tempfile

import casadi as ca

from .banner import banner

PRECISIONS = ("double", "float")

_MATH_CALL = re.compile(
    r"\b(sin|cos|tan|asin|acos|atan|atan2|sinh|cosh|tanh|sqrt|fabs|fmax|fmin|fmod|exp|log|pow|floor|ceil|copysign|erf|hypot|log1p|expm1)\("
)
_FLOAT_LITERAL = re.compile(r"(?<![\w.])(\d+\.\d*(?:[eE][+-]?\d+)?|\d+[eE][+-]?\d+)(?![\w.])")


_KERNEL_BODY = re.compile(r"(static int casadi_f\d+\(const casadi_real\*\* arg, casadi_real\*\* res, casadi_int\* iw, casadi_real\* w, int mem\) \{\n)")
_RELEASE_BODY = re.compile(r"(_release\(int mem\) \{\n)")


_OPTIONAL_INPUT = re.compile(r"arg\[(\d+)\]\? arg\[\1\]\[(\d+)\] : 0")
_OPTIONAL_OUTPUT = re.compile(r"if \(res\[(\d+)\]!=0\) ")


def _with_required_arguments(code):
    """Drop CasADi's per-element NULL checks of arg[i] and res[j] (a third of the
    instructions of a small kernel): every argument pointer must be valid."""
    return _OPTIONAL_OUTPUT.sub("", _OPTIONAL_INPUT.sub(r"arg[\1][\2]", code))


def _without_unused_parameters(code):
    """Mark CasADi's unused work and memory arguments, for -Wextra -Werror."""
    code = _KERNEL_BODY.sub(r"\1  (void)iw; (void)w; (void)mem;\n", code)
    return _RELEASE_BODY.sub(r"\1  (void)mem;\n", code)


def _single_precision(code):
    """Rename maths calls to their float forms and suffix literals with f."""
    return _FLOAT_LITERAL.sub(r"\1f", _MATH_CALL.sub(r"\1f(", code))


def _with_include_guard(header, basename):
    guard = basename.upper() + "_H"
    return f"#ifndef {guard}\n#define {guard}\n{header}#endif /* {guard} */\n"


def layout_macros(layouts):
    """#defines of each vector layout: SEPAHRS_<VECTOR>_SIZE and SEPAHRS_<VECTOR>_<PART> offsets."""
    lines = ["/* Vector layouts of the filter kernels (offsets into each vector). */"]
    for vector, rows in layouts.items():
        lines.append(f"#define SEPAHRS_{vector.upper()}_SIZE {sum(size for _, _, size in rows)}")
        lines += [f"#define SEPAHRS_{vector.upper()}_{part.upper()} {offset}" for part, offset, _ in rows]
    return "\n".join(lines) + "\n"


def precision_selector(basename):
    """The header a program includes: float kernels with -DSEPAHRS_FLOAT, else double."""
    return banner("/*", " */", "the kernel header for the chosen precision") + (
        f"#ifndef {basename.upper()}_H\n#define {basename.upper()}_H\n"
        "#ifdef SEPAHRS_FLOAT\n"
        f'#include "{basename}_float.h"\n'
        "#else\n"
        f'#include "{basename}_double.h"\n'
        "#endif\n"
        f"#endif /* {basename.upper()}_H */\n")


def generate_c(functions, layouts, basename, precision):
    """{filename: text} of `basename.c` and `basename.h` for the given precision."""
    options = {
        "with_header": True,
        "casadi_real": precision,
        "casadi_int": "int",
        "with_mem": False,
        "verbose": False,
    }
    with tempfile.TemporaryDirectory() as tmp:
        cwd = os.getcwd()
        os.chdir(tmp)
        try:
            generator = ca.CodeGenerator(basename + ".c", options)
            for f in functions:
                generator.add(f)
            generator.generate()
            texts = {name: open(name).read() for name in (basename + ".c", basename + ".h")}
        finally:
            os.chdir(cwd)
    head = banner("/*", " */", f"C99 kernels, {precision} precision. Every arg[i] and res[j] must point to "
                  "valid storage (no NULL: CasADi's optional arguments are removed for speed)")
    out = {}
    for name, text in texts.items():
        text = _with_required_arguments(_without_unused_parameters(text))
        if name.endswith(".h"):
            text = _with_include_guard(text + layout_macros(layouts), basename)
        if precision == "float":
            text = _single_precision(text)
        out[name] = head + text
    return out
