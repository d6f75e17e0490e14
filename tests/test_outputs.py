"""The outputs users read: the frame of the quaternion and DCM (ENU, NED, NWU), the aerospace ZYX Euler angles
beside the paper's, and a run's results as VQF's batch gives them (per-sample bias, the flags by name, the 6D
quaternion), and reset()."""
import math

import numpy as np
import pytest

from sepahrs.generated.python import filter as K
from sepahrs.runtime import Estimator, Status
from sepahrs.tools.simulate import MagnetPass, SimulationSettings, simulate

BACKENDS = ["c", "python"]
# ENU coordinates -> the frame's, written out independently of the model: NED = [n, e, -u], NWU = [n, -e, u].
ENU_TO = {"ned": np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]]),
          "nwu": np.array([[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])}


def recording(duration=20.0):
    return simulate(SimulationSettings(duration=duration, magnets=(MagnetPass(),), seed=3))


def rotation(q):
    """R(q) of a unit quaternion [w x y z], written out here."""
    w, x, y, z = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def rotation_zyx(roll, pitch, yaw):
    """Rz(yaw) Ry(pitch) Rx(roll)."""
    cr, sr, cp, sp, cy, sy = (f(a) for a in (roll, pitch, yaw) for f in (math.cos, math.sin))
    Rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    Ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    Rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return Rz @ Ry @ Rx


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("frame", ["ned", "nwu"])
def test_the_outputs_in_a_frame_are_the_enu_ones_rotated(backend, frame):
    """Each sample's quaternion and DCM in NED / NWU are the ENU ones carried into the frame; the paper's Euler
    angles do not change; the per-sample getters give the batch's values."""
    rec = recording()
    n = 1500
    enu = Estimator(backend=backend).run(rec.gyr[:n], rec.acc[:n], rec.mag[:n], dt=1 / rec.rate)
    est = Estimator(backend=backend, frame=frame)
    other = est.run(rec.gyr[:n], rec.acc[:n], rec.mag[:n], dt=1 / rec.rate)
    for k in range(0, n, 97):
        np.testing.assert_allclose(rotation(other.quaternion[k]), ENU_TO[frame] @ rotation(enu.quaternion[k]),
                                   atol=1e-14)
        np.testing.assert_allclose(other.dcm[k], enu.dcm[k] @ ENU_TO[frame].T, atol=1e-14)
    np.testing.assert_allclose(other.euler, enu.euler, atol=1e-12)
    np.testing.assert_array_equal(est.quaternion, other.quaternion[-1])
    np.testing.assert_allclose(est.dcm, other.dcm[-1], atol=1e-14)
    np.testing.assert_allclose(est.euler, other.euler[-1], atol=1e-12)


def test_ten_degrees_about_x_is_roll_ten():
    """The aerospace convention: a turn about body x is roll, about y pitch, about z yaw."""
    for axis, expected in ((0, [10, 0, 0]), (1, [0, 10, 0]), (2, [0, 0, 10])):
        q = np.zeros(4)
        q[0], q[1 + axis] = math.cos(math.radians(5)), math.sin(math.radians(5))
        np.testing.assert_allclose(np.degrees(np.ravel(K.sepahrs_euler_zyx_from_quaternion(q))), expected,
                                   atol=1e-12)


def test_euler_zyx_rebuilds_the_rotation():
    """R(q) = Rz(yaw) Ry(pitch) Rx(roll) for random unit quaternions, pitch within [-pi/2, pi/2]."""
    rng = np.random.default_rng(5)
    for q in rng.normal(size=(200, 4)):
        q /= np.linalg.norm(q)
        roll, pitch, yaw = np.ravel(K.sepahrs_euler_zyx_from_quaternion(q))
        assert abs(pitch) <= math.pi / 2
        np.testing.assert_allclose(rotation_zyx(roll, pitch, yaw), rotation(q), atol=1e-12)


