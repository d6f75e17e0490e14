"""Beyond the paper: gyro bias, rest detection, accelerometer gating and
magnetic-disturbance rejection, built from the paper's stages.

Separation is kept over whole recordings, not only one step: nothing the
magnetometer sees reaches the bias, the rest detector or the accelerometer
stage, so with a separated scheme the tilt of a 9D run equals the 6D run's.

The filter is multi-rate: `predicted` (gyro step and accelerometer low-pass)
runs on every sample, `corrected` once per correction interval (the runtime's
correction_period) on the predicted attitude. The gains are per-interval factors
that the runtime computes from time constants (k = 1 - exp(-T / tau) for an
interval of T seconds), the low-pass coefficients per sample; thresholds are in
the units stated.
"""
import casadi as ca

from . import kinematics, schemes
from .correction import accel_stage
from .frames import dcm_from_quaternion
from .numerics import normalized_or, safe_sqrt
from .position_sensors import horizontal_field, up_column_from_accel


def low_passed(previous, sample, k):
    """First-order low-pass step: previous + k (sample - previous)."""
    return previous + k * (sample - previous)


def clipped(v, limit):
    """v with each component limited to [-limit, limit] (selects, not library calls)."""
    return ca.if_else(v > limit, limit, ca.if_else(v < -limit, -limit, v))


def accel_accepted(acc, g, acc_valid, acc_rejection):
    """1 where the sample is valid and | |a| - g | < acc_rejection g (no square root), else 0."""
    n2 = ca.dot(acc, acc)
    return acc_valid * (n2 > (ca.fmax(1 - acc_rejection, 0) * g) ** 2) * (n2 < ((1 + acc_rejection) * g) ** 2)


def rest_detector(gyr_lp, acc_lp, rest_time, gyr, acc, dt, k_rest, rest_gyr_th, rest_acc_th, bias_clip):
    """(gyr_lp, acc_lp, rest_time): the sensor is still when gyro and accelerometer stay
    within rest_gyr_th [rad/s] and rest_acc_th [m/s^2] of their low-passed values and the
    low-passed rate is within the bias clip; rest_time counts how long it has been still."""
    gyr_lp = low_passed(gyr_lp, gyr, k_rest)
    acc_lp = low_passed(acc_lp, acc, k_rest)
    gyr_dev, acc_dev = gyr - gyr_lp, acc - acc_lp
    still = ((ca.dot(gyr_dev, gyr_dev) < rest_gyr_th**2) * (ca.dot(acc_dev, acc_dev) < rest_acc_th**2)
             * (ca.dot(gyr_lp, gyr_lp) < (bias_clip + rest_gyr_th) ** 2))
    return gyr_lp, acc_lp, still * (rest_time + dt)


def accel_lowpass_coefficients(tau, dt):
    """[c_y, c_x, c_v, c_rate] of the accelerometer low-pass: 2nd order, Butterworth damping
    1/sqrt(2) and natural frequency sqrt(2) / tau (cutoff sqrt(2) / (2 pi tau) Hz, as VQF's),
    discretised by semi-implicit Euler (stable for tau > 1.4 dt):
    v' = v + c_x (a - y) - c_v v, y' = y + c_y v' with c_y = dt, c_x = 2 dt / tau^2,
    c_v = 2 dt / tau; the output's rate is c_rate v with c_rate = 1. Each step adds a small
    increment to the output y, so the state stays accurate in single precision (a direct
    form with poles near 1 does not); [1, 1, 1, 0] passes the sample through (no rate)."""
    return ca.vertcat(dt, 2 * dt / tau**2, 2 * dt / tau, 1)


def accel_filtered(state, acc, weight, rotation, coefficients):
    """(filtered acc, state): the accelerometer low-passed in the gyro-propagated frame.

    The state [y, v] (output and its rate) is carried with the body by the same
    rotation as the DCM step (x_b' = R x_b), so the filter runs in an inertial frame,
    where linear acceleration averages out (velocity stays bounded); it uses only the
    gyro and the accelerometer, never the magnetometer. weight 0 (no valid sample)
    takes the sample as the filter's own output y: no new information, no select."""
    c_y, c_x, c_v = coefficients[0], coefficients[1], coefficients[2]
    y, v = rotation @ state[0:3], rotation @ state[3:6]
    v_next = v + (weight * c_x) * (acc - y) - c_v * v
    y_next = y + c_y * v_next
    return y_next, ca.vertcat(y_next, v_next)


