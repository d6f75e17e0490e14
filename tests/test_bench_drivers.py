"""The benches' C drivers build warning-free and count what they say they count.

- bench/speed_driver.c: with_6d=1 leaves the 9D state's output as it is without it (the 6D state runs beside it),
  with_6d=own reads the state's own 6D quaternion where the form keeps one, preset=paper_mode runs another
  filter, an unknown preset is a usage error;
- bench/classic_driver.c: Madgwick's and Mahony's filters keep a unit quaternion, settle at rest on the up the
  accelerometer reads, and an unknown filter is a usage error (bench/tradeoff.py checks them against the ahrs
  package on BROAD).
"""
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from sepahrs.runtime import Status
from sepahrs.tools.simulate import SimulationSettings, simulate

ROOT = Path(__file__).resolve().parents[1]
BENCH = ROOT / "bench"
STRICT = ["-O2", "-std=c99", "-pedantic", "-Wall", "-Wextra", "-Werror"]


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    """{driver: executable}, and the samples file of a simulated minute at 100 Hz."""
    if shutil.which("gcc") is None:
        pytest.skip("no gcc")
    folder = tmp_path_factory.mktemp("bench_drivers")
    runtime, generated = ROOT / "runtime" / "c", ROOT / "generated" / "c"
    sources = {"speed": [f"-I{runtime}", f"-I{generated}", str(BENCH / "speed_driver.c"), str(runtime / "sepahrs.c"),
                         str(generated / "sepahrs_filter_double.c")],
               "classic": ["-Wdouble-promotion", "-Wfloat-conversion", str(BENCH / "classic_driver.c")]}
    drivers = {}
    for name, arguments in sources.items():
        drivers[name] = folder / name
        subprocess.run(["gcc", *STRICT, f"-I{BENCH}", *arguments, "-lm", "-o", str(drivers[name])], check=True)
    r = simulate(SimulationSettings(duration=60.0))
    samples = folder / "samples.f64"
    np.hstack([r.gyr, r.acc, r.mag]).astype(np.float64).tofile(samples)
    return drivers, samples, 1.0 / r.rate


def output(driver, samples, dt, n, *options, check=True):
    result = subprocess.run([str(driver), str(n), str(samples), repr(dt), "quaternion", *options],
                            capture_output=True, text=True, check=check)
    return result if not check else result.stdout.split()


def test_the_6d_state_beside_leaves_the_9d_output_as_it_is(built):
    drivers, samples, dt = built
    alone, beside = (output(drivers["speed"], samples, dt, 3000, *options) for options in ([], ["with_6d=1"]))
    assert alone == beside
    assert alone[-1] == "0"  # the status flags of every update: none


def test_the_own_6d_read_needs_the_heading_offset_form(built):
    """with_6d=own reads sepahrs_get_quaternion_6d beside the 9D quaternion: no flag in the heading-offset form (the
    9D output as without it), SEPAHRS_ERROR_PARAMS in the DCM form, which keeps no 6D attitude."""
    drivers, samples, dt = built
    alone, own = (output(drivers["speed"], samples, dt, 3000, *options) for options in ([], ["with_6d=own"]))
    assert alone == own and own[-1] == "0"  # the default form, the heading offset's
    dcm = "attitude=0"  # SEPAHRS_ATTITUDE_DCM
    assert int(output(drivers["speed"], samples, dt, 10, dcm, "with_6d=own")[-1]) & int(Status.ERROR_PARAMS)


def test_the_paper_preset_runs_another_filter_and_an_unknown_preset_is_refused(built):
    drivers, samples, dt = built
    assert output(drivers["speed"], samples, dt, 3000)[:4] != output(drivers["speed"], samples, dt, 3000,
                                                                     "preset=paper_mode")[:4]
    refused = output(drivers["speed"], samples, dt, 10, "preset=vqf", check=False)
    assert refused.returncode == 2 and "usage" in refused.stderr


def up_in_body(q):
    """The earth's z axis in body axes of a body -> earth quaternion [w x y z] (both filters' earth z is up)."""
    w, x, y, z = q
    return np.array([2 * (x * z - w * y), 2 * (w * x + y * z), 1 - 2 * (x * x + y * y)])


@pytest.mark.parametrize("name", ["madgwick", "mahony"])
def test_the_classic_filters_keep_a_unit_quaternion_and_settle_on_gravity(built, name, tmp_path):
    drivers, samples, dt = built
    q = np.array(output(drivers["classic"], samples, dt, 6000, f"filter={name}"), dtype=float)
    assert abs(np.linalg.norm(q) - 1) < 1e-5
    still = tmp_path / "still.f64"  # at rest, tilted, a small gyro bias (a zero rate is no update for either)
    acc = np.array([0.5, -0.3, 9.79])
    np.array([[0.001, -0.002, 0.0005, *acc, 20.0, 5.0, -40.0]]).tofile(still)
    settled = [np.array(output(drivers["classic"], still, 0.01, n, f"filter={name}"), dtype=float)
               for n in (20000, 21000)]
    assert np.abs(settled[0] - settled[1]).max() < 1e-3  # converged: 10 s apart
    angle = np.degrees(np.arccos(np.clip(up_in_body(settled[1]) @ acc / np.linalg.norm(acc), -1, 1)))
    assert angle < 0.5


def test_an_unknown_classic_filter_is_refused(built):
    drivers, samples, dt = built
    refused = output(drivers["classic"], samples, dt, 10, "filter=kalman", check=False)
    assert refused.returncode == 2 and "usage" in refused.stderr
