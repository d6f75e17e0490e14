"""Speed of sepahrs beside x-io Fusion and VQF, in one run, on the same samples.

    python bench/speed.py [--trial FILE.mat] [--repeat 5] [--no-callgrind] [--json FILE]

Data: the BROAD trial --trial (default 32_disturbed_attached_magnet_1cm in the BROAD folder: $SEPAHRS_BROAD,
else ../shared/data/broad beside the repo where present), else, when it is absent, a simulated 10 min recording
at 100 Hz with a magnet passing (tools/simulate.py; the output says so).

Instructions per update (valgrind --tool=callgrind; skipped by --no-callgrind or without valgrind): the first
N = 20,000 samples of the recording are written once to a file of float64 rows (gyr rad/s, acc m/s^2, mag) in the
build folder; each driver reads it at start and makes N, then 2N updates, the k-th on sample k % 20,000, and
(Ir(2N) - Ir(N)) / N is the cost of one update with the driver's own loop (start-up and reading cancel). Every
driver is built with gcc / g++ -O2 -g (x86-64, no -march; -g names the functions' files and changes no code), and
counted at dt = 0.0035 s (BROAD's 285.7 Hz) and at dt = 0.01 s (100 Hz, the same samples), with the update alone
and with the quaternion read after every update (stored to a volatile, so it cannot be optimised away):
- sepahrs (bench/speed_driver.c, the public API of runtime/c/sepahrs.h alone): sepahrs_update with the default
  parameters (heading-offset form, orthogonal scheme), then sepahrs_get_quaternion; double (runtime/c/sepahrs.c with
  generated/c/sepahrs_filter_double.c) and float (-DSEPAHRS_FLOAT with _float.c, the samples converted at load);
- x-io Fusion (bench/fusion_driver.c, float): FusionAhrsUpdate with x-io's recommended settings (ENU, gain 0.5,
  gyroscope range 2000 deg/s, rejections 10 deg, timeout 5 s, sample rate 1 / dt; inputs in deg/s and g), then
  FusionAhrsGetQuaternion; FusionAhrs.c from the imufusion 1.3.3 sdist (bench/peers.py downloads it);
- VQF (bench/vqf_driver.cpp, double): VQF(dt) with its defaults, update(gyr, acc, mag), then getQuat9D; vqf.cpp
  from the installed vqf package (bench/peers.py).
Then sepahrs variants (double, update alone) set through its parameters: the DCM and quaternion forms, a
dt 1 % longer on every other sample (the tunings recomputed every sample), corrections on every sample
(correction_period = 0).
Then where sepahrs' instructions go (the update with the quaternion read): each function's self cost from
callgrind_annotate, (2N run - N run) / N, grouped by name and file (BREAKDOWN).

Time through Python, best of --repeat: ns/sample of Estimator().run(gyr, acc, mag, dt=dt) (backend "c": one
sepahrs_update_batch through ctypes, and the Result) and of vqf.VQF(dt).updateBatch(gyr, acc, mag), each from a
new estimator on the whole recording, and the throughput ratio; us/sample of Estimator(backend="c", then
"python").update and of vqf.VQF(dt).update(gyr_k, acc_k, mag_k), one sample per call, on the first 2,000 samples,
and the ratios.
A cell reads n/a when its tool or sources are missing (a note on stderr says which). --json FILE writes every
number. Progress on stderr.
"""
import argparse
import importlib.metadata
import json
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import peers  # bench/peers.py, beside this script
from sepahrs.runtime.params import ATTITUDES, Params
from sepahrs.tools.data_paths import WHERE, broad_folder

