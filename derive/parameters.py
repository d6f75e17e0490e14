"""The estimator's parameters, once: name, type, unit, default, valid range, doc, paper symbol.

`sepahrs generate` writes from this table the C struct `sepahrs_params`, its defaults
and range checks, the Python dataclass `Params` and its checks, the ctypes mirror of
the struct and docs/parameters.md. The kernels read parameters by name
(`ParameterSymbols`), so adding one means a row here and the model code that uses it.

A range is an interval in the parameter's unit, "(0, inf]" say; NaN is never valid. A
row with `applies_if` is checked only when that boolean parameter is true (or false,
written "!name").
"""
import math
from dataclasses import dataclass

import casadi as ca

from .numerics import PRECISION_CONSTANTS
from .schemes import SCHEMES_OF_FORM

INF = math.inf


@dataclass(frozen=True)
class Choice:
    """An enumeration parameter's type: its values in order (the C enum's)."""
    name: str
    values: tuple
    docs: tuple


SCHEME = Choice("scheme", ("unseparated", "columns", "orthogonal"), (
    "the paper's baseline, (14) then (15): the magnetometer also tilts",
    "method 1: column 3 from (14), column 2 from (15); DCM only",
    "method 2: the horizontal field corrects the heading only"))
ATTITUDE = Choice("attitude", ("dcm", "quaternion", "heading_offset"), (
    "the direction-cosine matrix C_{n->b}", "the quaternion [w x y z], body -> ENU",
    "the 6D quaternion (gyroscope and accelerometer only) and the magnetometer's heading offset about up: "
    "body -> ENU is Rz(offset) (x) q_6D, the 6D attitude the state's own"))
FRAME = Choice("frame", ("enu", "ned", "nwu"), (
    "east, north, up (the paper's, and the filter's own)", "north, east, down (aerospace)",
    "north, west, up"))
CHOICES = (SCHEME, ATTITUDE, FRAME)
assert all(set(schemes) <= set(SCHEME.values) for schemes in SCHEMES_OF_FORM.values())


@dataclass(frozen=True)
class Parameter:
    name: str
    kind: str           # "real", "bool", or a Choice's name
    default: object
    unit: str           # "-" for a pure number
    valid: str          # for "real": an interval such as "(0, inf]"
    doc: str
    group: str
    symbol: str = ""    # the paper's symbol, where there is one
    applies_if: str = ""  # "name" or "!name" of a bool parameter

    def interval(self):
        """(low, high, low_open, high_open) of `valid`."""
        text = self.valid.replace(" ", "")
        low, high = text[1:-1].split(",")
        return float(low), float(high), text[0] == "(", text[-1] == ")"


def _real(name, default, unit, valid, doc, group, **kw):
    return Parameter(name, "real", float(default), unit, valid, doc, group, **kw)


def _bool(name, default, doc, group):
    return Parameter(name, "bool", bool(default), "-", "", doc, group)


ACC, MAG, BIAS, REST, CALIBRATION, DISTURBANCE, FIELD, CHECKS, RATE = (
    "accelerometer", "magnetometer", "gyroscope bias", "rest detection", "magnetometer calibration",
    "magnetic disturbance rejection", "field and gravity", "input checks", "multi-rate")

