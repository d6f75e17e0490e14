"""Bad input gets the defined result of runtime/c/sepahrs.h, identically in both backends:
the right status flags, a state that does not depend on the garbage (an invalid vector counts
as no measurement), and never a NaN or non-orthonormal state."""
import ctypes
import math

import numpy as np
import pytest

from sepahrs.generated.python import filter as K
from sepahrs.generated.python import paper
from sepahrs.generated.python.model import FILTER_KERNELS, LAYOUTS
from sepahrs.runtime import Estimator, Status, c_backend
from sepahrs.runtime.params import PAPER_MODE, Params

BACKENDS = ["c", "python"]
ATTITUDES = ["dcm", "quaternion", "heading_offset"]
COMBINATIONS = [("unseparated", "dcm"), ("columns", "dcm"), ("orthogonal", "dcm"),
                ("unseparated", "quaternion"), ("orthogonal", "quaternion")]
G, H, Z = 9.81, 19.0, -47.0
DT = 0.01
GYR = [0.05, -0.02, 0.1]
C0 = np.asarray(K.sepahrs_dcm_from_euler([0.3, 0.2, -0.1]))
ACC0, MAG0 = G * C0[:, 2], C0 @ [0.0, H, Z]
NAN, INF = math.nan, math.inf
ZERO = [0.0, 0.0, 0.0]


def aligned_estimator(backend, attitude="dcm", scheme="orthogonal", **kw):
    """An estimator aligned by (8)-(9) at C0 from noise-free samples; corrections, and the magnetometer channel, on
    every sample unless correction_period and heading_update_period are given (each sample's decisions then reach
    its own correction)."""
    kw.setdefault("correction_period", 0.0)
    kw.setdefault("heading_update_period", 0.0)
    est = Estimator(scheme=scheme, attitude=attitude, backend=backend, **kw)
    assert est.update([0.0, 0.0, 0.0], ACC0, MAG0, dt=DT) == Status.OK
    return est


def gain(tau):
    """K = k I of a time constant (the paper's update kernels take 3x3 gains)."""
    return (1 - math.exp(-DT / tau)) * np.eye(3)


def quaternion_of(form, x):
    return np.ravel(K.sepahrs_quaternion_from_dcm(x) if form == "dcm" else x)


def state_of(est):
    """(quaternion, bias, every part of the state) of an estimator."""
    return est.quaternion, est.bias, np.concatenate(list(est.state.values()))


def layout_vector(est, layout):
    return np.concatenate([est.state[name] for name in LAYOUTS[layout]])


def filter_step(est, gyr, acc, mag):
    """(quaternion, bias, state) after the sequence the runtime documents, on the generated kernels: the sample's
    prediction, then its corrections (correction_period 0), the bias's update if it is due and the magnetometer
    channel's kernel where the form has one (heading_update_period 0); a magnetometer reading that is not finite
    is none."""
    p = est.params
    kernels = {role: getattr(K, name) for role, name in FILTER_KERNELS[(p.attitude, p.scheme)].items()}
    mag_valid = mag is not None and bool(np.all(np.isfinite(mag)))
    sample = list(gyr) + list(acc) + (list(mag) if mag_valid else ZERO) + [float(mag_valid), DT]
    sample_tuning = K.sepahrs_filter_sample_tuning(p, DT)
    motion, _ = kernels["predict"](p, sample_tuning, sample, layout_vector(est, "motion"),
                                   layout_vector(est, "memory"))
    correction_tuning = K.sepahrs_filter_correction_tuning(p, DT)
    motion, memory, _ = kernels["correct"](p, correction_tuning, motion, layout_vector(est, "memory"))
    bias_due = (memory[LAYOUTS["memory"]["bias_interval"][0]]
                >= correction_tuning[LAYOUTS["correction_tuning"]["bias_update_end"][0]])
    if bias_due:
        memory, _ = K.sepahrs_filter_bias_updated(p, correction_tuning, memory)
    if "correct_heading" in kernels:
        heading_tuning = K.sepahrs_filter_correction_tuning(p, memory[LAYOUTS["memory"]["heading_interval"][0]])
        motion, memory, _ = kernels["correct_heading"](p, heading_tuning, motion, memory)
    start, size = LAYOUTS["motion"]["quaternion"]
    if p.attitude == "dcm":  # the runtime's, after a correction (the quaternion forms' kernels set it)
        motion[start:start + size] = quaternion_of("dcm", np.array(motion[0:9]).reshape(3, 3, order="F"))
    offset = LAYOUTS["memory"]["bias"][0]
    return np.array(motion[start:start + size]), np.array(memory[offset:offset + 3]), np.array(motion + memory)


