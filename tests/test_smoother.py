"""The offline smoother (Estimator.smooth, sepahrs_smooth): both directions of a whole recording.

- separated: the offline 6D attitude is the same, bit for bit, with and without the magnetometer, and the 9D
  quaternion's tilt is that attitude's;
- from both directions: on a recording with a gyro bias, the offline tilt is better than the online one, and a
  magnet passing costs the heading no more during it than at its ends plus the gyroscope's drift;
- one model: the C and Python backends give the same numbers, from the generated kernels;
- bad input (NaN rows, dt <= 0, gaps, nothing valid at all) gives finite output and flags, never NaN.
"""
import ctypes
from functools import lru_cache
from pathlib import Path

import numpy as np
import pytest

from sepahrs import Estimator, Status
from sepahrs.runtime import c_backend
from sepahrs.tools.metrics import error_angles
from sepahrs.tools.simulate import MagnetPass, SimulationSettings, simulate

BACKENDS = ["c", "python"]
MAGNET = (90.0, 150.0)  # s, the magnet's pass


@lru_cache(maxsize=None)
def recording(duration=240.0):
    """Motion with a gyro bias of about 0.3 deg/s per axis and a magnet passing during MAGNET."""
    return simulate(SimulationSettings(duration=duration, gyr_bias=(0.005, -0.004, 0.006),
                                       magnets=(MagnetPass(t_start=MAGNET[0], t_end=MAGNET[1]),)))


@lru_cache(maxsize=None)
def smoothed(backend="c", use_mag=True, duration=240.0, frame="enu"):
    r = recording(duration)
    return Estimator(backend=backend, frame=frame).smooth(r.gyr, r.acc, r.mag if use_mag else None, dt=1.0 / r.rate)


def degrees_rms(errors, mask):
    return float(np.degrees(np.sqrt(np.mean(errors[mask] ** 2))))


def test_the_offline_6d_attitude_is_the_same_with_and_without_the_magnetometer():
    nine, six = smoothed(), smoothed(use_mag=False)
    np.testing.assert_array_equal(nine.quaternion_6d, six.quaternion_6d)
    np.testing.assert_array_equal(nine.bias, six.bias)


@pytest.mark.parametrize("frame", ["enu", "ned"])
def test_the_9d_quaternion_has_the_tilt_of_the_6d_attitude(frame):
    res = smoothed(frame=frame)
    tilt_difference = error_angles(res.quaternion, res.quaternion_6d)["inclination"]
    assert np.max(tilt_difference) < 1e-7


def test_the_offline_tilt_is_better_than_the_online_tilt():
    """The bias from both passes and the accelerometer low-passed without lag: a quarter of the online tilt error
    (measured: 0.04 against 0.22 deg)."""
    r = recording()
    online = Estimator().run(r.gyr, r.acc, r.mag, dt=1.0 / r.rate)
    after_start = r.t > 10.0
    tilt = {name: degrees_rms(error_angles(res.quaternion, r.quaternion_true)["inclination"], after_start)
            for name, res in (("online", online), ("offline", smoothed()))}
    assert tilt["offline"] < 0.25 * tilt["online"]
    assert tilt["offline"] < 0.1


def test_a_magnet_costs_the_heading_no_more_during_it_than_at_its_ends_plus_the_drift():
    """The offline heading during the pass stays within its errors at the pass's ends plus the gyroscope's drift
    over the pass at the smoothed bias's error."""
    r, res = recording(), smoothed()
    heading = np.degrees(error_angles(res.quaternion, r.quaternion_true)["heading"])
    during = np.flatnonzero(r.disturbed)
    assert r.t[during[0]] >= MAGNET[0] and r.t[during[-1]] <= MAGNET[1]
    bias_error = np.degrees(np.max(np.linalg.norm(res.bias[during] - r.gyr_bias[during], axis=1)))
    drift = bias_error * (r.t[during[-1]] - r.t[during[0]])
    assert np.max(heading[during]) <= max(heading[during[0]], heading[during[-1]]) + drift


