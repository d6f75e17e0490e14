"""The gyroscope channel (beyond the paper): the step of one sample, (3) integrated exactly.

The step's rotation turns the attitude and carries everything kept in the body frame
(the accelerometer low-pass, the latest magnetometer sample) into the next sample's frame.
"""
import casadi as ca

from . import kinematics
from .numerics import SERIES_MAX_ANGLE, TINY_SQUARE, clipped


def any_of(flags):
    """1 if any entry of a 0/1 vector is 1."""
    result = flags[0]
    for k in range(1, flags.numel()):
        result = ca.logic_or(result, flags[k])
    return result


def bounded_rate(gyr, bias, dt, gyr_saturation):
    """(rate, saturated): the bias-corrected rate gyr - bias [rad/s] with gyr clipped to +-gyr_saturation,
    scaled down where the step angle |rate| dt exceeds SERIES_MAX_ANGLE (a gap while turning: the kernels'
    series hold up to there); saturated is 1 if the clip or the scaling changed it."""
    rate = clipped(gyr, gyr_saturation) - bias
    step = rate * dt
    angle_sq = ca.dot(step, step)
    too_long = angle_sq > SERIES_MAX_ANGLE**2
    rate = ca.if_else(too_long, rate * (SERIES_MAX_ANGLE / ca.sqrt(angle_sq + TINY_SQUARE)), rate)
    return rate, ca.logic_or(any_of(ca.fabs(gyr) > gyr_saturation), too_long)


def step_rotation(phi):
    """(3) over one step: the rotation exp(-[phi x]) that carries body-frame vectors to the next sample."""
    return kinematics.rotation_of_vector_series(phi)


def attitude_stepped(form, attitude, phi, rotation):
    """The attitude after the step: C' = R C for the DCM (the same rotation), q' = q (x) Exp(phi)."""
    if form == "dcm":
        return rotation @ attitude
    return kinematics.quaternion_turned_series(attitude, phi)