def assert_state(est, expected):
    for got, wanted, name in zip(state_of(est), expected, ("quaternion", "bias", "state")):
        assert np.max(np.abs(got - wanted)) <= 1e-12, name


def assert_unchanged(est, before):
    for got, wanted in zip(state_of(est), before):
        np.testing.assert_array_equal(got, wanted)


def direction_at(angle, axis, reference):
    """A unit vector at `angle` rad from `reference`, turned toward `axis`."""
    r = reference / np.linalg.norm(reference)
    normal = np.cross(r, axis)
    normal /= np.linalg.norm(normal)
    return math.cos(angle) * r + math.sin(angle) * np.cross(normal, r)


# ---------------------------------------------------------------- gyroscope and dt: the sample is rejected

@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("gyr", [[NAN, 0, 0], [0, INF, 0], [0, 0, -INF]], ids=str)
def test_non_finite_gyroscope_rejects_the_sample(backend, gyr):
    est = aligned_estimator(backend)
    before = state_of(est)
    assert est.update(gyr, ACC0, MAG0, dt=DT) == Status.SAMPLE_REJECTED
    assert_unchanged(est, before)


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("dt", [0.0, -0.01, NAN, INF, 1.0 + 1e-9], ids=str)
def test_bad_dt_rejects_the_sample(backend, dt):
    est = aligned_estimator(backend)
    before = state_of(est)
    assert est.update(GYR, ACC0, MAG0, dt=dt) == Status.SAMPLE_REJECTED
    assert_unchanged(est, before)


@pytest.mark.parametrize("backend", BACKENDS)
def test_dt_max_itself_is_accepted(backend):
    est = aligned_estimator(backend, dt_max=DT)
    assert est.update(GYR, ACC0, MAG0, dt=DT) == Status.OK


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("attitude", ATTITUDES)
@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_saturated_gyroscope_is_clipped(backend, attitude, sign):
    est = aligned_estimator(backend, attitude, mag_rejection=False)  # a 20 deg step: the field looks disturbed
    expected = filter_step(est, [sign * 34.9, 0.1, -0.2], ACC0, MAG0)
    assert est.update([sign * 50.0, 0.1, -0.2], ACC0, MAG0, dt=DT) == Status.GYR_SATURATED
    assert_state(est, expected)


# ---------------------------------------------------------------- accelerometer: no accelerometer stage

INVALID_ACC = {"nan": [NAN, 0.0, G], "inf": [0.0, INF, 0.0], "zero": [0.0, 0.0, 0.0], "tiny": [1e-13, 0.0, 0.0],
               "overflow": 1e160 * ACC0}


@pytest.mark.parametrize("backend", BACKENDS)
def test_a_saturated_gyroscope_teaches_the_bias_nothing(backend):
    """1 s of a gyroscope at 1e6 rad/s (clipped: GYR_SATURATED) in the middle of 60 s of motion with a bias: no
    interval with a clipped step is a bias measurement, and neither is a bias period that holds one, so the bias
    after the burst is the bias before it, bit for bit (the integrated rotation, the low-passes carried by it and
    the accelerometer stage's turn are then not the body's); after the gap it ends the filter restarts, keeping it."""
    from sepahrs.tools.simulate import SimulationSettings, simulate
    rec = simulate(SimulationSettings(duration=60.0, seed=6, gyr_bias=tuple(np.radians([0.4, -0.3, 0.5]))))
    gyr = rec.gyr.copy()
    burst = slice(4000, 4100)
    gyr[burst] = 1e6
    est = Estimator(backend=backend)
    est.run(gyr[:burst.start], rec.acc[:burst.start], rec.mag[:burst.start], dt=DT)
    before = est.bias.copy()
    statuses = est.run(gyr[burst], rec.acc[burst], rec.mag[burst], dt=DT).status
    assert np.all(statuses & Status.GYR_SATURATED)
    np.testing.assert_array_equal(est.bias, before)
    assert est.update(rec.gyr[burst.stop], rec.acc[burst.stop], rec.mag[burst.stop], dt=DT) & Status.RESTARTED
    np.testing.assert_array_equal(est.bias, before)


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("attitude", ATTITUDES)
@pytest.mark.parametrize("case", INVALID_ACC)
def test_an_invalid_accelerometer_counts_as_none_and_the_magnetometer_still_corrects(backend, attitude, case):
    """Whatever the garbage, the state is the one of a zero accelerometer (no information), and the heading is
    still corrected (it differs from the state without the magnetometer sample)."""
    est, zero, no_mag = (aligned_estimator(backend, attitude) for _ in range(3))
    assert est.update(GYR, INVALID_ACC[case], MAG0, dt=DT) == Status.ACC_REJECTED
    zero.update(GYR, ZERO, MAG0, dt=DT)
    no_mag.update(GYR, INVALID_ACC[case], None, dt=DT)
    assert_unchanged(est, state_of(zero))
    assert np.max(np.abs(est.quaternion - no_mag.quaternion)) > 1e-9


