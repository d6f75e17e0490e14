"""Singularity-free building blocks.

SX `if_else` evaluates both branches, so every branch must stay finite for every
input: no division by a norm that can be zero, no square root of a negative
round-off. Where a guard only has to keep a zero finite, it is branch-free
(a tiny term in a denominator that changes no valid result); a real choice
between two values uses `if_else`. The thresholds are far below anything a
valid input produces and are representable in single precision.
"""
from math import factorial

import casadi as ca

# Below this squared norm a vector counts as zero.
TINY_SQUARED_NORM = 1e-24
# Added to a squared quantity under a division: 1e-12 of the smallest usable one.
TINY_SQUARE = 1e-36
# A norm below it counts as zero where it divides (a normal number in float too).
TINY_NORM = 1e-30
# Constants that depend on the precision of the generated code, by name: each kernel that
# reads one gets the value of its own precision.
PRECISION_CONSTANTS = {
    # Largest deviation of a result from orthonormality (|q.q - 1|, or each entry of C^T C - I) that is
    # still a valid attitude; rounding gives ~1e-16 in double, ~1e-7 in float.
    "orthonormality_tolerance": {"double": 1e-12, "float": 1e-5},
}


def safe_sqrt(x):
    """sqrt(|x|) of a quantity that is >= 0 but for round-off: exact for x >= 0,
    finite (and as small as the round-off) below zero; no library call."""
    return ca.sqrt(ca.fabs(x))


# The largest float: a norm beyond it (of components near it) is clipped to it, so it stays finite in float.
LARGEST_NORM = 3.4028234663852886e38


def norm_without_overflow(v):
    """|v| without overflow or underflow of the squares (in float they overflow from |v| ~ 1.8e19): the largest
    component factored out; 0 for v = 0; at most LARGEST_NORM; branch-free."""
    largest = ca.mmax(ca.fabs(v))
    scaled = v / ca.fmax(largest, TINY_NORM)
    return ca.fmin(largest * ca.sqrt(ca.dot(scaled, scaled)), LARGEST_NORM)


def reciprocal_or_zero(d):
    """1 / d, or 0 where d = 0 (a reference component that vanishes); branch-free."""
    return d / (d * d + TINY_SQUARE)


def half_angle_terms(phi):
    """(cos(t/2), sin(t/2), 1/t) of the rotation vector phi, t = |phi|.

    t is taken as sqrt(|phi|^2 + TINY_SQUARE), which changes no angle above
    1e-15 rad, keeps 1/t finite at phi = 0 (it only multiplies terms that vanish
    with phi) and keeps the derivative finite there: no small-angle branch."""
    angle = ca.sqrt(ca.dot(phi, phi) + TINY_SQUARE)
    return ca.cos(angle / 2), ca.sin(angle / 2), 1 / angle


def normalized_or(v, fallback):
    """v / |v|, or `fallback` (assumed unit) where |v| is zero; a NaN stays NaN, so
    the runtime sees a blown-up result instead of a silent fallback."""
    n2 = ca.dot(v, v)
    return ca.if_else(n2 <= TINY_SQUARED_NORM, fallback, v * (1 / ca.sqrt(n2 + TINY_SQUARE)))


def clipped(v, limit):
    """v with each component limited to [-limit, limit] (selects, not library calls)."""
    return ca.if_else(v > limit, limit, ca.if_else(v < -limit, -limit, v))


# Largest rotation angle [rad] of one step evaluated by the series below: their first
# omitted terms are below 1e-17 there (the runtime limits the step angle to it).
SERIES_MAX_ANGLE = 1.0
SERIES_TERMS = 9
# sin x / x in x^2 to 13 terms: the first omitted term is below 1e-23 for |x| <= pi/2 (`sine`).
SINE_OVER_ARGUMENT = tuple((-1) ** n / factorial(2 * n + 1) for n in range(13))
# Taylor coefficients in t^2 of sin t / t, (1 - cos t) / t^2, cos(t/2) and sin(t/2) / t.
SIN_OVER_ANGLE = SINE_OVER_ARGUMENT[:SERIES_TERMS]
ONE_MINUS_COS_OVER_ANGLE_SQ = tuple((-1) ** n / factorial(2 * n + 2) for n in range(SERIES_TERMS))
COS_HALF = tuple((-1) ** n / (4 ** n * factorial(2 * n)) for n in range(SERIES_TERMS))
# sin(t/2) / t to 7 terms: the first omitted, (t/2)^14 / (2 15!), is below 3e-17 for t <= SERIES_MAX_ANGLE.
SIN_HALF_OVER_ANGLE = tuple((-1) ** n / (2 * 4 ** n * factorial(2 * n + 1)) for n in range(7))


def series(x, coefficients):
    """sum_n coefficients[n] x^n by Horner's rule: trigonometry without library calls."""
    result = coefficients[-1]
    for c in reversed(coefficients[:-1]):
        result = c + x * result
    return result


def sine(x):
    """sin x for |x| <= pi/2 by its Taylor series, exact to rounding; no library call."""
    return x * series(x * x, SINE_OVER_ARGUMENT)


def symmetric_matrix(entries):
    """The symmetric 3 x 3 matrix of [M11 M22 M33 M12 M13 M23]."""
    e = entries
    return ca.vertcat(ca.horzcat(e[0], e[3], e[4]), ca.horzcat(e[3], e[1], e[5]), ca.horzcat(e[4], e[5], e[2]))


def symmetric_entries(M):
    """[M11 M22 M33 M12 M13 M23] of a symmetric matrix."""
    return ca.vertcat(M[0, 0], M[1, 1], M[2, 2], M[0, 1], M[0, 2], M[1, 2])


def inverse_of_symmetric(M):
    """M^-1 by the adjugate (0 where M is singular)."""
    adjugate = ca.vertcat(
        ca.horzcat(M[1, 1] * M[2, 2] - M[1, 2] * M[2, 1], M[0, 2] * M[2, 1] - M[0, 1] * M[2, 2],
                   M[0, 1] * M[1, 2] - M[0, 2] * M[1, 1]),
        ca.horzcat(M[1, 2] * M[2, 0] - M[1, 0] * M[2, 2], M[0, 0] * M[2, 2] - M[0, 2] * M[2, 0],
                   M[0, 2] * M[1, 0] - M[0, 0] * M[1, 2]),
        ca.horzcat(M[1, 0] * M[2, 1] - M[1, 1] * M[2, 0], M[0, 1] * M[2, 0] - M[0, 0] * M[2, 1],
                   M[0, 0] * M[1, 1] - M[0, 1] * M[1, 0]))
    determinant = M[0, 0] * adjugate[0, 0] + M[0, 1] * adjugate[1, 0] + M[0, 2] * adjugate[2, 0]
    return adjugate * reciprocal_or_zero(determinant)
