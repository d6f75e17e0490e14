"""The attitude estimator: per-sample `update` and batch `run`, over the C runtime or the NumPy kernels.

    est = Estimator(scheme="orthogonal", attitude="dcm", backend="c")
    status = est.update(gyr, acc, mag, dt=0.01)       # one sample
    res = est.run(gyr, acc, mag, dt=0.01)             # N x 3 arrays; or timestamps=t
    res.quaternion, res.dcm, res.euler, res.euler_zyx, res.bias, res.status   # per sample
    res.rest, res.mag_disturbed, res.restarted                                # the flags by name

Frames: n = the params' frame, ENU (east, magnetic north, up) by default, or NED or NWU
(frame="ned"); b = sensor axes; quaternions [w x y z] rotate body -> n (ENU as BROAD);
dcm = C_{n->b} = R(q)^T; euler = (2) [heading, pitch, roll] in rad, the paper's (whatever the
frame); euler_zyx = [roll, pitch, yaw] in rad, aerospace ZYX in the frame. Units: gyroscope rad/s, accelerometer m/s^2, magnetometer any unit
(field in the same unit), dt s. The handling of bad input is that of the C runtime,
documented in runtime/c/sepahrs.h; both backends implement it identically. A gyroscope that looks to be in
deg/s or an accelerometer in g warns once (UnitWarning); the estimator runs on the samples as given.
"""
import functools
import math
import warnings
from dataclasses import dataclass
from functools import cached_property
from typing import Any, Literal, NoReturn, TypedDict

import numpy as np
from numpy.typing import ArrayLike

from sepahrs.generated.python import filter as filter_kernels
from sepahrs.generated.python.model import LAYOUTS, REJECTIONS, Status

from .params import Params, checked_params
from .rotations import dcms_from_quaternions, eulers_from_dcms, eulers_zyx_from_quaternions

__all__ = ["Estimator", "MagCalibration", "Result", "Status", "UnitWarning"]

REJECTED = sum(REJECTIONS)  # the rejection flags, as an int (cheap to test once per sample)
FLOAT64 = np.dtype(np.float64)
Backend = Literal["c", "python"]
UNIT_CHECK_SAMPLES = 1000  # updates checked for their units (10 s at 100 Hz) if update comes before run
UNIT_CHECK_ROWS = 4096     # most rows of a run the unit check takes, evenly spread (a median over as many will do)
GYR_DEGREES_MEDIAN = 10.0  # rad/s: a larger median |gyr| is a gyroscope in deg/s (573 deg/s is no motion's median)
ACC_G_RATIO = (0.05, 0.2)  # median |acc| / gravity of an accelerometer in g (1 / 9.81 = 0.10): 0.5-2 for 9.81


class UnitWarning(UserWarning):
    """The samples look as if in a wrong unit: a gyroscope in deg/s, an accelerometer in g."""


class StatusFlags(dict[int, Status]):
    """{int: Status} filled as values come: update's Status by a dict lookup (~30 ns) instead of Status(int)
    (~0.5 us) per sample."""

    def __missing__(self, value: int) -> Status:
        flags = self[value] = Status(value)
        return flags


STATUS_FLAGS = StatusFlags()


class MagCalibration(TypedDict):
    """Estimator.mag_calibration: the calibrated field is soft_iron @ (m - hard_iron)."""
    hard_iron: np.ndarray   # (3,) h, mag units
    soft_iron: np.ndarray   # (3, 3) W, symmetric
    uncertainty: float      # the online estimate's largest coefficient std, relative to the field
    converged: bool         # True once within mag_calibration_std_max


