"""Choose the estimator's defaults on BROAD by cross-validation, and estimate what the choice is worth
on a recording it was not chosen on.

    python bench/tune.py [PATH...] [--acc-family SPEC ...] [--mag-family SPEC ...] [--family SPEC ...]
                         [--scheme orthogonal] [--attitude dcm] [--param K=V ...] [--margin DEG] [--jobs 1]
                         [--cache FILE] [--json FILE] [--plot FILE.png] [--vqf] [--offline]

PATH: BROAD files or folders with their trials.json (default the BROAD folder: $SEPAHRS_BROAD, else
../shared/data/broad beside the repo where present).

Families. A family is a set of free parameters, each with a grid of values, e.g. "tau_acc=1,2,3
tau_mag=10,20" ("" frees none); every other parameter is at its default (docs/parameters.md) or fixed by
--param. Any parameter of the model can be free; an unknown name is an error naming the known ones.

Channel by channel (the default). The filter's channels are separated: the tilt is a function of the
accelerometer channel's parameters alone (bit for bit with the DCM's separated schemes). So the protocol
chooses them first, by the INCLINATION error (families ACC_FAMILIES below, or --acc-family), with every
magnetometer parameter at its default, and then the magnetometer channel's, by the HEADING error with the
accelerometer channel's pick (MAG_FAMILIES, or --mag-family): each on the error it determines, so that the
tilt is not traded for heading. --family SPEC ... runs the one-stage protocol instead: the families chosen
among by the TOTAL error.

The per-trial table. Every grid point runs once on every trial (C backend) and its figures (BROAD's
total / heading / inclination RMSE in degrees over `movement`, tools/metrics.py) go to a JSON cache
keyed by the scheme, the attitude form, every parameter's value and the model hash
(generated/python/model.py MODEL_HASH), so a model change or a new default starts afresh. Default
cache: $XDG_CACHE_HOME/sepahrs/tune.json ($XDG_CACHE_HOME defaults to ~/.cache), outside the
repository. Progress with an ETA goes to stderr. Everything below is computed from that table alone.

The protocol, for each family (by the stage's error):
- in-sample: the grid point with the lowest mean error over all trials, and its mean. The point was
  chosen on the trials it is scored on, so this figure is OPTIMISTIC (the more points, the more so);
- leave-one-trial-out cross-validation (LOTO): for each trial, the point with the lowest mean error
  over the other trials is scored on the trial held out; the CV mean is the mean of these held-out
  figures, with a standard error (standard deviation over trials / sqrt(trials));
- leave-one-group-out cross-validation (LOGO): the same with a whole kind of recording held out.
  The kind is the trial's trials.json group of category "motion" (rotation, translation, combined)
  or "disturbance" (tapping, vibration, stationary_magnet, ...): every BROAD trial has exactly one,
  so the kinds partition the trials (here 6 kinds of 1 to 4 trials). Trials of one kind are
  near-replicates (the same motion script or disturbance), so LOTO keeps a sibling of the held-out
  trial in the training set; LOGO asks how a choice does on a kind it was not tuned on, as the
  held-back BROAD trials (combined motions, office, mixed) are. Coarser groupings (undisturbed /
  disturbed: two folds, each trained on the other half only) are too few folds; speed or breaks
  cover the undisturbed trials only, so they do not partition;
- which grid point each fold chose: a choice that changes from fold to fold is not determined by
  the data.

Choosing the family (the margin rule): the simplest family (fewest free parameters; among equals
the first listed) that no family beats by more than a margin in LOTO CV mean error. The margin is
--margin in degrees, else one standard error of the paired per-trial difference between the family
and the best family: paired, because the families are scored on the same trials, whose difficulty
varies far more than the families differ. A bigger family must earn its parameters.

Nested CV, the headline. Choosing the family by CV and then quoting that family's CV figure is
optimistic again: the family was picked after seeing every trial. So the whole protocol (both stages:
inner LOTO CV on the training trials, the margin rule, the grid point by mean over the training trials)
runs inside each outer fold, and only the held-out trial scores it. The mean over the outer folds (LOTO;
LOGO too, the harder question) estimates what a user can expect on a new recording from this
procedure. Its standard error is the spread over trials / sqrt(trials): the folds share training
trials, so read it as a guide, not a confidence interval.

The defaults the protocol picks: the protocol applied to all trials, printed as --param lines and as
a table beside the current defaults, with both parameter sets' in-sample means. Caveat: parameters
free in no family stay at their defaults, some of which were set looking at these 13 trials (see
docs/results.md), so every figure here is honest about the free parameters only.

--vqf runs VQF with its default parameters (bench/accuracy.py vqf_default; the bench extra's vqf)
on the same trials in the same run and prints its mean beside. --offline scores the smoother
(Estimator.smooth) instead of the online filter, the same protocol on its figures (cached apart), and --vqf
then runs offlineVQF. --json FILE writes every figure,
--plot FILE.png per-trial bars (current defaults and chosen defaults in-sample, nested-CV held out).
"""
import argparse
import collections
import dataclasses
import functools
import itertools
import json
import math
import multiprocessing
import os
import sys
import time
from pathlib import Path

import numpy as np

from sepahrs.generated.python.model import MODEL_HASH, PARAMETERS
from sepahrs.runtime.params import Params, coerced
from sepahrs.tools.broad import GROUPS_FILE, recording_files, trial_groups
from sepahrs.tools.console import add_form_arguments
from sepahrs.tools.evaluate import METRICS, json_safe, parsed_params, progress, saved_png, sepahrs_estimate

from accuracy import DEFAULT_HELP, all_figures, broad_paths, missing_packages  # bench/accuracy.py, beside this script
from sweep import run_task  # bench/sweep.py: one setting on one trial

