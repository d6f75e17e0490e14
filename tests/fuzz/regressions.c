/*
 * Regression cases of the bugs the fuzzer (fuzz_sepahrs.c) found, each a minimal reproducer.
 * Usage: regressions CASE   (exit 0: the property holds; 1: it fails, with the measured values on stdout)
 *        regressions        (lists the cases)
 * tests/test_embedded.py runs every case in both precisions; each holds now and guards its fix.
 */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "sepahrs_checks.h"

/* Largest orthonormality error of the DCM and quaternion norm error seen after each update. */
typedef struct {
    double worst;
    int worst_at;
    int calls;
} watch;

static void watched_update(sepahrs_state *state, watch *w, const sepahrs_real gyr[3], const sepahrs_real acc[3],
                           const sepahrs_real *mag, sepahrs_real dt)
{
    sepahrs_real C[9], q[4];
    double error;
    sepahrs_status status = sepahrs_update(state, gyr, acc, mag, dt);
    sepahrs_get_dcm(state, C);
    sepahrs_get_quaternion(state, q);
    error = fmax(dcm_orthonormality_error(C), quaternion_norm_error(q));
    if (!(error <= w->worst)) {
        w->worst = error;
        w->worst_at = w->calls;
    }
    printf("  update %d: status 0x%x, orthonormality error %.3g\n", w->calls, (unsigned)status, error);
    ++w->calls;
}

static int orthonormal_throughout(const watch *w)
{
    printf("  worst orthonormality error %.3g at update %d (tolerance %.0e)\n", w->worst, w->worst_at, NORM_TOLERANCE);
    return w->worst <= NORM_TOLERANCE;
}

/*
 * tiny_magnetometer: a magnetometer reading that is tiny but not zero (|m|^2 below the kernels'
 * TINY_SQUARED_NORM = 1e-24, e.g. a sensor returning denormals) passes mag_assessment, which rejects
 * only non-finite values and the sine test (whose products underflow to 0 > 0 * ... in float). The
 * heading alignment by (8)-(9) then divides by a vanishing horizontal field and sets a DCM whose columns
 * are not orthogonal; is_valid_attitude accepts it (it checks the sum of squares only).
 */
static int tiny_magnetometer(void)
{
    sepahrs_params params;
    sepahrs_state state;
    watch w = {0.0, -1, 0};
    const sepahrs_real gyr[3] = {0, 0, 0}, acc[3] = {0, 0, (sepahrs_real)9.81};
    const sepahrs_real mag[3] = {(sepahrs_real)1e-22, (sepahrs_real)1e-45, (sepahrs_real)1e-45};
    sepahrs_default_params(&params);
    sepahrs_init(&state, &params);
    watched_update(&state, &w, gyr, acc, NULL, (sepahrs_real)0.01); /* aligned without heading */
    watched_update(&state, &w, gyr, acc, mag, (sepahrs_real)0.01);  /* heading from the tiny field */
    return orthonormal_throughout(&w);
}

/* The sine of the angle between a and b. */
static double sine_between(const sepahrs_real a[3], const sepahrs_real b[3])
{
    double c[3], na = 0, nb = 0, nc = 0;
    int i;
    c[0] = (double)a[1] * b[2] - (double)a[2] * b[1];
    c[1] = (double)a[2] * b[0] - (double)a[0] * b[2];
    c[2] = (double)a[0] * b[1] - (double)a[1] * b[0];
    for (i = 0; i < 3; ++i) {
        na += (double)a[i] * a[i];
        nb += (double)b[i] * b[i];
        nc += c[i] * c[i];
    }
    return sqrt(nc / (na * nb));
}

/*
 * heading_after_step: while the heading is pending, mag_assessment checks the magnetometer against the
 * estimated up vector BEFORE the sample's filter step; heading_aligned_about_up then aligns about the up
 * vector AFTER it, without a new check. With a strong accelerometer stage (tau_acc = 0: no low-pass;
 * tau_acc_stage = 1e-6 s: K_a = 1) on every sample (correction_period = 0, as the multi-rate filter's
 * default 0.1 s would not correct at this sample) the step turns up from z to 45 deg, onto the magnetometer: the sine
 * between them is 0.024 < mag_min_horizontal = 0.1, yet the status accepts the magnetometer and (8)-(9)
 * runs on nearly parallel vectors (the DCM loses orthogonality as rounding / sine: 4e-6 in float).
 * Property (sepahrs.h): an accepted magnetometer is more than mag_min_horizontal off the up vector used.
 */
