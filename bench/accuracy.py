"""Accuracy on BROAD of the published estimators beside every sepahrs scheme, in one run.

    python bench/accuracy.py [PATH...] [--jobs 2] [--plot FILE.png] [--json FILE.json] [--only NAME ...] [--offline]

PATH: BROAD files or folders (default the BROAD folder: $SEPAHRS_BROAD, else ../shared/data/broad beside the
repo where present; tools/data_paths.py). Prints markdown
tables (mean over trials of the total/heading/inclination RMSE in degrees, and per group),
checks the published estimators against the reference figures published for this subset, and
exits 1 if VQF with default parameters misses them by more than 0.05 deg (that check
proves the metric and the frames). A published estimator whose package (the bench extra:
vqf, ahrs, imufusion) is not installed is skipped and named in the output. Progress goes to
stderr.

Every sepahrs scheme runs twice: with the default parameters (the paper's stages plus the
accelerometer low-pass, gyro bias estimation and magnetic disturbance rejection) and as
"paper's filter" (runtime/params.py PAPER_MODE: the paper's two stages alone, tau 3 s / 9 s).

--offline runs the smoothers instead, each beside its online filter, in the same run: sepahrs' Estimator.smooth
(the default estimator forward and time-reversed) and VQF's offlineVQF (acausal, the whole trial at once), both
with default parameters. A smoother has no parameter of its own (it runs its online filter's), so its figure with
the defaults is its figure, nothing chosen for it.

Frames: BROAD's reference is body -> ENU, [w x y z]. VQF and ahrs' Mahony already output
that. ahrs' Madgwick uses an x-north, z-up earth frame (NWU), so its output is rotated
by +90 deg about up: q_ENU = Rz(90°) ⊗ q_NWU (as BROAD's own example code does).
imufusion 1.3.3's AhrsSettings(...) constructor ignores its `convention` keyword (it stays
NWU); the attribute is set after construction instead, to ENU. Fusion takes gyro in deg/s
and acceleration in g. Every estimator starts from its own initialisation; no heading
offset is removed.

Data: BROAD, D. Laidig, M. Caruso, A. Cereatti, T. Seel, Data 6(7):72, 2021, CC BY 4.0: the trials' .mat files
and trials.json of data_mat/ in https://github.com/dlaidig/broad.
"""
import argparse
import functools
import importlib.util
import json
import multiprocessing
import sys
from pathlib import Path

import numpy as np

from sepahrs.tools.broad import load_trial, recording_files
from sepahrs.tools.data_paths import WHERE, broad_folder
from sepahrs.tools.evaluate import (METRICS, bar_chart, json_safe, progress, sepahrs_estimate, summary,
                                      trial_figures)
from sepahrs.tools.metrics import quaternion_product
from sepahrs.runtime.params import ATTITUDES, PAPER_MODE, SCHEMES_OF_FORM, Params

DEFAULT_DATA = broad_folder()  # None without BROAD: then PATH is required (broad_paths)
DEFAULT_HELP = "the BROAD folder: $SEPAHRS_BROAD, else ../shared/data/broad beside the repo where present"
STANDARD_GRAVITY = 9.81  # m/s^2, to give Fusion its accelerometer in g
NWU_TO_ENU = np.array([np.sqrt(0.5), 0.0, 0.0, np.sqrt(0.5)])  # +90 deg about up

# Mean total / heading / inclination RMSE (deg) on the 13 trials: the reference figures published for this subset.
REFERENCE = {
    "VQF default": (2.54, 2.43, 0.64),
    "VQF basic": (3.71, 3.50, 0.98),
    "VQF no mag. rejection": (3.21, 3.11, 0.64),
    "Madgwick beta=0.12": (5.42, 4.42, 2.75),
    "Mahony Kp=0.74 Ki=0.0012": (7.75, 6.75, 3.30),
    "Fusion README settings": (12.04, 10.92, 3.73),
}
# The package each published estimator needs (pyproject.toml's bench extra).
PACKAGES = {"VQF default": "vqf", "VQF basic": "vqf", "VQF no mag. rejection": "vqf", "VQF offline": "vqf",
            "Madgwick beta=0.12": "ahrs", "Mahony Kp=0.74 Ki=0.0012": "ahrs", "Fusion README settings": "imufusion"}
