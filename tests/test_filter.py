"""The filter beyond the paper on simulated recordings with known truth (runtime/simulate.py):
gyro bias recovered at rest and kept in motion, a magnet's pass flagged with the heading held,
a short start-up transient, and the accelerometer low-pass against linear acceleration."""
import math
from dataclasses import replace

import numpy as np
import pytest

from sepahrs.runtime import Estimator, Status
from sepahrs.tools.metrics import error_angles
from sepahrs.runtime.params import PAPER_MODE
from sepahrs.tools.simulate import MagnetPass, SimulationSettings, simulate

DT = 0.01
BIAS = np.radians([0.5, -0.3, 0.4])  # rad/s
SCHEMES = [("orthogonal", "dcm"), ("orthogonal", "quaternion"), ("columns", "dcm")]


def errors_deg(result, recording):
    """{"inclination", "heading"}: (N,) errors in degrees against the truth (BROAD's metric)."""
    return {name: np.degrees(angles) for name, angles in error_angles(result.quaternion,
                                                                       recording.quaternion_true).items()}


def rms(x):
    return float(np.sqrt(np.mean(np.square(x))))


# ---------------------------------------------------------------- (a) gyro bias

BIAS_TOLERANCE = 0.05  # deg/s per axis


@pytest.mark.parametrize("scheme,attitude", SCHEMES)
def test_gyro_bias_is_recovered_at_rest_and_kept_in_motion(scheme, attitude):
    """120 s: still during 5-35 s, then motion. At rest the bias filter takes the low-passed rate
    (bias_sigma_rest = 0.03 deg/s: 30 s of rest bring it within 0.05 deg/s per axis); the 85 s of motion
    that follow keep it there (the accelerometer observes the horizontal part at each time)."""
    still = (5.0, 35.0)
    recording = simulate(SimulationSettings(duration=120.0, seed=1, gyr_bias=tuple(BIAS), still=(still,)))
    est = Estimator(scheme=scheme, attitude=attitude)
    end_of_rest = int(round(still[1] / DT))
    res = est.run(recording.gyr[:end_of_rest], recording.acc[:end_of_rest], recording.mag[:end_of_rest], dt=DT)
    assert np.all(np.abs(np.degrees(est.bias - BIAS)) < BIAS_TOLERANCE), np.degrees(est.bias - BIAS)
    at_rest = (res.status & Status.AT_REST) != 0
    assert np.mean(at_rest[recording.still[:end_of_rest]]) > 0.8  # most of the still samples are detected
    est.run(recording.gyr[end_of_rest:], recording.acc[end_of_rest:], recording.mag[end_of_rest:], dt=DT)
    error = np.degrees(est.bias - BIAS)
    up = recording.dcm_true[-1][:, 2]
    assert np.all(np.abs(error) < BIAS_TOLERANCE), error
    assert np.linalg.norm(error - np.dot(error, up) * up) < BIAS_TOLERANCE


def test_rest_detection_has_few_false_alarms_in_motion():
    recording = simulate(SimulationSettings(duration=120.0, seed=1, gyr_bias=tuple(BIAS), still=((5.0, 35.0),)))
    res = Estimator().run(recording.gyr, recording.acc, recording.mag, dt=DT)
    at_rest = (res.status & Status.AT_REST) != 0
    moving = recording.t > 40.0
    assert np.mean(at_rest[moving]) < 0.01


def test_without_bias_estimation_the_bias_stays_zero_and_the_tilt_suffers():
    recording = simulate(SimulationSettings(duration=120.0, seed=1, gyr_bias=tuple(BIAS), still=((5.0, 35.0),)))
    results = {}
    for name, kw in (("estimated", {}), ("off", dict(bias_clip=0.0))):
        est = Estimator(**kw)
        results[name] = errors_deg(est.run(recording.gyr, recording.acc, recording.mag, dt=DT), recording)
        if name == "off":
            np.testing.assert_array_equal(est.bias, [0.0, 0.0, 0.0])
    after_rest = recording.t > 40.0
    assert rms(results["estimated"]["inclination"][after_rest]) < 0.5 * rms(results["off"]["inclination"][after_rest])