def interval_sums(sums, step, acc, acc_valid):
    """[sum of the step rotation vectors (gyr - bias) dt, sum of the valid acc samples, their
    count] of the correction interval so far, after a sample (the corrections use the means;
    acc is zeros when invalid)."""
    return ca.vertcat(sums[0:3] + step, sums[3:6] + acc, sums[6] + acc_valid)


def interval_means(sums, bias, dt):
    """(rate, acc, acc_valid): the means over the interval of dt [s] from interval_sums (the bias
    is constant over an interval); acc_valid 0 (and acc 0) if it had no valid accelerometer sample."""
    acc_count = sums[6]
    return sums[0:3] / dt + bias, sums[3:6] / ca.fmax(acc_count, 1), acc_count > 0


def accel_lowpass_ahead(acc_lowpass, c_rate, lead):
    """The low-passed acc extrapolated lead [s] ahead along its rate: y + lead c_rate v. The
    corrections hold for an interval T; aimed at its middle (lead T / 2) they do not lag
    the low-pass by T / 2 on average."""
    return acc_lowpass[0:3] + (lead * c_rate) * acc_lowpass[3:6]


def accel_rotation_error(up_hat, acc, g):
    """(12) as a rotation vector in body axes: a/g x c3, the turn that would bring c3 onto a/g."""
    return ca.cross(up_column_from_accel(acc, g), up_hat)


def bias_estimated(bias, gyr_lp, at_rest, accel_error, acc_weight, k_bias, k_rest_bias, bias_clip):
    """Gyro bias [rad/s]: the integral of the accelerometer's rotation error (k_bias per rad),
    and at rest the low-passed rate itself (k_rest_bias); clipped to bias_clip."""
    from_motion = bias - acc_weight * k_bias * accel_error
    return clipped(ca.if_else(at_rest, low_passed(bias, gyr_lp, k_rest_bias), from_motion), bias_clip)


def field_components(mag, up):
    """[H, Z] of a measured field: horizontal magnitude and up component, in mag units
    (H from the horizontal part itself, accurate in single precision in steep fields)."""
    horizontal = horizontal_field(mag, up)
    return ca.vertcat(safe_sqrt(ca.dot(horizontal, horizontal)), ca.dot(mag, up))


def field_consistent(field, reference, norm_th, sin_dip_th):
    """1 where a field [H, Z] matches a reference [H, Z]: norms within norm_th (relative)
    and dip angles within asin(sin_dip_th) (through the sine of their difference, and
    its cosine's sign, so that a difference near 180 degrees is not taken as small;
    sin_dip_th >= 1 switches the dip test off)."""
    n = safe_sqrt(ca.dot(field, field))
    n_ref = safe_sqrt(ca.dot(reference, reference))
    sin_dip_difference = field[0] * reference[1] - field[1] * reference[0]
    return ((ca.fabs(n - n_ref) < norm_th * n_ref) * (ca.fabs(sin_dip_difference) < sin_dip_th * n * n_ref)
            * ca.logic_or(ca.dot(field, reference) > 0, sin_dip_th >= 1))


def magnetic_disturbance(reference, candidate, candidate_time, disturbed_time, field, mag_valid, dt,
                         k_reference, norm_th, sin_dip_th, new_field_time, max_rejection_time, long_rejection_weight):
    """One step of the field monitor. Returns (reference, candidate, candidate_time,
    disturbed_time, mag_weight, disturbed).

    An undisturbed field slowly updates the reference (k_reference). A field that
    departs from it is a disturbance: the heading correction stops (weight 0) for up
    to max_rejection_time [s], then continues at long_rejection_weight. A disturbed
    field that stays consistent with itself for new_field_time [s] becomes the new
    reference. Nothing here feeds the tilt."""
    matches_reference = field_consistent(field, reference, norm_th, sin_dip_th)
    matches_candidate = field_consistent(field, candidate, norm_th, sin_dip_th)
    candidate = ca.if_else(matches_candidate, low_passed(candidate, field, k_reference), field)
    candidate_time = mag_valid * matches_candidate * (candidate_time + dt)
    adopt = mag_valid * (1 - matches_reference) * (candidate_time >= new_field_time)
    disturbed = mag_valid * (1 - matches_reference) * (1 - adopt)
    reference = ca.if_else(adopt, candidate,
                           ca.if_else(mag_valid * matches_reference, low_passed(reference, field, k_reference), reference))
    disturbed_time = disturbed * (disturbed_time + dt)
    weight = mag_valid * ca.if_else(disturbed, (disturbed_time > max_rejection_time) * long_rejection_weight, 1)
    return reference, candidate, candidate_time, disturbed_time, weight, disturbed


