/*
 * N updates of x-io Fusion (C, float: FusionAhrsUpdate with gyroscope, accelerometer and magnetometer) for
 * instruction counting, as speed_driver.c. Settings: x-io's recommended ones (fusion_settings.h) at a sample
 * rate of 1 / DT. The samples are converted at load to Fusion's units
 * (deg/s, g; the magnetometer's unit is free).
 * Usage: fusion_driver N SAMPLES DT update|quaternion   (speed_run.h; quaternion: FusionAhrsGetQuaternion after
 * every update). Sources: Fusion's FusionAhrs.c (bench/peers.py).
 */
#include "fusion_settings.h"
#include "speed_run.h"

#define DEGREES_PER_RADIAN 57.29577951308232
#define STANDARD_GRAVITY 9.81 /* m/s^2 per g, as bench/accuracy.py gives Fusion its accelerometer */

static volatile float quaternion_sink[4];

/* The run's samples as FusionVector triples gyr (deg/s), acc (g), mag (malloc'd). */
static FusionVector *converted(const speed_run *run)
{
    static const double SCALE[3] = {DEGREES_PER_RADIAN, 1.0 / STANDARD_GRAVITY, 1.0};
    FusionVector *samples = malloc((size_t)run->count * 3 * sizeof *samples);
    long i;
    int j;
    for (i = 0; samples != NULL && i < run->count * 3; ++i) {
        for (j = 0; j < 3; ++j) {
            samples[i].array[j] = (float)(SCALE[i % 3] * run->samples[3 * i + j]);
        }
    }
    return samples;
}

int main(int argc, char **argv)
{
    speed_run run;
    FusionAhrs ahrs;
    FusionAhrsSettings settings;
    FusionVector *samples;
    FusionQuaternion q;
    long k;
    int i;
    if (!speed_run_of(argc, argv, &run) || argc != 5) {
        fprintf(stderr, "usage: %s " SPEED_RUN_USAGE "\n", argv[0]);
        return 2;
    }
    samples = converted(&run);
    if (samples == NULL) {
        return 2;
    }
    settings = fusion_recommended_settings((float)(1.0 / run.dt));
    FusionAhrsInitialise(&ahrs);
    FusionAhrsSetSettings(&ahrs, &settings);
    for (k = 0; k < run.updates; ++k) {
        const FusionVector *sample = samples + 3 * (k % run.count);
        FusionAhrsUpdate(&ahrs, sample[0], sample[1], sample[2]);
        if (run.reads_quaternion) {
            q = FusionAhrsGetQuaternion(&ahrs);
            for (i = 0; i < 4; ++i) {
                quaternion_sink[i] = q.array[i];
            }
        }
    }
    q = FusionAhrsGetQuaternion(&ahrs);
    printf("%.6f %.6f %.6f %.6f\n", (double)q.array[0], (double)q.array[1], (double)q.array[2], (double)q.array[3]);
    return 0;
}
