"""The magnetometer calibration's edges, with mag_calibration on, in the C runtime (double and float, built here from
runtime/c and the generated filter) and both backends of the Estimator:

- a magnetometer reading or a hard iron that overflows the calibration's step is a magnetometer rejection
  (MAG_REJECTED, the calibration kept), never SAMPLE_REJECTED: the 6D filter on the same samples has no flag;
- mag_calibration_hard_iron_std and mag_calibration_soft_iron_std are bounded (1e300 put inf into the covariance);
- sepahrs_set_mag_calibration / Estimator.set_mag_calibration refuse a soft iron that is not symmetric positive
  definite (W = 0, -I, singular, a NaN in the lower triangle) and a hard iron that is not finite, the calibration
  unchanged; the C and Python checks decide alike;
- sepahrs_get_mag_calibration of a state without a filter (a zeroed struct, a failed init) is no calibration, not
  converged.
"""
import ctypes
import math
import subprocess

import numpy as np
import pytest

import kernel_loader
from sepahrs.generated.python.model import SIZES
from sepahrs.runtime import Estimator, Status
from sepahrs.runtime import c_backend
from sepahrs.runtime.params import checked_params
from sepahrs.runtime.rotations import dcms_from_quaternions
from sepahrs.runtime import python_backend
from sepahrs.tools.simulate import SimulationSettings, simulate

ROOT = kernel_loader.GENERATED_C.parents[1]
RUNTIME_C = ROOT / "runtime" / "c"
BACKENDS = ["c", "python"]
PRECISIONS = kernel_loader.PRECISIONS
NAN, INF = math.nan, math.inf


def recording(duration=12.0):
    """`duration` s of motion at 100 Hz, the magnetometer through a board's hard and soft iron."""
    return simulate(SimulationSettings(duration=duration, seed=3, rotation_rms=1.0, mag_hard_iron=(10.0, -5.0, 3.0),
                                       mag_soft_iron=((1.1, 0.05, 0.0), (0.05, 0.95, 0.02), (0.0, 0.02, 1.0))))


