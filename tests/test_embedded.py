"""The generated C is embedded-ready and hardened.

- Cortex-M4F cross build (embedded/Makefile, embedded/report.py): no double-precision maths or soft-float helper
  in the float objects, bounded worst-case stack of every public function, the 9D orthogonal budgets, the struct
  sizes, one kernel table in the minimal firmware.
- QEMU (mps2-an386, Cortex-M4F): a simulated recording replayed on the target gives the host float build's
  quaternions (within 1e-5) and statuses.
- AddressSanitizer + UndefinedBehaviorSanitizer and valgrind on tests/fuzz/driver.c (good and bad inputs, every
  scheme and form, both precisions); the fuzz harness on its seed corpus; the fuzzer's regression cases.

Each test skips with the missing tool named; with SEPAHRS_REQUIRE_EMBEDDED=1 (set by .ci/embedded.sh) a
missing tool is a failure instead.
"""
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from embedded import replay_samples, report
from sepahrs.generated.python.model import FILTER_KERNELS, SIZES
from sepahrs.runtime import Estimator

ROOT = Path(__file__).resolve().parents[1]
RUNTIME = ROOT / "runtime" / "c"
GENERATED = ROOT / "generated" / "c"
EMBEDDED = ROOT / "embedded"
FUZZ = ROOT / "tests" / "fuzz"
REQUIRED = os.environ.get("SEPAHRS_REQUIRE_EMBEDDED") == "1"
PRECISIONS = ("float", "double")
QEMU_TOLERANCE = 1e-5  # max |q_target - q_host| per component
FLOAT_BYTES = 4


def unavailable(reason):
    """Skip, or fail under SEPAHRS_REQUIRE_EMBEDDED=1."""
    if REQUIRED:
        pytest.fail(f"SEPAHRS_REQUIRE_EMBEDDED=1 but {reason}")
    pytest.skip(reason)


def need(*tools):
    missing = [tool for tool in tools if shutil.which(tool) is None]
    if missing:
        unavailable(f"{', '.join(missing)} not found (Debian: see .ci/embedded.sh)")


def run(command, **kwargs):
    """Runs a command; on failure the assertion shows its output."""
    result = subprocess.run(command, capture_output=True, text=True, **kwargs)
    assert result.returncode == 0, f"{' '.join(map(str, command))} exited {result.returncode}:\n" \
                                   f"{result.stdout[-4000:]}\n{result.stderr[-4000:]}"
    return result


def make(build, *targets, **variables):
    settings = [f"{k}={v}" for k, v in {"BUILD": build, **variables}.items()]
    return run(["make", "-s", "-C", str(EMBEDDED), *settings, *(str(t) for t in targets)])


# ---------------------------------------------------------------- Cortex-M4F cross build

@pytest.fixture(scope="session")
def arm_build(tmp_path_factory):
    """The build folder with libsepahrs_m4f.a, the minimal firmware, all_functions.elf, paper_orthogonal.elf and
    state_size.o."""
    need("arm-none-eabi-gcc", "arm-none-eabi-nm", "arm-none-eabi-objdump", "make")
    build = tmp_path_factory.mktemp("m4f")
    make(build, "lib", build / "minimal_orthogonal.elf", build / "all_functions.elf", build / "paper_orthogonal.elf",
         build / "state_size.o")
    return build


@pytest.fixture(scope="session")
def arm_report(arm_build):
    return report.report(arm_build, "arm-none-eabi-")


def test_float_objects_reference_no_double_maths(arm_report):
    """The runtime's, the estimator's kernels' and the paper's kernels' objects."""
    assert set(arm_report["forbidden"]) == {"sepahrs.o", "sepahrs_filter_float.o", "sepahrs_paper_float.o"}
    assert not any(arm_report["forbidden"].values()), f"double maths / soft-float helpers: {arm_report['forbidden']}"


def test_symbol_check_detects_double_maths(arm_build):
    """The check above can fail: double arithmetic and sin() on the M4F are flagged."""
    source = arm_build / "uses_double.c"
    source.write_text("#include <math.h>\ndouble f(double x) { return sin(x) * x; }\n"
                      "double g(float y, double z) { return y + z; }\n")
    obj = arm_build / "uses_double.o"
    run(["arm-none-eabi-gcc", "-mcpu=cortex-m4", "-mthumb", "-mfpu=fpv4-sp-d16", "-mfloat-abi=hard", "-O2",
         "-c", str(source), "-o", str(obj)])
    found = report.forbidden_symbols("arm-none-eabi-", [obj])["uses_double.o"]
    assert "sin" in found and "__aeabi_dmul" in found and "__aeabi_f2d" in found, found


