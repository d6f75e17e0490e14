/*
 * Sanitizer / valgrind driver of the C runtime: init, update, batch and smooth with good and bad inputs,
 * every scheme and attitude form, in the precision it is compiled for (-DSEPAHRS_FLOAT or not).
 * After every call the properties of sepahrs_checks.h hold (a failure aborts); run under
 * -fsanitize=address,undefined -fno-sanitize-recover=all, or under valgrind --error-exitcode=1.
 * Prints "driver: N calls checked" and exits 0.
 */
#include <float.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "sepahrs_checks.h"

#define SAMPLES 600
#define BATCH 32

/* Every filter of the model, in its order (generated/python/model.py FILTER_KERNELS). */
static const sepahrs_filter_kind COMBINATIONS[SEPAHRS_FILTER_COUNT] = SEPAHRS_FILTER_KINDS;

static unsigned long calls;

/* A small deterministic generator (xorshift32), so every run checks the same inputs. */
static uint32_t random_state = 2463534242u;
static double uniform(double low, double high)
{
    random_state ^= random_state << 13;
    random_state ^= random_state >> 17;
    random_state ^= random_state << 5;
    return low + (high - low) * (random_state / 4294967296.0);
}

/* Sample k of a slow tumble with noise: gyr rad/s, acc m/s^2 (tilt oscillating), mag uT (a rough field, not
 * consistent with the rate: the checks are about validity, not accuracy). */
static void good_sample(int k, sepahrs_real gyr[3], sepahrs_real acc[3], sepahrs_real mag[3])
{
    double t = 0.01 * k, tilt = 0.3 * sin(0.5 * t), heading = 0.2 * t;
    double up[3] = {sin(tilt), 0.0, cos(tilt)};
    double north[3] = {0.0, cos(heading), sin(heading)};
    int i;
    for (i = 0; i < 3; ++i) {
        gyr[i] = (sepahrs_real)(0.2 * sin(0.3 * t + i) + uniform(-0.01, 0.01));
        acc[i] = (sepahrs_real)(9.81 * up[i] + uniform(-0.05, 0.05));
        mag[i] = (sepahrs_real)(19.0 * north[i] - 47.0 * up[i] + uniform(-0.3, 0.3));
    }
}

/* Bad value number `which` of the documented bad inputs. */
static sepahrs_real bad_value(int which)
{
    static const double VALUES[] = {0.0, -1.0, 1e3, -1e3, 2.0, 1e-30};
    switch (which) {
    case 0: return (sepahrs_real)NAN;
    case 1: return (sepahrs_real)INFINITY;
    case 2: return (sepahrs_real)-INFINITY;
    default: return (sepahrs_real)VALUES[(which - 3) % 6];
    }
}

/* Sample k, bad in one way every few samples: its dt; *mag_missing 1 for a missing magnetometer. */
static sepahrs_real fuzzed_sample(int k, sepahrs_real gyr[3], sepahrs_real acc[3], sepahrs_real mag[3], int *mag_missing)
{
    sepahrs_real dt = (sepahrs_real)0.01;
    int kind = k % 7 == 3 ? (k / 7) % 9 : -1;
    good_sample(k, gyr, acc, mag);
    *mag_missing = 0;
    switch (kind) {
    case 0: gyr[k % 3] = bad_value(k % 9); break;
    case 1: acc[k % 3] = bad_value(k % 9); break;
    case 2: mag[k % 3] = bad_value(k % 9); break;
    case 3: dt = bad_value(k % 9); break;
    case 4: *mag_missing = 1; break;
    case 5: memset(mag, 0, 3 * sizeof *mag); break;
    case 6: memcpy(mag, acc, 3 * sizeof *mag); break;            /* parallel to acc: no heading information */
    case 7: gyr[0] = (sepahrs_real)100.0; break;                 /* saturated gyroscope */
    case 8: memset(acc, 0, 3 * sizeof *acc); break;              /* free fall */
    default: break;
    }
    return dt;
}

/* One sample through sepahrs_update, bad in one way every few samples. */
static void checked_update(checked_estimator *e, int k)
{
    sepahrs_real gyr[3], acc[3], mag[3];
    int mag_missing;
    sepahrs_real dt = fuzzed_sample(k, gyr, acc, mag, &mag_missing);
    const sepahrs_real *mag_used = mag_missing ? NULL : mag;
    check_after_call(e, sepahrs_update(&e->state, gyr, acc, mag_used, dt), 1);
    ++calls;
}

/* A batch with NaN rows (missing magnetometer), a NULL magnetometer every other call, and NULL outputs; with
 * the outputs the 6D quaternions too where the form keeps them. */
static void checked_batch(checked_estimator *e, int k0, int mag_null, int outputs)
{
    sepahrs_real gyr[3 * BATCH], acc[3 * BATCH], mag[3 * BATCH], dt[BATCH], q[4 * BATCH], q_6d[4 * BATCH];
    sepahrs_real *out_6d = outputs && keeps_6d(e) ? q_6d : NULL;
    sepahrs_status statuses[BATCH], returned;
    int k;
    for (k = 0; k < BATCH; ++k) {
        good_sample(k0 + k, gyr + 3 * k, acc + 3 * k, mag + 3 * k);
        dt[k] = (sepahrs_real)0.01;
        if (k % 5 == 2) {
            mag[3 * k + 1] = (sepahrs_real)NAN;
        }
    }
    returned = sepahrs_update_batch(&e->state, BATCH, gyr, acc, mag_null ? NULL : mag, dt, outputs ? q : NULL,
                                    out_6d, NULL, outputs ? statuses : NULL);
    check_batch(e, BATCH, returned, outputs ? q : NULL, out_6d, outputs ? statuses : NULL);
    ++calls;
}

