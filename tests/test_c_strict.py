"""The generated C is strict C99 and the float variant is pure single precision."""
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import kernel_loader

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "runtime" / "c" / "targets"))
import embedded_report  # noqa: E402

# The double-precision maths names, shared with the Cortex-M4F report; the float forms end in f.
DOUBLE_MATHS = embedded_report.DOUBLE_MATHS
# Soft-float / ABI helpers that mean double arithmetic: ARM EABI __aeabi_d*, libgcc __*df* (e.g. __adddf3).
DOUBLE_HELPER = re.compile(r"^(__aeabi_d\w*|__\w*df\w*)$")


@pytest.mark.parametrize("precision", kernel_loader.PRECISIONS)
def test_compiles_strictly(c_builds, precision):
    """-std=c99 -pedantic -Wall -Wextra -Werror (float: also -Wdouble-promotion -Wfloat-conversion)."""
    build = c_builds[precision]
    for flag in kernel_loader.strict_flags(precision):
        assert flag in build.command.split(), f"strict compile lacks {flag}: {build.command}"
    assert build.returncode == 0, f"{build.command}\nfailed:\n{build.diagnostics}"
    assert build.diagnostics.strip() == "", f"{build.command}\nprinted diagnostics:\n{build.diagnostics}"


def undefined_symbols(obj):
    """Names from `nm -u` (symbol versions stripped)."""
    nm = shutil.which("nm")
    if nm is None:
        pytest.skip("no `nm` found: cannot list the object's undefined symbols")
    listing = subprocess.run([nm, "-u", str(obj)], capture_output=True, text=True, check=True).stdout
    return {line.split()[-1].split("@")[0] for line in listing.splitlines() if line.strip()}


def double_precision_symbols(symbols):
    return sorted(s for s in symbols if s in DOUBLE_MATHS or DOUBLE_HELPER.match(s))


def strict_object(build):
    assert build.returncode == 0, f"{build.precision} variant did not compile strictly:\n{build.diagnostics}"
    return kernel_loader.object_path(build)


def test_float_object_uses_no_double_precision_symbol(c_builds):
    symbols = undefined_symbols(strict_object(c_builds["float"]))
    assert symbols, "nm listed no undefined symbols at all: expected sinf, sqrtf, ..."
    assert not double_precision_symbols(symbols), f"float object references double maths: " \
                                                  f"{double_precision_symbols(symbols)} (all: {sorted(symbols)})"
    assert "sqrtf" in symbols, f"float maths not found among {sorted(symbols)}"


def test_symbol_check_detects_double_maths(c_builds):
    """The check above can fail: the double object is flagged by it."""
    found = double_precision_symbols(undefined_symbols(strict_object(c_builds["double"])))
    assert "sqrt" in found and len(found) >= 3, f"double maths not detected in the double object: {found}"
    assert DOUBLE_HELPER.match("__aeabi_dmul") and DOUBLE_HELPER.match("__adddf3")
    assert not DOUBLE_HELPER.match("__aeabi_fmul") and "sqrtf" not in DOUBLE_MATHS
