"""The model's declarations in C and Python: the parameters (derive/parameters.py), the status
flags (derive/status.py), the layouts (derive/estimator.py) and the filter kernels by role.

C: generated/c/sepahrs_model.h (precision by SEPAHRS_FLOAT), and the parameters' defaults,
checks and presets plus the kernel table, which go into the filter group's source.
Python: generated/python/model.py, the same facts, a ctypes mirror of sepahrs_params, and
docs/parameters.md.
"""
import math

from . import status
from .estimator import LAYOUTS
from .kernels import FILTER_ROLES, filter_combinations, has_role
from .parameters import BY_NAME, CHOICES, GROUPS, PARAMETERS, PRESETS
from .schemes import SCHEMES_OF_FORM

CHOICE_BY_NAME = {choice.name: choice for choice in CHOICES}


def _c_literal(value):
    if math.isinf(value):
        return "(sepahrs_real)INFINITY" if value > 0 else "(sepahrs_real)-INFINITY"
    return f"(sepahrs_real){value!r}"


def _c_value(parameter, value):
    """The C expression of a parameter value."""
    if parameter.kind == "real":
        return _c_literal(value)
    if parameter.kind == "bool":
        return "1" if value else "0"
    return f"SEPAHRS_{parameter.kind.upper()}_{value.upper()}"


def _c_type(parameter):
    return {"real": "sepahrs_real", "bool": "int"}.get(parameter.kind, f"sepahrs_{parameter.kind}")


def _wrapped(text, width):
    """text as lines of at most width characters (words kept whole)."""
    lines, line = [], ""
    for word in text.split():
        if len(line) + len(word) + 1 > width and line:
            lines.append(line)
            line = word
        else:
            line = f"{line} {word}".strip()
    return lines + [line]


def _wrapped_comment(text, indent, width=110):
    """A C block comment of text, wrapped at width."""
    lines = _wrapped(text, width - len(indent) - 3)
    if len(lines) == 1:
        return f"{indent}/* {lines[0]} */"
    return f"{indent}/* " + f"\n{indent} * ".join(lines) + " */"


def describe(parameter):
    """One line: unit, range, doc, paper symbol, default."""
    default = parameter.default
    if parameter.kind == "real":
        default = "inf" if math.isinf(default) else f"{default:.6g}"
    elif parameter.kind == "bool":
        default = "true" if default else "false"
    unit = f"{parameter.unit}, " if parameter.unit != "-" else ""
    valid = f"{parameter.valid}; " if parameter.valid else ""
    symbol = f" (paper: {parameter.symbol})" if parameter.symbol else ""
    return f"{unit}{valid}{parameter.doc}{symbol}; default {default}"


def _interval_test(parameter, variable, c):
    """The C or Python test that a real value lies in its interval; NaN fails it. A closed infinite end
    needs no comparison (every number passes it, and NaN fails the other end's)."""
    low, high, low_open, high_open = parameter.interval()
    inf = "INFINITY" if c else "math.inf"
    literal = (lambda x: (inf if x > 0 else f"-{inf}") if math.isinf(x) else repr(x))
    tests = [f"{variable} {'>' if low_open else '>='} {literal(low)}" if low_open or not math.isinf(low) else "",
             f"{variable} {'<' if high_open else '<='} {literal(high)}" if high_open or not math.isinf(high) else ""]
    tests = [t for t in tests if t]
    assert tests, f"{parameter.name}: an interval with two closed infinite ends would let NaN pass"
    return (" && " if c else " and ").join(tests)


def _problem_message(parameter):
    condition = f" (with {parameter.applies_if.replace('!', 'not ')})" if parameter.applies_if else ""
    unit = f" {parameter.unit}" if parameter.unit != "-" else ""
    return f"{parameter.name} must be in {parameter.valid}{unit}{condition}"


# ---------------------------------------------------------------- C