@pytest.mark.parametrize("backend", BACKENDS)
def test_accelerometer_beyond_acc_max_is_invalid(backend):
    est = aligned_estimator(backend)
    assert est.update(GYR, [0.0, -160.5, 9.0], MAG0, dt=DT) == Status.ACC_REJECTED
    assert est.update(GYR, [0.0, 159.5, 9.0], MAG0, dt=DT) == Status.OK
    unbounded = aligned_estimator(backend, acc_max=INF)
    assert unbounded.update(GYR, 1e150 * ACC0, MAG0, dt=DT) == Status.OK
    assert unbounded.update(GYR, 1e160 * ACC0, MAG0, dt=DT) == Status.ACC_REJECTED  # |a|^2 overflows


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("scale", [0.4, 2.0, 3.0])
def test_accelerometer_far_from_g_is_used_by_default(backend, scale):
    est = aligned_estimator(backend)
    expected = filter_step(est, GYR, scale * ACC0, MAG0)
    assert est.update(GYR, scale * ACC0, MAG0, dt=DT) == Status.OK
    assert_state(est, expected)


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("attitude", ATTITUDES)
@pytest.mark.parametrize("scale", [0.4, 2.0])
def test_gated_accelerometer_skips_the_stage_but_feeds_the_low_pass(backend, attitude, scale):
    """Gated (acc_rejection 0.5): the state is exactly that of a filter without an accelerometer stage
    (tau_acc_stage = inf, which also stops the bias integral), whose low-pass takes the sample; an invalid
    sample's low-pass differs (in the start's first tau_acc s the low-pass is the mean of the samples so far,
    with no rate)."""
    est = aligned_estimator(backend, attitude, acc_rejection=0.5)
    without_stage = aligned_estimator(backend, attitude, tau_acc_stage=INF)
    invalid = aligned_estimator(backend, attitude, acc_rejection=0.5)
    assert est.update(GYR, scale * ACC0, MAG0, dt=DT) == Status.ACC_REJECTED
    assert without_stage.update(GYR, scale * ACC0, MAG0, dt=DT) == Status.OK
    invalid.update(GYR, ZERO, MAG0, dt=DT)
    assert_unchanged(est, state_of(without_stage))
    assert np.max(np.abs(est.state["acc_lowpass"] - invalid.state["acc_lowpass"])) > 1.0


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("scale", [0.55, 1.45])
def test_accelerometer_within_the_rejection_band_is_used(backend, scale):
    est = aligned_estimator(backend, acc_rejection=0.5)
    expected = filter_step(est, GYR, scale * ACC0, MAG0)
    assert est.update(GYR, scale * ACC0, MAG0, dt=DT) == Status.OK
    assert_state(est, expected)


# ---------------------------------------------------------------- magnetometer: no magnetometer stage

@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("attitude", ATTITUDES)
@pytest.mark.parametrize("mag", [None, [NAN, 0.0, 0.0], [0.0, INF, 0.0], [-INF, NAN, 1.0]], ids=str)
def test_a_missing_magnetometer_is_the_kernels_sample_without_one(backend, attitude, mag):
    est = aligned_estimator(backend, attitude)
    expected = filter_step(est, GYR, ACC0, None)
    assert est.update(GYR, ACC0, mag, dt=DT) == Status.MAG_MISSING
    assert_state(est, expected)


UNINFORMATIVE_MAG = {
    "zero": np.zeros(3), "tiny": [1e-13, 0.0, 0.0], "along up": 3.0 * ACC0, "along down": -ACC0,
    "5 deg from up": 50.0 * direction_at(math.radians(5.0), [1.0, 0.0, 0.0], ACC0),
    "overflow": 1e200 * MAG0,
}


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("attitude", ATTITUDES)
@pytest.mark.parametrize("case", UNINFORMATIVE_MAG)
def test_magnetometer_without_heading_information_is_rejected(backend, attitude, case):
    """No magnetometer stage: the state is the one without a magnetometer sample."""
    est, without = aligned_estimator(backend, attitude), aligned_estimator(backend, attitude)
    assert est.update(GYR, ACC0, UNINFORMATIVE_MAG[case], dt=DT) == Status.MAG_REJECTED
    without.update(GYR, ACC0, None, dt=DT)
    assert_unchanged(est, state_of(without))


