"""Robustness of sepahrs beside VQF and x-io Fusion on simulated recordings with known truth: rows per case.

    python bench/robustness.py [--scheme orthogonal] [--attitude dcm] [--param K=V ...] [--case TEXT ...]
                               [--peers none|vqf|fusion|all] [--json FILE] [--plot FILE.png]

A case is a simulated recording (tools/simulate.py, 100 Hz, 60-600 s) and a function that spoils its
samples (a gap, a burst of bad values, taps) before the C-backend estimator sees them: constant rotations about
the vertical and a horizontal axis (pure, and on top of the default random motion; with the magnetometer,
9D, and about the vertical also without, 6D), gyro biases (constant, a step, a drift), gaps, bursts of
invalid input, accelerometer shocks (taps), a magnet parked near the moving sensor, or near the sensor at rest
and still there as the motion starts, a magnet attached to the sensor (a field fixed in body axes, 0.1-3 times
the Earth field, placed in motion or at rest), vibration (up to 10 m/s², also above the 50 Hz Nyquist rate,
where it aliases) and an uncalibrated magnetometer (CASES below).
The peers (bench/peer_filters.py: VQF with its default parameters, x-io Fusion with x-io's recommended settings)
run on exactly the samples sepahrs sees, spoiled ones included, fed as a user would feed them: a sample without a
finite gyroscope is skipped (the estimate held), a non-finite accelerometer or magnetometer sample is given as
[0 0 0], which both take as no sample; 6D: VQF's quat6D, Fusion's update_no_magnetometer. Both give body -> ENU
quaternions as sepahrs (peer_filters' docstring: how that was found), so the same figures apply.
Every figure compares the filter with the recording's truth (tools/metrics.py: tilt = BROAD's inclination):
- peak: the largest error after the first SETTLE s (the start-up alignment), deg;
- steady: the RMS error over the last third of the recording (the last 200 s of 600 s), deg;
- recovery, for a case with an event (a gap, a burst, a magnet, a bias step): the time from the event's
  end until the estimate stays, to the end of the recording, within RECOVERY["tilt"] / RECOVERY["heading"]
  of the estimate of the same filter's undisturbed reference run (the same recording without the event: the
  same motion and noise), and the bias within RECOVERY["bias"] of that run's bias (if the event leaves the true
  bias as it was: what the event did to the bias, not how far it still had to converge); s, "not recovered" if
  still outside at the end, "—" without an event;
- final bias error: |estimated - true gyro bias| at the end, deg/s ("—" for Fusion: no bias estimate).
6D rows show the heading's drift since SETTLE s instead of its error: without the magnetometer heading is
unobservable and drifts, as expected. The table has a line per filter of each case (sepahrs first).
The whole suite (65 cases) takes 2-4 minutes on one CPU, almost all of it simulating the recordings (the
constant rotations are integrated sample by sample in Python, ~2.5 min); the filters' runs take ~3 s for sepahrs
(C backend), ~3 s for VQF (its compiled updateBatch) and ~8 s for Fusion (a Python loop over the samples).

--scheme, --attitude and --param K=V (docs/parameters.md; as `sepahrs evaluate`) set sepahrs' filter;
--case TEXT keeps the cases whose name contains TEXT (repeatable); --peers the peers run (default all; one whose
package is not installed is left out with a note); --json FILE writes every case's figures (the peers' under
"peers"); --plot FILE.png sepahrs' tilt and heading errors against time of a few cases (PLOTTED). Progress on
stderr. tests/test_robustness.py asserts the suite's properties (sepahrs') on these same cases.
"""
import argparse
import functools
import json
import math
import sys
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Callable, NamedTuple

import numpy as np

from sepahrs.runtime.estimator import Estimator
from sepahrs.tools.console import add_form_arguments
from sepahrs.tools.evaluate import parsed_params, progress, saved_png
from sepahrs.tools.metrics import error_angles, error_quaternion, inclination_error
from sepahrs.tools.simulate import MagnetPass, SimulationSettings, simulate, without_disturbance

