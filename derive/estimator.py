"""The estimator (beyond the paper), as the data flow of its three channels.

Every sample the gyroscope channel steps the attitude and sums the accelerometer in the attitude's
navigation frame (`predicted`); once per correction interval T the accelerometer channel corrects the tilt
and measures the gyro bias, then the magnetometer channel corrects the heading (`corrected`; in the
heading-offset form every heading_update_period, `heading_corrected`); every bias_update_period the bias's
Kalman filter updates on the latest measurement (`bias_updated`). The
accelerometer channel takes no magnetometer input and runs first, and everything the
magnetometer channel does keeps column 3 (the separated schemes' stage, the turns about up by
the heading bias and at rest, the calibration of its own input): nothing the magnetometer sees
reaches the tilt, so with those schemes the tilt of a 9D run equals the 6D run's, over whole
recordings. The heading-offset form makes that structural: its stored attitude is the 6D one, which only
the first two channels write, and the magnetometer channel's turns about up go to a heading offset of
their own. `started` (re)starts the attitude at the first sample and after a gap.

Each function here is one kernel: it takes whole layouts (the state's MOTION, what every
sample changes, and MEMORY, what the corrections learn; the sample; the tunings) and returns
the next state and an OUTCOME, the status flags it decided and whether its result is a
valid state. The runtimes keep the state, call the kernels and
replace the state by a valid result: they hold no arithmetic of their own.
"""
import casadi as ca

from . import status
from .accelerometer import (accel_accepted, accel_rotation_error, accel_valid, bias_covariance_grown,
                            bias_kalman_updated, bias_measurement_lowpassed, bias_rate_error, interval_means,
                            lowpass_ahead, lowpass_coefficients, lowpass_step, ramp_lag, rest_detector,
                            start_mean_coefficients)
from .frames import (dcm_from_quaternion, dcm_turned_about_up, dcm_turned_by, quaternion_from_dcm,
                     quaternion_turned_about_up, quaternion_turned_by, rotated_by_quaternion, turn_about_up,
                     turn_between, turns_composed)
from .gyroscope import attitude_stepped, bounded_step, clipped_rate, rate_limit, step_rotation, within_series_range
from .layout import Layout, Part
from .mag_calibration import (COEFFICIENTS, COVARIANCE, calibrated, calibration_of, calibration_uncertainty,
                              coefficients_updated, converged, identity_entries, initial_covariance, no_calibration)
from .magnetometer import field_components, heading_error, magnetic_disturbance, mag_informative
from .numerics import clipped, norm_without_overflow, normalized_or, sine, symmetric_matrix
from .position_sensors import dcm_about_up, field_reference_from_sample, tilt_from_accel
from .schemes import ACCEL_STAGES, MAG_STAGES, normalized_quaternion

FORMS = ("dcm", "quaternion", "heading_offset")
# The form a filter form keeps its attitude in: the heading offset's is the quaternion of the 6D attitude (gyroscope
# and accelerometer only), the magnetometer's turns about up kept apart in MEMORY's heading_offset.
STORED = {"dcm": "dcm", "quaternion": "quaternion", "heading_offset": "quaternion"}
# The form of the 9D attitude the magnetometer channel turns: the heading-offset form's is "turned_quaternion", the
# pair (6D quaternion, turn) of [w 0 0 z] (x) q, so that its turns about up compose with the offset's.
NINE_D = {"dcm": "dcm", "quaternion": "quaternion", "heading_offset": "turned_quaternion"}
# The forms whose magnetometer channel is a kernel of its own (heading_corrected), run every heading_update_period:
# the heading-offset form's writes its offset alone, so it runs at a rate of its own. The other forms' turns the
# stored attitude, which the accelerometer stage of the same interval has to have corrected first ((14), then
# (15)), so it stays in their correction.
OWN_HEADING_KERNEL = ("heading_offset",)
# The accelerometer low-pass, started as the mean of its first tau_acc s, is settled for the bias filter after
# this many tau_acc (the filter's own transient from the mean has halved).
LOWPASS_SETTLING = 1.5
# The largest | |a| / g - 1 | of a sample the attitude (re)starts on.
START_ACC_TOLERANCE = 0.2
# The largest accelerometer stage's turn per interval [rad] (0.5 deg) that is a bias measurement.
BIAS_CORRECTION_MAX = 0.00873

