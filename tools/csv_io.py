"""`sepahrs run FILE.csv`: the estimator on a CSV recording, attitude out as CSV.

Input format (one sample per line, comma separated):

    t,gx,gy,gz,ax,ay,az,mx,my,mz
    0.00,0.011,-0.002,0.030,0.12,-0.05,9.80,3.1,18.7,-46.8
    0.01,0.012,-0.001,0.031,0.11,-0.04,9.81,,,

- A header line is required and must name the columns t, gx, gy, gz, ax, ay, az and
  optionally mx, my, mz (all three or none); columns may come in any order, other
  columns (e.g. a reference quaternion used by `sepahrs evaluate`) are ignored.
- t: time, s, finite and strictly increasing; the step to the previous sample is the
  dt of each update (the first sample only initialises).
- gx, gy, gz: gyroscope, rad/s. ax, ay, az: accelerometer, m/s² (at rest +g along up).
  NaN or inf here is passed on: the estimator skips that sample or that correction and
  says so in `status`.
- mx, my, mz: magnetometer, any unit (the Earth field reference is estimated, in the same
  unit, at the first sample with an accepted magnetometer). An empty or NaN field marks
  the sample's magnetometer reading as missing (heading then follows the gyroscope).
  Without these columns the estimator runs without magnetometer (6D: heading from the
  gyroscope only).
- Blank lines are skipped.

A malformed file (no header, a wrong number of fields, text that is not a number, time
not increasing) is refused with an error naming the line and column, exit code 2.

Output (to -o OUT.csv, or standard output), one line per input sample:

    t,qw,qx,qy,qz,heading_deg,pitch_deg,roll_deg,status

q = [qw qx qy qz] rotates body -> ENU (scalar first); heading (clockwise from magnetic
north), pitch (about body X) and roll (about body Y) in degrees, the paper's eq. (2);
status = the estimator's flags (sepahrs.runtime.Status: 1 acc rejected, 2 mag rejected,
4 mag missing, 8 gyro saturated, 16 sample rejected, 32 not initialised, 128 mag
disturbed, 256 at rest).
"""
import argparse
import contextlib
import csv
import sys
from dataclasses import dataclass

import numpy as np

from sepahrs.runtime import Estimator, Params, Status
from sepahrs.runtime.params import ATTITUDES, SCHEMES

TIME = "t"
GYR = ("gx", "gy", "gz")
ACC = ("ax", "ay", "az")
MAG = ("mx", "my", "mz")
OUTPUT_HEADER = ("t", "qw", "qx", "qy", "qz", "heading_deg", "pitch_deg", "roll_deg", "status")


class CsvFormatError(ValueError):
    """A malformed CSV input; the message names the file, line and (where known) column."""

    def __init__(self, path, line, message, column=None):
        where = f"{path}:{line}" + (f": column {column!r}" if column else "")
        super().__init__(f"{where}: {message}")
        self.line, self.column = line, column


@dataclass(frozen=True)
class SensorSamples:
    """The samples of a CSV recording."""
    t: np.ndarray         # (N,) s
    gyr: np.ndarray       # (N, 3) rad/s
    acc: np.ndarray       # (N, 3) m/s²
    mag: np.ndarray       # (N, 3) any unit, NaN rows = missing, or None without mag columns


def add_arguments(parser):
    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    parser.epilog = __doc__.split("\n", 2)[2]
    parser.add_argument("file", metavar="FILE.csv", help="input recording (format below)")
    parser.add_argument("-o", "--output", metavar="OUT.csv", help="output file (default: standard output)")
    parser.add_argument("--scheme", choices=SCHEMES, default=Params.scheme,
                        help=f"correction scheme (default {Params.scheme}; columns needs --attitude dcm)")
    parser.add_argument("--attitude", choices=ATTITUDES, default=Params.attitude,
                        help=f"attitude form integrated by the estimator (default {Params.attitude})")
    parser.add_argument("--tau-acc", type=float, default=Params.tau_acc, metavar="X",
                        help=f"accelerometer low-pass time constant, s (default {Params.tau_acc:g}; 0: none)")
    parser.add_argument("--tau-mag", type=float, default=Params.tau_mag, metavar="Y",
                        help=f"magnetometer correction time constant, s (default {Params.tau_mag:g})")


def main(args):
    try:
        samples = read_sensor_csv(args.file)
        estimator = Estimator(scheme=args.scheme, attitude=args.attitude, tau_acc=args.tau_acc, tau_mag=args.tau_mag)
        result = estimator.run(samples.gyr, samples.acc, samples.mag, timestamps=samples.t)
        with output_file(args.output) as out:
            write_attitude_csv(out, samples.t, result)
    except (OSError, ValueError) as error:
        print(f"sepahrs run: error: {error}", file=sys.stderr)
        return 2
    print(f"sepahrs run: {status_summary(result.status)}", file=sys.stderr)
    return 0


def output_file(path):
    """A context manager giving the file `path` opened for writing, or standard output if `path` is None."""
    return open(path, "w", newline="") if path else contextlib.nullcontext(sys.stdout)