@pytest.mark.parametrize("backend", BACKENDS)
def test_the_magnetometer_is_checked_against_the_estimated_up(backend):
    """Once initialised the up vector is the estimate's, so it is checked without an accelerometer too."""
    est = aligned_estimator(backend, mag_rejection=False)
    assert est.update(GYR, [NAN, 0.0, 0.0], 3.0 * ACC0, dt=DT) == Status.ACC_REJECTED | Status.MAG_REJECTED
    tilted = 50.0 * direction_at(math.radians(7.0), [1.0, 0.0, 0.0], est.dcm[:, 2])  # sin 7 deg = 0.12 > 0.1
    assert est.update(GYR, [NAN, 0.0, 0.0], tilted, dt=DT) == Status.ACC_REJECTED


@pytest.mark.parametrize("backend", BACKENDS)
def test_magnetometer_beyond_the_minimum_angle_is_used(backend):
    est = aligned_estimator(backend, mag_rejection=False)
    mag = 50.0 * direction_at(math.radians(7.0), [1.0, 0.0, 0.0], ACC0)  # sin 7 deg = 0.12 > 0.1
    expected = filter_step(est, GYR, ACC0, mag)
    assert est.update(GYR, ACC0, mag, dt=DT) == Status.OK
    assert_state(est, expected)


@pytest.mark.parametrize("backend", BACKENDS)
def test_with_multi_rate_corrections_the_mean_of_the_interval_s_magnetometer_samples_is_checked(backend):
    """Corrections on every 3rd sample (correction_period 0.03 s, dt 0.01 s): the correction takes the mean of the
    interval's magnetometer samples, not its latest, and checks that: a mean along up is flagged at the
    correction, which then has no magnetometer stage; a missing sample is left out of the mean, and an interval
    without one has no stage."""
    def run(mags):
        est = aligned_estimator(backend, correction_period=0.03, mag_rejection=False)
        return est, [est.update(GYR, ACC0, m, dt=DT) for m in mags]

    along_up, tilted, other = 3.0 * ACC0, C0 @ [5.0, H, Z], C0 @ [-3.0, H, Z]
    without, status = run([None, None, None])
    assert status == [Status.MAG_MISSING] * 3
    est, status = run([along_up, None, along_up])
    assert status == [Status.OK, Status.MAG_MISSING, Status.MAG_REJECTED]
    assert np.max(np.abs(est.quaternion - without.quaternion)) <= 1e-15
    carried, status = run([tilted, None, None])
    assert status == [Status.OK, Status.MAG_MISSING, Status.MAG_MISSING]
    assert np.max(np.abs(carried.quaternion - without.quaternion)) > 1e-6  # the tilted field turned the heading
    # the mean of two fields, each carried from its own sample, corrects as that mean on both samples
    mixed, _ = run([tilted, None, other])
    mean, _ = run([(tilted + other) / 2, None, (tilted + other) / 2])
    latest, _ = run([other, None, other])
    assert np.max(np.abs(mixed.quaternion - mean.quaternion)) <= 1e-9
    assert np.max(np.abs(mixed.quaternion - latest.quaternion)) > 1e-6


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("attitude", ["dcm", "heading_offset"])
def test_a_magnetometer_sample_that_would_overflow_the_interval_s_sum_is_rejected_and_left_out(backend, attitude):
    """Corrections on every 3rd sample: samples of [1e308, 0, 0], whose sum would overflow from the second on. That
    one and the third are flagged at their updates and left out of the mean; the state stays finite, and the
    correction's check of a mean of 1e308 (no heading information it can use) moves nothing."""
    huge = np.array([1e308, 0.0, 0.0])
    est = aligned_estimator(backend, attitude=attitude, correction_period=0.03, mag_rejection=False)
    without = aligned_estimator(backend, attitude=attitude, correction_period=0.03, mag_rejection=False)
    status = [est.update(GYR, ACC0, huge, dt=DT) for _ in range(3)]
    for _ in range(3):
        without.update(GYR, ACC0, None, dt=DT)
    assert status[0] == Status.OK and status[1] == status[2] == Status.MAG_REJECTED
    assert all(np.all(np.isfinite(part)) for part in state_of(est))
    assert np.max(np.abs(est.quaternion - without.quaternion)) <= 1e-15


@pytest.mark.parametrize("backend", BACKENDS)
def test_nan_rows_mark_missing_magnetometer_samples(backend):
    n = 20
    mag = np.tile(MAG0, (n, 1))
    mag[[3, 7, 8]] = NAN
    res = aligned_estimator(backend).run(np.zeros((n, 3)), np.tile(ACC0, (n, 1)), mag, dt=DT)
    np.testing.assert_array_equal(np.flatnonzero(res.status & Status.MAG_MISSING), [3, 7, 8])
    assert np.all(res.status & ~Status.MAG_MISSING == 0)


# ---------------------------------------------------------------- a kernel result that is not a valid state