if __package__:  # imported as bench.robustness (tests/test_robustness.py)
    from . import peer_filters
else:  # run as a script: bench/ is on the path
    import peer_filters

SEPAHRS = "sepahrs"                        # the filter column of sepahrs' rows

DEG = math.pi / 180.0                      # rad per degree
SETTLE = 10.0                              # s, the peak errors and the 6D heading drift count from here
STEADY_PART = 1.0 / 3.0                    # the steady error is the RMS over this last part of the recording
RECOVERY = {"tilt": 0.1, "heading": 1.0, "bias": 0.01}  # deg, deg, deg/s: the recovery thresholds
BIAS_PERIOD = 50                           # samples: the estimated bias is read after every this many (0.5 s)


class Samples(NamedTuple):
    """What the filter sees: (N, 3) gyr rad/s, acc m/s², mag µT (NaN rows: no magnetometer sample)."""
    gyr: np.ndarray
    acc: np.ndarray
    mag: np.ndarray


def as_recorded(recording):
    """The recording's samples, unspoiled."""
    return Samples(recording.gyr, recording.acc, recording.mag)


def replaced(sensors, value, t_start, t_end, recording):
    """The samples with every component of each of `sensors` ("gyr", "acc", "mag") set to `value` for
    t_start <= t < t_end (NaN everywhere: a gap; inf, NaN or a huge rate: a burst of invalid input)."""
    samples = as_recorded(recording)._replace(**{name: getattr(recording, name).copy() for name in sensors})
    during = (recording.t >= t_start) & (recording.t < t_end)
    for name in sensors:
        getattr(samples, name)[during] = value
    return samples


def pushed_east(acceleration, t_start, t_end, recording):
    """The samples with the accelerometer reading `acceleration` m/s² more along east (horizontal in n, so
    sideways whatever the attitude) for t_start <= t < t_end."""
    during = (recording.t >= t_start) & (recording.t < t_end)
    acc = recording.acc.copy()
    acc[during] += acceleration * recording.dcm_true[during, :, 0]  # C [1 0 0]: east in body axes
    return as_recorded(recording)._replace(acc=acc)


def tapped(t_start, t_end, recording):
    """The samples with a tap every TAP_PERIOD s for t_start <= t < t_end: the accelerometer reads TAP_G (uniform,
    drawn per tap) g more along a random direction in body axes for TAP_DURATION s (TAP_SEED: the same taps each
    run)."""
    rng = np.random.default_rng(TAP_SEED)
    acc = recording.acc.copy()
    for tap_at in np.arange(t_start, t_end, TAP_PERIOD):
        direction = rng.standard_normal(3)
        during = (recording.t >= tap_at) & (recording.t < tap_at + TAP_DURATION)
        acc[during] += rng.uniform(*TAP_G) * recording.settings.g * direction / np.linalg.norm(direction)
    return as_recorded(recording)._replace(acc=acc)


@dataclass(frozen=True)
class Case:
    """One row of the suite: a recording, what spoils its samples, and what the figures compare against."""
    name: str
    settings: SimulationSettings           # the simulated recording
    spoiled: Callable = as_recorded        # recording -> the Samples the filter sees
    event: tuple = None                    # (t_start, t_end) s of the disturbance; None: no recovery figures
    undisturbed: SimulationSettings = None  # the reference recording without the event (None: `settings`)
    use_mag: bool = True                   # False: 6D, no magnetometer
    params: tuple = ()                     # ((name, value), ...) estimator parameters of this case


# ---------------------------------------------------------------- the cases