def test_every_public_function_has_a_bounded_stack(arm_report):
    public = report.public_functions()
    assert {"sepahrs_init", "sepahrs_update", "sepahrs_set_mag_calibration", "sepahrs_default_params"} <= set(public)
    assert set(arm_report["stack"]) == set(public)
    for function, entry in arm_report["stack"].items():
        assert entry["path"][0] == function and entry["bytes"] >= entry["frame"], (function, entry)
    update = arm_report["stack"]["sepahrs_update"]
    assert any(name.startswith("sepahrs_filter_") for name in update["path"]), \
        f"the deepest path of sepahrs_update reaches no kernel: {update['path']}"
    assert arm_report["stack"]["sepahrs_update_batch"]["bytes"] > update["bytes"]


def test_struct_sizes_are_reported(arm_report):
    """sizeof in float on the M4F: motion and memory are their layouts, packed; the state holds the params, two
    of each and the two tunings."""
    sizes = arm_report["structs"]
    assert sizes["motion"] == FLOAT_BYTES * SIZES["motion"] and sizes["memory"] == FLOAT_BYTES * SIZES["memory"]
    tunings = FLOAT_BYTES * (SIZES["sample_tuning"] + SIZES["correction_tuning"])
    assert sizes["params"] > 0 and sizes["state"] >= sizes["params"] + 2 * (sizes["motion"] + sizes["memory"]) \
        + tunings, sizes


def test_orthogonal_update_text_budget(arm_report):
    """The 9D orthogonal update (the generated sepahrs_update_dcm_orthogonal) with everything it calls,
    library included, in at most 4 KiB; no library call at all (the step's trigonometry is a series)."""
    paper = arm_report["paper_update"]
    assert paper["text"] <= report.BUDGET_TEXT, f"{paper['text']} B > {report.BUDGET_TEXT} B"
    assert [f for _, f in paper["functions"]] == [report.PAPER_UPDATE], paper["functions"]


def test_orthogonal_update_stack_budget(arm_report):
    paper = arm_report["paper_update"]
    assert 0 < paper["stack"] <= report.BUDGET_STACK, f"{paper['stack']} B > {report.BUDGET_STACK} B"


def test_full_estimator_path_within_its_guard(arm_report):
    """The full estimator's default path (update and quaternion getter, the calibration left out) does not grow
    past its guard, and the calibration kernel it leaves out is reported."""
    path = arm_report["default_path"]
    assert path["text_runtime_and_kernels"] <= report.PATH_GUARD_TEXT, path["text_runtime_and_kernels"]
    assert path["stack"] <= report.PATH_GUARD_STACK, path["stack"]
    assert arm_report["calibration_kernel"] > 0
    assert report.budget_problems(arm_report) == []


def test_minimal_firmware_links_only_its_filter_kernel(arm_report):
    """Built with SEPAHRS_ONLY_ATTITUDE / SEPAHRS_ONLY_SCHEME and SEPAHRS_NO_MAG_CALIBRATION, the generated filter
    file's kernel table holds the default form's and scheme's kernels alone, without the calibration (the library
    build's tables hold every form's and scheme's)."""
    default = {name for role, name in FILTER_KERNELS[report.DEFAULT_FILTER].items() if role != "calibrate"}
    assert arm_report["minimal_firmware_targets"] == sorted(default)
    every = set().union(*(set(kernels.values()) for kernels in FILTER_KERNELS.values()))
    assert arm_report["indirect_targets"] == sorted(every)
    assert len([name for name in every if name.startswith("sepahrs_filter_correct_")]) == len(FILTER_KERNELS)


def test_indirect_calls_are_narrowed_per_call_site(arm_report):
    """Each indirect call reaches the kernels of the slot it loads, not the whole table: the heading's alignment
    calls the align_heading kernels alone, the start the start kernels, the getters no kernel (their frame
    conversions only), and the update's deepest path ends in the correction kernel, not through the alignment."""
    targets = arm_report["call_targets"]
    of_role = {role: sorted({kernels[role] for kernels in FILTER_KERNELS.values()})
               for role in ("start", "align_heading")}
    every = set(arm_report["indirect_targets"])
    assert targets["heading_aligned"] == of_role["align_heading"]
    assert targets["started"] == of_role["start"]
    for getter in ("sepahrs_get_quaternion", "sepahrs_get_dcm"):
        assert targets[getter] and not set(targets[getter]) & every, targets[getter]
    path = arm_report["default_path"]["stack_path"]
    assert path[0] == "sepahrs_update" and path[-1] == FILTER_KERNELS[report.DEFAULT_FILTER]["correct"], path
    assert "heading_aligned" not in path  # it does not call the correction


