"""Parameter sweep of sepahrs on BROAD: the accelerometer low-pass against the heading
correction for each scheme, and one-dimensional sweeps of further parameters at the defaults.

    python bench/sweep.py [PATH...] [--schemes dcm/orthogonal ...] [--tau-acc 1 2 3 4 5] [--tau-mag 9 15 20 30]
                          [--line NAME V V ...] [--param K=V ...] [--jobs 2] [--json FILE]

Grid: tau_acc (s, time constant of the 2nd-order low-pass (Butterworth damping) of the accelerometer in
the gyro frame) x tau_mag (s, the magnetometer stage K_m = (1 - exp(-T / tau_mag)) I per correction interval T).
Lines (default bias_sigma_motion in {0.05, 0.1, 0.2} deg/s and tau_acc_stage in {0.003, 0.01, 0.03,
0.1} s): one parameter varied, every other at its default. Every other Estimator argument is
fixed by --param (as in `sepahrs evaluate`), else at its default (docs/parameters.md).

Each setting runs the C-backend estimator on every trial; a cell is the mean over trials of
the total / heading / inclination RMSE (deg, BROAD's metric, tools/metrics.py). Prints
markdown tables per scheme, the best single parameter set for all trials (lowest mean total
RMSE, as BROAD's "TAGP"), how flat the grid is around it (how many cells are within 0.05
and 0.1 deg of the best total), and the best over all schemes. Progress on stderr. The 13
trials here are a subset of BROAD; a set chosen on them should be checked on the trials held
back.
"""
import argparse
import json
import math
import multiprocessing
import sys
from pathlib import Path

import numpy as np

from sepahrs.tools.broad import recording_files
from sepahrs.tools.evaluate import METRICS, parsed_params, progress, sepahrs_estimate, trial_figures
from sepahrs.runtime.params import Params

from accuracy import DEFAULT_HELP, SEPAHRS, broad_paths, cached_trial  # bench/accuracy.py, beside this script

TAU_ACC = (1.0, 2.0, 3.0, 4.0, 5.0)  # s, accelerometer low-pass
TAU_MAG = (9.0, 15.0, 20.0, 30.0)  # s, magnetometer stage
LINES = (("bias_sigma_motion", tuple(math.radians(x) for x in (0.05, 0.1, 0.2))),  # rad/s
         ("tau_acc_stage", (0.003, 0.01, 0.03, 0.1)))  # s
FLATNESS = (0.05, 0.1)  # deg above the best mean total RMSE


def run_task(task):
    """(setting, figures) of one setting (attitude, scheme, ((name, value), ...)) on one trial file, run online or
    (`offline`) smoothed."""
    setting, path, params, offline = task
    attitude, scheme, overrides = setting
    trial = cached_trial(path)
    estimate = sepahrs_estimate(scheme, attitude, {**params, **dict(overrides)}, offline=offline)
    return setting, trial.name, trial_figures(estimate(trial), trial)


def sweep(settings, paths, params, jobs):
    """{setting: {metric: mean over the trials}}, every run in `jobs` processes."""
    tasks = [(setting, path, params, False) for setting in settings for path in paths]
    per_trial = {setting: [] for setting in settings}
    with multiprocessing.Pool(jobs) as pool:
        for done, (setting, trial, figures) in enumerate(pool.imap_unordered(run_task, tasks, chunksize=4),
                                                         start=1):
            per_trial[setting].append(figures)
            progress(done, len(tasks), f"{setting[0]}/{setting[1]} {dict(setting[2])} {trial}")
    return {setting: {m: float(np.mean([f[m] for f in figures])) for m in METRICS}
            for setting, figures in per_trial.items()}


def cell(figures):
    """`total / heading / inclination` (deg, 2 decimals)."""
    return " / ".join(f"{figures[m]:.2f}" for m in METRICS)


def grid_setting(attitude, scheme, tau_acc, tau_mag):
    """The setting of one grid cell: (attitude, scheme, (("tau_acc", s), ("tau_mag", s)))."""
    return attitude, scheme, (("tau_acc", tau_acc), ("tau_mag", tau_mag))


