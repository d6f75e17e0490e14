"""Backend "python": the C runtime (runtime/c/sepahrs.c) line for line, over the generated NumPy kernels.

Every function mirrors the C function of the same name (for a C function that fills an
array: the name of what it returns) with the same arithmetic in the same order, so both
backends take the same decisions (bit-identical for the input checks) and agree on the
state to rounding. See sepahrs.h for the rules.
"""
import math
import sys

import numpy as np

from sepahrs.generated.python import sepahrs_kernels as K

from .status import Status

# Below this squared norm a vector counts as zero (the kernels' TINY_SQUARED_NORM).
TINY_SQUARED_NORM = 1e-24
# Largest deviation of a kernel result from orthonormality: |q.q - 1|, or each entry of C^T C - I
# (rounding gives ~1e-16 in double).
ORTHONORMALITY_TOLERANCE = 1e-12
# A low-pass with tau_acc <= this * dt is off: its discretisation is stable above 1.4 dt.
LOWPASS_MIN_TAU_PER_DT = 2.0
# Largest step angle |rate - bias| dt [rad]: the kernels' series (SERIES_MAX_ANGLE in derive/numerics.py).
MAX_STEP_ANGLE = 1.0
# Below 1 by far more than the rounding of a step angle's bound.
STEP_MARGIN = 0.99
# The largest finite float.
REAL_MAX = sys.float_info.max
# The Status flags as plain ints (IntFlag arithmetic is slow in the per-sample loop).
OK, ACC_REJECTED, MAG_REJECTED, MAG_MISSING, GYR_SATURATED, SAMPLE_REJECTED, NOT_INITIALISED, MAG_DISTURBED, AT_REST = (
    int(Status[name]) for name in ("OK", "ACC_REJECTED", "MAG_REJECTED", "MAG_MISSING", "GYR_SATURATED",
                                   "SAMPLE_REJECTED", "NOT_INITIALISED", "MAG_DISTURBED", "AT_REST"))
MAG_UNUSABLE = MAG_MISSING | MAG_REJECTED

MONITOR, TUNING, FLAGS = K.LAYOUTS["monitor"], K.LAYOUTS["tuning"], K.LAYOUTS["flags"]
MONITOR_SIZE = sum(size for _, size in MONITOR.values())
TUNING_SIZE = sum(size for _, size in TUNING.values())

# [attitude form][scheme]; None: the scheme does not exist for the form.
CORRECTION_KERNELS = {
    "dcm": {"unseparated": K.sepahrs_filter_correct_dcm_unseparated, "columns": K.sepahrs_filter_correct_dcm_columns,
            "orthogonal": K.sepahrs_filter_correct_dcm_orthogonal},
    "quaternion": {"unseparated": K.sepahrs_filter_correct_quaternion_unseparated, "columns": None,
                   "orthogonal": K.sepahrs_filter_correct_quaternion_orthogonal},
}
# [attitude form][carrying the latest magnetometer sample].
PREDICTION_KERNELS = {
    "dcm": {False: K.sepahrs_filter_predict_dcm, True: K.sepahrs_filter_predict_dcm_carrying_mag},
    "quaternion": {False: K.sepahrs_filter_predict_quaternion, True: K.sepahrs_filter_predict_quaternion_carrying_mag},
}
SAMPLE_MEMORY = K.LAYOUTS["sample_memory"]
SAMPLE_MEMORY_SIZE = sum(size for _, size in SAMPLE_MEMORY.values())
LOWPASS = SAMPLE_MEMORY["acc_lowpass"]
INTERVAL_SUMS = SAMPLE_MEMORY["interval_sums"]
# [from]: the kernel converting an attitude of that form into the other form.
CONVERSIONS = {"dcm": K.sepahrs_quaternion_from_dcm, "quaternion": K.sepahrs_dcm_from_quaternion}
# Stored entries of each form.
ATTITUDE_SIZE = {"dcm": 9, "quaternion": 4}
# Passed for an invalid accelerometer or magnetometer (the kernels need finite inputs).
ZERO_VECTOR = [0.0, 0.0, 0.0]


