"""The runtime estimator: C and Python backends agree, the state stays valid, alignment by (8)-(9)
is exact, the separated schemes keep the tilt out of the magnetometer's reach over whole recordings,
the tunings follow the documented formulas, and both backends take the parameters of the one table."""
import functools
import math
import re
from dataclasses import FrozenInstanceError, replace
from types import SimpleNamespace

import mpmath
import numpy as np
import pytest

from sepahrs.generated.python import filter as K
from sepahrs.generated.python.model import CHOICES, LAYOUTS, PARAMETERS
from sepahrs.runtime import Estimator, Status, c_backend
from sepahrs.runtime.rotations import dcms_from_quaternions, eulers_from_dcms
from sepahrs.runtime.params import ATTITUDES, PAPER_MODE, SCHEMES, SCHEMES_OF_FORM, Params, checked_params
from sepahrs.tools.broad import load_trial
from sepahrs.tools.data_paths import WHERE, broad_folder
from sepahrs.tools.metrics import error_angles
from sepahrs.tools.simulate import MagnetPass, SimulationSettings, simulate

BROAD_FOLDER = broad_folder()
BROAD_TRIAL = BROAD_FOLDER / "32_disturbed_attached_magnet_1cm.mat" if BROAD_FOLDER else None
COMBINATIONS = [("unseparated", "dcm"), ("columns", "dcm"), ("orthogonal", "dcm"),
                ("unseparated", "quaternion"), ("orthogonal", "quaternion")]
SEPARATED = [("columns", "dcm"), ("orthogonal", "dcm"), ("orthogonal", "quaternion"), ("orthogonal", "heading_offset")]
BACKENDS = ["c", "python"]
G, H, Z = 9.81, 19.0, -47.0
DT = 0.01
BIAS = tuple(np.radians([0.5, -0.3, 0.4]))  # rad/s
# The separated 9D and 6D runs of the DCM and quaternion forms differ by rounding only (their accelerometer low-pass
# runs in the navigation frame of an attitude that holds the heading, and the up of a quaternion is not kept bit for
# bit by a rotation about it); the bias loop integrates those 1e-16 steps to ~2e-12 on a real trial.
ROUNDING_SEPARATION = 1e-11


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
    for name, value in est.state.items():
        np.testing.assert_array_equal(value, other.state[name], err_msg=name)


def vector_forms():
    """Ways of passing the same 3 values to update: (label, conversion of a (3,) float64 row)."""
    return [("array row", lambda v: v), ("list", lambda v: v.tolist()), ("tuple", lambda v: tuple(v.tolist())),
            ("strided array", lambda v: np.repeat(v, 2)[::2]), ("big-endian array", lambda v: v.astype(">f8")),
            ("list of NumPy floats", list), ("object array", lambda v: v.astype(object))]


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("label,form", vector_forms(), ids=[label for label, _ in vector_forms()])
def test_update_takes_any_form_of_3_numbers_alike(backend, label, form):
    data = recording(30.0)
    reference, other = Estimator(backend=backend), Estimator(backend=backend)
    for k in range(400):
        mag = None if k % 7 == 0 else data.mag[k]
        expected = reference.update(data.gyr[k], data.acc[k], mag, dt=data.dt[k])
        status = other.update(form(data.gyr[k]), form(data.acc[k]), None if mag is None else form(mag), dt=data.dt[k])
        assert type(status) is Status and status == expected, (label, k)
    assert other.samples == 400
    for name, value in reference.state.items():
        np.testing.assert_array_equal(other.state[name], value, err_msg=name)


@pytest.mark.parametrize("backend", BACKENDS)
def test_update_converts_integers_and_numeric_strings_as_numpy_does(backend):
    a, b = Estimator(backend=backend), Estimator(backend=backend)
    assert a.update([0, 0, 0], [1, 2, 9], [0, 19, -47], dt=0.01) == b.update(
        [0.0, 0.0, 0.0], ["1", "2.0", "9"], (0.0, 19.0, -47.0), dt=0.01)
    np.testing.assert_array_equal(a.quaternion, b.quaternion)


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("name", ["gyr", "acc", "mag"])
@pytest.mark.parametrize("value,shape", [([1.0, 2.0], "(2,)"), ((1.0, 2.0, 3.0, 4.0), "(4,)"), (np.ones(4), "(4,)"),
                                         ([[1.0], [2.0], [3.0]], "(3, 1)"), (np.ones((3, 1)), "(3, 1)"),
                                         (np.ones((1, 3)), "(1, 3)"), (1.0, "()"), ([], "(0,)")])
