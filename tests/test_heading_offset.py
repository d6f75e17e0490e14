"""The heading-offset form: a 6D attitude that only the gyroscope and the accelerometer write, and a turn about up
that only the magnetometer channel writes.

- the 9D quaternion the getters read is the stored 6D attitude turned by the offset, [w 0 0 z] (x) q_6D;
- without a magnetometer the offset stays the identity, bit for bit, and the form is the quaternion form's 6D run;
- with one, its magnetometer stage is the paper's method 2 as the exact turn about up it is (the DCM form's
  stage, schemes.orthogonal_mag_turn), where the quaternion form's is a small rotation: over a recording with a
  magnet passing it is the DCM form's to 1e-5 and the quaternion form's to 1e-4, the second-order differences of
  the stages (the 9D tilt's bit-for-bit equality with the 6D run is tests/test_runtime.py's);
- its 6D quaternion (sepahrs_get_quaternion_6d, Estimator.quaternion_6d) is the run without the magnetometer's,
  from the same state; the other forms keep none;
- its DCM (sepahrs_get_dcm) is the 9D quaternion's to rounding, and its column 3, the up vector in body axes, is the
  run without the magnetometer's bit for bit.
"""
from functools import lru_cache

import numpy as np
import pytest

from sepahrs import Estimator
from sepahrs.tools.simulate import MagnetPass, SimulationSettings, simulate

from conftest import dcm_of_quaternion

BACKENDS = ["c", "python"]


@lru_cache(maxsize=None)
def recording():
    """60 s of motion with a gyro bias and a magnet passing during 20-35 s."""
    return simulate(SimulationSettings(duration=60.0, seed=4, gyr_bias=tuple(np.radians([0.4, -0.3, 0.2])),
                                       magnets=(MagnetPass(t_start=20.0, t_end=35.0),)))


def paired_runs(backend, frame):
    """(9D, 6D): heading-offset estimators run on recording() with and without the magnetometer, every 250th
    sample."""
    r = recording()
    nine, six = (Estimator(attitude="heading_offset", frame=frame, backend=backend) for _ in range(2))
    for k in range(len(r.gyr)):
        nine.update(r.gyr[k], r.acc[k], r.mag[k], dt=1.0 / r.rate)
        six.update(r.gyr[k], r.acc[k], None, dt=1.0 / r.rate)
        if k % 250 == 249:
            yield nine, six


def turned(turn, q):
    """[w 0 0 z] (x) q."""
    w, z = turn
    return np.array([w * q[0] - z * q[3], w * q[1] - z * q[2], w * q[2] + z * q[1], w * q[3] + z * q[0]])


@pytest.mark.parametrize("backend", BACKENDS)
def test_the_quaternion_is_the_6d_attitude_turned_by_the_offset(backend):
    r = recording()
    est = Estimator(attitude="heading_offset", backend=backend)
    for k in range(0, len(r.gyr)):
        est.update(r.gyr[k], r.acc[k], r.mag[k], dt=1.0 / r.rate)
        if k % 500 == 499:
            state = est.state
            assert abs(np.hypot(*state["heading_offset"]) - 1) < 1e-12
            np.testing.assert_allclose(est.quaternion, turned(state["heading_offset"], state["attitude"][0:4]),
                                       atol=1e-15)
    assert abs(state["heading_offset"][1]) > 0.01  # the magnetometer did turn the heading


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("frame", ["enu", "ned"])
def test_the_dcm_is_the_quaternion_s_and_its_up_column_the_6d_run_s(backend, frame):
    for nine, six in paired_runs(backend, frame):
        np.testing.assert_allclose(nine.dcm, dcm_of_quaternion(nine.quaternion), atol=1e-14)  # C_{frame->b}
        np.testing.assert_array_equal(nine.dcm[:, 2], six.dcm[:, 2])
    assert np.max(np.abs(nine.dcm - six.dcm)) > 0.01  # the 9D heading is the magnetometer's


@pytest.mark.parametrize("backend", BACKENDS)
def test_without_a_magnetometer_the_offset_stays_the_identity_and_the_run_is_the_quaternion_form_s(backend):
    r = recording()
    runs = {attitude: Estimator(attitude=attitude, backend=backend) for attitude in ("heading_offset", "quaternion")}
    for k in range(len(r.gyr)):
        for est in runs.values():
            est.update(r.gyr[k], r.acc[k], None, dt=1.0 / r.rate)
        np.testing.assert_array_equal(runs["heading_offset"].state["heading_offset"], [1.0, 0.0])
    np.testing.assert_array_equal(runs["heading_offset"].quaternion, runs["quaternion"].quaternion)


