"""`sepahrs demo` end to end: the magnet leaves the separated schemes' tilt untouched and spoils `unseparated`."""
import contextlib
import io

import numpy as np
import pytest

from sepahrs import cli
from sepahrs.runtime import Params
from sepahrs.tools.csv_io import read_sensor_csv
from sepahrs.tools.demo import RUNS, demo_settings, largest_tilt_change, run_errors
from sepahrs.tools.metrics import rmse
from sepahrs.tools.simulate import simulate, without_disturbance

DURATION = 20.0  # s; the magnet passes during 6.7-11.7 s
SEPARATED = ("dcm/columns", "dcm/orthogonal", "quaternion/orthogonal", "heading_offset/orthogonal")  # paper mode
DEFAULT = f"default:{Params.attitude}/{Params.scheme}"  # the default estimator, with disturbance rejection
UNSEPARATED = ("dcm/unseparated", "quaternion/unseparated")


def sepahrs(*argv):
    """Exit code of the command line `sepahrs argv...`."""
    with pytest.raises(SystemExit) as exit_info:
        cli.main([str(a) for a in argv])
    return exit_info.value.code


@pytest.fixture(scope="module")
def demo(tmp_path_factory):
    """(printed table as {scheme: [9 numbers]}, output folder) of one demo run."""
    out, printed = tmp_path_factory.mktemp("demo"), io.StringIO()
    with contextlib.redirect_stdout(printed):
        assert sepahrs("demo", "--out", out, "--duration", DURATION, "--seed", 3) == 0
    return table_rows(printed.getvalue()), out


def table_rows(printed):
    """{scheme: [9 numbers]} of the printed markdown table."""
    rows = [[cell.strip() for cell in line.strip("|").split("|")] for line in printed.splitlines()
            if line.startswith("| ")]
    return {row[0]: [float(x) for x in row[1:]] for row in rows if row[0] in RUNS}


def test_table_has_a_row_per_run_with_rmse_with_and_without_magnet_and_tilt_change(demo):
    table, _ = demo
    assert list(table) == list(RUNS)
    assert all(len(row) == 9 and np.all(np.isfinite(row)) for row in table.values())


@pytest.mark.parametrize("name", SEPARATED)
def test_separated_tilt_is_identical_with_and_without_the_magnet(demo, name):
    row = demo[0][name]
    tilt_with, tilt_without, tilt_change = row[0:2], row[4:6], row[8]
    assert tilt_with == tilt_without
    assert tilt_change <= 1e-9
    assert row[2] > 2.0 * row[6]  # yet the magnet did disturb the heading


def test_default_estimator_keeps_the_tilt_and_rejects_the_disturbance_in_heading(demo):
    table = demo[0]
    row, paper = table[DEFAULT], table["dcm/orthogonal"]
    assert row[0:2] == row[4:6] and row[8] <= 1e-9   # separated: tilt untouched by the magnet
    assert row[2] < 0.5 * paper[2]                   # heading in the disturbance: rejection beats the paper's filter


@pytest.mark.parametrize("name", UNSEPARATED)
def test_unseparated_tilt_is_spoiled_by_the_magnet(demo, name):
    row = demo[0][name]
    assert row[0] > 2.0 * row[4]  # tilt RMSE in the disturbance: with vs without the magnet
    assert row[8] > 1.0           # degrees of tilt change


def test_demo_writes_the_plot_and_the_recording(demo):
    _, out = demo
    assert (out / "demo.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    samples = read_sensor_csv(out / "recording.csv")
    recording = simulate(demo_settings(DURATION, seed=3))
    assert np.array_equal(samples.mag, recording.mag) and np.array_equal(samples.gyr, recording.gyr)


@pytest.mark.parametrize("backend", ["c", "python"])
def test_separated_up_vector_agrees_sample_by_sample(backend):
    settings = demo_settings(DURATION, seed=5)
    recordings = simulate(settings), simulate(without_disturbance(settings))
    for name, params in RUNS.items():
        errors = dict(zip(("with", "without"), (run_errors(r, params, backend) for r in recordings)))
        tilt_rmse = [rmse(errors[case]["tilt"]) for case in ("with", "without")]
        if params.get("scheme") == "unseparated":
            assert largest_tilt_change(errors) > 1.0, name
            assert tilt_rmse[0] > 2.0 * tilt_rmse[1], name
        else:
            assert largest_tilt_change(errors) <= 1e-9, name
            assert tilt_rmse[0] == pytest.approx(tilt_rmse[1], rel=0, abs=1e-9), name


def test_no_plot_writes_no_png(tmp_path, capsys):
    assert sepahrs("demo", "--out", tmp_path, "--duration", 5, "--no-plot") == 0
    assert not (tmp_path / "demo.png").exists() and (tmp_path / "recording.csv").exists()
    assert "dcm/orthogonal" in capsys.readouterr().out


def test_non_positive_duration_is_refused(tmp_path, capsys):
    assert sepahrs("demo", "--out", tmp_path, "--duration", 0) == 2
    assert "--duration" in capsys.readouterr().err
