"""Estimator parameters: the Python form of the C `sepahrs_params` (runtime/c/sepahrs.h),
with the same defaults, units and validity rules (documented there and in Estimator)."""
import dataclasses
import math
from dataclasses import dataclass


SCHEMES = ("unseparated", "columns", "orthogonal")    # sepahrs_scheme order
ATTITUDES = ("dcm", "quaternion")                     # sepahrs_attitude order
SCHEMES_OF_ATTITUDE = {"dcm": SCHEMES, "quaternion": ("unseparated", "orthogonal")}


@dataclass(frozen=True)
class Params:
    scheme: str = "orthogonal"          # "unseparated", "columns" (DCM only) or "orthogonal"
    attitude: str = "dcm"               # "dcm" or "quaternion": the form the state is integrated in
    # accelerometer
    tau_acc: float = 3.0                # s, accelerometer low-pass, finite >= 0 (0: off)
    tau_acc_stage: float = 0.01         # s, K_a = (1 - exp(-T / tau)) I per correction interval T, > 0 (inf: no correction)
    acc_rejection: float = math.inf     # max | |a| / g - 1 | of a used accelerometer, > 0 (inf: off)
    acc_max: float = 160.0              # m/s^2, largest |component| of a valid accelerometer, > 0 (inf: off)
    # magnetometer
    tau_mag: float = 20.0               # s, K_m = (1 - exp(-dt / tau)) I, > 0 (inf: no correction)
    gain_acc: float = None              # raw k_a of K_a = k_a I per sample, in [0, 1] (with gain_mag replaces the taus)
    gain_mag: float = None              # raw k_m of K_m = k_m I per sample, in [0, 1]
    # gyroscope bias
    tau_bias: float = 300.0             # s, k_bias = k_a / tau_bias, > 0 (inf: off in motion)
    bias_clip: float = math.radians(2)  # rad/s, largest bias, >= 0 (0: no bias estimation)
    # rest detection
    tau_rest: float = 0.5               # s, low-pass of the rest detector, > 0
    rest_gyr_th: float = math.radians(2)  # rad/s, >= 0
    rest_acc_th: float = 0.5            # m/s^2, >= 0
    rest_min_time: float = 1.5          # s, > 0 (inf: no rest detection)
    tau_rest_bias: float = 10.0         # s, bias low-pass toward the rate at rest, > 0
    # magnetic disturbance rejection
    mag_rejection: bool = True          # False: off (as infinite thresholds)
    mag_norm_th: float = 0.1            # relative norm deviation, > 0 (inf: off)
    mag_dip_th: float = math.radians(10)  # rad, dip deviation, > 0 (>= pi/2: off)
    tau_field_reference: float = 10.0   # s, field reference low-pass, > 0 (inf: fixed reference)
    new_field_time: float = 20.0        # s, a consistent disturbed field is adopted after this, > 0 (inf: never)
    max_rejection_time: float = 60.0    # s, longest full stop of the heading correction, >= 0
    long_rejection_weight: float = 0.5  # factor on K_m after max_rejection_time, [0, 1]
    # field, gravity, input checks
    field: tuple = None                 # (H, Z) in mag units, H > 0; None: estimated at the sample aligning the heading
    g: float = 9.81                     # m/s^2, > 0
    mag_min_horizontal: float = 0.1     # min sine of the angle between magnetometer and up vector, [0, 1)
    gyr_saturation: float = 34.9        # rad/s, > 0 (inf: off); just below 2000 deg/s
    dt_max: float = 1.0                 # s, largest accepted dt, > 0 (inf: off)
    # multi-rate
    correction_period: float = 0.1      # s, corrections once this long since the last, finite >= 0 (0: every sample)

    @property
    def use_raw_gains(self):
        return self.gain_acc is not None or self.gain_mag is not None


NAMES = tuple(f.name for f in dataclasses.fields(Params))

