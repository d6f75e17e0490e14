"""How much of the BROAD figures is timing: every estimate read a fraction of a sample later or earlier.

    python bench/timing.py [PATH...] [--jobs 2] [--shifts -1 2 0.2] [--plot FILE.png] [--json FILE.json]

PATH: BROAD files or folders (default the BROAD folder, as bench/accuracy.py). Runs sepahrs (defaults, online and
Estimator.smooth) and VQF (defaults, online and offlineVQF) once on every trial, then scores each estimate read s
samples later, for s over --shifts (start stop step, in samples; default -1 to 2 by 0.2): the estimate at sample
k + s, interpolated along the estimate's own path (q_i (x) Exp(f Log(q_i^-1 q_(i+1))), i = k + floor(s),
f = s - floor(s), i clipped to the recording). A positive s reads the estimate later: it is what the figures would
be if the reference's clock were s samples behind the IMU's, or if the sensor's data lagged their time stamps by s
samples (a digital low-pass's group delay).

Prints, per estimator, the mean total / heading / inclination RMSE (deg) at every shift, the shift where the mean
inclination is least, and each trial's best shift. Nothing here is a filter setting: it measures the data. An
estimator's figure at s = 0 is its figure; the rest shows how much of it no attitude filter can remove, because it
is the time stamps'. --plot draws the mean inclination and heading against the shift (ms; VQF dashed: where a
sepahrs line is hidden, it lies under VQF's); --json writes every number. About 3 minutes on 2 cores; progress on
stderr.
"""
import argparse
import functools
import json
import multiprocessing
import sys
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

import accuracy  # bench/accuracy.py, beside this script
from sepahrs.tools.broad import recording_files
from sepahrs.tools.evaluate import METRICS, progress, saved_png, trial_figures

ESTIMATORS = (accuracy.DEFAULT, f"{accuracy.DEFAULT} offline", "VQF default", "VQF offline")


def rotations(q):
    """scipy Rotations of [w x y z] quaternions."""
    return Rotation.from_quat(np.asarray(q)[:, [1, 2, 3, 0]])


def read_later(q, shift):
    """The estimate q (N, 4) [w x y z] read `shift` samples later: interpolated along its own path between the two
    samples around k + shift, the indices clipped to the recording."""
    whole = int(np.floor(shift))
    fraction = shift - whole
    n = len(q)
    here = np.clip(np.arange(n) + whole, 0, n - 1)
    after = np.clip(here + 1, 0, n - 1)
    r = rotations(q)
    step = (r[here].inv() * r[after]).as_rotvec()
    return (r[here] * Rotation.from_rotvec(fraction * step)).as_quat()[:, [3, 0, 1, 2]]


def scored(shifts, task):
    """(estimator, trial name, (shifts, 3) total / heading / inclination RMSE in deg) of one estimator on one trial
    file, its estimate read at every shift."""
    name, path = task
    trial = accuracy.cached_trial(path)
    q = accuracy.estimators()[name](trial)
    return name, trial.name, np.array([[trial_figures(read_later(q, s), trial)[m] for m in METRICS] for s in shifts])


