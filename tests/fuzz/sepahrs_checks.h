/*
 * Property checks shared by the libFuzzer harness (fuzz_sepahrs.c) and the
 * sanitizer/valgrind driver (driver.c). Each check aborts with a message on
 * stderr when a property fails, so ASan/UBSan, valgrind and libFuzzer all
 * report it as a crash with the failing input.
 *
 * Properties, after every sepahrs_init / sepahrs_update / sepahrs_update_batch (the state read through the
 * getters only):
 *   - the status is a defined combination of flags (STATUS_DEFINED_MASK),
 *     SEPAHRS_ERROR_PARAMS exactly when sepahrs_init failed (and then alone),
 *     MAG_MISSING and MAG_REJECTED never together (a missing magnetometer is not assessed) with the
 *     corrections on every sample, SEPAHRS_NOT_INITIALISED in one sample's status exactly while
 *     sepahrs_is_initialised is 0;
 *   - the attitude from the getters is finite and normalised: | |q| - 1 | and
 *     max |C^T C - I| within NORM_TOLERANCE, the Euler angles finite;
 *   - the gyroscope bias (sepahrs_get_bias) finite, and the memory's (sepahrs_get_memory);
 *   - a batch's 6D quaternions (the heading-offset form) finite and normalised, the last row the getter's;
 *   - what the kernels' validity checks keep finite: every entry of the memory (bias, rest detector, field
 *     monitor; heading_aligned 0 or 1) and the motion's accelerometer low-pass; the field of
 *     sepahrs_get_field when it is known.
 */
#ifndef SEPAHRS_CHECKS_H
#define SEPAHRS_CHECKS_H

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "sepahrs.h"

/* Every status flag the model defines (generated/c/sepahrs_model.h). */
#define STATUS_DEFINED_MASK SEPAHRS_STATUS_ALL
#define STATUS_ERROR_PARAMS 64u

/* Largest accepted | |q| - 1 | and max |C^T C - I| (float: 1e-3; double: 1e-6). */
#ifdef SEPAHRS_FLOAT
#define NORM_TOLERANCE 1e-3
#else
#define NORM_TOLERANCE 1e-6
#endif

