"""Speed of the sepahrs runtime beside VQF: time per sample and instructions per update.

    python bench/speed.py [--trial FILE.mat] [--repeat 5] [--no-callgrind]

Prints a markdown table, one row per sepahrs scheme/form and one for VQF:
- ns/sample of the C batch loop (CBackend.run: one sepahrs_update_batch call through ctypes
  over the whole recording, double precision, built by pip with -O2), best of --repeat runs;
  VQF's `vqf.VQF(dt).updateBatch(gyr, acc, mag)` in the same process on the same data;
- us/sample of the Python backend's per-sample `Estimator.update` (2000 samples);
- instructions per update from `valgrind --tool=callgrind` (when valgrind is installed): the
  drivers bench/speed_driver.c (sepahrs, double, gcc -O2, linked with runtime/c/sepahrs.c and
  the generated filter and paper kernels) and bench/vqf_driver.cpp (VQF's C++ from the installed
  `vqf` package's sources) run N and 2N updates on the synthetic samples of bench/speed_samples.h;
  the difference of the two counts over N cancels start-up. Columns: the full sepahrs_update
  with the defaults and a constant dt at the samples' 100 Hz (corrections every 0.1 s: every 11th
  sample, as ten steps of 0.01 s add up to just under 0.1 s) and at BROAD's 285.7 Hz (the same
  samples with dt = 0.0035 s: every 29th sample), with a dt that changes every sample (the
  tunings are recomputed), with corrections on every sample (correction_period = 0), the
  prediction kernel sepahrs_filter_predict_<form> alone, the correction kernel
  sepahrs_filter_correct_<form>_<scheme> alone (its tuning for the runtime's 0.1 s interval), and
  the paper's fused update kernel (sepahrs_update_<form>_<scheme>) alone.
Data for the timings: a BROAD trial (default 32_disturbed_attached_magnet_1cm in
../shared/data/broad beside the repo), else a simulated 10 min recording (tools/simulate.py).
Without the `vqf` package the VQF cells read n/a.
"""
import argparse
import functools
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from sepahrs.runtime.params import ATTITUDES, SCHEMES, SCHEMES_OF_FORM, checked_params

ROOT = Path(__file__).resolve().parents[1]
BENCH = ROOT / "bench"
GENERATED_C, RUNTIME_C = ROOT / "generated" / "c", ROOT / "runtime" / "c"
DRIVER_SOURCES = (BENCH / "speed_driver.c", RUNTIME_C / "sepahrs.c", GENERATED_C / "sepahrs_filter_double.c",
                  GENERATED_C / "sepahrs_paper_double.c")
DEFAULT_TRIAL = ROOT / ".." / "shared" / "data" / "broad" / "32_disturbed_attached_magnet_1cm.mat"
RUNS = tuple((attitude, scheme) for attitude in ATTITUDES for scheme in SCHEMES_OF_FORM[attitude])
COUNTED_UPDATES = 20_000  # N of the callgrind runs (N and 2N)
PYTHON_SAMPLES = 2000
MODES = ("update", "jitter", "every_sample", "predict", "correct", "paper")  # bench/speed_driver.c
BROAD_DT = 0.0035  # s, the sample interval of the BROAD recordings (285.7 Hz)


def recording(trial):
    """(gyr, acc, mag, dt, description) of the BROAD trial if present, else of a simulated recording."""
    if trial.is_file():
        from sepahrs.tools.broad import load_trial
        t = load_trial(trial)
        return t.gyr, t.acc, t.mag, t.dt, f"BROAD {t.name} ({len(t.gyr)} samples at {t.rate:.1f} Hz)"
    from sepahrs.tools.simulate import MagnetPass, SimulationSettings, simulate
    r = simulate(SimulationSettings(duration=600.0, magnets=(MagnetPass(),)))
    return r.gyr, r.acc, r.mag, 1.0 / r.rate, f"simulated ({len(r.gyr)} samples at {r.rate:g} Hz; {trial} not found)"


def best_time(function, repeat):
    """Seconds of the fastest of `repeat` calls."""
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        function()
        times.append(time.perf_counter() - start)
    return min(times)


