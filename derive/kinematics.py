"""(3) Poisson kinematics and its discrete steps."""
import casadi as ca

from .frames import quaternion_from_rotation_vector, quaternion_product, skew
from .numerics import one_minus_cos_over_x2, safe_sqrt, sin_over_x


def body_rate_matrix(gyr):
    """(3) Omega_b = -[omega x]."""
    return -skew(gyr)


def dcm_rate(C, gyr):
    """(3) dC/dt = Omega_b C."""
    return body_rate_matrix(gyr) @ C


def dcm_step_first_order(C, gyr, dt):
    """The paper's step C_{k+1} = (I + Omega_b dt) C_k; not orthonormal."""
    return (ca.SX.eye(3) + body_rate_matrix(gyr) * dt) @ C


def rotation_step(gyr, dt):
    """exp(Omega_b dt) by Rodrigues' formula, exact, finite at omega = 0."""
    phi = gyr * dt
    angle_sq = ca.dot(phi, phi)
    angle = safe_sqrt(angle_sq)
    K = -skew(phi)
    return ca.SX.eye(3) + sin_over_x(angle, angle_sq) * K + one_minus_cos_over_x2(angle, angle_sq) * (K @ K)


def dcm_step_exact(C, gyr, dt):
    """C_{k+1} = exp(Omega_b dt) C_k for a rate constant over the step."""
    return rotation_step(gyr, dt) @ C


def quaternion_step_exact(q, gyr, dt):
    """q_{k+1} = q_k (x) Exp(omega dt), the quaternion form of the exact step."""
    return quaternion_product(q, quaternion_from_rotation_vector(gyr * dt))