MOTION = Layout("motion", "the part of the estimator's state that every sample changes: what the step carries", (
    Part("attitude", 9, "-", "the DCM C_{n->b}, column-major, or the quaternion [w x y z] in entries 0-3 (in the "
         "heading-offset form the 6D attitude's, which the magnetometer never writes)"),
    Part("quaternion", 4, "-", "the attitude as the getters read it, the quaternion [w x y z] body -> ENU: the "
         "attitude's own in the quaternion form; for the DCM, set from it (w >= 0) by the runtime after every "
         "kernel but the step (quaternion_from_dcm), and carried with it by each step (q (x) Exp(phi), equal to "
         "it to rounding); in the heading-offset form the attitude turned by the offset, set by every kernel"),
    Part("interval_rotation", 3, "rad", "sum of the step rotation vectors (gyr - bias) dt since the last correction"),
    Part("interval_acc", 3, "m/s^2", "sum of the valid accelerometer samples since the last correction, each in the "
         "navigation frame of the attitude stepped to it (the frame the low-pass runs in)"),
    Part("interval_acc_count", 1, "-", "their count"),
    Part("interval_saturated", 1, "-", "1 if a step since the last correction was clipped or limited "
         "(GYR_SATURATED): the interval's rotation is then no bias measurement"),
    Part("interval_mag", 3, "mag units", "sum of the magnetometer samples of the interval's mean (once the heading is "
         "aligned; since the last correction, or since the last sample at which the rotation since the mean's "
         "first exceeded mag_mean_rotation), as read"),
    Part("interval_mag_count", 1, "-", "their count"),
    Part("interval_mag_rotation", 3, "rad", "sum over those samples of interval_rotation after each one's step: the "
         "correction carries their mean into its own sample's frame by interval_rotation less this sum's mean "
         "(interval_mag_mean)"),
    Part("interval_mag_start", 3, "rad", "interval_rotation at the mean's first sample"),
))
MEMORY = Layout("memory", "the part of the estimator's state that only the corrections change: what it learns", (
    Part("acc_lowpass", 3, "m/s^2", "the accelerometer low-pass output at the interval's rate, in the navigation frame "
         "of the stored attitude (the 6D one in the heading-offset form): a body-frame vector, re-expressed "
         "whenever a kernel sets the attitude anew"),
    Part("acc_lowpass_rate", 3, "m/s^3", "the low-pass output's rate, in the same frame"),
    Part("tilt_time", 1, "s", "time since the tilt was (re)started, counted at the corrections"),
    Part("start_samples", 1, "-", "the valid accelerometer samples averaged into the low-pass since the (re)start, "
         "while it is the start's mean (tilt_time < tau_acc)"),
    Part("bias", 3, "rad/s", "the estimated gyroscope bias, subtracted before the prediction"),
    Part("bias_covariance", 6, "(rad/s)^2", "its Kalman filter's covariance [P11 P22 P33 P12 P13 P23]"),
    Part("bias_lowpass_matrix", 9, "-", "M: the accelerometer's low-pass of the identity in the gyro frame, by which "
         "a body-frame rate error shows in the accelerometer stage (column-major)"),
    Part("bias_lowpass_matrix_rate", 9, "1/s", "its rate"),
    Part("bias_lowpass", 3, "rad/s", "L: the same low-pass of the bias estimate"),
    Part("bias_lowpass_rate", 3, "rad/s^2", "its rate"),
    Part("bias_turn", 3, "rad", "the accelerometer stage's turn at the last correction (0 where gated), body axes: "
         "the bias filter's motion measurement (bias_updated)"),
    Part("bias_up", 3, "-", "the predicted up at that correction, body axes"),
    Part("bias_weight", 1, "-", "1 if every correction since the bias filter's last update measured the bias: at rest, "
         "or in motion with the low-pass settled, the stage not gated, its turn within BIAS_CORRECTION_MAX and no "
         "step saturated (period_measurement)"),
    Part("bias_interval", 1, "s", "time since the bias filter's last update, counted at the corrections"),
    Part("heading_interval", 1, "s", "time since the magnetometer channel's last run, counted at the corrections (in "
         "the forms with a kernel of their own for it, OWN_HEADING_KERNEL)"),
    Part("heading_mag_sum", 3, "mag units", "the sum of the magnetometer samples with heading information since its "
         "last run, one per correction (the mean of the interval's, calibrated), each in the navigation frame of the "
         "9D attitude its correction left"),
    Part("heading_mag_count", 1, "-", "their count"),
    Part("gyr_lp", 3, "rad/s", "the rest detector's low-passed rate"),
    Part("acc_lp", 3, "m/s^2", "the rest detector's low-passed accelerometer"),
    Part("acc_drift", 3, "m/s^2", "the rest detector's low-passed deviation of the accelerometer from acc_lp"),
    Part("rest_time", 1, "s", "how long the sensor has been still"),
    Part("field_reference", 2, "mag units", "the field monitor's reference [H, Z]"),
    Part("field_candidate", 2, "mag units", "a disturbed field that may become the reference"),
    Part("candidate_time", 1, "s", "how long the candidate has been consistent with itself"),
    Part("disturbed_time", 1, "s", "how long the field has been disturbed"),
    Part("heading_aligned", 1, "-", "1 once the heading is aligned by (8)-(9) with a magnetometer"),
    Part("heading_rate", 1, "rad/s", "the turn about up that the gyroscope misses as the magnetometer sees it (the "
         "integral of its heading error): it turns the heading at each correction, the tilt kept"),
    Part("heading_time", 1, "s", "undisturbed magnetometer time since the heading was last (re)started"),
    Part("heading_offset", 2, "-", "the heading-offset form's turn about up from the 6D attitude to the 9D one, "
         "[cos, sin] of half its angle (the magnetometer channel's alone; [1, 0] in the other forms)"),
    Part("hard_iron", 3, "mag units", "the magnetometer's hard-iron offset h (calibrated field: W (m - h))"),
    Part("soft_iron", 6, "-", "the soft-iron correction W = S^-1, symmetric: [W11 W22 W33 W12 W13 W23]"),
    Part("field_norm", 1, "mag units", "the calibrated field's norm R (0: not known yet)"),
    Part("calibration_coefficients", COEFFICIENTS, "-", "the calibration filter's ellipsoid [D (5), b, c] in "
         "m / R (derive/mag_calibration.py)"),
    Part("calibration_covariance", COVARIANCE, "-", "its covariance, the upper triangle row by row"),
    Part("calibration_last", 3, "-", "the last raw sample it used, in units of R"),
    Part("calibration_state", 1, "-", "0: no estimate in use yet; 1: the first just taken, the magnetometer channel "
         "to restart on it; 2: in use"),
))
SAMPLE = Layout("sample", "one sample's readings", (
    Part("gyr", 3, "rad/s", "gyroscope"),
    Part("acc", 3, "m/s^2", "accelerometer (reads +g along up at rest)"),
    Part("mag", 3, "mag units", "magnetometer (zeros if missing)"),
    Part("mag_valid", 1, "-", "1 if the sample has a finite magnetometer reading"),
    Part("dt", 1, "s", "time since the previous sample"),
))
SAMPLE_TUNING = Layout("sample_tuning", "what the prediction needs for samples of dt", (
    Part("dt", 1, "s", "the sample interval these are for (0: none yet)"),
    Part("interval_end", 1, "s", "an interval closes on the first sample at which the time since the last "
         "correction reaches this"),
    Part("rate_limit", 1, "rad/s", "the gyroscope's clip: gyr_saturation, or less where a step would overflow "
         "(gyroscope.rate_limit)"),
))
CORRECTION_TUNING = Layout("correction_tuning", "what the corrections need for a correction interval T", (
    Part("interval", 1, "s", "the correction interval T these are for (0: none yet)"),
    Part("k_acc", 1, "-", "accelerometer stage gain, K_a = k_acc I (14)"),
    Part("k_mag", 1, "-", "magnetometer stage gain, K_m = k_mag I (15)"),
    Part("k_heading_bias", 1, "rad/s per rad", "heading-rate integral of the magnetometer's heading error"),
    Part("k_rest", 1, "-", "low-pass factor of the rest detector's signals"),
    Part("rest_drift_th", 1, "m/s^2", "the rest detector's largest acc_drift"),
    Part("acc_lowpass", 4, "-", "[c_y, c_x, c_v, c_rate] of the accelerometer low-pass at the interval's rate (the "
         "tilt's target, and the bias measurement's M and L)"),
    Part("bias_update_end", 1, "s", "the bias filter's update is due at the correction at which its bias_interval "
         "reaches this: half an interval short of bias_update_period"),
    Part("heading_update_end", 1, "s", "the magnetometer channel's kernel is due at the correction at which "
         "heading_interval reaches this: half an interval short of heading_update_period"),
    Part("k_field_reference", 1, "-", "low-pass factor of the field reference and candidate"),
    Part("mag_norm_th", 1, "-", "the field monitor's norm threshold (inf: off)"),
    Part("mag_sin_dip_th", 1, "-", "the sine of its dip threshold (inf: off)"),
))
OUTCOME = Layout("outcome", "a kernel's verdict on its result", (
    Part("status", 1, "-", "the status flags the kernel decided (the sum of their bits)"),
    Part("valid", 1, "-", "1 if the result is a valid state, to replace the old one"),
))
# The bias measurement's low-passes in MEMORY and the measurement each correction leaves for the bias filter, in
# the order accelerometer_channel takes and returns them.
BIAS_LOWPASSES = ("bias_lowpass_matrix", "bias_lowpass_matrix_rate", "bias_lowpass", "bias_lowpass_rate")
BIAS_MEASUREMENT = ("bias_turn", "bias_up", "bias_weight")
# The bias filter's estimate in MEMORY, in the order bias_kalman_updated returns it.
BIAS_ESTIMATE = ("bias", "bias_covariance")
# The magnetometer channel's state in MEMORY, in the order magnetometer_channel takes and returns it: the field
# monitor's, and the heading's.
MONITOR = ("field_reference", "field_candidate", "candidate_time", "disturbed_time")
HEADING = ("heading_rate", "heading_time", "calibration_state")
LAYOUTS = (MOTION, MEMORY, SAMPLE, SAMPLE_TUNING, CORRECTION_TUNING, OUTCOME)