# The monitor state and the tuning vector, by name and size, in order. The
# generated C header and Python module carry these layouts as constants. The
# monitor starts with the sample memory, which the prediction updates on every
# sample. The tuning's factors are for the correction interval, acc_lowpass for
# the sample.
SAMPLE_MEMORY_LAYOUT = (("acc_lowpass", 6), ("interval_sums", 7))
MONITOR_LAYOUT = SAMPLE_MEMORY_LAYOUT + (("gyr_lp", 3), ("acc_lp", 3), ("rest_time", 1), ("field_reference", 2),
                  ("field_candidate", 2), ("candidate_time", 1), ("disturbed_time", 1))
TUNING_LAYOUT = (
    ("k_acc", 1),                  # factor: accelerometer stage gain, K_a = k_acc I (14)
    ("k_mag", 1),                  # factor: magnetometer stage gain, K_m = k_mag I (15)
    ("gravity", 1),                # m/s^2: g
    ("acc_lowpass", 4),            # [c_y, c_x, c_v, c_rate] of the accelerometer low-pass
    ("k_rest", 1),                 # low-pass factor of the rest detector's signals
    ("rest_gyr_th", 1),            # rad/s: deviation of the rate allowed at rest
    ("rest_acc_th", 1),            # m/s^2: deviation of the specific force allowed at rest
    ("rest_min_time", 1),          # s: stillness needed before the bias follows the rate
    ("k_rest_bias", 1),            # factor: bias low-pass toward the rate at rest
    ("k_bias", 1),                 # rad/s per rad: bias integral of the accelerometer's error
    ("bias_clip", 1),              # rad/s: largest bias estimated
    ("acc_rejection", 1),          # relative: | |a| - g | / g beyond which the accelerometer is unused
    ("k_field_reference", 1),      # low-pass factor of the field reference and candidate
    ("mag_norm_th", 1),            # relative: norm deviation that counts as a disturbance
    ("mag_sin_dip_th", 1),         # sine of the dip deviation that counts as a disturbance
    ("new_field_time", 1),         # s: a consistent disturbed field becomes the reference after this
    ("max_rejection_time", 1),     # s: longest full stop of the heading correction
    ("long_rejection_weight", 1),  # factor on K_m after max_rejection_time while still disturbed
)
FLAG_NAMES = ("at_rest", "acc_weight", "mag_weight", "disturbed")


def split(vector, layout):
    """{name: slice of vector} for a layout."""
    parts, start = {}, 0
    for name, size in layout:
        parts[name] = vector[start:start + size]
        start += size
    return parts


def _up(form, attitude):
    return attitude[:, 2] if form == "dcm" else dcm_from_quaternion(attitude)[:, 2]


def _predicted(form, attitude, rate, dt):
    if form == "dcm":
        return kinematics.dcm_step_series(attitude, rate, dt)
    return kinematics.quaternion_step_series(attitude, rate, dt)


def _accel_corrected(form, attitude, acc, K_a, g):
    if form == "dcm":
        return accel_stage(attitude, acc, K_a, g)
    return schemes.quaternion_accel_stage(attitude, acc, K_a, g)


def _corrected(form, scheme, attitude_hat, acc, mag, K_a, K_m, g, H, Z):
    corrections = schemes.DCM_CORRECTIONS if form == "dcm" else schemes.QUATERNION_CORRECTIONS
    return corrections[scheme](attitude_hat, acc, mag, K_a, K_m, g, H, Z)


