"""How much the BROAD figure depends on each tuned default: the mean total RMSE over the trials with one
parameter at x0.5 and x2 of its default, every other at its default.

    python bench/sensitivity.py [PATH...] [--param K=V ...] [--jobs 2]

PATH: BROAD files or folders (default the BROAD folder: $SEPAHRS_BROAD, else ../shared/data/broad beside the
repository where present). For each parameter of TUNED the table gives the mean over the trials of the total
RMSE (deg, BROAD's metric) at x0.5, x1 and x2, the paired change from the default (mean of the per-trial
differences, and its standard error over trials) and whether the change at x2 exceeds that standard error: a
parameter whose x2 moves the figure less than its standard error is not determined by these recordings and
should not be tuned on them (its default rests on its mechanism alone). Progress on stderr.
"""
import argparse
import multiprocessing
import sys
from pathlib import Path

import numpy as np

from sepahrs.runtime.params import Params
from sepahrs.tools.broad import recording_files
from sepahrs.tools.evaluate import parsed_params, progress

from accuracy import DEFAULT_HELP, broad_paths  # bench/accuracy.py, beside this script
from sweep import run_task  # bench/sweep.py: one setting on one trial

TUNED = ("tau_acc", "bias_sigma_motion", "tau_mag", "tau_heading_bias")  # the defaults bench/tune.py chooses among
FACTORS = (0.5, 1.0, 2.0)
FORM = (Params.attitude, Params.scheme)  # the defaults' attitude form and scheme


def totals(settings, paths, params, jobs):
    """{setting: {trial: total RMSE}} of every setting on every trial, in `jobs` processes."""
    tasks = [(setting, path, params, False) for setting in settings for path in paths]
    found = {setting: {} for setting in settings}
    with multiprocessing.Pool(jobs) as pool:
        for done, (setting, trial, figures) in enumerate(pool.imap_unordered(run_task, tasks), start=1):
            found[setting][trial] = figures["total"]
            progress(done, len(tasks), f"{dict(setting[2])} {trial}")
    return found


def paired_change(found, setting, default):
    """(mean, standard error) over the trials of the setting's total minus the default's."""
    differences = np.array([found[setting][trial] - found[default][trial] for trial in found[default]])
    return float(differences.mean()), float(differences.std(ddof=1) / np.sqrt(len(differences)))


def table(found, default_setting, params):
    """The markdown table: a row per parameter."""
    lines = ["| parameter (default) | x0.5 | x1 | x2 | change at x0.5 | change at x2 | x2 beyond its standard error |",
             "|---|---:|---:|---:|---:|---:|---|"]
    for name in TUNED:
        value = getattr(Params(**params), name)
        settings = [setting_of(name, value * factor) for factor in FACTORS]
        means = [np.mean(list(found[s].values())) for s in settings]
        (low, low_se), (high, high_se) = (paired_change(found, settings[k], default_setting) for k in (0, 2))
        lines.append(f"| {name} ({value:g}) | {means[0]:.3f} | {means[1]:.3f} | {means[2]:.3f} | "
                     f"{low:+.3f} ± {low_se:.3f} | {high:+.3f} ± {high_se:.3f} | "
                     f"{'yes' if abs(high) > high_se else 'no: not determined here'} |")
    return "\n".join(lines)


def setting_of(name, value):
    return (*FORM, ((name, value),))


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("paths", nargs="*", type=Path, metavar="PATH",
                        help=f"BROAD files or folders (default {DEFAULT_HELP})")
    parser.add_argument("--param", action="append", default=[], metavar="K=V",
                        help="a fixed Estimator parameter (as in sepahrs evaluate); repeatable")
    parser.add_argument("--jobs", type=int, default=2, help="worker processes (default 2)")
    args = parser.parse_args(argv)
    paths = [str(f) for p in broad_paths(parser, args.paths) for f in recording_files(p)]
    params = parsed_params(args.param)
    defaults = Params(**params)
    settings = list(dict.fromkeys(setting_of(name, getattr(defaults, name) * factor)
                                  for name in TUNED for factor in FACTORS))
    found = totals(settings, paths, params, args.jobs)
    default_setting = setting_of(TUNED[0], getattr(defaults, TUNED[0]))
    print(f"Mean total RMSE (deg) over {len(paths)} BROAD trials, {'/'.join(FORM)}, one parameter scaled, the "
          f"others at their defaults (fixed: {params or 'none'}); changes paired per trial, ± one standard "
          "error.\n")
    print(table(found, default_setting, params))
    return 0


if __name__ == "__main__":
    sys.exit(main())
