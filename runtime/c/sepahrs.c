/*
 * sepahrs: the C99 runtime over the generated kernels (see sepahrs.h): the per-sample state machine.
 * Every formula is a generated kernel; this file checks the call's inputs, picks the kernels, keeps
 * a kernel's result when it says it is valid, and keeps time. runtime/python_backend.py is its twin.
 */
#include "sepahrs.h"

#include <math.h>
#include <stdint.h>
#include <string.h>

#if defined(__FINITE_MATH_ONLY__) && __FINITE_MATH_ONLY__
#error "sepahrs needs IEEE NaN and inf (its input checks and kernels test for them): compile without -ffast-math or -ffinite-math-only"
#endif

/* The finiteness tests read the bit pattern, so that no floating-point option can fold them away (with
 * -funsafe-math-optimizations or -fassociative-math, (x - x) + (y - y) == 0 became true for a NaN): an IEEE
 * value is inf or NaN exactly when its exponent bits are all ones. */
#ifdef SEPAHRS_FLOAT
typedef uint32_t real_bits;
#define EXPONENT_BITS ((real_bits)0x7F800000u)
#else
typedef uint64_t real_bits;
#define EXPONENT_BITS ((real_bits)UINT64_C(0x7FF0000000000000))
#endif
/* sepahrs_real is IEEE binary32 (float) or binary64 (double): the size of its bit pattern. */
typedef char sepahrs_real_has_the_bits_size[sizeof(real_bits) == sizeof(sepahrs_real) ? 1 : -1];

/* The attitude of a state without parameters: the identity. */
static const sepahrs_real IDENTITY_QUATERNION[4] = {1, 0, 0, 0};
static const sepahrs_real IDENTITY_DCM[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};

/* The estimate's halves, and the spare ones a kernel writes into. */
static const sepahrs_motion *motion(const sepahrs_state *state)
{
    return &state->motion[state->current_motion];
}

static const sepahrs_memory *memory(const sepahrs_state *state)
{
    return &state->memory[state->current_memory];
}

static sepahrs_motion *spare_motion(sepahrs_state *state)
{
    return &state->motion[!state->current_motion];
}

static sepahrs_memory *spare_memory(sepahrs_state *state)
{
    return &state->memory[!state->current_memory];
}

/* A kernel's result, written into the spare motion (and memory, if it wrote one), becomes the estimate if it
 * is a valid state; its status flags. */
static sepahrs_status adopted(sepahrs_state *state, const sepahrs_outcome *outcome, int wrote_memory)
{
    if (outcome->valid[0] != 0) {
        state->current_motion = !state->current_motion;
        state->current_memory ^= wrote_memory;
    }
    return (sepahrs_status)outcome->status[0];
}

/* After a kernel that set the attitude (not by a step): the DCM's quaternion the getters read (the quaternion
 * form's kernels set it themselves). */
static void quaternion_set(sepahrs_state *state)
{
    sepahrs_motion *current = &state->motion[state->current_motion];
    if (state->params.attitude == SEPAHRS_ATTITUDE_DCM) {
        sepahrs_quaternion_from_dcm(current->attitude, current->quaternion);
    }
}

/* A kernel's memory alone, written into the spare memory, becomes the estimate's if it is a valid state. */
static sepahrs_status adopted_memory(sepahrs_state *state, const sepahrs_outcome *outcome)
{
    state->current_memory ^= outcome->valid[0] != 0;
    return (sepahrs_status)outcome->status[0];
}

static int is_finite(sepahrs_real x)
{
    real_bits bits;
    memcpy(&bits, &x, sizeof bits);
    return (bits & EXPONENT_BITS) != EXPONENT_BITS;
}

static int is_finite3(const sepahrs_real v[3])
{
    return is_finite(v[0]) && is_finite(v[1]) && is_finite(v[2]);
}

static int is_timing_valid(sepahrs_real dt, sepahrs_real dt_max)
{
    return dt > 0 && dt <= dt_max && is_finite(dt);
}

