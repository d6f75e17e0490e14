/*
 * sepahrs: the C99 runtime over the generated kernels (see sepahrs.h).
 * runtime/python_backend.py (backend "python") mirrors every function here, so both
 * take the same decisions from the same arithmetic.
 */
#include "sepahrs.h"

#include <math.h>
#include <string.h>

#ifdef SEPAHRS_FLOAT
#include "sepahrs_kernels_float.h"
#define REAL_EXP expf
#define REAL_SQRT sqrtf
#define REAL_FABS fabsf
#else
#include "sepahrs_kernels_double.h"
#define REAL_EXP exp
#define REAL_SQRT sqrt
#define REAL_FABS fabs
#endif

/* Every generated kernel has CasADi's signature; none needs work memory (SZ_IW = SZ_W = 0). */
typedef int (*kernel_function)(const casadi_real **arg, casadi_real **res, casadi_int *iw, casadi_real *w, int mem);

/* Below this squared norm a vector counts as zero (the kernels' TINY_SQUARED_NORM). */
#define TINY_SQUARED_NORM ((sepahrs_real)1e-24)
/* Accepted deviation of a kernel result's squared norm from ATTITUDE_SQUARED_NORM. */
#define ATTITUDE_NORM_TOLERANCE ((sepahrs_real)0.25)

#define SCHEME_COUNT 3
#define ATTITUDE_COUNT 2
#define MAG_UNUSABLE (SEPAHRS_MAG_MISSING | SEPAHRS_MAG_REJECTED)

/* The inputs of the update kernels in their argument order; each kernel takes a subset, in this order. */
enum { IN_ATTITUDE, IN_GYR, IN_ACC, IN_MAG, IN_DT, IN_GAIN_ACC, IN_GAIN_MAG, IN_GRAVITY, IN_H, IN_Z, IN_COUNT };
#define INPUT(i) (1u << (i))
#define PREDICT_INPUTS (INPUT(IN_ATTITUDE) | INPUT(IN_GYR) | INPUT(IN_DT))
#define UPDATE_6D_INPUTS (PREDICT_INPUTS | INPUT(IN_ACC) | INPUT(IN_GAIN_ACC) | INPUT(IN_GRAVITY))
#define UPDATE_9D_INPUTS ((1u << IN_COUNT) - 1u)

/* The per-sample steps: prediction, 6D update, then the 9D update of each scheme in sepahrs_scheme order. */
enum { STEP_PREDICT, STEP_6D, STEP_9D, STEP_COUNT = STEP_9D + SCHEME_COUNT };

static const unsigned STEP_INPUTS[STEP_COUNT] = {
    PREDICT_INPUTS, UPDATE_6D_INPUTS, UPDATE_9D_INPUTS, UPDATE_9D_INPUTS, UPDATE_9D_INPUTS
};

/* [attitude form][step]; NULL: the scheme does not exist for the form. */
static const kernel_function STEP_KERNELS[ATTITUDE_COUNT][STEP_COUNT] = {
    {sepahrs_predict_dcm, sepahrs_update_dcm_6d,
     sepahrs_update_dcm_unseparated, sepahrs_update_dcm_columns, sepahrs_update_dcm_orthogonal},
    {sepahrs_predict_quaternion, sepahrs_update_quaternion_6d,
     sepahrs_update_quaternion_unseparated, NULL, sepahrs_update_quaternion_orthogonal},
};

/* [from]: the kernel converting an attitude of that form into the other form. */
static const kernel_function CONVERSIONS[ATTITUDE_COUNT] = {sepahrs_quaternion_from_dcm, sepahrs_dcm_from_quaternion};

/* Stored entries of each attitude form, and their squared norm (3 for an orthonormal DCM, 1 for a unit quaternion). */
static const size_t ATTITUDE_SIZE[ATTITUDE_COUNT] = {9, 4};
static const sepahrs_real ATTITUDE_SQUARED_NORM[ATTITUDE_COUNT] = {3, 1};

