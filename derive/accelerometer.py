"""The accelerometer channel (beyond the paper): validity, the low-pass in the gyro-propagated frame,
the interval's means, rest detection, the gyro bias's Kalman filter and the target of the accelerometer stage (14).

Nothing here takes a magnetometer input: whatever the magnetometer sees cannot reach the
tilt, the bias or the rest detector through this channel.
"""
import casadi as ca

from .numerics import TINY_SQUARED_NORM, clipped, inverse_of_symmetric, sine, symmetric_entries, symmetric_matrix
from .position_sensors import up_column_from_accel

# A low-pass with tau_acc <= this * dt is off: its discretisation is stable above 1.4 dt.
LOWPASS_MIN_TAU_PER_DT = 2.0


def accel_valid(acc, acc_max):
    """1 where every |a_i| <= acc_max and |a|^2 is neither zero (<= TINY_SQUARED_NORM) nor overflowing
    (NaN and inf fail)."""
    n2 = ca.dot(acc, acc)
    bounded = (ca.fabs(acc[0]) <= acc_max) * (ca.fabs(acc[1]) <= acc_max) * (ca.fabs(acc[2]) <= acc_max)
    return bounded * (n2 > TINY_SQUARED_NORM) * (n2 < ca.inf)


def low_passed(previous, sample, k):
    """First-order low-pass step: previous + k (sample - previous)."""
    return previous + k * (sample - previous)


def lowpass_coefficients(tau, dt):
    """[c_y, c_x, c_v, c_rate] of the accelerometer low-pass: 2nd order, Butterworth damping
    1/sqrt(2) and natural frequency sqrt(2) / tau (cutoff sqrt(2) / (2 pi tau) Hz, as VQF's), in the
    increment form v' = v + c_x (a - y) - c_v v, y' = y + c_y v' (c_y = dt; the output's rate is c_rate v,
    c_rate = 1), with the continuous filter's poles exp((-1 +- i) dt / tau) exactly: 1 - c_v = exp(-2 x) and
    c_y c_x = (1 - exp(-x))^2 + 4 exp(-x) sin^2(x / 2), x = dt / tau (semi-implicit Euler's 2 dt / tau and
    2 dt^2 / tau^2 to first order, but exact at the corrections' interval too, where Euler's response is 3 % high).
    Each step adds a small increment to the output y, so the state stays accurate in single precision (a direct
    form with poles near 1 does not), and the DC gain is 1 for any rounding of the coefficients; neither formula
    cancels for small x. tau <= LOWPASS_MIN_TAU_PER_DT dt (tau = 0 included), or dt = 0, gives [1, 1, 1, 0]: the
    input passed through, no rate."""
    on = (tau > LOWPASS_MIN_TAU_PER_DT * dt) * (dt > 0)
    x = dt / tau
    decay = ca.expm1(-x)
    c_x = (decay * decay + 4 * ca.exp(-x) * sine(x / 2) ** 2) / dt  # x < 1/2 where on: the series, no libm
    return ca.if_else(on, ca.vertcat(dt, c_x, -ca.expm1(-2 * x), 1), ca.DM([1, 1, 1, 0]))


def start_mean_coefficients(coefficients, starting, averaged, count):
    """The low-pass's coefficients, but [1, count / (averaged + count), 1, 0] for the first tau_acc s after a
    (re)start (`starting`; `averaged` valid samples so far, `count` in the interval's mean, the rate v held at 0):
    lowpass_step is then the running mean of the valid samples, y' = (averaged y + count a) / (averaged + count).
    VQF's low-passes start the same way: one sample read during a bump or a vibration is no tilt to hold for tau_acc."""
    return ca.if_else(starting, ca.vertcat(1, count / ca.fmax(averaged + count, 1), 1, 0), coefficients)


def lowpass_step(y, v, acc, weight, coefficients):
    """(y, v) after one step of the low-pass: v' = v + c_x (a - y) - c_v v, y' = y + c_y v'. weight 0 (no valid
    input) takes the input as the filter's own output: no new information, no select."""
    c_y, c_x, c_v = coefficients[0], coefficients[1], coefficients[2]
    v_next = v + (weight * c_x) * (acc - y) - c_v * v
    return y + c_y * v_next, v_next


def lowpass_ahead(y, v, c_rate, lead):
    """The low-passed acc extrapolated lead [s] ahead along its rate: y + lead c_rate v. The
    corrections hold for an interval T; aimed at its middle (lead T / 2) they do not lag the
    low-pass by T / 2 on average."""
    return y + (lead * c_rate) * v


def interval_means(rotation_sum, acc_sum, acc_count, bias, interval):
    """(rate, acc, acc_valid): the means over a correction interval of `interval` s of the
    step rotation vectors (plus the bias, constant over the interval) and of the valid accelerometer
    samples (in the frame they were summed in); acc_valid 0 (and acc 0) if the interval had none."""
    return rotation_sum / interval + bias, acc_sum / ca.fmax(acc_count, 1), acc_count > 0


def ramp_lag(interval, k):
    """How far a first-order low-pass of factor k per interval [s] lags a ramp, in s: interval (1 - k) / k
    (tau - interval / 2 for small intervals; huge, not inf, for k = 0)."""
    return interval * (1 - k) / ca.fmax(k, 1e-30)


