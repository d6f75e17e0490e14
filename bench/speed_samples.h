/*
 * Synthetic samples for the instruction-count drivers of bench/speed.py (C and C++):
 * a DCM C_{n->b} turned by a smooth body rate with the exact (Rodrigues) step,
 * acc = g c3 + a small wobble, mag = C [0 H Z] + a small wobble, dt = SPEED_DT (0.01 s unless
 * -DSPEED_DT=... : bench/speed.py also counts at the BROAD recordings' rate).
 * Computed once into buffers before the counted loop, which cycles over them.
 */
#ifndef SPEED_SAMPLES_H
#define SPEED_SAMPLES_H

#include <math.h>

#define SPEED_SAMPLES 1000
#ifndef SPEED_DT
#define SPEED_DT 0.01
#endif

/* C <- exp(-[phi x]) C for the rotation vector phi = w dt (column-major C). */
static void speed_rotate(double C[9], const double w[3], double dt)
{
    double phi[3] = {w[0] * dt, w[1] * dt, w[2] * dt}, R[9], out[9];
    double angle = sqrt(phi[0] * phi[0] + phi[1] * phi[1] + phi[2] * phi[2]);
    double s = angle > 1e-12 ? sin(angle) / angle : 1.0, c = angle > 1e-12 ? (1.0 - cos(angle)) / (angle * angle) : 0.5;
    double S[9] = {0.0, -phi[2], phi[1], phi[2], 0.0, -phi[0], -phi[1], phi[0], 0.0}; /* -[phi x], column-major */
    int i, j, k;
    for (i = 0; i < 3; ++i) {
        for (j = 0; j < 3; ++j) {
            double SS = 0.0;
            for (k = 0; k < 3; ++k) {
                SS += S[3 * k + i] * S[3 * j + k];
            }
            R[3 * j + i] = (i == j ? 1.0 : 0.0) + s * S[3 * j + i] + c * SS;
        }
    }
    for (i = 0; i < 3; ++i) {
        for (j = 0; j < 3; ++j) {
            out[3 * j + i] = R[i] * C[3 * j] + R[3 + i] * C[3 * j + 1] + R[6 + i] * C[3 * j + 2];
        }
    }
    for (i = 0; i < 9; ++i) {
        C[i] = out[i];
    }
}

/* SPEED_SAMPLES rows of gyr, acc, mag (row-major n x 3). */
static void speed_samples(double *gyr, double *acc, double *mag)
{
    const double g = 9.81, H = 19.0, Z = -47.0;
    double C[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    int k, i;
    for (k = 0; k < SPEED_SAMPLES; ++k) {
        double t = k * SPEED_DT, *w = gyr + 3 * k;
        w[0] = 0.7 * sin(0.31 * t) + 0.2 * sin(2.3 * t);
        w[1] = 0.5 * sin(0.17 * t + 1.0) + 0.3 * sin(1.7 * t);
        w[2] = 0.9 * sin(0.23 * t + 2.0) + 0.1 * sin(3.1 * t);
        speed_rotate(C, w, SPEED_DT);
        for (i = 0; i < 3; ++i) {
            acc[3 * k + i] = g * C[6 + i] + 0.05 * sin(1.3 * k + i);
            mag[3 * k + i] = H * C[3 + i] + Z * C[6 + i] + 0.3 * sin(0.7 * k + i);
        }
    }
}

#endif /* SPEED_SAMPLES_H */
