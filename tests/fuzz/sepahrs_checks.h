/*
 * Property checks shared by the libFuzzer harness (fuzz_sepahrs.c) and the
 * sanitizer/valgrind driver (driver.c). Each check aborts with a message on
 * stderr when a property fails, so ASan/UBSan, valgrind and libFuzzer all
 * report it as a crash with the failing input.
 *
 * Properties, after every sepahrs_init / sepahrs_update / sepahrs_update_batch:
 *   - the status is a defined combination of flags (STATUS_DEFINED_MASK),
 *     SEPAHRS_ERROR_PARAMS exactly when sepahrs_init failed (and then alone),
 *     MAG_MISSING and MAG_REJECTED never together (a missing magnetometer is not assessed);
 *   - the attitude from the getters is finite and normalised: | |q| - 1 | and
 *     max |C^T C - I| within NORM_TOLERANCE, the Euler angles finite;
 *   - the gyroscope bias (sepahrs_get_bias) finite.
 */
#ifndef SEPAHRS_CHECKS_H
#define SEPAHRS_CHECKS_H

#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#include "sepahrs.h"

/* Every status flag sepahrs.h documents, including MAG_DISTURBED = 128 and AT_REST = 256 of the filter runtime. */
#define STATUS_DEFINED_MASK 0x1FFu
#define STATUS_ERROR_PARAMS 64u

/* Largest accepted | |q| - 1 | and max |C^T C - I| (float: 1e-3 as issue 6 asks; double: 1e-6). */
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
 * returns the OR of its statuses). */
static inline int are_mag_flags_exclusive(const sepahrs_state *state, int configured, int one_sample)
{
    return one_sample && configured && state->params.correction_period == 0;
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

/* Status and attitude after one call on a state whose sepahrs_init returned init_status (one_sample: 1 for one
 * sample's status, 0 for a batch's). */
static inline void check_after_call(const sepahrs_state *state, sepahrs_status status, sepahrs_status init_status,
                             int one_sample)
{
    int configured = init_status == SEPAHRS_OK;
    check_status(status, configured, are_mag_flags_exclusive(state, configured, one_sample));
    if (configured) {
        check_attitude(state);
    }
}

#endif /* SEPAHRS_CHECKS_H */