def grid_table(means, attitude, scheme, tau_acc, tau_mag):
    """Markdown table of one scheme: rows tau_acc, columns tau_mag, cells `total / heading / inclination`."""
    lines = ["| tau_acc \\ tau_mag (s) | " + " | ".join(f"{m:g}" for m in tau_mag) + " |",
             "|---:|" + "---:|" * len(tau_mag)]
    for a in tau_acc:
        cells = [cell(means[grid_setting(attitude, scheme, a, m)]) for m in tau_mag]
        lines.append(f"| {a:g} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def line_table(means, attitude, scheme, name, values):
    """Markdown table of one parameter varied at the defaults: one row per value."""
    default = getattr(Params(), name)
    lines = [f"| {name} | total / heading / inclination (deg) |", "|---:|---:|"]
    lines += [f"| {v:g}{' (default)' if v == default else ''} | {cell(means[(attitude, scheme, ((name, v),))])} |"
              for v in values]
    return "\n".join(lines)


def best(means, keys):
    """The key among `keys` with the lowest mean total RMSE."""
    return min(keys, key=lambda k: means[k]["total"])


def flatness(means, keys):
    """`k of n cells within d deg` for each d of FLATNESS, and the range of the mean total RMSE."""
    totals = np.array([means[k]["total"] for k in keys])
    within = ", ".join(f"{int(np.sum(totals <= totals.min() + d))} of {len(keys)} within {d:g} deg" for d in FLATNESS)
    return f"{within} of the best total; totals from {totals.min():.2f} to {totals.max():.2f}"


def described(setting, means):
    """`attitude/scheme name=value ... -> total / heading / inclination`."""
    values = " ".join(f"{n}={v:g}" for n, v in setting[2])
    return f"{setting[0]}/{setting[1]} {values} -> {cell(means[setting])}"


def parse_args(argv):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("paths", nargs="*", type=Path, metavar="PATH",
                        help=f"BROAD files or folders (default {DEFAULT_HELP})")
    parser.add_argument("--tau-acc", nargs="+", type=float, default=TAU_ACC,
                        help="grid of the accelerometer low-pass time constant, s (default 1 2 3 4 5)")
    parser.add_argument("--tau-mag", nargs="+", type=float, default=TAU_MAG,
                        help="grid of the magnetometer stage time constant, s (default 9 15 20 30)")
    parser.add_argument("--line", nargs="+", action="append", metavar=("NAME", "V"),
                        help="one parameter and its values, the rest at the defaults; repeatable "
                             "(default bias_sigma_motion 0.05 0.1 0.2 deg/s in rad/s and tau_acc_stage 0.003 0.01 0.03 0.1)")
    parser.add_argument("--schemes", nargs="+", default=[f"{a}/{s}" for a, s in SEPAHRS],
                        help="attitude/scheme pairs (default all five)")
    parser.add_argument("--param", action="append", default=[], metavar="K=V",
                        help="fixed Estimator keyword argument (as in sepahrs evaluate), e.g. mag_rejection=false")
    parser.add_argument("--jobs", type=int, default=2, help="worker processes (default 2)")
    parser.add_argument("--json", type=Path, metavar="FILE", help="write every mean as JSON")
    args = parser.parse_args(argv)
    args.paths = broad_paths(parser, args.paths)
    args.line = LINES if args.line is None else [(name, tuple(map(float, values))) for name, *values in args.line]
    return args


def main(argv=None):
    args = parse_args(argv)
    schemes = [tuple(pair.split("/")) for pair in args.schemes]
    grid = {s: [grid_setting(*s, a, m) for a in args.tau_acc for m in args.tau_mag] for s in schemes}
    lines = {s: [(*s, ((name, v),)) for name, values in args.line for v in values] for s in schemes}
    settings = list(dict.fromkeys(k for s in schemes for k in grid[s] + lines[s]))
    paths = [str(f) for p in args.paths for f in recording_files(p)]
    params = parsed_params(args.param)
    means = sweep(settings, paths, params, args.jobs)
    print(f"Mean over {len(paths)} BROAD trials of the RMSE (deg), cells `total / heading / inclination`; "
          f"fixed parameters {params or 'none (defaults)'}.\n")
    for attitude, scheme in schemes:
        keys = grid[(attitude, scheme)]
        print(f"### {attitude}/{scheme}\n\n{grid_table(means, attitude, scheme, args.tau_acc, args.tau_mag)}\n")
        print(f"best one set for all trials: {described(best(means, keys), means)}; {flatness(means, keys)}\n")
        for name, values in args.line:
            print(line_table(means, attitude, scheme, name, values), end="\n\n")
    print(f"best of the grids over all schemes: {described(best(means, [k for g in grid.values() for k in g]), means)}")
    if args.json:
        args.json.write_text(json.dumps([{"attitude": k[0], "scheme": k[1], **dict(k[2]), **v}
                                         for k, v in means.items()], indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