/* 1 if this build tells NaN and inf from finite values as the runtime and the kernels need: a NaN, an inf and a
 * -inf the compiler cannot see through (volatile) are not finite by the runtime's own tests and a finite value
 * is, and they compare as IEEE says (NaN unequal to itself and unordered, inf not below inf), which the kernels'
 * tests (|x| <= limit, a sum < inf) rely on. Only this file's compiler options are seen here; the generated
 * files stop at compile time under -ffast-math or -ffinite-math-only (their #error). */
static int is_ieee_build(void)
{
    volatile sepahrs_real volatile_nan = (sepahrs_real)NAN, volatile_inf = (sepahrs_real)INFINITY, volatile_one = 1;
    const sepahrs_real not_a_number = volatile_nan, infinity = volatile_inf, one = volatile_one;
    const sepahrs_real finite_values[3] = {one, -one, 0}, with_nan[3] = {one, not_a_number, one};
    const sepahrs_real with_inf[3] = {infinity, 0, one}, with_minus_inf[3] = {one, one, -infinity};
    int finite_tests = is_finite3(finite_values) && !is_finite3(with_nan) && !is_finite3(with_inf) &&
                       !is_finite3(with_minus_inf) && is_timing_valid(one, infinity) &&
                       !is_timing_valid(infinity, infinity) && !is_timing_valid(not_a_number, infinity);
    int comparisons = not_a_number != not_a_number && !(not_a_number == not_a_number) &&
                      !(not_a_number < infinity) && !(not_a_number <= one) && !(not_a_number >= -one) &&
                      !(infinity < infinity) && one < infinity && -infinity < one;
    return finite_tests && comparisons;
}

static sepahrs_status initialisation_flag(const sepahrs_state *state)
{
    return state->initialised ? SEPAHRS_OK : SEPAHRS_NOT_INITIALISED;
}

sepahrs_status sepahrs_init(sepahrs_state *state, const sepahrs_params *params)
{
    memset(state, 0, sizeof *state);
    state->params = *params;
    if (!is_ieee_build()) { /* the input checks would let NaN into the state: refuse to run */
        return SEPAHRS_ERROR_BUILD;
    }
    if (sepahrs_params_problem(params) != NULL) {
        return SEPAHRS_ERROR_PARAMS;
    }
    state->kernels = sepahrs_filter_kernels_of(params->attitude, params->scheme);
    if (state->kernels == NULL || (params->mag_calibration && state->kernels->calibrate == NULL)) {
        state->kernels = NULL;
        return SEPAHRS_ERROR_PARAMS;
    }
    state->kernels->reset(params, &state->motion[0], &state->memory[0]);
    return SEPAHRS_OK;
}

/* The magnetometer channel, in the forms that run it in a kernel of its own, with the tuning of the time since its
 * last run; the flags of a valid run are held until the next. */
static sepahrs_status heading_corrected(sepahrs_state *state)
{
    sepahrs_outcome outcome;
    sepahrs_status status;
    if (state->heading_tuning.interval[0] != memory(state)->heading_interval[0]) {
        sepahrs_filter_correction_tuning(&state->params, memory(state)->heading_interval[0], &state->heading_tuning);
    }
    state->kernels->correct_heading(&state->params, &state->heading_tuning, motion(state), memory(state),
                                    spare_motion(state), spare_memory(state), &outcome);
    status = adopted(state, &outcome, 1);
    if (outcome.valid[0] != 0) {
        state->heading_status = status;
    }
    return status;
}

/* The corrections of the interval that ends with this sample; on an invalid result the prediction is kept
 * and the next interval starts. */