TAU_ACC = (1.0, 2.0, 3.0, 4.0, 5.0)  # s, accelerometer low-pass
TAU_MAG = (10.0, 15.0, 20.0, 30.0, 45.0)  # s, magnetometer stage
BIAS_SIGMA_MOTION = tuple(math.radians(x) for x in (0.05, 0.1, 0.2))  # rad/s, the bias filter's std in motion
TAU_HEADING_BIAS = (40.0, 80.0, 160.0, math.inf)  # s, heading rate integral at rest
# The default run, channel by channel: the accelerometer channel's families, then the magnetometer channel's.
ACC_FAMILIES = (
    {"tau_acc": TAU_ACC},
    {"tau_acc": TAU_ACC, "bias_sigma_motion": BIAS_SIGMA_MOTION},
)
MAG_FAMILIES = (
    {"tau_mag": TAU_MAG},
    {"tau_mag": TAU_MAG, "tau_heading_bias": TAU_HEADING_BIAS},
)
KIND_CATEGORIES = ("motion", "disturbance")  # trials.json categories whose group is a trial's kind (LOGO)
SAVE_INTERVAL = 30.0  # s between cache writes during a run
TOTAL, HEADING, INCLINATION = (METRICS.index(name) for name in ("total", "heading", "inclination"))


# ---------------------------------------------------------------- families and grid points

def parsed_family(spec):
    """{name: (value, ...)} from "tau_acc=1,2,3 tau_mag=10,20" ("" is the family with no free parameter);
    ValueError naming the spec for a malformed item, an unknown or repeated name, or a bad value."""
    family = {}
    for item in spec.split():
        name, sep, values = item.partition("=")
        if not sep or not name or not values:
            raise ValueError(f"--family {spec!r}: expected NAME=V,V,..., e.g. tau_mag=10,20,30; got {item!r}")
        if name in family:
            raise ValueError(f"--family {spec!r}: {name} given twice")
        family[name] = values.split(",")
    return checked_family(family, f"--family {spec!r}")


def checked_family(family, source):
    """The family {name: values} with every value converted to its parameter's type (runtime.params.coerced);
    ValueError naming `source` for an unknown name, scheme or attitude (one per run), or a bad value."""
    checked = {}
    for name, values in family.items():
        if name in ("scheme", "attitude"):
            raise ValueError(f"{source}: {name} is set by --{name}, one per run")
        if name not in PARAMETERS:
            raise ValueError(f"{source}: unknown estimator parameter {name!r}; known: {', '.join(PARAMETERS)}")
        try:
            checked[name] = tuple(coerced(name, value) for value in values)
        except ValueError as error:
            raise ValueError(f"{source}: {error}") from None
    return checked


def free_size(family):
    """Number of free parameters of a family: those with more than one value."""
    return sum(len(values) > 1 for values in family.values())


def grid_points(family):
    """Every grid point of a family, as {name: value}, the last name varying fastest; [{}] for no parameter."""
    names = list(family)
    return [dict(zip(names, values)) for values in itertools.product(*(family[n] for n in names))]


def format_value(value):
    """A parameter value as --param takes it: 20 for 20.0, inf, true/false, a choice's name."""
    if isinstance(value, bool):
        return "true" if value else "false"
    return f"{value:g}" if isinstance(value, float) else str(value)


def point_label(point):
    """`tau_acc=3 tau_mag=20`, or `defaults` for the point of no free parameter."""
    return " ".join(f"{name}={format_value(value)}" for name, value in point.items()) or "defaults"


def family_label(index, family):
    """`F2 (tau_acc, tau_mag)`, `F0 (defaults)`."""
    return f"F{index} ({', '.join(family) or 'defaults'})"


def check_families(families, fixed):
    """ValueError if a family frees a parameter that --param fixes (which value would hold is unclear)."""
    for family in families:
        both = sorted(set(family) & set(fixed))
        if both:
            raise ValueError(f"{', '.join(both)}: both fixed by --param and free in a --family; drop one")


def check_parameter_sets(scheme, attitude, parameter_sets):
    """ValueError naming the first parameter set the estimator refuses, before anything runs."""
    for params in parameter_sets:
        try:
            sepahrs_estimate(scheme, attitude, params)
        except ValueError as error:
            raise ValueError(f"{attitude}/{scheme} with {point_label(params)}: {error}") from None


# ---------------------------------------------------------------- trials and their kinds

def data_paths(paths):
    """The recording files (str) the command-line paths stand for; ValueError with a hint if there are none."""
    try:
        return [str(f) for p in paths for f in recording_files(Path(p))]
    except ValueError as error:
        raise ValueError(f"{error}; give PATH, a folder of BROAD .mat files with its {GROUPS_FILE} "
                         f"(default {DEFAULT_HELP})") from None


def trial_name(path):
    """A trial's name: its file name without suffix (as tools/broad.py names it)."""
    return Path(path).stem


def trial_kind(groups, categories):
    """The one group among `groups` whose category (`categories`: {group: category}) is in KIND_CATEGORIES;
    ValueError if there is not exactly one."""
    kinds = [g for g in groups if categories.get(g) in KIND_CATEGORIES]
    if len(kinds) != 1:
        raise ValueError(f"expected exactly one group of category {' or '.join(KIND_CATEGORIES)}, got {kinds}")
    return kinds[0]


def trial_kinds(paths):
    """The kind (LOGO group) of every trial file, from the trials.json beside it."""
    kinds = []
    for path in paths:
        groups_file = Path(path).parent / GROUPS_FILE
        if not groups_file.is_file():
            raise ValueError(f"{path}: no {GROUPS_FILE} beside it, so no kind for leave-one-group-out CV")
        categories = {g["name"]: g.get("category", "") for g in json.loads(groups_file.read_text())["groups"]}
        try:
            kinds.append(trial_kind(trial_groups(trial_name(path), groups_file), categories))
        except ValueError as error:
            raise ValueError(f"{path} in {groups_file}: {error}") from None
    return kinds


# ---------------------------------------------------------------- the per-trial table: runs and cache

def default_cache_path():
    """$XDG_CACHE_HOME/sepahrs/tune.json, $XDG_CACHE_HOME defaulting to ~/.cache."""
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "sepahrs" / "tune.json"