@pytest.mark.parametrize("backend", BACKENDS)
def test_with_a_magnetometer_it_is_the_dcm_form_s_method_2_to_second_order(backend):
    """Both turn the heading by method 2 exactly (the heading-offset form's magnetometer channel at every correction,
    as the others run it); they differ in second order by the accelerometer stage's effect on the heading (a
    minimal rotation here, (14) and the re-orthonormalisation there): within 1e-5. The quaternion form's
    small-rotation stage agrees to first order: within 1e-4."""
    r = recording()
    q = {attitude: Estimator(attitude=attitude, backend=backend, heading_update_period=0.0).run(
        r.gyr, r.acc, r.mag, dt=1.0 / r.rate).quaternion for attitude in ("heading_offset", "dcm", "quaternion")}
    for other, bound in (("dcm", 1e-5), ("quaternion", 1e-4)):
        signs = np.sign(np.sum(q["heading_offset"] * q[other], axis=1))[:, None]
        assert np.max(np.abs(q["heading_offset"] - signs * q[other])) < bound, other


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("frame", ["enu", "ned"])
def test_the_6d_quaternion_is_the_state_s_own_and_the_6d_run_s(backend, frame):
    """quaternion_6d (sepahrs_get_quaternion_6d) in the heading-offset form: the 9D run's own 6D attitude, bit for
    bit the quaternion of the run without the magnetometer, in the output frame, without a second filter."""
    for nine, six in paired_runs(backend, frame):
        np.testing.assert_array_equal(nine.quaternion_6d, six.quaternion)
    assert np.max(np.abs(nine.quaternion - nine.quaternion_6d)) > 0.01  # the 9D heading is the magnetometer's


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("attitude", ["dcm", "quaternion"])
def test_the_other_forms_keep_no_6d_attitude(backend, attitude):
    est = Estimator(attitude=attitude, backend=backend)
    est.update([0.01, 0.0, 0.0], [0.0, 0.0, 9.81], [20.0, 0.0, -40.0], dt=0.01)
    assert est.quaternion_6d is None
    assert est._state.quaternion_6d() is None  # sepahrs_get_quaternion_6d: SEPAHRS_ERROR_PARAMS


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("frame", ["enu", "ned"])
def test_with_6d_the_run_s_6d_quaternions_are_the_state_s_own(backend, frame):
    """with_6d=True in the heading-offset form: Result.quaternion_6d (sepahrs_update_batch's out_quaternion_6d for
    backend c) is bit for bit the quaternion of the run without the magnetometer and, sample for sample, the
    quaternion_6d after each update; the 9D quaternions are those of a run without with_6d."""
    r = recording()
    dt = 1.0 / r.rate
    both = Estimator(attitude="heading_offset", frame=frame, backend=backend, with_6d=True).run(r.gyr, r.acc, r.mag,
                                                                                              dt=dt)
    six = Estimator(attitude="heading_offset", frame=frame, backend=backend).run(r.gyr, r.acc, None, dt=dt)
    nine = Estimator(attitude="heading_offset", frame=frame, backend=backend).run(r.gyr, r.acc, r.mag, dt=dt)
    np.testing.assert_array_equal(both.quaternion_6d, six.quaternion)
    np.testing.assert_array_equal(both.quaternion, nine.quaternion)
    assert not both.quaternion_6d.flags.writeable
    per_sample = Estimator(attitude="heading_offset", frame=frame, backend=backend, with_6d=True)
    for k in range(len(r.gyr)):
        per_sample.update(r.gyr[k], r.acc[k], r.mag[k], dt=dt)
        np.testing.assert_array_equal(per_sample.quaternion_6d, both.quaternion_6d[k])


def backends_made(monkeypatch, backend):
    """A list that gets the parameters of every backend state made from now on."""
    from sepahrs.runtime.estimator import _backend_class

    made, cls = [], _backend_class(backend)
    original = cls.__init__

    def counted(self, params):
        made.append(params)
        original(self, params)

    monkeypatch.setattr(cls, "__init__", counted)
    return made


@pytest.mark.parametrize("backend", BACKENDS)
def test_with_6d_makes_no_second_state_in_the_heading_offset_form(monkeypatch, backend):
    """with_6d=True: one backend state in the heading-offset form (and after reset), C's per-sample fast path kept;
    the other forms make a second one, updated without the magnetometer, and leave the fast path."""
    made = backends_made(monkeypatch, backend)
    est = Estimator(attitude="heading_offset", backend=backend, with_6d=True)
    est.reset()
    assert len(made) == 2 and est._state_6d is None  # one state per construction and per reset
    assert (est._fast_update is not None) == (backend == "c")
    made.clear()
    other = Estimator(attitude="quaternion", backend=backend, with_6d=True)
    assert len(made) == 2 and other._state_6d is not None and other._fast_update is None
