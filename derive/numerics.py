"""Singularity-free building blocks.

SX `if_else` evaluates both branches, so every branch must stay finite for every
input: no division by a norm that can be zero, no square root of a negative
round-off. The thresholds are far below anything a valid input produces.
"""
import casadi as ca

# Below this squared norm a vector counts as zero (float32 keeps 1e-30 normal).
TINY_SQUARED_NORM = 1e-24
# Below this squared angle the Taylor series of sin(x)/x is exact to round-off.
SMALL_ANGLE_SQUARED = 1e-6


def safe_sqrt(x):
    """sqrt(max(x, 0)): exact for x >= 0, finite for round-off below zero."""
    return ca.sqrt(ca.fmax(x, 0))


def sin_over_x(x, x_squared):
    """sin(x)/x, finite and accurate at x = 0 (x_squared = x*x passed in)."""
    small = x_squared < SMALL_ANGLE_SQUARED
    x_safe = ca.if_else(small, 1, x)
    return ca.if_else(small, 1 - x_squared / 6 + x_squared**2 / 120, ca.sin(x_safe) / x_safe)


def one_minus_cos_over_x2(x, x_squared):
    """(1 - cos x)/x^2, finite and accurate at x = 0."""
    small = x_squared < SMALL_ANGLE_SQUARED
    x_safe = ca.if_else(small, 1, x)
    half_sin = ca.sin(x_safe / 2)
    return ca.if_else(small, 0.5 - x_squared / 24 + x_squared**2 / 720, 2 * half_sin * half_sin / (x_safe * x_safe))


def normalized_or(v, fallback):
    """v / |v|, or `fallback` (assumed unit) where |v| is zero."""
    n2 = ca.dot(v, v)
    usable = n2 > TINY_SQUARED_NORM
    return ca.if_else(usable, v / ca.sqrt(ca.if_else(usable, n2, 1)), fallback)


def divide_or_zero(x, d):
    """x / d, or 0 where d is zero (a reference component that vanishes)."""
    usable = d * d > TINY_SQUARED_NORM
    return ca.if_else(usable, x / ca.if_else(usable, d, 1), 0 * x)