def table(figures, shifts, dt):
    """Markdown: mean inclination (and total) per shift, one column per estimator."""
    names = list(figures)
    lines = ["| shift (samples) | shift (ms) | " + " | ".join(f"{n}: inclination / total" for n in names) + " |",
             "|---:|---:|" + "---:|" * len(names)]
    for i, s in enumerate(shifts):
        cells = [f"{figures[n][i, :, 2].mean():.3f} / {figures[n][i, :, 0].mean():.3f}" for n in names]
        lines.append(f"| {s:+.1f} | {1000 * s * dt:+.2f} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def best_rows(figures, shifts, trial_names):
    """Markdown: per estimator, the shift of least mean inclination, its figures against s = 0, and each trial's
    best shift (samples)."""
    zero = int(np.argmin(np.abs(shifts)))
    lines = ["| estimator | best shift (samples) | at 0: total / heading / inclination | at best | "
             "each trial's best shift (samples) |", "|---|---:|---:|---:|---|"]
    for name, f in figures.items():
        best = int(np.argmin(f[:, :, 2].mean(axis=1)))
        per_trial = ", ".join(f"{shifts[int(np.argmin(f[:, j, 2]))]:+.1f}" for j in range(len(trial_names)))
        lines.append(f"| {name} | {shifts[best]:+.1f} | " + " / ".join(f"{v:.3f}" for v in f[zero].mean(axis=0))
                     + " | " + " / ".join(f"{v:.3f}" for v in f[best].mean(axis=0)) + f" | {per_trial} |")
    return "\n".join(lines)


def write_plot(path, figures, shifts, dt):
    """PNG: mean inclination and heading RMSE against the shift (ms), one line per estimator."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    figure, axes = plt.subplots(1, 2, figsize=(10, 4))
    for name, f in figures.items():
        style = {"linestyle": "--", "marker": "x"} if name.startswith("VQF") else {"linestyle": "-", "marker": "."}
        for axis, metric in zip(axes, (2, 1)):
            axis.plot(1000 * shifts * dt, f[:, :, metric].mean(axis=1), label=name, **style)
    for axis, metric in zip(axes, ("inclination", "heading")):
        axis.set_xlabel("estimate read later by (ms)")
        axis.set_ylabel(f"mean {metric} RMSE (deg)")
        axis.axvline(0, color="grey", linewidth=0.8)
        axis.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    figure.suptitle("BROAD: the figures against a shift of the time stamps")
    saved_png(plt, figure, path)


def parse_args(argv):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("paths", nargs="*", type=Path, metavar="PATH",
                        help=f"BROAD files or folders (default {accuracy.DEFAULT_HELP})")
    parser.add_argument("--jobs", type=int, default=2, help="worker processes (default 2)")
    parser.add_argument("--shifts", nargs=3, type=float, default=(-1.0, 2.0, 0.2), metavar=("START", "STOP", "STEP"),
                        help="the shifts scored, in samples, STOP included (default -1 2 0.2)")
    parser.add_argument("--plot", type=Path, metavar="FILE", help="write a PNG of the figures against the shift")
    parser.add_argument("--json", type=Path, metavar="FILE", help="write every figure as JSON")
    args = parser.parse_args(argv)
    args.paths = accuracy.broad_paths(parser, args.paths)
    start, stop, step = args.shifts
    if step <= 0 or stop < start:
        parser.error("--shifts needs START <= STOP and STEP > 0")
    args.shifts = np.round(np.arange(start, stop + step / 2, step), 6) + 0.0  # + 0.0: no -0.0
    return args


def main(argv=None):
    args = parse_args(argv)
    missing = accuracy.missing_packages(ESTIMATORS)
    if missing:
        sys.exit(f"not installed: {sorted(set(missing.values()))} (pip install -e '.[bench]')")
    paths = [str(f) for p in args.paths for f in recording_files(p)]
    trials = [accuracy.cached_trial(path) for path in paths]
    names = [t.name for t in trials]
    by_trial = {name: {} for name in ESTIMATORS}
    tasks = [(name, path) for name in ESTIMATORS for path in paths]
    with multiprocessing.Pool(args.jobs) as pool:
        for done, (name, trial, f) in enumerate(pool.imap_unordered(functools.partial(scored, args.shifts), tasks),
                                                start=1):
            by_trial[name][trial] = f
            progress(done, len(tasks), f"{name}: {trial}")
    figures = {name: np.stack([f[t] for t in names], axis=1) for name, f in by_trial.items()}
    dt = float(np.median([t.dt for t in trials]))
    print(f"BROAD, {len(trials)} trials; RMSE in degrees over `movement`, mean over trials; one sample is "
          f"{1000 * dt:.2f} ms.\n")
    print(table(figures, args.shifts, dt), end="\n\n")
    print(f"Best shift by the mean inclination; each trial's best shift in the trial order {names}:\n")
    print(best_rows(figures, args.shifts, names))
    if args.json:
        args.json.write_text(json.dumps({"shifts": args.shifts.tolist(), "dt": dt, "trials": names,
                                         "metrics": list(METRICS),
                                         "figures": {n: f.tolist() for n, f in figures.items()}}, indent=1) + "\n")
    if args.plot:
        write_plot(args.plot, figures, args.shifts, dt)
    return 0


if __name__ == "__main__":
    sys.exit(main())