@pytest.mark.parametrize("still", [(), ((5.0, 35.0),)], ids=["motion", "rest then motion"])
def test_bias_updates_every_half_second_learn_the_bias_as_updates_at_every_correction(still):
    """The default bias_update_period (0.5 s) against a Kalman update at every correction (0.1 s), 240 s of
    motion with a bias of 0.5, -0.3 and 0.4 deg/s, with and without 30 s of rest first: the bias's error over
    time and the tilt's stay within 10 % (the measurement in motion is seen through the accelerometer low-pass,
    tau_acc = 3 s, and at rest through the rest detector's, tau_rest = 0.5 s: measurements 0.1 s apart add
    little), and the bias ends within 0.02 deg/s per axis in both."""
    rec = simulate(SimulationSettings(duration=240.0, seed=5, gyr_bias=tuple(BIAS), still=still))
    bias_error, tilt = {}, {}
    for period in (0.0, 0.5):
        result = Estimator(bias_update_period=period).run(rec.gyr, rec.acc, rec.mag, dt=DT)
        error = np.degrees(result.bias - BIAS)
        assert np.all(np.abs(error[-1]) < 0.02), (period, error[-1])
        bias_error[period] = rms(np.linalg.norm(error[rec.t > 10.0], axis=1))
        tilt[period] = rms(errors_deg(result, rec)["inclination"][rec.t > 10.0])
    assert bias_error[0.5] <= 1.1 * bias_error[0.0], bias_error
    assert tilt[0.5] <= 1.1 * tilt[0.0], tilt


def test_the_heading_from_half_second_means_is_the_heading_of_a_stage_at_every_correction():
    """The default heading_update_period (0.5 s) against the magnetometer channel at every correction (0 s), 120 s
    of motion with ten times the default magnetometer noise (3 uT per sample): the heading's RMS error within
    10 %. The channel runs on the mean of the samples the corrections summed in the navigation frame; the
    magnetometer read once every 0.5 s instead, so that the channel sees one sample, has over twice the error."""
    rec = simulate(SimulationSettings(duration=120.0, seed=6, mag_noise_density=0.3))
    one_sample = np.full_like(rec.mag, np.nan)
    one_sample[::50] = rec.mag[::50]
    heading = {}
    for name, period, mag in (("every correction", 0.0, rec.mag), ("means", 0.5, rec.mag),
                              ("one sample", 0.5, one_sample)):
        result = Estimator(heading_update_period=period).run(rec.gyr, rec.acc, mag, dt=DT)
        heading[name] = rms(errors_deg(result, rec)["heading"][rec.t > 10.0])
    assert heading["means"] <= 1.1 * heading["every correction"], heading
    assert heading["one sample"] >= 2.0 * heading["means"], heading


# ---------------------------------------------------------------- (b) magnetic disturbance

HEADING_BOUND = 3.0  # deg, during the magnet's pass


@pytest.fixture(scope="module")
def magnet_pass():
    """60 s with a magnet (4.2 A m^2) carried past the sensor at 20 cm during 20-35 s."""
    return simulate(SimulationSettings(duration=60.0, seed=0, magnets=(MagnetPass(t_start=20.0, t_end=35.0),)))


@pytest.mark.parametrize("scheme,attitude", SCHEMES + [("unseparated", "dcm")])
def test_a_magnet_pass_is_flagged_and_the_heading_held(magnet_pass, scheme, attitude):
    recording = magnet_pass
    earth = math.hypot(recording.settings.field_h, recording.settings.field_z)
    strong = np.linalg.norm(recording.mag_disturbance, axis=1) > 0.2 * earth  # beyond mag_norm_th = 0.1
    present = (recording.t >= 20.0) & (recording.t <= 35.0)
    res = Estimator(scheme=scheme, attitude=attitude).run(recording.gyr, recording.acc, recording.mag, dt=DT)
    flagged = (res.status & Status.MAG_DISTURBED) != 0
    assert strong.sum() > 300
    assert np.mean(flagged[strong]) > 0.8
    assert np.mean(flagged[~present]) < 0.01
    heading = errors_deg(res, recording)["heading"]
    assert np.max(heading[present]) < HEADING_BOUND
    unrejected = Estimator(scheme=scheme, attitude=attitude, mag_rejection=False).run(
        recording.gyr, recording.acc, recording.mag, dt=DT)
    assert not np.any(unrejected.status & Status.MAG_DISTURBED)
    assert np.max(errors_deg(unrejected, recording)["heading"][present]) > 2 * HEADING_BOUND