def read_sensor_csv(path):
    """SensorSamples of the CSV file at `path` (format in the module docstring); CsvFormatError if malformed."""
    with open(path, newline="") as f:
        reader = csv.reader(f)
        rows = [(reader.line_num, row) for row in reader if any(map(str.strip, row))]  # line_num: row's last line
    if not rows:
        raise CsvFormatError(path, 1, "empty file, expected a header line " + ",".join((TIME,) + GYR + ACC + MAG))
    header = header_names(path, *rows[0])
    if len(rows) == 1:
        raise CsvFormatError(path, rows[0][0], "header only, no samples")
    used = [(name, header.index(name)) for name in (TIME,) + GYR + ACC + (MAG if MAG[0] in header else ())]
    values = np.array([row_values(path, line, row, len(header), used) for line, row in rows[1:]])
    check_time_increases(path, values[:, 0], [line for line, _ in rows[1:]])
    return SensorSamples(t=values[:, 0], gyr=values[:, 1:4], acc=values[:, 4:7],
                         mag=missing_as_nan(values[:, 7:10]) if len(used) > 7 else None)


def header_names(path, line, header):
    """The names of the header's fields; CsvFormatError unless t, gyro and acc are all named."""
    names = [name.strip() for name in header]
    if all(looks_numeric(name) for name in names):
        raise CsvFormatError(path, line, "missing header: the first line must name the columns, e.g. "
                             + ",".join((TIME,) + GYR + ACC + MAG))
    missing = [name for name in (TIME,) + GYR + ACC if name not in names]
    if missing:
        raise CsvFormatError(path, line, f"header lacks column(s) {','.join(missing)}")
    present_mag = [name for name in MAG if name in names]
    if present_mag and len(present_mag) < len(MAG):
        raise CsvFormatError(path, line, f"header names {','.join(present_mag)}: mx,my,mz come all three or not at all")
    duplicates = sorted({name for name in names if names.count(name) > 1})
    if duplicates:
        raise CsvFormatError(path, line, f"header repeats column(s) {','.join(duplicates)}")
    return names


def looks_numeric(text):
    """True if `text` reads as a float (used to tell a missing header from a malformed one)."""
    try:
        float(text)
    except ValueError:
        return False
    return True


def row_values(path, line, row, width, used):
    """The floats of one data row's `used` (name, position) fields, in that order; CsvFormatError if malformed."""
    if len(row) != width:
        raise CsvFormatError(path, line, f"expected {width} fields as in the header, got {len(row)}")
    return [field_value(path, line, name, row[position]) for name, position in used]


def field_value(path, line, name, text):
    """float(text); empty is NaN for a magnetometer column and an error elsewhere; non-numbers are errors."""
    text = text.strip()
    if not text and name in MAG:
        return np.nan
    try:
        return float(text)
    except ValueError:
        raise CsvFormatError(path, line, f"{text!r} is not a number" if text else "empty field", column=name) from None


def check_time_increases(path, t, lines):
    """CsvFormatError at the first timestamp that is not finite or not after the previous one."""
    finite = np.isfinite(t)
    increasing = np.concatenate([[True], t[1:] > t[:-1]])
    bad = np.flatnonzero(~(finite & increasing))
    if bad.size:
        k = bad[0]
        message = (f"time {t[k]} is not finite" if not finite[k]
                   else f"time {t[k]:.9g} s is not after the previous sample's {t[k - 1]:.9g} s")
        raise CsvFormatError(path, lines[k], message, column=TIME)


def missing_as_nan(mag):
    """mag with every row that has a NaN or inf component set entirely to NaN (a missing sample)."""
    mag = mag.copy()
    mag[~np.all(np.isfinite(mag), axis=1)] = np.nan
    return mag


def write_sensor_csv(path, t, gyr, acc, mag=None):
    """Write samples to `path` in the input format of `sepahrs run`, at full float precision."""
    columns = [np.asarray(t)[:, None], gyr, acc] + ([] if mag is None else [mag])
    with open(path, "w", newline="") as f:
        f.write(",".join((TIME,) + GYR + ACC + (() if mag is None else MAG)) + "\n")
        for row in np.hstack(columns):
            f.write(",".join(repr(float(x)) for x in row) + "\n")


def write_attitude_csv(out, t, result):
    """Write the estimator's result (quaternion, Euler angles, status per sample) as the output CSV to file `out`."""
    out.write(",".join(OUTPUT_HEADER) + "\n")
    euler_deg = np.degrees(result.euler)
    for t_k, q, euler, status in zip(t, result.quaternion, euler_deg, result.status):
        out.write(",".join(f"{x:.12g}" for x in (t_k, *q, *euler)) + f",{int(status)}\n")


def status_summary(status):
    """'N samples; k with MAG_MISSING, ...': how many samples carry each status flag."""
    counts = [(flag.name, int(np.count_nonzero(np.asarray(status) & flag))) for flag in Status if flag]
    flagged = [f"{count} with {name}" for name, count in counts if count]
    return f"{len(status)} samples" + ("; " + ", ".join(flagged) if flagged else ", all OK")
