/*
 * Regression cases of the bugs the fuzzer (fuzz_sepahrs.c) found, each a minimal reproducer.
 * Usage: regressions CASE   (exit 0: the property holds; 1: it fails, with the measured values on stdout)
 *        regressions        (lists the cases)
 * tests/test_embedded.py runs every case in both precisions; the ones not fixed yet are marked
 * xfail(strict=True) there, naming the fix needed.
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

#ifndef SEPAHRS_FLOAT
/* Kernel-level inputs found with an earlier layout (a Butterworth low-pass in direct form, 3x3 gains and g
 * as separate inputs, no interval sums), ported to the current one: the old monitor's first 3 entries (z1,
 * about the filtered accelerometer) become the low-pass output y, its rate v is 0, the interval is empty
 * (the prediction adds the sample), the rest follows unchanged; the old tuning's entries after its 5
 * Butterworth coefficients are those from SEPAHRS_TUNING_K_REST on, in order. */
#define OLD_MONITOR_SIZE 19
#define OLD_MONITOR_REST 6 /* the old monitor's entries from gyr_lp on */
#define OLD_TUNING_SIZE 19
#define OLD_BUTTERWORTH_SIZE 5

static void ported_monitor(const double old[OLD_MONITOR_SIZE], double monitor[SEPAHRS_MONITOR_SIZE])
{
    memset(monitor, 0, SEPAHRS_MONITOR_SIZE * sizeof *monitor);
    memcpy(monitor + SEPAHRS_MONITOR_ACC_LOWPASS, old, 3 * sizeof *monitor);
    memcpy(monitor + SEPAHRS_MONITOR_GYR_LP, old + OLD_MONITOR_REST,
           (OLD_MONITOR_SIZE - OLD_MONITOR_REST) * sizeof *monitor);
}

static void ported_tuning(const double old[OLD_TUNING_SIZE], double k_acc, double k_mag, double g, double tau,
                          double dt, double tuning[SEPAHRS_TUNING_SIZE])
{
    const double *args[2] = {&tau, &dt};
    double *res[1] = {tuning + SEPAHRS_TUNING_ACC_LOWPASS};
    tuning[SEPAHRS_TUNING_K_ACC] = k_acc;
    tuning[SEPAHRS_TUNING_K_MAG] = k_mag;
    tuning[SEPAHRS_TUNING_GRAVITY] = g;
    sepahrs_accel_lowpass_coefficients(args, res, NULL, NULL, 0);
    memcpy(tuning + SEPAHRS_TUNING_K_REST, old + OLD_BUTTERWORTH_SIZE,
           (OLD_TUNING_SIZE - OLD_BUTTERWORTH_SIZE) * sizeof *tuning);
}
#endif

/*
 * tiny_magnetometer: a magnetometer reading that is tiny but not zero (|m|^2 below the kernels'
 * TINY_SQUARED_NORM = 1e-24, e.g. a sensor returning denormals) passes mag_assessment, which rejects
 * only non-finite values and the sine test (whose products underflow to 0 > 0 * ... in float). The
 * heading alignment by (8)-(9) then divides by a vanishing horizontal field and sets a DCM whose columns
 * are not orthogonal; is_valid_attitude accepts it (it checks the sum of squares only).
 */
#ifndef SEPAHRS_FLOAT
typedef int (*kernel_function)(const double **arg, double **res, casadi_int *iw, double *w, int mem);

/* One sample through the filter kernels as sepahrs_update runs them with correction_period = 0: the
 * prediction on the attitude and the monitor's sample memory, then `correct` on the predicted state. The
 * arguments in the old fused kernel's order: C, bias, monitor, gyr, acc, mag, valid, dt, tuning. */
static void filter_step(kernel_function correct, const double *const args[9], double *const res[4])
{
    double C_hat[9], monitor[SEPAHRS_MONITOR_SIZE];
    const double *predict_args[8], *correct_args[7];
    double *predict_res[2];
    memcpy(monitor, args[2], sizeof monitor);
    predict_args[0] = args[0]; predict_args[1] = args[1]; predict_args[2] = args[2]; predict_args[3] = args[3];
    predict_args[4] = args[4]; predict_args[5] = &args[6][0]; predict_args[6] = args[7]; predict_args[7] = args[8];
    predict_res[0] = C_hat;
    predict_res[1] = monitor;
    sepahrs_filter_predict_dcm(predict_args, predict_res, NULL, NULL, 0);
    correct_args[0] = C_hat; correct_args[1] = args[1]; correct_args[2] = monitor; correct_args[3] = args[5];
    correct_args[4] = &args[6][1]; correct_args[5] = args[7]; correct_args[6] = args[8];
    correct(correct_args, (double **)res, NULL, NULL, 0);
}
#endif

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
 * tau_acc_stage = 1e-6 s: K_a = 1) the step turns up from z to 45 deg, onto the magnetometer: the sine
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

