"""(10)-(15): correction signals and the two correction stages of the DCM.

A correction stage is C_cor = C_hat - K dC (11): K is a 3x3 gain matrix that
multiplies the signal from the left, one K_a for the accelerometer stage and one
K_m for the magnetometer stage. Positive gains (K = k I, 0 < k <= 1) pull the
estimate toward the measurement.
"""
import casadi as ca

from .position_sensors import north_column_from_mag, up_column_from_accel, up_column_from_mag


def correction_signal(C_hat, C_ps):
    """(10) dD = D_hat - D_ps."""
    return C_hat - C_ps


def corrected(C_hat, K, signal):
    """(11) D_cor = D_hat - K dD."""
    return C_hat - K @ signal


def accel_signal(C_hat, acc, g):
    """(12) dC_a: zero but for column 3, C_hat_i3 - a_i / g."""
    zero = ca.SX.zeros(3, 1)
    return ca.horzcat(zero, zero, correction_signal(C_hat[:, 2], up_column_from_accel(acc, g)))


def mag_signal(C_hat, mag, H, Z):
    """(13) dC_m: columns 2 and 3, each against the other column of C_hat."""
    d2 = correction_signal(C_hat[:, 1], north_column_from_mag(mag, C_hat[:, 2], H, Z))
    d3 = correction_signal(C_hat[:, 2], up_column_from_mag(mag, C_hat[:, 1], H, Z))
    return ca.horzcat(ca.SX.zeros(3, 1), d2, d3)


def accel_stage(C_hat, acc, K_a, g):
    """(14) C_cor^a = C_hat - K_a dC_a: only column 3 changes."""
    return corrected(C_hat, K_a, accel_signal(C_hat, acc, g))


def mag_stage(C_hat, mag, K_m, H, Z):
    """(15) C_cor^m = C_hat - K_m dC_m: columns 2 and 3 change, with the same K_m."""
    return corrected(C_hat, K_m, mag_signal(C_hat, mag, H, Z))


def two_stage_correction(C_hat, acc, mag, K_a, K_m, g, H, Z):
    """(14) then (15): the paper's baseline, column 3 corrected twice."""
    return mag_stage(accel_stage(C_hat, acc, K_a, g), mag, K_m, H, Z)