def rest_detector(gyr_lp, acc_lp, acc_drift, rest_time, gyr, acc, interval, k_rest, rest_gyr_th, rest_acc_th,
                  drift_th, bias_clip):
    """(gyr_lp, acc_lp, acc_drift, rest_time): the sensor is still when gyro and accelerometer stay within
    rest_gyr_th [rad/s] and rest_acc_th [m/s^2] of their low-passed values, the accelerometer's deviation from
    its low-pass, low-passed again (acc_drift: a turn of the accelerometer's direction at a constant rate shows
    as its rate times the low-pass's lag), stays within drift_th [m/s^2], and each component of the low-passed rate is
    within the bias clip (a rate no bias estimate can explain is a rotation); rest_time counts how long it has been still. The gyroscope cannot tell a rotation at a constant
    rate from a bias; the drift test does for a horizontal axis, about the vertical nothing here can."""
    gyr_lp = low_passed(gyr_lp, gyr, k_rest)
    acc_lp = low_passed(acc_lp, acc, k_rest)
    gyr_dev, acc_dev = gyr - gyr_lp, acc - acc_lp
    acc_drift = low_passed(acc_drift, acc_dev, k_rest)
    still = ((ca.dot(gyr_dev, gyr_dev) < rest_gyr_th**2) * (ca.dot(acc_dev, acc_dev) < rest_acc_th**2)
             * (ca.dot(acc_drift, acc_drift) < drift_th**2)
             * (ca.fmax(ca.fabs(gyr_lp[0]), ca.fmax(ca.fabs(gyr_lp[1]), ca.fabs(gyr_lp[2]))) <= bias_clip))
    return gyr_lp, acc_lp, acc_drift, still * (rest_time + interval)


def accel_accepted(acc, g, acc_valid, acc_rejection):
    """1 where the sample is valid and | |a| - g | < acc_rejection g (no square root), else 0."""
    n2 = ca.dot(acc, acc)
    return acc_valid * (n2 > (ca.fmax(1 - acc_rejection, 0) * g) ** 2) * (n2 < ((1 + acc_rejection) * g) ** 2)


def accel_rotation_error(up_hat, acc, g):
    """(12) as a rotation vector in body axes: a/g x c3, the turn that would bring c3 onto a/g."""
    return ca.cross(up_column_from_accel(acc, g), up_hat)


def bias_measurement_lowpassed(M, M_rate, L, L_rate, bias, rotation, coefficients):
    """(M, M_rate, L, L_rate) after a correction interval: the accelerometer's low-pass at the interval's rate, in
    the gyro-propagated frame (the state carried into the body frame by the interval's rotation), of the identity
    and of the bias estimate. A constant body-frame rate error e turns the low-passed acc, and so the
    accelerometer stage's correction, at the rate M e, not e: the body turned while the low-pass averaged (VQF's
    LP(R) and LP(R b), here in body axes)."""
    M, M_rate = lowpass_step(rotation @ M, rotation @ M_rate, ca.SX.eye(3), 1, coefficients)
    L, L_rate = lowpass_step(rotation @ L, rotation @ L_rate, bias, 1, coefficients)
    return M, M_rate, L, L_rate


def bias_rate_error(correction, interval, up, M, L, bias):
    """(error, H): the gyro bias as the accelerometer stage sees it over an interval [s]: the stage's turn
    `correction` (rad, body axes) as a rate, -correction / T, plus the low-passed bias, both horizontal (P_h =
    I - u u^T: a turn about up moves no accelerometer), against its model H b, H = P_h M. error = y - H bias."""
    horizontal = ca.SX.eye(3) - up @ up.T
    H = horizontal @ M
    return -correction / interval + horizontal @ L - H @ bias, H


def bias_covariance_grown(covariance, growth, variance_max):
    """The bias covariance after an interval without information: each variance grown by `growth` while below
    variance_max (the initial one): an unobserved bias is forgotten, but never beyond the prior."""
    grown = [ca.if_else(covariance[k] < variance_max, covariance[k] + growth, covariance[k]) for k in range(3)]
    return ca.vertcat(*grown, covariance[3:6])


def bias_kalman_updated(bias, covariance, error, H, noise_variance, weight, bias_clip):
    """(bias, covariance) after the Kalman measurement update y = H b + noise (variance noise_variance per
    component) with the innovation `error` clipped to +-bias_clip; weight 0: no update. The bias stays within
    +-bias_clip (0: no bias estimation). The covariance is [P11 P22 P33 P12 P13 P23] in (rad/s)^2. The gain
    P H^T (H P H^T + R I)^-1 is taken as (P H^T / R) (H P H^T / R + I)^-1, whose determinant is at least 1: the
    innovation covariance's own, about R^3 ~ 1e-16 (rad/s)^6, would be near the inverse's guard of a zero
    determinant, and in single precision its square below the smallest normal number."""
    P = symmetric_matrix(covariance)
    PHt = P @ H.T
    scale = 1 / noise_variance
    K = (weight * scale * PHt) @ inverse_of_symmetric(scale * (H @ PHt) + ca.SX.eye(3))
    return clipped(bias + K @ clipped(error, bias_clip), bias_clip), symmetric_entries(P - K @ PHt.T)
