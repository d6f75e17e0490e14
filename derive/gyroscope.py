"""The gyroscope channel (beyond the paper): the step of one sample, (3) integrated exactly.

The step's rotation turns the attitude and carries what is kept in the body frame (the latest
magnetometer sample) into the next sample's frame.
"""
import casadi as ca

from . import kinematics
from .numerics import SERIES_MAX_ANGLE


def clipped_rate(gyr, gyr_saturation):
    """(rate, clipped): gyr with each component limited to +-gyr_saturation [rad/s]; clipped is 1 if one was."""
    largest = ca.fmax(ca.fabs(gyr[0]), ca.fmax(ca.fabs(gyr[1]), ca.fabs(gyr[2])))
    return ca.fmax(-gyr_saturation, ca.fmin(gyr_saturation, gyr)), largest > gyr_saturation


# Largest |component| of a step's rotation vector [rad]: its square cannot overflow, in float either, so a huge
# step (an unbounded gyr_saturation or dt_max) still scales to SERIES_MAX_ANGLE, not to 0 (rate_limit).
ROTATION_COMPONENT_MAX = 1e6


def rate_limit(gyr_saturation, dt):
    """The clip [rad/s] of the gyroscope and of its bias-corrected rate for samples of dt: gyr_saturation, or less
    where a step's rotation vector would exceed ROTATION_COMPONENT_MAX (such a step is scaled down to
    SERIES_MAX_ANGLE anyway)."""
    return ca.fmin(gyr_saturation, ROTATION_COMPONENT_MAX / dt)


def within_series_range(phi):
    """(phi, angle_sq, scaled): the rotation vector phi scaled down where its angle exceeds SERIES_MAX_ANGLE
    (the kernels' series hold up to there), angle_sq = |phi|^2 after it, and scaled 1 if it was."""
    angle_sq = ca.dot(phi, phi)
    # 1 (exactly) up to SERIES_MAX_ANGLE, SERIES_MAX_ANGLE / angle beyond: no select
    scale = SERIES_MAX_ANGLE / ca.sqrt(ca.fmax(angle_sq, SERIES_MAX_ANGLE**2))
    return phi * scale, angle_sq * (scale * scale), angle_sq > SERIES_MAX_ANGLE**2


def bounded_step(gyr, bias, dt, limit):
    """(phi, angle_sq, saturated) of a step: the rotation vector (gyr - bias) dt with the bias-corrected rate
    clipped to +-limit [rad/s] (rate_limit: so each component stays within ROTATION_COMPONENT_MAX, whatever the
    bias and dt), within_series_range (a gap while turning); saturated is 1 if the gyroscope read beyond the
    limit or the scaling changed the step."""
    rate, _ = clipped_rate(gyr - bias, limit)
    _, clipped = clipped_rate(gyr, limit)  # the reading's clip: a pinned reading is flagged whatever the bias
    phi, angle_sq, scaled = within_series_range(rate * dt)
    return phi, angle_sq, ca.fmax(clipped, scaled)


def step_rotation(phi, angle_sq):
    """(3) over one step: the rotation exp(-[phi x]) that carries body-frame vectors to the next sample."""
    return kinematics.rotation_of_vector_series(phi, angle_sq)


def attitude_stepped(form, attitude, phi, angle_sq):
    """The attitude after the step: C' = R C for the DCM (step_rotation), q' = q (x) Exp(phi)."""
    if form == "dcm":
        return step_rotation(phi, angle_sq) @ attitude
    return kinematics.quaternion_turned_series(attitude, phi, angle_sq)
