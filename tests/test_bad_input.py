"""Bad input gets the defined result of runtime/c/sepahrs.h, identically in both backends:
the right status flags, the right kernel (or none), and never a NaN or non-orthonormal state."""
import ctypes
import math

import numpy as np
import pytest

from sepahrs.generated.python import sepahrs_kernels as K
from sepahrs.runtime import Estimator, Status, c_backend
from sepahrs.runtime.params import Params

BACKENDS = ["c", "python"]
ATTITUDES = ["dcm", "quaternion"]
COMBINATIONS = [("unseparated", "dcm"), ("columns", "dcm"), ("orthogonal", "dcm"),
                ("unseparated", "quaternion"), ("orthogonal", "quaternion")]
G, H, Z = 9.81, 19.0, -47.0
DT = 0.01
GYR = [0.05, -0.02, 0.1]
C0 = np.asarray(K.sepahrs_dcm_from_euler([0.3, 0.2, -0.1]))
ACC0, MAG0 = G * C0[:, 2], C0 @ [0.0, H, Z]
NAN, INF = math.nan, math.inf


def aligned_estimator(backend, attitude="dcm", scheme="orthogonal", **kw):
    """An estimator aligned by (8)-(9) at C0 from noise-free samples."""
    est = Estimator(scheme=scheme, attitude=attitude, backend=backend, **kw)
    assert est.update([0.0, 0.0, 0.0], ACC0, MAG0, dt=DT) == Status.OK
    return est


def gain(tau):
    return (1 - math.exp(-DT / tau)) * np.eye(3)


def after_kernel(est, attitude, name, *inputs):
    """The quaternion after kernel `name` (with {form} for the attitude form) from est's attitude."""
    x = est.dcm if attitude == "dcm" else est.quaternion
    out = getattr(K, name.format(form=attitude))(x, *inputs)
    return np.ravel(K.sepahrs_quaternion_from_dcm(out) if attitude == "dcm" else out)


def predicted(est, attitude, gyr=GYR):
    return after_kernel(est, attitude, "sepahrs_predict_{form}", gyr, DT)


def updated_6d(est, attitude, acc, gyr=GYR):
    return after_kernel(est, attitude, "sepahrs_update_{form}_6d", gyr, acc, DT, gain(3.0), G)


def updated_9d(est, attitude, acc, mag, gyr=GYR, scheme="orthogonal"):
    return after_kernel(est, attitude, "sepahrs_update_{form}_" + scheme, gyr, acc, mag, DT, gain(3.0), gain(9.0),
                        G, H, Z)


def assert_quaternion(est, expected):
    assert np.max(np.abs(est.quaternion - expected)) <= 1e-12


def direction_at(angle, axis, reference):
    """A unit vector at `angle` rad from `reference`, turned toward `axis`."""
    r = reference / np.linalg.norm(reference)
    normal = np.cross(r, axis)
    normal /= np.linalg.norm(normal)
    return math.cos(angle) * r + math.sin(angle) * np.cross(normal, r)


# ---------------------------------------------------------------- gyroscope and dt: the sample is rejected

@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("gyr", [[NAN, 0, 0], [0, INF, 0], [0, 0, -INF]], ids=str)
def test_non_finite_gyroscope_rejects_the_sample(backend, gyr):
    est = aligned_estimator(backend)
    before = est.quaternion
    assert est.update(gyr, ACC0, MAG0, dt=DT) == Status.SAMPLE_REJECTED
    np.testing.assert_array_equal(est.quaternion, before)


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("dt", [0.0, -0.01, NAN, INF, 1.0 + 1e-9], ids=str)
def test_bad_dt_rejects_the_sample(backend, dt):
    est = aligned_estimator(backend)
    before = est.quaternion
    assert est.update(GYR, ACC0, MAG0, dt=dt) == Status.SAMPLE_REJECTED
    np.testing.assert_array_equal(est.quaternion, before)