@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("scheme", ["unseparated", "columns", "orthogonal"])
def test_huge_field_leaves_an_orthonormal_attitude(backend, scheme):
    """m / H of 1e161 (a 1e150 field against H = 1e-11) with rejection off: the orthonormalisation scales
    column 2 before its cross product, so the result is still a valid attitude; with the monitor on the
    field is a disturbance and never reaches the stage."""
    field = dict(estimate_field=False, field_horizontal=1e-11, field_up=Z)
    est = aligned_estimator(backend, "dcm", scheme, **field, mag_rejection=False, tau_field_reference=INF)
    assert not est.update(GYR, ACC0, 1e150 * MAG0, dt=DT) & Status.SAMPLE_REJECTED
    np.testing.assert_allclose(est.dcm.T @ est.dcm, np.eye(3), atol=1e-12)
    assert est.update(GYR, ACC0, None, dt=DT) == Status.MAG_MISSING  # and goes on
    monitored = aligned_estimator(backend, "dcm", scheme, **field)
    assert monitored.update(GYR, ACC0, 1e150 * MAG0, dt=DT) == Status.MAG_DISTURBED


# ---------------------------------------------------------------- paper mode: the paper's equations

@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("scheme,attitude", COMBINATIONS)
def test_paper_mode_is_the_papers_filter(backend, scheme, attitude):
    """With tau_acc = 0 and the extensions off, each path is the generated kernel of the paper's equations."""
    cases = [  # (acc, mag, kernel, its inputs after (attitude, gyr))
        (ACC0 + 0.3, MAG0 + 2.0, f"sepahrs_update_{attitude}_{scheme}",
         (ACC0 + 0.3, MAG0 + 2.0, DT, gain(PAPER_MODE["tau_acc_stage"]), gain(PAPER_MODE["tau_mag"]), G, H, Z)),
        (ACC0 + 0.3, None, f"sepahrs_update_{attitude}_6d", (ACC0 + 0.3, DT, gain(PAPER_MODE["tau_acc_stage"]), G)),
        ([NAN, 0.0, 0.0], None, f"sepahrs_predict_{attitude}", (DT,)),
    ]
    for acc, mag, name, inputs in cases:
        est = aligned_estimator(backend, **dict(PAPER_MODE, attitude=attitude, scheme=scheme))
        x = est.dcm if attitude == "dcm" else est.quaternion
        expected = quaternion_of(attitude, getattr(paper, name)(x, GYR, *inputs))
        est.update(GYR, acc, mag, dt=DT)
        assert np.max(np.abs(est.quaternion - expected)) <= 1e-12, name
        np.testing.assert_array_equal(est.bias, ZERO)


# ---------------------------------------------------------------- initialisation

