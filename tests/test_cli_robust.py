"""The command line with bad input and real-world files: `sepahrs run` streams in chunks, keeps every
digit, never leaves a partial or overwritten file (nor replaces a device or FIFO, or the file standard input reads),
reads BOMs and standard input, reports each malformed input with file and line (exit 2, no traceback), ends with
status 141 when its reader leaves, shows its progress on a terminal; `evaluate` likewise for unreadable recordings;
parameters by name on both, strictly typed, choices in any case; `--version`; the help's status legend; `generate
--check`'s statuses; the demo without matplotlib, its folder ignored by git."""
import argparse
import io
import os
import re
import resource
import shutil
import stat
import subprocess
import sys
from importlib.metadata import version
from pathlib import Path

import numpy as np
import pytest
from scipy.io import savemat

import sepahrs as package
from sepahrs.runtime import Estimator, Params, Status
from sepahrs.tools import broad, console, csv_io, demo, evaluate
from sepahrs.tools.csv_io import read_sensor_csv, write_sensor_csv
from sepahrs.tools.simulate import SimulationSettings, simulate

from cli_helpers import HEADER, ROW, sepahrs, sepahrs_command


REPO = Path(__file__).resolve().parents[1]
@pytest.fixture(scope="module")
def recording():
    return simulate(SimulationSettings(duration=20.0, seed=11))


def output_values(path):
    """(N, len(OUTPUT_HEADER)) of an output CSV, read exactly."""
    return np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)


def data_rows(count):
    """`count` valid data rows 0.01 s apart."""
    return [f"{0.01 * k!r}" + ROW[4:] for k in range(count)]


def write_rows(path, count):
    """Write a CSV input of `count` valid data rows (data_rows) to `path`."""
    path.write_text("\n".join([HEADER] + data_rows(count)) + "\n")


def refused(tmp_path, capsys, data, *options):
    """The error message of `sepahrs run` on input bytes `data`, which must exit 2 without a traceback or output."""
    path = tmp_path / "in.csv"
    path.write_bytes(data)
    assert sepahrs("run", path, "-o", tmp_path / "out.csv", *options) == 2
    error = capsys.readouterr().err
    assert error.startswith("sepahrs run: error: ") and "Traceback" not in error
    assert sorted(os.listdir(tmp_path)) == ["in.csv"]  # no output, no temporary file left
    return error


# ---------------------------------------------------------------- run: precision and chunks

def test_epoch_timestamps_and_every_output_value_round_trip_exactly(tmp_path, recording):
    """Unix-epoch times at 1 kHz kept every digit (%.12g gave 201 distinct t for 2,000 rows)."""
    n = 2000
    t = 1.7e9 + np.arange(n) / 1000.0
    write_sensor_csv(tmp_path / "in.csv", t, recording.gyr[:n], recording.acc[:n], recording.mag[:n])
    assert sepahrs("run", tmp_path / "in.csv", "-o", tmp_path / "out.csv") == 0
    out = output_values(tmp_path / "out.csv")
    expected = Estimator().run(recording.gyr[:n], recording.acc[:n], recording.mag[:n], timestamps=t)
    assert np.array_equal(out[:, 0], t) and len(np.unique(out[:, 0])) == n
    assert np.array_equal(out[:, 1:5], expected.quaternion)
    assert np.array_equal(out[:, 5:8], np.degrees(expected.euler))


def test_a_run_in_chunks_equals_the_whole_run_bit_for_bit(tmp_path, recording, monkeypatch):
    monkeypatch.setattr(csv_io, "CHUNK_ROWS", 7)
    write_sensor_csv(tmp_path / "in.csv", recording.t, recording.gyr, recording.acc, recording.mag)
    with open(tmp_path / "in.csv", "rb") as stream:
        assert max(len(chunk.t) for chunk in csv_io.sensor_chunks("in.csv", stream)) == 7
    assert sepahrs("run", tmp_path / "in.csv", "-o", tmp_path / "out.csv") == 0
    expected = Estimator().run(recording.gyr, recording.acc, recording.mag, timestamps=recording.t)
    out = output_values(tmp_path / "out.csv")
    assert np.array_equal(out[:, 1:5], expected.quaternion) and np.array_equal(out[:, 8], expected.status)