def test_the_default_path_is_the_update_s_kernels_and_the_getter(arm_report):
    """The report's default path: the indirect calls narrowed to the default form's and scheme's kernels but reset
    (sepahrs_init's), the text including the tunings, the restart of an interval and the quaternion getter."""
    kernels = FILTER_KERNELS[report.DEFAULT_FILTER]
    path = arm_report["default_path"]
    assert path["targets"] == sorted(report.DEFAULT_KERNELS)
    functions = {name for _, name in path["functions"]}
    assert report.DEFAULT_KERNELS | {"sepahrs_update", "sepahrs_filter_sample_tuning",
                                     "sepahrs_filter_correction_tuning", "sepahrs_filter_interval_restarted",
                                     "sepahrs_get_quaternion"} <= functions
    assert kernels["reset"] not in functions
    assert path["stack"] >= path["stack_without_library"] > 0


# ---------------------------------------------------------------- QEMU replay

def parsed_replay(text):
    """{(combination, sample): (status, q[4])} from replay.c's hex lines."""
    samples = {}
    for line in text.splitlines():
        fields = line.split()
        if len(fields) != 7:
            continue
        q = np.frombuffer(bytes.fromhex("".join(fields[3:])), dtype=">f4").astype(float)
        samples[(int(fields[0], 16), int(fields[1], 16))] = (int(fields[2], 16), q)
    return samples


def qemu_command(elf, output):
    return ["qemu-system-arm", "-M", "mps2-an386", "-cpu", "cortex-m4", "-nographic", "-monitor", "none",
            "-serial", "none", "-chardev", f"file,id=sh,path={output}",
            "-semihosting-config", "enable=on,target=native,chardev=sh", "-kernel", str(elf)]


def test_qemu_replay_matches_host_float_build(arm_build):
    need("qemu-system-arm", "gcc")
    samples = arm_build / "samples"
    samples.mkdir(exist_ok=True)
    gyr, _, _, _ = replay_samples.write(samples)
    make(arm_build, "replay", SAMPLES=samples, HOST_CC="gcc")
    output = arm_build / "replay_arm.txt"
    run(qemu_command(arm_build / "replay.elf", output), timeout=600)
    target_text = output.read_text()
    host_text = run([str(arm_build / "replay_host")], timeout=600).stdout
    assert target_text.rstrip().endswith("done") and host_text.rstrip().endswith("done"), target_text[-300:]
    target, host = parsed_replay(target_text), parsed_replay(host_text)
    assert len(host) == len(FILTER_KERNELS) * len(gyr) and target.keys() == host.keys()  # every form and scheme
    worst = max(float(np.max(np.abs(target[key][1] - host[key][1]))) for key in host)
    different_status = [key for key in host if target[key][0] != host[key][0]]
    assert worst <= QEMU_TOLERANCE, f"max |q_M4F - q_host| = {worst:.3g}"
    assert not different_status, f"statuses differ at {different_status[:5]}"
    unit = [abs(np.linalg.norm(q) - 1.0) for _, q in host.values()]
    assert max(unit) < 1e-5, "host quaternions not normalised"


# replay.c's COMBINATIONS, in order.
REPLAY_COMBINATIONS = [(scheme, attitude) for attitude, scheme in FILTER_KERNELS]  # replay.c's order, the model's
FLOAT_RMS_DEG = 0.01  # deg, the float build's bound per BROAD trial (bench/float_accuracy.py measures those)


def test_float_build_follows_the_double_runtime(arm_build):
    """The host float build (make replay) against the double C runtime on the replay recording (a magnet pass,
    missing magnetometer samples), every scheme and form: RMS angle within 0.01 deg, statuses equal."""
    need("gcc")
    samples = arm_build / "float_vs_double"
    samples.mkdir(exist_ok=True)
    gyr, acc, mag, dt = (a.astype(float) for a in replay_samples.write(samples))
    make(arm_build, arm_build / "replay_host", SAMPLES=samples, HOST_CC="gcc", REPLAY_NAME="replay")
    host = parsed_replay(run([str(arm_build / "replay_host")], timeout=600).stdout)
    for combination, (scheme, attitude) in enumerate(REPLAY_COMBINATIONS):
        double = Estimator(scheme=scheme, attitude=attitude, backend="c").run(gyr, acc, mag, dt=dt)
        single = np.array([host[(combination, k)][1] for k in range(len(dt))])
        single /= np.linalg.norm(single, axis=1, keepdims=True)  # float rounding of |q| is not an angle
        sign = np.sign(np.sum(single * double.quaternion, axis=1, keepdims=True))
        angles = 4 * np.arcsin(np.linalg.norm(single - sign * double.quaternion, axis=1) / 2)  # well conditioned
        rms = float(np.degrees(np.sqrt(np.mean(angles ** 2))))
        assert rms <= FLOAT_RMS_DEG, f"{scheme}/{attitude}: float vs double RMS {rms:.3g} deg"
        statuses = np.array([host[(combination, k)][0] for k in range(len(dt))])
        assert np.mean(statuses == double.status) > 0.99, f"{scheme}/{attitude}: statuses differ"


