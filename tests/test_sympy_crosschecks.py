"""Independent SymPy re-derivations of the paper's equations, checked against the CasADi
models and the generated kernels.

The formulas here are written from the paper (`docs/paper.md`), not converted
from derive/. They are compared numerically at random inputs with every implementation
(CasADi, generated NumPy, generated C double) and, for kernels without guards, also
symbolically: the CasADi Function is walked instruction by instruction into SymPy and the
difference simplified to zero.
"""
import casadi as ca
import numpy as np
import pytest
import sympy as sp
from sympy.algebras.quaternion import Quaternion

from conftest import assert_close, dcm_of_quaternion, orthonormality_error

TRIALS = 20


# ---------------------------------------------------------------- CasADi -> SymPy (for the comparison only)

_BINARY = {ca.OP_ADD: lambda a, b: a + b, ca.OP_SUB: lambda a, b: a - b, ca.OP_MUL: lambda a, b: a * b,
           ca.OP_DIV: lambda a, b: a / b}
_UNARY = {ca.OP_NEG: lambda a: -a, ca.OP_SQ: lambda a: a * a, ca.OP_TWICE: lambda a: 2 * a,
          ca.OP_SIN: sp.sin, ca.OP_COS: sp.cos, ca.OP_SQRT: sp.sqrt, ca.OP_INV: lambda a: 1 / a}


def symbolic(f, *inputs):
    """Outputs of the CasADi Function f at SymPy Matrix inputs; refuses guarded kernels."""
    flat = [_column_major(x) for x in inputs]
    work, outs = {}, [[0] * f.nnz_out(j) for j in range(f.n_out())]
    for k in range(f.n_instructions()):
        op, i, o = f.instruction_id(k), f.instruction_input(k), f.instruction_output(k)
        if op == ca.OP_INPUT:
            work[o[0]] = flat[i[0]][i[1]]
        elif op == ca.OP_OUTPUT:
            outs[o[0]][o[1]] = work[i[0]]
        elif op == ca.OP_CONST:  # guard epsilons (|c| <= 1e-20) change no valid result: taken as 0
            value = f.instruction_constant(k)
            work[o[0]] = 0 if abs(value) <= 1e-20 else sp.nsimplify(value)
        elif op in _BINARY:
            work[o[0]] = _BINARY[op](work[i[0]], work[i[1]])
        elif op in _UNARY:
            work[o[0]] = _UNARY[op](work[i[0]])
        else:
            raise NotImplementedError(f"{f.name()}: operation {op} not walked (guarded kernel: compare numerically)")
    return [sp.Matrix(f.size1_out(j), f.size2_out(j), lambda r, c, j=j: outs[j][c * f.size1_out(j) + r])
            for j in range(f.n_out())]


def _column_major(x):
    x = sp.Matrix(x)
    return [x[r, c] for c in range(x.shape[1]) for r in range(x.shape[0])]


def assert_symbolically_zero(expr, what, simplify=sp.simplify):
    residual = sp.Matrix(expr).applyfunc(lambda e: simplify(sp.expand(e)))
    assert residual == sp.zeros(*residual.shape), f"{what}: symbolic residual\n{residual}"


def mat(name, rows, cols):
    return sp.Matrix(rows, cols, lambda r, c: sp.Symbol(f"{name}{r + 1}{c + 1}", real=True))


def vec(name, n=3):
    return sp.Matrix(n, 1, lambda r, c: sp.Symbol(f"{name}{r + 1}", real=True))


def numeric(args, expr):
    """lambdify with Matrix arguments: call with NumPy arrays of the same shapes; returns float arrays."""
    flat_args = [list(a) if isinstance(a, sp.MatrixBase) else a for a in args]
    f = sp.lambdify(flat_args, expr, "numpy")

    def run(*values):
        flat = [np.asarray(v, dtype=float).reshape(-1) if isinstance(a, sp.MatrixBase) else v
                for a, v in zip(args, values)]
        out = f(*flat)
        return [np.asarray(o, dtype=float) for o in out] if isinstance(out, list) else np.asarray(out, dtype=float)
    return run


# ---------------------------------------------------------------- (2) Euler angles

A, theta, gamma = sp.symbols("A theta gamma", real=True)

