"""(3) Poisson kinematics and its discrete steps."""
import casadi as ca

from .frames import quaternion_from_rotation_vector, quaternion_product, skew
from .numerics import SIN_HALF_OVER_ANGLE, half_angle_terms, series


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
    """exp(-[phi x]) = I + a K + b K^2 with K = -[phi x], a = sin t / t, b = (1 - cos t) / t^2, t = |phi|,
    entry by entry from K^2 = phi phi^T - t^2 I (23 operations, not the 45 of the matrix products)."""
    a, b = sin_over_angle, one_minus_cos_over_angle_sq
    b_phi, a_phi = b * phi, a * phi
    diagonal = 1 - b_phi[0] * phi[0] - b_phi[1] * phi[1] - b_phi[2] * phi[2]
    rows = [[diagonal + b_phi[i] * phi[i] if i == j else None for j in range(3)] for i in range(3)]
    # K[i, j] = -K[j, i] = +-phi[k]: K = [[0, phi2, -phi1], [-phi2, 0, phi0], [phi1, -phi0, 0]]
    for i, j, k, sign in ((0, 1, 2, 1), (0, 2, 1, -1), (1, 2, 0, 1)):
        symmetric = b_phi[i] * phi[j]
        rows[i][j], rows[j][i] = symmetric + sign * a_phi[k], symmetric - sign * a_phi[k]
    return ca.vertcat(*[ca.horzcat(*row) for row in rows])


def rotation_step(gyr, dt):
    """exp(Omega_b dt) by Rodrigues' formula, exact, finite at omega = 0, from the half
    angle: sin t / t = 2 s c / t, (1 - cos t) / t^2 = 2 (s / t)^2."""
    phi = gyr * dt
    cos_half, sin_half, inverse_angle = half_angle_terms(phi)
    return rodrigues_rotation(phi, 2 * sin_half * cos_half * inverse_angle, 2 * (sin_half * inverse_angle) ** 2)


def half_angle_series(angle_sq):
    """(cos(t/2), sin(t/2) / t) of t^2 = angle_sq (t <= SERIES_MAX_ANGLE): the second by its Taylor series,
    the first from it as sqrt(1 - sin^2(t/2)); both exact to rounding, no library call but the square root."""
    sin_half_over_angle = series(angle_sq, SIN_HALF_OVER_ANGLE)
    return ca.sqrt(1 - sin_half_over_angle * sin_half_over_angle * angle_sq), sin_half_over_angle


def rotation_of_vector_series(phi, angle_sq):
    """exp(-[phi x]) for t^2 = angle_sq = |phi|^2 (t <= SERIES_MAX_ANGLE) from half_angle_series:
    sin t / t = 2 (sin(t/2) / t) cos(t/2), (1 - cos t) / t^2 = 2 (sin(t/2) / t)^2."""
    cos_half, sin_half_over_angle = half_angle_series(angle_sq)
    return rodrigues_rotation(phi, 2 * sin_half_over_angle * cos_half, 2 * sin_half_over_angle * sin_half_over_angle)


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
    """q (x) Exp(phi) by half_angle_series of t^2 = angle_sq = |phi|^2 (t <= SERIES_MAX_ANGLE)."""
    cos_half, sin_half_over_angle = half_angle_series(angle_sq)
    return quaternion_product(q, ca.vertcat(cos_half, sin_half_over_angle * phi))


def quaternion_step_series(q, gyr, dt):
    """quaternion_step_exact by quaternion_turned_series (|gyr| dt <= SERIES_MAX_ANGLE)."""
    phi = gyr * dt
    return quaternion_turned_series(q, phi, ca.dot(phi, phi))
