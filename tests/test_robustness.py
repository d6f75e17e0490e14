"""The robustness suite's properties, on bench/robustness.py's own cases (C backend, the default estimator unless
said):

a. 9D, constant rotation 0.1-10 °/s about the vertical and about a horizontal axis (pure and on the random
   motion): steady heading error <= 1°, steady tilt error <= 0.5° (steady: RMS over the last third, the last
   200 s of 600 s);
b. after a 10 s gap (every sensor NaN) during 0.5 rad/s motion: the bias back within 0.01 °/s of its value before
   the gap within 60 s, the heading within 1° of the run without the gap within 30 s (the suite's recovery times:
   from the gap's end until the distance stays within the threshold);
c. separation: over whole recordings of suite cases with disturbances, gaps and rotations, the up vector (the
   third column of the estimator's DCM, C_{n->b}) of the 9D run equals the 6D run's, bit for bit in the default
   heading-offset form, to rounding for the separated schemes of the DCM form (orthogonal and columns);
d. 6D, constant rotation about the vertical: the tilt error stays <= 0.5° after the start-up (SETTLE s);
e. a magnetometer with 20 µT of hard iron and a soft-iron matrix, turned through every side: with the online
   calibration the steady heading error is <= 0.3°, without it it is not;
f. gyro biases under 600 s of random motion with no rest (0.5 and 2 °/s on each axis, 0.5 °/s about z, a step
   of 1 °/s per axis, a drift of 1 °/s per 10 min): the bias learnt in motion, with the bounds of BIAS_BOUNDS on
   the steady tilt and heading and the final bias error (VQF's own figures on the same samples, or within a
   hundredth of them, for tilt and bias; the heading's are looser than VQF's: docs/results.md says why);
g. a magnet parked near the sensor while it rests, then motion: the heading does not hold what it followed at
   rest (steady heading <= 0.1°).
They are the specification: a model that does not meet one fails it.
"""
import numpy as np
import pytest

from bench.robustness import CASES, SETTLE, case_named, evaluated, recorded
from sepahrs.runtime import Estimator, Params

FILTER = (("attitude", Params.attitude), ("scheme", Params.scheme))
SEPARATED_FORMS = [("heading_offset", "orthogonal"), ("dcm", "orthogonal"), ("dcm", "columns")]
# The DCM form's accelerometer low-pass runs in the navigation frame of an attitude that holds the heading: its 9D
# and 6D tilts differ by the rounding of that frame.
DCM_SEPARATION = 1e-11
ROTATIONS_9D = [case for case in CASES if case.name.startswith("rotation") and case.use_mag]
ROTATIONS_6D = [case for case in CASES if case.name.startswith("rotation") and not case.use_mag]
SEPARATION_CASES = ("rotation 10°/s horizontal +motion 9D", "gap 10 s", "magnet 60 s", "acc +5 g sideways 5 s",
                    "gyr 1e6 rad/s 1 s", "mag inf 2 s", "uncalibrated mag tumbling, calibration on")


def ascii_id(name):
    """A case's name as a test id."""
    return name.replace("°", "deg")


def names(cases):
    return [ascii_id(case.name) for case in cases]


@pytest.mark.parametrize("case", ROTATIONS_9D, ids=names(ROTATIONS_9D))
def test_constant_rotation_with_the_magnetometer_keeps_heading_and_tilt(case):
    figures = evaluated(case, FILTER).figures
    assert figures["heading_steady"] <= 1.0 and figures["tilt_steady"] <= 0.5, \
        f"steady heading {figures['heading_steady']:.2f}° (<= 1), tilt {figures['tilt_steady']:.2f}° (<= 0.5)"


def test_after_a_10_s_gap_bias_and_heading_come_back():
    figures = evaluated(case_named("gap 10 s"), FILTER).figures
    assert figures["recovery_bias"] <= 60.0 and figures["recovery_heading"] <= 30.0, \
        f"bias back after {figures['recovery_bias']} s (<= 60), heading after {figures['recovery_heading']} s (<= 30)"


