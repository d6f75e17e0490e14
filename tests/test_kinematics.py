"""(3) Poisson kinematics on the generated code: the exact DCM and quaternion steps against
the matrix exponential, and the order of the paper's first-order step."""
import numpy as np
import pytest
from scipy.linalg import expm

from conftest import assert_close, dcm_of_quaternion, orthonormality_error
from sepahrs.derive.numerics import SERIES_MAX_ANGLE

EXACT_TOL = 1e-14


def body_rate_matrix(w):
    """(3) Omega_b as printed in the paper."""
    wx, wy, wz = w
    return np.array([[0.0, wz, -wy], [-wz, 0.0, wx], [wy, -wx, 0.0]])


def reference_step(C, gyr, dt):
    """exp(Omega_b dt) C by SciPy's matrix exponential."""
    return expm(body_rate_matrix(gyr) * dt) @ C


# Rotation angles |omega dt| per step: zero, tiny, both sides of the series switch at
# angle^2 = 1e-6, ordinary, and large (up to beyond pi).
STEP_ANGLES = [0.0, 1e-12, 1e-9, 1e-6, 0.999e-3, 1.001e-3, 0.01, 0.3, 1.0, 3.0, np.pi - 1e-6, np.pi, 5.0, 10.0]
# The predict kernels' trigonometry is a series, exact to rounding up to SERIES_MAX_ANGLE (the runtime's limit).
SERIES_STEP_ANGLES = [angle for angle in STEP_ANGLES if angle <= SERIES_MAX_ANGLE]


def rate_cases(gen, angles=STEP_ANGLES):
    """(gyr, dt) pairs covering `angles` about the axes and random axes."""
    axes = [np.eye(3)[i] for i in range(3)] + [gen.unit() for _ in range(3)]
    cases = []
    for angle in angles:
        for axis in axes:
            dt = gen.rng.uniform(0.001, 0.05)
            cases.append((axis * angle / dt, dt))
    return cases


def test_exact_dcm_step_is_the_matrix_exponential(implementation, gen):
    step = implementation["dcm_step_exact"]
    for gyr, dt in rate_cases(gen):
        C = gen.dcm()
        assert_close(step(C, gyr, dt), reference_step(C, gyr, dt), EXACT_TOL,
                     f"{implementation.label} dcm_step_exact, |omega dt| = {np.linalg.norm(gyr) * dt:.3g}")


def test_zero_rate_leaves_dcm_unchanged(implementation, gen):
    C = gen.dcm()
    assert np.array_equal(implementation["dcm_step_exact"](C, np.zeros(3), 0.01), C), "omega = 0 must be identity"


def test_predict_dcm_is_the_exact_step(implementation, gen):
    for gyr, dt in rate_cases(gen, SERIES_STEP_ANGLES):
        C = gen.dcm()
        C_next = implementation["predict_dcm"](C, gyr, dt)
        assert_close(C_next, reference_step(C, gyr, dt), EXACT_TOL, f"{implementation.label} predict_dcm")
        assert orthonormality_error(C_next) <= 1e-15 * 4, f"{implementation.label}: predict_dcm not orthonormal"


def test_first_order_step_is_the_papers_formula(implementation, gen):
    for _ in range(20):
        C, gyr, dt = gen.dcm(), gen.rng.normal(size=3), gen.rng.uniform(0.001, 0.05)
        assert_close(implementation["dcm_step_first_order"](C, gyr, dt),
                     (np.eye(3) + body_rate_matrix(gyr) * dt) @ C, 1e-15, f"{implementation.label} (I + Omega dt) C")


