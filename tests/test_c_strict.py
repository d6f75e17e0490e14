"""The C is strict C99 and the float variant is pure single precision.

- the generated groups compile with the strict flags, and their float objects reference no double maths;
- runtime/c builds warning-free with its Makefile and with CMake in both precisions, and the example tracks the
  truth with the model's parameter struct and the library's state;
- the float runtime keeps the attitude normal over millions of updates (tests/c/orthonormality_driver.c);
- the filter file built with SEPAHRS_ONLY_* keeps one form's and scheme's kernels in a --gc-sections program;
- -ffast-math stops the build; with -funsafe-math-optimizations or -fassociative-math (which do not) NaN and inf
  still never reach the state (tests/c/nan_input_driver.c), and a build that assumes NaN away unannounced fails
  sepahrs_init's self-test.
"""
import ctypes
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

import kernel_loader
from embedded import report
from sepahrs.generated.python.model import CHOICES, FILTER_KERNELS, SIZES
from sepahrs.runtime import Status

ROOT = Path(__file__).resolve().parents[1]
RUNTIME_C = ROOT / "runtime" / "c"
GENERATED_C = ROOT / "generated" / "c"

# The double-precision maths names, shared with the Cortex-M4F report; the float forms end in f.
DOUBLE_MATHS = report.DOUBLE_MATHS
# Soft-float / ABI helpers that mean double arithmetic: ARM EABI __aeabi_d*, libgcc __*df* (e.g. __adddf3).
DOUBLE_HELPER = re.compile(r"^(__aeabi_d\w*|__\w*df\w*)$")


@pytest.mark.parametrize("precision", kernel_loader.PRECISIONS)
def test_compiles_strictly(c_builds, precision):
    """-std=c99 -pedantic -Wall -Wextra -Werror (float: also -Wdouble-promotion -Wfloat-conversion), every group."""
    build = c_builds[precision]
    assert len(build.commands) == len(build.objects)
    for command in build.commands:
        for flag in kernel_loader.strict_flags(precision):
            assert flag in command.split(), f"strict compile lacks {flag}: {command}"
    assert build.returncode == 0, f"{build.commands}\nfailed:\n{build.diagnostics}"
    assert build.diagnostics.strip() == "", f"{build.commands}\nprinted diagnostics:\n{build.diagnostics}"


def undefined_symbols(obj):
    """Names from `nm -u` (symbol versions stripped)."""
    nm = shutil.which("nm")
    if nm is None:
        pytest.skip("no `nm` found: cannot list the object's undefined symbols")
    listing = subprocess.run([nm, "-u", str(obj)], capture_output=True, text=True, check=True).stdout
    return {line.split()[-1].split("@")[0] for line in listing.splitlines() if line.strip()}


def double_precision_symbols(symbols):
    return sorted(s for s in symbols if s in DOUBLE_MATHS or DOUBLE_HELPER.match(s))


def strict_objects(build):
    """{group: object} of a precision's strict compile."""
    assert build.returncode == 0, f"{build.precision} variant did not compile strictly:\n{build.diagnostics}"
    return build.objects


def test_float_objects_use_no_double_precision_symbol(c_builds):
    """Every group's float object: the estimator's and the paper's kernels (what a firmware links), and the
    analysis."""
    objects = strict_objects(c_builds["float"])
    assert {"filter", "paper"} <= set(objects)
    for group, obj in objects.items():
        symbols = undefined_symbols(obj)
        assert not double_precision_symbols(symbols), f"float {group} object references double maths: " \
                                                      f"{double_precision_symbols(symbols)} (all: {sorted(symbols)})"
        assert "sqrtf" in symbols, f"float maths not found among the {group} object's {sorted(symbols)}"


