"""`sepahrs run FILE.csv`: the estimator on a CSV recording, attitude out as CSV.

Input format (one sample per line, comma separated, UTF-8 with or without a BOM; FILE.csv `-`
reads standard input):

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
- Numbers are decimal (1.5, -2e-3, nan, inf); blank lines are skipped.

A malformed file (not UTF-8, no header, a wrong number of fields, text that is not a
number, an unterminated quote, time not increasing) is refused with an error naming the
file, line and column, exit code 2, and no output file is left behind: the output is
written to a temporary file beside it, renamed only once the whole input has run (with
the permissions of the file it replaces); an output that is not a regular file (a device
such as /dev/null, a FIFO) is written straight. The file is read, run and written in
chunks, so memory stays bounded for any length; while it runs, a progress line of the
bytes run shows on standard error if that is a terminal and the input's size is known.
With --offline the whole recording is read into memory first (the progress line then
counts the bytes read) and smoothed in one call, Estimator.smooth: the filter run forward
and time-reversed, the tilt of each sample from the samples before and after it; a second
progress line on a terminal counts the samples smoothed and written.
A reader of standard output that leaves early (`sepahrs run FILE | head`) ends the run
quietly with status 141, as cat's. A gyroscope that looks to be in deg/s or an accelerometer
in g (sepahrs.runtime.UnitWarning) is told once, on standard error, as the run ends; the
output is the same.

Output (to -o OUT.csv, or standard output for none or `-`; never the input file, by any
name or as standard input), one line per input sample, every number at full precision
(it reads back exactly):

    t,qw,qx,qy,qz,heading_deg,pitch_deg,roll_deg,status,roll_zyx_deg,pitch_zyx_deg,yaw_zyx_deg

q = [qw qx qy qz] rotates body -> ENU (scalar first; -> NED or NWU with --param frame=ned or nwu); heading (clockwise from magnetic
north), pitch (about body X) and roll (about body Y) in degrees, the paper's eq. (2), whatever the frame;
status = the sum of the estimator's flags, sepahrs.runtime.Status; roll_zyx, pitch_zyx and
yaw_zyx in degrees, the aerospace ZYX angles of q in its frame (R(q) = Rz(yaw) Ry(pitch) Rx(roll); with
frame=ned, yaw is clockwise from magnetic north), after status so that every earlier column keeps its place.
Status flags:
"""
import argparse
import contextlib
import csv
import itertools
import os
import stat
import sys
import tempfile
import warnings
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from sepahrs.runtime import Estimator, Params, Status, UnitWarning
from sepahrs.runtime.params import PARAMETERS, coerced, number
from sepahrs.tools.console import add_form_arguments, add_param_argument, parsed_params, progress

TIME = "t"
GYR = ("gx", "gy", "gz")
ACC = ("ax", "ay", "az")
MAG = ("mx", "my", "mz")
OUTPUT_HEADER = ("t", "qw", "qx", "qy", "qz", "heading_deg", "pitch_deg", "roll_deg", "status", "roll_zyx_deg",
                 "pitch_zyx_deg", "yaw_zyx_deg")
STANDARD_STREAM = "-"
BROKEN_PIPE_STATUS = 141  # 128 + SIGPIPE: a shell's status of a command whose reader left
CHUNK_ROWS = 65536  # samples read, run and written at a time (at least 2: a first chunk of one is the recording)
SMOOTHED_LABEL = "samples smoothed and written"  # run --offline's progress line
ALIASES = ("tau_acc", "tau_mag")  # parameters with an option of their own (--tau-acc X as --param tau_acc=X)


class CsvFormatError(ValueError):
    """A malformed CSV input; the message names the file, line and (where known) column."""

    def __init__(self, path, line, message, column=None):
        where = f"{path}:{line}" + (f": column {column!r}" if column else "")
        super().__init__(f"{where}: {message}")
        self.line, self.column = line, column


@dataclass(frozen=True)
class SensorSamples:
    """The samples of a CSV recording (or of a chunk of it)."""
    t: np.ndarray         # (N,) s
    gyr: np.ndarray       # (N, 3) rad/s
    acc: np.ndarray       # (N, 3) m/s²
    mag: np.ndarray       # (N, 3) any unit, NaN rows = missing, or None without mag columns
    extra: dict = field(default_factory=dict)  # {name: (N,)} of the other columns asked for, NaN where empty


