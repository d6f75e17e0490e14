"""Writes replay_samples.h for replay.c: a simulated recording (sepahrs.tools.simulate) as float literals.

Usage: python3 embedded/replay_samples.py FOLDER [--duration S] [--seed N]
The recording has a magnet pass (10-20 s: magnetic disturbance) and a gap of missing magnetometer
samples (NaN rows, samples 500-519), so the replay runs the 9D, the disturbed and the 6D paths.
The values are rounded to float once here, so the host and the target read identical inputs.
"""
import argparse
from pathlib import Path

import numpy as np

from sepahrs.tools.simulate import MagnetPass, SimulationSettings, simulate

MISSING_MAG = slice(500, 520)  # samples whose magnetometer row is NaN (missing)


def recording(duration, seed):
    """(gyr, acc, mag, dt) float32 arrays of the simulated recording."""
    rec = simulate(SimulationSettings(duration=duration, seed=seed, magnets=(MagnetPass(t_start=10.0, t_end=20.0),)))
    mag = rec.mag.copy()
    mag[MISSING_MAG] = np.nan
    dt = np.full(len(rec.t), 1.0 / rec.rate)
    return tuple(np.asarray(a, dtype=np.float32) for a in (rec.gyr, rec.acc, mag, dt))


def literal(x):
    """A C float literal that reads back bit for bit (hex float), or NAN."""
    return "NAN" if np.isnan(x) else float(x).hex() + "f"


def rows(name, values):
    body = ",\n".join("    {" + ", ".join(literal(v) for v in row) + "}" for row in values)
    return f"static const sepahrs_real {name}[REPLAY_COUNT][3] = {{\n{body}\n}};\n"


def header(gyr, acc, mag, dt):
    return ("/* Written by embedded/replay_samples.py: a simulated recording, float. */\n"
            "#include <math.h>\n"
            f"#define REPLAY_COUNT {len(dt)}\n"
            + rows("REPLAY_GYR", gyr) + rows("REPLAY_ACC", acc) + rows("REPLAY_MAG", mag)
            + "static const sepahrs_real REPLAY_DT[REPLAY_COUNT] = {" + ", ".join(map(literal, dt)) + "};\n")


def write(folder, duration=30.0, seed=6):
    """Writes FOLDER/replay_samples.h; returns (gyr, acc, mag, dt)."""
    data = recording(duration, seed)
    Path(folder, "replay_samples.h").write_text(header(*data))
    return data


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("folder", type=Path)
    parser.add_argument("--duration", type=float, default=30.0, help="s of recording at 100 Hz (default 30)")
    parser.add_argument("--seed", type=int, default=6, help="simulation seed (default 6)")
    args = parser.parse_args()
    write(args.folder, args.duration, args.seed)


if __name__ == "__main__":
    main()
