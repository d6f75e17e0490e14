"""Channel separation on the generated code.

Separated schemes (DCM `columns`, `orthogonal`; quaternion `orthogonal`) never let the
magnetometer reach the up vector (tilt): exactly zero Jacobians, identical tilt to a 6D
run. The `unseparated` baseline does, by the closed forms of (14)-(15) and (17).
Also: perfect sensors are a fixed point of every scheme, and every scheme converges.
"""
import casadi as ca
import numpy as np
import pytest
from scipy.linalg import expm
from scipy.spatial.transform import Rotation

from conftest import assert_close, dcm_of_quaternion, quaternion_of_dcm, rotation_angle, skew

TRIALS = 20
SEPARATED = [("dcm", "columns"), ("dcm", "orthogonal"), ("quaternion", "orthogonal")]
UNSEPARATED = [("dcm", "unseparated"), ("quaternion", "unseparated")]
ALL_SCHEMES = SEPARATED + UNSEPARATED
TILT_ONLY = [("dcm", "6d"), ("quaternion", "6d")]


def ids(pairs):
    return ["-".join(p) for p in pairs]


def up_vector(form, state):
    """Column 3 of C (DCM) or of C(q) (quaternion, SciPy)."""
    state = np.asarray(state, dtype=float)
    return state[:, 2] if form == "dcm" else dcm_of_quaternion(state.ravel())[:, 2]


def attitude_input(form, trial):
    return trial["C_hat"] if form == "dcm" else trial["q_hat"]


def disturbed_mag(trial, gen, scale=0.5):
    """mag with a large random disturbance (up to `scale` times the field)."""
    field = np.hypot(trial.H, trial.Z)
    return trial["mag"] + gen.unit() * field * gen.rng.uniform(0, scale)


def step_inputs(form, trial, gen):
    """Inputs of update_<form>_<scheme> for one random trial, with a disturbed magnetometer."""
    return [attitude_input(form, trial), trial["gyr"], trial["acc"], disturbed_mag(trial, gen), trial["dt"],
            trial["K_a"], trial["K_m"], trial.g, trial.H, trial.Z]


MAG_INPUT = 3  # index of `mag` in the update kernels' inputs


# ---------------------------------------------------------------- separated: exact zeros

@pytest.mark.parametrize("form, scheme", SEPARATED, ids=ids(SEPARATED))
def test_sensitivity_of_tilt_to_mag_is_zero(generated, gen, form, scheme):
    sensitivity = generated[f"sensitivity_{form}_{scheme}"]
    worst = 0.0
    for _ in range(TRIALS):
        t = gen.trial()
        up_acc, up_mag, heading_acc, heading_mag = sensitivity(
            attitude_input(form, t), t["acc"], disturbed_mag(t, gen), t["K_a"], t["K_m"], t.g, t.H, t.Z)
        worst = max(worst, np.max(np.abs(up_mag)))
        assert np.max(np.abs(heading_mag)) > 1e-3, "the magnetometer must still correct heading"
        assert np.max(np.abs(up_acc)) > 1e-3, "the accelerometer must still correct tilt"
    assert worst <= 1e-12, f"{generated.label} {form} {scheme}: max |d up / d mag| = {worst:.2e}"


SENSITIVITY_OUTPUTS = ["up_per_acc", "up_per_mag", "heading_per_acc", "heading_per_mag"]


@pytest.mark.parametrize("form, scheme", ALL_SCHEMES, ids=ids(ALL_SCHEMES))
def test_sensitivities_are_finite_at_perfect_sensors(generated, form, scheme):
    """The consistent point (where the closed forms hold) must give finite Jacobians: identity
    attitude, acc = [0 0 g], mag = [0 H Z] make every correction rotation exactly zero."""
    g, H, Z, K = 9.81, 0.2, -0.45, 0.05 * np.eye(3)
    state = np.eye(3) if form == "dcm" else np.array([1.0, 0.0, 0.0, 0.0])
    try:
        outputs = generated[f"sensitivity_{form}_{scheme}"](state, [0, 0, g], [0, H, Z], K, K, g, H, Z)
    except ZeroDivisionError as error:
        pytest.fail(f"{generated.label} sensitivity_{form}_{scheme} raised ZeroDivisionError ({error}) at perfect sensors")
    bad = [n for n, o in zip(SENSITIVITY_OUTPUTS, outputs) if not np.all(np.isfinite(o))]
    assert not bad, f"{generated.label} sensitivity_{form}_{scheme}: non-finite {bad} at perfect sensors"


