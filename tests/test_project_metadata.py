"""pyproject.toml's [project] metadata, what the wheel's METADATA carries: the author and the trove classifiers
(the wheel had neither). The license is the SPDX expression `license = "MIT"` alone: PEP 639 makes a build that
also has a License :: classifier fail (setuptools >= 77, which the build requires, refuses it), so there is none.
No [project.urls] yet: the project has published no repository or homepage."""
import pytest

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    tomllib = pytest.importorskip("tomli")

from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())
PROJECT = PYPROJECT["project"]


def test_the_author_is_named():
    assert PROJECT["authors"] == [{"name": "sepahrs developers"}]


def test_the_classifiers():
    assert PROJECT["classifiers"] == [
        "Development Status :: 3 - Alpha",
        "Intended Audience :: Science/Research",
        "Programming Language :: Python :: 3",
        "Programming Language :: C",
        "Topic :: Scientific/Engineering",
    ]


def test_the_license_is_an_spdx_expression_without_a_license_classifier():
    """setuptools >= 77 (build-system.requires) raises InvalidConfigError for both together."""
    assert PROJECT["license"] == "MIT"
    assert not [c for c in PROJECT["classifiers"] if c.startswith("License ::")]
    assert any(requirement.startswith("setuptools>=77") for requirement in PYPROJECT["build-system"]["requires"])