def is_finite_vector(v):
    return all(map(math.isfinite, v))


def is_finite_sum(v):
    """The sum of v is finite: no NaN or inf in v, and no overflow of the sum (a cheap check of a kernel result)."""
    total = 0.0
    for x in v:
        total += x
    return math.isfinite(total)


def dot(a, b):
    total = 0.0
    for x, y in zip(a, b):
        total += x * y
    return total


def cross(a, b):
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


def flat(array):
    """A kernel output as a list of floats, column-major."""
    return np.asarray(array).reshape(-1, order="F").tolist()


def evaluated(kernel, *args):
    """kernel(*args), or None where Python's maths raises (cos(inf), x / 0.0, ...) and C would give inf or NaN."""
    try:
        return kernel(*args)
    except (ArithmeticError, ValueError):
        return None


def is_valid_attitude(x, form):
    """Orthonormal to rounding (NaN and inf fail): a unit quaternion, or C^T C = I entry by entry."""
    if form == "quaternion":
        return abs(dot(x, x) - 1.0) <= ORTHONORMALITY_TOLERANCE
    return all(abs(dot(x[3 * i:3 * i + 3], x[3 * j:3 * j + 3]) - (i == j)) <= ORTHONORMALITY_TOLERANCE
               for i in range(3) for j in range(i, 3))


def converted(x, from_form, to_form):
    """The attitude x of form `from_form` written in form `to_form`."""
    return list(x) if from_form == to_form else flat(CONVERSIONS[from_form](x))


def identity(form):
    return [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0] if form == "dcm" else [1.0, 0.0, 0.0, 0.0]


def put(vector, layout, part, values):
    """vector[part of layout] = values."""
    offset, size = layout[part]
    vector[offset:offset + size] = values


def part(vector, layout, name):
    offset, size = layout[name]
    return vector[offset:offset + size]


def gain_for(dt, tau):
    return 1.0 - math.exp(-dt / tau)


def accel_lowpass_coefficients(tau, dt):
    """[c_y c_x c_v c_rate] of the accelerometer low-pass: the generated one, or [1 1 1 0] (the sample passed
    through, no rate) when tau_acc = 0 or tau_acc <= LOWPASS_MIN_TAU_PER_DT dt."""
    if not tau > LOWPASS_MIN_TAU_PER_DT * dt:
        return [1.0, 1.0, 1.0, 0.0]
    return flat(K.sepahrs_accel_lowpass_coefficients(tau, dt))


def dip_sine(threshold):
    """The sine of the dip threshold; inf (no dip check) from pi/2 on, where the sine would decrease."""
    return flat(K.sepahrs_sine(threshold))[0] if threshold < math.pi / 2 else math.inf


def sample_tuning(p, dt):
    """The low-pass coefficients of the tuning for a sample of dt (the C refresh_sample_tuning)."""
    return accel_lowpass_coefficients(p.tau_acc, dt)


def correction_tuning(p, dt):
    """{part: values} of the rest of the tuning for a correction interval of dt (the C refresh_correction_tuning)."""
    off = math.inf
    k_acc = p.gain_acc if p.use_raw_gains else gain_for(dt, p.tau_acc_stage)
    return {
        "k_acc": [k_acc],
        "k_mag": [p.gain_mag if p.use_raw_gains else gain_for(dt, p.tau_mag)],
        "gravity": [p.g],
        "k_rest": [gain_for(dt, p.tau_rest)],
        "rest_gyr_th": [p.rest_gyr_th],
        "rest_acc_th": [p.rest_acc_th],
        "rest_min_time": [p.rest_min_time],
        "k_rest_bias": [gain_for(dt, p.tau_rest_bias)],
        "k_bias": [k_acc / p.tau_bias],
        "bias_clip": [p.bias_clip],
        "acc_rejection": [p.acc_rejection],
        "k_field_reference": [gain_for(dt, p.tau_field_reference)],
        "mag_norm_th": [p.mag_norm_th if p.mag_rejection else off],
        "mag_sin_dip_th": [dip_sine(p.mag_dip_th) if p.mag_rejection else off],
        "new_field_time": [p.new_field_time],
        "max_rejection_time": [p.max_rejection_time],
        "long_rejection_weight": [p.long_rejection_weight],
    }


