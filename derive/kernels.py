"""The flat list of what `sepahrs generate` emits: named, typed kernels in three groups.

- `filter`: what the estimator (and a firmware) runs: the filter's kernels over whole layouts
  (derive/estimator.py), its tunings and the attitude conversions of the getters;
- `paper`: the paper's equations as functions: frames (2), kinematics (3), the position-sensor
  estimates (5)-(9), the stages (14), (15) and the fused per-sample updates of each scheme;
- `analysis`: the error propagation (16)-(17): closed forms and the Jacobians by AD.

Every input and output has a name. An input is a layout (derive/estimator.py LAYOUTS; C: a
pointer to its struct), the parameters (`params`: the kernel reads those it uses from
`sepahrs_params`), or a plain array by SHAPES. Matrices are 3x3, column-major as in CasADi.
"""
from dataclasses import dataclass
from functools import cached_property

import casadi as ca

from . import canonical, errors, estimator, frames, kinematics, position_sensors, schemes, smoother
from .correction import accel_stage, mag_stage
from .parameters import ParameterSymbols

PREFIX = "sepahrs_"
GROUPS = ("filter", "paper", "analysis")
PARAMS = "params"
LAYOUTS = {layout.name: layout for layout in estimator.LAYOUTS}

# Plain inputs and outputs by name: one convention for every kernel.
SHAPES = {
    "C": (3, 3), "C_hat": (3, 3), "C_next": (3, 3), "q": (4, 1), "q_hat": (4, 1), "q_next": (4, 1),
    "gyr": (3, 1), "acc": (3, 1), "mag": (3, 1), "dt": (1, 1),
    "K_a": (3, 3), "K_m": (3, 3), "g": (1, 1), "H": (1, 1), "Z": (1, 1),
    "euler": (3, 1), "rpy": (3, 1), "q_frame": (4, 1), "C_frame": (3, 3), "r": (3, 1), "p": (3, 1), "r_b": (3, 1), "p_b": (3, 1),
    "r_n": (3, 1), "p_n": (3, 1), "acc_error": (3, 1), "mag_error": (3, 1),
    "interval": (1, 1), "hard_iron": (3, 1), "W": (3, 3), "uncertainty": (1, 1), "converged": (1, 1), "C_0": (3, 3), "angles": (3, 1), "field": (2, 1), "C_a": (3, 3), "C_m": (3, 3), "dC_cor": (3, 3),
    "up_per_acc": (3, 3), "up_per_mag": (3, 3), "heading_per_acc": (1, 3), "heading_per_mag": (1, 3),
    "c2_per_acc": (3, 3), "c3_per_acc": (3, 3), "c2_per_mag": (3, 3), "c3_per_mag": (3, 3),
    "bias": (3, 1), "bias_forward": (3, 1), "bias_backward": (3, 1), "covariance_forward": (6, 1),
    "covariance_backward": (6, 1), "acc_strapdown": (3, 1), "y": (3, 1), "v": (3, 1), "y_next": (3, 1),
    "v_next": (3, 1), "weight": (1, 1), "correction": (4, 1), "correction_next": (4, 1), "q_6d": (4, 1),
    "q_forward": (4, 1), "q_9d": (4, 1), "turn": (2, 1),
}


def layout_of(name):
    """The layout an input or output name stands for (`motion_next` is a motion), or None."""
    return LAYOUTS.get(name[:-len("_next")] if name.endswith("_next") else name)


