"""Hypothesis properties of the Python API (sepahrs.Estimator, both backends), as the fuzzer checks the C:

- arbitrary parameters (floats including NaN, inf, 0, negative, huge; valid and invalid schemes and forms;
  booleans and values that are none) give a ValueError at construction or a working estimator, never another
  exception;
- after every update with arbitrary samples (NaN, inf, zero, huge components, mag None, any dt) the status
  has only defined flags and no ERROR_PARAMS, and the attitude is finite and normalised (| |q| - 1 | and
  max |C^T C - I| <= 1e-6), the Euler angles and the bias finite.
The examples are derandomised, so a run is reproducible; the long random search is tests/fuzz/'s.
"""
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from sepahrs.generated.python.model import PARAMETERS
from sepahrs.runtime import Estimator, Params, Status

BACKENDS = ("c", "python")
NORM_TOLERANCE = 1e-6  # double precision, both backends
DEFINED_FLAGS = int(sum(Status))
REALS = tuple(name for name, (kind, *_) in PARAMETERS.items() if kind == "real")
FLAGS = tuple(name for name, (kind, *_) in PARAMETERS.items() if kind == "bool")
FIELD = ("estimate_field", "field_horizontal", "field_up")
SETTINGS = settings(derandomize=True, deadline=None, max_examples=150,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])

any_float = st.floats(allow_nan=True, allow_infinity=True)
special_float = st.sampled_from([0.0, -0.0, 1.0, -1.0, 1e-300, 5e-324, 1e300, -1e300, math.inf, -math.inf,
                                 math.nan])


def reals(low, high):
    """Mostly plausible values in [low, high], sometimes special or arbitrary ones."""
    return st.one_of(st.floats(low, high), special_float, any_float)


def vectors(low, high):
    return st.lists(reals(low, high), min_size=3, max_size=3)


samples = st.lists(st.tuples(vectors(-5, 5), vectors(-15, 15), st.one_of(st.none(), vectors(-60, 60)),
                             reals(1e-4, 0.1)), min_size=1, max_size=25)


def arbitrary_value(name):
    """Any value: a boolean's may be no boolean at all (refused with a ValueError)."""
    default = getattr(Params, name)
    if name in FLAGS:
        return st.one_of(st.booleans(), st.integers(-1, 2), special_float, any_float)
    return st.one_of(st.just(default), st.floats(0.0, 4 * max(default, 1.0) if math.isfinite(default) else 100.0),
                     special_float, any_float)


def plausible_value(name):
    """Around the default, within the parameter's documented range."""
    default = getattr(Params, name)
    if name in FLAGS:
        return st.booleans()
    if name in ("long_rejection_weight", "mag_min_horizontal", "gain_acc", "gain_mag"):
        return st.floats(0.0, 0.9)
    if not math.isfinite(default):
        return st.one_of(st.just(default), st.floats(0.05, 1e3))
    return st.floats(default / 2, 2 * default)


def given_field():
    """Nothing (the field estimated), or a given field (H, Z): estimate_field off with both drawn."""
    return st.one_of(st.just({}), st.tuples(reals(0, 60), reals(-60, 60)).map(
        lambda field: {"estimate_field": False, "field_horizontal": field[0], "field_up": field[1]}))


def parameter_sets(value, names, schemes, attitudes, field):
    """scheme, attitude, some of `names` drawn by `value`, and the field parameters drawn by `field`."""
    drawn = st.fixed_dictionaries({"scheme": st.sampled_from(schemes), "attitude": st.sampled_from(attitudes)},
                                  optional={name: value(name) for name in names})
    return st.tuples(drawn, field).map(lambda parts: {**parts[0], **parts[1]})


# Half plausible (mostly valid: the updates run), half arbitrary (mostly rejected at construction).
parameters = st.one_of(
    parameter_sets(plausible_value, [name for name in REALS + FLAGS if name not in FIELD],
                   ["orthogonal", "unseparated"], ["dcm", "quaternion"], given_field()),
    parameter_sets(arbitrary_value, REALS + FLAGS, ["orthogonal", "columns", "unseparated", "bogus"],
                   ["dcm", "quaternion", "euler"], st.just({})))