def test_the_c_and_python_backends_agree():
    c, python = smoothed("c", duration=30.0), smoothed("python", duration=30.0)
    for name in ("quaternion", "quaternion_6d", "bias"):
        np.testing.assert_allclose(getattr(c, name), getattr(python, name), rtol=0, atol=1e-12, err_msg=name)
    np.testing.assert_array_equal(c.status, python.status)


@pytest.mark.parametrize("backend", BACKENDS)
def test_smooth_leaves_the_estimator_s_own_state_as_it_was(backend):
    r = recording(30.0)
    est = Estimator(backend=backend)
    est.run(r.gyr[:100], r.acc[:100], r.mag[:100], dt=1.0 / r.rate)
    before = est.quaternion, est.samples
    est.smooth(r.gyr, r.acc, r.mag, dt=1.0 / r.rate)
    np.testing.assert_array_equal(est.quaternion, before[0])
    assert est.samples == before[1]


def damaged(r):
    """The recording with NaN gyroscope, accelerometer and magnetometer rows, dt <= 0 and a 0.7 s gap."""
    gyr, acc, mag = r.gyr.copy(), r.acc.copy(), r.mag.copy()
    dt = np.full(len(gyr), 1.0 / r.rate)
    gyr[100:110] = np.nan
    acc[200:260] = np.nan
    mag[300:900] = np.nan
    dt[400] = 0.0
    dt[401] = -0.01
    dt[500] = 0.7
    return gyr, acc, mag, dt


@pytest.mark.parametrize("backend", BACKENDS)
def test_bad_samples_give_finite_output_and_flags(backend):
    gyr, acc, mag, dt = damaged(recording(30.0))
    res = Estimator(backend=backend).smooth(gyr, acc, mag, dt=dt)
    for name in ("quaternion", "quaternion_6d", "bias"):
        assert np.all(np.isfinite(getattr(res, name))), name
    np.testing.assert_allclose(np.linalg.norm(res.quaternion, axis=1), 1.0, atol=1e-9)
    assert np.all(res.status[100:110] & Status.SAMPLE_REJECTED)
    assert np.all(res.status[400:402] & Status.SAMPLE_REJECTED)
    accepted = res.status[300:900] & Status.SAMPLE_REJECTED == 0
    assert np.all(res.status[300:900][accepted] & Status.MAG_MISSING)
    assert res.status[501] & Status.RESTARTED or res.status[500] & Status.RESTARTED


@pytest.mark.parametrize("backend", BACKENDS)
def test_a_recording_without_one_valid_sample_stays_finite(backend):
    n = 50
    res = Estimator(backend=backend).smooth(np.full((n, 3), np.nan), np.zeros((n, 3)), None, dt=0.01)
    assert np.all(np.isfinite(res.quaternion)) and np.all(np.isfinite(res.quaternion_6d))
    assert np.all(res.status & Status.NOT_INITIALISED)


@pytest.mark.parametrize("backend", BACKENDS)
def test_empty_and_single_sample_recordings(backend):
    est = Estimator(backend=backend)
    empty = est.smooth(np.zeros((0, 3)), np.zeros((0, 3)), dt=0.01)
    assert empty.quaternion.shape == (0, 4) and empty.quaternion_6d.shape == (0, 4)
    one = est.smooth([[0.0, 0.0, 0.0]], [[0.0, 0.0, 9.81]], dt=0.01)
    np.testing.assert_allclose(one.quaternion_6d[0], [1.0, 0.0, 0.0, 0.0], atol=1e-12)


def test_strict_mode_names_the_first_rejected_sample():
    gyr, acc, mag, dt = damaged(recording(30.0))
    with pytest.raises(ValueError, match="sample 100: "):
        Estimator(strict=True).smooth(gyr, acc, mag, dt=dt)