@dataclass
class Kernel:
    """One generated function: `build(*inputs)` returns the outputs in order; the input `params` is a
    ParameterSymbols, whose used parameters become the CasADi function's leading inputs."""
    name: str
    inputs: tuple
    outputs: tuple
    build: object
    doc: str
    group: str

    @property
    def full_name(self):
        return PREFIX + self.name

    @cached_property
    def function(self):
        """The CasADi Function: parameter inputs (by parameter name) first, then the other inputs in order."""
        p = ParameterSymbols()
        symbols = {name: p if name == PARAMS else ca.SX.sym(name, *self.shape(name)) for name in self.inputs}
        results = self.build(*(symbols[name] for name in self.inputs))
        results = list(results) if isinstance(results, (tuple, list)) else [results]
        assert len(results) == len(self.outputs), f"{self.name}: {len(results)} results for {self.outputs}"
        for name, result in zip(self.outputs, results):
            assert ca.SX(result).shape == self.shape(name), f"{self.name}.{name}: {ca.SX(result).shape}"
        # Dense outputs (every entry written, structural zeros included), common subexpressions shared.
        results = ca.cse([ca.densify(ca.SX(r)) for r in results])
        plain = [name for name in self.inputs if name != PARAMS]
        return ca.Function(self.full_name, p.symbols() + [symbols[n] for n in plain], results,
                           p.used() + plain, list(self.outputs))

    @cached_property
    def parameters(self):
        """The parameters (and precision constants) the kernel reads: its leading inputs, by name."""
        n = self.function.n_in() - sum(name != PARAMS for name in self.inputs)
        return [self.function.name_in(i) for i in range(n)]

    @staticmethod
    def shape(name):
        layout = layout_of(name)
        return (layout.size, 1) if layout is not None else SHAPES[name]


def _euler_to_dcm(euler):
    return frames.dcm_from_euler(euler[0], euler[1], euler[2])


def frame_kernels():
    """The attitude conversions: the getters' (filter group)."""
    return [
        Kernel("dcm_from_euler", ("euler",), ("C",), _euler_to_dcm, "(2) the DCM of [heading, pitch, roll] (rad)",
               "filter"),
        Kernel("euler_from_dcm", ("C",), ("euler",), frames.euler_from_dcm, "(2) inverted: [heading, pitch, roll] "
               "(rad), heading in (-pi, pi]", "filter"),
        Kernel("dcm_from_quaternion", ("q",), ("C",), frames.dcm_from_quaternion, "C = R(q)^T", "filter"),
        Kernel("dcm_turned_by", ("q", "turn"), ("C",), lambda q, turn: frames.dcm_turned_by(turn, q),
               "C = R(q)^T Rz^T, the DCM of [w 0 0 z] (x) q for the turn [w, z] about up, column 3 R(q)^T's exactly "
               "(the heading-offset form's 9D DCM from its 6D quaternion)", "filter"),
        Kernel("quaternion_from_dcm", ("C",), ("q",), frames.quaternion_from_dcm, "the unit quaternion of R = C^T, "
               "w >= 0", "filter"),
        Kernel("euler_zyx_from_quaternion", ("q",), ("rpy",), frames.euler_zyx_from_quaternion,
               "[roll, pitch, yaw] (rad), aerospace ZYX, of a quaternion body -> frame", "filter"),
    ] + [kernel for frame in frames.FRAME_QUATERNIONS for kernel in (
        Kernel(f"quaternion_in_{frame}", ("q",), ("q_frame",), lambda q, frame=frame: frames.quaternion_in_frame(q, frame),
               f"a quaternion body -> ENU as body -> {frame.upper()}", "filter"),
        Kernel(f"dcm_in_{frame}", ("C",), ("C_frame",), lambda C, frame=frame: frames.dcm_in_frame(C, frame),
               f"C_{{ENU->b}} as C_{{{frame.upper()}->b}}", "filter"))]


# The filter kernels of one attitude form and scheme by role (the runtimes pick them once, at init).
FILTER_ROLES = {"reset": "filter_reset_{form}", "start": "filter_start_{form}", "predict": "filter_predict_{form}",
                "align_heading": "filter_align_heading_{form}", "correct": "filter_correct_{form}_{scheme}",
                "calibrate": "filter_calibrate_{form}", "correct_heading": "filter_mag_channel_{form}_{scheme}"}


def has_role(role, form):
    """True if the form has a kernel for the role: the magnetometer channel's own kernel only in the forms that
    run it at a rate of its own (estimator.OWN_HEADING_KERNEL)."""
    return role != "correct_heading" or form in estimator.OWN_HEADING_KERNEL