def casadi_up_per_mag(f, form):
    """CasADi AD, over a whole fused update step, of the up vector w.r.t. mag."""
    symbols = [ca.SX.sym(f.name_in(i), f.sparsity_in(i)) for i in range(f.n_in())]
    out = f.call(symbols)[0]
    if form == "dcm":
        up = out[:, 2]
    else:  # column 3 of C(q) = row 3 of R(q)
        w, x, y, z = out[0], out[1], out[2], out[3]
        up = ca.vertcat(2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y))
    return ca.Function("up_per_mag", symbols, [ca.jacobian(up, symbols[MAG_INPUT])])


@pytest.mark.parametrize("form, scheme", SEPARATED, ids=ids(SEPARATED))
def test_update_step_tilt_jacobian_to_mag_is_zero_by_ad(casadi_kernels, gen, form, scheme):
    jacobian = casadi_up_per_mag(casadi_kernels[f"sepahrs_update_{form}_{scheme}"].function, form)
    worst = max(np.max(np.abs(np.array(jacobian(*step_inputs(form, gen.trial(), gen))))) for _ in range(TRIALS))
    assert worst <= 1e-12, f"{form} {scheme}: AD max |d up / d mag| over a step = {worst:.2e}"


@pytest.mark.parametrize("form, scheme", SEPARATED, ids=ids(SEPARATED))
def test_update_step_tilt_ignores_mag_changes(generated, gen, form, scheme):
    """Finite differences on the generated fused update: any change of mag leaves the up vector."""
    update = generated[f"update_{form}_{scheme}"]
    worst = 0.0
    for _ in range(TRIALS):
        trial = gen.trial()
        inputs = step_inputs(form, trial, gen)
        up = up_vector(form, update(*inputs))
        for h in (1e-6, 1e-3, 0.3):  # relative to the field's magnitude
            changed = list(inputs)
            changed[MAG_INPUT] = inputs[MAG_INPUT] + h * gen.unit() * np.hypot(trial.H, trial.Z)
            worst = max(worst, np.max(np.abs(up_vector(form, update(*changed)) - up)))
    assert worst <= 1e-12, f"{generated.label} {form} {scheme}: up moved by {worst:.2e} when mag changed"


# ---------------------------------------------------------------- unseparated: the closed forms

def fd_up_per_mag(update, form, inputs, h=1e-6):
    """Central-difference Jacobian of the up vector of one update step w.r.t. mag."""
    J = np.zeros((3, 3))
    for j in range(3):
        plus, minus = list(inputs), list(inputs)
        e = np.zeros(3)
        e[j] = h
        plus[MAG_INPUT], minus[MAG_INPUT] = inputs[MAG_INPUT] + e, inputs[MAG_INPUT] - e
        J[:, j] = (up_vector(form, update(*plus)) - up_vector(form, update(*minus))) / (2 * h)
    return J


@pytest.mark.parametrize("form", ["dcm", "quaternion"])
def test_unseparated_tilt_moves_with_mag(generated, gen, form):
    update = generated[f"update_{form}_unseparated"]
    smallest = np.inf
    for _ in range(TRIALS):
        inputs = step_inputs(form, gen.trial(), gen)
        smallest = min(smallest, np.max(np.abs(fd_up_per_mag(update, form, inputs))))
    assert smallest > 1e-3, f"{generated.label} {form} unseparated: tilt barely depends on mag ({smallest:.1e})"