/*
 * gram_schmidt_huge: a filter step (filter_step with sepahrs_filter_correct_dcm_unseparated) on a state whose accelerometer
 * low-pass holds ~1e36 (reached by the fuzzer through an accelerometer sample of -3e38 m/s^2, see
 * accelerometer_spike) returns a DCM that is not orthonormal (max |C^T C - I| = 0.017): column 2 before the
 * Gram-Schmidt of orthonormalized_keeping_up is huge and nearly parallel to column 3, so one projection
 * leaves rounding noise that is not orthogonal to column 3. Double precision only (the inputs are the
 * fuzzer's, bit for bit, ported to the current layout by ported_monitor and ported_tuning).
 */
static int gram_schmidt_huge(void)
{
#ifdef SEPAHRS_FLOAT
    printf("  double-precision case: not applicable\n");
    return 1;
#else
    static const double C[9] = {0x1.142436707a3ffp-7, -0x1.7771cad1322fap-3, 0x1.f74df724ff864p-1,
                                -0x1.5a772a1a27acp-8, 0x1.f74fab62b8b7dp-1, 0x1.778ad322b224cp-3,
                                -0x1.fff98396bc585p-1, -0x1.b9da86c6e5655p-8, 0x1.df65450a18e0dp-8};
    static const double bias[3] = {0x1.2179f37e5030fp-6, 0x1.1df46a2529d39p-5, 0x1.1df46a2529d39p-5};
    static const double old_monitor[OLD_MONITOR_SIZE] = {
        -0x1.eb9cd16049f1ap+119, -0x1.a847c575875f9p+112, 0x1.cc5447731a9a8p+112, 0x1.e697cdeb85aa3p+118,
        0x1.a3f2c17a31961p+111, -0x1.c7a1094ecd474p+111, -0x1.88feb9b73d8f4p+2, 0x1.3a1244a38acdep-4,
        0x1.deeb0302a5dbap+0, -0x1.433a083133dc4p+125, -0x1.0f28dc8b9de09p-1, 0x1.975c794746dfbp+2, 0x0p+0,
        0x1.2e5025f2d07c4p+4, -0x1.5b1bf57a35925p+5, 0x0p+0, 0x0p+0, 0x0p+0, 0x0p+0};
    static const double gyr[3] = {0x1.9p+1, -0x1.2p+0, 0x1.2p+0}, acc[3] = {-0x1.ep+2, 0x1.2p+1, 0x1p+0};
    static const double mag[3] = {0x0p+0, 0x0p+0, 0x1.ep+2}, valid[2] = {1, 1}, dt = 0x1.ccccccccccccdp-7;
    static const double old_tuning[OLD_TUNING_SIZE] = {
        0x1.6eeb31f53a0fdp-17, 0x1.6eeb31f53a0fdp-16, 0x1.6eeb31f53a0fdp-17, -0x1.fd999abe728b9p+0,
        0x1.fb38f129acecp-1, 0x1.c6615cfec0c4p-6, 0x1.1df46a2529d39p-5, 0x1p-1, 0x1.8p+0, 0x1.70618411916p-10,
        0x1.3333333333333p-8, 0x1.1df46a2529d39p-5, INFINITY, 0x1.70618411916p-10, INFINITY, INFINITY, 0x1.4p+4,
        0x1.ep+5, 0x1p-1};
    double monitor[SEPAHRS_MONITOR_SIZE], tuning[SEPAHRS_TUNING_SIZE];
    double C_next[9], bias_next[3], monitor_next[SEPAHRS_MONITOR_SIZE], flags[SEPAHRS_FLAGS_SIZE];
    const double *args[9] = {C, bias, monitor, gyr, acc, mag, valid, &dt, tuning};
    double *res[4] = {C_next, bias_next, monitor_next, flags};
    ported_monitor(old_monitor, monitor);
    ported_tuning(old_tuning, 0x1.82876cccccf9ap-1, 0x1.7082ab90908p-11, 9.81, 3.0, dt, tuning);
    filter_step(sepahrs_filter_correct_dcm_unseparated, args, res);
    printf("  kernel result: max |C^T C - I| = %.3g (tolerance %.0e)\n", dcm_orthonormality_error(C_next),
           NORM_TOLERANCE);
    return dcm_orthonormality_error(C_next) <= NORM_TOLERANCE;
#endif
}

