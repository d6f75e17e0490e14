"""The runtime estimator: C and Python backends agree, the state stays valid, alignment by (8)-(9)
is exact, the separated schemes keep the tilt out of the magnetometer's reach over whole recordings,
the tuning follows the documented formulas, and the C code builds."""
import ctypes
import functools
import math
import re
import shutil
import subprocess
from dataclasses import replace
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from sepahrs.generated.python import sepahrs_kernels as K
from sepahrs.runtime import Estimator, Status, c_backend
from sepahrs.tools.broad import load_trial
from sepahrs.runtime.estimator import dcms_from_quaternions, eulers_from_dcms
from sepahrs.tools.metrics import error_angles
from sepahrs.runtime.params import ATTITUDES, NAMES, PAPER_MODE, Params, SCHEMES
from sepahrs.tools.simulate import MagnetPass, SimulationSettings, simulate

ROOT = Path(__file__).resolve().parents[1]
RUNTIME_C = ROOT / "runtime" / "c"
GENERATED_C = ROOT / "generated" / "c"
BROAD_TRIAL = ROOT / ".." / "shared" / "data" / "broad" / "32_disturbed_attached_magnet_1cm.mat"
COMBINATIONS = [("unseparated", "dcm"), ("columns", "dcm"), ("orthogonal", "dcm"),
                ("unseparated", "quaternion"), ("orthogonal", "quaternion")]
SEPARATED = [("columns", "dcm"), ("orthogonal", "dcm"), ("orthogonal", "quaternion")]
BACKENDS = ["c", "python"]
G, H, Z = 9.81, 19.0, -47.0
DT = 0.01
BIAS = tuple(np.radians([0.5, -0.3, 0.4]))  # rad/s
# The separated 9D and 6D runs of the quaternion form differ by rounding only (the up of a quaternion is not
# kept bit for bit by a rotation about it); the bias loop integrates those 1e-16 steps to ~2e-12 on a real trial.
QUATERNION_SEPARATION = 1e-11


# ---------------------------------------------------------------- simulated recordings (runtime/simulate.py)

def settings(duration, seed=0, **overrides):
    """Motion with a gyro bias, a still interval every 350 s and a magnet passing every 400 s."""
    still = tuple((t, t + 30.0) for t in np.arange(50.0, duration - 30.0, 350.0))
    magnets = tuple(MagnetPass(t_start=t, t_end=t + 15.0) for t in np.arange(20.0, duration - 15.0, 400.0))
    return replace(SimulationSettings(duration=duration, seed=seed, gyr_bias=BIAS, still=still, magnets=magnets),
                   **overrides)


@functools.lru_cache(maxsize=None)
def recording(duration, seed=0):
    """A simulated recording with sensor faults: every 97th magnetometer row missing (NaN), the
    accelerometer doubled for 20 samples every 2000 (|a| = 2 g) and NaN every 5000th sample;
    dt = 0.01 s, but 1.5 times that over samples 3000-3100 (the tuning is recomputed)."""
    sim = simulate(settings(duration, seed))
    acc, mag = sim.acc.copy(), sim.mag.copy()
    mag[::97] = np.nan
    for start in range(1000, len(acc), 2000):
        acc[start:start + 20] *= 2.0
    acc[2500::5000] = np.nan
    dt = np.full(len(acc), DT)
    dt[3000:3100] = 1.5 * DT
    return SimpleNamespace(gyr=sim.gyr, acc=acc, mag=mag, dt=dt, sim=sim)


def rotation_angles(dcm_a, dcm_b):
    """(N,) rad, angle of the rotation between each pair of DCMs."""
    trace = np.einsum("nij,nij->n", dcm_a, dcm_b)
    return np.arccos(np.clip((trace - 1) / 2, -1, 1))


def orthonormality_error(C):
    return float(np.max(np.abs(C.T @ C - np.eye(3))))


def run(backend, scheme, attitude, data, mag=True, **kw):
    est = Estimator(scheme=scheme, attitude=attitude, backend=backend, **kw)
    return est.run(data.gyr, data.acc, data.mag if mag else None, dt=data.dt)


def dcm_from_euler(heading, pitch, roll):
    return np.asarray(K.sepahrs_dcm_from_euler([heading, pitch, roll]))


# ---------------------------------------------------------------- backends agree

