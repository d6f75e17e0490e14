"""Shared fixtures: the three implementations of every kernel, valid random inputs,
and independent reference maths (SciPy rotations, NumPy) to check them against.

Implementations:
- `casadi_kernels`: the model's kernels (`sepahrs.derive.kernels.all_kernels()`, each with its CasADi Function);
- `py_kernels`: the generated Python kernels of every group;
- `c_libs`: the generated C, compiled once per session into a temporary folder.
Each is called as the generated Python kernel is: (params, *inputs) for a kernel that reads parameters.
"""
import zlib

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import kernel_loader

PREFIX = "sepahrs_"


# ---------------------------------------------------------------- reference maths

def skew(v):
    """[v x] as a NumPy array."""
    x, y, z = np.asarray(v, dtype=float).ravel()
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def dcm_of_quaternion(q):
    """C = R(q)^T with R from SciPy (q = [w x y z], body -> ENU)."""
    w, x, y, z = np.asarray(q, dtype=float).ravel()
    return Rotation.from_quat([x, y, z, w]).as_matrix().T


def quaternion_of_dcm(C):
    """[w x y z] of R = C^T from SciPy, sign fixed to w >= 0."""
    x, y, z, w = Rotation.from_matrix(np.asarray(C).T).as_quat()
    q = np.array([w, x, y, z])
    return -q if w < 0 else q


def rotation_angle(C_a, C_b):
    """Angle (rad) of the rotation taking C_b to C_a."""
    return Rotation.from_matrix(np.asarray(C_a) @ np.asarray(C_b).T).magnitude()


def relative_error(actual, expected):
    """max |a - b| / max(1, max |b|): the agreement measure used throughout."""
    a, b = np.asarray(actual, dtype=float), np.asarray(expected, dtype=float)
    return float(np.max(np.abs(a - b)) / max(1.0, float(np.max(np.abs(b)))))


def assert_close(actual, expected, rel, what):
    """|a - b| <= rel * max(1, |b|) (max norms), with a message naming `what`."""
    a, b = np.asarray(actual, dtype=float), np.asarray(expected, dtype=float)
    assert a.shape == b.shape, f"{what}: shape {a.shape} != {b.shape}"
    assert np.all(np.isfinite(a)), f"{what}: non-finite values {a}"
    err = relative_error(a, b)
    assert err <= rel, f"{what}: relative error {err:.3e} > {rel:.1e}\nactual=\n{a}\nexpected=\n{b}"
    return err


def orthonormality_error(C):
    """max |C^T C - I| and |det C - 1|."""
    C = np.asarray(C, dtype=float)
    return max(float(np.max(np.abs(C.T @ C - np.eye(3)))), abs(float(np.linalg.det(C)) - 1.0))


# ---------------------------------------------------------------- random valid inputs

