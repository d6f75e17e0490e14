"""Estimator parameters: the Python form of the C `sepahrs_params` (runtime/c/sepahrs.h),
with the same defaults, units and validity rules."""
import math
from dataclasses import dataclass

import numpy as np

SCHEMES = ("unseparated", "columns", "orthogonal")    # sepahrs_scheme order
ATTITUDES = ("dcm", "quaternion")                     # sepahrs_attitude order
SCHEMES_OF_ATTITUDE = {"dcm": SCHEMES, "quaternion": ("unseparated", "orthogonal")}


@dataclass(frozen=True)
class Params:
    scheme: str = "orthogonal"        # "unseparated", "columns" (DCM only) or "orthogonal"
    attitude: str = "dcm"             # "dcm" or "quaternion": the form the state is integrated in
    tau_acc: float = 3.0              # s, accelerometer time constant, > 0 (inf: no correction)
    tau_mag: float = 9.0              # s, magnetometer time constant, > 0 (inf: no correction)
    gain_acc: tuple = None            # raw K_a, 9 floats column-major in [-1, 1] (with gain_mag replaces tau_*)
    gain_mag: tuple = None            # raw K_m, 9 floats column-major in [-1, 1]
    field: tuple = None               # (H, Z) in mag units, H > 0; None: estimated at the aligning sample
    g: float = 9.81                   # m/s^2, > 0
    acc_rejection: float = 0.5        # max | |a| / g - 1 | of an accepted accelerometer, > 0 (inf: off)
    mag_min_horizontal: float = 0.1   # min sine of the angle between magnetometer and accelerometer, [0, 1)
    gyr_saturation: float = 34.9      # rad/s, > 0 (inf: off); just below 2000 deg/s
    dt_max: float = 1.0               # s, largest accepted dt, > 0 (inf: off)

    @property
    def use_raw_gains(self):
        return self.gain_acc is not None or self.gain_mag is not None


def _positive(x):
    """Positive, +inf included, NaN excluded (as the C is_positive)."""
    return x > 0


def _bounded(values, bound):
    """Every |v| <= bound (NaN fails), as the C is_bounded_vector."""
    return all(abs(v) <= bound for v in values)


def _gain(matrix, name):
    """A 3x3 gain as 9 floats, column-major."""
    K = np.asarray(matrix, dtype=float)
    if K.shape != (3, 3):
        raise ValueError(f"{name} must be 3x3, got shape {K.shape}")
    return tuple(K.reshape(-1, order="F").tolist())


def params_problem(p):
    """Why `p` is invalid (the rules of the C are_params_valid), or None."""
    if p.attitude not in ATTITUDES:
        return f"attitude must be one of {ATTITUDES}, not {p.attitude!r}"
    if p.scheme not in SCHEMES_OF_ATTITUDE[p.attitude]:
        return f"scheme must be one of {SCHEMES_OF_ATTITUDE[p.attitude]} for attitude {p.attitude!r}, not {p.scheme!r}"
    if p.use_raw_gains:
        if p.gain_acc is None or p.gain_mag is None or not _bounded(p.gain_acc + p.gain_mag, 1.0):
            return "gain_acc and gain_mag must both be given, with entries in [-1, 1]"
    elif not (_positive(p.tau_acc) and _positive(p.tau_mag)):
        return f"tau_acc and tau_mag must be > 0 s, got {p.tau_acc}, {p.tau_mag}"
    if p.field is not None and not (math.isfinite(p.field[0]) and p.field[0] > 0 and math.isfinite(p.field[1])):
        return f"field (H, Z) must be finite with H > 0, got {p.field}"
    if not (math.isfinite(p.g) and p.g > 0):
        return f"g must be finite and > 0 m/s^2, got {p.g}"
    if not _positive(p.acc_rejection):
        return f"acc_rejection must be > 0, got {p.acc_rejection}"
    if not 0 <= p.mag_min_horizontal < 1:
        return f"mag_min_horizontal must be in [0, 1), got {p.mag_min_horizontal}"
    if not (_positive(p.gyr_saturation) and _positive(p.dt_max)):
        return f"gyr_saturation and dt_max must be > 0, got {p.gyr_saturation}, {p.dt_max}"
    return None


def checked_params(scheme, attitude, tau_acc, tau_mag, gain_acc, gain_mag, field, g, acc_rejection,
                   mag_min_horizontal, gyr_saturation, dt_max):
    """Params from the Estimator's arguments; ValueError naming the first invalid one."""
    params = Params(
        scheme=scheme, attitude=attitude, tau_acc=float(tau_acc), tau_mag=float(tau_mag),
        gain_acc=None if gain_acc is None else _gain(gain_acc, "gain_acc"),
        gain_mag=None if gain_mag is None else _gain(gain_mag, "gain_mag"),
        field=None if field is None else tuple(float(v) for v in field),
        g=float(g), acc_rejection=float(acc_rejection), mag_min_horizontal=float(mag_min_horizontal),
        gyr_saturation=float(gyr_saturation), dt_max=float(dt_max))
    if params.field is not None and len(params.field) != 2:
        raise ValueError(f"field must be (H, Z), got {field}")
    problem = params_problem(params)
    if problem:
        raise ValueError(problem)
    return params
