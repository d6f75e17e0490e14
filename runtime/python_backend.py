"""Backend "python": the C runtime (runtime/c/sepahrs.c) line for line, over the generated NumPy kernels.

Every function mirrors the C function of the same name (for a C function that fills an
array: the name of what it returns) with the same arithmetic in the same order, so both
backends take the same decisions (bit-identical for the input checks) and agree on the
attitude to rounding. See sepahrs.h for the rules.
"""
import math

import numpy as np

from sepahrs.generated.python import sepahrs_kernels as K

from .params import SCHEMES
from .status import Status

# Below this squared norm a vector counts as zero (the kernels' TINY_SQUARED_NORM).
TINY_SQUARED_NORM = 1e-24
# Accepted deviation of a kernel result's squared norm from ATTITUDE_SQUARED_NORM.
ATTITUDE_NORM_TOLERANCE = 0.25
MAG_UNUSABLE = Status.MAG_MISSING | Status.MAG_REJECTED

# The inputs of the update kernels in their argument order; each kernel takes a subset, in this order.
IN_ATTITUDE, IN_GYR, IN_ACC, IN_MAG, IN_DT, IN_GAIN_ACC, IN_GAIN_MAG, IN_GRAVITY, IN_H, IN_Z = range(10)
PREDICT_INPUTS = (IN_ATTITUDE, IN_GYR, IN_DT)
UPDATE_6D_INPUTS = (IN_ATTITUDE, IN_GYR, IN_ACC, IN_DT, IN_GAIN_ACC, IN_GRAVITY)
UPDATE_9D_INPUTS = tuple(range(10))

# The per-sample steps: prediction, 6D update, then the 9D update of each scheme in SCHEMES order.
STEP_PREDICT, STEP_6D, STEP_9D = 0, 1, 2
STEP_INPUTS = (PREDICT_INPUTS, UPDATE_6D_INPUTS) + (UPDATE_9D_INPUTS,) * len(SCHEMES)
STEP_KERNELS = {
    "dcm": (K.sepahrs_predict_dcm, K.sepahrs_update_dcm_6d, K.sepahrs_update_dcm_unseparated,
            K.sepahrs_update_dcm_columns, K.sepahrs_update_dcm_orthogonal),
    "quaternion": (K.sepahrs_predict_quaternion, K.sepahrs_update_quaternion_6d,
                   K.sepahrs_update_quaternion_unseparated, None, K.sepahrs_update_quaternion_orthogonal),
}
# [from]: the kernel converting an attitude of that form into the other form.
CONVERSIONS = {"dcm": K.sepahrs_quaternion_from_dcm, "quaternion": K.sepahrs_dcm_from_quaternion}
# Stored entries of each form, and their squared norm (3 for an orthonormal DCM, 1 for a unit quaternion).
ATTITUDE_SIZE = {"dcm": 9, "quaternion": 4}
ATTITUDE_SQUARED_NORM = {"dcm": 3.0, "quaternion": 1.0}


def is_finite_vector(v):
    return all(math.isfinite(x) for x in v)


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
    """Finite and of the form's squared norm: NaN, inf and columns collapsed by overflow fail."""
    return abs(dot(x, x) - ATTITUDE_SQUARED_NORM[form]) <= ATTITUDE_NORM_TOLERANCE


def converted(x, from_form, to_form):
    """The attitude x of form `from_form` written in form `to_form`."""
    return list(x) if from_form == to_form else flat(CONVERSIONS[from_form](x))


def identity(form):
    return [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0] if form == "dcm" else [1.0, 0.0, 0.0, 0.0]


def is_timing_valid(dt, dt_max):
    return dt > 0 and dt <= dt_max and math.isfinite(dt)


def clipped_rate(gyr, limit):
    """(gyr clipped to +-limit, GYR_SATURATED if a component was beyond)."""
    rate = [limit if w > limit else (-limit if w < -limit else w) for w in gyr]
    return rate, (Status.GYR_SATURATED if rate != list(gyr) else Status.OK)


def acc_assessment(p, acc):
    """Finite, neither zero nor overflowing |a|^2, and |a| within acc_rejection of g (relative)."""
    if not is_finite_vector(acc):
        return Status.ACC_REJECTED
    squared_norm = dot(acc, acc)
    if (not squared_norm > TINY_SQUARED_NORM or not math.isfinite(squared_norm)
            or not abs(math.sqrt(squared_norm) / p.g - 1.0) <= p.acc_rejection):
        return Status.ACC_REJECTED
    return Status.OK


def is_mag_informative(p, acc, mag):
    """The sine of the angle between mag and acc above mag_min_horizontal: |a x m|^2 > s^2 |a|^2 |m|^2."""
    normal = cross(acc, mag)
    return dot(normal, normal) > p.mag_min_horizontal * p.mag_min_horizontal * dot(acc, acc) * dot(mag, mag)


def sensor_assessment(p, acc, mag):
    acc_status = acc_assessment(p, acc)
    if mag is None or not is_finite_vector(mag):
        return acc_status | Status.MAG_MISSING
    if acc_status == Status.OK and not is_mag_informative(p, acc, mag):
        return Status.MAG_REJECTED
    return acc_status


