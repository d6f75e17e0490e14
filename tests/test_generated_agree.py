"""The generated C (double, float), the generated NumPy and the CasADi models agree on
random valid inputs, kernel by kernel, and expose the same interface."""
import inspect

import numpy as np
import pytest

from conftest import relative_error
from sepahrs.derive.kernels import all_kernels

KERNEL_NAMES = [f.name() for f in all_kernels()]
TRIALS = 20
DOUBLE_TOL = 1e-12
FLOAT_TOL = 1e-5
# Outputs that are angles: compared modulo 2 pi (heading at the +-pi cut).
ANGLE_OUTPUTS = {"euler", "angles"}


def casadi_outputs(f, inputs):
    return [np.array(o, dtype=float) for o in f.call([np.asarray(x, dtype=float) for x in inputs])]


def as_list(outputs):
    return list(outputs) if isinstance(outputs, tuple) else [outputs]


def wrapped(actual, expected, output_name):
    """actual with angle outputs moved to the same 2 pi branch as expected."""
    if output_name not in ANGLE_OUTPUTS:
        return actual
    return expected + np.remainder(actual - expected + np.pi, 2 * np.pi) - np.pi


def worst_disagreement(f, evaluate, gen, reference_inputs=lambda x: x):
    """max over TRIALS random inputs and over outputs of the relative error of `evaluate`
    against the CasADi model; the model sees reference_inputs(inputs)."""
    names = [f.name_in(i) for i in range(f.n_in())]
    worst = (0.0, None)
    for _ in range(TRIALS):
        inputs = gen.inputs(names)
        expected = casadi_outputs(f, reference_inputs(inputs))
        actual = as_list(evaluate(*inputs))
        assert len(actual) == len(expected), f"{f.name()}: {len(actual)} outputs, model has {len(expected)}"
        for j, (a, b) in enumerate(zip(actual, expected)):
            a = np.asarray(a, dtype=float)
            assert a.shape == b.shape, f"{f.name()} output {f.name_out(j)}: shape {a.shape}, model {b.shape}"
            assert np.all(np.isfinite(a)), f"{f.name()} output {f.name_out(j)} not finite: {a}"
            err = relative_error(wrapped(a, b, f.name_out(j)), b)
            if err > worst[0]:
                worst = (err, f"output {f.name_out(j)} at inputs {dict(zip(names, inputs))}")
    return worst


@pytest.mark.parametrize("name", KERNEL_NAMES)
def test_python_kernel_matches_model(name, casadi_kernels, py_kernels, gen):
    f = casadi_kernels[name]
    assert hasattr(py_kernels, name), f"generated Python lacks {name}: run `sepahrs generate`"
    err, where = worst_disagreement(f, getattr(py_kernels, name), gen)
    assert err <= DOUBLE_TOL, f"{name}: generated Python vs CasADi relative error {err:.2e} > {DOUBLE_TOL}, {where}"


@pytest.mark.parametrize("name", KERNEL_NAMES)
def test_c_double_kernel_matches_model(name, casadi_kernels, c_libs, gen):
    f, lib = casadi_kernels[name], c_libs["double"]
    assert lib.has(name), f"generated C lacks {name}: run `sepahrs generate`"
    err, where = worst_disagreement(f, lib.kernel(name), gen)
    assert err <= DOUBLE_TOL, f"{name}: C double vs CasADi relative error {err:.2e} > {DOUBLE_TOL}, {where}"


def rounded_to_float(inputs):
    """What the float kernel actually receives: every input rounded to float32."""
    return [np.asarray(x, dtype=np.float32).astype(float) for x in inputs]


@pytest.mark.parametrize("name", KERNEL_NAMES)
def test_c_float_kernel_matches_model(name, casadi_kernels, c_libs, gen):
    f, lib = casadi_kernels[name], c_libs["float"]
    assert lib.has(name), f"generated C (float) lacks {name}: run `sepahrs generate`"
    err, where = worst_disagreement(f, lib.kernel(name), gen, rounded_to_float)
    assert err <= FLOAT_TOL, f"{name}: C float vs CasADi relative error {err:.2e} > {FLOAT_TOL}, {where}"


def test_generated_python_has_exactly_the_model_kernels(py_kernels):
    assert sorted(py_kernels.__all__) == sorted(KERNEL_NAMES), (
        f"generated Python kernels differ from the models: extra {set(py_kernels.__all__) - set(KERNEL_NAMES)}, "
        f"missing {set(KERNEL_NAMES) - set(py_kernels.__all__)}")


@pytest.mark.parametrize("name", KERNEL_NAMES)
def test_interfaces_match(name, casadi_kernels, py_kernels, c_libs):
    """Same input names and order, same output names and shapes, no work arrays, in C, Python and CasADi."""
    f = casadi_kernels[name]
    names_in = [f.name_in(i) for i in range(f.n_in())]
    names_out = [f.name_out(j) for j in range(f.n_out())]
    assert list(inspect.signature(getattr(py_kernels, name)).parameters) == names_in, f"{name}: Python arguments"
    for precision, lib in c_libs.items():
        assert [lib.name_in(name, i) for i in range(lib.n_in(name))] == names_in, f"{name} ({precision}): C inputs"
        assert [lib.name_out(name, j) for j in range(lib.n_out(name))] == names_out, f"{name} ({precision}): C outputs"
        assert [lib.shape_in(name, i) for i in range(f.n_in())] == [f.size_in(i) for i in range(f.n_in())], name
        assert [lib.shape_out(name, j) for j in range(f.n_out())] == [f.size_out(j) for j in range(f.n_out())], name
        sz_arg, sz_res, sz_iw, sz_w = lib.work_sizes(name)
        assert (sz_iw, sz_w) == (0, 0), f"{name} ({precision}) needs work arrays iw={sz_iw}, w={sz_w}; callers pass NULL"
        assert (sz_arg, sz_res) == (f.n_in(), f.n_out()), f"{name} ({precision}): sz_arg/sz_res"
