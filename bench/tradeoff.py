"""Accuracy against cost: sepahrs beside VQF, BasicVQF, x-io Fusion, Madgwick and Mahony, all measured in one run.

    python bench/tradeoff.py [PATH ...] [--jobs 2] [--in-sample] [--plot FILE.png] [--json FILE]

Accuracy (y): the BROAD mean total RMSE over the trials PATH (default the BROAD folder: $SEPAHRS_BROAD, else
../shared/data/broad beside the repo), in degrees, from bench/accuracy.py's estimators and metrics: the peers with
accuracy.py's settings (VQF's and BasicVQF's defaults, x-io Fusion with its README's, Madgwick beta 0.12, Mahony
Kp 0.74 Ki 0.0012: the ahrs package's filters); sepahrs' defaults cross-validated by bench/tune.py's protocol
(nested, the outer folds leaving one trial out: what the defaults are worth on a recording they were not chosen
on; --in-sample: the defaults scored on the trials they were chosen on, and labelled so); sepahrs' paper mode
(fixed gains, nothing chosen on BROAD) on every trial. "sepahrs 9D + 6D" is the 9D run with its 6D quaternion
read too, from the same state (the heading-offset form's 6D attitude, which the magnetometer never writes): it
costs the instructions shown and no accuracy.

Cost (x), two panels:
- instructions per update with the quaternion read after it, at 285.7 Hz (BROAD's rate) and 100 Hz: callgrind,
  bench/speed.py's method on its samples (the first 20,000 of BROAD trial 32, or its simulated recording), each
  estimator's C or C++ built with gcc / g++ -O2 -g: sepahrs' runtime (bench/speed_driver.c, double), VQF's and
  BasicVQF's C++ (bench/vqf_driver.cpp), x-io Fusion's C (bench/fusion_driver.c, float) and Madgwick's and
  Mahony's updates in C (bench/classic_driver.c, float: the ahrs algorithms, checked here against ahrs on the
  counted samples);
- Cortex-M4F .text of the per-sample path (the update and the quaternion read with everything they call, libm
  included): embedded/report.py on `make -C embedded report` in a temporary folder (arm-none-eabi-gcc); sepahrs'
  rows share one path (the same code, run on one or two states); VQF is C++ and is not built for the M4F (n/a).

Prints the table (n/a where a tool or source is missing, with a note on stderr), writes the PNG (--plot) and every
number (--json); exits 1 if a C port disagrees with ahrs. Progress on stderr. About 2 min on 2 cores; the
cross-validation's first run adds about a minute (bench/tune.py's cache then holds it).
"""
import argparse
import json
import shutil
import subprocess
import sys
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

import accuracy  # bench/accuracy.py, bench/speed.py, beside this script
import speed
from sepahrs.tools.broad import recording_files
from sepahrs.tools.evaluate import json_safe, saved_png, summary

ROOT = Path(__file__).resolve().parents[1]
CROSS = "arm-none-eabi-"
SEPAHRS_PATH = "sepahrs"  # the M4F row of sepahrs' per-sample path


@dataclass(frozen=True)
class Entry:
    """One point of the chart: its accuracy.py estimator, its instruction driver with options, its M4F path, and
    whether its accuracy is sepahrs' defaults (chosen on BROAD: cross-validated by the tuning protocol, or
    in-sample with --in-sample) or fixed settings."""
    name: str
    estimator: str
    driver: str
    options: dict = field(default_factory=dict)
    m4f: str | None = None
    cross_validated: bool = False


ENTRIES = (
    Entry("sepahrs 9D", accuracy.DEFAULT, "sepahrs", m4f=SEPAHRS_PATH, cross_validated=True),
    Entry("sepahrs 9D + 6D", accuracy.DEFAULT, "sepahrs", {"with_6d": "own"}, SEPAHRS_PATH, True),
    Entry("sepahrs paper mode", "sepahrs dcm/orthogonal paper's filter", "sepahrs", {"preset": "paper_mode"},
          SEPAHRS_PATH),
    Entry("VQF", "VQF default", "vqf"),
    Entry("BasicVQF", "VQF basic", "basic_vqf"),
    Entry("x-io Fusion", "Fusion README settings", "fusion", m4f="x-io Fusion 1.3.3"),
    Entry("Madgwick", "Madgwick beta=0.12", "classic", {"filter": "madgwick"}, "Madgwick"),
    Entry("Mahony", "Mahony Kp=0.74 Ki=0.0012", "classic", {"filter": "mahony"}, "Mahony"),
)
PORT_TOLERANCE = 1e-3  # the largest |q_C - q_ahrs| of the C ports after the counted samples (float against double)


def note(message):
    print(f"tradeoff: {message}", file=sys.stderr)


def classic_driver(build):
    """bench/classic_driver.c (Madgwick's and Mahony's updates), or None."""
    return speed.compiled(build, "classic_driver", ["gcc", f"-I{speed.BENCH}", str(speed.BENCH / "classic_driver.c"),
                                                   "-lm"])


