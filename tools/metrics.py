"""Orientation error metrics of the BROAD benchmark (Laidig et al., Data 6(7):72, 2021).

Quaternions are [w x y z], scalar first, rotating body -> ENU (BROAD's `opt_quat`).
The error rotation is expressed in the ENU frame, `q_err = q_est ⊗ q_ref⁻¹`, and split
into a heading part (about ENU up) and an inclination (tilt) part. No heading offset is
removed, as in the authors' evaluation. Every angle is in radians unless the name says
degrees.

Missing data: a reference or estimate that is NaN (or has zero norm) gives NaN errors for
that sample; `rmse` ignores NaN samples, and is NaN when no sample is left.
"""
import numpy as np

from sepahrs.runtime.rotations import quaternion_conjugate, quaternion_product


def normalised(q):
    """q / |q| per row; rows of zero norm become NaN (treated as missing)."""
    q = np.asarray(q, dtype=float)
    norm = np.linalg.norm(q, axis=-1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(norm > 0.0, q / np.where(norm > 0.0, norm, 1.0), np.nan)


def error_quaternion(q_est, q_ref):
    """q_err = q_est ⊗ q_ref⁻¹ (both normalised first): the error rotation in ENU axes."""
    return quaternion_product(normalised(q_est), quaternion_conjugate(normalised(q_ref)))


def total_error(q_err):
    """Angle of the whole error rotation, 2·acos(|w|), rad."""
    return 2.0 * np.arccos(np.clip(np.abs(q_err[..., 0]), 0.0, 1.0))


def heading_error(q_err):
    """Heading part (rotation about ENU up), 2·atan(|z / w|), rad; pi when w = 0."""
    return 2.0 * np.arctan2(np.abs(q_err[..., 3]), np.abs(q_err[..., 0]))


def inclination_error(q_err):
    """Inclination (tilt) part, 2·acos(sqrt(w² + z²)), rad."""
    return 2.0 * np.arccos(np.clip(np.sqrt(q_err[..., 0] ** 2 + q_err[..., 3] ** 2), 0.0, 1.0))


def error_angles(q_est, q_ref):
    """Per-sample errors {"total", "heading", "inclination"} in rad, each shape (N,)."""
    q_err = error_quaternion(q_est, q_ref)
    return {"total": total_error(q_err),
            "heading": heading_error(q_err),
            "inclination": inclination_error(q_err)}


def rmse(errors, mask=None):
    """Root mean square of `errors` over the samples where `mask` is true (all if None), NaN ignored."""
    errors = np.asarray(errors, dtype=float)
    selected = errors if mask is None else errors[np.asarray(mask, dtype=bool)]
    selected = selected[~np.isnan(selected)]
    return float(np.sqrt(np.mean(selected ** 2))) if selected.size else float("nan")


def rmse_degrees(q_est, q_ref, mask=None):
    """The BROAD figures of one trial: {"total", "heading", "inclination"} RMSE in degrees over `mask`."""
    return {name: float(np.degrees(rmse(angle, mask))) for name, angle in error_angles(q_est, q_ref).items()}