# ---------------------------------------------------------------- (c) initial alignment

@pytest.mark.parametrize("scheme,attitude", SCHEMES + [("unseparated", "quaternion")])
@pytest.mark.parametrize("seed", [0, 1])
def test_start_up_transient_is_shorter_than_3_s(scheme, attitude, seed):
    """Ideal-ish sensors (a tenth of the default noise), moving from the first sample: from 3 s on
    the tilt error stays below 1 deg and the heading error below 2 deg."""
    defaults = SimulationSettings()
    recording = simulate(SimulationSettings(
        duration=20.0, seed=seed, initial_quaternion=(0.8, 0.3, -0.4, 0.3), translation_rms=0.1,
        gyr_noise_density=0.1 * defaults.gyr_noise_density, acc_noise_density=0.1 * defaults.acc_noise_density,
        mag_noise_density=0.1 * defaults.mag_noise_density))
    res = Estimator(scheme=scheme, attitude=attitude).run(recording.gyr, recording.acc, recording.mag, dt=DT)
    errors = errors_deg(res, recording)
    settled = recording.t >= 3.0
    assert np.max(errors["inclination"][settled]) < 1.0
    assert np.max(errors["heading"][settled]) < 2.0
    assert not np.any(res.status & (Status.MAG_DISTURBED | Status.AT_REST | Status.ACC_REJECTED))


# ---------------------------------------------------------------- (d) the accelerometer low-pass

@pytest.mark.parametrize("seed", [0, 1, 2])
def test_low_pass_cuts_the_tilt_error_of_linear_acceleration(seed):
    """3 m/s^2 RMS of zero-mean linear acceleration (0.2-1 Hz): the low-pass in the gyro-propagated frame
    (tau_acc = 3 s) averages it out; the paper's plain filter (tau 3 s on the raw accelerometer) cannot."""
    recording = simulate(SimulationSettings(duration=60.0, seed=seed, translation_rms=3.0))
    after_start = recording.t > 10.0
    tilt = {name: rms(errors_deg(Estimator(**kw).run(recording.gyr, recording.acc, recording.mag, dt=DT),
                                 recording)["inclination"][after_start])
            for name, kw in (("low-pass", {}), ("paper", PAPER_MODE))}
    assert tilt["low-pass"] < 0.4 * tilt["paper"], tilt
    assert tilt["low-pass"] < 0.6


def test_simulated_still_intervals_hold_the_sensor_still():
    """The simulator's still option (runtime/simulate.py): rate and linear acceleration exactly zero
    inside, smooth outside; the acceleration is the second derivative of the position."""
    settings = SimulationSettings(duration=30.0, still=((5.0, 10.0), (15.0, 20.0)), gyr_noise_density=0.0,
                                  acc_noise_density=0.0, translation_rms=2.0)
    recording = simulate(settings)
    inside = recording.still
    assert inside.sum() == 2 * 501
    np.testing.assert_array_equal(recording.gyr[inside & np.roll(inside, 1)], 0.0)
    linear = np.einsum("nji,nj->ni", recording.dcm_true, recording.acc) - [0.0, 0.0, settings.g]
    assert np.max(np.abs(linear[inside])) < 1e-12
    p = recording.position
    second_difference = (p[2:] - 2 * p[1:-1] + p[:-2]) / DT**2
    ramp = settings.still_ramp
    kinks = [t + offset for interval in settings.still for t in interval for offset in (-ramp, 0.0, ramp)]
    smooth = np.min(np.abs(recording.t[1:-1, None] - np.array(kinks)), axis=1) > 1.5 * DT  # the jerk jumps there
    assert np.max(np.abs(second_difference - linear[1:-1])[smooth]) < 2e-3
    assert np.max(np.abs(linear)) > 1.0
    with pytest.raises(ValueError, match="still intervals 0 and 1"):
        simulate(replace(settings, still=((5.0, 10.0), (11.0, 20.0))))