def sepahrs_batch_ns(attitude, scheme, data, repeat):
    """ns/sample of the C batch loop (sepahrs_update_batch) on the whole recording."""
    from sepahrs.runtime.c_backend import CBackend
    gyr, acc, mag, dt = data
    dts = np.full(len(gyr), dt)
    params = checked_params(scheme=scheme, attitude=attitude)
    seconds = best_time(lambda: CBackend(params).run(gyr, acc, mag, dts), repeat)
    return 1e9 * seconds / len(gyr)


@functools.cache
def installed_vqf():
    """The vqf package, or None (with a note) if it is not installed."""
    try:
        import vqf
    except ImportError:
        print("speed: vqf is not installed: no VQF figures", file=sys.stderr)
        return None
    return vqf


def vqf_batch_ns(data, repeat):
    """ns/sample of VQF's updateBatch on the whole recording, or None without vqf."""
    vqf = installed_vqf()
    if vqf is None:
        return None
    gyr, acc, mag, dt = data
    return 1e9 * best_time(lambda: vqf.VQF(dt).updateBatch(gyr, acc, mag), repeat) / len(gyr)


def python_update_us(attitude, scheme, data):
    """us/sample of Estimator(backend="python").update, one sample per call."""
    from sepahrs.runtime import Estimator
    gyr, acc, mag, dt = (x[:PYTHON_SAMPLES] if isinstance(x, np.ndarray) else x for x in data)
    est = Estimator(scheme=scheme, attitude=attitude, backend="python")
    start = time.perf_counter()
    for k in range(len(gyr)):
        est.update(gyr[k], acc[k], mag[k], dt=dt)
    return 1e6 * (time.perf_counter() - start) / len(gyr)


def compiled(build, name, command):
    """The executable `name` built in `build` by `command` (a list ending with its sources), or None."""
    executable = build / name
    result = subprocess.run(command + ["-o", str(executable)], capture_output=True, text=True)
    if result.returncode != 0:
        print(f"speed: building {name} failed:\n{result.stderr}", file=sys.stderr)
        return None
    return executable


def sample_flags(dt):
    """The compiler flag setting bench/speed_samples.h's dt, or none for its default (0.01 s)."""
    return [] if dt is None else [f"-DSPEED_DT={dt}"]


def sepahrs_driver(build, dt=None, correction_period=None):
    """bench/speed_driver.c built for samples of dt (None: 0.01 s) and a default correction_period (None: the
    library's), or None (with a note) if the build fails."""
    period_flags = [] if correction_period is None else [f"-DCORRECTION_PERIOD={correction_period!r}"]
    return compiled(build, f"speed_driver_{dt}_{correction_period}", [
        "cc", "-O2", "-std=c99", *sample_flags(dt), *period_flags, f"-I{RUNTIME_C}", f"-I{GENERATED_C}",
        f"-I{BENCH}", *map(str, DRIVER_SOURCES), "-lm"])


def driver_arguments(attitude, scheme):
    """bench/speed_driver.c's SCHEME and ATTITUDE arguments: the C enum values."""
    return [str(SCHEMES.index(scheme)), str(ATTITUDES.index(attitude))]


def vqf_driver(build, dt=None):
    """VQF's C++ from the installed vqf package's sources, or None (with a note) if unavailable."""
    vqf = installed_vqf()
    if vqf is None:
        return None
    sources = Path(vqf.__file__).parent / "cpp"
    compiler = shutil.which("c++") or shutil.which("g++")
    if not (sources / "vqf.cpp").is_file() or compiler is None:
        print(f"speed: no VQF C++ sources in {sources} or no C++ compiler: no VQF C++ count", file=sys.stderr)
        return None
    return compiled(build, f"vqf_driver_{dt}", [compiler, "-O2", *sample_flags(dt), f"-I{sources}", f"-I{BENCH}",
                                                str(BENCH / "vqf_driver.cpp"), str(sources / "vqf.cpp")])


