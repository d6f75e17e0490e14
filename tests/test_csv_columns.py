"""`sepahrs run`'s output columns: the aerospace ZYX angles beside the paper's, every column at full precision."""
import csv

import numpy as np
import pytest

from sepahrs.runtime import Estimator
from sepahrs.tools.csv_io import write_sensor_csv
from sepahrs.tools.simulate import SimulationSettings, simulate

from cli_helpers import sepahrs

PAPER_COLUMNS = ["t", "qw", "qx", "qy", "qz", "heading_deg", "pitch_deg", "roll_deg", "status"]
ZYX_COLUMNS = ["roll_zyx_deg", "pitch_zyx_deg", "yaw_zyx_deg"]


@pytest.fixture(scope="module")
def recording():
    return simulate(SimulationSettings(duration=3.0, seed=11))


def output_columns(path):
    """{name: (N,) floats} of an output CSV, each field read back with float()."""
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    return rows[0], {name: np.array([float(row[k]) for row in rows[1:]]) for k, name in enumerate(rows[0])}


@pytest.mark.parametrize("frame", ["enu", "ned"])
def test_run_writes_the_zyx_angles_after_every_earlier_column(tmp_path, recording, frame):
    write_sensor_csv(tmp_path / "in.csv", recording.t, recording.gyr, recording.acc, recording.mag)
    assert sepahrs("run", tmp_path / "in.csv", "-o", tmp_path / "out.csv", "--param", f"frame={frame}") == 0
    header, columns = output_columns(tmp_path / "out.csv")
    expected = Estimator(frame=frame).run(recording.gyr, recording.acc, recording.mag, timestamps=recording.t)
    assert header == PAPER_COLUMNS + ZYX_COLUMNS
    assert np.array_equal(np.column_stack([columns[name] for name in ZYX_COLUMNS]), np.degrees(expected.euler_zyx))
    assert np.array_equal(np.column_stack([columns[name] for name in PAPER_COLUMNS[5:8]]), np.degrees(expected.euler))
    assert np.array_equal(columns["status"], expected.status)