# (2) as printed in the paper.
DCM_EULER_PRINTED = sp.Matrix([
    [sp.cos(A) * sp.cos(gamma) + sp.sin(A) * sp.sin(theta) * sp.sin(gamma),
     -sp.sin(A) * sp.cos(gamma) + sp.cos(A) * sp.sin(theta) * sp.sin(gamma), -sp.cos(theta) * sp.sin(gamma)],
    [sp.sin(A) * sp.cos(theta), sp.cos(A) * sp.cos(theta), sp.sin(theta)],
    [sp.cos(A) * sp.sin(gamma) - sp.sin(A) * sp.sin(theta) * sp.cos(gamma),
     -sp.sin(A) * sp.sin(gamma) - sp.cos(A) * sp.sin(theta) * sp.cos(gamma), sp.cos(theta) * sp.cos(gamma)],
])
dcm_euler_numeric = sp.lambdify((A, theta, gamma), DCM_EULER_PRINTED, "numpy")


def frame_rotation(axis, angle):
    """Passive (frame) rotation matrix about a coordinate axis: v_new = M v_old."""
    c, s = sp.cos(angle), sp.sin(angle)
    return {
        "x": sp.Matrix([[1, 0, 0], [0, c, s], [0, -s, c]]),
        "y": sp.Matrix([[c, 0, -s], [0, 1, 0], [s, 0, c]]),
        "z": sp.Matrix([[c, s, 0], [-s, c, 0], [0, 0, 1]]),
    }[axis]


def test_printed_euler_matrix_is_heading_then_pitch_then_roll():
    """(2): heading A about -zeta, then pitch about body X, then roll about body Y."""
    composed = frame_rotation("y", gamma) * frame_rotation("x", theta) * frame_rotation("z", -A)
    assert_symbolically_zero(composed - DCM_EULER_PRINTED, "(2) vs elementary rotations")
    assert_symbolically_zero(DCM_EULER_PRINTED * DCM_EULER_PRINTED.T - sp.eye(3), "(2) orthonormal")
    assert sp.simplify(DCM_EULER_PRINTED.det()) == 1


def test_dcm_from_euler_model_is_the_printed_matrix_symbolically(casadi_kernels):
    (C,) = symbolic(casadi_kernels["sepahrs_dcm_from_euler"].function, sp.Matrix([A, theta, gamma]))
    assert_symbolically_zero(C - DCM_EULER_PRINTED, "sepahrs_dcm_from_euler vs (2)")


def test_dcm_from_euler_matches_printed_matrix(implementation, gen):
    for _ in range(TRIALS):
        e = gen.euler()
        assert_close(implementation["dcm_from_euler"](e), dcm_euler_numeric(*e), 1e-14,
                     f"{implementation.label} dcm_from_euler{tuple(e)}")


def test_euler_from_dcm_inverts_printed_matrix(implementation, gen):
    cases = [gen.euler() for _ in range(TRIALS)] + [
        np.array([np.pi - 1e-9, 0.3, -0.2]), np.array([-np.pi + 1e-9, -0.3, 0.2]),  # heading next to the cut
        np.array([0.4, 1.5, 2.9]), np.array([-2.0, -1.5, -2.9]),                     # pitch 86 deg, large roll
        np.zeros(3),
    ]
    for e in cases:
        euler = implementation["euler_from_dcm"](dcm_euler_numeric(*e)).ravel()
        assert_close(euler, e, 1e-12, f"{implementation.label} euler_from_dcm(dcm(2) at {tuple(e)})")


# ---------------------------------------------------------------- quaternions: R(q) = C^T

w, x, y, z = sp.symbols("w x y z", real=True)


def rotation_by_conjugation():
    """R(q) from v_n = q v_b q*, SymPy's quaternion algebra, for any q (scaled by |q|^2)."""
    q = Quaternion(w, x, y, z)
    columns = []
    for e in sp.eye(3).columnspace():
        image = q * Quaternion(0, *e) * q.conjugate()
        columns.append(sp.Matrix([image.b, image.c, image.d]))
    return sp.Matrix.hstack(*columns)


def test_dcm_from_quaternion_model_is_transposed_conjugation_symbolically(casadi_kernels):
    (C,) = symbolic(casadi_kernels["sepahrs_dcm_from_quaternion"].function, sp.Matrix([w, x, y, z]))
    residual = (C.T - rotation_by_conjugation()).applyfunc(
        lambda e: sp.expand(sp.expand(e).subs(w**2, 1 - x**2 - y**2 - z**2)))
    assert residual == sp.zeros(3, 3), f"R(q) = C^T fails on |q| = 1:\n{residual}"


