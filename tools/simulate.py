"""Simulated IMU recordings with known truth: smooth motion, sensor errors, a magnet passing by.

Frames and conventions as everywhere in sepahrs: n = ENU (east, magnetic north, up),
b = sensor axes; quaternions [w x y z] rotate body -> ENU; C = C_{n->b} = R(q)^T.

Truth model
- Rotation: the body rate is a random part, a sum of random-phase sinusoids per axis with
  a set RMS of |ω|, plus an optional constant rotation ω_n given in n (a turntable about
  up, a roll about east): ω_k = ω_random(t_k - Δt/2) + C_{k-1} ω_n. It is held constant
  over each sample interval (t_{k-1}, t_k], and the attitude is integrated EXACTLY over
  that interval with the quaternion exponential, q_k = q_{k-1} ⊗ exp(ω_k Δt / 2). Gyro
  sample k reports ω_k (+ errors), so feeding the noise-free gyro to an exact integrator
  reproduces the truth to rounding. A body rate held constant keeps its direction in n
  over the interval, so the rate in n is exactly ω_n + R_{k-1} ω_random: without random
  motion the truth is the pure rotation q_k = exp(ω_n t_k / 2) ⊗ q_0.
- Translation: the linear acceleration a_n(t) is a sum of sinusoids as well; the
  position is its closed-form double integral, an oscillation about the origin.
- Still intervals (optional): during each (t_start, t_end) the sensor is held still. The
  rate and the position are multiplied by an envelope e(t) that is 0 inside the interval
  and rises to 1 over `still_ramp` seconds on either side (quintic smoothstep, so the
  acceleration stays continuous); the linear acceleration is the exact second derivative
  of the enveloped position, e p'' + 2 e' p' + e'' p. The envelope stops the constant
  rotation too. Without still intervals e = 1 and the recording is exactly the one
  without the option.
- Sensors (paper's "position sensors" plus gyros):
    gyr_k = ω_k + b_k + w_g,            b_k = b_0 + drift·t_k + steps before t_k + random walk
    acc_k = C_k (a_n + [0, 0, g]) + w_a  (specific force; at rest g·C[:, 2])
    mag_k = S C_k (B_earth + B_dist) + h + B_body + w_m   (S soft iron, h hard iron, B_body body fields)
  White noise is set by its density; the per-sample standard deviation is
  density·sqrt(rate).
- Magnetic disturbance: magnets (point dipoles) carried past the sensor on straight
  lines in n, each present only during its [t_start, t_end]. The field of a dipole m
  at r (from the magnet to the sensor) is B = μ0/(4π) (3 r̂ (r̂·m) − m) / |r|³.
  Body fields (optional): fields constant in body axes (a magnet attached to the sensor, a hard
  iron that appears at t_start and goes at t_end), added to the magnetometer as the hard iron is.

Every random stream (motion, each sensor's noise, the bias walk) comes from its own
child of `numpy.random.SeedSequence(seed)`: a recording is a function of its settings,
and changing one sensor's noise level or the magnets leaves every other stream as it was.
Every option's default leaves the recording exactly (to the bit) as it was without it.
"""
from dataclasses import dataclass, field, replace

import numpy as np

from sepahrs.runtime.rotations import dcms_from_quaternions, quaternion_conjugate, quaternion_product

MU0_OVER_4PI = 1e-7          # T·m/A, magnetic constant over 4π
MICROTESLA_PER_TESLA = 1e6   # the simulated magnetometer reads µT
RANDOM_STREAMS = ("rotation", "translation", "gyr_noise", "gyr_bias_walk", "acc_noise", "mag_noise")


@dataclass(frozen=True)
class MagnetPass:
    """A magnet (point dipole) moved at constant velocity on a straight line in n.

    It is present only while t_start <= t <= t_end and travels from `start` to `end`.
    Positions are relative to the sensor's mean position (the origin of its motion).
    """
    t_start: float = 20.0                 # s, the magnet appears at `start`
    t_end: float = 35.0                   # s, the magnet reaches `end` and is removed
    start: tuple = (0.2, -1.0, 0.0)       # m, position in n (ENU) at t_start: 20 cm east, 1 m south
    end: tuple = (0.2, 1.0, 0.0)          # m, position in n (ENU) at t_end: 20 cm east, 1 m north
    moment: tuple = (3.0, 0.0, 3.0)       # A·m², dipole moment in n (|m| ≈ 4: a 15 mm NdFeB cube)


