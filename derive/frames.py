"""Frames and attitude parametrisations: skew matrix, DCM (2), quaternions, and the
DCM's re-orthonormalisation keeping column 3 (the up vector).

Conventions: n = ENU (east, magnetic north, up); b = sensor axes.
C = C_{n->b} maps n-vectors to body axes (v_b = C v_n); its columns are east,
north and up written in body axes. Quaternions are scalar first [w x y z] and
rotate body vectors into ENU (v_n = R(q) v_b, as BROAD's reference), so
R(q) = C^T.
"""
import casadi as ca

from .numerics import (COS_HALF, ONE_MINUS_COS_OVER_ANGLE_SQ, SIN_HALF_OVER_ANGLE, SIN_OVER_ANGLE, TINY_SQUARE,
                       half_angle_terms, normalized_or, safe_sqrt, series, sine)


def skew(v):
    """[v x]: skew(v) @ u == cross(v, u)."""
    return ca.vertcat(
        ca.horzcat(0, -v[2], v[1]),
        ca.horzcat(v[2], 0, -v[0]),
        ca.horzcat(-v[1], v[0], 0),
    )


def dcm_from_euler(heading, pitch, roll):
    """(2) C_{n->b} from heading A (clockwise from north), pitch theta, roll gamma."""
    sA, cA = ca.sin(heading), ca.cos(heading)
    st, ct = ca.sin(pitch), ca.cos(pitch)
    sg, cg = ca.sin(roll), ca.cos(roll)
    return ca.vertcat(
        ca.horzcat(cA * cg + sA * st * sg, -sA * cg + cA * st * sg, -ct * sg),
        ca.horzcat(sA * ct, cA * ct, st),
        ca.horzcat(cA * sg - sA * st * cg, -sA * sg - cA * st * cg, ct * cg),
    )


# The gimbal lock of both Euler conventions: where cos(pitch) is at most this (pitch within 1e-12 rad of +-pi/2),
# the first and last turns of the sequence are about one axis, the vertical, and only their sum or difference is
# defined. There roll is 0 and the heading (yaw) takes the whole turn about the vertical. The bound is far above
# the cosine that rounding leaves a pose at the lock in double (~1e-16), so such a pose takes the convention, and so
# small that the convention moves the recomposed attitude by at most ~3e-12 rad; in float the rounding (~1e-7) is
# above it, so a float pose at the lock may take the general case, whose angles recompose to the attitude too (see
# lock_free_angle).
EULER_LOCK_COS = 1e-12


def lock_free_angle(sine_part, cosine_part):
    """(angle, s, c, n) of the first turn of an Euler sequence from the matrix entries cos(pitch) (sin a, cos a):
    a = atan2 of them, (s, c) proportional to (sin a, cos a) (|(s, c)| = cos(pitch): the caller's atan2 needs no
    unit vector), n = cos(pitch) >= 0; at the lock (n <= EULER_LOCK_COS) a = 0, (s, c) = (0, 1).
    The other turn then comes from the matrix with this one removed, whose entries are unit sines and cosines even
    at the lock: the angles recompose to the matrix to rounding for every pitch, also where (sin a, cos a) is
    mostly rounding (a pitch within 1e-9 of the lock), for any a the first atan2 gives."""
    n2 = sine_part**2 + cosine_part**2
    locked = n2 <= EULER_LOCK_COS**2
    return (ca.if_else(locked, 0, ca.atan2(sine_part, cosine_part)), ca.if_else(locked, 0, sine_part),
            ca.if_else(locked, 1, cosine_part), safe_sqrt(n2))


