"""Backend "c": the compiled C runtime (runtime/c/sepahrs.c with the generated filter kernels, double
precision) through ctypes.

`pip install` builds the library next to this file (pyproject.toml's ext-modules). It must come
from the generated sources installed beside it: on load its sepahrs_model_hash() is compared with
the generated Python's MODEL_HASH. After a model change (`sepahrs generate`) the installed library
is older than the sources; it is then rebuilt from them into a cache folder keyed by the hash
($SEPAHRS_CACHE_DIR, default ~/.cache/sepahrs), with $CC or cc, or refused with the command that
fixes it. The state is opaque here: the C getters read it.
"""
import ctypes
import functools
import importlib.machinery
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from sepahrs import generated
from sepahrs.generated.python.model import CHOICES, MODEL_HASH, PARAMETERS, SIZES, CParams, Status

LIBRARY_NAME = "_sepahrs_c"
RUNTIME_C = Path(__file__).resolve().parent / "c"
GENERATED_C = Path(generated.__file__).resolve().parent / "c"
SOURCES = (RUNTIME_C / "sepahrs.c", GENERATED_C / "sepahrs_filter_double.c")
BUILD_FLAGS = ("-O2", "-std=c99", "-shared", "-fPIC")
SMOOTH_WORK_PER_SAMPLE = 9  # sepahrs.h's SEPAHRS_SMOOTH_WORK_PER_SAMPLE: the reals per sample of sepahrs_smooth's work
real = ctypes.c_double
real_pointer = ctypes.POINTER(real)
address = ctypes.c_void_p  # an array's data address (ndarray.ctypes.data): cheaper to get and pass than a typed pointer
status_type = ctypes.c_uint32


class StaleLibraryError(ImportError):
    """The compiled library does not match the installed generated sources and cannot be rebuilt here."""


def installed_library():
    """The library `pip install` built next to this file, or None."""
    for suffix in importlib.machinery.EXTENSION_SUFFIXES:
        path = Path(__file__).resolve().parent / (LIBRARY_NAME + suffix)
        if path.is_file():
            return path
    return None


def cache_folder():
    base = os.environ.get("SEPAHRS_CACHE_DIR") or Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache"),
                                                        "sepahrs")
    return Path(base) / MODEL_HASH


def model_hash_of(path):
    """The SEPAHRS_MODEL_HASH a library was built with."""
    function = ctypes.CDLL(str(path)).sepahrs_model_hash
    function.restype = ctypes.c_char_p
    return function().decode()


def compiler():
    for candidate in (os.environ.get("CC"), "cc", "gcc", "clang"):
        if candidate and shutil.which(candidate):
            return shutil.which(candidate)
    return None


def built_library():
    """The library for MODEL_HASH in the cache, built from the installed sources if it is not there yet."""
    target = cache_folder() / "libsepahrs.so"
    if target.is_file():
        return target
    cc = compiler()
    missing = [str(s) for s in SOURCES if not s.is_file()]
    if cc is None or missing:
        found = installed_library()
        raise StaleLibraryError(
            f"backend 'c': the compiled library ({found or 'none installed'}) does not match the generated sources "
            f"(model {MODEL_HASH}), and it cannot be rebuilt here ("
            + (f"sources missing: {', '.join(missing)}" if missing else "no C compiler: set CC") + "). "
            "Run `pip install -e .` in the source tree (or `pip install .` again), or use backend='python'.")
    target.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=target.parent) as tmp:
        built = Path(tmp) / target.name
        command = [cc, *BUILD_FLAGS, f"-I{RUNTIME_C}", f"-I{GENERATED_C}", *map(str, SOURCES), "-lm", "-o", str(built)]
        result = subprocess.run(command, capture_output=True, text=True)
        if result.returncode != 0:
            raise StaleLibraryError(f"backend 'c': rebuilding the library failed:\n{' '.join(command)}\n{result.stderr}")
        os.replace(built, target)
    print(f"sepahrs: built the C backend for model {MODEL_HASH} into {target.parent}", file=sys.stderr)
    return target


def library_path():
    """The installed library if it matches the generated sources, else the cache's."""
    installed = installed_library()
    if installed is not None and model_hash_of(installed) == MODEL_HASH:
        return installed
    return built_library()


