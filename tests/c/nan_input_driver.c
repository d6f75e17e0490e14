/*
 * The runtime's NaN and inf handling, for a library built with floating-point options that reassociate
 * (-funsafe-math-optimizations, -fassociative-math ...): tests/test_unsafe_math.py links it against
 * runtime/c/sepahrs.c and the generated filter compiled with them, the driver itself with the strict flags.
 * For every filter of the model (SEPAHRS_FILTER_KINDS), with and without the online magnetometer calibration:
 *   - sepahrs_init succeeds (the build's self-test passes);
 *   - a magnetometer with a NaN, inf or -inf component is missing (SEPAHRS_MAG_MISSING), not taken;
 *   - sepahrs_set_mag_calibration refuses a hard iron or a soft-iron entry that is NaN, inf or -inf
 *     (SEPAHRS_ERROR_PARAMS) and leaves the memory as it was, and takes a finite one;
 *   - a gyroscope or dt that is NaN or inf rejects the sample (SEPAHRS_SAMPLE_REJECTED), the estimate unchanged;
 *   - random samples (plausible values, huge ones up to the largest real, denormals, NaN, +-inf, bad dt, NULL
 *     magnetometers, batches with NaN rows) never leave a non-finite value in the motion or the memory, nor an
 *     attitude that is not normalised (tests/fuzz/sepahrs_checks.h's checks after every call).
 * Usage: nan_input_driver SAMPLES   (random samples per filter). Prints "nan_input_driver: N calls checked" and
 * exits 0; a failed property prints it on stderr and aborts.
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "sepahrs_checks.h"

#define BATCH 8

static const sepahrs_filter_kind FILTERS[SEPAHRS_FILTER_COUNT] = SEPAHRS_FILTER_KINDS;

static unsigned long calls;

/* xorshift32: every run checks the same inputs. */
static uint32_t random_state = 2463534242u;
static uint32_t next_random(void)
{
    random_state ^= random_state << 13;
    random_state ^= random_state >> 17;
    random_state ^= random_state << 5;
    return random_state;
}

static double uniform(double low, double high)
{
    return low + (high - low) * (next_random() / 4294967296.0);
}

/* NaN, inf and -inf, computed at run time so that the driver's own compiler cannot assume them away. */
static sepahrs_real not_finite(int which)
{
    volatile sepahrs_real zero = 0;
    switch (which % 3) {
    case 0: return zero / zero;
    case 1: return 1 / zero;
    default: return -1 / zero;
    }
}

/* A reading of typical size `scale`, or every few draws an extreme one: huge (up to the largest real), a
 * denormal, zero, NaN or +-inf. */
static sepahrs_real random_reading(double scale)
{
#ifdef SEPAHRS_FLOAT
    static const double HUGE_VALUES[] = {1e10, 1e20, 1e30, 3e38, 3.4028234663852886e38};
    static const double TINY = 1.401298464324817e-45; /* the smallest float denormal */
#else
    static const double HUGE_VALUES[] = {1e10, 1e30, 1e100, 1e300, 1.7976931348623157e308};
    static const double TINY = 4.9406564584124654e-324;
#endif
    uint32_t kind = next_random() % 16;
    double sign = next_random() % 2 ? 1.0 : -1.0;
    switch (kind) {
    case 0: return (sepahrs_real)(sign * HUGE_VALUES[next_random() % 5]);
    case 1: return (sepahrs_real)(sign * TINY);
    case 2: return 0;
    case 3: return not_finite((int)(next_random() % 3));
    case 4: return (sepahrs_real)(sign * scale * uniform(10.0, 1000.0));
    default: return (sepahrs_real)(scale * uniform(-1.0, 1.0));
    }
}

static sepahrs_real random_dt(void)
{
    static const double BAD[] = {0.0, -0.01, 1e-30, 2.0, 1e30};
    uint32_t kind = next_random() % 12;
    if (kind == 0) {
        return not_finite((int)(next_random() % 3));
    }
    if (kind == 1) {
        return (sepahrs_real)BAD[next_random() % 5];
    }
    return (sepahrs_real)uniform(0.001, 0.05);
}