def constructed(backend, params):
    """An Estimator, or None when the parameters are rejected with a ValueError (the documented outcome)."""
    try:
        return Estimator(backend=backend, **params)
    except ValueError as error:
        assert str(error), "a ValueError without a message"
        return None


def assert_valid(estimator, status, where):
    assert isinstance(status, (int, np.integer)), f"{where}: status {status!r} is not an int"
    assert status & ~DEFINED_FLAGS == 0, f"{where}: undefined flag bits in {status:#x}"
    assert not status & Status.ERROR_PARAMS, f"{where}: ERROR_PARAMS after a successful construction"
    if status & Status.MAG_MISSING and status & Status.MAG_REJECTED:  # the last correction's flag, held
        assert estimator.params.correction_period > 0, f"{where}: {Status(status)!r}"
    q, C = np.asarray(estimator.quaternion), np.asarray(estimator.dcm)
    assert np.all(np.isfinite(q)) and abs(np.linalg.norm(q) - 1) <= NORM_TOLERANCE, f"{where}: q = {q}"
    assert np.all(np.isfinite(C)) and np.max(np.abs(C.T @ C - np.eye(3))) <= NORM_TOLERANCE, f"{where}: C = {C}"
    assert np.all(np.isfinite(estimator.euler)), f"{where}: euler = {estimator.euler}"
    assert np.all(np.isfinite(estimator.bias)), f"{where}: bias = {estimator.bias}"


def test_the_attitude_check_can_fail():
    class Broken:
        quaternion, dcm, euler, bias = np.array([1.0, 1e-2, 0, 0]), np.eye(3), np.zeros(3), np.zeros(3)
    with pytest.raises(AssertionError, match="q ="):
        assert_valid(Broken(), 0, "broken")


@pytest.mark.parametrize("backend", BACKENDS)
@SETTINGS
@given(params=parameters)
def test_parameters_give_a_value_error_or_an_estimator(backend, params):
    estimator = constructed(backend, params)
    if estimator is not None:
        assert_valid(estimator, int(Status.NOT_INITIALISED), "after construction")


@pytest.mark.parametrize("backend", BACKENDS)
@SETTINGS
@given(params=parameters, sequence=samples)
def test_every_update_leaves_a_valid_attitude(backend, params, sequence):
    estimator = constructed(backend, params)
    if estimator is None:
        return
    for k, (gyr, acc, mag, dt) in enumerate(sequence):
        status = estimator.update(gyr, acc, mag, dt=dt)
        assert_valid(estimator, status, f"update {k} (gyr {gyr}, acc {acc}, mag {mag}, dt {dt})")


@pytest.mark.parametrize("backend", BACKENDS)
@SETTINGS
@given(sequence=samples)
def test_run_statuses_are_defined_and_quaternions_unit(backend, sequence):
    """The batch path (sepahrs_update_batch for backend c) on the same arbitrary samples, mag rows NaN if None."""
    gyr = np.array([s[0] for s in sequence], dtype=float)
    acc = np.array([s[1] for s in sequence], dtype=float)
    mag = np.array([s[2] if s[2] is not None else [math.nan] * 3 for s in sequence], dtype=float)
    dt = np.array([s[3] for s in sequence], dtype=float)
    estimator = Estimator(backend=backend)
    result = estimator.run(gyr, acc, mag, dt=dt)
    assert result.status.shape == (len(sequence),) and np.all(result.status & ~DEFINED_FLAGS == 0)
    assert np.all(np.isfinite(result.quaternion))
    assert np.max(np.abs(np.linalg.norm(result.quaternion, axis=1) - 1)) <= NORM_TOLERANCE
    assert_valid(estimator, int(result.status[-1]), "after the run")
