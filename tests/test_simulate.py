"""The simulator against its known truth: exact kinematics, sensor models, dipole field, noise statistics."""
from dataclasses import replace

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from sepahrs.generated.python import paper
from sepahrs.tools.metrics import quaternion_product
from sepahrs.tools.simulate import (MagnetPass, SimulationSettings, dipole_field, magnet_positions, simulate,
                                      without_disturbance)

ROUNDING = 1e-12


def noise_free(settings):
    """`settings` without any sensor error."""
    return replace(settings, gyr_noise_density=0.0, gyr_bias=(0.0, 0.0, 0.0), gyr_bias_walk=0.0,
                   gyr_bias_drift=(0.0, 0.0, 0.0), gyr_bias_steps=(), acc_noise_density=0.0, mag_noise_density=0.0,
                   mag_hard_iron=(0.0, 0.0, 0.0), mag_soft_iron=SimulationSettings().mag_soft_iron)


def short(settings=SimulationSettings(), duration=5.0):
    return replace(settings, duration=duration)


def same_rotation(q_a, q_b):
    """max over rows of min(|q_a - q_b|, |q_a + q_b|): q and -q are the same rotation."""
    return float(np.max(np.minimum(np.linalg.norm(q_a - q_b, axis=1), np.linalg.norm(q_a + q_b, axis=1))))


def test_noise_free_gyro_integrates_back_to_the_true_quaternion():
    recording = simulate(noise_free(short(SimulationSettings(initial_quaternion=(0.9, 0.1, -0.3, 0.2)))))
    q = [recording.quaternion_true[0]]
    for gyr in recording.gyr[1:]:
        q.append(np.ravel(paper.sepahrs_quaternion_step_exact(q[-1], gyr, 1.0 / recording.rate)))
    assert same_rotation(np.array(q), recording.quaternion_true) < 1e-11
    assert np.degrees(np.max(np.abs(recording.gyr))) > 10.0  # it did rotate


def test_noise_free_gyro_integrates_back_to_the_true_dcm():
    recording = simulate(noise_free(short()))
    C = recording.dcm_true[0]
    for gyr, C_true in zip(recording.gyr[1:], recording.dcm_true[1:]):
        C = paper.sepahrs_dcm_step_exact(C, gyr, 1.0 / recording.rate)
        assert np.max(np.abs(C - C_true)) < 1e-11


def test_dcm_is_the_transposed_rotation_of_the_quaternion():
    recording = simulate(short())
    w, x, y, z = recording.quaternion_true.T
    rotation = Rotation.from_quat(np.column_stack([x, y, z, w])).as_matrix()
    assert np.max(np.abs(recording.dcm_true - np.swapaxes(rotation, 1, 2))) < ROUNDING
    assert np.max(np.abs(np.linalg.norm(recording.quaternion_true, axis=1) - 1.0)) < ROUNDING


TILTED = (0.9, 0.1, -0.3, 0.2)  # an initial attitude off every axis
DEG = np.pi / 180.0


def turned_in_n(q0, rate_n, t):
    """(N, 4) exp(ω_n t / 2) ⊗ q0: q0 turned about the fixed ENU axis of rate_n (rad/s) for the times t."""
    angle = np.linalg.norm(rate_n) * np.asarray(t)
    axis = np.asarray(rate_n) / np.linalg.norm(rate_n)
    turn = np.column_stack([np.cos(angle / 2), np.sin(angle / 2)[:, None] * axis])
    return quaternion_product(turn, np.asarray(q0) / np.linalg.norm(q0))


@pytest.mark.parametrize("rate_n", [(0.0, 0.0, 10 * DEG), (0.3 * DEG, 0.0, 0.0), (0.2, -0.1, 0.3)],
                         ids=["turntable", "roll-about-east", "oblique"])
def test_constant_rotation_without_random_motion_is_a_pure_rotation_about_the_axis_in_n(rate_n):
    settings = replace(noise_free(short(SimulationSettings(initial_quaternion=TILTED), duration=60.0)),
                       rotation_rms=0.0, translation_rms=0.0, constant_rotation=rate_n)
    recording = simulate(settings)
    assert same_rotation(recording.quaternion_true, turned_in_n(TILTED, rate_n, recording.t)) < 1e-11
    rate_b = np.einsum("nij,j->ni", recording.dcm_true[:-1], rate_n)  # C_{k-1} ω_n, constant in n
    assert np.max(np.abs(recording.gyr[1:] - rate_b)) < ROUNDING


