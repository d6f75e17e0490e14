"""Rotations over arrays of samples, in NumPy: the quaternion product and the conversions the results and the
tools need, vectorised (the per-sample forms are the model's kernels, derive/frames.py). Quaternions are
[w x y z], scalar first, in the last axis."""
import numpy as np
from numpy.typing import ArrayLike


def quaternion_product(p: ArrayLike, q: ArrayLike) -> np.ndarray:
    """Hamilton product p ⊗ q of [w x y z] quaternions, shapes (4,) or (N, 4), broadcast."""
    p, q = np.asarray(p, dtype=float), np.asarray(q, dtype=float)
    pw, px, py, pz = np.moveaxis(p, -1, 0)
    qw, qx, qy, qz = np.moveaxis(q, -1, 0)
    return np.stack([pw * qw - px * qx - py * qy - pz * qz,
                     pw * qx + px * qw + py * qz - pz * qy,
                     pw * qy - px * qz + py * qw + pz * qx,
                     pw * qz + px * qy - py * qx + pz * qw], axis=-1)


def quaternion_conjugate(q: ArrayLike) -> np.ndarray:
    """[w -x -y -z]: the inverse of a unit quaternion, shape (4,) or (N, 4)."""
    return np.asarray(q, dtype=float) * np.array([1.0, -1.0, -1.0, -1.0])


def dcms_from_quaternions(q: ArrayLike) -> np.ndarray:
    """C = R(q)^T for each row [w x y z] (frames.dcm_from_quaternion, vectorised), shape (..., 3, 3)."""
    w, x, y, z = np.moveaxis(np.asarray(q, dtype=float), -1, 0)
    C = np.empty(np.shape(w) + (3, 3))
    C[..., 0, 0] = 1 - 2 * (y * y + z * z)
    C[..., 0, 1] = 2 * (x * y + w * z)
    C[..., 0, 2] = 2 * (x * z - w * y)
    C[..., 1, 0] = 2 * (x * y - w * z)
    C[..., 1, 1] = 1 - 2 * (x * x + z * z)
    C[..., 1, 2] = 2 * (y * z + w * x)
    C[..., 2, 0] = 2 * (x * z + w * y)
    C[..., 2, 1] = 2 * (y * z - w * x)
    C[..., 2, 2] = 1 - 2 * (x * x + y * y)
    return C


# The gimbal lock's bound on cos(pitch): derive/frames.py's EULER_LOCK_COS.
EULER_LOCK_COS = 1e-12


def lock_free_angles(sine_part: np.ndarray, cosine_part: np.ndarray) -> tuple[np.ndarray, ...]:
    """(angle, s, c, cos_pitch) of the first turn of an Euler sequence (frames.lock_free_angle, vectorised):
    atan2 of the entries, (s, c) the entries themselves, and at the lock (cos(pitch) <= EULER_LOCK_COS) 0, 0, 1."""
    n2 = sine_part * sine_part + cosine_part * cosine_part
    locked = n2 <= EULER_LOCK_COS**2
    return (np.where(locked, 0.0, np.arctan2(sine_part, cosine_part)), np.where(locked, 0.0, sine_part),
            np.where(locked, 1.0, cosine_part), np.sqrt(n2))


def eulers_from_dcms(C: np.ndarray) -> np.ndarray:
    """(2) inverted for each DCM: [heading, pitch, roll] in rad (frames.euler_from_dcm, vectorised): at pitch
    +-pi/2 roll = 0 and the heading takes the whole turn about the vertical."""
    roll, s, c, cos_pitch = lock_free_angles(-C[:, 0, 2], C[:, 2, 2])
    heading = np.arctan2(-(c * C[:, 0, 1] + s * C[:, 2, 1]), c * C[:, 0, 0] + s * C[:, 2, 0])
    pitch = np.arctan2(C[:, 1, 2], cos_pitch)
    return np.stack([heading, pitch, roll], axis=-1)


def eulers_zyx_from_quaternions(q: ArrayLike) -> np.ndarray:
    """[roll, pitch, yaw] in rad, aerospace ZYX, for each row [w x y z] (frames.euler_zyx_from_quaternion,
    vectorised): at pitch +-pi/2 roll = 0 and yaw takes the whole turn about the vertical."""
    w, x, y, z = np.moveaxis(np.asarray(q, dtype=float), -1, 0)
    roll, s, c, cos_pitch = lock_free_angles(2 * (y * z + w * x), 1 - 2 * (x * x + y * y))
    pitch = np.arctan2(-2 * (x * z - w * y), cos_pitch)
    yaw = np.arctan2(s * (2 * (x * z + w * y)) - c * (2 * (x * y - w * z)),
                     c * (1 - 2 * (x * x + z * z)) - s * (2 * (y * z - w * x)))
    return np.stack([roll, pitch, yaw], axis=-1)
