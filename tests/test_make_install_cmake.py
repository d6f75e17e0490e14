"""`make install` (runtime/c/Makefile) installs the CMake package as `cmake --install` does, so that
find_package(sepahrs) works after `make install PREFIX=...` without CMake having built the library: before, make
installed the headers, the library and the pkg-config file only, and find_package found nothing.

Tested: both precisions installed side by side by make, tests/consumer (runtime/c/example.c) configured with
find_package(sepahrs <version>) against them, built and run in its precision; the version file's answers are
CMake's own (write_basic_package_version_file, SameMinorVersion) for the same requests; DESTDIR stages the files
with the final prefix in them; a prefix with make's double and CMake's float together gives both targets. Skips
without make, cmake or a C compiler.
"""
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
RUNTIME_C = ROOT / "runtime" / "c"
CONSUMER = ROOT / "tests" / "consumer"
VERSION = next(line.split('"')[1] for line in (RUNTIME_C / "sepahrs.h").read_text().splitlines()
               if line.startswith("#define SEPAHRS_VERSION "))
TARGETS = {"double": "sepahrs::sepahrs", "float": "sepahrs::sepahrs_float"}


def need(*tools):
    absent = [tool for tool in tools if shutil.which(tool) is None]
    if absent:
        pytest.skip(f"{', '.join(absent)} not installed")


def run(*command, **kw):
    result = subprocess.run([str(c) for c in command], capture_output=True, text=True, **kw)
    assert result.returncode == 0, f"{' '.join(map(str, command))}:\n{result.stdout}{result.stderr}"
    return result.stdout


def make_install(build, prefix, precision, *extra):
    run("make", "-s", "-j2", "-C", RUNTIME_C, "install", f"PRECISION={precision}", f"BUILD={build}",
        f"PREFIX={prefix}", *extra)


@pytest.fixture(scope="module")
def make_prefix(tmp_path_factory):
    """A prefix with both precisions installed by make install alone."""
    need("make", "cc")
    work = tmp_path_factory.mktemp("make_install")
    for precision in TARGETS:
        make_install(work / f"build-{precision}", work / "prefix", precision)
    return work / "prefix"


def test_make_install_installs_the_cmake_package(make_prefix):
    cmake_dir = make_prefix / "lib" / "cmake" / "sepahrs"
    assert sorted(p.name for p in cmake_dir.iterdir()) == [
        "sepahrs-double-targets.cmake", "sepahrs-float-targets.cmake", "sepahrsConfig.cmake",
        "sepahrsConfigVersion.cmake"]
    assert (cmake_dir / "sepahrsConfig.cmake").read_text() == (RUNTIME_C / "sepahrsConfig.cmake").read_text()
    float_targets = (cmake_dir / "sepahrs-float-targets.cmake").read_text()
    assert f'"{make_prefix}/lib/libsepahrs_float.a"' in float_targets and '"SEPAHRS_FLOAT"' in float_targets
    assert "SEPAHRS_FLOAT" not in (cmake_dir / "sepahrs-double-targets.cmake").read_text()


@pytest.mark.parametrize("precision", list(TARGETS))
def test_find_package_builds_the_example_against_make_install(make_prefix, tmp_path, precision):
    """tests/consumer: find_package(sepahrs VERSION REQUIRED), the example linked with sepahrs::sepahrs (or
    _float), built and run: it reports its precision."""
    need("cmake")
    build = tmp_path / "consumer"
    run("cmake", "-S", CONSUMER, "-B", build, f"-DCMAKE_PREFIX_PATH={make_prefix}", f"-DEXAMPLE={RUNTIME_C / 'example.c'}",
        f"-DSEPAHRS_PRECISION={precision}", f"-DSEPAHRS_VERSION={VERSION}")
    run("cmake", "--build", build)
    assert f"({precision})" in run(build / "consumer")