def test_turntable_turns_the_true_heading_at_the_set_rate():
    rate = 3 * DEG  # rad/s about up
    settings = replace(noise_free(short(SimulationSettings(initial_quaternion=TILTED), duration=100.0)),
                       rotation_rms=0.0, translation_rms=0.0, constant_rotation=(0.0, 0.0, rate))
    recording = simulate(settings)
    C = recording.dcm_true
    heading = np.unwrap(np.arctan2(C[:, 1, 0], C[:, 1, 1]))  # (2) inverted, as the estimator's euler
    tilt = C[:, :, 2]  # the up vector in body axes does not move
    assert np.max(np.abs(heading - heading[0] + rate * recording.t)) < 1e-10  # heading is clockwise from north
    assert np.max(np.abs(tilt - tilt[0])) < 1e-12


def specific_force_n(recording):
    """(N, 3) m/s², the accelerometer samples in n: C^T acc."""
    return np.einsum("nji,nj->ni", recording.dcm_true, recording.acc)


def test_constant_rotation_adds_its_body_rate_to_the_random_motion_and_integrates_exactly():
    rate_n = (0.0, 0.5 * DEG, 2 * DEG)
    settings = noise_free(short(SimulationSettings(initial_quaternion=TILTED), duration=20.0))
    turning, plain = simulate(replace(settings, constant_rotation=rate_n)), simulate(settings)
    rate_b = np.einsum("nij,j->ni", turning.dcm_true[:-1], rate_n)
    assert np.max(np.abs(turning.gyr[1:] - plain.gyr[1:] - rate_b)) < ROUNDING
    q = [turning.quaternion_true[0]]
    for gyr in turning.gyr[1:]:
        q.append(np.ravel(paper.sepahrs_quaternion_step_exact(q[-1], gyr, 1.0 / turning.rate)))
    assert same_rotation(np.array(q), turning.quaternion_true) < 1e-11
    assert np.array_equal(turning.position, plain.position)  # the same translation: the same specific force in n
    assert np.max(np.abs(specific_force_n(turning) - specific_force_n(plain))) < ROUNDING


def test_still_intervals_stop_the_constant_rotation_too():
    settings = replace(noise_free(short(duration=30.0)), constant_rotation=(0.0, 0.0, 5 * DEG), still=((10.0, 20.0),))
    recording, plain = simulate(settings), simulate(replace(settings, constant_rotation=(0.0, 0.0, 0.0)))
    inside = recording.still & np.roll(recording.still, 1)  # the intervals (t_{k-1}, t_k] held still
    assert inside.sum() > 900 and np.all(recording.gyr[inside] == 0.0)
    turning = np.linalg.norm(recording.gyr - plain.gyr, axis=1)[1:][recording.t[1:] < 8.0]
    assert np.allclose(turning, 5 * DEG, rtol=1e-12)  # |C ω_n| before the ramp


def test_zero_options_leave_the_recording_identical():
    settings = replace(short(), gyr_bias_walk=1e-3, still=((2.0, 3.5),), magnets=(MagnetPass(t_start=1.0, t_end=4.0),))
    plain = simulate(settings)
    zeros = simulate(replace(settings, constant_rotation=(0.0, 0.0, 0.0), gyr_bias_drift=(0.0, 0.0, 0.0),
                             gyr_bias_steps=((2.0, (0.0, 0.0, 0.0)),), body_fields=((1.0, 2.0, (0.0, 0.0, 0.0)),)))
    for name in ("gyr", "acc", "mag", "quaternion_true", "dcm_true", "gyr_bias", "position", "mag_disturbance"):
        assert np.array_equal(getattr(plain, name), getattr(zeros, name)), name


def test_accelerometer_at_rest_reads_g_along_up():
    settings = SimulationSettings()
    recording = simulate(noise_free(short(replace(settings, translation_rms=0.0))))
    assert np.max(np.abs(recording.acc - settings.g * recording.dcm_true[:, :, 2])) < ROUNDING
    assert np.max(np.abs(recording.position)) == 0.0


