"""The runtime estimator: C and Python backends agree, the attitude stays valid, alignment by (8)-(9)
is exact, the separated schemes keep the tilt out of the magnetometer's reach, and the C code builds."""
import functools
import math
import shutil
import subprocess
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from sepahrs.generated.python import sepahrs_kernels as K
from sepahrs.runtime import Estimator, Status, c_backend
from sepahrs.runtime.estimator import dcms_from_quaternions, eulers_from_dcms
from sepahrs.runtime.params import ATTITUDES, SCHEMES, Params

ROOT = Path(__file__).resolve().parents[1]
RUNTIME_C = ROOT / "runtime" / "c"
GENERATED_C = ROOT / "generated" / "c"
COMBINATIONS = [("unseparated", "dcm"), ("columns", "dcm"), ("orthogonal", "dcm"),
                ("unseparated", "quaternion"), ("orthogonal", "quaternion")]
SEPARATED = [("columns", "dcm"), ("orthogonal", "dcm"), ("orthogonal", "quaternion")]
BACKENDS = ["c", "python"]
G, H, Z = 9.81, 19.0, -47.0


# ---------------------------------------------------------------- a synthetic recording with known truth

def skew(v):
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def rotation_step(phi):
    """exp(-[phi x]) by Rodrigues: the exact DCM step (3) for a rate held over the interval."""
    angle = np.linalg.norm(phi)
    S = -skew(phi)
    if angle < 1e-8:
        return np.eye(3) + S + 0.5 * S @ S
    return np.eye(3) + math.sin(angle) / angle * S + (1 - math.cos(angle)) / angle**2 * (S @ S)


def dcm_from_euler(heading, pitch, roll):
    return np.asarray(K.sepahrs_dcm_from_euler([heading, pitch, roll]))


@functools.lru_cache(maxsize=None)
def recording(n, disturbed=False, seed=0):
    """n samples at ~100 Hz (jittered dt) of a smooth random rotation, integrated exactly.

    acc = g c3 + noise, doubled for 20 samples every 2000 samples (rejected: |a| = 2 g);
    mag = C ([0 H Z] + d) + noise with every 97th row missing (NaN); d = a 30 uT disturbance
    between 20 s and 40 s if `disturbed`."""
    rng = np.random.default_rng(seed)
    dt = 0.01 * (1 + 0.1 * rng.uniform(-1, 1, n))
    t = np.cumsum(dt)
    frequency, phase = rng.uniform(0.05, 0.5, (3, 4)), rng.uniform(0, 2 * np.pi, (3, 4))
    rate = 0.3 * np.sin(2 * np.pi * frequency * t[:, None, None] + phase).sum(axis=-1)
    dcm = np.empty((n, 3, 3))
    dcm[0] = dcm_from_euler(0.4, 0.2, -0.3)
    for k in range(1, n):
        dcm[k] = rotation_step(rate[k] * dt[k]) @ dcm[k - 1]
    acc = G * dcm[:, :, 2] + rng.normal(0, 0.02, (n, 3))
    for start in range(1000, n, 2000):
        acc[start:start + 20] *= 2.0
    field_n = np.tile([0.0, H, Z], (n, 1))
    if disturbed:
        field_n[(t > 20) & (t < 40)] += [30.0, 15.0, 24.0]
    mag = np.einsum("nij,nj->ni", dcm, field_n) + rng.normal(0, 0.3, (n, 3))
    mag[::97] = np.nan
    gyr = rate + rng.normal(0, 0.002, (n, 3))
    return SimpleNamespace(t=t, dt=dt, gyr=gyr, acc=acc, mag=mag, dcm=dcm)


def rotation_angles(dcm_a, dcm_b):
    """(N,) rad, angle of the rotation between each pair of DCMs."""
    trace = np.einsum("nij,nij->n", dcm_a, dcm_b)
    return np.arccos(np.clip((trace - 1) / 2, -1, 1))


def orthonormality_error(C):
    return float(np.max(np.abs(C.T @ C - np.eye(3))))