MOTION = SimulationSettings()              # the default random motion: 0.5 rad/s RMS rate, 0.3 m/s² RMS acceleration
NO_RANDOM_MOTION = replace(MOTION, rotation_rms=0.0, translation_rms=0.0)  # no random motion: a pure rotation
ROTATION_RATES = (0.1, 0.3, 1.0, 3.0, 10.0)  # deg/s
ROTATION_AXES = (("vertical", (0.0, 0.0, 1.0)), ("horizontal", (1.0, 0.0, 0.0)))  # in n: up, east
ROTATION_MOTIONS = (("pure", NO_RANDOM_MOTION), ("+motion", MOTION))
EVENT_AT = 100.0                           # s, start of the gaps and bursts (in 300 s of the default motion)
MAGNET_AT = 60.0                           # s, the magnet is parked from here (in 600 s)
PARKED_MAGNET = (0.35, 0.0, 0.0)           # m east of the sensor, default moment (3, 0, 3) A·m²: 20-45 % of the
                                           # Earth field at the moving sensor
HARD_IRON = (12.0, -12.0, 10.0)            # µT, |h| = 19.7 µT
SOFT_IRON = ((1.08, 0.03, -0.02), (0.03, 0.92, 0.04), (-0.02, 0.04, 1.01))
TUMBLING_RMS, TUMBLING_BAND = 1.0, (0.02, 0.2)  # rad/s, Hz: a slow random rotation that turns through every side
AT_REST_UNTIL = 90.0                       # s, the "at rest, then motion" cases are held still until here
PLACED = (30.0, 150.0)                     # s, the parked and the attached magnet's time near the sensor: placed in
                                           # the "at rest then motion" cases at rest, still there as the motion starts
EARTH_FIELD = math.hypot(MOTION.field_h, MOTION.field_z)  # µT, |B_earth| = 50.6 µT
ATTACHED_DIRECTION = (2.0 / 3.0, -2.0 / 3.0, 1.0 / 3.0)  # body axes, the attached magnet's field
ATTACHED_STRENGTHS = (0.1, 0.3, 1.0, 3.0)  # the attached magnet's field over EARTH_FIELD
VIBRATIONS = ((1.0, (2.0, 5.0)), (3.0, (10.0, 30.0)), (3.0, (60.0, 80.0)), (10.0, (60.0, 80.0)))  # m/s² RMS, Hz
                                           # (60-80 Hz: above the 50 Hz Nyquist rate, sampled as 20-40 Hz)
TAPS = (100.0, 160.0)                      # s, the taps come in here (in 300 s of the default motion)
TAP_PERIOD, TAP_DURATION, TAP_G, TAP_SEED = 1.0, 0.02, (5.0, 10.0), 0  # s, s, g: the taps' pulses


def lasting(settings, duration):
    """`settings` for a recording of `duration` s."""
    return replace(settings, duration=duration)


def rotation_cases():
    """Constant rotations about up and east, pure and on the random motion, 9D; about up also 6D."""
    cases = []
    for axis_name, axis in ROTATION_AXES:
        for motion_name, motion in ROTATION_MOTIONS:
            for rate in ROTATION_RATES:
                settings = replace(lasting(motion, 600.0), constant_rotation=tuple(rate * DEG * a for a in axis))
                name = f"rotation {rate:g}°/s {axis_name} {motion_name}"
                cases.append(Case(f"{name} 9D", settings))
                if axis_name == "vertical":
                    cases.append(Case(f"{name} 6D", settings, use_mag=False))
    return cases


def bias_cases():
    """Constant gyro biases, a step mid-recording and a slow drift, under the random motion."""
    motion = lasting(MOTION, 600.0)
    step = replace(motion, gyr_bias_steps=((300.0, (DEG, DEG, DEG)),))
    return [Case("bias 0.5°/s each axis", replace(motion, gyr_bias=(0.5 * DEG,) * 3)),
            Case("bias 2°/s each axis", replace(motion, gyr_bias=(2.0 * DEG,) * 3)),
            Case("bias 0.5°/s z only", replace(motion, gyr_bias=(0.0, 0.0, 0.5 * DEG))),
            Case("bias 2°/s z only", replace(motion, gyr_bias=(0.0, 0.0, 2.0 * DEG))),
            Case("bias step +1°/s each axis at 300 s", step, event=(300.0, 300.0), undisturbed=motion),
            Case("bias drift 1°/s per 10 min each axis", replace(motion, gyr_bias_drift=(DEG / 600.0,) * 3))]


