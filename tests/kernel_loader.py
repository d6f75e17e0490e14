"""Compile the generated C kernels with the system compiler and call them via ctypes.

Every kernel has CasADi's signature
`int NAME(const casadi_real** arg, casadi_real** res, casadi_int* iw, casadi_real* w, int mem)`
with casadi_int = int. The shapes of the inputs and outputs are read from the
library itself (`NAME_n_in`, `NAME_sparsity_in`, ...), not from CasADi, so a
mismatch between the C and the models shows up as a failing comparison.
"""
import ctypes
import os
import shutil
import subprocess
from pathlib import Path

import numpy as np

GENERATED_C = Path(__file__).resolve().parent.parent / "generated" / "c"
PRECISIONS = ("double", "float")
SHARED_FLAGS = ("-O2", "-shared", "-fPIC")
STRICT_FLAGS = ("-std=c99", "-pedantic", "-Wall", "-Wextra", "-Werror", "-O2")
FLOAT_STRICT_FLAGS = ("-Wdouble-promotion", "-Wfloat-conversion")
_CTYPES = {"double": ctypes.c_double, "float": ctypes.c_float}
_NUMPY = {"double": np.float64, "float": np.float32}


def find_compiler():
    """Path of the C compiler ($CC, else cc, gcc, clang), or None."""
    for candidate in (os.environ.get("CC"), "cc", "gcc", "clang"):
        if candidate and shutil.which(candidate):
            return shutil.which(candidate)
    return None


def source_path(precision):
    """generated/c/sepahrs_kernels_<precision>.c."""
    return GENERATED_C / f"sepahrs_kernels_{precision}.c"


def start_compile(compiler, source, output, flags, libraries=()):
    """Start `compiler flags source -o output libraries`; returns the Popen (stdout+stderr piped)."""
    command = [compiler, *flags, str(source), "-o", str(output), *libraries]
    return subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


def finish_compile(process):
    """Wait for a compile started by start_compile; raise with the compiler's output if it failed."""
    output, _ = process.communicate()
    if process.returncode != 0:
        raise RuntimeError(f"compile failed ({' '.join(process.args)}):\n{output}")
    return output


class Build:
    """One precision's compile: the strict object compile and the shared library made from it."""

    def __init__(self, precision, command, returncode, diagnostics, library):
        self.precision = precision
        self.command = command          # the strict compile command line
        self.returncode = returncode    # its exit status
        self.diagnostics = diagnostics  # everything the compiler printed
        self.library = library          # path of the shared library


def strict_flags(precision):
    """C99, pedantic, all warnings as errors, plus no silent double promotion for float."""
    return STRICT_FLAGS + (FLOAT_STRICT_FLAGS if precision == "float" else ())


def compile_libraries(compiler, out_dir):
    """{precision: Build}. Each source is compiled once, with the strict flags and -O2 -fPIC,
    then linked with -shared: the library is exactly `cc -O2 -shared -fPIC`'s, and the strict
    result is kept for test_c_strict. Should the strict compile fail, the library is built with
    SHARED_FLAGS alone so that the numerical tests still run."""
    out_dir = Path(out_dir)
    jobs = {p: start_compile(compiler, source_path(p), out_dir / f"sepahrs_{p}.o", strict_flags(p) + ("-fPIC", "-c"))
            for p in PRECISIONS}
    builds = {}
    for precision, process in jobs.items():
        diagnostics, _ = process.communicate()
        library = out_dir / f"libsepahrs_{precision}.so"
        if process.returncode == 0:
            finish_compile(start_compile(compiler, out_dir / f"sepahrs_{precision}.o", library, ("-shared",), ("-lm",)))
        else:
            finish_compile(start_compile(compiler, source_path(precision), library, SHARED_FLAGS, ("-lm",)))
        builds[precision] = Build(precision, " ".join(process.args), process.returncode, diagnostics, library)
    return builds


def object_path(build):
    """The strict object file of a successful Build."""
    return build.library.parent / f"sepahrs_{build.precision}.o"


def _dense_shape(pattern):
    """(rows, cols) of a CasADi compressed sparsity pattern that must be dense."""
    rows, cols = pattern[0], pattern[1]
    if pattern[2] != 1:
        colind = [pattern[2 + j] for j in range(cols + 1)]
        if colind[-1] != rows * cols:
            raise ValueError("kernel has a sparse input/output; the loader handles dense ones only")
    return rows, cols