static sepahrs_status corrected(sepahrs_state *state)
{
    sepahrs_outcome outcome;
    sepahrs_status status;
    if (state->correction_tuning.interval[0] != state->interval_time) {
        sepahrs_filter_correction_tuning(&state->params, state->interval_time, &state->correction_tuning);
    }
    state->interval_time = 0;
    state->kernels->correct(&state->params, &state->correction_tuning, motion(state), memory(state),
                            spare_motion(state), spare_memory(state), &outcome);
    status = adopted(state, &outcome, 1);
    if (outcome.valid[0] == 0) {
        sepahrs_filter_interval_restarted(motion(state), spare_motion(state));
        state->current_motion = !state->current_motion;
        return status;
    }
    quaternion_set(state);
    if (memory(state)->bias_interval[0] >= state->correction_tuning.bias_update_end[0]) {
        sepahrs_filter_bias_updated(&state->params, &state->correction_tuning, memory(state), spare_memory(state),
                                    &outcome);
        status |= adopted_memory(state, &outcome);
    }
    if (state->params.mag_calibration) { /* on the interval just corrected: the motion of before, now the spare */
        state->kernels->calibrate(&state->params, &state->correction_tuning, spare_motion(state), memory(state),
                                  spare_memory(state), &outcome);
        status |= adopted_memory(state, &outcome);
    }
    state->correction_status = status;
    if (state->kernels->correct_heading != NULL &&
        memory(state)->heading_interval[0] >= state->correction_tuning.heading_update_end[0]) {
        status |= heading_corrected(state);
    }
    return status | state->heading_status;
}

/* The heading's alignment by the sample's magnetometer, about the estimated up. */
static sepahrs_status heading_aligned(sepahrs_state *state, const sepahrs_sample *sample)
{
    sepahrs_outcome outcome;
    sepahrs_status status;
    state->kernels->align_heading(&state->params, sample, motion(state), memory(state), spare_motion(state),
                                  spare_memory(state), &outcome);
    status = adopted(state, &outcome, 1);
    if (outcome.valid[0] != 0) {
        quaternion_set(state);
    }
    return status;
}

/* The attitude (re)started at the sample (the first, or the first after a gap), then the heading aligned if it
 * never was; returns 1 if it started (the sample's accelerometer accepted) and adds the flags to *status. */
static int started(sepahrs_state *state, const sepahrs_sample *sample, sepahrs_status *status)
{
    sepahrs_outcome outcome;
    state->kernels->start(&state->params, sample, motion(state), memory(state), spare_motion(state),
                          spare_memory(state), &outcome);
    *status |= adopted(state, &outcome, 1);
    if (outcome.valid[0] == 0) {
        return 0;
    }
    quaternion_set(state);
    *status |= state->initialised ? SEPAHRS_RESTARTED : SEPAHRS_OK;
    state->initialised = 1;
    state->unobserved_time = 0;
    state->interval_time = 0;
    state->correction_status = state->heading_status = SEPAHRS_OK;
    if (memory(state)->heading_aligned[0] == 0 && sample->mag_valid[0] != 0) {
        *status |= heading_aligned(state, sample);
    }
    return 1;
}

/* A sample after the first: the prediction, the corrections if the interval is complete, and the heading's
 * alignment while it is pending; the time of a rejected or saturated prediction counts toward a gap. */
static sepahrs_status filtered(sepahrs_state *state, const sepahrs_sample *sample)
{
    const sepahrs_filter_kernels *kernels = state->kernels;
    int heading_pending = memory(state)->heading_aligned[0] == 0;
    sepahrs_outcome outcome;
    sepahrs_status status;
    if (state->sample_tuning.dt[0] != sample->dt[0]) {
        sepahrs_filter_sample_tuning(&state->params, sample->dt[0], &state->sample_tuning);
    }
    kernels->predict(&state->params, &state->sample_tuning, sample, motion(state), memory(state), spare_motion(state),
                     &outcome);
    status = adopted(state, &outcome, 0);
    if (status & (SEPAHRS_SAMPLE_REJECTED | SEPAHRS_GYR_SATURATED)) {
        state->unobserved_time += sample->dt[0];
    } else if (state->unobserved_time < state->params.gap_time) {
        state->unobserved_time = 0; /* a gap stays one until a restart */
    }
    if (outcome.valid[0] == 0) {
        return status;
    }
    state->interval_time += sample->dt[0];
    status |= state->interval_time < state->sample_tuning.interval_end[0]
                  ? state->correction_status | state->heading_status
                  : corrected(state);
    if (heading_pending && sample->mag_valid[0] != 0 && !(status & SEPAHRS_SAMPLE_REJECTED)) {
        status |= heading_aligned(state, sample);
    }
    return status;
}

