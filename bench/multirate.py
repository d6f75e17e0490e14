"""The multi-rate trade-offs: BROAD accuracy and C instructions per update for each correction_period, each
bias_update_period, each heading_update_period and each mag_mean_rotation, and the last three on simulated cases
beside VQF and x-io Fusion.

    python bench/multirate.py [--periods 0 0.02 0.05 0.1 0.2] [--bias-periods 0 0.2 0.5 1 2]
                              [--heading-periods 0 0.2 0.5 1 2] [--mean-rotations 0 0.05 0.1 0.2 0.5 inf]
                              [PATH...]

For each correction_period P (s), then each bias_update_period B (s), each heading_update_period M (s) and each
mag_mean_rotation R (rad), every other parameter at its default:
- the mean RMSE over the BROAD trials (total / heading / inclination, deg, BROAD's metric) of the
  C-backend estimator, as `sepahrs evaluate PATH --param correction_period=P` gives it;
- instructions per sepahrs_update (the defaults' form and scheme, double) under callgrind, as bench/speed.py
  counts them:
  bench/speed_driver.c with correction_period=P (bias_update_period=B, heading_update_period=M,
  mag_mean_rotation=R) on speed.py's
  samples (the first 20,000 of its default BROAD trial), at dt = 0.01 s (100 Hz) and at BROAD's dt = 0.0035 s
  (285.7 Hz);
- for B, two simulated recordings of bench/robustness.py (600 s at 100 Hz, a gyro bias of 0.5 deg/s on each
  axis under its random motion; and the same held still for its first AT_REST_UNTIL s): the steady tilt and
  heading errors and the final bias error, as robustness.py gives them, with VQF's and Fusion's on the same
  samples beside (their rows: no BROAD or instruction columns);
- for M, simulated recordings of the magnetometer channel's mechanisms: bench/robustness.py's default motion (300 s)
  with ten times the default magnetometer noise (3 uT per sample; the steady heading error), and its cases of a
  magnet parked near the moving sensor for 10 s and of a magnet of 0.3 times the Earth field attached in motion
  (the largest heading error after the start), with VQF's and Fusion's beside;
- for R, the same cases and a fast rotation (FAST_ROTATION deg/s about a tilted axis on the default motion, 120 s;
  the steady heading error): the magnetometer's interval mean against its carry and the smear of a magnet's field.
Prints four markdown tables; progress on stderr. Needs valgrind for the instruction columns.
"""
import argparse
import math
import shutil
import sys
import tempfile
from dataclasses import replace
from functools import partial
from pathlib import Path

from sepahrs.runtime import Params
from sepahrs.tools.broad import load_trials
from sepahrs.tools.evaluate import mean_figures, sepahrs_estimate, trial_figures

import peer_filters  # bench/peer_filters.py, beside this script
import robustness
from accuracy import DEFAULT_HELP, broad_paths
from speed import DEFAULT_TRIAL, RATES, driver_command, per_update, recording, samples_file, sepahrs_driver

PERIODS = (0.0, 0.02, 0.05, 0.1, 0.2)  # s, correction_period
BIAS_PERIODS = (0.0, 0.2, 0.5, 1.0, 2.0)  # s, bias_update_period
HEADING_PERIODS = (0.0, 0.2, 0.5, 1.0, 2.0)  # s, heading_update_period
MEAN_ROTATIONS = (0.0, 0.05, 0.1, 0.2, 0.5, math.inf)  # rad, mag_mean_rotation
FAST_ROTATION = 300.0  # deg/s, about FAST_AXIS (body): 0.52 rad per 0.1 s correction interval
FAST_AXIS = (0.6, 0.0, 0.8)
BIAS_CASE = "bias 0.5°/s each axis"  # bench/robustness.py's case
NOISY_MAG_DENSITY = 0.3  # µT/√Hz: ten times the simulator's default magnetometer noise (3 µT per sample at 100 Hz)
HEADER = "total | heading | inclination | instructions, 100 Hz | instructions, 285.7 Hz"
MAGNET_CASES = ("magnet 10 s", "attached magnet 0.3x in motion")  # bench/robustness.py's cases


