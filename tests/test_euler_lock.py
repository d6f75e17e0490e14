"""Euler angles at and near the gimbal lock recompose to the attitude, in every output frame.

Both conventions lock at pitch +-90 deg: the aerospace ZYX angles (euler_zyx, [roll, pitch, yaw], R = Rz(yaw)
Ry(pitch) Rx(roll)) when body x is vertical, the paper's (2) (euler, [heading, pitch, roll], R = C^T =
Rz(-heading) Rx(pitch) Ry(roll)) when body y is. There only yaw -+ roll (heading -+ roll) is defined; the convention
(derive/frames.py EULER_LOCK_COS): roll = 0 and yaw (heading) takes the whole turn about the vertical. Before, the
angles at the lock came from atan2 of rounding: yaw 30, pitch 90, roll 40 gave 90/90/90, 140 deg off recomposed.

Checked for the generated Python and C (double and float) kernels, the NumPy twins of runtime/rotations.py (which
Result uses for arrays) and the Estimator of both backends, set at the pose by a still sensor, in ENU, NED and
NWU; at the lock exactly, within 1e-13 to 1e-9 rad of it and at random poses.
"""
import math

import numpy as np
import pytest

from sepahrs.generated.python import filter as K
from sepahrs.runtime import Estimator
from sepahrs.runtime.rotations import dcms_from_quaternions, eulers_from_dcms, eulers_zyx_from_quaternions

FRAMES = ["enu", "ned", "nwu"]
BACKENDS = ["c", "python"]
# ENU coordinates -> the frame's, written out independently of the model: NED = [n, e, -u], NWU = [n, -e, u].
ENU_TO = {"enu": np.eye(3), "ned": np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]]),
          "nwu": np.array([[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])}
TOLERANCE = {"double": 1e-9, "float": 2e-6}
# pi as the precision rounds it (float's is 8.7e-8 above double's): the angles' range.
PI = {"double": math.pi, "float": float(np.float32(math.pi))}
# Distances (rad) of the pitch from +-pi/2: at the lock, within the lock's band (1e-12 of cos(pitch)) and outside.
LOCK_OFFSETS = [0.0, 1e-13, 1e-12, 1e-11, 1e-10, 1e-9]
ANGLES = np.radians([-180.0, -135.0, -40.0, 0.0, 30.0, 40.0, 90.0, 179.0])
G, H, Z = 9.81, 20.0, -40.0  # gravity, the field's north and up components