static int is_finite_vector(const sepahrs_real *v, size_t n)
{
    size_t i;
    for (i = 0; i < n; ++i) {
        if (!isfinite(v[i])) {
            return 0;
        }
    }
    return 1;
}

/* Every |v_i| <= bound (NaN fails). */
static int is_bounded_vector(const sepahrs_real *v, size_t n, sepahrs_real bound)
{
    size_t i;
    for (i = 0; i < n; ++i) {
        if (!(REAL_FABS(v[i]) <= bound)) {
            return 0;
        }
    }
    return 1;
}

static sepahrs_real dot(const sepahrs_real *a, const sepahrs_real *b, size_t n)
{
    sepahrs_real sum = 0;
    size_t i;
    for (i = 0; i < n; ++i) {
        sum += a[i] * b[i];
    }
    return sum;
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

static int evaluated(kernel_function kernel, const sepahrs_real **args, sepahrs_real **res)
{
    return kernel(args, res, NULL, NULL, 0) == 0;
}

/* Finite and of the form's squared norm: NaN, inf and columns collapsed by overflow fail. */
static int is_valid_attitude(const sepahrs_real *x, sepahrs_attitude form)
{
    sepahrs_real squared_norm = dot(x, x, ATTITUDE_SIZE[form]);
    return REAL_FABS(squared_norm - ATTITUDE_SQUARED_NORM[form]) <= ATTITUDE_NORM_TOLERANCE;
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

static int are_params_valid(const sepahrs_params *p)
{
    int scheme_exists = (unsigned)p->scheme < SCHEME_COUNT && (unsigned)p->attitude < ATTITUDE_COUNT
                        && STEP_KERNELS[p->attitude][STEP_9D + p->scheme] != NULL;
    int gains_valid = p->use_raw_gains ? is_bounded_vector(p->gain_acc, 9, 1) && is_bounded_vector(p->gain_mag, 9, 1)
                                       : is_positive(p->tau_acc) && is_positive(p->tau_mag);
    int field_valid = p->estimate_field
                      || (isfinite(p->field_horizontal) && p->field_horizontal > 0 && isfinite(p->field_up));
    return scheme_exists && gains_valid && field_valid && isfinite(p->gravity) && p->gravity > 0
           && is_positive(p->acc_rejection) && p->mag_min_horizontal >= 0 && p->mag_min_horizontal < 1
           && is_positive(p->gyr_saturation) && is_positive(p->dt_max);
}

void sepahrs_default_params(sepahrs_params *params)
{
    memset(params, 0, sizeof *params);
    params->scheme = SEPAHRS_SCHEME_ORTHOGONAL;
    params->attitude = SEPAHRS_ATTITUDE_DCM;
    params->tau_acc = (sepahrs_real)3.0;
    params->tau_mag = (sepahrs_real)9.0;
    params->estimate_field = 1;
    params->gravity = (sepahrs_real)9.81;
    params->acc_rejection = (sepahrs_real)0.5;
    params->mag_min_horizontal = (sepahrs_real)0.1;
    params->gyr_saturation = (sepahrs_real)34.9;
    params->dt_max = (sepahrs_real)1.0;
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
        state->field_horizontal = params->field_horizontal;
        state->field_up = params->field_up;
    }
    if (params->use_raw_gains) {
        memcpy(state->gain_acc, params->gain_acc, sizeof state->gain_acc);
        memcpy(state->gain_mag, params->gain_mag, sizeof state->gain_mag);
    }
    state->configured = 1;
    return SEPAHRS_OK;
}

static sepahrs_status initialisation_flag(const sepahrs_state *state)
{
    return state->initialised ? SEPAHRS_OK : SEPAHRS_NOT_INITIALISED;
}

static int is_timing_valid(sepahrs_real dt, sepahrs_real dt_max)
{
    return dt > 0 && dt <= dt_max && isfinite(dt);
}

/* gyr clipped to +-limit; SEPAHRS_GYR_SATURATED if a component was beyond. */
static sepahrs_status clipped_rate(const sepahrs_real gyr[3], sepahrs_real limit, sepahrs_real rate[3])
{
    sepahrs_status status = SEPAHRS_OK;
    size_t i;
    for (i = 0; i < 3; ++i) {
        rate[i] = gyr[i] > limit ? limit : (gyr[i] < -limit ? -limit : gyr[i]);
        if (rate[i] != gyr[i]) {
            status = SEPAHRS_GYR_SATURATED;
        }
    }
    return status;
}

/* Finite, neither zero nor overflowing |a|^2, and |a| within acc_rejection of g (relative). */
static sepahrs_status acc_assessment(const sepahrs_params *p, const sepahrs_real acc[3])
{
    sepahrs_real squared_norm;
    if (!is_finite_vector(acc, 3)) {
        return SEPAHRS_ACC_REJECTED;
    }
    squared_norm = dot(acc, acc, 3);
    if (!(squared_norm > TINY_SQUARED_NORM) || !isfinite(squared_norm)
        || !(REAL_FABS(REAL_SQRT(squared_norm) / p->gravity - 1) <= p->acc_rejection)) {
        return SEPAHRS_ACC_REJECTED;
    }
    return SEPAHRS_OK;
}

/* The sine of the angle between mag and acc above mag_min_horizontal: |a x m|^2 > s^2 |a|^2 |m|^2. */
static int is_mag_informative(const sepahrs_params *p, const sepahrs_real acc[3], const sepahrs_real mag[3])
{
    sepahrs_real normal[3];
    cross(acc, mag, normal);
    return dot(normal, normal, 3)
           > p->mag_min_horizontal * p->mag_min_horizontal * dot(acc, acc, 3) * dot(mag, mag, 3);
}

static sepahrs_status sensor_assessment(const sepahrs_params *p, const sepahrs_real acc[3], const sepahrs_real *mag)
{
    sepahrs_status acc_status = acc_assessment(p, acc);
    if (mag == NULL || !is_finite_vector(mag, 3)) {
        return acc_status | SEPAHRS_MAG_MISSING;
    }
    if (acc_status == SEPAHRS_OK && !is_mag_informative(p, acc, mag)) {
        return SEPAHRS_MAG_REJECTED;
    }
    return acc_status;
}

/* Initialised without a heading so far, and the magnetometer is accepted now. */
static int is_heading_pending(const sepahrs_state *state, sepahrs_status status)
{
    return state->initialised && !state->heading_aligned
           && !(status & (SEPAHRS_ACC_REJECTED | MAG_UNUSABLE));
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

/* (8)-(9): the attitude from a vector along up (the accelerometer, or the estimated up) and mag
 * (NULL: arbitrary heading), and the field reference if estimated. */
static sepahrs_status aligned(sepahrs_state *state, const sepahrs_real up[3], const sepahrs_real *mag)
{
    sepahrs_attitude form = state->params.attitude;
    sepahrs_real axis[3], dcm[9], field[2], attitude[9];
    const sepahrs_real *args[2];
    sepahrs_real *res[2];
    args[0] = up;
    args[1] = mag != NULL ? mag : perpendicular_axis(up, axis);
    res[0] = dcm;
    res[1] = field;
    if (!evaluated(sepahrs_dcm_from_accel_mag, args, res) || !is_finite_vector(field, 2)) {
        return SEPAHRS_SAMPLE_REJECTED;
    }
    converted(dcm, SEPAHRS_ATTITUDE_DCM, form, attitude);
    if (!is_valid_attitude(attitude, form)) {
        return SEPAHRS_SAMPLE_REJECTED;
    }
    memcpy(state->attitude, attitude, ATTITUDE_SIZE[form] * sizeof *attitude);
    if (mag != NULL && state->params.estimate_field) {
        state->field_horizontal = field[0];
        state->field_up = field[1];
    }
    state->initialised = 1;
    state->heading_aligned = mag != NULL;
    return SEPAHRS_OK;
}

/* The heading by (8)-(9) about the estimated up: the tilt is kept. */
static sepahrs_status heading_aligned_about_up(sepahrs_state *state, const sepahrs_real mag[3])
{
    sepahrs_real dcm[9];
    sepahrs_get_dcm(state, dcm);
    return aligned(state, dcm + 6, mag);
}

static sepahrs_real gain_for(sepahrs_real dt, sepahrs_real tau)
{
    return 1 - REAL_EXP(-dt / tau);
}

static void set_scaled_identity(sepahrs_real K[9], sepahrs_real k)
{
    memset(K, 0, 9 * sizeof *K);
    K[0] = k;
    K[4] = k;
    K[8] = k;
}

/* K = k I, k = 1 - exp(-dt / tau), recomputed only when dt changes. */
static void refresh_gains(sepahrs_state *state, sepahrs_real dt)
{
    if (state->params.use_raw_gains || dt == state->gain_dt) {
        return;
    }
    set_scaled_identity(state->gain_acc, gain_for(dt, state->params.tau_acc));
    set_scaled_identity(state->gain_mag, gain_for(dt, state->params.tau_mag));
    state->gain_dt = dt;
}

static int chosen_step(sepahrs_scheme scheme, sepahrs_status status)
{
    if (status & SEPAHRS_ACC_REJECTED) {
        return STEP_PREDICT;
    }
    if (status & MAG_UNUSABLE) {
        return STEP_6D;
    }
    return STEP_9D + (int)scheme;
}

/* One kernel step; the state keeps its attitude if the result is not a valid attitude. */
static sepahrs_status stepped(sepahrs_state *state, int step, const sepahrs_real rate[3], const sepahrs_real acc[3],
                              const sepahrs_real *mag, sepahrs_real dt)
{
    sepahrs_attitude form = state->params.attitude;
    const sepahrs_real *inputs[IN_COUNT] = {
        [IN_ATTITUDE] = state->attitude, [IN_GYR] = rate, [IN_ACC] = acc, [IN_MAG] = mag, [IN_DT] = &dt,
        [IN_GAIN_ACC] = state->gain_acc, [IN_GAIN_MAG] = state->gain_mag, [IN_GRAVITY] = &state->params.gravity,
        [IN_H] = &state->field_horizontal, [IN_Z] = &state->field_up,
    };
    const sepahrs_real *args[IN_COUNT];
    sepahrs_real next[9];
    sepahrs_real *res[1];
    size_t i, n = 0;
    refresh_gains(state, dt);
    for (i = 0; i < IN_COUNT; ++i) {
        if (STEP_INPUTS[step] & INPUT(i)) {
            args[n++] = inputs[i];
        }
    }
    res[0] = next;
    if (!evaluated(STEP_KERNELS[form][step], args, res) || !is_valid_attitude(next, form)) {
        return SEPAHRS_SAMPLE_REJECTED;
    }
    memcpy(state->attitude, next, ATTITUDE_SIZE[form] * sizeof *next);
    return SEPAHRS_OK;
}

sepahrs_status sepahrs_update(sepahrs_state *state, const sepahrs_real gyr[3], const sepahrs_real acc[3],
                              const sepahrs_real *mag, sepahrs_real dt)
{
    sepahrs_real rate[3];
    sepahrs_status status;
    if (!state->configured) {
        return SEPAHRS_ERROR_PARAMS;
    }
    if (!is_timing_valid(dt, state->params.dt_max) || !is_finite_vector(gyr, 3)) {
        return SEPAHRS_SAMPLE_REJECTED | initialisation_flag(state);
    }
    status = clipped_rate(gyr, state->params.gyr_saturation, rate) | sensor_assessment(&state->params, acc, mag);
    if (!state->initialised) {
        if (!(status & SEPAHRS_ACC_REJECTED)) {
            status |= aligned(state, acc, (status & MAG_UNUSABLE) ? NULL : mag);
        }
    } else if (is_heading_pending(state, status)) {
        status |= stepped(state, STEP_6D, rate, acc, mag, dt);
        if (!(status & SEPAHRS_SAMPLE_REJECTED)) {
            status |= heading_aligned_about_up(state, mag);
        }
    } else {
        status |= stepped(state, chosen_step(state->params.scheme, status), rate, acc, mag, dt);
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
