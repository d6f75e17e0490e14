"""Checks that the sdist and the wheel hold what a user needs: python3 .ci/packaging_contents.py SDIST WHEEL.

The wheel: the C runtime with its build files, every generated C file, the compiled backend and LICENSE.
The sdist: every file git tracks (but CI's own, .ci/ and .gitignore), LICENSE and CHANGELOG.md.
"""
import subprocess
import sys
import tarfile
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RUNTIME_C = ["Makefile", "CMakeLists.txt", "example.c", "sepahrs.c", "sepahrs.h", "sepahrs.pc.in",
             "sepahrsConfig.cmake"]
SDIST_ALSO = ["LICENSE", "CHANGELOG.md", "README.md", "pyproject.toml", "tests/conftest.py", "tests/kernel_loader.py",
              "tests/consumer/CMakeLists.txt", "docs/parameters.md", "docs/embedding.md"]


def tracked_files():
    """The repository's tracked files that exist now ([] outside a git checkout)."""
    try:
        listing = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError):
        return []
    return [name for name in listing.splitlines()
            if not name.startswith(".ci/") and name != ".gitignore" and (ROOT / name).is_file()]


def missing(have, want, what):
    absent = sorted(set(want) - set(have))
    for name in absent:
        print(f"FAIL: {what} lacks {name}")
    return len(absent)


def main(sdist, wheel):
    with zipfile.ZipFile(wheel) as archive:
        in_wheel = archive.namelist()
    generated = [f"sepahrs/generated/c/{path.name}" for path in sorted((ROOT / "generated" / "c").iterdir())]
    failures = missing(in_wheel, [f"sepahrs/runtime/c/{name}" for name in RUNTIME_C] + generated + ["sepahrs/py.typed"],
                       "the wheel")
    failures += missing([Path(name).name for name in in_wheel if ".dist-info/licenses/" in name], ["LICENSE"],
                        "the wheel's dist-info/licenses")
    for extension in ("_sepahrs_c", "_fast_update"):  # the C backend, Estimator.update's call of it
        if not any(name.startswith(f"sepahrs/runtime/{extension}") for name in in_wheel):
            print(f"FAIL: the wheel lacks the compiled extension sepahrs/runtime/{extension}")
            failures += 1

    with tarfile.open(sdist) as archive:
        top = archive.getnames()[0].split("/")[0]
        in_sdist = [name[len(top) + 1:] for name in archive.getnames()]
    want = tracked_files() + SDIST_ALSO + [f"runtime/c/{name}" for name in RUNTIME_C] + \
        [name.replace("sepahrs/", "", 1) for name in generated]
    failures += missing(in_sdist, want, "the sdist")
    print(f"{Path(wheel).name}: {len(in_wheel)} files; {Path(sdist).name}: {len(in_sdist)} entries; "
          f"{failures} missing")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main(*sys.argv[1:]))