sepahrs_status sepahrs_update(sepahrs_state *state, const sepahrs_real gyr[3], const sepahrs_real acc[3],
                              const sepahrs_real *mag, sepahrs_real dt)
{
    sepahrs_sample sample;
    sepahrs_status status;
    if (state->kernels == NULL) { /* not configured: a failed init or a zeroed struct */
        return is_ieee_build() ? SEPAHRS_ERROR_PARAMS : SEPAHRS_ERROR_BUILD;
    }
    if (!is_timing_valid(dt, state->params.dt_max) || !is_finite3(gyr)) {
        if (state->initialised && dt > 0 && is_finite(dt)) {
            state->unobserved_time += dt;
        }
        return SEPAHRS_SAMPLE_REJECTED | initialisation_flag(state);
    }
    memcpy(sample.gyr, gyr, sizeof sample.gyr);
    memcpy(sample.acc, acc, sizeof sample.acc);
    sample.mag_valid[0] = mag != NULL && is_finite3(mag);
    if (sample.mag_valid[0] != 0) {
        memcpy(sample.mag, mag, sizeof sample.mag);
    } else {
        memset(sample.mag, 0, sizeof sample.mag);
    }
    sample.dt[0] = dt;
    status = sample.mag_valid[0] != 0 ? SEPAHRS_OK : SEPAHRS_MAG_MISSING;
    if (state->initialised && dt >= state->params.gap_time) { /* a jump in the timestamps: a gap itself */
        state->unobserved_time += dt;
    }
    if (!state->initialised) {
        started(state, &sample, &status);
        return status | initialisation_flag(state);
    }
    if (state->unobserved_time >= state->params.gap_time && started(state, &sample, &status)) {
        return status;
    }
    return status | filtered(state, &sample);
}

/* 1 if the state keeps a 6D attitude of its own (sepahrs_get_quaternion_6d's SEPAHRS_OK). */
static int keeps_6d(const sepahrs_state *state)
{
    return state->kernels != NULL && state->params.attitude == SEPAHRS_ATTITUDE_HEADING_OFFSET;
}

sepahrs_status sepahrs_update_batch(sepahrs_state *state, size_t n, const sepahrs_real *restrict gyr,
                                    const sepahrs_real *restrict acc, const sepahrs_real *restrict mag,
                                    const sepahrs_real *restrict dt, sepahrs_real *restrict out_quaternion,
                                    sepahrs_real *restrict out_quaternion_6d, sepahrs_real *restrict out_bias,
                                    sepahrs_status *restrict out_status)
{
    /* inputs missing, or a 6D output the form has none for: every sample refused, the state kept */
    int refused = gyr == NULL || acc == NULL || dt == NULL || (out_quaternion_6d != NULL && !keeps_6d(state));
    sepahrs_status any = SEPAHRS_OK;
    size_t k;
    for (k = 0; k < n; ++k) {
        const sepahrs_real *mag_row = mag != NULL ? mag + 3 * k : NULL;
        sepahrs_status status = refused ? SEPAHRS_ERROR_PARAMS
                                        : sepahrs_update(state, gyr + 3 * k, acc + 3 * k, mag_row, dt[k]);
        if (out_quaternion != NULL) {
            sepahrs_get_quaternion(state, out_quaternion + 4 * k);
        }
        if (out_quaternion_6d != NULL) {
            sepahrs_get_quaternion_6d(state, out_quaternion_6d + 4 * k);
        }
        if (out_bias != NULL) {
            sepahrs_get_bias(state, out_bias + 3 * k);
        }
        if (out_status != NULL) {
            out_status[k] = status;
        }
        any |= status;
    }
    return any;
}

/* The conversions of the outputs from ENU into each frame, by sepahrs_frame (ENU's: none). */
typedef struct {
    void (*quaternion)(const sepahrs_real q[4], sepahrs_real q_frame[4]);
    void (*dcm)(const sepahrs_real C[9], sepahrs_real C_frame[9]);
} frame_conversions;
static const frame_conversions FRAMES[3] = {
    {NULL, NULL}, {sepahrs_quaternion_in_ned, sepahrs_dcm_in_ned}, {sepahrs_quaternion_in_nwu, sepahrs_dcm_in_nwu},
};