def cache_key(scheme, attitude, params, offline=False, model_hash=MODEL_HASH):
    """The cache key of one parameter set: the model hash and every parameter's value (defaults filled in),
    so the same set given two ways shares a key and a model change or a new default gets a new one; `offline`
    (the smoother's figures) marked in it."""
    full = dataclasses.asdict(Params(**params, scheme=scheme, attitude=attitude))
    return json.dumps({"model": model_hash, "params": full, **({"offline": True} if offline else {})}, sort_keys=True)


def load_cache(path):
    """{key: {trial: figures}} from the cache file, {} if there is none yet."""
    return json.loads(path.read_text()) if path.is_file() else {}


def save_cache(path, cache):
    """Write the cache atomically (a half-written file is never left)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    partial = path.with_suffix(".partial")
    partial.write_text(json.dumps(cache))
    os.replace(partial, path)


def missing_runs(cache, keys, paths):
    """(key, path) of each (parameter set, trial file) not in the cache yet."""
    return [(key, path) for key in keys for path in paths if trial_name(path) not in cache.get(key, {})]


def eta(done, total, elapsed):
    """`ETA 3m05s` from the time so far (s) of `done` of `total` runs."""
    if done == 0:
        return "ETA ?"
    left = elapsed / done * (total - done)
    return f"ETA {int(left // 60)}m{int(left % 60):02d}s"


def run_missing(cache, cache_path, scheme, attitude, keyed_sets, paths, jobs, offline):
    """Run every (parameter set, trial) missing from the cache in `jobs` processes (bench/sweep.py run_task; online
    or smoothed), adding to the cache and saving it every SAVE_INTERVAL s and at the end, also when interrupted."""
    tasks = [((attitude, scheme, tuple(keyed_sets[key].items())), path, {}, offline)
             for key, path in missing_runs(cache, keyed_sets, paths)]
    if not tasks:
        return
    key_of = {tuple(params.items()): key for key, params in keyed_sets.items()}
    start = last_save = time.monotonic()
    try:
        with multiprocessing.Pool(jobs) as pool:
            for done, ((_, _, overrides), trial, figures) in enumerate(
                    pool.imap_unordered(run_task, tasks, chunksize=4), start=1):
                cache.setdefault(key_of[overrides], {})[trial] = {m: float(figures[m]) for m in METRICS}
                progress(done, len(tasks), f"{eta(done, len(tasks), time.monotonic() - start)} "
                                           f"{point_label(dict(overrides))} {trial}")
                if time.monotonic() - last_save > SAVE_INTERVAL:
                    save_cache(cache_path, cache)
                    last_save = time.monotonic()
    finally:
        save_cache(cache_path, cache)


def figure_table(cache, keys, trials):
    """(points, trials, metrics) array of the cached figures, metrics in METRICS order."""
    return np.array([[[cache[key][trial][m] for m in METRICS] for trial in trials] for key in keys])


# ---------------------------------------------------------------- the protocol (pure functions of the table)
# A family's table `figures` is a (points, trials, metrics) array; trials are indices into its 2nd axis.
# A fold is (training trials, held-out trials).

def loto_folds(trials):
    """Leave-one-trial-out folds over the trial indices `trials`."""
    trials = list(trials)
    return [([t for t in trials if t != held_out], [held_out]) for held_out in trials]


def group_folds(labels):
    """Leave-one-group-out folds over all trials: one per distinct label, in order of first appearance."""
    return [([t for t, k in enumerate(labels) if k != label], [t for t, k in enumerate(labels) if k == label])
            for label in dict.fromkeys(labels)]


def mean_errors(figures, trials, metric=TOTAL):
    """Mean RMSE of `metric` over `trials` of every point; NaN (a failed run) counts as infinitely bad."""
    return np.nan_to_num(figures[:, trials, metric].mean(axis=1), nan=np.inf)


def best_point(figures, trials, metric=TOTAL):
    """Index of the point with the lowest mean RMSE of `metric` over `trials` (ties: the first in grid order)."""
    return int(np.argmin(mean_errors(figures, trials, metric)))


def cross_validated(figures, folds, metric=TOTAL):
    """(held_out, choices): held_out (trials, metrics) the figures of each held-out trial at the point
    chosen by `metric` on its fold's training trials (NaN for trials no fold holds out); choices the point
    per fold."""
    held_out = np.full(figures.shape[1:], np.nan)
    choices = []
    for train, test in folds:
        choice = best_point(figures, train, metric)
        held_out[test] = figures[choice, test]
        choices.append(choice)
    return held_out, choices


def standard_error(values):
    """Standard error of the mean of `values` along the first axis (standard deviation / sqrt(n))."""
    values = np.asarray(values, dtype=float)
    return np.std(values, axis=0, ddof=1) / np.sqrt(len(values))


def chosen_family(held_out_totals, sizes, margin=None):
    """Index of the simplest family (fewest free parameters `sizes`, then the first) whose CV mean total is
    within the margin of the lowest one, i.e. that no family beats by more than the margin.

    held_out_totals: per family, the held-out total RMSE (deg) of the same trials in the same order.
    margin: deg; None for one standard error of the paired per-trial difference to the best family."""
    means = np.nan_to_num([np.mean(t) for t in held_out_totals], nan=np.inf)
    best = int(np.argmin(means))
    for family in sorted(range(len(sizes)), key=lambda f: (sizes[f], f)):
        allowed = margin if margin is not None else standard_error(
            np.asarray(held_out_totals[family]) - np.asarray(held_out_totals[best]))
        if means[family] - means[best] <= allowed:
            return family
    return best  # only when every mean is infinite


def protocol_choice(tables, sizes, train, margin=None, metric=TOTAL):
    """(family, point) the protocol picks from the training trials `train`: the family by inner LOTO CV of
    `metric` and the margin rule, then its point with the lowest mean of `metric` over `train`."""
    inner = [cross_validated(figures, loto_folds(train), metric)[0][train, metric] for figures in tables]
    family = chosen_family(inner, sizes, margin)
    return family, best_point(tables[family], train, metric)


def nested_cross_validated(tables, sizes, outer_folds, margin=None):
    """(held_out, choices): the whole protocol (protocol_choice) run on each outer fold's training trials and
    scored on its held-out trials; held_out (trials, metrics), choices the (family, point) per outer fold."""
    held_out = np.full(tables[0].shape[1:], np.nan)
    choices = []
    for train, test in outer_folds:
        family, point = protocol_choice(tables, sizes, train, margin)
        held_out[test] = tables[family][point, test]
        choices.append((family, point))
    return held_out, choices


def channel_choice(acc_tables, acc_sizes, mag_tables, mag_sizes, train, margin=None):
    """((acc family, point), (mag family, point)) the channel-by-channel protocol picks from `train`: the
    accelerometer channel's parameters by the inclination error (the protocol_choice of the acc families),
    then, with those, the magnetometer channel's by the heading error. mag_tables[(acc family, point)] are the
    mag families' tables with that accelerometer point."""
    acc = protocol_choice(acc_tables, acc_sizes, train, margin, INCLINATION)
    return acc, protocol_choice(mag_tables[acc], mag_sizes, train, margin, HEADING)


