"""The three correction schemes, for the DCM and for the quaternion, each as two stages.

- `unseparated`: the paper's baseline, (14) then (15).
- `columns` (method 1, DCM only): column 3 from the accelerometer stage,
  column 2 from the magnetometer stage.
- `orthogonal` (method 2): the magnetometer stage uses the horizontal field
  against the reference [0 H 0], which projects on eta only.

Every scheme is the accelerometer stage (14) followed by the scheme's magnetometer
stage, which sees the predicted and the accelerometer-corrected attitude but never
the accelerometer; the filter (derive/estimator.py) calls the two halves from its two
channels. Every DCM scheme ends with a re-orthonormalisation that keeps column 3
(`frames.orthonormalized_keeping_up`), so a separated magnetometer stage cannot
reach the tilt through it.
"""
import casadi as ca

from .correction import accel_stage, corrected, correction_signal, mag_stage
from .frames import (dcm_from_quaternion, dcm_turned_by, orthonormalized_keeping_up, quaternion_of_correction,
                     quaternion_product, quaternion_turning, turn_of_direction, turns_composed)
from .numerics import normalized_or, reciprocal_or_zero
from .position_sensors import horizontal_field, up_column_from_accel

DCM_SCHEMES = ("unseparated", "columns", "orthogonal")
QUATERNION_SCHEMES = ("unseparated", "orthogonal")
# The filter's forms and their schemes; the heading-offset form (derive/estimator.py) is the quaternion's with the
# magnetometer's turns about up kept apart from the 6D attitude, so only a scheme that turns about up alone fits it.
SCHEMES_OF_FORM = {"dcm": DCM_SCHEMES, "quaternion": QUATERNION_SCHEMES, "heading_offset": ("orthogonal",)}


def dcm_mag_stage_unseparated(C_hat, C_a, mag, K_m, H, Z):
    """(15) after (14): column 3 corrected again, by the magnetometer."""
    return orthonormalized_keeping_up(mag_stage(C_a, mag, K_m, H, Z), C_hat)


def dcm_mag_stage_columns(C_hat, C_a, mag, K_m, H, Z):
    """Method 1: column 2 of the magnetometer stage (15), column 3 of the accelerometer stage."""
    C_m = mag_stage(C_a, mag, K_m, H, Z)
    return orthonormalized_keeping_up(ca.horzcat(C_a[:, 0], C_m[:, 1], C_a[:, 2]), C_hat)


def dcm_mag_stage_orthogonal(C_hat, C_a, mag, K_m, H, Z):
    """Method 2: column 2 against m_perp / H, reference [0 H 0] (17); Z is not used."""
    up = normalized_or(C_a[:, 2], C_hat[:, 2])
    north_ps = horizontal_field(mag, up) * reciprocal_or_zero(H)
    c2 = corrected(C_a[:, 1], K_m, correction_signal(C_a[:, 1], north_ps))
    return orthonormalized_keeping_up(ca.horzcat(C_a[:, 0], c2, C_a[:, 2]), C_hat)


def orthogonal_mag_turn(C, mag, K_m, H):
    """Method 2 as the turn about up it is. For an orthonormal C, column 2 pulled toward m_perp / H by K_m and
    re-orthonormalised with column 3 kept (dcm_mag_stage_orthogonal) is C turned about up, C Rz^T, by the angle of
    the pulled column's horizontal components [c1 . c2', c2 . c2'] (its vertical one is what the
    re-orthonormalisation drops): returned as the turn [w, z] of frames.quaternion_turned_by (cos and sin of half
    the angle, no trigonometry; the identity where the pulled column has no horizontal part). The parts are taken
    as 1 + c2 . d and c1 . d, d = pulled - c2 = -K_m (10)'s signal (c2 . c2 = 1 and c1 . c2 = 0 for an orthonormal
    C), so no gain (K_m = 0) turns by exactly nothing, not by C's rounding."""
    c1, c2, up = C[:, 0], C[:, 1], C[:, 2]
    pull = -K_m @ correction_signal(c2, horizontal_field(mag, up) * reciprocal_or_zero(H))  # (11): pulled - c2
    return turn_of_direction(1 + ca.dot(c2, pull), ca.dot(c1, pull))


def dcm_corrected_6d(C_hat, acc, K_a, g):
    """(14) alone, re-orthonormalised: the same for every scheme without magnetometer."""
    return orthonormalized_keeping_up(accel_stage(C_hat, acc, K_a, g), C_hat)


DCM_MAG_STAGES = {
    "unseparated": dcm_mag_stage_unseparated,
    "columns": dcm_mag_stage_columns,
    "orthogonal": dcm_mag_stage_orthogonal,
}


def dcm_corrected(scheme, C_hat, acc, mag, K_a, K_m, g, H, Z):
    """One correction of the DCM by `scheme`: (14), then the scheme's magnetometer stage."""
    return DCM_MAG_STAGES[scheme](C_hat, accel_stage(C_hat, acc, K_a, g), mag, K_m, H, Z)