def c_model_header(model_hash):
    """generated/c/sepahrs_model.h."""
    out = ["#ifndef SEPAHRS_MODEL_H", "#define SEPAHRS_MODEL_H", "", "#include <stdint.h>", "",
           "#ifdef __cplusplus", 'extern "C" {', "#endif", "",
           "/* The one precision switch: define SEPAHRS_FLOAT for float, double otherwise. */",
           "#ifdef SEPAHRS_FLOAT", "typedef float sepahrs_real;", "#else", "typedef double sepahrs_real;", "#endif", "",
           "/* Identifies the generated sources (a hash of them): the runtime reports it, sepahrs_model_hash(). */",
           f'#define SEPAHRS_MODEL_HASH "{model_hash}"', "",
           "/* Status: bit flags of one sample, OR-ed over the samples of a batch (derive/status.py). */",
           "typedef uint32_t sepahrs_status;", "enum {"]
    for flag in status.FLAGS:
        entry = f"    SEPAHRS_{flag.name} = {flag.value},"
        out.append(f"{entry}{' ' * max(1, 36 - len(entry))}/* {flag.doc} */")
    out += ["};", "/* Every flag's bit: a status outside it is not one the runtime returns. */",
            f"#define SEPAHRS_STATUS_ALL 0x{sum(flag.value for flag in status.FLAGS):X}u", ""]
    for choice in CHOICES:
        out.append(f"/* {choice.name} */")
        out.append("typedef enum {")
        for k, (value, doc) in enumerate(zip(choice.values, choice.docs)):
            entry = f"    SEPAHRS_{choice.name.upper()}_{value.upper()} = {k},"
            out.append(f"{entry}{' ' * max(1, 36 - len(entry))}/* {doc} */")
        out += [f"}} sepahrs_{choice.name};", ""]
    out += ["/* The filter's vectors (derive/estimator.py): the kernels take and return them whole. Each is a",
            " * struct of sepahrs_real arrays, laid out exactly as the vector (no padding: checked below). */"]
    for layout in LAYOUTS:
        out.append(_wrapped_comment(f"sepahrs_{layout.name}: {layout.doc}.", ""))
        out.append("typedef struct {")
        for part in layout.parts:
            unit = f"{part.unit}, " if part.unit != "-" else ""
            field = f"    sepahrs_real {part.name}[{part.size}];"
            out.append(f"{field}{' ' * max(1, 40 - len(field))}/* {unit}{part.doc} */")
        out += [f"}} sepahrs_{layout.name};", f"#define SEPAHRS_{layout.name.upper()}_SIZE {layout.size}",
                f"typedef char sepahrs_{layout.name}_is_packed[sizeof(sepahrs_{layout.name}) == "
                f"SEPAHRS_{layout.name.upper()}_SIZE * sizeof(sepahrs_real) ? 1 : -1];", ""]
    filters = filter_combinations()
    out += ["/* One filter the model builds: its correction scheme and the form of its state. */",
            "typedef struct {", "    sepahrs_scheme scheme;", "    sepahrs_attitude attitude;", "} sepahrs_filter_kind;",
            "/* Every filter the model builds, in its order, as the initialiser of a sepahrs_filter_kind array. */",
            "#define SEPAHRS_FILTER_KINDS { \\"]
    out += [f"    {{SEPAHRS_SCHEME_{scheme.upper()}, SEPAHRS_ATTITUDE_{form.upper()}}}"
            + ("," if k < len(filters) - 1 else "") + " \\" for k, (form, scheme) in enumerate(filters)]
    out += ["}", f"#define SEPAHRS_FILTER_COUNT {len(filters)}", ""]
    out += ["/* Parameters (derive/parameters.py, docs/parameters.md): unit, valid range, meaning, default.",
            " * sepahrs_default_params sets the defaults; a time constant tau gives the factor 1 - exp(-T / tau) per",
            " * correction interval T. */", "typedef struct {"]
    for group in GROUPS:
        out.append(f"    /* {group} */")
        for parameter in (p for p in PARAMETERS if p.group == group):
            out.append(_wrapped_comment(describe(parameter), "    "))
            out.append(f"    {_c_type(parameter)} {parameter.name};")
    out += ["} sepahrs_params;", "",
            "/* Writes the documented defaults into *params. */",
            "void sepahrs_default_params(sepahrs_params *params);", ""]
    for name in PRESETS:
        out += [f"/* The defaults with the {name.replace('_', ' ')} preset's changes (derive/parameters.py PRESETS). */",
                f"void sepahrs_{name}_params(sepahrs_params *params);", ""]
    out += ["/* NULL if every parameter is in its range, else the name of the first one that is not (its range:",
            " * the comment above, docs/parameters.md; scheme: also when it does not exist for the attitude). */",
            "const char *sepahrs_params_problem(const sepahrs_params *params);", "",
            "#ifdef __cplusplus", "}", "#endif", "", "#endif /* SEPAHRS_MODEL_H */", ""]
    return "\n".join(out)