def nested_channel_cross_validated(acc_tables, acc_sizes, mag_tables, mag_sizes, outer_folds, margin=None):
    """(held_out, choices): channel_choice run on each outer fold's training trials and scored on its held-out
    trials; choices the ((acc family, point), (mag family, point)) per outer fold."""
    held_out = np.full(acc_tables[0].shape[1:], np.nan)
    choices = []
    for train, test in outer_folds:
        acc, (family, point) = channel_choice(acc_tables, acc_sizes, mag_tables, mag_sizes, train, margin)
        held_out[test] = mag_tables[acc][family][point, test]
        choices.append((acc, (family, point)))
    return held_out, choices


def family_results(figures, loto, logo, metric=TOTAL):
    """In-sample best, LOTO and LOGO CV by `metric` of one family's table: {"in_sample": {"point", "mean"},
    "loto"/"logo": {"held_out", "choices", "mean", "se"}}."""
    every_trial = list(range(figures.shape[1]))
    point = best_point(figures, every_trial, metric)
    results = {"in_sample": {"point": point, "mean": figures[point].mean(axis=0)}}
    for name, folds in (("loto", loto), ("logo", logo)):
        held_out, choices = cross_validated(figures, folds, metric)
        results[name] = {"held_out": held_out, "choices": choices, "mean": held_out.mean(axis=0),
                         "se": standard_error(held_out)}
    return results


# ---------------------------------------------------------------- the report

def figures_cell(mean, se=None):
    """`1.645 / 1.485 / 0.633`, or with standard errors `1.70 ± 0.09 / ...` (deg)."""
    if se is None:
        return " / ".join(f"{m:.3f}" for m in mean)
    return " / ".join(f"{m:.3f} ± {s:.3f}" for m, s in zip(mean, se))


def choice_counts(choices, points):
    """`tau_mag=20 ×11, tau_mag=30 ×2`: how often each point was chosen, the most frequent first."""
    return ", ".join(f"{point_label(points[c])} ×{n}" for c, n in collections.Counter(choices).most_common())


def group_choices(choices, points, kinds):
    """`rotation: tau_mag=20; translation: tau_mag=30; ...`, the point each LOGO fold chose."""
    return "; ".join(f"{kind}: {point_label(points[c])}" for kind, c in zip(dict.fromkeys(kinds), choices))


def overview_table(labels, points, results, sizes, metric=TOTAL):
    """Markdown table, one row per family: size, in-sample best, LOTO and LOGO CV mean of `metric`, stability."""
    name = METRICS[metric]
    lines = [f"| family | free | points | in-sample best {name} (OPTIMISTIC) | LOTO CV {name} | LOGO CV {name} "
             "| LOTO folds choosing the in-sample best |", "|---|---:|---:|---:|---:|---:|---:|"]
    for label, family_points, r, size in zip(labels, points, results, sizes):
        best = r["in_sample"]["point"]
        stable = sum(c == best for c in r["loto"]["choices"])
        lines.append(f"| {label} | {size} | {len(family_points)} | {r['in_sample']['mean'][metric]:.3f} "
                     f"| {r['loto']['mean'][metric]:.3f} ± {r['loto']['se'][metric]:.3f} "
                     f"| {r['logo']['mean'][metric]:.3f} ± {r['logo']['se'][metric]:.3f} "
                     f"| {stable} of {len(r['loto']['choices'])} |")
    return "\n".join(lines)


def family_table(family_points, r, kinds):
    """Markdown table of one family: in-sample best, LOTO CV, LOGO CV and the points they chose."""
    n_trials = len(kinds)
    return "\n".join([
        "| estimate | total / heading / inclination (deg) | grid point(s) chosen |", "|---|---|---|",
        f"| in-sample best, {n_trials} trials (OPTIMISTIC) | {figures_cell(r['in_sample']['mean'])} "
        f"| {point_label(family_points[r['in_sample']['point']])} |",
        f"| LOTO CV, {n_trials} folds | {figures_cell(r['loto']['mean'], r['loto']['se'])} "
        f"| {choice_counts(r['loto']['choices'], family_points)} |",
        f"| LOGO CV, {len(set(kinds))} kinds | {figures_cell(r['logo']['mean'], r['logo']['se'])} "
        f"| {group_choices(r['logo']['choices'], family_points, kinds)} |"])


def nested_table(folds, choices, held_out, labels, points, trials):
    """Markdown table of the nested CV: per outer fold, the held-out trials, the family and point chosen."""
    lines = ["| held out | family chosen | grid point | held-out total (deg) |", "|---|---|---|---:|"]
    for (_, test), (family, point) in zip(folds, choices):
        names = ", ".join(trials[t] for t in test)
        lines.append(f"| {names} | {labels[family]} | {point_label(points[family][point])} "
                     f"| {np.mean(held_out[test, TOTAL]):.3f} |")
    return "\n".join(lines)


def param_lines(params):
    """`--param tau_acc=3 --param tau_mag=20`, ready to paste (`(the defaults)` when empty)."""
    return " ".join(f"--param {name}={format_value(value)}" for name, value in params.items()) or "(the defaults)"