def test_dcm_from_quaternion_matches_scipy(implementation, gen):
    for _ in range(TRIALS):
        q = gen.quaternion()
        assert_close(implementation["dcm_from_quaternion"](q), dcm_of_quaternion(q), 1e-14,
                     f"{implementation.label} dcm_from_quaternion({q})")


def half_turn_quaternions():
    """Rotations by 180 deg and just below, about the axes and in between (Shepperd's branches)."""
    axes = [np.array(a, dtype=float) for a in ([1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 0], [0, 1, -1],
                                                 [1, -2, 3], [-3, 1, 1])]
    cases = []
    for axis in axes:
        axis = axis / np.linalg.norm(axis)
        for cos_half in (0.0, 1e-12, 1e-9, 1e-6, 1e-3, 0.3):
            cases.append(np.concatenate([[cos_half], np.sqrt(1 - cos_half**2) * axis]))
    return cases + [np.array([1.0, 0, 0, 0]), np.array([np.sqrt(1 - 1e-18), 1e-9, 0, 0])]


def assert_same_rotation_quaternion(q_out, q_in, label):
    """q_out is the w >= 0 representative of q_in (either sign allowed where w = 0)."""
    q_out = np.asarray(q_out, dtype=float).ravel()
    assert q_out[0] >= 0, f"{label}: w = {q_out[0]} < 0"
    expected = q_in if q_in[0] > 0 else -q_in
    if q_in[0] == 0:
        expected = min((q_in, -q_in), key=lambda e: np.max(np.abs(q_out - e)))
    assert_close(q_out, expected, 1e-14, label)


def test_quaternion_round_trips(implementation, gen):
    from_q, to_q = implementation["dcm_from_quaternion"], implementation["quaternion_from_dcm"]
    for q in [gen.quaternion() for _ in range(TRIALS)] + half_turn_quaternions():
        C = from_q(q)
        assert_same_rotation_quaternion(to_q(C), q, f"{implementation.label} q(C(q)) at q={q}")
        assert_close(from_q(to_q(C)), C, 1e-14, f"{implementation.label} C(q(C)) at q={q}")


def test_quaternion_from_dcm_matches_scipy(implementation, gen):
    for _ in range(TRIALS):
        C = gen.dcm()
        q = implementation["quaternion_from_dcm"](C).ravel()
        assert np.all(np.isfinite(q)), f"{implementation.label}: q = {q}"
        assert_close(dcm_of_quaternion(q), C, 1e-14, f"{implementation.label} R(quaternion_from_dcm(C)) = C^T")
        assert q[0] >= 0, f"{implementation.label}: w < 0"
        assert abs(np.linalg.norm(q) - 1) <= 4e-16, f"{implementation.label}: |q| = {np.linalg.norm(q)}"


# ---------------------------------------------------------------- (5) canonical transform C_0

alpha, beta, chi = sp.symbols("alpha beta chi", real=True)
ca_, sa, cb, sb, cc, sc = sp.cos(alpha), sp.sin(alpha), sp.cos(beta), sp.sin(beta), sp.cos(chi), sp.sin(chi)

# (5) as printed.
C1_PRINTED = sp.Matrix([[ca_ * cb, sa * cb, -sb], [-sa, ca_, 0], [ca_ * sb, sa * sb, cb]])
C0_PRINTED = sp.Matrix([
    [sa * sc + ca_ * cc * cb, -ca_ * sc + sa * cc * cb, -sb * cc],
    [-sa * cc + ca_ * sc * cb, ca_ * cc + sa * sc * cb, -sb * sc],
    [ca_ * sb, sa * sb, cb],
])
c0_numeric = sp.lambdify((alpha, beta, chi), C0_PRINTED, "numpy")
c1_numeric = sp.lambdify((alpha, beta), C1_PRINTED, "numpy")


def paper_angles(r, p):
    """(5): alpha = atan2(r_eta, r_xi), beta = 90 deg - atan(r_zeta / rho), chi = atan2(p_xi1, p_eta1)."""
    rho = np.hypot(r[0], r[1])
    a = np.arctan2(r[1], r[0])
    b = np.pi / 2 - np.arctan(r[2] / rho)
    p1 = c1_numeric(a, b) @ p
    return np.array([a, b, np.arctan2(p1[0], p1[1])])


def test_printed_c0_is_orthonormal_and_composed_of_c1_and_chi():
    Z_chi = sp.Matrix([[cc, -sc, 0], [sc, cc, 0], [0, 0, 1]])
    assert_symbolically_zero(Z_chi * C1_PRINTED - C0_PRINTED, "C_0 = R_zeta(chi) C_1")
    assert_symbolically_zero(C0_PRINTED * C0_PRINTED.T - sp.eye(3), "C_0 C_0^T = I")
    assert sp.simplify(C0_PRINTED.det()) == 1, "det C_0 = +1"


