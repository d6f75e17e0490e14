/*
 * sepahrs example: a sensor turning at a constant rate, simulated with the
 * paper's generated kernels, estimated with the runtime; prints estimate, truth,
 * the estimated gyroscope bias and the sizes of the runtime's structs.
 */
#include <stdio.h>
#include <string.h>

#include "sepahrs.h"       /* the runtime; includes the generated sepahrs_filter.h */
#include "sepahrs_paper.h" /* the paper's kernels: the simulated truth's exact step */

#define SAMPLES 500
#define DT ((sepahrs_real)0.01)           /* s, 100 Hz */
#define GRAVITY ((sepahrs_real)9.81)      /* m/s^2 */
#define FIELD_H ((sepahrs_real)20.0)      /* uT, horizontal Earth field */
#define FIELD_Z ((sepahrs_real)-44.0)     /* uT, up component (northern hemisphere) */

/* acc = g C[:, 2], mag = C [0 H Z]: what the sensor reads at rest in attitude C (column-major). */
static void sensor_readings(const sepahrs_real C[9], sepahrs_real acc[3], sepahrs_real mag[3])
{
    int i;
    for (i = 0; i < 3; ++i) {
        acc[i] = GRAVITY * C[6 + i];
        mag[i] = FIELD_H * C[3 + i] + FIELD_Z * C[6 + i];
    }
}

static void print_quaternion(const char *label, const sepahrs_real q[4])
{
    printf("%s [% .6f % .6f % .6f % .6f]\n", label, (double)q[0], (double)q[1], (double)q[2], (double)q[3]);
}

int main(void)
{
    const sepahrs_real start_euler[3] = {(sepahrs_real)0.5, (sepahrs_real)0.1, (sepahrs_real)-0.2}; /* rad */
    const sepahrs_real gyr[3] = {(sepahrs_real)0.3, (sepahrs_real)-0.2, (sepahrs_real)0.6};        /* rad/s */
    const sepahrs_real dt = DT;
    sepahrs_real truth[9], next[9], acc[3], mag[3], q[4], q_true[4], bias[3];
    sepahrs_params params;
    sepahrs_state state;
    sepahrs_status any = SEPAHRS_OK;
    int k;

    if (sizeof(sepahrs_state) != sepahrs_state_size()) {
        fprintf(stderr, "sepahrs_state differs from the library's: define SEPAHRS_FLOAT exactly when it does\n");
        return 1;
    }
    sepahrs_default_params(&params);
    if (sepahrs_init(&state, &params) != SEPAHRS_OK) {
        return 1;
    }
    sepahrs_dcm_from_euler(start_euler, truth);
    for (k = 0; k < SAMPLES; ++k) {
        if (k > 0) { /* the truth turns exactly by gyr * dt per sample */
            sepahrs_dcm_step_exact(truth, gyr, dt, next);
            memcpy(truth, next, sizeof truth);
        }
        sensor_readings(truth, acc, mag);
        any |= sepahrs_update(&state, gyr, acc, mag, dt);
    }
    sepahrs_quaternion_from_dcm(truth, q_true);
    sepahrs_get_quaternion(&state, q);
    print_quaternion("estimate", q);
    print_quaternion("truth   ", q_true);
    sepahrs_get_bias(&state, bias);
    printf("bias [% .3e % .3e % .3e] rad/s\n", (double)bias[0], (double)bias[1], (double)bias[2]);
    printf("sizeof(sepahrs_params) = %u bytes, sizeof(sepahrs_state) = %u bytes (%s)\n",
           (unsigned)sizeof(sepahrs_params), (unsigned)sizeof(sepahrs_state),
           sizeof(sepahrs_real) == sizeof(float) ? "float" : "double");
    printf("status flags over the run: %u\n", (unsigned)any);
    return any == SEPAHRS_OK ? 0 : 1;
}
