"""The online magnetometer calibration on BROAD: each trial's magnetometer distorted by a hard-iron offset and a
soft-iron matrix, the filter calibrating online (mag_calibration on), against the filter without calibration
(the default) on the trial as recorded.

    python bench/calibration.py [PATH...] [--param K=V ...] [--json FILE] [--plot FILE.png]

PATH: BROAD files or folders (default the BROAD folder: $SEPAHRS_BROAD, else ../shared/data/broad beside the
repo where present). The distortion, m' = S m + h in body axes, is HARD_IRON (20 µT) and SOFT_IRON (scales
0.9-1.1, off-diagonal 2-4 %) below. For each trial:
- converged after: the time from the start until the calibration's estimate has converged
  (Estimator.mag_calibration["converged"], read every CHUNK s; the calibration in use follows it from then
  on), or "never" if the trial does not turn the sensor through enough orientations;
- heading RMSE (deg, BROAD's metric over its `movement` samples) from SETTLING s after that time (the heading
  restarts on the calibrated field and averages it: a few seconds): distorted and calibrating, the recording as
  it is without calibration, and their difference; and over the whole trial, distorted with the calibration off
  (what the distortion costs without it);
- the estimated hard iron's error against HARD_IRON (µT; the recording's own small distortion adds to it).
Prints a markdown table and the means; --plot writes the heading error over time of every trial that
converges, distorted and calibrating against as recorded. Every other parameter at its default or --param.

Data: BROAD, D. Laidig, M. Caruso, A. Cereatti, T. Seel, Data 6(7):72, 2021, CC BY 4.0.
"""
import argparse
import json
import sys
from pathlib import Path

import numpy as np

from sepahrs.runtime.estimator import Estimator
from sepahrs.tools.broad import recording_files
from sepahrs.tools.evaluate import json_safe, parsed_params, progress
from sepahrs.tools.metrics import error_angles

from accuracy import DEFAULT_HELP, broad_paths, cached_trial  # bench/accuracy.py, beside this script

HARD_IRON = np.array([12.0, -12.0, 10.0]) * (20.0 / np.linalg.norm([12.0, -12.0, 10.0]))  # µT, |h| = 20
SOFT_IRON = np.array([[1.08, 0.03, -0.02], [0.03, 0.92, 0.04], [-0.02, 0.04, 1.01]])  # S, symmetric
CHUNK = 1.0  # s, how often the calibration's convergence is read
SETTLING = 30.0  # s after convergence from which the heading is compared


def distorted(mag):
    """(N, 3) m' = S m + h."""
    return mag @ SOFT_IRON.T + HARD_IRON


def run(trial, mag, params):
    """(quaternions (N, 4), converged_at s or None, the estimated hard iron at the end) of a fresh estimator."""
    estimator = Estimator(**params)
    chunk = max(1, int(round(CHUNK / trial.dt)))
    quaternions, converged_at = [], None
    for start in range(0, len(trial.gyr), chunk):
        part = slice(start, start + chunk)
        quaternions.append(estimator.run(trial.gyr[part], trial.acc[part], mag[part], dt=trial.dt).quaternion)
        if converged_at is None and estimator.mag_calibration["converged"]:
            converged_at = min(start + chunk, len(trial.gyr)) * trial.dt
    return np.concatenate(quaternions), converged_at, estimator.mag_calibration["hard_iron"]


def heading_errors(quaternions, trial):
    """(N,) deg, BROAD's heading error per sample."""
    return np.degrees(error_angles(quaternions, trial.quat_ref)["heading"])


def rmse_over(errors, mask):
    """RMSE over the mask's samples, ignoring NaN (no reference); NaN if none."""
    values = errors[mask & np.isfinite(errors)]
    return float(np.sqrt(np.mean(values**2))) if values.size else float("nan")