@pytest.mark.parametrize("correction_period", [0.0, 0.05], ids=["every sample", "multi-rate"])
@pytest.mark.parametrize("scheme,attitude", COMBINATIONS)
def test_backends_agree_over_1e5_samples(scheme, attitude, correction_period):
    data = recording(1000.0)
    kw = dict(acc_rejection=0.5, correction_period=correction_period)  # the bursts are gated by the kernel
    c, py = run("c", scheme, attitude, data, **kw), run("python", scheme, attitude, data, **kw)
    assert len(c.status) > 100_000
    np.testing.assert_array_equal(c.status, py.status)
    assert np.max(np.abs(c.quaternion - py.quaternion)) <= 1e-12
    # every path was taken
    for flag in (Status.MAG_MISSING, Status.ACC_REJECTED, Status.MAG_DISTURBED, Status.AT_REST):
        assert np.any(c.status & flag), flag
    assert np.any(c.status == Status.OK)
    assert np.any(np.isnan(data.acc).any(axis=1) & (c.status & Status.ACC_REJECTED != 0))  # invalid, and
    assert np.any(~np.isnan(data.acc).any(axis=1) & (c.status & Status.ACC_REJECTED != 0))  # gated


@pytest.mark.parametrize("backend", BACKENDS)
def test_update_per_sample_equals_run(backend):
    data = recording(30.0)
    est = Estimator(backend=backend)
    statuses = [est.update(data.gyr[k], data.acc[k], data.mag[k], dt=data.dt[k]) for k in range(3000)]
    other = Estimator(backend=backend)
    res = other.run(data.gyr[:3000], data.acc[:3000], data.mag[:3000], dt=data.dt[:3000])
    np.testing.assert_array_equal(statuses, res.status)
    np.testing.assert_array_equal(est.quaternion, res.quaternion[-1])
    np.testing.assert_array_equal(est.bias, other.bias)
    np.testing.assert_array_equal(est.monitor, other.monitor)


@pytest.mark.parametrize("scheme,attitude", COMBINATIONS)
def test_estimate_tracks_the_truth(scheme, attitude):
    """After a still phase (the bias is learned there) through motion and a magnet's pass. In motion only the
    horizontal bias is observable (by the accelerometer): a vertical bias b leaves a heading lag b tau_mag."""
    still, magnet = (1.0, 31.0), MagnetPass(t_start=50.0, t_end=65.0)
    sim = simulate(replace(settings(90.0, seed=1), still=(still,), magnets=(magnet,)))
    res = Estimator(scheme=scheme, attitude=attitude).run(sim.gyr, sim.acc, sim.mag, dt=DT)
    errors = np.degrees(rotation_angles(res.dcm, sim.dcm_true))
    assert errors[0] < 3.0  # aligned by (8)-(9) from the first sample
    assert np.max(errors[sim.t > still[1]]) < 5.0


# ---------------------------------------------------------------- the state stays valid

@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("scheme", SCHEMES)
def test_dcm_stays_orthonormal(backend, scheme):
    data = recording(100.0)
    est = Estimator(scheme=scheme, attitude="dcm", backend=backend)
    for chunk in np.array_split(np.arange(10_000), 50):
        est.run(data.gyr[chunk], data.acc[chunk], data.mag[chunk], dt=data.dt[chunk])
        assert orthonormality_error(est.dcm) <= 1e-12
        assert np.linalg.det(est.dcm) == pytest.approx(1.0, abs=1e-12)


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("scheme", ["unseparated", "orthogonal"])
def test_quaternion_stays_unit(backend, scheme):
    res = run(backend, scheme, "quaternion", recording(100.0))
    assert np.max(np.abs(np.linalg.norm(res.quaternion, axis=1) - 1)) <= 1e-12


# ---------------------------------------------------------------- alignment (8)-(9)

@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("attitude", ATTITUDES)
def test_alignment_reproduces_the_true_attitude_and_starts_the_filter(backend, attitude):
    rng = np.random.default_rng(1)
    monitor = K.LAYOUTS["monitor"]
    for _ in range(20):
        C = dcm_from_euler(rng.uniform(-np.pi, np.pi), rng.uniform(-1.4, 1.4), rng.uniform(-np.pi, np.pi))
        gyr, acc = rng.normal(0, 1, 3), G * C[:, 2]
        est = Estimator(attitude=attitude, backend=backend)
        status = est.update(gyr, acc, C @ [0.0, H, Z], dt=0.01)
        assert status == Status.OK
        assert np.max(np.abs(est.dcm - C)) <= 1e-12
        assert est.field == pytest.approx((H, Z), abs=1e-12)
        np.testing.assert_array_equal(est.bias, [0.0, 0.0, 0.0])
        m = {name: est.monitor[offset:offset + size] for name, (offset, size) in monitor.items()}
        np.testing.assert_array_equal(m["acc_lowpass"], np.concatenate([acc, np.zeros(3)]))
        np.testing.assert_array_equal(m["gyr_lp"], gyr)
        np.testing.assert_array_equal(m["acc_lp"], acc)
        assert np.all(m["field_candidate"] == m["field_reference"])
        assert m["rest_time"] == m["candidate_time"] == m["disturbed_time"] == 0.0


