/*
 * N updates of the sepahrs runtime (double) on the samples of speed_samples.h, for
 * instruction counting: bench/speed.py runs it under callgrind with N and 2N and
 * divides the difference by N (set-up and start-up cancel).
 * Usage: speed_driver N SCHEME ATTITUDE MODE   (SCHEME, ATTITUDE: sepahrs_scheme, sepahrs_attitude values)
 *   MODE update: sepahrs_update with the default parameters and a constant dt (the tunings computed once);
 *        jitter: sepahrs_update with dt alternating between two values (the tunings every sample and correction);
 *        every_sample: sepahrs_update with correction_period = 0 (the corrections on every sample);
 *        predict: the prediction kernel sepahrs_filter_predict_<attitude> alone, fed its own motion state;
 *        correct: the correction kernel sepahrs_filter_correct_<attitude>_<scheme> alone on one full interval,
 *        fed its own attitude and memory state, with the tuning of that interval;
 *        paper: the paper's fused update sepahrs_update_<attitude>_<scheme> alone (K = k I with the
 *        runtime's gains), fed its own attitude.
 * Every mode starts from the runtime run on the samples up to a full interval past its first correction, and
 * continues the samples from there. The driver reads the state's fields that have no getter (sepahrs.h): its
 * kernels, tunings and time since the last correction; the kernel modes skip the runtime's checks of a result.
 * Sources: runtime/c/sepahrs.c, generated/c/sepahrs_filter_double.c and generated/c/sepahrs_paper_double.c.
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "sepahrs.h"
#include "sepahrs_paper.h"
#include "speed_samples.h"

/* The paper's fused update of one sample (generated/c/sepahrs_paper.h); attitude: the DCM or the quaternion. */
typedef void (*paper_update)(const sepahrs_real *attitude, const sepahrs_real gyr[3], const sepahrs_real acc[3],
                             const sepahrs_real mag[3], sepahrs_real dt, const sepahrs_real K_a[9],
                             const sepahrs_real K_m[9], sepahrs_real g, sepahrs_real H, sepahrs_real Z,
                             sepahrs_real *attitude_next);

static const paper_update PAPER_UPDATES[2][3] = {
    {sepahrs_update_dcm_unseparated, sepahrs_update_dcm_columns, sepahrs_update_dcm_orthogonal},
    {sepahrs_update_quaternion_unseparated, NULL, sepahrs_update_quaternion_orthogonal},
};

static sepahrs_sample samples[SPEED_SAMPLES];

/* The samples of speed_samples.h, each with its magnetometer, at SPEED_DT. */
static void fill_samples(void)
{
    static double gyr[3 * SPEED_SAMPLES], acc[3 * SPEED_SAMPLES], mag[3 * SPEED_SAMPLES];
    int s;
    speed_samples(gyr, acc, mag);
    for (s = 0; s < SPEED_SAMPLES; ++s) {
        memcpy(samples[s].gyr, gyr + 3 * s, sizeof samples[s].gyr);
        memcpy(samples[s].acc, acc + 3 * s, sizeof samples[s].acc);
        memcpy(samples[s].mag, mag + 3 * s, sizeof samples[s].mag);
        samples[s].mag_valid[0] = 1;
        samples[s].dt[0] = SPEED_DT;
    }
}

/* The k-th sample, cycling over the table. */
static const sepahrs_sample *sample(long k)
{
    return &samples[k % SPEED_SAMPLES];
}

/* sepahrs_update on the k-th sample with dt. */
static sepahrs_status updated(sepahrs_state *state, long k, sepahrs_real dt)
{
    const sepahrs_sample *s = sample(k);
    return sepahrs_update(state, s->gyr, s->acc, s->mag, dt);
}

/* Runs the runtime on the samples until its first correction is past and the next sample corrects: its
 * interval is full and its tunings are those of the samples that follow. Returns the index of that sample. */
static long warmed_up(sepahrs_state *state)
{
    long k = 0;
    do {
        updated(state, k++, SPEED_DT);
    } while (state->correction_tuning.interval[0] == 0
             || state->interval_time + SPEED_DT < state->sample_tuning.interval_end[0]);
    return k;
}

/* sepahrs_update on n samples from the first-th, dt constant or (jitter) 1 % longer every other sample; the OR
 * of the statuses. */
static sepahrs_status updates(sepahrs_state *state, long first, long n, int jitter)
{
    sepahrs_status any = SEPAHRS_OK;
    long k;
    for (k = 0; k < n; ++k) {
        any |= updated(state, first + k, jitter && (k & 1) ? 1.01 * SPEED_DT : SPEED_DT);
    }
    return any;
}

/* The prediction kernel alone on n samples from the first-th, the state's memory and tuning: each call on the
 * previous call's motion state (two buffers, swapped every call). Its last attitude into attitude. */
static void predictions(const sepahrs_state *state, long first, long n, sepahrs_real attitude[9])
{
    const sepahrs_memory *memory = sepahrs_get_memory(state);
    sepahrs_motion motion[2];
    sepahrs_outcome outcome;
    long k;
    motion[0] = *sepahrs_get_motion(state);
    for (k = 0; k < n; ++k) {
        state->kernels->predict(&state->params, &state->sample_tuning, sample(first + k), &motion[k & 1], memory,
                                &motion[!(k & 1)], &outcome);
    }
    memcpy(attitude, motion[n & 1].attitude, sizeof motion[0].attitude);
}

