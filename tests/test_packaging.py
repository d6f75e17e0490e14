"""The project as users get it: the C version macro is the package's, LICENSE and CHANGELOG are there, warnings
are errors only when asked, and the C library installs and builds a consumer (.ci/consumer.sh: make install and
cmake --install, pkg-config and find_package). The wheel and the sdist themselves: .ci/packaging.sh in CI."""
import json
import re
import shutil
import subprocess
from pathlib import Path

import pytest

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    tomllib = pytest.importorskip("tomli")

ROOT = Path(__file__).resolve().parents[1]
RUNTIME_C = ROOT / "runtime" / "c"
PROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]


def need(*tools):
    absent = [tool for tool in tools if shutil.which(tool) is None]
    if absent:
        pytest.skip(f"{', '.join(absent)} not installed")


def c_version_macros():
    text = (RUNTIME_C / "sepahrs.h").read_text()
    return dict(re.findall(r"^#define SEPAHRS_VERSION(\w*) (\S+)$", text, re.MULTILINE))


def test_c_version_macro_is_the_package_version():
    macros = c_version_macros()
    assert macros[""] == f'"{PROJECT["version"]}"'
    assert [macros["_MAJOR"], macros["_MINOR"], macros["_PATCH"]] == PROJECT["version"].split(".")


def test_license_is_mit_as_pyproject_says():
    assert PROJECT["license"] == "MIT" and "LICENSE" in PROJECT["license-files"]
    text = (ROOT / "LICENSE").read_text()
    assert text.startswith("MIT License\n\nCopyright (c) 2026 the sepahrs authors\n")
    assert "THE SOFTWARE IS PROVIDED \"AS IS\"" in text


def test_changelog_has_unreleased_and_the_current_version():
    headings = re.findall(r"^## \[([^\]]+)\]", (ROOT / "CHANGELOG.md").read_text(), re.MULTILINE)
    assert headings[:2] == ["Unreleased", PROJECT["version"]], headings


def test_make_makes_warnings_errors_only_when_asked(tmp_path):
    need("make")

    def commands(*arguments):
        return subprocess.run(["make", "-n", "-C", str(RUNTIME_C), f"BUILD={tmp_path}", *arguments],
                              check=True, capture_output=True, text=True).stdout

    assert "-Wall" in commands() and "-Werror" not in commands()
    assert "-Werror" in commands("WERROR=1")


def test_cmake_makes_warnings_errors_only_when_asked(tmp_path):
    need("cmake")

    def commands(build, *arguments):
        subprocess.run(["cmake", "-S", str(RUNTIME_C), "-B", str(build), "-DCMAKE_EXPORT_COMPILE_COMMANDS=ON",
                        *arguments], check=True, capture_output=True, text=True)
        return " ".join(entry["command"] for entry in json.loads((build / "compile_commands.json").read_text()))

    assert "-Wall" in commands(tmp_path / "default") and "-Werror" not in commands(tmp_path / "default")
    assert "-Werror" in commands(tmp_path / "werror", "-DSEPAHRS_WERROR=ON")


def test_the_c_library_installs_and_consumers_build_against_it():
    """Both precisions by make install and cmake --install; example.c built with pkg-config and find_package and
    run; add_subdirectory builds no example; DESTDIR stages."""
    need("make", "cmake", "pkg-config", "cc")
    result = subprocess.run(["bash", str(ROOT / ".ci" / "consumer.sh")], capture_output=True, text=True)
    assert result.returncode == 0, result.stdout + result.stderr
    assert result.stdout.count("ok: ") == 8, result.stdout