def defaults_table(chosen):
    """Markdown table: each chosen parameter, its unit, the current default and the chosen value."""
    current = Params()
    lines = ["| parameter | unit | current default | chosen |", "|---|---|---:|---:|"]
    lines += [f"| {name} | {PARAMETERS[name][1]} | {format_value(getattr(current, name))} | {format_value(value)} |"
              for name, value in chosen.items()]
    return "\n".join(lines)


def comparison_table(rows):
    """Markdown table of (label, mean figures) rows: total / heading / inclination (deg)."""
    lines = ["| parameter set | total (deg) | heading (deg) | inclination (deg) |", "|---|---:|---:|---:|"]
    lines += [f"| {label} | " + " | ".join(f"{v:.3f}" for v in mean) + " |" for label, mean in rows]
    return "\n".join(lines)


def margin_text(margin):
    """How the margin rule's margin is set, for the report."""
    return (f"{margin:g} deg" if margin is not None
            else "one standard error of the paired per-trial difference to the best family")


def write_plot(path, trials, bars):
    """PNG of per-trial total RMSE bars, one bar per (label, per-trial totals) of `bars`."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    x = np.arange(len(trials))
    width = 0.8 / len(bars)
    figure, axes = plt.subplots(figsize=(max(6, 0.7 * len(trials) + 2), 4))
    for k, (label, totals) in enumerate(bars):
        axes.bar(x + (k - (len(bars) - 1) / 2) * width, totals, width, label=label)
    axes.set_xticks(x, trials, rotation=35, ha="right", fontsize=7)
    axes.set_ylim(0, 1.3 * max(float(np.nanmax(totals)) for _, totals in bars))  # room for the legend
    axes.set(ylabel="total RMSE (deg)", title="BROAD, per trial: in-sample against held out (nested CV)")
    axes.legend(fontsize=7, ncols=len(bars), loc="upper center")
    saved_png(plt, figure, path)


# ---------------------------------------------------------------- command line

def parse_args(argv):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("paths", nargs="*", type=Path, metavar="PATH",
                        help=f"BROAD files or folders with their trials.json (default {DEFAULT_HELP})")
    parser.add_argument("--family", action="append", metavar="SPEC",
                        help='a family: free parameters and their grids, "NAME=V,V,... NAME=V,...", values in the '
                             'parameter\'s unit (docs/parameters.md, e.g. s for tau_*); "" is the defaults alone; '
                             "repeatable: the one-stage protocol, by the total error, over these families")
    parser.add_argument("--acc-family", action="append", metavar="SPEC",
                        help="channel by channel: a family of the accelerometer channel's parameters (chosen by the "
                             "inclination error); repeatable, with --mag-family, instead of --family")
    parser.add_argument("--mag-family", action="append", metavar="SPEC",
                        help="channel by channel: a family of the magnetometer channel's parameters (chosen by the "
                             "heading error, with the accelerometer channel's pick); repeatable")
    add_form_arguments(parser)
    parser.add_argument("--param", action="append", default=[], metavar="K=V",
                        help="a parameter fixed for every family (as in sepahrs evaluate), e.g. tau_bias=inf; "
                             "repeatable")
    parser.add_argument("--margin", type=float, metavar="DEG",
                        help="margin of the family rule, deg of mean total RMSE (default: one standard error of "
                             "the paired per-trial difference)")
    parser.add_argument("--jobs", type=int, default=1, help="worker processes (default 1)")
    parser.add_argument("--cache", type=Path, default=default_cache_path(), metavar="FILE",
                        help=f"per-trial figures cache (default {default_cache_path()})")
    parser.add_argument("--json", type=Path, metavar="FILE", help="write every figure and choice as JSON")
    parser.add_argument("--plot", type=Path, metavar="FILE",
                        help="write a PNG of per-trial total RMSE bars (deg): current and chosen defaults "
                             "in-sample, nested LOTO CV held out")
    parser.add_argument("--vqf", action="store_true", help="also run VQF with default parameters (package vqf; with "
                                                             "--offline its offlineVQF)")
    parser.add_argument("--offline", action="store_true",
                        help="score the smoother (Estimator.smooth) instead of the online filter")
    args = parser.parse_args(argv)
    args.paths = broad_paths(parser, args.paths)
    if args.margin is not None and not args.margin >= 0:
        parser.error("--margin must be >= 0 deg")
    if args.jobs < 1:
        parser.error("--jobs must be >= 1")
    if args.family is not None and (args.acc_family or args.mag_family):
        parser.error("--family (one stage, by the total error) or --acc-family / --mag-family (channel by channel)")
    return args


def setup(args):
    """(families, fixed params, trial paths, their kinds), checked: ValueError with the reason; in channel
    mode families is (accelerometer families, magnetometer families)."""
    if args.family is None:
        families = tuple([parsed_family(spec) for spec in specs] if specs is not None else
                         [checked_family(f, f"{name}[{i}] in bench/tune.py") for i, f in enumerate(defaults)]
                         for specs, defaults, name in ((args.acc_family, ACC_FAMILIES, "ACC_FAMILIES"),
                                                       (args.mag_family, MAG_FAMILIES, "MAG_FAMILIES")))
        check_channels(*families)
    else:
        families = [parsed_family(spec) for spec in args.family]
    fixed = parsed_params(args.param)
    check_families(families if args.family is not None else families[0] + families[1], fixed)
    paths = data_paths(args.paths)
    if len(paths) < 3:
        raise ValueError(f"nested cross-validation needs at least 3 trials, got {len(paths)}")
    kinds = trial_kinds(paths)
    if len(set(kinds)) < 2:
        raise ValueError(f"leave-one-group-out CV needs at least 2 kinds of trial, got {sorted(set(kinds))}")
    if args.vqf and missing_packages(["VQF default"]):
        raise ValueError("--vqf: the vqf package is not installed (pip install -e '.[bench]')")
    return families, fixed, paths, kinds


def check_channels(acc_families, mag_families):
    """ValueError if a parameter is free in both channels' families."""
    both = sorted({n for f in acc_families for n in f} & {n for f in mag_families for n in f})
    if both:
        raise ValueError(f"{', '.join(both)}: free in an --acc-family and in a --mag-family; a parameter belongs "
                         "to one channel")