def test_symbol_check_detects_double_maths(c_builds):
    """The check above can fail: the double objects are flagged by it."""
    for group, obj in strict_objects(c_builds["double"]).items():
        found = double_precision_symbols(undefined_symbols(obj))
        assert "sqrt" in found, f"double maths not detected in the double {group} object: {found}"
    assert DOUBLE_HELPER.match("__aeabi_dmul") and DOUBLE_HELPER.match("__adddf3")
    assert not DOUBLE_HELPER.match("__aeabi_fmul") and "sqrtf" not in DOUBLE_MATHS


# ---------------------------------------------------------------- runtime/c builds, in both precisions

def need(tool):
    if shutil.which(tool) is None:
        pytest.skip(f"{tool} not installed")


def make(precision, build):
    """Builds libsepahrs.a and the example with the Makefile's strict flags, warnings as errors (WERROR=1)."""
    need("make")
    return subprocess.run(["make", "-C", str(RUNTIME_C), f"PRECISION={precision}", f"BUILD={build}", "WERROR=1"],
                          check=True, capture_output=True, text=True)


def example_output(executable):
    """(estimate, truth, bias, sizes {struct: bytes}) as the example prints them; it exits 1 unless its
    sizeof(sepahrs_state) is the library's sepahrs_state_size()."""
    out = subprocess.run([str(executable)], check=True, capture_output=True, text=True).stdout
    values = {line.split("[")[0].strip(): np.array(line.split("[")[1].split("]")[0].split(), dtype=float)
              for line in out.splitlines() if "[" in line}
    sizes = {name: int(size) for name, size in re.findall(r"sizeof\((\w+)\) = (\d+) bytes", out)}
    return values["estimate"], values["truth"], values["bias"], sizes


# The example prints 6 decimals; the magnetometer's interval mean is carried to second order in its rotation
# (0.07 rad per interval here: about 1e-5 in the quaternion), and float rounding adds about 1e-6.
EXAMPLE_TOLERANCE = {"double": 2e-5, "float": 2e-5}
REAL_BYTES = {"double": 8, "float": 4}


@pytest.mark.parametrize("precision", kernel_loader.PRECISIONS)
def test_make_builds_warning_free_and_the_example_tracks_the_truth(precision, tmp_path):
    """The example's sepahrs_params is the model's parameter list (the ctypes struct of kernel_loader) and its
    sepahrs_state holds two motion and two memory layouts and the two tunings."""
    result = make(precision, tmp_path)
    assert "warning:" not in result.stdout + result.stderr
    estimate, truth, bias, sizes = example_output(tmp_path / "example")
    assert np.max(np.abs(estimate - truth)) <= EXAMPLE_TOLERANCE[precision]
    assert np.max(np.abs(bias)) <= 1e-5  # rad/s; the simulated gyroscope has none
    assert sizes["sepahrs_params"] == ctypes.sizeof(kernel_loader.params_structure(precision))
    layouts = 2 * (SIZES["motion"] + SIZES["memory"]) + SIZES["sample_tuning"] + SIZES["correction_tuning"]
    assert sizes["sepahrs_state"] >= sizes["sepahrs_params"] + REAL_BYTES[precision] * layouts, sizes


@pytest.mark.parametrize("precision", kernel_loader.PRECISIONS)
def test_cmake_builds_warning_free(precision, tmp_path):
    need("cmake")
    subprocess.run(["cmake", "-S", str(RUNTIME_C), "-B", str(tmp_path), f"-DSEPAHRS_PRECISION={precision}",
                    "-DSEPAHRS_WERROR=ON"],
                   check=True, capture_output=True, text=True)
    result = subprocess.run(["cmake", "--build", str(tmp_path)], check=True, capture_output=True, text=True)
    assert "warning:" not in result.stdout + result.stderr
    estimate, truth, _, _ = example_output(tmp_path / "example")
    assert np.max(np.abs(estimate - truth)) <= EXAMPLE_TOLERANCE[precision]