def filter_combinations():
    """[(form, scheme)] of every filter built."""
    return [(form, scheme) for form in estimator.FORMS for scheme in schemes.SCHEMES_OF_FORM[form]]


def filter_kernels():
    """The estimator, multi-rate (derive/estimator.py): per form, reset, start, predict, the heading alignment,
    and per scheme the corrections."""
    kernels = [
        Kernel("filter_sample_tuning", (PARAMS, "dt"), ("sample_tuning",), estimator.sample_tuning,
               "the prediction's tuning for samples of dt", "filter"),
        Kernel("filter_correction_tuning", (PARAMS, "interval"), ("correction_tuning",), estimator.correction_tuning,
               "the corrections' tuning for a correction interval", "filter"),
        Kernel("filter_bias_updated", (PARAMS, "correction_tuning", "memory"), ("memory_next", "outcome"),
               estimator.bias_updated, "the gyro bias's Kalman update on the last correction's measurement", "filter"),
        Kernel("filter_interval_restarted", ("motion",), ("motion_next",), estimator.interval_restarted,
               "the motion state with an empty correction interval", "filter"),
        Kernel("filter_mag_calibration", (PARAMS, "memory"), ("hard_iron", "W", "uncertainty", "converged"),
               estimator.mag_calibration_report, "the magnetometer calibration in use (calibrated field W (m - h)), "
               "its estimate's largest coefficient std and whether that is converged", "filter"),
    ]
    state = ("motion", "memory")
    for form in estimator.FORMS:
        kernels += [
            Kernel(f"filter_reset_{form}", (PARAMS,), state, lambda p, form=form: estimator.reset(form, p),
                   "the state before the first sample", "filter"),
            Kernel(f"filter_start_{form}", (PARAMS, "sample") + state, ("motion_next", "memory_next", "outcome"),
                   lambda p, s, m, r, form=form: estimator.started(form, p, s, m, r),
                   "the attitude (re)started at a sample, keeping what the filter learned", "filter"),
            Kernel(f"filter_predict_{form}", (PARAMS, "sample_tuning", "sample") + state, ("motion_next", "outcome"),
                   lambda p, t, s, m, r, form=form: estimator.predicted(form, p, t, s, m, r),
                   "one sample's prediction", "filter"),
            Kernel(f"filter_calibrate_{form}", (PARAMS, "correction_tuning") + state, ("memory_next", "outcome"),
                   lambda p, t, m, r, form=form: estimator.mag_calibrated(form, p, t, m, r),
                   "the online magnetometer calibration's step on an interval", "filter"),
            Kernel(f"filter_align_heading_{form}", (PARAMS, "sample") + state, ("motion_next", "memory_next", "outcome"),
                   lambda p, s, m, r, form=form: estimator.heading_aligned(form, p, s, m, r),
                   "the heading aligned about the estimated up", "filter"),
        ]
        kernels += [Kernel(f"filter_correct_{form}_{scheme}", (PARAMS, "correction_tuning") + state,
                           ("motion_next", "memory_next", "outcome"),
                           lambda p, t, m, r, form=form, scheme=scheme: estimator.corrected(form, scheme, p, t, m, r),
                           f"the corrections of an interval, scheme {scheme}", "filter")
                    for scheme in schemes.SCHEMES_OF_FORM[form]]
        kernels += [Kernel(f"filter_mag_channel_{form}_{scheme}", (PARAMS, "correction_tuning") + state,
                           ("motion_next", "memory_next", "outcome"),
                           lambda p, t, m, r, form=form, scheme=scheme: estimator.heading_corrected(form, scheme, p, t,
                                                                                                   m, r),
                           f"the magnetometer channel, scheme {scheme}, every heading_update_period", "filter")
                    for scheme in schemes.SCHEMES_OF_FORM[form] if has_role("correct_heading", form)]
    return kernels