# ---------------------------------------------------------------- (e) multi-rate: interval means and the lead

def layout(name, **parts):
    """A layout's vector from its parts by name (zeros where not given)."""
    from sepahrs.generated.python.model import LAYOUTS
    vector = np.zeros(sum(size for _, size in LAYOUTS[name].values()))
    for part, value in parts.items():
        offset, size = LAYOUTS[name][part]
        vector[offset:offset + size] = np.ravel(value)
    return vector


def part_of(vector, name, part):
    from sepahrs.generated.python.model import LAYOUTS
    offset, size = LAYOUTS[name][part]
    return np.asarray(vector, dtype=float)[offset:offset + size]


def identity_attitude(attitude):
    return np.eye(3).ravel() if attitude == "dcm" else [1.0, 0.0, 0.0, 0.0, 0, 0, 0, 0, 0]


@pytest.mark.parametrize("attitude", ["dcm", "quaternion"])
@pytest.mark.parametrize("acc", [[0.3, -0.1, 9.7], [np.nan, 0.0, 9.7]], ids=["valid", "invalid"])
def test_the_prediction_adds_each_sample_to_the_interval_sums(attitude, acc):
    """[sum of (gyr - bias) dt, sum of the valid acc in the navigation frame of the stepped attitude, their count]
    grow by the sample (an invalid acc adds nothing); the attitude does not depend on the sums."""
    from sepahrs.generated.python import filter as K
    from sepahrs.runtime.params import checked_params
    rng = np.random.default_rng(3)
    p = checked_params(attitude=attitude)
    bias, gyr, dt = rng.normal(0, 0.01, 3), rng.normal(0, 1, 3), 0.004
    valid = float(np.all(np.isfinite(acc)))
    sums = dict(interval_rotation=rng.normal(0, 0.01, 3), interval_acc=[1.0, 2.0, 29.0], interval_acc_count=[3.0])
    motion = layout("motion", attitude=identity_attitude(attitude), **sums)
    memory = layout("memory", bias=bias, heading_aligned=[1.0])
    sample = layout("sample", gyr=gyr, acc=acc, dt=[dt])
    predict = getattr(K, f"sepahrs_filter_predict_{attitude}")
    out, _ = predict(p, K.sepahrs_filter_sample_tuning(p, dt), sample, motion, memory)
    stepped = part_of(out, "motion", "attitude")
    C = (stepped.reshape(3, 3, order="F") if attitude == "dcm"
         else np.asarray(K.sepahrs_dcm_from_quaternion(stepped[0:4])))
    expected = {"interval_rotation": sums["interval_rotation"] + (gyr - bias) * dt,
                "interval_acc": np.add(sums["interval_acc"], C.T @ np.nan_to_num(acc) * valid),
                "interval_acc_count": [3.0 + valid]}
    for name, value in expected.items():
        np.testing.assert_allclose(part_of(out, "motion", name), value, rtol=0, atol=1e-15, err_msg=name)
    empty, _ = predict(p, K.sepahrs_filter_sample_tuning(p, dt), sample,
                       layout("motion", attitude=identity_attitude(attitude)), memory)
    for name in ("attitude", "quaternion"):
        np.testing.assert_array_equal(part_of(empty, "motion", name), part_of(out, "motion", name), err_msg=name)


