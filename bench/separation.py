"""6D against 9D on BROAD's magnet trials, for every sepahrs scheme: does the magnetometer reach the tilt?

    python bench/separation.py [PATH...]

PATH: BROAD files or folders (default the magnet trials 28, 30, 32, 34 in the BROAD folder: $SEPAHRS_BROAD,
else ../shared/data/broad beside the repo where present). Every scheme runs with the default parameters and
with the paper's filter (runtime/params.py PAPER_MODE), each with the magnetometer (9D) and without (6D), C
backend (the paper's filter in each form: accuracy.py's PAPER_FILTER).
Prints a markdown table of the inclination RMSE (deg, BROAD's metric over `movement`) per
trial and mode, their means, and the largest distance between the up vectors (the DCM's third
column, unit vectors) of the 9D and 6D runs over all samples and trials. A separated scheme
(columns, orthogonal) must give 0 there up to rounding: nothing the magnetometer sees may
move the tilt.
"""
import argparse
import sys
from pathlib import Path

import numpy as np

from sepahrs.tools.broad import recording_files
from sepahrs.runtime.rotations import dcms_from_quaternions
from sepahrs.tools.evaluate import sepahrs_estimate, trial_figures
from accuracy import PAPER_FILTER, SEPAHRS, broad_paths, cached_trial  # bench/accuracy.py, beside this script

MAGNET_TRIALS = ("28_", "30_", "32_", "34_")  # file name prefixes: stationary magnet, magnet attached to the IMU
MODES = (("defaults", {}), ("paper's filter", PAPER_FILTER))


def magnet_files(folder):
    """The magnet trials' files in a BROAD folder."""
    return [f for f in recording_files(folder) if f.name.startswith(MAGNET_TRIALS)]


def up_vectors(quaternions):
    """(N, 3) up vector in body axes, the third column of C = R(q)^T."""
    return dcms_from_quaternions(quaternions)[:, :, 2]


def compared(attitude, scheme, params, trial):
    """(9D inclination RMSE, 6D inclination RMSE, largest |up_9D - up_6D|) on one trial."""
    q9 = sepahrs_estimate(scheme, attitude, params)(trial)
    q6 = sepahrs_estimate(scheme, attitude, params, use_mag=False)(trial)
    difference = np.linalg.norm(up_vectors(q9) - up_vectors(q6), axis=1).max()
    return trial_figures(q9, trial)["inclination"], trial_figures(q6, trial)["inclination"], difference


def table(trials):
    """Markdown table: one row per scheme and mode."""
    short = [t.name[:2] for t in trials]
    lines = ["| scheme | parameters | " + " | ".join(f"{s} 9D | {s} 6D" for s in short)
             + " | mean 9D | mean 6D | max up-vector difference |",
             "|---|---|" + "---:|" * (2 * len(trials) + 3)]
    for attitude, scheme in SEPAHRS:
        for mode, params in MODES:
            rows = [compared(attitude, scheme, params, t) for t in trials]
            cells = [f"{r[0]:.3f} | {r[1]:.3f}" for r in rows]
            means = [np.mean([r[k] for r in rows]) for k in (0, 1)]
            lines.append(f"| {attitude}/{scheme} | {mode} | " + " | ".join(cells)
                         + f" | {means[0]:.3f} | {means[1]:.3f} | {max(r[2] for r in rows):.1e} |")
    return "\n".join(lines)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("paths", nargs="*", type=Path, metavar="PATH",
                        help="BROAD files or folders (default the magnet trials of the BROAD folder: "
                             "$SEPAHRS_BROAD, else ../shared/data/broad beside the repo where present)")
    args = parser.parse_args(argv)
    files = ([f for p in args.paths for f in recording_files(p)] if args.paths
             else magnet_files(broad_paths(parser, args.paths)[0]))
    trials = [cached_trial(str(f)) for f in files]
    print(f"Inclination RMSE (deg) with (9D) and without (6D) the magnetometer; {len(trials)} trials.\n")
    print(table(trials))
    return 0


if __name__ == "__main__":
    sys.exit(main())
