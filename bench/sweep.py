"""Sweep of the correction time constants tau_acc x tau_mag for every sepahrs scheme on BROAD.

    python bench/sweep.py [PATH...] [--tau-acc 0.5 1 2 3 5 8] [--tau-mag 2 5 9 15 30] [--param K=V ...]
                          [--jobs 2] [--json FILE]

For each scheme and each (tau_acc, tau_mag) on the grid, runs the C-backend estimator on
every trial (other Estimator arguments fixed by --param, as in `sepahrs evaluate`) and takes the mean over trials of the total and inclination RMSE (deg, BROAD's
metric, runtime/metrics.py). Prints, per scheme, a markdown table (rows tau_acc, columns
tau_mag, cells `total / inclination`) and the best single parameter set for all trials
(lowest mean total RMSE, as BROAD's "TAGP"), then the best over all schemes. Progress on
stderr. The 13 trials here are a subset of BROAD; a parameter set chosen on them should be
checked on the trials held back.
"""
import argparse
import json
import multiprocessing
import sys
from pathlib import Path

import numpy as np

from sepahrs.runtime.broad import recording_files
from sepahrs.runtime.evaluate import parsed_params, progress, sepahrs_estimate, trial_figures

from accuracy import DEFAULT_DATA, SEPAHRS, cached_trial  # bench/accuracy.py, beside this script

TAU_ACC = (0.5, 1.0, 2.0, 3.0, 5.0, 8.0)  # s
TAU_MAG = (2.0, 5.0, 9.0, 15.0, 30.0)  # s


def run_task(task):
    """((attitude, scheme, tau_acc, tau_mag), trial name, figures) of one run."""
    (attitude, scheme, tau_acc, tau_mag), path, params = task
    trial = cached_trial(path)
    estimate = sepahrs_estimate(scheme, attitude, {**params, "tau_acc": tau_acc, "tau_mag": tau_mag})
    return task[0], trial.name, trial_figures(estimate(trial), trial)


def sweep(settings, paths, params, jobs):
    """{setting: {"total": mean, "inclination": mean}} over the trials, every run in `jobs` processes."""
    tasks = [(setting, path, params) for setting in settings for path in paths]
    per_trial = {setting: [] for setting in settings}
    with multiprocessing.Pool(jobs) as pool:
        for done, (setting, trial, figures) in enumerate(pool.imap_unordered(run_task, tasks, chunksize=4),
                                                         start=1):
            per_trial[setting].append(figures)
            progress(done, len(tasks), f"{setting[0]}/{setting[1]} {setting[2]:g}/{setting[3]:g} {trial}")
    return {setting: {m: float(np.mean([f[m] for f in figures])) for m in ("total", "inclination")}
            for setting, figures in per_trial.items()}


def scheme_table(means, attitude, scheme, tau_acc, tau_mag):
    """Markdown table of one scheme: rows tau_acc, columns tau_mag, cells `total / inclination` (deg)."""
    lines = ["| tau_acc \\ tau_mag (s) | " + " | ".join(f"{m:g}" for m in tau_mag) + " |",
             "|---:|" + "---:|" * len(tau_mag)]
    for a in tau_acc:
        cells = [means[(attitude, scheme, a, m)] for m in tau_mag]
        lines.append(f"| {a:g} | " + " | ".join(f"{c['total']:.2f} / {c['inclination']:.2f}" for c in cells) + " |")
    return "\n".join(lines)


def best(means, keys):
    """The key among `keys` with the lowest mean total RMSE."""
    return min(keys, key=lambda k: means[k]["total"])


def parse_args(argv):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("paths", nargs="*", type=Path, default=[DEFAULT_DATA], metavar="PATH",
                        help="BROAD files or folders (default ../shared/data/broad beside the repo)")
    parser.add_argument("--tau-acc", nargs="+", type=float, default=TAU_ACC, help="tau_acc grid, s")
    parser.add_argument("--tau-mag", nargs="+", type=float, default=TAU_MAG, help="tau_mag grid, s")
    parser.add_argument("--schemes", nargs="+", default=[f"{a}/{s}" for a, s in SEPAHRS],
                        help="attitude/scheme pairs (default all five)")
    parser.add_argument("--param", action="append", default=[], metavar="K=V",
                        help="fixed Estimator keyword argument (as in sepahrs evaluate), e.g. acc_rejection=Infinity")
    parser.add_argument("--jobs", type=int, default=2, help="worker processes (default 2)")
    parser.add_argument("--json", type=Path, metavar="FILE", help="write every mean as JSON")
    return parser.parse_args(argv)


def main(argv=None):
    args = parse_args(argv)
    schemes = [tuple(pair.split("/")) for pair in args.schemes]
    settings = [(a, s, ta, tm) for a, s in schemes for ta in args.tau_acc for tm in args.tau_mag]
    paths = [str(f) for p in args.paths for f in recording_files(p)]
    params = parsed_params(args.param)
    means = sweep(settings, paths, params, args.jobs)
    print(f"Mean over {len(paths)} BROAD trials of the RMSE (deg), cells `total / inclination`; "
          f"fixed parameters {params or 'none (defaults)'}.\n")
    for attitude, scheme in schemes:
        keys = [k for k in settings if k[:2] == (attitude, scheme)]
        top = best(means, keys)
        print(f"### {attitude}/{scheme}\n\n{scheme_table(means, attitude, scheme, args.tau_acc, args.tau_mag)}\n")
        print(f"best one set for all trials: tau_acc={top[2]:g} s, tau_mag={top[3]:g} s -> "
              f"total {means[top]['total']:.2f}, inclination {means[top]['inclination']:.2f}\n")
    top = best(means, settings)
    print(f"best over all schemes: {top[0]}/{top[1]} tau_acc={top[2]:g} s, tau_mag={top[3]:g} s -> "
          f"total {means[top]['total']:.2f}, inclination {means[top]['inclination']:.2f}")
    if args.json:
        args.json.write_text(json.dumps([{"attitude": k[0], "scheme": k[1], "tau_acc": k[2], "tau_mag": k[3], **v}
                                         for k, v in means.items()], indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