@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("attitude", ATTITUDES)
def test_nothing_happens_before_an_accepted_accelerometer(backend, attitude):
    est = Estimator(attitude=attitude, backend=backend)
    assert est.update(GYR, [NAN, 0, 0], MAG0, dt=DT) == Status.ACC_REJECTED | Status.NOT_INITIALISED
    assert est.update([NAN, 0, 0], ACC0, MAG0, dt=DT) == Status.SAMPLE_REJECTED | Status.NOT_INITIALISED
    assert est.update(GYR, ACC0, MAG0, dt=-1.0) == Status.SAMPLE_REJECTED | Status.NOT_INITIALISED
    assert not est.initialised and est.field is None
    np.testing.assert_array_equal(est.quaternion, [1.0, 0.0, 0.0, 0.0])
    np.testing.assert_array_equal(est.dcm, np.eye(3))
    s, h = 2 * est.params.mag_calibration_soft_iron_std, est.params.mag_calibration_hard_iron_std
    calibration_variances = np.diag([s**2] * 5 + [h**2] * 3 + [(h**2 + s) ** 2])
    bias_variance = est.params.bias_sigma_init**2
    reset = {  # the state of reset: identity attitude, the bias's and the calibration's priors, the rest zero
        "attitude": np.eye(3).ravel() if attitude == "dcm" else [1.0, 0.0, 0.0, 0.0, 0, 0, 0, 0, 0],
        "quaternion": [1.0, 0.0, 0.0, 0.0], "bias_covariance": [bias_variance] * 3 + [0.0] * 3,
        "heading_offset": [1.0, 0.0],
        "bias_lowpass_matrix": np.eye(3).ravel(),
        "soft_iron": [1.0, 1.0, 1.0, 0.0, 0.0, 0.0], "calibration_coefficients": [0.0] * 8 + [-1.0],
        "calibration_covariance": calibration_variances[np.triu_indices(9)]}
    for name, value in est.state.items():
        np.testing.assert_array_equal(value, reset.get(name, np.zeros_like(value)), name)
    assert est.update(GYR, ACC0, MAG0, dt=DT) == Status.OK
    assert est.initialised and np.max(np.abs(est.dcm - C0)) <= 1e-12


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("attitude", ATTITUDES)
def test_alignment_without_magnetometer_then_with(backend, attitude):
    est = Estimator(attitude=attitude, backend=backend)
    assert est.update(GYR, ACC0, None, dt=DT) == Status.MAG_MISSING
    assert est.initialised and est.field is None
    assert np.max(np.abs(est.dcm[:, 2] - C0[:, 2])) <= 1e-12  # the tilt, with an arbitrary heading
    q_filtered = filter_step(est, [0.0, 0.0, 0.0], ACC0, None)[0]
    assert est.update([0.0, 0.0, 0.0], ACC0, MAG0, dt=DT) == Status.OK  # filtered without mag, then the heading
    assert np.max(np.abs(est.dcm - C0)) <= 1e-12
    up_filtered = np.asarray(K.sepahrs_dcm_from_quaternion(q_filtered))[:, 2]
    assert np.max(np.abs(est.dcm[:, 2] - up_filtered)) <= 1e-15  # the heading alignment kept the tilt
    assert est.field == pytest.approx((H, Z), abs=1e-12)


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("attitude", ATTITUDES)
def test_late_heading_alignment_checks_the_magnetometer_against_the_up_after_the_step(backend, attitude):
    """The step (K_a = 1: tau_acc_stage = 1e-6 s, no low-pass, corrected on every sample) turns up by 45 deg onto
    the magnetometer: the sample passes the check before the step, and the heading alignment after it is
    refused."""
    est = Estimator(attitude=attitude, backend=backend, tau_acc=0.0, tau_acc_stage=1e-6, correction_period=0.0)
    assert est.update([0.0, 0.0, 0.0], [0.0, 0.0, G], None, dt=DT) == Status.MAG_MISSING
    tilted, mag = [6.9367, 0.0, 6.9367], [36.355, 1.0, 35.355]
    assert est.update([0.0, 0.0, 0.0], tilted, mag, dt=DT) == Status.MAG_REJECTED
    assert est.field is None
    assert est.dcm[2, 2] < math.cos(math.radians(30.0))  # the step turned up toward the accelerometer
    assert np.max(np.abs(est.dcm.T @ est.dcm - np.eye(3))) <= 1e-12
    assert est.update([0.0, 0.0, 0.0], tilted, MAG0, dt=DT) == Status.OK  # an informative one aligns it
    assert est.field is not None


# ---------------------------------------------------------------- strict mode

@pytest.mark.parametrize("backend", BACKENDS)
def test_strict_run_raises_with_index_and_reason_and_keeps_the_state(backend):
    # every sample's magnetometer checked
    est = Estimator(backend=backend, strict=True, correction_period=0.0, heading_update_period=0.0)
    n = 10
    gyr, acc, mag = np.zeros((n, 3)), np.tile(ACC0, (n, 1)), np.tile(MAG0, (n, 1))
    mag[2] = NAN  # missing: not a rejection
    est.run(gyr, acc, mag, dt=DT)
    before = state_of(est)
    acc[4] = 0.0
    with pytest.raises(ValueError, match=r"sample 14: accelerometer rejected"):
        est.run(gyr, acc, mag, dt=DT)
    assert_unchanged(est, before)
    assert est.samples == 10
    with pytest.raises(ValueError, match=r"sample 10: sample rejected"):
        est.update([NAN, 0, 0], ACC0, MAG0, dt=DT)
    with pytest.raises(ValueError, match=r"sample 10: magnetometer rejected"):
        est.update(GYR, ACC0, ACC0, dt=DT)
    assert_unchanged(est, before)
    assert est.update(GYR, ACC0, None, dt=DT) == Status.MAG_MISSING
    assert est.samples == 11


@pytest.mark.parametrize("backend", BACKENDS)
def test_flagging_mode_does_not_raise(backend):
    est = aligned_estimator(backend)
    assert est.update([NAN, 0, 0], [0, 0, 0], [0, 0, 0], dt=-1.0) == Status.SAMPLE_REJECTED


# ---------------------------------------------------------------- any garbage: valid state, backends agree