def median_norm(rows: np.ndarray) -> float:
    """The median Euclidean norm of the finite rows of (N, 3) `rows`, of at most UNIT_CHECK_ROWS evenly spread
    (NaN if none)."""
    norms = np.linalg.norm(rows[::max(1, -(-len(rows) // UNIT_CHECK_ROWS))], axis=1)
    norms = norms[np.isfinite(norms)]
    return float(np.median(norms)) if norms.size else math.nan


def unit_doubts(gyr: np.ndarray, acc: np.ndarray, gravity: float) -> list[str]:
    """A sentence per sensor of (N, 3) gyr and acc samples whose unit looks wrong ([] if none): a median |gyr|
    above GYR_DEGREES_MEDIAN, a median |acc| / gravity within ACC_G_RATIO. The magnetometer takes any unit."""
    doubts = []
    gyr_median, acc_median = median_norm(gyr), median_norm(acc)
    if gyr_median > GYR_DEGREES_MEDIAN:
        doubts.append(f"the gyroscope looks to be in deg/s, not rad/s: its median |gyr| is {gyr_median:.3g} "
                      f"(> {GYR_DEGREES_MEDIAN:g} rad/s); convert it to rad/s (x pi/180)")
    if ACC_G_RATIO[0] <= acc_median / gravity <= ACC_G_RATIO[1]:
        doubts.append(f"the accelerometer looks to be in g, not m/s^2: its median |acc| is {acc_median:.3g} "
                      f"(gravity {gravity:g} m/s^2); convert it to m/s^2 (x {gravity:g})")
    return doubts


def rejection_reasons(status: int) -> str:
    """The reasons of every rejection flag in `status`, '; '-joined ('' if none)."""
    return "; ".join(reason for flag, reason in REJECTIONS.items() if status & flag)


def intervals(n: int, dt: ArrayLike | None, timestamps: ArrayLike | None,
              previous_timestamp: float | None) -> np.ndarray:
    """dt (N,) s from a scalar dt, an (N,) dt or (N,) timestamps (the first dt from previous_timestamp, else equal
    to the second's)."""
    if (dt is None) == (timestamps is None):
        raise ValueError("give exactly one of dt and timestamps")
    if dt is not None:
        return _per_sample(dt, n)
    t = np.asarray(timestamps, dtype=np.float64)
    if t.shape != (n,):
        raise ValueError(f"timestamps must have shape ({n},), got {t.shape}")
    if previous_timestamp is None and n < 2:
        raise ValueError("the first run with timestamps needs at least 2 samples")
    previous = previous_timestamp if previous_timestamp is not None else 2 * t[0] - t[1]
    return np.diff(t, prepend=previous)


def rejection_error(index: int, status: int) -> ValueError:
    """Strict mode's error for the rejected sample `index` (counted from the first sample processed)."""
    return ValueError(f"sample {index}: {rejection_reasons(status)} (status {Status(status)!r})")


def _backend_class(name: str) -> type:
    if name == "c":
        from .c_backend import CBackend
        return CBackend
    if name == "python":
        from .python_backend import PythonBackend
        return PythonBackend
    raise ValueError(f"backend must be 'c' or 'python', not {name!r}")


def read_only(array: np.ndarray) -> np.ndarray:
    """`array`, made read-only."""
    array.flags.writeable = False
    return array


@functools.cache
def rotation_to_enu(frame: str) -> np.ndarray:
    """(3, 3) R with C_{ENU->b} = C_{frame->b} R, from the generated conversion (dcm_in_<frame>(I) = R^T)."""
    if frame == "enu":
        return np.eye(3)
    return np.asarray(getattr(filter_kernels, f"sepahrs_dcm_in_{frame}")(np.eye(3))).T


@dataclass(frozen=True)
class Result:
    """The attitude after each sample of a run, the gyroscope bias and each sample's status flags, in the
    estimator's frame (params.frame). The DCMs, Euler angles and flags by name are computed on first access;
    every array of a run is read-only."""
    quaternion: np.ndarray   # (N, 4) [w x y z], body -> frame
    bias: np.ndarray         # (N, 3) rad/s, the estimated gyroscope bias after each sample
    status: np.ndarray       # (N,) int, Status flags
    frame: str = "enu"
    quaternion_6d: np.ndarray | None = None  # (N, 4) the same run without the magnetometer (with_6d=True)

    def __getitem__(self, rows: slice) -> "Result":
        """The Result of the samples `rows`, a slice (res[1000:2000]); its arrays are views of these."""
        if not isinstance(rows, slice):
            raise TypeError(f"a Result takes a slice of samples (res[100:200]), not {type(rows).__name__}")
        return Result(self.quaternion[rows], self.bias[rows], self.status[rows], self.frame,
                      None if self.quaternion_6d is None else self.quaternion_6d[rows])

    @cached_property
    def dcm(self) -> np.ndarray:
        """(N, 3, 3) C_{frame->b}."""
        return read_only(dcms_from_quaternions(self.quaternion))

    @cached_property
    def euler(self) -> np.ndarray:
        """(N, 3) the paper's [heading, pitch, roll], rad (of the ENU DCM, whatever the frame)."""
        return read_only(eulers_from_dcms(self.dcm @ rotation_to_enu(self.frame)))

    @cached_property
    def euler_zyx(self) -> np.ndarray:
        """(N, 3) aerospace [roll, pitch, yaw], rad: R(q) = Rz(yaw) Ry(pitch) Rx(roll), body -> frame."""
        return read_only(eulers_zyx_from_quaternions(self.quaternion))

    def flagged(self, flag: Status | int) -> np.ndarray:
        """(N,) bool: the samples whose status carries `flag` (a Status)."""
        return read_only((self.status & int(flag)) != 0)

    @cached_property
    def rest(self) -> np.ndarray:
        """(N,) bool: at rest by the accelerometer channel's detector (Status.AT_REST)."""
        return self.flagged(Status.AT_REST)

    @cached_property
    def mag_disturbed(self) -> np.ndarray:
        """(N,) bool: the field monitor sees a magnetic disturbance (Status.MAG_DISTURBED)."""
        return self.flagged(Status.MAG_DISTURBED)

    @cached_property
    def restarted(self) -> np.ndarray:
        """(N,) bool: the filter restarted after a gap at this sample (Status.RESTARTED)."""
        return self.flagged(Status.RESTARTED)


def _rows(values: ArrayLike, name: str, n: int | None = None) -> np.ndarray:
    """values as a float64 C-contiguous (N, 3) array."""
    array = np.ascontiguousarray(values, dtype=np.float64)
    if array.ndim != 2 or array.shape[1] != 3 or (n is not None and len(array) != n):
        expected = "(N, 3)" if n is None else f"({n}, 3)"
        raise ValueError(f"{name} must have shape {expected}, got {array.shape}")
    return array


def _vector(values: Any, name: str) -> list[float]:
    """values as a list of 3 floats: those of a (3,) float64 array or of a list or tuple of 3 floats directly,
    anything else through NumPy's conversion (ValueError naming `name` unless of shape (3,))."""
    kind = type(values)
    if kind is np.ndarray:
        if values.dtype is FLOAT64 and values.shape == (3,):
            return values.tolist()
    elif (kind is list or kind is tuple) and len(values) == 3:
        x, y, z = values
        if type(x) is float and type(y) is float and type(z) is float:
            return [x, y, z]
    array = np.asarray(values, dtype=float)
    if array.shape != (3,):
        raise ValueError(f"{name} must have 3 components, got shape {array.shape}")
    return array.tolist()


def _per_sample(value: ArrayLike, n: int) -> np.ndarray:
    """value (a scalar or an array broadcasting to (n,)) as a float64 C-contiguous (n,) array."""
    value = np.asarray(value, dtype=np.float64)
    if value.ndim == 0:
        return np.full(n, value)
    return np.ascontiguousarray(value if value.shape == (n,) else np.broadcast_to(value, (n,)))


class Estimator:
    """Attitude from gyroscope, accelerometer and optionally magnetometer samples.

    The filter (runtime/c/sepahrs.h describes it, derive/estimator.py models it): rest detection and gyro
    bias estimation, the prediction with gyr - bias, the accelerometer low-passed in the gyro-propagated
    frame then the paper's accelerometer stage (14), and the scheme's magnetometer stage behind a field
    monitor that rejects magnetic disturbances; multi-rate (the corrections once per correction_period).

    Parameters by keyword, as the C sepahrs_params: see `sepahrs.Params` (help(sepahrs.Params)) or
    docs/parameters.md for each one's unit, range and default; PRESETS["paper_mode"] is the paper's plain
    filter. An unknown name raises TypeError, a value of the wrong type or out of its range ValueError.

    backend         "c" (default, the compiled C runtime in double precision) or "python" (the generated
                    Python kernels; the same results to rounding)
    strict          False (default): bad samples are flagged in the status; True: a sample with
                    SAMPLE_REJECTED, ACC_REJECTED or MAG_REJECTED raises ValueError naming its index and the
                    reason, and the estimator is left as before the call (MAG_REJECTED: at a correction, for
                    the mean of the interval's magnetometer samples)
    with_6d         False (default); True: each Result carries `quaternion_6d`, the attitude of the same run
                    without the magnetometer (as VQF's quat6D). The heading-offset form keeps it in its own
                    state: no second filter (only the 6D quaternion's copy per sample). The other forms run
                    a second filter on the same samples without the magnetometer, whose quaternion is also
                    `quaternion_6d` (with a separated scheme its tilt is the 9D one's, bit for bit with the
                    DCM); twice the cost

    Units are checked once (unit_doubts): on the first run's samples, or on the first UNIT_CHECK_SAMPLES
    updates' if updates come first; a gyroscope that looks to be in deg/s or an accelerometer in g warns
    (UnitWarning, once) before the call changes anything, and the estimator runs on the samples as given.
    """

    def __init__(self, backend: Backend = "c", strict: bool = False, with_6d: bool = False, **params: object) -> None:
        self.params: Params = checked_params(**params)
        self.backend = backend
        self.strict = strict
        self.with_6d = with_6d
        self._unit_samples: list[list[float]] | None = []  # the updates' [gyr, acc] until the unit check, then None
        self.reset()

    def reset(self) -> None:
        """Back to the state before the first sample (the parameters kept)."""
        backend = _backend_class(self.backend)
        self.samples = 0             # samples processed so far: the index strict mode reports
        self._state = backend(self.params)
        # the 6D attitude: the heading-offset form's own, else a second filter without the magnetometer's
        keeps_6d = self.params.attitude == "heading_offset"
        self._state_6d = backend(self.params) if self.with_6d and not keeps_6d else None
        fast_update = getattr(self._state, "fast_update", None)  # the C backend's call without ctypes, if built
        # the fast path updates the one state: none beside a second filter
        self._fast_update = None if fast_update is None or self._state_6d is not None else fast_update(STATUS_FLAGS)
        self._last_timestamp: float | None = None  # s, of the previous run(timestamps=...), for its first dt

    def update(self, gyr: ArrayLike, acc: ArrayLike, mag: ArrayLike | None = None, dt: float | None = None) -> Status:
        """One sample: gyr (3,) rad/s, acc (3,) m/s^2, mag (3,) or None, dt s. Returns its Status flags."""
        fast_update = self._fast_update
        if fast_update is not None and self._unit_samples is None and not self.strict:
            status = fast_update(gyr, acc, mag, dt)  # NotImplemented for what it does not convert: the path below
            if status is not NotImplemented:
                self.samples += 1
                self._last_timestamp = None
                return status
        if dt is None:
            raise ValueError("dt [s] is required")
        gyr, acc, mag = _vector(gyr, "gyr"), _vector(acc, "acc"), None if mag is None else _vector(mag, "mag")
        dt = float(dt)
        if self._unit_samples is not None:
            self._unit_samples.append(gyr + acc)
            if len(self._unit_samples) == UNIT_CHECK_SAMPLES:
                self._check_units(*np.hsplit(np.array(self._unit_samples), 2))
        snapshot = self._state.snapshot() if self.strict else None
        status = self._state.update(gyr, acc, mag, dt)
        if self.strict and status & REJECTED:
            self._refuse(0, status, snapshot)
        if self._state_6d is not None:
            self._state_6d.update(gyr, acc, None, dt)
        self.samples += 1
        self._last_timestamp = None
        return STATUS_FLAGS[status]

    def run(self, gyr: ArrayLike, acc: ArrayLike, mag: ArrayLike | None = None, dt: ArrayLike | None = None,
            timestamps: ArrayLike | None = None) -> Result:
        """N samples from the current state: gyr, acc (N, 3); mag (N, 3) with NaN rows for missing samples,
        or None; dt s (scalar or (N,)) or timestamps s (N,), exactly one of them. With timestamps the
        first sample's dt is taken from the previous run(timestamps=...), else equal to the second's.
        Returns a Result; backend "c" runs the whole batch in C (sepahrs_update_batch)."""
        gyr = _rows(gyr, "gyr")
        acc = _rows(acc, "acc", len(gyr))
        mag = None if mag is None else _rows(mag, "mag", len(gyr))
        dt = intervals(len(gyr), dt, timestamps, self._last_timestamp)
        if self._unit_samples is not None:
            self._check_units(gyr, acc)
        snapshot = self._state.snapshot() if self.strict else None
        quaternion, quaternion_6d, bias, status = self._state.run(gyr, acc, mag, dt, with_6d=self.with_6d)
        if self.strict:
            rejected = np.flatnonzero(status & REJECTED)
            if rejected.size:
                self._refuse(int(rejected[0]), int(status[rejected[0]]), snapshot)
        if self._state_6d is not None:
            quaternion_6d = self._state_6d.run(gyr, acc, None, dt)[0]
        self.samples += len(status)
        self._last_timestamp = None if timestamps is None else float(np.asarray(timestamps)[-1])
        return Result(read_only(quaternion), read_only(bias), read_only(status), self.params.frame,
                      None if quaternion_6d is None else read_only(quaternion_6d))

    def smooth(self, gyr: ArrayLike, acc: ArrayLike, mag: ArrayLike | None = None, dt: ArrayLike | None = None,
               timestamps: ArrayLike | None = None) -> Result:
        """The offline estimate of a whole recording, from both directions (sepahrs_smooth): arguments as run's
        (with timestamps, the first sample's dt equal to the second's). The filter of these params runs forward
        and over the time-reversed recording; the gyro bias is both passes' fused by their covariances; the tilt
        is the accelerometer low-passed without lag (tau_acc, forward and backward) in the frame of the
        gyroscope integrated with that bias; the heading is the forward pass's, turned onto that tilt. The
        estimator's own state is neither read nor changed. Result.quaternion_6d is the offline tilt with the
        integrated gyroscope's heading (the same, bit for bit, with or without mag), status the forward pass's
        flags. strict: ValueError naming the first rejected sample."""
        gyr = _rows(gyr, "gyr")
        acc = _rows(acc, "acc", len(gyr))
        mag = None if mag is None else _rows(mag, "mag", len(gyr))
        dt = intervals(len(gyr), dt, timestamps, None)
        if self._unit_samples is not None:
            self._check_units(gyr, acc)
        quaternion, quaternion_6d, bias, status = _backend_class(self.backend).smooth(self.params, gyr, acc, mag, dt)
        rejected = np.flatnonzero(status & REJECTED) if self.strict else ()
        if len(rejected):
            raise rejection_error(int(rejected[0]), int(status[rejected[0]]))
        return Result(read_only(quaternion), read_only(bias), read_only(status), self.params.frame,
                      read_only(quaternion_6d))

    def _check_units(self, gyr: np.ndarray, acc: np.ndarray) -> None:
        """The unit check, once: a UnitWarning at the caller's line if unit_doubts has any."""
        self._unit_samples = None
        doubts = unit_doubts(gyr, acc, self.params.gravity)
        if doubts:
            warnings.warn("; ".join(doubts) + " (the estimator runs on the samples as given)", UnitWarning,
                          stacklevel=3)

    def _refuse(self, index: int, status: int, snapshot: object) -> NoReturn:
        """Restores `snapshot` and raises the ValueError of the call's rejected sample `index` (strict mode)."""
        self._state.restore(snapshot)
        raise rejection_error(self.samples + index, status)

    @property
    def quaternion(self) -> np.ndarray:
        """(4,) [w x y z], body -> the params' frame."""
        return self._state.quaternion()

    @property
    def quaternion_6d(self) -> np.ndarray | None:
        """(4,) the same of the 6D attitude (gyroscope and accelerometer alone): the state's own in the
        heading-offset form, else the filter without the magnetometer's (with_6d=True); else None."""
        own = self._state.quaternion_6d()
        if own is not None:
            return own
        return None if self._state_6d is None else self._state_6d.quaternion()

    @property
    def dcm(self) -> np.ndarray:
        """(3, 3) C_{n->b}, n the params' frame."""
        return self._state.dcm()

    @property
    def euler(self) -> np.ndarray:
        """(3,) the paper's [heading, pitch, roll], rad."""
        return self._state.euler()

    @property
    def euler_zyx(self) -> np.ndarray:
        """(3,) aerospace [roll, pitch, yaw], rad, ZYX in the params' frame."""
        return self._state.euler_zyx()

    @property
    def initialised(self) -> bool:
        """True once the attitude is aligned (an accepted accelerometer sample was seen)."""
        return self._state.initialised

    @property
    def bias(self) -> np.ndarray:
        """(3,) rad/s, the estimated gyroscope bias."""
        return self._state.estimated_bias()

    @property
    def state(self) -> dict[str, np.ndarray]:
        """The filter's state by part, {name: (size,) array}: the motion state (attitude, low-pass, the
        interval's sums and magnetometer sample) and the memory (bias, rest detector, field monitor);
        generated/c/sepahrs_model.h documents each part."""
        parts = {}
        for layout, vector in zip(("motion", "memory"), self._state.state_vectors()):
            parts.update({name: vector[offset:offset + size] for name, (offset, size) in LAYOUTS[layout].items()})
        return parts

    @property
    def mag_calibration(self) -> MagCalibration:
        """The magnetometer calibration in use, {"hard_iron": (3,) h in mag units, "soft_iron": (3, 3) W} (the
        calibrated field is W (m - h)), with the online estimate's "uncertainty" (its largest coefficient std,
        relative to the field) and "converged" (True once within mag_calibration_std_max: from then on the
        calibration in use follows the estimate)."""
        hard_iron, soft_iron, uncertainty, converged = self._state.mag_calibration()
        return {"hard_iron": hard_iron, "soft_iron": soft_iron, "uncertainty": uncertainty, "converged": converged}

    def set_mag_calibration(self, hard_iron: ArrayLike, soft_iron: ArrayLike) -> None:
        """Sets the calibration in use: hard_iron (3,) h in mag units, soft_iron (3, 3) W, symmetric (its upper
        triangle is taken): fixed with mag_calibration=False, else until the online estimate has converged.
        ValueError if an entry is not finite."""
        W = np.asarray(soft_iron, dtype=float)
        if W.shape != (3, 3):
            raise ValueError(f"soft_iron must have shape (3, 3), got {W.shape}")
        if not self._state.set_mag_calibration(_vector(hard_iron, "hard_iron"), W):
            raise ValueError("the magnetometer calibration must be finite")

    @property
    def field(self) -> tuple[float, float] | None:
        """(H, Z), the field monitor's reference in mag units (learned online); None until known."""
        return self._state.field