def test_printed_c0_puts_r_on_zeta_and_p_in_eta_zeta_plane():
    """(5) with the angles' sines and cosines written from the components (valid in every quadrant)."""
    r, p = vec("r"), vec("p")
    rho, norm = sp.sqrt(r[0]**2 + r[1]**2), sp.sqrt(r.dot(r))
    on_components = {sp.cos(alpha): r[0] / rho, sp.sin(alpha): r[1] / rho,
                     sp.cos(beta): r[2] / norm, sp.sin(beta): rho / norm}
    assert_symbolically_zero(C1_PRINTED.subs(on_components) * r - sp.Matrix([0, 0, norm]), "C_1 r = [0 0 |r|]")
    p1 = C1_PRINTED * p
    rho_p = sp.sqrt(p1[0]**2 + p1[1]**2)
    p0 = C0_PRINTED.subs({sp.cos(chi): p1[1] / rho_p, sp.sin(chi): p1[0] / rho_p}) * p
    assert sp.simplify(p0[0]) == 0, "p_0 has no xi_0 component"
    assert sp.simplify(p0[1] - rho_p) == 0, "p_eta0 = |p_1 horizontal| >= 0"


def assert_canonical(C0, r, p, label, tol=1e-13):
    assert np.all(np.isfinite(C0)), f"{label}: C_0 not finite\n{C0}"
    assert orthonormality_error(C0) <= tol, f"{label}: C_0 not orthonormal (err {orthonormality_error(C0):.1e})"
    assert_close(C0 @ r, [0, 0, np.linalg.norm(r)], tol, f"{label}: r_0 = [0 0 |r|]")
    p0 = C0 @ p
    assert abs(p0[0]) <= tol * np.linalg.norm(p), f"{label}: p_xi0 = {p0[0]}"
    assert p0[1] > 0, f"{label}: p_eta0 = {p0[1]} not positive"


def test_canonical_transform_matches_paper(implementation, gen):
    for _ in range(TRIALS):
        trial = gen.trial()
        r, p = trial["r"], trial["p"]
        C0, angles = implementation["canonical_transform"](r, p)
        expected_angles = paper_angles(r, p)
        assert_close(angles.ravel(), expected_angles, 1e-13, f"{implementation.label} angles (alpha, beta, chi)")
        assert_close(C0, c0_numeric(*expected_angles), 1e-13, f"{implementation.label} C_0 vs printed (5)")
        assert_canonical(C0, r, p, implementation.label)


@pytest.mark.parametrize("sign", [1.0, -1.0], ids=["+zeta", "-zeta"])
@pytest.mark.parametrize("offset", [0.0, 1e-13, 1e-11, 1e-7])
def test_canonical_transform_with_r_on_zeta(implementation, gen, sign, offset):
    """r on (or next to) +zeta or -zeta: alpha is undefined, C_0 must stay finite and orthonormal."""
    for _ in range(5):
        r = np.array([offset, -0.5 * offset, sign]) * gen.rng.uniform(0.5, 20)
        p = gen.vector_not_collinear(r)
        C0, angles = implementation["canonical_transform"](r, p)
        assert np.all(np.isfinite(angles)), f"{implementation.label}: angles {angles}"
        assert_canonical(C0, r, p, f"{implementation.label} r={r}", tol=1e-12)


# ---------------------------------------------------------------- (6)-(9) DCM from two vectors

def derived_columns():
    """(8), (9) re-derived: solve (6) r_b = D r_0 for column 3 and (7) p_b = D p_0 for column 2."""
    D = mat("d", 3, 3)
    r, p_eta0, p_zeta0 = sp.symbols("r p_eta0 p_zeta0", positive=True)
    r_b, p_b = vec("rb"), vec("pb")
    d3 = sp.solve(D * sp.Matrix([0, 0, r]) - r_b, list(D[:, 2]), dict=True)[0]
    d3_col = D[:, 2].subs(d3)
    d2 = sp.solve((D * sp.Matrix([0, p_eta0, p_zeta0]) - p_b).subs(d3), list(D[:, 1]), dict=True)[0]
    d2_col = D[:, 1].subs(d2)
    args = (r_b, p_b, r, p_eta0, p_zeta0)
    return d3_col, d2_col, numeric(args, d3_col), numeric(args, d2_col), r_b, p_b, r, p_eta0, p_zeta0