def tuning_for(p, dt):
    """The whole tuning vector for samples of dt corrected on every sample (correction_period 0)."""
    tuning = [0.0] * TUNING_SIZE
    put(tuning, TUNING, "acc_lowpass", sample_tuning(p, dt))
    for name, value in correction_tuning(p, dt).items():
        put(tuning, TUNING, name, value)
    return tuning


def finite_bound(x):
    """x, or the largest finite value for x = +inf: a bound that neither inf nor NaN passes."""
    return x if x < REAL_MAX else REAL_MAX


def is_timing_valid(dt, dt_max):
    return dt > 0 and dt <= finite_bound(dt_max)


def may_step_exceed(p, dt):
    """Whether a step of dt can exceed MAX_STEP_ANGLE: |rate - bias| <= sqrt(3) (gyr_saturation + bias_clip)."""
    return not math.sqrt(3.0) * (p.gyr_saturation + p.bias_clip) * dt <= STEP_MARGIN * MAX_STEP_ANGLE


def clipped_rate(gyr, limit, bias, dt, step_may_exceed):
    """(rate, status): SAMPLE_REJECTED for a gyr that is not finite; else gyr clipped to +-limit, then, if the
    kernel's step angle |rate - bias| dt can and does exceed MAX_STEP_ANGLE, rate - bias scaled down to it;
    GYR_SATURATED if either changed it."""
    rate, status = list(gyr), OK
    if not is_bounded_vector(gyr, finite_bound(limit)):
        if not is_finite_vector(gyr):
            return rate, SAMPLE_REJECTED
        rate = [limit if w > limit else (-limit if w < -limit else w) for w in gyr]
        status = GYR_SATURATED
    if not step_may_exceed:
        return rate, status
    step = [(w - b) * dt for w, b in zip(rate, bias)]
    step_sq = dot(step, step)
    if step_sq > MAX_STEP_ANGLE * MAX_STEP_ANGLE:
        scale = MAX_STEP_ANGLE / math.sqrt(step_sq)
        rate = [b + (w - b) * scale for w, b in zip(rate, bias)]
        status = GYR_SATURATED
    return rate, status


def is_bounded_vector(v, bound):
    """Every |v_i| <= bound (NaN fails)."""
    return all(abs(x) <= bound for x in v)


def acc_assessment(p, acc):
    """Components within +-acc_max (NaN fails), and |a|^2 neither zero nor overflowing (the kernel gates |a|
    against g)."""
    if not is_bounded_vector(acc, p.acc_max):
        return ACC_REJECTED
    squared_norm = dot(acc, acc)
    return OK if squared_norm > TINY_SQUARED_NORM and math.isfinite(squared_norm) else ACC_REJECTED


def is_mag_informative(p, up, mag):
    """|m|^2 above zero (TINY_SQUARED_NORM), and the sine of the angle between mag and up above
    mag_min_horizontal: |u x m|^2 > s^2 |u|^2 |m|^2."""
    normal, squared_norm = cross(up, mag), dot(mag, mag)
    return (squared_norm > TINY_SQUARED_NORM
            and dot(normal, normal) > p.mag_min_horizontal * p.mag_min_horizontal * dot(up, up) * squared_norm)


def perpendicular_axis(acc):
    """The body axis most perpendicular to acc (the first of equals): a stand-in for north."""
    best = 0
    for i in (1, 2):
        if abs(acc[i]) < abs(acc[best]):
            best = i
    axis = [0.0, 0.0, 0.0]
    axis[best] = 1.0
    return axis