def broad_means(trials, name, value):
    """{"total", "heading", "inclination"}: the mean RMSE over the trials with the parameter `name` at `value`."""
    estimate = sepahrs_estimate(Params.scheme, Params.attitude, {name: value})
    return mean_figures([trial_figures(estimate(trial), trial) for trial in trials])


def instructions_per_update(driver, samples, name, value, rate):
    """Instructions per sepahrs_update of the defaults with the parameter `name` at `value` at a rate of
    speed.RATES, or None without the driver."""
    return None if driver is None else per_update(driver_command(driver, samples, RATES[rate], options={name: value}))


def simulated_bias_cases():
    """bench/robustness.py's BIAS_CASE, and the same held still until AT_REST_UNTIL s."""
    case = robustness.case_named(BIAS_CASE)
    at_rest = replace(case.settings, still=((0.0, robustness.AT_REST_UNTIL),))
    return [case, replace(case, name=f"{BIAS_CASE}, still for {robustness.AT_REST_UNTIL:g} s", settings=at_rest)]


def simulated_heading_cases():
    """[(case, figure)]: the default motion with NOISY_MAG_DENSITY (the steady heading error), and bench/robustness.py's
    MAGNET_CASES (the peak after the start)."""
    noisy = replace(robustness.lasting(robustness.MOTION, 300.0), mag_noise_density=NOISY_MAG_DENSITY)
    noisy_case = robustness.Case(f"magnetometer noise {NOISY_MAG_DENSITY * 10:g} µT per sample", noisy)
    return ([(noisy_case, "heading_steady")]
            + [(robustness.case_named(name), "heading_peak") for name in MAGNET_CASES])


def fast_rotation_case():
    """(case, figure): FAST_ROTATION deg/s about FAST_AXIS on the default motion, 120 s (the steady heading error)."""
    rotation = tuple(FAST_ROTATION * robustness.DEG * a for a in FAST_AXIS)
    settings = replace(robustness.lasting(robustness.MOTION, 120.0), constant_rotation=rotation)
    return robustness.Case(f"rotation {FAST_ROTATION:g}°/s, tilted axis", settings), "heading_steady"


def simulated_cells(cases, params=(), peer=None):
    """'tilt / heading steady (deg), bias error (deg/s)' of each case, for sepahrs with `params` or for `peer`."""
    cells = []
    for case in cases:
        f = robustness.evaluated(case, params, peer).figures
        bias = "—" if f["final_bias_error"] is None else f"{f['final_bias_error']:.4f}"
        cells.append(f"{f['tilt_steady']:.3f} / {f['heading_steady']:.3f}, {bias}")
    return cells


def heading_cells(cases, params=(), peer=None):
    """The heading error (deg) of each (case, figure) of simulated_heading_cases."""
    return [f"{robustness.evaluated(case, params, peer).figures[figure]:.3f}" for case, figure in cases]


def parameter_rows(trials, driver, samples, name, values):
    """[(value, BROAD figures, [instructions at 100 Hz, at 285.7 Hz])] of the parameter `name`."""
    rows = []
    for value in values:
        print(f"multirate: {name} = {value:g}", file=sys.stderr)
        counts = [instructions_per_update(driver, samples, name, value, rate) for rate in ("100 Hz", "285.7 Hz")]
        rows.append((value, broad_means(trials, name, value), counts))
    return rows


def print_simulated_table(caption, column, rows, case_names, cells, peers):
    """A markdown table under `caption`: a row per (value, BROAD figures, counts) of `rows` (parameter_rows of the
    parameter in `column`) with cells(params) of the simulated cases, and a row per peer with cells(peer=...)."""
    name = column.split()[0]
    print(f"\n{caption}\n")
    print(f"| {column} | {HEADER} | {' | '.join(case_names)} |")
    print("|---:|---:|---:|---:|---:|---:|" + "---:|" * len(case_names))
    for value, figures, counts in rows:
        print(f"{row_cells(value, figures, counts)} {' | '.join(cells(((name, value),)))} |")
    for peer in peers:
        print(f"| {peer_filters.PEERS[peer].label} | | | | | | {' | '.join(cells(peer=peer))} |")