/* A quaternion body -> ENU given in the params' frame. */
static void quaternion_in_frame(const sepahrs_state *state, const sepahrs_real enu[4], sepahrs_real quaternion[4])
{
    if (state->kernels == NULL || state->params.frame == SEPAHRS_FRAME_ENU) {
        memcpy(quaternion, enu, 4 * sizeof *quaternion);
    } else {
        FRAMES[state->params.frame].quaternion(enu, quaternion);
    }
}

void sepahrs_get_quaternion(const sepahrs_state *state, sepahrs_real quaternion[4])
{
    quaternion_in_frame(state, state->kernels != NULL ? motion(state)->quaternion : IDENTITY_QUATERNION, quaternion);
}

sepahrs_status sepahrs_get_quaternion_6d(const sepahrs_state *state, sepahrs_real quaternion[4])
{
    if (!keeps_6d(state)) {
        memcpy(quaternion, IDENTITY_QUATERNION, sizeof IDENTITY_QUATERNION);
        return SEPAHRS_ERROR_PARAMS;
    }
    quaternion_in_frame(state, motion(state)->attitude, quaternion); /* entries 0-3: the 6D quaternion */
    return SEPAHRS_OK;
}

/* The DCM C_{ENU->b}. */
static void dcm_in_enu(const sepahrs_state *state, sepahrs_real dcm[9])
{
    if (state->kernels == NULL) {
        memcpy(dcm, IDENTITY_DCM, sizeof IDENTITY_DCM);
    } else if (state->params.attitude == SEPAHRS_ATTITUDE_DCM) {
        memcpy(dcm, motion(state)->attitude, 9 * sizeof *dcm);
    } else if (state->params.attitude == SEPAHRS_ATTITUDE_HEADING_OFFSET) { /* column 3: the 6D up, exactly */
        sepahrs_dcm_turned_by(motion(state)->attitude, memory(state)->heading_offset, dcm);
    } else {
        sepahrs_dcm_from_quaternion(motion(state)->quaternion, dcm);
    }
}

void sepahrs_get_dcm(const sepahrs_state *state, sepahrs_real dcm[9])
{
    sepahrs_real enu[9];
    if (state->kernels == NULL || state->params.frame == SEPAHRS_FRAME_ENU) {
        dcm_in_enu(state, dcm);
    } else {
        dcm_in_enu(state, enu);
        FRAMES[state->params.frame].dcm(enu, dcm);
    }
}

void sepahrs_get_euler(const sepahrs_state *state, sepahrs_real euler[3])
{
    sepahrs_real dcm[9];
    dcm_in_enu(state, dcm);
    sepahrs_euler_from_dcm(dcm, euler);
}

void sepahrs_get_euler_zyx(const sepahrs_state *state, sepahrs_real rpy[3])
{
    sepahrs_real quaternion[4];
    sepahrs_get_quaternion(state, quaternion);
    sepahrs_euler_zyx_from_quaternion(quaternion, rpy);
}

void sepahrs_get_bias(const sepahrs_state *state, sepahrs_real bias[3])
{
    memcpy(bias, memory(state)->bias, sizeof memory(state)->bias);
}

int sepahrs_get_field(const sepahrs_state *state, sepahrs_real field[2])
{
    if (state->kernels == NULL || (state->params.estimate_field && memory(state)->heading_aligned[0] == 0)) {
        return 0;
    }
    memcpy(field, memory(state)->field_reference, sizeof memory(state)->field_reference);
    return 1;
}

int sepahrs_get_mag_calibration(const sepahrs_state *state, sepahrs_real hard_iron[3], sepahrs_real soft_iron[9],
                                sepahrs_real *uncertainty)
{
    sepahrs_real largest_std, converged;
    if (state->kernels == NULL) { /* not configured (a failed init, a zeroed struct): no calibration, nothing known */
        memset(hard_iron, 0, 3 * sizeof *hard_iron);
        memcpy(soft_iron, IDENTITY_DCM, sizeof IDENTITY_DCM);
        if (uncertainty != NULL) {
            *uncertainty = (sepahrs_real)INFINITY;
        }
        return 0;
    }
    sepahrs_filter_mag_calibration(&state->params, memory(state), hard_iron, soft_iron, &largest_std, &converged);
    if (uncertainty != NULL) {
        *uncertainty = largest_std;
    }
    return converged != 0;
}