# ---------------------------------------------------------------- the attitude in either form

def attitude_of(form, vector):
    """The attitude stored in MOTION's `attitude`: the 3x3 DCM, or the quaternion."""
    return ca.reshape(vector, 3, 3) if form == "dcm" else vector[0:4]


def attitude_entries(form, attitude):
    """MOTION's `attitude` of an attitude (a quaternion in entries 0-3, the rest 0)."""
    return ca.reshape(attitude, 9, 1) if form == "dcm" else ca.vertcat(attitude, ca.SX.zeros(5))


def attitude_parts(form, attitude, turn):
    """MOTION's `attitude` of an attitude set anew (not by a step), and in the quaternion forms its `quaternion`:
    the attitude, turned by the heading offset `turn` in its form (the DCM's quaternion the runtime sets after
    the kernel, by the one quaternion_from_dcm kernel: one copy of its code in a firmware, not one per kernel)."""
    parts = dict(attitude=attitude_entries(form, attitude))
    if form == "dcm":
        return parts
    return dict(parts, quaternion=quaternion_turned_by(turn, attitude) if form == "heading_offset" else attitude)


def dcm_of(form, attitude):
    """The DCM of an attitude in its form (NINE_D's "turned_quaternion": the pair (q, turn))."""
    if form == "turned_quaternion":
        return dcm_turned_by(attitude[1], attitude[0])
    return attitude if form == "dcm" else dcm_from_quaternion(attitude)


def to_navigation(form, attitude, v):
    """A body-frame vector in the attitude's navigation frame: C^T v, or R(q) v."""
    return attitude.T @ v if form == "dcm" else rotated_by_quaternion(attitude, v)


def reexpressed(form, before, after, vectors):
    """Vectors kept in the navigation frame of the attitude `before`, in that of `after`: the same body-frame
    vectors (C_after^T C_before v)."""
    return [to_navigation(form, after, dcm_of(form, before) @ v) for v in vectors]


def in_form(form, C):
    """A DCM written in the attitude form."""
    return C if form == "dcm" else quaternion_from_dcm(C)


def up_of(form, attitude):
    """Column 3 of the DCM: the up axis in body axes."""
    return dcm_of(form, attitude)[:, 2]


def turned_about_up(form, attitude, angle):
    """The attitude with the navigation frame turned by `angle` [rad] about up: the tilt is kept."""
    if form == "turned_quaternion":  # (q, turn): the turn turned
        return attitude[0], turns_composed(turn_about_up(angle), attitude[1])
    return dcm_turned_about_up(attitude, angle) if form == "dcm" else quaternion_turned_about_up(attitude, angle)


def identity(form):
    return ca.SX.eye(3) if form == "dcm" else ca.SX(ca.DM([1, 0, 0, 0]))


# ---------------------------------------------------------------- validity of a result

def all_of(flags):
    """1 if every entry of a list of 0/1 expressions is 1."""
    result = flags[0]
    for flag in flags[1:]:
        result = result * flag
    return result


def finite(v):
    """1 where every entry of v is finite (NaN and inf fail)."""
    return all_of([ca.fabs(v[k]) < ca.inf for k in range(v.numel())])


def finite_entries(vector):
    """1 where every entry of the vector is finite: the sum of their magnitudes, which cannot cancel an inf (nor
    hide one however a compiler reassociates it)."""
    return ca.sum1(ca.fabs(vector)) < ca.inf


def finite_sum(parts):
    """1 where the sum of every entry of the parts is finite: no NaN or inf, and no overflow of the sum."""
    total = 0
    for part in parts:
        for k in range(part.numel()):
            total = total + part[k]
    return ca.fabs(total) < ca.inf


def orthonormal(form, attitude, tolerance):
    """1 where the attitude is orthonormal to rounding: |q.q - 1| <= tolerance, or each entry of C^T C - I."""
    if form != "dcm":
        return ca.fabs(ca.dot(attitude, attitude) - 1) <= tolerance
    columns = [attitude[:, j] for j in range(3)]
    return all_of([ca.fabs(ca.dot(columns[i], columns[j]) - (i == j)) <= tolerance
                   for i in range(3) for j in range(i, 3)])


def outcome(valid, **flags):
    return OUTCOME.join(status=status.bits(**flags), valid=valid)


# ---------------------------------------------------------------- tunings

def gain_for(interval, tau):
    """The factor per interval T [s] of a time constant tau [s]: 1 - exp(-T / tau) (0 for tau = inf)."""
    return 1 - ca.exp(-interval / tau)


def interval_end(p, dt):
    """The time since the last correction [s] that closes an interval of samples of dt: half a sample short
    of the period, so the corrections fall on the sample nearest to every correction_period, whatever the
    rounding of the summed dt (ten steps of 0.01 s sum to 0.09999999999999999 s)."""
    return p.correction_period - dt / 2


def sample_tuning(p, dt):
    """The prediction's tuning for samples of dt [s]: the interval's end and the gyroscope's clip."""
    return SAMPLE_TUNING.join(dt=dt, interval_end=interval_end(p, dt), rate_limit=rate_limit(p.gyr_saturation, dt))


def correction_tuning(p, interval):
    """The corrections' tuning for an interval of T s: gains from the time constants (or the raw gains),
    the field monitor's thresholds (inf when rejection is off; the dip's sine, inf from pi/2 on)."""
    k_acc = ca.if_else(p.use_raw_gains, p.gain_acc, gain_for(interval, p.tau_acc_stage))
    k_mag = ca.if_else(p.use_raw_gains, p.gain_mag, gain_for(interval, p.tau_mag))
    k_rest = gain_for(interval, p.tau_rest)
    dip_on = p.mag_rejection * (p.mag_dip_th < ca.pi / 2)
    return CORRECTION_TUNING.join(
        interval=interval, k_acc=k_acc, k_mag=k_mag, k_heading_bias=k_mag / p.tau_heading_bias, k_rest=k_rest,
        rest_drift_th=p.rest_tilt_rate_th * p.gravity * ramp_lag(interval, k_rest),
        k_field_reference=gain_for(interval, p.tau_field_reference),
        mag_norm_th=ca.if_else(p.mag_rejection, p.mag_norm_th, ca.inf),
        mag_sin_dip_th=ca.if_else(dip_on, sine(p.mag_dip_th), ca.inf),
        acc_lowpass=lowpass_coefficients(p.tau_acc, interval), bias_update_end=p.bias_update_period - interval / 2,
        heading_update_end=p.heading_update_period - interval / 2)


