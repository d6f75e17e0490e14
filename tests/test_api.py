"""The public Python API as typed and documented: annotations on every public method and property, `py.typed`
shipped, `Estimator.update` returning a `Status`, and docs/api.md naming every public member."""
import dataclasses
import inspect
import re
import typing
from pathlib import Path

import pytest

import sepahrs.runtime
from sepahrs.runtime import Estimator, Result, Status

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    tomllib = pytest.importorskip("tomli")

ROOT = Path(__file__).resolve().parents[1]
ACC0, MAG0 = [0.0, 0.0, 9.81], [0.0, 20.0, -40.0]


def public_members(cls):
    """{name: the function (a property's getter)} of the public methods and properties of `cls`."""
    members = {}
    for name, member in vars(cls).items():
        if name.startswith("_") and name != "__init__":
            continue
        getter = getattr(member, "fget", None) or getattr(member, "func", None) or member
        if inspect.isfunction(getter):
            members[name] = getter
    return members


@pytest.mark.parametrize("backend", ["c", "python"])
def test_update_returns_a_status(backend):
    est = Estimator(backend=backend)
    first = est.update([0.0, 0.0, 0.0], ACC0, MAG0, dt=0.01)
    status = est.update([0.0, 0.0, 0.0], ACC0, None, dt=0.01)
    assert type(first) is Status and type(status) is Status
    assert status == Status.MAG_MISSING and status.name == "MAG_MISSING"


@pytest.mark.parametrize("cls", [Estimator, Result])
def test_every_public_method_and_property_is_annotated(cls):
    unannotated = [name for name, function in public_members(cls).items()
                   if "return" not in typing.get_type_hints(function)
                   or set(inspect.signature(function).parameters) - {"self"} - set(typing.get_type_hints(function))]
    assert not unannotated, f"{cls.__name__}: not annotated: {', '.join(unannotated)}"


def test_the_exported_functions_are_annotated():
    from sepahrs.runtime import params, rotations
    functions = [f for module in (params, rotations) for f in vars(module).values()
                 if inspect.isfunction(f) and f.__module__ == module.__name__]
    assert functions
    assert not [f.__qualname__ for f in functions if "return" not in typing.get_type_hints(f)]


def test_update_is_annotated_to_return_status():
    assert typing.get_type_hints(Estimator.update)["return"] is Status
    assert typing.get_type_hints(Estimator.run)["return"] is Result


def test_the_package_is_marked_typed_and_ships_the_marker():
    """PEP 561: py.typed in the top-level package (type checkers look for it there; it covers the subpackages)."""
    assert (Path(sepahrs.__file__).parent / "py.typed").is_file()
    package_data = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["package-data"]
    assert "py.typed" in package_data["sepahrs"]


def documented_names():
    """The names docs/api.md must give: Estimator's arguments, methods, properties and attributes, Result's fields,
    methods and properties."""
    arguments = set(inspect.signature(Estimator).parameters)
    attributes = {name for name in vars(Estimator()) if not name.startswith("_")}
    members = set(public_members(Estimator)) | set(public_members(Result)) | {f.name for f in dataclasses.fields(Result)}
    return sorted(arguments | attributes | members - {"__init__"})


def test_docs_api_names_every_public_member():
    text = (ROOT / "docs" / "api.md").read_text(encoding="utf-8")
    names = documented_names()
    assert {"backend", "strict", "with_6d", "params", "update", "run", "reset", "samples", "euler_zyx",
            "mag_calibration", "flagged", "frame", "quaternion_6d", "restarted"} <= set(names)
    missing = [name for name in names if not re.search(rf"`[^`\n]*\b{name}\b[^`\n]*`", text)]
    assert not missing, f"docs/api.md does not name {', '.join(missing)}"
