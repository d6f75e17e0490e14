"""Simulate a recording, write it as the CSV `sepahrs run` reads, run `sepahrs run` on it and print the
attitude error against the simulated truth.

    python docs/examples/run_demo_csv.py                  # 60 s at 100 Hz, files in a temporary folder
    python docs/examples/run_demo_csv.py --duration 10 --out my-run

The recording comes from sepahrs.tools.simulate (a consumer-grade MEMS IMU in smooth random motion, no
magnetic disturbance) and is written with sepahrs.tools.csv_io.write_sensor_csv, as `sepahrs demo` writes its
recording.csv. The errors are BROAD's metric (sepahrs.tools.metrics), in degrees, over every sample.
"""
import argparse
import csv
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from sepahrs.tools.csv_io import write_sensor_csv
from sepahrs.tools.metrics import error_angles, rmse
from sepahrs.tools.simulate import SimulationSettings, simulate


def sepahrs_command():
    """The `sepahrs` command: the installed script, else the same entry point through this Python."""
    script = shutil.which("sepahrs")
    return [script] if script else [sys.executable, "-c", "from sepahrs.cli import main; main()"]


def read_quaternions(path):
    """(N, 4) [qw qx qy qz] of `sepahrs run`'s output CSV (body -> ENU)."""
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    return np.array([[float(row[name]) for name in ("qw", "qx", "qy", "qz")] for row in rows])


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--duration", type=float, default=float(os.environ.get("SEPAHRS_EXAMPLE_DURATION", 60.0)),
                        metavar="S", help="length of the simulated recording, s (default 60, or "
                                          "$SEPAHRS_EXAMPLE_DURATION)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the simulation (default 0)")
    parser.add_argument("--out", type=Path, metavar="DIR",
                        help="folder for recording.csv and attitude.csv (default: a temporary folder, removed)")
    args = parser.parse_args(argv)

    recording = simulate(SimulationSettings(duration=args.duration, seed=args.seed))
    with tempfile.TemporaryDirectory() as scratch:
        folder = args.out or Path(scratch)
        folder.mkdir(parents=True, exist_ok=True)
        recording_csv, attitude_csv = folder / "recording.csv", folder / "attitude.csv"
        write_sensor_csv(recording_csv, recording.t, recording.gyr, recording.acc, recording.mag)
        command = sepahrs_command() + ["run", str(recording_csv), "-o", str(attitude_csv)]
        print(f"{len(recording.t)} samples ({args.duration:g} s at {recording.rate:g} Hz) -> {recording_csv}")
        print("$ sepahrs run", recording_csv, "-o", attitude_csv, flush=True)
        subprocess.run(command, check=True)
        quaternion = read_quaternions(attitude_csv)

    angles = error_angles(quaternion, recording.quaternion_true)
    print("attitude error against the truth, deg (BROAD's metric):")
    for name in ("total", "heading", "inclination"):
        degrees = np.degrees(angles[name])
        print(f"  {name:<12} RMSE {np.degrees(rmse(angles[name])):.3f}  max {np.nanmax(degrees):.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
