/*
 * sepahrs: the C99 runtime over the generated kernels (see sepahrs.h).
 * runtime/python_backend.py (backend "python") mirrors every function here, so both
 * take the same decisions from the same arithmetic.
 */
#include "sepahrs.h"

#include <float.h>
#include <math.h>
#include <string.h>

#ifdef SEPAHRS_FLOAT
#define REAL_MAX FLT_MAX
#define REAL_EXP expf
#define REAL_SQRT sqrtf
#define REAL_FABS fabsf
#else
#define REAL_MAX DBL_MAX
#define REAL_EXP exp
#define REAL_SQRT sqrt
#define REAL_FABS fabs
#endif

/* Every generated kernel has CasADi's signature; none needs work memory (SZ_IW = SZ_W = 0). */
typedef int (*kernel_function)(const casadi_real **arg, casadi_real **res, casadi_int *iw, casadi_real *w, int mem);

/* Below this squared norm a vector counts as zero (the kernels' TINY_SQUARED_NORM). */
#define TINY_SQUARED_NORM ((sepahrs_real)1e-24)
/* Largest deviation of a kernel result from orthonormality: |q.q - 1|, or each entry of C^T C - I
 * (rounding gives ~1e-16 in double, ~1e-7 in float). */
#ifdef SEPAHRS_FLOAT
#define ORTHONORMALITY_TOLERANCE ((sepahrs_real)1e-5)
#else
#define ORTHONORMALITY_TOLERANCE ((sepahrs_real)1e-12)
#endif
/* A low-pass with tau_acc <= this * dt is off: its discretisation is stable above 1.4 dt. */
#define LOWPASS_MIN_TAU_PER_DT ((sepahrs_real)2)
/* Largest step angle |rate - bias| dt [rad]: the kernels' series (SERIES_MAX_ANGLE in derive/numerics.py). */
#define MAX_STEP_ANGLE ((sepahrs_real)1)
/* Below 1 by far more than the rounding of a step angle's bound. */
#define STEP_MARGIN ((sepahrs_real)0.99)
#define SQRT3 ((sepahrs_real)1.7320508075688772)
#define HALF_PI ((sepahrs_real)1.5707963267948966)
#define DEG ((sepahrs_real)0.017453292519943295) /* rad per degree */
#define LOWPASS_SIZE 4

#define SCHEME_COUNT 3
#define ATTITUDE_COUNT 2
#define MAG_UNUSABLE (SEPAHRS_MAG_MISSING | SEPAHRS_MAG_REJECTED)

/* The inputs and outputs of the filter kernels, in their argument order: prediction, correction. */
enum { PREDICT_ATTITUDE, PREDICT_BIAS, PREDICT_MEMORY, PREDICT_GYR, PREDICT_ACC, PREDICT_ACC_VALID, PREDICT_DT,
       PREDICT_TUNING, PREDICT_MAG, PREDICT_IN_COUNT };
enum { PREDICTED_ATTITUDE, PREDICTED_MEMORY, PREDICTED_MAG, PREDICT_OUT_COUNT };
enum { IN_ATTITUDE, IN_BIAS, IN_MONITOR, IN_MAG, IN_MAG_VALID, IN_DT, IN_TUNING, IN_COUNT };
enum { OUT_ATTITUDE, OUT_BIAS, OUT_MONITOR, OUT_FLAGS, OUT_COUNT };

/* The forms and schemes built in (SEPAHRS_ONLY_ATTITUDE, SEPAHRS_ONLY_SCHEME: see sepahrs.h). */
#ifdef SEPAHRS_ONLY_ATTITUDE
#define IS_BUILT_ATTITUDE(attitude) ((attitude) == SEPAHRS_ONLY_ATTITUDE)
#else
#define IS_BUILT_ATTITUDE(attitude) 1
#endif
#ifdef SEPAHRS_ONLY_SCHEME
#define IS_BUILT_SCHEME(scheme) ((scheme) == SEPAHRS_ONLY_SCHEME)
#else
#define IS_BUILT_SCHEME(scheme) 1
#endif
#define BUILT(attitude, scheme, kernel) (IS_BUILT_ATTITUDE(attitude) && IS_BUILT_SCHEME(scheme) ? (kernel) : NULL)
#define BUILT_FORM(attitude, kernel) (IS_BUILT_ATTITUDE(attitude) ? (kernel) : NULL)

/* [attitude form][scheme]; NULL: the scheme does not exist for the form, or is not built in. */
static const kernel_function CORRECTION_KERNELS[ATTITUDE_COUNT][SCHEME_COUNT] = {
    {BUILT(SEPAHRS_ATTITUDE_DCM, SEPAHRS_SCHEME_UNSEPARATED, sepahrs_filter_correct_dcm_unseparated),
     BUILT(SEPAHRS_ATTITUDE_DCM, SEPAHRS_SCHEME_COLUMNS, sepahrs_filter_correct_dcm_columns),
     BUILT(SEPAHRS_ATTITUDE_DCM, SEPAHRS_SCHEME_ORTHOGONAL, sepahrs_filter_correct_dcm_orthogonal)},
    {BUILT(SEPAHRS_ATTITUDE_QUATERNION, SEPAHRS_SCHEME_UNSEPARATED, sepahrs_filter_correct_quaternion_unseparated),
     NULL,
     BUILT(SEPAHRS_ATTITUDE_QUATERNION, SEPAHRS_SCHEME_ORTHOGONAL, sepahrs_filter_correct_quaternion_orthogonal)},
};