def test_c_refuses_null_arrays_and_invalid_params_writing_nothing():
    lib, n = c_backend.library(), 4
    arrays = {"gyr": np.zeros((n, 3)), "acc": np.tile([0.0, 0.0, 9.81], (n, 1)), "mag": None, "dt": np.full(n, 0.01),
              "work": np.empty(c_backend.SMOOTH_WORK_PER_SAMPLE * n), "q": np.full((n, 4), 7.0),
              "q_6d": np.full((n, 4), 7.0), "bias": np.full((n, 3), 7.0), "status": np.zeros(n, dtype=np.uint32)}
    params = ctypes.byref(c_backend.c_params(Estimator().params))

    def call(params, **replaced):
        values = {**arrays, **replaced}
        return lib.sepahrs_smooth(params, n, *[None if v is None else v.ctypes.data for v in values.values()])

    for name in ("gyr", "acc", "dt", "work", "q", "q_6d", "bias", "status"):
        assert call(params, **{name: None}) == Status.ERROR_PARAMS, name
    bad = c_backend.c_params(Estimator().params)
    bad.tau_acc = -1.0
    assert call(ctypes.byref(bad)) == Status.ERROR_PARAMS
    assert np.all(arrays["q"] == 7.0) and np.all(arrays["bias"] == 7.0)
    assert call(params) & Status.ERROR_PARAMS == 0


def test_the_work_size_is_the_header_s():
    header = (Path(c_backend.RUNTIME_C) / "sepahrs.h").read_text()
    assert f"#define SEPAHRS_SMOOTH_WORK_PER_SAMPLE {c_backend.SMOOTH_WORK_PER_SAMPLE}\n" in header


def rotation(q):
    """R(q), body -> ENU, of a unit quaternion [w x y z]."""
    w, x, y, z = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def random_unit_quaternion(rng):
    q = rng.normal(size=4)
    return q / np.linalg.norm(q)


def test_the_tilt_correction_turns_the_lowpassed_acc_onto_up():
    """The correction after a sample maps the low-passed acc (strapdown frame) onto up, so the 6D attitude maps
    that acc's body direction onto up; and q_6d = correction (x) q."""
    from sepahrs.generated.python import filter as kernels
    rng = np.random.default_rng(3)
    for _ in range(50):
        correction, q = random_unit_quaternion(rng), random_unit_quaternion(rng)
        y = rng.normal(size=3) * rng.uniform(0.1, 20.0)
        correction_next, q_6d = (np.ravel(x) for x in kernels.sepahrs_smoother_tilt_corrected(correction, q, y))
        np.testing.assert_allclose(rotation(correction_next) @ y, [0.0, 0.0, np.linalg.norm(y)], atol=1e-9)
        np.testing.assert_allclose(rotation(q_6d), rotation(correction_next) @ rotation(q), atol=1e-12)


def test_the_fused_bias_is_the_information_weighted_mean():
    """b = (I_f + I_b)^-1 (I_f b_f - I_b b_b), I = P^-1 (the backward pass estimates -b), by NumPy's inverses."""
    from sepahrs.generated.python import filter as kernels
    rng = np.random.default_rng(5)
    for _ in range(50):
        covariances, matrices = [], []
        for _side in range(2):
            factor = rng.normal(size=(3, 3)) * rng.uniform(1e-3, 1e-2, 3)[:, None]
            P = factor @ factor.T + 1e-8 * np.eye(3)
            matrices.append(P)
            covariances.append([P[0, 0], P[1, 1], P[2, 2], P[0, 1], P[0, 2], P[1, 2]])
        b_f, b_b = rng.normal(0.0, 0.01, 3), rng.normal(0.0, 0.01, 3)
        I_f, I_b = np.linalg.inv(matrices[0]), np.linalg.inv(matrices[1])
        expected = np.linalg.solve(I_f + I_b, I_f @ b_f - I_b @ b_b)
        fused = np.ravel(kernels.sepahrs_smoother_fused_bias(b_f, covariances[0], b_b, covariances[1]))
        np.testing.assert_allclose(fused, expected, rtol=1e-6, atol=1e-9)  # rad/s; the inverses of P lose digits