@pytest.mark.parametrize("backend", BACKENDS)
def test_given_field_is_the_initial_reference(backend):
    C = dcm_from_euler(0.3, 0.2, 0.1)
    est = Estimator(field=(20.0, -40.0), backend=backend)
    assert est.field == (20.0, -40.0)
    est.update([0, 0, 0], G * C[:, 2], C @ [0.0, H, Z], dt=0.01)
    assert est.field == (20.0, -40.0)
    assert np.max(np.abs(est.dcm - C)) <= 1e-12  # the alignment uses the sample's own field


@pytest.mark.parametrize("backend", BACKENDS)
def test_the_field_reference_is_learned_unless_fixed(backend):
    """A constant field 20 % stronger than the given reference is a disturbance (beyond mag_norm_th = 10 %)
    until it is adopted as the reference after new_field_time = 20 s; with no rejection and
    tau_field_reference = inf the reference stays the given one."""
    C = dcm_from_euler(0.3, 0.2, 0.1)
    acc, mag = G * C[:, 2], C @ [0.0, 1.2 * H, 1.2 * Z]
    n = 2500  # 25 s > new_field_time = 20 s
    gyr, accs, mags = np.zeros((n, 3)), np.tile(acc, (n, 1)), np.tile(mag, (n, 1))
    adopting = Estimator(field=(H, Z), backend=backend)
    res = adopting.run(gyr, accs, mags, dt=DT)
    # flagged from the first correction (0.1 s) on
    assert np.all(res.status[12:2000] & Status.MAG_DISTURBED) and not np.any(res.status[2100:] & Status.MAG_DISTURBED)
    assert adopting.field == pytest.approx((1.2 * H, 1.2 * Z), rel=1e-6)
    fixed = Estimator(field=(H, Z), backend=backend, mag_rejection=False, tau_field_reference=math.inf)
    assert not np.any(fixed.run(gyr, accs, mags, dt=DT).status & Status.MAG_DISTURBED)
    assert fixed.field == (H, Z)


# ---------------------------------------------------------------- separation over whole recordings

def up_and_bias_per_sample(est, gyr, acc, mag, dt):
    """(N, 3) up vectors (column 3 of the state's DCM, exact for the DCM form) and (N, 3) biases."""
    n = len(gyr)
    ups, biases = np.empty((n, 3)), np.empty((n, 3))
    for k in range(n):
        est.update(gyr[k], acc[k], None if mag is None else mag[k], dt=float(np.broadcast_to(dt, n)[k]))
        ups[k], biases[k] = est.dcm[:, 2], est.bias
    return ups, biases


def assert_separated(attitude, with_mag, without_mag):
    (up_9d, bias_9d), (up_6d, bias_6d) = with_mag, without_mag
    if attitude == "dcm":
        np.testing.assert_array_equal(up_9d, up_6d)
        np.testing.assert_array_equal(bias_9d, bias_6d)
    else:
        assert np.max(np.abs(up_9d - up_6d)) <= QUATERNION_SEPARATION
        assert np.max(np.abs(bias_9d - bias_6d)) <= 1e-13


@functools.lru_cache(maxsize=None)
def strongly_disturbed():
    """60 s with a magnet passing 5 cm from the sensor during 10-40 s (up to ~20 times the Earth field)."""
    strong = MagnetPass(t_start=10.0, t_end=40.0, start=(0.05, -0.5, 0.0), end=(0.05, 0.5, 0.0))
    return simulate(replace(settings(60.0, seed=2), magnets=(strong,)))


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("scheme,attitude", SEPARATED)
def test_separated_9d_tilt_equals_6d_tilt_on_a_simulated_strong_disturbance(backend, scheme, attitude):
    sim = strongly_disturbed()
    assert np.max(np.linalg.norm(sim.mag_disturbance, axis=1)) > 20 * np.hypot(H, Z)
    mag = sim.mag.copy()
    mag[:150] = np.nan  # the heading is aligned late, about the estimated up
    with_mag, without_mag = (up_and_bias_per_sample(Estimator(scheme=scheme, attitude=attitude, backend=backend),
                                                    sim.gyr, sim.acc, m, DT) for m in (mag, None))
    assert_separated(attitude, with_mag, without_mag)