#define CHECK(condition, ...)                                                   \
    do {                                                                        \
        if (!(condition)) {                                                     \
            fprintf(stderr, "%s:%d: property failed: %s: ", __FILE__, __LINE__, #condition); \
            fprintf(stderr, __VA_ARGS__);                                       \
            fputc('\n', stderr);                                                \
            abort();                                                            \
        }                                                                       \
    } while (0)

/* mag_exclusive: 1 where MAG_MISSING and MAG_REJECTED cannot come together: the status of one sample with the
 * corrections on every sample (with multi-rate corrections MAG_REJECTED is the last correction's, held; a batch
 * returns the OR of its statuses). params: those sepahrs_init was given. */
static inline int are_mag_flags_exclusive(const sepahrs_params *params, int configured, int one_sample)
{
    return one_sample && configured && params->correction_period == 0;
}

static inline void check_status(sepahrs_status status, int configured, int mag_exclusive)
{
    CHECK((status & ~STATUS_DEFINED_MASK) == 0, "undefined flag bits in status 0x%x", (unsigned)status);
    if (!configured) {
        CHECK(status == STATUS_ERROR_PARAMS, "status 0x%x after a failed init", (unsigned)status);
        return;
    }
    CHECK(!(status & STATUS_ERROR_PARAMS), "ERROR_PARAMS 0x%x after a successful init", (unsigned)status);
    if (!mag_exclusive) {
        return;
    }
    CHECK(!((status & SEPAHRS_MAG_MISSING) && (status & SEPAHRS_MAG_REJECTED)),
          "MAG_MISSING with MAG_REJECTED: 0x%x", (unsigned)status);
}

static inline int all_finite(const sepahrs_real *v, int n)
{
    int i;
    for (i = 0; i < n; ++i) {
        if (!isfinite(v[i])) {
            return 0;
        }
    }
    return 1;
}

/* | |q| - 1 |, computed in double. */
static inline double quaternion_norm_error(const sepahrs_real q[4])
{
    double n2 = 0.0;
    int i;
    for (i = 0; i < 4; ++i) {
        n2 += (double)q[i] * (double)q[i];
    }
    return fabs(sqrt(n2) - 1.0);
}

/* max |C^T C - I| over the entries, C column-major, computed in double. */
static inline double dcm_orthonormality_error(const sepahrs_real C[9])
{
    double worst = 0.0;
    int i, j, k;
    for (i = 0; i < 3; ++i) {
        for (j = 0; j < 3; ++j) {
            double e = (i == j) ? -1.0 : 0.0;
            for (k = 0; k < 3; ++k) {
                e += (double)C[3 * i + k] * (double)C[3 * j + k];
            }
            worst = fabs(e) > worst ? fabs(e) : worst;
        }
    }
    return worst;
}

/* The attitude (and bias) read through every getter is finite and normalised. */
static inline void check_attitude(const sepahrs_state *state)
{
    sepahrs_real q[4], C[9], euler[3], bias[3];
    sepahrs_get_quaternion(state, q);
    sepahrs_get_dcm(state, C);
    sepahrs_get_euler(state, euler);
    CHECK(all_finite(q, 4), "quaternion [%g %g %g %g]", (double)q[0], (double)q[1], (double)q[2], (double)q[3]);
    CHECK(quaternion_norm_error(q) <= NORM_TOLERANCE, "| |q| - 1 | = %g", quaternion_norm_error(q));
    CHECK(all_finite(C, 9), "DCM not finite");
    CHECK(dcm_orthonormality_error(C) <= NORM_TOLERANCE, "max |C^T C - I| = %g", dcm_orthonormality_error(C));
    CHECK(all_finite(euler, 3), "euler [%g %g %g]", (double)euler[0], (double)euler[1], (double)euler[2]);
    sepahrs_get_bias(state, bias);
    CHECK(all_finite(bias, 3), "bias [%g %g %g]", (double)bias[0], (double)bias[1], (double)bias[2]);
}

/* The memory (the accelerometer low-pass among it) is finite (the kernels' validity checks keep it so), the bias
 * getter reads the memory's, and a known field is finite. */
static inline void check_memory(const sepahrs_state *state)
{
    const sepahrs_memory *memory = sepahrs_get_memory(state);
    sepahrs_real bias[3], field[2];
    CHECK(all_finite((const sepahrs_real *)memory, SEPAHRS_MEMORY_SIZE), "memory not finite");
    CHECK(memory->heading_aligned[0] == 0 || memory->heading_aligned[0] == 1, "heading_aligned %g",
          (double)memory->heading_aligned[0]);
    sepahrs_get_bias(state, bias);
    CHECK(memcmp(bias, memory->bias, sizeof bias) == 0, "sepahrs_get_bias differs from the memory's bias");
    CHECK(!sepahrs_get_field(state, field) || all_finite(field, 2), "field [%g %g]", (double)field[0],
          (double)field[1]);
}

/* An estimator under test: its state, the parameters sepahrs_init was given and what it returned. */
typedef struct {
    sepahrs_state state;
    sepahrs_params params;
    sepahrs_status init_status;
} checked_estimator;

static inline int is_configured(const checked_estimator *e)
{
    return e->init_status == SEPAHRS_OK;
}

/* Status, attitude and memory after one call (one_sample: 1 for one sample's status, 0 for a batch's). */
static inline void check_after_call(const checked_estimator *e, sepahrs_status status, int one_sample)
{
    int flagged_not_initialised = (status & SEPAHRS_NOT_INITIALISED) != 0;
    check_status(status, is_configured(e), are_mag_flags_exclusive(&e->params, is_configured(e), one_sample));
    if (!is_configured(e)) {
        return;
    }
    CHECK(!one_sample || flagged_not_initialised == !sepahrs_is_initialised(&e->state),
          "status 0x%x with sepahrs_is_initialised %d", (unsigned)status, sepahrs_is_initialised(&e->state));
    check_attitude(&e->state);
    check_memory(&e->state);
}

/* sepahrs_init of e with *params, checked: SEPAHRS_OK or SEPAHRS_ERROR_PARAMS, then a valid state that is not
 * initialised. */
static inline void checked_init(checked_estimator *e, const sepahrs_params *params)
{
    e->params = *params;
    e->init_status = sepahrs_init(&e->state, params);
    CHECK(e->init_status == SEPAHRS_OK || e->init_status == STATUS_ERROR_PARAMS, "init returned 0x%x",
          (unsigned)e->init_status);
    check_after_call(e, is_configured(e) ? SEPAHRS_NOT_INITIALISED : e->init_status, 1);
}

/* 1 if the estimator keeps a 6D attitude of its own (the heading-offset form): a batch may ask for it. */
static inline int keeps_6d(const checked_estimator *e)
{
    return is_configured(e) && e->params.attitude == SEPAHRS_ATTITUDE_HEADING_OFFSET;
}

/* After a batch of n samples that returned `returned`: the state, and with the outputs (q n x 4, statuses n;
 * NULL if not asked for) each row's status and unit quaternion, their OR, and the last row against the getter;
 * the same for the 6D quaternions q_6d (n x 4, NULL if not asked for). */
static inline void check_batch(const checked_estimator *e, size_t n, sepahrs_status returned, const sepahrs_real *q,
                               const sepahrs_real *q_6d, const sepahrs_status *statuses)
{
    sepahrs_status any = SEPAHRS_OK;
    sepahrs_real q_now[4];
    size_t k;
    check_after_call(e, returned, 0);
    if (q_6d != NULL && is_configured(e)) {
        for (k = 0; k < n; ++k) {
            CHECK(all_finite(q_6d + 4 * k, 4) && quaternion_norm_error(q_6d + 4 * k) <= NORM_TOLERANCE,
                  "batch 6D quaternion row %u not a unit quaternion", (unsigned)k);
        }
        CHECK(sepahrs_get_quaternion_6d(&e->state, q_now) == SEPAHRS_OK, "a batch's 6D output without a 6D state");
        CHECK(n == 0 || memcmp(q_now, q_6d + 4 * (n - 1), sizeof q_now) == 0,
              "last batch 6D row differs from the getter");
    }
    if (q == NULL || statuses == NULL) {
        return;
    }
    for (k = 0; k < n; ++k) {
        check_status(statuses[k], is_configured(e), are_mag_flags_exclusive(&e->params, is_configured(e), 1));
        CHECK(!is_configured(e) || (all_finite(q + 4 * k, 4) && quaternion_norm_error(q + 4 * k) <= NORM_TOLERANCE),
              "batch quaternion row %u not a unit quaternion", (unsigned)k);
        any |= statuses[k];
    }
    CHECK(returned == any, "batch returned 0x%x, OR of its statuses 0x%x", (unsigned)returned, (unsigned)any);
    sepahrs_get_quaternion(&e->state, q_now);
    CHECK(n == 0 || memcmp(q_now, q + 4 * (n - 1), sizeof q_now) == 0, "last batch row differs from the getter");
}

#endif /* SEPAHRS_CHECKS_H */
