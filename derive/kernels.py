"""The flat list of what `sepahrs generate` emits: named CasADi Functions.

Every kernel has named inputs and outputs; the generated C and Python keep
those names and this order. Matrices are 3x3, stored column-major as CasADi
does (C[:, j] is contiguous).
"""
import casadi as ca

from . import canonical, errors, extended, frames, kinematics, numerics, position_sensors, schemes

PREFIX = "sepahrs_"

# Input shapes by name: one convention for every kernel.
SHAPES = {
    "C": (3, 3), "C_hat": (3, 3), "q": (4, 1), "q_hat": (4, 1),
    "gyr": (3, 1), "acc": (3, 1), "mag": (3, 1), "dt": (1, 1),
    "K_a": (3, 3), "K_m": (3, 3), "g": (1, 1), "H": (1, 1), "Z": (1, 1),
    "euler": (3, 1), "r": (3, 1), "p": (3, 1), "r_b": (3, 1), "p_b": (3, 1),
    "r_n": (3, 1), "p_n": (3, 1), "acc_error": (3, 1), "mag_error": (3, 1),
    "bias": (3, 1), "acc_valid": (1, 1), "mag_valid": (1, 1), "tau": (1, 1), "angle": (1, 1),
    "sample_memory": (sum(n for _, n in extended.SAMPLE_MEMORY_LAYOUT), 1),
    "monitor": (sum(n for _, n in extended.MONITOR_LAYOUT), 1),
    "tuning": (sum(n for _, n in extended.TUNING_LAYOUT), 1),
}

UPDATE_INPUTS = ["gyr", "acc", "mag", "dt", "K_a", "K_m", "g", "H", "Z"]
UPDATE_6D_INPUTS = ["gyr", "acc", "dt", "K_a", "g"]
CORRECTION_INPUTS = ["acc", "mag", "K_a", "K_m", "g", "H", "Z"]
SENSITIVITY_OUTPUTS = ["up_per_acc", "up_per_mag", "heading_per_acc", "heading_per_mag"]


def _kernel(name, input_names, output_names, build):
    """A named Function: `build(**symbols)` returns the outputs in order."""
    symbols = {n: ca.SX.sym(n, *SHAPES[n]) for n in input_names}
    outputs = build(*(symbols[n] for n in input_names))
    if not isinstance(outputs, (tuple, list)):
        outputs = [outputs]
    # Dense outputs (every entry written, structural zeros included), common subexpressions shared.
    outputs = ca.cse([ca.densify(o) for o in outputs])
    return ca.Function(PREFIX + name, [symbols[n] for n in input_names], outputs, input_names, output_names)


def _euler_to_dcm(euler):
    return frames.dcm_from_euler(euler[0], euler[1], euler[2])


def frame_kernels():
    return [
        _kernel("dcm_from_euler", ["euler"], ["C"], _euler_to_dcm),
        _kernel("euler_from_dcm", ["C"], ["euler"], frames.euler_from_dcm),
        _kernel("dcm_from_quaternion", ["q"], ["C"], frames.dcm_from_quaternion),
        _kernel("quaternion_from_dcm", ["C"], ["q"], frames.quaternion_from_dcm),
    ]


def kinematics_kernels():
    return [
        _kernel("dcm_step_first_order", ["C", "gyr", "dt"], ["C_next"], kinematics.dcm_step_first_order),
        _kernel("dcm_step_exact", ["C", "gyr", "dt"], ["C_next"], kinematics.dcm_step_exact),
        _kernel("quaternion_step_exact", ["q", "gyr", "dt"], ["q_next"], kinematics.quaternion_step_exact),
    ]


