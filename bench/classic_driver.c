/*
 * N updates of Madgwick's or Mahony's MARG filter (bench/classic_filters.h) from the identity quaternion, for
 * instruction counting, as speed_driver.c.
 * Usage: classic_driver N SAMPLES DT update|quaternion filter=madgwick|mahony   (speed_run.h; quaternion: the
 * quaternion [w x y z] copied out after every update; Madgwick's is in its north-west-up frame, Mahony's in ENU).
 */
#include "classic_filters.h"
#include "speed_run.h"

static volatile float quaternion_sink[4];

int main(int argc, char **argv)
{
    speed_run run;
    classic_filter filter = {{1.0f, 0.0f, 0.0f, 0.0f}, {0.0f, 0.0f, 0.0f}};
    void (*update)(classic_filter *, const float *, const float *, const float *, float);
    float *samples, dt;
    long k;
    int i;
    if (!speed_run_of(argc, argv, &run) || argc != 6
        || (strcmp(argv[5], "filter=madgwick") != 0 && strcmp(argv[5], "filter=mahony") != 0)) {
        fprintf(stderr, "usage: %s " SPEED_RUN_USAGE " filter=madgwick|mahony\n", argv[0]);
        return 2;
    }
    update = strcmp(argv[5], "filter=madgwick") == 0 ? madgwick_update : mahony_update;
    samples = malloc((size_t)run.count * SAMPLE_VALUES * sizeof *samples);
    if (samples == NULL) {
        fprintf(stderr, "%s: no memory\n", argv[0]);
        return 2;
    }
    for (k = 0; k < run.count * SAMPLE_VALUES; ++k) {
        samples[k] = (float)run.samples[k];
    }
    dt = (float)run.dt;
    for (k = 0; k < run.updates; ++k) {
        const float *sample = samples + SAMPLE_VALUES * (k % run.count);
        update(&filter, sample, sample + 3, sample + 6, dt);
        if (run.reads_quaternion) {
            for (i = 0; i < 4; ++i) {
                quaternion_sink[i] = filter.q[i];
            }
        }
    }
    printf("%.6f %.6f %.6f %.6f\n", (double)filter.q[0], (double)filter.q[1], (double)filter.q[2],
           (double)filter.q[3]);
    return 0;
}