# Quaternion schemes. A correction is a rotation in body axes, q <- q (x) r, which moves the
# body-axes columns c to R(r)^T c. The accelerometer stage is (14) as a rotation: the minimal one
# that turns c3 onto (14)'s corrected column 3, so the tilt after it is the DCM's after (14) and
# its re-orthonormalisation (which keeps column 3), for any gain and any error. The magnetometer
# stages are small rotations delta, r = Exp(delta), the quaternion counterparts of (13): for
# K = k I and small errors the orthogonal one moves c2 as the DCM stage does (less the radial part
# that re-orthonormalisation removes). The unseparated one is the classic full-vector
# correction (as in Mahony's filter), scaled by 1 / H^2 so that its heading part is the
# others' (by 1 / (H^2 + Z^2) it would turn heading H^2 / (H^2 + Z^2), about 0.16 at
# BROAD's dip, as fast); its tilt part is then Z / H per rad of tilt error.


def normalized_quaternion(q):
    """q / |q|; a zero q (impossible for valid input) maps to identity."""
    return normalized_or(q, ca.DM([1, 0, 0, 0]))


def quaternion_mag_rotation_unseparated(q_hat, mag, K_m, H, Z):
    """(13) as a rotation: K_m (m x m_hat) / H^2, m_hat = H c2 + Z c3 the predicted
    field: a heading error psi turns by K_m psi, as in the other schemes; its axis has
    horizontal parts, so it tilts the estimate."""
    C = dcm_from_quaternion(q_hat)
    predicted_field = H * C[:, 1] + Z * C[:, 2]
    return K_m @ (ca.cross(mag, predicted_field) * reciprocal_or_zero(H * H))


def quaternion_mag_rotation_orthogonal(q_hat, mag, K_m, H):
    """Method 2 as a rotation: (m_perp / H x c2), an axis along c3 (both factors are
    horizontal); K_m's result is projected back on c3 so any gain matrix keeps it a
    pure heading rotation."""
    C = dcm_from_quaternion(q_hat)
    up = C[:, 2]
    signal = ca.cross(horizontal_field(mag, up) * reciprocal_or_zero(H), C[:, 1])
    return up * ca.dot(up, K_m @ signal)


def rotated(q, delta):
    """q (x) Exp(delta), the correction's turn."""
    return quaternion_product(q, quaternion_of_correction(delta))


def quaternion_accel_stage(q_hat, acc, K_a, g):
    """(14) for the quaternion: q (x) r, r the minimal rotation that brings c3 to (14)'s column 3, c3 - K_a (c3 -
    a/g) normalised (c3 itself where that vanishes). The rotation turns that column onto c3 as a vector, so the
    body's up column becomes it."""
    up = dcm_from_quaternion(q_hat)[:, 2]
    target = normalized_or(up - K_a @ (up - up_column_from_accel(acc, g)), up)
    return quaternion_product(q_hat, quaternion_turning(target, up))


def quaternion_mag_stage_unseparated(q_hat, q_a, mag, K_m, H, Z):
    """(15) for the quaternion, after (14): the full field corrects tilt too."""
    return normalized_quaternion(rotated(q_a, quaternion_mag_rotation_unseparated(q_a, mag, K_m, H, Z)))


def quaternion_mag_stage_orthogonal(q_hat, q_a, mag, K_m, H, Z):
    """Method 2 for the quaternion: the magnetometer turns about up only."""
    return normalized_quaternion(rotated(q_a, quaternion_mag_rotation_orthogonal(q_a, mag, K_m, H)))


def quaternion_corrected_6d(q_hat, acc, K_a, g):
    """(14) alone, for the quaternion."""
    return normalized_quaternion(quaternion_accel_stage(q_hat, acc, K_a, g))


QUATERNION_MAG_STAGES = {
    "unseparated": quaternion_mag_stage_unseparated,
    "orthogonal": quaternion_mag_stage_orthogonal,
}


def turned_quaternion_mag_stage_orthogonal(attitude_hat, turned, mag, K_m, H, Z):
    """Method 2 for a quaternion turned about up, (q, turn) for [w 0 0 z] (x) q (the heading-offset form's 9D
    attitude): the turn composed with method 2's own on that attitude's DCM (orthogonal_mag_turn: the DCM stage
    exactly, for any gain), q kept."""
    q, turn = turned
    stage_turn = orthogonal_mag_turn(dcm_turned_by(turn, q), mag, K_m, H)
    return q, normalized_or(turns_composed(stage_turn, turn), ca.DM([1, 0]))


def quaternion_corrected(scheme, q_hat, acc, mag, K_a, K_m, g, H, Z):
    """One correction of the quaternion by `scheme`: (14), then the scheme's magnetometer stage."""
    return QUATERNION_MAG_STAGES[scheme](q_hat, quaternion_accel_stage(q_hat, acc, K_a, g), mag, K_m, H, Z)


# By attitude form: (accelerometer stage, {scheme: magnetometer stage}, full correction, 6D correction).
ACCEL_STAGES = {"dcm": accel_stage, "quaternion": quaternion_accel_stage}
MAG_STAGES = {"dcm": DCM_MAG_STAGES, "quaternion": QUATERNION_MAG_STAGES,
              "turned_quaternion": {"orthogonal": turned_quaternion_mag_stage_orthogonal}}
CORRECTIONS = {"dcm": dcm_corrected, "quaternion": quaternion_corrected}
CORRECTIONS_6D = {"dcm": dcm_corrected_6d, "quaternion": quaternion_corrected_6d}