D3, D2, d3_numeric, d2_numeric, RB, PB, R_NORM, P_ETA0, P_ZETA0 = derived_columns()


def test_derived_columns_are_equations_8_and_9():
    assert_symbolically_zero(D3 - RB / R_NORM, "(8) d_i3 = r_i / r")
    assert_symbolically_zero(D2 - (PB - D3 * P_ZETA0) / P_ETA0, "(9) d_i2 = (p_i - d_i3 p_zeta0) / p_eta0")


def dcm_from_pair_reference(r_b, p_b, r_n, p_n):
    """C_{n->b} = D C_0 with D from the derived (8), (9) and c1 = c2 x c3."""
    C0 = c0_numeric(*paper_angles(r_n, p_n))
    p0 = C0 @ p_n
    d3 = np.asarray(d3_numeric(r_b, p_b, np.linalg.norm(r_n), p0[1], p0[2]), dtype=float).ravel()
    d2 = np.asarray(d2_numeric(r_b, p_b, np.linalg.norm(r_n), p0[1], p0[2]), dtype=float).ravel()
    return np.column_stack([np.cross(d2, d3), d2, d3]) @ C0


def test_dcm_from_vector_pair_is_equations_5_to_9(implementation, gen):
    for _ in range(TRIALS):
        trial = gen.trial()
        args = [trial[n] for n in ("r_b", "p_b", "r_n", "p_n")]
        assert_close(implementation["dcm_from_vector_pair"](*args), dcm_from_pair_reference(*args), 1e-12,
                     f"{implementation.label} dcm_from_vector_pair (noisy measurements)")
        r_n, p_n = trial["r_n"], trial["p_n"]
        C = implementation["dcm_from_vector_pair"](trial.C_true @ r_n, trial.C_true @ p_n, r_n, p_n)
        assert_close(C, trial.C_true, 1e-12, f"{implementation.label} dcm_from_vector_pair (exact measurements)")


def test_dcm_from_accel_mag_is_equations_8_and_9(implementation, gen):
    """Initial alignment: r = [0 0 |a|], p = [0 H Z] with H, Z from the sample, so C_0 = I, D = C."""
    for _ in range(TRIALS):
        trial = gen.trial()
        acc, mag = trial["acc"], trial["mag"]
        up = acc / np.linalg.norm(acc)
        Z = mag @ up
        H = np.linalg.norm(mag - Z * up)
        d3 = np.asarray(d3_numeric(acc, mag, np.linalg.norm(acc), H, Z), dtype=float).ravel()
        d2 = np.asarray(d2_numeric(acc, mag, np.linalg.norm(acc), H, Z), dtype=float).ravel()
        C, field = implementation["dcm_from_accel_mag"](acc, mag)
        assert_close(field.ravel(), [H, Z], 1e-12, f"{implementation.label} field [H, Z]")
        assert_close(C, np.column_stack([np.cross(d2, d3), d2, d3]), 1e-12, f"{implementation.label} C by (8), (9)")
        assert orthonormality_error(C) <= 1e-14, f"{implementation.label}: alignment not orthonormal"
        exact = trial.C_true
        C, _ = implementation["dcm_from_accel_mag"](trial.g * exact[:, 2], exact @ [0, trial.H, trial.Z])
        assert_close(C, exact, 1e-13, f"{implementation.label} alignment from perfect sensors")


def test_alignment_with_a_field_nearly_along_up_is_orthonormal(implementation):
    """(9) divides the field's horizontal part by H: with the field 8.7e-16 rad off up (the fuzzer's input
    behind tests/fuzz/crashes/dcm_not_orthonormal_after_init.bin) the plain formula left c2 . c3 = 0.147; the
    kernel re-orthonormalises keeping column 3."""
    up = np.array([float.fromhex(x) for x in ("0x1.279a745903322p-1", "0x1.279a745903317p-1", "0x1.279a74590331cp-1")])
    for angle in (1e-3, 2.4e-7, 2.6e-9, 8.7e-16):
        mag = np.full(3, 0.5) if angle == 8.7e-16 else np.array([1.0, 1.0, 1.0 + angle * np.sqrt(3)])
        C, _ = implementation["dcm_from_accel_mag"](up, mag)
        assert orthonormality_error(C) <= 1e-15 * 4, f"{implementation.label}: angle {angle}: {orthonormality_error(C)}"
        np.testing.assert_array_equal(np.asarray(C)[:, 2], up / np.linalg.norm(up))