def test_translation_above_the_nyquist_rate_keeps_its_rms_and_aliases():
    settings = replace(noise_free(short(duration=60.0)), rotation_rms=0.0, translation_rms=10.0,
                       translation_band=(60.0, 80.0))  # sampled at 100 Hz: seen at 20-40 Hz
    recording = simulate(settings)
    linear = recording.acc - [0.0, 0.0, settings.g]  # the attitude stays the identity
    assert np.sqrt(np.mean(np.sum(linear ** 2, axis=1))) == pytest.approx(10.0, rel=0.05)
    power = np.abs(np.fft.rfft(linear, axis=0)) ** 2
    frequency = np.fft.rfftfreq(len(linear), 1.0 / settings.rate)
    assert power[(frequency >= 20.0) & (frequency <= 40.0)].sum() > 0.99 * power.sum()


def test_accelerometer_adds_the_second_derivative_of_the_position():
    recording = simulate(noise_free(short(replace(SimulationSettings(), translation_rms=2.0))))
    dt = 1.0 / recording.rate
    acc_n = np.einsum("nji,nj->ni", recording.dcm_true, recording.acc)  # C^T f_b
    linear_n = acc_n - [0.0, 0.0, recording.settings.g]
    finite_difference = (recording.position[2:] - 2 * recording.position[1:-1] + recording.position[:-2]) / dt ** 2
    assert np.max(np.abs(linear_n[1:-1] - finite_difference)) < 1e-3 * np.max(np.abs(linear_n))
    assert np.max(np.linalg.norm(linear_n, axis=1)) > 1.0


def test_magnetometer_reads_the_earth_field_without_disturbance():
    settings = noise_free(short())
    recording = simulate(settings)
    expected = np.einsum("nij,j->ni", recording.dcm_true, [0.0, settings.field_h, settings.field_z])
    assert np.max(np.abs(recording.mag - expected)) < ROUNDING
    assert not recording.disturbed.any()


def test_magnetometer_applies_soft_and_hard_iron():
    soft, hard = np.array([[1.1, 0.05, 0.0], [0.05, 0.9, 0.02], [0.0, 0.02, 1.03]]), np.array([3.0, -2.0, 5.0])
    settings = replace(noise_free(short()), mag_soft_iron=tuple(map(tuple, soft)), mag_hard_iron=tuple(hard))
    recording = simulate(settings)
    field_b = np.einsum("nij,j->ni", recording.dcm_true, [0.0, settings.field_h, settings.field_z])
    assert np.max(np.abs(recording.mag - (field_b @ soft.T + hard))) < ROUNDING


def test_body_field_adds_a_field_fixed_in_body_axes_during_its_episode():
    field_b = (30.0, -20.0, 10.0)  # µT
    settings = replace(noise_free(short()), mag_hard_iron=(3.0, -2.0, 5.0), body_fields=((1.0, 4.0, field_b),),
                       mag_soft_iron=((1.1, 0.05, 0.0), (0.05, 0.9, 0.02), (0.0, 0.02, 1.03)))
    attached, clean = simulate(settings), simulate(without_disturbance(settings))
    present = (attached.t >= 1.0) & (attached.t <= 4.0)
    assert np.max(np.abs((attached.mag - clean.mag)[present] - field_b)) < ROUNDING  # after the soft iron, as h
    assert np.array_equal(attached.mag[~present], clean.mag[~present])
    field_n = np.einsum("nji,j->ni", attached.dcm_true, field_b)  # C^T b
    assert np.max(np.abs(attached.mag_disturbance[present] - field_n[present])) < ROUNDING
    assert np.all(attached.mag_disturbance[~present] == 0.0)
    assert np.array_equal(attached.disturbed, present)
    for name in ("gyr", "acc", "quaternion_true", "position"):
        assert np.array_equal(getattr(attached, name), getattr(clean, name)), name


