"""Loaders for recordings with an orientation reference: BROAD `.mat` and `.hdf5`, and CSV.

BROAD (D. Laidig, M. Caruso, A. Cereatti, T. Seel, "BROAD — A Benchmark for Robust
Inertial Orientation Estimation", Data 6(7):72, 2021, CC BY 4.0) stores per trial:
`imu_gyr` N×3 rad/s, `imu_acc` N×3 m/s², `imu_mag` N×3 µT, `opt_quat` N×4 (scalar first,
sensor relative to ENU, NaN where tracking was lost), `movement` N×1 bool (the samples
errors are computed over), `sampling_rate` 1×1 Hz. The `.hdf5` files hold the same names
as datasets in the file's root. A `trials.json` beside the files lists each trial's groups.

CSV is the input format of `sepahrs run`, read by tools/csv_io.read_sensor_csv: a
header naming `t,gx,gy,gz,ax,ay,az,mx,my,mz` (s, rad/s, m/s², any magnetic unit; empty
mag fields = missing sample; mx,my,mz may be left out). Optional extra columns
`ref_w,ref_x,ref_y,ref_z` (reference quaternion, body -> ENU) and `movement` (0/1;
default all 1) make a CSV recording evaluable like a BROAD trial; each sample's dt is its
step from the timestamps (as in `sepahrs run`), the rate (for information) 1 / median step.

Every malformed or unreadable input raises ValueError naming the file (and the field), also
when the reader it needs (SciPy for .mat, h5py for .hdf5: the [data] extra) is not installed.
"""
import importlib
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

SUFFIXES = (".mat", ".hdf5", ".h5", ".csv")
GROUPS_FILE = "trials.json"
BROAD_FIELDS = ("imu_gyr", "imu_acc", "imu_mag", "opt_quat", "movement", "sampling_rate")
CSV_REFERENCE = ("ref_w", "ref_x", "ref_y", "ref_z")


@dataclass(frozen=True)
class Trial:
    """One recording.

    name: file name without suffix (BROAD's trial name); path: the file read.
    gyr (N, 3) rad/s; acc (N, 3) m/s²; mag (N, 3) any unit, NaN rows = missing, or None.
    quat_ref (N, 4) [w x y z] body -> ENU, NaN where unknown, or None (no reference).
    movement (N,) bool: samples over which errors are computed.
    rate: sampling rate, Hz. groups: names of the trials.json groups holding the trial.
    t (N,) s: the recorded timestamps (CSV), or None: the samples are 1 / rate apart (BROAD).
    """
    name: str
    path: Path
    gyr: np.ndarray
    acc: np.ndarray
    mag: np.ndarray | None
    quat_ref: np.ndarray | None
    movement: np.ndarray
    rate: float
    groups: tuple = ()
    t: np.ndarray | None = None

    @property
    def dt(self):
        """Sampling period, s."""
        return 1.0 / self.rate

    @property
    def timing(self):
        """Estimator.run's timing keyword: {"timestamps": t} for recorded timestamps, else {"dt": 1 / rate}."""
        return {"dt": self.dt} if self.t is None else {"timestamps": self.t}

    @property
    def times(self):
        """(N,) s since the first sample."""
        return np.arange(len(self.movement)) * self.dt if self.t is None else self.t - self.t[0]


def load_trials(paths, groups_file=None):
    """Trials from files and/or folders (every .mat/.hdf5/.h5/.csv inside, sorted), in order.

    groups_file: trials.json to take groups from; default: the one beside each file, if any.
    Raises ValueError for a path that does not exist, a folder without recordings, or two
    recordings with the same trial name.
    """
    files = [f for path in paths for f in recording_files(Path(path))]
    trials = [load_trial(f, groups_file) for f in files]
    check_unique_names(trials)
    return trials


def recording_files(path):
    """The recording files a command-line path stands for."""
    if path.is_dir():
        files = sorted(f for f in path.iterdir() if f.suffix.lower() in SUFFIXES)
        if not files:
            raise ValueError(f"{path}: no {'/'.join(SUFFIXES)} recordings in this folder")
        return files
    if not path.is_file():
        raise ValueError(f"{path}: no such file or folder")
    return [path]


def check_unique_names(trials):
    """Raise ValueError if two files give the same trial name (e.g. a.mat and a.hdf5)."""
    seen = {}
    for trial in trials:
        if trial.name in seen:
            raise ValueError(f"trial {trial.name!r} loaded twice: {seen[trial.name]} and {trial.path}")
        seen[trial.name] = trial.path


def load_trial(path, groups_file=None):
    """One trial from a .mat, .hdf5/.h5 or .csv file (chosen by suffix)."""
    path = Path(path)
    readers = {".mat": read_mat, ".hdf5": read_hdf5, ".h5": read_hdf5, ".csv": read_csv}
    suffix = path.suffix.lower()
    if suffix not in readers:
        raise ValueError(f"{path}: unknown recording format {suffix!r} (expected {', '.join(readers)})")
    fields = readers[suffix](path)
    groups = trial_groups(path.stem, Path(groups_file) if groups_file else path.parent / GROUPS_FILE)
    return Trial(name=path.stem, path=path, groups=groups, **fields)


def trial_groups(name, groups_file):
    """Group names of trial `name` in a trials.json, () if the file or the trial is absent."""
    if not groups_file.is_file():
        return ()
    try:
        info = json.loads(groups_file.read_text())
        return tuple(info["trials"].get(name, {}).get("groups", ()))
    except (ValueError, KeyError, AttributeError, TypeError) as error:  # ValueError: not JSON, or not UTF-8
        raise ValueError(f"{groups_file}: not a BROAD trials.json ({error})") from error