def test_the_input_is_read_as_it_is_run_not_whole():
    """Bounded memory by design: the first chunk comes before the reader has gone further than it."""
    taken = []

    def lines():
        yield (HEADER + "\n").encode()
        for k in range(10 * csv_io.CHUNK_ROWS):
            taken.append(k)
            yield f"{k}{ROW[4:]}\n".encode()

    first = next(csv_io.sensor_chunks("big.csv", lines()))
    assert len(first.t) == csv_io.CHUNK_ROWS and len(taken) == csv_io.CHUNK_ROWS


# ---------------------------------------------------------------- run: files kept safe

def test_the_output_may_not_be_the_input(tmp_path, capsys, recording):
    write_sensor_csv(tmp_path / "in.csv", recording.t, recording.gyr, recording.acc, recording.mag)
    before = (tmp_path / "in.csv").read_bytes()
    os.link(tmp_path / "in.csv", tmp_path / "link.csv")
    for output in (tmp_path / "in.csv", tmp_path / "x" / ".." / "in.csv", tmp_path / "link.csv"):
        (tmp_path / "x").mkdir(exist_ok=True)
        assert sepahrs("run", tmp_path / "in.csv", "-o", output) == 2
        assert "the output file is the input file" in capsys.readouterr().err
    assert (tmp_path / "in.csv").read_bytes() == before


def test_a_write_error_part_way_leaves_no_partial_output(tmp_path, recording):
    """`ulimit -f 200` (200 KiB): the output (~400 KiB) fails to write; neither it nor its temporary file stays,
    and a previous output is left as it was."""
    write_sensor_csv(tmp_path / "in.csv", recording.t, recording.gyr, recording.acc, recording.mag)
    (tmp_path / "out.csv").write_text("previous output\n")
    limit = 200 * 1024

    def limited():
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))

    run = subprocess.run(sepahrs_command("run", tmp_path / "in.csv", "-o", tmp_path / "out.csv"),
                         preexec_fn=limited, capture_output=True, text=True, timeout=120)
    assert run.returncode == 2 and "Traceback" not in run.stderr
    assert f"sepahrs run: error: cannot write {tmp_path / 'out.csv'}: File too large" in run.stderr
    assert sorted(os.listdir(tmp_path)) == ["in.csv", "out.csv"]
    assert (tmp_path / "out.csv").read_text() == "previous output\n"


def run_in_subprocess(path, stdout, env=None):
    """The `sepahrs run path` process, its standard output to `stdout`, its standard error piped; environment `env`
    (None: this one)."""
    return subprocess.Popen(sepahrs_command("run", path), stdout=stdout, stderr=subprocess.PIPE, text=True, env=env)


def environment(unbuffered):
    """This process's environment with PYTHONUNBUFFERED=1 (python -u) if `unbuffered`, else without it."""
    env = {name: value for name, value in os.environ.items() if name != "PYTHONUNBUFFERED"}
    return {**env, "PYTHONUNBUFFERED": "1"} if unbuffered else env


@pytest.mark.skipif(not Path("/dev/full").exists(), reason="needs /dev/full (Linux)")
def test_a_full_standard_output_is_named(tmp_path):
    write_rows(tmp_path / "in.csv", 3)
    with open("/dev/full", "w") as full:
        run = run_in_subprocess(tmp_path / "in.csv", full)
        _, error = run.communicate(timeout=120)
    assert run.returncode == 2
    assert error == "sepahrs run: error: cannot write standard output: No space left on device\n"


def test_a_reader_that_leaves_early_ends_the_run_quietly(tmp_path):
    """`sepahrs run FILE | head -1`: the second chunk's output meets a closed pipe; the run ends as cat does, status
    141 (128 + SIGPIPE), nothing on standard error."""
    write_rows(tmp_path / "in.csv", csv_io.CHUNK_ROWS + 10)
    run = run_in_subprocess(tmp_path / "in.csv", subprocess.PIPE)
    assert run.stdout.readline().startswith("t,qw,")
    run.stdout.close()
    assert run.wait(timeout=120) == csv_io.BROKEN_PIPE_STATUS == 141
    assert run.stderr.read() == ""


