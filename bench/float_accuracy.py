"""Float against double: the C runtime in both precisions on the BROAD trials and on 10^7 simulated updates.

Usage: python3 bench/float_accuracy.py [--broad FOLDER] [--updates 10000000] [--attitude heading_offset]
                                      [--scheme orthogonal] [--mode default|no-lowpass|paper]
Compiles runtime/c/sepahrs.c + generated/c/sepahrs_filter_{float,double}.c + embedded/accuracy_shim.c
into two shared libraries with the system compiler ($CC, else cc) in a temporary folder, and drives both through
ctypes from the default parameters (orthogonal scheme, heading-offset form), or with --mode no-lowpass (tau_acc = 0,
tau_acc_stage = 3 s) or --mode paper (the model's paper mode preset) to locate a difference.

Prints
1. per BROAD trial: the RMS of the angle between the float and the double quaternion over the trial's movement
   samples (required <= 0.01 deg), and the BROAD total RMSE of each precision against the reference;
2. over UPDATES simulated updates (one 10^6-sample recording of sepahrs.tools.simulate replayed end to end,
   the estimator running on): max |C^T C - I| of the DCM and max | |q| - 1 | after every update, per precision,
   and the float-double angle.
Exits 1 if a trial exceeds 0.01 deg.
"""
import argparse
import ctypes
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from sepahrs.tools.broad import load_trials
from sepahrs.tools.console import add_form_arguments
from sepahrs.tools.data_paths import WHERE, broad_folder
from sepahrs.tools.metrics import error_angles, rmse_degrees
from sepahrs.runtime.params import ATTITUDES, SCHEMES
from sepahrs.tools.simulate import SimulationSettings, simulate

ROOT = Path(__file__).resolve().parents[1]
SOURCES = (ROOT / "runtime/c/sepahrs.c", ROOT / "embedded/accuracy_shim.c")
REQUIRED_DEG = 0.01            # max RMS float-double angle per BROAD trial
CHUNK = 100_000                # samples per ctypes call
RECORDING_SAMPLES = 1_000_000  # the simulated recording replayed for the long run (10^4 s at 100 Hz)
MODES = ("default", "no-lowpass", "paper")  # accuracy_shim.c shim_init modes, in its order


def compiler():
    for candidate in (os.environ.get("CC"), "cc", "gcc", "clang"):
        if candidate and shutil.which(candidate):
            return candidate
    sys.exit("no C compiler found ($CC, cc, gcc, clang)")


def library(folder, precision):
    """The shim + runtime + filter kernels of `precision` as a loaded ctypes library."""
    output = folder / f"libaccuracy_{precision}.so"
    defines = ["-DSEPAHRS_FLOAT"] if precision == "float" else []
    subprocess.run([compiler(), "-O2", "-std=c99", "-shared", "-fPIC", *defines, f"-I{ROOT / 'runtime/c'}",
                    f"-I{ROOT / 'generated/c'}", f"-I{ROOT / 'tests/fuzz'}", *map(str, SOURCES),
                    str(ROOT / f"generated/c/sepahrs_filter_{precision}.c"), "-lm", "-o", str(output)], check=True)
    lib = ctypes.CDLL(str(output))
    pointer = ctypes.POINTER(ctypes.c_double)
    lib.shim_init.argtypes, lib.shim_init.restype = [ctypes.c_int, ctypes.c_int, ctypes.c_int], ctypes.c_int
    lib.shim_run.argtypes = [ctypes.c_size_t, pointer, pointer, pointer, pointer, pointer, pointer]
    lib.shim_run.restype = None
    return lib


class Runner:
    """One precision's estimator: init, then run chunks keeping the state; tracks the normality maxima."""

    def __init__(self, lib, scheme, attitude, mode):
        self.lib = lib
        self.stats = np.zeros(2)
        status = lib.shim_init(SCHEMES.index(scheme), ATTITUDES.index(attitude), MODES.index(mode))
        if status != 0:
            raise ValueError(f"sepahrs_init returned {status}")

    def run(self, gyr, acc, mag, dt):
        n = len(gyr)
        arrays = [np.ascontiguousarray(a, dtype=np.float64) for a in (gyr, acc, mag, np.broadcast_to(dt, (n,)))]
        q = np.empty((n, 4))
        pointer = lambda a: a.ctypes.data_as(ctypes.POINTER(ctypes.c_double))  # noqa: E731
        self.lib.shim_run(n, *map(pointer, arrays), pointer(q), pointer(self.stats))
        return q