def run(backend, scheme, attitude, data, mag=True, **kw):
    est = Estimator(scheme=scheme, attitude=attitude, backend=backend, **kw)
    return est.run(data.gyr, data.acc, data.mag if mag else None, dt=data.dt)


# ---------------------------------------------------------------- backends agree

@pytest.mark.parametrize("scheme,attitude", COMBINATIONS)
def test_backends_agree_over_1e5_samples(scheme, attitude):
    data = recording(100_000, disturbed=True)
    c, py = run("c", scheme, attitude, data), run("python", scheme, attitude, data)
    np.testing.assert_array_equal(c.status, py.status)
    assert np.max(np.abs(c.quaternion - py.quaternion)) <= 1e-12
    # every path was taken: 9D, 6D (missing mag), prediction (acc bursts)
    assert np.any(c.status == Status.OK)
    assert np.any(c.status & Status.MAG_MISSING) and np.any(c.status & Status.ACC_REJECTED)


@pytest.mark.parametrize("backend", BACKENDS)
def test_update_per_sample_equals_run(backend):
    data = recording(3000)
    est = Estimator(backend=backend)
    statuses = [est.update(data.gyr[k], data.acc[k], data.mag[k], dt=data.dt[k]) for k in range(3000)]
    res = Estimator(backend=backend).run(data.gyr, data.acc, data.mag, dt=data.dt)
    np.testing.assert_array_equal(statuses, res.status)
    np.testing.assert_array_equal(est.quaternion, res.quaternion[-1])


@pytest.mark.parametrize("scheme,attitude", COMBINATIONS)
def test_estimate_tracks_the_truth(scheme, attitude):
    data = recording(6000)
    res = run("c", scheme, attitude, data)
    errors = np.degrees(rotation_angles(res.dcm, data.dcm))
    assert errors[1] < 3.0  # sample 0 lacks mag (tilt only); sample 1 aligns by (8)-(9)
    assert np.max(errors[500:]) < 2.0


# ---------------------------------------------------------------- the attitude stays valid

@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("scheme", SCHEMES)
def test_dcm_stays_orthonormal(backend, scheme):
    data = recording(10_000, disturbed=True)
    est = Estimator(scheme=scheme, attitude="dcm", backend=backend)
    for chunk in np.array_split(np.arange(10_000), 50):
        est.run(data.gyr[chunk], data.acc[chunk], data.mag[chunk], dt=data.dt[chunk])
        assert orthonormality_error(est.dcm) <= 1e-12
        assert np.linalg.det(est.dcm) == pytest.approx(1.0, abs=1e-12)


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("scheme", ["unseparated", "orthogonal"])
def test_quaternion_stays_unit(backend, scheme):
    res = run(backend, scheme, "quaternion", recording(10_000, disturbed=True))
    assert np.max(np.abs(np.linalg.norm(res.quaternion, axis=1) - 1)) <= 1e-12


# ---------------------------------------------------------------- alignment (8)-(9)

@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("attitude", ATTITUDES)
def test_alignment_reproduces_the_true_attitude(backend, attitude):
    rng = np.random.default_rng(1)
    for _ in range(20):
        C = dcm_from_euler(rng.uniform(-np.pi, np.pi), rng.uniform(-1.4, 1.4), rng.uniform(-np.pi, np.pi))
        est = Estimator(attitude=attitude, backend=backend)
        status = est.update(rng.normal(0, 1, 3), G * C[:, 2], C @ [0.0, H, Z], dt=0.01)
        assert status == Status.OK
        assert np.max(np.abs(est.dcm - C)) <= 1e-12
        assert est.field == pytest.approx((H, Z), abs=1e-12)


@pytest.mark.parametrize("backend", BACKENDS)
def test_given_field_is_kept(backend):
    C = dcm_from_euler(0.3, 0.2, 0.1)
    est = Estimator(field=(20.0, -40.0), backend=backend)
    est.update([0, 0, 0], G * C[:, 2], C @ [0.0, H, Z], dt=0.01)
    assert est.field == (20.0, -40.0)
    assert np.max(np.abs(est.dcm - C)) <= 1e-12  # the alignment uses the sample's own field


# ---------------------------------------------------------------- separation: tilt independent of the magnetometer