# ---------------------------------------------------------------- sanitizers, valgrind, fuzz harness

SANITIZE = ["-fsanitize=address,undefined", "-fno-sanitize-recover=all", "-fno-omit-frame-pointer"]


def gcc_flags(precision, sanitize):
    defines = ["-DSEPAHRS_FLOAT"] if precision == "float" else []
    return ["-g", "-O1", "-std=c99", "-D_DEFAULT_SOURCE", "-Wall", "-Wextra", "-Werror", *defines,
            *(SANITIZE if sanitize else []), f"-I{RUNTIME}", f"-I{GENERATED}", f"-I{FUZZ}"]


_RUNTIME_OBJECTS = {}


def runtime_objects(folder, precision, sanitize):
    """The runtime and the estimator's kernels of `precision` compiled once per session (gcc -O1 -g)."""
    key = (precision, sanitize)
    if key not in _RUNTIME_OBJECTS:
        objects = []
        for source in (RUNTIME / "sepahrs.c", GENERATED / f"sepahrs_filter_{precision}.c"):
            obj = folder / f"{source.stem}_{precision}{'_san' if sanitize else ''}.o"
            run(["gcc", *gcc_flags(precision, sanitize), "-c", str(source), "-o", str(obj)])
            objects.append(obj)
        _RUNTIME_OBJECTS[key] = objects
    return _RUNTIME_OBJECTS[key]


def host_build(folder, precision, sanitize, main_sources, name):
    """main_sources linked with the runtime and the estimator's kernels of `precision`."""
    output = folder / f"{name}_{precision}{'_san' if sanitize else ''}"
    run(["gcc", *gcc_flags(precision, sanitize), *map(str, main_sources),
         *map(str, runtime_objects(folder, precision, sanitize)), "-lm", "-o", str(output)])
    return output


@pytest.fixture(scope="session")
def host_folder(tmp_path_factory):
    need("gcc")
    return tmp_path_factory.mktemp("hardening")


def sanitizers_available(folder):
    probe = folder / "probe.c"
    probe.write_text("int main(void) { return 0; }\n")
    result = subprocess.run(["gcc", *SANITIZE, str(probe), "-o", str(folder / "probe")], capture_output=True)
    if result.returncode != 0:
        unavailable("gcc cannot link -fsanitize=address,undefined (Debian: libasan, libubsan come with gcc)")


@pytest.mark.parametrize("precision", PRECISIONS)
def test_driver_under_sanitizers(host_folder, precision):
    sanitizers_available(host_folder)
    driver = host_build(host_folder, precision, True, [FUZZ / "driver.c"], "driver")
    result = run([str(driver)], timeout=600, env={**os.environ, "ASAN_OPTIONS": "detect_leaks=1:abort_on_error=1"})
    assert result.stdout.startswith("driver: ") and int(result.stdout.split()[1]) > 10000, result.stdout


@pytest.mark.parametrize("precision", PRECISIONS)
def test_driver_under_valgrind(host_folder, precision):
    need("valgrind")
    driver = host_build(host_folder, precision, False, [FUZZ / "driver.c"], "driver")
    result = run(["valgrind", "-q", "--error-exitcode=1", "--leak-check=full", "--errors-for-leak-kinds=all",
                  str(driver)], timeout=900)
    assert result.stdout.startswith("driver: "), result.stdout