def test_two_stage_jacobians_are_the_closed_form(generated, gen):
    """(14)-(15) at any attitude: dc3/dm = K_m/Z, dc2/dm = K_m/H, dc3/da = (I-K_m)K_a/g, dc2/da = -(Z/H)K_m K_a/g."""
    for _ in range(TRIALS):
        t = gen.trial()
        K_a, K_m, g, H, Z = t["K_a"], t["K_m"], t.g, t.H, t.Z
        C_hat = gen.dcm()  # any attitude, unrelated to the sensors
        expected = [-(Z / H) * K_m @ K_a / g, (np.eye(3) - K_m) @ K_a / g, K_m / H, K_m / Z]
        ad = generated["two_stage_error_jacobians"](C_hat, t["acc"], disturbed_mag(t, gen), K_a, K_m, g, H, Z)
        closed = generated["two_stage_error_jacobians_closed_form"](K_a, K_m, g, H, Z)
        for name, a, c, e in zip(["c2_per_acc", "c3_per_acc", "c2_per_mag", "c3_per_mag"], ad, closed, expected):
            assert_close(a, e, 1e-12, f"{generated.label} AD {name}")
            assert_close(c, e, 1e-12, f"{generated.label} closed form {name}")


def consistent_step(trial, form):
    """(update inputs, predicted attitude): sensors perfect at the attitude after the gyro step."""
    C, gyr, dt = trial["C"], trial["gyr"], trial["dt"]
    C_pred = expm(-skew(gyr) * dt) @ C  # (3): exp(Omega_b dt) C
    acc, mag = trial.g * C_pred[:, 2], C_pred @ np.array([0.0, trial.H, trial.Z])
    state = C if form == "dcm" else quaternion_of_dcm(C)
    return [state, gyr, acc, mag, dt, trial["K_a"], trial["K_m"], trial.g, trial.H, trial.Z], C_pred


def test_unseparated_dcm_step_tilt_per_mag_closed_form(generated, gen):
    """Full DCM step (predict, two stages, Gram-Schmidt) at a consistent point:
    d up / d m = (I - c3 c3^T) K_m / Z and d up / d a = (I - c3 c3^T)(I - K_m) K_a / g."""
    for _ in range(TRIALS):
        t = gen.trial()
        inputs, C_pred = consistent_step(t, "dcm")
        c3 = C_pred[:, 2]
        P = np.eye(3) - np.outer(c3, c3)
        expected_mag = P @ t["K_m"] / t.Z
        up_acc, up_mag, _, _ = generated["sensitivity_dcm_unseparated"](
            C_pred, inputs[2], inputs[3], t["K_a"], t["K_m"], t.g, t.H, t.Z)
        assert_close(up_mag, expected_mag, 1e-12, f"{generated.label} sensitivity up_per_mag")
        assert_close(up_acc, P @ (np.eye(3) - t["K_m"]) @ t["K_a"] / t.g, 1e-12, f"{generated.label} up_per_acc")
        assert_close(generated["dcm_up_per_mag_closed_form"](C_pred, t["K_m"], t.Z), expected_mag, 1e-12,
                     f"{generated.label} dcm_up_per_mag_closed_form")
        fd = fd_up_per_mag(generated["update_dcm_unseparated"], "dcm", inputs)
        assert_close(fd, expected_mag, 1e-7, f"{generated.label} finite differences of update_dcm_unseparated")


def test_unseparated_quaternion_step_tilt_per_mag_closed_form(generated, gen):
    """Quaternion step at a consistent point: d up / d m = -[c3 x] K_m [m_hat x] / H^2."""
    for _ in range(TRIALS):
        t = gen.trial()
        inputs, C_pred = consistent_step(t, "quaternion")
        m_hat = t.H * C_pred[:, 1] + t.Z * C_pred[:, 2]
        expected = -skew(C_pred[:, 2]) @ t["K_m"] @ skew(m_hat) / t.H**2
        _, up_mag, _, _ = generated["sensitivity_quaternion_unseparated"](
            quaternion_of_dcm(C_pred), inputs[2], inputs[3], t["K_a"], t["K_m"], t.g, t.H, t.Z)
        assert_close(up_mag, expected, 1e-12, f"{generated.label} sensitivity up_per_mag")
        assert_close(generated["quaternion_up_per_mag_closed_form"](quaternion_of_dcm(C_pred), t["K_m"], t.H, t.Z),
                     expected, 1e-12, f"{generated.label} quaternion_up_per_mag_closed_form")
        fd = fd_up_per_mag(generated["update_quaternion_unseparated"], "quaternion", inputs)
        assert_close(fd, expected, 1e-7, f"{generated.label} finite differences of update_quaternion_unseparated")