/* [attitude form][carrying the latest magnetometer sample]. */
static const kernel_function PREDICTION_KERNELS[ATTITUDE_COUNT][2] = {
    {BUILT_FORM(SEPAHRS_ATTITUDE_DCM, sepahrs_filter_predict_dcm),
     BUILT_FORM(SEPAHRS_ATTITUDE_DCM, sepahrs_filter_predict_dcm_carrying_mag)},
    {BUILT_FORM(SEPAHRS_ATTITUDE_QUATERNION, sepahrs_filter_predict_quaternion),
     BUILT_FORM(SEPAHRS_ATTITUDE_QUATERNION, sepahrs_filter_predict_quaternion_carrying_mag)},
};

/* [from]: the kernel converting an attitude of that form into the other form. */
static const kernel_function CONVERSIONS[ATTITUDE_COUNT] = {sepahrs_quaternion_from_dcm, sepahrs_dcm_from_quaternion};

/* Stored entries of each attitude form. */
static const size_t ATTITUDE_SIZE[ATTITUDE_COUNT] = {9, 4};

/* dst = src, an attitude of the form (constant sizes: gcc inlines the copies, which run on every sample). */
static void copy_attitude(sepahrs_real *dst, const sepahrs_real *src, sepahrs_attitude form)
{
    if (form == SEPAHRS_ATTITUDE_DCM) {
        memcpy(dst, src, 9 * sizeof *dst);
    } else {
        memcpy(dst, src, 4 * sizeof *dst);
    }
}

/* Passed for an invalid accelerometer or magnetometer (the kernels need finite inputs). */
static const sepahrs_real ZERO_VECTOR[3] = {0, 0, 0};

/* The per-sample checks below are written out for 3-vectors: gcc -O2 keeps short loops as loops, and they
 * run on every sample (bench/speed.py). */
/* x - x is 0 for a finite x, NaN for inf or NaN: one comparison for the three. */
static int is_finite3(const sepahrs_real v[3])
{
    return (v[0] - v[0]) + (v[1] - v[1]) + (v[2] - v[2]) == 0;
}

/* The sum of v is finite: no NaN or inf in v, and no overflow of the sum (a cheap check of a kernel result). */
static int is_finite_sum(const sepahrs_real *v, size_t n)
{
    sepahrs_real sum = 0;
    size_t i;
    for (i = 0; i < n; ++i) {
        sum += v[i];
    }
    return isfinite(sum);
}

/* Every |v_i| <= bound (NaN fails). */
static int is_bounded3(const sepahrs_real v[3], sepahrs_real bound)
{
    return REAL_FABS(v[0]) <= bound && REAL_FABS(v[1]) <= bound && REAL_FABS(v[2]) <= bound;
}