@pytest.mark.parametrize("scheme,attitude", SEPARATED)
def test_separated_multi_rate_9d_tilt_equals_6d_tilt_with_a_slow_magnetometer(scheme, attitude):
    """Corrections at 20 Hz (correction_period = 0.05 s, samples at 100 Hz) and a magnetometer on every 7th
    sample only (carried to the corrections): the tilt is still the 6D run's."""
    sim = strongly_disturbed()
    mag = np.full_like(sim.mag, np.nan)
    mag[::7] = sim.mag[::7]
    with_mag, without_mag = (up_and_bias_per_sample(Estimator(scheme=scheme, attitude=attitude,
                                                              correction_period=0.05), sim.gyr, sim.acc, m, DT)
                             for m in (mag, None))
    assert_separated(attitude, with_mag, without_mag)


@pytest.mark.parametrize("backend", BACKENDS)
def test_multi_rate_heading_follows_a_magnetometer_slower_than_the_corrections(backend):
    """With a magnetometer on every 7th sample (14 Hz) and corrections at 20 Hz, the carried sample corrects
    the heading as well as a magnetometer on every sample does (simulated, no disturbance)."""
    sim = simulate(settings(300.0, seed=3, magnets=(), gyr_bias=(0.0, 0.0, 0.0)))
    sparse = np.full_like(sim.mag, np.nan)
    sparse[::7] = sim.mag[::7]
    errors = {}
    for name, mag in (("every sample", sim.mag), ("every 7th", sparse)):
        result = Estimator(correction_period=0.05, backend=backend).run(sim.gyr, sim.acc, mag, dt=DT)
        heading = error_angles(result.quaternion, sim.quaternion_true)["heading"][int(30 * sim.rate):]
        errors[name] = np.degrees(np.sqrt(np.mean(heading**2)))
    assert errors["every 7th"] < 1.0 and abs(errors["every 7th"] - errors["every sample"]) < 0.2, errors


@pytest.mark.skipif(not BROAD_TRIAL.is_file(),
                    reason=f"BROAD trial not found at {BROAD_TRIAL.resolve()} (needs ../shared/data/broad beside the repo)")
@pytest.mark.parametrize("correction_period", [0.0, 0.05], ids=["every sample", "multi-rate"])
@pytest.mark.parametrize("scheme,attitude", SEPARATED)
def test_separated_9d_tilt_equals_6d_tilt_on_a_broad_trial_with_a_magnet(scheme, attitude, correction_period):
    trial = load_trial(BROAD_TRIAL)
    with_mag, without_mag = (up_and_bias_per_sample(Estimator(scheme=scheme, attitude=attitude,
                                                              correction_period=correction_period),
                                                    trial.gyr, trial.acc, m, trial.dt) for m in (trial.mag, None))
    assert_separated(attitude, with_mag, without_mag)


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("attitude", ATTITUDES)
def test_unseparated_tilt_follows_the_disturbance(backend, attitude):
    """Without disturbance rejection the unseparated scheme lets the magnet tilt the estimate (by 0.5 deg
    and more here; the separated schemes' tilt is the 6D one to rounding, test_separation.py)."""
    sim = strongly_disturbed()
    with_mag, without_mag = (Estimator(scheme="unseparated", attitude=attitude, backend=backend, mag_rejection=False)
                             .run(sim.gyr, sim.acc, m, dt=DT) for m in (sim.mag, None))
    assert np.max(np.abs(with_mag.dcm[:, :, 2] - without_mag.dcm[:, :, 2])) > 5e-3


# ---------------------------------------------------------------- tuning and gains, per dt

def expected_tuning(dt, interval=None):
    """The default tuning vector by the formulas documented in sepahrs.h, by name: the low-pass for samples of
    dt, the rest for a correction interval (default dt)."""
    lowpass = [dt, 2 * dt / 3.0**2, 2 * dt / 3.0, 1.0]
    dt = dt if interval is None else interval
    return {
        "k_acc": 1 - math.exp(-dt / 0.01), "k_mag": 1 - math.exp(-dt / 20.0), "gravity": 9.81,
        "acc_lowpass": lowpass,
        "k_rest": 1 - math.exp(-dt / 0.5), "rest_gyr_th": math.radians(2), "rest_acc_th": 0.5,
        "rest_min_time": 1.5, "k_rest_bias": 1 - math.exp(-dt / 10.0), "k_bias": (1 - math.exp(-dt / 0.01)) / 300.0,
        "bias_clip": math.radians(2), "acc_rejection": math.inf, "k_field_reference": 1 - math.exp(-dt / 10.0),
        "mag_norm_th": 0.1, "mag_sin_dip_th": math.sin(math.radians(10)), "new_field_time": 20.0,
        "max_rejection_time": 60.0, "long_rejection_weight": 0.5,
    }


def tuning_of(est):
    """The tuning vector of an estimator's state, by name."""
    state = est._state
    tuning = np.array(state.state.tuning[:] if est.backend == "c" else state.tuning)
    return {name: tuning[offset:offset + size] for name, (offset, size) in K.LAYOUTS["tuning"].items()}