# ---------------------------------------------------------------- (17): first order in the gains

def first_order_jacobians(first_order, K_a, K_m, g, H, Z):
    """[dc2/da, dc3/da, dc2/dm, dc3/dm] of (17), read off the (linear) first-order kernel."""
    cols = {k: [] for k in range(4)}
    for j in range(3):
        e = np.eye(3)[j]
        from_acc = first_order(K_a, K_m, e, np.zeros(3), g, H, Z)
        from_mag = first_order(K_a, K_m, np.zeros(3), e, g, H, Z)
        for k, (M, col) in enumerate([(from_acc, 1), (from_acc, 2), (from_mag, 1), (from_mag, 2)]):
            cols[k].append(M[:, col])
    return [np.column_stack(cols[k]) for k in range(4)]


def halving_ratios(residual, scales=(0.04, 0.02, 0.01)):
    """residual(s) / residual(s / 2) for each s: 4 for a residual of second order in the gain scale s."""
    return [residual(s) / residual(s / 2) for s in scales]


def test_equation_17_is_the_first_order_of_the_exact_jacobians(generated, gen):
    """AD Jacobians of (14)-(15) = (17) + O(K^2): the residual drops 4x when the gains halve."""
    for _ in range(5):
        t = gen.trial()
        K_a, K_m = gen.gain(1.0), gen.gain(1.0)
        C_hat, acc, mag = gen.dcm(), t["acc"], t["mag"]

        def residual(s):
            exact = generated["two_stage_error_jacobians"](C_hat, acc, mag, s * K_a, s * K_m, t.g, t.H, t.Z)
            first = first_order_jacobians(generated["corrected_dcm_error_first_order"], s * K_a, s * K_m,
                                          t.g, t.H, t.Z)
            return max(np.max(np.abs(e - f)) for e, f in zip(exact, first))

        ratios = halving_ratios(residual)
        assert all(3.9 < r < 4.1 for r in ratios), f"{generated.label}: halving ratios {ratios}, expected ~4"


def test_equation_17_predicts_the_exact_error_to_second_order(generated, gen):
    """Finite sensor errors at the true attitude through the generated stages: exact dC_cor - (17) = O(K^2)."""
    for _ in range(5):
        t = gen.trial()
        C, da, dm = t.C_true, t["acc_error"], t["mag_error"]
        K_a, K_m = gen.gain(1.0), gen.gain(1.0)
        acc, mag = t.g * C[:, 2] + da, C @ np.array([0.0, t.H, t.Z]) + dm

        def residual(s):
            C_a = generated["accel_stage"](C, acc, s * K_a, t.g)
            exact = generated["mag_stage"](C_a, mag, s * K_m, t.H, t.Z) - C
            first = generated["corrected_dcm_error_first_order"](s * K_a, s * K_m, da, dm, t.g, t.H, t.Z)
            return np.max(np.abs(exact - first))

        ratios = halving_ratios(residual)
        assert all(3.9 < r < 4.1 for r in ratios), f"{generated.label}: halving ratios {ratios}, expected ~4"