def input_cases():
    """Gaps (every sensor NaN) and bursts of invalid input in one sensor, during the random motion."""
    motion = lasting(MOTION, 300.0)
    bursts = (("gap 1 s", ("gyr", "acc", "mag"), math.nan, 1.0),
              ("gap 10 s", ("gyr", "acc", "mag"), math.nan, 10.0),
              ("gyr 1e6 rad/s 1 s", ("gyr",), 1e6, 1.0),
              ("gyr inf 2 s", ("gyr",), math.inf, 2.0),
              ("acc NaN 2 s", ("acc",), math.nan, 2.0),
              ("mag inf 2 s", ("mag",), math.inf, 2.0))
    cases = [Case(name, motion, functools.partial(replaced, sensors, value, EVENT_AT, EVENT_AT + duration),
                  event=(EVENT_AT, EVENT_AT + duration)) for name, sensors, value, duration in bursts]
    sideways = functools.partial(pushed_east, 5.0 * MOTION.g, EVENT_AT, EVENT_AT + 5.0)
    taps = (f"taps {TAP_G[0]:g}-{TAP_G[1]:g} g {TAP_DURATION * 1e3:g} ms every {TAP_PERIOD:g} s "
            f"for {TAPS[1] - TAPS[0]:g} s")
    return cases + [Case("acc +5 g sideways 5 s", motion, sideways, event=(EVENT_AT, EVENT_AT + 5.0)),
                    Case(taps, motion, functools.partial(tapped, *TAPS), event=TAPS)]


def disturbance_case(name, settings, event):
    """A case of a magnetic disturbance over `event`, against the same recording without it."""
    return Case(name, settings, event=event, undisturbed=without_disturbance(settings))


def magnet_cases():
    """A magnet parked near the moving sensor for 1 s to 5 min; one parked near the sensor at rest, there still as
    the motion starts."""
    cases = []
    for label, duration in (("1 s", 1.0), ("10 s", 10.0), ("60 s", 60.0), ("5 min", 300.0)):
        magnet = MagnetPass(t_start=MAGNET_AT, t_end=MAGNET_AT + duration, start=PARKED_MAGNET, end=PARKED_MAGNET)
        cases.append(disturbance_case(f"magnet {label}", replace(lasting(MOTION, 600.0), magnets=(magnet,)),
                                      (magnet.t_start, magnet.t_end)))
    magnet = MagnetPass(t_start=PLACED[0], t_end=PLACED[1], start=PARKED_MAGNET, end=PARKED_MAGNET)
    at_rest = replace(lasting(MOTION, 600.0), still=((0.0, AT_REST_UNTIL),), magnets=(magnet,))
    return cases + [disturbance_case("magnet at rest, then motion", at_rest, PLACED)]


def attached_cases():
    """A magnet attached to the sensor (a field fixed in body axes) of 0.1 to 3 times the Earth field, placed and
    removed in motion, and placed at rest, there as the motion starts (AT_REST_UNTIL s) and removed in motion."""
    cases = []
    for strength in ATTACHED_STRENGTHS:
        field_b = tuple(strength * EARTH_FIELD * axis for axis in ATTACHED_DIRECTION)
        attached = replace(lasting(MOTION, 600.0), body_fields=((*PLACED, field_b),))
        cases += [disturbance_case(f"attached magnet {strength:g}x in motion", attached, PLACED),
                  disturbance_case(f"attached magnet {strength:g}x at rest, then motion",
                                   replace(attached, still=((0.0, AT_REST_UNTIL),)), PLACED)]
    return cases