static int heading_after_step(void)
{
    sepahrs_params params;
    sepahrs_state state;
    watch w = {0.0, -1, 0};
    const sepahrs_real still[3] = {0, 0, 0}, level[3] = {0, 0, (sepahrs_real)9.81};
    const sepahrs_real tilted[3] = {(sepahrs_real)6.9367, 0, (sepahrs_real)6.9367};
    const sepahrs_real mag[3] = {(sepahrs_real)36.355, (sepahrs_real)1.0, (sepahrs_real)35.355};
    sepahrs_real C[9];
    sepahrs_status status;
    double sine;
    sepahrs_default_params(&params);
    params.tau_acc = 0;
    params.tau_acc_stage = (sepahrs_real)1e-6;
    params.correction_period = 0;
    sepahrs_init(&state, &params);
    watched_update(&state, &w, still, level, NULL, (sepahrs_real)0.01); /* aligned without a heading, up = z */
    status = sepahrs_update(&state, still, tilted, mag, (sepahrs_real)0.01);
    sepahrs_get_dcm(&state, C);
    sine = sine_between(C + 6, mag);
    printf("  status 0x%x, sine(mag, up) = %.3g (mag_min_horizontal %.2g), max |C^T C - I| = %.3g\n",
           (unsigned)status, sine, (double)params.mag_min_horizontal, dcm_orthonormality_error(C));
    return (status & (SEPAHRS_MAG_REJECTED | SEPAHRS_SAMPLE_REJECTED)) || sine > params.mag_min_horizontal;
}

/*
 * accelerometer_spike: one accelerometer sample of 1e4 m/s^2 (a corrupted read; a MEMS part saturates at
 * 16 g = 157 m/s^2) is accepted (only non-finite, zero or overflowing |a|^2 is rejected, acc_rejection is
 * off by default) and enters the accelerometer low-pass, whose output then tilts the estimate by tens of
 * degrees for seconds. Property: the tilt stays within 5 deg of the truth (level) 5 s later.
 */
static int accelerometer_spike(void)
{
    sepahrs_params params;
    sepahrs_state state;
    const sepahrs_real gyr[3] = {0, 0, 0}, acc[3] = {0, 0, (sepahrs_real)9.81}, spike[3] = {(sepahrs_real)1e4, 0, 0};
    const sepahrs_real mag[3] = {0, (sepahrs_real)19.0, (sepahrs_real)-47.0};
    sepahrs_real C[9];
    double tilt;
    int k;
    sepahrs_default_params(&params);
    sepahrs_init(&state, &params);
    for (k = 0; k < 700; ++k) {
        sepahrs_update(&state, gyr, k == 200 ? spike : acc, mag, (sepahrs_real)0.01);
    }
    sepahrs_get_dcm(&state, C);
    tilt = acos(fmin(1.0, (double)C[8])) * 180.0 / M_PI;
    printf("  tilt 5 s after the spike: %.2f deg (property: <= 5)\n", tilt);
    return tilt <= 5.0;
}

#ifndef SEPAHRS_FLOAT
/*
 * The kernel-level cases: the fuzzer's state and sample, bit for bit, through the filter kernels as
 * sepahrs_update runs them with correction_period = 0 (the DCM's prediction, then the scheme's correction on
 * the predicted state; the correction interval is the sample). Double precision only (the fuzzer's double
 * inputs). They were found with an earlier layout (a Butterworth low-pass in direct form, a tuning vector with
 * the gains, g and the thresholds, no interval sums, the accelerometer's and magnetometer's validity given as
 * inputs, both 1), ported to the current one: the old low-pass state's first 3 entries (about the filtered
 * accelerometer) are the memory's low-pass output and its rate is 0 (tilt_time 0: the start's mean, which the
 * interval's sample replaces); the interval is empty (the prediction adds the sample); the old tuning's gains and
 * low-pass factors are the correction tuning's, its thresholds and g the parameters' (tau_acc = 3 s);
 * mag_min_horizontal = 0 takes the magnetometer unless it is parallel to up, as the old validity input did.
 */
