"""Writes a seed corpus for fuzz_sepahrs.c into a folder: valid parameters of every scheme and form,
followed by realistic samples (rotation about a tilted axis, mag present / NULL / in batches), so the
fuzzer starts from inputs that initialise the filter and reach the 9D update.

Usage: python3 tests/fuzz/make_seeds.py FOLDER
The byte layout is the one documented at the top of fuzz_sepahrs.c.
"""
import math
import struct
import sys
from pathlib import Path

SMALL = 0x40  # next_real selector: int8 * scale / 32
SCALES = {"gyr": 4.0, "acc": 12.0, "mag": 60.0, "dt": 0.05}  # the scales fuzz_sepahrs.c decodes with
COMBINATIONS = [(scheme, 0) for scheme in range(3)] + [(0, 1), (2, 1)]  # (sepahrs_scheme, sepahrs_attitude)
SAMPLES = 40


def small(value, scale):
    """A next_real encoding of value (rounded to scale / 32)."""
    return bytes([SMALL, max(-128, min(127, round(value * 32 / scale))) & 0xFF])


def sample(k):
    """One sample's gyr, acc, mag, dt: tilted by 20 deg, turning about z (a rough, not exact, field geometry)."""
    heading = 0.05 * k
    tilt = math.radians(20)
    up = (math.sin(tilt), 0.0, math.cos(tilt))
    north = (0.0, math.cos(heading), math.sin(heading))
    values = [(0.0, "gyr"), (0.0, "gyr"), (0.5, "gyr")]
    values += [(9.81 * c, "acc") for c in up]
    values += [(19.0 * n - 47.0 * u, "mag") for n, u in zip(north, up)]
    values += [(0.01, "dt")]
    return b"".join(small(v, SCALES[kind]) for v, kind in values)


CORRECTION_PERIOD_BIT = 25  # of the override mask: after the 23 real fields and the two raw gains


def seed(scheme, attitude, mode, correction_period=None):
    """Parameters (the defaults, or with correction_period drawn), then SAMPLES samples in `mode`."""
    if correction_period is None:
        header = bytes([(scheme + 1), (attitude + 1), 0b110]) + struct.pack("<I", 0)
    else:
        header = (bytes([(scheme + 1), (attitude + 1), 0b110]) + struct.pack("<I", 1 << CORRECTION_PERIOD_BIT)
                  + small(correction_period, SCALES["dt"]))
    return header + b"".join(bytes([mode]) + sample(k) for k in range(SAMPLES))


def main(folder):
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    for scheme, attitude in COMBINATIONS:
        for mode, label in ((0, "mag"), (1, "nomag")):
            (folder / f"seed_s{scheme}_a{attitude}_{label}").write_bytes(seed(scheme, attitude, mode))
        (folder / f"seed_s{scheme}_a{attitude}_multirate").write_bytes(seed(scheme, attitude, 0, 0.04))
    batch = bytes([3, 1, 0b110]) + struct.pack("<I", 0) + b"".join(bytes([0b11110]) + sample(k) * 8
                                                                  for k in range(4))
    (folder / "seed_batch").write_bytes(batch)


if __name__ == "__main__":
    main(sys.argv[1])