def add_arguments(parser):
    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    parser.epilog = __doc__.split("\n", 2)[2] + status_legend()
    parser.add_argument("file", metavar="FILE.csv", help="input recording (format below); - for standard input")
    parser.add_argument("-o", "--output", metavar="OUT.csv",
                        help="output file (default, or -: standard output)")
    add_form_arguments(parser)
    add_param_argument(parser)
    parser.add_argument("--offline", action="store_true",
                        help="smooth the recording (Estimator.smooth: forward and time-reversed) instead of running "
                             "it causally; holds the whole recording in memory")
    for name, metavar in zip(ALIASES, "XY"):
        parser.add_argument("--" + name.replace("_", "-"), dest=name, metavar=metavar,
                            help=f"the same as --param {name}={metavar} ({PARAMETERS[name][1]}, default "
                                 f"{getattr(Params, name):g})")


def status_legend():
    """A line per status flag: its value and name."""
    return "".join(f"{int(flag):7d} {flag.name}\n" for flag in Status if flag)


def main(args):
    path = "<stdin>" if args.file == STANDARD_STREAM else args.file
    try:
        estimator = Estimator(**run_params(args))
        check_output_is_not_input(args.file, args.output)
        with unit_warnings_told(), input_stream(args.file) as stream, output_stream(args.output) as out, \
                contextlib.closing(chunks_with_progress(sensor_chunks(path, stream), stream, path)) as chunks:
            runs = smoothed_runs(estimator, chunks) if args.offline else attitude_runs(estimator, chunks)
            written, counts = write_attitude_csv(out, runs)
    except BrokenPipeError:  # the reader of standard output stopped (sepahrs run FILE | head): end as cat does
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())  # no second error at exit's flush
        return BROKEN_PIPE_STATUS
    except (OSError, ValueError) as error:
        print(f"sepahrs run: error: {error}", file=sys.stderr)
        return 2
    print(f"sepahrs run: {status_summary(written, counts)}", file=sys.stderr)
    return 0


@contextlib.contextmanager
def unit_warnings_told():
    """A context manager that holds back the warnings of its block and, as the block ends (after the progress
    line), tells each UnitWarning on standard error as "sepahrs run: warning: ..." and shows the others as
    usual."""
    try:
        with warnings.catch_warnings(record=True) as caught:
            yield
    finally:
        for warning in caught:
            if issubclass(warning.category, UnitWarning):
                print(f"sepahrs run: warning: {warning.message}", file=sys.stderr)
            else:
                warnings.showwarning(warning.message, warning.category, warning.filename, warning.lineno)


def run_params(args):
    """The Estimator's parameters of the options: --scheme, --attitude, the aliases, then every --param."""
    aliases = {name: coerced(name, getattr(args, name)) for name in ALIASES if getattr(args, name) is not None}
    return {"scheme": args.scheme, "attitude": args.attitude, **aliases, **parsed_params(args.param)}


def check_output_is_not_input(input_path, output_path):
    """ValueError if the output file is the input file (by any path or link; for input '-', the file standard
    input reads). Only a regular file is replaced, so only a regular file is checked."""
    if output_path in (None, STANDARD_STREAM) or not os.path.isfile(output_path):
        return
    source = os.fstat(0) if input_path == STANDARD_STREAM else os.stat(input_path)
    if os.path.samestat(source, os.stat(output_path)):
        raise ValueError(f"{output_path}: the output file is the input file; give another -o")


def input_stream(path):
    """A context manager giving the input as a binary stream: the file `path`, or standard input for '-'."""
    return contextlib.nullcontext(sys.stdin.buffer) if path == STANDARD_STREAM else open(path, "rb")


@contextlib.contextmanager
def output_stream(path):
    """A context manager giving a NamedOutput for the output, closed when the block ends: standard output for None
    or '-'; a file that is there and not a regular file (a device such as /dev/null, a FIFO) written straight; else
    a temporary file beside `path` that replaces `path` once the block ends without error and is removed
    otherwise."""
    if path in (None, STANDARD_STREAM):
        with contextlib.closing(NamedOutput(standard_output(), "standard output")) as out:
            yield out
    elif os.path.exists(path) and not os.path.isfile(path):
        with contextlib.closing(NamedOutput(named_errors(path, open, path, "w", newline=""), path)) as out:
            yield out
    else:
        with replacing_output(path) as out:
            yield out