@pytest.mark.parametrize("backend", BACKENDS)
def test_tuning_and_gains_follow_the_documented_formulas_for_each_dt(backend):
    C = dcm_from_euler(0.3, 0.2, 0.1)
    est = Estimator(backend=backend, correction_period=0.0)  # corrected on every sample: the gains per dt
    est.update([0, 0, 0], G * C[:, 2], C @ [0.0, H, Z], dt=0.01)  # aligns: no filter step, no tuning yet
    for dt in (0.01, 0.004, 0.01):
        est.update([0, 0, 0], G * C[:, 2], C @ [0.0, H, Z], dt=dt)
        tuning = tuning_of(est)
        assert set(tuning) == set(expected_tuning(dt))
        for name, value in expected_tuning(dt).items():
            np.testing.assert_allclose(tuning[name], np.ravel(value), rtol=1e-15, atol=0, err_msg=name)


@pytest.mark.parametrize("backend", BACKENDS)
def test_multi_rate_gains_are_for_the_correction_interval(backend):
    """correction_period = 0.05 s with dt = 0.01 s: the corrections run on every 5th or 6th sample (the
    interval is a sum of dts), with the gains for the interval that ends there; the low-pass is per sample."""
    C = dcm_from_euler(0.3, 0.2, 0.1)
    est = Estimator(backend=backend, correction_period=0.05)
    est.update([0, 0, 0], G * C[:, 2], C @ [0.0, H, Z], dt=0.01)
    interval, rest_times = 0.0, []
    for _ in range(30):
        est.update([0, 0, 0], G * C[:, 2], C @ [0.0, H, Z], dt=0.01)
        interval += 0.01
        if interval >= 0.05:
            rest_times.append(est.monitor[K.LAYOUTS["monitor"]["rest_time"][0]])
            tuning = tuning_of(est)
            for name, value in expected_tuning(0.01, interval).items():
                np.testing.assert_allclose(tuning[name], np.ravel(value), rtol=1e-15, atol=0, err_msg=name)
            interval = 0.0
    assert len(rest_times) >= 5 and np.all(np.diff(rest_times) > 0.049)  # the rest timer counts whole intervals


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("params,entry,value", [
    (dict(tau_acc=0.0), "acc_lowpass", [1, 1, 1, 0]),
    (dict(tau_acc=2 * DT), "acc_lowpass", [1, 1, 1, 0]),  # at most two samples: off
    (dict(mag_rejection=False), "mag_norm_th", [math.inf]), (dict(mag_rejection=False), "mag_sin_dip_th", [math.inf]),
    (dict(mag_dip_th=math.pi / 2), "mag_sin_dip_th", [math.inf]), (dict(tau_bias=math.inf), "k_bias", [0.0]),
    (dict(tau_field_reference=math.inf), "k_field_reference", [0.0]),
], ids=str)
def test_disabling_values_reach_the_kernel(backend, params, entry, value):
    C = dcm_from_euler(0.3, 0.2, 0.1)
    est = Estimator(backend=backend, correction_period=0.0, **params)
    for _ in range(2):  # the alignment, then a filter step with its corrections
        est.update([0, 0, 0], G * C[:, 2], C @ [0.0, H, Z], dt=DT)
    np.testing.assert_array_equal(tuning_of(est)[entry], value)


@pytest.mark.parametrize("backend", BACKENDS)
def test_paper_mode_gain_is_recomputed_when_dt_changes(backend):
    """Paper mode, one 6D step from C = I with gyr = 0: c3 <- normalised((1 - k) c3 + k a / g),
    k = 1 - exp(-dt / tau_acc_stage) (14)."""
    est = Estimator(backend=backend, **dict(PAPER_MODE, tau_acc_stage=2.0))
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
    data = recording(20.0)
    k_acc, k_mag = 1 - math.exp(-DT / 0.01), 1 - math.exp(-DT / 20.0)
    est_tau = Estimator(attitude=attitude, backend=backend, correction_period=0.0)  # raw gains are per correction
    est_raw = Estimator(attitude=attitude, gain_acc=k_acc, gain_mag=k_mag, backend=backend, correction_period=0.0)
    tau = est_tau.run(data.gyr, data.acc, data.mag, dt=DT)
    raw = est_raw.run(data.gyr, data.acc, data.mag, dt=DT)
    np.testing.assert_array_equal(tau.quaternion, raw.quaternion)


# ---------------------------------------------------------------- run: timestamps and chunks

