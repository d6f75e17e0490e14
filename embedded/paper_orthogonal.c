/*
 * The paper's 9D orthogonal update embedded alone: the generated sepahrs_update_dcm_orthogonal
 * (exact step, accelerometer stage (14), orthogonal magnetometer stage (17), re-orthonormalisation)
 * called directly on a DCM, fed from volatile "sensor registers". No input checks, bias or disturbance
 * rejection (that is the runtime's sepahrs_update): the caller keeps |gyr| dt <= 1 rad, a finite
 * accelerometer and magnetometer, and the field [H, Z]. Linked with --gc-sections, its .text and stack are
 * the issue-6 budget figures (report.py).
 */
#include "sepahrs_paper.h"

volatile sepahrs_real sensor_gyr[3], sensor_acc[3], sensor_mag[3], output_dcm[9];

int main(void)
{
    static sepahrs_real C[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1}, C_next[9];
    /* K = k I, k = 1 - exp(-dt / tau): tau 3 s (accelerometer) and 9 s (magnetometer) at dt = 0.01 s. */
    static const sepahrs_real K_a[9] = {3.3278e-3f, 0, 0, 0, 3.3278e-3f, 0, 0, 0, 3.3278e-3f};
    static const sepahrs_real K_m[9] = {1.1105e-3f, 0, 0, 0, 1.1105e-3f, 0, 0, 0, 1.1105e-3f};
    static const sepahrs_real dt = 0.01f, g = 9.81f, H = 20.0f, Z = -45.0f;
    sepahrs_real gyr[3], acc[3], mag[3];
    int i, k;
    for (k = 0; k < 1000; ++k) {
        for (i = 0; i < 3; ++i) {
            gyr[i] = sensor_gyr[i];
            acc[i] = sensor_acc[i];
            mag[i] = sensor_mag[i];
        }
        sepahrs_update_dcm_orthogonal(C, gyr, acc, mag, dt, K_a, K_m, g, H, Z, C_next);
        for (i = 0; i < 9; ++i) {
            C[i] = C_next[i];
            output_dcm[i] = C[i];
        }
    }
    return 0;
}
