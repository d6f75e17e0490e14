/*
 * N updates of the sepahrs runtime through its public API alone (sepahrs.h), for instruction counting:
 * bench/speed.py runs it under callgrind with N and 2N and divides the difference by N (set-up, reading the
 * samples and the start-up cancel).
 * Usage: speed_driver N SAMPLES DT update|quaternion [attitude=A] [scheme=S] [correction_period=P] [jitter=F]
 *   N SAMPLES DT MODE as every driver (speed_run.h); MODE quaternion reads sepahrs_get_quaternion after every
 *   update. Parameters: the defaults (sepahrs_default_params), but the options' attitude and scheme (their
 *   sepahrs_attitude and sepahrs_scheme values) and correction_period (s); jitter=F: every other sample's dt is
 *   (1 + F) DT (the tunings are recomputed every sample).
 * Double precision, or single with -DSEPAHRS_FLOAT (the samples converted at load). Sources: runtime/c/sepahrs.c
 * and generated/c/sepahrs_filter_<precision>.c.
 */
#include "sepahrs.h"
#include "speed_run.h"

static volatile sepahrs_real quaternion_sink[4];

static const char *const OPTIONS[] = {"attitude", "scheme", "correction_period", "jitter"};
#define OPTION_COUNT 4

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

/* The defaults with the options' attitude, scheme and correction_period. */
static sepahrs_params params_of(int argc, char **argv)
{
    sepahrs_params params;
    const char *attitude = option(argc, argv, "attitude"), *scheme = option(argc, argv, "scheme"),
               *period = option(argc, argv, "correction_period");
    sepahrs_default_params(&params);
    if (attitude != NULL) {
        params.attitude = (sepahrs_attitude)atoi(attitude);
    }
    if (scheme != NULL) {
        params.scheme = (sepahrs_scheme)atoi(scheme);
    }
    if (period != NULL) {
        params.correction_period = (sepahrs_real)atof(period);
    }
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

int main(int argc, char **argv)
{
    speed_run run;
    sepahrs_params params;
    sepahrs_state state;
    sepahrs_status any = SEPAHRS_OK;
    sepahrs_real *samples, dt[2], q[4];
    const char *jitter = option(argc, argv, "jitter");
    long k;
    int i;
    if (!speed_run_of(argc, argv, &run) || !options_known(argc, argv)) {
        fprintf(stderr, "usage: %s " SPEED_RUN_USAGE " [attitude=A] [scheme=S] [correction_period=P] [jitter=F]\n",
                argv[0]);
        return 2;
    }
    params = params_of(argc, argv);
    samples = converted(&run);
    if (samples == NULL || sepahrs_init(&state, &params) != SEPAHRS_OK) {
        fprintf(stderr, "%s: no memory or invalid parameters\n", argv[0]);
        return 2;
    }
    dt[0] = (sepahrs_real)run.dt;
    dt[1] = (sepahrs_real)(jitter == NULL ? run.dt : (1.0 + atof(jitter)) * run.dt);
    for (k = 0; k < run.updates; ++k) {
        const sepahrs_real *sample = samples + SAMPLE_VALUES * (k % run.count);
        any |= sepahrs_update(&state, sample, sample + 3, sample + 6, dt[k & 1]);
        if (run.reads_quaternion) {
            sepahrs_get_quaternion(&state, q);
            for (i = 0; i < 4; ++i) {
                quaternion_sink[i] = q[i];
            }
        }
    }
    sepahrs_get_quaternion(&state, q);
    printf("%.6f %.6f %.6f %.6f status %u\n", (double)q[0], (double)q[1], (double)q[2], (double)q[3], (unsigned)any);
    return 0;
}