def test_update_refuses_a_vector_of_another_shape_naming_it(backend, name, value, shape):
    est = Estimator(backend=backend)
    vectors = {"gyr": [0.0, 0.0, 0.0], "acc": [0.0, 0.0, G], "mag": [0.0, H, Z], name: value}
    with pytest.raises(ValueError, match=re.escape(f"{name} must have 3 components, got shape {shape}")):
        est.update(vectors["gyr"], vectors["acc"], vectors["mag"], dt=DT)
    assert est.samples == 0 and not est.initialised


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


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("scheme", SCHEMES)
def test_the_quaternion_read_is_the_dcm_s_to_rounding(backend, scheme):
    """The DCM form carries the getters' quaternion with its attitude between corrections: after every sample it
    is the DCM's (up to the sign) to rounding, and unit."""
    data = recording(100.0)
    est = Estimator(scheme=scheme, attitude="dcm", backend=backend)
    for k in range(3_000):
        est.update(data.gyr[k], data.acc[k], data.mag[k], dt=data.dt[k])
        q, of_dcm = est.quaternion, np.ravel(K.sepahrs_quaternion_from_dcm(est.dcm.ravel(order="F")))
        assert min(np.max(np.abs(q - of_dcm)), np.max(np.abs(q + of_dcm))) <= 1e-13, k
        assert abs(np.dot(q, q) - 1) <= 1e-14, k


# ---------------------------------------------------------------- alignment (8)-(9)

@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("attitude", ATTITUDES)
def test_alignment_reproduces_the_true_attitude_and_starts_the_filter(backend, attitude):
    rng = np.random.default_rng(1)
    for _ in range(20):
        C = dcm_from_euler(rng.uniform(-np.pi, np.pi), rng.uniform(-1.4, 1.4), rng.uniform(-np.pi, np.pi))
        gyr, acc = rng.normal(0, 1, 3), G * C[:, 2]
        est = Estimator(attitude=attitude, backend=backend)
        status = est.update(gyr, acc, C @ [0.0, H, Z], dt=0.01)
        assert status == Status.OK
        assert np.max(np.abs(est.dcm - C)) <= 1e-12
        assert est.field == pytest.approx((H, Z), abs=1e-12)
        np.testing.assert_array_equal(est.bias, [0.0, 0.0, 0.0])
        m = est.state
        np.testing.assert_allclose(m["acc_lowpass"], [0.0, 0.0, G], rtol=0, atol=1e-13)  # up, in the attitude's frame
        np.testing.assert_array_equal(m["acc_lowpass_rate"], np.zeros(3))
        np.testing.assert_array_equal(m["gyr_lp"], gyr)
        np.testing.assert_array_equal(m["acc_lp"], acc)
        assert np.all(m["field_candidate"] == m["field_reference"])
        assert m["rest_time"] == m["candidate_time"] == m["disturbed_time"] == 0.0
        assert m["heading_aligned"] == 1.0 and m["interval_acc_count"] == 0.0


@pytest.mark.parametrize("backend", BACKENDS)
def test_given_field_is_the_initial_reference(backend):
    C = dcm_from_euler(0.3, 0.2, 0.1)
    est = Estimator(estimate_field=False, field_horizontal=20.0, field_up=-40.0, backend=backend)
    assert est.field == (20.0, -40.0)
    est.update([0, 0, 0], G * C[:, 2], C @ [0.0, H, Z], dt=0.01)
    assert est.field == (20.0, -40.0)
    assert np.max(np.abs(est.dcm - C)) <= 1e-12  # the alignment uses the sample's own field


@pytest.mark.parametrize("backend", BACKENDS)
def test_the_field_reference_is_learned_unless_fixed(backend):
    """A constant field 20 % stronger than the given reference is a disturbance (beyond mag_norm_th = 10 %)
    until it is adopted as the reference new_field_time = 20 s after the start (the first tau_acc = 3 s, over
    which the monitor restarts with the heading's average); with no rejection and tau_field_reference = inf the
    reference stays the given one."""
    C = dcm_from_euler(0.3, 0.2, 0.1)
    acc, mag = G * C[:, 2], C @ [0.0, 1.2 * H, 1.2 * Z]
    n = 2800  # 28 s > tau_acc + new_field_time = 23 s
    gyr, accs, mags = np.zeros((n, 3)), np.tile(acc, (n, 1)), np.tile(mag, (n, 1))
    adopting = Estimator(estimate_field=False, field_horizontal=H, field_up=Z, backend=backend)
    res = adopting.run(gyr, accs, mags, dt=DT)
    # flagged from the magnetometer channel's first run (heading_update_period = 0.5 s) on
    assert not np.any(res.status[:49] & Status.MAG_DISTURBED)
    assert np.all(res.status[52:2290] & Status.MAG_DISTURBED) and not np.any(res.status[2400:] & Status.MAG_DISTURBED)
    assert adopting.field == pytest.approx((1.2 * H, 1.2 * Z), rel=1e-6)
    fixed = Estimator(estimate_field=False, field_horizontal=H, field_up=Z, backend=backend, mag_rejection=False,
                      tau_field_reference=math.inf)
    assert not np.any(fixed.run(gyr, accs, mags, dt=DT).status & Status.MAG_DISTURBED)
    assert fixed.field == (H, Z)