class KernelLibrary:
    """A compiled sepahrs_kernels_<precision> shared library."""

    def __init__(self, path, precision):
        self.precision = precision
        self.real = _CTYPES[precision]
        self.dtype = _NUMPY[precision]
        self.lib = ctypes.CDLL(str(path))
        self._signatures = {}

    def has(self, name):
        return hasattr(self.lib, name)

    def _meta(self, name, suffix, restype, argtypes=()):
        fn = getattr(self.lib, f"{name}_{suffix}")
        fn.restype, fn.argtypes = restype, list(argtypes)
        return fn

    def n_in(self, name):
        return self._meta(name, "n_in", ctypes.c_int)()

    def n_out(self, name):
        return self._meta(name, "n_out", ctypes.c_int)()

    def name_in(self, name, i):
        return self._meta(name, "name_in", ctypes.c_char_p, [ctypes.c_int])(i).decode()

    def name_out(self, name, i):
        return self._meta(name, "name_out", ctypes.c_char_p, [ctypes.c_int])(i).decode()

    def shape_in(self, name, i):
        return _dense_shape(self._meta(name, "sparsity_in", ctypes.POINTER(ctypes.c_int), [ctypes.c_int])(i))

    def shape_out(self, name, i):
        return _dense_shape(self._meta(name, "sparsity_out", ctypes.POINTER(ctypes.c_int), [ctypes.c_int])(i))

    def work_sizes(self, name):
        """(sz_arg, sz_res, sz_iw, sz_w) reported by NAME_work."""
        sizes = [ctypes.c_int() for _ in range(4)]
        fn = self._meta(name, "work", ctypes.c_int, [ctypes.POINTER(ctypes.c_int)] * 4)
        if fn(*[ctypes.byref(s) for s in sizes]) != 0:
            raise RuntimeError(f"{name}_work returned an error")
        return tuple(s.value for s in sizes)

    def _signature(self, name):
        """(input shapes, output shapes, entry point) of a kernel, cached."""
        if name not in self._signatures:
            fn = getattr(self.lib, name)
            fn.restype = ctypes.c_int
            fn.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_int]
            self._signatures[name] = ([self.shape_in(name, i) for i in range(self.n_in(name))],
                                      [self.shape_out(name, j) for j in range(self.n_out(name))], fn)
        return self._signatures[name]

    def call(self, name, *inputs):
        """Outputs of kernel `name` as a list of float64 arrays shaped (rows, cols).

        Inputs are numpy-convertible, matrices given as 3x3 arrays (passed column-major);
        iw and w are NULL and mem is 0, as the header's SZ_IW = SZ_W = 0 allow."""
        shapes_in, shapes_out, fn = self._signature(name)
        if len(inputs) != len(shapes_in):
            raise TypeError(f"{name}: expected {len(shapes_in)} inputs, got {len(inputs)}")
        args = []
        for i, (x, (rows, cols)) in enumerate(zip(inputs, shapes_in)):
            flat = np.asarray(x, dtype=np.float64).reshape(-1, order="F")
            if flat.size != rows * cols:
                raise ValueError(f"{name}: input {i} needs {rows * cols} values, got {flat.size}")
            args.append(np.ascontiguousarray(flat, dtype=self.dtype))
        outs = [np.full(r * c, np.nan, dtype=self.dtype) for r, c in shapes_out]
        pointer = ctypes.POINTER(self.real)
        arg_array = (pointer * max(len(args), 1))(*[a.ctypes.data_as(pointer) for a in args])
        res_array = (pointer * max(len(outs), 1))(*[o.ctypes.data_as(pointer) for o in outs])
        status = fn(arg_array, res_array, None, None, 0)
        if status != 0:
            raise RuntimeError(f"{name} returned {status}")
        return [o.astype(np.float64).reshape(shape, order="F") for o, shape in zip(outs, shapes_out)]

    def kernel(self, name):
        """A callable like the generated Python kernel: one output -> array, several -> tuple."""
        def run(*inputs):
            outs = self.call(name, *inputs)
            return outs[0] if len(outs) == 1 else tuple(outs)
        run.__name__ = name
        return run