@pytest.mark.parametrize("unbuffered", [False, True], ids=["buffered", "PYTHONUNBUFFERED"])
def test_a_reader_that_leaves_within_one_chunk_ends_the_run_with_status_141(tmp_path, unbuffered):
    """`sepahrs run FILE | head -2` on 60,000 rows, one chunk whose output (9 MB) no pipe holds: under
    PYTHONUNBUFFERED, sys.stdout lost the rest of the write the reader's leaving cut short, without an error, and
    the run printed its summary and exited 0."""
    write_rows(tmp_path / "in.csv", 60_000)
    run = run_in_subprocess(tmp_path / "in.csv", subprocess.PIPE, environment(unbuffered))
    assert run.stdout.readline().startswith("t,qw,") and run.stdout.readline().startswith("0.0,")
    run.stdout.close()
    assert run.wait(timeout=120) == csv_io.BROKEN_PIPE_STATUS
    assert run.stderr.read() == ""


@pytest.mark.parametrize("unbuffered", [False, True], ids=["buffered", "PYTHONUNBUFFERED"])
def test_a_reader_gone_before_a_small_output_ends_the_run_with_status_141(tmp_path, unbuffered):
    """10 rows, written at the final flush in one write that a pipe holds whole: a reader that leaves after 2 lines
    leaves after that write succeeded (status 0, as cat's); one gone before it fails the write, status 141, and
    Python's own flush at exit says nothing."""
    write_rows(tmp_path / "in.csv", 10)
    read_end, write_end = os.pipe()
    os.close(read_end)
    run = run_in_subprocess(tmp_path / "in.csv", write_end, environment(unbuffered))
    os.close(write_end)
    assert run.wait(timeout=120) == csv_io.BROKEN_PIPE_STATUS
    assert run.stderr.read() == ""


def test_a_fifo_output_is_written_straight_not_replaced_by_a_file(tmp_path):
    write_rows(tmp_path / "in.csv", 10)
    assert sepahrs("run", tmp_path / "in.csv", "-o", tmp_path / "out.csv") == 0
    os.mkfifo(tmp_path / "fifo")
    reader = os.open(tmp_path / "fifo", os.O_RDONLY | os.O_NONBLOCK)  # open, so the run's open for writing returns
    try:
        assert sepahrs("run", tmp_path / "in.csv", "-o", tmp_path / "fifo") == 0
        received = os.read(reader, 1 << 20)  # the output (1.6 KB) is in the FIFO's buffer
    finally:
        os.close(reader)
    assert received == (tmp_path / "out.csv").read_bytes()
    assert stat.S_ISFIFO(os.stat(tmp_path / "fifo").st_mode)
    assert sorted(os.listdir(tmp_path)) == ["fifo", "in.csv", "out.csv"]  # no temporary file left


def test_a_device_output_stays_a_device(tmp_path):
    """`-o /dev/null` as root made /dev/null a regular file; here a null device of our own, made with mknod."""
    write_rows(tmp_path / "in.csv", 10)
    try:
        os.mknod(tmp_path / "null", 0o666 | stat.S_IFCHR, os.stat(os.devnull).st_rdev)
    except (PermissionError, AttributeError):
        pytest.skip("making a device needs root (and os.mknod)")
    assert sepahrs("run", tmp_path / "in.csv", "-o", tmp_path / "null") == 0
    assert stat.S_ISCHR(os.stat(tmp_path / "null").st_mode)
    assert sorted(os.listdir(tmp_path)) == ["in.csv", "null"]


def test_standard_input_may_not_be_the_output(tmp_path):
    """`sepahrs run - -o in.csv < in.csv` replaced its input."""
    write_rows(tmp_path / "in.csv", 10)
    before = (tmp_path / "in.csv").read_bytes()
    with open(tmp_path / "in.csv", "rb") as stdin:
        run = subprocess.run(sepahrs_command("run", "-", "-o", tmp_path / "in.csv"), stdin=stdin,
                             capture_output=True, text=True, timeout=120)
    assert run.returncode == 2
    assert run.stderr == (f"sepahrs run: error: {tmp_path / 'in.csv'}: the output file is the input file; give "
                          "another -o\n")
    assert (tmp_path / "in.csv").read_bytes() == before