def test_unseparated_step_tilt_sensitivity_is_17_to_first_order(generated, gen):
    """Full DCM step at a consistent point: d up / d a = (I - c3 c3^T) K_a / g + O(K^2)."""
    for _ in range(5):
        t = gen.trial()
        C = t.C_true
        K_a, K_m = gen.gain(1.0), gen.gain(1.0)
        P = np.eye(3) - np.outer(C[:, 2], C[:, 2])
        acc, mag = t.g * C[:, 2], C @ np.array([0.0, t.H, t.Z])

        def residual(s):
            up_acc, _, _, _ = generated["sensitivity_dcm_unseparated"](C, acc, mag, s * K_a, s * K_m, t.g, t.H, t.Z)
            return np.max(np.abs(up_acc - P @ (s * K_a) / t.g))

        ratios = halving_ratios(residual)
        assert all(3.9 < r < 4.1 for r in ratios), f"{generated.label}: halving ratios {ratios}, expected ~4"


# ---------------------------------------------------------------- whole runs: 9D tilt = 6D tilt

def simulated_run(gen, n=2000, dt=0.01):
    """Gyro, accelerometer and magnetometer of a tumbling body, with noise, bias, linear
    acceleration and a magnetic disturbance; (gyr, acc, mag, C0, g, H, Z)."""
    rng = gen.rng
    g, H, Z = 9.81, 0.19, -0.47
    C = gen.dcm()
    C0 = C
    gyr, acc, mag = np.zeros((n, 3)), np.zeros((n, 3)), np.zeros((n, 3))
    omega = rng.normal(0, 0.5, 3)
    hard_iron = rng.normal(0, 0.1, 3)
    for k in range(n):
        omega = 0.995 * omega + rng.normal(0, 0.05, 3)
        C = Rotation.from_rotvec(-omega * dt).as_matrix() @ C  # exp(-[w x] dt) C
        gyr[k] = omega + rng.normal(0, 0.01, 3) + 0.005
        linear_acceleration = 0.5 * np.sin(k * dt * 1.3) * np.array([1.0, 0.4, 0.0])  # in n, m/s^2
        acc[k] = C @ (np.array([0.0, 0.0, g]) + linear_acceleration) + rng.normal(0, 0.2, 3)
        disturbance = 0.2 * np.sin(k * dt * 0.7) * np.array([1.0, -0.5, 0.3])
        mag[k] = C @ (np.array([0.0, H, Z]) + disturbance) + hard_iron + rng.normal(0, 0.01, 3)
    return gyr, acc, mag, C0, g, H, Z, dt


def run(update, state, samples, with_mag):
    gyr, acc, mag, _, g, H, Z, dt = samples
    K = 0.02 * np.eye(3)
    states = []
    for k in range(len(gyr)):
        if with_mag:
            state = update(state, gyr[k], acc[k], mag[k], dt, K, K, g, H, Z)
        else:
            state = update(state, gyr[k], acc[k], dt, K, g)
        states.append(state)
    return states


@pytest.mark.parametrize("form, scheme", ALL_SCHEMES, ids=ids(ALL_SCHEMES))
def test_whole_run_tilt_equals_6d_run(c_double, gen, form, scheme):
    """2000 noisy samples: a separated scheme's tilt with the (disturbed) magnetometer is the
    6D run's tilt; the unseparated scheme's is not."""
    samples = simulated_run(gen)
    C0 = samples[3]
    start = Rotation.from_rotvec(np.radians(20) * gen.unit()).as_matrix() @ C0
    start = start if form == "dcm" else quaternion_of_dcm(start)
    full = run(c_double[f"update_{form}_{scheme}"], start, samples, with_mag=True)
    tilt_only = run(c_double[f"update_{form}_6d"], start, samples, with_mag=False)
    diff = max(np.max(np.abs(up_vector(form, a) - up_vector(form, b))) for a, b in zip(full, tilt_only))
    if scheme == "unseparated":
        assert diff > 1e-3, f"{form} unseparated: tilt equals the 6D tilt (max diff {diff:.1e}); mag should leak"
    else:
        tol = 1e-12 if form == "dcm" else 1e-10
        assert diff <= tol, f"{form} {scheme}: 9D tilt differs from 6D tilt by {diff:.2e} over {len(full)} steps"


# ---------------------------------------------------------------- fixed point and convergence