/* The correction kernel alone, n times on the state's full interval with the state's tunings: each call on the
 * previous call's attitude and memory state (the kernel empties the interval: its sums and magnetometer sample
 * are the state's every call). Its last attitude into attitude. */
static void corrections(const sepahrs_state *state, long n, sepahrs_real attitude[9])
{
    sepahrs_motion motion = *sepahrs_get_motion(state), next;
    sepahrs_memory memory[2];
    sepahrs_outcome outcome;
    long k;
    memory[0] = *sepahrs_get_memory(state);
    for (k = 0; k < n; ++k) {
        state->kernels->correct(&state->params, &state->sample_tuning, &state->correction_tuning, &motion,
                                &memory[k & 1], &next, &memory[!(k & 1)], &outcome);
        memcpy(motion.attitude, next.attitude, sizeof motion.attitude);
    }
    memcpy(attitude, motion.attitude, sizeof motion.attitude);
}

/* k I, column-major. */
static void diagonal(sepahrs_real k, sepahrs_real K[9])
{
    memset(K, 0, 9 * sizeof *K);
    K[0] = K[4] = K[8] = k;
}

/* The paper's fused update alone on n samples from the first-th, K_a = k_acc I and K_m = k_mag I of the state's
 * correction tuning, the field its monitor's reference: each call on the previous call's attitude. Its last
 * attitude into attitude. */
static void paper_updates(const sepahrs_state *state, long first, long n, sepahrs_real attitude[9])
{
    const paper_update update = PAPER_UPDATES[state->params.attitude][state->params.scheme];
    const sepahrs_real g = state->params.gravity, *field = sepahrs_get_memory(state)->field_reference;
    sepahrs_real K_a[9], K_m[9], attitudes[2][9];
    long k;
    diagonal(state->correction_tuning.k_acc[0], K_a);
    diagonal(state->correction_tuning.k_mag[0], K_m);
    memcpy(attitudes[0], sepahrs_get_motion(state)->attitude, sizeof attitudes[0]);
    for (k = 0; k < n; ++k) {
        const sepahrs_sample *s = sample(first + k);
        update(attitudes[k & 1], s->gyr, s->acc, s->mag, s->dt[0], K_a, K_m, g, field[0], field[1],
               attitudes[!(k & 1)]);
    }
    memcpy(attitude, attitudes[n & 1], sizeof attitudes[0]);
}

/* The quaternion of a motion state's attitude entries. */
static void quaternion_of(sepahrs_attitude form, const sepahrs_real attitude[9], sepahrs_real q[4])
{
    if (form == SEPAHRS_ATTITUDE_DCM) {
        sepahrs_quaternion_from_dcm(attitude, q);
    } else {
        memcpy(q, attitude, 4 * sizeof *q);
    }
}

/* The modes, as named on the command line. */
enum mode { UPDATE, JITTER, EVERY_SAMPLE, PREDICT, CORRECT, PAPER, MODES };
static const char *const MODE_NAMES[MODES] = {"update", "jitter", "every_sample", "predict", "correct", "paper"};

/* The mode called `name`; MODES if none is. */
static enum mode mode_named(const char *name)
{
    int m = 0;
    while (m < MODES && strcmp(name, MODE_NAMES[m]) != 0) {
        ++m;
    }
    return (enum mode)m;
}

int main(int argc, char **argv)
{
    sepahrs_params params;
    sepahrs_state state;
    sepahrs_status any = SEPAHRS_OK;
    sepahrs_real attitude[9], q[4];
    enum mode mode = argc == 5 ? mode_named(argv[4]) : MODES;
    long n, first;
    if (mode == MODES) {
        fprintf(stderr, "usage: %s N SCHEME ATTITUDE update|jitter|every_sample|predict|correct|paper\n", argv[0]);
        return 2;
    }
    n = atol(argv[1]);
    fill_samples();
    sepahrs_default_params(&params);
    params.scheme = (sepahrs_scheme)atoi(argv[2]);
    params.attitude = (sepahrs_attitude)atoi(argv[3]);
#ifdef CORRECTION_PERIOD
    params.correction_period = CORRECTION_PERIOD; /* -DCORRECTION_PERIOD=... for another default */
#endif
    if (mode == EVERY_SAMPLE) {
        params.correction_period = 0;
    }
    if (sepahrs_init(&state, &params) != SEPAHRS_OK) {
        return 2;
    }
    first = warmed_up(&state);
    if (mode == PREDICT) {
        predictions(&state, first, n, attitude);
    } else if (mode == CORRECT) {
        corrections(&state, n, attitude);
    } else if (mode == PAPER) {
        paper_updates(&state, first, n, attitude);
    } else {
        any = updates(&state, first, n, mode == JITTER);
        memcpy(attitude, sepahrs_get_motion(&state)->attitude, sizeof attitude);
    }
    quaternion_of(params.attitude, attitude, q);
    printf("%.6f %.6f %.6f %.6f status %u\n", q[0], q[1], q[2], q[3], (unsigned)any);
    return 0;
}