def trial_row(trial, params):
    """The figures of one trial, and the heading errors over time for the plot."""
    off, on = {**params, "mag_calibration": False}, {**params, "mag_calibration": True}
    q_as_recorded, _, _ = run(trial, trial.mag, off)
    q_calibrating, converged_at, hard_iron = run(trial, distorted(trial.mag), on)
    q_off, _, _ = run(trial, distorted(trial.mag), off)
    t = np.arange(len(trial.gyr)) * trial.dt
    errors = {"as recorded": heading_errors(q_as_recorded, trial), "calibrating": heading_errors(q_calibrating, trial)}
    row = {"trial": trial.name, "converged_at": converged_at,
           "off_whole": rmse_over(heading_errors(q_off, trial), trial.movement)}
    if converged_at is not None:
        after = trial.movement & (t >= converged_at + SETTLING)
        row.update(calibrating=rmse_over(errors["calibrating"], after), as_recorded=rmse_over(errors["as recorded"], after),
                   hard_iron_error=float(np.linalg.norm(hard_iron - HARD_IRON)))
        row["difference"] = row["calibrating"] - row["as_recorded"]
    return row, (t, errors, converged_at)


def cell(value, digits=2):
    return "—" if value is None or not np.isfinite(value) else f"{value:.{digits}f}"


def table(rows):
    lines = [f"| trial | converged after (s) | heading from {SETTLING:g} s later, calibrating (°) | as recorded (°) | "
             "difference (°) | "
             "hard-iron error (µT) | distorted, calibration off, whole trial (°) |",
             "|---|---:|---:|---:|---:|---:|---:|"]
    for r in rows:
        converged = "never" if r["converged_at"] is None else f"{r['converged_at']:.0f}"
        lines.append(f"| {r['trial']} | {converged} | {cell(r.get('calibrating'))} | {cell(r.get('as_recorded'))} | "
                     f"{cell(r.get('difference'))} | {cell(r.get('hard_iron_error'), 1)} | {cell(r['off_whole'])} |")
    converged = [r for r in rows if r["converged_at"] is not None]
    if converged:
        mean = {key: float(np.mean([r[key] for r in converged])) for key in
                ("converged_at", "calibrating", "as_recorded", "difference", "hard_iron_error")}
        lines.append(f"| mean of the {len(converged)} that converge | {mean['converged_at']:.0f} | "
                     f"{mean['calibrating']:.2f} | {mean['as_recorded']:.2f} | {mean['difference']:.2f} | "
                     f"{mean['hard_iron_error']:.1f} | |")
    return "\n".join(lines)


def write_plot(path, series):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    shown = [(name, s) for name, s in series if s[2] is not None]
    fig, axes = plt.subplots(len(shown), 1, figsize=(10, 2.2 * max(1, len(shown))), squeeze=False)
    for ax, (name, (t, errors, converged_at)) in zip(axes[:, 0], shown):
        for label, e in errors.items():
            ax.plot(t, e, lw=0.7, label=label)
        ax.axvline(converged_at, color="k", lw=0.8, ls="--", label="converged")
        ax.set_ylabel("heading err (°)")
        ax.set_title(name, fontsize=8)
        ax.set_ylim(0, 10)
    axes[0, 0].legend(fontsize=7)
    axes[-1, 0].set_xlabel("t (s)")
    fig.suptitle("BROAD, magnetometer distorted by 20 µT hard iron and a soft-iron matrix (CC BY 4.0)", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def parse_args(argv):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("paths", nargs="*", type=Path, metavar="PATH",
                        help=f"BROAD files or folders (default {DEFAULT_HELP})")
    parser.add_argument("--param", action="append", default=[], metavar="K=V", help="an estimator parameter")
    parser.add_argument("--json", type=Path, help="write the rows to this file")
    parser.add_argument("--plot", type=Path, help="write the heading errors over time to this PNG")
    args = parser.parse_args(argv)
    args.paths = broad_paths(parser, args.paths)
    return args


def main(argv=None):
    args = parse_args(argv)
    params = parsed_params(args.param)
    files = [f for path in args.paths for f in recording_files(path)]
    rows, series = [], []
    for done, path in enumerate(files, start=1):
        trial = cached_trial(path)
        row, errors = trial_row(trial, params)
        rows.append(row)
        series.append((trial.name, errors))
        progress(done, len(files), trial.name)
    print(f"Magnetometer distorted: h = {np.round(HARD_IRON, 2).tolist()} µT (|h| = 20 µT), "
          f"S = {SOFT_IRON.tolist()}; parameters {params or 'default'}.\n")
    print(table(rows))
    if args.json:
        args.json.write_text(json.dumps(json_safe(rows), indent=1))
    if args.plot:
        write_plot(args.plot, series)
    return 0


if __name__ == "__main__":
    sys.exit(main())