def bias_noises(p, interval):
    """(growth, motion noise, rest noise) in (rad/s)^2 of the bias filter for an update interval of `interval` s
    (VQF's): the variance grows by sigma_motion^2 over the forgetting time, and each measurement's variance is the
    one for which a measurement every interval holds the bias's std at bias_sigma_motion in motion (at
    bias_sigma_rest at rest): a steady Kalman filter whose P = P + V, P = P W / (P + W) settles at P = s^2 has
    W = s^4 / V + s^2."""
    growth = p.bias_sigma_motion**2 * interval / p.bias_forgetting_time
    return (growth, p.bias_sigma_motion**4 / growth + p.bias_sigma_motion**2,
            p.bias_sigma_rest**4 / growth + p.bias_sigma_rest**2)


# ---------------------------------------------------------------- the state before and at the first sample

def given_field(p):
    return ca.vertcat(p.field_horizontal, p.field_up)


def zeros(layout, **parts):
    """A layout's vector: the given parts, zeros elsewhere."""
    return layout.join(**dict({part.name: ca.SX.zeros(part.size) for part in layout.parts}, **parts))


def bias_lowpasses_started(bias):
    """The bias measurement's low-passes at a (re)start, settled as the accelerometer's: M = I, L = bias."""
    return dict(bias_lowpass_matrix=ca.reshape(ca.SX.eye(3), 9, 1), bias_lowpass_matrix_rate=ca.SX.zeros(9),
                bias_lowpass=bias, bias_lowpass_rate=ca.SX.zeros(3))


def reset(form, p):
    """(motion, memory) before the first sample: identity attitude, everything else zero, the bias's variance
    its prior's, the field monitor's reference the given field unless it is estimated, the magnetometer's
    calibration none yet (W = I, h = 0) with its initial uncertainty, and the calibrated field's norm the given
    field's (0 if estimated)."""
    reference = ca.if_else(p.estimate_field, ca.SX.zeros(2), given_field(p))
    bias_variance = p.bias_sigma_init**2
    no_turn = ca.DM([1, 0])
    return (zeros(MOTION, **dict(attitude_parts(form, identity(form), no_turn), quaternion=identity("quaternion"))),
            zeros(MEMORY, field_reference=reference, field_candidate=reference, soft_iron=identity_entries(),
                  heading_offset=no_turn,
                  calibration_coefficients=no_calibration(), **bias_lowpasses_started(ca.SX.zeros(3)),
                  bias_covariance=ca.vertcat(bias_variance, bias_variance, bias_variance, ca.SX.zeros(3)),
                  field_norm=norm_without_overflow(reference),
                  calibration_covariance=initial_covariance(p.mag_calibration_hard_iron_std,
                                                            p.mag_calibration_soft_iron_std)))


def north_guess(attitude_dcm, acc):
    """A body vector off acc to take as north for the tilt: the attitude's north, or where the sensor has turned
    it onto acc, up x east (its east is then horizontal)."""
    north, east = attitude_dcm[:, 1], attitude_dcm[:, 0]
    return ca.if_else(mag_informative(acc, north, 0.5), north, ca.cross(acc, east))


def started(form, p, sample, motion, memory):
    """(motion, memory, outcome) at a sample with a valid accelerometer that reads gravity (|a| within
    START_ACC_TOLERANCE of g: a bump or a spike at power-on is no tilt to start from; the next sample is tried),
    from the state before (reset's at the
    first sample, the state of before a gap at a restart): the tilt by (8) from this sample alone with the
    heading of the state before, without integrating the gyroscope (the runtime then aligns the heading by
    heading_aligned if the sample has a magnetometer and the heading was never aligned); the filter at rest on
    the sample: low-pass output acc (the start's mean of one sample), rest detector on the clipped rate and acc;
    what the filter learned (bias, field monitor, heading rate) kept, the bias measurement's low-passes settled
    on the sample, and the heading restarted (heading_time 0)."""
    s, m = SAMPLE.split(sample), MOTION.split(motion)
    rate, clipped_now = clipped_rate(s["gyr"], p.gyr_saturation)
    acc_valid = accel_accepted(s["acc"], p.gravity, accel_valid(s["acc"], p.acc_max), START_ACC_TOLERANCE)
    acc_valid = acc_valid * (1 - clipped_now)
    before = dcm_of(form, attitude_of(form, m["attitude"]))
    attitude = in_form(form, tilt_from_accel(s["acc"], north_guess(before, s["acc"])))
    motion = zeros(MOTION, **attitude_parts(form, attitude, MEMORY.split(memory)["heading_offset"]))
    memory = MEMORY.updated(memory, acc_lowpass=to_navigation(STORED[form], attitude, s["acc"]),
                            acc_lowpass_rate=ca.SX.zeros(3), tilt_time=0, start_samples=1, gyr_lp=rate,
                            acc_lp=s["acc"], acc_drift=ca.SX.zeros(3), rest_time=0, heading_time=0,
                            **bias_lowpasses_started(MEMORY.split(memory)["bias"]))
    return motion, memory, outcome(acc_valid, ACC_REJECTED=1 - acc_valid, GYR_SATURATED=clipped_now)


def heading_aligned(form, p, sample, motion, memory):
    """(motion, memory, outcome): the heading by (8)-(9) from the sample's calibrated magnetometer about the
    estimated up, whose column is kept bit for bit (the tilt is kept); the field monitor restarted on the
    sample's field (or the given one), whose norm is the calibration's R if it has none yet. Invalid
    (MAG_REJECTED) if the magnetometer has no heading information against that up."""
    s, r = SAMPLE.split(sample), MEMORY.split(memory)
    mag = calibrated(s["mag"], r["hard_iron"], r["soft_iron"])
    before = attitude_of(form, MOTION.split(motion)["attitude"])
    up = up_of(form, before)
    informative = mag_informative(up, mag, p.mag_min_horizontal)
    C = dcm_about_up(up, mag)
    attitude = in_form(form, ca.horzcat(C[:, 0], C[:, 1], up))
    # the heading-offset form keeps its 6D attitude: the alignment is the turn from it
    turn = turn_between(attitude, before) if form == "heading_offset" else r["heading_offset"]
    field = field_reference_from_sample(up, mag)
    valid = informative * orthonormal(form, attitude, p.orthonormality_tolerance) * finite(field)
    reference = ca.if_else(p.estimate_field, field, given_field(p))
    field_norm = ca.if_else(r["field_norm"] > 0, r["field_norm"], norm_without_overflow(mag))
    kept = before if form == "heading_offset" else attitude
    lowpass = (r["acc_lowpass"], r["acc_lowpass_rate"])
    # the stored attitude turned: the low-pass follows it (the heading-offset form keeps its 6D attitude, and so
    # its low-pass, bit for bit the 6D run's)
    if form != "heading_offset":
        lowpass = reexpressed(form, before, attitude, lowpass)
    return (MOTION.updated(motion, **attitude_parts(form, kept, turn)),
            MEMORY.updated(memory, field_reference=reference, field_candidate=reference, candidate_time=0,
                           disturbed_time=0, heading_aligned=1, heading_time=0, field_norm=field_norm,
                           heading_offset=turn, acc_lowpass=lowpass[0], acc_lowpass_rate=lowpass[1]),
            outcome(valid, MAG_REJECTED=1 - valid))


