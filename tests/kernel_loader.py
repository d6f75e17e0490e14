"""Compile the generated C with the system compiler and call its typed entry points via ctypes.

Each group (generated/c/sepahrs_<group>_<precision>.c) is compiled once per precision with the
strict flags, and the three objects are linked into one shared library. A kernel is called by
its typed C signature, built here from the model's kernel list (derive/kernels.py): the
parameters as a `sepahrs_params` struct of the library's precision, layouts and arrays by
pointer, 1x1 inputs by value, outputs into fresh arrays. A C signature that disagreed with
the model would read or write the wrong memory and fail the comparisons.
"""
import ctypes
import os
import shutil
import subprocess
from pathlib import Path

import numpy as np

from sepahrs.derive.kernels import GROUPS, all_kernels, layout_of
from sepahrs.derive.numerics import PRECISION_CONSTANTS
from sepahrs.generated.python.model import CHOICES, PARAMETERS

GENERATED_C = Path(__file__).resolve().parent.parent / "generated" / "c"
PRECISIONS = ("double", "float")
STRICT_FLAGS = ("-std=c99", "-pedantic", "-Wall", "-Wextra", "-Werror", "-O2")
FLOAT_STRICT_FLAGS = ("-Wdouble-promotion", "-Wfloat-conversion")
_CTYPES = {"double": ctypes.c_double, "float": ctypes.c_float}
_NUMPY = {"double": np.float64, "float": np.float32}
KERNELS = {k.full_name: k for k in all_kernels()}


def find_compiler():
    """Path of the C compiler ($CC, else cc, gcc, clang), or None."""
    for candidate in (os.environ.get("CC"), "cc", "gcc", "clang"):
        if candidate and shutil.which(candidate):
            return shutil.which(candidate)
    return None


def source_path(group, precision):
    return GENERATED_C / f"sepahrs_{group}_{precision}.c"


def strict_flags(precision):
    """C99, pedantic, all warnings as errors, plus no silent double promotion for float."""
    return STRICT_FLAGS + (FLOAT_STRICT_FLAGS if precision == "float" else ()) + (
        ("-DSEPAHRS_FLOAT",) if precision == "float" else ())


def run(command):
    return subprocess.run(command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


class Build:
    """One precision's compile: the strict compile of each group and the shared library linked from them."""

    def __init__(self, precision, commands, returncode, diagnostics, objects, library):
        self.precision = precision
        self.commands = commands        # the strict compile command lines
        self.returncode = returncode    # 0 if every strict compile succeeded
        self.diagnostics = diagnostics  # everything the compiler printed
        self.objects = objects          # {group: object file}
        self.library = library          # path of the shared library


def compile_libraries(compiler, out_dir):
    """{precision: Build}: every group compiled with the strict flags and -fPIC, linked with -shared."""
    out_dir = Path(out_dir)
    builds = {}
    for precision in PRECISIONS:
        objects, commands, diagnostics, returncode = {}, [], "", 0
        for group in GROUPS:
            obj = out_dir / f"sepahrs_{group}_{precision}.o"
            command = [compiler, *strict_flags(precision), f"-I{GENERATED_C}", "-fPIC", "-c",
                       str(source_path(group, precision)), "-o", str(obj)]
            result = run(command)
            commands.append(" ".join(command))
            diagnostics += result.stdout
            returncode |= result.returncode
            objects[group] = obj
        if returncode != 0:
            raise RuntimeError(f"the generated C does not compile strictly:\n{diagnostics}")
        library = out_dir / f"libsepahrs_{precision}.so"
        linked = run([compiler, "-shared", *map(str, objects.values()), "-lm", "-o", str(library)])
        if linked.returncode != 0:
            raise RuntimeError(f"linking {library} failed:\n{linked.stdout}")
        builds[precision] = Build(precision, commands, returncode, diagnostics, objects, library)
    return builds


def params_structure(precision):
    """sepahrs_params in the given precision (enums and booleans are C ints)."""
    real = _CTYPES[precision]
    return type(f"Params_{precision}", (ctypes.Structure,), {
        "_fields_": [(name, real if kind == "real" else ctypes.c_int) for name, (kind, *_) in PARAMETERS.items()]})


def c_params(params, precision):
    """A Params as the C struct of the precision."""
    values = {name: (CHOICES[kind].index(getattr(params, name)) if kind in CHOICES else getattr(params, name))
              for name, (kind, *_) in PARAMETERS.items()}
    return params_structure(precision)(**values)


def model_inputs(kernel, params, inputs, precision="double"):
    """The CasADi Function's inputs of a kernel called as (params, *inputs) or (*inputs): each parameter it
    reads by value (the precision constants of `precision`), then the inputs."""
    if not kernel.parameters:
        return list(inputs)
    values = [PRECISION_CONSTANTS[n][precision] if n in PRECISION_CONSTANTS else float(getattr(params, n))
              for n in kernel.parameters]
    return values + list(inputs)


class KernelLibrary:
    """A compiled library of every generated kernel, in one precision."""

    def __init__(self, path, precision):
        self.precision = precision
        self.real = _CTYPES[precision]
        self.dtype = _NUMPY[precision]
        self.lib = ctypes.CDLL(str(path))

    def has(self, name):
        return hasattr(self.lib, name)

    def call(self, name, *arguments):
        """Outputs of kernel `name` as float64 arrays shaped as the model's; called as the generated Python
        kernel is: (params, *inputs) if it reads parameters, else (*inputs)."""
        kernel = KERNELS[name]
        f = kernel.function
        first = len(kernel.parameters)
        c_arguments = []
        if first:
            params, arguments = arguments[0], arguments[1:]
            c_arguments.append(ctypes.byref(c_params(params, self.precision)))
        if len(arguments) != f.n_in() - first:
            raise TypeError(f"{name}: expected {f.n_in() - first} inputs, got {len(arguments)}")
        keep = []
        for i, x in zip(range(first, f.n_in()), arguments):
            flat = np.ascontiguousarray(np.asarray(x, dtype=np.float64).reshape(-1, order="F"), dtype=self.dtype)
            if flat.size != f.nnz_in(i):
                raise ValueError(f"{name}: input {f.name_in(i)} needs {f.nnz_in(i)} values, got {flat.size}")
            keep.append(flat)
            by_value = f.nnz_in(i) == 1 and layout_of(f.name_in(i)) is None
            c_arguments.append(self.real(flat[0]) if by_value else flat.ctypes.data_as(ctypes.POINTER(self.real)))
        outs = [np.full(f.nnz_out(j), np.nan, dtype=self.dtype) for j in range(f.n_out())]
        c_arguments += [o.ctypes.data_as(ctypes.POINTER(self.real)) for o in outs]
        entry = getattr(self.lib, name)
        entry.restype = None
        entry(*c_arguments)
        return [o.astype(np.float64).reshape(f.size_out(j), order="F") for j, o in enumerate(outs)]

    def kernel(self, name):
        """A callable like the generated Python kernel: one output -> array, several -> tuple."""
        def run_kernel(*arguments):
            outs = self.call(name, *arguments)
            return outs[0] if len(outs) == 1 else tuple(outs)
        run_kernel.__name__ = name
        return run_kernel