def drivers(build):
    """{driver name: executable or None}."""
    return {"sepahrs": speed.sepahrs_driver(build), "vqf": speed.vqf_driver(build),
            "basic_vqf": speed.vqf_driver(build, basic=True), "fusion": speed.fusion_driver(build),
            "classic": classic_driver(build)}


def instructions(built, samples):
    """{entry: {rate: instructions per update with the quaternion read, or None}}, or {} without valgrind."""
    if shutil.which("valgrind") is None:
        note("valgrind not found: no instruction counts")
        return {}
    counts = {}
    for entry in ENTRIES:
        driver = built[entry.driver]
        note(f"counting {entry.name}")
        counts[entry.name] = {rate: None if driver is None else speed.per_update(
            speed.driver_command(driver, samples, dt, "quaternion", entry.options)) for rate, dt in speed.RATES.items()}
    return counts


def ahrs_quaternion(name, gyr, acc, mag, dt):
    """ahrs' Madgwick or Mahony MARG update run from the identity over the samples: the last quaternion."""
    from ahrs.filters import Madgwick, Mahony
    update = (Madgwick(frequency=1 / dt, gain=0.12) if name == "madgwick"
              else Mahony(frequency=1 / dt, k_P=0.74, k_I=0.0012)).updateMARG
    q = np.array([1.0, 0.0, 0.0, 0.0])
    for k in range(len(gyr)):
        q = np.asarray(update(q, gyr[k], acc[k], mag[k]), dtype=float)
    return q


def ports_checked(driver, samples, gyr, acc, mag, dt):
    """{filter: largest |q| difference of the C port against ahrs after the counted samples}, {} without either."""
    import importlib.util
    if driver is None or importlib.util.find_spec("ahrs") is None:
        note("no classic_driver or no ahrs package: the C ports are not checked")
        return {}
    n = min(len(gyr), speed.COUNTED_UPDATES)
    differences = {}
    for name in ("madgwick", "mahony"):
        note(f"checking the C port of {name} against ahrs on {n:,} samples")
        out = subprocess.run([str(driver), str(n), str(samples), repr(dt), "quaternion", f"filter={name}"],
                             check=True, capture_output=True, text=True).stdout
        differences[name] = float(np.abs(np.array(out.split(), dtype=float)
                                         - ahrs_quaternion(name, gyr[:n], acc[:n], mag[:n], dt)).max())
    return differences


def m4f_sizes():
    """{M4F path: .text bytes (own code and library)}: embedded/report.py on a build in a temporary folder; {}
    without the cross compiler."""
    if shutil.which(f"{CROSS}gcc") is None:
        note(f"no {CROSS}gcc: no Cortex-M4F sizes")
        return {}
    with tempfile.TemporaryDirectory() as build:
        note("building the Cortex-M4F programs (make -C embedded report)")
        subprocess.run(["make", "-s", "-C", str(ROOT / "embedded"), f"BUILD={build}", "report"], check=True,
                       capture_output=True, text=True)
        report = Path(build) / "report.json"
        subprocess.run([sys.executable, str(ROOT / "embedded" / "report.py"), "--build", build, "--cross", CROSS,
                        "--json", str(report)], check=True, capture_output=True, text=True)
        result = json.loads(report.read_text())
    path = result["default_path"]
    sizes = {SEPAHRS_PATH: path["text_runtime_and_kernels"] + path["text_by_origin"].get("library", 0)}
    sizes.update({name: peer["text"] + peer["text_library"] for name, peer in result["peer_updates"].items()
                  if peer is not None})
    return sizes


def accuracies(paths, jobs, in_sample):
    """({entry: mean total RMSE deg or None}, {entry: how it was measured})."""
    names = sorted({entry.estimator for entry in ENTRIES} - set(accuracy.missing_packages(
        {entry.estimator for entry in ENTRIES})))
    files = [str(f) for p in paths for f in recording_files(p)]
    trials = [accuracy.cached_trial(path) for path in files]
    figures = accuracy.all_figures(names, files, jobs)
    totals = {name: summary(figures[name], trials)["mean"]["total"] for name in names}
    held_out = None if in_sample else accuracy.cross_validated(paths, jobs)[0]["LOTO"]
    result, how = {}, {}
    for entry in ENTRIES:
        if entry.cross_validated and held_out is not None:
            result[entry.name] = float(held_out.mean(axis=0)[0])
            how[entry.name] = f"nested CV, leave one trial out ({len(held_out)} folds)"
        else:
            result[entry.name] = totals.get(entry.estimator)
            how[entry.name] = ("defaults, in-sample" if entry.cross_validated else "its settings") + \
                (f" ({len(trials)} trials)" if entry.estimator in totals else ": package not installed")
    return result, how


def cell(value, fmt):
    return "n/a" if value is None else format(value, fmt)