# ---------------------------------------------------------------- every sample: the gyroscope channel

def predicted(form, p, tuning, sample, motion, memory):
    """(motion, outcome) after one sample: the exact step of the bias-corrected rate, of the attitude and of the
    quaternion the getters read (GYR_SATURATED where it is clipped or limited to 1 rad), the interval's sums (a
    valid acc in the navigation frame of the stepped attitude, ACC_REJECTED otherwise), and the magnetometer
    sample summed once the heading is aligned, with the interval's rotation after this step (by which the
    correction carries the samples' mean; a sample that would overflow the sum is left out, MAG_REJECTED).
    Gyroscope and accelerometer only for the tilt. Invalid (SAMPLE_REJECTED) if the sums overflow."""
    s, m, t, r = SAMPLE.split(sample), MOTION.split(motion), SAMPLE_TUNING.split(tuning), MEMORY.split(memory)
    phi, angle_sq, saturated = bounded_step(s["gyr"], r["bias"], s["dt"], t["rate_limit"])
    acc_valid = accel_valid(s["acc"], p.acc_max)
    attitude = attitude_stepped(form, attitude_of(form, m["attitude"]), phi, angle_sq)
    quaternion = (attitude_stepped("quaternion", m["quaternion"], phi, angle_sq) if form == "dcm"
                  else attitude_parts(form, attitude, r["heading_offset"])["quaternion"])
    # selected after the rotation: an invalid sample (NaN included) adds zeros
    acc = ca.if_else(acc_valid, to_navigation(STORED[form], attitude, s["acc"]), ca.SX.zeros(3))
    interval_acc = m["interval_acc"] + acc
    interval_rotation = m["interval_rotation"] + phi
    interval_mag = m["interval_mag"] + s["mag"]
    summed = s["mag_valid"] * r["heading_aligned"]
    overflowing = summed * (1 - finite_entries(interval_mag))  # left out of the sum: MAG_REJECTED
    kept = summed - overflowing
    since_start = interval_rotation - m["interval_mag_start"]
    restart = kept * (ca.dot(since_start, since_start) > p.mag_mean_rotation**2)
    stay = 1 - restart  # the mean's sums are blended, not selected: the runtimes pass a finite mag (0 if missing)
    motion = MOTION.join(
        attitude=attitude_entries(form, attitude), quaternion=quaternion,
        interval_rotation=interval_rotation,
        interval_acc=interval_acc, interval_acc_count=m["interval_acc_count"] + acc_valid,
        interval_saturated=ca.fmax(saturated, m["interval_saturated"]),  # 0/1: either
        interval_mag=stay * m["interval_mag"] + kept * s["mag"],
        interval_mag_count=stay * m["interval_mag_count"] + kept,
        interval_mag_rotation=stay * m["interval_mag_rotation"] + kept * interval_rotation,
        interval_mag_start=m["interval_mag_start"] + restart * since_start)
    valid = finite_sum([interval_acc])
    return motion, outcome(valid, GYR_SATURATED=saturated, ACC_REJECTED=1 - acc_valid, MAG_REJECTED=overflowing,
                           SAMPLE_REJECTED=1 - valid)


# ---------------------------------------------------------------- once per interval: the two correction channels

def accelerometer_channel(form, p, tuning, attitude_hat, bias, bias_lowpasses, rotation, lowpass, rest, means,
                          start):
    """(tilted attitude, bias low-passes, bias measurement, rest detector state, at_rest, acc_weight, low-pass):
    rest detection and gating on the interval's mean rate and acc, the accelerometer low-pass stepped on the mean
    acc (the start's running mean while tilt_time < tau_acc), the accelerometer stage (14) toward its output aimed
    at the middle of the next interval, and the gyro bias's measurement (bias_measured) for its Kalman filter
    (bias_updated). The low-pass runs in the navigation frame of attitude_hat, where linear acceleration averages
    out, at the interval's rate: the same filter as the bias measurement's M and L. Takes no magnetometer input."""
    interval, (rate_mean, acc_mean, acc_count, saturated), (tilt_time, start_samples) = tuning["interval"], means, start
    acc_valid = acc_count > 0
    C_hat = dcm_of(form, attitude_hat)
    detected = rest_detector(*rest, rate_mean, C_hat @ acc_mean, interval, tuning["k_rest"], p.rest_gyr_th,
                             p.rest_acc_th, tuning["rest_drift_th"], p.bias_clip)
    rest = [ca.if_else(acc_valid, new, old) for new, old in zip(detected[:3], rest[:3])] + [acc_valid * detected[3]]
    at_rest = rest[3] >= p.rest_min_time
    acc_weight = accel_accepted(acc_mean, p.gravity, acc_valid, p.acc_rejection)
    starting = tilt_time < p.tau_acc
    coefficients = start_mean_coefficients(tuning["acc_lowpass"], starting, start_samples, acc_count)
    y, v = lowpass_step(*lowpass, acc_mean, acc_valid, coefficients)
    v = (1 - starting) * v  # the start's mean has no rate
    target = C_hat @ lowpass_ahead(y, v, coefficients[3], interval / 2)
    up = C_hat[:, 2]
    accel_error = accel_rotation_error(up, target, p.gravity)
    bias_lowpasses, measurement = bias_measured(tuning, bias, bias_lowpasses, rotation, up,
                                                (acc_weight * tuning["k_acc"]) * accel_error,
                                                acc_weight * (tilt_time >= LOWPASS_SETTLING * p.tau_acc), at_rest,
                                                saturated)
    K_a = tuning["k_acc"] * ca.SX.eye(3)
    tilted = ACCEL_STAGES[form](attitude_hat, target, acc_weight * K_a, p.gravity)
    return tilted, bias_lowpasses, measurement, rest, at_rest, acc_weight, (y, v)