REPRODUCTION_TOLERANCE = 0.05  # deg, for VQF default
SEPAHRS = tuple((attitude, scheme) for attitude in ATTITUDES for scheme in SCHEMES_OF_FORM[attitude])
DEFAULT = f"sepahrs {Params.attitude}/{Params.scheme}"  # the default estimator's name
# The paper's plain filter in each form: the paper mode without its form.
PAPER_FILTER = {name: value for name, value in PAPER_MODE.items() if name != "attitude"}
# --offline: each smoother, and the online filter it runs forward and time-reversed.
SMOOTHERS = {f"{DEFAULT} offline": DEFAULT, "VQF offline": "VQF default"}


def vqf_default(trial, offline=False):
    """VQF 2.1 (full version) with default parameters, 9D quaternion: online, or `offline` its offline variant
    (offlineVQF, on contiguous float64 arrays; ValueError if a magnetometer sample is missing, which it cannot
    skip)."""
    if not offline:
        from vqf import VQF
        return VQF(trial.dt).updateBatch(trial.gyr, trial.acc, trial.mag)["quat9D"]
    from vqf import offlineVQF
    if not np.all(np.isfinite(trial.mag)):
        raise ValueError(f"{trial.name}: offline VQF needs every magnetometer sample")
    gyr, acc, mag = (np.ascontiguousarray(x, dtype=np.float64) for x in (trial.gyr, trial.acc, trial.mag))
    return offlineVQF(gyr, acc, mag, trial.dt)["quat9D"]


def vqf_no_mag_rejection(trial):
    """VQF 2.1 with magnetic disturbance rejection disabled."""
    from vqf import VQF
    return VQF(trial.dt, magDistRejectionEnabled=False).updateBatch(trial.gyr, trial.acc, trial.mag)["quat9D"]


def vqf_basic(trial):
    """BasicVQF: no gyro bias estimation, no magnetic disturbance rejection."""
    from vqf import BasicVQF
    return BasicVQF(trial.dt).updateBatch(trial.gyr, trial.acc, trial.mag)["quat9D"]


def madgwick(trial, beta=0.12):
    """ahrs 0.4.0 Madgwick (MARG), gain beta; its NWU output rotated to ENU."""
    from ahrs.filters import Madgwick
    q = Madgwick(gyr=trial.gyr, acc=trial.acc, mag=trial.mag, frequency=trial.rate, gain=beta).Q
    return quaternion_product(NWU_TO_ENU, q)


def mahony(trial, k_p=0.74, k_i=0.0012):
    """ahrs 0.4.0 Mahony (MARG), gains Kp, Ki; its output is already ENU."""
    from ahrs.filters import Mahony
    return Mahony(gyr=trial.gyr, acc=trial.acc, mag=trial.mag, frequency=trial.rate, k_P=k_p, k_I=k_i).Q


def fusion(trial):
    """imufusion 1.3.3 with the README settings: gain 0.5, rejection 10 deg / 10 deg, timeout 5 s, ENU."""
    import imufusion
    settings = imufusion.AhrsSettings(sample_rate=trial.rate, gain=0.5, gyroscope_range=0.0,
                                      acceleration_rejection=10.0, magnetic_rejection=10.0, rejection_timeout=5.0)
    settings.convention = imufusion.CONVENTION_ENU  # the constructor ignores `convention`
    ahrs = imufusion.Ahrs()
    ahrs.set_settings(settings)
    gyr, acc = np.degrees(trial.gyr), trial.acc / STANDARD_GRAVITY
    q = np.empty((len(gyr), 4))
    for i in range(len(gyr)):
        ahrs.update(gyr[i], acc[i], trial.mag[i])
        q[i] = ahrs.get_quaternion()
    return q


def sepahrs(attitude, scheme, params, trial, offline=False):
    """A sepahrs scheme (9D) with Estimator arguments `params` (the rest at their defaults), C backend; `offline`:
    its Estimator.smooth."""
    return sepahrs_estimate(scheme, attitude, params, offline=offline)(trial)


def estimators():
    """{name: function trial -> (N, 4) quaternions body -> ENU}, the slowest first."""
    published = {"Mahony Kp=0.74 Ki=0.0012": mahony, "Madgwick beta=0.12": madgwick,
                 "Fusion README settings": fusion, "VQF default": vqf_default,
                 "VQF no mag. rejection": vqf_no_mag_rejection, "VQF basic": vqf_basic}
    own = {f"sepahrs {attitude}/{scheme}{label}": functools.partial(sepahrs, attitude, scheme, params)
           for label, params in (("", {}), (" paper's filter", PAPER_FILTER)) for attitude, scheme in SEPAHRS}
    smoothers = {"VQF offline": functools.partial(vqf_default, offline=True),
                 f"{DEFAULT} offline": functools.partial(sepahrs, Params.attitude, Params.scheme, {}, offline=True)}
    return {**published, **own, **smoothers}