def standard_output():
    """Standard output as a buffered text stream of its own on file descriptor 1 (closing it leaves the descriptor
    open): under python -u or PYTHONUNBUFFERED, sys.stdout loses the rest of a write that a reader leaving cuts
    short, without an error. sys.stdout itself where it has no descriptor (a test's capture)."""
    sys.stdout.flush()
    try:
        descriptor = sys.stdout.fileno()
    except (OSError, ValueError):  # io.UnsupportedOperation
        return sys.stdout
    return open(descriptor, "w", newline="", closefd=False)


@contextlib.contextmanager
def replacing_output(path):
    """A context manager giving a NamedOutput on a temporary file beside `path` that replaces `path`, with the
    permissions of the file it replaces (a new file's if none), once the block ends without error, and is removed
    otherwise."""
    target = Path(path).resolve()
    mode = stat.S_IMODE(target.stat().st_mode) if target.is_file() else new_file_mode()
    handle, temporary = named_errors(path, tempfile.mkstemp, dir=target.parent, prefix=f".{target.name}.",
                                     suffix=".part")
    try:
        with contextlib.closing(NamedOutput(open(handle, "w", newline=""), path)) as out:
            yield out
        os.chmod(temporary, mode)
        named_errors(path, os.replace, temporary, target)
    except BaseException:
        os.unlink(temporary)
        raise


class NamedOutput:
    """A text stream whose write errors name it ("cannot write OUT.csv: No space left on device"); a broken pipe
    stays a BrokenPipeError, for main to end quietly. Closing it leaves sys.stdout open, only flushed."""

    def __init__(self, stream, name):
        self.stream, self.name = stream, name

    def write(self, text):
        return named_errors(self.name, self.stream.write, text)

    def flush(self):
        named_errors(self.name, self.stream.flush)

    def close(self):
        named_errors(self.name, self.stream.flush if self.stream is sys.stdout else self.stream.close)


def named_errors(name, operation, *arguments, **keywords):
    """operation(*arguments, **keywords), an OSError of it raised as "cannot write NAME: reason" (a BrokenPipeError
    as it is)."""
    try:
        return operation(*arguments, **keywords)
    except BrokenPipeError:
        raise
    except OSError as error:
        raise OSError(f"cannot write {name}: {error.strerror}") from None


def new_file_mode():
    """The permissions open() gives a new file: 0o666 less the umask."""
    umask = os.umask(0)
    os.umask(umask)
    return 0o666 & ~umask


def attitude_runs(estimator, chunks):
    """(t, Result) of the estimator run on each chunk of SensorSamples in turn, each dt from the timestamps
    (run_timing)."""
    for k, samples in enumerate(chunks):
        yield samples.t, estimator.run(samples.gyr, samples.acc, samples.mag, **run_timing(estimator, samples, k == 0))


def smoothed_runs(estimator, chunks):
    """(t, Result) per CHUNK_ROWS samples of Estimator.smooth on the whole recording, the chunks of SensorSamples
    joined, each dt from the timestamps (run_timing): written in chunks as a run's, so the output's text never
    holds the whole recording. On a terminal, a progress line of the samples written, drawn before the smoothing
    and after each chunk; a line left unfinished (the smoothing failed or the writer stopped) is ended."""
    samples = joined_samples(list(chunks))
    total, shown = len(samples.t), sys.stderr.isatty()
    done = 0
    try:
        if shown:
            progress(done, total, SMOOTHED_LABEL)
        result = estimator.smooth(samples.gyr, samples.acc, samples.mag, **run_timing(estimator, samples))
        for start in range(0, total, CHUNK_ROWS):
            rows = slice(start, start + CHUNK_ROWS)
            yield samples.t[rows], result[rows]
            done = min(start + CHUNK_ROWS, total)
            if shown:
                progress(done, total, SMOOTHED_LABEL)
    except BaseException:
        if shown and done < total:
            sys.stderr.write("\n")
        raise


def run_timing(estimator, samples, first=True):
    """The timing keyword of a run on SensorSamples: {"timestamps": t}; for a recording of one sample (the `first`
    chunk), which only initialises the attitude, {"dt": 1 s, or dt_max if less}."""
    if first and len(samples.t) == 1:
        return {"dt": min(1.0, estimator.params.dt_max)}
    return {"timestamps": samples.t}


