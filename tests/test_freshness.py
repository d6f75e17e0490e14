"""generated/ and the generated docs are exactly what `sepahrs generate` writes now,
byte-reproducibly, each with the do-not-edit banner and no timestamp."""
import difflib
import re

import pytest

from sepahrs.derive.generate import SOURCE_TREE as REPO, generated_files

# Dates (2026-12-13, 13/12/2026, Dec 13 2026, 13 Dec 2026) and clock times (08:15, 08:15:02).
TIMESTAMP = re.compile(
    r"\b\d{4}[-/.]\d{1,2}[-/.]\d{1,2}\b|\b\d{1,2}[-/.]\d{1,2}[-/.]\d{4}\b"
    r"|\b(Jan|Feb|Mar|Apr|May|Jun|Jul|Aug|Sep|Oct|Nov|Dec)[a-z]*\.? +\d{1,2},? +\d{4}\b"
    r"|\b\d{1,2} +(Jan|Feb|Mar|Apr|May|Jun|Jul|Aug|Sep|Oct|Nov|Dec)[a-z]* +\d{4}\b"
    r"|\b\d{1,2}:\d{2}(:\d{2})?\b"
)
BANNER = re.compile(r"do not edit", re.IGNORECASE)


@pytest.fixture(scope="module")
def fresh():
    return generated_files()


def test_generator_owns_generated_and_the_generated_docs(fresh):
    required = {"docs/derivation.md", "docs/parameters.md", "generated/c/sepahrs_model.h", "generated/python/model.py"}
    for group in ("filter", "paper", "analysis"):
        required |= {f"generated/c/sepahrs_{group}.h", f"generated/c/sepahrs_{group}_double.c",
                     f"generated/c/sepahrs_{group}_float.c", f"generated/python/{group}.py"}
    missing = sorted(required - set(fresh))
    assert not missing, f"the generator no longer writes {missing}"


def test_files_on_disk_equal_a_fresh_generation(fresh):
    stale = []
    for rel, text in sorted(fresh.items()):
        path = REPO / rel
        on_disk = path.read_text() if path.exists() else ""
        if on_disk != text:
            diff = "".join(difflib.unified_diff(on_disk.splitlines(True), text.splitlines(True),
                                                f"a/{rel} (on disk)", f"b/{rel} (fresh)", n=2))
            stale.append(diff[:4000] + ("\n... (diff truncated)\n" if len(diff) > 4000 else ""))
    assert not stale, f"{len(stale)} file(s) stale; run `sepahrs generate`:\n" + "\n".join(stale)


def test_no_stray_files_in_generated(fresh):
    on_disk = {p.relative_to(REPO).as_posix() for p in (REPO / "generated").rglob("*")
               if p.is_file() and "__pycache__" not in p.parts}
    stray = sorted(on_disk - set(fresh))
    assert not stray, f"files under generated/ that the generator does not write: {stray}"


def test_generation_is_byte_reproducible(fresh):
    again = generated_files()
    assert sorted(again) == sorted(fresh), "the set of generated files changed between two runs"
    differing = [rel for rel in fresh if again[rel].encode() != fresh[rel].encode()]
    assert not differing, f"two generations differ in {differing}"


def test_every_generated_file_has_the_banner_and_no_timestamp(fresh):
    for rel, text in fresh.items():
        head = "\n".join(text.splitlines()[:8])
        assert BANNER.search(head), f"{rel}: no 'Do not edit' banner in its first lines:\n{head}"
        match = TIMESTAMP.search(text)
        assert match is None, f"{rel}: timestamp-like text {match.group(0)!r} at offset {match.start()}"


def test_timestamp_pattern_catches_dates_and_times():
    """The pattern above can fail: typical generator stamps are caught, code is not."""
    for stamp in ("2026-12-13", "13/12/2026", "Dec 13 2026", "13 December 2026", "08:15", "08:15:02"):
        assert TIMESTAMP.search(f"/* generated {stamp} */"), stamp
    for code in ("w12 = (w3 * 2.0)", "x[0:3]", "1e-24", "casadi 3.8.2"):
        assert not TIMESTAMP.search(code), code


def test_generate_writes_where_it_is_told(tmp_path, capsys):
    """--out DIR writes the tree's generated files there; --check compares against DIR."""
    from types import SimpleNamespace
    from sepahrs.derive import generate

    assert generate.main(SimpleNamespace(out=tmp_path, check=True, stats=False)) == 1  # empty: every file stale
    assert generate.main(SimpleNamespace(out=tmp_path, check=False, stats=False)) == 0
    assert (tmp_path / "generated" / "c" / "sepahrs_model.h").is_file()
    assert (tmp_path / "docs" / "parameters.md").is_file()
    assert generate.main(SimpleNamespace(out=tmp_path, check=True, stats=False)) == 0
    capsys.readouterr()


def test_generate_refuses_to_write_into_an_installed_package(tmp_path, monkeypatch, capsys):
    """From an install that is not a source tree (no pyproject.toml beside derive/), generate needs --out; --check
    compares the installed package's generated files (the docs are not installed)."""
    from types import SimpleNamespace
    from sepahrs.derive import generate

    monkeypatch.setattr(generate, "SOURCE_TREE", tmp_path)
    destination = generate.Destination.default()
    assert destination.installed and destination.path("docs/derivation.md") is None
    assert destination.path("generated/c/sepahrs_model.h") == REPO / "generated" / "c" / "sepahrs_model.h"
    assert generate.main(SimpleNamespace(out=None, check=False, stats=False)) == 2
    assert "--out DIR" in capsys.readouterr().err
    assert generate.main(SimpleNamespace(out=None, check=True, stats=False)) == 0