def environment_cases():
    """Vibration (VIBRATIONS, in place of the default motion's translation; tools/simulate.py takes the acceleration
    at the sample times, so above 50 Hz it aliases), and a magnetometer with hard and soft iron, with and without
    online calibration, under the random motion (which shows the magnetometer from one side only: a cap of the
    ellipsoid, not enough for the calibration to converge) and tumbling (every side)."""
    vibrations = [Case(f"vibration {rms:g} m/s² {band[0]:g}-{band[1]:g} Hz",
                       replace(lasting(MOTION, 300.0), translation_rms=rms, translation_band=band))
                  for rms, band in VIBRATIONS]
    uncalibrated = replace(lasting(MOTION, 600.0), mag_hard_iron=HARD_IRON, mag_soft_iron=SOFT_IRON)
    tumbling = replace(uncalibrated, rotation_rms=TUMBLING_RMS, rotation_band=TUMBLING_BAND)
    return vibrations + [
        Case("uncalibrated mag, calibration off", uncalibrated, params=(("mag_calibration", False),)),
        Case("uncalibrated mag, calibration on", uncalibrated, params=(("mag_calibration", True),)),
        Case("uncalibrated mag tumbling, calibration off", tumbling, params=(("mag_calibration", False),)),
        Case("uncalibrated mag tumbling, calibration on", tumbling, params=(("mag_calibration", True),))]


CASES = tuple(rotation_cases() + bias_cases() + input_cases() + magnet_cases() + attached_cases()
              + environment_cases())
PLOTTED = ("rotation 10°/s horizontal +motion 9D", "gap 10 s", "magnet 60 s", "bias step +1°/s each axis at 300 s")


def case_named(name):
    """The case of that name (KeyError if none)."""
    by_name = {case.name: case for case in CASES}
    return by_name[name]


# ---------------------------------------------------------------- running a case

@dataclass(frozen=True)
class Run:
    """A filter run over a recording's samples."""
    quaternion: np.ndarray                 # (N, 4) estimate after each sample, body -> ENU [w x y z]
    bias_index: np.ndarray                 # (M,) sample indices after which the bias was read
    bias: np.ndarray                       # (M, 3) rad/s, the estimated bias then; None: the filter has none


@dataclass(frozen=True)
class Outcome:
    """A case's figures (FIGURES: deg, s, deg/s; recovery inf: not recovered, None: no event) and per-sample
    errors (deg) for the plot."""
    case: Case
    t: np.ndarray
    errors: dict                           # {"tilt", "heading"}: (N,) deg (6D heading: the drift since SETTLE)
    figures: dict
    filter: str = SEPAHRS                  # SEPAHRS or a peer's label


@functools.lru_cache(maxsize=None)
def recorded(settings):
    """The simulated recording of `settings`, simulated once (a 600 s recording holds ~15 MB)."""
    return simulate(settings)


def bias_indices(count):
    """(M,) the index of the last sample of each chunk of BIAS_PERIOD samples (of `count`): the bias is read there."""
    return np.minimum(np.arange(BIAS_PERIOD, count + BIAS_PERIOD, BIAS_PERIOD), count) - 1


def sepahrs_run(samples, filter_params, use_mag, rate):
    """The C-backend Estimator(**filter_params) over `samples` at `rate` Hz, in chunks of BIAS_PERIOD samples
    to read the bias; without the magnetometer if not use_mag."""
    estimator = Estimator(backend="c", **dict(filter_params))
    quaternions, bias = [], []
    for start in range(0, len(samples.gyr), BIAS_PERIOD):
        chunk = slice(start, start + BIAS_PERIOD)
        mag = samples.mag[chunk] if use_mag else None
        quaternions.append(estimator.run(samples.gyr[chunk], samples.acc[chunk], mag, dt=1.0 / rate).quaternion)
        bias.append(estimator.bias)
    return Run(np.concatenate(quaternions), bias_indices(len(samples.gyr)), np.array(bias))


