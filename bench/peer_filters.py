"""The peers of the robustness suite (bench/robustness.py), run from Python on the samples sepahrs sees.

- VQF (package vqf): VQF(1 / rate) with its default parameters, updateBatch (compiled, one call): quat9D, or
  quat6D without the magnetometer, and its gyroscope bias estimate `bias` (rad/s);
- x-io Fusion (package imufusion): Ahrs with x-io's recommended settings, as bench/fusion_settings.h (ENU, gain 0.5,
  gyroscope range 2000 °/s, acceleration and magnetic rejection 10°, rejection timeout 5 s), update, or
  update_no_magnetometer without the magnetometer, one sample per call in a Python loop; gyroscope in °/s,
  accelerometer in g, the quaternion from get_quaternion ([w x y z]). It has no bias estimate (None). imufusion
  1.3.3's AhrsSettings(...) (its rejection timeout in s, not samples) ignores its `convention` keyword
  (bench/accuracy.py): the attribute is set after construction.

Frames: both give body -> ENU [w x y z] quaternions as sepahrs, no mapping. Found on a simulated recording without
disturbance (tools/simulate.py's default motion, 120 s, starting with the body axes on ENU): over its second
minute the signed heading error (about up) of VQF's quat9D averages -0.3° and Fusion's (ENU) -0.02°, where an
earth frame with x toward magnetic north (NWU) would show 90°. VQF's quat6D and Fusion without the magnetometer
have a heading of their own start, which the suite's 6D rows do not compare (they show the drift).

Invalid input: neither peer takes NaN or inf (Fusion's quaternion turns NaN for good; VQF's restarts or goes
astray), so each is fed what a user would feed it. A sample whose gyroscope is not finite is skipped (not given to
the peer; its estimate is held from the sample before, the identity before the first): there is no rate to
integrate. A non-finite accelerometer or magnetometer sample is given as [0 0 0], which both peers take as no
sample of that sensor (VQF's updateAcc and updateMag return on it, Fusion's update ignores a zero accelerometer and
magnetometer), so the gyroscope is still integrated. Finite samples (a huge rate, +5 g) go in as they are.
"""
import importlib.metadata
import importlib.util
from typing import Callable, NamedTuple

import numpy as np

STANDARD_GRAVITY = 9.81  # m/s² per g, to give Fusion its accelerometer in g (as bench/accuracy.py)
IDENTITY = np.array([1.0, 0.0, 0.0, 0.0])


def vqf_estimates(gyr, acc, mag, rate):
    """(quaternions (N, 4), biases (N, 3) rad/s) of VQF with its defaults; mag None: 6D."""
    from vqf import VQF
    out = VQF(1.0 / rate).updateBatch(gyr, acc, mag)
    return out["quat6D" if mag is None else "quat9D"], out["bias"]


def fusion_estimates(gyr, acc, mag, rate):
    """(quaternions (N, 4), None) of x-io Fusion with its recommended settings; mag None: 6D."""
    import imufusion
    settings = imufusion.AhrsSettings(sample_rate=rate, gain=0.5, gyroscope_range=2000.0, acceleration_rejection=10.0,
                                      magnetic_rejection=10.0, rejection_timeout=5.0)
    settings.convention = imufusion.CONVENTION_ENU  # the constructor ignores `convention`
    ahrs = imufusion.Ahrs()
    ahrs.set_settings(settings)
    gyr, acc = np.degrees(gyr), acc / STANDARD_GRAVITY
    q = np.empty((len(gyr), 4))
    for k in range(len(gyr)):
        if mag is None:
            ahrs.update_no_magnetometer(gyr[k], acc[k])
        else:
            ahrs.update(gyr[k], acc[k], mag[k])
        q[k] = ahrs.get_quaternion()
    return q, None


class Peer(NamedTuple):
    """A peer filter: its name in the suite's table, the package it needs, its settings in words and its run."""
    label: str
    package: str
    settings: str
    estimates: Callable                    # (gyr, acc, mag or None, rate) -> (quaternions, biases or None)


PEERS = {"vqf": Peer("VQF", "vqf", "default parameters", vqf_estimates),
         "fusion": Peer("Fusion", "imufusion", "x-io's recommended settings as bench/fusion_settings.h",
                        fusion_estimates)}


def described(name):
    """The peer's label, its package's version and its settings, e.g. "VQF 2.1.2 (default parameters)"."""
    peer = PEERS[name]
    return f"{peer.label} {importlib.metadata.version(peer.package)} ({peer.settings})"


def installed(names):
    """The names among `names` (keys of PEERS) whose package is installed, and a note for each other."""
    missing = [name for name in names if importlib.util.find_spec(PEERS[name].package) is None]
    notes = [f"the {PEERS[name].package} package is not installed: no {PEERS[name].label} figures"
             for name in missing]
    return [name for name in names if name not in missing], notes


def without_invalid(values):
    """`values` (N, 3) with every row that is not finite set to [0 0 0] (the peers' "no sample")."""
    return np.where(np.isfinite(values).all(axis=1, keepdims=True), values, 0.0)


def held(values, kept, before):
    """(N, ...) per sample: the row of `values` (one per kept sample) of the last kept sample up to it, `before`
    until the first."""
    last = np.cumsum(kept) - 1
    return np.where((last >= 0)[:, None], values[np.maximum(last, 0)], before)


def estimates(name, gyr, acc, mag, rate):
    """(quaternions (N, 4) body -> ENU, biases (N, 3) rad/s or None) of the peer `name` over the samples (mag None:
    6D), fed as a user would (the module docstring): a sample without a finite gyroscope skipped, the estimate
    held over it."""
    kept = np.isfinite(gyr).all(axis=1)
    mag = None if mag is None else np.ascontiguousarray(without_invalid(mag)[kept])
    q, bias = PEERS[name].estimates(np.ascontiguousarray(gyr[kept]), np.ascontiguousarray(without_invalid(acc)[kept]),
                                    mag, rate)
    return held(q, kept, IDENTITY), None if bias is None else held(bias, kept, np.zeros(3))