@pytest.fixture(scope="module")
def float_driver(tmp_path_factory, compiler):
    """tests/c/orthonormality_driver.c linked against the float libsepahrs.a."""
    build = tmp_path_factory.mktemp("float")
    make("float", build)
    driver = build / "orthonormality_driver"
    subprocess.run([compiler, *kernel_loader.strict_flags("float"), f"-I{RUNTIME_C}", f"-I{GENERATED_C}",
                    str(ROOT / "tests" / "c" / "orthonormality_driver.c"), f"-L{build}", "-lsepahrs", "-lm",
                    "-o", str(driver)], check=True, capture_output=True, text=True)
    return driver


@pytest.mark.parametrize("scheme,attitude,updates", [
    ("orthogonal", "dcm", 10_000_000), ("unseparated", "dcm", 1_000_000), ("columns", "dcm", 1_000_000),
    ("unseparated", "quaternion", 1_000_000), ("orthogonal", "quaternion", 1_000_000)])
def test_float_attitude_stays_normal(float_driver, scheme, attitude, updates):
    """||C^T C - I||_F (DCM) or | |q|^2 - 1 | (quaternion), the largest seen at every 1000th update, <= 2e-6
    (the exact rotations of the ten predictions between two corrections add their rounding; each correction
    re-orthonormalises)."""
    out = subprocess.run([str(float_driver), str(updates), str(CHOICES["scheme"].index(scheme)),
                          str(CHOICES["attitude"].index(attitude))], check=True, capture_output=True, text=True).stdout
    assert 0 < float(out) <= 2e-6


# ---------------------------------------------------------------- one form's and scheme's kernels (SEPAHRS_ONLY_*)

ONLY_PROGRAM = r"""
#include <stdio.h>
#include "sepahrs.h"
int main(void)
{
    sepahrs_params p;
    sepahrs_state s;
    const sepahrs_attitude attitudes[3] = {SEPAHRS_ATTITUDE_DCM, SEPAHRS_ATTITUDE_QUATERNION,
                                           SEPAHRS_ATTITUDE_HEADING_OFFSET};
    const sepahrs_scheme schemes[3] = {SEPAHRS_SCHEME_UNSEPARATED, SEPAHRS_SCHEME_COLUMNS, SEPAHRS_SCHEME_ORTHOGONAL};
    int a, k;
    for (a = 0; a < 3; ++a) {
        for (k = 0; k < 3; ++k) {
            sepahrs_default_params(&p);
            p.attitude = attitudes[a];
            p.scheme = schemes[k];
            printf("%d %d %u\n", a, k, (unsigned)sepahrs_init(&s, &p));
        }
    }
    sepahrs_default_params(&p);
    p.mag_calibration = 1;
    printf("calibration %u\n", (unsigned)sepahrs_init(&s, &p));
    return 0;
}
"""


@pytest.mark.parametrize("calibration", [True, False], ids=["with_calibration", "no_mag_calibration"])
def test_only_the_configured_filter_kernels_are_built_in(tmp_path, compiler, calibration):
    """generated/c/sepahrs_filter_double.c with -DSEPAHRS_ONLY_ATTITUDE=HEADING_OFFSET -DSEPAHRS_ONLY_SCHEME=ORTHOGONAL
    (the defaults' form and scheme, as the README gives it): a program linked with --gc-sections keeps that
    form's orthogonal kernels alone, and sepahrs_init accepts that combination only; with -DSEPAHRS_NO_MAG_CALIBRATION also the calibration kernel is gone, and sepahrs_init
    refuses mag_calibration."""
    need("nm")
    defines = ["-DSEPAHRS_ONLY_ATTITUDE=SEPAHRS_ATTITUDE_HEADING_OFFSET", "-DSEPAHRS_ONLY_SCHEME=SEPAHRS_SCHEME_ORTHOGONAL"]
    defines += [] if calibration else ["-DSEPAHRS_NO_MAG_CALIBRATION"]
    flags = [*kernel_loader.strict_flags("double"), "-ffunction-sections", "-fdata-sections", f"-I{RUNTIME_C}",
             f"-I{GENERATED_C}"]
    source = tmp_path / "only.c"
    source.write_text(ONLY_PROGRAM)
    obj = tmp_path / "sepahrs_filter_only.o"
    subprocess.run([compiler, *flags, *defines, "-c", str(GENERATED_C / "sepahrs_filter_double.c"), "-o", str(obj)],
                   check=True)
    program = tmp_path / "only"
    subprocess.run([compiler, *flags, str(source), str(RUNTIME_C / "sepahrs.c"), str(obj), "-lm",
                    "-Wl,--gc-sections", "-o", str(program)], check=True)
    every = set().union(*(set(kernels.values()) for kernels in FILTER_KERNELS.values()))
    linked = set(subprocess.run(["nm", str(program)], capture_output=True, text=True, check=True).stdout.split())
    built = {name for role, name in FILTER_KERNELS[("heading_offset", "orthogonal")].items()
             if calibration or role != "calibrate"}
    assert linked & every == built
    *combinations, calibration_line = subprocess.run([str(program)], capture_output=True, text=True,
                                                     check=True).stdout.splitlines()
    accepted = {tuple(map(int, line.split()[:2])) for line in combinations if int(line.split()[2]) == Status.OK}
    assert accepted == {(2, 2)}  # attitudes[2], schemes[2]: HEADING_OFFSET, ORTHOGONAL
    assert int(calibration_line.split()[1]) == (Status.OK if calibration else Status.ERROR_PARAMS)