def euler_from_dcm(C):
    """(2) inverted: [heading, pitch, roll] in rad; heading and roll in (-pi, pi], pitch in [-pi/2, pi/2].
    With R = C^T = Rz(-heading) Rx(pitch) Ry(roll): roll from row 3 of R (cos(pitch) [-sin roll, cos roll]), then
    the heading from R Ry(roll)^T = Rz(-heading) Rx(pitch), whose column 1 is [cos heading, -sin heading, 0]. At
    pitch +-pi/2 (within EULER_LOCK_COS of its cosine) roll = 0 and the heading is the whole turn about the
    vertical: heading -+ roll of any pair that gives the attitude."""
    roll, s, c, cos_pitch = lock_free_angle(-C[0, 2], C[2, 2])
    heading = ca.atan2(-(c * C[0, 1] + s * C[2, 1]), c * C[0, 0] + s * C[2, 0])
    pitch = ca.atan2(C[1, 2], cos_pitch)
    return ca.vertcat(heading, pitch, roll)


# The rotation ENU -> frame of each output frame, as a quaternion: R(q) maps ENU coordinates to the frame's.
# NED: half a turn about (east + north) / sqrt(2); NWU: a quarter turn clockwise about up.
FRAME_QUATERNIONS = {
    "ned": (0.0, 0.5 ** 0.5, 0.5 ** 0.5, 0.0),
    "nwu": (0.5 ** 0.5, 0.0, 0.0, -(0.5 ** 0.5)),
}


def quaternion_in_frame(q, frame):
    """The quaternion body -> ENU q as body -> `frame` (a FRAME_QUATERNIONS key): q_frame (x) q."""
    return quaternion_product(ca.DM(FRAME_QUATERNIONS[frame]), q)


def dcm_in_frame(C, frame):
    """C_{ENU->b} as C_{frame->b}: C R(q_frame)^T."""
    return C @ rotation_from_quaternion(ca.DM(FRAME_QUATERNIONS[frame])).T


def euler_zyx_from_quaternion(q):
    """[roll, pitch, yaw] (rad) of a unit quaternion body -> frame, the aerospace ZYX convention: R(q) =
    Rz(yaw) Ry(pitch) Rx(roll); roll and yaw in (-pi, pi], pitch in [-pi/2, pi/2]. Roll from row 3 of R
    (cos(pitch) [sin roll, cos roll]), then yaw from R Rx(roll)^T = Rz(yaw) Ry(pitch), whose column 2 is
    [-sin yaw, cos yaw, 0]. At pitch +-pi/2 (within EULER_LOCK_COS of its cosine) roll = 0 and yaw is the whole
    turn about the vertical: yaw -+ roll of any pair that gives the attitude."""
    R = rotation_from_quaternion(q)
    roll, s, c, cos_pitch = lock_free_angle(R[2, 1], R[2, 2])
    pitch = ca.atan2(-R[2, 0], cos_pitch)
    yaw = ca.atan2(s * R[0, 2] - c * R[0, 1], c * R[1, 1] - s * R[1, 2])
    return ca.vertcat(roll, pitch, yaw)


def rotation_from_quaternion(q):
    """R(q), body -> ENU, for a unit quaternion [w x y z]."""
    w, x, y, z = q[0], q[1], q[2], q[3]
    return ca.vertcat(
        ca.horzcat(1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)),
        ca.horzcat(2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)),
        ca.horzcat(2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)),
    )


def rotated_by_quaternion(q, v):
    """R(q) v, body -> ENU, without the matrix: v + w t + u x t with t = 2 u x v (u the vector part)."""
    u = q[1:4]
    t = 2 * ca.cross(u, v)
    return v + q[0] * t + ca.cross(u, t)


def dcm_from_quaternion(q):
    """C_{n->b} = R(q)^T."""
    return rotation_from_quaternion(q).T


