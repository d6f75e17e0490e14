"""Backend "python": the C runtime's state machine (runtime/c/sepahrs.c), function for function, over the
generated Python kernels. Both take the same decisions from the same generated arithmetic."""
import math

import numpy as np

from sepahrs.generated.python import filter as kernels
from sepahrs.generated.python.model import FILTER_KERNELS, LAYOUTS, SIZES, Status

OK, MAG_MISSING, SAMPLE_REJECTED, NOT_INITIALISED, GYR_SATURATED, RESTARTED = (int(Status[name]) for name in (
    "OK", "MAG_MISSING", "SAMPLE_REJECTED", "NOT_INITIALISED", "GYR_SATURATED", "RESTARTED"))
HEADING_ALIGNED = LAYOUTS["memory"]["heading_aligned"][0]
INTERVAL_END = LAYOUTS["sample_tuning"]["interval_end"][0]
BIAS_INTERVAL = LAYOUTS["memory"]["bias_interval"][0]
BIAS_UPDATE_END = LAYOUTS["correction_tuning"]["bias_update_end"][0]
HEADING_INTERVAL = LAYOUTS["memory"]["heading_interval"][0]
HEADING_UPDATE_END = LAYOUTS["correction_tuning"]["heading_update_end"][0]
ATTITUDE, QUATERNION = LAYOUTS["motion"]["attitude"], LAYOUTS["motion"]["quaternion"]
BIAS, FIELD = LAYOUTS["memory"]["bias"], LAYOUTS["memory"]["field_reference"]
BIAS_COVARIANCE = LAYOUTS["memory"]["bias_covariance"]
HARD_IRON, SOFT_IRON = LAYOUTS["memory"]["hard_iron"], LAYOUTS["memory"]["soft_iron"]
HEADING_OFFSET = LAYOUTS["memory"]["heading_offset"]


def is_finite_vector(v):
    return all(map(math.isfinite, v))


def is_timing_valid(dt, dt_max):
    return dt > 0 and dt <= dt_max and math.isfinite(dt)


# sepahrs.c's SYMMETRY_TOLERANCE: the largest difference of W's lower triangle from its upper one, relative to W's
# largest |entry|.
SYMMETRY_TOLERANCE = 1e-6


def is_symmetric_positive_definite(W):
    """sepahrs.c's is_symmetric_positive_definite, step for step, on the 9 entries of W column-major: finite,
    symmetric to SYMMETRY_TOLERANCE and positive definite by Sylvester's criterion (the leading principal minors
    of W / its largest |entry|, each at most 6: no overflow)."""
    if not is_finite_vector(W):
        return False
    largest = max(map(abs, W))
    if not largest > 0:
        return False
    u = [entry / largest for entry in W]
    if not (abs(u[1] - u[3]) <= SYMMETRY_TOLERANCE and abs(u[2] - u[6]) <= SYMMETRY_TOLERANCE
            and abs(u[5] - u[7]) <= SYMMETRY_TOLERANCE):
        return False
    a, b, c, d, e, f = u[0], u[3], u[6], u[4], u[7], u[8]
    minor2 = a * d - b * b
    minor3 = a * (d * f - e * e) - b * (b * f - e * c) + c * (b * e - d * c)
    return a > 0 and minor2 > 0 and minor3 > 0


def span(where):
    """(start, stop) of a part (offset, size)."""
    offset, size = where
    return offset, offset + size


def part(vector, where):
    offset, size = where
    return vector[offset:offset + size]