def predicted(form, attitude, bias, sample_memory, gyr, acc, acc_valid, dt, tuning, mag=None):
    """The part of the filter that runs on every sample (beyond the paper: multi-rate):
    the exact step of the bias-corrected rate (|gyr - bias| dt at most SERIES_MAX_ANGLE),
    the accelerometer low-pass fed with acc (acc_valid 0: no sample) and the interval
    sums. With `mag`, the latest magnetometer sample is carried with the body to this
    sample's frame. Gyro and accelerometer only: nothing the magnetometer sees reaches
    the tilt. Returns (attitude, sample_memory[, mag])."""
    s = split(sample_memory, SAMPLE_MEMORY_LAYOUT)
    rate = gyr - bias
    rotation = kinematics.rotation_step_series(rate, dt)
    _, acc_lowpass = accel_filtered(s["acc_lowpass"], acc, acc_valid, rotation,
                                    split(tuning, TUNING_LAYOUT)["acc_lowpass"])
    memory = ca.vertcat(acc_lowpass, interval_sums(s["interval_sums"], rate * dt, acc, acc_valid))
    attitude = _predicted(form, attitude, rate, dt)
    return (attitude, memory) if mag is None else (attitude, memory, rotation @ mag)


def corrected(form, scheme, attitude_hat, bias, monitor, mag, mag_valid, dt, tuning):
    """The corrections, run once per correction interval dt [s] on the predicted attitude:
    rest detection and gating on the interval's mean rate and acc, bias, accelerometer
    stage toward the low-passed acc aimed at the middle of the next interval, field
    monitor, weighted magnetometer stage of `scheme`. mag is the latest magnetometer
    sample in its frame (mag_valid 0 or 1; an invalid one must be finite: zeros); the
    tuning's gains are for dt. Returns (attitude, bias, monitor with the interval sums
    reset, flags)."""
    m, t = split(monitor, MONITOR_LAYOUT), split(tuning, TUNING_LAYOUT)
    K_a, K_m, g = t["k_acc"] * ca.SX.eye(3), t["k_mag"] * ca.SX.eye(3), t["gravity"]
    gyr_mean, acc_mean, acc_valid = interval_means(m["interval_sums"], bias, dt)

    gyr_lp, acc_lp, rest_time = rest_detector(m["gyr_lp"], m["acc_lp"], m["rest_time"], gyr_mean, acc_mean, dt,
                                              t["k_rest"], t["rest_gyr_th"], t["rest_acc_th"], t["bias_clip"])
    gyr_lp, acc_lp = ca.if_else(acc_valid, gyr_lp, m["gyr_lp"]), ca.if_else(acc_valid, acc_lp, m["acc_lp"])
    rest_time = acc_valid * rest_time
    at_rest = rest_time >= t["rest_min_time"]

    acc_weight = accel_accepted(acc_mean, g, acc_valid, t["acc_rejection"])
    acc = accel_lowpass_ahead(m["acc_lowpass"], t["acc_lowpass"][3], dt / 2)
    accel_error = accel_rotation_error(_up(form, attitude_hat), acc, g)
    bias = bias_estimated(bias, gyr_lp, at_rest, accel_error, acc_weight, t["k_bias"], t["k_rest_bias"],
                          t["bias_clip"])

    up = normalized_or(_up(form, _accel_corrected(form, attitude_hat, acc, acc_weight * K_a, g)),
                       _up(form, attitude_hat))
    reference, candidate, candidate_time, disturbed_time, mag_weight, disturbed = magnetic_disturbance(
        m["field_reference"], m["field_candidate"], m["candidate_time"], m["disturbed_time"],
        field_components(mag, up), mag_valid, dt, t["k_field_reference"], t["mag_norm_th"], t["mag_sin_dip_th"],
        t["new_field_time"], t["max_rejection_time"], t["long_rejection_weight"])

    attitude = _corrected(form, scheme, attitude_hat, acc, mag, acc_weight * K_a, mag_weight * K_m, g,
                          reference[0], reference[1])
    monitor = ca.vertcat(m["acc_lowpass"], ca.SX.zeros(7), gyr_lp, acc_lp, rest_time, reference, candidate,
                         candidate_time, disturbed_time)
    return attitude, bias, monitor, ca.vertcat(at_rest, acc_weight, mag_weight, disturbed)