@pytest.mark.parametrize("gaps", [(), (3, 4, 5, 17)], ids=["every sample", "with gaps"])
def test_the_correction_carries_the_mean_of_the_interval_s_magnetometer_samples_to_its_end(gaps):
    """28 samples at 285.7 Hz turning at 300 deg/s about a tilted body axis (0.52 rad over the interval), each
    magnetometer sample the field in the body axes of the attitude the prediction stepped to it, some missing: the
    correction's sum for the magnetometer channel, in the navigation frame of the attitude it leaves, is the field
    within 0.03 deg, its mean of the samples since the rotation last exceeded mag_mean_rotation (0.1 rad). The
    mean of the whole interval (mag_mean_rotation = inf), turned by its mean rotation since, is over 0.2 deg off:
    the spread of the rotations shrinks it across the axis."""
    from sepahrs.runtime.params import checked_params
    assert error_of_the_mean(gaps, checked_params()) < 0.03
    assert error_of_the_mean(gaps, checked_params(mag_mean_rotation=math.inf)) > 0.2


def error_of_the_mean(gaps, p):
    """The angle (deg) between the field and the correction's sum in the case of the test above."""
    from sepahrs.generated.python import filter as K
    n, dt, g, field = 28, 0.0035, 9.81, np.array([0.0, 20.0, -40.0])
    gyr = np.radians(300.0) * np.array([0.6, 0.0, 0.8])
    motion = layout("motion", attitude=[1.0, 0, 0, 0, 0, 0, 0, 0, 0], quaternion=[1.0, 0, 0, 0])
    memory = random_memory(np.random.default_rng(6), np.zeros(3), acc_lowpass=[0.0, 0.0, g],
                           acc_lowpass_rate=np.zeros(3), tilt_time=[100.0], rest_time=[0.0], heading_offset=[1.0, 0.0],
                           soft_iron=[1.0, 1.0, 1.0, 0.0, 0.0, 0.0], field_reference=[20.0, -40.0],
                           field_candidate=[20.0, -40.0])
    tuning = K.sepahrs_filter_sample_tuning(p, dt)
    for k in range(n):
        def predicted(acc, mag, valid):
            sample = layout("sample", gyr=gyr, acc=acc, mag=mag, mag_valid=[valid], dt=[dt])
            return K.sepahrs_filter_predict_heading_offset(p, tuning, sample, motion, memory)[0]
        stepped = predicted(np.zeros(3), np.zeros(3), 0.0)  # the step alone: it does not depend on the samples
        C = np.asarray(K.sepahrs_dcm_from_quaternion(part_of(stepped, "motion", "attitude")[0:4]))
        motion = predicted(C @ [0.0, 0.0, g], np.zeros(3) if k in gaps else C @ field, float(k not in gaps))
    _, corrected, _ = K.sepahrs_filter_correct_heading_offset_orthogonal(
        p, K.sepahrs_filter_correction_tuning(p, n * dt), motion, memory)
    summed = part_of(corrected, "memory", "heading_mag_sum")
    assert part_of(corrected, "memory", "heading_mag_count")[0] == 1.0
    return math.degrees(math.acos(min(1.0, summed @ field / np.linalg.norm(summed) / np.linalg.norm(field))))