def smoother_kernels():
    """The offline smoother's steps (derive/smoother.py): the runtimes run the passes and loop over the samples."""
    return [
        Kernel("smoother_fused_bias", ("bias_forward", "covariance_forward", "bias_backward", "covariance_backward"),
               ("bias",), smoother.fused_bias, "the gyro bias of both passes, weighted by their information",
               "filter"),
        Kernel("smoother_strapdown_step", ("q", "gyr", "bias", "dt"), ("q_next",), smoother.strapdown_step,
               "q (x) Exp((gyr - bias) dt), normalised", "filter"),
        Kernel("smoother_acc_in_strapdown_frame", (PARAMS, "q", "acc"), ("acc_strapdown", "weight"),
               smoother.acc_in_strapdown_frame, "R(q) acc and 1, or 0 and 0 for an invalid accelerometer", "filter"),
        Kernel("smoother_lowpass_step", (PARAMS, "dt", "y", "v", "acc_strapdown", "weight"), ("y_next", "v_next"),
               smoother.lowpass_stepped, "the accelerometer low-pass's step in the strapdown frame", "filter"),
        Kernel("smoother_tilt_corrected", ("correction", "q", "y"), ("correction_next", "q_6d"),
               smoother.tilt_corrected, "the accumulated tilt correction and the 6D attitude", "filter"),
        Kernel("smoother_heading_kept", ("q_forward", "q_6d"), ("q_9d",), smoother.heading_kept,
               "the 6D attitude turned about up onto the forward pass's heading", "filter"),
    ]


def paper_kernels():
    """The paper's equations as functions, and its filter as one fused update per scheme (predict with the
    exact step, correct, re-orthonormalise; step angles |gyr| dt up to SERIES_MAX_ANGLE = 1 rad)."""
    update_inputs = ("gyr", "acc", "mag", "dt", "K_a", "K_m", "g", "H", "Z")
    kernels = [
        Kernel("dcm_step_first_order", ("C", "gyr", "dt"), ("C_next",), kinematics.dcm_step_first_order,
               "the paper's step (I + Omega_b dt) C; not orthonormal", "paper"),
        Kernel("dcm_step_exact", ("C", "gyr", "dt"), ("C_next",), kinematics.dcm_step_exact,
               "(3) integrated exactly for a constant rate", "paper"),
        Kernel("quaternion_step_exact", ("q", "gyr", "dt"), ("q_next",), kinematics.quaternion_step_exact,
               "(3) for the quaternion, exactly", "paper"),
        Kernel("canonical_transform", ("r", "p"), ("C_0", "angles"),
               lambda r, p: (canonical.canonical_transform(r, p), canonical.canonical_angles(r, p)),
               "(5) the canonical transform of a pair of reference vectors and its angles", "paper"),
        Kernel("dcm_from_vector_pair", ("r_b", "p_b", "r_n", "p_n"), ("C",), position_sensors.dcm_from_vector_pair,
               "(5)-(9) the DCM from two vectors measured and known", "paper"),
        Kernel("dcm_from_accel_mag", ("acc", "mag"), ("C", "field"),
               lambda acc, mag: (position_sensors.dcm_from_accel_mag(acc, mag),
                                 position_sensors.field_reference_from_sample(acc, mag)),
               "(8)-(9) the initial alignment and the field [H, Z] it measures", "paper"),
        Kernel("accel_stage", ("C_hat", "acc", "K_a", "g"), ("C_a",), accel_stage, "(14)", "paper"),
        Kernel("mag_stage", ("C_hat", "mag", "K_m", "H", "Z"), ("C_m",), mag_stage, "(15)", "paper"),
        Kernel("orthogonal_mag_turn", ("C", "mag", "K_m", "H"), ("turn",), schemes.orthogonal_mag_turn,
               "method 2 as the turn about up it is: [w, z] with C turned by it = method 2's corrected DCM", "paper"),
    ]
    for form, attitude in (("dcm", "C"), ("quaternion", "q")):
        step = kinematics.dcm_step_series if form == "dcm" else kinematics.quaternion_step_series
        kernels += [Kernel(f"update_{form}_{scheme}", (attitude,) + update_inputs, (attitude + "_next",),
                           lambda x, gyr, acc, mag, dt, K_a, K_m, g, H, Z, form=form, scheme=scheme, step=step:
                           schemes.CORRECTIONS[form](scheme, step(x, gyr, dt), acc, mag, K_a, K_m, g, H, Z),
                           f"the paper's filter, scheme {scheme}: one sample", "paper")
                    for scheme in schemes.SCHEMES_OF_FORM[form]]
        kernels += [
            Kernel(f"update_{form}_6d", (attitude, "gyr", "acc", "dt", "K_a", "g"), (attitude + "_next",),
                   lambda x, gyr, acc, dt, K_a, g, form=form, step=step:
                   schemes.CORRECTIONS_6D[form](step(x, gyr, dt), acc, K_a, g),
                   "the paper's filter without magnetometer: one sample", "paper"),
            Kernel(f"predict_{form}", (attitude, "gyr", "dt"), (attitude + "_next",),
                   (lambda C, gyr, dt: frames.orthonormalized_keeping_up(kinematics.dcm_step_series(C, gyr, dt), C))
                   if form == "dcm" else
                   (lambda q, gyr, dt: schemes.normalized_quaternion(kinematics.quaternion_step_series(q, gyr, dt))),
                   "the paper's filter's prediction alone", "paper"),
        ]
    return kernels


