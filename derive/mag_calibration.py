"""The magnetometer's calibration (beyond the paper), estimated online: hard iron and soft iron.

A magnetometer on a board reads m = S b + h: the field b distorted by the soft-iron matrix S
(symmetric) and offset by the hard-iron vector h, both fixed in the body. The calibrated field is
W (m - h) with W = S^-1 (symmetric); its norm is the field's, R, whatever the orientation, so the
raw samples lie on the ellipsoid (m - h)^T A (m - h) = R^2, A = W^2. Written in u = m / R and
scaled to trace(A') = 3 (A' = I + D, D symmetric with trace 0: a scale that keeps the equation away
from the trivial A' = 0) it is linear in its coefficients:

    |u|^2 + u^T D u - 2 b^T u + c = 0,    A' = k A,  b = k A h / R,  c = k (h^T A h / R^2 - 1),

so a recursive least-squares filter on the 9 coefficients theta = [D (5), b (3), c] takes each raw
sample as one linear measurement: no linearisation, so no start far off the answer can mislead it;
rotations through many orientations make every coefficient observable, and those a motion does not
reveal keep their uncertainty and their prior (no calibration). h and W follow from theta after each
step (`calibration_of`). Everything is relative to R (the given field's norm, or the first
sample's), so the covariance has no unit.

Only the magnetometer channel uses the calibrated field (the heading stage and the field monitor)
and only its raw samples drive this filter: the calibration can never tilt the estimate.
"""
import casadi as ca

from .numerics import inverse_of_symmetric, reciprocal_or_zero, symmetric_entries, symmetric_matrix

COEFFICIENTS = 9           # D (5: D11 D22 D12 D13 D23; D33 = -D11 - D22), b (3), c
COVARIANCE = COEFFICIENTS * (COEFFICIENTS + 1) // 2   # the upper triangle, row by row
# A sample further than this many standard deviations off the predicted ellipsoid is a disturbance,
# not information: the filter skips it.
INNOVATION_GATE = 3.0


def identity_entries():
    return ca.DM([1, 1, 1, 0, 0, 0])


def no_calibration():
    """theta of the unit sphere about the origin, |u|^2 - 1 = 0: W = I, h = 0."""
    return ca.DM([0, 0, 0, 0, 0, 0, 0, 0, -1])


def calibrated(mag, hard_iron, soft_iron):
    """The calibrated field W (m - h), in the raw sample's units."""
    return symmetric_matrix(soft_iron) @ (mag - hard_iron)


def covariance_matrix(upper):
    """The symmetric covariance from its upper triangle (row by row)."""
    rows, k = [[None] * COEFFICIENTS for _ in range(COEFFICIENTS)], 0
    for i in range(COEFFICIENTS):
        for j in range(i, COEFFICIENTS):
            rows[i][j] = rows[j][i] = upper[k]
            k += 1
    return ca.vertcat(*[ca.horzcat(*row) for row in rows])


def covariance_upper(P):
    """The upper triangle (row by row) of a symmetric matrix."""
    return ca.vertcat(*[P[i, j] for i in range(COEFFICIENTS) for j in range(i, COEFFICIENTS)])


def initial_covariance(hard_iron_std, soft_iron_std):
    """The covariance before any sample: D's entries with std 2 soft_iron_std (A = W^2), b's
    hard_iron_std (b = A h / R is h / R near A = I), c's hard_iron_std^2 + 2 soft_iron_std (the scale
    k), all independent."""
    d, b = (2 * soft_iron_std) ** 2, hard_iron_std**2
    c = (hard_iron_std**2 + 2 * soft_iron_std) ** 2
    return covariance_upper(ca.diag(ca.vertcat(*([d] * 5 + [b] * 3 + [c]))))


def regressor(u):
    """The row phi(u) of u^T D u - 2 b^T u + c = phi(u) theta; the equation is phi(u) theta = -|u|^2."""
    return ca.horzcat(u[0] * u[0] - u[2] * u[2], u[1] * u[1] - u[2] * u[2], 2 * u[0] * u[1], 2 * u[0] * u[2],
                      2 * u[1] * u[2], -2 * u[0], -2 * u[1], -2 * u[2], 1)