def vqf_means(paths, jobs, offline):
    """(name, mean figures over the trials in METRICS order) of VQF default, or `offline` its offlineVQF."""
    name = "VQF offline" if offline else "VQF default"
    figures = all_figures([name], paths, jobs)[name]
    return name, np.array([[figures[trial_name(p)][m] for m in METRICS] for p in paths]).mean(axis=0)


@dataclasses.dataclass
class Study:
    """The per-trial figures of one run and what they belong to."""
    trials: list  # trial names
    kinds: list  # each trial's kind, its LOGO group
    labels: list  # per family, `F2 (tau_acc, tau_mag)`
    points: list  # per family, its grid points {name: value}
    sizes: list  # per family, its number of free parameters
    tables: list  # per family, the (points, trials, metrics) figures
    current: np.ndarray  # (trials, metrics) figures of the current defaults (with --param)


def study(args, families, fixed, paths, kinds):
    """The Study of the families on the trials: every run the cache lacks is made, the rest read from it."""
    points = [grid_points(family) for family in families]
    parameter_sets = [[{**fixed, **point} for point in family_points] for family_points in points]
    keys = [[cache_key(args.scheme, args.attitude, params, args.offline) for params in sets] for sets in parameter_sets]
    current_key = cache_key(args.scheme, args.attitude, fixed, args.offline)
    keyed_sets = {current_key: fixed, **{k: p for ks, sets in zip(keys, parameter_sets) for k, p in zip(ks, sets)}}
    check_parameter_sets(args.scheme, args.attitude, keyed_sets.values())
    cache = load_cache(args.cache)
    run_missing(cache, args.cache, args.scheme, args.attitude, keyed_sets, paths, args.jobs, args.offline)
    trials = [trial_name(p) for p in paths]
    return Study(trials=trials, kinds=kinds,
                 labels=[family_label(i, family) for i, family in enumerate(families)], points=points,
                 sizes=[free_size(family) for family in families],
                 tables=[figure_table(cache, family_keys, trials) for family_keys in keys],
                 current=figure_table(cache, [current_key], trials)[0])


@dataclasses.dataclass
class ChannelStudy:
    """The per-trial figures of a channel-by-channel run: the accelerometer families' tables (every magnetometer
    parameter at its default), and for every accelerometer point the magnetometer families' tables."""
    trials: list
    kinds: list
    acc: Study  # its labels, points, sizes and tables are the accelerometer families'
    mag_labels: list
    mag_points: list
    mag_sizes: list
    mag_tables: dict  # (acc family, acc point) -> per mag family the (points, trials, metrics) figures
    current: np.ndarray


def channel_study(args, families, fixed, paths, kinds):
    """The ChannelStudy of (accelerometer families, magnetometer families): every run the cache lacks is made."""
    acc_families, mag_families = families
    acc_points = [grid_points(family) for family in acc_families]
    mag_points = [grid_points(family) for family in mag_families]
    acc_sets = {(f, i): {**fixed, **point} for f, points in enumerate(acc_points) for i, point in enumerate(points)}
    mag_sets = {(acc, g, j): {**params, **point} for acc, params in acc_sets.items()
                for g, points in enumerate(mag_points) for j, point in enumerate(points)}
    key = functools.partial(cache_key, args.scheme, args.attitude, offline=args.offline)
    keyed_sets = {key(fixed): fixed, **{key(p): p for p in acc_sets.values()}, **{key(p): p for p in mag_sets.values()}}
    check_parameter_sets(args.scheme, args.attitude, keyed_sets.values())
    cache = load_cache(args.cache)
    run_missing(cache, args.cache, args.scheme, args.attitude, keyed_sets, paths, args.jobs, args.offline)
    trials = [trial_name(p) for p in paths]
    acc_tables = [figure_table(cache, [key(acc_sets[(f, i)]) for i in range(len(points))], trials)
                  for f, points in enumerate(acc_points)]
    mag_tables = {acc: [figure_table(cache, [key(mag_sets[(acc, g, j)]) for j in range(len(points))], trials)
                        for g, points in enumerate(mag_points)] for acc in acc_sets}
    current = figure_table(cache, [key(fixed)], trials)[0]
    acc = Study(trials=trials, kinds=kinds, labels=[family_label(i, f) for i, f in enumerate(acc_families)],
                points=acc_points, sizes=[free_size(f) for f in acc_families], tables=acc_tables, current=current)
    return ChannelStudy(trials=trials, kinds=kinds, acc=acc,
                        mag_labels=[family_label(i, f).replace("F", "M", 1) for i, f in enumerate(mag_families)],
                        mag_points=mag_points, mag_sizes=[free_size(f) for f in mag_families], mag_tables=mag_tables,
                        current=current)


def channel_analysed(c, margin):
    """Every result of the channel-by-channel protocol: {"folds", "acc" (per acc family), "acc_pick", "mag" (per
    mag family, at acc_pick), "nested", "pick" ((acc family, point), (mag family, point))}."""
    every_trial = list(range(len(c.trials)))
    folds = {"LOTO": loto_folds(every_trial), "LOGO": group_folds(c.kinds)}
    acc_pick = protocol_choice(c.acc.tables, c.acc.sizes, every_trial, margin, INCLINATION)
    return {"folds": folds,
            "acc": [family_results(t, folds["LOTO"], folds["LOGO"], INCLINATION) for t in c.acc.tables],
            "acc_pick": acc_pick,
            "mag": [family_results(t, folds["LOTO"], folds["LOGO"], HEADING) for t in c.mag_tables[acc_pick]],
            "nested": {name: nested_channel_cross_validated(c.acc.tables, c.acc.sizes, c.mag_tables, c.mag_sizes,
                                                            f, margin) for name, f in folds.items()},
            "pick": channel_choice(c.acc.tables, c.acc.sizes, c.mag_tables, c.mag_sizes, every_trial, margin)}