def analysis_kernels():
    """(16)-(17): the closed forms and the Jacobians of one correction step of each scheme, by AD."""
    correction_inputs = ("acc", "mag", "K_a", "K_m", "g", "H", "Z")
    jacobians = ("c2_per_acc", "c3_per_acc", "c2_per_mag", "c3_per_mag")
    sensitivities = ("up_per_acc", "up_per_mag", "heading_per_acc", "heading_per_mag")
    kernels = [
        Kernel("corrected_dcm_error_first_order", ("K_a", "K_m", "acc_error", "mag_error", "g", "H", "Z"),
               ("dC_cor",), errors.corrected_dcm_error_first_order, "(17) to first order", "analysis"),
        Kernel("two_stage_error_jacobians", ("C_hat",) + correction_inputs, jacobians,
               errors.two_stage_error_jacobians, "the Jacobians of (14)-(15) by AD", "analysis"),
        Kernel("two_stage_error_jacobians_closed_form", ("K_a", "K_m", "g", "H", "Z"), jacobians,
               errors.two_stage_error_jacobians_closed_form, "the same in closed form", "analysis"),
        Kernel("dcm_up_per_mag_closed_form", ("C", "K_m", "Z"), ("up_per_mag",), errors.dcm_up_per_mag_closed_form,
               "(17) after re-orthonormalisation, unseparated DCM", "analysis"),
        Kernel("quaternion_up_per_mag_closed_form", ("q", "K_m", "H", "Z"), ("up_per_mag",),
               errors.quaternion_up_per_mag_closed_form, "the quaternion counterpart", "analysis"),
    ]
    for form, attitude in (("dcm", "C_hat"), ("quaternion", "q_hat")):
        sensitivity = errors.dcm_step_sensitivities if form == "dcm" else errors.quaternion_step_sensitivities
        kernels += [Kernel(f"sensitivity_{form}_{scheme}", (attitude,) + correction_inputs, sensitivities,
                           lambda x, acc, mag, K_a, K_m, g, H, Z, scheme=scheme, form=form, sensitivity=sensitivity:
                           sensitivity(lambda *a: schemes.CORRECTIONS[form](scheme, *a), x, acc, mag, K_a, K_m, g, H, Z),
                           f"(17) as numbers: tilt and heading per sensor error, scheme {scheme}", "analysis")
                    for scheme in schemes.SCHEMES_OF_FORM[form]]
    return kernels


def all_kernels():
    """Everything `sepahrs generate` emits, in a stable order."""
    return frame_kernels() + filter_kernels() + smoother_kernels() + paper_kernels() + analysis_kernels()