def row_cells(value, figures, counts):
    counted = " | ".join("n/a" if c is None else f"{c:,.0f}" for c in counts)
    return (f"| {value:g} | {figures['total']:.4f} | {figures['heading']:.4f} | {figures['inclination']:.4f} | "
            f"{counted} |")


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("paths", nargs="*", type=Path, metavar="PATH",
                        help=f"BROAD recordings or folders (default {DEFAULT_HELP})")
    parser.add_argument("--periods", nargs="+", type=float, default=PERIODS, help="correction periods, s")
    parser.add_argument("--bias-periods", nargs="+", type=float, default=BIAS_PERIODS, help="bias update periods, s")
    parser.add_argument("--heading-periods", nargs="+", type=float, default=HEADING_PERIODS,
                        help="magnetometer channel periods, s")
    parser.add_argument("--mean-rotations", nargs="+", type=float, default=MEAN_ROTATIONS,
                        help="rotations that restart the magnetometer's interval mean, rad")
    args = parser.parse_args(argv)
    trials = load_trials(broad_paths(parser, args.paths))
    counting = shutil.which("valgrind") is not None
    if not counting:
        print("multirate: valgrind not found: no instruction counts", file=sys.stderr)
    with tempfile.TemporaryDirectory() as build:
        driver = sepahrs_driver(Path(build)) if counting else None
        samples = samples_file(Path(build), *recording(DEFAULT_TRIAL)[:3])
        periods = parameter_rows(trials, driver, samples, "correction_period", args.periods)
        bias_periods = parameter_rows(trials, driver, samples, "bias_update_period", args.bias_periods)
        heading_periods = parameter_rows(trials, driver, samples, "heading_update_period", args.heading_periods)
        mean_rotations = parameter_rows(trials, driver, samples, "mag_mean_rotation", args.mean_rotations)
    print(f"{len(trials)} BROAD trials, mean RMSE (deg); instructions per sepahrs_update "
          f"({Params.attitude}/{Params.scheme}, callgrind, double, -O2)\n")
    print(f"| correction_period (s) | {HEADER} |")
    print("|---:|---:|---:|---:|---:|---:|")
    for row in periods:
        print(row_cells(*row))
    peers, notes = peer_filters.installed(peer_filters.PEERS)
    for note in notes:
        print(f"multirate: {note}", file=sys.stderr)
    bias_cases = simulated_bias_cases()
    print_simulated_table("The bias update's period; simulated (bench/robustness.py, 600 s at 100 Hz): tilt / heading "
                          "steady (deg), final bias error (deg/s)", "bias_update_period (s)", bias_periods,
                          [case.name for case in bias_cases], partial(simulated_cells, bias_cases), peers)
    heading_cases = simulated_heading_cases()
    print_simulated_table("The magnetometer channel's period (the heading-offset form); simulated "
                          "(bench/robustness.py, 100 Hz): heading error (deg), steady with the noisy magnetometer, the peak after the start "
                          "with the magnets", "heading_update_period (s)", heading_periods,
                          [case.name for case, _ in heading_cases], partial(heading_cells, heading_cases), peers)
    mean_cases = heading_cases + [fast_rotation_case()]
    print_simulated_table("The magnetometer's interval mean, restarted where the rotation since its first sample "
                          "exceeds mag_mean_rotation; simulated as above, and the steady heading error under a fast "
                          "rotation", "mag_mean_rotation (rad)", mean_rotations,
                          [case.name for case, _ in mean_cases], partial(heading_cells, mean_cases), peers)
    return 0


if __name__ == "__main__":
    sys.exit(main())
