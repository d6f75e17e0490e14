/*
 * sepahrs: separated-channel AHRS, the C99 runtime over the generated kernels.
 *
 * A state struct, init, a per-sample and a batch update, and getters; the parameters, the
 * status flags and the filter's state layout are the model's (generated/c/sepahrs_model.h,
 * docs/parameters.md). No allocation, no hidden state; only <math.h>, <stddef.h>, <stdint.h>
 * and <string.h>.
 *
 * Build: compile sepahrs.c with generated/c/sepahrs_filter_double.c, or with -DSEPAHRS_FLOAT
 * and generated/c/sepahrs_filter_float.c for single precision; generated/c must be on the
 * include path. To link one filter instead of six (a firmware with --gc-sections), compile
 * the generated file with -DSEPAHRS_ONLY_ATTITUDE=SEPAHRS_ATTITUDE_DCM (or another form) and/or
 * -DSEPAHRS_ONLY_SCHEME=SEPAHRS_SCHEME_ORTHOGONAL (or another); sepahrs_init then refuses the
 * other forms and schemes with SEPAHRS_ERROR_PARAMS. -DSEPAHRS_NO_MAG_CALIBRATION on the
 * generated file leaves the online magnetometer calibration out (its kernel is the largest;
 * sepahrs_init then refuses mag_calibration = 1 with SEPAHRS_ERROR_PARAMS).
 *
 * Conventions (as in the paper and the generated kernels):
 *   n = ENU (east, magnetic north, up), b = sensor axes.
 *   DCM C = C_{n->b} (v_b = C v_n), stored column-major: dcm[3*j + i] = C[i][j];
 *   its columns are east, north and up in body axes.
 *   Quaternion [w x y z], scalar first, rotating body -> ENU (v_n = R(q) v_b, as BROAD's
 *   reference); R(q) = C^T. The getters give the quaternion, the DCM and the ZYX Euler angles in
 *   params.frame instead: SEPAHRS_FRAME_NED (north, east, down) or _NWU (north, west, up).
 *   Euler angles (2): [heading A (clockwise from magnetic north), pitch (about body X), roll
 *   (about body Y)] in rad.
 *   Units: gyroscope rad/s, accelerometer m/s^2 (reads +g along up at rest), magnetometer any
 *   unit (the field reference H, Z in the same unit), dt s.
 *
 * The filter (derive/estimator.py) is multi-rate. Every sample runs the form's prediction kernel:
 * the exact step of the bias-corrected rate (of the attitude and of the quaternion the getter reads),
 * the interval's sums (the accelerometer in the stepped attitude's navigation frame; the magnetometer
 * samples with the interval's rotation at each, by which the correction carries their mean into its
 * own sample's frame). Once the time since the last correction
 * reaches correction_period, that sample also runs the scheme's correction kernel on the interval: the
 * accelerometer channel (rest detection and gating on the interval's means, the accelerometer low-pass
 * stepped on the mean, the accelerometer stage (14) toward its output aimed at the middle of the next
 * interval, the gyro bias's measurement), then the magnetometer channel
 * (a turn about up by the heading bias over the interval, and at rest by the interval's gyro
 * rotation about up undone; the field monitor on the calibrated field; the scheme's magnetometer
 * stage (15); the heading bias's integral; the online magnetometer calibration if enabled). After the
 * correction at which bias_update_period has passed since its last, the bias kernel runs the gyro
 * bias's Kalman update on that correction's measurement. In the heading-offset form the correction
 * turns the heading offset about up and sums its magnetometer sample in the navigation frame, and
 * the magnetometer channel's field monitor, stage and heading bias run in a kernel of their own after
 * the correction at which heading_update_period has passed since its last, on the mean of those
 * samples; its flags (SEPAHRS_MAG_DISTURBED) are held until its next run. Nothing
 * the magnetometer sees reaches the bias, the rest detector or the accelerometer stage, and the
 * turns about up keep column 3, so with the COLUMNS and ORTHOGONAL schemes the tilt of a 9D run
 * equals the 6D run's (bit for bit for the DCM). The paper's plain
 * filter: sepahrs_paper_mode_params (the generated sepahrs_update_* kernels compute the same).
 *
 * Bad input (the Python runtime behaves identically; the flags are documented with SEPAHRS_*):
 *   - gyroscope with a NaN or inf component, dt <= 0, dt not finite or dt > dt_max:
 *     SEPAHRS_SAMPLE_REJECTED, the state is unchanged.
 *   - |gyroscope component| > gyr_saturation: the bias-corrected rate clipped to it,
 *     SEPAHRS_GYR_SATURATED; a step angle |gyr - bias| dt above 1 rad (a gap while turning): the rate
 *     scaled down to it, the same flag.
 *     The gyro bias learns nothing from a bias_update_period that holds such a step.
 *   - accelerometer with a NaN or inf component, a component beyond +-acc_max, |a|^2 <= 1e-24 or
 *     overflowing: SEPAHRS_ACC_REJECTED; the low-pass takes its own output (no new information),
 *     the sample is not in the interval's mean; a correction without one has no accelerometer stage
 *     and holds the rest detector and the bias, and the magnetometer still corrects the heading.
 *     The correction's gate (| |a| / g - 1 | > acc_rejection for the interval's mean) sets it too.
 *   - magnetometer NULL or with a NaN or inf component (a NaN row in a batch): SEPAHRS_MAG_MISSING;
 *     the sample is not in the interval's mean; an interval without one has no magnetometer stage.
 *   - magnetometer zero or within asin(mag_min_horizontal) of the up vector, or overflowing:
 *     SEPAHRS_MAG_REJECTED, no magnetometer stage (in the heading-offset form: not in the mean);
 *     checked for the mean of the interval's samples at each correction, against the predicted up (the
 *     flag is then held with the correction's others until the next one), and before the heading is
 *     aligned, against the accelerometer at the first sample and against the estimated up after the
 *     sample's step for a late alignment. A sample that would overflow the interval's sum: flagged at
 *     its update and left out of the mean.
 *     Disturbances of the field (a magnet, iron) are the field monitor's: SEPAHRS_MAG_DISTURBED.
 *   - a gap: a run of gap_time s or more of samples rejected with a finite dt > 0 (a gyroscope not
 *     finite, dt > dt_max, a prediction that is not a valid state) or with the gyroscope saturated, or
 *     one sample with dt >= gap_time (a jump in the timestamps; gap_time must exceed the sample interval): the
 *     next sample with an accepted accelerometer restarts the attitude as at the first sample (the tilt
 *     from it alone, the heading of before the gap, then the magnetometer stage's fast start, see
 *     mag_fast_start) keeping the bias, the field monitor and the heading bias: SEPAHRS_RESTARTED.
 *   - with mag_calibration, a calibration step whose result is not finite (a magnetometer component or a hard
 *     iron near the largest real overflows its sums): SEPAHRS_MAG_REJECTED, held with the correction's flags;
 *     the calibration is kept as it was and the rest of the state is the correction's.
 *   - a kernel result that is not a valid state (an attitude not orthonormal to rounding, a bias or
 *     filter memory whose sum is not finite), as extreme inputs can produce: SEPAHRS_SAMPLE_REJECTED;
 *     a prediction's leaves the state unchanged, a correction's leaves the sample's prediction
 *     (the next interval starts).
 * So the state never becomes NaN and the DCM stays orthonormal.
 *
 * Initialisation: the first accepted sample with an accepted accelerometer aligns the attitude by
 * (8)-(9) without integrating its gyroscope reading and starts the filter at rest on it; without
 * an accepted magnetometer the tilt comes from the accelerometer with the body y axis's heading as
 * north (the identity's where the sensor is level), and
 * the first later sample with one is filtered without it and then aligns the heading about the
 * estimated up (its column kept bit for bit). Until the first alignment every status carries
 * SEPAHRS_NOT_INITIALISED and the attitude is the identity.
 */