@pytest.mark.parametrize("turn", [0.09, 0.11], ids=["within", "beyond"])
def test_the_prediction_restarts_the_magnetometer_s_mean_beyond_mag_mean_rotation(turn):
    """With the interval's rotation `turn` rad (about x) past the mean's first sample after the step, the
    magnetometer sample joins the mean (within mag_mean_rotation, 0.1 rad), or starts it anew (beyond); a missing
    sample changes nothing."""
    from sepahrs.generated.python import filter as K
    from sepahrs.runtime.params import checked_params
    p = checked_params()
    dt, gyr, start = 0.01, np.array([1.0, 0.0, 0.0]), np.array([0.02, 0.0, 0.0])
    before = dict(interval_rotation=start + [turn - 0.01, 0.0, 0.0], interval_mag=[40.0, 2.0, -90.0],
                  interval_mag_count=[2.0], interval_mag_rotation=[0.07, 0.0, 0.0], interval_mag_start=start)
    motion = layout("motion", attitude=[1.0, 0, 0, 0, 0, 0, 0, 0, 0], quaternion=[1.0, 0, 0, 0], **before)
    memory = layout("memory", heading_aligned=[1.0], soft_iron=[1.0, 1.0, 1.0, 0.0, 0.0, 0.0])
    mag = np.array([21.0, 0.5, -44.0])
    rotation = start + [turn, 0.0, 0.0]
    expected = ({"interval_mag": np.add(before["interval_mag"], mag), "interval_mag_count": [3.0],
                 "interval_mag_rotation": np.add(before["interval_mag_rotation"], rotation),
                 "interval_mag_start": start} if turn < p.mag_mean_rotation else
                {"interval_mag": mag, "interval_mag_count": [1.0], "interval_mag_rotation": rotation,
                 "interval_mag_start": rotation})
    tuning = K.sepahrs_filter_sample_tuning(p, dt)
    out, _ = K.sepahrs_filter_predict_heading_offset(
        p, tuning, layout("sample", gyr=gyr, acc=[0.0, 0.0, 9.81], mag=mag, mag_valid=[1.0], dt=[dt]), motion, memory)
    missing, _ = K.sepahrs_filter_predict_heading_offset(
        p, tuning, layout("sample", gyr=gyr, acc=[0.0, 0.0, 9.81], dt=[dt]), motion, memory)
    for name, value in expected.items():
        np.testing.assert_allclose(part_of(out, "motion", name), value, rtol=0, atol=1e-15, err_msg=name)
        np.testing.assert_array_equal(part_of(missing, "motion", name), before.get(name), err_msg=name)


def random_memory(rng, bias, **parts):
    """A rest detector and field monitor state, a low-pass near up, and the given parts."""
    return layout("memory", **dict(dict(bias=bias, gyr_lp=rng.normal(0, 0.01, 3), acc_lp=[0.05, 0.1, 9.79],
                                        rest_time=[0.7], field_reference=[19.0, -47.0], field_candidate=[19.0, -47.0],
                                        heading_aligned=[1.0], acc_lowpass=[0.1, -0.2, 9.8],
                                        acc_lowpass_rate=rng.normal(0, 0.05, 3)), **parts))


@pytest.mark.parametrize("count", [4, 0])
def test_the_rest_detector_runs_on_the_interval_means_and_the_sums_restart(count):
    """The rest detector's low-passes follow the interval's mean rate (sum / T + bias) and mean acc (sum / count);
    an interval without an accelerometer sample holds them and the rest timer restarts; the sums come back 0."""
    from sepahrs.generated.python import filter as K
    from sepahrs.runtime.params import checked_params
    rng = np.random.default_rng(4)
    p = checked_params()
    T, bias = 0.1, rng.normal(0, 0.01, 3)
    mean_rate, mean_acc = rng.normal(0, 0.01, 3), np.array([0.02, 0.12, 9.8])
    motion = layout("motion", attitude=np.eye(3).ravel(), interval_rotation=(mean_rate - bias) * T,
                    interval_acc=mean_acc * count, interval_acc_count=[count], interval_mag=[38.0, 0.0, -94.0],
                    interval_mag_count=[2.0])
    memory = random_memory(rng, bias)
    motion_next, memory_next, _ = K.sepahrs_filter_correct_dcm_orthogonal(p, K.sepahrs_filter_correction_tuning(p, T),
                                                                          motion, memory)
    k_rest = 1 - math.exp(-T / p.tau_rest)
    gyr_lp, acc_lp = (part_of(memory, "memory", name) for name in ("gyr_lp", "acc_lp"))
    if count:
        np.testing.assert_allclose(part_of(memory_next, "memory", "gyr_lp"),
                                   gyr_lp + k_rest * (mean_rate - gyr_lp), rtol=0, atol=1e-15)
        np.testing.assert_allclose(part_of(memory_next, "memory", "acc_lp"),
                                   acc_lp + k_rest * (mean_acc - acc_lp), rtol=0, atol=1e-13)
        assert part_of(memory_next, "memory", "rest_time")[0] == pytest.approx(0.7 + T, abs=1e-15)
    else:
        np.testing.assert_array_equal(part_of(memory_next, "memory", "gyr_lp"), gyr_lp)
        np.testing.assert_array_equal(part_of(memory_next, "memory", "acc_lp"), acc_lp)
        assert part_of(memory_next, "memory", "rest_time")[0] == 0.0
    for name in ("interval_rotation", "interval_acc", "interval_acc_count", "interval_mag", "interval_mag_count",
                 "interval_mag_rotation", "interval_mag_start"):
        np.testing.assert_array_equal(part_of(motion_next, "motion", name), 0.0, err_msg=name)