/* A level sensor at rest in a field of H = 19, Z = -47 (ENU: north is y, up is z). */
static void level_sample(sepahrs_real gyr[3], sepahrs_real acc[3], sepahrs_real mag[3])
{
    gyr[0] = gyr[1] = gyr[2] = 0;
    acc[0] = acc[1] = 0;
    acc[2] = (sepahrs_real)9.81;
    mag[0] = 0;
    mag[1] = 19;
    mag[2] = -47;
}

static void started(checked_estimator *e)
{
    sepahrs_real gyr[3], acc[3], mag[3];
    int k;
    CHECK(e->init_status == SEPAHRS_OK, "sepahrs_init returned 0x%x: the build's self-test failed",
          (unsigned)e->init_status);
    level_sample(gyr, acc, mag);
    for (k = 0; k < 100; ++k) {
        check_after_call(e, sepahrs_update(&e->state, gyr, acc, mag, (sepahrs_real)0.01), 1);
        ++calls;
    }
    CHECK(sepahrs_is_initialised(&e->state), "not initialised after 100 level samples");
}

/* A magnetometer with one component not finite is missing, and nothing of it reaches the state. */
static void non_finite_magnetometer_is_missing(checked_estimator *e)
{
    sepahrs_real gyr[3], acc[3], mag[3];
    sepahrs_status status;
    int i, which;
    for (i = 0; i < 3; ++i) {
        for (which = 0; which < 3; ++which) {
            level_sample(gyr, acc, mag);
            mag[i] = not_finite(which);
            status = sepahrs_update(&e->state, gyr, acc, mag, (sepahrs_real)0.01);
            check_after_call(e, status, 1);
            ++calls;
            CHECK(status & SEPAHRS_MAG_MISSING, "magnetometer [%g %g %g]: status 0x%x without MAG_MISSING",
                  (double)mag[0], (double)mag[1], (double)mag[2], (unsigned)status);
            CHECK(all_finite((const sepahrs_real *)sepahrs_get_motion(&e->state), SEPAHRS_MOTION_SIZE),
                  "the motion holds a value that is not finite after magnetometer [%g %g %g]", (double)mag[0],
                  (double)mag[1], (double)mag[2]);
        }
    }
}