typedef void (*correction_kernel)(const sepahrs_params *params, const sepahrs_correction_tuning *correction_tuning,
                                  const sepahrs_motion *motion,
                                  const sepahrs_memory *memory, sepahrs_motion *motion_next,
                                  sepahrs_memory *memory_next, sepahrs_outcome *outcome);

typedef struct {
    sepahrs_params params;
    sepahrs_correction_tuning tuning;
    sepahrs_sample sample;
    sepahrs_motion motion;
    sepahrs_memory memory;
} kernel_case;

/* The defaults with the parameters the kernel-level cases share. */
static sepahrs_params kernel_case_params(void)
{
    sepahrs_params params;
    sepahrs_default_params(&params);
    params.tau_acc = 3.0;
    params.mag_min_horizontal = 0;
    return params;
}

/* 1 if the attitude after the case's prediction and `correct` is orthonormal (the result's validity printed). */
static int corrected_attitude_is_orthonormal(const kernel_case *c, correction_kernel correct)
{
    sepahrs_sample_tuning sample_tuning;
    sepahrs_motion predicted, corrected;
    sepahrs_memory memory;
    sepahrs_outcome predicted_outcome, outcome;
    double error;
    sepahrs_filter_sample_tuning(&c->params, c->sample.dt[0], &sample_tuning);
    sepahrs_filter_predict_dcm(&c->params, &sample_tuning, &c->sample, &c->motion, &c->memory, &predicted,
                               &predicted_outcome);
    correct(&c->params, &c->tuning, &predicted, &c->memory, &corrected, &memory, &outcome);
    error = dcm_orthonormality_error(corrected.attitude);
    printf("  prediction valid %g, correction valid %g (status 0x%x): max |C^T C - I| = %.3g (tolerance %.0e)\n",
           predicted_outcome.valid[0], outcome.valid[0], (unsigned)outcome.status[0], error, NORM_TOLERANCE);
    return error <= NORM_TOLERANCE;
}
#endif

/*
 * gram_schmidt_huge: a filter step (the correction sepahrs_filter_correct_dcm_unseparated) on a state whose
 * accelerometer low-pass holds ~1e36 (reached by the fuzzer through an accelerometer sample of -3e38 m/s^2, see
 * accelerometer_spike) returned a DCM that was not orthonormal (max |C^T C - I| = 0.017): column 2 before the
 * Gram-Schmidt of orthonormalized_keeping_up is huge and nearly parallel to column 3, so one projection
 * leaves rounding noise that is not orthogonal to column 3. Property: the corrected attitude is orthonormal.
 */
static int gram_schmidt_huge(void)
{
#ifdef SEPAHRS_FLOAT
    printf("  double-precision case: not applicable\n");
    return 1;
#else
    kernel_case c = {
        .tuning = {.interval = {0x1.ccccccccccccdp-7}, .k_acc = {0x1.82876cccccf9ap-1}, .k_mag = {0x1.7082ab90908p-11},
                   .k_rest = {0x1.c6615cfec0c4p-6}, .k_field_reference = {0x1.70618411916p-10},
                   .mag_norm_th = {INFINITY}, .mag_sin_dip_th = {INFINITY}},
        .sample = {.gyr = {0x1.9p+1, -0x1.2p+0, 0x1.2p+0}, .acc = {-0x1.ep+2, 0x1.2p+1, 0x1p+0},
                   .mag = {0x0p+0, 0x0p+0, 0x1.ep+2}, .mag_valid = {1}, .dt = {0x1.ccccccccccccdp-7}},
        .motion = {.attitude = {0x1.142436707a3ffp-7, -0x1.7771cad1322fap-3, 0x1.f74df724ff864p-1,
                                -0x1.5a772a1a27acp-8, 0x1.f74fab62b8b7dp-1, 0x1.778ad322b224cp-3,
                                -0x1.fff98396bc585p-1, -0x1.b9da86c6e5655p-8, 0x1.df65450a18e0dp-8}},
        .memory = {.acc_lowpass = {-0x1.eb9cd16049f1ap+119, -0x1.a847c575875f9p+112, 0x1.cc5447731a9a8p+112},
                   .bias = {0x1.2179f37e5030fp-6, 0x1.1df46a2529d39p-5, 0x1.1df46a2529d39p-5},
                   .gyr_lp = {-0x1.88feb9b73d8f4p+2, 0x1.3a1244a38acdep-4, 0x1.deeb0302a5dbap+0},
                   .acc_lp = {-0x1.433a083133dc4p+125, -0x1.0f28dc8b9de09p-1, 0x1.975c794746dfbp+2},
                   .field_reference = {0x1.2e5025f2d07c4p+4, -0x1.5b1bf57a35925p+5}, .heading_aligned = {1}},
    };
    c.params = kernel_case_params();
    return corrected_attitude_is_orthonormal(&c, sepahrs_filter_correct_dcm_unseparated);
#endif
}