def table(rows):
    lines = ["| estimator | BROAD mean total (deg) | measured as | instructions, 285.7 Hz | instructions, 100 Hz "
             "| Cortex-M4F .text (B) |", "|---|---:|---|---:|---:|---:|"]
    for name, row in rows.items():
        counts = row["instructions"] or {}
        lines.append(f"| {name} | {cell(row['total'], '.3f')} | {row['measured_as']} "
                     f"| {cell(counts.get('285.7 Hz'), ',.0f')} | {cell(counts.get('100 Hz'), ',.0f')} "
                     f"| {cell(row['m4f_text'], ',')} |")
    return "\n".join(lines)


def points(rows, cost):
    """{(x, y): [names]}: the rows with both figures, those at the same point together (sepahrs' rows share one M4F
    path)."""
    found = {}
    for name, row in rows.items():
        x, y = cost(row), row["total"]
        if x is not None and y is not None:
            found.setdefault((x, y), []).append(name)
    return found


def plot(path, rows, title):
    """Two panels, total RMSE against instructions (285.7 Hz) and against M4F bytes, log-log."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter
    figure, axes = plt.subplots(1, 2, figsize=(12, 5), sharey=True)
    panels = ((axes[0], lambda r: (r["instructions"] or {}).get("285.7 Hz"),
               "instructions per update + quaternion read (285.7 Hz, x86-64, callgrind)"),
              (axes[1], lambda r: r["m4f_text"], "Cortex-M4F .text of the per-sample path (bytes)"))
    plain = FuncFormatter(lambda value, _: f"{value:,.0f}" if value >= 1 else f"{value:g}")
    for ax, cost, label in panels:
        at_height = {}  # labels already at a figure: the next one goes above them (close points, one accuracy)
        for (x, y), names in sorted(points(rows, cost).items()):
            own = names[0].startswith("sepahrs")
            ax.scatter([x], [y], s=60, marker="o" if own else "s", color="tab:red" if own else "tab:blue", zorder=3)
            above = at_height.get(y, 0)
            at_height[y] = above + 1
            ax.annotate(", ".join(names), (x, y), textcoords="offset points", xytext=(6, 4 + 11 * above), fontsize=8)
        ax.set_xscale("log")
        ax.set_yscale("log")
        for axis in (ax.xaxis, ax.yaxis):
            axis.set_major_locator(LogLocator(base=10, subs=(1.0, 2.0, 5.0)))
            axis.set_major_formatter(plain)
            axis.set_minor_formatter(NullFormatter())
        ax.set_xlabel(label)
        ax.grid(True, which="both", alpha=0.3)
    axes[0].set_ylabel("BROAD mean total RMSE (deg)")
    figure.suptitle(title, fontsize=10)
    saved_png(plt, figure, path, dpi=90)


def parse_args(argv):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("paths", nargs="*", type=Path, metavar="PATH",
                        help=f"BROAD files or folders (default {accuracy.DEFAULT_HELP})")
    parser.add_argument("--jobs", type=int, default=2, help="worker processes (default 2)")
    parser.add_argument("--in-sample", action="store_true", help="sepahrs' defaults in-sample, not cross-validated")
    parser.add_argument("--plot", type=Path, metavar="FILE", help="write the chart as a PNG")
    parser.add_argument("--json", type=Path, metavar="FILE", help="write every number as JSON")
    args = parser.parse_args(argv)
    args.paths = accuracy.broad_paths(parser, args.paths)
    return args


def main(argv=None):
    args = parse_args(argv)
    gyr, acc, mag, dt, description = speed.recording(speed.DEFAULT_TRIAL)
    with tempfile.TemporaryDirectory() as folder:
        build = Path(folder)
        samples = speed.samples_file(build, gyr, acc, mag)
        built = drivers(build)
        counts = instructions(built, samples)
        ports = ports_checked(built["classic"], samples, gyr, acc, mag, dt)
    sizes = m4f_sizes()
    totals, how = accuracies(args.paths, args.jobs, args.in_sample)
    rows = {entry.name: {"total": totals[entry.name], "measured_as": how[entry.name],
                         "instructions": counts.get(entry.name), "m4f_text": sizes.get(entry.m4f)}
            for entry in ENTRIES}
    trials = sum(1 for p in args.paths for _ in recording_files(p))
    print(f"Cost counted on {description}; accuracy: the mean over {trials} BROAD trials.\n")
    print(table(rows) + "\n")
    for name, difference in ports.items():
        verdict = "agrees" if difference <= PORT_TOLERANCE else "DIFFERS"
        print(f"C port of {name} against ahrs after {min(len(gyr), speed.COUNTED_UPDATES):,} samples: largest "
              f"quaternion difference {difference:.1e} ({verdict}, tolerance {PORT_TOLERANCE:g})")
    if args.plot:
        plot(args.plot, rows, f"Accuracy against cost, lower left is better: BROAD's {trials} trials; cost "
                              f"counted on {description}")
    if args.json:
        args.json.write_text(json.dumps(json_safe({"data": description, "rows": rows, "ports": ports}), indent=1)
                             + "\n")
    return 0 if all(d <= PORT_TOLERANCE for d in ports.values()) else 1


if __name__ == "__main__":
    sys.exit(main())
