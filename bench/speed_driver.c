/*
 * N updates of the sepahrs runtime (double) on the samples of speed_samples.h, for
 * instruction counting: bench/speed.py runs it under callgrind with N and 2N and
 * divides the difference by N (set-up and start-up cancel).
 * Usage: speed_driver N SCHEME ATTITUDE MODE
 *   MODE update: sepahrs_update with the default parameters and a constant dt (the tuning is computed once);
 *        jitter: sepahrs_update with dt alternating between two values (the tuning every sample and correction);
 *        every_sample: sepahrs_update with correction_period = 0 (the corrections on every sample);
 *        predict: the prediction kernel sepahrs_filter_predict_<attitude> alone, fed back its own outputs;
 *        correct: the correction kernel sepahrs_filter_correct_<attitude>_<scheme> alone, fed back its own
 *        outputs, with the tuning of the default correction interval;
 *        paper: the paper's fused update sepahrs_update_<attitude>_<scheme> alone (K = k I with the
 *        runtime's gains), fed back its own attitude.
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "sepahrs.h"
#include "speed_samples.h"

typedef int (*kernel_function)(const casadi_real **arg, casadi_real **res, casadi_int *iw, casadi_real *w, int mem);

static const kernel_function PREDICTIONS[2] = {sepahrs_filter_predict_dcm, sepahrs_filter_predict_quaternion};

static const kernel_function CORRECTIONS[2][3] = {
    {sepahrs_filter_correct_dcm_unseparated, sepahrs_filter_correct_dcm_columns,
     sepahrs_filter_correct_dcm_orthogonal},
    {sepahrs_filter_correct_quaternion_unseparated, NULL, sepahrs_filter_correct_quaternion_orthogonal},
};

static const kernel_function PAPER_UPDATES[2][3] = {
    {sepahrs_update_dcm_unseparated, sepahrs_update_dcm_columns, sepahrs_update_dcm_orthogonal},
    {sepahrs_update_quaternion_unseparated, NULL, sepahrs_update_quaternion_orthogonal},
};

static double gyr[3 * SPEED_SAMPLES], acc[3 * SPEED_SAMPLES], mag[3 * SPEED_SAMPLES];

/* The prediction kernel alone, n times, on the state of an initialised runtime. */
static void prediction_only(sepahrs_state *state, long n, kernel_function kernel)
{
    const double acc_valid = 1.0, dt = SPEED_DT;
    double attitude[9], memory[SEPAHRS_SAMPLE_MEMORY_SIZE];
    const double *args[8];
    double *res[2] = {attitude, memory};
    long k;
    for (k = 0; k < n; ++k) {
        int s = (int)(k % SPEED_SAMPLES);
        args[0] = state->attitude; args[1] = state->bias; args[2] = state->monitor; args[3] = gyr + 3 * s;
        args[4] = acc + 3 * s; args[5] = &acc_valid; args[6] = &dt; args[7] = state->tuning;
        kernel(args, res, NULL, NULL, 0);
        memcpy(state->attitude, attitude, sizeof attitude);
        memcpy(state->monitor, memory, sizeof memory);
    }
}

/* The correction kernel alone, n times, on the state of an initialised runtime. */
static void correction_only(sepahrs_state *state, long n, kernel_function kernel)
{
    const double mag_valid = 1.0, interval = state->tuning_interval;
    double attitude[9], bias[3], monitor[SEPAHRS_MONITOR_SIZE], flags[SEPAHRS_FLAGS_SIZE];
    const double *args[7];
    double *res[4] = {attitude, bias, monitor, flags};
    long k;
    for (k = 0; k < n; ++k) {
        int s = (int)(k % SPEED_SAMPLES);
        args[0] = state->attitude; args[1] = state->bias; args[2] = state->monitor; args[3] = mag + 3 * s;
        args[4] = &mag_valid; args[5] = &interval; args[6] = state->tuning;
        kernel(args, res, NULL, NULL, 0);
        memcpy(state->attitude, attitude, sizeof attitude);
        memcpy(state->bias, bias, sizeof bias);
        memcpy(state->monitor, monitor, sizeof monitor);
    }
}

/* The paper's fused update alone, n times, from the attitude of an initialised runtime. */
static void paper_only(sepahrs_state *state, long n, kernel_function update)
{
    const double dt = SPEED_DT, g = state->params.gravity;
    const double k_a = state->tuning[SEPAHRS_TUNING_K_ACC], k_m = state->tuning[SEPAHRS_TUNING_K_MAG];
    const double K_a[9] = {k_a, 0, 0, 0, k_a, 0, 0, 0, k_a}, K_m[9] = {k_m, 0, 0, 0, k_m, 0, 0, 0, k_m};
    const double *H = state->monitor + SEPAHRS_MONITOR_FIELD_REFERENCE, *Z = H + 1;
    double next[9];
    const double *args[10];
    double *res[1] = {next};
    long k;
    for (k = 0; k < n; ++k) {
        int s = (int)(k % SPEED_SAMPLES);
        args[0] = state->attitude; args[1] = gyr + 3 * s; args[2] = acc + 3 * s; args[3] = mag + 3 * s;
        args[4] = &dt; args[5] = K_a; args[6] = K_m; args[7] = &g; args[8] = H; args[9] = Z;
        update(args, res, NULL, NULL, 0);
        memcpy(state->attitude, next, sizeof next);
    }
}

int main(int argc, char **argv)
{
    sepahrs_params params;
    sepahrs_state state;
    sepahrs_status any = 0;
    double q[4];
    long n, k;
    if (argc != 5) {
        fprintf(stderr, "usage: %s N SCHEME ATTITUDE update|jitter|every_sample|predict|correct|paper\n", argv[0]);
        return 2;
    }
    n = atol(argv[1]);
    speed_samples(gyr, acc, mag);
    sepahrs_default_params(&params);
    params.scheme = (sepahrs_scheme)atoi(argv[2]);
    params.attitude = (sepahrs_attitude)atoi(argv[3]);
#ifdef CORRECTION_PERIOD
    params.correction_period = CORRECTION_PERIOD; /* -DCORRECTION_PERIOD=... for another default */
#endif
    if (strcmp(argv[4], "every_sample") == 0) {
        params.correction_period = 0;
    }
    if (sepahrs_init(&state, &params) != SEPAHRS_OK) {
        return 2;
    }
    for (k = 0; k * SPEED_DT <= params.correction_period; ++k) {
        any |= sepahrs_update(&state, gyr, acc, mag, SPEED_DT); /* up to the first correction: its tuning */
    }
    if (strcmp(argv[4], "predict") == 0) {
        prediction_only(&state, n, PREDICTIONS[params.attitude]);
    } else if (strcmp(argv[4], "correct") == 0) {
        correction_only(&state, n, CORRECTIONS[params.attitude][params.scheme]);
    } else if (strcmp(argv[4], "paper") == 0) {
        paper_only(&state, n, PAPER_UPDATES[params.attitude][params.scheme]);
    } else {
        int jitter = strcmp(argv[4], "jitter") == 0;
        for (k = 0; k < n; ++k) {
            int s = (int)(k % SPEED_SAMPLES);
            double dt = jitter && (k & 1) ? 1.01 * SPEED_DT : SPEED_DT;
            any |= sepahrs_update(&state, gyr + 3 * s, acc + 3 * s, mag + 3 * s, dt);
        }
    }
    sepahrs_get_quaternion(&state, q);
    printf("%.6f %.6f %.6f %.6f status %u\n", q[0], q[1], q[2], q[3], (unsigned)any);
    return 0;
}
