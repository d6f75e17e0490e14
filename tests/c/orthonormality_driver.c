/*
 * Runs the runtime for N updates of a smooth rotation and prints the largest
 * attitude normality error seen at every 1000th update:
 *   DCM: ||C^T C - I||_F,  quaternion: | |q|^2 - 1 |   (computed in double).
 * Usage: orthonormality_driver N SCHEME ATTITUDE   (sepahrs_scheme and sepahrs_attitude values)
 * Built with the library of either precision (runtime/c/Makefile: it holds the paper's
 * kernels too); the truth is propagated with sepahrs_predict_dcm, so it stays orthonormal
 * in float too.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "sepahrs.h"
#include "sepahrs_paper.h" /* sepahrs_predict_dcm */

static double normality_error(const sepahrs_state *state)
{
    sepahrs_real C[9], q[4];
    double worst = 0.0;
    int i, j, k;
    if (state->params.attitude == SEPAHRS_ATTITUDE_QUATERNION) {
        double n2 = 0.0;
        sepahrs_get_quaternion(state, q);
        for (i = 0; i < 4; ++i) {
            n2 += (double)q[i] * (double)q[i];
        }
        return fabs(n2 - 1.0);
    }
    sepahrs_get_dcm(state, C);
    for (i = 0; i < 3; ++i) {
        for (j = 0; j < 3; ++j) {
            double e = (i == j) ? -1.0 : 0.0;
            for (k = 0; k < 3; ++k) {
                e += (double)C[3 * i + k] * (double)C[3 * j + k];
            }
            worst += e * e;
        }
    }
    return sqrt(worst);
}

int main(int argc, char **argv)
{
    const sepahrs_real dt = (sepahrs_real)0.01, g = (sepahrs_real)9.81;
    const sepahrs_real H = (sepahrs_real)19.0, Z = (sepahrs_real)-47.0;
    sepahrs_real truth[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1}, next[9], gyr[3], acc[3], mag[3];
    sepahrs_params params;
    sepahrs_state state;
    long n, k;
    int i;
    double worst = 0.0;
    if (argc != 4) {
        fprintf(stderr, "usage: %s N SCHEME ATTITUDE\n", argv[0]);
        return 2;
    }
    n = atol(argv[1]);
    sepahrs_default_params(&params);
    params.scheme = (sepahrs_scheme)atoi(argv[2]);
    params.attitude = (sepahrs_attitude)atoi(argv[3]);
    if (sepahrs_init(&state, &params) != SEPAHRS_OK) {
        return 2;
    }
    for (k = 0; k < n; ++k) {
        double t = (double)k * (double)dt;
        gyr[0] = (sepahrs_real)(0.7 * sin(0.31 * t) + 0.2 * sin(2.3 * t));
        gyr[1] = (sepahrs_real)(0.5 * sin(0.17 * t + 1.0) + 0.3 * sin(1.7 * t));
        gyr[2] = (sepahrs_real)(0.9 * sin(0.23 * t + 2.0) + 0.1 * sin(3.1 * t));
        sepahrs_predict_dcm(truth, gyr, dt, next);
        memcpy(truth, next, sizeof truth);
        for (i = 0; i < 3; ++i) { /* with a deterministic wobble standing in for noise */
            acc[i] = g * truth[6 + i] + (sepahrs_real)(0.05 * sin(1.3 * (double)k + i));
            mag[i] = H * truth[3 + i] + Z * truth[6 + i] + (sepahrs_real)(0.3 * sin(0.7 * (double)k + i));
        }
        sepahrs_update(&state, gyr, acc, mag, dt);
        if (k % 1000 == 999) {
            double e = normality_error(&state);
            worst = e > worst ? e : worst;
        }
    }
    printf("%.3e\n", worst);
    return 0;
}