def quaternion_from_dcm(C):
    """Unit quaternion of R = C^T (Shepperd's method: the best-conditioned of four
    branches, chosen by the largest of trace and diagonal; sign fixed to w >= 0)."""
    R = C.T
    trace = R[0, 0] + R[1, 1] + R[2, 2]
    candidates = [
        (trace, ca.vertcat(1 + trace, R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1])),
        (R[0, 0], ca.vertcat(R[2, 1] - R[1, 2], 1 + 2 * R[0, 0] - trace, R[0, 1] + R[1, 0], R[0, 2] + R[2, 0])),
        (R[1, 1], ca.vertcat(R[0, 2] - R[2, 0], R[0, 1] + R[1, 0], 1 + 2 * R[1, 1] - trace, R[1, 2] + R[2, 1])),
        (R[2, 2], ca.vertcat(R[1, 0] - R[0, 1], R[0, 2] + R[2, 0], R[1, 2] + R[2, 1], 1 + 2 * R[2, 2] - trace)),
    ]
    # Each candidate u satisfies u = 2 s q with s = the largest |q_i|; pick the one
    # with the largest pivot (its own diagonal entry of u).
    q = candidates[3][1]
    best = R[2, 2]
    for i in (2, 1, 0):
        pivot, u = candidates[i]
        take = pivot >= best
        q = ca.if_else(take, u, q)
        best = ca.fmax(pivot, best)
    q = q / safe_sqrt(ca.dot(q, q))
    return ca.if_else(q[0] < 0, -q, q)


def quaternion_product(p, q):
    """Hamilton product p (x) q, scalar first."""
    pw, pv = p[0], p[1:4]
    qw, qv = q[0], q[1:4]
    return ca.vertcat(pw * qw - ca.dot(pv, qv), pw * qv + qw * pv + ca.cross(pv, qv))


def quaternion_from_rotation_vector(phi):
    """Exp: unit quaternion of the rotation by |phi| about phi; exact, finite at 0."""
    cos_half, sin_half, inverse_angle = half_angle_terms(phi)
    return ca.vertcat(cos_half, sin_half * inverse_angle * phi)


def quaternion_of_correction(delta):
    """Exp(delta) of a correction's rotation vector without library trigonometry: sin of half its angle by its
    series, cos from it (>= 0), exact to rounding for angles up to pi; a longer delta turns by pi (no correction
    turns further)."""
    angle = ca.sqrt(ca.dot(delta, delta) + TINY_SQUARE)
    sin_half = sine(ca.fmin(angle, ca.pi) / 2)
    return ca.vertcat(safe_sqrt(1 - sin_half * sin_half), sin_half / angle * delta)


def quaternion_turning(v_from, v_to):
    """The minimal rotation that turns the unit vector v_from onto the unit vector v_to: [1 + v_from . v_to,
    v_from x v_to] normalised (no trigonometry); the identity where they are opposite (no unique axis)."""
    return normalized_or(ca.vertcat(1 + ca.dot(v_from, v_to), ca.cross(v_from, v_to)), ca.DM([1, 0, 0, 0]))


def up_in_body(q):
    """Column 3 of C: the ENU up axis in body axes, for a quaternion."""
    return dcm_from_quaternion(q)[:, 2]


def north_in_body(q):
    """Column 2 of C: magnetic north in body axes, for a quaternion."""
    return dcm_from_quaternion(q)[:, 1]


def orthonormalized_keeping_up(C, fallback):
    """Orthonormalisation from column 3: normalise c3, c1 = unit(c2 x c3), c2 = c3 x c1.
    c2 is scaled to unit length first and c1 is made orthogonal to c3 again, so a
    huge c2 nearly parallel to c3 still gives orthonormal columns. Where c2 x c3
    vanishes, c1 comes from `fallback` (e.g. the predicted DCM), made orthogonal to c3:
    its column 1, or else its column 2 turned about c3 (they cannot both lie along c3)."""
    c3 = normalized_or(C[:, 2], fallback[:, 2])
    c1 = normalized_or(perpendicular_part(ca.cross(scaled_to_unit(C[:, 1]), c3), c3),
                       normalized_or(perpendicular_part(fallback[:, 0], c3), ca.cross(fallback[:, 1], c3)))
    return ca.horzcat(c1, ca.cross(c3, c1), c3)


def scaled_to_unit(v):
    """v / |v| without a branch (zero stays zero): keeps a huge vector's cross products exact."""
    return v * (1 / ca.sqrt(ca.dot(v, v) + TINY_SQUARE))


def perpendicular_part(v, unit):
    """v without its component along the unit vector: v - (v . u) u."""
    return v - ca.dot(v, unit) * unit


