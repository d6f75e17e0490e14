"""`sepahrs demo`: a magnet passes a simulated IMU; separation keeps it out of the tilt.

One recording is simulated (tools/simulate.py; default 60 s at 100 Hz) in which a
magnet is carried past the sensor, 20 cm away, during the middle of the run. Every
scheme runs as the paper's plain filter (params.PAPER_MODE), and the default estimator (the
heading-offset form, orthogonal scheme, with low-pass, bias and disturbance rejection) runs beside
them, online and offline (Estimator.smooth: the whole recording forward and time-reversed). Each
runs on the recording twice: as recorded, and with the magnet removed (the same seed, so the
same motion and the same noise). The table gives the tilt (inclination) and heading RMSE
in degrees with BROAD's metric (tools/metrics.py) over the disturbed samples and over
the rest, and the tilt change: the largest angle between the up vectors estimated with
and without the magnet, zero (to rounding) for the separated schemes and degrees for
`unseparated`. A PNG of the errors against time (if matplotlib is installed; without it a
note says so) and the recording as CSV (the input of `sepahrs run`) are written to --out.
"""
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

from sepahrs.runtime import Estimator
from sepahrs.runtime.params import ATTITUDES, PAPER_MODE, SCHEMES_OF_FORM, Params
from sepahrs.tools.console import markdown_table, progress
from sepahrs.tools.csv_io import write_sensor_csv
from sepahrs.tools.metrics import error_angles, rmse
from sepahrs.tools.simulate import MagnetPass, SimulationSettings, simulate, without_disturbance

# name -> Estimator arguments: the paper's filter for every scheme, then the default estimator.
RUNS = {**{f"{attitude}/{scheme}": dict(PAPER_MODE, attitude=attitude, scheme=scheme)
           for attitude in ATTITUDES for scheme in SCHEMES_OF_FORM[attitude]},
        f"default:{Params.attitude}/{Params.scheme}": {}}
OFFLINE_RUNS = {f"default offline:{Params.attitude}/{Params.scheme}": {}}  # name -> Estimator arguments, run by Estimator.smooth
CASES = ("with", "without")  # the recording with the magnet, and the same recording with the magnet removed
ERRORS = ("tilt", "heading")
EPISODE = (1 / 3, 7 / 12)  # the magnet's pass as fractions of the duration (20-35 s of 60 s)


def add_arguments(parser):
    parser.add_argument("--out", type=Path, default=Path("sepahrs-demo"), metavar="DIR",
                        help="folder for demo.png and recording.csv (default ./sepahrs-demo)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the simulation (default 0)")
    parser.add_argument("--duration", type=float, default=60.0, metavar="S",
                        help="length of the recording, s (default 60; the magnet passes from 1/3 to 7/12 of it)")
    parser.add_argument("--backend", choices=("c", "python"), default="c", help="estimator backend (default c)")
    parser.add_argument("--no-plot", action="store_true", help="do not write demo.png")


def main(args):
    if not args.duration > 0:
        return failed("--duration must be > 0 s")
    try:
        args.out.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        return failed(f"cannot create --out {args.out}: {error}")
    settings = demo_settings(args.duration, args.seed)
    runs = [(name, params, False) for name, params in RUNS.items()]
    runs += [(name, params, True) for name, params in OFFLINE_RUNS.items()]
    steps = 1 + len(runs)
    progress(0, steps, "simulating")
    recordings = {"with": simulate(settings), "without": simulate(without_disturbance(settings))}
    errors = {}
    for i, (name, params, offline) in enumerate(runs):
        progress(1 + i, steps, f"running {name}")
        errors[name] = {case: run_errors(recordings[case], params, args.backend, offline) for case in CASES}
    progress(steps, steps, "done")
    recording = recordings["with"]
    print(scenario(recording))
    print(table(errors, recording.disturbed))
    write_sensor_csv(args.out / "recording.csv", recording.t, recording.gyr, recording.acc, recording.mag)
    print(f"\nwrote {args.out / 'recording.csv'} (try: sepahrs run {args.out / 'recording.csv'})")
    if not args.no_plot:
        try:
            plot(args.out / "demo.png", recording, errors)
        except ImportError:
            print("no demo.png: the plot needs matplotlib (pip install 'sepahrs[plot]')")
            return 0
        print(f"wrote {args.out / 'demo.png'}")
    return 0


def failed(message):
    """Exit code 2 after printing `message` as an error."""
    print(f"sepahrs demo: error: {message}", file=sys.stderr)
    return 2


def demo_settings(duration, seed):
    """SimulationSettings of the demo: defaults, with one MagnetPass over EPISODE of `duration` [s]."""
    magnet = replace(MagnetPass(), t_start=EPISODE[0] * duration, t_end=EPISODE[1] * duration)
    return SimulationSettings(duration=duration, seed=seed, magnets=(magnet,))