ROOT = Path(__file__).resolve().parents[1]
BENCH = ROOT / "bench"
GENERATED_C, RUNTIME_C = ROOT / "generated" / "c", ROOT / "runtime" / "c"
TRIAL = "32_disturbed_attached_magnet_1cm.mat"
DEFAULT_TRIAL = broad_folder() / TRIAL if broad_folder() else None
COUNTED_UPDATES = 20_000  # N of the callgrind runs (N and 2N), and the samples counted on
PYTHON_SAMPLES = 2000
BACKENDS = ("c", "python")  # Estimator's, timed one sample per call
BROAD_DT = 0.0035  # s, the sample interval of the BROAD recordings (285.7 Hz)
RATES = {"285.7 Hz": BROAD_DT, "100 Hz": 0.01}  # the counted sample intervals, s
MODES = {"update": "", "quaternion": " + quaternion read"}  # the drivers' MODE (speed_run.h): column suffix
COMPILE_FLAGS = ("-O2", "-g")  # every driver's
SEPAHRS_DOUBLE, SEPAHRS_FLOAT = "sepahrs double", "sepahrs float"
FUSION = f"x-io Fusion {peers.FUSION_VERSION} (float)"
# sepahrs_update variants (bench/speed_driver.c options; double, update alone) beside the defaults.
VARIANTS = {"DCM form (orthogonal scheme)": {"attitude": ATTITUDES.index("dcm")},
            "quaternion form (orthogonal scheme)": {"attitude": ATTITUDES.index("quaternion")},
            "dt 1 % longer on every other sample": {"jitter": 0.01},
            "corrections on every sample (correction_period = 0)": {"correction_period": 0}}
# Where sepahrs' instructions go: (group, test of a function's source file and name), the first that holds. The
# tests read the file's name alone (callgrind names some files without their folder).


def generated(file, name):
    return Path(file).name.startswith("sepahrs_filter_") or name.startswith("sepahrs_filter_")


BREAKDOWN = (
    ("prediction kernel (sepahrs_filter_*predict*)", lambda file, name: generated(file, name) and "predict" in name),
    ("correction kernel (sepahrs_filter_*correct*)", lambda file, name: generated(file, name) and "correct" in name),
    ("quaternion of the DCM (sepahrs_quaternion*)", lambda file, name: name.startswith("sepahrs_quaternion")),
    ("other generated code", generated),
    ("sepahrs_update", lambda file, name: name == "sepahrs_update"),
    ("sepahrs_get_quaternion", lambda file, name: name == "sepahrs_get_quaternion"),
    ("other runtime functions (runtime/c/sepahrs.c)", lambda file, name: Path(file).name == "sepahrs.c"),
    ("the driver's loop (bench/speed_driver.c)", lambda file, name: Path(file).name == "speed_driver.c"),
    ("other (libc: memcpy, ...)", lambda file, name: True),
)


def note(message):
    print(f"speed: {message}", file=sys.stderr)


def recording(trial):
    """(gyr, acc, mag, dt, description) of the BROAD trial if present, else of a simulated recording."""
    if trial is not None and trial.is_file():
        from sepahrs.tools.broad import load_trial
        t = load_trial(trial)
        return t.gyr, t.acc, t.mag, t.dt, f"BROAD {t.name} ({len(t.gyr)} samples at {t.rate:.1f} Hz)"
    from sepahrs.tools.simulate import MagnetPass, SimulationSettings, simulate
    missing = f"{trial} not found" if trial is not None else "no BROAD folder"
    note(f"{missing} ({WHERE}): simulated data instead")
    r = simulate(SimulationSettings(duration=600.0, magnets=(MagnetPass(),)))
    return r.gyr, r.acc, r.mag, 1.0 / r.rate, f"simulated ({len(r.gyr)} samples at {r.rate:g} Hz; {missing})"


def samples_file(build, gyr, acc, mag):
    """The drivers' samples file in `build`: the first COUNTED_UPDATES rows gyr, acc, mag as float64."""
    path = build / "samples.f64"
    np.hstack([gyr, acc, mag])[:COUNTED_UPDATES].astype(np.float64).tofile(path)
    return path


def compiled(build, name, command):
    """The executable `name` built in `build` by `command` (compiler and sources; COMPILE_FLAGS added), or None
    (with a note) if the build fails."""
    executable = build / name
    if shutil.which(command[0]) is None:
        note(f"no {command[0]}: no {name}")
        return None
    result = subprocess.run([command[0], *COMPILE_FLAGS, *command[1:], "-o", str(executable)],
                            capture_output=True, text=True)
    if result.returncode != 0:
        note(f"building {name} failed:\n{result.stderr}")
        return None
    return executable


