"""Peak memory and time of `sepahrs run` on a large CSV: it streams, so the memory stays bounded.

    python bench/cli_memory.py [--rows 5000000] [--keep DIR] [--offline]

Writes a CSV of --rows samples (1 kHz from a Unix-epoch start, the simulator's 60 s recording repeated, with
magnetometer) into a temporary folder (or --keep DIR), runs `sepahrs run FILE -o OUT` in a child process and
prints the rows, the input's size, the wall time and the child's peak resident set size (getrusage
RUSAGE_CHILDREN ru_maxrss, Linux: kB). The aim streamed: under 500 MB at 5 M rows. --offline runs `sepahrs run
--offline`, which holds the whole recording (its arrays and the smoother's work) in memory.
"""
import argparse
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from sepahrs.tools.simulate import SimulationSettings, simulate

EPOCH = 1.7e9  # s, a Unix-epoch start: timestamps that need every digit
CHUNK = 100_000  # rows written at a time


def write_csv(path, rows):
    """A CSV of `rows` samples at 1 kHz (the simulator's recording repeated), written in chunks."""
    rec = simulate(SimulationSettings(duration=60.0, rate=1000.0))
    columns = np.hstack([rec.gyr, rec.acc, rec.mag])
    with open(path, "w") as out:
        out.write("t,gx,gy,gz,ax,ay,az,mx,my,mz\n")
        for start in range(0, rows, CHUNK):
            k = np.arange(start, min(rows, start + CHUNK))
            block = np.column_stack([EPOCH + k / 1000.0, columns[k % len(columns)]])
            np.savetxt(out, block, fmt="%.17g", delimiter=",")
            print(f"cli_memory: wrote {k[-1] + 1:,} of {rows:,} rows", file=sys.stderr, end="\r")
    print(file=sys.stderr)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rows", type=int, default=5_000_000)
    parser.add_argument("--keep", type=Path, help="write the files here and keep them")
    parser.add_argument("--offline", action="store_true", help="run `sepahrs run --offline` (the smoother)")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        folder = args.keep or Path(tmp)
        folder.mkdir(parents=True, exist_ok=True)
        source, output = folder / "big.csv", folder / "out.csv"
        write_csv(source, args.rows)
        print("cli_memory: running sepahrs run" + " --offline" * args.offline, file=sys.stderr)
        start = time.perf_counter()
        subprocess.run(["sepahrs", "run", str(source), "-o", str(output)] + ["--offline"] * args.offline, check=True)
        seconds = time.perf_counter() - start
        peak_kb = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
        print("| rows | input MB | seconds | peak RSS MB |\n|---:|---:|---:|---:|")
        print(f"| {args.rows:,} | {source.stat().st_size / 1e6:.0f} | {seconds:.0f} | {peak_kb / 1024:.1f} |")


if __name__ == "__main__":
    main()