@dataclass(frozen=True)
class SimulationSettings:
    """Everything a simulated recording depends on; the defaults are a consumer-grade MEMS IMU."""
    duration: float = 60.0                # s, length of the recording
    rate: float = 100.0                   # Hz, sample rate of all sensors
    seed: int = 0                         # seed of every random stream
    # motion
    initial_quaternion: tuple = (1.0, 0.0, 0.0, 0.0)  # attitude at t = 0, body -> ENU, [w x y z]
    rotation_rms: float = 0.5             # rad/s, RMS of the body rate |ω|
    rotation_band: tuple = (0.05, 0.5)    # Hz, frequencies of the rate sinusoids are drawn uniformly here
    translation_rms: float = 0.3          # m/s², RMS of the linear acceleration |a_n|
    translation_band: tuple = (0.2, 1.0)  # Hz, frequencies of the acceleration sinusoids
    sinusoids_per_axis: int = 4           # number of random sinusoids summed per axis (rate and acceleration)
    constant_rotation: tuple = (0.0, 0.0, 0.0)  # rad/s, angular velocity in n (ENU) added to the random motion:
                                          # (0, 0, w) a turntable about up, (w, 0, 0) a roll about east
    # environment
    g: float = 9.81                       # m/s², gravity
    field_h: float = 18.964               # µT, horizontal Earth field H (Kyiv, as in the paper)
    field_z: float = -46.962              # µT, vertical (up) Earth field Z (negative: pointing down)
    magnets: tuple = ()                   # MagnetPass episodes of magnetic disturbance
    body_fields: tuple = ()               # (t_start, t_end, (bx, by, bz)) s and µT: a field fixed in body axes,
                                          # present while t_start <= t <= t_end (a magnet attached to the sensor)
    still: tuple = ()                     # (t_start, t_end) s intervals in which the sensor is held still: rate
                                          # and linear acceleration exactly 0 (sorted, at least 2 still_ramp apart)
    still_ramp: float = 1.0               # s, the motion fades out before and back in after each still interval
    disturbance_threshold: float = 0.01   # a sample is `disturbed` when |B_dist| > this fraction of |B_earth|
    # gyroscope
    gyr_noise_density: float = 1.5e-4     # rad/s/√Hz, white noise (≈ 0.009 °/s/√Hz)
    gyr_bias: tuple = (0.0, 0.0, 0.0)     # rad/s, bias at t = 0
    gyr_bias_walk: float = 0.0            # rad/s/√s, bias random walk (bias std grows as this·sqrt(t))
    gyr_bias_drift: tuple = (0.0, 0.0, 0.0)  # rad/s per s, linear drift of the bias (b grows by this·t)
    gyr_bias_steps: tuple = ()            # (t, (bx, by, bz)) pairs, s and rad/s: from time t on (samples t_k >= t)
                                          # the bias is larger by that vector
    # accelerometer
    acc_noise_density: float = 1.5e-3     # m/s²/√Hz, white noise (≈ 150 µg/√Hz)
    # magnetometer
    mag_noise_density: float = 0.03       # µT/√Hz, white noise (0.3 µT per sample at 100 Hz)
    mag_hard_iron: tuple = (0.0, 0.0, 0.0)  # µT, offset h added in body axes
    mag_soft_iron: tuple = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))  # 3x3 matrix S applied in body axes


@dataclass(frozen=True)
class Recording:
    """A simulated recording: sensor samples (N rows) and the truth behind them."""
    t: np.ndarray                # (N,) s, sample times from 0
    gyr: np.ndarray              # (N, 3) rad/s, gyroscope
    acc: np.ndarray              # (N, 3) m/s², accelerometer
    mag: np.ndarray              # (N, 3) µT, magnetometer
    quaternion_true: np.ndarray  # (N, 4) true attitude, body -> ENU, [w x y z]
    dcm_true: np.ndarray         # (N, 3, 3) true C_{n->b}
    disturbed: np.ndarray        # (N,) bool, magnet and body field above the settings' disturbance_threshold
    still: np.ndarray            # (N,) bool, inside a still interval (rate and linear acceleration exactly 0)
    rate: float                  # Hz
    gyr_bias: np.ndarray         # (N, 3) rad/s, true gyroscope bias
    position: np.ndarray         # (N, 3) m, true sensor position in n
    mag_disturbance: np.ndarray  # (N, 3) µT, field of the magnets at the sensor and of the body fields, in n
    settings: SimulationSettings = field(repr=False)