def sepahrs_driver(build, precision="double"):
    """bench/speed_driver.c built with the runtime in `precision` ("double" or "float"), or None."""
    defines = ["-DSEPAHRS_FLOAT"] if precision == "float" else []
    return compiled(build, f"speed_driver_{precision}", [
        "gcc", *defines, f"-I{RUNTIME_C}", f"-I{GENERATED_C}", f"-I{BENCH}", str(BENCH / "speed_driver.c"),
        str(RUNTIME_C / "sepahrs.c"), str(GENERATED_C / f"sepahrs_filter_{precision}.c"), "-lm"])


def fusion_driver(build):
    """bench/fusion_driver.c built with Fusion's FusionAhrs.c, or None without its sources."""
    sources = peers.fusion_sources()
    return None if sources is None else compiled(build, "fusion_driver", [
        "gcc", f"-I{sources}", f"-I{BENCH}", str(BENCH / "fusion_driver.c"), str(sources / "FusionAhrs.c"), "-lm"])


def vqf_driver(build, basic=False):
    """bench/vqf_driver.cpp built with VQF's vqf.cpp (basic: BasicVQF's basicvqf.cpp), or None without its
    sources."""
    sources = peers.vqf_sources()
    name, source, defines = ("basic_vqf_driver", "basicvqf.cpp", ["-DBASIC_VQF"]) if basic else ("vqf_driver",
                                                                                               "vqf.cpp", [])
    return None if sources is None else compiled(build, name, [
        "g++", *defines, f"-I{sources}", f"-I{BENCH}", str(BENCH / "vqf_driver.cpp"), str(sources / source)])


def compiler_version():
    if shutil.which("gcc") is None:
        return "(not found)"
    return subprocess.run(["gcc", "-dumpfullversion"], capture_output=True, text=True).stdout.strip()


def vqf_label():
    try:
        return f"VQF {importlib.metadata.version('vqf')} (double)"
    except importlib.metadata.PackageNotFoundError:
        return "VQF (double)"


def drivers(build):
    """{row: executable or None}, the rows of the instruction table."""
    return {SEPAHRS_DOUBLE: sepahrs_driver(build), SEPAHRS_FLOAT: sepahrs_driver(build, "float"),
            FUSION: fusion_driver(build), vqf_label(): vqf_driver(build)}


def driver_command(driver, samples, dt, mode="update", options=None):
    """A driver's command line without its N (speed_run.h; options: speed_driver.c's key=value)."""
    return [str(driver), str(samples), repr(dt), mode] + [f"{k}={v}" for k, v in (options or {}).items()]


def callgrind_run(command, n, folder):
    """The callgrind output file of `command` making n updates."""
    out = folder / f"callgrind.{n}"
    subprocess.run(["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}", command[0], str(n), *command[1:]],
                   check=True, capture_output=True, text=True)
    return out


def total(out):
    """The instructions of a callgrind output file."""
    for line in out.read_text().splitlines():
        if line.startswith(("summary:", "totals:")):
            return int(line.split()[1])
    raise RuntimeError(f"no instruction total in {out}")


ANNOTATED = re.compile(r"^\s*([\d,]+)\s+\(\s*[\d.]+%\)\s+(\S+?):(.+?)(?:\s+\[[^\]]*\])?$")


def function_costs(out):
    """{(file, function): self instructions} of a callgrind output file (callgrind_annotate, every function)."""
    costs = {}
    annotated = subprocess.run(["callgrind_annotate", "--threshold=100", "--inclusive=no", "--auto=no", str(out)],
                               check=True, capture_output=True, text=True).stdout
    for line in annotated.splitlines():
        match = ANNOTATED.match(line)
        if match:
            key = (match.group(2), match.group(3).strip())
            costs[key] = costs.get(key, 0) + int(match.group(1).replace(",", ""))
    return costs