def bias_measured(tuning, bias, lowpasses, rotation, up, turn, motion_weight, at_rest, saturated):
    """((M, M_rate, L, L_rate), (turn, up, weight)) after an interval: the measurement's low-passes carried and
    stepped, and what bias_updated needs of this correction's measurement. At rest the measurement is the rest
    detector's low-passed rate, on every axis. In motion it is the accelerometer stage's turn (rad) as a rate,
    horizontal, through the low-pass's M (VQF's motion bias estimation, in body axes): as the body turns every
    body axis is horizontal at some time, so all three are learned; not while the low-pass of a (re)start still
    converges or the stage is gated (motion_weight 0), nor from a turn beyond BIAS_CORRECTION_MAX (a disturbance
    of the accelerometer, not a bias). No measurement from an interval with a clipped or limited step
    (`saturated`): its rotation, and what was carried by it, is not the body's."""
    M, M_rate, L, L_rate = bias_measurement_lowpassed(ca.reshape(lowpasses[0], 3, 3), ca.reshape(lowpasses[1], 3, 3),
                                                      *lowpasses[2:], bias, rotation, tuning["acc_lowpass"])
    motion_weight = motion_weight * (ca.dot(turn, turn) < BIAS_CORRECTION_MAX**2)
    weight = ca.fmax(at_rest, motion_weight) * (1 - saturated)
    return (ca.reshape(M, 9, 1), ca.reshape(M_rate, 9, 1), L, L_rate), (turn, up, weight)


def period_measurement(measurement, weight_so_far, elapsed):
    """The bias measurement kept for the update of the period (bias_updated): this correction's, weighted 1 only
    if every correction since the last update (elapsed > 0 s: this is not the period's first) measured too. The
    one measurement stands for the whole period, with its noise, so a period in which the accelerometer was
    disturbed or gated, or the gyroscope saturated, measures nothing."""
    turn, up, weight = measurement
    return turn, up, weight * ca.if_else(elapsed > 0, weight_so_far, 1)


def bias_updated(p, tuning, memory):
    """(memory, outcome): the gyro bias's Kalman filter on the last correction's measurement (the runtime runs it
    after a valid correction at which bias_interval reaches the tuning's bias_update_end): the covariance grown
    over bias_interval, then one update with the measurement noise of that interval, and bias_interval restarted.
    In motion the measurement is bias_rate_error's, of the stage's turn and the low-passes aimed at the middle of
    the next interval; at rest (rest_time >= rest_min_time) the rest detector's rate. Invalid (SAMPLE_REJECTED,
    the memory kept) if the result is not finite."""
    r, t = MEMORY.split(memory), CORRECTION_TUNING.split(tuning)
    interval, c_rate, bias = t["interval"], t["acc_lowpass"][3], r["bias"]
    M, M_rate = (ca.reshape(r[name], 3, 3) for name in ("bias_lowpass_matrix", "bias_lowpass_matrix_rate"))
    motion_error, H_motion = bias_rate_error(r["bias_turn"], interval, r["bias_up"],
                                             lowpass_ahead(M, M_rate, c_rate, interval / 2),
                                             lowpass_ahead(r["bias_lowpass"], r["bias_lowpass_rate"], c_rate,
                                                           interval / 2), bias)
    at_rest = r["rest_time"] >= p.rest_min_time
    growth, motion_noise, rest_noise = bias_noises(p, r["bias_interval"])
    covariance = bias_covariance_grown(r["bias_covariance"], growth, p.bias_sigma_init**2)
    estimate = bias_kalman_updated(
        bias, covariance, ca.if_else(at_rest, r["gyr_lp"] - bias, motion_error),
        ca.if_else(at_rest, ca.SX.eye(3), H_motion), ca.if_else(at_rest, rest_noise, motion_noise), r["bias_weight"],
        p.bias_clip)
    valid = finite_sum(estimate)
    return (MEMORY.updated(memory, **dict(zip(BIAS_ESTIMATE, estimate)), bias_interval=0),
            outcome(valid, SAMPLE_REJECTED=1 - valid))


def magnetometer_gain(scheme, p, tuning, heading_time):
    """The magnetometer stage's gain factor k_m, the same at rest as in motion: a heading change the magnetometer
    sees while the gyroscope says nothing turns is a disturbance or a bias, no reason to trust it more. With
    mag_fast_start k_m is the running mean's T / heading_time while that is larger (heading_time counts the
    weighted interval just ended), but not for the unseparated schemes: their magnetometer also tilts, Z / H
    as much, unstable at such gains."""
    if scheme == "unseparated":
        return tuning["k_mag"]
    interval = tuning["interval"]
    averaging = p.mag_fast_start * (tuning["k_mag"] > 0) * interval / ca.fmax(heading_time, interval)
    return ca.fmax(tuning["k_mag"], averaging)


def monitor_restarted(p, monitor, field, restart):
    """The field monitor (reference, candidate, candidate_time, disturbed_time), restarted on a field [H, Z] (or
    the given one) where `restart` is 1."""
    reference = ca.if_else(p.estimate_field, field, given_field(p))
    restarted = (reference, reference, 0, 0)
    return tuple(ca.if_else(restart, new, old) for new, old in zip(restarted, monitor))


def heading_turn(heading_rate, up, interval_rotation, at_rest, interval):
    """The turn about up [rad] that ends an interval: the heading rate over the interval, and at rest the
    interval's integrated rotation about up undone (at rest the heading holds: a zero angular-rate update; a
    slow rotation about the vertical the rest detector takes for rest is the heading rate's to learn)."""
    return heading_rate * interval + at_rest * ca.dot(interval_rotation, up)


def magnetometer_channel(form, scheme, p, tuning, attitude_hat, turned, up, rest_time, starting, mag_mean,
                         mag_mean_valid, monitor, heading):
    """(attitude, field monitor state, (heading_rate, heading_time, calibration_state), disturbed, mag_rejected) of
    the attitude `turned` (the corrected one, turned about its unit `up` by heading_turn): the magnetometer's mean
    mag_mean (body axes, calibrated) checked against the predicted up (of attitude_hat); the field monitor on
    the field seen about `up` (restarted on it, with the heading, when a new calibration has just been taken); the
    scheme's magnetometer stage (15) weighted by the monitor, with the fast start's gain (its average and the
    monitor restarted while the tilt is `starting`: a field seen about a tilt still settling is no sample to
    average or to compare with); and the heading rate (heading_rate_learned), all for the tuning's interval.
    Takes no accelerometer input but the rest time and the start, and every change it makes keeps the tilt (the
    separated schemes' stage)."""
    heading_rate, heading_time, calibration_state = heading
    interval = tuning["interval"]
    informative = mag_informative(up_of(form, attitude_hat), mag_mean, p.mag_min_horizontal)
    mag_valid = mag_mean_valid * informative
    mag = ca.if_else(mag_valid, mag_mean, ca.SX.zeros(3))
    at_rest = rest_time >= p.rest_min_time
    field = field_components(mag, up)
    recalibrated = mag_valid * (calibration_state == 1)  # a new magnetometer, as it were: restart on its field
    monitor = monitor_restarted(p, monitor, field, mag_valid * ca.fmax(recalibrated, starting))  # 0/1: either
    heading_time = (1 - recalibrated) * heading_time
    reference, candidate, candidate_time, disturbed_time, weight, disturbed = magnetic_disturbance(
        *monitor, field, mag_valid, interval, tuning["k_field_reference"],
        tuning["mag_norm_th"], tuning["mag_sin_dip_th"], p.new_field_time, p.max_rejection_time,
        p.long_rejection_weight)
    heading_time = (1 - starting) * heading_time + weight * interval
    K_m = (weight * magnetometer_gain(scheme, p, tuning, heading_time)) * ca.SX.eye(3)
    attitude = MAG_STAGES[form][scheme](attitude_hat, turned, mag, K_m, reference[0], reference[1])
    error = heading_error(up, dcm_of(form, turned)[:, 1], mag, reference[0])
    heading_rate = heading_rate_learned(p, tuning, heading_rate, weight * error, at_rest)
    calibration_state = ca.if_else(recalibrated, 2, calibration_state)
    return (attitude, (reference, candidate, candidate_time, disturbed_time),
            (heading_rate, heading_time, calibration_state), disturbed, mag_mean_valid * (1 - informative))