def turn_cos_sin(angle):
    """(cos, sin) of a turn angle [rad] up to SERIES_MAX_ANGLE by their series: no library call."""
    angle_sq = angle * angle
    return 1 - angle_sq * series(angle_sq, ONE_MINUS_COS_OVER_ANGLE_SQ), angle * series(angle_sq, SIN_OVER_ANGLE)


def dcm_turned_about_up(C, angle):
    """C with the navigation frame turned by `angle` [rad] about up (right-handed, seen from above
    counter-clockwise): east and north turn in their plane, column 3 (the tilt) is kept bit for bit."""
    c, s = turn_cos_sin(angle)
    return ca.horzcat(c * C[:, 0] + s * C[:, 1], c * C[:, 1] - s * C[:, 0], C[:, 2])


def quaternion_turned_by(turn, q):
    """[w 0 0 z] (x) q: q with the navigation frame turned about up by the unit turn [w, z] = [cos, sin] of half
    the angle (8 products)."""
    w, z = turn[0], turn[1]
    return ca.vertcat(w * q[0] - z * q[3], w * q[1] - z * q[2], w * q[2] + z * q[1], w * q[3] + z * q[0])


def dcm_turned_by(turn, q):
    """The DCM C_{n->b} of quaternion_turned_by(turn, q): R(q)^T Rz^T, Rz the turn's rotation about up (cos and
    sin of its whole angle from the half angle's w and z). Its column 3 is R(q)^T's bit for bit: the heading-offset
    form's 9D DCM has the 6D tilt exactly."""
    w, z = turn[0], turn[1]
    c, s = w * w - z * z, 2 * w * z
    C = dcm_from_quaternion(q)
    return ca.horzcat(c * C[:, 0] - s * C[:, 1], s * C[:, 0] + c * C[:, 1], C[:, 2])


def turn_about_up(angle):
    """The unit turn [w, z] of quaternion_turned_by that is quaternion_turned_about_up's by `angle` [rad]: [cos,
    -sin] of half the angle, by their series (up to SERIES_MAX_ANGLE)."""
    angle_sq = angle * angle
    return ca.vertcat(series(angle_sq, COS_HALF), -angle * series(angle_sq, SIN_HALF_OVER_ANGLE))


def turns_composed(a, b):
    """The turn of a after b (or b after a: turns about one axis commute): [w 0 0 z] products, complex
    multiplication of [w, z]."""
    return ca.vertcat(a[0] * b[0] - a[1] * b[1], a[0] * b[1] + a[1] * b[0])


def turn_of_direction(cosine_part, sine_part):
    """The unit turn [w, z] (cos, sin of half the angle) of the angle whose cos and sin are proportional to
    cosine_part and sine_part: [r + cosine_part, sine_part] / |...|, r = |[cosine_part, sine_part]| (no
    trigonometry); [1, 0] where both vanish."""
    length = ca.sqrt(cosine_part * cosine_part + sine_part * sine_part)
    return normalized_or(ca.vertcat(length + cosine_part, sine_part), ca.DM([1, 0]))


def turn_between(q, q_from):
    """The unit turn [w, z] about up with q = [w 0 0 z] (x) q_from (two quaternions of one up): the w and z of
    q (x) q_from^-1, normalised (their x and y are rounding); [1, 0] where both vanish."""
    w = ca.dot(q, q_from)
    z = q[3] * q_from[0] - q[0] * q_from[3] + q[2] * q_from[1] - q[1] * q_from[2]
    return normalized_or(ca.vertcat(w, z), ca.DM([1, 0]))


def quaternion_turned_about_up(q, angle):
    """The quaternion of dcm_turned_about_up: Exp(-angle e_z) (x) q, e_z the ENU up axis."""
    angle_sq = angle * angle
    half_turn = ca.vertcat(series(angle_sq, COS_HALF), 0, 0, -angle * series(angle_sq, SIN_HALF_OVER_ANGLE))
    return quaternion_product(half_turn, q)
