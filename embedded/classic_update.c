/*
 * Madgwick's or Mahony's 9D update (CLASSIC_UPDATE: madgwick_update or mahony_update, from classic_filters.c)
 * embedded as the minimal firmware embeds sepahrs (minimal_orthogonal.c): one update per sample fed from
 * volatile "sensor registers" (rad/s, m/s^2, any unit), its quaternion copied out. Linked with --gc-sections
 * for the report's comparison (report.py).
 */
#define CLASSIC_DECLARATIONS
#include "classic_filters.h"

#ifndef CLASSIC_UPDATE
#error "build with -DCLASSIC_UPDATE=madgwick_update or -DCLASSIC_UPDATE=mahony_update"
#endif

volatile float sensor_gyr[3], sensor_acc[3], sensor_mag[3], output_quaternion[4];

int main(void)
{
    static classic_filter filter = {{1.0f, 0.0f, 0.0f, 0.0f}, {0.0f, 0.0f, 0.0f}};
    float gyr[3], acc[3], mag[3];
    int i, k;
    for (k = 0; k < 1000; ++k) {
        for (i = 0; i < 3; ++i) {
            gyr[i] = sensor_gyr[i];
            acc[i] = sensor_acc[i];
            mag[i] = sensor_mag[i];
        }
        CLASSIC_UPDATE(&filter, gyr, acc, mag, 0.01f);
        for (i = 0; i < 4; ++i) {
            output_quaternion[i] = filter.q[i];
        }
    }
    return 0;
}