# ---------------------------------------------------------------- separation over whole recordings

def up_and_bias_per_sample(est, gyr, acc, mag, dt):
    """Per sample, the up vector (column 3 of the state's DCM, exact for the DCM form; in the heading-offset form
    the whole stored 6D attitude, the quaternion [w x y z]) and the bias (N, 3)."""
    n = len(gyr)
    ups, biases = [], np.empty((n, 3))
    for k in range(n):
        est.update(gyr[k], acc[k], None if mag is None else mag[k], dt=float(np.broadcast_to(dt, n)[k]))
        heading_offset = est.params.attitude == "heading_offset"
        ups.append(est.state["attitude"][0:4] if heading_offset else est.dcm[:, 2])
        biases[k] = est.bias
    return np.array(ups), biases


def assert_separated(attitude, with_mag, without_mag):
    """The heading-offset form's 6D attitude is the 6D run's bit for bit, and so is the bias; the DCM's and the
    quaternion form's up equal it to rounding."""
    (up_9d, bias_9d), (up_6d, bias_6d) = with_mag, without_mag
    if attitude == "heading_offset":
        np.testing.assert_array_equal(up_9d, up_6d)
        np.testing.assert_array_equal(bias_9d, bias_6d)
    else:
        assert np.max(np.abs(up_9d - up_6d)) <= ROUNDING_SEPARATION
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


@pytest.mark.skipif(BROAD_TRIAL is None or not BROAD_TRIAL.is_file(),
                    reason=f"BROAD trial 32_disturbed_attached_magnet_1cm.mat not found in the BROAD folder "
                           f"({BROAD_FOLDER or 'none'}): {WHERE}")
@pytest.mark.parametrize("correction_period", [0.0, 0.05], ids=["every sample", "multi-rate"])
@pytest.mark.parametrize("scheme,attitude", SEPARATED)
def test_separated_9d_tilt_equals_6d_tilt_on_a_broad_trial_with_a_magnet(scheme, attitude, correction_period):
    trial = load_trial(BROAD_TRIAL)
    with_mag, without_mag = (up_and_bias_per_sample(Estimator(scheme=scheme, attitude=attitude,
                                                              correction_period=correction_period),
                                                    trial.gyr, trial.acc, m, trial.dt) for m in (trial.mag, None))
    assert_separated(attitude, with_mag, without_mag)


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("attitude", [a for a in ATTITUDES if "unseparated" in SCHEMES_OF_FORM[a]])
def test_unseparated_tilt_follows_the_disturbance(backend, attitude):
    """Without disturbance rejection the unseparated scheme lets the magnet tilt the estimate (by 0.5 deg
    and more here; the separated schemes' tilt is the 6D one to rounding, test_separation.py)."""
    sim = strongly_disturbed()
    with_mag, without_mag = (Estimator(scheme="unseparated", attitude=attitude, backend=backend, mag_rejection=False)
                             .run(sim.gyr, sim.acc, m, dt=DT) for m in (sim.mag, None))
    assert np.max(np.abs(with_mag.dcm[:, :, 2] - without_mag.dcm[:, :, 2])) > 5e-3


# ---------------------------------------------------------------- tunings: the kernels' formulas, the runtimes' use

def documented_tuning(params, dt, interval):
    """The tunings by the formulas documented in docs/parameters.md: the interval's end and the clip for samples of
    dt; the low-pass, the gains and thresholds for a correction interval (k = 1 - exp(-T / tau))."""
    p = params
    def lowpass(step):
        """The continuous filter's poles exp((-1 +- i) x), x = step / tau_acc, in the increment form: their product
        is 1 - c_v, their sum 2 - c_v - c_y c_x (30 digits: the differences cancel)."""
        if not p.tau_acc > 2 * step:
            return [1.0, 1.0, 1.0, 0.0]
        with mpmath.workdps(30):
            pole = mpmath.exp(mpmath.mpc(-1, 1) * mpmath.mpf(step) / mpmath.mpf(p.tau_acc))
            c_v = 1 - abs(pole) ** 2
            return [step, float((2 - c_v - 2 * pole.real) / step), float(c_v), 1.0]
    gain = (lambda tau: 1 - math.exp(-interval / tau))
    k_acc = p.gain_acc if p.use_raw_gains else gain(p.tau_acc_stage)
    k_mag = p.gain_mag if p.use_raw_gains else gain(p.tau_mag)
    k_rest = gain(p.tau_rest)
    ramp_lag = interval * (1 - k_rest) / max(k_rest, 1e-30)  # how far the rest low-pass lags a ramp, s
    dip_on = p.mag_rejection and p.mag_dip_th < math.pi / 2
    return {"dt": [dt], "interval_end": [p.correction_period - dt / 2],
            "rate_limit": [min(p.gyr_saturation, 1e6 / dt)]}, {
        "interval": [interval], "k_acc": [k_acc], "k_mag": [k_mag], "k_heading_bias": [k_mag / p.tau_heading_bias],
        "k_rest": [k_rest], "rest_drift_th": [p.rest_tilt_rate_th * p.gravity * ramp_lag],
        "k_field_reference": [gain(p.tau_field_reference)],
        "mag_norm_th": [p.mag_norm_th if p.mag_rejection else math.inf],
        "mag_sin_dip_th": [math.sin(p.mag_dip_th) if dip_on else math.inf], "acc_lowpass": lowpass(interval),
        "bias_update_end": [p.bias_update_period - interval / 2],
        "heading_update_end": [p.heading_update_period - interval / 2]}