def test_first_order_step_error_is_second_order_in_dt(implementation, gen):
    """One-step error of (I + Omega_b dt) C against the exact step: slope 2 in log-log over a decade."""
    dts = np.logspace(-3, -2, 8)
    for _ in range(5):
        C, gyr = gen.dcm(), gen.unit() * gen.rng.uniform(0.5, 2.0)
        errors = [np.max(np.abs(implementation["dcm_step_first_order"](C, gyr, dt) - reference_step(C, gyr, dt)))
                  for dt in dts]
        slope = np.polyfit(np.log(dts), np.log(errors), 1)[0]
        assert abs(slope - 2.0) < 0.05, f"{implementation.label}: log-log slope {slope:.3f}, errors {errors}"


def test_quaternion_step_equals_dcm_step(implementation, gen):
    q_step, c_step = implementation["quaternion_step_exact"], implementation["dcm_step_exact"]
    to_dcm = implementation["dcm_from_quaternion"]
    for gyr, dt in rate_cases(gen):
        q = gen.quaternion()
        q_next = q_step(q, gyr, dt).ravel()
        label = f"{implementation.label} quaternion step, |omega dt| = {np.linalg.norm(gyr) * dt:.3g}"
        assert abs(np.linalg.norm(q_next) - 1.0) <= 1e-15 * 4, f"{label}: |q| = {np.linalg.norm(q_next)}"
        C = dcm_of_quaternion(q)
        assert_close(dcm_of_quaternion(q_next), reference_step(C, gyr, dt), EXACT_TOL, f"{label} vs expm")
        assert_close(to_dcm(q_next), c_step(to_dcm(q), gyr, dt), EXACT_TOL, f"{label} vs dcm_step_exact")


def test_predict_quaternion_is_the_exact_step(implementation, gen):
    for gyr, dt in rate_cases(gen, SERIES_STEP_ANGLES):
        q = gen.quaternion()
        q_next = implementation["predict_quaternion"](q, gyr, dt).ravel()
        assert_close(dcm_of_quaternion(q_next), reference_step(dcm_of_quaternion(q), gyr, dt), EXACT_TOL,
                     f"{implementation.label} predict_quaternion")
        assert abs(np.linalg.norm(q_next) - 1.0) <= 1e-15 * 4, f"{implementation.label}: |q| not 1"


@pytest.mark.parametrize("form", ["dcm", "quaternion"])
def test_long_gyro_integration_stays_a_rotation(generated, gen, form):
    """10 000 exact steps at a random rate: the state stays orthonormal / unit (no drift)."""
    gyr, dt = gen.rng.normal(size=3), 0.01
    state = gen.dcm() if form == "dcm" else gen.quaternion()
    step = generated[f"predict_{form}"]
    for _ in range(10_000):
        state = step(state, gyr, dt)
    C = state if form == "dcm" else dcm_of_quaternion(state.ravel() / np.linalg.norm(state))
    assert orthonormality_error(C) <= 1e-14, f"{generated.label} {form}: drift {orthonormality_error(C):.1e}"
    if form == "quaternion":
        assert abs(np.linalg.norm(state) - 1) <= 1e-14, f"{generated.label}: |q| drifted to {np.linalg.norm(state)}"


def test_the_dip_threshold_s_sine_is_sin_to_rounding(implementation, gen):
    """The corrections' tuning holds sin(mag_dip_th) from a series (no library call in the firmware): sin x to
    rounding for 0 < x < pi/2; from pi/2 on the dip test is off (inf)."""
    from sepahrs.generated.python.model import LAYOUTS
    from sepahrs.runtime.params import Params

    offset = LAYOUTS["correction_tuning"]["mag_sin_dip_th"][0]
    for x in np.concatenate([[1e-300, 1e-8, np.pi / 2 - 1e-12, np.pi / 2, 2.0], gen.rng.uniform(0, np.pi / 2, 50)]):
        tuning = np.ravel(implementation["filter_correction_tuning"](Params(mag_dip_th=float(x)), 0.1))
        if x >= np.pi / 2:
            assert tuning[offset] == np.inf, x
        else:
            assert abs(tuning[offset] - np.sin(x)) <= 2.3e-16 * max(np.sin(x), 1e-300), x