@pytest.mark.parametrize("backend", BACKENDS)
def test_dt_max_itself_is_accepted(backend):
    est = aligned_estimator(backend, dt_max=DT)
    assert est.update(GYR, ACC0, MAG0, dt=DT) == Status.OK


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("attitude", ATTITUDES)
@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_saturated_gyroscope_is_clipped(backend, attitude, sign):
    est = aligned_estimator(backend, attitude)
    expected = updated_9d(est, attitude, ACC0, MAG0, gyr=[sign * 34.9, 0.1, -0.2])
    assert est.update([sign * 50.0, 0.1, -0.2], ACC0, MAG0, dt=DT) == Status.GYR_SATURATED
    assert_quaternion(est, expected)


# ---------------------------------------------------------------- accelerometer: prediction only

BAD_ACC = {
    "nan": [NAN, 0.0, G], "inf": [0.0, INF, 0.0], "zero": [0.0, 0.0, 0.0], "tiny": [1e-13, 0.0, 0.0],
    "2g": 2.0 * ACC0, "0.4g": 0.4 * ACC0, "overflow": 1e160 * ACC0,
}


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("attitude", ATTITUDES)
@pytest.mark.parametrize("case", BAD_ACC)
def test_bad_accelerometer_leaves_only_the_prediction(backend, attitude, case):
    est = aligned_estimator(backend, attitude)
    expected = predicted(est, attitude)
    assert est.update(GYR, BAD_ACC[case], MAG0, dt=DT) == Status.ACC_REJECTED
    assert_quaternion(est, expected)


@pytest.mark.parametrize("backend", BACKENDS)
def test_overflowing_accelerometer_is_rejected_even_without_norm_check(backend):
    est = aligned_estimator(backend, acc_rejection=INF)
    assert est.update(GYR, 1e160 * ACC0, MAG0, dt=DT) == Status.ACC_REJECTED
    assert est.update(GYR, 3.0 * ACC0, MAG0, dt=DT) == Status.OK


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("scale", [0.55, 1.45])
def test_accelerometer_within_the_rejection_band_is_used(backend, scale):
    est = aligned_estimator(backend)
    expected = updated_9d(est, "dcm", scale * ACC0, MAG0)
    assert est.update(GYR, scale * ACC0, MAG0, dt=DT) == Status.OK
    assert_quaternion(est, expected)


# ---------------------------------------------------------------- magnetometer: the 6D update

@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("attitude", ATTITUDES)
@pytest.mark.parametrize("mag", [None, [NAN, 0.0, 0.0], [0.0, INF, 0.0], [-INF, NAN, 1.0]], ids=str)
def test_missing_magnetometer_gives_the_6d_update(backend, attitude, mag):
    est = aligned_estimator(backend, attitude)
    expected = updated_6d(est, attitude, ACC0)
    assert est.update(GYR, ACC0, mag, dt=DT) == Status.MAG_MISSING
    assert_quaternion(est, expected)


UNINFORMATIVE_MAG = {
    "zero": np.zeros(3), "along up": 3.0 * ACC0, "along down": -ACC0,
    "5 deg from up": 50.0 * direction_at(math.radians(5.0), [1.0, 0.0, 0.0], ACC0),
    "overflow": 1e200 * MAG0,
}


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("attitude", ATTITUDES)
@pytest.mark.parametrize("case", UNINFORMATIVE_MAG)
def test_magnetometer_without_heading_information_is_rejected(backend, attitude, case):
    est = aligned_estimator(backend, attitude)
    expected = updated_6d(est, attitude, ACC0)
    assert est.update(GYR, ACC0, UNINFORMATIVE_MAG[case], dt=DT) == Status.MAG_REJECTED
    assert_quaternion(est, expected)


@pytest.mark.parametrize("backend", BACKENDS)
def test_magnetometer_beyond_the_minimum_angle_is_used(backend):
    est = aligned_estimator(backend)
    mag = 50.0 * direction_at(math.radians(7.0), [1.0, 0.0, 0.0], ACC0)  # sin 7 deg = 0.12 > 0.1
    expected = updated_9d(est, "dcm", ACC0, mag)
    assert est.update(GYR, ACC0, mag, dt=DT) == Status.OK
    assert_quaternion(est, expected)


@pytest.mark.parametrize("backend", BACKENDS)
def test_nan_rows_mark_missing_magnetometer_samples(backend):
    n = 20
    mag = np.tile(MAG0, (n, 1))
    mag[[3, 7, 8]] = NAN
    res = aligned_estimator(backend).run(np.zeros((n, 3)), np.tile(ACC0, (n, 1)), mag, dt=DT)
    np.testing.assert_array_equal(np.flatnonzero(res.status & Status.MAG_MISSING), [3, 7, 8])
    assert np.all(res.status & ~Status.MAG_MISSING == 0)