/* The largest relative difference of a soft-iron matrix's lower triangle from its upper one (the one the memory
 * keeps) that is still symmetric: the rounding of a matrix computed in float, and far below any real asymmetry. */
#define SYMMETRY_TOLERANCE ((sepahrs_real)1e-6)

static sepahrs_real magnitude(sepahrs_real x)
{
    return x < 0 ? -x : x;
}

/* 1 if the 3 x 3 matrix W (column-major, W[3 * j + i] = W_ij) is finite, symmetric to SYMMETRY_TOLERANCE of its
 * largest |entry| and positive definite: what W = S^-1 of a real soft iron is (a singular or indefinite W takes some
 * fields to zero or mirrors them: W = 0 rejected every later sample, W = -I turns the heading by 180 deg and the
 * dip over). By Sylvester's criterion a real symmetric matrix is positive definite exactly when its leading
 * principal minors are all positive, so for the symmetric W the memory keeps (the upper triangle, the lower equal
 * to it to the tolerance) the three minors decide. They are computed on W divided by its largest |entry|: a
 * positive factor, which scales the k-th minor by its k-th power and keeps its sign, and which bounds every entry
 * by 1 and so every minor by 6: no overflow for any finite W (a W so ill-conditioned that a minor underflows to 0
 * is refused, as singular to the precision). */
static int is_symmetric_positive_definite(const sepahrs_real W[9])
{
    sepahrs_real largest = 0, u[9];
    int k;
    for (k = 0; k < 9; ++k) {
        if (!is_finite(W[k])) {
            return 0;
        }
        largest = magnitude(W[k]) > largest ? magnitude(W[k]) : largest;
    }
    if (!(largest > 0)) {
        return 0;
    }
    for (k = 0; k < 9; ++k) {
        u[k] = W[k] / largest;
    }
    if (!(magnitude(u[1] - u[3]) <= SYMMETRY_TOLERANCE && magnitude(u[2] - u[6]) <= SYMMETRY_TOLERANCE &&
          magnitude(u[5] - u[7]) <= SYMMETRY_TOLERANCE)) {
        return 0;
    }
    /* the upper triangle: [a b c; b d e; c e f] */
    {
        const sepahrs_real a = u[0], b = u[3], c = u[6], d = u[4], e = u[7], f = u[8];
        const sepahrs_real minor2 = a * d - b * b;
        const sepahrs_real minor3 = a * (d * f - e * e) - b * (b * f - e * c) + c * (b * e - d * c);
        return a > 0 && minor2 > 0 && minor3 > 0;
    }
}

sepahrs_status sepahrs_set_mag_calibration(sepahrs_state *state, const sepahrs_real hard_iron[3],
                                           const sepahrs_real soft_iron[9])
{
    /* the memory's soft_iron is [W11 W22 W33 W12 W13 W23]; soft_iron[3 * j + i] = W[i][j] */
    const sepahrs_real entries[6] = {soft_iron[0], soft_iron[4], soft_iron[8], soft_iron[3], soft_iron[6], soft_iron[7]};
    sepahrs_memory *current = &state->memory[state->current_memory];
    if (state->kernels == NULL || !is_finite3(hard_iron) || !is_symmetric_positive_definite(soft_iron)) {
        return SEPAHRS_ERROR_PARAMS;
    }
    memcpy(current->hard_iron, hard_iron, sizeof current->hard_iron);
    memcpy(current->soft_iron, entries, sizeof current->soft_iron);
    return SEPAHRS_OK;
}

const sepahrs_motion *sepahrs_get_motion(const sepahrs_state *state)
{
    return motion(state);
}

const sepahrs_memory *sepahrs_get_memory(const sepahrs_state *state)
{
    return memory(state);
}

int sepahrs_is_initialised(const sepahrs_state *state)
{
    return state->initialised;
}

size_t sepahrs_state_size(void)
{
    return sizeof(sepahrs_state);
}

/* ---------------------------------------------------------------- the offline smoother */