@pytest.mark.parametrize("backend", BACKENDS)
def test_timestamps_and_chunked_runs_equal_one_run(backend):
    data = recording(20.0)
    t = np.cumsum(data.dt)
    whole = Estimator(backend=backend).run(data.gyr, data.acc, data.mag, timestamps=t)
    dt = np.diff(t, prepend=2 * t[0] - t[1])
    np.testing.assert_array_equal(whole.quaternion,
                                  Estimator(backend=backend).run(data.gyr, data.acc, data.mag, dt=dt).quaternion)
    est = Estimator(backend=backend)
    parts = [est.run(data.gyr[s], data.acc[s], data.mag[s], timestamps=t[s])
             for s in (slice(0, 700), slice(700, 701), slice(701, None))]
    np.testing.assert_array_equal(whole.quaternion, np.concatenate([p.quaternion for p in parts]))
    np.testing.assert_array_equal(whole.status, np.concatenate([p.status for p in parts]))
    assert est.samples == len(t)


def test_run_needs_exactly_one_of_dt_and_timestamps():
    data = recording(20.0)
    with pytest.raises(ValueError, match="exactly one"):
        Estimator().run(data.gyr, data.acc)
    with pytest.raises(ValueError, match="exactly one"):
        Estimator().run(data.gyr, data.acc, dt=0.01, timestamps=np.cumsum(data.dt))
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
    data = recording(30.0)
    ests = [Estimator(attitude=attitude, backend=b) for b in BACKENDS]
    for est in ests:
        est.run(data.gyr, data.acc, data.mag, dt=data.dt)
    c, py = ests
    assert np.max(np.abs(c.bias)) > 1e-4  # rad/s: the bias was estimated
    for name in ("quaternion", "dcm", "euler", "bias", "monitor"):
        assert np.max(np.abs(getattr(c, name) - getattr(py, name))) <= 1e-12, name
    assert c.field == pytest.approx(py.field, abs=1e-12)
    res = c.run(data.gyr[:1], data.acc[:1], data.mag[:1], dt=0.01)
    assert np.max(np.abs(res.euler[0] - c.euler)) <= 1e-12
    assert np.max(np.abs(res.dcm[0] - c.dcm)) <= 1e-12


# ---------------------------------------------------------------- parameters: Python and C agree

def test_python_defaults_are_the_c_defaults_and_the_documented_ones():
    c, p = c_backend.default_c_params(), Params()
    assert (SCHEMES[c.scheme], ATTITUDES[c.attitude]) == (p.scheme, p.attitude)
    assert (c.use_raw_gains, c.estimate_field, c.gravity) == (0, 1, p.g)
    for name in c_backend.SAME_NAMES:
        assert getattr(p, name) == getattr(c, name), name
    assert set(c_backend.SAME_NAMES) == set(NAMES) - {"scheme", "attitude", "gain_acc", "gain_mag", "field", "g"}
    assert (p.tau_acc, p.tau_acc_stage, p.tau_mag, p.tau_bias, p.bias_clip) == (3.0, 0.01, 20.0, 300.0, math.radians(2))
    assert (p.tau_rest, p.rest_gyr_th, p.rest_acc_th, p.rest_min_time, p.tau_rest_bias) == (
        0.5, math.radians(2), 0.5, 1.5, 10.0)
    assert (p.acc_rejection, p.acc_max, p.mag_rejection, p.mag_norm_th, p.mag_dip_th) == (
        math.inf, 160.0, True, 0.1, math.radians(10))
    assert (p.tau_field_reference, p.new_field_time, p.max_rejection_time, p.long_rejection_weight) == (
        10.0, 20.0, 60.0, 0.5)


