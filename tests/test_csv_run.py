"""`sepahrs run FILE.csv`: the documented CSV format in and out, and line-numbered errors for malformed input."""
from dataclasses import replace

import numpy as np
import pytest

from sepahrs.runtime import Estimator, Status
from sepahrs.tools.csv_io import OUTPUT_HEADER, CsvFormatError, read_sensor_csv, write_sensor_csv
from sepahrs.tools.metrics import error_angles
from sepahrs.tools.simulate import SimulationSettings, simulate

from cli_helpers import HEADER, ROW, read_output, sepahrs


@pytest.fixture(scope="module")
def recording():
    return simulate(SimulationSettings(duration=5.0, seed=7))


def expected_result(recording, mag, **options):
    return Estimator(**options).run(recording.gyr, recording.acc, mag, timestamps=recording.t)


def write_lines(tmp_path, *lines):
    path = tmp_path / "in.csv"
    path.write_text("\n".join(lines) + "\n")
    return path


def test_run_writes_the_estimators_attitude_for_every_sample(tmp_path, recording):
    write_sensor_csv(tmp_path / "in.csv", recording.t, recording.gyr, recording.acc, recording.mag)
    assert sepahrs("run", tmp_path / "in.csv", "-o", tmp_path / "out.csv") == 0
    header, out = read_output(tmp_path / "out.csv")
    expected = expected_result(recording, recording.mag)
    assert header == list(OUTPUT_HEADER)
    assert np.allclose(out[:, 0], recording.t, rtol=1e-12, atol=0)
    assert np.allclose(out[:, 1:5], expected.quaternion, rtol=0, atol=1e-11)
    assert np.allclose(out[:, 5:8], np.degrees(expected.euler), rtol=1e-11, atol=1e-9)
    assert np.array_equal(out[:, 8], expected.status)
    errors = error_angles(out[:, 1:5], recording.quaternion_true)
    assert np.degrees(np.max(errors["inclination"])) < 2.0
    assert np.degrees(np.max(errors["heading"])) < 5.0


def test_run_without_output_file_writes_to_standard_output(tmp_path, recording, capsys):
    write_sensor_csv(tmp_path / "in.csv", recording.t, recording.gyr, recording.acc, recording.mag)
    assert sepahrs("run", tmp_path / "in.csv", "-o", tmp_path / "out.csv") == 0
    capsys.readouterr()
    assert sepahrs("run", tmp_path / "in.csv") == 0
    captured = capsys.readouterr()
    assert captured.out == (tmp_path / "out.csv").read_text()
    assert f"{len(recording.t)} samples" in captured.err


def test_run_passes_scheme_attitude_and_time_constants(tmp_path, recording):
    write_sensor_csv(tmp_path / "in.csv", recording.t, recording.gyr, recording.acc, recording.mag)
    assert sepahrs("run", tmp_path / "in.csv", "-o", tmp_path / "out.csv", "--scheme", "unseparated",
                   "--attitude", "quaternion", "--tau-acc", "1.5", "--tau-mag", "4") == 0
    expected = expected_result(recording, recording.mag, scheme="unseparated", attitude="quaternion",
                               tau_acc=1.5, tau_mag=4.0)
    default = expected_result(recording, recording.mag)
    _, out = read_output(tmp_path / "out.csv")
    assert np.allclose(out[:, 1:5], expected.quaternion, rtol=0, atol=1e-11)
    assert not np.allclose(out[:, 1:5], default.quaternion, rtol=0, atol=1e-6)


def test_run_without_magnetometer_columns_is_6d(tmp_path, recording):
    write_sensor_csv(tmp_path / "in.csv", recording.t, recording.gyr, recording.acc)
    assert sepahrs("run", tmp_path / "in.csv", "-o", tmp_path / "out.csv") == 0
    _, out = read_output(tmp_path / "out.csv")
    assert np.allclose(out[:, 1:5], expected_result(recording, None).quaternion, rtol=0, atol=1e-11)
    assert read_sensor_csv(tmp_path / "in.csv").mag is None


def test_empty_or_nan_magnetometer_fields_are_missing_samples(tmp_path, recording):
    mag = recording.mag.copy()
    mag[[100, 200]] = np.nan
    write_sensor_csv(tmp_path / "in.csv", recording.t, recording.gyr, recording.acc, mag)
    lines = (tmp_path / "in.csv").read_text().splitlines()
    lines[1 + 200] = ",".join(lines[1 + 200].split(",")[:7] + ["", "", ""])  # empty instead of nan
    lines[1 + 300] = ",".join(lines[1 + 300].split(",")[:8] + ["nan", lines[1 + 300].split(",")[9]])  # one NaN
    (tmp_path / "in.csv").write_text("\n".join(lines) + "\n")
    samples = read_sensor_csv(tmp_path / "in.csv")
    assert np.flatnonzero(np.isnan(samples.mag).any(axis=1)).tolist() == [100, 200, 300]
    assert np.isnan(samples.mag[[100, 200, 300]]).all()
    assert sepahrs("run", tmp_path / "in.csv", "-o", tmp_path / "out.csv") == 0
    _, out = read_output(tmp_path / "out.csv")
    missing = (out[:, 8].astype(int) & Status.MAG_MISSING) != 0
    assert np.flatnonzero(missing).tolist() == [100, 200, 300]


