/*
 * N updates of the sepahrs runtime through its public API alone (sepahrs.h), for instruction counting:
 * bench/speed.py runs it under callgrind with N and 2N and divides the difference by N (set-up, reading the
 * samples and the start-up cancel).
 * Usage: speed_driver N SAMPLES DT update|quaternion [preset=paper_mode] [attitude=A] [scheme=S]
 *                    [correction_period=P] [bias_update_period=B] [heading_update_period=H]
 *                    [mag_mean_rotation=R] [jitter=F] [with_6d=1|own]
 *   N SAMPLES DT MODE as every driver (speed_run.h); MODE quaternion reads sepahrs_get_quaternion after every
 *   update. Parameters: the defaults (sepahrs_default_params; preset=paper_mode: sepahrs_paper_mode_params), but
 *   the options' attitude and scheme (their sepahrs_attitude and sepahrs_scheme values), correction_period,
 *   bias_update_period and heading_update_period (s), mag_mean_rotation (rad); jitter=F: every other sample's
 *   dt is (1 + F) DT (the tunings are recomputed every sample); with_6d=1: a second state updated without the magnetometer beside the first
 *   (the 6D output), its quaternion read too;
 *   with_6d=own: the state's own 6D quaternion read too (sepahrs_get_quaternion_6d, the heading-offset form).
 * Double precision, or single with -DSEPAHRS_FLOAT (the samples converted at load). Sources: runtime/c/sepahrs.c
 * and generated/c/sepahrs_filter_<precision>.c.
 */
#include "sepahrs.h"
#include "speed_run.h"

static volatile sepahrs_real quaternion_sink[4];

static const char *const OPTIONS[] = {"preset", "attitude", "scheme", "correction_period", "bias_update_period",
                                     "heading_update_period", "mag_mean_rotation", "jitter", "with_6d"};
#define OPTION_COUNT 9

/* The value of arg if it is key=value, else NULL. */
static const char *value_of(const char *arg, const char *key)
{
    size_t length = strlen(key);
    return strncmp(arg, key, length) == 0 && arg[length] == '=' ? arg + length + 1 : NULL;
}

/* The value of option `key` among argv[5...], or NULL if it is not given. */
static const char *option(int argc, char **argv, const char *key)
{
    int i;
    for (i = 5; i < argc; ++i) {
        if (value_of(argv[i], key) != NULL) {
            return value_of(argv[i], key);
        }
    }
    return NULL;
}

/* 1 if every argv[5...] is key=value with one of OPTIONS' keys. */
static int options_known(int argc, char **argv)
{
    int i, k, known;
    for (i = 5; i < argc; ++i) {
        for (k = 0, known = 0; k < OPTION_COUNT; ++k) {
            known |= value_of(argv[i], OPTIONS[k]) != NULL;
        }
        if (!known) {
            return 0;
        }
    }
    return 1;
}

/* *value set to option `key`'s number, if it is given. */
static void real_option(int argc, char **argv, const char *key, sepahrs_real *value)
{
    const char *text = option(argc, argv, key);
    if (text != NULL) {
        *value = (sepahrs_real)atof(text);
    }
}

/* The defaults (or the preset's) with the options' attitude, scheme and periods. */
static sepahrs_params params_of(int argc, char **argv)
{
    sepahrs_params params;
    const char *preset = option(argc, argv, "preset"), *attitude = option(argc, argv, "attitude"),
               *scheme = option(argc, argv, "scheme");
    if (preset != NULL && strcmp(preset, "paper_mode") == 0) {
        sepahrs_paper_mode_params(&params);
    } else {
        sepahrs_default_params(&params);
    }
    if (attitude != NULL) {
        params.attitude = (sepahrs_attitude)atoi(attitude);
    }
    if (scheme != NULL) {
        params.scheme = (sepahrs_scheme)atoi(scheme);
    }
    real_option(argc, argv, "correction_period", &params.correction_period);
    real_option(argc, argv, "bias_update_period", &params.bias_update_period);
    real_option(argc, argv, "heading_update_period", &params.heading_update_period);
    real_option(argc, argv, "mag_mean_rotation", &params.mag_mean_rotation);
    return params;
}

/* The run's samples in sepahrs_real (malloc'd). */
static sepahrs_real *converted(const speed_run *run)
{
    sepahrs_real *samples = malloc((size_t)run->count * SAMPLE_VALUES * sizeof *samples);
    long i;
    for (i = 0; samples != NULL && i < run->count * SAMPLE_VALUES; ++i) {
        samples[i] = (sepahrs_real)run->samples[i];
    }
    return samples;
}

