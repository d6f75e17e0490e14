"""`sepahrs run --offline` and `sepahrs evaluate --offline`: the smoother's attitude (Estimator.smooth) through the
command line, every sample of it, the parameters and the magnetometer as the online commands take them; `sepahrs
demo` shows it beside the online filter."""
import contextlib
import io
import json
import re
import sys

import numpy as np
import pytest

from sepahrs.runtime import Estimator, Params
from sepahrs.tools import broad, csv_io, demo
from sepahrs.tools.csv_io import OUTPUT_HEADER, write_sensor_csv
from sepahrs.tools.data_paths import WHERE, broad_folder
from sepahrs.tools.metrics import rmse_degrees
from sepahrs.tools.simulate import SimulationSettings, simulate

from cli_helpers import read_output, sepahrs

BROAD_FOLDER = broad_folder()
BROAD_TRIAL = BROAD_FOLDER / "32_disturbed_attached_magnet_1cm.mat" if BROAD_FOLDER else None


@pytest.fixture(scope="module")
def recording():
    return simulate(SimulationSettings(duration=20.0, seed=11))


@pytest.fixture
def recording_csv(tmp_path, recording):
    """The recording as `sepahrs run`'s input CSV."""
    write_sensor_csv(tmp_path / "in.csv", recording.t, recording.gyr, recording.acc, recording.mag)
    return tmp_path / "in.csv"


def smoothed(recording, mag, **params):
    """Estimator.smooth's Result on the recording, each dt from its timestamps as `sepahrs run`'s."""
    return Estimator(**params).smooth(recording.gyr, recording.acc, mag, timestamps=recording.t)


def reference_csv(path, recording):
    """A CSV of the recording with its true attitude as reference columns, evaluable as a BROAD trial."""
    write_sensor_csv(path, recording.t, recording.gyr, recording.acc, recording.mag)
    lines = path.read_text().splitlines()
    reference = [",".join(map(repr, q)) for q in recording.quaternion_true.tolist()]
    path.write_text("\n".join([lines[0] + ",ref_w,ref_x,ref_y,ref_z"]
                              + [f"{a},{b}" for a, b in zip(lines[1:], reference)]) + "\n")
    return path


class Terminal(io.StringIO):
    """A text stream that says it is a terminal."""

    def isatty(self):
        return True


# ---------------------------------------------------------------- run --offline

def test_run_offline_writes_the_smoothers_attitude_for_every_sample(tmp_path, recording, recording_csv):
    assert sepahrs("run", recording_csv, "-o", tmp_path / "out.csv", "--offline") == 0
    header, out = read_output(tmp_path / "out.csv")
    expected = smoothed(recording, recording.mag)
    assert header == list(OUTPUT_HEADER)
    assert out.shape == (len(recording.t), len(OUTPUT_HEADER)) and np.all(np.isfinite(out))
    assert np.array_equal(out[:, 0], recording.t)
    assert np.array_equal(out[:, 1:5], expected.quaternion)
    assert np.array_equal(out[:, 5:8], np.degrees(expected.euler))
    assert np.array_equal(out[:, 8], expected.status)
    assert np.array_equal(out[:, 9:12], np.degrees(expected.euler_zyx))


def test_run_offline_smooths_the_whole_recording_however_it_is_read(tmp_path, recording, recording_csv, monkeypatch):
    monkeypatch.setattr(csv_io, "CHUNK_ROWS", 300)  # 7 chunks read, one recording smoothed
    assert sepahrs("run", recording_csv, "-o", tmp_path / "out.csv", "--offline") == 0
    quaternion = read_output(tmp_path / "out.csv")[1][:, 1:5]
    assert np.array_equal(quaternion, smoothed(recording, recording.mag).quaternion)
    online = Estimator().run(recording.gyr, recording.acc, recording.mag, timestamps=recording.t)
    assert not np.array_equal(quaternion, online.quaternion)


def test_run_offline_takes_the_parameters_and_a_recording_without_magnetometer(tmp_path, recording):
    write_sensor_csv(tmp_path / "in.csv", recording.t, recording.gyr, recording.acc)
    assert sepahrs("run", tmp_path / "in.csv", "-o", tmp_path / "out.csv", "--offline", "--tau-acc", 2,
                   "--attitude", "quaternion", "--param", "frame=ned") == 0
    expected = smoothed(recording, None, tau_acc=2.0, attitude="quaternion", frame="ned")
    assert np.array_equal(read_output(tmp_path / "out.csv")[1][:, 1:5], expected.quaternion)