def default_names(offline):
    """The estimators run without --only: with `offline` each smoother of SMOOTHERS beside its online filter, else
    every online estimator."""
    if offline:
        return [name for pair in SMOOTHERS.items() for name in pair]
    return [name for name in estimators() if name not in SMOOTHERS]


def missing_packages(names):
    """{estimator: package} of the estimators among `names` whose package is not installed."""
    return {name: PACKAGES[name] for name in names
            if name in PACKAGES and importlib.util.find_spec(PACKAGES[name]) is None}


@functools.lru_cache(maxsize=None)
def cached_trial(path):
    """A trial loaded once per process."""
    return load_trial(path)


def run_task(task):
    """(estimator name, trial name, figures) of one estimator on one trial file."""
    name, path = task
    trial = cached_trial(path)
    return name, trial.name, trial_figures(estimators()[name](trial), trial)


def all_figures(names, paths, jobs):
    """{estimator: {trial: figures}} over every (estimator, trial), in `jobs` processes."""
    tasks = [(name, path) for name in names for path in paths]
    figures = {name: {} for name in names}
    with multiprocessing.Pool(jobs) as pool:
        for done, (name, trial, result) in enumerate(pool.imap_unordered(run_task, tasks), start=1):
            figures[name][trial] = result
            progress(done, len(tasks), f"{name}: {trial}")
    return figures


def reference_rows(summaries):
    """Markdown table of the published estimators: measured mean against the published reference."""
    lines = ["| estimator | total | heading | inclination | README reference | largest difference |",
             "|---|---:|---:|---:|---:|---:|"]
    for name, reference in REFERENCE.items():
        if name in summaries:
            mean = summaries[name]["mean"]
            diff = max(abs(mean[m] - r) for m, r in zip(METRICS, reference))
            lines.append(f"| {name} | " + " | ".join(f"{mean[m]:.2f}" for m in METRICS)
                         + f" | {' / '.join(f'{r:.2f}' for r in reference)} | {diff:.3f} |")
    return "\n".join(lines)


def mean_table(summaries):
    """Markdown table: one row per estimator, mean total/heading/inclination RMSE (deg, 3 decimals)."""
    lines = ["| estimator | total (deg) | heading (deg) | inclination (deg) |", "|---|---:|---:|---:|"]
    lines += [f"| {name} | " + " | ".join(f"{s['mean'][m]:.3f}" for m in METRICS) + " |"
              for name, s in summaries.items()]
    return "\n".join(lines)


def group_table(summaries, metric):
    """Markdown table of one metric: one row per estimator, one column per group (deg)."""
    groups = list(next(iter(summaries.values()))["groups"])
    lines = ["| estimator | " + " | ".join(groups) + " |", "|---|" + "---:|" * len(groups)]
    lines += [f"| {name} | " + " | ".join(f"{s['groups'][g][metric]:.2f}" for g in groups) + " |"
              for name, s in summaries.items()]
    return "\n".join(lines)


def vqf_reproduced(summaries):
    """True if VQF default's mean figures are within REPRODUCTION_TOLERANCE of the README (None: not run)."""
    if "VQF default" not in summaries:
        return None
    mean = summaries["VQF default"]["mean"]
    return all(abs(mean[m] - r) <= REPRODUCTION_TOLERANCE for m, r in zip(METRICS, REFERENCE["VQF default"]))


def write_chart(path, summaries):
    """PNG bar chart of every estimator's mean total/heading/inclination RMSE."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    figure = bar_chart(plt, {name: s["mean"] for name, s in summaries.items()},
                       "BROAD, 13 trials: mean RMSE over trials")
    path.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(path, dpi=80)
    plt.close(figure)


def broad_paths(parser, paths):
    """The command line's PATHs, else [the BROAD folder]; a usage error saying where BROAD is found if neither."""
    if paths:
        return paths
    if DEFAULT_DATA is None:
        parser.error(f"no PATH and no BROAD folder: give PATH or {WHERE}")
    return [DEFAULT_DATA]