def position_sensor_kernels():
    return [
        _kernel("canonical_transform", ["r", "p"], ["C_0", "angles"],
                lambda r, p: (canonical.canonical_transform(r, p), canonical.canonical_angles(r, p))),
        _kernel("dcm_from_vector_pair", ["r_b", "p_b", "r_n", "p_n"], ["C"], position_sensors.dcm_from_vector_pair),
        _kernel("dcm_from_accel_mag", ["acc", "mag"], ["C", "field"],
                lambda acc, mag: (position_sensors.dcm_from_accel_mag(acc, mag),
                                  position_sensors.field_reference_from_sample(acc, mag))),
    ]


def correction_kernels():
    from .correction import accel_stage, mag_stage

    return [
        _kernel("accel_stage", ["C_hat", "acc", "K_a", "g"], ["C_a"], accel_stage),
        _kernel("mag_stage", ["C_hat", "mag", "K_m", "H", "Z"], ["C_m"], mag_stage),
        _kernel("corrected_dcm_error_first_order", ["K_a", "K_m", "acc_error", "mag_error", "g", "H", "Z"],
                ["dC_cor"], errors.corrected_dcm_error_first_order),
        _kernel("two_stage_error_jacobians", ["C_hat"] + CORRECTION_INPUTS,
                ["c2_per_acc", "c3_per_acc", "c2_per_mag", "c3_per_mag"], errors.two_stage_error_jacobians),
        _kernel("two_stage_error_jacobians_closed_form", ["K_a", "K_m", "g", "H", "Z"],
                ["c2_per_acc", "c3_per_acc", "c2_per_mag", "c3_per_mag"],
                errors.two_stage_error_jacobians_closed_form),
        _kernel("dcm_up_per_mag_closed_form", ["C", "K_m", "Z"], ["up_per_mag"], errors.dcm_up_per_mag_closed_form),
        _kernel("quaternion_up_per_mag_closed_form", ["q", "K_m", "H", "Z"], ["up_per_mag"],
                errors.quaternion_up_per_mag_closed_form),
    ]


def _dcm_update(correction):
    return lambda C, gyr, acc, mag, dt, K_a, K_m, g, H, Z: correction(
        kinematics.dcm_step_series(C, gyr, dt), acc, mag, K_a, K_m, g, H, Z)


def _quaternion_update(correction):
    return lambda q, gyr, acc, mag, dt, K_a, K_m, g, H, Z: correction(
        kinematics.quaternion_step_series(q, gyr, dt), acc, mag, K_a, K_m, g, H, Z)


def update_kernels():
    """Fused per-sample updates: predict, correct, re-orthonormalise. The prediction is the
    exact step with its trigonometry as series (no library call for the DCM): step angles
    |gyr| dt up to SERIES_MAX_ANGLE = 1 rad."""
    dcm = [_kernel(f"update_dcm_{s}", ["C"] + UPDATE_INPUTS, ["C_next"], _dcm_update(schemes.DCM_CORRECTIONS[s]))
           for s in schemes.DCM_SCHEMES]
    quaternion = [_kernel(f"update_quaternion_{s}", ["q"] + UPDATE_INPUTS, ["q_next"],
                          _quaternion_update(schemes.QUATERNION_CORRECTIONS[s]))
                  for s in schemes.QUATERNION_SCHEMES]
    return dcm + quaternion + [
        _kernel("update_dcm_6d", ["C"] + UPDATE_6D_INPUTS, ["C_next"],
                lambda C, gyr, acc, dt, K_a, g: schemes.dcm_corrected_6d(kinematics.dcm_step_series(C, gyr, dt), acc, K_a, g)),
        _kernel("update_quaternion_6d", ["q"] + UPDATE_6D_INPUTS, ["q_next"],
                lambda q, gyr, acc, dt, K_a, g: schemes.quaternion_corrected_6d(
                    kinematics.quaternion_step_series(q, gyr, dt), acc, K_a, g)),
        _kernel("predict_dcm", ["C", "gyr", "dt"], ["C_next"],
                lambda C, gyr, dt: frames.orthonormalized_keeping_up(kinematics.dcm_step_series(C, gyr, dt), C)),
        _kernel("predict_quaternion", ["q", "gyr", "dt"], ["q_next"],
                lambda q, gyr, dt: schemes.normalized_quaternion(kinematics.quaternion_step_series(q, gyr, dt))),
    ]