@pytest.mark.parametrize("attitude", ["dcm", "quaternion"])
@pytest.mark.parametrize("tau_acc", [3.0, 0.0], ids=["low-pass", "no low-pass"])
def test_the_accelerometer_stage_aims_at_the_middle_of_the_next_interval(attitude, tau_acc):
    """With a full accelerometer stage (tau_acc_stage << T) the corrected up is the low-pass output, stepped on the
    interval's mean acc, extrapolated T / 2 along its rate, y + (T / 2) v: the hold until the next correction is
    centred on the low-pass; without a low-pass (c_rate = 0) it is the interval's mean itself."""
    from sepahrs.generated.python import filter as K
    from sepahrs.runtime.params import checked_params
    rng = np.random.default_rng(5)
    p = checked_params(attitude=attitude, tau_acc=tau_acc, tau_acc_stage=1e-6)
    T = 0.1
    y, v, mean = np.array([0.1, -0.2, 9.8]), rng.normal(0, 0.05, 3), np.array([0.05, 0.1, 9.8])
    motion = layout("motion", attitude=identity_attitude(attitude), interval_acc=10 * mean,
                    interval_acc_count=[10.0])  # ten accelerometer samples
    correct = getattr(K, f"sepahrs_filter_correct_{attitude}_orthogonal")
    memory = random_memory(rng, np.zeros(3), acc_lowpass=y, acc_lowpass_rate=v, tilt_time=[10.0])
    tuning = K.sepahrs_filter_correction_tuning(p, T)
    motion_next, _, _ = correct(p, tuning, motion, memory)
    x = part_of(motion_next, "motion", "attitude")
    C = x.reshape(3, 3, order="F") if attitude == "dcm" else np.asarray(K.sepahrs_dcm_from_quaternion(x[0:4]))
    if tau_acc > 0:  # the low-pass's step at the interval's rate
        c_y, c_x, c_v, _ = part_of(tuning, "correction_tuning", "acc_lowpass")
        v = v + c_x * (mean - y) - c_v * v
        y = y + c_y * v
    target = y + (T / 2) * v if tau_acc > 0 else mean
    # the DCM stage with K_a = I sets c3 onto a / |a|; the quaternion stage turns by the error's rotation
    # vector, exact to first order (2e-5 here, for a 1.3 deg error; the lead itself moves the target 3e-4)
    tolerance = 1e-12 if attitude == "dcm" else 5e-5
    np.testing.assert_allclose(C[:, 2], target / np.linalg.norm(target), rtol=0, atol=tolerance)
    if tau_acc > 0:
        assert np.linalg.norm(target / np.linalg.norm(target) - y / np.linalg.norm(y)) > 2e-4


def lowpass_gain(coefficients, step, frequency, samples_per_step=1):
    """|H| at `frequency` [Hz] of the low-pass v' = v + c_x (a - y) - c_v v, y' = y + c_y v' stepped every `step`
    s on the mean of `samples_per_step` equally spaced samples."""
    c_y, c_x, c_v = coefficients[:3]
    A = np.array([[1 - c_y * c_x, c_y * (1 - c_v)], [-c_x, 1 - c_v]])
    z = np.exp(2j * np.pi * frequency * step)
    mean = np.mean(np.exp(-2j * np.pi * frequency * step / samples_per_step * np.arange(samples_per_step)))
    return abs(np.linalg.solve(z * np.eye(2) - A, [c_y * c_x, c_x])[0] * z * mean)


