"""(3) Poisson kinematics and its discrete steps."""
import casadi as ca

from .frames import quaternion_from_rotation_vector, quaternion_product, skew
from .numerics import (COS_HALF, ONE_MINUS_COS_OVER_ANGLE_SQ, SIN_HALF_OVER_ANGLE, SIN_OVER_ANGLE,
                       half_angle_terms, series)


def body_rate_matrix(gyr):
    """(3) Omega_b = -[omega x]."""
    return -skew(gyr)


def dcm_rate(C, gyr):
    """(3) dC/dt = Omega_b C."""
    return body_rate_matrix(gyr) @ C


def dcm_step_first_order(C, gyr, dt):
    """The paper's step C_{k+1} = (I + Omega_b dt) C_k; not orthonormal."""
    return (ca.SX.eye(3) + body_rate_matrix(gyr) * dt) @ C


def rodrigues_rotation(phi, sin_over_angle, one_minus_cos_over_angle_sq):
    """exp(-[phi x]) = I + (sin t / t) K + ((1 - cos t) / t^2) K^2, K = -[phi x], t = |phi|."""
    K = -skew(phi)
    return ca.SX.eye(3) + sin_over_angle * K + one_minus_cos_over_angle_sq * (K @ K)


def rotation_step(gyr, dt):
    """exp(Omega_b dt) by Rodrigues' formula, exact, finite at omega = 0, from the half
    angle: sin t / t = 2 s c / t, (1 - cos t) / t^2 = 2 (s / t)^2."""
    phi = gyr * dt
    cos_half, sin_half, inverse_angle = half_angle_terms(phi)
    return rodrigues_rotation(phi, 2 * sin_half * cos_half * inverse_angle, 2 * (sin_half * inverse_angle) ** 2)


def rotation_of_vector_series(phi, angle_sq):
    """exp(-[phi x]) with Rodrigues' coefficients as Taylor series in t^2 = angle_sq = |phi|^2: exact to
    rounding for t <= SERIES_MAX_ANGLE, no square root, no library call."""
    return rodrigues_rotation(phi, series(angle_sq, SIN_OVER_ANGLE), series(angle_sq, ONE_MINUS_COS_OVER_ANGLE_SQ))


def rotation_step_series(gyr, dt):
    """exp(Omega_b dt) by rotation_of_vector_series (|gyr| dt <= SERIES_MAX_ANGLE)."""
    phi = gyr * dt
    return rotation_of_vector_series(phi, ca.dot(phi, phi))


def dcm_step_exact(C, gyr, dt):
    """C_{k+1} = exp(Omega_b dt) C_k for a rate constant over the step."""
    return rotation_step(gyr, dt) @ C


def quaternion_step_exact(q, gyr, dt):
    """q_{k+1} = q_k (x) Exp(omega dt), the quaternion form of the exact step."""
    return quaternion_product(q, quaternion_from_rotation_vector(gyr * dt))


def dcm_step_series(C, gyr, dt):
    """dcm_step_exact with rotation_step_series (t <= SERIES_MAX_ANGLE)."""
    return rotation_step_series(gyr, dt) @ C


def quaternion_turned_series(q, phi, angle_sq):
    """q (x) Exp(phi) with cos(t/2) and sin(t/2) / t as Taylor series in t^2 = angle_sq = |phi|^2
    (t <= SERIES_MAX_ANGLE)."""
    return quaternion_product(q, ca.vertcat(series(angle_sq, COS_HALF), series(angle_sq, SIN_HALF_OVER_ANGLE) * phi))


def quaternion_step_series(q, gyr, dt):
    """quaternion_step_exact by quaternion_turned_series (|gyr| dt <= SERIES_MAX_ANGLE)."""
    phi = gyr * dt
    return quaternion_turned_series(q, phi, ca.dot(phi, phi))