# The low-pass's coefficients from exp, expm1 and sin: a few roundings each.
TUNING_RTOL = {"acc_lowpass": 1e-14}


def by_part(vector, layout):
    return {name: list(vector[offset:offset + size]) for name, (offset, size) in LAYOUTS[layout].items()}


TUNED_PARAMS = [dict(), dict(tau_acc=0.0), dict(tau_acc=0.02), dict(mag_rejection=False), dict(mag_dip_th=math.pi / 2),
                dict(bias_forgetting_time=1e4), dict(tau_field_reference=math.inf), dict(tau_acc_stage=math.inf),
                dict(use_raw_gains=True, gain_acc=0.2, gain_mag=0.01), dict(tau_heading_bias=80.0),
                dict(rest_tilt_rate_th=math.inf), dict(tau_rest=math.inf)]


@pytest.mark.parametrize("params", TUNED_PARAMS, ids=str)
@pytest.mark.parametrize("implementation", ["python", "c"])
def test_the_tuning_kernels_follow_the_documented_formulas(params, implementation, c_libs):
    """The two tuning kernels, Python and C, against the formulas, including the values that switch a part off
    (a low-pass of at most two samples, no rejection, a dip threshold of pi/2, infinite time constants)."""
    p = checked_params(**params)
    kernels = K if implementation == "python" else SimpleNamespace(**{
        name: c_libs["double"].kernel(name) for name in ("sepahrs_filter_sample_tuning",
                                                         "sepahrs_filter_correction_tuning")})
    for dt, interval in ((0.01, 0.1), (0.004, 0.012), (0.0035, 0.1015)):
        expected_sample, expected_correction = documented_tuning(p, dt, interval)
        got_sample = by_part(np.ravel(kernels.sepahrs_filter_sample_tuning(p, dt)), "sample_tuning")
        got_correction = by_part(np.ravel(kernels.sepahrs_filter_correction_tuning(p, interval)), "correction_tuning")
        for expected, got in ((expected_sample, got_sample), (expected_correction, got_correction)):
            assert set(got) == set(expected)
            for name, value in expected.items():
                np.testing.assert_allclose(got[name], value, rtol=TUNING_RTOL.get(name, 1e-15), atol=0, err_msg=name)


def test_the_runtime_keeps_the_tunings_of_the_last_dt_and_interval():
    """correction_period 0.05 s with dt 0.01 s, then 0.004 s: the corrections run on the sample nearest to 0.05 s
    (the first whose interval reaches 0.05 s less half a sample), each with the tuning for the interval that ends
    there; the sample tuning's interval end is per dt (the Python backend's state; the C backend takes the same
    decisions: test_backends_agree_over_1e5_samples)."""
    C = dcm_from_euler(0.3, 0.2, 0.1)
    est = Estimator(backend="python", correction_period=0.05)
    est.update([0, 0, 0], G * C[:, 2], C @ [0.0, H, Z], dt=0.01)
    interval, rest_times = 0.0, []
    for dt in [0.01] * 20 + [0.004] * 20:
        est.update([0, 0, 0], G * C[:, 2], C @ [0.0, H, Z], dt=dt)
        interval += dt
        sample, correction = documented_tuning(est.params, dt, interval)
        np.testing.assert_allclose(by_part(est._state.sample_tuning, "sample_tuning")["interval_end"],
                                   sample["interval_end"], rtol=1e-15)
        if interval >= 0.05 - dt / 2:
            rest_times.append(est.state["rest_time"][0])
            got = by_part(est._state.correction_tuning, "correction_tuning")
            for name, value in correction.items():
                np.testing.assert_allclose(got[name], value, rtol=TUNING_RTOL.get(name, 1e-15), atol=0, err_msg=name)
            interval = 0.0
    assert len(rest_times) == 5 and np.all(np.diff(rest_times) > 0.047)  # 4 intervals of 5 samples, 1 of 12