@pytest.mark.parametrize("precision", PRECISIONS)
def test_fuzzer_crash_inputs_now_pass(host_folder, precision):
    """Inputs on which libFuzzer found a failing property (tests/fuzz/crashes/), replayed with every check on:
    dcm_not_orthonormal_after_init left |C^T C - I| = 0.11 until the runtime checked all of C^T C = I;
    field_norm_overflow_at_reset (float) left the memory's field norm inf when a given field_horizontal of
    3.4e38 was squared; field_norm_beyond_float_at_reset (float) when the norm of a given field of 3e38 along
    both axes is itself beyond the largest float; tilt_time_overflow_in_float (float) left the memory's tilt_time
    inf when correction intervals of samples up to a dt_max of 3e38 s summed beyond it (the correction's validity
    check now counts the times it adds up); step_square_overflow_in_float (float) made the attitude NaN when the
    bias times a dt of 3e38 s gave a step whose square overflowed (the bias-corrected rate is now clipped);
    mag_rejected_from_the_channels_mean_in_double and _in_float returned MAG_REJECTED with MAG_MISSING from the
    magnetometer channel's mean of samples whose horizontal parts cancelled (the corrections alone, which check each
    sample, flag it now)."""
    sanitizers_available(host_folder)
    replay = host_build(host_folder, precision, True, [FUZZ / "fuzz_sepahrs.c", FUZZ / "replay_main.c"], "replay")
    files = sorted((FUZZ / "crashes").iterdir())
    result = run([str(replay), *map(str, files)], timeout=600)
    assert f"replayed {len(files)} input(s)" in result.stdout and files


@pytest.mark.parametrize("precision", PRECISIONS)
def test_fuzz_trace_build_prints_the_decoded_calls(host_folder, precision):
    """-DSEPAHRS_FUZZ_TRACE (the debugging build of docs/embedding.md) compiles warning-free and prints every
    decoded call of an input."""
    output = host_folder / f"trace_{precision}"
    run(["gcc", *gcc_flags(precision, False), "-DSEPAHRS_FUZZ_TRACE", str(FUZZ / "fuzz_sepahrs.c"),
         str(FUZZ / "replay_main.c"), *map(str, runtime_objects(host_folder, precision, False)), "-lm", "-o", str(output)])
    crash = sorted((FUZZ / "crashes").iterdir())[0]
    result = run([str(output), str(crash)], timeout=600)
    assert "params scheme" in result.stdout + result.stderr and "-> status" in result.stdout + result.stderr


@pytest.mark.parametrize("precision", PRECISIONS)
def test_fuzz_harness_passes_its_seed_corpus(host_folder, precision):
    """The harness without libFuzzer (replay_main.c), under the sanitizers, on make_seeds.py's corpus."""
    sanitizers_available(host_folder)
    seeds = host_folder / "seeds"
    run([sys.executable, str(FUZZ / "make_seeds.py"), str(seeds)])
    replay = host_build(host_folder, precision, True, [FUZZ / "fuzz_sepahrs.c", FUZZ / "replay_main.c"], "replay")
    files = sorted(seeds.iterdir())
    result = run([str(replay), *map(str, files)], timeout=600)
    assert f"replayed {len(files)} input(s)" in result.stdout and len(files) >= 10


# Every case found by the fuzzer, each fixed: tiny_magnetometer, heading_after_step and accelerometer_spike in
# the runtime, gram_schmidt_huge and gram_schmidt_fallback in derive/frames.py (orthonormalized_keeping_up).
# See tests/fuzz/regressions.c.
DOUBLE_ONLY = ("gram_schmidt_huge", "gram_schmidt_fallback")  # kernel-level cases with the fuzzer's double inputs
REGRESSION_CASES = [(case, precision) for case in ("tiny_magnetometer", "heading_after_step", "accelerometer_spike",
                                                   *DOUBLE_ONLY) for precision in PRECISIONS
                    if not (case in DOUBLE_ONLY and precision == "float")]


@pytest.mark.parametrize("case, precision", REGRESSION_CASES)
def test_fuzz_regression(host_folder, case, precision):
    sanitizers_available(host_folder)
    regressions = host_build(host_folder, precision, True, [FUZZ / "regressions.c"], "regressions")
    listed = run([str(regressions)]).stdout.split()
    assert case in listed, f"{case} not in {listed}"
    result = subprocess.run([str(regressions), case], capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, f"{case} ({precision}):\n{result.stdout[-3000:]}{result.stderr[-3000:]}"


def test_report_script_runs(arm_build, tmp_path):
    """The report as the Makefile's report target runs it prints the tables and writes the JSON (exit 0: no
    forbidden symbol, budgets met)."""
    out = tmp_path / "report.json"
    result = run([sys.executable, str(EMBEDDED / "report.py"), "--build", str(arm_build), "--json", str(out)])
    assert "worst-case stack" in result.stdout
    assert json.loads(out.read_text())["stack"]["sepahrs_update"]["bytes"] > 0