def reader_module(name, path):
    """The module `name` that reads `path`'s format; ValueError naming the file if it is not installed."""
    try:
        return importlib.import_module(name)
    except ImportError:
        package = name.partition(".")[0]
        raise ValueError(f"{path}: reading {path.suffix} files needs {package}: pip install 'sepahrs[data]'") from None


def read_mat(path):
    """Trial fields from a BROAD .mat file (MATLAB 5, scipy.io.loadmat)."""
    loadmat = reader_module("scipy.io", path).loadmat
    try:
        data = loadmat(path)
    except Exception as error:  # a damaged file fails SciPy's reader in many ways (IndexError, TypeError, ...)
        raise ValueError(f"{path}: cannot read as a MATLAB file ({type(error).__name__}: {error})") from None
    return broad_fields(path, data)


def read_hdf5(path):
    """Trial fields from a BROAD .hdf5 file (the same names as datasets in the root)."""
    h5py = reader_module("h5py", path)
    try:
        with h5py.File(path, "r") as f:
            data = {name: f[name][()] for name in BROAD_FIELDS if isinstance(f.get(name), h5py.Dataset)}
    except Exception as error:  # as read_mat's
        raise ValueError(f"{path}: cannot read as HDF5 ({type(error).__name__}: {error})") from None
    return broad_fields(path, data)


def broad_fields(path, data):
    """Check and convert BROAD's fields (mapping name -> array) into Trial fields."""
    missing = [name for name in BROAD_FIELDS if name not in data]
    if missing:
        raise ValueError(f"{path}: missing field(s) {', '.join(missing)}")
    movement = np.asarray(data["movement"])
    movement = checked_movement(path, "movement", movement, max(movement.shape, default=1))
    n = len(movement)
    return {"gyr": checked_array(path, "imu_gyr", data["imu_gyr"], n, 3),
            "acc": checked_array(path, "imu_acc", data["imu_acc"], n, 3),
            "mag": checked_array(path, "imu_mag", data["imu_mag"], n, 3),
            "quat_ref": checked_array(path, "opt_quat", data["opt_quat"], n, 4),
            "movement": movement,
            "rate": checked_rate(path, "sampling_rate", data["sampling_rate"])}


def checked_array(path, field, value, n, columns):
    """`value` as a float array of shape (n, columns), else ValueError naming file and field."""
    array = numeric_array(path, field, value)
    if array.shape != (n, columns):
        raise ValueError(f"{path}: field {field} has shape {array.shape}, expected ({n}, {columns})")
    return np.ascontiguousarray(array)


def checked_movement(path, field, value, n):
    """The movement mask as a bool array (n,) from an N, N×1 or 1×N array of 0/1."""
    array = np.asarray(value)
    if array.ndim > 2 or array.size != n or (array.ndim == 2 and 1 not in array.shape):
        raise ValueError(f"{path}: field {field} has shape {array.shape}, expected ({n},) or ({n}, 1)")
    flat = numeric_array(path, field, array.reshape(n))
    if not np.all((flat == 0.0) | (flat == 1.0)):
        raise ValueError(f"{path}: field {field} must hold only 0/1 (false/true)")
    return flat.astype(bool)


def checked_rate(path, field, value):
    """The sampling rate as a positive finite float, Hz."""
    array = numeric_array(path, field, value)
    if array.size != 1 or not np.isfinite(array.item()) or array.item() <= 0.0:
        raise ValueError(f"{path}: field {field} must be one positive number (Hz), got {array!r}")
    return float(array.item())


def numeric_array(path, field, value):
    """`value` as a float array, else ValueError naming file and field (e.g. text or a struct in a .mat)."""
    try:
        return np.asarray(value, dtype=float)
    except (TypeError, ValueError) as error:
        raise ValueError(f"{path}: field {field} is not numeric ({error})") from None


def read_csv(path):
    """Trial fields from a CSV recording: the `sepahrs run` input format (tools/csv_io.py) plus
    optional reference columns ref_w,ref_x,ref_y,ref_z and movement (see the module docstring)."""
    from sepahrs.tools.csv_io import read_sensor_csv
    samples = read_sensor_csv(path, extra=CSV_REFERENCE + ("movement",))
    n = len(samples.t)
    movement = (checked_movement(path, "movement", samples.extra["movement"], n) if "movement" in samples.extra
                else np.ones(n, dtype=bool))
    return {"gyr": samples.gyr, "acc": samples.acc, "mag": samples.mag,
            "quat_ref": reference_columns(path, samples.extra), "movement": movement,
            "rate": rate_from_timestamps(path, samples.t), "t": samples.t}


def reference_columns(path, extra):
    """(N, 4) reference quaternions from columns ref_w..ref_z, None if absent; ValueError if only some exist."""
    present = [name for name in CSV_REFERENCE if name in extra]
    if not present:
        return None
    if len(present) != len(CSV_REFERENCE):
        raise ValueError(f"{path}: columns {','.join(CSV_REFERENCE)} come all four or not at all, "
                         f"found {','.join(present)}")
    return np.column_stack([extra[name] for name in CSV_REFERENCE])


def rate_from_timestamps(path, t):
    """Sampling rate (Hz) from strictly increasing timestamps t (s): 1 / median step."""
    if len(t) < 2:
        raise ValueError(f"{path}: column t: at least two samples are needed for a sampling rate")
    return float(1.0 / np.median(np.diff(t)))