INVALID_PARAMS = [
    dict(scheme="columns", attitude="quaternion"), dict(scheme="kalman"), dict(attitude="euler"),
    dict(tau_acc=-1.0), dict(tau_acc=math.inf), dict(tau_acc=math.nan), dict(tau_acc_stage=0.0),
    dict(tau_mag=-1.0), dict(tau_acc_stage=math.nan),
    dict(gain_acc=0.01, gain_mag=math.nan), dict(gain_acc=math.inf, gain_mag=0.01), dict(gain_acc=-0.01, gain_mag=0.01),
    dict(gain_acc=0.01, gain_mag=1.5),
    dict(tau_bias=0.0), dict(bias_clip=-1e-3), dict(bias_clip=math.nan), dict(tau_rest=0.0), dict(rest_gyr_th=-1.0),
    dict(rest_acc_th=math.nan), dict(rest_min_time=0.0), dict(tau_rest_bias=-1.0),
    dict(mag_norm_th=0.0), dict(mag_dip_th=0.0), dict(tau_field_reference=0.0), dict(new_field_time=0.0),
    dict(max_rejection_time=-1.0), dict(long_rejection_weight=1.5), dict(long_rejection_weight=math.nan),
    dict(field=(0.0, -40.0)), dict(field=(-20.0, -40.0)), dict(field=(math.nan, -40.0)), dict(field=(20.0, math.inf)),
    dict(g=0.0), dict(g=math.inf), dict(g=math.nan),
    dict(acc_rejection=0.0), dict(acc_rejection=math.nan), dict(acc_max=0.0), dict(acc_max=math.nan),
    dict(mag_min_horizontal=1.0), dict(mag_min_horizontal=-0.1), dict(mag_min_horizontal=math.nan),
    dict(gyr_saturation=0.0), dict(gyr_saturation=math.nan), dict(dt_max=-1.0), dict(dt_max=math.nan),
]
VALID_EDGE_PARAMS = [
    dict(tau_acc_stage=math.inf, tau_mag=math.inf), dict(acc_rejection=math.inf), dict(gyr_saturation=math.inf),
    dict(acc_max=math.inf),
    dict(dt_max=math.inf), dict(mag_min_horizontal=0.0), dict(field=(20.0, 0.0)), dict(tau_acc=0.0),
    dict(gain_acc=0.01, gain_mag=0.0), dict(gain_acc=1.0, gain_mag=1.0), dict(scheme="columns", attitude="dcm"),
    dict(tau_bias=math.inf, bias_clip=0.0, rest_min_time=math.inf, rest_gyr_th=0.0, rest_acc_th=0.0),
    dict(mag_norm_th=math.inf, mag_dip_th=math.inf, tau_field_reference=math.inf, new_field_time=math.inf),
    dict(max_rejection_time=0.0, long_rejection_weight=0.0), dict(max_rejection_time=math.inf), PAPER_MODE,
]


@pytest.mark.parametrize("params", INVALID_PARAMS, ids=str)
def test_invalid_params_are_refused_by_python_and_c(params):
    assert c_backend.init_status(Params(**params)) == Status.ERROR_PARAMS
    for backend in BACKENDS:
        with pytest.raises(ValueError):
            Estimator(backend=backend, **params)


@pytest.mark.parametrize("params", VALID_EDGE_PARAMS, ids=str)
def test_edge_params_are_accepted_by_python_and_c(params):
    assert c_backend.init_status(Params(**params)) == Status.OK
    for backend in BACKENDS:
        Estimator(backend=backend, **params)


def test_one_raw_gain_alone_is_refused():
    with pytest.raises(ValueError, match="gain_acc and gain_mag"):
        Estimator(gain_acc=0.01)


def test_an_unknown_parameter_is_a_type_error_naming_it():
    with pytest.raises(TypeError, match="tau_accel"):
        Estimator(tau_accel=3.0)


# ---------------------------------------------------------------- the C library builds, in both precisions

def make(precision, build):
    """Builds libsepahrs.a and the example with the Makefile's strict flags (-Werror)."""
    return subprocess.run(["make", "-C", str(RUNTIME_C), f"PRECISION={precision}", f"BUILD={build}"],
                          check=True, capture_output=True, text=True)


def example_output(executable):
    """(estimate, truth, bias, sizes {struct: bytes}) as the example prints them."""
    out = subprocess.run([str(executable)], check=True, capture_output=True, text=True).stdout
    values = {line.split("[")[0].strip(): np.array(line.split("[")[1].split("]")[0].split(), dtype=float)
              for line in out.splitlines() if "[" in line}
    sizes = {name: int(size) for name, size in re.findall(r"sizeof\((\w+)\) = (\d+) bytes", out)}
    return values["estimate"], values["truth"], values["bias"], sizes


def documented_sizes(precision):
    """{struct: bytes} as runtime/c/sepahrs.h documents them for the precision."""
    text = re.sub(r"\s*\*\s*", " ", (RUNTIME_C / "sepahrs.h").read_text())
    found = re.findall(r"sizeof\((\w+)\) = (\d+) bytes in double, (\d+) in float", text)
    return {name: int(double if precision == "double" else single) for name, double, single in found}


# The example prints 6 decimals; float rounding adds about 1e-6.
EXAMPLE_TOLERANCE = {"double": 2e-6, "float": 1e-5}


@pytest.mark.parametrize("precision", ["double", "float"])
def test_make_builds_warning_free_the_example_tracks_the_truth_and_prints_the_documented_sizes(precision, tmp_path):
    result = make(precision, tmp_path)
    assert "warning:" not in result.stdout + result.stderr
    estimate, truth, bias, sizes = example_output(tmp_path / "example")
    assert np.max(np.abs(estimate - truth)) <= EXAMPLE_TOLERANCE[precision]
    assert np.max(np.abs(bias)) <= 1e-5  # rad/s; the simulated gyroscope has none
    assert sizes == documented_sizes(precision)
    if precision == "double":  # the ctypes mirror of the structs is right
        assert sizes == {"sepahrs_params": ctypes.sizeof(c_backend.CParams),
                         "sepahrs_state": ctypes.sizeof(c_backend.CState)}