def coefficients_updated(theta, covariance, last, field_norm, mag, mag_valid, noise, spacing, std_max, drift,
                         interval):
    """(theta, covariance, last, used): one step of the recursive least squares: the covariance grows by the
    drift (1/sqrt(s)) over the interval, then the raw sample corrects theta if it is valid, at least `spacing`
    (relative to R) from the last sample used (`last`, in units of R: samples from one orientation hold no
    information on the ellipsoid's shape, and many of them would fit it to their noise) and, once the estimate
    has converged (every std within std_max), no outlier (within INNOVATION_GATE standard deviations: a
    disturbance; before, every sample counts, or an estimate still far off would refuse the samples that
    correct it). noise is the std of a sample's norm relative to R; the ellipsoid's equation is in squared
    norms, twice as much."""
    P = covariance_matrix(covariance) + (drift * drift * interval) * ca.SX.eye(COEFFICIENTS)
    u = ca.if_else(mag_valid, mag * reciprocal_or_zero(field_norm), ca.SX.zeros(3))  # no overflow from a rejected one
    phi = regressor(u)
    innovation = -ca.dot(u, u) - phi @ theta
    P_phi = P @ phi.T
    innovation_variance = phi @ P_phi + 4 * noise * noise
    new = ca.dot(u - last, u - last) > spacing * spacing
    inlier = innovation * innovation < INNOVATION_GATE**2 * innovation_variance
    used = mag_valid * (field_norm > 0) * new * ca.fmax(inlier, 1 - converged(covariance, std_max))  # 0/1: either
    gain = used * P_phi / innovation_variance
    return theta + gain * innovation, covariance_upper(P - gain @ P_phi.T), ca.if_else(used, u, last), used


# sqrt(1 + x) = sum SQRT_SERIES[n] x^n: five terms hold to 1e-5 for |x| <= 0.3 (soft iron within 30 %).
SQRT_SERIES = (1.0, 0.5, -0.125, 0.0625, -0.0390625)


def symmetric_square_root(M):
    """The symmetric square root of a symmetric positive M near a multiple of I: with t = trace(M) / 3 and
    E = M / t - I, sqrt(t) (I + E / 2 - E^2 / 8 + E^3 / 16 - 5 E^4 / 128)."""
    t = (M[0, 0] + M[1, 1] + M[2, 2]) / 3
    E = M * reciprocal_or_zero(t) - ca.SX.eye(3)
    result, power = SQRT_SERIES[0] * ca.SX.eye(3), ca.SX.eye(3)
    for coefficient in SQRT_SERIES[1:]:
        power = power @ E
        result = result + coefficient * power
    return ca.sqrt(ca.fmax(t, 0)) * result


def ellipsoid_matrix(theta):
    """A' = I + D of theta."""
    d = theta[0:5]
    return ca.SX.eye(3) + symmetric_matrix(ca.vertcat(d[0], d[1], -d[0] - d[1], d[2], d[3], d[4]))


def calibration_of(theta, field_norm):
    """(hard_iron (3, in the field's units), soft_iron (6), plausible) of theta: h / R = A'^-1 b, and the
    ellipsoid (u - h / R)^T A' (u - h / R) = rho with rho = b^T A'^-1 b - c, so W = sqrt(A' / rho) takes it to
    the unit sphere (|W (m - h)| = R); plausible is 1 for an ellipsoid (rho > 0) about a centre within R."""
    A, b, c = ellipsoid_matrix(theta), theta[5:8], theta[8]
    A_inverse = inverse_of_symmetric(A)
    unit_hard_iron = A_inverse @ b
    rho = ca.dot(b, unit_hard_iron) - c
    plausible = (rho > 0) * (ca.dot(unit_hard_iron, unit_hard_iron) < 1)
    return (unit_hard_iron * field_norm, symmetric_entries(symmetric_square_root(A * reciprocal_or_zero(rho))),
            plausible)


def converged(covariance, std_max):
    """1 where every coefficient's standard deviation is within std_max: the motion so far has shown the
    ellipsoid from enough sides (a cap of it leaves some combination of coefficients uncertain)."""
    P = covariance_matrix(covariance)
    result = 1
    for i in range(COEFFICIENTS):
        result = result * (P[i, i] <= std_max * std_max)
    return result


def calibration_uncertainty(covariance):
    """The largest of the coefficients' standard deviations: how far the calibration has converged."""
    P = covariance_matrix(covariance)
    largest = P[0, 0]
    for i in range(1, COEFFICIENTS):
        largest = ca.fmax(largest, P[i, i])
    return ca.sqrt(ca.fmax(largest, 0))