@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("scheme,attitude", SEPARATED)
def test_separated_9d_tilt_equals_6d_tilt(backend, scheme, attitude):
    data = recording(6000, disturbed=True)
    with_mag, without_mag = run(backend, scheme, attitude, data), run(backend, scheme, attitude, data, mag=False)
    assert np.all(without_mag.status & Status.MAG_MISSING)
    assert np.max(np.abs(with_mag.dcm[:, :, 2] - without_mag.dcm[:, :, 2])) <= 1e-12


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("attitude", ATTITUDES)
def test_unseparated_tilt_follows_the_disturbance(backend, attitude):
    data = recording(6000, disturbed=True)
    with_mag, without_mag = run(backend, "unseparated", attitude, data), run(backend, "unseparated", attitude, data,
                                                                             mag=False)
    assert np.max(np.abs(with_mag.dcm[:, :, 2] - without_mag.dcm[:, :, 2])) > 1e-2


# ---------------------------------------------------------------- gains

@pytest.mark.parametrize("backend", BACKENDS)
def test_gain_is_recomputed_when_dt_changes(backend):
    """One 6D step from C = I with gyr = 0: c3 <- normalised((1 - k) c3 + k a / g), k = 1 - exp(-dt / tau) (14)."""
    est = Estimator(tau_acc=2.0, backend=backend)
    est.update([0, 0, 0], [0, 0, G], None, dt=0.01)
    c3 = np.array([0.0, 0.0, 1.0])
    for dt, tilt in [(0.01, 0.3), (0.05, -0.2), (0.05, 0.4)]:
        acc = G * np.array([math.sin(tilt), 0.0, math.cos(tilt)])
        assert est.update([0, 0, 0], acc, None, dt=dt) == Status.MAG_MISSING
        k = 1 - math.exp(-dt / 2.0)
        expected = (1 - k) * c3 + k * acc / G
        c3 = expected / np.linalg.norm(expected)
        assert np.max(np.abs(est.dcm[:, 2] - c3)) <= 1e-15


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("attitude", ATTITUDES)
def test_raw_gains_equal_time_constants(backend, attitude):
    data = recording(2000)
    dt = 0.01
    k_acc, k_mag = 1 - math.exp(-dt / 3.0), 1 - math.exp(-dt / 9.0)
    est_tau = Estimator(attitude=attitude, tau_acc=3.0, tau_mag=9.0, backend=backend)
    est_raw = Estimator(attitude=attitude, gain_acc=k_acc * np.eye(3), gain_mag=k_mag * np.eye(3), backend=backend)
    tau = est_tau.run(data.gyr, data.acc, data.mag, dt=dt)
    raw = est_raw.run(data.gyr, data.acc, data.mag, dt=dt)
    np.testing.assert_array_equal(tau.quaternion, raw.quaternion)


# ---------------------------------------------------------------- run: timestamps and chunks

@pytest.mark.parametrize("backend", BACKENDS)
def test_timestamps_and_chunked_runs_equal_one_run(backend):
    data = recording(2000)
    whole = Estimator(backend=backend).run(data.gyr, data.acc, data.mag, timestamps=data.t)
    dt = np.diff(data.t, prepend=2 * data.t[0] - data.t[1])
    np.testing.assert_array_equal(whole.quaternion,
                                  Estimator(backend=backend).run(data.gyr, data.acc, data.mag, dt=dt).quaternion)
    est = Estimator(backend=backend)
    parts = [est.run(data.gyr[s], data.acc[s], data.mag[s], timestamps=data.t[s])
             for s in (slice(0, 700), slice(700, 701), slice(701, 2000))]
    np.testing.assert_array_equal(whole.quaternion, np.concatenate([p.quaternion for p in parts]))
    assert est.samples == 2000


def test_run_needs_exactly_one_of_dt_and_timestamps():
    data = recording(2000)
    with pytest.raises(ValueError, match="exactly one"):
        Estimator().run(data.gyr, data.acc)
    with pytest.raises(ValueError, match="exactly one"):
        Estimator().run(data.gyr, data.acc, dt=0.01, timestamps=data.t)
    with pytest.raises(ValueError, match="shape"):
        Estimator().run(data.gyr, data.acc[:10], dt=0.01)