def chunks_with_progress(chunks, stream, path):
    """The SensorSamples `chunks` read from binary `stream` of file `path`, with the progress line
    (console.progress) of the bytes of `stream` run drawn at the start and after each chunk, if progress_total
    gives a size; a line left unfinished (the chunks failed or their reader stopped) is ended."""
    total = progress_total(stream)
    if not total:
        yield from chunks
        return
    label, done = f"bytes of {Path(path).name}", 0
    progress(done, total, label)
    try:
        for samples in chunks:
            yield samples
            done = stream.tell()
            if done < total:  # the whole is drawn, ending the line, once the chunks end
                progress(done, total, label)
    except BaseException:
        sys.stderr.write("\n")
        raise
    progress(total, total, label)


def progress_total(stream):
    """The size in bytes of the input `stream` for the progress line: its file's, if standard error is a terminal
    and `stream` reads a regular file; else 0 (no progress line)."""
    if not sys.stderr.isatty():
        return 0
    try:
        status = os.fstat(stream.fileno())
    except (OSError, ValueError):  # io.UnsupportedOperation: a stream of no file
        return 0
    return status.st_size if stat.S_ISREG(status.st_mode) else 0


def read_sensor_csv(path, extra=()):
    """SensorSamples of the CSV file at `path` (format in the module docstring), with the columns of `extra` the
    header names (empty = NaN) in .extra; CsvFormatError if malformed."""
    with open(path, "rb") as stream:
        return joined_samples(list(sensor_chunks(path, stream, extra)))


def joined_samples(chunks):
    """One SensorSamples of the consecutive SensorSamples `chunks` (at least one)."""
    def joined(parts):
        return None if parts[0] is None else np.concatenate(parts)

    return SensorSamples(t=joined([c.t for c in chunks]), gyr=joined([c.gyr for c in chunks]),
                         acc=joined([c.acc for c in chunks]), mag=joined([c.mag for c in chunks]),
                         extra={name: joined([c.extra[name] for c in chunks]) for name in chunks[0].extra})


def sensor_chunks(path, stream, extra=()):
    """SensorSamples of the CSV text of file `path` read from the binary `stream`, CHUNK_ROWS samples at a time
    (with `extra` as read_sensor_csv); CsvFormatError at the first malformed line."""
    records = csv_records(path, text_lines(path, stream))
    first = next(records, None)
    if first is None:
        raise CsvFormatError(path, 1, "empty file, expected a header line " + ",".join((TIME,) + GYR + ACC + MAG))
    header = header_names(path, *first)
    names = (TIME,) + GYR + ACC + (MAG if MAG[0] in header else ()) + tuple(n for n in extra if n in header)
    used = [(name, header.index(name)) for name in names]
    previous = -np.inf  # s, the time of the sample before the chunk
    while True:
        lines, values = chunk_values(path, records, len(header), used)
        if not lines:
            break
        check_time_increases(path, values[:, 0], lines, previous)
        previous = values[-1, 0]
        yield SensorSamples(t=values[:, 0], gyr=values[:, 1:4], acc=values[:, 4:7],
                            mag=missing_as_nan(values[:, 7:10]) if MAG[0] in names else None,
                            extra={name: values[:, k] for k, name in enumerate(names) if name in extra})
    if previous == -np.inf:  # no sample came
        raise CsvFormatError(path, first[0], "header only, no samples")


def text_lines(path, stream):
    """The lines of the binary `stream` of file `path` as text: UTF-8, a BOM at the start dropped; CsvFormatError
    at a line that is not UTF-8."""
    for line_number, raw in enumerate(stream, 1):
        try:
            line = raw.decode("utf-8")
        except UnicodeDecodeError as error:
            raise CsvFormatError(path, line_number, f"byte 0x{raw[error.start]:02x} (the line's byte {error.start + 1})"
                                 " is not UTF-8 (save the file as UTF-8)") from None
        yield line.removeprefix("\ufeff") if line_number == 1 else line