@pytest.mark.parametrize("form, scheme", ALL_SCHEMES + TILT_ONLY, ids=ids(ALL_SCHEMES + TILT_ONLY))
def test_perfect_sensors_leave_the_true_attitude(implementation, gen, form, scheme):
    update = implementation[f"update_{form}_{scheme}"]
    worst = 0.0
    for trial in range(TRIALS):
        t = gen.trial()
        C = np.eye(3) if trial == 0 else t.C_true  # identity: every correction exactly zero
        acc, mag = t.g * C[:, 2], C @ np.array([0.0, t.H, t.Z])
        state = C if form == "dcm" else quaternion_of_dcm(C) * gen.rng.choice([-1.0, 1.0])
        if scheme == "6d":
            out = update(state, np.zeros(3), acc, t["dt"], t["K_a"], t.g)
        else:
            out = update(state, np.zeros(3), acc, mag, t["dt"], t["K_a"], t["K_m"], t.g, t.H, t.Z)
        worst = max(worst, np.max(np.abs(np.asarray(out).reshape(np.shape(state)) - state)))
    assert worst <= 1e-14, f"{implementation.label} update_{form}_{scheme} moved a perfect attitude by {worst:.1e}"


KYIV_H, KYIV_Z = 18964.0, -46962.0  # nT, the paper's field
GAIN = 0.05
START_ERROR_DEG, TARGET_DEG = 30.0, 0.01


def slowest_contraction(form, scheme, k=GAIN, H=KYIV_H, Z=KYIV_Z):
    """Per-step factor of the slowest attitude-error mode for K_a = K_m = k I and ideal sensors,
    from the linearised schemes (error rotation eps in body axes, basis c1 c2 c3):

    - DCM unseparated: heading and the tilt about c2 are coupled through column 3,
      M = [[1-k, k(1-k) Z/H], [k H/Z, (1-k)^2]], trace (1-k)+(1-k)^2, det (1-k)(1-2k);
    - quaternion unseparated: eps <- (I - (k / s^2) P_m)(I - k P_3) eps with P_3 = I - c3 c3^T,
      P_m = I - f f^T (f the field direction; the correction is scaled by 1 / H^2 = 1 / (s^2 |B|^2)); on
      (c2, c3) trace (1-k)(2 - k c^2/s^2), det (1-k)(1 - k/s^2), s^2 = H^2/(H^2+Z^2), c^2 = Z^2/(H^2+Z^2):
      the slowest mode is still about 1 - k s^2, as the magnetometer cannot see an error about the field and
      only the accelerometer's tilt correction takes it (whatever the magnetometer gain);
    - separated schemes: 1 - k (tilt and heading each pulled by k; the coupling is triangular)."""
    if scheme != "unseparated":
        return 1.0 - k
    if form == "dcm":
        trace, det = (1 - k) + (1 - k) ** 2, (1 - k) * (1 - 2 * k)
    else:
        s2 = H**2 / (H**2 + Z**2)
        trace, det = (1 - k) * (2 - k * (1 - s2) / s2), (1 - k) * (1 - k / s2)
    return trace / 2 + np.sqrt(trace**2 / 4 - det)


def steps_needed(contraction, start_deg=START_ERROR_DEG, target_deg=TARGET_DEG, margin=2.0):
    """Steps for contraction^n to shrink start to target, times a margin for the nonlinear
    start and the triangular (Jordan) coupling."""
    return int(np.ceil(margin * np.log(target_deg / start_deg) / np.log(contraction)))


def linearised_error_map(update, form, C_true, g, H, Z, K, h=1e-6):
    """d eps_next / d eps of one update (gyr = 0, ideal sensors), eps the body-axes error
    rotation (C_hat = exp(-[eps x]) C_true), by central differences."""
    acc, mag = g * C_true[:, 2], C_true @ np.array([0.0, H, Z])
    M = np.zeros((3, 3))
    for j in range(3):
        images = []
        for sign in (1.0, -1.0):
            C = Rotation.from_rotvec(-sign * h * np.eye(3)[j]).as_matrix() @ C_true
            out = update(C if form == "dcm" else quaternion_of_dcm(C), np.zeros(3), acc, mag, 0.01, K, K, g, H, Z)
            C_next = out if form == "dcm" else dcm_of_quaternion(np.asarray(out).ravel())
            images.append(-Rotation.from_matrix(C_next @ C_true.T).as_rotvec())
        M[:, j] = (images[0] - images[1]) / (2 * h)
    return M


