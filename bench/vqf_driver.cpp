/*
 * N updates of VQF (C++, double, full version with rest detection, motion bias estimation and
 * magnetic disturbance rejection) on the samples of speed_samples.h; counted like speed_driver.c.
 * Usage: vqf_driver N
 */
#include <cstdio>
#include <cstdlib>

#include "speed_samples.h"
#include "vqf.hpp"

static double gyr[3 * SPEED_SAMPLES], acc[3 * SPEED_SAMPLES], mag[3 * SPEED_SAMPLES];

int main(int argc, char **argv)
{
    if (argc != 2) {
        std::fprintf(stderr, "usage: %s N\n", argv[0]);
        return 2;
    }
    long n = std::atol(argv[1]);
    speed_samples(gyr, acc, mag);
    VQF vqf(SPEED_DT);
    for (long k = 0; k < n; ++k) {
        int s = static_cast<int>(k % SPEED_SAMPLES);
        vqf.update(gyr + 3 * s, acc + 3 * s, mag + 3 * s);
    }
    double q[4];
    vqf.getQuat9D(q);
    std::printf("%.6f %.6f %.6f %.6f\n", q[0], q[1], q[2], q[3]);
    return 0;
}