def perpendicular_axis(acc):
    """The body axis most perpendicular to acc (the first of equals): a stand-in for north."""
    best = 0
    for i in (1, 2):
        if abs(acc[i]) < abs(acc[best]):
            best = i
    axis = [0.0, 0.0, 0.0]
    axis[best] = 1.0
    return axis


def gain_for(dt, tau):
    return 1.0 - math.exp(-dt / tau)


def scaled_identity(k):
    return [k, 0.0, 0.0, 0.0, k, 0.0, 0.0, 0.0, k]


def chosen_step(scheme, status):
    if status & Status.ACC_REJECTED:
        return STEP_PREDICT
    if status & MAG_UNUSABLE:
        return STEP_6D
    return STEP_9D + SCHEMES.index(scheme)


class PythonBackend:
    """The C sepahrs_state and its functions; `params` already validated."""

    def __init__(self, params):
        self.params = params
        self.attitude = identity(params.attitude)
        self.field_horizontal, self.field_up = params.field if params.field is not None else (0.0, 0.0)
        self.gain_acc = list(params.gain_acc) if params.use_raw_gains else [0.0] * 9
        self.gain_mag = list(params.gain_mag) if params.use_raw_gains else [0.0] * 9
        self.gain_dt = 0.0
        self.initialised = False
        self.heading_aligned = False

    def initialisation_flag(self):
        return Status.OK if self.initialised else Status.NOT_INITIALISED

    def is_heading_pending(self, status):
        """Initialised without a heading so far, and the magnetometer is accepted now."""
        return self.initialised and not self.heading_aligned and not status & (Status.ACC_REJECTED | MAG_UNUSABLE)

    def aligned(self, up, mag):
        """(8)-(9): the attitude from a vector along up (the accelerometer, or the estimated up) and mag
        (None: arbitrary heading), and the field reference if estimated."""
        result = evaluated(K.sepahrs_dcm_from_accel_mag, up, mag if mag is not None else perpendicular_axis(up))
        if result is None or not is_finite_vector(flat(result[1])):
            return Status.SAMPLE_REJECTED
        field = flat(result[1])
        attitude = evaluated(converted, flat(result[0]), "dcm", self.params.attitude)
        if attitude is None or not is_valid_attitude(attitude, self.params.attitude):
            return Status.SAMPLE_REJECTED
        self.attitude = attitude
        if mag is not None and self.params.field is None:
            self.field_horizontal, self.field_up = field
        self.initialised = True
        self.heading_aligned = mag is not None
        return Status.OK

    def heading_aligned_about_up(self, mag):
        """The heading by (8)-(9) about the estimated up: the tilt is kept."""
        return self.aligned(self.dcm()[:, 2].tolist(), mag)

    def refresh_gains(self, dt):
        """K = k I, k = 1 - exp(-dt / tau), recomputed only when dt changes."""
        if self.params.use_raw_gains or dt == self.gain_dt:
            return
        self.gain_acc = scaled_identity(gain_for(dt, self.params.tau_acc))
        self.gain_mag = scaled_identity(gain_for(dt, self.params.tau_mag))
        self.gain_dt = dt

    def stepped(self, step, rate, acc, mag, dt):
        """One kernel step; the state keeps its attitude if the result is not a valid attitude."""
        self.refresh_gains(dt)
        inputs = (self.attitude, rate, acc, mag, dt, self.gain_acc, self.gain_mag, self.params.g,
                  self.field_horizontal, self.field_up)
        kernel = STEP_KERNELS[self.params.attitude][step]
        result = evaluated(kernel, *(inputs[i] for i in STEP_INPUTS[step]))
        following = None if result is None else flat(result)
        if following is None or not is_valid_attitude(following, self.params.attitude):
            return Status.SAMPLE_REJECTED
        self.attitude = following
        return Status.OK

    def update(self, gyr, acc, mag, dt):
        """One sample (lists of 3 floats, mag None if missing, dt float s) -> int status."""
        if not is_timing_valid(dt, self.params.dt_max) or not is_finite_vector(gyr):
            return int(Status.SAMPLE_REJECTED | self.initialisation_flag())
        rate, status = clipped_rate(gyr, self.params.gyr_saturation)
        status |= sensor_assessment(self.params, acc, mag)
        if not self.initialised:
            if not status & Status.ACC_REJECTED:
                status |= self.aligned(acc, None if status & MAG_UNUSABLE else mag)
        elif self.is_heading_pending(status):
            status |= self.stepped(STEP_6D, rate, acc, mag, dt)
            if not status & Status.SAMPLE_REJECTED:
                status |= self.heading_aligned_about_up(mag)
        else:
            status |= self.stepped(chosen_step(self.params.scheme, status), rate, acc, mag, dt)
        return int(status | self.initialisation_flag())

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

    @property
    def field(self):
        """(H, Z) in use, or None until estimated."""
        known = self.heading_aligned or self.params.field is not None
        return (self.field_horizontal, self.field_up) if known else None

    def snapshot(self):
        return dict(vars(self))

    def restore(self, snapshot):
        vars(self).update(snapshot)
