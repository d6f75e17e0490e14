"""(6)-(9), (12)-(13): DCM columns estimated from accelerometer and magnetometer.

Reference vectors in n: gravity r = [0 0 g] (the accelerometer senses the
upward specific force) and the Earth field p = [0 H Z] (H horizontal, Z
vertical-up component, Z < 0 in the northern hemisphere).
"""
import casadi as ca

from .canonical import canonical_transform
from .frames import orthonormalized_keeping_up
from .numerics import TINY_SQUARE, normalized_or, reciprocal_or_zero, safe_sqrt


def third_column_from_first_vector(r_b, r):
    """(8) d_i3 = r_i / r."""
    return r_b * (1 / r)


def second_column_from_second_vector(p_b, d3, p_eta0, p_zeta0):
    """(9) d_i2 = (p_i - d_i3 p_zeta0) / p_eta0: needs column 3 (cross-coupling of the first kind)."""
    return (p_b - d3 * p_zeta0) / p_eta0


def first_column_from_orthogonality(d2, d3):
    """c1 = c2 x c3."""
    return ca.cross(d2, d3)


def dcm_from_vector_pair(r_b, p_b, r_n, p_n):
    """(5)-(9): C_{n->b} = D C_0 from two non-collinear vectors measured (b) and known (n)."""
    C0 = canonical_transform(r_n, p_n)
    p0 = C0 @ p_n
    d3 = third_column_from_first_vector(r_b, safe_sqrt(ca.dot(r_n, r_n)))
    d2 = second_column_from_second_vector(p_b, d3, p0[1], p0[2])
    D = ca.horzcat(first_column_from_orthogonality(d2, d3), d2, d3)
    return D @ C0


def up_column_from_accel(acc, g):
    """(8), (12): column 3 as the accelerometer sees it, a / g."""
    return third_column_from_first_vector(acc, g)


def up_column_from_mag(mag, north_column, H, Z):
    """(13): column 3 as the magnetometer sees it, m / Z - (H / Z) c2."""
    return (mag - H * north_column) * reciprocal_or_zero(Z)


def north_column_from_mag(mag, up_column, H, Z):
    """(9), (13): column 2 as the magnetometer sees it, m / H - (Z / H) c3."""
    return (mag - Z * up_column) * reciprocal_or_zero(H)


def horizontal_field(mag, up):
    """m_perp = m - (m . u) u: the field with its vertical part removed (method 2)."""
    return mag - ca.dot(mag, up) * up


def north_column_from_horizontal_field(mag, up, fallback):
    """Method 2: column 2 as m_perp / |m_perp|, i.e. against the reference [0 |m_perp| 0];
    `fallback` where the field is vertical and gives no heading."""
    return normalized_or(horizontal_field(mag, up), fallback)


def field_reference_from_sample(acc, mag):
    """[H, Z]: the Earth field's horizontal and up components seen in one sample."""
    up = normalized_or(acc, ca.DM([0, 0, 1]))
    horizontal = horizontal_field(mag, up)
    return ca.vertcat(safe_sqrt(ca.dot(horizontal, horizontal)), ca.dot(mag, up))


def dcm_about_up(up, mag):
    """(8)-(9) for the references of ENU, r = [0 0 1] and p = [0 H Z], whose canonical transform C_0 is the
    identity: c3 = up (8), c2 = (m - Z up) / H with the field's own H and Z (9), c1 = c2 x c3; re-orthonormalised
    keeping column 3 (see dcm_from_accel_mag). `up` is a unit vector; the field is scaled to unit length first.
    The same as dcm_from_accel_mag(up, mag) to the bit where H > 0, without the general transform's arithmetic."""
    field = normalized_or(mag, ca.DM([0, 1, 0]))
    H, Z = ca.vertsplit(field_reference_from_sample(up, field))
    d2 = second_column_from_second_vector(field, up, H, Z)
    return orthonormalized_keeping_up(ca.horzcat(first_column_from_orthogonality(d2, up), d2, up), ca.DM.eye(3))


def tilt_from_accel(acc, north):
    """The tilt by (8) with an arbitrary heading: c3 = a / |a|, c1 = unit(north x c3), c2 = c3 x c1, for a
    nonzero acc and a unit `north` far from its line (no fallback: the caller uses the result only then)."""
    up = acc * (1 / ca.sqrt(ca.dot(acc, acc) + TINY_SQUARE))
    east = ca.cross(north, up)
    east = east * (1 / ca.sqrt(ca.dot(east, east)))
    return ca.horzcat(east, ca.cross(up, east), up)


def dcm_from_accel_mag(acc, mag):
    """(8)-(9) initial alignment: the DCM from one accelerometer and one magnetometer sample,
    with the field reference taken from the same sample. Both are scaled to unit length first,
    so no product under- or overflows. (9) divides the field's horizontal part by H, so a field
    nearly along up leaves column 2 off column 3 by about eps / H (0.15 where H is at rounding
    level): the result is re-orthonormalised keeping column 3 (a rounding-level change otherwise)."""
    up = normalized_or(acc, ca.DM([0, 0, 1]))
    field = normalized_or(mag, ca.DM([0, 1, 0]))
    H, Z = ca.vertsplit(field_reference_from_sample(up, field))
    return orthonormalized_keeping_up(dcm_from_vector_pair(up, field, ca.DM([0, 0, 1]), ca.vertcat(0, H, Z)),
                                      ca.DM.eye(3))