def documented_bias_update(p, tuning, memory):
    """(bias, covariance entries) after the bias's Kalman update as docs/parameters.md and derive/estimator.py
    describe it, in NumPy: the covariance grown by sigma_motion^2 t / t_forget over the time t since the last
    update (each variance while below sigma_init^2), the measurement noise s^4 / growth + s^2 of that time; in
    motion y = -turn / T + P_h L, H = P_h M (P_h = I - u u^T, M and L aimed T / 2 ahead along their rates), at
    rest y = the rest detector's rate, H = I; the innovation and the bias clipped to bias_clip."""
    t, r = by_part(tuning, "correction_tuning"), {k: np.array(v) for k, v in by_part(memory, "memory").items()}
    T, c_rate, elapsed = t["interval"][0], t["acc_lowpass"][3], r["bias_interval"][0]
    M = (r["bias_lowpass_matrix"] + T / 2 * c_rate * r["bias_lowpass_matrix_rate"]).reshape(3, 3, order="F")
    L = r["bias_lowpass"] + T / 2 * c_rate * r["bias_lowpass_rate"]
    horizontal = np.eye(3) - np.outer(r["bias_up"], r["bias_up"])
    growth = p.bias_sigma_motion**2 * elapsed / p.bias_forgetting_time
    if r["rest_time"][0] >= p.rest_min_time:
        y, H, sigma = r["gyr_lp"], np.eye(3), p.bias_sigma_rest
    else:
        y, H, sigma = -r["bias_turn"] / T + horizontal @ L, horizontal @ M, p.bias_sigma_motion
    e = r["bias_covariance"]
    P = np.array([[e[0], e[3], e[4]], [e[3], e[1], e[5]], [e[4], e[5], e[2]]])
    P += np.diag(np.where(np.diag(P) < p.bias_sigma_init**2, growth, 0.0))
    innovation = np.clip(y - H @ r["bias"], -p.bias_clip, p.bias_clip)
    gain = r["bias_weight"][0] * P @ H.T @ np.linalg.inv(H @ P @ H.T + (sigma**4 / growth + sigma**2) * np.eye(3))
    P = P - gain @ H @ P
    return np.clip(r["bias"] + gain @ innovation, -p.bias_clip, p.bias_clip), P[[0, 1, 2, 0, 0, 1], [0, 1, 2, 1, 2, 2]]


@pytest.mark.parametrize("implementation", ["python", "c"])
def test_the_bias_update_follows_the_documented_kalman_filter(implementation, c_libs):
    """The bias kernel, Python and C, against the update in NumPy, on states of a simulated recording with motion
    and a gyro bias: in motion, at rest, and with no measurement (weight 0: the covariance only grows), after 0.1,
    0.5 and 2 s since the last update; the rest of the memory unchanged and bias_interval restarted."""
    kernel = (K.sepahrs_filter_bias_updated if implementation == "python"
              else c_libs["double"].kernel("sepahrs_filter_bias_updated"))
    rec = simulate(settings(40.0, seed=3))
    est = Estimator(backend="python")
    est.run(rec.gyr, rec.acc, rec.mag, dt=DT)
    memory, tuning, layout = list(est._state.memory), est._state.correction_tuning, LAYOUTS["memory"]
    checked = 0
    for rest_time, weight, elapsed in [(0.0, 1.0, 0.5), (3.0, 1.0, 0.5), (0.0, 0.0, 0.5), (0.0, 1.0, 0.1),
                                       (3.0, 1.0, 2.0)]:
        for name, value in (("rest_time", rest_time), ("bias_weight", weight), ("bias_interval", elapsed)):
            memory[layout[name][0]] = value
        bias, covariance = documented_bias_update(est.params, tuning, memory)
        got, (status, valid) = kernel(est.params, tuning, memory)
        got = np.ravel(got)
        assert valid == 1 and status == 0
        parts = by_part(got, "memory")
        np.testing.assert_allclose(parts["bias"], bias, rtol=1e-12, atol=1e-18)
        np.testing.assert_allclose(parts["bias_covariance"], covariance, rtol=1e-12, atol=1e-22)
        assert parts["bias_interval"] == [0.0]
        unchanged = [k for k in range(len(memory)) if not any(
            layout[name][0] <= k < sum(layout[name]) for name in ("bias", "bias_covariance", "bias_interval"))]
        np.testing.assert_array_equal(got[unchanged], np.array(memory)[unchanged])
        checked += weight == 0 or not np.allclose(parts["bias"], by_part(memory, "memory")["bias"], rtol=1e-9)
    assert checked == 5  # each measurement moved the bias