def test_run_offline_shows_the_progress_of_the_reading_then_of_the_writing_on_a_terminal(
        tmp_path, recording, recording_csv, monkeypatch):
    monkeypatch.setattr(csv_io, "CHUNK_ROWS", 500)
    monkeypatch.setattr(sys, "stderr", terminal := Terminal())
    assert sepahrs("run", recording_csv, "-o", tmp_path / "out.csv", "--offline") == 0
    size, n = recording_csv.stat().st_size, len(recording.t)
    chunks = -(-n // 500)
    text = terminal.getvalue()
    bars = re.findall(r"\r\[[#.]{30}\] (\d+)/(\d+) bytes of in\.csv", text)
    drawn = list(dict.fromkeys((int(done), int(total)) for done, total in bars))
    assert drawn[0] == (0, size) and drawn[-1] == (size, size) and len(drawn) == 1 + chunks
    written = [(int(done), int(total)) for done, total in
               re.findall(r"\r\[[#.]{30}\] (\d+)/(\d+) samples smoothed and written", text)]
    assert written == [(0, n)] + [(min(500 * k, n), n) for k in range(1, chunks + 1)]
    assert re.search(rf"{size}/{size} bytes of in\.csv *\n\r\[[.]{{30}}\] 0/{n} samples smoothed", text)
    assert re.search(rf"{n}/{n} samples smoothed and written *\nsepahrs run: {n} samples", text)


def test_run_offline_ends_its_progress_line_when_the_smoothing_fails(tmp_path, recording, recording_csv,
                                                                     monkeypatch):
    def failing(*args, **kwargs):
        raise ValueError("no memory for the smoother")

    monkeypatch.setattr(Estimator, "smooth", failing)
    monkeypatch.setattr(sys, "stderr", terminal := Terminal())
    assert sepahrs("run", recording_csv, "-o", tmp_path / "out.csv", "--offline") == 2
    assert re.search(rf"0/{len(recording.t)} samples smoothed and written *\nsepahrs run: error: no memory",
                     terminal.getvalue())
    assert not (tmp_path / "out.csv").exists()


def test_run_offline_draws_no_progress_off_a_terminal(tmp_path, recording_csv, capsys):
    assert sepahrs("run", recording_csv, "-o", tmp_path / "out.csv", "--offline") == 0
    assert "smoothed and written" not in capsys.readouterr().err


def test_run_help_says_offline_holds_the_recording_in_memory(capsys):
    assert sepahrs("run", "--help") == 0
    assert re.search(r"--offline .*Estimator\.smooth.* holds the whole recording in memory",
                     " ".join(capsys.readouterr().out.split()))


# ---------------------------------------------------------------- evaluate --offline

def test_evaluate_offline_gives_the_figures_of_the_smoothers_attitude(tmp_path, recording, capsys):
    path = reference_csv(tmp_path / "trial.csv", recording)
    assert sepahrs("evaluate", path, "--offline", "--json") == 0
    printed = json.loads(capsys.readouterr().out)
    trial = broad.load_trial(path)
    quaternion = Estimator().smooth(trial.gyr, trial.acc, trial.mag, **trial.timing).quaternion
    assert printed["trials"]["trial"] == rmse_degrees(quaternion, trial.quat_ref, trial.movement)
    assert all(np.isfinite(value) for value in printed["mean"].values())
    assert sepahrs("evaluate", path, "--json") == 0
    assert json.loads(capsys.readouterr().out)["trials"]["trial"] != printed["trials"]["trial"]


def test_evaluate_offline_takes_the_parameters_and_no_mag(tmp_path, recording, capsys):
    path = reference_csv(tmp_path / "trial.csv", recording)
    assert sepahrs("evaluate", path, "--offline", "--no-mag", "--param", "tau_acc=2", "--json") == 0
    trial = broad.load_trial(path)
    quaternion = Estimator(tau_acc=2.0).smooth(trial.gyr, trial.acc, None, **trial.timing).quaternion
    assert json.loads(capsys.readouterr().out)["trials"]["trial"] == rmse_degrees(quaternion, trial.quat_ref,
                                                                                   trial.movement)


@pytest.mark.skipif(BROAD_TRIAL is None or not BROAD_TRIAL.is_file(),
                    reason=f"BROAD trial 32_disturbed_attached_magnet_1cm.mat not found in the BROAD folder "
                           f"({BROAD_FOLDER or 'none'}): {WHERE}")
def test_evaluate_offline_on_a_broad_trial_gives_the_smoothers_figures(capsys):
    assert sepahrs("evaluate", BROAD_TRIAL, "--offline", "--json") == 0
    printed = json.loads(capsys.readouterr().out)["trials"][BROAD_TRIAL.stem]
    trial = broad.load_trial(BROAD_TRIAL)
    quaternion = Estimator().smooth(trial.gyr, trial.acc, trial.mag, dt=trial.dt).quaternion
    assert printed == rmse_degrees(quaternion, trial.quat_ref, trial.movement)
    assert all(0.0 < value < 90.0 for value in printed.values())


# ---------------------------------------------------------------- demo

def table_rows(printed):
    """{run: its numbers} of the printed markdown table."""
    rows = [[cell.strip() for cell in line.strip("|").split("|")] for line in printed.splitlines()
            if line.startswith("| ")]
    return {row[0]: [float(x) for x in row[1:]] for row in rows if row[0] in {**demo.RUNS, **demo.OFFLINE_RUNS}}


def test_demo_shows_the_smoother_beside_the_online_filter_its_tilt_untouched_by_the_magnet(tmp_path):
    printed = io.StringIO()
    with contextlib.redirect_stdout(printed):
        assert sepahrs("demo", "--out", tmp_path, "--duration", 20, "--no-plot") == 0
    rows = table_rows(printed.getvalue())
    form = f"{Params.attitude}/{Params.scheme}"
    assert list(rows)[-2:] == [f"default:{form}", f"default offline:{form}"]
    offline = rows[f"default offline:{form}"]
    assert len(offline) == 9 and np.all(np.isfinite(offline))
    assert offline[0:2] == offline[4:6] and offline[8] <= 1e-9  # the tilt with the magnet as without it