def instructions(command, n):
    """Instructions executed by `command + [n]` under callgrind."""
    with tempfile.NamedTemporaryFile(suffix=".callgrind") as out:
        subprocess.run(["valgrind", "--tool=callgrind", f"--callgrind-out-file={out.name}"] + command[:1] + [str(n)]
                       + command[1:], check=True, capture_output=True, text=True)
        for line in Path(out.name).read_text().splitlines():
            if line.startswith(("summary:", "totals:")):
                return int(line.split()[1])
    raise RuntimeError(f"no instruction total in the callgrind output of {command}")


def per_update(command):
    """Instructions per update: (count(2N) - count(N)) / N."""
    return (instructions(command, 2 * COUNTED_UPDATES) - instructions(command, COUNTED_UPDATES)) / COUNTED_UPDATES


def counts(build):
    """{(attitude, scheme) or "vqf": {mode: instructions per update}}, or {} without valgrind."""
    if shutil.which("valgrind") is None:
        print("speed: valgrind not found: no instruction counts", file=sys.stderr)
        return {}
    result = {}
    driver, broad_rate = sepahrs_driver(build), sepahrs_driver(build, BROAD_DT)
    if driver is not None and broad_rate is not None:
        for attitude, scheme in RUNS:
            args = driver_arguments(attitude, scheme)
            print(f"speed: counting sepahrs {attitude}/{scheme}", file=sys.stderr)
            result[(attitude, scheme)] = {mode: per_update([str(driver)] + args + [mode]) for mode in MODES}
            result[(attitude, scheme)]["broad_rate"] = per_update([str(broad_rate)] + args + ["update"])
    vqf, vqf_broad_rate = vqf_driver(build), vqf_driver(build, BROAD_DT)
    if vqf is not None and vqf_broad_rate is not None:
        result["vqf"] = {"update": per_update([str(vqf)]), "broad_rate": per_update([str(vqf_broad_rate)])}
    return result


def cell(value, fmt):
    return "n/a" if value is None else format(value, fmt)


def table(timings, python_us, vqf_ns, counted):
    columns = ("update", "broad_rate") + MODES[1:]
    lines = ["| estimator | C batch ns/sample | Python update us/sample | instructions/update (defaults, 100 Hz) "
             "| instructions/update (defaults, 285.7 Hz as BROAD) | instructions/update (dt changing) "
             "| instructions/update (corrections on every sample) "
             "| prediction kernel alone | correction kernel alone | paper's fused update alone |",
             "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for run in RUNS:
        c = counted.get(run, {})
        lines.append(f"| sepahrs {run[0]}/{run[1]} | {timings[run]:.0f} | {python_us[run]:.0f} | "
                     + " | ".join(cell(c.get(column), ',.0f') for column in columns) + " |")
    vqf = counted.get("vqf", {})
    lines.append(f"| VQF 2.1 (full, C++) | {cell(vqf_ns, '.0f')} (updateBatch) | - "
                 f"| {cell(vqf.get('update'), ',.0f')} | {cell(vqf.get('broad_rate'), ',.0f')} | - | - | - | - | - |")
    return "\n".join(lines)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trial", type=Path, default=DEFAULT_TRIAL, help="BROAD .mat file timed on")
    parser.add_argument("--repeat", type=int, default=5, help="timed runs per estimator; the best is kept")
    parser.add_argument("--no-callgrind", action="store_true", help="skip the instruction counts")
    args = parser.parse_args(argv)
    gyr, acc, mag, dt, description = recording(args.trial)
    data = (gyr, acc, mag, dt)
    timings = {run: sepahrs_batch_ns(*run, data, args.repeat) for run in RUNS}
    vqf_ns = vqf_batch_ns(data, args.repeat)
    python_us = {run: python_update_us(*run, data) for run in RUNS}
    with tempfile.TemporaryDirectory() as build:
        counted = {} if args.no_callgrind else counts(Path(build))
    print(f"Data: {description}; C batch and VQF: best of {args.repeat}; instructions: callgrind, "
          f"(count(2N) - count(N)) / N with N = {COUNTED_UPDATES}, double, -O2.\n")
    print(table(timings, python_us, vqf_ns, counted))
    return 0


if __name__ == "__main__":
    sys.exit(main())
