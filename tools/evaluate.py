"""`sepahrs evaluate [PATH...]`: accuracy on recordings with a reference, with BROAD's metric.

Runs the estimator (C backend) on each trial, or with --offline smooths it (Estimator.smooth:
the filter forward and time-reversed), with dt = 1 / sampling rate (BROAD) or each sample's
step from the timestamps (CSV, as `sepahrs run` does), and prints, per trial and per group,
the total, heading and inclination RMSE in degrees over the `movement` samples, NaN
reference samples ignored (tools/metrics.py). A group's figure is the mean over its trials
present; "mean" is the mean over all trials. Groups come from the trials.json beside the
files (BROAD's list). No heading offset is removed. A file that cannot be read is named in
the error, exit code 2.

The helpers (sepahrs_estimate, trial_figures, summary, json_safe, bar_chart, and parsed_params and progress
from tools/console.py) are shared with the benches.
"""
import json
import math
import sys
from pathlib import Path

import numpy as np

from sepahrs.runtime import Estimator
from sepahrs.tools.broad import load_trials
from sepahrs.tools.console import add_form_arguments, add_param_argument, markdown_table, parsed_params, progress
from sepahrs.tools.data_paths import WHERE, broad_folder
from sepahrs.tools.metrics import error_angles, rmse, rmse_degrees

METRICS = ("total", "heading", "inclination")


def add_arguments(parser):
    parser.add_argument("paths", nargs="*", metavar="PATH",
                        help="BROAD .mat/.hdf5 or CSV recordings, or folders of them (default: the BROAD folder, "
                             "$SEPAHRS_BROAD or ../shared/data/broad beside the repository)")
    add_form_arguments(parser)
    add_param_argument(parser)
    parser.add_argument("--no-mag", action="store_true", help="ignore the magnetometer (6D estimation)")
    parser.add_argument("--offline", action="store_true",
                        help="smooth each trial (Estimator.smooth: forward and time-reversed, the whole trial in "
                             "memory) instead of running the filter causally")
    parser.add_argument("--json", action="store_true",
                        help='print {"trials": ..., "groups": ..., "mean": ...} as JSON instead of tables')
    parser.add_argument("--plot", type=Path, metavar="DIR",
                        help="write per-trial error-against-time PNGs and a bar chart of the groups to DIR")


def default_folder():
    """The BROAD folder when no PATH is given (ValueError saying where to get it if there is none)."""
    folder = broad_folder()
    if folder is None:
        raise ValueError(f"no PATH given and no BROAD folder found: give a PATH or {WHERE}")
    return folder


def main(args):
    try:
        params = parsed_params(args.param)
        estimate = sepahrs_estimate(args.scheme, args.attitude, params, use_mag=not args.no_mag, offline=args.offline)
        trials = load_trials(args.paths or [default_folder()])
        check_references(trials)
        errors = {}
        for i, trial in enumerate(trials):
            progress(i, len(trials), trial.name)
            errors[trial.name] = error_angles(estimate(trial), trial.quat_ref)
        progress(len(trials), len(trials), "done")
    except (OSError, ValueError) as error:
        print(f"sepahrs evaluate: {error}", file=sys.stderr)
        return 2
    figures = {trial.name: masked_rmse_degrees(errors[trial.name], trial.movement) for trial in trials}
    result = summary(figures, trials)
    print(json.dumps(json_safe(result), indent=2) if args.json else report(result))
    if args.plot:
        write_plots(args.plot, trials, errors, result)
    return 0


def sepahrs_estimate(scheme, attitude, params, use_mag=True, offline=False):
    """A function trial -> (N, 4) quaternions of a fresh C-backend Estimator run on the trial (`offline`: its
    Estimator.smooth).

    An Estimator is built once here, so a bad scheme or parameter fails (ValueError) before any trial runs.
    """
    def new_estimator():
        return Estimator(scheme=scheme, attitude=attitude, backend="c", **params)

    try:
        new_estimator()
    except TypeError as error:  # an unknown keyword
        raise ValueError(f"--param: {error}") from None

    def estimate(trial):
        estimator, mag = new_estimator(), trial.mag if use_mag else None
        run = estimator.smooth if offline else estimator.run
        return run(trial.gyr, trial.acc, mag, **trial.timing).quaternion
    return estimate


def check_references(trials):
    """ValueError for a trial without reference quaternions (nothing to compare with)."""
    for trial in trials:
        if trial.quat_ref is None:
            raise ValueError(f"{trial.path}: no reference quaternion (CSV columns ref_w,ref_x,ref_y,ref_z)")