/* The interval before sample k of the time-reversed recording: the one after it (the last sample: its own). */
static sepahrs_real backward_dt(const sepahrs_real *dt, size_t n, size_t k)
{
    return k + 1 < n ? dt[k + 1] : dt[k];
}

/* The forward pass: its status, ENU quaternion (into out_quaternion) and bias with covariance (work, 9 per
 * sample). */
static sepahrs_status forward_pass(sepahrs_state *pass, size_t n, const sepahrs_real *gyr, const sepahrs_real *acc,
                                   const sepahrs_real *mag, const sepahrs_real *dt, sepahrs_real *work,
                                   sepahrs_real *out_quaternion, sepahrs_status *out_status)
{
    sepahrs_status any = SEPAHRS_OK;
    size_t k;
    for (k = 0; k < n; ++k) {
        out_status[k] = sepahrs_update(pass, gyr + 3 * k, acc + 3 * k, mag != NULL ? mag + 3 * k : NULL, dt[k]);
        any |= out_status[k];
        memcpy(out_quaternion + 4 * k, motion(pass)->quaternion, 4 * sizeof *out_quaternion);
        memcpy(work + SEPAHRS_SMOOTH_WORK_PER_SAMPLE * k, memory(pass)->bias, 3 * sizeof *work);
        memcpy(work + SEPAHRS_SMOOTH_WORK_PER_SAMPLE * k + 3, memory(pass)->bias_covariance, 6 * sizeof *work);
    }
    return any;
}

/* The backward pass over the time-reversed recording, and each sample's bias fused with the forward one's. */
static void backward_pass(sepahrs_state *pass, size_t n, const sepahrs_real *gyr, const sepahrs_real *acc,
                          const sepahrs_real *mag, const sepahrs_real *dt, const sepahrs_real *work,
                          sepahrs_real *out_bias)
{
    size_t k;
    for (k = n; k-- > 0;) {
        const sepahrs_real reversed[3] = {-gyr[3 * k], -gyr[3 * k + 1], -gyr[3 * k + 2]};
        const sepahrs_real *forward = work + SEPAHRS_SMOOTH_WORK_PER_SAMPLE * k;
        sepahrs_update(pass, reversed, acc + 3 * k, mag != NULL ? mag + 3 * k : NULL, backward_dt(dt, n, k));
        sepahrs_smoother_fused_bias(forward, forward + 3, memory(pass)->bias, memory(pass)->bias_covariance,
                                    out_bias + 3 * k);
    }
}

/* The gyroscope integrated with the fused bias from the identity (into out_quaternion_6d), a sample with
 * invalid gyroscope or dt stepped over, and the accelerometer in that frame (work, 3 per sample; weights: the
 * work after them, 1 per sample). */
static void strapdown(const sepahrs_params *params, size_t n, const sepahrs_real *gyr, const sepahrs_real *acc,
                      const sepahrs_real *dt, const sepahrs_real *bias, sepahrs_real *work, sepahrs_real *weights,
                      sepahrs_real *out_quaternion_6d)
{
    sepahrs_real q[4] = {1, 0, 0, 0};
    size_t k;
    for (k = 0; k < n; ++k) {
        if (is_timing_valid(dt[k], params->dt_max) && is_finite3(gyr + 3 * k)) {
            sepahrs_real stepped[4];
            sepahrs_smoother_strapdown_step(q, gyr + 3 * k, bias + 3 * k, dt[k], stepped);
            memcpy(q, stepped, sizeof q);
        }
        memcpy(out_quaternion_6d + 4 * k, q, sizeof q);
        sepahrs_smoother_acc_in_strapdown_frame(params, q, acc + 3 * k, work + 3 * k, weights + k);
    }
}

/* One direction of the zero-phase low-pass over the accelerometer in the strapdown frame, in place; a sample of
 * invalid dt stepped over. */