# ---------------------------------------------------------------- (12)-(15) correction stages

C_HAT, K_A, K_M = mat("c", 3, 3), mat("ka", 3, 3), mat("km", 3, 3)
ACC, MAG = vec("a"), vec("m")
g_s, H_s, Z_s = sp.symbols("g H Z", positive=True)  # Z's sign does not matter to the algebra


def derived_stages():
    """(12)-(15): column 3 from a = g c3, columns 3 and 2 from m = H c2 + Z c3 (solved by SymPy)."""
    c2, c3 = vec("u"), vec("v")
    up_from_acc = c3.subs(sp.solve(g_s * c3 - ACC, list(c3), dict=True)[0])
    up_from_mag = c3.subs(sp.solve(H_s * c2 + Z_s * c3 - MAG, list(c3), dict=True)[0])
    north_from_mag = c2.subs(sp.solve(H_s * c2 + Z_s * c3 - MAG, list(c2), dict=True)[0])
    zero = sp.zeros(3, 1)
    dC_a = sp.Matrix.hstack(zero, zero, C_HAT[:, 2] - up_from_acc)                                   # (12)
    dC_m = sp.Matrix.hstack(zero, C_HAT[:, 1] - north_from_mag.subs(dict(zip(c3, C_HAT[:, 2]))),
                            C_HAT[:, 2] - up_from_mag.subs(dict(zip(c2, C_HAT[:, 1]))))                # (13)
    return C_HAT - K_A * dC_a, C_HAT - K_M * dC_m                                                    # (14), (15)


ACCEL_STAGE, MAG_STAGE = derived_stages()
accel_stage_numeric = numeric((C_HAT, ACC, K_A, g_s), ACCEL_STAGE)
mag_stage_numeric = numeric((C_HAT, MAG, K_M, H_s, Z_s), MAG_STAGE)


def test_derived_signals_are_equations_12_and_13():
    i3 = C_HAT[:, 2] - ACC / g_s
    m3 = C_HAT[:, 2] - (MAG / Z_s - (H_s / Z_s) * C_HAT[:, 1])
    m2 = C_HAT[:, 1] - (MAG / H_s - (Z_s / H_s) * C_HAT[:, 2])
    zero = sp.zeros(3, 1)
    assert_symbolically_zero(ACCEL_STAGE - (C_HAT - K_A * sp.Matrix.hstack(zero, zero, i3)), "(12), (14)")
    assert_symbolically_zero(MAG_STAGE - (C_HAT - K_M * sp.Matrix.hstack(zero, m2, m3)), "(13), (15)")


def test_accel_stage_model_is_equation_14_symbolically(casadi_kernels):
    (C_a,) = symbolic(casadi_kernels["sepahrs_accel_stage"].function, C_HAT, ACC, K_A, sp.Matrix([g_s]))
    assert_symbolically_zero(C_a - ACCEL_STAGE, "sepahrs_accel_stage vs (14)")


def test_correction_stages_match_derivation(implementation, gen):
    for _ in range(TRIALS):
        trial = gen.trial()
        C, acc, mag, K_a, K_m = (trial[n] for n in ("C_hat", "acc", "mag", "K_a", "K_m"))
        assert_close(implementation["accel_stage"](C, acc, K_a, trial.g),
                     accel_stage_numeric(C, acc, K_a, trial.g), 1e-13, f"{implementation.label} (14)")
        assert_close(implementation["mag_stage"](C, mag, K_m, trial.H, trial.Z),
                     mag_stage_numeric(C, mag, K_m, trial.H, trial.Z), 1e-13, f"{implementation.label} (15)")


# ---------------------------------------------------------------- (16)-(17) sensor errors

DA, DM = vec("da"), vec("dm")
EPS = sp.Symbol("epsilon", positive=True)  # scales both gains, to separate first from second order


def derived_error():
    """(16): the two stages at the true attitude with erroneous sensors; returns dC_cor(eps)."""
    C_true = mat("t", 3, 3)
    acc = g_s * C_true[:, 2] + DA
    mag = H_s * C_true[:, 1] + Z_s * C_true[:, 2] + DM
    subs_gain = {**{k: EPS * k for k in K_A}, **{k: EPS * k for k in K_M}}
    C_a = ACCEL_STAGE.subs({**dict(zip(C_HAT, C_true)), **dict(zip(ACC, acc))})
    C_m = MAG_STAGE.subs(dict(zip(MAG, mag)), simultaneous=True).subs(dict(zip(C_HAT, C_a)), simultaneous=True)
    return (C_m - C_true).subs(subs_gain, simultaneous=True).applyfunc(sp.expand)