def channel_params(c, pick):
    """The parameters of a ((acc family, point), (mag family, point)) pick."""
    (f, i), (g, j) = pick
    return {**c.acc.points[f][i], **c.mag_points[g][j]}


def channel_report(c, a, args, fixed, vqf):
    """The whole markdown report of a channel-by-channel run."""
    (f, i), (g, j) = a["pick"]
    header = (f"# Tuning by cross-validation, channel by channel: {args.attitude}/{args.scheme}"
              f"{' smoothed (Estimator.smooth)' if args.offline else ''} on "
              f"{len(c.trials)} BROAD trials ({len(set(c.kinds))} kinds: {', '.join(dict.fromkeys(c.kinds))})\n\n"
              f"The accelerometer channel's parameters are chosen by the inclination error (the tilt does not "
              f"depend on the magnetometer's: the channels are separated), then the magnetometer channel's by the "
              f"heading error with them. Figures: mean over trials of the RMSE (deg), total / heading / "
              f"inclination; ± one standard error. Fixed: {point_label(fixed) if fixed else 'none (defaults)'}; "
              f"model {MODEL_HASH}. Parameters free in no family stay at their defaults.")
    acc = families_markdown(c.acc.labels, c.acc.points, a["acc"], c.acc.sizes, c.kinds, INCLINATION)
    af, ai = a["acc_pick"]
    mag = families_markdown(c.mag_labels, c.mag_points, a["mag"], c.mag_sizes, c.kinds, HEADING)
    nested = [f"## Nested CV: the whole protocol, what to expect on a new recording\n\nInside each outer fold both "
              f"stages (families by inner LOTO CV with the margin rule: {margin_text(args.margin)}).\n"]
    nested += headline_lines(a["nested"], a["folds"], vqf)
    for name, (held_out, choices) in a["nested"].items():
        rows = ["| held out | accelerometer channel | magnetometer channel | held-out total / heading / inclination "
                "(deg) |", "|---|---|---|---|"]
        for (_, test), ((cf, ci), (cg, cj)) in zip(a["folds"][name], choices):
            rows.append(f"| {', '.join(c.trials[t] for t in test)} | {c.acc.labels[cf]}: "
                        f"{point_label(c.acc.points[cf][ci])} | {c.mag_labels[cg]}: {point_label(c.mag_points[cg][cj])} "
                        f"| {figures_cell(held_out[test].mean(axis=0))} |")
        nested.append(f"\nOuter {name} folds:\n\n" + "\n".join(rows))
    chosen = {**fixed, **channel_params(c, a["pick"])}
    rows = [("current defaults" + (f" + {point_label(fixed)}" if fixed else ""), c.current.mean(axis=0)),
            ("the protocol's defaults", c.mag_tables[(f, i)][g][j].mean(axis=0))]
    rows += [] if vqf is None else [vqf]
    defaults = [f"## The defaults the protocol picks (on all {len(c.trials)} trials)\n\n"
                f"Accelerometer channel {c.acc.labels[f]}, magnetometer channel {c.mag_labels[g]}:\n\n"
                f"    {param_lines(chosen)}"]
    defaults += [defaults_table(chosen)] if chosen else []
    defaults.append(f"In-sample, OPTIMISTIC for both sets (the nested CV above is the honest figure):\n\n"
                    f"{comparison_table(rows)}")
    return "\n\n".join([header, "## Accelerometer channel, by the inclination error", acc,
                          f"## Magnetometer channel, by the heading error (accelerometer channel at "
                          f"{point_label(c.acc.points[af][ai])})", mag, "\n".join(nested), *defaults])


def analysed(s, margin):
    """Every result of the protocol on a Study: {"folds", "families", "nested", "pick" (family, point)}."""
    every_trial = list(range(len(s.trials)))
    folds = {"LOTO": loto_folds(every_trial), "LOGO": group_folds(s.kinds)}
    return {"folds": folds,
            "families": [family_results(t, folds["LOTO"], folds["LOGO"]) for t in s.tables],
            "nested": {name: nested_cross_validated(s.tables, s.sizes, f, margin) for name, f in folds.items()},
            "pick": protocol_choice(s.tables, s.sizes, every_trial, margin)}


def families_markdown(labels, points, results, sizes, kinds, metric=TOTAL):
    """Markdown: the overview of families (by `metric`) and a table per family."""
    parts = [overview_table(labels, points, results, sizes, metric)]
    parts += [f"### {label}, {len(family_points)} grid points\n\n{family_table(family_points, r, kinds)}"
              for label, family_points, r in zip(labels, points, results)]
    return "\n\n".join(parts)


def family_report(s, a):
    """Markdown: the overview of the families and a table per family."""
    return families_markdown(s.labels, s.points, a["families"], s.sizes, s.kinds)


def headline_lines(nested, folds, vqf):
    """The nested-CV headline, one bullet per outer CV (and VQF's figures if run)."""
    lines = [f"- **nested, outer {name} ({len(folds[name])} folds): "
             f"{figures_cell(held_out.mean(axis=0), standard_error(held_out))} deg**"
             for name, (held_out, _) in nested.items()]
    return lines + ([] if vqf is None else [f"- {vqf[0]} on the same trials (its authors' parameters, not tuned "
                                            f"here): {figures_cell(vqf[1])} deg"])


def nested_report(s, a, margin, vqf):
    """Markdown: the nested-CV headline (VQF beside, if run) and the choice of every outer fold."""
    lines = [f"## Nested CV: the whole protocol, what to expect on a new recording\n\n"
             f"Inside each outer fold: the family by inner LOTO CV with the margin rule (margin: "
             f"{margin_text(margin)}), its grid point by mean over the training trials.\n"]
    lines += headline_lines(a["nested"], a["folds"], vqf)
    for name, (held_out, choices) in a["nested"].items():
        lines.append(f"\nOuter {name} folds:\n\n"
                     f"{nested_table(a['folds'][name], choices, held_out, s.labels, s.points, s.trials)}")
    return "\n".join(lines)