class Trial:
    """One consistent set of random kernel inputs, drawn by input name on first use.

    A hidden true attitude C_true and field (g, H, Z) tie the sensor inputs together:
    acc = g c3 + noise, mag = C_true [0 H Z] + noise, r_b = C_true r_n, ... so every
    kernel sees the kind of input it is built for."""

    def __init__(self, gen, form="dcm"):
        self.gen = gen
        self.form = form  # the attitude form of a filter kernel's motion state
        rng = gen.rng
        self.C_true = gen.dcm()
        self.g = rng.uniform(9.7, 9.9)
        self.H = rng.uniform(0.15, 0.6)
        self.Z = rng.choice([-1.0, 1.0]) * rng.uniform(0.2, 0.8)
        self.values = {}

    def __getitem__(self, name):
        if name not in self.values:
            self.values[name] = self._draw(name)
        return self.values[name]

    def _draw(self, name):
        gen, rng, C = self.gen, self.gen.rng, self.C_true
        if name in ("C", "C_hat"):
            return gen.perturbed(C, 0.3)
        if name in ("q", "q_hat"):
            q = quaternion_of_dcm(gen.perturbed(C, 0.3))
            return q * rng.choice([-1.0, 1.0])  # both signs are valid unit quaternions
        draws = {
            "gyr": lambda: rng.normal(0.0, 1.0, 3),
            "acc": lambda: self.g * C[:, 2] + rng.normal(0.0, 0.3, 3),
            "mag": lambda: C @ np.array([0.0, self.H, self.Z]) + rng.normal(0.0, 0.03, 3),
            "dt": lambda: rng.uniform(0.002, 0.05),
            "K_a": gen.gain,
            "K_m": gen.gain,
            "g": lambda: self.g,
            "H": lambda: self.H,
            "Z": lambda: self.Z,
            "euler": gen.euler,
            "r": gen.vector,
            "r_n": gen.vector,
            "p": lambda: gen.vector_not_collinear(self["r"]),
            "p_n": lambda: gen.vector_not_collinear(self["r_n"]),
            "r_b": lambda: C @ self["r_n"] + rng.normal(0.0, 0.01, 3),
            "p_b": lambda: C @ self["p_n"] + rng.normal(0.0, 0.01, 3),
            "acc_error": lambda: rng.normal(0.0, 0.5, 3),
            "mag_error": lambda: rng.normal(0.0, 0.05, 3),
            "tau": lambda: rng.uniform(0.5, 5.0),
            "mag_valid": lambda: rng.integers(0, 2, 1).astype(float),
            "interval": lambda: rng.uniform(0.005, 0.2),
            "params": self._params,
            "sample": self._sample,
            "motion": self._motion,
            "memory": self._memory,
            "sample_tuning": self._sample_tuning,
            "correction_tuning": self._correction_tuning,
            # the smoother's: two passes' biases, the accelerometer in the strapdown frame, its low-pass
            "bias": lambda: rng.normal(0.0, 0.01, 3),
            "bias_forward": lambda: rng.normal(0.0, 0.01, 3),
            "bias_backward": lambda: rng.normal(0.0, 0.01, 3),
            "covariance_forward": self._bias_covariance,
            "covariance_backward": self._bias_covariance,
            "acc_strapdown": lambda: np.array([0.0, 0.0, self.g]) + rng.normal(0.0, 0.3, 3),
            "y": lambda: np.array([0.0, 0.0, self.g]) + rng.normal(0.0, 0.1, 3),
            "v": lambda: rng.normal(0.0, 0.1, 3),
            "weight": lambda: rng.integers(0, 2, 1).astype(float),
            "correction": lambda: quaternion_of_dcm(gen.perturbed(np.eye(3), 0.05)),
            "q_6d": lambda: quaternion_of_dcm(gen.perturbed(C, 0.3)),
            "q_forward": lambda: quaternion_of_dcm(gen.perturbed(C, 0.3)),
            "turn": gen.turn,
        }
        if name not in draws:
            raise KeyError(f"no random generator for kernel input {name!r}: add one to tests/conftest.py Trial")
        return draws[name]()


    def _params(self):
        """Parameters around the defaults: time constants, thresholds and the booleans drawn."""
        from sepahrs.runtime.params import Params

        rng = self.gen.rng
        return Params(
            tau_acc=rng.choice([0.0, rng.uniform(0.5, 5.0)]), tau_acc_stage=rng.uniform(0.01, 3.0),
            acc_rejection=rng.choice([np.inf, rng.uniform(0.05, 0.5)]), acc_max=rng.uniform(50.0, 200.0),
            tau_mag=rng.uniform(1.0, 30.0), use_raw_gains=bool(rng.integers(2)), gain_acc=rng.uniform(0.0, 1.0),
            gain_mag=rng.uniform(0.0, 1.0), bias_clip=rng.uniform(0.01, 0.1),
            tau_rest=rng.uniform(0.1, 2.0), rest_gyr_th=rng.uniform(0.01, 0.5), rest_acc_th=rng.uniform(0.1, 1.0),
            rest_min_time=rng.uniform(0.5, 3.0), bias_sigma_init=rng.uniform(0.002, 0.02),
            bias_forgetting_time=rng.uniform(10.0, 1000.0), bias_sigma_motion=rng.uniform(0.0005, 0.005),
            bias_sigma_rest=rng.uniform(0.0002, 0.002),
            mag_rejection=bool(rng.integers(2)), mag_norm_th=rng.uniform(0.05, 0.3), mag_dip_th=rng.uniform(0.05, 2.0),
            tau_field_reference=rng.uniform(1.0, 20.0), new_field_time=rng.uniform(1.0, 30.0),
            max_rejection_time=rng.uniform(1.0, 60.0), long_rejection_weight=rng.uniform(0.0, 1.0),
            estimate_field=bool(rng.integers(2)), field_horizontal=self.H, field_up=self.Z, gravity=self.g,
            mag_min_horizontal=rng.uniform(0.0, 0.3), gyr_saturation=rng.uniform(2.0, 40.0),
            dt_max=1.0, correction_period=rng.uniform(0.0, 0.2),
            tau_heading_bias=rng.choice([np.inf, rng.uniform(20.0, 400.0)]),
            heading_bias_clip=rng.uniform(0.01, 0.1), mag_fast_start=bool(rng.integers(2)),
            rest_tilt_rate_th=rng.uniform(0.0005, 0.01), gap_time=rng.uniform(0.1, 2.0),
            mag_calibration=bool(rng.integers(2)), mag_calibration_noise=rng.uniform(0.003, 0.05),
            mag_calibration_spacing=rng.uniform(0.0, 0.2), mag_calibration_std_max=rng.uniform(0.005, 0.05),
            mag_calibration_hard_iron_std=rng.uniform(0.1, 1.0), mag_calibration_soft_iron_std=rng.uniform(0.02, 0.2),
            mag_calibration_drift=rng.uniform(0.0, 1e-3))

    def _lowpass(self):
        """[c_y, c_x, c_v] = T [1, a2, a1] of the analog 2nd-order Butterworth s^2 + a1 s + a2 (SciPy) with
        cutoff sqrt(2)/(2 pi tau), discretised by semi-implicit Euler with the correction interval's step T;
        c_rate = 1 (v is dy/dt)."""
        from scipy.signal import butter

        fc = np.sqrt(2) / (2 * np.pi * self["tau"])
        _, a = butter(2, 2 * np.pi * fc, analog=True)
        return np.append(self["interval"] * np.array([1.0, a[2], a[1]]), 1.0)

    def _layout(self, name, parts):
        """A layout's vector from generators of its parts (generated/python/model.py LAYOUTS)."""
        from sepahrs.generated.python.model import LAYOUTS

        layout = LAYOUTS[name]
        missing = sorted(set(layout) - set(parts))
        if missing:
            raise KeyError(f"no random generator for {name} parts {missing}: add them to tests/conftest.py Trial")
        values = [np.asarray(parts[part](), dtype=float).ravel() for part in layout]
        for (part, (_, size)), v in zip(layout.items(), values):
            assert v.size == size, f"{name}.{part}: the layout says {size} values, the generator gives {v.size}"
        return np.concatenate(values)

    def _sample(self):
        return self._layout("sample", {"gyr": lambda: self["gyr"], "acc": lambda: self["acc"],
                                       "mag": lambda: self["mag"], "mag_valid": lambda: self["mag_valid"],
                                       "dt": lambda: self["dt"]})

    def _motion(self):
        """An attitude near the truth in the trial's form, an interval of 0 to 30 samples (its acc summed in the
        estimate's navigation frame, as many or fewer magnetometer samples summed)."""
        rng = self.gen.rng
        count = rng.integers(0, 31)
        mag_count = rng.integers(0, count + 1)  # as many magnetometer samples, their rotations within the interval's
        mag_rotations = rng.normal(0.0, 0.02, (mag_count, 3)) * np.sqrt(count)
        attitude = self["C_hat"].reshape(-1, order="F") if self.form == "dcm" else np.concatenate(
            [self["q_hat"], np.zeros(5)])
        return self._layout("motion", {
            "attitude": lambda: attitude, "quaternion": lambda: self["q_hat"],
            "interval_rotation": lambda: rng.normal(0.0, 0.02, 3) * count,
            "interval_acc": lambda: self["C_hat"].T @ (count * self.g * self.C_true[:, 2]
                                                       + rng.normal(0.0, 0.3, 3) * np.sqrt(count)),
            "interval_acc_count": lambda: [float(count)], "interval_saturated": lambda: rng.integers(0, 2, 1),
            "interval_mag": lambda: self["mag"] * mag_count, "interval_mag_count": lambda: [float(mag_count)],
            "interval_mag_rotation": lambda: mag_rotations.sum(axis=0),
            "interval_mag_start": lambda: mag_rotations[0] if mag_count else np.zeros(3)})

    def _memory(self):
        rng, field = self.gen.rng, np.array([self.H, self.Z])
        return self._layout("memory", {
            "acc_lowpass": lambda: self["C_hat"].T @ self["acc"], "acc_lowpass_rate": lambda: rng.normal(0.0, 0.05, 3),
            "tilt_time": lambda: rng.uniform(0.0, 20.0, 1), "start_samples": lambda: [float(rng.integers(0, 300))],
            "bias": lambda: rng.normal(0.0, 0.01, 3), "gyr_lp": lambda: rng.normal(0.0, 0.05, 3),
            "acc_lp": lambda: self.g * self.C_true[:, 2] + rng.normal(0.0, 0.1, 3),
            "rest_time": lambda: rng.uniform(0.0, 3.0, 1), "field_reference": lambda: field * rng.uniform(0.9, 1.1, 2),
            "field_candidate": lambda: field * rng.uniform(0.5, 1.5, 2), "candidate_time": lambda: rng.uniform(0.0, 5.0, 1),
            "disturbed_time": lambda: rng.uniform(0.0, 20.0, 1), "heading_aligned": lambda: rng.integers(0, 2, 1),
            "acc_drift": lambda: rng.normal(0.0, 0.01, 3), "heading_rate": lambda: rng.normal(0.0, 0.005, 1),
            "bias_covariance": lambda: self._bias_covariance(),
            "bias_lowpass_matrix": lambda: (np.eye(3) + rng.normal(0.0, 0.1, (3, 3))).ravel(order="F"),
            "bias_lowpass_matrix_rate": lambda: rng.normal(0.0, 0.05, 9),
            "bias_lowpass": lambda: rng.normal(0.0, 0.01, 3), "bias_lowpass_rate": lambda: rng.normal(0.0, 0.002, 3),
            "bias_turn": lambda: rng.normal(0.0, 0.003, 3), "bias_up": lambda: self.C_true[:, 2],
            "bias_weight": lambda: rng.integers(0, 2, 1), "bias_interval": lambda: rng.uniform(0.01, 2.0, 1),
            "heading_interval": lambda: rng.uniform(0.01, 2.0, 1), "heading_mag_count": lambda: rng.integers(0, 6, 1),
            "heading_mag_sum": lambda: rng.uniform(0.0, 5.0) * (np.array([0.0, self.H, self.Z])
                                                                + rng.normal(0.0, 0.05 * self.H, 3)),
            "heading_time": lambda: rng.uniform(0.0, 30.0, 1), "hard_iron": lambda: rng.normal(0.0, 0.05, 3),
            "soft_iron": lambda: np.array([1, 1, 1, 0, 0, 0]) + rng.normal(0.0, 0.03, 6),
            "field_norm": lambda: np.hypot(self.H, self.Z) * rng.choice([0.0, rng.uniform(0.8, 1.2)], 1),
            "calibration_coefficients": lambda: np.array([0, 0, 0, 0, 0, 0, 0, 0, -1]) + rng.normal(0.0, 0.02, 9),
            "calibration_covariance": self._covariance, "calibration_last": lambda: rng.normal(0.0, 0.6, 3),
            "calibration_state": lambda: rng.integers(0, 3, 1),
            "heading_offset": lambda: (lambda angle: [np.cos(angle), np.sin(angle)])(rng.uniform(-np.pi, np.pi) / 2)})

    def _bias_covariance(self):
        """[P11 P22 P33 P12 P13 P23] of a random 3 x 3 bias covariance of stds 0.0005 to 0.01 rad/s."""
        rng = self.gen.rng
        factor = rng.normal(0.0, 1.0, (3, 3)) * rng.uniform(0.0005, 0.01, 3)[:, None]
        P = factor @ factor.T + 1e-10 * np.eye(3)
        return np.array([P[0, 0], P[1, 1], P[2, 2], P[0, 1], P[0, 2], P[1, 2]])

    def _covariance(self):
        """The upper triangle (row by row) of a random 9 x 9 covariance of stds 0.001 to 0.3."""
        rng = self.gen.rng
        factor = rng.normal(0.0, 1.0, (9, 9)) * rng.uniform(0.001, 0.3, 9)[:, None] / 3
        P = factor @ factor.T + 1e-8 * np.eye(9)
        return P[np.triu_indices(9)]

    def _sample_tuning(self):
        return self._layout("sample_tuning", {"dt": lambda: self["dt"],
                                              "interval_end": lambda: self.gen.rng.uniform(0.0, 0.2, 1),
                                              "rate_limit": lambda: [34.9]})

    def _correction_tuning(self):
        """The corrections' tuning, entry by entry in its documented units."""
        rng = self.gen.rng
        ranges = {"k_acc": (0.001, 0.5), "k_mag": (0.001, 0.1), "k_rest": (0.01, 0.2),
                  "k_field_reference": (0.001, 0.05), "mag_norm_th": (0.05, 0.3),
                  "mag_sin_dip_th": (0.05, 0.3), "k_heading_bias": (0.0, 0.001), "rest_drift_th": (0.001, 0.05),
                  "bias_update_end": (-0.05, 1.0), "heading_update_end": (-0.05, 1.0)}
        parts = {name: (lambda lo_hi=lo_hi: rng.uniform(*lo_hi, 1)) for name, lo_hi in ranges.items()}
        return self._layout("correction_tuning", dict(parts, interval=lambda: self["interval"],
                                                      acc_lowpass=lambda: self._lowpass()))


