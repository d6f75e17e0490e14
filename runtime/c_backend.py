"""Backend "c": the compiled C runtime (runtime/c/sepahrs.c, double precision) through ctypes.

`pip install` builds runtime/c/sepahrs.c and generated/c/sepahrs_kernels_double.c into
the plain shared library `_sepahrs_c<EXTENSION_SUFFIX>` next to this file (see the
ext-modules entry in pyproject.toml); it is loaded here by path, not imported.
The ctypes structures mirror sepahrs_params and sepahrs_state of runtime/c/sepahrs.h.
"""
import ctypes
import functools
import importlib.machinery
from pathlib import Path

import numpy as np

from sepahrs.generated.python.sepahrs_kernels import LAYOUTS

from .params import ATTITUDES, NAMES, SCHEMES

LIBRARY_NAME = "_sepahrs_c"
real = ctypes.c_double
real_pointer = ctypes.POINTER(real)
status_type = ctypes.c_uint32


MONITOR_SIZE = sum(size for _, size in LAYOUTS["monitor"].values())
TUNING_SIZE = sum(size for _, size in LAYOUTS["tuning"].values())
FIELD_REFERENCE = LAYOUTS["monitor"]["field_reference"][0]


class CParams(ctypes.Structure):
    """sepahrs_params."""
    _fields_ = [
        ("scheme", ctypes.c_int), ("attitude", ctypes.c_int),
        ("tau_acc", real), ("tau_acc_stage", real), ("acc_rejection", real), ("acc_max", real),
        ("tau_mag", real), ("use_raw_gains", ctypes.c_int), ("gain_acc", real), ("gain_mag", real),
        ("tau_bias", real), ("bias_clip", real),
        ("tau_rest", real), ("rest_gyr_th", real), ("rest_acc_th", real), ("rest_min_time", real),
        ("tau_rest_bias", real),
        ("mag_rejection", ctypes.c_int), ("mag_norm_th", real), ("mag_dip_th", real), ("tau_field_reference", real),
        ("new_field_time", real), ("max_rejection_time", real), ("long_rejection_weight", real),
        ("estimate_field", ctypes.c_int), ("field_horizontal", real), ("field_up", real),
        ("gravity", real), ("mag_min_horizontal", real), ("gyr_saturation", real), ("dt_max", real),
        ("correction_period", real),
    ]


# Params numbers copied to sepahrs_params under the same name (the others are converted in c_params).
CONVERTED = ("scheme", "attitude", "gain_acc", "gain_mag")
SAME_NAMES = tuple(name for name, _ in CParams._fields_ if name in NAMES and name not in CONVERTED)


class CState(ctypes.Structure):
    """sepahrs_state."""
    _fields_ = [
        ("params", CParams), ("attitude", real * 9), ("bias", real * 3), ("monitor", real * MONITOR_SIZE),
        ("tuning", real * TUNING_SIZE), ("tuning_dt", real), ("step_may_exceed", ctypes.c_int),
        ("tuning_interval", real), ("interval_time", real),
        ("mag_latest", real * 3), ("has_mag_latest", ctypes.c_int), ("correction_status", ctypes.c_uint32),
        ("configured", ctypes.c_int), ("initialised", ctypes.c_int), ("heading_aligned", ctypes.c_int),
    ]


def library_path():
    """The built library next to this file; ImportError if `pip install` has not built it."""
    here = Path(__file__).resolve().parent
    for suffix in importlib.machinery.EXTENSION_SUFFIXES:
        path = here / (LIBRARY_NAME + suffix)
        if path.is_file():
            return path
    raise ImportError(f"{LIBRARY_NAME}*.so not found in {here}: the C backend is built by `pip install` "
                      f"(or `pip install -e`) of the sepahrs project; backend='python' needs no build")