static sepahrs_real dot3(const sepahrs_real a[3], const sepahrs_real b[3])
{
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

static void cross(const sepahrs_real a[3], const sepahrs_real b[3], sepahrs_real out[3])
{
    out[0] = a[1] * b[2] - a[2] * b[1];
    out[1] = a[2] * b[0] - a[0] * b[2];
    out[2] = a[0] * b[1] - a[1] * b[0];
}

/* Positive, +inf included, NaN excluded. */
static int is_positive(sepahrs_real x)
{
    return x > 0;
}

/* Non-negative, +inf included, NaN excluded. */
static int is_non_negative(sepahrs_real x)
{
    return x >= 0;
}

static int evaluated(kernel_function kernel, const sepahrs_real **args, sepahrs_real **res)
{
    return kernel(args, res, NULL, NULL, 0) == 0;
}

/* |x| within ORTHONORMALITY_TOLERANCE (NaN fails). */
static int is_negligible(sepahrs_real x)
{
    return REAL_FABS(x) <= ORTHONORMALITY_TOLERANCE;
}

/* Orthonormal to rounding (NaN and inf fail): a unit quaternion, or C^T C = I entry by entry. */
static int is_valid_attitude(const sepahrs_real *x, sepahrs_attitude form)
{
    const sepahrs_real *c1 = x, *c2 = x + 3, *c3 = x + 6;
    if (form == SEPAHRS_ATTITUDE_QUATERNION) {
        return is_negligible(x[0] * x[0] + dot3(x + 1, x + 1) - 1);
    }
    return is_negligible(dot3(c1, c1) - 1) && is_negligible(dot3(c2, c2) - 1) && is_negligible(dot3(c3, c3) - 1)
           && is_negligible(dot3(c1, c2)) && is_negligible(dot3(c1, c3)) && is_negligible(dot3(c2, c3));
}

/* The attitude x of form `from` written in form `to`. */
static void converted(const sepahrs_real *x, sepahrs_attitude from, sepahrs_attitude to, sepahrs_real *out)
{
    const sepahrs_real *args[1];
    sepahrs_real *res[1];
    if (from == to) {
        memcpy(out, x, ATTITUDE_SIZE[to] * sizeof *out);
        return;
    }
    args[0] = x;
    res[0] = out;
    (void)evaluated(CONVERSIONS[from], args, res);
}

static int are_gains_valid(const sepahrs_params *p)
{
    return is_positive(p->tau_acc_stage) && is_positive(p->tau_mag)
           && (!p->use_raw_gains || (p->gain_acc >= 0 && p->gain_acc <= 1 && p->gain_mag >= 0 && p->gain_mag <= 1));
}

static int are_filter_params_valid(const sepahrs_params *p)
{
    return isfinite(p->tau_acc) && p->tau_acc >= 0 && is_positive(p->acc_rejection) && is_positive(p->acc_max)
           && is_positive(p->tau_bias) && is_non_negative(p->bias_clip)
           && is_positive(p->tau_rest) && is_non_negative(p->rest_gyr_th) && is_non_negative(p->rest_acc_th)
           && is_positive(p->rest_min_time) && is_positive(p->tau_rest_bias)
           && is_positive(p->mag_norm_th) && is_positive(p->mag_dip_th) && is_positive(p->tau_field_reference)
           && is_positive(p->new_field_time) && is_non_negative(p->max_rejection_time)
           && p->long_rejection_weight >= 0 && p->long_rejection_weight <= 1;
}

static int are_params_valid(const sepahrs_params *p)
{
    int scheme_exists = (unsigned)p->scheme < SCHEME_COUNT && (unsigned)p->attitude < ATTITUDE_COUNT
                        && CORRECTION_KERNELS[p->attitude][p->scheme] != NULL;
    int field_valid = p->estimate_field
                      || (isfinite(p->field_horizontal) && p->field_horizontal > 0 && isfinite(p->field_up));
    return scheme_exists && are_gains_valid(p) && are_filter_params_valid(p) && field_valid
           && isfinite(p->gravity) && p->gravity > 0 && p->mag_min_horizontal >= 0 && p->mag_min_horizontal < 1
           && is_positive(p->gyr_saturation) && is_positive(p->dt_max)
           && isfinite(p->correction_period) && p->correction_period >= 0;
}

void sepahrs_default_params(sepahrs_params *params)
{
    memset(params, 0, sizeof *params);
    params->scheme = SEPAHRS_SCHEME_ORTHOGONAL;
    params->attitude = SEPAHRS_ATTITUDE_DCM;
    params->tau_acc = (sepahrs_real)3.0;
    params->tau_acc_stage = (sepahrs_real)0.01;
    params->acc_rejection = (sepahrs_real)INFINITY;
    params->acc_max = (sepahrs_real)160.0;
    params->tau_mag = (sepahrs_real)20.0;
    params->tau_bias = (sepahrs_real)300.0;
    params->bias_clip = 2 * DEG;
    params->tau_rest = (sepahrs_real)0.5;
    params->rest_gyr_th = 2 * DEG;
    params->rest_acc_th = (sepahrs_real)0.5;
    params->rest_min_time = (sepahrs_real)1.5;
    params->tau_rest_bias = (sepahrs_real)10.0;
    params->mag_rejection = 1;
    params->mag_norm_th = (sepahrs_real)0.1;
    params->mag_dip_th = 10 * DEG;
    params->tau_field_reference = (sepahrs_real)10.0;
    params->new_field_time = (sepahrs_real)20.0;
    params->max_rejection_time = (sepahrs_real)60.0;
    params->long_rejection_weight = (sepahrs_real)0.5;
    params->estimate_field = 1;
    params->gravity = (sepahrs_real)9.81;
    params->mag_min_horizontal = (sepahrs_real)0.1;
    params->gyr_saturation = (sepahrs_real)34.9;
    params->dt_max = (sepahrs_real)1.0;
    params->correction_period = (sepahrs_real)0.1;
}

/* The identity attitude in the state's form. */
static void set_identity(sepahrs_state *state)
{
    memset(state->attitude, 0, sizeof state->attitude);
    state->attitude[0] = 1;
    if (state->params.attitude == SEPAHRS_ATTITUDE_DCM) {
        state->attitude[4] = 1;
        state->attitude[8] = 1;
    }
}

/* The field monitor restarted on the reference [H, Z]: reference = candidate = field, timers 0. */
static void set_field_reference(sepahrs_state *state, const sepahrs_real field[2])
{
    memcpy(state->monitor + SEPAHRS_MONITOR_FIELD_REFERENCE, field, 2 * sizeof *field);
    memcpy(state->monitor + SEPAHRS_MONITOR_FIELD_CANDIDATE, field, 2 * sizeof *field);
    state->monitor[SEPAHRS_MONITOR_CANDIDATE_TIME] = 0;
    state->monitor[SEPAHRS_MONITOR_DISTURBED_TIME] = 0;
}

sepahrs_status sepahrs_init(sepahrs_state *state, const sepahrs_params *params)
{
    int valid = are_params_valid(params);
    memset(state, 0, sizeof *state);
    if (valid) {
        state->params = *params;
    }
    set_identity(state);
    if (!valid) {
        return SEPAHRS_ERROR_PARAMS;
    }
    if (!params->estimate_field) {
        const sepahrs_real field[2] = {params->field_horizontal, params->field_up};
        set_field_reference(state, field);
    }
    state->configured = 1;
    return SEPAHRS_OK;
}

static sepahrs_real gain_for(sepahrs_real dt, sepahrs_real tau)
{
    return 1 - REAL_EXP(-dt / tau);
}

/* [c_y c_x c_v c_rate] of the accelerometer low-pass: the generated one, or [1 1 1 0] (the sample passed
 * through, no rate) when tau_acc = 0 or tau_acc <= LOWPASS_MIN_TAU_PER_DT dt. */
static void set_accel_lowpass_coefficients(sepahrs_real tau, sepahrs_real dt, sepahrs_real coefficients[LOWPASS_SIZE])
{
    const sepahrs_real *args[2];
    sepahrs_real *res[1];
    if (!(tau > LOWPASS_MIN_TAU_PER_DT * dt)) {
        coefficients[0] = coefficients[1] = coefficients[2] = 1;
        coefficients[3] = 0;
        return;
    }
    args[0] = &tau;
    args[1] = &dt;
    res[0] = coefficients;
    (void)evaluated(sepahrs_accel_lowpass_coefficients, args, res);
}

/* The sine of the dip threshold; INFINITY (no dip check) from pi/2 on, where the sine would decrease. */
static sepahrs_real dip_sine(sepahrs_real threshold)
{
    const sepahrs_real *args[1];
    sepahrs_real *res[1], sine;
    if (!(threshold < HALF_PI)) {
        return (sepahrs_real)INFINITY;
    }
    args[0] = &threshold;
    res[0] = &sine;
    (void)evaluated(sepahrs_sine, args, res);
    return sine;
}

/* The low-pass coefficients of the tuning for a sample of dt, and whether a step of dt can exceed
 * MAX_STEP_ANGLE (|rate - bias| <= sqrt(3) (gyr_saturation + bias_clip), with a margin for rounding);
 * recomputed only when dt changes. */
static void refresh_sample_tuning(sepahrs_state *state, sepahrs_real dt)
{
    const sepahrs_params *p = &state->params;
    if (dt == state->tuning_dt) {
        return;
    }
    set_accel_lowpass_coefficients(p->tau_acc, dt, state->tuning + SEPAHRS_TUNING_ACC_LOWPASS);
    state->step_may_exceed = !(SQRT3 * (p->gyr_saturation + p->bias_clip) * dt <= STEP_MARGIN * MAX_STEP_ANGLE);
    state->tuning_dt = dt;
}

/* The rest of the tuning, for a correction interval of dt, recomputed only when the interval changes. */
static void refresh_correction_tuning(sepahrs_state *state, sepahrs_real dt)
{
    const sepahrs_params *p = &state->params;
    sepahrs_real *t = state->tuning;
    sepahrs_real off = (sepahrs_real)INFINITY;
    if (dt == state->tuning_interval) {
        return;
    }
    t[SEPAHRS_TUNING_K_ACC] = p->use_raw_gains ? p->gain_acc : gain_for(dt, p->tau_acc_stage);
    t[SEPAHRS_TUNING_K_MAG] = p->use_raw_gains ? p->gain_mag : gain_for(dt, p->tau_mag);
    t[SEPAHRS_TUNING_GRAVITY] = p->gravity;
    t[SEPAHRS_TUNING_K_REST] = gain_for(dt, p->tau_rest);
    t[SEPAHRS_TUNING_REST_GYR_TH] = p->rest_gyr_th;
    t[SEPAHRS_TUNING_REST_ACC_TH] = p->rest_acc_th;
    t[SEPAHRS_TUNING_REST_MIN_TIME] = p->rest_min_time;
    t[SEPAHRS_TUNING_K_REST_BIAS] = gain_for(dt, p->tau_rest_bias);
    t[SEPAHRS_TUNING_K_BIAS] = t[SEPAHRS_TUNING_K_ACC] / p->tau_bias;
    t[SEPAHRS_TUNING_BIAS_CLIP] = p->bias_clip;
    t[SEPAHRS_TUNING_ACC_REJECTION] = p->acc_rejection;
    t[SEPAHRS_TUNING_K_FIELD_REFERENCE] = gain_for(dt, p->tau_field_reference);
    t[SEPAHRS_TUNING_MAG_NORM_TH] = p->mag_rejection ? p->mag_norm_th : off;
    t[SEPAHRS_TUNING_MAG_SIN_DIP_TH] = p->mag_rejection ? dip_sine(p->mag_dip_th) : off;
    t[SEPAHRS_TUNING_NEW_FIELD_TIME] = p->new_field_time;
    t[SEPAHRS_TUNING_MAX_REJECTION_TIME] = p->max_rejection_time;
    t[SEPAHRS_TUNING_LONG_REJECTION_WEIGHT] = p->long_rejection_weight;
    state->tuning_interval = dt;
}

static sepahrs_status initialisation_flag(const sepahrs_state *state)
{
    return state->initialised ? SEPAHRS_OK : SEPAHRS_NOT_INITIALISED;
}

/* x, or the largest finite value for x = +inf: a bound that neither inf nor NaN passes. */
static sepahrs_real finite_bound(sepahrs_real x)
{
    return x < REAL_MAX ? x : REAL_MAX;
}

static int is_timing_valid(sepahrs_real dt, sepahrs_real dt_max)
{
    return dt > 0 && dt <= finite_bound(dt_max);
}

/* x limited to [-limit, limit]. */
static sepahrs_real clipped(sepahrs_real x, sepahrs_real limit)
{
    return x > limit ? limit : (x < -limit ? -limit : x);
}

/* SEPAHRS_SAMPLE_REJECTED for a gyr that is not finite; else gyr clipped to +-gyr_saturation, then, if the
 * step angle |rate - bias| dt of the kernel exceeds MAX_STEP_ANGLE (a longer step cannot be integrated from one
 * sample; checked only where it can, see refresh_sample_tuning), rate - bias scaled down to it (the kernels'
 * series stay exact to 1e-12 up to 2 rad); SEPAHRS_GYR_SATURATED if either changed it. */
static sepahrs_status clipped_rate(const sepahrs_state *state, const sepahrs_real gyr[3], sepahrs_real dt,
                                   sepahrs_real rate[3])
{
    const sepahrs_real limit = state->params.gyr_saturation, *bias = state->bias;
    sepahrs_status status = SEPAHRS_OK;
    sepahrs_real step[3], step_sq;
    size_t i;
    memcpy(rate, gyr, 3 * sizeof *rate);
    if (!is_bounded3(gyr, finite_bound(limit))) {
        if (!is_finite3(gyr)) {
            return SEPAHRS_SAMPLE_REJECTED;
        }
        rate[0] = clipped(gyr[0], limit);
        rate[1] = clipped(gyr[1], limit);
        rate[2] = clipped(gyr[2], limit);
        status = SEPAHRS_GYR_SATURATED;
    }
    if (!state->step_may_exceed) {
        return status;
    }
    step[0] = (rate[0] - bias[0]) * dt;
    step[1] = (rate[1] - bias[1]) * dt;
    step[2] = (rate[2] - bias[2]) * dt;
    step_sq = dot3(step, step);
    if (step_sq > MAX_STEP_ANGLE * MAX_STEP_ANGLE) {
        sepahrs_real scale = MAX_STEP_ANGLE / REAL_SQRT(step_sq);
        for (i = 0; i < 3; ++i) {
            rate[i] = bias[i] + (rate[i] - bias[i]) * scale;
        }
        status = SEPAHRS_GYR_SATURATED;
    }
    return status;
}

/* Components within +-acc_max (NaN fails), and |a|^2 neither zero nor overflowing (the kernel gates |a|
 * against g). */
static sepahrs_status acc_assessment(const sepahrs_params *p, const sepahrs_real acc[3])
{
    sepahrs_real squared_norm;
    if (!is_bounded3(acc, p->acc_max)) {
        return SEPAHRS_ACC_REJECTED;
    }
    squared_norm = dot3(acc, acc);
    return squared_norm > TINY_SQUARED_NORM && isfinite(squared_norm) ? SEPAHRS_OK : SEPAHRS_ACC_REJECTED;
}

/* |m|^2 above zero (TINY_SQUARED_NORM), and the sine of the angle between mag and up above mag_min_horizontal:
 * |u x m|^2 > s^2 |u|^2 |m|^2. */
static int is_mag_informative(const sepahrs_params *p, const sepahrs_real up[3], const sepahrs_real mag[3])
{
    sepahrs_real normal[3], squared_norm = dot3(mag, mag);
    cross(up, mag, normal);
    return squared_norm > TINY_SQUARED_NORM
           && dot3(normal, normal) > p->mag_min_horizontal * p->mag_min_horizontal * dot3(up, up) * squared_norm;
}

/* The estimated up vector, column 3 of the DCM: in the state, or computed into buffer[9] for a quaternion. */
static const sepahrs_real *estimated_up(const sepahrs_state *state, sepahrs_real buffer[9])
{
    if (state->params.attitude == SEPAHRS_ATTITUDE_DCM) {
        return state->attitude + 6;
    }
    sepahrs_get_dcm(state, buffer);
    return buffer + 6;
}

/* Missing, or for an alignment checked against the up vector: before the first one the accelerometer (if
 * accepted; otherwise the magnetometer is unused), while the heading is pending the estimated one. Once the
 * heading is aligned the corrections check the interval's latest sample (corrected). */
static sepahrs_status mag_assessment(const sepahrs_state *state, sepahrs_status acc_status, const sepahrs_real acc[3],
                                     const sepahrs_real *mag)
{
    sepahrs_real buffer[9];
    const sepahrs_real *up;
    if (mag == NULL || !is_finite3(mag)) {
        return SEPAHRS_MAG_MISSING;
    }
    if (state->heading_aligned) {
        return SEPAHRS_OK;
    }
    up = state->initialised ? estimated_up(state, buffer) : (acc_status ? NULL : acc);
    return up != NULL && !is_mag_informative(&state->params, up, mag) ? SEPAHRS_MAG_REJECTED : SEPAHRS_OK;
}

/* The body axis most perpendicular to acc (the first of equals): a stand-in for north. */
static const sepahrs_real *perpendicular_axis(const sepahrs_real acc[3], sepahrs_real axis[3])
{
    size_t i, best = 0;
    for (i = 1; i < 3; ++i) {
        if (REAL_FABS(acc[i]) < REAL_FABS(acc[best])) {
            best = i;
        }
    }
    memset(axis, 0, 3 * sizeof *axis);
    axis[best] = 1;
    return axis;
}

/* (8)-(9): the DCM from a vector along up and one with a horizontal part, and the field [H, Z] it measures. */
static int aligned_dcm(const sepahrs_real up[3], const sepahrs_real across[3], sepahrs_real dcm[9],
                       sepahrs_real field[2])
{
    const sepahrs_real *args[2];
    sepahrs_real *res[2];
    args[0] = up;
    args[1] = across;
    res[0] = dcm;
    res[1] = field;
    return evaluated(sepahrs_dcm_from_accel_mag, args, res) && isfinite(field[0]) && isfinite(field[1]);
}

/* The attitude set from a DCM in the state's form, if valid. */
static sepahrs_status set_attitude(sepahrs_state *state, const sepahrs_real dcm[9])
{
    sepahrs_attitude form = state->params.attitude;
    sepahrs_real attitude[9];
    converted(dcm, SEPAHRS_ATTITUDE_DCM, form, attitude);
    if (!is_valid_attitude(attitude, form)) {
        return SEPAHRS_SAMPLE_REJECTED;
    }
    copy_attitude(state->attitude, attitude, form);
    return SEPAHRS_OK;
}

/* After an alignment with mag: the heading is known, and the field monitor starts on its
 * reference (the sample's field if estimated, else the given one). */
static void set_heading_aligned(sepahrs_state *state, const sepahrs_real field[2])
{
    const sepahrs_real given[2] = {state->params.field_horizontal, state->params.field_up};
    set_field_reference(state, state->params.estimate_field ? field : given);
    state->heading_aligned = 1;
}

/* An empty correction interval: its sums 0. */
static void clear_interval_sums(sepahrs_state *state)
{
    memset(state->monitor + SEPAHRS_MONITOR_INTERVAL_SUMS, 0,
           (SEPAHRS_SAMPLE_MEMORY_SIZE - SEPAHRS_SAMPLE_MEMORY_INTERVAL_SUMS) * sizeof *state->monitor);
}

/* The filter at rest on the first sample: low-pass output = acc and its rate 0, an empty interval, rest
 * detector on (rate, acc); the bias is 0 from sepahrs_init. */
static void start_filter(sepahrs_state *state, const sepahrs_real rate[3], const sepahrs_real acc[3])
{
    memcpy(state->monitor + SEPAHRS_MONITOR_ACC_LOWPASS, acc, 3 * sizeof *acc);
    memset(state->monitor + SEPAHRS_MONITOR_ACC_LOWPASS + 3, 0, 3 * sizeof *acc);
    clear_interval_sums(state);
    memcpy(state->monitor + SEPAHRS_MONITOR_GYR_LP, rate, 3 * sizeof *rate);
    memcpy(state->monitor + SEPAHRS_MONITOR_ACC_LP, acc, 3 * sizeof *acc);
    state->monitor[SEPAHRS_MONITOR_REST_TIME] = 0;
}

/* The first alignment by (8)-(9) from acc and mag (NULL: arbitrary heading), and the filter started. */
static sepahrs_status started(sepahrs_state *state, const sepahrs_real rate[3], const sepahrs_real acc[3],
                              const sepahrs_real *mag)
{
    sepahrs_real axis[3], dcm[9], field[2];
    if (!aligned_dcm(acc, mag != NULL ? mag : perpendicular_axis(acc, axis), dcm, field)
        || set_attitude(state, dcm) != SEPAHRS_OK) {
        return SEPAHRS_SAMPLE_REJECTED;
    }
    start_filter(state, rate, acc);
    if (mag != NULL) {
        set_heading_aligned(state, field);
    }
    state->initialised = 1;
    return SEPAHRS_OK;
}

/* The heading by (8)-(9) about the estimated up, whose column is kept bit for bit (the tilt is kept); the
 * magnetometer is checked again against this up (the sample's step has moved it). MAG_REJECTED (also when
 * the alignment gives no valid attitude) leaves the heading pending; the sample's filter step stays. */
static sepahrs_status heading_aligned_about_up(sepahrs_state *state, const sepahrs_real mag[3])
{
    sepahrs_real buffer[9], up[3], dcm[9], field[2];
    memcpy(up, estimated_up(state, buffer), sizeof up);
    if (!is_mag_informative(&state->params, up, mag) || !aligned_dcm(up, mag, dcm, field)) {
        return SEPAHRS_MAG_REJECTED;
    }
    memcpy(dcm + 6, up, sizeof up);
    if (set_attitude(state, dcm) != SEPAHRS_OK) {
        return SEPAHRS_MAG_REJECTED;
    }
    set_heading_aligned(state, field);
    return SEPAHRS_OK;
}

/* Initialised without a heading so far, and the magnetometer is accepted now. */
static int is_heading_pending(const sepahrs_state *state, sepahrs_status status)
{
    return state->initialised && !state->heading_aligned && !(status & MAG_UNUSABLE);
}

/* The status flags of the kernel's flags vector. */
static sepahrs_status kernel_status(const sepahrs_real flags[SEPAHRS_FLAGS_SIZE])
{
    return (flags[SEPAHRS_FLAGS_ACC_WEIGHT] == 0 ? SEPAHRS_ACC_REJECTED : SEPAHRS_OK)
           | (flags[SEPAHRS_FLAGS_DISTURBED] != 0 ? SEPAHRS_MAG_DISTURBED : SEPAHRS_OK)
           | (flags[SEPAHRS_FLAGS_AT_REST] != 0 ? SEPAHRS_AT_REST : SEPAHRS_OK);
}

/* The prediction of one sample with acc (NULL: invalid, passed as zeros); the latest magnetometer sample is
 * mag if given, else the one carried into this sample's frame. 0 (state unchanged) if the low-pass is not
 * finite (extreme inputs and tau_acc can overflow it). The attitude and the sums are finite by construction:
 * a rotation (a series of a step angle <= 1 rad) of a valid attitude, sums of bounded inputs over a finite
 * interval. The carried magnetometer sample is a rotation of a finite one; if it overflows (components near
 * the largest finite value) the correction finds it not informative and rejects it. */
static int predicted(sepahrs_state *state, const sepahrs_real rate[3], const sepahrs_real *acc,
                     const sepahrs_real *mag, sepahrs_real dt)
{
    sepahrs_attitude form = state->params.attitude;
    int carrying = mag == NULL && state->has_mag_latest;
    const sepahrs_real acc_valid = acc != NULL;
    const sepahrs_real *args[PREDICT_IN_COUNT];
    sepahrs_real attitude[9], memory[SEPAHRS_SAMPLE_MEMORY_SIZE], mag_next[3];
    sepahrs_real *res[PREDICT_OUT_COUNT];
    args[PREDICT_ATTITUDE] = state->attitude;
    args[PREDICT_BIAS] = state->bias;
    args[PREDICT_MEMORY] = state->monitor;
    args[PREDICT_GYR] = rate;
    args[PREDICT_ACC] = acc != NULL ? acc : ZERO_VECTOR;
    args[PREDICT_ACC_VALID] = &acc_valid;
    args[PREDICT_DT] = &dt;
    args[PREDICT_TUNING] = state->tuning;
    args[PREDICT_MAG] = state->mag_latest;
    res[PREDICTED_ATTITUDE] = attitude;
    res[PREDICTED_MEMORY] = memory;
    res[PREDICTED_MAG] = mag_next;
    if (!evaluated(PREDICTION_KERNELS[form][carrying], args, res)
        || !is_finite3(memory + SEPAHRS_SAMPLE_MEMORY_ACC_LOWPASS)
        || !is_finite3(memory + SEPAHRS_SAMPLE_MEMORY_ACC_LOWPASS + 3)) {
        return 0;
    }
    copy_attitude(state->attitude, attitude, form);
    memcpy(state->monitor, memory, sizeof memory);
    if (mag != NULL) {
        memcpy(state->mag_latest, mag, sizeof mag_next);
        state->has_mag_latest = 1;
    } else if (carrying) {
        memcpy(state->mag_latest, mag_next, sizeof mag_next);
    }
    return 1;
}

/* The corrections of the interval that ends with this sample, with its latest magnetometer sample if informative
 * against the predicted up (else SEPAHRS_MAG_REJECTED); the attitude is kept predicted if the result is not a
 * valid state. Starts the next interval. */
static sepahrs_status corrected(sepahrs_state *state)
{
    sepahrs_attitude form = state->params.attitude;
    sepahrs_real buffer[9];
    int mag_rejected = state->has_mag_latest
                       && !is_mag_informative(&state->params, estimated_up(state, buffer), state->mag_latest);
    const sepahrs_real mag_valid = state->has_mag_latest && !mag_rejected;
    const sepahrs_real *args[IN_COUNT];
    sepahrs_real attitude[9], bias[3], monitor[SEPAHRS_MONITOR_SIZE], flags[SEPAHRS_FLAGS_SIZE];
    sepahrs_real *res[OUT_COUNT], interval = state->interval_time;
    refresh_correction_tuning(state, interval);
    args[IN_ATTITUDE] = state->attitude;
    args[IN_BIAS] = state->bias;
    args[IN_MONITOR] = state->monitor;
    args[IN_MAG] = mag_valid ? state->mag_latest : ZERO_VECTOR;
    args[IN_MAG_VALID] = &mag_valid;
    args[IN_DT] = &interval;
    args[IN_TUNING] = state->tuning;
    res[OUT_ATTITUDE] = attitude;
    res[OUT_BIAS] = bias;
    res[OUT_MONITOR] = monitor;
    res[OUT_FLAGS] = flags;
    state->interval_time = 0;
    state->has_mag_latest = 0;
    if (!evaluated(CORRECTION_KERNELS[form][state->params.scheme], args, res) || !is_valid_attitude(attitude, form)
        || !is_finite_sum(bias, 3) || !is_finite_sum(monitor, SEPAHRS_MONITOR_SIZE)) {
        clear_interval_sums(state);
        return SEPAHRS_SAMPLE_REJECTED;
    }
    copy_attitude(state->attitude, attitude, form);
    memcpy(state->bias, bias, sizeof bias);
    memcpy(state->monitor, monitor, sizeof monitor);
    state->correction_status = kernel_status(flags) | (mag_rejected ? SEPAHRS_MAG_REJECTED : SEPAHRS_OK);
    return state->correction_status;
}

/* One sample through the filter: the prediction, then the corrections if the interval is complete. */
static sepahrs_status filtered(sepahrs_state *state, const sepahrs_real rate[3], const sepahrs_real *acc,
                               const sepahrs_real *mag, sepahrs_real dt)
{
    if (!predicted(state, rate, acc, mag, dt)) {
        return SEPAHRS_SAMPLE_REJECTED;
    }
    state->interval_time += dt;
    return state->interval_time < state->params.correction_period ? state->correction_status : corrected(state);
}

sepahrs_status sepahrs_update(sepahrs_state *state, const sepahrs_real gyr[3], const sepahrs_real acc[3],
                              const sepahrs_real *mag, sepahrs_real dt)
{
    sepahrs_real rate[3];
    sepahrs_status status;
    const sepahrs_real *acc_used, *mag_used;
    if (!state->configured) {
        return SEPAHRS_ERROR_PARAMS;
    }
    if (!is_timing_valid(dt, state->params.dt_max)) {
        return SEPAHRS_SAMPLE_REJECTED | initialisation_flag(state);
    }
    refresh_sample_tuning(state, dt);
    status = clipped_rate(state, gyr, dt, rate);
    if (status & SEPAHRS_SAMPLE_REJECTED) {
        return status | initialisation_flag(state);
    }
    status |= acc_assessment(&state->params, acc);
    status |= mag_assessment(state, status & SEPAHRS_ACC_REJECTED, acc, mag);
    acc_used = (status & SEPAHRS_ACC_REJECTED) ? NULL : acc;
    mag_used = (status & MAG_UNUSABLE) ? NULL : mag;
    if (!state->initialised) {
        if (acc_used != NULL) {
            status |= started(state, rate, acc, mag_used);
        }
    } else {
        int heading_pending = is_heading_pending(state, status);
        status |= filtered(state, rate, acc_used, heading_pending ? NULL : mag_used, dt);
        if (heading_pending && !(status & SEPAHRS_SAMPLE_REJECTED)) {
            status |= heading_aligned_about_up(state, mag);
        }
    }
    return status | initialisation_flag(state);
}

sepahrs_status sepahrs_update_batch(sepahrs_state *state, size_t n, const sepahrs_real *gyr, const sepahrs_real *acc,
                                    const sepahrs_real *mag, const sepahrs_real *dt,
                                    sepahrs_real *out_quaternion, sepahrs_status *out_status)
{
    sepahrs_status any = SEPAHRS_OK;
    size_t k;
    for (k = 0; k < n; ++k) {
        const sepahrs_real *mag_row = mag != NULL ? mag + 3 * k : NULL;
        sepahrs_status status = sepahrs_update(state, gyr + 3 * k, acc + 3 * k, mag_row, dt[k]);
        if (out_quaternion != NULL) {
            sepahrs_get_quaternion(state, out_quaternion + 4 * k);
        }
        if (out_status != NULL) {
            out_status[k] = status;
        }
        any |= status;
    }
    return any;
}

void sepahrs_get_quaternion(const sepahrs_state *state, sepahrs_real quaternion[4])
{
    converted(state->attitude, state->params.attitude, SEPAHRS_ATTITUDE_QUATERNION, quaternion);
}

void sepahrs_get_dcm(const sepahrs_state *state, sepahrs_real dcm[9])
{
    converted(state->attitude, state->params.attitude, SEPAHRS_ATTITUDE_DCM, dcm);
}

void sepahrs_get_euler(const sepahrs_state *state, sepahrs_real euler[3])
{
    sepahrs_real dcm[9];
    const sepahrs_real *args[1];
    sepahrs_real *res[1];
    sepahrs_get_dcm(state, dcm);
    args[0] = dcm;
    res[0] = euler;
    (void)evaluated(sepahrs_euler_from_dcm, args, res);
}

void sepahrs_get_bias(const sepahrs_state *state, sepahrs_real bias[3])
{
    memcpy(bias, state->bias, sizeof state->bias);
}