def parts_per_sample(est, rec, names):
    """{name: (N + 1, size)}: the state's parts `names` before the first sample of rec and after each, est updated
    one sample at a time."""
    rows = {name: [est.state[name].copy()] for name in names}
    for k in range(len(rec.gyr)):
        est.update(rec.gyr[k], rec.acc[k], rec.mag[k], dt=DT)
        for name in names:
            rows[name].append(est.state[name].copy())
    return {name: np.array(values) for name, values in rows.items()}


def changed_at(values):
    """The samples after which a part (parts_per_sample's values) differs from its value before."""
    return np.flatnonzero(np.any(values[1:] != values[:-1], axis=1)).tolist()


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("period, every", [(0.0, 1), (0.25, 3), (0.5, 5), (1.0, 10)])
def test_the_bias_filter_updates_every_bias_update_period(backend, period, every):
    """The bias's Kalman update runs on the first correction at which bias_update_period has passed since its last
    (to within half an interval): at 100 Hz with corrections every 0.1 s, on every `every`-th correction. Only it
    changes the bias's covariance (its variances start at their largest, so they change with the first
    measurement)."""
    rec = simulate(settings(12.0, seed=4))
    est = Estimator(backend=backend, bias_update_period=period)
    changed = changed_at(parts_per_sample(est, rec, ["bias_covariance"])["bias_covariance"])
    # from the first measurement on (in motion: once the low-pass has settled, 4.5 s), on every every-th correction
    assert changed[0] % 10 == 0 and np.all(np.diff(changed) == 10 * every), changed[:12]
    assert len(changed) >= (len(rec.gyr) - 500) // (10 * every), changed


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("period, every", [(0.0, 1), (0.25, 3), (0.5, 5), (1.0, 10)])
def test_the_magnetometer_channel_runs_every_heading_update_period(backend, period, every):
    """In the heading-offset form the magnetometer channel's kernel runs on the first correction at which
    heading_update_period has passed since its last (to within half an interval): at 100 Hz with corrections every
    0.1 s, on every `every`-th correction. In motion and without a heading rate (tau_heading_bias = inf) only it
    turns the heading offset, and it restarts the corrections' sum of magnetometer samples."""
    rec = simulate(settings(12.0, seed=4))
    est = Estimator(backend=backend, heading_update_period=period, tau_heading_bias=math.inf)
    parts = parts_per_sample(est, rec, ["heading_offset", "heading_mag_count"])
    changed = changed_at(parts["heading_offset"])
    counts = parts["heading_mag_count"][1:, 0]
    # the alignment at the first sample, then every every-th correction
    assert changed[0] == 0 and np.all(np.diff(changed) == 10 * every), changed[:12]
    assert len(changed) == 1 + (len(rec.gyr) - 1) // (10 * every), changed
    assert max(counts) == every - 1 and all(counts[k] == 0 for k in changed)


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("rate", [100.0, 285.7, 1000.0, "varying"])
def test_corrections_fall_on_the_sample_nearest_to_every_period(backend, rate):
    """The corrections run every correction_period (0.1 s) to within half a sample, whatever the rounding of the
    summed dt: at 100 Hz on every 10th sample (ten steps of 0.01 s sum to 0.09999999999999999 s), at 285.7 Hz on
    every 29th (28.57 samples per period), at 1 kHz on every 100th, and with dt varying by up to 30 % between
    0.1 s less half a sample and 0.1 s plus a sample less half the previous one. The gyroscope reads zero and the bias is off, so the attitude moves only at a correction,
    toward an accelerometer that turns slowly."""
    rng = np.random.default_rng(7)
    mean_dt = 0.01 if rate == "varying" else 1 / rate
    dts = np.full(int(20 / mean_dt), mean_dt)
    if rate == "varying":
        dts *= rng.uniform(0.7, 1.3, dts.size)
    t = np.cumsum(dts)
    tilt, turn = math.radians(5.0), 0.3  # rad, rad/s
    acc = G * np.c_[math.sin(tilt) * np.cos(turn * t), math.sin(tilt) * np.sin(turn * t), np.full(t.size, math.cos(tilt))]
    q = Estimator(backend=backend, bias_clip=0.0).run(np.zeros((t.size, 3)), acc, None, dt=dts).quaternion
    corrections = np.flatnonzero(np.any(q[1:] != q[:-1], axis=1)) + 1
    intervals = np.diff(t[corrections])
    assert corrections.size >= 190
    assert np.all(intervals >= 0.1 - dts.max() / 2 - 1e-12), intervals  # a sample's rule: reach 0.1 s less dt / 2
    assert np.all(intervals < 0.1 + dts.max() - dts.min() / 2 + 1e-12), intervals  # the previous sample fell short
    if rate != "varying":
        assert set(np.diff(corrections)) == {round(0.1 * rate)}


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
    est_tau = Estimator(attitude=attitude, backend=backend, tau_mag=20.0, correction_period=0.0)  # raw: per correction
    est_raw = Estimator(attitude=attitude, use_raw_gains=True, gain_acc=k_acc, gain_mag=k_mag, backend=backend,
                        correction_period=0.0)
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