# ---------------------------------------------------------------- a kernel result that is not an attitude

@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("scheme", ["unseparated", "columns", "orthogonal"])
def test_overflowing_kernel_result_keeps_the_state(backend, scheme):
    """m / H overflows the squared norms inside the kernel: the DCM collapses, the sample is rejected."""
    est = aligned_estimator(backend, "dcm", scheme, field=(1e-11, Z))
    before = est.quaternion
    assert est.update(GYR, ACC0, 1e150 * MAG0, dt=DT) == Status.SAMPLE_REJECTED
    np.testing.assert_array_equal(est.quaternion, before)
    assert est.update(GYR, ACC0, None, dt=DT) == Status.MAG_MISSING  # and goes on


# ---------------------------------------------------------------- initialisation

@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("attitude", ATTITUDES)
def test_nothing_happens_before_an_accepted_accelerometer(backend, attitude):
    est = Estimator(attitude=attitude, backend=backend)
    assert est.update(GYR, [NAN, 0, 0], MAG0, dt=DT) == Status.ACC_REJECTED | Status.NOT_INITIALISED
    assert est.update([NAN, 0, 0], ACC0, MAG0, dt=DT) == Status.SAMPLE_REJECTED | Status.NOT_INITIALISED
    assert est.update(GYR, ACC0, MAG0, dt=-1.0) == Status.SAMPLE_REJECTED | Status.NOT_INITIALISED
    assert not est.initialised and est.field is None
    np.testing.assert_array_equal(est.quaternion, [1.0, 0.0, 0.0, 0.0])
    np.testing.assert_array_equal(est.dcm, np.eye(3))
    assert est.update(GYR, ACC0, MAG0, dt=DT) == Status.OK
    assert est.initialised and np.max(np.abs(est.dcm - C0)) <= 1e-12


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("attitude", ATTITUDES)
def test_alignment_without_magnetometer_then_with(backend, attitude):
    est = Estimator(attitude=attitude, backend=backend)
    assert est.update(GYR, ACC0, None, dt=DT) == Status.MAG_MISSING
    assert est.initialised and est.field is None
    assert np.max(np.abs(est.dcm[:, 2] - C0[:, 2])) <= 1e-12  # the tilt, with an arbitrary heading
    assert est.update([0.0, 0.0, 0.0], ACC0, MAG0, dt=DT) == Status.OK  # 6D update, then the heading
    assert np.max(np.abs(est.dcm - C0)) <= 1e-12
    assert est.field == pytest.approx((H, Z), abs=1e-12)


# ---------------------------------------------------------------- strict mode

@pytest.mark.parametrize("backend", BACKENDS)
def test_strict_run_raises_with_index_and_reason_and_keeps_the_state(backend):
    est = Estimator(backend=backend, strict=True)
    n = 10
    gyr, acc, mag = np.zeros((n, 3)), np.tile(ACC0, (n, 1)), np.tile(MAG0, (n, 1))
    mag[2] = NAN  # missing: not a rejection
    est.run(gyr, acc, mag, dt=DT)
    before = est.quaternion
    acc[4] = 0.0
    with pytest.raises(ValueError, match=r"sample 14: accelerometer rejected"):
        est.run(gyr, acc, mag, dt=DT)
    np.testing.assert_array_equal(est.quaternion, before)
    assert est.samples == 10
    with pytest.raises(ValueError, match=r"sample 10: sample rejected"):
        est.update([NAN, 0, 0], ACC0, MAG0, dt=DT)
    with pytest.raises(ValueError, match=r"sample 10: magnetometer rejected"):
        est.update(GYR, ACC0, ACC0, dt=DT)
    np.testing.assert_array_equal(est.quaternion, before)
    assert est.update(GYR, ACC0, None, dt=DT) == Status.MAG_MISSING
    assert est.samples == 11