def peer_run(peer, samples, use_mag, rate):
    """The peer filter `peer` (bench/peer_filters.py) over `samples` at `rate` Hz, as a user feeds it; its bias
    read where sepahrs' is (None if it has no bias estimate)."""
    quaternion, bias = peer_filters.estimates(peer, samples.gyr, samples.acc, samples.mag if use_mag else None, rate)
    index = bias_indices(len(quaternion))
    return Run(quaternion, index, None if bias is None else bias[index])


def filter_run(samples, filter_params, peer, use_mag, rate):
    """sepahrs with `filter_params` (peer None) or the peer `peer` over `samples`."""
    if peer is None:
        return sepahrs_run(samples, filter_params, use_mag, rate)
    return peer_run(peer, samples, use_mag, rate)


@functools.lru_cache(maxsize=None)
def reference_run(settings, filter_params, peer, use_mag):
    """The filter's run over the unspoiled recording of `settings`: the reference of the recovery times."""
    return filter_run(as_recorded(recorded(settings)), filter_params, peer, use_mag, settings.rate)


def signed_heading(q_err):
    """(N,) rad in (-pi, pi]: the signed heading part (about ENU up) of the error quaternions; its magnitude is
    tools/metrics.py's heading error."""
    return wrapped(2.0 * np.arctan2(q_err[:, 3], q_err[:, 0]))


def wrapped(angles):
    """Angles (rad) wrapped into (-pi, pi]."""
    return np.pi - np.mod(np.pi - angles, 2.0 * np.pi)


def attitude_errors(q_est, recording, use_mag):
    """{"tilt", "heading"}: (N,) deg against the truth; 6D: the heading's drift since SETTLE s."""
    q_err = error_quaternion(q_est, recording.quaternion_true)
    heading = signed_heading(q_err)
    if not use_mag:
        heading = wrapped(heading - heading[np.searchsorted(recording.t, SETTLE)])
    return {"tilt": np.degrees(inclination_error(q_err)), "heading": np.degrees(np.abs(heading))}


def recovery_time(t, distance, threshold, t_end):
    """s from t_end until `distance` (at times t) stays within `threshold` to the end: 0 if it never leaves it
    after t_end, inf if it is outside at the end."""
    outside = (t >= t_end) & ~(distance <= threshold)  # NaN is outside
    if not outside.any():
        return 0.0
    last = np.flatnonzero(outside)[-1]
    return math.inf if last == len(t) - 1 else float(t[last + 1] - t_end)


def recovery_times(case, run, recording, filter_params, peer):
    """{"tilt", "heading", "bias"}: the recovery times (s) of an event case (see the module docstring); no bias
    time for a filter without a bias estimate."""
    t_start, t_end = case.event
    reference = reference_run(case.undisturbed or case.settings, filter_params, peer, case.use_mag)
    distance = error_angles(run.quaternion, reference.quaternion)
    times = {"tilt": recovery_time(recording.t, np.degrees(distance["inclination"]), RECOVERY["tilt"], t_end),
             "heading": recovery_time(recording.t, np.degrees(distance["heading"]), RECOVERY["heading"], t_end)}
    before = np.searchsorted(run.bias_index, np.searchsorted(recording.t, t_start)) - 1  # last reading before
    bias_unchanged = np.array_equal(recording.gyr_bias[run.bias_index[before]], recording.gyr_bias[-1])
    if run.bias is None or not bias_unchanged:
        return {**times, "bias": None}
    reading = np.maximum(np.searchsorted(reference.bias_index, run.bias_index, side="right") - 1, 0)
    bias_distance = np.degrees(np.linalg.norm(run.bias - reference.bias[reading], axis=1))  # at the same samples
    return {**times, "bias": recovery_time(recording.t[run.bias_index], bias_distance, RECOVERY["bias"], t_end)}