def counted(command, with_functions=False):
    """{"instructions": per update, and with_functions "functions": {(file, function): per update}} of a driver
    command without its N: (count(2N) - count(N)) / N."""
    with tempfile.TemporaryDirectory() as folder:
        once, twice = (callgrind_run(command, n, Path(folder)) for n in (COUNTED_UPDATES, 2 * COUNTED_UPDATES))
        result = {"instructions": (total(twice) - total(once)) / COUNTED_UPDATES}
        if with_functions:
            before, after = function_costs(once), function_costs(twice)
            result["functions"] = {key: (after.get(key, 0) - before.get(key, 0)) / COUNTED_UPDATES
                                   for key in after.keys() | before.keys()}
    return result


def per_update(command):
    """Instructions per update of a driver command without its N."""
    return counted(command)["instructions"]


def by_name(functions):
    """{name: (file, cost)} of {(file, name): cost}: a function's costs summed over the files callgrind splits it
    into (code inlined from headers), its file the one with the largest share."""
    files = {}
    for (file, name), cost in functions.items():
        files.setdefault(name, {})[file] = cost
    return {name: (max(shares, key=lambda f: abs(shares[f])), sum(shares.values())) for name, shares in files.items()}


def group_of(file, name):
    return next(group for group, holds in BREAKDOWN if holds(file, name))


def breakdown(functions):
    """{group: {"instructions": per update, "functions": {name: per update}}} in BREAKDOWN's order, of the
    functions whose cost differs between the runs."""
    groups = {}
    for name, (file, cost) in by_name(functions).items():
        if cost != 0:
            group = groups.setdefault(group_of(file, name), {"instructions": 0.0, "functions": {}})
            group["instructions"] += cost
            group["functions"][name] = cost
    return {group: groups[group] for group, _ in BREAKDOWN if group in groups}


def column(rate, mode):
    return rate + MODES[mode]


def cell_counts(row, driver, samples, rate, mode):
    """counted() of a cell of the table (the function costs too for sepahrs' with the quaternion read), or None
    without its driver."""
    if driver is None:
        return None
    note(f"counting {row}, {column(rate, mode)}")
    return counted(driver_command(driver, samples, RATES[rate], mode),
                   with_functions=row.startswith("sepahrs") and mode == "quaternion")


def instruction_counts(build, samples):
    """{"table": {row: {column: per update or None}}, "variants": {variant: {rate: per update or None}},
    "breakdown": {"row, column": breakdown}}, or {} without valgrind."""
    if shutil.which("valgrind") is None:
        note("valgrind not found: no instruction counts")
        return {}
    built = drivers(build)
    cells = {(row, column(rate, mode)): cell_counts(row, driver, samples, rate, mode)
             for row, driver in built.items() for rate in RATES for mode in MODES}
    table = {row: {} for row in built}
    for (row, name), counts in cells.items():
        table[row][name] = None if counts is None else counts["instructions"]
    found = {f"{row}, {name}": breakdown(counts["functions"]) for (row, name), counts in cells.items()
             if counts is not None and "functions" in counts}
    return {"table": table, "variants": variant_counts(built[SEPAHRS_DOUBLE], samples), "breakdown": found}


def variant_counts(driver, samples):
    """{variant: {rate: instructions per update or None}} of VARIANTS."""
    variants = {}
    for variant, options in VARIANTS.items():
        note(f"counting sepahrs double, {variant}")
        variants[variant] = {rate: None if driver is None else per_update(driver_command(driver, samples, dt,
                                                                                             options=options))
                             for rate, dt in RATES.items()}
    return variants


def best_time(function, repeat):
    """Seconds of the fastest of `repeat` calls."""
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        function()
        times.append(time.perf_counter() - start)
    return min(times)


def installed_vqf():
    """The vqf package, or None (with a note) if it is not installed."""
    try:
        import vqf
    except ImportError:
        note("vqf is not installed: no VQF timings")
        return None
    return vqf