#ifndef SEPAHRS_H
#define SEPAHRS_H

/* The version, pyproject.toml's (tests/test_packaging.py checks they agree). */
#define SEPAHRS_VERSION_MAJOR 0
#define SEPAHRS_VERSION_MINOR 2
#define SEPAHRS_VERSION_PATCH 0
#define SEPAHRS_VERSION "0.2.0"

#include <stddef.h>

#include "sepahrs_filter.h" /* the generated model: sepahrs_real, parameters, status flags, layouts, kernels */

/* C99's restrict (sepahrs_update_batch's arrays); C++ has none (GCC, Clang and MSVC spell it __restrict). */
#if defined(__STDC_VERSION__) && __STDC_VERSION__ >= 199901L
#define SEPAHRS_RESTRICT restrict
#elif defined(__GNUC__) || defined(_MSC_VER)
#define SEPAHRS_RESTRICT __restrict
#else
#define SEPAHRS_RESTRICT
#endif

#ifdef __cplusplus
extern "C" {
#endif

/* State; read it through the getters, change it only through sepahrs_init and the updates. A kernel writes
 * its result into the spare half of a pair (motion[!current_motion], ...); a valid result swaps the halves. */
typedef struct {
    sepahrs_params params;                       /* copy of the parameters */
    const sepahrs_filter_kernels *kernels;       /* the form's and scheme's kernels; NULL: not configured */
    sepahrs_motion motion[2];                    /* what every sample changes: attitude, low-pass, the interval */
    sepahrs_memory memory[2];                    /* what the corrections learn: bias, rest detector, field monitor */
    sepahrs_sample_tuning sample_tuning;         /* the prediction's tuning for the last dt */
    sepahrs_correction_tuning correction_tuning; /* the corrections' tuning for the last interval */
    sepahrs_correction_tuning heading_tuning;    /* the magnetometer channel's, for the time between its runs */
    sepahrs_real interval_time;                  /* s, time since the last correction */
    sepahrs_real unobserved_time;                /* s, of the run of rejected or saturated samples now */
    sepahrs_status correction_status;            /* the last correction's flags, returned until the next */
    sepahrs_status heading_status;               /* the magnetometer channel's last run's, held with them */
    int current_motion, current_memory;          /* 0 or 1: the halves that hold the estimate */
    int initialised;                             /* 1 once the tilt is aligned */
} sepahrs_state;

/* Validates *params and resets *state to "not initialised" with them. Returns SEPAHRS_OK, or SEPAHRS_ERROR_PARAMS
 * if a parameter is out of its range (sepahrs_params_problem says which) or the scheme is not built in, or
 * SEPAHRS_ERROR_BUILD if the build fails the runtime's self-test; then every update of *state returns the same
 * status. The self-test runs NaN,
 * inf and a finite value the compiler cannot see (volatile) through the input checks and through comparisons of the
 * kind the kernels make: a build whose compiler options assume NaN and inf away without defining
 * __FINITE_MATH_ONLY__ (which stops the build with an #error) would let NaN into the state, and is refused instead.
 * SEPAHRS_ERROR_PARAMS with sepahrs_params_problem NULL means a filter not built in. The input checks read the bit
 * patterns, so reassociating options (-funsafe-math-optimizations, -fassociative-math) do not defeat them. */
sepahrs_status sepahrs_init(sepahrs_state *state, const sepahrs_params *params);

/* One sample: gyr[3] rad/s, acc[3] m/s^2, mag[3] mag units or NULL, dt s since the previous
 * sample. Returns the status flags of the sample. */
sepahrs_status sepahrs_update(sepahrs_state *state, const sepahrs_real gyr[3], const sepahrs_real acc[3],
                              const sepahrs_real *mag, sepahrs_real dt);

/* n samples, each as sepahrs_update: gyr, acc and mag are row-major n x 3 (mag NULL: all missing; a row
 * with a NaN: that sample missing), dt[n] s. Writes after each sample the quaternion to out_quaternion
 * (n x 4, row-major), the 6D quaternion to out_quaternion_6d (n x 4, as sepahrs_get_quaternion_6d), the
 * gyroscope bias to out_bias (n x 3, rad/s) and the status to out_status (n), each unless NULL. Returns the
 * OR of the statuses.
 * gyr, acc or dt NULL, or out_quaternion_6d not NULL where the state keeps no 6D attitude (the forms other than
 * the heading-offset one), with n > 0: every sample's status is SEPAHRS_ERROR_PARAMS (the outputs written as for
 * a refused sample: the unchanged state's quaternion, 6D quaternion (the identity where it keeps none) and
 * bias), the state unchanged; n = 0 does nothing (SEPAHRS_OK).
 * The output arrays must not overlap the inputs, each other or *state (restrict): each row's outputs are
 * written after its sample is read and before the next is, so out_quaternion over gyr, say, would feed the
 * outputs back in as later samples. The inputs may overlap one another (they are only read). A refused call
 * leaves *state as it was: the next call with the arrays runs as usual. */
sepahrs_status sepahrs_update_batch(sepahrs_state *state, size_t n, const sepahrs_real *SEPAHRS_RESTRICT gyr,
                                    const sepahrs_real *SEPAHRS_RESTRICT acc, const sepahrs_real *SEPAHRS_RESTRICT mag,
                                    const sepahrs_real *SEPAHRS_RESTRICT dt,
                                    sepahrs_real *SEPAHRS_RESTRICT out_quaternion,
                                    sepahrs_real *SEPAHRS_RESTRICT out_quaternion_6d,
                                    sepahrs_real *SEPAHRS_RESTRICT out_bias,
                                    sepahrs_status *SEPAHRS_RESTRICT out_status);

/* The reals per sample of sepahrs_smooth's work buffer. */
#define SEPAHRS_SMOOTH_WORK_PER_SAMPLE 9

/* The offline estimate of a whole recording of n samples (arrays as sepahrs_update_batch's, dt[k] s before
 * sample k). The filter of *params runs forward, then over the time-reversed recording (gyroscope negated,
 * dt[k + 1] before sample k); their gyro biases are fused by their covariances; the gyroscope is integrated
 * with that bias and the accelerometer, in the integrated frame, low-passed forward and backward (tau_acc, no
 * lag) for the tilt; the heading is the forward pass's, turned about up onto that tilt. The magnetometer
 * reaches only the heading: the offline tilt of a 9D run is the 6D run's, bit for bit.
 * Writes out_quaternion (n x 4, in params->frame), out_quaternion_6d (n x 4: the offline tilt with the
 * integrated gyroscope's heading, from the identity's), out_bias (n x 3, rad/s, the fused bias) and
 * out_status (n, the forward pass's flags). work: SEPAHRS_SMOOTH_WORK_PER_SAMPLE * n reals, the caller's
 * (no allocation; a stack of about sepahrs_state_size() bytes). A sample with invalid gyroscope or dt is
 * stepped over (its outputs those of the sample before), one with an invalid accelerometer weighs nothing in
 * the low-pass. Returns the OR of out_status; nothing written if it returns SEPAHRS_ERROR_PARAMS (*params
 * invalid or, with n > 0, an array NULL; mag NULL: all missing) or SEPAHRS_ERROR_BUILD (as sepahrs_init's). No
 * array may overlap another. */
sepahrs_status sepahrs_smooth(const sepahrs_params *params, size_t n, const sepahrs_real *SEPAHRS_RESTRICT gyr,
                              const sepahrs_real *SEPAHRS_RESTRICT acc, const sepahrs_real *SEPAHRS_RESTRICT mag,
                              const sepahrs_real *SEPAHRS_RESTRICT dt, sepahrs_real *SEPAHRS_RESTRICT work,
                              sepahrs_real *SEPAHRS_RESTRICT out_quaternion,
                              sepahrs_real *SEPAHRS_RESTRICT out_quaternion_6d,
                              sepahrs_real *SEPAHRS_RESTRICT out_bias, sepahrs_status *SEPAHRS_RESTRICT out_status);

/* The attitude as a quaternion [w x y z] (body -> ENU): a copy of the state's. In the DCM form it is set from
 * the DCM (w >= 0) by the corrections and carried with it by each step: the DCM's to rounding (the sign may
 * turn between corrections). */
void sepahrs_get_quaternion(const sepahrs_state *state, sepahrs_real quaternion[4]);

/* The 6D attitude (gyroscope and accelerometer alone) as a quaternion [w x y z] (body -> the params' frame;
 * its heading is the gyroscope's since the start): in the heading-offset form the state's own, which the
 * magnetometer never writes (SEPAHRS_OK). The other forms keep no 6D attitude (a second state updated
 * without the magnetometer gives it): SEPAHRS_ERROR_PARAMS and the identity, as for a state not configured. */
sepahrs_status sepahrs_get_quaternion_6d(const sepahrs_state *state, sepahrs_real quaternion[4]);

/* The attitude as the DCM C_{n->b}, column-major, n the params' frame. */
void sepahrs_get_dcm(const sepahrs_state *state, sepahrs_real dcm[9]);

/* The attitude as the paper's Euler angles (2) [heading (clockwise from north), pitch (about body X), roll
 * (about body Y)], rad, whatever the frame. At pitch +-pi/2 (body Y vertical, the gimbal lock: its cosine within
 * 1e-12) roll = 0 and the heading takes the whole turn about the vertical; the angles always give back the DCM. */
void sepahrs_get_euler(const sepahrs_state *state, sepahrs_real euler[3]);

/* The attitude as aerospace Euler angles [roll, pitch, yaw], rad, ZYX (R = Rz(yaw) Ry(pitch) Rx(roll), body ->
 * the params' frame: with NED, yaw clockwise from north; roll about body x). At pitch +-pi/2 (body x vertical, the
 * gimbal lock: its cosine within 1e-12) roll = 0 and yaw takes the whole turn about the vertical (yaw -+ roll of
 * any pair that gives the attitude); the angles always give back the quaternion's rotation. */
void sepahrs_get_euler_zyx(const sepahrs_state *state, sepahrs_real rpy[3]);

/* The estimated gyroscope bias, rad/s (subtracted from the gyroscope before the prediction). */
void sepahrs_get_bias(const sepahrs_state *state, sepahrs_real bias[3]);

/* The field monitor's reference [H, Z] (mag units) into field[2]; returns 1 if known (given, or
 * estimated once the heading is aligned), 0 otherwise (field unchanged). */
int sepahrs_get_field(const sepahrs_state *state, sepahrs_real field[2]);

/* The magnetometer calibration in use: the calibrated field is W (m - h), hard_iron[3] = h (mag units), soft_iron[9]
 * = W column-major (symmetric); *uncertainty (unless NULL) = the online estimate's largest coefficient std relative to
 * the field (mag_calibration_std_max or less: converged). Returns 1 if the estimate has converged. With
 * mag_calibration the calibration in use follows the estimate once it has converged (the identity until then).
 * A state without a filter (sepahrs_init failed, or a zeroed struct never initialised) has none: h = 0, W = I,
 * *uncertainty inf, and 0 (not converged). */
int sepahrs_get_mag_calibration(const sepahrs_state *state, sepahrs_real hard_iron[3], sepahrs_real soft_iron[9],
                                sepahrs_real *uncertainty);

/* Sets the calibration in use (as sepahrs_get_mag_calibration's; soft_iron's upper triangle is taken): a fixed
 * calibration with mag_calibration off, or one the online estimate replaces once it has converged. Returns
 * SEPAHRS_OK, or SEPAHRS_ERROR_PARAMS (the state unchanged) if an entry of hard_iron or soft_iron is not finite, if
 * W is not symmetric (an entry of its lower triangle off the upper one's by more than 1e-6 of W's largest |entry|)
 * or not positive definite (W = 0, -I, singular: its leading principal minors, Sylvester's criterion), or if the
 * state has no filter (sepahrs_init failed). */
sepahrs_status sepahrs_set_mag_calibration(sepahrs_state *state, const sepahrs_real hard_iron[3],
                                           const sepahrs_real soft_iron[9]);

/* The estimate's motion and memory states (generated/c/sepahrs_model.h), read-only. */
const sepahrs_motion *sepahrs_get_motion(const sepahrs_state *state);
const sepahrs_memory *sepahrs_get_memory(const sepahrs_state *state);

/* 1 once the attitude is aligned (an accepted accelerometer sample was seen). */
int sepahrs_is_initialised(const sepahrs_state *state);

/* sizeof(sepahrs_state), for bindings that keep the state opaque. */
size_t sepahrs_state_size(void);

#ifdef __cplusplus
}
#endif

#endif /* SEPAHRS_H */