def peak_and_steady(t, errors):
    """(largest error after SETTLE s, RMS error over the last STEADY_PART of the recording), in the errors' unit."""
    steady = errors[t >= t[-1] * (1.0 - STEADY_PART)]
    return float(np.max(errors[t >= SETTLE])), float(np.sqrt(np.mean(steady ** 2)))


def evaluated(case, filter_params, peer=None):
    """The Outcome of `case` for sepahrs with the estimator parameters `filter_params` ((name, value), ...; the
    case's own parameters added), or, given `peer` (a key of bench/peer_filters.py's PEERS), for that peer with its
    own settings (filter_params unused) on the same samples."""
    filter_params = () if peer else tuple(sorted({**dict(filter_params), **dict(case.params)}.items()))
    recording = recorded(case.settings)
    run = filter_run(case.spoiled(recording), filter_params, peer, case.use_mag, case.settings.rate)
    errors = attitude_errors(run.quaternion, recording, case.use_mag)
    figures = {}
    for name in ("tilt", "heading"):
        figures[f"{name}_peak"], figures[f"{name}_steady"] = peak_and_steady(recording.t, errors[name])
    recovery = recovery_times(case, run, recording, filter_params, peer) if case.event else {}
    figures.update({f"recovery_{name}": recovery.get(name) for name in RECOVERY})
    figures["final_bias_error"] = (None if run.bias is None else
                                   float(np.degrees(np.linalg.norm(run.bias[-1] - recording.gyr_bias[-1]))))
    return Outcome(case, recording.t, errors, figures, peer_filters.PEERS[peer].label if peer else SEPAHRS)


# ---------------------------------------------------------------- report

COLUMNS = (("tilt_peak", "tilt peak (°)"), ("tilt_steady", "tilt steady (°)"),
           ("heading_peak", "heading peak (°)"), ("heading_steady", "heading steady (°)"),
           ("recovery_tilt", f"recovery tilt ≤ {RECOVERY['tilt']:g}° (s)"),
           ("recovery_heading", f"recovery heading ≤ {RECOVERY['heading']:g}° (s)"),
           ("recovery_bias", f"recovery bias ≤ {RECOVERY['bias']:g}°/s (s)"),
           ("final_bias_error", "final bias error (°/s)"))


def cell(value, key):
    """A table cell: '—' for no value, 'not recovered' for inf, else 1 (s) or 2 (deg) or 3 (deg/s) decimals."""
    if value is None:
        return "—"
    if math.isinf(value):
        return "not recovered"
    decimals = 1 if key.startswith("recovery") else 3 if key == "final_bias_error" else 2
    return f"{value:.{decimals}f}"


def table(rows):
    """The markdown table: for each case (an item of `rows`: its Outcomes, sepahrs' first) a line per filter, the
    case named on the first."""
    lines = ["| case | filter | " + " | ".join(title for _, title in COLUMNS) + " |",
             "|---|---|" + "---:|" * len(COLUMNS)]
    lines += [f"| {o.case.name if i == 0 else ''} | {o.filter} | "
              + " | ".join(cell(o.figures[key], key) for key, _ in COLUMNS) + " |"
              for outcomes in rows for i, o in enumerate(outcomes)]
    return "\n".join(lines)


def preamble(filter_params, peers):
    """The lines above the table: the filters and how each figure is measured."""
    beside = (f" Beside it, on the same samples (bench/peer_filters.py; a sample without a finite gyroscope skipped, "
              f"a non-finite accelerometer or magnetometer sample given as none): "
              f"{', '.join(peer_filters.described(peer) for peer in peers)}." if peers else "")
    return (f"Filter: sepahrs {dict(filter_params)}, C backend, 100 Hz.{beside} Peak: after the first {SETTLE:g} s; "
            f"steady: RMS over the last third of the recording; recovery: from the event's end until the estimate "
            f"stays within the threshold of the same filter's undisturbed run's (the same recording without the "
            f"event), the bias within the threshold of that run's bias; —: no event, or no bias "
            f"estimate (Fusion). 6D rows: heading = drift since {SETTLE:g} s (unobservable).")