def filter_kernels():
    """The full estimator (beyond the paper: bias, rest, gating, field monitor), multi-rate:
    filter_predict_<form> on every sample (its _carrying_mag variant on a sample without a
    magnetometer, carrying the latest one), filter_correct_<form>_<scheme> once per
    correction interval."""
    helpers = [_kernel("accel_lowpass_coefficients", ["tau", "dt"], ["coefficients"],
                       extended.accel_lowpass_coefficients),
               _kernel("sine", ["angle"], ["sine"], numerics.sine)]
    predict_inputs = ["bias", "sample_memory", "gyr", "acc", "acc_valid", "dt", "tuning"]
    correct_inputs = ["bias", "monitor", "mag", "mag_valid", "dt", "tuning"]
    forms = {"dcm": "C", "quaternion": "q"}
    predict = []
    for form, attitude in forms.items():
        predict.append(_kernel(f"filter_predict_{form}", [attitude] + predict_inputs,
                               [attitude + "_next", "sample_memory_next"],
                               lambda *args, form=form: extended.predicted(form, *args)))
        predict.append(_kernel(f"filter_predict_{form}_carrying_mag", [attitude] + predict_inputs + ["mag"],
                               [attitude + "_next", "sample_memory_next", "mag_next"],
                               lambda *args, form=form: extended.predicted(form, *args)))
    schemes_of = {"dcm": schemes.DCM_SCHEMES, "quaternion": schemes.QUATERNION_SCHEMES}
    correct = [_kernel(f"filter_correct_{form}_{scheme}", [forms[form] + "_hat"] + correct_inputs,
                       [forms[form] + "_next", "bias_next", "monitor_next", "flags"],
                       lambda *args, form=form, scheme=scheme: extended.corrected(form, scheme, *args))
               for form in forms for scheme in schemes_of[form]]
    return helpers + predict + correct


def sensitivity_kernels():
    """(17) as numbers: Jacobians of one correction step of each scheme."""
    dcm = [_kernel(f"sensitivity_dcm_{s}", ["C_hat"] + CORRECTION_INPUTS, SENSITIVITY_OUTPUTS,
                   lambda C_hat, acc, mag, K_a, K_m, g, H, Z, s=s: errors.dcm_step_sensitivities(
                       schemes.DCM_CORRECTIONS[s], C_hat, acc, mag, K_a, K_m, g, H, Z))
           for s in schemes.DCM_SCHEMES]
    quaternion = [_kernel(f"sensitivity_quaternion_{s}", ["q_hat"] + CORRECTION_INPUTS, SENSITIVITY_OUTPUTS,
                          lambda q_hat, acc, mag, K_a, K_m, g, H, Z, s=s: errors.quaternion_step_sensitivities(
                              schemes.QUATERNION_CORRECTIONS[s], q_hat, acc, mag, K_a, K_m, g, H, Z))
                  for s in schemes.QUATERNION_SCHEMES]
    return dcm + quaternion


def layouts():
    """{name: [(part, offset, size)]}: the vector layouts the filter kernels use,
    emitted as constants into the generated C header and Python module."""
    def offsets(layout):
        rows, start = [], 0
        for part, size in layout:
            rows.append((part, start, size))
            start += size
        return rows
    return {"sample_memory": offsets(extended.SAMPLE_MEMORY_LAYOUT), "monitor": offsets(extended.MONITOR_LAYOUT),
            "tuning": offsets(extended.TUNING_LAYOUT),
            "flags": offsets((name, 1) for name in extended.FLAG_NAMES)}


def all_kernels():
    """Everything `sepahrs generate` emits, in a stable order."""
    return (frame_kernels() + kinematics_kernels() + position_sensor_kernels() + correction_kernels()
            + update_kernels() + filter_kernels() + sensitivity_kernels())