@dataclass(frozen=True)
class RandomSinusoids:
    """v_i(t) = A Σ_j sin(2π f_ij t + φ_ij) for axes i = 0..2, a smooth random vector signal."""
    amplitude: float             # common amplitude A of every sinusoid
    frequency: np.ndarray        # (3, n) Hz
    phase: np.ndarray            # (3, n) rad

    def value(self, t):
        """(N, 3) samples of v at the times t."""
        return self.amplitude * np.sin(self._angles(t)).sum(axis=-1)

    def integral(self, t):
        """(N, 3) samples of the zero-mean antiderivative of v."""
        omega = 2.0 * np.pi * self.frequency
        return -self.amplitude * (np.cos(self._angles(t)) / omega).sum(axis=-1)

    def double_integral(self, t):
        """(N, 3) samples of the zero-mean second antiderivative of v (no drift terms)."""
        omega = 2.0 * np.pi * self.frequency
        return -self.amplitude * (np.sin(self._angles(t)) / omega ** 2).sum(axis=-1)

    def _angles(self, t):
        return 2.0 * np.pi * self.frequency * np.asarray(t)[:, None, None] + self.phase


def random_sinusoids(rng, rms, band, count):
    """Sinusoids with frequencies uniform in `band` [Hz], random phases, and RMS of |v| equal to `rms`."""
    frequency = rng.uniform(band[0], band[1], size=(3, count))
    phase = rng.uniform(0.0, 2.0 * np.pi, size=(3, count))
    return RandomSinusoids(rms * np.sqrt(2.0 / (3 * count)), frequency, phase)  # each sinusoid has mean square A²/2


def smoothstep(x):
    """(s, s', s'') of the quintic smoothstep s(x) = 10 x^3 - 15 x^4 + 6 x^5, x clipped to [0, 1]."""
    x = np.clip(x, 0.0, 1.0)
    return x ** 3 * (10.0 - 15.0 * x + 6.0 * x ** 2), 30.0 * x ** 2 * (1.0 - x) ** 2, 60.0 * x * (1.0 - x) * (1.0 - 2.0 * x)


def still_envelope(settings, t):
    """(e, e', e'') at times t: 0 inside the still intervals, 1 from still_ramp away (the ramps do not overlap,
    so the product of the intervals' envelopes has the sums of their derivatives)."""
    t = np.asarray(t, dtype=float)
    e, de, dde = np.ones_like(t), np.zeros_like(t), np.zeros_like(t)
    ramp = settings.still_ramp
    for t_start, t_end in settings.still:
        distance = np.maximum(np.maximum(t_start - t, t - t_end), 0.0)  # s, outside the interval
        direction = np.sign(t - t_end) * (t > t_end) + np.sign(t - t_start) * (t < t_start)
        s, ds, dds = smoothstep(distance / ramp)
        e, de, dde = e * s, de + direction * ds / ramp, dde + dds / ramp ** 2
    return e, de, dde


def random_streams(seed):
    """One independent numpy Generator per name in RANDOM_STREAMS."""
    children = np.random.SeedSequence(seed).spawn(len(RANDOM_STREAMS))
    return {name: np.random.default_rng(child) for name, child in zip(RANDOM_STREAMS, children)}


def sample_times(settings):
    """(N,) s: 0, 1/rate, ... up to duration."""
    return np.arange(int(round(settings.duration * settings.rate)) + 1) / settings.rate


def quaternion_exponential(rotation_vector):
    """exp([0, φ/2]) = [cos(|φ|/2), sin(|φ|/2) φ/|φ|] per row of the (N, 3) rotation vectors φ, rad."""
    angle = np.linalg.norm(rotation_vector, axis=-1, keepdims=True)
    vector = 0.5 * rotation_vector * np.sinc(angle / (2.0 * np.pi))  # sinc(x) = sin(πx)/(πx), no 0/0
    return np.concatenate([np.cos(0.5 * angle), vector], axis=-1)


def rotated_to_body(q, vector_n):
    """(3,) v_b = C v_n = q* ⊗ [0, v_n] ⊗ q for the body -> ENU quaternion q (4,)."""
    return quaternion_product(quaternion_product(quaternion_conjugate(q), [0.0, *vector_n]), q)[1:]