class Runtime:
    """A sepahrs_state of the C runtime in one precision, through ctypes."""

    def __init__(self, library, precision, **params):
        self.lib, self.precision = library, precision
        self.real = kernel_loader._CTYPES[precision]
        self.state = (ctypes.c_double * (library.sepahrs_state_size() // 8 + 1))()
        self.params = kernel_loader.c_params(checked_params(**params), precision) if params is not None else None
        self.init_status = library.sepahrs_init(self.state, ctypes.byref(self.params))

    def vector(self, values):
        return (self.real * len(values))(*values)

    def update(self, gyr, acc, mag, dt):
        return self.lib.sepahrs_update(self.state, self.vector(gyr), self.vector(acc),
                                       None if mag is None else self.vector(mag), self.real(dt))

    def run(self, rec, mag=None):
        mag = rec.mag if mag is None else mag
        return np.array([self.update(rec.gyr[k], rec.acc[k], mag[k], 1 / rec.rate) for k in range(len(rec.gyr))])

    def memory(self):
        pointer = ctypes.cast(self.lib.sepahrs_get_memory(self.state), ctypes.POINTER(self.real))
        return np.ctypeslib.as_array(pointer, (SIZES["memory"],)).astype(float)

    def dcm(self):
        out = (self.real * 9)()
        self.lib.sepahrs_get_dcm(self.state, out)
        return np.array(out[:], dtype=float).reshape(3, 3, order="F")

    def calibration(self):
        """(hard_iron, W (3, 3), uncertainty, converged)."""
        hard_iron, soft_iron, uncertainty = (self.real * 3)(), (self.real * 9)(), self.real()
        converged = self.lib.sepahrs_get_mag_calibration(self.state, hard_iron, soft_iron, ctypes.byref(uncertainty))
        return (np.array(hard_iron[:], dtype=float), np.array(soft_iron[:], dtype=float).reshape(3, 3, order="F"),
                float(uncertainty.value), converged)

    def set_calibration(self, hard_iron, W):
        return self.lib.sepahrs_set_mag_calibration(self.state, self.vector(list(hard_iron)),
                                                    self.vector(np.asarray(W, dtype=float).ravel(order="F").tolist()))


@pytest.fixture(scope="module")
def runtimes(compiler, tmp_path_factory):
    """{precision: the C runtime with the generated filter, a shared library built here from the sources}."""
    folder = tmp_path_factory.mktemp("runtime")
    libraries = {}
    for precision in PRECISIONS:
        path = folder / f"libsepahrs_{precision}.so"
        subprocess.run([compiler, *kernel_loader.strict_flags(precision), "-shared", "-fPIC", f"-I{RUNTIME_C}",
                        f"-I{kernel_loader.GENERATED_C}", str(RUNTIME_C / "sepahrs.c"),
                        str(kernel_loader.source_path("filter", precision)), "-lm", "-o", str(path)],
                       check=True, capture_output=True, text=True)
        library = ctypes.CDLL(str(path))
        library.sepahrs_state_size.restype = ctypes.c_size_t
        library.sepahrs_get_memory.restype = ctypes.c_void_p
        library.sepahrs_params_problem.restype = ctypes.c_char_p
        libraries[precision] = library
    return libraries


def runtime(runtimes, precision, **params):
    r = Runtime(runtimes[precision], precision, **params)
    assert r.init_status == Status.OK
    return r


# ---------------------------------------------------------------- a: the magnetometer's own flag

# A magnetometer component that overflows the calibration's sums (|m|^4 beyond the largest real) but not |m|^2, as
# well as ones well beyond and below, on every 7th sample (so on some corrections' latest sample).
HUGE_COMPONENTS = {"double": [1e80, 1e100, 1e154, 1e200, 1e308], "float": [1e10, 1e15, 1e19, 1.8e19, 3e38]}


@pytest.mark.parametrize("precision", PRECISIONS)
def test_an_overflowing_magnetometer_is_a_magnetometer_rejection(runtimes, precision):
    """One component of the magnetometer huge on some samples (float: 1e19 made the calibration's step infinite,
    SAMPLE_REJECTED): never SAMPLE_REJECTED, the calibration step's rejections MAG_REJECTED, the state finite and
    the tilt the 6D filter's (the orthogonal DCM: the magnetometer never reaches it)."""
    rec = recording(6.0)
    six_d = runtime(runtimes, precision, mag_calibration=True)
    six_d_status = np.array([six_d.update(rec.gyr[k], rec.acc[k], None, 1 / rec.rate) for k in range(len(rec.gyr))])
    assert not np.any(six_d_status & (Status.SAMPLE_REJECTED | Status.MAG_REJECTED))
    up_6d = six_d.dcm()[:, 2]
    rejected = 0
    for value in HUGE_COMPONENTS[precision]:
        for component in range(3):
            mag = rec.mag.copy()
            mag[50::7, component] = value
            r = runtime(runtimes, precision, mag_calibration=True)
            status = r.run(rec, mag)
            assert not np.any(status & Status.SAMPLE_REJECTED), (value, component, np.unique(status))
            rejected += int(np.any(status & Status.MAG_REJECTED))
            assert np.all(np.isfinite(r.memory()))
            np.testing.assert_array_equal(r.dcm()[:, 2], up_6d)
    assert rejected > 0  # the huge samples are rejections, not silently taken


@pytest.mark.parametrize("backend", BACKENDS)
def test_a_hard_iron_near_the_largest_real_is_a_magnetometer_rejection(backend):
    """h = 1e308 on every axis (a finite calibration, so set_mag_calibration takes it): the calibration's step
    overflowed and every correction was SAMPLE_REJECTED while the 6D twin showed nothing; now every correction is
    MAG_REJECTED (the magnetometer has no heading information through that calibration), nothing SAMPLE_REJECTED, the
    calibration memory as it was (its invalid steps not taken) and the tilt the 6D twin's."""
    rec = recording(6.0)
    est = Estimator(backend=backend, mag_calibration=True, with_6d=True)
    before = est.state
    est.set_mag_calibration([1e308, 1e308, 1e308], np.eye(3))
    res = est.run(rec.gyr, rec.acc, rec.mag, dt=1 / rec.rate)
    assert not np.any(res.status & Status.SAMPLE_REJECTED), np.unique(res.status)
    assert np.all(res.status[len(rec.gyr) // 2:] & Status.MAG_REJECTED)
    state = est.state
    for name in ("calibration_coefficients", "calibration_covariance", "calibration_last", "calibration_state"):
        np.testing.assert_array_equal(state[name], before[name], name)
    assert all(np.all(np.isfinite(value)) for value in state.values())
    six_d = Estimator(backend=backend, mag_calibration=True).run(rec.gyr, rec.acc, None, dt=1 / rec.rate)
    assert not np.any(six_d.status & (Status.SAMPLE_REJECTED | Status.MAG_REJECTED))
    np.testing.assert_array_equal(res.dcm[:, :, 2], six_d.dcm[:, :, 2])


@pytest.mark.parametrize("backend", BACKENDS)
def test_a_huge_magnetometer_component_is_the_magnetometer_s_through_the_estimator(backend):
    """A magnetometer component of 1e154 on every 7th sample (|m|^2 finite, the calibration's sums not: every
    correction after it was SAMPLE_REJECTED, the 6D twin had nothing): no SAMPLE_REJECTED, MAG_REJECTED where the
    step overflows, the state finite and the tilt the 6D twin's."""
    rec = recording(6.0)
    mag = rec.mag.copy()
    mag[50::7, 0] = 1e154
    est = Estimator(backend=backend, mag_calibration=True, with_6d=True)
    res = est.run(rec.gyr, rec.acc, mag, dt=1 / rec.rate)
    assert not np.any(res.status & Status.SAMPLE_REJECTED), np.unique(res.status)
    assert np.any(res.status & Status.MAG_REJECTED)
    assert all(np.all(np.isfinite(value)) for value in est.state.values())
    # the DCM's own column 3 is the 6D one's bit for bit; through the quaternions the getters read, to rounding
    np.testing.assert_allclose(res.dcm[:, :, 2], dcms_from_quaternions(res.quaternion_6d)[:, :, 2], rtol=0, atol=1e-12)


@pytest.mark.parametrize("backend", BACKENDS)
def test_strict_mode_names_the_magnetometer(backend):
    """strict=True raises on the first correction whose calibration step overflows (a magnetometer component of
    1e154) for the magnetometer, not as a rejected sample (the gyroscope and dt are fine), and keeps the state of
    before the call."""
    rec = recording(2.0)
    mag = rec.mag.copy()
    mag[50::7, 0] = 1e154
    est = Estimator(backend=backend, mag_calibration=True, strict=True)
    with pytest.raises(ValueError, match="magnetometer rejected") as raised:
        est.run(rec.gyr, rec.acc, mag, dt=1 / rec.rate)
    assert "sample rejected" not in str(raised.value) and "SAMPLE_REJECTED" not in str(raised.value)
    assert not est.initialised


# ---------------------------------------------------------------- b: the calibration priors' ranges

@pytest.mark.parametrize("name", ["mag_calibration_hard_iron_std", "mag_calibration_soft_iron_std"])
def test_the_calibration_priors_are_bounded(runtimes, name):
    """1e300 (inside [0, inf) before: inf in the covariance at reset, then almost every sample rejected) and any
    value above 10 are refused, by the Params and by sepahrs_init naming the parameter; 0 and 10 are taken."""
    for value in (1e300, 1e6, 10.5):
        with pytest.raises(ValueError, match=name):
            Estimator(**{name: value})
        for precision in PRECISIONS:
            params = kernel_loader.c_params(checked_params(), precision)
            setattr(params, name, value)
            state = (ctypes.c_double * (runtimes[precision].sepahrs_state_size() // 8 + 1))()
            assert runtimes[precision].sepahrs_init(state, ctypes.byref(params)) == Status.ERROR_PARAMS
            assert runtimes[precision].sepahrs_params_problem(ctypes.byref(params)).decode() == name
    for value in (0.0, 10.0):
        Estimator(**{name: value})


@pytest.mark.parametrize("precision", PRECISIONS)
@pytest.mark.parametrize("stds", [(10.0, 10.0), (10.0, 0.1), (0.5, 10.0), (10.0, 0.0), (0.0, 10.0)])
def test_the_calibration_runs_at_the_bounds(runtimes, precision, stds):
    """At the largest priors the covariance at reset is finite in either precision, and a run takes its
    samples: no SAMPLE_REJECTED, no MAG_REJECTED, the memory finite."""
    hard_iron_std, soft_iron_std = stds
    r = runtime(runtimes, precision, mag_calibration=True, mag_calibration_hard_iron_std=hard_iron_std,
                mag_calibration_soft_iron_std=soft_iron_std)
    assert np.all(np.isfinite(r.memory()))
    status = r.run(recording(20.0))
    assert not np.any(status & (Status.SAMPLE_REJECTED | Status.MAG_REJECTED)), np.unique(status)
    assert np.all(np.isfinite(r.memory()))


# ---------------------------------------------------------------- c: the calibration a user sets

REFUSED = {
    "W = 0": ([0.0, 0.0, 0.0], np.zeros((3, 3))),
    "W = -I": ([0.0, 0.0, 0.0], -np.eye(3)),
    "indefinite": ([0.0, 0.0, 0.0], np.diag([1.0, -1.0, 1.0])),
    "singular": ([0.0, 0.0, 0.0], np.array([[1.0, 1.0, 0.0], [1.0, 1.0, 0.0], [0.0, 0.0, 1.0]])),
    "negative minor 2": ([0.0, 0.0, 0.0], np.array([[1.0, 2.0, 0.0], [2.0, 1.0, 0.0], [0.0, 0.0, 1.0]])),
    "negative minor 3": ([0.0, 0.0, 0.0], np.array([[2.0, 0.0, 1.9], [0.0, 1.0, 0.0], [1.9, 0.0, 1.0]])),
    "NaN in the lower triangle": ([0.0, 0.0, 0.0], np.array([[1.0, 0.0, 0.0], [NAN, 1.0, 0.0], [0.0, 0.0, 1.0]])),
    "inf in the lower triangle": ([0.0, 0.0, 0.0], np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, INF, 1.0]])),
    "not symmetric": ([0.0, 0.0, 0.0], np.array([[1.0, 0.0, 0.01], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])),
    "asymmetric beyond 1e-6": ([0.0, 0.0, 0.0], np.array([[1.0, 0.0, 0.0], [3e-6, 1.0, 0.0], [0.0, 0.0, 1.0]])),
    "hard iron NaN": ([0.0, NAN, 0.0], np.eye(3)),
    "hard iron inf": ([0.0, 0.0, -INF], np.eye(3)),
    "W = -largest I": ([0.0, 0.0, 0.0], -1e38 * np.eye(3)),
}
ACCEPTED = {
    "I": ([1.0, -2.0, 3.0], np.eye(3)),
    "a soft iron": ([10.0, -5.0, 3.0], np.linalg.inv([[1.1, 0.05, 0.0], [0.05, 0.95, 0.02], [0.0, 0.02, 1.0]])),
    "asymmetric to rounding": ([0.0, 0.0, 0.0], np.array([[1.0, 0.2, 0.0], [0.2 + 1e-7, 1.0, 0.0], [0.0, 0.0, 1.0]])),
    "huge": ([0.0, 0.0, 0.0], 1e38 * np.array([[1.0, 0.5, 0.0], [0.5, 1.0, 0.0], [0.0, 0.0, 2.0]])),
    "tiny": ([0.0, 0.0, 0.0], 1e-30 * np.eye(3)),
    "nearly singular": ([0.0, 0.0, 0.0], np.diag([1.0, 1.0, 1e-6])),
}


def calibration_of(est):
    c = est.mag_calibration
    return c["hard_iron"].copy(), c["soft_iron"].copy()


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("case", REFUSED)
def test_the_estimator_refuses_a_calibration_no_magnetometer_has(backend, case):
    """Each refused (W = 0 made every later sample MAG_REJECTED, W = -I turned the heading by 180 deg; both were
    taken, so was a NaN in the lower triangle): ValueError, the calibration in use unchanged."""
    hard_iron, W = REFUSED[case]
    est = Estimator(backend=backend, mag_calibration=True)
    est.set_mag_calibration([1.0, 2.0, 3.0], 1.2 * np.eye(3))
    before = calibration_of(est)
    with pytest.raises(ValueError):
        est.set_mag_calibration(hard_iron, W)
    after = calibration_of(est)
    np.testing.assert_array_equal(after[0], before[0])
    np.testing.assert_array_equal(after[1], before[1])


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("case", ACCEPTED)
def test_the_estimator_takes_a_symmetric_positive_definite_calibration(backend, case):
    """Symmetric positive definite soft irons, huge or tiny (no overflow in the check), are taken: the upper
    triangle."""
    hard_iron, W = ACCEPTED[case]
    est = Estimator(backend=backend, mag_calibration=True)
    est.set_mag_calibration(hard_iron, W)
    got = calibration_of(est)
    np.testing.assert_array_equal(got[0], hard_iron)
    upper = np.triu(W)
    np.testing.assert_array_equal(got[1], upper + np.triu(W, 1).T)


@pytest.mark.parametrize("precision", PRECISIONS)
def test_the_c_runtime_refuses_them_in_either_precision(runtimes, precision):
    """sepahrs_set_mag_calibration: SEPAHRS_ERROR_PARAMS and the calibration unchanged for each refused case (a
    soft iron within float's range), SEPAHRS_OK for each accepted one."""
    r = runtime(runtimes, precision, mag_calibration=True)
    assert r.set_calibration([1.0, 2.0, 3.0], 1.25 * np.eye(3)) == Status.OK
    before = r.calibration()
    for case, (hard_iron, W) in REFUSED.items():
        assert r.set_calibration(hard_iron, W) == Status.ERROR_PARAMS, case
        after = r.calibration()
        np.testing.assert_array_equal(after[0], before[0], case)
        np.testing.assert_array_equal(after[1], before[1], case)
    for case, (hard_iron, W) in ACCEPTED.items():
        assert r.set_calibration(hard_iron, W) == Status.OK, case


def test_w_zero_no_longer_rejects_every_later_sample():
    """Before, W = 0 was taken and every correction after it was MAG_REJECTED; refused now, the run keeps its
    heading."""
    rec = recording(4.0)
    est = Estimator(mag_calibration=True)
    with pytest.raises(ValueError):
        est.set_mag_calibration([0.0, 0.0, 0.0], np.zeros((3, 3)))
    res = est.run(rec.gyr, rec.acc, rec.mag, dt=1 / rec.rate)
    assert not np.any(res.status & (Status.MAG_REJECTED | Status.SAMPLE_REJECTED))


def test_the_c_and_python_checks_decide_alike():
    """Random matrices (symmetric positive definite, indefinite, nearly singular, slightly asymmetric, scaled from
    1e-300 to 1e300) and hard irons: the C runtime's sepahrs_set_mag_calibration (double) and the Python backend's
    check take the same ones; both take some and refuse some."""
    rng = np.random.default_rng(4)
    python = Estimator(backend="python", mag_calibration=True)
    c = Estimator(backend="c", mag_calibration=True)
    decisions = []
    for _ in range(3000):
        A = rng.normal(size=(3, 3))
        kind = rng.integers(4)
        if kind == 0:
            W = A @ A.T + rng.uniform(0.0, 0.1) * np.eye(3)
        elif kind == 1:
            W = A + A.T
        elif kind == 2:
            v = rng.normal(size=3)
            W = np.outer(v, v) + 10.0 ** rng.uniform(-17, -12) * np.eye(3)
        else:
            W = A @ A.T + 0.1 * np.eye(3)
            W[rng.integers(3), rng.integers(3)] *= 1 + 10.0 ** rng.uniform(-8, -4)
        W = W * 10.0 ** rng.uniform(-300, 300)
        hard_iron = rng.normal(size=3) * 10.0 ** rng.uniform(-5, 300)
        taken = []
        for est in (python, c):
            try:
                est.set_mag_calibration(hard_iron, W)
                taken.append(True)
            except ValueError:
                taken.append(False)
        assert taken[0] == taken[1], (W, hard_iron)
        assert taken[0] == python_backend.is_symmetric_positive_definite(W.ravel(order="F").tolist())
        decisions.append(taken[0])
    assert 0.2 < np.mean(decisions) < 0.8


# ---------------------------------------------------------------- d: a state without a filter

def test_a_state_without_a_filter_has_no_calibration(runtimes):
    """A zeroed sepahrs_state and one whose sepahrs_init failed (a parameter out of range): not converged (0),
    h = 0, W = I, uncertainty inf (before: converged, W = 0), in both precisions and the backend's library; and
    sepahrs_set_mag_calibration refuses it."""
    libraries = {(precision, "built here"): runtimes[precision] for precision in PRECISIONS}
    libraries["double", "backend"] = c_backend.library()
    for (precision, label), library in libraries.items():
        real = kernel_loader._CTYPES[precision]
        zeroed = (ctypes.c_double * (library.sepahrs_state_size() // 8 + 1))()
        failed = (ctypes.c_double * (library.sepahrs_state_size() // 8 + 1))()
        make_params = c_backend.c_params if label == "backend" else lambda p: kernel_loader.c_params(p, precision)
        params = make_params(checked_params(mag_calibration=True))
        params.tau_acc = -1.0
        assert library.sepahrs_init(failed, ctypes.byref(params)) == Status.ERROR_PARAMS
        for name, state in (("zeroed", zeroed), ("failed init", failed)):
            hard_iron, soft_iron, uncertainty = (real * 3)(7, 7, 7), (real * 9)(*[7] * 9), real(7)
            get = library.sepahrs_get_mag_calibration
            get.restype = ctypes.c_int
            converged = get(state, hard_iron, soft_iron, ctypes.byref(uncertainty))
            assert converged == 0, (precision, label, name)
            assert list(hard_iron) == [0.0] * 3 and list(soft_iron) == list(np.eye(3).ravel()), (label, name)
            assert uncertainty.value == math.inf
            assert get(state, hard_iron, soft_iron, None) == 0  # uncertainty may be NULL
            assert library.sepahrs_set_mag_calibration(state, (real * 3)(0, 0, 0),
                                                       (real * 9)(*np.eye(3).ravel())) == Status.ERROR_PARAMS


@pytest.mark.parametrize("backend", BACKENDS)
def test_a_fresh_state_reports_its_prior(backend):
    """A configured state before any sample (either backend): no calibration (h = 0, W = I), the prior's largest
    std (of b, c and D: h, h^2 + 2 s and 2 s for the stds h = 0.5 and s = 0.1), not converged."""
    c = Estimator(backend=backend, mag_calibration=True).mag_calibration
    np.testing.assert_array_equal(c["hard_iron"], np.zeros(3))
    np.testing.assert_array_equal(c["soft_iron"], np.eye(3))
    assert c["uncertainty"] == pytest.approx(max(0.5, 0.5**2 + 2 * 0.1, 2 * 0.1)) and c["converged"] is False


@pytest.mark.parametrize("state", [0, 2], ids=["first take", "taken before"])
def test_the_first_calibration_taken_restarts_the_magnetometer_channel_s_sum(state):
    """The calibration kernel on an estimate that has converged to a plausible calibration (the unit sphere, its
    covariance 1e-12 on the diagonal) and an interval without a magnetometer sample: the first time a calibration is
    taken (calibration_state 0 -> 1) the heading-offset form's sum of samples for the magnetometer channel, calibrated
    with the calibration of before, restarts; a later take (state 2) keeps it."""
    from sepahrs.derive.mag_calibration import COEFFICIENTS
    from sepahrs.generated.python import filter as K
    from sepahrs.generated.python.model import LAYOUTS
    p = checked_params(mag_calibration=True)
    diagonal = [sum(COEFFICIENTS - r for r in range(i)) for i in range(COEFFICIENTS)]
    covariance = np.zeros(COEFFICIENTS * (COEFFICIENTS + 1) // 2)
    covariance[diagonal] = 1e-12
    parts = dict(calibration_coefficients=[0, 0, 0, 0, 0, 0, 0, 0, -1.0], calibration_covariance=covariance,
                 calibration_state=[float(state)], field_norm=[50.0], soft_iron=[1.0, 1.0, 1.0, 0, 0, 0],
                 heading_mag_sum=[10.0, 20.0, -40.0], heading_mag_count=[3.0])
    memory = np.zeros(SIZES["memory"])
    for name, value in parts.items():
        offset, size = LAYOUTS["memory"][name]
        memory[offset:offset + size] = value
    motion = np.zeros(SIZES["motion"])
    motion[LAYOUTS["motion"]["attitude"][0]] = 1.0
    out, _ = K.sepahrs_filter_calibrate_heading_offset(p, K.sepahrs_filter_correction_tuning(p, 0.1), motion, memory)
    out = np.asarray(out, dtype=float)
    part = {name: out[offset:offset + size] for name, (offset, size) in LAYOUTS["memory"].items()}
    assert part["calibration_state"][0] == (1.0 if state == 0 else 2.0)
    np.testing.assert_array_equal(part["heading_mag_sum"], [0.0, 0.0, 0.0] if state == 0 else [10.0, 20.0, -40.0])
    assert part["heading_mag_count"][0] == (0.0 if state == 0 else 3.0)