def parse_args(argv):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("paths", nargs="*", type=Path, metavar="PATH",
                        help=f"BROAD files or folders (default {DEFAULT_HELP})")
    parser.add_argument("--jobs", type=int, default=2, help="worker processes (default 2)")
    parser.add_argument("--only", nargs="+", metavar="NAME", help="run only these estimators (names as printed)")
    parser.add_argument("--offline", action="store_true",
                        help="run the smoothers (sepahrs' Estimator.smooth, VQF's offlineVQF), each beside its "
                             "online filter")
    parser.add_argument("--plot", type=Path, metavar="FILE", help="write a PNG bar chart of the means")
    parser.add_argument("--json", type=Path, metavar="FILE", help="write every summary as JSON")
    parser.add_argument("--cross-validated", action="store_true",
                        help="also print the cross-validated figures of bench/tune.py's protocol (the defaults' form; "
                             "about a minute on 2 cores the first time, then from its cache)")
    args = parser.parse_args(argv)
    args.paths = broad_paths(parser, args.paths)
    return args


def cross_validated(paths, jobs):
    """bench/tune.py's default protocol (channel by channel) on these trials: ({outer CV name: (folds, 3) held-out
    total / heading / inclination of the nested cross-validation}, the defaults it picks on all of them, the trial
    count)."""
    import tune  # bench/tune.py, beside this script (it imports this one)
    args = tune.parse_args([*map(str, paths), "--jobs", str(jobs)])
    families, fixed, trial_paths, kinds = tune.setup(args)
    c = tune.channel_study(args, families, fixed, trial_paths, kinds)
    a = tune.channel_analysed(c, args.margin)
    held_out = {name: nested for name, (nested, _) in a["nested"].items()}
    return held_out, tune.point_label(tune.channel_params(c, a["pick"])), len(c.trials)


def cross_validated_table(paths, jobs):
    """Markdown: what bench/tune.py's default protocol (channel by channel) is worth on a trial it did not choose
    on, nested cross-validation over these trials, and the defaults it picks."""
    held_out, picked, count = cross_validated(paths, jobs)
    lines = [f"| {DEFAULT}, bench/tune.py's protocol | total | heading | inclination |", "|---|---:|---:|---:|"]
    for name, figures in held_out.items():
        lines.append(f"| nested CV, outer {name} ({len(figures)} folds) | "
                     + " | ".join(f"{m:.3f}" for m in figures.mean(axis=0)) + " |")
    return "\n".join(lines) + f"\n\nThe defaults it picks on all {count} trials: {picked}"


def main(argv=None):
    args = parse_args(argv)
    names = args.only or default_names(args.offline)
    unknown = sorted(set(names) - set(estimators()))
    if unknown:
        sys.exit(f"unknown estimator(s) {unknown}; known: {list(estimators())}")
    missing = missing_packages(names)
    names = [name for name in names if name not in missing]
    if not names:
        sys.exit(f"nothing to run: not installed: {sorted(set(missing.values()))} (pip install -e '.[bench]')")
    paths = [str(f) for p in args.paths for f in recording_files(p)]
    trials = [cached_trial(path) for path in paths]
    figures = all_figures(names, paths, args.jobs)
    summaries = {name: summary(figures[name], trials) for name in names}
    print(f"BROAD, {len(trials)} trials; RMSE in degrees over `movement`, mean over trials.\n")
    if missing:
        print("Not run, package not installed (pip install -e '.[bench]'): "
              + ", ".join(f"{name} ({package})" for name, package in missing.items()) + "\n")
    print(mean_table(summaries), end="\n\n")
    if any(name in summaries for name in SMOOTHERS):
        print("A smoother has no parameter of its own: it runs its online filter's, the defaults here, so its figure "
              "with the defaults is its figure;\nnothing was chosen for it (sepahrs' two tuned defaults were chosen "
              "on these trials for the online filter).\n")
    if args.cross_validated:
        print("The first sepahrs rows are in-sample (the defaults were chosen on these trials); what the choice is "
              "worth on a recording it was not chosen on, cross-validated (bench/tune.py):\n")
        print(cross_validated_table(args.paths, args.jobs), end="\n\n")
    for metric in METRICS:
        print(f"Per group, {metric} RMSE (deg, mean over the group's trials):\n")
        print(group_table(summaries, metric), end="\n\n")
    if any(name in summaries for name in REFERENCE):
        print("Published estimators against their published reference figures:\n")
        print(reference_rows(summaries), end="\n\n")
    reproduced = vqf_reproduced(summaries)
    if reproduced is not None:
        print(f"VQF default within {REPRODUCTION_TOLERANCE} deg of the README: {'yes' if reproduced else 'NO'}")
    if args.json:
        args.json.write_text(json.dumps(json_safe(summaries), indent=2) + "\n")
    if args.plot:
        write_chart(args.plot, summaries)
    return 1 if reproduced is False else 0


if __name__ == "__main__":
    sys.exit(main())