def defaults_report(s, a, fixed, vqf):
    """Markdown: the defaults the protocol picks, as --param lines and a table, beside the current ones."""
    family, point = a["pick"]
    chosen = {**fixed, **s.points[family][point]}
    parts = [f"## The defaults the protocol picks (on all {len(s.trials)} trials)\n\n"
             f"Family {s.labels[family]}, grid point {point_label(s.points[family][point])}:\n\n"
             f"    {param_lines(chosen)}"]
    if chosen:
        parts.append(defaults_table(chosen))
    rows = [("current defaults" + (f" + {point_label(fixed)}" if fixed else ""), s.current.mean(axis=0)),
            ("the protocol's defaults", s.tables[family][point].mean(axis=0))]
    rows += [] if vqf is None else [vqf]
    parts.append(f"In-sample, OPTIMISTIC for both sets (the nested CV above is the honest figure):\n\n"
                 f"{comparison_table(rows)}")
    return "\n\n".join(parts)


def report(s, a, args, fixed, vqf):
    """The whole markdown report."""
    header = (f"# Tuning by cross-validation: {args.attitude}/{args.scheme}"
              f"{' smoothed (Estimator.smooth)' if args.offline else ''} on {len(s.trials)} BROAD trials "
              f"({len(set(s.kinds))} kinds: {', '.join(dict.fromkeys(s.kinds))})\n\n"
              f"Figures: mean over trials of the RMSE (deg), total / heading / inclination; ± one standard "
              f"error. Fixed: {point_label(fixed) if fixed else 'none (defaults)'}; model {MODEL_HASH}. "
              f"Parameters not free in a family stay at defaults chosen on these trials, so the figures are "
              f"honest about the free parameters only (a family with none has CV = in-sample).")
    return "\n\n".join([header, family_report(s, a), nested_report(s, a, args.margin, vqf),
                          defaults_report(s, a, fixed, vqf)])


def as_json(s, a, fixed, vqf):
    """Everything the run computed, JSON-ready (indices resolved to grid points, arrays to lists)."""
    def cv(r, points):
        return {"mean": r["mean"].tolist(), "se": r["se"].tolist(), "held_out": r["held_out"].tolist(),
                "choices": [points[c] for c in r["choices"]]}
    family, point = a["pick"]
    return json_safe({
        "metrics": list(METRICS), "trials": s.trials, "kinds": s.kinds,
        "current_defaults": {"fixed": fixed, "per_trial": s.current.tolist()},
        "families": [{"label": label, "size": size, "points": points, "per_trial": table.tolist(),
                      "in_sample": {"point": points[r["in_sample"]["point"]],
                                    "mean": r["in_sample"]["mean"].tolist()},
                      "loto": cv(r["loto"], points), "logo": cv(r["logo"], points)}
                     for label, size, points, table, r in zip(s.labels, s.sizes, s.points, s.tables, a["families"])],
        "nested": {name: {"mean": held_out.mean(axis=0).tolist(), "se": standard_error(held_out).tolist(),
                          "held_out": held_out.tolist(),
                          "choices": [{"family": s.labels[f], "point": s.points[f][c]} for f, c in choices]}
                   for name, (held_out, choices) in a["nested"].items()},
        "chosen": {"family": s.labels[family], "params": {**fixed, **s.points[family][point]},
                   "in_sample_mean": s.tables[family][point].mean(axis=0).tolist()},
        "vqf_default_mean": None if vqf is None else vqf[1].tolist()})


def channel_main(args, families, fixed, paths, kinds, vqf):
    """Channel by channel: the report, and the JSON and plot if asked."""
    c = channel_study(args, families, fixed, paths, kinds)
    a = channel_analysed(c, args.margin)
    print(channel_report(c, a, args, fixed, vqf))
    (f, i), (g, j) = a["pick"]
    if args.json:
        args.json.write_text(json.dumps(json_safe({
            "metrics": list(METRICS), "trials": c.trials, "kinds": c.kinds,
            "nested": {name: {"mean": h.mean(axis=0).tolist(), "se": standard_error(h).tolist(), "held_out": h.tolist(),
                              "choices": [channel_params(c, choice) for choice in choices]}
                       for name, (h, choices) in a["nested"].items()},
            "chosen": {"params": {**fixed, **channel_params(c, a["pick"])},
                       "in_sample_mean": c.mag_tables[(f, i)][g][j].mean(axis=0).tolist()},
            "current_defaults_mean": c.current.mean(axis=0).tolist(),
            "vqf_default_mean": None if vqf is None else vqf[1].tolist()}), indent=1) + "\n")
    if args.plot:
        write_plot(args.plot, c.trials, [("current defaults, in-sample", c.current[:, TOTAL]),
                                         ("protocol's defaults, in-sample", c.mag_tables[(f, i)][g][j][:, TOTAL]),
                                         ("nested LOTO CV, held out", a["nested"]["LOTO"][0][:, TOTAL])])
    return 0


def main(argv=None):
    args = parse_args(argv)
    try:
        families, fixed, paths, kinds = setup(args)
        vqf = vqf_means(paths, args.jobs, args.offline) if args.vqf else None
        if args.family is None:
            return channel_main(args, families, fixed, paths, kinds, vqf)
        s = study(args, families, fixed, paths, kinds)
    except ValueError as error:
        sys.exit(f"bench/tune.py: {error}")
    a = analysed(s, args.margin)
    print(report(s, a, args, fixed, vqf))
    if args.json:
        args.json.write_text(json.dumps(as_json(s, a, fixed, vqf), indent=1) + "\n")
    if args.plot:
        family, point = a["pick"]
        write_plot(args.plot, s.trials, [("current defaults, in-sample", s.current[:, TOTAL]),
                                         ("protocol's defaults, in-sample", s.tables[family][point][:, TOTAL]),
                                         ("nested LOTO CV, held out", a["nested"]["LOTO"][0][:, TOTAL])])
    return 0


if __name__ == "__main__":
    sys.exit(main())