def csv_records(path, lines):
    """(line, fields) of each record of CSV text `lines` that is not blank, at the line it starts on; CsvFormatError
    for a record csv cannot read (a field over its size limit, text after a closing quote) or that runs over
    lines (a quote left open)."""
    reader = csv.reader(lines, strict=True)
    start = 1
    while True:
        try:
            row = next(reader, None)
        except csv.Error as error:
            raise CsvFormatError(path, start, f"{error}{quote_hint(start, reader.line_num)}") from None
        if row is None:
            return
        if reader.line_num > start:
            raise CsvFormatError(path, start, f"a quoted field runs on{quote_hint(start, reader.line_num)}")
        if any(map(str.strip, row)):
            yield start, row
        start = reader.line_num + 1


def quote_hint(start, end):
    """' to line N (an unterminated quote?)' for a record read from line `start` to `end`; '' for one line."""
    return f" to line {end} (an unterminated quote?)" if end > start else ""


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
    """True if `text` reads as a number (used to tell a missing header from a malformed one)."""
    try:
        number(text)
    except ValueError:
        return False
    return True


def chunk_values(path, records, width, used):
    """(lines, (n, len(used)) floats) of the next CHUNK_ROWS `records` (line, fields) of a `width`-field header
    (none left: n = 0): the `used` (name, position) fields of each, in that order; CsvFormatError if malformed."""
    lines, values = [], []
    for line, row in itertools.islice(records, CHUNK_ROWS):
        lines.append(line)
        values.append(row_values(path, line, row, width, used))
    return lines, np.array(values).reshape(len(values), len(used))


def row_values(path, line, row, width, used):
    """The floats of one data row's `used` (name, position) fields, in that order; CsvFormatError if malformed."""
    if len(row) != width:
        raise CsvFormatError(path, line, f"expected {width} fields as in the header, got {len(row)}")
    return [field_value(path, line, name, row[position]) for name, position in used]


def field_value(path, line, name, text):
    """The number in `text` (runtime.params.number: decimal, no underscores); empty is NaN except in the time,
    gyroscope and accelerometer columns, where it is an error, as is anything that is not a number."""
    try:
        return number(text)
    except ValueError:
        pass
    text = text.strip()
    if not text and name not in (TIME,) + GYR + ACC:
        return np.nan
    raise CsvFormatError(path, line, f"{text!r} is not a number" if text else "empty field", column=name)


def check_time_increases(path, t, lines, previous):
    """CsvFormatError at the first timestamp that is not finite or not after the one before (for the first: the
    time `previous`, s)."""
    finite = np.isfinite(t)
    before = np.concatenate([[previous], t[:-1]])
    bad = np.flatnonzero(~(finite & (t > before)))
    if bad.size:
        k = bad[0]
        time, time_before = float(t[k]), float(before[k])
        message = (f"time {time!r} is not finite" if not finite[k]
                   else f"time {time!r} s is not after the previous sample's {time_before!r} s")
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
        for row in np.hstack(columns).tolist():
            f.write(",".join(map(repr, row)) + "\n")


def write_attitude_csv(out, runs):
    """Write the output CSV of `runs`, (t, Result) per chunk, to file `out`, the header with the first chunk (so an
    input refused at once writes nothing); returns (samples written, {flag name: samples carrying it})."""
    samples, counts = 0, Counter()
    for t, result in runs:
        out.write(("" if samples else ",".join(OUTPUT_HEADER) + "\n") + attitude_lines(t, result))
        samples += len(t)
        counts.update(flag_counts(result.status))
    return samples, counts


def attitude_lines(t, result):
    """The output CSV's lines of one chunk: time, quaternion and the paper's Euler angles (deg) at full precision,
    status, then the ZYX angles (deg) at full precision."""
    values = np.column_stack([t, result.quaternion, np.degrees(result.euler)]).tolist()
    zyx = np.degrees(result.euler_zyx).tolist()
    return "".join(f"{','.join(map(repr, row))},{status},{','.join(map(repr, angles))}\n"
                   for row, status, angles in zip(values, result.status.tolist(), zyx))


def flag_counts(status):
    """{flag name: how many of the samples' `status` carry it} for every status flag."""
    return {flag.name: int(np.count_nonzero(status & flag)) for flag in Status if flag}


def status_summary(samples, counts):
    """'N samples; k with MAG_MISSING, ...' from the count of samples carrying each status flag."""
    flagged = [f"{count} with {name}" for name, count in counts.items() if count]
    return f"{samples} samples" + ("; " + ", ".join(flagged) if flagged else ", all OK")