/* A hard iron or soft-iron entry that is not finite is refused and the memory kept; a finite one is taken. */
static void non_finite_calibration_is_refused(checked_estimator *e)
{
    static const int SOFT_IRON_ENTRIES[6] = {0, 4, 8, 3, 6, 7}; /* the six the runtime takes */
    sepahrs_real hard_iron[3] = {1, -2, 3}, soft_iron[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    sepahrs_memory before;
    sepahrs_status status;
    int i, which;
    for (i = 0; i < 9; ++i) {
        for (which = 0; which < 3; ++which) {
            sepahrs_real bad_hard[3], bad_soft[9];
            memcpy(bad_hard, hard_iron, sizeof bad_hard);
            memcpy(bad_soft, soft_iron, sizeof bad_soft);
            if (i < 3) {
                bad_hard[i] = not_finite(which);
            } else {
                bad_soft[SOFT_IRON_ENTRIES[i - 3]] = not_finite(which);
            }
            before = *sepahrs_get_memory(&e->state);
            status = sepahrs_set_mag_calibration(&e->state, bad_hard, bad_soft);
            ++calls;
            CHECK(status == SEPAHRS_ERROR_PARAMS, "%s entry %d = %g: sepahrs_set_mag_calibration returned 0x%x",
                  i < 3 ? "hard iron" : "soft iron", i < 3 ? i : SOFT_IRON_ENTRIES[i - 3], (double)not_finite(which),
                  (unsigned)status);
            CHECK(memcmp(&before, sepahrs_get_memory(&e->state), sizeof before) == 0,
                  "a refused calibration changed the memory");
        }
    }
    CHECK(sepahrs_set_mag_calibration(&e->state, hard_iron, soft_iron) == SEPAHRS_OK, "a finite calibration refused");
    CHECK(sepahrs_get_memory(&e->state)->hard_iron[2] == 3, "the finite hard iron not taken");
    ++calls;
}

/* A gyroscope component or a dt that is not finite rejects the sample and leaves the estimate as it was. */
static void non_finite_gyroscope_or_dt_is_rejected(checked_estimator *e)
{
    sepahrs_real gyr[3], acc[3], mag[3], dt;
    sepahrs_motion motion_before;
    sepahrs_memory memory_before;
    sepahrs_status status;
    int i, which;
    for (i = 0; i < 4; ++i) {
        for (which = 0; which < 3; ++which) {
            level_sample(gyr, acc, mag);
            dt = (sepahrs_real)0.01;
            if (i < 3) {
                gyr[i] = not_finite(which);
            } else {
                dt = not_finite(which);
            }
            motion_before = *sepahrs_get_motion(&e->state);
            memory_before = *sepahrs_get_memory(&e->state);
            status = sepahrs_update(&e->state, gyr, acc, mag, dt);
            check_after_call(e, status, 1);
            ++calls;
            CHECK(status & SEPAHRS_SAMPLE_REJECTED, "%s %g: status 0x%x without SAMPLE_REJECTED",
                  i < 3 ? "gyroscope component" : "dt", (double)(i < 3 ? gyr[i] : dt), (unsigned)status);
            CHECK(memcmp(&motion_before, sepahrs_get_motion(&e->state), sizeof motion_before) == 0 &&
                  memcmp(&memory_before, sepahrs_get_memory(&e->state), sizeof memory_before) == 0,
                  "a rejected sample changed the estimate");
        }
    }
}

/* Random samples one by one and in batches: after every call the state is finite and the attitude normalised. */
static void random_samples_keep_the_state_finite(checked_estimator *e, long samples)
{
    sepahrs_real gyr[3 * BATCH], acc[3 * BATCH], mag[3 * BATCH], dt[BATCH], q[4 * BATCH], bias[3 * BATCH];
    sepahrs_real q_6d[4 * BATCH], *out_6d = keeps_6d(e) ? q_6d : NULL;
    sepahrs_status statuses[BATCH], status;
    long done = 0;
    int k, i;
    while (done < samples) {
        int batch = next_random() % 4 == 0;
        int n = batch ? 1 + (int)(next_random() % BATCH) : 1;
        int mag_null = next_random() % 8 == 0;
        for (k = 0; k < n; ++k) {
            for (i = 0; i < 3; ++i) {
                gyr[3 * k + i] = random_reading(2.0);
                acc[3 * k + i] = random_reading(12.0);
                mag[3 * k + i] = random_reading(50.0);
            }
            dt[k] = random_dt();
        }
        if (batch) {
            status = sepahrs_update_batch(&e->state, (size_t)n, gyr, acc, mag_null ? NULL : mag, dt, q, out_6d, bias,
                                          statuses);
            check_batch(e, (size_t)n, status, q, out_6d, statuses);
            CHECK(all_finite(bias, 3 * n), "a batch wrote a bias that is not finite");
        } else {
            status = sepahrs_update(&e->state, gyr, acc, mag_null ? NULL : mag, dt[0]);
            check_after_call(e, status, 1);
        }
        CHECK(all_finite((const sepahrs_real *)sepahrs_get_motion(&e->state), SEPAHRS_MOTION_SIZE),
              "the motion holds a value that is not finite after random sample %ld", done);
        ++calls;
        done += n;
    }
}

int main(int argc, char **argv)
{
    long samples = argc > 1 ? atol(argv[1]) : 20000;
    size_t f;
    int calibration;
    for (f = 0; f < SEPAHRS_FILTER_COUNT; ++f) {
        for (calibration = 0; calibration < 2; ++calibration) {
            checked_estimator e;
            sepahrs_params params;
            sepahrs_default_params(&params);
            params.scheme = FILTERS[f].scheme;
            params.attitude = FILTERS[f].attitude;
            params.mag_calibration = calibration;
            checked_init(&e, &params);
            started(&e);
            non_finite_magnetometer_is_missing(&e);
            non_finite_calibration_is_refused(&e);
            non_finite_gyroscope_or_dt_is_rejected(&e);
            random_samples_keep_the_state_finite(&e, samples);
        }
    }
    printf("nan_input_driver: %lu calls checked\n", calls);
    return 0;
}