def integrated_quaternions(q0, body_rates, rates_n, dt):
    """(quaternions (N, 4), rates (N, 3) rad/s): q_0 = q0 and q_k = q_{k-1} ⊗ exp(ω_k dt / 2) with the body rate
    ω_k = body_rates_k + C_{k-1} rates_n_k (rates_n (N, 3) rad/s in n); row 0 of the rates is not used.
    Without rates in n every step is known up front and computed at once."""
    rates = np.array(body_rates, dtype=float)
    steps = quaternion_exponential(rates * dt)
    rotating_in_n = np.any(rates_n)
    q = np.empty_like(steps)
    q[0] = np.asarray(q0, dtype=float) / np.linalg.norm(q0)
    for k in range(1, len(q)):
        if rotating_in_n:
            rates[k] += rotated_to_body(q[k - 1], rates_n[k])
            steps[k] = quaternion_exponential(rates[k] * dt)
        product = quaternion_product(q[k - 1], steps[k])
        q[k] = product / np.linalg.norm(product)  # removes the rounding drift of the norm only
    return q, rates


def in_body(dcm, vectors_n):
    """(N, 3) v_b = C v_n per sample (dcm (N, 3, 3), vectors_n (N, 3) or (3,))."""
    return np.einsum("nij,nj->ni", dcm, np.broadcast_to(vectors_n, (len(dcm), 3)))


def dipole_field(r, moment):
    """(N, 3) µT, field of a point dipole `moment` [A·m²] at offsets r [m] (N, 3) from the dipole."""
    r = np.asarray(r, dtype=float)
    distance = np.linalg.norm(r, axis=-1, keepdims=True)
    r_hat = r / distance
    m = np.asarray(moment, dtype=float)
    tesla = MU0_OVER_4PI * (3.0 * r_hat * (r_hat @ m)[:, None] - m) / distance ** 3
    return MICROTESLA_PER_TESLA * tesla


def magnet_positions(magnet, t):
    """(N, 3) m, the magnet's position in n at times t, moving linearly from start (t_start) to end (t_end)."""
    fraction = (np.asarray(t) - magnet.t_start) / (magnet.t_end - magnet.t_start)
    return np.asarray(magnet.start) + fraction[:, None] * (np.asarray(magnet.end) - np.asarray(magnet.start))


def disturbance_field(magnets, t, sensor_position):
    """(N, 3) µT in n: the summed field of the magnets present at each time, at the sensor's position."""
    total = np.zeros((len(t), 3))
    for magnet in magnets:
        present = (t >= magnet.t_start) & (t <= magnet.t_end)
        offset = sensor_position[present] - magnet_positions(magnet, t[present])
        total[present] += dipole_field(offset, magnet.moment)
    return total


def with_body_fields(settings, t, dcm, mag, disturbance):
    """(mag, disturbance): the magnetometer samples (N, 3) µT with each of the body_fields added in body axes while
    present, and the disturbance in n (N, 3) µT with the same fields in n (C^T b) added."""
    mag, disturbance = mag.copy(), disturbance.copy()
    for t_start, t_end, field_b in settings.body_fields:
        present = (t >= t_start) & (t <= t_end)
        mag[present] += field_b
        disturbance[present] += np.einsum("nji,j->ni", dcm[present], field_b)
    return mag, disturbance


def scheduled_biases(settings, t):
    """(N, 3) rad/s, the bias without its random walk: gyr_bias + gyr_bias_drift·t + the gyr_bias_steps up to t."""
    bias = np.asarray(settings.gyr_bias) + np.asarray(settings.gyr_bias_drift) * t[:, None]
    for t_step, jump in settings.gyr_bias_steps:
        bias = bias + (t >= t_step)[:, None] * np.asarray(jump, dtype=float)
    return bias


def gyroscope_biases(settings, rng, t):
    """(N, 3) rad/s: the scheduled bias plus a random walk with increments of std gyr_bias_walk·sqrt(dt)."""
    walk = settings.gyr_bias_walk * np.sqrt(1.0 / settings.rate) * rng.standard_normal((len(t), 3))
    walk[0] = 0.0
    return scheduled_biases(settings, t) + np.cumsum(walk, axis=0)


def white_noise(rng, density, rate, count):
    """(N, 3) samples of white noise of spectral density `density` [unit/√Hz] at `rate` [Hz]."""
    return density * np.sqrt(rate) * rng.standard_normal((count, 3))


def earth_field(settings):
    """(3,) µT, the Earth field in n: [0, H, Z]."""
    return np.array([0.0, settings.field_h, settings.field_z])


def magnetometer(settings, dcm, field_n, noise):
    """(N, 3) µT, m = S C B_n + h + noise."""
    return in_body(dcm, field_n) @ np.asarray(settings.mag_soft_iron).T + np.asarray(settings.mag_hard_iron) + noise


