/*
 * N updates of VQF (C++, double, the full version with rest detection, motion bias estimation and magnetic
 * disturbance rejection; default parameters, VQF(DT)) for instruction counting, as speed_driver.c; built with
 * -DBASIC_VQF, of BasicVQF (no bias estimation, no disturbance rejection; BasicVQF(DT)) instead.
 * Usage: vqf_driver N SAMPLES DT update|quaternion   (speed_run.h; quaternion: getQuat9D after every update).
 * Sources: the installed vqf package's cpp/vqf.cpp, or cpp/basicvqf.cpp (bench/peers.py).
 */
#include "speed_run.h"
#ifdef BASIC_VQF
#include "basicvqf.hpp"
typedef BasicVQF Filter;
#else
#include "vqf.hpp"
typedef VQF Filter;
#endif

static volatile double quaternion_sink[4];

int main(int argc, char **argv)
{
    speed_run run;
    if (!speed_run_of(argc, argv, &run) || argc != 5) {
        fprintf(stderr, "usage: %s " SPEED_RUN_USAGE "\n", argv[0]);
        return 2;
    }
    Filter vqf(run.dt);
    double q[4];
    for (long k = 0; k < run.updates; ++k) {
        double *sample = run.samples + SAMPLE_VALUES * (k % run.count);
        vqf.update(sample, sample + 3, sample + 6);
        if (run.reads_quaternion) {
            vqf.getQuat9D(q);
            for (int i = 0; i < 4; ++i) {
                quaternion_sink[i] = q[i];
            }
        }
    }
    vqf.getQuat9D(q);
    printf("%.6f %.6f %.6f %.6f\n", q[0], q[1], q[2], q[3]);
    return 0;
}