@pytest.mark.parametrize("source", [RUNTIME_C / "sepahrs.c", GENERATED_C / "sepahrs_filter_double.c"], ids=lambda p: p.name)
def test_fast_math_is_refused_at_compile_time(compiler, source):
    """The input checks and the kernels' validity tests rely on NaN and inf, which -ffast-math assumes away: the
    build stops with a message instead of a library that turns a NaN gyroscope into a NaN state."""
    result = subprocess.run([compiler, "-std=c99", "-ffast-math", f"-I{RUNTIME_C}", f"-I{GENERATED_C}", "-c",
                             str(source), "-o", "/dev/null"], capture_output=True, text=True)
    assert result.returncode != 0 and "-ffast-math" in result.stderr, result.stderr


# ---------------------------------------------------------------- floating-point options that reassociate

# What a firmware build may add without -ffast-math: neither defines __FINITE_MATH_ONLY__, so the #error above
# does not stop them, and the input checks once written as (x - x) + (y - y) == 0 folded to true for a NaN.
REASSOCIATING_OPTIONS = {
    "unsafe_math": ("-funsafe-math-optimizations",),
    "associative_math": ("-fassociative-math", "-fno-signed-zeros", "-fno-trapping-math"),
}
# -ffinite-math-only past the #error (its macro undefined): a compiler that assumes NaN away without saying so.
FINITE_MATH_UNANNOUNCED = ("-ffinite-math-only", "-U__FINITE_MATH_ONLY__")


def compiled(compiler, folder, precision, source, options, strict=True):
    """The object of `source` compiled with the strict flags (-O2 included; without -Werror unless `strict`) and
    `options`, warning-free if strict."""
    flags = [f for f in kernel_loader.strict_flags(precision) if strict or f != "-Werror"]
    obj = folder / f"{Path(source).stem}.o"
    result = subprocess.run([compiler, *flags, *options, f"-I{RUNTIME_C}", f"-I{GENERATED_C}", "-c", str(source),
                             "-o", str(obj)], capture_output=True, text=True)
    assert result.returncode == 0, f"{Path(source).name} with {' '.join(options)}:\n{result.stderr}"
    assert not strict or result.stderr.strip() == "", f"{Path(source).name} with {' '.join(options)}:\n{result.stderr}"
    return obj


def linked_program(compiler, folder, precision, source, objects):
    """A program of `source` (the strict flags, no other options; tests/fuzz on the include path for
    sepahrs_checks.h) linked with `objects`."""
    program = folder / Path(source).stem
    subprocess.run([compiler, *kernel_loader.strict_flags(precision), f"-I{RUNTIME_C}", f"-I{GENERATED_C}",
                    f"-I{ROOT / 'tests' / 'fuzz'}", str(source), *map(str, objects), "-lm", "-o", str(program)],
                   check=True, capture_output=True, text=True)
    return program


