"""The correction_period trade-off: BROAD accuracy and C instructions per update for each period.

    python bench/multirate.py [--periods 0 0.02 0.05 0.1 0.2] [PATH...]

For each correction_period P (s), every other parameter at its default:
- the mean RMSE over the BROAD trials (total / heading / inclination, deg, BROAD's metric) of the
  C-backend estimator, as `sepahrs evaluate PATH --param correction_period=P` gives it;
- instructions per sepahrs_update (the defaults' form and scheme, double) under callgrind, as bench/speed.py
  counts them:
  bench/speed_driver.c with correction_period=P on speed.py's samples (the first 20,000 of its default
  BROAD trial), at dt = 0.01 s (100 Hz) and at BROAD's dt = 0.0035 s (285.7 Hz).
Prints a markdown table; progress on stderr. Needs valgrind for the instruction columns.
"""
import argparse
import shutil
import sys
import tempfile
from pathlib import Path

from sepahrs.runtime import Params
from sepahrs.tools.broad import load_trials
from sepahrs.tools.evaluate import mean_figures, sepahrs_estimate, trial_figures

from accuracy import DEFAULT_HELP, broad_paths  # bench/accuracy.py, beside this script
from speed import DEFAULT_TRIAL, RATES, driver_command, per_update, recording, samples_file, sepahrs_driver

PERIODS = (0.0, 0.02, 0.05, 0.1, 0.2)  # s


def broad_means(trials, period):
    """{"total", "heading", "inclination"}: the mean RMSE over the trials with this correction_period."""
    estimate = sepahrs_estimate(Params.scheme, Params.attitude, {"correction_period": period})
    return mean_figures([trial_figures(estimate(trial), trial) for trial in trials])


def instructions_per_update(driver, samples, period, rate):
    """Instructions per sepahrs_update of the defaults with this correction_period at a rate of speed.RATES, or
    None without the driver."""
    return None if driver is None else per_update(driver_command(driver, samples, RATES[rate],
                                                                 options={"correction_period": period}))


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("paths", nargs="*", type=Path, metavar="PATH",
                        help=f"BROAD recordings or folders (default {DEFAULT_HELP})")
    parser.add_argument("--periods", nargs="+", type=float, default=PERIODS, help="correction periods, s")
    args = parser.parse_args(argv)
    trials = load_trials(broad_paths(parser, args.paths))
    counting = shutil.which("valgrind") is not None
    if not counting:
        print("multirate: valgrind not found: no instruction counts", file=sys.stderr)
    rows = []
    with tempfile.TemporaryDirectory() as build:
        driver = sepahrs_driver(Path(build)) if counting else None
        samples = samples_file(Path(build), *recording(DEFAULT_TRIAL)[:3])
        for period in args.periods:
            print(f"multirate: correction_period {period} s", file=sys.stderr)
            figures = broad_means(trials, period)
            counts = [instructions_per_update(driver, samples, period, rate) for rate in ("100 Hz", "285.7 Hz")]
            rows.append((period, figures, counts))
    print(f"{len(trials)} BROAD trials, mean RMSE (deg); instructions per sepahrs_update "
          f"({Params.attitude}/{Params.scheme}, callgrind, double, -O2)\n")
    print("| correction_period (s) | total | heading | inclination | instructions, 100 Hz | instructions, 285.7 Hz |")
    print("|---:|---:|---:|---:|---:|---:|")
    for period, f, counts in rows:
        cells = " | ".join("n/a" if c is None else f"{c:,.0f}" for c in counts)
        print(f"| {period:g} | {f['total']:.4f} | {f['heading']:.4f} | {f['inclination']:.4f} | {cells} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