def Rx(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def Ry(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def Rz(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rotation(q):
    """R(q) of a unit quaternion [w x y z], written out here."""
    w, x, y, z = np.asarray(q, dtype=float) / np.linalg.norm(q)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def quaternion_of(R):
    """The unit quaternion [w x y z] of a rotation matrix (Shepperd's branches), w >= 0."""
    trace = np.trace(R)
    k = int(np.argmax([trace, R[0, 0], R[1, 1], R[2, 2]]))
    if k == 0:
        q = np.array([1 + trace, R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    elif k == 1:
        q = np.array([R[2, 1] - R[1, 2], 1 + 2 * R[0, 0] - trace, R[0, 1] + R[1, 0], R[0, 2] + R[2, 0]])
    elif k == 2:
        q = np.array([R[0, 2] - R[2, 0], R[0, 1] + R[1, 0], 1 + 2 * R[1, 1] - trace, R[1, 2] + R[2, 1]])
    else:
        q = np.array([R[1, 0] - R[0, 1], R[0, 2] + R[2, 0], R[1, 2] + R[2, 1], 1 + 2 * R[2, 2] - trace])
    q /= np.linalg.norm(q)
    return -q if q[0] < 0 else q


def quaternion_zyx(roll, pitch, yaw):
    """The quaternion of Rz(yaw) Ry(pitch) Rx(roll), from the half angles."""
    cr, sr, cp, sp, cy, sy = (f(a / 2) for a in (roll, pitch, yaw) for f in (math.cos, math.sin))
    return np.array([cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy,
                     cr * cp * sy - sr * sp * cy])


def rotation_zyx(rpy):
    roll, pitch, yaw = rpy
    return Rz(yaw) @ Ry(pitch) @ Rx(roll)


def dcm_of_paper_euler(euler):
    """(2): C = R^T with R = Rz(-heading) Rx(pitch) Ry(roll) (heading clockwise from north, pitch about body x, roll
    about body y)."""
    heading, pitch, roll = euler
    return (Rz(-heading) @ Rx(pitch) @ Ry(roll)).T


def wrapped(angle):
    """angle in [-pi, pi)."""
    return (angle + math.pi) % (2 * math.pi) - math.pi


def lock_poses():
    """[(roll, pitch, yaw)] at pitch +-(pi/2 - offset) for every offset and a grid of roll and yaw."""
    return [(roll, sign * (math.pi / 2 - offset), yaw) for sign in (1.0, -1.0) for offset in LOCK_OFFSETS
            for roll in ANGLES for yaw in ANGLES[::3]]


def random_quaternions(n, seed):
    q = np.random.default_rng(seed).normal(size=(n, 4))
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def zyx_error(rpy, q):
    """max |Rz Ry Rx (rpy) - R(q)|."""
    return float(np.max(np.abs(rotation_zyx(np.ravel(rpy)) - rotation(q))))


def paper_error(euler, C):
    """max |C(2)(euler) - C|."""
    return float(np.max(np.abs(dcm_of_paper_euler(np.ravel(euler)) - C)))


# ---------------------------------------------------------------- the kernels and their NumPy twins

def test_the_reported_pose_recomposes():
    """yaw 30, pitch 90, roll 40 deg: before, 90/90/90 (140 deg off); now roll 0, pitch 90, yaw 30 - 40."""
    q = quaternion_zyx(math.radians(40), math.pi / 2, math.radians(30))
    rpy = np.ravel(K.sepahrs_euler_zyx_from_quaternion(q))
    assert zyx_error(rpy, q) <= 1e-12
    np.testing.assert_allclose(np.degrees(rpy), [0.0, 90.0, -10.0], atol=1e-9)


@pytest.fixture(params=["python", "c_double", "c_float", "numpy"])
def zyx(request):
    """(precision, function q -> [roll, pitch, yaw]) of each implementation."""
    if request.param == "python":
        return "double", lambda q: np.ravel(K.sepahrs_euler_zyx_from_quaternion(q))
    if request.param == "numpy":
        return "double", lambda q: eulers_zyx_from_quaternions(np.asarray(q)[None])[0]
    precision = request.param[2:]
    return precision, request.getfixturevalue("c_libs")[precision].kernel("sepahrs_euler_zyx_from_quaternion")


@pytest.fixture(params=["python", "c_double", "c_float", "numpy"])
def paper(request):
    """(precision, function C -> [heading, pitch, roll]) of each implementation."""
    if request.param == "python":
        return "double", lambda C: np.ravel(K.sepahrs_euler_from_dcm(C))
    if request.param == "numpy":
        return "double", lambda C: eulers_from_dcms(np.asarray(C)[None])[0]
    precision = request.param[2:]
    return precision, request.getfixturevalue("c_libs")[precision].kernel("sepahrs_euler_from_dcm")


def test_zyx_angles_recompose_at_and_near_the_lock(zyx):
    """Rz(yaw) Ry(pitch) Rx(roll) is R(q) to 1e-9 (float: 2e-6) at pitch +-90 deg and within 1e-13 to 1e-9 rad of
    it (the kernel takes the quaternion of whichever frame: the frames are the Estimator's tests below), and at the
    lock (double: within the band) roll is 0, pitch +-pi/2 and yaw the whole turn about the vertical."""
    precision, function = zyx
    worst = 0.0
    for roll, pitch, yaw in lock_poses():
        q = quaternion_of(rotation_zyx((roll, pitch, yaw)))
        if precision == "float":
            q = q.astype(np.float32).astype(float)
        rpy = np.ravel(function(q))
        worst = max(worst, zyx_error(rpy, q))
        assert abs(rpy[1]) <= PI[precision] / 2 and abs(rpy[0]) <= PI[precision] and abs(rpy[2]) <= PI[precision]
        if precision == "double" and math.pi / 2 - abs(pitch) <= 1e-13:
            assert rpy[0] == 0.0, (roll, pitch, yaw, rpy)
            assert abs(rpy[1] - math.copysign(math.pi / 2, pitch)) <= 1e-12
            turn = yaw - roll if pitch > 0 else yaw + roll
            assert abs(wrapped(rpy[2] - turn)) <= 1e-12, (roll, pitch, yaw, rpy)
    assert worst <= TOLERANCE[precision], worst


def test_paper_angles_recompose_at_and_near_the_lock(paper):
    """(2): C(heading, pitch, roll) is the DCM to 1e-9 (float: 2e-6) at pitch +-90 deg (body y vertical) and within
    1e-13 to 1e-9 rad of it, and at the lock roll is 0 and the heading heading -+ roll."""
    precision, function = paper
    worst = 0.0
    for roll, pitch, heading in lock_poses():
        C = dcm_of_paper_euler((heading, pitch, roll))
        if precision == "float":
            C = quaternion_dcm(quaternion_of(C.T).astype(np.float32).astype(float))
        euler = np.ravel(function(C))
        worst = max(worst, paper_error(euler, C))
        assert abs(euler[1]) <= PI[precision] / 2 and abs(euler[0]) <= PI[precision] and abs(euler[2]) <= PI[precision]
        if precision == "double" and math.pi / 2 - abs(pitch) <= 1e-13:
            assert euler[2] == 0.0, (heading, pitch, roll, euler)
            assert abs(euler[1] - math.copysign(math.pi / 2, pitch)) <= 1e-12
            turn = heading - roll if pitch > 0 else heading + roll
            assert abs(wrapped(euler[0] - turn)) <= 1e-12, (heading, pitch, roll, euler)
    assert worst <= TOLERANCE[precision], worst


def quaternion_dcm(q):
    """C = R(q)^T."""
    return rotation(q).T


def test_zyx_angles_recompose_at_random_poses(zyx):
    """1000 random attitudes and their negated quaternions: the angles recompose to 1e-12 (float: 2e-6)."""
    precision, function = zyx
    tolerance = 1e-12 if precision == "double" else TOLERANCE["float"]
    for q in random_quaternions(1000, 7):
        for q_in in (q, -q):
            if precision == "float":
                q_in = q_in.astype(np.float32).astype(float)
            rpy = np.ravel(function(q_in))
            assert zyx_error(rpy, q_in) <= tolerance and abs(rpy[1]) <= PI[precision] / 2


def test_paper_angles_recompose_at_random_poses(paper):
    """The DCMs of 1000 random attitudes: the angles recompose by (2) to 1e-12 (float: 2e-6)."""
    precision, function = paper
    tolerance = 1e-12 if precision == "double" else TOLERANCE["float"]
    for q in random_quaternions(1000, 8):
        if precision == "float":
            q = q.astype(np.float32).astype(float)
        euler = np.ravel(function(quaternion_dcm(q)))
        assert paper_error(euler, quaternion_dcm(q)) <= tolerance and abs(euler[1]) <= PI[precision] / 2


def test_the_numpy_twins_are_the_kernels():
    """runtime/rotations.py (Result's arrays) gives the generated kernels' angles, at the lock and elsewhere: the
    same convention, to 1e-15."""
    poses = lock_poses()
    q = np.concatenate([np.array([quaternion_zyx(*pose) for pose in poses]), random_quaternions(500, 3)])
    zyx = eulers_zyx_from_quaternions(q)
    C = dcms_from_quaternions(np.concatenate([q, np.array([quaternion_of(dcm_of_paper_euler(p[::-1]).T)
                                                           for p in poses])]))
    paper = eulers_from_dcms(C)
    for k in range(len(q)):
        np.testing.assert_allclose(zyx[k], np.ravel(K.sepahrs_euler_zyx_from_quaternion(q[k])), rtol=0, atol=1e-15)
    for k in range(len(C)):
        np.testing.assert_allclose(paper[k], np.ravel(K.sepahrs_euler_from_dcm(C[k])), rtol=0, atol=1e-15)


# ---------------------------------------------------------------- through the Estimator, in every frame

def still_at(C_enu, backend, frame, samples=60):
    """An Estimator run on a still sensor whose attitude is C_{ENU->b} = C_enu (a second at 60 Hz): (estimator,
    result)."""
    acc = np.tile(G * C_enu[:, 2], (samples, 1))
    mag = np.tile(C_enu @ np.array([0.0, H, Z]), (samples, 1))
    est = Estimator(backend=backend, frame=frame)
    return est, est.run(np.zeros((samples, 3)), acc, mag, dt=1 / 60)


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("frame", FRAMES)
def test_the_estimator_s_zyx_angles_recompose_at_the_lock(backend, frame):
    """A still sensor with body x vertical (pitch +-90 deg in the frame, and 1e-9 rad off it): the getter's and
    the Result's euler_zyx recompose to the frame's quaternion to 1e-9, and the pitch is at the lock."""
    for roll, pitch, yaw in [(math.radians(40), math.pi / 2, math.radians(30)),
                             (math.radians(-120), -math.pi / 2, math.radians(75)),
                             (math.radians(10), math.pi / 2 - 1e-9, math.radians(-150)),
                             (math.radians(170), -(math.pi / 2 - 1e-9), math.radians(5))]:
        R_frame = rotation_zyx((roll, pitch, yaw))             # body -> frame
        est, res = still_at((ENU_TO[frame].T @ R_frame).T, backend, frame)
        q = est.quaternion
        assert np.max(np.abs(rotation(q) - R_frame)) <= 1e-6  # the estimate is at the pose
        for rpy in (est.euler_zyx, res.euler_zyx[-1]):
            assert zyx_error(rpy, q) <= 1e-9, (frame, roll, pitch, yaw, np.degrees(rpy))
            assert abs(abs(rpy[1]) - math.pi / 2) <= 1e-6
        np.testing.assert_allclose(res.euler_zyx[-1], est.euler_zyx, rtol=0, atol=1e-15)


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("frame", FRAMES)
def test_the_estimator_s_paper_angles_recompose_at_the_lock(backend, frame):
    """A still sensor with body y vertical (the paper's pitch +-90 deg, and 1e-9 rad off it): the getter's and the
    Result's euler recompose by (2) to the ENU DCM (the paper's angles are the ENU ones in every frame) to 1e-9.
    (The two need not agree near the lock: the Result's DCM is the quaternion's, the getter's the state's, and there
    a rounding of the DCM moves heading and roll together by far more.)"""
    for heading, pitch, roll in [(math.radians(30), math.pi / 2, math.radians(40)),
                                 (math.radians(-100), -math.pi / 2, math.radians(-65)),
                                 (math.radians(160), math.pi / 2 - 1e-9, math.radians(20)),
                                 (math.radians(-20), -(math.pi / 2 - 1e-9), math.radians(135))]:
        est, res = still_at(dcm_of_paper_euler((heading, pitch, roll)), backend, frame)
        C_enu = est.dcm @ ENU_TO[frame]
        assert np.max(np.abs(C_enu - dcm_of_paper_euler((heading, pitch, roll)))) <= 1e-6
        for euler in (est.euler, res.euler[-1]):
            assert paper_error(euler, C_enu) <= 1e-9, (frame, heading, pitch, roll, np.degrees(euler))
            assert abs(abs(euler[1]) - math.pi / 2) <= 1e-6


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("frame", FRAMES)
def test_the_estimator_s_angles_recompose_at_random_poses(backend, frame):
    """Still sensors at random attitudes: both sets of angles, getter and Result, recompose to 1e-9."""
    for q_enu in random_quaternions(6, 11 + FRAMES.index(frame)):
        est, res = still_at(rotation(q_enu).T, backend, frame, samples=12)
        q, C_enu = est.quaternion, est.dcm @ ENU_TO[frame]
        for rpy, euler in ((est.euler_zyx, est.euler), (res.euler_zyx[-1], res.euler[-1])):
            assert zyx_error(rpy, q) <= 1e-9 and paper_error(euler, C_enu) <= 1e-9