def c_params_code():
    """The definitions of sepahrs_default_params, the presets and sepahrs_params_problem."""
    out = ["void sepahrs_default_params(sepahrs_params *params)", "{"]
    out += [f"    params->{p.name} = {_c_value(p, p.default)};" for p in PARAMETERS]
    out += ["}", ""]
    for name, changes in PRESETS.items():
        out += [f"void sepahrs_{name}_params(sepahrs_params *params)", "{", "    sepahrs_default_params(params);"]
        out += [f"    params->{key} = {_c_value(BY_NAME[key], value)};" for key, value in changes.items()]
        out += ["}", ""]
    out += ["const char *sepahrs_params_problem(const sepahrs_params *params)", "{"]
    for parameter in PARAMETERS:
        variable = f"params->{parameter.name}"
        if parameter.kind in CHOICE_BY_NAME:
            test = f"(unsigned){variable} < {len(CHOICE_BY_NAME[parameter.kind].values)}u"
        elif parameter.kind == "real":
            test = _interval_test(parameter, variable, c=True)
        else:
            continue
        if parameter.applies_if:
            flag = parameter.applies_if.lstrip("!")
            test = f"{'' if parameter.applies_if.startswith('!') else '!'}params->{flag} || ({test})"
        out += [f"    if (!({test})) {{", f'        return "{parameter.name}";', "    }"]
    combinations = " || ".join(
        f"(params->attitude == SEPAHRS_ATTITUDE_{form.upper()} && ("
        + " || ".join(f"params->scheme == SEPAHRS_SCHEME_{s.upper()}" for s in schemes) + "))"
        for form, schemes in SCHEMES_OF_FORM.items())
    out += [f"    if (!({combinations})) {{", '        return "scheme";', "    }", "    return 0;", "}", ""]
    return "\n".join(out)


def c_kernel_table_declarations(kernels_by_name):
    """The header part of the kernel table: sepahrs_filter_kernels and sepahrs_filter_kernels_of."""
    from .emit_c import declarations

    out = ["/* The filter kernels of one attitude form and scheme, by role (correct_heading NULL in the forms whose",
           " * correction runs their magnetometer channel). */", "typedef struct {"]
    for role, pattern in FILTER_ROLES.items():
        form, scheme = next((f, s) for f, s in filter_combinations() if has_role(role, f))
        kernel = kernels_by_name[pattern.format(form=form, scheme=scheme)]
        out.append(f"    void (*{role})({', '.join(declarations(kernel))});")
    out += ["} sepahrs_filter_kernels;", "",
            "/* The kernels of `attitude` with `scheme`; NULL where the scheme does not exist for the form, or is not",
            " * built in: compiled with -DSEPAHRS_ONLY_ATTITUDE=SEPAHRS_ATTITUDE_... and/or",
            " * -DSEPAHRS_ONLY_SCHEME=SEPAHRS_SCHEME_..., this file refers to one combination's kernels only (a",
            " * firmware linked with --gc-sections keeps those alone). With -DSEPAHRS_NO_MAG_CALIBRATION the",
            " * calibration kernels are not referred to (calibrate NULL: sepahrs_init refuses mag_calibration). */",
            "const sepahrs_filter_kernels *sepahrs_filter_kernels_of(sepahrs_attitude attitude, sepahrs_scheme scheme);",
            "", "/* SEPAHRS_MODEL_HASH of the generated sources this file was compiled from. */",
            "const char *sepahrs_model_hash(void);", ""]
    return "\n".join(out)


