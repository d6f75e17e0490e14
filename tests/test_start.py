"""The attitude's start does not rest on one sample: a bump at power-on or after a gap (one accelerometer sample
of 8-16 g along up, or 5 g sideways) is refused as a start (ACC_REJECTED), and the tilt starts from the next;
the first tau_acc s average the accelerometer, so a start under strong vibration holds no one sample's tilt."""
import math

import numpy as np
import pytest

from sepahrs.runtime import Estimator, Status

G = 9.81
DT = 0.01
TILT = math.radians(10.0)
ACC = G * np.array([math.sin(TILT), 0.0, math.cos(TILT)])  # still, tilted 10° about north
MAG = np.array([0.0, 20.0, -40.0])
SPIKES = {"12 g up": ACC + [0.0, 0.0, 120.0], "16 g up": ACC + [0.0, 0.0, 160.0], "5 g sideways": ACC + [5 * G, 0.0, 0.0]}


def tilt_error(estimator):
    """deg between the estimator's up (DCM column 3) and the true one."""
    return math.degrees(math.acos(min(1.0, float(estimator.dcm[:, 2] @ (ACC / np.linalg.norm(ACC))))))


@pytest.mark.parametrize("backend", ["c", "python"])
@pytest.mark.parametrize("attitude", ["dcm", "quaternion"])
@pytest.mark.parametrize("spike", SPIKES, ids=str)
def test_a_bump_at_the_start_is_no_start(backend, attitude, spike):
    est = Estimator(attitude=attitude, backend=backend)
    status = est.update([0.0, 0.0, 0.0], SPIKES[spike], MAG, dt=DT)
    assert status & Status.NOT_INITIALISED and status & Status.ACC_REJECTED, status
    worst = 0.0
    for _ in range(1000):
        est.update([0.0, 0.0, 0.0], ACC, MAG, dt=DT)
        worst = max(worst, tilt_error(est))
    assert worst < 0.01, f"tilt error up to {worst:.3f}°"


@pytest.mark.parametrize("backend", ["c", "python"])
@pytest.mark.parametrize("attitude", ["dcm", "quaternion"])
@pytest.mark.parametrize("spike", SPIKES, ids=str)
def test_a_bump_after_a_gap_is_no_restart(backend, attitude, spike):
    est = Estimator(attitude=attitude, backend=backend)
    for _ in range(500):
        est.update([0.0, 0.0, 0.0], ACC, MAG, dt=DT)
    for _ in range(100):  # a 1 s gap: no sensor reads
        est.update([math.nan] * 3, [math.nan] * 3, None, dt=DT)
    assert not est.update([0.0, 0.0, 0.0], SPIKES[spike], MAG, dt=DT) & Status.RESTARTED
    restarted, worst = False, 0.0
    for _ in range(1000):
        restarted |= bool(est.update([0.0, 0.0, 0.0], ACC, MAG, dt=DT) & Status.RESTARTED)
        worst = max(worst, tilt_error(est))
    assert restarted and worst < 0.01, f"restarted {restarted}, tilt error up to {worst:.3f}°"


def test_a_start_under_vibration_averages_the_accelerometer():
    """10 m/s² of vibration along east on a still, tilted sensor: after tau_acc s (3 s) the tilt error is that of
    the mean, not of one sample (within 0.5°), and stays within it."""
    rng = np.random.default_rng(3)
    est = Estimator()
    errors = []
    for k in range(1000):
        shake = 10.0 * math.sqrt(2.0) * math.sin(2 * math.pi * 37.0 * k * DT + rng.uniform(0, 0.3))
        est.update(rng.normal(0.0, 0.001, 3), ACC + [shake, 0.0, 0.0], MAG, dt=DT)
        errors.append(tilt_error(est))
    assert max(errors[300:]) < 0.5, f"tilt error up to {max(errors[300:]):.2f}° after 3 s"
