"""The magnetometer channel (beyond the paper): whether a sample has heading information, and
the field monitor that rejects magnetic disturbances.

Nothing here feeds the tilt: the monitor's decisions only weight the magnetometer stage,
and the separated schemes' magnetometer stage keeps column 3 (derive/schemes.py).
"""
import casadi as ca

from .accelerometer import low_passed
from .numerics import TINY_SQUARED_NORM, reciprocal_or_zero, safe_sqrt
from .position_sensors import horizontal_field


def mag_informative(up, mag, min_sine):
    """1 where |m|^2 is above zero (TINY_SQUARED_NORM) and the sine of the angle between mag and the
    up vector is above min_sine: |u x m|^2 > s^2 |u|^2 |m|^2 (an overflow fails)."""
    n2 = ca.dot(mag, mag)
    normal = ca.cross(up, mag)
    return (n2 > TINY_SQUARED_NORM) * (ca.dot(normal, normal) > min_sine * min_sine * ca.dot(up, up) * n2)


def heading_error(up, north, mag, H):
    """The heading error the magnetometer sees, in rad to first order: the turn about up, u . (c2 x m_perp) / H,
    that brings the estimated north c2 onto the horizontal field (H its reference)."""
    return ca.dot(up, ca.cross(north, horizontal_field(mag, up))) * reciprocal_or_zero(H)


def field_components(mag, up):
    """[H, Z] of a measured field: horizontal magnitude and up component, in mag units
    (H from the horizontal part itself, accurate in single precision in steep fields)."""
    horizontal = horizontal_field(mag, up)
    return ca.vertcat(safe_sqrt(ca.dot(horizontal, horizontal)), ca.dot(mag, up))


def field_consistent(field, reference, norm_th, sin_dip_th):
    """1 where a field [H, Z] matches a reference [H, Z]: norms within norm_th (relative)
    and dip angles within asin(sin_dip_th) (through the sine of their difference, and
    its cosine's sign, so that a difference near 180 degrees is not taken as small;
    sin_dip_th >= 1 switches the dip test off)."""
    n = safe_sqrt(ca.dot(field, field))
    n_ref = safe_sqrt(ca.dot(reference, reference))
    sin_dip_difference = field[0] * reference[1] - field[1] * reference[0]
    return ((ca.fabs(n - n_ref) < norm_th * n_ref) * (ca.fabs(sin_dip_difference) < sin_dip_th * n * n_ref)
            * ca.fmax(ca.dot(field, reference) > 0, sin_dip_th >= 1))  # 0/1: either


def magnetic_disturbance(reference, candidate, candidate_time, disturbed_time, field, mag_valid, interval,
                         k_reference, norm_th, sin_dip_th, new_field_time, max_rejection_time, long_rejection_weight):
    """One step of the field monitor. Returns (reference, candidate, candidate_time,
    disturbed_time, mag_weight, disturbed).

    An undisturbed field slowly updates the reference (k_reference). A field that
    departs from it is a disturbance: the heading correction stops (weight 0) for up
    to max_rejection_time [s], then continues at long_rejection_weight. A disturbed
    field that stays consistent with itself for new_field_time [s] becomes the new
    reference."""
    matches_reference = field_consistent(field, reference, norm_th, sin_dip_th)
    matches_candidate = field_consistent(field, candidate, norm_th, sin_dip_th)
    candidate = ca.if_else(matches_candidate, low_passed(candidate, field, k_reference), field)
    candidate_time = mag_valid * matches_candidate * (candidate_time + interval)
    adopt = mag_valid * (1 - matches_reference) * (candidate_time >= new_field_time)
    disturbed = mag_valid * (1 - matches_reference) * (1 - adopt)
    reference = ca.if_else(adopt, candidate,
                           ca.if_else(mag_valid * matches_reference, low_passed(reference, field, k_reference), reference))
    disturbed_time = disturbed * (disturbed_time + interval)
    weight = mag_valid * ca.if_else(disturbed, (disturbed_time > max_rejection_time) * long_rejection_weight, 1)
    return reference, candidate, candidate_time, disturbed_time, weight, disturbed
