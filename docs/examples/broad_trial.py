"""Evaluate the estimator on one BROAD trial and print its total, heading and inclination RMSE.

    python docs/examples/broad_trial.py                         # the first trial of the BROAD folder
    python docs/examples/broad_trial.py 24_disturbed_tapping_A  # a trial by name

The BROAD folder is $SEPAHRS_BROAD, else ../shared/data/broad beside the repository
(sepahrs.tools.data_paths.broad_folder). Without it this prints how to get the data and exits 0.
The figures are BROAD's: RMSE in degrees over the trial's `movement` samples, no heading offset removed
(sepahrs.tools.metrics), as `sepahrs evaluate` prints them for every trial.
"""
import argparse
import sys

from sepahrs.runtime import Estimator
from sepahrs.tools.broad import load_trial
from sepahrs.tools.data_paths import ENVIRONMENT_VARIABLE, broad_folder
from sepahrs.tools.metrics import rmse_degrees

HOW_TO_GET_BROAD = f"""\
No BROAD folder found, so there is nothing to evaluate. To get the data:
  BROAD (D. Laidig, M. Caruso, A. Cereatti, T. Seel, Data 6(7):72, 2021; CC BY 4.0) is published at
  https://github.com/dlaidig/broad; its folder data_mat/ holds the trials' .mat files (and trials.json).
    git clone --depth 1 https://github.com/dlaidig/broad
    export {ENVIRONMENT_VARIABLE}=$PWD/broad/data_mat
  then run this again (or put the files in ../shared/data/broad beside the repository)."""


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("trial", nargs="?", help="trial name (file name without .mat; default: the first)")
    parser.add_argument("--backend", choices=("c", "python"), default="c", help="estimator backend (default c)")
    args = parser.parse_args(argv)

    folder = broad_folder()
    if folder is None or not folder.is_dir():
        print(HOW_TO_GET_BROAD)
        return 0
    files = sorted(folder.glob("*.mat"))
    if args.trial:
        files = [f for f in files if f.stem == args.trial]
    if not files:
        print(f"{folder}: no trial {args.trial + '.mat' if args.trial else '.mat files'}", file=sys.stderr)
        return 2

    trial = load_trial(files[0])
    estimator = Estimator(backend=args.backend)  # the default estimator (orthogonal scheme, heading-offset form)
    result = estimator.run(trial.gyr, trial.acc, trial.mag, **trial.timing)
    figures = rmse_degrees(result.quaternion, trial.quat_ref, trial.movement)
    print(f"{trial.name}: {len(trial.movement)} samples at {trial.rate:.1f} Hz, {trial.movement.sum()} in movement")
    print("RMSE, deg (BROAD's metric, over the movement samples):")
    for name in ("total", "heading", "inclination"):
        print(f"  {name:<12} {figures[name]:.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
