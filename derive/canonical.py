"""(5) The canonical transform C_0(r, p) of a pair of reference vectors.

Built from the sines and cosines of alpha, beta, chi computed directly from
the vector components, so it stays defined (alpha = 0) when r lies on zeta and
nothing divides by a norm that can vanish.
"""
import casadi as ca

from .numerics import TINY_SQUARED_NORM, reciprocal_or_zero, safe_sqrt


def _cos_sin_of_direction(x, y):
    """(cos, sin) of atan2(y, x); (1, 0) where x = y = 0."""
    rho_sq = x * x + y * y
    usable = rho_sq > TINY_SQUARED_NORM
    rho = ca.sqrt(ca.if_else(usable, rho_sq, 1))
    return ca.if_else(usable, x / rho, 1), ca.if_else(usable, y / rho, 0)


def first_rotation(r):
    """(5) C_1: turns r onto zeta_1, so C_1 r = [0 0 |r|]."""
    ca_, sa = _cos_sin_of_direction(r[0], r[1])
    inverse_norm = reciprocal_or_zero(safe_sqrt(ca.dot(r, r)))
    cb = r[2] * inverse_norm
    sb = safe_sqrt(r[0] ** 2 + r[1] ** 2) * inverse_norm
    return ca.vertcat(
        ca.horzcat(ca_ * cb, sa * cb, -sb),
        ca.horzcat(-sa, ca_, 0),
        ca.horzcat(ca_ * sb, sa * sb, cb),
    )


def zeta_rotation(cos_chi, sin_chi):
    """Rotation about zeta_1 by chi, taking p_1 into the eta_0 zeta_0 plane."""
    return ca.vertcat(
        ca.horzcat(cos_chi, -sin_chi, 0),
        ca.horzcat(sin_chi, cos_chi, 0),
        ca.horzcat(0, 0, 1),
    )


def canonical_transform(r, p):
    """(5) C_0 = C_chi C_1, chi = atan2(p_xi1, p_eta1): r_0 = [0 0 |r|], p_0 = [0 p_eta0 p_zeta0]."""
    C1 = first_rotation(r)
    p1 = C1 @ p
    cos_chi, sin_chi = _cos_sin_of_direction(p1[1], p1[0])
    return zeta_rotation(cos_chi, sin_chi) @ C1


def canonical_angles(r, p):
    """(5) [alpha, beta, chi] in rad."""
    alpha = ca.atan2(r[1], r[0])
    beta = ca.atan2(safe_sqrt(r[0] ** 2 + r[1] ** 2), r[2])
    p1 = first_rotation(r) @ p
    chi = ca.atan2(p1[0], p1[1])
    return ca.vertcat(alpha, beta, chi)