def test_non_finite_gyro_or_acc_values_are_passed_on_to_the_estimator(tmp_path, recording):
    gyr, acc = recording.gyr.copy(), recording.acc.copy()
    gyr[50, 1], acc[60, 2] = np.nan, np.inf
    write_sensor_csv(tmp_path / "in.csv", recording.t, gyr, acc, recording.mag)
    assert sepahrs("run", tmp_path / "in.csv", "-o", tmp_path / "out.csv") == 0
    _, out = read_output(tmp_path / "out.csv")
    status = out[:, 8].astype(int)
    assert np.flatnonzero(status & Status.SAMPLE_REJECTED).tolist() == [50]
    assert np.flatnonzero(status & Status.ACC_REJECTED).tolist() == [60]
    assert np.all(np.isfinite(out[:, 1:8]))


def test_columns_may_come_in_any_order_and_others_are_ignored(tmp_path):
    ordered = write_lines(tmp_path, HEADER, ROW, "0.01" + ROW[4:])
    samples = read_sensor_csv(ordered)
    shuffled = tmp_path / "shuffled.csv"
    reversed_rows = ("x," + ",".join(reversed(line.split(","))) + "\n" for line in (ROW, "0.01" + ROW[4:]))
    shuffled.write_text("note, mz,my,mx,az,ay,ax,gz,gy,gx,t\n" + "".join(reversed_rows))
    again = read_sensor_csv(shuffled)
    for name in ("t", "gyr", "acc", "mag"):
        assert np.array_equal(getattr(samples, name), getattr(again, name)), name
    assert samples.gyr[0].tolist() == [0.01, 0.02, 0.03] and samples.mag[1].tolist() == [1.0, 18.0, -46.0]


@pytest.mark.parametrize("lines, where", [
    (("",), "in.csv:1: empty file"),
    ((ROW, ROW), "in.csv:1: missing header"),
    ((HEADER,), "in.csv:1: header only"),
    (("t,gx,gy,gz,ax,ay,mx,my,mz", ROW), "in.csv:1: header lacks column(s) az"),
    (("t,gx,gy,gz,ax,ay,az,mx,my", ROW), "in.csv:1: header names mx,my"),
    (("t,gx,gy,gz,ax,ay,az,t", ROW), "in.csv:1: header repeats column(s) t"),
    ((HEADER, ROW, "0.01,0.01,0.02,0.03,0.1,0.2,9.8,1.0,18.0"), "in.csv:3: expected 10 fields as in the header, got 9"),
    ((HEADER, ROW, "0.01,0.01,0.02,0.03,0.1,0.2,9.8,1.0,18.0,-46.0,7"), "in.csv:3: expected 10 fields"),
    ((HEADER, ROW, "0.01,0.01,0.02,0.03,0.1,0.2,9.8,1.0,18.0,-46.0", "0.02,0.01,abc,0.03,0.1,0.2,9.8,1,18,-46"),
     "in.csv:4: column 'gy': 'abc' is not a number"),
    ((HEADER, "0.00,0.01,,0.03,0.1,0.2,9.8,1.0,18.0,-46.0"), "in.csv:2: column 'gy': empty field"),
    ((HEADER, ROW, "0.01,0.01,0.02,0.03,0.1,0.2,9.8,1.0,18.0,x1"), "in.csv:3: column 'mz': 'x1' is not a number"),
    ((HEADER, ROW, "", ROW), "in.csv:4: column 't': time 0.0 s is not after the previous sample's 0.0 s"),
    ((HEADER, "0.5" + ROW[4:], "0.4" + ROW[4:]), "in.csv:3: column 't': time 0.4 s is not after"),
    ((HEADER, "nan" + ROW[4:], "0.4" + ROW[4:]), "in.csv:2: column 't': time nan is not finite"),
])
def test_malformed_input_is_refused_naming_line_and_column(tmp_path, capsys, lines, where):
    path = write_lines(tmp_path, *lines)
    assert sepahrs("run", path, "-o", tmp_path / "out.csv") == 2
    error = capsys.readouterr().err
    assert where in error
    assert error.startswith("sepahrs run: error: ") and "Traceback" not in error
    assert not (tmp_path / "out.csv").exists()


def test_format_error_carries_line_and_column(tmp_path):
    path = write_lines(tmp_path, HEADER, ROW, "", "0.02,0.01,0.02,0.03,0.1,0.2,9.8,1.0,18.0,?")
    with pytest.raises(CsvFormatError) as error:
        read_sensor_csv(path)
    assert (error.value.line, error.value.column) == (4, "mz")


def test_missing_file_invalid_scheme_and_unwritable_output_are_refused(tmp_path, capsys, recording):
    assert sepahrs("run", tmp_path / "absent.csv") == 2
    assert "absent.csv" in capsys.readouterr().err
    write_sensor_csv(tmp_path / "in.csv", recording.t, recording.gyr, recording.acc, recording.mag)
    assert sepahrs("run", tmp_path / "in.csv", "--scheme", "columns", "--attitude", "quaternion") == 2
    assert "columns" in capsys.readouterr().err
    assert sepahrs("run", tmp_path / "in.csv", "-o", tmp_path / "absent" / "out.csv") == 2
    assert "absent" in capsys.readouterr().err


def test_written_input_reads_back_exactly(tmp_path):
    recording = simulate(replace(SimulationSettings(), duration=1.0))
    write_sensor_csv(tmp_path / "in.csv", recording.t, recording.gyr, recording.acc, recording.mag)
    samples = read_sensor_csv(tmp_path / "in.csv")
    for name in ("t", "gyr", "acc", "mag"):
        assert np.array_equal(getattr(samples, name), getattr(recording, name)), name