def c_kernel_table_code():
    """The definitions of the kernel table, honouring SEPAHRS_ONLY_ATTITUDE / SEPAHRS_ONLY_SCHEME."""
    out = ["#ifdef SEPAHRS_ONLY_ATTITUDE", "#define IS_BUILT_ATTITUDE(attitude) ((attitude) == SEPAHRS_ONLY_ATTITUDE)",
           "#else", "#define IS_BUILT_ATTITUDE(attitude) 1", "#endif", "#ifdef SEPAHRS_ONLY_SCHEME",
           "#define IS_BUILT_SCHEME(scheme) ((scheme) == SEPAHRS_ONLY_SCHEME)", "#else",
           "#define IS_BUILT_SCHEME(scheme) 1", "#endif", "#ifdef SEPAHRS_NO_MAG_CALIBRATION",
           "#define CALIBRATION_KERNEL(kernel) 0", "#else", "#define CALIBRATION_KERNEL(kernel) kernel", "#endif", "",
           "const sepahrs_filter_kernels *sepahrs_filter_kernels_of(sepahrs_attitude attitude, sepahrs_scheme scheme)",
           "{"]
    for form, scheme in filter_combinations():
        names = [f"sepahrs_{pattern.format(form=form, scheme=scheme)}" if has_role(role, form) else "0"
                 for role, pattern in FILTER_ROLES.items()]
        names = [f"CALIBRATION_KERNEL({name})" if role == "calibrate" else name
                 for role, name in zip(FILTER_ROLES, names)]
        out += [f"    static const sepahrs_filter_kernels {form}_{scheme} = {{", "        " + ",\n        ".join(names),
                "    };"]
    for form, scheme in filter_combinations():
        a, s = f"SEPAHRS_ATTITUDE_{form.upper()}", f"SEPAHRS_SCHEME_{scheme.upper()}"
        out += [f"    if (attitude == {a} && scheme == {s}) {{",
                f"        return IS_BUILT_ATTITUDE({a}) && IS_BUILT_SCHEME({s}) ? &{form}_{scheme} : 0;", "    }"]
    out += ["    return 0;", "}", "", "const char *sepahrs_model_hash(void)", "{", "    return SEPAHRS_MODEL_HASH;",
            "}", ""]
    return "\n".join(out)


# ---------------------------------------------------------------- Python

def _py_value(parameter, value):
    if parameter.kind == "real":
        return "math.inf" if math.isinf(value) else repr(float(value))
    return repr(value)