class RandomInputs:
    """Valid random inputs: orthonormal C, unit q, nonzero vectors, dt > 0, H > 0, Z != 0, g > 0."""

    # |C[1,2]| = |sin(pitch)| is kept below this, away from the Euler singularity.
    MAX_SIN_PITCH = 0.98

    def __init__(self, rng):
        self.rng = rng

    def dcm(self):
        """A random rotation matrix (pitch away from +-90 deg)."""
        while True:
            C = Rotation.random(random_state=self.rng).as_matrix()
            if abs(C[1, 2]) < self.MAX_SIN_PITCH:
                return C

    def perturbed(self, C, max_angle):
        """C turned by a random rotation of up to max_angle rad (pitch kept away from +-90 deg)."""
        while True:
            axis = self.unit()
            C_new = Rotation.from_rotvec(axis * self.rng.uniform(0, max_angle)).as_matrix() @ C
            if abs(C_new[1, 2]) < self.MAX_SIN_PITCH:
                return C_new

    def quaternion(self):
        """A random unit quaternion [w x y z] (either sign of w)."""
        q = self.rng.normal(size=4)
        return q / np.linalg.norm(q)

    def unit(self):
        v = self.rng.normal(size=3)
        return v / np.linalg.norm(v)

    def turn(self):
        """A unit turn about up, [cos, sin] of half a uniform angle."""
        half = self.rng.uniform(-np.pi / 2, np.pi / 2)
        return np.array([np.cos(half), np.sin(half)])

    def vector(self):
        """A nonzero vector of norm 0.5..20."""
        return self.unit() * self.rng.uniform(0.5, 20.0)

    def vector_not_collinear(self, r, min_angle=np.radians(20)):
        """A vector at least min_angle away from the line of r."""
        while True:
            p = self.vector()
            cos = abs(p @ r) / (np.linalg.norm(p) * np.linalg.norm(r))
            if cos < np.cos(min_angle):
                return p

    def gain(self, k=None):
        """A full (non-diagonal) gain matrix k (I + 0.3 N(0,1)), k in 0.02..0.3 unless given."""
        k = self.rng.uniform(0.02, 0.3) if k is None else k
        return k * (np.eye(3) + 0.3 * self.rng.normal(size=(3, 3)))

    def euler(self):
        """[heading, pitch, roll] in the domain where euler_from_dcm inverts (2)."""
        return np.array([self.rng.uniform(-np.pi, np.pi), self.rng.uniform(-1.4, 1.4),
                         self.rng.uniform(-np.pi, np.pi)])

    def trial(self, form="dcm"):
        return Trial(self, form)

    def inputs(self, names, form="dcm"):
        """One consistent random input list for a kernel with these input names (`form`: of its motion state)."""
        trial = self.trial(form)
        return [trial[n] for n in names]


