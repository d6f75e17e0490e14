"""The offline smoother (beyond the paper): the estimate of a whole recording from both directions.

The online filter runs forward and then over the time-reversed recording (gyroscope negated). The two
passes' gyro biases are fused by their covariances (`fused_bias`); the gyroscope is integrated with that
bias (`strapdown_step`) into a frame that turns only by the bias's residual; the accelerometer,
expressed in that frame (`acc_in_strapdown_frame`), is low-passed forward and backward (`lowpass_step`
twice: zero phase, no lag), where linear acceleration averages out; and the tilt is the minimal turn of
the low-passed acc onto up, accumulated (`tilt_corrected`). None of these reads the magnetometer: the
offline tilt of a 9D run is the offline 6D tilt. The heading is the forward pass's, turned about up onto
that tilt (`heading_kept`): the magnetometer's only way in, and it changes no tilt.
"""
import casadi as ca

from .accelerometer import accel_valid, lowpass_coefficients, lowpass_step
from .frames import (quaternion_product, quaternion_turned_by, rotated_by_quaternion, rotation_from_quaternion,
                     scaled_to_unit, turn_between)
from .kinematics import quaternion_step_exact
from .numerics import inverse_of_symmetric, symmetric_matrix
from .schemes import normalized_quaternion

def fused_bias(bias_forward, covariance_forward, bias_backward, covariance_backward):
    """The bias of both passes weighted by their covariances: b_f + P_f (P_f + P_b)^-1 (-b_b - b_f), the
    information form (I_f + I_b)^-1 (I_f b_f - I_b b_b), I = P^-1, with one inverse of a sum (well conditioned in
    float). The backward pass sees the negated gyroscope, so its estimate is -b. Covariances as [P11 P22 P33 P12
    P13 P23]."""
    P_forward = symmetric_matrix(covariance_forward)
    gain = P_forward @ inverse_of_symmetric(P_forward + symmetric_matrix(covariance_backward))
    return bias_forward + gain @ (-bias_backward - bias_forward)


def strapdown_step(q, gyr, bias, dt):
    """q (x) Exp((gyr - bias) dt), normalised: the gyroscope alone, with the fused bias."""
    return normalized_quaternion(quaternion_step_exact(q, gyr - bias, dt))


def acc_in_strapdown_frame(p, q, acc):
    """(R(q) acc, 1): the accelerometer in the strapdown frame, where gravity stays (nearly) fixed; (0, 0) for
    an invalid sample (not finite, beyond acc_max, zero)."""
    valid = accel_valid(acc, p.acc_max)
    return ca.if_else(valid, rotated_by_quaternion(q, acc), ca.SX.zeros(3)), valid


def lowpass_stepped(p, dt, y, v, acc, weight):
    """(y, v) of the accelerometer low-pass (tau_acc, the online filter's) after one sample in the strapdown
    frame: no rotation between samples. weight 0: a sample without a valid accelerometer."""
    return lowpass_step(y, v, acc, weight, lowpass_coefficients(p.tau_acc, dt))


def minimal_turn_to_up(e):
    """The quaternion of the smallest rotation taking the unit vector e onto up, e_z: [w, e_y / 2w, -e_x / 2w,
    0], w = sqrt((1 + e_z) / 2); a half turn about x for e = -e_z."""
    w = ca.sqrt(ca.fmax((1 + e[2]) / 2, 0))
    turned = ca.vertcat(w, 0.5 * e[1] / ca.fmax(w, 1e-6), -0.5 * e[0] / ca.fmax(w, 1e-6), 0)
    return ca.if_else(w > 1e-6, turned, ca.DM([0, 1, 0, 0]))


def tilt_corrected(correction, q_strapdown, acc_lowpassed):
    """(correction_next, q_6d): the accumulated correction turned further by the minimal turn that takes the
    low-passed acc (in the strapdown frame, seen through the correction) onto up, and the 6D attitude
    correction (x) q_strapdown. A zero low-pass (no valid acc yet) keeps the correction."""
    seen = rotation_from_quaternion(correction) @ acc_lowpassed
    turned = normalized_quaternion(quaternion_product(minimal_turn_to_up(scaled_to_unit(seen)), correction))
    correction_next = ca.if_else(ca.dot(seen, seen) > 0, turned, correction)
    return correction_next, quaternion_product(correction_next, q_strapdown)


def heading_kept(q_forward, q_6d):
    """The 9D attitude: q_6d turned about up onto the forward pass's heading ([w 0 0 z] (x) q_6d with the turn
    between them); its tilt is q_6d's."""
    return quaternion_turned_by(turn_between(q_forward, q_6d), q_6d)