/* The fuzzed samples through sepahrs_smooth (a missing magnetometer as a NaN row): valid parameters give unit,
 * finite quaternions and a finite bias for every sample, invalid ones SEPAHRS_ERROR_PARAMS with nothing
 * written. */
static void checked_smooth(const sepahrs_params *params)
{
    static sepahrs_real gyr[3 * SAMPLES], acc[3 * SAMPLES], mag[3 * SAMPLES], dt[SAMPLES];
    static sepahrs_real work[SEPAHRS_SMOOTH_WORK_PER_SAMPLE * SAMPLES], q[4 * SAMPLES], q_6d[4 * SAMPLES];
    static sepahrs_real bias[3 * SAMPLES];
    static sepahrs_status statuses[SAMPLES];
    sepahrs_state probe;
    int k, mag_missing, valid = sepahrs_init(&probe, params) == SEPAHRS_OK;
    sepahrs_status returned;
    for (k = 0; k < SAMPLES; ++k) {
        dt[k] = fuzzed_sample(k, gyr + 3 * k, acc + 3 * k, mag + 3 * k, &mag_missing);
        if (mag_missing) {
            mag[3 * k] = (sepahrs_real)NAN;
        }
    }
    q[0] = 7;
    returned = sepahrs_smooth(params, SAMPLES, gyr, acc, mag, dt, work, q, q_6d, bias, statuses);
    CHECK(valid == !(returned & STATUS_ERROR_PARAMS), "sepahrs_smooth returned 0x%x", (unsigned)returned);
    CHECK(valid || q[0] == 7, "sepahrs_smooth wrote with invalid parameters");
    for (k = 0; valid && k < SAMPLES; ++k) {
        CHECK(all_finite(q + 4 * k, 4) && quaternion_norm_error(q + 4 * k) <= NORM_TOLERANCE, "smoothed q, sample %d", k);
        CHECK(all_finite(q_6d + 4 * k, 4) && quaternion_norm_error(q_6d + 4 * k) <= NORM_TOLERANCE,
              "smoothed 6D q, sample %d", k);
        CHECK(all_finite(bias + 3 * k, 3), "smoothed bias, sample %d", k);
    }
    ++calls;
}

static void run_estimator(const sepahrs_params *params)
{
    checked_estimator e;
    int k;
    checked_init(&e, params);
    for (k = 0; k < SAMPLES; ++k) {
        checked_update(&e, k);
    }
    for (k = 0; k < 8; ++k) {
        checked_batch(&e, SAMPLES + BATCH * k, k % 2, k % 4 != 3);
    }
    checked_batch(&e, 0, 0, 1);
    CHECK(sepahrs_update_batch(&e.state, 0, NULL, NULL, NULL, NULL, NULL, NULL, NULL, NULL) == SEPAHRS_OK ||
              !is_configured(&e),
          "an empty batch changed something");
    checked_smooth(params);
}

/* Parameters number `which` of a list of invalid ones (each must give SEPAHRS_ERROR_PARAMS). */
static int invalid_params(int which, sepahrs_params *p)
{
    sepahrs_default_params(p);
    switch (which) {
    case 0: p->scheme = (sepahrs_scheme)7; return 1;
    case 1: p->attitude = (sepahrs_attitude)-1; return 1;
    case 2: p->scheme = SEPAHRS_SCHEME_COLUMNS; p->attitude = SEPAHRS_ATTITUDE_QUATERNION; return 1;
    case 3: p->tau_mag = (sepahrs_real)NAN; return 1;
    case 4: p->tau_acc_stage = 0; return 1;
    case 5: p->gravity = (sepahrs_real)-9.81; return 1;
    case 6: p->mag_min_horizontal = 1; return 1;
    case 7: p->dt_max = 0; return 1;
    case 8: p->estimate_field = 0; p->field_horizontal = 0; return 1;
    case 9: p->use_raw_gains = 1; p->gain_acc = 2; return 1;
    case 10: p->long_rejection_weight = (sepahrs_real)1.5; return 1;
    case 11: p->tau_acc = (sepahrs_real)INFINITY; return 1;
    default: return 0;
    }
}

int main(void)
{
    sepahrs_params params;
    sepahrs_state state;
    size_t c;
    int which;
    for (c = 0; c < SEPAHRS_FILTER_COUNT; ++c) {
        sepahrs_default_params(&params);
        params.scheme = COMBINATIONS[c].scheme;
        params.attitude = COMBINATIONS[c].attitude;
        run_estimator(&params);
        params.estimate_field = 0;
        params.field_horizontal = (sepahrs_real)19.0;
        params.field_up = (sepahrs_real)-47.0;
        params.use_raw_gains = 1;
        params.gain_acc = (sepahrs_real)0.02;
        params.gain_mag = (sepahrs_real)0.01;
        run_estimator(&params);
    }
    for (which = 0; invalid_params(which, &params); ++which) {
        CHECK(sepahrs_init(&state, &params) == STATUS_ERROR_PARAMS, "invalid parameters %d accepted", which);
        run_estimator(&params);
    }
    printf("driver: %lu calls checked\n", calls);
    return 0;
}
