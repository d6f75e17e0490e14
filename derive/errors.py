"""(16)-(17): how position-sensor errors enter the corrected attitude.

`(17)` is first order. The exact Jacobians of the two-stage correction also
hold the cross-coupling terms: the magnetometer stage works on the
accelerometer-corrected columns, so accelerometer errors reach column 2
through (9) (cross-coupling of the first kind) and are partly undone in
column 3 by the second stage.
"""
import casadi as ca

from .correction import two_stage_correction
from .frames import dcm_from_quaternion, skew


def sensor_error_matrices(acc_error, mag_error, g, H, Z):
    """(17) the two signal matrices: [0 0 da/g] and [0 dm/H dm/Z]."""
    zero = ca.SX.zeros(3, 1)
    return ca.horzcat(zero, zero, acc_error / g), ca.horzcat(zero, mag_error / H, mag_error / Z)


def corrected_dcm_error_first_order(K_a, K_m, acc_error, mag_error, g, H, Z):
    """(17) dC_cor = K_a [0 0 da/g] + K_m [0 dm/H dm/Z]."""
    E_a, E_m = sensor_error_matrices(acc_error, mag_error, g, H, Z)
    return K_a @ E_a + K_m @ E_m


def two_stage_error_jacobians_closed_form(K_a, K_m, g, H, Z):
    """Exact Jacobians of (14)-(15) w.r.t. the sensor inputs, (17) plus cross-coupling:
    dc2/da = -(Z/H) K_m K_a / g, dc3/da = (I - K_m) K_a / g, dc2/dm = K_m / H, dc3/dm = K_m / Z."""
    I = ca.SX.eye(3)
    return (-(Z / H) * (K_m @ K_a) / g, ((I - K_m) @ K_a) / g, K_m / H, K_m / Z)


def dcm_up_per_mag_closed_form(C, K_m, Z):
    """(17) after re-orthonormalisation, unseparated DCM at a consistent point:
    d c3 / d m = (I - c3 c3^T) K_m / Z (normalising c3 removes its radial part)."""
    up = C[:, 2]
    return (ca.SX.eye(3) - up @ up.T) @ K_m / Z


def quaternion_up_per_mag_closed_form(q, K_m, H, Z):
    """The quaternion counterpart at a consistent point: the rotation K_m (m x m_hat) / H^2
    moves up by c3 x delta, so d up / d m = -[c3 x] K_m [m_hat x] / H^2, m_hat = H c2 + Z c3."""
    C = dcm_from_quaternion(q)
    predicted_field = H * C[:, 1] + Z * C[:, 2]
    return -skew(C[:, 2]) @ K_m @ skew(predicted_field) / (H * H)


def two_stage_error_jacobians(C_hat, acc, mag, K_a, K_m, g, H, Z):
    """The same four Jacobians by automatic differentiation of (14)-(15)."""
    C = two_stage_correction(C_hat, acc, mag, K_a, K_m, g, H, Z)
    return (ca.jacobian(C[:, 1], acc), ca.jacobian(C[:, 2], acc), ca.jacobian(C[:, 1], mag), ca.jacobian(C[:, 2], mag))


def attitude_error_sensitivities(C, acc, mag):
    """Jacobians of a corrected attitude C(acc, mag) that read as angles:
    d up / d sensor (3x3; a change of the unit up vector is the tilt angle) and
    d heading / d sensor (1x3; the turn of c2 toward c1, about up)."""
    up, north, east = C[:, 2], C[:, 1], C[:, 0]
    return (
        ca.jacobian(up, acc),
        ca.jacobian(up, mag),
        east.T @ ca.jacobian(north, acc),
        east.T @ ca.jacobian(north, mag),
    )


def dcm_step_sensitivities(correction, C_hat, acc, mag, K_a, K_m, g, H, Z):
    """Sensitivities of one DCM correction step of a scheme."""
    return attitude_error_sensitivities(correction(C_hat, acc, mag, K_a, K_m, g, H, Z), acc, mag)


def quaternion_step_sensitivities(correction, q_hat, acc, mag, K_a, K_m, g, H, Z):
    """Sensitivities of one quaternion correction step of a scheme."""
    return attitude_error_sensitivities(dcm_from_quaternion(correction(q_hat, acc, mag, K_a, K_m, g, H, Z)), acc, mag)