@pytest.mark.parametrize("precision", kernel_loader.PRECISIONS)
@pytest.mark.parametrize("options", REASSOCIATING_OPTIONS.values(), ids=REASSOCIATING_OPTIONS)
def test_reassociating_options_keep_nan_out_of_the_state(compiler, tmp_path, precision, options):
    """The runtime and the kernels built with -O2 and the options (warning-free), the driver
    (tests/c/nan_input_driver.c) without: sepahrs_init passes its self-test; a magnetometer with a NaN, inf or
    -inf component is MAG_MISSING; sepahrs_set_mag_calibration refuses a hard iron or soft-iron entry that is not
    finite; a gyroscope or dt that is not finite rejects the sample, the state unchanged; and 200,000 random
    samples (huge values up to the largest real, denormals, NaN, inf, bad dt, NULL magnetometers, batches) never
    leave a non-finite value in the motion or the memory, nor an attitude that is not normalised. Before the input
    checks read the bit patterns, a NaN magnetometer was taken, a NaN hard iron set and the motion went NaN."""
    objects = [compiled(compiler, tmp_path, precision, source, options)
               for source in (RUNTIME_C / "sepahrs.c", kernel_loader.source_path("filter", precision))]
    driver = linked_program(compiler, tmp_path, precision, ROOT / "tests" / "c" / "nan_input_driver.c", objects)
    result = subprocess.run([str(driver), "20000"], capture_output=True, text=True, timeout=600)
    assert result.returncode == 0 and result.stdout.startswith("nan_input_driver: "), result.stderr[-3000:]
    assert int(result.stdout.split()[1]) > 100_000, result.stdout


SELF_TEST_PROGRAM = r"""
#include <stdio.h>
#include "sepahrs.h"
int main(void)
{
    sepahrs_params p;
    sepahrs_state s;
    const sepahrs_real gyr[3] = {0, 0, 0}, acc[3] = {0, 0, 9}, mag[3] = {0, 19, -47};
    unsigned init;
    sepahrs_default_params(&p);
    init = (unsigned)sepahrs_init(&s, &p);
    printf("%u %u %d\n", init, (unsigned)sepahrs_update(&s, gyr, acc, mag, (sepahrs_real)0.01),
           sepahrs_params_problem(&p) == NULL);
    return 0;
}
"""


@pytest.mark.parametrize("precision", kernel_loader.PRECISIONS)
@pytest.mark.parametrize("runtime_options,refused", [((), False), (FINITE_MATH_UNANNOUNCED, True)],
                         ids=["ieee", "finite_math_unannounced"])
def test_init_refuses_a_build_whose_nan_checks_fail(compiler, c_builds, tmp_path, precision, runtime_options,
                                                    refused):
    """sepahrs.c compiled with -ffinite-math-only and its macro undefined (so past the #error; the kernels as
    usual): the self-test's NaN compares equal to itself, so sepahrs_init returns SEPAHRS_ERROR_BUILD with valid
    parameters (sepahrs_params_problem NULL), and the update is refused with it too; built without the options,
    the same program initialises and runs."""
    objects = [compiled(compiler, tmp_path, precision, RUNTIME_C / "sepahrs.c", runtime_options,
                        strict=not runtime_options), strict_objects(c_builds[precision])["filter"]]
    source = tmp_path / "self_test.c"
    source.write_text(SELF_TEST_PROGRAM)
    out = subprocess.run([str(linked_program(compiler, tmp_path, precision, source, objects))], check=True,
                         capture_output=True, text=True).stdout.split()
    init, update, params_valid = map(int, out)
    assert params_valid == 1
    if refused:
        assert (init, update) == (Status.ERROR_BUILD, Status.ERROR_BUILD)
    else:
        assert init == Status.OK and not update & (Status.ERROR_PARAMS | Status.ERROR_BUILD), out