@pytest.mark.parametrize("backend", BACKENDS)
def test_flagging_mode_does_not_raise(backend):
    est = aligned_estimator(backend)
    assert est.update([NAN, 0, 0], [0, 0, 0], [0, 0, 0], dt=-1.0) == Status.SAMPLE_REJECTED


# ---------------------------------------------------------------- any garbage: valid state, backends agree

def garbage_recording(n, seed):
    """Valid samples near C0 with every kind of bad value mixed in."""
    rng = np.random.default_rng(seed)
    gyr = rng.normal(0, 0.5, (n, 3))
    acc = ACC0 + rng.normal(0, 0.5, (n, 3))
    mag = MAG0 + rng.normal(0, 2.0, (n, 3))
    dt = np.full(n, DT)
    bad_values = [NAN, INF, -INF, 0.0, 1e-20, 1e30, 1e200, -1e200]
    for array in (gyr, acc, mag):
        rows = rng.random(n) < 0.05
        array[rows, rng.integers(0, 3, rows.sum())] = rng.choice(bad_values, rows.sum())
    acc[rng.random(n) < 0.03] = 0.0
    mag[rng.random(n) < 0.03] = 0.0
    parallel = rng.random(n) < 0.03
    mag[parallel] = 5.0 * acc[parallel]
    gyr[rng.random(n) < 0.03] *= 100.0  # saturated
    bad_dt = rng.random(n) < 0.03
    dt[bad_dt] = rng.choice([0.0, -DT, NAN, INF, 2.0, 1e-300], bad_dt.sum())
    return gyr, acc, mag, dt


@pytest.mark.parametrize("scheme,attitude", COMBINATIONS)
def test_garbage_never_spoils_the_state_and_both_backends_agree(scheme, attitude):
    gyr, acc, mag, dt = garbage_recording(4000, seed=3)
    results = {}
    for backend in BACKENDS:
        est = Estimator(scheme=scheme, attitude=attitude, backend=backend)
        parts = []
        for s in np.array_split(np.arange(4000), 40):
            parts.append(est.run(gyr[s], acc[s], mag[s], dt=dt[s]))
            C = est.dcm
            assert np.max(np.abs(C.T @ C - np.eye(3))) <= 1e-12
        results[backend] = (np.concatenate([p.quaternion for p in parts]), np.concatenate([p.status for p in parts]))
    (q_c, s_c), (q_py, s_py) = results["c"], results["python"]
    np.testing.assert_array_equal(s_c, s_py)
    assert np.max(np.abs(q_c - q_py)) <= 1e-12
    assert np.all(np.isfinite(q_c)) and np.all(np.abs(np.linalg.norm(q_c, axis=1) - 1) <= 1e-12)
    for flag in (Status.ACC_REJECTED, Status.MAG_REJECTED, Status.MAG_MISSING, Status.GYR_SATURATED,
                 Status.SAMPLE_REJECTED, Status.OK):
        assert np.any((s_c & flag) if flag else (s_c == 0)), flag


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("scheme", ["unseparated", "columns", "orthogonal"])
def test_garbage_keeps_the_dcm_orthonormal_sample_by_sample(backend, scheme):
    gyr, acc, mag, dt = garbage_recording(1500, seed=4)
    est = Estimator(scheme=scheme, attitude="dcm", backend=backend)
    for k in range(1500):
        est.update(gyr[k], acc[k], mag[k], dt=dt[k])
        C = est.dcm
        assert np.max(np.abs(C.T @ C - np.eye(3))) <= 1e-12, k


# ---------------------------------------------------------------- C: a state whose init failed stays inert

def test_c_updates_after_a_failed_init_return_the_params_error():
    lib = c_backend.library()
    state = c_backend.CState()
    params = c_backend.c_params(Params(scheme="columns", attitude="quaternion"))
    assert lib.sepahrs_init(ctypes.byref(state), ctypes.byref(params)) == Status.ERROR_PARAMS
    vector = c_backend.real * 3
    status = lib.sepahrs_update(ctypes.byref(state), vector(*GYR), vector(*ACC0), vector(*MAG0), DT)
    assert status == Status.ERROR_PARAMS
    q = (c_backend.real * 4)()
    lib.sepahrs_get_quaternion(ctypes.byref(state), q)
    assert list(q) == [1.0, 0.0, 0.0, 0.0]
