"""The generated C (double, float), the generated Python and the CasADi models agree on random valid
inputs, kernel by kernel, and expose the model's interface: the same names, order and types."""
import inspect
import re

import numpy as np
import pytest

from conftest import relative_error
from kernel_loader import GENERATED_C, model_inputs
from sepahrs.derive.kernels import GROUPS, all_kernels, layout_of

KERNELS = {k.full_name: k for k in all_kernels()}
TRIALS = 20
DOUBLE_TOL = 1e-12
FLOAT_TOL = 1e-5
# Outputs that are angles: compared modulo 2 pi (heading at the +-pi cut).
ANGLE_OUTPUTS = {"euler", "angles"}


def as_list(outputs):
    return list(outputs) if isinstance(outputs, tuple) else [outputs]


def wrapped(actual, expected, output_name):
    """actual with angle outputs moved to the same 2 pi branch as expected."""
    if output_name not in ANGLE_OUTPUTS:
        return actual
    return expected + np.remainder(actual - expected + np.pi, 2 * np.pi) - np.pi


def call_names(kernel):
    """The arguments of the generated Python kernel: `params` if it reads parameters, then the inputs."""
    return ["params"] * bool(kernel.parameters) + [n for n in kernel.inputs if n != "params"]


def worst_disagreement(kernel, evaluate, gen, precision="double"):
    """max over TRIALS random inputs and over outputs of the relative error of `evaluate` against the CasADi
    model (float: the model sees the inputs rounded to float, and the float precision constants)."""
    f, names = kernel.function, call_names(kernel)
    form = "quaternion" if "quaternion" in kernel.name else "dcm"
    worst = (0.0, None)
    for _ in range(TRIALS):
        arguments = gen.inputs(names, form)
        params, inputs = (arguments[0], arguments[1:]) if kernel.parameters else (None, arguments)
        if precision == "float":
            inputs = [np.asarray(x, dtype=np.float32).astype(float) for x in inputs]
        expected = [np.array(o, dtype=float) for o in f.call(
            [np.asarray(x, dtype=float) for x in model_inputs(kernel, params, inputs, precision)])]
        actual = as_list(evaluate(*([params] if kernel.parameters else []), *inputs))
        assert len(actual) == len(expected), f"{kernel.name}: {len(actual)} outputs, the model has {len(expected)}"
        for j, (a, b) in enumerate(zip(actual, expected)):
            a = np.asarray(a, dtype=float)
            assert a.size == b.size, f"{kernel.name} output {f.name_out(j)}: {a.size} values, the model {b.size}"
            a = a.reshape(b.shape, order="F") if layout_of(f.name_out(j)) else a
            assert a.shape == b.shape, f"{kernel.name} output {f.name_out(j)}: shape {a.shape}, model {b.shape}"
            finite = np.isfinite(b)  # inf where the model says so (a threshold that is off), never NaN
            assert np.array_equal(a[~finite], b[~finite]) and np.all(np.isfinite(a[finite])), (
                f"{kernel.name} output {f.name_out(j)}: {a.ravel()}, the model {b.ravel()}")
            err = relative_error(wrapped(a[finite], b[finite], f.name_out(j)), b[finite]) if finite.any() else 0.0
            if err > worst[0]:
                worst = (err, f"output {f.name_out(j)} at inputs {dict(zip(names, arguments))}")
    return worst


@pytest.mark.parametrize("name", KERNELS)
def test_python_kernel_matches_model(name, py_kernels, gen):
    err, where = worst_disagreement(KERNELS[name], getattr(py_kernels, name), gen)
    assert err <= DOUBLE_TOL, f"{name}: generated Python vs CasADi relative error {err:.2e} > {DOUBLE_TOL}, {where}"


@pytest.mark.parametrize("name", KERNELS)
def test_c_double_kernel_matches_model(name, c_libs, gen):
    err, where = worst_disagreement(KERNELS[name], c_libs["double"].kernel(name), gen)
    assert err <= DOUBLE_TOL, f"{name}: C double vs CasADi relative error {err:.2e} > {DOUBLE_TOL}, {where}"


@pytest.mark.parametrize("name", KERNELS)
def test_c_float_kernel_matches_model(name, c_libs, gen):
    err, where = worst_disagreement(KERNELS[name], c_libs["float"].kernel(name), gen, "float")
    assert err <= FLOAT_TOL, f"{name}: C float vs CasADi relative error {err:.2e} > {FLOAT_TOL}, {where}"


def test_generated_python_has_exactly_the_model_kernels(py_kernels):
    assert sorted(py_kernels.names()) == sorted(KERNELS), (
        f"generated Python kernels differ from the models: extra {set(py_kernels.names()) - set(KERNELS)}, "
        f"missing {set(KERNELS) - set(py_kernels.names())}")


def expected_c_parameters(kernel):
    """The C parameters the model's interface asks for, as (type, name): `const sepahrs_params *params` if
    the kernel reads parameters, a layout by pointer to its struct, a 1x1 input by value, an array with its
    size; outputs likewise without const."""
    f = kernel.function
    out = [("const sepahrs_params *", "params")] if kernel.parameters else []
    first = len(kernel.parameters)
    for i in range(first, f.n_in()):
        name, layout = f.name_in(i), layout_of(f.name_in(i))
        out.append((f"const sepahrs_{layout.name} *", name) if layout else
                   ("sepahrs_real ", name) if f.nnz_in(i) == 1 else ("const sepahrs_real ", f"{name}[{f.nnz_in(i)}]"))
    for j in range(f.n_out()):
        name, layout = f.name_out(j), layout_of(f.name_out(j))
        out.append((f"sepahrs_{layout.name} *", name) if layout else
                   ("sepahrs_real *", name) if f.nnz_out(j) == 1 else ("sepahrs_real ", f"{name}[{f.nnz_out(j)}]"))
    return out


@pytest.fixture(scope="module")
def prototypes():
    """{kernel: [(type, name)]} of every entry point declared in generated/c/sepahrs_<group>.h."""
    found = {}
    for group in GROUPS:
        text = (GENERATED_C / f"sepahrs_{group}.h").read_text()
        for name, params in re.findall(r"^void (sepahrs_\w+)\(([^)]*)\);", text, re.M):
            found[name] = [(re.match(r"(.*?[ *])(\w+(?:\[\d+\])?)$", p.strip()).group(1), p.strip().split()[-1]
                            .lstrip("*")) for p in params.split(",")]
    return found


@pytest.mark.parametrize("name", KERNELS)
def test_interfaces_match(name, py_kernels, prototypes):
    """The Python arguments and the C prototype are the model's, in its order, with its types and sizes."""
    kernel = KERNELS[name]
    assert list(inspect.signature(getattr(py_kernels, name)).parameters) == call_names(kernel), f"{name}: Python"
    assert name in prototypes, f"{name} is not declared in generated/c/sepahrs_{kernel.group}.h"
    assert prototypes[name] == expected_c_parameters(kernel), f"{name}: C prototype"