# ---------------------------------------------------------------- implementations

class Backend:
    """One implementation of the kernels; backend["update_dcm_orthogonal"](...) behaves like
    the generated Python kernel (one output -> array, several -> tuple)."""

    def __init__(self, label, lookup):
        self.label = label
        self._lookup = lookup

    def __getitem__(self, short_name):
        return self._lookup(PREFIX + short_name)

    def __repr__(self):
        return f"Backend({self.label})"


def _casadi_callable(kernel):
    """The CasADi model of a kernel, called as the generated Python kernel is."""
    from kernel_loader import model_inputs

    def run(*arguments):
        params, inputs = (arguments[0], arguments[1:]) if kernel.parameters else (None, arguments)
        values = model_inputs(kernel, params, inputs)
        outs = [np.array(o, dtype=float) for o in kernel.function.call([np.asarray(x, dtype=float) for x in values])]
        return outs[0] if len(outs) == 1 else tuple(outs)
    return run


@pytest.fixture(scope="session")
def casadi_kernels():
    """{name: derive.kernels.Kernel} of every kernel."""
    from sepahrs.derive.kernels import all_kernels

    return {k.full_name: k for k in all_kernels()}


class GeneratedPython:
    """The generated Python kernels of every group, by name."""

    def __init__(self):
        from sepahrs.generated.python import analysis, filter, paper

        self.modules = (filter, paper, analysis)

    def __getattr__(self, name):
        for module in self.modules:
            if hasattr(module, name):
                return getattr(module, name)
        raise AttributeError(name)

    def names(self):
        return [name for module in self.modules for name in module.__all__]