class PythonBackend:
    """The C sepahrs_state and its functions; `params` already validated."""

    def __init__(self, params):
        self.params = params
        self.kernels = {role: getattr(kernels, name)
                        for role, name in FILTER_KERNELS[(params.attitude, params.scheme)].items()}
        self.motion, self.memory = self.kernels["reset"](params)
        self.sample_tuning = [0.0] * SIZES["sample_tuning"]
        self.correction_tuning = [0.0] * SIZES["correction_tuning"]
        self.heading_tuning = [0.0] * SIZES["correction_tuning"]
        self.interval_time = 0.0
        self.unobserved_time = 0.0
        self.correction_status = self.heading_status = OK
        self.initialised = False

    def adopted(self, result):
        """The kernel's result, (motion, [memory,] outcome), becomes the estimate if it is a valid state;
        (its status flags, valid)."""
        *state, (status, valid) = result
        if valid:
            self.motion = state[0]
            self.memory = state[1] if len(state) > 1 else self.memory
        return int(status), bool(valid)

    def adopted_memory(self, result):
        """A kernel's memory alone, (memory, outcome), becomes the estimate's if it is a valid state; its status
        flags."""
        memory, (status, valid) = result
        self.memory = memory if valid else self.memory
        return int(status)

    def quaternion_set(self):
        """After a kernel that set the attitude (not by a step): the DCM's quaternion the getters read (the
        quaternion form's kernels set it themselves)."""
        if self.params.attitude == "dcm":
            self.motion[slice(*span(QUATERNION))] = np.ravel(
                kernels.sepahrs_quaternion_from_dcm(part(self.motion, ATTITUDE))).tolist()

    def initialisation_flag(self):
        return OK if self.initialised else NOT_INITIALISED

    def heading_corrected(self):
        """The magnetometer channel, in the forms that run it in a kernel of its own, with the tuning of the time
        since its last run; the flags of a valid run are held until the next."""
        p, interval = self.params, self.memory[HEADING_INTERVAL]
        if self.heading_tuning[0] != interval:
            self.heading_tuning = kernels.sepahrs_filter_correction_tuning(p, interval)
        kernel = self.kernels["correct_heading"]
        status, valid = self.adopted(kernel(p, self.heading_tuning, self.motion, self.memory))
        if valid:
            self.heading_status = status
        return status

    def corrected(self):
        """The corrections of the interval that ends with this sample; on an invalid result the prediction is
        kept and the next interval starts."""
        p = self.params
        if self.correction_tuning[0] != self.interval_time:
            self.correction_tuning = kernels.sepahrs_filter_correction_tuning(p, self.interval_time)
        self.interval_time = 0.0
        before = self.motion
        status, valid = self.adopted(self.kernels["correct"](p, self.correction_tuning, self.motion, self.memory))
        if not valid:
            self.motion = kernels.sepahrs_filter_interval_restarted(self.motion)
            return status
        self.quaternion_set()
        if self.memory[BIAS_INTERVAL] >= self.correction_tuning[BIAS_UPDATE_END]:
            status |= self.adopted_memory(kernels.sepahrs_filter_bias_updated(p, self.correction_tuning, self.memory))
        if p.mag_calibration:  # on the interval just corrected: the motion of before
            status |= self.adopted_memory(self.kernels["calibrate"](p, self.correction_tuning, before, self.memory))
        self.correction_status = status
        due = self.memory[HEADING_INTERVAL] >= self.correction_tuning[HEADING_UPDATE_END]
        if "correct_heading" in self.kernels and due:
            status |= self.heading_corrected()
        return status | self.heading_status

    def heading_aligned(self, sample):
        """The heading's alignment by the sample's magnetometer, about the estimated up."""
        status, valid = self.adopted(self.kernels["align_heading"](self.params, sample, self.motion, self.memory))
        if valid:
            self.quaternion_set()
        return status

    def started(self, sample):
        """The attitude (re)started at the sample (the first, or the first after a gap), then the heading aligned
        if it never was; (status, whether it started)."""
        status, valid = self.adopted(self.kernels["start"](self.params, sample, self.motion, self.memory))
        if not valid:
            return status, False
        self.quaternion_set()
        status |= RESTARTED if self.initialised else OK
        self.initialised = True
        self.unobserved_time = self.interval_time = 0.0
        self.correction_status = self.heading_status = OK
        if self.memory[HEADING_ALIGNED] == 0 and sample[-2]:
            status |= self.heading_aligned(sample)
        return status, True

    def filtered(self, sample):
        """A sample after the first: the prediction, the corrections if the interval is complete, and the
        heading's alignment while it is pending; the time of a rejected or saturated prediction counts toward
        a gap."""
        p, dt, mag_valid = self.params, sample[-1], sample[-2]
        heading_pending = self.memory[HEADING_ALIGNED] == 0
        if self.sample_tuning[0] != dt:
            self.sample_tuning = kernels.sepahrs_filter_sample_tuning(p, dt)
        status, valid = self.adopted(self.kernels["predict"](p, self.sample_tuning, sample, self.motion, self.memory))
        if status & (SAMPLE_REJECTED | GYR_SATURATED):
            self.unobserved_time += dt
        elif self.unobserved_time < p.gap_time:
            self.unobserved_time = 0.0  # a gap stays one until a restart
        if not valid:
            return status
        self.interval_time += dt
        status |= (self.correction_status | self.heading_status if self.interval_time < self.sample_tuning[INTERVAL_END]
                   else self.corrected())
        if heading_pending and mag_valid and not status & SAMPLE_REJECTED:
            status |= self.heading_aligned(sample)
        return status

    def update(self, gyr, acc, mag, dt):
        """One sample (lists of 3 floats, mag None if missing, dt float s) -> int status."""
        if not (is_timing_valid(dt, self.params.dt_max) and is_finite_vector(gyr)):
            if self.initialised and dt > 0 and math.isfinite(dt):
                self.unobserved_time += dt
            return SAMPLE_REJECTED | self.initialisation_flag()
        mag_valid = mag is not None and is_finite_vector(mag)
        sample = list(gyr) + list(acc) + (list(mag) if mag_valid else [0.0, 0.0, 0.0]) + [float(mag_valid), dt]
        status = OK if mag_valid else MAG_MISSING
        if self.initialised and dt >= self.params.gap_time:  # a jump in the timestamps: a gap itself
            self.unobserved_time += dt
        if not self.initialised:
            return status | self.started(sample)[0] | self.initialisation_flag()
        if self.unobserved_time >= self.params.gap_time:
            restart, restarted = self.started(sample)
            if restarted:
                return status | restart
            status |= restart
        return status | self.filtered(sample)

    def run(self, gyr, acc, mag, dt, with_6d=False):
        """N samples (N x 3 arrays, mag None or with NaN rows, dt (N,)) -> (quaternions (N, 4), 6D quaternions
        (N, 4) if with_6d and the form keeps a 6D attitude else None, biases (N, 3), status (N,))."""
        n = len(gyr)
        quaternions, biases = np.empty((n, 4)), np.empty((n, 3))
        quaternions_6d = np.empty((n, 4)) if with_6d and self.params.attitude == "heading_offset" else None
        status = np.empty(n, dtype=np.int64)
        gyr, acc, dt = gyr.tolist(), acc.tolist(), dt.tolist()
        mag = [None] * n if mag is None else mag.tolist()
        for k in range(n):
            status[k] = self.update(gyr[k], acc[k], mag[k], dt[k])
            quaternions[k] = self.quaternion()
            if quaternions_6d is not None:
                quaternions_6d[k] = self.quaternion_6d()
            biases[k] = self.estimated_bias()
        return quaternions, quaternions_6d, biases, status

    @classmethod
    def smooth(cls, params, gyr, acc, mag, dt):
        """sepahrs_smooth, step for step: the offline estimate of N samples (as run's) -> (quaternions (N, 4),
        6D quaternions (N, 4), biases (N, 3), the forward pass's status (N,))."""
        n = len(gyr)
        gyr, acc, dt = gyr.tolist(), acc.tolist(), dt.tolist()
        mag = [None] * n if mag is None else mag.tolist()
        forward = cls(params)
        status = np.empty(n, dtype=np.int64)
        quaternions_forward, biases_forward, covariances_forward = [None] * n, [None] * n, [None] * n
        for k in range(n):
            status[k] = forward.update(gyr[k], acc[k], mag[k], dt[k])
            quaternions_forward[k] = part(forward.motion, QUATERNION)
            biases_forward[k], covariances_forward[k] = part(forward.memory, BIAS), part(forward.memory, BIAS_COVARIANCE)
        backward, biases = cls(params), np.empty((n, 3))
        for k in reversed(range(n)):
            backward.update([-rate for rate in gyr[k]], acc[k], mag[k], backward_dt(dt, k))
            biases[k] = np.ravel(kernels.sepahrs_smoother_fused_bias(
                biases_forward[k], covariances_forward[k], part(backward.memory, BIAS),
                part(backward.memory, BIAS_COVARIANCE)))
        quaternions_strapdown, acc_lowpassed, weights = strapdown(params, gyr, acc, dt, biases)
        zero_phase_lowpass(params, dt, acc_lowpassed, weights)
        quaternions, quaternions_6d = np.empty((n, 4)), np.empty((n, 4))
        correction = [1.0, 0.0, 0.0, 0.0]
        for k in range(n):
            correction, q_6d = kernels.sepahrs_smoother_tilt_corrected(correction, quaternions_strapdown[k],
                                                                       acc_lowpassed[k])
            q_9d = kernels.sepahrs_smoother_heading_kept(quaternions_forward[k], q_6d)
            quaternions[k], quaternions_6d[k] = forward.in_frame(np.ravel(q_9d)), forward.in_frame(np.ravel(q_6d))
        return quaternions, quaternions_6d, biases, status

    def in_frame(self, quaternion):
        """A quaternion body -> ENU given in the params' frame."""
        if self.params.frame == "enu":
            return np.array(quaternion)
        return np.ravel(getattr(kernels, f"sepahrs_quaternion_in_{self.params.frame}")(quaternion))

    def quaternion(self):
        return self.in_frame(part(self.motion, QUATERNION))

    def quaternion_6d(self):
        """The state's 6D quaternion (the heading-offset form), or None in the forms that keep none."""
        if self.params.attitude != "heading_offset":
            return None
        return self.in_frame(part(self.motion, ATTITUDE)[0:4])

    def dcm_in_enu(self):
        attitude = part(self.motion, ATTITUDE)
        if self.params.attitude == "dcm":
            return np.array(attitude).reshape(3, 3, order="F")
        if self.params.attitude == "heading_offset":  # the 6D attitude turned by the offset: the 6D up exactly
            return np.asarray(kernels.sepahrs_dcm_turned_by(attitude[0:4], part(self.memory, HEADING_OFFSET)))
        return np.asarray(kernels.sepahrs_dcm_from_quaternion(part(self.motion, QUATERNION)))

    def dcm(self):
        if self.params.frame == "enu":
            return self.dcm_in_enu()
        return np.asarray(getattr(kernels, f"sepahrs_dcm_in_{self.params.frame}")(self.dcm_in_enu()))

    def euler(self):
        return np.ravel(kernels.sepahrs_euler_from_dcm(self.dcm_in_enu()))

    def euler_zyx(self):
        return np.ravel(kernels.sepahrs_euler_zyx_from_quaternion(self.quaternion()))

    def estimated_bias(self):
        return np.array(part(self.memory, BIAS))

    def mag_calibration(self):
        """(hard_iron (3,), soft_iron (3, 3), uncertainty, converged)."""
        hard_iron, soft_iron, uncertainty, converged = kernels.sepahrs_filter_mag_calibration(self.params, self.memory)
        return np.ravel(hard_iron), np.asarray(soft_iron), float(uncertainty[0, 0]), bool(converged[0, 0])

    def set_mag_calibration(self, hard_iron, soft_iron):
        """Sets the calibration in use (hard_iron (3,), soft_iron (3, 3)); False (the calibration unchanged) if an
        entry is not finite or W is not symmetric and positive definite (sepahrs_set_mag_calibration's checks)."""
        W = np.asarray(soft_iron, dtype=float)
        entries = [W[0, 0], W[1, 1], W[2, 2], W[0, 1], W[0, 2], W[1, 2]]
        if not (is_finite_vector(hard_iron) and is_symmetric_positive_definite(W.ravel(order="F").tolist())):
            return False
        self.memory[slice(*span(HARD_IRON))] = list(map(float, hard_iron))
        self.memory[slice(*span(SOFT_IRON))] = [float(entry) for entry in entries]
        return True

    def state_vectors(self):
        """(motion, memory) as arrays."""
        return np.array(self.motion), np.array(self.memory)

    @property
    def field(self):
        """(H, Z), the field monitor's reference, or None until known."""
        known = self.memory[HEADING_ALIGNED] != 0 or not self.params.estimate_field
        return tuple(part(self.memory, FIELD)) if known else None

    def snapshot(self):
        return {name: list(value) if isinstance(value, list) else value for name, value in vars(self).items()}

    def restore(self, snapshot):
        vars(self).update(snapshot)