def per_sample_us(new_update, samples, repeat, dt=None):
    """us/sample of a new estimator's per-sample update (new_update() returns it, untimed) called on every sample
    as a user's loop calls it: update(gyr, acc, mag), or update(gyr, acc, mag, dt=dt) if dt is given; best of
    `repeat`."""
    gyr, acc, mag = samples
    times = []
    for _ in range(repeat):
        update = new_update()
        start = time.perf_counter()
        if dt is None:
            for k in range(len(gyr)):
                update(gyr[k], acc[k], mag[k])
        else:
            for k in range(len(gyr)):
                update(gyr[k], acc[k], mag[k], dt=dt)
        times.append(time.perf_counter() - start)
    return 1e6 * min(times) / len(gyr)


def checked_update(estimator, samples, dt):
    """estimator.update after the updates of its unit check on `samples` (the general path, ~2.6 us each): the
    per-sample cost from then on."""
    from sepahrs.runtime.estimator import UNIT_CHECK_SAMPLES

    for gyr, acc, mag in zip(*(x[:UNIT_CHECK_SAMPLES] for x in samples)):
        estimator.update(gyr, acc, mag, dt=dt)
    return estimator.update


def python_timings(gyr, acc, mag, dt, repeat):
    """{measurement: ns or us per sample, None without vqf}."""
    from sepahrs.runtime import Estimator
    vqf = installed_vqf()
    for backend in BACKENDS:
        Estimator(backend=backend)  # loaded (the C library built, if stale) before the timing
    note("timing Estimator.run and vqf.updateBatch on the whole recording")
    result = {"Estimator.run ns/sample": 1e9 * best_time(lambda: Estimator().run(gyr, acc, mag, dt=dt), repeat)
              / len(gyr),
              "vqf.updateBatch ns/sample": None if vqf is None else
              1e9 * best_time(lambda: vqf.VQF(dt).updateBatch(gyr, acc, mag), repeat) / len(gyr)}
    few = tuple(x[:PYTHON_SAMPLES] for x in (gyr, acc, mag))
    note(f"timing Estimator.update and vqf.update on {PYTHON_SAMPLES} samples, one per call")
    for backend in BACKENDS:
        result[f"Estimator(backend={backend!r}).update us/sample"] = per_sample_us(
            lambda: checked_update(Estimator(backend=backend), few, dt), few, repeat, dt)
    result["vqf.update us/sample"] = None if vqf is None else per_sample_us(lambda: vqf.VQF(dt).update, few, repeat)
    return result


def cell(value, fmt=",.0f", suffix=""):
    return "n/a" if value is None else format(value, fmt) + suffix


def ratio(numerator, denominator):
    return None if numerator is None or denominator is None else numerator / denominator


def instruction_table(table):
    """The markdown table of instructions per update, with the ratios of sepahrs to Fusion."""
    columns = [column(rate, mode) for rate in RATES for mode in MODES]
    lines = ["| instructions per 9D update | " + " | ".join(columns) + " |", "|---" + "|---:" * len(columns) + "|"]
    lines += [f"| {row} | " + " | ".join(cell(counts[c]) for c in columns) + " |" for row, counts in table.items()]
    lines += [f"| {row} ÷ Fusion | " + " | ".join(cell(ratio(table[row][c], table[FUSION][c]), ".2f", "×")
                                                for c in columns) + " |" for row in (SEPAHRS_DOUBLE, SEPAHRS_FLOAT)]
    return "\n".join(lines)


def variant_table(table, variants):
    lines = ["| sepahrs double, update alone | " + " | ".join(RATES) + " |", "|---" + "|---:" * len(RATES) + "|",
             f"| defaults ({Params.attitude} form, {Params.scheme} scheme) | "
             + " | ".join(cell(table[SEPAHRS_DOUBLE][column(rate, "update")]) for rate in RATES)
             + " |"]
    lines += [f"| {variant} | " + " | ".join(cell(counts[rate]) for rate in RATES) + " |"
              for variant, counts in variants.items()]
    return "\n".join(lines)