@pytest.fixture(scope="session")
def py_kernels():
    return GeneratedPython()


@pytest.fixture(scope="session")
def compiler():
    path = kernel_loader.find_compiler()
    if path is None:
        pytest.skip("no C compiler found ($CC, cc, gcc, clang): the generated C cannot be compiled here")
    return path


@pytest.fixture(scope="session")
def c_builds(compiler, tmp_path_factory):
    """{precision: kernel_loader.Build}: the generated C compiled once per session."""
    return kernel_loader.compile_libraries(compiler, tmp_path_factory.mktemp("sepahrs_c"))


@pytest.fixture(scope="session")
def c_libs(c_builds):
    """{precision: KernelLibrary} of the generated C (-O2 -fPIC, shared)."""
    return {p: kernel_loader.KernelLibrary(b.library, p) for p, b in c_builds.items()}


def _backend(label, request):
    if label == "casadi":
        kernels = request.getfixturevalue("casadi_kernels")
        return Backend(label, lambda name: _casadi_callable(kernels[name]))
    if label == "python":
        module = request.getfixturevalue("py_kernels")
        return Backend(label, lambda name: getattr(module, name))
    lib = request.getfixturevalue("c_libs")["double"]
    return Backend(label, lib.kernel)


@pytest.fixture(params=["python", "c_double"])
def generated(request):
    """Each generated implementation (NumPy, C double) in turn."""
    return _backend(request.param, request)