@pytest.mark.parametrize("frame", ["enu", "ned"])
def test_result_euler_zyx_is_the_getter_s(frame):
    rec = recording()
    results = {}
    for backend in BACKENDS:
        est = Estimator(backend=backend, frame=frame)
        res = est.run(rec.gyr[:800], rec.acc[:800], rec.mag[:800], dt=1 / rec.rate)
        np.testing.assert_allclose(res.euler_zyx[-1], est.euler_zyx, atol=1e-12)
        results[backend] = res.euler_zyx
    np.testing.assert_allclose(results["c"], results["python"], atol=1e-9)


@pytest.mark.parametrize("backend", BACKENDS)
def test_a_run_gives_the_bias_and_the_flags_by_name_per_sample(backend):
    rec = recording(40.0)  # the magnet passes from 20 s to 35 s
    est = Estimator(backend=backend)
    res = est.run(rec.gyr, rec.acc, rec.mag, dt=1 / rec.rate)
    np.testing.assert_array_equal(res.bias[-1], est.bias)
    assert res.bias.shape == (len(rec.gyr), 3) and np.all(np.isfinite(res.bias))
    for name, flag in (("rest", Status.AT_REST), ("mag_disturbed", Status.MAG_DISTURBED),
                       ("restarted", Status.RESTARTED)):
        np.testing.assert_array_equal(getattr(res, name), (res.status & flag) != 0, name)
    assert res.mag_disturbed.any() and not res.mag_disturbed.all()  # the magnet passes


@pytest.mark.parametrize("backend", BACKENDS)
def test_reset_starts_over(backend):
    rec = recording(5.0)
    est = Estimator(backend=backend)
    first = est.run(rec.gyr, rec.acc, rec.mag, dt=1 / rec.rate)
    est.reset()
    assert not est.initialised and est.samples == 0
    again = est.run(rec.gyr, rec.acc, rec.mag, dt=1 / rec.rate)
    np.testing.assert_array_equal(again.quaternion, first.quaternion)
    np.testing.assert_array_equal(again.status, first.status)


@pytest.mark.parametrize("backend", BACKENDS)
def test_the_6d_quaternion_is_the_run_without_magnetometer(backend):
    """with_6d: quaternion_6d is the filter's on the same samples without magnetometer, per sample and in the
    batch; with the separated scheme its tilt is the 9D one's."""
    rec = recording()
    n = 1200
    est = Estimator(backend=backend, with_6d=True)
    res = est.run(rec.gyr[:n], rec.acc[:n], rec.mag[:n], dt=1 / rec.rate)
    alone = Estimator(backend=backend).run(rec.gyr[:n], rec.acc[:n], None, dt=1 / rec.rate)
    np.testing.assert_array_equal(res.quaternion_6d, alone.quaternion)
    np.testing.assert_allclose(res.dcm[:, :, 2], alone.dcm[:, :, 2], atol=1e-12)  # up in body axes: the tilt
    est.update(rec.gyr[n], rec.acc[n], rec.mag[n], dt=1 / rec.rate)
    single = Estimator(backend=backend)
    single.run(rec.gyr[:n + 1], rec.acc[:n + 1], None, dt=1 / rec.rate)
    np.testing.assert_array_equal(est.quaternion_6d, single.quaternion)
    assert Estimator(backend=backend, attitude="dcm").quaternion_6d is None


def test_a_slice_of_a_result_is_the_result_of_those_samples():
    r = recording()
    res = Estimator(frame="ned", with_6d=True).run(r.gyr, r.acc, r.mag, dt=1.0 / r.rate)
    part = res[100:300]
    assert part.frame == "ned" and len(part.status) == 200
    for name in ("quaternion", "bias", "status", "quaternion_6d", "dcm", "euler", "euler_zyx", "rest"):
        np.testing.assert_array_equal(getattr(part, name), getattr(res, name)[100:300], err_msg=name)
    with pytest.raises(TypeError, match="slice"):
        res[5]