def backward_dt(dt, k):
    """The interval before sample k of the time-reversed recording: the one after it, dt[k + 1] (the last
    sample: its own)."""
    return dt[k + 1] if k + 1 < len(dt) else dt[k]


def strapdown(params, gyr, acc, dt, biases):
    """The gyroscope integrated with the smoothed bias from the identity, a sample with invalid gyroscope or dt
    stepped over -> (quaternions [N lists], the accelerometer in their frame [N lists], its weights [N])."""
    q, quaternions, acc_strapdown, weights = [1.0, 0.0, 0.0, 0.0], [], [], []
    for k in range(len(gyr)):
        if is_timing_valid(dt[k], params.dt_max) and is_finite_vector(gyr[k]):
            q = np.ravel(kernels.sepahrs_smoother_strapdown_step(q, gyr[k], biases[k], dt[k])).tolist()
        quaternions.append(q)
        rotated, weight = kernels.sepahrs_smoother_acc_in_strapdown_frame(params, q, acc[k])
        acc_strapdown.append(np.ravel(rotated).tolist())
        weights.append(float(np.ravel(weight)[0]))
    return quaternions, acc_strapdown, weights


def zero_phase_lowpass(params, dt, acc_strapdown, weights):
    """The accelerometer low-pass run forward, then backward over its output, in place (no lag): from the first
    valid sample's value, at rest; a sample of invalid dt stepped over."""
    first = next((k for k, weight in enumerate(weights) if weight), None)
    y, v = (acc_strapdown[first] if first is not None else [0.0, 0.0, 0.0]), [0.0, 0.0, 0.0]
    n = len(dt)
    for order, interval in ((range(n), lambda k: dt[k]), (reversed(range(n)), lambda k: backward_dt(dt, k))):
        for k in order:
            if is_timing_valid(interval(k), params.dt_max):
                y, v = (np.ravel(x).tolist() for x in kernels.sepahrs_smoother_lowpass_step(
                    params, interval(k), y, v, acc_strapdown[k], weights[k]))
            acc_strapdown[k] = y
        v = [0.0, 0.0, 0.0]