@pytest.mark.parametrize("backend", BACKENDS)
def test_the_result_derives_dcm_and_euler_on_first_access_and_is_read_only(backend):
    data = recording(30.0)
    res = Estimator(backend=backend).run(data.gyr[:500], data.acc[:500], data.mag[:500], dt=data.dt[:500])
    assert "dcm" not in vars(res) and "euler" not in vars(res)
    np.testing.assert_array_equal(res.euler, eulers_from_dcms(dcms_from_quaternions(res.quaternion)))
    np.testing.assert_array_equal(res.dcm, dcms_from_quaternions(res.quaternion))
    assert res.dcm is res.dcm and res.euler is res.euler
    assert [getattr(res, name).shape for name in ("quaternion", "dcm", "euler", "status")] == [
        (500, 4), (500, 3, 3), (500, 3), (500,)]
    assert res.status.dtype == np.int64
    for name in ("quaternion", "dcm", "euler", "status"):
        assert not getattr(res, name).flags.writeable, name
        with pytest.raises(FrozenInstanceError):
            setattr(res, name, None)


def test_dcms_from_quaternions_takes_one_quaternion_or_many():
    q = np.array([[0.9, 0.1, -0.3, 0.2], [0.5, 0.5, 0.5, 0.5]])
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    C = dcms_from_quaternions(q)
    assert C.shape == (2, 3, 3) and C.flags.c_contiguous
    np.testing.assert_array_equal(dcms_from_quaternions(q[1]), C[1])
    np.testing.assert_array_equal(dcms_from_quaternions(q.tolist()), C)


@pytest.mark.parametrize("attitude", ATTITUDES)
def test_getters_agree_between_backends(attitude):
    data = recording(30.0)
    ests = [Estimator(attitude=attitude, backend=b) for b in BACKENDS]
    for est in ests:
        est.run(data.gyr, data.acc, data.mag, dt=data.dt)
    c, py = ests
    assert np.max(np.abs(c.bias)) > 1e-4  # rad/s: the bias was estimated
    for name in ("quaternion", "dcm", "euler", "bias"):
        assert np.max(np.abs(getattr(c, name) - getattr(py, name))) <= 1e-12, name
    for name, value in c.state.items():
        assert np.max(np.abs(value - py.state[name])) <= 1e-12, name
    assert c.field == pytest.approx(py.field, abs=1e-12)
    res = c.run(data.gyr[:1], data.acc[:1], data.mag[:1], dt=0.01)
    assert np.max(np.abs(res.euler[0] - c.euler)) <= 1e-12
    assert np.max(np.abs(res.dcm[0] - c.dcm)) <= 1e-12


# ---------------------------------------------------------------- parameters: Python and C agree

def test_python_defaults_are_the_c_defaults_and_the_documented_ones():
    """Both come from the one table (derive/parameters.py): every field of sepahrs_default_params equals the
    Python default, and a few are checked against the documented values."""
    c, p = c_backend.default_c_params(), Params()
    for name, (kind, *_) in PARAMETERS.items():
        python_value = CHOICES[kind].index(getattr(p, name)) if kind in CHOICES else getattr(p, name)
        assert getattr(c, name) == python_value, name
    assert [name for name, _ in c._fields_] == list(PARAMETERS)
    assert (p.scheme, p.attitude, p.tau_acc, p.tau_acc_stage, p.tau_mag, p.bias_sigma_motion, p.bias_clip) == (
        "orthogonal", "heading_offset", 3.0, 0.01, 20.0, math.radians(0.1), math.radians(2))
    assert (p.acc_rejection, p.acc_max, p.mag_rejection, p.mag_norm_th, p.mag_dip_th, p.correction_period) == (
        math.inf, 160.0, True, 0.1, math.radians(10), 0.1)