@functools.cache
def library():
    """The C runtime with its function signatures declared."""
    lib = ctypes.CDLL(str(library_path()))
    state, params = ctypes.c_void_p, ctypes.POINTER(CParams)
    signatures = {
        "sepahrs_default_params": (None, [params]),
        "sepahrs_params_problem": (ctypes.c_char_p, [params]),
        "sepahrs_init": (status_type, [state, params]),
        "sepahrs_update": (status_type, [state, real_pointer, real_pointer, real_pointer, real]),
        "sepahrs_update_batch": (status_type, [state, ctypes.c_size_t, *[address] * 8]),
        "sepahrs_smooth": (status_type, [params, ctypes.c_size_t, *[address] * 9]),
        "sepahrs_get_quaternion": (None, [state, real_pointer]),
        "sepahrs_get_quaternion_6d": (status_type, [state, real_pointer]),
        "sepahrs_get_dcm": (None, [state, real_pointer]),
        "sepahrs_get_euler": (None, [state, real_pointer]),
        "sepahrs_get_euler_zyx": (None, [state, real_pointer]),
        "sepahrs_get_bias": (None, [state, real_pointer]),
        "sepahrs_get_field": (ctypes.c_int, [state, real_pointer]),
        "sepahrs_get_mag_calibration": (ctypes.c_int, [state, real_pointer, real_pointer, real_pointer]),
        "sepahrs_set_mag_calibration": (status_type, [state, real_pointer, real_pointer]),
        "sepahrs_get_motion": (real_pointer, [state]),
        "sepahrs_get_memory": (real_pointer, [state]),
        "sepahrs_is_initialised": (ctypes.c_int, [state]),
        "sepahrs_state_size": (ctypes.c_size_t, []),
        "sepahrs_model_hash": (ctypes.c_char_p, []),
    }
    for name, (restype, argtypes) in signatures.items():
        function = getattr(lib, name)
        function.restype, function.argtypes = restype, argtypes
    return lib


@functools.cache
def per_sample_update():
    """sepahrs_update without argtypes, for `CBackend.update`: its arguments are already ctypes objects of the
    declared types (the state, three double[3] or None, a c_double), which ctypes passes as they are; the
    argtypes' conversions would cost ~0.8 us of a 1.4 us call."""
    function = library()["sepahrs_update"]
    function.restype = status_type
    return function


def fast_updater(state, flags):
    """A callable (gyr, acc, mag, dt) -> Status that runs sepahrs_update on `state` without ctypes (the extension
    _fast_update, ~0.3 us a call against ctypes' ~1.4 us), NotImplemented for inputs it does not convert; None
    where the extension was not built (the update then goes through ctypes)."""
    try:
        from sepahrs.runtime._fast_update import Updater
    except ImportError:
        return None
    return Updater(ctypes.cast(library().sepahrs_update, ctypes.c_void_p).value, state, flags)


def c_params(params):
    """A Params (validated or not) as sepahrs_params: choices by index (-1 if unknown), booleans as 0/1."""
    values = {}
    for name, (kind, *_) in PARAMETERS.items():
        value = getattr(params, name)
        values[name] = (CHOICES[kind].index(value) if value in CHOICES[kind] else -1) if kind in CHOICES else value
    return CParams(**values)


def default_c_params():
    """sepahrs_default_params, for comparing with the Python defaults."""
    c = CParams()
    library().sepahrs_default_params(ctypes.byref(c))
    return c


