/*
 * What the instruction-count drivers of bench/speed.py share (C and C++): their common arguments
 * N SAMPLES DT MODE and the samples file. speed.py writes SAMPLES once: rows of SAMPLE_VALUES float64 in the
 * machine's byte order, gyr[3] rad/s, acc[3] m/s^2, mag[3] (any unit). A driver reads it at start (in both
 * the N and the 2N run, so it cancels) and makes N updates, the k-th on sample k % count, every one with dt s.
 * MODE update: the update alone; quaternion: the update and the quaternion read after it.
 */
#ifndef SPEED_RUN_H
#define SPEED_RUN_H

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define SAMPLE_VALUES 9 /* gyr[3] acc[3] mag[3] */
#define SPEED_RUN_USAGE "N SAMPLES DT update|quaternion"

typedef struct {
    long updates;         /* N */
    double *samples;      /* count x SAMPLE_VALUES, row-major */
    long count;
    double dt;            /* s */
    int reads_quaternion; /* MODE quaternion */
} speed_run;

/* The samples of the file at path (malloc'd), their count into *count; NULL if it cannot be read. */
static double *samples_read(const char *path, long *count)
{
    FILE *file = fopen(path, "rb");
    double *samples = NULL;
    long bytes;
    if (file == NULL) {
        return NULL;
    }
    if (fseek(file, 0, SEEK_END) == 0 && (bytes = ftell(file)) >= (long)(SAMPLE_VALUES * sizeof(double))) {
        *count = bytes / (long)(SAMPLE_VALUES * sizeof(double));
        samples = (double *)malloc((size_t)*count * SAMPLE_VALUES * sizeof(double));
        rewind(file);
        if (samples != NULL && fread(samples, SAMPLE_VALUES * sizeof(double), (size_t)*count, file) != (size_t)*count) {
            free(samples);
            samples = NULL;
        }
    }
    fclose(file);
    return samples;
}

/* argv[1..4] into *run, its samples read; 0 (with a note on stderr) if they are not valid. */
static int speed_run_of(int argc, char **argv, speed_run *run)
{
    if (argc < 5 || (strcmp(argv[4], "update") != 0 && strcmp(argv[4], "quaternion") != 0)) {
        return 0;
    }
    run->updates = atol(argv[1]);
    run->dt = atof(argv[3]);
    run->reads_quaternion = strcmp(argv[4], "quaternion") == 0;
    run->samples = samples_read(argv[2], &run->count);
    if (run->samples == NULL) {
        fprintf(stderr, "%s: cannot read the samples of %s\n", argv[0], argv[2]);
    }
    return run->samples != NULL && run->updates > 0 && run->dt > 0.0;
}

#endif