DC_COR = derived_error()
zero3 = sp.zeros(3, 1)
PRINTED_17 = (K_A * sp.Matrix.hstack(zero3, zero3, DA / g_s)
              + K_M * sp.Matrix.hstack(zero3, DM / H_s, DM / Z_s))
first_order_numeric = numeric((K_A, K_M, DA, DM, g_s, H_s, Z_s), PRINTED_17)


def test_equation_17_is_the_first_order_part_of_the_exact_error():
    first_order = DC_COR.applyfunc(lambda e: e.coeff(EPS, 1))
    assert_symbolically_zero(first_order - PRINTED_17, "(17) vs first-order part of (16)")
    assert DC_COR.applyfunc(lambda e: e.coeff(EPS, 0)) == sp.zeros(3, 3), "no error without sensor errors"
    second = DC_COR.applyfunc(lambda e: e.coeff(EPS, 2))
    cross = -K_M * K_A * DA / g_s  # the cross-coupling the paper names
    assert_symbolically_zero(second - sp.Matrix.hstack(zero3, (Z_s / H_s) * cross, cross), "second-order part")
    assert all(sp.degree(e, EPS) <= 2 for e in DC_COR if e != 0), "error is at most quadratic in the gains"


def test_first_order_error_model_is_equation_17_symbolically(casadi_kernels):
    (dC,) = symbolic(casadi_kernels["sepahrs_corrected_dcm_error_first_order"].function, K_A, K_M, DA, DM,
                     sp.Matrix([g_s]), sp.Matrix([H_s]), sp.Matrix([Z_s]))
    assert_symbolically_zero(dC - PRINTED_17, "sepahrs_corrected_dcm_error_first_order vs (17)")


def test_first_order_error_kernel_matches_17_and_is_linear(implementation, gen):
    f = implementation["corrected_dcm_error_first_order"]
    for _ in range(TRIALS):
        t = gen.trial()
        K_a, K_m = t["K_a"], t["K_m"]
        da1, dm1, da2, dm2 = t["acc_error"], t["mag_error"], gen.rng.normal(size=3), gen.rng.normal(size=3)
        assert_close(f(K_a, K_m, da1, dm1, t.g, t.H, t.Z), first_order_numeric(K_a, K_m, da1, dm1, t.g, t.H, t.Z),
                     1e-13, f"{implementation.label} (17)")
        combined = f(K_a, K_m, 2 * da1 - 3 * da2, 2 * dm1 - 3 * dm2, t.g, t.H, t.Z)
        parts = 2 * f(K_a, K_m, da1, dm1, t.g, t.H, t.Z) - 3 * f(K_a, K_m, da2, dm2, t.g, t.H, t.Z)
        assert_close(combined, parts, 1e-13, f"{implementation.label} (17) linear in the errors")
        assert np.all(f(K_a, K_m, np.zeros(3), np.zeros(3), t.g, t.H, t.Z) == 0), "no error, no correction error"


def exact_jacobians():
    """d c2/d a, d c3/d a, d c2/d m, d c3/d m of (14)-(15) at any C_hat, by SymPy."""
    C_m = MAG_STAGE.subs(dict(zip(C_HAT, ACCEL_STAGE)), simultaneous=True)
    return [C_m[:, col].jacobian(v) for v in (ACC, MAG) for col in (1, 2)]


EXACT_JACOBIANS = exact_jacobians()


def test_two_stage_jacobians_closed_form_symbolically(casadi_kernels):
    for J in EXACT_JACOBIANS:
        assert J.free_symbols.isdisjoint(C_HAT.free_symbols), "two-stage Jacobians depend on the attitude"
    closed = symbolic(casadi_kernels["sepahrs_two_stage_error_jacobians_closed_form"].function, K_A, K_M,
                      sp.Matrix([g_s]), sp.Matrix([H_s]), sp.Matrix([Z_s]))
    names = ["c2_per_acc", "c3_per_acc", "c2_per_mag", "c3_per_mag"]
    for name, got, J in zip(names, closed, EXACT_JACOBIANS):
        assert_symbolically_zero(got - J, f"closed form {name} vs SymPy Jacobian of (14)-(15)")