def aligned_dcm(up, across):
    """(8)-(9): (DCM, field [H, Z]) from a vector along up and one with a horizontal part, or None."""
    result = evaluated(K.sepahrs_dcm_from_accel_mag, up, across)
    if result is None or not is_finite_vector(flat(result[1])):
        return None
    return flat(result[0]), flat(result[1])


def kernel_status(flags):
    """The status flags of the kernel's flags vector."""
    return ((ACC_REJECTED if part(flags, FLAGS, "acc_weight")[0] == 0 else OK)
            | (MAG_DISTURBED if part(flags, FLAGS, "disturbed")[0] != 0 else OK)
            | (AT_REST if part(flags, FLAGS, "at_rest")[0] != 0 else OK))


class PythonBackend:
    """The C sepahrs_state and its functions; `params` already validated."""

    def __init__(self, params):
        self.params = params
        self.attitude = identity(params.attitude)
        self.bias = [0.0, 0.0, 0.0]
        self.monitor = [0.0] * MONITOR_SIZE
        self.tuning = [0.0] * TUNING_SIZE
        self.tuning_dt = 0.0
        self.step_may_exceed = True
        self.tuning_interval = 0.0
        self.interval_time = 0.0
        self.mag_latest = [0.0, 0.0, 0.0]
        self.has_mag_latest = False
        self.correction_status = OK
        self.initialised = False
        self.heading_aligned = False
        if params.field is not None:
            self.set_field_reference(list(params.field))

    def set_field_reference(self, field):
        """The field monitor restarted on the reference [H, Z]: reference = candidate = field, timers 0."""
        put(self.monitor, MONITOR, "field_reference", field)
        put(self.monitor, MONITOR, "field_candidate", field)
        put(self.monitor, MONITOR, "candidate_time", [0.0])
        put(self.monitor, MONITOR, "disturbed_time", [0.0])

    def refresh_sample_tuning(self, dt):
        """The low-pass coefficients of the tuning for a sample of dt, and whether a step of dt can exceed
        MAX_STEP_ANGLE; recomputed only when dt changes."""
        if dt == self.tuning_dt:
            return
        put(self.tuning, TUNING, "acc_lowpass", sample_tuning(self.params, dt))
        self.step_may_exceed = may_step_exceed(self.params, dt)
        self.tuning_dt = dt

    def refresh_correction_tuning(self, dt):
        """The rest of the tuning, for a correction interval of dt, recomputed only when the interval changes."""
        if dt == self.tuning_interval:
            return
        for name, value in correction_tuning(self.params, dt).items():
            put(self.tuning, TUNING, name, value)
        self.tuning_interval = dt

    def initialisation_flag(self):
        return OK if self.initialised else NOT_INITIALISED

    def estimated_up(self):
        """The estimated up vector, column 3 of the DCM."""
        return converted(self.attitude, self.params.attitude, "dcm")[6:9]

    def mag_assessment(self, acc_status, acc, mag):
        """Missing, or for an alignment checked against the up vector: before the first one the accelerometer
        (if accepted; otherwise the magnetometer is unused), while the heading is pending the estimated one.
        Once the heading is aligned the corrections check the interval's latest sample (corrected)."""
        if mag is None or not is_finite_vector(mag):
            return MAG_MISSING
        if self.heading_aligned:
            return OK
        up = self.estimated_up() if self.initialised else (None if acc_status else acc)
        return MAG_REJECTED if up is not None and not is_mag_informative(self.params, up, mag) else OK

    def set_attitude(self, dcm):
        """The attitude set from a DCM in the state's form, if valid."""
        attitude = evaluated(converted, dcm, "dcm", self.params.attitude)
        if attitude is None or not is_valid_attitude(attitude, self.params.attitude):
            return SAMPLE_REJECTED
        self.attitude = attitude
        return OK

    def set_heading_aligned(self, field):
        """After an alignment with mag: the heading is known, and the field monitor starts on its
        reference (the sample's field if estimated, else the given one)."""
        self.set_field_reference(field if self.params.field is None else list(self.params.field))
        self.heading_aligned = True

    def clear_interval_sums(self):
        """An empty correction interval: its sums 0."""
        put(self.monitor, MONITOR, "interval_sums", [0.0] * INTERVAL_SUMS[1])

    def start_filter(self, rate, acc):
        """The filter at rest on the first sample: low-pass output = acc and its rate 0, an empty interval, rest
        detector on (rate, acc); the bias is 0 from __init__."""
        put(self.monitor, MONITOR, "acc_lowpass", list(acc) + [0.0, 0.0, 0.0])
        self.clear_interval_sums()
        put(self.monitor, MONITOR, "gyr_lp", rate)
        put(self.monitor, MONITOR, "acc_lp", acc)
        put(self.monitor, MONITOR, "rest_time", [0.0])

    def started(self, rate, acc, mag):
        """The first alignment by (8)-(9) from acc and mag (None: arbitrary heading), and the filter started."""
        alignment = aligned_dcm(acc, mag if mag is not None else perpendicular_axis(acc))
        if alignment is None or self.set_attitude(alignment[0]) != OK:
            return SAMPLE_REJECTED
        self.start_filter(rate, acc)
        if mag is not None:
            self.set_heading_aligned(alignment[1])
        self.initialised = True
        return OK

    def heading_aligned_about_up(self, mag):
        """The heading by (8)-(9) about the estimated up, whose column is kept bit for bit (the tilt is kept); the
        magnetometer is checked again against this up (the sample's step has moved it). MAG_REJECTED (also when
        the alignment gives no valid attitude) leaves the heading pending; the sample's filter step stays."""
        up = self.estimated_up()
        alignment = aligned_dcm(up, mag) if is_mag_informative(self.params, up, mag) else None
        if alignment is None:
            return MAG_REJECTED
        dcm, field = alignment
        if self.set_attitude(dcm[0:6] + up) != OK:
            return MAG_REJECTED
        self.set_heading_aligned(field)
        return OK

    def is_heading_pending(self, status):
        """Initialised without a heading so far, and the magnetometer is accepted now."""
        return self.initialised and not self.heading_aligned and not status & MAG_UNUSABLE

    def predicted(self, rate, acc, mag, dt):
        """The prediction of one sample with acc (None: invalid, passed as zeros); the latest magnetometer sample
        is mag if given, else the one carried into this sample's frame. False (state unchanged) if the low-pass
        is not finite (the other results are finite by construction, see the C predicted)."""
        form = self.params.attitude
        carrying = mag is None and self.has_mag_latest
        args = [self.attitude, self.bias, self.monitor[0:SAMPLE_MEMORY_SIZE], rate,
                acc if acc is not None else ZERO_VECTOR, float(acc is not None), dt, self.tuning]
        result = evaluated(PREDICTION_KERNELS[form][carrying], *(args + [self.mag_latest] if carrying else args))
        if result is None:
            return False
        result = [flat(r) for r in result]
        offset, size = LOWPASS
        if not is_finite_vector(result[1][offset:offset + size]):
            return False
        self.attitude = result[0]
        self.monitor[0:SAMPLE_MEMORY_SIZE] = result[1]
        if mag is not None:
            self.mag_latest = list(mag)
            self.has_mag_latest = True
        elif carrying:
            self.mag_latest = result[2]
        return True

    def corrected(self):
        """The corrections of the interval that ends with this sample, with its latest magnetometer sample if
        informative against the predicted up (else MAG_REJECTED); the attitude is kept predicted if the result is
        not a valid state. Starts the next interval."""
        form = self.params.attitude
        mag_rejected = self.has_mag_latest and not is_mag_informative(self.params, self.estimated_up(),
                                                                       self.mag_latest)
        mag_valid = self.has_mag_latest and not mag_rejected
        interval = self.interval_time
        self.refresh_correction_tuning(interval)
        self.interval_time, self.has_mag_latest = 0.0, False
        result = evaluated(CORRECTION_KERNELS[form][self.params.scheme], self.attitude, self.bias, self.monitor,
                           self.mag_latest if mag_valid else ZERO_VECTOR, float(mag_valid), interval, self.tuning)
        if result is not None:
            attitude, bias, monitor, flags = (flat(r) for r in result)
        if result is None or not (is_valid_attitude(attitude, form) and is_finite_sum(bias)
                                  and is_finite_sum(monitor)):
            self.clear_interval_sums()
            return SAMPLE_REJECTED
        self.attitude, self.bias, self.monitor = attitude, bias, monitor
        self.correction_status = kernel_status(flags) | (MAG_REJECTED if mag_rejected else OK)
        return self.correction_status

    def filtered(self, rate, acc, mag, dt):
        """One sample through the filter: the prediction, then the corrections if the interval is complete."""
        if not self.predicted(rate, acc, mag, dt):
            return SAMPLE_REJECTED
        self.interval_time += dt
        return self.correction_status if self.interval_time < self.params.correction_period else self.corrected()

    def update(self, gyr, acc, mag, dt):
        """One sample (lists of 3 floats, mag None if missing, dt float s) -> int status."""
        if not is_timing_valid(dt, self.params.dt_max):
            return SAMPLE_REJECTED | self.initialisation_flag()
        self.refresh_sample_tuning(dt)
        rate, status = clipped_rate(gyr, self.params.gyr_saturation, self.bias, dt, self.step_may_exceed)
        if status & SAMPLE_REJECTED:
            return status | self.initialisation_flag()
        status |= acc_assessment(self.params, acc)
        status |= self.mag_assessment(status & ACC_REJECTED, acc, mag)
        acc_used = None if status & ACC_REJECTED else acc
        mag_used = None if status & MAG_UNUSABLE else mag
        if not self.initialised:
            if acc_used is not None:
                status |= self.started(rate, acc, mag_used)
        else:
            heading_pending = self.is_heading_pending(status)
            status |= self.filtered(rate, acc_used, None if heading_pending else mag_used, dt)
            if heading_pending and not status & SAMPLE_REJECTED:
                status |= self.heading_aligned_about_up(mag)
        return status | self.initialisation_flag()

    def run(self, gyr, acc, mag, dt):
        """N samples (N x 3 arrays, mag None or with NaN rows, dt (N,)) -> (quaternions (N, 4), status (N,))."""
        n = len(gyr)
        quaternions = np.empty((n, 4))
        status = np.empty(n, dtype=np.int64)
        gyr, acc, dt = gyr.tolist(), acc.tolist(), dt.tolist()
        mag = [None] * n if mag is None else mag.tolist()
        for k in range(n):
            status[k] = self.update(gyr[k], acc[k], mag[k], dt[k])
            quaternions[k] = self.quaternion()
        return quaternions, status

    def quaternion(self):
        return np.array(converted(self.attitude, self.params.attitude, "quaternion"))

    def dcm(self):
        return np.array(converted(self.attitude, self.params.attitude, "dcm")).reshape(3, 3, order="F")

    def euler(self):
        return np.asarray(flat(K.sepahrs_euler_from_dcm(self.dcm())))

    def estimated_bias(self):
        return np.array(self.bias)

    def monitor_vector(self):
        return np.array(self.monitor)

    @property
    def field(self):
        """(H, Z), the field monitor's reference, or None until known."""
        known = self.heading_aligned or self.params.field is not None
        return tuple(part(self.monitor, MONITOR, "field_reference")) if known else None

    def snapshot(self):
        return {name: list(value) if isinstance(value, list) else value for name, value in vars(self).items()}

    def restore(self, snapshot):
        vars(self).update(snapshot)