def new_state():
    """Zeroed storage for one sepahrs_state (8-byte aligned)."""
    return (ctypes.c_double * (library().sepahrs_state_size() // 8 + 1))()


def init_status(params):
    """The status sepahrs_init returns for `params` (SEPAHRS_ERROR_PARAMS = 64 if invalid)."""
    return library().sepahrs_init(new_state(), ctypes.byref(c_params(params)))


def _address(array):
    """The data address of a C-contiguous array, or NULL for None."""
    return None if array is None else array.ctypes.data


def _vector(values):
    return None if values is None else (real * len(values))(*values)


class CBackend:
    """A sepahrs_state and the C functions on it; `params` already validated."""

    def __init__(self, params):
        self.params = params
        self.state = new_state()
        status = library().sepahrs_init(self.state, ctypes.byref(c_params(params)))
        if status == Status.ERROR_BUILD:
            raise RuntimeError("the C runtime's NaN checks fail in this build (compiled with options that assume NaN "
                               "away, e.g. -ffinite-math-only or -ffast-math): rebuild it without them")
        if status != 0:
            raise ValueError(f"the C runtime rejected the parameter {library().sepahrs_params_problem(c_params(params))}")
        self._update = per_sample_update()
        self._sample = (real * 3)(), (real * 3)(), (real * 3)(), real()  # update's gyr, acc, mag, dt

    def fast_update(self, flags):
        """fast_updater on this state, returning flags[status] (a {value: Status}), or None."""
        return fast_updater(self.state, flags)

    def update(self, gyr, acc, mag, dt):
        """One sample (3 floats each, mag None if missing, dt float s) -> int status."""
        gyr_in, acc_in, mag_in, dt_in = self._sample
        gyr_in[:] = gyr
        acc_in[:] = acc
        if mag is not None:
            mag_in[:] = mag
        dt_in.value = dt
        return self._update(self.state, gyr_in, acc_in, None if mag is None else mag_in, dt_in)

    def run(self, gyr, acc, mag, dt, with_6d=False):
        """N samples through sepahrs_update_batch -> (quaternions (N, 4), 6D quaternions (N, 4) if with_6d and
        the form keeps a 6D attitude else None, biases (N, 3), status (N,))."""
        n = len(gyr)
        quaternions, biases = np.empty((n, 4)), np.empty((n, 3))
        quaternions_6d = np.empty((n, 4)) if with_6d and self.params.attitude == "heading_offset" else None
        status = np.empty(n, dtype=np.uint32)
        library().sepahrs_update_batch(self.state, n, *map(_address, (gyr, acc, mag, dt, quaternions, quaternions_6d,
                                                                      biases, status)))
        return quaternions, quaternions_6d, biases, status.astype(np.int64)

    @staticmethod
    def smooth(params, gyr, acc, mag, dt):
        """N samples through sepahrs_smooth -> (quaternions (N, 4), 6D quaternions (N, 4), biases (N, 3), the forward
        pass's status (N,))."""
        n = len(gyr)
        work = np.empty(SMOOTH_WORK_PER_SAMPLE * n)
        quaternions, quaternions_6d, biases = np.empty((n, 4)), np.empty((n, 4)), np.empty((n, 3))
        status = np.empty(n, dtype=np.uint32)
        library().sepahrs_smooth(ctypes.byref(c_params(params)), n, *map(_address, (
            gyr, acc, mag, dt, work, quaternions, quaternions_6d, biases, status)))
        return quaternions, quaternions_6d, biases, status.astype(np.int64)

    def _got(self, getter, size):
        out = (real * size)()
        getter(self.state, out)
        return np.array(out[:])

    def quaternion(self):
        return self._got(library().sepahrs_get_quaternion, 4)

    def quaternion_6d(self):
        """The state's 6D quaternion (the heading-offset form), or None in the forms that keep none."""
        out = (real * 4)()
        return np.array(out[:]) if library().sepahrs_get_quaternion_6d(self.state, out) == 0 else None

    def dcm(self):
        return self._got(library().sepahrs_get_dcm, 9).reshape(3, 3, order="F")

    def euler(self):
        return self._got(library().sepahrs_get_euler, 3)

    def euler_zyx(self):
        return self._got(library().sepahrs_get_euler_zyx, 3)

    def estimated_bias(self):
        return self._got(library().sepahrs_get_bias, 3)

    def mag_calibration(self):
        """(hard_iron (3,), soft_iron (3, 3), uncertainty, converged)."""
        hard_iron, soft_iron, uncertainty = (real * 3)(), (real * 9)(), real()
        converged = library().sepahrs_get_mag_calibration(self.state, hard_iron, soft_iron, ctypes.byref(uncertainty))
        return np.array(hard_iron[:]), np.array(soft_iron[:]).reshape(3, 3, order="F"), uncertainty.value, bool(converged)

    def set_mag_calibration(self, hard_iron, soft_iron):
        """Sets the calibration in use (hard_iron (3,), soft_iron (3, 3)); False if an entry is not finite."""
        entries = np.asarray(soft_iron, dtype=float).ravel(order="F")
        return library().sepahrs_set_mag_calibration(self.state, _vector(list(hard_iron)), _vector(list(entries))) == 0

    def state_vectors(self):
        """(motion, memory) as arrays."""
        return tuple(np.ctypeslib.as_array(getattr(library(), f"sepahrs_get_{name}")(self.state), (SIZES[name],)).copy()
                     for name in ("motion", "memory"))

    @property
    def initialised(self):
        return bool(library().sepahrs_is_initialised(self.state))

    @property
    def field(self):
        """(H, Z), the field monitor's reference, or None until known."""
        field = (real * 2)()
        return tuple(field) if library().sepahrs_get_field(self.state, field) else None

    def snapshot(self):
        return bytes(self.state)

    def restore(self, snapshot):
        ctypes.memmove(self.state, snapshot, len(snapshot))