def run_errors(recording, params, backend, offline=False):
    """{"tilt", "heading"}: (N,) errors in degrees of an estimator run (`offline`: its Estimator.smooth) against
    the truth (BROAD's metric), and "up": (N, 3) the estimated up vector in body axes (column 3 of the DCM)."""
    estimator = Estimator(backend=backend, **params)
    run = estimator.smooth if offline else estimator.run
    result = run(recording.gyr, recording.acc, recording.mag, dt=1.0 / recording.rate)
    angles = error_angles(result.quaternion, recording.quaternion_true)
    return {"tilt": np.degrees(angles["inclination"]), "heading": np.degrees(angles["heading"]),
            "up": result.dcm[:, :, 2]}


def rmse_inside_outside(errors, disturbed):
    """[tilt in, tilt out, heading in, heading out]: RMSE in degrees over the disturbed samples and the rest."""
    return [rmse(errors[name], mask) for name in ERRORS for mask in (disturbed, ~disturbed)]


def largest_tilt_change(errors):
    """Degrees: the largest angle between the up vectors estimated with and without the magnet.

    Taken from the up vectors themselves (atan2 of |cross| and dot: accurate near zero), so an
    up vector the magnet left bit-for-bit untouched gives exactly 0.
    """
    up, up_without = errors["with"]["up"], errors["without"]["up"]
    angle = np.arctan2(np.linalg.norm(np.cross(up, up_without), axis=1), np.sum(up * up_without, axis=1))
    return float(np.degrees(np.nanmax(angle)))


def scenario(recording):
    """The text above the table: the simulated recording, its disturbance and how to read the table."""
    settings, magnet = recording.settings, recording.settings.magnets[0]
    field = np.linalg.norm(recording.mag_disturbance, axis=1)
    return (f"Simulated {settings.duration:g} s at {settings.rate:g} Hz (seed {settings.seed}); a magnet of "
            f"{np.linalg.norm(magnet.moment):.1f} A·m² passes the sensor during "
            f"{magnet.t_start:.1f}-{magnet.t_end:.1f} s, up to {field.max():.0f} µT "
            f"(Earth: {np.hypot(settings.field_h, settings.field_z):.0f} µT).\n"
            f"Disturbed samples (magnet field > {100 * settings.disturbance_threshold:g}% of the Earth field): "
            f"{recording.disturbed.sum() / recording.rate:.1f} s. RMSE in degrees (BROAD's metric), "
            "'in' over the disturbed samples, 'out' over the rest;\n"
            "M: as recorded, R: the same recording (motion and noise) with the magnet removed.\n"
            "Max tilt change: the largest angle between the up vectors estimated with and without the magnet.\n"
            "Schemes run as the paper's filter (no low-pass, bias or rejection); the default estimator adds them;\n"
            "default offline: the default estimator's smoother (Estimator.smooth), the whole recording forward and "
            "time-reversed.\n")


def table(errors, disturbed):
    """The comparison table: per run, RMSE in/out with and without the magnet, and the largest tilt change."""
    headings = (["scheme"] + [f"{error} {where} {case}" for case in "MR" for error in ERRORS for where in ("in", "out")]
                + ["max tilt change"])
    rows = [[name] + [f"{x:.3f}" for case in CASES for x in rmse_inside_outside(by_case[case], disturbed)]
            + [f"{largest_tilt_change(by_case):.2g}"] for name, by_case in errors.items()]
    return markdown_table(headings, rows)


def disturbed_intervals(t, disturbed):
    """[(t_begin, t_end), ...] s: the spans of consecutive disturbed samples."""
    edges = np.flatnonzero(np.diff(np.concatenate([[0], disturbed.astype(int), [0]])))
    return [(t[begin], t[end - 1]) for begin, end in zip(edges[::2], edges[1::2])]


def plot(path, recording, errors):
    """PNG at `path`: tilt and heading error against time per run with the magnet, and the magnet's field."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, axes = plt.subplots(3, 1, figsize=(10, 8.5), sharex=True, height_ratios=(3, 3, 1.4))
    for (name, by_case), width in zip(errors.items(), np.linspace(2.6, 1.0, len(errors))):
        for axis, error in zip(axes, ERRORS):
            axis.plot(recording.t, by_case["with"][error], label=name, linewidth=width)
    axes[2].plot(recording.t, np.linalg.norm(recording.mag_disturbance, axis=1), color="black", linewidth=1.2)
    titles = ("tilt (inclination) error, deg — the separated schemes' lines coincide, as without the magnet",
              "heading error, deg", "magnet field |B|, µT")
    for axis, title in zip(axes, titles):
        axis.set_title(title, fontsize=10, loc="left")
        axis.grid(alpha=0.3)
        for begin, end in disturbed_intervals(recording.t, recording.disturbed):
            axis.axvspan(begin, end, color="tab:red", alpha=0.12, linewidth=0)
    axes[0].legend(fontsize=9, ncol=2)
    axes[2].set_xlabel("time, s (shaded: disturbed samples)")
    figure.suptitle("sepahrs demo: a magnet passes the sensor", fontsize=12)
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)