def heading_rate_learned(p, tuning, heading_rate, error, at_rest):
    """The heading rate [rad/s] after an interval: at rest it integrates the (weighted) heading error, k_mag /
    tau_heading_bias per rad: a rotation about up that the rest detector took for rest (the bias filter then
    learns it as a bias, and the heading holds) still turns the heading; in motion the bias filter sees every
    axis, and the rate fades with tau_mag, so a field disturbed at rest leaves no lasting rate."""
    learned = clipped(heading_rate + tuning["k_heading_bias"] * error, p.heading_bias_clip)
    return ca.if_else(at_rest, learned, (1 - tuning["k_mag"]) * heading_rate)


def interval_mag_mean(motion, memory):
    """(mean, valid): the mean of the interval's magnetometer samples (those since the rotation last exceeded
    mag_mean_rotation, the prediction's), calibrated and carried into the frame of the interval's last sample by
    the rotation of the mean of their summed step rotations since: to first order in the rotation within the
    mean, so its error is of the second (exact for a single sample turning about a fixed axis; angles beyond
    SERIES_MAX_ANGLE scaled down to it); valid 0 (and the mean 0) if the interval had none. A mean, not the
    latest sample: the magnetometer's noise averages over every sample, not one per correction."""
    m, r = MOTION.split(motion), MEMORY.split(memory)
    count = ca.fmax(m["interval_mag_count"], 1)
    carry, angle_sq, _ = within_series_range(m["interval_rotation"] - m["interval_mag_rotation"] / count)
    mean = calibrated(raw_mag_mean(motion), r["hard_iron"], r["soft_iron"])
    return step_rotation(carry, angle_sq) @ mean, m["interval_mag_count"] > 0


def raw_mag_mean(motion):
    """The mean of the interval's magnetometer samples as read, uncarried (0 if it had none)."""
    m = MOTION.split(motion)
    return m["interval_mag"] / ca.fmax(m["interval_mag_count"], 1)


def mag_calibrated(form, p, tuning, motion, memory):
    """(memory, outcome): the online magnetometer calibration's step (with mag_calibration; the runtime runs it
    after a valid correction, on the motion state of before it: the mean of the interval's raw samples, used if it
    had heading information against the predicted up, as in the correction; uncarried, it lies inside the field's
    ellipsoid by the second order of the interval's rotation). The calibration in use (hard_iron,
    soft_iron) follows the estimate once it has converged to a plausible one, and keeps the last such otherwise;
    the first time it does, calibration_state becomes 1 and the magnetometer channel's next run restarts on the
    calibrated field (in OWN_HEADING_KERNEL's forms the corrections' sum of samples, calibrated with the old
    calibration, restarted too: the restart sees the new one's samples alone). Invalid if it is not finite (a raw
    sample or hard iron near the largest real overflows the estimate's sums): MAG_REJECTED, the memory kept, so
    the state stays valid; only the magnetometer's data can do it, so it is the magnetometer's flag, not
    SAMPLE_REJECTED (the 6D filter, on the same samples without them, has none)."""
    m, r, t = MOTION.split(motion), MEMORY.split(memory), CORRECTION_TUNING.split(tuning)
    up = up_of(form, attitude_of(form, m["attitude"]))
    mag, mag_valid = interval_mag_mean(motion, memory)
    mag_valid = mag_valid * mag_informative(up, mag, p.mag_min_horizontal)
    theta, covariance, last, _ = coefficients_updated(
        r["calibration_coefficients"], r["calibration_covariance"], r["calibration_last"], r["field_norm"],
        raw_mag_mean(motion), mag_valid, p.mag_calibration_noise, p.mag_calibration_spacing, p.mag_calibration_std_max,
        p.mag_calibration_drift, t["interval"])
    hard_iron, soft_iron, plausible = calibration_of(theta, r["field_norm"])
    take = plausible * converged(covariance, p.mag_calibration_std_max)
    first = take * (r["calibration_state"] == 0)
    calibration = dict(calibration_coefficients=theta, calibration_covariance=covariance, calibration_last=last,
                       calibration_state=ca.if_else(first, 1, r["calibration_state"]),
                       hard_iron=ca.if_else(take, hard_iron, r["hard_iron"]),
                       soft_iron=ca.if_else(take, soft_iron, r["soft_iron"]))
    if form in OWN_HEADING_KERNEL:
        calibration.update(heading_mag_sum=(1 - first) * r["heading_mag_sum"],
                           heading_mag_count=(1 - first) * r["heading_mag_count"])
    valid = finite_sum(list(calibration.values()))
    return MEMORY.updated(memory, **calibration), outcome(valid, MAG_REJECTED=1 - valid)


def mag_calibration_report(p, memory):
    """(hard_iron (3), W (3 x 3), uncertainty, converged): the calibration in use, the largest std of the
    estimate's coefficients (relative) and 1 if it is within mag_calibration_std_max."""
    r = MEMORY.split(memory)
    uncertainty = calibration_uncertainty(r["calibration_covariance"])
    return r["hard_iron"], symmetric_matrix(r["soft_iron"]), uncertainty, uncertainty <= p.mag_calibration_std_max