static void lowpass_pass(const sepahrs_params *params, size_t n, const sepahrs_real *dt, int backward,
                         sepahrs_real y[3], sepahrs_real *acc_strapdown, const sepahrs_real *weights)
{
    sepahrs_real v[3] = {0, 0, 0};
    size_t i;
    for (i = 0; i < n; ++i) {
        size_t k = backward ? n - 1 - i : i;
        sepahrs_real interval = backward ? backward_dt(dt, n, k) : dt[k];
        if (is_timing_valid(interval, params->dt_max)) {
            sepahrs_real y_next[3], v_next[3];
            sepahrs_smoother_lowpass_step(params, interval, y, v, acc_strapdown + 3 * k, weights[k], y_next, v_next);
            memcpy(y, y_next, 3 * sizeof *y);
            memcpy(v, v_next, sizeof v);
        }
        memcpy(acc_strapdown + 3 * k, y, 3 * sizeof *y);
    }
}

/* The low-pass forward, then backward over its output (no lag), from the first valid sample's value at rest. */
static void zero_phase_lowpass(const sepahrs_params *params, size_t n, const sepahrs_real *dt,
                               sepahrs_real *acc_strapdown, const sepahrs_real *weights)
{
    sepahrs_real y[3] = {0, 0, 0};
    size_t k;
    for (k = 0; k < n; ++k) {
        if (weights[k] != 0) {
            memcpy(y, acc_strapdown + 3 * k, sizeof y);
            break;
        }
    }
    lowpass_pass(params, n, dt, 0, y, acc_strapdown, weights);
    lowpass_pass(params, n, dt, 1, y, acc_strapdown, weights);
}

/* The tilt correction accumulated over the low-passed acc (the 6D attitude, over the strapdown one in
 * out_quaternion_6d) and the forward pass's heading about it (over the forward quaternion in out_quaternion),
 * each in the output frame. */
static void tilt_and_heading(const sepahrs_state *pass, size_t n, const sepahrs_real *acc_lowpassed,
                             sepahrs_real *out_quaternion, sepahrs_real *out_quaternion_6d)
{
    sepahrs_real correction[4] = {1, 0, 0, 0};
    size_t k;
    for (k = 0; k < n; ++k) {
        sepahrs_real correction_next[4], q_6d[4], q_9d[4];
        sepahrs_smoother_tilt_corrected(correction, out_quaternion_6d + 4 * k, acc_lowpassed + 3 * k,
                                        correction_next, q_6d);
        memcpy(correction, correction_next, sizeof correction);
        sepahrs_smoother_heading_kept(out_quaternion + 4 * k, q_6d, q_9d);
        quaternion_in_frame(pass, q_9d, out_quaternion + 4 * k);
        quaternion_in_frame(pass, q_6d, out_quaternion_6d + 4 * k);
    }
}

sepahrs_status sepahrs_smooth(const sepahrs_params *params, size_t n, const sepahrs_real *restrict gyr,
                              const sepahrs_real *restrict acc, const sepahrs_real *restrict mag,
                              const sepahrs_real *restrict dt, sepahrs_real *restrict work,
                              sepahrs_real *restrict out_quaternion, sepahrs_real *restrict out_quaternion_6d,
                              sepahrs_real *restrict out_bias, sepahrs_status *restrict out_status)
{
    sepahrs_state pass;
    sepahrs_status any = sepahrs_init(&pass, params);
    if (any != SEPAHRS_OK) {
        return any; /* SEPAHRS_ERROR_PARAMS or SEPAHRS_ERROR_BUILD */
    }
    if (n > 0 && (gyr == NULL || acc == NULL || dt == NULL || work == NULL || out_quaternion == NULL ||
                  out_quaternion_6d == NULL || out_bias == NULL || out_status == NULL)) {
        return SEPAHRS_ERROR_PARAMS;
    }
    any = forward_pass(&pass, n, gyr, acc, mag, dt, work, out_quaternion, out_status);
    sepahrs_init(&pass, params);
    backward_pass(&pass, n, gyr, acc, mag, dt, work, out_bias);
    /* the forward pass's work is read: the acc in the strapdown frame takes its first 3 n reals, the weights
     * the next n */
    strapdown(params, n, gyr, acc, dt, out_bias, work, work + 3 * n, out_quaternion_6d);
    zero_phase_lowpass(params, n, dt, work, work + 3 * n);
    tilt_and_heading(&pass, n, work, out_quaternion, out_quaternion_6d);
    return any;
}