def test_dipole_field_on_axis_and_on_the_equator():
    moment = np.array([0.0, 0.0, 2.0])  # A·m²
    on_axis = dipole_field([[0.0, 0.0, 0.5]], moment)[0]
    equator = dipole_field([[0.5, 0.0, 0.0]], moment)[0]
    assert on_axis == pytest.approx([0.0, 0.0, 1e-7 * 2 * 2.0 / 0.5 ** 3 * 1e6], abs=1e-12)  # µT
    assert equator == pytest.approx([0.0, 0.0, -1e-7 * 2.0 / 0.5 ** 3 * 1e6], abs=1e-12)


def test_dipole_field_matches_the_formula_and_decays_as_inverse_cube():
    rng = np.random.default_rng(1)
    r, moment = rng.normal(size=(20, 3)), rng.normal(size=3)
    distance = np.linalg.norm(r, axis=1, keepdims=True)
    r_hat = r / distance
    formula = 1e-7 * (3 * r_hat * (r_hat @ moment)[:, None] - moment) / distance ** 3 * 1e6
    assert np.max(np.abs(dipole_field(r, moment) - formula)) < 1e-12 * np.max(np.abs(formula))
    assert np.max(np.abs(dipole_field(2.0 * r, moment) * 8.0 - formula)) < 1e-12 * np.max(np.abs(formula))


def test_magnet_adds_its_dipole_field_at_the_moving_sensor_during_its_episode():
    magnet = MagnetPass(t_start=1.0, t_end=4.0)
    settings = replace(noise_free(short()), translation_rms=1.0, magnets=(magnet,))
    disturbed, clean = simulate(settings), simulate(without_disturbance(settings))
    present = (disturbed.t >= 1.0) & (disturbed.t <= 4.0)
    offset = disturbed.position[present] - magnet_positions(magnet, disturbed.t[present])
    expected = np.einsum("nij,nj->ni", disturbed.dcm_true[present], dipole_field(offset, magnet.moment))
    assert np.max(np.abs((disturbed.mag - clean.mag)[present] - expected)) < ROUNDING
    assert np.all(disturbed.mag[~present] == clean.mag[~present])
    assert np.all(disturbed.mag_disturbance[~present] == 0.0)


def test_disturbed_marks_the_samples_where_the_magnet_field_exceeds_the_threshold():
    settings = replace(short(duration=10.0), magnets=(MagnetPass(t_start=2.0, t_end=8.0),))
    recording = simulate(settings)
    earth = np.hypot(settings.field_h, settings.field_z)
    expected = np.linalg.norm(recording.mag_disturbance, axis=1) > settings.disturbance_threshold * earth
    assert np.array_equal(recording.disturbed, expected)
    assert recording.disturbed.any() and not recording.disturbed[recording.t < 2.0].any()
    assert not recording.disturbed[recording.t > 8.0].any()


def test_removing_the_magnets_keeps_every_other_sample_identical():
    settings = replace(short(), magnets=(MagnetPass(t_start=1.0, t_end=4.0),))
    disturbed, clean = simulate(settings), simulate(without_disturbance(settings))
    for name in ("t", "gyr", "acc", "quaternion_true", "gyr_bias", "position"):
        assert np.array_equal(getattr(disturbed, name), getattr(clean, name)), name
    assert not np.array_equal(disturbed.mag, clean.mag)


def test_gyroscope_bias_starts_at_its_setting_and_walks_with_the_set_density():
    walk, rate = 2e-3, 100.0  # rad/s/√s, Hz
    settings = replace(noise_free(short(duration=200.0)), gyr_bias=(0.01, -0.02, 0.03), gyr_bias_walk=walk)
    recording = simulate(settings)
    clean = simulate(noise_free(short(duration=200.0)))
    assert np.array_equal(recording.gyr_bias[0], [0.01, -0.02, 0.03])
    assert np.max(np.abs(recording.gyr - clean.gyr - recording.gyr_bias)) < ROUNDING
    increments = np.diff(recording.gyr_bias, axis=0)
    assert np.std(increments) == pytest.approx(walk * np.sqrt(1.0 / rate), rel=0.03)
    assert abs(np.mean(increments)) < 4 * walk * np.sqrt(1.0 / rate) / np.sqrt(increments.size)