def python_model(model_hash):
    """generated/python/model.py."""
    out = ['"""The model\'s declarations: parameters, status flags, layouts, the filter kernels by role."""',
           "import ctypes", "import enum", "import math", "from dataclasses import dataclass", "", "",
           f'MODEL_HASH = "{model_hash}"', ""]
    out += ["# Enumerations: their values in order (the C enums').", "CHOICES = {"]
    out += [f"    {choice.name!r}: {choice.values!r}," for choice in CHOICES]
    out += ["}", f"SCHEMES_OF_FORM = {dict(SCHEMES_OF_FORM)!r}", ""]
    out += ["", "@dataclass(frozen=True)", "class Params:",
            '    """The estimator\'s parameters, the fields of the C sepahrs_params (docs/parameters.md).', ""]
    for group in GROUPS:
        out.append(f"    {group}:")
        for parameter in (p for p in PARAMETERS if p.group == group):
            lines = _wrapped(f"{parameter.name}: {describe(parameter)}", 100)
            out += [f"      {lines[0]}"] + [f"          {line}" for line in lines[1:]]
    out += ['    """']
    for parameter in PARAMETERS:
        kind = {"real": "float", "bool": "bool"}.get(parameter.kind, "str")
        out.append(f"    {parameter.name}: {kind} = {_py_value(parameter, parameter.default)}")
    out += ["", "", "# Per parameter: (kind: 'real', 'bool' or a CHOICES key, unit, valid range, doc).", "PARAMETERS = {"]
    out += [f"    {p.name!r}: ({p.kind!r}, {p.unit!r}, {p.valid!r}, {p.doc!r})," for p in PARAMETERS]
    out += ["}", "", "# Parameters that differ from the defaults, by preset.", "PRESETS = {"]
    for name, changes in PRESETS.items():
        out.append(f"    {name!r}: {{" + ", ".join(f"{k!r}: {_py_value(BY_NAME[k], v)}" for k, v in changes.items())
                   + "},")
    out += ["}", "", "", "def params_problem(p):", '    """None if every parameter is in its range, else a message naming the '
            'first one that is not (sepahrs_params_problem)."""']
    for parameter in PARAMETERS:
        variable = f"p.{parameter.name}"
        if parameter.kind in CHOICE_BY_NAME:
            test = f"{variable} in CHOICES[{parameter.kind!r}]"
            message = f"f\"{parameter.name} must be one of {', '.join(CHOICE_BY_NAME[parameter.kind].values)}, " \
                      f"not {{{variable}!r}}\""
        elif parameter.kind == "real":
            test = _interval_test(parameter, variable, c=False)
            message = f"f\"{_problem_message(parameter)}, got {{{variable}!r}}\""
        else:
            continue
        if parameter.applies_if:
            flag = parameter.applies_if.lstrip("!")
            test = f"{'' if parameter.applies_if.startswith('!') else 'not '}p.{flag} or ({test})"
        out += [f"    if not ({test}):", f"        return {message}"]
    out += ["    if p.scheme not in SCHEMES_OF_FORM[p.attitude]:",
            "        forms = ' or '.join(repr(form) for form, kept in SCHEMES_OF_FORM.items() if p.scheme in kept)",
            "        return (f\"scheme {p.scheme!r} needs attitude {forms} (attitude {p.attitude!r} keeps \"",
            "                f\"{', '.join(SCHEMES_OF_FORM[p.attitude])})\")",
            "    return None", "", ""]
    out += ["class Status(enum.IntFlag):", '    """Status flags of one sample (derive/status.py): the C SEPAHRS_* values."""']
    out += [f"    {flag.name} = {flag.value}  # {flag.doc}" for flag in status.FLAGS]
    out += ["", "", "# The flags that reject (part of) a sample, with the reason strict mode reports.", "REJECTIONS = {"]
    out += [f"    Status.{flag.name}: {flag.rejection!r}," for flag in status.FLAGS if flag.rejection]
    out += ["}", "", "# The filter's vectors: {layout: {part: (offset, size)}} (derive/estimator.py).", "LAYOUTS = {"]
    for layout in LAYOUTS:
        out.append(f"    {layout.name!r}: {{" + ", ".join(f"{part.name!r}: ({offset}, {part.size})"
                                                       for part, offset in layout.offsets()) + "},")
    out += ["}", "SIZES = {name: sum(size for _, size in parts.values()) for name, parts in LAYOUTS.items()}", ""]
    out += ["# The filter kernels' names by (attitude, scheme) and role (their module: generated/python/filter.py).",
            "FILTER_KERNELS = {"]
    for form, scheme in filter_combinations():
        out.append(f"    ({form!r}, {scheme!r}): {{" + ", ".join(
            f"{role!r}: 'sepahrs_{pattern.format(form=form, scheme=scheme)}'" for role, pattern in FILTER_ROLES.items()
            if has_role(role, form))
            + "},")
    out += ["}", "", "", "class CParams(ctypes.Structure):",
            '    """The C sepahrs_params in double precision, field by field (enums and booleans are C ints)."""',
            "    _fields_ = ["]
    out += [f"        ({p.name!r}, ctypes.{'c_double' if p.kind == 'real' else 'c_int'})," for p in PARAMETERS]
    out += ["    ]", ""]
    return "\n".join(out)


def parameters_markdown():
    """docs/parameters.md."""
    out = ["# Parameters", "",
           "Every parameter of the estimator, from `derive/parameters.py` (the C `sepahrs_params`, the Python "
           "`Estimator(...)` keywords and `Params`). A time constant tau gives the factor 1 - exp(-T / tau) per "
           "correction interval T; a range is an interval in the parameter's unit, and NaN is never valid. "
           "The defaults were chosen on BROAD (docs/results.md) and may not suit other sensors.", ""]
    for group in GROUPS:
        out += [f"## {group.capitalize()}", "", "| name | type | unit | valid | default | meaning |",
                "|---|---|---|---|---|---|"]
        for p in (p for p in PARAMETERS if p.group == group):
            kind = p.kind if p.kind in ("real", "bool") else " / ".join(CHOICE_BY_NAME[p.kind].values)
            default = describe(p).rsplit("; default ", 1)[1]
            valid = p.valid + (f" if {p.applies_if.replace('!', 'not ')}" if p.applies_if else "")
            symbol = f" (paper: {p.symbol})" if p.symbol else ""
            out.append(f"| `{p.name}` | {kind} | {p.unit} | {valid} | {default} | {p.doc}{symbol} |")
        out.append("")
    out += ["## Presets", ""]
    for name, changes in PRESETS.items():
        out.append(f"- `{name}`: " + ", ".join(f"{k} = {v}" for k, v in changes.items()))
    out += ["", "## Status flags", "", "| bit | name | meaning |", "|---:|---|---|"]
    out += [f"| {flag.value} | `{flag.name}` | {flag.doc} |" for flag in status.FLAGS]
    out.append("")
    return "\n".join(out)