def garbage_recording(n, seed):
    """Valid samples near C0 with every kind of bad value mixed in."""
    rng = np.random.default_rng(seed)
    gyr = rng.normal(0, 0.5, (n, 3))
    acc = ACC0 + rng.normal(0, 0.5, (n, 3))
    mag = MAG0 + rng.normal(0, 2.0, (n, 3))
    dt = np.full(n, DT)
    bad_values = [NAN, INF, -INF, 0.0, 1e-20, 1e30, 1e200, -1e200]
    for array in (gyr, acc, mag):
        rows = rng.random(n) < 0.05
        array[rows, rng.integers(0, 3, rows.sum())] = rng.choice(bad_values, rows.sum())
    acc[rng.random(n) < 0.03] = 0.0
    mag[rng.random(n) < 0.03] = 0.0
    parallel = rng.random(n) < 0.03
    mag[parallel] = 5.0 * acc[parallel]
    gyr[rng.random(n) < 0.03] *= 100.0  # saturated
    bad_dt = rng.random(n) < 0.03
    dt[bad_dt] = rng.choice([0.0, -DT, NAN, INF, 2.0, 1e-300], bad_dt.sum())
    return gyr, acc, mag, dt


@pytest.mark.parametrize("scheme,attitude", COMBINATIONS)
def test_garbage_never_spoils_the_state_and_both_backends_agree(scheme, attitude):
    gyr, acc, mag, dt = garbage_recording(4000, seed=3)
    results = {}
    for backend in BACKENDS:
        est = Estimator(scheme=scheme, attitude=attitude, backend=backend, acc_rejection=0.5)
        parts = []
        for s in np.array_split(np.arange(4000), 40):
            parts.append(est.run(gyr[s], acc[s], mag[s], dt=dt[s]))
            C = est.dcm
            assert np.max(np.abs(C.T @ C - np.eye(3))) <= 1e-12
            assert np.all(np.isfinite(est.bias)) and np.all(np.isfinite(state_of(est)[2]))
        results[backend] = (np.concatenate([p.quaternion for p in parts]), np.concatenate([p.status for p in parts]),
                            est.bias, state_of(est)[2])
    (q_c, s_c, bias_c, monitor_c), (q_py, s_py, bias_py, monitor_py) = results["c"], results["python"]
    np.testing.assert_array_equal(s_c, s_py)
    assert np.max(np.abs(q_c - q_py)) <= 1e-12
    assert np.max(np.abs(bias_c - bias_py)) <= 1e-12 and np.max(np.abs(monitor_c - monitor_py)) <= 1e-9
    assert np.all(np.isfinite(q_c)) and np.all(np.abs(np.linalg.norm(q_c, axis=1) - 1) <= 1e-12)
    for flag in (Status.ACC_REJECTED, Status.MAG_REJECTED, Status.MAG_MISSING, Status.GYR_SATURATED,
                 Status.SAMPLE_REJECTED, Status.MAG_DISTURBED, Status.OK):
        assert np.any((s_c & flag) if flag else (s_c == 0)), flag


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("scheme", ["unseparated", "columns", "orthogonal"])
def test_garbage_keeps_the_dcm_orthonormal_sample_by_sample(backend, scheme):
    gyr, acc, mag, dt = garbage_recording(1500, seed=4)
    est = Estimator(scheme=scheme, attitude="dcm", backend=backend)
    for k in range(1500):
        est.update(gyr[k], acc[k], mag[k], dt=dt[k])
        C = est.dcm
        assert np.max(np.abs(C.T @ C - np.eye(3))) <= 1e-12, k
        assert np.all(np.isfinite(est.bias)) and np.all(np.isfinite(state_of(est)[2])), k


# ---------------------------------------------------------------- C: a state whose init failed stays inert

def test_c_updates_after_a_failed_init_return_the_params_error():
    lib = c_backend.library()
    state = c_backend.new_state()
    params = c_backend.c_params(Params(scheme="columns", attitude="quaternion"))
    assert lib.sepahrs_init(state, ctypes.byref(params)) == Status.ERROR_PARAMS
    assert lib.sepahrs_params_problem(ctypes.byref(params)).decode().startswith("scheme")
    vector = c_backend.real * 3
    assert lib.sepahrs_update(state, vector(*GYR), vector(*ACC0), vector(*MAG0), DT) == Status.ERROR_PARAMS
    q, C = (c_backend.real * 4)(), (c_backend.real * 9)()
    lib.sepahrs_get_quaternion(state, q)
    lib.sepahrs_get_dcm(state, C)
    assert list(q) == [1.0, 0.0, 0.0, 0.0] and list(C) == list(np.eye(3).ravel())


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("attitude", ATTITUDES)
def test_a_step_beyond_one_radian_is_limited_to_it_and_flagged(backend, attitude):
    """|gyr - bias| dt above 1 rad (the kernels' series range; a gap while turning) is scaled to 1 rad and
    flagged GYR_SATURATED; 0.9 rad passes unchanged. Corrections off, so the step alone turns the estimate."""
    no_correction = dict(tau_acc_stage=math.inf, tau_mag=math.inf, bias_clip=0.0, rest_min_time=math.inf,
                         gap_time=math.inf)  # dt 0.5 s is no jump here
    # 1e160 rad/s with gyr_saturation = inf: the rotation vector's square would overflow, and still 1 rad
    for step, turned, flagged, saturation in ((2.0, 1.0, True, 34.9), (0.9, 0.9, False, 34.9),
                                              (1e160, 1.0, True, math.inf)):
        est = aligned_estimator(backend, attitude, gyr_saturation=saturation, **no_correction)
        before = est.dcm
        status = est.update([0.0, 0.0, step / 0.5], ACC0, MAG0, dt=0.5)
        assert bool(status & Status.GYR_SATURATED) == flagged, status
        relative = est.dcm @ before.T
        angle = math.acos(max(-1.0, min(1.0, (np.trace(relative) - 1) / 2)))
        assert abs(angle - turned) <= 1e-12, (step, angle)