@pytest.fixture(params=["casadi", "python", "c_double"])
def implementation(request):
    """The CasADi model and each generated implementation in turn."""
    return _backend(request.param, request)


@pytest.fixture
def c_double(c_libs):
    return Backend("c_double", c_libs["double"].kernel)


@pytest.fixture
def rng(request):
    """A generator seeded from the test's id: reproducible, different per test."""
    return np.random.default_rng(zlib.crc32(request.node.nodeid.encode()))


@pytest.fixture
def gen(rng):
    return RandomInputs(rng)


# ---------------------------------------------------------------- the quick tier: -m "not slow"

# Tests marked `slow` here, by node id from the repository's root (`python -m pytest --collect-only -q` prints
# them): an entry is a prefix ("tests/test_x.py" is the whole module, "tests/test_x.py::test_f" every
# parametrization of test_f), or a pattern in which `*` stands for any text and nothing else is special (so a
# parametrization's id is written as pytest prints it, [brackets] and all). QUICK_EXCEPTIONS are left quick
# where an entry would take them: the one parametrization of a slow family that the quick tier keeps.
# How they were chosen: `python -m pytest -q -p no:cacheprovider --durations=0` over the whole suite (1,417
# tests, 511 s wall on this 2-core machine at a load of ~1; the figures below are setup + call there) and of
# `-m "not slow"`. Every test of 3 s or more and every family of parametrizations summing to 3 s or more is
# here, with one case of each family kept quick, but for the first user of a build shared by many tests (the
# session's compiled kernels, test_calibration_edges' runtimes), which pays for it whatever runs first. A family
# whose cases share cached work is counted as it runs alone (test_robustness's 6D rotations reuse the 9D
# rotations' recordings: 0.05 s each after them, 6 s each alone). So `python -m pytest -q -m "not slow"`
# (1,301 tests, ~2 min at that load) runs a part of every module but test_embedded and test_make_install_cmake,
# whose every test needs a cross, sanitizer, valgrind, QEMU, make-install or CMake build first; the quick tier
# still builds and runs the C through the kernel, strict, example and calibration tests. The full suite, CI's
# (.ci/run: plain `python3 -m pytest -q`), runs every test, these too: nothing is skipped or changed.
SLOW_TESTS = (
    "tests/test_embedded.py",  # 63 s: the Cortex-M4F build and budgets, QEMU, sanitizers (35 s), valgrind, fuzz
    "tests/test_make_install_cmake.py",  # 25 s: make install and cmake --install, consumers built against them
    # 118 s: 20 cases x 6 s (10 min simulated each)
    "tests/test_robustness.py::test_constant_rotation_with_the_magnetometer_keeps_heading_and_tilt",
    # 60 s alone: 10 cases x 6 s (their recordings are the 9D cases')
    "tests/test_robustness.py::test_constant_rotation_without_the_magnetometer_keeps_the_tilt",
    "tests/test_robustness.py::test_the_magnetometer_never_moves_the_tilt",  # 16 s: 21 cases
    "tests/test_robustness.py::test_the_gyro_bias_is_learnt_in_motion",  # 9 s: 5 cases
    "tests/test_robustness.py::test_a_magnet_that_came_at_rest_leaves_no_heading_error_once_it_is_gone",  # 3 s
    "tests/test_runtime.py::test_backends_agree_over_1e5_samples",  # 64 s: 10 cases of 4-12 s
    "tests/test_runtime.py::test_separated_9d_tilt_equals_6d_tilt_on_a_broad_trial_with_a_magnet",  # 9 s: 6 x 1.5
    "tests/test_runtime.py::test_multi_rate_heading_follows_a_magnetometer_slower_than_the_corrections[python]",
    "tests/test_single_source.py::test_a_model_change_reaches_both_backends_by_generate_alone",  # 15 s
    "tests/test_single_source.py::test_a_variant_scheme_added_in_derive_runs_in_both_backends",  # 7 s
    "tests/test_single_source.py::test_a_stale_compiled_library_is_rebuilt_or_refused_never_run",  # 6 s
    "tests/test_single_source.py::test_a_changed_kernel_interface_fails_the_c_build[the prediction's arguments *",
    "tests/test_c_strict.py::test_reassociating_options_keep_nan_out_of_the_state",  # 13 s: 4 builds
    "tests/test_c_strict.py::test_float_attitude_stays_normal[*-10000000]",  # 4 s: 1e7 float updates
    "tests/test_c_strict.py::test_only_the_configured_filter_kernels_are_built_in[with_calibration]",  # 3 s
    "tests/test_c_strict.py::test_make_builds_warning_free_and_the_example_tracks_the_truth[float]",  # 3.5 s
    "tests/test_c_strict.py::test_cmake_builds_warning_free[float]",  # 2 s
    "tests/test_packaging.py::test_the_c_library_installs_and_consumers_build_against_it",  # 12 s
    "tests/test_freshness.py::test_generate_writes_where_it_is_told",  # 5 s: a generation into a copy
    "tests/test_bad_input.py::test_c_batch_refuses_null_inputs_instead_of_reading_them[float]",  # 3 s: a build
    "tests/test_examples.py::test_c_quickstart_builds_and_runs_the_example[float]",  # 3.5 s: make in a new folder
    "tests/test_properties.py::test_every_update_leaves_a_valid_attitude[python]",  # 2 s (the family 4 s)
)
QUICK_EXCEPTIONS = (
    "tests/test_robustness.py::test_constant_rotation_with_the_magnetometer_keeps_heading_and_tilt"
    "[rotation 3deg/s vertical +motion 9D]",
    "tests/test_robustness.py::test_constant_rotation_without_the_magnetometer_keeps_the_tilt"
    "[rotation 3deg/s vertical +motion 6D]",  # the recording of the 9D case kept: 0.05 s after it
    "tests/test_robustness.py::test_the_magnetometer_never_moves_the_tilt"
    "[gyr 1e6 rad/s 1 s-heading_offset-orthogonal]",
    "tests/test_robustness.py::test_the_gyro_bias_is_learnt_in_motion[bias 2deg/s each axis]",
    "tests/test_runtime.py::test_backends_agree_over_1e5_samples[orthogonal-dcm-multi-rate]",
    "tests/test_runtime.py::test_separated_9d_tilt_equals_6d_tilt_on_a_broad_trial_with_a_magnet"
    "[orthogonal-dcm-every sample]",
    "tests/test_c_strict.py::test_reassociating_options_keep_nan_out_of_the_state[unsafe_math-double]",
)
SLOW_MARKER = "slow: part of the full suite only; the quick tier is -m 'not slow'"