# ---------------------------------------------------------------- results and getters

def test_result_conversions_match_the_kernels():
    rng = np.random.default_rng(2)
    q = rng.normal(size=(200, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    dcm = dcms_from_quaternions(q)
    euler = eulers_from_dcms(dcm)
    for k in range(len(q)):
        assert np.max(np.abs(dcm[k] - K.sepahrs_dcm_from_quaternion(q[k]))) <= 1e-15
        assert np.max(np.abs(euler[k] - np.ravel(K.sepahrs_euler_from_dcm(dcm[k])))) <= 1e-14


@pytest.mark.parametrize("attitude", ATTITUDES)
def test_getters_agree_between_backends(attitude):
    data = recording(2000)
    ests = [Estimator(attitude=attitude, backend=b) for b in BACKENDS]
    for est in ests:
        est.run(data.gyr, data.acc, data.mag, dt=data.dt)
    c, py = ests
    for name in ("quaternion", "dcm", "euler"):
        assert np.max(np.abs(getattr(c, name) - getattr(py, name))) <= 1e-12, name
    res = c.run(data.gyr[:1], data.acc[:1], data.mag[:1], dt=0.01)
    assert np.max(np.abs(res.euler[0] - c.euler)) <= 1e-12
    assert np.max(np.abs(res.dcm[0] - c.dcm)) <= 1e-12


# ---------------------------------------------------------------- parameters: Python and C agree

def test_python_defaults_are_the_c_defaults():
    c, p = c_backend.default_c_params(), Params()
    assert (SCHEMES[c.scheme], ATTITUDES[c.attitude]) == (p.scheme, p.attitude)
    assert (c.use_raw_gains, c.estimate_field) == (0, 1)
    for python_name, c_name in [("tau_acc", "tau_acc"), ("tau_mag", "tau_mag"), ("g", "gravity"),
                                ("acc_rejection", "acc_rejection"), ("mag_min_horizontal", "mag_min_horizontal"),
                                ("gyr_saturation", "gyr_saturation"), ("dt_max", "dt_max")]:
        assert getattr(p, python_name) == getattr(c, c_name), python_name


IDENTITY_GAIN = tuple(np.eye(3).ravel() * 0.01)
INVALID_PARAMS = [
    dict(scheme="columns", attitude="quaternion"), dict(scheme="kalman"), dict(attitude="euler"),
    dict(tau_acc=0.0), dict(tau_mag=-1.0), dict(tau_acc=math.nan),
    dict(gain_acc=IDENTITY_GAIN, gain_mag=(math.nan,) * 9), dict(gain_acc=(math.inf,) * 9, gain_mag=IDENTITY_GAIN),
    dict(field=(0.0, -40.0)), dict(field=(-20.0, -40.0)), dict(field=(math.nan, -40.0)), dict(field=(20.0, math.inf)),
    dict(g=0.0), dict(g=math.inf), dict(g=math.nan),
    dict(acc_rejection=0.0), dict(acc_rejection=math.nan),
    dict(mag_min_horizontal=1.0), dict(mag_min_horizontal=-0.1), dict(mag_min_horizontal=math.nan),
    dict(gyr_saturation=0.0), dict(gyr_saturation=math.nan), dict(dt_max=-1.0), dict(dt_max=math.nan),
]
VALID_EDGE_PARAMS = [
    dict(tau_acc=math.inf, tau_mag=math.inf), dict(acc_rejection=math.inf), dict(gyr_saturation=math.inf),
    dict(dt_max=math.inf), dict(mag_min_horizontal=0.0), dict(field=(20.0, 0.0)),
    dict(gain_acc=IDENTITY_GAIN, gain_mag=(0.0,) * 9), dict(scheme="columns", attitude="dcm"),
]


def estimator_kwargs(params):
    """Params keywords as Estimator keywords (gains as 3x3 matrices)."""
    return {k: np.reshape(v, (3, 3), order="F") if k.startswith("gain_") else v for k, v in params.items()}


@pytest.mark.parametrize("params", INVALID_PARAMS, ids=str)
def test_invalid_params_are_refused_by_python_and_c(params):
    assert c_backend.init_status(Params(**params)) == Status.ERROR_PARAMS
    for backend in BACKENDS:
        with pytest.raises(ValueError):
            Estimator(backend=backend, **estimator_kwargs(params))


@pytest.mark.parametrize("params", VALID_EDGE_PARAMS, ids=str)
def test_edge_params_are_accepted_by_python_and_c(params):
    assert c_backend.init_status(Params(**params)) == Status.OK
    for backend in BACKENDS:
        Estimator(backend=backend, **estimator_kwargs(params))


def test_one_raw_gain_alone_is_refused():
    with pytest.raises(ValueError, match="gain_acc and gain_mag"):
        Estimator(gain_acc=np.eye(3))


# ---------------------------------------------------------------- the C library builds, in both precisions

def make(precision, build):
    """Builds libsepahrs.a and the example with the Makefile's strict flags (-Werror)."""
    return subprocess.run(["make", "-C", str(RUNTIME_C), f"PRECISION={precision}", f"BUILD={build}"],
                          check=True, capture_output=True, text=True)


def example_quaternions(executable):
    """The estimate and truth lines the example prints, as arrays."""
    lines = subprocess.run([str(executable)], check=True, capture_output=True, text=True).stdout.splitlines()
    values = {line.split("[")[0].strip(): np.array(line.split("[")[1].rstrip("]").split(), dtype=float)
              for line in lines if "[" in line}
    return values["estimate"], values["truth"]


@pytest.mark.parametrize("precision", ["double", "float"])
def test_make_builds_warning_free_and_the_example_tracks_the_truth(precision, tmp_path):
    result = make(precision, tmp_path)
    assert "warning:" not in result.stdout + result.stderr
    estimate, truth = example_quaternions(tmp_path / "example")
    assert np.max(np.abs(estimate - truth)) <= 2e-6


@pytest.mark.skipif(shutil.which("cmake") is None, reason="cmake not installed")
@pytest.mark.parametrize("precision", ["double", "float"])
def test_cmake_builds_warning_free(precision, tmp_path):
    subprocess.run(["cmake", "-S", str(RUNTIME_C), "-B", str(tmp_path), f"-DSEPAHRS_PRECISION={precision}"],
                   check=True, capture_output=True, text=True)
    result = subprocess.run(["cmake", "--build", str(tmp_path)], check=True, capture_output=True, text=True)
    assert "warning:" not in result.stdout + result.stderr
    estimate, truth = example_quaternions(tmp_path / "example")
    assert np.max(np.abs(estimate - truth)) <= 2e-6


@pytest.fixture(scope="module")
def float_driver(tmp_path_factory):
    """tests/c/orthonormality_driver.c linked against the float libsepahrs.a."""
    build = tmp_path_factory.mktemp("float")
    make("float", build)
    driver = build / "orthonormality_driver"
    subprocess.run(["cc", "-O2", "-std=c99", "-DSEPAHRS_FLOAT", f"-I{RUNTIME_C}", f"-I{GENERATED_C}",
                    str(Path(__file__).parent / "c" / "orthonormality_driver.c"), f"-L{build}", "-lsepahrs", "-lm",
                    "-o", str(driver)], check=True, capture_output=True, text=True)
    return driver


@pytest.mark.parametrize("scheme,attitude,updates", [
    ("orthogonal", "dcm", 10_000_000), ("unseparated", "dcm", 1_000_000), ("columns", "dcm", 1_000_000),
    ("unseparated", "quaternion", 1_000_000), ("orthogonal", "quaternion", 1_000_000)])
def test_float_attitude_stays_normal(float_driver, scheme, attitude, updates):
    """||C^T C - I||_F (DCM) or | |q|^2 - 1 | (quaternion), the largest seen at every 1000th update, <= 1e-6."""
    out = subprocess.run([str(float_driver), str(updates), str(SCHEMES.index(scheme)), str(ATTITUDES.index(attitude))],
                         check=True, capture_output=True, text=True).stdout
    assert 0 < float(out) <= 1e-6