def up_vectors(samples, attitude, scheme, use_mag, dt, params=()):
    """(N, 3) the third column of the estimator's DCM (the DCM form's state; the heading-offset form's 6D attitude
    turned about up) after each sample."""
    estimator = Estimator(scheme=scheme, attitude=attitude, backend="c", **dict(params))
    up = np.empty_like(samples.gyr)
    for k, (gyr, acc, mag) in enumerate(zip(*samples)):
        estimator.update(gyr, acc, mag if use_mag else None, dt=dt)
        up[k] = estimator.dcm[:, 2]
    return up


@pytest.mark.parametrize("attitude,scheme", SEPARATED_FORMS, ids=[f"{a}-{s}" for a, s in SEPARATED_FORMS])
@pytest.mark.parametrize("name", SEPARATION_CASES, ids=map(ascii_id, SEPARATION_CASES))
def test_the_magnetometer_never_moves_the_tilt(attitude, scheme, name):
    case = case_named(name)
    recording = recorded(case.settings)
    samples = case.spoiled(recording)
    dt = 1.0 / case.settings.rate
    up_9d, up_6d = (up_vectors(samples, attitude, scheme, use_mag, dt, case.params) for use_mag in (True, False))
    tolerance = 0.0 if attitude == "heading_offset" else DCM_SEPARATION
    differs = np.flatnonzero(np.any(np.abs(up_9d - up_6d) > tolerance, axis=1))
    assert differs.size == 0, (f"{differs.size} of {len(up_9d)} samples differ by more than {tolerance:g}, first at "
                               f"t = {recording.t[differs[0]]:.2f} s, largest by {np.max(np.abs(up_9d - up_6d)):.1e}")


@pytest.mark.parametrize("case", ROTATIONS_6D, ids=names(ROTATIONS_6D))
def test_constant_rotation_without_the_magnetometer_keeps_the_tilt(case):
    figures = evaluated(case, FILTER).figures
    assert figures["tilt_peak"] <= 0.5, f"tilt up to {figures['tilt_peak']:.2f}° after {SETTLE:g} s (<= 0.5)"


# case: (tilt steady °, heading steady °, final bias error °/s), each an upper bound
BIAS_BOUNDS = {
    "bias 0.5°/s each axis": (0.05, 0.5, 0.02),
    "bias 2°/s each axis": (0.12, 2.0, 0.05),
    "bias 0.5°/s z only": (0.05, 0.3, 0.01),
    "bias step +1°/s each axis at 300 s": (1.25, 20.0, 0.56),
    "bias drift 1°/s per 10 min each axis": (0.82, 12.0, 0.64),
}


@pytest.mark.parametrize("name", BIAS_BOUNDS, ids=map(ascii_id, BIAS_BOUNDS))
def test_the_gyro_bias_is_learnt_in_motion(name):
    figures = evaluated(case_named(name), FILTER).figures
    found = (figures["tilt_steady"], figures["heading_steady"], figures["final_bias_error"])
    assert all(value <= bound for value, bound in zip(found, BIAS_BOUNDS[name])), \
        f"tilt {found[0]:.3f}°, heading {found[1]:.3f}°, bias {found[2]:.4f}°/s; bounds {BIAS_BOUNDS[name]}"


def test_a_magnet_that_came_at_rest_leaves_no_heading_error_once_it_is_gone():
    figures = evaluated(case_named("magnet at rest, then motion"), FILTER).figures
    assert figures["heading_steady"] <= 0.1, f"steady heading {figures['heading_steady']:.2f}° (<= 0.1)"


def test_the_online_calibration_takes_hard_and_soft_iron_out_of_the_heading():
    calibrating = evaluated(case_named("uncalibrated mag tumbling, calibration on"), FILTER).figures
    uncalibrated = evaluated(case_named("uncalibrated mag tumbling, calibration off"), FILTER).figures
    assert calibrating["heading_steady"] <= 0.3 < uncalibrated["heading_steady"], \
        f"steady heading {calibrating['heading_steady']:.2f}° calibrating, {uncalibrated['heading_steady']:.2f}° not"