def trial_figures(quaternion, trial):
    """BROAD figures {"total", "heading", "inclination"} (deg) of estimated quaternions on a trial."""
    return rmse_degrees(quaternion, trial.quat_ref, trial.movement)


def masked_rmse_degrees(errors, mask):
    """RMSE in degrees over `mask` of per-sample error angles (rad) {"total", ...}."""
    return {name: float(np.degrees(rmse(errors[name], mask))) for name in METRICS}


def summary(figures, trials):
    """{"trials": figures, "groups": {group: mean over its trials}, "mean": mean over all trials}."""
    members = {}
    for trial in trials:
        for group in trial.groups:
            members.setdefault(group, []).append(trial.name)
    return {"trials": {trial.name: figures[trial.name] for trial in trials},
            "groups": {group: mean_figures([figures[n] for n in names]) for group, names in members.items()},
            "mean": mean_figures([figures[trial.name] for trial in trials])}


def mean_figures(figure_list):
    """Mean of {"total", "heading", "inclination"} dicts, metric by metric."""
    return {name: float(np.mean([f[name] for f in figure_list])) for name in METRICS}


def json_safe(value):
    """`value` with NaN floats replaced by None, so json.dumps writes valid JSON (null)."""
    if isinstance(value, dict):
        return {k: json_safe(v) for k, v in value.items()}
    return None if isinstance(value, float) and math.isnan(value) else value


def report(result):
    """Markdown tables of a summary: per trial, per group, mean."""
    rows = [(name, figures) for name, figures in result["trials"].items()]
    parts = [figures_table("trial", rows)]
    if result["groups"]:
        parts.append(figures_table("group", list(result["groups"].items())))
    parts.append(figures_table("", [("mean over trials", result["mean"])]))
    return "\n\n".join(parts)


def figures_table(title, rows):
    """A markdown table `title | total | heading | inclination` (deg, 2 decimals) of (label, figures) rows."""
    headings = [title, "total (deg)", "heading (deg)", "inclination (deg)"]
    return markdown_table(headings, [[label] + [f"{figures[m]:.2f}" for m in METRICS] for label, figures in rows])


def write_plots(folder, trials, errors, result):
    """Per-trial error-against-time PNGs (<trial>.png) and a bar chart of the groups (groups.png) in `folder`."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    folder.mkdir(parents=True, exist_ok=True)
    for trial in trials:
        figure = error_time_figure(plt, trial, errors[trial.name], result["trials"][trial.name])
        figure.savefig(folder / f"{trial.name}.png", dpi=80)
        plt.close(figure)
    groups = result["groups"] or {"all": result["mean"]}
    figure = bar_chart(plt, {group: figures for group, figures in groups.items()}, "RMSE per group")
    figure.savefig(folder / "groups.png", dpi=80)
    plt.close(figure)


def error_time_figure(plt, trial, errors, figures):
    """Figure of the total/heading/inclination error (deg) against time; grey = outside `movement`."""
    t = trial.times
    figure, axes = plt.subplots(figsize=(8, 3))
    for name in METRICS:
        axes.plot(t, np.degrees(errors[name]), linewidth=0.7, label=f"{name} (RMSE {figures[name]:.2f})")
    axes.fill_between(t, 0, 1, where=~trial.movement, color="0.85", transform=axes.get_xaxis_transform(),
                      label="not evaluated")
    axes.set(xlabel="time (s)", ylabel="error (deg)", title=trial.name)
    axes.legend(fontsize=7, loc="upper right")
    figure.tight_layout()
    return figure


def bar_chart(plt, figures_by_label, title):
    """Grouped bars of total/heading/inclination (deg) for each label of {label: figures}."""
    labels = list(figures_by_label)
    x = np.arange(len(labels))
    figure, axes = plt.subplots(figsize=(max(6, 0.6 * len(labels) + 2), 3.5))
    for k, name in enumerate(METRICS):
        axes.bar(x + (k - 1) * 0.27, [figures_by_label[label][name] for label in labels], 0.27, label=name)
    axes.set_xticks(x, labels, rotation=35, ha="right", fontsize=7)
    axes.set(ylabel="RMSE (deg)", title=title)
    axes.legend(fontsize=7)
    figure.tight_layout()
    return figure


def saved_png(plt, figure, path, dpi=80):
    """Writes `figure` to the PNG `path` (its folder made) laid out tight, and closes it."""
    figure.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(path, dpi=dpi)
    plt.close(figure)