PARAMETERS = (
    Parameter("scheme", SCHEME.name, "orthogonal", "-", "", "correction scheme of the 9D update", "form and scheme"),
    Parameter("attitude", ATTITUDE.name, "heading_offset", "-", "", "form the state is kept and integrated in; "
              "heading_offset keeps only the orthogonal scheme, columns needs the DCM", "form and scheme"),
    Parameter("frame", FRAME.name, "enu", "-", "", "navigation frame of the outputs: the quaternion body -> frame, "
              "the DCM C_{frame->b} and the ZYX Euler angles are given in it (the filter runs in ENU; the paper's "
              "Euler angles and the field reference [H, Z], horizontal and up, do not depend on it)",
              "form and scheme"),
    _real("tau_acc", 3.0, "s", "[0, inf)", "time constant of the accelerometer's 2nd-order low-pass (Butterworth "
          "damping, cutoff sqrt(2) / (2 pi tau_acc) Hz), stepped at each correction on the interval's mean acc in the "
          "navigation frame of the gyro-propagated attitude (where linear acceleration averages out); 0 (or tau_acc "
          "<= 2 T, T the correction interval) disables it: then each correction sees the interval's mean acc",
          ACC),
    _real("tau_acc_stage", 0.01, "s", "(0, inf]", "accelerometer stage (14): K_a = (1 - exp(-T / tau_acc_stage)) I "
          "per correction interval T (inf: no correction); the low-pass sets the bandwidth, with tau_acc = 0 use ~3",
          ACC, symbol="K_a"),
    _real("acc_rejection", INF, "-", "(0, inf]", "| |a| / g - 1 | of the interval's mean accelerometer beyond which "
          "the accelerometer stage is skipped (inf: off; with the low-pass, gating removes samples selectively, so "
          "linear acceleration no longer averages out and the tilt is biased)", ACC),
    _real("acc_max", 160.0, "m/s^2", "(0, inf]", "largest |accelerometer component| of a valid sample (16 g and a "
          "little): beyond, the sample is invalid, so a garbage reading cannot swamp the low-pass (inf: off)", ACC),
    _real("tau_mag", 20.0, "s", "(0, inf]", "magnetometer stage (15): K_m = (1 - exp(-T / tau_mag)) I (inf: no "
          "correction)", MAG, symbol="K_m"),
    _real("tau_heading_bias", 80.0, "s", "(0, inf]", "heading rate: the magnetometer stage's heading error (rad) "
          "integrates, k_mag / tau_heading_bias rad/s per rad, into a rate about up that turns the heading at each "
          "correction (the tilt kept): a rotation about the vertical the gyroscope misses (one the rest detector "
          "took for a bias, a vertical bias the motion has not shown yet) leaves no steady heading error; about 4 "
          "tau_mag damps the loop critically; learned only while the field monitor trusts the field (inf: off)",
          MAG),
    _real("heading_bias_clip", math.radians(4), "rad/s", "[0, inf]", "largest |heading rate|: the rest "
          "detector takes rotations up to bias_clip about each body axis for a bias", MAG),
    _real("heading_update_period", 0.5, "s", "[0, inf)", "in the heading-offset form the magnetometer channel (the "
          "stage (15), the field monitor, the heading rate's learning) runs on the first correction at which this "
          "much time has passed since its last, with the gains of the whole time, on the mean of the samples the "
          "corrections took since then (the mean of each interval's, in the navigation frame): errors of single "
          "samples average out as with a stage at every correction (0: every correction; the other forms correct "
          "the heading at every correction). The turns about up by the heading rate and at rest still apply at "
          "every correction. Up to 0.5 s the heading follows as with a run at every correction; the monitor sees "
          "the period's mean, into which a disturbance that starts within the period enters diluted", MAG),
    _real("mag_mean_rotation", 0.1, "rad", "[0, inf]", "a correction takes the mean of the interval's magnetometer "
          "samples since the rotation since the mean's first sample last exceeded this (a sample beyond starts the "
          "mean anew), carried into its own sample's frame by their mean rotation since: the noise of single "
          "samples averages out, while the mean's carry stays within the rotation, and so does the smear of a "
          "field fixed to the body (a magnet) that the carry turns with the Earth's (0: the interval's latest "
          "sample alone; inf: every sample of the interval)", MAG),
    _bool("mag_fast_start", True, "true: after the heading is (re)aligned the magnetometer stage averages: K_m = "
          "max(k_mag, T / t) at t s of undisturbed field, so the first tau_mag s average the heading instead of "
          "keeping the first sample's", MAG),
    _bool("use_raw_gains", False, "true: K_a = gain_acc I and K_m = gain_mag I per correction instead of the time "
          "constants", MAG),
    _real("gain_acc", 0.0, "-", "[0, 1]", "k_a of K_a = k_a I per correction, if use_raw_gains", MAG, symbol="K_a",
          applies_if="use_raw_gains"),
    _real("gain_mag", 0.0, "-", "[0, 1]", "k_m of K_m = k_m I per correction, if use_raw_gains", MAG, symbol="K_m",
          applies_if="use_raw_gains"),
    _real("bias_sigma_init", math.radians(0.5), "rad/s", "(0, inf)", "the gyro bias's prior std per axis (its "
          "Kalman filter's initial and largest std)", BIAS),
    _real("bias_forgetting_time", 100.0, "s", "(0, inf)", "time in which the bias's variance grows by "
          "bias_sigma_motion^2: how fast the bias may wander (temperature)", BIAS),
    _real("bias_sigma_motion", math.radians(0.1), "rad/s", "(0, inf)", "the bias's std in steady motion: sets the "
          "accelerometer's bias measurement noise (a turn of the accelerometer stage per interval, as a rate, "
          "horizontal, through the low-pass: VQF's motion bias estimation)", BIAS),
    _real("bias_sigma_rest", math.radians(0.03), "rad/s", "(0, inf)", "the bias's std at rest: sets the rest "
          "rate's measurement noise", BIAS),
    _real("bias_clip", math.radians(2), "rad/s", "[0, inf]", "largest |bias component| estimated (0: no bias "
          "estimation)", BIAS),
    _real("bias_update_period", 0.5, "s", "[0, inf)", "the bias's Kalman update runs on the first correction at "
          "which this much time has passed since its last, on that correction's measurement, with the noise and "
          "the variance's growth of the whole time (0: every correction). Its measurements, in motion through the "
          "accelerometer low-pass (tau_acc) and at rest through the rest detector's (tau_rest), change little in "
          "less than those time constants: updates 0.5 s apart learn the bias as fast and as well as updates "
          "every correction, at a fraction of the cost", BIAS),
    _real("tau_rest", 0.5, "s", "(0, inf]", "low-pass of the rest detector's gyroscope and accelerometer", REST),
    _real("rest_gyr_th", math.radians(2), "rad/s", "[0, inf]", "largest deviation of the rate from its low-pass at "
          "rest", REST),
    _real("rest_acc_th", 0.5, "m/s^2", "[0, inf]", "largest deviation of acc from its low-pass at rest", REST),
    _real("rest_min_time", 1.5, "s", "(0, inf]", "stillness needed before the bias follows the rate (inf: no rest "
          "detection)", REST),
    _real("rest_tilt_rate_th", math.radians(0.15), "rad/s", "[0, inf]", "largest rate at which the accelerometer's "
          "direction may turn at rest (its deviation from the rest low-pass, low-passed again): a slow rotation "
          "about a horizontal axis is not rest. A rotation below it taken for rest goes into the bias and lags the "
          "tilt by about rate x tau_acc: 0.15 deg/s x 3 s = 0.45 deg (inf: off)", REST),
    _bool("mag_calibration", False, "true: the magnetometer's hard-iron offset and soft-iron matrix are estimated "
          "online from the norms of its raw samples (recursive least squares on the ellipsoid they lie on; "
          "sepahrs_get_mag_calibration), and once converged the heading stage and the field monitor take the "
          "calibrated field (restarted on it); false: the calibration stays as set (sepahrs_set_mag_calibration; "
          "none by default). For a magnetometer that is not calibrated: a magnet that moves with the sensor is "
          "hard iron to it, and fields that change while it converges enter the estimate", CALIBRATION),
    _real("mag_calibration_noise", 0.01, "-", "(0, inf)", "std of a sample's calibrated norm relative to the field's "
          "(noise and the field's inhomogeneity): the calibration's measurement noise", CALIBRATION),
    _real("mag_calibration_spacing", 0.1, "-", "[0, inf)", "a raw sample informs the calibration only this far "
          "(relative to the field's norm; 0.1: about 6 deg) from the last one it took: one orientation's samples "
          "hold nothing on the ellipsoid's shape, and many would fit it to their noise", CALIBRATION),
    _real("mag_calibration_std_max", 0.005, "-", "[0, inf)", "the estimate is used once every coefficient's std "
          "(relative) is within this: until the motion has shown the magnetometer from enough sides the "
          "calibration in use stays the last converged one (none at first)", CALIBRATION),
    _real("mag_calibration_hard_iron_std", 0.5, "-", "[0, 10]", "initial std of each hard-iron component, relative "
          "to the field's norm. At most 10: the covariance starts with (h^2 + 2 s)^2 (h, s these stds), infinite "
          "from h ~ 4e9 in float (1e77 in double), and then almost every sample was rejected; a hard iron of the "
          "field's norm or more is never taken, so a larger prior adds nothing, and its span (h^4 against s^2) "
          "outgrows the precision of the estimate's updates (at 30 a float estimate diverged)", CALIBRATION),
    _real("mag_calibration_soft_iron_std", 0.1, "-", "[0, 10]", "initial std of each soft-iron entry. At most 10, "
          "as the hard iron's: the covariance starts with (2 s)^2 and (h^2 + 2 s)^2, and the soft iron taken is "
          "within some tens of percent of the identity", CALIBRATION),
    _real("mag_calibration_drift", 1e-4, "1/sqrt(s)", "[0, inf)", "random walk of the calibration's entries "
          "(relative), so that it follows a slow change of the board's iron", CALIBRATION),
    _bool("mag_rejection", True, "true: the field monitor rejects disturbances; false: off (as infinite thresholds; "
          "the reference is still learned, see tau_field_reference)", DISTURBANCE),
    _real("mag_norm_th", 0.1, "-", "(0, inf]", "relative deviation of |[H, Z]| from the reference's that is a "
          "disturbance (inf: off)", DISTURBANCE),
    _real("mag_dip_th", math.radians(10), "rad", "(0, inf]", "deviation of the dip angle that is a disturbance "
          "(pi/2 or more: off)", DISTURBANCE),
    _real("tau_field_reference", 10.0, "s", "(0, inf]", "low-pass of the field reference toward undisturbed fields "
          "and of a candidate new field (inf: the reference stays the initial field)", DISTURBANCE),
    _real("new_field_time", 20.0, "s", "(0, inf]", "a disturbed field consistent with itself this long becomes the "
          "reference (inf: never)", DISTURBANCE),
    _real("max_rejection_time", 60.0, "s", "[0, inf]", "longest full stop of the heading correction while "
          "disturbed (inf: until the field is undisturbed or adopted)", DISTURBANCE),
    _real("long_rejection_weight", 0.5, "-", "[0, 1]", "factor on K_m while disturbed beyond max_rejection_time",
          DISTURBANCE),
    _bool("estimate_field", True, "true: H, Z from the sample that aligns the heading; false: field_horizontal, "
          "field_up; either way the field monitor's initial reference", FIELD),
    _real("field_horizontal", 0.0, "mag units", "(0, inf)", "horizontal Earth field, if not estimate_field", FIELD,
          symbol="H", applies_if="!estimate_field"),
    _real("field_up", 0.0, "mag units", "(-inf, inf)", "up component of the Earth field (< 0 in the north), if not "
          "estimate_field", FIELD, symbol="Z", applies_if="!estimate_field"),
    _real("gravity", 9.81, "m/s^2", "(0, inf)", "gravity", FIELD, symbol="g"),
    _real("mag_min_horizontal", 0.1, "-", "[0, 1)", "smallest sine of the angle between magnetometer and up vector "
          "(5.7 deg): a magnetometer closer to up has no heading information and is rejected", CHECKS),
    _real("gyr_saturation", 34.9, "rad/s", "(0, inf]", "gyroscope components beyond are clipped and flagged; just "
          "below 2000 deg/s, so a 2000 deg/s gyroscope's pinned readings are flagged (inf: off)", CHECKS),
    _real("dt_max", 1.0, "s", "(0, inf]", "largest accepted dt (inf: off)", CHECKS),
    _real("gap_time", 0.5, "s", "(0, inf]", "a run this long of rejected samples (with a valid dt, or dt > dt_max) "
          "or saturated gyroscope samples is a gap, and so is one sample whose dt is this long (a jump in the "
          "timestamps; keep it above the sample interval): the next sample with a valid accelerometer (the jump's "
          "own) restarts the attitude from it and its magnetometer, keeping what the filter learned (bias, field, "
          "heading bias) (RESTARTED; inf: never)", CHECKS),
    _real("correction_period", 0.1, "s", "[0, inf)", "the corrections run on the sample nearest to this time since "
          "the last correction (the first that reaches it less half a sample; 0: every sample); 10 Hz is as "
          "accurate as every sample on BROAD at a third of the instructions", RATE),
)
BY_NAME = {p.name: p for p in PARAMETERS}
GROUPS = tuple(dict.fromkeys(p.group for p in PARAMETERS))