def test_gyroscope_bias_jumps_by_each_step_from_its_time_on():
    steps = ((1.5, (0.01, 0.0, -0.02)), (3.0, (0.0, 0.005, 0.02)))  # (s, rad/s)
    settings = replace(noise_free(short()), gyr_bias=(0.001, 0.002, 0.003), gyr_bias_steps=steps)
    recording, clean = simulate(settings), simulate(noise_free(short()))
    expected = np.array([0.001, 0.002, 0.003]) + sum((recording.t >= t)[:, None] * np.array(jump) for t, jump in steps)
    assert np.max(np.abs(recording.gyr_bias - expected)) < ROUNDING
    assert np.max(np.abs(recording.gyr - clean.gyr - recording.gyr_bias)) < ROUNDING
    assert np.array_equal(recording.gyr_bias[recording.t < 1.5], np.tile([0.001, 0.002, 0.003], (150, 1)))


def test_gyroscope_bias_drifts_linearly_on_top_of_its_random_walk():
    drift = (1e-4, -2e-4, 3e-5)  # rad/s per s
    walking = replace(short(duration=20.0), gyr_bias=(0.01, 0.0, 0.0), gyr_bias_walk=1e-3)
    drifting = simulate(replace(walking, gyr_bias_drift=drift))
    walk = simulate(walking).gyr_bias
    assert np.max(np.abs(drifting.gyr_bias - walk - np.outer(drifting.t, drift))) < ROUNDING
    for name in ("acc", "mag", "quaternion_true"):  # the bias leaves every other stream as it was
        assert np.array_equal(getattr(drifting, name), getattr(simulate(walking), name)), name


@pytest.mark.parametrize("sensor, density_name", [("gyr", "gyr_noise_density"), ("acc", "acc_noise_density"),
                                                   ("mag", "mag_noise_density")])
def test_white_noise_has_the_set_density(sensor, density_name):
    settings = short(duration=100.0)
    noise = getattr(simulate(settings), sensor) - getattr(simulate(replace(settings, **{density_name: 0.0})), sensor)
    assert np.std(noise) == pytest.approx(getattr(settings, density_name) * np.sqrt(settings.rate), rel=0.03)


def test_body_rate_has_the_set_rms():
    settings = noise_free(short(duration=600.0))
    rates = simulate(settings).gyr
    assert np.sqrt(np.mean(np.sum(rates ** 2, axis=1))) == pytest.approx(settings.rotation_rms, rel=0.1)


def test_same_seed_same_recording_other_seed_other_recording():
    settings = replace(short(), magnets=(MagnetPass(t_start=1.0, t_end=4.0),))
    first, again, other = simulate(settings), simulate(settings), simulate(replace(settings, seed=1))
    for name in ("gyr", "acc", "mag", "quaternion_true"):
        assert np.array_equal(getattr(first, name), getattr(again, name)), name
        assert not np.allclose(getattr(first, name), getattr(other, name)), name


def test_sample_times_and_rate():
    recording = simulate(replace(short(duration=2.0), rate=50.0))
    assert recording.rate == 50.0
    assert np.allclose(recording.t, np.arange(101) / 50.0, rtol=0, atol=ROUNDING)


@pytest.mark.parametrize("change, message", [
    (dict(duration=0.0), "duration"), (dict(rate=-1.0), "rate"), (dict(rotation_band=(0.5, 0.1)), "rotation_band"),
    (dict(magnets=(MagnetPass(t_start=3.0, t_end=3.0),)), "magnet 0"),
    (dict(initial_quaternion=(0.0, 0.0, 0.0, 0.0)), "initial_quaternion"),
    (dict(constant_rotation=(0.0, 1.0)), "constant_rotation"), (dict(gyr_bias_drift=(1.0,)), "gyr_bias_drift"),
    (dict(gyr_bias_steps=((1.0, (0.0, 0.1)),)), "gyr_bias_steps 0"),
    (dict(body_fields=((2.0, 2.0, (0.0, 0.0, 1.0)),)), "body field 0: t_end"),
    (dict(body_fields=((1.0, 2.0, (0.0, 1.0)),)), "body field 0: the field")])
def test_settings_out_of_range_are_refused_by_name(change, message):
    with pytest.raises(ValueError, match=message):
        simulate(replace(SimulationSettings(), **change))