/* The quaternion of `state` stored to the volatile sink, so that the read cannot be optimised away. */
#define QUATERNION_READ(state)                \
    do {                                      \
        sepahrs_real q_[4];                   \
        int i_;                               \
        sepahrs_get_quaternion((state), q_);  \
        for (i_ = 0; i_ < 4; ++i_) {          \
            quaternion_sink[i_] = q_[i_];     \
        }                                     \
    } while (0)

/* The run's updates of the 9D state: the flags of any. */
static sepahrs_status updates(const speed_run *run, const sepahrs_real *samples, const sepahrs_real dt[2],
                              sepahrs_state *state)
{
    sepahrs_status any = SEPAHRS_OK;
    long k;
    for (k = 0; k < run->updates; ++k) {
        const sepahrs_real *sample = samples + SAMPLE_VALUES * (k % run->count);
        any |= sepahrs_update(state, sample, sample + 3, sample + 6, dt[k & 1]);
        if (run->reads_quaternion) {
            QUATERNION_READ(state);
        }
    }
    return any;
}

/* The same with the 6D quaternion read too: of a 6D state beside (updated without the magnetometer), or, with
 * state_6d NULL, the state's own (sepahrs_get_quaternion_6d); a loop of its own, so that the 9D loop's count has
 * no branch for it. */
static sepahrs_status updates_with_6d(const speed_run *run, const sepahrs_real *samples, const sepahrs_real dt[2],
                                      sepahrs_state *state, sepahrs_state *state_6d)
{
    sepahrs_status any = SEPAHRS_OK;
    sepahrs_real q6[4];
    long k;
    int i;
    for (k = 0; k < run->updates; ++k) {
        const sepahrs_real *sample = samples + SAMPLE_VALUES * (k % run->count);
        any |= sepahrs_update(state, sample, sample + 3, sample + 6, dt[k & 1]);
        if (state_6d != NULL) {
            any |= sepahrs_update(state_6d, sample, sample + 3, NULL, dt[k & 1]) & ~SEPAHRS_MAG_MISSING;
        }
        if (run->reads_quaternion) {
            QUATERNION_READ(state);
            if (state_6d != NULL) {
                QUATERNION_READ(state_6d);
            } else {
                any |= sepahrs_get_quaternion_6d(state, q6);
                for (i = 0; i < 4; ++i) {
                    quaternion_sink[i] = q6[i];
                }
            }
        }
    }
    return any;
}

int main(int argc, char **argv)
{
    speed_run run;
    sepahrs_params params;
    sepahrs_state state, state_6d;
    sepahrs_status any;
    sepahrs_real *samples, dt[2], q[4];
    const char *jitter = option(argc, argv, "jitter"), *preset = option(argc, argv, "preset");
    const char *with_6d = option(argc, argv, "with_6d");
    const int own_6d = with_6d != NULL && strcmp(with_6d, "own") == 0;
    if (!speed_run_of(argc, argv, &run) || !options_known(argc, argv)
        || (preset != NULL && strcmp(preset, "paper_mode") != 0)
        || (with_6d != NULL && !own_6d && strcmp(with_6d, "1") != 0)) {
        fprintf(stderr, "usage: %s " SPEED_RUN_USAGE " [preset=paper_mode] [attitude=A] [scheme=S] "
                "[correction_period=P] [bias_update_period=B] [heading_update_period=H] [mag_mean_rotation=R] "
                "[jitter=F] [with_6d=1|own]\n", argv[0]);
        return 2;
    }
    params = params_of(argc, argv);
    samples = converted(&run);
    if (samples == NULL || sepahrs_init(&state, &params) != SEPAHRS_OK
        || sepahrs_init(&state_6d, &params) != SEPAHRS_OK) {
        fprintf(stderr, "%s: no memory or invalid parameters\n", argv[0]);
        return 2;
    }
    dt[0] = (sepahrs_real)run.dt;
    dt[1] = (sepahrs_real)(jitter == NULL ? run.dt : (1.0 + atof(jitter)) * run.dt);
    any = with_6d == NULL ? updates(&run, samples, dt, &state)
                          : updates_with_6d(&run, samples, dt, &state, own_6d ? NULL : &state_6d);
    sepahrs_get_quaternion(&state, q);
    printf("%.6f %.6f %.6f %.6f status %u\n", (double)q[0], (double)q[1], (double)q[2], (double)q[3], (unsigned)any);
    return 0;
}