@pytest.mark.parametrize("backend", BACKENDS)
def test_a_jump_in_the_timestamps_is_a_gap(backend):
    """A sample whose dt is gap_time or more restarts the attitude at it (RESTARTED): the tilt from its
    accelerometer alone, not a 0.5 s integration of its gyroscope reading; shorter steps do not."""
    est = aligned_estimator(backend, correction_period=0.1)
    for _ in range(50):
        est.update(ZERO, ACC0, MAG0, dt=DT)
    assert not est.update([0.0, 0.0, 0.5], ACC0, MAG0, dt=0.4) & Status.RESTARTED
    status = est.update([2.0, 0.0, 0.0], ACC0, MAG0, dt=0.5)
    assert status & Status.RESTARTED, status
    np.testing.assert_allclose(est.dcm[:, 2], ACC0 / np.linalg.norm(ACC0), atol=1e-12)  # the tilt from acc


def test_getters_of_a_state_never_initialised_give_the_identity():
    """A zeroed sepahrs_state that never went through sepahrs_init: identity attitude in every getter, zero
    bias, no field, and updates refused."""
    lib = c_backend.library()
    state = c_backend.new_state()
    vector = c_backend.real * 3
    assert lib.sepahrs_update(state, vector(*GYR), vector(*ACC0), vector(*MAG0), DT) == Status.ERROR_PARAMS
    q, C, euler, rpy, bias, field = ((c_backend.real * n)() for n in (4, 9, 3, 3, 3, 2))
    for getter, out in ((lib.sepahrs_get_quaternion, q), (lib.sepahrs_get_dcm, C), (lib.sepahrs_get_euler, euler),
                        (lib.sepahrs_get_euler_zyx, rpy), (lib.sepahrs_get_bias, bias)):
        getter(state, out)
    assert list(q) == [1.0, 0.0, 0.0, 0.0] and list(C) == list(np.eye(3).ravel())
    assert list(euler) == [0.0] * 3 and list(rpy) == [0.0] * 3 and list(bias) == [0.0] * 3
    assert lib.sepahrs_get_field(state, field) == 0 and not lib.sepahrs_is_initialised(state)


# ---------------------------------------------------------------- C: sepahrs_update_batch's array arguments

@pytest.mark.parametrize("precision", ["double", "float"])
def test_c_batch_refuses_null_inputs_instead_of_reading_them(compiler, tmp_path, precision):
    """gyr, acc or dt NULL with n > 0 (a NULL read before: a crash), or out_quaternion_6d in the DCM form (no 6D
    attitude): SEPAHRS_ERROR_PARAMS for the call and every row, the rows' outputs the unchanged state's (the 6D
    rows the identity), the state unchanged; in the heading-offset form out_quaternion_6d gets each sample's
    sepahrs_get_quaternion_6d; n = 0 with every array NULL stays
    SEPAHRS_OK, and the state runs the next batch as usual (tests/c/batch_arguments_driver.c, built with the
    strict flags from runtime/c and the generated filter: the sources, not the backend's cached library).
    The Python backend takes arrays, never NULL: nothing to mirror there."""
    import subprocess
    from pathlib import Path

    import kernel_loader

    root = Path(__file__).resolve().parents[1]
    driver = tmp_path / "batch_arguments_driver"
    subprocess.run([compiler, *kernel_loader.strict_flags(precision), f"-I{root / 'runtime' / 'c'}",
                    f"-I{kernel_loader.GENERATED_C}", str(root / "tests" / "c" / "batch_arguments_driver.c"),
                    str(root / "runtime" / "c" / "sepahrs.c"), str(kernel_loader.source_path("filter", precision)),
                    "-lm", "-o", str(driver)], check=True, capture_output=True, text=True)
    result = subprocess.run([str(driver)], capture_output=True, text=True, timeout=300)
    assert result.returncode == 0 and result.stdout == "batch_arguments_driver: ok\n", \
        f"exit {result.returncode}:\n{result.stdout}{result.stderr}"