def pytest_configure(config):
    config.addinivalue_line("markers", SLOW_MARKER)


def _node_id_matcher(entries):
    """A function node id -> whether an entry of `entries` takes it (prefix ending at a name's end, or `*`)."""
    import re

    patterns = [re.escape(entry).replace(r"\*", ".*") + (r"(::|\[|$)" if "*" not in entry else "$")
                for entry in entries]
    combined = re.compile("|".join(f"(?:{pattern})" for pattern in patterns))
    return lambda node_id: combined.match(node_id) is not None


@pytest.hookimpl(tryfirst=True)  # before -m deselects, so that -m "not slow" sees the marks
def pytest_collection_modifyitems(config, items):
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    slow, exception = _node_id_matcher(SLOW_TESTS), _node_id_matcher(QUICK_EXCEPTIONS)
    node_ids = []
    for item in items:
        try:  # the node id from the repository's root, whatever the rootdir
            node_id = "::".join([item.path.resolve().relative_to(root).as_posix()] + item.nodeid.split("::")[1:])
        except ValueError:
            continue
        node_ids.append(node_id)
        if slow(node_id) and not exception(node_id):
            item.add_marker(pytest.mark.slow)
    if config.args_source == pytest.Config.ArgsSource.TESTPATHS:  # the whole suite: an entry that takes no test
        for entry in SLOW_TESTS + QUICK_EXCEPTIONS:  # is a renamed or removed test's, to update
            matches = _node_id_matcher([entry])
            if not any(matches(node_id) for node_id in node_ids):
                config.issue_config_time_warning(pytest.PytestConfigWarning(
                    f"tests/conftest.py: the quick tier's entry {entry!r} names no test"), stacklevel=2)