INVALID_PARAMS = [
    dict(scheme="columns", attitude="quaternion"), dict(scheme="kalman"), dict(attitude="euler"),
    dict(tau_acc=-1.0), dict(tau_acc=math.inf), dict(tau_acc=math.nan), dict(tau_acc_stage=0.0),
    dict(tau_mag=-1.0), dict(tau_acc_stage=math.nan),
    dict(use_raw_gains=True, gain_acc=0.01, gain_mag=math.nan), dict(use_raw_gains=True, gain_acc=math.inf),
    dict(use_raw_gains=True, gain_acc=-0.01), dict(use_raw_gains=True, gain_mag=1.5),
    dict(bias_sigma_motion=0.0), dict(bias_forgetting_time=math.inf), dict(bias_sigma_init=math.nan),
    dict(bias_clip=-1e-3), dict(bias_clip=math.nan), dict(tau_rest=0.0), dict(rest_gyr_th=-1.0),
    dict(rest_acc_th=math.nan), dict(rest_min_time=0.0), dict(bias_sigma_rest=-1.0),
    dict(mag_norm_th=0.0), dict(mag_dip_th=0.0), dict(tau_field_reference=0.0), dict(new_field_time=0.0),
    dict(max_rejection_time=-1.0), dict(long_rejection_weight=1.5), dict(long_rejection_weight=math.nan),
    dict(estimate_field=False, field_horizontal=0.0, field_up=-40.0),
    dict(estimate_field=False, field_horizontal=-20.0, field_up=-40.0),
    dict(estimate_field=False, field_horizontal=math.nan, field_up=-40.0),
    dict(estimate_field=False, field_horizontal=20.0, field_up=math.inf),
    dict(gravity=0.0), dict(gravity=math.inf), dict(gravity=math.nan),
    dict(acc_rejection=0.0), dict(acc_rejection=math.nan), dict(acc_max=0.0), dict(acc_max=math.nan),
    dict(mag_min_horizontal=1.0), dict(mag_min_horizontal=-0.1), dict(mag_min_horizontal=math.nan),
    dict(gyr_saturation=0.0), dict(gyr_saturation=math.nan), dict(dt_max=-1.0), dict(dt_max=math.nan),
    dict(correction_period=-0.1), dict(correction_period=math.inf),
]
VALID_EDGE_PARAMS = [
    dict(tau_acc_stage=math.inf, tau_mag=math.inf), dict(acc_rejection=math.inf), dict(gyr_saturation=math.inf),
    dict(acc_max=math.inf),
    dict(dt_max=math.inf), dict(mag_min_horizontal=0.0), dict(estimate_field=False, field_horizontal=20.0, field_up=0.0),
    dict(tau_acc=0.0), dict(use_raw_gains=True, gain_acc=0.01, gain_mag=0.0),
    dict(use_raw_gains=True, gain_acc=1.0, gain_mag=1.0), dict(scheme="columns", attitude="dcm"),
    dict(use_raw_gains=False, gain_acc=math.nan, gain_mag=-1.0),  # the raw gains apply only with use_raw_gains
    dict(estimate_field=True, field_horizontal=-1.0),  # the given field applies only without estimate_field
    dict(bias_clip=0.0, rest_min_time=math.inf, rest_gyr_th=0.0, rest_acc_th=0.0),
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


def test_the_c_and_python_checks_name_the_same_parameter():
    """sepahrs_params_problem (the name) and params_problem (a message) are generated from the same rows: the same
    first parameter."""
    from sepahrs.generated.python.model import params_problem
    for params in INVALID_PARAMS:
        p = Params(**params)
        c_problem = c_backend.library().sepahrs_params_problem(c_backend.c_params(p)).decode()
        assert params_problem(p).split()[0] == c_problem, params


@pytest.mark.parametrize("scheme,forms", [("columns", "'dcm'"), ("unseparated", "'dcm' or 'quaternion'")])
def test_a_scheme_the_default_form_does_not_keep_names_the_forms_that_do(scheme, forms):
    """The default heading-offset form keeps the orthogonal scheme alone: another scheme names the forms it needs."""
    with pytest.raises(ValueError, match=f"scheme '{scheme}' needs attitude {forms} "):
        Estimator(scheme=scheme)
    assert Estimator(scheme=scheme, attitude="dcm").params.scheme == scheme


def test_an_unknown_parameter_is_a_type_error_naming_it():
    with pytest.raises(TypeError, match="tau_accel"):
        Estimator(tau_accel=3.0)


@pytest.mark.parametrize("name,value,accepted", [
    ("mag_rejection", "no", False), ("mag_rejection", "off", False), ("mag_rejection", "false", False),
    ("mag_rejection", "0", False), ("mag_rejection", 0, False), ("mag_rejection", "YES", True),
    ("mag_rejection", True, True), ("tau_mag", "12.5", 12.5), ("tau_mag", 7, 7.0)])
def test_values_are_converted_to_their_parameter_s_type(name, value, accepted):
    assert getattr(Estimator(**{name: value}).params, name) == accepted


@pytest.mark.parametrize("name,value", [("mag_rejection", "maybe"), ("mag_rejection", 2), ("tau_mag", "abc"),
                                        ("tau_acc", None), ("tau_mag", True), ("scheme", "kalman"),
                                        ("estimate_field", 0.5)])
def test_a_value_of_the_wrong_type_is_refused_naming_its_parameter(name, value):
    with pytest.raises(ValueError, match=name):
        Estimator(**{name: value})
