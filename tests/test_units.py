"""Sanity warnings on units: a gyroscope in deg/s or an accelerometer in g warns once per Estimator (and once per
`sepahrs run`), through warnings (UnitWarning) and on standard error, and never changes the result."""
import warnings

import numpy as np
import pytest

from sepahrs.runtime import Estimator, UnitWarning
from sepahrs.runtime.estimator import UNIT_CHECK_SAMPLES
from sepahrs.tools.csv_io import write_sensor_csv
from sepahrs.tools.simulate import SimulationSettings, simulate

from cli_helpers import sepahrs

G = 9.81


@pytest.fixture(scope="module")
def recording():
    return simulate(SimulationSettings(duration=20.0, seed=5))


def samples(recording, unit):
    """(gyr, acc, mag) of the recording with the gyroscope or the accelerometer in the wrong `unit` (or none)."""
    gyr, acc = recording.gyr, recording.acc
    if unit == "deg/s":
        gyr = np.degrees(gyr)
    elif unit == "g":
        acc = acc / G
    return gyr, acc, recording.mag


def unit_warnings(caught):
    return [w for w in caught if issubclass(w.category, UnitWarning)]


def results_warned(recording, unit, backend, calls):
    """(Result of two runs of the recording, its update statuses and quaternions, the UnitWarnings), warnings
    always shown, or ignored with `calls` = "ignore"."""
    gyr, acc, mag = samples(recording, unit)
    n = len(gyr) // 2
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter(calls)
        est = Estimator(backend=backend)
        runs = [est.run(gyr[:n], acc[:n], mag[:n], timestamps=recording.t[:n]),
                est.run(gyr[n:], acc[n:], mag[n:], timestamps=recording.t[n:])]
        per_sample = Estimator(backend=backend)
        updates = [(per_sample.update(g, a, m, dt=0.01), per_sample.quaternion) for g, a, m in zip(gyr, acc, mag)]
    return runs, updates, unit_warnings(caught)


@pytest.mark.parametrize("backend", ["c", "python"])
@pytest.mark.parametrize("unit,sensor", [("deg/s", "gyroscope"), ("g", "accelerometer")])
def test_a_wrong_unit_warns_once_per_estimator_and_changes_nothing(recording, backend, unit, sensor):
    assert len(recording.t) > UNIT_CHECK_SAMPLES  # the updates reach the check
    runs, updates, caught = results_warned(recording, unit, backend, "always")
    quiet_runs, quiet_updates, none = results_warned(recording, unit, backend, "ignore")
    assert [str(w.message).split(" looks ")[0] for w in caught] == [f"the {sensor}"] * 2  # run's, update's
    assert f"in {unit}" in str(caught[0].message) and not none
    assert caught[0].filename == caught[1].filename == __file__  # the caller's line
    for result, quiet in zip(runs, quiet_runs):
        for name in ("quaternion", "bias", "status"):
            assert np.array_equal(getattr(result, name), getattr(quiet, name))
    assert all(s == t and np.array_equal(q, r) for (s, q), (t, r) in zip(updates, quiet_updates))


def test_both_wrong_units_warn_in_one_warning(recording):
    gyr, acc = np.degrees(recording.gyr), recording.acc / G
    with pytest.warns(UnitWarning) as caught:
        Estimator().run(gyr, acc, recording.mag, timestamps=recording.t)
    assert len(caught) == 1 and "gyroscope" in str(caught[0].message) and "accelerometer" in str(caught[0].message)


@pytest.mark.parametrize("frame", ["enu", "ned"])
def test_a_right_recording_does_not_warn(recording, frame):
    with warnings.catch_warnings():
        warnings.simplefilter("error", UnitWarning)
        Estimator(frame=frame).run(recording.gyr, recording.acc, recording.mag, timestamps=recording.t)
        est = Estimator(frame=frame)
        for g, a, m in zip(recording.gyr, recording.acc, recording.mag):
            est.update(g, a, m, dt=0.01)


def test_a_fast_right_recording_does_not_warn():
    fast = simulate(SimulationSettings(duration=20.0, seed=6, rotation_rms=5.0, rotation_band=(0.5, 2.0)))
    with warnings.catch_warnings():
        warnings.simplefilter("error", UnitWarning)
        Estimator().run(fast.gyr, fast.acc, None, timestamps=fast.t)


def test_the_gravity_parameter_sets_the_accelerometer_check(recording):
    with warnings.catch_warnings():
        warnings.simplefilter("error", UnitWarning)
        Estimator(gravity=1.0).run(recording.gyr, recording.acc / G, recording.mag, timestamps=recording.t)


def test_a_warning_raised_as_an_error_leaves_the_estimator_as_before(recording):
    gyr = np.degrees(recording.gyr)
    est = Estimator()
    with warnings.catch_warnings():
        warnings.simplefilter("error", UnitWarning)
        with pytest.raises(UnitWarning):
            est.run(gyr, recording.acc, recording.mag, timestamps=recording.t)
    assert est.samples == 0 and not est.initialised
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        expected = Estimator().run(gyr, recording.acc, recording.mag, timestamps=recording.t)
    with warnings.catch_warnings():
        warnings.simplefilter("error", UnitWarning)  # checked once: no second warning
        assert np.array_equal(est.run(gyr, recording.acc, recording.mag, timestamps=recording.t).quaternion,
                              expected.quaternion)


@pytest.mark.parametrize("unit,sensor", [("deg/s", "gyroscope"), ("g", "accelerometer")])
def test_sepahrs_run_warns_once_on_standard_error_and_writes_the_same_output(tmp_path, recording, capsys,
                                                                             monkeypatch, unit, sensor):
    from sepahrs.tools import csv_io
    monkeypatch.setattr(csv_io, "CHUNK_ROWS", 300)  # several runs of one Estimator
    gyr, acc, mag = samples(recording, unit)
    write_sensor_csv(tmp_path / "in.csv", recording.t, gyr, acc, mag)
    with warnings.catch_warnings():
        warnings.simplefilter("always")
        assert sepahrs("run", tmp_path / "in.csv", "-o", tmp_path / "warned.csv") == 0
    err = capsys.readouterr().err.splitlines()
    assert [line.split(" looks ")[0] for line in err if "warning" in line] == [f"sepahrs run: warning: the {sensor}"]
    assert err[-1].startswith(f"sepahrs run: {len(recording.t)} samples")  # the summary last
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        assert sepahrs("run", tmp_path / "in.csv", "-o", tmp_path / "quiet.csv") == 0
    assert "warning" not in capsys.readouterr().err
    assert (tmp_path / "warned.csv").read_bytes() == (tmp_path / "quiet.csv").read_bytes()


def test_sepahrs_run_of_a_right_recording_does_not_warn(tmp_path, recording, capsys):
    write_sensor_csv(tmp_path / "in.csv", recording.t, recording.gyr, recording.acc, recording.mag)
    with warnings.catch_warnings():
        warnings.simplefilter("always")
        assert sepahrs("run", tmp_path / "in.csv", "-o", tmp_path / "out.csv") == 0
    assert "warning" not in capsys.readouterr().err
