/*
 * The smallest firmware using the runtime: the default (orthogonal scheme, heading-offset form)
 * estimator fed from volatile "sensor registers", the generated filter file built with
 * SEPAHRS_ONLY_ATTITUDE / SEPAHRS_ONLY_SCHEME (its kernel table refers to that form's orthogonal
 * kernels alone). Linked with --gc-sections, its .text is what the full estimator costs in flash
 * (see docs/embedding.md).
 */
#include "sepahrs.h"

volatile sepahrs_real sensor_gyr[3], sensor_acc[3], sensor_mag[3], output_quaternion[4];

int main(void)
{
    sepahrs_params params;
    static sepahrs_state state;
    sepahrs_real gyr[3], acc[3], mag[3], q[4];
    int i, k;
    sepahrs_default_params(&params);
    sepahrs_init(&state, &params);
    for (k = 0; k < 1000; ++k) {
        for (i = 0; i < 3; ++i) {
            gyr[i] = sensor_gyr[i];
            acc[i] = sensor_acc[i];
            mag[i] = sensor_mag[i];
        }
        sepahrs_update(&state, gyr, acc, mag, (sepahrs_real)0.01);
        sepahrs_get_quaternion(&state, q);
        for (i = 0; i < 4; ++i) {
            output_quaternion[i] = q[i];
        }
    }
    return 0;
}