def test_the_low_pass_at_the_corrections_keeps_the_continuous_filters_response():
    """The accelerometer low-pass stepped once per correction (0.1 s) on the interval's mean of ten samples has the
    continuous 2nd-order Butterworth's gain (cutoff sqrt(2) / (2 pi tau_acc)) within 1 % from 0.02 to 0.5 Hz,
    where linear acceleration is averaged out: its poles are the continuous filter's. Semi-implicit Euler's
    coefficients at that step (2 T / tau^2, 2 T / tau) are 3 % high there."""
    from sepahrs.generated.python import filter as K
    from sepahrs.runtime.params import checked_params
    p, T = checked_params(), 0.1
    coefficients = part_of(K.sepahrs_filter_correction_tuning(p, T), "correction_tuning", "acc_lowpass")
    natural = math.sqrt(2) / p.tau_acc

    def continuous(frequency):
        w = 2 * np.pi * frequency
        return natural**2 / abs(natural**2 - w**2 + 2j * w * natural / math.sqrt(2))

    for frequency in (0.02, 0.05, 0.1, 0.2, 0.5):
        assert lowpass_gain(coefficients, T, frequency, 10) == pytest.approx(continuous(frequency), rel=0.01), frequency
    euler = [T, 2 * T / p.tau_acc**2, 2 * T / p.tau_acc]
    assert lowpass_gain(euler, T, 0.2, 10) > 1.02 * continuous(0.2)


def test_corrections_at_10_hz_keep_the_accuracy_of_corrections_on_every_sample():
    """The default correction_period (0.1 s) against corrections on every sample, on a recording with motion,
    gyro bias and a magnet pass: the inclination and heading RMS errors stay within 10 % (the interval means and
    the lead make up for the hold; measured: see the assertion's message)."""
    rec = simulate(SimulationSettings(duration=120.0, gyr_bias=tuple(BIAS), magnets=(MagnetPass(),), seed=2))
    errors = {period: errors_deg(Estimator(correction_period=period).run(rec.gyr, rec.acc, rec.mag, dt=DT), rec)
              for period in (0.0, 0.1)}
    ratios = {name: rms(errors[0.1][name]) / rms(errors[0.0][name]) for name in ("inclination", "heading")}
    assert all(ratio <= 1.1 for ratio in ratios.values()), ratios


@pytest.mark.parametrize("seed", range(5))
def test_the_heading_alignment_is_the_paper_s_alignment_about_the_estimated_up(seed):
    """The filter's alignment (8)-(9) for ENU's references is the general one of the paper (dcm_from_accel_mag,
    through the canonical transform (5)) to the bit, with column 3 the estimated up."""
    from sepahrs.generated.python import filter as K
    from sepahrs.generated.python import paper
    from sepahrs.runtime.params import checked_params
    rng = np.random.default_rng(seed)
    C = np.asarray(K.sepahrs_dcm_from_euler(rng.uniform(-1.0, 1.0, 3)))
    up, mag = C[:, 2], C @ [0.0, 19.0, -47.0] + rng.normal(0, 2.0, 3)
    motion = layout("motion", attitude=C.ravel(order="F"))
    motion_next, _, outcome = K.sepahrs_filter_align_heading_dcm(
        checked_params(), layout("sample", mag=mag, mag_valid=[1.0], dt=[0.01]), motion,
        layout("memory", soft_iron=[1.0, 1.0, 1.0, 0.0, 0.0, 0.0]))  # no magnetometer calibration (W = I, h = 0)
    expected, _ = paper.sepahrs_dcm_from_accel_mag(up, mag)
    aligned = part_of(motion_next, "motion", "attitude").reshape(3, 3, order="F")
    assert outcome[1] == 1.0
    np.testing.assert_array_equal(aligned[:, :2], np.asarray(expected)[:, :2])
    np.testing.assert_array_equal(aligned[:, 2], up)