def angle_deg(q_a, q_b):
    """Angle between two attitudes per sample, deg."""
    return np.degrees(error_angles(q_a, q_b)["total"])


def broad_table(libs, folder, scheme, attitude, mode):
    rows, worst = [], 0.0
    for trial in load_trials([folder]):
        mag = trial.mag if trial.mag is not None else np.full_like(trial.gyr, np.nan)
        q = {p: Runner(lib, scheme, attitude, mode).run(trial.gyr, trial.acc, mag, trial.dt) for p, lib in libs.items()}
        diff = angle_deg(q["float"], q["double"])[trial.movement]
        rms = float(np.sqrt(np.mean(diff ** 2)))
        figures = {p: rmse_degrees(q[p], trial.quat_ref, trial.movement)["total"] for p in q}
        rows.append((trial.name, rms, float(np.max(diff)), figures["double"], figures["float"]))
        worst = max(worst, rms)
    print(f"== BROAD, {scheme} {attitude}, {mode} parameters: float vs double C runtime (deg; required RMS <= "
          f"{REQUIRED_DEG})")
    print(f"{'trial':44} {'RMS diff':>9} {'max diff':>9} {'RMSE double':>11} {'RMSE float':>10}")
    for name, rms, peak, double, single in rows:
        print(f"{name:44} {rms:9.5f} {peak:9.5f} {double:11.4f} {single:10.4f}")
    print(f"worst RMS difference: {worst:.5f} deg over {len(rows)} trials -> "
          f"{'OK' if worst <= REQUIRED_DEG else 'EXCEEDS the requirement'}")
    return worst


def long_run(libs, updates, scheme, attitude, mode):
    rec = simulate(SimulationSettings(duration=RECORDING_SAMPLES / 100.0 - 0.01, seed=1))
    runners = {p: Runner(lib, scheme, attitude, mode) for p, lib in libs.items()}
    sum_sq, peak, done = 0.0, 0.0, 0
    while done < updates:
        for start in range(0, len(rec.t), CHUNK):
            n = min(CHUNK, len(rec.t) - start, updates - done)
            if n <= 0:
                break
            rows = slice(start, start + n)
            q = {p: r.run(rec.gyr[rows], rec.acc[rows], rec.mag[rows], 1.0 / rec.rate) for p, r in runners.items()}
            diff = angle_deg(q["float"], q["double"])
            sum_sq, peak, done = sum_sq + float(np.sum(diff ** 2)), max(peak, float(np.max(diff))), done + n
    print(f"\n== {done:,} simulated updates ({scheme} {attitude}, {mode} parameters; a {len(rec.t):,}-sample "
          f"recording replayed)")
    print(f"{'precision':10} {'max |C^T C - I|':>16} {'max | |q| - 1 |':>16}")
    for p, r in runners.items():
        print(f"{p:10} {r.stats[0]:16.3e} {r.stats[1]:16.3e}")
    print(f"float vs double angle: RMS {np.sqrt(sum_sq / done):.5f} deg, max {peak:.5f} deg")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--broad", type=Path, default=broad_folder(),
                        help="folder of BROAD .mat trials (default the BROAD folder: $SEPAHRS_BROAD, else "
                             "../shared/data/broad beside the repo where present)")
    parser.add_argument("--updates", type=int, default=10_000_000, help="simulated updates (default 10^7; 0: skip)")
    add_form_arguments(parser)
    parser.add_argument("--mode", default="default", choices=MODES, help="parameter set (default: the defaults)")
    args = parser.parse_args()
    if args.broad is None:
        parser.error(f"no --broad and no BROAD folder: {WHERE}")
    with tempfile.TemporaryDirectory() as tmp:
        libs = {p: library(Path(tmp), p) for p in ("double", "float")}
        worst = broad_table(libs, args.broad, args.scheme, args.attitude, args.mode)
        if args.updates:
            long_run(libs, args.updates, args.scheme, args.attitude, args.mode)
    return 0 if worst <= REQUIRED_DEG else 1


if __name__ == "__main__":
    sys.exit(main())