/*
 * gram_schmidt_fallback: orthonormalized_keeping_up (derive/schemes.py) takes c1 = unit(c2 x c3), and where
 * c2 x c3 vanishes the predicted DCM's column 1 -- which need not be orthogonal to the new c3, so the result
 * is not orthonormal (max |C^T C - I| = 0.41). Reached by the fuzzer with K_a = I (dt = 0.5 s,
 * tau_acc_stage = 0.01 s) and a gravity of 1e-85 (valid: > 0): the accelerometer stage makes every column
 * parallel to the accelerometer. The runtime's is_valid_attitude checks only c2 . c3 and the sum of
 * squares, so the state keeps it. Kernel level (filter_step with sepahrs_filter_correct_dcm_columns), the fuzzer's inputs bit for
 * bit, double precision (ported to the current layout by ported_monitor and ported_tuning).
 */
static int gram_schmidt_fallback(void)
{
#ifdef SEPAHRS_FLOAT
    printf("  double-precision case: not applicable\n");
    return 1;
#else
    static const double C[9] = {-0x1.b2780ec585c84p-1, -0x1.0e276c6406e74p-5, 0x1.0e5cacfac08p-1, 0x1.d3c3da115caafp-2, -0x1.1933c4780ddb2p-1, 0x1.664902567f1ebp-1, 0x1.1158e2fedbbd7p-2, 0x1.ab88600ab22cp-1, 0x1.ecaaa8587bb8cp-2};
    static const double bias[3] = {0x1.1df46a2529d39p-5, 0x1.1df46a2529d39p-5, -0x1.1df46a2529d39p-5};
    static const double old_monitor[OLD_MONITOR_SIZE] = {0x1.e505ca174688fp-3, 0x1.69e8ae3faa49cp-1, 0x1.a79302d9861a8p-2, -0x1.46be66c6574c9p-3, -0x1.05fd0bec1ee17p-1, -0x1.2b53c38eab9dap-2, 0x1p-1, 0x1p-1, -0x1.0e95393a6219p-3, 0x1p-1, 0x1p-1, 0x1p-1, 0x0p+0, 0x1p-1, 0x1p-1, 0x0p+0, 0x0p+0, 0x0p+0, 0x0p+0};
    static const double gyr[3] = {0x1p-1, 0x1p-1, 0x1p-1}, acc[3] = {0x1p-1, 0x1p-1, 0x1p-1}, mag[3] = {0x1p-1, 0x1p-1, 0x1p-1}, valid[2] = {0x1p+0, 0x1p+0};
    static const double dt = 0x1p-1, g = 0x1.e2e2e2e2e2e2ep-285;
    static const double old_tuning[OLD_TUNING_SIZE] = {0x1.84ce31e73c06fp-7, 0x1.84ce31e73c06fp-6, 0x1.84ce31e73c06fp-7, -0x1.ab49604d126dap+0, 0x1.6edfa3b8989bap-1, 0x1.43a54e4e98864p-1, 0x1.1df46a2529d39p-5, 0x1p-1, 0x1p-1, 0x1.43a54e4e98864p-1, 0x1.5555555555555p-3, 0x1.1df46a2529d39p-5, INFINITY, 0x1.43a54e4e98864p-1, INFINITY, INFINITY, 0x1.4p+4, 0x1p-1, 0x1p-1};
    double monitor[SEPAHRS_MONITOR_SIZE], tuning[SEPAHRS_TUNING_SIZE];
    double C_next[9], bias_next[3], monitor_next[SEPAHRS_MONITOR_SIZE], flags[SEPAHRS_FLAGS_SIZE];
    const double *args[9] = {C, bias, monitor, gyr, acc, mag, valid, &dt, tuning};
    double *res[4] = {C_next, bias_next, monitor_next, flags};
    ported_monitor(old_monitor, monitor);
    ported_tuning(old_tuning, 1.0, 0x1.9485bc17ea48p-6, g, 3.0, dt, tuning);
    filter_step(sepahrs_filter_correct_dcm_columns, args, res);
    printf("  kernel result: max |C^T C - I| = %.3g (tolerance %.0e)\n", dcm_orthonormality_error(C_next),
           NORM_TOLERANCE);
    return dcm_orthonormality_error(C_next) <= NORM_TOLERANCE;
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