@pytest.mark.parametrize("form, scheme", ALL_SCHEMES, ids=ids(ALL_SCHEMES))
def test_linearised_convergence_rate_matches_the_gain(generated, gen, form, scheme):
    """The slowest error mode of the generated update contracts by the closed-form factor."""
    update = generated[f"update_{form}_{scheme}"]
    expected = slowest_contraction(form, scheme)
    for _ in range(3):
        M = linearised_error_map(update, form, gen.dcm(), 9.81, KYIV_H, KYIV_Z, GAIN * np.eye(3))
        rho = np.max(np.abs(np.linalg.eigvals(M)))
        # 1e-5: a Jordan block's double eigenvalue splits by ~sqrt(finite-difference error).
        assert abs(rho - expected) < 1e-5, f"{generated.label} {form} {scheme}: spectral radius {rho:.7f}, " \
                                           f"closed form {expected:.7f}"


@pytest.mark.parametrize("form, scheme", ALL_SCHEMES, ids=ids(ALL_SCHEMES))
def test_every_scheme_converges_from_30_degrees(generated, gen, form, scheme):
    update = generated[f"update_{form}_{scheme}"]
    n = steps_needed(slowest_contraction(form, scheme))
    g, K = 9.81, GAIN * np.eye(3)
    for axis_name in ("heading", "tilt", "random"):
        C_true = gen.dcm()
        axis = {"heading": C_true[:, 2], "tilt": C_true[:, 0], "random": gen.unit()}[axis_name]
        C = Rotation.from_rotvec(np.radians(START_ERROR_DEG) * axis).as_matrix() @ C_true
        state = C if form == "dcm" else quaternion_of_dcm(C)
        acc, mag = g * C_true[:, 2], C_true @ np.array([0.0, KYIV_H, KYIV_Z])
        for _ in range(n):
            state = update(state, np.zeros(3), acc, mag, 0.01, K, K, g, KYIV_H, KYIV_Z)
        C_est = state if form == "dcm" else dcm_of_quaternion(np.asarray(state).ravel())
        error = np.degrees(rotation_angle(C_est, C_true))
        assert error < TARGET_DEG, (f"{generated.label} {form} {scheme}: {error:.4f} deg after {n} steps "
                                    f"from a {START_ERROR_DEG} deg {axis_name} error")


# ---------------------------------------------------------------- the quaternion's (14)

@pytest.mark.parametrize("gain", [0.01, 0.3, 1.0])
def test_the_quaternion_accelerometer_stage_gives_the_dcms_14_tilt(generated, gen, gain):
    """(14) as a rotation (the minimal turn of c3 onto (14)'s corrected column 3): from the same attitude, the
    quaternion's 6D update leaves the up vector of the DCM's (14) and its re-orthonormalisation, at any gain and
    for errors up to 90 deg and accelerometers of any norm, not only to first order."""
    for _ in range(TRIALS):
        C = gen.dcm()
        acc = Rotation.from_rotvec(np.radians(gen.rng.uniform(0, 90)) * gen.unit()).as_matrix() @ C[:, 2]
        acc *= 9.81 * gen.rng.uniform(0.2, 5.0)
        gyr, dt, K = gen.rng.normal(0.0, 0.5, 3), 0.01, gain * np.eye(3)
        C_next = generated["update_dcm_6d"](C, gyr, acc, dt, K, 9.81)
        q_next = generated["update_quaternion_6d"](quaternion_of_dcm(C), gyr, acc, dt, K, 9.81)
        assert_close(up_vector("quaternion", q_next), up_vector("dcm", C_next), 1e-12, f"{generated.label} up vector")