VERSION_PROBE = """cmake_minimum_required(VERSION 3.13)
project(probe C)
find_package(sepahrs ${REQUEST} REQUIRED)
foreach(target sepahrs::sepahrs sepahrs::sepahrs_float)
  if(TARGET ${target})
    message(STATUS "target ${target}")
  endif()
endforeach()
"""
MAJOR, MINOR, PATCH = (int(part) for part in VERSION.split("."))
REQUESTS = ["", f"{MAJOR}.{MINOR}", VERSION, f"{VERSION};EXACT", f"{MAJOR}.{MINOR}.{PATCH + 1}",
            f"{MAJOR}.{MINOR + 1}", f"{MAJOR + 1}.0", f"{MAJOR}.{MINOR}...{MAJOR}.{MINOR}.{PATCH + 5}",
            f"{MAJOR}.{MINOR}...<{MAJOR}.{MINOR + 1}", f"{MAJOR}.{MINOR}...<{MAJOR}.{MINOR + 2}",
            f"{MAJOR}.{MINOR}...{MAJOR}.{MINOR + 1}"] + ([f"{MAJOR}.{MINOR - 1}"] if MINOR else [])


def probe(prefix, request, folder):
    """(found, targets) of find_package(sepahrs <request>) against `prefix`."""
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "CMakeLists.txt").write_text(VERSION_PROBE)
    result = subprocess.run(["cmake", "-S", str(folder), "-B", str(folder / "build"), f"-DCMAKE_PREFIX_PATH={prefix}",
                             f"-DREQUEST={request}"], capture_output=True, text=True)
    return result.returncode == 0, sorted(line.split("target ")[1] for line in result.stdout.splitlines()
                                          if "-- target " in line)


@pytest.fixture(scope="module")
def cmake_prefix(tmp_path_factory):
    """A prefix with the double library installed by cmake --install (its own version file)."""
    need("cmake", "cc")
    work = tmp_path_factory.mktemp("cmake_install")
    run("cmake", "-S", RUNTIME_C, "-B", work / "build", "-DSEPAHRS_BUILD_EXAMPLE=OFF")
    run("cmake", "--build", work / "build")
    run("cmake", "--install", work / "build", "--prefix", work / "prefix")
    return work / "prefix"


def test_the_version_file_answers_as_cmake_s(make_prefix, cmake_prefix, tmp_path):
    """find_package with each request (none, this version, EXACT, the next patch, minor and major, ranges) finds
    make's install exactly when it finds CMake's (SameMinorVersion), and makes both precisions' targets."""
    answers = {}
    for k, request in enumerate(REQUESTS):
        made = probe(make_prefix, request, tmp_path / f"make{k}")
        cmade = probe(cmake_prefix, request, tmp_path / f"cmake{k}")
        assert made[0] == cmade[0], (request, made, cmade)
        answers[request] = made[0]
        if made[0]:
            assert made[1] == sorted(TARGETS.values()), (request, made)
    assert answers[""] and answers[VERSION] and answers[f"{VERSION};EXACT"]
    assert not answers[f"{MAJOR}.{MINOR + 1}"] and not answers[f"{MAJOR + 1}.0"]


def test_make_and_cmake_installs_share_a_prefix(tmp_path):
    """make install (double) and cmake --install (float) into one prefix: find_package gives both targets."""
    need("make", "cmake", "cc")
    prefix = tmp_path / "prefix"
    make_install(tmp_path / "make-double", prefix, "double")
    run("cmake", "-S", RUNTIME_C, "-B", tmp_path / "cmake-float", "-DSEPAHRS_PRECISION=float",
        "-DSEPAHRS_BUILD_EXAMPLE=OFF")
    run("cmake", "--build", tmp_path / "cmake-float")
    run("cmake", "--install", tmp_path / "cmake-float", "--prefix", prefix)
    assert probe(prefix, VERSION, tmp_path / "probe") == (True, sorted(TARGETS.values()))


def test_destdir_stages_the_package_with_the_final_prefix(tmp_path):
    """make install PREFIX=/opt/sepahrs DESTDIR=stage: the CMake files land under the stage and name /opt/sepahrs,
    as the pkg-config file does."""
    need("make", "cc")
    make_install(tmp_path / "build", "/opt/sepahrs", "float", f"DESTDIR={tmp_path / 'stage'}")
    cmake_dir = tmp_path / "stage" / "opt" / "sepahrs" / "lib" / "cmake" / "sepahrs"
    targets = (cmake_dir / "sepahrs-float-targets.cmake").read_text()
    assert '"/opt/sepahrs/lib/libsepahrs_float.a"' in targets and '"/opt/sepahrs/include"' in targets
    assert str(tmp_path) not in targets
    assert (cmake_dir / "sepahrsConfig.cmake").is_file() and (cmake_dir / "sepahrsConfigVersion.cmake").is_file()