@pytest.mark.skipif(shutil.which("cmake") is None, reason="cmake not installed")
@pytest.mark.parametrize("precision", ["double", "float"])
def test_cmake_builds_warning_free(precision, tmp_path):
    subprocess.run(["cmake", "-S", str(RUNTIME_C), "-B", str(tmp_path), f"-DSEPAHRS_PRECISION={precision}"],
                   check=True, capture_output=True, text=True)
    result = subprocess.run(["cmake", "--build", str(tmp_path)], check=True, capture_output=True, text=True)
    assert "warning:" not in result.stdout + result.stderr
    estimate, truth, _, _ = example_output(tmp_path / "example")
    assert np.max(np.abs(estimate - truth)) <= EXAMPLE_TOLERANCE[precision]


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
    """||C^T C - I||_F (DCM) or | |q|^2 - 1 | (quaternion), the largest seen at every 1000th update, <= 2e-6
    (the exact rotations of the ten predictions between two corrections add their rounding; each correction
    re-orthonormalises)."""
    out = subprocess.run([str(float_driver), str(updates), str(SCHEMES.index(scheme)), str(ATTITUDES.index(attitude))],
                         check=True, capture_output=True, text=True).stdout
    assert 0 < float(out) <= 2e-6


# ---------------------------------------------------------------- one filter kernel built in (SEPAHRS_ONLY_*)

ONLY_PROGRAM = r"""
#include <stdio.h>
#include "sepahrs.h"
int main(void)
{
    sepahrs_params p;
    sepahrs_state s;
    const sepahrs_attitude attitudes[2] = {SEPAHRS_ATTITUDE_DCM, SEPAHRS_ATTITUDE_QUATERNION};
    const sepahrs_scheme schemes[3] = {SEPAHRS_SCHEME_UNSEPARATED, SEPAHRS_SCHEME_COLUMNS, SEPAHRS_SCHEME_ORTHOGONAL};
    int a, k;
    for (a = 0; a < 2; ++a) {
        for (k = 0; k < 3; ++k) {
            sepahrs_default_params(&p);
            p.attitude = attitudes[a];
            p.scheme = schemes[k];
            printf("%d %d %u\n", a, k, (unsigned)sepahrs_init(&s, &p));
        }
    }
    return 0;
}
"""


def test_only_the_configured_filter_kernel_is_built_in(tmp_path):
    """-DSEPAHRS_ONLY_ATTITUDE=DCM -DSEPAHRS_ONLY_SCHEME=ORTHOGONAL: the runtime object refers to one filter
    kernel, and sepahrs_init accepts that combination only."""
    gcc = shutil.which("gcc")
    if gcc is None:
        pytest.skip("no gcc")
    source = tmp_path / "only.c"
    source.write_text(ONLY_PROGRAM)
    defines = ["-DSEPAHRS_ONLY_ATTITUDE=SEPAHRS_ATTITUDE_DCM", "-DSEPAHRS_ONLY_SCHEME=SEPAHRS_SCHEME_ORTHOGONAL"]
    flags = ["-std=c99", "-pedantic", "-Wall", "-Wextra", "-Werror", "-O2", f"-I{RUNTIME_C}", f"-I{ROOT / 'generated' / 'c'}"]
    obj = tmp_path / "sepahrs_only.o"
    subprocess.run([gcc, *flags, *defines, "-c", str(RUNTIME_C / "sepahrs.c"), "-o", str(obj)], check=True)
    listing = subprocess.run(["nm", "-u", str(obj)], capture_output=True, text=True, check=True).stdout
    assert sorted(n for n in listing.split() if n.startswith("sepahrs_filter_")) == [
        "sepahrs_filter_correct_dcm_orthogonal", "sepahrs_filter_predict_dcm", "sepahrs_filter_predict_dcm_carrying_mag"]
    program = tmp_path / "only"
    subprocess.run([gcc, *flags, str(source), str(obj), str(ROOT / "generated" / "c" / "sepahrs_kernels_double.c"),
                    "-lm", "-o", str(program)], check=True)
    accepted = {tuple(map(int, line.split()[:2])) for line in subprocess.run(
        [str(program)], capture_output=True, text=True, check=True).stdout.splitlines()
        if int(line.split()[2]) == Status.OK}
    assert accepted == {(0, 2)}