def corrected(form, scheme, p, tuning, motion, memory):
    """(motion, memory, outcome): the corrections of the interval that ends now, on the predicted state: the
    accelerometer channel (ACC_REJECTED where gated, AT_REST), the heading turned about the corrected up
    (heading_turn), then the magnetometer channel (MAG_DISTURBED, MAG_REJECTED) on the mean of the interval's
    magnetometer samples (in OWN_HEADING_KERNEL's forms that mean summed for heading_corrected instead, in the
    corrected 9D frame, MAG_REJECTED if it has no heading information); the bias measurement kept for bias_updated,
    the low-pass re-expressed in the corrected attitude's frame, and the next interval started. In the
    heading-offset form the 9D attitude is the pair (6D quaternion, offset), so its turns about up go to the offset.
    Invalid (SAMPLE_REJECTED) if the result is not orthonormal or not finite."""
    m, r, t = MOTION.split(motion), MEMORY.split(memory), CORRECTION_TUNING.split(tuning)
    attitude_hat = attitude_of(form, m["attitude"])
    rate_mean, acc_mean, _ = interval_means(m["interval_rotation"], m["interval_acc"], m["interval_acc_count"],
                                            r["bias"], t["interval"])
    carry, angle_sq, _ = within_series_range(m["interval_rotation"])
    starting = r["tilt_time"] < p.tau_acc
    tilted, bias_lowpasses, measurement, rest, at_rest, acc_weight, lowpass = accelerometer_channel(
        STORED[form], p, t, attitude_hat, r["bias"], [r[name] for name in BIAS_LOWPASSES],
        step_rotation(carry, angle_sq),
        (r["acc_lowpass"], r["acc_lowpass_rate"]), (r["gyr_lp"], r["acc_lp"], r["acc_drift"], r["rest_time"]),
        (rate_mean, acc_mean, m["interval_acc_count"], m["interval_saturated"]), (r["tilt_time"], r["start_samples"]))
    measurement = period_measurement(measurement, r["bias_weight"], r["bias_interval"])
    turn = r["heading_offset"]
    # the heading-offset form's 9D attitude is the pair (6D quaternion, turn): its turns about up turn the turn
    nine_d = (lambda q: (q, turn)) if form == "heading_offset" else (lambda q: q)
    up = normalized_or(up_of(STORED[form], tilted), up_of(STORED[form], attitude_hat))
    attitude = turned_about_up(NINE_D[form], nine_d(tilted),
                               heading_turn(r["heading_rate"], up, m["interval_rotation"], at_rest, t["interval"]))
    counted = dict(tilt_time=r["tilt_time"] + t["interval"], bias_interval=r["bias_interval"] + t["interval"],
                   start_samples=r["start_samples"] + starting * m["interval_acc_count"])
    monitor, heading = [r[name] for name in MONITOR], [r[name] for name in HEADING]
    disturbed = mag_rejected = 0
    mag, mag_valid = interval_mag_mean(motion, memory)
    if form not in OWN_HEADING_KERNEL:  # the tilt's time counted with this interval, as heading_corrected sees it
        attitude, monitor, heading, disturbed, mag_rejected = magnetometer_channel(
            NINE_D[form], scheme, p, t, nine_d(attitude_hat), attitude, up, rest[3],
            counted["tilt_time"] < p.tau_acc, mag, mag_valid, monitor, heading)
    if form == "heading_offset":  # the magnetometer's turns about up went to the offset; the 6D attitude is tilted's
        turn, attitude = attitude[1], normalized_quaternion(tilted)
    lowpass = reexpressed(STORED[form], attitude_hat, attitude, lowpass)
    parts = attitude_parts(form, attitude, turn)
    if form in OWN_HEADING_KERNEL:  # the sample summed for heading_corrected, in the corrected 9D attitude's frame
        mag_nav = rotated_by_quaternion(parts["quaternion"], mag)
        usable = mag_valid * mag_informative(ca.DM([0, 0, 1]), mag_nav, p.mag_min_horizontal)
        mag_rejected = mag_valid * (1 - usable)
        counted.update(heading_interval=r["heading_interval"] + t["interval"],
                       heading_mag_sum=r["heading_mag_sum"] + ca.if_else(usable, mag_nav, ca.SX.zeros(3)),
                       heading_mag_count=r["heading_mag_count"] + usable)
    motion = interval_restarted(MOTION.updated(motion, **parts))
    memory = MEMORY.updated(memory, **dict(zip(BIAS_LOWPASSES, bias_lowpasses)),
                            **dict(zip(BIAS_MEASUREMENT, measurement)), **counted, acc_lowpass=lowpass[0],
                            acc_lowpass_rate=lowpass[1], gyr_lp=rest[0], acc_lp=rest[1], acc_drift=rest[2],
                            rest_time=rest[3], **dict(zip(MONITOR, monitor)), **dict(zip(HEADING, heading)),
                            heading_offset=turn)
    valid = (orthonormal(form, attitude, p.orthonormality_tolerance)
             * finite_sum([*bias_lowpasses, *measurement, *rest, *monitor, *heading, turn, *lowpass,
                           *counted.values()]))
    flags = status.bits(ACC_REJECTED=1 - acc_weight, MAG_REJECTED=mag_rejected, MAG_DISTURBED=disturbed,
                        AT_REST=at_rest)
    return motion, memory, OUTCOME.join(status=ca.if_else(valid, flags, status.VALUES["SAMPLE_REJECTED"]),
                                        valid=valid)


def heading_corrected(form, scheme, p, tuning, motion, memory):
    """(motion, memory, outcome): the magnetometer channel of OWN_HEADING_KERNEL's forms (MAG_DISTURBED), which
    the runtime runs after the correction at which heading_interval reaches the tuning's
    heading_update_end, with the tuning of that interval: on the mean of the magnetometer samples the corrections
    summed since its last run (each in the 9D frame its correction left: a mean of their headings, so the errors
    of single samples average out as with a stage at every correction), in the body axes of the corrected
    attitude, turning the heading offset alone (the 6D attitude is kept bit for bit); the sum and
    heading_interval restarted. MAG_REJECTED is the corrections' (each sample is checked as it is summed): a mean
    without heading information (samples whose horizontal parts cancel) moves nothing and flags nothing. Invalid
    (SAMPLE_REJECTED, the state kept) if the result is not finite."""
    m, r, t = MOTION.split(motion), MEMORY.split(memory), CORRECTION_TUNING.split(tuning)
    q = attitude_of(STORED[form], m["attitude"])
    attitude = (q, r["heading_offset"])
    count = r["heading_mag_count"]
    mag = dcm_of(NINE_D[form], attitude) @ (r["heading_mag_sum"] / ca.fmax(count, 1))
    (_, turn), monitor, heading, disturbed, _ = magnetometer_channel(
        NINE_D[form], scheme, p, t, attitude, attitude, up_of(STORED[form], q), r["rest_time"],
        r["tilt_time"] < p.tau_acc, mag, count > 0, [r[name] for name in MONITOR], [r[name] for name in HEADING])
    motion = MOTION.updated(motion, **attitude_parts(form, q, turn))
    memory = MEMORY.updated(memory, **dict(zip(MONITOR, monitor)), **dict(zip(HEADING, heading)),
                            heading_offset=turn, heading_interval=0, heading_mag_sum=ca.SX.zeros(3),
                            heading_mag_count=0)
    valid = finite_sum([*monitor, *heading, turn])
    flags = status.bits(MAG_DISTURBED=disturbed)
    return motion, memory, OUTCOME.join(status=ca.if_else(valid, flags, status.VALUES["SAMPLE_REJECTED"]),
                                        valid=valid)


def interval_restarted(motion):
    """The motion state with an empty correction interval: its sums zero, no magnetometer sample."""
    return MOTION.updated(motion, interval_rotation=ca.SX.zeros(3), interval_acc=ca.SX.zeros(3),
                          interval_acc_count=0, interval_saturated=0, interval_mag=ca.SX.zeros(3),
                          interval_mag_count=0, interval_mag_rotation=ca.SX.zeros(3),
                          interval_mag_start=ca.SX.zeros(3))
