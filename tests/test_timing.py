"""bench/timing.py reads an estimate later along its own path: exactly the estimate at whole shifts, the true
attitude between samples for a steady turn, and a lagging estimate read later by its lag scores as the truth."""
import sys
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "bench"))  # bench scripts import each other so

import timing  # noqa: E402
from sepahrs.tools.metrics import error_angles  # noqa: E402

RATE = np.array([0.4, -0.9, 1.3])  # rad/s, a steady turn in the body frame
TILT = Rotation.from_rotvec([0.3, -0.2, 0.1])


def attitude_at(t):
    """(N, 4) [w x y z] of a steady turn at RATE from TILT, at times t (s)."""
    r = TILT * Rotation.from_rotvec(np.outer(t, RATE))
    return r.as_quat()[:, [3, 0, 1, 2]]


def same_rotations(a, b):
    """The largest angle (rad) between the rotations of two quaternion arrays."""
    return np.max(error_angles(a, b)["total"])


def test_whole_shifts_read_the_samples_themselves():
    q = attitude_at(np.arange(50) * 0.01)
    assert same_rotations(timing.read_later(q, 0.0), q) < 1e-6
    assert same_rotations(timing.read_later(q, 1.0)[:-1], q[1:]) < 1e-6
    assert same_rotations(timing.read_later(q, -2.0)[2:], q[:-2]) < 1e-6
    assert same_rotations(timing.read_later(q, 1.0)[-1:], q[-1:]) < 1e-6  # clipped at the end


def test_a_fraction_of_a_sample_lands_on_the_steady_turn_between_samples():
    dt = 0.01
    t = np.arange(100) * dt
    for shift in (0.3, 0.6, 1.7, -0.4):
        inside = slice(2, -3)
        expected = attitude_at(t + shift * dt)[inside]
        assert same_rotations(timing.read_later(attitude_at(t), shift)[inside], expected) < 1e-6  # acos near 1 resolves ~1e-8 rad


def test_an_estimate_lagging_by_its_shift_scores_as_the_truth_when_read_later():
    dt, lag = 0.004, 0.7
    t = np.arange(400) * dt
    truth, lagging = attitude_at(t), attitude_at(t - lag * dt)
    inside = slice(2, -3)
    assert same_rotations(lagging[inside], truth[inside]) > 1e-3  # the lag is visible
    assert same_rotations(timing.read_later(lagging, lag)[inside], truth[inside]) < 1e-6  # acos near 1 resolves ~1e-8 rad