def checked(settings):
    """`settings`, or ValueError naming the first setting out of its range."""
    problems = [(settings.duration > 0, "duration must be > 0 s"),
                (settings.rate > 0, "rate must be > 0 Hz"),
                (settings.sinusoids_per_axis >= 1, "sinusoids_per_axis must be >= 1"),
                (0 < settings.rotation_band[0] <= settings.rotation_band[1],
                 "rotation_band must be 0 < low <= high Hz"),
                (0 < settings.translation_band[0] <= settings.translation_band[1],
                 "translation_band must be 0 < low <= high Hz"),
                (np.linalg.norm(settings.initial_quaternion) > 0, "initial_quaternion must not be zero")]
    problems += [(m.t_end > m.t_start, f"magnet {i}: t_end must be > t_start") for i, m in enumerate(settings.magnets)]
    problems += [check for i, (t_start, t_end, field_b) in enumerate(settings.body_fields)
                 for check in ((t_end > t_start, f"body field {i}: t_end must be > t_start"),
                               (np.shape(field_b) == (3,), f"body field {i}: the field must have 3 components"))]
    problems += [(np.shape(settings.constant_rotation) == (3,), "constant_rotation must have 3 components"),
                 (np.shape(settings.gyr_bias_drift) == (3,), "gyr_bias_drift must have 3 components")]
    problems += [(np.shape(jump) == (3,), f"gyr_bias_steps {i}: the jump must have 3 components")
                 for i, (_, jump) in enumerate(settings.gyr_bias_steps)]
    problems += [(settings.still_ramp > 0, "still_ramp must be > 0 s")]
    problems += [(t_end > t_start, f"still interval {i}: t_end must be > t_start")
                 for i, (t_start, t_end) in enumerate(settings.still)]
    problems += [(after[0] - before[1] >= 2 * settings.still_ramp,
                  f"still intervals {i} and {i + 1}: must be sorted and at least 2 still_ramp apart")
                 for i, (before, after) in enumerate(zip(settings.still, settings.still[1:]))]
    for ok, message in problems:
        if not ok:
            raise ValueError(f"SimulationSettings: {message}")
    return settings


def simulate(settings=SimulationSettings()):
    """The Recording of `settings`: deterministic for a given seed."""
    settings = checked(settings)
    rng = random_streams(settings.seed)
    t = sample_times(settings)
    count, dt = len(t), 1.0 / settings.rate
    rotation = random_sinusoids(rng["rotation"], settings.rotation_rms, settings.rotation_band,
                                settings.sinusoids_per_axis)
    translation = random_sinusoids(rng["translation"], settings.translation_rms, settings.translation_band,
                                   settings.sinusoids_per_axis)
    envelope = still_envelope(settings, t - 0.5 * dt)[0][:, None]  # at the middle of (t_{k-1}, t_k], held over it
    random_rates = rotation.value(t - 0.5 * dt) * envelope
    rates_n = envelope * np.asarray(settings.constant_rotation, dtype=float)  # still intervals stop it too
    quaternions, body_rates = integrated_quaternions(settings.initial_quaternion, random_rates, rates_n, dt)
    dcm = dcms_from_quaternions(quaternions)
    e, de, dde = (v[:, None] for v in still_envelope(settings, t))
    position = e * translation.double_integral(t)
    linear_acceleration = e * translation.value(t) + 2.0 * de * translation.integral(t) \
        + dde * translation.double_integral(t)
    magnets = disturbance_field(settings.magnets, t, position)
    earth = earth_field(settings)
    biases = gyroscope_biases(settings, rng["gyr_bias_walk"], t)
    mag_noise = white_noise(rng["mag_noise"], settings.mag_noise_density, settings.rate, count)
    mag, disturbance = with_body_fields(settings, t, dcm, magnetometer(settings, dcm, earth + magnets, mag_noise),
                                        magnets)
    return Recording(
        t=t,
        gyr=body_rates + biases + white_noise(rng["gyr_noise"], settings.gyr_noise_density, settings.rate, count),
        acc=in_body(dcm, linear_acceleration + [0.0, 0.0, settings.g])
        + white_noise(rng["acc_noise"], settings.acc_noise_density, settings.rate, count),
        mag=mag,
        quaternion_true=quaternions,
        dcm_true=dcm,
        disturbed=np.linalg.norm(disturbance, axis=1) > settings.disturbance_threshold * np.linalg.norm(earth),
        still=e[:, 0] == 0.0,
        rate=settings.rate,
        gyr_bias=biases,
        position=position,
        mag_disturbance=disturbance,
        settings=settings,
    )


def without_disturbance(settings):
    """The same settings (same seed, motion and noise) with the magnets and the body fields removed."""
    return replace(settings, magnets=(), body_fields=())

