"""Estimator.update's call into the C runtime without ctypes (runtime/fast_update.c): built by the install, taken
once the unit check is done, and the same to the bit as the general path (NumPy's conversion, then ctypes) on
every input; what it does not convert goes the general way, with its errors."""
import gc
import math

import numpy as np
import pytest

from sepahrs.runtime import Estimator, Status
from sepahrs.runtime.estimator import STATUS_FLAGS, UNIT_CHECK_SAMPLES

GYR, ACC, MAG, DT = np.array([0.01, -0.02, 0.03]), np.array([0.3, -0.2, 9.8]), np.array([5.0, 19.0, -47.0]), 0.01


def checked(estimator):
    """`estimator` after the unit check's updates (the fast path is taken from then on)."""
    for _ in range(UNIT_CHECK_SAMPLES):
        estimator.update(GYR, ACC, MAG, dt=DT)
    return estimator


def general(estimator):
    """`estimator` with its fast path removed: every update takes the general path."""
    estimator._fast_update = None
    return estimator


def state_bits(estimator):
    return {name: part.tobytes() for name, part in estimator.state.items()}


def inputs(rng):
    """The kinds of sample a caller passes: arrays, lists and tuples of floats, ints, float32, non-contiguous and
    read-only arrays, NaN, inf, huge and zero values, a missing magnetometer, dt as float, int and np.float64."""
    a = rng.normal(0.0, 1.0, 3)
    column = np.asfortranarray(rng.normal(0.0, 1.0, (3, 3)))[0]  # a strided view
    frozen = rng.normal(0.0, 1.0, 3)
    frozen.flags.writeable = False
    vectors = [a, list(a), tuple(a), [1, 0, 2], a.astype(np.float32), column, frozen, np.array([np.nan, 0.0, 1.0]),
               [math.inf, 0.0, 0.0], [1e300, -1e300, 0.0], [0.0, 0.0, 0.0]]
    for _ in range(400):
        gyr = vectors[rng.integers(len(vectors))] if rng.random() < 0.3 else rng.normal(0.0, 0.5, 3)
        acc = vectors[rng.integers(len(vectors))] if rng.random() < 0.3 else ACC + rng.normal(0.0, 1.0, 3)
        mag = None if rng.random() < 0.2 else (
            vectors[rng.integers(len(vectors))] if rng.random() < 0.3 else MAG + rng.normal(0.0, 2.0, 3))
        dt = [DT, 1, np.float64(DT), 0.0, -DT, math.nan, 2.0][rng.integers(7)] if rng.random() < 0.2 else DT
        yield gyr, acc, mag, dt


def test_the_install_builds_the_fast_path_and_update_takes_it():
    estimator = checked(Estimator())
    assert estimator._fast_update is not None, "the extension sepahrs.runtime._fast_update was not built"
    calls = []
    fast = estimator._fast_update
    estimator._fast_update = lambda *sample: calls.append(sample) or fast(*sample)
    assert estimator.update(GYR, ACC, MAG, dt=DT) is STATUS_FLAGS[Status.AT_REST]  # the same sample all along
    assert len(calls) == 1 and estimator.samples == UNIT_CHECK_SAMPLES + 1


def test_no_fast_path_for_the_python_backend_or_with_a_second_6d_filter():
    """with_6d keeps the fast path where the state has its own 6D attitude (the default heading-offset form), not
    where a second filter runs beside it (the DCM form)."""
    assert Estimator(backend="python")._fast_update is None
    assert Estimator(with_6d=True, attitude="dcm")._fast_update is None
    assert Estimator(with_6d=True)._fast_update is not None


def test_the_fast_path_equals_the_general_one_to_the_bit(rng):
    fast, slow = checked(Estimator()), checked(general(Estimator()))
    for gyr, acc, mag, dt in inputs(rng):
        status_fast, status_slow = fast.update(gyr, acc, mag, dt=dt), slow.update(gyr, acc, mag, dt=dt)
        assert type(status_fast) is Status and status_fast == status_slow, (gyr, acc, mag, dt)
        assert state_bits(fast) == state_bits(slow), (gyr, acc, mag, dt)
    assert fast.samples == slow.samples
    assert np.array_equal(fast.quaternion, slow.quaternion) and np.array_equal(fast.bias, slow.bias)


@pytest.mark.parametrize("sample,message", [
    ((np.zeros(4), ACC, MAG, DT), "gyr must have 3 components"),
    ((GYR, [0.0, 9.8], MAG, DT), "acc must have 3 components"),
    ((GYR, ACC, np.zeros((3, 1)), DT), "mag must have 3 components"),
    ((GYR, ACC, MAG, None), "dt"),
])
def test_what_the_fast_path_does_not_take_fails_as_before(sample, message):
    estimator = checked(Estimator())
    before = state_bits(estimator)
    with pytest.raises(ValueError, match=message):
        estimator.update(*sample[:3], dt=sample[3])
    assert state_bits(estimator) == before and estimator.samples == UNIT_CHECK_SAMPLES


def test_strict_set_after_construction_is_honoured():
    estimator = checked(Estimator())
    estimator.strict = True
    with pytest.raises(ValueError, match="sample rejected"):
        estimator.update(GYR, ACC, MAG, dt=-1.0)


def test_reset_gives_a_fast_path_on_the_new_state():
    """After reset the fast path updates the new state (the general path of a fresh estimator gives its bits)."""
    estimator = checked(Estimator())
    estimator.reset()
    assert estimator._unit_samples is None  # checked once: the fast path is taken at once
    assert not estimator.update(GYR, ACC, MAG, dt=DT) & Status.NOT_INITIALISED
    fresh = Estimator()
    fresh.update(GYR, ACC, MAG, dt=DT)
    assert state_bits(estimator) == state_bits(fresh)


def test_the_updater_keeps_its_state_alive():
    from sepahrs.runtime.c_backend import CBackend
    from sepahrs.runtime.params import checked_params

    backend = CBackend(checked_params())
    update = backend.fast_update(STATUS_FLAGS)
    del backend
    gc.collect()
    for _ in range(100):
        assert update(GYR.tolist(), ACC.tolist(), MAG.tolist(), DT) is not NotImplemented