@functools.cache
def library():
    """The C runtime with its function signatures declared."""
    lib = ctypes.CDLL(str(library_path()))
    state = ctypes.POINTER(CState)
    signatures = {
        "sepahrs_default_params": (None, [ctypes.POINTER(CParams)]),
        "sepahrs_init": (status_type, [state, ctypes.POINTER(CParams)]),
        "sepahrs_update": (status_type, [state, real_pointer, real_pointer, real_pointer, real]),
        "sepahrs_update_batch": (status_type, [state, ctypes.c_size_t, real_pointer, real_pointer, real_pointer,
                                               real_pointer, real_pointer, ctypes.POINTER(status_type)]),
        "sepahrs_get_quaternion": (None, [state, real_pointer]),
        "sepahrs_get_dcm": (None, [state, real_pointer]),
        "sepahrs_get_euler": (None, [state, real_pointer]),
        "sepahrs_get_bias": (None, [state, real_pointer]),
    }
    for name, (restype, argtypes) in signatures.items():
        function = getattr(lib, name)
        function.restype, function.argtypes = restype, argtypes
    return lib


def c_params(params):
    """A Params (validated or not) as sepahrs_params."""
    c = CParams()
    library().sepahrs_default_params(ctypes.byref(c))
    c.scheme = SCHEMES.index(params.scheme) if params.scheme in SCHEMES else -1
    c.attitude = ATTITUDES.index(params.attitude) if params.attitude in ATTITUDES else -1
    for name in SAME_NAMES:
        setattr(c, name, getattr(params, name))
    c.use_raw_gains = params.use_raw_gains
    if params.use_raw_gains:
        c.gain_acc = params.gain_acc
        c.gain_mag = params.gain_mag
    c.estimate_field = params.field is None
    if params.field is not None:
        c.field_horizontal, c.field_up = params.field
    c.gravity = params.g
    return c


def default_c_params():
    """sepahrs_default_params, for comparing with the Python defaults."""
    c = CParams()
    library().sepahrs_default_params(ctypes.byref(c))
    return c


def init_status(params):
    """The status sepahrs_init returns for `params` (SEPAHRS_ERROR_PARAMS = 64 if invalid)."""
    return library().sepahrs_init(ctypes.byref(CState()), ctypes.byref(c_params(params)))


def _pointer(array):
    """A float64 C-contiguous array as double*, or NULL for None."""
    return None if array is None else array.ctypes.data_as(real_pointer)


def _vector(values):
    return None if values is None else (real * len(values))(*values)


class CBackend:
    """A sepahrs_state and the C functions on it; `params` already validated."""

    def __init__(self, params):
        self.params = params
        self.state = CState()
        if library().sepahrs_init(ctypes.byref(self.state), ctypes.byref(c_params(params))) != 0:
            raise ValueError(f"the C runtime rejected the parameters {params}")

    def update(self, gyr, acc, mag, dt):
        """One sample (3 floats each, mag None if missing, dt float s) -> int status."""
        return library().sepahrs_update(ctypes.byref(self.state), _vector(gyr), _vector(acc), _vector(mag), dt)

    def run(self, gyr, acc, mag, dt):
        """N samples through sepahrs_update_batch -> (quaternions (N, 4), status (N,))."""
        n = len(gyr)
        quaternions = np.empty((n, 4))
        status = np.empty(n, dtype=np.uint32)
        library().sepahrs_update_batch(ctypes.byref(self.state), n, _pointer(gyr), _pointer(acc), _pointer(mag),
                                       _pointer(dt), _pointer(quaternions),
                                       status.ctypes.data_as(ctypes.POINTER(status_type)))
        return quaternions, status.astype(np.int64)

    def _got(self, getter, size):
        out = (real * size)()
        getter(ctypes.byref(self.state), out)
        return np.array(out[:])

    def quaternion(self):
        return self._got(library().sepahrs_get_quaternion, 4)

    def dcm(self):
        return self._got(library().sepahrs_get_dcm, 9).reshape(3, 3, order="F")

    def euler(self):
        return self._got(library().sepahrs_get_euler, 3)

    def estimated_bias(self):
        return self._got(library().sepahrs_get_bias, 3)

    def monitor_vector(self):
        return np.array(self.state.monitor[:])

    @property
    def initialised(self):
        return bool(self.state.initialised)

    @property
    def field(self):
        """(H, Z), the field monitor's reference, or None until known."""
        known = self.state.heading_aligned or not self.state.params.estimate_field
        return tuple(self.state.monitor[FIELD_REFERENCE:FIELD_REFERENCE + 2]) if known else None

    def snapshot(self):
        return bytes(self.state)

    def restore(self, snapshot):
        ctypes.memmove(ctypes.byref(self.state), snapshot, ctypes.sizeof(self.state))