# Presets: parameters that differ from the defaults.
PRESETS = {
    # The paper's plain filter, on the DCM: no low-pass, bias, rest detection or disturbance rejection; the stages
    # (14) and (15) with time constants of 3 s and 9 s, on every sample (the fused update kernels compute the same).
    "paper_mode": dict(attitude="dcm", tau_acc=0.0, tau_acc_stage=3.0, tau_mag=9.0, bias_clip=0.0,
                       rest_min_time=INF, mag_rejection=False, tau_field_reference=INF, correction_period=0.0,
                       heading_update_period=0.0, tau_heading_bias=INF, mag_fast_start=False),
}
assert all(name in BY_NAME for preset in PRESETS.values() for name in preset)


class ParameterSymbols:
    """The parameters a kernel reads, as SX symbols created on first use (`p.tau_mag`); booleans are 0 or 1.
    The precision constants of derive/numerics.py are read the same way (`p.orthonormality_tolerance`).
    `used()` lists them in first-use order: the kernel's parameter inputs."""

    def __init__(self):
        self._symbols = {}

    def __getattr__(self, name):
        if name.startswith("_"):
            raise AttributeError(name)
        parameter = BY_NAME.get(name)
        if name not in PRECISION_CONSTANTS and (parameter is None or parameter.kind not in ("real", "bool")):
            raise AttributeError(f"no real or boolean parameter {name!r} in derive/parameters.py")
        if name not in self._symbols:
            self._symbols[name] = ca.SX.sym(name)
        return self._symbols[name]

    def used(self):
        return list(self._symbols)

    def symbols(self):
        return [self._symbols[name] for name in self._symbols]