def breakdown_table(found):
    """Groups as rows (with their functions), the counted sepahrs cells as columns."""
    groups = [group for group, _ in BREAKDOWN if any(abs(b.get(group, {}).get("instructions", 0)) >= 0.5
                                                     for b in found.values())]
    lines = ["| self instructions per update | " + " | ".join(found) + " |", "|---" + "|---:" * len(found) + "|"]
    for group in groups:
        names = sorted({name for b in found.values() for name, cost in b.get(group, {}).get("functions", {}).items()
                        if abs(cost) >= 0.5})
        label = group if names == [group] else f"{group}: {', '.join(names)}"
        lines.append(f"| {label} | " + " | ".join(cell(b[group]["instructions"] if group in b else 0)
                                                for b in found.values()) + " |")
    lines.append("| total | " + " | ".join(cell(sum(g["instructions"] for g in b.values())) for b in found.values())
                 + " |")
    return "\n".join(lines)


def python_table(timings):
    vqf_batch, vqf_update = timings["vqf.updateBatch ns/sample"], timings["vqf.update us/sample"]
    run = timings["Estimator.run ns/sample"]
    lines = ["| through Python | sepahrs | VQF | ratio |", "|---|---:|---:|---:|",
             f"| ns/sample, the whole recording: Estimator().run(gyr, acc, mag, dt=dt) (backend \"c\") / "
             f"vqf.VQF(dt).updateBatch(gyr, acc, mag) | {cell(run)} | {cell(vqf_batch)} "
             f"| sepahrs' throughput {cell(ratio(vqf_batch, run), '.2f', '×')} VQF's |"]
    for backend in BACKENDS:
        update = timings[f"Estimator(backend={backend!r}).update us/sample"]
        lines.append(f"| us/sample, one sample per call ({PYTHON_SAMPLES:,} samples, after the unit check's first "
                     f"1,000): Estimator(backend=\"{backend}\").update / vqf.VQF(dt).update | {cell(update, '.2f')} "
                     f"| {cell(vqf_update, '.2f')} "
                     f"| sepahrs' time {cell(ratio(update, vqf_update), '.1f', '×')} VQF's |")
    return "\n".join(lines)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trial", type=Path, default=DEFAULT_TRIAL,
                        help=f"BROAD .mat file counted and timed on (default {TRIAL} in the BROAD folder)")
    parser.add_argument("--repeat", type=int, default=5, help="timed runs per measurement; the best is kept")
    parser.add_argument("--no-callgrind", action="store_true", help="skip the instruction counts")
    parser.add_argument("--json", type=Path, help="also write every number to this file")
    args = parser.parse_args(argv)
    gyr, acc, mag, dt, description = recording(args.trial)
    with tempfile.TemporaryDirectory() as build:
        counts = {} if args.no_callgrind else instruction_counts(Path(build), samples_file(Path(build), gyr, acc, mag))
    timings = python_timings(gyr, acc, mag, dt, args.repeat)
    print(f"Data: {description}.\n")
    if counts:
        print(f"Instructions per update: callgrind, (Ir(2N) - Ir(N)) / N with N = {COUNTED_UPDATES:,} on the "
              f"recording's first {COUNTED_UPDATES:,} samples, the driver's loop included; gcc/g++ "
              f"{compiler_version()} {' '.join(COMPILE_FLAGS)}, x86-64.\n")
        print(instruction_table(counts["table"]) + "\n")
        print(variant_table(counts["table"], counts["variants"]) + "\n")
        print("Where sepahrs' instructions go, with the quaternion read (self cost per function, grouped):\n")
        print(breakdown_table(counts["breakdown"]) + "\n")
    print(f"Time through Python: best of {args.repeat}.\n")
    print(python_table(timings))
    if args.json:
        args.json.write_text(json.dumps({"data": description, "counted_samples": COUNTED_UPDATES,
                                         "compiler": compiler_version(), "compile_flags": COMPILE_FLAGS,
                                         "instructions": counts, "python": timings}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