def test_a_malformed_line_after_the_first_chunks_leaves_no_output(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(csv_io, "CHUNK_ROWS", 7)
    rows = data_rows(60)
    rows[49] = rows[49].replace("9.8", "9.8x")
    error = refused(tmp_path, capsys, "\n".join([HEADER] + rows).encode())
    assert "in.csv:51: column 'az': '9.8x' is not a number" in error


def test_the_output_file_gets_the_permissions_of_a_new_file(tmp_path, recording):
    write_sensor_csv(tmp_path / "in.csv", recording.t, recording.gyr, recording.acc, recording.mag)
    assert sepahrs("run", tmp_path / "in.csv", "-o", tmp_path / "out.csv") == 0
    assert (tmp_path / "out.csv").stat().st_mode & 0o777 == csv_io.new_file_mode()


def test_a_replaced_output_file_keeps_its_permissions(tmp_path, recording):
    write_sensor_csv(tmp_path / "in.csv", recording.t, recording.gyr, recording.acc, recording.mag)
    (tmp_path / "out.csv").write_text("previous output\n")
    os.chmod(tmp_path / "out.csv", 0o750)  # never a new file's (0o666 less the umask)
    assert sepahrs("run", tmp_path / "in.csv", "-o", tmp_path / "out.csv") == 0
    assert stat.S_IMODE((tmp_path / "out.csv").stat().st_mode) == 0o750
    assert (tmp_path / "out.csv").read_text().startswith(",".join(csv_io.OUTPUT_HEADER) + "\n")


# ---------------------------------------------------------------- run: progress on a terminal

def stderr_on_a_terminal(*argv, setup=""):
    """(exit status, standard error) of a `sepahrs argv...` process (cli_helpers.sepahrs_command) whose standard
    error is a terminal (a pty), its line ends as written ("\\n", not the terminal's "\\r\\n")."""
    controller, terminal = os.openpty()
    run = subprocess.Popen(sepahrs_command(*argv, setup=setup), stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                           stderr=terminal)
    os.close(terminal)
    written = b""
    try:
        while chunk := os.read(controller, 65536):
            written += chunk
    except OSError:  # EIO: the process closed the terminal (Linux)
        pass
    os.close(controller)
    return run.wait(timeout=120), written.decode().replace("\r\n", "\n")


def progress_bars(text):
    """[(done, total)] of the progress lines of in.csv's bytes drawn in `text`, each once (not its redrawings)."""
    bars = re.findall(r"\r\[[#.]{30}\] (\d+)/(\d+) bytes of in\.csv", text)
    return list(dict.fromkeys((int(done), int(total)) for done, total in bars))


SMALL_CHUNKS = "import sepahrs.tools.csv_io as csv_io; csv_io.CHUNK_ROWS = 20; "


def test_run_shows_its_progress_on_a_terminal(tmp_path):
    """300 k rows ran ~16 s in silence; now a progress line as evaluate's, of the bytes run, at the start and after
    each chunk (here of 20 rows), the line ended before the summary."""
    write_rows(tmp_path / "in.csv", 50)
    status, error = stderr_on_a_terminal("run", tmp_path / "in.csv", "-o", tmp_path / "out.csv", setup=SMALL_CHUNKS)
    lines = (tmp_path / "in.csv").read_bytes().splitlines(keepends=True)
    size, chunk_ends = sum(map(len, lines)), [sum(map(len, lines[:1 + rows])) for rows in (20, 40)]
    assert status == 0
    assert progress_bars(error) == [(0, size)] + [(end, size) for end in chunk_ends] + [(size, size)]
    assert re.search(rf"{size}/{size} bytes of in\.csv *\nsepahrs run: 50 samples", error)


def test_an_error_after_the_progress_line_starts_a_line_of_its_own(tmp_path):
    rows = data_rows(50)
    rows[44] = rows[44].replace("9.8", "9.8x")
    (tmp_path / "in.csv").write_text("\n".join([HEADER] + rows) + "\n")
    status, error = stderr_on_a_terminal("run", tmp_path / "in.csv", "-o", tmp_path / "out.csv", setup=SMALL_CHUNKS)
    assert status == 2 and len(progress_bars(error)) == 3  # the start, after the first chunk, after the second
    assert re.search(r"bytes of in\.csv *\nsepahrs run: error: .*in\.csv:46: column 'az'", error)


class Terminal(io.StringIO):
    """A text stream that says it is a terminal."""

    def isatty(self):
        return True


def test_the_progress_line_shows_only_on_a_terminal_for_an_input_of_known_size(tmp_path, monkeypatch):
    (tmp_path / "in.csv").write_bytes(b"x" * 100)
    read_end, write_end = os.pipe()
    os.close(write_end)
    with open(tmp_path / "in.csv", "rb") as file, os.fdopen(read_end, "rb") as pipe:
        assert csv_io.progress_total(file) == 0  # standard error captured, no terminal
        monkeypatch.setattr(sys, "stderr", Terminal())
        assert csv_io.progress_total(file) == 100
        assert csv_io.progress_total(pipe) == csv_io.progress_total(io.BytesIO(b"x")) == 0


# ---------------------------------------------------------------- run: what real files hold

def test_a_utf8_bom_is_accepted(tmp_path, recording):
    write_sensor_csv(tmp_path / "plain.csv", recording.t, recording.gyr, recording.acc, recording.mag)
    (tmp_path / "bom.csv").write_bytes(b"\xef\xbb\xbf" + (tmp_path / "plain.csv").read_bytes())
    for name in ("plain", "bom"):
        assert sepahrs("run", tmp_path / f"{name}.csv", "-o", tmp_path / f"{name}.out") == 0
    assert (tmp_path / "bom.out").read_bytes() == (tmp_path / "plain.out").read_bytes()


def test_dash_reads_standard_input_and_writes_standard_output(tmp_path, recording, capsys, monkeypatch):
    write_sensor_csv(tmp_path / "in.csv", recording.t, recording.gyr, recording.acc, recording.mag)
    assert sepahrs("run", tmp_path / "in.csv", "-o", tmp_path / "out.csv") == 0
    capsys.readouterr()
    monkeypatch.setattr(sys, "stdin", io.TextIOWrapper(io.BytesIO((tmp_path / "in.csv").read_bytes())))
    assert sepahrs("run", "-", "-o", "-") == 0
    assert capsys.readouterr().out == (tmp_path / "out.csv").read_text()


def test_stdin_errors_are_named_stdin(capsys, monkeypatch):
    monkeypatch.setattr(sys, "stdin", io.TextIOWrapper(io.BytesIO(f"{HEADER}\n{ROW}\n0.0,x\n".encode())))
    assert sepahrs("run", "-") == 2
    assert "<stdin>:3: expected 10 fields" in capsys.readouterr().err


def test_a_one_row_file_is_accepted(tmp_path, capsys):
    (tmp_path / "in.csv").write_text(f"{HEADER}\n{ROW}\n")
    assert sepahrs("run", tmp_path / "in.csv", "-o", tmp_path / "out.csv") == 0
    out = output_values(tmp_path / "out.csv")
    expected = Estimator().run([[0.01, 0.02, 0.03]], [[0.1, 0.2, 9.8]], [[1.0, 18.0, -46.0]], dt=1.0)
    assert out.shape == (1, len(csv_io.OUTPUT_HEADER)) and np.array_equal(out[:, 1:5], expected.quaternion)
    assert not int(out[0, 8]) & Status.NOT_INITIALISED


# ---------------------------------------------------------------- run: malformed input, file and line

def test_an_unterminated_quote_is_reported_at_its_line(tmp_path, capsys):
    rows = data_rows(500)
    rows[10] = '"' + rows[10]  # line 12
    error = refused(tmp_path, capsys, "\n".join([HEADER] + rows).encode())
    assert re.search(r"in\.csv:12: .*unterminated quote", error)


def test_a_field_over_csvs_size_limit_is_reported_at_its_line(tmp_path, capsys):
    rows = data_rows(5)
    rows[2] = rows[2] + "0" * 200_000  # line 4, az of 200,000 digits
    error = refused(tmp_path, capsys, "\n".join([HEADER] + rows).encode())
    assert "in.csv:4: field larger than field limit" in error


def test_a_latin1_byte_is_reported_with_file_and_line(tmp_path, capsys):
    data = "\n".join([HEADER + ",note"] + [row + ",ok" for row in data_rows(6)]).encode()
    error = refused(tmp_path, capsys, data.replace(b"ok", "caf\u00e9".encode("latin-1"), 5))
    assert "in.csv:2: byte 0xe9 (the line's byte 50) is not UTF-8" in error


@pytest.mark.parametrize("text", ["9_0.81", "\u0669.81", "0x10", "1,5"])
def test_what_is_not_a_decimal_number_is_refused_naming_line_and_column(tmp_path, capsys, text):
    """float() takes underscores and non-ASCII digits; a CSV number does not."""
    rows = data_rows(3)
    rows[1] = rows[1].replace("9.8", f'"{text}"')
    error = refused(tmp_path, capsys, "\n".join([HEADER] + rows).encode())
    assert f"in.csv:3: column 'az': {text!r} is not a number" in error


# ---------------------------------------------------------------- parameters by name

def test_run_takes_any_parameter_by_name_and_keeps_its_aliases(tmp_path, recording):
    write_sensor_csv(tmp_path / "in.csv", recording.t, recording.gyr, recording.acc, recording.mag)
    assert sepahrs("run", tmp_path / "in.csv", "-o", tmp_path / "param.csv", "--param", "mag_rejection=no",
                   "--param", "tau_mag=4", "--param", "bias_clip=0") == 0
    assert sepahrs("run", tmp_path / "in.csv", "-o", tmp_path / "alias.csv", "--tau-mag", "4",
                   "--param", "mag_rejection=off", "--param", "bias_clip=0") == 0
    expected = Estimator(mag_rejection=False, tau_mag=4.0, bias_clip=0.0).run(
        recording.gyr, recording.acc, recording.mag, timestamps=recording.t)
    for name in ("param", "alias"):
        assert np.array_equal(output_values(tmp_path / f"{name}.csv")[:, 1:5], expected.quaternion), name


@pytest.mark.parametrize("options, named", [
    (["--param", "tau_mag=abc"], "tau_mag is a real number, not 'abc'"),
    (["--param", "tau_mag=9_0"], "tau_mag is a real number, not '9_0'"),
    (["--param", "mag_rejection=maybe"], "mag_rejection is a boolean"),
    (["--param", "field=5"], "unknown estimator parameter 'field'"),
    (["--tau-acc", "abc"], "tau_acc is a real number, not 'abc'"),
    (["--param", "scheme=columns", "--attitude", "quaternion"], "scheme"),
])
def test_run_refuses_a_bad_parameter_naming_it_and_its_type(tmp_path, capsys, options, named):
    error = refused(tmp_path, capsys, f"{HEADER}\n{ROW}\n".encode(), *options)
    assert named in error


@pytest.mark.parametrize("name, value, accepted", [
    ("mag_rejection", "no", False), ("mag_rejection", "Off", False), ("mag_rejection", " YES ", True),
    ("mag_rejection", np.bool_(False), False), ("tau_acc", np.float32(2.5), 2.5), ("tau_acc", np.int64(2), 2.0)])
def test_estimator_parameters_are_converted_strictly(name, value, accepted):
    converted = getattr(Estimator(**{name: value}).params, name)
    assert converted == accepted and type(converted) is type(accepted)


def test_choices_are_taken_in_any_case_as_their_lower_case_names():
    """Estimator(frame="NED") was refused."""
    params = Estimator(frame="NED", scheme="Orthogonal", attitude=" DCM ").params
    assert (params.frame, params.scheme, params.attitude) == ("ned", "orthogonal", "dcm")


def test_run_takes_choices_in_any_case(tmp_path, recording):
    write_sensor_csv(tmp_path / "in.csv", recording.t, recording.gyr, recording.acc, recording.mag)
    assert sepahrs("run", tmp_path / "in.csv", "-o", tmp_path / "lower.csv", "--scheme", "unseparated",
                   "--attitude", "quaternion", "--param", "frame=ned") == 0
    assert sepahrs("run", tmp_path / "in.csv", "-o", tmp_path / "upper.csv", "--scheme", "UNSEPARATED",
                   "--attitude", "Quaternion", "--param", "frame=NED") == 0
    expected = Estimator(scheme="unseparated", attitude="quaternion", frame="ned").run(
        recording.gyr, recording.acc, recording.mag, timestamps=recording.t)
    assert (tmp_path / "upper.csv").read_bytes() == (tmp_path / "lower.csv").read_bytes()
    assert np.array_equal(output_values(tmp_path / "upper.csv")[:, 1:5], expected.quaternion)


@pytest.mark.parametrize("arguments, error, message", [
    ({"mag_rejection": "nope"}, ValueError, "mag_rejection is a boolean"),
    ({"mag_rejection": 1.0}, ValueError, "mag_rejection is a boolean"),
    ({"tau_acc": None}, ValueError, "tau_acc is a real number, not None"),
    ({"tau_acc": "9_0"}, ValueError, "tau_acc is a real number"),
    ({"tau_acc": np.True_}, ValueError, "tau_acc is a real number"),
    ({"field": 5}, TypeError, "unknown estimator parameter(s) field"),
    ({"frame": "North"}, ValueError, "frame must be one of enu, ned, nwu, not 'North'"),
    ({"frame": 1}, ValueError, "frame must be one of enu, ned, nwu, not 1"),
])
def test_estimator_refuses_a_value_naming_its_parameter_and_type(arguments, error, message):
    with pytest.raises(error, match=re.escape(message)):
        Estimator(**arguments)


# ---------------------------------------------------------------- version, help

def test_version_is_the_packages(capsys):
    declared = re.search(r'^version = "(.+)"', (REPO / "pyproject.toml").read_text(), flags=re.M).group(1)
    assert sepahrs("--version") == 0
    assert capsys.readouterr().out.strip() == f"sepahrs {declared}"
    assert package.__version__ == version("sepahrs") == declared


def test_run_help_lists_every_status_flag(capsys):
    assert sepahrs("run", "--help") == 0
    legend = " ".join(capsys.readouterr().out.split())
    for flag in Status:
        if flag:
            assert f"{int(flag)} {flag.name}" in legend


# ---------------------------------------------------------------- generate --check

@pytest.mark.parametrize("module", ["casadi", "sympy"])
def test_generate_check_that_cannot_check_exits_2_not_1_as_for_stale_files(module):
    """Without CasADi or SymPy, `generate --check` exited 1, as for stale files; CI could not tell them apart."""
    run = subprocess.run(sepahrs_command("generate", "--check", setup=f"import sys; sys.modules[{module!r}] = None; "),
                         capture_output=True, text=True, timeout=120)
    assert run.returncode == 2
    assert run.stderr == f"sepahrs generate: needs {module}, the model's: pip install 'sepahrs[derive]'\n"


def test_generate_check_exits_1_for_stale_files(tmp_path, capsys):
    assert sepahrs("generate", "--check", "--out", tmp_path) == 1  # an empty folder: every file missing
    assert "stale" in capsys.readouterr().err


# ---------------------------------------------------------------- evaluate

def test_evaluate_takes_dt_from_a_csvs_timestamps_as_run_does(tmp_path, recording, rng):
    """Jittered timestamps: evaluate's estimate is run's output to the bit (it was dt = 1 / median step)."""
    t = recording.t + rng.uniform(0.0, 0.004, len(recording.t))
    write_sensor_csv(tmp_path / "in.csv", t, recording.gyr, recording.acc, recording.mag)
    lines = (tmp_path / "in.csv").read_text().splitlines()
    reference = [",".join(map(repr, q)) for q in recording.quaternion_true.tolist()]
    (tmp_path / "trial.csv").write_text("\n".join([lines[0] + ",ref_w,ref_x,ref_y,ref_z"]
                                                  + [f"{a},{b}" for a, b in zip(lines[1:], reference)]) + "\n")
    assert sepahrs("run", tmp_path / "trial.csv", "-o", tmp_path / "out.csv") == 0
    trial = broad.load_trial(tmp_path / "trial.csv")
    quaternion = evaluate.sepahrs_estimate(Params().scheme, Params().attitude, {})(trial)
    assert np.array_equal(quaternion, output_values(tmp_path / "out.csv")[:, 1:5])


def valid_mat_bytes(tmp_path):
    savemat(tmp_path / "whole.mat", {"imu_gyr": np.zeros((5, 3)), "sampling_rate": 100.0})
    return (tmp_path / "whole.mat").read_bytes()


@pytest.mark.parametrize("name, content, message", [
    ("cut.mat", lambda tmp_path, rng: valid_mat_bytes(tmp_path)[:100], "cannot read as a MATLAB file"),
    ("noise.mat", lambda tmp_path, rng: rng.bytes(100), "cannot read as a MATLAB file"),
    ("noise.hdf5", lambda tmp_path, rng: rng.bytes(100), "cannot read as HDF5"),
    ("latin1.csv", lambda tmp_path, rng: f"{HEADER}\n{ROW}\xe9\n".encode("latin-1"), "latin1.csv:2: byte 0xe9"),
])
def test_evaluate_refuses_an_unreadable_file_naming_it(tmp_path, capsys, rng, name, content, message):
    (tmp_path / "data").mkdir()
    (tmp_path / "data" / name).write_bytes(content(tmp_path, rng))
    assert sepahrs("evaluate", tmp_path / "data" / name) == 2
    error = capsys.readouterr().err
    assert message in error and name in error and "Traceback" not in error


@pytest.mark.parametrize("module, name", [("scipy.io", "t.mat"), ("h5py", "t.hdf5")])
def test_evaluate_without_the_reader_installed_says_what_to_install(tmp_path, capsys, monkeypatch, module, name):
    (tmp_path / name).write_bytes(b"")
    monkeypatch.setitem(sys.modules, module, None)  # import fails as if not installed
    assert sepahrs("evaluate", tmp_path / name) == 2
    error = capsys.readouterr().err
    assert f"{name}: reading {Path(name).suffix} files needs {module.partition('.')[0]}" in error
    assert "pip install 'sepahrs[data]'" in error and "Traceback" not in error


# ---------------------------------------------------------------- demo, shared printers

def test_demo_without_matplotlib_prints_its_table_and_a_note_and_succeeds(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "matplotlib", None)
    assert sepahrs("demo", "--out", tmp_path, "--duration", 5) == 0
    out = capsys.readouterr().out
    assert "| dcm/orthogonal " in out and "the plot needs matplotlib" in out
    assert not (tmp_path / "demo.png").exists() and (tmp_path / "recording.csv").exists()


@pytest.mark.skipif(shutil.which("git") is None or not (REPO / ".git").exists(), reason="needs git and a clone")
def test_the_demos_default_folder_is_ignored_by_git():
    """`sepahrs demo` in the checkout wrote sepahrs-demo/ there, untracked and not ignored."""
    parser = argparse.ArgumentParser()
    demo.add_arguments(parser)
    folder = parser.parse_args([]).out
    assert not folder.is_absolute()
    run = subprocess.run(["git", "-C", REPO, "check-ignore", "-q", folder / "demo.png"], timeout=60)
    assert run.returncode == 0


def test_evaluate_and_demo_share_one_progress_line_and_one_table_formatter():
    assert evaluate.progress is demo.progress is console.progress
    assert evaluate.markdown_table is demo.markdown_table is console.markdown_table
    assert console.markdown_table(["name", "x"], [["a", "1.5"], ["long name", "22.25"]]).splitlines() == [
        "| name      |     x |", "|-----------|------:|", "| a         |   1.5 |", "| long name | 22.25 |"]


def test_read_sensor_csv_reads_the_extra_columns_asked_for(tmp_path):
    (tmp_path / "in.csv").write_text(f"{HEADER},ref_w,note\n{ROW},0.5,a\n{'0.01' + ROW[4:]},,b\n")
    samples = read_sensor_csv(tmp_path / "in.csv", extra=("ref_w", "movement"))
    assert list(samples.extra) == ["ref_w"] and np.array_equal(samples.extra["ref_w"], [0.5, np.nan], equal_nan=True)