def test_two_stage_jacobian_kernels_match_sympy(implementation, gen):
    jac = numeric((K_A, K_M, g_s, H_s, Z_s), EXACT_JACOBIANS)
    names = ["c2_per_acc", "c3_per_acc", "c2_per_mag", "c3_per_mag"]
    for _ in range(TRIALS):
        t = gen.trial()
        expected = jac(t["K_a"], t["K_m"], t.g, t.H, t.Z)
        ad = implementation["two_stage_error_jacobians"](t["C_hat"], t["acc"], t["mag"], t["K_a"], t["K_m"],
                                                          t.g, t.H, t.Z)
        closed = implementation["two_stage_error_jacobians_closed_form"](t["K_a"], t["K_m"], t.g, t.H, t.Z)
        for name, a, c, e in zip(names, ad, closed, expected):
            assert_close(a, e, 1e-12, f"{implementation.label} AD {name}")
            assert_close(c, e, 1e-12, f"{implementation.label} closed form {name}")


# ---------------------------------------------------------------- method 2 as a turn about up

def pulled_column_2(K):
    """Method 2's first step at C = I, from the paper: column 2 pulled toward m_perp / H by K (m_perp: the field
    without its part along c3 = e3)."""
    e2 = sp.eye(3)[:, 1]
    return e2 - K * (e2 - sp.Matrix([MAG[0], MAG[1], 0]) / H_s)


def method_2_column_2(pulled):
    """Method 2's second step: re-orthonormalised with column 3 kept (c1 = unit(c2 x c3), c2 = c3 x c1)."""
    e3 = sp.eye(3)[:, 2]
    c1 = pulled.cross(e3) / sp.sqrt(pulled[0] ** 2 + pulled[1] ** 2)
    return e3.cross(c1)


def turned_column_2(pulled):
    """Column 2 of C = I turned about up by the turn [w, z] derive/schemes.py's orthogonal_mag_turn gives: s e1 + c e2
    with c = w^2 - z^2, s = 2 w z, [w, z] = [r + B, A] / |[r + B, A]| for the pulled column's horizontal parts A, B."""
    A, B = pulled[0], pulled[1]
    w, z = sp.sqrt(A ** 2 + B ** 2) + B, A
    norm_sq = w ** 2 + z ** 2
    return sp.Matrix([2 * w * z / norm_sq, (w ** 2 - z ** 2) / norm_sq, 0])


@pytest.mark.parametrize("gain", ["scalar", "matrix"])
def test_method_2_is_a_turn_about_up_symbolically(gain):
    """The paper's method 2 is a turn about up: at C = I (any orthonormal C is this one in its own axes, every
    quantity being a dot product with C's columns) its corrected column 2 is the turned column 2 of the turn
    [w, z], for a gain k I or any gain matrix K_m, exactly; column 3 is kept by both."""
    pulled = pulled_column_2(sp.Symbol("k", positive=True) * sp.eye(3) if gain == "scalar" else K_M)
    length_sq = pulled[0] ** 2 + pulled[1] ** 2
    r = sp.Symbol("r", positive=True)  # |[A, B]| > 0: the pulled column has a horizontal part
    difference = (method_2_column_2(pulled) - turned_column_2(pulled)).subs(sp.sqrt(length_sq), r)
    assert_symbolically_zero(difference.applyfunc(lambda e: sp.together(e).subs(r ** 2, length_sq)),
                             f"method 2 against the turn ({gain} gain)")


def test_method_2_turn_kernel_is_the_papers_correction(implementation, gen):
    """The generated orthogonal_mag_turn applied to C (C Rz^T, frames.dcm_turned_by's form) is the paper's fused
    orthogonal update with no rotation and no accelerometer gain: method 2 alone, to rounding."""
    zero = np.zeros(3)
    for _ in range(TRIALS):
        t = gen.trial()
        C, mag, K_m = gen.dcm(), t["mag"], t["K_m"]
        mag = C @ np.array([0.0, t.H, t.Z]) + gen.rng.normal(0.0, 0.3 * t.H, 3)  # a disturbed field
        w, z = np.ravel(implementation["orthogonal_mag_turn"](C, mag, K_m, t.H))
        c, s = w * w - z * z, 2 * w * z
        turned = np.column_stack([c * C[:, 0] - s * C[:, 1], s * C[:, 0] + c * C[:, 1], C[:, 2]])
        paper = implementation["update_dcm_orthogonal"](C, zero, t["acc"], mag, 0.01, np.zeros((3, 3)), K_m, t.g,
                                                        t.H, t.Z)
        assert_close(turned, paper, 1e-12, f"{implementation.label} method 2 as a turn")