# The paper's plain filter: no low-pass, bias, rest detection or disturbance rejection;
# the accelerometer stage (14) and the magnetometer stage (15) with time constants of 3 s and 9 s, on every sample.
PAPER_MODE = dict(tau_acc=0.0, tau_acc_stage=3.0, tau_mag=9.0, tau_bias=math.inf, rest_min_time=math.inf,
                  mag_rejection=False, tau_field_reference=math.inf, correction_period=0.0)
# Parameters that must be > 0 (+inf included) and >= 0 (the C is_positive and is_non_negative).
POSITIVE = ("tau_acc_stage", "tau_mag", "acc_rejection", "acc_max", "tau_bias", "tau_rest", "rest_min_time", "tau_rest_bias",
            "mag_norm_th", "mag_dip_th", "tau_field_reference", "new_field_time", "gyr_saturation", "dt_max")
NON_NEGATIVE = ("bias_clip", "rest_gyr_th", "rest_acc_th", "max_rejection_time")


def params_problem(p):
    """Why `p` is invalid (the rules of the C are_params_valid), or None."""
    if p.attitude not in ATTITUDES:
        return f"attitude must be one of {ATTITUDES}, not {p.attitude!r}"
    if p.scheme not in SCHEMES_OF_ATTITUDE[p.attitude]:
        return f"scheme must be one of {SCHEMES_OF_ATTITUDE[p.attitude]} for attitude {p.attitude!r}, not {p.scheme!r}"
    if p.use_raw_gains and (p.gain_acc is None or p.gain_mag is None
                            or not (0 <= p.gain_acc <= 1 and 0 <= p.gain_mag <= 1)):
        return "gain_acc and gain_mag must both be given, in [0, 1]"
    if not (math.isfinite(p.tau_acc) and p.tau_acc >= 0):
        return f"tau_acc must be finite and >= 0 s (0: no low-pass), got {p.tau_acc}"
    for name in POSITIVE:
        if not getattr(p, name) > 0:
            return f"{name} must be > 0, got {getattr(p, name)}"
    for name in NON_NEGATIVE:
        if not getattr(p, name) >= 0:
            return f"{name} must be >= 0, got {getattr(p, name)}"
    if not 0 <= p.long_rejection_weight <= 1:
        return f"long_rejection_weight must be in [0, 1], got {p.long_rejection_weight}"
    if p.field is not None and not (math.isfinite(p.field[0]) and p.field[0] > 0 and math.isfinite(p.field[1])):
        return f"field (H, Z) must be finite with H > 0, got {p.field}"
    if not (math.isfinite(p.g) and p.g > 0):
        return f"g must be finite and > 0 m/s^2, got {p.g}"
    if not 0 <= p.mag_min_horizontal < 1:
        return f"mag_min_horizontal must be in [0, 1), got {p.mag_min_horizontal}"
    if not (math.isfinite(p.correction_period) and p.correction_period >= 0):
        return f"correction_period must be finite and >= 0 s (0: every sample), got {p.correction_period}"
    return None


def _converted(name, value):
    """An Estimator argument in the type of its Params field."""
    if name in ("scheme", "attitude"):
        return value
    if name == "mag_rejection":
        return bool(value)
    if name.startswith("gain_"):
        return None if value is None else float(value)
    if name == "field":
        if value is None:
            return None
        field = tuple(float(v) for v in value)
        if len(field) != 2:
            raise ValueError(f"field must be (H, Z), got {value}")
        return field
    return float(value)


def checked_params(**arguments):
    """Params from the Estimator's keyword arguments; TypeError for an unknown name,
    ValueError naming the first invalid value."""
    unknown = sorted(set(arguments) - set(NAMES))
    if unknown:
        raise TypeError(f"unknown estimator parameter(s) {', '.join(unknown)}; known: {', '.join(NAMES)}")
    params = Params(**{name: _converted(name, value) for name, value in arguments.items()})
    problem = params_problem(params)
    if problem:
        raise ValueError(problem)
    return params