/*
 * gram_schmidt_fallback: orthonormalized_keeping_up (derive/schemes.py) took c1 = unit(c2 x c3), and where
 * c2 x c3 vanishes the predicted DCM's column 1 -- which need not be orthogonal to the new c3, so the result
 * was not orthonormal (max |C^T C - I| = 0.41). Reached by the fuzzer with K_a = I (dt = 0.5 s,
 * tau_acc_stage = 0.01 s) and a gravity of 1e-85 (valid: > 0): the accelerometer stage makes every column
 * parallel to the accelerometer. The correction sepahrs_filter_correct_dcm_columns. Property: the corrected
 * attitude is orthonormal.
 */
static int gram_schmidt_fallback(void)
{
#ifdef SEPAHRS_FLOAT
    printf("  double-precision case: not applicable\n");
    return 1;
#else
    kernel_case c = {
        .tuning = {.interval = {0x1p-1}, .k_acc = {1.0}, .k_mag = {0x1.9485bc17ea48p-6}, .k_rest = {0x1.43a54e4e98864p-1},
                   .k_field_reference = {0x1.43a54e4e98864p-1}, .mag_norm_th = {INFINITY},
                   .mag_sin_dip_th = {INFINITY}},
        .sample = {.gyr = {0x1p-1, 0x1p-1, 0x1p-1}, .acc = {0x1p-1, 0x1p-1, 0x1p-1}, .mag = {0x1p-1, 0x1p-1, 0x1p-1},
                   .mag_valid = {1}, .dt = {0x1p-1}},
        .motion = {.attitude = {-0x1.b2780ec585c84p-1, -0x1.0e276c6406e74p-5, 0x1.0e5cacfac08p-1,
                                0x1.d3c3da115caafp-2, -0x1.1933c4780ddb2p-1, 0x1.664902567f1ebp-1,
                                0x1.1158e2fedbbd7p-2, 0x1.ab88600ab22cp-1, 0x1.ecaaa8587bb8cp-2}},
        .memory = {.acc_lowpass = {0x1.e505ca174688fp-3, 0x1.69e8ae3faa49cp-1, 0x1.a79302d9861a8p-2},
                   .bias = {0x1.1df46a2529d39p-5, 0x1.1df46a2529d39p-5, -0x1.1df46a2529d39p-5},
                   .gyr_lp = {0x1p-1, 0x1p-1, -0x1.0e95393a6219p-3}, .acc_lp = {0x1p-1, 0x1p-1, 0x1p-1},
                   .field_reference = {0x1p-1, 0x1p-1}, .heading_aligned = {1}},
    };
    c.params = kernel_case_params();
    c.params.gravity = 0x1.e2e2e2e2e2e2ep-285;
    c.params.rest_min_time = 0x1p-1;
    c.params.max_rejection_time = 0x1p-1;
    return corrected_attitude_is_orthonormal(&c, sepahrs_filter_correct_dcm_columns);
#endif
}

static const struct {
    const char *name;
    int (*holds)(void);
} CASES[] = {
    {"tiny_magnetometer", tiny_magnetometer},
    {"heading_after_step", heading_after_step},
    {"accelerometer_spike", accelerometer_spike},
    {"gram_schmidt_huge", gram_schmidt_huge},
    {"gram_schmidt_fallback", gram_schmidt_fallback},
};

int main(int argc, char **argv)
{
    size_t i;
    for (i = 0; i < sizeof CASES / sizeof CASES[0]; ++i) {
        if (argc < 2) {
            printf("%s\n", CASES[i].name);
        } else if (strcmp(argv[1], CASES[i].name) == 0) {
            int holds = CASES[i].holds();
            printf("%s: %s\n", CASES[i].name, holds ? "holds" : "FAILS");
            return holds ? 0 : 1;
        }
    }
    if (argc >= 2) {
        fprintf(stderr, "unknown case %s\n", argv[1]);
        return 2;
    }
    return 0;
}