def json_figures(figures):
    """The figures for JSON: inf as "not recovered", none (no event, no bias estimate) as null."""
    return {key: "not recovered" if value is not None and math.isinf(value) else value
            for key, value in figures.items()}


def json_rows(rows):
    """[{"case": name, figure: value, ..., "peers": {label: {figure: value, ...}}}]: sepahrs' figures, the peers'."""
    return [{"case": outcomes[0].case.name, **json_figures(outcomes[0].figures),
             "peers": {o.filter: json_figures(o.figures) for o in outcomes[1:]}} for outcomes in rows]


def write_plot(path, outcomes):
    """PNG of sepahrs' tilt and heading errors against time of the PLOTTED cases run (else of the first four)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    shown = [o for o in outcomes if o.case.name in PLOTTED] or outcomes[:4]
    figure, axes = plt.subplots(len(shown), 1, figsize=(8, 2.4 * len(shown)), squeeze=False)
    for ax, outcome in zip(axes[:, 0], shown):
        for name in ("tilt", "heading"):
            ax.plot(outcome.t, outcome.errors[name], linewidth=0.7, label=name)
        if outcome.case.event:
            ax.axvspan(*outcome.case.event, color="0.85", label="event")
        ax.set(ylabel="error (°)", title=outcome.case.name, yscale="log", ylim=(1e-3, 180.0))
        ax.legend(fontsize=7, loc="upper right")
    axes[-1, 0].set_xlabel("time (s)")
    saved_png(plt, figure, path)


def selected_cases(texts):
    """The cases whose name contains one of `texts` (all if none given)."""
    return [case for case in CASES if not texts or any(text in case.name for text in texts)]


def parse_args(argv):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    add_form_arguments(parser)
    parser.add_argument("--param", action="append", default=[], metavar="K=V",
                        help="an estimator parameter (docs/parameters.md), e.g. tau_mag=30; repeatable")
    parser.add_argument("--case", action="append", default=[], metavar="TEXT",
                        help="run only the cases whose name contains TEXT; repeatable")
    parser.add_argument("--peers", choices=("none", *peer_filters.PEERS, "all"), default="all",
                        help="the peer filters run beside sepahrs (default all)")
    parser.add_argument("--json", type=Path, metavar="FILE", help="write every row's figures as JSON")
    parser.add_argument("--plot", type=Path, metavar="FILE", help="write a PNG of the errors against time")
    return parser.parse_args(argv)


def main(argv=None):
    args = parse_args(argv)
    try:
        filter_params = tuple({"scheme": args.scheme, "attitude": args.attitude, **parsed_params(args.param)}.items())
        Estimator(backend="c", **dict(filter_params))  # a bad combination fails here, before any case runs
    except (TypeError, ValueError) as error:
        print(f"robustness: {error}", file=sys.stderr)
        return 2
    cases = selected_cases(args.case)
    if not cases:
        print(f"robustness: no case name contains any of {args.case}", file=sys.stderr)
        return 2
    peers, notes = peer_filters.installed({"none": [], "all": list(peer_filters.PEERS)}.get(args.peers, [args.peers]))
    for note in notes:
        print(f"robustness: {note}", file=sys.stderr)
    rows = []
    for done, case in enumerate(cases):
        progress(done, len(cases), case.name)
        rows.append([evaluated(case, filter_params), *(evaluated(case, filter_params, peer) for peer in peers)])
    progress(len(cases), len(cases), "done")
    print(preamble(filter_params, peers) + "\n")
    print(table(rows))
    if args.json:
        args.json.write_text(json.dumps(json_rows(rows), indent=2, ensure_ascii=False) + "\n")
    if args.plot:
        write_plot(args.plot, [outcomes[0] for outcomes in rows])
    return 0


if __name__ == "__main__":
    sys.exit(main())
